//! The crate's one error type.

use melarm_core::Short;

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
    /// The physics engine failed (not a physical outcome, however bad: a
    /// broken engine, a lost connection to one). The run stops with it.
    #[error("the {engine} engine failed: {message}")]
    Engine {
        /// The engine's name ([`crate::Engine::name`]).
        engine: &'static str,
        /// What went wrong, as the engine says it.
        message: String,
    },
    /// The configuration asks for an engine that is not available here:
    /// MuJoCo runs only where the Python bindings have registered it
    /// ([`crate::register_engine`]), or its package is missing.
    #[error("the {engine} engine is not available: {reason}")]
    EngineUnavailable {
        /// The engine's name ([`crate::EngineKind::name`]).
        engine: &'static str,
        /// Why, and what to do about it.
        reason: String,
    },
    /// A configuration value is outside its domain.
    #[error("invalid parameter {name} = {}: {reason}", Short(*.value))]
    InvalidParameter {
        /// Parameter name, as in [`crate::TransferConfig`].
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// The goal (or a point on the way to it) cannot be reached by one of
    /// the arms keeping the planning margin inside Table 1's joint limits.
    /// Refused before simulating.
    #[error(
        "goal ({}, {}, {}) m refused: the {arm} arm cannot follow the path \
         at ({}, {}, {}) m: {cause}{}",
        Short(*.x), Short(*.y), Short(*.z), Short(*.px), Short(*.py), Short(*.pz),
        margin_note(cause, *.margin_rad)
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
        /// Why, from the inverse kinematics (a joint limit's range is
        /// Table 1's shrunk by `margin_rad` on both sides).
        cause: melarm_core::Error,
        /// The planning margin the path had to keep, radians
        /// ([`crate::TransferConfig::plan_margin`]).
        margin_rad: f64,
    },
    /// The goal is beyond the reach of one of the arms: holding the box
    /// there, its wrist would be farther from its shoulder than the upper
    /// arm and forearm reach (or closer than they can fold). Checked before
    /// the path, so that a goal far away is refused for what it is.
    #[error("{}", out_of_reach_message(self))]
    GoalOutOfReach {
        /// Goal x (robot frame), metres.
        x: f64,
        /// Goal y, metres.
        y: f64,
        /// Goal z, metres.
        z: f64,
        /// `"right"` or `"left"`: the first arm that cannot reach.
        arm: &'static str,
        /// Distance from that arm's shoulder to its wrist target when the
        /// box is held at the goal, metres.
        distance_m: f64,
        /// The arm's reach, `l1 + l2`: the largest shoulder-wrist distance,
        /// metres.
        reach_m: f64,
        /// The arm's shortest shoulder-wrist distance, `|l1 - l2|`, metres.
        min_reach_m: f64,
        /// Distance of the goal (box centre) from the right shoulder, metres.
        right_shoulder_m: f64,
        /// Distance of the goal from the left shoulder, metres.
        left_shoulder_m: f64,
    },
    /// Along the path to the goal one arm's joint solution jumps (the
    /// lowest feasible elbow switches branch), so the arm could not follow
    /// the straight path. Refused before simulating.
    #[error(
        "goal ({}, {}, {}) m refused: the {arm} arm's joint {joint} would jump \
         {} rad near ({}, {}, {}) m (the elbow changes branch)",
        Short(*.x), Short(*.y), Short(*.z), Short(*.jump_rad), Short(*.px), Short(*.py),
        Short(*.pz)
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
        "goal z = {} m refused: the box centre cannot go below {} m \
         (box resting on the table)",
        Short(*.z),
        Short(*.min_z)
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
    /// The slave's search cannot be relied on to find the box face:
    /// through its believed geometry its pre-grasp pose lies `gap_m` from
    /// the true face along the search, outside `(0, stroke_m - 0.005]` (a
    /// calibration error along the box's x axis beyond the search's
    /// overtravel, less the 5 mm the pad needs to press in, or beyond the
    /// approach clearance the other way, which would put the hand inside
    /// the box). Refused before simulating.
    #[error(
        "the {arm} hand's search cannot find the box face: through the slave's believed \
         geometry its pre-grasp pose is {} m from the face along the search, but the search \
         stroke is {} m, 5 mm of it kept for the pad to press in (the calibration error along \
         the box's x axis is too large)",
        Short(*.gap_m),
        Short(*.stroke_m)
    )]
    SearchOutOfStroke {
        /// `"left"` (the master's search always starts at the clearance).
        arm: &'static str,
        /// Distance from the pre-grasp pose to the true face along the
        /// search direction, metres (negative: inside the box).
        gap_m: f64,
        /// The search stroke, `approach_clearance` plus 0.03 m of
        /// overtravel, metres.
        stroke_m: f64,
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
}

/// What a joint limit's range means when the planning margin shrank it.
pub(crate) fn margin_note(cause: &melarm_core::Error, margin_rad: f64) -> String {
    match cause {
        melarm_core::Error::JointLimit { .. } if margin_rad > 0.0 => format!(
            " (Table 1's range less the {} deg planning margin)",
            Short(margin_rad.to_degrees())
        ),
        _ => String::new(),
    }
}

/// The text of [`SimError::GoalOutOfReach`].
fn out_of_reach_message(e: &SimError) -> String {
    let SimError::GoalOutOfReach {
        x,
        y,
        z,
        arm,
        distance_m,
        reach_m,
        min_reach_m,
        right_shoulder_m,
        left_shoulder_m,
    } = *e
    else {
        return String::new();
    };
    let limit = if distance_m > reach_m {
        format!("but the arm reaches only {} m", Short(reach_m))
    } else {
        format!("closer than the arm can fold ({} m)", Short(min_reach_m))
    };
    format!(
        "goal ({}, {}, {}) m refused: out of reach of the {arm} arm: the box centre would be \
         {} m from the right shoulder and {} m from the left; holding the box there, the \
         {arm} wrist would be {} m from its shoulder, {limit}",
        Short(x),
        Short(y),
        Short(z),
        Short(right_shoulder_m),
        Short(left_shoulder_m),
        Short(distance_m),
    )
}
