//! The run options, declared once.
//!
//! A run of the transfer is asked for by a handful of options: the slave
//! law, the goal, the disturbances, the box, the seed. [`RUN_OPTIONS`] is
//! their one declaration: name, kind, default, unit, documentation, the
//! [`TransferConfig`] fields each one sets, and the surfaces that offer it.
//! Every surface is built from it: the `melarm transfer`, `teleop` and
//! `compare` flags (the flag is the name with `-` for `_`), the campaign
//! spec's parameters, the keyword arguments of `melarm.simulate_transfer`
//! and `melarm.Transfer`, their type stubs (checked by a test), and the
//! names errors give (a configuration field back to the option that set
//! it, [`for_config_field`]).
//!
//! [`RunOptions`] holds one run's values; [`RunOptions::set`] takes a value
//! by option name (the campaign's and Python's way in),
//! [`RunOptions::to_config`] makes the [`TransferConfig`].

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::config::{
    DEFAULT_COULOMB_FRICTION, DEFAULT_VISCOUS_FRICTION, ENGINES, EngineKind, MAX_PLAN_MARGIN,
    ModelError, Push, SlaveMode, TransferConfig, steps_per_tick,
};
use crate::error::SimError;

/// What an option holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OptionKind {
    /// A slave law by its name ([`SLAVE_LAWS`]).
    Law,
    /// A physics engine by its name ([`crate::ENGINES`]).
    Engine,
    /// `[x, y, z]`, metres.
    Point,
    /// On or off.
    Flag,
    /// A finite number at least 0 (`positive`: above 0).
    Number {
        /// Whether 0 is refused too.
        positive: bool,
    },
    /// A seed: an integer in `[0, 2^64)`.
    Seed,
    /// Pushes on the box, repeatable: each `[t0, t1, fx, fy, fz]`
    /// (seconds, newtons).
    Push,
}

/// Where an option is offered (bits of [`RunOption::surfaces`]).
pub mod surface {
    /// `melarm transfer`.
    pub const TRANSFER: u8 = 1;
    /// `melarm teleop`.
    pub const TELEOP: u8 = 2;
    /// `melarm compare` (every law and seed gets the same value).
    pub const COMPARE: u8 = 4;
    /// A campaign spec's parameters (`base`, `grid`, `random`).
    pub const CAMPAIGN: u8 = 8;
    /// `melarm.simulate_transfer`, `melarm.Transfer` and the gym
    /// environment's keyword arguments.
    pub const PYTHON: u8 = 16;
}

/// One run option.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOption {
    /// Its name: the Python keyword and the campaign parameter; the flag
    /// is `--` and the name with `-` for `_`.
    pub name: &'static str,
    /// What it holds.
    pub kind: OptionKind,
    /// Its default, as documentation (an option left out keeps the
    /// configuration's value, which `--ideal` may have changed).
    pub default: &'static str,
    /// Its unit (empty when it has none).
    pub unit: &'static str,
    /// What it does, one sentence or two.
    pub doc: &'static str,
    /// The [`TransferConfig`] fields it sets (dotted paths, as
    /// [`SimError::InvalidParameter`] names them).
    pub config: &'static [&'static str],
    /// Where it is offered ([`surface`] bits).
    pub surfaces: u8,
}

impl RunOption {
    /// The command-line flag, e.g. `--calibration-error`.
    pub fn flag(&self) -> String {
        format!("--{}", self.name.replace('_', "-"))
    }

    /// Whether the option is offered on `surface` (a [`surface`] bit).
    pub fn on(&self, surface: u8) -> bool {
        self.surfaces & surface != 0
    }
}

/// The slave laws by the names the options take.
pub const SLAVE_LAWS: [(&str, SlaveMode); 3] = [
    ("secant", SlaveMode::Secant),
    ("open-loop", SlaveMode::OpenLoop),
    ("admittance", SlaveMode::Admittance),
];

const ALL: u8 = surface::TRANSFER | surface::TELEOP | surface::CAMPAIGN | surface::PYTHON;
const DISTURBANCE: u8 = ALL | surface::COMPARE;

/// Every run option, in command-line order.
pub const RUN_OPTIONS: [RunOption; 21] = [
    RunOption {
        name: "slave",
        kind: OptionKind::Law,
        default: "secant",
        unit: "",
        doc: "Slave (left arm) law: secant (the paper's Eq 27), open-loop (no correction) or \
              admittance.",
        config: &["slave.mode"],
        surfaces: ALL,
    },
    RunOption {
        name: "engine",
        kind: OptionKind::Engine,
        default: "rapier",
        unit: "",
        doc: "Physics engine: rapier (built in) or mujoco (from Python, with the melarm[mujoco] \
              extra); the controllers and the sensor models are the same on both.",
        config: &["engine"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "goal",
        kind: OptionKind::Point,
        default: "0,0.6,-1.25",
        unit: "m",
        doc: "Goal of the box centre X,Y,Z, robot frame R (origin midway between the \
              shoulders, x right, y forward, z up).",
        config: &["goal.x", "goal.y", "goal.z"],
        surfaces: surface::TRANSFER | surface::CAMPAIGN | surface::PYTHON,
    },
    RunOption {
        name: "ideal",
        kind: OptionKind::Flag,
        default: "off",
        unit: "",
        doc: "Turn every disturbance off (calibration and model error, sensor noise, bias, \
              drift, gain error, encoder offset and quantisation, the slip sensors' noise \
              and resolution, sensor latency, control jitter, actuator lag, joint friction) \
              before the other options apply: the idealised robot.",
        config: &[],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "calibration_error",
        kind: OptionKind::Number { positive: false },
        default: "0.005 (0 with ideal)",
        unit: "m",
        doc: "Error of the slave's model of the shoulder offset (direction drawn from the \
              seed).",
        config: &["calibration_error"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "sensor_noise",
        kind: OptionKind::Number { positive: false },
        default: "0.5 (0 with ideal)",
        unit: "N m",
        doc: "Standard deviation of the torque sensors' noise.",
        config: &["sensors.torque_noise"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "sensor_bias",
        kind: OptionKind::Number { positive: false },
        default: "0.5 (0 with ideal)",
        unit: "N m",
        doc: "Standard deviation of each torque sensor's fixed bias.",
        config: &["sensors.torque_bias"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "model_error",
        kind: OptionKind::Number { positive: false },
        default: "0.05 on masses and centres of gravity, 0.001 on lengths (0 with ideal)",
        unit: "",
        doc: "Relative error of the controllers' arm models: every link mass, \
              centre-of-gravity ratio and length off by this fraction, signs drawn from \
              the seed. A shorthand for mass_error, com_error and length_error together; \
              any of those given as well wins for its part.",
        config: &["model_error.mass", "model_error.com", "model_error.length"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "mass_error",
        kind: OptionKind::Number { positive: false },
        default: "0.05 (0 with ideal)",
        unit: "",
        doc: "Relative error of every link mass in the controllers' arm models (signs drawn \
              from the seed); wins over model_error.",
        // Named by the shorthand in a configuration error; a bad value
        // of this option is refused by its own name first.
        config: &["model_error.mass"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "com_error",
        kind: OptionKind::Number { positive: false },
        default: "0.05 (0 with ideal)",
        unit: "",
        doc: "Relative error of every centre-of-gravity ratio in the controllers' arm models \
              (signs drawn from the seed); wins over model_error.",
        // Named by the shorthand in a configuration error; a bad value
        // of this option is refused by its own name first.
        config: &["model_error.com"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "length_error",
        kind: OptionKind::Number { positive: false },
        default: "0.001 (0 with ideal)",
        unit: "",
        doc: "Relative error of every link length in the controllers' arm models (signs drawn \
              from the seed); wins over model_error.",
        // Named by the shorthand in a configuration error; a bad value
        // of this option is refused by its own name first.
        config: &["model_error.length"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "sensor_latency",
        kind: OptionKind::Number { positive: false },
        default: "0.008333 (one 120 Hz sensing tick; 0 with ideal)",
        unit: "s",
        doc: "How old the sensor snapshot the controllers see is, rounded to whole sensing \
              ticks; at most 0.25.",
        config: &["sensors.latency"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "sensor_drift",
        kind: OptionKind::Number { positive: false },
        default: "0.02 (0 with ideal)",
        unit: "N m/sqrt(s)",
        doc: "Random-walk intensity of each torque sensor's zero drift.",
        config: &["sensors.torque_drift"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "control_jitter",
        kind: OptionKind::Number { positive: false },
        default: "0.002 (0 with ideal)",
        unit: "s",
        doc: "Largest lateness of a master or slave tick (uniform, drawn per tick from the \
              seed); below 0.025.",
        config: &["rates.jitter"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "physics_hz",
        kind: OptionKind::Number { positive: true },
        default: "480",
        unit: "Hz",
        doc: "Physics rate: a multiple of the control rates (120 and 20 Hz), e.g. 960 or \
              1920.",
        config: &[
            "physics.dt",
            "physics.rate",
            "rates.sensing",
            "rates.master",
            "rates.slave",
        ],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "joint_friction",
        kind: OptionKind::Number { positive: false },
        default: "1",
        unit: "",
        doc: "The joints' Coulomb and viscous friction as a multiple of the defaults (1 N m and \
              2 N m s/rad on t1-t4, 0.2 N m and 0.2 N m s/rad on t5-t7); 0: frictionless \
              joints.",
        config: &["servo.coulomb_friction", "servo.viscous_friction"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "box_mass",
        kind: OptionKind::Number { positive: true },
        default: "10",
        unit: "kg",
        doc: "Mass of the box.",
        config: &["box_mass"],
        surfaces: DISTURBANCE,
    },
    RunOption {
        name: "seed",
        kind: OptionKind::Seed,
        default: "0",
        unit: "",
        doc: "Seed of every random draw: the same options and seed give the same log and \
              summary (wall-clock fields aside). A campaign gives each run its seed from \
              its `seeds`.",
        config: &["seed"],
        surfaces: surface::TRANSFER | surface::TELEOP | surface::PYTHON,
    },
    RunOption {
        name: "duration",
        kind: OptionKind::Number { positive: true },
        default: "60 (teleop: 600)",
        unit: "s",
        doc: "Longest simulated time.",
        config: &["duration"],
        surfaces: ALL,
    },
    RunOption {
        name: "plan_margin",
        kind: OptionKind::Number { positive: false },
        default: "2",
        unit: "deg",
        doc: "How far inside every joint limit the planned postures stay (the master's \
              path, the slave's expected path, the pre-grasp poses); a goal that cannot \
              keep it is refused. Below 45 degrees.",
        config: &["plan_margin"],
        surfaces: ALL,
    },
    RunOption {
        name: "push",
        kind: OptionKind::Push,
        default: "none",
        unit: "",
        doc: "A push on the box: T0,T1,FX,FY,FZ, a force on the box's centre (robot frame, \
              newtons) from T0 to T1 seconds of simulated time. Repeatable, at most 8; \
              every law of a comparison gets the same pushes.",
        config: &["push", "push.t0", "push.t1", "push.force"],
        surfaces: surface::TRANSFER | surface::TELEOP | surface::COMPARE | surface::PYTHON,
    },
];

/// The option of `name`.
pub fn find(name: &str) -> Option<&'static RunOption> {
    RUN_OPTIONS.iter().find(|o| o.name == name)
}

/// The option that sets a [`TransferConfig`] field (a dotted path, as
/// [`SimError::InvalidParameter`] names it), if one does.
pub fn for_config_field(path: &str) -> Option<&'static RunOption> {
    RUN_OPTIONS.iter().find(|o| o.config.contains(&path))
}

/// One option's value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OptionValue {
    /// A flag.
    Flag(bool),
    /// A number (a seed too, when it is exact).
    Number(f64),
    /// A law's name.
    Text(String),
    /// A point.
    Point([f64; 3]),
    /// Pushes, each `[t0, t1, fx, fy, fz]`.
    Pushes(Vec<[f64; 5]>),
}

impl OptionValue {
    /// The value as a command-line argument (numbers as shortest
    /// round-trip decimals, so the command gives back the same bits).
    pub fn arg(&self) -> String {
        match self {
            OptionValue::Flag(b) => b.to_string(),
            OptionValue::Number(v) => format!("{v}"),
            OptionValue::Text(s) => s.clone(),
            OptionValue::Point([x, y, z]) => format!("{x},{y},{z}"),
            OptionValue::Pushes(list) => list
                .iter()
                .map(|p| p.map(|v| v.to_string()).join(","))
                .collect::<Vec<_>>()
                .join(" "),
        }
    }
}

/// One run's options: `None` keeps the configuration's value.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunOptions {
    /// `slave`.
    pub slave: Option<SlaveMode>,
    /// `engine`.
    pub engine: Option<EngineKind>,
    /// `goal`, metres.
    pub goal: Option<[f64; 3]>,
    /// `ideal`.
    pub ideal: bool,
    /// `calibration_error`, metres.
    pub calibration_error: Option<f64>,
    /// `sensor_noise`, N m.
    pub sensor_noise: Option<f64>,
    /// `sensor_bias`, N m.
    pub sensor_bias: Option<f64>,
    /// `model_error`, relative: the shorthand, applied before the parts.
    pub model_error: Option<f64>,
    /// `mass_error`, relative.
    pub mass_error: Option<f64>,
    /// `com_error`, relative.
    pub com_error: Option<f64>,
    /// `length_error`, relative.
    pub length_error: Option<f64>,
    /// `sensor_latency`, seconds.
    pub sensor_latency: Option<f64>,
    /// `sensor_drift`, N m/sqrt(s).
    pub sensor_drift: Option<f64>,
    /// `control_jitter`, seconds.
    pub control_jitter: Option<f64>,
    /// `physics_hz`.
    pub physics_hz: Option<f64>,
    /// `joint_friction`, relative to the defaults.
    pub joint_friction: Option<f64>,
    /// `box_mass`, kg.
    pub box_mass: Option<f64>,
    /// `seed`.
    pub seed: Option<u64>,
    /// `duration`, seconds.
    pub duration: Option<f64>,
    /// `plan_margin`, degrees.
    pub plan_margin: Option<f64>,
    /// `push`: each `[t0, t1, fx, fy, fz]`, added to the configuration's
    /// (none by default).
    pub push: Vec<[f64; 5]>,
}

/// The value named `s` in `table`, or a sentence naming the option and
/// listing the names.
fn by_name<T: Copy>(option: &str, s: &str, table: &[(&str, T)]) -> Result<T, String> {
    table
        .iter()
        .find(|(n, _)| *n == s)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let names: Vec<_> = table.iter().map(|(n, _)| *n).collect();
            format!("{option} must be one of {}, got {s:?}", names.join(", "))
        })
}

impl RunOptions {
    /// Sets the option `name` to `value`, checked against its kind (a
    /// number's domain is checked by [`RunOptions::to_config`], as the
    /// configuration checks it).
    ///
    /// # Errors
    /// A sentence saying what is wrong: an unknown name, or a value of
    /// another kind.
    pub fn set(&mut self, name: &str, value: &OptionValue) -> Result<(), String> {
        let option = find(name).ok_or_else(|| format!("unknown option {name:?}"))?;
        let number = || match value {
            OptionValue::Number(v) => Ok(*v),
            v => Err(format!("{name} must be a number, got {}", v.arg())),
        };
        match (option.name, value) {
            ("slave", OptionValue::Text(s)) => self.slave = Some(by_name("slave", s, &SLAVE_LAWS)?),
            ("slave", v) => return Err(format!("slave must be a law's name, got {}", v.arg())),
            ("engine", OptionValue::Text(s)) => self.engine = Some(by_name("engine", s, &ENGINES)?),
            ("engine", v) => {
                return Err(format!("engine must be an engine's name, got {}", v.arg()));
            }
            ("goal", OptionValue::Point(p)) => self.goal = Some(*p),
            ("goal", v) => return Err(format!("goal must be [x, y, z], got {}", v.arg())),
            ("ideal", OptionValue::Flag(b)) => self.ideal = *b,
            ("ideal", v) => return Err(format!("ideal must be true or false, got {}", v.arg())),
            ("seed", OptionValue::Number(v)) => {
                if !(v.fract() == 0.0 && *v >= 0.0 && *v < 18_446_744_073_709_551_616.0) {
                    return Err(format!("seed must be an integer in [0, 2^64), got {v}"));
                }
                self.seed = Some(*v as u64);
            }
            ("seed", v) => return Err(format!("seed must be an integer, got {}", v.arg())),
            ("calibration_error", _) => self.calibration_error = Some(number()?),
            ("sensor_noise", _) => self.sensor_noise = Some(number()?),
            ("sensor_bias", _) => self.sensor_bias = Some(number()?),
            ("model_error", _) => self.model_error = Some(number()?),
            ("mass_error", _) => self.mass_error = Some(number()?),
            ("com_error", _) => self.com_error = Some(number()?),
            ("length_error", _) => self.length_error = Some(number()?),
            ("sensor_latency", _) => self.sensor_latency = Some(number()?),
            ("sensor_drift", _) => self.sensor_drift = Some(number()?),
            ("control_jitter", _) => self.control_jitter = Some(number()?),
            ("physics_hz", _) => self.physics_hz = Some(number()?),
            ("joint_friction", _) => self.joint_friction = Some(number()?),
            ("box_mass", _) => self.box_mass = Some(number()?),
            ("duration", _) => self.duration = Some(number()?),
            ("plan_margin", _) => self.plan_margin = Some(number()?),
            ("push", OptionValue::Pushes(list)) => self.push.extend_from_slice(list),
            ("push", v) => {
                return Err(format!(
                    "push must be a list of [t0, t1, fx, fy, fz], got {}",
                    v.arg()
                ));
            }
            (other, _) => return Err(format!("option {other} has no setter")),
        }
        Ok(())
    }

    /// The options of a map of name to value (a campaign run's parameters).
    ///
    /// # Errors
    /// As [`RunOptions::set`], with the option's name.
    pub fn from_values(values: &BTreeMap<String, OptionValue>) -> Result<RunOptions, String> {
        let mut o = RunOptions::default();
        for (name, v) in values {
            o.set(name, v)?;
        }
        Ok(o)
    }

    /// The [`TransferConfig`]: the default, made ideal when asked, then
    /// every option given (`model_error` before `mass_error`, `com_error`
    /// and `length_error`, so a part given with the shorthand wins).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a plan margin that is not finite,
    /// negative or 45 degrees or more (named `plan_margin`, in degrees), or
    /// more than [`crate::MAX_PUSHES`] pushes (named `push`), or a
    /// `mass_error`, `com_error` or `length_error` that is not finite,
    /// negative or 0.5 or more (named by the option); the other values are
    /// checked by [`TransferConfig::validate`] when the run is built.
    pub fn to_config(&self) -> Result<TransferConfig, SimError> {
        let mut cfg = TransferConfig::default();
        if self.ideal {
            cfg.make_ideal();
        }
        if let Some(m) = self.slave {
            cfg.slave.mode = m;
        }
        if let Some(e) = self.engine {
            cfg.engine = e;
        }
        if let Some(g) = self.goal {
            cfg.goal = g;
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
        // The shorthand first, then each part given: a part wins.
        if let Some(v) = self.model_error {
            cfg.model_error = ModelError {
                mass: v,
                com: v,
                length: v,
            };
        }
        if let Some(v) = self.mass_error {
            cfg.model_error.mass = model_part("mass_error", v)?;
        }
        if let Some(v) = self.com_error {
            cfg.model_error.com = model_part("com_error", v)?;
        }
        if let Some(v) = self.length_error {
            cfg.model_error.length = model_part("length_error", v)?;
        }
        if let Some(v) = self.sensor_latency {
            cfg.sensors.latency = v;
        }
        if let Some(v) = self.sensor_drift {
            cfg.sensors.torque_drift = v;
        }
        if let Some(v) = self.control_jitter {
            cfg.rates.jitter = v;
        }
        if let Some(hz) = self.physics_hz {
            // A non-positive rate becomes a non-finite step, which
            // `validate` refuses by the option's name.
            cfg.physics.dt = if hz > 0.0 { 1.0 / hz } else { f64::NAN };
            // A rate the task rates do not divide is named here by the
            // value typed: `validate` would name the task rate it fails
            // for (120 Hz), which the user never typed.
            let r = cfg.rates;
            if hz > 0.0
                && [r.sensing, r.master, r.slave]
                    .iter()
                    .any(|&task| steps_per_tick("rates", cfg.physics.dt, task).is_err())
            {
                return Err(SimError::InvalidParameter {
                    name: "physics.rate",
                    value: hz,
                    reason: "must be a whole multiple of the sensing rate (120 Hz) and of the \
                             control rates (20 Hz), e.g. 480, 960 or 1920",
                });
            }
        }
        if let Some(v) = self.joint_friction {
            // The defaults scaled (not the configuration's, which --ideal
            // zeroes): --ideal --joint-friction 1 is the ideal robot with
            // its joints' friction.
            cfg.servo.coulomb_friction = DEFAULT_COULOMB_FRICTION.map(|f| f * v);
            cfg.servo.viscous_friction = DEFAULT_VISCOUS_FRICTION.map(|f| f * v);
        }
        if let Some(v) = self.box_mass {
            cfg.box_mass = v;
        }
        if let Some(v) = self.seed {
            cfg.seed = v;
        }
        if let Some(v) = self.duration {
            cfg.duration = v;
        }
        if let Some(deg) = self.plan_margin {
            cfg.plan_margin = plan_margin(deg)?;
        }
        for &[t0, t1, fx, fy, fz] in &self.push {
            cfg.push.add(Push {
                t0,
                t1,
                force: [fx, fy, fz],
            })?;
        }
        Ok(cfg)
    }
}

/// A part of the model error, checked by its option's name (the
/// configuration's check would name the shorthand, which declares the same
/// field first).
fn model_part(name: &'static str, v: f64) -> Result<f64, SimError> {
    if v.is_finite() && (0.0..0.5).contains(&v) {
        Ok(v)
    } else {
        Err(SimError::InvalidParameter {
            name,
            value: v,
            reason: "must be finite, not negative and below 0.5 (a relative error)",
        })
    }
}

/// The plan margin in degrees as the configuration's radians.
fn plan_margin(deg: f64) -> Result<f64, SimError> {
    let max = MAX_PLAN_MARGIN.to_degrees();
    if deg.is_finite() && deg >= 0.0 && deg < max {
        Ok(deg.to_radians())
    } else {
        Err(SimError::InvalidParameter {
            name: "plan_margin",
            value: deg,
            reason: "must be finite, not negative and below 45 degrees (half the narrowest \
                     Table 1 range)",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_option_sets_what_it_says_and_names_its_fields() {
        let mut names: Vec<_> = RUN_OPTIONS.iter().map(|o| o.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), RUN_OPTIONS.len());
        // Each option changes the configuration from the default, and only
        // in the fields it declares (compared through their JSON).
        let base = serde_json::to_value(TransferConfig::default()).unwrap();
        for o in &RUN_OPTIONS {
            let v = match o.kind {
                OptionKind::Law => OptionValue::Text("open-loop".into()),
                OptionKind::Engine => OptionValue::Text("mujoco".into()),
                OptionKind::Point => OptionValue::Point([0.05, 0.55, -1.2]),
                OptionKind::Flag => OptionValue::Flag(true),
                OptionKind::Push => OptionValue::Pushes(vec![[1.0, 1.5, 0.0, 0.0, -100.0]]),
                // The physics rate must be a multiple of the task rates
                // (to_config refuses another, naming the value typed).
                OptionKind::Number { .. } if o.name == "physics_hz" => OptionValue::Number(960.0),
                // 0.3: a value no default has, inside every relative
                // error's domain.
                OptionKind::Number { .. } => OptionValue::Number(0.3),
                OptionKind::Seed => OptionValue::Number(7.0),
            };
            let mut opts = RunOptions::default();
            opts.set(o.name, &v).unwrap();
            let cfg = serde_json::to_value(opts.to_config().unwrap()).unwrap();
            assert_ne!(cfg, base, "{} changed nothing", o.name);
            for path in o.config {
                // A field is named by the first option that sets it (the
                // model error's parts share theirs with the shorthand).
                let first = for_config_field(path).unwrap();
                assert!(first.config.contains(path));
                if !path.starts_with("model_error.") {
                    assert_eq!(first.name, o.name);
                }
            }
        }
        assert!(
            RunOptions::default()
                .set("nosuch", &OptionValue::Flag(true))
                .is_err()
        );
        assert!(
            RunOptions::default()
                .set("goal", &OptionValue::Number(1.0))
                .is_err()
        );
        assert!(
            RunOptions::default()
                .set("seed", &OptionValue::Number(-1.0))
                .is_err()
        );
        assert!(
            RunOptions::default()
                .set("slave", &OptionValue::Text("nosuch".into()))
                .is_err()
        );
    }

    #[test]
    fn pushes_repeat_and_a_ninth_is_refused_by_name() {
        let mut o = RunOptions::default();
        let one = OptionValue::Pushes(vec![[1.0, 1.025, 0.0, 0.0, -300.0]]);
        o.set("push", &one).unwrap();
        o.set("push", &one).unwrap();
        let cfg = o.to_config().unwrap();
        assert_eq!(cfg.push.as_slice().len(), 2);
        assert_eq!(cfg.push.force_at(1.01), [0.0, 0.0, -600.0]);
        assert!(
            o.set("push", &OptionValue::Point([0.0, 1.0, 2.0]))
                .unwrap_err()
                .contains("push")
        );
        let nine = OptionValue::Pushes(vec![[0.0, 1.0, 0.0, 0.0, 1.0]; 7]);
        o.set("push", &nine).unwrap();
        match o.to_config() {
            Err(SimError::InvalidParameter { name, .. }) => assert_eq!(name, "push"),
            r => panic!("{r:?}"),
        }
        // A bad push is refused when the run is built, by its field.
        let bad = RunOptions {
            push: vec![[2.0, 1.0, 0.0, 0.0, 0.0]],
            ..RunOptions::default()
        };
        match bad.to_config().unwrap().validate() {
            Err(SimError::InvalidParameter { name, .. }) => {
                assert_eq!(name, "push.t1");
                assert_eq!(for_config_field(name).unwrap().name, "push");
            }
            r => panic!("{r:?}"),
        }
    }

    #[test]
    fn the_model_error_shorthand_comes_first_and_its_parts_win() {
        let mut o = RunOptions::default();
        o.set("mass_error", &OptionValue::Number(0.1)).unwrap();
        o.set("model_error", &OptionValue::Number(0.02)).unwrap();
        let c = o.to_config().unwrap();
        assert_eq!(
            c.model_error,
            ModelError {
                mass: 0.1,
                com: 0.02,
                length: 0.02
            }
        );
        // A part alone keeps the other parts' defaults.
        let o = RunOptions {
            mass_error: Some(0.1),
            ..RunOptions::default()
        };
        let d = ModelError::default();
        assert_eq!(
            o.to_config().unwrap().model_error,
            ModelError { mass: 0.1, ..d }
        );
        // A bad part is refused by its own name, a bad shorthand by the
        // configuration's check (named model_error, its first owner).
        let bad = RunOptions {
            com_error: Some(0.7),
            ..RunOptions::default()
        };
        match bad.to_config() {
            Err(SimError::InvalidParameter { name, .. }) => assert_eq!(name, "com_error"),
            r => panic!("{r:?}"),
        }
        assert_eq!(
            for_config_field("model_error.mass").unwrap().name,
            "model_error"
        );
        // Every new imperfection is off with `ideal`.
        let c = RunOptions {
            ideal: true,
            ..RunOptions::default()
        }
        .to_config()
        .unwrap();
        assert_eq!(c.sensors.latency, 0.0);
        assert_eq!(c.sensors.torque_drift, 0.0);
        assert_eq!(c.rates.jitter, 0.0);
        assert_eq!(c.servo.actuator_lag, [0.0; 7]);
        assert_eq!(c.servo.coulomb_friction, [0.0; 7]);
        assert_eq!(c.servo.viscous_friction, [0.0; 7]);
    }

    #[test]
    fn the_plan_margin_is_refused_in_degrees_by_its_name() {
        let o = RunOptions {
            plan_margin: Some(45.0),
            ..RunOptions::default()
        };
        match o.to_config() {
            Err(SimError::InvalidParameter { name, value, .. }) => {
                assert_eq!((name, value), ("plan_margin", 45.0));
            }
            r => panic!("{r:?}"),
        }
    }
}
