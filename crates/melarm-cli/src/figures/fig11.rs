//! Fig 11 and the internal-force figure: the three slave modes on the same
//! disturbance, their measured force and correction path (Fig 11) and the
//! ground-truth internal force over time.

use melarm_core::Vec3;
use melarm_sim::{Phase, SlaveMode, TransferConfig, TransferOutcome, simulate_transfer};

use super::{FigureReport, FiguresConfig};
use crate::error::ToolError;
use crate::files::write_csv;
use crate::svg::{
    DrawResult, LEGEND, LegendEntry, MARK_COLOUR, Mark, Panel, Series, VMark, draw_legend,
    law_colour, panel_marked, svg,
};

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
    // Every law follows the same master path from the same grip.
    let carry = runs.first().and_then(|(_, o)| carry_span(o));
    Ok(vec![
        fig11(cfg, &rows, carry)?,
        internal_force(cfg, &runs, &rows, carry)?,
    ])
}

/// Width of the legend column beside the plots, pixels: the legend stays
/// off the data.
const LEGEND_WIDTH: u32 = 230;

/// When the carry proper runs in a transfer: the first and the last
/// transfer-phase tick at which the master's commanded box centre is more
/// than 1 mm (horizontally) from where the transfer phase started and
/// from where it ended. Before the first the box is being lifted, after
/// the last it is being set down: the two moments the load moves between
/// the table and the hands, and the internal force's spikes.
/// `None` for a run without such a move.
pub fn carry_span(out: &TransferOutcome) -> Option<(f64, f64)> {
    let log = &out.log;
    let col = |n: &str| log.column(n).unwrap_or(&[]);
    let (t, phase, x, y) = (col("t"), col("phase"), col("target_x"), col("target_y"));
    let transfer = Phase::Transfer as u8 as f64;
    let idx: Vec<usize> = (0..t.len().min(phase.len()).min(x.len()).min(y.len()))
        .filter(|&i| phase[i] == transfer)
        .collect();
    let (&first, &last) = (idx.first()?, idx.last()?);
    let away = |i: usize, from: usize| (x[i] - x[from]).hypot(y[i] - y[from]) > 1e-3;
    let start = idx.iter().find(|&&i| away(i, first))?;
    let end = idx.iter().rev().find(|&&i| away(i, last))?;
    (start < end).then(|| (t[*start], t[*end]))
}

/// The vertical marks of the carry's two ends.
fn phase_marks(carry: Option<(f64, f64)>) -> Vec<VMark<'static>> {
    carry.map_or_else(Vec::new, |(a, b)| {
        vec![(a, " lift ends"), (b, " set-down starts")]
    })
}

/// The legend beside the plots: one line per law, then what the marks
/// are.
fn mode_legend(
    area: &Panel<'_>,
    rows: &[(SlaveMode, Vec<TransferRow>)],
    marked: bool,
) -> DrawResult {
    let mut entries: Vec<LegendEntry> = rows
        .iter()
        .map(|(m, _)| (Mark::Line, law_colour(*m), format!("{} slave", m.name())))
        .collect();
    if marked {
        entries.push((
            Mark::Segments,
            MARK_COLOUR,
            "purple: lift ends, set-down starts".to_string(),
        ));
    }
    draw_legend(area, (8, 60), LEGEND, &entries)
}

/// Fig 11: the measured force and the correction path per mode, and the
/// key numbers of the first (secant) mode.
fn fig11(
    cfg: &FiguresConfig,
    rows: &[(SlaveMode, Vec<TransferRow>)],
    carry: Option<(f64, f64)>,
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
    let marks = phase_marks(carry);
    svg(&path, (1100 + LEGEND_WIDTH, 520), |root| {
        let (plots, legend) = root.split_horizontally(1100);
        let (a, b) = plots.split_horizontally(550);
        panel_marked(
            &a,
            "Fig 11 measured force at the slave hand",
            ("t (s)", "|F| estimated (N)"),
            &mode_series(rows, |x| x.force.norm()),
            false,
            None,
            &marks,
        )?;
        // The log's correction is the slave's accumulated correction: its
        // aiming point's offset from the nominal (Eq 26) path.
        panel_marked(
            &b,
            "Fig 11 correction path: slave aim minus nominal, along x",
            ("t (s)", "accumulated correction x (mm)"),
            &mode_series(rows, |x| 1000.0 * x.correction.x),
            false,
            None,
            &marks,
        )?;
        mode_legend(&legend, rows, carry.is_some())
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
    carry: Option<(f64, f64)>,
) -> Result<FigureReport, ToolError> {
    let rms: Vec<String> = runs
        .iter()
        .map(|(m, o)| format!("{} {:.1} N", m.name(), o.summary.internal_force_rms_n))
        .collect();
    let ipath = cfg.out.join("internal_force.svg");
    // The magnitude plotted and written: |(f_r - f_l) / 2|, ground truth.
    let marks = phase_marks(carry);
    svg(&ipath, (800 + LEGEND_WIDTH, 520), |root| {
        let (plot, legend) = root.split_horizontally(800);
        panel_marked(
            &plot,
            "Internal force (f_r - f_l)/2, ground truth",
            ("t (s)", "|internal force| (N)"),
            &mode_series(rows, |x| x.internal.norm()),
            false,
            None,
            &marks,
        )?;
        mode_legend(&legend, rows, carry.is_some())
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
