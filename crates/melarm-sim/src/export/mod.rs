//! The MELARM pair as URDF and MJCF, for the tools roboticists already
//! use (Pinocchio, RViz, MoveIt, PyBullet read URDF; MuJoCo reads MJCF).
//!
//! Both formats describe the same model, in the robot frame R (origin
//! midway between the shoulders, `x` right, `y` forward, `z` up; the frame
//! of `melarm transfer --goal`), each arm hanging from its shoulder point
//! at `(+-shoulder_separation / 2, 0, 0)` as in the simulator:
//!
//! - **Joints** `right_joint1` .. `right_joint7` (and `left_...`): Table 1's
//!   chain (Eqs 1-4), the axes of [`melarm_core::joint_axes`] at the zero
//!   posture (the left arm's are the mirrored `-M j`, so that the same
//!   angles give the mirror-image posture, as in the core), Table 1's
//!   position limits, the rates as velocity limits (rad/s) and the
//!   simulator's actuator torque limits as efforts (N m).
//! - **Links** `right_link1` .. `right_link7`: links 3, 4 and 7 are the
//!   upper arm, forearm and hand, each with the model's mass at its centre
//!   of gravity (the model's ratio along the link). Their rotational
//!   inertia is documented, not measured: a uniform solid cylinder of the
//!   link's length and the simulator's capsule radius (0.08, 0.05, 0.03 m),
//!   about the centre of gravity. Links 1, 2, 5 and 6 sit between the
//!   shoulder's and the wrist's intersecting axes and are massless (MJCF
//!   has no need of them: its bodies 3 and 7 carry three joints each).
//! - **Prehension point**: the URDF link (MJCF site) `right_hand` /
//!   `left_hand`, `l3` along the hand's `-z`, with the hand's frame (Eq 3's
//!   `C_h`). MJCF also has the sites `right_elbow` and `right_wrist`.
//! - **Gravity** (MJCF only; URDF has none): `(0, 0, -g)` with the model's
//!   `g`.
//!
//! With a scene, both formats add the table and the box of the default
//! layout. In MJCF the box is free (a `freejoint`, the configured box
//! mass), the table, the box and the links collide (the arms not with each
//! other), each joint has a position actuator with the simulator's servo
//! stiffness, damping and torque limit, and two keyframes hold the postures:
//! `home` (hanging) and `approach` (the planned pre-grasp posture, its
//! controls offset by the gravity torques over the stiffness, the
//! simulator's gravity feed-forward). URDF describes one robot and no free
//! objects, so there the table and the box are fixed links, at the box's
//! starting pose, for viewing and collision checking.
//!
//! Numbers are written with Rust's shortest round-trip formatting, so a
//! reader gets the model's `f64` values exactly.
//!
//! The shared description of the arms (the options, [`ArmSelection`] and
//! the model of each arm, with the rig's link radii, pads and table from
//! `crate::rig`) is this module's; each format is written by a module of
//! its own (URDF, MJCF), through a small XML writer.

mod mjcf;
mod mujoco;
mod urdf;
mod xml;

use melarm_core::{Arm, Joints, Side, Vec3, joint_axes};

use crate::config::TransferConfig;
use crate::error::SimError;
use crate::rig::{HAND_CAPSULE_SHORT, LINK_RADIUS, PAD_THICKNESS, rod_inertia};

pub use mjcf::mjcf;
pub use mujoco::{BodyInertial, MUJOCO_SUBSTEPS, MujocoRig, PAD_INERTIA, PAD_MASS, mujoco_rig};
pub use urdf::urdf;

/// Which arms an export holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmSelection {
    /// The right arm (the master) alone.
    Right,
    /// The left arm (the slave) alone.
    Left,
    /// Both arms on the torso.
    Both,
}

impl ArmSelection {
    /// The sides exported, right first.
    pub fn sides(self) -> &'static [Side] {
        match self {
            ArmSelection::Right => &[Side::Right],
            ArmSelection::Left => &[Side::Left],
            ArmSelection::Both => &[Side::Right, Side::Left],
        }
    }
}

/// The two formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// ROS's Unified Robot Description Format.
    Urdf,
    /// MuJoCo's XML format.
    Mjcf,
}

/// What to export.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExportOptions {
    /// The arms.
    pub arms: ArmSelection,
    /// Add the table and the box (and, in MJCF, the actuators and the
    /// keyframes).
    pub scene: bool,
    /// The arm model given to both arms (its side is ignored): lengths,
    /// masses, centre-of-gravity ratios, limits, rates and gravity.
    /// Default: Table 1 ([`Arm::melarm`]), the simulated arm.
    pub model: Arm,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions {
            arms: ArmSelection::Both,
            scene: false,
            model: Arm::melarm(Side::Right),
        }
    }
}

/// The model of one arm of the export, everything in R or in its links'
/// frames (parallel to R at the zero posture).
struct ArmSpec {
    side: Side,
    arm: Arm,
    prefix: &'static str,
    shoulder: Vec3,
    axes: [Vec3; 7],
    /// Principal inertias of the upper arm, forearm and hand about their
    /// centres of gravity.
    inertia: [Vec3; 3],
}

impl ArmSpec {
    fn new(side: Side, model: &Arm, separation: f64) -> Result<ArmSpec, SimError> {
        // The export writes Table 1's chain with the model's numbers; an arm
        // built from a chain of its own has its own file already.
        if model.is_chain() {
            return Err(melarm_core::Error::ChainUnsupported { function: "export" }.into());
        }
        let arm = model.with_side(side);
        let ax = joint_axes(&arm, &Joints::zeros())?;
        let (prefix, x) = match side {
            Side::Right => ("right", 0.5 * separation),
            Side::Left => ("left", -0.5 * separation),
        };
        let (l, m) = (arm.lengths(), arm.masses());
        let inertia = core::array::from_fn(|k| {
            let v = rod_inertia(m[k], l[k], LINK_RADIUS[k]);
            Vec3::new(v.x, v.y, v.z)
        });
        Ok(ArmSpec {
            side,
            arm,
            prefix,
            shoulder: Vec3::new(x, 0.0, 0.0),
            axes: ax.axes,
            inertia,
        })
    }

    /// Distance of segment `k`'s centre of gravity below its proximal
    /// joint, metres.
    fn com_depth(&self, k: usize) -> f64 {
        self.arm.com_ratios()[k] * self.arm.lengths()[k]
    }

    /// `(lower, upper)` of joint `i`, or `None` for an arm without limits.
    fn range(&self, i: usize) -> Option<(f64, f64)> {
        self.arm.limits().map(|l| (l.lower[i], l.upper[i]))
    }

    /// The pad's centre in the hand's frame: its inner face is the
    /// prehension point, and it lies on the far side from the box (as in
    /// the simulator).
    fn pad_centre(&self) -> Vec3 {
        let out = match self.side {
            Side::Right => 1.0,
            Side::Left => -1.0,
        };
        Vec3::new(out * 0.5 * PAD_THICKNESS, 0.0, -self.arm.lengths()[2])
    }

    /// The upper arm, forearm and hand capsules' end points in their links'
    /// frames, as the simulator's (the upper arm's starts one radius below
    /// the shoulder, the hand's stops short of the prehension point).
    fn capsule(&self, k: usize) -> (Vec3, Vec3) {
        let l = self.arm.lengths();
        let (top, bottom) = match k {
            0 => (LINK_RADIUS[0], l[0]),
            1 => (0.0, l[1]),
            _ => (0.0, l[2] - HAND_CAPSULE_SHORT),
        };
        (Vec3::new(0.0, 0.0, -top), Vec3::new(0.0, 0.0, -bottom))
    }
}

/// Everything both formats need.
struct Spec {
    arms: Vec<ArmSpec>,
    scene: bool,
    cfg: TransferConfig,
}

impl Spec {
    fn new(cfg: &TransferConfig, opts: &ExportOptions) -> Result<Spec, SimError> {
        cfg.validate()?;
        let arms = opts
            .arms
            .sides()
            .iter()
            .map(|&side| ArmSpec::new(side, &opts.model, cfg.layout.shoulder_separation))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Spec {
            arms,
            scene: opts.scene,
            cfg: *cfg,
        })
    }
}

/// `(0, 0, -d)`: `d` down a link at the zero posture.
fn down(d: f64) -> Vec3 {
    Vec3::new(0.0, 0.0, -d)
}

/// The comment at the top of an export: what it is and how it was made.
/// (XML forbids `--` inside a comment, so the command's flags are not
/// quoted.)
fn header(spec: &Spec, format: ExportFormat) -> String {
    let what = match format {
        ExportFormat::Urdf => "URDF",
        ExportFormat::Mjcf => "MJCF",
    };
    let arms = match spec.arms.len() {
        2 => "both arms",
        _ if spec.arms[0].side == Side::Right => "the right arm",
        _ => "the left arm",
    };
    let scene = if spec.scene {
        ", with the table and the box"
    } else {
        ""
    };
    format!(
        " MELARM (Nakano, Ozaki, Ishida and Kato, 1974): {arms}{scene}, as {what}, written by melarm {}.\n     \
         Robot frame R: origin midway between the shoulders, x right, y forward, z up; SI units, radians.\n     \
         Link inertias: solid cylinders of the simulator's link radii about each centre of gravity. ",
        env!("CARGO_PKG_VERSION")
    )
}

#[cfg(test)]
mod tests {
    //! The exports as XML: well formed, one tree, and the core's numbers
    //! exactly. (The Python tests load them in Pinocchio and MuJoCo.)
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn an_arm_built_from_a_chain_is_refused_not_written_as_table_1() {
        // Table 1's chain, its base moved: a chain arm of its own.
        let mut spec = melarm_core::ChainSpec::melarm(&melarm_core::ArmParams::melarm(Side::Right));
        spec.joints[0].origin.translation = Vec3::new(0.1, 0.0, 0.0);
        let model = Arm::from_chain(&spec).unwrap();
        assert!(model.is_chain());
        let opts = ExportOptions {
            model,
            ..ExportOptions::default()
        };
        for r in [
            urdf(&TransferConfig::default(), &opts),
            mjcf(&TransferConfig::default(), &opts),
        ] {
            assert!(
                matches!(
                    r,
                    Err(SimError::Core(melarm_core::Error::ChainUnsupported { .. }))
                ),
                "{r:?}"
            );
        }
    }

    /// Every export of the default configuration: each format, arm
    /// selection and scene.
    pub(super) fn all() -> Vec<(ExportFormat, ExportOptions, String)> {
        let cfg = TransferConfig::default();
        let mut out = Vec::new();
        for arms in [ArmSelection::Right, ArmSelection::Left, ArmSelection::Both] {
            for scene in [false, true] {
                let opts = ExportOptions {
                    arms,
                    scene,
                    ..ExportOptions::default()
                };
                out.push((ExportFormat::Urdf, opts, urdf(&cfg, &opts).unwrap()));
                out.push((ExportFormat::Mjcf, opts, mjcf(&cfg, &opts).unwrap()));
            }
        }
        out
    }

    /// The numbers of a space-separated attribute.
    pub(super) fn nums(s: &str) -> Vec<f64> {
        s.split_whitespace().map(|t| t.parse().unwrap()).collect()
    }

    /// The element `<tag name="name">` of `doc`.
    pub(super) fn named<'a>(
        doc: &'a roxmltree::Document,
        tag: &str,
        name: &str,
    ) -> roxmltree::Node<'a, 'a> {
        doc.descendants()
            .find(|n| n.has_tag_name(tag) && n.attribute("name") == Some(name))
            .unwrap_or_else(|| panic!("no <{tag} name={name:?}>"))
    }

    #[test]
    fn every_export_is_well_formed_xml_with_unique_names() {
        for (format, opts, text) in all() {
            // roxmltree is strict (it refuses `--` in a comment, which some
            // lenient readers accept).
            let doc = roxmltree::Document::parse(&text).unwrap();
            let mut seen = HashSet::new();
            // (A URDF visual's <material name=..> refers to a definition.)
            let reference = |n: &roxmltree::Node| {
                n.has_tag_name("material") && n.parent().is_some_and(|p| p.has_tag_name("visual"))
            };
            for n in doc
                .descendants()
                .filter(|n| n.is_element() && !reference(n))
            {
                if let Some(name) = n.attribute("name") {
                    assert!(
                        seen.insert((n.tag_name().name(), name)),
                        "{format:?} {opts:?}: <{}> {name} twice",
                        n.tag_name().name()
                    );
                }
            }
            let hands: Vec<_> = opts
                .arms
                .sides()
                .iter()
                .map(|&s| format!("{}_hand", if s == Side::Right { "right" } else { "left" }))
                .collect();
            let tag = match format {
                ExportFormat::Urdf => "link",
                ExportFormat::Mjcf => "site",
            };
            for h in &hands {
                named(&doc, tag, h);
            }
        }
    }

    #[test]
    fn joints_carry_the_core_axes_limits_rates_and_lengths_exactly() {
        let cfg = TransferConfig::default();
        let opts = ExportOptions::default();
        let u = urdf(&cfg, &opts).unwrap();
        let m = mjcf(&cfg, &opts).unwrap();
        let (u, m) = (
            roxmltree::Document::parse(&u).unwrap(),
            roxmltree::Document::parse(&m).unwrap(),
        );
        for side in [Side::Right, Side::Left] {
            let arm = Arm::melarm(side);
            let axes = joint_axes(&arm, &Joints::zeros()).unwrap().axes;
            let lim = arm.limits().unwrap();
            let p = if side == Side::Right { "right" } else { "left" };
            for (i, axis) in axes.iter().enumerate() {
                let name = format!("{p}_joint{}", i + 1);
                let j = named(&u, "joint", &name);
                let child = |tag| j.children().find(|c| c.has_tag_name(tag)).unwrap();
                assert_eq!(
                    nums(child("axis").attribute("xyz").unwrap()),
                    axis.as_slice()
                );
                let limit = child("limit");
                let attr = |k| limit.attribute(k).unwrap().parse::<f64>().unwrap();
                assert_eq!(attr("lower"), lim.lower[i]);
                assert_eq!(attr("upper"), lim.upper[i]);
                assert_eq!(attr("velocity"), arm.rates()[i]);
                assert_eq!(attr("effort"), cfg.servo.torque_limit[i]);
                let mj = named(&m, "joint", &name);
                assert_eq!(nums(mj.attribute("axis").unwrap()), axis.as_slice());
                assert_eq!(
                    nums(mj.attribute("range").unwrap()),
                    [lim.lower[i], lim.upper[i]]
                );
            }
            let l = arm.lengths();
            let origin = |joint: &str| {
                let j = named(&u, "joint", &format!("{p}_{joint}"));
                nums(
                    j.children()
                        .find(|c| c.has_tag_name("origin"))
                        .unwrap()
                        .attribute("xyz")
                        .unwrap(),
                )
            };
            assert_eq!(origin("joint4"), [0.0, 0.0, -l[0]]);
            assert_eq!(origin("joint5"), [0.0, 0.0, -l[1]]);
            assert_eq!(origin("prehension"), [0.0, 0.0, -l[2]]);
            let x = if side == Side::Right { 0.4 } else { -0.4 };
            assert_eq!(origin("mount"), [x, 0.0, 0.0]);
            assert_eq!(
                nums(
                    named(&m, "site", &format!("{p}_hand"))
                        .attribute("pos")
                        .unwrap()
                ),
                [0.0, 0.0, -l[2]]
            );
        }
    }

    #[test]
    fn an_arm_without_limits_has_continuous_joints_and_no_ranges() {
        let cfg = TransferConfig::default();
        let opts = ExportOptions {
            model: Arm::melarm(Side::Right).without_limits(),
            ..ExportOptions::default()
        };
        let u = urdf(&cfg, &opts).unwrap();
        assert_eq!(u.matches("type=\"continuous\"").count(), 14);
        assert!(!u.contains("type=\"revolute\"") && !u.contains("lower="));
        let m = mjcf(&cfg, &opts).unwrap();
        assert!(!m.contains("range="));
    }
}
