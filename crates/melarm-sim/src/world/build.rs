//! Building the world: each arm's bodies, multibody joints and link
//! colliders, the collision groups, the table and the box.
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
//! # Colliders
//! Every link carries a capsule: upper arm, forearm and hand. Links collide
//! with the table, with the other arm, and (upper arm and forearm) with the
//! box; the hand's contact with the box is its pads'. While a vise is
//! closed its pad stops colliding with the box, so that the load passes
//! through the grip alone. [`crate::Truth::contact`] reports, per arm, what
//! its links touch; the safety monitor fails a run when a touch persists
//! past a debounce.

use melarm_core::{ArmParams, Joints, Side, Vec3, joint_axes};
use rapier3d_f64::prelude::*;

use super::rapier::RapierArm;
use super::{gv, nv};
use crate::config::{Layout, TransferConfig};
use crate::error::SimError;
use crate::rig::{
    BOX_FRICTION, HAND_CAPSULE_SHORT, LINK_RADIUS, PAD_HALF_SIDE, PAD_THICKNESS, STOP_MARGIN,
    TABLE_FRICTION, box_inertia, carved_ratio, rod_inertia, sim_arm_model, table_slab,
};

const GROUP_BOX: Group = Group::GROUP_1;
const GROUP_PAD: Group = Group::GROUP_2;
const GROUP_TABLE: Group = Group::GROUP_3;
const GROUP_RIGHT: Group = Group::GROUP_4;
const GROUP_LEFT: Group = Group::GROUP_5;
/// Upper arms and forearms (these touch the box; hands do not).
const GROUP_LINK: Group = Group::GROUP_6;

/// The pads' collision groups: they touch the box alone.
fn pad_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_PAD, GROUP_BOX, InteractionTestMode::And)
}

/// A link capsule's collision groups: the table, the other arm and (upper
/// arm and forearm, `touches_box`) the box; nothing when `on` is false.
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

/// One arm hanging from its `shoulder` point (in R) at home, its joints'
/// friction set from `cfg`.
pub(super) fn build_arm(
    physics: &mut PhysicsWorld,
    side: Side,
    shoulder: Vec3,
    cfg: &TransferConfig,
) -> Result<RapierArm, SimError> {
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
    for i in 0..7 {
        let anchor = s + ax.points[i];
        let parent = if i == 0 { torso } else { bodies[i - 1] };
        let parent_pos = nv(physics.bodies[parent].translation());
        let child_pos = specs[i].0;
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
    // The joints' dry friction: rapier's multibody joint friction (an
    // impulse bounded by the Coulomb torque times the step, solved with
    // the other constraints), so a joint at rest sticks exactly.
    for (i, h) in joints.iter().enumerate() {
        if let Some((mb, id)) = physics.multibody_joints.get_mut(*h) {
            let dof = mb.link(id).map(|l| l.assembly_id());
            if let Some(dof) = dof {
                mb.frictions_mut()[dof] = cfg.servo.coulomb_friction[i];
            }
        }
    }
    let prehension = gv(&(hpt - hand_com));
    Ok(RapierArm {
        bodies,
        torso,
        joints,
        pad,
        links,
        prehension,
        viscous: cfg.servo.viscous_friction,
    })
}

/// The gain of a first-order lag of time constant `tau` over one step
/// `dt`: `1 - exp(-dt / tau)`, the exact response to an input held over
/// the step, so the lag's time constant does not depend on the rate; 1
/// (no lag) for `tau` 0.
pub(super) fn lag_gain(tau: f64, dt: f64) -> f64 {
    if tau > 0.0 {
        -(-dt / tau).exp_m1()
    } else {
        1.0
    }
}

/// The table's fixed slab ([`table_slab`]) and its collider.
pub(super) fn build_table(physics: &mut PhysicsWorld, l: &Layout) -> ColliderHandle {
    let (table_centre, table_half) = table_slab(l);
    let table_body = physics.insert_body(RigidBodyBuilder::fixed().translation(gv(&table_centre)));
    physics.insert_collider(
        ColliderBuilder::cuboid(table_half.x, table_half.y, table_half.z)
            .friction(TABLE_FRICTION)
            .collision_groups(InteractionGroups::new(
                GROUP_TABLE,
                GROUP_BOX | GROUP_RIGHT | GROUP_LEFT,
                InteractionTestMode::And,
            )),
        Some(table_body),
    )
}

/// The box, resting on the table at `layout.box_start`: its body and its
/// collider.
pub(super) fn build_box(
    physics: &mut PhysicsWorld,
    cfg: &TransferConfig,
) -> (RigidBodyHandle, ColliderHandle) {
    let l = &cfg.layout;
    let [bx, by, bz] = l.box_size;
    let m = cfg.box_mass;
    let box_inertia = gv(&box_inertia(m, &l.box_size));
    physics.insert(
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
    )
}

#[cfg(test)]
mod tests {
    //! The colliders: a link that reaches into the table touches it, and
    //! the table pushes back.
    use crate::config::TransferConfig;
    use crate::world::{CONTACT_TABLE, World};
    use melarm_core::{Joints, Side};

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
            w.step().unwrap();
            seen[0] |= w.contacts(Side::Right);
            seen[1] |= w.contacts(Side::Left);
        }
        assert_eq!(seen, [CONTACT_TABLE; 2]);
        assert_eq!(w.truth().contact, [CONTACT_TABLE; 2]);
        // The table is solid: the arm stops short of its command.
        assert!(w.true_angles(Side::Right)[0] < 0.2 - 1e-3);
    }
}
