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
//! seeds  = 3                                      # or a list: [1000, 1001]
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
//! **Files.** `DIR/spec.json` (the spec, normalised), `DIR/runs.jsonl` (a
//! line per finished run, appended and flushed as each finishes, in the
//! order they finish), `DIR/report.csv` and `DIR/campaign.svg` (success
//! rate and internal force against each swept parameter, per law). Rerun
//! with the same spec and directory, a campaign skips the runs already in
//! `runs.jsonl` (a line cut short by a kill is dropped and rerun), so an
//! interrupted campaign loses nothing that finished.

use std::collections::{BTreeMap, HashSet};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use serde::{Deserialize, Serialize};

use crate::error::ToolError;
use crate::files::io_err;
use melarm_sim::SimError;
use melarm_sim::options::{OptionKind as Kind, RunOption, SLAVE_LAWS, for_config_field, surface};
use melarm_sim::simulate_transfer;
use melarm_sim::{RUN_OPTIONS, RunOptions, TransferConfig};

/// One parameter's value (the run options' values).
pub use melarm_sim::OptionValue as Value;

/// A random parameter: uniform on `[low, high]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UniformDraw {
    /// `[low, high]`.
    pub uniform: [f64; 2],
}

/// A parsed, checked campaign spec (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignSpec {
    /// Fixed parameters.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub base: BTreeMap<String, Value>,
    /// Swept parameters: every combination of their values (none: one
    /// point, the base).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub grid: BTreeMap<String, Vec<Value>>,
    /// Parameters drawn for each run from its seed.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub random: BTreeMap<String, UniformDraw>,
    /// The seeds every grid point runs.
    pub seeds: Vec<u64>,
}

fn spec_err(key: impl Into<String>, reason: impl Into<String>) -> ToolError {
    ToolError::CampaignSpec {
        key: key.into(),
        reason: reason.into(),
    }
}

/// The campaign parameters: the run options a spec may set.
fn parameters() -> impl Iterator<Item = &'static RunOption> {
    RUN_OPTIONS.iter().filter(|o| o.on(surface::CAMPAIGN))
}

fn kind_of(key: &str, name: &str) -> Result<Kind, ToolError> {
    parameters()
        .find(|p| p.name == name)
        .map(|p| p.kind)
        .ok_or_else(|| {
            let known: Vec<_> = parameters().map(|p| p.name).collect();
            let hint = if name == "seed" {
                "the seeds come from the key `seeds`".to_string()
            } else {
                format!("unknown parameter (one of {})", known.join(", "))
            };
            spec_err(key, hint)
        })
}

/// A finite number, or an error naming `key`.
fn number(key: &str, v: &serde_json::Value) -> Result<f64, ToolError> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| spec_err(key, format!("must be a finite number, got {v}")))
}

fn parse_value(key: &str, kind: Kind, v: &serde_json::Value) -> Result<Value, ToolError> {
    match kind {
        Kind::Law => match v.as_str() {
            Some(s) if SLAVE_LAWS.iter().any(|(n, _)| *n == s) => Ok(Value::Text(s.to_string())),
            _ => Err(spec_err(
                key,
                format!(
                    "must be one of {}, got {v}",
                    SLAVE_LAWS.map(|(n, _)| n).join(", ")
                ),
            )),
        },
        // Not a campaign parameter (each run's seed is its own).
        Kind::Seed => Err(spec_err(key, "the seeds come from the key `seeds`")),
        Kind::Flag => v
            .as_bool()
            .map(Value::Flag)
            .ok_or_else(|| spec_err(key, format!("must be true or false, got {v}"))),
        Kind::Point => {
            let a = v
                .as_array()
                .filter(|a| a.len() == 3)
                .ok_or_else(|| spec_err(key, format!("must be [x, y, z] in metres, got {v}")))?;
            Ok(Value::Point([
                number(key, &a[0])?,
                number(key, &a[1])?,
                number(key, &a[2])?,
            ]))
        }
        Kind::Number { positive } => bounded(key, positive, v).map(Value::Number),
    }
}

/// A finite number at least 0 (above 0 when `positive`).
fn bounded(key: &str, positive: bool, v: &serde_json::Value) -> Result<f64, ToolError> {
    let x = number(key, v)?;
    if x < 0.0 || (positive && x == 0.0) {
        let what = if positive { "above 0" } else { "at least 0" };
        return Err(spec_err(key, format!("must be {what}, got {x}")));
    }
    Ok(x)
}

fn table<'a>(
    key: &str,
    v: &'a serde_json::Value,
) -> Result<&'a serde_json::Map<String, serde_json::Value>, ToolError> {
    v.as_object()
        .ok_or_else(|| spec_err(key, format!("must be a table of parameters, got {v}")))
}

impl CampaignSpec {
    /// Reads a spec file: TOML for `.toml`, JSON for `.json`.
    ///
    /// # Errors
    /// [`ToolError::Io`] when it cannot be read, [`ToolError::CampaignSpec`]
    /// for another extension or a malformed spec.
    pub fn from_path(path: &Path) -> Result<CampaignSpec, ToolError> {
        let text = std::fs::read_to_string(path).map_err(io_err(path))?;
        match path.extension().and_then(|e| e.to_str()) {
            Some("toml") => CampaignSpec::from_toml(&text),
            Some("json") => CampaignSpec::from_json(&text),
            _ => Err(spec_err(
                "file",
                format!("{} must end in .toml or .json", path.display()),
            )),
        }
    }

    /// Parses a JSON spec.
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] naming the first bad key.
    pub fn from_json(text: &str) -> Result<CampaignSpec, ToolError> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| spec_err("file", format!("not JSON: {e}")))?;
        CampaignSpec::from_value(&v)
    }

    /// Parses a TOML spec.
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] naming the first bad key.
    pub fn from_toml(text: &str) -> Result<CampaignSpec, ToolError> {
        let v: serde_json::Value = toml::from_str(text)
            .map_err(|e| spec_err("file", format!("not TOML: {}", e.message())))?;
        CampaignSpec::from_value(&v)
    }

    /// Checks a spec given as a JSON value (what JSON, TOML and a Python
    /// dict all become).
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] naming the first bad key: an unknown key
    /// or parameter, a value of the wrong type or out of its domain, an
    /// empty grid or grid list, a repeated grid value, a parameter set
    /// twice, seeds that are not a positive count or a list of distinct
    /// seeds.
    pub fn from_value(v: &serde_json::Value) -> Result<CampaignSpec, ToolError> {
        let top = v
            .as_object()
            .ok_or_else(|| spec_err("spec", "must be a table with base, grid, random, seeds"))?;
        if let Some(k) = top
            .keys()
            .find(|k| !["base", "grid", "random", "seeds"].contains(&k.as_str()))
        {
            return Err(spec_err(
                k.as_str(),
                "unknown key (the keys are base, grid, random and seeds)",
            ));
        }
        let mut spec = CampaignSpec {
            base: BTreeMap::new(),
            grid: BTreeMap::new(),
            random: BTreeMap::new(),
            seeds: vec![0],
        };
        let mut seen = HashSet::new();
        let mut once = |key: &str, name: &str| {
            if seen.insert(name.to_string()) {
                Ok(())
            } else {
                Err(spec_err(
                    key,
                    "set in more than one of base, grid and random",
                ))
            }
        };
        if let Some(b) = top.get("base") {
            for (name, v) in table("base", b)? {
                let key = format!("base.{name}");
                let kind = kind_of(&key, name)?;
                once(&key, name)?;
                spec.base.insert(name.clone(), parse_value(&key, kind, v)?);
            }
        }
        if let Some(g) = top.get("grid") {
            let g = table("grid", g)?;
            if g.is_empty() {
                return Err(spec_err(
                    "grid",
                    "empty (leave it out to run the base alone)",
                ));
            }
            for (name, v) in g {
                let key = format!("grid.{name}");
                let kind = kind_of(&key, name)?;
                once(&key, name)?;
                spec.grid.insert(name.clone(), parse_list(&key, kind, v)?);
            }
        }
        if let Some(r) = top.get("random") {
            for (name, v) in table("random", r)? {
                let key = format!("random.{name}");
                let kind = kind_of(&key, name)?;
                once(&key, name)?;
                let uniform = parse_uniform(&key, kind, v)?;
                spec.random.insert(name.clone(), UniformDraw { uniform });
            }
        }
        if let Some(s) = top.get("seeds") {
            spec.seeds = parse_seeds(s)?;
        }
        // Every run checked as `melarm transfer` checks it (values in
        // their domains, the planning margin's bound), before any runs.
        spec.runs()?;
        Ok(spec)
    }

    /// The spec as normalised JSON (what `DIR/spec.json` holds).
    pub fn to_json(&self) -> String {
        // A spec of these types always serialises.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// How many runs: grid points times seeds.
    pub fn len(&self) -> usize {
        self.grid.values().map(Vec::len).product::<usize>() * self.seeds.len()
    }

    /// Whether the spec has no runs (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every run, in index order, each checked.
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] naming the key that makes a run invalid.
    pub fn runs(&self) -> Result<Vec<Run>, ToolError> {
        (0..self.len()).map(|i| self.run(i)).collect()
    }

    /// Run `index` (see the module docs for the order), checked.
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] for an index past the end or a run that
    /// `melarm transfer` would refuse as invalid.
    pub fn run(&self, index: usize) -> Result<Run, ToolError> {
        if index >= self.len() {
            return Err(spec_err(
                "index",
                format!("{index} past the {} runs", self.len()),
            ));
        }
        let k = index % self.seeds.len();
        let mut point = index / self.seeds.len();
        let seed = self.seeds[k];
        let mut params = self.base.clone();
        // The last grid key varies fastest.
        for (name, values) in self.grid.iter().rev() {
            params.insert(name.clone(), values[point % values.len()].clone());
            point /= values.len();
        }
        for (name, d) in &self.random {
            params.insert(name.clone(), Value::Number(draw(seed, name, d.uniform)));
        }
        let mut args = Vec::new();
        for p in parameters() {
            match params.get(p.name) {
                Some(Value::Flag(false)) | None => {}
                Some(Value::Flag(true)) => args.push(p.flag()),
                Some(v) => args.extend([p.flag(), v.arg()]),
            }
        }
        args.extend(["--seed".to_string(), seed.to_string()]);
        let run = Run {
            index,
            id: run_id(&params, seed),
            seed,
            params,
            args,
        };
        let cfg = run.config().map_err(|e| self.blame(&run, e))?;
        cfg.validate().map_err(|e| self.blame(&run, e.into()))?;
        Ok(run)
    }

    /// An invalid run's error, as the spec key that set the value.
    fn blame(&self, run: &Run, e: ToolError) -> ToolError {
        let param = match &e {
            ToolError::Sim(SimError::InvalidParameter { name, .. }) => {
                for_config_field(name).map(|o| o.name)
            }
            _ => None,
        };
        let key = match param {
            Some(p) if self.grid.contains_key(p) => format!("grid.{p}"),
            Some(p) if self.random.contains_key(p) => format!("random.{p}"),
            Some(p) => format!("base.{p}"),
            None => format!("run {}", run.index),
        };
        spec_err(key, format!("{e} (in `{}`)", run.command()))
    }
}

/// A grid list: values of `kind`, at least one, none twice.
fn parse_list(key: &str, kind: Kind, v: &serde_json::Value) -> Result<Vec<Value>, ToolError> {
    let list = v
        .as_array()
        .ok_or_else(|| spec_err(key, format!("must be a list of values, got {v}")))?;
    if list.is_empty() {
        return Err(spec_err(key, "empty list"));
    }
    let mut values = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let value = parse_value(&format!("{key}[{i}]"), kind, item)?;
        if values.contains(&value) {
            return Err(spec_err(format!("{key}[{i}]"), "repeats an earlier value"));
        }
        values.push(value);
    }
    Ok(values)
}

/// `{ uniform = [low, high] }` of a number parameter, `low <= high`.
fn parse_uniform(key: &str, kind: Kind, v: &serde_json::Value) -> Result<[f64; 2], ToolError> {
    let Kind::Number { positive } = kind else {
        return Err(spec_err(key, "only numbers can be drawn"));
    };
    let bounds = v
        .get("uniform")
        .and_then(|u| u.as_array())
        .filter(|a| a.len() == 2 && v.as_object().is_some_and(|o| o.len() == 1))
        .ok_or_else(|| spec_err(key, format!("must be {{ uniform = [low, high] }}, got {v}")))?;
    let mut lh = [0.0; 2];
    for (i, b) in bounds.iter().enumerate() {
        lh[i] = bounded(&format!("{key}.uniform[{i}]"), positive, b)?;
    }
    if lh[0] > lh[1] {
        return Err(spec_err(key, format!("low {} above high {}", lh[0], lh[1])));
    }
    Ok(lh)
}

fn parse_seeds(s: &serde_json::Value) -> Result<Vec<u64>, ToolError> {
    if let Some(n) = s.as_u64() {
        if n == 0 || n > 100_000_000 {
            return Err(spec_err(
                "seeds",
                format!("must be 1 to 1e8 seeds, got {n}"),
            ));
        }
        return Ok((0..n).collect());
    }
    let list = s.as_array().filter(|a| !a.is_empty()).ok_or_else(|| {
        spec_err(
            "seeds",
            format!("must be a count or a list of seeds, got {s}"),
        )
    })?;
    let mut out = Vec::with_capacity(list.len());
    for (i, v) in list.iter().enumerate() {
        let seed = v
            .as_u64()
            .ok_or_else(|| spec_err(format!("seeds[{i}]"), format!("not a seed: {v}")))?;
        if out.contains(&seed) {
            return Err(spec_err(format!("seeds[{i}]"), "repeats an earlier seed"));
        }
        out.push(seed);
    }
    Ok(out)
}

/// A run's id: 16 hex digits of a hash of its normalised parameters
/// (sorted by name, numbers as shortest round-trip decimals) and its seed.
fn run_id(params: &BTreeMap<String, Value>, seed: u64) -> String {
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
fn draw(seed: u64, name: &str, [low, high]: [f64; 2]) -> f64 {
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
    /// A hash of its command line, 16 hex digits.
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

    /// Runs it: the line of `runs.jsonl`.
    pub fn execute(&self) -> RunResult {
        let start = std::time::Instant::now();
        let outcome = self.config().and_then(|cfg| Ok(simulate_transfer(&cfg)?));
        let (summary, error) = match outcome {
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
            // A refused goal is a result of the campaign, not its end.
            Err(e) => (None, Some(e.to_string())),
        };
        RunResult {
            id: self.id.clone(),
            index: self.index,
            seed: self.seed,
            params: self.params.clone(),
            command: self.command(),
            summary,
            error,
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
    /// Why the run was refused (an unreachable goal, ...), if it was.
    pub error: Option<String>,
    /// Wall-clock seconds the run took (the one field that differs from
    /// one execution to the next).
    pub wall_time_s: f64,
}

impl RunResult {
    /// The JSON line.
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    fn summary_f64(&self, key: &str) -> f64 {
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

/// A campaign's directory.
#[derive(Debug, Clone)]
pub struct CampaignDir {
    dir: PathBuf,
}

impl CampaignDir {
    /// Opens (or creates) `dir` for `spec`: writes `spec.json`, or checks
    /// that the one there is this spec, and drops a last line of
    /// `runs.jsonl` that a kill cut short.
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] (key `out`) when `dir` holds another
    /// campaign; [`ToolError::Io`].
    pub fn open(dir: &Path, spec: &CampaignSpec) -> Result<CampaignDir, ToolError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let spec_path = dir.join("spec.json");
        let text = spec.to_json() + "\n";
        match std::fs::read_to_string(&spec_path) {
            Ok(old) => {
                let same = serde_json::from_str::<CampaignSpec>(&old).is_ok_and(|o| &o == spec);
                if !same {
                    return Err(spec_err(
                        "out",
                        format!(
                            "{} holds another campaign (its spec.json differs); use a new directory",
                            dir.display()
                        ),
                    ));
                }
            }
            Err(_) => std::fs::write(&spec_path, text).map_err(io_err(&spec_path))?,
        }
        let d = CampaignDir {
            dir: dir.to_path_buf(),
        };
        d.drop_torn_line()?;
        Ok(d)
    }

    /// `runs.jsonl`.
    pub fn runs_path(&self) -> PathBuf {
        self.dir.join("runs.jsonl")
    }

    /// A kill while a line was written leaves it without its newline:
    /// cut it off, so that the run is done again.
    fn drop_torn_line(&self) -> Result<(), ToolError> {
        let path = self.runs_path();
        let Ok(bytes) = std::fs::read(&path) else {
            return Ok(());
        };
        let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        if keep < bytes.len() {
            let f = OpenOptions::new()
                .write(true)
                .open(&path)
                .map_err(io_err(&path))?;
            f.set_len(keep as u64).map_err(io_err(&path))?;
        }
        Ok(())
    }

    /// The results in `runs.jsonl`, in file order.
    ///
    /// # Errors
    /// [`ToolError::Io`]; [`ToolError::CampaignSpec`] (key `runs.jsonl`) for
    /// a line that is not a result.
    pub fn results(&self) -> Result<Vec<RunResult>, ToolError> {
        let path = self.runs_path();
        let Ok(f) = File::open(&path) else {
            return Ok(Vec::new());
        };
        let mut out = Vec::new();
        for (n, line) in BufReader::new(f).lines().enumerate() {
            let line = line.map_err(io_err(&path))?;
            let r = serde_json::from_str(&line).map_err(|e| {
                spec_err(
                    "runs.jsonl",
                    format!("line {} is not a run result: {e}", n + 1),
                )
            })?;
            out.push(r);
        }
        Ok(out)
    }

    /// The runs of `spec` not yet in `runs.jsonl`, in index order.
    ///
    /// # Errors
    /// As [`CampaignDir::results`] and [`CampaignSpec::runs`];
    /// [`ToolError::CampaignSpec`] (key `runs.jsonl`) when the file holds a
    /// run that is not one of the spec's (a campaign written by a melarm
    /// whose run ids differ), so that nothing is run twice or counted twice.
    pub fn pending(&self, spec: &CampaignSpec) -> Result<Vec<Run>, ToolError> {
        let done: HashSet<String> = self.results()?.into_iter().map(|r| r.id).collect();
        let runs = spec.runs()?;
        let known: HashSet<&str> = runs.iter().map(|r| r.id.as_str()).collect();
        if let Some(stray) = done.iter().find(|id| !known.contains(id.as_str())) {
            return Err(spec_err(
                "runs.jsonl",
                format!(
                    "holds run {stray}, which is not a run of this spec (run ids are a hash of \
                     each run's parameters; a campaign directory written by another version \
                     of melarm cannot be resumed): start the campaign in a new directory"
                ),
            ));
        }
        Ok(runs.into_iter().filter(|r| !done.contains(&r.id)).collect())
    }

    /// Appends result lines and flushes them to the file.
    ///
    /// # Errors
    /// [`ToolError::Io`].
    pub fn append(&self, lines: &[String]) -> Result<(), ToolError> {
        let path = self.runs_path();
        let mut f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(io_err(&path))?;
        let mut text = String::new();
        for l in lines {
            text.push_str(l);
            text.push('\n');
        }
        f.write_all(text.as_bytes()).map_err(io_err(&path))?;
        f.flush().map_err(io_err(&path))
    }

    /// Writes `report.csv` and `campaign.svg` from `runs.jsonl`.
    ///
    /// # Errors
    /// [`ToolError::Io`], and as [`CampaignDir::results`].
    pub fn write_report(&self, spec: &CampaignSpec) -> Result<Vec<ReportRow>, ToolError> {
        let rows = report(spec, &self.results()?);
        let csv = self.dir.join("report.csv");
        let mut text = String::from(ReportRow::HEADER);
        text.push('\n');
        for r in &rows {
            text.push_str(&r.csv());
            text.push('\n');
        }
        std::fs::write(&csv, text).map_err(io_err(&csv))?;
        crate::campaign_plot::write_svg(&rows, &self.dir.join("campaign.svg"))?;
        Ok(rows)
    }
}

/// Options of [`run_campaign`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CampaignOptions {
    /// Worker threads; 0: every core.
    pub jobs: usize,
    /// A progress bar with an ETA on stderr (when it is a terminal).
    pub progress: bool,
}

/// What a campaign did.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignOutcome {
    /// Runs in the spec.
    pub total: usize,
    /// Runs already done before this call.
    pub skipped: usize,
    /// Runs done by this call (fewer than the pending ones when stopped).
    pub ran: usize,
    /// The report's rows.
    pub report: Vec<ReportRow>,
}

/// Runs every run of `spec` not yet in `out/runs.jsonl` on `opts.jobs`
/// threads, appending each result as it finishes, then writes the report.
///
/// # Errors
/// As [`CampaignDir::open`], [`CampaignDir::pending`] and the writes.
pub fn run_campaign(
    spec: &CampaignSpec,
    out: &Path,
    opts: CampaignOptions,
) -> Result<CampaignOutcome, ToolError> {
    run_campaign_until(spec, out, opts, &AtomicBool::new(false))
}

/// [`run_campaign`] that starts no new run once `stop` is set (the runs
/// under way finish and are written); the report covers what is done.
///
/// # Errors
/// As [`run_campaign`].
pub fn run_campaign_until(
    spec: &CampaignSpec,
    out: &Path,
    opts: CampaignOptions,
    stop: &AtomicBool,
) -> Result<CampaignOutcome, ToolError> {
    let dir = CampaignDir::open(out, spec)?;
    let pending = dir.pending(spec)?;
    let total = spec.len();
    let bar = (opts.progress && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let b = indicatif::ProgressBar::new(total as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_position((total - pending.len()) as u64);
        b.reset_eta();
        b
    });
    let jobs = match opts.jobs {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    let mut written = Ok(());
    let mut ran = 0;
    for_each_parallel(&pending, jobs, stop, Run::execute, |r| {
        if written.is_ok() {
            written = dir.append(&[r.to_line()]);
        }
        ran += 1;
        if let Some(b) = &bar {
            b.inc(1);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    written?;
    Ok(CampaignOutcome {
        total,
        skipped: total - pending.len(),
        ran,
        report: dir.write_report(spec)?,
    })
}

/// Runs `work` on every item on `jobs` threads and hands each result to
/// `sink` on the calling thread as soon as it is ready (in finishing
/// order); no item starts once `stop` is set.
pub(crate) fn for_each_parallel<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    stop: &AtomicBool,
    work: impl Fn(&T) -> R + Sync,
    mut sink: impl FnMut(R),
) {
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel();
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, items.len().max(1)) {
            let tx = tx.clone();
            let (next, work) = (&next, &work);
            s.spawn(move || {
                while let Some(item) = items.get(next.fetch_add(1, Ordering::Relaxed)) {
                    if stop.load(Ordering::Relaxed) || tx.send(work(item)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for r in rx {
            sink(r);
        }
    });
}

/// One row of `report.csv`: the runs of one law at one value of one swept
/// parameter (a random parameter's range cut into five equal bins).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportRow {
    /// The swept parameter (empty when nothing but the law varies).
    pub parameter: String,
    /// Its value (a bin's centre for a random parameter), as text.
    pub value: String,
    /// The value as a number where it is one (NaN otherwise).
    pub x: f64,
    /// The slave law.
    pub slave: String,
    /// Runs.
    pub runs: usize,
    /// Successful runs.
    pub successes: usize,
    /// Internal force RMS over the successful runs: quartiles, N.
    pub internal_rms_n: [f64; 3],
    /// Median internal force peak of the successful runs, N.
    pub internal_peak_median_n: f64,
}

impl ReportRow {
    /// The CSV header.
    pub const HEADER: &'static str = "parameter,value,slave,runs,successes,success_rate,internal_rms_p25_n,internal_rms_median_n,internal_rms_p75_n,internal_peak_median_n";

    /// Success rate, 0 to 1.
    pub fn success_rate(&self) -> f64 {
        self.successes as f64 / self.runs.max(1) as f64
    }

    fn csv(&self) -> String {
        let [a, b, c] = self.internal_rms_n;
        format!(
            "{},{},{},{},{},{},{a},{b},{c},{}",
            self.parameter,
            self.value.replace(',', " "),
            self.slave,
            self.runs,
            self.successes,
            self.success_rate(),
            self.internal_peak_median_n
        )
    }
}

/// A swept parameter's label and number of a run, if the run has it.
type SweptValue = Box<dyn Fn(&RunResult) -> Option<(String, f64)>>;

/// The slave law of a run.
fn law_of(r: &RunResult) -> String {
    match r.params.get("slave") {
        Some(Value::Text(s)) => s.clone(),
        _ => "secant".to_string(),
    }
}

/// The swept parameters of a spec: the grid's (the law aside) and the
/// random ones (in five equal bins); a single unnamed one when only the
/// law varies.
fn swept(spec: &CampaignSpec) -> Vec<(String, SweptValue)> {
    let mut out: Vec<(String, SweptValue)> = Vec::new();
    for name in spec.grid.keys().filter(|k| *k != "slave") {
        let n = name.clone();
        out.push((
            name.clone(),
            Box::new(move |r| {
                r.params.get(&n).map(|v| match v {
                    Value::Number(x) => (format!("{x}"), *x),
                    Value::Flag(b) => (b.to_string(), f64::from(u8::from(*b))),
                    other => (other.arg(), f64::NAN),
                })
            }),
        ));
    }
    for (name, d) in &spec.random {
        let (n, [lo, hi]) = (name.clone(), d.uniform);
        out.push((
            name.clone(),
            Box::new(move |r| match r.params.get(&n) {
                Some(Value::Number(x)) => {
                    let w = (hi - lo) / 5.0;
                    let bin = if w > 0.0 {
                        ((x - lo) / w).floor().clamp(0.0, 4.0)
                    } else {
                        0.0
                    };
                    let c = lo + (bin + 0.5) * w;
                    Some((format!("{c}"), c))
                }
                _ => None,
            }),
        ));
    }
    if out.is_empty() {
        out.push((String::new(), Box::new(|_| Some((String::new(), f64::NAN)))));
    }
    out
}

/// The statistics of one group of runs.
fn group_row(parameter: &str, value: (&str, f64), slave: &str, runs: &[&RunResult]) -> ReportRow {
    let ok: Vec<&&RunResult> = runs.iter().filter(|r| r.success()).collect();
    let finite = |key: &str| -> Vec<f64> {
        ok.iter()
            .map(|r| r.summary_f64(key))
            .filter(|v| v.is_finite())
            .collect()
    };
    let (rms, peak) = (
        finite("internal_force_rms_n"),
        finite("internal_force_peak_n"),
    );
    let q = |v: &[f64], p| {
        if v.is_empty() {
            f64::NAN
        } else {
            crate::compare::percentile(v, p)
        }
    };
    ReportRow {
        parameter: parameter.to_string(),
        value: value.0.to_string(),
        x: value.1,
        slave: slave.to_string(),
        runs: runs.len(),
        successes: ok.len(),
        internal_rms_n: [q(&rms, 0.25), q(&rms, 0.5), q(&rms, 0.75)],
        internal_peak_median_n: q(&peak, 0.5),
    }
}

/// The report's rows: for each swept parameter, each law (in the order
/// secant, open-loop, admittance) and each value (in increasing order).
pub fn report(spec: &CampaignSpec, results: &[RunResult]) -> Vec<ReportRow> {
    let mut laws: Vec<String> = results.iter().map(law_of).collect();
    laws.sort_by_key(|l| SLAVE_LAWS.iter().position(|(k, _)| k == l));
    laws.dedup();
    let mut rows = Vec::new();
    for (param, key) in &swept(spec) {
        // (law, numeric order, label) -> (number, runs)
        let mut groups: BTreeMap<(usize, u64, String), (f64, Vec<&RunResult>)> = BTreeMap::new();
        for r in results {
            if let Some((label, x)) = key(r) {
                let law = laws.iter().position(|l| *l == law_of(r)).unwrap_or(0);
                let order = if x.is_nan() { 0 } else { monotonic(x) };
                groups
                    .entry((law, order, label))
                    .or_insert((x, Vec::new()))
                    .1
                    .push(r);
            }
        }
        for ((law, _, label), (x, runs)) in &groups {
            rows.push(group_row(param, (label, *x), &laws[*law], runs));
        }
    }
    rows
}

/// An order-preserving map of finite floats to integers.
fn monotonic(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

#[cfg(test)]
mod tests {
    //! Specs, run order, draws and the directory; whole campaigns run in
    //! `tests/campaign.rs` and the Python tests.
    use super::*;

    const TOML: &str = r#"
base   = { sensor_noise = 0.5 }
grid   = { slave = ["secant", "open-loop"], calibration_error = [0.0, 0.005] }
random = { box_mass = { uniform = [5.0, 15.0] } }
seeds  = 3
"#;

    fn key_of(e: ToolError) -> String {
        match e {
            ToolError::CampaignSpec { key, .. } => key,
            other => panic!("not a spec error: {other}"),
        }
    }

    fn json_err(text: &str) -> String {
        key_of(CampaignSpec::from_json(text).unwrap_err())
    }

    #[test]
    fn the_issue_spec_is_twelve_runs_in_order_and_toml_equals_json() {
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let json = CampaignSpec::from_json(
            r#"{"base": {"sensor_noise": 0.5},
                "grid": {"slave": ["secant", "open-loop"], "calibration_error": [0.0, 0.005]},
                "random": {"box_mass": {"uniform": [5.0, 15.0]}}, "seeds": 3}"#,
        )
        .unwrap();
        assert_eq!(spec, json);
        assert_eq!(CampaignSpec::from_json(&spec.to_json()).unwrap(), spec);
        let runs = spec.runs().unwrap();
        assert_eq!(runs.len(), 12);
        // Grid keys alphabetical (calibration_error, slave), the last
        // fastest, seeds innermost.
        let p = |i: usize, k: &str| runs[i].params[k].clone();
        assert_eq!(p(0, "calibration_error"), Value::Number(0.0));
        assert_eq!(p(0, "slave"), Value::Text("secant".into()));
        assert_eq!(p(3, "slave"), Value::Text("open-loop".into()));
        assert_eq!(p(6, "calibration_error"), Value::Number(0.005));
        assert_eq!(
            runs.iter().map(|r| r.seed).collect::<Vec<_>>()[..4],
            [0, 1, 2, 0]
        );
        let ids: HashSet<_> = runs.iter().map(|r| r.id.clone()).collect();
        assert_eq!(ids.len(), 12);
        for r in &runs {
            assert_eq!(r.index, runs.iter().position(|x| x.id == r.id).unwrap());
            let cfg = r.config().unwrap();
            let Value::Number(m) = r.params["box_mass"] else {
                panic!()
            };
            assert_eq!(cfg.box_mass, m);
            assert_eq!(cfg.seed, r.seed);
            assert_eq!(cfg.sensors.torque_noise, 0.5);
        }
    }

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
    fn malformed_specs_name_their_key() {
        assert_eq!(json_err(r#"{"bsae": {}}"#), "bsae");
        assert_eq!(json_err(r#"{"base": {"box_mas": 3}}"#), "base.box_mas");
        assert_eq!(json_err(r#"{"base": {"seed": 3}}"#), "base.seed");
        assert_eq!(json_err(r#"{"base": {"box_mass": -1}}"#), "base.box_mass");
        assert_eq!(
            json_err(r#"{"grid": {"box_mass": [5, -1]}}"#),
            "grid.box_mass[1]"
        );
        assert_eq!(json_err(r#"{"grid": {}}"#), "grid");
        assert_eq!(json_err(r#"{"grid": {"box_mass": []}}"#), "grid.box_mass");
        assert_eq!(
            json_err(r#"{"grid": {"box_mass": [5, 5]}}"#),
            "grid.box_mass[1]"
        );
        assert_eq!(
            json_err(r#"{"grid": {"slave": ["secnat"]}}"#),
            "grid.slave[0]"
        );
        assert_eq!(json_err(r#"{"grid": {"goal": [[0, 1]]}}"#), "grid.goal[0]");
        assert_eq!(
            json_err(r#"{"random": {"box_mass": {"uniform": [-5, 5]}}}"#),
            "random.box_mass.uniform[0]"
        );
        assert_eq!(
            json_err(r#"{"random": {"box_mass": {"uniform": [9, 5]}}}"#),
            "random.box_mass"
        );
        assert_eq!(
            json_err(r#"{"random": {"slave": {"uniform": [0, 1]}}}"#),
            "random.slave"
        );
        assert_eq!(
            json_err(r#"{"base": {"box_mass": 5}, "grid": {"box_mass": [6]}}"#),
            "grid.box_mass"
        );
        assert_eq!(json_err(r#"{"seeds": 0}"#), "seeds");
        assert_eq!(json_err(r#"{"seeds": [1, 1]}"#), "seeds[1]");
        assert_eq!(json_err(r#"{"base": {"ideal": 1}}"#), "base.ideal");
        // Checked as `melarm transfer` checks it: the planning margin's
        // bound is the command line's.
        assert_eq!(
            json_err(r#"{"grid": {"plan_margin": [2, 50]}}"#),
            "grid.plan_margin"
        );
        assert_eq!(json_err("[1]"), "spec");
        assert_eq!(
            key_of(CampaignSpec::from_toml("seeds = ").unwrap_err()),
            "file"
        );
        // A spec with neither grid nor random is one run per seed.
        let two = CampaignSpec::from_json(r#"{"seeds": 2}"#).unwrap();
        assert_eq!(two.len(), 2);
        // Regression: the normalised text of a spec without a grid wrote
        // `"grid": {}`, which reads back as an empty grid.
        assert_eq!(CampaignSpec::from_json(&two.to_json()).unwrap(), two);
    }

    #[test]
    fn the_directory_refuses_another_spec_and_drops_a_torn_line() {
        let out = std::env::temp_dir().join(format!("melarm-campaign-dir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let dir = CampaignDir::open(&out, &spec).unwrap();
        let runs = spec.runs().unwrap();
        let fake = |r: &Run| RunResult {
            id: r.id.clone(),
            index: r.index,
            seed: r.seed,
            params: r.params.clone(),
            command: r.command(),
            summary: None,
            error: Some("not run".into()),
            wall_time_s: 0.0,
        };
        dir.append(&[fake(&runs[0]).to_line(), fake(&runs[5]).to_line()])
            .unwrap();
        // A kill in the middle of the third line.
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.runs_path())
            .unwrap();
        f.write_all(&fake(&runs[7]).to_line().as_bytes()[..40])
            .unwrap();
        drop(f);
        let dir = CampaignDir::open(&out, &spec).unwrap();
        let pending = dir.pending(&spec).unwrap();
        assert_eq!(pending.len(), 10);
        assert!(pending.iter().all(|r| r.index != 0 && r.index != 5));
        let other = CampaignSpec::from_json(r#"{"seeds": 2}"#).unwrap();
        assert_eq!(key_of(CampaignDir::open(&out, &other).unwrap_err()), "out");
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn a_run_id_hashes_the_parameters_and_a_stray_id_is_refused() {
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
        // A line whose id the spec does not have (another version's ids).
        let out = std::env::temp_dir().join(format!("melarm-campaign-ids-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let dir = CampaignDir::open(&out, &spec).unwrap();
        let stray = RunResult {
            id: "0123456789abcdef".into(),
            index: 0,
            seed: 0,
            params: run.params.clone(),
            command: run.command(),
            summary: None,
            error: Some("not run".into()),
            wall_time_s: 0.0,
        };
        dir.append(&[stray.to_line()]).unwrap();
        assert_eq!(key_of(dir.pending(&spec).unwrap_err()), "runs.jsonl");
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn parallel_runs_hand_over_every_result_and_stop_when_told() {
        let items: Vec<usize> = (0..100).collect();
        let mut got = Vec::new();
        for_each_parallel(
            &items,
            3,
            &AtomicBool::new(false),
            |i| i * 2,
            |r| got.push(r),
        );
        got.sort_unstable();
        assert_eq!(got, items.iter().map(|i| i * 2).collect::<Vec<_>>());
        let mut none = 0;
        for_each_parallel(&items, 3, &AtomicBool::new(true), |i| *i, |_| none += 1);
        assert_eq!(none, 0);
    }

    #[test]
    fn the_report_groups_by_law_and_swept_value() {
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let results: Vec<RunResult> = spec
            .runs()
            .unwrap()
            .iter()
            .map(|r| RunResult {
                id: r.id.clone(),
                index: r.index,
                seed: r.seed,
                params: r.params.clone(),
                command: r.command(),
                summary: Some(serde_json::json!({
                    "success": r.seed != 2,
                    "internal_force_rms_n": r.index as f64,
                    "internal_force_peak_n": 1.0,
                })),
                error: None,
                wall_time_s: 0.0,
            })
            .collect();
        let rows = report(&spec, &results);
        let cal: Vec<_> = rows
            .iter()
            .filter(|r| r.parameter == "calibration_error")
            .collect();
        assert_eq!(cal.len(), 4);
        // secant first, then open-loop; 0 before 0.005.
        assert_eq!(
            (cal[0].slave.as_str(), cal[0].value.as_str()),
            ("secant", "0")
        );
        assert_eq!(
            (cal[3].slave.as_str(), cal[3].value.as_str()),
            ("open-loop", "0.005")
        );
        for r in &cal {
            assert_eq!((r.runs, r.successes), (3, 2));
        }
        // secant at 0: runs 0, 1 (seed 2 failed): median of 0 and 1.
        assert_eq!(cal[0].internal_rms_n[1], 0.5);
        let mass: usize = rows
            .iter()
            .filter(|r| r.parameter == "box_mass")
            .map(|r| r.runs)
            .sum();
        assert_eq!(mass, 12);
    }
}
