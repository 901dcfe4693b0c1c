//! # melarm-cli
//!
//! The tools built on the MELARM simulator ([`melarm_sim`]): the `melarm`
//! command line ([`cli_main`]), campaigns of thousands of transfers
//! ([`campaign`]), the slave laws compared by one tuning procedure
//! ([`mod@compare`]), the map of accepted box goals ([`goals`]), the
//! paper's figures recomputed (Figs 3, 5, 8, 11: [`figures`]), the
//! teleoperation target stream ([`teleop`]) and the SVG plots they draw.
//!
//! The simulator itself knows nothing of files, flags or plots; everything
//! here reaches it through its public API, and the tools' own failures
//! (files, specs, streams, `melarm ik` queries) are [`ToolError`], which
//! owns the command line's exit codes.
#![forbid(unsafe_code)]

pub mod campaign;
mod cli;
pub mod compare;
mod error;
pub mod figures;
mod files;
pub mod goals;
mod options;
pub mod palette;
mod svg;
pub mod teleop;

pub use cli::{cli_main, cli_main_embedded, write_summary};
pub use compare::{
    CompareOptions, CompareReport, LawReport, RunRecord, SweepPoint, compare, write_compare,
};
pub use error::{ToolError, sim_exit_code};
pub use goals::{GoalMap, GoalMapConfig, goal_map};
pub use teleop::{TargetLine, TargetReader};
