//! The safety monitor: stops a run safely (a failure, not an error) when
//! the box is squeezed too hard, slips, tilts, or a measured joint passes
//! its limit. It may read ground truth: it stands for the hardware limits
//! and the operator, not for a controller.

use melarm_core::{Arm, Joints, Side};

use crate::config::SafetyLimits;
use crate::phase::Phase;
use crate::sensors::{Sensors, Truth};
use crate::summary::FailureReason;

pub(crate) fn side_name(side: Side) -> &'static str {
    match side {
        Side::Right => "right",
        Side::Left => "left",
    }
}

/// The monitor: the limits and the true arm models.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SafetyMonitor {
    pub limits: SafetyLimits,
    pub arms: [Arm; 2],
}

impl SafetyMonitor {
    /// The first limit broken at this sensing tick, if any.
    pub fn check(&self, phase: Phase, truth: &Truth, sensors: &Sensors) -> Option<FailureReason> {
        let s = &self.limits;
        if phase >= Phase::Transfer && phase <= Phase::Place {
            let internal = truth.internal.norm();
            if internal > s.max_internal_force {
                return Some(FailureReason::InternalForceLimit {
                    force_n: internal,
                    limit_n: s.max_internal_force,
                });
            }
            for (side, f) in [
                (Side::Right, truth.grip_force[0]),
                (Side::Left, truth.grip_force[1]),
            ] {
                if f.norm() > s.grip_capacity {
                    return Some(FailureReason::GripSlip {
                        arm: side_name(side).to_string(),
                        force_n: f.norm(),
                        limit_n: s.grip_capacity,
                    });
                }
            }
            let tilt = truth.tilt_deg();
            if tilt > s.max_tilt_deg {
                return Some(FailureReason::BoxTilt { tilt_deg: tilt });
            }
        }
        for (k, side) in [Side::Right, Side::Left].into_iter().enumerate() {
            if let Some(j) = outside(&self.arms[k], &sensors.q[k], s.joint_limit_margin) {
                return Some(FailureReason::JointLimit {
                    arm: side_name(side).to_string(),
                    joint: (j + 1) as u8,
                    value_rad: sensors.q[k][j],
                });
            }
        }
        None
    }
}

/// The first joint outside its limits by more than `margin`.
fn outside(arm: &Arm, q: &Joints, margin: f64) -> Option<usize> {
    let lim = arm.limits()?;
    (0..7).find(|&j| q[j] < lim.lower[j] - margin || q[j] > lim.upper[j] + margin)
}
