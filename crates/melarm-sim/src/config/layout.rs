//! Where things are: the shoulders, the table, the box and the grasp
//! ([`Layout`]), and its check.

use serde::{Deserialize, Serialize};

use super::{non_negative, positive};
use crate::error::SimError;

/// Where things are (see the [`config`](super) module docs for the frames
/// and the defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// Distance between the shoulder points along x, metres.
    pub shoulder_separation: f64,
    /// Height of the table top in R, metres (negative: below the shoulders).
    pub table_top: f64,
    /// Box size `[x, y, z]`, metres; `x` is the distance between the gripped
    /// faces (the `l0` of Eq 26).
    pub box_size: [f64; 3],
    /// Box centre at the start, in R, metres (resting on the table: its z is
    /// `table_top + box_size[2] / 2`).
    pub box_start: [f64; 2],
    /// How far the hands point below the horizontal, radians (35 degrees by
    /// default: see the [`config`](super) module docs, "Default layout").
    pub grasp_pitch: f64,
    /// How far outside the faces the hands wait before the search, metres.
    pub approach_clearance: f64,
    /// How high the master lifts the box before carrying it, metres.
    pub lift_height: f64,
}

impl Default for Layout {
    fn default() -> Self {
        Layout {
            shoulder_separation: 0.8,
            table_top: -1.40,
            box_size: [0.40, 0.30, 0.30],
            box_start: [0.0, 0.40],
            grasp_pitch: 35.0 * std::f64::consts::PI / 180.0,
            approach_clearance: 0.03,
            lift_height: 0.05,
        }
    }
}

impl Layout {
    /// Height of the box centre when it rests on the table, metres.
    pub fn resting_z(&self) -> f64 {
        self.table_top + 0.5 * self.box_size[2]
    }
    /// The default goal: on the table at `y = 0.60` m, 0.20 m forward of
    /// the default start.
    pub fn default_goal(&self) -> [f64; 3] {
        [self.box_start[0], 0.60, self.resting_z()]
    }

    /// Checks the layout's domain: sizes and clearances positive, positions
    /// finite, the grasp pitch within a right angle of the horizontal.
    pub(super) fn check(&self) -> Result<(), SimError> {
        let l = self;
        positive("layout.shoulder_separation", l.shoulder_separation)?;
        for (k, &s) in l.box_size.iter().enumerate() {
            positive(
                [
                    "layout.box_size.x",
                    "layout.box_size.y",
                    "layout.box_size.z",
                ][k],
                s,
            )?;
        }
        if !l.table_top.is_finite() {
            return Err(SimError::InvalidParameter {
                name: "layout.table_top",
                value: l.table_top,
                reason: "must be finite",
            });
        }
        for &b in &l.box_start {
            if !b.is_finite() {
                return Err(SimError::InvalidParameter {
                    name: "layout.box_start",
                    value: b,
                    reason: "must be finite",
                });
            }
        }
        if !(l.grasp_pitch.is_finite() && l.grasp_pitch.abs() <= std::f64::consts::FRAC_PI_2) {
            return Err(SimError::InvalidParameter {
                name: "layout.grasp_pitch",
                value: l.grasp_pitch,
                reason: "must lie in [-pi/2, pi/2]",
            });
        }
        positive("layout.approach_clearance", l.approach_clearance)?;
        non_negative("layout.lift_height", l.lift_height)?;
        Ok(())
    }
}
