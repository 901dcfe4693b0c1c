//! The simulator from Python: `simulate_transfer`, `TransferResult`, the
//! keyword arguments it shares with `Transfer` ([`transfer_config`]),
//! `goal_map` (the accepted box goals) and `cli_main` (the `melarm`
//! console script's entry point).
//!
//! `simulate_transfer` is a `Transfer` stepped to the end: both build their
//! `TransferResult` through [`result_from`].

use melarm_sim::options::{OptionKind, surface};
use melarm_sim::{
    OptionValue, RUN_OPTIONS, RunOptions, TransferConfig, TransferLog, TransferSummary,
};
use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::slave_law::SlaveArg;
use crate::transfer::PyTransfer;

/// Runs the ``melarm`` command line (the same Rust entry point as the
/// ``melarm`` binary) on ``args`` and returns its exit code.
///
/// ``args`` are the command and its options, without the program name,
/// as ``sys.argv[1:]`` and as ``python -m melarm`` takes them, e.g.
/// ``["transfer", "--quiet"]`` or ``["--version"]``. Output goes straight
/// to the process's stdout and stderr (not through ``sys.stdout``). The
/// GIL is released while it runs.
///
/// Exit codes: 0 success; 1 a transfer that ran and failed; 2 input refused
/// (unreachable goal, invalid value, bad usage); 3 other errors (I/O); 130
/// a campaign stopped by Ctrl-C (with ``own_signals=True``).
///
/// With ``own_signals=False`` (the default) the process's Ctrl-C stays
/// Python's: no signal handler is installed, and a campaign runs to its end
/// before a ``KeyboardInterrupt`` is raised. The ``melarm`` console script
/// passes ``True``: a campaign then handles Ctrl-C as the binary does (the
/// runs under way finish, and it says how to resume).
#[pyfunction]
#[pyo3(signature = (args, own_signals = false))]
pub(crate) fn cli_main(py: Python<'_>, args: Vec<String>, own_signals: bool) -> i32 {
    // clap names the program after the first item: "melarm", as the
    // binary's, however the Python side was started.
    let args = std::iter::once("melarm".to_string()).chain(args);
    py.detach(|| {
        if own_signals {
            melarm_cli::cli_main(args)
        } else {
            melarm_cli::cli_main_embedded(args)
        }
    })
}

/// The result of ``simulate_transfer`` or ``Transfer.result()``: one
/// transfer's summary and log.
///
/// Attributes:
///     summary: a dict with the keys of the ``summary.json`` that
///         ``melarm transfer`` writes (``success``, ``phase_reached``,
///         ``failure_reason``, ``box_goal_error_m``, ``box_tilt_max_deg``,
///         ``internal_force_peak_n``, ``internal_force_rms_n`` and its
///         parts ``squeeze_rms_n``, ``load_share_error_rms_n``,
///         ``shear_horizontal_rms_n``, ``internal_moment_rms_nm``,
///         ``sim_time_s``, ``wall_time_s``, ``real_time_factor``, ``seed``,
///         ``engine`` (the physics engine, ``"rapier"``), the parameters,
///         and ``config``: every parameter used).
///     log: a dict of column name to 1-D float64 array, one entry per
///         column of ``log.csv`` in the same order (``t``, ``phase``,
///         ``q_right_1..7``, ``q_left_1..7``, ``tau_left_1..7``,
///         ``force_est_x/y/z``, ``correction_x/y/z``, ``box_x/y/z``,
///         ``box_roll/pitch/yaw``, ``internal_x/y/z``, ``squeeze``,
///         ``shear_vertical``, ``shear_horizontal``, ``twist``,
///         ``internal_moment_x/y/z``, ``tau_right_1..7``,
///         ``target_x/y/z``, ``hold``), one row per sensing tick.
///     success: ``summary["success"]``.
#[pyclass(frozen, module = "melarm", name = "TransferResult")]
pub(crate) struct PyTransferResult {
    /// The summary, as ``summary.json``.
    #[pyo3(get)]
    summary: Py<PyDict>,
    /// Column name -> (rows,) float64 array, as ``log.csv``.
    #[pyo3(get)]
    log: Py<PyDict>,
    success: bool,
    phase_reached: &'static str,
    box_goal_error_m: f64,
    rows: usize,
}

#[pymethods]
impl PyTransferResult {
    /// Whether the box reached the goal within tolerance, level, without a
    /// failure (``summary["success"]``).
    #[getter]
    fn success(&self) -> bool {
        self.success
    }

    fn __repr__(&self) -> String {
        format!(
            "TransferResult(success={}, phase_reached={:?}, box_goal_error_m={:.6}, rows={})",
            if self.success { "True" } else { "False" },
            self.phase_reached,
            self.box_goal_error_m,
            self.rows
        )
    }
}

fn goal_arg(goal: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let v: Vec<f64> = goal.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "goal must be three numbers (x, y, z) in metres, got {}",
            goal.repr()
                .map_or_else(|_| "?".to_string(), |r| r.to_string())
        ))
    })?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
        PyValueError::new_err(format!(
            "goal must be three numbers (x, y, z) in metres, got {}",
            v.len()
        ))
    })
}

fn seed_arg(seed: i128) -> PyResult<u64> {
    u64::try_from(seed).map_err(|_| {
        PyValueError::new_err(format!("seed must be an int in [0, 2**64), got {seed}"))
    })
}

/// The keyword options of `simulate_transfer` and `Transfer` besides
/// `goal` and `slave` (which take Python objects of their own): the run
/// options offered to Python, by name.
fn keyword_options() -> impl Iterator<Item = &'static melarm_sim::RunOption> {
    RUN_OPTIONS
        .iter()
        .filter(|o| o.on(surface::PYTHON) && !matches!(o.name, "goal" | "slave"))
}

/// The `TransferConfig` of `simulate_transfer`'s (and `Transfer`'s)
/// arguments, the slave mode aside: the defaults, changed where the
/// arguments say (a `None` keeps the default).
///
/// # Errors
/// `TypeError` for an unknown keyword, `ValueError` for a value of the
/// wrong kind or a goal that is not three numbers; the options' own checks
/// (the plan margin's bound) as `InvalidParameterError`.
pub(crate) fn transfer_config(
    py: Python<'_>,
    goal: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<TransferConfig> {
    let mut o = RunOptions::default();
    if let Some(g) = goal {
        o.goal = Some(goal_arg(g)?);
    }
    for (key, value) in options.into_iter().flat_map(|d| d.iter()) {
        let name: String = key.extract()?;
        let Some(option) = keyword_options().find(|k| k.name == name) else {
            let known: Vec<_> = keyword_options().map(|k| k.name).collect();
            return Err(PyTypeError::new_err(format!(
                "unexpected keyword argument {name:?} (the options are goal, slave, {})",
                known.join(", ")
            )));
        };
        if value.is_none() {
            continue;
        }
        let wrong = |what: &str| {
            PyValueError::new_err(format!(
                "{name} must be {what}, got {}",
                value
                    .repr()
                    .map_or_else(|_| "?".to_string(), |r| r.to_string())
            ))
        };
        let v = match option.kind {
            OptionKind::Flag => OptionValue::Flag(value.extract().map_err(|_| wrong("a bool"))?),
            OptionKind::Engine => OptionValue::Text(
                value
                    .extract()
                    .map_err(|_| wrong("an engine's name (\"rapier\" or \"mujoco\")"))?,
            ),
            OptionKind::Seed => {
                o.seed = Some(seed_arg(value.extract().map_err(|_| wrong("an int"))?)?);
                continue;
            }
            OptionKind::Push => OptionValue::Pushes(
                value
                    .extract::<Vec<[f64; 5]>>()
                    .map_err(|_| wrong("a list of (t0, t1, fx, fy, fz)"))?,
            ),
            _ => OptionValue::Number(value.extract().map_err(|_| wrong("a number"))?),
        };
        o.set(option.name, &v).map_err(PyValueError::new_err)?;
    }
    o.to_config()
        .map_err(|e| crate::errors::sim_to_pyerr(py, e, o.goal.unwrap_or([f64::NAN; 3])))
}

/// The run options, declared once in the simulator: a list of dicts with
/// ``name``, ``flag``, ``kind`` (``"law"``, ``"engine"``, ``"point"``, ``"flag"``,
/// ``"number"``, ``"positive"``, ``"seed"``, ``"push"``), ``default`` (as
/// documentation), ``unit``, ``doc`` and ``surfaces`` (a list of
/// ``"transfer"``, ``"teleop"``, ``"compare"``, ``"campaign"``,
/// ``"python"``): the keyword arguments of ``simulate_transfer`` and
/// ``Transfer``, the campaign parameters and the command-line flags.
#[pyfunction]
pub(crate) fn run_options(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for o in &RUN_OPTIONS {
        let d = PyDict::new(py);
        d.set_item("name", o.name)?;
        d.set_item("flag", o.flag())?;
        let kind = match o.kind {
            OptionKind::Law => "law",
            OptionKind::Engine => "engine",
            OptionKind::Point => "point",
            OptionKind::Flag => "flag",
            OptionKind::Number { positive: false } => "number",
            OptionKind::Number { positive: true } => "positive",
            OptionKind::Seed => "seed",
            OptionKind::Push => "push",
        };
        d.set_item("kind", kind)?;
        d.set_item("default", o.default)?;
        d.set_item("unit", o.unit)?;
        d.set_item("doc", o.doc)?;
        let surfaces: Vec<&str> = [
            (surface::TRANSFER, "transfer"),
            (surface::TELEOP, "teleop"),
            (surface::COMPARE, "compare"),
            (surface::CAMPAIGN, "campaign"),
            (surface::PYTHON, "python"),
        ]
        .into_iter()
        .filter(|(bit, _)| o.on(*bit))
        .map(|(_, n)| n)
        .collect();
        d.set_item("surfaces", surfaces)?;
        out.append(d)?;
    }
    Ok(out)
}

/// The one place where a summary and a log become a `TransferResult`.
pub(crate) fn result_from(
    py: Python<'_>,
    summary: &TransferSummary,
    log: TransferLog,
) -> PyResult<PyTransferResult> {
    let json = serde_json::to_string(summary).map_err(|e| {
        crate::errors::SimulationError::new_err(format!("cannot serialise the summary: {e}"))
    })?;
    let dict = py
        .import("json")?
        .call_method1("loads", (json,))?
        .cast_into::<PyDict>()?;
    let columns = PyDict::new(py);
    let rows = log.rows();
    for (name, col) in log.names.into_iter().zip(log.columns) {
        columns.set_item(name, PyArray1::from_vec(py, col))?;
    }
    Ok(PyTransferResult {
        summary: dict.unbind(),
        log: columns.unbind(),
        success: summary.success,
        phase_reached: summary.phase_reached.name(),
        box_goal_error_m: summary.box_goal_error_m,
        rows,
    })
}

/// Simulates the cooperative box transfer of Section 4 and returns a
/// ``TransferResult`` (the same run as ``melarm transfer`` with the same
/// options, without writing files). It is ``Transfer(...)`` stepped to the
/// end, then ``.result()``.
///
/// Args:
///     goal: box-centre goal ``(x, y, z)`` in the robot frame, metres
///         (origin midway between the shoulders, x right, y forward, z up);
///         ``None``: the default layout's goal ``(0, 0.6, -1.25)``.
///     slave: the slave (left arm) law: ``"secant"`` (the paper's Eq 27),
///         ``"open-loop"`` (no correction), ``"admittance"``, or a Python
///         object with a ``step(observation)`` method that returns the
///         correction *step* for the tick (see ``Transfer``; recorded as
///         ``summary["slave"] == "user"``).
///     **options: the run options, the flags of ``melarm transfer`` in
///         snake case, each ``None`` (or left out) for its default:
///         ``ideal``, ``calibration_error`` (m), ``sensor_noise`` (N m),
///         ``sensor_bias`` (N m), ``model_error`` (the shorthand for
///         ``mass_error``, ``com_error`` and ``length_error``, which win),
///         ``sensor_latency`` (s), ``sensor_drift`` (N m/sqrt(s)),
///         ``control_jitter`` (s), ``physics_hz``,
///         ``box_mass`` (kg), ``seed``, ``duration`` (s) and
///         ``plan_margin`` (degrees). ``melarm.run_options()`` gives each
///         one's kind, unit, default and meaning, from the one declaration
///         the command line and the campaigns use too. The same inputs and
///         seed give the same summary (wall-clock fields aside) and log.
///
/// A transfer that runs and fails (box slipping, force or joint limit,
/// timeout, a non-finite correction from a Python law) is not an
/// exception: the result has ``success == False`` and
/// ``summary["failure_reason"]`` says why. The GIL is released while the
/// simulation runs (a Python slave law takes it back at each slave tick).
///
/// Raises:
///     GoalRefusedError: the goal cannot be reached along the path within
///         the joint limits, or lies below the table (refused before
///         simulating).
///     InvalidParameterError: a value out of its domain (negative or
///         non-finite mass, noise, error or duration, a non-finite goal).
///     ValueError: an unknown slave mode, a goal that is not three
///         numbers, an option of the wrong kind, a seed that is not an int
///         in ``[0, 2**64)``.
///     TypeError: a ``slave`` that is neither a mode name nor an object
///         with a callable ``step``; an unknown keyword argument.
///     SimulationError: anything else that stopped the simulation.
///     Exception: whatever a Python slave law's ``step`` raised, as itself
///         (a correction of the wrong shape is a ``ValueError``).
#[pyfunction]
#[pyo3(signature = (goal = None, slave = SlaveArg::SECANT, **options))]
pub(crate) fn simulate_transfer(
    py: Python<'_>,
    goal: Option<&Bound<'_, PyAny>>,
    slave: SlaveArg,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyTransferResult> {
    let cfg = transfer_config(py, goal, options)?;
    let run = PyTransfer::create(py, cfg, slave)?;
    run.run_to_end(py)?;
    run.result(py)
}

/// Maps which box goals a transfer accepts (``melarm goals``).
///
/// Every point of a grid of box-centre goals (robot frame R, metres) is
/// checked as ``simulate_transfer(goal=...)`` checks its goal before
/// simulating: both arms must follow the whole path (lift 5 cm, carry, set
/// down) within Table 1's joint limits, every 2 mm, without an elbow branch
/// jump. The GIL is released while it runs (about 0.1 s for the default
/// grid).
///
/// Args:
///     step: grid spacing on every axis, metres.
///     x_range: ``(low, high)`` along x; ``None``: ``(-0.4, 0.4)``.
///     y_range: along y; ``None``: ``(0.15, 1.0)``, the table's extent.
///     z_range: along z; ``None``: from the box's resting height on the
///         table (-1.25) to -0.90.
///
/// Returns:
///     A dict of 1-D arrays, one entry per goal (x fastest, then y, then
///     z): ``x``, ``y``, ``z`` (float64, metres), ``accepted`` (bool),
///     ``joint`` (int64: the binding joint 1-7 of a refused goal, 0 where
///     none is named or the goal is accepted), ``arm`` (str: ``"right"``,
///     ``"left"`` or ``""``) and ``reason`` (str: ``"accepted"``,
///     ``"joint_limit"``, ``"out_of_reach"``, ``"branch_jump"``,
///     ``"below_table"``, ``"start_unreachable"``, ``"kinematics"``).
///
/// Raises:
///     InvalidParameterError: a step that is not finite and positive, a
///         range that is not finite or has low > high, a grid of more than
///         200,000 goals.
#[pyfunction]
#[pyo3(
    signature = (step = 0.05, *, x_range = None, y_range = None, z_range = None),
    text_signature = "(step=0.05, *, x_range=None, y_range=None, z_range=None)"
)]
pub(crate) fn goal_map<'py>(
    py: Python<'py>,
    step: f64,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    z_range: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = melarm_cli::GoalMapConfig::default();
    let cfg = melarm_cli::GoalMapConfig {
        step,
        x: x_range.map_or(d.x, |(a, b)| [a, b]),
        y: y_range.map_or(d.y, |(a, b)| [a, b]),
        z: z_range.map(|(a, b)| [a, b]),
        ..d
    };
    let map = py
        .detach(|| melarm_cli::goal_map(&cfg))
        .map_err(|e| crate::errors::tool_to_pyerr(py, e, cfg.transfer.goal))?;
    let cells = &map.cells;
    let out = PyDict::new(py);
    for (k, name) in ["x", "y", "z"].into_iter().enumerate() {
        let v: Vec<f64> = cells.iter().map(|c| c.goal[k]).collect();
        out.set_item(name, PyArray1::from_vec(py, v))?;
    }
    let accepted: Vec<bool> = cells.iter().map(|c| c.verdict.is_accepted()).collect();
    out.set_item("accepted", PyArray1::from_vec(py, accepted))?;
    let joint: Vec<i64> = cells
        .iter()
        .map(|c| c.verdict.joint().map_or(0, i64::from))
        .collect();
    out.set_item("joint", PyArray1::from_vec(py, joint))?;
    let np = py.import("numpy")?;
    let arm: Vec<&str> = cells
        .iter()
        .map(|c| c.verdict.arm().unwrap_or(""))
        .collect();
    out.set_item("arm", np.call_method1("array", (arm, "U5"))?)?;
    let reason: Vec<&str> = cells.iter().map(|c| c.verdict.reason()).collect();
    out.set_item("reason", np.call_method1("array", (reason,))?)?;
    Ok(out)
}
