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
//! over an arc is found by branch and bound on intervals of the swivel,
//! each bounded by the mean-value form `E(m) + E'(I) (I - m)` with `E'(I)`
//! enclosed by interval arithmetic on dual numbers, so that every interval
//! that could hold a lower energy than the best found is kept and split.
//! The answer is the global minimum over the arc to [`ENERGY_TOLERANCE`].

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

/// Most intervals the search bounds on one arc (a bound on the work; the
/// mean-value bounds shrink with the square of the width, so an ordinary
/// arc takes a few dozen).
const BUDGET: usize = 2048;

/// A closed interval of reals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct I {
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

impl I {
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
    fn add(self, o: I) -> I {
        I {
            lo: self.lo + o.lo,
            hi: self.hi + o.hi,
        }
    }
}
impl Sub for I {
    type Output = I;
    fn sub(self, o: I) -> I {
        I {
            lo: self.lo - o.hi,
            hi: self.hi - o.lo,
        }
    }
}
impl Neg for I {
    type Output = I;
    fn neg(self) -> I {
        I {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}
impl Mul for I {
    type Output = I;
    fn mul(self, o: I) -> I {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        let (mut lo, mut hi) = (p[0], p[0]);
        for v in p {
            // A NaN (0 * inf) makes the interval the whole line.
            if v.is_nan() {
                return I {
                    lo: f64::NEG_INFINITY,
                    hi: f64::INFINITY,
                };
            }
            lo = lo.min(v);
            hi = hi.max(v);
        }
        I { lo, hi }
    }
}

/// The numbers the energy is computed in: plain values, and intervals.
pub(crate) trait Num:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    fn c(v: f64) -> Self;
    /// `1 / x`.
    fn recip(self) -> Self;
    /// `sqrt(max(x, 0))`.
    fn sqrt0(self) -> Self;
}

impl Num for f64 {
    fn c(v: f64) -> f64 {
        v
    }
    fn recip(self) -> f64 {
        1.0 / self
    }
    fn sqrt0(self) -> f64 {
        crate::math::sqrt(self.max(0.0))
    }
}

impl Num for I {
    fn c(v: f64) -> I {
        I::point(v)
    }
    fn recip(self) -> I {
        if self.contains_zero() {
            I {
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
            }
        } else {
            I {
                lo: 1.0 / self.hi,
                hi: 1.0 / self.lo,
            }
        }
    }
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

impl<T: Num> Add for D<T> {
    type Output = D<T>;
    fn add(self, o: D<T>) -> D<T> {
        D {
            v: self.v + o.v,
            d: self.d + o.d,
        }
    }
}
impl<T: Num> Sub for D<T> {
    type Output = D<T>;
    fn sub(self, o: D<T>) -> D<T> {
        D {
            v: self.v - o.v,
            d: self.d - o.d,
        }
    }
}
impl<T: Num> Neg for D<T> {
    type Output = D<T>;
    fn neg(self) -> D<T> {
        D {
            v: -self.v,
            d: -self.d,
        }
    }
}
impl<T: Num> Mul for D<T> {
    type Output = D<T>;
    fn mul(self, o: D<T>) -> D<T> {
        D {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
        }
    }
}
impl<T: Num> Num for D<T> {
    fn c(v: f64) -> D<T> {
        D {
            v: T::c(v),
            d: T::c(0.0),
        }
    }
    fn recip(self) -> D<T> {
        let r = self.v.recip();
        D {
            v: r,
            d: -(self.d * r * r),
        }
    }
    fn sqrt0(self) -> D<T> {
        let s = self.v.sqrt0();
        // d sqrt(x) = dx / (2 sqrt(x)).
        D {
            v: s,
            d: self.d * (s * T::c(2.0)).recip(),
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
        let rho_s = (d1 * d1 + n1 * n1).sqrt0();
        let rho_w = (d7 * d7 + n7 * n7).sqrt0();
        // Bodies 3 and 4 turn with C_e and C_w (the elbow flip turns their
        // x and y); body 4 hangs from the elbow.
        let rigid = (w0 * c(k.b3[0]) + w1 * c(k.b3[1])) * c(g)
            + w2 * c(k.b3[2])
            + (v0 * c(k.b4[0]) + v1 * c(k.b4[1])) * c(g)
            + v2 * c(k.b4[2])
            + w2 * c(k.b4[3])
            + w2 * c(k.b2[2])
            + v2 * c(k.b5[2]);
        // Bodies 1 and 2: cos and sin of t1 and t3 are (d, n) / rho_s.
        let p = (d1 * c(k.b1[0])
            + n1 * c(k.b1[1])
            + d3 * (w0 * c(k.b2[0]) + w1 * c(k.b2[1]))
            + n3 * (w0 * c(k.b2[1]) - w1 * c(k.b2[0])))
            * c(sh);
        // Bodies 5 and 6: cos and sin of t5 and t7 are (d, n) / rho_w.
        let q = (d5 * (v0 * c(k.b5[0]) + v1 * c(k.b5[1]))
            + n5 * (v1 * c(k.b5[0]) - v0 * c(k.b5[1]))
            + d7 * c(k.b6[0])
            + n7 * c(k.b6[1]))
            * c(wr);
        rigid + p * rho_s.recip() + q * rho_w.recip() + c(k.constant)
    }

    /// The energy, joules, on branch `b` at swivel `phi`.
    pub(crate) fn at(&self, b: usize, phi: f64) -> f64 {
        let (s, co) = sin_cos(phi);
        let f: [f64; 15] = core::array::from_fn(|i| {
            let [a, bb, cc] = self.forms[i];
            a * s + bb * co + cc
        });
        self.k.gravity * self.energy(b, &f)
    }

    /// The energy's value at `phi` and its derivative's enclosure over
    /// `[x, y]`, over gravity.
    fn bound(&self, b: usize, x: f64, y: f64) -> (f64, I) {
        let (s, c) = sin_cos_interval(x, y);
        let f: [D<I>; 15] = core::array::from_fn(|i| {
            let [a, bb, cc] = self.forms[i];
            D {
                v: I::point(a) * s + I::point(bb) * c + I::point(cc),
                d: I::point(a) * c - I::point(bb) * s,
            }
        });
        let m = 0.5 * (x + y);
        // The arithmetic's own rounding, far below the tolerance, is
        // covered by widening the result by a relative 1e-13 of the
        // energy's scale (the operations' errors are a few units of the
        // last place of terms no larger than it).
        let d = self.energy(b, &f).d;
        (
            self.at(b, m) / self.k.gravity,
            d.widen(1e-13 * self.k.scale / self.k.gravity),
        )
    }

    /// The least energy on branch `b` over `arc`, with its swivel: branch
    /// and bound, each interval bounded below by its mean-value form, an
    /// interval kept while it could hold less than the best found by more
    /// than the tolerance. `best` is the least energy found on other arcs
    /// so far (it prunes this one).
    pub(crate) fn minimum(&self, b: usize, arc: &Arc, best: f64) -> Option<(f64, f64)> {
        let g = self.k.gravity;
        if g == 0.0 {
            return Some((self.at(b, arc.start), arc.start));
        }
        let tol = ENERGY_TOLERANCE * self.k.scale / g;
        let mut found: Option<(f64, f64)> = None;
        let mut upper = best / g;
        for phi in [arc.start, arc.end] {
            let e = self.at(b, phi) / g;
            if e < upper {
                upper = e;
                found = Some((e, phi));
            }
        }
        let mut stack = [(0.0f64, 0.0f64); 64];
        let mut top = 0;
        stack[0] = (arc.start, arc.end);
        top += 1;
        let mut spent = 0;
        while top > 0 && spent < BUDGET {
            top -= 1;
            let (x, y) = stack[top];
            spent += 1;
            let (em, dd) = self.bound(b, x, y);
            let m = 0.5 * (x + y);
            if em < upper {
                upper = em;
                found = Some((em, m));
            }
            // E(I) within E(m) + E'(I) [x - m, y - m].
            let half = 0.5 * (y - x);
            let reach = dd.lo.abs().max(dd.hi.abs()) * half;
            let lower = em - if reach.is_nan() { f64::INFINITY } else { reach };
            if lower >= upper - tol || y - x <= NARROWEST {
                continue;
            }
            if top + 2 > stack.len() {
                // Deeper than the stack: the narrower half first next time.
                continue;
            }
            stack[top] = (m, y);
            stack[top + 1] = (x, m);
            top += 2;
        }
        found.map(|(e, phi)| (e * g, phi))
    }
}
