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
        let mut out = Vec::new();
        self.for_each_result(|r| out.push(r))?;
        Ok(out)
    }

    /// Hands each result of `runs.jsonl` to `f`, one line at a time.
    fn for_each_result(&self, mut f: impl FnMut(RunResult)) -> Result<(), ToolError> {
        let path = self.runs_path();
        let Ok(file) = File::open(&path) else {
            return Ok(());
        };
        for (n, line) in BufReader::new(file).lines().enumerate() {
            let line = line.map_err(read_err(&path))?;
            let r = serde_json::from_str(&line).map_err(|e| {
                spec_err(
                    "runs.jsonl",
                    format!("line {} is not a run result: {e}", n + 1),
                )
            })?;
            f(r);
        }
        Ok(())
    }

    /// The ids of the runs in `runs.jsonl` (each line read for its id
    /// alone, so that a large campaign resumes without holding its
    /// results).
    fn done_ids(&self) -> Result<HashSet<String>, ToolError> {
        #[derive(serde::Deserialize)]
        struct Id {
            id: String,
        }
        let path = self.runs_path();
        let Ok(f) = File::open(&path) else {
            return Ok(HashSet::new());
        };
        let mut out = HashSet::new();
        for (n, line) in BufReader::new(f).lines().enumerate() {
            let line = line.map_err(read_err(&path))?;
            let r: Id = serde_json::from_str(&line).map_err(|e| {
                spec_err(
                    "runs.jsonl",
                    format!("line {} is not a run result: {e}", n + 1),
                )
            })?;
            out.insert(r.id);
        }
        Ok(out)
    }

    /// The indices of the runs of `spec` not yet in `runs.jsonl`, in
    /// order; the runs are built one at a time for their ids, none kept.
    ///
    /// # Errors
    /// As [`CampaignDir::results`]; [`ToolError::CampaignSpec`] (key
    /// `runs.jsonl`) when the file holds a run that is not one of the
    /// spec's (a campaign written by a melarm whose run ids differ), so
    /// that nothing is run twice or counted twice.
    pub fn pending_indices(&self, spec: &CampaignSpec) -> Result<Vec<usize>, ToolError> {
        let mut done = self.done_ids()?;
        let mut pending = Vec::new();
        for i in 0..spec.len() {
            if !done.remove(&spec.build(i)?.id) {
                pending.push(i);
            }
        }
        if let Some(stray) = done.iter().next() {
            return Err(spec_err(
                "runs.jsonl",
                format!(
                    "holds run {stray}, which is not a run of this spec (run ids are a hash of \
                     each run's parameters; a campaign directory written by another version \
                     of melarm cannot be resumed): start the campaign in a new directory"
                ),
            ));
        }
        Ok(pending)
    }

    /// The runs of `spec` not yet in `runs.jsonl`, in index order (all in
    /// memory: [`CampaignDir::pending_indices`] is what a campaign uses).
    ///
    /// # Errors
    /// As [`CampaignDir::pending_indices`].
    pub fn pending(&self, spec: &CampaignSpec) -> Result<Vec<Run>, ToolError> {
        self.pending_indices(spec)?
            .into_iter()
            .map(|i| spec.build(i))
            .collect()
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

    /// Writes `refused.csv`: a line per run refused before it started
    /// (index, seed, id, why, the command that replays it), in index order.
    /// Returns how many.
    ///
    /// # Errors
    /// [`ToolError::Io`], and as [`CampaignDir::results`].
    pub fn write_refused(&self) -> Result<usize, ToolError> {
        let mut refused = Vec::new();
        self.for_each_result(|r| {
            if r.refused {
                refused.push(r);
            }
        })?;
        self.write_refused_csv(refused)
    }

    fn write_refused_csv(&self, mut refused: Vec<RunResult>) -> Result<usize, ToolError> {
        refused.sort_by_key(|r| r.index);
        let path = self.dir.join("refused.csv");
        let mut text = String::from("index,seed,id,reason,command\n");
        for r in &refused {
            text.push_str(&format!(
                "{},{},{},{},{}\n",
                r.index,
                r.seed,
                r.id,
                csv_field(r.error.as_deref().unwrap_or("")),
                csv_field(&r.command)
            ));
        }
        std::fs::write(&path, text).map_err(io_err(&path))?;
        Ok(refused.len())
    }

    /// Writes `report.csv`, `refused.csv` and `campaign.svg` from
    /// `runs.jsonl`.
    ///
    /// # Errors
    /// [`ToolError::Io`], and as [`CampaignDir::results`].
    pub fn write_report(&self, spec: &CampaignSpec) -> Result<Vec<ReportRow>, ToolError> {
        self.write_all(spec).map(|(rows, _)| rows)
    }

    /// [`CampaignDir::write_report`], and how many runs were refused.
    pub(super) fn write_all(
        &self,
        spec: &CampaignSpec,
    ) -> Result<(Vec<ReportRow>, usize), ToolError> {
        // Each result kept with what the report reads alone, so that a
        // large campaign's report does not hold every summary.
        let mut results = Vec::new();
        let mut refused = Vec::new();
        self.for_each_result(|mut r| {
            if r.refused {
                refused.push(r.clone());
            } else {
                r.command = String::new();
            }
            if let Some(serde_json::Value::Object(m)) = &mut r.summary {
                m.retain(|k, _| REPORTED.contains(&k.as_str()));
            }
            results.push(r);
        })?;
        let rows = report(spec, &results);
        drop(results);
        let csv = self.dir.join("report.csv");
        let mut text = String::from(ReportRow::HEADER);
        text.push('\n');
        for r in &rows {
            text.push_str(&r.csv());
            text.push('\n');
        }
        std::fs::write(&csv, text).map_err(io_err(&csv))?;
        let n = self.write_refused_csv(refused)?;
        super::plot::write_svg(spec, &rows, &self.dir.join("campaign.svg"))?;
        Ok((rows, n))
    }
}

/// The summary fields the report reads.
const REPORTED: [&str; 3] = ["success", "internal_force_rms_n", "internal_force_peak_n"];

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    //! Resuming: another spec, a torn line, a stray run id.
    use super::*;
    use crate::campaign::fixtures::{TOML, key_of, result_of};

    #[test]
    fn the_directory_refuses_another_spec_and_drops_a_torn_line() {
        let out = std::env::temp_dir().join(format!("melarm-campaign-dir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let spec = CampaignSpec::from_toml(TOML).unwrap();
        let dir = CampaignDir::open(&out, &spec).unwrap();
        let runs = spec.runs().unwrap();
        let fake = |r: &Run| result_of(r, None, Some("not run".into()), false);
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
            refused: false,
            wall_time_s: 0.0,
        };
        dir.append(&[stray.to_line()]).unwrap();
        assert_eq!(key_of(dir.pending(&spec).unwrap_err()), "runs.jsonl");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
