//! Inverse kinematics of an arm built from a chain ([`crate::Arm::from_chain`]).
//!
//! The target is carried into melarm's right-arm shoulder frame (the base
//! rotation and shoulder point removed, the tool offset and rotation taken
//! off to give the wrist point and the hand frame `C_h`), solved there by
//! the MELARM solver's own steps (the elbow circle of Eq 7, the arm angles
//! of Eq 8, the hand angles of Eqs 9-11), and each of melarm's angles
//! `t_i` turned back into the arm's own `q_i = d_i (t_i - o_i)`, shifted
//! by whole turns into the joint's range.
//!
//! Two things differ from MELARM's form. The lowest elbow is the point of
//! the elbow circle lowest along the base frame's `-z` (for MELARM that is
//! the shoulder frame's `-k`); a wrist straight above or below the shoulder
//! takes the plane through the base frame's `x` axis. And the shoulder's
//! and the wrist's second branches, `(t1 + pi, pi - t2, t3 + pi)` and
//! `(t5 + pi, pi - t6, t7 + pi)`, which Table 1's ranges exclude, are
//! within many arms' ranges (the iiwa's shoulder and wrist cross their
//! singular postures `q2 = 0`, `q6 = 0` mid-range), so every solution at
//! a swivel is a candidate.

use core::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::energy::{EnergyMap, ExactGimbals, exact_gimbals};
use crate::error::{Error, Result};
use crate::ik::{Candidates, ElbowCircle, IkSolution, Swivel, Target, WristSolution, right_circle};
use crate::math::{check_rotation, finite3, mirror_rotation, mirror_vector, wrap_angle};
use crate::model::{Arm, JointLimits, LIMIT_SNAP, Side};
use crate::nearest::{Branch, nearest_exact};
use crate::srs::Srs;
use crate::swivel::{
    Arc, CHAIN_BRANCHES, Choice, FeasibleSwivels, Solutions, SwivelMap, SwivelSet, chain_feasible,
    shrink,
};
use crate::{Joints, Mat3, ROTATION_TOLERANCE, Vec3, Vec4};

/// A solution: the swivel, the joints and the elbow (melarm's frame).
type Solved = (f64, [f64; 7], Vec3);

/// What [`ChainTarget::gimbal_best`] searches a gimbal's circle of
/// postures for.
#[derive(Clone, Copy)]
enum Goal<'a> {
    /// The least potential energy, to within `tolerance` joules.
    Energy { tolerance: f64 },
    /// The least weighted distance to a seed (the chain's own angles).
    Nearest {
        seed: &'a [f64; 7],
        weights: &'a [f64; 7],
    },
}

impl Goal<'_> {
    /// The posture's potential energy, or its weighted distance to the
    /// seed: the lower the better.
    fn score(&self, arm: &Arm, q: &[f64; 7]) -> f64 {
        match *self {
            Goal::Energy { .. } => {
                crate::potential_energy(arm, &Joints::from(*q)).unwrap_or(f64::INFINITY)
            }
            Goal::Nearest { seed, weights } => (0..7)
                .map(|k| {
                    let d = crate::nearest::reduce(q[k] - seed[k]);
                    weights[k] * d * d
                })
                .sum(),
        }
    }

    /// How much lower a score must be to count as better, at score `v`.
    fn tolerance(&self, v: f64) -> f64 {
        match *self {
            Goal::Energy { tolerance } => tolerance,
            Goal::Nearest { .. } => crate::nearest::TOLERANCE * (1.0 + v),
        }
    }
}

/// A chain arm's target in melarm's right-arm shoulder frame.
pub(crate) struct ChainTarget {
    circle: ElbowCircle,
    wrist: Vec3,
    k: Option<Mat3>,
}

/// The elbow circle of wrist `w` (melarm's frame) with its lowest
/// direction along `down`.
fn circle(arm: &Arm, w: &Vec3, down: &Vec3) -> Result<ElbowCircle> {
    let mut c = right_circle(&arm.lengths(), w)?;
    let mut low = down - c.axis * c.axis.dot(down);
    if low.norm() <= 1e-12 {
        // The wrist straight above or below the shoulder: the plane through
        // the base frame's x axis.
        let x = Vec3::x();
        low = x - c.axis * c.axis.dot(&x);
        if low.norm() <= 1e-12 {
            let y = Vec3::y();
            low = y - c.axis * c.axis.dot(&y);
        }
    }
    c.lowest = low.normalize();
    c.binormal = c.axis.cross(&c.lowest);
    Ok(c)
}

impl ChainTarget {
    /// The target of `position` (the tool point, or the wrist with
    /// [`Target::Wrist`]) and the tool rotation, given in the base frame.
    pub(crate) fn new(
        arm: &Arm,
        srs: &Srs,
        target: Target,
        position: &Vec3,
        rotation: Option<&Mat3>,
    ) -> Result<ChainTarget> {
        finite3(position, "position")?;
        if let Some(r) = rotation {
            check_rotation(r, ROTATION_TOLERANCE)?;
        }
        let left = arm.side() == Side::Left;
        let (p, r) = if left {
            (mirror_vector(position), rotation.map(mirror_rotation))
        } else {
            (*position, rotation.copied())
        };
        // The hand frame C_h in the base frame, and the wrist.
        let hand = r.map(|r| r * srs.tool_rotation.transpose());
        let wrist = match (target, &hand) {
            (Target::Hand, Some(h)) => p - h * srs.tool,
            _ => p,
        };
        let bt = srs.base.transpose();
        let w = bt * (wrist - srs.shoulder);
        let down = bt * -Vec3::z();
        Ok(ChainTarget {
            circle: circle(arm, &w, &down)?,
            wrist: w,
            k: hand.map(|h| bt * h),
        })
    }

    /// Every solution at swivel `phi`, in the arm's own angles (placed in
    /// the joints' ranges where a whole turn can put them there), in the
    /// order (elbow, shoulder, wrist) as binary digits; the wrist's branch
    /// only with a hand rotation. Returns how many (8 or 4), the postures,
    /// the elbow in melarm's frame, and how many joints are solved.
    fn solutions(&self, arm: &Arm, srs: &Srs, phi: f64) -> ([[f64; 7]; 8], usize, Vec3, usize) {
        let cand = Candidates::at(&self.circle, &self.wrist, phi, self.k.as_ref());
        let n = cand.n;
        let wrists = if n == 7 { 2 } else { 1 };
        let mut out = [[0.0; 7]; 8];
        let mut m = 0;
        for elbow in 0..2 {
            for shoulder in 0..2 {
                for wrist in 0..wrists {
                    let mut t = cand.q[elbow];
                    if shoulder == 1 {
                        t[0] += PI;
                        t[1] = PI - t[1];
                        t[2] += PI;
                    }
                    if wrist == 1 {
                        t[4] += PI;
                        t[5] = PI - t[5];
                        t[6] += PI;
                    }
                    out[m] = own_angles(srs, &t, n, arm.limits());
                    m += 1;
                }
            }
        }
        (out, m, cand.elbow, n)
    }

    /// The swivel map of this target (melarm's angles as functions of the
    /// swivel).
    pub(crate) fn map(&self) -> SwivelMap {
        let c0 = Candidates::at(&self.circle, &self.wrist, 0.0, self.k.as_ref());
        SwivelMap::new(&self.circle, &c0, self.k.as_ref())
    }

    /// Each branch's feasible set within `lim` (the order of
    /// [`crate::ik_all`]).
    pub(crate) fn sets(&self, srs: &Srs, lim: &JointLimits) -> [SwivelSet; CHAIN_BRANCHES] {
        self.map().chain_sets(srs, lim)
    }

    /// The solution at `phi` within `lim` (of branch `branch`, or the first
    /// within), or a hair inside `arc` when rounding puts its end a hair
    /// outside a limit.
    fn settle(
        &self,
        arm: &Arm,
        srs: &Srs,
        lim: &JointLimits,
        phi: f64,
        arc: &Arc,
        branch: Option<usize>,
    ) -> Option<(f64, [f64; 7], Vec3)> {
        let inward = if phi - arc.start < arc.end - phi {
            1.0
        } else {
            -1.0
        };
        let mut step = 0.0;
        for _ in 0..26 {
            let p = (phi + inward * step).clamp(arc.start, arc.end);
            let (mut qs, m, elbow, n) = self.solutions(arm, srs, p);
            let found = match branch {
                None => select(&mut qs[..m], n, Some(lim)).ok(),
                Some(b) => {
                    // Without a hand rotation there is no wrist branch.
                    let i = if n == 7 { b } else { b / 2 };
                    select(&mut qs[i..i + 1], n, Some(lim)).ok()
                }
            };
            if let Some(q) = found {
                return Some((p, q, elbow));
            }
            step = if step == 0.0 { 1e-14 } else { step * 4.0 };
        }
        None
    }

    /// The limit violated where the arm comes closest to feasible (the
    /// smallest total violation over 720 swivels).
    fn binding_limit(&self, arm: &Arm, srs: &Srs, lim: &JointLimits) -> Error {
        let mut best: Option<(Error, f64)> = None;
        for i in 0..720 {
            let phi = -PI + (i as f64 + 0.5) * (PI / 360.0);
            let (qs, m, _, n) = self.solutions(arm, srs, phi);
            for q in &qs[..m] {
                if let Err(e) = lim.check(&q[..n], 0) {
                    let v = lim.violation(&q[..n], 0);
                    if best.as_ref().is_none_or(|b| v < b.1) {
                        best = Some((e, v));
                    }
                }
            }
        }
        best.map_or(Error::NonFinite { what: "q" }, |b| b.0)
    }

    /// The energy of this target's branches along the swivel.
    pub(crate) fn energy(&self, arm: &Arm, srs: &Srs) -> EnergyMap {
        let c0 = Candidates::at(&self.circle, &self.wrist, 0.0, self.k.as_ref());
        let (s, c) = c0.sin_cos_a;
        let frames0 = crate::kinematics::upper_frames(s, c);
        // Without a hand rotation joints 5-7 are not solved: only the
        // weight of bodies 5-7 counts, at the wrist, which stays put.
        let mut masses = srs.mass;
        if self.k.is_none() {
            masses[4..].fill(0.0);
        }
        EnergyMap::new(
            &self.map(),
            &self.circle.axis,
            &frames0,
            &(srs.base.transpose() * Vec3::z()),
            &self.k.unwrap_or_else(Mat3::identity),
            &self.wrist,
            &masses,
            &srs.com,
            &arm.lengths(),
            arm.gravity(),
        )
    }

    /// The solution of least potential energy within the limits shrunk by
    /// `margin`: the exact minimum of each branch's energy over each of its
    /// feasible arcs ([`EnergyMap::minimum`]), the least of them.
    #[inline(always)]
    fn lowest_feasible(&self, arm: &Arm, srs: &Srs, margin: f64) -> Result<(f64, [f64; 7], Vec3)> {
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(Error::InvalidParameter {
                name: "margin",
                value: margin,
                reason: "must be finite and not negative",
            });
        }
        let full = JointLimits {
            lower: [f64::NEG_INFINITY; 7],
            upper: [f64::INFINITY; 7],
        };
        let lim = arm.limits().map_or(full, |l| shrink(l, margin));
        let mut sets = match arm.limits() {
            Some(_) => self.sets(srs, &lim),
            None => [SwivelSet::full(); CHAIN_BRANCHES],
        };
        if self.k.is_none() {
            // No wrist branch without a hand rotation.
            for b in (1..CHAIN_BRANCHES).step_by(2) {
                sets[b] = SwivelSet::EMPTY;
            }
        }
        let energy = self.energy(arm, srs);
        loop {
            // A first bound from the middle of every arc; the exact
            // minimum of the arc that holds it first, so that the least
            // energy found prunes the other arcs and branches early; then
            // each other arc's exact minimum below it.
            let mut first: Option<(f64, usize, Arc)> = None;
            for (b, set) in sets.iter().enumerate() {
                for arc in set.arcs() {
                    let e = energy.at(b, arc.start + 0.5 * arc.len());
                    if first.is_none_or(|x| e < x.0) {
                        first = Some((e, b, *arc));
                    }
                }
            }
            let mut best: Option<(f64, f64, usize, Arc)> = None;
            if let Some((_, b, arc)) = first {
                best = energy
                    .minimum(b, &arc, f64::INFINITY)
                    .map(|(e, phi)| (e, phi, b, arc));
            }
            for (b, set) in sets.iter().enumerate() {
                for arc in set.arcs() {
                    if first.is_some_and(|f| f.1 == b && f.2 == *arc) {
                        continue;
                    }
                    let bound = best.map_or(f64::INFINITY, |x| x.0);
                    if let Some((e, phi)) = energy.minimum(b, arc, bound) {
                        best = Some((e, phi, b, *arc));
                    }
                }
            }
            let Some((_, phi, b, arc)) = best else {
                return Err(self.binding_limit(arm, srs, &lim));
            };
            if let Some(found) = self.settle(arm, srs, &lim, phi, &arc, Some(b)) {
                let goal = Goal::Energy {
                    tolerance: energy.tolerance(),
                };
                let at = self.gimbal_best(arm, srs, &lim, energy.exact_gimbals(), goal);
                return Ok(Self::prefer(arm, goal, found, at));
            }
            // A sliver that rounding makes infeasible: the other arcs.
            sets[b] = sets[b].without(&arc);
        }
    }

    /// The posture best for `goal` at a gimbal on the circle, with its
    /// score ([`Goal::score`]), if one lies there within the limits.
    ///
    /// At a gimbal exactly on the circle (the wrist's, or the shoulder's)
    /// the postures at its swivel are a circle of their own: joints 5 and 7
    /// (or 1 and 3), whose axes coincide there, trade angle. Each branch's
    /// angles jump there (the searches take each side's limit, two points
    /// of that circle), and the rest of the circle may do better. Along it
    /// the bodies between the two joints turn rigidly about their common
    /// axis and the others stay put, so the energy is
    /// `c + a cos(alpha) + b sin(alpha)` (three evaluations give it), and
    /// the weighted distance to a seed is a quadratic in `alpha` for each
    /// whole turn of the two differences: the best trade the limits allow
    /// is in closed form.
    fn gimbal_best(
        &self,
        arm: &Arm,
        srs: &Srs,
        lim: &JointLimits,
        gimbals: ExactGimbals,
        goal: Goal,
    ) -> Option<(f64, Solved)> {
        let score = |q: &[f64; 7]| goal.score(arm, q);
        let mut best: Option<(f64, Solved)> = None;
        for (phi, [i, j]) in gimbals.into_iter().flatten() {
            let (qs, m, elbow, n) = self.solutions(arm, srs, phi);
            if j >= n {
                // Without a hand rotation joints 5-7 are not solved.
                continue;
            }
            let inside =
                |k: usize, v: f64| lim.lower[k] - LIMIT_SNAP <= v && v <= lim.upper[k] + LIMIT_SNAP;
            // Joint j may also take a whole turn more or less.
            let turned = qs[..m].iter().flat_map(|q| {
                [-TAU, 0.0, TAU].map(|t| {
                    let mut q = *q;
                    q[j] += t;
                    q
                })
            });
            for q in turned {
                let q = &q;
                if !(0..n).all(|k| k == i || k == j || inside(k, q[k])) {
                    continue;
                }
                // Turning i by alpha and j by -alpha (axes alike) or
                // +alpha (opposite) keeps every frame past j.
                let axes = srs.pose(&arm.lengths(), q).axes;
                let s = if axes[i].dot(&axes[j]) > 0.0 {
                    -1.0
                } else {
                    1.0
                };
                let (lj, hj) = (lim.lower[j] - q[j], lim.upper[j] - q[j]);
                let (lj, hj) = if s > 0.0 { (lj, hj) } else { (-hj, -lj) };
                let lo = (lim.lower[i] - q[i]).max(lj);
                let hi = (lim.upper[i] - q[i]).min(hj);
                if lo.is_nan() || hi.is_nan() || lo > hi {
                    continue;
                }
                let traded = |a: f64| {
                    let mut t = *q;
                    t[i] += a;
                    t[j] += s * a;
                    lim.snap(&mut t[..n], 0);
                    t
                };
                // The limits' ends, and each goal's stationary trades.
                let mut alphas = [f64::NAN; 11];
                (alphas[0], alphas[1]) = (lo, hi);
                match goal {
                    Goal::Energy { .. } => {
                        let (e0, e1, e2) = (
                            score(&traded(0.0)),
                            score(&traded(FRAC_PI_2)),
                            score(&traded(-FRAC_PI_2)),
                        );
                        // e(alpha) = c + ca cos(alpha) + sa sin(alpha),
                        // least where (cos, sin) points against (ca, sa).
                        let c = 0.5 * (e1 + e2);
                        let (ca, sa) = (e0 - c, 0.5 * (e1 - e2));
                        let low = crate::math::atan2(-sa, -ca);
                        alphas[2..5].copy_from_slice(&[low - TAU, low, low + TAU]);
                    }
                    Goal::Nearest { seed, weights } => {
                        // w_i (q_i + a - s_i - 2 pi k_i)^2
                        // + w_j (q_j + s a - s_j - 2 pi k_j)^2, least at:
                        let (wi, wj) = (weights[i], weights[j]);
                        if wi + wj > 0.0 {
                            for (slot, (ki, kj)) in (-1..=1)
                                .flat_map(|a| (-1..=1).map(move |b| (a, b)))
                                .enumerate()
                            {
                                let di = seed[i] - q[i] + TAU * f64::from(ki);
                                let dj = seed[j] - q[j] + TAU * f64::from(kj);
                                alphas[2 + slot] = (wi * di + s * wj * dj) / (wi + wj);
                            }
                        }
                    }
                }
                for a in alphas.into_iter().filter(|a| lo <= *a && *a <= hi) {
                    let t = traded(a);
                    if !(0..n).all(|k| inside(k, t[k])) {
                        continue;
                    }
                    let v = score(&t);
                    if best.is_none_or(|b| v < b.0) {
                        best = Some((v, (phi, t, elbow)));
                    }
                }
            }
        }
        best
    }

    /// `found`, or the gimbal's best posture `at` where it does better for
    /// `goal` by more than the goal's tolerance.
    fn prefer(arm: &Arm, goal: Goal, found: Solved, at: Option<(f64, Solved)>) -> Solved {
        let f = goal.score(arm, &found.1);
        match at {
            Some((v, g)) if v < f - goal.tolerance(f) => g,
            _ => found,
        }
    }

    /// The swivel of a posture's elbow on this target's circle.
    pub(crate) fn swivel_of(&self, arm: &Arm, srs: &Srs, q: &Joints) -> Option<f64> {
        let p = srs.pose(&arm.lengths(), &(*q).into());
        let e = srs.base.transpose() * (p.elbow - srs.shoulder) - self.circle.center;
        let (x, y) = (e.dot(&self.circle.lowest), e.dot(&self.circle.binormal));
        (x.abs() + y.abs() > 1e-12).then(|| crate::math::atan2(y, x))
    }

    /// The solution within the limits nearest to `seed` in weighted joint
    /// distance, over every feasible swivel of all eight branches: the
    /// certified global minimum of [`crate::nearest`], the search MELARM-form
    /// arms use, on melarm's angles (`d (t - o) - q_seed` wraps as
    /// `t - (o + d q_seed)` since `d = +/-1`).
    fn nearest(
        &self,
        arm: &Arm,
        srs: &Srs,
        seed: &Joints,
        weights: &Joints,
    ) -> Result<(f64, [f64; 7], Vec3)> {
        crate::math::finite_joints(seed, "seed")?;
        if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(Error::InvalidParameter {
                name: "weights",
                value: *w,
                reason: "must be finite and not negative",
            });
        }
        let none = JointLimits {
            lower: [-PI; 7],
            upper: [PI; 7],
        };
        let lim = arm.limits().copied().unwrap_or(none);
        let map = self.map();
        // The cost `sum w wrap(d (t - o) - q_seed)^2` in melarm's angles
        // (d = +/-1, and whole turns do not count): targets o + d q_seed.
        let target: [f64; 7] = core::array::from_fn(|i| srs.offset[i] + srs.dir[i] * seed[i]);
        let w: [f64; 7] = core::array::from_fn(|i| weights[i]);
        let branches: [Branch; CHAIN_BRANCHES] = core::array::from_fn(|b| Branch::chain(b, map.t4));
        let seed_phi = self.swivel_of(arm, srs, seed);
        let mut sets = self.sets(srs, &lim);
        // A gimbal's circle of postures first: at a pose reached with the
        // wrist straight it often holds the seed itself, and its distance
        // prunes the search.
        let seed: [f64; 7] = core::array::from_fn(|i| seed[i]);
        let goal = Goal::Nearest {
            seed: &seed,
            weights: &w,
        };
        let at = self.gimbal_best(arm, srs, &lim, exact_gimbals(&map.forms()), goal);
        let bound = at.map_or(f64::INFINITY, |a| a.0);
        loop {
            let Some((phi, b, arc)) =
                nearest_exact(&map, &sets, &branches, &target, &w, seed_phi, bound)
            else {
                return at
                    .map(|a| a.1)
                    .ok_or_else(|| self.binding_limit(arm, srs, &lim));
            };
            if let Some(found) = self.settle(arm, srs, &lim, phi, &arc, Some(b)) {
                return Ok(Self::prefer(arm, goal, found, at));
            }
            // A sliver that rounding makes infeasible: the other arcs.
            sets[b] = sets[b].without(&arc);
        }
    }

    /// The solution of a swivel rule: the swivel, the joints and the elbow
    /// (melarm's frame).
    fn solve(&self, arm: &Arm, srs: &Srs, swivel: Swivel) -> Result<(f64, [f64; 7], Vec3)> {
        match swivel {
            Swivel::Lowest | Swivel::Angle(_) => {
                let phi = match swivel {
                    Swivel::Angle(p) => {
                        crate::ik::check_swivel(p)?;
                        p
                    }
                    _ => 0.0,
                };
                let (mut qs, m, elbow, n) = self.solutions(arm, srs, phi);
                Ok((phi, select(&mut qs[..m], n, arm.limits())?, elbow))
            }
            Swivel::LowestFeasible { margin } => {
                // The energy search built for each SIMD level, as the other
                // single calls (see crate::simd): its interval arithmetic
                // gains from the wider instructions, and every level gives
                // the same bits (no operation is fused).
                crate::simd::dispatch!(crate::simd::SimdLevel::single(), _N => self.lowest_feasible(arm, srs, margin))
            }
            Swivel::Nearest { seed, weights } => self.nearest(arm, srs, &seed, &weights),
        }
    }

    /// A point of melarm's frame in the base frame (mirrored for the left
    /// arm).
    fn to_base(&self, arm: &Arm, srs: &Srs, p: &Vec3) -> Vec3 {
        let b = srs.shoulder + srs.base * p;
        match arm.side() {
            Side::Right => b,
            Side::Left => mirror_vector(&b),
        }
    }
}

/// melarm's angles `t` as the arm's own `q = d (t - o)`, each moved by whole
/// turns to the middle of its range (so into the range wherever a turn can
/// put it there), or into `(-pi, pi]` without limits; the first `n`.
fn own_angles(srs: &Srs, t: &[f64; 7], n: usize, limits: Option<&JointLimits>) -> [f64; 7] {
    let mut q = [0.0; 7];
    for i in 0..n {
        let v = srs.dir[i] * (t[i] - srs.offset[i]);
        q[i] = match limits {
            None => wrap_angle(wrap_angle(v)),
            Some(l) => {
                let mid = 0.5 * (l.lower[i] + l.upper[i]);
                v + libm::round((mid - v) / TAU) * TAU
            }
        };
    }
    q
}

/// The first of `qs` within the limits (after snapping rounding onto
/// them), or the error of the one that misses by least.
fn select(qs: &mut [[f64; 7]], n: usize, limits: Option<&JointLimits>) -> Result<[f64; 7]> {
    let Some(lim) = limits else {
        return Ok(qs[0]);
    };
    let mut best: Option<(Error, f64)> = None;
    for q in qs.iter_mut() {
        lim.snap(&mut q[..n], 0);
        match lim.check(&q[..n], 0) {
            Ok(()) => return Ok(*q),
            Err(e) => {
                let v = lim.violation(&q[..n], 0);
                if best.as_ref().is_none_or(|b| v < b.1) {
                    best = Some((e, v));
                }
            }
        }
    }
    Err(best.map_or(Error::NonFinite { what: "q" }, |b| b.0))
}

/// [`crate::ik`] for a chain arm.
pub(crate) fn ik(
    arm: &Arm,
    srs: &Srs,
    target: Target,
    position: &Vec3,
    rotation: &Mat3,
    swivel: Swivel,
) -> Result<IkSolution> {
    let t = ChainTarget::new(arm, srs, target, position, Some(rotation))?;
    let (phi, q, elbow) = t.solve(arm, srs, swivel)?;
    Ok(IkSolution {
        q: Joints::from(q),
        elbow: t.to_base(arm, srs, &elbow),
        wrist: t.to_base(arm, srs, &t.wrist),
        swivel: phi,
    })
}

/// [`crate::ik_wrist`] for a chain arm.
pub(crate) fn ik_wrist(
    arm: &Arm,
    srs: &Srs,
    wrist: &Vec3,
    swivel: Swivel,
) -> Result<WristSolution> {
    let t = ChainTarget::new(arm, srs, Target::Wrist, wrist, None)?;
    let (phi, q, elbow) = t.solve(arm, srs, swivel)?;
    Ok(WristSolution {
        angles: Vec4::new(q[0], q[1], q[2], q[3]),
        elbow: t.to_base(arm, srs, &elbow),
        swivel: phi,
    })
}

/// [`crate::ik_all`] for a chain arm.
pub(crate) fn ik_all(
    arm: &Arm,
    srs: &Srs,
    target: Target,
    position: &Vec3,
    rotation: &Mat3,
    phi: f64,
) -> Result<Solutions> {
    crate::ik::check_swivel(phi)?;
    let t = ChainTarget::new(arm, srs, target, position, Some(rotation))?;
    let (qs, m, _, _) = t.solutions(arm, srs, phi);
    let mut out = Solutions::default();
    for q in &qs[..m] {
        let q = Joints::from(*q);
        let pose = crate::fk(arm, &q)?;
        let point = match target {
            Target::Hand => pose.hand,
            Target::Wrist => pose.wrist,
        };
        let fk_error = (point - position)
            .norm()
            .max((pose.hand_rotation - rotation).amax());
        let mut snapped = q;
        if let Some(l) = arm.limits() {
            l.snap(snapped.as_mut_slice(), 0);
        }
        out.push(Choice {
            q: snapped,
            within_limits: crate::within_limits(arm, &snapped),
            fk_error,
        });
    }
    Ok(out)
}

/// [`crate::feasible_swivels`] for a chain arm.
pub(crate) fn feasible_swivels(
    arm: &Arm,
    srs: &Srs,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    margin: f64,
) -> Result<FeasibleSwivels> {
    let t = ChainTarget::new(arm, srs, target, position, rotation)?;
    let Some(lim) = arm.limits() else {
        let full = SwivelSet::full();
        return Ok(FeasibleSwivels {
            branches: [full, full],
            union: full,
        });
    };
    Ok(chain_feasible(&t.map(), srs, &shrink(lim, margin)))
}

/// [`crate::lowest_feasible_swivel`] for a chain arm.
pub(crate) fn lowest_feasible_swivel(
    arm: &Arm,
    srs: &Srs,
    wrist: &Vec3,
    rotation: Option<&Mat3>,
    margin: f64,
) -> Result<f64> {
    // The wrist is given: a hand rotation only adds joints 5-7.
    let t = ChainTarget::new(arm, srs, Target::Wrist, wrist, rotation)?;
    // Built for each SIMD level, as in `ChainTarget::solve`.
    crate::simd::dispatch!(crate::simd::SimdLevel::single(), _N => Ok(t.lowest_feasible(arm, srs, margin)?.0))
}

/// [`crate::elbow_circle`] for a chain arm, in its base frame.
pub(crate) fn elbow_circle(arm: &Arm, srs: &Srs, wrist: &Vec3) -> Result<ElbowCircle> {
    let t = ChainTarget::new(arm, srs, Target::Wrist, wrist, None)?;
    let c = &t.circle;
    let turn = |v: &Vec3| match arm.side() {
        Side::Right => srs.base * v,
        Side::Left => mirror_vector(&(srs.base * v)),
    };
    Ok(ElbowCircle {
        center: t.to_base(arm, srs, &c.center),
        radius: c.radius,
        axis: turn(&c.axis),
        lowest: turn(&c.lowest),
        binormal: turn(&c.binormal),
    })
}

/// [`crate::hand_angles`] for a chain arm: joints 5-7 (the arm's own
/// angles, the first wrist branch) turning melarm's forearm frame
/// `wrist_rotation` (as [`crate::fk`] reports it) into the tool frame.
pub(crate) fn hand_angles(
    arm: &Arm,
    srs: &Srs,
    wrist_rotation: &Mat3,
    tool: &Mat3,
) -> Result<[f64; 3]> {
    let (cw, r) = match arm.side() {
        Side::Right => (*wrist_rotation, *tool),
        Side::Left => (mirror_rotation(wrist_rotation), mirror_rotation(tool)),
    };
    let bt = srs.base.transpose();
    let cw = bt * cw;
    let k = bt * r * srs.tool_rotation.transpose();
    let t = crate::ik::hand_angles_melarm(&cw, &k);
    let full = [0.0, 0.0, 0.0, 0.0, t[0], t[1], t[2]];
    let q = own_angles(srs, &full, 7, arm.limits());
    Ok([q[4], q[5], q[6]])
}
