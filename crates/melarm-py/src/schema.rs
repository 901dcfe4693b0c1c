//! The simulator's file formats and the figures' colours, read from the
//! Rust that writes them: `log_columns`, `summary_keys`, `phase_names` and
//! `palette`. The Python package (`melarm._run`, `melarm.plot`,
//! `melarm.viz`) loads logs and summaries and colours its figures with
//! these, so that nothing on the Python side restates them.

use melarm_sim::{Phase, Transfer, TransferConfig};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyDict;

/// The column names of a transfer's log, in order: the header of the
/// ``log.csv`` that ``melarm transfer --out DIR`` writes and the keys of
/// ``TransferResult.log`` (melarm-sim's ``LogRow``, defined once).
///
/// A quantity of several columns is named by a prefix and the suffixes of
/// its kind: ``_1`` .. ``_7`` (one per joint, e.g. ``q_right_1``), ``_x``,
/// ``_y``, ``_z`` (a vector, e.g. ``box_x``) or ``_roll``, ``_pitch``,
/// ``_yaw`` (the box's orientation); a one-column quantity by its name
/// alone (``t``, ``phase``, ``hold``, ...). ``phase`` holds the codes of
/// :func:`phase_names`.
#[pyfunction]
fn log_columns() -> Vec<String> {
    melarm_sim::log_columns()
}

/// The phases of a transfer by their code: ``phase_names()[code]`` is the
/// name of the code the log's ``phase`` column holds, and the name
/// ``summary["phase_reached"]`` and ``Transfer.phase`` give
/// (``"approach"``, ``"search"``, ...).
#[pyfunction]
fn phase_names() -> Vec<&'static str> {
    let mut names = vec![""; Phase::ALL.len()];
    for p in Phase::ALL {
        // The log writes a phase as its discriminant (`phase as u8`).
        names[p as usize] = p.name();
    }
    names
}

/// The top-level keys of a transfer's summary, in order: those of the
/// ``summary.json`` that ``melarm transfer --out DIR`` writes and of
/// ``TransferResult.summary``.
///
/// Read from the serialisation of a real summary (that of a default
/// transfer, set up but not run), so they are exactly what a run writes.
///
/// Raises:
///     MelarmError: the default transfer could not be set up (a bug).
#[pyfunction]
fn summary_keys(py: Python<'_>) -> PyResult<Vec<String>> {
    // Set up once per process (a few milliseconds), then copied.
    static KEYS: PyOnceLock<Vec<String>> = PyOnceLock::new();
    let keys = KEYS.get_or_try_init(py, || -> PyResult<Vec<String>> {
        let cfg = TransferConfig::default();
        let json = py
            .detach(|| {
                let summary = Transfer::new(&cfg)?.summary();
                Ok::<_, melarm_sim::SimError>(serde_json::to_string(&summary))
            })
            .map_err(|e| crate::errors::sim_to_pyerr(py, e, cfg.goal))?
            .map_err(|e| {
                crate::errors::SimulationError::new_err(format!(
                    "cannot serialise the summary: {e}"
                ))
            })?;
        // Python's json keeps the order of the text, which is serde's:
        // the order of `TransferSummary`'s fields.
        let dict = py
            .import("json")?
            .call_method1("loads", (json,))?
            .cast_into::<PyDict>()?;
        dict.keys().extract()
    })?;
    Ok(keys.clone())
}

/// The one colour palette of melarm's figures, as a dict of dotted names
/// to ``"#rrggbb"``: ``right`` and ``left`` (the arms), ``law.<name>``
/// (the slave laws by their command-line names), ``goal.accepted`` and
/// ``goal.no_joint`` (the goal map), ``joint.1`` .. ``joint.7`` (a
/// binding joint), ``target.0`` .. (Fig 5's targets), ``phase.<code>``
/// (the background shade of each phase, by its code in
/// :func:`phase_names`) and ``scene.<name>`` (the 3D viewer's box, table,
/// torso and force arrow).
///
/// The same colours as the SVG figures of the ``melarm`` command line
/// (melarm-cli's ``palette``), in the same order.
#[pyfunction]
fn palette(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for (name, hex) in melarm_cli::palette::entries() {
        d.set_item(name, hex)?;
    }
    Ok(d)
}

/// Adds the functions above to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(log_columns, m)?)?;
    m.add_function(wrap_pyfunction!(summary_keys, m)?)?;
    m.add_function(wrap_pyfunction!(phase_names, m)?)?;
    m.add_function(wrap_pyfunction!(palette, m)?)?;
    Ok(())
}
