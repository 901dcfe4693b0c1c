//! The dual-arm pieces of the core's `transfer` module: Eq 26 as a rigid
//! transform between the two shoulder frames and the guarded Eq 27 secant
//! correction.

mod common;

use std::f64::consts::FRAC_PI_4;

use common::{Rng, rot_err};
use melarm_core::transfer::{
    BoxPose, DualArm, Grasp, SecantGuard, box_from_left_hand, grasp_targets,
    right_point_in_left_frame, secant_correction,
};
use melarm_core::{Arm, Error, Mat3, Side, Swivel, Target, Vec3, fk, ik};

#[test]
fn grasp_targets_are_symmetric_and_invertible() {
    let arms = DualArm::with_separation(0.8);
    let grasp = Grasp::pointing(0.40, FRAC_PI_4);
    let mut rng = Rng::new(30);
    for _ in 0..200 {
        let pose = BoxPose {
            center: Vec3::new(
                rng.range(-0.6, -0.2),
                rng.range(0.1, 0.8),
                rng.range(-1.3, -1.1),
            ),
            rotation: rng.rotation(),
        };
        let t = grasp_targets(&arms, &grasp, &pose);
        // The prehension points are l0 apart, in S.
        let left_in_s = arms.left_to_right(&t.left_position);
        assert!(((t.right_position - left_in_s).norm() - 0.40).abs() < 1e-12);
        // Eq 26: the right point seen from the left hand through the box.
        let r = right_point_in_left_frame(&grasp, &t.left_position, &t.left_rotation);
        assert!((r - arms.right_to_left(&t.right_position)).norm() < 1e-12);
        // Back to the box.
        let b = box_from_left_hand(&arms, &grasp, &t.left_position, &t.left_rotation);
        assert!((b.center - pose.center).norm() < 1e-12);
        assert!(rot_err(&b.rotation, &pose.rotation) < 1e-12);
    }
    // A box centred between the shoulders: the two hand targets are mirror
    // images, each in its own shoulder frame.
    let pose = BoxPose {
        center: Vec3::new(-0.4, 0.45, -1.2),
        rotation: Mat3::identity(),
    };
    let t = grasp_targets(&arms, &grasp, &pose);
    assert!((t.left_position - melarm_core::mirror_vector(&t.right_position)).norm() < 1e-12);
    assert!(
        rot_err(
            &t.left_rotation,
            &melarm_core::mirror_rotation(&t.right_rotation)
        ) < 1e-12
    );
}

#[test]
fn the_45_degree_band_is_reachable_by_both_arms_within_limits() {
    // The transfer's set-up (shoulders 0.8 m apart, box 0.40 m, hands
    // forward and down at 45 degrees): both arms solvable within all seven
    // limits for box centres around y = 0.1..0.8 m, z = -1.1..-1.3 m.
    let arms = DualArm::with_separation(0.8);
    let grasp = Grasp::pointing(0.40, FRAC_PI_4);
    let (right, left) = (Arm::melarm(Side::Right), Arm::melarm(Side::Left));
    // The feasible set is a diagonal band: the wrist must stay 1.02 m to
    // 1.18 m from the shoulder (t4 within +/-60 degrees).
    let band = [
        (0.2, -1.25),
        (0.3, -1.3),
        (0.4, -1.2),
        (0.5, -1.25),
        (0.6, -1.15),
        (0.7, -1.1),
        (0.8, -1.15),
    ];
    for (y, z) in band {
        let pose = BoxPose {
            center: Vec3::new(-0.4, y, z),
            rotation: Mat3::identity(),
        };
        let t = grasp_targets(&arms, &grasp, &pose);
        let sr = ik(
            &right,
            Target::Hand,
            &t.right_position,
            &t.right_rotation,
            Swivel::LOWEST_FEASIBLE,
        )
        .unwrap();
        let sl = ik(
            &left,
            Target::Hand,
            &t.left_position,
            &t.left_rotation,
            Swivel::LOWEST_FEASIBLE,
        )
        .unwrap();
        // Mirror-symmetric box, mirror-symmetric postures: the same angles.
        assert!((sr.q - sl.q).amax() < 1e-9);
        assert!((fk(&right, &sr.q).unwrap().hand - t.right_position).norm() < 1e-9);
        assert!((fk(&left, &sl.q).unwrap().hand - t.left_position).norm() < 1e-9);
    }
    // Too close to the shoulders: the elbow would have to bend past 60 degrees.
    let pose = BoxPose {
        center: Vec3::new(-0.4, 0.2, -1.1),
        rotation: Mat3::identity(),
    };
    let t = grasp_targets(&arms, &grasp, &pose);
    let e = ik(
        &right,
        Target::Hand,
        &t.right_position,
        &t.right_rotation,
        Swivel::LOWEST_FEASIBLE,
    )
    .unwrap_err();
    assert!(matches!(e, Error::JointLimit { joint: 4, .. }), "{e:?}");
}

#[test]
fn secant_finds_a_linear_springs_zero_in_one_step() {
    // F = -k (p - p*) on each axis: the secant is exact for a linear spring.
    let guard = SecantGuard {
        max_step: 1.0,
        ..SecantGuard::default()
    };
    let k = Vec3::new(2e4, 5e4, 1e5);
    let target = Vec3::new(0.004, -0.003, 0.002);
    let force = |p: &Vec3| -k.component_mul(&(p - target));
    let mut p = Vec3::zeros();
    let mut f_prev = force(&p);
    // First step: the compliance fallback (no previous correction).
    let mut d = secant_correction(&guard, &f_prev, &f_prev, &Vec3::zeros()).unwrap();
    p += d;
    let f = force(&p);
    d = secant_correction(&guard, &f, &f_prev, &d).unwrap();
    p += d;
    f_prev = f;
    assert!((p - target).norm() < 1e-12, "{p:?}");
    assert!(force(&p).norm() < 1e-6);
    let _ = f_prev;
}

#[test]
fn secant_guards() {
    let g = SecantGuard::default();
    // Vanishing force change: the compliance step, not a division by ~0.
    let f = Vec3::new(5.0, -8.0, 12.0);
    let d = secant_correction(&g, &f, &(f + Vec3::repeat(1e-9)), &Vec3::repeat(0.001)).unwrap();
    assert!((d - f * g.compliance).norm() < 1e-15);
    // Unphysical stiffness sign (noise): compliance step.
    let d = secant_correction(
        &g,
        &Vec3::new(10.0, 0.0, 0.0),
        &Vec3::new(5.0, 0.0, 0.0),
        &Vec3::new(0.001, 0.0, 0.0),
    )
    .unwrap();
    assert!((d.x - 10.0 * g.compliance).abs() < 1e-15);
    // A huge secant step is clamped.
    let d = secant_correction(
        &g,
        &Vec3::new(1000.0, 0.0, 0.0),
        &Vec3::new(1001.0, 0.0, 0.0),
        &Vec3::new(0.001, 0.0, 0.0),
    )
    .unwrap();
    assert_eq!(d.x, g.max_step);
    // Inside the deadband: nothing.
    let d = secant_correction(
        &g,
        &Vec3::new(0.5, -0.5, 0.9),
        &Vec3::zeros(),
        &Vec3::repeat(0.001),
    )
    .unwrap();
    assert_eq!(d, Vec3::zeros());
    // Non-finite inputs and guards.
    assert!(matches!(
        secant_correction(
            &g,
            &Vec3::new(f64::NAN, 0.0, 0.0),
            &Vec3::zeros(),
            &Vec3::zeros()
        ),
        Err(Error::NonFinite { .. })
    ));
    let bad = SecantGuard {
        max_step: -1.0,
        ..g
    };
    assert!(matches!(
        secant_correction(&bad, &Vec3::zeros(), &Vec3::zeros(), &Vec3::zeros()),
        Err(Error::InvalidParameter { .. })
    ));
}
