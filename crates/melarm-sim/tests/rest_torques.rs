//! The torque sensors at rest, nothing held, read melarm-core's gravity
//! torques. Measured with the default physics (720 Hz, one sub-step): the
//! largest error is 0.34 N m (on t1, 1.4e-3 of its 238 N m) at the first
//! posture, 0.014 N m at the second; the posture error is 1.2 mrad. The
//! tolerances below (0.5 N m + 2e-3 of the torque, 2 mrad) leave a margin of
//! about 2.9 on the torque and 1.6 on the posture.
use melarm_core::{Joints, Side, gravity_torques};
use melarm_sim::{TransferConfig, World, world::arm_index};

const ABS_TOL: f64 = 0.5;
const REL_TOL: f64 = 2e-3;

fn settle(q: &Joints) -> World {
    let cfg = TransferConfig::default();
    let mut w = World::new(&cfg).expect("world");
    w.set_target(Side::Right, q);
    w.set_target(Side::Left, q);
    while w.time < 8.0 {
        w.step();
    }
    w
}

#[test]
fn rest_torques_match_gravity_both_arms() {
    for q in [
        Joints::from([0.5, -0.3, 0.4, 0.6, -0.4, -0.3, 0.15]),
        Joints::from([-0.07, -0.06, 0.70, 0.82, -0.56, -0.44, 0.19]),
    ] {
        let w = settle(&q);
        for side in [Side::Right, Side::Left] {
            let qm = w.joint_angles(side);
            let t = w.transmitted_torques(side);
            let g = gravity_torques(&w.arms[arm_index(side)].model, &qm).unwrap();
            eprintln!(
                "{side:?}: largest |reading - gravity| {:.3} N m, posture error {:.2e} rad",
                (t - g).amax(),
                (qm - q).amax()
            );
            for i in 0..7 {
                let err = (t[i] - g[i]).abs();
                assert!(
                    err <= ABS_TOL + REL_TOL * g[i].abs(),
                    "{side:?} joint {}: read {} N m, gravity {} N m",
                    i + 1,
                    t[i],
                    g[i]
                );
            }
            // The posture tracks the command (gravity fed forward).
            assert!(
                (qm - q).amax() < 2e-3,
                "{side:?} posture error {:?}",
                qm - q
            );
        }
    }
}

#[test]
fn noisy_quantised_readings_stay_near_gravity() {
    let mut cfg = TransferConfig::default();
    cfg.sensors.torque_noise = 0.5;
    cfg.sensors.torque_quantum = 0.1;
    let mut w = World::new(&cfg).unwrap();
    let q = Joints::from([0.5, -0.3, 0.4, 0.6, -0.4, -0.3, 0.15]);
    w.set_target(Side::Left, &q);
    while w.time < 8.0 {
        w.step();
    }
    let g = gravity_torques(&w.arms[1].model, &w.joint_angles(Side::Left)).unwrap();
    let n = 400;
    let mut mean = Joints::zeros();
    for _ in 0..n {
        let r = w.read_torques(Side::Left);
        for v in r.iter() {
            // Quantised to multiples of 0.1 N m.
            assert!(((v / 0.1) - (v / 0.1).round()).abs() < 1e-6);
        }
        mean += r / n as f64;
    }
    // The mean of 400 readings with 0.5 N m noise lies within 0.2 N m (4 sigma
    // of the mean) plus the rest tolerance.
    assert!(
        (mean - g).amax() < 0.2 + ABS_TOL + REL_TOL * g.amax(),
        "{:?}",
        mean - g
    );
}
