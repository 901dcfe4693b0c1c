//! Fig 8's rig: the right arm alone in free space, joint 4 swept slowly
//! while the simulated torsion-bar sensor is read and compared with Eq 15
//! (the gravity torque of joint 4) at the measured posture.
//!
//! It drives the simulator's world directly (no transfer, no box in reach),
//! so it lives here, next to the world, and the figures call it.

use melarm_core::{Joints, Side, gravity_torques};

use crate::config::TransferConfig;
use crate::error::SimError;
use crate::rig::sim_arm_model;
use crate::world::World;

/// What the sweep does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepConfig {
    /// Seed of the sensor errors.
    pub seed: u64,
    /// Standard deviation of the torque sensors' noise, N m.
    pub sensor_noise: f64,
    /// Joint 4's speed, rad/s ("moves slowly").
    pub rate: f64,
}

/// Fig 8's data: joint 4 sweeping slowly, theory against the sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint4Sweep {
    /// Sample times, seconds.
    pub t: Vec<f64>,
    /// Measured t4, radians.
    pub t4: Vec<f64>,
    /// Eq 15's torque at the measured posture, N m (paper sign).
    pub theory: Vec<f64>,
    /// The simulated torsion-bar reading of joint 4, N m (noise on).
    pub measured: Vec<f64>,
}

impl Joint4Sweep {
    /// RMS of `measured - theory`, N m.
    pub fn rms_difference(&self) -> f64 {
        let n = self.theory.len().max(1) as f64;
        (self
            .theory
            .iter()
            .zip(&self.measured)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            / n)
            .sqrt()
    }
    /// Range (max - min) of the theoretical torque, N m.
    pub fn theory_range(&self) -> f64 {
        let (lo, hi) = self
            .theory
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        hi - lo
    }
}

/// Runs the Fig 8 experiment in the simulator: the right arm hangs straight
/// down, then joint 4 moves at `rate` from 0 to its upper limit, down to its
/// lower limit and back to 0; every 0.05 s the joint-4 reading (with the
/// configured noise) is compared with Eq 15 at the measured posture.
///
/// # Errors
/// Those of building the world ([`SimError::InvalidParameter`], [`SimError::Core`]).
pub fn joint4_sweep(cfg: &SweepConfig) -> Result<Joint4Sweep, SimError> {
    let mut tc = TransferConfig {
        seed: cfg.seed,
        ..TransferConfig::default()
    };
    tc.sensors.torque_noise = cfg.sensor_noise;
    // The arm sweeps in free space, as in the paper's experiment: the
    // table (and the box on it) out of its reach, or the forearm would hit
    // the table's edge.
    tc.layout.table_top = -3.0;
    let mut world = World::new(&tc)?;
    let model = sim_arm_model(Side::Right);
    let (lo, hi) = model
        .limits()
        .map_or((-1.0, 1.0), |l| (l.lower[3], l.upper[3]));
    let dt = tc.physics.dt;
    let rate = cfg.rate.abs().max(1e-3);
    // Triangle wave 0 -> hi -> lo -> 0, after one second at rest.
    let legs = [hi, hi - lo, -lo];
    let total = 1.0 + legs.iter().sum::<f64>() / rate;
    let target_at = |t: f64| -> f64 {
        let s = ((t - 1.0).max(0.0)) * rate;
        if s < legs[0] {
            s
        } else if s < legs[0] + legs[1] {
            hi - (s - legs[0])
        } else {
            (lo + (s - legs[0] - legs[1])).min(0.0)
        }
    };
    let steps = (total / dt).ceil() as usize;
    let every = ((0.05 / dt).round() as usize).max(1);
    let mut out = Joint4Sweep {
        t: Vec::new(),
        t4: Vec::new(),
        theory: Vec::new(),
        measured: Vec::new(),
    };
    for k in 0..steps {
        let t = k as f64 * dt;
        let mut q = Joints::zeros();
        q[3] = target_at(t);
        world.set_target(Side::Right, &q);
        world.set_target(Side::Left, &Joints::zeros());
        world.step()?;
        if k % every == 0 && t >= 0.5 {
            let qm = world.joint_angles(Side::Right);
            let reading = world.read_torques(Side::Right);
            out.t.push(t);
            out.t4.push(qm[3]);
            out.theory.push(gravity_torques(&model, &qm)?[3]);
            out.measured.push(reading[3]);
        }
    }
    Ok(out)
}
