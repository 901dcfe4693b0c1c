//! The flat batches (`*_into`) and the lane-grouped `*_batch` forms equal the
//! loop of single calls bit for bit, per-item errors become NaN rows plus the
//! first failure, and length mismatches write nothing.

mod common;

use common::Rng;
use melarm_core::batch::{
    BatchError, estimate_force_batch, estimate_force_into, gravity_torques_batch,
    gravity_torques_into, ik_batch, jacobian_batch, jacobian_into,
};
use melarm_core::{
    Arm, Error, Jacobian, JointLimits, Joints, Mat3, Side, Singularity, Swivel, Target, Vec3,
};

/// The widest SIMD group (AVX-512: 8 postures), so the shapes below cover
/// every level's groups and remainders.
const LANES: usize = 8;

/// Postures covering every group shape: fast groups, groups with a bad
/// item (NaN, infinity, an angle beyond the fast kernel's range), and a
/// remainder shorter than a group.
fn postures(n: usize) -> Vec<[f64; 7]> {
    let mut rng = Rng::new(77);
    let mut q: Vec<[f64; 7]> = (0..n)
        .map(|k| {
            if k % 3 == 0 {
                rng.joints_any().into()
            } else {
                rng.joints_in(&JointLimits::MELARM).into()
            }
        })
        .collect();
    q[5][2] = f64::NAN;
    q[9][6] = f64::INFINITY;
    q[13][0] = 3.0e5; // finite, but off the fast sine/cosine path
    q[14][4] = -1.0e300;
    q[n - 1][1] = f64::NEG_INFINITY; // in the remainder
    q
}

fn rows(j: &Jacobian) -> [f64; 21] {
    core::array::from_fn(|k| j[(k / 7, k % 7)])
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn flat_batches_equal_single_calls() {
    let n = 8 * LANES + 3;
    let q = postures(n);
    let bad = [5, 9, n - 1];
    for arm in [Arm::melarm(Side::Right), Arm::melarm(Side::Left)] {
        let mut g = vec![[0.0; 7]; n];
        let mut j = vec![[0.0; 21]; n];
        let eg = gravity_torques_into(&arm, &q, &mut g).unwrap_err();
        let ej = jacobian_into(&arm, &q, &mut j).unwrap_err();
        let first = BatchError {
            index: 5,
            error: Error::NonFinite { what: "q" },
        };
        assert_eq!(eg, first);
        assert_eq!(ej, first);
        for i in 0..n {
            let qi = Joints::from(q[i]);
            match melarm_core::gravity_torques(&arm, &qi) {
                Ok(t) => assert!(same_bits(&g[i], t.as_slice()), "gravity item {i}"),
                Err(_) => {
                    assert!(bad.contains(&i));
                    assert!(g[i].iter().all(|v| v.is_nan()), "gravity item {i}");
                }
            }
            match melarm_core::jacobian(&arm, &qi) {
                Ok(m) => assert!(same_bits(&j[i], &rows(&m)), "jacobian item {i}"),
                Err(_) => assert!(j[i].iter().all(|v| v.is_nan()), "jacobian item {i}"),
            }
        }
        // The finite but huge angles take the exact slow path, not an error.
        assert!(g[13].iter().all(|v| v.is_finite()) && g[14].iter().all(|v| v.is_finite()));
    }
}

#[test]
fn flat_batches_succeed_without_bad_items_and_on_empty_input() {
    let arm = Arm::melarm(Side::Right);
    let mut rng = Rng::new(3);
    let q: Vec<[f64; 7]> = (0..2 * LANES + 1)
        .map(|_| rng.joints_in(&JointLimits::MELARM).into())
        .collect();
    let mut g = vec![[f64::NAN; 7]; q.len()];
    let mut j = vec![[f64::NAN; 21]; q.len()];
    assert_eq!(gravity_torques_into(&arm, &q, &mut g), Ok(()));
    assert_eq!(jacobian_into(&arm, &q, &mut j), Ok(()));
    assert!(
        g.iter()
            .flatten()
            .chain(j.iter().flatten())
            .all(|v| v.is_finite())
    );
    assert_eq!(gravity_torques_into(&arm, &[], &mut []), Ok(()));
    assert_eq!(jacobian_into(&arm, &[], &mut []), Ok(()));
}

#[test]
fn flat_length_mismatch_writes_nothing() {
    let arm = Arm::melarm(Side::Right);
    let q = vec![[0.1; 7]; 6];
    let mut g = vec![[7.0; 7]; 4];
    assert_eq!(
        gravity_torques_into(&arm, &q, &mut g),
        Err(BatchError {
            index: 4,
            error: Error::LengthMismatch {
                what: "out",
                expected: 6,
                actual: 4
            }
        })
    );
    assert!(g.iter().flatten().all(|&v| v == 7.0));
    let mut j = vec![[7.0; 21]; 8];
    let e = jacobian_into(&arm, &q, &mut j).unwrap_err();
    assert_eq!(e.index, 6);
    assert!(matches!(e.error, Error::LengthMismatch { .. }));
    assert!(j.iter().flatten().all(|&v| v == 7.0));
    assert!(e.to_string().starts_with("item 6: length mismatch"));
}

#[test]
fn grouped_result_batches_equal_single_calls() {
    let n = 5 * LANES + 2;
    let q: Vec<Joints> = postures(n).into_iter().map(Joints::from).collect();
    for arm in [Arm::melarm(Side::Right), Arm::melarm(Side::Left)] {
        let mut g = vec![Ok(Joints::zeros()); n];
        let mut j = vec![Ok(Jacobian::zeros()); n];
        gravity_torques_batch(&arm, &q, &mut g).unwrap();
        jacobian_batch(&arm, &q, &mut j).unwrap();
        for i in 0..n {
            let single = melarm_core::gravity_torques(&arm, &q[i]);
            match (&g[i], &single) {
                (Ok(a), Ok(b)) => assert!(same_bits(a.as_slice(), b.as_slice()), "item {i}"),
                (a, b) => assert_eq!(a, b, "item {i}"),
            }
            assert_eq!(j[i], melarm_core::jacobian(&arm, &q[i]), "item {i}");
        }
    }
}

/// Torques at the postures: gravity, a hand force and some noise.
fn torques(arm: &Arm, q: &[[f64; 7]]) -> Vec<[f64; 7]> {
    let mut rng = Rng::new(5);
    q.iter()
        .map(|q| {
            let q = Joints::from(*q);
            let f = Vec3::new(rng.range(-50.0, 50.0), 20.0, -10.0);
            let t = match (
                melarm_core::gravity_torques(arm, &q),
                melarm_core::external_torques(arm, &q, &f),
            ) {
                (Ok(g), Ok(e)) => g + e,
                _ => Joints::zeros(),
            };
            core::array::from_fn(|i| t[i] + rng.range(-0.1, 0.1))
        })
        .collect()
}

#[test]
fn estimate_force_into_equals_single_calls_and_reports_the_first_failure() {
    let n = 6 * LANES + 5;
    let mut q = postures(n);
    q[2] = [0.0; 7]; // hanging straight down: rank deficient
    for arm in [Arm::melarm(Side::Right), Arm::melarm(Side::Left)] {
        let mut t = torques(&arm, &q);
        t[20][3] = f64::NAN;
        t[21] = [1e308; 7]; // the estimate overflows
        t[22][0] = 1e160; // the residual's squares overflow: still an answer
        let mut out = vec![[0.0; 3]; n];
        let err = estimate_force_into(&arm, &q, &t, &mut out).unwrap_err();
        assert_eq!(
            err,
            BatchError {
                index: 2,
                error: Error::Singular {
                    kind: Singularity::RankDeficientJacobian
                }
            }
        );
        let mut whole = vec![Err(Error::NonFinite { what: "" }); n];
        estimate_force_batch(&arm, &[], &[], &mut []).unwrap();
        let qj: Vec<Joints> = q.iter().map(|q| Joints::from(*q)).collect();
        let tj: Vec<Joints> = t.iter().map(|t| Joints::from(*t)).collect();
        estimate_force_batch(&arm, &qj, &tj, &mut whole).unwrap();
        let mut kinds = Vec::new();
        for i in 0..n {
            let single = melarm_core::estimate_force(&arm, &qj[i], &tj[i]);
            match &single {
                Ok(e) => {
                    assert!(same_bits(&out[i], e.force.as_slice()), "item {i}");
                    let w = whole[i].as_ref().unwrap();
                    assert!(
                        same_bits(w.force.as_slice(), e.force.as_slice()),
                        "item {i}"
                    );
                    assert_eq!(w.condition.to_bits(), e.condition.to_bits(), "item {i}");
                    assert_eq!(w.residual.to_bits(), e.residual.to_bits(), "item {i}");
                }
                Err(e) => {
                    assert!(out[i].iter().all(|v| v.is_nan()), "item {i}");
                    assert_eq!(whole[i], Err(*e), "item {i}");
                    kinds.push((i, *e));
                }
            }
        }
        assert!(whole[22].is_ok(), "{:?}", whole[22]);
        assert!(kinds.contains(&(
            20,
            Error::NonFinite {
                what: "measured torques"
            }
        )));
        assert!(matches!(
            kinds.iter().find(|k| k.0 == 21),
            Some((_, Error::InvalidParameter { .. }))
        ));
        assert!(kinds.contains(&(5, Error::NonFinite { what: "q" })));
    }
}

#[test]
fn whole_result_batches_length_mismatch_writes_nothing() {
    let arm = Arm::melarm(Side::Right);
    let q = vec![[0.1; 7]; 6];
    let mut out = vec![[7.0; 3]; 6];
    assert_eq!(
        estimate_force_into(&arm, &q, &q[..5], &mut out),
        Err(BatchError {
            index: 5,
            error: Error::LengthMismatch {
                what: "measured",
                expected: 6,
                actual: 5
            }
        })
    );
    let e = estimate_force_into(&arm, &q, &q, &mut out[..4]).unwrap_err();
    assert_eq!(
        e,
        BatchError {
            index: 4,
            error: Error::LengthMismatch {
                what: "out",
                expected: 6,
                actual: 4
            }
        }
    );
    assert!(out.iter().flatten().all(|&v| v == 7.0));
    assert_eq!(estimate_force_into(&arm, &[], &[], &mut []), Ok(()));

    let qj = vec![Joints::repeat(0.1); 6];
    let mut whole = vec![Err(Error::NonFinite { what: "x" }); 6];
    assert!(matches!(
        estimate_force_batch(&arm, &qj, &qj[..3], &mut whole),
        Err(Error::LengthMismatch {
            what: "measured",
            expected: 6,
            actual: 3
        })
    ));
    assert!(matches!(
        estimate_force_batch(&arm, &qj, &qj, &mut whole[..5]),
        Err(Error::LengthMismatch {
            what: "out",
            expected: 6,
            actual: 5
        })
    ));
    assert!(
        whole
            .iter()
            .all(|w| *w == Err(Error::NonFinite { what: "x" }))
    );

    let p = vec![Vec3::new(0.1, 0.5, -0.9); 9];
    let r = vec![Mat3::identity(); 9];
    let mut sol = vec![Err(Error::NonFinite { what: "x" }); 9];
    assert!(matches!(
        ik_batch(&arm, Target::Hand, &p, &r[..8], Swivel::Lowest, &mut sol),
        Err(Error::LengthMismatch {
            what: "rotations",
            expected: 9,
            actual: 8
        })
    ));
    assert!(matches!(
        ik_batch(
            &arm,
            Target::Hand,
            &p,
            &r,
            Swivel::LOWEST_FEASIBLE,
            &mut sol[..7]
        ),
        Err(Error::LengthMismatch {
            what: "out",
            expected: 9,
            actual: 7
        })
    ));
    assert!(
        sol.iter()
            .all(|s| *s == Err(Error::NonFinite { what: "x" }))
    );
}
