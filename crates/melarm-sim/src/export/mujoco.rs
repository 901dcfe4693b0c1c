//! The transfer's scene for MuJoCo as a physics engine ([`mujoco_rig`]):
//! the MJCF export of the scene with what MuJoCo must set on top of it to
//! be the rig the rapier world builds.

use melarm_core::{ArmParams, Side};

use super::ExportOptions;
use super::mjcf::{PadRubber, mjcf_with};
use crate::config::TransferConfig;
use crate::error::SimError;
use crate::rig::{
    LINK_RADIUS, PAD_FRICTION_RADIUS, PAD_HALF_SIDE, STOP_MARGIN, carved_ratio, rod_inertia,
};

/// MuJoCo steps per physics step. MuJoCo integrates the servo springs
/// explicitly (its `implicitfast` integrator takes the damping implicitly,
/// the stiffness not): the hand's roll (joint 7, 2e4 N m/rad on the hand's
/// 0.00135 kg m^2 about its axis) rings at about 3800 rad/s, past the
/// explicit limit `dt < 2 / omega` at 480 Hz; four sub-steps (1920 Hz)
/// with the servo's damping taken implicitly keep it stable, and the
/// sensing, control and servo law still run at the physics rate.
pub const MUJOCO_SUBSTEPS: u32 = 4;

/// The mass of a pad on its rubber, kilograms (carved out of the hand's):
/// light next to the hand's 3 kg, heavy enough that the rubber's 1e5 N/m
/// rings at 1000 rad/s, under half the explicit limit of a 1920 Hz step.
pub const PAD_MASS: f64 = 0.1;

/// A pad's rotational inertia about each rubber hinge, kg m^2: with the
/// rubber's effective 5e3 N m/rad it rings at 1600 rad/s, inside the same
/// limit.
pub const PAD_INERTIA: f64 = 0.002;

/// One body's mass properties, for MuJoCo to set by name.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyInertial {
    /// The MJCF body's name.
    pub name: String,
    /// Mass, kilograms.
    pub mass: f64,
    /// Centre of mass in the body's frame, metres.
    pub com: [f64; 3],
    /// Principal moments of inertia about the centre of mass (the body's
    /// axes), kg m^2.
    pub inertia: [f64; 3],
}

/// The scene of a run for MuJoCo: its MJCF (the export's scene with each
/// pad a body on the rubber's springs, [`PAD_MASS`]) and the rig's
/// parameters that the MJCF export does not carry.
#[derive(Debug, Clone, PartialEq)]
pub struct MujocoRig {
    /// The MJCF scene of the run's configuration (both arms, the table,
    /// the free box).
    pub mjcf: String,
    /// MuJoCo steps per physics step ([`MUJOCO_SUBSTEPS`]).
    pub substeps: u32,
    /// Each joint's Coulomb friction (MuJoCo's `frictionloss`), N m.
    pub coulomb: [f64; 7],
    /// Each joint's viscous friction (MuJoCo's joint damping), N m s/rad.
    pub viscous: [f64; 7],
    /// Each joint's armature, kg m^2: the rotational inertia of the
    /// simulator's intermediate shoulder and wrist bodies, which the MJCF
    /// bodies (three joints on one body) have no place for. The shoulder
    /// bodies sit on the fixed shoulder point, so for them this is exact:
    /// joint 1 turns both, joint 2 the second. At the wrist it leaves out
    /// the coupling of the wrist bodies' spin with the forearm's (their
    /// inertia is added to the forearm too).
    pub armature: [f64; 7],
    /// How far outside Table 1's ranges the joints' stops sit, radians.
    pub stop_margin: f64,
    /// The vise's clamping force, newtons.
    pub clamp_force: f64,
    /// The pads' friction with the box as MuJoCo's three coefficients of a
    /// six-dimensional contact: sliding `mu`, torsional `mu r` (metres: the
    /// twisting moment held per newton of normal load, `r` the pad's mean
    /// friction radius, as the simulator's limit surface has it) and
    /// rolling `h` (the pad's half side: the tipping moment at which the
    /// wall rocks onto the pad's edge, the simulator's tipping cap).
    pub pad_friction: [f64; 3],
    /// MuJoCo's `solref` of the contacts of the pads, the box and the
    /// table, and of the arms' joint friction (time constant, s, and
    /// damping ratio): stiff, as rapier's contacts and its joint friction
    /// are, twice the sub-step at the least MuJoCo allows a stable
    /// constraint.
    pub constraint_solref: [f64; 2],
    /// MuJoCo's `solimp` of the same constraints (`dmin`, `dmax`, width):
    /// near 1, so that a constant load makes MuJoCo's soft constraints
    /// neither sink (contact normal) nor creep (friction) as far as a
    /// solver allows. With MuJoCo's defaults a pad on its rubber sinks
    /// into the box under the clamp, the grip creeps under the box's
    /// weight, and a joint's dry friction never sticks: it slides at its
    /// full torque on every joint that moves at all, where rapier's holds
    /// a joint whose load stays under it.
    pub constraint_solimp: [f64; 3],
    /// MuJoCo's noslip iterations: the post-pass that removes what creep
    /// the soft friction leaves.
    pub noslip_iterations: u32,
    /// How long the vise takes to close to its clamping force, seconds:
    /// MuJoCo's pads press the wall through the contact, which a force
    /// step would set ringing (rapier's grip joint starts at rest).
    pub closing_time: f64,
    /// The upper arms and forearms as the simulator builds them, to set
    /// over the MJCF's (Table 1's segments with their centres of gravity,
    /// the intermediate bodies' masses carved out and put back where they
    /// sit).
    pub bodies: Vec<BodyInertial>,
}

/// The scene of `cfg` for MuJoCo (see [`MujocoRig`]).
///
/// # Errors
/// As [`crate::export::mjcf`]: an invalid configuration, or one whose approach posture
/// cannot be planned.
pub fn mujoco_rig(cfg: &TransferConfig) -> Result<MujocoRig, SimError> {
    cfg.validate()?;
    let opts = ExportOptions {
        scene: true,
        ..ExportOptions::default()
    };
    let g = &cfg.grip;
    let rubber = PadRubber {
        stiffness: g.pad_stiffness,
        // The stiffness the simulator's grip joint really has about each
        // axis: half the configured one (see the world's grip module).
        angular_stiffness: 0.5 * g.pad_angular_stiffness,
        damping_time: g.pad_damping_time,
        mass: PAD_MASS,
        inertia: PAD_INERTIA,
    };
    let text = mjcf_with(cfg, &opts, Some(rubber))?;
    let p = &cfg.physics;
    let (is, iw) = (p.shoulder_body_inertia, p.wrist_body_inertia);
    let mut bodies = Vec::new();
    for side in [Side::Right, Side::Left] {
        let prefix = match side {
            Side::Right => "right",
            Side::Left => "left",
        };
        let t = ArmParams::melarm(side);
        let [l1, l2, _] = t.lengths;
        let [m1, m2, _] = t.masses;
        let [k1, k2, _] = t.com_ratios;
        // The upper arm without the two shoulder bodies (their mass sits
        // on the fixed shoulder point: it weighs on no joint and moves
        // nothing), as the simulator builds it.
        let ms = 2.0 * p.shoulder_body_mass;
        let m_upper = m1 - ms;
        let k_upper = carved_ratio(m1, k1, ms, false);
        let i_upper = rod_inertia(m_upper, l1, LINK_RADIUS[0]);
        bodies.push(BodyInertial {
            name: format!("{prefix}_link3"),
            mass: m_upper,
            com: [0.0, 0.0, -k_upper * l1],
            inertia: [i_upper.x, i_upper.y, i_upper.z],
        });
        // The forearm with the two wrist bodies at its end: the carved
        // rod plus their mass at the wrist point (parallel axes), which
        // puts the centre of gravity back at Table 1's ratio, plus their
        // spin inertia.
        let mw = 2.0 * p.wrist_body_mass;
        let m_rod = m2 - mw;
        let k_rod = carved_ratio(m2, k2, mw, true);
        let i_rod = rod_inertia(m_rod, l2, LINK_RADIUS[1]);
        let (z_rod, z_wrist, z_com) = (k_rod * l2, l2, k2 * l2);
        let across =
            i_rod.x + m_rod * (z_rod - z_com).powi(2) + mw * (z_wrist - z_com).powi(2) + 2.0 * iw;
        bodies.push(BodyInertial {
            name: format!("{prefix}_link4"),
            mass: m2,
            com: [0.0, 0.0, -z_com],
            inertia: [across, across, i_rod.z + 2.0 * iw],
        });
    }
    Ok(MujocoRig {
        mjcf: text,
        substeps: MUJOCO_SUBSTEPS,
        coulomb: cfg.servo.coulomb_friction,
        viscous: cfg.servo.viscous_friction,
        armature: [2.0 * is, is, 0.0, 0.0, 2.0 * iw, iw, 0.0],
        stop_margin: STOP_MARGIN,
        clamp_force: cfg.grip.clamp_force,
        pad_friction: [g.friction, g.friction * PAD_FRICTION_RADIUS, PAD_HALF_SIDE],
        constraint_solref: [0.004, 1.0],
        constraint_solimp: [0.99, 0.999, 0.001],
        noslip_iterations: 3,
        closing_time: 0.05,
        bodies,
    })
}

#[cfg(test)]
mod tests {
    //! The MuJoCo scene is the simulator's rig: every segment keeps Table
    //! 1's mass and centre of gravity with the intermediate bodies and the
    //! pads carved out, the pads' rubber is the grip's, and the keyframes
    //! hold every joint.
    use super::super::tests::{named, nums};
    use super::*;

    fn inertial(doc: &roxmltree::Document, body: &str) -> (f64, [f64; 3]) {
        let b = named(doc, "body", body);
        let i = b
            .children()
            .find(|n| n.has_tag_name("inertial"))
            .expect("an inertial");
        let pos = nums(i.attribute("pos").unwrap());
        (
            i.attribute("mass").unwrap().parse().unwrap(),
            [pos[0], pos[1], pos[2]],
        )
    }

    #[test]
    fn every_segment_keeps_its_mass_and_centre_of_gravity() {
        let cfg = TransferConfig::default();
        let rig = mujoco_rig(&cfg).unwrap();
        let t = ArmParams::melarm(Side::Right);
        let p = &cfg.physics;
        // The upper arm: the carved link plus the two shoulder bodies at
        // the shoulder point.
        let upper = &rig.bodies[0];
        assert_eq!(upper.name, "right_link3");
        let m = upper.mass + 2.0 * p.shoulder_body_mass;
        assert!((m - t.masses[0]).abs() < 1e-12);
        let moment = upper.mass * upper.com[2];
        assert!((moment / m + t.com_ratios[0] * t.lengths[0]).abs() < 1e-12);
        // The forearm carries the wrist bodies at its end: Table 1's.
        let fore = &rig.bodies[1];
        assert_eq!(fore.mass, t.masses[1]);
        assert!((fore.com[2] + t.com_ratios[1] * t.lengths[1]).abs() < 1e-12);
        // The hand and its pad together: Table 1's hand.
        let doc = roxmltree::Document::parse(&rig.mjcf).unwrap();
        for side in ["right", "left"] {
            let (mh, ch) = inertial(&doc, &format!("{side}_link7"));
            let (mp, cp) = inertial(&doc, &format!("{side}_pad"));
            let pad = nums(
                named(&doc, "body", &format!("{side}_pad"))
                    .attribute("pos")
                    .unwrap(),
            );
            assert!((mh + mp - t.masses[2]).abs() < 1e-12);
            assert_eq!(mp, PAD_MASS);
            for a in 0..3 {
                let c = (mh * ch[a] + mp * (pad[a] + cp[a])) / (mh + mp);
                let expected = if a == 2 {
                    -t.com_ratios[2] * t.lengths[2]
                } else {
                    0.0
                };
                assert!((c - expected).abs() < 1e-12, "{side} axis {a}: {c}");
            }
        }
        // The shoulder bodies spin with joints 1 and 2 alone.
        assert_eq!(
            rig.armature[..3],
            [2.0 * p.shoulder_body_inertia, p.shoulder_body_inertia, 0.0]
        );
    }

    #[test]
    fn the_pads_rubber_is_the_grips_and_the_keyframes_hold_every_joint() {
        let cfg = TransferConfig::default();
        let rig = mujoco_rig(&cfg).unwrap();
        let doc = roxmltree::Document::parse(&rig.mjcf).unwrap();
        let g = &cfg.grip;
        for side in ["right", "left"] {
            for (axis, k) in [
                ("x", g.pad_stiffness),
                ("y", g.pad_stiffness),
                ("z", g.pad_stiffness),
                ("rx", 0.5 * g.pad_angular_stiffness),
                ("ry", 0.5 * g.pad_angular_stiffness),
                ("rz", 0.5 * g.pad_angular_stiffness),
            ] {
                let j = named(&doc, "joint", &format!("{side}_pad_{axis}"));
                let stiffness: f64 = j.attribute("stiffness").unwrap().parse().unwrap();
                let damping: f64 = j.attribute("damping").unwrap().parse().unwrap();
                assert_eq!(stiffness, k);
                assert!((damping - k * g.pad_damping_time).abs() < 1e-9 * k);
            }
            named(&doc, "site", &format!("{side}_pad_face"));
        }
        // Each arm's 7 joints and its pad's 6, then the free box.
        for key in ["home", "approach"] {
            let q = nums(named(&doc, "key", key).attribute("qpos").unwrap());
            assert_eq!(q.len(), 2 * (7 + 6) + 7, "{key}");
            assert!(q[7..13].iter().all(|&v| v == 0.0));
        }
        assert_eq!(rig.pad_friction[0], g.friction);
        // The user-facing export keeps its pads on the hands.
        let plain = super::super::mjcf(
            &cfg,
            &ExportOptions {
                scene: true,
                ..ExportOptions::default()
            },
        )
        .unwrap();
        assert!(!plain.contains("right_pad_x"));
    }
}
