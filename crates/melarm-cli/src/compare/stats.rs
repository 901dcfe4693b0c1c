//! The statistics of a set of runs: counts over every run, percentiles of
//! the force and goal error over the successful ones.

use serde::Serialize;

use super::RunRecord;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_like_numpy() {
        let v = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(percentile(&v, 0.5), 2.5);
        assert!((percentile(&v, 0.9) - 3.7).abs() < 1e-12);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 1.0), 4.0);
        assert!(percentile(&[], 0.5).is_nan());
    }
}
