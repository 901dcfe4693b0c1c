//! Inverse kinematics: the paper's lowest elbow (Eqs 7-8), the swivel family
//! around it, the lowest feasible elbow, the hand direction (Eqs 9-11) and the
//! full seven-joint solution.
//!
//! All the geometry is solved for the right arm; a left-arm target is mirrored
//! into the right arm's frame, solved, and the same joint angles are returned
//! (the left arm is the mirror image: the same angles give the mirrored
//! posture, `M = diag(-1, 1, 1)`; see `docs/paper.md`).

use core::f64::consts::PI;

use crate::error::{Error, Result, Singularity};
use crate::kinematics::{V3, upper_frames};
use crate::math::{
    atan2_n, check_rotation, finite3, mirror_rotation, mirror_vector, sin_cos, sqrt, wrap_angle,
};
use crate::model::{Arm, JointLimits, LIMIT_SNAP, Side};
use crate::simd::{Real, SimdLevel, dispatch};
use crate::swivel::{Prepared, SwivelMap, nearest, prepare_right, shrink};
use crate::{Joints, Mat3, Vec3, Vec4};

/// Relative tolerance for "exactly on the workspace boundary": a wrist this
/// close outside the reachable shell is treated as on it.
pub(crate) const REACH_TOL: f64 = 1e-12;
/// Below this relative size a direction is treated as undefined and the
/// documented convention is used instead.
pub(crate) const DEGENERATE: f64 = 1e-12;
/// Tolerance of the rotation-matrix check on `K`.
pub const ROTATION_TOLERANCE: f64 = 1e-6;
/// Largest `|phi|` of a swivel angle, radians ([`Swivel::Angle`],
/// [`crate::ik_all`]): at 1e6 rad the angle modulo `2 pi` still has about
/// ten correct digits; far beyond it the remainder means nothing.
pub const MAX_SWIVEL: f64 = 1e6;

/// Checks a given swivel angle: finite and within [`MAX_SWIVEL`].
pub(crate) fn check_swivel(phi: f64) -> Result<()> {
    if !phi.is_finite() {
        return Err(Error::NonFinite { what: "swivel" });
    }
    if phi.abs() > MAX_SWIVEL {
        return Err(Error::InvalidParameter {
            name: "swivel",
            value: phi,
            reason: "must lie within +/-1e6 rad (the angle is taken modulo 2 pi)",
        });
    }
    Ok(())
}

/// How to place the elbow on its circle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Swivel {
    /// The paper's lowest elbow (Eqs 7-8): swivel angle 0.
    #[default]
    Lowest,
    /// A given swivel angle `phi`, radians, of the elbow about the
    /// shoulder-to-wrist line, measured from the lowest elbow (right-hand
    /// sense about the line for the right arm; mirrored for the left so the
    /// same `phi` gives the mirror-image posture).
    ///
    /// `|phi|` must not exceed [`MAX_SWIVEL`] (1e6 rad): the angle is taken
    /// modulo `2 pi`, and beyond that bound its remainder has lost most of
    /// its digits (at 1e16 rad it is meaningless), so such an angle is
    /// refused ([`Error::InvalidParameter`] named `"swivel"`) rather than
    /// silently wrapped. A NaN or infinite angle is [`Error::NonFinite`].
    Angle(f64),
    /// The minimum-potential-energy posture that keeps every checked joint
    /// within its limits shrunk by `margin` (see [`lowest_feasible_swivel`]):
    /// exact, from the closed-form feasible swivel set
    /// ([`crate::feasible_swivels`]). For an arm built from a chain
    /// ([`crate::Arm::from_chain`]), whose bodies' centres of gravity may lie
    /// off the link lines, the least potential energy over every feasible
    /// arc of every branch, found by branch and bound with certified
    /// bounds (not by sampling), to within 1e-12 of the arm's weight times
    /// its reach. Where the swivel circle passes through the wrist's or the
    /// shoulder's gimbal (joint 6, or 2, at zero on the iiwa), the postures
    /// at that one swivel form a circle of their own, joints 5 and 7 (or 1
    /// and 3) trading angle; its least energy within the limits, in closed
    /// form, counts too.
    LowestFeasible {
        /// How far inside every limit the posture must stay, radians (0:
        /// on the limit is allowed).
        margin: f64,
    },
    /// The solution within the limits nearest to a seed posture in
    /// weighted joint distance `sum w_i d_i^2` (`d_i` the wrapped
    /// difference), over every feasible swivel of both elbow branches (all
    /// eight branches for an arm built from a chain): for following a path
    /// without jumps ([`crate::batch::ik_path`]).
    ///
    /// The global minimum over the feasible arcs, not a sampled guess: a
    /// first bound at the seed's own swivel, polished by Newton's method;
    /// the swivels where each joint lies within the bound's reach of its
    /// seed value, in closed form (the roots of one trig form per joint, as
    /// for the limits); on those, branch and bound with certified bounds
    /// (interval arithmetic on the joints' derivatives along the swivel),
    /// and Newton's method, kept in its bracket, wherever the distance is
    /// convex. The least distance is certified to a relative 1e-12, its
    /// swivel to the last digits; a tie keeps the first branch and swivel
    /// found in a fixed order. For an arm built from a chain, where the
    /// swivel circle passes through the wrist's or the shoulder's gimbal
    /// the postures at that swivel (joints 5 and 7, or 1 and 3, trading
    /// angle) count too, their least distance in closed form.
    Nearest {
        /// The posture to stay near, radians.
        seed: Joints,
        /// The weight of each joint (non-negative).
        weights: Joints,
    },
}

impl Swivel {
    /// [`Swivel::LowestFeasible`] with no margin.
    pub const LOWEST_FEASIBLE: Swivel = Swivel::LowestFeasible { margin: 0.0 };

    /// [`Swivel::Nearest`] with all weights 1.
    pub fn nearest(seed: Joints) -> Swivel {
        Swivel::Nearest {
            seed,
            weights: Joints::repeat(1.0),
        }
    }
}

/// What an IK position target names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Target {
    /// The prehension point H (the wrist is then `P_h + l3 k3`).
    #[default]
    Hand,
    /// The wrist point W.
    Wrist,
}

/// The circle on which the elbow can lie for a given wrist point.
///
/// Its points are `center + radius (cos(phi) lowest + sin(phi) binormal)`;
/// `phi = 0` is the lowest elbow of Eq 7.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElbowCircle {
    /// Centre, on the shoulder-to-wrist line, metres.
    pub center: Vec3,
    /// Radius, metres (0 at the workspace boundary).
    pub radius: f64,
    /// Unit vector from the shoulder towards the wrist.
    pub axis: Vec3,
    /// Unit vector from the centre to the lowest elbow: in the vertical plane
    /// through S and W, perpendicular to `axis`, pointing down.
    pub lowest: Vec3,
    /// Unit vector completing the frame: `phi = pi/2` puts the elbow here.
    pub binormal: Vec3,
}

impl ElbowCircle {
    /// The elbow point at swivel angle `phi` (radians).
    #[inline(always)]
    pub fn point(&self, phi: f64) -> Vec3 {
        let (s, c) = sin_cos(phi);
        self.center + (self.lowest * c + self.binormal * s) * self.radius
    }

    fn mirrored(&self) -> ElbowCircle {
        ElbowCircle {
            center: mirror_vector(&self.center),
            radius: self.radius,
            axis: mirror_vector(&self.axis),
            lowest: mirror_vector(&self.lowest),
            binormal: mirror_vector(&self.binormal),
        }
    }
}

/// Joints 1-4 for a wrist target, with the elbow point they put the arm at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristSolution {
    /// `[t1, t2, t3, t4]`, radians.
    pub angles: Vec4,
    /// The elbow point `P_e`, metres.
    pub elbow: Vec3,
    /// The swivel angle used, radians (0 for the lowest elbow).
    pub swivel: f64,
}

/// All seven joints for a hand (or wrist) target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// `[t1, ..., t7]`, radians.
    pub q: Joints,
    /// The elbow point, metres.
    pub elbow: Vec3,
    /// The wrist point, metres.
    pub wrist: Vec3,
    /// The swivel angle used, radians.
    pub swivel: f64,
}

/// Sines and cosines of t1..t4 for the `t4 >= 0` branch. The angles
/// themselves are only needed at the end, so all seven `atan2` calls of a
/// solution run together in one vectorised pass.
#[derive(Debug, Clone, Copy)]
struct ArmSinCos {
    s: [f64; 4],
    c: [f64; 4],
}

impl ArmSinCos {
    /// The columns of `C_w` from the sines and cosines (Eqs 1-2), no
    /// trigonometry, as scalar expressions.
    #[inline(always)]
    fn wrist_columns(&self) -> [Vec3; 3] {
        let [e0, _, _, w1, w2] = upper_frames(self.s, self.c);
        [e0, w1, w2]
    }
}

/// The right arm's elbow circle for wrist point `p` (Eq 7, with Eq 8's
/// coefficients corrected as `docs/paper.md` sets out).
#[inline(always)]
pub(crate) fn right_circle(lengths: &[f64; 3], p: &Vec3) -> Result<ElbowCircle> {
    let [l1, l2, _] = *lengths;
    let r2 = p.x * p.x + p.y * p.y;
    let big_r2 = r2 + p.z * p.z;
    let big_r = sqrt(big_r2);
    let (min, max) = ((l1 - l2).abs(), l1 + l2);
    if !big_r.is_finite() || big_r > max * (1.0 + REACH_TOL) || big_r < min - max * REACH_TOL {
        // The squared norm overflows for huge inputs; report the true distance.
        let distance = if big_r.is_finite() {
            big_r
        } else {
            let m = p.x.abs().max(p.y.abs()).max(p.z.abs());
            m * (p / m).norm()
        };
        return Err(Error::Unreachable { distance, min, max });
    }
    if big_r <= max * DEGENERATE {
        return Err(Error::Singular {
            kind: Singularity::WristAtShoulder,
        });
    }
    let [center, axis, lowest, binormal, radius] = circle_parts(lengths, p, r2, big_r2, big_r);
    Ok(ElbowCircle {
        center,
        radius: radius.x,
        axis,
        lowest,
        binormal,
    })
}

/// The right arm's elbow circle once the reach checks have passed, from the
/// wrist `p`, `r2 = p_x^2 + p_y^2`, `R^2` and `R`: `[center, axis, lowest,
/// binormal, (radius, 0, 0)]`. Shared, generic, by the single solver and the
/// SIMD batch kernel, so both give the same bits.
#[inline(always)]
pub(crate) fn circle_parts<T: Real>(
    lengths: &[f64; 3],
    p: &V3<T>,
    r2: T,
    big_r2: T,
    big_r: T,
) -> [V3<T>; 5] {
    let [l1, l2, _] = *lengths;
    let max = l1 + l2;
    let (maxt, zero) = (T::splat(max), T::splat(0.0));
    // delta = (R^2 + l1^2 - l2^2) / 2; D = sqrt(R^2 l1^2 - delta^2), written
    // as a product of four factors so that it stays accurate at the boundary.
    // (l1 - l2) grouped first: with equal or nearly equal links and the
    // wrist near the shoulder, R^2 and R must not be lost against l^2, l.
    let (diff, neg_diff) = (T::splat(l1 - l2), T::splat(l2 - l1));
    let delta = T::splat(0.5) * (big_r2 + diff * T::splat(l1 + l2));
    let d2 = T::splat(0.25)
        * (maxt - big_r).max(zero)
        * (big_r + neg_diff).max(zero)
        * (big_r + diff).max(zero)
        * (big_r + maxt);
    let d = d2.sqrt();
    let r = r2.sqrt();
    // Horizontal direction of the wrist. On the shoulder vertical (r = 0) the
    // plane of Eq 7 is undefined: take the forward (+j) plane, the limit of
    // wrists approaching from the front.
    let horizontal = r.gt(big_r * T::splat(DEGENERATE));
    let hx = T::select(horizontal, p.x / r, zero);
    let hy = T::select(horizontal, p.y / r, T::splat(1.0));
    let axis = V3::new(p.x / big_r, p.y / big_r, p.z / big_r);
    let lowest = V3::new(p.z * hx / big_r, p.z * hy / big_r, -r / big_r);
    let binormal = V3::new(
        axis.y * lowest.z - axis.z * lowest.y,
        axis.z * lowest.x - axis.x * lowest.z,
        axis.x * lowest.y - axis.y * lowest.x,
    );
    let c = delta / big_r;
    [
        V3::new(axis.x * c, axis.y * c, axis.z * c),
        axis,
        lowest,
        binormal,
        V3::new(d / big_r, zero, zero),
    ]
}

/// Sines and cosines of t1..t4 (branch `t4 >= 0`) putting the right arm's
/// elbow at `e` and wrist at `p` (Eq 8, every quadrant kept).
#[inline(always)]
fn arm_angles(e: &Vec3, p: &Vec3) -> ArmSinCos {
    let (s, c) = arm_sin_cos(e, p);
    ArmSinCos { s, c }
}

/// [`arm_angles`], generic (the single solver and the SIMD batch kernel).
#[inline(always)]
pub(crate) fn arm_sin_cos<T: Real>(e: &V3<T>, p: &V3<T>) -> ([T; 4], [T; 4]) {
    let (zero, one, tiny) = (T::splat(0.0), T::splat(1.0), T::splat(DEGENERATE));
    // P_e = l1 (-s2, s1 c2, -c1 c2).
    let rho = (e.y * e.y + e.z * e.z).sqrt();
    let n = (rho * rho + e.x * e.x).sqrt();
    let (s2, c2) = (-e.x / n, rho / n);
    // Upper arm horizontal and sideways (t2 = +/-90 deg): t1 is free; take 0.
    let tilted = rho.gt(n * tiny);
    let s1 = T::select(tilted, e.y / rho, zero);
    let c1 = T::select(tilted, -e.z / rho, one);
    // The forearm direction in the frame Cx(t1) Cy(t2) is Cz(t3) (0, s4, -c4).
    let u = V3::new(p.x - e.x, p.y - e.y, p.z - e.z);
    let a1 = c1 * u.y + s1 * u.z;
    let a2 = c1 * u.z - s1 * u.y;
    let v0 = c2 * u.x - s2 * a2;
    let v1 = a1;
    let v2 = s2 * u.x + c2 * a2;
    let h = (v0 * v0 + v1 * v1).sqrt();
    let m = (h * h + v2 * v2).sqrt();
    let (s4, c4) = (h / m, -v2 / m);
    // Straight or folded elbow: t3 is free; take 0.
    let bent = h.gt(m * tiny);
    let s3 = T::select(bent, -v0 / h, zero);
    let c3 = T::select(bent, v1 / h, one);
    ([s1, s2, s3, s4], [c1, c2, c3, c4])
}

/// t5..t7 from `A = C_w^T K = Cz(t5) Cy(t6) Cx(t7)` (Eqs 10-11 with
/// `Cx(t7)`, where Eq 10 misprints `Cz(t7)`).
///
/// t6 comes from `atan2` (accurate near +/-90 degrees, unlike `asin`), t7 from
/// the last row, and t5 from what is left after undoing t6 and t7, so that
/// rounding in one angle is absorbed by the next and the product reproduces
/// `K` to rounding even close to the gimbal. At the gimbal itself
/// (`cos t6 = 0`) t7 is set to 0 and the whole turn goes into t5.
#[inline]
fn hand_angles_right(cw: &Mat3, k: &Mat3) -> [f64; 3] {
    hand_angles_melarm(cw, k)
}

/// [`hand_angles_right`], for the chain arms' solver.
#[inline]
pub(crate) fn hand_angles_melarm(cw: &Mat3, k: &Mat3) -> [f64; 3] {
    let (y, x) = hand_atan2_args(cw, k);
    atan2_n(&y, &x)
}

/// The `(y, x)` arguments of the three `atan2` calls of [`hand_angles_right`].
#[inline]
fn hand_atan2_args(cw: &Mat3, k: &Mat3) -> ([f64; 3], [f64; 3]) {
    let col = |j: usize| Vec3::new(cw[(0, j)], cw[(1, j)], cw[(2, j)]);
    hand_atan2_args_cols(&[col(0), col(1), col(2)], k)
}

/// [`hand_atan2_args`] from the columns of `C_w`: `A = C_w^T K` entry by
/// entry as scalar dot products (a matrix product here is packed and
/// shuffled as a whole by the vectoriser, for no gain).
#[inline(always)]
fn hand_atan2_args_cols(cw: &[Vec3; 3], k: &Mat3) -> ([f64; 3], [f64; 3]) {
    let k: [[f64; 3]; 3] = core::array::from_fn(|r| core::array::from_fn(|j| k[(r, j)]));
    hand_args(cw, &k)
}

/// Entry `(i, j)` of `A = C_w^T K`. (A function: closures are not always
/// inlined into the SIMD kernels.)
#[inline(always)]
fn entry<T: Real>(cw: &[V3<T>; 3], k: &[[T; 3]; 3], i: usize, j: usize) -> T {
    cw[i].x * k[0][j] + cw[i].y * k[1][j] + cw[i].z * k[2][j]
}

/// [`hand_atan2_args_cols`], generic, with `K` as rows (`k[r][j]`).
#[inline(always)]
pub(crate) fn hand_args<T: Real>(cw: &[V3<T>; 3], k: &[[T; 3]; 3]) -> ([T; 3], [T; 3]) {
    let a = |i: usize, j: usize| entry(cw, k, i, j);
    let (a20, a21, a22) = (a(2, 0), a(2, 1), a(2, 2));
    let c6 = (a21 * a21 + a22 * a22).sqrt();
    let m = (c6 * c6 + a20 * a20).sqrt();
    let (s6, c6n) = (-a20 / m, c6 / m);
    let off_gimbal = c6.gt(T::splat(DEGENERATE));
    let s7 = T::select(off_gimbal, a21 / c6, T::splat(0.0));
    let c7 = T::select(off_gimbal, a22 / c6, T::splat(1.0));
    let x = a(0, 0) * c6n + (a(0, 1) * s7 + a(0, 2) * c7) * s6;
    let y = a(1, 0) * c6n + (a(1, 1) * s7 + a(1, 2) * c7) * s6;
    ([y, s6, s7], [x, c6n, c7])
}

/// Hand direction, Eqs 9-11: t5, t6, t7 that turn the forearm frame
/// `wrist_rotation` (`C_w`) into the hand frame `hand_rotation` (`K`, whose
/// columns are the hand's x, y, z axes), both in the arm's shoulder frame.
///
/// `t6 = +/-90 degrees` is a gimbal: t5 and t7 then turn about the same axis
/// and only their sum (or difference) is fixed; t7 = 0 is chosen.
///
/// # Errors
/// [`Error::NonFinite`] or [`Error::NotARotation`] if either matrix is not a
/// finite proper rotation (tolerance [`ROTATION_TOLERANCE`]).
pub fn hand_angles(arm: &Arm, wrist_rotation: &Mat3, hand_rotation: &Mat3) -> Result<[f64; 3]> {
    check_rotation(wrist_rotation, ROTATION_TOLERANCE)?;
    check_rotation(hand_rotation, ROTATION_TOLERANCE)?;
    if let Some(srs) = arm.chain() {
        return crate::chain_ik::hand_angles(arm, srs, wrist_rotation, hand_rotation);
    }
    Ok(match arm.side() {
        Side::Right => hand_angles_right(wrist_rotation, hand_rotation),
        Side::Left => hand_angles_right(
            &mirror_rotation(wrist_rotation),
            &mirror_rotation(hand_rotation),
        ),
    })
}

/// The elbow circle for a wrist point in the arm's shoulder frame (Eq 7).
///
/// # Errors
/// [`Error::NonFinite`]; [`Error::Unreachable`] outside
/// `|l1 - l2| <= R <= l1 + l2`; [`Error::Singular`] with
/// [`Singularity::WristAtShoulder`] for a wrist at the shoulder point.
pub fn elbow_circle(arm: &Arm, wrist: &Vec3) -> Result<ElbowCircle> {
    finite3(wrist, "wrist")?;
    if let Some(srs) = arm.chain() {
        return crate::chain_ik::elbow_circle(arm, srs, wrist);
    }
    match arm.side() {
        Side::Right => right_circle(&arm.lengths(), wrist),
        Side::Left => Ok(right_circle(&arm.lengths(), &mirror_vector(wrist))?.mirrored()),
    }
}

/// One swivel angle's candidate solutions: the `t4 >= 0` branch and its
/// flip `(t3 + pi, -t4)`, whose `C_w` is `C_w Cz(pi)` so that only t5 moves
/// (by pi). `n` is how many joints are solved (4, or 7 with a hand rotation).
pub(crate) struct Candidates {
    pub elbow: Vec3,
    pub q: [[f64; 7]; 2],
    pub n: usize,
    /// Sines and cosines of t1..t4 of the first branch.
    pub sin_cos_a: ([f64; 4], [f64; 4]),
}

impl Candidates {
    #[inline(always)]
    pub(crate) fn at(circle: &ElbowCircle, wrist: &Vec3, phi: f64, k: Option<&Mat3>) -> Candidates {
        // The lowest elbow (phi = 0, the common case) needs no sine: the
        // kernel gives exactly (0, 1) there anyway.
        let elbow = if phi == 0.0 {
            circle.center + circle.lowest * circle.radius
        } else {
            circle.point(phi)
        };
        let a = arm_angles(&elbow, wrist);
        // All the atan2 calls of a candidate in one vectorised pass: eight
        // lanes (one padding) with a hand rotation, four without.
        let (t, n) = match k {
            Some(k) => {
                let (hy, hx) = hand_atan2_args_cols(&a.wrist_columns(), k);
                let [s1, s2, s3, s4] = a.s;
                let [c1, c2, c3, c4] = a.c;
                let y = [s1, s2, s3, s4, hy[0], hy[1], hy[2], 0.0];
                let x = [c1, c2, c3, c4, hx[0], hx[1], hx[2], 1.0];
                (atan2_n(&y, &x), 7)
            }
            None => {
                let t = atan2_n(&a.s, &a.c);
                ([t[0], t[1], t[2], t[3], 0.0, 0.0, 0.0, 0.0], 4)
            }
        };
        let qa = [t[0], t[1], t[2], t[3], t[4], t[5], t[6]];
        let mut qb = qa;
        qb[2] = wrap_angle(qa[2] + PI);
        qb[3] = -qa[3];
        if n == 7 {
            qb[4] = wrap_angle(qa[4] + PI);
        }
        Candidates {
            elbow,
            q: [qa, qb],
            n,
            sin_cos_a: (a.s, a.c),
        }
    }

    /// The branch rule (`docs/paper.md`): the branch inside the limits;
    /// if both are, the one with `t4 >= 0`. Without limits, `t4 >= 0`.
    /// On failure, the violated limit of the branch that misses by less.
    pub(crate) fn select(
        &self,
        limits: Option<&JointLimits>,
    ) -> core::result::Result<[f64; 7], (Error, f64)> {
        let [qa, qb] = self.q;
        select_branch(qa, qb, self.n, limits)
    }

    /// [`Candidates::select`] where only a feasible answer matters: the
    /// same branch when there is one, `None` without naming a limit.
    #[inline(always)]
    pub(crate) fn select_feasible(&self, lim: &JointLimits) -> Option<[f64; 7]> {
        let [mut qa, mut qb] = self.q;
        let n = self.n;
        lim.snap_first(&mut qa, n);
        lim.snap_first(&mut qb, n);
        if lim.holds_first(&qa, n) {
            Some(qa)
        } else if lim.holds_first(&qb, n) {
            Some(qb)
        } else {
            None
        }
    }
}

/// [`Candidates::select`] on the two branches' angles (`n` joints solved).
#[inline]
pub(crate) fn select_branch(
    mut qa: [f64; 7],
    mut qb: [f64; 7],
    n: usize,
    limits: Option<&JointLimits>,
) -> core::result::Result<[f64; 7], (Error, f64)> {
    {
        let Some(lim) = limits else {
            return Ok(qa);
        };
        lim.snap(&mut qa[..n], 0);
        lim.snap(&mut qb[..n], 0);
        match (lim.check(&qa[..n], 0), lim.check(&qb[..n], 0)) {
            (Ok(()), _) => Ok(qa),
            (Err(_), Ok(())) => Ok(qb),
            (Err(ea), Err(eb)) => {
                let (va, vb) = (lim.violation(&qa[..n], 0), lim.violation(&qb[..n], 0));
                if va <= vb {
                    Err((ea, va))
                } else {
                    Err((eb, vb))
                }
            }
        }
    }
}

/// The solution at the feasible swivel of smallest `|phi|` (exact), or the
/// binding limit. Inlined into each SIMD level's copy of [`ik`].
#[inline(always)]
fn lowest_feasible(
    circle: &ElbowCircle,
    wrist: &Vec3,
    k: Option<&Mat3>,
    limits: &JointLimits,
    margin: f64,
) -> Result<(f64, Candidates, [f64; 7])> {
    // Potential energy is U(0) + K (1 - cos phi) with K >= 0 (the lowest
    // direction is the only one with a vertical component), so the lowest
    // feasible elbow is the feasible swivel of smallest |phi|.
    let c0 = Candidates::at(circle, wrist, 0.0, k);
    let lim = shrink(limits, margin);
    if let Some(q) = c0.select_feasible(&lim) {
        return Ok((0.0, c0, q));
    }
    let map = SwivelMap::new(circle, &c0, k);
    // Only the sub-arcs nearest to zero are decided, not the whole set,
    // and not yet the arc that holds the answer; unless the answer lies at
    // +/-pi, where the union is built once.
    let mut union = None;
    let phi = match map.nearest_to_zero_phi(&lim) {
        Some(phi) => phi,
        None => union
            .insert(map.union(&lim))
            .nearest_to_zero()
            .map(|(phi, _)| phi),
    };
    let Some(phi) = phi else {
        return Err(binding_limit(&map, circle, wrist, k, &lim));
    };
    // The common case, the solver's answer at phi itself, here in the code
    // built for this SIMD level (settle, whose loop is not inlined, is built
    // for the baseline); settle's first step is the same solve.
    let c = Candidates::at(circle, wrist, phi, k);
    if let Some(q) = c.select_feasible(&lim) {
        return Ok((phi, c, q));
    }
    // Rounding puts phi a hair outside a limit: the arc that holds it
    // tells settle which way is inside.
    let nearest = match union {
        Some(u) => u.nearest_to_zero(),
        None => map.nearest_to_zero_fast(&lim).unwrap_or_else(|| {
            let u = union.insert(map.union(&lim));
            u.nearest_to_zero()
        }),
    };
    let Some((_, arc)) = nearest else {
        return Err(binding_limit(&map, circle, wrist, k, &lim));
    };
    if let Some(found) = settle(circle, wrist, k, &lim, phi, &arc, None) {
        return Ok(found);
    }
    // A sliver of an arc that rounding makes infeasible (at a tangency or
    // the wrist gimbal) must not hide the others: try them, nearest first.
    let union = union.unwrap_or_else(|| map.union(&lim));
    let mut rest = [(0.0f64, crate::swivel::Arc::default()); crate::swivel::MAX_ARCS];
    let mut n = 0;
    for a in union.arcs().iter().filter(|a| **a != arc) {
        rest[n] = (a.nearest_to_zero(), *a);
        n += 1;
    }
    rest[..n].sort_unstable_by(|x, y| x.0.abs().total_cmp(&y.0.abs()));
    rest[..n]
        .iter()
        .find_map(|(p, a)| settle(circle, wrist, k, &lim, *p, a, None))
        .ok_or_else(|| binding_limit(&map, circle, wrist, k, &lim))
}

/// The solver's answer at `phi` on `arc`, or a hair inside the arc when
/// rounding puts the boundary itself a hair outside a limit (or further
/// inside, up to the arc's other end, when a hand rotation off orthonormal
/// within the tolerance moves the solver's boundary from the map's).
/// `branch` forces one elbow branch.
fn settle(
    circle: &ElbowCircle,
    wrist: &Vec3,
    k: Option<&Mat3>,
    lim: &JointLimits,
    phi: f64,
    arc: &crate::swivel::Arc,
    branch: Option<usize>,
) -> Option<(f64, Candidates, [f64; 7])> {
    let inward = if phi - arc.start < arc.end - phi {
        1.0
    } else {
        -1.0
    };
    let mut step = 0.0;
    // Steps 1e-14 * 4^k: the last ones reach across any arc.
    for _ in 0..26 {
        let p = (phi + inward * step).clamp(arc.start, arc.end);
        let c = Candidates::at(circle, wrist, p, k);
        let q = match branch {
            None => c.select(Some(lim)).ok(),
            Some(b) => {
                let mut q = c.q[b];
                lim.snap(&mut q[..c.n], 0);
                lim.check(&q[..c.n], 0).is_ok().then_some(q)
            }
        };
        if let Some(q) = q {
            return Some((p, c, q));
        }
        step = if step == 0.0 { 1e-14 } else { step * 4.0 };
    }
    None
}

/// The limit that makes a target infeasible: a joint that is outside its
/// range at every swivel on both branches by itself, if there is one;
/// otherwise the limit violated at the swivel that comes closest to
/// feasible (smallest total violation over 720 samples).
fn binding_limit(
    map: &SwivelMap,
    circle: &ElbowCircle,
    wrist: &Vec3,
    k: Option<&Mat3>,
    lim: &JointLimits,
) -> Error {
    let c0 = Candidates::at(circle, wrist, 0.0, k);
    for j in 0..c0.n {
        let mut alone = JointLimits {
            lower: [f64::NEG_INFINITY; 7],
            upper: [f64::INFINITY; 7],
        };
        alone.lower[j] = lim.lower[j];
        alone.upper[j] = lim.upper[j];
        // Out of range at every swivel means out of range at 0 too (an
        // isolated feasible swivel, as a zero-width range has, is not an arc).
        let out = |v: f64| !(lim.lower[j] - LIMIT_SNAP <= v && v <= lim.upper[j] + LIMIT_SNAP);
        if out(c0.q[0][j]) && out(c0.q[1][j]) && map.union(&alone).is_empty() {
            // Report the value of the branch that misses by less at phi = 0.
            let v = [c0.q[0][j], c0.q[1][j]]
                .into_iter()
                .min_by(|a, b| {
                    let miss = |v: f64| (lim.lower[j] - v).max(v - lim.upper[j]);
                    miss(*a).total_cmp(&miss(*b))
                })
                .unwrap_or(c0.q[0][j]);
            return Error::JointLimit {
                joint: (j + 1) as u8,
                value: v,
                min: lim.lower[j],
                max: lim.upper[j],
            };
        }
    }
    let mut best: Option<(Error, f64)> = None;
    for i in 0..720 {
        let phi = -PI + (i as f64 + 0.5) * (PI / 360.0);
        if let Err(e) = Candidates::at(circle, wrist, phi, k).select(Some(lim))
            && best.is_none_or(|b| e.1 < b.1)
        {
            best = Some(e);
        }
    }
    best.map_or(
        Error::JointLimit {
            joint: 0,
            value: 0.0,
            min: 0.0,
            max: 0.0,
        },
        |b| b.0,
    )
}

/// The minimum-potential-energy swivel angle within the joint limits
/// (shrunk by `margin`, radians).
///
/// The lowest elbow (Eq 7) minimises the potential energy over the whole
/// elbow circle, but Table 1's ranges reject it for about half of the
/// reachable wrist points. Along the circle the energy is
/// `U(0) + K (1 - cos phi)` with `K >= 0` (only the lowest direction has a
/// vertical component), so the answer is the feasible swivel of smallest
/// `|phi|` (`+phi` on a tie) of the exact feasible set
/// ([`crate::feasible_swivels`]): no grid, an arc of any width is found.
/// Only the limits' roots and the sub-arcs between them nearest to zero
/// are examined, not the whole set, and the answer is the whole set's to
/// the bit.
/// When the lowest elbow is infeasible the answer lies on a limit; a
/// `margin` keeps it that far inside.
///
/// With `hand_rotation = None` only joints 1-4 are checked; with a hand
/// rotation `K`, all seven. An arm without limits returns 0.
///
/// # Errors
/// Those of [`elbow_circle`] and [`hand_angles`]; [`Error::InvalidParameter`]
/// for a negative or non-finite margin; if no swivel is feasible,
/// [`Error::JointLimit`] naming the binding limit: a joint that is out of
/// range at every swivel by itself, or else the limit violated where the arm
/// comes closest to feasible.
pub fn lowest_feasible_swivel(
    arm: &Arm,
    wrist: &Vec3,
    hand_rotation: Option<&Mat3>,
    margin: f64,
) -> Result<f64> {
    if let Some(srs) = arm.chain() {
        return crate::chain_ik::lowest_feasible_swivel(arm, srs, wrist, hand_rotation, margin);
    }
    finite3(wrist, "wrist")?;
    if let Some(r) = hand_rotation {
        check_rotation(r, ROTATION_TOLERANCE)?;
    }
    let sol = solve(arm, wrist, hand_rotation, Swivel::LowestFeasible { margin })?;
    Ok(sol.2)
}

/// A target in the right arm's frame: the elbow circle, the wrist and `K`,
/// mirrored for the left arm.
pub(crate) fn prepare(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
) -> Result<Prepared> {
    finite3(position, "position")?;
    if let Some(r) = rotation {
        check_rotation(r, ROTATION_TOLERANCE)?;
    }
    let wrist = match (target, rotation) {
        (Target::Hand, Some(r)) => position + r.column(2) * arm.lengths()[2],
        _ => *position,
    };
    let w = match arm.side() {
        Side::Left => mirror_vector(&wrist),
        Side::Right => wrist,
    };
    let circle = right_circle(&arm.lengths(), &w)?;
    Ok(prepare_right(arm, target, position, rotation, &w, circle))
}

/// The shared solver: right-arm frame inside, mirrored at the boundary.
/// Returns (joints, elbow, swivel). Inlined into each SIMD level's copy of
/// [`ik`] and [`ik_wrist`].
#[inline(always)]
fn solve(
    arm: &Arm,
    wrist: &Vec3,
    k: Option<&Mat3>,
    swivel: Swivel,
) -> Result<([f64; 7], Vec3, f64)> {
    finite3(wrist, "wrist")?;
    if let Swivel::Angle(phi) = swivel {
        check_swivel(phi)?;
    }
    let left = arm.side() == Side::Left;
    let (w, km) = if left {
        (mirror_vector(wrist), k.map(mirror_rotation))
    } else {
        (*wrist, k.copied())
    };
    let circle = right_circle(&arm.lengths(), &w)?;
    let limits = arm.limits();
    let (phi, cand, q) = match swivel {
        Swivel::Lowest | Swivel::Angle(_) => {
            let phi = match swivel {
                Swivel::Angle(p) => p,
                _ => 0.0,
            };
            let c = Candidates::at(&circle, &w, phi, km.as_ref());
            let q = c.select(limits).map_err(|e| e.0)?;
            (phi, c, q)
        }
        Swivel::LowestFeasible { margin } => {
            if !(margin.is_finite() && margin >= 0.0) {
                return Err(Error::InvalidParameter {
                    name: "margin",
                    value: margin,
                    reason: "must be finite and not negative",
                });
            }
            match limits {
                None => {
                    let c = Candidates::at(&circle, &w, 0.0, km.as_ref());
                    let q = c.select(None).map_err(|e| e.0)?;
                    (0.0, c, q)
                }
                Some(lim) => lowest_feasible(&circle, &w, km.as_ref(), lim, margin)?,
            }
        }
        Swivel::Nearest { seed, weights } => {
            crate::math::finite_joints(&seed, "seed")?;
            if !weights.iter().all(|w| w.is_finite() && *w >= 0.0) {
                return Err(Error::InvalidParameter {
                    name: "weights",
                    value: weights
                        .iter()
                        .copied()
                        .find(|w| !(w.is_finite() && *w >= 0.0))
                        .unwrap_or(0.0),
                    reason: "must be finite and not negative",
                });
            }
            let p = prepare_right(arm, Target::Wrist, wrist, k, &w, circle);
            let none = JointLimits {
                lower: [f64::NEG_INFINITY; 7],
                upper: [f64::INFINITY; 7],
            };
            let lim = limits.copied().unwrap_or(none);
            let map = p.map();
            let mut sets = map.branch_sets(&lim);
            loop {
                let Some((phi, branch, arc)) = nearest(&p, &map, &sets, &seed, &weights) else {
                    return Err(binding_limit(&map, &circle, &w, km.as_ref(), &lim));
                };
                if let Some(found) = settle(&circle, &w, km.as_ref(), &lim, phi, &arc, Some(branch))
                {
                    break found;
                }
                // A sliver that rounding makes infeasible (at a tangency or
                // the wrist gimbal): the nearest on the other arcs.
                sets[branch] = sets[branch].without(&arc);
            }
        }
    };
    let elbow = if left {
        mirror_vector(&cand.elbow)
    } else {
        cand.elbow
    };
    Ok((q, elbow, phi))
}

/// Joints 1-4 for a wrist point (Eqs 7-8 and the swivel family).
///
/// `Swivel::Lowest` is the paper's "lowest elbow" (minimum potential energy
/// posture); `Swivel::Angle(phi)` turns the elbow about the shoulder-wrist
/// line; `Swivel::LowestFeasible` takes the lowest elbow that keeps
/// joints 1-4 within their limits; `Swivel::Nearest` the posture nearest
/// to a seed. Of the two branches `(t3, t4)` and
/// `(t3 + pi, -t4)` that reach the same elbow, the one within the limits is
/// returned; if both are (or the arm has no limits), the one with `t4 >= 0`.
///
/// Conventions where the paper's formulas break down: a wrist on the shoulder
/// vertical (`r = 0`) takes the forward (+j) plane for the elbow; a straight
/// or folded elbow (`sin t4 = 0`) takes `t3 = 0`; an upper arm lying along
/// `+/-i` takes `t1 = 0`. Each keeps the solution exact; only the free angle
/// is fixed. A wrist within `1e-12` (relative) outside the reachable shell is
/// treated as on its boundary.
///
/// # Errors
/// [`Error::NonFinite`]; [`Error::Unreachable`]; [`Error::Singular`] for a
/// wrist at the shoulder; [`Error::JointLimit`] when no branch (or, for
/// `LowestFeasible` and `Nearest`, no swivel) is within the limits;
/// [`Error::InvalidParameter`] for a negative margin or weight.
///
/// # Example
/// ```
/// use melarm_core::{Arm, Side, Swivel, Vec3, ik_wrist};
/// let arm = Arm::melarm(Side::Right);
/// let sol = ik_wrist(&arm, &Vec3::new(0.1, 0.6, -0.9), Swivel::Lowest).unwrap();
/// assert!((sol.elbow.norm() - 0.630).abs() < 1e-12);
/// ```
pub fn ik_wrist(arm: &Arm, wrist: &Vec3, swivel: Swivel) -> Result<WristSolution> {
    if let Some(srs) = arm.chain() {
        return crate::chain_ik::ik_wrist(arm, srs, wrist, swivel);
    }
    // The same code built for each SIMD level (see crate::simd), at most
    // AVX2 for one posture (SimdLevel::single); every level gives the same
    // bits.
    dispatch!(SimdLevel::single(), _N => ik_wrist_impl(arm, wrist, swivel))
}

#[inline(always)]
fn ik_wrist_impl(arm: &Arm, wrist: &Vec3, swivel: Swivel) -> Result<WristSolution> {
    let (q, elbow, swivel) = solve(arm, wrist, None, swivel)?;
    Ok(WristSolution {
        angles: Vec4::new(q[0], q[1], q[2], q[3]),
        elbow,
        swivel,
    })
}

/// The paper's lowest elbow (Eqs 7-8): `ik_wrist(arm, wrist, Swivel::Lowest)`.
///
/// # Errors
/// As [`ik_wrist`].
pub fn lowest_elbow(arm: &Arm, wrist: &Vec3) -> Result<WristSolution> {
    ik_wrist(arm, wrist, Swivel::Lowest)
}

/// Full seven-joint IK: the position of the prehension point (or of the
/// wrist, with [`Target::Wrist`]) and the hand rotation `K` (columns: the
/// hand's x, y, z axes) in the arm's shoulder frame.
///
/// The wrist is `P_h + l3 k3` (the hand lies along its own `-z`); joints 1-4
/// follow [`ik_wrist`] and joints 5-7 [`hand_angles`]. Branch and swivel
/// rules are as for [`ik_wrist`], with all seven joints checked against the
/// limits (the two branches differ in t5 by pi).
///
/// # Errors
/// As [`ik_wrist`], plus [`Error::NotARotation`] for a `rotation` that is
/// not a proper rotation within [`ROTATION_TOLERANCE`].
///
/// # Example
/// ```
/// use melarm_core::{Arm, Mat3, Side, Swivel, Target, Vec3, fk, ik};
/// let arm = Arm::melarm(Side::Right).without_limits();
/// let k = Mat3::identity(); // hand hanging straight down
/// let p = Vec3::new(0.2, 0.5, -1.2);
/// let sol = ik(&arm, Target::Hand, &p, &k, Swivel::Lowest).unwrap();
/// let pose = fk(&arm, &sol.q).unwrap();
/// assert!((pose.hand - p).norm() < 1e-12);
/// ```
pub fn ik(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: &Mat3,
    swivel: Swivel,
) -> Result<IkSolution> {
    if let Some(srs) = arm.chain() {
        return crate::chain_ik::ik(arm, srs, target, position, rotation, swivel);
    }
    // The same code built for each SIMD level (see crate::simd), at most
    // AVX2 for one posture (SimdLevel::single); every level gives the same
    // bits.
    dispatch!(SimdLevel::single(), _N => ik_impl(arm, target, position, rotation, swivel))
}

#[inline(always)]
fn ik_impl(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: &Mat3,
    swivel: Swivel,
) -> Result<IkSolution> {
    finite3(position, "position")?;
    check_rotation(rotation, ROTATION_TOLERANCE)?;
    let wrist = match target {
        Target::Hand => position + rotation.column(2) * arm.lengths()[2],
        Target::Wrist => *position,
    };
    let (q, elbow, swivel) = solve(arm, &wrist, Some(rotation), swivel)?;
    Ok(IkSolution {
        q: Joints::from(q),
        elbow,
        wrist,
        swivel,
    })
}
