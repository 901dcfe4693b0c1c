//! # melarm-sim
//!
//! A rapier3d (f64) physics simulation of the MELARM pair carrying a box,
//! the cooperative transfer of Section 4 of Nakano, Ozaki, Ishida and Kato
//! (4th ISIR, 1974), as a library.
//!
//! | paper | what | here |
//! |---|---|---|
//! | Table 1 | two 7-joint arms, servo rates and ranges | `world` (private: servos, sensors), [`RapierEngine`] (physics) |
//! | Fig 4 | torsion-bar torque sensors | [`Sensors::tau`] |
//! | Fig 8 | joint-4 torque reading against Eq 15 | [`joint4_sweep`] |
//! | Section 4 | tactile search and vise grip | [`Phase::Search`], [`Sensors::tactile`] |
//! | Section 2 | manual control by a master manipulator | [`Transfer::set_master_target`] |
//! | Eq 26 | the other hand's point through the box | the slave's nominal aim ([`slave`]) |
//! | Eq 27 | guarded secant path correction | [`Secant`] |
//! | Conclusion 2 | hand force from joint torques | [`ForceEstimator`], [`estimate_wrench`] |
//!
//! The right arm is the master: it steps its prehension point toward the
//! goal by `Delta P` regardless of force. The left arm, the slave, takes the
//! same nominal step (through Eq 26 and its own, possibly miscalibrated,
//! model of where the master stands) and corrects it from the force it
//! estimates with its own joint torque sensors, gravity and its expected
//! share of the box weight subtracted, with the guarded per-axis secant of
//! Eq 27 ([`SlaveMode::Secant`], the paper), nothing
//! ([`SlaveMode::OpenLoop`], the baseline) or an admittance law
//! ([`SlaveMode::Admittance`], beyond the paper).
//!
//! [`export`] writes the arms as URDF and MJCF, for Pinocchio, RViz,
//! MoveIt and MuJoCo. The tools built on the simulator (the `melarm`
//! command line, campaigns, the slave-law comparison, the goal map, the
//! paper's figures) are the crate `melarm-cli`.
//!
//! ## Modelling choices worth knowing
//! - **Servo stiffness** (see [`config`]): hydraulic joints at 1e5 N m/rad,
//!   electric ones at 2e4, gravity and expected load fed forward. Stiff, not
//!   rigid: with near-rigid joints a few millimetres of calibration error
//!   would squeeze the box with unphysical thousands of newtons; with these
//!   a 5 mm error gives internal forces of the order of the box weight.
//! - **The weight split is statically indeterminate**: two hands gripping
//!   one box share its weight in a ratio set by the arms' stiffness, not by
//!   statics. The slave expects [`SlaveConfig::load_share`] (default half)
//!   and its correction drives the split there; the summary reports the
//!   split actually obtained (`slave_load_share_mean`), and the internal
//!   wrench counts any departure from an even split as vertical shear
//!   (`load_share_error_rms_n`).
//! - **The internal wrench** ([`wrench`]) is the part of the two hands'
//!   wrenches (forces and moments) in the null space of the grasp matrix,
//!   split as in Uchiyama and Dauchez's symmetric formulation (no metric
//!   weighing newtons against newton metres is needed for two hands): the
//!   internal force `(f_r - f_l) / 2` in squeeze along the line between
//!   the hands and shear across it, and the internal moment
//!   `(m_r - m_l) / 2` in twist and bending.
//! - **Planning margin** ([`TransferConfig::plan_margin`], 2 degrees): the
//!   master's path (true geometry) and the slave's expected path (through
//!   its believed shoulder offset) are planned that far inside every joint
//!   limit, and [`check_goal`] runs the very planning of [`Transfer::new`];
//!   while a run goes on, a commanded posture keeps as much of the margin
//!   as its target allows, so a force correction that eats into it is not
//!   a failure.
//! - **Arms** are reduced-coordinate multibodies with implicit
//!   series-elastic servos: the chain cannot separate and its stiffness
//!   does not depend on solver iterations, so results converge with the
//!   physics rate (480 Hz default; within 5 % at 960 and 1920 Hz, tested).
//! - **Torque readings** are the actuator torque the integrator applied
//!   (the servo spring's deflection), with each sensor's fixed bias and
//!   gain error, noise and quantisation. Encoders have an offset and 16-bit
//!   quantisation. The controllers' arm models are wrong by the configured
//!   [`ModelError`] (5 % on masses and centres of gravity by default).
//! - **Actuators saturate** at [`ServoConfig::torque_limit`] (by default
//!   1.5x the largest static torque anywhere in the joint ranges with half
//!   a [`DESIGN_PAYLOAD`] box at the hand, [`static_torque_envelope`]);
//!   sustained
//!   saturation stops a run (`torque_saturation`).
//! - **The grip holds by friction**: a vise clamps with a bounded force,
//!   an elasto-plastic friction element bounds what it carries (sliding
//!   and twisting on one limit surface, its size set by the clamp plus the
//!   squeeze; tipping capped at the pad's edge), and beyond that the box
//!   slides in the hand for good; the pads' slip sensors measure the
//!   slide, with their own noise and resolution, and the safety stop reads
//!   them (`grip_slip`), not a ground-truth threshold.
//! - **Every link collides** with the table, the box and the other arm;
//!   a touch that persists past a debounce stops a run (`collision`).
//! - **The default run is a realistic robot** (every disturbance on);
//!   [`TransferConfig::ideal`] (`--ideal`) turns them off.
//! - **Force estimation**: the default estimator fits force and moment at
//!   the hand together ([`estimate_wrench`]) because the vises also
//!   exchange moments, which melarm-core's force-only fit
//!   ([`melarm_core::estimate_force`], selectable) reads as force.
//!
//! ## The shape
//! - [`Engine`] ([`engine`]): the plant boundary, a trait a physics engine
//!   implements; [`RapierEngine`] is the rapier one, the default, and
//!   [`Transfer::with_engine`] runs a transfer on a caller's own. Out to
//!   the engine go each joint's drive for the coming step
//!   ([`JointDrive`]: spring, damper, rest point, constant torque), the
//!   push on the box, closing and opening the vises; back come the
//!   joints' true angles and rates, the pads' raw force, the vises' true
//!   permanent slide, the grip wrenches, the grasp points, the box pose
//!   and what the links touch.
//! - `World` (private): melarm's side of the boundary: the servo law
//!   (ramps and slew, the actuators' lag, the feed-forward from the
//!   believed models, saturation), the sensors' error models (encoder
//!   offsets, torque bias and gain, noise, quantisation, drift, the slip
//!   sensors' noise and resolution), the ground truth's assembly, the time
//!   and every random stream: every engine gets the same noise from the
//!   same seed.
//! - [`Sensors`]: a snapshot of what the robot can measure (encoders,
//!   torque sensors with their errors, tactile pads, slip sensors, which
//!   actuators are saturated): the only input a controller gets. [`Truth`]:
//!   box pose, grip wrenches and grasp points, the internal wrench, for
//!   logs, metrics and the safety monitor only.
//! - Controllers: the master ([`master`]: planned path or streamed
//!   targets) and the slave ([`slave`]) with its law behind the
//!   [`SlaveLaw`] trait ([`Secant`], [`OpenLoop`], [`Admittance`], or the
//!   caller's own).
//! - [`Transfer`]: the task as a state machine, stepped one sensing tick at
//!   a time, with [`Metrics`] and a safety monitor; [`LogRow`] is the log
//!   schema, defined once.
//!
//! ## Entry points
//! [`Transfer::new`] and [`Transfer::step`] run a transfer you can watch
//! and steer; [`simulate_transfer`] runs one to the end
//! ([`TransferOutcome`]: a serialisable [`TransferSummary`] and the
//! [`TransferLog`] as columns); [`check_goal`] says whether a goal would be
//! accepted without running; [`joint4_sweep`] is Fig 8's rig (one arm in
//! free space, its torque sensor against Eq 15).
//!
//! ```no_run
//! use melarm_sim::{SlaveMode, Status, Transfer, TransferConfig};
//! let mut cfg = TransferConfig::default();
//! cfg.slave.mode = SlaveMode::Secant;
//! cfg.calibration_error = 0.005;
//! let mut run = Transfer::new(&cfg).unwrap();
//! while run.step().unwrap() == Status::Running {
//!     let _tau = run.sensors().tau[1]; // what the slave's sensors read
//! }
//! assert!(run.summary().success);
//! ```
#![forbid(unsafe_code)]

pub mod config;
pub mod engine;
mod envelope;
mod error;
pub mod export;
pub mod log;
pub mod master;
mod metrics;
pub mod options;
mod phase;
mod plan;
mod rig;
mod safety;
mod sensors;
pub mod slave;
mod summary;
mod sweep;
mod transfer;
mod world;
pub mod wrench;

pub use config::{
    DEFAULT_ACTUATOR_LAG, DEFAULT_COULOMB_FRICTION, DEFAULT_PLAN_MARGIN, DEFAULT_TORQUE_LIMIT,
    DEFAULT_VISCOUS_FRICTION, DESIGN_PAYLOAD, ENGINES, EngineKind, ForceEstimator, GripConfig,
    Layout, MAX_PLAN_MARGIN, MAX_SENSOR_LATENCY, ModelError, PhysicsConfig, SafetyLimits,
    SensorConfig, ServoConfig, SlaveConfig, SlaveMode, TORQUE_LIMIT_MARGIN, TaskRates,
    TransferConfig,
};
pub use config::{MAX_PUSHES, Push, Pushes};
pub use engine::{Engine, EngineFactory, JointDrive, build_engine, register_engine};
pub use envelope::static_torque_envelope;
pub use error::SimError;
pub use log::{LogRow, TransferLog, log_columns};
pub use master::{Event, TargetStatus};
pub use metrics::Metrics;
pub use options::{OptionKind, OptionValue, RUN_OPTIONS, RunOption, RunOptions};
pub use phase::Phase;
pub use plan::{Clearance, check_goal, path_clearance};
pub use rig::{believed_models, sim_arm_model};
pub use sensors::{Sensors, Truth};
pub use slave::{
    Admittance, LOG_CONDITION_LIMIT, OpenLoop, Secant, SlaveInput, SlaveLaw, WrenchEstimate,
    estimate_wrench,
};
pub use summary::{FailureReason, TransferOutcome, TransferSummary};
pub use sweep::{Joint4Sweep, SweepConfig, joint4_sweep};
pub use transfer::{Status, Transfer, check_box_rotation, simulate_transfer};
pub use world::{CONTACT_BOX, CONTACT_OTHER_ARM, CONTACT_TABLE, RapierEngine};
