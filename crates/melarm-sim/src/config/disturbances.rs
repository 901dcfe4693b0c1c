//! Overrides of the disturbances and the physics rate ([`Disturbances`]),
//! as the command line and Python give them.

use super::{ModelError, TransferConfig};
// Only named in the docs' links.
#[cfg(doc)]
use super::SensorConfig;

/// Overrides of the disturbances and the physics rate, as the command line
/// (`--ideal`, `--calibration-error`, ...) and Python give them: `None`
/// keeps the configuration's value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbances {
    /// Turn every disturbance off first ([`TransferConfig::make_ideal`]).
    pub ideal: bool,
    /// [`TransferConfig::calibration_error`], metres.
    pub calibration_error: Option<f64>,
    /// [`SensorConfig::torque_noise`], N m.
    pub sensor_noise: Option<f64>,
    /// [`SensorConfig::torque_bias`], N m.
    pub sensor_bias: Option<f64>,
    /// Every field of [`ModelError`] set to this.
    pub model_error: Option<f64>,
    /// The physics rate `1 / dt`, Hz.
    pub physics_hz: Option<f64>,
}

impl Disturbances {
    /// Applies the overrides to `cfg` (which [`TransferConfig::validate`]
    /// then checks: a non-positive rate becomes a non-finite `physics.dt`).
    pub fn apply(&self, cfg: &mut TransferConfig) {
        if self.ideal {
            cfg.make_ideal();
        }
        if let Some(v) = self.calibration_error {
            cfg.calibration_error = v;
        }
        if let Some(v) = self.sensor_noise {
            cfg.sensors.torque_noise = v;
        }
        if let Some(v) = self.sensor_bias {
            cfg.sensors.torque_bias = v;
        }
        if let Some(v) = self.model_error {
            cfg.model_error = ModelError {
                mass: v,
                com: v,
                length: v,
            };
        }
        if let Some(hz) = self.physics_hz {
            cfg.physics.dt = if hz > 0.0 { 1.0 / hz } else { f64::NAN };
        }
    }
}
