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
//! Eq 27 is read with the sign the reading notes give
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

use std::time::Instant;

use melarm_core::{Mat3, STANDARD_GRAVITY, Side, Vec3};

use crate::config::{SlaveMode, TransferConfig, steps_per_tick};
use crate::error::SimError;
use crate::log::{LogRow, PerJoint, Rpy, Scalar, TransferLog, Xyz};
use crate::master::{Event, Master, MasterMode, TargetStatus, is_rotation};
use crate::metrics::Metrics;
use crate::phase::Phase;
use crate::plan::{Plan, SEARCH_OVERTRAVEL, plan, solve, solve_command};
use crate::safety::{SafetyMonitor, side_name};
use crate::sensors::{Sensors, Truth};
use crate::slave::{Slave, SlaveLaw, builtin_law};
use crate::summary::{FailureReason, TransferOutcome, TransferSummary};
use crate::world::World;

/// How far above its pre-grasp pose each hand starts, metres.
const READY_HEIGHT: f64 = 0.10;
/// How long the hands take to back away from the released box, seconds.
const RELEASE_TIME: f64 = 0.5;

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

/// The state machine: each phase carries its own state.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    Approach,
    Search {
        /// Tactile contact seen, `[right, left]`.
        contact: [bool; 2],
        /// How far each hand has closed in, metres.
        travel: [f64; 2],
    },
    Transfer,
    Place,
    Release,
    Done,
}

impl Stage {
    fn phase(&self) -> Phase {
        match self {
            Stage::Approach => Phase::Approach,
            Stage::Search { .. } => Phase::Search,
            Stage::Transfer => Phase::Transfer,
            Stage::Place => Phase::Place,
            Stage::Release => Phase::Release,
            Stage::Done => Phase::Done,
        }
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
    world: World,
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
    /// `cfg.goal`.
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
    /// included).
    pub fn new(cfg: &TransferConfig) -> Result<Transfer, SimError> {
        cfg.validate()?;
        Transfer::build(cfg, builtin_law(cfg)?)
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
        Transfer::build(&cfg, law)
    }

    fn build(cfg: &TransferConfig, law: Box<dyn SlaveLaw>) -> Result<Transfer, SimError> {
        let wall = Instant::now();
        let mut world = World::new(cfg)?;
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

    /// The latest sensor snapshot (taken at the last sensing tick): all a
    /// controller may see.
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

    /// Whether the master is holding because its last target was refused.
    pub fn master_holding(&self) -> bool {
        self.master.hold
    }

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

    fn offer(&mut self, p: Vec3, r: Mat3) -> TargetStatus {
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
        self.world.step();
        self.steps += 1;
        self.phase_time += dt;
        let sense = self.steps.is_multiple_of(self.n_sense);
        let master_tick = self.steps.is_multiple_of(self.n_master);
        let slave_tick = self.steps.is_multiple_of(self.n_slave);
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
        if self.stage == Stage::Done || self.failure.is_some() {
            return Ok(self.finish());
        }
        Ok(sense)
    }

    /// A sensing tick: read every sensor, let the slave estimate its force,
    /// update the metrics, check the safety limits, and log a row.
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
        let held = phase >= Phase::Transfer && phase <= Phase::Place;
        self.slave.sense(&s, held);
        self.metrics.record(phase, &truth, self.weight);
        if self.failure.is_none() {
            self.failure = self.safety.check(phase, &truth, &s);
        }
        if let Stage::Search { contact, .. } = &mut self.stage {
            for (k, c) in contact.iter_mut().enumerate() {
                if s.tactile[k] > self.cfg.sensors.tactile_threshold {
                    *c = true;
                }
            }
        }
        self.sensors = s;
        self.truth = truth;
        self.rows.push(self.row());
    }

    fn row(&self) -> LogRow {
        let s = &self.sensors;
        let tr = &self.truth;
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

    fn fail_ik(&mut self, side: Side, e: &melarm_core::Error) {
        self.failure = Some(match e {
            melarm_core::Error::JointLimit { joint, value, .. } => FailureReason::JointLimit {
                arm: side_name(side).to_string(),
                joint: *joint,
                value_rad: *value,
            },
            other => FailureReason::Unreachable {
                arm: side_name(side).to_string(),
                cause: other.to_string(),
            },
        });
    }

    fn enter(&mut self, stage: Stage) {
        self.stage = stage;
        self.phase_time = 0.0;
    }

    fn x_b(&self) -> Vec3 {
        self.master.box_rotation.column(0).into_owned()
    }

    fn advance_phase(&mut self, master_tick: bool, slave_tick: bool) -> Result<(), SimError> {
        match self.stage {
            Stage::Approach => {
                let settled = self.world.servo_settled(Side::Right, 5e-3)
                    && self.world.servo_settled(Side::Left, 5e-3);
                if settled && self.phase_time > 0.5 {
                    self.enter(Stage::Search {
                        contact: [false; 2],
                        travel: [0.0; 2],
                    });
                }
            }
            Stage::Search {
                contact,
                mut travel,
            } => {
                if contact[0] && contact[1] {
                    self.close_grips();
                } else if master_tick {
                    let ds = self.search_step;
                    let x_b = self.x_b();
                    for k in 0..2 {
                        if contact[k] {
                            continue;
                        }
                        travel[k] += ds;
                        if travel[k] > self.cfg.layout.approach_clearance + SEARCH_OVERTRAVEL {
                            self.failure = Some(FailureReason::NoContact {
                                arm: side_name([Side::Right, Side::Left][k]).to_string(),
                            });
                        }
                    }
                    self.stage = Stage::Search { contact, travel };
                    if !contact[0] {
                        self.master.hand -= x_b * ds;
                        match solve_command(
                            &self.master.arm,
                            &self.master.hand,
                            &self.master.rotation,
                            self.plan.margin,
                        ) {
                            Ok(q) => self.world.set_target(Side::Right, &q),
                            Err(e) => self.fail_ik(Side::Right, &e),
                        }
                    }
                    if !contact[1] {
                        self.slave.hand += x_b * ds;
                        match solve_command(
                            &self.slave.arm,
                            &self.slave.hand,
                            &self.slave.rotation,
                            self.plan.margin,
                        ) {
                            Ok(q) => self.world.set_target(Side::Left, &q),
                            Err(e) => self.fail_ik(Side::Left, &e),
                        }
                    }
                }
            }
            Stage::Transfer | Stage::Place => {
                if master_tick && self.stage == Stage::Transfer {
                    match self.master.advance(&self.plan) {
                        Ok(q) => self.world.set_target(Side::Right, &q),
                        Err(e) => self.fail_ik(Side::Right, &e),
                    }
                }
                if slave_tick && !self.slave.tick(&self.sensors)? {
                    self.failure = Some(FailureReason::NonFinite {
                        what: "slave law correction".to_string(),
                    });
                    return Ok(());
                }
                if master_tick || slave_tick {
                    let k = self.master.box_rotation * self.slave.rotation;
                    let x_b = self.x_b();
                    match self.slave.aim(&self.master.hand, &x_b, &k) {
                        Ok(q) => self.world.set_target(Side::Left, &q),
                        Err(e) => self.fail_ik(Side::Left, &e),
                    }
                }
                if self.stage == Stage::Transfer && self.master.arrived(&self.plan) {
                    self.enter(Stage::Place);
                }
                if self.stage == Stage::Place && self.phase_time > 1.0 {
                    self.open_grips();
                }
            }
            Stage::Release => {
                if self.phase_time > 1.0 {
                    self.enter(Stage::Done);
                }
            }
            Stage::Done => {}
        }
        Ok(())
    }

    fn close_grips(&mut self) {
        self.world.grip(Side::Right);
        self.world.grip(Side::Left);
        // The box is now expected on the hands: feed its weight forward,
        // split as the slave expects.
        let slave_load = self.slave.expected_load();
        self.world.set_expected_load(
            Side::Right,
            Vec3::new(0.0, 0.0, -(1.0 - self.cfg.slave.load_share) * self.weight),
        );
        self.world.set_expected_load(Side::Left, slave_load);
        self.master.grip = self.master.hand;
        self.grip_time = Some(self.world.time);
        self.enter(Stage::Transfer);
        self.slave.reset_mean();
        // A target given before the grip is checked now.
        if let MasterMode::Stream { pending, .. } = &mut self.master.mode
            && let Some((p, r)) = pending.take()
        {
            self.offer(p, r);
        }
    }

    fn open_grips(&mut self) {
        self.metrics.goal_error_m =
            Some((self.world.box_pose().0 - Vec3::from(self.goal())).norm());
        self.world.release();
        self.world.set_expected_load(Side::Right, Vec3::zeros());
        self.world.set_expected_load(Side::Left, Vec3::zeros());
        let clearance = self.x_b() * self.cfg.layout.approach_clearance;
        self.master.hand += clearance;
        self.slave.hand += -clearance;
        let kr = self.master.hand_rotation(&self.master.box_rotation);
        let m = self.plan.margin;
        // Backing away slowly: a 3 cm step within one master tick would be
        // a jerk that saturates the actuators for nothing.
        if let Ok(q) = solve_command(&self.master.arm, &self.master.hand, &kr, m) {
            self.world.set_target_over(Side::Right, &q, RELEASE_TIME);
        }
        let kl = self.master.box_rotation * self.slave.rotation;
        if let Ok(q) = solve_command(&self.slave.arm, &self.slave.hand, &kl, m) {
            self.world.set_target_over(Side::Left, &q, RELEASE_TIME);
        }
        self.enter(Stage::Release);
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
            calibration_error: cfg.calibration_error,
            sensor_noise: cfg.sensors.torque_noise,
            box_mass: cfg.box_mass,
            duration: cfg.duration,
            log_rows: self.rows.len(),
            events: self.events.clone(),
            config: *cfg,
        }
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
