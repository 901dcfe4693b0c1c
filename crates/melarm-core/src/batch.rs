//! Batch forms: many inputs to many outputs in caller-provided slices, no
//! allocation.
//!
//! Two shapes:
//! - `*_batch`: one `Result` per item; a length mismatch is the only error
//!   of the call itself.
//! - `*_into` (flat): plain `[f64; 7]` rows in and out, as numpy lays them
//!   out; a failing item's row is filled with NaN and the call returns the
//!   first failure as a [`BatchError`] after filling every row. This maps
//!   onto both "raise on the first bad item" and "NaN for bad items"
//!   without a per-item status array.
//! - [`fk_into_soa`] (structure of arrays): FK's flat form with the rows
//!   transposed, quantity `k` of item `i` at `out[k * n + i]` (or in
//!   column `k` of a caller's columns, [`fk_into_columns`]); the kernel
//!   stores each result vector whole, and a caller that wants each
//!   quantity of every posture contiguous (numpy's `(36, n)`, a GPU
//!   upload) needs no transposition. The same bits, NaN fill and errors
//!   as [`fk_into`].
//!
//! In SIMD lanes: the flat forms of FK, the gravity and external torques,
//! the Jacobian and the force estimate (and the `*_batch` forms of all five),
//! and full IK ([`ik_into`] and [`ik_batch`]) with [`Swivel::Lowest`],
//! [`Swivel::Angle`] and [`Swivel::LowestFeasible`] (its lowest elbow, where
//! that keeps the margin). [`crate::simd::SimdLevel::current`] picks AVX-512
//! (8 a vector), AVX2 (4) or the portable build (4, in pairs of SSE2
//! vectors) at run time, and each `*_at` form takes the level explicitly.
//! The kernels are the single calls' own code instantiated on vectors (see
//! [`crate::simd`]), so every level gives the single calls' results bit for
//! bit. A group holding an angle outside the fast sine/cosine range (or a
//! NaN), and any item whose outputs come out non-finite or that the single
//! call would refuse or treat specially (a target out of reach, a singular
//! Jacobian, no branch within the limits, a residual whose squares
//! overflow), goes through the single call instead, which gives its exact
//! result or error. Item by item: [`ik_wrist_batch`], [`ik_path`], IK with
//! [`Swivel::Nearest`], and every batch of an arm built from a chain.

use crate::ik::{IkSolution, Swivel, Target, WristSolution};
use crate::kinematics::{Links, Pose, Trig, V3};
use crate::math::{FAST_REDUCTION_LIMIT, sin_cos_lanes};
use crate::simd::{Lanes, Real, SimdLevel, dispatch};
use crate::statics::{
    ForceEstimate, external_right, force_parts, force_solvable, gravity_right, jacobian_columns,
    jacobian_rows_right,
};
use crate::{Arm, Error, Jacobian, Joints, Mat3, Result, Side, Vec3};

/// The first failing item of a flat (`*_into`) batch call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchError {
    /// Index of the item. For [`Error::LengthMismatch`] it is the first
    /// index that one of the slices lacks (and nothing was written).
    pub index: usize,
    /// What went wrong with it.
    pub error: Error,
}

impl core::fmt::Display for BatchError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "item {}: {}", self.index, self.error)
    }
}

impl core::error::Error for BatchError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        Some(&self.error)
    }
}

#[inline]
fn flat_len(expected: usize, actual: usize) -> core::result::Result<(), BatchError> {
    same_len("out", expected, actual).map_err(|error| BatchError {
        index: expected.min(actual),
        error,
    })
}

/// Runs a kernel over `n` postures, `N` at a time, in structure-of-arrays
/// form: `get(i)` gives item `i`'s seven angles and `E` further inputs,
/// `kernel` computes the `W` outputs of `N` items from their sines and
/// cosines (one [`Lanes`] value per quantity), and `put(i, r)` receives
/// the items in index order. A group with an angle outside the fast kernel's
/// range (including NaN and infinities) goes item by item through
/// `single(i)`, as does any item whose outputs are not all finite and the
/// `n % N` items at the end; `single` is the single call, which gives the
/// exact result or error.
// Index loops on purpose: the lane index addresses the structure-of-arrays
// buffers, which is the layout the vectoriser needs.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn run_kernel<const N: usize, const E: usize, const W: usize>(
    vector: bool,
    n: usize,
    get: &impl Fn(usize) -> ([f64; 7], [f64; E]),
    kernel: &impl Fn(&Trig<Lanes<N>>, &[Lanes<N>; E]) -> [Lanes<N>; W],
    single: &impl Fn(usize) -> Result<[f64; W]>,
    put: &mut impl FnMut(usize, Result<[f64; W]>),
) {
    // The kernels are MELARM's chain; an arm built from a chain goes item
    // by item through the single calls.
    let groups = if vector { n / N } else { 0 };
    for g in 0..groups {
        let base = g * N;
        // x[j].0[l]: joint j of posture base + l.
        let mut x = [Lanes([0.0; N]); 7];
        let mut e = [Lanes([0.0; N]); E];
        let mut fast = true;
        for l in 0..N {
            let (q, extra) = get(base + l);
            for j in 0..7 {
                x[j].0[l] = q[j];
                fast &= q[j].abs() < FAST_REDUCTION_LIMIT;
            }
            for k in 0..E {
                e[k].0[l] = extra[k];
            }
        }
        if !fast {
            for l in 0..N {
                put(base + l, single(base + l));
            }
            continue;
        }
        let mut t = Trig {
            s: [Lanes([0.0; N]); 7],
            c: [Lanes([0.0; N]); 7],
        };
        for j in 0..7 {
            (t.s[j], t.c[j]) = sin_cos_lanes(x[j]);
        }
        let y = kernel(&t, &e);
        for l in 0..N {
            let row: [f64; W] = core::array::from_fn(|k| y[k].0[l]);
            if row.iter().fold(true, |a, v| a & v.is_finite()) {
                put(base + l, Ok(row));
            } else {
                put(base + l, single(base + l));
            }
        }
    }
    for i in groups * N..n {
        put(i, single(i));
    }
}

/// The kernel of [`fk_into`]: the pose rows of `N` postures.
#[inline(always)]
fn fk_kernel<const N: usize>(
    arm: &Arm,
) -> impl Fn(&Trig<Lanes<N>>, &[Lanes<N>; 0]) -> [Lanes<N>; POSE_ROW] + '_ {
    #[inline(always)]
    move |t, _| {
        let l = Links::new(t);
        let l = match arm.side() {
            Side::Right => l,
            Side::Left => l.mirrored(),
        };
        l.pose_row(&arm.lengths())
    }
}

/// The kernel of [`gravity_torques_into`].
#[inline(always)]
fn gravity_kernel<const N: usize>(
    arm: &Arm,
) -> impl Fn(&Trig<Lanes<N>>, &[Lanes<N>; 0]) -> [Lanes<N>; 7] + '_ {
    #[inline(always)]
    move |t, _| gravity_right(arm, &Links::new(t))
}

/// The kernel of [`jacobian_into`] (row-major, the left arm's x row negated
/// as [`crate::jacobian`] does).
#[inline(always)]
fn jacobian_kernel<const N: usize>(
    arm: &Arm,
) -> impl Fn(&Trig<Lanes<N>>, &[Lanes<N>; 0]) -> [Lanes<N>; 21] + '_ {
    #[inline(always)]
    move |t, _| {
        let mut j = jacobian_rows_right(&arm.lengths(), &Links::new(t));
        if arm.side() == Side::Left {
            for v in &mut j[..7] {
                *v = -*v;
            }
        }
        j
    }
}

/// The kernel of [`external_torques_into`]: the force arrives in the three
/// extra inputs (mirrored for the left arm as [`crate::external_torques`]
/// does).
#[inline(always)]
fn external_kernel<const N: usize>(
    arm: &Arm,
) -> impl Fn(&Trig<Lanes<N>>, &[Lanes<N>; 3]) -> [Lanes<N>; 7] + '_ {
    #[inline(always)]
    move |t, f| {
        let f = V3::new(f[0], f[1], f[2]);
        let f = match arm.side() {
            Side::Right => f,
            Side::Left => V3::new(-f.x, f.y, f.z),
        };
        external_right(&arm.lengths(), &Links::new(t), &f)
    }
}

/// The rows of a single call's pose.
#[inline(always)]
fn fk_single(arm: &Arm, q: &[f64; 7]) -> Result<[f64; POSE_ROW]> {
    crate::fk(arm, &Joints::from(*q)).map(|p| pose_row(&p))
}

/// Writes `r` into `row`, or NaN and the first error into `first`.
#[inline(always)]
fn put_row<const W: usize>(
    first: &mut Option<BatchError>,
    i: usize,
    row: &mut [f64; W],
    r: Result<[f64; W]>,
) {
    match r {
        Ok(v) => *row = v,
        Err(error) => {
            *row = [f64::NAN; W];
            if first.is_none() {
                *first = Some(BatchError { index: i, error });
            }
        }
    }
}

/// Row-major `3 x 7` Jacobian of one posture (left arm mirrored), the
/// numbers of [`crate::jacobian`]: the single call of the Jacobian batches.
#[inline(always)]
fn jacobian_rows(arm: &Arm, q: &Joints) -> Result<[f64; 21]> {
    if arm.is_chain() {
        let j = crate::jacobian(arm, q)?;
        return Ok(core::array::from_fn(|k| j[(k / 7, k % 7)]));
    }
    let mut j = jacobian_rows_right(&arm.lengths(), &Links::new(&Trig::checked(q)?));
    if arm.side() == Side::Left {
        for v in &mut j[..7] {
            *v = -*v;
        }
    }
    Ok(j)
}

/// [`crate::gravity_torques`] over flat rows: `out[i]` gets the torques of
/// posture `q[i]` (N m), bit-for-bit the single call's, or NaN if that call
/// fails. Several postures a SIMD vector, at
/// [`SimdLevel::current`] (see the module docs).
///
/// # Errors
/// The first failing item (only [`Error::NonFinite`] for a NaN or infinite
/// angle) after every row is written; [`Error::LengthMismatch`] (nothing
/// written) if `out.len() != q.len()`.
///
/// # Example
/// ```
/// use melarm_core::{Arm, Side, batch::gravity_torques_into};
/// let arm = Arm::melarm(Side::Right);
/// let q = [[0.0; 7], [0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1], [f64::NAN; 7]];
/// let mut out = [[0.0; 7]; 3];
/// let err = gravity_torques_into(&arm, &q, &mut out).unwrap_err();
/// assert_eq!(err.index, 2);
/// assert!(out[2][0].is_nan() && out[1][1] != 0.0);
/// ```
pub fn gravity_torques_into(
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [[f64; 7]],
) -> core::result::Result<(), BatchError> {
    gravity_torques_into_at(SimdLevel::current(), arm, q, out)
}

/// [`gravity_torques_into`] at a given SIMD level (for tests and
/// comparisons; a level the CPU lacks runs the portable code). Every level
/// gives the same bits.
///
/// # Errors
/// As [`gravity_torques_into`].
pub fn gravity_torques_into_at(
    level: SimdLevel,
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [[f64; 7]],
) -> core::result::Result<(), BatchError> {
    flat_len(q.len(), out.len())?;
    let mut first = None;
    let get = |i: usize| (q[i], []);
    let single = |i: usize| crate::gravity_torques(arm, &Joints::from(q[i])).map(Into::into);
    let mut put = |i: usize, r| put_row(&mut first, i, &mut out[i], r);
    dispatch!(level, N => run_kernel::<N, 0, 7>(!arm.is_chain(), q.len(), &get, &gravity_kernel::<N>(arm), &single, &mut put));
    first.map_or(Ok(()), Err)
}

/// [`crate::jacobian`] over flat rows: `out[i]` gets the `3 x 7` Jacobian
/// of posture `q[i]` in row-major order (`out[i][7 * r + c]` is row `r`,
/// column `c`, as numpy lays out a `(3, 7)` array), bit-for-bit the single
/// call's, or NaN if that call fails. Several postures a SIMD vector.
///
/// # Errors
/// As [`gravity_torques_into`].
pub fn jacobian_into(
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [[f64; 21]],
) -> core::result::Result<(), BatchError> {
    jacobian_into_at(SimdLevel::current(), arm, q, out)
}

/// [`jacobian_into`] at a given SIMD level.
///
/// # Errors
/// As [`gravity_torques_into`].
pub fn jacobian_into_at(
    level: SimdLevel,
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [[f64; 21]],
) -> core::result::Result<(), BatchError> {
    flat_len(q.len(), out.len())?;
    let mut first = None;
    let get = |i: usize| (q[i], []);
    let single = |i: usize| jacobian_rows(arm, &Joints::from(q[i]));
    let mut put = |i: usize, r| put_row(&mut first, i, &mut out[i], r);
    dispatch!(level, N => run_kernel::<N, 0, 21>(!arm.is_chain(), q.len(), &get, &jacobian_kernel::<N>(arm), &single, &mut put));
    first.map_or(Ok(()), Err)
}

/// Width of a [`fk_into`] row: elbow, wrist and hand points (3 each), then
/// `C_e`, `C_w` and `C_h` (9 each, row-major).
pub const POSE_ROW: usize = 36;

/// [`crate::fk`] over flat rows: `out[i]` gets posture `q[i]`'s
/// [`Pose`] as `[elbow(3), wrist(3), hand(3), C_e(9), C_w(9), C_h(9)]`,
/// each rotation row-major (`C[3 * r + c]`), bit-for-bit the single call's,
/// or NaN if that call fails. Several postures a SIMD vector.
///
/// # Errors
/// As [`gravity_torques_into`].
pub fn fk_into(
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [[f64; POSE_ROW]],
) -> core::result::Result<(), BatchError> {
    fk_into_at(SimdLevel::current(), arm, q, out)
}

/// [`fk_into`] at a given SIMD level.
///
/// # Errors
/// As [`gravity_torques_into`].
pub fn fk_into_at(
    level: SimdLevel,
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [[f64; POSE_ROW]],
) -> core::result::Result<(), BatchError> {
    flat_len(q.len(), out.len())?;
    let mut first = None;
    let get = |i: usize| (q[i], []);
    let single = |i: usize| fk_single(arm, &q[i]);
    let mut put = |i: usize, r| put_row(&mut first, i, &mut out[i], r);
    dispatch!(level, N => run_kernel::<N, 0, POSE_ROW>(!arm.is_chain(), q.len(), &get, &fk_kernel::<N>(arm), &single, &mut put));
    first.map_or(Ok(()), Err)
}

// FK into structure-of-arrays form (one column per quantity).
mod soa;
pub use soa::{fk_into_columns, fk_into_columns_at, fk_into_soa, fk_into_soa_at};

/// The [`POSE_ROW`] numbers of a pose.
#[inline(always)]
fn pose_row(p: &Pose) -> [f64; POSE_ROW] {
    let mut r = [0.0; POSE_ROW];
    r[0..3].copy_from_slice(p.elbow.as_slice());
    r[3..6].copy_from_slice(p.wrist.as_slice());
    r[6..9].copy_from_slice(p.hand.as_slice());
    for (k, m) in [&p.elbow_rotation, &p.wrist_rotation, &p.hand_rotation]
        .into_iter()
        .enumerate()
    {
        for i in 0..3 {
            for j in 0..3 {
                r[9 + 9 * k + 3 * i + j] = m[(i, j)];
            }
        }
    }
    r
}

/// [`crate::external_torques`] over flat rows: `out[i]` gets the torques of
/// force `force[i]` (N, shoulder frame) at the hand of posture `q[i]`,
/// bit-for-bit the single call's, or NaN if that call fails. Several
/// postures a SIMD vector.
///
/// # Errors
/// As [`gravity_torques_into`] (each item's error as
/// [`crate::external_torques`]); [`Error::LengthMismatch`] also if
/// `force.len() != q.len()`.
pub fn external_torques_into(
    arm: &Arm,
    q: &[[f64; 7]],
    force: &[[f64; 3]],
    out: &mut [[f64; 7]],
) -> core::result::Result<(), BatchError> {
    external_torques_into_at(SimdLevel::current(), arm, q, force, out)
}

/// [`external_torques_into`] at a given SIMD level.
///
/// # Errors
/// As [`external_torques_into`].
pub fn external_torques_into_at(
    level: SimdLevel,
    arm: &Arm,
    q: &[[f64; 7]],
    force: &[[f64; 3]],
    out: &mut [[f64; 7]],
) -> core::result::Result<(), BatchError> {
    same_len("force", q.len(), force.len()).map_err(|error| BatchError {
        index: q.len().min(force.len()),
        error,
    })?;
    flat_len(q.len(), out.len())?;
    let mut first = None;
    let get = |i: usize| (q[i], force[i]);
    let single = |i: usize| {
        crate::external_torques(arm, &Joints::from(q[i]), &Vec3::from(force[i])).map(Into::into)
    };
    let mut put = |i: usize, r| put_row(&mut first, i, &mut out[i], r);
    dispatch!(level, N => run_kernel::<N, 3, 7>(!arm.is_chain(), q.len(), &get, &external_kernel::<N>(arm), &single, &mut put));
    first.map_or(Ok(()), Err)
}

/// [`crate::ik`] over flat rows: `out[i]` gets the joints that put the
/// `target` point at `positions[i]` with hand rotation `rotations[i]`
/// (row-major, `R[3 * r + c]`), bit-for-bit the single call's, or NaN if
/// that call fails.
///
/// # Errors
/// As [`gravity_torques_into`] (each item's error as [`crate::ik`]);
/// [`Error::LengthMismatch`] also if `rotations.len() != positions.len()`.
pub fn ik_into(
    arm: &Arm,
    target: Target,
    positions: &[[f64; 3]],
    rotations: &[[f64; 9]],
    swivel: Swivel,
    out: &mut [[f64; 7]],
) -> core::result::Result<(), BatchError> {
    ik_into_at(
        SimdLevel::current(),
        arm,
        target,
        positions,
        rotations,
        swivel,
        out,
    )
}

/// [`ik_into`] at a given SIMD level.
///
/// [`Swivel::Lowest`], [`Swivel::Angle`] and [`Swivel::LowestFeasible`]
/// run several targets a SIMD vector: the elbow circle, the arm angles, the
/// hand angles and all seven `atan2` in lanes, then the branch rule per item
/// (for the lowest feasible elbow: the lowest elbow, if it keeps the
/// margin). At a fixed swivel an item with no branch within the limits
/// gets the single call's [`Error::JointLimit`] from the same two branches.
/// Any item the vector code does not settle exactly (a non-finite input, a
/// matrix that is not a rotation, a target out of reach or at the
/// shoulder, a lowest elbow that breaks the margin, a non-finite result) is
/// solved by the single call, which gives its exact result or error. The
/// other swivel rules go item by item.
///
/// # Errors
/// As [`ik_into`].
pub fn ik_into_at(
    level: SimdLevel,
    arm: &Arm,
    target: Target,
    positions: &[[f64; 3]],
    rotations: &[[f64; 9]],
    swivel: Swivel,
    out: &mut [[f64; 7]],
) -> core::result::Result<(), BatchError> {
    same_len("rotations", positions.len(), rotations.len()).map_err(|error| BatchError {
        index: positions.len().min(rotations.len()),
        error,
    })?;
    flat_len(positions.len(), out.len())?;
    let mut first = None;
    let single = |i: usize| {
        let rot = Mat3::from_row_slice(&rotations[i]);
        crate::ik(arm, target, &Vec3::from(positions[i]), &rot, swivel)
    };
    let mut put = |i: usize, r: Result<IkSolution>| {
        put_row(&mut first, i, &mut out[i], r.map(|s| s.q.into()))
    };
    match ik_plan(arm, swivel) {
        Some((phi, limits, settles)) => {
            let n = positions.len();
            let rule = (limits.as_ref(), settles);
            let get = |i: usize| (positions[i], rotations[i]);
            dispatch!(level, N => ik_lanes::<N>(arm, target, phi, rule, n, &get, &single, &mut put));
        }
        None => {
            for i in 0..positions.len() {
                put(i, single(i));
            }
        }
    }
    first.map_or(Ok(()), Err)
}

/// The swivel angle the IK lanes solve at, and the limits the branch rule
/// applies there, for the swivel rules the lanes settle: the lowest elbow,
/// a given (valid) angle, and the lowest feasible elbow, which is the lowest
/// one whenever that keeps the margin (the single solver's first step; the
/// other items fall back to it). The flag says whether the branch rule's
/// failure is the single call's error too (at a fixed swivel it is: the
/// single solver reports the violated limit of these same two branches;
/// the lowest feasible elbow searches on). `None`: item by item (the other
/// rules, an invalid angle or margin, an arm built from a chain).
#[inline]
fn ik_plan(arm: &Arm, swivel: Swivel) -> Option<IkPlan> {
    let limits = arm.limits().copied();
    match swivel {
        _ if arm.is_chain() => None,
        Swivel::Lowest => Some((0.0, limits, true)),
        Swivel::Angle(phi) if crate::ik::check_swivel(phi).is_ok() => Some((phi, limits, true)),
        Swivel::LowestFeasible { margin } if margin.is_finite() && margin >= 0.0 => Some((
            0.0,
            limits.map(|l| crate::swivel::shrink(&l, margin)),
            false,
        )),
        _ => None,
    }
}

/// What [`ik_plan`] gives: the swivel, the limits of the branch rule, and
/// whether its failure is final.
type IkPlan = (f64, Option<crate::JointLimits>, bool);

/// The SIMD loop of [`ik_into_at`] and [`ik_batch`] for a fixed swivel
/// `phi`, the branch rule applied with `rule.0` (its failure the item's
/// error if `rule.1`, else the single call's to settle): `get(i)` gives item `i`'s
/// position and row-major rotation, `single(i)` its single call, and
/// `put(i, r)` receives the items in index order.
// Index loops on purpose: the lane index addresses the structure-of-arrays
// buffers.
#[allow(clippy::needless_range_loop, clippy::too_many_arguments)]
#[inline(always)]
fn ik_lanes<const N: usize>(
    arm: &Arm,
    target: Target,
    phi: f64,
    rule: (Option<&crate::JointLimits>, bool),
    n: usize,
    get: &impl Fn(usize) -> ([f64; 3], [f64; 9]),
    single: &impl Fn(usize) -> Result<IkSolution>,
    put: &mut impl FnMut(usize, Result<IkSolution>),
) {
    let groups = n / N;
    for g in 0..groups {
        let base = g * N;
        let mut p = [Lanes([0.0; N]); 3];
        let mut k = [[Lanes([0.0; N]); 3]; 3];
        for l in 0..N {
            let (pos, rot) = get(base + l);
            for i in 0..3 {
                p[i].0[l] = pos[i];
                for j in 0..3 {
                    k[i][j].0[l] = rot[3 * i + j];
                }
            }
        }
        let lanes = ik_kernel(arm, target, phi, &p, &k);
        for l in 0..N {
            let i = base + l;
            if !lanes.ok[l] {
                put(i, single(i));
                continue;
            }
            let qa: [f64; 7] = core::array::from_fn(|j| lanes.q[0][j].0[l]);
            let qb: [f64; 7] = core::array::from_fn(|j| lanes.q[1][j].0[l]);
            let e = &lanes.elbow;
            let elbow = Vec3::new(e.x.0[l], e.y.0[l], e.z.0[l]);
            let w = &lanes.wrist;
            let wrist = Vec3::new(w[0].0[l], w[1].0[l], w[2].0[l]);
            let points_finite = elbow.iter().chain(wrist.iter()).all(|x| x.is_finite());
            let finite = points_finite & qa.iter().chain(&qb).all(|x| x.is_finite());
            match crate::ik::select_branch(qa, qb, 7, rule.0) {
                Err((e, _)) if finite && rule.1 => put(i, Err(e)),
                Ok(v) if finite => put(
                    i,
                    Ok(IkSolution {
                        q: Joints::from(v),
                        elbow,
                        wrist,
                        swivel: phi,
                    }),
                ),
                _ => put(i, single(i)),
            }
        }
    }
    for i in groups * N..n {
        put(i, single(i));
    }
}

/// What [`ik_kernel`] computes for `N` targets.
struct IkLanes<const N: usize> {
    /// Both elbow branches' angles.
    q: [[Lanes<N>; 7]; 2],
    /// The elbow point, in the arm's own frame (mirrored back for the left
    /// arm), as [`crate::ik`] reports it.
    elbow: V3<Lanes<N>>,
    /// The wrist point, in the arm's own frame, as [`crate::ik`] reports it.
    wrist: [Lanes<N>; 3],
    /// Per lane, whether the vector code settles it.
    ok: [bool; N],
}

/// The vector part of full IK at swivel `phi` for `N` targets: both elbow
/// branches' angles, the elbow and wrist points, and per lane whether the
/// vector code settles it (the checks of [`crate::ik`] before any geometry:
/// finite inputs, a proper rotation, a reachable wrist away from the
/// shoulder). The same generic steps as the single solver, so the same
/// bits.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn ik_kernel<const N: usize>(
    arm: &Arm,
    target: Target,
    phi: f64,
    p: &[Lanes<N>; 3],
    k: &[[Lanes<N>; 3]; 3],
) -> IkLanes<N> {
    use crate::ik::{DEGENERATE, REACH_TOL, arm_sin_cos, circle_parts, hand_args};
    use crate::kinematics::upper_frames;
    type L<const N: usize> = Lanes<N>;
    let lengths = arm.lengths();
    let [l1, l2, l3] = lengths;
    // The checks, lane by lane, as crate::ik and check_rotation make them.
    let mut ok = [true; N];
    for l in 0..N {
        let mut finite = true;
        for i in 0..3 {
            finite &= p[i].0[l].is_finite();
            for j in 0..3 {
                finite &= k[i][j].0[l].is_finite();
            }
        }
        let c = |j: usize| [k[0][j].0[l], k[1][j].0[l], k[2][j].0[l]];
        let (orth, det) = crate::math::rotation_errors(&[c(0), c(1), c(2)]);
        let tol = crate::ROTATION_TOLERANCE;
        ok[l] = finite & (orth <= tol) & ((det - 1.0).abs() <= tol);
    }
    // The wrist (Target::Hand: P_h + l3 k3), mirrored for the left arm.
    let wrist = match target {
        Target::Hand => [
            p[0] + k[0][2] * L::<N>::splat(l3),
            p[1] + k[1][2] * L::<N>::splat(l3),
            p[2] + k[2][2] * L::<N>::splat(l3),
        ],
        Target::Wrist => *p,
    };
    let mut w = wrist;
    let mut km = *k;
    if arm.side() == Side::Left {
        w[0] = -w[0];
        km[0][1] = -km[0][1];
        km[0][2] = -km[0][2];
        km[1][0] = -km[1][0];
        km[2][0] = -km[2][0];
    }
    let w = V3::new(w[0], w[1], w[2]);
    let r2 = w.x * w.x + w.y * w.y;
    let big_r2 = r2 + w.z * w.z;
    let big_r = big_r2.sqrt();
    let (min, max) = ((l1 - l2).abs(), l1 + l2);
    for l in 0..N {
        let b = big_r.0[l];
        // right_circle's refusals, negated (b is finite here, so no NaN).
        ok[l] &= b.is_finite()
            & (b <= max * (1.0 + REACH_TOL))
            & (b >= min - max * REACH_TOL)
            & (b > max * DEGENERATE);
    }
    let [center, _, lowest, binormal, radius] = circle_parts(&lengths, &w, r2, big_r2, big_r);
    let radius = radius.x;
    let elbow = if phi == 0.0 {
        V3::new(
            center.x + lowest.x * radius,
            center.y + lowest.y * radius,
            center.z + lowest.z * radius,
        )
    } else {
        let (s, c) = crate::math::sin_cos(phi);
        let (s, c) = (L::<N>::splat(s), L::<N>::splat(c));
        V3::new(
            center.x + (lowest.x * c + binormal.x * s) * radius,
            center.y + (lowest.y * c + binormal.y * s) * radius,
            center.z + (lowest.z * c + binormal.z * s) * radius,
        )
    };
    let (s, c) = arm_sin_cos(&elbow, &w);
    let [e0, _, _, w1, w2] = upper_frames(s, c);
    let (hy, hx) = hand_args(&[e0, w1, w2], &km);
    let y = [s[0], s[1], s[2], s[3], hy[0], hy[1], hy[2]];
    let x = [c[0], c[1], c[2], c[3], hx[0], hx[1], hx[2]];
    let qa: [L<N>; 7] = core::array::from_fn(|j| y[j].atan2(x[j]));
    let mut qb = qa;
    let pi = L::<N>::splat(core::f64::consts::PI);
    qb[2] = (qa[2] + pi).wrap_angle();
    qb[3] = -qa[3];
    qb[4] = (qa[4] + pi).wrap_angle();
    // The elbow back in the arm's frame, as the single solver mirrors it.
    let elbow = match arm.side() {
        Side::Right => elbow,
        Side::Left => V3::new(-elbow.x, elbow.y, elbow.z),
    };
    IkLanes {
        q: [qa, qb],
        elbow,
        wrist,
        ok,
    }
}

#[inline]
fn same_len(what: &'static str, expected: usize, actual: usize) -> Result<()> {
    if expected == actual {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            what,
            expected,
            actual,
        })
    }
}

/// [`crate::fk`] over a slice, several postures a SIMD vector (bit-for-bit
/// the single calls' results).
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn fk_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Pose>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    let get = |i: usize| (q[i].into(), []);
    let single = |i: usize| fk_single(arm, &q[i].into());
    let mut put = |i: usize, r: Result<[f64; POSE_ROW]>| out[i] = r.map(|r| row_pose(&r));
    dispatch!(SimdLevel::current(), N => run_kernel::<N, 0, POSE_ROW>(!arm.is_chain(), q.len(), &get, &fk_kernel::<N>(arm), &single, &mut put));
    Ok(())
}

/// The pose rows of `N` postures in one pass of `N` lanes, as columns:
/// entry `k` of [`fk_into`]'s row ([`POSE_ROW`]) of posture `l` is
/// `y[k].0[l]`. [`fk_into`]'s kernel, so each holds [`crate::fk`]'s bits.
/// `None` if an angle is outside the fast sine kernel's range (or not
/// finite).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(crate) fn fk_lanes<const N: usize>(
    arm: &Arm,
    q: &[[f64; 7]; N],
) -> Option<[Lanes<N>; POSE_ROW]> {
    let mut t = Trig {
        s: [Lanes([0.0; N]); 7],
        c: [Lanes([0.0; N]); 7],
    };
    let mut fast = true;
    for j in 0..7 {
        let mut x = Lanes([0.0; N]);
        for l in 0..N {
            x.0[l] = q[l][j];
            fast &= q[l][j].abs() < FAST_REDUCTION_LIMIT;
        }
        (t.s[j], t.c[j]) = sin_cos_lanes(x);
    }
    fast.then(|| fk_kernel::<N>(arm)(&t, &[]))
}

/// The pose of a [`POSE_ROW`] row.
#[inline(always)]
fn row_pose(r: &[f64; POSE_ROW]) -> Pose {
    let v = |k: usize| Vec3::new(r[k], r[k + 1], r[k + 2]);
    let m = |k: usize| Mat3::from_row_slice(&r[k..k + 9]);
    Pose {
        elbow: v(0),
        wrist: v(3),
        hand: v(6),
        elbow_rotation: m(9),
        wrist_rotation: m(18),
        hand_rotation: m(27),
    }
}

/// [`crate::ik_wrist`] over a slice.
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != wrists.len()`.
pub fn ik_wrist_batch(
    arm: &Arm,
    wrists: &[Vec3],
    swivel: Swivel,
    out: &mut [Result<WristSolution>],
) -> Result<()> {
    same_len("out", wrists.len(), out.len())?;
    for (o, w) in out.iter_mut().zip(wrists) {
        *o = crate::ik_wrist(arm, w, swivel);
    }
    Ok(())
}

/// [`crate::ik`] over slices of positions and rotations: `out[i]` gets the
/// single call's solution (or error) for `positions[i]` and `rotations[i]`,
/// bit for bit.
///
/// [`Swivel::Lowest`], [`Swivel::Angle`] and [`Swivel::LowestFeasible`]
/// run several targets a SIMD vector, at [`SimdLevel::current`], as in
/// [`ik_into_at`] (the whole [`IkSolution`]: joints, elbow, wrist and
/// swivel); any item the lanes do not settle exactly is solved by the
/// single call. The other swivel rules, and an arm built from a chain, go
/// item by item.
///
/// # Errors
/// [`Error::LengthMismatch`] if the three slices differ in length.
pub fn ik_batch(
    arm: &Arm,
    target: Target,
    positions: &[Vec3],
    rotations: &[Mat3],
    swivel: Swivel,
    out: &mut [Result<IkSolution>],
) -> Result<()> {
    same_len("rotations", positions.len(), rotations.len())?;
    same_len("out", positions.len(), out.len())?;
    let single = |i: usize| crate::ik(arm, target, &positions[i], &rotations[i], swivel);
    let mut put = |i: usize, r: Result<IkSolution>| out[i] = r;
    match ik_plan(arm, swivel) {
        Some((phi, limits, settles)) => {
            let n = positions.len();
            let rule = (limits.as_ref(), settles);
            let get = |i: usize| {
                let r = &rotations[i];
                let rows: [f64; 9] = core::array::from_fn(|k| r[(k / 3, k % 3)]);
                (positions[i].into(), rows)
            };
            dispatch!(SimdLevel::current(), N => ik_lanes::<N>(arm, target, phi, rule, n, &get, &single, &mut put));
        }
        None => {
            for i in 0..positions.len() {
                put(i, single(i));
            }
        }
    }
    Ok(())
}

/// One point of [`ik_path`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathPoint {
    /// The posture, radians.
    pub q: Joints,
    /// Its swivel angle, radians.
    pub swivel: f64,
    /// Its elbow branch: 0 for `t4 >= 0` (as the solver computes it at
    /// swivel 0), 1 for the flip `(t3 + pi, -t4, t5 + pi)`; for an arm built
    /// from a chain, 1 where its own `q4` is negative.
    pub branch: u8,
    /// A jump could not be avoided here: the feasible set the path was on
    /// ended or split (or the path passed a singular posture), so the
    /// posture still changes by more than [`PATH_STEP`] over
    /// `1 / 2^PATH_DEPTH` of the pose change; or the previous point failed.
    /// Everywhere else the path is followed continuously.
    pub split: bool,
}

/// IK along a sequence of poses, each item solved with
/// [`Swivel::Nearest`] seeded by the previous item's solution (the first by
/// `seed`), so the arm follows the path without jumps wherever the feasible
/// swivel set allows; [`PathPoint::split`] reports where it does not. A
/// joint step larger than [`PATH_STEP`] is followed through interpolated
/// poses (halving up to [`PATH_DEPTH`] times), so a coarse path still stays
/// on its continuous branch. A failing item leaves the seed as it was.
///
/// # Errors
/// [`Error::LengthMismatch`] if the three slices differ in length; each
/// item's own errors as [`crate::ik`] in `out`.
pub fn ik_path(
    arm: &Arm,
    target: Target,
    positions: &[Vec3],
    rotations: &[Mat3],
    seed: &Joints,
    out: &mut [Result<PathPoint>],
) -> Result<()> {
    same_len("rotations", positions.len(), rotations.len())?;
    same_len("out", positions.len(), out.len())?;
    let mut prev: Option<(Joints, Vec3, Mat3)> = None;
    let mut failed = false;
    for ((o, p), r) in out.iter_mut().zip(positions).zip(rotations) {
        let res = match prev {
            None => crate::ik(arm, target, p, r, Swivel::nearest(*seed)).map(|s| (s, false)),
            Some((q0, p0, r0)) => follow(arm, target, &q0, (&p0, &r0), (p, r), 0),
        };
        *o = res.map(|(sol, jump)| PathPoint {
            q: sol.q,
            swivel: sol.swivel,
            branch: u8::from(sol.q[3] < 0.0),
            split: jump || failed,
        });
        match res {
            Ok((sol, _)) => {
                prev = Some((sol.q, *p, *r));
                failed = false;
            }
            Err(_) => failed = true,
        }
    }
    Ok(())
}

/// Largest joint step (radians) [`ik_path`] takes without subdividing.
pub const PATH_STEP: f64 = 0.05;
/// How many times [`ik_path`] halves a pose change before it calls a step
/// that is still larger than [`PATH_STEP`] a jump.
pub const PATH_DEPTH: u32 = 10;

/// The nearest posture at `to` continued from `q0` at `from`: a step larger
/// than [`PATH_STEP`] is split in two at the interpolated pose (straight
/// line, geodesic rotation) and followed half by half, so the posture
/// follows the continuous branch; a step still larger after [`PATH_DEPTH`]
/// halvings is a jump (`true`).
fn follow(
    arm: &Arm,
    target: Target,
    q0: &Joints,
    from: (&Vec3, &Mat3),
    to: (&Vec3, &Mat3),
    depth: u32,
) -> Result<(IkSolution, bool)> {
    let sol = crate::ik(arm, target, to.0, to.1, Swivel::nearest(*q0))?;
    let step = (0..7).fold(0.0f64, |m, i| {
        m.max(crate::math::wrap_angle(sol.q[i] - q0[i]).abs())
    });
    if step <= PATH_STEP {
        return Ok((sol, false));
    }
    if depth >= PATH_DEPTH {
        return Ok((sol, true));
    }
    let mid_p = (from.0 + to.0) * 0.5;
    let q_a = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(*from.1),
    );
    let q_b = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(*to.1),
    );
    let mid_r = q_a.slerp(&q_b, 0.5).to_rotation_matrix().into_inner();
    // An interpolated pose that fails (outside the reach or the limits)
    // means the path leaves the feasible set between the two poses: a
    // jump, not a failure of this item, whose own solution is `sol`.
    let Ok((half, j1)) = follow(arm, target, q0, from, (&mid_p, &mid_r), depth + 1) else {
        return Ok((sol, true));
    };
    let Ok((end, j2)) = follow(arm, target, &half.q, (&mid_p, &mid_r), to, depth + 1) else {
        return Ok((sol, true));
    };
    Ok((end, j1 || j2))
}

/// [`crate::gravity_torques`] over a slice, several postures a SIMD vector
/// (bit-for-bit the single calls' results).
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn gravity_torques_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Joints>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    let get = |i: usize| (q[i].into(), []);
    let single = |i: usize| crate::gravity_torques(arm, &q[i]).map(Into::into);
    let mut put = |i: usize, r: Result<[f64; 7]>| out[i] = r.map(Joints::from);
    dispatch!(SimdLevel::current(), N => run_kernel::<N, 0, 7>(!arm.is_chain(), q.len(), &get, &gravity_kernel::<N>(arm), &single, &mut put));
    Ok(())
}

/// [`crate::external_torques`] over slices of postures and forces, several
/// postures a SIMD vector (bit-for-bit the single calls' results).
///
/// # Errors
/// [`Error::LengthMismatch`] if the slices differ in length.
pub fn external_torques_batch(
    arm: &Arm,
    q: &[Joints],
    forces: &[Vec3],
    out: &mut [Result<Joints>],
) -> Result<()> {
    same_len("forces", q.len(), forces.len())?;
    same_len("out", q.len(), out.len())?;
    let get = |i: usize| (q[i].into(), forces[i].into());
    let single = |i: usize| crate::external_torques(arm, &q[i], &forces[i]).map(Into::into);
    let mut put = |i: usize, r: Result<[f64; 7]>| out[i] = r.map(Joints::from);
    dispatch!(SimdLevel::current(), N => run_kernel::<N, 3, 7>(!arm.is_chain(), q.len(), &get, &external_kernel::<N>(arm), &single, &mut put));
    Ok(())
}

/// [`crate::jacobian`] over a slice, several postures a SIMD vector
/// (bit-for-bit the single calls' results).
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn jacobian_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Jacobian>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    let get = |i: usize| (q[i].into(), []);
    let single = |i: usize| jacobian_rows(arm, &q[i]);
    let mut put = |i: usize, r: Result<[f64; 21]>| out[i] = r.map(|j| Jacobian::from_row_slice(&j));
    dispatch!(SimdLevel::current(), N => run_kernel::<N, 0, 21>(!arm.is_chain(), q.len(), &get, &jacobian_kernel::<N>(arm), &single, &mut put));
    Ok(())
}

/// The kernel of [`estimate_force_into`]: the measured torques arrive in
/// the seven extra inputs; the row is the force (mirrored for the left arm
/// as [`crate::estimate_force`] does), the condition number and the
/// residual norm. A lane the single call would refuse (non-finite torques, a
/// condition number beyond [`crate::MAX_FORCE_CONDITION`], a singular
/// `J J^T`) gets a NaN condition number, and one whose residual squares
/// overflow an infinite residual, so that [`run_kernel`] hands both to the
/// single call.
#[inline(always)]
fn force_kernel<const N: usize>(
    arm: &Arm,
) -> impl Fn(&Trig<Lanes<N>>, &[Lanes<N>; 7]) -> [Lanes<N>; FORCE_ROW] + '_ {
    #[inline(always)]
    move |t, measured| {
        let l = Links::new(t);
        let g = gravity_right(arm, &l);
        let c = jacobian_columns(&arm.lengths(), &l);
        let p = force_parts(&g, &c, measured);
        let mut condition = p.condition;
        for k in 0..N {
            let finite = measured.iter().fold(true, |a, m| a & m.0[k].is_finite());
            if !(finite && force_solvable(p.condition.0[k], p.det.0[k])) {
                condition.0[k] = f64::NAN;
            }
        }
        let fx = match arm.side() {
            Side::Right => p.f.x,
            Side::Left => -p.f.x,
        };
        [fx, p.f.y, p.f.z, condition, p.rr.sqrt()]
    }
}

/// Width of a [`force_kernel`] row: the force (3), the condition number and
/// the residual norm.
const FORCE_ROW: usize = 5;

/// A [`crate::estimate_force`] call as a [`FORCE_ROW`] row.
#[inline(always)]
fn force_single(arm: &Arm, q: &[f64; 7], measured: &[f64; 7]) -> Result<[f64; FORCE_ROW]> {
    crate::estimate_force(arm, &Joints::from(*q), &Joints::from(*measured))
        .map(|e| [e.force.x, e.force.y, e.force.z, e.condition, e.residual])
}

/// [`crate::estimate_force`] over flat rows: `out[i]` gets the force (N,
/// shoulder frame) on the hand of posture `q[i]` from the torques
/// `measured[i]` (N m), bit-for-bit the single call's, or NaN if that call
/// fails. Several postures a SIMD vector, at [`SimdLevel::current`]: the
/// gravity torques, the Jacobian, the normal equations, the condition
/// number (the closed-form eigenvalues) and the solve all in lanes; an item
/// the single call refuses or whose residual overflows the plain sum of
/// squares goes through the single call (see the module docs).
///
/// # Errors
/// As [`gravity_torques_into`] (each item's error as
/// [`crate::estimate_force`]: [`Error::NonFinite`],
/// [`Error::Singular`], [`Error::InvalidParameter`]);
/// [`Error::LengthMismatch`] also if `measured.len() != q.len()`.
///
/// # Example
/// ```
/// use melarm_core::{Arm, Joints, Side, batch::estimate_force_into};
/// let arm = Arm::melarm(Side::Right);
/// let q = [[0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1], [f64::NAN; 7]];
/// let measured = [[1.0, -2.0, 0.5, 0.3, 0.0, 0.1, 0.0]; 2];
/// let mut out = [[0.0; 3]; 2];
/// let err = estimate_force_into(&arm, &q, &measured, &mut out).unwrap_err();
/// assert_eq!(err.index, 1);
/// let single = melarm_core::estimate_force(&arm, &Joints::from(q[0]), &Joints::from(measured[0]));
/// assert_eq!(out[0], <[f64; 3]>::from(single.unwrap().force));
/// assert!(out[1][0].is_nan());
/// ```
pub fn estimate_force_into(
    arm: &Arm,
    q: &[[f64; 7]],
    measured: &[[f64; 7]],
    out: &mut [[f64; 3]],
) -> core::result::Result<(), BatchError> {
    estimate_force_into_at(SimdLevel::current(), arm, q, measured, out)
}

/// [`estimate_force_into`] at a given SIMD level.
///
/// # Errors
/// As [`estimate_force_into`].
pub fn estimate_force_into_at(
    level: SimdLevel,
    arm: &Arm,
    q: &[[f64; 7]],
    measured: &[[f64; 7]],
    out: &mut [[f64; 3]],
) -> core::result::Result<(), BatchError> {
    same_len("measured", q.len(), measured.len()).map_err(|error| BatchError {
        index: q.len().min(measured.len()),
        error,
    })?;
    flat_len(q.len(), out.len())?;
    let mut first = None;
    let get = |i: usize| (q[i], measured[i]);
    let single = |i: usize| force_single(arm, &q[i], &measured[i]);
    let mut put = |i: usize, r: Result<[f64; FORCE_ROW]>| {
        put_row(&mut first, i, &mut out[i], r.map(|r| [r[0], r[1], r[2]]))
    };
    dispatch!(level, N => run_kernel::<N, 7, FORCE_ROW>(!arm.is_chain(), q.len(), &get, &force_kernel::<N>(arm), &single, &mut put));
    first.map_or(Ok(()), Err)
}

/// [`crate::estimate_force`] over slices of postures and measured torques,
/// several postures a SIMD vector as [`estimate_force_into`] (bit-for-bit
/// the single calls' results and errors, the condition number and the
/// residual included).
///
/// # Errors
/// [`Error::LengthMismatch`] if the slices differ in length.
pub fn estimate_force_batch(
    arm: &Arm,
    q: &[Joints],
    measured: &[Joints],
    out: &mut [Result<ForceEstimate>],
) -> Result<()> {
    same_len("measured", q.len(), measured.len())?;
    same_len("out", q.len(), out.len())?;
    let get = |i: usize| (q[i].into(), measured[i].into());
    let single = |i: usize| force_single(arm, &q[i].into(), &measured[i].into());
    let mut put = |i: usize, r: Result<[f64; FORCE_ROW]>| {
        out[i] = r.map(|r| ForceEstimate {
            force: Vec3::new(r[0], r[1], r[2]),
            condition: r[3],
            residual: r[4],
        })
    };
    dispatch!(SimdLevel::current(), N => run_kernel::<N, 7, FORCE_ROW>(!arm.is_chain(), q.len(), &get, &force_kernel::<N>(arm), &single, &mut put));
    Ok(())
}
