//! The rates of the fixed-rate tasks ([`TaskRates`]), how many physics
//! steps a tick of each takes, and their check.

use serde::{Deserialize, Serialize};

use super::positive;
use crate::error::SimError;

/// Rates of the fixed-rate tasks (the CRS monitor's tasks), hertz. Each must
/// divide the physics rate `1 / dt` exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TaskRates {
    /// Sensing (torque and tactile sensors) and logging: one log row per
    /// sensing tick.
    pub sensing: f64,
    /// Master stepping: one step of `Delta P` per tick.
    pub master: f64,
    /// Slave correction: one Eq 27 step per tick, on the mean of the force
    /// estimates since the previous one.
    pub slave: f64,
}

impl Default for TaskRates {
    fn default() -> Self {
        TaskRates {
            sensing: 120.0,
            master: 20.0,
            slave: 20.0,
        }
    }
}

/// Steps of the physics rate per tick of a task at `rate`.
pub(crate) fn steps_per_tick(name: &'static str, dt: f64, rate: f64) -> Result<u64, SimError> {
    positive(name, rate)?;
    let n = 1.0 / (dt * rate);
    let k = n.round();
    if k < 1.0 || (n - k).abs() > 1e-6 {
        return Err(SimError::InvalidParameter {
            name,
            value: rate,
            reason: "must divide the physics rate 1/dt exactly",
        });
    }
    Ok(k as u64)
}

impl TaskRates {
    /// Checks that every task's rate divides the physics rate `1 / dt`
    /// exactly.
    pub(super) fn check(&self, dt: f64) -> Result<(), SimError> {
        steps_per_tick("rates.sensing", dt, self.sensing)?;
        steps_per_tick("rates.master", dt, self.master)?;
        steps_per_tick("rates.slave", dt, self.slave)?;
        Ok(())
    }
}
