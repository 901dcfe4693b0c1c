//! `melarm.campaign`'s engine: specs checked, runs listed, executed and
//! appended, and the report written, all by [`melarm_cli::campaign`], so
//! that the local and the Ray backends give the same lines bit for bit.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use melarm_cli::ToolError;
use melarm_cli::campaign::{CampaignDir, CampaignOptions, CampaignSpec, Run, run_campaign_until};
use pyo3::prelude::*;

fn err(py: Python<'_>, e: ToolError) -> PyErr {
    crate::errors::tool_to_pyerr(py, e, [f64::NAN; 3])
}

fn spec(py: Python<'_>, text: &str) -> PyResult<CampaignSpec> {
    CampaignSpec::from_json(text).map_err(|e| err(py, e))
}

/// The spec file at ``path`` (TOML or JSON by its extension), checked, as
/// normalised JSON.
#[pyfunction]
pub(crate) fn _campaign_spec_file(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    CampaignSpec::from_path(&path)
        .map(|s| s.to_json())
        .map_err(|e| err(py, e))
}

/// The spec (JSON text), checked, as normalised JSON.
#[pyfunction]
pub(crate) fn _campaign_spec(py: Python<'_>, spec_json: &str) -> PyResult<String> {
    spec(py, spec_json).map(|s| s.to_json())
}

/// Runs every pending run of the spec into ``out`` on ``jobs`` threads
/// (0: every core), the GIL released; writes the report. Returns
/// ``(total, skipped, ran)``. ``on_run(done, total)`` is called on the
/// calling thread once for each run written, ``done`` counting the runs
/// finished before this call too. Ctrl-C (any signal handler's exception)
/// or an exception raised by ``on_run`` starts no new run, lets the runs
/// under way finish and be written, and then raises.
#[pyfunction]
#[pyo3(signature = (spec_json, out, jobs = 0, progress = false, on_run = None))]
pub(crate) fn _campaign_run(
    py: Python<'_>,
    spec_json: &str,
    out: PathBuf,
    jobs: usize,
    progress: bool,
    on_run: Option<Bound<'_, PyAny>>,
) -> PyResult<(usize, usize, usize)> {
    let s = spec(py, spec_json)?;
    // The runs already done, for the count handed to `on_run` (the runner
    // works them out again, from the same file, when it starts).
    let total = s.len();
    let skipped = match &on_run {
        Some(_) => {
            let dir = CampaignDir::open(&out, &s).map_err(|e| err(py, e))?;
            total - dir.pending_indices(&s).map_err(|e| err(py, e))?.len()
        }
        None => 0,
    };
    let stop = AtomicBool::new(false);
    let written = AtomicUsize::new(0);
    let mut reported = 0;
    let mut interrupted = None;
    // Tells `on_run` of the runs written since it was last called; its
    // first exception stops the campaign as Ctrl-C does.
    let mut report = |interrupted: &mut Option<PyErr>| {
        let Some(cb) = &on_run else { return };
        let now = written.load(Ordering::Acquire);
        while interrupted.is_none() && reported < now {
            reported += 1;
            if let Err(e) = cb.call1((skipped + reported, total)) {
                stop.store(true, Ordering::Relaxed);
                *interrupted = Some(e);
            }
        }
    };
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            // Refused runs warned about on stderr, as `melarm campaign` does.
            let opts = CampaignOptions {
                jobs,
                progress,
                warn: true,
            };
            run_campaign_until(&s, &out, opts, &stop, &written)
        });
        // The calling thread waits with the GIL released and looks at
        // Python's signals between naps.
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if interrupted.is_none()
                && let Err(e) = py.check_signals()
            {
                stop.store(true, Ordering::Relaxed);
                interrupted = Some(e);
            }
            report(&mut interrupted);
        }
        worker
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p))
    });
    report(&mut interrupted);
    if let Some(e) = interrupted {
        return Err(e);
    }
    result
        .map(|o| (o.total, o.skipped, o.ran))
        .map_err(|e| err(py, e))
}

/// The number of runs of the spec (JSON text).
#[pyfunction]
pub(crate) fn _campaign_len(py: Python<'_>, spec_json: &str) -> PyResult<usize> {
    spec(py, spec_json).map(|s| s.len())
}

/// Opens ``out`` for the spec and returns its pending runs, each as JSON.
#[pyfunction]
pub(crate) fn _campaign_pending(
    py: Python<'_>,
    spec_json: &str,
    out: PathBuf,
) -> PyResult<Vec<String>> {
    let s = spec(py, spec_json)?;
    let dir = CampaignDir::open(&out, &s).map_err(|e| err(py, e))?;
    let pending = dir.pending(&s).map_err(|e| err(py, e))?;
    Ok(pending
        .iter()
        .map(|r| serde_json::to_string(r).unwrap_or_default())
        .collect())
}

/// Checks the goal of every pending run of the spec in ``out`` on
/// ``jobs`` threads (0: every core) with the GIL released, writes the
/// refused ones as refused (``runs.jsonl``, ``refused.csv``) and warns on
/// stderr as ``melarm campaign`` does; returns how many were refused. The
/// Ray backend calls it before ``_campaign_pending``, which then holds the
/// accepted runs only.
#[pyfunction]
pub(crate) fn _campaign_refuse(
    py: Python<'_>,
    spec_json: &str,
    out: PathBuf,
    jobs: usize,
) -> PyResult<usize> {
    let s = spec(py, spec_json)?;
    let stop = AtomicBool::new(false);
    py.detach(|| melarm_cli::campaign::refuse_pending(&s, &out, jobs, true, &stop))
        .map_err(|e| err(py, e))
}

/// Executes runs given as JSON (from ``_campaign_pending``), one after
/// the other with the GIL released; returns their ``runs.jsonl`` lines.
#[pyfunction]
pub(crate) fn _campaign_execute(py: Python<'_>, runs: Vec<String>) -> PyResult<Vec<String>> {
    let runs: Vec<Run> = runs
        .iter()
        .map(|r| serde_json::from_str(r))
        .collect::<Result<_, _>>()
        .map_err(|e| {
            err(
                py,
                ToolError::CampaignSpec {
                    key: "run".into(),
                    reason: format!("not a campaign run: {e}"),
                },
            )
        })?;
    Ok(py.detach(|| runs.iter().map(|r| r.execute().to_line()).collect()))
}

/// Appends result lines to ``out``'s ``runs.jsonl``, flushed.
#[pyfunction]
pub(crate) fn _campaign_append(
    py: Python<'_>,
    spec_json: &str,
    out: PathBuf,
    lines: Vec<String>,
) -> PyResult<()> {
    let s = spec(py, spec_json)?;
    let dir = CampaignDir::open(&out, &s).map_err(|e| err(py, e))?;
    dir.append(&lines).map_err(|e| err(py, e))
}

/// Writes ``out``'s ``report.csv`` and ``campaign.svg``.
#[pyfunction]
pub(crate) fn _campaign_report(py: Python<'_>, spec_json: &str, out: PathBuf) -> PyResult<()> {
    let s = spec(py, spec_json)?;
    let dir = CampaignDir::open(&out, &s).map_err(|e| err(py, e))?;
    py.detach(|| dir.write_report(&s))
        .map(|_| ())
        .map_err(|e| err(py, e))
}
