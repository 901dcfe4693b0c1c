//! The world: a torso and two 7-joint arms with series-elastic,
//! torque-limited servos, vise hands that hold the box by friction, a
//! table and a box; and the sensors on top of it.
//!
//! It is split at the plant boundary ([`crate::Engine`]): the [`World`]
//! is melarm's side (the servo law with its ramps, actuator lag,
//! feed-forward and saturation; the sensors' error models; the ground
//! truth's assembly; the time and every random stream), and it drives an
//! engine that moves the bodies: [`RapierEngine`], the rapier3d one, or
//! a caller's own. Out to the engine go each joint's drive for the coming
//! step, the push on the box, closing and opening the vises; back come the
//! joints' true state, the pads' raw force, the vises' permanent slide,
//! the grip wrenches, the grasp points, the box pose and what the links
//! touch. So every engine gets the same sensor noise from the same seed.
//!
//! This module holds the [`World`] and its arms' state, builds it and ties
//! the parts together; each part, by job, is a module of its own:
//! - [`rapier`]: the [`RapierEngine`] and its [`crate::Engine`] methods;
//! - [`build`]: how the rapier arms are built (their multibody joints,
//!   bodies and colliders), the collision groups, the table and the box;
//! - [`servo`]: the servos' targets, slew, feed-forward and torque limits,
//!   the physics step, and how rapier applies the drives;
//! - [`grip`]: the vises in rapier, their elasto-plastic friction, the
//!   slip sensors and the grip force;
//! - [`sense`]: the sensors with their errors (encoders, torque sensors,
//!   tactile pads), the ground truth, and (rapier) what the links touch.
//!
//! The model of the rig the world is built from (link radii, pads,
//! friction, the table, the arm models) is [`crate::rig`]'s.

mod build;
mod grip;
mod rapier;
mod sense;
mod servo;

use melarm_core::{Arm, Joints, Mat3, Side, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Normal;
use rapier3d_f64::prelude::*;

use crate::config::{GripConfig, TransferConfig};
use crate::engine::Engine;
use crate::error::SimError;
use crate::rig::{believed_models, sim_arm_model};
use build::lag_gain;
use sense::{SensorErrors, draw_errors, torque_noise};

pub use rapier::RapierEngine;
pub use sense::{CONTACT_BOX, CONTACT_OTHER_ARM, CONTACT_TABLE};

/// Multibody joint coordinate of a revolute joint's angle (the angular x
/// axis of its frame).
const REVOLUTE_DOF: usize = 3;

/// nalgebra to glam.
#[inline]
pub(crate) fn gv(v: &Vec3) -> Vector {
    Vector::new(v.x, v.y, v.z)
}
/// glam to nalgebra.
#[inline]
pub(crate) fn nv(v: Vector) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}
/// A rapier rotation as a nalgebra matrix.
pub(crate) fn nm(r: &Rotation) -> Mat3 {
    let m = Matrix::from_quat(*r);
    Mat3::from_columns(&[nv(m.x_axis), nv(m.y_axis), nv(m.z_axis)])
}

/// One arm's servo state (melarm's side of the boundary).
#[derive(Debug, Clone)]
pub(crate) struct ArmRig {
    /// The core model matching the built arm (see
    /// [`crate::rig::sim_arm_model`]).
    pub model: Arm,
    /// The arm's controller's model of itself ([`believed_models`]).
    pub believed: Arm,
    /// The servo's current (slewed, clamped) command, radians.
    pub command: Joints,
    /// The command's rate over the last step, rad/s.
    pub command_rate: Joints,
    /// The command as the actuator follows it (through its first-order
    /// lag), radians: the spring's setpoint before the encoder offset.
    pub setpoint: Joints,
    /// The feed-forward torque as the actuator delivers it (through the
    /// same lag), N m.
    pub feed_forward: Joints,
    /// Each actuator's lag gain per physics step (1: no lag).
    pub lag_alpha: [f64; 7],
    /// Where the servo is heading, radians (clamped to the limits).
    pub target: Joints,
    /// Servo stiffness, N m/rad.
    pub stiffness: [f64; 7],
    /// Servo damping, N m s/rad.
    pub damping: [f64; 7],
    /// Actuator torque limits, N m.
    pub torque_limit: [f64; 7],
    /// Whether each joint's actuator was saturated in the last step.
    pub saturated: [bool; 7],
    /// The spring rest points of the last step, radians.
    rest: Joints,
    /// The torque of each saturated actuator over the last step, applied
    /// as a constant torque with the spring off, in the joint's positive
    /// sense, N m (0 where not saturated).
    applied: Joints,
    /// Speed of the ramp to the current target, rad/s.
    ramp_rate: Joints,
    /// How much longer the ramp to the current target waits before it
    /// starts, seconds (the control-rate jitter).
    ramp_delay: f64,
    /// Force the box is expected to apply on the prehension point (shoulder
    /// frame of this arm), fed forward with gravity, newtons.
    pub expected_load: Vec3,
    errors: SensorErrors,
}

impl ArmRig {
    /// One arm's servos at home, set from `cfg`, its sensor errors drawn
    /// from `rng`.
    fn new(side: Side, cfg: &TransferConfig, believed: Arm, rng: &mut ChaCha8Rng) -> ArmRig {
        let zero = Joints::zeros();
        let stiffness = cfg.servo.stiffness;
        let damping = stiffness.map(|k| k * cfg.servo.damping_time);
        let lag_alpha = cfg
            .servo
            .actuator_lag
            .map(|tau| lag_gain(tau, cfg.physics.dt));
        ArmRig {
            model: sim_arm_model(side),
            believed,
            command: zero,
            command_rate: zero,
            setpoint: zero,
            feed_forward: zero,
            lag_alpha,
            target: zero,
            stiffness,
            damping,
            torque_limit: cfg.servo.torque_limit,
            saturated: [false; 7],
            rest: zero,
            applied: zero,
            ramp_rate: zero,
            ramp_delay: 0.0,
            expected_load: Vec3::zeros(),
            errors: draw_errors(cfg, rng),
        }
    }
}

/// One closed vise in rapier and its friction element's state (see
/// [`grip`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Grip {
    joint: ImpulseJointHandle,
    /// How far the grip point (the joint's anchor on the box) has slid on
    /// the pad since the vise closed, along the pad's two tangential axes
    /// (the hand's grip frame y and z), metres.
    slid: [f64; 2],
    /// How far it has turned about the pad's normal since the vise
    /// closed, radians.
    turned: f64,
}

/// The simulated world: melarm's side of the plant boundary, driving the
/// engine `E`.
pub(crate) struct World<E: Engine = RapierEngine> {
    /// The physics.
    pub engine: E,
    /// `[right, left]`.
    pub arms: [ArmRig; 2],
    /// Simulated time, seconds.
    pub time: f64,
    /// The physics step, seconds.
    dt: f64,
    grip_cfg: GripConfig,
    feed_forward: bool,
    interpolation: f64,
    /// How late the next targets set for each arm start to be applied,
    /// seconds (the control-rate jitter), `[right, left]`.
    pub command_delay: [f64; 2],
    noise: Option<Normal<f64>>,
    quantum: f64,
    encoder_quantum: f64,
    /// Noise streams of the torque sensors, `[right, left]`.
    rng: [ChaCha8Rng; 2],
    /// Noise stream of the slip sensors (both pads).
    slip_rng: ChaCha8Rng,
    /// The torque sensors' zero drift so far, `[right, left]`, N m.
    drift: [Joints; 2],
    /// Its random-walk intensity, N m/sqrt(s) (0: none).
    drift_rate: f64,
    /// When the drift was last moved on, seconds.
    drift_time: f64,
    /// The drift's own stream.
    drift_rng: ChaCha8Rng,
}

impl World {
    /// Builds the world of `cfg` on rapier: arms at home (hanging), the
    /// box resting on the table at `layout.box_start`, nothing gripped.
    ///
    /// # Errors
    /// As [`RapierEngine::new`] and [`World::with_engine`].
    pub fn new(cfg: &TransferConfig) -> Result<World, SimError> {
        World::with_engine(cfg, RapierEngine::new(cfg)?)
    }
}

impl<E: Engine> World<E> {
    /// The world of `cfg` on `engine`, which must hold the scene of `cfg`
    /// as freshly built: arms at home (hanging), the box resting on the
    /// table at `layout.box_start`, nothing gripped.
    ///
    /// # Errors
    /// [`SimError::Core`] if a core model cannot be built, or
    /// [`SimError::InvalidParameter`] for a bad noise setting.
    pub fn with_engine(cfg: &TransferConfig, engine: E) -> Result<World<E>, SimError> {
        let believed = believed_models(cfg)?;
        // The right arm's errors first, then the left's, from one stream.
        let mut rng_err = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0004);
        let right = ArmRig::new(Side::Right, cfg, believed[0], &mut rng_err);
        let left = ArmRig::new(Side::Left, cfg, believed[1], &mut rng_err);
        let noise = torque_noise(cfg.sensors.torque_noise)?;
        Ok(World {
            engine,
            arms: [right, left],
            time: 0.0,
            dt: cfg.physics.dt,
            grip_cfg: cfg.grip,
            feed_forward: cfg.servo.feed_forward,
            interpolation: 1.0 / cfg.rates.master,
            command_delay: [0.0; 2],
            noise,
            quantum: cfg.sensors.torque_quantum,
            encoder_quantum: cfg.sensors.encoder_quantum,
            // Each arm's sensor noise has its own stream so that other draws
            // (the calibration direction, the other arm's readings) do not
            // shift it.
            rng: [
                ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0002),
                ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0001),
            ],
            // Its own stream: the slip sensors' draws shift no other.
            slip_rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_5119),
            drift: [Joints::zeros(); 2],
            drift_rate: cfg.sensors.torque_drift,
            drift_time: 0.0,
            drift_rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0010),
        })
    }

    /// Sets the external force on the box's centre for the coming physics
    /// steps (robot frame, newtons; zero: none), replacing the last one.
    pub fn push_box(&mut self, force: [f64; 3]) {
        self.engine.push_box(force);
    }
}

#[cfg(test)]
mod tests {
    //! What the world's tests share: two postures, and a world holding one.
    use super::*;

    /// Two postures inside every range, both arms.
    pub(super) const POSTURES: [[f64; 7]; 2] = [
        [0.5, -0.3, 0.4, 0.6, -0.4, -0.3, 0.15],
        [-0.07, -0.06, 0.70, 0.82, -0.56, -0.44, 0.19],
    ];

    /// The world of `cfg` with both arms placed at `q` and held there for
    /// `seconds`.
    pub(super) fn held(cfg: &TransferConfig, q: &Joints, seconds: f64) -> World {
        let mut w = World::new(cfg).expect("world");
        w.place_arm(Side::Right, q);
        w.place_arm(Side::Left, q);
        while w.time < seconds {
            w.step().unwrap();
        }
        w
    }
}
