//! `melarm goals`: which box goals the transfer accepts.
//!
//! A transfer starts only if both arms can follow the whole master path
//! (lift, carry, set down; the slave through its believed geometry) every
//! 2 mm, keeping the planning margin ([`melarm_sim::TransferConfig::plan_margin`],
//! 2 degrees) inside Table 1's joint limits, without an elbow branch jump
//! ([`melarm_sim::check_goal`]). That leaves a small region of box-centre goals,
//! nowhere near the whole table. [`goal_map`]
//! runs every point of a grid of goals through [`melarm_sim::check_goal`] and
//! records, for each refused goal, the arm and joint that refuse it;
//! [`write_goal_map`] writes the map as `goals.csv` and `goals.svg`.
//!
//! Frame: the robot frame R (origin midway between the shoulders, x to the
//! robot's right, y forward, z up), metres, goals as box-centre points.

mod plot;

use std::fs;
use std::path::{Path, PathBuf};

use crate::error::ToolError;
use crate::files::{io_err, write_csv};
use melarm_sim::SimError;
use melarm_sim::check_goal;
use melarm_sim::{Layout, TransferConfig};

/// Largest number of grid points [`goal_map`] accepts.
pub const MAX_GOAL_CELLS: usize = 200_000;

/// The table's extent along y, metres.
const TABLE_Y: [f64; 2] = [0.15, 1.0];

/// What [`goal_map`] maps: a grid of box-centre goals (robot frame R,
/// metres), each the goal of [`GoalMapConfig::transfer`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalMapConfig {
    /// The transfer whose goal is varied (layout, grasp, start, planning
    /// margin, calibration error); its own `goal` is ignored.
    pub transfer: TransferConfig,
    /// Grid range along x, `[low, high]`, metres.
    pub x: [f64; 2],
    /// Grid range along y, metres.
    pub y: [f64; 2],
    /// Grid range along z, metres; `None`: from the box's resting height
    /// on the table ([`Layout::resting_z`], -1.25 m by default) to -0.90 m.
    pub z: Option<[f64; 2]>,
    /// Grid spacing on every axis, metres.
    pub step: f64,
}

impl Default for GoalMapConfig {
    /// The default transfer; x in [-0.40, 0.40], y in [0.15, 1.00] (the
    /// table's extent), z from the resting height to -0.90, every 0.05 m:
    /// 17 x 18 x 8 = 2,448 goals.
    fn default() -> Self {
        GoalMapConfig {
            transfer: TransferConfig::default(),
            x: [-0.40, 0.40],
            y: TABLE_Y,
            z: None,
            step: 0.05,
        }
    }
}

/// What [`melarm_sim::check_goal`] says of one goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum GoalVerdict {
    /// The transfer would start.
    Accepted,
    /// Along the path one arm's joint would come closer to its Table 1
    /// limit than the planning margin, or leave its range
    /// ([`SimError::GoalUnreachable`] with a [`melarm_core::Error::JointLimit`]).
    JointLimit {
        /// `"right"` or `"left"`.
        arm: &'static str,
        /// Joint number 1-7.
        joint: u8,
    },
    /// At the goal or along the path one arm's wrist would be out of reach
    /// ([`SimError::GoalOutOfReach`], or [`SimError::GoalUnreachable`] with
    /// [`melarm_core::Error::Unreachable`]).
    OutOfReach {
        /// `"right"` or `"left"`.
        arm: &'static str,
    },
    /// Along the path one arm's joint would jump: its lowest feasible elbow
    /// changes branch ([`SimError::PathDiscontinuous`]).
    BranchJump {
        /// `"right"` or `"left"`.
        arm: &'static str,
        /// Joint number 1-7.
        joint: u8,
    },
    /// The goal is below the box's resting height ([`SimError::GoalBelowTable`]).
    BelowTable,
    /// The box's start cannot be grasped ([`SimError::StartUnreachable`],
    /// or [`SimError::SearchOutOfStroke`] with no joint named): every goal
    /// of the layout is refused.
    StartUnreachable {
        /// `"right"` or `"left"`.
        arm: &'static str,
        /// The joint out of range, if that is why.
        joint: Option<u8>,
    },
    /// Another kinematic failure along the path (a singular posture).
    Kinematics {
        /// `"right"` or `"left"`.
        arm: &'static str,
    },
}

impl GoalVerdict {
    /// The verdict of [`melarm_sim::check_goal`]'s result.
    ///
    /// # Errors
    /// The errors that are not a refusal of the goal itself
    /// ([`SimError::InvalidParameter`], internal), unchanged.
    pub fn from_check(result: Result<(), SimError>) -> Result<GoalVerdict, ToolError> {
        use melarm_core::Error as E;
        Ok(match result {
            Ok(()) => GoalVerdict::Accepted,
            Err(SimError::GoalUnreachable { arm, cause, .. }) => match cause {
                E::JointLimit { joint, .. } => GoalVerdict::JointLimit { arm, joint },
                E::Unreachable { .. } => GoalVerdict::OutOfReach { arm },
                _ => GoalVerdict::Kinematics { arm },
            },
            Err(SimError::GoalOutOfReach { arm, .. }) => GoalVerdict::OutOfReach { arm },
            Err(SimError::PathDiscontinuous { arm, joint, .. }) => {
                GoalVerdict::BranchJump { arm, joint }
            }
            Err(SimError::GoalBelowTable { .. }) => GoalVerdict::BelowTable,
            Err(SimError::StartUnreachable { arm, cause }) => GoalVerdict::StartUnreachable {
                arm,
                joint: match cause {
                    E::JointLimit { joint, .. } => Some(joint),
                    _ => None,
                },
            },
            Err(SimError::SearchOutOfStroke { arm, .. }) => {
                GoalVerdict::StartUnreachable { arm, joint: None }
            }
            Err(e) => return Err(e.into()),
        })
    }

    /// Whether the goal is accepted.
    pub fn is_accepted(&self) -> bool {
        matches!(self, GoalVerdict::Accepted)
    }

    /// A short name: `"accepted"`, `"joint_limit"`, `"out_of_reach"`,
    /// `"branch_jump"`, `"below_table"`, `"start_unreachable"`,
    /// `"kinematics"` (the `reason` column of `goals.csv`).
    pub fn reason(&self) -> &'static str {
        match self {
            GoalVerdict::Accepted => "accepted",
            GoalVerdict::JointLimit { .. } => "joint_limit",
            GoalVerdict::OutOfReach { .. } => "out_of_reach",
            GoalVerdict::BranchJump { .. } => "branch_jump",
            GoalVerdict::BelowTable => "below_table",
            GoalVerdict::StartUnreachable { .. } => "start_unreachable",
            GoalVerdict::Kinematics { .. } => "kinematics",
        }
    }

    /// The arm that refuses the goal, if one does.
    pub fn arm(&self) -> Option<&'static str> {
        match *self {
            GoalVerdict::JointLimit { arm, .. }
            | GoalVerdict::OutOfReach { arm }
            | GoalVerdict::BranchJump { arm, .. }
            | GoalVerdict::StartUnreachable { arm, .. }
            | GoalVerdict::Kinematics { arm } => Some(arm),
            GoalVerdict::Accepted | GoalVerdict::BelowTable => None,
        }
    }

    /// The binding joint (1-7), if one is named.
    pub fn joint(&self) -> Option<u8> {
        match *self {
            GoalVerdict::JointLimit { joint, .. } | GoalVerdict::BranchJump { joint, .. } => {
                Some(joint)
            }
            GoalVerdict::StartUnreachable { joint, .. } => joint,
            _ => None,
        }
    }
}

/// One goal of the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalCell {
    /// The box-centre goal `[x, y, z]`, robot frame R, metres.
    pub goal: [f64; 3],
    /// What [`melarm_sim::check_goal`] says of it.
    pub verdict: GoalVerdict,
}

/// The map of accepted box goals over a grid ([`goal_map`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GoalMap {
    /// Grid values along x, metres (increasing).
    pub xs: Vec<f64>,
    /// Grid values along y, metres.
    pub ys: Vec<f64>,
    /// Grid values along z, metres.
    pub zs: Vec<f64>,
    /// Grid spacing, metres.
    pub step: f64,
    /// One cell per grid point, x fastest, then y, then z: the cell of
    /// `(xs[i], ys[j], zs[k])` is `cells[(k * ys.len() + j) * xs.len() + i]`.
    pub cells: Vec<GoalCell>,
    /// The layout the goals were checked in (table, box start).
    pub layout: Layout,
    /// The planning margin the goals were checked with, radians.
    pub plan_margin: f64,
}

impl GoalMap {
    /// The cell of grid point `(xs[i], ys[j], zs[k])`.
    pub fn cell(&self, i: usize, j: usize, k: usize) -> Option<&GoalCell> {
        if i >= self.xs.len() || j >= self.ys.len() || k >= self.zs.len() {
            return None;
        }
        self.cells.get((k * self.ys.len() + j) * self.xs.len() + i)
    }

    /// The cell whose grid point is nearest to `goal` (robot frame R).
    pub fn nearest(&self, goal: [f64; 3]) -> Option<&GoalCell> {
        let idx = |vals: &[f64], v: f64| {
            vals.iter()
                .enumerate()
                .min_by(|a, b| (a.1 - v).abs().total_cmp(&(b.1 - v).abs()))
                .map(|(i, _)| i)
        };
        self.cell(
            idx(&self.xs, goal[0])?,
            idx(&self.ys, goal[1])?,
            idx(&self.zs, goal[2])?,
        )
    }

    /// How many goals are accepted.
    pub fn accepted(&self) -> usize {
        self.cells
            .iter()
            .filter(|c| c.verdict.is_accepted())
            .count()
    }

    /// The smallest box `[[x_lo, x_hi], [y_lo, y_hi], [z_lo, z_hi]]`
    /// holding every accepted goal; `None` if none is.
    pub fn accepted_ranges(&self) -> Option<[[f64; 2]; 3]> {
        let mut r: Option<[[f64; 2]; 3]> = None;
        for c in self.cells.iter().filter(|c| c.verdict.is_accepted()) {
            let b = r.get_or_insert([[f64::INFINITY, f64::NEG_INFINITY]; 3]);
            for (a, v) in b.iter_mut().zip(c.goal) {
                a[0] = a[0].min(v);
                a[1] = a[1].max(v);
            }
        }
        r
    }

    /// One line: how many goals are accepted, their ranges, and what
    /// refuses the others.
    pub fn summary_line(&self) -> String {
        let n = self.cells.len();
        let acc = self.accepted();
        let ranges = match self.accepted_ranges() {
            Some([x, y, z]) => format!(
                "accepted box-centre goals x {:.2} to {:.2}, y {:.2} to {:.2}, z {:.2} to {:.2} m",
                x[0], x[1], y[0], y[1], z[0], z[1]
            ),
            None => "no goal accepted".to_string(),
        };
        let mut by = Vec::new();
        for j in 1..=7u8 {
            let k = self
                .cells
                .iter()
                .filter(|c| !c.verdict.is_accepted() && c.verdict.joint() == Some(j))
                .count();
            if k > 0 {
                by.push(format!("joint {j} {k}"));
            }
        }
        for reason in ["out_of_reach", "below_table", "kinematics"] {
            let k = self
                .cells
                .iter()
                .filter(|c| c.verdict.reason() == reason)
                .count();
            if k > 0 {
                by.push(format!("{} {k}", reason.replace('_', " ")));
            }
        }
        format!(
            "melarm goals: {acc} of {n} goals accepted (grid step {} m, robot frame R); {ranges}; \
             refused by {}",
            self.step,
            if by.is_empty() {
                "nothing".to_string()
            } else {
                by.join(", ")
            }
        )
    }
}

/// The grid values `low, low + step, ...` up to `high` (inclusive, to
/// within a millionth of a step).
fn grid(name: &'static str, r: [f64; 2], step: f64) -> Result<Vec<f64>, ToolError> {
    if !(r[0].is_finite() && r[1].is_finite() && r[1] >= r[0]) {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name,
            value: if r[0].is_finite() { r[1] } else { r[0] },
            reason: "the range must be finite, low <= high",
        }));
    }
    let n = ((r[1] - r[0]) / step + 1e-6).floor() as usize + 1;
    if n > MAX_GOAL_CELLS {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name: "step",
            value: step,
            reason: "gives more than 200,000 grid goals",
        }));
    }
    Ok((0..n)
        .map(|i| ((r[0] + i as f64 * step) * 1e9).round() / 1e9)
        .collect())
}

/// Runs every goal of the grid of `cfg` through [`melarm_sim::check_goal`] (the
/// transfer of `cfg.transfer` with that goal) and records whether it is
/// accepted and, if not, which arm and joint refuse it.
///
/// Each goal costs one check of the whole master and slave path (every
/// 2 mm, both arms), stopping at the first failure; the default grid of
/// 2,448 goals takes about 0.1 s in a release build.
///
/// # Errors
/// [`ToolError::Sim`] ([`SimError::InvalidParameter`]) for a step that is
/// not finite and positive, a range that is not finite or has low > high, a
/// grid of more than [`MAX_GOAL_CELLS`] goals, or an invalid `cfg.transfer`.
pub fn goal_map(cfg: &GoalMapConfig) -> Result<GoalMap, ToolError> {
    let step = cfg.step;
    if !(step.is_finite() && step > 0.0) {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name: "step",
            value: step,
            reason: "must be finite and positive",
        }));
    }
    cfg.transfer.validate()?;
    let layout = cfg.transfer.layout;
    let z = cfg.z.unwrap_or([layout.resting_z(), -0.90]);
    let (xs, ys, zs) = (
        grid("x", cfg.x, step)?,
        grid("y", cfg.y, step)?,
        grid("z", z, step)?,
    );
    let n = xs.len() * ys.len() * zs.len();
    if n > MAX_GOAL_CELLS {
        return Err(ToolError::Sim(SimError::InvalidParameter {
            name: "step",
            value: step,
            reason: "gives more than 200,000 grid goals",
        }));
    }
    let mut cells = Vec::with_capacity(n);
    let mut tc = cfg.transfer;
    for &gz in &zs {
        for &gy in &ys {
            for &gx in &xs {
                tc.goal = [gx, gy, gz];
                cells.push(GoalCell {
                    goal: tc.goal,
                    verdict: GoalVerdict::from_check(check_goal(&tc))?,
                });
            }
        }
    }
    Ok(GoalMap {
        xs,
        ys,
        zs,
        step,
        cells,
        layout,
        plan_margin: cfg.transfer.plan_margin,
    })
}

/// Writes `out/goals.csv` (one row per goal: `x,y,z,accepted,reason,arm,joint`,
/// `arm` and `joint` empty where none is named) and `out/goals.svg` (one
/// top view per z level: accepted goals green, refused ones coloured by
/// the binding joint, pale where the left arm binds, a white dot where
/// the joint would jump rather than leave its range) and returns their
/// paths (SVG first).
///
/// # Errors
/// [`ToolError::Io`] when a file cannot be written.
pub fn write_goal_map(map: &GoalMap, out: &Path) -> Result<Vec<PathBuf>, ToolError> {
    fs::create_dir_all(out).map_err(io_err(out))?;
    let csv = out.join("goals.csv");
    write_csv(
        &csv,
        "x,y,z,accepted,reason,arm,joint",
        map.cells.iter().map(|c| {
            let v = &c.verdict;
            format!(
                "{:.4},{:.4},{:.4},{},{},{},{}",
                c.goal[0],
                c.goal[1],
                c.goal[2],
                u8::from(v.is_accepted()),
                v.reason(),
                v.arm().unwrap_or(""),
                v.joint().map_or(String::new(), |j| j.to_string())
            )
        }),
    )?;
    let path = out.join("goals.svg");
    plot::draw_goal_map(map, &path)?;
    Ok(vec![path, csv])
}
