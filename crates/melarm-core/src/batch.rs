//! Batch forms: many inputs to many outputs in caller-provided slices, one
//! `Result` per item, no allocation. A length mismatch is the only error of
//! the call itself.

use crate::ik::{IkSolution, Swivel, Target, WristSolution};
use crate::kinematics::Pose;
use crate::statics::ForceEstimate;
use crate::{Arm, Error, Jacobian, Joints, Mat3, Result, Vec3};

#[inline]
fn same_len(what: &'static str, expected: usize, actual: usize) -> Result<()> {
    if expected == actual {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            what,
            expected,
            actual,
        })
    }
}

/// [`crate::fk`] over a slice.
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn fk_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Pose>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    for (o, q) in out.iter_mut().zip(q) {
        *o = crate::fk(arm, q);
    }
    Ok(())
}

/// [`crate::ik_wrist`] over a slice.
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != wrists.len()`.
pub fn ik_wrist_batch(
    arm: &Arm,
    wrists: &[Vec3],
    swivel: Swivel,
    out: &mut [Result<WristSolution>],
) -> Result<()> {
    same_len("out", wrists.len(), out.len())?;
    for (o, w) in out.iter_mut().zip(wrists) {
        *o = crate::ik_wrist(arm, w, swivel);
    }
    Ok(())
}

/// [`crate::ik`] over slices of positions and rotations.
///
/// # Errors
/// [`Error::LengthMismatch`] if the three slices differ in length.
pub fn ik_batch(
    arm: &Arm,
    target: Target,
    positions: &[Vec3],
    rotations: &[Mat3],
    swivel: Swivel,
    out: &mut [Result<IkSolution>],
) -> Result<()> {
    same_len("rotations", positions.len(), rotations.len())?;
    same_len("out", positions.len(), out.len())?;
    for ((o, p), r) in out.iter_mut().zip(positions).zip(rotations) {
        *o = crate::ik(arm, target, p, r, swivel);
    }
    Ok(())
}

/// [`crate::gravity_torques`] over a slice.
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn gravity_torques_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Joints>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    for (o, q) in out.iter_mut().zip(q) {
        *o = crate::gravity_torques(arm, q);
    }
    Ok(())
}

/// [`crate::external_torques`] over slices of postures and forces.
///
/// # Errors
/// [`Error::LengthMismatch`] if the slices differ in length.
pub fn external_torques_batch(
    arm: &Arm,
    q: &[Joints],
    forces: &[Vec3],
    out: &mut [Result<Joints>],
) -> Result<()> {
    same_len("forces", q.len(), forces.len())?;
    same_len("out", q.len(), out.len())?;
    for ((o, q), f) in out.iter_mut().zip(q).zip(forces) {
        *o = crate::external_torques(arm, q, f);
    }
    Ok(())
}

/// [`crate::jacobian`] over a slice.
///
/// # Errors
/// [`Error::LengthMismatch`] if `out.len() != q.len()`.
pub fn jacobian_batch(arm: &Arm, q: &[Joints], out: &mut [Result<Jacobian>]) -> Result<()> {
    same_len("out", q.len(), out.len())?;
    for (o, q) in out.iter_mut().zip(q) {
        *o = crate::jacobian(arm, q);
    }
    Ok(())
}

/// [`crate::estimate_force`] over slices of postures and measured torques.
///
/// # Errors
/// [`Error::LengthMismatch`] if the slices differ in length.
pub fn estimate_force_batch(
    arm: &Arm,
    q: &[Joints],
    measured: &[Joints],
    out: &mut [Result<ForceEstimate>],
) -> Result<()> {
    same_len("measured", q.len(), measured.len())?;
    same_len("out", q.len(), out.len())?;
    for ((o, q), t) in out.iter_mut().zip(q).zip(measured) {
        *o = crate::estimate_force(arm, q, t);
    }
    Ok(())
}
