//! `melarm fk`, `melarm ik` and `melarm torques`: the kinematics and
//! statics queries of one arm, printed as text or JSON.

use clap::{Args, ValueEnum};
use melarm_core::transfer::Grasp;
use melarm_core::{
    Arm, IkSolution, Joints, Mat3, Side, Swivel, Target, Vec3, external_torques, fk,
    gravity_torques, ik,
};
use melarm_sim::SimError;
use serde::Serialize;

use crate::error::ToolError;
use crate::options::{parse_joints, parse_vec3};

/// Which arm a query is about: MELARM's (Table 1, right or left), or any
/// S-R-S arm of a URDF file.
#[derive(Debug, Args)]
struct ArmSource {
    /// Which arm (with --urdf: the file's arm, or its mirror image across
    /// the base frame's x = 0 plane).
    #[arg(long, value_enum, default_value = "right")]
    arm: ArmArg,
    /// The arm of a URDF file instead of MELARM's: the seven revolute
    /// joints from --base to --tip, spherical-revolute-spherical (the KUKA
    /// iiwa and its kin). Points and frames are then in the base link's
    /// frame, the tool frame is the tip link's, the angles are the file's.
    #[arg(long, value_name = "FILE")]
    urdf: Option<std::path::PathBuf>,
    /// With --urdf: the base link (default: the file's root link).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    base: Option<String>,
    /// With --urdf: the tip link (default: the one leaf below the base).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    tip: Option<String>,
    /// With --urdf: gravity along -z of the base link, m/s^2 (a URDF has
    /// none).
    #[arg(long, default_value_t = melarm_core::STANDARD_GRAVITY, requires = "urdf")]
    gravity: f64,
}

impl ArmSource {
    /// The arm, and the side it is.
    fn load(&self) -> Result<(Arm, Side), ToolError> {
        let side: Side = self.arm.into();
        let Some(path) = &self.urdf else {
            return Ok((Arm::melarm(side), side));
        };
        let opts = melarm_urdf::UrdfOptions {
            base: self.base.clone(),
            tip: self.tip.clone(),
            gravity: self.gravity,
        };
        let arm = melarm_urdf::arm_from_urdf(path, &opts)?;
        Ok((arm.with_side(side), side))
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ArmArg {
    Right,
    Left,
}

impl From<ArmArg> for Side {
    fn from(a: ArmArg) -> Side {
        match a {
            ArmArg::Right => Side::Right,
            ArmArg::Left => Side::Left,
        }
    }
}

fn angles(q: &Joints, deg: bool) -> Joints {
    if deg { q.map(f64::to_radians) } else { *q }
}

/// `v` as printed with `decimals` decimals, without a minus sign on a
/// value that prints as zero (`-0.000` reads as a sign that means
/// something).
fn tidy(v: f64, decimals: i32) -> f64 {
    if (v * 10f64.powi(decimals)).round() == 0.0 {
        0.0
    } else {
        v
    }
}

fn arm_name(s: Side) -> &'static str {
    match s {
        Side::Right => "right",
        Side::Left => "left",
    }
}

fn v3(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn print_json<T: Serialize>(v: &T) -> Result<(), ToolError> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct FkArgs {
    /// Seven joint angles t1,...,t7 (radians, or degrees with --deg).
    #[arg(value_parser = parse_joints, allow_hyphen_values = true)]
    q: Joints,
    #[command(flatten)]
    source: ArmSource,
    /// Angles in degrees.
    #[arg(long)]
    deg: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct FkOut {
    arm: &'static str,
    q_rad: [f64; 7],
    elbow: [f64; 3],
    wrist: [f64; 3],
    hand: [f64; 3],
    hand_rotation_columns: [[f64; 3]; 3],
    within_limits: bool,
}

pub(super) fn run_fk(a: &FkArgs) -> Result<i32, ToolError> {
    let (arm, side) = a.source.load()?;
    let q = angles(&a.q, a.deg);
    let p = fk(&arm, &q)?;
    let out = FkOut {
        arm: arm_name(side),
        q_rad: q.into(),
        elbow: v3(&p.elbow),
        wrist: v3(&p.wrist),
        hand: v3(&p.hand),
        hand_rotation_columns: [0, 1, 2].map(|c| v3(&p.hand_rotation.column(c).into_owned())),
        within_limits: melarm_core::within_limits(&arm, &q),
    };
    if a.json {
        print_json(&out)?;
    } else {
        if arm.is_chain() {
            println!("{} arm of the URDF, base link frame (m):", out.arm);
        } else {
            println!("{} arm, shoulder frame (m):", out.arm);
        }
        println!(
            "  elbow {:>9.4} {:>9.4} {:>9.4}",
            tidy(out.elbow[0], 4),
            tidy(out.elbow[1], 4),
            tidy(out.elbow[2], 4)
        );
        println!(
            "  wrist {:>9.4} {:>9.4} {:>9.4}",
            tidy(out.wrist[0], 4),
            tidy(out.wrist[1], 4),
            tidy(out.wrist[2], 4)
        );
        println!(
            "  hand  {:>9.4} {:>9.4} {:>9.4}",
            tidy(out.hand[0], 4),
            tidy(out.hand[1], 4),
            tidy(out.hand[2], 4)
        );
        if arm.is_chain() {
            println!("  tool rotation (rows; its columns are the tip link's x, y, z axes):");
        } else {
            println!("  hand rotation K (rows; its columns are the hand's x, y, z axes):");
        }
        for r in p.hand_rotation.row_iter() {
            println!(
                "        {:>9.4} {:>9.4} {:>9.4}",
                tidy(r[0], 4),
                tidy(r[1], 4),
                tidy(r[2], 4)
            );
        }
        if arm.is_chain() {
            println!("  within the URDF's limits: {}", out.within_limits);
        } else {
            println!("  within Table 1 limits: {}", out.within_limits);
        }
    }
    Ok(0)
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct IkArgs {
    /// Prehension point X,Y,Z in the arm's shoulder frame (with --urdf: the
    /// tool point in the base link's frame), metres.
    #[arg(value_parser = parse_vec3, allow_hyphen_values = true)]
    point: Vec3,
    #[command(flatten)]
    source: ArmSource,
    /// The hand points forward and this many degrees below the horizontal,
    /// its x axis along i (the transfer's kind of grasp; the default
    /// transfer's hands point 35 degrees down).
    #[arg(
        long,
        default_value_t = 45.0,
        allow_hyphen_values = true,
        conflicts_with = "rpy"
    )]
    pitch: f64,
    /// The tool frame's orientation as URDF's roll, pitch and yaw about the
    /// base link's fixed x, y, z axes, degrees (default with --urdf:
    /// 0,0,0, the tool frame parallel to the base link's).
    #[arg(long, value_name = "R,P,Y", value_parser = parse_vec3, allow_hyphen_values = true)]
    rpy: Option<Vec3>,
    /// Print the angles (joints, swivel, feasible arcs) in degrees instead
    /// of radians; the point stays in metres and --pitch is always in
    /// degrees (the JSON output has both units either way).
    #[arg(long)]
    deg: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Also print the exact feasible swivel arcs and every IK solution
    /// (both elbow branches, the shoulder's second branch, the wrist flip)
    /// at the chosen swivel, each flagged within the limits or not.
    #[arg(long)]
    all: bool,
}

#[derive(Serialize)]
struct IkOut {
    arm: &'static str,
    point: [f64; 3],
    /// The hand's pitch (MELARM's arms without --rpy).
    #[serde(skip_serializing_if = "Option::is_none")]
    pitch_deg: Option<f64>,
    /// The tool frame's roll, pitch and yaw (--rpy, or a URDF arm's
    /// default 0, 0, 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    rpy_deg: Option<[f64; 3]>,
    /// The URDF file of the arm (--urdf).
    #[serde(skip_serializing_if = "Option::is_none")]
    urdf: Option<String>,
    q_rad: [f64; 7],
    q_deg: [f64; 7],
    swivel_rad: f64,
    elbow: [f64; 3],
    wrist: [f64; 3],
    /// With `--all`: the feasible swivel arcs `[start, end]`, radians.
    #[serde(skip_serializing_if = "Option::is_none")]
    feasible_swivels_rad: Option<Vec<[f64; 2]>>,
    /// With `--all`: every solution at the swivel.
    #[serde(skip_serializing_if = "Option::is_none")]
    solutions: Option<Vec<SolutionOut>>,
}

#[derive(Serialize)]
struct SolutionOut {
    q_rad: [f64; 7],
    within_limits: bool,
}

pub(super) fn run_ik(a: &IkArgs) -> Result<i32, ToolError> {
    let (arm, side) = a.source.load()?;
    let k = match (a.rpy, arm.is_chain()) {
        (Some(rpy), _) => rpy_rotation(&rpy)?,
        (None, true) => Mat3::identity(),
        (None, false) => hand_rotation(side, a.pitch)?,
    };
    let sol = solve_ik(&arm, side, &a.point, &k)?;
    let mut out = IkOut {
        arm: arm_name(side),
        point: v3(&a.point),
        pitch_deg: (a.rpy.is_none() && !arm.is_chain()).then_some(a.pitch),
        rpy_deg: match (a.rpy, arm.is_chain()) {
            (Some(r), _) => Some(v3(&r)),
            (None, true) => Some([0.0; 3]),
            (None, false) => None,
        },
        urdf: a.source.urdf.as_ref().map(|p| p.display().to_string()),
        q_rad: sol.q.into(),
        q_deg: sol.q.map(f64::to_degrees).into(),
        swivel_rad: sol.swivel,
        elbow: v3(&sol.elbow),
        wrist: v3(&sol.wrist),
        feasible_swivels_rad: None,
        solutions: None,
    };
    if a.all {
        add_every_solution(&mut out, &arm, &a.point, &k)?;
    }
    if a.json {
        print_json(&out)?;
    } else {
        print_ik(&out, a.deg);
    }
    Ok(0)
}

/// The rotation of `--rpy` (degrees, URDF's fixed-axis roll, pitch, yaw).
fn rpy_rotation(rpy: &Vec3) -> Result<Mat3, ToolError> {
    if let Some(v) = rpy.iter().find(|v| !(v.is_finite() && v.abs() <= 360.0)) {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name: "--rpy",
            value: *v,
            reason: "each angle must be finite and within [-360, 360] degrees",
        }));
    }
    let r = rpy.map(f64::to_radians);
    Ok(melarm_core::rot_z(r.z) * melarm_core::rot_y(r.y) * melarm_core::rot_x(r.x))
}

/// The hand's rotation `--pitch` asks for: pointing forward and
/// `pitch_deg` below the horizontal, its x axis along i (the right hand's;
/// mirrored for the left), or the error of a pitch out of [-90, 90].
fn hand_rotation(side: Side, pitch_deg: f64) -> Result<Mat3, ToolError> {
    if !(pitch_deg.is_finite() && pitch_deg.abs() <= 90.0) {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name: "--pitch",
            value: pitch_deg,
            reason: "must be finite and within [-90, 90] degrees",
        }));
    }
    let k = Grasp::pointing(0.4, pitch_deg.to_radians()).right_hand_in_box;
    Ok(if side == Side::Left {
        melarm_core::mirror_rotation(&k)
    } else {
        k
    })
}

/// The lowest feasible elbow reaching `p` with rotation `k`, or the
/// refusal naming the arm, the point and where the binding limit was taken.
fn solve_ik(arm: &Arm, side: Side, p: &Vec3, k: &Mat3) -> Result<IkSolution, ToolError> {
    ik(arm, Target::Hand, p, k, Swivel::LOWEST_FEASIBLE).map_err(|cause| ToolError::Ik {
        arm: arm_name(side),
        x: p.x,
        y: p.y,
        z: p.z,
        cause,
        swivel: binding_swivel(arm, p, k, &cause),
    })
}

/// `--all`: the exact feasible swivel arcs and every solution at the
/// chosen swivel, added to `out`.
fn add_every_solution(out: &mut IkOut, arm: &Arm, p: &Vec3, k: &Mat3) -> Result<(), ToolError> {
    let sets = melarm_core::feasible_swivels(arm, Target::Hand, p, Some(k), 0.0)?;
    out.feasible_swivels_rad = Some(sets.union.arcs().iter().map(|x| [x.start, x.end]).collect());
    let all = melarm_core::ik_all(arm, Target::Hand, p, k, out.swivel_rad)?;
    out.solutions = Some(
        all.as_slice()
            .iter()
            .map(|c| SolutionOut {
                q_rad: c.q.into(),
                within_limits: c.within_limits,
            })
            .collect(),
    );
    Ok(())
}

/// `melarm ik`'s text output: the angles in degrees with `deg`, else in
/// radians.
fn print_ik(out: &IkOut, deg: bool) {
    let q = if deg { out.q_deg } else { out.q_rad };
    let unit = if deg { "deg" } else { "rad" };
    let frame = match &out.urdf {
        Some(f) => format!(
            "the arm of {f}, tool at {:?} m (base link frame)",
            out.point
        ),
        None => format!("{} arm, hand at {:?} m", out.arm, out.point),
    };
    match (out.pitch_deg, out.rpy_deg) {
        (Some(p), _) => println!("{frame}, pitch {p} deg:"),
        (None, Some(r)) => println!("{frame}, roll/pitch/yaw {r:?} deg:"),
        (None, None) => println!("{frame}:"),
    }
    println!(
        "  q ({unit}) = {}",
        q.iter()
            .map(|v| format!("{:.4}", tidy(*v, 4)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let ang = |v: f64| if deg { v.to_degrees() } else { v };
    println!("  swivel {:.4} {unit}", tidy(ang(out.swivel_rad), 4));
    if let Some(arcs) = &out.feasible_swivels_rad {
        println!(
            "  feasible swivels ({unit}): {}",
            arcs.iter()
                .map(|x| format!("[{:.4}, {:.4}]", tidy(ang(x[0]), 4), tidy(ang(x[1]), 4)))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if let Some(sols) = &out.solutions {
        println!("  every solution at this swivel ({unit}):");
        for s in sols {
            println!(
                "    {}  {}",
                s.q_rad
                    .iter()
                    .map(|v| format!("{:>8.4}", ang(*v)))
                    .collect::<Vec<_>>()
                    .join(" "),
                if s.within_limits {
                    "within limits"
                } else {
                    "outside the limits"
                }
            );
        }
    }
}

/// Where the lowest feasible elbow's binding limit was taken, for the
/// message of a failed `ik`: `None` when the joint is out of its range at
/// every swivel by itself (or the cause is not a joint limit), else the
/// swivel at which the arm comes closest to feasible. It repeats the
/// solver's own search (the joint alone, then the 720-point scan of the
/// circle) through the public API, and takes the scan point whose error is
/// exactly the solver's.
fn binding_swivel(arm: &Arm, p: &Vec3, k: &Mat3, cause: &melarm_core::Error) -> Option<f64> {
    let melarm_core::Error::JointLimit { joint, .. } = *cause else {
        return None;
    };
    // The joint alone is a MELARM-form arm's parameters with other limits;
    // a chain arm's message goes without the swivel.
    if arm.is_chain() {
        return None;
    }
    let lim = arm.limits()?;
    let j = usize::from(joint).checked_sub(1)?;
    // The joint alone: its limits kept, the others' wide open.
    let mut alone = melarm_core::JointLimits {
        lower: [-1e3; 7],
        upper: [1e3; 7],
    };
    alone.lower[j] = lim.lower[j];
    alone.upper[j] = lim.upper[j];
    let mut params = *arm.params();
    params.limits = Some(alone);
    let alone_arm = Arm::new(params).ok()?;
    let sets = melarm_core::feasible_swivels(&alone_arm, Target::Hand, p, Some(k), 0.0).ok()?;
    if sets.union.is_empty() {
        return None;
    }
    (0..720)
        .map(|i| -std::f64::consts::PI + (i as f64 + 0.5) * (std::f64::consts::PI / 360.0))
        .find(
            |&phi| matches!(ik(arm, Target::Hand, p, k, Swivel::Angle(phi)), Err(e) if e == *cause),
        )
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct TorquesArgs {
    /// Seven joint angles t1,...,t7 (radians, or degrees with --deg).
    #[arg(value_parser = parse_joints, allow_hyphen_values = true)]
    q: Joints,
    #[command(flatten)]
    source: ArmSource,
    /// A force FX,FY,FZ (newtons, shoulder frame; with --urdf, the base
    /// link's) applied at the hand (with --urdf, the tool point).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    force: Option<Vec3>,
    /// Angles in degrees.
    #[arg(long)]
    deg: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct TorquesOut {
    arm: &'static str,
    q_rad: [f64; 7],
    gravity_nm: [f64; 7],
    force_n: Option<[f64; 3]>,
    force_nm: Option<[f64; 7]>,
    total_nm: [f64; 7],
}

pub(super) fn run_torques(a: &TorquesArgs) -> Result<i32, ToolError> {
    let (arm, side) = a.source.load()?;
    let q = angles(&a.q, a.deg);
    let g = gravity_torques(&arm, &q)?;
    let f = match &a.force {
        Some(f) => Some(external_torques(&arm, &q, f)?),
        None => None,
    };
    let total = g + f.unwrap_or_default();
    let out = TorquesOut {
        arm: arm_name(side),
        q_rad: q.into(),
        gravity_nm: g.into(),
        force_n: a.force.as_ref().map(v3),
        force_nm: f.map(Into::into),
        total_nm: total.into(),
    };
    if a.json {
        print_json(&out)?;
    } else {
        println!(
            "{} arm, torques applied on the joints (N m, paper sign; an actuator holding \
             still supplies minus these):",
            out.arm
        );
        for i in 0..7 {
            match &out.force_nm {
                Some(fm) => println!(
                    "  t{}: gravity {:>9.3}  force {:>9.3}  total {:>9.3}",
                    i + 1,
                    tidy(out.gravity_nm[i], 3),
                    tidy(fm[i], 3),
                    tidy(out.total_nm[i], 3)
                ),
                None => println!("  t{}: {:>9.3}", i + 1, tidy(out.gravity_nm[i], 3)),
            }
        }
    }
    Ok(0)
}
