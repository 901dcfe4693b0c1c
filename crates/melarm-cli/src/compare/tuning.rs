//! The tuning sweep: the factors every tunable law's one gain is swept
//! over, the configuration of a law at a factor, the tuning runs, and the
//! selection rule that picks each law's gain.

use melarm_sim::{SlaveMode, TransferConfig};

use super::runs::Job;
use super::{CompareOptions, LawReport, RunRecord, RunStats, SweepPoint};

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

/// The tuned parameter of a law, its value and gain (m/N per tick) at
/// `factor`, and the run's configuration without the seed.
pub(super) fn law_config(
    base: &TransferConfig,
    law: SlaveMode,
    factor: f64,
) -> (TransferConfig, f64, f64) {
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

/// The configuration parameter a law's gain is, if it has one.
pub(super) fn parameter_name(law: SlaveMode) -> Option<&'static str> {
    match law {
        SlaveMode::Secant => Some("slave.compliance"),
        SlaveMode::Admittance => Some("slave.admittance_damping"),
        SlaveMode::OpenLoop | SlaveMode::User => None,
    }
}

/// The factors a law is swept over: every one of `factors` for a law with
/// a gain, just 1 for one without.
fn law_factors(law: SlaveMode, factors: &[f64]) -> Vec<f64> {
    if parameter_name(law).is_some() {
        factors.to_vec()
    } else {
        vec![1.0]
    }
}

/// The tuning runs to do: each law at each of its factors on the tuning
/// seeds `0 .. tuning_seeds`, by law, factor and seed.
pub(super) fn tuning_jobs(opts: &CompareOptions, factors: &[f64]) -> Vec<Job> {
    opts.laws
        .iter()
        .flat_map(|&law| {
            law_factors(law, factors)
                .into_iter()
                .flat_map(move |factor| {
                    (0..opts.tuning_seeds as u64).map(move |seed| Job { law, factor, seed })
                })
        })
        .collect()
}

/// Each law's sweep from the tuning runs, with the point the selection rule
/// chooses (the held-out statistics still empty).
pub(super) fn law_reports(
    opts: &CompareOptions,
    factors: &[f64],
    tuning_runs: &[RunRecord],
) -> Vec<LawReport> {
    opts.laws
        .iter()
        .map(|&law| {
            let mut sweep: Vec<SweepPoint> = law_factors(law, factors)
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
        .collect()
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
