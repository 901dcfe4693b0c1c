//! Campaigns: many transfers over a grid of parameters, random draws and
//! seeds, on all local cores (`melarm campaign`), resumable, each run
//! replayable alone as the `melarm transfer` command stored with it.
//!
//! A spec (JSON or TOML; see [`CampaignSpec`]) has four keys:
//!
//! ```toml
//! base   = { sensor_noise = 0.5 }                 # fixed for every run
//! grid   = { slave = ["secant", "open-loop"], calibration_error = [0.0, 0.005] }
//! random = { box_mass = { uniform = [5.0, 15.0] } }
//! seeds  = 3                                      # or { first = 1000, count = 3 }, or a list: [1000, 1001]
//! ```
//!
//! The parameters are the run options ([`melarm_sim::RUN_OPTIONS`], the
//! options of `melarm transfer` in snake case): `slave`, `goal`
//! (`[x, y, z]`), `ideal`, `calibration_error`, `sensor_noise`,
//! `sensor_bias`, `model_error`, `physics_hz`, `box_mass`, `duration` and
//! `plan_margin` (degrees); the seed is each run's own.
//!
//! **Runs.** The grid is the cartesian product of its lists (keys in
//! alphabetical order, the last fastest), and every grid point runs every
//! seed: run `index = point * seeds + k`. A random parameter is drawn for
//! each run from its seed and the parameter's name alone, so every grid
//! point at one seed sees the same draw (the laws are compared under the
//! same disturbances). A run's configuration comes from its parameters
//! through the same declaration as `melarm transfer`'s flags, and the
//! command stored with it (numbers written as shortest round-trip
//! decimals) replays it: the same summary. Its id is a hash of its
//! normalised parameters and seed (not of the command's spelling, so a
//! renamed flag keeps every stored campaign).
//!
//! **Size.** A campaign has at most [`MAX_RUNS`] runs (a million: some
//! 40 core-hours); a larger one is refused from its sizes alone (grid
//! points x seeds), before a run is built, with how to split it: the same
//! spec in several directories, each with its own range of seeds
//! (`seeds = { first = 0, count = 4629 }`, then `{ first = 4629, count =
//! 4629 }`, ...). A run's id does not depend on how the seeds are given, so
//! the parts' runs are the whole campaign's. The runs are built one at a
//! time as they start, never all at once.
//!
//! **Refused runs.** Before any run starts, every pending run's goal is
//! checked as `melarm transfer` checks it (the planning of its whole path,
//! [`melarm_sim::check_goal`], on the worker threads: the calibration
//! error's direction depends on the seed, so each run is checked). A
//! refused run is written to `runs.jsonl` as refused (`"refused": true`,
//! the reason in `error`), listed in `DIR/refused.csv`, counted in the
//! report's `refused` column and left out of its success rates and
//! statistics; [`CampaignOptions::warn`] says so on stderr at the start.
//!
//! **Files.** `DIR/spec.json` (the spec, normalised), `DIR/runs.jsonl` (a
//! line per finished run, appended and flushed as each finishes, in the
//! order they finish), `DIR/report.csv`, `DIR/refused.csv` and
//! `DIR/campaign.svg` (success rate and internal force against each swept
//! parameter, per law). Rerun
//! with the same spec and directory, a campaign skips the runs already in
//! `runs.jsonl` (a line cut short by a kill is dropped and rerun), so an
//! interrupted campaign loses nothing that finished.
//!
//! The code, by job: [`CampaignSpec`] (parsing, checking, the run order),
//! [`Run`] and [`RunResult`] (a run's id, draws and execution),
//! [`CampaignDir`] (the files, resuming), [`run_campaign`] (the runs on
//! every core) and [`report()`] (the rows of `report.csv`, drawn as
//! `campaign.svg`).

use crate::error::ToolError;

mod dir;
mod plot;
mod pool;
mod report;
mod run;
mod spec;

pub use dir::CampaignDir;
pub use pool::{
    CampaignOptions, CampaignOutcome, refuse_pending, run_campaign, run_campaign_until,
};
pub use report::{ReportRow, report};
pub use run::{Run, RunResult};
pub use spec::{CampaignSpec, MAX_RUNS, Seeds, UniformDraw};

/// One parameter's value (the run options' values).
pub use melarm_sim::OptionValue as Value;

/// A malformed spec (or run, or directory) error naming its key.
fn spec_err(key: impl Into<String>, reason: impl Into<String>) -> ToolError {
    ToolError::CampaignSpec {
        key: key.into(),
        reason: reason.into(),
    }
}

/// What the unit tests of every part share: the spec of the module docs and
/// the key of a spec error.
#[cfg(test)]
mod fixtures {
    use super::{Run, RunResult};
    use crate::error::ToolError;

    /// A result of `r` made up for a test, without running it.
    pub(super) fn result_of(
        r: &Run,
        summary: Option<serde_json::Value>,
        error: Option<String>,
        refused: bool,
    ) -> RunResult {
        RunResult {
            id: r.id.clone(),
            index: r.index,
            seed: r.seed,
            params: r.params.clone(),
            command: r.command(),
            summary,
            error,
            refused,
            wall_time_s: 0.0,
        }
    }

    pub(super) const TOML: &str = r#"
base   = { sensor_noise = 0.5 }
grid   = { slave = ["secant", "open-loop"], calibration_error = [0.0, 0.005] }
random = { box_mass = { uniform = [5.0, 15.0] } }
seeds  = 3
"#;

    pub(super) fn key_of(e: ToolError) -> String {
        match e {
            ToolError::CampaignSpec { key, .. } => key,
            other => panic!("not a spec error: {other}"),
        }
    }
}
