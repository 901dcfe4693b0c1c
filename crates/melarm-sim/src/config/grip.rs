//! The vises ([`GripConfig`]): clamping force, friction, the pads' rubber
//! and the slip sensors, and their check.

use serde::{Deserialize, Serialize};

use super::{non_negative, positive};
use crate::error::SimError;

/// The vises (see the docs of the world's `grip` module for the friction
/// model).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripConfig {
    /// Clamping force of each vise, newtons.
    pub clamp_force: f64,
    /// Coulomb friction coefficient between pads and box.
    pub friction: f64,
    /// Stiffness of the pads' rubber, per linear axis, N/m.
    pub pad_stiffness: f64,
    /// Angular stiffness of the pads, N m/rad.
    pub pad_angular_stiffness: f64,
    /// Pad damping as a time constant (damping = stiffness x this), s.
    pub pad_damping_time: f64,
    /// Largest force along the pad's normal the jaws hold, newtons (a
    /// rigid stop in practice).
    pub normal_capacity: f64,
    /// Slip sensor: box travel on a pad that counts as slip, metres (more
    /// than the rubber's elastic deflection at the friction limit).
    pub slip_distance: f64,
    /// Slip sensor: box turn on a pad that counts as slip, radians.
    pub slip_angle: f64,
}

impl Default for GripConfig {
    fn default() -> Self {
        GripConfig {
            clamp_force: 150.0,
            friction: 0.6,
            pad_stiffness: 1e5,
            pad_angular_stiffness: 1e4,
            pad_damping_time: 0.005,
            normal_capacity: 1e4,
            slip_distance: 0.005,
            slip_angle: 0.05,
        }
    }
}

impl GripConfig {
    /// The tangential force one vise holds before the box slides, newtons
    /// (`2 mu N`: two jaws).
    pub fn tangential_capacity(&self) -> f64 {
        2.0 * self.friction * self.clamp_force
    }

    /// Checks the vises' domain: every force, friction, stiffness and slip
    /// threshold positive, the pads' damping time not negative.
    pub(super) fn check(&self) -> Result<(), SimError> {
        let g = self;
        positive("grip.clamp_force", g.clamp_force)?;
        positive("grip.friction", g.friction)?;
        positive("grip.pad_stiffness", g.pad_stiffness)?;
        positive("grip.pad_angular_stiffness", g.pad_angular_stiffness)?;
        non_negative("grip.pad_damping_time", g.pad_damping_time)?;
        positive("grip.normal_capacity", g.normal_capacity)?;
        positive("grip.slip_distance", g.slip_distance)?;
        positive("grip.slip_angle", g.slip_angle)?;
        Ok(())
    }
}
