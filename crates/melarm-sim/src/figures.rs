//! `melarm figures`: the paper's figures recomputed by this code.
//!
//! Each figure is written as an SVG (text as SVG text, so no system fonts are
//! needed) beside the CSV data behind it, and summed up in one line of key
//! numbers:
//!
//! | figure | what | data |
//! |---|---|---|
//! | Fig 3 | the wrist's reachable region under Table 1's limits, sagittal and front views, both arms | Monte Carlo over a cube around each shoulder, [`melarm_core::ik_wrist`] with the lowest feasible elbow |
//! | Fig 5 | elbow circles of a few wrist targets, the lowest elbow (Eq 7) and, where it violates a limit, the lowest feasible elbow | [`melarm_core::elbow_circle`], [`melarm_core::Swivel`] |
//! | Fig 8 | Eq 15's theoretical torque against the simulated torsion-bar reading while t4 sweeps slowly from the straight-down posture through its range | the simulated world, sensor noise on |
//! | Fig 11 | the slave's correction path and measured force for `secant`, `open-loop` and `admittance` under a calibration error | [`simulate_transfer`] |
//! | internal force | the ground-truth internal force over time for the three slave modes on the same disturbance | [`simulate_transfer`] |
//!
//! The data functions ([`workspace`], [`lowest_elbow_cases`], [`joint4_sweep`],
//! [`mode_runs`]) are public so that tests check the numbers, not only that
//! files exist.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use melarm_core::{
    Arm, Joints, Side, Swivel, Vec3, elbow_circle, fk, gravity_torques, ik_wrist, mirror_vector,
};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::config::{SlaveMode, TransferConfig};
use crate::error::SimError;
use crate::phase::Phase;
use crate::summary::TransferOutcome;
use crate::transfer::simulate_transfer;
use crate::world::{World, sim_arm_model};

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
    /// Monte Carlo samples per arm for Fig 3.
    pub workspace_samples: usize,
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
    /// `figures/`, 20,000 samples, seed 0, 0.5 N m noise, 5 mm calibration
    /// error, 5 deg/s sweep.
    fn default() -> Self {
        FiguresConfig {
            out: PathBuf::from("figures"),
            workspace_samples: 20_000,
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
/// [`SimError::Core`] for a target the arm cannot reach at all.
pub fn lowest_elbow_cases(wrists: &[[f64; 3]]) -> Result<Vec<ElbowCase>, SimError> {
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

/// Fig 8's data: joint 4 sweeping slowly, theory against the sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint4Sweep {
    /// Sample times, seconds.
    pub t: Vec<f64>,
    /// Measured t4, radians.
    pub t4: Vec<f64>,
    /// Eq 15's torque at the measured posture, N m (paper sign).
    pub theory: Vec<f64>,
    /// The simulated torsion-bar reading of joint 4, N m (noise on).
    pub measured: Vec<f64>,
}

impl Joint4Sweep {
    /// RMS of `measured - theory`, N m.
    pub fn rms_difference(&self) -> f64 {
        let n = self.theory.len().max(1) as f64;
        (self
            .theory
            .iter()
            .zip(&self.measured)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            / n)
            .sqrt()
    }
    /// Range (max - min) of the theoretical torque, N m.
    pub fn theory_range(&self) -> f64 {
        let (lo, hi) = self
            .theory
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        hi - lo
    }
}

/// Runs the Fig 8 experiment in the simulator: the right arm hangs straight
/// down, then joint 4 moves at `rate` from 0 to its upper limit, down to its
/// lower limit and back to 0; every 0.05 s the joint-4 reading (with the
/// configured noise) is compared with Eq 15 at the measured posture.
///
/// # Errors
/// Those of building the world ([`SimError::InvalidParameter`], [`SimError::Core`]).
pub fn joint4_sweep(cfg: &FiguresConfig) -> Result<Joint4Sweep, SimError> {
    let mut tc = TransferConfig {
        seed: cfg.seed,
        ..TransferConfig::default()
    };
    tc.sensors.torque_noise = cfg.sensor_noise;
    let mut world = World::new(&tc)?;
    let model = sim_arm_model(Side::Right);
    let (lo, hi) = model
        .limits()
        .map_or((-1.0, 1.0), |l| (l.lower[3], l.upper[3]));
    let dt = tc.physics.dt;
    let rate = cfg.sweep_rate.abs().max(1e-3);
    // Triangle wave 0 -> hi -> lo -> 0, after one second at rest.
    let legs = [hi, hi - lo, -lo];
    let total = 1.0 + legs.iter().sum::<f64>() / rate;
    let target_at = |t: f64| -> f64 {
        let s = ((t - 1.0).max(0.0)) * rate;
        if s < legs[0] {
            s
        } else if s < legs[0] + legs[1] {
            hi - (s - legs[0])
        } else {
            (lo + (s - legs[0] - legs[1])).min(0.0)
        }
    };
    let steps = (total / dt).ceil() as usize;
    let every = ((0.05 / dt).round() as usize).max(1);
    let mut out = Joint4Sweep {
        t: Vec::new(),
        t4: Vec::new(),
        theory: Vec::new(),
        measured: Vec::new(),
    };
    for k in 0..steps {
        let t = k as f64 * dt;
        let mut q = Joints::zeros();
        q[3] = target_at(t);
        world.set_target(Side::Right, &q);
        world.set_target(Side::Left, &Joints::zeros());
        world.step();
        if k % every == 0 && t >= 0.5 {
            let qm = world.joint_angles(Side::Right);
            let reading = world.read_torques(Side::Right);
            out.t.push(t);
            out.t4.push(qm[3]);
            out.theory.push(gravity_torques(&model, &qm)?[3]);
            out.measured.push(reading[3]);
        }
    }
    Ok(out)
}

/// The three slave modes on the same disturbance (Fig 11 and the
/// internal-force figure).
///
/// # Errors
/// Those of [`simulate_transfer`].
pub fn mode_runs(cfg: &FiguresConfig) -> Result<Vec<(SlaveMode, TransferOutcome)>, SimError> {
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

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}

fn write_csv(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = String>,
) -> Result<(), SimError> {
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

type Panel<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// One plotted series: label, colour, points, and whether it is drawn as a
/// line (otherwise as dots).
type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>, bool);

/// One scatter/line panel with labelled axes: `series` are (label, colour,
/// points, as line?).
fn panel(
    area: &Panel<'_>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series<'_>],
    equal: bool,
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
        .caption(title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (label, colour, pts, line) in series {
        let c = *colour;
        if *line {
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?
                .label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c));
        } else {
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 2, c.mix(0.6).filled())))?
                .label(*label)
                .legend(move |(x, y)| Circle::new((x + 8, y), 3, c.filled()));
        }
    }
    if series.iter().any(|s| !s.0.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    Ok(())
}

fn svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Panel<'_>) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), SimError> {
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

fn fig3(cfg: &FiguresConfig, sep: f64) -> Result<FigureReport, SimError> {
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
    let path = cfg.out.join("fig3_workspace.svg");
    let pick = |side: Side, f: fn(&Vec3) -> (f64, f64)| -> Vec<(f64, f64)> {
        let v = if side == Side::Right {
            &ws.right
        } else {
            &ws.left
        };
        v.iter()
            .map(|(p, _)| f(&in_robot_frame(p, side, sep)))
            .collect()
    };
    svg(&path, (1100, 520), |root| {
        let (a, b) = root.split_horizontally(550);
        panel(
            &a,
            "Fig 3 (a) sagittal plane: wrist reach (both arms alike)",
            "y forward (m)",
            "z up (m)",
            &[(
                "either arm",
                RIGHT_COLOUR,
                pick(Side::Right, |p| (p.y, p.z)),
                false,
            )],
            true,
        )?;
        panel(
            &b,
            "Fig 3 (b) front view: wrist reach",
            "x right (m)",
            "z up (m)",
            &[
                (
                    "right arm",
                    RIGHT_COLOUR,
                    pick(Side::Right, |p| (p.x, p.z)),
                    false,
                ),
                (
                    "left arm",
                    LEFT_COLOUR,
                    pick(Side::Left, |p| (p.x, p.z)),
                    false,
                ),
            ],
            true,
        )
    })?;
    Ok(FigureReport {
        name: "fig3_workspace",
        files: vec![path, csv],
        line: format!(
            "Fig 3  working space: reachable wrist volume {:.4} +/- {:.4} m^3 per arm \
             ({} of {} samples within Table 1's limits)",
            ws.volume,
            ws.volume_error,
            ws.right.len(),
            ws.samples
        ),
    })
}

fn fig5(cfg: &FiguresConfig) -> Result<FigureReport, SimError> {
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
    let colours = [
        RIGHT_COLOUR,
        LEFT_COLOUR,
        RGBColor(0x3c, 0xb0, 0x43),
        RGBColor(0x8e, 0x44, 0xad),
        RGBColor(0xf3, 0x9c, 0x12),
    ];
    svg(&path, (1100, 520), |root| {
        let (a, b) = root.split_horizontally(550);
        for (area, view, xl) in [(&a, 0usize, "y forward (m)"), (&b, 1usize, "x right (m)")] {
            let proj = |v: &Vec3| if view == 0 { (v.y, v.z) } else { (v.x, v.z) };
            let mut series = Vec::new();
            for (k, c) in cases.iter().enumerate() {
                let col = colours[k % colours.len()];
                let mut circ: Vec<(f64, f64)> = c.circle.iter().map(proj).collect();
                circ.push(proj(&c.circle[0]));
                series.push(("", col, circ, true));
                let arm = |e: &Vec3| vec![(0.0, 0.0), proj(e), proj(&c.wrist)];
                series.push(("", col, arm(&c.lowest), true));
                series.push(("", col, vec![proj(&c.lowest)], false));
                if let Some((e, _)) = &c.feasible {
                    series.push(("", BLACK, arm(e), true));
                    series.push(("", BLACK, vec![proj(e)], false));
                }
            }
            let title = if view == 0 {
                "Fig 5 lowest elbow (colour) and lowest feasible (black), side"
            } else {
                "Fig 5 lowest elbow (colour) and lowest feasible (black), front"
            };
            panel(area, title, xl, "z up (m)", &series, true)?;
        }
        Ok(())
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

fn fig8(cfg: &FiguresConfig) -> Result<FigureReport, SimError> {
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
                ("sensor (simulated, noise on)", LEFT_COLOUR, me, false),
                ("theory, Eq 15", RIGHT_COLOUR, th, true),
            ],
            false,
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

fn fig11_and_internal(cfg: &FiguresConfig) -> Result<Vec<FigureReport>, SimError> {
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
                    true,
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
        )?;
        // The log's correction is the slave's accumulated correction: its
        // aiming point's offset from the nominal (Eq 26) path.
        let path_series: Vec<Series<'_>> = rows
            .iter()
            .enumerate()
            .map(|(k, (m, r))| {
                let pts = r.iter().map(|x| (x.t, 1000.0 * x.correction.x)).collect();
                (mode_name(*m), MODE_COLOURS[k], pts, true)
            })
            .collect();
        panel(
            &b,
            "Fig 11 correction path: slave aim minus nominal, along x",
            "t (s)",
            "accumulated correction x (mm)",
            &path_series,
            false,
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
        files: vec![path, csv.clone()],
        line: format!(
            "Fig 11 correction path: secant |F| first quarter {f0:.1} N, last quarter {f1:.1} N, \
             final correction x {:.2} mm ({} mm calibration error, {} N m noise)",
            1000.0 * final_x,
            1000.0 * cfg.calibration_error,
            cfg.sensor_noise
        ),
    };
    let ipath = cfg.out.join("internal_force.svg");
    svg(&ipath, (800, 520), |root| {
        let s: Vec<Series<'_>> = rows
            .iter()
            .enumerate()
            .map(|(k, (m, r))| {
                (
                    mode_name(*m),
                    MODE_COLOURS[k],
                    r.iter().map(|x| (x.t, x.internal.norm())).collect(),
                    true,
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
        )
    })?;
    let internal = FigureReport {
        name: "internal_force",
        files: vec![ipath, csv],
        line: format!("Internal force RMS over the transfer: {}", rms.join(", ")),
    };
    Ok(vec![fig11, internal])
}

/// Writes every figure into `cfg.out` and returns one report per figure.
///
/// # Errors
/// [`SimError::Io`] when a file cannot be written; the errors of the data
/// functions.
pub fn write_figures(cfg: &FiguresConfig) -> Result<Vec<FigureReport>, SimError> {
    fs::create_dir_all(&cfg.out).map_err(io_err(&cfg.out))?;
    let sep = crate::config::Layout::default().shoulder_separation;
    let mut reports = vec![fig3(cfg, sep)?, fig5(cfg)?, fig8(cfg)?];
    reports.extend(fig11_and_internal(cfg)?);
    Ok(reports)
}

/// FK of a Fig 3 sample's angles (t5..t7 = 0): its wrist point.
///
/// # Errors
/// [`SimError::Core`] for non-finite angles.
pub fn wrist_of(side: Side, q: &[f64; 4]) -> Result<Vec3, SimError> {
    let arm: Arm = sim_arm_model(side);
    let j = Joints::from([q[0], q[1], q[2], q[3], 0.0, 0.0, 0.0]);
    Ok(fk(&arm, &j)?.wrist)
}
