//! The figures of merit of a transfer, accumulated from ground truth at
//! every sensing tick.

use crate::phase::Phase;
use crate::sensors::Truth;

/// Running metrics of one transfer.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// Largest box tilt while the box is held (transfer and place phases),
    /// degrees.
    pub tilt_max_deg: f64,
    /// Peak internal force over the transfer phase, newtons.
    pub internal_peak_n: f64,
    sq_sum: f64,
    share_sum: f64,
    /// Sensing ticks in the transfer phase.
    pub transfer_ticks: usize,
    /// Box-centre distance from the goal when the grips opened, metres
    /// (`None` before).
    pub goal_error_m: Option<f64>,
}

impl Metrics {
    /// Adds one sensing tick.
    pub fn record(&mut self, phase: Phase, truth: &Truth, weight: f64) {
        // The tilt of carrying: once the vises open, the box settling on
        // the table is the table contact's business (rapier's contact lets
        // it rock 1.8 degrees on release at 1920 Hz, 0.06 at 480 and 960).
        if (Phase::Transfer..=Phase::Place).contains(&phase) {
            self.tilt_max_deg = self.tilt_max_deg.max(truth.tilt_deg());
        }
        if phase == Phase::Transfer {
            let m = truth.internal.norm();
            self.internal_peak_n = self.internal_peak_n.max(m);
            self.sq_sum += m * m;
            self.share_sum += truth.grip_force[1].z / weight;
            self.transfer_ticks += 1;
        }
    }

    /// RMS internal force over the transfer phase, newtons (0 before it).
    pub fn internal_rms_n(&self) -> f64 {
        if self.transfer_ticks > 0 {
            (self.sq_sum / self.transfer_ticks as f64).sqrt()
        } else {
            0.0
        }
    }

    /// Mean share of the box weight carried by the slave over the transfer
    /// phase (0 before it).
    pub fn slave_share_mean(&self) -> f64 {
        if self.transfer_ticks > 0 {
            self.share_sum / self.transfer_ticks as f64
        } else {
            0.0
        }
    }
}
