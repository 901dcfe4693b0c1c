//! The master (right) arm: it steps its prehension point toward the goal by
//! `Delta P` per master tick, regardless of force, either along the planned
//! path (lift, carry, lower) or toward box targets streamed by an operator
//! (the paper's manual mode: "controlled manually by a master manipulator
//! and joysticks", Section 2).
//!
//! The master commands a box pose (centre in the robot frame R, rotation);
//! its hand target is the gripped hand point moved rigidly with it.

use melarm_core::{Arm, Joints, Mat3, Vec3};
use nalgebra::{Rotation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::plan::{PATH_SAMPLE, PathFault, Plan, check_samples, solve_command};
use crate::slave::Slave;

/// What the master follows.
// One value per run: the size difference between the variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum MasterMode {
    /// The planned path, by arc length.
    Path {
        /// Arc length travelled, metres.
        s: f64,
    },
    /// Streamed targets.
    Stream {
        /// The accepted target it moves to (box centre in R, rotation).
        target: Option<(Vec3, Mat3)>,
        /// A target given before the grip, checked when the grip closes.
        pending: Option<(Vec3, Mat3)>,
        /// No more targets will come: place the box once at the target.
        finished: bool,
    },
}

/// How a streamed target was taken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum TargetStatus {
    /// Checked and accepted: the master moves to it.
    Accepted,
    /// Given before the grip closed: it is checked then.
    Pending,
    /// Not followed: the master keeps to the target it accepted before.
    Refused {
        /// Why, as a sentence.
        reason: String,
    },
}

/// Something the run reports beyond its log rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Simulated time since the run started, seconds.
    pub t: f64,
    /// Seconds after the grips closed (the time base of a teleoperation
    /// stream's `t`); `None` before the grip.
    #[serde(default)]
    pub after_grip: Option<f64>,
    /// What happened: `"target_refused"`.
    pub kind: String,
    /// The box-centre target concerned (robot frame), metres.
    pub target: [f64; 3],
    /// Why, as a sentence.
    pub reason: String,
}

/// The master controller.
pub(crate) struct Master {
    /// Its model of itself.
    pub arm: Arm,
    /// Hand rotation with the box as planned (rotation of the plan).
    pub rotation: Mat3,
    /// Where the hand is sent now (S).
    pub hand: Vec3,
    /// The hand point where the grip closed (S).
    pub grip: Vec3,
    /// The box centre it commands (R).
    pub centre: Vec3,
    /// The box rotation it commands.
    pub box_rotation: Mat3,
    /// Step per master tick, metres.
    pub step: f64,
    /// Rotation step per master tick, radians.
    pub angular_step: f64,
    pub mode: MasterMode,
    /// The last target offered was refused (the master keeps to the one
    /// accepted before).
    pub hold: bool,
    /// The planning margin, radians: kept by every checked move, and by
    /// the commanded postures where the target allows.
    pub margin: f64,
}

impl Master {
    /// The hand point (S) that holds the box at `centre`, `rotation`: the
    /// grip point moved with the box. With the plan's rotation the second
    /// term is exactly zero, so the path's arithmetic is that of a pure
    /// translation.
    pub fn hand_for(&self, plan: &Plan, centre: &Vec3, rotation: &Mat3) -> Vec3 {
        let start = plan.waypoints[0];
        let lever = self.grip - (start - plan.right_shoulder);
        self.grip + (centre - start) + (rotation - plan.box_rotation) * lever
    }

    /// The hand rotation for a box rotation.
    pub fn hand_rotation(&self, box_rotation: &Mat3) -> Mat3 {
        box_rotation * self.rotation
    }

    /// One master tick in the transfer phase: advance the commanded box
    /// pose and return the joint solution for it.
    pub fn advance(&mut self, plan: &Plan) -> Result<Joints, melarm_core::Error> {
        match &mut self.mode {
            MasterMode::Path { s } => {
                *s = (*s + self.step).min(plan.length());
                self.centre = plan.at(*s);
            }
            MasterMode::Stream { target, .. } => {
                if let Some((p, r)) = *target {
                    let d = p - self.centre;
                    let n = d.norm();
                    self.centre = if n <= self.step {
                        p
                    } else {
                        self.centre + d * (self.step / n)
                    };
                    self.box_rotation = rotate_toward(&self.box_rotation, &r, self.angular_step);
                }
            }
        }
        self.hand = self.hand_for(plan, &self.centre, &self.box_rotation);
        solve_command(
            &self.arm,
            &self.hand,
            &self.hand_rotation(&self.box_rotation),
            self.margin,
        )
    }

    /// Whether the master has finished its motion: the end of the path, or
    /// the last streamed target reached after the stream ended.
    pub fn arrived(&self, plan: &Plan) -> bool {
        match &self.mode {
            MasterMode::Path { s } => *s >= plan.length(),
            MasterMode::Stream {
                target, finished, ..
            } => {
                *finished && target.is_none_or(|(p, r)| p == self.centre && r == self.box_rotation)
            }
        }
    }

    /// Checks the straight move from the commanded pose to a target for
    /// both arms (the master's true geometry and the slave's aim through
    /// its own model, with its correction so far), every 2 mm and every
    /// `angular_step`, each posture keeping the planning margin.
    pub fn check_move(
        &self,
        plan: &Plan,
        slave: &Slave,
        target: &(Vec3, Mat3),
    ) -> Result<(), String> {
        let (p, r) = *target;
        if p.z < plan.resting_z - 1e-9 {
            return Err(format!(
                "the box centre cannot go below {:.3} m (box resting on the table)",
                plan.resting_z
            ));
        }
        let from = (self.centre, self.box_rotation);
        let angle = angle_between(&from.1, &r);
        let n = ((p - from.0).norm() / PATH_SAMPLE)
            .max(angle / self.angular_step.max(1e-6))
            .ceil()
            .max(1.0) as usize;
        let q0 = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(from.1));
        let q1 = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        check_samples(&self.arm, &slave.arm, self.margin, n, |k, n| {
            let u = k as f64 / n as f64;
            let c = from.0 + (p - from.0) * u;
            let rot = if angle > 0.0 {
                q0.slerp(&q1, u).to_rotation_matrix().into_inner()
            } else {
                from.1
            };
            let hand = self.hand_for(plan, &c, &rot);
            let x_b = rot.column(0).into_owned();
            (
                c,
                [
                    (hand, self.hand_rotation(&rot)),
                    (slave.aim_point(&hand, &x_b), rot * slave.rotation),
                ],
            )
        })
        .map(|_| ())
        .map_err(|f: PathFault| f.describe())
    }
}

/// Angle of the rotation taking `a` to `b`, radians.
fn angle_between(a: &Mat3, b: &Mat3) -> f64 {
    let c = ((b * a.transpose()).trace() - 1.0) * 0.5;
    c.clamp(-1.0, 1.0).acos()
}

/// `from` turned toward `to` by at most `max` radians (geodesic).
fn rotate_toward(from: &Mat3, to: &Mat3, max: f64) -> Mat3 {
    let angle = angle_between(from, to);
    if angle <= max {
        return *to;
    }
    let q0 = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*from));
    let q1 = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*to));
    q0.slerp(&q1, max / angle).to_rotation_matrix().into_inner()
}

/// Checks that `r` is a proper rotation within melarm-core's tolerance.
pub(crate) fn is_rotation(r: &Mat3) -> bool {
    r.iter().all(|v| v.is_finite())
        && (r.transpose() * r - Mat3::identity()).amax() <= melarm_core::ROTATION_TOLERANCE
        && (r.determinant() - 1.0).abs() <= melarm_core::ROTATION_TOLERANCE
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_steps_are_bounded_and_arrive() {
        let a = Mat3::identity();
        let b = Rotation3::from_euler_angles(0.0, 0.0, 0.45).into_inner();
        let mut r = a;
        let mut n = 0;
        while r != b {
            let next = rotate_toward(&r, &b, 0.1);
            assert!(angle_between(&r, &next) <= 0.1 + 1e-12);
            r = next;
            n += 1;
            assert!(n < 10);
        }
        assert_eq!(n, 5);
        assert!(is_rotation(&b));
        assert!(!is_rotation(&(b * 1.01)));
    }
}
