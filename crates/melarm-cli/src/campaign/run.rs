//! One run of a campaign: its id (a hash of its parameters and seed), its
//! random draws, its `melarm transfer` command, and its execution into a
//! line of `runs.jsonl`.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use serde::{Deserialize, Serialize};

use super::{Value, spec_err};
use crate::error::ToolError;
use melarm_sim::{RunOptions, Transfer, TransferConfig, check_goal};

/// A run's id: 16 hex digits of a hash of its normalised parameters
/// (sorted by name, numbers as shortest round-trip decimals) and its seed.
pub(super) fn run_id(params: &BTreeMap<String, Value>, seed: u64) -> String {
    let text = serde_json::json!({ "params": params, "seed": seed }).to_string();
    format!("{:016x}", fnv1a(text.as_bytes()))
}

/// 64-bit FNV-1a: a stable hash (the standard library's may change
/// between releases).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A random parameter's value for one seed: its own stream, from the seed
/// and the name, so that adding a parameter shifts no other draw.
pub(super) fn draw(seed: u64, name: &str, [low, high]: [f64; 2]) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ fnv1a(name.as_bytes()));
    match Uniform::new_inclusive(low, high) {
        Ok(u) => u.sample(&mut rng),
        // Checked finite with low <= high; this is the degenerate case.
        Err(_) => low,
    }
}

/// One run of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Its place in the campaign.
    pub index: usize,
    /// A hash of its parameters and seed, 16 hex digits.
    pub id: String,
    /// Its seed.
    pub seed: u64,
    /// Every parameter the spec sets for it (random draws included).
    pub params: BTreeMap<String, Value>,
    /// Its `melarm transfer` arguments.
    pub args: Vec<String>,
}

impl Run {
    /// `melarm transfer ...`: the command that replays this run.
    pub fn command(&self) -> String {
        format!("melarm transfer {}", self.args.join(" "))
    }

    /// The configuration the run's command line gives.
    ///
    /// # Errors
    /// As `melarm transfer` refuses its arguments.
    pub fn config(&self) -> Result<TransferConfig, ToolError> {
        let mut options =
            RunOptions::from_values(&self.params).map_err(|e| spec_err("params", e))?;
        options.seed = Some(self.seed);
        Ok(options.to_config()?)
    }

    /// Checks the run as `melarm transfer` does before anything moves
    /// (its values, and the planning of its whole path for its goal and
    /// seed: [`check_goal`]): `Some` line of `runs.jsonl` saying why, for a
    /// run refused.
    pub fn check(&self) -> Option<RunResult> {
        let start = std::time::Instant::now();
        let outcome = self.config().and_then(|cfg| Ok(check_goal(&cfg)?));
        outcome
            .err()
            .map(|e| self.result(None, Some(e.to_string()), true, start))
    }

    /// Runs it: the line of `runs.jsonl` (`refused` when the transfer
    /// refuses it before it moves, as [`Run::check`] does).
    pub fn execute(&self) -> RunResult {
        let start = std::time::Instant::now();
        let transfer = match self.config().and_then(|cfg| Ok(Transfer::new(&cfg)?)) {
            Ok(t) => t,
            // A refused goal is a result of the campaign, not its end.
            Err(e) => return self.result(None, Some(e.to_string()), true, start),
        };
        let (summary, error) = match transfer.run() {
            Ok(o) => match serde_json::to_value(&o.summary) {
                Ok(mut v) => {
                    if let Some(m) = v.as_object_mut() {
                        // Wall clock is not a result, and the configuration
                        // is the command's.
                        for k in ["wall_time_s", "real_time_factor", "config"] {
                            m.remove(k);
                        }
                    }
                    (Some(v), None)
                }
                Err(e) => (None, Some(e.to_string())),
            },
            // Stopped while it ran: a run that failed, not one refused.
            Err(e) => (None, Some(e.to_string())),
        };
        self.result(summary, error, false, start)
    }

    fn result(
        &self,
        summary: Option<serde_json::Value>,
        error: Option<String>,
        refused: bool,
        start: std::time::Instant,
    ) -> RunResult {
        RunResult {
            id: self.id.clone(),
            index: self.index,
            seed: self.seed,
            params: self.params.clone(),
            command: self.command(),
            summary,
            error,
            refused,
            wall_time_s: start.elapsed().as_secs_f64(),
        }
    }
}

/// One line of `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The run's id.
    pub id: String,
    /// Its index.
    pub index: usize,
    /// Its seed.
    pub seed: u64,
    /// Its parameters.
    pub params: BTreeMap<String, Value>,
    /// The command that replays it.
    pub command: String,
    /// `summary.json` of `melarm transfer` without the wall-clock fields
    /// and the configuration; `None` for a run refused before it started.
    pub summary: Option<serde_json::Value>,
    /// Why the run was refused (an unreachable goal, ...) or stopped, if
    /// it was.
    pub error: Option<String>,
    /// Refused before it started (an unreachable goal, a path the planner
    /// refuses): not a run that failed, left out of the success rates and
    /// listed in `refused.csv`. A line without it (an older melarm) reads
    /// as not refused.
    #[serde(default)]
    pub refused: bool,
    /// Wall-clock seconds the run took (the one field that differs from
    /// one execution to the next).
    pub wall_time_s: f64,
}

impl RunResult {
    /// The JSON line.
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    pub(super) fn summary_f64(&self, key: &str) -> f64 {
        self.summary
            .as_ref()
            .and_then(|s| s.get(key))
            .and_then(serde_json::Value::as_f64)
            .unwrap_or(f64::NAN)
    }

    /// Whether the transfer succeeded.
    pub fn success(&self) -> bool {
        self.summary
            .as_ref()
            .and_then(|s| s.get("success"))
            .and_then(serde_json::Value::as_bool)
            .unwrap_or(false)
    }
}

#[cfg(test)]
mod tests {
    //! Run ids and random draws.
    use super::*;
    use crate::campaign::CampaignSpec;
    use crate::campaign::fixtures::TOML;

    #[test]
    fn a_random_draw_depends_on_the_seed_and_name_alone() {
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let runs = spec.runs().unwrap();
        let mass = |r: &Run| match r.params["box_mass"] {
            Value::Number(m) => m,
            _ => panic!(),
        };
        for r in &runs {
            // Every grid point at one seed sees the same box.
            assert_eq!(mass(r), mass(&runs[r.seed as usize]));
            assert!((5.0..=15.0).contains(&mass(r)));
        }
        assert_ne!(mass(&runs[0]), mass(&runs[1]));
        // Adding a random parameter shifts no other draw.
        let more = CampaignSpec::from_toml(&TOML.replace(
            "random = { box_mass",
            "random = { sensor_bias = { uniform = [0.0, 1.0] }, box_mass",
        ))
        .unwrap();
        assert_eq!(mass(&more.run(4).unwrap()), mass(&runs[4]));
    }

    #[test]
    fn a_run_id_hashes_the_parameters() {
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let run = spec.run(4).unwrap();
        // The id is the parameters' and the seed's, whatever the command
        // looks like; the command replays the same configuration.
        assert_eq!(run.id, run_id(&run.params, run.seed));
        let mut other = run.params.clone();
        other.insert("sensor_noise".into(), Value::Number(0.25));
        assert_ne!(run_id(&other, run.seed), run.id);
        assert_ne!(run_id(&run.params, run.seed + 1), run.id);
        assert!(run.command().contains("--sensor-noise 0.5"));
    }
}
