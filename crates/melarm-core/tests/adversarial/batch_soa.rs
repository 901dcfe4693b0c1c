//! FK's structure-of-arrays forms (`fk_into_soa`, `fk_into_columns` and
//! their `_at` forms): `fk_into`'s rows transposed, bit for bit, with the
//! same first failure, at every SIMD level, and an `out` (or a column) of
//! the wrong length refused with nothing written. `fk_into`'s rows are
//! themselves judged against the single calls in `adv_batch_fk_into`.

use melarm_core::batch::{self, BatchError, POSE_ROW};
use melarm_core::simd::SimdLevel;
use melarm_core::{Arm, Error};

use crate::{G, Tally, count, key};

/// The four forms on the same postures, at `level` (`None`: the current
/// level's entry points).
fn forms(
    level: Option<SimdLevel>,
    arm: &Arm,
    q: &[[f64; 7]],
    out: &mut [f64],
    columns: &mut [f64],
) -> (Result<(), BatchError>, Result<(), BatchError>) {
    let n = q.len();
    let mut rest = &mut columns[..];
    let cols: [&mut [f64]; POSE_ROW] = core::array::from_fn(|_| {
        let (c, tail) = core::mem::take(&mut rest).split_at_mut(n);
        rest = tail;
        c
    });
    match level {
        None => (
            batch::fk_into_soa(arm, q, out),
            batch::fk_into_columns(arm, q, cols),
        ),
        Some(l) => (
            batch::fk_into_soa_at(l, arm, q, out),
            batch::fk_into_columns_at(l, arm, q, cols),
        ),
    }
}

#[test]
fn adv_batch_fk_into_soa() {
    let mut t = Tally::new("batch::fk_into_soa");
    let mut g = G::new(41);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q: Vec<[f64; 7]> = (0..n).map(|_| g.joints(&arm).into()).collect();
        let len = match g.below(10) {
            0 if n > 0 => POSE_ROW * n - 1 - g.below(POSE_ROW),
            1 => POSE_ROW * n + 1 + g.below(POSE_ROW),
            _ => POSE_ROW * n,
        };
        t.run(&(arm, &q, len), |t| {
            let mut rows = vec![[0.0; POSE_ROW]; n];
            let want = batch::fk_into(&arm, &q, &mut rows);
            t.count(key(&want.map_err(|e| e.error)));
            let levels = SimdLevel::ALL.into_iter().filter(|l| l.is_available());
            for level in core::iter::once(None).chain(levels.map(Some)) {
                let mut out = vec![12345.0; len];
                let mut cols = vec![12345.0; POSE_ROW * n];
                let (r, rc) = forms(level, &arm, &q, &mut out, &mut cols);
                check!(
                    t,
                    rc == want,
                    "{level:?}: columns {rc:?} != fk_into {want:?}"
                );
                let same_cols = (0..n).all(|i| {
                    (0..POSE_ROW).all(|k| cols[k * n + i].to_bits() == rows[i][k].to_bits())
                });
                check!(
                    t,
                    same_cols,
                    "{level:?}: the columns are not fk_into's rows"
                );
                if len != POSE_ROW * n {
                    let e = BatchError {
                        index: n.min(len / POSE_ROW),
                        error: Error::LengthMismatch {
                            what: "out",
                            expected: POSE_ROW * n,
                            actual: len,
                        },
                    };
                    check!(t, r == Err(e), "{level:?}: {r:?} instead of {e:?}");
                    check!(
                        t,
                        out.iter().all(|v| *v == 12345.0) && !e.to_string().is_empty(),
                        "{level:?}: a refused fk_into_soa wrote its output"
                    );
                    continue;
                }
                check!(t, r == want, "{level:?}: {r:?} != fk_into {want:?}");
                let same = (0..n).all(|i| {
                    (0..POSE_ROW).all(|k| out[k * n + i].to_bits() == rows[i][k].to_bits())
                });
                check!(t, same, "{level:?}: out is not fk_into's rows transposed");
            }
            // One column of the wrong length: refused, nothing written.
            if n > 0 {
                let k = n % POSE_ROW;
                let mut store: Vec<Vec<f64>> = (0..POSE_ROW)
                    .map(|j| vec![12345.0; if j == k { n - 1 } else { n }])
                    .collect();
                let mut it = store.iter_mut();
                let cols: [&mut [f64]; POSE_ROW] =
                    core::array::from_fn(|_| it.next().map_or(&mut [][..], |c| &mut c[..]));
                let r = batch::fk_into_columns(&arm, &q, cols);
                let e = BatchError {
                    index: n - 1,
                    error: Error::LengthMismatch {
                        what: "column",
                        expected: n,
                        actual: n - 1,
                    },
                };
                check!(t, r == Err(e), "short column {k}: {r:?} instead of {e:?}");
                check!(
                    t,
                    store.iter().flatten().all(|v| *v == 12345.0),
                    "a refused fk_into_columns wrote its output"
                );
            }
        });
    }
    t.finish();
}
