//! Batch forms equal the loop of single calls, item errors stay per item.

mod common;

use common::Rng;
use melarm_core::batch::{
    estimate_force_batch, external_torques_batch, fk_batch, gravity_torques_batch, ik_batch,
    ik_wrist_batch, jacobian_batch,
};
use melarm_core::{Arm, Error, JointLimits, Joints, Mat3, Side, Swivel, Target, Vec3};

#[test]
fn batches_equal_single_calls() {
    let arm = Arm::melarm(Side::Left);
    let mut rng = Rng::new(40);
    let n = 300;
    let mut q: Vec<Joints> = (0..n)
        .map(|_| rng.joints_in(&JointLimits::MELARM))
        .collect();
    q[7][3] = f64::NAN; // one bad item
    let forces: Vec<Vec3> = (0..n).map(|i| Vec3::new(i as f64, 1.0, -2.0)).collect();
    let mut poses = vec![Err(Error::NonFinite { what: "" }); n];
    fk_batch(&arm, &q, &mut poses).unwrap();
    let mut g = vec![Ok(Joints::zeros()); n];
    gravity_torques_batch(&arm, &q, &mut g).unwrap();
    let mut e = vec![Ok(Joints::zeros()); n];
    external_torques_batch(&arm, &q, &forces, &mut e).unwrap();
    let mut j = vec![Ok(melarm_core::Jacobian::zeros()); n];
    jacobian_batch(&arm, &q, &mut j).unwrap();
    let measured: Vec<Joints> = g
        .iter()
        .zip(&e)
        .map(|(a, b)| match (a, b) {
            (Ok(a), Ok(b)) => a + b,
            _ => Joints::zeros(),
        })
        .collect();
    let mut fe = vec![Err(Error::NonFinite { what: "" }); n];
    estimate_force_batch(&arm, &q, &measured, &mut fe).unwrap();
    for i in 0..n {
        assert_eq!(poses[i], melarm_core::fk(&arm, &q[i]));
        assert_eq!(g[i], melarm_core::gravity_torques(&arm, &q[i]));
        assert_eq!(e[i], melarm_core::external_torques(&arm, &q[i], &forces[i]));
        assert_eq!(j[i], melarm_core::jacobian(&arm, &q[i]));
        assert_eq!(
            fe[i],
            melarm_core::estimate_force(&arm, &q[i], &measured[i])
        );
    }
    assert!(poses[7].is_err() && poses[8].is_ok());

    let wrists: Vec<Vec3> = poses
        .iter()
        .map(|p| p.as_ref().map(|p| p.wrist).unwrap_or(Vec3::repeat(9.0)))
        .collect();
    let rots: Vec<Mat3> = poses
        .iter()
        .map(|p| {
            p.as_ref()
                .map(|p| p.hand_rotation)
                .unwrap_or(Mat3::identity())
        })
        .collect();
    let mut w = vec![Err(Error::NonFinite { what: "" }); n];
    ik_wrist_batch(&arm, &wrists, Swivel::LOWEST_FEASIBLE, &mut w).unwrap();
    let mut full = vec![Err(Error::NonFinite { what: "" }); n];
    ik_batch(
        &arm,
        Target::Wrist,
        &wrists,
        &rots,
        Swivel::Lowest,
        &mut full,
    )
    .unwrap();
    for i in 0..n {
        assert_eq!(
            w[i],
            melarm_core::ik_wrist(&arm, &wrists[i], Swivel::LOWEST_FEASIBLE)
        );
        assert_eq!(
            full[i],
            melarm_core::ik(&arm, Target::Wrist, &wrists[i], &rots[i], Swivel::Lowest)
        );
    }
    assert!(matches!(w[7], Err(Error::Unreachable { .. })));
}

#[test]
fn length_mismatch_is_an_error() {
    let arm = Arm::melarm(Side::Right);
    let q = vec![Joints::zeros(); 3];
    let mut out = vec![Ok(Joints::zeros()); 2];
    assert_eq!(
        gravity_torques_batch(&arm, &q, &mut out),
        Err(Error::LengthMismatch {
            what: "out",
            expected: 3,
            actual: 2
        })
    );
    let mut out3 = vec![Ok(Joints::zeros()); 3];
    assert!(matches!(
        external_torques_batch(&arm, &q, &[Vec3::zeros()], &mut out3),
        Err(Error::LengthMismatch { what: "forces", .. })
    ));
}

/// Regression (adversarial harness): `ik_path` subdivides a large step
/// through interpolated poses, and an interpolated pose outside the reach
/// (or the limits) failed the item with the midpoint's error, though the
/// item itself solves: here the straight line from one side of the
/// shoulder to the other passes through the unreachable hole around it.
#[test]
fn a_path_item_survives_an_unreachable_midpoint() {
    let arm = Arm::melarm(Side::Right).without_limits();
    let p = [Vec3::new(0.1, 0.0, -0.05), Vec3::new(-0.1, 0.0, -0.05)];
    let k = [Mat3::identity(); 2];
    let mut out = vec![Err(Error::NonFinite { what: "" }); 2];
    melarm_core::batch::ik_path(&arm, Target::Wrist, &p, &k, &Joints::zeros(), &mut out).unwrap();
    let first = out[0].unwrap_or_else(|e| panic!("{e}"));
    let second = out[1].unwrap_or_else(|e| panic!("the second item failed: {e}"));
    assert!(second.split, "the jump is reported");
    let single =
        melarm_core::ik(&arm, Target::Wrist, &p[1], &k[1], Swivel::nearest(first.q)).unwrap();
    assert_eq!(second.q, single.q);
    assert!((melarm_core::fk(&arm, &second.q).unwrap().wrist - p[1]).norm() < 1e-12);
}
