//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can stop the simulation before or outside a transfer.
///
/// A transfer that *runs* and fails (box slipping, force limit, joint limit,
/// timeout) is not an error: it comes back as a [`crate::TransferOutcome`]
/// with `success: false` and a [`crate::FailureReason`], its log kept. The
/// variants here are the cases where no simulation (or no output) could be
/// produced at all.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A configuration value is outside its domain.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name, as in [`crate::TransferConfig`].
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// The goal (or a point on the way to it) cannot be reached by one of
    /// the arms within Table 1's joint limits. Refused before simulating.
    #[error(
        "goal ({x:.3}, {y:.3}, {z:.3}) m refused: the {arm} arm cannot follow the path \
         at ({px:.3}, {py:.3}, {pz:.3}) m: {cause}"
    )]
    GoalUnreachable {
        /// Goal x (robot frame), metres.
        x: f64,
        /// Goal y, metres.
        y: f64,
        /// Goal z, metres.
        z: f64,
        /// `"right"` or `"left"`.
        arm: &'static str,
        /// Box-centre point of the path where the arm fails, x, metres.
        px: f64,
        /// Same, y.
        py: f64,
        /// Same, z.
        pz: f64,
        /// Why, from the inverse kinematics.
        cause: melarm_core::Error,
    },
    /// Along the path to the goal one arm's joint solution jumps (the
    /// lowest feasible elbow switches branch), so the arm could not follow
    /// the straight path. Refused before simulating.
    #[error(
        "goal ({x:.3}, {y:.3}, {z:.3}) m refused: the {arm} arm's joint {joint} would jump \
         {jump_rad:.3} rad near ({px:.3}, {py:.3}, {pz:.3}) m (the elbow changes branch)"
    )]
    PathDiscontinuous {
        /// Goal x, metres.
        x: f64,
        /// Goal y, metres.
        y: f64,
        /// Goal z, metres.
        z: f64,
        /// `"right"` or `"left"`.
        arm: &'static str,
        /// Box-centre point of the path where it jumps, x, metres.
        px: f64,
        /// Same, y.
        py: f64,
        /// Same, z.
        pz: f64,
        /// Joint number 1-7.
        joint: u8,
        /// Size of the jump between samples 2 mm apart, radians.
        jump_rad: f64,
    },
    /// The goal would put the box below the table surface.
    #[error(
        "goal z = {z:.3} m refused: the box centre cannot go below {min_z:.3} m \
         (box resting on the table)"
    )]
    GoalBelowTable {
        /// Requested goal z, metres.
        z: f64,
        /// Lowest box-centre height, metres.
        min_z: f64,
    },
    /// The box's start pose in the layout cannot be grasped.
    #[error("the box start pose cannot be grasped by the {arm} arm: {cause}")]
    StartUnreachable {
        /// `"right"` or `"left"`.
        arm: &'static str,
        /// Why, from the inverse kinematics.
        cause: melarm_core::Error,
    },
    /// A teleoperation stream's line is not a valid target.
    #[error("teleoperation input, line {line}: {message}")]
    TeleopInput {
        /// Line number, from 1.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// A user slave law failed (a Python law raised, for example).
    #[error("the slave law failed: {message}")]
    SlaveLaw {
        /// What it said.
        message: String,
    },
    /// A melarm-core call failed where the procedure does not expect it.
    #[error("kinematics: {0}")]
    Core(#[from] melarm_core::Error),
    /// Writing the log or the summary failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The summary could not be serialised.
    #[error("cannot serialise the summary: {0}")]
    Json(#[from] serde_json::Error),
}

impl SimError {
    /// The command-line exit code for this error: 2 for inputs the caller
    /// must change (refused goals, invalid parameters), 3 for the rest
    /// (I/O, internal errors).
    pub fn exit_code(&self) -> i32 {
        match self {
            SimError::InvalidParameter { .. }
            | SimError::GoalUnreachable { .. }
            | SimError::GoalBelowTable { .. }
            | SimError::PathDiscontinuous { .. }
            | SimError::StartUnreachable { .. }
            | SimError::TeleopInput { .. } => 2,
            _ => 3,
        }
    }
}
