//! `melarm.Arm`, `melarm.Pose` and `melarm.ForceEstimate`.

use melarm_core as core;
use melarm_core::{ArmParams, Error, JointLimits, Side, Swivel, Target};
use numpy::PyArrayDyn;
use numpy::prelude::*;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert::{
    Mode, broadcast, drive_flat, drive_rows, fixed, items, joints, mat3, mode, one_item, out_array,
    put3, put7, put33, vec3,
};
use crate::errors::{self, At};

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
        if let Ok(s) = obj.extract::<String>() {
            return match s.as_str() {
                "lowest-feasible" => Ok(SwivelArg(Swivel::LOWEST_FEASIBLE)),
                "lowest" => Ok(SwivelArg(Swivel::Lowest)),
                "nearest" => Ok(SwivelArg(Swivel::nearest(core::Joints::zeros()))),
                other => Err(PyValueError::new_err(format!("{WHAT}, got {other:?}"))),
            };
        }
        let phi: f64 = obj.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "{WHAT}, got {}",
                obj.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })?;
        // The core's own checks, raised as its errors: NonFiniteError for a
        // NaN or an infinity, InvalidParameterError beyond +/-1e6 rad.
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
            return Err(errors::to_pyerr(obj.py(), e, At::SINGLE));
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
}

/// The result of ``Arm.fk``: points (..., 3) in metres and rotations
/// (..., 3, 3), in the arm's shoulder frame.
///
/// Attributes:
///     elbow: the elbow point P_e.
///     wrist: the wrist point P_w.
///     hand: the prehension point P_h.
///     elbow_rotation: C_e = Cx(t1) Cy(t2) Cz(t3), the upper arm's frame.
///     wrist_rotation: C_w = C_e Cx(t4), the forearm's frame.
///     hand_rotation: C_h = C_w Cz(t5) Cy(t6) Cx(t7), the hand's frame K
///         (columns: the hand's x, y, z axes).
#[pyclass(frozen, module = "melarm", name = "Pose")]
pub(crate) struct PyPose {
    /// The elbow point P_e, (..., 3), metres.
    #[pyo3(get)]
    elbow: Py<PyArrayDyn<f64>>,
    /// The wrist point P_w, (..., 3), metres.
    #[pyo3(get)]
    wrist: Py<PyArrayDyn<f64>>,
    /// The prehension point P_h, (..., 3), metres.
    #[pyo3(get)]
    hand: Py<PyArrayDyn<f64>>,
    /// C_e, (..., 3, 3).
    #[pyo3(get)]
    elbow_rotation: Py<PyArrayDyn<f64>>,
    /// C_w, (..., 3, 3).
    #[pyo3(get)]
    wrist_rotation: Py<PyArrayDyn<f64>>,
    /// C_h (the hand rotation K), (..., 3, 3).
    #[pyo3(get)]
    hand_rotation: Py<PyArrayDyn<f64>>,
}

#[pymethods]
impl PyPose {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let h = self.hand.bind(py);
        if h.ndim() == 1 {
            Ok(format!(
                "Pose(elbow={}, wrist={}, hand={}, ...)",
                self.elbow.bind(py).repr()?,
                self.wrist.bind(py).repr()?,
                h.repr()?
            ))
        } else {
            Ok(format!(
                "Pose(<batch of shape {:?}>)",
                &h.shape()[..h.ndim() - 1]
            ))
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
    fn q_items<'py>(q: &Bound<'py, PyAny>) -> PyResult<crate::convert::Items<'py>> {
        items(q, "q", &[7])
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
        Ok(PyArm { arm })
    }

    /// ``"right"`` or ``"left"``.
    #[getter]
    fn side(&self) -> &'static str {
        side_name(self.arm.side())
    }

    /// ``(l1, l2, l3)``: upper arm, forearm, hand (wrist to prehension
    /// point), metres.
    #[getter]
    fn lengths(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.arm.lengths();
        (a, b, c)
    }

    /// ``(m1, m2, m3)``: upper arm, forearm and hand masses, kilograms.
    #[getter]
    fn masses(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.arm.masses();
        (a, b, c)
    }

    /// ``(lam1, lam2, lam3)``: each link's centre of gravity as a fraction of
    /// its length from its proximal joint.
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
        })
    }

    /// The same arm without joint limits.
    fn without_limits(&self) -> PyArm {
        PyArm {
            arm: self.arm.without_limits(),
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
    /// Raises:
    ///     NonFiniteError: ``q`` holds NaN or infinity (``errors="raise"``).
    #[pyo3(signature = (q, *, errors = "raise"))]
    fn fk(&self, py: Python<'_>, q: &Bound<'_, PyAny>, errors: &str) -> PyResult<PyPose> {
        let m = mode(errors)?;
        let q = Self::q_items(q)?;
        let n = q.n;
        // Each output is written once, in place, into the buffer that
        // becomes its numpy array.
        let (mut e, mut w, mut h) = (vec![0.0; 3 * n], vec![0.0; 3 * n], vec![0.0; 3 * n]);
        let (mut ce, mut cw, mut ch) = (vec![0.0; 9 * n], vec![0.0; 9 * n], vec![0.0; 9 * n]);
        {
            let rows = q.rows();
            let arm = &self.arm;
            drive_rows(
                py,
                &q.lead,
                m,
                [&mut e, &mut w, &mut h, &mut ce, &mut cw, &mut ch],
                [3, 3, 3, 9, 9, 9],
                |i| core::fk(arm, &joints(rows.get(i))),
                |r: Option<&core::Pose>, o| {
                    put3(o[0], 0, r.map(|p| &p.elbow));
                    put3(o[1], 0, r.map(|p| &p.wrist));
                    put3(o[2], 0, r.map(|p| &p.hand));
                    put33(o[3], 0, r.map(|p| &p.elbow_rotation));
                    put33(o[4], 0, r.map(|p| &p.wrist_rotation));
                    put33(o[5], 0, r.map(|p| &p.hand_rotation));
                },
            )?;
        }
        let l = &q.lead;
        Ok(PyPose {
            elbow: out_array(py, l, &[3], e)?.unbind(),
            wrist: out_array(py, l, &[3], w)?.unbind(),
            hand: out_array(py, l, &[3], h)?.unbind(),
            elbow_rotation: out_array(py, l, &[3, 3], ce)?.unbind(),
            wrist_rotation: out_array(py, l, &[3, 3], cw)?.unbind(),
            hand_rotation: out_array(py, l, &[3, 3], ch)?.unbind(),
        })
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
        signature = (wrist, swivel = SwivelArg(Swivel::Lowest), *, errors = "raise"),
        text_signature = "($self, wrist, swivel=0.0, *, errors=\"raise\")"
    )]
    fn ik_wrist<'py>(
        &self,
        py: Python<'py>,
        wrist: &Bound<'py, PyAny>,
        swivel: SwivelArg,
        errors: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = mode(errors)?;
        let sw = swivel.0;
        if matches!(sw, Swivel::Nearest { .. }) {
            return Err(PyValueError::new_err(
                "swivel=\"nearest\" needs a hand rotation and a seed: use Arm.ik(..., swivel=\"nearest\", seed=q)",
            ));
        }
        let w = items(wrist, "wrist", &[3])?;
        let n = w.n;
        let mut out = vec![0.0; 4 * n];
        {
            let rows = w.rows();
            let arm = &self.arm;
            drive_rows(
                py,
                &w.lead,
                m,
                [&mut out],
                [4],
                |i| core::ik_wrist(arm, &vec3(rows.get(i)), sw),
                |r: Option<&core::WristSolution>, o| match r {
                    Some(r) => o[0].copy_from_slice(r.angles.as_slice()),
                    None => o[0].fill(f64::NAN),
                },
            )?;
        }
        out_array(py, &w.lead, &[4], out)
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
        signature = (position, rotation, target = "hand", swivel = SwivelArg(Swivel::Lowest), *, seed = None, margin = 0.0, errors = "raise"),
        text_signature = "($self, position, rotation, target=\"hand\", swivel=0.0, *, seed=None, margin=0.0, errors=\"raise\")"
    )]
    #[allow(clippy::too_many_arguments)]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        target: &str,
        swivel: SwivelArg,
        seed: Option<&Bound<'py, PyAny>>,
        margin: f64,
        errors: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = mode(errors)?;
        let t = parse_target(target)?;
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
        let p = items(position, "position", &[3])?;
        let r = items(rotation, "rotation", &[3, 3])?;
        let mut lead = broadcast(&p, "position", &r, "rotation")?;
        let s = match (nearest, seed) {
            (true, Some(q)) => {
                let s = items(q, "seed", &[7])?;
                if !(s.single() || s.lead == lead || p.single() && r.single()) {
                    return Err(PyValueError::new_err(format!(
                        "seed has batch shape {:?}, the targets {:?}: they must match, or one be a single item",
                        s.lead, lead
                    )));
                }
                if !s.single() && p.single() && r.single() {
                    lead = s.lead.clone();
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
        let n: usize = lead.iter().product();
        let mut out = vec![0.0; 7 * n];
        {
            let (pr, rr) = (p.rows(), r.rows());
            let sr = s.as_ref().map(|s| s.rows());
            let arm = &self.arm;
            drive_rows(
                py,
                &lead,
                m,
                [&mut out],
                [7],
                |i| {
                    let sw = match &sr {
                        Some(rows) => Swivel::nearest(joints(rows.get(i))),
                        None => sw,
                    };
                    core::ik(arm, t, &vec3(pr.get(i)), &mat3(rr.get(i)), sw)
                },
                |s: Option<&core::IkSolution>, o| put7(o[0], 0, s.map(|s| &s.q)),
            )?;
        }
        out_array(py, &lead, &[7], out)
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
        let p = vec3(&one_item(position, "position", &[3])?);
        let r = match rotation {
            Some(r) => Some(mat3(&one_item(r, "rotation", &[3, 3])?)),
            None => None,
        };
        check_margin(margin)?;
        let sets = core::feasible_swivels(&self.arm, t, &p, r.as_ref(), margin)
            .map_err(|e| errors::to_pyerr(py, e, At::SINGLE))?;
        let arcs = sets.union.arcs();
        let data: Vec<f64> = arcs.iter().flat_map(|a| [a.start, a.end]).collect();
        out_array(py, &[arcs.len()], &[2], data)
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
        let p = vec3(&one_item(position, "position", &[3])?);
        let r = mat3(&one_item(rotation, "rotation", &[3, 3])?);
        let all = core::ik_all(&self.arm, t, &p, &r, swivel)
            .map_err(|e| errors::to_pyerr(py, e, At::SINGLE))?;
        let keep: Vec<&core::Choice> = all
            .as_slice()
            .iter()
            .filter(|c| !within_limits || c.within_limits)
            .collect();
        let data: Vec<f64> = keep.iter().flat_map(|c| c.q.iter().copied()).collect();
        out_array(py, &[keep.len()], &[7], data)
    }

    /// Torques applied on the seven joints by gravity, (..., 7), N m
    /// (Eqs 12-18, paper sign: minus a rigid-body library's generalized
    /// gravity g(q); an actuator holding the arm supplies the opposite).
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` holds NaN or infinity.
    #[pyo3(signature = (q, *, errors = "raise"))]
    fn gravity_torques<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        errors: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = mode(errors)?;
        let q = Self::q_items(q)?;
        let n = q.n;
        let mut out = vec![0.0; 7 * n];
        let arm = &self.arm;
        drive_flat(py, &q.lead, m, q.data(), &mut out, |q, o| {
            core::batch::gravity_torques_into(arm, q, o)
        })?;
        out_array(py, &q.lead, &[7], out)
    }

    /// Potential energy of the links' weights relative to the shoulder
    /// height, joules: a float, or a (...,) array for a batch. The gravity
    /// torques are its negative gradient.
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` holds NaN or infinity.
    #[pyo3(signature = (q, *, errors = "raise"))]
    fn potential_energy<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        errors: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = mode(errors)?;
        let q = Self::q_items(q)?;
        let n = q.n;
        let mut out = vec![0.0; n];
        {
            let rows = q.rows();
            let arm = &self.arm;
            drive_rows(
                py,
                &q.lead,
                m,
                [&mut out],
                [1],
                |i| core::potential_energy(arm, &joints(rows.get(i))),
                |v: Option<&f64>, o| o[0][0] = v.copied().unwrap_or(f64::NAN),
            )?;
        }
        out_scalars(py, &q.lead, out)
    }

    /// Torques on the seven joints from ``force`` ((3,) or (..., 3), N, in
    /// the shoulder frame) applied at the prehension point, (..., 7), N m
    /// (Eqs 19-25): ``J(q)^T F``.
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` or ``force`` holds NaN or infinity.
    #[pyo3(signature = (q, force, *, errors = "raise"))]
    fn external_torques<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        force: &Bound<'py, PyAny>,
        errors: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = mode(errors)?;
        let q = Self::q_items(q)?;
        let f = items(force, "force", &[3])?;
        let lead = broadcast(&q, "q", &f, "force")?;
        let n: usize = lead.iter().product();
        let mut out = vec![0.0; 7 * n];
        {
            let (qr, fr) = (q.rows(), f.rows());
            let arm = &self.arm;
            drive_rows(
                py,
                &lead,
                m,
                [&mut out],
                [7],
                |i| core::external_torques(arm, &joints(qr.get(i)), &vec3(fr.get(i))),
                |t: Option<&core::Joints>, o| put7(o[0], 0, t),
            )?;
        }
        out_array(py, &lead, &[7], out)
    }

    /// The linear Jacobian of the prehension point, ``dP_h/dq``, (..., 3, 7),
    /// in the shoulder frame.
    ///
    /// Raises:
    ///     NonFiniteError: ``q`` holds NaN or infinity.
    #[pyo3(signature = (q, *, errors = "raise"))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        errors: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = mode(errors)?;
        let q = Self::q_items(q)?;
        let n = q.n;
        let mut out = vec![0.0; 21 * n];
        let arm = &self.arm;
        drive_flat(py, &q.lead, m, q.data(), &mut out, |q, o| {
            core::batch::jacobian_into(arm, q, o)
        })?;
        out_array(py, &q.lead, &[3, 7], out)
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
    #[pyo3(signature = (q, measured_torques, *, return_info = false, errors = "raise"))]
    fn estimate_force<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        measured_torques: &Bound<'py, PyAny>,
        return_info: bool,
        errors: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = mode(errors)?;
        let q = Self::q_items(q)?;
        let t = items(measured_torques, "measured_torques", &[7])?;
        let lead = broadcast(&q, "q", &t, "measured_torques")?;
        let n: usize = lead.iter().product();
        let mut force = vec![0.0; 3 * n];
        let mut cond = vec![0.0; if return_info { n } else { 0 }];
        let mut res = vec![0.0; if return_info { n } else { 0 }];
        {
            let (qr, tr) = (q.rows(), t.rows());
            let arm = &self.arm;
            // Without return_info the condition and residual are not
            // kept: their buffers are empty and get no rows.
            let w = usize::from(return_info);
            drive_rows(
                py,
                &lead,
                m,
                [&mut force, &mut cond, &mut res],
                [3, w, w],
                |i| core::estimate_force(arm, &joints(qr.get(i)), &joints(tr.get(i))),
                |r: Option<&core::ForceEstimate>, o| {
                    put3(o[0], 0, r.map(|r| &r.force));
                    if return_info {
                        o[1][0] = r.map_or(f64::NAN, |r| r.condition);
                        o[2][0] = r.map_or(f64::NAN, |r| r.residual);
                    }
                },
            )?;
        }
        let f = out_array(py, &lead, &[3], force)?;
        if !return_info {
            return Ok(f.into_any());
        }
        let info = PyForceEstimate {
            force: f.unbind(),
            condition: out_scalars(py, &lead, cond)?.unbind(),
            residual: out_scalars(py, &lead, res)?.unbind(),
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
        let q = Self::q_items(q)?;
        let n = q.n;
        let mut out = vec![false; n];
        {
            let rows = q.rows();
            let arm = &self.arm;
            drive_rows(
                py,
                &q.lead,
                Mode::Raise,
                [&mut out],
                [1],
                |i| Ok::<bool, Error>(core::within_limits(arm, &joints(rows.get(i)))),
                |b: Option<&bool>, o| o[0][0] = b.copied().unwrap_or(false),
            )?;
        }
        if q.lead.is_empty() {
            return Ok(pyo3::types::PyBool::new(py, out[0]).to_owned().into_any());
        }
        let a = numpy::ndarray::Array::from_shape_vec(numpy::IxDyn(&q.lead), out)
            .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
        Ok(a.into_pyarray(py).into_any())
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
