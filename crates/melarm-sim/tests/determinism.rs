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

/// 64-bit FNV-1a over bytes.
fn fnv1a(h: u64, bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(h, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The default run, bit for bit: a hash of every log value's bits and of
/// the summary (wall clock aside), against the one recorded in
/// `tests/golden/default_run.txt`, so that a change meant to move no number
/// (a refactor) is proved to move none. A change that is meant to move
/// them records the new figures with `MELARM_BLESS=1 cargo test --release
/// -p melarm-sim --test determinism` and says so.
#[test]
fn the_default_run_is_bit_for_bit_the_recorded_one() {
    let out = simulate_transfer(&TransferConfig::default()).unwrap();
    let mut summary = serde_json::to_value(&out.summary).unwrap();
    let o = summary.as_object_mut().unwrap();
    o.remove("wall_time_s");
    o.remove("real_time_factor");
    assert_eq!(o["engine"], serde_json::json!("rapier"));
    let mut h = fnv1a(0xcbf2_9ce4_8422_2325, out.log.names.join(",").as_bytes());
    for col in &out.log.columns {
        for v in col {
            h = fnv1a(h, &v.to_bits().to_le_bytes());
        }
    }
    let log_hash = h;
    let summary_hash = fnv1a(0xcbf2_9ce4_8422_2325, summary.to_string().as_bytes());
    let s = &out.summary;
    let text = format!(
        "log {log_hash:016x} ({} rows x {} columns)\nsummary {summary_hash:016x}\n\
         success {}\nbox_goal_error_m {:e}\ninternal_force_rms_n {:e}\ninternal_force_peak_n {:e}\n",
        out.log.rows(),
        out.log.names.len(),
        s.success,
        s.box_goal_error_m,
        s.internal_force_rms_n,
        s.internal_force_peak_n,
    );
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/default_run.txt");
    if std::env::var_os("MELARM_BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let recorded = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        text, recorded,
        "the default run changed (see the doc comment)"
    );
}
