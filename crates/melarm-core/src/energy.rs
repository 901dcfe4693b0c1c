//! The potential energy of a chain arm along its swivel, and its exact
//! minimum over the feasible arcs.
//!
//! On one branch (elbow, shoulder, wrist) the energy of the seven bodies is
//! `E(phi) = F(phi) + P(phi) / rho_s(phi) + Q(phi) / rho_w(phi)`: `F` a trig
//! form (the upper arm, the forearm, and the parts of the other bodies that
//! turn rigidly with them), `P` and `Q` products of trig forms (bodies 1, 2
//! and 5, 6, whose frames turn by `t1`, `t3` and `t5`, `t7`, whose sines and
//! cosines are forms over `rho_s = cos t2` and `rho_w = cos t6`), each `rho`
//! the root of a sum of squares of forms. Nothing here samples: the minimum
//! over an arc is found by branch and bound on intervals of the swivel.
//! An arc or interval is first given a floor: `F`'s least value there, in
//! closed form, less the most the other terms can take from it (each is a
//! body's centre turned about its joint's axis, so at most its weighted
//! distance from it); one whose floor cannot beat the best found is
//! dropped without an enclosure.
//! Each interval's slope `E'(I)` is enclosed by interval arithmetic on dual
//! numbers: where it keeps one sign the minimum is at an end; otherwise the
//! lines from the interval's ends and middle with the slope's extremes
//! (or the energy's own enclosure, where higher) bound it below. Where the curvature `E''(I)` (second-order dual
//! numbers) is positive the interval's one minimum is found by Newton's
//! method and certified by convexity. Every interval that could hold a
//! lower energy than the best found is kept and split, each half carrying
//! its bound from those lines (a half that the best found by the time it
//! is taken up has overtaken is dropped unevaluated), so the answer is the
//! global minimum over the arc to [`ENERGY_TOLERANCE`].

use core::f64::consts::PI;
use core::ops::{Add, Mul, Neg, Sub};

use crate::math::{sin_cos, wrap_angle};
use crate::swivel::{Arc, SwivelMap, rotated_dot_abc};
use crate::{Mat3, Vec3};

/// How close to the least energy over an arc (joules, relative to the
/// arm's weight times its reach) the minimum is certified.
pub(crate) const ENERGY_TOLERANCE: f64 = 1e-12;

/// Narrowest swivel interval the search splits, radians.
const NARROWEST: f64 = 1e-11;

/// Most intervals the search bounds on one arc (a bound on the work; most
/// arcs of an ordinary target take one or two, and a test over thousands of
/// targets, gimbal and vertical-axis postures among them, checks that none
/// comes near it). Past it the best energy found is returned uncertified.
const BUDGET: usize = 2048;

/// Depth of the search's stack. The search splits only intervals wider than
/// [`NARROWEST`], so none lies more than `log2(2 pi / NARROWEST)` halvings
/// below its arc, and depth first the stack holds one pending half per
/// level plus the two just pushed: it can never fill.
const STACK: usize = 64;
const _: () = assert!(2.0 * PI / NARROWEST < (1u64 << (STACK - 2)) as f64);

/// Widest interval on which the search tests the energy for convexity
/// (wider ones' curvature enclosures rarely exclude zero).
const CONVEX_WIDTH: f64 = 0.5;

/// A closed interval of reals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct I {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

impl I {
    /// The whole real line.
    const WHOLE: I = I {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };
    pub(crate) fn point(v: f64) -> I {
        I { lo: v, hi: v }
    }
    fn contains_zero(&self) -> bool {
        self.lo <= 0.0 && 0.0 <= self.hi
    }
    /// Widened by `e` on each side.
    fn widen(self, e: f64) -> I {
        I {
            lo: self.lo - e,
            hi: self.hi + e,
        }
    }
}

impl Add for I {
    type Output = I;
    #[inline(always)]
    fn add(self, o: I) -> I {
        I {
            lo: self.lo + o.lo,
            hi: self.hi + o.hi,
        }
    }
}
impl Sub for I {
    type Output = I;
    #[inline(always)]
    fn sub(self, o: I) -> I {
        I {
            lo: self.lo - o.hi,
            hi: self.hi - o.lo,
        }
    }
}
impl Neg for I {
    type Output = I;
    #[inline(always)]
    fn neg(self) -> I {
        I {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}
impl Mul for I {
    type Output = I;
    #[inline(always)]
    fn mul(self, o: I) -> I {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        // A NaN (0 * inf) makes the interval the whole line; so does a sum
        // of an infinity of each sign, whose product interval is the whole
        // line anyway. One test of the sum instead of one per product, and
        // plain comparisons (no NaN can reach them) instead of `f64::min`.
        if (p[0] + p[1] + p[2] + p[3]).is_nan() {
            return I::WHOLE;
        }
        let lo = min2(min2(p[0], p[1]), min2(p[2], p[3]));
        let hi = max2(max2(p[0], p[1]), max2(p[2], p[3]));
        I { lo, hi }
    }
}

/// A lower bound on a function over an interval of width `w`, given its
/// values `a` and `b` at the ends and its slope within `[lo, hi]` (`lo <= 0
/// <= hi`): the function lies above both lines `a + lo t` and
/// `b - hi (w - t)`, so above their crossing (clamped to the interval),
/// and the bound is never above `min(a, b)`. Minus infinity where the slope
/// is unbounded.
#[inline(always)]
fn cross(a: f64, b: f64, lo: f64, hi: f64, w: f64) -> f64 {
    // a + lo t = b - hi (w - t)  =>  t = (b - a - hi w) / (lo - hi).
    let span = hi - lo;
    if !span.is_finite() {
        // No bound on the slope (or NaN): none on the function.
        return f64::NEG_INFINITY;
    }
    if span <= 0.0 {
        return a.min(b);
    }
    let t = ((a - b + hi * w) / span).clamp(0.0, w);
    (a + lo * t).min(a.min(b))
}

/// The smaller of two numbers that are not NaN.
#[inline(always)]
fn min2(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The larger of two numbers that are not NaN.
#[inline(always)]
fn max2(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// The numbers the energy is computed in: plain values, and intervals.
pub(crate) trait Num:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    fn c(v: f64) -> Self;
    /// `x * k` for a constant `k`: one product per bound, where `x * c(k)`
    /// would multiply by a constant's zero derivative and take four.
    fn scale(self, k: f64) -> Self;
    /// `1 / x`.
    fn recip(self) -> Self;
    /// `sqrt(max(x, 0))`.
    fn sqrt0(self) -> Self;
    /// `x * x`; an interval's square never holds a negative number (its
    /// product with itself would, where it holds zero).
    #[inline(always)]
    fn sq(self) -> Self {
        self * self
    }
}

impl Num for f64 {
    #[inline(always)]
    fn c(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn scale(self, k: f64) -> f64 {
        self * k
    }
    #[inline(always)]
    fn recip(self) -> f64 {
        1.0 / self
    }
    #[inline(always)]
    fn sqrt0(self) -> f64 {
        crate::math::sqrt(self.max(0.0))
    }
}

impl Num for I {
    #[inline(always)]
    fn c(v: f64) -> I {
        I::point(v)
    }
    #[inline(always)]
    fn scale(self, k: f64) -> I {
        let (a, b) = (self.lo * k, self.hi * k);
        if (a + b).is_nan() {
            // 0 * inf.
            return I::WHOLE;
        }
        // Without a branch on the sign of `k`, which changes from one
        // constant to the next.
        I {
            lo: min2(a, b),
            hi: max2(a, b),
        }
    }
    #[inline(always)]
    fn recip(self) -> I {
        if self.contains_zero() {
            I::WHOLE
        } else {
            I {
                lo: 1.0 / self.hi,
                hi: 1.0 / self.lo,
            }
        }
    }
    #[inline(always)]
    fn sq(self) -> I {
        let (a, b) = (self.lo * self.lo, self.hi * self.hi);
        if self.contains_zero() {
            I {
                lo: 0.0,
                hi: max2(a, b),
            }
        } else {
            I {
                lo: min2(a, b),
                hi: max2(a, b),
            }
        }
    }
    #[inline(always)]
    fn sqrt0(self) -> I {
        I {
            lo: crate::math::sqrt(self.lo.max(0.0)),
            hi: crate::math::sqrt(self.hi.max(0.0)),
        }
    }
}

/// A value and its derivative along the swivel.
#[derive(Debug, Clone, Copy)]
struct D<T> {
    v: T,
    d: T,
}

/// `Add`, `Sub` and `Neg` of a tuple of numbers and its derivatives, part
/// by part.
macro_rules! parts_ops {
    ($t:ident { $($f:ident),+ }) => {
        impl<T: Num> Add for $t<T> {
            type Output = $t<T>;
            #[inline(always)]
            fn add(self, o: $t<T>) -> $t<T> {
                $t { $($f: self.$f + o.$f),+ }
            }
        }
        impl<T: Num> Sub for $t<T> {
            type Output = $t<T>;
            #[inline(always)]
            fn sub(self, o: $t<T>) -> $t<T> {
                $t { $($f: self.$f - o.$f),+ }
            }
        }
        impl<T: Num> Neg for $t<T> {
            type Output = $t<T>;
            #[inline(always)]
            fn neg(self) -> $t<T> {
                $t { $($f: -self.$f),+ }
            }
        }
    };
}

parts_ops!(D { v, d });

impl<T: Num> Mul for D<T> {
    type Output = D<T>;
    #[inline(always)]
    fn mul(self, o: D<T>) -> D<T> {
        D {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
        }
    }
}
impl<T: Num> Num for D<T> {
    #[inline(always)]
    fn c(v: f64) -> D<T> {
        D {
            v: T::c(v),
            d: T::c(0.0),
        }
    }
    #[inline(always)]
    fn scale(self, k: f64) -> D<T> {
        D {
            v: self.v.scale(k),
            d: self.d.scale(k),
        }
    }
    #[inline(always)]
    fn recip(self) -> D<T> {
        let r = self.v.recip();
        D {
            v: r,
            d: -(self.d * r.sq()),
        }
    }
    #[inline(always)]
    fn sqrt0(self) -> D<T> {
        let s = self.v.sqrt0();
        // d sqrt(x) = dx / (2 sqrt(x)).
        D {
            v: s,
            d: self.d * s.scale(2.0).recip(),
        }
    }
    #[inline(always)]
    fn sq(self) -> D<T> {
        D {
            v: self.v.sq(),
            d: (self.v * self.d).scale(2.0),
        }
    }
}

/// A value and its first and second derivatives along the swivel.
#[derive(Debug, Clone, Copy)]
struct D2<T> {
    v: T,
    d: T,
    dd: T,
}

parts_ops!(D2 { v, d, dd });

impl<T: Num> Mul for D2<T> {
    type Output = D2<T>;
    #[inline(always)]
    fn mul(self, o: D2<T>) -> D2<T> {
        // (u v)'' = u'' v + 2 u' v' + u v''.
        D2 {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
            dd: self.dd * o.v + (self.d * o.d).scale(2.0) + self.v * o.dd,
        }
    }
}
impl<T: Num> Num for D2<T> {
    #[inline(always)]
    fn c(v: f64) -> D2<T> {
        D2 {
            v: T::c(v),
            d: T::c(0.0),
            dd: T::c(0.0),
        }
    }
    #[inline(always)]
    fn scale(self, k: f64) -> D2<T> {
        D2 {
            v: self.v.scale(k),
            d: self.d.scale(k),
            dd: self.dd.scale(k),
        }
    }
    #[inline(always)]
    fn recip(self) -> D2<T> {
        // r = 1 / v: r' = -v' r^2, r'' = -v'' r^2 + 2 v'^2 r^3.
        let r = self.v.recip();
        let r2 = r.sq();
        D2 {
            v: r,
            d: -(self.d * r2),
            dd: (self.d.sq() * r2 * r).scale(2.0) - self.dd * r2,
        }
    }
    #[inline(always)]
    fn sqrt0(self) -> D2<T> {
        // s = sqrt(v): s' = v' / (2 s), s'' = (v'' - 2 s'^2) / (2 s).
        let s = self.v.sqrt0();
        let h = s.scale(2.0).recip();
        let d = self.d * h;
        D2 {
            v: s,
            d,
            dd: (self.dd - d.sq().scale(2.0)) * h,
        }
    }
    #[inline(always)]
    fn sq(self) -> D2<T> {
        // (u^2)'' = 2 u'^2 + 2 u u''.
        D2 {
            v: self.v.sq(),
            d: (self.v * self.d).scale(2.0),
            dd: (self.d.sq() + self.v * self.dd).scale(2.0),
        }
    }
}

/// A form `a sin + b cos + c` of the swivel in the numbers `Self`, from
/// the swivel's sine and cosine in `S` (numbers or intervals): its value,
/// and for the dual numbers its derivatives `a cos - b sin` and
/// `-(a sin + b cos)`.
trait Form<S>: Num {
    fn form(k: &[f64; 3], s: S, c: S) -> Self;
    /// A function of half the swivel as one of the swivel: its
    /// derivatives halved and quartered.
    fn half(self) -> Self;
}

impl Form<f64> for f64 {
    #[inline(always)]
    fn form(k: &[f64; 3], s: f64, c: f64) -> f64 {
        k[0] * s + k[1] * c + k[2]
    }
    #[inline(always)]
    fn half(self) -> f64 {
        self
    }
}

impl<S: Num> Form<S> for D<S> {
    #[inline(always)]
    fn form(k: &[f64; 3], s: S, c: S) -> D<S> {
        D {
            v: s.scale(k[0]) + c.scale(k[1]) + S::c(k[2]),
            d: c.scale(k[0]) - s.scale(k[1]),
        }
    }
    #[inline(always)]
    fn half(self) -> D<S> {
        D {
            v: self.v,
            d: self.d.scale(0.5),
        }
    }
}

impl<S: Num> Form<S> for D2<S> {
    #[inline(always)]
    fn form(k: &[f64; 3], s: S, c: S) -> D2<S> {
        let v = s.scale(k[0]) + c.scale(k[1]);
        D2 {
            v: v + S::c(k[2]),
            d: c.scale(k[0]) - s.scale(k[1]),
            dd: -v,
        }
    }
    #[inline(always)]
    fn half(self) -> D2<S> {
        D2 {
            v: self.v,
            d: self.d.scale(0.5),
            dd: self.dd.scale(0.25),
        }
    }
}

/// The sine and cosine of the swivel over an interval `[x, y]` (width at
/// most a turn).
#[inline(always)]
pub(crate) fn sin_cos_interval(x: f64, y: f64) -> (I, I) {
    let (sx, cx) = sin_cos(x);
    let (sy, cy) = sin_cos(y);
    let mut s = I {
        lo: sx.min(sy),
        hi: sx.max(sy),
    };
    let mut c = I {
        lo: cx.min(cy),
        hi: cx.max(cy),
    };
    // The extremes inside: sine at pi/2 + k pi, cosine at k pi.
    let has = |a: f64| {
        let k = libm::ceil((x - a) / (2.0 * PI));
        a + k * 2.0 * PI <= y
    };
    if has(PI / 2.0) {
        s.hi = 1.0;
    }
    if has(-PI / 2.0) {
        s.lo = -1.0;
    }
    if has(0.0) {
        c.hi = 1.0;
    }
    if has(PI) {
        c.lo = -1.0;
    }
    // Rounding of the end values: a few units of the last place.
    (s.widen(4.0 * f64::EPSILON), c.widen(4.0 * f64::EPSILON))
}

/// The energy of one target's branches along the swivel: the forms and
/// constants of the module docs.
pub(crate) struct EnergyMap {
    /// `n1, d1, s2, n3, d3, n5, d5, s6, n7, d7`, then `W0, W1`
    /// (`up . C_e e_k`) and `V1` (`up . C_w e_k`; `V0 = W0`).
    forms: [[f64; 3]; FORMS - 1],
    /// The energy of the parts that turn rigidly with the swivel, and the
    /// constant part, per elbow branch (`F` of the module docs).
    rigid: [[f64; 3]; 2],
    /// The constants of each body's term (see [`EnergyMap::new`]).
    k: Consts,
    /// The shoulder's and the wrist's gimbal where the circle passes near
    /// one.
    gimbals: [Option<Gimbal>; 2],
}

/// Where `rho_s` (or `rho_w`) is least on the circle, at `phi*`, and the
/// four forms over it (`n1, d1, n3, d3`, or `n5, d5, n7, d7`) rewritten
/// about it. With `u = phi - phi*`, `sigma = sin(u / 2)` and
/// `kappa = cos(u / 2)`, each form is
/// `f = 2 sigma (A kappa - F sigma) + r` (`A = f'(phi*)`, `F + c = r =
/// f(phi*)`). At a gimbal every such form vanishes with `rho` (`r = 0`),
/// and the term `(forms) / rho` is `0 / 0` there: its enclosure over an
/// interval beside the gimbal stays wide however narrow the interval, and
/// the search would split it to the narrowest width. The term is
/// homogeneous of degree zero in the four forms, so it equals the same
/// term of `f / (2 sigma) = A kappa - F sigma + r / (2 sigma)` times the
/// sign of `sigma`: smooth on either side, with tight enclosures (the term
/// jumps at the gimbal itself, where the wrist's or shoulder's two
/// branches meet).
///
/// Near a gimbal the circle misses (`rho > 0` at its least), `r` is not
/// zero and `r / (2 sigma)` grows without bound at `phi*` instead: there
/// the forms are left as they are, within `clear` of `phi*` (where `rho`
/// is still at most a few times its least, and its enclosures are tight).
/// A gimbal the circle meets to within rounding is exact (`r = 0`): the
/// search splits each arc there and takes each side's limit at its end.
#[derive(Debug, Clone, Copy)]
struct Gimbal {
    at: f64,
    /// On the circle to within rounding.
    exact: bool,
    /// How far from `phi*` the rewritten forms are used, radians.
    clear: f64,
    /// The forms' indices among the fifteen.
    slots: [usize; 4],
    /// Per form: `[-F, A, 0]` (a form in `u / 2`) and `r`.
    forms: [([f64; 3], f64); 4],
}

/// The gimbals a target's swivel circle passes through (to within
/// rounding): each swivel with the two joints (indices) whose axes
/// coincide there, the shoulder's 1 and 3, the wrist's 5 and 7.
pub(crate) type ExactGimbals = [Option<(f64, [usize; 2])>; 2];

/// The shoulder's and the wrist's gimbal: the sine form that is `+/-1`
/// there, the four forms rewritten about it (the first two the root sum of
/// squares of `rho`), and the two joints whose axes coincide there.
const GIMBAL_SPECS: [(usize, [usize; 4], [usize; 2]); 2] =
    [(2, [0, 1, 3, 4], [0, 2]), (7, [8, 9, 5, 6], [4, 6])];

/// The gimbals the circle passes near, from the forms (see [`Gimbal`]).
fn gimbals_of(forms: &[[f64; 3]]) -> [Option<Gimbal>; 2] {
    GIMBAL_SPECS.map(|(v, slots, _)| Gimbal::find(forms, v, slots))
}

/// The exact ones among `gimbals`.
fn exact_of(gimbals: &[Option<Gimbal>; 2]) -> ExactGimbals {
    core::array::from_fn(|k| {
        gimbals[k]
            .filter(|g| g.exact)
            .map(|g| (g.at, GIMBAL_SPECS[k].2))
    })
}

/// [`ExactGimbals`] of a target from its swivel map's forms
/// ([`SwivelMap::forms`]).
pub(crate) fn exact_gimbals(forms: &[[f64; 3]]) -> ExactGimbals {
    exact_of(&gimbals_of(forms))
}

/// The forms an energy evaluation takes: the swivel map's ten, `W0, W1,
/// V1`, and the rigid part of the branch's elbow.
const FORMS: usize = 14;

/// How close the circle must come to a gimbal (`rho` at its least) for
/// the energy to be evaluated about it. The rewriting is exact anywhere;
/// it costs a sine and cosine more, and pays only near one.
const GIMBAL_NEAR: f64 = 0.1;

/// How far from a gimbal, radians, the rewritten forms are used for an
/// interval's enclosures: farther off `rho` is large, and the plain
/// forms' enclosures are as tight and cheaper.
const GIMBAL_REACH: f64 = 0.3;

/// How far from a gimbal, radians, a point's energy is evaluated with the
/// rewritten forms (closer, the plain forms lose digits to cancellation).
const GIMBAL_POINT: f64 = 1e-2;

/// The least `rho` on the circle below which a gimbal counts as on it:
/// rounding alone leaves it at about 1e-16 for a bent elbow, but up to
/// about 1e-12 for one nearly straight (where the circle is small and its
/// forms lose digits).
const GIMBAL_EXACT: f64 = 1e-9;

/// How far from an exact gimbal the search's answer is taken (the posture
/// at the gimbal itself is any of a circle of them, and those nearest it
/// are ill-conditioned): radians, its energy at most about this many times
/// the slope above the side's limit.
const GIMBAL_STEP: f64 = 1e-8;

impl Gimbal {
    /// The gimbal of the sine form `v` (`sin t2`, or `sin t6`) if the
    /// circle passes within [`GIMBAL_NEAR`] of it, with `forms[slots]`
    /// rewritten about it.
    fn find(forms: &[[f64; 3]], v: usize, slots: [usize; 4]) -> Option<Gimbal> {
        // slots[0..2]: the two forms whose root sum of squares is rho.
        let [a, b, c] = forms[v];
        let r = crate::math::sqrt(a * a + b * b);
        let peak = c.abs() + r;
        // rho^2 = 1 - v^2 at its least, where |v| is greatest.
        if !(r > 0.0 && 1.0 - peak * peak < GIMBAL_NEAR * GIMBAL_NEAR) {
            return None;
        }
        let at = if c >= 0.0 {
            crate::math::atan2(a, b)
        } else {
            crate::math::atan2(-a, -b)
        };
        let (s, co) = sin_cos(at);
        let forms = slots.map(|i| {
            let [a, b, c] = forms[i];
            let f1 = a * co - b * s;
            let f0 = a * s + b * co;
            ([-f0, f1, 0.0], f0 + c)
        });
        // rho ~ sqrt(rho_min^2 + (A u)^2) about phi*, rho_min from its two
        // forms' values there (1 - v^2 would lose half the digits).
        let [(k0, r0), (k1, r1)] = [forms[0], forms[1]];
        let rho_min = crate::math::sqrt(r0 * r0 + r1 * r1);
        let rate = crate::math::sqrt(k0[1] * k0[1] + k1[1] * k1[1]);
        let exact = rho_min <= GIMBAL_EXACT;
        let forms = if exact {
            forms.map(|(k, _)| (k, 0.0))
        } else {
            forms
        };
        let clear = if exact { 0.0 } else { 4.0 * rho_min / rate };
        Some(Gimbal {
            at,
            exact,
            clear,
            slots,
            forms,
        })
    }

    /// The four forms as functions of `u / 2` from its sine and cosine
    /// `(sh, ch)`, in the numbers `T`.
    fn rewritten<S: Copy, T: Form<S>>(&self, (sh, ch): (S, S), f: &mut [T; FORMS]) {
        // 1 / (2 sigma), once for the four (none at an exact gimbal).
        let inv = (!self.exact).then(|| T::form(&[2.0, 0.0, 0.0], sh, ch).half().recip());
        for (i, &(k, r)) in self.slots.iter().zip(&self.forms) {
            let g = T::form(&k, sh, ch).half();
            f[*i] = match inv {
                Some(inv) => g + inv.scale(r),
                None => g,
            };
        }
    }

    /// The half swivel's sine and cosine at `phi`, and the sign of
    /// `sigma`; at an exact gimbal itself the limit from the `side` given
    /// (+1 from above, -1 from below; `None` for 0). Far from the gimbal
    /// (beyond [`GIMBAL_POINT`]) the plain forms are as accurate: `None`.
    #[inline(always)]
    fn at_point(&self, phi: f64, side: f64) -> Option<((f64, f64), f64)> {
        let u = wrap_angle(phi - self.at);
        if u == 0.0 {
            return (self.exact && side != 0.0).then_some(((0.0, 1.0), side));
        }
        let a = u.abs();
        (a >= self.clear && a < GIMBAL_POINT)
            .then(|| (sin_cos(0.5 * u), if u > 0.0 { 1.0 } else { -1.0 }))
    }

    /// The same over `[x, y]`; `None` where it holds the gimbal inside or
    /// lies within `clear` of it, and farther from it than
    /// [`GIMBAL_REACH`] (there the plain forms' enclosures are as tight).
    #[inline(always)]
    fn over(&self, x: f64, y: f64) -> Option<((I, I), f64)> {
        let (ux, uy) = (x - self.at, y - self.at);
        // x, y in [-pi, pi] and the gimbal in (-pi, pi]: u within
        // (-2 pi, 2 pi), where sigma's sign changes only at 0 (and the
        // gimbal is also at +/-2 pi).
        let (gap, sign) = if ux >= 0.0 {
            (ux.min(2.0 * PI - uy), 1.0)
        } else if uy <= 0.0 {
            ((-uy).min(ux + 2.0 * PI), -1.0)
        } else {
            return None;
        };
        (gap >= self.clear && gap <= GIMBAL_REACH)
            .then(|| (sin_cos_interval(0.5 * ux, 0.5 * uy), sign))
    }
}

/// Weighted centre-of-gravity components of the bodies whose terms are
/// not rigid: bodies 1 and 6, and the parts of bodies 2 and 5 off their
/// axes.
struct Consts {
    /// Body 1: `m1 (up_y c_y + up_z c_z)`, `m1 (up_z c_y - up_y c_z)`.
    b1: [f64; 2],
    /// Body 2: `m2 x`, `m2 y` (its `z` turns rigidly).
    b2: [f64; 2],
    /// Body 5: `m5 x`, `m5 y` (likewise).
    b5: [f64; 2],
    /// Body 6: `m6 (k1 y + k2 z)`, `m6 (k1 z - k2 y)`.
    b6: [f64; 2],
    /// The most those terms add to the rigid part, or take from it: each
    /// is a weighted centre `(x, y)` turned by a joint's angle and
    /// projected on a vertical of length at most 1 (the terms of
    /// [`EnergyMap::energy`] over `rho`, whose forms over `rho` are the
    /// joints' cosines and sines), so at most `|(x, y)|`.
    loose: f64,
    /// The weight's scale, for the tolerance: `g sum m (l1 + l2 + l3)`.
    scale: f64,
    gravity: f64,
}

impl EnergyMap {
    /// The energy map of a target: `map` its swivel map (melarm's frame),
    /// `circle_axis` the shoulder-wrist direction, `e0` the columns of
    /// `C_e(0)` and `C_w(0)` (`[e0, e1, e2, w1, w2]`), `up` the base
    /// frame's `z` in melarm's frame, `k` the hand frame `C_h`, `wrist` the
    /// wrist from the shoulder (melarm's frame).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        map: &SwivelMap,
        axis: &Vec3,
        frames0: &[Vec3; 5],
        up: &Vec3,
        k: &Mat3,
        wrist: &Vec3,
        masses: &[f64; 7],
        coms: &[Vec3; 7],
        lengths: &[f64; 3],
        gravity: f64,
    ) -> EnergyMap {
        let mut forms = [[0.0; 3]; 13];
        forms[..10].copy_from_slice(&map.forms());
        let [e0, e1, e2, w1, w2] = frames0;
        let (we0, we1, we2) = (
            rotated_dot_abc(axis, e0, up),
            rotated_dot_abc(axis, e1, up),
            rotated_dot_abc(axis, e2, up),
        );
        let (wv1, wv2) = (rotated_dot_abc(axis, w1, up), rotated_dot_abc(axis, w2, up));
        (forms[10], forms[11], forms[12]) = (we0, we1, wv1);
        let m = masses;
        let c = coms;
        let kc = |j: usize| up.dot(&k.column(j).into_owned());
        let (k0, k1, k2) = (kc(0), kc(1), kc(2));
        let scale = gravity * m.iter().sum::<f64>() * (lengths[0] + lengths[1] + lengths[2]);
        // Bodies 3 and 4 turn with C_e and C_w (the elbow flip turns their
        // x and y; body 4 hangs from the elbow), and bodies 2 and 5 along
        // their axes: one form per elbow branch, with everything that does
        // not move with the swivel as its constant. One form, not the sum
        // of five, so that its enclosure over an interval is as tight as
        // one form's.
        let constant = m[0] * up.x * c[0].x
            + m[5] * k0 * c[5].x
            + m[6] * up.dot(&(k * c[6]))
            + (m[4] + m[5] + m[6]) * up.dot(wrist);
        let rigid = |g: f64| {
            let terms = [
                (we0, g * (m[2] * c[2].x + m[3] * c[3].x)),
                (we1, g * m[2] * c[2].y),
                (we2, m[2] * c[2].z - lengths[0] * m[3] + m[1] * c[1].z),
                (wv1, g * m[3] * c[3].y),
                (wv2, m[3] * c[3].z + m[4] * c[4].z),
            ];
            let mut f = [0.0, 0.0, constant];
            for (form, w) in terms {
                for (v, x) in f.iter_mut().zip(form) {
                    *v += w * x;
                }
            }
            f
        };
        let b1 = [
            m[0] * (up.y * c[0].y + up.z * c[0].z),
            m[0] * (up.z * c[0].y - up.y * c[0].z),
        ];
        let b2 = [m[1] * c[1].x, m[1] * c[1].y];
        let b5 = [m[4] * c[4].x, m[4] * c[4].y];
        let b6 = [
            m[5] * (k1 * c[5].y + k2 * c[5].z),
            m[5] * (k1 * c[5].z - k2 * c[5].y),
        ];
        let norm = |v: [f64; 2]| crate::math::sqrt(v[0] * v[0] + v[1] * v[1]);
        EnergyMap {
            gimbals: gimbals_of(&forms),
            forms,
            rigid: [rigid(1.0), rigid(-1.0)],
            k: Consts {
                loose: norm(b1) + norm(b2) + norm(b5) + norm(b6),
                b1,
                b2,
                b5,
                b6,
                scale: scale.max(f64::MIN_POSITIVE),
                gravity,
            },
        }
    }

    /// The energy (over gravity) on branch `b` (the order of
    /// [`crate::ik_all`]) from the forms' values `f` (and derivatives, in
    /// the dual numbers).
    #[inline(always)]
    fn energy<T: Num>(&self, b: usize, f: &[T; FORMS], signs: [f64; 2]) -> T {
        let k = &self.k;
        let sh = if b & 2 == 0 { signs[0] } else { -signs[0] };
        let wr = if b & 1 == 0 { signs[1] } else { -signs[1] };
        let [n1, d1, _, n3, d3, n5, d5, _, n7, d7, w0, w1, v1, rigid] = *f;
        let v0 = w0;
        let rho_s = (d1.sq() + n1.sq()).sqrt0();
        let rho_w = (d7.sq() + n7.sq()).sqrt0();
        // Bodies 1 and 2: cos and sin of t1 and t3 are (d, n) / rho_s.
        let p = (d1.scale(k.b1[0])
            + n1.scale(k.b1[1])
            + d3 * (w0.scale(k.b2[0]) + w1.scale(k.b2[1]))
            + n3 * (w0.scale(k.b2[1]) - w1.scale(k.b2[0])))
        .scale(sh);
        // Bodies 5 and 6: cos and sin of t5 and t7 are (d, n) / rho_w.
        let q = (d5 * (v0.scale(k.b5[0]) + v1.scale(k.b5[1]))
            + n5 * (v1.scale(k.b5[0]) - v0.scale(k.b5[1]))
            + d7.scale(k.b6[0])
            + n7.scale(k.b6[1]))
        .scale(wr);
        rigid + p * rho_s.recip() + q * rho_w.recip()
    }

    /// The energy over gravity on branch `b` from the swivel's sine and
    /// cosine `(s, c)` (numbers or intervals), in the numbers `T` (values,
    /// or with derivatives); `near` the half swivels' sines and cosines
    /// about the gimbals, with sigma's sign, where the forms are rewritten
    /// about them (see [`Gimbal`]).
    #[inline(always)]
    fn eval<S: Copy, T: Form<S>>(
        &self,
        b: usize,
        (s, c): (S, S),
        near: [Option<((S, S), f64)>; 2],
    ) -> T {
        // A plain loop: `array::from_fn` is not always inlined here, and
        // its result is then copied.
        let mut f = [T::c(0.0); FORMS];
        let forms = self.forms.iter().chain([&self.rigid[b >> 2]]);
        for (v, k) in f.iter_mut().zip(forms) {
            *v = T::form(k, s, c);
        }
        let mut signs = [1.0; 2];
        for ((g, n), sign) in self.gimbals.iter().zip(near).zip(&mut signs) {
            if let (Some(g), Some((half, sg))) = (g, n) {
                g.rewritten(half, &mut f);
                *sign = sg;
            }
        }
        self.energy(b, &f, signs)
    }

    /// [`EnergyMap::eval`] at `phi` (at an exact gimbal, its limit from
    /// `side`, see [`Gimbal::at_point`]).
    #[inline(always)]
    fn eval_at<T: Form<f64>>(&self, b: usize, phi: f64, side: f64) -> T {
        if self.plain() {
            // The common case, with the gimbals' code folded away.
            return self.eval(b, sin_cos(phi), [None, None]);
        }
        // By reference: a copy of the gimbals per evaluation costs more
        // than the test.
        let near =
            core::array::from_fn(|k| self.gimbals[k].as_ref().and_then(|g| g.at_point(phi, side)));
        self.eval(b, sin_cos(phi), near)
    }

    /// [`EnergyMap::eval`] over `[x, y]`.
    #[inline(always)]
    fn eval_over<T: Form<I>>(&self, b: usize, x: f64, y: f64) -> T {
        if self.plain() {
            return self.eval(b, sin_cos_interval(x, y), [None, None]);
        }
        let near = core::array::from_fn(|k| self.gimbals[k].as_ref().and_then(|g| g.over(x, y)));
        self.eval(b, sin_cos_interval(x, y), near)
    }

    /// The energy, joules, on branch `b` at swivel `phi`.
    #[inline(always)]
    pub(crate) fn at(&self, b: usize, phi: f64) -> f64 {
        self.k.gravity * self.eval_at::<f64>(b, phi, 0.0)
    }

    /// [`exact_gimbals`] of this target.
    pub(crate) fn exact_gimbals(&self) -> ExactGimbals {
        exact_of(&self.gimbals)
    }

    /// Whether the circle passes near no gimbal (the common case).
    #[inline(always)]
    fn plain(&self) -> bool {
        matches!(self.gimbals, [None, None])
    }

    /// The energy tolerance of [`EnergyMap::minimum`], joules.
    pub(crate) fn tolerance(&self) -> f64 {
        ENERGY_TOLERANCE * self.k.scale
    }

    /// The rigid part of branch `b`'s energy at `phi`, over gravity.
    #[inline(always)]
    fn rigid_at(&self, b: usize, phi: f64) -> f64 {
        let [a, bb, c] = self.rigid[b >> 2];
        let (s, co) = sin_cos(phi);
        a * s + bb * co + c
    }

    /// A lower bound on the energy over gravity on branch `b` over `arc`:
    /// the rigid part's least value there (one form's, in closed form)
    /// less the most the other terms can take from it ([`Consts::loose`]).
    #[inline(always)]
    fn floor_over(&self, b: usize, arc: &Arc) -> f64 {
        let [a, bb, c] = self.rigid[b >> 2];
        let least = if arc.contains(crate::math::atan2(-a, -bb)) {
            c - crate::math::sqrt(a * a + bb * bb)
        } else {
            min2(self.rigid_at(b, arc.start), self.rigid_at(b, arc.end))
        };
        // Rounding, as in `bound`.
        least - self.k.loose - 1e-13 * self.k.scale / self.k.gravity
    }

    /// The energy over gravity at the end `phi` of an interval above it
    /// (`side` +1) or below it (-1).
    #[inline(always)]
    fn at_end(&self, b: usize, phi: f64, side: f64) -> f64 {
        self.eval_at::<f64>(b, phi, side)
    }

    /// The energy's value at the middle of `[x, y]`, its derivative's
    /// enclosure over it and the lower end of its own enclosure over it,
    /// over gravity.
    #[inline(always)]
    fn bound(&self, b: usize, x: f64, y: f64) -> (f64, I, f64) {
        let m = 0.5 * (x + y);
        // The arithmetic's own rounding, far below the tolerance, is
        // covered by widening the result by a relative 1e-13 of the
        // energy's scale (the operations' errors are a few units of the
        // last place of terms no larger than it).
        let e = 1e-13 * self.k.scale / self.k.gravity;
        let D { v, d } = self.eval_over::<D<I>>(b, x, y);
        (self.at(b, m) / self.k.gravity, d.widen(e), v.lo - e)
    }

    /// The enclosure of the energy's second derivative over `[x, y]`,
    /// over gravity.
    #[inline(always)]
    fn curvature(&self, b: usize, x: f64, y: f64) -> I {
        self.eval_over::<D2<I>>(b, x, y)
            .dd
            .widen(1e-13 * self.k.scale / self.k.gravity)
    }

    /// The energy and its first two derivatives at `phi`, over gravity.
    #[inline(always)]
    fn point2(&self, b: usize, phi: f64, side: f64) -> D2<f64> {
        self.eval_at::<D2<f64>>(b, phi, side)
    }

    /// The least energy over `[x, y]` where it is convex (its second
    /// derivative at least `k > 0`), with its swivel, over gravity; `ex`
    /// and `ey` are the ends' energies. With the slope at an end pointing
    /// inward that end is the minimum; otherwise Newton's method on the
    /// slope, kept inside the bracket (bisection where a step leaves it),
    /// runs until the convexity bound `E >= E(p) - E'(p)^2 / (2 k)`, which
    /// holds over the whole interval, is within `tol / 4` of `E(p)`. `None`
    /// if it does not get there (the caller then splits the interval).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn convex_minimum(
        &self,
        b: usize,
        x: f64,
        y: f64,
        ex: f64,
        ey: f64,
        k: f64,
        tol: f64,
    ) -> Option<(f64, f64)> {
        let (px, py) = (self.point2(b, x, 1.0), self.point2(b, y, -1.0));
        if px.d >= 0.0 {
            return Some((ex, x));
        }
        if py.d <= 0.0 {
            return Some((ey, y));
        }
        let (mut lo, mut hi) = (x, y);
        // The first step from the end whose slope is the smaller.
        let mut p = if -px.d < py.d {
            x - px.d / px.dd
        } else {
            y - py.d / py.dd
        };
        if !(p > lo && p < hi) {
            p = 0.5 * (x + y);
        }
        for _ in 0..40 {
            let e = self.point2(b, p, 0.0);
            if e.d * e.d <= 0.5 * tol * k {
                return Some((e.v, p));
            }
            if e.d < 0.0 {
                lo = p;
            } else {
                hi = p;
            }
            let mut next = p - e.d / e.dd;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if next == p || hi - lo <= NARROWEST {
                break;
            }
            p = next;
        }
        None
    }

    /// The least energy on branch `b` over `arc`, with its swivel: branch
    /// and bound on intervals of the swivel, each with its ends' and
    /// middle's energies and an enclosure of the slope over it. An interval
    /// is done when the slope keeps one sign (the least energy is at an
    /// end, already counted), when the lines from its three points with the
    /// slope's extremes (or the energy's own enclosure) stay above the best
    /// found less the tolerance, or
    /// when the curvature's enclosure is positive (convex: its one minimum
    /// is an end whose slope points inward, or Newton's method on the slope
    /// finds it, certified by the convexity bound); otherwise it is split.
    /// `best` is the least energy found on other arcs so far (it prunes
    /// this one).
    #[inline(always)]
    pub(crate) fn minimum(&self, b: usize, arc: &Arc, best: f64) -> Option<(f64, f64)> {
        let g = self.k.gravity;
        if g == 0.0 {
            return Some((self.at(b, arc.start), arc.start));
        }
        let tol = ENERGY_TOLERANCE * self.k.scale / g;
        let mut found: Option<(f64, f64)> = None;
        let mut upper = best / g;
        // Many of a target's arcs lie well above the least energy found on
        // the first one searched: the rigid part's floor settles them
        // without an evaluation of the energy.
        if self.floor_over(b, arc) >= upper - tol {
            return None;
        }
        let (e0, e1) = (
            self.at_end(b, arc.start, 1.0),
            self.at_end(b, arc.end, -1.0),
        );
        for (e, phi) in [(e0, arc.start), (e1, arc.end)] {
            if e < upper {
                upper = e;
                found = Some((e, phi));
            }
        }
        // Intervals still to search, with their ends' energies; an arc is
        // split at an exact gimbal inside it, each piece ending on its
        // side's limit. The answer is not taken at the gimbal itself but a
        // step from it, where the posture is one.
        // Each with a lower bound on the energy over it known when it was
        // pushed (the parent's bound on that half), so that an interval
        // the best found since has overtaken is dropped unevaluated.
        let mut stack = [(0.0f64, 0.0f64, 0.0f64, 0.0f64, f64::NEG_INFINITY); STACK];
        let mut top = 0;
        let (mut x, mut ex) = (arc.start, e0);
        let mut at = self.exact_gimbals().map(|g| g.map(|(phi, _)| phi));
        if let [Some(a), Some(b)] = at
            && b < a
        {
            at.swap(0, 1);
        }
        for gb in at.into_iter().flatten() {
            if x < gb && gb < arc.end {
                let (below, above) = (self.at_end(b, gb, -1.0), self.at_end(b, gb, 1.0));
                for (e, side) in [(below, -1.0), (above, 1.0)] {
                    let p = gb + side * GIMBAL_STEP;
                    if e < upper && x < p && p < arc.end {
                        let e = self.at_end(b, p, 0.0);
                        if e < upper {
                            upper = e;
                            found = Some((e, p));
                        }
                    }
                }
                stack[top] = (x, gb, ex, below, f64::NEG_INFINITY);
                top += 1;
                (x, ex) = (gb, above);
            }
        }
        stack[top] = (x, arc.end, ex, e1, f64::NEG_INFINITY);
        top += 1;
        let mut spent = 0;
        while top > 0 && spent < BUDGET {
            top -= 1;
            let (x, y, ex, ey, known) = stack[top];
            let piece = Arc {
                start: x,
                end: y,
                ..Arc::default()
            };
            if known >= upper - tol || self.floor_over(b, &piece) >= upper - tol {
                continue;
            }
            spent += 1;
            let (em, dd, floor) = self.bound(b, x, y);
            let m = 0.5 * (x + y);
            if em < upper {
                upper = em;
                found = Some((em, m));
            }
            let unknown = dd.lo.is_nan() || dd.hi.is_nan();
            if !unknown && (dd.lo > 0.0 || dd.hi < 0.0) {
                // Monotonic: the least energy is at an end, already counted.
                continue;
            }
            // Each half lies above the lines through its ends with the
            // slope's extremes: on [x, m] E >= max(ex + lo (t - x),
            // em - hi (m - t)), whose least value is where they cross;
            // likewise on [m, y].
            let half = 0.5 * (y - x);
            let (lo, hi) = (dd.lo.min(0.0), dd.hi.max(0.0));
            let halves = [cross(ex, em, lo, hi, half), cross(em, ey, lo, hi, half)].map(|l| {
                let l = if unknown || l.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    l
                };
                // The enclosure of the energy itself, sometimes the higher.
                if floor > l { floor } else { l }
            });
            let lower = min2(halves[0], halves[1]);
            if lower >= upper - tol || y - x <= NARROWEST {
                continue;
            }
            if y - x <= CONVEX_WIDTH {
                let k = self.curvature(b, x, y).lo;
                if k > 0.0 {
                    // Convex: one minimum, certified.
                    if let Some((e, p)) = self.convex_minimum(b, x, y, ex, ey, k, tol) {
                        if e < upper {
                            upper = e;
                            found = Some((e, p));
                        }
                        continue;
                    }
                }
            }
            if top + 2 > stack.len() {
                // Never taken (see STACK); a guard, not a panic, in no_std.
                continue;
            }
            stack[top] = (m, y, em, ey, halves[1]);
            stack[top + 1] = (x, m, ex, em, halves[0]);
            top += 2;
        }
        #[cfg(test)]
        SPENT.fetch_max(spent, core::sync::atomic::Ordering::Relaxed);
        found.map(|(e, phi)| (e * g, phi))
    }
}
/// The most intervals one arc's search has bounded (the tests report it).
#[cfg(test)]
static SPENT: core::sync::atomic::AtomicUsize = core::sync::atomic::AtomicUsize::new(0);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain_ik::ChainTarget;
    use crate::nearest::tests::{Rng, iiwa};
    use crate::{Joints, Swivel, Target, ik};

    /// The rigid part's floor, which settles arcs and intervals without an
    /// enclosure of the energy, lies below the energy: on random targets
    /// (the wrist's and the shoulder's gimbals among them), on every
    /// branch, over random arcs narrow and wide, it is never above the
    /// least of the energy sampled densely there; and the other terms
    /// never take more from the rigid part than the floor allows.
    #[test]
    fn the_rigid_floor_lies_below_the_energy() {
        let (arm, srs, lim) = iiwa();
        let mut rng = Rng(0xf100_4b0a_7d3c_2e91);
        let n = if cfg!(debug_assertions) { 50 } else { 1000 };
        let (mut closest, mut most) = (f64::INFINITY, 0.0f64);
        for i in 0..n {
            let mut q: [f64; 7] = core::array::from_fn(|j| rng.range(lim.lower[j], lim.upper[j]));
            match i % 3 {
                1 => q[5] = 0.0,
                2 => q[1] = 0.0,
                _ => {}
            }
            let pose = crate::fk(&arm, &Joints::from(q)).unwrap();
            let t = ChainTarget::new(
                &arm,
                &srs,
                Target::Hand,
                &pose.hand,
                Some(&pose.hand_rotation),
            )
            .unwrap();
            let energy = t.energy(&arm, &srs);
            for b in 0..8 {
                let x = rng.range(-PI, PI);
                let y = (x + rng.unit() * [0.01, 0.3, 2.0 * PI][i % 3]).min(PI);
                let arc = Arc {
                    start: x,
                    end: y,
                    ..Arc::default()
                };
                let floor = energy.floor_over(b, &arc) * arm.gravity();
                let mut least = f64::INFINITY;
                for k in 0..=400 {
                    let phi = x + (y - x) * k as f64 / 400.0;
                    let e = energy.at(b, phi);
                    least = least.min(e);
                    let rest = e / arm.gravity() - energy.rigid_at(b, phi);
                    let allowed = energy.k.loose;
                    most = most.max(rest.abs() / allowed);
                }
                assert!(floor <= least, "{i} {b}: {floor} > {least} on [{x}, {y}]");
                closest = closest.min(least - floor);
            }
        }
        println!(
            "smallest gap between the least energy sampled and the floor: {closest:e} J; \
             the other terms' largest share of their allowance: {most}"
        );
        assert!(most <= 1.0 + 1e-9, "{most}");
    }

    /// The search's work bound is a safety net, not a result: ordinary
    /// targets, the wrist's and the shoulder's gimbals on the circle or near
    /// it (where the energy's terms are `0 / 0`, see `Gimbal`), a swivel
    /// axis along gravity (the energy almost flat) and a nearly stretched
    /// arm all stay far below it, so every minimum is certified; and none
    /// has more energy than its source posture.
    #[test]
    fn the_least_energy_search_stays_far_inside_its_budget() {
        let (arm, srs, lim) = iiwa();
        let mut rng = Rng(0x0dd_ba11_cafe_f00d);
        let n = if cfg!(debug_assertions) { 300 } else { 6000 };
        let (mut solved, mut higher) = (0, 0);
        for i in 0..n {
            let mut q: [f64; 7] = core::array::from_fn(|j| rng.range(lim.lower[j], lim.upper[j]));
            let near = rng.range(-0.15, 0.15);
            let tiny = [0.0, 1e-12, 1e-8, 1e-4, near][(i / 6) % 5];
            match i % 6 {
                // The shoulder's and the wrist's gimbals, on the circle,
                // a little off it, or near it.
                1 => q[1] = tiny,
                2 => q[5] = tiny,
                // Nearly stretched: the edge of the workspace.
                3 => q[3] = 1e-3 * rng.unit(),
                _ => {}
            }
            let pose = crate::fk(&arm, &Joints::from(q)).unwrap();
            let (mut hand, rot) = (pose.hand, pose.hand_rotation);
            let vertical = i % 6 == 4;
            if vertical {
                // The wrist straight above or below the shoulder.
                let d = rng.range(0.2, 0.75) * if i % 12 < 6 { 1.0 } else { -1.0 };
                let wrist = srs.shoulder + Vec3::z() * d;
                hand += wrist - pose.wrist;
            }
            match ik(&arm, Target::Hand, &hand, &rot, Swivel::LOWEST_FEASIBLE) {
                Ok(low) => {
                    solved += 1;
                    let e = crate::potential_energy(&arm, &low.q).unwrap();
                    let source = crate::potential_energy(&arm, &Joints::from(q)).unwrap();
                    higher += usize::from(!vertical && e > source + 1e-9);
                }
                // The source posture is a solution.
                Err(e) => assert!(vertical, "{i}: {q:?}: {e}"),
            }
        }
        let most = SPENT.load(core::sync::atomic::Ordering::Relaxed);
        println!("{solved} of {n} solved; most intervals on one arc: {most} of {BUDGET}");
        assert_eq!(higher, 0);
        assert!(most <= BUDGET / 4, "{most} of {BUDGET}");
    }
}
