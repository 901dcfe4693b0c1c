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
//!
//! The statics batches run [`LANES`] postures at a time: their 28 angles go
//! through the vectorised sine/cosine kernel in one pass (no padding lane)
//! and the rest of the work is laid out structure-of-arrays so that the
//! compiler can pair postures in SIMD registers. Every item's arithmetic is
//! the same as its single call's, so the results are bit-for-bit equal.

use crate::ik::{IkSolution, Swivel, Target, WristSolution};
use crate::kinematics::{Links, Pose, Trig};
use crate::math::{fast_range, sin_cos_fast_n};
use crate::statics::{ForceEstimate, gravity_right, jacobian_rows_right};
use crate::{Arm, Error, Jacobian, Joints, Mat3, Result, Side, Vec3};

/// How many postures the statics batches process together.
pub const LANES: usize = 4;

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

/// Runs a per-posture function over `n` postures, [`LANES`] at a time.
///
/// `lane` computes one posture's `W` outputs from its sines and cosines; it
/// is the same code as the single call's, inlined into a loop over the
/// lanes whose inputs and outputs are structure-of-arrays, so the compiler
/// can vectorise it across postures. A group with any angle outside the
/// fast kernel's range (including NaN) goes item by item through `single`,
/// which gives the single call's result or error. `put(i, r)` receives the
/// items in index order.
// Index loops on purpose: the lane index addresses the structure-of-arrays
// buffers, which is the layout the vectoriser needs.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn run_lanes<const W: usize>(
    n: usize,
    get: impl Fn(usize) -> [f64; 7],
    lane: impl Fn(&Trig) -> [f64; W],
    single: impl Fn(&[f64; 7]) -> Result<[f64; W]>,
    mut put: impl FnMut(usize, Result<[f64; W]>),
) {
    let groups = n / LANES;
    for g in 0..groups {
        let base = g * LANES;
        // x[j * LANES + l]: joint j of posture base + l.
        let mut x = [0.0; 7 * LANES];
        for l in 0..LANES {
            let q = get(base + l);
            for j in 0..7 {
                x[j * LANES + l] = q[j];
            }
        }
        if fast_range(&x) {
            let (s, c) = sin_cos_fast_n(&x);
            // y[k][l]: output k of posture base + l.
            let mut y = [[0.0; LANES]; W];
            for l in 0..LANES {
                let t = Trig {
                    s: core::array::from_fn(|j| s[j * LANES + l]),
                    c: core::array::from_fn(|j| c[j * LANES + l]),
                };
                let v = lane(&t);
                for k in 0..W {
                    y[k][l] = v[k];
                }
            }
            for l in 0..LANES {
                put(base + l, Ok(core::array::from_fn(|k| y[k][l])));
            }
        } else {
            for l in 0..LANES {
                put(base + l, single(&get(base + l)));
            }
        }
    }
    for i in groups * LANES..n {
        put(i, single(&get(i)));
    }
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

#[inline(always)]
fn gravity_lane(arm: &Arm) -> impl Fn(&Trig) -> [f64; 7] + '_ {
    move |t| gravity_right(arm, &Links::new(t)).into()
}

#[inline(always)]
fn gravity_single(arm: &Arm) -> impl Fn(&[f64; 7]) -> Result<[f64; 7]> + '_ {
    move |q| crate::gravity_torques(arm, &Joints::from(*q)).map(Into::into)
}

/// Row-major `3 x 7` Jacobian of one posture (left arm mirrored), the
/// numbers of [`crate::jacobian`].
///
/// The Jacobian batches go item by item: its 21 outputs per posture make
/// the structure-of-arrays transposition cost more than the shared
/// sine/cosine pass saves.
#[inline(always)]
fn jacobian_rows(arm: &Arm, q: &Joints) -> Result<[f64; 21]> {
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
/// fails. Runs [`LANES`] postures at a time (see the module docs).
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
    flat_len(q.len(), out.len())?;
    let mut first = None;
    run_lanes(
        q.len(),
        |i| q[i],
        gravity_lane(arm),
        gravity_single(arm),
        |i, r| put_row(&mut first, i, &mut out[i], r),
    );
    first.map_or(Ok(()), Err)
}

/// [`crate::jacobian`] over flat rows: `out[i]` gets the `3 x 7` Jacobian
/// of posture `q[i]` in row-major order (`out[i][7 * r + c]` is row `r`,
/// column `c`, as numpy lays out a `(3, 7)` array), bit-for-bit the single
/// call's, or NaN if that call fails.
///
/// # Errors
/// As [`gravity_torques_into`].
pub fn jacobian_into(
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [[f64; 21]],
) -> core::result::Result<(), BatchError> {
    flat_len(q.len(), out.len())?;
    let mut first = None;
    for (i, (q, row)) in q.iter().zip(out.iter_mut()).enumerate() {
        put_row(&mut first, i, row, jacobian_rows(arm, &Joints::from(*q)));
    }
    first.map_or(Ok(()), Err)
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

/// [`crate::fk`] over a slice.
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn fk_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Pose>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    for (o, q) in out.iter_mut().zip(q) {
        *o = crate::fk(arm, q);
    }
    Ok(())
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

/// [`crate::ik`] over slices of positions and rotations.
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
    for ((o, p), r) in out.iter_mut().zip(positions).zip(rotations) {
        *o = crate::ik(arm, target, p, r, swivel);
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
    /// swivel 0), 1 for the flip `(t3 + pi, -t4, t5 + pi)`.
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

/// [`crate::gravity_torques`] over a slice, [`LANES`] postures at a time
/// (bit-for-bit the single calls' results).
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn gravity_torques_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Joints>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    run_lanes(
        q.len(),
        |i| q[i].into(),
        gravity_lane(arm),
        gravity_single(arm),
        |i, r| out[i] = r.map(Joints::from),
    );
    Ok(())
}

/// [`crate::external_torques`] over slices of postures and forces.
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
    for ((o, q), f) in out.iter_mut().zip(q).zip(forces) {
        *o = crate::external_torques(arm, q, f);
    }
    Ok(())
}

/// [`crate::jacobian`] over a slice.
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn jacobian_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Jacobian>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    for (o, q) in out.iter_mut().zip(q) {
        *o = crate::jacobian(arm, q);
    }
    Ok(())
}

/// [`crate::estimate_force`] over slices of postures and measured torques.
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
    for ((o, q), t) in out.iter_mut().zip(q).zip(measured) {
        *o = crate::estimate_force(arm, q, t);
    }
    Ok(())
}
