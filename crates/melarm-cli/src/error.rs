//! The tools' one error type, and the command line's exit codes.

use std::path::PathBuf;

use melarm_core::Short;
use melarm_sim::SimError;

/// Everything that can stop a tool: the simulator's own errors, and what
/// only the tools do (files, campaign specs, teleoperation streams, `melarm
/// ik` queries). [`ToolError::exit_code`] maps each onto the command line's
/// exit codes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ToolError {
    /// The simulator refused its input or stopped ([`SimError`]).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A URDF file (`--urdf`) cannot be read, or its arm cannot be loaded.
    #[error(transparent)]
    Urdf(#[from] melarm_urdf::UrdfError),
    /// An inverse-kinematics query (`melarm ik`) has no answer: the point
    /// is out of reach, or no swivel keeps the joints within their limits.
    #[error("{}", ik_message(self))]
    Ik {
        /// `"right"` or `"left"`.
        arm: &'static str,
        /// The prehension point asked for, x (the arm's shoulder frame),
        /// metres.
        x: f64,
        /// Same, y.
        y: f64,
        /// Same, z.
        z: f64,
        /// Why, from the inverse kinematics (for the lowest feasible elbow,
        /// a [`melarm_core::Error::JointLimit`] names the binding limit).
        cause: melarm_core::Error,
        /// For a joint limit: the swivel (radians) at which the arm comes
        /// closest to feasible, where the cause's joint value is taken, or
        /// `None` when that joint is out of its range at every swivel (the
        /// value is then the lowest elbow's).
        swivel: Option<f64>,
    },
    /// A teleoperation stream's line is not a valid target.
    #[error("teleoperation input, {stream}, line {line}: {message}")]
    TeleopInput {
        /// The stream: the file's path, or `standard input`.
        stream: String,
        /// Line number, from 1.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// An input file (a campaign spec, a teleoperation stream, a
    /// campaign's own files on a resume) cannot be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Writing an output (a log, a summary, a report, a figure) failed.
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
    /// A campaign spec is malformed; refused before any run starts.
    #[error("campaign spec, {key}: {reason}")]
    CampaignSpec {
        /// The offending key, dotted (`grid.box_mass`, `seeds`).
        key: String,
        /// What is wrong with it.
        reason: String,
    },
}

impl ToolError {
    /// The command-line exit code for this error: 2 for inputs the caller
    /// must change (refused goals, IK queries without an answer, invalid
    /// parameters, malformed specs and streams), 3 for the rest (I/O,
    /// internal errors).
    pub fn exit_code(&self) -> i32 {
        match self {
            ToolError::Sim(e) => sim_exit_code(e),
            ToolError::Ik { .. }
            | ToolError::TeleopInput { .. }
            | ToolError::CampaignSpec { .. } => 2,
            // A file that cannot be read is the machine's; the rest is the
            // file's content, which the caller must change.
            ToolError::Urdf(melarm_urdf::UrdfError::Read { .. }) => 3,
            ToolError::Urdf(_) => 2,
            _ => 3,
        }
    }
}

impl From<melarm_core::Error> for ToolError {
    fn from(e: melarm_core::Error) -> ToolError {
        ToolError::Sim(SimError::Core(e))
    }
}

/// The exit code of a simulator error: 2 for a refused input, 3 otherwise.
pub fn sim_exit_code(e: &SimError) -> i32 {
    match e {
        SimError::InvalidParameter { .. }
        | SimError::GoalUnreachable { .. }
        | SimError::GoalOutOfReach { .. }
        | SimError::GoalBelowTable { .. }
        | SimError::PathDiscontinuous { .. }
        | SimError::StartUnreachable { .. }
        | SimError::SearchOutOfStroke { .. }
        | SimError::EngineUnavailable { .. } => 2,
        _ => 3,
    }
}

/// The text of [`ToolError::Ik`].
fn ik_message(e: &ToolError) -> String {
    let ToolError::Ik {
        arm,
        x,
        y,
        z,
        cause,
        swivel,
    } = *e
    else {
        return String::new();
    };
    let deg = |v: f64| Short(v.to_degrees());
    let why = match (cause, swivel) {
        (melarm_core::Error::Unreachable { distance, max, .. }, _) if distance > max => format!(
            "out of reach: with this hand direction the wrist would be {} m from the \
             shoulder, but the arm reaches only {} m",
            Short(distance),
            Short(max)
        ),
        (melarm_core::Error::Unreachable { distance, min, .. }, _) => format!(
            "too close: with this hand direction the wrist would be {} m from the \
             shoulder, closer than the arm can fold ({} m)",
            Short(distance),
            Short(min)
        ),
        (
            melarm_core::Error::JointLimit {
                joint,
                value,
                min,
                max,
            },
            None,
        ) => format!(
            "joint {joint} is outside its range [{}, {}] deg at every swivel of the elbow \
             (at the lowest elbow it would be at {} deg)",
            deg(min),
            deg(max),
            deg(value)
        ),
        (melarm_core::Error::JointLimit { .. }, Some(phi)) => format!(
            "no swivel keeps all seven joints within their limits; the closest, at swivel \
             {} rad ({} deg): {cause}",
            Short(phi),
            deg(phi)
        ),
        _ => cause.to_string(),
    };
    format!(
        "no inverse kinematics for the {arm} arm's hand at ({}, {}, {}) m: {why}",
        Short(x),
        Short(y),
        Short(z)
    )
}
