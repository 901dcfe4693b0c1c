//! Forward kinematics (Eqs 1-6) against an independent joint-by-joint
//! construction, and the left arm as the mirror image of the right.

mod common;

use common::{Rng, reference_fk, rot_err};
use melarm_core::{
    Arm, Error, JointLimits, Joints, Side, Vec3, fk, joint_axes, mirror_rotation, mirror_vector,
};

#[test]
fn zero_posture_hangs_straight_down() {
    let arm = Arm::melarm(Side::Right);
    let p = fk(&arm, &Joints::zeros()).unwrap();
    assert!((p.elbow - Vec3::new(0.0, 0.0, -0.630)).norm() < 1e-15);
    assert!((p.wrist - Vec3::new(0.0, 0.0, -1.180)).norm() < 1e-15);
    assert!((p.hand - Vec3::new(0.0, 0.0, -1.480)).norm() < 1e-15);
    assert!(rot_err(&p.hand_rotation, &melarm_core::Mat3::identity()) < 1e-15);
}

/// The joint angles' sign conventions in the shoulder frame (the frames and
/// signs are set out in docs/paper.md).
#[test]
fn sign_conventions_of_the_paper() {
    let arm = Arm::melarm(Side::Right);
    // Positive t1 swings the arm forward (+j).
    let p = fk(&arm, &Joints::from([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])).unwrap();
    assert!(p.hand.y > 0.1 && p.hand.x.abs() < 1e-15);
    // Negative t2 swings it outward (+i for the right arm).
    let p = fk(&arm, &Joints::from([0.0, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0])).unwrap();
    assert!(p.hand.x > 0.1);
    // ... and to -i for the left arm, in its own frame.
    let p = fk(
        &arm.with_side(Side::Left),
        &Joints::from([0.0, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0]),
    )
    .unwrap();
    assert!(p.hand.x < -0.1);
    // Positive t4 brings the forearm forward.
    let p = fk(&arm, &Joints::from([0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0])).unwrap();
    assert!(p.wrist.y > 0.1);
}

#[test]
fn fk_equals_joint_by_joint_reference() {
    let arm = Arm::melarm(Side::Right);
    let mut rng = Rng::new(1);
    for _ in 0..2000 {
        let q = rng.joints_any();
        let p = fk(&arm, &q).unwrap();
        let (ce, cw, ch, pe, pw, ph) = reference_fk(&arm, &q);
        assert!(rot_err(&p.elbow_rotation, &ce) < 1e-14);
        assert!(rot_err(&p.wrist_rotation, &cw) < 1e-14);
        assert!(rot_err(&p.hand_rotation, &ch) < 1e-14);
        assert!((p.elbow - pe).norm() < 1e-14);
        assert!((p.wrist - pw).norm() < 1e-14);
        assert!((p.hand - ph).norm() < 1e-14);
    }
}

#[test]
fn joint_axes_turn_the_chain() {
    // Turning joint i by a small angle about its axis through its point moves
    // the hand exactly as the rotation says: an independent check of
    // j1..j7 and of the points S, E, W.
    let mut rng = Rng::new(2);
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side);
        for _ in 0..200 {
            let q = rng.joints_any();
            let ax = joint_axes(&arm, &q).unwrap();
            let p0 = fk(&arm, &q).unwrap();
            for i in 0..7 {
                let h = 1e-3;
                let mut q1 = q;
                q1[i] += h;
                let p1 = fk(&arm, &q1).unwrap();
                let rot = common::axis_angle(ax.axes[i], h);
                let predicted = ax.points[i] + rot * (p0.hand - ax.points[i]);
                assert!((p1.hand - predicted).norm() < 1e-12, "joint {}", i + 1);
                let r = rot * p0.hand_rotation;
                assert!(rot_err(&p1.hand_rotation, &r) < 1e-12, "joint {}", i + 1);
                assert!((ax.axes[i].norm() - 1.0).abs() < 1e-14);
            }
        }
    }
}

#[test]
fn left_arm_is_the_mirror_image() {
    let right = Arm::melarm(Side::Right);
    let left = Arm::melarm(Side::Left);
    let mut rng = Rng::new(3);
    for _ in 0..500 {
        let q = rng.joints_in(&JointLimits::MELARM);
        let pr = fk(&right, &q).unwrap();
        let pl = fk(&left, &q).unwrap();
        assert!((pl.hand - mirror_vector(&pr.hand)).norm() < 1e-15);
        assert!((pl.elbow - mirror_vector(&pr.elbow)).norm() < 1e-15);
        assert!(rot_err(&pl.hand_rotation, &mirror_rotation(&pr.hand_rotation)) < 1e-15);
        // Equivalently: the right chain at (t1, -t2, -t3, t4, -t5, -t6, t7), mirrored.
        let qm = Joints::from([q[0], -q[1], -q[2], q[3], -q[4], -q[5], q[6]]);
        let (_, _, ch, _, _, ph) = reference_fk(&right, &qm);
        assert!((pl.hand - ph).norm() < 1e-14);
        assert!(rot_err(&pl.hand_rotation, &ch) < 1e-14);
        assert!((pl.hand_rotation.determinant() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn non_finite_angles_are_errors() {
    let arm = Arm::melarm(Side::Right);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..7 {
            let mut q = Joints::zeros();
            q[i] = bad;
            assert_eq!(fk(&arm, &q), Err(Error::NonFinite { what: "q" }));
            assert!(joint_axes(&arm, &q).is_err());
            assert!(!melarm_core::within_limits(&arm, &q));
        }
    }
    // Huge but finite angles are fine (sin and cos reduce them exactly).
    let p = fk(&arm, &Joints::from_element(1e300)).unwrap();
    assert!(p.hand.iter().all(|v| v.is_finite()));
}

#[test]
fn limits_check() {
    let arm = Arm::melarm(Side::Right);
    assert!(melarm_core::within_limits(&arm, &Joints::zeros()));
    let mut q = Joints::zeros();
    q[5] = 91.0 * common::DEG;
    assert!(matches!(
        melarm_core::check_limits(&arm, &q),
        Err(Error::JointLimit { joint: 6, .. })
    ));
    assert!(melarm_core::within_limits(&arm.without_limits(), &q));
}
