//! `melarm compare`: the slave laws compared fairly over many seeds.
//!
//! One transfer on one seed says little about a slave law: the calibration
//! error's direction and the sensor noise are drawn from the seed, and a
//! gain that suits one draw can ring or stall on another. [`compare()`]
//! tunes every law by the same procedure, then measures all of them on the
//! same seeds that played no part in the tuning.
//!
//! # The procedure
//! 1. **One disturbance for all.** Every run starts from the same
//!    [`TransferConfig`], [`CompareOptions::base`]
//!    (`TransferConfig::default()` with a 5 mm calibration error and
//!    0.5 N m of torque noise unless told otherwise). A run changes only the
//!    slave law, the law's one gain and the seed; the seed draws the
//!    calibration error's direction and the noise streams, so on a given
//!    seed every law meets the same calibration vector and the same noise.
//! 2. **One gain per law, one sweep for all.** Each tunable law has a
//!    single gain, expressed the same way for both: the correction step per
//!    newton of estimated force and slave tick, m/N (per axis, before the
//!    `max_step` clamp). The sweep multiplies each law's default by the
//!    same factors, [`sweep_factors`]: `n` points log-spaced over
//!    `2^-k ..= 2^k` (9 points over `2^-4 ..= 2^4` by default; an odd `n`
//!    includes the default itself). Each point runs on the tuning seeds
//!    `0 .. tuning_seeds`.
//!    - `secant` (Eq 27): the gain is [`crate::SlaveConfig::compliance`], its
//!      fallback compliance. The secant law takes the step `compliance * F`
//!      when it cannot form a secant (the first tick after the grip, a
//!      force change smaller than `min_force_change`, or a previous step
//!      that did not reduce the force); otherwise its step is the per-axis
//!      secant `-F dp / dF`, a gain it measures from the arm's response and
//!      that has no setting. So the sweep tunes the one gain the secant
//!      has; its guards (`max_step`, `deadband`, `min_force_change`) stay
//!      at the base configuration's values, and `max_step` clamps the
//!      admittance law's steps too.
//!    - `admittance`: the gain is `1 / (slave rate * admittance_damping)`;
//!      the sweep divides [`crate::SlaveConfig::admittance_damping`] by the factor.
//!    - `open-loop`: no gain; it runs once on the tuning seeds (factor 1,
//!      gain 0) for reference and is the baseline.
//! 3. **One selection rule.** Of a law's sweep points, the one with the
//!    most successful transfers on the tuning seeds wins; ties go to the
//!    lowest median internal-force RMS (over the successful runs), then to
//!    the factor nearest 1 (the default), then to the smaller factor.
//! 4. **Held-out seeds.** Each law, at its chosen gain, then runs on
//!    `seeds` seeds from `first_seed` (1000 by default; it must be at least
//!    `tuning_seeds`, so the two sets never overlap). The report gives per
//!    law the success rate, the median and 90th percentile of the internal
//!    force's RMS and peak, and the median goal error.
//!
//! **Force statistics are over successful runs only** (every statistic in
//! [`RunStats`] except the counts): a run stopped early has an RMS over a
//! short or empty transfer phase (zero when it never gripped), which would
//! make a failing law look gentle. Failures are counted in the success
//! rate instead, and every run, failed or not, is in the CSV files.
//! Percentiles interpolate linearly between the sorted values (numpy's
//! default); a statistic over no runs is NaN (`null` in the JSON).
//!
//! A run that fails (force limit, slip, tilt, timeout, ...) is data, not an
//! error; so is a run whose transfer is refused before it starts (a large
//! calibration error can put the slave's approach out of reach): its
//! failure kind is `refused`. Only invalid options are errors.
//!
//! # Why this is fair
//! Both tunable laws get the same number of trials, on the same seeds,
//! over the same relative range around their defaults, judged by the same
//! rule; no law's numbers come from the seeds that chose its gain; every
//! law meets the same disturbances; and the runs are deterministic, so the
//! numbers do not depend on the thread count (runs are spread over threads
//! with [`std::thread::scope`] and put back in order of law, factor and
//! seed).
//!
//! # Files ([`write_compare`])
//! - `compare.csv`: one row per held-out run, `tuning.csv`: one row per
//!   tuning run, both with the header [`RUNS_CSV_HEADER`].
//! - `compare.json`: the [`CompareReport`]: the procedure, the base
//!   configuration, per law the whole sweep, the chosen gain and the
//!   held-out statistics.
//! - `compare.svg`: the held-out internal-force RMS per law (box plot and
//!   every run) and the tuning sweep.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::Serialize;

use crate::error::ToolError;
use crate::figures::{Panel, io_err, svg, tick, write_csv};
use melarm_sim::SimError;
use melarm_sim::Transfer;
use melarm_sim::TransferSummary;
use melarm_sim::{SlaveMode, TransferConfig};

/// Default calibration error of [`CompareOptions::base`], metres.
pub const DEFAULT_CALIBRATION_ERROR: f64 = 0.005;
/// Default torque sensor noise of [`CompareOptions::base`], N m.
pub const DEFAULT_SENSOR_NOISE: f64 = 0.5;
/// Largest number of held-out or tuning seeds [`compare()`] accepts.
pub const MAX_SEEDS: usize = 100_000;
/// Largest number of sweep points.
pub const MAX_SWEEP_POINTS: usize = 101;
/// Largest sweep half-width, octaves (factors up to `2^30`).
pub const MAX_SWEEP_OCTAVES: f64 = 30.0;
/// Largest number of worker threads.
pub const MAX_THREADS: usize = 1024;

/// The header of `compare.csv` and `tuning.csv`, one row per run: the law
/// (`secant`, `admittance`, `open-loop`), the sweep factor on the law's
/// default, the gain (m/N per slave tick; 0 for open-loop), the seed,
/// `success` (1 or 0), the failure kind (empty on success; the `kind` of
/// [`crate::FailureReason`], or `refused`), the internal force's RMS and
/// peak over the transfer phase (N), the box's distance from the goal at
/// the end of the place phase (m) and its largest tilt (deg).
pub const RUNS_CSV_HEADER: &str = "law,factor,gain_m_per_n,seed,success,failure,\
internal_rms_n,internal_peak_n,goal_error_m,tilt_max_deg";

/// What [`compare()`] does.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareOptions {
    /// The configuration every run starts from; each run sets only
    /// `slave.mode`, the law's gain parameter and `seed`. The gain sweeps
    /// are centred on its `slave.compliance` and `slave.admittance_damping`.
    pub base: TransferConfig,
    /// The laws to compare, in report order (each at most once; not
    /// [`SlaveMode::User`]).
    pub laws: Vec<SlaveMode>,
    /// Number of held-out seeds, from `first_seed`.
    pub seeds: usize,
    /// First held-out seed; at least `tuning_seeds`.
    pub first_seed: u64,
    /// Number of tuning seeds: seeds `0 .. tuning_seeds`.
    pub tuning_seeds: usize,
    /// Number of sweep points ([`sweep_factors`]).
    pub sweep: usize,
    /// Half-width of the sweep, octaves: factors from `2^-k` to `2^k`.
    pub sweep_octaves: f64,
    /// Worker threads; 0: one per core.
    pub threads: usize,
    /// Draw a progress bar on standard error when it is a terminal.
    pub progress: bool,
}

impl Default for CompareOptions {
    /// `TransferConfig::default()` with a 5 mm calibration error and
    /// 0.5 N m of torque noise; `secant`, `admittance` and `open-loop`; 30
    /// held-out seeds from 1000; 10 tuning seeds; 9 sweep points over
    /// `2^-4 ..= 2^4`; every core; no progress bar.
    fn default() -> Self {
        let mut base = TransferConfig {
            calibration_error: DEFAULT_CALIBRATION_ERROR,
            ..TransferConfig::default()
        };
        base.sensors.torque_noise = DEFAULT_SENSOR_NOISE;
        CompareOptions {
            base,
            laws: vec![
                SlaveMode::Secant,
                SlaveMode::Admittance,
                SlaveMode::OpenLoop,
            ],
            seeds: 30,
            first_seed: 1000,
            tuning_seeds: 10,
            sweep: 9,
            sweep_octaves: 4.0,
            threads: 0,
            progress: false,
        }
    }
}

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
    /// [`crate::FailureReason`] (`internal_force_limit`, `timeout`, ...),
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

/// Statistics of a set of runs. The counts cover every run; every other
/// field only the successful ones (NaN when none succeeded).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunStats {
    /// Runs.
    pub runs: usize,
    /// Successful runs.
    pub successes: usize,
    /// `successes / runs`.
    pub success_rate: f64,
    /// Median of the internal-force RMS, newtons.
    pub internal_rms_median_n: f64,
    /// 90th percentile of the internal-force RMS, newtons.
    pub internal_rms_p90_n: f64,
    /// Median of the internal-force peak, newtons.
    pub internal_peak_median_n: f64,
    /// 90th percentile of the internal-force peak, newtons.
    pub internal_peak_p90_n: f64,
    /// Median distance of the box from the goal, metres.
    pub goal_error_median_m: f64,
}

impl RunStats {
    /// The statistics of `runs` (force and goal statistics over the
    /// successful ones).
    pub fn of<'a>(runs: impl IntoIterator<Item = &'a RunRecord>) -> RunStats {
        let runs: Vec<&RunRecord> = runs.into_iter().collect();
        let ok: Vec<&RunRecord> = runs.iter().copied().filter(|r| r.success).collect();
        let col = |f: fn(&RunRecord) -> f64| -> Vec<f64> { ok.iter().map(|r| f(r)).collect() };
        let rms = col(|r| r.internal_rms_n);
        let peak = col(|r| r.internal_peak_n);
        RunStats {
            runs: runs.len(),
            successes: ok.len(),
            success_rate: if runs.is_empty() {
                f64::NAN
            } else {
                ok.len() as f64 / runs.len() as f64
            },
            internal_rms_median_n: percentile(&rms, 0.5),
            internal_rms_p90_n: percentile(&rms, 0.9),
            internal_peak_median_n: percentile(&peak, 0.5),
            internal_peak_p90_n: percentile(&peak, 0.9),
            goal_error_median_m: percentile(&col(|r| r.goal_error_m), 0.5),
        }
    }
}

/// The `p`-quantile (0 to 1) of `values`, interpolating linearly between
/// the sorted values (numpy's default); NaN for no values. NaN values are
/// left out.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let pos = p * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    v[lo] + (pos - lo as f64) * (v[hi] - v[lo])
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

/// What [`compare()`] found (`compare.json` is this without the run lists,
/// which go to the CSV files).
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

const SELECTION_RULE: &str = "highest success rate on the tuning seeds; ties: lowest median \
internal-force RMS over the successful runs, then the factor nearest 1, then the smaller factor";
const FORCE_STATISTICS: &str = "successful runs only (the counts and success rate cover every run)";

/// The sweep factors: `n` points log-spaced from `2^-octaves` to
/// `2^octaves` (just `[1]` for `n = 1`). The same for every law.
pub fn sweep_factors(n: usize, octaves: f64) -> Vec<f64> {
    if n <= 1 {
        return vec![1.0];
    }
    (0..n)
        .map(|k| (-octaves + 2.0 * octaves * k as f64 / (n - 1) as f64).exp2())
        .collect()
}

fn invalid(name: &'static str, value: f64, reason: &'static str) -> ToolError {
    ToolError::Sim(SimError::InvalidParameter {
        name,
        value,
        reason,
    })
}

impl CompareOptions {
    /// Checks the options (and [`TransferConfig::validate`] on the base).
    ///
    /// # Errors
    /// [`ToolError::InvalidParameter`] naming the first offending option:
    /// `seeds`, `tuning_seeds`, `sweep` (each from 1, at most
    /// [`MAX_SEEDS`] seeds and [`MAX_SWEEP_POINTS`] points),
    /// `sweep_octaves` (0 to [`MAX_SWEEP_OCTAVES`]), `first_seed` (below
    /// `tuning_seeds`, or the last seed beyond `u64::MAX`), `threads`
    /// (above [`MAX_THREADS`]), `laws` (empty, `user`, or a law twice), or
    /// the base configuration's own parameter (`calibration_error`,
    /// `sensors.torque_noise`, `box_mass`, ...).
    pub fn validate(&self) -> Result<(), ToolError> {
        for (name, v, max) in [
            ("seeds", self.seeds, MAX_SEEDS),
            ("tuning_seeds", self.tuning_seeds, MAX_SEEDS),
            ("sweep", self.sweep, MAX_SWEEP_POINTS),
        ] {
            if v == 0 {
                return Err(invalid(name, 0.0, "must be at least 1"));
            }
            if v > max {
                return Err(invalid(name, v as f64, "is too large"));
            }
        }
        if !(self.sweep_octaves.is_finite()
            && (0.0..=MAX_SWEEP_OCTAVES).contains(&self.sweep_octaves))
        {
            return Err(invalid(
                "sweep_octaves",
                self.sweep_octaves,
                "must lie in [0, 30]",
            ));
        }
        if self.first_seed < self.tuning_seeds as u64 {
            return Err(invalid(
                "first_seed",
                self.first_seed as f64,
                "must be at least the number of tuning seeds (held-out seeds never overlap \
                 the tuning seeds 0 .. K)",
            ));
        }
        if self.first_seed.checked_add(self.seeds as u64).is_none() {
            return Err(invalid(
                "first_seed",
                self.first_seed as f64,
                "leaves no room for the held-out seeds below 2^64",
            ));
        }
        if self.threads > MAX_THREADS {
            return Err(invalid(
                "threads",
                self.threads as f64,
                "must be at most 1024 (0: one per core)",
            ));
        }
        if self.laws.is_empty() {
            return Err(invalid("laws", 0.0, "must name at least one law"));
        }
        for (k, law) in self.laws.iter().enumerate() {
            if *law == SlaveMode::User {
                return Err(invalid(
                    "laws",
                    k as f64,
                    "\"user\" has no built-in law to compare",
                ));
            }
            if self.laws[..k].contains(law) {
                return Err(invalid("laws", k as f64, "names a law twice"));
            }
        }
        Ok(self.base.validate()?)
    }
}

/// The tuned parameter of a law, its value and gain (m/N per tick) at
/// `factor`, and the run's configuration without the seed.
fn law_config(base: &TransferConfig, law: SlaveMode, factor: f64) -> (TransferConfig, f64, f64) {
    let mut cfg = *base;
    cfg.slave.mode = law;
    match law {
        SlaveMode::Secant => {
            cfg.slave.compliance = base.slave.compliance * factor;
            (cfg, cfg.slave.compliance, cfg.slave.compliance)
        }
        SlaveMode::Admittance => {
            cfg.slave.admittance_damping = base.slave.admittance_damping / factor;
            let gain = 1.0 / (cfg.rates.slave * cfg.slave.admittance_damping);
            (cfg, cfg.slave.admittance_damping, gain)
        }
        SlaveMode::OpenLoop | SlaveMode::User => (cfg, 0.0, 0.0),
    }
}

fn parameter_name(law: SlaveMode) -> Option<&'static str> {
    match law {
        SlaveMode::Secant => Some("slave.compliance"),
        SlaveMode::Admittance => Some("slave.admittance_damping"),
        SlaveMode::OpenLoop | SlaveMode::User => None,
    }
}

/// The `kind` a failure carries in `summary.json`.
fn failure_kind(s: &TransferSummary) -> Option<String> {
    if s.success {
        return None;
    }
    Some(
        s.failure
            .as_ref()
            .and_then(|f| serde_json::to_value(f).ok())
            .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(String::from))
            .unwrap_or_else(|| "out_of_tolerance".to_string()),
    )
}

#[derive(Debug, Clone, Copy)]
struct Job {
    law: SlaveMode,
    factor: f64,
    seed: u64,
}

fn run_one(base: &TransferConfig, job: &Job) -> RunRecord {
    let (mut cfg, _, gain) = law_config(base, job.law, job.factor);
    cfg.seed = job.seed;
    let result = Transfer::new(&cfg).and_then(|mut t| {
        while !t.step()?.is_done() {}
        Ok(t.summary())
    });
    let mut r = RunRecord {
        law: job.law,
        factor: job.factor,
        gain_m_per_n: gain,
        seed: job.seed,
        success: false,
        failure: None,
        failure_reason: None,
        internal_rms_n: f64::NAN,
        internal_peak_n: f64::NAN,
        goal_error_m: f64::NAN,
        tilt_max_deg: f64::NAN,
    };
    match result {
        Ok(s) => {
            r.success = s.success;
            r.failure = failure_kind(&s);
            r.failure_reason = if s.success {
                None
            } else {
                Some(
                    s.failure_reason
                        .clone()
                        .unwrap_or_else(|| "out of tolerance".to_string()),
                )
            };
            r.internal_rms_n = s.internal_force_rms_n;
            r.internal_peak_n = s.internal_force_peak_n;
            r.goal_error_m = s.box_goal_error_m;
            r.tilt_max_deg = s.box_tilt_max_deg;
        }
        Err(e) => {
            r.failure = Some(
                if crate::error::sim_exit_code(&e) == 2 {
                    "refused"
                } else {
                    "error"
                }
                .to_string(),
            );
            r.failure_reason = Some(e.to_string());
        }
    }
    r
}

/// Runs `jobs` on `threads` workers; the records come back in job order.
fn run_all(
    base: &TransferConfig,
    jobs: &[Job],
    threads: usize,
    bar: Option<&indicatif::ProgressBar>,
) -> Vec<RunRecord> {
    let next = AtomicUsize::new(0);
    let workers = threads.clamp(1, jobs.len().max(1));
    let parts: Vec<Vec<(usize, RunRecord)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(job) = jobs.get(i) else { break };
                        mine.push((i, run_one(base, job)));
                        if let Some(b) = bar {
                            b.inc(1);
                        }
                    }
                    mine
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let mut all: Vec<(usize, RunRecord)> = parts.into_iter().flatten().collect();
    all.sort_by_key(|(i, _)| *i);
    all.into_iter().map(|(_, r)| r).collect()
}

/// Index of the sweep point the selection rule picks.
fn select(points: &[SweepPoint]) -> usize {
    let key = |p: &SweepPoint| {
        let rms = p.tuning.internal_rms_median_n;
        (
            std::cmp::Reverse(p.tuning.successes),
            if rms.is_nan() { f64::INFINITY } else { rms },
            p.factor.log2().abs(),
            p.factor,
        )
    };
    let mut best = 0;
    for (k, p) in points.iter().enumerate().skip(1) {
        let (a, b) = (key(p), key(&points[best]));
        let better =
            a.0.cmp(&b.0)
                .then(a.1.total_cmp(&b.1))
                .then(a.2.total_cmp(&b.2))
                .then(a.3.total_cmp(&b.3));
        if better == std::cmp::Ordering::Less {
            best = k;
        }
    }
    best
}

/// Runs the comparison: tunes each law's gain on the tuning seeds, then
/// measures every law at its chosen gain on the held-out seeds (see the
/// [module docs](self) for the procedure). Writes nothing; see
/// [`write_compare`].
///
/// # Errors
/// [`ToolError::InvalidParameter`] for invalid options
/// ([`CompareOptions::validate`]), before anything runs. A transfer that
/// fails or is refused on a seed is not an error: it is a [`RunRecord`]
/// with `success: false`.
pub fn compare(opts: &CompareOptions) -> Result<CompareReport, ToolError> {
    opts.validate()?;
    let wall = Instant::now();
    let factors = sweep_factors(opts.sweep, opts.sweep_octaves);
    let law_factors = |law: SlaveMode| -> Vec<f64> {
        if parameter_name(law).is_some() {
            factors.clone()
        } else {
            vec![1.0]
        }
    };
    let tuning_jobs: Vec<Job> = opts
        .laws
        .iter()
        .flat_map(|&law| {
            law_factors(law).into_iter().flat_map(move |factor| {
                (0..opts.tuning_seeds as u64).map(move |seed| Job { law, factor, seed })
            })
        })
        .collect();
    let held_total = opts.laws.len() * opts.seeds;
    let threads = if opts.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        opts.threads
    };
    let bar = (opts.progress && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let b = indicatif::ProgressBar::new((tuning_jobs.len() + held_total) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {msg} (eta {eta})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message("tuning");
        b
    });
    let tuning_runs = run_all(&opts.base, &tuning_jobs, threads, bar.as_ref());

    let mut laws: Vec<LawReport> = opts
        .laws
        .iter()
        .map(|&law| {
            let mut sweep: Vec<SweepPoint> = law_factors(law)
                .into_iter()
                .map(|factor| {
                    let (_, value, gain) = law_config(&opts.base, law, factor);
                    SweepPoint {
                        factor,
                        value,
                        gain_m_per_n: gain,
                        tuning: RunStats::of(
                            tuning_runs
                                .iter()
                                .filter(|r| r.law == law && r.factor == factor),
                        ),
                        chosen: false,
                    }
                })
                .collect();
            let best = select(&sweep);
            sweep[best].chosen = true;
            let p = &sweep[best];
            LawReport {
                law,
                tuned: parameter_name(law).is_some(),
                parameter: parameter_name(law),
                chosen_factor: p.factor,
                chosen_value: p.value,
                chosen_gain_m_per_n: p.gain_m_per_n,
                sweep,
                held_out: RunStats::of(&[]),
            }
        })
        .collect();

    if let Some(b) = &bar {
        b.set_message("held-out seeds");
    }
    let held_jobs: Vec<Job> = laws
        .iter()
        .flat_map(|l| {
            (0..opts.seeds as u64).map(move |k| Job {
                law: l.law,
                factor: l.chosen_factor,
                seed: opts.first_seed + k,
            })
        })
        .collect();
    let held_out_runs = run_all(&opts.base, &held_jobs, threads, bar.as_ref());
    for l in &mut laws {
        l.held_out = RunStats::of(held_out_runs.iter().filter(|r| r.law == l.law));
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    Ok(CompareReport {
        procedure: Procedure {
            tuning_seeds: opts.tuning_seeds,
            first_seed: opts.first_seed,
            seeds: opts.seeds,
            sweep_factors: factors,
            selection: SELECTION_RULE,
            force_statistics: FORCE_STATISTICS,
            threads: threads.min(tuning_jobs.len().max(held_jobs.len())),
        },
        config: opts.base,
        laws,
        tuning_runs,
        held_out_runs,
        wall_time_s: wall.elapsed().as_secs_f64(),
    })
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
fn format_factor(f: f64) -> String {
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

/// Writes `runs` as CSV to `path`, with [`RUNS_CSV_HEADER`].
///
/// # Errors
/// [`ToolError::Io`] when the file cannot be written.
pub fn write_runs_csv(runs: &[RunRecord], path: &Path) -> Result<(), ToolError> {
    write_csv(path, RUNS_CSV_HEADER, runs.iter().map(RunRecord::csv_row))
}

/// Writes the report (without the run lists) as pretty JSON to `path`.
///
/// # Errors
/// [`ToolError::Io`] or [`ToolError::Json`].
pub fn write_compare_json(report: &CompareReport, path: &Path) -> Result<(), ToolError> {
    let text = serde_json::to_string_pretty(report)?;
    std::fs::write(path, text + "\n").map_err(io_err(path))
}

/// Writes every file of a comparison into `out` (created if needed):
/// `compare.csv`, `tuning.csv`, `compare.json` and `compare.svg`; returns
/// their paths in that order.
///
/// # Errors
/// [`ToolError::Io`] when a directory or file cannot be written;
/// [`ToolError::Json`].
pub fn write_compare(report: &CompareReport, out: &Path) -> Result<Vec<PathBuf>, ToolError> {
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let files = [
        out.join("compare.csv"),
        out.join("tuning.csv"),
        out.join("compare.json"),
        out.join("compare.svg"),
    ];
    write_runs_csv(&report.held_out_runs, &files[0])?;
    write_runs_csv(&report.tuning_runs, &files[1])?;
    write_compare_json(report, &files[2])?;
    write_compare_svg(report, &files[3])?;
    Ok(files.to_vec())
}

/// The colour of a law (the same as in `melarm figures`).
pub(crate) fn law_colour(law: SlaveMode) -> RGBColor {
    match law {
        SlaveMode::Secant => RGBColor(0x2e, 0x86, 0xde),
        SlaveMode::OpenLoop => RGBColor(0x88, 0x88, 0x88),
        SlaveMode::Admittance => RGBColor(0x3c, 0xb0, 0x43),
        SlaveMode::User => RGBColor(0x8e, 0x44, 0xad),
    }
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Writes the comparison's figure to `path`: (a) the internal-force RMS of
/// every successful held-out run per law, with a box plot (quartiles,
/// median, whiskers to the extremes) and the success rate under each law;
/// (b) the tuning sweep: median RMS on the tuning seeds against the gain
/// factor, the chosen point ringed, points where some tuning run failed
/// crossed. Text stays SVG text.
///
/// # Errors
/// [`ToolError::Io`] when the file cannot be written.
pub fn write_compare_svg(report: &CompareReport, path: &Path) -> Result<(), ToolError> {
    svg(path, (1100, 600), |root| {
        let (a, b) = root.split_horizontally(550);
        draw_held_out(&a, report)?;
        let (chart, legend) = b.split_vertically(520);
        let entries = draw_sweep(&chart, report)?;
        draw_legend(&legend, &entries)
    })
}

/// Points of a box plot: deterministic jitter in [-0.5, 0.5) per index.
fn jitter(i: usize) -> f64 {
    ((i as f64 * 0.618_033_988_75).fract()) - 0.5
}

fn draw_held_out(area: &Panel<'_>, report: &CompareReport) -> DrawResult {
    let n = report.laws.len();
    let values: Vec<Vec<f64>> = report
        .laws
        .iter()
        .map(|l| {
            report
                .held_out_runs
                .iter()
                .filter(|r| r.law == l.law && r.success && r.internal_rms_n.is_finite())
                .map(|r| r.internal_rms_n)
                .collect()
        })
        .collect();
    let top = values
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(*v))
        .max(1.0)
        * 1.08;
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "Internal force RMS, {} held-out seeds (successful runs)",
                report.procedure.seeds
            ),
            ("sans-serif", 15),
        )
        .margin(8)
        .x_label_area_size(56)
        .y_label_area_size(52)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("internal force RMS over the transfer (N)")
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let font = |size: u32| {
        ("sans-serif", size)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top))
    };
    for (k, (l, v)) in report.laws.iter().zip(&values).enumerate() {
        let x = k as f64;
        let c = law_colour(l.law);
        let h = &l.held_out;
        if !v.is_empty() {
            let (q1, med, q3) = (percentile(v, 0.25), percentile(v, 0.5), percentile(v, 0.75));
            let (lo, hi) = (percentile(v, 0.0), percentile(v, 1.0));
            let w = 0.22;
            chart.draw_series([
                Rectangle::new([(x - w, q1), (x + w, q3)], c.mix(0.25).filled()),
                Rectangle::new([(x - w, q1), (x + w, q3)], c.stroke_width(1)),
            ])?;
            chart.draw_series([
                PathElement::new(vec![(x - w, med), (x + w, med)], c.stroke_width(3)),
                PathElement::new(vec![(x, q3), (x, hi)], c.stroke_width(1)),
                PathElement::new(vec![(x, q1), (x, lo)], c.stroke_width(1)),
                PathElement::new(vec![(x - 0.08, hi), (x + 0.08, hi)], c.stroke_width(1)),
                PathElement::new(vec![(x - 0.08, lo), (x + 0.08, lo)], c.stroke_width(1)),
            ])?;
            chart.draw_series(
                v.iter()
                    .enumerate()
                    .map(|(i, y)| Circle::new((x + 0.36 * jitter(i), *y), 3, c.filled())),
            )?;
        }
        let gain = if l.tuned {
            format!("gain {:.2e} m/N per tick", l.chosen_gain_m_per_n)
        } else {
            "no gain".to_string()
        };
        let at = || EmptyElement::at((x, 0.0));
        chart.draw_series([
            at() + Text::new(l.law.name().to_string(), (0, 6), font(13)),
            at() + Text::new(
                format!("{}/{} succeeded", h.successes, h.runs),
                (0, 23),
                font(11),
            ),
            at() + Text::new(gain, (0, 37), font(11)),
        ])?;
    }
    Ok(())
}

/// A legend under a panel: a line swatch and a text per entry.
fn draw_legend(area: &Panel<'_>, entries: &[(RGBColor, String)]) -> DrawResult {
    let font = ("sans-serif", 12)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, (c, text)) in entries.iter().enumerate() {
        let y = 12 + 18 * k as i32;
        area.draw(&PathElement::new(vec![(64, y), (84, y)], c.stroke_width(2)))?;
        area.draw(&Text::new(text.as_str(), (92, y), font.clone()))?;
    }
    let y = 12 + 18 * entries.len() as i32;
    area.draw(&Circle::new((74, y), 6, BLACK.stroke_width(2)))?;
    area.draw(&Text::new(
        "chosen gain; a red cross: some tuning run failed there",
        (92, y),
        font,
    ))?;
    Ok(())
}

/// The sweep panel; returns its legend entries.
fn draw_sweep(
    area: &Panel<'_>,
    report: &CompareReport,
) -> Result<Vec<(RGBColor, String)>, Box<dyn std::error::Error>> {
    let oct = report
        .procedure
        .sweep_factors
        .iter()
        .fold(0.0f64, |m, f| m.max(f.log2().abs()))
        .max(1.0);
    let all = report
        .laws
        .iter()
        .flat_map(|l| l.sweep.iter().map(|p| p.tuning.internal_rms_median_n));
    let top = all
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        .max(1.0)
        * 1.08;
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "Tuning sweep, seeds 0-{}: median RMS (successful runs)",
                report.procedure.tuning_seeds.saturating_sub(1)
            ),
            ("sans-serif", 15),
        )
        .margin(8)
        .x_label_area_size(48)
        .y_label_area_size(52)
        .build_cartesian_2d((-oct - 0.3)..(oct + 0.3), 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc("gain factor on the law's default, log2 (0: the default)")
        .y_desc("median internal force RMS (N)")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let k = report.procedure.tuning_seeds;
    let mut entries = Vec::new();
    for l in &report.laws {
        let c = law_colour(l.law);
        let pts: Vec<(f64, f64)> = l
            .sweep
            .iter()
            .filter(|p| p.tuning.internal_rms_median_n.is_finite())
            .map(|p| (p.factor.log2(), p.tuning.internal_rms_median_n))
            .collect();
        let chosen = l.sweep.iter().find(|p| p.chosen);
        let label = match chosen {
            Some(p) if l.tuned => format!(
                "{}: chosen factor {} ({}/{} tuning runs succeeded there)",
                l.law.name(),
                format_factor(p.factor),
                p.tuning.successes,
                k
            ),
            Some(p) => format!(
                "{}: the baseline, no gain ({}/{} tuning runs succeeded)",
                l.law.name(),
                p.tuning.successes,
                k
            ),
            None => l.law.name().to_string(),
        };
        entries.push((c, label));
        if l.tuned {
            chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?;
            chart.draw_series(
                l.sweep
                    .iter()
                    .filter(|p| {
                        p.tuning.internal_rms_median_n.is_finite()
                            && p.tuning.successes == p.tuning.runs
                    })
                    .map(|p| {
                        Circle::new(
                            (p.factor.log2(), p.tuning.internal_rms_median_n),
                            3,
                            c.filled(),
                        )
                    }),
            )?;
            chart.draw_series(
                l.sweep
                    .iter()
                    .filter(|p| {
                        p.tuning.internal_rms_median_n.is_finite()
                            && p.tuning.successes < p.tuning.runs
                    })
                    .map(|p| {
                        Cross::new(
                            (p.factor.log2(), p.tuning.internal_rms_median_n),
                            5,
                            RGBColor(0xc0, 0x20, 0x20).stroke_width(2),
                        )
                    }),
            )?;
            if let Some(p) = chosen.filter(|p| p.tuning.internal_rms_median_n.is_finite()) {
                chart.draw_series([Circle::new(
                    (p.factor.log2(), p.tuning.internal_rms_median_n),
                    7,
                    BLACK.stroke_width(2),
                )])?;
            }
        } else if let Some(y) = chosen
            .map(|p| p.tuning.internal_rms_median_n)
            .filter(|v| v.is_finite())
        {
            chart.draw_series(LineSeries::new(
                [(-oct - 0.3, y), (oct + 0.3, y)],
                c.stroke_width(2),
            ))?;
        }
    }
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_are_log_spaced_powers_of_two() {
        assert_eq!(sweep_factors(1, 4.0), vec![1.0]);
        assert_eq!(sweep_factors(3, 4.0), vec![1.0 / 16.0, 1.0, 16.0]);
        let f = sweep_factors(9, 4.0);
        assert_eq!(f.len(), 9);
        for (k, v) in f.iter().enumerate() {
            assert_eq!(*v, (k as f64 - 4.0).exp2());
        }
    }

    #[test]
    fn percentiles_interpolate_like_numpy() {
        let v = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(percentile(&v, 0.5), 2.5);
        assert!((percentile(&v, 0.9) - 3.7).abs() < 1e-12);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 1.0), 4.0);
        assert!(percentile(&[], 0.5).is_nan());
    }

    fn point(factor: f64, successes: usize, rms: f64) -> SweepPoint {
        SweepPoint {
            factor,
            value: factor,
            gain_m_per_n: factor,
            tuning: RunStats {
                runs: 10,
                successes,
                success_rate: successes as f64 / 10.0,
                internal_rms_median_n: rms,
                internal_rms_p90_n: rms,
                internal_peak_median_n: rms,
                internal_peak_p90_n: rms,
                goal_error_median_m: 0.0,
            },
            chosen: false,
        }
    }

    #[test]
    fn selection_prefers_successes_then_rms_then_the_default() {
        let pts = [
            point(0.5, 9, 10.0),
            point(1.0, 10, 30.0),
            point(2.0, 10, 20.0),
        ];
        assert_eq!(select(&pts), 2);
        let pts = [
            point(0.5, 10, 20.0),
            point(1.0, 10, 20.0),
            point(2.0, 10, 20.0),
        ];
        assert_eq!(select(&pts), 1);
        let pts = [point(0.5, 0, f64::NAN), point(2.0, 0, f64::NAN)];
        assert_eq!(select(&pts), 0);
    }
}
