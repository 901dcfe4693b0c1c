//! Teleoperation: the master's streamed targets, each checked for both
//! arms before it is followed, and the end of the stream.

use melarm_core::{Mat3, Vec3};

use super::Transfer;
use crate::error::SimError;
use crate::master::{Event, MasterMode, TargetStatus, is_rotation};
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
    /// [`Transfer::events`] and the master holds where it is. Before the
    /// grip closes a target is kept and checked then. Switches to streamed
    /// targets ([`Transfer::use_stream`]).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a non-finite position or a
    /// rotation that is not a proper rotation (within
    /// [`melarm_core::ROTATION_TOLERANCE`]).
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
        if let Some(r) = &box_rotation
            && !is_rotation(r)
        {
            return Err(SimError::InvalidParameter {
                name: "rotation",
                value: (r.transpose() * r - Mat3::identity()).amax(),
                reason: "must be a proper rotation matrix (the value is max |R^T R - I|)",
            });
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

    fn refuse(&mut self, target: &Vec3, reason: String) -> TargetStatus {
        self.master.hold = true;
        if let MasterMode::Stream { target: t, .. } = &mut self.master.mode {
            *t = None;
        }
        self.events.push(Event {
            t: self.world.time,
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
