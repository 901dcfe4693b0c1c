//! The default transfer succeeds: the box within 1 cm of the goal, tilted
//! less than 3 degrees; the log is complete and free of NaN.
use melarm_sim::{Phase, TransferConfig, log_columns, simulate_transfer};

#[test]
fn default_transfer_succeeds() {
    let cfg = TransferConfig::default();
    let out = simulate_transfer(&cfg).expect("default transfer runs");
    let s = &out.summary;
    assert!(s.success, "{s:#?}");
    assert_eq!(s.phase_reached, Phase::Done);
    assert!(s.failure_reason.is_none());
    assert!(
        s.box_goal_error_m < 0.01,
        "box {} m from the goal",
        s.box_goal_error_m
    );
    assert!(s.box_tilt_max_deg < 3.0, "tilt {} deg", s.box_tilt_max_deg);
    // Statically indeterminate, but the correction keeps the split near
    // half: the half the slave *estimates*, through its own model (5 % off
    // on masses) and biased sensors, so the true split lands within 0.15 of
    // it (0.40 on seed 0: the model error's 10 N or so on a 49 N share);
    // the ideal robot's within 0.05.
    assert!(
        (s.slave_load_share_mean - 0.5).abs() < 0.15,
        "{}",
        s.slave_load_share_mean
    );
    let ideal = simulate_transfer(&TransferConfig::ideal()).unwrap().summary;
    assert!(ideal.success);
    assert!(
        (ideal.slave_load_share_mean - 0.5).abs() < 0.05,
        "{}",
        ideal.slave_load_share_mean
    );
    assert_eq!(out.log.names, log_columns());
    let rows = out.log.rows();
    assert_eq!(rows, s.log_rows);
    assert!(rows > 100);
    let phases = out.log.column("phase").unwrap().to_vec();
    let held: Vec<bool> = phases.iter().map(|p| (2.0..=3.0).contains(p)).collect();
    for (name, c) in out.log.names.iter().zip(&out.log.columns) {
        assert_eq!(c.len(), rows, "column {name}");
        if name.starts_with("force_est") {
            // The slave's force estimate is logged only while the box is
            // held (and well conditioned): NaN, not a huge number, before
            // (regression: -74,428 N near the singular start posture).
            // While held it is a static estimate read through a moving
            // arm: when the box touches down on the table the arms, fed
            // forward for its weight, spring up and the estimate swings to
            // about 450 N for a tick or two (seed 0).
            for (v, h) in c.iter().zip(&held) {
                assert_eq!(v.is_finite(), *h, "column {name}: {v}");
                assert!(v.abs() < 1000.0 || v.is_nan(), "column {name}: {v}");
            }
        } else if name == "force_cond" {
            assert!(
                c.iter()
                    .zip(&held)
                    .all(|(v, h)| !h || (*v >= 1.0 && *v < 1e3))
            );
        } else {
            assert!(
                c.iter().all(|v| v.is_finite()),
                "non-finite value in column {name}"
            );
        }
    }
    // Every phase appears in order.
    let phases = out.log.column("phase").unwrap();
    assert!(phases.windows(2).all(|w| w[0] <= w[1]));
    for p in 0..=4 {
        assert!(phases.contains(&(p as f64)), "phase {p} missing");
    }
}
