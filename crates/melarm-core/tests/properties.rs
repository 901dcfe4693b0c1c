//! Property tests over the joint ranges (proptest).

use std::f64::consts::PI;

use melarm_core::{
    Arm, JointLimits, Joints, Side, Swivel, Target, estimate_force, external_torques, fk,
    gravity_torques, ik, jacobian,
};
use proptest::prelude::*;

fn joints_in_limits() -> impl Strategy<Value = Joints> {
    let l = JointLimits::MELARM;
    (
        l.lower[0]..=l.upper[0],
        l.lower[1]..=l.upper[1],
        l.lower[2]..=l.upper[2],
        l.lower[3]..=l.upper[3],
        l.lower[4]..=l.upper[4],
        l.lower[5]..=l.upper[5],
        l.lower[6]..=l.upper[6],
    )
        .prop_map(|(a, b, c, d, e, f, g)| Joints::from([a, b, c, d, e, f, g]))
}

fn side() -> impl Strategy<Value = Side> {
    prop_oneof![Just(Side::Right), Just(Side::Left)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// FK then IK at the posture's own swivel gives back a posture with the
    /// same hand pose (the angles may take the other branch).
    #[test]
    fn fk_then_ik_round_trip(q in joints_in_limits(), side in side()) {
        let arm = Arm::melarm(side).without_limits();
        let pose = fk(&arm, &q).unwrap();
        let sol = ik(&arm, Target::Hand, &pose.hand, &pose.hand_rotation, Swivel::Lowest).unwrap();
        let back = fk(&arm, &sol.q).unwrap();
        prop_assert!((back.hand - pose.hand).norm() < 1e-9);
        prop_assert!((back.hand_rotation - pose.hand_rotation).amax() < 1e-9);
    }

    /// With the limits on, whatever IK returns is within them; from a
    /// posture inside the limits the lowest feasible and the nearest
    /// elbows always exist (the set is exact), and nearest seeded with the
    /// posture finds it again.
    #[test]
    fn ik_solutions_respect_the_limits(q in joints_in_limits(), side in side()) {
        let arm = Arm::melarm(side);
        let pose = fk(&arm, &q).unwrap();
        if let Ok(sol) = ik(&arm, Target::Hand, &pose.hand, &pose.hand_rotation, Swivel::Lowest) {
            prop_assert!(melarm_core::within_limits(&arm, &sol.q));
        }
        for swivel in [Swivel::LOWEST_FEASIBLE, Swivel::nearest(q)] {
            let sol = ik(&arm, Target::Hand, &pose.hand, &pose.hand_rotation, swivel);
            prop_assert!(sol.is_ok(), "{:?}", sol);
            let sol = sol.unwrap();
            prop_assert!(melarm_core::within_limits(&arm, &sol.q));
            let back = fk(&arm, &sol.q).unwrap();
            prop_assert!((back.hand - pose.hand).norm() < 1e-9);
        }
        let near = ik(&arm, Target::Hand, &pose.hand, &pose.hand_rotation, Swivel::nearest(q)).unwrap();
        prop_assert!((near.q - q).amax() < 1e-6, "{:?} vs {:?}", near.q, q);
    }

    /// The torque maps are linear in the masses and the force, and the
    /// force estimate inverts them.
    #[test]
    fn statics_identities(q in joints_in_limits(), fx in -200.0..200.0f64, fy in -200.0..200.0f64, fz in -200.0..200.0f64, side in side()) {
        let arm = Arm::melarm(side);
        let f = melarm_core::Vec3::new(fx, fy, fz);
        let t = external_torques(&arm, &q, &f).unwrap();
        prop_assert!((t - jacobian(&arm, &q).unwrap().transpose() * f).amax() < 1e-10);
        let tau = gravity_torques(&arm, &q).unwrap() + t;
        let est = estimate_force(&arm, &q, &tau).unwrap();
        prop_assert!((est.force - f).norm() < 1e-10 * est.condition.max(1.0) * 1e3);
    }

    /// Angles come back in (-pi, pi].
    #[test]
    fn ik_angles_are_wrapped(q in joints_in_limits(), phi in -PI..PI) {
        let arm = Arm::melarm(Side::Right).without_limits();
        let pose = fk(&arm, &q).unwrap();
        let sol = ik(&arm, Target::Wrist, &pose.wrist, &pose.hand_rotation, Swivel::Angle(phi)).unwrap();
        prop_assert!(sol.q.iter().all(|a| *a > -PI && *a <= PI));
    }
}
