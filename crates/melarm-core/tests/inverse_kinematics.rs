//! Inverse kinematics: IK then FK reaches the target (Eqs 7-11), the lowest
//! elbow is the lowest point of the elbow circle, the swivel family keeps the
//! wrist, the lowest feasible elbow is feasible and lowest, and the special
//! cases behave as documented.

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use common::{DEG, Rng, rot_err};
use melarm_core::{
    Arm, ArmParams, Error, JointLimits, Joints, Mat3, Side, Singularity, Swivel, Target, Vec3,
    elbow_circle, fk, hand_angles, ik, ik_wrist, lowest_elbow, lowest_feasible_swivel,
    potential_energy,
};

/// A random reachable wrist point: R uniform in the shell, direction uniform.
fn wrist_target(rng: &mut Rng, arm: &Arm) -> Vec3 {
    let (lo, hi) = arm.wrist_reach();
    let r = rng.range(lo + 1e-6, hi - 1e-6);
    let z = rng.range(-1.0, 1.0);
    let a = rng.range(-PI, PI);
    let s = (1.0 - z * z).sqrt();
    Vec3::new(s * a.cos(), s * a.sin(), z) * r
}

fn q4(q: &melarm_core::Vec4, rest: [f64; 3]) -> Joints {
    Joints::from([q[0], q[1], q[2], q[3], rest[0], rest[1], rest[2]])
}

#[test]
fn lowest_elbow_then_fk_reaches_the_wrist() {
    let mut rng = Rng::new(10);
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side).without_limits();
        for _ in 0..5000 {
            let w = wrist_target(&mut rng, &arm);
            let sol = lowest_elbow(&arm, &w).unwrap();
            let p = fk(&arm, &q4(&sol.angles, [0.0; 3])).unwrap();
            assert!((p.wrist - w).norm() < 1e-9, "{w:?}");
            assert!((p.elbow - sol.elbow).norm() < 1e-9);
            assert!(sol.angles[3] >= 0.0, "branch rule without limits: t4 >= 0");
        }
    }
}

#[test]
fn full_ik_then_fk_reaches_position_and_rotation() {
    let mut rng = Rng::new(11);
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side).without_limits();
        let l3 = arm.lengths()[2];
        for i in 0..5000 {
            let k = rng.rotation();
            let w = wrist_target(&mut rng, &arm);
            let h = w - k.column(2) * l3;
            let phi = if i % 2 == 0 { 0.0 } else { rng.range(-PI, PI) };
            for (target, pos) in [(Target::Hand, h), (Target::Wrist, w)] {
                let sol = ik(&arm, target, &pos, &k, Swivel::Angle(phi)).unwrap();
                let p = fk(&arm, &sol.q).unwrap();
                assert!((p.hand - h).norm() < 1e-9, "{side:?} {h:?}");
                assert!((p.wrist - w).norm() < 1e-9);
                assert!(rot_err(&p.hand_rotation, &k) < 1e-9);
                assert!(sol.q.iter().all(|a| a.abs() <= PI));
            }
        }
    }
}

#[test]
fn ik_near_the_workspace_boundaries() {
    let mut rng = Rng::new(12);
    let arm = Arm::melarm(Side::Right).without_limits();
    let (lo, hi) = arm.wrist_reach();
    for _ in 0..2000 {
        let dir = wrist_target(&mut rng, &arm).normalize();
        for r in [
            hi,
            hi * (1.0 - 1e-12),
            hi * (1.0 - 1e-9),
            hi * (1.0 - 1e-6),
            lo,
            lo * (1.0 + 1e-9),
            lo * (1.0 + 1e-6),
        ] {
            let w = dir * r;
            let k = rng.rotation();
            let sol = ik(&arm, Target::Wrist, &w, &k, Swivel::Lowest).unwrap();
            let p = fk(&arm, &sol.q).unwrap();
            assert!((p.wrist - w).norm() < 1e-9, "r = {r}");
            assert!(rot_err(&p.hand_rotation, &k) < 1e-9);
        }
        // Just outside: refused with the distances.
        let e = lowest_elbow(&arm, &(dir * hi * (1.0 + 1e-9))).unwrap_err();
        assert!(matches!(e, Error::Unreachable { max, .. } if (max - hi).abs() < 1e-15));
        let e = lowest_elbow(&arm, &(dir * lo * (1.0 - 1e-9))).unwrap_err();
        assert!(matches!(e, Error::Unreachable { .. }));
    }
}

#[test]
fn lowest_elbow_is_the_lowest_point_of_the_circle() {
    let mut rng = Rng::new(13);
    let arm = Arm::melarm(Side::Right).without_limits();
    for _ in 0..300 {
        let w = wrist_target(&mut rng, &arm);
        let c = elbow_circle(&arm, &w).unwrap();
        let sol = lowest_elbow(&arm, &w).unwrap();
        let e = sol.elbow;
        // Eq 7: the lowest elbow lies in the vertical plane through S and W.
        assert!((e.x * w.y - e.y * w.x).abs() < 1e-12);
        assert!((e.norm() - 0.630).abs() < 1e-12);
        assert!(((e - w).norm() - 0.550).abs() < 1e-12);
        let mut lowest = f64::INFINITY;
        for k in 0..3600 {
            let p = c.point(k as f64 * 2.0 * PI / 3600.0);
            assert!((p.norm() - 0.630).abs() < 1e-12 && ((p - w).norm() - 0.550).abs() < 1e-12);
            lowest = lowest.min(p.z);
        }
        assert!(
            e.z <= lowest + 1e-15,
            "sampled circle point lower than the lowest elbow"
        );
    }
}

#[test]
fn paper_closed_form_matches() {
    // Eq 8 written out, with its misprinted coefficients corrected (the
    // corrected equation is in docs/paper.md).
    let arm = Arm::melarm(Side::Right).without_limits();
    let (l1, l2) = (0.630, 0.550);
    let mut rng = Rng::new(14);
    for _ in 0..1000 {
        let w = wrist_target(&mut rng, &arm);
        let r2 = w.norm_squared();
        let r = (w.x * w.x + w.y * w.y).sqrt();
        let delta = (r2 + l1 * l1 - l2 * l2) / 2.0;
        let d = (r2 * l1 * l1 - delta * delta).max(0.0).sqrt();
        let rho = (delta * r + d * w.z) / r2;
        let ze = (delta * w.z - d * r) / r2;
        let e = Vec3::new(rho * w.x / r, rho * w.y / r, ze);
        let sol = lowest_elbow(&arm, &w).unwrap();
        assert!((sol.elbow - e).norm() < 1e-7, "{:?} vs {:?}", sol.elbow, e);
        let t = sol.angles;
        assert!((t[1].sin() + e.x / l1).abs() < 1e-7); // sin t2 = -x_e / l1
        assert!((t[0].tan() + e.y / e.z).abs() < 1e-6 * (1.0 + t[0].tan().abs())); // tan t1 = -y_e / z_e
        let c4 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        assert!((t[3].cos() - c4).abs() < 1e-9);
        // The printed sin t3 formula, right up to the quadrant.
        let s3 = ((e.x - w.x) / l2 - t[1].sin() * t[3].cos()) / (t[1].cos() * t[3].sin());
        if t[3].sin().abs() > 1e-3 {
            assert!((t[2].sin() - s3).abs() < 1e-6);
        }
    }
}

#[test]
fn swivel_family_keeps_the_wrist_and_raises_the_elbow() {
    let mut rng = Rng::new(15);
    let arm = Arm::melarm(Side::Right).without_limits();
    let k = Mat3::identity();
    for _ in 0..300 {
        let w = wrist_target(&mut rng, &arm);
        let base = ik(&arm, Target::Wrist, &w, &k, Swivel::Lowest).unwrap();
        let u0 = potential_energy(&arm, &base.q).unwrap();
        let mut last = base.elbow.z;
        for s in 1..=36 {
            let phi = s as f64 * 5.0 * DEG;
            for sign in [1.0, -1.0] {
                let sol = ik(&arm, Target::Wrist, &w, &k, Swivel::Angle(sign * phi)).unwrap();
                let p = fk(&arm, &sol.q).unwrap();
                assert!((p.wrist - w).norm() < 1e-9);
                assert!((p.elbow - sol.elbow).norm() < 1e-9);
                assert!(potential_energy(&arm, &sol.q).unwrap() >= u0 - 1e-9);
            }
            let z = ik_wrist(&arm, &w, Swivel::Angle(phi)).unwrap().elbow.z;
            assert!(z >= last - 1e-12, "elbow height grows with |phi|");
            last = z;
        }
    }
}

#[test]
fn left_swivel_is_the_mirror_of_the_right() {
    let mut rng = Rng::new(16);
    let right = Arm::melarm(Side::Right).without_limits();
    let left = right.with_side(Side::Left);
    for _ in 0..500 {
        let w = wrist_target(&mut rng, &right);
        let k = rng.rotation();
        let phi = rng.range(-PI, PI);
        let sr = ik(&right, Target::Wrist, &w, &k, Swivel::Angle(phi)).unwrap();
        let sl = ik(
            &left,
            Target::Wrist,
            &melarm_core::mirror_vector(&w),
            &melarm_core::mirror_rotation(&k),
            Swivel::Angle(phi),
        )
        .unwrap();
        assert!(
            (sr.q - sl.q).norm() < 1e-12,
            "same angles for the mirrored target"
        );
        assert!((melarm_core::mirror_vector(&sr.elbow) - sl.elbow).norm() < 1e-12);
    }
}

#[test]
fn branch_rule_prefers_the_branch_inside_the_limits() {
    let arm = Arm::melarm(Side::Right);
    let free = arm.without_limits();
    let mut rng = Rng::new(17);
    let (mut flipped, mut plain) = (0, 0);
    for _ in 0..20000 {
        let q = rng.joints_in(&JointLimits::MELARM);
        let w = fk(&arm, &q).unwrap().wrist;
        let Ok(phi_sol) = ik_wrist(&free, &w, Swivel::Lowest) else {
            continue;
        };
        let t = phi_sol.angles;
        let other = [t[0], t[1], melarm_wrap(t[2] + PI), -t[3]];
        let inside = |a: [f64; 4]| {
            (0..4).all(|j| {
                JointLimits::MELARM.lower[j] <= a[j] && a[j] <= JointLimits::MELARM.upper[j]
            })
        };
        let a = [t[0], t[1], t[2], t[3]];
        match ik_wrist(&arm, &w, Swivel::Lowest) {
            Ok(s) => {
                let got = [s.angles[0], s.angles[1], s.angles[2], s.angles[3]];
                if inside(a) {
                    assert_eq!(got, a);
                    plain += 1;
                } else {
                    assert!(inside(other));
                    assert!((got[2] - other[2]).abs() < 1e-12 && (got[3] - other[3]).abs() < 1e-12);
                    flipped += 1;
                }
            }
            Err(Error::JointLimit { joint, .. }) => {
                assert!(!inside(a) && !inside(other));
                assert!((1..=4).contains(&joint));
            }
            Err(e) => panic!("{e}"),
        }
    }
    assert!(
        plain > 100 && flipped > 100,
        "both branches exercised: {plain} {flipped}"
    );
}

fn melarm_wrap(a: f64) -> f64 {
    if a > PI {
        a - 2.0 * PI
    } else if a <= -PI {
        a + 2.0 * PI
    } else {
        a
    }
}

#[test]
fn lowest_feasible_elbow_is_feasible_and_lowest() {
    let arm = Arm::melarm(Side::Right);
    let mut rng = Rng::new(18);
    let (mut solved, mut moved) = (0, 0);
    for _ in 0..400 {
        // Targets from random feasible postures: a feasible swivel exists.
        let q = rng.joints_in(&JointLimits::MELARM);
        let pose = fk(&arm, &q).unwrap();
        let (w, k) = (pose.wrist, pose.hand_rotation);
        match ik(&arm, Target::Wrist, &w, &k, Swivel::LOWEST_FEASIBLE) {
            Ok(sol) => {
                solved += 1;
                assert!(melarm_core::within_limits(&arm, &sol.q));
                let p = fk(&arm, &sol.q).unwrap();
                assert!((p.wrist - w).norm() < 1e-9 && rot_err(&p.hand_rotation, &k) < 1e-9);
                if sol.swivel != 0.0 {
                    moved += 1;
                }
                let u = potential_energy(&arm, &sol.q).unwrap();
                // No sampled feasible swivel is lower.
                for s in 0..720 {
                    let phi = -PI + s as f64 * PI / 360.0;
                    if let Ok(other) = ik(&arm, Target::Wrist, &w, &k, Swivel::Angle(phi)) {
                        assert!(
                            potential_energy(&arm, &other.q).unwrap() >= u - 1e-9,
                            "phi {phi}"
                        );
                    }
                }
                let phi = lowest_feasible_swivel(&arm, &w, Some(&k), 0.0).unwrap();
                assert_eq!(phi, sol.swivel);
            }
            // The set is exact: a posture drawn inside the limits always
            // has a feasible swivel (regression: the 1-degree grid search
            // missed narrow arcs).
            Err(e) => panic!("{q:?}: {e}"),
        }
    }
    assert!(
        solved == 400 && moved > 50,
        "solved {solved}, moved {moved}"
    );
}

#[test]
fn no_feasible_swivel_names_the_binding_limit() {
    // Wrist far behind and below: no swivel keeps t1 >= -30 degrees.
    let arm = Arm::melarm(Side::Right);
    let w = Vec3::new(0.0, -1.0, -0.3);
    match ik_wrist(&arm, &w, Swivel::LOWEST_FEASIBLE) {
        Err(Error::JointLimit {
            joint,
            value,
            min,
            max,
        }) => {
            assert!((1..=4).contains(&joint));
            assert!(value < min || value > max);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn wrist_on_the_shoulder_vertical_takes_the_forward_plane() {
    let arm = Arm::melarm(Side::Right).without_limits();
    for z in [-1.1, -0.5, 0.5, 1.0] {
        let w = Vec3::new(0.0, 0.0, z);
        let sol = lowest_elbow(&arm, &w).unwrap();
        let p = fk(&arm, &q4(&sol.angles, [0.0; 3])).unwrap();
        assert!((p.wrist - w).norm() < 1e-12);
        assert!(sol.elbow.x.abs() < 1e-12, "elbow in the sagittal plane");
        // Continuous with wrists approaching from the front.
        let near = lowest_elbow(&arm, &Vec3::new(0.0, 1e-7, z)).unwrap();
        assert!((near.elbow - sol.elbow).norm() < 1e-6);
    }
}

#[test]
fn straight_arm_and_gimbal_are_exact() {
    let arm = Arm::melarm(Side::Right).without_limits();
    let mut rng = Rng::new(19);
    for _ in 0..200 {
        // Straight arm: on the outer boundary, t3 free -> 0.
        let dir = wrist_target(&mut rng, &arm).normalize();
        let w = dir * 1.18;
        let k = rng.rotation();
        let sol = ik(&arm, Target::Wrist, &w, &k, Swivel::Lowest).unwrap();
        // Rounding may leave the wrist a hair inside the sphere, so t4 is tiny
        // rather than zero and t3 is whatever makes that exact.
        assert!(sol.q[3].abs() < 1e-6);
        let p = fk(&arm, &sol.q).unwrap();
        assert!((p.wrist - w).norm() < 1e-9 && rot_err(&p.hand_rotation, &k) < 1e-9);
        // Gimbal: t6 = +/-90 degrees exactly, and close to it.
        for t6 in [
            FRAC_PI_2,
            -FRAC_PI_2,
            FRAC_PI_2 - 1e-9,
            FRAC_PI_2 - 1e-6,
            -FRAC_PI_2 + 1e-8,
        ] {
            let mut q = rng.joints_any();
            q[5] = t6;
            let pose = fk(&arm, &q).unwrap();
            let angles = hand_angles(&arm, &pose.wrist_rotation, &pose.hand_rotation).unwrap();
            let q2 = Joints::from([q[0], q[1], q[2], q[3], angles[0], angles[1], angles[2]]);
            let p2 = fk(&arm, &q2).unwrap();
            assert!(
                rot_err(&p2.hand_rotation, &pose.hand_rotation) < 1e-12,
                "t6 = {t6}"
            );
            if t6.abs() == FRAC_PI_2 {
                assert_eq!(angles[2], 0.0, "at the gimbal t7 = 0");
            }
        }
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let arm = Arm::melarm(Side::Right);
    let k = Mat3::identity();
    for bad in [f64::NAN, f64::INFINITY, -f64::INFINITY] {
        let w = Vec3::new(bad, 0.5, -0.8);
        assert!(matches!(
            lowest_elbow(&arm, &w),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            ik(&arm, Target::Hand, &w, &k, Swivel::Lowest),
            Err(Error::NonFinite { .. })
        ));
        let mut kb = k;
        kb[(1, 2)] = bad;
        assert!(matches!(
            ik(
                &arm,
                Target::Hand,
                &Vec3::new(0.1, 0.5, -0.8),
                &kb,
                Swivel::Lowest
            ),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            ik_wrist(&arm, &Vec3::new(0.1, 0.5, -0.8), Swivel::Angle(bad)),
            Err(Error::NonFinite { .. })
        ));
    }
    // Zero vector: inside the inner radius |l1 - l2| = 0.08 m.
    assert!(matches!(
        lowest_elbow(&arm, &Vec3::zeros()),
        Err(Error::Unreachable { .. })
    ));
    // Huge: unreachable, with the true distance.
    match lowest_elbow(&arm, &Vec3::new(1e300, 1e300, 0.0)) {
        Err(Error::Unreachable { distance, .. }) => {
            assert!(distance.is_finite() && distance > 1e300)
        }
        other => panic!("{other:?}"),
    }
    // Not a rotation: a scaled matrix and a reflection.
    assert!(matches!(
        ik(
            &arm,
            Target::Hand,
            &Vec3::new(0.1, 0.5, -0.8),
            &(k * 1.1),
            Swivel::Lowest
        ),
        Err(Error::NotARotation { .. })
    ));
    let refl = Mat3::from_diagonal(&Vec3::new(-1.0, 1.0, 1.0));
    assert!(matches!(
        ik(
            &arm,
            Target::Hand,
            &Vec3::new(0.1, 0.5, -0.8),
            &refl,
            Swivel::Lowest
        ),
        Err(Error::NotARotation { .. })
    ));
    // Equal links: the wrist at the shoulder is singular.
    let eq = Arm::new(ArmParams {
        lengths: [0.5, 0.5, 0.3],
        ..ArmParams::melarm(Side::Right)
    })
    .unwrap();
    assert_eq!(
        lowest_elbow(&eq, &Vec3::zeros()),
        Err(Error::Singular {
            kind: Singularity::WristAtShoulder
        })
    );
}

#[test]
fn invalid_parameters_are_refused() {
    let base = ArmParams::melarm(Side::Right);
    let cases = [
        ArmParams {
            lengths: [0.0, 0.55, 0.3],
            ..base
        },
        ArmParams {
            lengths: [f64::NAN, 0.55, 0.3],
            ..base
        },
        ArmParams {
            masses: [-1.0, 18.0, 3.0],
            ..base
        },
        ArmParams {
            com_ratios: [0.5, 1.5, 0.5],
            ..base
        },
        ArmParams {
            rates: [0.0; 7],
            ..base
        },
        ArmParams {
            gravity: f64::INFINITY,
            ..base
        },
        ArmParams {
            limits: Some(JointLimits {
                lower: [1.0; 7],
                upper: [0.0; 7],
            }),
            ..base
        },
    ];
    for p in cases {
        assert!(
            matches!(Arm::new(p), Err(Error::InvalidParameter { .. })),
            "{p:?}"
        );
    }
    assert_eq!(Arm::new(base).unwrap(), Arm::melarm(Side::Right));
}

#[test]
fn table1_reach_band() {
    // Table 1's t4 limit (+/-60 degrees) keeps the wrist 1.02 m to 1.18 m
    // from the shoulder, so the lowest elbow within limits fails inside
    // that sphere.
    let arm = Arm::melarm(Side::Right);
    let e = ik_wrist(&arm, &Vec3::new(0.0, 0.3, -0.8), Swivel::Lowest).unwrap_err();
    assert!(matches!(e, Error::JointLimit { joint: 4, .. }), "{e:?}");
}

/// Regression (adversarial harness): a matrix of finite but huge entries
/// made the rotation check's determinant `inf - inf = NaN`, a NaN field in
/// `NotARotation`; it is now a number or an infinity.
#[test]
fn a_huge_matrix_is_not_a_rotation_with_a_determinant_not_nan() {
    let arm = Arm::melarm(Side::Right);
    let r = melarm_core::rot_x(0.3) * melarm_core::rot_y(0.4) * melarm_core::rot_z(0.5);
    for huge in [r * 1e300, -r * 1e300, r * f64::MAX] {
        let w = Vec3::new(0.1, 0.5, -0.8);
        for res in [
            hand_angles(&arm, &huge, &r).map(|_| ()),
            hand_angles(&arm, &r, &huge).map(|_| ()),
            ik(&arm, Target::Wrist, &w, &huge, Swivel::Lowest).map(|_| ()),
        ] {
            match res {
                Err(Error::NotARotation {
                    orthogonality_error,
                    determinant,
                    ..
                }) => assert!(
                    !orthogonality_error.is_nan() && !determinant.is_nan(),
                    "{orthogonality_error} {determinant}"
                ),
                other => panic!("{other:?}"),
            }
        }
    }
}

/// Regression (adversarial harness): `lowest_feasible_swivel` did not check
/// its hand rotation, so a NaN or non-orthogonal matrix gave an answer (or
/// a `JointLimit` with nonsense values) instead of the documented errors
/// of `hand_angles`.
#[test]
fn lowest_feasible_swivel_checks_the_hand_rotation() {
    let w = Vec3::new(0.1, 0.6, -0.9);
    for arm in [
        Arm::melarm(Side::Right),
        Arm::melarm(Side::Left).without_limits(),
    ] {
        let nan = Mat3::from_element(f64::NAN);
        assert_eq!(
            lowest_feasible_swivel(&arm, &w, Some(&nan), 0.0),
            Err(Error::NonFinite { what: "rotation" })
        );
        for bad in [Mat3::identity() * 2.0, -Mat3::identity(), Mat3::zeros()] {
            assert!(matches!(
                lowest_feasible_swivel(&arm, &w, Some(&bad), 0.0),
                Err(Error::NotARotation { .. })
            ));
        }
        assert!(lowest_feasible_swivel(&arm, &w, Some(&Mat3::identity()), 0.0).is_ok());
    }
}

/// Regression (adversarial harness): with equal (or nearly equal) links the
/// elbow circle of a wrist next to the shoulder lost `R` against `l1`
/// (`(R + l2) - l1`, `(R^2 + l1^2) - l2^2`): for R = 1e-12 m its radius was
/// off by 1e-5 m, and IK missed the wrist by that much without an error.
#[test]
fn equal_links_wrist_next_to_the_shoulder_is_exact() {
    for side in [Side::Right, Side::Left] {
        let arm = Arm::new(ArmParams {
            lengths: [0.5, 0.5, 0.2],
            limits: None,
            ..ArmParams::melarm(side)
        })
        .unwrap();
        for w in [
            Vec3::new(0.0, 0.0, -1.0000000000000004e-12),
            Vec3::new(
                -3.272380474379887e-13,
                -7.587959614467519e-13,
                5.631553508589557e-13,
            ),
            Vec3::new(2e-10, -1e-9, 3e-10),
            Vec3::new(0.0, 3e-8, 0.0),
        ] {
            let c = elbow_circle(&arm, &w).unwrap();
            for phi in [0.0, 1.0, -2.5] {
                let e = c.point(phi);
                assert!((e.norm() - 0.5).abs() < 1e-15, "{w:?}: |e| = {}", e.norm());
                assert!(((w - e).norm() - 0.5).abs() < 1e-15, "{w:?}");
            }
            let sol = ik_wrist(&arm, &w, Swivel::Angle(0.7)).unwrap();
            let a = sol.angles;
            let q = Joints::from([a[0], a[1], a[2], a[3], 0.0, 0.0, 0.0]);
            let err = (fk(&arm, &q).unwrap().wrist - w).norm();
            assert!(err < 1e-15, "{w:?}: the wrist missed by {err:e}");
        }
    }
}
