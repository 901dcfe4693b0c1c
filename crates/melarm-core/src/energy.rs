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
//! Each interval's slope `E'(I)` is enclosed by interval arithmetic on dual
//! numbers: where it keeps one sign the minimum is at an end; otherwise the
//! lines from the interval's ends and middle with the slope's extremes
//! (or the energy's own enclosure, where higher) bound it below. Where the curvature `E''(I)` (second-order dual
//! numbers) is positive the interval's one minimum is found by Newton's
//! method and certified by convexity. Every interval that could hold a
//! lower energy than the best found is kept and split, so the answer is the
//! global minimum over the arc to [`ENERGY_TOLERANCE`].

use core::f64::consts::PI;
use core::ops::{Add, Mul, Neg, Sub};

use crate::math::sin_cos;
use crate::swivel::{Arc, SwivelMap, rotated_dot_abc};
use crate::{Mat3, Vec3};

/// How close to the least energy over an arc (joules, relative to the
/// arm's weight times its reach) the minimum is certified.
pub(crate) const ENERGY_TOLERANCE: f64 = 1e-12;

/// Narrowest swivel interval the search splits, radians.
const NARROWEST: f64 = 1e-11;

/// Most intervals the search bounds on one arc (a bound on the work; most
/// arcs of an ordinary target take one or two).
const BUDGET: usize = 2048;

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
}

impl Form<f64> for f64 {
    #[inline(always)]
    fn form(k: &[f64; 3], s: f64, c: f64) -> f64 {
        k[0] * s + k[1] * c + k[2]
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
}

/// The sine and cosine of the swivel over an interval `[x, y]` (width at
/// most a turn).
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
    /// `n1, d1, s2, n3, d3, n5, d5, s6, n7, d7`, then `W0, W1, W2`
    /// (`up . C_e e_k`) and `V1, V2` (`up . C_w e_k`; `V0 = W0`).
    forms: [[f64; 3]; 15],
    /// The constants of each body's term (see [`EnergyMap::new`]).
    k: Consts,
}

/// Weighted centre-of-gravity components of the bodies whose terms vary,
/// and the constant part of the energy.
struct Consts {
    /// Body 1: `m1 (up_y c_y + up_z c_z)`, `m1 (up_z c_y - up_y c_z)`.
    b1: [f64; 2],
    /// Body 2: `m2 x`, `m2 y`, `m2 z`.
    b2: [f64; 3],
    /// Body 3: `m3 x`, `m3 y`, `m3 z`.
    b3: [f64; 3],
    /// Body 4: `m4 x`, `m4 y`, `m4 z`, and `-l1 m4` (its centre hangs from
    /// the elbow; bodies 5-7 hang from the wrist, which stays put).
    b4: [f64; 4],
    /// Body 5: `m5 x`, `m5 y`, `m5 z`.
    b5: [f64; 3],
    /// Body 6: `m6 (k1 y + k2 z)`, `m6 (k1 z - k2 y)`.
    b6: [f64; 2],
    /// Everything that does not move with the swivel, over gravity.
    constant: f64,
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
        let mut forms = [[0.0; 3]; 15];
        forms[..10].copy_from_slice(&map.forms());
        let [e0, e1, e2, w1, w2] = frames0;
        forms[10] = rotated_dot_abc(axis, e0, up);
        forms[11] = rotated_dot_abc(axis, e1, up);
        forms[12] = rotated_dot_abc(axis, e2, up);
        forms[13] = rotated_dot_abc(axis, w1, up);
        forms[14] = rotated_dot_abc(axis, w2, up);
        let m = masses;
        let c = coms;
        let kc = |j: usize| up.dot(&k.column(j).into_owned());
        let (k0, k1, k2) = (kc(0), kc(1), kc(2));
        let scale = gravity * m.iter().sum::<f64>() * (lengths[0] + lengths[1] + lengths[2]);
        EnergyMap {
            forms,
            k: Consts {
                b1: [
                    m[0] * (up.y * c[0].y + up.z * c[0].z),
                    m[0] * (up.z * c[0].y - up.y * c[0].z),
                ],
                b2: [m[1] * c[1].x, m[1] * c[1].y, m[1] * c[1].z],
                b3: [m[2] * c[2].x, m[2] * c[2].y, m[2] * c[2].z],
                b4: [
                    m[3] * c[3].x,
                    m[3] * c[3].y,
                    m[3] * c[3].z,
                    -lengths[0] * m[3],
                ],
                b5: [m[4] * c[4].x, m[4] * c[4].y, m[4] * c[4].z],
                b6: [
                    m[5] * (k1 * c[5].y + k2 * c[5].z),
                    m[5] * (k1 * c[5].z - k2 * c[5].y),
                ],
                constant: m[0] * up.x * c[0].x
                    + m[5] * k0 * c[5].x
                    + m[6] * up.dot(&(k * c[6]))
                    + (m[4] + m[5] + m[6]) * up.dot(wrist),
                scale: scale.max(f64::MIN_POSITIVE),
                gravity,
            },
        }
    }

    /// The energy (over gravity) on branch `b` (the order of
    /// [`crate::ik_all`]) from the forms' values `f` (and derivatives, in
    /// the dual numbers).
    fn energy<T: Num>(&self, b: usize, f: &[T; 15]) -> T {
        let k = &self.k;
        let g = if b & 4 == 0 { 1.0 } else { -1.0 };
        let sh = if b & 2 == 0 { 1.0 } else { -1.0 };
        let wr = if b & 1 == 0 { 1.0 } else { -1.0 };
        let [n1, d1, _, n3, d3, n5, d5, _, n7, d7, w0, w1, w2, v1, v2] = *f;
        let v0 = w0;
        let c = T::c;
        let rho_s = (d1.sq() + n1.sq()).sqrt0();
        let rho_w = (d7.sq() + n7.sq()).sqrt0();
        // Bodies 3 and 4 turn with C_e and C_w (the elbow flip turns their
        // x and y); body 4 hangs from the elbow.
        let rigid = (w0.scale(k.b3[0]) + w1.scale(k.b3[1])).scale(g)
            + w2.scale(k.b3[2])
            + (v0.scale(k.b4[0]) + v1.scale(k.b4[1])).scale(g)
            + v2.scale(k.b4[2])
            + w2.scale(k.b4[3])
            + w2.scale(k.b2[2])
            + v2.scale(k.b5[2]);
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
        rigid + p * rho_s.recip() + q * rho_w.recip() + c(k.constant)
    }

    /// The energy over gravity on branch `b` from the swivel's sine and
    /// cosine `(s, c)` (numbers or intervals), in the numbers `T` (values,
    /// or with derivatives).
    #[inline(always)]
    fn eval<S: Copy, T: Form<S>>(&self, b: usize, (s, c): (S, S)) -> T {
        let f: [T; 15] = core::array::from_fn(|i| T::form(&self.forms[i], s, c));
        self.energy(b, &f)
    }

    /// The energy, joules, on branch `b` at swivel `phi`.
    pub(crate) fn at(&self, b: usize, phi: f64) -> f64 {
        self.k.gravity * self.eval::<f64, f64>(b, sin_cos(phi))
    }

    /// The energy's value at the middle of `[x, y]`, its derivative's
    /// enclosure over it and the lower end of its own enclosure over it,
    /// over gravity.
    fn bound(&self, b: usize, x: f64, y: f64) -> (f64, I, f64) {
        let m = 0.5 * (x + y);
        // The arithmetic's own rounding, far below the tolerance, is
        // covered by widening the result by a relative 1e-13 of the
        // energy's scale (the operations' errors are a few units of the
        // last place of terms no larger than it).
        let e = 1e-13 * self.k.scale / self.k.gravity;
        let D { v, d } = self.eval::<I, D<I>>(b, sin_cos_interval(x, y));
        (self.at(b, m) / self.k.gravity, d.widen(e), v.lo - e)
    }

    /// The enclosure of the energy's second derivative over `[x, y]`,
    /// over gravity.
    fn curvature(&self, b: usize, x: f64, y: f64) -> I {
        self.eval::<I, D2<I>>(b, sin_cos_interval(x, y))
            .dd
            .widen(1e-13 * self.k.scale / self.k.gravity)
    }

    /// The energy and its first two derivatives at `phi`, over gravity.
    fn point2(&self, b: usize, phi: f64) -> D2<f64> {
        self.eval::<f64, D2<f64>>(b, sin_cos(phi))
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
        let (px, py) = (self.point2(b, x), self.point2(b, y));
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
            let e = self.point2(b, p);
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
    pub(crate) fn minimum(&self, b: usize, arc: &Arc, best: f64) -> Option<(f64, f64)> {
        let g = self.k.gravity;
        if g == 0.0 {
            return Some((self.at(b, arc.start), arc.start));
        }
        let tol = ENERGY_TOLERANCE * self.k.scale / g;
        let mut found: Option<(f64, f64)> = None;
        let mut upper = best / g;
        let (e0, e1) = (self.at(b, arc.start) / g, self.at(b, arc.end) / g);
        for (e, phi) in [(e0, arc.start), (e1, arc.end)] {
            if e < upper {
                upper = e;
                found = Some((e, phi));
            }
        }
        // Intervals still to search, with their ends' energies.
        let mut stack = [(0.0f64, 0.0f64, 0.0f64, 0.0f64); 64];
        stack[0] = (arc.start, arc.end, e0, e1);
        let mut top = 1;
        let mut spent = 0;
        while top > 0 && spent < BUDGET {
            top -= 1;
            let (x, y, ex, ey) = stack[top];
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
            let lower = cross(ex, em, lo, hi, half).min(cross(em, ey, lo, hi, half));
            let lower = if unknown || lower.is_nan() {
                f64::NEG_INFINITY
            } else {
                lower
            };
            // The enclosure of the energy itself, sometimes the higher.
            let lower = if floor > lower { floor } else { lower };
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
                // Deeper than the stack: the narrower half first next time.
                continue;
            }
            stack[top] = (m, y, em, ey);
            stack[top + 1] = (x, m, ex, em);
            top += 2;
        }
        found.map(|(e, phi)| (e * g, phi))
    }
}
