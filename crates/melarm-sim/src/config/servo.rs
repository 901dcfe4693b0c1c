//! The servo model of each joint ([`ServoConfig`]), the default torque
//! limits, and its checks.

use serde::{Deserialize, Serialize};

use super::{non_negative, positive};
use crate::error::SimError;

/// Servo model of each joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ServoConfig {
    /// Position stiffness of each joint's force-based motor, N m/rad.
    pub stiffness: [f64; 7],
    /// Damping of each joint, as a time constant: damping = stiffness x
    /// this, N m s/rad. The motor's target velocity is the slewed command's
    /// rate, so the damping only resists tracking error, not the commanded
    /// motion (a damper against a fixed target would add `d * rate` of
    /// torque to every moving joint, and so to its torque reading).
    /// Rapier's motor leaves a static angle error proportional to this
    /// damping and to the sub-step (about 2 mrad at 0.02 s, 0.5 mrad at
    /// 0.005 s, with 240 Hz and 4 iterations); 0.005 s keeps the postures
    /// within a millimetre at the hand while still damping the servos.
    pub damping_time: f64,
    /// Feed the gravity torques (and, while the box is held, the expected
    /// box load) forward into the motor targets.
    pub feed_forward: bool,
    /// Largest torque each joint's actuator can apply, N m. The defaults
    /// are about 1.5 times the largest static torque (gravity plus half of
    /// the design payload's weight, [`DESIGN_PAYLOAD`]) over the default
    /// task's postures, rounded up (see the README's table).
    pub torque_limit: [f64; 7],
}

/// The heaviest box the default torque limits are sized for, kilograms.
pub const DESIGN_PAYLOAD: f64 = 20.0;

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig {
            stiffness: [1e5, 1e5, 1e5, 1e5, 2e4, 2e4, 2e4],
            damping_time: 0.005,
            feed_forward: true,
            torque_limit: DEFAULT_TORQUE_LIMIT,
        }
    }
}

/// The default actuator torque limits, N m (see
/// [`ServoConfig::torque_limit`]): 1.5 times the largest torque either arm
/// reads over a whole ideal default transfer with a [`DESIGN_PAYLOAD`] box
/// (joints 1-7: 170.8, 102.8, 23.8, 137.6, 20.6, 17.1, 37.3 N m), rounded
/// up; joint 3 (upper-arm rotation) gets 60 instead of 36, because it
/// carries little gravity but much of the internal force's moment, and the
/// uncorrected squeeze of a 5 mm calibration error (the open-loop
/// baseline) saturates it at 40.
pub const DEFAULT_TORQUE_LIMIT: [f64; 7] = [260.0, 160.0, 60.0, 210.0, 35.0, 30.0, 60.0];

impl ServoConfig {
    /// Checks the servo springs: every stiffness positive, the damping time
    /// not negative.
    pub(super) fn check_springs(&self) -> Result<(), SimError> {
        for &k in &self.stiffness {
            positive("servo.stiffness", k)?;
        }
        non_negative("servo.damping_time", self.damping_time)?;
        Ok(())
    }

    /// Checks the actuators' torque limits: every one positive.
    pub(super) fn check_torque_limit(&self) -> Result<(), SimError> {
        for &t in &self.torque_limit {
            positive("servo.torque_limit", t)?;
        }
        Ok(())
    }
}
