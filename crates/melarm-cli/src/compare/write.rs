//! The files of a comparison: the run lists as CSV, the report as JSON, and
//! its figure.

use std::path::{Path, PathBuf};

use super::plot::write_compare_svg;
use super::{CompareReport, RUNS_CSV_HEADER, RunRecord};
use crate::error::ToolError;
use crate::files::{io_err, write_csv};

/// Writes `runs` as CSV to `path`, with [`RUNS_CSV_HEADER`].
///
/// # Errors
/// [`ToolError::Io`] when the file cannot be written.
pub fn write_runs_csv(runs: &[RunRecord], path: &Path) -> Result<(), ToolError> {
    write_csv(path, RUNS_CSV_HEADER, runs.iter().map(RunRecord::csv_row))
}

/// Writes the report (without the run lists) as pretty JSON to `path`.
///
/// # Errors
/// [`ToolError::Io`] or [`ToolError::Json`].
pub fn write_compare_json(report: &CompareReport, path: &Path) -> Result<(), ToolError> {
    let text = serde_json::to_string_pretty(report)?;
    std::fs::write(path, text + "\n").map_err(io_err(path))
}

/// Writes every file of a comparison into `out` (created if needed):
/// `compare.csv`, `tuning.csv`, `compare.json` and `compare.svg`; returns
/// their paths in that order.
///
/// # Errors
/// [`ToolError::Io`] when a directory or file cannot be written;
/// [`ToolError::Json`].
pub fn write_compare(report: &CompareReport, out: &Path) -> Result<Vec<PathBuf>, ToolError> {
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let files = [
        out.join("compare.csv"),
        out.join("tuning.csv"),
        out.join("compare.json"),
        out.join("compare.svg"),
    ];
    write_runs_csv(&report.held_out_runs, &files[0])?;
    write_runs_csv(&report.tuning_runs, &files[1])?;
    write_compare_json(report, &files[2])?;
    write_compare_svg(report, &files[3])?;
    Ok(files.to_vec())
}
