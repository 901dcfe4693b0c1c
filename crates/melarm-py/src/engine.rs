//! MuJoCo as the transfer's physics: the simulator's [`Engine`] boundary
//! crossed into Python, where `melarm._mujoco.MujocoEngine` steps MuJoCo
//! with the `mujoco` package (the `melarm[mujoco]` extra).
//!
//! The module registers the engine with the simulator when the extension is
//! imported ([`register`]), so every surface that takes a run option
//! (`simulate_transfer`, `Transfer`, the gym environment, `python -m melarm
//! transfer --engine mujoco`, campaigns) runs on it alike. One Python call
//! crosses per physics step: it takes the drives, the push and the vise
//! commands, and returns the joints' state (what the servo law reads on
//! every step); the rest of the raw state (pads, grips, box, contacts),
//! which the simulator reads on its sensing ticks alone, is fetched in one
//! more call the first time it is asked for after a step. [`PyEngine`]
//! answers every query from what it fetched until the next step.

use std::cell::{Cell, RefCell};

use melarm_core::{Joints, Mat3, Vec3};
use melarm_sim::export::mujoco_rig;
use melarm_sim::{Engine, EngineKind, JointDrive, SimError, TransferConfig};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Length of the state vector `MujocoEngine.state()` returns (its layout
/// is documented there).
const STATE_LEN: usize = 84;

/// Length of `MujocoEngine.joints()`: the state's angles and rates (its
/// first 28 numbers) and applied torques (its last 14).
const JOINTS_LEN: usize = 42;

/// Where the applied torques start in the state.
const APPLIED_AT: usize = 70;

/// The Python module of the engine.
const MODULE: &str = "melarm._mujoco";

/// The MuJoCo engine behind the simulator's boundary.
pub(crate) struct PyEngine {
    obj: Py<PyAny>,
    /// The raw state; its joints part is fresh after every step, the rest
    /// once `stale` is false.
    state: RefCell<[f64; STATE_LEN]>,
    /// Whether the non-joint part predates the last step.
    stale: Cell<bool>,
    /// An error of a fetch made for a query (which cannot fail), returned
    /// by the next step.
    pending: RefCell<Option<SimError>>,
    drive: [[JointDrive; 7]; 2],
    push: [f64; 3],
    /// Vises to close at the next step.
    grip: [bool; 2],
    /// Whether both vises open at the next step.
    release: bool,
    /// The vises' state as the simulator has commanded it.
    gripped: [bool; 2],
}

/// An engine error from a Python exception, its type and message kept.
fn engine_err(py: Python<'_>, e: &PyErr) -> SimError {
    let kind = e
        .get_type(py)
        .name()
        .map_or_else(|_| "Exception".to_string(), |n| n.to_string());
    SimError::Engine {
        engine: "mujoco",
        message: format!("{kind}: {}", e.value(py)),
    }
}

/// The `N` numbers of a Python call's result, checked for their count.
fn read_vec<const N: usize>(py: Python<'_>, v: &Bound<'_, PyAny>) -> Result<[f64; N], SimError> {
    let a: PyReadonlyArray1<'_, f64> = v.extract().map_err(|e| engine_err(py, &e))?;
    let s = a.as_slice().map_err(|e| SimError::Engine {
        engine: "mujoco",
        message: format!("the state is not a contiguous float64 vector: {e}"),
    })?;
    s.try_into().map_err(|_| SimError::Engine {
        engine: "mujoco",
        message: format!("the state has {} numbers, not {N}", s.len()),
    })
}

/// Builds the MuJoCo engine of `cfg`: the scene's MJCF and the rig's
/// parameters from the simulator, the engine object from Python.
fn build(cfg: &TransferConfig) -> Result<Box<dyn Engine>, SimError> {
    let rig = mujoco_rig(cfg)?;
    Python::attach(|py| {
        let module = py.import(MODULE).map_err(|e| SimError::EngineUnavailable {
            engine: "mujoco",
            reason: format!(
                "{} (install the extra: pip install 'melarm[mujoco]')",
                e.value(py)
            ),
        })?;
        let go = || -> PyResult<(Py<PyAny>, Bound<'_, PyAny>)> {
            let p = PyDict::new(py);
            p.set_item("dt", cfg.physics.dt)?;
            p.set_item("substeps", rig.substeps)?;
            p.set_item("coulomb", rig.coulomb)?;
            p.set_item("viscous", rig.viscous)?;
            p.set_item("armature", rig.armature)?;
            p.set_item("stop_margin", rig.stop_margin)?;
            p.set_item("clamp_force", rig.clamp_force)?;
            p.set_item("pad_friction", rig.pad_friction)?;
            p.set_item("constraint_solref", rig.constraint_solref)?;
            p.set_item("constraint_solimp", rig.constraint_solimp)?;
            p.set_item("noslip", rig.noslip_iterations)?;
            p.set_item("closing_time", rig.closing_time)?;
            let bodies: Vec<_> = rig
                .bodies
                .iter()
                .map(|b| (b.name.clone(), b.mass, b.com, b.inertia))
                .collect();
            p.set_item("bodies", bodies)?;
            let obj = module
                .getattr("MujocoEngine")?
                .call1((rig.mjcf.as_str(), p))?;
            let state = obj.call_method0("state")?;
            Ok((obj.unbind(), state))
        };
        let (obj, state) = go().map_err(|e| engine_err(py, &e))?;
        let state = read_vec::<STATE_LEN>(py, &state)?;
        Ok(Box::new(PyEngine {
            obj,
            state: RefCell::new(state),
            stale: Cell::new(false),
            pending: RefCell::new(None),
            drive: [[JointDrive::default(); 7]; 2],
            push: [0.0; 3],
            grip: [false; 2],
            release: false,
            gripped: [false; 2],
        }) as Box<dyn Engine>)
    })
}

/// Registers MuJoCo with the simulator (once per process; again is a
/// no-op).
pub(crate) fn register() {
    melarm_sim::register_engine(EngineKind::Mujoco, build);
}

impl PyEngine {
    /// The whole state, fetched first if the last step has left it stale.
    fn full(&self) -> std::cell::Ref<'_, [f64; STATE_LEN]> {
        if self.stale.get() {
            let r = Python::attach(|py| {
                self.obj
                    .call_method0(py, "state")
                    .map_err(|e| engine_err(py, &e))
                    .and_then(|s| read_vec::<STATE_LEN>(py, s.bind(py)))
            });
            match r {
                Ok(s) => *self.state.borrow_mut() = s,
                // The query is answered from the state before the step;
                // the error stops the run at the next step.
                Err(e) => *self.pending.borrow_mut() = Some(e),
            }
            self.stale.set(false);
        }
        self.state.borrow()
    }

    fn v3(&self, at: usize) -> Vec3 {
        let s = self.full();
        Vec3::new(s[at], s[at + 1], s[at + 2])
    }
}

impl Engine for PyEngine {
    fn name(&self) -> &'static str {
        "mujoco"
    }

    fn place_arm(&mut self, arm: usize, q: &Joints) {
        let q: [f64; 7] = (*q).into();
        Python::attach(|py| {
            // A failure here shows in the state the next step reads: the
            // arm not placed (the run's planning then fails safely).
            let r = self
                .obj
                .call_method1(py, "place_arm", (arm, q))
                .and_then(|_| self.obj.call_method0(py, "state"));
            if let Ok(s) = r
                && let Ok(s) = read_vec::<STATE_LEN>(py, s.bind(py))
            {
                *self.state.get_mut() = s;
                self.stale.set(false);
            }
        });
    }

    fn joint_state(&self, arm: usize) -> [(f64, f64); 7] {
        let s = self.state.borrow();
        core::array::from_fn(|i| (s[7 * arm + i], s[14 + 7 * arm + i]))
    }

    fn drive(&mut self, arm: usize, drive: &[JointDrive; 7]) {
        self.drive[arm] = *drive;
    }

    fn push_box(&mut self, force: [f64; 3]) {
        self.push = force;
    }

    fn step(&mut self) -> Result<(), SimError> {
        if let Some(e) = self.pending.get_mut().take() {
            return Err(e);
        }
        let mut d = [0.0; 56];
        for (k, arm) in self.drive.iter().enumerate() {
            for (i, j) in arm.iter().enumerate() {
                let at = 4 * (7 * k + i);
                d[at..at + 4].copy_from_slice(&[j.stiffness, j.damping, j.rest, j.torque]);
            }
        }
        let grip = self.grip.map(|g| f64::from(u8::from(g)));
        let release = self.release;
        let joints = Python::attach(|py| -> Result<[f64; JOINTS_LEN], SimError> {
            let drive = PyArray1::from_slice(py, &d)
                .reshape([2, 7, 4])
                .map_err(|e| engine_err(py, &e))?;
            let push = PyArray1::from_slice(py, &self.push);
            let grip = PyArray1::from_slice(py, &grip);
            let s = self
                .obj
                .call_method1(py, "step", (drive, push, grip, release))
                .map_err(|e| engine_err(py, &e))?;
            read_vec::<JOINTS_LEN>(py, s.bind(py))
        })?;
        let state = self.state.get_mut();
        state[..28].copy_from_slice(&joints[..28]);
        state[APPLIED_AT..].copy_from_slice(&joints[28..]);
        self.stale.set(true);
        self.grip = [false; 2];
        self.release = false;
        Ok(())
    }

    fn grip(&mut self, arm: usize) {
        if !self.gripped[arm] {
            self.gripped[arm] = true;
            self.grip[arm] = true;
        }
    }

    fn release(&mut self) {
        self.gripped = [false; 2];
        self.grip = [false; 2];
        self.release = true;
    }

    fn gripped(&self, arm: usize) -> bool {
        self.gripped[arm]
    }

    fn slide(&self, arm: usize) -> ([f64; 2], f64) {
        if !self.gripped[arm] || self.grip[arm] {
            return ([0.0; 2], 0.0);
        }
        let at = 32 + 3 * arm;
        let s = self.full();
        ([s[at], s[at + 1]], s[at + 2])
    }

    fn pad_force(&self, arm: usize) -> f64 {
        self.full()[28 + arm]
    }

    fn grip_wrench(&self, arm: usize) -> (Vec3, Vec3) {
        if !self.gripped[arm] || self.grip[arm] {
            return (Vec3::zeros(), Vec3::zeros());
        }
        (self.v3(38 + 3 * arm), self.v3(44 + 3 * arm))
    }

    fn grasp_point(&self, arm: usize) -> Vec3 {
        self.v3(50 + 3 * arm)
    }

    fn box_pose(&self) -> (Vec3, Mat3) {
        let r = Mat3::from_row_slice(&self.full()[59..68]);
        (self.v3(56), r)
    }

    fn contacts(&self, arm: usize) -> u8 {
        self.full()[68 + arm] as u8
    }

    fn actuator_torques(&self, arm: usize) -> Option<[f64; 7]> {
        // MuJoCo integrates the servo springs explicitly in sub-steps: the
        // torque applied is the sub-steps' mean, not the end-of-step force.
        let s = self.state.borrow();
        Some(core::array::from_fn(|i| s[APPLIED_AT + 7 * arm + i]))
    }
}
