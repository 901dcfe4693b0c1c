//! `melarm.Arm`, `melarm.Pose` and `melarm.ForceEstimate`.

use melarm_core as core;
use melarm_core::batch::{self, BatchError, POSE_ROW};
use melarm_core::{ArmParams, Error, JointLimits, Joints, Side, Swivel, Target, Vec3};
use numpy::PyArrayDyn;
use numpy::prelude::*;
use pyo3::exceptions::PyValueError;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyFloat, PySlice, PyString, PyTuple, PyType};

use crate::convert::{
    BLOCK, Input, Mode, ModeArg, blocks, broadcast, drive_flat, drive_rows, exact, fixed, input,
    items, joints, mat3, nan_ok, new_array, one_fixed, one_out, out_array, out_one, put3, put7,
    rows_mut, same_word, vec3,
};
#[cfg(feature = "bench")]
use crate::convert::{Items, kernel_split};
use crate::errors::{self, At};

/// Parses `Arm.fk`'s `layout="rows" | "soa"`: whether it is the
/// structure-of-arrays layout.
fn parse_layout(layout: &Bound<'_, PyAny>) -> PyResult<bool> {
    let py = layout.py();
    match same_word(
        &layout.as_borrowed(),
        [intern!(py, "rows"), intern!(py, "soa")],
    ) {
        Some(k) => Ok(k == 1),
        None => match &*layout.cast::<PyString>()?.to_cow()? {
            "rows" => Ok(false),
            "soa" => Ok(true),
            other => Err(PyValueError::new_err(format!(
                "layout must be \"rows\" or \"soa\", got {other:?}"
            ))),
        },
    }
}

fn parse_side(side: &str) -> PyResult<Side> {
    match side {
        "right" => Ok(Side::Right),
        "left" => Ok(Side::Left),
        other => Err(PyValueError::new_err(format!(
            "side must be \"right\" or \"left\", got {other:?}"
        ))),
    }
}

fn side_name(side: Side) -> &'static str {
    match side {
        Side::Right => "right",
        Side::Left => "left",
    }
}

/// The `swivel=` argument: a float (radians), `"lowest"`,
/// `"lowest-feasible"` or `"nearest"` (which needs a `seed`; the seed is
/// filled in per item).
pub(crate) struct SwivelArg(Swivel);

impl<'a, 'py> FromPyObject<'a, 'py> for SwivelArg {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        const WHAT: &str =
            "swivel must be a float (radians), \"lowest\", \"lowest-feasible\" or \"nearest\"";
        let py = obj.py();
        // A float first: the common case, with no string work.
        if let Ok(f) = obj.cast_exact::<PyFloat>() {
            return SwivelArg::angle(py, f.value());
        }
        let words = [
            intern!(py, "lowest-feasible"),
            intern!(py, "lowest"),
            intern!(py, "nearest"),
        ];
        let word = match same_word(&obj, words) {
            Some(k) => Some(k),
            None => match obj.cast::<PyString>() {
                Ok(s) => match &*s.to_cow()? {
                    "lowest-feasible" => Some(0),
                    "lowest" => Some(1),
                    "nearest" => Some(2),
                    other => return Err(PyValueError::new_err(format!("{WHAT}, got {other:?}"))),
                },
                Err(_) => None,
            },
        };
        match word {
            Some(0) => Ok(SwivelArg(Swivel::LOWEST_FEASIBLE)),
            Some(1) => Ok(SwivelArg(Swivel::Lowest)),
            Some(_) => Ok(SwivelArg(Swivel::nearest(core::Joints::zeros()))),
            None => {
                let phi: f64 = obj.extract().map_err(|_| {
                    PyValueError::new_err(format!(
                        "{WHAT}, got {}",
                        obj.repr().map(|r| r.to_string()).unwrap_or_default()
                    ))
                })?;
                SwivelArg::angle(py, phi)
            }
        }
    }
}

impl SwivelArg {
    /// A swivel angle (radians), checked as the core checks it: its errors
    /// raised as the core's, NonFiniteError for a NaN or an infinity,
    /// InvalidParameterError beyond +/-1e6 rad.
    fn angle(py: Python<'_>, phi: f64) -> PyResult<Self> {
        if !phi.is_finite() || phi.abs() > core::MAX_SWIVEL {
            let e = if phi.is_finite() {
                core::Error::InvalidParameter {
                    name: "swivel",
                    value: phi,
                    reason: "must lie within +/-1e6 rad (the angle is taken modulo 2 pi)",
                }
            } else {
                core::Error::NonFinite { what: "swivel" }
            };
            return Err(errors::to_pyerr(py, e, At::SINGLE));
        }
        Ok(SwivelArg(if phi == 0.0 {
            Swivel::Lowest
        } else {
            Swivel::Angle(phi)
        }))
    }
}

fn check_margin(margin: f64) -> PyResult<()> {
    if margin.is_finite() && margin >= 0.0 {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "margin must be finite and not negative (radians), got {}",
            core::Short(margin)
        )))
    }
}

fn parse_target(target: &str) -> PyResult<Target> {
    match target {
        "hand" => Ok(Target::Hand),
        "wrist" => Ok(Target::Wrist),
        other => Err(PyValueError::new_err(format!(
            "target must be \"hand\" or \"wrist\", got {other:?}"
        ))),
    }
}

/// The `target=` argument of `Arm.ik`, parsed by `parse_target` (an
/// interned word first, `same_word`).
pub(crate) struct TargetArg(Target);

impl<'a, 'py> FromPyObject<'a, 'py> for TargetArg {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let py = obj.py();
        match same_word(&obj, [intern!(py, "hand"), intern!(py, "wrist")]) {
            Some(0) => Ok(TargetArg(Target::Hand)),
            Some(_) => Ok(TargetArg(Target::Wrist)),
            // Not a word: the error of `parse_target` (or a TypeError).
            None => Ok(TargetArg(parse_target(&obj.cast::<PyString>()?.to_cow()?)?)),
        }
    }
}

/// The `limits=` argument: absent (Table 1), `None` (no limits) or an array.
pub(crate) enum LimitsArg {
    /// Table 1's ranges.
    Table1,
    /// No limits.
    Off,
    /// A `(7, 2)` array of `[lower, upper]` rows.
    Given(Py<PyAny>),
}

impl<'a, 'py> FromPyObject<'a, 'py> for LimitsArg {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if obj.is_none() {
            Ok(LimitsArg::Off)
        } else {
            Ok(LimitsArg::Given(obj.to_owned().unbind()))
        }
    }
}

/// A MELARM arm: the Table 1 model of the 1974 paper, or a variant of it.
///
/// ``Arm(side="right")`` is Table 1's arm (lengths 0.630, 0.550, 0.300 m;
/// masses 81, 18, 3 kg; centres of gravity at mid-link; Table 1's joint
/// ranges and rates; standard gravity). ``side="left"`` is its mirror image
/// across the sagittal plane, in its own shoulder frame S' (parallel to S).
///
/// Keyword overrides: ``lengths=(l1, l2, l3)`` (m), ``masses=(m1, m2, m3)``
/// (kg), ``com_ratios=(lam1, lam2, lam3)`` (centre of gravity as a fraction
/// of each link from its proximal joint), ``limits=`` a (7, 2) array of
/// ``[lower, upper]`` radians, or ``None`` for no limits, ``rates=`` (7,)
/// rad/s, ``gravity=`` m/s^2 along -k. Lengths must lie in (0, 1e6] m,
/// masses in [0, 1e9] kg and gravity in [0, 1e3] m/s^2 (bounds far beyond
/// any real arm, so that no torque or energy of the model can overflow);
/// anything else raises ``InvalidParameterError`` naming the parameter.
///
/// Frames: the shoulder frame has i to the robot's right, j forward, k up;
/// with all angles zero the arm hangs straight down. Units are SI and
/// radians; every array is float64.
///
/// ``Arm.from_urdf(path, base=None, tip=None)`` loads any
/// spherical-revolute-spherical arm (the KUKA iiwa, ...) from a URDF file:
/// a chain arm (``is_chain``) whose results are in the URDF base link's
/// frame and angles the URDF's; the IK methods not yet generalised to it
/// raise ``ChainUnsupportedError`` (a ``NotImplementedError``).
///
/// Every method takes one item or a batch: ``q`` of shape (7,) or (..., 7),
/// points (3,) or (..., 3), rotations (3, 3) or (..., 3, 3); the result has
/// the same leading shape. With two array arguments the leading shapes must
/// be equal, or one of them a single item (it is then used for every item).
/// Batches run with the GIL released, and those of more than 16,384 items
/// are split over threads (at most ``MELARM_NUM_THREADS``, read once, by
/// default the number of CPUs; ``MELARM_NUM_THREADS=1`` turns this off);
/// results are identical either way. Do not write to an input array from
/// another thread while a call reads it.
///
/// ``errors="raise"`` (default) raises on the first failing item, naming
/// its flat index (``exc.index``); ``errors="nan"`` fills the failing items'
/// outputs with NaN instead (non-finite inputs then give NaN outputs too).
/// Wrong shapes and non-numeric dtypes always raise ``ValueError``.
///
/// Raises:
///     InvalidParameterError: a parameter is out of its domain.
///     ValueError: ``side`` is not "right" or "left"; a wrong shape.
#[pyclass(frozen, eq, module = "melarm", name = "Arm")]
#[derive(Clone, Copy, PartialEq)]
pub(crate) struct PyArm {
    arm: core::Arm,
    /// The chain a chain arm (``Arm.from_urdf``) was built from, for
    /// pickling it; `None` for a MELARM-form arm.
    chain: Option<core::ChainSpec>,
}

/// The result of ``Arm.fk``: points (..., 3) in metres and rotations
/// (..., 3, 3), in the arm's shoulder frame; with ``layout="soa"``, a
/// batch's points are (3, ...) and its rotations (3, 3, ...).
///
/// Attributes:
///     elbow: the elbow point P_e.
///     wrist: the wrist point P_w.
///     hand: the prehension point P_h.
///     elbow_rotation: C_e = Cx(t1) Cy(t2) Cz(t3), the upper arm's frame.
///     wrist_rotation: C_w = C_e Cx(t4), the forearm's frame.
///     hand_rotation: C_h = C_w Cz(t5) Cy(t6) Cx(t7), the hand's frame K
///         (columns: the hand's x, y, z axes).
///
/// Each attribute is a C-contiguous, writable float64 array, not a view of
/// the input nor of another attribute (no two share an element); reading
/// it twice gives the same array. A single pose makes each array when it
/// is first read, so that ``arm.fk(q)`` itself only computes. A batch's six
/// arrays are the six parts of one allocation (each array a view of its
/// own part), freed when none of them is referenced any more: to keep one
/// of them alone, copy it (``pose.hand.copy()``).
#[pyclass(frozen, module = "melarm", name = "Pose")]
pub(crate) struct PyPose {
    /// The numbers the arrays are made from.
    data: PoseData,
    /// elbow, wrist, hand, C_e, C_w, C_h: each array made once and then
    /// kept (a field read twice is the same array, and writing to it
    /// sticks).
    fields: [PyOnceLock<Py<PyArrayDyn<f64>>>; 6],
}

/// What a [`PyPose`]'s arrays are made from.
// The single pose inline on purpose: a single `fk` allocates nothing but
// the Python object.
#[allow(clippy::large_enum_variant)]
enum PoseData {
    /// One pose, as the core computed it.
    One(core::Pose),
    /// A batch of leading shape `lead`, whose six arrays (views of the six
    /// parts of one buffer) are made with it.
    Many { lead: Vec<usize> },
}

/// Values `AT..AT + W` of each row into `dst`.
#[inline(always)]
fn column<const W: usize, const AT: usize>(dst: &mut [[f64; W]], rows: &[[f64; POSE_ROW]]) {
    for (d, row) in dst.iter_mut().zip(rows) {
        *d = std::array::from_fn(|k| row[AT + k]);
    }
}

impl PyPose {
    /// One pose; its arrays come when read.
    fn one(pose: core::Pose) -> Self {
        PyPose {
            data: PoseData::One(pose),
            fields: std::array::from_fn(|_| PyOnceLock::new()),
        }
    }

    /// A batch of poses from its six arrays (field order).
    fn many(py: Python<'_>, lead: Vec<usize>, arrays: [Bound<'_, PyArrayDyn<f64>>; 6]) -> Self {
        let fields: [PyOnceLock<Py<PyArrayDyn<f64>>>; 6] =
            std::array::from_fn(|_| PyOnceLock::new());
        for (f, a) in fields.iter().zip(arrays) {
            // Fresh cells: `set` cannot fail.
            let _ = f.set(py, a.unbind());
        }
        PyPose {
            data: PoseData::Many { lead },
            fields,
        }
    }

    /// Field `k` (elbow, wrist, hand, C_e, C_w, C_h), made on first read.
    fn field<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let item: &[usize] = if k < 3 { &[3] } else { &[3, 3] };
        let a = self.fields[k].get_or_try_init(py, || {
            let a = match &self.data {
                PoseData::One(p) => match k {
                    0 => out_one(py, item, p.elbow.as_slice()),
                    1 => out_one(py, item, p.wrist.as_slice()),
                    2 => out_one(py, item, p.hand.as_slice()),
                    _ => {
                        let m = [&p.elbow_rotation, &p.wrist_rotation, &p.hand_rotation][k - 3];
                        // Row-major, as numpy lays out (3, 3) (nalgebra
                        // stores columns).
                        let v: [f64; 9] = std::array::from_fn(|i| m[(i / 3, i % 3)]);
                        out_one(py, item, &v)
                    }
                },
                // A batch is made with all six arrays.
                PoseData::Many { .. } => Err(PyValueError::new_err(
                    "internal error: a pose without its arrays",
                )),
            };
            Ok::<_, PyErr>(a?.unbind())
        })?;
        Ok(a.bind(py).clone())
    }
}

/// `Arm.fk`'s batch in the row layout: the six arrays laid end to end in
/// one buffer, each the part of one field.
fn fk_rows<'py>(
    arm: &core::Arm,
    py: Python<'py>,
    m: Mode,
    lead: &[usize],
    qf: crate::convert::Flat<'_, 7>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let n: usize = lead.iter().product();
    // The six arrays laid end to end in one buffer (one allocation,
    // nothing zeroed first), each array a view of its own part. The core
    // writes BLOCK rows on the stack, scattered from there into the six
    // parts: each value is written once, in place.
    new_array(py, &[POSE_ROW * n], &[], |buf| {
        let (e, rest) = buf.split_at_mut(3 * n);
        let (w, rest) = rest.split_at_mut(3 * n);
        let (h, rest) = rest.split_at_mut(3 * n);
        let (ce, rest) = rest.split_at_mut(9 * n);
        let (cw, ch) = rest.split_at_mut(9 * n);
        drive_flat(
            py,
            lead,
            m,
            [e, w, h, ce, cw, ch],
            [3, 3, 3, 9, 9, 9],
            |base, [e, w, h, ce, cw, ch]| {
                let (e, w, h) = (rows_mut::<3>(e), rows_mut::<3>(w), rows_mut::<3>(h));
                let (ce, cw, ch) = (rows_mut::<9>(ce), rows_mut::<9>(cw), rows_mut::<9>(ch));
                let mut rows = [[0.0; POSE_ROW]; BLOCK];
                let mut first: Option<BatchError> = None;
                for start in (0..e.len()).step_by(BLOCK) {
                    let len = BLOCK.min(e.len() - start);
                    let r = batch::fk_into(arm, qf.range(base + start, len), &mut rows[..len]);
                    if let Err(err) = r
                        && first.is_none()
                    {
                        first = Some(BatchError {
                            index: start + err.index,
                            error: err.error,
                        });
                    }
                    // Field by field: six sequential streams out of L1.
                    let (rows, at) = (&rows[..len], start..start + len);
                    column::<3, 0>(&mut e[at.clone()], rows);
                    column::<3, 3>(&mut w[at.clone()], rows);
                    column::<3, 6>(&mut h[at.clone()], rows);
                    column::<9, 9>(&mut ce[at.clone()], rows);
                    column::<9, 18>(&mut cw[at.clone()], rows);
                    column::<9, 27>(&mut ch[at], rows);
                }
                first.map_or(Ok(()), Err)
            },
        )
    })
}

/// A pose of NaN (a failed single `fk` under `errors="nan"`).
fn nan_pose() -> core::Pose {
    let v = Vec3::repeat(f64::NAN);
    let m = core::Mat3::repeat(f64::NAN);
    core::Pose {
        elbow_rotation: m,
        wrist_rotation: m,
        hand_rotation: m,
        elbow: v,
        wrist: v,
        hand: v,
    }
}

#[pymethods]
impl PyPose {
    /// The elbow point P_e, (..., 3), metres.
    #[getter]
    fn elbow<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.field(py, 0)
    }

    /// The wrist point P_w, (..., 3), metres.
    #[getter]
    fn wrist<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.field(py, 1)
    }

    /// The prehension point P_h, (..., 3), metres.
    #[getter]
    fn hand<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.field(py, 2)
    }

    /// C_e, (..., 3, 3).
    #[getter]
    fn elbow_rotation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.field(py, 3)
    }

    /// C_w, (..., 3, 3).
    #[getter]
    fn wrist_rotation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.field(py, 4)
    }

    /// C_h (the hand rotation K), (..., 3, 3).
    #[getter]
    fn hand_rotation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.field(py, 5)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        match &self.data {
            PoseData::One(_) => Ok(format!(
                "Pose(elbow={}, wrist={}, hand={}, ...)",
                self.field(py, 0)?.repr()?,
                self.field(py, 1)?.repr()?,
                self.field(py, 2)?.repr()?
            )),
            PoseData::Many { lead, .. } => Ok(format!("Pose(<batch of shape {lead:?}>)")),
        }
    }
}

/// The result of ``Arm.estimate_force(..., return_info=True)``.
///
/// Attributes:
///     force: the hand force, (..., 3), newtons, in the shoulder frame.
///     condition: 2-norm condition number of the Jacobian (>= 1), float or
///         (...,) array; above about 1e3 treat the estimate with suspicion.
///     residual: norm of the least-squares residual, N m: torque that no
///         force at the hand explains; float or (...,) array.
#[pyclass(frozen, module = "melarm", name = "ForceEstimate")]
pub(crate) struct PyForceEstimate {
    /// Hand force, (..., 3), newtons.
    #[pyo3(get)]
    force: Py<PyArrayDyn<f64>>,
    /// Condition number of J, float or (...,).
    #[pyo3(get)]
    condition: Py<PyAny>,
    /// Least-squares residual norm, N m, float or (...,).
    #[pyo3(get)]
    residual: Py<PyAny>,
}

#[pymethods]
impl PyForceEstimate {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "ForceEstimate(force={}, condition={}, residual={})",
            self.force.bind(py).repr()?,
            self.condition.bind(py).repr()?,
            self.residual.bind(py).repr()?
        ))
    }
}

/// One float per item: a Python float for a single item, else an array.
fn out_scalars<'py>(
    py: Python<'py>,
    lead: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    if lead.is_empty() {
        Ok(data[0].into_pyobject(py)?.into_any())
    } else {
        Ok(out_array(py, lead, &[], data)?.into_any())
    }
}

impl PyArm {
    /// The core model.
    pub(crate) fn core(&self) -> core::Arm {
        self.arm
    }

    /// The `q` argument: one posture or a batch.
    fn q_input<'py>(q: &Bound<'py, PyAny>) -> PyResult<Input<'py, 7>> {
        input::<7>(q, "q", &[7])
    }
}

#[pymethods]
impl PyArm {
    #[new]
    #[pyo3(signature = (side = "right", *, lengths = None, masses = None, com_ratios = None, limits = LimitsArg::Table1, rates = None, gravity = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        side: &str,
        lengths: Option<Bound<'_, PyAny>>,
        masses: Option<Bound<'_, PyAny>>,
        com_ratios: Option<Bound<'_, PyAny>>,
        limits: LimitsArg,
        rates: Option<Bound<'_, PyAny>>,
        gravity: Option<f64>,
    ) -> PyResult<Self> {
        let mut p = ArmParams::melarm(parse_side(side)?);
        if let Some(v) = lengths {
            p.lengths = fixed::<3>(&v, "lengths")?;
        }
        if let Some(v) = masses {
            p.masses = fixed::<3>(&v, "masses")?;
        }
        if let Some(v) = com_ratios {
            p.com_ratios = fixed::<3>(&v, "com_ratios")?;
        }
        if let Some(v) = rates {
            p.rates = fixed::<7>(&v, "rates")?;
        }
        if let Some(g) = gravity {
            p.gravity = g;
        }
        p.limits = match limits {
            LimitsArg::Table1 => Some(JointLimits::MELARM),
            LimitsArg::Off => None,
            LimitsArg::Given(obj) => {
                let it = items(obj.bind(py), "limits", &[7, 2])?;
                if !it.single() {
                    return Err(PyValueError::new_err(format!(
                        "limits must have shape (7, 2), got a batch of shape {:?}",
                        it.lead
                    )));
                }
                let d = it.data();
                let mut l = JointLimits {
                    lower: [0.0; 7],
                    upper: [0.0; 7],
                };
                for j in 0..7 {
                    l.lower[j] = d[2 * j];
                    l.upper[j] = d[2 * j + 1];
                }
                Some(l)
            }
        };
        let arm = core::Arm::new(p).map_err(|e| errors::to_pyerr(py, e, At::SINGLE))?;
        Ok(PyArm { arm, chain: None })
    }

    /// The arm of a URDF file: the seven-joint chain from link ``base``
    /// (default: the root link) to link ``tip`` (default: the one leaf
    /// below the base), in gravity ``gravity`` (m/s^2, along -z of the
    /// base link's frame; URDF has none). Every result of the arm is in the
    /// base link's frame, its tool point and frame (``Pose.hand``,
    /// ``Pose.hand_rotation``) the tip link's; its angles are the URDF's
    /// joint angles.
    ///
    /// The chain must be spherical-revolute-spherical (S-R-S: the KUKA
    /// iiwa, the DLR LWR, MELARM): fixed joints on it are folded in, the
    /// masses of links fixed to a moving body are merged into it, links
    /// beyond a moving joint off the chain are not part of the arm. The
    /// joints are all ``revolute`` (the arm has their limits) or all
    /// ``continuous`` (no limits), each with a velocity limit (the rates).
    /// melarm's own export of one arm, from ``right_shoulder`` to
    /// ``right_hand``, loads back as exactly ``Arm("right")``; another arm
    /// comes back as a chain arm (``is_chain``), for which the IK methods
    /// that are not yet generalised raise ``ChainUnsupportedError``.
    ///
    /// Raises:
    ///     FileNotFoundError, OSError: the file cannot be read.
    ///     NotSrsError: the arm is not S-R-S (names the two joints).
    ///     UrdfError: anything else that is wrong with the file.
    #[classmethod]
    #[pyo3(
        signature = (path, base = None, tip = None, gravity = core::STANDARD_GRAVITY),
        text_signature = "($cls, path, base=None, tip=None, gravity=9.80665)"
    )]
    fn from_urdf(
        _cls: &Bound<'_, PyType>,
        py: Python<'_>,
        path: std::path::PathBuf,
        base: Option<String>,
        tip: Option<String>,
        gravity: f64,
    ) -> PyResult<PyArm> {
        let opts = melarm_urdf::UrdfOptions { base, tip, gravity };
        let loaded = py
            .detach(|| melarm_urdf::load_urdf(&path, &opts))
            .map_err(|e| errors::urdf_to_pyerr(py, e, &path))?;
        let arm = loaded.arm;
        Ok(PyArm {
            arm,
            chain: arm.is_chain().then_some(loaded.chain),
        })
    }

    /// Whether the arm was built from a chain of joints (``from_urdf``)
    /// rather than in MELARM's form (Table 1's chain with its own
    /// lengths and masses).
    #[getter]
    fn is_chain(&self) -> bool {
        self.arm.is_chain()
    }

    /// For a chain arm, the largest distance (m) between the chain's points
    /// (tool, joint axes, centres of gravity) and those of the exact S-R-S
    /// arm it is solved as, over a few check postures; 0.0 otherwise.
    #[getter]
    fn chain_residual(&self) -> f64 {
        self.arm.chain_residual()
    }

    /// ``"right"`` or ``"left"``.
    #[getter]
    fn side(&self) -> &'static str {
        side_name(self.arm.side())
    }

    /// ``(l1, l2, l3)``: upper arm, forearm, hand (wrist to prehension
    /// point), metres. For a chain arm (``from_urdf``): shoulder to elbow,
    /// elbow to wrist and wrist to the tool point.
    #[getter]
    fn lengths(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.arm.lengths();
        (a, b, c)
    }

    /// ``(m1, m2, m3)``: upper arm, forearm and hand masses, kilograms. For
    /// a chain arm: the totals of the bodies moved by joints 1-3, 4 and 5-7.
    #[getter]
    fn masses(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.arm.masses();
        (a, b, c)
    }

    /// ``(lam1, lam2, lam3)``: each link's centre of gravity as a fraction of
    /// its length from its proximal joint. For a chain arm: where each
    /// total's centre of gravity projects onto its link (it may lie outside
    /// [0, 1]; the statics use the bodies themselves).
    #[getter]
    fn com_ratios(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.arm.com_ratios();
        (a, b, c)
    }

    /// Joint limits as a new (7, 2) array of ``[lower, upper]`` radians, or
    /// ``None`` for an arm without limits.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        match self.arm.limits() {
            None => Ok(None),
            Some(l) => {
                let mut d = Vec::with_capacity(14);
                for j in 0..7 {
                    d.push(l.lower[j]);
                    d.push(l.upper[j]);
                }
                Ok(Some(out_array(py, &[], &[7, 2], d)?))
            }
        }
    }

    /// Largest joint rates as a new (7,) array, rad/s (Table 1).
    #[getter]
    fn rates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out_array(py, &[], &[7], self.arm.rates().to_vec())
    }

    /// Magnitude of gravity along -k, m/s^2.
    #[getter]
    fn gravity(&self) -> f64 {
        self.arm.gravity()
    }

    /// The same arm with the other side: ``"right"`` or ``"left"``.
    fn with_side(&self, side: &str) -> PyResult<PyArm> {
        Ok(PyArm {
            arm: self.arm.with_side(parse_side(side)?),
            chain: self.chain,
        })
    }

    /// The same arm without joint limits.
    fn without_limits(&self) -> PyArm {
        PyArm {
            arm: self.arm.without_limits(),
            chain: self.chain,
        }
    }

    fn __repr__(&self) -> String {
        let p = self.arm.params();
        let lim = if p.limits.is_none() {
            ", limits=None"
        } else if p.limits == Some(JointLimits::MELARM) {
            ""
        } else {
            ", limits=<custom>"
        };
        let t = |v: [f64; 3]| format!("({:?}, {:?}, {:?})", v[0], v[1], v[2]);
        if self.arm.is_chain() {
            let lim = if p.limits.is_none() {
                ", limits=None"
            } else {
                ""
            };
            return format!(
                "Arm(<chain>, side={:?}, lengths={}, masses={}, chain_residual={:?}{lim})",
                side_name(p.side),
                t(p.lengths),
                t(p.masses),
                self.arm.chain_residual()
            );
        }
        format!(
            "Arm(side={:?}, lengths={}, masses={}, com_ratios={}{lim})",
            side_name(p.side),
            t(p.lengths),
            t(p.masses),
            t(p.com_ratios)
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        // Rebuilt through the module's `_arm_from_state` (positional state).
        let py = slf.py();
        let me = slf.get();
        if let Some(spec) = &me.chain {
            // A chain arm: its chain, rebuilt through `Arm::from_chain`.
            let f = py.import("melarm._melarm")?.getattr("_arm_from_chain")?;
            let state = (
                me.side(),
                me.arm.limits().is_some(),
                spec.limited,
                chain_values(spec),
            );
            return PyTuple::new(py, [f, state.into_pyobject(py)?.into_any()]);
        }
        let f = py.import("melarm._melarm")?.getattr("_arm_from_state")?;
        let state = (
            me.side(),
            me.lengths(),
            me.masses(),
            me.com_ratios(),
            me.limits(py)?,
            me.rates(py)?,
            me.gravity(),
        );
        PyTuple::new(py, [f, state.into_pyobject(py)?.into_any()])
    }

    /// Forward kinematics (Eqs 1-6): the ``Pose`` for joint angles ``q``
    /// ((7,) or (..., 7), radians). Joint limits are not checked.
    ///
    /// ``layout`` lays out a batch's arrays: ``"rows"`` (the default) puts
    /// the batch axes first, ``pose.hand`` (..., 3) and ``pose.hand_rotation``
    /// (..., 3, 3); ``"soa"`` (structure of arrays) puts them last,
    /// ``pose.hand`` (3, ...) and ``pose.hand_rotation`` (3, 3, ...), so each
    /// coordinate of every posture is one contiguous array (``pose.hand[0]``
    /// holds every x), the rows' numbers transposed, bit for bit
    /// (``np.moveaxis(soa.hand, 0, -1)`` equals ``rows.hand``). A single
    /// posture's arrays are the same either way.
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` holds NaN or infinity (``errors="raise"``).
    ///     ValueError: ``layout`` is neither ``"rows"`` nor ``"soa"``.
    #[pyo3(
        signature = (q, *, errors = ModeArg::RAISE, layout = None),
        text_signature = "($self, q, *, errors=\"raise\", layout=\"rows\")"
    )]
    fn fk(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        errors: ModeArg,
        layout: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyPose> {
        let m = errors.0;
        let soa = match layout {
            None => false,
            Some(l) => parse_layout(l)?,
        };
        let q = Self::q_input(q)?;
        let arm = &self.arm;
        if let Input::One(q) = q {
            // The numbers of `fk_into` (its row is this call's pose).
            return match core::fk(arm, &Joints::from(q)) {
                Ok(p) => Ok(PyPose::one(p)),
                Err(e) if nan_ok(m, &e) => Ok(PyPose::one(nan_pose())),
                Err(e) => Err(errors::to_pyerr(py, e, At::SINGLE)),
            };
        }
        let (lead, qf) = (q.lead(), q.flat());
        let n: usize = lead.iter().product();
        let buffer = if soa {
            // The 36 columns of `fk_into_soa`, laid end to end: each
            // thread's share of the batch is one `fk_into_columns` call,
            // whose kernel stores its result vectors straight into them.
            new_array(py, &[POSE_ROW * n], &[], |buf| {
                let mut rest = buf;
                let columns: [&mut [f64]; POSE_ROW] = std::array::from_fn(|_| {
                    let (c, tail) = std::mem::take(&mut rest).split_at_mut(n);
                    rest = tail;
                    c
                });
                drive_flat(py, lead, m, columns, [1; POSE_ROW], |base, columns| {
                    let len = columns[0].len();
                    batch::fk_into_columns(arm, qf.range(base, len), columns)
                })
            })?
        } else {
            fk_rows(arm, py, m, lead, qf)?
        };
        let part = |k: usize| -> PyResult<Bound<'_, PyArrayDyn<f64>>> {
            let (at, item): (usize, &[usize]) = if k < 3 {
                (3 * k, &[3])
            } else {
                (9 * k - 18, &[3, 3])
            };
            let width: usize = item.iter().product();
            let shape: Vec<usize> = if soa {
                item.iter().chain(lead).copied().collect()
            } else {
                lead.iter().chain(item).copied().collect()
            };
            let slice = PySlice::new(py, (at * n) as isize, ((at + width) * n) as isize, 1);
            Ok(buffer
                .get_item(slice)?
                .call_method1(intern!(py, "reshape"), (PyTuple::new(py, shape)?,))?
                .cast_into::<PyArrayDyn<f64>>()?)
        };
        let arrays = [part(0)?, part(1)?, part(2)?, part(3)?, part(4)?, part(5)?];
        Ok(PyPose::many(py, lead.to_vec(), arrays))
    }

    /// Joints t1..t4 that put the wrist at ``wrist`` ((3,) or (..., 3), m),
    /// as (..., 4) radians (Eqs 7-8 and the swivel family).
    ///
    /// ``swivel=0.0`` is the paper's lowest elbow; a float turns the elbow
    /// about the shoulder-wrist line by that angle (radians, at most 1e6
    /// in magnitude: the angle is taken modulo 2 pi, and beyond that its
    /// remainder means little);
    /// ``"lowest-feasible"`` is the minimum-potential-energy posture with
    /// t1..t4 within the limits, exact (the closed-form feasible swivel
    /// set: an arc of any width is found). ``"nearest"`` needs a hand
    /// rotation and a seed: use ``ik``.
    ///
    /// Raises:
    ///     UnreachableError: the wrist is out of reach.
    ///     JointLimitError: no solution within the limits.
    ///     SingularityError: the wrist is at the shoulder.
    ///     NonFiniteError: ``wrist`` or ``swivel`` holds NaN or infinity.
    ///     InvalidParameterError: ``abs(swivel) > 1e6``.
    #[pyo3(
        signature = (wrist, swivel = SwivelArg(Swivel::Lowest), *, errors = ModeArg::RAISE),
        text_signature = "($self, wrist, swivel=0.0, *, errors=\"raise\")"
    )]
    fn ik_wrist<'py>(
        &self,
        py: Python<'py>,
        wrist: &Bound<'py, PyAny>,
        swivel: SwivelArg,
        errors: ModeArg,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = errors.0;
        let sw = swivel.0;
        if matches!(sw, Swivel::Nearest { .. }) {
            return Err(PyValueError::new_err(
                "swivel=\"nearest\" needs a hand rotation and a seed: use Arm.ik(..., swivel=\"nearest\", seed=q)",
            ));
        }
        let w = input::<3>(wrist, "wrist", &[3])?;
        let arm = &self.arm;
        if let Input::One(w) = w {
            let r = core::ik_wrist(arm, &Vec3::from(w), sw);
            return one_out(py, m, &[4], r.map(|s| s.angles.into()));
        }
        let (lead, rows) = (w.lead(), w.rows());
        new_array(py, lead, &[4], |out| {
            drive_rows(
                py,
                lead,
                m,
                [out],
                [4],
                |i| core::ik_wrist(arm, &vec3(rows.get(i)), sw),
                |r: Option<&core::WristSolution>, o| match r {
                    Some(r) => o[0].copy_from_slice(r.angles.as_slice()),
                    None => o[0].fill(f64::NAN),
                },
            )
        })
    }

    /// All seven joints, (..., 7) radians, for the prehension point (or,
    /// with ``target="wrist"``, the wrist) at ``position`` ((3,) or (..., 3),
    /// m) and the hand rotation ``rotation`` = K ((3, 3) or (..., 3, 3);
    /// columns: the hand's x, y, z axes). ``swivel`` is as for ``ik_wrist``,
    /// with all seven joints checked against the limits, and also
    /// ``"nearest"``: the solution within the limits nearest to ``seed``
    /// ((7,) or (..., 7) radians, broadcast against the targets) in joint
    /// distance, over every feasible swivel of both elbow branches (for
    /// following a path; see ``ik_path`` in Rust). ``margin`` (radians)
    /// keeps ``"lowest-feasible"`` that far inside every limit.
    ///
    /// Raises:
    ///     UnreachableError, JointLimitError, SingularityError,
    ///     NonFiniteError: as for ``ik_wrist``.
    ///     NotARotationError: ``rotation`` is not a proper rotation (1e-6).
    ///     ValueError: ``"nearest"`` without a seed, a seed with ``swivel``
    ///         other than ``"nearest"``, a negative margin.
    #[pyo3(
        signature = (position, rotation, target = TargetArg(Target::Hand), swivel = SwivelArg(Swivel::Lowest), *, seed = None, margin = 0.0, errors = ModeArg::RAISE),
        text_signature = "($self, position, rotation, target=\"hand\", swivel=0.0, *, seed=None, margin=0.0, errors=\"raise\")"
    )]
    #[allow(clippy::too_many_arguments)]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        target: TargetArg,
        swivel: SwivelArg,
        seed: Option<&Bound<'py, PyAny>>,
        margin: f64,
        errors: ModeArg,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = errors.0;
        let t = target.0;
        let mut sw = swivel.0;
        check_margin(margin)?;
        if margin > 0.0 {
            match sw {
                Swivel::LowestFeasible { .. } => sw = Swivel::LowestFeasible { margin },
                _ => {
                    return Err(PyValueError::new_err(
                        "margin applies to swivel=\"lowest-feasible\" only",
                    ));
                }
            }
        }
        let nearest = matches!(sw, Swivel::Nearest { .. });
        let arm = &self.arm;
        if !nearest && seed.is_none() {
            // One target as items of exactly their shapes: straight to the
            // core (what the general path below does for it, without its
            // batch bookkeeping).
            if let (Some(pv), Some(rv)) =
                (exact::<3>(position, &[3]), exact::<9>(rotation, &[3, 3]))
            {
                let r = core::ik(arm, t, &Vec3::from(pv), &mat3(&rv), sw);
                return one_out(py, m, &[7], r.map(|s| s.q.into()));
            }
        }
        let p = input::<3>(position, "position", &[3])?;
        let r = input::<9>(rotation, "rotation", &[3, 3])?;
        let mut lead = broadcast(p.lead(), "position", r.lead(), "rotation")?.to_vec();
        let s = match (nearest, seed) {
            (true, Some(q)) => {
                let s = input::<7>(q, "seed", &[7])?;
                let targets_single = lead.is_empty();
                if !(s.lead().is_empty() || s.lead() == lead.as_slice() || targets_single) {
                    return Err(PyValueError::new_err(format!(
                        "seed has batch shape {:?}, the targets {:?}: they must match, or one be a single item",
                        s.lead(),
                        lead
                    )));
                }
                if targets_single {
                    lead = s.lead().to_vec();
                }
                Some(s)
            }
            (true, None) => {
                return Err(PyValueError::new_err(
                    "swivel=\"nearest\" needs seed=q: the posture (7,) or (..., 7) to stay near",
                ));
            }
            (false, Some(_)) => {
                return Err(PyValueError::new_err("seed= goes with swivel=\"nearest\""));
            }
            (false, None) => None,
        };
        if lead.is_empty() {
            // One target (and seed): the core directly.
            let (Input::One(pv), Input::One(rv)) = (&p, &r) else {
                unreachable!("an empty batch shape means single items")
            };
            let sw = match &s {
                Some(Input::One(v)) => Swivel::nearest(Joints::from(*v)),
                Some(Input::Many(_)) => unreachable!("a batch seed makes a batch"),
                None => sw,
            };
            let r = core::ik(arm, t, &Vec3::from(*pv), &mat3(rv), sw);
            return one_out(py, m, &[7], r.map(|s| s.q.into()));
        }
        new_array(py, &lead, &[7], |out| match &s {
            // The seed changes per item: item by item.
            Some(s) => {
                let (pr, rr, sr) = (p.rows(), r.rows(), s.rows());
                drive_rows(
                    py,
                    &lead,
                    m,
                    [out],
                    [7],
                    |i| {
                        let sw = Swivel::nearest(joints(sr.get(i)));
                        core::ik(arm, t, &vec3(pr.get(i)), &mat3(rr.get(i)), sw)
                    },
                    |s: Option<&core::IkSolution>, o| put7(o[0], 0, s.map(|s| &s.q)),
                )
            }
            None => {
                let (pf, rf) = (p.flat(), r.flat());
                drive_flat(py, &lead, m, [out], [7], |base, [o]| {
                    if !pf.single() && !rf.single() {
                        let o = rows_mut::<7>(o);
                        let len = o.len();
                        return batch::ik_into(
                            arm,
                            t,
                            pf.range(base, len),
                            rf.range(base, len),
                            sw,
                            o,
                        );
                    }
                    let (pb, rb) = (pf.buffer(), rf.buffer());
                    blocks::<7>(base, o, |i, o| {
                        let len = o.len();
                        batch::ik_into(arm, t, pf.block(&pb, i, len), rf.block(&rb, i, len), sw, o)
                    })
                })
            }
        })
    }

    /// The exact set of swivel angles (radians) at which all seven joints
    /// are within their limits (shrunk by ``margin``, radians) for one
    /// target: a float64 array (k, 2) of closed arcs ``[start, end]``
    /// within ``[-pi, pi]``, sorted (an arc through ``+/-pi`` comes as two
    /// rows, one ending at ``pi`` and one starting at ``-pi``). Both elbow
    /// branches count: these are the swivels at which ``ik`` with a float
    /// ``swivel`` succeeds. The boundaries are closed-form roots of each
    /// limit, so an arc of any width is found. With ``rotation=None``,
    /// ``position`` is the wrist and only t1..t4 count.
    ///
    /// Raises:
    ///     UnreachableError, SingularityError, NonFiniteError,
    ///     NotARotationError: as for ``ik``.
    ///     ValueError: a batch (one target only), a negative margin.
    #[pyo3(signature = (position, rotation = None, target = "hand", *, margin = 0.0))]
    fn feasible_swivels<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: Option<&Bound<'py, PyAny>>,
        target: &str,
        margin: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let t = parse_target(target)?;
        let p = vec3(&one_fixed::<3>(position, "position", &[3])?);
        let r = match rotation {
            Some(r) => Some(mat3(&one_fixed::<9>(r, "rotation", &[3, 3])?)),
            None => None,
        };
        check_margin(margin)?;
        // Borrowed where the core put it: the sets are kilobytes, which a
        // move out of the `Result` would copy.
        let found = core::feasible_swivels(&self.arm, t, &p, r.as_ref(), margin);
        let sets = match &found {
            Ok(sets) => sets,
            Err(e) => return Err(errors::to_pyerr(py, *e, At::SINGLE)),
        };
        let arcs = sets.union.arcs();
        // On the stack: a set has at most MAX_ARCS arcs.
        let mut data = [0.0; 2 * core::MAX_ARCS];
        for (d, a) in data.chunks_exact_mut(2).zip(arcs) {
            d.copy_from_slice(&[a.start, a.end]);
        }
        let k = arcs.len().min(core::MAX_ARCS);
        out_one(py, &[k, 2], &data[..2 * k])
    }

    /// Every IK solution at one swivel angle ``swivel`` (radians) for one
    /// target: a float64 array (m, 7). The eight postures that put the hand
    /// at the same pose: both elbow branches ``(t3, t4)`` and
    /// ``(t3 + pi, -t4)``, each with the shoulder's second branch
    /// ``(t1 + pi, pi - t2, t3 + pi)`` and the wrist flip
    /// ``(t5 + pi, pi - t6, t7 + pi)``, angles in ``(-pi, pi]``, each checked
    /// by forward kinematics. ``within_limits=True`` keeps only those within
    /// the arm's limits (m may be 0).
    ///
    /// Raises:
    ///     UnreachableError, SingularityError, NonFiniteError,
    ///     NotARotationError: as for ``ik``.
    ///     InvalidParameterError: ``abs(swivel) > 1e6``.
    ///     ValueError: a batch (one target only).
    #[pyo3(signature = (position, rotation, target = "hand", swivel = 0.0, *, within_limits = false))]
    fn ik_all<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        target: &str,
        swivel: f64,
        within_limits: bool,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let t = parse_target(target)?;
        let p = vec3(&one_fixed::<3>(position, "position", &[3])?);
        let r = mat3(&one_fixed::<9>(rotation, "rotation", &[3, 3])?);
        // Borrowed where the core put it (no copy out of the `Result`).
        let found = core::ik_all(&self.arm, t, &p, &r, swivel);
        let all = match &found {
            Ok(all) => all,
            Err(e) => return Err(errors::to_pyerr(py, *e, At::SINGLE)),
        };
        // On the stack: at most eight solutions.
        let mut data = [0.0; 8 * 7];
        let mut k = 0;
        for c in all.as_slice() {
            if (!within_limits || c.within_limits) && k < 8 {
                data[7 * k..7 * k + 7].copy_from_slice(c.q.as_slice());
                k += 1;
            }
        }
        out_one(py, &[k, 7], &data[..7 * k])
    }

    /// Torques applied on the seven joints by gravity, (..., 7), N m
    /// (Eqs 12-18, paper sign: minus a rigid-body library's generalized
    /// gravity g(q); an actuator holding the arm supplies the opposite).
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` holds NaN or infinity.
    #[pyo3(
        signature = (q, *, errors = ModeArg::RAISE),
        text_signature = "($self, q, *, errors=\"raise\")"
    )]
    fn gravity_torques<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        errors: ModeArg,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = errors.0;
        let q = Self::q_input(q)?;
        let arm = &self.arm;
        if let Input::One(q) = q {
            let r = core::gravity_torques(arm, &Joints::from(q));
            return one_out(py, m, &[7], r.map(Into::into));
        }
        let (lead, qf) = (q.lead(), q.flat());
        new_array(py, lead, &[7], |o| {
            drive_flat(py, lead, m, [o], [7], |base, [o]| {
                let o = rows_mut::<7>(o);
                batch::gravity_torques_into(arm, qf.range(base, o.len()), o)
            })
        })
    }

    /// Potential energy of the links' weights relative to the shoulder
    /// height, joules: a float, or a (...,) array for a batch. The gravity
    /// torques are its negative gradient.
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` holds NaN or infinity.
    #[pyo3(
        signature = (q, *, errors = ModeArg::RAISE),
        text_signature = "($self, q, *, errors=\"raise\")"
    )]
    fn potential_energy<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        errors: ModeArg,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = errors.0;
        let q = Self::q_input(q)?;
        let arm = &self.arm;
        if let Input::One(q) = q {
            let v = match core::potential_energy(arm, &Joints::from(q)) {
                Ok(v) => v,
                Err(e) if nan_ok(m, &e) => f64::NAN,
                Err(e) => return Err(errors::to_pyerr(py, e, At::SINGLE)),
            };
            return Ok(v.into_pyobject(py)?.into_any());
        }
        let (lead, rows) = (q.lead(), q.rows());
        let out = new_array(py, lead, &[], |out| {
            drive_rows(
                py,
                lead,
                m,
                [out],
                [1],
                |i| core::potential_energy(arm, &joints(rows.get(i))),
                |v: Option<&f64>, o| o[0][0] = v.copied().unwrap_or(f64::NAN),
            )
        })?;
        Ok(out.into_any())
    }

    /// Torques on the seven joints from ``force`` ((3,) or (..., 3), N, in
    /// the shoulder frame) applied at the prehension point, (..., 7), N m
    /// (Eqs 19-25): ``J(q)^T F``.
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` or ``force`` holds NaN or infinity.
    #[pyo3(
        signature = (q, force, *, errors = ModeArg::RAISE),
        text_signature = "($self, q, force, *, errors=\"raise\")"
    )]
    fn external_torques<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        force: &Bound<'py, PyAny>,
        errors: ModeArg,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = errors.0;
        let q = Self::q_input(q)?;
        let f = input::<3>(force, "force", &[3])?;
        let arm = &self.arm;
        if let (Input::One(qv), Input::One(fv)) = (&q, &f) {
            let r = core::external_torques(arm, &Joints::from(*qv), &Vec3::from(*fv));
            return one_out(py, m, &[7], r.map(Into::into));
        }
        let lead = broadcast(q.lead(), "q", f.lead(), "force")?;
        let (qf, ff) = (q.flat(), f.flat());
        new_array(py, lead, &[7], |o| {
            drive_flat(py, lead, m, [o], [7], |base, [o]| {
                if !qf.single() && !ff.single() {
                    let o = rows_mut::<7>(o);
                    let len = o.len();
                    return batch::external_torques_into(
                        arm,
                        qf.range(base, len),
                        ff.range(base, len),
                        o,
                    );
                }
                // One side is a single item: repeated BLOCK rows at a time.
                let (qb, fb) = (qf.buffer(), ff.buffer());
                blocks::<7>(base, o, |i, o| {
                    let len = o.len();
                    batch::external_torques_into(
                        arm,
                        qf.block(&qb, i, len),
                        ff.block(&fb, i, len),
                        o,
                    )
                })
            })
        })
    }

    /// The linear Jacobian of the prehension point, ``dP_h/dq``, (..., 3, 7),
    /// in the shoulder frame.
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` holds NaN or infinity.
    #[pyo3(
        signature = (q, *, errors = ModeArg::RAISE),
        text_signature = "($self, q, *, errors=\"raise\")"
    )]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        errors: ModeArg,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = errors.0;
        let q = Self::q_input(q)?;
        let arm = &self.arm;
        if let Input::One(q) = q {
            // Row-major, as numpy lays out (3, 7): the transpose's
            // column-major storage.
            let r = core::jacobian(arm, &Joints::from(q)).map(|j| {
                let mut v = [0.0; 21];
                v.copy_from_slice(j.transpose().as_slice());
                v
            });
            return one_out(py, m, &[3, 7], r);
        }
        let (lead, qf) = (q.lead(), q.flat());
        new_array(py, lead, &[3, 7], |o| {
            drive_flat(py, lead, m, [o], [21], |base, [o]| {
                let o = rows_mut::<21>(o);
                batch::jacobian_into(arm, qf.range(base, o.len()), o)
            })
        })
    }

    /// The force on the hand, (..., 3) N in the shoulder frame, from measured
    /// joint torques ((7,) or (..., 7), N m, paper sign): gravity torques are
    /// subtracted and ``J^T F = tau - T_g`` is solved by least squares
    /// (Conclusion 2).
    ///
    /// With ``return_info=True`` the result is a ``ForceEstimate`` that also
    /// carries the Jacobian's condition number and the residual norm.
    ///
    /// Raises:
    ///     SingularityError: the Jacobian is rank deficient (condition number
    ///         above 1e12): the torques do not determine the force.
    ///     NonFiniteError: an input holds NaN or infinity.
    #[pyo3(
        signature = (q, measured_torques, *, return_info = false, errors = ModeArg::RAISE),
        text_signature = "($self, q, measured_torques, *, return_info=False, errors=\"raise\")"
    )]
    fn estimate_force<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        measured_torques: &Bound<'py, PyAny>,
        return_info: bool,
        errors: ModeArg,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = errors.0;
        let q = Self::q_input(q)?;
        let t = input::<7>(measured_torques, "measured_torques", &[7])?;
        let arm = &self.arm;
        if let (Input::One(qv), Input::One(tv)) = (&q, &t) {
            let (force, cond, res) =
                match core::estimate_force(arm, &Joints::from(*qv), &Joints::from(*tv)) {
                    Ok(r) => (r.force.into(), r.condition, r.residual),
                    Err(e) if nan_ok(m, &e) => ([f64::NAN; 3], f64::NAN, f64::NAN),
                    Err(e) => return Err(errors::to_pyerr(py, e, At::SINGLE)),
                };
            let f = out_one(py, &[3], &force)?;
            if !return_info {
                return Ok(f.into_any());
            }
            let info = PyForceEstimate {
                force: f.unbind(),
                condition: cond.into_pyobject(py)?.into_any().unbind(),
                residual: res.into_pyobject(py)?.into_any().unbind(),
            };
            return Ok(Bound::new(py, info)?.into_any());
        }
        let lead = broadcast(q.lead(), "q", t.lead(), "measured_torques")?;
        let n: usize = lead.iter().product();
        let mut cond = vec![0.0; if return_info { n } else { 0 }];
        let mut res = vec![0.0; if return_info { n } else { 0 }];
        let (qf, tf) = (q.flat(), t.flat());
        let f = new_array(py, lead, &[3], |force| {
            if !return_info {
                // The forces alone: the flat kernel, several postures a
                // SIMD vector.
                return drive_flat(py, lead, m, [force], [3], |base, [o]| {
                    if !qf.single() && !tf.single() {
                        let o = rows_mut::<3>(o);
                        let len = o.len();
                        return batch::estimate_force_into(
                            arm,
                            qf.range(base, len),
                            tf.range(base, len),
                            o,
                        );
                    }
                    // One side is a single item: repeated BLOCK rows at a time.
                    let (qb, tb) = (qf.buffer(), tf.buffer());
                    blocks::<3>(base, o, |i, o| {
                        let len = o.len();
                        batch::estimate_force_into(
                            arm,
                            qf.block(&qb, i, len),
                            tf.block(&tb, i, len),
                            o,
                        )
                    })
                });
            }
            // With the condition numbers and residuals: the whole estimates
            // from the lane-grouped batch, BLOCK items a call.
            drive_flat(
                py,
                lead,
                m,
                [force, &mut cond, &mut res],
                [3, 1, 1],
                |base, [o, c, r]| {
                    let (qb, tb) = (qf.buffer(), tf.buffer());
                    let mut first: Option<BatchError> = None;
                    let mut qs = [Joints::zeros(); BLOCK];
                    let mut ts = [Joints::zeros(); BLOCK];
                    let mut est = [Err(Error::NonFinite { what: "" }); BLOCK];
                    let len = c.len();
                    for start in (0..len).step_by(BLOCK) {
                        let k = BLOCK.min(len - start);
                        let (qrows, trows) = (
                            qf.block(&qb, base + start, k),
                            tf.block(&tb, base + start, k),
                        );
                        for j in 0..k {
                            qs[j] = Joints::from(qrows[j]);
                            ts[j] = Joints::from(trows[j]);
                        }
                        if let Err(error) =
                            batch::estimate_force_batch(arm, &qs[..k], &ts[..k], &mut est[..k])
                        {
                            return Err(BatchError {
                                index: start,
                                error,
                            });
                        }
                        for (j, e) in est[..k].iter().enumerate() {
                            let i = start + j;
                            put3(o, i, e.as_ref().ok().map(|e| &e.force));
                            match e {
                                Ok(e) => (c[i], r[i]) = (e.condition, e.residual),
                                Err(error) => {
                                    (c[i], r[i]) = (f64::NAN, f64::NAN);
                                    first.get_or_insert(BatchError {
                                        index: i,
                                        error: *error,
                                    });
                                }
                            }
                        }
                    }
                    first.map_or(Ok(()), Err)
                },
            )
        })?;
        if !return_info {
            return Ok(f.into_any());
        }
        let info = PyForceEstimate {
            force: f.unbind(),
            condition: out_scalars(py, lead, cond)?.unbind(),
            residual: out_scalars(py, lead, res)?.unbind(),
        };
        Ok(Bound::new(py, info)?.into_any())
    }

    /// Whether every joint of ``q`` is within the limits: a bool, or a
    /// (...,) bool array for a batch. Always true without limits; false for
    /// NaN or infinite angles. Never raises for the values themselves.
    fn within_limits<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = Self::q_input(q)?;
        let arm = &self.arm;
        if let Input::One(q) = q {
            let b = core::within_limits(arm, &Joints::from(q));
            return Ok(pyo3::types::PyBool::new(py, b).to_owned().into_any());
        }
        let lead = q.lead();
        let mut out = vec![false; lead.iter().product()];
        {
            let rows = q.rows();
            drive_rows(
                py,
                lead,
                Mode::Raise,
                [&mut out],
                [1],
                |i| Ok::<bool, Error>(core::within_limits(arm, &joints(rows.get(i)))),
                |b: Option<&bool>, o| o[0][0] = b.copied().unwrap_or(false),
            )?;
        }
        let a = numpy::ndarray::Array::from_shape_vec(numpy::IxDyn(lead), out)
            .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
        Ok(a.into_pyarray(py).into_any())
    }

    /// The floor of a single call's overhead, for the benchmarks (the cargo
    /// feature ``bench`` only): a method of ``gravity_torques``' signature
    /// that reads ``q`` as it does and returns ``None``, with no work. Its
    /// time is what calling a method of this class and reading one posture
    /// cost.
    #[cfg(feature = "bench")]
    #[pyo3(signature = (q, *, errors = ModeArg::RAISE))]
    fn _floor_call(&self, q: &Bound<'_, PyAny>, errors: ModeArg) -> PyResult<()> {
        let _ = (errors.0, &self.arm);
        std::hint::black_box(Self::q_input(q)?);
        Ok(())
    }

    /// [`Self::_floor_call`] that also returns a new (7,) array (a copy of
    /// ``q``), as ``gravity_torques`` returns its torques: the floor of a
    /// single call with an array result, numpy's allocation of it included.
    #[cfg(feature = "bench")]
    #[pyo3(signature = (q, *, errors = ModeArg::RAISE))]
    fn _floor_array<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        errors: ModeArg,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let _ = (errors.0, &self.arm);
        match Self::q_input(q)? {
            Input::One(v) => out_one(py, &[7], std::hint::black_box(&v)),
            Input::Many(_) => Err(PyValueError::new_err("one posture (7,) only")),
        }
    }
}

/// Rebuilds an `Arm` from `Arm.__reduce__`'s state (for pickle and copy).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _arm_from_state(
    py: Python<'_>,
    side: &str,
    lengths: Bound<'_, PyAny>,
    masses: Bound<'_, PyAny>,
    com_ratios: Bound<'_, PyAny>,
    limits: LimitsArg,
    rates: Bound<'_, PyAny>,
    gravity: f64,
) -> PyResult<PyArm> {
    PyArm::new(
        py,
        side,
        Some(lengths),
        Some(masses),
        Some(com_ratios),
        limits,
        Some(rates),
        Some(gravity),
    )
}

/// The numbers of a chain, for pickling: per joint the origin's rotation
/// (row by row) and translation, the axis, lower, upper, rate, mass and
/// centre of gravity; then the tip's rotation and translation, and gravity.
fn chain_values(spec: &core::ChainSpec) -> Vec<f64> {
    let mut v = Vec::with_capacity(CHAIN_VALUES);
    let frame = |v: &mut Vec<f64>, f: &core::Frame| {
        for r in 0..3 {
            for c in 0..3 {
                v.push(f.rotation[(r, c)]);
            }
        }
        v.extend_from_slice(f.translation.as_slice());
    };
    for j in &spec.joints {
        frame(&mut v, &j.origin);
        v.extend_from_slice(j.axis.as_slice());
        v.extend_from_slice(&[j.lower, j.upper, j.rate, j.mass]);
        v.extend_from_slice(j.com.as_slice());
    }
    frame(&mut v, &spec.tip);
    v.push(spec.gravity);
    v
}

/// How many numbers [`chain_values`] writes.
const CHAIN_VALUES: usize = 7 * 22 + 12 + 1;

/// Rebuilds a chain arm from `Arm.__reduce__`'s state (for pickle and copy).
#[pyfunction]
pub(crate) fn _arm_from_chain(
    py: Python<'_>,
    side: &str,
    limits: bool,
    spec_limited: bool,
    values: Vec<f64>,
) -> PyResult<PyArm> {
    if values.len() != CHAIN_VALUES {
        return Err(PyValueError::new_err(format!(
            "a chain has {CHAIN_VALUES} numbers, got {}",
            values.len()
        )));
    }
    let mut it = values.into_iter();
    let it = &mut it;
    // The length was checked: the iterator never runs dry.
    fn next(it: &mut impl Iterator<Item = f64>) -> f64 {
        it.next().unwrap_or(f64::NAN)
    }
    fn v3(it: &mut impl Iterator<Item = f64>) -> Vec3 {
        Vec3::new(next(it), next(it), next(it))
    }
    fn frame(it: &mut impl Iterator<Item = f64>) -> core::Frame {
        let r: [f64; 9] = std::array::from_fn(|_| next(it));
        core::Frame {
            rotation: core::Mat3::from_row_slice(&r),
            translation: v3(it),
        }
    }
    let mut spec = core::ChainSpec {
        limited: spec_limited,
        ..core::ChainSpec::default()
    };
    for j in &mut spec.joints {
        j.origin = frame(it);
        j.axis = v3(it);
        j.lower = next(it);
        j.upper = next(it);
        j.rate = next(it);
        j.mass = next(it);
        j.com = v3(it);
    }
    spec.tip = frame(it);
    spec.gravity = next(it);
    let mut arm = core::Arm::from_chain(&spec)
        .map_err(|e| errors::to_pyerr(py, e, At::SINGLE))?
        .with_side(parse_side(side)?);
    if !limits {
        arm = arm.without_limits();
    }
    Ok(PyArm {
        arm,
        chain: arm.is_chain().then_some(spec),
    })
}

/// Benchmark support (``benches/python_compare.py``), not part of the API
/// and only in builds with the cargo feature ``bench``:
/// the best of ``repeat`` wall times, in seconds, of the Rust code behind
/// ``Arm.<method>`` alone on the items of a batch, GIL released, outputs
/// allocated once outside the timing. By default the batch's kernel (the
/// flat ``melarm_core::batch::*_into`` function) over the method's thread split: the method's
/// batch time minus this is its Python overhead. With ``single=True``, what
/// a single call runs, once per item in one thread: the method's single
/// time minus this per item is its call overhead. ``method`` is ``"fk"``,
/// ``"gravity_torques"``, ``"jacobian"``, ``"potential_energy"``,
/// ``"external_torques"`` (``b``: the forces), ``"estimate_force"`` (``b``:
/// the torques), ``"ik"`` (``a`` the positions, ``b`` the rotations,
/// ``swivel`` and ``margin`` as for ``Arm.ik``, hand target;
/// ``swivel="nearest"`` takes the seeds as ``c`` and ``single=True``), and,
/// with ``single=True`` only (they have no batch), ``"ik_wrist"`` (``a``
/// the wrists, ``swivel``), ``"feasible_swivels"`` (``a``, ``b`` or
/// ``None``, ``margin``) and ``"ik_all"`` (``a``, ``b``, a float
/// ``swivel``); ``a``, ``b`` and ``c`` are batches of equal shape.
///
/// Raises:
///     ValueError: an unknown method, shapes that do not fit it,
///         ``swivel="nearest"`` without seeds or not single, a batch of a
///         method that has none.
#[cfg(feature = "bench")]
#[pyfunction]
#[pyo3(
    signature = (arm, method, a, b = None, c = None, *, swivel = SwivelArg(Swivel::Lowest), margin = 0.0, repeat = 5, single = false),
    text_signature = "(arm, method, a, b=None, c=None, *, swivel=0.0, margin=0.0, repeat=5, single=False)"
)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _kernel_seconds(
    py: Python<'_>,
    arm: &Bound<'_, PyArm>,
    method: &str,
    a: &Bound<'_, PyAny>,
    b: Option<&Bound<'_, PyAny>>,
    c: Option<&Bound<'_, PyAny>>,
    swivel: SwivelArg,
    margin: f64,
    repeat: usize,
    single: bool,
) -> PyResult<f64> {
    let arm = &arm.get().arm;
    let (x, y, seeds, sw) = kernel_items(method, a, b, c, swivel.0, margin, single)?;
    // The potential energy has no flat kernel: item by item either way.
    let single = single || method == "potential_energy";
    let n = x.n;
    let xd = x.data();
    let yd = y.as_ref().map(|y| y.data());
    let sd = seeds.as_ref().map_or(&[][..], |s| s.data());
    let width = match method {
        "fk" => POSE_ROW,
        "jacobian" => 21,
        "estimate_force" => 3,
        _ => 7,
    };
    let mut out = if single {
        Vec::new()
    } else {
        vec![0.0; width * n]
    };
    Ok(py.detach(|| {
        (0..repeat.max(1))
            .map(|_| {
                let t0 = std::time::Instant::now();
                if single {
                    single_calls(arm, method, n, sw, margin, xd, yd, sd);
                } else {
                    std::hint::black_box(batch_kernels(arm, method, n, sw, xd, yd, &mut out));
                }
                t0.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    }))
}

/// `_kernel_seconds`' inputs, checked against its method: `a`, `b` (where
/// the method takes it) and the seeds `c` (with `swivel="nearest"` only)
/// as batches of one leading shape, and the swivel rule with the margin
/// applied.
///
/// # Errors
/// `ValueError` as `_kernel_seconds` lists.
#[cfg(feature = "bench")]
#[allow(clippy::type_complexity)]
fn kernel_items<'py>(
    method: &str,
    a: &Bound<'py, PyAny>,
    b: Option<&Bound<'py, PyAny>>,
    c: Option<&Bound<'py, PyAny>>,
    mut sw: Swivel,
    margin: f64,
    single: bool,
) -> PyResult<(Items<'py>, Option<Items<'py>>, Option<Items<'py>>, Swivel)> {
    // The item shapes of a, b (None: no b; `feasible_swivels` takes either).
    let (aw, bw): (&[usize], Option<&[usize]>) = match method {
        "fk" | "gravity_torques" | "jacobian" | "potential_energy" => (&[7], None),
        "external_torques" => (&[7], Some(&[3])),
        "estimate_force" => (&[7], Some(&[7])),
        "ik" | "ik_all" => (&[3], Some(&[3, 3])),
        "ik_wrist" => (&[3], None),
        "feasible_swivels" => (&[3], b.map(|_| &[3, 3][..])),
        other => {
            return Err(PyValueError::new_err(format!(
                "no kernel for method {other:?}"
            )));
        }
    };
    let x = items(a, "a", aw)?;
    let y = match (bw, b) {
        (Some(w), Some(b)) => Some(items(b, "b", w)?),
        (None, None) => None,
        _ => {
            return Err(PyValueError::new_err(format!(
                "method {method:?} takes {} array(s)",
                1 + usize::from(bw.is_some())
            )));
        }
    };
    if x.single() || y.as_ref().is_some_and(|y| y.lead != x.lead) {
        return Err(PyValueError::new_err(
            "a (and b) must be batches of the same leading shape",
        ));
    }
    if !single && matches!(method, "ik_wrist" | "feasible_swivels" | "ik_all") {
        return Err(PyValueError::new_err(format!(
            "method {method:?} has no batch: time it with single=True"
        )));
    }
    if margin > 0.0 && matches!(sw, Swivel::LowestFeasible { .. }) {
        sw = Swivel::LowestFeasible { margin };
    }
    let nearest = matches!(sw, Swivel::Nearest { .. });
    let seeds = match (nearest, c) {
        (true, Some(c)) if single && method == "ik" => Some(items(c, "c", &[7])?),
        (true, _) => {
            return Err(PyValueError::new_err(
                "swivel=\"nearest\" has no flat kernel: time it with seeds c and single=True",
            ));
        }
        (false, Some(_)) => {
            return Err(PyValueError::new_err(
                "c (the seeds) goes with swivel=\"nearest\"",
            ));
        }
        (false, None) => None,
    };
    if seeds.as_ref().is_some_and(|s| s.lead != x.lead) {
        return Err(PyValueError::new_err("c must be a batch of the shape of a"));
    }
    Ok((x, y, seeds, sw))
}

/// What the single calls of `method` run, on each of the `n` items in
/// turn, in this thread: the core's single functions (`xd`, `yd` and the
/// seeds `sd` as [`kernel_items`] checked them).
#[cfg(feature = "bench")]
#[allow(clippy::too_many_arguments)]
fn single_calls(
    arm: &core::Arm,
    method: &str,
    n: usize,
    sw: Swivel,
    margin: f64,
    xd: &[f64],
    yd: Option<&[f64]>,
    sd: &[f64],
) {
    use std::hint::black_box;
    let yd_all = yd.unwrap_or(&[]);
    let q7 = |i: usize| joints(&xd[7 * i..7 * i + 7]);
    let p3 = |i: usize| vec3(&xd[3 * i..3 * i + 3]);
    let r9 = |i: usize| mat3(&yd_all[9 * i..9 * i + 9]);
    let y7 = |i: usize| joints(&yd_all[7 * i..7 * i + 7]);
    let phi = match sw {
        Swivel::Angle(phi) => phi,
        _ => 0.0,
    };
    let nearest = matches!(sw, Swivel::Nearest { .. });
    let each = |f: &dyn Fn(usize)| (0..n).for_each(f);
    match method {
        "fk" => {
            for qi in xd.as_chunks::<7>().0 {
                let _ = black_box(core::fk(arm, &Joints::from(*qi)));
            }
        }
        "gravity_torques" => each(&|i| {
            let _ = black_box(core::gravity_torques(arm, &q7(i)));
        }),
        "jacobian" => each(&|i| {
            let _ = black_box(core::jacobian(arm, &q7(i)));
        }),
        "potential_energy" => each(&|i| {
            let _ = black_box(core::potential_energy(arm, &q7(i)));
        }),
        "external_torques" => each(&|i| {
            let f = vec3(&yd_all[3 * i..3 * i + 3]);
            let _ = black_box(core::external_torques(arm, &q7(i), &f));
        }),
        "estimate_force" => each(&|i| {
            let _ = black_box(core::estimate_force(arm, &q7(i), &y7(i)));
        }),
        "ik_wrist" => each(&|i| {
            let _ = black_box(core::ik_wrist(arm, &p3(i), sw));
        }),
        "feasible_swivels" => each(&|i| {
            let r = yd.map(|_| r9(i));
            let s = core::feasible_swivels(arm, Target::Hand, &p3(i), r.as_ref(), margin);
            let _ = black_box(s);
        }),
        "ik_all" => each(&|i| {
            let _ = black_box(core::ik_all(arm, Target::Hand, &p3(i), &r9(i), phi));
        }),
        _ if nearest => each(&|i| {
            let seed = Swivel::nearest(joints(&sd[7 * i..7 * i + 7]));
            let _ = black_box(core::ik(arm, Target::Hand, &p3(i), &r9(i), seed));
        }),
        _ => each(&|i| {
            let _ = black_box(core::ik(arm, Target::Hand, &p3(i), &r9(i), sw));
        }),
    }
}

/// The flat batch kernel of `method` over the `n` items, with the thread
/// split of a batch call, into `out`; the first failing item, if any.
#[cfg(feature = "bench")]
fn batch_kernels(
    arm: &core::Arm,
    method: &str,
    n: usize,
    sw: Swivel,
    xd: &[f64],
    yd: Option<&[f64]>,
    out: &mut [f64],
) -> Option<(usize, Error)> {
    let yd = yd.unwrap_or(&[]);
    let q = xd.as_chunks::<7>().0;
    match method {
        "fk" => kernel_split::<POSE_ROW>(n, out, |s, o| batch::fk_into(arm, &q[s..s + o.len()], o)),
        "gravity_torques" => kernel_split::<7>(n, out, |s, o| {
            batch::gravity_torques_into(arm, &q[s..s + o.len()], o)
        }),
        "jacobian" => kernel_split::<21>(n, out, |s, o| {
            batch::jacobian_into(arm, &q[s..s + o.len()], o)
        }),
        "external_torques" => kernel_split::<7>(n, out, |s, o| {
            let r = s..s + o.len();
            batch::external_torques_into(arm, &q[r.clone()], &yd.as_chunks::<3>().0[r], o)
        }),
        "estimate_force" => kernel_split::<3>(n, out, |s, o| {
            let r = s..s + o.len();
            batch::estimate_force_into(arm, &q[r.clone()], &yd.as_chunks::<7>().0[r], o)
        }),
        _ => kernel_split::<7>(n, out, |s, o| {
            let r = s..s + o.len();
            let (p, rot) = (xd.as_chunks::<3>().0, yd.as_chunks::<9>().0);
            batch::ik_into(arm, Target::Hand, &p[r.clone()], &rot[r], sw, o)
        }),
    }
}
