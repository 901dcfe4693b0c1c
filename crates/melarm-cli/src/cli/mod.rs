//! The `melarm` command line, written once here and reached from both the
//! Rust binary and the Python console script through [`cli_main`].
//!
//! Exit codes: 0 success; 1 a transfer that ran and failed (its log and
//! summary are written); 2 input refused before simulating (unreachable
//! goal, invalid value, bad usage); 3 anything else (I/O); 130 a campaign
//! stopped by Ctrl-C (what finished is kept; rerun to resume).
//!
//! This module holds the parser, the dispatch and the error printing; each
//! command's arguments and code live with their job: [`run`] (the
//! transfer and teleoperation runs), [`kinematics`] (the `fk`, `ik` and
//! `torques` queries) and [`tools`] (figures, goals, compare, export,
//! campaign).

use clap::{Parser, Subcommand};
use melarm_core::Short;
use melarm_sim::SimError;

use crate::error::ToolError;

mod kinematics;
mod run;
mod tools;

use kinematics::{FkArgs, IkArgs, TorquesArgs, run_fk, run_ik, run_torques};
pub use run::write_summary;
use run::{TeleopArgs, TransferArgs, run_teleop, run_transfer};
use tools::{
    CampaignArgs, CompareArgs, ExportArgs, FiguresArgs, GoalsArgs, run_campaign, run_compare,
    run_export, run_figures, run_goals,
};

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
    /// Compare the slave laws fairly over many seeds: each law's gain and
    /// guard settings tuned by the same trials and selection rule on
    /// tuning seeds 0..K, then every law measured at its chosen settings
    /// on held-out seeds (from 1000), each seed drawing the disturbances,
    /// the goal, the box mass and the speed, the same for every law.
    /// Prints success rates, paired and failure-counted force statistics
    /// and paired differences to open loop with 95% intervals, and the
    /// seeds where a law loses to open loop. Writes DIR/compare.csv,
    /// DIR/tuning.csv, DIR/compare_laws.csv, DIR/compare.json,
    /// DIR/compare.md and DIR/compare.svg.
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

/// Runs the `melarm` command line on `args` (the first item is the program
/// name, as in [`std::env::args`]) and returns the process exit code: 0
/// success, 1 a transfer that ran and failed, 2 input refused (unreachable
/// goal, invalid value, bad usage), 3 other errors, 130 a campaign stopped
/// by Ctrl-C. `--help` and
/// `--version` print and return 0.
///
/// This is the one entry point of both the `melarm` binary and the Python
/// package's `melarm` console script. It owns the process's Ctrl-C: a
/// campaign installs its handler (the first Ctrl-C lets the runs under way
/// finish and says how to resume). A caller that keeps its own Ctrl-C uses
/// [`cli_main_embedded`].
pub fn cli_main<I: IntoIterator<Item = String>>(args: I) -> i32 {
    run(args, true)
}

/// [`cli_main`] for a caller that keeps its own Ctrl-C (a Python session
/// calling `melarm.cli_main`): no signal handler is installed, so the
/// caller's Ctrl-C stays its own once the call returns; a campaign then
/// runs to its end (the caller's interrupt comes after it).
pub fn cli_main_embedded<I: IntoIterator<Item = String>>(args: I) -> i32 {
    run(args, false)
}

fn run<I: IntoIterator<Item = String>>(args: I, own_ctrl_c: bool) -> i32 {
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
        Command::Campaign(a) => run_campaign(&a, own_ctrl_c),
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
