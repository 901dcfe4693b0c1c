//! The report of a campaign: the runs grouped by swept parameter, law and
//! value, with their success rate and internal-force statistics (the rows
//! of `report.csv`): the runs refused before they started counted apart,
//! in no rate or statistic.

use std::collections::BTreeMap;

use serde::Serialize;

use super::{CampaignSpec, RunResult, Value};
use crate::svg::tick;
use melarm_sim::options::SLAVE_LAWS;

/// One row of `report.csv`: the runs of one law at one value of one swept
/// parameter (a random parameter's range cut into five equal bins).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportRow {
    /// The swept parameter (empty when nothing but the law varies).
    pub parameter: String,
    /// Its value as text (a random parameter's bin as `LOW to HIGH`).
    pub value: String,
    /// The value as a number where it is one, a bin's centre (NaN
    /// otherwise).
    pub x: f64,
    /// A random parameter's bin, `[low, high]` (the last bin includes its
    /// high end).
    pub bin: Option<[f64; 2]>,
    /// The slave law.
    pub slave: String,
    /// Runs that ran (the refused ones aside).
    pub runs: usize,
    /// Runs refused before they started (an unreachable goal, a path the
    /// planner refuses): in no rate or statistic.
    pub refused: usize,
    /// Successful runs.
    pub successes: usize,
    /// Internal force RMS over the successful runs: quartiles, N.
    pub internal_rms_n: [f64; 3],
    /// Median internal force peak of the successful runs, N.
    pub internal_peak_median_n: f64,
}

impl ReportRow {
    /// The CSV header.
    pub const HEADER: &'static str = "parameter,value,slave,runs,refused,successes,success_rate,internal_rms_p25_n,internal_rms_median_n,internal_rms_p75_n,internal_peak_median_n";

    /// Success rate over the runs that ran, 0 to 1 (NaN when every run
    /// was refused).
    pub fn success_rate(&self) -> f64 {
        if self.runs == 0 {
            return f64::NAN;
        }
        self.successes as f64 / self.runs as f64
    }

    pub(super) fn csv(&self) -> String {
        let [a, b, c] = self.internal_rms_n;
        format!(
            "{},{},{},{},{},{},{},{a},{b},{c},{}",
            self.parameter,
            self.value.replace(',', " "),
            self.slave,
            self.runs,
            self.refused,
            self.successes,
            self.success_rate(),
            self.internal_peak_median_n
        )
    }
}

/// A swept parameter's label, number and bin of a run, if the run has it.
type SweptValue = Box<dyn Fn(&RunResult) -> Option<Swept>>;

/// A run's value of a swept parameter: its label, its number (NaN for a
/// value that is not one) and, for a random parameter, its bin.
type Swept = (String, f64, Option<[f64; 2]>);

/// The bins a random parameter's range is cut into.
pub(super) const BINS: usize = 5;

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
                    Value::Number(x) => (format!("{x}"), *x, None),
                    Value::Flag(b) => (b.to_string(), f64::from(u8::from(*b)), None),
                    other => (other.arg(), f64::NAN, None),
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
                    let n = BINS as f64;
                    let w = (hi - lo) / n;
                    let bin = if w > 0.0 {
                        ((x - lo) / w).floor().clamp(0.0, n - 1.0)
                    } else {
                        0.0
                    };
                    let (a, b) = (lo + bin * w, lo + (bin + 1.0) * w);
                    let label = format!("{} to {}", tick(&a), tick(&b));
                    Some((label, 0.5 * (a + b), Some([a, b])))
                }
                _ => None,
            }),
        ));
    }
    if out.is_empty() {
        out.push((
            String::new(),
            Box::new(|_| Some((String::new(), f64::NAN, None))),
        ));
    }
    out
}

/// The statistics of one group of runs.
fn group_row(parameter: &str, value: &Swept, slave: &str, all: &[&RunResult]) -> ReportRow {
    let runs: Vec<&&RunResult> = all.iter().filter(|r| !r.refused).collect();
    let ok: Vec<&&&RunResult> = runs.iter().filter(|r| r.success()).collect();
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
        value: value.0.clone(),
        x: value.1,
        bin: value.2,
        slave: slave.to_string(),
        runs: runs.len(),
        refused: all.len() - runs.len(),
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
        // (law, numeric order, label) -> (value, runs)
        let mut groups: BTreeMap<(usize, u64, String), (Swept, Vec<&RunResult>)> = BTreeMap::new();
        for r in results {
            if let Some(v) = key(r) {
                let law = laws.iter().position(|l| *l == law_of(r)).unwrap_or(0);
                let order = if v.1.is_nan() { 0 } else { monotonic(v.1) };
                groups
                    .entry((law, order, v.0.clone()))
                    .or_insert((v, Vec::new()))
                    .1
                    .push(r);
            }
        }
        for ((law, _, _), (v, runs)) in &groups {
            rows.push(group_row(param, v, &laws[*law], runs));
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
    //! Grouping and statistics.
    use super::*;
    use crate::campaign::fixtures::{TOML, result_of};

    #[test]
    fn the_report_groups_by_law_and_swept_value() {
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let results: Vec<RunResult> = spec
            .runs()
            .unwrap()
            .iter()
            .map(|r| {
                result_of(
                    r,
                    Some(serde_json::json!({
                        "success": r.seed != 2,
                        "internal_force_rms_n": r.index as f64,
                        "internal_force_peak_n": 1.0,
                    })),
                    None,
                    false,
                )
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

    #[test]
    fn refused_runs_are_counted_apart_and_in_no_rate() {
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let results: Vec<RunResult> = spec
            .runs()
            .unwrap()
            .iter()
            .map(|r| {
                // Seed 2 refused before it started, seed 1 failed.
                let refused = r.seed == 2;
                result_of(
                    r,
                    (!refused).then(|| {
                        serde_json::json!({
                            "success": r.seed == 0,
                            "internal_force_rms_n": 3.0,
                            "internal_force_peak_n": 4.0,
                        })
                    }),
                    refused.then(|| "goal refused".to_string()),
                    refused,
                )
            })
            .collect();
        for row in report(&spec, &results)
            .iter()
            .filter(|r| r.parameter == "calibration_error")
        {
            assert_eq!((row.runs, row.refused, row.successes), (2, 1, 1));
            assert_eq!(row.success_rate(), 0.5);
            assert!(row.csv().contains(",2,1,1,0.5,"), "{}", row.csv());
        }
        // A group of refused runs alone has no rate (not 0 %).
        let all: Vec<RunResult> = results
            .into_iter()
            .map(|mut r| {
                r.refused = true;
                r.summary = None;
                r
            })
            .collect();
        let rows = report(&spec, &all);
        assert!(
            rows.iter()
                .all(|r| r.runs == 0 && r.success_rate().is_nan())
        );
    }
}
