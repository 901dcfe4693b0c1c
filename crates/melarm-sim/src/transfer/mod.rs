//! The cooperative transfer of Section 4 as a task you can step.
//!
//! 1. **Approach**: both hands go to pre-grasp poses outside the box's side
//!    faces (melarm-core IK, lowest feasible elbow).
//! 2. **Search**: each hand closes in along the box's x axis until its
//!    tactile pad reports contact; when both have, the vise grips close
//!    (a fixed joint between each hand and the box).
//! 3. **Transfer**: the master (right, [`crate::master`]) steps its
//!    prehension point along the path (lift, carry, lower), or toward
//!    streamed targets, by `Delta P` per master tick, regardless of force.
//!    The slave (left, [`crate::slave`]) aims at the nominal point that
//!    Eq 26 gives from the master's command through *its own* model of the
//!    shoulder offset (wrong by the calibration error), plus a correction
//!    from its torque sensors by its [`SlaveLaw`].
//! 4. **Place**: the master holds at the goal while the slave settles; the
//!    box error and tilt are measured. **Release**: the grips open and the
//!    hands back away.
//!
//! Eq 27 is read with its sign corrected (`docs/paper.md`)
//! (`d_{j+1} = -F_j / (F_j - F_{j-1}) d_j`) and applied once: the slave's
//! aim is `nominal + c_j` with `c_{j+1} = c_j + d_{j+1}`. The printed
//! recursion `Delta p'_{j+1} = Delta p'_j + d` keeps re-applying every past
//! correction in every later step, which integrates the force twice and
//! overshoots.
//!
//! Sensing, master stepping and slave correction are fixed-rate tasks on the
//! physics clock, as the CRS monitor ran them. One [`Transfer::step`] runs
//! the physics up to and including the next sensing tick: one fresh
//! [`Sensors`] snapshot and one log row. The slave uses the mean of the
//! force estimates since its previous tick, which averages the sensor noise
//! over the sensing ticks in between.
//!
//! The controllers see the sensors late (`sensors.latency`) and their
//! ticks run late by the control-rate jitter (`rates.jitter`); both are
//! [`delay`]'s.
//!
//! This module holds the [`Transfer`], its setup, the task clock, the
//! sensing tick and the summary; the phase logic (what each stage does on
//! a tick, closing and opening the grips) is [`stage`]'s, and the streamed
//! targets of teleoperation are [`stream`]'s.

mod delay;
mod stage;
mod stream;
pub use stream::check_box_rotation;

use std::time::Instant;

use melarm_core::{Mat3, STANDARD_GRAVITY, Side, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::config::{SlaveMode, TransferConfig, steps_per_tick};
use crate::engine::{Engine, build_engine};
use crate::error::SimError;
use crate::log::{LogRow, PerJoint, Rpy, Scalar, TransferLog, Xyz};
use crate::master::{Event, Master, MasterMode};
use crate::metrics::Metrics;
use crate::phase::Phase;
use crate::plan::{Plan, plan, solve};
use crate::safety::SafetyMonitor;
use crate::sensors::{Sensors, Truth};
use crate::slave::{Slave, SlaveLaw, builtin_law};
use crate::summary::{FailureReason, TransferOutcome, TransferSummary};
use crate::world::World;
use delay::{DelayLine, late_time};
use stage::Stage;

/// How far above its pre-grasp pose each hand starts, metres.
const READY_HEIGHT: f64 = 0.10;

/// Where a [`Transfer`] stands after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Still going.
    Running,
    /// Finished: the box is at the goal within tolerance, level, released.
    Succeeded,
    /// Stopped safely on a failure, or finished out of tolerance (see
    /// [`TransferSummary::failure_reason`]).
    Failed,
}

impl Status {
    /// Whether the run has ended.
    pub fn is_done(self) -> bool {
        self != Status::Running
    }
}

/// One transfer, stepped by the caller: `Transfer::new(cfg)?` then
/// [`Transfer::step`] until it returns a finished [`Status`], then
/// [`Transfer::summary`] and [`Transfer::log`]. [`crate::simulate_transfer`]
/// is exactly that loop.
///
/// Controllers see only [`Transfer::sensors`]; [`Transfer::truth`] is for
/// logs, metrics and monitoring.
pub struct Transfer {
    cfg: TransferConfig,
    world: World<Box<dyn Engine>>,
    plan: Plan,
    master: Master,
    slave: Slave,
    safety: SafetyMonitor,
    stage: Stage,
    phase_time: f64,
    steps: u64,
    n_sense: u64,
    n_master: u64,
    n_slave: u64,
    search_step: f64,
    weight: f64,
    sensors: Sensors,
    /// The latest snapshot, fresh: for the safety monitor and the log.
    fresh: Sensors,
    /// The sensors' history the controllers see it through.
    delay: DelayLine,
    /// The control ticks' lateness stream.
    jitter_rng: ChaCha8Rng,
    truth: Truth,
    metrics: Metrics,
    failure: Option<FailureReason>,
    rows: Vec<LogRow>,
    events: Vec<Event>,
    wall: f64,
    grip_time: Option<f64>,
    finished: Option<Status>,
}

impl std::fmt::Debug for Transfer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Transfer")
            .field("phase", &self.phase())
            .field("time", &self.time())
            .field("rows", &self.rows.len())
            .field("failure", &self.failure)
            .finish_non_exhaustive()
    }
}

impl Transfer {
    /// Plans and sets up a transfer with the built-in slave law of
    /// `cfg.slave.mode`, the master following the planned path to
    /// `cfg.goal`, on the physics engine of `cfg.engine`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a bad configuration (including
    /// [`SlaveMode::User`], which needs [`Transfer::with_slave_law`]);
    /// [`SimError::GoalBelowTable`], [`SimError::GoalOutOfReach`],
    /// [`SimError::GoalUnreachable`], [`SimError::PathDiscontinuous`],
    /// [`SimError::StartUnreachable`] or [`SimError::SearchOutOfStroke`]
    /// when the goal, the start or the search is refused, before
    /// simulating: exactly what [`crate::check_goal`] refuses (both run the
    /// same planning, the slave's believed geometry and the planning margin
    /// included); [`SimError::EngineUnavailable`] when `cfg.engine` names
    /// an engine that is not registered here ([`crate::build_engine`]).
    pub fn new(cfg: &TransferConfig) -> Result<Transfer, SimError> {
        cfg.validate()?;
        let law = builtin_law(cfg)?;
        Transfer::build(cfg, law, None)
    }

    /// As [`Transfer::new`] with a slave law of the caller's;
    /// `cfg.slave.mode` is recorded as [`SlaveMode::User`].
    ///
    /// # Errors
    /// As [`Transfer::new`].
    pub fn with_slave_law(
        cfg: &TransferConfig,
        law: Box<dyn SlaveLaw>,
    ) -> Result<Transfer, SimError> {
        let mut cfg = *cfg;
        cfg.slave.mode = SlaveMode::User;
        cfg.validate()?;
        Transfer::build(&cfg, law, None)
    }

    /// As [`Transfer::new`] (`law` `None`: the built-in law of
    /// `cfg.slave.mode`) or [`Transfer::with_slave_law`] (`Some`), on a
    /// physics engine of the caller's instead of the one `cfg.engine` names.
    ///
    /// The caller builds `engine` from the same `cfg`, and it must hold
    /// the scene as freshly built: both arms hanging at home (all angles
    /// zero), the box resting on the table at `cfg.layout.box_start`,
    /// nothing gripped. The transfer places the arms, drives them and
    /// reads the engine through [`Engine`] alone; the servo law, the
    /// sensors' errors and noise and every random stream stay on this
    /// side, so an engine that moved the bodies as rapier does would give
    /// the same run bit for bit.
    ///
    /// # Errors
    /// As [`Transfer::new`].
    pub fn with_engine(
        cfg: &TransferConfig,
        law: Option<Box<dyn SlaveLaw>>,
        engine: Box<dyn Engine>,
    ) -> Result<Transfer, SimError> {
        let mut cfg = *cfg;
        let law = match law {
            Some(law) => {
                cfg.slave.mode = SlaveMode::User;
                cfg.validate()?;
                law
            }
            None => {
                cfg.validate()?;
                builtin_law(&cfg)?
            }
        };
        Transfer::build(&cfg, law, Some(engine))
    }

    /// Sets up a transfer on `engine`, or on a rapier engine built from
    /// `cfg` (`None`).
    fn build(
        cfg: &TransferConfig,
        law: Box<dyn SlaveLaw>,
        engine: Option<Box<dyn Engine>>,
    ) -> Result<Transfer, SimError> {
        let wall = Instant::now();
        let engine = match engine {
            Some(e) => e,
            None => build_engine(cfg)?,
        };
        let mut world = World::with_engine(cfg, engine)?;
        // The controllers plan, feed forward and estimate with their own
        // (believed) models, not the simulated arms.
        let right = world.arms[0].believed;
        let left = world.arms[1].believed;
        let plan = plan(cfg, &right, &left)?;
        let dt = cfg.physics.dt;

        // The approach (planned, the margin kept): the master's pre-grasp
        // pose from the true box pose, the slave's through its own
        // (believed) model of where it stands relative to the master.
        let a = plan.approach;
        // Hanging straight down, the hands would be below the table top and
        // any move forward would sweep them through its edge; the run starts
        // with both arms at a ready posture above their pre-grasp poses.
        let up = Vec3::new(0.0, 0.0, READY_HEIGHT);
        let ready_r = solve(&right, &(a.hand[0] + up), &a.rotation[0], 0.0).unwrap_or(a.q[0]);
        let ready_l = solve(&left, &(a.hand[1] + up), &a.rotation[1], 0.0).unwrap_or(a.q[1]);
        world.place_arm(Side::Right, &ready_r);
        world.place_arm(Side::Left, &ready_l);
        world.set_target(Side::Right, &a.q[0]);
        world.set_target(Side::Left, &a.q[1]);

        let master = Master {
            arm: right,
            rotation: a.rotation[0],
            hand: a.hand[0],
            grip: Vec3::zeros(),
            centre: plan.waypoints[0],
            box_rotation: plan.box_rotation,
            step: cfg.speed / cfg.rates.master,
            angular_step: cfg.angular_speed / cfg.rates.master,
            mode: MasterMode::Path { s: 0.0 },
            hold: false,
            margin: plan.margin,
        };
        let slave = Slave::new(
            left,
            law,
            cfg,
            plan.believed,
            plan.grasp.width,
            a.rotation[1],
            a.hand[1],
        );
        let mut t = Transfer {
            cfg: *cfg,
            safety: SafetyMonitor::new(
                cfg.safety,
                cfg.grip,
                cfg.servo.torque_limit,
                [world.arms[0].model, world.arms[1].model],
            ),
            sensors: Sensors::default(),
            fresh: Sensors::default(),
            delay: DelayLine::new(0, Sensors::default()),
            jitter_rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6d65_6c61_726d_0011),
            truth: world.truth(),
            world,
            plan,
            master,
            slave,
            stage: Stage::Approach,
            phase_time: 0.0,
            steps: 0,
            n_sense: steps_per_tick("rates.sensing", dt, cfg.rates.sensing)?,
            n_master: steps_per_tick("rates.master", dt, cfg.rates.master)?,
            n_slave: steps_per_tick("rates.slave", dt, cfg.rates.slave)?,
            search_step: cfg.search_speed / cfg.rates.master,
            weight: cfg.box_mass * STANDARD_GRAVITY,
            metrics: Metrics::default(),
            failure: None,
            rows: Vec::new(),
            events: Vec::new(),
            wall: 0.0,
            grip_time: None,
            finished: None,
        };
        t.sensors = t.world.initial_sensors();
        t.fresh = t.sensors;
        // The latency in whole sensing ticks (validated: at most 0.25 s).
        let lag_ticks = (cfg.sensors.latency * cfg.rates.sensing).round() as usize;
        t.delay = DelayLine::new(lag_ticks, t.sensors);
        t.wall = wall.elapsed().as_secs_f64();
        Ok(t)
    }

    /// The configuration in use.
    pub fn config(&self) -> &TransferConfig {
        &self.cfg
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.stage.phase()
    }

    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.world.time
    }

    /// The sensor snapshot the controllers see: all a controller may see.
    /// It was taken `sensors.latency` before the last sensing tick
    /// (rounded to whole ticks; [`Sensors::t`] says when), the latest one
    /// with no latency.
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }

    /// Ground truth at the last sensing tick: for logs, metrics and
    /// monitoring, never for a controller.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The log rows so far, one per sensing tick.
    pub fn rows(&self) -> &[LogRow] {
        &self.rows
    }

    /// The log so far, as columns.
    pub fn log(&self) -> TransferLog {
        TransferLog::from_rows(&self.rows)
    }

    /// Refused streamed targets so far.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// The failure that stopped the run, if any.
    pub fn failure(&self) -> Option<&FailureReason> {
        self.failure.as_ref()
    }

    /// When the grips closed (simulated time, seconds), if they have.
    pub fn grip_time(&self) -> Option<f64> {
        self.grip_time
    }

    /// [`Status::Running`] while running, else how it ended.
    pub fn status(&self) -> Status {
        self.finished.unwrap_or(Status::Running)
    }

    /// The master's commanded box centre (robot frame) and rotation.
    pub fn master_command(&self) -> (Vec3, Mat3) {
        (self.master.centre, self.master.box_rotation)
    }

    /// Whether the last target offered to the master was refused (it then
    /// keeps to the target it accepted before, and holds once there).
    pub fn master_holding(&self) -> bool {
        self.master.hold
    }

    /// Runs the physics up to and including the next sensing tick (one
    /// [`Sensors`] snapshot, one log row), or to the end of the run. After
    /// the end it does nothing and returns the final status again.
    ///
    /// # Errors
    /// Errors of a slave law, or of melarm-core where the procedure does
    /// not expect one ([`SimError::Core`]).
    pub fn step(&mut self) -> Result<Status, SimError> {
        if let Some(s) = self.finished {
            return Ok(s);
        }
        let wall = Instant::now();
        let r = loop {
            match self.physics_step() {
                Ok(false) => continue,
                Ok(true) => break Ok(self.status()),
                Err(e) => break Err(e),
            }
        };
        self.wall += wall.elapsed().as_secs_f64();
        r
    }

    /// Steps to the end and returns the outcome.
    ///
    /// # Errors
    /// As [`Transfer::step`].
    pub fn run(mut self) -> Result<TransferOutcome, SimError> {
        while !self.step()?.is_done() {}
        Ok(self.into_outcome())
    }

    /// The summary and the log.
    pub fn into_outcome(self) -> TransferOutcome {
        TransferOutcome {
            summary: self.summary(),
            log: TransferLog::from_rows(&self.rows),
        }
    }

    /// One physics step with everything that happens on it. `Ok(true)`
    /// after a sensing tick or at the end.
    fn physics_step(&mut self) -> Result<bool, SimError> {
        let dt = self.cfg.physics.dt;
        if !self.cfg.push.is_empty() {
            self.world.push_box(self.cfg.push.force_at(self.world.time));
        }
        self.world.step()?;
        self.steps += 1;
        self.phase_time += dt;
        let sense = self.steps.is_multiple_of(self.n_sense);
        let master_tick = self.steps.is_multiple_of(self.n_master);
        let slave_tick = self.steps.is_multiple_of(self.n_slave);
        if master_tick || slave_tick {
            // How late this tick's commands reach each arm's servos
            // (the master's the right arm, the slave's the left).
            let j = self.cfg.rates.jitter;
            for k in 0..2 {
                self.world.command_delay[k] = late_time(&mut self.jitter_rng, j);
            }
        }
        if sense {
            self.sense();
        }
        if self.failure.is_some() {
            return Ok(self.finish());
        }
        if self.world.time > self.cfg.duration {
            self.failure = Some(FailureReason::Timeout {
                phase: self.phase(),
            });
            return Ok(self.finish());
        }
        self.advance_phase(master_tick, slave_tick)?;
        self.world.command_delay = [0.0; 2];
        if self.stage == Stage::Done || self.failure.is_some() {
            return Ok(self.finish());
        }
        Ok(sense)
    }

    /// A sensing tick: read every sensor, file the snapshot in the delay
    /// line, let the slave estimate its force from the snapshot it sees,
    /// update the metrics, check the safety limits (on the fresh
    /// snapshot), and log a row (the fresh readings).
    fn sense(&mut self) {
        let s = self.world.sense();
        let truth = self.world.truth();
        let phase = self.phase();
        if !(s.is_finite() && truth.is_finite()) {
            // Nothing of a non-finite state reaches the log.
            self.failure = Some(FailureReason::NonFinite {
                what: "physics state".to_string(),
            });
            return;
        }
        let seen = self.delay.push(s);
        let held = phase >= Phase::Transfer && phase <= Phase::Place;
        self.slave.sense(&seen, held);
        self.metrics.record(phase, &truth, self.weight);
        if self.failure.is_none() {
            self.failure = self.safety.check(phase, &truth, &s);
        }
        if let Stage::Search { contact, .. } = &mut self.stage {
            for (k, c) in contact.iter_mut().enumerate() {
                if seen.tactile[k] > self.cfg.sensors.tactile_threshold {
                    *c = true;
                }
            }
        }
        self.sensors = seen;
        self.fresh = s;
        self.truth = truth;
        self.rows.push(self.row());
    }

    fn row(&self) -> LogRow {
        let s = &self.fresh;
        let tr = &self.truth;
        let parts = tr.internal_parts();
        LogRow {
            t: Scalar(self.world.time),
            phase: Scalar(self.phase() as u8 as f64),
            q_right: PerJoint(s.q[0].into()),
            q_left: PerJoint(s.q[1].into()),
            tau_left: PerJoint(s.tau[1].into()),
            force_est: Xyz(self.slave.force_est.into()),
            correction: Xyz(self.slave.correction.into()),
            box_pos: Xyz(tr.box_position.into()),
            box_rpy: Rpy(tr.box_rpy()),
            internal: Xyz(tr.internal.into()),
            squeeze: Scalar(parts.map_or(f64::NAN, |p| p.squeeze)),
            shear_vertical: Scalar(parts.map_or(f64::NAN, |p| p.shear_vertical)),
            shear_horizontal: Scalar(parts.map_or(f64::NAN, |p| p.shear_horizontal)),
            twist: Scalar(parts.map_or(f64::NAN, |p| p.twist)),
            internal_moment: Xyz(tr.internal_moment.into()),
            tau_right: PerJoint(s.tau[0].into()),
            target: Xyz(self.master.centre.into()),
            hold: Scalar(f64::from(u8::from(self.master.hold))),
            force_cond: Scalar(self.slave.force_condition),
            sat_right: PerJoint(s.saturated[0].map(|b| f64::from(u8::from(b)))),
            sat_left: PerJoint(s.saturated[1].map(|b| f64::from(u8::from(b)))),
            slip_right: Scalar(s.slip[0]),
            slip_left: Scalar(s.slip[1]),
            contact_right: Scalar(f64::from(tr.contact[0])),
            contact_left: Scalar(f64::from(tr.contact[1])),
        }
    }

    /// The goal the run is measured against: `cfg.goal` on the planned
    /// path; in teleoperation the last accepted target (the commanded
    /// centre once the stream has ended).
    pub fn goal(&self) -> [f64; 3] {
        match &self.master.mode {
            MasterMode::Path { .. } => self.cfg.goal,
            MasterMode::Stream { target, .. } => {
                target.map_or(self.master.centre, |(p, _)| p).into()
            }
        }
    }

    fn finish(&mut self) -> bool {
        let success = self.failure.is_none()
            && self.stage == Stage::Done
            && self.goal_error() <= self.cfg.goal_tolerance
            && self.metrics.tilt_max_deg < self.cfg.tilt_tolerance_deg;
        self.finished = Some(if success {
            Status::Succeeded
        } else {
            Status::Failed
        });
        true
    }

    fn final_error(&self) -> f64 {
        let e = (self.world.box_pose().0 - Vec3::from(self.goal())).norm();
        if e.is_finite() { e } else { f64::MAX }
    }

    fn goal_error(&self) -> f64 {
        self.metrics
            .goal_error_m
            .unwrap_or_else(|| self.final_error())
    }

    /// The summary: final once the run has ended, the figures so far while
    /// it runs (then `success` is false and `failure_reason` is `None`).
    pub fn summary(&self) -> TransferSummary {
        let cfg = &self.cfg;
        let goal_error = self.goal_error();
        let tilt_max = self.metrics.tilt_max_deg;
        let done = self.finished.is_some();
        let success = self.finished == Some(Status::Succeeded);
        let failure_reason = self.failure.as_ref().map(|f| f.to_string()).or_else(|| {
            (done && !success).then(|| {
                format!(
                    "out of tolerance: box {:.4} m from the goal (tolerance {:.4} m), tilt {:.2} deg \
                     (tolerance {:.2} deg)",
                    goal_error, cfg.goal_tolerance, tilt_max, cfg.tilt_tolerance_deg
                )
            })
        });
        let time = self.world.time;
        TransferSummary {
            success,
            phase_reached: self.phase(),
            failure_reason,
            failure: self.failure.clone(),
            box_goal_error_m: goal_error,
            box_final_error_m: self.final_error(),
            box_tilt_max_deg: tilt_max,
            internal_force_peak_n: self.metrics.internal_peak_n,
            internal_force_rms_n: self.metrics.internal_rms_n(),
            squeeze_rms_n: self.metrics.squeeze_rms_n(),
            squeeze_mean_n: self.metrics.squeeze_mean_n(),
            load_share_error_rms_n: self.metrics.shear_vertical_rms_n(),
            shear_horizontal_rms_n: self.metrics.shear_horizontal_rms_n(),
            internal_moment_rms_nm: self.metrics.internal_moment_rms_nm(),
            internal_moment_peak_nm: self.metrics.internal_moment_peak_nm,
            twist_rms_nm: self.metrics.twist_rms_nm(),
            slave_load_share_mean: self.metrics.slave_share_mean(),
            sim_time_s: time,
            wall_time_s: self.wall,
            real_time_factor: if self.wall > 0.0 {
                time / self.wall
            } else {
                0.0
            },
            seed: cfg.seed,
            calibration_offset_m: self.plan.calibration_offset.into(),
            goal: self.goal(),
            slave: cfg.slave.mode,
            slave_law: self.slave.law_name().to_string(),
            master: match self.master.mode {
                MasterMode::Path { .. } => "path",
                MasterMode::Stream { .. } => "teleop",
            }
            .to_string(),
            engine: self.world.engine.name().to_string(),
            calibration_error: cfg.calibration_error,
            sensor_noise: cfg.sensors.torque_noise,
            box_mass: cfg.box_mass,
            duration: cfg.duration,
            log_rows: self.rows.len(),
            events: self.events.clone(),
            config: *cfg,
        }
    }

    /// Adds a push: the force `force` (robot frame, newtons) on the box's
    /// centre from `t0` to `t1` seconds of simulated time (a push that
    /// starts in the past acts for what is left of it). It is recorded in
    /// [`Transfer::config`] and the summary, so the run can be replayed.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] named `push.t0`, `push.t1` or
    /// `push.force` for a bad push (times not finite, `t0` negative, `t1`
    /// not after `t0`, a force not finite), or `push` when the run already
    /// has [`crate::MAX_PUSHES`]; the run is unchanged.
    pub fn push(&mut self, t0: f64, t1: f64, force: [f64; 3]) -> Result<(), SimError> {
        let p = crate::config::Push { t0, t1, force };
        crate::config::check_push(&p)?;
        self.cfg.push.add(p)
    }

    /// Stops a teleoperated run safely because its input is bad: the log so
    /// far is kept and the summary says why.
    pub fn stop_on_input(&mut self, line: usize, message: String) {
        if self.finished.is_none() {
            self.failure = Some(FailureReason::TeleopInput { line, message });
            self.finish();
        }
    }
}

/// Runs one transfer to the end without writing files:
/// `Transfer::new(cfg)?.run()`.
///
/// A transfer that fails while running (force or joint limit, slip, tilt,
/// timeout) is not an error: the outcome says `success: false` and why.
///
/// # Errors
/// As [`Transfer::new`] and [`Transfer::step`].
pub fn simulate_transfer(cfg: &TransferConfig) -> Result<TransferOutcome, SimError> {
    Transfer::new(cfg)?.run()
}
