//! The rapier3d world: a torso and two 7-joint arms as reduced-coordinate
//! multibodies with series-elastic, torque-limited servos, vise hands that
//! hold the box by friction, colliders on every link, a table and a box;
//! and the sensors on top of it.
//!
//! # How an arm is built
//! Every arm is built in its home posture, all angles zero (hanging straight
//! down), where every body frame is parallel to the robot frame. Joint i's
//! axis and anchor come from melarm-core's [`joint_axes`] at that posture, in
//! the positive sense of the paper's angle (for the left arm, `-M j`), so
//! the multibody joint coordinate *is* the paper's `t_i` for both arms.
//!
//! Each arm is one multibody rooted at its own fixed torso body: joint
//! coordinates are the state, so the chain cannot separate and its
//! stiffness does not depend on how well an iterative solver converged.
//! (The first version built the arms from impulse joints; that chain was
//! softer the fewer solver passes it got per second, and the headline
//! internal force moved by a factor of two with the time step.) The three
//! joints at the shoulder (and the three at the wrist) meet at one point;
//! the intermediate bodies between them keep the masses of
//! [`crate::PhysicsConfig`], carved out of the adjacent links so that each
//! segment keeps Table 1's mass and centre of gravity ([`sim_arm_model`]).
//!
//! # Servos
//! Each joint is a series-elastic position servo: a spring of stiffness `k`
//! and a damper `d` between the joint and its setpoint, integrated
//! *implicitly* by rapier's multibody solver (`MultibodyJoint::set_spring`
//! and the multibody damping), so it is stable and rate-independent at any
//! stiffness. The actuator torque, in the joint's positive sense, is
//! `u = k (c - o - q) + d (c' - q') - ff`, with `c` the slewed command, `c'`
//! its rate, `o` the encoder offset (the servo closes its loop on the
//! encoder), and `ff` the gravity and expected-load torques of the arm's
//! *own believed model* fed forward. `u` saturates at the joint's torque
//! limit ([`crate::ServoConfig::torque_limit`]): the spring's rest point is
//! placed where it pulls with exactly the limit at the start of the step.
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
//! constraint that the sensor does not see.
//!
//! # The grip
//! A vise closes on the box wall with a bounded clamping force `N`
//! ([`crate::GripConfig`]); its two jaws hold the wall by Coulomb friction
//! `mu`. It is modelled as a compliant 6-axis joint between the hand's
//! prehension point and the box (the pads' rubber: spring and damper per
//! axis) whose force on every axis is capped by what friction can carry:
//! tangentially `2 mu N` in any direction (the two tangential caps follow
//! the direction of the last step's tangential force, so the limit is the
//! friction circle, not a square), in torsion about the wall's normal
//! `2 mu N r` (`r` the pad's mean friction radius), and about the two
//! in-plane axes `2 N h` (the jaws' pressure moving to the pad edge, `h` the
//! pad's half side). Along the normal the jaws are rigid stops. When the
//! load exceeds a cap, the joint's force stays at the cap and the box
//! slides or turns in the hand. A rapier contact would need the pads to
//! stay in contact under a force-limited vise, and its friction cone is
//! solved per contact point, approximately, by the same iterative solver
//! that made the impulse arms rate-dependent; the capped joint gives the
//! friction limit exactly and its slip directly.
//!
//! Slip is sensed, not read from ground truth: each pad carries a slip
//! sensor that measures how far the box has moved on the pad since the
//! vise closed (tangential distance and turn), the elastic deflection of
//! the rubber included (at most `2 mu N / k` at the friction limit).
//!
//! # Colliders
//! Every link carries a capsule: upper arm, forearm and hand. Links collide
//! with the table, with the other arm, and (upper arm and forearm) with the
//! box; the hand's contact with the box is its pads'. While a vise is
//! closed its pad stops colliding with the box, so that the load passes
//! through the grip alone. [`crate::Truth::contact`] reports, per arm, what
//! its links touch; the safety monitor fails a run when a touch persists
//! past a debounce.

use melarm_core::{
    Arm, ArmParams, Joints, Mat3, STANDARD_GRAVITY, Side, Vec3, external_torques, gravity_torques,
    joint_axes,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};
use rapier3d_f64::prelude::*;

use crate::config::{GripConfig, Layout, TransferConfig};
use crate::error::SimError;
use crate::sensors::{Sensors, Truth};

/// Radius of the links' capsules (and of their rod inertia), metres:
/// upper arm, forearm, hand.
pub(crate) const LINK_RADIUS: [f64; 3] = [0.08, 0.05, 0.03];
/// The hand's capsule stops this far short of the prehension point, metres,
/// so that it never reaches past the pad.
pub(crate) const HAND_CAPSULE_SHORT: f64 = 0.06;
/// Friction coefficient of the table's surface.
pub(crate) const TABLE_FRICTION: f64 = 0.5;
/// Friction coefficient of the box's faces against the table and links.
pub(crate) const BOX_FRICTION: f64 = 0.5;
/// Pad size: thickness (along the hand's x) and half side, metres.
pub(crate) const PAD_THICKNESS: f64 = 0.02;
/// Half side of the square pads, metres.
pub(crate) const PAD_HALF_SIDE: f64 = 0.05;
/// Mechanical stops sit this far outside Table 1's ranges, radians, so that
/// the servos (which clamp to the ranges) never lean on them in normal work.
const STOP_MARGIN: f64 = 0.05;
/// Multibody joint coordinate of a revolute joint's angle (the angular x
/// axis of its frame).
const REVOLUTE_DOF: usize = 3;

const GROUP_BOX: Group = Group::GROUP_1;
const GROUP_PAD: Group = Group::GROUP_2;
const GROUP_TABLE: Group = Group::GROUP_3;
const GROUP_RIGHT: Group = Group::GROUP_4;
const GROUP_LEFT: Group = Group::GROUP_5;
/// Upper arms and forearms (these touch the box; hands do not).
const GROUP_LINK: Group = Group::GROUP_6;

/// Bits of [`Truth::contact`]: what an arm's links touch.
pub const CONTACT_TABLE: u8 = 1;
/// The box, outside the pads.
pub const CONTACT_BOX: u8 = 2;
/// The other arm.
pub const CONTACT_OTHER_ARM: u8 = 4;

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

/// The core model of one arm as the simulation builds it.
///
/// The intermediate bodies' masses are carved out of the adjacent links
/// (shoulder bodies out of the upper arm, wrist bodies out of the forearm)
/// and the links' centres of mass moved so that each segment keeps Table 1's
/// total mass and its centre of gravity at the model's ratio. The core model
/// of the built arm is then exactly [`Arm::melarm`]; what the intermediate
/// bodies change is only the inertia, which statics does not see.
pub fn sim_arm_model(side: Side) -> Arm {
    Arm::melarm(side)
}

/// The arm models the robot's controllers believe, `[right, left]`: the
/// simulated arm ([`sim_arm_model`]) with every link length, mass and
/// centre-of-gravity ratio wrong by the configured relative model error
/// ([`crate::ModelError`]), each with a sign drawn from the seed (its own
/// stream, so other draws do not shift it). Feed-forward, IK and force
/// estimation all run on these; the physics runs the true arm.
///
/// # Errors
/// [`SimError::Core`] if the perturbed parameters are not a valid arm.
pub fn believed_models(cfg: &TransferConfig) -> Result<[Arm; 2], SimError> {
    let e = &cfg.model_error;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0003);
    let mut one = |side: Side| -> Result<Arm, SimError> {
        let mut p = ArmParams::melarm(side);
        let mut sign = || {
            let z: f64 = StandardNormal.sample(&mut rng);
            if z >= 0.0 { 1.0 } else { -1.0 }
        };
        for i in 0..3 {
            p.lengths[i] *= 1.0 + sign() * e.length;
            p.masses[i] *= 1.0 + sign() * e.mass;
            p.com_ratios[i] *= 1.0 + sign() * e.com;
        }
        Ok(Arm::new(p)?)
    };
    let right = one(Side::Right)?;
    let left = one(Side::Left)?;
    Ok([right, left])
}

/// Where the link body's own centre of mass must sit (fraction of its
/// length from the proximal joint) for the link plus `extra` kilograms at
/// its distal end (`at_end = true`) or at its proximal end to keep total
/// mass `m` with centre of gravity at `ratio`.
fn carved_ratio(m: f64, ratio: f64, extra: f64, at_end: bool) -> f64 {
    let end = if at_end { extra } else { 0.0 };
    (m * ratio - end) / (m - extra)
}

/// The fixed errors of one arm's sensors, drawn once from the seed.
#[derive(Debug, Clone, Copy, Default)]
struct SensorErrors {
    /// Encoder offsets, radians (reading = angle + offset).
    encoder_offset: Joints,
    /// Torque sensor bias, N m.
    torque_bias: Joints,
    /// Torque sensor relative gain error (reading = (1 + g) torque).
    torque_gain: Joints,
}

/// One arm in the world, with its servo state.
#[derive(Debug, Clone)]
pub(crate) struct ArmRig {
    /// The core model matching the built arm (see [`sim_arm_model`]).
    pub model: Arm,
    /// The arm's controller's model of itself ([`believed_models`]).
    pub believed: Arm,
    /// Bodies after joints 1..7 (the last is the hand).
    pub bodies: [RigidBodyHandle; 7],
    /// The fixed torso body the arm hangs from.
    pub torso: RigidBodyHandle,
    /// Joints 1..7.
    pub joints: [MultibodyJointHandle; 7],
    /// The tactile pad's collider.
    pub pad: ColliderHandle,
    /// The links' capsules: upper arm, forearm, hand.
    pub links: [ColliderHandle; 3],
    /// The hand's prehension point in the hand body's frame.
    pub prehension: Vector,
    /// The servo's current (slewed, clamped) command, radians.
    pub command: Joints,
    /// The command's rate over the last step, rad/s.
    pub command_rate: Joints,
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
    /// Force the box is expected to apply on the prehension point (shoulder
    /// frame of this arm), fed forward with gravity, newtons.
    pub expected_load: Vec3,
    errors: SensorErrors,
}

/// One closed vise.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Grip {
    joint: ImpulseJointHandle,
}

/// The simulated world.
pub(crate) struct World {
    /// The rapier state. Gravity is set along -z.
    pub physics: PhysicsWorld,
    /// `[right, left]`.
    pub arms: [ArmRig; 2],
    /// The box.
    pub box_body: RigidBodyHandle,
    /// The box's collider.
    pub box_collider: ColliderHandle,
    /// The table's collider.
    table: ColliderHandle,
    /// The vises while closed, `[right, left]`.
    pub grips: [Option<Grip>; 2],
    /// Simulated time, seconds.
    pub time: f64,
    grip_cfg: GripConfig,
    feed_forward: bool,
    interpolation: f64,
    noise: Option<Normal<f64>>,
    quantum: f64,
    encoder_quantum: f64,
    /// Noise streams of the torque sensors, `[right, left]`.
    rng: [ChaCha8Rng; 2],
}

/// Index of an arm in `[right, left]`.
#[inline]
pub(crate) fn arm_index(side: Side) -> usize {
    match side {
        Side::Right => 0,
        Side::Left => 1,
    }
}

/// Principal moments of inertia of a solid cylinder along z (the links'
/// rods), about its centre, kg m^2.
pub(crate) fn rod_inertia(mass: f64, length: f64, radius: f64) -> Vector {
    let t = mass * (3.0 * radius * radius + length * length) / 12.0;
    Vector::new(t, t, 0.5 * mass * radius * radius)
}

/// Principal moments of inertia of a uniform box of `size` about its
/// centre, kg m^2.
pub(crate) fn box_inertia(mass: f64, size: &[f64; 3]) -> Vec3 {
    let [x, y, z] = size.map(|s| s * s);
    Vec3::new(mass * (y + z), mass * (x + z), mass * (x + y)) / 12.0
}

/// The table, a fixed slab under the box's start and goal: its centre and
/// half extents in R, metres.
pub(crate) fn table_slab(l: &Layout) -> (Vec3, Vec3) {
    let (y0, y1) = (0.15, 1.0);
    let half_thickness = 0.05;
    (
        Vec3::new(0.0, 0.5 * (y0 + y1), l.table_top - half_thickness),
        Vec3::new(0.6, 0.5 * (y1 - y0), half_thickness),
    )
}

fn quantise(v: f64, q: f64) -> f64 {
    if q > 0.0 { (v / q).round() * q } else { v }
}

/// The rotation vector (axis times angle) of a rotation.
fn rotation_vector(r: &Rotation) -> Vec3 {
    let (axis, angle) = r.to_axis_angle();
    nv(axis) * angle
}

impl World {
    /// Builds the world of `cfg`: arms at home (hanging), the box resting on
    /// the table at `layout.box_start`, nothing gripped.
    ///
    /// # Errors
    /// [`SimError::Core`] if a core model cannot be built, or
    /// [`SimError::InvalidParameter`] for a bad noise setting.
    pub fn new(cfg: &TransferConfig) -> Result<World, SimError> {
        // PhysicsWorld's default gravity points along -y; the robot's up is z.
        let mut physics = PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -STANDARD_GRAVITY),
            ..PhysicsWorld::default()
        };
        let ip = &mut physics.integration_parameters;
        ip.dt = cfg.physics.dt;
        ip.num_solver_iterations = cfg.physics.solver_iterations;
        ip.num_internal_pgs_iterations = cfg.physics.pgs_iterations;
        ip.max_ccd_substeps = usize::from(cfg.physics.ccd);
        ip.num_internal_stabilization_iterations = cfg.physics.stabilization_iterations;
        let believed = believed_models(cfg)?;
        let mut rng_err = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0004);
        let half = 0.5 * cfg.layout.shoulder_separation;
        let right = build_arm(
            &mut physics,
            Side::Right,
            Vec3::new(half, 0.0, 0.0),
            cfg,
            believed[0],
            &mut rng_err,
        )?;
        let left = build_arm(
            &mut physics,
            Side::Left,
            Vec3::new(-half, 0.0, 0.0),
            cfg,
            believed[1],
            &mut rng_err,
        )?;

        let l = &cfg.layout;
        let (table_centre, table_half) = table_slab(l);
        let table_body =
            physics.insert_body(RigidBodyBuilder::fixed().translation(gv(&table_centre)));
        let table = physics.insert_collider(
            ColliderBuilder::cuboid(table_half.x, table_half.y, table_half.z)
                .friction(TABLE_FRICTION)
                .collision_groups(InteractionGroups::new(
                    GROUP_TABLE,
                    GROUP_BOX | GROUP_RIGHT | GROUP_LEFT,
                    InteractionTestMode::And,
                )),
            Some(table_body),
        );

        let [bx, by, bz] = l.box_size;
        let m = cfg.box_mass;
        let box_inertia = gv(&box_inertia(m, &l.box_size));
        let (box_body, box_collider) = physics.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(l.box_start[0], l.box_start[1], l.resting_z()))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, m, box_inertia))
                .can_sleep(false),
            ColliderBuilder::cuboid(0.5 * bx, 0.5 * by, 0.5 * bz)
                .density(0.0)
                .friction(BOX_FRICTION)
                .collision_groups(InteractionGroups::new(
                    GROUP_BOX,
                    GROUP_PAD | GROUP_TABLE | GROUP_LINK,
                    InteractionTestMode::And,
                )),
        );

        let noise = if cfg.sensors.torque_noise > 0.0 {
            Some(Normal::new(0.0, cfg.sensors.torque_noise).map_err(|_| {
                SimError::InvalidParameter {
                    name: "sensors.torque_noise",
                    value: cfg.sensors.torque_noise,
                    reason: "not a valid standard deviation",
                }
            })?)
        } else {
            None
        };
        Ok(World {
            physics,
            arms: [right, left],
            box_body,
            box_collider,
            table,
            grips: [None, None],
            time: 0.0,
            grip_cfg: cfg.grip,
            feed_forward: cfg.servo.feed_forward,
            interpolation: 1.0 / cfg.rates.master,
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
        })
    }

    /// Joint `i`'s true angle and rate, radians and rad/s.
    fn joint_state(&self, k: usize, i: usize) -> (f64, f64) {
        // Every handle used here was created by this World; multibody
        // joints are never removed.
        let (mb, id) = self
            .physics
            .multibody_joints
            .get(self.arms[k].joints[i])
            .expect("joint handle owned by World");
        let link = mb.link(id).expect("link of an owned joint");
        (
            link.joint.coords()[REVOLUTE_DOF],
            mb.joint_velocity(link)[0],
        )
    }

    /// The true joint angles of one arm, radians.
    pub fn true_angles(&self, side: Side) -> Joints {
        let k = arm_index(side);
        Joints::from_fn(|i, _| self.joint_state(k, i).0)
    }

    /// The encoders of one arm: the true angles plus each encoder's offset,
    /// quantised, radians.
    pub fn joint_angles(&self, side: Side) -> Joints {
        let k = arm_index(side);
        let off = self.arms[k].errors.encoder_offset;
        Joints::from_fn(|i, _| quantise(self.joint_state(k, i).0 + off[i], self.encoder_quantum))
    }

    /// The torque each actuator applied over the last step, in the paper's
    /// sign (applied on the joint by the load), noise-free, N m.
    pub fn transmitted_torques(&self, side: Side) -> Joints {
        let k = arm_index(side);
        let a = &self.arms[k];
        Joints::from_fn(|i, _| {
            if a.saturated[i] {
                return -a.applied[i];
            }
            let (q, v) = self.joint_state(k, i);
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
            if let Some(n) = &self.noise {
                *v += n.sample(rng);
            }
            *v = quantise(*v, self.quantum);
        }
        t
    }

    /// The tactile signal of an arm's pad, newtons: the normal contact force
    /// between pad and box over the last step while the vise is open, the
    /// clamping force plus the pad's normal load while it is closed.
    pub fn pad_force(&self, side: Side) -> f64 {
        let k = arm_index(side);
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

    /// Sets where an arm's servos head (clamped to the joint limits; the
    /// servos slew toward it at Table 1's rates).
    pub fn set_target(&mut self, side: Side, q: &Joints) {
        self.set_target_over(side, q, self.interpolation);
    }

    /// As [`World::set_target`], the move taking at least `seconds`.
    pub fn set_target_over(&mut self, side: Side, q: &Joints, seconds: f64) {
        let arm = &mut self.arms[arm_index(side)];
        let mut t = *q;
        if let Some(l) = arm.model.limits() {
            for i in 0..7 {
                t[i] = t[i].clamp(l.lower[i], l.upper[i]);
            }
        }
        // Every joint arrives at the same time (a straight line in joint
        // space): at least one task tick, longer when a joint's Table 1
        // rate needs it. A large move then keeps its shape instead of the
        // fast joints finishing first (which would swing a straight arm
        // forward through the table before the elbow bends).
        let d = t - arm.command;
        let rates = arm.model.rates();
        let time = (0..7).fold(seconds, |m, i| m.max(d[i].abs() / rates[i]));
        arm.ramp_rate = d / time;
        arm.target = t;
    }

    /// Puts an arm at rest at posture `q` (true angles, radians) with its
    /// servo holding it there: for the start of a run, before any step.
    pub fn place_arm(&mut self, side: Side, q: &Joints) {
        let k = arm_index(side);
        let now = self.true_angles(side);
        let handles = self.arms[k].joints;
        for (i, h) in handles.iter().enumerate() {
            if let Some((mb, id)) = self.physics.multibody_joints.get_mut(*h)
                && let Some(link) = mb.link_mut(id)
            {
                link.joint.apply_displacement(&[q[i] - now[i]]);
            }
        }
        if let Some((mb, _)) = self.physics.multibody_joints.get_mut(handles[0]) {
            mb.forward_kinematics(&self.physics.bodies, true);
            mb.update_rigid_bodies(&mut self.physics.bodies, false);
        }
        let arm = &mut self.arms[k];
        let measured = *q + arm.errors.encoder_offset;
        arm.command = measured;
        arm.target = measured;
        arm.command_rate = Joints::zeros();
        arm.ramp_rate = Joints::zeros();
    }

    /// Sets the force that the box is expected to apply on an arm's
    /// prehension point (its shoulder frame), fed forward into the servos.
    pub fn set_expected_load(&mut self, side: Side, f: Vec3) {
        self.arms[arm_index(side)].expected_load = f;
    }

    /// One physics step: slew the servo commands, set the springs (with the
    /// feed-forward and the torque limits), cap the grips by friction, step
    /// rapier.
    pub fn step(&mut self) {
        let dt = self.physics.integration_parameters.dt;
        for k in 0..2 {
            let state: [(f64, f64); 7] = core::array::from_fn(|i| self.joint_state(k, i));
            let arm = &mut self.arms[k];
            let rates = arm.model.rates();
            let prev = arm.command;
            // Four per-joint arrays move together: an index reads best.
            #[allow(clippy::needless_range_loop)]
            for i in 0..7 {
                // A new target arrives once per task tick; moving to it at
                // full rate and then waiting would make the motion jerk at
                // the task rate and ring the stiff closed chain of arms and
                // box. So the command moves at the constant velocity that
                // reaches the target in one tick (set in `set_target`),
                // never faster than the joint's Table 1 rate.
                let err = arm.target[i] - arm.command[i];
                let v = arm.ramp_rate[i].abs().min(rates[i]);
                let max = v * dt;
                arm.command[i] += err.clamp(-max, max);
            }
            arm.command_rate = (arm.command - prev) / dt;
            // The actuator must supply minus the torque the load applies,
            // as the arm's own model predicts it.
            let ff = if self.feed_forward {
                let g = gravity_torques(&arm.believed, &arm.command).unwrap_or_default();
                let e = external_torques(&arm.believed, &arm.command, &arm.expected_load)
                    .unwrap_or_default();
                g + e
            } else {
                Joints::zeros()
            };
            let off = arm.errors.encoder_offset;
            for i in 0..7 {
                let (q, v) = state[i];
                let (kp, kd) = (arm.stiffness[i], arm.damping[i]);
                let u = kp * (arm.command[i] - off[i] - q) + kd * (arm.command_rate[i] - v) - ff[i];
                let lim = arm.torque_limit[i];
                arm.saturated[i] = u.abs() > lim;
                // The implicit spring pulls with -k (q - rest) - d v. A
                // saturated actuator applies its limit as a constant torque
                // instead, with the spring off: an implicit spring would
                // pull harder as the joint gives way within the step.
                arm.applied[i] = if arm.saturated[i] {
                    u.clamp(-lim, lim)
                } else {
                    0.0
                };
                arm.rest[i] = q + (u + kd * v) / kp;
            }
            let arm = &self.arms[k];
            for i in 0..7 {
                let (on, kp, kd) = if arm.saturated[i] {
                    (false, 0.0, 0.0)
                } else {
                    (true, arm.stiffness[i], arm.damping[i])
                };
                let (mb, id) = self
                    .physics
                    .multibody_joints
                    .get_mut(arm.joints[i])
                    .expect("joint handle owned by World");
                let (assembly, axis) = {
                    let link = mb.link_mut(id).expect("link of an owned joint");
                    link.joint
                        .set_spring(REVOLUTE_DOF, kp, if on { arm.rest[i] } else { 0.0 });
                    (link.assembly_id(), link.joint.data.local_axis1())
                };
                mb.damping_mut()[assembly] = kd;
                // The constant torque of a saturated actuator, on the link
                // and (opposite) on its parent: it acts on this joint alone.
                let child = arm.bodies[i];
                let parent = if i == 0 { arm.torso } else { arm.bodies[i - 1] };
                let world_axis = *self.physics.bodies[parent].rotation() * axis;
                let tau = world_axis * arm.applied[i];
                self.physics.bodies[child].reset_torques(false);
                if arm.saturated[i] {
                    self.physics.bodies[child].add_torque(tau, true);
                }
                if i == 0 {
                    continue;
                }
                // The parent's reaction is added after its own reset (the
                // parent's loop turn came first).
                if arm.saturated[i] {
                    self.physics.bodies[parent].add_torque(-tau, true);
                }
            }
        }
        self.cap_grips();
        self.physics.step();
        self.time += dt;
    }

    /// Whether an arm's servo has reached its target: the slewed command
    /// equals the target and every encoder reads within `tol` of it
    /// (radians). Only what the servo itself knows.
    pub fn servo_settled(&self, side: Side, tol: f64) -> bool {
        let a = &self.arms[arm_index(side)];
        let q = self.joint_angles(side);
        (a.command - a.target).amax() < 1e-9 && (q - a.target).amax() < tol
    }

    /// One reading of every sensor the robot has: both arms' encoders and
    /// torque sensors (with their errors and noise), both tactile pads and
    /// slip sensors, and which actuators are saturated. The left arm's
    /// torque sensors draw their noise first, from their own stream.
    pub fn sense(&mut self) -> Sensors {
        let q_right = self.joint_angles(Side::Right);
        let q_left = self.joint_angles(Side::Left);
        let tau_left = self.read_torques(Side::Left);
        let tau_right = self.read_torques(Side::Right);
        let (slip_r, turn_r) = self.slip(Side::Right);
        let (slip_l, turn_l) = self.slip(Side::Left);
        Sensors {
            t: self.time,
            q: [q_right, q_left],
            tau: [tau_right, tau_left],
            tactile: [self.pad_force(Side::Right), self.pad_force(Side::Left)],
            gripped: [self.grips[0].is_some(), self.grips[1].is_some()],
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

    /// What the robot cannot sense: the box pose, the grip forces and what
    /// the links touch.
    pub fn truth(&self) -> Truth {
        let (box_position, box_rotation) = self.box_pose();
        let f_r = self.grip_force(Side::Right);
        let f_l = self.grip_force(Side::Left);
        Truth {
            t: self.time,
            box_position,
            box_rotation,
            grip_force: [f_r, f_l],
            internal: (f_r - f_l) * 0.5,
            contact: [self.contacts(Side::Right), self.contacts(Side::Left)],
        }
    }

    /// What one arm's links touch now ([`CONTACT_TABLE`], [`CONTACT_BOX`],
    /// [`CONTACT_OTHER_ARM`] bits).
    pub fn contacts(&self, side: Side) -> u8 {
        let k = arm_index(side);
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

    /// The box pose: centre in the robot frame and rotation.
    pub fn box_pose(&self) -> (Vec3, Mat3) {
        let b = &self.physics.bodies[self.box_body];
        (nv(b.translation()), nm(b.rotation()))
    }

    /// Closes an arm's vise on the box where the hand is now: the grip joint
    /// is anchored at the prehension point, and the pad stops colliding
    /// with the box.
    pub fn grip(&mut self, side: Side) {
        let k = arm_index(side);
        if self.grips[k].is_some() {
            return;
        }
        let g = self.grip_cfg;
        let hand = self.arms[k].bodies[6];
        let frame1 = Pose::from_translation(self.arms[k].prehension);
        let hp = *self.physics.bodies[hand].position() * frame1;
        let bp = *self.physics.bodies[self.box_body].position();
        let kl = g.pad_stiffness;
        let ka = g.pad_angular_stiffness;
        let mut b = GenericJointBuilder::new(JointAxesMask::empty())
            .local_frame1(frame1)
            .local_frame2(bp.inverse() * hp)
            .contacts_enabled(false);
        let caps = self.friction_caps(None);
        for (axis, stiff) in [
            (JointAxis::LinX, kl),
            (JointAxis::LinY, kl),
            (JointAxis::LinZ, kl),
            (JointAxis::AngX, ka),
            (JointAxis::AngY, ka),
            (JointAxis::AngZ, ka),
        ] {
            b = b
                .motor_model(axis, MotorModel::ForceBased)
                .motor_position(axis, 0.0, stiff, stiff * g.pad_damping_time)
                .motor_max_force(axis, caps[axis as usize]);
        }
        let h = self
            .physics
            .impulse_joints
            .insert(hand, self.box_body, b.build(), true);
        let pad = self.arms[k].pad;
        self.physics.colliders[pad].set_collision_groups(InteractionGroups::none());
        self.grips[k] = Some(Grip { joint: h });
    }

    /// Opens both vises. The pads stay out of contact with the box: they
    /// start inside the rubber's compression and would kick the box as
    /// the hands back away (nothing after the release needs their touch).
    pub fn release(&mut self) {
        for g in &mut self.grips {
            if let Some(g) = g.take() {
                self.physics.impulse_joints.remove(g.joint, true);
            }
        }
    }

    /// The largest force (N) or torque (N m) friction lets the vise carry
    /// on each grip axis (`LinX..AngZ` of the hand's frame), the tangential
    /// pair split along the direction of `tangential` (the last force
    /// there), so that their vector stays on the friction circle.
    fn friction_caps(&self, tangential: Option<(f64, f64)>) -> [f64; 6] {
        let g = &self.grip_cfg;
        let t = 2.0 * g.friction * g.clamp_force;
        // Mean friction radius of a uniformly pressed square of side 2h.
        let r = 0.383 * 2.0 * PAD_HALF_SIDE;
        let (cy, cz) = match tangential {
            Some((y, z)) if y.hypot(z) > 1e-9 * t => {
                let n = y.hypot(z);
                // A floor keeps a small cap on an axis that carries nothing
                // this step, so its spring still acts until the next update.
                ((y.abs() / n).max(0.05) * t, (z.abs() / n).max(0.05) * t)
            }
            _ => (
                t * std::f64::consts::FRAC_1_SQRT_2,
                t * std::f64::consts::FRAC_1_SQRT_2,
            ),
        };
        [
            g.normal_capacity,
            cy,
            cz,
            2.0 * g.friction * g.clamp_force * r,
            2.0 * g.clamp_force * PAD_HALF_SIDE,
            2.0 * g.clamp_force * PAD_HALF_SIDE,
        ]
    }

    /// Re-splits each closed grip's tangential friction cap along the
    /// direction of the force it carried in the last step.
    fn cap_grips(&mut self) {
        for k in 0..2 {
            let Some(g) = self.grips[k] else { continue };
            let side = if k == 0 { Side::Right } else { Side::Left };
            let (f, _) = self.grip_wrench_local(side);
            let caps = self.friction_caps(Some((f.y, f.z)));
            if let Some(j) = self.physics.impulse_joints.get_mut(g.joint, false) {
                j.data.set_motor_max_force(JointAxis::LinY, caps[1]);
                j.data.set_motor_max_force(JointAxis::LinZ, caps[2]);
            }
        }
    }

    /// The force and torque one hand's vise applies on the box, in the
    /// hand's grip frame, over the last sub-step (zero when open).
    fn grip_wrench_local(&self, side: Side) -> (Vec3, Vec3) {
        let Some(g) = self.grips[arm_index(side)] else {
            return (Vec3::zeros(), Vec3::zeros());
        };
        let Some(j) = self.physics.impulse_joints.get(g.joint) else {
            return (Vec3::zeros(), Vec3::zeros());
        };
        let h = self.substep();
        let m = &j.data.motors;
        // The motor impulse is the one applied to body 1, the hand; the box
        // receives its opposite.
        (
            -Vec3::new(m[0].impulse, m[1].impulse, m[2].impulse) / h,
            -Vec3::new(m[3].impulse, m[4].impulse, m[5].impulse) / h,
        )
    }

    /// Physics sub-step, seconds: the impulses rapier reports are those of
    /// one sub-step.
    pub fn substep(&self) -> f64 {
        let p = &self.physics.integration_parameters;
        p.dt / p.num_solver_iterations as f64
    }

    /// The slip sensor of one pad: how far the box has moved on the pad
    /// since the vise closed, along the pad (metres) and turned (radians).
    pub fn slip(&self, side: Side) -> (f64, f64) {
        let Some(g) = self.grips[arm_index(side)] else {
            return (0.0, 0.0);
        };
        let Some(j) = self.physics.impulse_joints.get(g.joint) else {
            return (0.0, 0.0);
        };
        let p1 = *self.physics.bodies[j.body1()].position() * j.data.local_frame1;
        let p2 = *self.physics.bodies[j.body2()].position() * j.data.local_frame2;
        let rel = p1.inverse() * p2;
        let d = rel.translation;
        (d.y.hypot(d.z), rotation_vector(&rel.rotation).norm())
    }

    /// The force one hand applies on the box through its grip (robot frame),
    /// newtons; zero when not gripped.
    pub fn grip_force(&self, side: Side) -> Vec3 {
        let k = arm_index(side);
        let Some(g) = self.grips[k] else {
            return Vec3::zeros();
        };
        let Some(j) = self.physics.impulse_joints.get(g.joint) else {
            return Vec3::zeros();
        };
        let p1 = *self.physics.bodies[j.body1()].position() * j.data.local_frame1;
        let (f, _) = self.grip_wrench_local(side);
        nm(&p1.rotation) * f
    }
}

fn pad_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_PAD, GROUP_BOX, InteractionTestMode::And)
}

fn link_groups(side: Side, touches_box: bool, on: bool) -> InteractionGroups {
    if !on {
        return InteractionGroups::none();
    }
    let (me, other) = match side {
        Side::Right => (GROUP_RIGHT, GROUP_LEFT),
        Side::Left => (GROUP_LEFT, GROUP_RIGHT),
    };
    if touches_box {
        InteractionGroups::new(
            me | GROUP_LINK,
            GROUP_TABLE | GROUP_BOX | other,
            InteractionTestMode::And,
        )
    } else {
        InteractionGroups::new(me, GROUP_TABLE | other, InteractionTestMode::And)
    }
}

fn draw_errors(cfg: &TransferConfig, rng: &mut ChaCha8Rng) -> SensorErrors {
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

/// The link capsules (upper arm, forearm, hand) and the tactile pad of one
/// arm built at home, `points` its `[S, E, W, H]` in R and `coms` its
/// bodies' centres of mass; `on` false leaves the capsules colliding with
/// nothing ([`crate::PhysicsConfig::link_colliders`]).
fn colliders(
    physics: &mut PhysicsWorld,
    side: Side,
    points: [Vec3; 4],
    coms: &[Vec3; 7],
    bodies: &[RigidBodyHandle; 7],
    on: bool,
) -> ([ColliderHandle; 3], ColliderHandle) {
    let [s, e, w, hpt] = points;
    // Link capsules, in each link body's frame (parallel to R at home).
    let capsule = |a: Vec3, b: Vec3, com: Vec3, r: f64| {
        ColliderBuilder::capsule_from_endpoints(gv(&(a - com)), gv(&(b - com)), r)
            .density(0.0)
            .friction(0.5)
    };
    let down = Vec3::new(0.0, 0.0, -1.0);
    let links = [
        physics.insert_collider(
            capsule(s + down * LINK_RADIUS[0], e, coms[2], LINK_RADIUS[0])
                .collision_groups(link_groups(side, true, on)),
            Some(bodies[2]),
        ),
        physics.insert_collider(
            capsule(e, w, coms[3], LINK_RADIUS[1]).collision_groups(link_groups(side, true, on)),
            Some(bodies[3]),
        ),
        physics.insert_collider(
            capsule(w, hpt - down * HAND_CAPSULE_SHORT, coms[6], LINK_RADIUS[2])
                .collision_groups(link_groups(side, false, on)),
            Some(bodies[6]),
        ),
    ];
    // The pad: its inner face is the prehension point, facing the box (the
    // box lies on the hand's -x side for the right hand, +x for the left).
    let out = match side {
        Side::Right => 1.0,
        Side::Left => -1.0,
    };
    let pad_centre = hpt + Vec3::new(out * 0.5 * PAD_THICKNESS, 0.0, 0.0);
    let hand_com = coms[6];
    let pad = physics.insert_collider(
        ColliderBuilder::cuboid(0.5 * PAD_THICKNESS, PAD_HALF_SIDE, PAD_HALF_SIDE)
            .translation(gv(&(pad_centre - hand_com)))
            .density(0.0)
            .friction(1.0)
            .collision_groups(pad_groups()),
        Some(bodies[6]),
    );

    (links, pad)
}

fn build_arm(
    physics: &mut PhysicsWorld,
    side: Side,
    shoulder: Vec3,
    cfg: &TransferConfig,
    believed: Arm,
    rng: &mut ChaCha8Rng,
) -> Result<ArmRig, SimError> {
    let model = sim_arm_model(side);
    let table1 = ArmParams::melarm(side);
    let [l1, l2, l3] = table1.lengths;
    let [m1, m2, m3] = table1.masses;
    let [k1, k2, k3] = table1.com_ratios;
    let p = &cfg.physics;
    let (ms, mw) = (2.0 * p.shoulder_body_mass, 2.0 * p.wrist_body_mass);
    if !(ms < m1 && mw < m2) {
        return Err(SimError::InvalidParameter {
            name: "physics.shoulder_body_mass / wrist_body_mass",
            value: ms.max(mw),
            reason: "two intermediate bodies must weigh less than the link they are carved from",
        });
    }
    let (m1, k1) = (m1 - ms, carved_ratio(m1, k1, ms, false));
    let (m2, k2) = (m2 - mw, carved_ratio(m2, k2, mw, true));
    let zero = Joints::zeros();
    let ax = joint_axes(&model, &zero)?;
    let s = shoulder;
    let e = s + Vec3::new(0.0, 0.0, -l1);
    let w = e + Vec3::new(0.0, 0.0, -l2);
    let hpt = w + Vec3::new(0.0, 0.0, -l3);
    let ball = |m: f64, i: f64| MassProperties::new(Vector::ZERO, m, Vector::splat(i));
    // (centre of mass in R, mass properties) of the bodies after joints 1..7.
    let specs: [(Vec3, MassProperties); 7] = [
        (s, ball(p.shoulder_body_mass, p.shoulder_body_inertia)),
        (s, ball(p.shoulder_body_mass, p.shoulder_body_inertia)),
        (
            s + (e - s) * k1,
            MassProperties::new(Vector::ZERO, m1, rod_inertia(m1, l1, LINK_RADIUS[0])),
        ),
        (
            e + (w - e) * k2,
            MassProperties::new(Vector::ZERO, m2, rod_inertia(m2, l2, LINK_RADIUS[1])),
        ),
        (w, ball(p.wrist_body_mass, p.wrist_body_inertia)),
        (w, ball(p.wrist_body_mass, p.wrist_body_inertia)),
        (
            w + (hpt - w) * k3,
            MassProperties::new(Vector::ZERO, m3, rod_inertia(m3, l3, LINK_RADIUS[2])),
        ),
    ];
    let torso = physics.insert_body(RigidBodyBuilder::fixed().translation(gv(&s)));
    let mut bodies = [torso; 7];
    for (b, (com, mp)) in bodies.iter_mut().zip(specs.iter()) {
        *b = physics.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(gv(com))
                .additional_mass_properties(*mp)
                .can_sleep(false),
        );
    }
    let coms: [Vec3; 7] = core::array::from_fn(|k| specs[k].0);
    let (links, pad) = colliders(
        physics,
        side,
        [s, e, w, hpt],
        &coms,
        &bodies,
        p.link_colliders,
    );
    let hand_com = coms[6];

    let limits = model.limits().copied();
    let mut joints = [MultibodyJointHandle::invalid(); 7];
    let mut stiffness = [0.0; 7];
    let mut damping = [0.0; 7];
    for i in 0..7 {
        let anchor = s + ax.points[i];
        let parent = if i == 0 { torso } else { bodies[i - 1] };
        let parent_pos = nv(physics.bodies[parent].translation());
        let child_pos = specs[i].0;
        stiffness[i] = cfg.servo.stiffness[i];
        damping[i] = cfg.servo.stiffness[i] * cfg.servo.damping_time;
        let mut b = RevoluteJointBuilder::new(gv(&ax.axes[i]))
            .local_anchor1(gv(&(anchor - parent_pos)))
            .local_anchor2(gv(&(anchor - child_pos)))
            .contacts_enabled(false);
        if let Some(l) = &limits {
            b = b.limits([l.lower[i] - STOP_MARGIN, l.upper[i] + STOP_MARGIN]);
        }
        joints[i] = physics
            .multibody_joints
            .insert(parent, bodies[i], b.build(), true)
            .ok_or(SimError::InvalidParameter {
                name: "physics",
                value: i as f64,
                reason: "the arm's multibody joint could not be built",
            })?;
    }
    let prehension = gv(&(hpt - hand_com));
    Ok(ArmRig {
        model,
        believed,
        bodies,
        torso,
        joints,
        pad,
        links,
        prehension,
        command: zero,
        command_rate: zero,
        target: zero,
        stiffness,
        damping,
        torque_limit: cfg.servo.torque_limit,
        saturated: [false; 7],
        rest: zero,
        applied: zero,
        ramp_rate: zero,
        expected_load: Vec3::zeros(),
        errors: draw_errors(cfg, rng),
    })
}

#[cfg(test)]
mod tests {
    //! The world on its own: the servos hold a posture and their torque
    //! sensors read melarm-core's gravity torques exactly (the implicit
    //! spring's force is what the integrator applied); the commands slew at
    //! no more than Table 1's rates and clamp to the ranges; an actuator
    //! saturates at its limit; the sensor errors are applied.
    use super::*;
    use melarm_core::{Joints, Side, gravity_torques};

    const POSTURES: [[f64; 7]; 2] = [
        [0.5, -0.3, 0.4, 0.6, -0.4, -0.3, 0.15],
        [-0.07, -0.06, 0.70, 0.82, -0.56, -0.44, 0.19],
    ];

    fn held(cfg: &TransferConfig, q: &Joints, seconds: f64) -> World {
        let mut w = World::new(cfg).expect("world");
        w.place_arm(Side::Right, q);
        w.place_arm(Side::Left, q);
        while w.time < seconds {
            w.step();
        }
        w
    }

    #[test]
    fn rest_torques_match_gravity_both_arms() {
        // Measured: the readings equal the gravity torques to 1e-9 N m and
        // the posture stays within 1e-9 rad (the ideal robot: exact
        // feed-forward, perfect sensors).
        for q in POSTURES.map(Joints::from) {
            let w = held(&TransferConfig::ideal(), &q, 1.0);
            for side in [Side::Right, Side::Left] {
                let qm = w.true_angles(side);
                let t = w.transmitted_torques(side);
                let g = gravity_torques(&w.arms[arm_index(side)].model, &qm).unwrap();
                assert!((t - g).amax() < 1e-6, "{side:?}: {:?}", t - g);
                assert!((qm - q).amax() < 1e-6, "{side:?}: {:?}", qm - q);
                assert_eq!(w.arms[arm_index(side)].saturated, [false; 7]);
            }
        }
    }

    #[test]
    fn model_error_sags_the_posture_and_biases_the_reading() {
        // With a 5 % model error the feed-forward is wrong by up to 5 % of
        // the gravity torque; the servo's stiffness takes up the rest, so
        // the posture sags by (error / stiffness) and the sensor still reads
        // the true load (gravity at the sagged posture).
        let mut cfg = TransferConfig::ideal();
        cfg.model_error = crate::config::ModelError {
            mass: 0.05,
            com: 0.05,
            length: 0.0,
        };
        let q = Joints::from(POSTURES[0]);
        let w = held(&cfg, &q, 2.0);
        let qm = w.true_angles(Side::Left);
        let g = gravity_torques(&w.arms[1].model, &qm).unwrap();
        let t = w.transmitted_torques(Side::Left);
        assert!((t - g).amax() < 1e-6, "{:?}", t - g);
        let sag = (qm - q).amax();
        assert!(sag > 1e-6 && sag < 2e-3, "sag {sag}");
    }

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
    fn encoders_read_offset_and_quantised_angles() {
        let mut cfg = TransferConfig::ideal();
        cfg.sensors.encoder_offset = 1e-3;
        cfg.sensors.encoder_quantum = 1e-4;
        let q = Joints::from(POSTURES[1]);
        let mut w = held(&cfg, &q, 0.0);
        w.set_target(Side::Right, &q);
        while w.time < 1.0 {
            w.step();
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

    #[test]
    fn actuator_saturates_at_its_limit() {
        let mut cfg = TransferConfig::ideal();
        // Joint 1 of posture 0 carries 234 N m of gravity.
        cfg.servo.torque_limit[0] = 100.0;
        let q = Joints::from(POSTURES[0]);
        let mut w = World::new(&cfg).unwrap();
        w.place_arm(Side::Right, &q);
        w.step();
        assert!(w.arms[0].saturated[0]);
        assert!(!w.arms[0].saturated[1]);
        // The torque applied in that step is the limit, with gravity's
        // sign.
        let t = w.transmitted_torques(Side::Right);
        assert_eq!(t[0], -100.0);
        let q1 = w.true_angles(Side::Right)[0];
        for _ in 0..50 {
            w.step();
            assert_eq!(w.transmitted_torques(Side::Right)[0], -100.0);
        }
        // The arm gives way, downhill: gravity's torque on t1 is negative
        // at this posture, so t1 falls.
        let q2 = w.true_angles(Side::Right)[0];
        assert!(q2 < q1 - 1e-3, "{q1} -> {q2}");
    }

    #[test]
    fn a_hand_in_the_table_is_a_contact_and_pushes_back() {
        // Straight arms swung 0.2 rad forward (t1): the hands' capsules
        // reach 2 cm below the table top, 0.28 m forward of the shoulders.
        let q = Joints::from([0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let mut w = World::new(&TransferConfig::ideal()).unwrap();
        assert_eq!(w.contacts(Side::Right), 0);
        w.set_target(Side::Right, &q);
        w.set_target(Side::Left, &q);
        let mut seen = [0u8; 2];
        while w.time < 2.0 {
            w.step();
            seen[0] |= w.contacts(Side::Right);
            seen[1] |= w.contacts(Side::Left);
        }
        assert_eq!(seen, [CONTACT_TABLE; 2]);
        assert_eq!(w.truth().contact, [CONTACT_TABLE; 2]);
        // The table is solid: the arm stops short of its command.
        assert!(w.true_angles(Side::Right)[0] < 0.2 - 1e-3);
    }

    #[test]
    fn commands_respect_table1_rates_and_ranges() {
        let cfg = TransferConfig::ideal();
        let mut w = World::new(&cfg).unwrap();
        // Far outside every range: the target is clamped, the command slews.
        let far = Joints::from([3.0, -3.0, 3.0, -3.0, 3.0, 3.0, -3.0]);
        w.set_target(Side::Right, &far);
        let rates = w.arms[0].model.rates();
        let limits = *w.arms[0].model.limits().unwrap();
        let dt = cfg.physics.dt;
        let mut prev = w.arms[0].command;
        while w.time < 12.0 {
            w.step();
            let c = w.arms[0].command;
            for i in 0..7 {
                assert!(
                    (c[i] - prev[i]).abs() <= rates[i] * dt * (1.0 + 1e-9),
                    "joint {} moved {} rad in one step",
                    i + 1,
                    c[i] - prev[i]
                );
                assert!(c[i] >= limits.lower[i] - 1e-12 && c[i] <= limits.upper[i] + 1e-12);
            }
            prev = c;
        }
        // And it got there: every joint at its clamped limit.
        let expected = Joints::from_fn(|i, _| far[i].clamp(limits.lower[i], limits.upper[i]));
        assert!((w.arms[0].command - expected).amax() < 1e-12);
    }
}
