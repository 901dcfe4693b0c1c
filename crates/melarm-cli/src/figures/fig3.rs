//! Fig 3, the working space: the wrist's reachable region in the sagittal
//! and front planes (robot frame R) and the reachable volume.

use std::path::PathBuf;

use melarm_core::{Arm, Joints, Side, Swivel, Vec3, fk, ik_wrist, mirror_vector};
use melarm_sim::{SimError, sim_arm_model};
use plotters::prelude::*;

use super::{FigureReport, FiguresConfig};
use crate::error::ToolError;
use crate::files::write_csv;
use crate::palette;
use crate::svg::{Mark, Series, panel, svg};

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
/// [`ToolError::Sim`] ([`SimError::InvalidParameter`]) for a step outside
/// [0.002, 0.2] m or a separation that is not finite.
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

/// Right-arm points in the robot frame R (origin midway between the
/// shoulders): S sits at `+s/2` on x, S' at `-s/2`.
fn in_robot_frame(p: &Vec3, side: Side, separation: f64) -> Vec3 {
    let half = 0.5 * separation;
    match side {
        Side::Right => p + Vec3::new(half, 0.0, 0.0),
        Side::Left => p - Vec3::new(half, 0.0, 0.0),
    }
}

/// Writes Fig 3's data: the Monte Carlo samples (`fig3_workspace.csv`,
/// robot frame R) and the classified grids (`fig3_workspace_grid.csv`);
/// returns their paths.
fn fig3_csv(
    cfg: &FiguresConfig,
    ws: &Workspace,
    slices: &[WorkspaceSlice],
    sep: f64,
) -> Result<[PathBuf; 2], ToolError> {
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
    Ok([csv, grid_csv])
}

/// Fig 3: the reachable regions drawn, and the key numbers.
pub(super) fn fig3(cfg: &FiguresConfig, sep: f64) -> Result<FigureReport, ToolError> {
    let ws = workspace(cfg.workspace_samples, cfg.seed);
    let slices = workspace_slices(cfg.workspace_grid, sep)?;
    let [csv, grid_csv] = fig3_csv(cfg, &ws, &slices, sep)?;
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
                palette::rgb(palette::RIGHT),
                "wrist reachable within Table 1's limits (left arm alike at x = -0.40)",
            ));
        }
        sag.push((
            "table top",
            palette::rgb(palette::TABLE_LINE),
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
            front.extend(region(
                s,
                palette::rgb(palette::RIGHT),
                "right arm: wrist reachable",
            ));
        }
        if let Some(s) = find("front", Side::Left) {
            front.extend(region(
                s,
                palette::rgb(palette::LEFT),
                "left arm: wrist reachable",
            ));
        }
        front.push((
            "table top",
            palette::rgb(palette::TABLE_LINE),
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

/// FK of a Fig 3 sample's angles (t5..t7 = 0): its wrist point.
///
/// # Errors
/// [`ToolError::Sim`] ([`SimError::Core`]) for non-finite angles.
pub fn wrist_of(side: Side, q: &[f64; 4]) -> Result<Vec3, ToolError> {
    let arm: Arm = sim_arm_model(side);
    let j = Joints::from([q[0], q[1], q[2], q[3], 0.0, 0.0, 0.0]);
    Ok(fk(&arm, &j)?.wrist)
}
