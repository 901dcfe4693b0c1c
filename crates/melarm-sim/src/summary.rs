//! What a transfer reports: the [`TransferSummary`] (the command line's
//! `summary.json`), the [`FailureReason`] of a run that stopped safely, and
//! the [`TransferOutcome`] of summary and log.

use serde::{Deserialize, Serialize};

use crate::config::{SlaveMode, TransferConfig};
use crate::log::TransferLog;
use crate::master::Event;
use crate::phase::Phase;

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
    /// A pad's slip sensor saw the box slide or turn in the hand, for good
    /// and added up since the vise closed, by more than
    /// [`crate::GripConfig::slip_distance`] or
    /// [`crate::GripConfig::slip_angle`].
    GripSlip {
        /// `"right"` or `"left"`.
        arm: String,
        /// How far the box moved on the pad, metres.
        slip_m: f64,
        /// How far it turned, radians.
        slip_rad: f64,
    },
    /// An actuator stayed at its torque limit for longer than
    /// [`crate::SafetyLimits::saturation_time`].
    TorqueSaturation {
        /// `"right"` or `"left"`.
        arm: String,
        /// Joint number 1-7.
        joint: u8,
        /// The torque limit, N m.
        limit_nm: f64,
        /// How long it stayed saturated, seconds.
        duration_s: f64,
    },
    /// A link touched the table, the box (outside the pads) or the other arm
    /// for longer than [`crate::SafetyLimits::collision_debounce`].
    Collision {
        /// `"right"` or `"left"`.
        arm: String,
        /// What it touched: `"table"`, `"box"` or `"other arm"`.
        with: String,
        /// How long the touch lasted, seconds.
        duration_s: f64,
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
    /// An arm's aim during the run has no IK solution for another reason
    /// than a joint limit (out of reach, singular).
    Unreachable {
        /// `"right"` or `"left"`.
        arm: String,
        /// melarm-core's error, as a sentence.
        cause: String,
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
    /// The physics state, a sensor reading or a controller's command
    /// became non-finite.
    NonFinite {
        /// What: `"physics state"` or `"slave law correction"`.
        what: String,
    },
    /// A streamed teleoperation target could not be read: the run stops
    /// safely at that line.
    TeleopInput {
        /// Line number in the stream, from 1.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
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
                slip_m,
                slip_rad,
            } => write!(
                f,
                "grip slip: the box moved {:.1} mm and turned {:.2} deg on the {arm} pad",
                slip_m * 1e3,
                slip_rad.to_degrees()
            ),
            FailureReason::TorqueSaturation {
                arm,
                joint,
                limit_nm,
                duration_s,
            } => write!(
                f,
                "torque saturation: {arm} arm joint {joint} held its {limit_nm:.0} N m limit for {duration_s:.2} s"
            ),
            FailureReason::Collision {
                arm,
                with,
                duration_s,
            } => write!(
                f,
                "collision: the {arm} arm touched the {with} for {duration_s:.2} s"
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
            FailureReason::Unreachable { arm, cause } => {
                write!(f, "the {arm} arm's aim has no solution: {cause}")
            }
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
            FailureReason::NonFinite { what } => write!(f, "the {what} became non-finite"),
            FailureReason::TeleopInput { line, message } => {
                write!(f, "teleoperation input, line {line}: {message}")
            }
        }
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

/// The summary of one transfer (the `summary.json` of the command line).
///
/// Everything but `wall_time_s` and `real_time_factor` is a deterministic
/// function of the configuration (and, in teleoperation, of the stream of
/// targets).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransferSummary {
    /// Whether the box reached the goal within tolerance, level, without a
    /// failure.
    pub success: bool,
    /// The last phase entered.
    pub phase_reached: Phase,
    /// Why the transfer stopped early, as a sentence (`None` on success or
    /// while it still runs).
    pub failure_reason: Option<String>,
    /// The same, structured.
    pub failure: Option<FailureReason>,
    /// Distance of the box centre from the goal at the end of the place
    /// phase (still gripped), metres; NaN-free: measured at the stop on a
    /// failure.
    pub box_goal_error_m: f64,
    /// Distance of the box centre from the goal after release, metres.
    pub box_final_error_m: f64,
    /// Largest angle between the box's up axis and the vertical while the
    /// box is held (transfer and place phases), degrees.
    pub box_tilt_max_deg: f64,
    /// Peak magnitude of the internal force over the transfer phase,
    /// newtons (ground truth from the grip joints): the force of the
    /// internal wrench, the part of the hands' wrenches in the null space
    /// of the grasp matrix, which is `(f_r - f_l) / 2`
    /// ([`crate::wrench`]).
    pub internal_force_peak_n: f64,
    /// RMS magnitude of the internal force over the transfer phase, newtons:
    /// the root of the sum of the squares of `squeeze_rms_n`,
    /// `load_share_error_rms_n` and `shear_horizontal_rms_n`.
    pub internal_force_rms_n: f64,
    /// RMS squeeze over the transfer phase, newtons: the internal force
    /// along the line between the grasp points.
    pub squeeze_rms_n: f64,
    /// Mean squeeze over the transfer phase, newtons, compression positive
    /// (negative: the hands pull the box apart).
    pub squeeze_mean_n: f64,
    /// The load-share error: RMS over the transfer phase of the vertical
    /// internal shear, newtons, the internal force upward and normal to the
    /// line between the grasp points. With the line level and the hands
    /// carrying the weight `W` it is `W` times the slave's share's
    /// departure from an even split (`(f_r,z - f_l,z) / 2`).
    pub load_share_error_rms_n: f64,
    /// RMS horizontal internal shear over the transfer phase, newtons: the
    /// internal force normal to the line and level (fore-aft when the line
    /// runs across the body).
    pub shear_horizontal_rms_n: f64,
    /// RMS magnitude of the internal moment `(m_r - m_l) / 2` (each hand's
    /// moment about its own grasp point) over the transfer phase, newton
    /// metres: the twist about the line between the hands and the bending
    /// moment at the middle of the span.
    pub internal_moment_rms_nm: f64,
    /// Peak magnitude of the internal moment over the transfer phase,
    /// newton metres.
    pub internal_moment_peak_nm: f64,
    /// RMS twist (the internal moment about the line between the grasp
    /// points) over the transfer phase, newton metres.
    pub twist_rms_nm: f64,
    /// Mean share of the box weight carried by the slave over the transfer
    /// phase (vertical grip force over the weight).
    pub slave_load_share_mean: f64,
    /// Simulated time, seconds.
    pub sim_time_s: f64,
    /// Wall-clock time spent stepping the simulation, seconds (not
    /// deterministic).
    pub wall_time_s: f64,
    /// `sim_time_s / wall_time_s` (not deterministic).
    pub real_time_factor: f64,
    /// The seed.
    pub seed: u64,
    /// The slave's calibration error as a vector (its believed left
    /// shoulder minus the true one), metres.
    pub calibration_offset_m: [f64; 3],
    /// Goal of the box centre, robot frame, metres: the configured goal, or
    /// in teleoperation the last accepted target.
    pub goal: [f64; 3],
    /// Slave law.
    pub slave: SlaveMode,
    /// The slave law's own name (that of a user law for `"user"`).
    pub slave_law: String,
    /// What the master followed: `"path"` (the planned path to the goal)
    /// or `"teleop"` (streamed targets).
    pub master: String,
    /// The physics engine the run was stepped on ([`crate::Engine::name`]:
    /// `"rapier"` unless the caller gave one to
    /// [`crate::Transfer::with_engine`]); `"rapier"` when a summary written
    /// before the field existed is read.
    #[serde(default = "rapier_name")]
    pub engine: String,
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
    /// Streamed targets that were refused (the master held), in order.
    pub events: Vec<Event>,
    /// Every parameter used.
    pub config: TransferConfig,
}

/// What [`TransferSummary::engine`] reads as when absent: every summary
/// was rapier's before the field existed.
fn rapier_name() -> String {
    "rapier".to_string()
}
