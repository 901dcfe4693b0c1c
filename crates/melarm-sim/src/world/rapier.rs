//! The rapier3d engine: the [`RapierEngine`], its state, and its
//! [`Engine`] methods (most of the work is in the sibling modules: the
//! arms' build in `build`, the drives in `servo`, the vises in `grip`,
//! the contacts and the truth's parts in `sense`).

use melarm_core::{Joints, Mat3, STANDARD_GRAVITY, Side, Vec3};
use rapier3d_f64::prelude::*;

use super::build::{build_arm, build_box, build_table};
use super::{Grip, REVOLUTE_DOF, nm, nv};
use crate::config::{GripConfig, TransferConfig};
use crate::engine::{Engine, JointDrive};
use crate::error::SimError;

/// One arm's bodies, joints and colliders in rapier.
#[derive(Debug, Clone)]
pub(crate) struct RapierArm {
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
    /// Each joint's viscous friction, N m s/rad.
    pub viscous: [f64; 7],
}

/// The rapier3d (f64) plant: the arms as reduced-coordinate multibodies
/// with implicit springs, the vises as compliant joints with an
/// elasto-plastic friction element, colliders on every link, the table
/// and the box. The engine [`crate::Transfer::new`] runs on.
pub struct RapierEngine {
    /// The rapier state. Gravity is set along -z.
    pub(crate) physics: PhysicsWorld,
    /// `[right, left]`.
    pub(crate) arms: [RapierArm; 2],
    /// The box.
    pub(crate) box_body: RigidBodyHandle,
    /// The box's collider.
    pub(crate) box_collider: ColliderHandle,
    /// The table's collider.
    pub(crate) table: ColliderHandle,
    /// The vises while closed, `[right, left]`.
    pub(crate) grips: [Option<Grip>; 2],
    pub(crate) grip_cfg: GripConfig,
}

impl std::fmt::Debug for RapierEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierEngine")
            .field("grips", &self.grips)
            .finish_non_exhaustive()
    }
}

impl RapierEngine {
    /// Builds the scene of `cfg`: arms at home (hanging), the box resting
    /// on the table at `layout.box_start`, nothing gripped.
    ///
    /// # Errors
    /// [`SimError::Core`] if a core model cannot be built, or
    /// [`SimError::InvalidParameter`] for physics settings an arm cannot be
    /// built from.
    pub fn new(cfg: &TransferConfig) -> Result<RapierEngine, SimError> {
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
        let half = 0.5 * cfg.layout.shoulder_separation;
        let right = build_arm(&mut physics, Side::Right, Vec3::new(half, 0.0, 0.0), cfg)?;
        let left = build_arm(&mut physics, Side::Left, Vec3::new(-half, 0.0, 0.0), cfg)?;
        let table = build_table(&mut physics, &cfg.layout);
        let (box_body, box_collider) = build_box(&mut physics, cfg);
        Ok(RapierEngine {
            physics,
            arms: [right, left],
            box_body,
            box_collider,
            table,
            grips: [None, None],
            grip_cfg: cfg.grip,
        })
    }

    /// Joint `i` of arm `k`: its true angle and rate, radians and rad/s.
    fn joint(&self, k: usize, i: usize) -> (f64, f64) {
        // Every handle used here was created by this engine; multibody
        // joints are never removed.
        let (mb, id) = self
            .physics
            .multibody_joints
            .get(self.arms[k].joints[i])
            .expect("joint handle owned by RapierEngine");
        let link = mb.link(id).expect("link of an owned joint");
        (
            link.joint.coords()[REVOLUTE_DOF],
            mb.joint_velocity(link)[0],
        )
    }
}

/// The side of arm index `k`.
pub(super) fn side_of(k: usize) -> Side {
    if k == 0 { Side::Right } else { Side::Left }
}

impl Engine for RapierEngine {
    fn name(&self) -> &'static str {
        "rapier"
    }

    fn place_arm(&mut self, arm: usize, q: &Joints) {
        let now = self.joint_state(arm);
        let handles = self.arms[arm].joints;
        for (i, h) in handles.iter().enumerate() {
            if let Some((mb, id)) = self.physics.multibody_joints.get_mut(*h)
                && let Some(link) = mb.link_mut(id)
            {
                link.joint.apply_displacement(&[q[i] - now[i].0]);
            }
        }
        if let Some((mb, _)) = self.physics.multibody_joints.get_mut(handles[0]) {
            mb.forward_kinematics(&self.physics.bodies, true);
            mb.update_rigid_bodies(&mut self.physics.bodies, false);
        }
    }

    fn joint_state(&self, arm: usize) -> [(f64, f64); 7] {
        core::array::from_fn(|i| self.joint(arm, i))
    }

    fn drive(&mut self, arm: usize, drive: &[JointDrive; 7]) {
        self.set_actuators(arm, drive);
    }

    fn push_box(&mut self, force: [f64; 3]) {
        let b = &mut self.physics.bodies[self.box_body];
        b.reset_forces(false);
        if force != [0.0; 3] {
            b.add_force(Vector::new(force[0], force[1], force[2]), true);
        }
    }

    fn step(&mut self) -> Result<(), SimError> {
        self.cap_grips();
        self.physics.step();
        self.slide_grips();
        Ok(())
    }

    fn grip(&mut self, arm: usize) {
        self.close_vise(arm);
    }

    fn release(&mut self) {
        self.open_vises();
    }

    fn gripped(&self, arm: usize) -> bool {
        self.grips[arm].is_some()
    }

    fn slide(&self, arm: usize) -> ([f64; 2], f64) {
        self.grips[arm].map_or(([0.0; 2], 0.0), |g| (g.slid, g.turned))
    }

    fn pad_force(&self, arm: usize) -> f64 {
        self.pad_signal(arm)
    }

    fn grip_wrench(&self, arm: usize) -> (Vec3, Vec3) {
        let side = side_of(arm);
        (self.grip_force(side), self.grip_moment(side))
    }

    fn grasp_point(&self, arm: usize) -> Vec3 {
        self.grasp_point_of(arm)
    }

    fn box_pose(&self) -> (Vec3, Mat3) {
        let b = &self.physics.bodies[self.box_body];
        (nv(b.translation()), nm(b.rotation()))
    }

    fn contacts(&self, arm: usize) -> u8 {
        self.link_contacts(arm)
    }
}
