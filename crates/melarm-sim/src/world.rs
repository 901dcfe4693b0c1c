//! The rapier3d world: torso, two 7-joint arms of revolute impulse joints
//! with force-based position motors, vise-grip hands with tactile pads, a
//! table and a box; and the servos and sensors on top of it.
//!
//! # How an arm is built
//! Every arm is built in its home posture, all angles zero (hanging straight
//! down), where every body frame is parallel to the robot frame. Joint i's
//! axis and anchor come from melarm-core's [`joint_axes`] at that posture, in
//! the positive sense of the paper's angle (for the left arm, `-M j`), so
//! the rapier joint angle *is* the paper's `t_i` for both arms.
//!
//! The three joints at the shoulder (and the three at the wrist) meet at one
//! point; between them sit intermediate bodies. They get real inertia (by
//! default 1 kg m^2 at the shoulder, 0.02 kg m^2 at the wrist): with tiny
//! inertia the impulse solver cannot keep the chain stiff, and the chain
//! sags by degrees. Their centres of mass lie on the joint point, so the
//! shoulder bodies add no gravity torque at all and the wrist bodies act as
//! point masses at W on joints 1-4; the core model used for feed-forward and
//! force estimation lumps them into the forearm (`m2`, `lambda2`), see
//! [`sim_arm_model`].
//!
//! The world is private to the crate: controllers see only the
//! [`crate::Sensors`] snapshot it produces ([`World::sense`]), and metrics
//! and the safety monitor read [`crate::Truth`] ([`World::truth`]).
//!
//! Only the pads, the box and the table have colliders: pads touch only the
//! box, the box touches the pads and the table, and the arm links pass
//! through everything (the arms are never meant to touch the table; giving
//! them colliders would only add contacts to solve).
//!
//! # Torque sensors
//! Rapier stores, per joint, the motor (and limit) impulse of the last
//! solver sub-step. The torque transmitted through joint i, in the paper's
//! sign (applied *on* the joint by the load it carries), is that impulse
//! divided by the sub-step `dt / solver_iterations`; at rest with nothing
//! held it equals melarm-core's gravity torques (see the tests for the
//! tolerance measured). Noise and quantisation are added on top.
//!
//! Only the *last* sub-step's impulse is stored. The motor target is set
//! once per step, so while a joint moves at `v` its spring torque grows by
//! `k v h` from one sub-step to the next, and the last sub-step reads
//! `k v h (n - 1) / 2` more than the step's mean (4.7 N m on the shoulder at
//! 0.04 rad/s with 4 sub-steps at 240 Hz; 0.2 N m with one sub-step at
//! 960 Hz). The slave would take that for a force at its hand, so the
//! default physics runs one solver iteration per step, at 720 Hz.

use melarm_core::{
    Arm, ArmParams, Joints, Mat3, STANDARD_GRAVITY, Side, Vec3, external_torques, gravity_torques,
    joint_axes,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier3d_f64::prelude::*;

use crate::config::TransferConfig;
use crate::error::SimError;
use crate::sensors::{Sensors, Truth};

/// Table 1 hand mass and lengths are those of [`ArmParams::melarm`]; this is
/// the radius used for the links' rod inertia, metres.
const LINK_RADIUS: [f64; 3] = [0.08, 0.06, 0.04];
/// Pad size: thickness (along the hand's x) and half side, metres.
const PAD_THICKNESS: f64 = 0.02;
const PAD_HALF_SIDE: f64 = 0.05;
/// Mechanical stops sit this far outside Table 1's ranges, radians, so that
/// the servos (which clamp to the ranges) never lean on them in normal work.
const STOP_MARGIN: f64 = 0.05;

const GROUP_BOX: Group = Group::GROUP_1;
const GROUP_PAD: Group = Group::GROUP_2;
const GROUP_TABLE: Group = Group::GROUP_3;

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

/// Where the link body's own centre of mass must sit (fraction of its
/// length from the proximal joint) for the link plus `extra` kilograms at
/// its distal end (`at_end = true`) or at its proximal end to keep total
/// mass `m` with centre of gravity at `ratio`.
fn carved_ratio(m: f64, ratio: f64, extra: f64, at_end: bool) -> f64 {
    let end = if at_end { extra } else { 0.0 };
    (m * ratio - end) / (m - extra)
}

/// One arm in the world, with its servo state.
#[derive(Debug, Clone)]
pub(crate) struct ArmRig {
    /// The core model matching the built arm (see [`sim_arm_model`]).
    pub model: Arm,
    /// Bodies after joints 1..7 (the last is the hand).
    pub bodies: [RigidBodyHandle; 7],
    /// Joints 1..7.
    pub joints: [ImpulseJointHandle; 7],
    /// The tactile pad's collider.
    pub pad: ColliderHandle,
    /// The servo's current (slewed, clamped) command, radians.
    pub command: Joints,
    /// The command's rate over the last step, rad/s.
    pub command_rate: Joints,
    /// Where the servo is heading, radians (clamped to the limits).
    pub target: Joints,
    /// Motor stiffness, N m/rad.
    pub stiffness: [f64; 7],
    /// Motor damping, N m s/rad.
    pub damping: [f64; 7],
    /// Speed of the ramp to the current target, rad/s.
    ramp_rate: Joints,
    /// Force the box is expected to apply on the prehension point (shoulder
    /// frame of this arm), fed forward with gravity, newtons.
    pub expected_load: Vec3,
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
    /// The grip joints (hand to box) while gripped, `[right, left]`.
    pub grips: [Option<ImpulseJointHandle>; 2],
    /// Simulated time, seconds.
    pub time: f64,
    feed_forward: bool,
    interpolation: f64,
    noise: Option<Normal<f64>>,
    quantum: f64,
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

fn rod_inertia(mass: f64, length: f64, radius: f64) -> Vector {
    let t = mass * (3.0 * radius * radius + length * length) / 12.0;
    Vector::new(t, t, 0.5 * mass * radius * radius)
}

impl World {
    /// Builds the world of `cfg`: arms at home (hanging), the box resting on
    /// the table at `layout.box_start`, nothing gripped.
    ///
    /// # Errors
    /// [`SimError::Core`] if the core model cannot be built, or
    /// [`SimError::InvalidParameter`] for a bad noise setting.
    pub fn new(cfg: &TransferConfig) -> Result<World, SimError> {
        // PhysicsWorld's default gravity points along -y; the robot's up is z.
        let mut physics = PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -STANDARD_GRAVITY),
            ..PhysicsWorld::default()
        };
        physics.integration_parameters.dt = cfg.physics.dt;
        physics.integration_parameters.num_solver_iterations = cfg.physics.solver_iterations;
        physics.integration_parameters.warmstart_joints = cfg.physics.warmstart_joints;
        physics.integration_parameters.max_ccd_substeps = usize::from(cfg.physics.ccd);
        physics
            .integration_parameters
            .num_internal_stabilization_iterations = cfg.physics.stabilization_iterations;
        let torso = physics.insert_body(RigidBodyBuilder::fixed());
        let half = 0.5 * cfg.layout.shoulder_separation;
        let right = build_arm(
            &mut physics,
            torso,
            Side::Right,
            Vec3::new(half, 0.0, 0.0),
            cfg,
        )?;
        let left = build_arm(
            &mut physics,
            torso,
            Side::Left,
            Vec3::new(-half, 0.0, 0.0),
            cfg,
        )?;

        // Table: a fixed slab under the box's start and goal.
        let l = &cfg.layout;
        let (ty0, ty1) = (0.15, 1.0);
        let slab = 0.05;
        physics.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(
                0.0,
                0.5 * (ty0 + ty1),
                l.table_top - slab,
            )),
            ColliderBuilder::cuboid(0.6, 0.5 * (ty1 - ty0), slab)
                .friction(0.5)
                .collision_groups(InteractionGroups::new(
                    GROUP_TABLE,
                    GROUP_BOX,
                    InteractionTestMode::And,
                )),
        );

        let [bx, by, bz] = l.box_size;
        let m = cfg.box_mass;
        let box_inertia = Vector::new(
            m * (by * by + bz * bz) / 12.0,
            m * (bx * bx + bz * bz) / 12.0,
            m * (bx * bx + by * by) / 12.0,
        );
        let (box_body, box_collider) = physics.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(l.box_start[0], l.box_start[1], l.resting_z()))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, m, box_inertia))
                .can_sleep(false),
            ColliderBuilder::cuboid(0.5 * bx, 0.5 * by, 0.5 * bz)
                .density(0.0)
                .friction(0.5)
                .collision_groups(InteractionGroups::new(
                    GROUP_BOX,
                    GROUP_PAD | GROUP_TABLE,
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
            grips: [None, None],
            time: 0.0,
            feed_forward: cfg.servo.feed_forward,
            interpolation: 1.0 / cfg.rates.master,
            noise,
            quantum: cfg.sensors.torque_quantum,
            // Each arm's sensor noise has its own stream so that other draws
            // (the calibration direction, the other arm's readings) do not
            // shift it.
            rng: [
                ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0002),
                ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0001),
            ],
        })
    }

    fn joint(&self, h: ImpulseJointHandle) -> &ImpulseJoint {
        // Every handle used here was created by this World and is removed
        // only through `release`, which also forgets it.
        self.physics
            .impulse_joints
            .get(h)
            .expect("joint handle owned by World")
    }

    /// Physics sub-step, seconds: the impulses rapier reports are those of
    /// one sub-step.
    pub fn substep(&self) -> f64 {
        let p = &self.physics.integration_parameters;
        p.dt / p.num_solver_iterations as f64
    }

    /// Measured joint angles of one arm (the encoders), radians.
    pub fn joint_angles(&self, side: Side) -> Joints {
        let arm = &self.arms[arm_index(side)];
        let mut q = Joints::zeros();
        for (i, h) in arm.joints.iter().enumerate() {
            let j = self.joint(*h);
            let r1 = self.physics.bodies[j.body1()].rotation();
            let r2 = self.physics.bodies[j.body2()].rotation();
            q[i] = j.data.as_revolute().map_or(0.0, |r| r.angle(r1, r2));
        }
        q
    }

    /// The torque transmitted through each joint, from the motor and limit
    /// impulses of the last sub-step, in the paper's sign, noise-free, N m.
    pub fn transmitted_torques(&self, side: Side) -> Joints {
        let arm = &self.arms[arm_index(side)];
        let h = self.substep();
        let mut t = Joints::zeros();
        for (i, jh) in arm.joints.iter().enumerate() {
            let j = self.joint(*jh);
            let motor = j.data.motor(JointAxis::AngX).map_or(0.0, |m| m.impulse);
            let limit = j.data.limits(JointAxis::AngX).map_or(0.0, |l| l.impulse);
            // Rapier's impulse is what the joint applies to body 2 with the
            // opposite sign of the paper's "applied on the joint by the
            // load": at rest the load torque equals +impulse / sub-step.
            t[i] = (motor + limit) / h;
        }
        t
    }

    /// The torque sensors' readings: [`World::transmitted_torques`] plus
    /// Gaussian noise, then quantised.
    pub fn read_torques(&mut self, side: Side) -> Joints {
        let mut t = self.transmitted_torques(side);
        let rng = &mut self.rng[arm_index(side)];
        for v in t.iter_mut() {
            if let Some(n) = &self.noise {
                *v += n.sample(rng);
            }
            if self.quantum > 0.0 {
                *v = (*v / self.quantum).round() * self.quantum;
            }
        }
        t
    }

    /// The normal contact force between an arm's pad and the box over the
    /// last step, newtons (the tactile sensor's raw signal).
    pub fn pad_force(&self, side: Side) -> f64 {
        let pad = self.arms[arm_index(side)].pad;
        self.physics
            .narrow_phase
            .contact_pair(pad, self.box_collider)
            .map_or(0.0, |p| p.total_impulse_magnitude())
            / self.physics.integration_parameters.dt
    }

    /// Sets where an arm's servos head (clamped to the joint limits; the
    /// servos slew toward it at Table 1's rates).
    pub fn set_target(&mut self, side: Side, q: &Joints) {
        let arm = &mut self.arms[arm_index(side)];
        let mut t = *q;
        if let Some(l) = arm.model.limits() {
            for i in 0..7 {
                t[i] = t[i].clamp(l.lower[i], l.upper[i]);
            }
        }
        arm.ramp_rate = (t - arm.command) / self.interpolation;
        arm.target = t;
    }

    /// Sets the force that the box is expected to apply on an arm's
    /// prehension point (its shoulder frame), fed forward into the motors.
    pub fn set_expected_load(&mut self, side: Side, f: Vec3) {
        self.arms[arm_index(side)].expected_load = f;
    }

    /// One physics step: slew the servo commands, set the motors (with the
    /// feed-forward), step rapier.
    pub fn step(&mut self) {
        let dt = self.physics.integration_parameters.dt;
        for arm in &mut self.arms {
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
            // The actuator must supply minus the torque the load applies:
            // target = q_cmd - (T_gravity + J^T F_expected) / k.
            let ff = if self.feed_forward {
                let g = gravity_torques(&arm.model, &arm.command).unwrap_or_default();
                let e = external_torques(&arm.model, &arm.command, &arm.expected_load)
                    .unwrap_or_default();
                g + e
            } else {
                Joints::zeros()
            };
            for i in 0..7 {
                if let Some(j) = self.physics.impulse_joints.get_mut(arm.joints[i], false) {
                    j.data.set_motor(
                        JointAxis::AngX,
                        arm.command[i] - ff[i] / arm.stiffness[i],
                        arm.command_rate[i],
                        arm.stiffness[i],
                        arm.damping[i],
                    );
                }
            }
        }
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
    /// torque sensors (with their noise) and both tactile pads. The left
    /// arm's torque sensors draw their noise first, from their own stream.
    pub fn sense(&mut self) -> Sensors {
        let q_right = self.joint_angles(Side::Right);
        let q_left = self.joint_angles(Side::Left);
        let tau_left = self.read_torques(Side::Left);
        let tau_right = self.read_torques(Side::Right);
        Sensors {
            t: self.time,
            q: [q_right, q_left],
            tau: [tau_right, tau_left],
            tactile: [self.pad_force(Side::Right), self.pad_force(Side::Left)],
            gripped: [self.grips[0].is_some(), self.grips[1].is_some()],
        }
    }

    /// The snapshot before the first step: the encoders, and nothing yet
    /// on the torque sensors and pads (no physics step has run, so no
    /// impulse exists to read). Draws no noise.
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

    /// What the robot cannot sense: the box pose and the grip forces.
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
        }
    }

    /// The box pose: centre in the robot frame and rotation.
    pub fn box_pose(&self) -> (Vec3, Mat3) {
        let b = &self.physics.bodies[self.box_body];
        (nv(b.translation()), nm(b.rotation()))
    }

    /// Welds an arm's hand to the box where they are now (the vise grip
    /// closing). Contacts between the hand and the box are switched off.
    pub fn grip(&mut self, side: Side) {
        let k = arm_index(side);
        if self.grips[k].is_some() {
            return;
        }
        let hand = self.arms[k].bodies[6];
        let hp = *self.physics.bodies[hand].position();
        let bp = *self.physics.bodies[self.box_body].position();
        // The weld frame is the hand's own frame; on the box, the same frame
        // expressed relative to the box.
        let joint = FixedJointBuilder::new()
            .local_frame1(Pose::identity())
            .local_frame2(bp.inverse() * hp)
            .contacts_enabled(false)
            .build();
        let h = self
            .physics
            .impulse_joints
            .insert(hand, self.box_body, joint, true);
        self.grips[k] = Some(h);
    }

    /// Opens both grips.
    pub fn release(&mut self) {
        for g in &mut self.grips {
            if let Some(h) = g.take() {
                self.physics.impulse_joints.remove(h, true);
            }
        }
    }

    /// The force one hand applies on the box through its grip (robot frame),
    /// newtons; zero when not gripped.
    pub fn grip_force(&self, side: Side) -> Vec3 {
        let Some(h) = self.grips[arm_index(side)] else {
            return Vec3::zeros();
        };
        let j = self.joint(h);
        let hand = &self.physics.bodies[j.body1()];
        // Linear rows are along the axes of frame 1 (the hand's frame); the
        // stored impulse is the one applied to body 1, the hand, so the
        // box receives its opposite (checked: the two grips' forces on a
        // box carried at constant speed sum to +m g k).
        let r = nm(hand.rotation());
        let imp = Vec3::new(j.impulses[0], j.impulses[1], j.impulses[2]);
        -(r * imp) / self.substep()
    }
}

fn build_arm(
    physics: &mut PhysicsWorld,
    torso: RigidBodyHandle,
    side: Side,
    shoulder: Vec3,
    cfg: &TransferConfig,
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
    let mut bodies = [torso; 7];
    for (b, (com, mp)) in bodies.iter_mut().zip(specs.iter()) {
        *b = physics.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(gv(com))
                .additional_mass_properties(*mp)
                .can_sleep(false),
        );
    }
    // The pad: its inner face is the prehension point, facing the box (the
    // box lies on the hand's -x side for the right hand, +x for the left).
    let out = match side {
        Side::Right => 1.0,
        Side::Left => -1.0,
    };
    let pad_centre = hpt + Vec3::new(out * 0.5 * PAD_THICKNESS, 0.0, 0.0);
    let hand_com = specs[6].0;
    let pad = physics.insert_collider(
        ColliderBuilder::cuboid(0.5 * PAD_THICKNESS, PAD_HALF_SIDE, PAD_HALF_SIDE)
            .translation(gv(&(pad_centre - hand_com)))
            .density(0.0)
            .friction(1.0)
            .collision_groups(InteractionGroups::new(
                GROUP_PAD,
                GROUP_BOX,
                InteractionTestMode::And,
            )),
        Some(bodies[6]),
    );

    let limits = model.limits().copied();
    let mut joints = Vec::with_capacity(7);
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
            .contacts_enabled(false)
            .motor_model(MotorModel::ForceBased)
            .motor(0.0, 0.0, stiffness[i], damping[i])
            .motor_max_force(f64::MAX);
        if let Some(l) = &limits {
            b = b.limits([l.lower[i] - STOP_MARGIN, l.upper[i] + STOP_MARGIN]);
        }
        joints.push(
            physics
                .impulse_joints
                .insert(parent, bodies[i], b.build(), true),
        );
    }
    let joints: [ImpulseJointHandle; 7] = joints.try_into().unwrap_or_else(|_| unreachable!());
    Ok(ArmRig {
        model,
        bodies,
        joints,
        pad,
        command: zero,
        command_rate: zero,
        target: zero,
        stiffness,
        damping,
        ramp_rate: zero,
        expected_load: Vec3::zeros(),
    })
}

#[cfg(test)]
mod tests {
    //! The world on its own: the servos slew each commanded angle at no more
    //! than its Table 1 rate and clamp it to its range; the torque sensors
    //! at rest, nothing held, read melarm-core's gravity torques. Measured
    //! with the default physics (720 Hz, one sub-step): the largest error is
    //! 0.34 N m (on t1, 1.4e-3 of its 238 N m) at the first posture, 0.014
    //! N m at the second; the posture error is 1.2 mrad. The tolerances
    //! below (0.5 N m + 2e-3 of the torque, 2 mrad) leave a margin of about
    //! 2.9 on the torque and 1.6 on the posture.
    use super::*;
    use melarm_core::{Joints, Side, gravity_torques};

    const ABS_TOL: f64 = 0.5;
    const REL_TOL: f64 = 2e-3;

    fn settle(q: &Joints) -> World {
        let cfg = TransferConfig::default();
        let mut w = World::new(&cfg).expect("world");
        w.set_target(Side::Right, q);
        w.set_target(Side::Left, q);
        while w.time < 8.0 {
            w.step();
        }
        w
    }

    #[test]
    fn rest_torques_match_gravity_both_arms() {
        for q in [
            Joints::from([0.5, -0.3, 0.4, 0.6, -0.4, -0.3, 0.15]),
            Joints::from([-0.07, -0.06, 0.70, 0.82, -0.56, -0.44, 0.19]),
        ] {
            let w = settle(&q);
            for side in [Side::Right, Side::Left] {
                let qm = w.joint_angles(side);
                let t = w.transmitted_torques(side);
                let g = gravity_torques(&w.arms[arm_index(side)].model, &qm).unwrap();
                eprintln!(
                    "{side:?}: largest |reading - gravity| {:.3} N m, posture error {:.2e} rad",
                    (t - g).amax(),
                    (qm - q).amax()
                );
                for i in 0..7 {
                    let err = (t[i] - g[i]).abs();
                    assert!(
                        err <= ABS_TOL + REL_TOL * g[i].abs(),
                        "{side:?} joint {}: read {} N m, gravity {} N m",
                        i + 1,
                        t[i],
                        g[i]
                    );
                }
                // The posture tracks the command (gravity fed forward).
                assert!(
                    (qm - q).amax() < 2e-3,
                    "{side:?} posture error {:?}",
                    qm - q
                );
            }
        }
    }

    #[test]
    fn noisy_quantised_readings_stay_near_gravity() {
        let mut cfg = TransferConfig::default();
        cfg.sensors.torque_noise = 0.5;
        cfg.sensors.torque_quantum = 0.1;
        let mut w = World::new(&cfg).unwrap();
        let q = Joints::from([0.5, -0.3, 0.4, 0.6, -0.4, -0.3, 0.15]);
        w.set_target(Side::Left, &q);
        while w.time < 8.0 {
            w.step();
        }
        let g = gravity_torques(&w.arms[1].model, &w.joint_angles(Side::Left)).unwrap();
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
        // The mean of 400 readings with 0.5 N m noise lies within 0.2 N m (4 sigma
        // of the mean) plus the rest tolerance.
        assert!(
            (mean - g).amax() < 0.2 + ABS_TOL + REL_TOL * g.amax(),
            "{:?}",
            mean - g
        );
    }

    #[test]
    fn commands_respect_table1_rates_and_ranges() {
        let cfg = TransferConfig::default();
        let mut w = World::new(&cfg).unwrap();
        // Far outside every range: the target is clamped, the command slews.
        let far = Joints::from([3.0, -3.0, 3.0, -3.0, 3.0, 3.0, -3.0]);
        w.set_target(Side::Right, &far);
        let rates = w.arms[0].model.rates();
        let limits = *w.arms[0].model.limits().unwrap();
        let dt = cfg.physics.dt;
        let mut prev = w.arms[0].command;
        let mut prev_q = w.joint_angles(Side::Right);
        let mut t_prev = 0.0;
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
            // The measured joints follow within 10 % of the rate over 0.25 s.
            if w.time - t_prev >= 0.25 {
                let q = w.joint_angles(Side::Right);
                for i in 0..7 {
                    let v = (q[i] - prev_q[i]).abs() / (w.time - t_prev);
                    assert!(v <= rates[i] * 1.1, "joint {} measured at {v} rad/s", i + 1);
                }
                prev_q = q;
                t_prev = w.time;
            }
        }
        // And it got there: every joint at its clamped limit.
        let expected = Joints::from_fn(|i, _| far[i].clamp(limits.lower[i], limits.upper[i]));
        assert!((w.arms[0].command - expected).amax() < 1e-12);
    }
}
