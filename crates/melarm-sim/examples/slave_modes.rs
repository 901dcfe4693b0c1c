//! Runs the default transfer with a 5 mm calibration error and 0.5 N m of
//! torque noise under each slave law and prints the figures side by side:
//! `cargo run --release -p melarm-sim --example slave_modes [-- SEED]`.
use melarm_sim::{SlaveMode, TransferConfig, simulate_transfer};

fn main() {
    let seed = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    println!("5 mm calibration error, 0.5 N m noise, seed {seed}");
    println!(
        "{:<11} {:>8} {:>10} {:>10} {:>9} {:>9} {:>7}",
        "slave", "success", "rms (N)", "peak (N)", "err (mm)", "tilt (°)", "share"
    );
    for mode in [
        SlaveMode::OpenLoop,
        SlaveMode::Secant,
        SlaveMode::Admittance,
    ] {
        let mut cfg = TransferConfig::default();
        cfg.slave.mode = mode;
        cfg.calibration_error = 0.005;
        cfg.sensors.torque_noise = 0.5;
        cfg.seed = seed;
        match simulate_transfer(&cfg) {
            Ok(o) => {
                let s = o.summary;
                println!(
                    "{:<11} {:>8} {:>10.1} {:>10.1} {:>9.2} {:>9.2} {:>7.3}",
                    mode.name(),
                    s.success,
                    s.internal_force_rms_n,
                    s.internal_force_peak_n,
                    s.box_goal_error_m * 1e3,
                    s.box_tilt_max_deg,
                    s.slave_load_share_mean
                );
            }
            Err(e) => println!("{:<11} error: {e}", mode.name()),
        }
    }
}
