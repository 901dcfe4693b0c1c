//! The plant boundary: what melarm asks of a physics engine and what it
//! reads back.
//!
//! Everything that is robot rather than physics stays on melarm's side of
//! this trait: the servo law (the command ramps and slew, the actuators'
//! first-order lag, the feed-forward from the believed models, the
//! saturation decision), the sensors' error models (encoder offsets,
//! torque bias and gain, noise, quantisation, drift, the slip sensors'
//! noise and resolution), the time and every random stream. An engine
//! only moves the bodies: so every engine gets the same noise from the
//! same seed, and the controllers cannot tell one engine from another
//! but by its physics.
//!
//! Across the boundary go, out to the engine, each joint's drive for the
//! coming step ([`JointDrive`]), the push on the box, closing and opening
//! the vises; and, back in, the joints' true state, the pads' raw tactile
//! signal, the vises' permanent slide, the grip wrenches, the grasp
//! points, the box pose and what the links touch.
//!
//! [`crate::RapierEngine`] is the engine the simulator is built on; a
//! caller's own runs a transfer through [`crate::Transfer::with_engine`].
//!
//! # Calls per physics step
//! Per physics step, a [`crate::Transfer`] calls, in this order:
//! [`Engine::push_box`] once (only when the configuration has pushes),
//! then for each arm (right, then left) [`Engine::joint_state`] once and
//! [`Engine::drive`] once, then [`Engine::step`] once. On a sensing tick
//! (every few steps, `rates.sensing`) it then reads, in order:
//! [`Engine::joint_state`] (twice per arm: encoders, then torque sensors),
//! [`Engine::gripped`], [`Engine::slide`], [`Engine::pad_force`] (each
//! once or twice per arm), and the truth: [`Engine::box_pose`],
//! [`Engine::grip_wrench`], [`Engine::grasp_point`] and
//! [`Engine::contacts`]. The phase logic may call [`Engine::grip`],
//! [`Engine::release`], [`Engine::joint_state`] and [`Engine::box_pose`]
//! between steps. Every reading is of the state after the last
//! [`Engine::step`]: an engine may compute them all once per step and
//! serve them from a cache.

use melarm_core::{Joints, Mat3, Vec3};

use crate::error::SimError;

/// What a servo asks of one joint's actuator over the coming physics step.
///
/// The engine applies `stiffness * (rest - q) - damping * qdot + torque`
/// on the joint (and its opposite on the joint's parent body), plus the
/// joint's own friction, which the engine models itself. Rapier applies
/// the spring and the damper implicitly; an engine should too, since the
/// servos' stiffness (1e5 N m/rad) is far past an explicit spring's
/// stability limit at the default rate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointDrive {
    /// Spring stiffness, N m/rad (0 for a saturated actuator: spring off).
    pub stiffness: f64,
    /// The servo's damping, N m s/rad (without the joint's own viscous
    /// friction, which the engine models itself; 0 for a saturated
    /// actuator).
    pub damping: f64,
    /// The spring's rest point, radians (true joint angle; 0 when the
    /// spring is off).
    pub rest: f64,
    /// A constant torque in the joint's positive sense, N m (the saturated
    /// actuator's limit; 0 otherwise).
    pub torque: f64,
}

/// A physics engine standing in for the plant: two 7-joint arms, the vises
/// on their hands, the table and the box of one [`crate::TransferConfig`].
///
/// `arm` is 0 for the right arm, 1 for the left. Joint angles are the true
/// angles (the paper's `t_i`, no encoder error), in the robot frame's sense
/// of each joint as [`melarm_core`] defines it; vectors are in the robot
/// frame (z up), SI units. See the module docs for what is called when.
pub trait Engine: Send {
    /// The engine's name, as the summary records it (`"rapier"`).
    fn name(&self) -> &'static str;

    /// Puts an arm at rest at posture `q` (true angles, radians): for the
    /// start of a run, before any step.
    fn place_arm(&mut self, arm: usize, q: &Joints);

    /// The true angle (radians) and rate (rad/s) of joints 1..7.
    fn joint_state(&self, arm: usize) -> [(f64, f64); 7];

    /// Sets the arm's actuators for the coming step (joints 1..7); they
    /// hold until the next call.
    fn drive(&mut self, arm: usize, drive: &[JointDrive; 7]);

    /// Sets the external force on the box's centre for the coming steps
    /// (newtons; zero: none), replacing the last one.
    fn push_box(&mut self, force: [f64; 3]);

    /// One physics step of the configuration's `physics.dt`.
    ///
    /// # Errors
    /// [`SimError::Engine`] when the engine fails (the run stops with the
    /// error); never for a physical outcome, however bad.
    fn step(&mut self) -> Result<(), SimError>;

    /// Closes the arm's vise on the box where its hand is now (a no-op if
    /// it is closed).
    fn grip(&mut self, arm: usize);

    /// Opens both vises.
    fn release(&mut self);

    /// Whether the arm's vise is closed.
    fn gripped(&self, arm: usize) -> bool;

    /// The true permanent slide of the box on the arm's pad since its vise
    /// closed, along the pad's two tangential axes (metres), and its turn
    /// about the pad's normal (radians); zeros while the vise is open.
    fn slide(&self, arm: usize) -> ([f64; 2], f64);

    /// The raw tactile signal of the arm's pad, newtons, without any
    /// sensor error: the normal contact force between pad and box over the
    /// last step while the vise is open, the clamping force plus the pad's
    /// normal load while it is closed.
    fn pad_force(&self, arm: usize) -> f64;

    /// The force (newtons) and the moment about the grasp point (newton
    /// metres) the arm's hand applies on the box through its vise, robot
    /// frame; zeros while the vise is open.
    fn grip_wrench(&self, arm: usize) -> (Vec3, Vec3);

    /// The arm's grasp point, robot frame, metres: where the vise's force
    /// acts on the box while it is closed, the hand's prehension point
    /// while it is open.
    fn grasp_point(&self, arm: usize) -> Vec3;

    /// The box pose: its centre (robot frame, metres) and its rotation.
    fn box_pose(&self) -> (Vec3, Mat3);

    /// What the arm's links touch now: [`crate::CONTACT_TABLE`],
    /// [`crate::CONTACT_BOX`], [`crate::CONTACT_OTHER_ARM`] bits.
    fn contacts(&self, arm: usize) -> u8;
}

impl<E: Engine + ?Sized> Engine for Box<E> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn place_arm(&mut self, arm: usize, q: &Joints) {
        (**self).place_arm(arm, q);
    }
    fn joint_state(&self, arm: usize) -> [(f64, f64); 7] {
        (**self).joint_state(arm)
    }
    fn drive(&mut self, arm: usize, drive: &[JointDrive; 7]) {
        (**self).drive(arm, drive);
    }
    fn push_box(&mut self, force: [f64; 3]) {
        (**self).push_box(force);
    }
    fn step(&mut self) -> Result<(), SimError> {
        (**self).step()
    }
    fn grip(&mut self, arm: usize) {
        (**self).grip(arm);
    }
    fn release(&mut self) {
        (**self).release();
    }
    fn gripped(&self, arm: usize) -> bool {
        (**self).gripped(arm)
    }
    fn slide(&self, arm: usize) -> ([f64; 2], f64) {
        (**self).slide(arm)
    }
    fn pad_force(&self, arm: usize) -> f64 {
        (**self).pad_force(arm)
    }
    fn grip_wrench(&self, arm: usize) -> (Vec3, Vec3) {
        (**self).grip_wrench(arm)
    }
    fn grasp_point(&self, arm: usize) -> Vec3 {
        (**self).grasp_point(arm)
    }
    fn box_pose(&self) -> (Vec3, Mat3) {
        (**self).box_pose()
    }
    fn contacts(&self, arm: usize) -> u8 {
        (**self).contacts(arm)
    }
}
