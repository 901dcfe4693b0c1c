//! `melarm.Transfer`: a `melarm_sim::Transfer` stepped from Python.
//!
//! The Rust run sits behind a mutex (the class must be `Sync`, a slave law
//! is only `Send`); every method takes it with `try_lock`, so a second
//! caller while a step runs (another thread, or the run's own Python slave
//! law) gets a `RuntimeError` instead of a deadlock.

use std::sync::{Mutex, MutexGuard, TryLockError};

use melarm_sim::{Sensors, SimError, SlaveLaw, TargetStatus, TransferConfig};
use numpy::{PyArray1, PyArrayDyn};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{mat3, one_item, out_array, put33, vec3};
use crate::errors::{self, SimulationError};
use crate::sim::{PyTransferResult, result_from, transfer_config};
use crate::slave_law::{LawErrors, PySlaveLaw, SlaveArg};

/// Sensing ticks stepped with the GIL released before checking for a
/// signal (Ctrl-C): about two simulated seconds, some tens of milliseconds.
const TICKS_PER_SIGNAL_CHECK: u64 = 240;

/// Writes the sensor readings into `d`: ``t`` (float), ``q_right``,
/// ``q_left``, ``tau_right``, ``tau_left`` (7,), ``tactile`` (2,),
/// ``gripped`` (2,, 1.0 or 0.0), ``slip`` (2,, m), ``slip_angle`` (2,,
/// rad) and ``saturated`` (2, 7; 1.0 where an actuator is at its torque
/// limit), fresh float64 arrays.
pub(crate) fn put_sensors(d: &Bound<'_, PyDict>, s: &Sensors) -> PyResult<()> {
    let py = d.py();
    d.set_item("t", s.t)?;
    d.set_item("q_right", PyArray1::from_slice(py, s.q[0].as_slice()))?;
    d.set_item("q_left", PyArray1::from_slice(py, s.q[1].as_slice()))?;
    d.set_item("tau_right", PyArray1::from_slice(py, s.tau[0].as_slice()))?;
    d.set_item("tau_left", PyArray1::from_slice(py, s.tau[1].as_slice()))?;
    d.set_item("tactile", PyArray1::from_slice(py, &s.tactile))?;
    let gripped = s.gripped.map(|g| if g { 1.0 } else { 0.0 });
    d.set_item("gripped", PyArray1::from_slice(py, &gripped))?;
    d.set_item("slip", PyArray1::from_slice(py, &s.slip))?;
    d.set_item("slip_angle", PyArray1::from_slice(py, &s.slip_angle))?;
    let sat: Vec<Vec<f64>> = s
        .saturated
        .iter()
        .map(|a| a.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect())
        .collect();
    d.set_item("saturated", numpy::PyArray2::from_vec2(py, &sat)?)?;
    Ok(())
}

/// Loads a JSON text as Python objects.
fn json_value(py: Python<'_>, json: serde_json::Result<String>) -> PyResult<Bound<'_, PyAny>> {
    let json = json.map_err(|e| SimulationError::new_err(format!("cannot serialise: {e}")))?;
    py.import("json")?.call_method1("loads", (json,))
}

/// A box pose for Python: centre (3,) and rotation (3, 3).
type BoxPose<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArrayDyn<f64>>);

struct Inner {
    run: melarm_sim::Transfer,
    /// Why the run cannot go on, once a step has raised.
    stopped: Option<String>,
}

/// A box transfer you step yourself: the run of ``simulate_transfer`` with
/// the same keyword arguments, one sensing tick at a time, that you can
/// watch, steer (teleoperation) and drive with your own slave law.
///
/// ``Transfer(**kwargs)`` plans the run and refuses a goal exactly as
/// ``simulate_transfer`` does. ``step(n=1)`` advances it by ``n`` sensing
/// ticks (1/120 s each by default, one log row each) with the GIL released
/// and returns ``True`` while it is still running; ``result()`` is the
/// ``TransferResult`` at any time (the result so far while it runs).
/// Stepped to the end, its log and summary are those of
/// ``simulate_transfer(**kwargs)``, bit for bit (wall-clock fields aside)::
///
///     run = melarm.Transfer(calibration_error=0.005, sensor_noise=0.5)
///     while run.step():
///         obs = run.observation          # the sensors: all a controller sees
///     run.result().summary["internal_force_rms_n"]
///
/// ``observation`` holds the sensors of the last sensing tick and never
/// ground truth; ``internal_force`` is ground truth, for rewards and
/// metrics only.
///
/// Teleoperation: ``set_master_target(position, rotation=None)`` switches
/// the master (right arm) from its planned path to box targets (centre in
/// the robot frame, metres), followed at the path's speed; the slave
/// corrects by force as usual. ``place()`` ends the stream: the box is set
/// down at the last accepted target and released.
///
/// A slave law in Python: pass ``slave=`` an object with a
/// ``step(observation)`` method (its ``name`` attribute, if a string, or
/// else its class name is ``summary["slave_law"]``; ``summary["slave"]`` is
/// ``"user"``). While the box is held it is called at every slave tick
/// (20 Hz by default) with a dict of the sensor arrays of ``observation``
/// plus ``"force_est"`` (3,): the mean force estimate on the slave's hand
/// since the previous tick, its expected load subtracted (left shoulder
/// frame S', N); ``"correction"`` (3,): the correction accumulated so far
/// (S', m); ``"period"``: seconds between slave ticks. It returns the
/// correction **step**: three numbers in metres (S') *added* to the
/// accumulated correction this tick, not the new total (the slave aims at
/// its nominal point plus the accumulated correction). Returning zeros is
/// the open-loop law; a proportional (admittance) law is::
///
///     class Admittance:
///         def __init__(self, gain=1.25e-6, max_step=0.002):
///             self.gain, self.max_step = gain, max_step   # m per N, m
///         def step(self, obs):
///             step = self.gain * obs["force_est"]         # increment, m
///             return np.clip(step, -self.max_step, self.max_step)
///
///     melarm.simulate_transfer(slave=Admittance(), calibration_error=0.005)
///
/// An exception raised by the law's ``step`` comes out of
/// ``Transfer.step()`` (or ``simulate_transfer``) as itself; a result that
/// is not three numbers raises ``ValueError``. Either stops the run:
/// ``done`` is then ``True``, ``result()`` still gives the result so far and
/// a further ``step()`` raises ``SimulationError``. A step with a NaN or an
/// infinity is not an exception: the run stops safely and
/// ``summary["failure"]["kind"]`` is ``"non_finite"``.
///
/// One caller at a time: a call while another thread is stepping the
/// transfer, or from inside its own slave law, raises ``RuntimeError``.
///
/// Raises (constructor): as ``simulate_transfer`` (``GoalRefusedError``,
/// ``InvalidParameterError``, ``ValueError``), and ``TypeError`` for a
/// ``slave`` that is neither a mode name nor an object with a callable
/// ``step``.
#[pyclass(frozen, module = "melarm", name = "Transfer")]
pub(crate) struct PyTransfer {
    inner: Mutex<Inner>,
    law_errors: Option<LawErrors>,
    goal: [f64; 3],
}

impl PyTransfer {
    /// Plans a run of `cfg` with the slave law `slave` (the GIL released).
    pub(crate) fn create(
        py: Python<'_>,
        mut cfg: TransferConfig,
        slave: SlaveArg,
    ) -> PyResult<PyTransfer> {
        let goal = cfg.goal;
        let (law, law_errors): (Option<Box<dyn SlaveLaw>>, _) = match slave {
            SlaveArg::Builtin(mode) => {
                cfg.slave.mode = mode;
                (None, None)
            }
            SlaveArg::Law(obj) => {
                let errs = LawErrors::default();
                let law = PySlaveLaw::new(py, obj, errs.clone());
                (Some(Box::new(law)), Some(errs))
            }
        };
        let run = py
            .detach(move || match law {
                None => melarm_sim::Transfer::new(&cfg),
                Some(law) => melarm_sim::Transfer::with_slave_law(&cfg, law),
            })
            .map_err(|e| errors::sim_to_pyerr(py, e, goal))?;
        Ok(PyTransfer {
            inner: Mutex::new(Inner { run, stopped: None }),
            law_errors,
            goal,
        })
    }

    fn lock(&self) -> PyResult<MutexGuard<'_, Inner>> {
        match self.inner.try_lock() {
            Ok(g) => Ok(g),
            Err(TryLockError::WouldBlock) => Err(PyRuntimeError::new_err(
                "this Transfer is busy: it is being stepped by another thread, or this call \
                 comes from inside its own slave law (a Transfer serves one caller at a time)",
            )),
            // A step panicked (a bug): keep what is there readable, refuse
            // to step on.
            Err(TryLockError::Poisoned(p)) => {
                let mut g = p.into_inner();
                if g.stopped.is_none() {
                    g.stopped = Some("a step panicked".to_string());
                }
                Ok(g)
            }
        }
    }

    /// Steps at most `n` sensing ticks (`None`: to the end), the GIL
    /// released, checking for signals now and then. `Ok(true)` while the
    /// run is still going.
    fn advance(&self, py: Python<'_>, n: Option<u64>) -> PyResult<bool> {
        let mut guard = self.lock()?;
        let inner = &mut *guard;
        if let Some(why) = &inner.stopped {
            return Err(SimulationError::new_err(format!(
                "this Transfer stopped on an error ({why}); make a new one to run again"
            )));
        }
        let mut left = n;
        loop {
            let chunk = left.map_or(TICKS_PER_SIGNAL_CHECK, |l| l.min(TICKS_PER_SIGNAL_CHECK));
            let run = &mut inner.run;
            let r = py.detach(|| -> Result<bool, SimError> {
                for _ in 0..chunk {
                    if run.step()?.is_done() {
                        return Ok(false);
                    }
                }
                Ok(true)
            });
            match r {
                Ok(false) => return Ok(false),
                Ok(true) => {}
                Err(e) => {
                    inner.stopped = Some(format!("at t = {:.4} s: {e}", inner.run.time()));
                    return Err(errors::step_to_pyerr(
                        py,
                        e,
                        self.goal,
                        self.law_errors.as_ref(),
                    ));
                }
            }
            if let Some(l) = &mut left {
                *l -= chunk;
                if *l == 0 {
                    return Ok(true);
                }
            }
            py.check_signals()?;
        }
    }

    /// Steps to the end.
    pub(crate) fn run_to_end(&self, py: Python<'_>) -> PyResult<()> {
        self.advance(py, None).map(|_| ())
    }
}

#[pymethods]
impl PyTransfer {
    #[new]
    #[pyo3(signature = (goal = None, slave = SlaveArg::SECANT, **options))]
    fn new(
        py: Python<'_>,
        goal: Option<&Bound<'_, PyAny>>,
        slave: SlaveArg,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyTransfer> {
        let cfg = transfer_config(py, goal, options)?;
        PyTransfer::create(py, cfg, slave)
    }

    /// Advances the run by ``n`` sensing ticks (each one log row and one
    /// fresh ``observation``), or to its end if that comes first, with the
    /// GIL released (a Python slave law takes it back at its ticks).
    /// Returns ``True`` while the run is still going, ``False`` once it has
    /// ended (stepping an ended run does nothing).
    ///
    /// Raises ``ValueError`` for ``n < 1``; whatever a Python slave law
    /// raised, as itself; ``SimulationError`` for any other error and for a
    /// run stopped by an earlier error.
    #[pyo3(signature = (n = 1))]
    fn step(&self, py: Python<'_>, n: i64) -> PyResult<bool> {
        let n = u64::try_from(n)
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| PyValueError::new_err(format!("n must be a positive int, got {n}")))?;
        self.advance(py, Some(n))
    }

    /// Whether the run has ended (finished, stopped safely on a failure, or
    /// stopped by an error raised from ``step``).
    #[getter]
    fn done(&self) -> PyResult<bool> {
        let g = self.lock()?;
        Ok(g.run.status().is_done() || g.stopped.is_some())
    }

    /// The current phase: ``"approach"``, ``"search"``, ``"transfer"``,
    /// ``"place"``, ``"release"`` or ``"done"``.
    #[getter]
    fn phase(&self) -> PyResult<&'static str> {
        Ok(self.lock()?.run.phase().name())
    }

    /// Simulated time, seconds.
    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(self.lock()?.run.time())
    }

    /// The sensors at the last sensing tick, all a controller may see: a
    /// dict of ``"t"`` (float, s), ``"q_right"``, ``"q_left"`` (7,) joint
    /// encoders (rad), ``"tau_right"``, ``"tau_left"`` (7,) joint torque
    /// sensors (N m, with their noise, bias and gain error), ``"tactile"``
    /// (2,) pad forces (N, right, left), ``"gripped"`` (2,) 1.0 where the
    /// vise is closed, ``"slip"`` (2,) and ``"slip_angle"`` (2,) the pads'
    /// slip sensors (m, rad since the vise closed) and ``"saturated"`` (2,
    /// 7) 1.0 where an actuator is at its torque limit; fresh float64
    /// arrays on every access. No ground truth.
    #[getter]
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = *self.lock()?.run.sensors();
        let d = PyDict::new(py);
        put_sensors(&d, &s)?;
        Ok(d)
    }

    /// Ground truth, **not** an observation: the internal force (the force
    /// of the internal wrench, the part of the hands' wrenches that does not
    /// move the box, which is ``(f_r - f_l) / 2``) at the last sensing tick,
    /// (3,) float64, robot frame, N (the log's ``internal_x/y/z``). For
    /// rewards and metrics.
    #[getter]
    fn internal_force<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let f = self.lock()?.run.truth().internal;
        Ok(PyArray1::from_slice(py, f.as_slice()))
    }

    /// The master's commanded box pose: ``(position, rotation)``, the box
    /// centre (3,) in the robot frame (m) and its rotation (3, 3). Where a
    /// streamed target is being approached this is the current point on the
    /// way, not the target.
    #[getter]
    fn master_command<'py>(&self, py: Python<'py>) -> PyResult<BoxPose<'py>> {
        let (p, r) = self.lock()?.run.master_command();
        let mut rot = vec![0.0; 9];
        put33(&mut rot, 0, Some(&r));
        Ok((
            PyArray1::from_slice(py, p.as_slice()),
            out_array(py, &[], &[3, 3], rot)?,
        ))
    }

    /// Whether the last target offered was refused (the master then keeps
    /// to the target it accepted before).
    #[getter]
    fn master_holding(&self) -> PyResult<bool> {
        Ok(self.lock()?.run.master_holding())
    }

    /// When the grips closed (simulated time, s), or ``None`` before.
    #[getter]
    fn grip_time(&self) -> PyResult<Option<f64>> {
        Ok(self.lock()?.run.grip_time())
    }

    /// Every parameter of the run (``summary["config"]``): a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let cfg = *self.lock()?.run.config();
        json_value(py, serde_json::to_string(&cfg))
    }

    /// Refused targets so far, in order: a list of dicts with ``"t"``
    /// (simulated time since the start, s), ``"after_grip"`` (seconds after
    /// the grips closed, the time base of a target stream; ``None`` before),
    /// ``"kind"`` (``"target_refused"``), ``"target"``
    /// (the box centre asked for, [x, y, z], m) and ``"reason"`` (a
    /// sentence), as in ``summary["events"]``.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let json = serde_json::to_string(self.lock()?.run.events());
        Ok(json_value(py, json)?.cast_into::<PyList>()?)
    }

    /// Sets the master's box target: ``position`` the box centre (3,) in the
    /// robot frame (m), ``rotation`` a (3, 3) rotation matrix or ``None``
    /// (keep the current one). The first target switches the master from
    /// its planned path to targets (``use_stream()``). The straight move to
    /// it is checked for both arms (within the joint limits every 2 mm, no
    /// elbow branch jump, not below the table); the master then moves to it
    /// at the path's speed.
    ///
    /// Returns ``"accepted"``; ``"pending"`` before the grips close (it is
    /// checked then); or ``"refused"``: the refusal, with its reason, is
    /// added to ``events`` and nothing else changes (the master goes on to
    /// the target it accepted before, and holds once there; the run goes
    /// on).
    ///
    /// Raises ``ValueError`` for a position that is not three numbers or a
    /// rotation that is not 3x3; ``InvalidParameterError`` (also a
    /// ``ValueError``) for a non-finite position or a matrix that is not a
    /// proper rotation (a reflection is named as such).
    #[pyo3(signature = (position, rotation = None))]
    fn set_master_target(
        &self,
        py: Python<'_>,
        position: &Bound<'_, PyAny>,
        rotation: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<&'static str> {
        let p = vec3(&one_item(position, "position", &[3])?);
        let r = match rotation {
            Some(r) => Some(mat3(&one_item(r, "rotation", &[3, 3])?)),
            None => None,
        };
        let status = self
            .lock()?
            .run
            .set_master_target(p, r)
            .map_err(|e| errors::sim_to_pyerr(py, e, self.goal))?;
        Ok(match status {
            TargetStatus::Accepted => "accepted",
            TargetStatus::Pending => "pending",
            TargetStatus::Refused { .. } => "refused",
        })
    }

    /// Adds a push: the force ``force`` (three numbers, robot frame,
    /// newtons) on the box's centre from ``t0`` to ``t1`` seconds of
    /// simulated time (a push that started in the past acts for what is
    /// left of it). It is recorded in ``config()["push"]`` and the summary.
    ///
    /// Raises ``ValueError`` for a force that is not three numbers;
    /// ``InvalidParameterError`` (also a ``ValueError``) for times that are
    /// not finite, a negative ``t0``, a ``t1`` not after ``t0``, a force
    /// that is not finite, or a ninth push.
    fn push(&self, py: Python<'_>, t0: f64, t1: f64, force: &Bound<'_, PyAny>) -> PyResult<()> {
        let f = vec3(&one_item(force, "force", &[3])?);
        self.lock()?
            .run
            .push(t0, t1, [f.x, f.y, f.z])
            .map_err(|e| errors::sim_to_pyerr(py, e, self.goal))
    }

    /// Switches the master from its planned path to targets without giving
    /// one yet: it holds its commanded pose until ``set_master_target``.
    fn use_stream(&self) -> PyResult<()> {
        self.lock()?.run.use_stream();
        Ok(())
    }

    /// Ends the stream of targets: the master finishes its move to the last
    /// accepted target, then the box is set down and released as at the
    /// end of a planned path (``summary["goal"]`` is that target).
    fn place(&self) -> PyResult<()> {
        self.lock()?.run.place();
        Ok(())
    }

    /// The ``TransferResult`` (summary and log) of the run so far: the final
    /// one once it has ended, the same as ``simulate_transfer`` would give.
    /// While it runs ``summary["success"]`` is ``False`` and
    /// ``summary["failure_reason"]`` is ``None``.
    pub(crate) fn result(&self, py: Python<'_>) -> PyResult<PyTransferResult> {
        let (summary, log) = {
            let g = self.lock()?;
            (g.run.summary(), g.run.log())
        };
        result_from(py, &summary, log)
    }

    fn __repr__(&self) -> PyResult<String> {
        let g = self.lock()?;
        Ok(format!(
            "Transfer(phase={:?}, time={:.4}, done={})",
            g.run.phase().name(),
            g.run.time(),
            if g.run.status().is_done() || g.stopped.is_some() {
                "True"
            } else {
                "False"
            }
        ))
    }
}
