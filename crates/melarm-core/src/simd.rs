//! SIMD levels, chosen at run time, and the lane type of the batch kernels.
//!
//! The batch kernels ([`crate::batch`]) put several postures in one vector:
//! every quantity of the closed-form chain (Eqs 1-6), the gravity torques
//! (Eqs 12-18), the external torques (Eqs 19-25), the Jacobian, the force
//! estimate (its normal equations and closed-form eigenvalues) and full IK
//! is a `Lanes` value holding one number per posture, and every operation on it
//! is one elementwise loop the compiler turns into a vector instruction. The
//! same generic code, instantiated with `f64`, is the single call, so a
//! batch result equals the single call's bit for bit by construction
//! (IEEE arithmetic is the same in every lane, and nothing is fused).
//!
//! Which instructions those loops become is chosen once per process:
//! - [`SimdLevel::Avx512`]: AVX-512 (F, VL, DQ, BW, CD), 8 postures a vector;
//! - [`SimdLevel::Avx2`]: AVX2 and FMA, 4 postures a vector;
//! - [`SimdLevel::Portable`]: the build's own target (SSE2 on a baseline
//!   x86-64), 4 postures in pairs of vectors.
//!
//! The detection and the switch into code compiled for a level are the
//! `pulp` crate's (`V3`/`V4::try_new`, `vectorize`): it keeps the one
//! `unsafe` this needs (calling a `#[target_feature]` function after
//! checking the CPU has the feature) in a crate made and audited for it,
//! so this crate still forbids unsafe code. Its generic vector API is not
//! used: the kernels stay plain arithmetic on arrays, which is what lets the
//! single call and the batch share them. Detection needs `std`; without it
//! only the portable level exists (compile with `-C target-feature` or
//! `-C target-cpu` to make that level wider).
//!
//! `MELARM_SIMD=portable|avx2|avx512|auto` forces a level for tests and
//! comparisons (read once, at the first batch call). A level the CPU lacks
//! falls back to the best one it has below it; an unknown value is ignored
//! (with a warning on stderr), as is an unset or `auto` one.

// Index loops on purpose: the elementwise loops over the lanes are what
// the vectoriser turns into single instructions.
#![allow(clippy::needless_range_loop)]

use core::ops::{Add, Div, Mul, Neg, Sub};

/// A real number type of the shared kernels: `f64` for one posture,
/// [`Lanes`] for several.
pub(crate) trait Real:
    Copy
    + core::fmt::Debug
    + PartialEq
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A per-lane condition.
    type Mask: Copy;
    /// The same value in every lane.
    fn splat(v: f64) -> Self;
    /// `self > o`, lane by lane (false for NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// `self <= o`, lane by lane (false for NaN).
    fn le(self, o: Self) -> Self::Mask;
    /// `if m { a } else { b }`, lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// The correctly rounded square root ([`crate::math`]'s).
    fn sqrt(self) -> Self;
    /// `f64::max`, lane by lane (a NaN operand gives the other one).
    fn max(self, o: Self) -> Self;
    /// [`crate::math`]'s `atan2`, lane by lane.
    fn atan2(self, x: Self) -> Self;
    /// [`crate::math`]'s `wrap_angle`, lane by lane.
    fn wrap_angle(self) -> Self;
    /// [`crate::math`]'s `sin_cos`, lane by lane.
    fn sin_cos(self) -> (Self, Self);
    /// `f64::clamp(self, -1.0, 1.0)`, lane by lane (NaN stays NaN).
    fn clamp_unit(self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn gt(self, o: f64) -> bool {
        self > o
    }
    #[inline(always)]
    fn le(self, o: f64) -> bool {
        self <= o
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m { a } else { b }
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        crate::math::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: f64) -> f64 {
        f64::max(self, o)
    }
    #[inline(always)]
    fn atan2(self, x: f64) -> f64 {
        crate::math::atan2(self, x)
    }
    #[inline(always)]
    fn wrap_angle(self) -> f64 {
        crate::math::wrap_angle(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        crate::math::sin_cos(self)
    }
    #[inline(always)]
    fn clamp_unit(self) -> f64 {
        self.clamp(-1.0, 1.0)
    }
}

/// `N` numbers, one per posture, with elementwise arithmetic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Lanes<const N: usize>(pub [f64; N]);

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for Lanes<N> {
            type Output = Lanes<N>;
            #[inline(always)]
            fn $f(self, o: Lanes<N>) -> Lanes<N> {
                let mut r = [0.0; N];
                for i in 0..N {
                    r[i] = self.0[i] $op o.0[i];
                }
                Lanes(r)
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Lanes<N>;
    #[inline(always)]
    fn neg(self) -> Lanes<N> {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = -self.0[i];
        }
        Lanes(r)
    }
}

/// Applies a scalar function lane by lane (one vectorisable loop).
#[inline(always)]
fn map<const N: usize>(a: Lanes<N>, f: impl Fn(f64) -> f64) -> Lanes<N> {
    let mut r = [0.0; N];
    for i in 0..N {
        r[i] = f(a.0[i]);
    }
    Lanes(r)
}

impl<const N: usize> Real for Lanes<N> {
    type Mask = [bool; N];
    #[inline(always)]
    fn splat(v: f64) -> Lanes<N> {
        Lanes([v; N])
    }
    #[inline(always)]
    fn gt(self, o: Lanes<N>) -> [bool; N] {
        let mut m = [false; N];
        for i in 0..N {
            m[i] = self.0[i] > o.0[i];
        }
        m
    }
    #[inline(always)]
    fn le(self, o: Lanes<N>) -> [bool; N] {
        let mut m = [false; N];
        for i in 0..N {
            m[i] = self.0[i] <= o.0[i];
        }
        m
    }
    #[inline(always)]
    fn select(m: [bool; N], a: Lanes<N>, b: Lanes<N>) -> Lanes<N> {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = if m[i] { a.0[i] } else { b.0[i] };
        }
        Lanes(r)
    }
    #[inline(always)]
    fn sqrt(self) -> Lanes<N> {
        map(self, crate::math::sqrt)
    }
    #[inline(always)]
    fn max(self, o: Lanes<N>) -> Lanes<N> {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = f64::max(self.0[i], o.0[i]);
        }
        Lanes(r)
    }
    #[inline(always)]
    fn atan2(self, x: Lanes<N>) -> Lanes<N> {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = crate::math::atan2(self.0[i], x.0[i]);
        }
        Lanes(r)
    }
    #[inline(always)]
    fn wrap_angle(self) -> Lanes<N> {
        map(self, crate::math::wrap_angle)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Lanes<N>, Lanes<N>) {
        // All lanes in the fast range (the common case): one vector pass of
        // the kernel crate::math::sin_cos uses there; else lane by lane.
        if crate::math::fast_range(&self.0) {
            crate::math::sin_cos_lanes(self)
        } else {
            let mut s = [0.0; N];
            let mut c = [0.0; N];
            for i in 0..N {
                (s[i], c[i]) = crate::math::sin_cos(self.0[i]);
            }
            (Lanes(s), Lanes(c))
        }
    }
    #[inline(always)]
    fn clamp_unit(self) -> Lanes<N> {
        map(self, |v| v.clamp(-1.0, 1.0))
    }
}

/// An instruction-set level for the batch kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SimdLevel {
    /// What the build targets (SSE2 for a baseline x86-64 build).
    Portable,
    /// AVX2 with FMA (x86-64-v3). FMA is never used to fuse: results equal
    /// the portable level's bit for bit.
    Avx2,
    /// AVX-512 F, VL, DQ, BW and CD (x86-64-v4).
    Avx512,
}

impl SimdLevel {
    /// Every level, narrowest first.
    pub const ALL: [SimdLevel; 3] = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512];

    /// The level's name, as `MELARM_SIMD` spells it.
    pub const fn name(self) -> &'static str {
        match self {
            SimdLevel::Portable => "portable",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }

    /// The level named `name` (`"portable"`, `"avx2"`, `"avx512"`), if any.
    pub fn from_name(name: &str) -> Option<SimdLevel> {
        SimdLevel::ALL.into_iter().find(|l| l.name() == name)
    }

    /// Whether this CPU (and this build) can run the level. The portable
    /// level always can; the others need `std` (run-time detection) on
    /// x86-64.
    pub fn is_available(self) -> bool {
        match self {
            SimdLevel::Portable => true,
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            SimdLevel::Avx2 => pulp::x86::V3::is_available(),
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            SimdLevel::Avx512 => pulp::x86::V4::is_available(),
            #[allow(unreachable_patterns)]
            _ => false,
        }
    }

    /// The widest level this CPU can run.
    pub fn best() -> SimdLevel {
        SimdLevel::best_up_to(SimdLevel::Avx512)
    }

    /// The widest available level not wider than `self`.
    pub fn best_up_to(self) -> SimdLevel {
        SimdLevel::ALL
            .into_iter()
            .rev()
            .find(|l| *l as u8 <= self as u8 && l.is_available())
            .unwrap_or(SimdLevel::Portable)
    }

    /// The level the batch functions use: `MELARM_SIMD` if set (see the
    /// module docs), else [`SimdLevel::best`]. Decided at the first call and
    /// kept for the life of the process.
    pub fn current() -> SimdLevel {
        current_level()
    }

    /// The level single calls (one posture) use: [`SimdLevel::current`],
    /// but never AVX-512. One posture fills at most one 8-lane vector (the
    /// seven joints' sines and cosines), and measured on this project's
    /// machine AVX-512 made single calls slower than AVX2 (external torques
    /// 87 ns against 47, full IK 166 against 142), while it makes the
    /// batches faster (8 postures a vector).
    pub fn single() -> SimdLevel {
        match SimdLevel::current() {
            SimdLevel::Avx512 => SimdLevel::Avx2.best_up_to(),
            l => l,
        }
    }

    /// How many postures one kernel call of this level processes.
    pub const fn lanes(self) -> usize {
        match self {
            SimdLevel::Portable | SimdLevel::Avx2 => 4,
            SimdLevel::Avx512 => 8,
        }
    }
}

impl core::fmt::Display for SimdLevel {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(feature = "std")]
fn current_level() -> SimdLevel {
    static LEVEL: std::sync::OnceLock<SimdLevel> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(|| {
        let forced = std::env::var("MELARM_SIMD").ok();
        match forced.as_deref().map(str::trim) {
            None | Some("") | Some("auto") => SimdLevel::best(),
            Some(name) => match SimdLevel::from_name(name) {
                Some(l) => l.best_up_to(),
                None => {
                    std::eprintln!(
                        "melarm: MELARM_SIMD={name:?} is not one of portable, avx2, avx512, auto; \
                         using {}",
                        SimdLevel::best()
                    );
                    SimdLevel::best()
                }
            },
        }
    })
}

#[cfg(not(feature = "std"))]
fn current_level() -> SimdLevel {
    SimdLevel::Portable
}

/// A value a closure can only consume: capturing it makes the closure
/// `FnOnce` only, so that calling it by value runs the closure body itself,
/// which is `#[inline(always)]`, and not the compiler's `call_once` shim,
/// which is not. (Through the shim, LLVM declined to inline the large IK
/// kernel into the code built for AVX2/AVX-512, and that kernel ran as
/// SSE2 code at every level.)
#[cfg(all(feature = "std", target_arch = "x86_64"))]
pub(crate) struct Once;

/// Runs `$body` compiled for `$level`, with the const `$n` set to that
/// level's lane count. A level the CPU lacks runs the portable code (the
/// public entry points only pass available levels; this keeps the match
/// total and safe).
macro_rules! dispatch {
    ($level:expr, $n:ident => $body:expr) => {{
        #[allow(unreachable_patterns)]
        match $level {
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            $crate::simd::SimdLevel::Avx512 => {
                $crate::simd::on_level!(pulp::x86::V4, 8, $n => $body)
            }
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            $crate::simd::SimdLevel::Avx2 => {
                $crate::simd::on_level!(pulp::x86::V3, 4, $n => $body)
            }
            _ => {
                const $n: usize = 4;
                $body
            }
        }
    }};
}

/// One arm of [`dispatch`]: `$body` inside `$token`'s `vectorize` with
/// `$n = $lanes`, or the portable code if the CPU lacks the level.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
macro_rules! on_level {
    ($token:path, $lanes:literal, $n:ident => $body:expr) => {
        match <$token>::try_new() {
            Some(s) => {
                let once = $crate::simd::Once;
                s.vectorize(
                    #[inline(always)]
                    move || {
                        let _once = once;
                        const $n: usize = $lanes;
                        $body
                    },
                )
            }
            None => {
                const $n: usize = 4;
                $body
            }
        }
    };
}
pub(crate) use dispatch;
#[cfg(all(feature = "std", target_arch = "x86_64"))]
pub(crate) use on_level;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for l in SimdLevel::ALL {
            assert_eq!(SimdLevel::from_name(l.name()), Some(l));
        }
        assert_eq!(SimdLevel::from_name("sse9"), None);
    }

    #[test]
    fn fallback_stays_at_or_below_the_request() {
        for l in SimdLevel::ALL {
            let b = l.best_up_to();
            assert!(b as u8 <= l as u8 && b.is_available());
        }
        assert!(SimdLevel::Portable.is_available());
    }

    #[test]
    fn lanes_match_elementwise_f64() {
        let a = Lanes([1.0, -2.5, 3.0e-300, f64::MAX]);
        let b = Lanes([3.0, 0.5, 7.0, 2.0]);
        let r = (a * b + a) / b - -a;
        for i in 0..4 {
            let (x, y) = (a.0[i], b.0[i]);
            assert_eq!(r.0[i].to_bits(), ((x * y + x) / y - -x).to_bits());
        }
    }
}
