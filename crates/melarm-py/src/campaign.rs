//! `melarm.campaign`'s engine: specs checked, runs listed, executed and
//! appended, and the report written, all by [`melarm_cli::campaign`], so
//! that the local and the Ray backends give the same lines bit for bit.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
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
/// ``(total, skipped, ran)``. Ctrl-C (any signal handler's exception)
/// starts no new run, lets the runs under way finish and be written, and
/// then raises.
#[pyfunction]
#[pyo3(signature = (spec_json, out, jobs = 0, progress = false))]
pub(crate) fn _campaign_run(
    py: Python<'_>,
    spec_json: &str,
    out: PathBuf,
    jobs: usize,
    progress: bool,
) -> PyResult<(usize, usize, usize)> {
    let s = spec(py, spec_json)?;
    let stop = AtomicBool::new(false);
    let mut interrupted = None;
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            // Refused runs warned about on stderr, as `melarm campaign` does.
            let opts = CampaignOptions {
                jobs,
                progress,
                warn: true,
            };
            run_campaign_until(&s, &out, opts, &stop)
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
        }
        worker
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p))
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    result
        .map(|o| (o.total, o.skipped, o.ran))
        .map_err(|e| err(py, e))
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
