//! The crate's one error type, and [`Short`], the number format of every
//! message a person reads.

use core::fmt::{self, Write as _};

/// A number as a person reads it in a message: four significant digits,
/// trailing zeros dropped, in plain form from `1e-4` to below `1e4` and in
/// exponent form outside (like C's `%.4g`, with Rust's `1e300` exponents):
/// `1.18`, `17.32`, `-0.0001234`, `1.235e4`, `1e300`, `NaN`, `inf`. It
/// never allocates; width and alignment (`{:>9}`) apply to the whole text.
///
/// Error *fields* keep the full `f64`; only the text is shortened.
///
/// ```
/// use melarm_core::Short;
/// assert_eq!(Short(17.323105957073633).to_string(), "17.32");
/// assert_eq!(Short(0.07999999999999996).to_string(), "0.08");
/// assert_eq!(Short(1e300).to_string(), "1e300");
/// assert_eq!(Short(-12345.0).to_string(), "-1.234e4");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Short(pub f64);

/// A small stack buffer for [`Short`]: the longest text it makes is 11
/// bytes (`-1.234e-308`).
struct Buf {
    b: [u8; 32],
    n: usize,
}

impl Buf {
    const fn new() -> Buf {
        Buf { b: [0; 32], n: 0 }
    }
    fn as_str(&self) -> &str {
        core::str::from_utf8(&self.b[..self.n]).unwrap_or("?")
    }
    /// Drops trailing zeros after a decimal point, then the point itself.
    fn trim_fraction(&mut self) {
        if self.b[..self.n].contains(&b'.') {
            while self.n > 0 && self.b[self.n - 1] == b'0' {
                self.n -= 1;
            }
            if self.n > 0 && self.b[self.n - 1] == b'.' {
                self.n -= 1;
            }
        }
    }
}

impl fmt::Write for Buf {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let bytes = s.as_bytes();
        let end = self.n + bytes.len();
        if end > self.b.len() {
            return Err(fmt::Error);
        }
        self.b[self.n..end].copy_from_slice(bytes);
        self.n = end;
        Ok(())
    }
}

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v.is_nan() {
            return f.pad("NaN");
        }
        if v.is_infinite() {
            return f.pad(if v > 0.0 { "inf" } else { "-inf" });
        }
        if v == 0.0 {
            return f.pad("0");
        }
        // The exponent after rounding to four digits decides the form (so
        // 9.9996 is "10", not "10.00").
        let mut e = Buf::new();
        write!(e, "{v:.3e}")?;
        let text = e.as_str();
        let (mantissa, exp) = text.split_once('e').ok_or(fmt::Error)?;
        let exp: i32 = exp.parse().map_err(|_| fmt::Error)?;
        let mut out = Buf::new();
        if (-4..4).contains(&exp) {
            // Same rounding position as the exponent form: same digits.
            write!(out, "{:.*}", (3 - exp) as usize, v)?;
            out.trim_fraction();
        } else {
            let mut m = Buf::new();
            m.write_str(mantissa)?;
            m.trim_fraction();
            write!(out, "{}e{exp}", m.as_str())?;
        }
        f.pad(out.as_str())
    }
}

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
        "unreachable: the wrist target is {} m from the shoulder, \
         the arm reaches from {} m to {} m",
        Short(*.distance),
        Short(*.min),
        Short(*.max)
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
    #[error(
        "joint {joint} would be at {} rad ({} deg), outside its range [{}, {}] rad \
         ([{}, {}] deg)",
        Short(*.value),
        Short(.value.to_degrees()),
        Short(*.min),
        Short(*.max),
        Short(.min.to_degrees()),
        Short(.max.to_degrees())
    )]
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
        "not a rotation matrix: |R^T R - I| = {}, det = {} (tolerance {})",
        Short(*.orthogonality_error),
        Short(*.determinant),
        Short(*.tolerance)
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
    #[error("invalid parameter {name} = {}: {reason}", Short(*.value))]
    InvalidParameter {
        /// Parameter name, e.g. `"lengths[1]"`.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// A chain given to [`crate::Arm::from_chain`] is not a
    /// spherical-revolute-spherical arm within [`crate::SRS_TOLERANCE`].
    #[error(
        "not a spherical-revolute-spherical arm: joints {} and {}: {what}: {} \
         (tolerance {} of the reach)",
        .joints[0],
        .joints[1],
        Short(*.value),
        Short(*.tolerance)
    )]
    NotSrs {
        /// The two joints (1 to 7) whose axes miss the form.
        joints: [u8; 2],
        /// What they miss, with the unit of `value`.
        what: &'static str,
        /// By how much: a cosine, or metres.
        value: f64,
        /// The tolerance, as a fraction of the arm's reach for distances.
        tolerance: f64,
    },
    /// A function that does not serve an arm built from a chain
    /// ([`crate::Arm::from_chain`]), such as an export of Table 1's chain.
    #[error("{function} does not serve an arm built from a chain; it serves MELARM-form arms")]
    ChainUnsupported {
        /// The function.
        function: &'static str,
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
