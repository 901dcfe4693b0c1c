//! Fig 8, joint 4's torque sensor: Eq 15's theoretical torque against the
//! simulated torsion-bar reading while t4 sweeps slowly through its range
//! (the rig is [`melarm_sim::joint4_sweep`]).

use melarm_sim::{Joint4Sweep, SweepConfig};
use plotters::prelude::*;

use super::{FigureReport, FiguresConfig};
use crate::error::ToolError;
use crate::files::write_csv;
use crate::palette;
use crate::svg::{Mark, panel, svg};

/// Runs Fig 8's experiment ([`melarm_sim::joint4_sweep`]) with the
/// figures' seed, sensor noise and sweep rate.
///
/// # Errors
/// Those of [`melarm_sim::joint4_sweep`].
pub fn joint4_sweep(cfg: &FiguresConfig) -> Result<Joint4Sweep, ToolError> {
    Ok(melarm_sim::joint4_sweep(&SweepConfig {
        seed: cfg.seed,
        sensor_noise: cfg.sensor_noise,
        rate: cfg.sweep_rate,
    })?)
}

/// Fig 8: Eq 15 against the simulated sensor, and the key numbers.
pub(super) fn fig8(cfg: &FiguresConfig) -> Result<FigureReport, ToolError> {
    let s = joint4_sweep(cfg)?;
    let csv = cfg.out.join("fig8_joint4_sensor.csv");
    write_csv(
        &csv,
        "t,t4,theory,measured",
        (0..s.t.len()).map(|i| {
            format!(
                "{:.4},{:.9},{:.6},{:.6}",
                s.t[i], s.t4[i], s.theory[i], s.measured[i]
            )
        }),
    )?;
    let path = cfg.out.join("fig8_joint4_sensor.svg");
    let th: Vec<(f64, f64)> =
        s.t4.iter()
            .map(|a| a.to_degrees())
            .zip(s.theory.iter().copied())
            .collect();
    let me: Vec<(f64, f64)> =
        s.t4.iter()
            .map(|a| a.to_degrees())
            .zip(s.measured.iter().copied())
            .collect();
    svg(&path, (800, 520), |root| {
        panel(
            root,
            "Fig 8 joint 4: Eq 15 against the torsion-bar reading",
            "t4 (deg)",
            "torque on joint 4 (N m)",
            &[
                (
                    "sensor (simulated, noise on)",
                    palette::rgb(palette::LEFT),
                    me,
                    Mark::Dot,
                ),
                (
                    "theory, Eq 15",
                    palette::rgb(palette::RIGHT),
                    th,
                    Mark::Line,
                ),
            ],
            false,
            SeriesLabelPosition::UpperRight,
        )
    })?;
    let rms = s.rms_difference();
    let range = s.theory_range();
    Ok(FigureReport {
        name: "fig8_joint4_sensor",
        files: vec![path, csv],
        line: format!(
            "Fig 8  theory vs sensor: RMS difference {rms:.3} N m over a {range:.1} N m range \
             ({:.2}%), noise {} N m",
            100.0 * rms / range.max(1e-12),
            cfg.sensor_noise
        ),
    })
}
