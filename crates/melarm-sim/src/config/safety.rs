//! The limits that stop a transfer safely ([`SafetyLimits`]), and their
//! checks.

use serde::{Deserialize, Serialize};

use super::{non_negative, positive};
use crate::error::SimError;

/// Limits that stop a transfer safely (failure, not error).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafetyLimits {
    /// Largest internal force magnitude, newtons.
    pub max_internal_force: f64,
    /// How long a link may touch the table, the box or the other arm
    /// before the run is stopped (`collision`), seconds.
    pub collision_debounce: f64,
    /// How long an actuator may stay saturated before the run is stopped
    /// (`torque_saturation`), seconds.
    pub saturation_time: f64,
    /// How far a measured joint may pass its Table 1 limit, radians.
    pub joint_limit_margin: f64,
    /// Largest box tilt before the transfer is stopped, degrees.
    pub max_tilt_deg: f64,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        SafetyLimits {
            max_internal_force: 600.0,
            collision_debounce: 0.05,
            saturation_time: 0.25,
            joint_limit_margin: 0.02,
            max_tilt_deg: 10.0,
        }
    }
}

impl SafetyLimits {
    /// Checks the stops on force, contact and saturation: every one
    /// positive.
    pub(super) fn check_stops(&self) -> Result<(), SimError> {
        positive("safety.max_internal_force", self.max_internal_force)?;
        positive("safety.collision_debounce", self.collision_debounce)?;
        positive("safety.saturation_time", self.saturation_time)?;
        Ok(())
    }

    /// Checks the joint-limit margin (not negative) and the largest tilt
    /// (positive).
    pub(super) fn check_limits(&self) -> Result<(), SimError> {
        non_negative("safety.joint_limit_margin", self.joint_limit_margin)?;
        positive("safety.max_tilt_deg", self.max_tilt_deg)?;
        Ok(())
    }
}
