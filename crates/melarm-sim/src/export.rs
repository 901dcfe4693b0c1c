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

use core::fmt::Write as _;

use melarm_core::{Arm, Joints, Side, Vec3, gravity_torques, joint_axes};

use crate::config::TransferConfig;
use crate::error::SimError;
use crate::world::{
    BOX_FRICTION, HAND_CAPSULE_SHORT, LINK_RADIUS, PAD_HALF_SIDE, PAD_THICKNESS, TABLE_FRICTION,
    box_inertia, rod_inertia, table_slab,
};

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

/// The URDF text of `opts`, with the layout, torque limits and box of
/// `cfg` (see the module docs for what it holds).
///
/// # Errors
/// [`SimError::InvalidParameter`] or [`SimError::Core`] for an invalid
/// configuration or model.
pub fn urdf(cfg: &TransferConfig, opts: &ExportOptions) -> Result<String, SimError> {
    let spec = Spec::new(cfg, opts)?;
    let mut x = Xml::default();
    x.line("<?xml version=\"1.0\"?>");
    x.comment(&header(&spec, ExportFormat::Urdf));
    x.open("robot", &[("name", "melarm".into())]);
    x.open("material", &[("name", "link".into())]);
    x.empty("color", &[("rgba", "0.75 0.75 0.8 1".into())]);
    x.close();
    x.open("material", &[("name", "pad".into())]);
    x.empty("color", &[("rgba", "0.2 0.2 0.2 1".into())]);
    x.close();
    x.empty("link", &[("name", "torso".into())]);
    for a in &spec.arms {
        urdf_arm(&mut x, a, &spec.cfg);
    }
    if spec.scene {
        let (centre, half) = table_slab(&spec.cfg.layout);
        urdf_fixed_box(&mut x, "table", &centre, &(half * 2.0));
        let l = &spec.cfg.layout;
        let start = Vec3::new(l.box_start[0], l.box_start[1], l.resting_z());
        urdf_fixed_box(&mut x, "box", &start, &Vec3::from(l.box_size));
    }
    x.close();
    Ok(x.text)
}

fn urdf_arm(x: &mut Xml, a: &ArmSpec, cfg: &TransferConfig) {
    let p = a.prefix;
    let l = a.arm.lengths();
    let base = format!("{p}_shoulder");
    x.empty("link", &[("name", base.clone())]);
    urdf_joint(
        x,
        &format!("{p}_mount"),
        "fixed",
        "torso",
        &base,
        &a.shoulder,
    );
    // The offset of joint i from the previous link's frame.
    let origins = [0.0, 0.0, 0.0, l[0], l[1], 0.0, 0.0].map(down);
    let mut parent = base;
    for (i, origin) in origins.iter().enumerate() {
        let child = format!("{p}_link{}", i + 1);
        x.open("link", &[("name", child.clone())]);
        if let Some(k) = segment_of_link(i) {
            urdf_segment(x, a, k);
        }
        x.close();
        let kind = if a.range(i).is_some() {
            "revolute"
        } else {
            "continuous"
        };
        x.open(
            "joint",
            &[
                ("name", format!("{p}_joint{}", i + 1)),
                ("type", kind.into()),
            ],
        );
        x.empty("parent", &[("link", parent)]);
        x.empty("child", &[("link", child.clone())]);
        x.empty("origin", &[("xyz", vec3(origin)), ("rpy", "0 0 0".into())]);
        x.empty("axis", &[("xyz", vec3(&a.axes[i]))]);
        let mut limit = vec![
            ("effort", num(cfg.servo.torque_limit[i])),
            ("velocity", num(a.arm.rates()[i])),
        ];
        if let Some((lo, hi)) = a.range(i) {
            limit.splice(0..0, [("lower", num(lo)), ("upper", num(hi))]);
        }
        x.empty("limit", &limit);
        x.close();
        parent = child;
    }
    let hand = format!("{p}_hand");
    x.empty("link", &[("name", hand.clone())]);
    urdf_joint(
        x,
        &format!("{p}_prehension"),
        "fixed",
        &parent,
        &hand,
        &down(l[2]),
    );
}

/// `(0, 0, -d)`: `d` down a link at the zero posture.
fn down(d: f64) -> Vec3 {
    Vec3::new(0.0, 0.0, -d)
}

/// Segment `k`'s (upper arm, forearm, hand) inertial, its cylinder and,
/// on the hand, the pad.
fn urdf_segment(x: &mut Xml, a: &ArmSpec, k: usize) {
    x.open("inertial", &[]);
    x.empty("origin", &[("xyz", vec3(&down(a.com_depth(k))))]);
    x.empty("mass", &[("value", num(a.arm.masses()[k]))]);
    let i = a.inertia[k];
    let zero = || "0".to_string();
    x.empty(
        "inertia",
        &[
            ("ixx", num(i.x)),
            ("ixy", zero()),
            ("ixz", zero()),
            ("iyy", num(i.y)),
            ("iyz", zero()),
            ("izz", num(i.z)),
        ],
    );
    x.close();
    let (top, bottom) = a.capsule(k);
    let cylinder = [
        ("radius", num(LINK_RADIUS[k])),
        ("length", num(top.z - bottom.z)),
    ];
    urdf_shape(
        x,
        &((top + bottom) * 0.5),
        "cylinder",
        &cylinder,
        Some("link"),
    );
    if k == 2 {
        let size = Vec3::new(PAD_THICKNESS, 2.0 * PAD_HALF_SIDE, 2.0 * PAD_HALF_SIDE);
        urdf_shape(
            x,
            &a.pad_centre(),
            "box",
            &[("size", vec3(&size))],
            Some("pad"),
        );
    }
}

/// A `<visual>` and a `<collision>` of one shape at `origin`.
fn urdf_shape(
    x: &mut Xml,
    origin: &Vec3,
    shape: &str,
    attrs: &[(&str, String)],
    material: Option<&str>,
) {
    for tag in ["visual", "collision"] {
        x.open(tag, &[]);
        x.empty("origin", &[("xyz", vec3(origin))]);
        x.open("geometry", &[]);
        x.empty(shape, attrs);
        x.close();
        if let (Some(m), "visual") = (material, tag) {
            x.empty("material", &[("name", m.into())]);
        }
        x.close();
    }
}

fn urdf_joint(x: &mut Xml, name: &str, kind: &str, parent: &str, child: &str, at: &Vec3) {
    x.open("joint", &[("name", name.into()), ("type", kind.into())]);
    x.empty("parent", &[("link", parent.into())]);
    x.empty("child", &[("link", child.into())]);
    x.empty("origin", &[("xyz", vec3(at)), ("rpy", "0 0 0".into())]);
    x.close();
}

/// A fixed link `name`: a box of `size` centred at `centre` in R.
fn urdf_fixed_box(x: &mut Xml, name: &str, centre: &Vec3, size: &Vec3) {
    x.open("link", &[("name", name.into())]);
    urdf_shape(x, &Vec3::zeros(), "box", &[("size", vec3(size))], None);
    x.close();
    urdf_joint(x, &format!("{name}_fixed"), "fixed", "torso", name, centre);
}

/// The segment (0 upper arm, 1 forearm, 2 hand) that link `i` (0-based:
/// the link after joint `i + 1`) carries, if any.
fn segment_of_link(i: usize) -> Option<usize> {
    match i {
        2 => Some(0),
        3 => Some(1),
        6 => Some(2),
        _ => None,
    }
}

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
        mjcf_arm(&mut x, a);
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
        mjcf_keyframes(&mut x, &spec)?;
    }
    x.close();
    Ok(x.text)
}

fn mjcf_arm(x: &mut Xml, a: &ArmSpec) {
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
        x.empty(
            "inertial",
            &[
                ("pos", vec3(&down(a.com_depth(k)))),
                ("mass", num(a.arm.masses()[k])),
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
    geom(
        x,
        Contact::Pad,
        vec![
            ("name", format!("{p}_pad")),
            ("type", "box".into()),
            ("pos", vec3(&a.pad_centre())),
            ("size", vec3(&half)),
            ("rgba", "0.2 0.2 0.2 1".into()),
            ("friction", "1".into()),
        ],
    );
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
fn mjcf_keyframes(x: &mut Xml, spec: &Spec) -> Result<(), SimError> {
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
        let q = approach[crate::world::arm_index(a.side)];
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

/// A number as Rust's shortest round-trip decimal (exact on reading).
fn num(v: f64) -> String {
    // "-0" would read back the same, but is noise in a file meant to be read.
    if v == 0.0 { "0".into() } else { format!("{v}") }
}

fn vec3(v: &Vec3) -> String {
    format!("{} {} {}", num(v.x), num(v.y), num(v.z))
}

/// A small indenting XML writer: the exports use only fixed names and
/// numbers, so nothing needs escaping.
#[derive(Default)]
struct Xml {
    text: String,
    open: Vec<&'static str>,
}

impl Xml {
    fn indent(&mut self) {
        for _ in 0..self.open.len() {
            self.text.push_str("  ");
        }
    }
    fn line(&mut self, s: &str) {
        self.indent();
        self.text.push_str(s);
        self.text.push('\n');
    }
    fn comment(&mut self, s: &str) {
        debug_assert!(!s.contains("--"), "XML forbids -- in a comment");
        self.line(&format!("<!--{s}-->"));
    }
    fn tag(&mut self, name: &str, attrs: &[(&str, String)], end: &str) {
        self.indent();
        self.text.push('<');
        self.text.push_str(name);
        for (k, v) in attrs {
            let _ = write!(self.text, " {k}=\"{v}\"");
        }
        self.text.push_str(end);
        self.text.push('\n');
    }
    fn open(&mut self, name: &'static str, attrs: &[(&str, String)]) {
        self.tag(name, attrs, ">");
        self.open.push(name);
    }
    fn empty(&mut self, name: &str, attrs: &[(&str, String)]) {
        self.tag(name, attrs, "/>");
    }
    fn close(&mut self) {
        if let Some(name) = self.open.pop() {
            self.line(&format!("</{name}>"));
        }
    }
}

#[cfg(test)]
mod tests {
    //! The exports as XML: well formed, one tree, and the core's numbers
    //! exactly. (The Python tests load them in Pinocchio and MuJoCo.)
    use super::*;
    use std::collections::HashSet;

    fn all() -> Vec<(ExportFormat, ExportOptions, String)> {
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

    fn nums(s: &str) -> Vec<f64> {
        s.split_whitespace().map(|t| t.parse().unwrap()).collect()
    }

    fn named<'a>(doc: &'a roxmltree::Document, tag: &str, name: &str) -> roxmltree::Node<'a, 'a> {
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
    fn urdf_is_one_tree_rooted_at_the_torso() {
        for (format, opts, text) in all() {
            if format != ExportFormat::Urdf {
                continue;
            }
            let doc = roxmltree::Document::parse(&text).unwrap();
            let links: HashSet<_> = doc
                .descendants()
                .filter(|n| {
                    n.has_tag_name("link") && n.parent().is_some_and(|p| p.has_tag_name("robot"))
                })
                .map(|n| n.attribute("name").unwrap())
                .collect();
            let mut children = HashSet::new();
            for j in doc.descendants().filter(|n| n.has_tag_name("joint")) {
                let end = |tag| {
                    j.children()
                        .find(|c| c.has_tag_name(tag))
                        .and_then(|c| c.attribute("link"))
                        .unwrap()
                };
                assert!(links.contains(end("parent")), "{opts:?}");
                assert!(
                    children.insert(end("child")),
                    "{opts:?}: a link with two parents"
                );
            }
            // Every link but the root is some joint's child: one tree.
            let roots: Vec<_> = links.difference(&children).collect();
            assert_eq!(roots, [&"torso"], "{opts:?}");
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
    fn numbers_read_back_exactly() {
        for v in [
            0.63,
            -1.0471975511965976,
            1e-300,
            6.02e23,
            -0.0,
            1.0 / 3.0,
            f64::MAX,
        ] {
            let back: f64 = num(v).parse().unwrap();
            assert_eq!(back, v);
        }
        assert_eq!(num(-0.0), "0");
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
