//! The `slave=` argument: a built-in law by name, or a Python object whose
//! `step(observation)` method is the law ([`PySlaveLaw`], a
//! [`melarm_sim::SlaveLaw`]).
//!
//! A Python law runs inside the simulation, which runs with the GIL
//! released: at each slave tick it attaches to the interpreter, builds the
//! observation, calls `step` and reads three floats back. An exception
//! raised there cannot cross the Rust trait, so it is parked in a shared
//! slot ([`LawErrors`]), the trait returns [`SimError::SlaveLaw`], and the
//! caller of `Transfer.step()` / `simulate_transfer()` takes the original
//! exception out of the slot and raises it
//! ([`crate::errors::step_to_pyerr`]).

use std::sync::{Arc, Mutex, PoisonError};

use melarm_core::Vec3;
use melarm_sim::{SimError, SlaveInput, SlaveLaw, SlaveMode};
use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{one_item, vec3};
use crate::transfer::put_sensors;

/// Where a Python law's exception waits for the caller of `step`.
#[derive(Clone, Default)]
pub(crate) struct LawErrors(Arc<Mutex<Option<PyErr>>>);

impl LawErrors {
    fn put(&self, e: PyErr) {
        *self.0.lock().unwrap_or_else(PoisonError::into_inner) = Some(e);
    }

    /// The exception the law raised, if it is still waiting.
    pub(crate) fn take(&self) -> Option<PyErr> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner).take()
    }
}

/// The `slave=` argument of `simulate_transfer` and `Transfer`.
pub(crate) enum SlaveArg {
    /// `"secant"`, `"open-loop"` or `"admittance"`.
    Builtin(SlaveMode),
    /// An object with a callable `step`.
    Law(Py<PyAny>),
}

impl SlaveArg {
    /// The default, `"secant"`.
    pub(crate) const SECANT: SlaveArg = SlaveArg::Builtin(SlaveMode::Secant);
}

fn slave_mode(s: &str) -> PyResult<SlaveMode> {
    match s {
        "secant" => Ok(SlaveMode::Secant),
        "open-loop" => Ok(SlaveMode::OpenLoop),
        "admittance" => Ok(SlaveMode::Admittance),
        other => Err(PyValueError::new_err(format!(
            "unknown slave mode {other:?}: expected \"secant\", \"open-loop\" or \"admittance\", \
             or an object with a step(observation) method"
        ))),
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for SlaveArg {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if let Ok(s) = obj.extract::<String>() {
            return slave_mode(&s).map(SlaveArg::Builtin);
        }
        let callable = obj
            .getattr("step")
            .map(|m| m.is_callable())
            .unwrap_or(false);
        if !callable {
            let ty = obj
                .get_type()
                .name()
                .map_or_else(|_| "?".to_string(), |n| n.to_string());
            return Err(PyTypeError::new_err(format!(
                "slave must be \"secant\", \"open-loop\", \"admittance\" or an object with a \
                 callable step(observation) method; got an object of type {ty} without one"
            )));
        }
        Ok(SlaveArg::Law(obj.to_owned().unbind()))
    }
}

/// A slave law written in Python: `obj.step(observation)` at every slave
/// tick returns the correction *step* (the increment to add to the
/// correction this tick, metres, S').
pub(crate) struct PySlaveLaw {
    obj: Py<PyAny>,
    name: String,
    errors: LawErrors,
}

impl PySlaveLaw {
    /// The law of `obj`, named by its `name` attribute when that is a
    /// string, else by its class; its exceptions go to `errors`.
    pub(crate) fn new(py: Python<'_>, obj: Py<PyAny>, errors: LawErrors) -> PySlaveLaw {
        let b = obj.bind(py);
        let name = b
            .getattr("name")
            .ok()
            .and_then(|n| n.extract::<String>().ok())
            .or_else(|| b.get_type().qualname().ok().map(|n| n.to_string()))
            .unwrap_or_else(|| "user".to_string());
        PySlaveLaw { obj, name, errors }
    }

    fn call(&self, py: Python<'_>, input: &SlaveInput<'_>) -> PyResult<Vec3> {
        let obs = PyDict::new(py);
        put_sensors(&obs, input.sensors)?;
        obs.set_item(
            "force_est",
            PyArray1::from_slice(py, input.force.as_slice()),
        )?;
        obs.set_item(
            "correction",
            PyArray1::from_slice(py, input.correction.as_slice()),
        )?;
        obs.set_item("period", input.period)?;
        let out = self.obj.bind(py).call_method1("step", (obs,))?;
        let v = one_item(&out, "the correction step returned by the slave law", &[3])?;
        Ok(vec3(&v))
    }
}

impl SlaveLaw for PySlaveLaw {
    fn name(&self) -> &str {
        &self.name
    }

    fn step(&mut self, input: &SlaveInput<'_>) -> Result<Vec3, SimError> {
        Python::attach(|py| {
            self.call(py, input).map_err(|e| {
                let message = e.to_string();
                self.errors.put(e);
                SimError::SlaveLaw { message }
            })
        })
    }
}
