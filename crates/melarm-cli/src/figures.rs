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
//! | Fig 11 | the slave's correction path and measured force for `secant`, `open-loop` and `admittance` under a calibration error | [`simulate_transfer`] |
//! | internal force | the ground-truth internal force over time for the three slave modes on the same disturbance (`internal_force.csv`: `mode,t,internal_force_n`) | [`simulate_transfer`] |
//!
//! The data functions ([`workspace`], [`workspace_slices`],
//! [`lowest_elbow_cases`], [`joint4_sweep`], [`mode_runs`]) are public so that tests check the numbers, not only that
//! files exist.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use melarm_core::{Arm, Joints, Side, Swivel, Vec3, elbow_circle, fk, ik_wrist, mirror_vector};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::ToolError;
use melarm_sim::Phase;
use melarm_sim::SimError;
use melarm_sim::TransferOutcome;
use melarm_sim::simulate_transfer;
use melarm_sim::{Joint4Sweep, SweepConfig, sim_arm_model};
use melarm_sim::{SlaveMode, TransferConfig};

/// Colours shared by every figure (the 3D viewer uses the same pair).
const RIGHT_COLOUR: RGBColor = RGBColor(0xe4, 0x57, 0x2e);
const LEFT_COLOUR: RGBColor = RGBColor(0x2e, 0x86, 0xde);
const MODE_COLOURS: [RGBColor; 3] = [
    RGBColor(0x2e, 0x86, 0xde),
    RGBColor(0x88, 0x88, 0x88),
    RGBColor(0x3c, 0xb0, 0x43),
];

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

/// A deterministic generator (splitmix64) for the Monte Carlo samples.
struct SplitMix(u64);

impl SplitMix {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Fig 3's data: wrist points reachable within Table 1's limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Workspace {
    /// Reachable wrist points of the right arm in its shoulder frame S, with
    /// the joint angles t1..t4 (lowest feasible elbow) that reach each.
    pub right: Vec<(Vec3, [f64; 4])>,
    /// The same for the left arm in S' (its mirror image).
    pub left: Vec<(Vec3, [f64; 4])>,
    /// Reachable volume of one arm's wrist, m^3 (Monte Carlo estimate).
    pub volume: f64,
    /// Standard error of `volume`, m^3.
    pub volume_error: f64,
    /// Samples drawn per arm.
    pub samples: usize,
}

/// Samples a cube of half-size `l1 + l2` around the right shoulder, keeps
/// the wrist points that joints 1-4 reach within their limits (Fig 3), and
/// mirrors them for the left arm.
pub fn workspace(samples: usize, seed: u64) -> Workspace {
    let mut rng = SplitMix(seed ^ 0x5EED_F163);
    let arm = sim_arm_model(Side::Right);
    let (_, reach) = arm.wrist_reach();
    let mut right = Vec::new();
    for _ in 0..samples {
        let p = Vec3::new(
            (2.0 * rng.unit() - 1.0) * reach,
            (2.0 * rng.unit() - 1.0) * reach,
            (2.0 * rng.unit() - 1.0) * reach,
        );
        if let Ok(sol) = ik_wrist(&arm, &p, Swivel::LOWEST_FEASIBLE) {
            let a = sol.angles;
            right.push((p, [a[0], a[1], a[2], a[3]]));
        }
    }
    // The left arm is the mirror image: the same angles reach the mirrored
    // point (melarm-core's convention; the tests check it with the left arm).
    let left = right.iter().map(|(p, q)| (mirror_vector(p), *q)).collect();
    let cube = (2.0 * reach).powi(3);
    let n = samples.max(1) as f64;
    let frac = right.len() as f64 / n;
    Workspace {
        volume: cube * frac,
        volume_error: cube * (frac * (1.0 - frac) / n).sqrt(),
        right,
        left,
        samples,
    }
}

/// Fig 3's region in one plane: a grid of wrist points (robot frame R),
/// each classified as reachable within Table 1's limits or not.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceSlice {
    /// `"sagittal"`: the plane `x = ` the shoulder's x, grid over `u = y`,
    /// `v = z`; `"front"`: the plane `y = 0` through both shoulders, grid
    /// over `u = x`, `v = z`.
    pub view: &'static str,
    /// Which arm.
    pub side: Side,
    /// The arm's shoulder point in R, metres.
    pub shoulder: Vec3,
    /// Grid values along the plane's horizontal axis (R), metres.
    pub u: Vec<f64>,
    /// Grid values along z (R), metres.
    pub v: Vec<f64>,
    /// Grid spacing, metres.
    pub step: f64,
    /// `reachable[j * u.len() + i]`: whether [`melarm_core::ik_wrist`]
    /// with the lowest feasible elbow reaches the wrist point `(u[i],
    /// v[j])` within the limits of joints 1-4.
    pub reachable: Vec<bool>,
}

impl WorkspaceSlice {
    /// Grid point `(u[i], v[j])` as a point of R, metres.
    pub fn point(&self, i: usize, j: usize) -> Vec3 {
        if self.view == "front" {
            Vec3::new(self.u[i], self.shoulder.y, self.v[j])
        } else {
            Vec3::new(self.shoulder.x, self.u[i], self.v[j])
        }
    }

    /// Whether grid point `(i, j)` is reachable (`false` outside the grid).
    pub fn is_reachable(&self, i: usize, j: usize) -> bool {
        i < self.u.len() && j < self.v.len() && self.reachable[j * self.u.len() + i]
    }

    /// Area of the reachable cells, m^2.
    pub fn area(&self) -> f64 {
        self.reachable.iter().filter(|r| **r).count() as f64 * self.step * self.step
    }

    /// The reachable cells as filled rectangles, one per run of reachable
    /// cells in a row: `[(u0, v0), (u1, v1)]`, opposite corners (cells
    /// extend half a step around their grid points).
    pub fn fill_rects(&self) -> Vec<[(f64, f64); 2]> {
        let h = 0.5 * self.step;
        let mut out = Vec::new();
        for j in 0..self.v.len() {
            let mut i = 0;
            while i < self.u.len() {
                if self.is_reachable(i, j) {
                    let i0 = i;
                    while self.is_reachable(i + 1, j) {
                        i += 1;
                    }
                    out.push([
                        (self.u[i0] - h, self.v[j] - h),
                        (self.u[i] + h, self.v[j] + h),
                    ]);
                }
                i += 1;
            }
        }
        out
    }

    /// The region's outline: the cell edges between a reachable and an
    /// unreachable cell (or the grid's edge), merged into straight runs,
    /// as segments `[(u0, v0), (u1, v1)]`.
    pub fn outline(&self) -> Vec<[(f64, f64); 2]> {
        let h = 0.5 * self.step;
        let (nu, nv) = (self.u.len(), self.v.len());
        // `r(i, j)` with i, j shifted by one so that -1 is outside.
        let r = |i: usize, j: usize| i >= 1 && j >= 1 && self.is_reachable(i - 1, j - 1);
        let mut out = Vec::new();
        // Horizontal edges below row k (between rows k - 1 and k).
        for k in 0..=nv {
            let v = self.v.first().copied().unwrap_or(0.0) + (k as f64 - 0.5) * self.step;
            let edge = |i: usize| r(i + 1, k) != r(i + 1, k + 1);
            let mut i = 0;
            while i < nu {
                if edge(i) {
                    let i0 = i;
                    while i + 1 < nu && edge(i + 1) {
                        i += 1;
                    }
                    out.push([(self.u[i0] - h, v), (self.u[i] + h, v)]);
                }
                i += 1;
            }
        }
        // Vertical edges left of column k.
        for k in 0..=nu {
            let u = self.u.first().copied().unwrap_or(0.0) + (k as f64 - 0.5) * self.step;
            let edge = |j: usize| r(k, j + 1) != r(k + 1, j + 1);
            let mut j = 0;
            while j < nv {
                if edge(j) {
                    let j0 = j;
                    while j + 1 < nv && edge(j + 1) {
                        j += 1;
                    }
                    out.push([(u, self.v[j0] - h), (u, self.v[j] + h)]);
                }
                j += 1;
            }
        }
        out
    }
}

/// Fig 3's regions on a grid of spacing `step`: the right arm's sagittal
/// plane through its shoulder (the left arm's is its mirror image, the same
/// picture) and the front plane `y = 0` for both arms, shoulders
/// `separation` apart. Each grid point is a wrist point solved by
/// [`melarm_core::ik_wrist`] with [`Swivel::LOWEST_FEASIBLE`].
///
/// # Errors
/// [`ToolError::InvalidParameter`] for a step outside [0.002, 0.2] m or a
/// separation that is not finite.
pub fn workspace_slices(step: f64, separation: f64) -> Result<Vec<WorkspaceSlice>, ToolError> {
    if !(step.is_finite() && (0.002..=0.2).contains(&step)) {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name: "workspace_grid",
            value: step,
            reason: "must lie in [0.002, 0.2] m",
        }));
    }
    if !separation.is_finite() {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name: "shoulder_separation",
            value: separation,
            reason: "must be finite",
        }));
    }
    let mut out = Vec::new();
    for (view, side) in [
        ("sagittal", Side::Right),
        ("front", Side::Right),
        ("front", Side::Left),
    ] {
        let arm = sim_arm_model(side);
        let (_, reach) = arm.wrist_reach();
        let shoulder = in_robot_frame(&Vec3::zeros(), side, separation);
        let n = (reach / step).ceil() as i64 + 1;
        let axis = |c: f64| -> Vec<f64> { (-n..=n).map(|k| c + k as f64 * step).collect() };
        let u = axis(if view == "front" {
            shoulder.x
        } else {
            shoulder.y
        });
        let v = axis(shoulder.z);
        let mut s = WorkspaceSlice {
            view,
            side,
            shoulder,
            u,
            v,
            step,
            reachable: Vec::new(),
        };
        let mut reachable = Vec::with_capacity(s.u.len() * s.v.len());
        for j in 0..s.v.len() {
            for i in 0..s.u.len() {
                let p = s.point(i, j) - shoulder;
                reachable.push(ik_wrist(&arm, &p, Swivel::LOWEST_FEASIBLE).is_ok());
            }
        }
        s.reachable = reachable;
        out.push(s);
    }
    Ok(out)
}

/// The colours of Fig 5's targets.
const FIG5_COLOURS: [RGBColor; 5] = [
    RIGHT_COLOUR,
    LEFT_COLOUR,
    RGBColor(0x3c, 0xb0, 0x43),
    RGBColor(0x8e, 0x44, 0xad),
    RGBColor(0xf3, 0x9c, 0x12),
];

/// One wrist target of Fig 5.
#[derive(Debug, Clone, PartialEq)]
pub struct ElbowCase {
    /// The wrist target in S, metres.
    pub wrist: Vec3,
    /// Points of the elbow circle, one per degree.
    pub circle: Vec<Vec3>,
    /// The lowest elbow (swivel 0).
    pub lowest: Vec3,
    /// The joint limit the lowest elbow violates, if any.
    pub violation: Option<melarm_core::Error>,
    /// The lowest feasible elbow and its swivel angle, when the lowest
    /// violates a limit and a feasible swivel exists.
    pub feasible: Option<(Vec3, f64)>,
}

/// Fig 5's wrist targets, in front of and below the right shoulder: the
/// first two keep the lowest elbow within Table 1's limits, the other three
/// make it turn the humerus (t3) past 60 degrees, so the lowest feasible
/// elbow swivels away from it.
pub const FIG5_WRISTS: [[f64; 3]; 5] = [
    [0.0, 0.55, -0.95],
    [0.3, 0.6, -0.85],
    [0.49, 0.12, -1.03],
    [-0.27, 0.13, -1.02],
    [0.63, 0.26, -0.8],
];

/// Fig 5's data for the given wrist targets (right arm).
///
/// # Errors
/// [`ToolError::Core`] for a target the arm cannot reach at all.
pub fn lowest_elbow_cases(wrists: &[[f64; 3]]) -> Result<Vec<ElbowCase>, ToolError> {
    let arm = sim_arm_model(Side::Right);
    wrists
        .iter()
        .map(|w| {
            let wrist = Vec3::from(*w);
            let c = elbow_circle(&arm, &wrist)?;
            let circle = (0..360).map(|d| c.point((d as f64).to_radians())).collect();
            let lowest = c.point(0.0);
            let violation = ik_wrist(&arm, &wrist, Swivel::Lowest).err();
            let feasible = match violation {
                Some(_) => ik_wrist(&arm, &wrist, Swivel::LOWEST_FEASIBLE)
                    .ok()
                    .map(|s| (s.elbow, s.swivel)),
                None => None,
            };
            Ok(ElbowCase {
                wrist,
                circle,
                lowest,
                violation,
                feasible,
            })
        })
        .collect()
}

/// Runs Fig 8's experiment ([`melarm_sim::joint4_sweep`]) with the
/// figures' seed, sensor noise and sweep rate.
///
/// # Errors
/// Those of [`melarm_sim::joint4_sweep`].
pub fn joint4_sweep(cfg: &FiguresConfig) -> Result<Joint4Sweep, ToolError> {
    Ok(melarm_sim::joint4_sweep(&SweepConfig {
        seed: cfg.seed,
        sensor_noise: cfg.sensor_noise,
        rate: cfg.sweep_rate,
    })?)
}

/// The three slave modes on the same disturbance (Fig 11 and the
/// internal-force figure).
///
/// # Errors
/// Those of [`simulate_transfer`].
pub fn mode_runs(cfg: &FiguresConfig) -> Result<Vec<(SlaveMode, TransferOutcome)>, ToolError> {
    [
        SlaveMode::Secant,
        SlaveMode::OpenLoop,
        SlaveMode::Admittance,
    ]
    .into_iter()
    .map(|mode| {
        let mut tc = TransferConfig {
            seed: cfg.seed,
            calibration_error: cfg.calibration_error,
            ..TransferConfig::default()
        };
        tc.slave.mode = mode;
        tc.sensors.torque_noise = cfg.sensor_noise;
        Ok((mode, simulate_transfer(&tc)?))
    })
    .collect()
}

/// One logged control tick of the transfer phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferRow {
    /// Time, seconds.
    pub t: f64,
    /// The slave's estimated force at its hand (expected load subtracted),
    /// newtons.
    pub force: Vec3,
    /// The slave's accumulated path correction, metres.
    pub correction: Vec3,
    /// The ground-truth internal force `(f_r - f_l) / 2`, newtons.
    pub internal: Vec3,
}

/// The transfer-phase rows of a run's log.
pub fn transfer_rows(out: &TransferOutcome) -> Vec<TransferRow> {
    let log = &out.log;
    let col = |n: &str| log.column(n).unwrap_or(&[]);
    let (t, phase) = (col("t"), col("phase"));
    let v = |p: &str, i: usize| {
        let (x, y, z) = (
            col(&format!("{p}_x")),
            col(&format!("{p}_y")),
            col(&format!("{p}_z")),
        );
        Vec3::new(
            x.get(i).copied().unwrap_or(0.0),
            y.get(i).copied().unwrap_or(0.0),
            z.get(i).copied().unwrap_or(0.0),
        )
    };
    (0..log.rows())
        .filter(|&i| phase.get(i).copied() == Some(Phase::Transfer as u8 as f64))
        .map(|i| TransferRow {
            t: t[i],
            force: v("force_est", i),
            correction: v("correction", i),
            internal: v("internal", i),
        })
        .collect()
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ToolError + '_ {
    move |source| ToolError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> ToolError {
    ToolError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}

pub(crate) fn write_csv(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = String>,
) -> Result<(), ToolError> {
    let mut f = std::io::BufWriter::new(fs::File::create(path).map_err(io_err(path))?);
    writeln!(f, "{header}").map_err(io_err(path))?;
    for r in rows {
        writeln!(f, "{r}").map_err(io_err(path))?;
    }
    f.flush().map_err(io_err(path))
}

fn bounds(vals: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad)..(hi + pad)
}

pub(crate) type Panel<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mark {
    /// A polyline through the points.
    Line,
    /// A small dot at each point.
    Dot,
    /// Each consecutive pair of points is a separate segment.
    Segments,
    /// Each consecutive pair of points is the opposite corners of a pale
    /// filled rectangle.
    Fill,
    /// A cross at each point.
    Cross,
    /// A square at each point.
    Square,
    /// A triangle at each point.
    Triangle,
    /// A ring at each point.
    Ring,
}

/// One plotted series: label (empty: not in the legend), colour, points,
/// and how they are drawn.
type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>, Mark);

/// The pale fill of [`Mark::Fill`].
const FILL_ALPHA: f64 = 0.3;

/// Draws one legend swatch of `mark` centred at pixel `(x, y)` of `area`.
fn draw_swatch(
    area: &Panel<'_>,
    mark: Mark,
    c: RGBColor,
    (x, y): (i32, i32),
) -> Result<(), Box<dyn std::error::Error>> {
    match mark {
        Mark::Line | Mark::Segments => {
            area.draw(&PathElement::new(
                vec![(x - 8, y), (x + 8, y)],
                c.stroke_width(2),
            ))?;
        }
        Mark::Dot => area.draw(&Circle::new((x, y), 3, c.filled()))?,
        Mark::Fill => {
            area.draw(&Rectangle::new(
                [(x - 8, y - 6), (x + 8, y + 6)],
                c.mix(FILL_ALPHA).filled(),
            ))?;
            area.draw(&Rectangle::new(
                [(x - 8, y - 6), (x + 8, y + 6)],
                c.stroke_width(1),
            ))?;
        }
        Mark::Cross => area.draw(&Cross::new((x, y), 5, c.stroke_width(2)))?,
        Mark::Square => area.draw(&Rectangle::new(
            [(x - 4, y - 4), (x + 4, y + 4)],
            c.filled(),
        ))?,
        Mark::Triangle => area.draw(&TriangleMarker::new((x, y), 6, c.filled()))?,
        Mark::Ring => area.draw(&Circle::new((x, y), 6, c.stroke_width(2)))?,
    }
    Ok(())
}

/// A legend drawn by hand in `area`: one swatch and one line of text per
/// entry, from pixel `(x, y)` down.
fn draw_legend(
    area: &Panel<'_>,
    (x, y): (i32, i32),
    entries: &[(Mark, RGBColor, String)],
) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let font = ("sans-serif", 12)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, (mark, c, text)) in entries.iter().enumerate() {
        let yk = y + 20 * k as i32;
        draw_swatch(area, *mark, *c, (x + 8, yk))?;
        area.draw(&Text::new(text.as_str(), (x + 24, yk), font.clone()))?;
    }
    Ok(())
}

/// An axis label: the value to six decimals at most, never `-0`.
pub(crate) fn tick(v: &f64) -> String {
    // `+ 0.0` turns -0.0 into 0.0.
    format!("{}", (v * 1e6).round() / 1e6 + 0.0)
}

/// One panel with labelled axes: `series` are (label, colour, points,
/// mark); `equal` gives both axes the same scale; the legend of the
/// labelled series goes to `legend_at`.
fn panel(
    area: &Panel<'_>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series<'_>],
    equal: bool,
    legend_at: SeriesLabelPosition,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut xr = bounds(series.iter().flat_map(|s| s.2.iter().map(|p| p.0)));
    let mut yr = bounds(series.iter().flat_map(|s| s.2.iter().map(|p| p.1)));
    if equal {
        // Same scale on both axes for the geometric views.
        let (w, h) = area.dim_in_pixel();
        let sx = (xr.end - xr.start) / f64::from(w.max(1));
        let sy = (yr.end - yr.start) / f64::from(h.max(1));
        let s = sx.max(sy);
        let (cx, cy) = (0.5 * (xr.start + xr.end), 0.5 * (yr.start + yr.end));
        xr = (cx - 0.5 * s * f64::from(w))..(cx + 0.5 * s * f64::from(w));
        yr = (cy - 0.5 * s * f64::from(h))..(cy + 0.5 * s * f64::from(h));
    }
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (label, colour, pts, mark) in series {
        let (c, mark) = (*colour, *mark);
        let pairs = || pts.chunks_exact(2).map(|p| (p[0], p[1]));
        let anno =
            match mark {
                Mark::Line => {
                    chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?
                }
                Mark::Dot => chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 2, c.mix(0.6).filled())))?,
                Mark::Segments => chart.draw_series(
                    pairs().map(|(a, b)| PathElement::new(vec![a, b], c.stroke_width(1))),
                )?,
                Mark::Fill => chart.draw_series(
                    pairs().map(|(a, b)| Rectangle::new([a, b], c.mix(FILL_ALPHA).filled())),
                )?,
                Mark::Cross => {
                    chart.draw_series(pts.iter().map(|p| Cross::new(*p, 5, c.stroke_width(2))))?
                }
                Mark::Square => chart.draw_series(pts.iter().map(|p| {
                    EmptyElement::at(*p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())
                }))?,
                Mark::Triangle => {
                    chart.draw_series(pts.iter().map(|p| TriangleMarker::new(*p, 6, c.filled())))?
                }
                Mark::Ring => {
                    chart.draw_series(pts.iter().map(|p| Circle::new(*p, 6, c.stroke_width(2))))?
                }
            };
        if !label.is_empty() {
            anno.label(*label).legend(move |(x, y)| match mark {
                Mark::Line | Mark::Segments => {
                    PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)).into_dyn()
                }
                Mark::Fill => Rectangle::new(
                    [(x, y - 5), (x + 16, y + 5)],
                    c.mix(FILL_ALPHA + 0.2).filled(),
                )
                .into_dyn(),
                Mark::Cross => Cross::new((x + 8, y), 5, c.stroke_width(2)).into_dyn(),
                Mark::Square => {
                    Rectangle::new([(x + 4, y - 4), (x + 12, y + 4)], c.filled()).into_dyn()
                }
                Mark::Triangle => TriangleMarker::new((x + 8, y), 6, c.filled()).into_dyn(),
                Mark::Dot => Circle::new((x + 8, y), 3, c.filled()).into_dyn(),
                Mark::Ring => Circle::new((x + 8, y), 5, c.stroke_width(2)).into_dyn(),
            });
        }
    }
    if series.iter().any(|s| !s.0.is_empty()) {
        chart
            .configure_series_labels()
            .position(legend_at)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    Ok(())
}

pub(crate) fn svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Panel<'_>) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), ToolError> {
    {
        let root = SVGBackend::new(path, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        draw(&root).map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    Ok(())
}

/// Right-arm points in the robot frame R (origin midway between the
/// shoulders): S sits at `+s/2` on x, S' at `-s/2`.
fn in_robot_frame(p: &Vec3, side: Side, separation: f64) -> Vec3 {
    let half = 0.5 * separation;
    match side {
        Side::Right => p + Vec3::new(half, 0.0, 0.0),
        Side::Left => p - Vec3::new(half, 0.0, 0.0),
    }
}

fn fig3(cfg: &FiguresConfig, sep: f64) -> Result<FigureReport, ToolError> {
    let ws = workspace(cfg.workspace_samples, cfg.seed);
    let csv = cfg.out.join("fig3_workspace.csv");
    let rows = ws
        .right
        .iter()
        .map(|p| (Side::Right, p))
        .chain(ws.left.iter().map(|p| (Side::Left, p)))
        .map(|(side, (p, q))| {
            let r = in_robot_frame(p, side, sep);
            let name = if side == Side::Right { "right" } else { "left" };
            format!(
                "{name},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.9}",
                r.x, r.y, r.z, q[0], q[1], q[2], q[3]
            )
        });
    write_csv(&csv, "arm,x,y,z,t1,t2,t3,t4", rows)?;
    let slices = workspace_slices(cfg.workspace_grid, sep)?;
    let grid_csv = cfg.out.join("fig3_workspace_grid.csv");
    write_csv(
        &grid_csv,
        "view,arm,x,y,z,reachable",
        slices.iter().flat_map(|s| {
            let arm = if s.side == Side::Right {
                "right"
            } else {
                "left"
            };
            (0..s.v.len()).flat_map(move |j| {
                (0..s.u.len()).map(move |i| {
                    let p = s.point(i, j);
                    format!(
                        "{},{arm},{:.4},{:.4},{:.4},{}",
                        s.view,
                        p.x,
                        p.y,
                        p.z,
                        u8::from(s.is_reachable(i, j))
                    )
                })
            })
        }),
    )?;
    let path = cfg.out.join("fig3_workspace.svg");
    let table_top = melarm_sim::Layout::default().table_top;
    let region = |s: &WorkspaceSlice, colour: RGBColor, label: &'static str| {
        let fill: Vec<(f64, f64)> = s.fill_rects().into_iter().flatten().collect();
        let outline: Vec<(f64, f64)> = s.outline().into_iter().flatten().collect();
        [
            (label, colour, fill, Mark::Fill),
            ("", colour, outline, Mark::Segments),
        ]
    };
    let find = |view: &str, side: Side| slices.iter().find(|s| s.view == view && s.side == side);
    svg(&path, (1200, 600), |root| {
        let (a, b) = root.split_horizontally(600);
        let mut sag: Vec<Series<'_>> = Vec::new();
        if let Some(s) = find("sagittal", Side::Right) {
            sag.extend(region(
                s,
                RIGHT_COLOUR,
                "wrist reachable within Table 1's limits (left arm alike at x = -0.40)",
            ));
        }
        sag.push((
            "table top",
            RGBColor(0x70, 0x70, 0x70),
            vec![(0.15, table_top), (1.0, table_top)],
            Mark::Line,
        ));
        sag.push(("right shoulder", BLACK, vec![(0.0, 0.0)], Mark::Ring));
        panel(
            &a,
            &format!(
                "Fig 3 (a) sagittal plane x = {:+.2} m, robot frame R",
                0.5 * sep
            ),
            "y forward, R (m)",
            "z up, R (m)",
            &sag,
            true,
            SeriesLabelPosition::UpperLeft,
        )?;
        let mut front: Vec<Series<'_>> = Vec::new();
        if let Some(s) = find("front", Side::Right) {
            front.extend(region(s, RIGHT_COLOUR, "right arm: wrist reachable"));
        }
        if let Some(s) = find("front", Side::Left) {
            front.extend(region(s, LEFT_COLOUR, "left arm: wrist reachable"));
        }
        front.push((
            "table top",
            RGBColor(0x70, 0x70, 0x70),
            vec![(-0.6, table_top), (0.6, table_top)],
            Mark::Line,
        ));
        front.push((
            "shoulders",
            BLACK,
            vec![(0.5 * sep, 0.0), (-0.5 * sep, 0.0)],
            Mark::Ring,
        ));
        panel(
            &b,
            "Fig 3 (b) front plane y = 0 (through the shoulders), R",
            "x right, R (m)",
            "z up, R (m)",
            &front,
            true,
            SeriesLabelPosition::UpperLeft,
        )
    })?;
    let area = |view: &str| find(view, Side::Right).map_or(0.0, WorkspaceSlice::area);
    Ok(FigureReport {
        name: "fig3_workspace",
        files: vec![path, csv, grid_csv],
        line: format!(
            "Fig 3  working space: reachable wrist volume {:.4} +/- {:.4} m^3 per arm \
             ({} of {} samples within Table 1's limits); reachable area {:.3} m^2 in the \
             sagittal plane, {:.3} m^2 in the front plane (grid {} m)",
            ws.volume,
            ws.volume_error,
            ws.right.len(),
            ws.samples,
            area("sagittal"),
            area("front"),
            cfg.workspace_grid
        ),
    })
}

/// A sentence on a case's lowest elbow: within the limits, or which limit
/// it breaks and where the lowest feasible elbow is.
fn elbow_case_text(c: &ElbowCase) -> String {
    match (&c.violation, &c.feasible) {
        (None, _) => "lowest elbow within the limits".to_string(),
        (Some(melarm_core::Error::JointLimit { joint, value, .. }), f) => format!(
            "lowest elbow breaks joint {joint}'s limit (t{joint} = {:.0} deg); {}",
            value.to_degrees(),
            match f {
                Some((_, phi)) => format!("lowest feasible at swivel {:.1} deg", phi.to_degrees()),
                None => "no feasible elbow".to_string(),
            }
        ),
        (Some(e), _) => format!("lowest elbow refused: {e}"),
    }
}

fn fig5(cfg: &FiguresConfig) -> Result<FigureReport, ToolError> {
    let cases = lowest_elbow_cases(&FIG5_WRISTS)?;
    let csv = cfg.out.join("fig5_lowest_elbow.csv");
    let mut rows = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let p = |kind: &str, v: &Vec3, extra: f64| {
            format!("{k},{kind},{:.6},{:.6},{:.6},{extra:.9}", v.x, v.y, v.z)
        };
        rows.push(p("wrist", &c.wrist, 0.0));
        rows.push(p("lowest", &c.lowest, 0.0));
        if let Some((e, phi)) = &c.feasible {
            rows.push(p("lowest_feasible", e, *phi));
        }
        for v in &c.circle {
            rows.push(p("circle", v, 0.0));
        }
    }
    write_csv(&csv, "target,kind,x,y,z,swivel", rows.into_iter())?;
    let path = cfg.out.join("fig5_lowest_elbow.svg");
    svg(&path, (1100, 740), |root| {
        let (top, legend) = root.split_vertically(540);
        let (a, b) = top.split_horizontally(550);
        for (area, view, xl) in [
            (&a, 0usize, "y forward, S (m)"),
            (&b, 1usize, "x right, S (m)"),
        ] {
            let proj = |v: &Vec3| if view == 0 { (v.y, v.z) } else { (v.x, v.z) };
            let mut series = Vec::new();
            for (k, c) in cases.iter().enumerate() {
                let col = FIG5_COLOURS[k % FIG5_COLOURS.len()];
                let mut circ: Vec<(f64, f64)> = c.circle.iter().map(proj).collect();
                circ.push(proj(&c.circle[0]));
                series.push(("", col, circ, Mark::Line));
                let arm = |e: &Vec3| vec![(0.0, 0.0), proj(e), proj(&c.wrist)];
                series.push(("", col, arm(&c.lowest), Mark::Line));
                if let Some((e, _)) = &c.feasible {
                    series.push(("", BLACK, arm(e), Mark::Line));
                    series.push(("", BLACK, vec![proj(e)], Mark::Square));
                }
                series.push(("", col, vec![proj(&c.lowest)], Mark::Square));
                if c.violation.is_some() {
                    series.push(("", BLACK, vec![proj(&c.lowest)], Mark::Cross));
                }
                series.push(("", col, vec![proj(&c.wrist)], Mark::Triangle));
            }
            series.push(("", BLACK, vec![(0.0, 0.0)], Mark::Ring));
            let title = if view == 0 {
                "Fig 5 (a) side view (y-z), right shoulder frame S"
            } else {
                "Fig 5 (b) front view (x-z), right shoulder frame S"
            };
            panel(
                area,
                title,
                xl,
                "z up, S (m)",
                &series,
                true,
                SeriesLabelPosition::UpperRight,
            )?;
        }
        let targets: Vec<(Mark, RGBColor, String)> = cases
            .iter()
            .enumerate()
            .map(|(k, c)| {
                (
                    Mark::Line,
                    FIG5_COLOURS[k % FIG5_COLOURS.len()],
                    format!(
                        "target {}: wrist ({:.2}, {:.2}, {:.2}) m, {}",
                        k + 1,
                        c.wrist.x,
                        c.wrist.y,
                        c.wrist.z,
                        elbow_case_text(c)
                    ),
                )
            })
            .collect();
        draw_legend(&legend, (16, 16), &targets)?;
        let grey = RGBColor(0x60, 0x60, 0x60);
        let marks = [
            (Mark::Ring, BLACK, "shoulder (origin of S)".to_string()),
            (
                Mark::Triangle,
                grey,
                "wrist target (its target's colour)".to_string(),
            ),
            (
                Mark::Line,
                grey,
                "elbow circle and lowest-elbow arm (colour)".to_string(),
            ),
            (
                Mark::Square,
                grey,
                "lowest elbow, Eq 7 (its target's colour)".to_string(),
            ),
            (
                Mark::Cross,
                BLACK,
                "lowest elbow breaks a Table 1 limit".to_string(),
            ),
            (
                Mark::Square,
                BLACK,
                "lowest feasible elbow and its arm (black)".to_string(),
            ),
        ];
        draw_legend(&legend, (16, 130), &marks[..3])?;
        draw_legend(&legend, (480, 130), &marks[3..])
    })?;
    let violated = cases.iter().filter(|c| c.violation.is_some()).count();
    let swivels: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            c.feasible
                .map(|(_, phi)| format!("{:.1} deg", phi.to_degrees()))
        })
        .collect();
    Ok(FigureReport {
        name: "fig5_lowest_elbow",
        files: vec![path, csv],
        line: format!(
            "Fig 5  lowest elbow: {} wrist targets, {} violate a joint limit at the lowest \
             elbow; lowest feasible swivels {}",
            cases.len(),
            violated,
            if swivels.is_empty() {
                "none".to_string()
            } else {
                swivels.join(", ")
            }
        ),
    })
}

fn fig8(cfg: &FiguresConfig) -> Result<FigureReport, ToolError> {
    let s = joint4_sweep(cfg)?;
    let csv = cfg.out.join("fig8_joint4_sensor.csv");
    write_csv(
        &csv,
        "t,t4,theory,measured",
        (0..s.t.len()).map(|i| {
            format!(
                "{:.4},{:.9},{:.6},{:.6}",
                s.t[i], s.t4[i], s.theory[i], s.measured[i]
            )
        }),
    )?;
    let path = cfg.out.join("fig8_joint4_sensor.svg");
    let th: Vec<(f64, f64)> =
        s.t4.iter()
            .map(|a| a.to_degrees())
            .zip(s.theory.iter().copied())
            .collect();
    let me: Vec<(f64, f64)> =
        s.t4.iter()
            .map(|a| a.to_degrees())
            .zip(s.measured.iter().copied())
            .collect();
    svg(&path, (800, 520), |root| {
        panel(
            root,
            "Fig 8 joint 4: Eq 15 against the torsion-bar reading",
            "t4 (deg)",
            "torque on joint 4 (N m)",
            &[
                ("sensor (simulated, noise on)", LEFT_COLOUR, me, Mark::Dot),
                ("theory, Eq 15", RIGHT_COLOUR, th, Mark::Line),
            ],
            false,
            SeriesLabelPosition::UpperRight,
        )
    })?;
    let rms = s.rms_difference();
    let range = s.theory_range();
    Ok(FigureReport {
        name: "fig8_joint4_sensor",
        files: vec![path, csv],
        line: format!(
            "Fig 8  theory vs sensor: RMS difference {rms:.3} N m over a {range:.1} N m range \
             ({:.2}%), noise {} N m",
            100.0 * rms / range.max(1e-12),
            cfg.sensor_noise
        ),
    })
}

fn mode_name(m: SlaveMode) -> &'static str {
    m.name()
}

fn fig11_and_internal(cfg: &FiguresConfig) -> Result<Vec<FigureReport>, ToolError> {
    let runs = mode_runs(cfg)?;
    let rows: Vec<(SlaveMode, Vec<TransferRow>)> =
        runs.iter().map(|(m, o)| (*m, transfer_rows(o))).collect();
    let csv = cfg.out.join("fig11_correction.csv");
    write_csv(
        &csv,
        "mode,t,force_x,force_y,force_z,correction_x,correction_y,correction_z,\
         internal_x,internal_y,internal_z",
        rows.iter().flat_map(|(m, r)| {
            r.iter().map(move |row| {
                let (t, f, d, i) = (row.t, row.force, row.correction, row.internal);
                format!(
                    "{},{t:.4},{:.4},{:.4},{:.4},{:.6e},{:.6e},{:.6e},{:.4},{:.4},{:.4}",
                    mode_name(*m),
                    f.x,
                    f.y,
                    f.z,
                    d.x,
                    d.y,
                    d.z,
                    i.x,
                    i.y,
                    i.z
                )
            })
        }),
    )?;
    let path = cfg.out.join("fig11_correction.svg");
    svg(&path, (1100, 520), |root| {
        let (a, b) = root.split_horizontally(550);
        let force: Vec<Series<'_>> = rows
            .iter()
            .enumerate()
            .map(|(k, (m, r))| {
                (
                    mode_name(*m),
                    MODE_COLOURS[k],
                    r.iter().map(|x| (x.t, x.force.norm())).collect(),
                    Mark::Line,
                )
            })
            .collect();
        panel(
            &a,
            "Fig 11 measured force at the slave hand",
            "t (s)",
            "|F| estimated (N)",
            &force,
            false,
            SeriesLabelPosition::UpperRight,
        )?;
        // The log's correction is the slave's accumulated correction: its
        // aiming point's offset from the nominal (Eq 26) path.
        let path_series: Vec<Series<'_>> = rows
            .iter()
            .enumerate()
            .map(|(k, (m, r))| {
                let pts = r.iter().map(|x| (x.t, 1000.0 * x.correction.x)).collect();
                (mode_name(*m), MODE_COLOURS[k], pts, Mark::Line)
            })
            .collect();
        panel(
            &b,
            "Fig 11 correction path: slave aim minus nominal, along x",
            "t (s)",
            "accumulated correction x (mm)",
            &path_series,
            false,
            SeriesLabelPosition::UpperRight,
        )
    })?;
    let rms: Vec<String> = runs
        .iter()
        .map(|(m, o)| format!("{} {:.1} N", mode_name(*m), o.summary.internal_force_rms_n))
        .collect();
    let quarters = |r: &[TransferRow]| -> (f64, f64) {
        let n = r.len().max(4) / 4;
        let mean = |s: &[TransferRow]| {
            s.iter().map(|x| x.force.norm()).sum::<f64>() / s.len().max(1) as f64
        };
        (
            mean(&r[..n.min(r.len())]),
            mean(&r[r.len().saturating_sub(n)..]),
        )
    };
    let (f0, f1) = quarters(&rows[0].1);
    let final_x = rows[0].1.last().map_or(0.0, |r| r.correction.x);
    let fig11 = FigureReport {
        name: "fig11_correction",
        files: vec![path, csv],
        line: format!(
            "Fig 11 correction path: secant |F| first quarter {f0:.1} N, last quarter {f1:.1} N, \
             final correction x {:.2} mm ({} mm calibration error, {} N m noise)",
            1000.0 * final_x,
            1000.0 * cfg.calibration_error,
            cfg.sensor_noise
        ),
    };
    let ipath = cfg.out.join("internal_force.svg");
    // The magnitude plotted and written: |(f_r - f_l) / 2|, ground truth.
    svg(&ipath, (800, 520), |root| {
        let s: Vec<Series<'_>> = rows
            .iter()
            .enumerate()
            .map(|(k, (m, r))| {
                (
                    mode_name(*m),
                    MODE_COLOURS[k],
                    r.iter().map(|x| (x.t, x.internal.norm())).collect(),
                    Mark::Line,
                )
            })
            .collect();
        panel(
            root,
            "Internal force (f_r - f_l)/2, ground truth",
            "t (s)",
            "|internal force| (N)",
            &s,
            false,
            SeriesLabelPosition::UpperRight,
        )
    })?;
    let icsv = cfg.out.join("internal_force.csv");
    write_csv(
        &icsv,
        "mode,t,internal_force_n",
        rows.iter().flat_map(|(m, r)| {
            r.iter().map(move |row| {
                format!("{},{:.4},{:.4}", mode_name(*m), row.t, row.internal.norm())
            })
        }),
    )?;
    let internal = FigureReport {
        name: "internal_force",
        files: vec![ipath, icsv],
        line: format!("Internal force RMS over the transfer: {}", rms.join(", ")),
    };
    Ok(vec![fig11, internal])
}

/// Writes every figure into `cfg.out` and returns one report per figure.
///
/// # Errors
/// [`ToolError::Io`] when a file cannot be written; the errors of the data
/// functions.
pub fn write_figures(cfg: &FiguresConfig) -> Result<Vec<FigureReport>, ToolError> {
    fs::create_dir_all(&cfg.out).map_err(io_err(&cfg.out))?;
    let sep = melarm_sim::Layout::default().shoulder_separation;
    let mut reports = vec![fig3(cfg, sep)?, fig5(cfg)?, fig8(cfg)?];
    reports.extend(fig11_and_internal(cfg)?);
    Ok(reports)
}

/// FK of a Fig 3 sample's angles (t5..t7 = 0): its wrist point.
///
/// # Errors
/// [`ToolError::Core`] for non-finite angles.
pub fn wrist_of(side: Side, q: &[f64; 4]) -> Result<Vec3, ToolError> {
    let arm: Arm = sim_arm_model(side);
    let j = Joints::from([q[0], q[1], q[2], q[3], 0.0, 0.0, 0.0]);
    Ok(fk(&arm, &j)?.wrist)
}
