//! The MJCF export: the arms' bodies, joints and geoms with their collision
//! bits, and with the scene the table, the free box, the position servos
//! and the `home` and `approach` keyframes.

use core::fmt::Write as _;

use melarm_core::{Side, Vec3, gravity_torques};

use super::xml::{Xml, num, vec3};
use super::{ArmSpec, ExportFormat, ExportOptions, Spec, down, header};
use crate::config::TransferConfig;
use crate::error::SimError;
use crate::rig::{
    BOX_FRICTION, LINK_RADIUS, PAD_HALF_SIDE, PAD_THICKNESS, TABLE_FRICTION, box_inertia,
    table_slab,
};

/// What a geom is, for its collision bits.
#[derive(Clone, Copy)]
enum Contact {
    Table,
    Box,
    /// An upper arm or forearm (these touch the box; hands do not).
    Link(Side),
    Hand(Side),
    Pad,
}

/// A `<geom>` with `attrs` and the collision bits of what it is.
fn geom(x: &mut Xml, what: Contact, mut attrs: Vec<(&str, String)>) {
    attrs.extend(contact_bits(what));
    x.empty("geom", &attrs);
}

/// MuJoCo's `contype` and `conaffinity` of a geom, the simulator's
/// collision groups: the table and the box touch each other and the links;
/// the pads touch only the box; the hands touch the table and the other
/// arm; each arm touches the other, never itself.
fn contact_bits(c: Contact) -> [(&'static str, String); 2] {
    const TABLE: u32 = 1;
    const BOX: u32 = 2;
    const PAD: u32 = 4;
    const RIGHT: u32 = 8;
    const LEFT: u32 = 16;
    const BOX_LINK: u32 = 32;
    let arms = |side| match side {
        Side::Right => (RIGHT, LEFT),
        Side::Left => (LEFT, RIGHT),
    };
    let (own, touches) = match c {
        Contact::Table => (TABLE, BOX | RIGHT | LEFT),
        Contact::Box => (BOX, TABLE | PAD | BOX_LINK),
        Contact::Pad => (PAD, BOX),
        Contact::Link(side) => {
            let (me, other) = arms(side);
            (me | BOX_LINK, TABLE | BOX | other)
        }
        Contact::Hand(side) => {
            let (me, other) = arms(side);
            (me, TABLE | other)
        }
    };
    [
        ("contype", own.to_string()),
        ("conaffinity", touches.to_string()),
    ]
}

/// The MJCF text of `opts`, with the layout, servos, torque limits, box
/// and physics step of `cfg` (see the module docs for what it holds).
///
/// # Errors
/// [`SimError::InvalidParameter`] for an invalid configuration, a model
/// with a massless segment (MuJoCo refuses moving bodies without mass), or
/// (with the scene) a layout whose approach posture cannot be planned;
/// [`SimError::Core`] for an invalid model.
pub fn mjcf(cfg: &TransferConfig, opts: &ExportOptions) -> Result<String, SimError> {
    mjcf_with(cfg, opts, None)
}

/// The pads' rubber as bodies on springs, for the MuJoCo engine's scene
/// (see [`super::mujoco_rig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PadRubber {
    /// Stiffness per linear axis, N/m.
    pub stiffness: f64,
    /// Stiffness per rotation axis, N m/rad.
    pub angular_stiffness: f64,
    /// Damping as a time constant (damping = stiffness x this), s.
    pub damping_time: f64,
    /// The pad's mass, kilograms (carved out of the hand's).
    pub mass: f64,
    /// The pad's rotational inertia about each axis (as joint armature),
    /// kg m^2.
    pub inertia: f64,
}

/// As [`mjcf`], the pads on their rubber when `rubber` is given: each pad
/// a body of its own hanging from the hand by three slides and three
/// hinges (about the pad's face) with the rubber's stiffness and damping,
/// its mass carved out of the hand's so that the hand and pad together
/// keep the model's mass and centre of gravity, a site `right_pad_face`
/// at its face (the prehension point at rest), and the keyframes with the
/// pads at rest.
pub(super) fn mjcf_with(
    cfg: &TransferConfig,
    opts: &ExportOptions,
    rubber: Option<PadRubber>,
) -> Result<String, SimError> {
    let spec = Spec::new(cfg, opts)?;
    let masses = opts.model.masses();
    if let Some(k) = masses.iter().position(|&m| m <= 0.0) {
        return Err(SimError::InvalidParameter {
            name: ["model.masses[0]", "model.masses[1]", "model.masses[2]"][k],
            value: masses[k],
            reason: "MJCF needs every moving body to have mass (MuJoCo refuses a massless one)",
        });
    }
    let mut x = Xml::default();
    x.comment(&header(&spec, ExportFormat::Mjcf));
    x.open("mujoco", &[("model", "melarm".into())]);
    x.empty(
        "compiler",
        &[
            ("angle", "radian".into()),
            ("autolimits", "true".into()),
            ("inertiafromgeom", "false".into()),
        ],
    );
    x.empty(
        "option",
        &[
            ("timestep", num(spec.cfg.physics.dt)),
            (
                "gravity",
                vec3(&Vec3::new(0.0, 0.0, -spec.arms[0].arm.gravity())),
            ),
            ("integrator", "implicitfast".into()),
        ],
    );
    x.open("worldbody", &[]);
    x.empty(
        "light",
        &[("pos", "0 -1 1".into()), ("dir", "0 1 -1".into())],
    );
    for a in &spec.arms {
        mjcf_arm(&mut x, a, rubber.as_ref());
    }
    if spec.scene {
        mjcf_scene(&mut x, &spec.cfg);
    }
    x.close();
    if spec.scene {
        x.open("actuator", &[]);
        for a in &spec.arms {
            for i in 0..7 {
                let (kp, lim) = (spec.cfg.servo.stiffness[i], spec.cfg.servo.torque_limit[i]);
                let mut attrs = vec![
                    ("name", format!("{}_servo{}", a.prefix, i + 1)),
                    ("joint", format!("{}_joint{}", a.prefix, i + 1)),
                    ("kp", num(kp)),
                    ("kv", num(kp * spec.cfg.servo.damping_time)),
                    ("forcerange", format!("{} {}", num(-lim), num(lim))),
                ];
                if let Some((lo, hi)) = a.range(i) {
                    attrs.push(("ctrlrange", format!("{} {}", num(lo), num(hi))));
                }
                x.empty("position", &attrs);
            }
        }
        x.close();
        mjcf_keyframes(&mut x, &spec, rubber.is_some())?;
    }
    x.close();
    Ok(x.text)
}

fn mjcf_arm(x: &mut Xml, a: &ArmSpec, rubber: Option<&PadRubber>) {
    let p = a.prefix;
    let l = a.arm.lengths();
    // Bodies 3, 4 and 7 carry joints 1-3, 4 and 5-7: MuJoCo composes a
    // body's joints in order, so Cx(t1) Cy(t2) Cz(t3) is one body.
    let bodies: [(usize, Vec3, &[usize]); 3] = [
        (3, a.shoulder, &[0, 1, 2]),
        (4, down(l[0]), &[3]),
        (7, down(l[1]), &[4, 5, 6]),
    ];
    for (k, (link, pos, joints)) in bodies.iter().enumerate() {
        x.open(
            "body",
            &[("name", format!("{p}_link{link}")), ("pos", vec3(pos))],
        );
        for &i in *joints {
            let mut attrs = vec![
                ("name", format!("{p}_joint{}", i + 1)),
                ("axis", vec3(&a.axes[i])),
            ];
            if let Some((lo, hi)) = a.range(i) {
                attrs.push(("range", format!("{} {}", num(lo), num(hi))));
            }
            x.empty("joint", &attrs);
        }
        let i = a.inertia[k];
        let (mut com, mut mass) = (down(a.com_depth(k)), a.arm.masses()[k]);
        if let (2, Some(r)) = (k, rubber) {
            // The hand without its pad, the two together keeping the
            // hand's mass and centre of gravity.
            com = (com * mass - a.pad_centre() * r.mass) / (mass - r.mass);
            mass -= r.mass;
        }
        x.empty(
            "inertial",
            &[
                ("pos", vec3(&com)),
                ("mass", num(mass)),
                ("diaginertia", vec3(&i)),
            ],
        );
        let (top, bottom) = a.capsule(k);
        geom(
            x,
            if k == 2 {
                Contact::Hand(a.side)
            } else {
                Contact::Link(a.side)
            },
            vec![
                ("name", format!("{p}_link{link}")),
                ("type", "capsule".into()),
                ("fromto", format!("{} {}", vec3(&top), vec3(&bottom))),
                ("size", num(LINK_RADIUS[k])),
                ("rgba", "0.75 0.75 0.8 1".into()),
            ],
        );
        let site = ["shoulder", "elbow", "wrist"][k];
        x.empty("site", &[("name", format!("{p}_{site}"))]);
    }
    let half = Vec3::new(0.5 * PAD_THICKNESS, PAD_HALF_SIDE, PAD_HALF_SIDE);
    let mut pad_pos = a.pad_centre();
    if let Some(r) = rubber {
        x.open(
            "body",
            &[("name", format!("{p}_pad")), ("pos", vec3(&pad_pos))],
        );
        // The face (the prehension point at rest) relative to the pad's
        // centre: the hinges turn about it, as the grip joint does.
        let face = down(l[2]) - pad_pos;
        let axes = ["x", "y", "z"].iter().zip(["1 0 0", "0 1 0", "0 0 1"]);
        // Three slides, then three hinges about the face.
        for (hinge, (axis, dir)) in axes
            .clone()
            .map(|a| (false, a))
            .chain(axes.map(|a| (true, a)))
        {
            let k = if hinge {
                r.angular_stiffness
            } else {
                r.stiffness
            };
            let mut attrs = vec![
                (
                    "name",
                    format!("{p}_pad_{}{axis}", if hinge { "r" } else { "" }),
                ),
                ("type", if hinge { "hinge" } else { "slide" }.into()),
                ("axis", dir.into()),
                ("stiffness", num(k)),
                ("damping", num(k * r.damping_time)),
            ];
            if hinge {
                attrs.insert(3, ("pos", vec3(&face)));
                attrs.push(("armature", num(r.inertia)));
            }
            x.empty("joint", &attrs);
        }
        x.empty(
            "inertial",
            &[
                ("pos", "0 0 0".into()),
                ("mass", num(r.mass)),
                ("diaginertia", vec3(&Vec3::repeat(r.inertia))),
            ],
        );
        x.empty(
            "site",
            &[("name", format!("{p}_pad_face")), ("pos", vec3(&face))],
        );
        pad_pos = Vec3::zeros();
    }
    geom(
        x,
        Contact::Pad,
        vec![
            ("name", format!("{p}_pad")),
            ("type", "box".into()),
            ("pos", vec3(&pad_pos)),
            ("size", vec3(&half)),
            ("rgba", "0.2 0.2 0.2 1".into()),
            ("friction", "1".into()),
        ],
    );
    if rubber.is_some() {
        x.close();
    }
    x.empty(
        "site",
        &[("name", format!("{p}_hand")), ("pos", vec3(&down(l[2])))],
    );
    for _ in 0..3 {
        x.close();
    }
}

fn mjcf_scene(x: &mut Xml, cfg: &TransferConfig) {
    let l = &cfg.layout;
    let (centre, half) = table_slab(l);
    geom(
        x,
        Contact::Table,
        vec![
            ("name", "table".into()),
            ("type", "box".into()),
            ("pos", vec3(&centre)),
            ("size", vec3(&half)),
            ("friction", num(TABLE_FRICTION)),
            ("rgba", "0.55 0.4 0.25 1".into()),
        ],
    );
    let start = Vec3::new(l.box_start[0], l.box_start[1], l.resting_z());
    x.open("body", &[("name", "box".into()), ("pos", vec3(&start))]);
    x.empty("freejoint", &[("name", "box".into())]);
    x.empty(
        "inertial",
        &[
            ("pos", "0 0 0".into()),
            ("mass", num(cfg.box_mass)),
            ("diaginertia", vec3(&box_inertia(cfg.box_mass, &l.box_size))),
        ],
    );
    geom(
        x,
        Contact::Box,
        vec![
            ("name", "box".into()),
            ("type", "box".into()),
            ("size", vec3(&(Vec3::from(l.box_size) * 0.5))),
            ("friction", num(BOX_FRICTION)),
            ("rgba", "0.8 0.6 0.3 1".into()),
        ],
    );
    x.close();
}

/// `home` (hanging, controls zero) and `approach` (the planned pre-grasp
/// posture of an ideal robot, controls with the gravity feed-forward).
fn mjcf_keyframes(x: &mut Xml, spec: &Spec, pads: bool) -> Result<(), SimError> {
    let mut ideal = spec.cfg;
    ideal.make_ideal();
    let model = spec.arms[0].arm;
    let (right, left) = (model.with_side(Side::Right), model.with_side(Side::Left));
    let approach = crate::plan::plan(&ideal, &right, &left)?.approach.q;
    let l = &spec.cfg.layout;
    let box_qpos = format!(
        "{} 1 0 0 0",
        vec3(&Vec3::new(l.box_start[0], l.box_start[1], l.resting_z()))
    );
    let (mut q_home, mut q_approach, mut ctrl_home, mut ctrl_approach) =
        (String::new(), String::new(), String::new(), String::new());
    for a in &spec.arms {
        let q = approach[crate::rig::arm_index(a.side)];
        let g = gravity_torques(&a.arm, &q)?;
        for i in 0..7 {
            // The actuator holds q where kp (ctrl - q) = -g: it supplies
            // minus the torque gravity applies.
            let ff = q[i] - g[i] / spec.cfg.servo.stiffness[i];
            let _ = write!(q_home, "0 ");
            let _ = write!(ctrl_home, "0 ");
            let _ = write!(q_approach, "{} ", num(q[i]));
            let _ = write!(ctrl_approach, "{} ", num(ff));
        }
        if pads {
            // The pad's six rubber joints, at rest.
            for _ in 0..6 {
                let _ = write!(q_home, "0 ");
                let _ = write!(q_approach, "0 ");
            }
        }
    }
    x.open("keyframe", &[]);
    for (name, q, ctrl) in [
        ("home", q_home, ctrl_home),
        ("approach", q_approach, ctrl_approach),
    ] {
        x.empty(
            "key",
            &[
                ("name", name.into()),
                ("qpos", format!("{q}{box_qpos}")),
                ("ctrl", ctrl.trim_end().into()),
            ],
        );
    }
    x.close();
    Ok(())
}

#[cfg(test)]
mod tests {
    //! MJCF's own needs: mass on every moving body, and the `approach`
    //! keyframe from the planner with the gravity feed-forward.
    use super::super::tests::{named, nums};
    use super::super::urdf;
    use super::*;
    use melarm_core::Arm;

    #[test]
    fn mjcf_refuses_a_massless_segment() {
        let mut p = melarm_core::ArmParams::melarm(Side::Right);
        p.masses[1] = 0.0;
        let opts = ExportOptions {
            model: Arm::new(p).unwrap(),
            ..ExportOptions::default()
        };
        let cfg = TransferConfig::default();
        match mjcf(&cfg, &opts) {
            Err(SimError::InvalidParameter { name, .. }) => assert_eq!(name, "model.masses[1]"),
            other => panic!("{other:?}"),
        }
        // URDF readers take massless links.
        assert!(urdf(&cfg, &opts).is_ok());
    }

    #[test]
    fn the_approach_keyframe_is_the_planned_posture_with_the_feed_forward() {
        let cfg = TransferConfig::default();
        let opts = ExportOptions {
            scene: true,
            ..ExportOptions::default()
        };
        let doc = mjcf(&cfg, &opts).unwrap();
        let doc = roxmltree::Document::parse(&doc).unwrap();
        let key = named(&doc, "key", "approach");
        let qpos = nums(key.attribute("qpos").unwrap());
        let ctrl = nums(key.attribute("ctrl").unwrap());
        assert_eq!((qpos.len(), ctrl.len()), (14 + 7, 14));
        let mut ideal = cfg;
        ideal.make_ideal();
        let plan =
            crate::plan::plan(&ideal, &Arm::melarm(Side::Right), &Arm::melarm(Side::Left)).unwrap();
        for (k, side) in [Side::Right, Side::Left].into_iter().enumerate() {
            let q = plan.approach.q[k];
            let g = gravity_torques(&Arm::melarm(side), &q).unwrap();
            for i in 0..7 {
                assert_eq!(qpos[7 * k + i], q[i]);
                let kp = cfg.servo.stiffness[i];
                // kp (ctrl - q) is the torque that cancels gravity's.
                assert!((kp * (ctrl[7 * k + i] - q[i]) + g[i]).abs() < 1e-9);
            }
        }
    }
}
