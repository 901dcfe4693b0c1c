//! What a comparison found: one record per run, the sweep and held-out
//! statistics per law, the procedure as run, and the table `melarm compare`
//! prints.

use serde::Serialize;

use super::RunStats;
use melarm_sim::{SlaveMode, TransferConfig};

/// The header of `compare.csv` and `tuning.csv`, one row per run: the law
/// (`secant`, `admittance`, `open-loop`), the sweep factor on the law's
/// default, the gain (m/N per slave tick; 0 for open-loop), the seed,
/// `success` (1 or 0), the failure kind (empty on success; the `kind` of
/// [`melarm_sim::FailureReason`], or `refused`), the internal force's RMS and
/// peak over the transfer phase (N), the box's distance from the goal at
/// the end of the place phase (m) and its largest tilt (deg).
pub const RUNS_CSV_HEADER: &str = "law,factor,gain_m_per_n,seed,success,failure,\
internal_rms_n,internal_peak_n,goal_error_m,tilt_max_deg";

/// One transfer of the comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRecord {
    /// The slave law.
    pub law: SlaveMode,
    /// The sweep factor on the law's default gain (1 for open-loop).
    pub factor: f64,
    /// The gain, m/N per slave tick (0 for open-loop).
    pub gain_m_per_n: f64,
    /// The seed.
    pub seed: u64,
    /// Whether the transfer succeeded.
    pub success: bool,
    /// The failure's kind (`None` on success): the `kind` of
    /// [`melarm_sim::FailureReason`] (`internal_force_limit`, `timeout`, ...),
    /// or `refused` when the transfer was refused before it started.
    pub failure: Option<String>,
    /// The failure as a sentence.
    pub failure_reason: Option<String>,
    /// RMS internal force over the transfer phase, newtons (NaN when
    /// refused).
    pub internal_rms_n: f64,
    /// Peak internal force over the transfer phase, newtons.
    pub internal_peak_n: f64,
    /// Distance of the box centre from the goal at the end of the place
    /// phase, metres.
    pub goal_error_m: f64,
    /// Largest box tilt, degrees.
    pub tilt_max_deg: f64,
}

impl RunRecord {
    /// The record's row of `compare.csv` / `tuning.csv` ([`RUNS_CSV_HEADER`]).
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{:e},{},{},{},{:.4},{:.4},{:.6},{:.4}",
            self.law.name(),
            self.factor,
            self.gain_m_per_n,
            self.seed,
            u8::from(self.success),
            self.failure.as_deref().unwrap_or(""),
            self.internal_rms_n,
            self.internal_peak_n,
            self.goal_error_m,
            self.tilt_max_deg
        )
    }
}

/// One point of a law's tuning sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// The factor on the law's default gain.
    pub factor: f64,
    /// The tuned parameter's value (`slave.compliance`, m/N, or
    /// `slave.admittance_damping`, N s/m; 0 for open-loop).
    pub value: f64,
    /// The gain, m/N per slave tick.
    pub gain_m_per_n: f64,
    /// The runs on the tuning seeds.
    pub tuning: RunStats,
    /// Whether the selection rule chose this point.
    pub chosen: bool,
}

/// One law's part of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LawReport {
    /// The law.
    pub law: SlaveMode,
    /// Whether its gain was tuned (`false` for open-loop).
    pub tuned: bool,
    /// The configuration parameter swept (`slave.compliance`,
    /// `slave.admittance_damping`; `None` for open-loop).
    pub parameter: Option<&'static str>,
    /// The sweep, in increasing factor.
    pub sweep: Vec<SweepPoint>,
    /// The chosen factor.
    pub chosen_factor: f64,
    /// The chosen parameter value.
    pub chosen_value: f64,
    /// The chosen gain, m/N per slave tick.
    pub chosen_gain_m_per_n: f64,
    /// The held-out runs at the chosen gain.
    pub held_out: RunStats,
}

/// The procedure as run (part of `compare.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Procedure {
    /// Tuning seeds: `0 .. tuning_seeds`.
    pub tuning_seeds: usize,
    /// First held-out seed.
    pub first_seed: u64,
    /// Held-out seeds: `first_seed .. first_seed + seeds`.
    pub seeds: usize,
    /// The sweep factors applied to each tunable law's default gain.
    pub sweep_factors: Vec<f64>,
    /// The selection rule, in words.
    pub selection: &'static str,
    /// Which runs the force statistics cover, in words.
    pub force_statistics: &'static str,
    /// Worker threads used.
    pub threads: usize,
}

/// What [`compare()`](super::compare()) found (`compare.json` is this
/// without the run lists, which go to the CSV files).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    /// The procedure.
    pub procedure: Procedure,
    /// The configuration every run started from.
    pub config: TransferConfig,
    /// Per law, in the order asked for.
    pub laws: Vec<LawReport>,
    /// Every tuning run, by law, factor and seed.
    #[serde(skip)]
    pub tuning_runs: Vec<RunRecord>,
    /// Every held-out run, by law and seed.
    #[serde(skip)]
    pub held_out_runs: Vec<RunRecord>,
    /// Wall-clock time of the whole comparison, seconds (the one
    /// non-deterministic number).
    pub wall_time_s: f64,
}

/// A number for the table: fixed decimals, `-` for NaN.
fn num(v: f64, scale: f64, decimals: usize) -> String {
    if v.is_nan() {
        "-".to_string()
    } else {
        format!("{:.*}", decimals, v * scale)
    }
}

impl CompareReport {
    /// The table `melarm compare` prints: one line per law (its chosen
    /// gain and its held-out statistics), then a line on the procedure.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<11} {:>10} {:>7} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9}\n",
            "law",
            "gain m/N",
            "factor",
            "success",
            "rms med",
            "rms p90",
            "peak med",
            "peak p90",
            "goal med"
        );
        s.push_str(&format!(
            "{:<11} {:>10} {:>7} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9}\n",
            "", "(per tick)", "", "", "(N)", "(N)", "(N)", "(N)", "(mm)"
        ));
        for l in &self.laws {
            let h = &l.held_out;
            s.push_str(&format!(
                "{:<11} {:>10} {:>7} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9}\n",
                l.law.name(),
                if l.tuned {
                    format!("{:.3e}", l.chosen_gain_m_per_n)
                } else {
                    "-".to_string()
                },
                if l.tuned {
                    format_factor(l.chosen_factor)
                } else {
                    "-".to_string()
                },
                format!("{}/{}", h.successes, h.runs),
                num(h.internal_rms_median_n, 1.0, 1),
                num(h.internal_rms_p90_n, 1.0, 1),
                num(h.internal_peak_median_n, 1.0, 1),
                num(h.internal_peak_p90_n, 1.0, 1),
                num(h.goal_error_median_m, 1e3, 2),
            ));
        }
        let p = &self.procedure;
        let f = &p.sweep_factors;
        s.push_str(&format!(
            "held-out seeds {}-{}; gains tuned on seeds 0-{} over {} factor(s) {}..{} of each \
             default (most successes, then lowest median rms); force and goal statistics over \
             successful runs only; calibration error {} mm, sensor noise {} N m\n",
            p.first_seed,
            p.first_seed + p.seeds as u64 - 1,
            p.tuning_seeds.saturating_sub(1),
            f.len(),
            format_factor(f.first().copied().unwrap_or(1.0)),
            format_factor(f.last().copied().unwrap_or(1.0)),
            self.config.calibration_error * 1e3,
            self.config.sensors.torque_noise
        ));
        s
    }
}

/// A factor as `16` or `1/16` when it is a whole power of two, else to
/// four decimals.
pub(super) fn format_factor(f: f64) -> String {
    let k = f.log2();
    if (k - k.round()).abs() < 1e-9 && k.abs() < 53.0 {
        let p = (k.abs().round()).exp2();
        if k >= 0.0 {
            format!("{p}")
        } else {
            format!("1/{p}")
        }
    } else {
        format!("{f:.4}")
    }
}
