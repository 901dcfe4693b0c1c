//! The Python exception hierarchy and the one place where a
//! [`melarm_core::Error`] becomes a Python exception.
//!
//! ```text
//! Exception
//! └── MelarmError
//!     ├── UnreachableError        (also ValueError)
//!     ├── JointLimitError         (also ValueError)
//!     ├── SingularityError        (also ValueError)
//!     ├── NonFiniteError          (also ValueError)
//!     ├── NotARotationError       (also ValueError)
//!     ├── InvalidParameterError   (also ValueError)
//!     ├── GoalRefusedError        (also ValueError)
//!     ├── TeleopInputError        (also ValueError)
//!     ├── UrdfError               (also ValueError)
//!     │   └── NotSrsError
//!     ├── ChainUnsupportedError   (also NotImplementedError)
//!     └── SimulationError
//! ```
//!
//! Every subclass but two is also a `ValueError` because the caller's input
//! is at fault; `ChainUnsupportedError` is a `NotImplementedError` instead
//! (the function does not serve that arm yet), and `SimulationError` is
//! neither. `create_exception!` takes a single base, so the subclasses are
//! made with `type(name, (MelarmError, ValueError), ...)` once per
//! interpreter.
//!
//! [`urdf_to_pyerr`] is the one place where a [`melarm_urdf::UrdfError`]
//! becomes a Python exception: a file that cannot be read is the `OSError`
//! of its `errno` (`FileNotFoundError` for a missing file), anything else
//! a `UrdfError` (`NotSrsError` for an arm that is not S-R-S).
//! Each raised exception carries the Rust error's fields as attributes, plus
//! `index`: the flat (C-order) position of the failing item in a batch, or
//! `None` for a single item.
//!
//! [`sim_to_pyerr`] is the one place where a [`melarm_sim::SimError`]
//! becomes a Python exception: refused goals are `GoalRefusedError`, bad
//! parameters `InvalidParameterError`, a bad teleoperation target
//! `TeleopInputError`, anything else `SimulationError` (not a `ValueError`:
//! the inputs were accepted). A Python slave law that raised is the one
//! exception to that: [`step_to_pyerr`] re-raises the law's own exception.
//! A transfer that runs and fails is not an error at all
//! (`summary["success"]` is false).

use melarm_cli::ToolError;
use melarm_core::{Error, Short, Singularity};
use melarm_sim::SimError;
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyNotImplementedError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use std::path::Path;

use crate::slave_law::LawErrors;

create_exception!(
    melarm,
    MelarmError,
    PyException,
    "Base class of every error raised by melarm's computations.\n\n\
     Attribute ``index`` is the flat (C-order) position of the failing item in a\n\
     batch, or ``None`` for a single item."
);

create_exception!(
    melarm,
    SimulationError,
    MelarmError,
    "The simulation could not run or produce its result (not a refused input:\n\
     see ``GoalRefusedError`` and ``InvalidParameterError`` for those).\n\n\
     A transfer that runs and fails is not an exception: ``simulate_transfer``\n\
     returns it with ``summary[\"success\"] == False``.\n\n\
     Attributes: ``exit_code`` (that of the ``melarm`` command line, 3), ``cause``\n\
     (the underlying kinematics exception, or ``None``), ``index`` (``None``)."
);

/// The bases of an [`ExcType`].
#[derive(Clone, Copy)]
enum Bases {
    /// `(MelarmError, ValueError)`.
    Value,
    /// `(MelarmError, NotImplementedError)`.
    NotImplemented,
    /// `(UrdfError,)`.
    Urdf,
}

/// One lazily created exception subclass of `(MelarmError, ValueError)`
/// (or of the bases given).
pub(crate) struct ExcType {
    cell: PyOnceLock<Py<PyType>>,
    /// Class name.
    pub(crate) name: &'static str,
    doc: &'static str,
    bases: Bases,
}

impl ExcType {
    const fn new(name: &'static str, doc: &'static str) -> ExcType {
        ExcType::with_bases(name, doc, Bases::Value)
    }

    const fn with_bases(name: &'static str, doc: &'static str, bases: Bases) -> ExcType {
        ExcType {
            cell: PyOnceLock::new(),
            name,
            doc,
            bases,
        }
    }

    /// The class object, created on first use.
    pub(crate) fn get<'py>(&self, py: Python<'py>) -> PyResult<&Bound<'py, PyType>> {
        self.cell
            .get_or_try_init(py, || {
                let melarm = py.get_type::<MelarmError>().into_any();
                let bases = match self.bases {
                    Bases::Value => {
                        PyTuple::new(py, [melarm, py.get_type::<PyValueError>().into_any()])?
                    }
                    Bases::NotImplemented => PyTuple::new(
                        py,
                        [melarm, py.get_type::<PyNotImplementedError>().into_any()],
                    )?,
                    Bases::Urdf => PyTuple::new(py, [URDF.get(py)?.clone().into_any()])?,
                };
                let dict = PyDict::new(py);
                dict.set_item("__doc__", self.doc)?;
                dict.set_item("__module__", "melarm")?;
                let t = py
                    .import("builtins")?
                    .getattr("type")?
                    .call1((self.name, bases, dict))?;
                Ok(t.cast_into::<PyType>()?.unbind())
            })
            .map(|t| t.bind(py))
    }
}

pub(crate) static UNREACHABLE: ExcType = ExcType::new(
    "UnreachableError",
    "The wrist target lies outside the shell |l1 - l2| <= R <= l1 + l2.\n\n\
     Attributes: ``distance`` (shoulder to wrist target, m), ``min`` and ``max``\n\
     (the reachable range, m), ``index``.",
);
pub(crate) static JOINT_LIMIT: ExcType = ExcType::new(
    "JointLimitError",
    "A joint angle is outside the arm's limits.\n\n\
     Attributes: ``joint`` (1 to 7, as in the paper), ``value``, ``min``, ``max``\n\
     (radians), ``index``.",
);
pub(crate) static SINGULARITY: ExcType = ExcType::new(
    "SingularityError",
    "A singular posture with no answer.\n\n\
     Attribute ``kind``: ``\"wrist-at-shoulder\"`` (the wrist target is the shoulder\n\
     point) or ``\"rank-deficient-jacobian\"`` (the torques do not determine the\n\
     hand force); ``index``.",
);
pub(crate) static NON_FINITE: ExcType = ExcType::new(
    "NonFiniteError",
    "An input holds a NaN or an infinity.\n\n\
     Attributes: ``what`` (which input, e.g. ``\"q\"``), ``index``.",
);
pub(crate) static NOT_A_ROTATION: ExcType = ExcType::new(
    "NotARotationError",
    "A rotation argument is not a proper rotation matrix.\n\n\
     Attributes: ``orthogonality_error`` (largest entry of abs(R^T R - I)),\n\
     ``determinant``, ``tolerance``, ``index``.",
);
pub(crate) static INVALID_PARAMETER: ExcType = ExcType::new(
    "InvalidParameterError",
    "A parameter passed to ``Arm``, ``simulate_transfer`` or ``Transfer`` (including\n\
     ``Transfer.set_master_target``) is out of its domain.\n\n\
     Attributes: ``name`` (e.g. ``\"lengths[1]\"``, ``\"box_mass\"``, ``\"position\"``),\n\
     ``value``, ``reason``, ``index`` (always ``None``).",
);
pub(crate) static GOAL_REFUSED: ExcType = ExcType::new(
    "GoalRefusedError",
    "``simulate_transfer`` (or ``Transfer``) refused the goal before simulating: one arm cannot\n\
     follow the path to it keeping the planning margin inside Table 1's joint\n\
     limits (the slave through its believed geometry), its joint solution\n\
     would jump along the path, the slave's search could not find the box, or\n\
     the goal is below the table (the\n\
     ``melarm transfer`` command line exits with code 2 for the same goals).\n\n\
     Attributes: ``goal`` (x, y, z of the requested box centre, robot frame, m),\n\
     ``kind`` (``\"out-of-reach\"``: the goal is beyond an arm's reach, checked\n\
     first; ``\"unreachable\"``: a point of the path cannot be held within the\n\
     joint limits; ``\"path-discontinuous\"``, ``\"below-table\"``,\n\
     ``\"start-unreachable\"`` or ``\"search-out-of-stroke\"``: the calibration\n\
     error carries the slave's search past the box face), ``arm``\n\
     (``\"right\"``, ``\"left\"`` or ``None``),\n\
     ``point`` (the box-centre point where the arm fails: the goal itself for\n\
     ``\"out-of-reach\"``; or ``None``), ``cause`` (the kinematics exception, e.g.\n\
     a ``JointLimitError`` or an ``UnreachableError``, or ``None``; also chained\n\
     as ``__cause__``), ``joint`` (the joint, 1 to 7, whose limit refuses the\n\
     path, or whose solution jumps; else ``None``), ``jump_rad`` (for\n\
     ``\"path-discontinuous\"``, else ``None``), ``distance`` and ``reach``\n\
     (shoulder to wrist target and the arm's reach l1 + l2, m, when the cause\n\
     is out of reach, else ``None``), ``min_z`` (for ``\"below-table\"``, else\n\
     ``None``), ``exit_code`` (2), ``index`` (``None``).",
);

pub(crate) static TELEOP_INPUT: ExcType = ExcType::new(
    "TeleopInputError",
    "A streamed teleoperation target could not be read (bad JSON, an unknown key,\n\
     a non-finite or decreasing time, a position that is not three numbers).\n\n\
     Attributes: ``line`` (line number in the stream, from 1), ``message`` (what is\n\
     wrong with it), ``exit_code`` (2, as ``melarm teleop``), ``index`` (``None``).",
);

pub(crate) static URDF: ExcType = ExcType::new(
    "UrdfError",
    "``Arm.from_urdf`` could not make an arm of the URDF file: it is not a URDF\n\
     (malformed XML, a missing element), not one tree, the base or tip link is\n\
     missing, the chain between them is not seven revolute (or seven continuous)\n\
     joints with velocity limits, or the arm is not spherical-revolute-spherical\n\
     (``NotSrsError``). A file that cannot be read raises ``OSError``\n\
     (``FileNotFoundError``) instead.\n\n\
     Attributes: ``kind`` (``\"parse\"``, ``\"duplicate-name\"``, ``\"undeclared-link\"``,\n\
     ``\"two-parents\"``, ``\"roots\"``, ``\"missing-link\"``, ``\"several-leaves\"``,\n\
     ``\"no-chain\"``, ``\"joint-count\"``, ``\"unsupported-joint\"``,\n\
     ``\"mixed-limits\"``, ``\"velocity\"``, ``\"inertial\"``, ``\"not-srs\"`` or\n\
     ``\"model\"``: the arm's model refused a value, see ``cause``), ``path`` (the\n\
     file), ``joint`` (the URDF joint concerned, or ``None``), ``names`` (the\n\
     links or joints the message lists: the file's links for a missing link,\n\
     the leaves, the roots, the chain's moving joints; else empty), ``cause``\n\
     (the model's exception for ``\"model\"``, else ``None``), ``index`` (``None``).",
);
pub(crate) static NOT_SRS: ExcType = ExcType::with_bases(
    "NotSrsError",
    "The URDF's chain is not a spherical-revolute-spherical arm: two joints'\n\
     axes miss the form (the shoulder or wrist axes do not meet, consecutive\n\
     axes are not perpendicular, the elbow axis misses a link).\n\n\
     Attributes: ``joints`` (the two URDF joint names), ``what`` (what they\n\
     miss), ``value`` (by how much: a cosine, or metres), ``tolerance`` (a\n\
     fraction of the arm's reach), and those of ``UrdfError`` (``kind`` is\n\
     ``\"not-srs\"``).",
    Bases::Urdf,
);
pub(crate) static CHAIN_UNSUPPORTED: ExcType = ExcType::with_bases(
    "ChainUnsupportedError",
    "The function does not yet serve an arm loaded from a chain of joints\n\
     (``Arm.from_urdf`` when ``arm.is_chain``); it serves MELARM-form arms.\n\
     Also a ``NotImplementedError``.\n\n\
     Attributes: ``function`` (the function refused), ``index``.",
    Bases::NotImplemented,
);

/// Every subclass, for registration in the module.
pub(crate) static ALL: [&ExcType; 11] = [
    &UNREACHABLE,
    &JOINT_LIMIT,
    &SINGULARITY,
    &NON_FINITE,
    &NOT_A_ROTATION,
    &INVALID_PARAMETER,
    &GOAL_REFUSED,
    &TELEOP_INPUT,
    &URDF,
    &NOT_SRS,
    &CHAIN_UNSUPPORTED,
];

fn singularity_name(kind: Singularity) -> &'static str {
    match kind {
        Singularity::WristAtShoulder => "wrist-at-shoulder",
        Singularity::RankDeficientJacobian => "rank-deficient-jacobian",
        _ => "unknown",
    }
}

/// Where a failing item sits: `None` for a single call, else its flat index
/// and the batch's leading shape (to spell a multi-index in the message).
#[derive(Clone, Copy)]
pub(crate) struct At<'a> {
    pub(crate) index: Option<usize>,
    pub(crate) lead: &'a [usize],
}

impl At<'_> {
    pub(crate) const SINGLE: At<'static> = At {
        index: None,
        lead: &[],
    };

    fn prefix(&self) -> String {
        match self.index {
            None => String::new(),
            Some(i) if self.lead.len() <= 1 => format!("item {i} of the batch: "),
            Some(i) => {
                let mut rest = i;
                let mut idx = vec![0; self.lead.len()];
                for (k, &d) in self.lead.iter().enumerate().rev() {
                    idx[k] = rest % d.max(1);
                    rest /= d.max(1);
                }
                let s: Vec<String> = idx.iter().map(|v| v.to_string()).collect();
                format!("item {i} (index ({})) of the batch: ", s.join(", "))
            }
        }
    }
}

/// The one mapping from a core error to a Python exception.
pub(crate) fn to_pyerr(py: Python<'_>, e: Error, at: At<'_>) -> PyErr {
    match build(py, e, at) {
        Ok(err) | Err(err) => err,
    }
}

fn build(py: Python<'_>, e: Error, at: At<'_>) -> PyResult<PyErr> {
    let p = at.prefix();
    let (ty, msg, attrs): (&ExcType, String, Vec<(&str, Bound<'_, PyAny>)>) = match e {
        Error::Unreachable { distance, min, max } => (
            &UNREACHABLE,
            format!(
                "{p}the wrist target is {} m from the shoulder, \
                 but the arm reaches only from {} m to {} m",
                Short(distance),
                Short(min),
                Short(max)
            ),
            vec![
                ("distance", distance.into_pyobject(py)?.into_any()),
                ("min", min.into_pyobject(py)?.into_any()),
                ("max", max.into_pyobject(py)?.into_any()),
            ],
        ),
        Error::JointLimit {
            joint,
            value,
            min,
            max,
        } => (
            &JOINT_LIMIT,
            format!(
                "{p}joint {joint} (t{joint}) would be at {} rad ({} deg), \
                 outside its range [{}, {}] rad ([{}, {}] deg)",
                Short(value),
                Short(value.to_degrees()),
                Short(min),
                Short(max),
                Short(min.to_degrees()),
                Short(max.to_degrees())
            ),
            vec![
                ("joint", joint.into_pyobject(py)?.into_any()),
                ("value", value.into_pyobject(py)?.into_any()),
                ("min", min.into_pyobject(py)?.into_any()),
                ("max", max.into_pyobject(py)?.into_any()),
            ],
        ),
        Error::Singular { kind } => (
            &SINGULARITY,
            format!("{p}singular posture: {kind}"),
            vec![("kind", singularity_name(kind).into_pyobject(py)?.into_any())],
        ),
        Error::NonFinite { what } => (
            &NON_FINITE,
            format!("{p}{what} contains NaN or infinity"),
            vec![("what", what.into_pyobject(py)?.into_any())],
        ),
        Error::NotARotation {
            orthogonality_error,
            determinant,
            tolerance,
        } => (
            &NOT_A_ROTATION,
            format!(
                "{p}rotation is not a proper rotation matrix: \
                 max |R^T R - I| = {}, det R = {} (tolerance {})",
                Short(orthogonality_error),
                Short(determinant),
                Short(tolerance)
            ),
            vec![
                (
                    "orthogonality_error",
                    orthogonality_error.into_pyobject(py)?.into_any(),
                ),
                ("determinant", determinant.into_pyobject(py)?.into_any()),
                ("tolerance", tolerance.into_pyobject(py)?.into_any()),
            ],
        ),
        Error::InvalidParameter {
            name,
            value,
            reason,
        } => (
            &INVALID_PARAMETER,
            format!("{p}invalid parameter {name} = {}: {reason}", Short(value)),
            vec![
                ("name", name.into_pyobject(py)?.into_any()),
                ("value", value.into_pyobject(py)?.into_any()),
                ("reason", reason.into_pyobject(py)?.into_any()),
            ],
        ),
        Error::ChainUnsupported { function } => (
            &CHAIN_UNSUPPORTED,
            format!("{p}{e}"),
            vec![("function", function.into_pyobject(py)?.into_any())],
        ),
        // Shapes are checked before the core sees a batch, so this is a bug
        // in the bindings if it ever shows; still a ValueError, not a panic.
        Error::LengthMismatch { .. } => return Ok(PyValueError::new_err(format!("{p}{e}"))),
        _ => return Ok(MelarmError::new_err(format!("{p}{e}"))),
    };
    let exc = ty.get(py)?.call1((msg,))?;
    for (k, v) in attrs {
        exc.setattr(k, v)?;
    }
    exc.setattr("index", at.index)?;
    Ok(PyErr::from_value(exc))
}

/// The Python name of a [`melarm_sim::TransferConfig`] parameter: the run
/// option that sets it (`sensors.torque_noise` is `sensor_noise`), else the
/// configuration's own path.
fn python_parameter_name(name: &'static str) -> &'static str {
    if name.starts_with("goal.") {
        return name;
    }
    melarm_sim::options::for_config_field(name).map_or(name, |o| o.name)
}

/// The one mapping from a simulator error to a Python exception. `goal` is
/// the requested goal (some refusals do not carry all of it).
pub(crate) fn sim_to_pyerr(py: Python<'_>, e: SimError, goal: [f64; 3]) -> PyErr {
    tool_to_pyerr(py, ToolError::Sim(e), goal)
}

/// The one mapping from a tool's error (the simulator's included) to a
/// Python exception.
pub(crate) fn tool_to_pyerr(py: Python<'_>, e: ToolError, goal: [f64; 3]) -> PyErr {
    match build_tool(py, e, goal) {
        Ok(err) | Err(err) => err,
    }
}

/// As [`sim_to_pyerr`] for an error of a step of a run whose slave law may
/// be Python: a [`SimError::SlaveLaw`] whose law parked its exception in
/// `law` is that very exception (its type, message and traceback), as if
/// the law had been called directly.
pub(crate) fn step_to_pyerr(
    py: Python<'_>,
    e: SimError,
    goal: [f64; 3],
    law: Option<&LawErrors>,
) -> PyErr {
    if let SimError::SlaveLaw { .. } = e
        && let Some(original) = law.and_then(LawErrors::take)
    {
        return original;
    }
    sim_to_pyerr(py, e, goal)
}

/// A refusal's fields, all optional but the kind.
struct Refusal {
    kind: &'static str,
    arm: Option<&'static str>,
    point: Option<(f64, f64, f64)>,
    cause: Option<Error>,
    joint: Option<u8>,
    jump_rad: Option<f64>,
    min_z: Option<f64>,
    distance: Option<f64>,
    reach: Option<f64>,
}

impl Refusal {
    fn new(kind: &'static str) -> Refusal {
        Refusal {
            kind,
            arm: None,
            point: None,
            cause: None,
            joint: None,
            jump_rad: None,
            min_z: None,
            distance: None,
            reach: None,
        }
    }

    /// A refusal whose kinematics cause names a joint (a joint limit) or
    /// a distance and the reach (out of reach): those become attributes of
    /// the refusal itself.
    fn with_cause(self, cause: Error) -> Refusal {
        let (joint, distance, reach) = match cause {
            Error::JointLimit { joint, .. } => (Some(joint), None, None),
            Error::Unreachable { distance, max, .. } => (None, Some(distance), Some(max)),
            _ => (None, None, None),
        };
        Refusal {
            cause: Some(cause),
            joint: self.joint.or(joint),
            distance: self.distance.or(distance),
            reach: self.reach.or(reach),
            ..self
        }
    }
}

fn build_tool(py: Python<'_>, e: ToolError, goal: [f64; 3]) -> PyResult<PyErr> {
    let msg = e.to_string();
    let exit_code = e.exit_code();
    match e {
        ToolError::Sim(e) => build_sim(py, e, msg, exit_code, goal),
        ToolError::TeleopInput { line, message, .. } => {
            let exc = TELEOP_INPUT.get(py)?.call1((msg,))?;
            exc.setattr("line", line)?;
            exc.setattr("message", message)?;
            exc.setattr("exit_code", exit_code)?;
            exc.setattr("index", py.None())?;
            Ok(PyErr::from_value(exc))
        }
        // A malformed campaign spec: a bad parameter, named by its key.
        ToolError::CampaignSpec { key, reason } => {
            let exc = INVALID_PARAMETER.get(py)?.call1((msg,))?;
            exc.setattr("name", key)?;
            exc.setattr("value", py.None())?;
            exc.setattr("reason", reason)?;
            exc.setattr("index", py.None())?;
            exc.setattr("exit_code", exit_code)?;
            Ok(PyErr::from_value(exc))
        }
        // I/O, serialisation, an `ik` query (not reached from Python).
        _ => simulation_error(py, msg, exit_code, None),
    }
}

/// A simulator error as its exception: an invalid parameter, a refused
/// goal (with the point, arm and joint that refuse it), or a simulation
/// error.
fn build_sim(
    py: Python<'_>,
    e: SimError,
    msg: String,
    exit_code: i32,
    goal: [f64; 3],
) -> PyResult<PyErr> {
    let refusal = match e {
        SimError::InvalidParameter {
            name,
            value,
            reason,
        } => {
            let name = python_parameter_name(name);
            let exc = INVALID_PARAMETER.get(py)?.call1((format!(
                "invalid parameter {name} = {}: {reason}",
                Short(value)
            ),))?;
            exc.setattr("name", name)?;
            exc.setattr("value", value)?;
            exc.setattr("reason", reason)?;
            exc.setattr("index", py.None())?;
            exc.setattr("exit_code", exit_code)?;
            return Ok(PyErr::from_value(exc));
        }
        SimError::GoalUnreachable {
            arm,
            px,
            py: p_y,
            pz,
            cause,
            ..
        } => Refusal {
            arm: Some(arm),
            point: Some((px, p_y, pz)),
            ..Refusal::new("unreachable")
        }
        .with_cause(cause),
        SimError::GoalOutOfReach {
            x,
            y,
            z,
            arm,
            distance_m,
            reach_m,
            min_reach_m,
            ..
        } => Refusal {
            arm: Some(arm),
            point: Some((x, y, z)),
            ..Refusal::new("out-of-reach")
        }
        .with_cause(Error::Unreachable {
            distance: distance_m,
            min: min_reach_m,
            max: reach_m,
        }),
        SimError::PathDiscontinuous {
            arm,
            px,
            py: p_y,
            pz,
            joint,
            jump_rad,
            ..
        } => Refusal {
            arm: Some(arm),
            point: Some((px, p_y, pz)),
            joint: Some(joint),
            jump_rad: Some(jump_rad),
            ..Refusal::new("path-discontinuous")
        },
        SimError::GoalBelowTable { min_z, .. } => Refusal {
            min_z: Some(min_z),
            ..Refusal::new("below-table")
        },
        SimError::StartUnreachable { arm, cause } => Refusal {
            arm: Some(arm),
            ..Refusal::new("start-unreachable")
        }
        .with_cause(cause),
        SimError::SearchOutOfStroke { arm, .. } => Refusal {
            arm: Some(arm),
            ..Refusal::new("search-out-of-stroke")
        },
        SimError::Core(cause) => {
            return simulation_error(py, msg, exit_code, Some(cause));
        }
        // The engine's package (or the engine) is missing: what an import
        // of it raises, its message naming the extra to install.
        SimError::EngineUnavailable { .. } => {
            return Ok(pyo3::exceptions::PyImportError::new_err(msg));
        }
        // A slave law's failure whose original exception is not at hand
        // (see `step_to_pyerr`).
        _ => return simulation_error(py, msg, exit_code, None),
    };
    let exc = GOAL_REFUSED.get(py)?.call1((msg,))?;
    exc.setattr("goal", (goal[0], goal[1], goal[2]))?;
    exc.setattr("kind", refusal.kind)?;
    exc.setattr("arm", refusal.arm)?;
    exc.setattr("point", refusal.point)?;
    exc.setattr("joint", refusal.joint)?;
    exc.setattr("jump_rad", refusal.jump_rad)?;
    exc.setattr("min_z", refusal.min_z)?;
    exc.setattr("distance", refusal.distance)?;
    exc.setattr("reach", refusal.reach)?;
    exc.setattr("exit_code", exit_code)?;
    exc.setattr("index", py.None())?;
    let err = PyErr::from_value(exc);
    set_cause(py, &err, refusal.cause)?;
    Ok(err)
}

fn simulation_error(
    py: Python<'_>,
    msg: String,
    exit_code: i32,
    cause: Option<Error>,
) -> PyResult<PyErr> {
    let err = SimulationError::new_err(msg);
    let exc = err.value(py);
    exc.setattr("exit_code", exit_code)?;
    exc.setattr("index", py.None())?;
    set_cause(py, &err, cause)?;
    Ok(err)
}

/// Sets `cause` (the kinematics exception, or `None`) and `__cause__`.
fn set_cause(py: Python<'_>, err: &PyErr, cause: Option<Error>) -> PyResult<()> {
    let exc = err.value(py);
    match cause {
        Some(c) => {
            let c = to_pyerr(py, c, At::SINGLE);
            exc.setattr("cause", c.value(py))?;
            err.set_cause(py, Some(c));
        }
        None => exc.setattr("cause", py.None())?,
    }
    Ok(())
}

/// The one mapping from a URDF loader's error to a Python exception;
/// `path` is the file that was loaded.
pub(crate) fn urdf_to_pyerr(py: Python<'_>, e: melarm_urdf::UrdfError, path: &Path) -> PyErr {
    match build_urdf(py, e, path) {
        Ok(err) | Err(err) => err,
    }
}

fn build_urdf(py: Python<'_>, e: melarm_urdf::UrdfError, path: &Path) -> PyResult<PyErr> {
    use melarm_urdf::UrdfError as U;
    let msg = e.to_string();
    let none = || -> Vec<String> { Vec::new() };
    let (kind, joint, names, cause): (&str, Option<String>, Vec<String>, Option<Error>) = match e {
        U::Read { source, .. } => {
            // OSError(errno, strerror, filename) is the errno's subclass
            // (FileNotFoundError, PermissionError, IsADirectoryError, ...).
            return Ok(match source.raw_os_error() {
                Some(errno) => {
                    let text = source.to_string();
                    let reason = text
                        .rsplit_once(" (os error")
                        .map_or(text.as_str(), |(r, _)| r);
                    PyOSError::new_err((
                        errno,
                        format!("cannot read URDF file: {reason}"),
                        path.as_os_str().to_owned(),
                    ))
                }
                None => PyOSError::new_err(msg),
            });
        }
        U::NotSrs {
            joints,
            what,
            value,
            tolerance,
        } => {
            let exc = NOT_SRS.get(py)?.call1((msg,))?;
            exc.setattr("joints", (joints[0].clone(), joints[1].clone()))?;
            exc.setattr("what", what)?;
            exc.setattr("value", value)?;
            exc.setattr("tolerance", tolerance)?;
            exc.setattr("kind", "not-srs")?;
            exc.setattr("path", path.as_os_str())?;
            exc.setattr("joint", py.None())?;
            exc.setattr("names", PyTuple::new(py, joints)?)?;
            exc.setattr("cause", py.None())?;
            exc.setattr("index", py.None())?;
            return Ok(PyErr::from_value(exc));
        }
        U::Parse { .. } => ("parse", None, none(), None),
        U::DuplicateName { name, .. } => ("duplicate-name", None, vec![name], None),
        U::UndeclaredLink { joint, link } => ("undeclared-link", Some(joint), vec![link], None),
        U::TwoParents { link, joints } => (
            "two-parents",
            None,
            [vec![link], joints.to_vec()].concat(),
            None,
        ),
        U::Roots { roots } => ("roots", None, roots, None),
        U::MissingLink { links, .. } => ("missing-link", None, links, None),
        U::SeveralLeaves { leaves, .. } => ("several-leaves", None, leaves, None),
        U::NoChain { base, tip } => ("no-chain", None, vec![base, tip], None),
        U::JointCount { joints, .. } => ("joint-count", None, joints, None),
        U::UnsupportedJoint { joint, .. } => ("unsupported-joint", Some(joint), none(), None),
        U::MixedLimits {
            revolute,
            continuous,
        } => ("mixed-limits", None, [revolute, continuous].concat(), None),
        U::Velocity { joint, .. } => ("velocity", Some(joint), none(), None),
        U::Inertial { link, .. } => ("inertial", None, vec![link], None),
        U::Core { joint, source } => ("model", joint, none(), Some(source)),
        _ => ("model", None, none(), None),
    };
    let exc = URDF.get(py)?.call1((msg,))?;
    exc.setattr("kind", kind)?;
    exc.setattr("path", path.as_os_str())?;
    exc.setattr("joint", joint)?;
    exc.setattr("names", PyTuple::new(py, names)?)?;
    exc.setattr("index", py.None())?;
    let err = PyErr::from_value(exc);
    set_cause(py, &err, cause)?;
    Ok(err)
}
