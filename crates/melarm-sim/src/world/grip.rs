//! The vises: closing and opening them on the box, the friction caps that
//! bound what they carry, the slip sensors and the grip force.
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

use melarm_core::{Side, Vec3};
use rapier3d_f64::prelude::*;

use super::{Grip, World, nm, nv};
use crate::rig::{PAD_HALF_SIDE, arm_index};

/// The rotation vector (axis times angle) of a rotation.
fn rotation_vector(r: &Rotation) -> Vec3 {
    let (axis, angle) = r.to_axis_angle();
    nv(axis) * angle
}

impl World {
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
    pub(super) fn cap_grips(&mut self) {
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
    pub(super) fn grip_wrench_local(&self, side: Side) -> (Vec3, Vec3) {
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
