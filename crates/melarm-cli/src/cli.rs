//! The `melarm` command line, written once here and reached from both the
//! Rust binary and the Python console script through [`cli_main`].
//!
//! Exit codes: 0 success; 1 a transfer that ran and failed (its log and
//! summary are written); 2 input refused before simulating (unreachable
//! goal, invalid value, bad usage); 3 anything else (I/O).

use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand, ValueEnum};
use melarm_core::transfer::Grasp;
use melarm_core::{
    Arm, Joints, Short, Side, Swivel, Target, Vec3, external_torques, fk, gravity_torques, ik,
};
use serde::Serialize;

use crate::error::ToolError;
use crate::files::io_err;
use crate::options::{CompareRunOptions, TeleopOptions, TransferOptions};
use crate::teleop::{TargetReader, TeleopEnd, drive};
use melarm_sim::LogRow;
use melarm_sim::SimError;
use melarm_sim::Transfer;
use melarm_sim::{FailureReason, TransferOutcome, TransferSummary};
use melarm_sim::{SlaveMode, TransferConfig};

#[derive(Debug, Parser)]
#[command(
    name = "melarm",
    version,
    about = "MELARM (1974) dual-arm robot: kinematics queries and the simulated box transfer"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate the cooperative box transfer of Section 4 and write
    /// DIR/log.csv and DIR/summary.json.
    Transfer(TransferArgs),
    /// Teleoperate the transfer: after the automatic approach, search and
    /// grip, the master follows box targets streamed as JSON lines
    /// (`{"t": s, "position": [x, y, z]}`, optional `"rotation"`: 3x3
    /// rows; t in seconds after the grip closes, robot frame, box centre)
    /// while the slave corrects by force. Writes DIR/log.csv as it goes and
    /// DIR/summary.json at the end. A target that cannot be followed is
    /// refused: the master holds and the event is logged. A malformed line
    /// stops the run safely (exit 2, the log so far kept).
    Teleop(TeleopArgs),
    /// Forward kinematics: elbow, wrist and prehension points for seven
    /// joint angles.
    Fk(FkArgs),
    /// Inverse kinematics: seven joint angles for a prehension point (lowest
    /// feasible elbow).
    Ik(IkArgs),
    /// Gravity torques (and those of a force at the hand) for seven joint
    /// angles.
    Torques(TorquesArgs),
    /// Recompute the paper's figures (Figs 3, 5, 8, 11 and the internal
    /// force per slave mode) as SVG images with the CSV data behind them.
    Figures(FiguresArgs),
    /// Map which box goals a transfer accepts: every goal of a grid (box
    /// centre, robot frame R) checked like `melarm transfer --goal` checks
    /// it, with the arm and joint that refuse each refused goal. Writes
    /// DIR/goals.csv and DIR/goals.svg.
    Goals(GoalsArgs),
    /// Compare the slave laws fairly over many seeds: each law's one gain
    /// tuned by the same log-spaced sweep and selection rule on tuning
    /// seeds 0..K, then every law measured at its chosen gain on held-out
    /// seeds (from 1000) under the same disturbance. Writes
    /// DIR/compare.csv, DIR/tuning.csv, DIR/compare.json and
    /// DIR/compare.svg and prints a table.
    Compare(CompareArgs),
    /// Export the arms as URDF or MJCF (robot frame R, Table 1's chain,
    /// masses, centres of gravity, limits and rates; prehension frames
    /// `right_hand` / `left_hand`), to FILE or stdout.
    Export(ExportArgs),
    /// Run a campaign: every run of a spec (SPEC.toml or SPEC.json: base,
    /// grid, random, seeds) on all cores, each result appended to
    /// DIR/runs.jsonl as it finishes; rerun to resume. Writes
    /// DIR/report.csv and DIR/campaign.svg.
    Campaign(CampaignArgs),
}

#[derive(Debug, Args)]
struct CampaignArgs {
    /// The spec, TOML or JSON (by its extension).
    spec: PathBuf,
    /// Output directory (resumed when it holds the same campaign).
    #[arg(long, default_value = "melarm-campaign")]
    out: PathBuf,
    /// Worker threads [default: every core].
    #[arg(long)]
    jobs: Option<usize>,
    /// No progress bar and no report on stdout.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum FormatArg {
    Urdf,
    Mjcf,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ArmsArg {
    Right,
    Left,
    Both,
}

#[derive(Debug, Args)]
struct ExportArgs {
    /// Output format.
    #[arg(value_enum)]
    format: FormatArg,
    /// Which arms.
    #[arg(long, value_enum, default_value = "both")]
    arm: ArmsArg,
    /// Add the table and the box (MJCF: free box, position actuators with
    /// the simulator's servo gains and torque limits, keyframes `home` and
    /// `approach`).
    #[arg(long)]
    scene: bool,
    /// Write to FILE instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct CompareArgs {
    /// Held-out seeds per law, from --first-seed.
    #[arg(long, default_value_t = 30)]
    seeds: usize,
    /// Tuning seeds: seeds 0..K.
    #[arg(long, default_value_t = 10)]
    tuning_seeds: usize,
    /// Points of each law's gain sweep, log-spaced over factors
    /// 2^-4..2^4 of its default (an odd number includes the default).
    #[arg(long, default_value_t = 9)]
    sweep: usize,
    /// First held-out seed (at least --tuning-seeds).
    #[arg(long, default_value_t = 1000)]
    first_seed: u64,
    /// The disturbances and the box every law and seed gets (each seed
    /// draws its own error directions and sensor errors).
    #[command(flatten)]
    run: CompareRunOptions,
    /// The laws to compare, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "secant,admittance,open-loop"
    )]
    laws: Vec<SlaveArg>,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Output directory.
    #[arg(long, default_value = "compare")]
    out: PathBuf,
    /// No progress bar, no table on stdout (errors still go to stderr).
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct GoalsArgs {
    /// Output directory.
    #[arg(long, default_value = "goals")]
    out: PathBuf,
    /// Grid spacing, metres (x from -0.40 to 0.40, y from 0.15 to 1.00, z
    /// from the resting height -1.25 to -0.90).
    #[arg(long, default_value_t = 0.05)]
    step: f64,
    /// How far inside every joint limit the planned postures must stay,
    /// degrees (as `melarm transfer --plan-margin`).
    #[arg(long, value_name = "DEG", default_value_t = 2.0)]
    plan_margin: f64,
}

#[derive(Debug, Args)]
struct FiguresArgs {
    /// Output directory.
    #[arg(long, default_value = "figures")]
    out: PathBuf,
    /// Monte Carlo samples per arm for Fig 3's reachable volume.
    #[arg(long, default_value_t = 20_000)]
    samples: usize,
    /// Torque sensor noise for Fig 8 and the transfers, N m.
    #[arg(long, default_value_t = 0.5)]
    sensor_noise: f64,
    /// Calibration error of the slave for Fig 11, metres.
    #[arg(long, default_value_t = 0.005)]
    calibration_error: f64,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum SlaveArg {
    Secant,
    OpenLoop,
    Admittance,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ArmArg {
    Right,
    Left,
}

impl From<ArmArg> for Side {
    fn from(a: ArmArg) -> Side {
        match a {
            ArmArg::Right => Side::Right,
            ArmArg::Left => Side::Left,
        }
    }
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct TransferArgs {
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
struct TeleopArgs {
    /// The stream of targets: a file of JSON lines, or - for standard input.
    #[arg(long)]
    targets: String,
    #[command(flatten)]
    run: TeleopOptions,
    #[command(flatten)]
    files: OutputArgs,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct FkArgs {
    /// Seven joint angles t1,...,t7 (radians, or degrees with --deg).
    #[arg(value_parser = parse_joints, allow_hyphen_values = true)]
    q: Joints,
    /// Which arm.
    #[arg(long, value_enum, default_value = "right")]
    arm: ArmArg,
    /// Angles in degrees.
    #[arg(long)]
    deg: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct IkArgs {
    /// Prehension point X,Y,Z in the arm's shoulder frame, metres.
    #[arg(value_parser = parse_vec3, allow_hyphen_values = true)]
    point: Vec3,
    /// Which arm.
    #[arg(long, value_enum, default_value = "right")]
    arm: ArmArg,
    /// The hand points forward and this many degrees below the horizontal,
    /// its x axis along i (the transfer's kind of grasp; the default
    /// transfer's hands point 35 degrees down).
    #[arg(long, default_value_t = 45.0, allow_hyphen_values = true)]
    pitch: f64,
    /// Print the angles (joints, swivel, feasible arcs) in degrees instead
    /// of radians; the point stays in metres and --pitch is always in
    /// degrees (the JSON output has both units either way).
    #[arg(long)]
    deg: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Also print the exact feasible swivel arcs and every IK solution
    /// (both elbow branches, the shoulder's second branch, the wrist flip)
    /// at the chosen swivel, each flagged within the limits or not.
    #[arg(long)]
    all: bool,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct TorquesArgs {
    /// Seven joint angles t1,...,t7 (radians, or degrees with --deg).
    #[arg(value_parser = parse_joints, allow_hyphen_values = true)]
    q: Joints,
    /// Which arm.
    #[arg(long, value_enum, default_value = "right")]
    arm: ArmArg,
    /// A force FX,FY,FZ (newtons, shoulder frame) applied at the hand.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    force: Option<Vec3>,
    /// Angles in degrees.
    #[arg(long)]
    deg: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn parse_list(s: &str, n: usize) -> Result<Vec<f64>, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    let v = v.map_err(|e| format!("{s:?}: {e}"))?;
    if v.len() != n {
        return Err(format!(
            "expected {n} comma-separated numbers, got {}",
            v.len()
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err("values must be finite".to_string());
    }
    Ok(v)
}

pub(crate) fn parse_vec3(s: &str) -> Result<Vec3, String> {
    parse_list(s, 3).map(|v| Vec3::new(v[0], v[1], v[2]))
}

fn parse_joints(s: &str) -> Result<Joints, String> {
    parse_list(s, 7).map(|v| Joints::from_column_slice(&v))
}

/// Runs the `melarm` command line on `args` (the first item is the program
/// name, as in [`std::env::args`]) and returns the process exit code: 0
/// success, 1 a transfer that ran and failed, 2 input refused (unreachable
/// goal, invalid value, bad usage), 3 other errors. `--help` and
/// `--version` print and return 0.
///
/// This is the one entry point of both the `melarm` binary and the Python
/// package's `melarm` console script.
pub fn cli_main<I: IntoIterator<Item = String>>(args: I) -> i32 {
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            // clap prints help/version to stdout and usage errors to stderr.
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let result = match cli.command {
        Command::Transfer(a) => run_transfer(&a),
        Command::Teleop(a) => run_teleop(&a),
        Command::Fk(a) => run_fk(&a),
        Command::Ik(a) => run_ik(&a),
        Command::Torques(a) => run_torques(&a),
        Command::Figures(a) => run_figures(&a),
        Command::Goals(a) => run_goals(&a),
        Command::Compare(a) => run_compare(&a),
        Command::Export(a) => run_export(&a),
        Command::Campaign(a) => run_campaign(&a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            match &e {
                ToolError::Sim(SimError::InvalidParameter {
                    name,
                    value,
                    reason,
                }) => eprintln!(
                    "melarm: invalid value {} for {}: {reason}",
                    Short(*value),
                    crate::options::flag_of_config_field(name)
                ),
                _ => eprintln!("melarm: {e}"),
            }
            e.exit_code()
        }
    }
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
    if let Some(r) = &s.failure_reason {
        let _ = writeln!(o, "  reason: {r}");
    }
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
         torque noise {} N m, bias {} N m, gain error {:.0} %, encoder offset {} mrad{}",
        c.calibration_error * 1e3,
        c.model_error.mass.max(c.model_error.com) * 100.0,
        Short(c.sensors.torque_noise),
        Short(c.sensors.torque_bias),
        c.sensors.torque_gain_error * 100.0,
        Short(c.sensors.encoder_offset * 1e3),
        if *c == ideal_of(c) { " (ideal)" } else { "" }
    );
    let _ = writeln!(
        o,
        "  internal force ({} slave): peak {:.1} N, rms {:.1} N",
        s.slave.name(),
        s.internal_force_peak_n,
        s.internal_force_rms_n
    );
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

fn run_transfer(a: &TransferArgs) -> Result<i32, ToolError> {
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
    Ok(if outcome.summary.success { 0 } else { 1 })
}

/// `melarm teleop`'s longest simulated time, seconds, unless given.
const TELEOP_DURATION: f64 = 600.0;

fn run_teleop(a: &TeleopArgs) -> Result<i32, ToolError> {
    let mut options = a.run.options.clone();
    // A stream is given longer than a planned transfer.
    options.duration = options.duration.or(Some(TELEOP_DURATION));
    let cfg = options.to_config()?;
    let input: Box<dyn std::io::BufRead> = if a.targets == "-" {
        Box::new(std::io::stdin().lock())
    } else {
        let p = PathBuf::from(&a.targets);
        Box::new(std::io::BufReader::new(File::open(&p).map_err(io_err(&p))?))
    };
    let mut reader = TargetReader::new(input);
    // The first line is read before anything is written: a stream that is
    // bad from its start is refused like any other bad input.
    let first = reader
        .next_target()
        .map_err(|(line, message)| ToolError::TeleopInput { line, message })?;
    let mut transfer = Transfer::new(&cfg)?;
    let mut log = LogWriter::create(&a.files.out, a.files.quiet, cfg.duration)?;
    let mut seen = 0;
    let result = drive(&mut transfer, &mut reader, first, &mut |t| {
        // Refusals go to stderr as they happen, and to the summary.
        for e in &t.events()[seen..] {
            eprintln!(
                "melarm teleop: t = {:.2} s: target ({}, {}, {}) m refused, holding: {}",
                e.t,
                Short(e.target[0]),
                Short(e.target[1]),
                Short(e.target[2]),
                e.reason
            );
        }
        seen = t.events().len();
        log.write_new(t)
    });
    let log_path = log.finish()?;
    let end = result?;
    let outcome = transfer.into_outcome();
    let summary_path = a.files.out.join("summary.json");
    write_summary(&outcome, &summary_path)?;
    if let Some(FailureReason::TeleopInput { line, message }) = &outcome.summary.failure {
        eprintln!(
            "melarm teleop: stopped at line {line} of {}: {message}; the log so far is in {}",
            a.targets,
            log_path.display()
        );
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

fn angles(q: &Joints, deg: bool) -> Joints {
    if deg { q.map(f64::to_radians) } else { *q }
}

#[derive(Serialize)]
struct FkOut {
    arm: &'static str,
    q_rad: [f64; 7],
    elbow: [f64; 3],
    wrist: [f64; 3],
    hand: [f64; 3],
    hand_rotation_columns: [[f64; 3]; 3],
    within_limits: bool,
}

fn arm_name(s: Side) -> &'static str {
    match s {
        Side::Right => "right",
        Side::Left => "left",
    }
}

fn v3(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn print_json<T: Serialize>(v: &T) -> Result<(), ToolError> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

fn run_campaign(a: &CampaignArgs) -> Result<i32, ToolError> {
    use crate::campaign::{CampaignOptions, CampaignSpec};
    let spec = CampaignSpec::from_path(&a.spec)?;
    if a.jobs == Some(0) {
        return Err(ToolError::CampaignSpec {
            key: "--jobs".into(),
            reason: "must be at least 1".into(),
        });
    }
    let opts = CampaignOptions {
        jobs: a.jobs.unwrap_or(0),
        progress: !a.quiet,
    };
    let done = crate::campaign::run_campaign(&spec, &a.out, opts)?;
    if !a.quiet {
        let mut o = std::io::stdout().lock();
        let _ = writeln!(
            o,
            "{} runs: {} done before, {} now; wrote {}",
            done.total,
            done.skipped,
            done.ran,
            a.out.join("runs.jsonl").display()
        );
        let _ = writeln!(
            o,
            "{:<18} {:<14} {:<11} {:>5} {:>8} {:>12}",
            "parameter", "value", "slave", "runs", "success", "median RMS N"
        );
        for r in &done.report {
            let _ = writeln!(
                o,
                "{:<18} {:<14} {:<11} {:>5} {:>7.0}% {:>12.2}",
                r.parameter,
                r.value,
                r.slave,
                r.runs,
                100.0 * r.success_rate(),
                r.internal_rms_n[1]
            );
        }
    }
    Ok(0)
}

fn run_export(a: &ExportArgs) -> Result<i32, ToolError> {
    use melarm_sim::export::{ArmSelection, ExportOptions};
    let opts = ExportOptions {
        arms: match a.arm {
            ArmsArg::Right => ArmSelection::Right,
            ArmsArg::Left => ArmSelection::Left,
            ArmsArg::Both => ArmSelection::Both,
        },
        scene: a.scene,
        ..ExportOptions::default()
    };
    let cfg = TransferConfig::default();
    let text = match a.format {
        FormatArg::Urdf => melarm_sim::export::urdf(&cfg, &opts)?,
        FormatArg::Mjcf => melarm_sim::export::mjcf(&cfg, &opts)?,
    };
    match &a.output {
        Some(path) => std::fs::write(path, text).map_err(io_err(path))?,
        None => {
            let mut out = std::io::stdout().lock();
            match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
                // A reader that stops early (`| head`) is not an error.
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    return Err(io_err(Path::new("<stdout>"))(e));
                }
                _ => {}
            }
        }
    }
    Ok(0)
}

fn run_fk(a: &FkArgs) -> Result<i32, ToolError> {
    let side: Side = a.arm.into();
    let arm = Arm::melarm(side);
    let q = angles(&a.q, a.deg);
    let p = fk(&arm, &q)?;
    let out = FkOut {
        arm: arm_name(side),
        q_rad: q.into(),
        elbow: v3(&p.elbow),
        wrist: v3(&p.wrist),
        hand: v3(&p.hand),
        hand_rotation_columns: [0, 1, 2].map(|c| v3(&p.hand_rotation.column(c).into_owned())),
        within_limits: melarm_core::within_limits(&arm, &q),
    };
    if a.json {
        print_json(&out)?;
    } else {
        println!("{} arm, shoulder frame (m):", out.arm);
        println!(
            "  elbow {:>9.4} {:>9.4} {:>9.4}",
            out.elbow[0], out.elbow[1], out.elbow[2]
        );
        println!(
            "  wrist {:>9.4} {:>9.4} {:>9.4}",
            out.wrist[0], out.wrist[1], out.wrist[2]
        );
        println!(
            "  hand  {:>9.4} {:>9.4} {:>9.4}",
            out.hand[0], out.hand[1], out.hand[2]
        );
        println!("  hand rotation K (rows; its columns are the hand's x, y, z axes):");
        for r in p.hand_rotation.row_iter() {
            println!("        {:>9.4} {:>9.4} {:>9.4}", r[0], r[1], r[2]);
        }
        println!("  within Table 1 limits: {}", out.within_limits);
    }
    Ok(0)
}

#[derive(Serialize)]
struct IkOut {
    arm: &'static str,
    point: [f64; 3],
    pitch_deg: f64,
    q_rad: [f64; 7],
    q_deg: [f64; 7],
    swivel_rad: f64,
    elbow: [f64; 3],
    wrist: [f64; 3],
    /// With `--all`: the feasible swivel arcs `[start, end]`, radians.
    #[serde(skip_serializing_if = "Option::is_none")]
    feasible_swivels_rad: Option<Vec<[f64; 2]>>,
    /// With `--all`: every solution at the swivel.
    #[serde(skip_serializing_if = "Option::is_none")]
    solutions: Option<Vec<SolutionOut>>,
}

#[derive(Serialize)]
struct SolutionOut {
    q_rad: [f64; 7],
    within_limits: bool,
}

fn run_ik(a: &IkArgs) -> Result<i32, ToolError> {
    let side: Side = a.arm.into();
    let arm = Arm::melarm(side);
    if !(a.pitch.is_finite() && a.pitch.abs() <= 90.0) {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name: "--pitch",
            value: a.pitch,
            reason: "must be finite and within [-90, 90] degrees",
        }));
    }
    let mut k = Grasp::pointing(0.4, a.pitch.to_radians()).right_hand_in_box;
    if side == Side::Left {
        k = melarm_core::mirror_rotation(&k);
    }
    let sol = ik(&arm, Target::Hand, &a.point, &k, Swivel::LOWEST_FEASIBLE).map_err(|cause| {
        ToolError::Ik {
            arm: arm_name(side),
            x: a.point.x,
            y: a.point.y,
            z: a.point.z,
            cause,
            swivel: binding_swivel(&arm, &a.point, &k, &cause),
        }
    })?;
    let out = IkOut {
        arm: arm_name(side),
        point: v3(&a.point),
        pitch_deg: a.pitch,
        q_rad: sol.q.into(),
        q_deg: sol.q.map(f64::to_degrees).into(),
        swivel_rad: sol.swivel,
        elbow: v3(&sol.elbow),
        wrist: v3(&sol.wrist),
        feasible_swivels_rad: None,
        solutions: None,
    };
    let mut out = out;
    if a.all {
        let sets = melarm_core::feasible_swivels(&arm, Target::Hand, &a.point, Some(&k), 0.0)?;
        out.feasible_swivels_rad =
            Some(sets.union.arcs().iter().map(|x| [x.start, x.end]).collect());
        let all = melarm_core::ik_all(&arm, Target::Hand, &a.point, &k, sol.swivel)?;
        out.solutions = Some(
            all.as_slice()
                .iter()
                .map(|c| SolutionOut {
                    q_rad: c.q.into(),
                    within_limits: c.within_limits,
                })
                .collect(),
        );
    }
    if a.json {
        print_json(&out)?;
    } else {
        let q = if a.deg { out.q_deg } else { out.q_rad };
        let unit = if a.deg { "deg" } else { "rad" };
        println!(
            "{} arm, hand at {:?} m, pitch {} deg:",
            out.arm, out.point, a.pitch
        );
        println!(
            "  q ({unit}) = {}",
            q.iter()
                .map(|v| format!("{v:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let ang = |v: f64| if a.deg { v.to_degrees() } else { v };
        println!("  swivel {:.4} {unit}", ang(out.swivel_rad));
        if let Some(arcs) = &out.feasible_swivels_rad {
            println!(
                "  feasible swivels ({unit}): {}",
                arcs.iter()
                    .map(|x| format!("[{:.4}, {:.4}]", ang(x[0]), ang(x[1])))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        if let Some(sols) = &out.solutions {
            println!("  every solution at this swivel ({unit}):");
            for s in sols {
                println!(
                    "    {}  {}",
                    s.q_rad
                        .iter()
                        .map(|v| format!("{:>8.4}", ang(*v)))
                        .collect::<Vec<_>>()
                        .join(" "),
                    if s.within_limits {
                        "within limits"
                    } else {
                        "outside the limits"
                    }
                );
            }
        }
    }
    Ok(0)
}

/// Where the lowest feasible elbow's binding limit was taken, for the
/// message of a failed `ik`: `None` when the joint is out of its range at
/// every swivel by itself (or the cause is not a joint limit), else the
/// swivel at which the arm comes closest to feasible. It repeats the
/// solver's own search (the joint alone, then the 720-point scan of the
/// circle) through the public API, and takes the scan point whose error is
/// exactly the solver's.
fn binding_swivel(
    arm: &Arm,
    p: &Vec3,
    k: &melarm_core::Mat3,
    cause: &melarm_core::Error,
) -> Option<f64> {
    let melarm_core::Error::JointLimit { joint, .. } = *cause else {
        return None;
    };
    let lim = arm.limits()?;
    let j = usize::from(joint).checked_sub(1)?;
    // The joint alone: its limits kept, the others' wide open.
    let mut alone = melarm_core::JointLimits {
        lower: [-1e3; 7],
        upper: [1e3; 7],
    };
    alone.lower[j] = lim.lower[j];
    alone.upper[j] = lim.upper[j];
    let mut params = *arm.params();
    params.limits = Some(alone);
    let alone_arm = Arm::new(params).ok()?;
    let sets = melarm_core::feasible_swivels(&alone_arm, Target::Hand, p, Some(k), 0.0).ok()?;
    if sets.union.is_empty() {
        return None;
    }
    (0..720)
        .map(|i| -std::f64::consts::PI + (i as f64 + 0.5) * (std::f64::consts::PI / 360.0))
        .find(
            |&phi| matches!(ik(arm, Target::Hand, p, k, Swivel::Angle(phi)), Err(e) if e == *cause),
        )
}

#[derive(Serialize)]
struct TorquesOut {
    arm: &'static str,
    q_rad: [f64; 7],
    gravity_nm: [f64; 7],
    force_n: Option<[f64; 3]>,
    force_nm: Option<[f64; 7]>,
    total_nm: [f64; 7],
}

fn run_torques(a: &TorquesArgs) -> Result<i32, ToolError> {
    let side: Side = a.arm.into();
    let arm = Arm::melarm(side);
    let q = angles(&a.q, a.deg);
    let g = gravity_torques(&arm, &q)?;
    let f = match &a.force {
        Some(f) => Some(external_torques(&arm, &q, f)?),
        None => None,
    };
    let total = g + f.unwrap_or_default();
    let out = TorquesOut {
        arm: arm_name(side),
        q_rad: q.into(),
        gravity_nm: g.into(),
        force_n: a.force.as_ref().map(v3),
        force_nm: f.map(Into::into),
        total_nm: total.into(),
    };
    if a.json {
        print_json(&out)?;
    } else {
        println!(
            "{} arm, torques applied on the joints (N m, paper sign; an actuator holding \
             still supplies minus these):",
            out.arm
        );
        for i in 0..7 {
            match &out.force_nm {
                Some(fm) => println!(
                    "  t{}: gravity {:>9.3}  force {:>9.3}  total {:>9.3}",
                    i + 1,
                    out.gravity_nm[i],
                    fm[i],
                    out.total_nm[i]
                ),
                None => println!("  t{}: {:>9.3}", i + 1, out.gravity_nm[i]),
            }
        }
    }
    Ok(0)
}

fn run_figures(a: &FiguresArgs) -> Result<i32, ToolError> {
    for (name, v) in [
        ("sensor_noise", a.sensor_noise),
        ("calibration_error", a.calibration_error),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(ToolError::Sim(SimError::InvalidParameter {
                name,
                value: v,
                reason: "must be finite and not negative",
            }));
        }
    }
    let cfg = crate::figures::FiguresConfig {
        out: a.out.clone(),
        workspace_samples: a.samples.max(1),
        seed: a.seed,
        sensor_noise: a.sensor_noise,
        calibration_error: a.calibration_error,
        ..crate::figures::FiguresConfig::default()
    };
    for r in crate::figures::write_figures(&cfg)? {
        println!("{}", r.line);
    }
    println!("wrote {}", cfg.out.display());
    Ok(0)
}

fn run_goals(a: &GoalsArgs) -> Result<i32, ToolError> {
    let mut cfg = crate::goals::GoalMapConfig {
        step: a.step,
        ..crate::goals::GoalMapConfig::default()
    };
    cfg.transfer.plan_margin = melarm_sim::RunOptions {
        plan_margin: Some(a.plan_margin),
        ..melarm_sim::RunOptions::default()
    }
    .to_config()?
    .plan_margin;
    let map = crate::goals::goal_map(&cfg)?;
    let files = crate::goals::write_goal_map(&map, &a.out)?;
    println!("{}", map.summary_line());
    println!(
        "wrote {}",
        files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(" and ")
    );
    Ok(0)
}

fn run_compare(a: &CompareArgs) -> Result<i32, ToolError> {
    let base = a.run.options.to_config()?;
    let opts = crate::compare::CompareOptions {
        base,
        laws: a
            .laws
            .iter()
            .map(|l| match l {
                SlaveArg::Secant => SlaveMode::Secant,
                SlaveArg::OpenLoop => SlaveMode::OpenLoop,
                SlaveArg::Admittance => SlaveMode::Admittance,
            })
            .collect(),
        seeds: a.seeds,
        first_seed: a.first_seed,
        tuning_seeds: a.tuning_seeds,
        sweep: a.sweep,
        threads: a.threads,
        progress: !a.quiet,
        ..crate::compare::CompareOptions::default()
    };
    // Refused before anything runs or is written; the options by the flag
    // typed.
    let report = crate::compare::compare(&opts).map_err(|e| match e {
        ToolError::Sim(SimError::InvalidParameter {
            name,
            value,
            reason,
        }) => ToolError::Sim(SimError::InvalidParameter {
            name: match name {
                "seeds" => "--seeds",
                "tuning_seeds" => "--tuning-seeds",
                "sweep" => "--sweep",
                "first_seed" => "--first-seed",
                "threads" => "--threads",
                "laws" => "--laws",
                other => other,
            },
            value,
            reason,
        }),
        other => other,
    })?;
    let files = crate::compare::write_compare(&report, &a.out)?;
    if !a.quiet {
        // A closed stdout (a pipe into `head`) is not worth a panic.
        let mut out = std::io::stdout().lock();
        let _ = write!(out, "{}", report.table());
        let _ = writeln!(
            out,
            "{} runs in {:.1} s on {} thread(s); wrote {}",
            report.tuning_runs.len() + report.held_out_runs.len(),
            report.wall_time_s,
            report.procedure.threads,
            files
                .iter()
                .map(|f| f.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(0)
}
