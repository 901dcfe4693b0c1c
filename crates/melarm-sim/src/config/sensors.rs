//! The sensor models ([`SensorConfig`]): torque sensors, tactile pads and
//! encoders, their noise, resolution and fixed errors, and their checks.

use serde::{Deserialize, Serialize};

use super::{non_negative, positive};
use crate::error::SimError;

/// Sensor models.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorConfig {
    /// Standard deviation of the Gaussian noise on each torque reading, N m.
    pub torque_noise: f64,
    /// Quantisation step of the torque readings, N m (0: none).
    pub torque_quantum: f64,
    /// Contact force on a pad above which the tactile sensor reports
    /// contact, newtons.
    pub tactile_threshold: f64,
    /// Standard deviation of each torque sensor's fixed bias, N m.
    pub torque_bias: f64,
    /// Standard deviation of each torque sensor's fixed relative gain
    /// error.
    pub torque_gain_error: f64,
    /// Standard deviation of each encoder's fixed offset, radians.
    pub encoder_offset: f64,
    /// Quantisation step of the encoders, radians (0: none).
    pub encoder_quantum: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            torque_noise: 0.5,
            torque_quantum: 0.01,
            tactile_threshold: 5.0,
            torque_bias: 0.5,
            torque_gain_error: 0.01,
            encoder_offset: 2e-4,
            // 16-bit absolute encoders.
            encoder_quantum: std::f64::consts::TAU / 65536.0,
        }
    }
}

impl SensorConfig {
    /// Checks the torque readings' noise and quantisation (not negative)
    /// and the tactile threshold (positive).
    pub(super) fn check_readings(&self) -> Result<(), SimError> {
        non_negative("sensors.torque_noise", self.torque_noise)?;
        non_negative("sensors.torque_quantum", self.torque_quantum)?;
        positive("sensors.tactile_threshold", self.tactile_threshold)?;
        Ok(())
    }

    /// Checks the sensors' fixed errors (not negative, the torque gain
    /// error below 0.2) and the encoders' quantisation (not negative).
    pub(super) fn check_errors(&self) -> Result<(), SimError> {
        non_negative("sensors.torque_bias", self.torque_bias)?;
        non_negative("sensors.torque_gain_error", self.torque_gain_error)?;
        if self.torque_gain_error >= 0.2 {
            return Err(SimError::InvalidParameter {
                name: "sensors.torque_gain_error",
                value: self.torque_gain_error,
                reason: "must be below 0.2",
            });
        }
        non_negative("sensors.encoder_offset", self.encoder_offset)?;
        non_negative("sensors.encoder_quantum", self.encoder_quantum)?;
        Ok(())
    }
}
