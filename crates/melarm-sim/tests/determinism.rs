//! Same configuration and seed: the same summary (wall-clock fields aside)
//! and the same log, bit for bit, noise and calibration error included.
use melarm_sim::{SlaveMode, TransferConfig, simulate_transfer};

#[test]
fn same_seed_same_summary_and_log() {
    let mut cfg = TransferConfig::default();
    cfg.slave.mode = SlaveMode::Secant;
    cfg.calibration_error = 0.005;
    cfg.sensors.torque_noise = 0.5;
    cfg.seed = 7;
    let a = simulate_transfer(&cfg).unwrap();
    let b = simulate_transfer(&cfg).unwrap();
    let strip = |s: &melarm_sim::TransferSummary| {
        let mut v = serde_json::to_value(s).unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("wall_time_s");
        o.remove("real_time_factor");
        serde_json::to_string(&v).unwrap()
    };
    assert_eq!(strip(&a.summary), strip(&b.summary));
    assert_eq!(a.log.names, b.log.names);
    for (x, y) in a.log.columns.iter().zip(&b.log.columns) {
        assert_eq!(x.len(), y.len());
        assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
    }
    // A different seed draws different noise (and calibration direction).
    cfg.seed = 8;
    let c = simulate_transfer(&cfg).unwrap();
    assert_ne!(
        a.summary.calibration_offset_m,
        c.summary.calibration_offset_m
    );
}
