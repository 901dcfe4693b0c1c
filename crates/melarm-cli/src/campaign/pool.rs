//! A campaign run on every core: the pending runs handed to worker
//! threads, each result appended as it finishes, with a progress bar and a
//! way to stop.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use super::{CampaignDir, CampaignSpec, ReportRow, Run};
use crate::error::ToolError;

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
/// run's line is appended, so that another thread can report the progress;
/// the report covers what is done.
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
            if written.is_ok() {
                written_runs.fetch_add(1, Ordering::Release);
            }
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
