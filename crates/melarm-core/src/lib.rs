//! # melarm-core
//!
//! The kinematics and statics of MELARM, the 7-joint anthropomorphous arm of
//! Nakano, Ozaki, Ishida and Kato (4th ISIR, 1974), in closed form, exact to
//! rounding, with no heap and no `std`.
//!
//! | paper | what | here |
//! |---|---|---|
//! | Eqs 1-4 | rotation chain `C_e`, `C_w`, `C_h` | [`fk`], [`rot_x`], [`rot_y`], [`rot_z`] |
//! | Eqs 5-6 | elbow, wrist, prehension points | [`fk`] ([`Pose`]) |
//! | Eqs 7-8 | lowest-elbow IK for t1..t4 (corrected forms) | [`lowest_elbow`], [`ik_wrist`], [`elbow_circle`] |
//! | beyond | swivel family, lowest feasible elbow | [`Swivel`], [`lowest_feasible_swivel`] |
//! | beyond | exact feasible swivel set, every solution, path following | [`feasible_swivels`], [`ik_all`], [`Swivel::Nearest`], [`batch::ik_path`] |
//! | Eqs 9-11 | hand direction t5..t7 (with `Cx(t7)`) | [`hand_angles`], [`ik`] |
//! | Eqs 12-18 | gravity torques (with `C_w` in 16-18) | [`gravity_torques`], [`potential_energy`] |
//! | Eqs 19-25 | external-force torques, Jacobian | [`external_torques`], [`jacobian`], [`joint_axes`] |
//! | Conclusion 2 | hand force from joint torques | [`estimate_force`] |
//! | Eq 26 | grasp geometry between the shoulders | [`transfer`] |
//! | Eq 27 | secant path correction | [`transfer::secant_correction`] |
//! | beyond | any spherical-revolute-spherical arm (the KUKA iiwa and its kin) from a chain of joints | [`Arm::from_chain`], [`ChainSpec`] |
//! | beyond | SIMD level chosen at run time; batches with postures in the vector lanes | [`simd::SimdLevel`], [`batch`] |
//!
//! ## Conventions
//! SI units and radians. The right shoulder frame S has `i` to the robot's
//! right, `j` forward, `k` up; with all angles zero the arm hangs straight
//! down. Positive t1 swings the arm forward, negative t2 outward. The left arm
//! ([`Side::Left`]) is the mirror image: in its own, parallel, shoulder frame
//! S' the same angles give the mirrored posture. Torques are those applied
//! *on* the joints (by gravity, by a force at the hand): minus a rigid-body
//! library's generalized gravity. The equations' misprints are corrected as
//! `docs/paper.md` (in the repository) sets out, each with the test that
//! checks it; each function's docs name the form used.
//!
//! ## Other S-R-S arms
//! MELARM is one arm of a family: three shoulder axes meeting at a point,
//! an elbow, three wrist axes meeting at a point. [`Arm::from_chain`] takes
//! any such arm as a robot description states it (joint origins and axes,
//! limits, rates, each body's mass and centre of gravity, a tool frame),
//! finds the fixed transforms that make it MELARM's chain (a base rotation,
//! a sign and a zero offset per joint, a tool offset), and refuses an arm
//! that is not S-R-S within [`SRS_TOLERANCE`] with an [`Error::NotSrs`]
//! naming the joints. FK, the statics, force estimation, IK at a swivel,
//! every solution at a swivel ([`ik_all`]), the exact feasible swivel set,
//! the lowest feasible elbow, [`Swivel::Nearest`] and [`batch::ik_path`]
//! serve such an arm in its own base frame and its own joint angles. Three
//! things differ: [`Swivel::Lowest`] is the elbow circle's point lowest
//! along the base frame's `-z`; [`Swivel::LowestFeasible`] is the posture
//! of least potential energy within the limits, which with the bodies'
//! centres off the link lines is not the lowest feasible elbow (it is
//! found exactly, by branch and bound on the energy along each feasible
//! arc); and the shoulder's and wrist's second branches, which Table 1's
//! ranges exclude, are candidates (eight solutions at a swivel). The
//! batches go item by item for such an arm; the SIMD kernels are MELARM's.
//!
//! ## Design
//! [`Arm`] is a small validated `Copy` model; every algorithm is a free
//! function `f(&arm, inputs) -> Result<output>` on fixed-size nalgebra types.
//! No input panics: NaN, infinities, unreachable targets and singular
//! postures come back as [`Error`]. [`batch`] runs the same functions over
//! caller-provided slices, with one `Result` per item or, in the flat
//! `*_into` forms, plain `[f64; N]` rows, NaN for a failing item and the
//! first failure as a [`batch::BatchError`].
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]

// `std` brings the compiler's square root (see `math::sqrt`) and, later,
// run-time detection of the SIMD level.
#[cfg(all(feature = "std", not(test)))]
extern crate std;

// The unit tests share the integration tests' iiwa-shaped chain, which
// names this crate by its own name.
#[cfg(test)]
extern crate self as melarm_core;

pub mod batch;
mod chain_ik;
mod energy;
mod error;
mod ik;
mod kinematics;
mod math;
mod model;
mod nearest;
pub mod simd;
mod srs;
mod statics;
mod swivel;
pub mod transfer;

pub use error::{Error, Result, Short, Singularity};
pub use ik::{
    ElbowCircle, IkSolution, MAX_SWIVEL, ROTATION_TOLERANCE, Swivel, Target, WristSolution,
    elbow_circle, hand_angles, ik, ik_wrist, lowest_elbow, lowest_feasible_swivel,
};
pub use kinematics::{JointAxes, Pose, fk, joint_axes};
pub use math::{mirror_rotation, mirror_vector, rot_x, rot_y, rot_z};
pub use model::{
    Arm, ArmParams, JointLimits, LIMIT_SNAP, MAX_GRAVITY, MAX_LENGTH, MAX_MASS, STANDARD_GRAVITY,
    Side,
};
pub use srs::{ChainJoint, ChainSpec, Frame, SRS_TOLERANCE};
pub use statics::{
    ForceEstimate, MAX_FORCE_CONDITION, estimate_force, external_torques, gravity_torques,
    jacobian, jacobian_condition, potential_energy,
};
pub use swivel::{
    Arc, Bound, Choice, FeasibleSwivels, MAX_ARCS, Solutions, SwivelSet, feasible_swivels, ik_all,
};

/// A 3-vector of `f64` (points, forces).
pub type Vec3 = nalgebra::Vector3<f64>;
/// A 4-vector of `f64` (joints 1-4).
pub type Vec4 = nalgebra::Vector4<f64>;
/// A 3x3 matrix of `f64` (rotations).
pub type Mat3 = nalgebra::Matrix3<f64>;
/// Seven joint angles `[t1, ..., t7]` (radians) or torques (N m).
pub type Joints = nalgebra::SVector<f64, 7>;
/// The 3x7 linear Jacobian of the prehension point.
pub type Jacobian = nalgebra::SMatrix<f64, 3, 7>;

/// Whether every joint of `q` lies within the arm's limits (always true for
/// an arm without limits; false for a non-finite angle).
pub fn within_limits(arm: &Arm, q: &Joints) -> bool {
    check_limits(arm, q).is_ok()
}

/// The first joint of `q` outside the arm's limits, as an error.
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite angle; [`Error::JointLimit`] for the
/// first joint outside its range.
pub fn check_limits(arm: &Arm, q: &Joints) -> Result<()> {
    math::finite_joints(q, "q")?;
    match arm.limits() {
        Some(l) => l.check(q.as_slice(), 0),
        None => Ok(()),
    }
}
