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
//!     └── InvalidParameterError   (also ValueError)
//! ```
//!
//! Every subclass is also a `ValueError` because the caller's input is at
//! fault. `create_exception!` takes a single base, so the subclasses are made
//! with `type(name, (MelarmError, ValueError), ...)` once per interpreter.
//! Each raised exception carries the Rust error's fields as attributes, plus
//! `index`: the flat (C-order) position of the failing item in a batch, or
//! `None` for a single item.

use melarm_core::{Error, Singularity};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

create_exception!(
    melarm,
    MelarmError,
    PyException,
    "Base class of every error raised by melarm's computations.\n\n\
     Attribute ``index`` is the flat (C-order) position of the failing item in a\n\
     batch, or ``None`` for a single item."
);

/// One lazily created exception subclass of `(MelarmError, ValueError)`.
pub(crate) struct ExcType {
    cell: PyOnceLock<Py<PyType>>,
    /// Class name.
    pub(crate) name: &'static str,
    doc: &'static str,
}

impl ExcType {
    const fn new(name: &'static str, doc: &'static str) -> ExcType {
        ExcType {
            cell: PyOnceLock::new(),
            name,
            doc,
        }
    }

    /// The class object, created on first use.
    pub(crate) fn get<'py>(&self, py: Python<'py>) -> PyResult<&Bound<'py, PyType>> {
        self.cell
            .get_or_try_init(py, || {
                let bases = PyTuple::new(
                    py,
                    [
                        py.get_type::<MelarmError>().into_any(),
                        py.get_type::<PyValueError>().into_any(),
                    ],
                )?;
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
    "A model parameter passed to ``Arm`` is out of its domain.\n\n\
     Attributes: ``name`` (e.g. ``\"lengths[1]\"``), ``value``, ``reason``, ``index``\n\
     (always ``None``).",
);

/// Every subclass, for registration in the module.
pub(crate) static ALL: [&ExcType; 6] = [
    &UNREACHABLE,
    &JOINT_LIMIT,
    &SINGULARITY,
    &NON_FINITE,
    &NOT_A_ROTATION,
    &INVALID_PARAMETER,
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
                "{p}the wrist target is {distance:.6} m from the shoulder, \
                 but the arm reaches only from {min:.6} m to {max:.6} m"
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
                "{p}joint {joint} (t{joint}) would be at {value:.6} rad ({:.3} deg), \
                 outside its range [{min:.6}, {max:.6}] rad ([{:.3}, {:.3}] deg)",
                value.to_degrees(),
                min.to_degrees(),
                max.to_degrees()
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
                 max |R^T R - I| = {orthogonality_error:.3e}, det R = {determinant:.6} \
                 (tolerance {tolerance:.1e})"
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
            format!("{p}invalid parameter {name} = {value}: {reason}"),
            vec![
                ("name", name.into_pyobject(py)?.into_any()),
                ("value", value.into_pyobject(py)?.into_any()),
                ("reason", reason.into_pyobject(py)?.into_any()),
            ],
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
