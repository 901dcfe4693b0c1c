//! A campaign's directory: `spec.json` written or checked, `runs.jsonl`
//! appended line by line (a line torn by a kill dropped), the runs still
//! pending on a resume, and the report written from what is done.

use std::collections::HashSet;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use super::{CampaignSpec, ReportRow, Run, RunResult, report, spec_err};
use crate::error::ToolError;
use crate::files::{io_err, read_err};

/// A campaign's directory.
#[derive(Debug, Clone)]
pub struct CampaignDir {
    dir: PathBuf,
}

impl CampaignDir {
    /// Opens (or creates) `dir` for `spec`: writes `spec.json`, or checks
    /// that the one there is this spec, and drops a last line of
    /// `runs.jsonl` that a kill cut short.
    ///
    /// # Errors
    /// [`ToolError::CampaignSpec`] (key `out`) when `dir` holds another
    /// campaign; [`ToolError::Io`].
    pub fn open(dir: &Path, spec: &CampaignSpec) -> Result<CampaignDir, ToolError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let spec_path = dir.join("spec.json");
        let text = spec.to_json() + "\n";
        match std::fs::read_to_string(&spec_path) {
            Ok(old) => {
                let same = serde_json::from_str::<CampaignSpec>(&old).is_ok_and(|o| &o == spec);
                if !same {
                    return Err(spec_err(
                        "out",
                        format!(
                            "{} holds another campaign (its spec.json differs); use a new directory",
                            dir.display()
                        ),
                    ));
                }
            }
            Err(_) => std::fs::write(&spec_path, text).map_err(io_err(&spec_path))?,
        }
        let d = CampaignDir {
            dir: dir.to_path_buf(),
        };
        d.drop_torn_line()?;
        Ok(d)
    }

    /// `runs.jsonl`.
    pub fn runs_path(&self) -> PathBuf {
        self.dir.join("runs.jsonl")
    }

    /// A kill while a line was written leaves it without its newline:
    /// cut it off, so that the run is done again.
    fn drop_torn_line(&self) -> Result<(), ToolError> {
        let path = self.runs_path();
        let Ok(bytes) = std::fs::read(&path) else {
            return Ok(());
        };
        let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        if keep < bytes.len() {
            let f = OpenOptions::new()
                .write(true)
                .open(&path)
                .map_err(io_err(&path))?;
            f.set_len(keep as u64).map_err(io_err(&path))?;
        }
        Ok(())
    }

    /// The results in `runs.jsonl`, in file order.
    ///
    /// # Errors
    /// [`ToolError::Read`]; [`ToolError::CampaignSpec`] (key `runs.jsonl`) for
    /// a line that is not a result.
    pub fn results(&self) -> Result<Vec<RunResult>, ToolError> {
        let path = self.runs_path();
        let Ok(f) = File::open(&path) else {
            return Ok(Vec::new());
        };
        let mut out = Vec::new();
        for (n, line) in BufReader::new(f).lines().enumerate() {
            let line = line.map_err(read_err(&path))?;
            let r = serde_json::from_str(&line).map_err(|e| {
                spec_err(
                    "runs.jsonl",
                    format!("line {} is not a run result: {e}", n + 1),
                )
            })?;
            out.push(r);
        }
        Ok(out)
    }

    /// The runs of `spec` not yet in `runs.jsonl`, in index order.
    ///
    /// # Errors
    /// As [`CampaignDir::results`] and [`CampaignSpec::runs`];
    /// [`ToolError::CampaignSpec`] (key `runs.jsonl`) when the file holds a
    /// run that is not one of the spec's (a campaign written by a melarm
    /// whose run ids differ), so that nothing is run twice or counted twice.
    pub fn pending(&self, spec: &CampaignSpec) -> Result<Vec<Run>, ToolError> {
        let done: HashSet<String> = self.results()?.into_iter().map(|r| r.id).collect();
        let runs = spec.runs()?;
        let known: HashSet<&str> = runs.iter().map(|r| r.id.as_str()).collect();
        if let Some(stray) = done.iter().find(|id| !known.contains(id.as_str())) {
            return Err(spec_err(
                "runs.jsonl",
                format!(
                    "holds run {stray}, which is not a run of this spec (run ids are a hash of \
                     each run's parameters; a campaign directory written by another version \
                     of melarm cannot be resumed): start the campaign in a new directory"
                ),
            ));
        }
        Ok(runs.into_iter().filter(|r| !done.contains(&r.id)).collect())
    }

    /// Appends result lines and flushes them to the file.
    ///
    /// # Errors
    /// [`ToolError::Io`].
    pub fn append(&self, lines: &[String]) -> Result<(), ToolError> {
        let path = self.runs_path();
        let mut f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(io_err(&path))?;
        let mut text = String::new();
        for l in lines {
            text.push_str(l);
            text.push('\n');
        }
        f.write_all(text.as_bytes()).map_err(io_err(&path))?;
        f.flush().map_err(io_err(&path))
    }

    /// Writes `report.csv` and `campaign.svg` from `runs.jsonl`.
    ///
    /// # Errors
    /// [`ToolError::Io`], and as [`CampaignDir::results`].
    pub fn write_report(&self, spec: &CampaignSpec) -> Result<Vec<ReportRow>, ToolError> {
        let rows = report(spec, &self.results()?);
        let csv = self.dir.join("report.csv");
        let mut text = String::from(ReportRow::HEADER);
        text.push('\n');
        for r in &rows {
            text.push_str(&r.csv());
            text.push('\n');
        }
        std::fs::write(&csv, text).map_err(io_err(&csv))?;
        super::plot::write_svg(&rows, &self.dir.join("campaign.svg"))?;
        Ok(rows)
    }
}

#[cfg(test)]
mod tests {
    //! Resuming: another spec, a torn line, a stray run id.
    use super::*;
    use crate::campaign::fixtures::{TOML, key_of};

    #[test]
    fn the_directory_refuses_another_spec_and_drops_a_torn_line() {
        let out = std::env::temp_dir().join(format!("melarm-campaign-dir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let dir = CampaignDir::open(&out, &spec).unwrap();
        let runs = spec.runs().unwrap();
        let fake = |r: &Run| RunResult {
            id: r.id.clone(),
            index: r.index,
            seed: r.seed,
            params: r.params.clone(),
            command: r.command(),
            summary: None,
            error: Some("not run".into()),
            wall_time_s: 0.0,
        };
        dir.append(&[fake(&runs[0]).to_line(), fake(&runs[5]).to_line()])
            .unwrap();
        // A kill in the middle of the third line.
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.runs_path())
            .unwrap();
        f.write_all(&fake(&runs[7]).to_line().as_bytes()[..40])
            .unwrap();
        drop(f);
        let dir = CampaignDir::open(&out, &spec).unwrap();
        let pending = dir.pending(&spec).unwrap();
        assert_eq!(pending.len(), 10);
        assert!(pending.iter().all(|r| r.index != 0 && r.index != 5));
        let other = CampaignSpec::from_json(r#"{"seeds": 2}"#).unwrap();
        assert_eq!(key_of(CampaignDir::open(&out, &other).unwrap_err()), "out");
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn a_stray_id_is_refused() {
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let run = spec.run(4).unwrap();
        // A line whose id the spec does not have (another version's ids).
        let out = std::env::temp_dir().join(format!("melarm-campaign-ids-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let dir = CampaignDir::open(&out, &spec).unwrap();
        let stray = RunResult {
            id: "0123456789abcdef".into(),
            index: 0,
            seed: 0,
            params: run.params.clone(),
            command: run.command(),
            summary: None,
            error: Some("not run".into()),
            wall_time_s: 0.0,
        };
        dir.append(&[stray.to_line()]).unwrap();
        assert_eq!(key_of(dir.pending(&spec).unwrap_err()), "runs.jsonl");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
