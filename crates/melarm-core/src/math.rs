//! Elementary rotations (Eq 4), the mirror map, and the scalar math the core
//! uses (through `libm`, so the crate needs no `std`).

// The kernel coefficients below are quoted with all the digits of their
// published minimax fits; the last few round away, which is harmless.
#![allow(clippy::excessive_precision)]

use crate::simd::Lanes;
use crate::{Mat3, Vec3};

// Fast scalar trigonometry. The chain, IK and statics spend most of their
// time in sin/cos/atan2; a general-purpose libm call costs 10-20 ns, these
// kernels a few, with errors of about one ulp (checked against libm in the
// tests below). Minimax coefficients are the classic fdlibm kernels'.

/// pi/2 split into three parts for Cody-Waite reduction: the first two carry
/// 33 bits each, so `k * PIO2_1` and `k * PIO2_2` are exact for `|k| < 2^20`.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_795_950_631_54e-21;
const TWO_OVER_PI: f64 = core::f64::consts::FRAC_2_PI;
/// Beyond this the fast reduction loses bits; libm's exact reduction takes over.
pub(crate) const FAST_REDUCTION_LIMIT: f64 = 1.0e5;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// 1.5 * 2^52: adding and subtracting it rounds an `f64` of magnitude below
/// 2^51 to the nearest integer, and leaves that integer in the low bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// Sine and cosine of `x`, branch-free, for `|x| < FAST_REDUCTION_LIMIT`.
///
/// Cody-Waite reduction `x = r + k pi/2`, the fdlibm kernels on
/// `|r| <= pi/4`, then the quadrant by bit operations on `k` (odd `k` swaps
/// sine and cosine; bit 1 of `k`, and of `k + 1`, negates them). One
/// straight-line function with no intermediate arrays, so a loop over it
/// vectorises as a whole. (Applying the quadrant with float arithmetic,
/// `s cos(k pi/2) + c sin(k pi/2)`, takes fewer instructions but measured
/// slower: it adds work to the floating-point ports, which are the
/// bottleneck, while the bit operations go to the integer ones.)
#[inline(always)]
fn sin_cos_fast(x: f64) -> (f64, f64) {
    let t = x * TWO_OVER_PI + ROUND_MAGIC;
    let k = t.to_bits();
    let kf = t - ROUND_MAGIC;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let z = r * r;
    let sp = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let s = r + r * z * (S1 + z * sp);
    let cp = C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))));
    let c = (1.0 - 0.5 * z) + z * z * cp;
    let swap = 0u64.wrapping_sub(k & 1);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let so = (sb & !swap) | (cb & swap);
    let co = (cb & !swap) | (sb & swap);
    let s_sign = (k & 2) << 62;
    let c_sign = (k.wrapping_add(1) & 2) << 62;
    (f64::from_bits(so ^ s_sign), f64::from_bits(co ^ c_sign))
}

/// `sin` and `cos` of one angle in one call.
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < FAST_REDUCTION_LIMIT {
        sin_cos_fast(x)
    } else {
        libm::sincos(x)
    }
}

/// [`sin_cos`] of `N` angles (one per posture) known to be in the fast
/// range: one elementwise pass, which the compiler makes a vector loop.
#[inline(always)]
pub(crate) fn sin_cos_lanes<const N: usize>(x: Lanes<N>) -> (Lanes<N>, Lanes<N>) {
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    for i in 0..N {
        (s[i], c[i]) = sin_cos_fast(x.0[i]);
    }
    (Lanes(s), Lanes(c))
}

/// Whether every angle of `x` is in the fast kernel's range (false for a
/// NaN or an infinity, so this doubles as a finiteness test on the fast
/// path).
#[inline(always)]
pub(crate) fn fast_range<const N: usize>(x: &[f64; N]) -> bool {
    x.iter()
        .fold(true, |a, v| a & (v.abs() < FAST_REDUCTION_LIMIT))
}

/// [`sin_cos`] of angles already known to satisfy [`fast_range`]: one
/// vectorisable pass.
#[inline(always)]
pub(crate) fn sin_cos_fast_n<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    for i in 0..N {
        (s[i], c[i]) = sin_cos_fast(x[i]);
    }
    (s, c)
}

/// Sines and cosines of several angles at once (the seven joints, padded to
/// eight): one vectorisable pass when every angle is in the fast range.
/// Equal, lane by lane, to [`sin_cos`].
#[inline(always)]
pub(crate) fn sin_cos_n<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    if fast_range(x) {
        sin_cos_fast_n(x)
    } else {
        let mut s = [0.0; N];
        let mut c = [0.0; N];
        for i in 0..N {
            (s[i], c[i]) = libm::sincos(x[i]);
        }
        (s, c)
    }
}

/// Square root, correctly rounded.
///
/// With `std`, the compiler's own square root (`vsqrtsd`, or `vsqrtpd` in a
/// vectorised loop). Without it, `libm`'s, which on x86-64 is an inline-asm
/// `sqrtsd`: opaque to the vectoriser, and in its legacy-SSE encoding.
/// That encoding is what made `-C target-cpu=native` builds 2.6x slower in
/// `estimate_force` (four `sqrtsd` took three quarters of its time): mixed
/// into AVX-512 code that leaves the upper register halves dirty, each one
/// waits on a merge with the whole register it writes.
#[inline(always)]
pub(crate) fn sqrt(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.sqrt()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sqrt(x)
    }
}

const AT: [f64; 11] = [
    3.333_333_333_333_293_180_27e-01,
    -1.999_999_999_987_648_324_76e-01,
    1.428_571_427_250_346_637_11e-01,
    -1.111_111_040_546_235_578_80e-01,
    9.090_887_133_436_506_561_96e-02,
    -7.691_876_205_044_829_994_95e-02,
    6.661_073_137_387_531_206_69e-02,
    -5.833_570_133_790_573_486_45e-02,
    4.976_877_994_615_932_360_17e-02,
    -3.653_157_274_421_691_552_70e-02,
    1.628_582_011_536_578_236_23e-02,
];
const PI_4_HI: f64 = core::f64::consts::FRAC_PI_4;
const PI_4_LO: f64 = 3.061_616_997_868_383_017_93e-17;
const PI_2_HI: f64 = core::f64::consts::FRAC_PI_2;
const PI_2_LO: f64 = 6.123_233_995_736_766_035_87e-17;
const PI_HI: f64 = core::f64::consts::PI;
const PI_LO: f64 = 1.224_646_799_147_353_207_17e-16;
const TAN_PI_8: f64 = 0.414_213_562_373_095_03;

/// `atan2(y, x)` for finite arguments, in `(-pi, pi]` (a negative zero `y`
/// counts as positive, so the result is never `-pi`); `atan2(0, 0) = 0`.
///
/// Branch-free, so that [`atan2_n`] vectorises: the octant reduction
/// `atan(n/d) = pi/4 + atan((n - d)/(n + d))` for `n > tan(pi/8) d` keeps
/// the polynomial's argument within `tan(pi/8)` with a single division.
#[inline(always)]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    let (ay, ax) = (y.abs(), x.abs());
    let swap = ay > ax;
    let num = if swap { ax } else { ay };
    let den = if swap { ay } else { ax };
    let big = num > TAN_PI_8 * den;
    let un = if big { num - den } else { num };
    let ud = if big { num + den } else { den };
    // den == 0 means x = y = 0: give 0.
    let u = if den > 0.0 { un / ud } else { 0.0 };
    let z = u * u;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    let p = u * (s1 + s2);
    let a = if big {
        PI_4_HI + ((PI_4_LO - p) + u)
    } else {
        u - p
    };
    let a = if swap { PI_2_HI - (a - PI_2_LO) } else { a };
    let a = if x < 0.0 { PI_HI - (a - PI_LO) } else { a };
    if y < 0.0 { -a } else { a }
}

/// [`atan2`] over arrays: one vectorisable pass.
#[inline(always)]
pub(crate) fn atan2_n<const N: usize>(y: &[f64; N], x: &[f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = atan2(y[i], x[i]);
    }
    out
}

/// Wraps an angle into `(-pi, pi]`.
#[inline(always)]
pub(crate) fn wrap_angle(a: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    if a > PI {
        a - TAU
    } else if a <= -PI {
        a + TAU
    } else {
        a
    }
}

/// `Cx(theta)` of Eq 4: rotation about the x axis.
pub fn rot_x(theta: f64) -> Mat3 {
    let (s, c) = sin_cos(theta);
    Mat3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// `Cy(theta)` of Eq 4: rotation about the y axis.
pub fn rot_y(theta: f64) -> Mat3 {
    let (s, c) = sin_cos(theta);
    Mat3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// `Cz(theta)` of Eq 4: rotation about the z axis.
pub fn rot_z(theta: f64) -> Mat3 {
    let (s, c) = sin_cos(theta);
    Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Mirror of a point or free vector across the sagittal plane:
/// `(x, y, z) -> (-x, y, z)`, i.e. `M v` with `M = diag(-1, 1, 1)`.
#[inline]
pub fn mirror_vector(v: &Vec3) -> Vec3 {
    Vec3::new(-v.x, v.y, v.z)
}

/// Mirror of a rotation across the sagittal plane: `M R M`, again a proper
/// rotation. It negates the entries with exactly one index equal to x.
#[inline]
pub fn mirror_rotation(r: &Mat3) -> Mat3 {
    let mut m = *r;
    m[(0, 1)] = -m[(0, 1)];
    m[(0, 2)] = -m[(0, 2)];
    m[(1, 0)] = -m[(1, 0)];
    m[(2, 0)] = -m[(2, 0)];
    m
}

/// The largest entry of `|R^T R - I|` and `det R`, from the columns of `R`
/// (shared by [`check_rotation`] and the SIMD IK kernel's per-lane check).
#[inline(always)]
pub(crate) fn rotation_errors(c: &[[f64; 3]; 3]) -> (f64, f64) {
    // R^T R - I has six distinct entries: the columns' norms and dot
    // products, written out as scalars.
    let [c0, c1, c2] = c;
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let orth = (dot(c0, c0) - 1.0)
        .abs()
        .max((dot(c1, c1) - 1.0).abs())
        .max((dot(c2, c2) - 1.0).abs())
        .max(dot(c0, c1).abs())
        .max(dot(c0, c2).abs())
        .max(dot(c1, c2).abs());
    let cross = [
        c1[1] * c2[2] - c1[2] * c2[1],
        c1[2] * c2[0] - c1[0] * c2[2],
        c1[0] * c2[1] - c1[1] * c2[0],
    ];
    (orth, dot(c0, &cross))
}

/// Checks that `r` is a proper rotation within `tol` (entries of `R^T R - I`
/// and `det R - 1`).
#[inline]
pub(crate) fn check_rotation(r: &Mat3, tol: f64) -> crate::Result<()> {
    // One sum of `v * 0` is zero only if every entry is finite.
    let nonfinite: f64 = r.iter().map(|v| v * 0.0).sum();
    if nonfinite != 0.0 {
        return Err(crate::Error::NonFinite { what: "rotation" });
    }
    let c = |j: usize| [r[(0, j)], r[(1, j)], r[(2, j)]];
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (orth, mut det) = rotation_errors(&[c(0), c(1), c(2)]);
    if det.is_nan() {
        // Entries so large that the products overflow (inf - inf): the
        // determinant of the matrix scaled to unit size, scaled back (so
        // the error reports a number, or an infinity, never NaN).
        let m = r.amax();
        let s = |j: usize| c(j).map(|v| v / m);
        let (s0, s1, s2) = (s(0), s(1), s(2));
        let sx = [
            s1[1] * s2[2] - s1[2] * s2[1],
            s1[2] * s2[0] - s1[0] * s2[2],
            s1[0] * s2[1] - s1[1] * s2[0],
        ];
        det = dot(&s0, &sx) * m * m * m;
    }
    if !(orth <= tol && (det - 1.0).abs() <= tol) {
        return Err(crate::Error::NotARotation {
            orthogonality_error: orth,
            determinant: det,
            tolerance: tol,
        });
    }
    Ok(())
}

#[inline]
pub(crate) fn finite3(v: &Vec3, what: &'static str) -> crate::Result<()> {
    if v.x.is_finite() && v.y.is_finite() && v.z.is_finite() {
        Ok(())
    } else {
        Err(crate::Error::NonFinite { what })
    }
}

#[inline]
pub(crate) fn finite_joints(q: &crate::Joints, what: &'static str) -> crate::Result<()> {
    // One sum is finite only if every term is; cheaper than seven branches.
    let s: f64 = q.iter().map(|v| v * 0.0).sum();
    if s == 0.0 {
        Ok(())
    } else {
        Err(crate::Error::NonFinite { what })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / f64::EPSILON / b.abs().max(f64::MIN_POSITIVE)
    }

    #[test]
    fn sin_cos_match_libm() {
        let mut worst: f64 = 0.0;
        let mut x = -FAST_REDUCTION_LIMIT * 1.01;
        // Dense near the joint ranges, sparse out to the fast-reduction limit.
        while x < FAST_REDUCTION_LIMIT * 1.01 {
            let (s, c) = sin_cos(x);
            let (ls, lc) = libm::sincos(x);
            worst = worst.max((s - ls).abs()).max((c - lc).abs());
            x += if x.abs() < 10.0 { 1.0e-4 } else { 0.37 };
        }
        assert!(worst < 4.0 * f64::EPSILON, "{worst:e}");
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let xs = [0.1, -2.0, 3.0, 7.5, -100.0, 1e4, 0.0];
        let (s7, c7) = sin_cos_n(&xs);
        for i in 0..7 {
            assert_eq!((s7[i], c7[i]), sin_cos(xs[i]));
        }
        let (sb, _) = sin_cos_n(&[1e300, 0.5]);
        assert_eq!(sb[0], libm::sin(1e300));
        for x in [1e300, -1e20, f64::NAN, f64::INFINITY] {
            let (s, c) = sin_cos(x);
            let (ls, lc) = libm::sincos(x);
            assert!(s.to_bits() == ls.to_bits() && c.to_bits() == lc.to_bits());
        }
    }

    #[test]
    fn atan2_matches_libm() {
        let mut worst: f64 = 0.0;
        let n = 2000;
        for i in 0..n {
            for j in 0..n {
                let y = -1.5 + 3.0 * i as f64 / n as f64;
                let x = -1.5 + 3.0 * j as f64 / n as f64 + 1e-7;
                let a = atan2(y, x);
                let l = libm::atan2(y, x);
                worst = worst.max(ulps(a, l));
            }
        }
        assert!(worst < 2.0, "{worst} ulp");
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert_eq!(atan2(-0.0, -1.0), core::f64::consts::PI);
        assert_eq!(atan2(1e-300, 1.0), 1e-300);
        assert!((atan2(1.0, 0.0) - core::f64::consts::FRAC_PI_2).abs() == 0.0);
        let ys = [0.3, -0.2, 5.0, -7.0, 0.0];
        let xs = [1.0, -3.0, 0.1, -0.1, -1.0];
        let a = atan2_n(&ys, &xs);
        for i in 0..5 {
            assert_eq!(a[i], atan2(ys[i], xs[i]));
        }
    }
}
