//! Fig 11 and the internal-force figure: the three slave modes on the same
//! disturbance, their measured force and correction path (Fig 11) and the
//! ground-truth internal force over time.

use melarm_core::Vec3;
use melarm_sim::{Phase, SlaveMode, TransferConfig, TransferOutcome, simulate_transfer};
use plotters::prelude::*;

use super::{FigureReport, FiguresConfig};
use crate::error::ToolError;
use crate::files::write_csv;
use crate::svg::{Mark, Series, law_colour, panel, svg};

/// The three slave modes on the same disturbance (Fig 11 and the
/// internal-force figure).
///
/// # Errors
/// Those of [`simulate_transfer`].
pub fn mode_runs(cfg: &FiguresConfig) -> Result<Vec<(SlaveMode, TransferOutcome)>, ToolError> {
    [
        SlaveMode::Secant,
        SlaveMode::OpenLoop,
        SlaveMode::Admittance,
    ]
    .into_iter()
    .map(|mode| {
        let mut tc = TransferConfig {
            seed: cfg.seed,
            calibration_error: cfg.calibration_error,
            ..TransferConfig::default()
        };
        tc.slave.mode = mode;
        tc.sensors.torque_noise = cfg.sensor_noise;
        Ok((mode, simulate_transfer(&tc)?))
    })
    .collect()
}

/// One logged control tick of the transfer phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferRow {
    /// Time, seconds.
    pub t: f64,
    /// The slave's estimated force at its hand (expected load subtracted),
    /// newtons.
    pub force: Vec3,
    /// The slave's accumulated path correction, metres.
    pub correction: Vec3,
    /// The ground-truth internal force `(f_r - f_l) / 2`, newtons.
    pub internal: Vec3,
}

/// The transfer-phase rows of a run's log.
pub fn transfer_rows(out: &TransferOutcome) -> Vec<TransferRow> {
    let log = &out.log;
    let col = |n: &str| log.column(n).unwrap_or(&[]);
    let (t, phase) = (col("t"), col("phase"));
    let v = |p: &str, i: usize| {
        let (x, y, z) = (
            col(&format!("{p}_x")),
            col(&format!("{p}_y")),
            col(&format!("{p}_z")),
        );
        Vec3::new(
            x.get(i).copied().unwrap_or(0.0),
            y.get(i).copied().unwrap_or(0.0),
            z.get(i).copied().unwrap_or(0.0),
        )
    };
    (0..log.rows())
        .filter(|&i| phase.get(i).copied() == Some(Phase::Transfer as u8 as f64))
        .map(|i| TransferRow {
            t: t[i],
            force: v("force_est", i),
            correction: v("correction", i),
            internal: v("internal", i),
        })
        .collect()
}

/// One line per mode: `y` of each transfer row against time, in the mode's
/// colour.
fn mode_series<'a>(
    rows: &'a [(SlaveMode, Vec<TransferRow>)],
    y: impl Fn(&TransferRow) -> f64,
) -> Vec<Series<'a>> {
    rows.iter()
        .map(|(m, r)| {
            (
                m.name(),
                law_colour(*m),
                r.iter().map(|x| (x.t, y(x))).collect(),
                Mark::Line,
            )
        })
        .collect()
}

/// Fig 11 and the internal-force figure, from the same three runs.
pub(super) fn fig11_and_internal(cfg: &FiguresConfig) -> Result<Vec<FigureReport>, ToolError> {
    let runs = mode_runs(cfg)?;
    let rows: Vec<(SlaveMode, Vec<TransferRow>)> =
        runs.iter().map(|(m, o)| (*m, transfer_rows(o))).collect();
    Ok(vec![fig11(cfg, &rows)?, internal_force(cfg, &runs, &rows)?])
}

/// Fig 11: the measured force and the correction path per mode, and the
/// key numbers of the first (secant) mode.
fn fig11(
    cfg: &FiguresConfig,
    rows: &[(SlaveMode, Vec<TransferRow>)],
) -> Result<FigureReport, ToolError> {
    let csv = cfg.out.join("fig11_correction.csv");
    write_csv(
        &csv,
        "mode,t,force_x,force_y,force_z,correction_x,correction_y,correction_z,\
         internal_x,internal_y,internal_z",
        rows.iter().flat_map(|(m, r)| {
            r.iter().map(move |row| {
                let (t, f, d, i) = (row.t, row.force, row.correction, row.internal);
                format!(
                    "{},{t:.4},{:.4},{:.4},{:.4},{:.6e},{:.6e},{:.6e},{:.4},{:.4},{:.4}",
                    m.name(),
                    f.x,
                    f.y,
                    f.z,
                    d.x,
                    d.y,
                    d.z,
                    i.x,
                    i.y,
                    i.z
                )
            })
        }),
    )?;
    let path = cfg.out.join("fig11_correction.svg");
    svg(&path, (1100, 520), |root| {
        let (a, b) = root.split_horizontally(550);
        panel(
            &a,
            "Fig 11 measured force at the slave hand",
            "t (s)",
            "|F| estimated (N)",
            &mode_series(rows, |x| x.force.norm()),
            false,
            SeriesLabelPosition::UpperRight,
        )?;
        // The log's correction is the slave's accumulated correction: its
        // aiming point's offset from the nominal (Eq 26) path.
        panel(
            &b,
            "Fig 11 correction path: slave aim minus nominal, along x",
            "t (s)",
            "accumulated correction x (mm)",
            &mode_series(rows, |x| 1000.0 * x.correction.x),
            false,
            SeriesLabelPosition::UpperRight,
        )
    })?;
    let quarters = |r: &[TransferRow]| -> (f64, f64) {
        let n = r.len().max(4) / 4;
        let mean = |s: &[TransferRow]| {
            s.iter().map(|x| x.force.norm()).sum::<f64>() / s.len().max(1) as f64
        };
        (
            mean(&r[..n.min(r.len())]),
            mean(&r[r.len().saturating_sub(n)..]),
        )
    };
    let (f0, f1) = quarters(&rows[0].1);
    let final_x = rows[0].1.last().map_or(0.0, |r| r.correction.x);
    Ok(FigureReport {
        name: "fig11_correction",
        files: vec![path, csv],
        line: format!(
            "Fig 11 correction path: secant |F| first quarter {f0:.1} N, last quarter {f1:.1} N, \
             final correction x {:.2} mm ({} mm calibration error, {} N m noise)",
            1000.0 * final_x,
            1000.0 * cfg.calibration_error,
            cfg.sensor_noise
        ),
    })
}

/// The internal-force figure: its magnitude over time per mode, and each
/// mode's RMS.
fn internal_force(
    cfg: &FiguresConfig,
    runs: &[(SlaveMode, TransferOutcome)],
    rows: &[(SlaveMode, Vec<TransferRow>)],
) -> Result<FigureReport, ToolError> {
    let rms: Vec<String> = runs
        .iter()
        .map(|(m, o)| format!("{} {:.1} N", m.name(), o.summary.internal_force_rms_n))
        .collect();
    let ipath = cfg.out.join("internal_force.svg");
    // The magnitude plotted and written: |(f_r - f_l) / 2|, ground truth.
    svg(&ipath, (800, 520), |root| {
        panel(
            root,
            "Internal force (f_r - f_l)/2, ground truth",
            "t (s)",
            "|internal force| (N)",
            &mode_series(rows, |x| x.internal.norm()),
            false,
            SeriesLabelPosition::UpperRight,
        )
    })?;
    let icsv = cfg.out.join("internal_force.csv");
    write_csv(
        &icsv,
        "mode,t,internal_force_n",
        rows.iter().flat_map(|(m, r)| {
            r.iter()
                .map(move |row| format!("{},{:.4},{:.4}", m.name(), row.t, row.internal.norm()))
        }),
    )?;
    Ok(FigureReport {
        name: "internal_force",
        files: vec![ipath, icsv],
        line: format!("Internal force RMS over the transfer: {}", rms.join(", ")),
    })
}
