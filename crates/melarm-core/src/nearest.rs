//! The solution within the limits nearest to a seed posture
//! ([`crate::Swivel::Nearest`]): the global minimum over every feasible arc
//! of every branch of the weighted joint distance
//! `D(phi) = sum_i w_i wrap(q_i(phi) - s_i)^2`, certified, not sampled.
//!
//! Along the swivel every joint is `atan2(n, d)` of two trig forms (a
//! tangent joint) or `asin(v)` of one (a sine joint); a branch turns some
//! of them by a half turn (`q + pi`, or `pi - q` for a sine joint), and t4
//! is constant (see the swivel module). So `q_i'` and `q_i''` are rational
//! in the forms: `q' = (n' d - n d') / (n^2 + d^2)` (whose numerator is a
//! constant plus a form) or `v' / cos q`.
//!
//! The search:
//!
//! 1. An upper bound `U`: the distance at the seed's own swivel (or the
//!    point of each branch's arcs nearest to it) on every branch, the best
//!    polished by a few Newton steps along its arc.
//! 2. Closed-form pruning: where `D < U`, every joint satisfies
//!    `|wrap(q_i - s_i)| < r_i = sqrt(U / w_i)`. The boundaries
//!    `q_i = s_i +/- r_i` are the roots of one trig form each (the same
//!    equations as the limits' roots), so the swivels that can beat `U`
//!    lie on a few sub-arcs, found without sampling: the roots cut the
//!    circle, one test in the middle of each sub-arc decides it, and the
//!    feasible arcs are intersected with the result. Two joints bound the
//!    pieces (those that move fastest at the best posture: the narrowest
//!    bounds); the others only widen them, and the bounds of step 3 prune
//!    what they would have cut. A joint whose bound reaches a half turn is
//!    cut where its difference wraps (a kink of `D`) instead, and a branch
//!    whose t4 term alone exceeds `U` is dropped.
//! 3. Branch and bound on each piece: an interval `X` about a point `c`
//!    (its middle, or the best posture when that lies in its middle half),
//!    `h` the farther end's distance, is bounded below by the largest of
//!    `sum w_i min delta_i(X)^2`, the mean value `D(c) - |D'(X)| h` and the
//!    second-order form `D(c) + D'(c) t + D''(X) t^2 / 2`, `|t| <= h`, with
//!    `D'(X)` and `D''(X)` enclosed by interval arithmetic on the forms and
//!    each difference by the mean value, `delta_i(c) + q_i'(X) [-h, h]`
//!    (where that may cross a half turn only the first bound holds). An
//!    interval that cannot beat the best found is dropped, one on which
//!    `D'' > 0` holds has a single minimum, found by Newton's method kept
//!    within its bracket (`D'` increases across it), and any other is
//!    halved, the downhill half first.
//!
//! The result is the least distance over the feasible arcs to a relative
//! [`TOLERANCE`], its swivel to the last few digits.

use core::cell::Cell;
use core::f64::consts::{PI, TAU};

use crate::energy::{I, sin_cos_interval};
use crate::math::{atan2_n, sin_cos, sin_cos_n, sqrt, wrap_angle};
use crate::swivel::{Arc, Form, SwivelMap, SwivelSet};

/// How close to the least distance the answer is certified, relative to
/// `1 + U` (radians squared times the weights).
pub(crate) const TOLERANCE: f64 = 1e-12;

/// Narrowest interval the search splits, radians.
const NARROWEST: f64 = 1e-12;

/// Most intervals bounded in one search (a bound on the work: an ordinary
/// target takes a handful).
const BUDGET: usize = 4096;

/// The swivel-dependent joints: (joint index, index of its `n` or `v`
/// form, whether it is a tangent joint), as the feasible set takes them.
const JOINTS: [(usize, usize, bool); 6] = crate::swivel::SWIVEL_JOINTS;

/// How many joints bound the pieces searched (more cut the pieces finer
/// but cost roots and tests; the search's bounds prune the rest).
const SELECTED: usize = 2;

/// The tangent and the sine joints of [`JOINTS`]: (index there, form).
const TANGENTS: [(usize, usize); 4] = [(0, 0), (2, 3), (3, 5), (5, 8)];
const SINES: [(usize, usize); 2] = [(1, 2), (4, 7)];

/// Most roots of the pruning step: two equations of two roots per joint.
const MAX_ROOTS: usize = 24;

/// One solution branch in melarm's angles: which swivel-dependent joints
/// (in the order of [`JOINTS`]) it turns by a half turn (a tangent joint's
/// `q + pi`, a sine joint's `pi - q`), and its t4.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Branch {
    flip: [bool; 6],
    t4: f64,
}

impl Branch {
    /// Branch `b` of a MELARM-form arm: 0 as the solver gives it at swivel
    /// 0, 1 its elbow flip `(t3 + pi, -t4, t5 + pi)`.
    pub(crate) fn melarm(b: usize, t4: f64) -> Branch {
        let e = b == 1;
        Branch {
            flip: [false, false, e, e, false, false],
            t4: if e { -t4 } else { t4 },
        }
    }

    /// Branch `b` of a chain arm, the order of [`crate::ik_all`]:
    /// (elbow, shoulder, wrist) as binary digits.
    pub(crate) fn chain(b: usize, t4: f64) -> Branch {
        let (e, sh, wr) = ((b >> 2) & 1 == 1, (b >> 1) & 1 == 1, b & 1 == 1);
        Branch {
            flip: [sh, sh, e ^ sh, e ^ wr, wr, wr],
            t4: if e { -t4 } else { t4 },
        }
    }
}

/// An angle reduced into `(-pi, pi]`, however large.
pub(crate) fn reduce(a: f64) -> f64 {
    wrap_angle(a - TAU * libm::round(a / TAU))
}

/// The swivel-dependent joints of the base branch at one swivel: angles
/// (`atan2(n, d)`, or `asin(v)`), and their first and second derivatives.
#[derive(Debug, Clone, Copy)]
struct Point {
    theta: [f64; 8],
    d1: [f64; 6],
    d2: [f64; 6],
}

const EMPTY_POINT: Point = Point {
    theta: [0.0; 8],
    d1: [0.0; 6],
    d2: [0.0; 6],
};

/// `a sin + b cos + c`, its derivative and its second derivative.
#[inline]
fn form3(f: &Form, s: f64, c: f64) -> (f64, f64, f64) {
    let osc = f.a * s + f.b * c;
    (osc + f.c, f.a * c - f.b * s, -osc)
}

/// The same over intervals of the sine and cosine.
#[inline]
fn form3_i(f: &Form, s: I, c: I) -> (I, I, I) {
    let osc = I::point(f.a) * s + I::point(f.b) * c;
    (
        osc + I::point(f.c),
        I::point(f.a) * c - I::point(f.b) * s,
        -osc,
    )
}

fn sq_i(x: I) -> I {
    let (a, b) = (x.lo * x.lo, x.hi * x.hi);
    if x.lo <= 0.0 && 0.0 <= x.hi {
        I {
            lo: 0.0,
            hi: a.max(b),
        }
    } else {
        I {
            lo: a.min(b),
            hi: a.max(b),
        }
    }
}

fn recip_i(x: I) -> I {
    if x.lo <= 0.0 && 0.0 <= x.hi {
        I {
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        }
    } else {
        I {
            lo: 1.0 / x.hi,
            hi: 1.0 / x.lo,
        }
    }
}

/// The best posture found so far: distance, swivel, branch, arc.
#[derive(Debug, Clone, Copy)]
struct Best {
    cost: f64,
    phi: f64,
    branch: usize,
    arc: Arc,
}

/// One target's nearest-posture problem.
struct Problem<'a> {
    map: &'a SwivelMap,
    /// How many of [`JOINTS`] count: 6, or 3 without a hand rotation.
    nj: usize,
    target: [f64; 7],
    w: [f64; 7],
    branches: &'a [Branch],
    /// Per tangent joint, `n' d - n d' = k0 + k1 cos + k2 sin`.
    num: [[f64; 3]; 6],
    /// A distance reached elsewhere: what cannot beat it is pruned.
    bound: f64,
    /// The last point evaluated.
    last: Cell<(f64, Point)>,
}

impl Problem<'_> {
    /// [`Problem::eval`], remembering the last swivel (the search often
    /// asks for the same one twice: the best posture is where its Newton
    /// steps and bounds start).
    fn point(&self, phi: f64) -> Point {
        let (last, p) = self.last.get();
        if last == phi {
            return p;
        }
        let p = self.eval(phi);
        self.last.set((phi, p));
        p
    }

    fn eval(&self, phi: f64) -> Point {
        let (s, c) = sin_cos(phi);
        let f = &self.map.f;
        let mut y = [0.0; 8];
        let mut x = [1.0; 8];
        let mut d1 = [0.0; 6];
        let mut d2 = [0.0; 6];
        // Every joint, in straight-line loops of fixed length (those
        // without a hand rotation have zero forms and go unused).
        for (k, fi) in TANGENTS {
            let (n, n1, n2) = form3(&f[fi], s, c);
            let (d, e1, e2) = form3(&f[fi + 1], s, c);
            let num = n1 * d - n * e1;
            let num1 = n2 * d - n * e2;
            let inv = 1.0 / (n * n + d * d);
            let r1 = 2.0 * (n * n1 + d * e1);
            let q1 = num * inv;
            d1[k] = q1;
            d2[k] = (num1 - q1 * r1) * inv;
            y[k] = n;
            x[k] = d;
        }
        for (k, fi) in SINES {
            let (v, v1, v2) = form3(&f[fi], s, c);
            let cq = sqrt((1.0 - v * v).max(0.0));
            let inv = 1.0 / cq;
            let q1 = v1 * inv;
            d1[k] = q1;
            d2[k] = (v2 + v * q1 * q1) * inv;
            y[k] = v;
            x[k] = cq;
        }
        Point {
            theta: atan2_n(&y, &x),
            d1,
            d2,
        }
    }

    /// Branch `b`'s joint `k` (of [`JOINTS`]) at `p`: its difference from
    /// the target and the sign its derivatives take.
    #[inline]
    fn delta(&self, p: &Point, b: &Branch, k: usize) -> (f64, f64) {
        let (j, _, tangent) = JOINTS[k];
        let (q, sign) = match (b.flip[k], tangent) {
            (false, _) => (p.theta[k], 1.0),
            (true, true) => (p.theta[k] + PI, 1.0),
            (true, false) => (PI - p.theta[k], -1.0),
        };
        (wrap_angle(q - self.target[j]), sign)
    }

    /// The distance's value, first and second derivatives on branch `b`.
    fn cost(&self, p: &Point, b: &Branch) -> (f64, f64, f64) {
        let d4 = reduce(b.t4 - self.target[3]);
        let mut v = self.w[3] * d4 * d4;
        let (mut v1, mut v2) = (0.0, 0.0);
        for (k, &(j, _, _)) in JOINTS.iter().enumerate().take(self.nj) {
            let w = self.w[j];
            let (d, sign) = self.delta(p, b, k);
            let q1 = sign * p.d1[k];
            v += w * d * d;
            v1 += 2.0 * w * d * q1;
            v2 += 2.0 * w * (q1 * q1 + d * sign * p.d2[k]);
        }
        (v, v1, v2)
    }

    /// Enclosures of the base branch's `q'` and `q''` over `[x, y]`.
    fn derivs_over(&self, x: f64, y: f64) -> [(I, I); 6] {
        let (s, c) = sin_cos_interval(x, y);
        let f = &self.map.f;
        let mut out = [(I::point(0.0), I::point(0.0)); 6];
        for k in 0..self.nj {
            let (_, fi, tangent) = JOINTS[k];
            out[k] = if tangent {
                let (n, n1, _) = form3_i(&f[fi], s, c);
                let (d, e1, _) = form3_i(&f[fi + 1], s, c);
                let [k0, k1, k2] = self.num[k];
                // The numerator and its derivative as forms, free of the
                // products' dependency.
                let num = I::point(k0) + I::point(k1) * c + I::point(k2) * s;
                let num1 = I::point(k2) * c - I::point(k1) * s;
                let inv = recip_i(sq_i(n) + sq_i(d));
                let r1 = I::point(2.0) * (n * n1 + d * e1);
                let q1 = num * inv;
                (q1, (num1 - q1 * r1) * inv)
            } else {
                let (v, v1, v2) = form3_i(&f[fi], s, c);
                let c2 = I::point(1.0) - sq_i(v);
                let inv = recip_i(I {
                    lo: sqrt(c2.lo.max(0.0)),
                    hi: sqrt(c2.hi.max(0.0)),
                });
                let q1 = v1 * inv;
                (q1, (v2 + v * sq_i(q1)) * inv)
            };
        }
        out
    }

    /// Lower bounds on branch `b` over an interval of half-width `h` about
    /// the point `p`, from the enclosures `iv` over it: of `D` itself (each
    /// term's least value over its difference's enclosure), of `-|D'|`
    /// (for the mean-value bound `D(m) - |D'(X)| h`), and of `D''`. Each
    /// difference's enclosure is its value at `p` and the mean value
    /// `q'(X) [-h, h]`; where that may cross a half turn (a wrap, where
    /// `D'` jumps) only the first bound holds.
    fn bounds(&self, iv: &[(I, I); 6], p: &Point, b: &Branch, h: f64) -> (f64, f64, f64) {
        let d4 = reduce(b.t4 - self.target[3]);
        let mut v0 = self.w[3] * d4 * d4;
        let mut slope = I::point(0.0);
        let mut curv = 0.0;
        let mut smooth = true;
        for k in 0..self.nj {
            let w = self.w[JOINTS[k].0];
            if w == 0.0 {
                continue;
            }
            let (d, sign) = self.delta(p, b, k);
            let (q1, q2) = iv[k];
            let reach = q1.lo.abs().max(q1.hi.abs()) * h;
            let dx = I {
                lo: d - reach,
                hi: d + reach,
            };
            if !(dx.lo >= -PI && dx.hi <= PI) {
                // The difference may wrap inside: the unwrapped enclosure's
                // least distance to a whole turn bounds the term, and the
                // derivatives jump.
                let k = libm::round(d / TAU);
                let gap = (dx.lo - TAU * k)
                    .max(TAU * k - dx.hi)
                    .max(0.0)
                    .min(
                        (dx.lo - TAU * (k + 1.0))
                            .max(TAU * (k + 1.0) - dx.hi)
                            .max(0.0),
                    )
                    .min(
                        (dx.lo - TAU * (k - 1.0))
                            .max(TAU * (k - 1.0) - dx.hi)
                            .max(0.0),
                    );
                v0 += w * if gap.is_nan() { 0.0 } else { gap * gap };
                smooth = false;
                continue;
            }
            let (q1, q2) = if sign > 0.0 { (q1, q2) } else { (-q1, -q2) };
            v0 += w * sq_i(dx).lo;
            slope = slope + I::point(2.0 * w) * dx * q1;
            curv += 2.0 * w * (sq_i(q1).lo + (dx * q2).lo);
        }
        let steep = slope.lo.abs().max(slope.hi.abs());
        // The arithmetic is not rounded outwards: a relative margin.
        let fix = |x: f64, up: bool| {
            if x.is_nan() {
                if up { f64::INFINITY } else { f64::NEG_INFINITY }
            } else if up {
                x + 1e-12 * x.abs()
            } else {
                x - 1e-12 * x.abs()
            }
        };
        if !smooth {
            return (fix(v0, false), f64::INFINITY, f64::NEG_INFINITY);
        }
        (fix(v0, false), fix(steep, true), fix(curv, false))
    }

    fn offer(&self, best: &mut Option<Best>, cost: f64, phi: f64, branch: usize, arc: &Arc) {
        if best.is_none_or(|b| cost < b.cost) {
            *best = Some(Best {
                cost,
                phi,
                branch,
                arc: *arc,
            });
        }
    }

    /// A few Newton steps from the best posture along its arc, each kept
    /// only if it lowers the distance: a tight first bound.
    fn polish(&self, best: &mut Option<Best>) {
        let Some(b0) = *best else { return };
        let br = &self.branches[b0.branch];
        let mut p = b0.phi;
        let (mut v, mut v1, mut v2) = self.cost(&self.point(p), br);
        for _ in 0..8 {
            if v == 0.0 {
                break;
            }
            let curv = if v2 > 0.0 { v2 } else { 1.0 };
            let step = -v1 / curv;
            let next = (p + step).clamp(b0.arc.start, b0.arc.end);
            if !next.is_finite() || next == p || step.abs() <= 1e-15 * (1.0 + p.abs()) {
                break;
            }
            let (nv, n1, n2) = self.cost(&self.point(next), br);
            if nv >= v {
                break;
            }
            (p, v, v1, v2) = (next, nv, n1, n2);
            self.offer(best, v, p, b0.branch, &b0.arc);
        }
    }

    /// The exact minimum over `[x, y]` of branch `b`, where `D'' > 0`:
    /// Newton's method from `start`, kept within the bracket of the
    /// stationary point (`D'` increases across the interval), trying an end
    /// when a step points past it.
    #[allow(clippy::too_many_arguments)]
    fn convex(
        &self,
        x: f64,
        y: f64,
        start: f64,
        b: usize,
        arc: &Arc,
        best: &mut Option<Best>,
        spent: &mut usize,
    ) {
        let br = &self.branches[b];
        let (mut lo, mut hi) = (x, y);
        let (mut lo_open, mut hi_open) = (true, true);
        let mut p = start;
        for _ in 0..60 {
            *spent += 1;
            let (v, v1, v2) = self.cost(&self.point(p), br);
            self.offer(best, v, p, b, arc);
            if !(v1.is_finite() && v2.is_finite()) || v1 == 0.0 {
                return;
            }
            if v1 > 0.0 {
                hi = p;
                hi_open = p != y;
            } else {
                lo = p;
                lo_open = p != x;
            }
            if hi <= lo || (p == x && v1 > 0.0) || (p == y && v1 < 0.0) {
                return;
            }
            let step = if v2 > 0.0 { -v1 / v2 } else { f64::NAN };
            if step.abs() <= 1e-15 * (1.0 + p.abs()) {
                // Converged (a step below the last place would not move).
                return;
            }
            let mut next = p + step;
            if !(next > lo && next < hi) {
                next = if next <= lo && lo == x && lo_open {
                    lo_open = false;
                    x
                } else if next >= hi && hi == y && hi_open {
                    hi_open = false;
                    y
                } else {
                    0.5 * (lo + hi)
                };
            }
            if next == p {
                return;
            }
            p = next;
        }
    }

    /// Branch and bound over the piece `[x, y]` of `arc` on branch `b`
    /// (each interval bounded about a point `c` in its middle half, `h` its
    /// larger distance to an end).
    fn search(
        &self,
        x: f64,
        y: f64,
        b: usize,
        arc: &Arc,
        best: &mut Option<Best>,
        spent: &mut usize,
    ) {
        let br = &self.branches[b];
        let mut stack = [(0.0f64, 0.0f64); 64];
        stack[0] = (x, y);
        let mut top = 1;
        while top > 0 && *spent < BUDGET {
            top -= 1;
            let (x, y) = stack[top];
            *spent += 1;
            // Expanded about the best posture where it lies inside (its
            // point is at hand), else about the middle.
            let m = 0.5 * (x + y);
            let q = 0.25 * (y - x);
            let c = match *best {
                Some(bb) if bb.branch == b && m - q <= bb.phi && bb.phi <= m + q => bb.phi,
                _ => m,
            };
            let h = (c - x).max(y - c);
            let p = self.point(c);
            let (v, v1, _) = self.cost(&p, br);
            self.offer(best, v, c, b, arc);
            let u = best.map_or(f64::INFINITY, |b| b.cost).min(self.bound);
            let tol = TOLERANCE * (1.0 + u);
            if h == 0.0 {
                continue;
            }
            let (v0, steep, l2) = self.bounds(&self.derivs_over(x, y), &p, br, h);
            let second = if !v1.is_finite() {
                f64::NEG_INFINITY
            } else if l2 > 0.0 && v1.abs() <= l2 * h {
                v - v1 * v1 / (2.0 * l2)
            } else {
                v - v1.abs() * h + 0.5 * l2 * h * h
            };
            let lower = v0.max(v - steep * h).max(second);
            let holds_best = c != m || best.is_some_and(|bb| bb.phi == m && bb.branch == b);
            if l2 > 0.0 && (lower < u - tol || (holds_best && v1 != 0.0)) {
                // Convex here: one minimum (where the best posture is, to
                // the last digits).
                self.convex(x, y, c, b, arc, best, spent);
                continue;
            }
            if lower >= u - tol {
                continue;
            }
            if y - x <= NARROWEST || top + 2 > stack.len() {
                continue;
            }
            // Downhill first: the better bound sooner.
            let (first, second) = if v1 < 0.0 {
                ((m, y), (x, m))
            } else {
                ((x, m), (m, y))
            };
            stack[top] = second;
            stack[top + 1] = first;
            top += 2;
        }
    }
}

/// The point of `arc` nearest to `phi` around the circle.
fn closest_on(arc: &Arc, phi: f64) -> f64 {
    if arc.contains(phi) {
        return phi;
    }
    let ds = wrap_angle(arc.start - phi).abs();
    let de = wrap_angle(arc.end - phi).abs();
    if ds <= de { arc.start } else { arc.end }
}

/// The solution of least weighted joint distance to a target posture over
/// the arcs of `sets` (one per branch of `branches`): the swivel, the
/// branch's index and its arc. `target` is the seed in melarm's angles
/// (for a chain arm, `o_i + d_i q_i`), `weights` its joints' weights,
/// `seed_phi` the seed's own swivel if its elbow lies off the axis,
/// `bound` a distance already reached elsewhere (the search prunes
/// with it; the answer may then be above it, where nothing here is below).
/// Deterministic: a tie keeps the first found in a fixed order.
pub(crate) fn nearest_exact(
    map: &SwivelMap,
    sets: &[SwivelSet],
    branches: &[Branch],
    target: &[f64; 7],
    weights: &[f64; 7],
    seed_phi: Option<f64>,
    bound: f64,
) -> Option<(f64, usize, Arc)> {
    let mut num = [[0.0; 3]; 6];
    for (k, &(_, fi, tangent)) in JOINTS.iter().enumerate() {
        if tangent {
            let (n, d) = (map.f[fi], map.f[fi + 1]);
            num[k] = [
                n.a * d.b - d.a * n.b,
                n.a * d.c - d.a * n.c,
                d.b * n.c - n.b * d.c,
            ];
        }
    }
    let pr = Problem {
        map,
        nj: if map.n >= 7 { 6 } else { 3 },
        target: target.map(reduce),
        w: *weights,
        branches,
        num,
        bound,
        last: Cell::new((f64::NAN, EMPTY_POINT)),
    };
    if map.straight {
        return pr.straight(sets, seed_phi);
    }
    // 1. A first bound at the seed's swivel (or the nearest feasible one)
    // of each branch, polished.
    let mut best: Option<Best> = None;
    let mut cached: Option<(f64, Point)> = None;
    for (b, set) in sets.iter().enumerate() {
        let mut pick: Option<(f64, Arc)> = None;
        for arc in set.arcs() {
            let phi = match seed_phi {
                Some(s) => closest_on(arc, s),
                None => arc.nearest_to_zero(),
            };
            let dist = |p: f64| wrap_angle(p - seed_phi.unwrap_or(0.0)).abs();
            if pick.is_none_or(|(q, _)| dist(phi) < dist(q)) {
                pick = Some((phi, *arc));
            }
        }
        let Some((phi, arc)) = pick else { continue };
        let p = match cached {
            Some((c, p)) if c == phi => p,
            _ => {
                let p = pr.point(phi);
                cached = Some((phi, p));
                p
            }
        };
        let (v, _, _) = pr.cost(&p, &branches[b]);
        pr.offer(&mut best, v, phi, b, &arc);
    }
    let b0 = best?;
    pr.polish(&mut best);
    // 2. and 3. The pieces that can beat it, each searched. The joints
    // that bound them: the two that move fastest (weighted) at the best
    // posture, whose bounds there are the narrowest.
    let u = best.map_or(f64::INFINITY, |b| b.cost).min(pr.bound);
    let at = pr.point(best.map_or(b0.phi, |b| b.phi));
    let mut score = [-1.0f64; 6];
    for (k, &(j, _, _)) in JOINTS.iter().enumerate().take(pr.nj) {
        if pr.w[j] > 0.0 && at.d1[k].is_finite() {
            score[k] = pr.w[j] * at.d1[k] * at.d1[k];
        }
    }
    let mut select = [false; 6];
    for _ in 0..SELECTED {
        let mut top: Option<usize> = None;
        for k in 0..pr.nj {
            if !select[k] && score[k] >= 0.0 && top.is_none_or(|t| score[k] > score[t]) {
                top = Some(k);
            }
        }
        if let Some(t) = top {
            select[t] = true;
        }
    }
    let mut spent = 0;
    pr.pieces(u, select, sets, |x, y, b, arc| {
        pr.search(x, y, b, arc, &mut best, &mut spent);
    });
    #[cfg(test)]
    SPENT.fetch_max(spent, core::sync::atomic::Ordering::Relaxed);
    best.map(|b| (b.phi, b.branch, b.arc))
}

impl Problem<'_> {
    /// A straight or folded elbow: the solver's posture does not move with
    /// the swivel; the branch of least distance, at the seed's swivel.
    fn straight(&self, sets: &[SwivelSet], seed_phi: Option<f64>) -> Option<(f64, usize, Arc)> {
        let q0 = self.map.q0[0];
        let mut theta = [0.0; 8];
        for (k, &(j, _, _)) in JOINTS.iter().enumerate() {
            theta[k] = q0[j];
        }
        let p = Point {
            theta,
            d1: [0.0; 6],
            d2: [0.0; 6],
        };
        let mut best: Option<(f64, f64, usize, Arc)> = None;
        for (b, set) in sets.iter().enumerate() {
            let Some(arc) = set.arcs().first() else {
                continue;
            };
            let (v, _, _) = self.cost(&p, &self.branches[b]);
            if best.is_none_or(|x| v < x.0) {
                let phi = closest_on(arc, seed_phi.unwrap_or(0.0));
                best = Some((v, phi, b, *arc));
            }
        }
        best.map(|(_, phi, b, arc)| (phi, b, arc))
    }

    /// Calls `each(x, y, branch, arc)` for every piece of a feasible arc on
    /// which the distance may be below `u`: each `select`ed joint within
    /// `sqrt(u / w)` of its target, t4's own term below `u`; every joint of
    /// positive weight whose bound reaches a half turn is cut where its
    /// difference wraps. (Each joint left out only widens the pieces: the
    /// search's own bounds then prune them.)
    fn pieces(
        &self,
        u: f64,
        select: [bool; 6],
        sets: &[SwivelSet],
        mut each: impl FnMut(f64, f64, usize, &Arc),
    ) {
        let (roots, m, cos_r, wraps) = self.cuts(u, select);
        let subs = m + 1;
        let SubArcTests {
            con,
            nc,
            keep,
            turn,
            len,
        } = self.sub_arc_tests(&roots, m, &cos_r);
        for (b, set) in sets.iter().enumerate() {
            let br = &self.branches[b];
            let d4 = reduce(br.t4 - self.target[3]);
            if set.is_empty() || self.w[3] * d4 * d4 > u * (1.0 + 1e-9) + 1e-18 {
                continue;
            }
            let mut ins = [false; MAX_ROOTS + 1];
            for (i, x) in ins.iter_mut().enumerate().take(subs) {
                // A zero-width sub-arc (a double root) has no inside.
                *x = roots[i + 1] > roots[i]
                    && con[..nc].iter().enumerate().all(|(slot, &k)| {
                        let g = if br.flip[k] { -1.0 } else { 1.0 };
                        g * turn[i][slot] + keep[i][slot] >= (cos_r[k] - 1e-12) * len[i][slot]
                    });
            }
            let inside = |i: usize| ins[i];
            for arc in set.arcs() {
                let mut open: Option<(f64, f64)> = None;
                for i in 0..subs {
                    let (x, y) = (roots[i].max(arc.start), roots[i + 1].min(arc.end));
                    if x > y || !inside(i) {
                        continue;
                    }
                    open = match open {
                        // Adjacent inside sub-arcs form one piece, unless a
                        // wrap lies between them.
                        Some((a, e)) if e == x && !wraps => Some((a, y)),
                        Some((a, e)) => {
                            each(a, e, b, arc);
                            Some((x, y))
                        }
                        None => Some((x, y)),
                    };
                }
                if let Some((a, e)) = open {
                    each(a, e, b, arc);
                }
            }
        }
    }

    /// The boundaries of [`Problem::pieces`]: the sorted angles where a
    /// bounded joint's difference reaches its bound (or wraps), framed by
    /// `-pi` and `pi` (`roots[0..=m + 1]`); per joint the bound's cosine
    /// (-2: none); whether any joint's bound reaches a half turn.
    #[inline(always)]
    fn cuts(&self, u: f64, select: [bool; 6]) -> ([f64; MAX_ROOTS + 2], usize, [f64; 6], bool) {
        let f = &self.map.f;
        // Per joint: the bound's cosine (-2: none) and the boundaries.
        let mut cos_r = [-2.0; 6];
        let mut ys = [0.0; MAX_ROOTS];
        let mut xs = [1.0; MAX_ROOTS];
        let mut m = 0;
        let mut wraps = false;
        let mut add = |eq: Form| {
            for (x, y) in eq.points() {
                if m < MAX_ROOTS {
                    xs[m] = x;
                    ys[m] = y;
                    m += 1;
                }
            }
        };
        for k in 0..self.nj {
            let (j, fi, tangent) = JOINTS[k];
            let w = self.w[j];
            if w == 0.0 {
                continue;
            }
            let r = sqrt(u / w) * (1.0 + 1e-9) + 1e-9;
            if r < PI && !select[k] {
                continue;
            }
            let t = self.target[j];
            // Within the bound: the two boundaries. Beyond a half turn:
            // where the difference is 0 or a half turn, the wrap among them.
            let ends = if r < PI {
                cos_r[k] = libm::cos(r);
                [t - r, t + r]
            } else {
                [t, t + PI]
            };
            let count = if r < PI { 2 } else { 1 };
            wraps |= r >= PI;
            for &l in &ends[..count] {
                let (sl, cl) = sin_cos(l);
                if tangent {
                    let (n, d) = (f[fi], f[fi + 1]);
                    add(Form {
                        a: n.a * cl - d.a * sl,
                        b: n.b * cl - d.b * sl,
                        c: n.c * cl - d.c * sl,
                    });
                } else {
                    let v = f[fi];
                    add(Form { c: v.c - sl, ..v });
                    if r >= PI {
                        // A sine joint's difference wraps where
                        // sin q = -sin t.
                        add(Form { c: v.c + sl, ..v });
                    }
                }
            }
        }
        // The angles, eight lanes at a time (most targets need one pass).
        let mut roots = [0.0f64; MAX_ROOTS + 2];
        for c in 0..m.div_ceil(8) {
            let y8: [f64; 8] = core::array::from_fn(|i| ys[8 * c + i]);
            let x8: [f64; 8] = core::array::from_fn(|i| xs[8 * c + i]);
            let a8 = atan2_n(&y8, &x8);
            let top = (m - 8 * c).min(8);
            roots[1 + 8 * c..1 + 8 * c + top].copy_from_slice(&a8[..top]);
        }
        roots[1..=m].sort_unstable_by(f64::total_cmp);
        roots[0] = -PI;
        roots[m + 1] = PI;
        (roots, m, cos_r, wraps)
    }

    /// The sub-arcs' tests of [`Problem::pieces`], each sub-arc tested in
    /// its middle.
    #[inline(always)]
    fn sub_arc_tests(
        &self,
        roots: &[f64; MAX_ROOTS + 2],
        m: usize,
        cos_r: &[f64; 6],
    ) -> SubArcTests {
        let f = &self.map.f;
        // Sub-arcs [roots[i], roots[i + 1]], i < m + 1, each tested in its
        // middle: per sub-arc and bounded joint, cos(q - t) times the
        // direction's length (split into the part a branch's flip turns and
        // the part it keeps) and that length.
        let subs = m + 1;
        let mut con = [0usize; SELECTED];
        let mut nc = 0;
        for (k, c) in cos_r.iter().enumerate().take(self.nj) {
            if *c >= -1.0 && nc < SELECTED {
                con[nc] = k;
                nc += 1;
            }
        }
        let mut keep = [[0.0; SELECTED]; MAX_ROOTS + 1];
        let mut turn = [[0.0; SELECTED]; MAX_ROOTS + 1];
        let mut len = [[1.0; SELECTED]; MAX_ROOTS + 1];
        let mut ts = [(0.0, 0.0); SELECTED];
        for (t, &k) in ts.iter_mut().zip(&con[..nc]) {
            *t = sin_cos(self.target[JOINTS[k].0]);
        }
        if nc > 0 {
            for c in 0..subs.div_ceil(8) {
                let mid8: [f64; 8] = core::array::from_fn(|i| {
                    let i = (8 * c + i).min(subs - 1);
                    0.5 * (roots[i] + roots[i + 1])
                });
                let (ms, mc) = sin_cos_n(&mid8);
                for l in 0..(subs - 8 * c).min(8) {
                    let i = 8 * c + l;
                    let (s, c) = (ms[l], mc[l]);
                    let at = |g: &Form| g.a * s + g.b * c + g.c;
                    for (slot, &k) in con[..nc].iter().enumerate() {
                        let (_, fi, tangent) = JOINTS[k];
                        let (st, ct) = ts[slot];
                        if tangent {
                            let (n, d) = (at(&f[fi]), at(&f[fi + 1]));
                            turn[i][slot] = d * ct + n * st;
                            len[i][slot] = sqrt(n * n + d * d);
                        } else {
                            let v = at(&f[fi]);
                            turn[i][slot] = sqrt((1.0 - v * v).max(0.0)) * ct;
                            keep[i][slot] = v * st;
                        }
                    }
                }
            }
        }
        SubArcTests {
            con,
            nc,
            keep,
            turn,
            len,
        }
    }
}

/// Per sub-arc of [`Problem::pieces`] and bounded joint (`con[..nc]`, the
/// joints' indices): the part of `cos(q - t)` times the direction's length
/// that a branch's flip turns (`turn`) and the part it keeps (`keep`), and
/// that length (`len`).
struct SubArcTests {
    con: [usize; SELECTED],
    nc: usize,
    keep: [[f64; SELECTED]; MAX_ROOTS + 1],
    turn: [[f64; SELECTED]; MAX_ROOTS + 1],
    len: [[f64; SELECTED]; MAX_ROOTS + 1],
}

/// The most intervals one search has bounded (the tests report it).
#[cfg(test)]
static SPENT: core::sync::atomic::AtomicUsize = core::sync::atomic::AtomicUsize::new(0);

#[cfg(test)]
#[path = "../tests/common/iiwa.rs"]
pub(crate) mod iiwa_spec;

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::chain_ik::ChainTarget;
    use crate::ik::{Target, prepare};
    use crate::model::{JointLimits, LIMIT_SNAP};
    use crate::{Arm, Joints, Side};

    /// xorshift64*: deterministic sampling.
    pub(crate) struct Rng(pub(crate) u64);
    impl Rng {
        pub(crate) fn unit(&mut self) -> f64 {
            let mut x = self.0;
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            self.0 = x;
            (x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
        pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
    }

    /// The iiwa as a chain arm: the arm, its chain and its limits.
    pub(crate) fn iiwa() -> (Arm, crate::srs::Srs, JointLimits) {
        let arm = Arm::from_chain(&iiwa_spec::iiwa()).unwrap();
        (arm, *arm.chain().unwrap(), *arm.limits().unwrap())
    }

    /// How many targets: the optimised builds run the full count.
    fn count(full: usize) -> usize {
        if cfg!(debug_assertions) {
            full / 20
        } else {
            full
        }
    }

    /// A seed for a source posture: the posture itself, near it, far, or
    /// anywhere, and weights (some zero).
    fn seed_and_weights(rng: &mut Rng, q: &[f64; 7], i: usize) -> ([f64; 7], [f64; 7]) {
        let spread = [0.0, 1e-3, 0.01, 0.1, 0.5, 3.0][i % 6];
        let seed: [f64; 7] = core::array::from_fn(|j| q[j] + rng.range(-spread, spread));
        let seed = if i % 7 == 6 && !i.is_multiple_of(6) {
            core::array::from_fn(|_| rng.range(-3.1, 3.1))
        } else {
            seed
        };
        let w: [f64; 7] = if i.is_multiple_of(3) {
            [1.0; 7]
        } else {
            core::array::from_fn(|_| {
                if rng.unit() < 0.1 {
                    0.0
                } else {
                    rng.range(0.05, 3.0)
                }
            })
        };
        (seed, w)
    }

    const DENSE: usize = 20_000;
    /// The chain arm's eight branches: fewer swivels each.
    const DENSE_CHAIN: usize = 5_000;

    #[test]
    fn the_branches_angles_and_derivatives_are_the_maps() {
        let arm = Arm::melarm(Side::Right);
        let mut rng = Rng(0x1234_5678_9abc_def1);
        let lim = JointLimits::MELARM;
        for _ in 0..50 {
            let q = Joints::from_fn(|i, _| rng.range(lim.lower[i], lim.upper[i]));
            let pose = crate::fk(&arm, &q).unwrap();
            let p = prepare(&arm, Target::Hand, &pose.hand, Some(&pose.hand_rotation)).unwrap();
            let map = p.map();
            let branches = [Branch::melarm(0, map.t4), Branch::melarm(1, map.t4)];
            let pr = problem(&map, &branches, &[0.0; 7], &[1.0; 7]);
            for _ in 0..20 {
                let phi = rng.range(-PI, PI);
                let pt = pr.point(phi);
                let (h, ph, pl) = (1e-6, pr.point(phi + 1e-6), pr.point(phi - 1e-6));
                for (b, br) in branches.iter().enumerate() {
                    let v = map.values(b, phi);
                    for (k, &(j, _, _)) in JOINTS.iter().enumerate() {
                        let (d, sign) = pr.delta(&pt, br, k);
                        assert!(wrap_angle(d - v[j]).abs() < 1e-12, "{d} {}", v[j]);
                        let num = wrap_angle(pr.delta(&ph, br, k).0 - pr.delta(&pl, br, k).0);
                        let q1 = sign * pt.d1[k];
                        assert!((num / (2.0 * h) - q1).abs() < 1e-5 * (1.0 + q1.abs()));
                        let n2 = (ph.d1[k] - pl.d1[k]) / (2.0 * h);
                        assert!((n2 - pt.d2[k]).abs() < 1e-4 * (1.0 + n2.abs()));
                    }
                    assert_eq!(br.t4, v[3]);
                }
            }
        }
    }

    pub(super) fn problem<'a>(
        map: &'a SwivelMap,
        branches: &'a [Branch],
        target: &[f64; 7],
        w: &[f64; 7],
    ) -> Problem<'a> {
        let mut num = [[0.0; 3]; 6];
        for (k, &(_, fi, tangent)) in JOINTS.iter().enumerate() {
            if tangent {
                let (n, d) = (map.f[fi], map.f[fi + 1]);
                num[k] = [
                    n.a * d.b - d.a * n.b,
                    n.a * d.c - d.a * n.c,
                    d.b * n.c - n.b * d.c,
                ];
            }
        }
        Problem {
            map,
            nj: if map.n >= 7 { 6 } else { 3 },
            target: target.map(reduce),
            w: *w,
            branches,
            num,
            bound: f64::INFINITY,
            last: Cell::new((f64::NAN, EMPTY_POINT)),
        }
    }

    /// The least distance found by solving at `n` swivels per branch
    /// and at every arc's ends, and the distance of `found`.
    fn dense(
        n: usize,
        sets: &[SwivelSet],
        found: (f64, usize, Arc),
        cost: impl Fn(usize, f64) -> Option<f64>,
    ) -> (f64, f64) {
        let mut best = f64::INFINITY;
        for (b, set) in sets.iter().enumerate() {
            if set.is_empty() {
                continue;
            }
            for i in 0..n {
                let phi = -PI + 2.0 * PI * (i as f64 + 0.5) / n as f64;
                if set.contains(phi)
                    && let Some(c) = cost(b, phi)
                {
                    best = best.min(c);
                }
            }
            for a in set.arcs() {
                for phi in [a.start, a.end] {
                    best = best.min(cost(b, phi).unwrap_or(f64::INFINITY));
                }
            }
        }
        let (phi, b, arc) = found;
        assert!(arc.contains(phi) && sets[b].arcs().contains(&arc));
        (best, cost(b, phi).unwrap_or(f64::INFINITY))
    }

    #[test]
    fn melarm_nearest_is_at_most_a_dense_search() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let lim = JointLimits::MELARM;
        let mut worst = 0.0f64;
        for i in 0..count(2000) {
            let side = if i % 2 == 0 { Side::Right } else { Side::Left };
            let arm = Arm::melarm(side);
            let q: [f64; 7] = core::array::from_fn(|j| rng.range(lim.lower[j], lim.upper[j]));
            let pose = crate::fk(&arm, &Joints::from(q)).unwrap();
            let rot = (i % 5 != 4).then_some(pose.hand_rotation);
            let (target, position) = match rot {
                Some(_) => (Target::Hand, pose.hand),
                None => (Target::Wrist, pose.wrist),
            };
            let p = prepare(&arm, target, &position, rot.as_ref()).unwrap();
            let map = p.map();
            let sets = map.branch_sets(&lim);
            let (seed, w) = seed_and_weights(&mut rng, &q, i);
            let seed_j = Joints::from(seed);
            let found = crate::swivel::nearest(&p, &map, &sets, &seed_j, &Joints::from(w))
                .expect("the source posture is feasible");
            let within = |v: &[f64; 7]| {
                (0..map.n)
                    .all(|j| lim.lower[j] - LIMIT_SNAP <= v[j] && v[j] <= lim.upper[j] + LIMIT_SNAP)
            };
            let cost = |b: usize, phi: f64| {
                let v = map.values(b, phi);
                within(&v).then(|| {
                    (0..map.n)
                        .map(|j| w[j] * reduce(v[j] - seed[j]).powi(2))
                        .sum::<f64>()
                })
            };
            let (best, got) = dense(DENSE, &sets, found, |b, phi| {
                cost(b, phi).or_else(|| {
                    // Arc ends may lie a rounding outside a limit.
                    let v = map.values(b, phi);
                    Some(
                        (0..map.n)
                            .map(|j| w[j] * reduce(v[j] - seed[j]).powi(2))
                            .sum::<f64>(),
                    )
                    .filter(|_| {
                        sets[b]
                            .arcs()
                            .iter()
                            .any(|a| a.start == phi || a.end == phi)
                    })
                })
            });
            assert!(
                got <= best + 1e-9,
                "{i}: {got} > {best} ({q:?}, {seed:?}, {w:?})"
            );
            worst = worst.max(got - best);
            if i.is_multiple_of(6) {
                // Seeded with a solution, the solution itself.
                assert!(got < 1e-20, "{i}: {got}");
            }
        }
        println!(
            "largest excess over the dense search: {worst:e}; most intervals in one search: {}",
            SPENT.load(core::sync::atomic::Ordering::Relaxed)
        );
    }

    #[test]
    fn chain_nearest_is_at_most_a_dense_search() {
        let (arm, srs, lim) = iiwa();
        let mut rng = Rng(0x5151_aaaa_0f0f_3c3c);
        let mut worst = 0.0f64;
        for i in 0..count(2000) {
            let q: [f64; 7] = core::array::from_fn(|j| rng.range(lim.lower[j], lim.upper[j]));
            let pose = crate::fk(&arm, &Joints::from(q)).unwrap();
            let rot = (i % 5 != 4).then_some(pose.hand_rotation);
            let (target, position) = match rot {
                Some(_) => (Target::Hand, pose.hand),
                None => (Target::Wrist, pose.wrist),
            };
            let t = ChainTarget::new(&arm, &srs, target, &position, rot.as_ref()).unwrap();
            let map = t.map();
            let sets = t.sets(&srs, &lim);
            let (seed, w) = seed_and_weights(&mut rng, &q, i);
            let sigma: [f64; 7] = core::array::from_fn(|j| srs.offset[j] + srs.dir[j] * seed[j]);
            let branches: [Branch; 8] = core::array::from_fn(|b| Branch::chain(b, map.t4));
            let seed_phi = t.swivel_of(&arm, &srs, &Joints::from(seed));
            let found = nearest_exact(&map, &sets, &branches, &sigma, &w, seed_phi, f64::INFINITY)
                .expect("the source posture is feasible");
            let n = map.n;
            let cost = |b: usize, phi: f64, strict: bool| {
                let tq = map.chain_values(b, phi);
                let mut c = 0.0;
                for j in 0..n {
                    let v = srs.dir[j] * (tq[j] - srs.offset[j]);
                    let mid = 0.5 * (lim.lower[j] + lim.upper[j]);
                    let v = v + libm::round((mid - v) / TAU) * TAU;
                    if strict && !(lim.lower[j] - LIMIT_SNAP <= v && v <= lim.upper[j] + LIMIT_SNAP)
                    {
                        return None;
                    }
                    c += w[j] * reduce(v - seed[j]).powi(2);
                }
                Some(c)
            };
            let (best, got) = dense(DENSE_CHAIN, &sets, found, |b, phi| {
                let end = sets[b]
                    .arcs()
                    .iter()
                    .any(|a| a.start == phi || a.end == phi);
                cost(b, phi, !end)
            });
            assert!(
                got <= best + 1e-9,
                "{i}: {got} > {best} ({q:?}, {seed:?}, {w:?})"
            );
            worst = worst.max(got - best);
            if i.is_multiple_of(6) {
                assert!(got < 1e-20, "{i}: {got}");
            }
        }
        println!(
            "largest excess over the dense search: {worst:e}; most intervals in one search: {}",
            SPENT.load(core::sync::atomic::Ordering::Relaxed)
        );
    }
}
