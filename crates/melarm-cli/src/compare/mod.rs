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
//!    - `secant` (Eq 27): the gain is [`melarm_sim::SlaveConfig::compliance`], its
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
//!      the sweep divides [`melarm_sim::SlaveConfig::admittance_damping`] by the factor.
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

mod plot;
mod report;
mod runs;
mod stats;
mod tuning;
mod write;

use std::time::Instant;

use serde::Serialize;

use crate::error::ToolError;
use melarm_sim::SimError;
use melarm_sim::{SlaveMode, TransferConfig};

pub use plot::write_compare_svg;
pub use report::{CompareReport, LawReport, Procedure, RUNS_CSV_HEADER, RunRecord, SweepPoint};
pub use stats::{RunStats, percentile};
pub use tuning::sweep_factors;
pub use write::{write_compare, write_compare_json, write_runs_csv};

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

/// The selection rule, in words ([`Procedure::selection`]).
const SELECTION_RULE: &str = "highest success rate on the tuning seeds; ties: lowest median \
internal-force RMS over the successful runs, then the factor nearest 1, then the smaller factor";
/// Which runs the force statistics cover, in words
/// ([`Procedure::force_statistics`]).
const FORCE_STATISTICS: &str = "successful runs only (the counts and success rate cover every run)";

/// An invalid option as [`SimError::InvalidParameter`].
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
    /// [`ToolError::Sim`] ([`SimError::InvalidParameter`]) naming the
    /// first offending option: `seeds`, `tuning_seeds`, `sweep` (each from
    /// 1, at most [`MAX_SEEDS`] seeds and [`MAX_SWEEP_POINTS`] points),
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

/// Runs the comparison: tunes each law's gain on the tuning seeds, then
/// measures every law at its chosen gain on the held-out seeds (see the
/// [module docs](self) for the procedure). Writes nothing; see
/// [`write_compare`].
///
/// # Errors
/// [`ToolError::Sim`] ([`SimError::InvalidParameter`]) for invalid options
/// ([`CompareOptions::validate`]), before anything runs. A transfer that
/// fails or is refused on a seed is not an error: it is a [`RunRecord`]
/// with `success: false`.
pub fn compare(opts: &CompareOptions) -> Result<CompareReport, ToolError> {
    opts.validate()?;
    let wall = Instant::now();
    let factors = sweep_factors(opts.sweep, opts.sweep_octaves);
    let tuning_jobs = tuning::tuning_jobs(opts, &factors);
    let held_total = opts.laws.len() * opts.seeds;
    let threads = runs::worker_threads(opts);
    let bar = runs::progress_bar(opts, tuning_jobs.len() + held_total);
    let tuning_runs = runs::run_all(&opts.base, &tuning_jobs, threads, bar.as_ref());
    let mut laws = tuning::law_reports(opts, &factors, &tuning_runs);

    if let Some(b) = &bar {
        b.set_message("held-out seeds");
    }
    let held_jobs = runs::held_out_jobs(opts, &laws);
    let held_out_runs = runs::run_all(&opts.base, &held_jobs, threads, bar.as_ref());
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
