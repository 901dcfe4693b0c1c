//! Configuration of the world and of the transfer, with the documented
//! defaults.
//!
//! # Frames
//! The *robot frame* R has its origin midway between the two shoulder
//! points, at shoulder height: `x` to the robot's right, `y` forward, `z` up
//! (the paper's `i`, `j`, `k`). The right shoulder frame S is R shifted to
//! `(+s/2, 0, 0)`, the left shoulder frame S' to `(-s/2, 0, 0)`, with `s` the
//! shoulder separation; all three are parallel. Goals and box positions on
//! the command line are box-centre points in R.
//!
//! # Default layout
//! Shoulders 0.8 m apart (the layout of `docs/paper.md`). A table whose top is
//! 1.40 m below the shoulders, spanning 0.15 m to 1.0 m forward. A 10 kg box,
//! 0.40 m between the gripped faces (x), 0.30 m deep (y) and 0.30 m high (z),
//! resting on the table with its centre at `(0, 0.40, -1.25)`. The goal is
//! `(0, 0.60, -1.25)`, on the table 0.20 m further forward. The hands grip
//! the box's side faces pointing forward and 35 degrees down
//! (`Grasp::pointing(0.40, 35 deg)`); the master path lifts the box 0.05 m,
//! carries it, and lowers it.
//!
//! Why 35 degrees: with Table 1's lengths the wrist can only be between
//! 1.023 m (joint 4 at its 60 degree limit) and 1.18 m (the arm straight)
//! from the shoulder, and the path spans about 9 cm of that 16 cm shell: the
//! lifted start is its nearest point, the goal its farthest. With the hands
//! 45 degrees down (the layout before) the lifted start put the wrists
//! 1.025 m from the shoulders, joint 4 at 58.3 degrees, so no path kept the
//! 2 degree planning margin, and a 5 mm calibration error took the slave's
//! joint 4 past 60 degrees for 4 of the 20 seeds 100-119. Pitching the
//! hands up moves the wrists back and down, away from the shoulders. A scan
//! over the grasp pitch (20 to 70 degrees) and the box start (y 0.26 to 0.64
//! m, the same 20 cm carry and 5 cm lift), scoring the largest margin the
//! master path and the slave's expected paths keep (over those 20 seeds with
//! a 5 mm error) and the wrist's room to both ends of the shell, puts the
//! balance at 35 degrees with the start and goal kept: joint 3's room
//! shrinks below it and joint 4's above it. The wrists then stay 1.059 to
//! 1.152 m from the shoulders (3.6 cm from the joint 4 limit, 2.8 cm from
//! full reach), joint 4 between 25.0 and 52.6 degrees, and the least
//! distance of each joint to its nearer limit along the path is, in degrees,
//! 23.5, 25.6, 7.8, 7.4, 103.3, 13.0, 13.1 (joints 1-7, both arms): the
//! lowest elbow itself keeps the margin everywhere, with room. Through the
//! slave's believed geometry with a 5 mm error (seeds 100-119) the left
//! arm's least distances are 23.2, 25.0, 6.7, 6.4, 102.1, 12.4, 12.4.
//! `melarm goals` maps the goals this layout accepts (the README quotes
//! the count, which its test checks against the map): a band through the
//! start from `y = 0.15` on the table to `y = 1.0` at `z = -1.05` (at 45
//! degrees no goal kept the margin).
//!
//! # Servo stiffness
//! Joints 1-4 (electro-hydraulic) default to 1e5 N m/rad and joints 5-7
//! (electric) to 2e4 N m/rad: stiff, not rigid. With near-rigid joints a
//! millimetre of calibration error between the arms would produce internal
//! forces of thousands of newtons, which no real pair of servos holding a
//! box produces; with these values a 5 mm error produces internal forces of
//! the order of the box weight, which is what the slave's correction has to
//! remove. Gravity (and the expected box load) is fed forward from the core
//! model, so the stiffness sets how the arms yield to *unexpected* loads
//! without costing posture accuracy.
//!
//! # Realistic defaults
//! The default robot is not ideal ([`TransferConfig::ideal`] is):
//!
//! | disturbance | default | why |
//! |---|---|---|
//! | calibration error (slave's shoulder offset) | 5 mm, direction from the seed | a hand-measured mounting |
//! | model error (masses, centres of gravity) | 5 %, signs from the seed | links weighed with cabling and covers guessed |
//! | model error (lengths) | 0.1 % | about 0.5 mm a link, a measured arm |
//! | torque noise | 0.5 N m (1 sigma, white) | strain-gauge torsion bars |
//! | torque bias | 0.5 N m (1 sigma, fixed per sensor) | zero drift |
//! | torque gain error | 1 % (1 sigma, fixed per sensor) | calibration of the gauges |
//! | torque quantisation | 0.01 N m | |
//! | encoder offset | 0.2 mrad (1 sigma, fixed per joint) | homing |
//! | encoder quantisation | 2 pi / 2^16 rad | 16-bit absolute encoders |
//! | slip sensor quantisation | 63.5 um | one count of a 400 cpi optical displacement sensor |
//! | slip sensor noise | 30 um (1 sigma, white, per axis) | about half a count (assumed) |
//! | torque sensor drift | 0.02 N m/sqrt(s) random walk | a strain-gauge bridge's zero moving with temperature ([`SensorConfig::torque_drift`]) |
//! | sensor latency | 1/120 s (one sensing tick) | read on one tick, acted on at the next ([`SensorConfig::latency`]) |
//! | control-rate jitter | up to 2 ms late per tick | clock-interrupt dispatch ([`TaskRates::jitter`]) |
//! | actuator lag | 15 Hz (t1-t4, hydraulic), 50 Hz (t5-t7, electric) | [`DEFAULT_ACTUATOR_LAG`] |
//! | joint friction | 1 N m + 2 N m s/rad (t1-t4), 0.2 N m + 0.2 N m s/rad (t5-t7) | [`DEFAULT_COULOMB_FRICTION`], [`DEFAULT_VISCOUS_FRICTION`] |

//!
//! # The parts
//! Each part of the configuration is a module of its own, with its struct,
//! its defaults and its own checks: the layout, the servos, the physics,
//! the task rates, the sensors, the vises, the slave, the safety limits,
//! the model errors and the pushes on the box (the options a run is asked for, and the fields each
//! sets, are [`crate::options`]). This module holds [`TransferConfig`], which ties them
//! together, and [`TransferConfig::validate`], which calls each part's
//! checks.

mod engine;
mod grip;
mod layout;
mod model_error;
mod physics;
mod push;
mod rates;
mod safety;
mod sensors;
mod servo;
mod slave;

use serde::{Deserialize, Serialize};

use crate::error::SimError;

pub use engine::{ENGINES, EngineKind};
pub use grip::GripConfig;
pub use layout::Layout;
pub use model_error::ModelError;
pub use physics::PhysicsConfig;
pub(crate) use push::check_push;
pub use push::{MAX_PUSHES, Push, Pushes};
pub use rates::TaskRates;
pub(crate) use rates::steps_per_tick;
pub use safety::SafetyLimits;
pub use sensors::{MAX_SENSOR_LATENCY, SensorConfig};
pub use servo::{
    DEFAULT_ACTUATOR_LAG, DEFAULT_COULOMB_FRICTION, DEFAULT_TORQUE_LIMIT, DEFAULT_VISCOUS_FRICTION,
    DESIGN_PAYLOAD, ServoConfig, TORQUE_LIMIT_MARGIN,
};
pub use slave::{ForceEstimator, SlaveConfig, SlaveMode};

/// Everything one transfer needs. `TransferConfig::default()` is the default
/// transfer of the command line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TransferConfig {
    /// Goal of the box centre, in the robot frame R, metres.
    pub goal: [f64; 3],
    /// Slave law and its tuning.
    pub slave: SlaveConfig,
    /// Error of the slave's model of the shoulder-to-shoulder offset,
    /// metres, in a direction drawn from `seed` (uniform on the sphere).
    /// The slave approaches the box through this wrong model; the search
    /// closes along the box's x axis until touch, so the error's y and z
    /// components end up as a grip offset and only its x component (along
    /// the line between the hands) squeezes or stretches the box once the
    /// slave follows Eq 26 through the same model. Seed 0 draws
    /// `(0.90, -0.19, 0.39)`: 4.5 mm of a 5 mm error along x.
    pub calibration_error: f64,
    /// Box mass, kilograms.
    pub box_mass: f64,
    /// Seed of every random draw (noise, calibration direction).
    pub seed: u64,
    /// Longest simulated time before the transfer is stopped, seconds.
    pub duration: f64,
    /// Master speed along its path, m/s (`Delta P` = speed / master rate).
    /// Streamed (teleoperation) targets are followed at this speed too.
    pub speed: f64,
    /// Largest rate at which the master turns the box toward a streamed
    /// target's rotation, rad/s.
    pub angular_speed: f64,
    /// Speed at which the hands close in during the search, m/s.
    pub search_speed: f64,
    /// Box-centre error to the goal accepted as success, metres.
    pub goal_tolerance: f64,
    /// Box tilt accepted as success, degrees.
    pub tilt_tolerance_deg: f64,
    /// World layout.
    pub layout: Layout,
    /// Servo model.
    pub servo: ServoConfig,
    /// Physics settings.
    pub physics: PhysicsConfig,
    /// Task rates.
    pub rates: TaskRates,
    /// Sensor models.
    pub sensors: SensorConfig,
    /// The vises.
    pub grip: GripConfig,
    /// Errors of the controllers' arm models.
    pub model_error: ModelError,
    /// Safety stops.
    pub safety: SafetyLimits,
    /// How far inside every Table 1 joint limit the planned postures stay,
    /// radians (default [`DEFAULT_PLAN_MARGIN`], 2 degrees): the master's
    /// path, the slave's expected path and the pre-grasp poses are solved
    /// at the lowest feasible elbow within the limits shrunk by this, and a
    /// goal or streamed target whose path cannot keep it is refused. While
    /// a transfer runs, a commanded posture keeps as much of it as its
    /// target allows (see [`crate::check_goal`] and the `plan` module
    /// docs): a force correction that eats into it is not a failure.
    #[serde(default = "default_plan_margin")]
    pub plan_margin: f64,
    /// External pushes on the box during the run (none by default).
    #[serde(default)]
    pub push: Pushes,
    /// The direction of the calibration error (normalised; need not be a
    /// unit vector), robot frame; `[0, 0, 0]` (the default) draws it from
    /// `seed`, uniform on the sphere. For experiments that put the error
    /// along one axis (the README's stiffness sensitivity table).
    #[serde(default)]
    pub calibration_direction: [f64; 3],
    /// The physics engine (default rapier; older configurations without
    /// the field ran on rapier).
    #[serde(default)]
    pub engine: EngineKind,
}

/// The default [`TransferConfig::plan_margin`]: 2 degrees, radians.
pub const DEFAULT_PLAN_MARGIN: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// The largest [`TransferConfig::plan_margin`] (excluded): half the
/// narrowest Table 1 range (t7's 90 degrees), beyond which no posture keeps
/// it.
pub const MAX_PLAN_MARGIN: f64 = std::f64::consts::FRAC_PI_4;

fn default_plan_margin() -> f64 {
    DEFAULT_PLAN_MARGIN
}

impl Default for TransferConfig {
    fn default() -> Self {
        let layout = Layout::default();
        TransferConfig {
            goal: layout.default_goal(),
            slave: SlaveConfig::default(),
            calibration_error: 0.005,
            box_mass: 10.0,
            seed: 0,
            duration: 60.0,
            speed: 0.04,
            angular_speed: 0.1,
            search_speed: 0.03,
            goal_tolerance: 0.01,
            tilt_tolerance_deg: 3.0,
            layout,
            servo: ServoConfig::default(),
            physics: PhysicsConfig::default(),
            rates: TaskRates::default(),
            sensors: SensorConfig::default(),
            grip: GripConfig::default(),
            model_error: ModelError::default(),
            safety: SafetyLimits::default(),
            plan_margin: DEFAULT_PLAN_MARGIN,
            push: Pushes::NONE,
            calibration_direction: [0.0; 3],
            engine: EngineKind::Rapier,
        }
    }
}

impl TransferConfig {
    /// The default transfer with every disturbance off: no calibration or
    /// model error, perfect sensors (no noise, bias, drift, gain error,
    /// offset or quantisation, no latency), control ticks on time, ideal
    /// actuators (no lag) and frictionless joints. The physics (compliance,
    /// the grips' friction, torque limits, collisions) stays real.
    pub fn ideal() -> TransferConfig {
        let mut c = TransferConfig::default();
        c.make_ideal();
        c
    }

    /// Turns every disturbance of this configuration off (see
    /// [`TransferConfig::ideal`]).
    pub fn make_ideal(&mut self) {
        self.calibration_error = 0.0;
        self.model_error = ModelError::NONE;
        let s = &mut self.sensors;
        s.torque_noise = 0.0;
        s.torque_quantum = 0.0;
        s.torque_bias = 0.0;
        s.torque_gain_error = 0.0;
        s.encoder_offset = 0.0;
        s.encoder_quantum = 0.0;
        self.grip.make_ideal();
        s.latency = 0.0;
        s.torque_drift = 0.0;
        self.rates.jitter = 0.0;
        let v = &mut self.servo;
        v.actuator_lag = [0.0; 7];
        v.coulomb_friction = [0.0; 7];
        v.viscous_friction = [0.0; 7];
    }
}

fn positive(name: &'static str, v: f64) -> Result<(), SimError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            name,
            value: v,
            reason: "must be finite and positive",
        })
    }
}

fn non_negative(name: &'static str, v: f64) -> Result<(), SimError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            name,
            value: v,
            reason: "must be finite and not negative",
        })
    }
}

fn at_least_one(name: &'static str, n: usize) -> Result<(), SimError> {
    if n >= 1 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            name,
            value: n as f64,
            reason: "must be at least 1",
        })
    }
}

impl TransferConfig {
    /// Checks every parameter's domain (not the goal's reachability, which
    /// [`crate::simulate_transfer`] checks along the whole path).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the first offending value.
    pub fn validate(&self) -> Result<(), SimError> {
        // The checks run in the order they always have (the servo, physics,
        // sensor and safety fields in two groups each, between other
        // parts'), so that a configuration with several bad values still
        // reports the same first one.
        self.check_task()?;
        self.layout.check()?;
        self.servo.check_springs()?;
        self.physics.check()?;
        self.rates.check(self.physics.dt)?;
        self.sensors.check_readings()?;
        self.slave.check()?;
        self.safety.check_stops()?;
        self.servo.check_torque_limit()?;
        self.physics.check_pgs()?;
        self.grip.check()?;
        self.model_error.check()?;
        self.sensors.check_errors()?;
        self.safety.check_limits()?;
        self.check_plan_margin()?;
        self.push.check()?;
        self.servo.check_plant()?;
        self.sensors.check_plant()?;
        self.check_calibration_direction()
    }

    /// Checks the task's own values: the goal finite, the calibration
    /// error not negative, the box mass, duration, speeds and tolerances
    /// positive.
    fn check_task(&self) -> Result<(), SimError> {
        for (k, &g) in self.goal.iter().enumerate() {
            if !g.is_finite() {
                return Err(SimError::InvalidParameter {
                    name: ["goal.x", "goal.y", "goal.z"][k],
                    value: g,
                    reason: "must be finite",
                });
            }
        }
        non_negative("calibration_error", self.calibration_error)?;
        positive("box_mass", self.box_mass)?;
        positive("duration", self.duration)?;
        positive("speed", self.speed)?;
        positive("angular_speed", self.angular_speed)?;
        positive("search_speed", self.search_speed)?;
        positive("goal_tolerance", self.goal_tolerance)?;
        positive("tilt_tolerance_deg", self.tilt_tolerance_deg)?;
        Ok(())
    }

    /// Checks the calibration direction: every component finite.
    fn check_calibration_direction(&self) -> Result<(), SimError> {
        for (k, &v) in self.calibration_direction.iter().enumerate() {
            if !v.is_finite() {
                return Err(SimError::InvalidParameter {
                    name: [
                        "calibration_direction.x",
                        "calibration_direction.y",
                        "calibration_direction.z",
                    ][k],
                    value: v,
                    reason: "must be finite",
                });
            }
        }
        Ok(())
    }

    /// Checks the planning margin: finite, not negative and below
    /// [`MAX_PLAN_MARGIN`].
    fn check_plan_margin(&self) -> Result<(), SimError> {
        if !(self.plan_margin.is_finite()
            && self.plan_margin >= 0.0
            && self.plan_margin < MAX_PLAN_MARGIN)
        {
            return Err(SimError::InvalidParameter {
                name: "plan_margin",
                value: self.plan_margin,
                reason: "must be finite, not negative and below pi/4 rad (45 deg, half the \
                         narrowest Table 1 range)",
            });
        }
        Ok(())
    }
}
