//! `melarm figures`: the paper's figures recomputed by this code.
//!
//! Each figure is written as an SVG (text as SVG text, so no system fonts are
//! needed) beside the CSV data behind it (`<name>.csv`; Fig 3 also
//! `fig3_workspace_grid.csv`), and summed up in one line of key numbers.
//! Each view names its frame: the robot frame R (origin midway between the
//! shoulders, x right, y forward, z up) or the right shoulder frame S.
//!
//! | figure | what | data |
//! |---|---|---|
//! | Fig 3 | the wrist's reachable region under Table 1's limits, drawn filled and outlined in the sagittal plane through the right shoulder and the front plane through both shoulders (R), and the reachable volume | a grid in each plane classified by [`melarm_core::ik_wrist`] with the lowest feasible elbow ([`workspace_slices`]); the volume by Monte Carlo over a cube around the shoulder ([`workspace`]) |
//! | Fig 5 | elbow circles of a few wrist targets (S), the lowest elbow (Eq 7), a cross where it violates a limit, and there the lowest feasible elbow; shoulder and wrist marked, one legend entry per target | [`melarm_core::elbow_circle`], [`melarm_core::Swivel`] |
//! | Fig 8 | Eq 15's theoretical torque against the simulated torsion-bar reading while t4 sweeps slowly from the straight-down posture through its range | the simulated world, sensor noise on |
//! | Fig 11 | the slave's correction path and measured force for `secant`, `open-loop` and `admittance` under a calibration error | [`simulate_transfer`](melarm_sim::simulate_transfer) |
//! | internal force | the ground-truth internal force over time for the three slave modes on the same disturbance (`internal_force.csv`: `mode,t,internal_force_n`) | [`simulate_transfer`](melarm_sim::simulate_transfer) |
//!
//! The data functions ([`workspace`], [`workspace_slices`],
//! [`lowest_elbow_cases`], [`joint4_sweep`], [`mode_runs`]) are public so
//! that tests check the numbers, not only that files exist. One module per
//! figure: `fig3` (working space), `fig5` (elbow circles), `fig8` (joint
//! 4's sensor), `fig11` (slave modes and internal force); the drawing is
//! the crate's SVG toolkit.

mod fig11;
mod fig3;
mod fig5;
mod fig8;

use std::fs;
use std::path::PathBuf;

use crate::error::ToolError;
use crate::files::io_err;

pub use fig3::{Workspace, WorkspaceSlice, workspace, workspace_slices, wrist_of};
pub use fig5::{ElbowCase, FIG5_WRISTS, lowest_elbow_cases};
pub use fig8::joint4_sweep;
pub use fig11::{TransferRow, carry_span, mode_runs, transfer_rows};

/// What `melarm figures` does.
#[derive(Debug, Clone, PartialEq)]
pub struct FiguresConfig {
    /// Output folder.
    pub out: PathBuf,
    /// Monte Carlo samples per arm for Fig 3's volume.
    pub workspace_samples: usize,
    /// Grid spacing of Fig 3's regions in the sagittal and front planes,
    /// metres (from 0.002 to 0.2).
    pub workspace_grid: f64,
    /// Seed of every random choice (Fig 3 samples, sensor noise, the
    /// calibration error's direction).
    pub seed: u64,
    /// Torque sensor noise for Fig 8 and the transfers, N m (standard
    /// deviation).
    pub sensor_noise: f64,
    /// Calibration error of the slave's shoulder-offset model for Fig 11 and
    /// the internal-force figure, metres.
    pub calibration_error: f64,
    /// Joint-4 sweep rate for Fig 8, rad/s ("moves slowly").
    pub sweep_rate: f64,
}

impl Default for FiguresConfig {
    /// `figures/`, 20,000 samples, a 0.02 m grid, seed 0, 0.5 N m noise,
    /// 5 mm calibration error, 5 deg/s sweep.
    fn default() -> Self {
        FiguresConfig {
            out: PathBuf::from("figures"),
            workspace_samples: 20_000,
            workspace_grid: 0.02,
            seed: 0,
            sensor_noise: 0.5,
            calibration_error: 0.005,
            sweep_rate: 5f64.to_radians(),
        }
    }
}

/// One figure written: its files and its line of key numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureReport {
    /// Short name, e.g. `"fig3_workspace"`.
    pub name: &'static str,
    /// The files written (SVG first, then CSV).
    pub files: Vec<PathBuf>,
    /// One line of key numbers.
    pub line: String,
}

/// Writes every figure into `cfg.out` and returns one report per figure.
///
/// # Errors
/// [`ToolError::Io`] when a file cannot be written; the errors of the data
/// functions.
pub fn write_figures(cfg: &FiguresConfig) -> Result<Vec<FigureReport>, ToolError> {
    fs::create_dir_all(&cfg.out).map_err(io_err(&cfg.out))?;
    let sep = melarm_sim::Layout::default().shoulder_separation;
    let mut reports = vec![fig3::fig3(cfg, sep)?, fig5::fig5(cfg)?, fig8::fig8(cfg)?];
    reports.extend(fig11::fig11_and_internal(cfg)?);
    Ok(reports)
}
