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
//! Shoulders 0.8 m apart (the reading notes' layout). A table whose top is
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
//! `melarm goals` maps the goals this layout accepts: 145 of its 2,448 grid
//! goals, a band through the start from `y = 0.15` on the table to
//! `y = 1.0` at `z = -1.05` (at 45 degrees no goal kept the margin).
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

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// How the slave (left) arm follows the master.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SlaveMode {
    /// The paper's guarded per-axis secant correction (Eq 27) on the force
    /// estimated from the slave's joint torques.
    #[default]
    Secant,
    /// No correction: the slave takes the nominal step only (the baseline).
    OpenLoop,
    /// Beyond the paper: an admittance law, correction velocity equal to the
    /// estimated force divided by a damping.
    Admittance,
    /// A law supplied by the caller ([`crate::Transfer::with_slave_law`],
    /// or a Python object with a `step` method).
    User,
}

impl SlaveMode {
    /// The command-line spelling (`secant`, `open-loop`, `admittance`).
    pub fn name(self) -> &'static str {
        match self {
            SlaveMode::Secant => "secant",
            SlaveMode::OpenLoop => "open-loop",
            SlaveMode::Admittance => "admittance",
            SlaveMode::User => "user",
        }
    }
}

/// How the slave turns its joint torques into the force it corrects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ForceEstimator {
    /// melarm-core's [`melarm_core::estimate_force`] (Conclusion 2): a pure
    /// force at the prehension point. Moments that the grip carries are
    /// misread as force.
    Force,
    /// Force and moment at the prehension point together (six unknowns from
    /// seven torques, [`crate::estimate_wrench`]); the force part is used.
    #[default]
    Wrench,
}

/// Where things are (see the module docs for the frames and the defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// Distance between the shoulder points along x, metres.
    pub shoulder_separation: f64,
    /// Height of the table top in R, metres (negative: below the shoulders).
    pub table_top: f64,
    /// Box size `[x, y, z]`, metres; `x` is the distance between the gripped
    /// faces (the `l0` of Eq 26).
    pub box_size: [f64; 3],
    /// Box centre at the start, in R, metres (resting on the table: its z is
    /// `table_top + box_size[2] / 2`).
    pub box_start: [f64; 2],
    /// How far the hands point below the horizontal, radians (35 degrees by
    /// default: see the module docs, "Default layout").
    pub grasp_pitch: f64,
    /// How far outside the faces the hands wait before the search, metres.
    pub approach_clearance: f64,
    /// How high the master lifts the box before carrying it, metres.
    pub lift_height: f64,
}

impl Default for Layout {
    fn default() -> Self {
        Layout {
            shoulder_separation: 0.8,
            table_top: -1.40,
            box_size: [0.40, 0.30, 0.30],
            box_start: [0.0, 0.40],
            grasp_pitch: 35.0 * std::f64::consts::PI / 180.0,
            approach_clearance: 0.03,
            lift_height: 0.05,
        }
    }
}

impl Layout {
    /// Height of the box centre when it rests on the table, metres.
    pub fn resting_z(&self) -> f64 {
        self.table_top + 0.5 * self.box_size[2]
    }
    /// The default goal: on the table at `y = 0.60` m, 0.20 m forward of
    /// the default start.
    pub fn default_goal(&self) -> [f64; 3] {
        [self.box_start[0], 0.60, self.resting_z()]
    }
}

/// Servo model of each joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ServoConfig {
    /// Position stiffness of each joint's force-based motor, N m/rad.
    pub stiffness: [f64; 7],
    /// Damping of each joint, as a time constant: damping = stiffness x
    /// this, N m s/rad. The motor's target velocity is the slewed command's
    /// rate, so the damping only resists tracking error, not the commanded
    /// motion (a damper against a fixed target would add `d * rate` of
    /// torque to every moving joint, and so to its torque reading).
    /// Rapier's motor leaves a static angle error proportional to this
    /// damping and to the sub-step (about 2 mrad at 0.02 s, 0.5 mrad at
    /// 0.005 s, with 240 Hz and 4 iterations); 0.005 s keeps the postures
    /// within a millimetre at the hand while still damping the servos.
    pub damping_time: f64,
    /// Feed the gravity torques (and, while the box is held, the expected
    /// box load) forward into the motor targets.
    pub feed_forward: bool,
    /// Largest torque each joint's actuator can apply, N m. The defaults
    /// are about 1.5 times the largest static torque (gravity plus half of
    /// the design payload's weight, [`DESIGN_PAYLOAD`]) over the default
    /// task's postures, rounded up (see the README's table).
    pub torque_limit: [f64; 7],
}

/// The heaviest box the default torque limits are sized for, kilograms.
pub const DESIGN_PAYLOAD: f64 = 20.0;

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig {
            stiffness: [1e5, 1e5, 1e5, 1e5, 2e4, 2e4, 2e4],
            damping_time: 0.005,
            feed_forward: true,
            torque_limit: DEFAULT_TORQUE_LIMIT,
        }
    }
}

/// The default actuator torque limits, N m (see
/// [`ServoConfig::torque_limit`]): 1.5 times the largest torque either arm
/// reads over a whole ideal default transfer with a [`DESIGN_PAYLOAD`] box
/// (joints 1-7: 170.8, 102.8, 23.8, 137.6, 20.6, 17.1, 37.3 N m), rounded
/// up; joint 3 (upper-arm rotation) gets 60 instead of 36, because it
/// carries little gravity but much of the internal force's moment, and the
/// uncorrected squeeze of a 5 mm calibration error (the open-loop
/// baseline) saturates it at 40.
pub const DEFAULT_TORQUE_LIMIT: [f64; 7] = [260.0, 160.0, 60.0, 210.0, 35.0, 30.0, 60.0];

/// The vises (see the world's module docs for the friction model).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripConfig {
    /// Clamping force of each vise, newtons.
    pub clamp_force: f64,
    /// Coulomb friction coefficient between pads and box.
    pub friction: f64,
    /// Stiffness of the pads' rubber, per linear axis, N/m.
    pub pad_stiffness: f64,
    /// Angular stiffness of the pads, N m/rad.
    pub pad_angular_stiffness: f64,
    /// Pad damping as a time constant (damping = stiffness x this), s.
    pub pad_damping_time: f64,
    /// Largest force along the pad's normal the jaws hold, newtons (a
    /// rigid stop in practice).
    pub normal_capacity: f64,
    /// Slip sensor: box travel on a pad that counts as slip, metres (more
    /// than the rubber's elastic deflection at the friction limit).
    pub slip_distance: f64,
    /// Slip sensor: box turn on a pad that counts as slip, radians.
    pub slip_angle: f64,
}

impl Default for GripConfig {
    fn default() -> Self {
        GripConfig {
            clamp_force: 150.0,
            friction: 0.6,
            pad_stiffness: 1e5,
            pad_angular_stiffness: 1e4,
            pad_damping_time: 0.005,
            normal_capacity: 1e4,
            slip_distance: 0.005,
            slip_angle: 0.05,
        }
    }
}

impl GripConfig {
    /// The tangential force one vise holds before the box slides, newtons
    /// (`2 mu N`: two jaws).
    pub fn tangential_capacity(&self) -> f64 {
        2.0 * self.friction * self.clamp_force
    }
}

/// Relative errors of the controllers' arm models (each parameter's sign
/// drawn from the seed; see [`crate::believed_models`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelError {
    /// Relative error of each link mass.
    pub mass: f64,
    /// Relative error of each centre-of-gravity ratio.
    pub com: f64,
    /// Relative error of each link length.
    pub length: f64,
}

impl Default for ModelError {
    /// 5 % on masses and centres of gravity (links weighed and balanced
    /// with their cabling, hoses and covers guessed), 0.1 % on lengths
    /// (about half a millimetre a link, a measured arm).
    fn default() -> Self {
        ModelError {
            mass: 0.05,
            com: 0.05,
            length: 0.001,
        }
    }
}

impl ModelError {
    /// No model error.
    pub const NONE: ModelError = ModelError {
        mass: 0.0,
        com: 0.0,
        length: 0.0,
    };
}

/// Physics integration settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhysicsConfig {
    /// Physics step, seconds (default 1/480 s). The arms are multibodies
    /// with implicit servo springs, so results converge with the step: the
    /// README's convergence table compares 480, 960 and 1920 Hz.
    pub dt: f64,
    /// Solver iterations (rapier sub-steps) per step.
    pub solver_iterations: usize,
    /// Capsules on every link that collide with the table, the box and the
    /// other arm (see [`crate::Truth::contact`]). Off, the links pass
    /// through everything and no collision is ever reported: faster, and
    /// blind.
    pub link_colliders: bool,
    /// Rapier's inner PGS iterations per sub-step
    /// (`num_internal_pgs_iterations`): the grips and contacts converge
    /// with 4.
    pub pgs_iterations: usize,
    /// Continuous collision detection (rapier's `max_ccd_substeps = 1`);
    /// nothing in this world moves fast enough to need it, so it is off by
    /// default, which saves its per-step sweep.
    pub ccd: bool,
    /// Rapier's unbiased "stabilization" passes per sub-step (its
    /// `num_internal_stabilization_iterations`, default 1).
    pub stabilization_iterations: usize,
    /// Inertia of each of the two intermediate shoulder bodies, kg m^2.
    pub shoulder_body_inertia: f64,
    /// Mass of each intermediate shoulder body, kg, at the shoulder point,
    /// carved out of the upper arm's 81 kg (see [`crate::sim_arm_model`]).
    /// (The multibody arms need no such mass for stiffness; the bodies
    /// keep the masses the impulse-joint arms of earlier versions needed,
    /// so that the inertia, which statics does not see, stays as it was.)
    pub shoulder_body_mass: f64,
    /// Inertia of each of the two intermediate wrist bodies, kg m^2.
    pub wrist_body_inertia: f64,
    /// Mass of each intermediate wrist body, kg, at the wrist point, carved
    /// out of the forearm's 18 kg.
    pub wrist_body_mass: f64,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            dt: 1.0 / 480.0,
            solver_iterations: 1,
            pgs_iterations: 4,
            link_colliders: true,
            ccd: false,
            stabilization_iterations: 1,
            shoulder_body_inertia: 1.0,
            shoulder_body_mass: 5.0,
            wrist_body_inertia: 0.02,
            wrist_body_mass: 1.0,
        }
    }
}

/// Rates of the fixed-rate tasks (the CRS monitor's tasks), hertz. Each must
/// divide the physics rate `1 / dt` exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TaskRates {
    /// Sensing (torque and tactile sensors) and logging: one log row per
    /// sensing tick.
    pub sensing: f64,
    /// Master stepping: one step of `Delta P` per tick.
    pub master: f64,
    /// Slave correction: one Eq 27 step per tick, on the mean of the force
    /// estimates since the previous one.
    pub slave: f64,
}

impl Default for TaskRates {
    fn default() -> Self {
        TaskRates {
            sensing: 120.0,
            master: 20.0,
            slave: 20.0,
        }
    }
}

/// Sensor models.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorConfig {
    /// Standard deviation of the Gaussian noise on each torque reading, N m.
    pub torque_noise: f64,
    /// Quantisation step of the torque readings, N m (0: none).
    pub torque_quantum: f64,
    /// Contact force on a pad above which the tactile sensor reports
    /// contact, newtons.
    pub tactile_threshold: f64,
    /// Standard deviation of each torque sensor's fixed bias, N m.
    pub torque_bias: f64,
    /// Standard deviation of each torque sensor's fixed relative gain
    /// error.
    pub torque_gain_error: f64,
    /// Standard deviation of each encoder's fixed offset, radians.
    pub encoder_offset: f64,
    /// Quantisation step of the encoders, radians (0: none).
    pub encoder_quantum: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            torque_noise: 0.5,
            torque_quantum: 0.01,
            tactile_threshold: 5.0,
            torque_bias: 0.5,
            torque_gain_error: 0.01,
            encoder_offset: 2e-4,
            // 16-bit absolute encoders.
            encoder_quantum: std::f64::consts::TAU / 65536.0,
        }
    }
}

/// Slave correction settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlaveConfig {
    /// Which law.
    pub mode: SlaveMode,
    /// How the force is estimated from the torques.
    pub estimator: ForceEstimator,
    /// The share of the box weight the slave expects to carry (the rest on
    /// the master). Two hands holding one box are statically indeterminate:
    /// the real split depends on the arms' stiffness; the correction drives
    /// the vertical force toward this share, so it also decides the split.
    pub load_share: f64,
    /// Eq 27 guard: largest correction per axis and step, metres.
    pub max_step: f64,
    /// Eq 27 guard: smallest force change the secant divides by, newtons.
    pub min_force_change: f64,
    /// Eq 27 guard: fallback compliance, metres per newton.
    pub compliance: f64,
    /// Forces below this (newtons) are not corrected.
    pub deadband: f64,
    /// Admittance damping, N s/m (correction velocity = force / damping).
    /// The default 4e4 is stable over the seeds tried with 5 mm error and
    /// 0.5 N m noise; 2e4 already rang into a limit cycle along the hand's
    /// stiff direction for one of six seeds (the secant adapts its gain per
    /// axis and does not need this tuning).
    pub admittance_damping: f64,
}

impl Default for SlaveConfig {
    fn default() -> Self {
        SlaveConfig {
            mode: SlaveMode::Secant,
            estimator: ForceEstimator::Wrench,
            load_share: 0.5,
            max_step: 0.002,
            min_force_change: 2.0,
            compliance: 2e-5,
            deadband: 2.0,
            admittance_damping: 40000.0,
        }
    }
}

/// Limits that stop a transfer safely (failure, not error).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafetyLimits {
    /// Largest internal force magnitude, newtons.
    pub max_internal_force: f64,
    /// How long a link may touch the table, the box or the other arm
    /// before the run is stopped (`collision`), seconds.
    pub collision_debounce: f64,
    /// How long an actuator may stay saturated before the run is stopped
    /// (`torque_saturation`), seconds.
    pub saturation_time: f64,
    /// How far a measured joint may pass its Table 1 limit, radians.
    pub joint_limit_margin: f64,
    /// Largest box tilt before the transfer is stopped, degrees.
    pub max_tilt_deg: f64,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        SafetyLimits {
            max_internal_force: 600.0,
            collision_debounce: 0.05,
            saturation_time: 0.25,
            joint_limit_margin: 0.02,
            max_tilt_deg: 10.0,
        }
    }
}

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
        }
    }
}

/// Overrides of the disturbances and the physics rate, as the command line
/// (`--ideal`, `--calibration-error`, ...) and Python give them: `None`
/// keeps the configuration's value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbances {
    /// Turn every disturbance off first ([`TransferConfig::make_ideal`]).
    pub ideal: bool,
    /// [`TransferConfig::calibration_error`], metres.
    pub calibration_error: Option<f64>,
    /// [`SensorConfig::torque_noise`], N m.
    pub sensor_noise: Option<f64>,
    /// [`SensorConfig::torque_bias`], N m.
    pub sensor_bias: Option<f64>,
    /// Every field of [`ModelError`] set to this.
    pub model_error: Option<f64>,
    /// The physics rate `1 / dt`, Hz.
    pub physics_hz: Option<f64>,
}

impl Disturbances {
    /// Applies the overrides to `cfg` (which [`TransferConfig::validate`]
    /// then checks: a non-positive rate becomes a non-finite `physics.dt`).
    pub fn apply(&self, cfg: &mut TransferConfig) {
        if self.ideal {
            cfg.make_ideal();
        }
        if let Some(v) = self.calibration_error {
            cfg.calibration_error = v;
        }
        if let Some(v) = self.sensor_noise {
            cfg.sensors.torque_noise = v;
        }
        if let Some(v) = self.sensor_bias {
            cfg.sensors.torque_bias = v;
        }
        if let Some(v) = self.model_error {
            cfg.model_error = ModelError {
                mass: v,
                com: v,
                length: v,
            };
        }
        if let Some(hz) = self.physics_hz {
            cfg.physics.dt = if hz > 0.0 { 1.0 / hz } else { f64::NAN };
        }
    }
}

impl TransferConfig {
    /// The default transfer with every disturbance off: no calibration or
    /// model error, perfect sensors (no noise, bias, gain error, offset or
    /// quantisation). The physics (compliance, friction, torque limits,
    /// collisions) stays real.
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

/// Steps of the physics rate per tick of a task at `rate`.
pub(crate) fn steps_per_tick(name: &'static str, dt: f64, rate: f64) -> Result<u64, SimError> {
    positive(name, rate)?;
    let n = 1.0 / (dt * rate);
    let k = n.round();
    if k < 1.0 || (n - k).abs() > 1e-6 {
        return Err(SimError::InvalidParameter {
            name,
            value: rate,
            reason: "must divide the physics rate 1/dt exactly",
        });
    }
    Ok(k as u64)
}

impl TransferConfig {
    /// Checks every parameter's domain (not the goal's reachability, which
    /// [`crate::simulate_transfer`] checks along the whole path).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the first offending value.
    pub fn validate(&self) -> Result<(), SimError> {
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
        let l = &self.layout;
        positive("layout.shoulder_separation", l.shoulder_separation)?;
        for (k, &s) in l.box_size.iter().enumerate() {
            positive(
                [
                    "layout.box_size.x",
                    "layout.box_size.y",
                    "layout.box_size.z",
                ][k],
                s,
            )?;
        }
        if !l.table_top.is_finite() {
            return Err(SimError::InvalidParameter {
                name: "layout.table_top",
                value: l.table_top,
                reason: "must be finite",
            });
        }
        for &b in &l.box_start {
            if !b.is_finite() {
                return Err(SimError::InvalidParameter {
                    name: "layout.box_start",
                    value: b,
                    reason: "must be finite",
                });
            }
        }
        if !(l.grasp_pitch.is_finite() && l.grasp_pitch.abs() <= std::f64::consts::FRAC_PI_2) {
            return Err(SimError::InvalidParameter {
                name: "layout.grasp_pitch",
                value: l.grasp_pitch,
                reason: "must lie in [-pi/2, pi/2]",
            });
        }
        positive("layout.approach_clearance", l.approach_clearance)?;
        non_negative("layout.lift_height", l.lift_height)?;
        for &k in &self.servo.stiffness {
            positive("servo.stiffness", k)?;
        }
        non_negative("servo.damping_time", self.servo.damping_time)?;
        let p = &self.physics;
        positive("physics.dt", p.dt)?;
        at_least_one("physics.solver_iterations", p.solver_iterations)?;
        positive("physics.shoulder_body_inertia", p.shoulder_body_inertia)?;
        positive("physics.shoulder_body_mass", p.shoulder_body_mass)?;
        positive("physics.wrist_body_inertia", p.wrist_body_inertia)?;
        positive("physics.wrist_body_mass", p.wrist_body_mass)?;
        steps_per_tick("rates.sensing", p.dt, self.rates.sensing)?;
        steps_per_tick("rates.master", p.dt, self.rates.master)?;
        steps_per_tick("rates.slave", p.dt, self.rates.slave)?;
        non_negative("sensors.torque_noise", self.sensors.torque_noise)?;
        non_negative("sensors.torque_quantum", self.sensors.torque_quantum)?;
        positive("sensors.tactile_threshold", self.sensors.tactile_threshold)?;
        let s = &self.slave;
        if !(0.0..=1.0).contains(&s.load_share) {
            return Err(SimError::InvalidParameter {
                name: "slave.load_share",
                value: s.load_share,
                reason: "must lie in [0, 1]",
            });
        }
        non_negative("slave.max_step", s.max_step)?;
        non_negative("slave.min_force_change", s.min_force_change)?;
        non_negative("slave.compliance", s.compliance)?;
        non_negative("slave.deadband", s.deadband)?;
        positive("slave.admittance_damping", s.admittance_damping)?;
        positive("safety.max_internal_force", self.safety.max_internal_force)?;
        positive("safety.collision_debounce", self.safety.collision_debounce)?;
        positive("safety.saturation_time", self.safety.saturation_time)?;
        for &t in &self.servo.torque_limit {
            positive("servo.torque_limit", t)?;
        }
        at_least_one("physics.pgs_iterations", p.pgs_iterations)?;
        let g = &self.grip;
        positive("grip.clamp_force", g.clamp_force)?;
        positive("grip.friction", g.friction)?;
        positive("grip.pad_stiffness", g.pad_stiffness)?;
        positive("grip.pad_angular_stiffness", g.pad_angular_stiffness)?;
        non_negative("grip.pad_damping_time", g.pad_damping_time)?;
        positive("grip.normal_capacity", g.normal_capacity)?;
        positive("grip.slip_distance", g.slip_distance)?;
        positive("grip.slip_angle", g.slip_angle)?;
        let me = &self.model_error;
        for (name, v) in [
            ("model_error.mass", me.mass),
            ("model_error.com", me.com),
            ("model_error.length", me.length),
        ] {
            non_negative(name, v)?;
            if v >= 0.5 {
                return Err(SimError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be below 0.5 (a relative error)",
                });
            }
        }
        non_negative("sensors.torque_bias", self.sensors.torque_bias)?;
        non_negative("sensors.torque_gain_error", self.sensors.torque_gain_error)?;
        if self.sensors.torque_gain_error >= 0.2 {
            return Err(SimError::InvalidParameter {
                name: "sensors.torque_gain_error",
                value: self.sensors.torque_gain_error,
                reason: "must be below 0.2",
            });
        }
        non_negative("sensors.encoder_offset", self.sensors.encoder_offset)?;
        non_negative("sensors.encoder_quantum", self.sensors.encoder_quantum)?;
        non_negative("safety.joint_limit_margin", self.safety.joint_limit_margin)?;
        positive("safety.max_tilt_deg", self.safety.max_tilt_deg)?;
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
