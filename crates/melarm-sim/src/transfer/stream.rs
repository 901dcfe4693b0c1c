//! Teleoperation: the master's streamed targets, each checked for both
//! arms before it is followed, and the end of the stream.

use melarm_core::{Mat3, Vec3};

use super::Transfer;
use crate::error::SimError;
use crate::master::{Event, MasterMode, TargetStatus, is_rotation};

/// Checks a box rotation given as a target: finite, orthonormal (within
/// [`melarm_core::ROTATION_TOLERANCE`]) and proper (determinant +1, not a
/// reflection).
///
/// # Errors
/// [`SimError::InvalidParameter`] named `rotation`: for a non-finite entry
/// (the value is that entry), a matrix that is not orthonormal (the value is
/// max |R^T R - I|), or a reflection (the value is the determinant, -1).
pub fn check_box_rotation(r: &Mat3) -> Result<(), SimError> {
    if let Some(v) = r.iter().find(|v| !v.is_finite()) {
        return Err(SimError::InvalidParameter {
            name: "rotation",
            value: *v,
            reason: "must be finite",
        });
    }
    if is_rotation(r) {
        return Ok(());
    }
    let orthonormality = (r.transpose() * r - Mat3::identity()).amax();
    if orthonormality <= melarm_core::ROTATION_TOLERANCE {
        // Orthonormal with determinant -1: a mirror image, which no rigid
        // motion of the box can reach.
        return Err(SimError::InvalidParameter {
            name: "rotation",
            value: r.determinant(),
            reason: "is a reflection, not a rotation (the value is its determinant; a rotation's \
                     is +1): are its axes a left-handed frame?",
        });
    }
    Err(SimError::InvalidParameter {
        name: "rotation",
        value: orthonormality,
        reason: "must be a proper rotation matrix (the value is max |R^T R - I|)",
    })
}
use crate::phase::Phase;

impl Transfer {
    /// Switches the master to streamed targets (teleoperation): from now on
    /// it does not follow the planned path but moves the box toward the
    /// targets given by [`Transfer::set_master_target`], at most
    /// `cfg.speed` and `cfg.angular_speed`, the slave correcting by force
    /// as usual. Until a target is given it holds.
    pub fn use_stream(&mut self) {
        if !matches!(self.master.mode, MasterMode::Stream { .. }) {
            self.master.mode = MasterMode::Stream {
                target: None,
                pending: None,
                finished: false,
            };
        }
    }

    /// Sets the master's box target: the box centre in the robot frame
    /// (metres) and, optionally, its rotation (`None`: as it is now). The
    /// move from the commanded pose to it is checked for both arms (every
    /// 2 mm, the planning margin kept inside the joint limits, the slave
    /// through its own model with its correction, no branch jump, not
    /// below the table)
    /// and followed only if it passes; a refused target is logged in
    /// [`Transfer::events`] and changes nothing: the master goes on to the
    /// target it accepted before (holds, if it has arrived there). Before the
    /// grip closes a target is kept and checked then. Switches to streamed
    /// targets ([`Transfer::use_stream`]).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a non-finite position or a
    /// rotation that is not a proper rotation ([`check_box_rotation`]).
    pub fn set_master_target(
        &mut self,
        box_position: Vec3,
        box_rotation: Option<Mat3>,
    ) -> Result<TargetStatus, SimError> {
        if let Some(v) = box_position.iter().find(|v| !v.is_finite()) {
            return Err(SimError::InvalidParameter {
                name: "position",
                value: *v,
                reason: "must be finite",
            });
        }
        if let Some(r) = &box_rotation {
            check_box_rotation(r)?;
        }
        self.use_stream();
        let rotation = box_rotation.unwrap_or(self.master.box_rotation);
        if self.phase() < Phase::Transfer {
            if let MasterMode::Stream { pending, .. } = &mut self.master.mode {
                *pending = Some((box_position, rotation));
            }
            return Ok(TargetStatus::Pending);
        }
        if self.phase() > Phase::Transfer {
            return Ok(self.refuse(
                &box_position,
                "the box is being placed: no more targets are followed".to_string(),
            ));
        }
        Ok(self.offer(box_position, rotation))
    }

    /// Ends the stream of targets: the master finishes its move to the last
    /// accepted target, then the box is placed and released as at the end
    /// of a planned path.
    pub fn place(&mut self) {
        self.use_stream();
        if let MasterMode::Stream { finished, .. } = &mut self.master.mode {
            *finished = true;
        }
    }

    /// Refuses a target: logged, and nothing else changes. Keeping the
    /// accepted target means a refusal never cancels the move under way,
    /// so the goal the run is measured against stays the last accepted
    /// target.
    fn refuse(&mut self, target: &Vec3, reason: String) -> TargetStatus {
        self.master.hold = true;
        self.events.push(Event {
            t: self.world.time,
            after_grip: self.grip_time.map(|g| self.world.time - g),
            kind: "target_refused".to_string(),
            target: [target.x, target.y, target.z],
            reason: reason.clone(),
        });
        TargetStatus::Refused { reason }
    }

    /// Offers a streamed target to the master: followed if its move passes
    /// the check, refused (and logged) if not.
    pub(super) fn offer(&mut self, p: Vec3, r: Mat3) -> TargetStatus {
        match self.master.check_move(&self.plan, &self.slave, &(p, r)) {
            Ok(()) => {
                self.master.hold = false;
                if let MasterMode::Stream { target, .. } = &mut self.master.mode {
                    *target = Some((p, r));
                }
                TargetStatus::Accepted
            }
            Err(reason) => self.refuse(&p, reason),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn refusal(r: &Mat3) -> (f64, &'static str) {
        match check_box_rotation(r) {
            Err(SimError::InvalidParameter {
                name: "rotation",
                value,
                reason,
            }) => (value, reason),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_rotation_passes_and_a_reflection_is_named_by_its_determinant() {
        let r = Rotation3::from_euler_angles(0.3, -0.2, 1.1).into_inner();
        assert!(check_box_rotation(&r).is_ok());
        // Mirrored in z: orthonormal, determinant -1.
        let (value, reason) = refusal(&(r * Mat3::from_diagonal(&Vec3::new(1.0, 1.0, -1.0))));
        assert!((value + 1.0).abs() < 1e-12, "{value}");
        assert!(reason.contains("reflection"), "{reason}");
        // Not orthonormal: the departure, and not called a reflection.
        let (value, reason) = refusal(&(r * 1.1));
        assert!((value - 0.21).abs() < 1e-9, "{value}");
        assert!(!reason.contains("reflection"), "{reason}");
        let mut nan = r;
        nan[(1, 2)] = f64::NAN;
        let (value, reason) = refusal(&nan);
        assert!(value.is_nan() && reason == "must be finite");
    }
}
