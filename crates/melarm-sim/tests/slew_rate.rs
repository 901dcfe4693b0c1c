//! The servos slew each commanded angle at no more than its Table 1 rate and
//! clamp it to its range.
use melarm_core::{Joints, Side};
use melarm_sim::{TransferConfig, World};

#[test]
fn commands_respect_table1_rates_and_ranges() {
    let cfg = TransferConfig::default();
    let mut w = World::new(&cfg).unwrap();
    // Far outside every range: the target is clamped, the command slews.
    let far = Joints::from([3.0, -3.0, 3.0, -3.0, 3.0, 3.0, -3.0]);
    w.set_target(Side::Right, &far);
    let rates = w.arms[0].model.rates();
    let limits = *w.arms[0].model.limits().unwrap();
    let dt = cfg.physics.dt;
    let mut prev = w.arms[0].command;
    let mut prev_q = w.joint_angles(Side::Right);
    let mut t_prev = 0.0;
    while w.time < 12.0 {
        w.step();
        let c = w.arms[0].command;
        for i in 0..7 {
            assert!(
                (c[i] - prev[i]).abs() <= rates[i] * dt * (1.0 + 1e-9),
                "joint {} moved {} rad in one step",
                i + 1,
                c[i] - prev[i]
            );
            assert!(c[i] >= limits.lower[i] - 1e-12 && c[i] <= limits.upper[i] + 1e-12);
        }
        prev = c;
        // The measured joints follow within 10 % of the rate over 0.25 s.
        if w.time - t_prev >= 0.25 {
            let q = w.joint_angles(Side::Right);
            for i in 0..7 {
                let v = (q[i] - prev_q[i]).abs() / (w.time - t_prev);
                assert!(v <= rates[i] * 1.1, "joint {} measured at {v} rad/s", i + 1);
            }
            prev_q = q;
            t_prev = w.time;
        }
    }
    // And it got there: every joint at its clamped limit.
    let expected = Joints::from_fn(|i, _| far[i].clamp(limits.lower[i], limits.upper[i]));
    assert!((w.arms[0].command - expected).amax() < 1e-12);
}
