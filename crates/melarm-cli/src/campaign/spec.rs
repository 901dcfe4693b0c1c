//! A campaign spec: parsed from TOML, JSON or a JSON value, every key and
//! value checked, and its runs in index order (grid points times seeds),
//! each checked as `melarm transfer` checks its flags.

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::run::{draw, run_id};
use super::{Run, Value, spec_err};
use crate::error::ToolError;
use crate::files::read_err;
use melarm_sim::ENGINES;
use melarm_sim::RUN_OPTIONS;
use melarm_sim::SimError;
use melarm_sim::options::{OptionKind as Kind, RunOption, SLAVE_LAWS, for_config_field, surface};

/// A random parameter: uniform on `[low, high]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UniformDraw {
    /// `[low, high]`.
    pub uniform: [f64; 2],
}

/// A parsed, checked campaign spec (see the [`campaign`](super) module
/// docs).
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
    pub seeds: Seeds,
}

/// The most runs a campaign may have (grid points times seeds): a million
/// runs is some 40 core-hours; a larger campaign is refused before anything
/// is built, with how to split it.
pub const MAX_RUNS: u64 = 1_000_000;

/// A campaign's seeds: `seeds = N` (seeds 0 to N - 1), `{ first = F, count
/// = N }` (F to F + N - 1) or a list of distinct seeds. A range is kept as
/// its bounds, never as a list.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(from = "SeedsText", into = "SeedsText")]
pub enum Seeds {
    /// `count` seeds from `first`.
    Range {
        /// The first seed.
        first: u64,
        /// How many.
        count: u64,
    },
    /// These seeds, in this order.
    List(Vec<u64>),
}

/// [`Seeds`] as `spec.json` writes them: a range from 0 as its count.
#[derive(Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum SeedsText {
    Count(u64),
    Range { first: u64, count: u64 },
    List(Vec<u64>),
}

impl From<SeedsText> for Seeds {
    fn from(t: SeedsText) -> Seeds {
        match t {
            SeedsText::Count(count) => Seeds::Range { first: 0, count },
            SeedsText::Range { first, count } => Seeds::Range { first, count },
            SeedsText::List(l) => Seeds::List(l),
        }
    }
}

impl From<Seeds> for SeedsText {
    fn from(s: Seeds) -> SeedsText {
        match s {
            Seeds::Range { first: 0, count } => SeedsText::Count(count),
            Seeds::Range { first, count } => SeedsText::Range { first, count },
            Seeds::List(l) => SeedsText::List(l),
        }
    }
}

impl Seeds {
    /// How many seeds.
    pub fn len(&self) -> u64 {
        match self {
            Seeds::Range { count, .. } => *count,
            Seeds::List(l) => l.len() as u64,
        }
    }

    /// Whether there are none (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `k`-th seed (`k` below [`Seeds::len`]).
    pub fn get(&self, k: u64) -> u64 {
        match self {
            Seeds::Range { first, .. } => first.wrapping_add(k),
            Seeds::List(l) => usize::try_from(k)
                .ok()
                .and_then(|k| l.get(k).copied())
                .unwrap_or_default(),
        }
    }
}

/// Two seed sets are equal when they give the same seeds in the same order
/// (`3`, `{ first = 0, count = 3 }` and `[0, 1, 2]` are one campaign, so a
/// directory written with one resumes with another).
impl PartialEq for Seeds {
    fn eq(&self, other: &Seeds) -> bool {
        match (self, other) {
            (Seeds::Range { first: a, count: n }, Seeds::Range { first: b, count: m }) => {
                n == m && (a == b || *n == 0)
            }
            (Seeds::List(a), Seeds::List(b)) => a == b,
            _ => self.len() == other.len() && (0..self.len()).all(|k| self.get(k) == other.get(k)),
        }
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

/// One of `names`, or an error naming `key` and listing them.
fn named(key: &str, v: &serde_json::Value, names: &[&str]) -> Result<Value, ToolError> {
    match v.as_str() {
        Some(s) if names.contains(&s) => Ok(Value::Text(s.to_string())),
        _ => Err(spec_err(
            key,
            format!("must be one of {}, got {v}", names.join(", ")),
        )),
    }
}

fn parse_value(key: &str, kind: Kind, v: &serde_json::Value) -> Result<Value, ToolError> {
    match kind {
        Kind::Law => named(key, v, &SLAVE_LAWS.map(|(n, _)| n)),
        Kind::Engine => named(key, v, &ENGINES.map(|(n, _)| n)),
        // Not a campaign parameter (each run's seed is its own).
        Kind::Seed => Err(spec_err(key, "the seeds come from the key `seeds`")),
        // Not a campaign parameter (a list per run, not a value to grid).
        Kind::Push => Err(spec_err(
            key,
            "pushes are not a campaign parameter (give them to `melarm transfer --push`)",
        )),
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
        let text = std::fs::read_to_string(path).map_err(read_err(path))?;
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
    /// [`ToolError::CampaignSpec`] naming the first bad key (key `file` for
    /// a TOML syntax error, with its line and column; a `nan` or `inf` by
    /// its key).
    pub fn from_toml(text: &str) -> Result<CampaignSpec, ToolError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| line_column(text, s.start))
                .unwrap_or_default();
            spec_err("file", format!("not TOML: {at}{}", e.message()))
        })?;
        // JSON has no NaN nor infinity: converted, they would read as
        // `null`, so they are refused here, by their key.
        for (k, v) in &table {
            finite(k, v)?;
        }
        let v = serde_json::to_value(&table)
            .map_err(|e| spec_err("file", format!("not a spec: {e}")))?;
        CampaignSpec::from_value(&v)
    }

    /// Checks a spec given as a JSON value (what JSON, TOML and a Python
    /// dict all become).
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] naming the first bad key: an unknown key
    /// or parameter, a value of the wrong type or out of its domain, an
    /// empty grid or grid list, a repeated grid value, a parameter set
    /// twice, seeds that are not a positive count, a range or a list of
    /// distinct seeds, more than [`MAX_RUNS`] runs (refused from the sizes,
    /// before a run is built, with how to split the campaign).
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
            seeds: Seeds::Range { first: 0, count: 1 },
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
        // From the sizes alone, before a single run is built.
        check_size(spec.points(), &spec.seeds)?;
        // Every run checked as `melarm transfer` checks it (values in
        // their domains, the planning margin's bound), before any runs;
        // one at a time, none kept.
        for i in 0..spec.len() {
            spec.run(i)?;
        }
        Ok(spec)
    }

    /// The spec as normalised JSON (what `DIR/spec.json` holds).
    pub fn to_json(&self) -> String {
        // A spec of these types always serialises.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// How many runs: grid points times seeds (at most [`MAX_RUNS`] once
    /// checked).
    pub fn len(&self) -> usize {
        let n = self.points().saturating_mul(self.seeds.len());
        usize::try_from(n).unwrap_or(usize::MAX)
    }

    /// How many grid points: the product of the grid lists' lengths.
    pub fn points(&self) -> u64 {
        self.grid
            .values()
            .fold(1u64, |n, v| n.saturating_mul(v.len() as u64))
    }

    /// Whether the spec has no runs (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every run, in index order, each checked: all of them in memory at
    /// once (the campaign itself builds each run when it starts it).
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] naming the key that makes a run invalid.
    pub fn runs(&self) -> Result<Vec<Run>, ToolError> {
        (0..self.len()).map(|i| self.run(i)).collect()
    }

    /// Run `index` (see the [`campaign`](super) module docs for the
    /// order), checked.
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] for an index past the end or a run that
    /// `melarm transfer` would refuse as invalid.
    pub fn run(&self, index: usize) -> Result<Run, ToolError> {
        let run = self.build(index)?;
        let cfg = run.config().map_err(|e| self.blame(&run, e))?;
        cfg.validate().map_err(|e| self.blame(&run, e.into()))?;
        Ok(run)
    }

    /// Run `index`, not checked.
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] for an index past the end.
    pub(super) fn build(&self, index: usize) -> Result<Run, ToolError> {
        if index >= self.len() {
            return Err(spec_err(
                "index",
                format!("{index} past the {} runs", self.len()),
            ));
        }
        let n = usize::try_from(self.seeds.len()).unwrap_or(usize::MAX);
        let k = index % n;
        let mut point = index / n;
        let seed = self.seeds.get(k as u64);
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
        Ok(Run {
            index,
            id: run_id(&params, seed),
            seed,
            params,
            args,
        })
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

/// `line L, column C: ` of byte `offset` of `text`, both from 1.
fn line_column(text: &str, offset: usize) -> String {
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("line {line}, column {column}: ")
}

/// Refuses a NaN or an infinity anywhere in `v` (at `key`, dotted).
fn finite(key: &str, v: &toml::Value) -> Result<(), ToolError> {
    match v {
        toml::Value::Float(x) if !x.is_finite() => {
            let what = if x.is_nan() {
                "nan"
            } else if *x > 0.0 {
                "inf"
            } else {
                "-inf"
            };
            Err(spec_err(
                key,
                format!("{what} is not a valid value for {key}: give a finite number"),
            ))
        }
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, v)| finite(&format!("{key}[{i}]"), v)),
        toml::Value::Table(t) => t
            .iter()
            .try_for_each(|(k, v)| finite(&format!("{key}.{k}"), v)),
        _ => Ok(()),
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

/// `seeds`: a count (seeds from 0), `{ first = F, count = N }` or a list
/// of distinct seeds; a range is kept as its bounds.
fn parse_seeds(s: &serde_json::Value) -> Result<Seeds, ToolError> {
    let count = |key: &str, v: &serde_json::Value| match v.as_u64() {
        Some(0) | None => Err(spec_err(
            key,
            format!("must be a positive number of seeds, got {v}"),
        )),
        Some(n) => Ok(n),
    };
    if s.is_number() {
        return Ok(Seeds::Range {
            first: 0,
            count: count("seeds", s)?,
        });
    }
    if let Some(o) = s.as_object() {
        if let Some(k) = o.keys().find(|k| *k != "first" && *k != "count") {
            return Err(spec_err(
                format!("seeds.{k}"),
                "unknown key (a range of seeds is { first = F, count = N })",
            ));
        }
        let n = count(
            "seeds.count",
            o.get("count").unwrap_or(&serde_json::Value::Null),
        )?;
        let first = match o.get("first") {
            None => 0,
            Some(v) => v
                .as_u64()
                .ok_or_else(|| spec_err("seeds.first", format!("not a seed: {v}")))?,
        };
        if first.checked_add(n - 1).is_none() {
            return Err(spec_err(
                "seeds",
                format!(
                    "{first} + {n} seeds run past the largest seed, {}",
                    u64::MAX
                ),
            ));
        }
        return Ok(Seeds::Range { first, count: n });
    }
    let list = s.as_array().filter(|a| !a.is_empty()).ok_or_else(|| {
        spec_err(
            "seeds",
            format!("must be a count, {{ first = F, count = N }} or a list of seeds, got {s}"),
        )
    })?;
    let mut out = Vec::with_capacity(list.len());
    let mut seen = HashSet::with_capacity(list.len());
    for (i, v) in list.iter().enumerate() {
        let seed = v
            .as_u64()
            .ok_or_else(|| spec_err(format!("seeds[{i}]"), format!("not a seed: {v}")))?;
        if !seen.insert(seed) {
            return Err(spec_err(format!("seeds[{i}]"), "repeats an earlier seed"));
        }
        out.push(seed);
    }
    Ok(Seeds::List(out))
}

/// Refuses a campaign of more than [`MAX_RUNS`] runs, saying how to split
/// it into campaigns that are not.
fn check_size(points: u64, seeds: &Seeds) -> Result<(), ToolError> {
    let n = seeds.len();
    let runs = u128::from(points) * u128::from(n);
    if runs <= u128::from(MAX_RUNS) {
        return Ok(());
    }
    let what = format!(
        "{points} grid point(s) x {n} seeds = {runs} runs, more than the {MAX_RUNS} a campaign \
         may have"
    );
    if points > MAX_RUNS {
        return Err(spec_err(
            "grid",
            format!(
                "{what}: split the grid into campaigns of at most {MAX_RUNS} points each (each \
                 with some of the values of a grid list), one directory each, and use fewer seeds"
            ),
        ));
    }
    let per = MAX_RUNS / points;
    let parts = n.div_ceil(per);
    let how = match seeds {
        Seeds::Range { first, .. } => format!(
            "seeds = {{ first = {first}, count = {per} }} in the first, \
             seeds = {{ first = {}, count = {per} }} in the second, and so on: {parts} parts",
            first.saturating_add(per)
        ),
        Seeds::List(_) => format!("the list of seeds cut into {parts} lists"),
    };
    Err(spec_err(
        "seeds",
        format!(
            "{what}: split it into campaigns of at most {per} seeds each, the same base, grid \
             and random in each, one directory (--out) each ({how})"
        ),
    ))
}

#[cfg(test)]
mod tests {
    //! Specs and the run order; whole campaigns run in
    //! `tests/campaign.rs` and the Python tests.
    use super::*;
    use crate::campaign::fixtures::{TOML, key_of};

    fn json_err(text: &str) -> String {
        key_of(CampaignSpec::from_json(text).unwrap_err())
    }

    #[test]
    fn the_module_docs_spec_is_twelve_runs_in_order_and_toml_equals_json() {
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

    fn reason_of(e: ToolError) -> (String, String) {
        match e {
            ToolError::CampaignSpec { key, reason } => (key, reason),
            other => panic!("not a spec error: {other}"),
        }
    }

    #[test]
    fn a_campaign_above_the_maximum_is_refused_from_its_sizes_with_how_to_split_it() {
        // A hundred million seeds: refused at once, nothing built (the old
        // spec held them as a list of 800 MB and built every run).
        let (key, reason) = reason_of(CampaignSpec::from_toml("seeds = 100000000\n").unwrap_err());
        assert_eq!(key, "seeds");
        assert!(
            reason.contains("1 grid point(s) x 100000000 seeds = 100000000 runs"),
            "{reason}"
        );
        assert!(reason.contains(&MAX_RUNS.to_string()), "{reason}");
        assert!(
            reason.contains("seeds = { first = 0, count = 1000000 }"),
            "{reason}"
        );
        assert!(reason.contains("100 parts"), "{reason}");
        // The user's 6 x 6 x 6 grid with a million seeds.
        let six = "[0.0, 0.001, 0.002, 0.003, 0.004, 0.005]";
        let grid = format!(
            "grid = {{ calibration_error = {six}, sensor_noise = {six}, sensor_bias = {six} }}\n"
        );
        let (key, reason) =
            reason_of(CampaignSpec::from_toml(&format!("{grid}seeds = 1000000\n")).unwrap_err());
        assert_eq!(key, "seeds");
        assert!(
            reason.contains("216 grid point(s) x 1000000 seeds = 216000000 runs"),
            "{reason}"
        );
        assert!(reason.contains("at most 4629 seeds each"), "{reason}");
        assert!(
            reason.contains("seeds = { first = 4629, count = 4629 } in the second"),
            "{reason}"
        );
        // A list of seeds is split as lists.
        let hundred = (1..=100)
            .map(|m| m.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let (_, reason) = reason_of(
            CampaignSpec::from_json(&format!(
                r#"{{"grid": {{"box_mass": [{hundred}], "sensor_noise": [{hundred}],
                   "sensor_bias": [{hundred}]}}, "seeds": [1, 2, 3]}}"#
            ))
            .unwrap_err(),
        );
        assert!(reason.contains("= 3000000 runs"), "{reason}");
        assert!(reason.contains("cut into 3 lists"), "{reason}");
        // At the maximum, not refused for its size.
        assert!(
            check_size(
                1,
                &Seeds::Range {
                    first: 0,
                    count: MAX_RUNS
                }
            )
            .is_ok()
        );
        assert!(
            check_size(
                216,
                &Seeds::Range {
                    first: 7,
                    count: 4629
                }
            )
            .is_ok()
        );
        assert!(
            check_size(
                1,
                &Seeds::Range {
                    first: 0,
                    count: MAX_RUNS + 1
                }
            )
            .is_err()
        );
        let (key, _) = reason_of(check_size(MAX_RUNS + 1, &Seeds::List(vec![1])).unwrap_err());
        assert_eq!(key, "grid");
    }

    #[test]
    fn seeds_are_a_count_a_range_or_a_list_and_a_range_is_never_a_list() {
        let range = CampaignSpec::from_json(r#"{"seeds": {"first": 10, "count": 3}}"#).unwrap();
        assert_eq!(
            range.seeds,
            Seeds::Range {
                first: 10,
                count: 3
            }
        );
        let seeds: Vec<u64> = (0..range.len())
            .map(|i| range.run(i).unwrap().seed)
            .collect();
        assert_eq!(seeds, [10, 11, 12]);
        // The same seeds however given: one campaign, the same run ids.
        let list = CampaignSpec::from_json(r#"{"seeds": [10, 11, 12]}"#).unwrap();
        assert_eq!(list, range);
        assert_eq!(list.run(2).unwrap().id, range.run(2).unwrap().id);
        let count = CampaignSpec::from_toml("seeds = 3").unwrap();
        assert_eq!(count.to_json(), "{\n  \"seeds\": 3\n}");
        assert_eq!(CampaignSpec::from_json(&range.to_json()).unwrap(), range);
        assert_eq!(CampaignSpec::from_json(&count.to_json()).unwrap(), count);
        // A spec.json written when the seeds were a list still matches.
        let old: CampaignSpec = serde_json::from_str(r#"{"seeds": [0, 1, 2]}"#).unwrap();
        assert_eq!(old, count);
        assert_eq!(json_err(r#"{"seeds": {"count": 0}}"#), "seeds.count");
        assert_eq!(
            json_err(r#"{"seeds": {"first": -1, "count": 2}}"#),
            "seeds.first"
        );
        assert_eq!(
            json_err(r#"{"seeds": {"frist": 1, "count": 2}}"#),
            "seeds.frist"
        );
        assert_eq!(
            json_err(&format!(
                r#"{{"seeds": {{"first": {}, "count": 2}}}}"#,
                u64::MAX
            )),
            "seeds"
        );
    }

    #[test]
    fn toml_errors_give_their_line_and_column_and_nan_is_named() {
        let (key, reason) =
            reason_of(CampaignSpec::from_toml("seeds = 2\nbase = { box_mass = }\n").unwrap_err());
        assert_eq!(key, "file");
        assert!(reason.starts_with("not TOML: line 2, column "), "{reason}");
        for (text, key, what) in [
            ("base = { box_mass = nan }", "base.box_mass", "nan"),
            (
                "grid = { box_mass = [5.0, inf] }",
                "grid.box_mass[1]",
                "inf",
            ),
            (
                "random = { box_mass = { uniform = [-inf, 5.0] } }",
                "random.box_mass.uniform[0]",
                "-inf",
            ),
        ] {
            let (k, reason) = reason_of(CampaignSpec::from_toml(text).unwrap_err());
            assert_eq!(k, key, "{text}");
            assert_eq!(
                reason,
                format!("{what} is not a valid value for {key}: give a finite number")
            );
        }
    }

    #[test]
    fn line_column_counts_from_one() {
        assert_eq!(line_column("ab\ncd", 0), "line 1, column 1: ");
        assert_eq!(line_column("ab\ncd", 4), "line 2, column 2: ");
    }
}
