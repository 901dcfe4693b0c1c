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
//! Every physics step a [`crate::Transfer`] calls, in this order:
//! [`Engine::push_box`] once (only once the configuration has a push),
//! then for the right arm and then the left [`Engine::joint_state`] once
//! (the servo law's feedback) and [`Engine::drive`] once, then
//! [`Engine::step`] once. On a sensing tick (every `1 / (physics.dt *
//! rates.sensing)`-th step: every 4th by default) it then reads, per arm,
//! [`Engine::joint_state`] twice (encoders, torque sensors),
//! [`Engine::gripped`] twice, [`Engine::slide`] once while the vise is
//! closed, [`Engine::pad_force`] once, and for the ground truth
//! [`Engine::grip_wrench`], [`Engine::grasp_point`] and
//! [`Engine::contacts`] once, and [`Engine::box_pose`] once. The phase
//! logic adds a few reads between steps ([`Engine::joint_state`] while it
//! waits for the servos to settle, [`Engine::box_pose`] for the goal
//! error) and calls [`Engine::grip`] (each arm once), [`Engine::release`]
//! (once) and, before the first step, [`Engine::place_arm`] (each arm
//! once). A default run of 5402 steps made 16665 `joint_state` calls,
//! 10804 `drive`s, 5402 `step`s, 5400 `gripped`, 2700 `pad_force`, 2702
//! each of `grip_wrench`, `grasp_point` and `contacts`, and 1353
//! `box_pose`. Every reading is of the state after the last
//! [`Engine::step`] (or [`Engine::place_arm`], [`Engine::grip`],
//! [`Engine::release`]): an engine may compute them once and serve them
//! from a cache until the next of those calls.

use std::sync::RwLock;

use melarm_core::{Joints, Mat3, Vec3};

use crate::config::{EngineKind, TransferConfig};
use crate::error::SimError;

/// Builds an engine for a configuration: what [`register_engine`] takes.
pub type EngineFactory = fn(&TransferConfig) -> Result<Box<dyn Engine>, SimError>;

/// The engines registered from outside the crate, by kind.
static FACTORIES: RwLock<Vec<(EngineKind, EngineFactory)>> = RwLock::new(Vec::new());

/// Registers the constructor of an engine that lives outside this crate,
/// for the runs whose [`TransferConfig::engine`] is `kind`: the Python
/// bindings register MuJoCo when they are imported. A later registration
/// of the same kind replaces the earlier one. [`EngineKind::Rapier`] is
/// built in and cannot be replaced (registering it does nothing).
pub fn register_engine(kind: EngineKind, factory: EngineFactory) {
    if kind == EngineKind::Rapier {
        return;
    }
    // A poisoned lock only means a registration panicked half way; the
    // list itself is always whole.
    let mut list = FACTORIES.write().unwrap_or_else(|p| p.into_inner());
    list.retain(|(k, _)| *k != kind);
    list.push((kind, factory));
}

/// The engine of `cfg.engine` built for `cfg`: rapier, or a registered one.
///
/// # Errors
/// [`SimError::EngineUnavailable`] for an engine nobody has registered
/// here; the registered constructor's own errors.
pub fn build_engine(cfg: &TransferConfig) -> Result<Box<dyn Engine>, SimError> {
    if cfg.engine == EngineKind::Rapier {
        return Ok(Box::new(crate::RapierEngine::new(cfg)?));
    }
    let factory = FACTORIES
        .read()
        .unwrap_or_else(|p| p.into_inner())
        .iter()
        .find(|(k, _)| *k == cfg.engine)
        .map(|(_, f)| *f);
    match factory {
        Some(f) => f(cfg),
        None => Err(SimError::EngineUnavailable {
            engine: cfg.engine.name(),
            reason: "it runs from Python: pip install 'melarm[mujoco]', then \
                     melarm.simulate_transfer(engine=\"mujoco\") or python -m melarm transfer \
                     --engine mujoco"
                .to_string(),
        }),
    }
}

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

    /// The torque each of the arm's actuators applied over the last step,
    /// in the joint's positive sense, N m, when the engine knows it better
    /// than the drive's force at the end of the step; `None` (the default)
    /// reads that force, `stiffness * (rest - q) - damping * qdot + torque`
    /// at the step's end.
    ///
    /// An implicit integrator (rapier's) applies exactly the end-of-step
    /// force. An engine that integrates the spring explicitly in sub-steps
    /// (MuJoCo) applies it at each sub-step's start, where the joint
    /// stood: a joint moving at `v` then pulls `stiffness * v * dt` less at
    /// the step's end than it did at its start (17 N m on t3 at 0.08
    /// rad/s), so the torque sensor must read the mean over the sub-steps.
    fn actuator_torques(&self, arm: usize) -> Option<[f64; 7]> {
        let _ = arm;
        None
    }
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
    fn actuator_torques(&self, arm: usize) -> Option<[f64; 7]> {
        (**self).actuator_torques(arm)
    }
}

#[cfg(test)]
mod tests {
    //! The boundary holds: a transfer on an engine that only forwards to
    //! rapier through the trait (and counts the calls) is the transfer of
    //! [`crate::Transfer::new`], bit for bit, with a push that makes the
    //! box slide in the hands; and the calls per physics step are those
    //! the module docs list.
    use std::sync::{Arc, Mutex};

    use super::*;
    use crate::{Phase, RapierEngine, Transfer, TransferConfig, TransferOutcome};

    /// How often each method was called.
    #[derive(Debug, Default, Clone, Copy)]
    struct Calls {
        place_arm: u64,
        joint_state: u64,
        drive: u64,
        push_box: u64,
        step: u64,
        grip: u64,
        release: u64,
        gripped: u64,
        slide: u64,
        pad_force: u64,
        grip_wrench: u64,
        grasp_point: u64,
        box_pose: u64,
        contacts: u64,
    }

    /// Rapier behind the trait, counting.
    struct Counting {
        inner: RapierEngine,
        calls: Arc<Mutex<Calls>>,
    }

    impl Counting {
        fn count(&self, f: impl FnOnce(&mut Calls)) {
            f(&mut self.calls.lock().unwrap());
        }
    }

    impl Engine for Counting {
        fn name(&self) -> &'static str {
            self.inner.name()
        }
        fn place_arm(&mut self, arm: usize, q: &Joints) {
            self.count(|c| c.place_arm += 1);
            self.inner.place_arm(arm, q);
        }
        fn joint_state(&self, arm: usize) -> [(f64, f64); 7] {
            self.count(|c| c.joint_state += 1);
            self.inner.joint_state(arm)
        }
        fn drive(&mut self, arm: usize, drive: &[JointDrive; 7]) {
            self.count(|c| c.drive += 1);
            self.inner.drive(arm, drive);
        }
        fn push_box(&mut self, force: [f64; 3]) {
            self.count(|c| c.push_box += 1);
            self.inner.push_box(force);
        }
        fn step(&mut self) -> Result<(), SimError> {
            self.count(|c| c.step += 1);
            self.inner.step()
        }
        fn grip(&mut self, arm: usize) {
            self.count(|c| c.grip += 1);
            self.inner.grip(arm);
        }
        fn release(&mut self) {
            self.count(|c| c.release += 1);
            self.inner.release();
        }
        fn gripped(&self, arm: usize) -> bool {
            self.count(|c| c.gripped += 1);
            self.inner.gripped(arm)
        }
        fn slide(&self, arm: usize) -> ([f64; 2], f64) {
            self.count(|c| c.slide += 1);
            self.inner.slide(arm)
        }
        fn pad_force(&self, arm: usize) -> f64 {
            self.count(|c| c.pad_force += 1);
            self.inner.pad_force(arm)
        }
        fn grip_wrench(&self, arm: usize) -> (Vec3, Vec3) {
            self.count(|c| c.grip_wrench += 1);
            self.inner.grip_wrench(arm)
        }
        fn grasp_point(&self, arm: usize) -> Vec3 {
            self.count(|c| c.grasp_point += 1);
            self.inner.grasp_point(arm)
        }
        fn box_pose(&self) -> (Vec3, Mat3) {
            self.count(|c| c.box_pose += 1);
            self.inner.box_pose()
        }
        fn contacts(&self, arm: usize) -> u8 {
            self.count(|c| c.contacts += 1);
            self.inner.contacts(arm)
        }
    }

    /// Runs `t` to the end with a 300 N downward push for 25 ms, a second
    /// into the carry (past what the vises hold: the box slides).
    fn pushed(mut t: Transfer) -> (TransferOutcome, u64) {
        while t.phase() < Phase::Transfer {
            t.step().unwrap();
        }
        let t0 = t.time() + 1.0;
        t.push(t0, t0 + 0.025, [0.0, 0.0, -300.0]).unwrap();
        while !t.step().unwrap().is_done() {}
        let steps = (t.time() / t.config().physics.dt).round() as u64;
        (t.into_outcome(), steps)
    }

    #[test]
    fn a_summary_without_an_engine_was_rapiers() {
        let s = Transfer::new(&TransferConfig::default()).unwrap().summary();
        let mut v = serde_json::to_value(&s).unwrap();
        assert_eq!(v["engine"], "rapier");
        v.as_object_mut().unwrap().remove("engine");
        let old: crate::TransferSummary = serde_json::from_value(v).unwrap();
        assert_eq!(old.engine, "rapier");
    }

    /// The summary without its wall-clock fields, as JSON.
    fn deterministic(o: &TransferOutcome) -> String {
        let mut v = serde_json::to_value(&o.summary).unwrap();
        let m = v.as_object_mut().unwrap();
        m.remove("wall_time_s");
        m.remove("real_time_factor");
        v.to_string()
    }

    #[test]
    fn a_transfer_through_the_trait_is_rapiers_bit_for_bit() {
        let cfg = TransferConfig::default();
        let calls = Arc::new(Mutex::new(Calls::default()));
        let engine = Counting {
            inner: RapierEngine::new(&cfg).unwrap(),
            calls: Arc::clone(&calls),
        };
        let (through, steps) = pushed(Transfer::with_engine(&cfg, None, Box::new(engine)).unwrap());
        let (direct, _) = pushed(Transfer::new(&cfg).unwrap());
        assert_eq!(through.summary.engine, "rapier");
        assert_eq!(deterministic(&through), deterministic(&direct));
        assert_eq!(through.log.names, direct.log.names);
        for (x, y) in through.log.columns.iter().zip(&direct.log.columns) {
            assert_eq!(x.len(), y.len());
            assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
        }
        // The push made the box slide: the slide crossed the boundary.
        let most = |name: &str| {
            let col = through.log.column(name).unwrap();
            col.iter().fold(0.0_f64, |m, v| m.max(*v))
        };
        assert!(most("slip_right").max(most("slip_left")) > 1e-3);
        let c = *calls.lock().unwrap();
        eprintln!(
            "{steps} physics steps, {} log rows: {c:?}",
            through.log.rows()
        );
        // Per physics step: one step, one drive per arm, the servo law's
        // joint state per arm; a push on every step once there is one.
        assert_eq!(c.step, steps);
        assert_eq!(c.drive, 2 * steps);
        assert!(c.push_box > 0 && c.push_box < steps);
        assert!(c.joint_state >= 2 * steps);
        assert_eq!((c.place_arm, c.grip, c.release), (2, 2, 1));
    }
}
