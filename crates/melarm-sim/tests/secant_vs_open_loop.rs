//! With a 5 mm calibration error of the slave's shoulder-offset model and
//! 0.5 N m of torque noise, the paper's secant correction keeps the RMS
//! internal force at most a third of the open-loop baseline's. Seed 0 puts
//! 4.5 mm of the error along the line between the hands, the component that
//! loads the box (see `TransferConfig::calibration_error`). Measured (720 Hz):
//! open-loop 104.5 N, secant 18.6 N, admittance 39.5 N.
use melarm_sim::{SlaveMode, TransferConfig, simulate_transfer};

fn rms(mode: SlaveMode, seed: u64) -> (f64, bool) {
    let mut cfg = TransferConfig::default();
    cfg.slave.mode = mode;
    cfg.calibration_error = 0.005;
    cfg.sensors.torque_noise = 0.5;
    cfg.seed = seed;
    let s = simulate_transfer(&cfg).unwrap().summary;
    (s.internal_force_rms_n, s.success)
}

#[test]
fn secant_beats_open_loop_under_calibration_error_and_noise() {
    let (open, _) = rms(SlaveMode::OpenLoop, 0);
    let (secant, ok) = rms(SlaveMode::Secant, 0);
    let (adm, adm_ok) = rms(SlaveMode::Admittance, 0);
    eprintln!(
        "rms internal force: open-loop {open:.1} N, secant {secant:.1} N, admittance {adm:.1} N"
    );
    assert!(ok, "the secant transfer must succeed");
    assert!(adm_ok, "the admittance transfer must succeed");
    assert!(
        open > 50.0,
        "the disturbance must matter: open-loop rms {open} N"
    );
    assert!(
        3.0 * secant <= open,
        "secant {secant} N vs open-loop {open} N"
    );
    assert!(adm < open, "admittance {adm} N vs open-loop {open} N");
}
