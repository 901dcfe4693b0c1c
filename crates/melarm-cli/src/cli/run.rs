//! `melarm transfer` and `melarm teleop`: a run simulated to its end or
//! driven by a stream of targets, its log written row by row as it goes,
//! its summary at the end and the report printed.

use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};

use clap::Args;
use melarm_core::Short;
use melarm_sim::{
    FailureReason, LogRow, SlaveMode, Transfer, TransferConfig, TransferOutcome, TransferSummary,
};

use crate::error::ToolError;
use crate::files::{io_err, read_err};
use crate::options::{TeleopOptions, TransferOptions};
use crate::teleop::{Feed, LineError, Taken, TargetReader, TeleopEnd, drive, read_all};

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct TransferArgs {
    #[command(flatten)]
    run: TransferOptions,
    #[command(flatten)]
    files: OutputArgs,
}

/// Where a run writes, and whether it prints.
#[derive(Debug, Args)]
struct OutputArgs {
    /// Output directory.
    #[arg(long, default_value = "melarm-out")]
    out: PathBuf,
    /// No progress bar, no summary on stdout (errors still go to stderr).
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct TeleopArgs {
    /// The stream of targets: a file of JSON lines (every line checked
    /// before the run starts), or - for standard input.
    #[arg(long)]
    targets: String,
    /// Pace the simulation to the wall clock and read the targets as they
    /// arrive: a target takes effect when it arrives, or at its `t` if
    /// later. Without it the simulation runs as fast as it can and waits
    /// for each next line (a recorded stream replays exactly).
    #[arg(long)]
    realtime: bool,
    #[command(flatten)]
    run: TeleopOptions,
    #[command(flatten)]
    files: OutputArgs,
}

/// Writes the summary of an outcome as pretty JSON.
///
/// # Errors
/// [`ToolError::Io`] or [`ToolError::Json`].
pub fn write_summary(outcome: &TransferOutcome, path: &Path) -> Result<(), ToolError> {
    let text = serde_json::to_string_pretty(&outcome.summary)?;
    std::fs::write(path, text + "\n").map_err(io_err(path))
}

/// `log.csv`, written row by row as a run makes them and flushed often, so
/// that a run that stops keeps its log; with the progress bar.
struct LogWriter {
    w: BufWriter<File>,
    path: PathBuf,
    written: usize,
    line: String,
    bar: Option<indicatif::ProgressBar>,
    duration: f64,
}

impl LogWriter {
    fn create(out: &Path, quiet: bool, duration: f64) -> Result<LogWriter, ToolError> {
        std::fs::create_dir_all(out).map_err(io_err(out))?;
        let path = out.join("log.csv");
        let file = File::create(&path).map_err(io_err(&path))?;
        let mut w = BufWriter::new(file);
        writeln!(w, "{}", LogRow::names().join(",")).map_err(io_err(&path))?;
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(1000);
            b.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
        Ok(LogWriter {
            w,
            path,
            written: 0,
            line: String::new(),
            bar,
            duration,
        })
    }

    /// Writes the rows the run has made since the last call.
    fn write_new(&mut self, t: &Transfer) -> Result<(), ToolError> {
        for row in &t.rows()[self.written..] {
            self.line.clear();
            row.write_csv(&mut self.line);
            self.line.push('\n');
            self.w
                .write_all(self.line.as_bytes())
                .map_err(io_err(&self.path))?;
            self.written += 1;
            // Flushed every 0.1 s of simulated time at the default sensing
            // rate (12 rows) and at the end.
            if self.written.is_multiple_of(12) {
                self.w.flush().map_err(io_err(&self.path))?;
            }
        }
        if let Some(b) = &self.bar {
            b.set_position(((t.time() / self.duration).min(1.0) * 1000.0) as u64);
            b.set_message(format!("t = {:.1} s, {}", t.time(), t.phase().name()));
        }
        Ok(())
    }

    fn finish(mut self) -> Result<PathBuf, ToolError> {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        self.w.flush().map_err(io_err(&self.path))?;
        Ok(self.path)
    }
}

/// The configuration with every disturbance off, to tell whether a run was
/// the ideal robot.
fn ideal_of(c: &TransferConfig) -> TransferConfig {
    let mut i = *c;
    i.make_ideal();
    i
}

/// Whether the run logged any tick of the transfer phase (the internal
/// force's figures measure only that phase).
fn carried(outcome: &TransferOutcome) -> bool {
    let transfer = f64::from(melarm_sim::Phase::Transfer as u8);
    outcome
        .log
        .column("phase")
        .is_some_and(|phases| phases.contains(&transfer))
}

/// The failure of a run on stderr: printed even with `--quiet`, which
/// silences the summary, not the reason a run failed.
fn report_failure(outcome: &TransferOutcome, command: &str) {
    let s = &outcome.summary;
    if !s.success {
        eprintln!(
            "melarm {command}: FAILED (phase reached: {}){}",
            s.phase_reached.name(),
            s.failure_reason
                .as_ref()
                .map_or(String::new(), |r| format!(": {r}"))
        );
    }
}

fn report(
    outcome: &TransferOutcome,
    baseline: Option<&TransferSummary>,
    log_path: &Path,
    summary_path: &Path,
    command: &str,
) {
    let s = &outcome.summary;
    // A closed pipe (`melarm transfer | head`) ends the report quietly,
    // not in a panic: the files are written already.
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "melarm {command}: {} (phase reached: {})",
        if s.success { "success" } else { "FAILED" },
        s.phase_reached.name()
    );
    // The reason of a failure goes to stderr (report_failure).
    let _ = writeln!(
        o,
        "  box: {:.1} mm from the goal, tilt max {:.2} deg",
        s.box_goal_error_m * 1e3,
        s.box_tilt_max_deg
    );
    let c = &s.config;
    let _ = writeln!(
        o,
        "  disturbances: calibration error {:.1} mm, model error {:.0} % (masses, centres of gravity), \
         torque noise {} N m, bias {} N m, drift {} N m/sqrt(s), gain error {:.0} %, encoder offset {} mrad; \
         sensor latency {} ms, control jitter {} ms, actuator lag {} / {} ms (t1-t4 / t5-t7), \
         joint friction {} / {} N m{}",
        c.calibration_error * 1e3,
        c.model_error.mass.max(c.model_error.com) * 100.0,
        Short(c.sensors.torque_noise),
        Short(c.sensors.torque_bias),
        Short(c.sensors.torque_drift),
        c.sensors.torque_gain_error * 100.0,
        Short(c.sensors.encoder_offset * 1e3),
        Short((c.sensors.latency * 1e4).round() / 10.0),
        Short(c.rates.jitter * 1e3),
        Short((c.servo.actuator_lag[0] * 1e4).round() / 10.0),
        Short((c.servo.actuator_lag[4] * 1e4).round() / 10.0),
        Short(c.servo.coulomb_friction[0]),
        Short(c.servo.coulomb_friction[4]),
        if *c == ideal_of(c) { " (ideal)" } else { "" }
    );
    if carried(outcome) {
        let _ = writeln!(
            o,
            "  internal force ({} slave): peak {:.1} N, rms {:.1} N",
            s.slave.name(),
            s.internal_force_peak_n,
            s.internal_force_rms_n
        );
        let _ = writeln!(
            o,
            "    in parts (rms): squeeze {:.1} N (mean {:.1} N, compression positive), load-share error \
             {:.1} N, horizontal shear {:.1} N; internal moment {:.2} N m (peak {:.2} N m, twist {:.2} N m)",
            s.squeeze_rms_n,
            s.squeeze_mean_n,
            s.load_share_error_rms_n,
            s.shear_horizontal_rms_n,
            s.internal_moment_rms_nm,
            s.internal_moment_peak_nm,
            s.twist_rms_nm
        );
    } else {
        // Zeros here would read as a perfect slave.
        let _ = writeln!(
            o,
            "  internal force ({} slave): n/a (the box was never carried: no transfer phase)",
            s.slave.name()
        );
    }
    if let Some(b) = baseline {
        let _ = writeln!(
            o,
            "  without correction (open-loop slave, same seed and disturbances): peak {:.1} N, rms {:.1} N{}",
            b.internal_force_peak_n,
            b.internal_force_rms_n,
            if b.success { "" } else { " (that run failed)" }
        );
    }
    if !s.events.is_empty() {
        let _ = writeln!(
            o,
            "  {} streamed target(s) refused (see summary events)",
            s.events.len()
        );
    }
    let _ = writeln!(
        o,
        "  simulated {:.1} s in {:.2} s ({:.0}x real time)",
        s.sim_time_s, s.wall_time_s, s.real_time_factor
    );
    let _ = writeln!(
        o,
        "  wrote {} ({} rows) and {}",
        log_path.display(),
        s.log_rows,
        summary_path.display()
    );
}

pub(super) fn run_transfer(a: &TransferArgs) -> Result<i32, ToolError> {
    let cfg = a.run.options.to_config()?;
    // Refuse bad values and unreachable goals before touching the file system.
    let mut transfer = Transfer::new(&cfg)?;
    let mut log = LogWriter::create(&a.files.out, a.files.quiet, cfg.duration)?;
    let result = loop {
        match transfer.step() {
            Ok(s) => {
                log.write_new(&transfer)?;
                if s.is_done() {
                    break Ok(());
                }
            }
            Err(e) => break Err(e),
        }
    };
    // Whatever happened, the rows made so far reach the file.
    let log_path = log.finish()?;
    result?;
    let outcome = transfer.into_outcome();
    let summary_path = a.files.out.join("summary.json");
    write_summary(&outcome, &summary_path)?;
    if !a.files.quiet {
        // The paper's point on this very run: the same seed and
        // disturbances without any correction (printed only; `--slave
        // open-loop` writes that run's own files).
        let baseline = (cfg.slave.mode != SlaveMode::OpenLoop)
            .then(|| {
                let mut b = cfg;
                b.slave.mode = SlaveMode::OpenLoop;
                melarm_sim::simulate_transfer(&b).ok()
            })
            .flatten();
        report(
            &outcome,
            baseline.as_ref().map(|o| &o.summary),
            &log_path,
            &summary_path,
            "transfer",
        );
    }
    report_failure(&outcome, "transfer");
    Ok(if outcome.summary.success { 0 } else { 1 })
}

/// `melarm teleop`'s longest simulated time, seconds, unless given.
const TELEOP_DURATION: f64 = 600.0;

pub(super) fn run_teleop(a: &TeleopArgs) -> Result<i32, ToolError> {
    let mut options = a.run.options.clone();
    // A stream is given longer than a planned transfer.
    options.duration = options.duration.or(Some(TELEOP_DURATION));
    let cfg = options.to_config()?;
    let from_stdin = a.targets == "-";
    let source = if from_stdin {
        "standard input".to_string()
    } else {
        a.targets.clone()
    };
    let bad = |(line, message): LineError| ToolError::TeleopInput {
        stream: source.clone(),
        line,
        message,
    };
    let input: Box<dyn std::io::BufRead + Send> = if from_stdin {
        Box::new(std::io::BufReader::new(std::io::stdin()))
    } else {
        let p = PathBuf::from(&a.targets);
        Box::new(std::io::BufReader::new(
            File::open(&p).map_err(read_err(&p))?,
        ))
    };
    let mut reader = TargetReader::with_end(input, cfg.duration);
    // Before anything is simulated or written: a file is checked whole, a
    // stream by its first line, so that input bad from the start is
    // refused like any other bad input.
    let mut feed = if from_stdin {
        if a.realtime {
            Feed::live(reader)
        } else {
            let first = reader.next_target().map_err(bad)?;
            Feed::Stream {
                reader,
                ahead: Some(first),
            }
        }
    } else {
        let all = read_all(&mut reader).map_err(bad)?;
        if all.is_empty() {
            eprintln!(
                "melarm teleop: warning: {source} holds no targets: the box is gripped, \
                 placed where it was and released"
            );
        }
        if a.realtime {
            Feed::replayed(all)
        } else {
            Feed::Checked(all)
        }
    };
    let mut transfer = Transfer::new(&cfg)?;
    let mut log = LogWriter::create(&a.files.out, a.files.quiet, cfg.duration)?;
    let mut seen = 0;
    let mut taken = Taken::default();
    let result = drive(
        &mut transfer,
        &mut feed,
        cfg.duration,
        &mut taken,
        &mut |t| {
            // Refusals go to stderr as they happen, and to the summary, in
            // the stream's time base.
            for e in &t.events()[seen..] {
                eprintln!(
                    "melarm teleop: t = {:.2} s after the grip: target ({}, {}, {}) m refused, \
                     keeping to the last accepted target: {}",
                    e.after_grip.unwrap_or(0.0),
                    Short(e.target[0]),
                    Short(e.target[1]),
                    Short(e.target[2]),
                    e.reason
                );
            }
            seen = t.events().len();
            log.write_new(t)
        },
    );
    let log_path = log.finish()?;
    let end = result?;
    // (A file without targets was warned about before the run.)
    if from_stdin && taken.ended && taken.targets == 0 {
        eprintln!(
            "melarm teleop: warning: {source} held no targets: the box was gripped, placed \
             where it was and released"
        );
    }
    let outcome = transfer.into_outcome();
    let summary_path = a.files.out.join("summary.json");
    write_summary(&outcome, &summary_path)?;
    if let Some(FailureReason::TeleopInput { line, message }) = &outcome.summary.failure {
        eprintln!(
            "melarm teleop: stopped: {source}, line {line}: {message}; the log so far is in {}",
            log_path.display()
        );
    } else {
        report_failure(&outcome, "teleop");
    }
    if !a.files.quiet {
        report(&outcome, None, &log_path, &summary_path, "teleop");
    }
    Ok(match end {
        TeleopEnd::BadInput => 2,
        TeleopEnd::Finished(_) if outcome.summary.success => 0,
        TeleopEnd::Finished(_) => 1,
    })
}
