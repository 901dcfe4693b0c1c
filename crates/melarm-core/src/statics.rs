//! Statics: gravity torques (Eqs 12-18), external-force torques (Eqs 19-25),
//! the prehension-point Jacobian, and the force on the hand estimated from
//! joint torques (Conclusion 2).
//!
//! Sign convention (reading notes): `T_i` is the torque applied *on* joint i
//! about its positive axis, by gravity or by the external force. An actuator
//! holding the arm still supplies `-T_i`. Gravity torques are therefore minus
//! the "generalized gravity" `g(q)` of rigid-body libraries.

use crate::error::{Error, Result, Singularity};
use crate::kinematics::Chain;
use crate::math::{atan2, finite_joints, finite3, mirror_vector, sin_cos, sqrt};

const SQRT_3: f64 = 1.732_050_807_568_877_2;
use crate::model::{Arm, Side};
use crate::{Jacobian, Joints, Vec3};

/// The torque of the vertical weights about S, E and W, and the centres of
/// gravity, for the right-arm chain.
#[inline]
fn weight_moments(arm: &Arm, ch: &Chain) -> (Vec3, Vec3, Vec3) {
    let [m1, m2, m3] = arm.masses();
    let [k1, k2, k3] = arm.com_ratios();
    let g = arm.gravity();
    let (w1, w2, w3) = (m1 * g, m2 * g, m3 * g);
    // Centres of gravity G1, G2, G3 (Fig 6; y1 measured from S).
    let c1 = ch.pe * k1;
    let c2 = ch.pe + (ch.pw - ch.pe) * k2;
    let c3 = ch.pw + (ch.ph - ch.pw) * k3;
    // (c - p) x (0, 0, -W) = W (-(c_y - p_y), c_x - p_x, 0): horizontal.
    let hw = |c: Vec3, p: Vec3, w: f64| Vec3::new(-(c.y - p.y) * w, (c.x - p.x) * w, 0.0);
    let o = Vec3::zeros();
    let m_w = hw(c3, ch.pw, w3);
    let m_e = hw(c2, ch.pe, w2) + hw(c3, ch.pe, w3);
    let m_s = hw(c1, o, w1) + hw(c2, o, w2) + hw(c3, o, w3);
    (m_s, m_e, m_w)
}

#[inline]
fn gravity_right(arm: &Arm, ch: &Chain) -> Joints {
    let (m_s, m_e, m_w) = weight_moments(arm, ch);
    let a = &ch.axes;
    Joints::from([
        a[0].dot(&m_s),
        a[1].dot(&m_s),
        a[2].dot(&m_s),
        a[3].dot(&m_e),
        a[4].dot(&m_w),
        a[5].dot(&m_w),
        a[6].dot(&m_w),
    ])
}

#[inline]
fn jacobian_right(ch: &Chain) -> Jacobian {
    let mut j = Jacobian::zeros();
    for i in 0..7 {
        let col = ch.axes[i].cross(&(ch.ph - ch.point(i)));
        j.set_column(i, &col);
    }
    j
}

/// Gravity torques on the seven joints, Eqs 12-18 (with `C_w` in Eqs 16-18,
/// as the reading notes correct), newton-metres, paper sign.
///
/// The left arm's gravity torques at `q` equal the right arm's at `q`: the
/// mirror keeps heights, so the potential energy is the same function of the
/// angles.
///
/// # Errors
/// [`Error::NonFinite`] if `q` holds a NaN or an infinity.
///
/// # Example
/// ```
/// use melarm_core::{Arm, Joints, Side, gravity_torques};
/// let arm = Arm::melarm(Side::Right);
/// // Hanging straight down, gravity turns no joint.
/// let t = gravity_torques(&arm, &Joints::zeros()).unwrap();
/// assert!(t.norm() < 1e-12);
/// ```
#[inline]
pub fn gravity_torques(arm: &Arm, q: &Joints) -> Result<Joints> {
    finite_joints(q, "q")?;
    Ok(gravity_right(arm, &Chain::new(&arm.lengths(), q)))
}

/// Potential energy of the three links' weights relative to the shoulder
/// height, joules: `sum m_b g z(G_b)`. Gravity torques are its negative
/// gradient.
///
/// # Errors
/// [`Error::NonFinite`] if `q` holds a NaN or an infinity.
pub fn potential_energy(arm: &Arm, q: &Joints) -> Result<f64> {
    finite_joints(q, "q")?;
    let ch = Chain::new(&arm.lengths(), q);
    let [m1, m2, m3] = arm.masses();
    let [k1, k2, k3] = arm.com_ratios();
    let z1 = ch.pe.z * k1;
    let z2 = ch.pe.z + (ch.pw.z - ch.pe.z) * k2;
    let z3 = ch.pw.z + (ch.ph.z - ch.pw.z) * k3;
    Ok(arm.gravity() * (m1 * z1 + m2 * z2 + m3 * z3))
}

/// The 3x7 linear Jacobian of the prehension point, `dP_h / dq`, in the
/// arm's shoulder frame: column i is `j_i x (P_h - p_i)` with `j_i` and `p_i`
/// from [`crate::joint_axes`]. For the left arm it is `M J_right`.
///
/// # Errors
/// [`Error::NonFinite`] if `q` holds a NaN or an infinity.
#[inline]
pub fn jacobian(arm: &Arm, q: &Joints) -> Result<Jacobian> {
    finite_joints(q, "q")?;
    let mut j = jacobian_right(&Chain::new(&arm.lengths(), q));
    if arm.side() == Side::Left {
        j.row_mut(0).neg_mut();
    }
    Ok(j)
}

/// Torques on the seven joints from a force `force` (newtons, in the arm's
/// shoulder frame) applied at the prehension point, Eqs 19-25:
/// `T_if = j_i . ((P_h - p_i) x F)`, which is `J(q)^T F` (Eq 21's middle
/// expression is a misprint; the final `P_h` form is used).
///
/// # Errors
/// [`Error::NonFinite`] if `q` or `force` holds a NaN or an infinity.
///
/// # Example
/// ```
/// use melarm_core::{Arm, Joints, Side, Vec3, external_torques, jacobian};
/// let arm = Arm::melarm(Side::Right);
/// let q = Joints::from([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]);
/// let f = Vec3::new(1.0, -2.0, 3.0);
/// let t = external_torques(&arm, &q, &f).unwrap();
/// let jt = jacobian(&arm, &q).unwrap().transpose() * f;
/// assert!((t - jt).norm() < 1e-12);
/// ```
#[inline]
pub fn external_torques(arm: &Arm, q: &Joints, force: &Vec3) -> Result<Joints> {
    finite_joints(q, "q")?;
    finite3(force, "force")?;
    let ch = Chain::new(&arm.lengths(), q);
    let f = match arm.side() {
        Side::Right => *force,
        Side::Left => mirror_vector(force),
    };
    let mut t = Joints::zeros();
    for i in 0..7 {
        t[i] = ch.axes[i].dot(&(ch.ph - ch.point(i)).cross(&f));
    }
    Ok(t)
}

/// The hand force recovered from joint torques, with figures of how much to
/// trust it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceEstimate {
    /// The force applied on the prehension point, newtons, shoulder frame.
    pub force: Vec3,
    /// 2-norm condition number of the Jacobian `J` (ratio of its largest to
    /// smallest singular value), >= 1. Torque errors are amplified into force
    /// errors by up to this factor, relative to the best direction; above
    /// about 1e3 treat the estimate with suspicion.
    pub condition: f64,
    /// Norm of the least-squares residual `|tau - T_g - J^T F|`, N m: torque
    /// that no force at the hand explains (sensor noise, model error, or a
    /// load that is not a pure force at H).
    pub residual: f64,
}

/// Largest and smallest eigenvalue of a symmetric positive semi-definite 3x3
/// matrix, in closed form (trigonometric method); the smallest through the
/// determinant so that it keeps its relative accuracy when tiny.
fn sym3_extreme_eigenvalues(a: &nalgebra::Matrix3<f64>) -> (f64, f64) {
    let p1 = a[(0, 1)] * a[(0, 1)] + a[(0, 2)] * a[(0, 2)] + a[(1, 2)] * a[(1, 2)];
    let q = (a[(0, 0)] + a[(1, 1)] + a[(2, 2)]) / 3.0;
    let d0 = a[(0, 0)] - q;
    let d1 = a[(1, 1)] - q;
    let d2 = a[(2, 2)] - q;
    let p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1;
    let p = sqrt(p2 / 6.0);
    if p <= q * 1e-15 {
        return (q, q);
    }
    let b = (a - nalgebra::Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    // phi = acos(r) / 3; cos(phi + 2 pi / 3) from the same sine and cosine.
    let phi = atan2(sqrt((1.0 - r * r).max(0.0)), r) / 3.0;
    let (s, c) = sin_cos(phi);
    let l1 = q + 2.0 * p * c;
    let l3 = q + 2.0 * p * (-0.5 * c - 0.5 * SQRT_3 * s);
    let l2 = 3.0 * q - l1 - l3;
    let det = a.determinant();
    let l3 = if l1 * l2 > 0.0 {
        (det / (l1 * l2)).max(0.0)
    } else {
        l3.max(0.0)
    };
    (l1, l3)
}

/// Largest condition number of `J` for which [`estimate_force`] still
/// answers; beyond it the torques do not determine the force.
pub const MAX_FORCE_CONDITION: f64 = 1e12;

/// Conclusion 2: the force on the hand from measured joint torques.
///
/// Subtracts the gravity torques (Eqs 12-18) from `measured` and solves the
/// 7x3 least-squares problem `J^T F = tau - T_g` through its normal
/// equations. Noise-free torques of a pure hand force give that force back
/// to rounding. For the left arm the result is in the left shoulder frame.
///
/// # Errors
/// [`Error::NonFinite`] for non-finite inputs; [`Error::Singular`] with
/// [`Singularity::RankDeficientJacobian`] when the condition number of `J`
/// exceeds [`MAX_FORCE_CONDITION`].
pub fn estimate_force(arm: &Arm, q: &Joints, measured: &Joints) -> Result<ForceEstimate> {
    finite_joints(q, "q")?;
    finite_joints(measured, "measured torques")?;
    let ch = Chain::new(&arm.lengths(), q);
    let b = measured - gravity_right(arm, &ch);
    let j = jacobian_right(&ch);
    let a = j * j.transpose();
    let (lmax, lmin) = sym3_extreme_eigenvalues(&a);
    let condition = if lmin > 0.0 {
        sqrt(lmax / lmin)
    } else {
        f64::INFINITY
    };
    let Some(inv) = a.try_inverse().filter(|_| condition <= MAX_FORCE_CONDITION) else {
        return Err(Error::Singular {
            kind: Singularity::RankDeficientJacobian,
        });
    };
    let f = inv * (j * b);
    let residual = (b - j.transpose() * f).norm();
    let force = match arm.side() {
        Side::Right => f,
        Side::Left => mirror_vector(&f),
    };
    Ok(ForceEstimate {
        force,
        condition,
        residual,
    })
}

/// The 2-norm condition number of the prehension-point Jacobian at `q` (the
/// `condition` of [`estimate_force`]); infinite at a rank-deficient posture.
///
/// # Errors
/// [`Error::NonFinite`] if `q` holds a NaN or an infinity.
pub fn jacobian_condition(arm: &Arm, q: &Joints) -> Result<f64> {
    finite_joints(q, "q")?;
    let j = jacobian_right(&Chain::new(&arm.lengths(), q));
    let (lmax, lmin) = sym3_extreme_eigenvalues(&(j * j.transpose()));
    Ok(if lmin > 0.0 {
        sqrt(lmax / lmin)
    } else {
        f64::INFINITY
    })
}
