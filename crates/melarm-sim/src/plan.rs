//! The transfer's geometry, planned before anything moves: the grasp, the
//! slave's believed shoulder offset (the calibration error), the master's
//! box path, and the check that both arms can follow a stretch of box
//! poses within their limits without a branch jump. The same check refuses
//! a goal before a run ([`check_goal`]) and a streamed teleoperation target
//! while one runs.

use melarm_core::transfer::{BoxPose, DualArm, Grasp, grasp_targets};
use melarm_core::{Arm, Joints, Mat3, Short, Side, Swivel, Target, Vec3, ik};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::TransferConfig;
use crate::error::SimError;
use crate::world::sim_arm_model;

/// Largest joint change allowed between two path samples 2 mm apart before
/// the path is called discontinuous (a swivel jump), radians.
pub(crate) const MAX_SAMPLE_JUMP: f64 = 0.05;
/// Spacing of the samples along a checked path, metres.
pub(crate) const PATH_SAMPLE: f64 = 0.002;

/// The lowest feasible elbow for a hand pose.
pub(crate) fn solve(arm: &Arm, p: &Vec3, k: &Mat3) -> Result<Joints, melarm_core::Error> {
    ik(arm, Target::Hand, p, k, Swivel::LOWEST_FEASIBLE).map(|s| s.q)
}

/// The planned geometry of one transfer, in the arms' own frames.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Plan {
    pub grasp: Grasp,
    /// The slave's model of where the left shoulder is (true offset plus
    /// the calibration error).
    pub believed: DualArm,
    pub right_shoulder: Vec3,
    /// Box-centre waypoints in the robot frame: start, lifted, above the
    /// goal, goal.
    pub waypoints: [Vec3; 4],
    /// Box frame at the start.
    pub box_rotation: Mat3,
    pub calibration_offset: Vec3,
    /// Lowest box-centre height (resting on the table), metres.
    pub resting_z: f64,
    /// Arc length of the waypoints, metres.
    length: f64,
}

impl Plan {
    pub fn box_pose(&self, centre_r: &Vec3) -> BoxPose {
        BoxPose {
            center: centre_r - self.right_shoulder,
            rotation: self.box_rotation,
        }
    }
    /// Arc length of the path, metres (computed once, in [`plan`]).
    pub fn length(&self) -> f64 {
        self.length
    }
    /// The box-centre point at arc length `s` along the path.
    pub fn at(&self, mut s: f64) -> Vec3 {
        for w in self.waypoints.windows(2) {
            let d = (w[1] - w[0]).norm();
            if s <= d {
                return if d > 0.0 {
                    w[0] + (w[1] - w[0]) * (s / d)
                } else {
                    w[0]
                };
            }
            s -= d;
        }
        self.waypoints[3]
    }
}

/// Where a stretch of box poses cannot be followed.
#[derive(Debug, Clone, Copy)]
pub(crate) enum PathFault {
    /// No solution within the limits at this box-centre point (robot frame).
    Unreachable {
        arm: &'static str,
        at: Vec3,
        cause: melarm_core::Error,
    },
    /// The joint solution jumps between two samples.
    Jump {
        arm: &'static str,
        at: Vec3,
        joint: u8,
        jump_rad: f64,
    },
}

impl PathFault {
    /// A sentence, for the teleoperation event log.
    pub fn describe(&self) -> String {
        match self {
            PathFault::Unreachable { arm, at, cause } => format!(
                "the {arm} arm cannot hold the box at ({}, {}, {}) m: {cause}",
                Short(at.x),
                Short(at.y),
                Short(at.z)
            ),
            PathFault::Jump {
                arm,
                at,
                joint,
                jump_rad,
            } => format!(
                "the {arm} arm's joint {joint} would jump {} rad near \
                 ({}, {}, {}) m (the elbow changes branch)",
                Short(*jump_rad),
                Short(at.x),
                Short(at.y),
                Short(at.z)
            ),
        }
    }

    fn into_error(self, goal: &Vec3) -> SimError {
        match self {
            PathFault::Unreachable { arm, at, cause } => SimError::GoalUnreachable {
                x: goal.x,
                y: goal.y,
                z: goal.z,
                arm,
                px: at.x,
                py: at.y,
                pz: at.z,
                cause,
            },
            PathFault::Jump {
                arm,
                at,
                joint,
                jump_rad,
            } => SimError::PathDiscontinuous {
                x: goal.x,
                y: goal.y,
                z: goal.z,
                arm,
                px: at.x,
                py: at.y,
                pz: at.z,
                joint,
                jump_rad,
            },
        }
    }
}

/// Relative slack of the reach check: a wrist this close outside the
/// reachable shell is left to the inverse kinematics (which takes points
/// within 1e-12 of the boundary as on it).
const REACH_SLACK: f64 = 1e-9;

/// The length of `v` without overflow (a goal of 1e300 m is finite, and
/// so must be its distance).
fn safe_norm(v: &Vec3) -> f64 {
    let m = v.amax();
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * (v / m).norm()
}

/// Refuses a goal whose hand targets (the box held at the goal, nominal
/// geometry) put either wrist outside the shell its arm reaches, with the
/// distances a person needs to see why, before any path is walked.
fn check_reach(
    goal: &Vec3,
    right: &Arm,
    left: &Arm,
    truth: &DualArm,
    targets: &melarm_core::transfer::HandTargets,
    right_shoulder: &Vec3,
) -> Result<(), SimError> {
    let left_shoulder = right_shoulder + truth.left_shoulder;
    for (name, arm, p, k) in [
        (
            "right",
            right,
            &targets.right_position,
            &targets.right_rotation,
        ),
        ("left", left, &targets.left_position, &targets.left_rotation),
    ] {
        let wrist = p + k.column(2) * arm.lengths()[2];
        let d = safe_norm(&wrist);
        let (min, max) = arm.wrist_reach();
        if d > max * (1.0 + REACH_SLACK) || d < min - max * REACH_SLACK {
            return Err(SimError::GoalOutOfReach {
                x: goal.x,
                y: goal.y,
                z: goal.z,
                arm: name,
                distance_m: d,
                reach_m: max,
                min_reach_m: min,
                right_shoulder_m: safe_norm(&(goal - right_shoulder)),
                left_shoulder_m: safe_norm(&(goal - left_shoulder)),
            });
        }
    }
    Ok(())
}

/// Checks that both arms can follow `n + 1` samples `pose_at(k, n)`, each
/// giving the box centre (robot frame) and the two hand targets (right in
/// S, left in S'): a lowest-feasible solution within the limits at every
/// sample, and no joint moving more than [`MAX_SAMPLE_JUMP`] between two.
pub(crate) fn check_samples(
    right: &Arm,
    left: &Arm,
    n: usize,
    mut pose_at: impl FnMut(usize, usize) -> (Vec3, [(Vec3, Mat3); 2]),
) -> Result<(), PathFault> {
    let mut prev: Option<(Joints, Joints)> = None;
    for k in 0..=n {
        let (c, [(pr, kr), (pl, kl)]) = pose_at(k, n);
        let unreachable = |arm: &'static str, cause| PathFault::Unreachable { arm, at: c, cause };
        let qr = solve(right, &pr, &kr).map_err(|e| unreachable("right", e))?;
        let ql = solve(left, &pl, &kl).map_err(|e| unreachable("left", e))?;
        if let Some((a_r, a_l)) = prev {
            for (arm, a, b) in [("right", a_r, qr), ("left", a_l, ql)] {
                let d = a - b;
                let (j, jump) = d.iter().enumerate().fold((0, 0.0f64), |acc, (i, v)| {
                    if v.abs() > acc.1 { (i, v.abs()) } else { acc }
                });
                if jump > MAX_SAMPLE_JUMP {
                    return Err(PathFault::Jump {
                        arm,
                        at: c,
                        joint: (j + 1) as u8,
                        jump_rad: jump,
                    });
                }
            }
        }
        prev = Some((qr, ql));
    }
    Ok(())
}

/// Plans the transfer of `cfg` and checks the whole master path, both arms,
/// every 2 mm.
pub(crate) fn plan(cfg: &TransferConfig, right: &Arm, left: &Arm) -> Result<Plan, SimError> {
    let l = &cfg.layout;
    let grasp = Grasp::pointing(l.box_size[0], l.grasp_pitch);
    let truth = DualArm::with_separation(l.shoulder_separation);
    // The calibration direction: uniform on the sphere, from the seed.
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut dir = Vec3::zeros();
    while dir.norm() < 1e-6 {
        dir = Vec3::new(
            StandardNormal.sample(&mut rng),
            StandardNormal.sample(&mut rng),
            StandardNormal.sample(&mut rng),
        );
    }
    let offset = dir.normalize() * cfg.calibration_error;
    let believed = DualArm {
        left_shoulder: truth.left_shoulder + offset,
    };
    let start = Vec3::new(l.box_start[0], l.box_start[1], l.resting_z());
    let goal = Vec3::from(cfg.goal);
    if goal.z < l.resting_z() - 1e-9 {
        return Err(SimError::GoalBelowTable {
            z: goal.z,
            min_z: l.resting_z(),
        });
    }
    let lift = Vec3::new(0.0, 0.0, l.lift_height);
    let waypoints = [start, start + lift, goal + lift, goal];
    let p = Plan {
        grasp,
        believed,
        right_shoulder: Vec3::new(0.5 * l.shoulder_separation, 0.0, 0.0),
        length: waypoints.windows(2).map(|w| (w[1] - w[0]).norm()).sum(),
        waypoints,
        box_rotation: Mat3::identity(),
        calibration_offset: offset,
        resting_z: l.resting_z(),
    };
    // Pre-grasp poses (nominal geometry).
    let t0 = grasp_targets(&truth, &grasp, &p.box_pose(&start));
    let x = p.box_rotation.column(0).into_owned() * l.approach_clearance;
    solve(right, &(t0.right_position + x), &t0.right_rotation).map_err(|cause| {
        SimError::StartUnreachable {
            arm: "right",
            cause,
        }
    })?;
    solve(left, &(t0.left_position - x), &t0.left_rotation)
        .map_err(|cause| SimError::StartUnreachable { arm: "left", cause })?;
    // A goal beyond reach is refused as such (not by the first point of
    // the path where a joint limit happens to bind).
    let tg = grasp_targets(&truth, &grasp, &p.box_pose(&goal));
    check_reach(&goal, right, left, &truth, &tg, &p.right_shoulder)?;
    // The whole master path, both arms, every 2 mm, continuous.
    let len = p.length();
    let n = (len / PATH_SAMPLE).ceil().max(1.0) as usize;
    check_samples(right, left, n, |k, n| {
        let c = p.at(len * k as f64 / n as f64);
        let t = grasp_targets(&truth, &grasp, &p.box_pose(&c));
        (
            c,
            [
                (t.right_position, t.right_rotation),
                (t.left_position, t.left_rotation),
            ],
        )
    })
    .map_err(|f| f.into_error(&goal))?;
    Ok(p)
}

/// Checks a configuration and the whole master and slave path of its goal
/// (every 2 mm, within all joint limits, no branch jump) without
/// simulating: what [`crate::Transfer::new`] refuses, this refuses too.
///
/// # Errors
/// [`SimError::InvalidParameter`], [`SimError::GoalBelowTable`],
/// [`SimError::GoalOutOfReach`], [`SimError::GoalUnreachable`],
/// [`SimError::PathDiscontinuous`],
/// [`SimError::StartUnreachable`].
pub fn check_goal(cfg: &TransferConfig) -> Result<(), SimError> {
    cfg.validate()?;
    plan(cfg, &sim_arm_model(Side::Right), &sim_arm_model(Side::Left)).map(|_| ())
}
