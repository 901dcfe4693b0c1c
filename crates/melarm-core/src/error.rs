//! The crate's one error type.

/// Which singular posture stopped a computation.
///
/// Most singular postures of the paper's equations are resolved by a documented
/// convention instead of an error (a straight or folded elbow fixes `t3 = 0`, a
/// wrist on the shoulder vertical takes the forward plane, a wrist gimbal puts
/// the whole turn into `t5`); these are the cases that have no answer at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Singularity {
    /// The wrist target coincides with the shoulder point (possible only when
    /// `l1 == l2`): the shoulder-wrist line, and so the elbow circle's axis, is
    /// undefined.
    WristAtShoulder,
    /// The 3x7 prehension-point Jacobian has rank below 3, so joint torques do
    /// not determine the hand force (least squares of Conclusion 2 has no
    /// unique solution).
    RankDeficientJacobian,
}

impl core::fmt::Display for Singularity {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Singularity::WristAtShoulder => "the wrist target is at the shoulder point",
            Singularity::RankDeficientJacobian => {
                "the hand Jacobian has rank below 3: the torques do not determine the force"
            }
        })
    }
}

/// Everything that can go wrong in `melarm-core`.
///
/// Every variant is `Copy` and carries plain numbers, so batch functions can
/// store one error per item without allocating, and bindings can expose the
/// fields as attributes. Joints are numbered 1 to 7 as in the paper.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The wrist target lies outside the shell `|l1 - l2| <= R <= l1 + l2`
    /// that the upper arm and forearm can reach.
    #[error(
        "unreachable: the wrist target is {distance} m from the shoulder, \
         the arm reaches from {min} m to {max} m"
    )]
    Unreachable {
        /// Distance from the shoulder to the wrist target, metres.
        distance: f64,
        /// Smallest reachable distance `|l1 - l2|`, metres.
        min: f64,
        /// Largest reachable distance `l1 + l2`, metres.
        max: f64,
    },
    /// A joint angle is outside the arm's limits.
    #[error("joint {joint} would be at {value} rad, outside its range [{min}, {max}] rad")]
    JointLimit {
        /// Joint number, 1 to 7.
        joint: u8,
        /// The angle the solution needs, radians.
        value: f64,
        /// Lower limit, radians.
        min: f64,
        /// Upper limit, radians.
        max: f64,
    },
    /// A singular posture with no answer (see [`Singularity`]).
    #[error("singular posture: {kind}")]
    Singular {
        /// Which singularity.
        kind: Singularity,
    },
    /// An input held a NaN or an infinity.
    #[error("non-finite input: {what} contains NaN or infinity")]
    NonFinite {
        /// Which input (for example `"q"`, `"wrist"`, `"force"`).
        what: &'static str,
    },
    /// A rotation argument is not a proper rotation matrix.
    #[error(
        "not a rotation matrix: |R^T R - I| = {orthogonality_error}, det = {determinant} \
         (tolerance {tolerance})"
    )]
    NotARotation {
        /// Largest entry of `|R^T R - I|`.
        orthogonality_error: f64,
        /// The determinant (a proper rotation has +1).
        determinant: f64,
        /// The tolerance the check used.
        tolerance: f64,
    },
    /// A model or configuration parameter is out of its domain.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name, e.g. `"lengths[1]"`.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// Batch inputs and outputs of different lengths.
    #[error("length mismatch: {what} has {actual} items, expected {expected}")]
    LengthMismatch {
        /// Which slice.
        what: &'static str,
        /// The length it should have.
        expected: usize,
        /// The length it has.
        actual: usize,
    },
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = core::result::Result<T, E>;
