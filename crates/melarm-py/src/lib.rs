//! `melarm._melarm`: the Python extension module of melarm.
//!
//! The public Python API is the `melarm` package (`python/melarm`), which
//! re-exports this module. Layout:
//!
//! - [`arm`]: the `Arm` class (every algorithm of `melarm-core` as a method),
//!   `Pose` and `ForceEstimate`;
//! - [`convert`]: numpy conversion and shape checks, the batch driver that
//!   releases the GIL, the `errors="raise" | "nan"` modes;
//! - [`fastnp`]: the fast paths of one item in and out (numpy's and
//!   CPython's structures read directly), the one module with `unsafe`;
//! - [`errors`]: the exception hierarchy and the one mapping from
//!   `melarm_core::Error` (and `melarm_sim::SimError`) to Python exceptions;
//! - [`sim`]: `simulate_transfer`, `TransferResult`, `goal_map` and
//!   `cli_main` (the `melarm` console script) on `melarm-sim`;
//! - [`transfer`]: the `Transfer` class, a transfer stepped from Python
//!   (observation, teleoperation targets, result so far);
//! - [`slave_law`]: the `slave=` argument and `PySlaveLaw`, a Python object
//!   as the slave's correction law;
//! - [`engine`]: MuJoCo behind the simulator's engine boundary
//!   (`engine="mujoco"`), registered when the module is imported: one call
//!   per physics step into `melarm._mujoco`;
//! - [`schema`]: `log_columns`, `summary_keys`, `phase_names` and
//!   `palette`, the file formats and the colours as Rust defines them, for
//!   the Python package's loader and figures.
//!
//! The cargo feature `bench` (off by default) adds `_kernel_seconds`, the
//! Rust-side timer of `benches/python_compare.py`.

use pyo3::prelude::*;

mod arm;
mod campaign;
mod convert;
mod engine;
mod errors;
mod export;
mod fastnp;
mod schema;
mod sim;
mod slave_law;
mod transfer;

/// The SIMD level the batch calls use: ``"portable"``, ``"avx2"`` or
/// ``"avx512"``, chosen once per process from the CPU, or forced with the
/// environment variable ``MELARM_SIMD`` (``portable|avx2|avx512|auto``; a
/// level the CPU lacks falls back to the best one below it). Every level
/// gives the same bits. Single calls use at most ``"avx2"``.
#[pyfunction]
fn simd_level() -> &'static str {
    melarm_core::simd::SimdLevel::current().name()
}

/// Closed-form kinematics and statics of the 1974 MELARM 7-joint arm, and
/// the simulated box transfer.
///
/// Use the ``melarm`` package rather than this module directly.
#[pymodule(gil_used = false)]
fn _melarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    engine::register();
    m.add_class::<arm::PyArm>()?;
    m.add_class::<arm::PyPose>()?;
    m.add_class::<arm::PyForceEstimate>()?;
    m.add_function(wrap_pyfunction!(arm::_arm_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(arm::_arm_from_chain, m)?)?;
    #[cfg(feature = "bench")]
    m.add_function(wrap_pyfunction!(arm::_kernel_seconds, m)?)?;
    m.add_class::<sim::PyTransferResult>()?;
    m.add_class::<transfer::PyTransfer>()?;
    m.add_function(wrap_pyfunction!(sim::simulate_transfer, m)?)?;
    m.add_function(wrap_pyfunction!(sim::run_options, m)?)?;
    m.add_function(wrap_pyfunction!(sim::cli_main, m)?)?;
    m.add_function(wrap_pyfunction!(sim::goal_map, m)?)?;
    m.add_function(wrap_pyfunction!(simd_level, m)?)?;
    m.add_function(wrap_pyfunction!(export::_export, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_spec_file, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_spec, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_run, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_len, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_pending, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_refuse, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_execute, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_append, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::_campaign_report, m)?)?;
    schema::register(m)?;
    m.add("MelarmError", py.get_type::<errors::MelarmError>())?;
    m.add("SimulationError", py.get_type::<errors::SimulationError>())?;
    for t in errors::ALL {
        m.add(t.name, t.get(py)?)?;
    }
    m.add("STANDARD_GRAVITY", melarm_core::STANDARD_GRAVITY)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
