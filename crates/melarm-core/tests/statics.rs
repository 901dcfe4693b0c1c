//! Statics: gravity torques equal the paper's Eqs 12-18 written out, minus
//! the gradient of the potential energy, and the left arm's; external torques
//! equal J^T F with J from finite differences; the force estimate recovers F.

mod common;

use common::{Rng, reference_fk};
use melarm_core::{
    Arm, ArmParams, Error, JointLimits, Joints, Side, Singularity, Vec3, estimate_force,
    external_torques, fk, gravity_torques, jacobian, jacobian_condition, potential_energy,
};
use nalgebra::Matrix3;

/// Eqs 12-18 as printed, with their misprints corrected (see docs/paper.md):
/// y1 measured from S, and `C_w` instead of `C_e` in Eqs 16-18.
fn paper_gravity(arm: &Arm, q: &Joints) -> Joints {
    let (ce, cw, ch, _, pw, ph) = reference_fk(arm, q);
    let [l1, l2, l3] = arm.lengths();
    let [m1, m2, m3] = arm.masses();
    let [k1, k2, k3] = arm.com_ratios();
    let g = arm.gravity();
    let y10 = -ce.column(2) * l1;
    let _y20 = -cw.column(2) * l2;
    let _y30 = -ch.column(2) * l3;
    let z1 = Vec3::new(0.0, 0.0, -m1 * g);
    let z2 = Vec3::new(0.0, 0.0, -m2 * g);
    let z3 = Vec3::new(0.0, 0.0, -m3 * g);
    let za = z1 * k1 + z2 * (1.0 - k2);
    let zb = z2 * k2 + z3 * (1.0 - k3);
    let zc = z3 * k3;
    let (i, j, k) = (Vec3::x(), Vec3::y(), Vec3::z());
    let cx1 = melarm_core::rot_x(q[0]);
    let cy2 = melarm_core::rot_y(q[1]);
    let cz3 = melarm_core::rot_z(q[2]);
    let cz5 = melarm_core::rot_z(q[4]);
    let cy6 = melarm_core::rot_y(q[5]);
    let all = y10.cross(&za) + pw.cross(&zb) + ph.cross(&zc);
    let hand = (ph - pw).cross(&zc);
    Joints::from([
        i.dot(&all),                                           // Eq 12
        (cx1 * j).dot(&all),                                   // Eq 13
        (cx1 * cy2 * k).dot(&(pw.cross(&zb) + ph.cross(&zc))), // Eq 14
        (cx1 * cy2 * cz3 * i).dot(&(pw.cross(&zb) - y10.cross(&(zb + zc)) + ph.cross(&zc))), // Eq 15
        (cw * k).dot(&hand),             // Eq 16 (C_w)
        (cw * cz5 * j).dot(&hand),       // Eq 17 (C_w)
        (cw * cz5 * cy6 * i).dot(&hand), // Eq 18 (C_w)
    ])
}

#[test]
fn gravity_equals_the_corrected_paper_equations() {
    let arm = Arm::melarm(Side::Right);
    let mut rng = Rng::new(20);
    for _ in 0..2000 {
        let q = rng.joints_any();
        let t = gravity_torques(&arm, &q).unwrap();
        let p = paper_gravity(&arm, &q);
        assert!((t - p).amax() < 1e-10, "{t:?}\n{p:?}");
    }
}

#[test]
fn gravity_is_minus_the_gradient_of_the_potential() {
    let mut rng = Rng::new(21);
    for side in [Side::Right, Side::Left] {
        let arm = Arm::new(ArmParams {
            com_ratios: [0.4, 0.45, 0.6],
            ..ArmParams::melarm(side)
        })
        .unwrap();
        for _ in 0..500 {
            let q = rng.joints_any();
            let t = gravity_torques(&arm, &q).unwrap();
            for i in 0..7 {
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[i] += h;
                qm[i] -= h;
                let du = (potential_energy(&arm, &qp).unwrap()
                    - potential_energy(&arm, &qm).unwrap())
                    / (2.0 * h);
                assert!(
                    (t[i] + du).abs() < 1e-6,
                    "joint {} {} vs {}",
                    i + 1,
                    t[i],
                    -du
                );
            }
        }
    }
}

#[test]
fn the_uncorrected_eqs_16_to_18_are_wrong() {
    // Regression guard for the misprint in Eqs 16-18, `C_e` printed where
    // `C_w` is meant (see docs/paper.md): with C_e the hand torques differ
    // by up to a few N m (about 4 N m at worst over these postures).
    let arm = Arm::melarm(Side::Right);
    let mut rng = Rng::new(22);
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        let q = rng.joints_in(&JointLimits::MELARM);
        let (ce, _, _, _, pw, ph) = reference_fk(&arm, &q);
        let zc = Vec3::new(0.0, 0.0, -3.0 * arm.gravity() * 0.5);
        let wrong = (ce * Vec3::z()).dot(&(ph - pw).cross(&zc));
        worst = worst.max((wrong - gravity_torques(&arm, &q).unwrap()[4]).abs());
    }
    assert!(worst > 1.0, "{worst}");
}

#[test]
fn left_gravity_equals_right() {
    let mut rng = Rng::new(23);
    let (r, l) = (Arm::melarm(Side::Right), Arm::melarm(Side::Left));
    for _ in 0..500 {
        let q = rng.joints_any();
        assert!(
            (gravity_torques(&r, &q).unwrap() - gravity_torques(&l, &q).unwrap()).amax() < 1e-12
        );
    }
}

#[test]
fn jacobian_equals_finite_differences_and_external_torques_are_jt_f() {
    let mut rng = Rng::new(24);
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side);
        for _ in 0..500 {
            let q = rng.joints_any();
            let j = jacobian(&arm, &q).unwrap();
            for i in 0..7 {
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[i] += h;
                qm[i] -= h;
                let d = (fk(&arm, &qp).unwrap().hand - fk(&arm, &qm).unwrap().hand) / (2.0 * h);
                assert!((j.column(i) - d).amax() < 1e-8);
            }
            let f = Vec3::new(
                rng.range(-50.0, 50.0),
                rng.range(-50.0, 50.0),
                rng.range(-50.0, 50.0),
            );
            let t = external_torques(&arm, &q, &f).unwrap();
            assert!((t - j.transpose() * f).amax() < 1e-11);
            // Virtual work: a force at the hand does work F . dP_h.
            let dq = Joints::from_fn(|_, _| rng.range(-1.0, 1.0));
            assert!((t.dot(&dq) - f.dot(&(j * dq))).abs() < 1e-10);
        }
    }
}

#[test]
fn left_external_torques_are_the_right_ones_for_the_mirrored_force() {
    let mut rng = Rng::new(25);
    let (r, l) = (Arm::melarm(Side::Right), Arm::melarm(Side::Left));
    for _ in 0..300 {
        let q = rng.joints_any();
        let f = Vec3::new(
            rng.range(-9.0, 9.0),
            rng.range(-9.0, 9.0),
            rng.range(-9.0, 9.0),
        );
        let tl = external_torques(&l, &q, &f).unwrap();
        let tr = external_torques(&r, &q, &melarm_core::mirror_vector(&f)).unwrap();
        assert!((tl - tr).amax() < 1e-12);
    }
}

#[test]
fn force_estimate_recovers_the_force() {
    let mut rng = Rng::new(26);
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side);
        let mut n = 0;
        for _ in 0..2000 {
            let q = rng.joints_in(&JointLimits::MELARM);
            let f = Vec3::new(
                rng.range(-100.0, 100.0),
                rng.range(-100.0, 100.0),
                rng.range(-100.0, 100.0),
            );
            let tau = gravity_torques(&arm, &q).unwrap() + external_torques(&arm, &q, &f).unwrap();
            let est = estimate_force(&arm, &q, &tau).unwrap();
            assert!(est.condition >= 1.0);
            assert!(est.residual < 1e-9);
            // Exact up to rounding amplified by the conditioning.
            assert!(
                (est.force - f).norm() < 1e-12 * est.condition * 100.0 + 1e-9,
                "{:?} vs {f:?} (cond {})",
                est.force,
                est.condition
            );
            n += 1;
        }
        assert_eq!(n, 2000);
    }
}

#[test]
fn condition_number_matches_singular_values() {
    let arm = Arm::melarm(Side::Right);
    let mut rng = Rng::new(27);
    for _ in 0..500 {
        let q = rng.joints_any();
        let j = jacobian(&arm, &q).unwrap();
        let sv = j.transpose().svd(false, false).singular_values;
        let expected = sv.max() / sv.min();
        let got = jacobian_condition(&arm, &q).unwrap();
        if expected < 1e6 {
            assert!(
                (got - expected).abs() < 1e-6 * expected,
                "{got} vs {expected}"
            );
        }
    }
}

#[test]
fn a_torque_residual_shows_a_load_that_is_not_a_hand_force() {
    let arm = Arm::melarm(Side::Right);
    let q = Joints::from([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]);
    let mut tau = gravity_torques(&arm, &q).unwrap();
    tau[6] += 2.0; // a pure torque on joint 7 only
    let est = estimate_force(&arm, &q, &tau).unwrap();
    assert!(est.residual > 0.1);
}

#[test]
fn singular_posture_is_reported() {
    // Straight arm hanging down with the hand along the same line: every
    // joint axis through the line gives no x/y moment about... the hand
    // cannot be pushed along the arm (-k), so J has rank 2.
    let arm = Arm::melarm(Side::Right);
    let q = Joints::zeros();
    assert!(jacobian_condition(&arm, &q).unwrap() > 1e12);
    assert_eq!(
        estimate_force(&arm, &q, &Joints::zeros()),
        Err(Error::Singular {
            kind: Singularity::RankDeficientJacobian
        })
    );
    // Near it: an answer, with a condition number that warns.
    let mut q = Joints::zeros();
    q[3] = 1e-4;
    let est = estimate_force(&arm, &q, &gravity_torques(&arm, &q).unwrap()).unwrap();
    assert!(est.condition > 1e3);
}

#[test]
fn non_finite_inputs_are_errors() {
    let arm = Arm::melarm(Side::Right);
    let q = Joints::zeros();
    let mut bad = q;
    bad[2] = f64::NAN;
    assert!(matches!(
        gravity_torques(&arm, &bad),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(jacobian(&arm, &bad), Err(Error::NonFinite { .. })));
    assert!(matches!(
        potential_energy(&arm, &bad),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        external_torques(&arm, &q, &Vec3::new(0.0, f64::INFINITY, 0.0)),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        estimate_force(&arm, &q, &bad),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        estimate_force(&arm, &bad, &q),
        Err(Error::NonFinite { .. })
    ));
    let _ = Matrix3::<f64>::identity();
}

#[test]
fn massless_arm_has_no_gravity_torque() {
    let arm = Arm::new(ArmParams {
        masses: [0.0; 3],
        ..ArmParams::melarm(Side::Right)
    })
    .unwrap();
    let q = Joints::from([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]);
    assert_eq!(gravity_torques(&arm, &q).unwrap(), Joints::zeros());
}

#[test]
fn parameters_whose_torques_could_overflow_are_refused() {
    // Regression: lengths and masses of 1e300 built an arm whose gravity
    // torques came out -inf and NaN without an error.
    let base = ArmParams::melarm(Side::Right);
    for (p, name) in [
        (
            ArmParams {
                lengths: [1e300; 3],
                masses: [1e300; 3],
                ..base
            },
            "lengths[0]",
        ),
        (
            ArmParams {
                lengths: [0.63, 0.55, 1.000001e6],
                ..base
            },
            "lengths[2]",
        ),
        (
            ArmParams {
                masses: [81.0, 2e9, 3.0],
                ..base
            },
            "masses[1]",
        ),
        (
            ArmParams {
                gravity: 1001.0,
                ..base
            },
            "gravity",
        ),
    ] {
        match Arm::new(p) {
            Err(e @ Error::InvalidParameter { name: n, .. }) => {
                assert_eq!(n, name);
                assert!(e.to_string().len() < 120, "{e}");
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    // At the bounds every output stays finite, at any posture.
    let arm = Arm::new(ArmParams {
        lengths: [melarm_core::MAX_LENGTH; 3],
        masses: [melarm_core::MAX_MASS; 3],
        gravity: melarm_core::MAX_GRAVITY,
        ..base
    })
    .unwrap();
    let mut rng = Rng::new(5);
    for _ in 0..200 {
        let q = rng.joints_any();
        assert!(
            gravity_torques(&arm, &q)
                .unwrap()
                .iter()
                .all(|t| t.is_finite())
        );
        assert!(potential_energy(&arm, &q).unwrap().is_finite());
        assert!(jacobian(&arm, &q).unwrap().iter().all(|t| t.is_finite()));
        let f = external_torques(&arm, &q, &Vec3::new(1e3, -2e3, 3e3)).unwrap();
        assert!(f.iter().all(|t| t.is_finite()));
    }
}

#[test]
fn forces_and_torques_whose_results_overflow_are_refused() {
    let arm = Arm::melarm(Side::Right);
    let q = Joints::from([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]);
    let huge = Vec3::new(1.7e308, -1.7e308, 1.7e308);
    assert!(matches!(
        external_torques(&arm, &q, &huge),
        Err(Error::InvalidParameter { name: "force", .. })
    ));
    let tau = Joints::repeat(1.7e308);
    assert!(matches!(
        estimate_force(&arm, &q, &tau),
        Err(Error::InvalidParameter {
            name: "measured torques",
            ..
        })
    ));
    // Large but representable: answered.
    assert!(external_torques(&arm, &q, &Vec3::new(1e300, 0.0, 0.0)).is_ok());
}

/// Regression (adversarial harness): the least-squares residual summed the
/// squares directly, which overflow for torques beyond about 1e154 N m, so
/// `estimate_force` refused measured torques far below the documented
/// bound (about 1e290 N m) as "so large that the estimate overflows".
#[test]
fn measured_torques_far_beyond_1e154_are_estimated() {
    let arm = Arm::melarm(Side::Right);
    let q = Joints::from([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]);
    for m in [1e160, 1e200, -1e250, 1e280] {
        let mut measured = Joints::zeros();
        measured[2] = m;
        let est =
            estimate_force(&arm, &q, &measured).unwrap_or_else(|e| panic!("measured {m:e}: {e}"));
        assert!(est.force.iter().all(|f| f.is_finite()), "{est:?}");
        assert!(est.residual.is_finite() && est.residual > 0.0, "{est:?}");
        // Linear in the torques, apart from the tiny gravity.
        let scaled = estimate_force(&arm, &q, &(measured / m)).unwrap();
        let g = estimate_force(&arm, &q, &Joints::zeros()).unwrap();
        let want = (scaled.force - g.force) * m;
        assert!((est.force - want).norm() <= 1e-12 * want.norm(), "{m:e}");
    }
    // Beyond the bound the refusal remains.
    assert!(matches!(
        estimate_force(&arm, &q, &Joints::repeat(1e308)),
        Err(Error::InvalidParameter {
            name: "measured torques",
            ..
        })
    ));
}
