//! The exact feasible swivel set, every IK solution at a swivel, and IK that
//! follows a seed posture.
//!
//! The swivel turns the upper arm and the elbow plane rigidly about the
//! shoulder-wrist line `u`: `C_e(phi) = Rot(u, phi) C_e(0)` and
//! `C_w(phi) = Rot(u, phi) C_w(0)`, while t4 stays fixed. With Rodrigues,
//! `Rot(u, phi) = u u^T + cos(phi) (I - u u^T) + sin(phi) [u]x`, so every
//! entry of `C_e(phi)` and of `A(phi) = C_w(phi)^T K` is a *trig form*
//! `a sin(phi) + b cos(phi) + c`. Each joint is then of one of two kinds
//! (in the solver's own conventions, `cos t2 >= 0` and `cos t6 >= 0`):
//!
//! | joint | kind | from |
//! |---|---|---|
//! | t1 | tangent | `atan2(-Ce[1,2], Ce[2,2])` |
//! | t2 | sine | `sin t2 = Ce[0,2]` |
//! | t3 | tangent | `atan2(-Ce[0,1], Ce[0,0])` |
//! | t4 | constant | the elbow angle |
//! | t5 | tangent | `atan2(A[1,0], A[0,0])` |
//! | t6 | sine | `sin t6 = -A[2,0]` |
//! | t7 | tangent | `atan2(A[2,1], A[2,2])` |
//!
//! and the other elbow branch `(t3 + pi, -t4, t5 + pi)` negates both
//! arguments of t3's and t5's `atan2`. A limit `t = L` is one equation
//! `A sin(phi) + B cos(phi) + C = 0` (for a tangent joint `n cos L - d sin L
//! = 0`), with at most two roots in closed form (Shimizu et al., IEEE T-RO
//! 2008, analyse the swivel of a 7-DOF arm the same way). The roots of every
//! limit cut the circle into arcs on which feasibility is constant; one
//! evaluation inside each arc decides it, and adjacent feasible arcs merge.
//! No grid: an arc of any width is found.

use core::f64::consts::PI;

use crate::error::{Error, Result};
use crate::ik::{Candidates, DEGENERATE, ElbowCircle, Target, prepare};
use crate::kinematics::upper_frames;
use crate::math::{atan2, atan2_n, sin_cos, wrap_angle};
use crate::model::{Arm, JointLimits, LIMIT_SNAP, Side};
use crate::simd::SimdLevel;
use crate::srs::Srs;
use crate::{Joints, Mat3, Vec3};

/// Most arcs a [`SwivelSet`] can hold. The six swivel-dependent joints
/// give at most 24 limit roots (34 for limits past `+/-pi`); feasible arcs
/// alternate with infeasible ones, so a branch has at most half as many
/// arcs plus the split at `+/-pi`, and the union of two branches at most
/// twice that.
pub const MAX_ARCS: usize = 40;

/// Which limit bounds one end of a feasible arc.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Bound {
    /// Joint number 1-7; 0 where the arc ends at `+/-pi` only because arcs
    /// are stored within `[-pi, pi]` (it goes on at the other end), or for
    /// the whole circle.
    pub joint: u8,
    /// Whether it is the joint's upper limit (else the lower).
    pub upper: bool,
}

/// A closed arc of feasible swivel angles, `start <= end`, within
/// `[-pi, pi]`. An arc through `+/-pi` is stored as two pieces,
/// `[a, pi]` and `[-pi, b]`, whose ends at `+/-pi` have `joint == 0`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Arc {
    /// First angle, radians.
    pub start: f64,
    /// Last angle, radians.
    pub end: f64,
    /// The limit at `start`.
    pub start_bound: Bound,
    /// The limit at `end`.
    pub end_bound: Bound,
}

impl Arc {
    /// The angle of the arc closest to 0: 0 itself if the arc holds it,
    /// else the nearer end.
    pub(crate) fn nearest_to_zero(&self) -> f64 {
        if self.contains(0.0) {
            0.0
        } else if self.start > 0.0 {
            self.start
        } else {
            self.end
        }
    }
    /// Whether `phi` (radians, within `[-pi, pi]`) lies on the arc.
    pub fn contains(&self, phi: f64) -> bool {
        self.start <= phi && phi <= self.end
    }
    /// Length, radians.
    pub fn len(&self) -> f64 {
        self.end - self.start
    }
    /// Whether the arc is a single point.
    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}

/// A set of swivel angles: sorted, disjoint [`Arc`]s within `[-pi, pi]`,
/// in a fixed-capacity array (no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwivelSet {
    len: usize,
    arcs: [Arc; MAX_ARCS],
}

impl Default for SwivelSet {
    fn default() -> Self {
        SwivelSet::EMPTY
    }
}

impl SwivelSet {
    /// No angle.
    pub const EMPTY: SwivelSet = SwivelSet {
        len: 0,
        arcs: [Arc {
            start: 0.0,
            end: 0.0,
            start_bound: Bound {
                joint: 0,
                upper: false,
            },
            end_bound: Bound {
                joint: 0,
                upper: false,
            },
        }; MAX_ARCS],
    };

    /// The whole circle.
    pub fn full() -> SwivelSet {
        let mut s = SwivelSet::EMPTY;
        s.push(Arc {
            start: -PI,
            end: PI,
            ..Arc::default()
        });
        s
    }

    /// The arcs, sorted by `start`.
    pub fn arcs(&self) -> &[Arc] {
        &self.arcs[..self.len]
    }
    /// Number of arcs.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether no angle is feasible.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Whether `phi` (radians, any value: it is wrapped) is in the set.
    pub fn contains(&self, phi: f64) -> bool {
        let p = wrap_angle(phi);
        self.arcs().iter().any(|a| a.contains(p))
            || (p == PI && self.arcs().first().is_some_and(|a| a.start <= -PI))
    }
    /// Total length, radians.
    pub fn measure(&self) -> f64 {
        self.arcs().iter().map(Arc::len).sum()
    }
    /// The angle of smallest `|phi|` in the set (`+phi` on a tie), with the
    /// arc it lies on.
    pub fn nearest_to_zero(&self) -> Option<(f64, Arc)> {
        let mut best: Option<(f64, Arc)> = None;
        for a in self.arcs() {
            let p = a.nearest_to_zero();
            let better = match best {
                None => true,
                Some((b, _)) => p.abs() < b.abs() || (p.abs() == b.abs() && p > b),
            };
            if better {
                best = Some((p, *a));
            }
        }
        best
    }

    fn push(&mut self, a: Arc) {
        // Capacity is proven by the root count (see MAX_ARCS); a full set
        // keeps its arcs rather than panic.
        if self.len < MAX_ARCS {
            self.arcs[self.len] = a;
            self.len += 1;
        }
    }

    /// The set without the arc `a`.
    pub(crate) fn without(&self, a: &Arc) -> SwivelSet {
        let mut out = SwivelSet::EMPTY;
        for b in self.arcs().iter().filter(|b| *b != a) {
            out.push(*b);
        }
        out
    }

    /// The union of two sets. Where the union holds both `-pi` and `pi`,
    /// its arcs go on through the split at `+/-pi`, so those two ends have
    /// `joint == 0` even where a set's own arc ends there on a limit.
    pub fn union(&self, other: &SwivelSet) -> SwivelSet {
        // Merge the two sorted lists, then fuse overlapping arcs.
        let mut out = SwivelSet::EMPTY;
        let (a, b) = (self.arcs(), other.arcs());
        let (mut i, mut j) = (0, 0);
        while i < a.len() || j < b.len() {
            let next = if j >= b.len() || (i < a.len() && a[i].start <= b[j].start) {
                i += 1;
                a[i - 1]
            } else {
                j += 1;
                b[j - 1]
            };
            match out.len.checked_sub(1).map(|k| &mut out.arcs[k]) {
                Some(last) if next.start <= last.end => {
                    if next.end > last.end {
                        last.end = next.end;
                        last.end_bound = next.end_bound;
                    }
                }
                _ => out.push(next),
            }
        }
        out.close_wrap();
        out
    }

    /// Marks the ends at `+/-pi` as the storage's split where the set holds
    /// both: the arc that ends at `pi` goes on at `-pi`, whatever bounds
    /// either piece by itself. Every set a function of this module returns
    /// follows this rule, so a union built from the sub-arcs' bits and one
    /// merged from two sets agree.
    fn close_wrap(&mut self) {
        if self.len > 0 && self.arcs[0].start <= -PI && self.arcs[self.len - 1].end >= PI {
            self.arcs[0].start_bound = Bound::default();
            self.arcs[self.len - 1].end_bound = Bound::default();
        }
    }
}

/// The feasible swivel sets of a target: one per elbow branch (`t4 >= 0`
/// as the solver computes it at swivel 0, and its flip `(t3 + pi, -t4,
/// t5 + pi)`), and their union, the angles at which [`crate::ik`] finds a
/// solution within the limits. For an arm built from a chain
/// ([`crate::Arm::from_chain`]) each elbow branch's set is the union over
/// the shoulder's and the wrist's two branches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibleSwivels {
    /// `[branch t4 >= 0, flipped branch]`.
    pub branches: [SwivelSet; 2],
    /// Their union.
    pub union: SwivelSet,
}

impl FeasibleSwivels {
    /// No swivel on either branch.
    const EMPTY: FeasibleSwivels = FeasibleSwivels {
        branches: [SwivelSet::EMPTY; 2],
        union: SwivelSet::EMPTY,
    };
}

/// `a sin(phi) + b cos(phi) + c`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Form {
    pub(crate) a: f64,
    pub(crate) b: f64,
    pub(crate) c: f64,
}

impl Form {
    #[inline(always)]
    fn at(&self, s: f64, c: f64) -> f64 {
        self.a * s + self.b * c + self.c
    }
    fn neg(self) -> Form {
        Form {
            a: -self.a,
            b: -self.b,
            c: -self.c,
        }
    }
    fn lin(self, x: f64, other: Form, y: f64) -> Form {
        Form {
            a: self.a * x + other.a * y,
            b: self.b * x + other.b * y,
            c: self.c * x + other.c * y,
        }
    }
    /// The roots as points `(cos phi, sin phi)` on the unit circle: with
    /// `r^2 = a^2 + b^2`, `(x, y) = (-c (b, a) +/- sqrt(r^2 - c^2) (a, -b)) / r^2`
    /// satisfy `a y + b x + c = 0` and `x^2 + y^2 = 1` (none, one or two).
    #[inline(always)]
    pub(crate) fn points(&self) -> impl Iterator<Item = (f64, f64)> {
        let r2 = self.a * self.a + self.b * self.b;
        let scale = r2.max(self.c * self.c);
        let disc = r2 - self.c * self.c;
        let valid = r2 > 1e-28 * scale && scale.is_finite() && disc >= -1e-15 * r2;
        let q = crate::math::sqrt(disc.max(0.0));
        let inv = 1.0 / r2;
        let (x0, y0) = (-self.c * self.b * inv, -self.c * self.a * inv);
        let (dx, dy) = (q * self.a * inv, -q * self.b * inv);
        let n = if !valid {
            0
        } else if q == 0.0 {
            1
        } else {
            2
        };
        [(x0 + dx, y0 + dy), (x0 - dx, y0 - dy)].into_iter().take(n)
    }
}

/// `Rot(u, phi) v` as three forms.
#[inline(always)]
fn rotated(u: &Vec3, v: &Vec3) -> [Form; 3] {
    let uv = u.dot(v);
    let x = u.cross(v);
    core::array::from_fn(|i| Form {
        a: x[i],
        b: v[i] - uv * u[i],
        c: uv * u[i],
    })
}

/// `(Rot(u, phi) w) . k` as `(a, b, c)` of `a sin(phi) + b cos(phi) + c`.
pub(crate) fn rotated_dot_abc(u: &Vec3, w: &Vec3, k: &Vec3) -> [f64; 3] {
    let f = rotated_dot(u, w, k);
    [f.a, f.b, f.c]
}

/// `(Rot(u, phi) w) . k` as a form.
#[inline(always)]
fn rotated_dot(u: &Vec3, w: &Vec3, k: &Vec3) -> Form {
    let uw = u.dot(w);
    let uk = u.dot(k);
    Form {
        a: u.cross(w).dot(k),
        b: w.dot(k) - uw * uk,
        c: uw * uk,
    }
}

/// Most limit roots: six swivel-dependent joints, two limits, two roots,
/// and a wrap crossing per tangent joint whose limits reach past `+/-pi`.
const MAX_ROOTS: usize = 6 * 2 * 2 + 5 * 2;

/// The swivel-dependent joints: (joint index, index of its `n` or `s`
/// form, whether it is a tangent joint).
pub(crate) const SWIVEL_JOINTS: [(usize, usize, bool); 6] = [
    (0, 0, true),
    (1, 2, false),
    (2, 3, true),
    (4, 5, true),
    (5, 7, false),
    (6, 8, true),
];

/// Limit roots as points `(cos, sin)` on the unit circle, tagged with the
/// joint and side; one `atan2` pass gives the angles.
struct Roots {
    ys: [f64; MAX_ROOTS],
    xs: [f64; MAX_ROOTS],
    tags: [Bound; MAX_ROOTS],
    m: usize,
}

impl Roots {
    fn new() -> Roots {
        // All zeros (entries past `m` are never read): cleared in place.
        Roots {
            ys: [0.0; MAX_ROOTS],
            xs: [0.0; MAX_ROOTS],
            tags: [Bound::default(); MAX_ROOTS],
            m: 0,
        }
    }

    /// The roots of `eq = 0` (none, one or two), tagged `tag`.
    #[inline(always)]
    fn add(&mut self, eq: Form, tag: Bound) {
        for (x, y) in eq.points() {
            if self.m < MAX_ROOTS {
                self.xs[self.m] = x;
                self.ys[self.m] = y;
                self.tags[self.m] = tag;
                self.m += 1;
            }
        }
    }

    /// The roots sorted by angle, with the points they come from. `atan2`
    /// gives `(-pi, pi]`: -0 and pi stay as they are. The angles come in
    /// passes of eight lanes up to `m` (most targets have far fewer roots
    /// than [`MAX_ROOTS`]).
    #[inline(always)]
    fn sorted_into(&self, out: &mut Partition) {
        let m = self.m;
        let mut ang = [0.0f64; MAX_ROOTS];
        let mut i = 0;
        while i < m {
            let n = (m - i).min(8);
            let (mut y, mut x) = ([0.0f64; 8], [1.0f64; 8]);
            y[..n].copy_from_slice(&self.ys[i..i + n]);
            x[..n].copy_from_slice(&self.xs[i..i + n]);
            ang[i..i + n].copy_from_slice(&atan2_n(&y, &x)[..n]);
            i += n;
        }
        // Insertion sort of the indices: a few dozen keys at most.
        let mut order = [0u8; MAX_ROOTS];
        for k in 0..m {
            let mut j = k;
            while j > 0 && ang[order[j - 1] as usize].total_cmp(&ang[k]).is_gt() {
                order[j] = order[j - 1];
                j -= 1;
            }
            order[j] = k as u8;
        }
        out.m = m;
        for (k, &o) in order[..m].iter().enumerate() {
            let o = o as usize;
            out.roots[k] = (ang[o], self.tags[o]);
            out.xs[k] = self.xs[o];
            out.ys[k] = self.ys[o];
        }
    }
}

/// The circle cut by every limit's roots: the `m` roots sorted by angle,
/// with the points `(cos, sin)` they come from, and each sub-arc's feasible
/// branches as a bit mask (the sub-arc after root `i`; the last wraps
/// through pi). With no roots, `m = 0` and `ok[0]` holds the branches
/// feasible everywhere.
#[derive(Clone, Copy)]
pub(crate) struct Partition {
    roots: [(f64, Bound); MAX_ROOTS],
    xs: [f64; MAX_ROOTS],
    ys: [f64; MAX_ROOTS],
    m: usize,
    ok: [u8; MAX_ROOTS],
}

impl Partition {
    /// A point `(sin, cos)` inside sub-arc `i` (the one after root `i`;
    /// the last wraps through pi), from the two roots' points without a
    /// sine or cosine: the bisector is the normalised sum of the two points
    /// for a gap under pi/3, the chord turned a quarter turn clockwise up to
    /// 5 pi/3 (the sum vanishes at pi, the chord at 0 and 2 pi), and the
    /// opposite of the sum beyond.
    #[inline(always)]
    fn mid(&self, i: usize) -> (f64, f64) {
        let m = self.m;
        let j = if i + 1 < m { i + 1 } else { 0 };
        let gap = if i + 1 < m {
            self.roots[j].0 - self.roots[i].0
        } else {
            self.roots[0].0 + 2.0 * PI - self.roots[i].0
        };
        let (sx, sy) = (self.xs[i] + self.xs[j], self.ys[i] + self.ys[j]);
        let (dx, dy) = (self.xs[j] - self.xs[i], self.ys[j] - self.ys[i]);
        let (x, y) = if gap < PI / 3.0 {
            (sx, sy)
        } else if gap <= 5.0 * PI / 3.0 {
            (dy, -dx)
        } else {
            (-sx, -sy)
        };
        let inv = 1.0 / crate::math::sqrt(x * x + y * y);
        (y * inv, x * inv)
    }

    /// [`Partition::mid`] of every sub-arc, as sines and cosines.
    #[inline(always)]
    fn mids(&self) -> ([f64; MAX_ROOTS], [f64; MAX_ROOTS]) {
        // Zeros past `m` (never read): an all-zero array is cleared in
        // place, where any other constant is copied in.
        let (mut s, mut c) = ([0.0f64; MAX_ROOTS], [0.0f64; MAX_ROOTS]);
        for i in 0..self.m {
            (s[i], c[i]) = self.mid(i);
        }
        (s, c)
    }

    /// Each sub-arc's feasible branches as a bit mask, from `at(sin, cos)`
    /// in its middle; a zero-width sub-arc (a double root) has no inside.
    #[inline(always)]
    fn classify(&mut self, at: impl Fn(f64, f64) -> u8) {
        let m = self.m;
        let (ms, mc) = self.mids();
        for i in 0..m {
            let empty = i + 1 < m && self.roots[i + 1].0 <= self.roots[i].0;
            if !empty {
                self.ok[i] = at(ms[i], mc[i]);
            }
        }
    }

    /// No roots, no sub-arc decided.
    const EMPTY: Partition = Partition {
        roots: [(
            0.0,
            Bound {
                joint: 0,
                upper: false,
            },
        ); MAX_ROOTS],
        // All zeros (entries past `m` are never read): cleared in place.
        xs: [0.0; MAX_ROOTS],
        ys: [0.0; MAX_ROOTS],
        m: 0,
        ok: [0; MAX_ROOTS],
    };

    /// Whether sub-arc `i` holds a feasible branch, by `at` in its middle
    /// (a zero-width sub-arc has no inside), decided once: `state[i]` is 0
    /// while undecided, then 1 (infeasible) or 2 (feasible).
    #[inline(always)]
    fn decide(&self, i: usize, at: &impl Fn(f64, f64) -> u8, state: &mut [u8; MAX_ROOTS]) -> bool {
        if state[i] == 0 {
            let empty = i + 1 < self.m && self.roots[i + 1].0 <= self.roots[i].0;
            state[i] = if !empty && {
                let (s, c) = self.mid(i);
                at(s, c) != 0
            } {
                2
            } else {
                1
            };
        }
        state[i] == 2
    }

    /// The sub-arc that holds the feasible swivel of smallest `|phi|`
    /// (`+phi` on a tie) and that swivel, deciding only the sub-arcs
    /// nearer to zero (`state` keeps what was decided): `Some(None)` when
    /// no sub-arc is feasible, `None` where the answer would be an end at
    /// `+/-pi`.
    #[inline(always)]
    fn nearest_sub_arc(
        &self,
        at: &impl Fn(f64, f64) -> u8,
        state: &mut [u8; MAX_ROOTS],
    ) -> Option<Option<(usize, f64)>> {
        let m = self.m;
        if m == 0 {
            return None;
        }
        let r = |i: usize| self.roots[i].0;
        // Each sub-arc's point nearest to zero: along the sub-arcs before
        // the wrap one these never decrease (the ends of those before zero,
        // zero, the starts of those after it). The wrap sub-arc's two
        // pieces each have one.
        let near = |i: usize| {
            if r(i) <= 0.0 && 0.0 <= r(i + 1) {
                0.0
            } else if r(i) > 0.0 {
                r(i)
            } else {
                r(i + 1)
            }
        };
        let (hi_piece, lo_piece) = (r(m - 1), r(0));
        let near_wrap = if hi_piece <= 0.0 || lo_piece >= 0.0 {
            0.0
        } else if hi_piece <= -lo_piece {
            hi_piece
        } else {
            lo_piece
        };
        // Nearest to zero first, `+phi` on a tie, then the lower index:
        // the sub-arcs from the first at or after zero upwards, those
        // before it downwards and the wrap sub-arc, merged. (Within one
        // side a tie is a run of zero-width sub-arcs, which are infeasible,
        // so the order within it cannot change the answer.)
        let mut up = (0..m - 1).find(|&i| near(i) >= 0.0).unwrap_or(m - 1);
        let mut down = up.checked_sub(1);
        let mut wrap_left = true;
        let before = |p: f64, q: f64| p.abs() < q.abs() || (p.abs() == q.abs() && p > q);
        loop {
            let mut best: Option<(usize, f64)> = None;
            let mut offer = |i: usize, p: f64| {
                if best.is_none_or(|(_, q)| before(p, q)) {
                    best = Some((i, p));
                }
            };
            if up < m - 1 {
                offer(up, near(up));
            }
            if let Some(d) = down {
                offer(d, near(d));
            }
            if wrap_left {
                offer(m - 1, near_wrap);
            }
            let Some((i, p)) = best else {
                // Every sub-arc decided and none feasible: the set is empty.
                return Some(None);
            };
            if i == m - 1 {
                wrap_left = false;
            } else if i == up {
                up += 1;
            } else {
                down = i.checked_sub(1);
            }
            if self.decide(i, at, state) {
                return if p.abs() >= PI {
                    None
                } else {
                    Some(Some((i, p)))
                };
            }
        }
    }

    /// The feasible swivel of smallest `|phi|` ([`Partition::nearest_to_zero`]
    /// without its arc).
    #[inline(always)]
    fn nearest_to_zero_phi(&self, at: impl Fn(f64, f64) -> u8) -> Option<Option<f64>> {
        let mut state = [0u8; MAX_ROOTS];
        Some(self.nearest_sub_arc(&at, &mut state)?.map(|(_, p)| p))
    }

    /// The angle of smallest `|phi|` at which some branch is feasible
    /// (`+phi` on a tie) and the arc of the union that holds it: what
    /// `sets(..).union.nearest_to_zero()` after [`Partition::classify`] gives, but
    /// deciding only the sub-arcs it needs, nearest to zero first:
    /// `Some(None)` when no sub-arc is feasible, and `None` where the answer
    /// would be an end at `+/-pi` (the caller takes the whole set then).
    #[inline(always)]
    fn nearest_to_zero(&self, at: impl Fn(f64, f64) -> u8) -> Option<Option<(f64, Arc)>> {
        let m = self.m;
        let mut state = [0u8; MAX_ROOTS];
        let Some((i, p)) = self.nearest_sub_arc(&at, &mut state)? else {
            return Some(None);
        };
        let r = |i: usize| self.roots[i].0;
        let mut feasible = |i: usize| self.decide(i, &at, &mut state);
        let hi_piece = r(m - 1);
        // The run of feasible sub-arcs through sub-arc i, within [-pi, pi]
        // (zero-width sub-arcs do not break a run, as in `assemble`).
        let wrap = Bound::default();
        let (mut start, mut end);
        let (mut k_lo, mut k_hi);
        if i == m - 1 {
            if p >= 0.0 && hi_piece <= p {
                // The piece [r(m - 1), pi].
                start = self.roots[m - 1];
                end = (PI, wrap);
                (k_lo, k_hi) = (Some(m - 1), None);
            } else {
                // The piece [-pi, r(0)].
                start = (-PI, wrap);
                end = self.roots[0];
                (k_lo, k_hi) = (None, Some(0));
            }
        } else {
            start = self.roots[i];
            end = self.roots[i + 1];
            (k_lo, k_hi) = (Some(i), Some(i + 1));
        }
        // Leftwards: sub-arcs k_lo - 1, ..., 0, then the wrap piece.
        while let Some(k) = k_lo {
            if k == 0 {
                if feasible(m - 1) && r(0) > -PI {
                    start = (-PI, wrap);
                }
                break;
            }
            let j = k - 1;
            let empty = r(j + 1) <= r(j);
            if feasible(j) {
                start = self.roots[j];
            } else if !empty {
                break;
            }
            k_lo = Some(j);
        }
        // Rightwards: sub-arcs k_hi, ..., m - 2, then the wrap piece.
        while let Some(k) = k_hi {
            if k == m - 1 {
                if feasible(m - 1) {
                    end = (PI, wrap);
                }
                break;
            }
            let empty = r(k + 1) <= r(k);
            if feasible(k) {
                end = self.roots[k + 1];
            } else if !empty {
                break;
            }
            k_hi = Some(k + 1);
        }
        let arc = Arc {
            start: start.0,
            end: end.0,
            start_bound: start.1,
            end_bound: end.1,
        };
        Some(Some((p, arc)))
    }

    /// The swivels at which some branch of `mask` is feasible.
    fn masked(&self, mask: u8) -> SwivelSet {
        let mut out = SwivelSet::EMPTY;
        self.masked_into(mask, &mut out);
        out
    }

    /// [`Partition::masked`] into an empty set (built in place: a set is
    /// about a kilobyte).
    fn masked_into(&self, mask: u8, out: &mut SwivelSet) {
        let any = |i: usize| self.ok[i] & mask != 0;
        if self.m == 0 {
            if any(0) {
                out.push(Arc {
                    start: -PI,
                    end: PI,
                    ..Arc::default()
                });
            }
        } else {
            assemble(out, &self.roots[..self.m], any);
            out.close_wrap();
        }
    }

    /// The sets of two groups of branches and of all of them.
    fn sets(&self, a: u8, b: u8) -> FeasibleSwivels {
        let mut out = FeasibleSwivels::EMPTY;
        self.sets_into(a, b, &mut out);
        out
    }

    /// [`Partition::sets`] into empty sets (built in place: the three are
    /// about three kilobytes).
    fn sets_into(&self, a: u8, b: u8, out: &mut FeasibleSwivels) {
        self.masked_into(a, &mut out.branches[0]);
        self.masked_into(b, &mut out.branches[1]);
        self.masked_into(a | b, &mut out.union);
    }
}

/// The joint angles of one target as functions of the swivel (right-arm
/// frame; mirrored inputs for the left arm), both elbow branches.
///
/// `f` holds, in order: `n1, d1` (t1 = atan2), `s2` (sin t2), `n3, d3`,
/// `n5, d5`, `s6`, `n7, d7`; the flipped branch negates `n3, d3, n5, d5`
/// and t4. The roots of a tangent limit `n cos L - d sin L = 0` are the
/// swivels where the direction `(d, n)` points at `L` or at `L + pi`, so
/// one equation serves both branches.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SwivelMap {
    pub(crate) f: [Form; 10],
    pub(crate) t4: f64,
    pub(crate) n: usize,
    /// The elbow is straight or folded: the solver takes `t3 = 0` at every
    /// swivel (the elbow stays on the axis), so the swivel does not move
    /// its posture, while these forms would turn t3 (and t5) with it.
    pub(crate) straight: bool,
    /// The solver's two branches at swivel 0 (what a straight elbow gives
    /// at every swivel).
    pub(crate) q0: [[f64; 7]; 2],
}

/// One joint's limit test, precomputed.
#[derive(Debug, Clone, Copy)]
struct Test {
    lo: f64,
    hi: f64,
    /// `(cos, sin)` of the limits.
    lo_cs: (f64, f64),
    hi_cs: (f64, f64),
    /// 0: width within pi; 1: wider; 2: limits past +/-pi (use atan2).
    kind: u8,
    /// For sine joints: the sines of the clamped limits.
    s_lo: f64,
    s_hi: f64,
    /// For sine joints: how far beyond `s_lo`, `s_hi` a sine still counts
    /// as inside: [`LIMIT_SNAP`] in angle, as the solver counts it.
    s_lo_tol: f64,
    s_hi_tol: f64,
}

impl Test {
    /// The tests of all seven joints: the 14 limits' sines and cosines in
    /// one vectorised pass.
    #[inline(always)]
    fn all(lim: &JointLimits) -> [Test; 7] {
        let mut x = [0.0; 16];
        x[..7].copy_from_slice(&lim.lower);
        x[8..15].copy_from_slice(&lim.upper);
        let (s, c) = crate::math::sin_cos_n(&x);
        // A plain loop over a cleared array: `array::from_fn` over these
        // 80-byte tests is not inlined, so it would run in the baseline
        // target's code, outside the SIMD level of its caller.
        let mut out = [Test::NONE; 7];
        for (i, out) in out.iter_mut().enumerate() {
            let (lo, hi) = (lim.lower[i], lim.upper[i]);
            let kind = if lo < -PI || hi > PI {
                2
            } else if hi - lo <= PI {
                0
            } else {
                1
            };
            // Sine joints live in [-pi/2, pi/2]: clamp the limits there. A
            // limit at or beyond +/-pi/2 bounds nothing (and a sine of a
            // hand rotation within the rotation tolerance may exceed 1).
            let s_lo = if lo > PI / 2.0 {
                2.0
            } else if lo <= -PI / 2.0 {
                f64::NEG_INFINITY
            } else {
                s[i]
            };
            let s_hi = if hi < -PI / 2.0 {
                -2.0
            } else if hi >= PI / 2.0 {
                f64::INFINITY
            } else {
                s[8 + i]
            };
            // In sine terms the angle tolerance is scaled by cos(limit) (a
            // clamped limit bounds nothing or everything).
            let s_tol = |l: f64, c: f64| {
                if l.abs() < PI / 2.0 {
                    LIMIT_SNAP * c
                } else {
                    LIMIT_SNAP
                }
            };
            *out = Test {
                lo,
                hi,
                lo_cs: (c[i], s[i]),
                hi_cs: (c[8 + i], s[8 + i]),
                kind,
                s_lo,
                s_hi,
                s_lo_tol: s_tol(lo, c[i]),
                s_hi_tol: s_tol(hi, c[8 + i]),
            };
        }
        out
    }

    /// A placeholder, overwritten before any use.
    const NONE: Test = Test {
        lo: 0.0,
        hi: 0.0,
        lo_cs: (0.0, 0.0),
        hi_cs: (0.0, 0.0),
        kind: 0,
        s_lo: 0.0,
        s_hi: 0.0,
        s_lo_tol: 0.0,
        s_hi_tol: 0.0,
    };

    /// Whether `atan2(n, d)` is within the limits (the solver's snap
    /// tolerance counts as inside).
    #[inline(always)]
    fn tangent(&self, n: f64, d: f64) -> bool {
        if self.lo > self.hi {
            return false;
        }
        // Within LIMIT_SNAP in angle, as the solver counts it: a cross
        // product with v is |v| sin(angle), so `x >= -|v| LIMIT_SNAP`,
        // squared to spare the root.
        let tol2 = (n * n + d * d) * (LIMIT_SNAP * LIMIT_SNAP);
        let inside = |x: f64| x >= 0.0 || x * x <= tol2;
        // cross(L, v) for v = (d, n): |v| sin(angle from L to v).
        let from_lo = self.lo_cs.0 * n - self.lo_cs.1 * d;
        let to_hi = d * self.hi_cs.1 - n * self.hi_cs.0;
        // Towards the middle of the range: a range of (almost) zero width
        // must not also accept the opposite direction.
        let inward = d * (self.lo_cs.0 + self.hi_cs.0) + n * (self.lo_cs.1 + self.hi_cs.1);
        match self.kind {
            0 => inside(from_lo) && inside(to_hi) && inside(inward),
            1 => inside(to_hi) || inside(from_lo),
            _ => {
                let t = atan2(n, d);
                self.lo - LIMIT_SNAP <= t && t <= self.hi + LIMIT_SNAP
            }
        }
    }

    #[inline(always)]
    fn sine(&self, s: f64) -> bool {
        self.s_lo - self.s_lo_tol <= s && s <= self.s_hi + self.s_hi_tol && self.lo <= self.hi
    }

    #[inline(always)]
    fn constant(&self, v: f64) -> bool {
        self.lo - LIMIT_SNAP <= v && v <= self.hi + LIMIT_SNAP && self.lo <= self.hi
    }
}

impl SwivelMap {
    /// The ten forms `n1, d1, s2, n3, d3, n5, d5, s6, n7, d7` (branch 0) as
    /// `(a, b, c)`.
    pub(crate) fn forms(&self) -> [[f64; 3]; 10] {
        self.f.map(|f| [f.a, f.b, f.c])
    }

    /// From the circle and the swivel-0 candidate (right-arm frame).
    #[inline(always)]
    pub(crate) fn new(circle: &ElbowCircle, cand0: &Candidates, k: Option<&Mat3>) -> SwivelMap {
        let u = circle.axis;
        let (s, c) = cand0.sin_cos_a;
        let [e0, e1, e2, w1, w2] = upper_frames(s, c);
        let re0 = rotated(&u, &e0);
        let re1 = rotated(&u, &e1);
        let re2 = rotated(&u, &e2);
        let mut f = [Form::default(); 10];
        f[0] = re2[1].neg();
        f[1] = re2[2];
        f[2] = re2[0];
        f[3] = re1[0].neg();
        f[4] = re0[0];
        let n = match k {
            Some(k) => {
                let kc = |j: usize| Vec3::new(k[(0, j)], k[(1, j)], k[(2, j)]);
                let (k0, k1, k2) = (kc(0), kc(1), kc(2));
                f[5] = rotated_dot(&u, &w1, &k0);
                f[6] = rotated_dot(&u, &e0, &k0);
                f[7] = rotated_dot(&u, &w2, &k0).neg();
                f[8] = rotated_dot(&u, &w2, &k1);
                f[9] = rotated_dot(&u, &w2, &k2);
                7
            }
            None => 4,
        };
        SwivelMap {
            f,
            t4: atan2(s[3], c[3]),
            n,
            straight: s[3] <= 2.0 * DEGENERATE && s[2] == 0.0 && c[2] == 1.0,
            q0: cand0.q,
        }
    }

    /// The joint values of a branch at `phi` (first `n` meaningful), from
    /// one vectorised `atan2` pass (the tests' reference for the nearest
    /// posture's own evaluation).
    #[cfg(test)]
    pub(crate) fn values(&self, branch: usize, phi: f64) -> [f64; 7] {
        let (s, c) = sin_cos(phi);
        let v: [f64; 10] = core::array::from_fn(|i| self.f[i].at(s, c));
        let g = if branch == 0 { 1.0 } else { -1.0 };
        let cos_of = |x: f64| crate::math::sqrt((1.0 - x * x).max(0.0));
        let y = [v[0], v[2], g * v[3], 0.0, g * v[5], v[7], v[8], 0.0];
        let x = [
            v[1],
            cos_of(v[2]),
            g * v[4],
            1.0,
            g * v[6],
            cos_of(v[7]),
            v[9],
            1.0,
        ];
        let t = atan2_n(&y, &x);
        [t[0], t[1], t[2], g * self.t4, t[4], t[5], t[6]]
    }

    /// Both branches' feasibility at each of `m` swivels given by their
    /// sines and cosines.
    #[inline(always)]
    fn feasible_at(&self, tests: &[Test; 7], s: f64, c: f64) -> [bool; 2] {
        let v: [f64; 10] = core::array::from_fn(|i| self.f[i].at(s, c));
        let common = tests[0].tangent(v[0], v[1]) && tests[1].sine(v[2]);
        let common =
            common && (self.n < 7 || (tests[5].sine(v[7]) && tests[6].tangent(v[8], v[9])));
        if !common {
            return [false; 2];
        }
        let branch = |g: f64| {
            tests[2].tangent(g * v[3], g * v[4])
                && tests[3].constant(g * self.t4)
                && (self.n < 7 || tests[4].tangent(g * v[5], g * v[6]))
        };
        [branch(1.0), branch(-1.0)]
    }

    /// Both branches and the union, from the circle cut by the limits'
    /// roots, each sub-arc's feasible branches as bits (bit 0: `t4 >= 0`,
    /// bit 1: the flipped branch).
    #[cfg(test)]
    pub(crate) fn sets(&self, lim: &JointLimits) -> FeasibleSwivels {
        let mut out = FeasibleSwivels::EMPTY;
        self.sets_into(lim, &mut out);
        out
    }

    /// [`SwivelMap::sets`] into empty sets (in place: the three sets are
    /// about three kilobytes, and copying them costs more than finding
    /// them).
    #[inline(always)]
    pub(crate) fn sets_into(&self, lim: &JointLimits, out: &mut FeasibleSwivels) {
        let p = self.classified(lim);
        p.sets_into(0b01, 0b10, out);
    }

    /// The circle cut by the limits' roots, each sub-arc classified.
    #[inline(always)]
    fn classified(&self, lim: &JointLimits) -> Partition {
        let mut p = Partition::EMPTY;
        if let Some(tests) = self.cut(lim, &mut p) {
            p.classify(|s, c| self.feasible_bits(&tests, s, c));
        }
        p
    }

    /// Each branch's set alone, without their union (for the nearest
    /// posture's search, which takes the branches one by one).
    #[inline(always)]
    pub(crate) fn branch_sets(&self, lim: &JointLimits) -> [SwivelSet; 2] {
        let p = self.classified(lim);
        let mut out = [SwivelSet::EMPTY; 2];
        p.masked_into(0b01, &mut out[0]);
        p.masked_into(0b10, &mut out[1]);
        out
    }

    /// The feasible swivel of smallest `|phi|` (`+phi` on a tie) and the
    /// arc of the union that holds it, as
    /// `self.sets(lim).union.nearest_to_zero()` gives them, deciding only
    /// the sub-arcs nearest to zero.
    #[cfg(test)]
    pub(crate) fn nearest_to_zero(&self, lim: &JointLimits) -> Option<(f64, Arc)> {
        self.nearest_to_zero_fast(lim)
            .unwrap_or_else(|| self.union(lim).nearest_to_zero())
    }

    /// [`SwivelMap::nearest_to_zero`] where the sub-arcs nearest to zero
    /// settle it; `None` where the whole union must (an answer at
    /// `+/-pi`), so that the caller builds the union once and keeps it.
    #[inline(always)]
    pub(crate) fn nearest_to_zero_fast(&self, lim: &JointLimits) -> Option<Option<(f64, Arc)>> {
        let mut p = Partition::EMPTY;
        let Some(tests) = self.cut(lim, &mut p) else {
            return Some((p.ok[0] != 0).then(|| (0.0, SwivelSet::full().arcs()[0])));
        };
        p.nearest_to_zero(|s, c| self.feasible_bits(&tests, s, c))
    }

    /// [`SwivelMap::nearest_to_zero_fast`] without the arc: the sub-arcs
    /// beyond the answer's are left undecided.
    #[inline(always)]
    pub(crate) fn nearest_to_zero_phi(&self, lim: &JointLimits) -> Option<Option<f64>> {
        let mut p = Partition::EMPTY;
        let Some(tests) = self.cut(lim, &mut p) else {
            return Some((p.ok[0] != 0).then_some(0.0));
        };
        p.nearest_to_zero_phi(|s, c| self.feasible_bits(&tests, s, c))
    }

    /// The union of both branches' sets alone (as in [`SwivelMap::sets`]),
    /// for the searches that need no branch's own set.
    #[inline(always)]
    pub(crate) fn union(&self, lim: &JointLimits) -> SwivelSet {
        let p = self.classified(lim);
        p.masked(0b11)
    }

    /// [`SwivelMap::feasible_at`] as bits.
    #[inline(always)]
    fn feasible_bits(&self, tests: &[Test; 7], s: f64, c: f64) -> u8 {
        let f = self.feasible_at(tests, s, c);
        u8::from(f[0]) | (u8::from(f[1]) << 1)
    }

    /// The limits' roots into `out`, sorted (not yet classified), and the
    /// joints' tests; or, without roots, `None` with the branches feasible
    /// at every swivel in `out.ok[0]`.
    #[inline(always)]
    fn cut(&self, lim: &JointLimits, out: &mut Partition) -> Option<[Test; 7]> {
        let bits = |f: [bool; 2]| u8::from(f[0]) | (u8::from(f[1]) << 1);
        if self.straight {
            // The same posture at every swivel: the whole circle or nothing,
            // by the solver's own rule (snap, then check).
            let pick = |q: &[f64; 7]| {
                (0..self.n).all(|j| {
                    let (lo, hi) = (lim.lower[j], lim.upper[j]);
                    lo <= hi && lo - LIMIT_SNAP <= q[j] && q[j] <= hi + LIMIT_SNAP
                })
            };
            out.ok[0] = bits([pick(&self.q0[0]), pick(&self.q0[1])]);
            return None;
        }
        let tests = Test::all(lim);
        let mut found = Roots::new();
        for &(j, fi, tangent) in &SWIVEL_JOINTS {
            if j >= self.n {
                continue;
            }
            let t = &tests[j];
            for (upper, (cl, sl)) in [(false, t.lo_cs), (true, t.hi_cs)] {
                let tag = Bound {
                    joint: (j + 1) as u8,
                    upper,
                };
                if tangent {
                    found.add(self.f[fi].lin(cl, self.f[fi + 1], -sl), tag);
                } else {
                    let v = if upper { t.s_hi } else { t.s_lo };
                    let g = self.f[fi];
                    if v.abs() <= 1.0 {
                        found.add(Form { c: g.c - v, ..g }, tag);
                    }
                }
            }
            if tangent && t.kind == 2 {
                // The crossing of +/-pi is a boundary too.
                found.add(
                    self.f[fi],
                    Bound {
                        joint: (j + 1) as u8,
                        upper: t.hi > PI,
                    },
                );
            }
        }
        if found.m == 0 {
            out.ok[0] = self.feasible_bits(&tests, 0.0, 1.0);
            return None;
        }
        found.sorted_into(out);
        Some(tests)
    }
}

/// The arcs of one branch from the sorted roots and the feasibility of the
/// sub-arcs after each root (the last one wraps through pi).
fn assemble(out: &mut SwivelSet, roots: &[(f64, Bound)], ok: impl Fn(usize) -> bool) {
    let m = roots.len();
    let wrap = Bound::default();
    let wrap_ok = ok(m - 1);
    // A first root at -pi leaves no wrap piece before it (the point is pi,
    // on the last piece), as a last root at pi leaves none after it.
    if wrap_ok && roots[0].0 > -PI {
        out.push(Arc {
            start: -PI,
            end: roots[0].0,
            start_bound: wrap,
            end_bound: roots[0].1,
        });
    }
    for i in 0..m - 1 {
        if !ok(i) {
            continue;
        }
        let (a, b) = (roots[i], roots[i + 1]);
        match out.len.checked_sub(1).map(|k| &mut out.arcs[k]) {
            // Touching the previous feasible arc: the root between them is
            // a tangency, not a boundary.
            Some(prev) if prev.end == a.0 => {
                prev.end = b.0;
                prev.end_bound = b.1;
            }
            _ => out.push(Arc {
                start: a.0,
                end: b.0,
                start_bound: a.1,
                end_bound: b.1,
            }),
        }
    }
    if wrap_ok {
        let last = roots[m - 1];
        match out.len.checked_sub(1).map(|k| &mut out.arcs[k]) {
            Some(prev) if prev.end == last.0 && prev.start > -PI => {
                prev.end = PI;
                prev.end_bound = wrap;
            }
            Some(prev) if prev.end == last.0 => {
                // The wrap arc itself reached the last root: every sub-arc
                // is feasible, the whole circle.
                prev.end = PI;
                prev.end_bound = wrap;
            }
            _ => {
                if last.0 < PI {
                    out.push(Arc {
                        start: last.0,
                        end: PI,
                        start_bound: last.1,
                        end_bound: wrap,
                    });
                }
            }
        }
    }
}

/// Joint limits shrunk by a margin (radians) on both sides.
pub(crate) fn shrink(lim: &JointLimits, margin: f64) -> JointLimits {
    JointLimits {
        lower: lim.lower.map(|v| v + margin),
        upper: lim.upper.map(|v| v - margin),
    }
}

fn check_margin(margin: f64) -> Result<()> {
    if margin.is_finite() && margin >= 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "margin",
            value: margin,
            reason: "must be finite and not negative",
        })
    }
}

/// The exact set of swivel angles at which all seven joints (or joints 1-4
/// with `rotation = None`) are within their limits shrunk by `margin`
/// (radians), for a hand (or wrist) target and hand rotation `K` in the
/// arm's shoulder frame: per elbow branch and their union. With
/// `rotation = None`, `position` is the wrist point and only joints 1-4
/// count. An arm without limits gives the whole circle.
///
/// The boundaries are the closed-form roots of each limit (see the module
/// docs), so an arc of any width is found; each arc end names the joint
/// and limit that bound it. The angles are those of [`crate::Swivel::Angle`]
/// (mirrored for the left arm like every swivel).
///
/// # Errors
/// As [`crate::ik`] for the target ([`Error::NonFinite`],
/// [`Error::NotARotation`], [`Error::Unreachable`], [`Error::Singular`]);
/// [`Error::InvalidParameter`] for a negative or non-finite `margin`.
pub fn feasible_swivels(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    margin: f64,
) -> Result<FeasibleSwivels> {
    check_margin(margin)?;
    if let Some(srs) = arm.chain() {
        return crate::chain_ik::feasible_swivels(arm, srs, target, position, rotation, margin);
    }
    let p = prepare(arm, target, position, rotation)?;
    let Some(lim) = arm.limits() else {
        let full = SwivelSet::full();
        return Ok(FeasibleSwivels {
            branches: [full, full],
            union: full,
        });
    };
    let shrunk = shrink(lim, margin);
    // The same code built for each SIMD level, as the other single calls
    // (see crate::simd): every level gives the same bits.
    // The sets are built in place through a reference (the dispatch runs a
    // `move` closure, which would copy `sets` itself): returning them from
    // the closure cost a copy of the 3 KB result.
    let map = p.map();
    let mut sets = FeasibleSwivels::EMPTY;
    let out = &mut sets;
    crate::simd::dispatch!(SimdLevel::single(), _N => map.sets_into(&shrunk, out));
    Ok(sets)
}

/// One IK solution of [`ik_all`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Choice {
    /// The seven angles, each in `(-pi, pi]`.
    pub q: Joints,
    /// Whether all seven are within the arm's limits.
    pub within_limits: bool,
    /// Largest error of its forward kinematics against the target: the
    /// prehension (or wrist) point's distance, metres, and the largest
    /// entry of the rotation's difference, whichever is larger.
    pub fk_error: f64,
}

/// Every IK solution at one swivel angle, in a fixed-capacity list.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Solutions {
    len: usize,
    items: [Choice; 8],
}

impl Solutions {
    /// The solutions: elbow branch `(t3, t4)` / `(t3 + pi, -t4)`, each with
    /// the shoulder's second branch `(t1 + pi, pi - t2, t3 + pi)` and the
    /// wrist flip `(t5 + pi, pi - t6, t7 + pi)`: eight, in the order
    /// (elbow, shoulder, wrist) as binary digits, the solver's own answer
    /// (or its flipped branch) first.
    pub fn as_slice(&self) -> &[Choice] {
        &self.items[..self.len]
    }
    /// Number of solutions.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends a solution (at most eight).
    pub(crate) fn push(&mut self, c: Choice) {
        if self.len < self.items.len() {
            self.items[self.len] = c;
            self.len += 1;
        }
    }
}

/// Every IK solution of a hand (or wrist) pose at swivel `phi`: both elbow
/// branches, the shoulder's second branch and the wrist flip (eight
/// postures putting the hand at the same pose), each checked by forward
/// kinematics and flagged within the limits or not.
///
/// # Errors
/// As [`crate::ik`], [`Error::NonFinite`] for a non-finite `phi` and
/// [`Error::InvalidParameter`] for `|phi|` beyond [`crate::MAX_SWIVEL`].
pub fn ik_all(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: &Mat3,
    phi: f64,
) -> Result<Solutions> {
    if let Some(srs) = arm.chain() {
        return crate::chain_ik::ik_all(arm, srs, target, position, rotation, phi);
    }
    crate::ik::check_swivel(phi)?;
    let p = prepare(arm, target, position, Some(rotation))?;
    // The same code built for each SIMD level, as the other single calls:
    // every level gives the same bits.
    crate::simd::dispatch!(SimdLevel::single(), _N => ik_all_impl(arm, &p, phi))
}

#[inline(always)]
fn ik_all_impl(arm: &Arm, p: &Prepared, phi: f64) -> Result<Solutions> {
    let cand = p.candidates(phi);
    let mut qs = [[0.0; 7]; 8];
    for (k, q) in qs.iter_mut().enumerate() {
        let (elbow, shoulder, wrist) = (k >> 2, (k >> 1) & 1, k & 1);
        *q = cand.q[elbow];
        if shoulder == 1 {
            q[0] += PI;
            q[1] = PI - q[1];
            q[2] += PI;
        }
        if wrist == 1 {
            q[4] += PI;
            q[5] = PI - q[5];
            q[6] += PI;
        }
        for v in q.iter_mut() {
            *v = wrap_angle(wrap_angle(*v));
        }
    }
    // The eight postures' forward kinematics in one pass of eight lanes
    // (crate::fk's bits), each checked against the target.
    let rows = crate::batch::fk_lanes::<8>(arm, &qs);
    let mut out = Solutions::default();
    for (k, q) in qs.iter().enumerate() {
        let q = Joints::from(*q);
        let fk_error = match &rows {
            Some(y) => {
                // The rows' layout: elbow, wrist, hand points, then the
                // three rotations row by row.
                let at = |i: usize| Vec3::new(y[i].0[k], y[i + 1].0[k], y[i + 2].0[k]);
                let (wrist, hand) = (at(3), at(6));
                let (r0, r1, r2) = (at(27), at(30), at(33));
                let rot = Mat3::new(r0.x, r0.y, r0.z, r1.x, r1.y, r1.z, r2.x, r2.y, r2.z);
                p.point_error(&wrist, &hand, &rot)
            }
            None => p.fk_error(arm, &q)?,
        };
        out.items[out.len] = Choice {
            q,
            within_limits: crate::within_limits(arm, &q),
            fk_error,
        };
        out.len += 1;
    }
    Ok(out)
}

/// The IK solution within the limits nearest to `seed` in weighted joint
/// distance `sum w_i d_i^2` (`d_i` the wrapped difference of joint i),
/// over every feasible swivel of both elbow branches, with the branch and
/// the swivel: the certified global minimum of [`crate::nearest`]
/// (closed-form pruning, then branch and bound with interval bounds and
/// Newton's method), not a sampled guess.
pub(crate) fn nearest(
    p: &Prepared,
    map: &SwivelMap,
    sets: &[SwivelSet; 2],
    seed: &Joints,
    weights: &Joints,
) -> Option<(f64, usize, Arc)> {
    let branches = [
        crate::nearest::Branch::melarm(0, map.t4),
        crate::nearest::Branch::melarm(1, map.t4),
    ];
    let target: [f64; 7] = core::array::from_fn(|i| seed[i]);
    let w: [f64; 7] = core::array::from_fn(|i| weights[i]);
    crate::nearest::nearest_exact(
        map,
        sets,
        &branches,
        &target,
        &w,
        p.swivel_of(seed),
        f64::INFINITY,
    )
}

/// A target prepared in the right arm's frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Prepared {
    pub circle: ElbowCircle,
    pub wrist: Vec3,
    pub k: Option<Mat3>,
    /// The caller's target (in its own arm's frame) for the FK check.
    pub position: Vec3,
    pub target: Target,
    pub rotation: Option<Mat3>,
}

impl Prepared {
    #[inline(always)]
    pub(crate) fn candidates(&self, phi: f64) -> Candidates {
        Candidates::at(&self.circle, &self.wrist, phi, self.k.as_ref())
    }

    #[inline(always)]
    pub(crate) fn map(&self) -> SwivelMap {
        SwivelMap::new(&self.circle, &self.candidates(0.0), self.k.as_ref())
    }

    /// The swivel of a posture's elbow on this target's circle (right-arm
    /// frame), if the posture's elbow lies off the circle's axis.
    fn swivel_of(&self, q: &Joints) -> Option<f64> {
        let t = crate::kinematics::Trig::new(q);
        let [_, _, e2, _, _] = upper_frames(
            [t.s[0], t.s[1], t.s[2], t.s[3]],
            [t.c[0], t.c[1], t.c[2], t.c[3]],
        );
        // Elbow direction -e2 (unit); mirrored posture for the left arm is
        // the same angles, so the right-arm frame applies directly.
        let e = -e2;
        let c = &self.circle;
        let x = e.dot(&c.lowest);
        let y = e.dot(&c.binormal);
        (x.abs() + y.abs() > 1e-12).then(|| atan2(y, x))
    }

    /// FK error of `q` against the caller's target.
    fn fk_error(&self, arm: &Arm, q: &Joints) -> Result<f64> {
        let pose = crate::fk(arm, q)?;
        Ok(self.point_error(&pose.wrist, &pose.hand, &pose.hand_rotation))
    }

    /// The error of a posture's wrist and hand points and hand rotation
    /// against the caller's target.
    #[inline(always)]
    fn point_error(&self, wrist: &Vec3, hand: &Vec3, hand_rotation: &Mat3) -> f64 {
        let point = match self.target {
            Target::Hand => hand,
            Target::Wrist => wrist,
        };
        let mut e = (point - self.position).norm();
        if let Some(r) = &self.rotation {
            e = e.max((hand_rotation - r).amax());
        }
        e
    }
}

pub(crate) fn prepare_right(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    wrist: &Vec3,
    circle: ElbowCircle,
) -> Prepared {
    let left = arm.side() == Side::Left;
    Prepared {
        circle,
        wrist: *wrist,
        k: rotation.map(|r| {
            if left {
                crate::math::mirror_rotation(r)
            } else {
                *r
            }
        }),
        position: *position,
        target,
        rotation: rotation.copied(),
    }
}

// ------------------------------------------------- arms built from a chain

/// How many solution branches a chain arm has at a swivel: elbow, shoulder
/// and wrist, each of two (see [`crate::ik_all`]).
pub(crate) const CHAIN_BRANCHES: usize = 8;

impl Test {
    /// The test of a range `[a, b]` of melarm's angle (width at most a
    /// turn), by direction only, so that it holds modulo a turn.
    fn direction(a: f64, b: f64) -> Test {
        let (sa, ca) = sin_cos(a);
        let (sb, cb) = sin_cos(b);
        Test {
            lo: a,
            hi: b,
            lo_cs: (ca, sa),
            hi_cs: (cb, sb),
            kind: if b - a <= PI { 0 } else { 1 },
            s_lo: f64::NEG_INFINITY,
            s_hi: f64::INFINITY,
            s_lo_tol: 0.0,
            s_hi_tol: 0.0,
        }
    }
}

/// melarm's range `[a, b]` of each joint of a chain arm: `t = d q + o`
/// over the arm's own range.
fn chain_ranges(srs: &Srs, lim: &JointLimits) -> [(f64, f64); 7] {
    core::array::from_fn(|i| {
        let (x, y) = (
            srs.dir[i] * lim.lower[i] + srs.offset[i],
            srs.dir[i] * lim.upper[i] + srs.offset[i],
        );
        if x <= y { (x, y) } else { (y, x) }
    })
}

impl SwivelMap {
    /// A chain arm's branches' feasibility at a swivel given by its sine
    /// and cosine, as a bit mask (bit `b` for branch `b`, the order of
    /// [`crate::ik_all`]: (elbow, shoulder, wrist) as binary digits).
    /// `elbow` holds joint 4's test for each elbow branch (the same at every
    /// swivel). Each joint is tested once per sign its branches give it
    /// (14 tests, not 8 x 7).
    fn chain_feasible_at(&self, tests: &[Test; 7], elbow: [bool; 2], s: f64, c: f64) -> u8 {
        let v: [f64; 10] = core::array::from_fn(|i| self.f[i].at(s, c));
        let cos_of = |x: f64| crate::math::sqrt((1.0 - x * x).max(0.0));
        let (r2, r6) = (cos_of(v[2]), cos_of(v[7]));
        // [sign +1, sign -1] of each joint's test: the direction (d, n)
        // and its opposite, or (for joints 2 and 6) its mirror in d.
        let both = |t: &Test, n: f64, d: f64| [t.tangent(n, d), t.tangent(-n, -d)];
        let mirror = |t: &Test, n: f64, d: f64| [t.tangent(n, d), t.tangent(n, -d)];
        let t1 = both(&tests[0], v[0], v[1]);
        let t2 = mirror(&tests[1], v[2], r2);
        let t3 = both(&tests[2], v[3], v[4]);
        let (t5, t6, t7) = if self.n < 7 {
            ([true; 2], [true, false], [true, false])
        } else {
            (
                both(&tests[4], v[5], v[6]),
                mirror(&tests[5], v[7], r6),
                both(&tests[6], v[8], v[9]),
            )
        };
        let mut out = 0u8;
        for b in 0..CHAIN_BRANCHES {
            let (e, sh, wr) = ((b >> 2) & 1, (b >> 1) & 1, b & 1);
            let ok = t1[sh] && t2[sh] && t3[sh ^ e] && elbow[e] && t5[wr ^ e] && t6[wr] && t7[wr];
            out |= u8::from(ok) << b;
        }
        out
    }

    /// A chain arm's feasible sets, one per branch (the order of
    /// [`crate::ik_all`]), from the closed-form roots of every limit of
    /// melarm's angles `t = d q + o`, found once for all eight.
    pub(crate) fn chain_sets(&self, srs: &Srs, lim: &JointLimits) -> [SwivelSet; CHAIN_BRANCHES] {
        let p = self.chain_partition(srs, lim);
        core::array::from_fn(|b| p.masked(1 << b))
    }

    /// The circle cut by a chain arm's limit roots, each sub-arc's feasible
    /// branches as a bit mask (bit `b` for branch `b`, the order of
    /// [`crate::ik_all`]). With a straight elbow the swivel moves nothing:
    /// no roots.
    fn chain_partition(&self, srs: &Srs, lim: &JointLimits) -> Partition {
        let ranges = chain_ranges(srs, lim);
        let tests: [Test; 7] = core::array::from_fn(|i| Test::direction(ranges[i].0, ranges[i].1));
        let (s4, c4) = sin_cos(self.t4);
        let elbow = [tests[3].tangent(s4, c4), tests[3].tangent(-s4, c4)];
        let mut p = Partition::EMPTY;
        if self.straight {
            p.ok[0] = self.chain_feasible_at(&tests, elbow, 0.0, 1.0);
            return p;
        }
        let mut found = Roots::new();
        for &(j, fi, tangent) in &SWIVEL_JOINTS {
            if j >= self.n {
                continue;
            }
            let (a, b) = ranges[j];
            for (end, angle) in [(0, a), (1, b)] {
                // The arm's own upper limit is melarm's lower one when the
                // joint turns the other way.
                let upper = (end == 1) == (srs.dir[j] > 0.0);
                let tag = Bound {
                    joint: (j + 1) as u8,
                    upper,
                };
                let (sl, cl) = sin_cos(angle);
                if tangent {
                    found.add(self.f[fi].lin(cl, self.f[fi + 1], -sl), tag);
                } else {
                    // sin t = sin L: the roots of t = L and t = pi - L, on
                    // either of the joint's branches.
                    let g = self.f[fi];
                    found.add(Form { c: g.c - sl, ..g }, tag);
                }
            }
        }
        if found.m == 0 {
            p.ok[0] = self.chain_feasible_at(&tests, elbow, 0.0, 1.0);
            return p;
        }
        found.sorted_into(&mut p);
        p.classify(|s, c| self.chain_feasible_at(&tests, elbow, s, c));
        p
    }

    /// A chain arm's branch `b` (the order of [`crate::ik_all`]) in
    /// melarm's angles at `phi`.
    #[cfg(test)]
    pub(crate) fn chain_values(&self, b: usize, phi: f64) -> [f64; 7] {
        let mut t = self.values(if b & 4 == 0 { 0 } else { 1 }, phi);
        if b & 2 != 0 {
            t[0] += PI;
            t[1] = PI - t[1];
            t[2] += PI;
        }
        if b & 1 != 0 {
            t[4] += PI;
            t[5] = PI - t[5];
            t[6] += PI;
        }
        t
    }
}

/// A chain arm's feasible swivels per elbow branch (each the union over the
/// shoulder's and wrist's branches) and in all, from one pass over the
/// limits' roots.
pub(crate) fn chain_feasible(map: &SwivelMap, srs: &Srs, lim: &JointLimits) -> FeasibleSwivels {
    map.chain_partition(srs, lim).sets(0x0f, 0xf0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn form_roots_are_roots() {
        for (a, b, c) in [
            (1.0, 0.0, 0.0),
            (0.3, -0.7, 0.2),
            (0.0, 1.0, -0.999_999),
            (2.0, 1.0, 3.0),
            (1e-3, 2e-3, -1e-3),
        ] {
            let f = Form { a, b, c };
            let mut n = 0;
            for (x, y) in f.points() {
                let phi = atan2(y, x);
                let (s, co) = sin_cos(phi);
                assert!(f.at(s, co).abs() < 1e-12, "{a} {b} {c}: {phi}");
                assert!(phi > -PI && phi <= PI);
                n += 1;
            }
            if (a * a + b * b) < c * c {
                assert_eq!(n, 0);
            } else {
                assert!(n >= 1);
            }
        }
    }

    #[test]
    fn union_merges_overlaps() {
        let mut a = SwivelSet::EMPTY;
        a.push(Arc {
            start: -1.0,
            end: 0.5,
            ..Arc::default()
        });
        let mut b = SwivelSet::EMPTY;
        b.push(Arc {
            start: 0.2,
            end: 1.0,
            ..Arc::default()
        });
        b.push(Arc {
            start: 2.0,
            end: 3.0,
            ..Arc::default()
        });
        let u = a.union(&b);
        assert_eq!(u.len(), 2);
        assert_eq!((u.arcs()[0].start, u.arcs()[0].end), (-1.0, 1.0));
        assert!(u.contains(2.5) && !u.contains(1.5));
        assert_eq!(u.nearest_to_zero().unwrap().0, 0.0);
    }

    /// An arc that ends at pi on a limit, united with one that starts at
    /// -pi, goes on through the split: its end at pi names no limit, as in
    /// the union built from the sub-arcs' bits. (The merge used to keep the
    /// limit, so the two unions of one target differed.)
    #[test]
    fn union_through_the_split_at_pi_names_no_limit() {
        let limit = Bound {
            joint: 3,
            upper: true,
        };
        let mut a = SwivelSet::EMPTY;
        a.push(Arc {
            start: 1.0,
            end: PI,
            start_bound: limit,
            end_bound: limit,
        });
        let mut b = SwivelSet::EMPTY;
        b.push(Arc {
            start: -PI,
            end: -1.0,
            start_bound: Bound::default(),
            end_bound: limit,
        });
        for u in [a.union(&b), b.union(&a)] {
            assert_eq!(u.len(), 2);
            assert_eq!(u.arcs()[0].start_bound, Bound::default());
            assert_eq!(u.arcs()[1].end_bound, Bound::default());
            assert_eq!(u.arcs()[0].end_bound, limit);
            assert_eq!(u.arcs()[1].start_bound, limit);
        }
        // Alone, the arc keeps its limit: the set does not hold -pi.
        assert_eq!(a.union(&SwivelSet::EMPTY).arcs()[0].end_bound, limit);
        // The bits' union: sub-arcs after roots at -1, 1 and pi (the last
        // wraps through pi), branch 0 feasible on [1, pi], branch 1 on the
        // wrap piece: the same union as the merge of the two branches.
        let mut p = Partition::EMPTY;
        p.m = 3;
        p.roots[..3].copy_from_slice(&[(-1.0, limit), (1.0, limit), (PI, limit)]);
        p.ok[..3].copy_from_slice(&[0, 0b01, 0b10]);
        let fs = p.sets(0b01, 0b10);
        assert_eq!(fs.branches[0].union(&fs.branches[1]), fs.union);
        assert_eq!(
            fs.union.arcs()[fs.union.len() - 1].end_bound,
            Bound::default()
        );
    }

    /// The lowest-feasible path decides only the sub-arcs near zero; its
    /// answer must be the whole set's, bit for bit (the angle and the arc,
    /// its ends and their bounds): both arms, with and without a hand rotation, margins that
    /// make most targets bind, and limits narrowed at random.
    #[test]
    fn nearest_to_zero_equals_the_whole_sets() {
        use crate::{Joints, Side, fk};
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut checked = [0usize; 2];
        for n in 0..20_000 {
            let side = if n % 2 == 0 { Side::Right } else { Side::Left };
            let arm = crate::Arm::melarm(side);
            let lim = *arm.limits().unwrap();
            let q = Joints::from(core::array::from_fn(|j| {
                lim.lower[j] + (lim.upper[j] - lim.lower[j]) * uniform()
            }));
            let pose = fk(&arm, &q).unwrap();
            let rot = (n % 3 != 0).then_some(pose.hand_rotation);
            let target = if rot.is_some() {
                Target::Hand
            } else {
                Target::Wrist
            };
            let pos = if rot.is_some() { pose.hand } else { pose.wrist };
            let Ok(p) = prepare(&arm, target, &pos, rot.as_ref()) else {
                continue;
            };
            let margin = [0.0, 0.05, 0.3][n % 3];
            let mut l = shrink(&lim, margin);
            if n % 5 == 0 {
                let j = n / 5 % 7;
                l.lower[j] += 0.5 * uniform();
                l.upper[j] -= 0.5 * uniform();
            }
            let map = p.map();
            let fast = map.nearest_to_zero(&l);
            let whole = map.sets(&l).union.nearest_to_zero();
            assert_eq!(fast, whole, "target {n}");
            // Where the sub-arcs near zero settle it, the angle alone is
            // the same.
            if let Some(found) = map.nearest_to_zero_phi(&l) {
                assert_eq!(found, whole.map(|w| w.0), "target {n}");
            }
            checked[usize::from(whole.is_some())] += 1;
        }
        assert!(checked[0] > 100 && checked[1] > 10_000, "{checked:?}");
    }
}
