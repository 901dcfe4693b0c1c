//! The arm model: a small `Copy` value with the parameters of Table 1.

use crate::error::{Error, Result};
use crate::srs::Srs;

/// Standard gravity, m/s^2.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Largest link length [`Arm::new`] accepts, metres. With the masses and
/// gravity within [`MAX_MASS`] and [`MAX_GRAVITY`], no product the
/// algorithms form from the arm's parameters (gravity torques up to about
/// `3 m g l`, energies, squared distances) can overflow.
pub const MAX_LENGTH: f64 = 1e6;
/// Largest link mass [`Arm::new`] accepts, kilograms (see [`MAX_LENGTH`]).
pub const MAX_MASS: f64 = 1e9;
/// Largest gravity [`Arm::new`] accepts, m/s^2 (see [`MAX_LENGTH`]).
pub const MAX_GRAVITY: f64 = 1e3;

const DEG: f64 = core::f64::consts::PI / 180.0;

/// Which arm of the pair.
///
/// The left arm is the mirror image of the right across the sagittal plane:
/// in its own shoulder frame S' (parallel to S, same handedness) the same
/// joint angles give the mirrored posture, `(x, y, z) -> (-x, y, z)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Side {
    /// The right arm, the master in the cooperative transfer.
    #[default]
    Right,
    /// The left arm, the slave, mirror image of the right.
    Left,
}

/// Joint limits, radians, lower and upper for each of the seven joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower limits, radians.
    pub lower: [f64; 7],
    /// Upper limits, radians.
    pub upper: [f64; 7],
}

impl JointLimits {
    /// Table 1's working ranges: t1 -30..60, t2 -60..30, t3 -60..60,
    /// t4 -60..60, t5 -150..150, t6 -45..90, t7 -45..45 degrees.
    pub const MELARM: JointLimits = JointLimits {
        lower: [
            -30.0 * DEG,
            -60.0 * DEG,
            -60.0 * DEG,
            -60.0 * DEG,
            -150.0 * DEG,
            -45.0 * DEG,
            -45.0 * DEG,
        ],
        upper: [
            60.0 * DEG,
            30.0 * DEG,
            60.0 * DEG,
            60.0 * DEG,
            150.0 * DEG,
            90.0 * DEG,
            45.0 * DEG,
        ],
    };

    /// The first joint (0-based index) among `joints` whose value in `q` is
    /// outside the limits, as a [`Error::JointLimit`].
    #[inline]
    pub(crate) fn check(&self, q: &[f64], first: usize) -> Result<()> {
        for (k, &v) in q.iter().enumerate() {
            let j = first + k;
            // `!(a <= v && v <= b)` also rejects NaN.
            if !(self.lower[j] <= v && v <= self.upper[j]) {
                return Err(Error::JointLimit {
                    joint: (j + 1) as u8,
                    value: v,
                    min: self.lower[j],
                    max: self.upper[j],
                });
            }
        }
        Ok(())
    }

    /// Moves values that lie outside a limit by no more than
    /// [`LIMIT_SNAP`] onto it: rounding in the closed-form angles (about
    /// 1e-15 rad) must not turn a posture that is exactly on a limit, or
    /// the end of a feasible swivel arc, into an infeasible one.
    #[inline]
    pub(crate) fn snap(&self, q: &mut [f64], first: usize) {
        for (k, v) in q.iter_mut().enumerate() {
            *v = self.snapped(first + k, *v);
        }
    }

    /// Joint `j`'s value `v` after [`JointLimits::snap`]'s rule, with
    /// selects only (no branch on the value).
    #[inline(always)]
    fn snapped(&self, j: usize, v: f64) -> f64 {
        let (lo, hi) = (self.lower[j], self.upper[j]);
        let to_lo = (v < lo) & (v >= lo - LIMIT_SNAP);
        let to_hi = (v > hi) & (v <= hi + LIMIT_SNAP);
        if to_lo {
            lo
        } else if to_hi {
            hi
        } else {
            v
        }
    }

    /// [`JointLimits::snap`] of the first `n` joints of a posture, the
    /// same bits: over the fixed seven with selects, no slice bounds and no
    /// branch on the values (the solver's feasibility check runs it on
    /// both branches of every candidate).
    #[inline(always)]
    pub(crate) fn snap_first(&self, q: &mut [f64; 7], n: usize) {
        for (j, v) in q.iter_mut().enumerate() {
            let snapped = self.snapped(j, *v);
            *v = if j < n { snapped } else { *v };
        }
    }

    /// Whether the first `n` joints of a posture are within their ranges:
    /// [`JointLimits::check`] without the error, branch-free over the fixed
    /// seven (no NaN passes).
    #[inline(always)]
    pub(crate) fn holds_first(&self, q: &[f64; 7], n: usize) -> bool {
        let mut ok = true;
        for (j, &v) in q.iter().enumerate() {
            ok &= (j >= n) | ((self.lower[j] <= v) & (v <= self.upper[j]));
        }
        ok
    }

    /// Sum of how far each value lies outside its range (0 when inside):
    /// a measure of "how infeasible" used to name the binding limit.
    #[inline]
    pub(crate) fn violation(&self, q: &[f64], first: usize) -> f64 {
        let mut total = 0.0;
        for (k, &v) in q.iter().enumerate() {
            let j = first + k;
            total += (self.lower[j] - v).max(0.0) + (v - self.upper[j]).max(0.0);
        }
        total
    }
}

/// How far outside a limit (radians) a solved angle may come out through
/// rounding and still be taken as on the limit (and moved onto it).
pub const LIMIT_SNAP: f64 = 1e-12;

/// Everything needed to build an [`Arm`]; public fields, validated by
/// [`Arm::new`].
///
/// Domains: every value finite; lengths in `(0, 1e6]` m ([`MAX_LENGTH`]),
/// masses in `[0, 1e9]` kg ([`MAX_MASS`]), gravity in `[0, 1e3]` m/s^2
/// ([`MAX_GRAVITY`]), centre-of-gravity ratios in `[0, 1]`, rates
/// positive, each lower limit at most its upper limit. The upper bounds
/// are far beyond any real arm; they guarantee that for every finite
/// posture the gravity torques, the potential energy, the Jacobian and the
/// points are finite (an external force or measured torques so large that
/// their results would overflow are refused by [`crate::external_torques`]
/// and [`crate::estimate_force`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmParams {
    /// Left or right arm.
    pub side: Side,
    /// `[l1, l2, l3]`: upper arm (S to E), forearm (E to W), hand (W to the
    /// prehension point H), metres.
    pub lengths: [f64; 3],
    /// `[m1, m2, m3]`: upper arm, forearm and hand masses, kilograms.
    pub masses: [f64; 3],
    /// `[lambda1, lambda2, lambda3]`: where each link's centre of gravity lies
    /// along it, as a fraction of its length from its proximal joint (S, E, W).
    pub com_ratios: [f64; 3],
    /// Joint limits, or `None` for an arm without limits.
    pub limits: Option<JointLimits>,
    /// Largest joint rates, rad/s (Table 1's rotation rates).
    pub rates: [f64; 7],
    /// Magnitude of gravity along `-k`, m/s^2.
    pub gravity: f64,
}

impl ArmParams {
    /// The parameters of Table 1 for the given side: lengths 0.630, 0.550,
    /// 0.300 m; masses 81, 18, 3 kg; centre-of-gravity ratios 0.5 (the paper
    /// gives none); Table 1's ranges and rates; standard gravity.
    pub const fn melarm(side: Side) -> ArmParams {
        ArmParams {
            side,
            lengths: [0.630, 0.550, 0.300],
            masses: [81.0, 18.0, 3.0],
            com_ratios: [0.5, 0.5, 0.5],
            limits: Some(JointLimits::MELARM),
            rates: [
                12.0 * DEG,
                10.0 * DEG,
                75.0 * DEG,
                20.0 * DEG,
                31.0 * DEG,
                33.0 * DEG,
                7.5 * DEG,
            ],
            gravity: STANDARD_GRAVITY,
        }
    }
}

impl Default for ArmParams {
    fn default() -> Self {
        ArmParams::melarm(Side::Right)
    }
}

/// A validated MELARM arm model.
///
/// Small and `Copy`: every algorithm of the crate is a free function taking
/// `&Arm`. Build it with [`Arm::melarm`] (Table 1) or [`Arm::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    p: ArmParams,
    /// The fixed transforms of an arm built from a chain; `None` for a
    /// MELARM-form arm (Table 1's chain with its own lengths and masses).
    chain: Option<Srs>,
}

impl Default for Arm {
    fn default() -> Self {
        Arm::melarm(Side::Right)
    }
}

fn check_finite(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name,
            value: v,
            reason: "must be finite",
        })
    }
}

const LENGTH_NAMES: [&str; 3] = ["lengths[0]", "lengths[1]", "lengths[2]"];
const MASS_NAMES: [&str; 3] = ["masses[0]", "masses[1]", "masses[2]"];
const RATIO_NAMES: [&str; 3] = ["com_ratios[0]", "com_ratios[1]", "com_ratios[2]"];
const RATE_NAMES: [&str; 7] = [
    "rates[0]", "rates[1]", "rates[2]", "rates[3]", "rates[4]", "rates[5]", "rates[6]",
];
const LOWER_NAMES: [&str; 7] = [
    "limits.lower[0]",
    "limits.lower[1]",
    "limits.lower[2]",
    "limits.lower[3]",
    "limits.lower[4]",
    "limits.lower[5]",
    "limits.lower[6]",
];
const UPPER_NAMES: [&str; 7] = [
    "limits.upper[0]",
    "limits.upper[1]",
    "limits.upper[2]",
    "limits.upper[3]",
    "limits.upper[4]",
    "limits.upper[5]",
    "limits.upper[6]",
];

impl Arm {
    /// The Table 1 MELARM arm of the given side (see [`ArmParams::melarm`]).
    pub const fn melarm(side: Side) -> Arm {
        Arm {
            p: ArmParams::melarm(side),
            chain: None,
        }
    }

    /// Builds an arm from custom parameters after checking them.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first parameter that is not
    /// finite, or not positive (lengths, rates), negative (masses, gravity),
    /// above its bound (lengths 1e6 m, masses 1e9 kg, gravity 1e3 m/s^2:
    /// [`MAX_LENGTH`], [`MAX_MASS`], [`MAX_GRAVITY`]), outside `[0, 1]`
    /// (centre-of-gravity ratios), or a limit whose lower bound exceeds its
    /// upper bound.
    pub fn new(p: ArmParams) -> Result<Arm> {
        for (k, &l) in p.lengths.iter().enumerate() {
            check_finite(LENGTH_NAMES[k], l)?;
            if l <= 0.0 {
                return Err(Error::InvalidParameter {
                    name: LENGTH_NAMES[k],
                    value: l,
                    reason: "must be positive",
                });
            }
            if l > MAX_LENGTH {
                return Err(Error::InvalidParameter {
                    name: LENGTH_NAMES[k],
                    value: l,
                    reason: "must be at most 1e6 m (beyond it the torques could overflow)",
                });
            }
        }
        for (k, &m) in p.masses.iter().enumerate() {
            check_finite(MASS_NAMES[k], m)?;
            if m < 0.0 {
                return Err(Error::InvalidParameter {
                    name: MASS_NAMES[k],
                    value: m,
                    reason: "must not be negative",
                });
            }
            if m > MAX_MASS {
                return Err(Error::InvalidParameter {
                    name: MASS_NAMES[k],
                    value: m,
                    reason: "must be at most 1e9 kg (beyond it the torques could overflow)",
                });
            }
        }
        for (k, &r) in p.com_ratios.iter().enumerate() {
            check_finite(RATIO_NAMES[k], r)?;
            if !(0.0..=1.0).contains(&r) {
                return Err(Error::InvalidParameter {
                    name: RATIO_NAMES[k],
                    value: r,
                    reason: "must lie in [0, 1]",
                });
            }
        }
        for (k, &r) in p.rates.iter().enumerate() {
            check_finite(RATE_NAMES[k], r)?;
            if r <= 0.0 {
                return Err(Error::InvalidParameter {
                    name: RATE_NAMES[k],
                    value: r,
                    reason: "must be positive",
                });
            }
        }
        check_finite("gravity", p.gravity)?;
        if p.gravity < 0.0 {
            return Err(Error::InvalidParameter {
                name: "gravity",
                value: p.gravity,
                reason: "must not be negative (it acts along -k)",
            });
        }
        if p.gravity > MAX_GRAVITY {
            return Err(Error::InvalidParameter {
                name: "gravity",
                value: p.gravity,
                reason: "must be at most 1e3 m/s^2 (beyond it the torques could overflow)",
            });
        }
        if let Some(lim) = &p.limits {
            for j in 0..7 {
                check_finite(LOWER_NAMES[j], lim.lower[j])?;
                check_finite(UPPER_NAMES[j], lim.upper[j])?;
                if lim.lower[j] > lim.upper[j] {
                    return Err(Error::InvalidParameter {
                        name: LOWER_NAMES[j],
                        value: lim.lower[j],
                        reason: "lower limit exceeds upper limit",
                    });
                }
            }
        }
        Ok(Arm { p, chain: None })
    }

    /// The same arm with the other [`Side`] (every other parameter kept).
    pub const fn with_side(self, side: Side) -> Arm {
        let mut p = self.p;
        p.side = side;
        Arm {
            p,
            chain: self.chain,
        }
    }

    /// The same arm without joint limits.
    pub const fn without_limits(self) -> Arm {
        let mut p = self.p;
        p.limits = None;
        Arm {
            p,
            chain: self.chain,
        }
    }

    /// An arm of the given parameters on a chain's fixed transforms.
    pub(crate) const fn with_chain(p: ArmParams, chain: Srs) -> Arm {
        Arm {
            p,
            chain: Some(chain),
        }
    }

    /// The chain's fixed transforms, for an arm built by
    /// [`Arm::from_chain`].
    pub(crate) const fn chain(&self) -> Option<&Srs> {
        self.chain.as_ref()
    }

    /// Whether the arm was built from a chain ([`Arm::from_chain`]) rather
    /// than in MELARM's form ([`Arm::melarm`], [`Arm::new`]).
    pub const fn is_chain(&self) -> bool {
        self.chain.is_some()
    }

    /// For an arm built from a chain, the largest distance (metres) between
    /// the chain's points (tool, joint axes, centres of gravity) and those
    /// of the exact S-R-S arm it is solved as, over a few check postures;
    /// 0 for a MELARM-form arm.
    pub fn chain_residual(&self) -> f64 {
        match &self.chain {
            Some(c) => c.residual,
            None => 0.0,
        }
    }

    /// All parameters. For an arm built from a chain: `lengths` are `l1`,
    /// `l2` and the tool offset's length; `masses` the totals of bodies
    /// 1-3, 4 and 5-7; `com_ratios` where each total's centre of gravity
    /// projects onto its link, as a fraction of the link (it may lie
    /// outside `[0, 1]`; the statics use the bodies themselves).
    pub const fn params(&self) -> &ArmParams {
        &self.p
    }
    /// Left or right.
    pub const fn side(&self) -> Side {
        self.p.side
    }
    /// `[l1, l2, l3]`, metres.
    pub const fn lengths(&self) -> [f64; 3] {
        self.p.lengths
    }
    /// `[m1, m2, m3]`, kilograms.
    pub const fn masses(&self) -> [f64; 3] {
        self.p.masses
    }
    /// `[lambda1, lambda2, lambda3]`.
    pub const fn com_ratios(&self) -> [f64; 3] {
        self.p.com_ratios
    }
    /// Joint limits, if any.
    pub const fn limits(&self) -> Option<&JointLimits> {
        self.p.limits.as_ref()
    }
    /// Largest joint rates, rad/s.
    pub const fn rates(&self) -> [f64; 7] {
        self.p.rates
    }
    /// Gravity magnitude, m/s^2.
    pub const fn gravity(&self) -> f64 {
        self.p.gravity
    }
    /// Smallest and largest shoulder-to-wrist distance, `|l1 - l2|` and
    /// `l1 + l2`, metres.
    pub fn wrist_reach(&self) -> (f64, f64) {
        let [l1, l2, _] = self.p.lengths;
        ((l1 - l2).abs(), l1 + l2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fixed-size snap and range test give what the slice forms give,
    /// bit for bit, on values at, within and beyond the snap tolerance of
    /// each limit, on non-finite ones, and for 4 or 7 solved joints.
    #[test]
    fn fixed_size_snap_and_holds_equal_the_slice_forms() {
        let lim = JointLimits::MELARM;
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let offsets = [
            0.0,
            0.5 * LIMIT_SNAP,
            LIMIT_SNAP,
            1.5 * LIMIT_SNAP,
            2.0 * LIMIT_SNAP,
            1e-3,
        ];
        let mut snapped = [0usize; 2];
        for _ in 0..20_000 {
            let q: [f64; 7] = core::array::from_fn(|j| {
                let r = next();
                let off = offsets[(r % 6) as usize] * if r & 8 == 0 { 1.0 } else { -1.0 };
                match (r >> 4) % 5 {
                    0 => lim.lower[j] + off,
                    1 => lim.upper[j] + off,
                    2 => 0.5 * (lim.lower[j] + lim.upper[j]),
                    3 => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][(r >> 8) as usize % 3],
                    _ => lim.lower[j] - LIMIT_SNAP,
                }
            });
            for n in [4, 7] {
                let (mut a, mut b) = (q, q);
                lim.snap(&mut a[..n], 0);
                lim.snap_first(&mut b, n);
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{q:?}, n = {n}");
                assert_eq!(
                    lim.check(&a[..n], 0).is_ok(),
                    lim.holds_first(&b, n),
                    "{a:?}, n = {n}"
                );
                snapped[usize::from(a != q && a.iter().all(|v| !v.is_nan()))] += 1;
            }
        }
        // Both outcomes were reached.
        assert!(snapped[0] > 100 && snapped[1] > 100, "{snapped:?}");
    }
}
