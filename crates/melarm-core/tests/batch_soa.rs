//! FK's structure-of-arrays batch (`batch::fk_into_soa`,
//! `batch::fk_into_columns`): `fk_into`'s rows transposed bit for bit at
//! every SIMD level (fast groups, fallback groups, the tail, a chain arm),
//! NaN columns and the first failure for failing items, the empty batch,
//! and lengths that do not fit refused with nothing written.

mod common;
#[path = "common/iiwa.rs"]
mod iiwa_model;

use common::Rng;
use melarm_core::batch::{
    BatchError, POSE_ROW, fk_into, fk_into_at, fk_into_columns, fk_into_columns_at, fk_into_soa,
    fk_into_soa_at,
};
use melarm_core::simd::SimdLevel;
use melarm_core::{Arm, Error, JointLimits, Side};

/// Postures in and beyond the limits, with a NaN, an infinity and an angle
/// beyond the fast sine range among them (so that whole groups and single
/// items take the fallback), `n` not a multiple of any lane count.
fn postures(n: usize, seed: u64) -> Vec<[f64; 7]> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|k| {
            let mut q: [f64; 7] = if k % 3 == 0 {
                rng.joints_any().into()
            } else {
                rng.joints_in(&JointLimits::MELARM).into()
            };
            match k % 97 {
                13 => q[k % 7] = f64::NAN,
                41 => q[k % 7] = f64::INFINITY,
                77 => q[k % 7] = 3.0e5,
                _ => {}
            }
            q
        })
        .collect()
}

/// `rows` transposed: quantity `k` of item `i` at `k * n + i`.
fn transposed(rows: &[[f64; POSE_ROW]]) -> Vec<u64> {
    let n = rows.len();
    let mut t = vec![0; POSE_ROW * n];
    for (i, r) in rows.iter().enumerate() {
        for k in 0..POSE_ROW {
            t[k * n + i] = r[k].to_bits();
        }
    }
    t
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The columns of a `36 * n` buffer.
fn columns(buf: &mut [f64], n: usize) -> [&mut [f64]; POSE_ROW] {
    let mut rest = buf;
    core::array::from_fn(|_| {
        let (c, tail) = core::mem::take(&mut rest).split_at_mut(n);
        rest = tail;
        c
    })
}

#[test]
fn soa_is_the_rows_transposed_at_every_level() {
    let chain = Arm::from_chain(&iiwa_model::iiwa()).unwrap();
    let arms = [Arm::melarm(Side::Right), Arm::melarm(Side::Left), chain];
    for (a, arm) in arms.iter().enumerate() {
        let n = 1003;
        let q = postures(n, 7 + a as u64);
        let mut rows = vec![[0.0; POSE_ROW]; n];
        let want = fk_into(arm, &q, &mut rows);
        assert!(want.is_err(), "the poisoned postures fail");
        let want_bits = transposed(&rows);
        let mut out = vec![0.0; POSE_ROW * n];
        assert_eq!(fk_into_soa(arm, &q, &mut out), want);
        assert!(bits(&out) == want_bits, "arm {a}: fk_into_soa");
        for level in SimdLevel::ALL {
            if !level.is_available() {
                println!("{level} not available on this CPU, skipped");
                continue;
            }
            let mut r = vec![[0.0; POSE_ROW]; n];
            assert_eq!(fk_into_at(level, arm, &q, &mut r), want);
            let mut out = vec![0.0; POSE_ROW * n];
            assert_eq!(fk_into_soa_at(level, arm, &q, &mut out), want);
            assert!(
                bits(&out) == want_bits,
                "arm {a} at {level}: fk_into_soa_at"
            );
            let mut buf = vec![0.0; POSE_ROW * n];
            assert_eq!(
                fk_into_columns_at(level, arm, &q, columns(&mut buf, n)),
                want
            );
            assert!(
                bits(&buf) == want_bits,
                "arm {a} at {level}: fk_into_columns_at"
            );
        }
        let mut buf = vec![0.0; POSE_ROW * n];
        assert_eq!(fk_into_columns(arm, &q, columns(&mut buf, n)), want);
        assert!(bits(&buf) == want_bits, "arm {a}: fk_into_columns");
    }
}

#[test]
fn a_failing_item_gets_nan_in_every_column_and_the_first_is_reported() {
    let arm = Arm::melarm(Side::Right);
    let mut q = vec![[0.1, -0.2, 0.3, 0.4, 0.5, -0.6, 0.7]; 19];
    q[5][2] = f64::NAN;
    q[11][0] = f64::NEG_INFINITY;
    let n = q.len();
    let mut out = vec![0.0; POSE_ROW * n];
    let err = fk_into_soa(&arm, &q, &mut out).unwrap_err();
    assert_eq!(err.index, 5);
    assert!(matches!(err.error, Error::NonFinite { .. }), "{err:?}");
    for i in 0..n {
        let nan = (0..POSE_ROW).all(|k| out[k * n + i].is_nan());
        let finite = (0..POSE_ROW).all(|k| out[k * n + i].is_finite());
        if i == 5 || i == 11 {
            assert!(nan, "item {i}");
        } else {
            assert!(finite, "item {i}");
        }
    }
}

#[test]
fn an_empty_batch_is_ok() {
    let arm = Arm::melarm(Side::Right);
    assert_eq!(fk_into_soa(&arm, &[], &mut []), Ok(()));
    let cols: [&mut [f64]; POSE_ROW] = core::array::from_fn(|_| &mut [][..]);
    assert_eq!(fk_into_columns(&arm, &[], cols), Ok(()));
    // An empty batch with a non-empty out is a mismatch.
    let e = fk_into_soa(&arm, &[], &mut [0.0; 3]).unwrap_err();
    assert_eq!(e.index, 0);
}

#[test]
fn an_out_that_does_not_fit_is_refused_and_left_alone() {
    let arm = Arm::melarm(Side::Right);
    let q = vec![[0.2; 7]; 5];
    for len in [
        0,
        1,
        POSE_ROW * 5 - 1,
        POSE_ROW * 5 + 1,
        POSE_ROW * 4,
        POSE_ROW * 6,
    ] {
        let mut out = vec![7.0; len];
        let r = fk_into_soa(&arm, &q, &mut out);
        let want = BatchError {
            index: (len / POSE_ROW).min(5),
            error: Error::LengthMismatch {
                what: "out",
                expected: POSE_ROW * 5,
                actual: len,
            },
        };
        assert_eq!(r, Err(want), "len {len}");
        assert_eq!(
            want.to_string(),
            format!(
                "item {}: length mismatch: out has {len} items, expected 180",
                want.index
            )
        );
        assert!(out.iter().all(|v| *v == 7.0), "len {len}: written");
    }
    // One column short: refused, no column written.
    let mut store: Vec<Vec<f64>> = (0..POSE_ROW)
        .map(|k| vec![7.0; if k == 30 { 4 } else { 5 }])
        .collect();
    let mut it = store.iter_mut();
    let cols: [&mut [f64]; POSE_ROW] = core::array::from_fn(|_| match it.next() {
        Some(c) => &mut c[..],
        None => &mut [][..],
    });
    let r = fk_into_columns(&arm, &q, cols);
    assert_eq!(
        r,
        Err(BatchError {
            index: 4,
            error: Error::LengthMismatch {
                what: "column",
                expected: 5,
                actual: 4,
            },
        })
    );
    assert!(store.iter().flatten().all(|v| *v == 7.0));
}
