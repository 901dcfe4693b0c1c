//! A campaign run on every core: the pending runs handed to worker
//! threads, each result appended as it finishes, with a progress bar and a
//! way to stop.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use super::{CampaignDir, CampaignSpec, ReportRow};
use crate::error::ToolError;

/// Options of [`run_campaign`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CampaignOptions {
    /// Worker threads; 0: every core.
    pub jobs: usize,
    /// A progress bar with an ETA on stderr (when it is a terminal).
    pub progress: bool,
    /// A warning on stderr before the runs start when some are refused
    /// (how many, the first one's reason, and `refused.csv`).
    pub warn: bool,
}

/// What a campaign did.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignOutcome {
    /// Runs in the spec.
    pub total: usize,
    /// Runs already done before this call.
    pub skipped: usize,
    /// Runs done by this call, refused ones included (fewer than the
    /// pending ones when stopped).
    pub ran: usize,
    /// Runs refused before they started, this call's and earlier ones
    /// (listed in `refused.csv`, left out of the report's success rates).
    pub refused: usize,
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
    run_campaign_until(
        spec,
        out,
        opts,
        &AtomicBool::new(false),
        &AtomicUsize::new(0),
    )
}

/// [`run_campaign`] that starts no new run once `stop` is set (the runs
/// under way finish and are written) and adds one to `written_runs` after each
/// line appended (a refused or a finished run), so that another thread can
/// report the progress; the report covers what is done.
///
/// # Errors
/// As [`run_campaign`].
pub fn run_campaign_until(
    spec: &CampaignSpec,
    out: &Path,
    opts: CampaignOptions,
    stop: &AtomicBool,
    written_runs: &AtomicUsize,
) -> Result<CampaignOutcome, ToolError> {
    let dir = CampaignDir::open(out, spec)?;
    let pending = dir.pending_indices(spec)?;
    let total = spec.len();
    let jobs = threads(opts.jobs);
    let bar = |what: &str, len: usize, done: usize| {
        (opts.progress && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
            let b = indicatif::ProgressBar::new(len as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(&format!(
                    "{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} elapsed, eta {{eta}}"
                ))
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_position(done as u64);
            b.reset_eta();
            b
        })
    };
    let checking = bar("runs checked", pending.len(), 0);
    let refused = check_pending(
        spec,
        &dir,
        &pending,
        jobs,
        stop,
        written_runs,
        checking.as_ref(),
    )?;
    let mut ran = refused.len();
    if !refused.is_empty() && opts.warn {
        warn_refused(&refused, pending.len(), out);
    }
    let mut written = Ok(());
    let accepted: Vec<usize> = pending
        .iter()
        .copied()
        .filter(|i| refused.binary_search_by_key(i, |r| r.0).is_err())
        .collect();
    drop(refused);
    let running = bar("runs", total, total - accepted.len());
    for_each_parallel(
        &accepted,
        jobs,
        stop,
        |&i| spec.build(i).map(|r| r.execute()),
        |r| {
            match r {
                Ok(r) => {
                    if written.is_ok() {
                        written = dir.append(&[r.to_line()]);
                        if written.is_ok() {
                            written_runs.fetch_add(1, Ordering::Release);
                        }
                    }
                    ran += 1;
                }
                Err(e) => {
                    if written.is_ok() {
                        written = Err(e);
                    }
                }
            }
            if let Some(b) = &running {
                b.inc(1);
            }
        },
    );
    if let Some(b) = &running {
        b.finish_and_clear();
    }
    written?;
    let (report, refused) = dir.write_all(spec)?;
    Ok(CampaignOutcome {
        total,
        skipped: total - pending.len(),
        ran,
        refused,
        report,
    })
}

/// Checks the goal of every run of `pending` (the planning of its whole
/// path, as `melarm transfer` checks it) on `jobs` threads, before any run
/// starts; each refused run is appended to `runs.jsonl` as refused (adding
/// one to `written_runs`) and `refused.csv` is written. Returns the refused
/// runs' indices and reasons, by index.
fn check_pending(
    spec: &CampaignSpec,
    dir: &CampaignDir,
    pending: &[usize],
    jobs: usize,
    stop: &AtomicBool,
    written_runs: &AtomicUsize,
    bar: Option<&indicatif::ProgressBar>,
) -> Result<Vec<(usize, String)>, ToolError> {
    let mut written = Ok(());
    let mut refused = Vec::new();
    for_each_parallel(
        pending,
        jobs,
        stop,
        |&i| spec.build(i).map(|r| r.check()),
        |r| {
            match r {
                Ok(Some(r)) => {
                    if written.is_ok() {
                        written = dir.append(&[r.to_line()]);
                        if written.is_ok() {
                            written_runs.fetch_add(1, Ordering::Release);
                        }
                    }
                    refused.push((r.index, r.error.clone().unwrap_or_default()));
                }
                Ok(None) => {}
                Err(e) => {
                    if written.is_ok() {
                        written = Err(e);
                    }
                }
            }
            if let Some(b) = bar {
                b.inc(1);
            }
        },
    );
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    written?;
    refused.sort_unstable();
    if !refused.is_empty() {
        dir.write_refused()?;
    }
    Ok(refused)
}

/// The warning on stderr of runs refused before starting.
fn warn_refused(refused: &[(usize, String)], checked: usize, out: &Path) {
    if let Some((i, why)) = refused.first() {
        eprintln!(
            "melarm: {} of {checked} runs refused before starting (left out of the success \
             rates; the first, run {i}: {why}); see {}",
            refused.len(),
            out.join("refused.csv").display()
        );
    }
}

/// The first part of a campaign alone, for a runner of its own (the Ray
/// backend): every pending run's goal checked on `jobs` threads (0: every
/// core), the refused runs written as refused and listed in `refused.csv`,
/// and, with `warn`, the warning on stderr. The runs left pending are the
/// accepted ones. Returns how many runs were refused.
///
/// # Errors
/// As [`CampaignDir::open`], [`CampaignDir::pending_indices`] and the
/// writes.
pub fn refuse_pending(
    spec: &CampaignSpec,
    out: &Path,
    jobs: usize,
    warn: bool,
    stop: &AtomicBool,
) -> Result<usize, ToolError> {
    let dir = CampaignDir::open(out, spec)?;
    let pending = dir.pending_indices(spec)?;
    let jobs = threads(jobs);
    let refused = check_pending(spec, &dir, &pending, jobs, stop, &AtomicUsize::new(0), None)?;
    if warn {
        warn_refused(&refused, pending.len(), out);
    }
    Ok(refused.len())
}

/// Worker threads for `jobs`: 0 means every core.
fn threads(jobs: usize) -> usize {
    match jobs {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
}

/// Runs `work` on every item on `jobs` threads and hands each result to
/// `sink` on the calling thread as soon as it is ready (in finishing
/// order); no item starts once `stop` is set.
fn for_each_parallel<T: Sync, R: Send>(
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
