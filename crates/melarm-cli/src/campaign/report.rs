//! The report of a campaign: the runs grouped by swept parameter, law and
//! value, with their success rate and internal-force statistics (the rows
//! of `report.csv`).

use std::collections::BTreeMap;

use serde::Serialize;

use super::{CampaignSpec, RunResult, Value};
use melarm_sim::options::SLAVE_LAWS;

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

    pub(super) fn csv(&self) -> String {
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
    //! Grouping and statistics.
    use super::*;
    use crate::campaign::fixtures::TOML;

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
