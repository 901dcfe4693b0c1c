//! The servos: where each arm heads (targets, slewed at Table 1's rates),
//! the servo law with its feed-forward and torque limits, and the physics
//! step that applies them.
//!
//! The servo law is the [`World`]'s, the same on every engine: it hands
//! the engine each joint's [`JointDrive`] (spring, damper, rest point,
//! constant torque) for the coming step. How rapier applies a drive is
//! [`RapierEngine::set_actuators`]'s.
//!
//! # Servos
//! Each joint is a series-elastic position servo: a spring of stiffness `k`
//! and a damper `d` between the joint and its setpoint, integrated
//! *implicitly* by rapier's multibody solver (`MultibodyJoint::set_spring`
//! and the multibody damping), so it is stable and rate-independent at any
//! stiffness. The actuator torque, in the joint's positive sense, is
//! `u = k (c - o - q) + d (c' - q') - ff`, with `c` the slewed command, `c'`
//! its rate, `o` the encoder offset (the servo closes its loop on the
//! encoder), and `ff` the gravity and expected-load torques of the arm's
//! *own believed model* fed forward. `u` saturates at the joint's torque
//! limit ([`crate::ServoConfig::torque_limit`]): the spring's rest point is
//! placed where it pulls with exactly the limit at the start of the step.
//!
//! # Actuator dynamics
//! An actuator does not deliver its command at once: t1-t4 are
//! electro-hydraulic, t5-t7 electric, each with a first-order lag of time
//! constant `lag` ([`crate::ServoConfig::actuator_lag`]). The lag is put on
//! what the actuator is *commanded*: the setpoint `c` and the feed-forward
//! `ff` reach the spring as `c_f`, `ff_f` with `c_f' = (c - c_f) / lag`,
//! and the servo law above runs on them. The spring itself stays
//! instantaneous and implicit. That is where the lag can sit at every
//! physics rate: a lag on the spring's *torque* would make the
//! 1e5 N m/rad spring an explicit force one step old, which at 480 Hz on a
//! link of a few kg m^2 is past the explicit stability limit (`dt <
//! 2 / omega`, `omega = sqrt(k / I)`, for the hand's joints about
//! 0.02 kg m^2 gives `omega` 1000 rad/s: it needs 2 ms steps at most, and
//! the lag would add phase). It is also the physics of the rig: the
//! series stiffness is the torsion bar's and the oil column's elasticity,
//! which answer a load without the valve; what lags is the valve (or the
//! motor's current) following the servo's command. The lag is
//! integrated exactly for a command held over the step (`c_f += (1 -
//! exp(-dt / lag)) (c - c_f)`), so its time constant is the same at every
//! rate; the command ramps between task ticks, so what differs between
//! rates is the sampling of the ramp, first order in `dt`.
//!
//! # Joint friction
//! Each joint has Coulomb and viscous friction
//! ([`crate::ServoConfig::coulomb_friction`], `viscous_friction`). The
//! Coulomb part is rapier's multibody joint friction: a velocity
//! constraint on the joint whose impulse is bounded by the friction torque
//! times the step, solved implicitly with the springs and contacts, so a
//! joint sticks exactly while the other torques stay under the friction
//! and slides against exactly the friction above it. The viscous part is
//! added to the joint's implicit damping. Both act at the joint, between
//! the torsion bar and the link (its bearings): the torque sensor reads
//! the actuator's torque through the bar, so a reading is off by the
//! friction the joint carries (up to the Coulomb torque while the joint is
//! still). Friction before the bar (the actuator's seals and gears) is
//! inside the position loop, where it costs the posture
//! `friction / stiffness` (10 N m at 1e5 N m/rad is 0.1 mrad) and the
//! reading nothing; it is not modelled.

use melarm_core::{Joints, Side, Vec3, external_torques, gravity_torques};

use super::{REVOLUTE_DOF, RapierEngine, World};
use crate::engine::{Engine, JointDrive};
use crate::error::SimError;
use crate::rig::arm_index;

impl<E: Engine> World<E> {
    /// Sets where an arm's servos head (clamped to the joint limits; the
    /// servos slew toward it at Table 1's rates).
    pub fn set_target(&mut self, side: Side, q: &Joints) {
        self.set_target_over(side, q, self.interpolation);
    }

    /// As [`World::set_target`], the move taking at least `seconds`.
    pub fn set_target_over(&mut self, side: Side, q: &Joints, seconds: f64) {
        let delay = self.command_delay[arm_index(side)];
        let arm = &mut self.arms[arm_index(side)];
        let mut t = *q;
        if let Some(l) = arm.model.limits() {
            for i in 0..7 {
                t[i] = t[i].clamp(l.lower[i], l.upper[i]);
            }
        }
        // Every joint arrives at the same time (a straight line in joint
        // space): at least one task tick, longer when a joint's Table 1
        // rate needs it. A large move then keeps its shape instead of the
        // fast joints finishing first (which would swing a straight arm
        // forward through the table before the elbow bends).
        let d = t - arm.command;
        let rates = arm.model.rates();
        let time = (0..7).fold(seconds, |m, i| m.max(d[i].abs() / rates[i]));
        arm.ramp_rate = d / time;
        arm.target = t;
        arm.ramp_delay = delay;
    }

    /// Puts an arm at rest at posture `q` (true angles, radians) with its
    /// servo holding it there: for the start of a run, before any step.
    pub fn place_arm(&mut self, side: Side, q: &Joints) {
        let k = arm_index(side);
        self.engine.place_arm(k, q);
        let feed_forward = self.feed_forward;
        let arm = &mut self.arms[k];
        let measured = *q + arm.errors.encoder_offset;
        arm.command = measured;
        arm.setpoint = measured;
        arm.target = measured;
        arm.command_rate = Joints::zeros();
        arm.ramp_rate = Joints::zeros();
        // The actuators start out delivering the feed-forward the posture
        // needs (as if held there a while), not ramping up through their
        // lag from nothing.
        arm.feed_forward = if feed_forward {
            gravity_torques(&arm.believed, &measured).unwrap_or_default()
        } else {
            Joints::zeros()
        };
    }

    /// Sets the force that the box is expected to apply on an arm's
    /// prehension point (its shoulder frame), fed forward into the servos.
    pub fn set_expected_load(&mut self, side: Side, f: Vec3) {
        self.arms[arm_index(side)].expected_load = f;
    }

    /// One physics step: slew the servo commands, work out the drives
    /// (with the feed-forward and the torque limits), hand them to the
    /// engine and step it.
    ///
    /// # Errors
    /// [`SimError::Engine`] when the engine fails.
    pub fn step(&mut self) -> Result<(), SimError> {
        let dt = self.dt;
        for k in 0..2 {
            self.servo_law(k, dt);
            let drives = self.drives(k);
            self.engine.drive(k, &drives);
        }
        self.engine.step()?;
        self.time += dt;
        Ok(())
    }

    /// Arm `k`'s servo law for the coming step: slews its command toward
    /// the target, and works out each actuator's torque (with the
    /// feed-forward), whether it saturates, and the spring's rest point.
    fn servo_law(&mut self, k: usize, dt: f64) {
        let state = self.engine.joint_state(k);
        let arm = &mut self.arms[k];
        let rates = arm.model.rates();
        let prev = arm.command;
        // A late control tick's target starts its ramp late, to the
        // fraction of a step: the jitter's effect does not depend on the
        // physics rate.
        let late = arm.ramp_delay.min(dt);
        arm.ramp_delay -= late;
        let active = dt - late;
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
            let max = v * active;
            arm.command[i] += err.clamp(-max, max);
        }
        arm.command_rate = (arm.command - prev) / dt;
        // The actuator follows its command through its lag (a lag gain
        // of 1 copies the command, bit for bit).
        let prev_setpoint = arm.setpoint;
        for i in 0..7 {
            let a = arm.lag_alpha[i];
            arm.setpoint[i] = if a < 1.0 {
                arm.setpoint[i] + a * (arm.command[i] - arm.setpoint[i])
            } else {
                arm.command[i]
            };
        }
        let setpoint_rate = (arm.setpoint - prev_setpoint) / dt;
        // The actuator must supply minus the torque the load applies,
        // as the arm's own model predicts it.
        let ff_command = if self.feed_forward {
            let g = gravity_torques(&arm.believed, &arm.command).unwrap_or_default();
            let e = external_torques(&arm.believed, &arm.command, &arm.expected_load)
                .unwrap_or_default();
            g + e
        } else {
            Joints::zeros()
        };
        for i in 0..7 {
            let a = arm.lag_alpha[i];
            arm.feed_forward[i] = if a < 1.0 {
                arm.feed_forward[i] + a * (ff_command[i] - arm.feed_forward[i])
            } else {
                ff_command[i]
            };
        }
        let ff = arm.feed_forward;
        let off = arm.errors.encoder_offset;
        for i in 0..7 {
            let (q, v) = state[i];
            let (kp, kd) = (arm.stiffness[i], arm.damping[i]);
            let u = kp * (arm.setpoint[i] - off[i] - q) + kd * (setpoint_rate[i] - v) - ff[i];
            let lim = arm.torque_limit[i];
            arm.saturated[i] = u.abs() > lim;
            // The implicit spring pulls with -k (q - rest) - d v. A
            // saturated actuator applies its limit as a constant torque
            // instead, with the spring off: an implicit spring would
            // pull harder as the joint gives way within the step.
            arm.applied[i] = if arm.saturated[i] {
                u.clamp(-lim, lim)
            } else {
                0.0
            };
            arm.rest[i] = q + (u + kd * v) / kp;
        }
    }

    /// Arm `k`'s drives for the coming step, from the servo law's last
    /// turn: each joint's spring and damping, or the constant torque of a
    /// saturated actuator with the spring off.
    fn drives(&self, k: usize) -> [JointDrive; 7] {
        let arm = &self.arms[k];
        core::array::from_fn(|i| {
            if arm.saturated[i] {
                JointDrive {
                    stiffness: 0.0,
                    damping: 0.0,
                    rest: 0.0,
                    torque: arm.applied[i],
                }
            } else {
                JointDrive {
                    stiffness: arm.stiffness[i],
                    damping: arm.damping[i],
                    rest: arm.rest[i],
                    torque: 0.0,
                }
            }
        })
    }

    /// Whether an arm's servo has reached its target: the slewed command
    /// equals the target and every encoder reads within `tol` of it
    /// (radians). Only what the servo itself knows.
    pub fn servo_settled(&self, side: Side, tol: f64) -> bool {
        let a = &self.arms[arm_index(side)];
        let q = self.joint_angles(side);
        (a.command - a.target).amax() < 1e-9 && (q - a.target).amax() < tol
    }
}

impl RapierEngine {
    /// Sets arm `k`'s actuators in rapier for the coming step: each joint's
    /// spring and damping (its viscous friction added), and the constant
    /// torque of a saturated actuator.
    pub(super) fn set_actuators(&mut self, k: usize, drives: &[JointDrive; 7]) {
        let arm = &self.arms[k];
        for (i, d) in drives.iter().enumerate() {
            let (mb, id) = self
                .physics
                .multibody_joints
                .get_mut(arm.joints[i])
                .expect("joint handle owned by RapierEngine");
            let (assembly, axis) = {
                let link = mb.link_mut(id).expect("link of an owned joint");
                link.joint.set_spring(REVOLUTE_DOF, d.stiffness, d.rest);
                (link.assembly_id(), link.joint.data.local_axis1())
            };
            // The joint's viscous friction is an implicit damper too; it
            // stays on when the actuator saturates.
            mb.damping_mut()[assembly] = d.damping + arm.viscous[i];
            // The constant torque of a saturated actuator, on the link
            // and (opposite) on its parent: it acts on this joint alone.
            let child = arm.bodies[i];
            let parent = if i == 0 { arm.torso } else { arm.bodies[i - 1] };
            let world_axis = *self.physics.bodies[parent].rotation() * axis;
            let tau = world_axis * d.torque;
            let on = d.torque != 0.0;
            self.physics.bodies[child].reset_torques(false);
            if on {
                self.physics.bodies[child].add_torque(tau, true);
            }
            if i == 0 {
                continue;
            }
            // The parent's reaction is added after its own reset (the
            // parent's loop turn came first).
            if on {
                self.physics.bodies[parent].add_torque(-tau, true);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! The servos on their own: they hold a posture and their torque
    //! sensors read melarm-core's gravity torques exactly (the implicit
    //! spring's force is what the integrator applied); the commands slew at
    //! no more than Table 1's rates and clamp to the ranges; an actuator
    //! saturates at its limit.
    use super::super::tests::{POSTURES, held};
    use crate::config::TransferConfig;
    use crate::rig::arm_index;
    use crate::world::World;
    use melarm_core::{Joints, Side, gravity_torques};

    #[test]
    fn rest_torques_match_gravity_both_arms() {
        // Measured: the readings equal the gravity torques to 1e-9 N m and
        // the posture stays within 1e-9 rad (the ideal robot: exact
        // feed-forward, perfect sensors).
        for q in POSTURES.map(Joints::from) {
            let w = held(&TransferConfig::ideal(), &q, 1.0);
            for side in [Side::Right, Side::Left] {
                let qm = w.true_angles(side);
                let t = w.transmitted_torques(side);
                let g = gravity_torques(&w.arms[arm_index(side)].model, &qm).unwrap();
                assert!((t - g).amax() < 1e-6, "{side:?}: {:?}", t - g);
                assert!((qm - q).amax() < 1e-6, "{side:?}: {:?}", qm - q);
                assert_eq!(w.arms[arm_index(side)].saturated, [false; 7]);
            }
        }
    }

    #[test]
    fn model_error_sags_the_posture_and_biases_the_reading() {
        // With a 5 % model error the feed-forward is wrong by up to 5 % of
        // the gravity torque; the servo's stiffness takes up the rest, so
        // the posture sags by (error / stiffness) and the sensor still reads
        // the true load (gravity at the sagged posture).
        let mut cfg = TransferConfig::ideal();
        cfg.model_error = crate::config::ModelError {
            mass: 0.05,
            com: 0.05,
            length: 0.0,
        };
        let q = Joints::from(POSTURES[0]);
        let w = held(&cfg, &q, 2.0);
        let qm = w.true_angles(Side::Left);
        let g = gravity_torques(&w.arms[1].model, &qm).unwrap();
        let t = w.transmitted_torques(Side::Left);
        assert!((t - g).amax() < 1e-6, "{:?}", t - g);
        let sag = (qm - q).amax();
        assert!(sag > 1e-6 && sag < 2e-3, "sag {sag}");
    }

    #[test]
    fn actuator_saturates_at_its_limit() {
        let mut cfg = TransferConfig::ideal();
        // Joint 1 of posture 0 carries 234 N m of gravity.
        cfg.servo.torque_limit[0] = 100.0;
        let q = Joints::from(POSTURES[0]);
        let mut w = World::new(&cfg).unwrap();
        w.place_arm(Side::Right, &q);
        w.step().unwrap();
        assert!(w.arms[0].saturated[0]);
        assert!(!w.arms[0].saturated[1]);
        // The torque applied in that step is the limit, with gravity's
        // sign.
        let t = w.transmitted_torques(Side::Right);
        assert_eq!(t[0], -100.0);
        let q1 = w.true_angles(Side::Right)[0];
        for _ in 0..50 {
            w.step().unwrap();
            assert_eq!(w.transmitted_torques(Side::Right)[0], -100.0);
        }
        // The arm gives way, downhill: gravity's torque on t1 is negative
        // at this posture, so t1 falls.
        let q2 = w.true_angles(Side::Right)[0];
        assert!(q2 < q1 - 1e-3, "{q1} -> {q2}");
    }

    #[test]
    fn the_actuator_lag_has_its_time_constant_at_every_rate() {
        // A step of the command (target and command moved together, so
        // nothing slews): the setpoint the spring pulls to follows it as
        // 1 - exp(-t / lag), to rounding, at 480 and 1920 Hz alike; the
        // joint gets there too.
        for hz in [480.0, 1920.0] {
            let mut cfg = TransferConfig::ideal();
            cfg.physics.dt = 1.0 / hz;
            cfg.servo.actuator_lag = crate::config::DEFAULT_ACTUATOR_LAG;
            let q = Joints::from(POSTURES[1]);
            let mut w = held(&cfg, &q, 0.2);
            let step = 2e-3;
            let start = w.arms[0].setpoint;
            let q_before = w.true_angles(Side::Right);
            let mut c = w.arms[0].command;
            c[3] += step;
            c[5] += step;
            w.arms[0].command = c;
            w.arms[0].target = c;
            let t0 = w.time;
            for _ in 0..(0.02 * hz) as usize {
                w.step().unwrap();
                let t = w.time - t0;
                for i in [3, 5] {
                    let lag = cfg.servo.actuator_lag[i];
                    let moved = (w.arms[0].setpoint[i] - start[i]) / step;
                    let expected = -(-t / lag).exp_m1();
                    assert!((moved - expected).abs() < 1e-9, "{hz} Hz joint {i}");
                }
            }
            // The other joints' setpoints have not moved.
            assert_eq!(w.arms[0].setpoint[0], start[0]);
            while w.time < t0 + 0.5 {
                w.step().unwrap();
            }
            // The joint has followed, to the servo's static error (its
            // damping against rapier's sub-step, a few tenths of a mrad:
            // measured 1.71 of the 2 mrad at 480 Hz).
            let moved = w.true_angles(Side::Right)[3] - q_before[3];
            assert!((moved - step).abs() < 0.25 * step, "{moved}");
        }
    }

    #[test]
    fn coulomb_friction_holds_a_joint_below_its_level_and_slips_above() {
        // Joint 4's servo is (almost) switched off and nothing is fed
        // forward: only its friction holds the forearm against gravity.
        let q = Joints::from(POSTURES[0]);
        let run = |friction_over_load: f64| {
            let mut cfg = TransferConfig::ideal();
            cfg.servo.feed_forward = false;
            cfg.servo.damping_time = 0.0;
            cfg.servo.stiffness[3] = 1e-6;
            let g = gravity_torques(&crate::rig::sim_arm_model(Side::Right), &q).unwrap()[3];
            cfg.servo.coulomb_friction[3] = friction_over_load * g.abs();
            let mut w = World::new(&cfg).unwrap();
            w.place_arm(Side::Right, &q);
            let q0 = w.true_angles(Side::Right)[3];
            while w.time < 0.5 {
                w.step().unwrap();
            }
            let moved = (w.true_angles(Side::Right)[3] - q0).abs();
            // What the torque sensor reads of it: the actuator's torque
            // (nothing); the friction carries the load, unseen as such.
            let read = w.transmitted_torques(Side::Right)[3];
            (moved, read, g)
        };
        let (held_by, read, g) = run(1.5);
        assert!(g.abs() > 5.0, "joint 4 carries {g} N m");
        // Rapier solves the joint friction iteratively with the other
        // joints' springs, so a held joint still creeps a little as the arm
        // settles (0.6 mrad measured), thirty times less than it slides
        // below its load.
        assert!(held_by < 1e-3, "moved {held_by} rad under 1.5x friction");
        assert!(read.abs() < 1e-3 * g.abs(), "read {read} N m");
        let (slipped, _, _) = run(0.7);
        assert!(
            slipped > 2e-2,
            "moved only {slipped} rad under 0.7x friction"
        );
    }

    #[test]
    fn commands_respect_table1_rates_and_ranges() {
        let cfg = TransferConfig::ideal();
        let mut w = World::new(&cfg).unwrap();
        // Far outside every range: the target is clamped, the command slews.
        let far = Joints::from([3.0, -3.0, 3.0, -3.0, 3.0, 3.0, -3.0]);
        w.set_target(Side::Right, &far);
        let rates = w.arms[0].model.rates();
        let limits = *w.arms[0].model.limits().unwrap();
        let dt = cfg.physics.dt;
        let mut prev = w.arms[0].command;
        while w.time < 12.0 {
            w.step().unwrap();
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
        }
        // And it got there: every joint at its clamped limit.
        let expected = Joints::from_fn(|i, _| far[i].clamp(limits.lower[i], limits.upper[i]));
        assert!((w.arms[0].command - expected).amax() < 1e-12);
    }
}
