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
    /// Which arm.
    #[arg(long, value_enum, default_value = "right")]
    arm: ArmArg,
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
    let side: Side = a.arm.into();
    let arm = Arm::melarm(side);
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
        println!("{} arm, shoulder frame (m):", out.arm);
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
        println!("  hand rotation K (rows; its columns are the hand's x, y, z axes):");
        for r in p.hand_rotation.row_iter() {
            println!(
                "        {:>9.4} {:>9.4} {:>9.4}",
                tidy(r[0], 4),
                tidy(r[1], 4),
                tidy(r[2], 4)
            );
        }
        println!("  within Table 1 limits: {}", out.within_limits);
    }
    Ok(0)
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct IkArgs {
    /// Prehension point X,Y,Z in the arm's shoulder frame, metres.
    #[arg(value_parser = parse_vec3, allow_hyphen_values = true)]
    point: Vec3,
    /// Which arm.
    #[arg(long, value_enum, default_value = "right")]
    arm: ArmArg,
    /// The hand points forward and this many degrees below the horizontal,
    /// its x axis along i (the transfer's kind of grasp; the default
    /// transfer's hands point 35 degrees down).
    #[arg(long, default_value_t = 45.0, allow_hyphen_values = true)]
    pitch: f64,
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
    pitch_deg: f64,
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
    let side: Side = a.arm.into();
    let arm = Arm::melarm(side);
    let k = hand_rotation(side, a.pitch)?;
    let sol = solve_ik(&arm, side, &a.point, &k)?;
    let mut out = IkOut {
        arm: arm_name(side),
        point: v3(&a.point),
        pitch_deg: a.pitch,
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
    println!(
        "{} arm, hand at {:?} m, pitch {} deg:",
        out.arm, out.point, out.pitch_deg
    );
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
    /// Which arm.
    #[arg(long, value_enum, default_value = "right")]
    arm: ArmArg,
    /// A force FX,FY,FZ (newtons, shoulder frame) applied at the hand.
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
    let side: Side = a.arm.into();
    let arm = Arm::melarm(side);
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
