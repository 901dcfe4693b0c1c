//! The sensors on the world and the ground truth: the joints' true state,
//! the encoders and torque sensors with their fixed errors (drawn once from
//! the seed), noise and quantisation, the tactile pads, the one-tick
//! [`Sensors`] snapshot, and the [`Truth`] (box pose, grip forces, what the
//! links touch).
//!
//! # Torque sensors
//! The sensor reads the torque the actuator applied over the step, computed
//! from the spring's deflection and the damper's rate at the end of the
//! step, exactly the generalized force the implicit integrator applied (a
//! series-elastic actuator measures its torque the same way). In the
//! paper's sign (applied on the joint by the load) it is `-u`; at rest with
//! nothing held it equals the gravity torques. Then the sensor's own gain
//! error and bias (fixed per joint, drawn from the seed), Gaussian noise and
//! quantisation are applied. The joint-limit stops are a separate
//! constraint that the sensor does not see; the joint's friction acts
//! between the bar and the link, so the reading includes it (see the
//! `servo` module).
//!
//! # Zero drift
//! Besides its fixed bias, each torque sensor's zero wanders as a random
//! walk ([`crate::SensorConfig::torque_drift`], `sigma` N m/sqrt(s)): at
//! each sensing tick every sensor's drift moves by a Gaussian step of
//! standard deviation `sigma sqrt(dt)`, `dt` the time since the last
//! reading, so after `t` seconds it has a standard deviation of
//! `sigma sqrt(t)` whatever the sensing rate. The steps come from their
//! own stream, so the drift shifts no other draw. A random walk rather than
//! a first-order Gauss-Markov process because a run (tens of seconds) is
//! far shorter than a bridge's thermal time constant (minutes), over which
//! the two are the same.

use melarm_core::{Joints, Mat3, Side, Vec3};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};

use rapier3d_f64::prelude::{ImpulseJoint, Pose};

use super::{RapierEngine, World, nm, nv};
use crate::config::TransferConfig;
use crate::engine::Engine;
use crate::error::SimError;
use crate::rig::arm_index;
use crate::sensors::{Sensors, Truth};
use crate::wrench::{GraspSplit, Wrench};

/// Bits of [`Truth::contact`]: what an arm's links touch.
pub const CONTACT_TABLE: u8 = 1;
/// The box, outside the pads.
pub const CONTACT_BOX: u8 = 2;
/// The other arm.
pub const CONTACT_OTHER_ARM: u8 = 4;

/// The fixed errors of one arm's sensors, drawn once from the seed.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SensorErrors {
    /// Encoder offsets, radians (reading = angle + offset).
    pub(super) encoder_offset: Joints,
    /// Torque sensor bias, N m.
    pub(super) torque_bias: Joints,
    /// Torque sensor relative gain error (reading = (1 + g) torque).
    pub(super) torque_gain: Joints,
}

/// `v` rounded to a multiple of the step `q` (as it is for `q` 0).
pub(super) fn quantise(v: f64, q: f64) -> f64 {
    if q > 0.0 { (v / q).round() * q } else { v }
}

/// The torque sensors' noise of standard deviation `sd`, N m (`None`: no
/// noise).
pub(super) fn torque_noise(sd: f64) -> Result<Option<Normal<f64>>, SimError> {
    if sd > 0.0 {
        Ok(Some(Normal::new(0.0, sd).map_err(|_| {
            SimError::InvalidParameter {
                name: "sensors.torque_noise",
                value: sd,
                reason: "not a valid standard deviation",
            }
        })?))
    } else {
        Ok(None)
    }
}

/// Draws one arm's fixed sensor errors from `rng`.
pub(super) fn draw_errors(cfg: &TransferConfig, rng: &mut ChaCha8Rng) -> SensorErrors {
    let s = &cfg.sensors;
    let mut draw = |sd: f64| -> Joints {
        Joints::from_fn(|_, _| {
            let z: f64 = StandardNormal.sample(rng);
            z * sd
        })
    };
    SensorErrors {
        encoder_offset: draw(s.encoder_offset),
        torque_bias: draw(s.torque_bias),
        torque_gain: draw(s.torque_gain_error),
    }
}

/// Moves a random walk `b` on by the time `dt`: each component by a
/// Gaussian step of standard deviation `sigma sqrt(dt)`.
pub(super) fn drift_step(b: &mut Joints, sigma: f64, dt: f64, rng: &mut ChaCha8Rng) {
    let sd = sigma * dt.max(0.0).sqrt();
    for v in b.iter_mut() {
        let z: f64 = StandardNormal.sample(rng);
        *v += sd * z;
    }
}

impl<E: Engine> World<E> {
    /// The true joint angles of one arm, radians (for the tests: the
    /// controllers read the encoders).
    #[cfg(test)]
    pub fn true_angles(&self, side: Side) -> Joints {
        let s = self.engine.joint_state(arm_index(side));
        Joints::from_fn(|i, _| s[i].0)
    }

    /// The encoders of one arm: the true angles plus each encoder's offset,
    /// quantised, radians.
    pub fn joint_angles(&self, side: Side) -> Joints {
        let k = arm_index(side);
        let off = self.arms[k].errors.encoder_offset;
        let s = self.engine.joint_state(k);
        Joints::from_fn(|i, _| quantise(s[i].0 + off[i], self.encoder_quantum))
    }

    /// The torque each actuator applied over the last step, in the paper's
    /// sign (applied on the joint by the load), noise-free, N m.
    pub fn transmitted_torques(&self, side: Side) -> Joints {
        let k = arm_index(side);
        let a = &self.arms[k];
        if let Some(u) = self.engine.actuator_torques(k) {
            // In the paper's sign: the load's torque on the joint.
            return Joints::from_fn(|i, _| -u[i]);
        }
        let s = self.engine.joint_state(k);
        Joints::from_fn(|i, _| {
            if a.saturated[i] {
                return -a.applied[i];
            }
            let (q, v) = s[i];
            // The implicit spring's force at the end of the step is what
            // the integrator applied: -k (q - rest) - d v.
            a.stiffness[i] * (q - a.rest[i]) + a.damping[i] * v
        })
    }

    /// The torque sensors' readings: [`World::transmitted_torques`] with
    /// each sensor's gain error and bias, plus Gaussian noise, quantised.
    pub fn read_torques(&mut self, side: Side) -> Joints {
        let k = arm_index(side);
        let mut t = self.transmitted_torques(side);
        let e = self.arms[k].errors;
        let rng = &mut self.rng[k];
        for (i, v) in t.iter_mut().enumerate() {
            *v = *v * (1.0 + e.torque_gain[i]) + e.torque_bias[i];
            if self.drift_rate > 0.0 {
                *v += self.drift[k][i];
            }
            if let Some(n) = &self.noise {
                *v += n.sample(rng);
            }
            *v = quantise(*v, self.quantum);
        }
        t
    }

    /// One reading of every sensor the robot has: both arms' encoders and
    /// torque sensors (with their errors and noise), both tactile pads and
    /// slip sensors, and which actuators are saturated. The left arm's
    /// torque sensors draw their noise first, from their own stream.
    pub fn sense(&mut self) -> Sensors {
        if self.drift_rate > 0.0 {
            // The sensors' zeros have drifted since the last reading (the
            // left arm's first, as their noise).
            let dt = self.time - self.drift_time;
            for k in [1, 0] {
                drift_step(&mut self.drift[k], self.drift_rate, dt, &mut self.drift_rng);
            }
            self.drift_time = self.time;
        }
        let q_right = self.joint_angles(Side::Right);
        let q_left = self.joint_angles(Side::Left);
        let tau_left = self.read_torques(Side::Left);
        let tau_right = self.read_torques(Side::Right);
        let (slip_r, turn_r) = self.read_slip(Side::Right);
        let (slip_l, turn_l) = self.read_slip(Side::Left);
        Sensors {
            t: self.time,
            q: [q_right, q_left],
            tau: [tau_right, tau_left],
            tactile: [self.engine.pad_force(0), self.engine.pad_force(1)],
            gripped: [self.engine.gripped(0), self.engine.gripped(1)],
            slip: [slip_r, slip_l],
            slip_angle: [turn_r, turn_l],
            saturated: [self.arms[0].saturated, self.arms[1].saturated],
        }
    }

    /// The snapshot before the first step: the encoders, and nothing yet
    /// on the torque sensors and pads (no physics step has run). Draws no
    /// noise.
    pub fn initial_sensors(&self) -> Sensors {
        Sensors {
            t: self.time,
            q: [
                self.joint_angles(Side::Right),
                self.joint_angles(Side::Left),
            ],
            ..Sensors::default()
        }
    }

    /// What the robot cannot sense: the box pose, the grip wrenches and
    /// grasp points, the internal wrench and what the links touch.
    pub fn truth(&self) -> Truth {
        let (box_position, box_rotation) = self.engine.box_pose();
        let wrench = [0, 1].map(|k| self.engine.grip_wrench(k));
        let grip_force = wrench.map(|w| w.0);
        let grip_moment = wrench.map(|w| w.1);
        let grasp_point = [0, 1].map(|k| self.engine.grasp_point(k));
        let w = [0, 1].map(|k| Wrench::new(grip_force[k], grip_moment[k]));
        let split = GraspSplit::of(&w, grasp_point);
        Truth {
            t: self.time,
            box_position,
            box_rotation,
            grip_force,
            grip_moment,
            grasp_point,
            internal: split.internal_force,
            internal_moment: split.internal_moment,
            contact: [self.engine.contacts(0), self.engine.contacts(1)],
        }
    }

    /// What one arm's links touch now ([`CONTACT_TABLE`], [`CONTACT_BOX`],
    /// [`CONTACT_OTHER_ARM`] bits; for the tests: [`World::truth`] has it).
    #[cfg(test)]
    pub fn contacts(&self, side: Side) -> u8 {
        self.engine.contacts(arm_index(side))
    }

    /// The box pose: centre in the robot frame and rotation.
    pub fn box_pose(&self) -> (Vec3, Mat3) {
        self.engine.box_pose()
    }
}

impl RapierEngine {
    /// The tactile signal of an arm's pad, newtons: the normal contact force
    /// between pad and box over the last step while the vise is open, the
    /// clamping force plus the pad's normal load while it is closed.
    pub(super) fn pad_signal(&self, k: usize) -> f64 {
        let side = super::rapier::side_of(k);
        if self.grips[k].is_some() {
            let (f, _) = self.grip_wrench_local(side);
            // The pad faces the box along -x (right hand) or +x (left).
            let push = match side {
                Side::Right => -f.x,
                Side::Left => f.x,
            };
            return (self.grip_cfg.clamp_force + push).max(0.0);
        }
        let pad = self.arms[k].pad;
        self.physics
            .narrow_phase
            .contact_pair(pad, self.box_collider)
            .map_or(0.0, |p| p.total_impulse_magnitude())
            / self.physics.integration_parameters.dt
    }

    /// The moment one hand's vise applies on the box (robot frame), about
    /// its grasp point ([`RapierEngine::grasp_point_of`]), newton metres;
    /// zero when not gripped.
    ///
    /// The grip joint's linear impulses act at its anchor on the box and
    /// its angular ones are pure torques about the axes of the hand's grip
    /// frame, so this is the torque part of the joint's wrench turned into
    /// the robot frame the way [`RapierEngine::grip_force`] turns the force.
    pub(super) fn grip_moment(&self, side: Side) -> Vec3 {
        let Some(j) = self.grip_joint(side) else {
            return Vec3::zeros();
        };
        let p1 = *self.physics.bodies[j.body1()].position() * j.data.local_frame1;
        let (_, m) = self.grip_wrench_local(side);
        nm(&p1.rotation) * m
    }

    /// One hand's grasp point, robot frame, metres: the grip joint's anchor
    /// on the box while the vise is closed (where rapier applies the
    /// joint's force), the hand's prehension point while it is open.
    pub(super) fn grasp_point_of(&self, k: usize) -> Vec3 {
        if let Some(j) = self.grip_joint(super::rapier::side_of(k)) {
            let p2 = *self.physics.bodies[j.body2()].position() * j.data.local_frame2;
            return nv(p2.translation);
        }
        let a = &self.arms[k];
        let hand = *self.physics.bodies[a.bodies[6]].position();
        nv((hand * Pose::from_translation(a.prehension)).translation)
    }

    /// The grip joint of one hand's closed vise.
    fn grip_joint(&self, side: Side) -> Option<&ImpulseJoint> {
        let g = self.grips[arm_index(side)]?;
        self.physics.impulse_joints.get(g.joint)
    }

    /// What arm `k`'s links touch now ([`CONTACT_TABLE`], [`CONTACT_BOX`],
    /// [`CONTACT_OTHER_ARM`] bits).
    pub(super) fn link_contacts(&self, k: usize) -> u8 {
        let other = &self.arms[1 - k];
        let mut bits = 0;
        for &c in &self.arms[k].links {
            for pair in self.physics.narrow_phase.contact_pairs_with(c) {
                if !pair.has_any_active_contact() {
                    continue;
                }
                let o = if pair.collider1 == c {
                    pair.collider2
                } else {
                    pair.collider1
                };
                if o == self.table {
                    bits |= CONTACT_TABLE;
                } else if o == self.box_collider {
                    bits |= CONTACT_BOX;
                } else if other.links.contains(&o) || o == other.pad {
                    bits |= CONTACT_OTHER_ARM;
                }
            }
        }
        bits
    }
}

#[cfg(test)]
mod tests {
    //! The sensors' errors are applied: torque readings with their gain
    //! error, bias, noise and quantisation; encoders with their offset and
    //! quantisation.
    use super::super::tests::{POSTURES, held};
    use crate::config::TransferConfig;
    use melarm_core::{Joints, Side};

    #[test]
    fn noisy_biased_quantised_readings() {
        let mut cfg = TransferConfig::ideal();
        cfg.sensors.torque_noise = 0.5;
        cfg.sensors.torque_quantum = 0.1;
        cfg.sensors.torque_bias = 2.0;
        cfg.sensors.torque_gain_error = 0.05;
        let q = Joints::from(POSTURES[0]);
        let mut w = held(&cfg, &q, 0.5);
        let truth = w.transmitted_torques(Side::Left);
        let e = w.arms[1].errors;
        let n = 400;
        let mut mean = Joints::zeros();
        for _ in 0..n {
            let r = w.read_torques(Side::Left);
            for v in r.iter() {
                // Quantised to multiples of 0.1 N m.
                assert!(((v / 0.1) - (v / 0.1).round()).abs() < 1e-6);
            }
            mean += r / n as f64;
        }
        let expected =
            Joints::from_fn(|i, _| truth[i] * (1.0 + e.torque_gain[i]) + e.torque_bias[i]);
        // 4 sigma of a mean of 400 readings, plus half a quantum.
        assert!(
            (mean - expected).amax() < 0.1 + 0.05,
            "{:?}",
            mean - expected
        );
        // The errors are really there.
        assert!(e.torque_bias.amax() > 0.1 && e.torque_gain.amax() > 1e-3);
    }

    #[test]
    fn the_zero_drift_grows_like_the_root_of_time_at_any_rate() {
        use super::drift_step;
        use rand::SeedableRng;
        use rand_chacha::ChaCha8Rng;
        // 600 walks of 7 sensors, sigma 0.02 N m/sqrt(s): the spread at
        // 1 s and 4 s is sigma sqrt(t) (within 6 %, about 4 standard
        // errors of 4200 samples), at 120 and 480 readings a second.
        let sigma = 0.02;
        for rate in [120.0, 480.0] {
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let mut var = [0.0; 2];
            let n = 600;
            for _ in 0..n {
                let mut b = Joints::zeros();
                let mut t = 0.0;
                for (k, end) in [1.0, 4.0].into_iter().enumerate() {
                    while t < end - 1e-9 {
                        drift_step(&mut b, sigma, 1.0 / rate, &mut rng);
                        t += 1.0 / rate;
                    }
                    var[k] += b.norm_squared() / (7 * n) as f64;
                }
            }
            for (k, t) in [1.0f64, 4.0].into_iter().enumerate() {
                let sd = var[k].sqrt();
                let expected = sigma * t.sqrt();
                assert!((sd / expected - 1.0).abs() < 0.06, "{rate} Hz, {t} s: {sd}");
            }
        }
    }

    #[test]
    fn the_readings_drift_from_their_own_stream() {
        // Two worlds alike but for the drift: the readings part by the
        // drift alone, which has moved after a second of sensing.
        let q = Joints::from(POSTURES[0]);
        let cfg = TransferConfig::ideal();
        let mut drifting = cfg;
        drifting.sensors.torque_drift = 0.05;
        let mut a = held(&cfg, &q, 0.0);
        let mut b = held(&drifting, &q, 0.0);
        let mut last = (Joints::zeros(), Joints::zeros());
        while a.time < 1.0 {
            for _ in 0..4 {
                a.step().unwrap();
                b.step().unwrap();
            }
            last = (a.sense().tau[1], b.sense().tau[1]);
        }
        let d = last.1 - last.0;
        assert!(d.amax() > 1e-3 && d.amax() < 0.5, "{d:?}");
        assert!((d - b.drift[1]).amax() < 1e-9, "{d:?}");
    }

    #[test]
    fn encoders_read_offset_and_quantised_angles() {
        let mut cfg = TransferConfig::ideal();
        cfg.sensors.encoder_offset = 1e-3;
        cfg.sensors.encoder_quantum = 1e-4;
        let q = Joints::from(POSTURES[1]);
        let mut w = held(&cfg, &q, 0.0);
        w.set_target(Side::Right, &q);
        while w.time < 1.0 {
            w.step().unwrap();
        }
        let e = w.arms[0].errors.encoder_offset;
        let read = w.joint_angles(Side::Right);
        let truth = w.true_angles(Side::Right);
        for i in 0..7 {
            assert!(((read[i] / 1e-4) - (read[i] / 1e-4).round()).abs() < 1e-6);
            assert!((read[i] - truth[i] - e[i]).abs() <= 0.5e-4 + 1e-12);
        }
        // The servo closes its loop on the encoder: it holds the *reading*
        // at the command, so the true posture is off by the offset.
        assert!((truth + e - q).amax() < 2e-5, "{:?}", truth + e - q);
    }
}
