//! The cooperative transfer of Section 4, run in the simulated world.
//!
//! 1. **Approach**: both hands go to pre-grasp poses outside the box's side
//!    faces (melarm-core IK, lowest feasible elbow).
//! 2. **Search**: each hand closes in along the box's x axis until its
//!    tactile pad reports contact; when both have, the vise grips close
//!    (a fixed joint between each hand and the box).
//! 3. **Transfer**: the master (right) steps its prehension point along the
//!    path (lift, carry, lower) by `Delta P` per master tick, regardless of
//!    force. The slave (left) aims at the nominal point that Eq 26 gives
//!    from the master's command through *its own* model of the shoulder
//!    offset (wrong by the calibration error), plus a correction from its
//!    torque sensors: force by least squares ([`estimate_force`]), gravity
//!    and the expected share of the box weight subtracted, then the guarded
//!    Eq 27 secant step ([`secant_correction`]) or an admittance law. Both
//!    hands keep their orientation, so the box keeps its own.
//! 4. **Place**: the master holds at the goal while the slave settles; the
//!    box error and tilt are measured. **Release**: the grips open and the
//!    hands back away.
//!
//! Eq 27 is read with the sign the reading notes give
//! (`d_{j+1} = -F_j / (F_j - F_{j-1}) d_j`) and applied once: the slave's
//! aim is `nominal + c_j` with `c_{j+1} = c_j + d_{j+1}`. The printed
//! recursion `Delta p'_{j+1} = Delta p'_j + d` keeps re-applying every past
//! correction in every later step, which integrates the force twice and
//! overshoots.
//!
//! Sensing, master stepping and slave correction are fixed-rate tasks on the
//! physics clock, as the CRS monitor ran them. The slave uses the mean of
//! the force estimates since its previous tick, which averages the sensor
//! noise over the sensing ticks in between.

use std::time::Instant;

use melarm_core::transfer::{
    BoxPose, DualArm, Grasp, SecantGuard, grasp_targets, secant_correction,
};
use melarm_core::{
    Arm, Joints, Mat3, STANDARD_GRAVITY, Side, Swivel, Target, Vec3, estimate_force, fk,
    gravity_torques, ik, joint_axes,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::config::{ForceEstimator, SlaveMode, TransferConfig, steps_per_tick};
use crate::error::SimError;
use crate::world::{World, sim_arm_model};

/// The procedure's phases, in order. The log stores them as their number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// 0: hands to the pre-grasp poses.
    Approach = 0,
    /// 1: hands closing in until tactile contact.
    Search = 1,
    /// 2: the master steps toward the goal, the slave follows.
    Transfer = 2,
    /// 3: holding at the goal while the box settles.
    Place = 3,
    /// 4: grips open, hands back away.
    Release = 4,
    /// 5: finished.
    Done = 5,
}

impl Phase {
    /// Lower-case name, as in the summary.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Approach => "approach",
            Phase::Search => "search",
            Phase::Transfer => "transfer",
            Phase::Place => "place",
            Phase::Release => "release",
            Phase::Done => "done",
        }
    }
}

/// Why a transfer stopped before it finished (it stopped safely: the log
/// is kept up to that moment).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FailureReason {
    /// The internal force exceeded [`crate::SafetyLimits::max_internal_force`].
    InternalForceLimit {
        /// The internal force magnitude, newtons.
        force_n: f64,
        /// The limit, newtons.
        limit_n: f64,
    },
    /// A grip had to transmit more than its capacity: the box slips.
    GripSlip {
        /// `"right"` or `"left"`.
        arm: String,
        /// The grip force magnitude, newtons.
        force_n: f64,
        /// The capacity, newtons.
        limit_n: f64,
    },
    /// A measured joint passed its Table 1 limit (plus margin), or the
    /// slave's corrected aim has no solution within the limits.
    JointLimit {
        /// `"right"` or `"left"`.
        arm: String,
        /// Joint number 1-7 (0 when the IK could not name one).
        joint: u8,
        /// The angle, radians (NaN-free: 0 when unknown).
        value_rad: f64,
    },
    /// The box tilted more than [`crate::SafetyLimits::max_tilt_deg`].
    BoxTilt {
        /// Tilt, degrees.
        tilt_deg: f64,
    },
    /// The search closed the hands past the box faces without contact.
    NoContact {
        /// `"right"` or `"left"`.
        arm: String,
    },
    /// The procedure did not finish within the configured duration.
    Timeout {
        /// The phase it was in.
        phase: Phase,
    },
    /// The physics state became non-finite.
    NonFinite,
}

impl std::fmt::Display for FailureReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FailureReason::InternalForceLimit { force_n, limit_n } => write!(
                f,
                "internal force {force_n:.1} N exceeded the limit {limit_n:.1} N"
            ),
            FailureReason::GripSlip {
                arm,
                force_n,
                limit_n,
            } => write!(
                f,
                "box slipping: the {arm} grip carried {force_n:.1} N, more than its {limit_n:.1} N"
            ),
            FailureReason::JointLimit {
                arm,
                joint,
                value_rad,
            } => write!(
                f,
                "joint limit: {arm} arm joint {joint} at {:.2} deg is outside its range",
                value_rad.to_degrees()
            ),
            FailureReason::BoxTilt { tilt_deg } => {
                write!(f, "box tilted {tilt_deg:.2} deg, more than allowed")
            }
            FailureReason::NoContact { arm } => {
                write!(
                    f,
                    "search: the {arm} hand passed the box face without contact"
                )
            }
            FailureReason::Timeout { phase } => write!(
                f,
                "timeout: still in the {} phase at the end of the duration",
                phase.name()
            ),
            FailureReason::NonFinite => write!(f, "the physics state became non-finite"),
        }
    }
}

/// The summary of one transfer (the `summary.json` of the command line).
///
/// Everything but `wall_time_s` and `real_time_factor` is a deterministic
/// function of the configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransferSummary {
    /// Whether the box reached the goal within tolerance, level, without a
    /// failure.
    pub success: bool,
    /// The last phase entered.
    pub phase_reached: Phase,
    /// Why the transfer stopped early, as a sentence (`None` on success or
    /// when it finished out of tolerance).
    pub failure_reason: Option<String>,
    /// The same, structured.
    pub failure: Option<FailureReason>,
    /// Distance of the box centre from the goal at the end of the place
    /// phase (still gripped), metres; NaN-free: measured at the stop on a
    /// failure.
    pub box_goal_error_m: f64,
    /// Distance of the box centre from the goal after release, metres.
    pub box_final_error_m: f64,
    /// Largest angle between the box's up axis and the vertical from the
    /// grip on, degrees.
    pub box_tilt_max_deg: f64,
    /// Peak magnitude of the internal force `(f_r - f_l) / 2` over the
    /// transfer phase, newtons (ground truth from the grip joints).
    pub internal_force_peak_n: f64,
    /// RMS magnitude of the internal force over the transfer phase, newtons.
    pub internal_force_rms_n: f64,
    /// Mean share of the box weight carried by the slave over the transfer
    /// phase (vertical grip force over the weight).
    pub slave_load_share_mean: f64,
    /// Simulated time, seconds.
    pub sim_time_s: f64,
    /// Wall-clock time of the simulation, seconds (not deterministic).
    pub wall_time_s: f64,
    /// `sim_time_s / wall_time_s` (not deterministic).
    pub real_time_factor: f64,
    /// The seed.
    pub seed: u64,
    /// The slave's calibration error as a vector (its believed left
    /// shoulder minus the true one), metres.
    pub calibration_offset_m: [f64; 3],
    /// Goal of the box centre, robot frame, metres.
    pub goal: [f64; 3],
    /// Slave law.
    pub slave: SlaveMode,
    /// Calibration error magnitude, metres.
    pub calibration_error: f64,
    /// Torque sensor noise, N m.
    pub sensor_noise: f64,
    /// Box mass, kilograms.
    pub box_mass: f64,
    /// Longest simulated time, seconds.
    pub duration: f64,
    /// Number of log rows.
    pub log_rows: usize,
    /// Every parameter used.
    pub config: TransferConfig,
}

/// The per-tick log as columns (one `Vec<f64>` per column), for numpy.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransferLog {
    /// Column names, in order (see [`log_columns`]).
    pub names: Vec<String>,
    /// One vector per column, all of the same length.
    pub columns: Vec<Vec<f64>>,
}

impl TransferLog {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }
    /// A column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }
}

/// A finished (or safely stopped) transfer.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferOutcome {
    /// The summary.
    pub summary: TransferSummary,
    /// The log.
    pub log: TransferLog,
}

/// The log's column names, in order: `t`, `phase`, `q_right_1..7`,
/// `q_left_1..7` (measured, radians), `tau_left_1..7` (the slave's torque
/// readings, N m), `force_est_x/y/z` (the slave's estimated force, expected
/// load subtracted, S', newtons), `correction_x/y/z` (the slave's
/// accumulated correction, metres), `box_x/y/z` (robot frame, metres),
/// `box_roll/pitch/yaw` (radians, `R = Rz(yaw) Ry(pitch) Rx(roll)`),
/// `internal_x/y/z` (ground-truth internal force, newtons).
pub fn log_columns() -> Vec<String> {
    let mut v = vec!["t".to_string(), "phase".to_string()];
    for p in ["q_right", "q_left", "tau_left"] {
        for i in 1..=7 {
            v.push(format!("{p}_{i}"));
        }
    }
    for p in ["force_est", "correction", "box"] {
        for a in ["x", "y", "z"] {
            v.push(format!("{p}_{a}"));
        }
    }
    for a in ["roll", "pitch", "yaw"] {
        v.push(format!("box_{a}"));
    }
    for a in ["x", "y", "z"] {
        v.push(format!("internal_{a}"));
    }
    v
}

/// Roll, pitch, yaw of `r = Rz(yaw) Ry(pitch) Rx(roll)`, radians.
fn rpy(r: &Mat3) -> [f64; 3] {
    [
        r[(2, 1)].atan2(r[(2, 2)]),
        (-r[(2, 0)]).clamp(-1.0, 1.0).asin(),
        r[(1, 0)].atan2(r[(0, 0)]),
    ]
}

fn tilt_deg(r: &Mat3) -> f64 {
    r[(2, 2)].clamp(-1.0, 1.0).acos().to_degrees()
}

fn side_name(side: Side) -> &'static str {
    match side {
        Side::Right => "right",
        Side::Left => "left",
    }
}

fn solve(arm: &Arm, p: &Vec3, k: &Mat3) -> Result<Joints, melarm_core::Error> {
    ik(arm, Target::Hand, p, k, Swivel::LOWEST_FEASIBLE).map(|s| s.q)
}

/// The planned geometry of one transfer, in the arms' own frames.
struct Plan {
    grasp: Grasp,
    /// True and believed (by the slave) shoulder offsets.
    believed: DualArm,
    right_shoulder: Vec3,
    /// Box-centre waypoints in the robot frame.
    waypoints: [Vec3; 4],
    /// Box frame (kept).
    box_rotation: Mat3,
    calibration_offset: Vec3,
}

impl Plan {
    fn box_pose(&self, centre_r: &Vec3) -> BoxPose {
        BoxPose {
            center: centre_r - self.right_shoulder,
            rotation: self.box_rotation,
        }
    }
    fn length(&self) -> f64 {
        self.waypoints
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .sum()
    }
    /// The box-centre point at arc length `s` along the path.
    fn at(&self, mut s: f64) -> Vec3 {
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

/// Largest joint change allowed between two path samples 2 mm apart before
/// the path is called discontinuous (a swivel jump), radians.
const MAX_SAMPLE_JUMP: f64 = 0.05;
const PATH_SAMPLE: f64 = 0.002;

fn plan(cfg: &TransferConfig, right: &Arm, left: &Arm) -> Result<Plan, SimError> {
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
    let p = Plan {
        grasp,
        believed,
        right_shoulder: Vec3::new(0.5 * l.shoulder_separation, 0.0, 0.0),
        waypoints: [start, start + lift, goal + lift, goal],
        box_rotation: Mat3::identity(),
        calibration_offset: offset,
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
    // The whole master path, both arms, every 2 mm, continuous.
    let n = (p.length() / PATH_SAMPLE).ceil().max(1.0) as usize;
    let mut prev: Option<(Joints, Joints)> = None;
    for k in 0..=n {
        let c = p.at(p.length() * k as f64 / n as f64);
        let t = grasp_targets(&truth, &grasp, &p.box_pose(&c));
        let refuse = |arm: &'static str, cause: melarm_core::Error| SimError::GoalUnreachable {
            x: goal.x,
            y: goal.y,
            z: goal.z,
            arm,
            px: c.x,
            py: c.y,
            pz: c.z,
            cause,
        };
        let qr =
            solve(right, &t.right_position, &t.right_rotation).map_err(|e| refuse("right", e))?;
        let ql = solve(left, &t.left_position, &t.left_rotation).map_err(|e| refuse("left", e))?;
        if let Some((pr, pl)) = prev {
            for (arm, a, b) in [("right", pr, qr), ("left", pl, ql)] {
                let d = a - b;
                let (j, jump) = d.iter().enumerate().fold((0, 0.0f64), |acc, (i, v)| {
                    if v.abs() > acc.1 { (i, v.abs()) } else { acc }
                });
                if jump > MAX_SAMPLE_JUMP {
                    return Err(SimError::PathDiscontinuous {
                        x: goal.x,
                        y: goal.y,
                        z: goal.z,
                        arm,
                        px: c.x,
                        py: c.y,
                        pz: c.z,
                        joint: (j + 1) as u8,
                        jump_rad: jump,
                    });
                }
            }
        }
        prev = Some((qr, ql));
    }
    Ok(p)
}

/// Runs one transfer without writing files; see [`simulate_transfer_with`].
///
/// # Errors
/// As [`simulate_transfer_with`].
pub fn simulate_transfer(cfg: &TransferConfig) -> Result<TransferOutcome, SimError> {
    simulate_transfer_with(cfg, &mut |_| Ok(()))
}

/// Checks a configuration and the whole master and slave path of its goal
/// (every 2 mm, within all joint limits, no branch jump) without
/// simulating: what [`simulate_transfer`] refuses, this refuses too.
///
/// # Errors
/// [`SimError::InvalidParameter`], [`SimError::GoalBelowTable`],
/// [`SimError::GoalUnreachable`], [`SimError::PathDiscontinuous`],
/// [`SimError::StartUnreachable`].
pub fn check_goal(cfg: &TransferConfig) -> Result<(), SimError> {
    cfg.validate()?;
    plan(cfg, &sim_arm_model(Side::Right), &sim_arm_model(Side::Left)).map(|_| ())
}

/// Runs one transfer, calling `on_row` with every log row as it is made
/// (the command line writes and flushes it to `log.csv` there, so a
/// failure keeps the log up to that moment).
///
/// A transfer that fails while running (force or joint limit, slip, tilt,
/// timeout) is not an error: the outcome says `success: false` and why.
///
/// # Errors
/// [`SimError::InvalidParameter`] for a bad configuration;
/// [`SimError::GoalBelowTable`], [`SimError::GoalUnreachable`],
/// [`SimError::PathDiscontinuous`] or [`SimError::StartUnreachable`] when
/// the goal or the start is refused, before simulating; any error returned
/// by `on_row`.
pub fn simulate_transfer_with(
    cfg: &TransferConfig,
    on_row: &mut dyn FnMut(&[f64]) -> Result<(), SimError>,
) -> Result<TransferOutcome, SimError> {
    cfg.validate()?;
    let wall = Instant::now();
    let mut world = World::new(cfg)?;
    let right = world.arms[0].model;
    let left = world.arms[1].model;
    let plan = plan(cfg, &right, &left)?;
    let dt = cfg.physics.dt;
    let n_sense = steps_per_tick("rates.sensing", dt, cfg.rates.sensing)?;
    let n_master = steps_per_tick("rates.master", dt, cfg.rates.master)?;
    let n_slave = steps_per_tick("rates.slave", dt, cfg.rates.slave)?;
    let l = &cfg.layout;
    let weight = cfg.box_mass * STANDARD_GRAVITY;
    let share = cfg.slave.load_share;
    let guard = SecantGuard {
        max_step: cfg.slave.max_step,
        min_force_change: cfg.slave.min_force_change,
        compliance: cfg.slave.compliance,
        deadband: cfg.slave.deadband,
    };
    let x_b = plan.box_rotation.column(0).into_owned();
    let goal = Vec3::from(cfg.goal);

    // Approach targets: the master from the true box pose; the slave from
    // its own (believed) model of where it stands relative to the master.
    let start_pose = plan.box_pose(&plan.waypoints[0]);
    let nominal = grasp_targets(&plan.believed, &plan.grasp, &start_pose);
    let k_right = nominal.right_rotation;
    let k_left = nominal.left_rotation;
    let clearance = x_b * l.approach_clearance;
    let mut hand_r = nominal.right_position + clearance;
    let mut hand_l = nominal.left_position - clearance;
    let qa_r = solve(&right, &hand_r, &k_right).map_err(|cause| SimError::StartUnreachable {
        arm: "right",
        cause,
    })?;
    // The slave's pre-grasp pose comes through its own (possibly wrong)
    // model; a large calibration error can put it out of reach.
    let qa_l = solve(&left, &hand_l, &k_left)
        .map_err(|cause| SimError::StartUnreachable { arm: "left", cause })?;
    world.set_target(Side::Right, &qa_r);
    world.set_target(Side::Left, &qa_l);

    let mut names = log_columns();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut row = vec![0.0; names.len()];

    let mut phase = Phase::Approach;
    let mut phase_time = 0.0;
    let mut failure: Option<FailureReason> = None;
    let mut contact = [false, false];
    let mut travel = [0.0f64; 2];
    // Transfer state.
    let mut grip_r = Vec3::zeros();
    let mut s_path = 0.0;
    let mut master_cmd = Vec3::zeros();
    let mut correction = Vec3::zeros();
    let mut last_d = Vec3::zeros();
    let mut last_f: Option<Vec3> = None;
    let mut f_sum = Vec3::zeros();
    let mut f_count = 0u32;
    let mut force_est = Vec3::zeros();
    let mut internal = Vec3::zeros();
    // Figures.
    let mut tilt_max: f64 = 0.0;
    let mut peak: f64 = 0.0;
    let mut sq_sum = 0.0;
    let mut share_sum = 0.0;
    let mut n_transfer = 0usize;
    let mut goal_error = f64::NAN;
    let mut step: u64 = 0;
    let path_len = plan.length();
    let dp = cfg.speed / cfg.rates.master;
    let ds = cfg.search_speed / cfg.rates.master;

    loop {
        world.step();
        step += 1;
        phase_time += dt;
        let sense = step.is_multiple_of(n_sense);
        let master_tick = step.is_multiple_of(n_master);
        let slave_tick = step.is_multiple_of(n_slave);

        if sense {
            let q_r = world.joint_angles(Side::Right);
            let q_l = world.joint_angles(Side::Left);
            let tau_left = world.read_torques(Side::Left);
            let (bc, br) = world.box_pose();
            let finite = q_r
                .iter()
                .chain(q_l.iter())
                .chain(tau_left.iter())
                .all(|v| v.is_finite())
                && bc.iter().chain(br.iter()).all(|v| v.is_finite());
            if !finite {
                failure = Some(FailureReason::NonFinite);
            } else {
                // The slave's force estimate (the box's force on its hand,
                // in S'), with its expected share of the box weight
                // subtracted once gripped. Held symmetrically by two hands,
                // the weight loads each prehension point with a pure force
                // (the two lever arms' moments cancel through the box).
                let held = phase >= Phase::Transfer && phase <= Phase::Place;
                let expected = if held {
                    Vec3::new(0.0, 0.0, -share * weight)
                } else {
                    Vec3::zeros()
                };
                let est = match cfg.slave.estimator {
                    ForceEstimator::Force => {
                        estimate_force(&left, &q_l, &tau_left).map(|e| e.force)
                    }
                    ForceEstimator::Wrench => estimate_wrench(&left, &q_l, &tau_left).map(|w| w.0),
                };
                if let Ok(f) = est {
                    force_est = f - expected;
                    f_sum += force_est;
                    f_count += 1;
                }
                let f_r = world.grip_force(Side::Right);
                let f_l = world.grip_force(Side::Left);
                internal = (f_r - f_l) * 0.5;
                if phase >= Phase::Transfer {
                    tilt_max = tilt_max.max(tilt_deg(&br));
                }
                if phase == Phase::Transfer {
                    let m = internal.norm();
                    peak = peak.max(m);
                    sq_sum += m * m;
                    share_sum += f_l.z / weight;
                    n_transfer += 1;
                }
                // Safety stops while the box is held.
                if phase >= Phase::Transfer && phase <= Phase::Place && failure.is_none() {
                    let s = &cfg.safety;
                    if internal.norm() > s.max_internal_force {
                        failure = Some(FailureReason::InternalForceLimit {
                            force_n: internal.norm(),
                            limit_n: s.max_internal_force,
                        });
                    }
                    for (side, f) in [(Side::Right, f_r), (Side::Left, f_l)] {
                        if failure.is_none() && f.norm() > s.grip_capacity {
                            failure = Some(FailureReason::GripSlip {
                                arm: side_name(side).to_string(),
                                force_n: f.norm(),
                                limit_n: s.grip_capacity,
                            });
                        }
                    }
                    if failure.is_none() && tilt_deg(&br) > s.max_tilt_deg {
                        failure = Some(FailureReason::BoxTilt {
                            tilt_deg: tilt_deg(&br),
                        });
                    }
                }
                if failure.is_none() {
                    for (side, q, arm) in [(Side::Right, &q_r, &right), (Side::Left, &q_l, &left)] {
                        if let Some(lim) = arm.limits() {
                            let m = cfg.safety.joint_limit_margin;
                            if let Some(j) =
                                (0..7).find(|&j| q[j] < lim.lower[j] - m || q[j] > lim.upper[j] + m)
                            {
                                failure = Some(FailureReason::JointLimit {
                                    arm: side_name(side).to_string(),
                                    joint: (j + 1) as u8,
                                    value_rad: q[j],
                                });
                                break;
                            }
                        }
                    }
                }
                // Tactile sensing during the search.
                if phase == Phase::Search {
                    for (k, side) in [Side::Right, Side::Left].into_iter().enumerate() {
                        if world.pad_force(side) > cfg.sensors.tactile_threshold {
                            contact[k] = true;
                        }
                    }
                }
            }
            // The log row (NaN never reaches it: a non-finite state stops
            // the run before anything of it is written).
            if failure != Some(FailureReason::NonFinite) {
                row[0] = world.time;
                row[1] = phase as u8 as f64;
                row[2..9].copy_from_slice(q_r.as_slice());
                row[9..16].copy_from_slice(q_l.as_slice());
                row[16..23].copy_from_slice(tau_left.as_slice());
                row[23..26].copy_from_slice(force_est.as_slice());
                row[26..29].copy_from_slice(correction.as_slice());
                row[29..32].copy_from_slice(bc.as_slice());
                row[32..35].copy_from_slice(&rpy(&br));
                row[35..38].copy_from_slice(internal.as_slice());
                for (c, v) in columns.iter_mut().zip(row.iter()) {
                    c.push(*v);
                }
                on_row(&row)?;
            }
        }

        if failure.is_some() {
            break;
        }
        if world.time > cfg.duration {
            failure = Some(FailureReason::Timeout { phase });
            break;
        }

        match phase {
            Phase::Approach => {
                let settled = world.arms.iter().enumerate().all(|(k, a)| {
                    let q = world.joint_angles([Side::Right, Side::Left][k]);
                    (a.command - a.target).amax() < 1e-9 && (q - a.target).amax() < 5e-3
                });
                if settled && phase_time > 0.5 {
                    phase = Phase::Search;
                    phase_time = 0.0;
                }
            }
            Phase::Search => {
                if contact[0] && contact[1] {
                    world.grip(Side::Right);
                    world.grip(Side::Left);
                    // The box is now expected on the hands: feed its weight
                    // forward, split as the slave expects.
                    world.set_expected_load(
                        Side::Right,
                        Vec3::new(0.0, 0.0, -(1.0 - share) * weight),
                    );
                    world.set_expected_load(Side::Left, Vec3::new(0.0, 0.0, -share * weight));
                    grip_r = hand_r;
                    master_cmd = hand_r;
                    phase = Phase::Transfer;
                    phase_time = 0.0;
                    f_sum = Vec3::zeros();
                    f_count = 0;
                } else if master_tick {
                    for k in 0..2 {
                        if contact[k] {
                            continue;
                        }
                        travel[k] += ds;
                        if travel[k] > l.approach_clearance + 0.03 {
                            failure = Some(FailureReason::NoContact {
                                arm: side_name([Side::Right, Side::Left][k]).to_string(),
                            });
                        }
                    }
                    if !contact[0] {
                        hand_r -= x_b * ds;
                        match solve(&right, &hand_r, &k_right) {
                            Ok(q) => world.set_target(Side::Right, &q),
                            Err(e) => failure = Some(ik_failure(Side::Right, &e)),
                        }
                    }
                    if !contact[1] {
                        hand_l += x_b * ds;
                        match solve(&left, &hand_l, &k_left) {
                            Ok(q) => world.set_target(Side::Left, &q),
                            Err(e) => failure = Some(ik_failure(Side::Left, &e)),
                        }
                    }
                }
            }
            Phase::Transfer | Phase::Place => {
                if master_tick && phase == Phase::Transfer {
                    s_path = (s_path + dp).min(path_len);
                    master_cmd = grip_r + (plan.at(s_path) - plan.waypoints[0]);
                    match solve(&right, &master_cmd, &k_right) {
                        Ok(q) => world.set_target(Side::Right, &q),
                        Err(e) => failure = Some(ik_failure(Side::Right, &e)),
                    }
                }
                if slave_tick && f_count > 0 {
                    let f = f_sum / f_count as f64;
                    f_sum = Vec3::zeros();
                    f_count = 0;
                    let d = match cfg.slave.mode {
                        SlaveMode::OpenLoop => Vec3::zeros(),
                        SlaveMode::Secant => {
                            let prev = last_f.unwrap_or(f);
                            secant_correction(&guard, &f, &prev, &last_d)?
                        }
                        SlaveMode::Admittance => (f
                            * (1.0 / (cfg.rates.slave * cfg.slave.admittance_damping)))
                            .map(|v| v.clamp(-cfg.slave.max_step, cfg.slave.max_step)),
                    };
                    correction += d;
                    last_d = d;
                    last_f = Some(f);
                }
                if master_tick || slave_tick {
                    // Eq 26 read backwards through the slave's own model:
                    // the left hand belongs l0 along -x_B from the master's
                    // commanded point, expressed in S' as the slave believes.
                    let nominal_l = plan
                        .believed
                        .right_to_left(&(master_cmd - x_b * plan.grasp.width));
                    hand_l = nominal_l + correction;
                    match solve(&left, &hand_l, &k_left) {
                        Ok(q) => world.set_target(Side::Left, &q),
                        Err(e) => failure = Some(ik_failure(Side::Left, &e)),
                    }
                }
                if phase == Phase::Transfer && s_path >= path_len {
                    phase = Phase::Place;
                    phase_time = 0.0;
                }
                if phase == Phase::Place && phase_time > 1.0 {
                    goal_error = (world.box_pose().0 - goal).norm();
                    world.release();
                    world.set_expected_load(Side::Right, Vec3::zeros());
                    world.set_expected_load(Side::Left, Vec3::zeros());
                    hand_r = master_cmd + clearance;
                    hand_l += -clearance;
                    if let Ok(q) = solve(&right, &hand_r, &k_right) {
                        world.set_target(Side::Right, &q);
                    }
                    if let Ok(q) = solve(&left, &hand_l, &k_left) {
                        world.set_target(Side::Left, &q);
                    }
                    phase = Phase::Release;
                    phase_time = 0.0;
                }
            }
            Phase::Release => {
                if phase_time > 1.0 {
                    phase = Phase::Done;
                }
            }
            Phase::Done => {}
        }
        if phase == Phase::Done || failure.is_some() {
            break;
        }
    }

    let (bc, _) = world.box_pose();
    let final_error = (bc - goal).norm();
    if goal_error.is_nan() {
        goal_error = if final_error.is_finite() {
            final_error
        } else {
            f64::MAX
        };
    }
    let rms = if n_transfer > 0 {
        (sq_sum / n_transfer as f64).sqrt()
    } else {
        0.0
    };
    let success = failure.is_none()
        && phase == Phase::Done
        && goal_error <= cfg.goal_tolerance
        && tilt_max < cfg.tilt_tolerance_deg;
    let wall_time = wall.elapsed().as_secs_f64();
    let rows = columns.first().map_or(0, Vec::len);
    let summary = TransferSummary {
        success,
        phase_reached: phase,
        failure_reason: failure.as_ref().map(|f| f.to_string()).or_else(|| {
            (!success).then(|| {
                format!(
                    "out of tolerance: box {:.4} m from the goal (tolerance {:.4} m), tilt {:.2} deg \
                     (tolerance {:.2} deg)",
                    goal_error, cfg.goal_tolerance, tilt_max, cfg.tilt_tolerance_deg
                )
            })
        }),
        failure,
        box_goal_error_m: goal_error,
        box_final_error_m: if final_error.is_finite() { final_error } else { f64::MAX },
        box_tilt_max_deg: tilt_max,
        internal_force_peak_n: peak,
        internal_force_rms_n: rms,
        slave_load_share_mean: if n_transfer > 0 {
            share_sum / n_transfer as f64
        } else {
            0.0
        },
        sim_time_s: world.time,
        wall_time_s: wall_time,
        real_time_factor: if wall_time > 0.0 { world.time / wall_time } else { 0.0 },
        seed: cfg.seed,
        calibration_offset_m: plan.calibration_offset.into(),
        goal: cfg.goal,
        slave: cfg.slave.mode,
        calibration_error: cfg.calibration_error,
        sensor_noise: cfg.sensors.torque_noise,
        box_mass: cfg.box_mass,
        duration: cfg.duration,
        log_rows: rows,
        config: *cfg,
    };
    Ok(TransferOutcome {
        summary,
        log: TransferLog {
            names: std::mem::take(&mut names),
            columns,
        },
    })
}

/// The force and moment on the prehension point from the seven joint
/// torques: least squares of `[J_v; J_w]^T [F; M] = tau - T_g`, six unknowns
/// from seven torques. Separating the moment matters for a hand welded to a
/// box that another hand also holds: the grips exchange moments as well as
/// forces (how much is statically indeterminate), and a force-only fit reads
/// those moments as force.
///
/// # Errors
/// [`melarm_core::Error::NonFinite`] for non-finite inputs;
/// [`melarm_core::Error::Singular`] when the 6x6 normal matrix is singular.
pub fn estimate_wrench(
    arm: &Arm,
    q: &Joints,
    measured: &Joints,
) -> Result<(Vec3, Vec3), melarm_core::Error> {
    let g = gravity_torques(arm, q)?;
    let pose = fk(arm, q)?;
    let axes = joint_axes(arm, q)?;
    let mut j = nalgebra::SMatrix::<f64, 6, 7>::zeros();
    for i in 0..7 {
        let lin = axes.axes[i].cross(&(pose.hand - axes.points[i]));
        for r in 0..3 {
            j[(r, i)] = lin[r];
            j[(r + 3, i)] = axes.axes[i][r];
        }
    }
    let b = measured - g;
    let a = j * j.transpose();
    let x = a
        .cholesky()
        .ok_or(melarm_core::Error::Singular {
            kind: melarm_core::Singularity::RankDeficientJacobian,
        })?
        .solve(&(j * b));
    Ok((Vec3::new(x[0], x[1], x[2]), Vec3::new(x[3], x[4], x[5])))
}

fn ik_failure(side: Side, e: &melarm_core::Error) -> FailureReason {
    let (joint, value_rad) = match e {
        melarm_core::Error::JointLimit { joint, value, .. } => (*joint, *value),
        _ => (0, 0.0),
    };
    FailureReason::JointLimit {
        arm: side_name(side).to_string(),
        joint,
        value_rad,
    }
}
