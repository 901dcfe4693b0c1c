//! The model of the rig: the arms as the simulator builds them and as the
//! controllers believe them, the links' and pads' sizes, the friction of
//! the table and the box, and the table's slab. The physics ([`crate::world`])
//! and the exports ([`crate::export`]) both read them here, so that both
//! describe the same robot.

use melarm_core::{Arm, ArmParams, Side, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rapier3d_f64::prelude::Vector;

use crate::config::{Layout, TransferConfig};
use crate::error::SimError;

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
/// The mean friction radius of a uniformly pressed square pad of side
/// `2 h`, metres.
pub(crate) const PAD_FRICTION_RADIUS: f64 = 0.383 * 2.0 * PAD_HALF_SIDE;
/// Mechanical stops sit this far outside Table 1's ranges, radians, so that
/// the servos (which clamp to the ranges) never lean on them in normal work.
pub(crate) const STOP_MARGIN: f64 = 0.05;

/// Where the link body's own centre of mass must sit (fraction of its
/// length from the proximal joint) for the link plus `extra` kilograms at
/// its distal end (`at_end = true`) or at its proximal end to keep total
/// mass `m` with centre of gravity at `ratio`.
pub(crate) fn carved_ratio(m: f64, ratio: f64, extra: f64, at_end: bool) -> f64 {
    let end = if at_end { extra } else { 0.0 };
    (m * ratio - end) / (m - extra)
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
