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
    pub seeds: Vec<u64>,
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

    /// Run `index` (see the [`campaign`](super) module docs for the
    /// order), checked.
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
}
