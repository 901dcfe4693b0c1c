//! `melarm.export`'s engine: the URDF and MJCF texts of
//! [`melarm_sim::export`], with the simulator's default configuration.

use melarm_sim::TransferConfig;
use melarm_sim::export::{ArmSelection, ExportOptions};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arm::PyArm;

/// The URDF (``format="urdf"``) or MJCF (``"mjcf"``) text of the arms
/// ``arm`` (``"right"``, ``"left"`` or ``"both"``), with the table and box
/// when ``scene``, and ``model``'s parameters (default Table 1's) on both
/// arms. See ``melarm.export`` for what the files hold.
///
/// Raises:
///     ValueError: an unknown format or arm.
///     ChainUnsupportedError: ``model`` is a chain arm (``Arm.from_urdf``).
///     InvalidParameterError: a model MJCF cannot hold (a massless
///         segment), or a scene whose approach posture cannot be planned.
#[pyfunction]
#[pyo3(signature = (format, arm = "both", *, scene = false, model = None))]
pub(crate) fn _export(
    py: Python<'_>,
    format: &str,
    arm: &str,
    scene: bool,
    model: Option<PyRef<'_, PyArm>>,
) -> PyResult<String> {
    let arms = match arm {
        "right" => ArmSelection::Right,
        "left" => ArmSelection::Left,
        "both" => ArmSelection::Both,
        other => {
            return Err(PyValueError::new_err(format!(
                "arm must be \"right\", \"left\" or \"both\", got {other:?}"
            )));
        }
    };
    let mut opts = ExportOptions {
        arms,
        scene,
        ..ExportOptions::default()
    };
    if let Some(m) = model {
        // The export writes Table 1's chain with the model's lengths and
        // masses: a chain arm's own joints would be lost.
        if m.core().is_chain() {
            let e = melarm_core::Error::ChainUnsupported { function: "export" };
            return Err(crate::errors::to_pyerr(py, e, crate::errors::At::SINGLE));
        }
        opts.model = m.core();
    }
    let cfg = TransferConfig::default();
    let text = match format {
        "urdf" => melarm_sim::export::urdf(&cfg, &opts),
        "mjcf" => melarm_sim::export::mjcf(&cfg, &opts),
        other => {
            return Err(PyValueError::new_err(format!(
                "format must be \"urdf\" or \"mjcf\", got {other:?}"
            )));
        }
    };
    text.map_err(|e| crate::errors::sim_to_pyerr(py, e, cfg.goal))
}
