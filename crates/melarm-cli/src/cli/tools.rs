//! The tools' commands: `melarm figures`, `goals`, `compare`, `export` and
//! `campaign`, each a thin layer over its module of this crate (or the
//! simulator's export) that checks its flags and prints what it wrote.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use clap::{Args, ValueEnum};
use melarm_sim::{SimError, SlaveMode, TransferConfig};

use crate::error::ToolError;
use crate::files::io_err;
use crate::options::CompareRunOptions;

#[derive(Debug, Args)]
pub(super) struct FiguresArgs {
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

pub(super) fn run_figures(a: &FiguresArgs) -> Result<i32, ToolError> {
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

#[derive(Debug, Args)]
pub(super) struct GoalsArgs {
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

pub(super) fn run_goals(a: &GoalsArgs) -> Result<i32, ToolError> {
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

#[derive(Debug, Clone, Copy, ValueEnum)]
enum SlaveArg {
    Secant,
    OpenLoop,
    Admittance,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct CompareArgs {
    /// Held-out seeds per law, from --first-seed.
    #[arg(long, default_value_t = 100)]
    seeds: usize,
    /// Tuning seeds: seeds 0..K.
    #[arg(long, default_value_t = 10)]
    tuning_seeds: usize,
    /// Tuning trials per tuned law: the defaults, then quasi-random
    /// (Halton) factors on the gain (2^-4..2^4) and on each guard setting
    /// the law uses (2^-2..2^2); the same trials for every law.
    #[arg(long, default_value_t = 20)]
    sweep: usize,
    /// Half-width of each guard setting's range (max_step, deadband,
    /// min_force_change), octaves.
    #[arg(long, default_value_t = 2.0)]
    guard_octaves: f64,
    /// Box mass range LOW,HIGH each seed draws from uniformly, kg, or
    /// `off` (every seed has --box-mass).
    #[arg(long, default_value = "5,15", value_parser = parse_range)]
    box_mass_range: Range,
    /// Master speed range LOW,HIGH each seed draws from uniformly, m/s, or
    /// `off` (the default speed).
    #[arg(long, default_value = "0.03,0.05", value_parser = parse_range)]
    speed_range: Range,
    /// Every seed keeps the default goal (else each seed draws its goal
    /// from the accepted goal map).
    #[arg(long)]
    fixed_goal: bool,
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

/// A range option: `Some([low, high])`, or `None` for `off`.
#[derive(Debug, Clone, Copy)]
struct Range(Option<[f64; 2]>);

/// `LOW,HIGH` or `off`.
fn parse_range(s: &str) -> Result<Range, String> {
    if s.trim() == "off" {
        return Ok(Range(None));
    }
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match v.map_err(|e| format!("{s:?}: {e}"))?.as_slice() {
        [a, b] => Ok(Range(Some([*a, *b]))),
        _ => Err("expected LOW,HIGH or off".to_string()),
    }
}

pub(super) fn run_compare(a: &CompareArgs) -> Result<i32, ToolError> {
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
        guard_octaves: a.guard_octaves,
        variation: crate::compare::Variation {
            goal: !a.fixed_goal,
            box_mass: a.box_mass_range.0,
            speed: a.speed_range.0,
        },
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
                "guard_octaves" => "--guard-octaves",
                "variation.box_mass" => "--box-mass-range",
                "variation.speed" => "--speed-range",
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
pub(super) struct ExportArgs {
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

pub(super) fn run_export(a: &ExportArgs) -> Result<i32, ToolError> {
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

#[derive(Debug, Args)]
pub(super) struct CampaignArgs {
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

/// Set by the first Ctrl-C of `melarm campaign`: no new run starts.
static STOP: AtomicBool = AtomicBool::new(false);

/// Ctrl-C during a campaign: the first lets the runs under way finish and
/// be written (the campaign then says how to resume), the second stops at
/// once (a line cut short is dropped on the resume).
fn on_ctrl_c() {
    if STOP.swap(true, Ordering::SeqCst) {
        eprintln!("melarm: stopped; the runs that finished are kept");
        std::process::exit(INTERRUPTED);
    }
    eprintln!(
        "melarm: stopping: the runs under way finish and are written (Ctrl-C again to stop at once)"
    );
}

pub(super) fn run_campaign(a: &CampaignArgs, own_ctrl_c: bool) -> Result<i32, ToolError> {
    use crate::campaign::{CampaignOptions, CampaignSpec, run_campaign_until};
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
        warn: true,
    };
    // Without a handler Ctrl-C ends the process silently; the results are
    // flushed line by line either way. A handler already set (a second
    // campaign in one process) keeps working. An embedded call leaves the
    // caller's Ctrl-C alone: the handler could not be removed again.
    if own_ctrl_c {
        let _ = ctrlc::set_handler(on_ctrl_c);
    }
    // An earlier campaign of this process (`cli_main` from Python) may have
    // been stopped.
    STOP.store(false, Ordering::SeqCst);
    let done = run_campaign_until(&spec, &a.out, opts, &STOP, &AtomicUsize::new(0))?;
    let refused = if done.refused > 0 {
        format!(
            "; {} refused before starting (not in the success rates; listed in {})",
            done.refused,
            a.out.join("refused.csv").display()
        )
    } else {
        String::new()
    };
    if !a.quiet {
        let mut o = std::io::stdout().lock();
        let _ = writeln!(
            o,
            "{} runs: {} done before, {} now{refused}; wrote {}",
            done.total,
            done.skipped,
            done.ran,
            a.out.join("runs.jsonl").display()
        );
        let _ = writeln!(
            o,
            "{:<18} {:<14} {:<11} {:>5} {:>7} {:>8} {:>12}",
            "parameter", "value", "slave", "runs", "refused", "success", "median RMS N"
        );
        for r in &done.report {
            let rate = r.success_rate();
            let rate = if rate.is_finite() {
                format!("{:.0}%", 100.0 * rate)
            } else {
                "-".to_string()
            };
            let rms = r.internal_rms_n[1];
            let rms = if rms.is_finite() {
                format!("{rms:.2}")
            } else {
                "-".to_string()
            };
            let _ = writeln!(
                o,
                "{:<18} {:<14} {:<11} {:>5} {:>7} {:>8} {:>12}",
                r.parameter, r.value, r.slave, r.runs, r.refused, rate, rms
            );
        }
    }
    if STOP.load(Ordering::SeqCst) {
        let finished = done.skipped + done.ran;
        eprintln!(
            "melarm: interrupted: {finished} of {} runs finished ({} in this call), kept in {}; \
             to resume, run the same command again (`melarm campaign {} --out {}`): the \
             finished runs are skipped",
            done.total,
            done.ran,
            a.out.join("runs.jsonl").display(),
            a.spec.display(),
            a.out.display()
        );
        return Ok(INTERRUPTED);
    }
    Ok(0)
}

/// The exit code of a campaign stopped by Ctrl-C (128 + SIGINT, as a
/// shell reports a process that SIGINT ended).
const INTERRUPTED: i32 = 130;
