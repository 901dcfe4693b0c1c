//! The structure-of-arrays output of the FK batch: quantity `k` of posture
//! `i` at `out[k * n + i]` (or in column `k` of a caller's set of
//! columns), so that a kernel call stores each of its [`POSE_ROW`] result
//! vectors whole, where the row form ([`super::fk_into`]) takes each
//! vector apart into the postures' rows.

use super::{BatchError, POSE_ROW, fk_kernel, fk_single};
use crate::kinematics::Trig;
use crate::math::{FAST_REDUCTION_LIMIT, sin_cos_lanes};
use crate::simd::{Lanes, SimdLevel, dispatch};
use crate::{Arm, Error, Result};

/// [`crate::fk`] over flat rows into structure-of-arrays form: with
/// `n = q.len()`, `out[k * n + i]` gets number `k` of posture `q[i]`'s
/// [`fk_into`](super::fk_into) row (`[elbow(3), wrist(3), hand(3), C_e(9),
/// C_w(9), C_h(9)]`, each rotation row-major), so `out` is the `n x 36` row
/// array transposed: `36 x n`, one contiguous column of `n` numbers per
/// quantity. The same bits as [`fk_into`](super::fk_into) (the same kernel
/// at the same SIMD level, the single call for the items it does not
/// settle), NaN for every number of an item whose single call fails.
///
/// # Errors
/// The first failing item (only [`Error::NonFinite`] for a NaN or infinite
/// angle) after every number is written; [`Error::LengthMismatch`] (nothing
/// written) if `out.len() != 36 * q.len()`: `expected` and `actual` count
/// numbers, and the index is the number of whole postures `out` has room
/// for, at most `q.len()`.
///
/// # Example
/// ```
/// use melarm_core::{Arm, Side, batch::{POSE_ROW, fk_into, fk_into_soa}};
/// let arm = Arm::melarm(Side::Right);
/// let q = [[0.0; 7], [0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1], [f64::NAN; 7]];
/// let mut soa = [0.0; POSE_ROW * 3];
/// let err = fk_into_soa(&arm, &q, &mut soa).unwrap_err();
/// assert_eq!(err.index, 2);
/// let mut rows = [[0.0; POSE_ROW]; 3];
/// fk_into(&arm, &q, &mut rows).unwrap_err();
/// // Quantity 7 (the hand's y) of posture 1.
/// assert_eq!(soa[7 * 3 + 1].to_bits(), rows[1][7].to_bits());
/// assert!(soa[7 * 3 + 2].is_nan());
/// ```
pub fn fk_into_soa(
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [f64],
) -> core::result::Result<(), BatchError> {
    fk_into_soa_at(SimdLevel::current(), arm, q, out)
}

/// [`fk_into_soa`] at a given SIMD level (for tests and comparisons; a
/// level the CPU lacks runs the portable code). Every level gives the same
/// bits.
///
/// # Errors
/// As [`fk_into_soa`].
pub fn fk_into_soa_at(
    level: SimdLevel,
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [f64],
) -> core::result::Result<(), BatchError> {
    let n = q.len();
    let expected = n.saturating_mul(POSE_ROW);
    if out.len() != expected {
        return Err(BatchError {
            index: n.min(out.len() / POSE_ROW),
            error: Error::LengthMismatch {
                what: "out",
                expected,
                actual: out.len(),
            },
        });
    }
    // The lengths match, so each split below finds `n` numbers.
    let mut rest = out;
    let columns: [&mut [f64]; POSE_ROW] = core::array::from_fn(|_| {
        let (column, tail) = core::mem::take(&mut rest).split_at_mut(n);
        rest = tail;
        column
    });
    fk_into_columns_at(level, arm, q, columns)
}

/// [`fk_into_soa`] into [`POSE_ROW`] separate columns: `columns[k][i]` gets
/// number `k` of posture `q[i]`'s row. For a caller whose columns are not
/// one slice: parts of larger arrays (a thread's share of a batch), or
/// arrays of their own.
///
/// # Errors
/// As [`fk_into_soa`], except that the length checked is each column's:
/// [`Error::LengthMismatch`] (`what: "column"`, nothing written) for the
/// first column whose length is not `q.len()`, the index the smaller of
/// the two lengths.
pub fn fk_into_columns(
    arm: &Arm,
    q: &[[f64; 7]],
    columns: [&mut [f64]; POSE_ROW],
) -> core::result::Result<(), BatchError> {
    fk_into_columns_at(SimdLevel::current(), arm, q, columns)
}

/// [`fk_into_columns`] at a given SIMD level.
///
/// # Errors
/// As [`fk_into_columns`].
pub fn fk_into_columns_at(
    level: SimdLevel,
    arm: &Arm,
    q: &[[f64; 7]],
    mut columns: [&mut [f64]; POSE_ROW],
) -> core::result::Result<(), BatchError> {
    let n = q.len();
    if let Some(c) = columns.iter().find(|c| c.len() != n) {
        return Err(BatchError {
            index: n.min(c.len()),
            error: Error::LengthMismatch {
                what: "column",
                expected: n,
                actual: c.len(),
            },
        });
    }
    let get = |i: usize| q[i];
    let single = |i: usize| fk_single(arm, &q[i]);
    let mut first = None;
    // References made out here: `dispatch!` may run the body in a `move`
    // closure, which would otherwise capture a copy of `first`.
    let (columns, at) = (&mut columns, &mut first);
    dispatch!(level, N => run_columns::<N, POSE_ROW>(!arm.is_chain(), n, &get, &fk_kernel::<N>(arm), &single, columns, at));
    first.map_or(Ok(()), Err)
}

/// Item `i`'s result into the columns: its numbers, or NaN and (if it is
/// the first) its error.
#[inline(always)]
fn put<const W: usize>(
    columns: &mut [&mut [f64]; W],
    first: &mut Option<BatchError>,
    i: usize,
    r: Result<[f64; W]>,
) {
    match r {
        Ok(v) => {
            for k in 0..W {
                columns[k][i] = v[k];
            }
        }
        Err(error) => {
            for c in columns.iter_mut() {
                c[i] = f64::NAN;
            }
            first.get_or_insert(BatchError { index: i, error });
        }
    }
}

/// The column form of the batch module's kernel runner: the same groups
/// of `N` postures, the same test for the fast kernel's range, the same
/// fallback to `single(i)` for a group out of that range, for an item with
/// a non-finite output and for the `n % N` items at the end, so the same
/// numbers; but each of the kernel's `W` output vectors is stored whole
/// into its column (`columns[k][base..base + N]`), with no transposition
/// into rows. Items are settled in index order, so `first` is the failure
/// of the smallest index.
// Index loops on purpose: the lane index addresses the structure-of-arrays
// buffers, which is the layout the vectoriser needs.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn run_columns<const N: usize, const W: usize>(
    vector: bool,
    n: usize,
    get: &impl Fn(usize) -> [f64; 7],
    kernel: &impl Fn(&Trig<Lanes<N>>, &[Lanes<N>; 0]) -> [Lanes<N>; W],
    single: &impl Fn(usize) -> Result<[f64; W]>,
    columns: &mut [&mut [f64]; W],
    first: &mut Option<BatchError>,
) {
    let groups = if vector { n / N } else { 0 };
    for g in 0..groups {
        let base = g * N;
        let mut x = [Lanes([0.0; N]); 7];
        let mut fast = true;
        for l in 0..N {
            let q = get(base + l);
            for j in 0..7 {
                x[j].0[l] = q[j];
                fast &= q[j].abs() < FAST_REDUCTION_LIMIT;
            }
        }
        if !fast {
            for l in 0..N {
                put(columns, first, base + l, single(base + l));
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
        let y = kernel(&t, &[]);
        let mut finite = [true; N];
        for k in 0..W {
            columns[k][base..base + N].copy_from_slice(&y[k].0);
            for l in 0..N {
                finite[l] &= y[k].0[l].is_finite();
            }
        }
        for l in 0..N {
            if !finite[l] {
                put(columns, first, base + l, single(base + l));
            }
        }
    }
    for i in groups * N..n {
        put(columns, first, i, single(i));
    }
}
