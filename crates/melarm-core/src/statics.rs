//! Statics: gravity torques (Eqs 12-18), external-force torques (Eqs 19-25),
//! the prehension-point Jacobian, and the force on the hand estimated from
//! joint torques (Conclusion 2).
//!
//! Sign convention (the paper's; see `docs/paper.md`): `T_i` is the torque applied *on* joint i
//! about its positive axis, by gravity or by the external force. An actuator
//! holding the arm still supplies `-T_i`. Gravity torques are therefore minus
//! the "generalized gravity" `g(q)` of rigid-body libraries.

use crate::error::{Error, Result, Singularity};
use crate::kinematics::{Chain, Links, Trig, V3};
use crate::math::{finite_joints, finite3, mirror_vector, sqrt};
use crate::simd::{Real, SimdLevel, dispatch};

const SQRT_3: f64 = 1.732_050_807_568_877_2;
use crate::model::{Arm, Side};
use crate::srs::{chain_energy, chain_gravity, chain_jacobian_columns};
use crate::{Jacobian, Joints, Vec3};

/// Gravity torques of the right arm from its frame columns.
///
/// The weights are vertical, so their moments about S, E and W are
/// horizontal and only the x and y components of the links and axes enter.
/// With the links along `-e2`, `-w2`, `-h2` (Eqs 5-6) the weights' moment
/// about a joint's point p is `(v_y, -v_x, 0)` with
/// `v = -sum_b W_b (G_b - p)`, which for W, E and S is
/// `v3 = C h2`, `v2 = B w2 + v3`, `v1 = A e2 + v2`, where
/// `C = l3 lambda3 W3`, `B = l2 (lambda2 W2 + W3)`,
/// `A = l1 (lambda1 W1 + W2 + W3)`. Then `T_i = j_i . m = j_x v_y - j_y v_x`.
#[inline(always)]
pub(crate) fn gravity_right<T: Real>(arm: &Arm, l: &Links<T>) -> [T; 7] {
    let [m1, m2, m3] = arm.masses();
    let [k1, k2, k3] = arm.com_ratios();
    let [l1, l2, l3] = arm.lengths();
    let g = arm.gravity();
    let (w1, w2, w3) = (m1 * g, m2 * g, m3 * g);
    let ca = T::splat(l1 * (k1 * w1 + w2 + w3));
    let cb = T::splat(l2 * (k2 * w2 + w3));
    let cc = T::splat(l3 * (k3 * w3));
    let v3 = [cc * l.h2.x, cc * l.h2.y];
    let v2 = [v3[0] + cb * l.w2.x, v3[1] + cb * l.w2.y];
    let v1 = [v2[0] + ca * l.e2.x, v2[1] + ca * l.e2.y];
    [
        v1[1],
        -l.c1 * v1[0],
        cross_z(&l.e2, &v1),
        cross_z(&l.e0, &v2),
        cross_z(&l.w2, &v3),
        cross_z(&l.j6, &v3),
        cross_z(&l.h0, &v3),
    ]
}

/// `(j x v)_z` for a horizontal `v = (v0, v1, 0)`. (Functions, not
/// closures, throughout the kernels: a closure is not always inlined into
/// the SIMD code, and a call there passes every lane through memory.)
#[inline(always)]
fn cross_z<T: Real>(j: &V3<T>, v: &[T; 2]) -> T {
    j.x * v[1] - j.y * v[0]
}

#[inline(always)]
fn dot<T: Real>(a: &V3<T>, b: &V3<T>) -> T {
    a.x * b.x + a.y * b.y + a.z * b.z
}

#[inline(always)]
fn cross<T: Real>(j: &V3<T>, d: &V3<T>) -> V3<T> {
    V3::new(
        j.y * d.z - j.z * d.y,
        j.z * d.x - j.x * d.z,
        j.x * d.y - j.y * d.x,
    )
}

/// The lever arms `P_h - p_i` of the Jacobian's columns: from S (joints
/// 1-3), E (joint 4) and W (joints 5-7), with the links along `-e2`, `-w2`,
/// `-h2` (Eqs 5-6).
#[inline(always)]
fn levers<T: Real>(lengths: &[f64; 3], l: &Links<T>) -> (V3<T>, V3<T>, V3<T>) {
    let [l1, l2, l3] = lengths.map(T::splat);
    let dw = V3::new(-l3 * l.h2.x, -l3 * l.h2.y, -l3 * l.h2.z);
    let de = V3::new(dw.x - l2 * l.w2.x, dw.y - l2 * l.w2.y, dw.z - l2 * l.w2.z);
    let ds = V3::new(de.x - l1 * l.e2.x, de.y - l1 * l.e2.y, de.z - l1 * l.e2.z);
    (ds, de, dw)
}

/// Columns `j_i x (P_h - p_i)` of the right arm's Jacobian.
#[inline(always)]
pub(crate) fn jacobian_columns<T: Real>(lengths: &[f64; 3], l: &Links<T>) -> [V3<T>; 7] {
    let (ds, de, dw) = levers(lengths, l);
    [
        // j1 = i: i x d = (0, -d_z, d_y).
        V3::new(T::splat(0.0), -ds.z, ds.y),
        // j2 = (0, c1, s1).
        V3::new(l.c1 * ds.z - l.s1 * ds.y, l.s1 * ds.x, -l.c1 * ds.x),
        cross(&l.e2, &ds),
        cross(&l.e0, &de),
        cross(&l.w2, &dw),
        cross(&l.j6, &dw),
        cross(&l.h0, &dw),
    ]
}

/// External-force torques of the right arm (the left arm's with its force
/// mirrored): `T_i = j_i . (d_i x F)`, one cross product per lever arm, then
/// dots.
#[inline(always)]
pub(crate) fn external_right<T: Real>(lengths: &[f64; 3], l: &Links<T>, f: &V3<T>) -> [T; 7] {
    let (ds, de, dw) = levers(lengths, l);
    let (gs, ge, gw) = (cross(&ds, f), cross(&de, f), cross(&dw, f));
    [
        gs.x,
        l.c1 * gs.y + l.s1 * gs.z,
        dot(&l.e2, &gs),
        dot(&l.e0, &ge),
        dot(&l.w2, &gw),
        dot(&l.j6, &gw),
        dot(&l.h0, &gw),
    ]
}

#[inline(always)]
fn jacobian_right(lengths: &[f64; 3], l: &Links) -> Jacobian {
    let c = jacobian_columns(lengths, l);
    Jacobian::from_columns(&c)
}

/// The right arm's Jacobian as row-major `3 x 7` values (the flat batch
/// layout), the same numbers as [`jacobian_right`].
#[inline(always)]
pub(crate) fn jacobian_rows_right<T: Real>(lengths: &[f64; 3], l: &Links<T>) -> [T; 21] {
    let [c0, c1, c2, c3, c4, c5, c6] = jacobian_columns(lengths, l);
    [
        c0.x, c1.x, c2.x, c3.x, c4.x, c5.x, c6.x, //
        c0.y, c1.y, c2.y, c3.y, c4.y, c5.y, c6.y, //
        c0.z, c1.z, c2.z, c3.z, c4.z, c5.z, c6.z,
    ]
}

/// Gravity torques on the seven joints, Eqs 12-18 (with `C_w` in Eqs 16-18,
/// where the paper misprints `C_e`), newton-metres, paper sign.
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
pub fn gravity_torques(arm: &Arm, q: &Joints) -> Result<Joints> {
    // The same code built for each SIMD level (see crate::simd), at most
    // AVX2 for one posture (SimdLevel::single); every level gives the same
    // bits.
    dispatch!(SimdLevel::single(), _N => gravity_torques_impl(arm, q))
}

#[inline(always)]
fn gravity_torques_impl(arm: &Arm, q: &Joints) -> Result<Joints> {
    if let Some(srs) = arm.chain() {
        finite_joints(q, "q")?;
        let p = srs.pose(&arm.lengths(), &(*q).into());
        return Ok(chain_gravity(srs, &p, arm.gravity()).into());
    }
    Ok(gravity_right(arm, &Links::new(&Trig::checked(q)?)).into())
}

/// Potential energy of the three links' weights relative to the shoulder
/// height, joules: `sum m_b g z(G_b)`. Gravity torques are its negative
/// gradient.
///
/// # Errors
/// [`Error::NonFinite`] if `q` holds a NaN or an infinity.
pub fn potential_energy(arm: &Arm, q: &Joints) -> Result<f64> {
    finite_joints(q, "q")?;
    if let Some(srs) = arm.chain() {
        let p = srs.pose(&arm.lengths(), &(*q).into());
        return Ok(chain_energy(srs, &p, arm.gravity()));
    }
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
pub fn jacobian(arm: &Arm, q: &Joints) -> Result<Jacobian> {
    // The same code built for each SIMD level (see crate::simd), at most
    // AVX2 for one posture (SimdLevel::single); every level gives the same
    // bits.
    dispatch!(SimdLevel::single(), _N => jacobian_impl(arm, q))
}

#[inline(always)]
fn jacobian_impl(arm: &Arm, q: &Joints) -> Result<Jacobian> {
    if let Some(srs) = arm.chain() {
        finite_joints(q, "q")?;
        let c = chain_jacobian_columns(&srs.pose(&arm.lengths(), &(*q).into()));
        let mut j = Jacobian::from_columns(&c);
        if arm.side() == Side::Left {
            j.row_mut(0).neg_mut();
        }
        return Ok(j);
    }
    let mut j = jacobian_right(&arm.lengths(), &Links::new(&Trig::checked(q)?));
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
/// [`Error::NonFinite`] if `q` or `force` holds a NaN or an infinity;
/// [`Error::InvalidParameter`] (`"force"`) for a force so large (about
/// 1e300 N) that a torque would overflow.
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
pub fn external_torques(arm: &Arm, q: &Joints, force: &Vec3) -> Result<Joints> {
    // The same code built for each SIMD level (see crate::simd), at most
    // AVX2 for one posture (SimdLevel::single); every level gives the same
    // bits.
    dispatch!(SimdLevel::single(), _N => external_torques_impl(arm, q, force))
}

#[inline(always)]
fn external_torques_impl(arm: &Arm, q: &Joints, force: &Vec3) -> Result<Joints> {
    let l = Links::new(&Trig::checked(q)?);
    finite3(force, "force")?;
    let f = match arm.side() {
        Side::Right => *force,
        Side::Left => mirror_vector(force),
    };
    let tau = match arm.chain() {
        Some(srs) => {
            let c = chain_jacobian_columns(&srs.pose(&arm.lengths(), &(*q).into()));
            Joints::from(core::array::from_fn::<f64, 7, _>(|i| c[i].dot(&f)))
        }
        None => Joints::from(external_right(&arm.lengths(), &l, &f)),
    };
    if !tau.iter().all(|t| t.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "force",
            value: force.amax(),
            reason: "is so large that its torques overflow",
        });
    }
    Ok(tau)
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
/// matrix (`a[r][c]`, all nine entries), in closed form (trigonometric
/// method); the smallest through the determinant so that it keeps its
/// relative accuracy when tiny. Generic, and without branches, so that the
/// single call and the batch lanes compute the same bits; the determinants
/// are nalgebra's 3x3 formula term by term, which the scalar code used.
#[inline(always)]
fn sym3_extreme_eigenvalues<T: Real>(a: &[[T; 3]; 3]) -> (T, T) {
    let sp = T::splat;
    let p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    let q = (a[0][0] + a[1][1] + a[2][2]) / sp(3.0);
    let d0 = a[0][0] - q;
    let d1 = a[1][1] - q;
    let d2 = a[2][2] - q;
    let p2 = d0 * d0 + d1 * d1 + d2 * d2 + sp(2.0) * p1;
    let p = (p2 / sp(6.0)).sqrt();
    // A multiple of the identity: both eigenvalues are q.
    let round = p.le(q * sp(1e-15));
    // B = (A - q I) / p, entry by entry as `(a - I * q) / p` forms it.
    let b: [[T; 3]; 3] = core::array::from_fn(|i| {
        core::array::from_fn(|j| (a[i][j] - sp(if i == j { 1.0 } else { 0.0 }) * q) / p)
    });
    let r = (det3(&b) / sp(2.0)).clamp_unit();
    // phi = acos(r) / 3; cos(phi + 2 pi / 3) from the same sine and cosine.
    let phi = (sp(1.0) - r * r).max(sp(0.0)).sqrt().atan2(r) / sp(3.0);
    let (s, c) = phi.sin_cos();
    let l1 = q + sp(2.0) * p * c;
    let l3 = q + sp(2.0) * p * (sp(-0.5) * c - sp(0.5 * SQRT_3) * s);
    let l2 = sp(3.0) * q - l1 - l3;
    let det = det3(a);
    let l12 = l1 * l2;
    let l3 = T::select(l12.gt(sp(0.0)), (det / l12).max(sp(0.0)), l3.max(sp(0.0)));
    (T::select(round, q, l1), T::select(round, q, l3))
}

/// The determinant of a 3x3 matrix (`m[r][c]`) as nalgebra computes it:
/// cofactors along the first row, in its order.
#[inline(always)]
fn det3<T: Real>(m: &[[T; 3]; 3]) -> T {
    let minor_12_23 = m[1][1] * m[2][2] - m[2][1] * m[1][2];
    let minor_11_23 = m[1][0] * m[2][2] - m[2][0] * m[1][2];
    let minor_11_22 = m[1][0] * m[2][1] - m[2][0] * m[1][1];
    m[0][0] * minor_12_23 - m[0][1] * minor_11_23 + m[0][2] * minor_11_22
}

/// What the normal equations of [`estimate_force`] give before its checks:
/// the force (right-arm frame), the condition number of `J`, the
/// determinant of `J J^T`, the torque residuals and their sum of squares.
pub(crate) struct ForceParts<T> {
    pub f: V3<T>,
    pub condition: T,
    pub det: T,
    pub e: [T; 7],
    pub rr: T,
}

/// The arithmetic of [`estimate_force`] on the gravity torques `g`, the
/// Jacobian's columns `c` and the measured torques, generic so that the
/// single call and the batch lanes share it (and its bits).
///
/// The normal equations are written out on the columns `c_i` of J
/// (nalgebra's 3x7 products and generic inverse cost more than the
/// arithmetic itself).
#[inline(always)]
pub(crate) fn force_parts<T: Real>(g: &[T; 7], c: &[V3<T>; 7], measured: &[T; 7]) -> ForceParts<T> {
    let zero = T::splat(0.0);
    let b: [T; 7] = core::array::from_fn(|i| measured[i] - g[i]);
    // A = J J^T = sum c_i c_i^T (symmetric: six entries); r = J b.
    let (mut a00, mut a01, mut a02, mut a11, mut a12, mut a22) =
        (zero, zero, zero, zero, zero, zero);
    let mut r = [zero; 3];
    for (ci, bi) in c.iter().zip(b) {
        a00 = a00 + ci.x * ci.x;
        a01 = a01 + ci.x * ci.y;
        a02 = a02 + ci.x * ci.z;
        a11 = a11 + ci.y * ci.y;
        a12 = a12 + ci.y * ci.z;
        a22 = a22 + ci.z * ci.z;
        r[0] = r[0] + ci.x * bi;
        r[1] = r[1] + ci.y * bi;
        r[2] = r[2] + ci.z * bi;
    }
    let a = [[a00, a01, a02], [a01, a11, a12], [a02, a12, a22]];
    let (lmax, lmin) = sym3_extreme_eigenvalues(&a);
    let condition = T::select(lmin.gt(zero), (lmax / lmin).sqrt(), T::splat(f64::INFINITY));
    // A f = r by the adjugate (A is symmetric, so is its adjugate).
    let m00 = a11 * a22 - a12 * a12;
    let m01 = a02 * a12 - a01 * a22;
    let m02 = a01 * a12 - a02 * a11;
    let det = a00 * m00 + a01 * m01 + a02 * m02;
    let m11 = a00 * a22 - a02 * a02;
    let m12 = a01 * a02 - a00 * a12;
    let m22 = a00 * a11 - a01 * a01;
    let inv_det = T::splat(1.0) / det;
    let f = V3::new(
        (m00 * r[0] + m01 * r[1] + m02 * r[2]) * inv_det,
        (m01 * r[0] + m11 * r[1] + m12 * r[2]) * inv_det,
        (m02 * r[0] + m12 * r[1] + m22 * r[2]) * inv_det,
    );
    let mut rr = zero;
    let mut e = [zero; 7];
    for ((ci, bi), ei) in c.iter().zip(b).zip(&mut e) {
        *ei = bi - (ci.x * f.x + ci.y * f.y + ci.z * f.z);
        rr = rr + *ei * *ei;
    }
    ForceParts {
        f,
        condition,
        det,
        e,
        rr,
    }
}

/// Whether [`estimate_force`] answers for this condition number and
/// determinant (written so that a NaN condition number also refuses).
#[inline(always)]
pub(crate) fn force_solvable(condition: f64, det: f64) -> bool {
    condition <= MAX_FORCE_CONDITION && det != 0.0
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
/// exceeds [`MAX_FORCE_CONDITION`]; [`Error::InvalidParameter`]
/// (`"measured torques"`) for torques so large (about 1e290 N m) that the
/// estimate would overflow.
pub fn estimate_force(arm: &Arm, q: &Joints, measured: &Joints) -> Result<ForceEstimate> {
    // The same code built for each SIMD level (see crate::simd), at most
    // AVX2 for one posture (SimdLevel::single); every level gives the same
    // bits.
    dispatch!(SimdLevel::single(), _N => estimate_force_impl(arm, q, measured))
}

#[inline(always)]
fn estimate_force_impl(arm: &Arm, q: &Joints, measured: &Joints) -> Result<ForceEstimate> {
    let l = Links::new(&Trig::checked(q)?);
    finite_joints(measured, "measured torques")?;
    // One chain serves the gravity torques and the Jacobian.
    let (g, c) = match arm.chain() {
        Some(srs) => {
            let p = srs.pose(&arm.lengths(), &(*q).into());
            (
                chain_gravity(srs, &p, arm.gravity()),
                chain_jacobian_columns(&p),
            )
        }
        None => (gravity_right(arm, &l), jacobian_columns(&arm.lengths(), &l)),
    };
    let ForceParts {
        f,
        condition,
        det,
        e,
        rr,
    } = force_parts(&g, &c, &(*measured).into());
    if !force_solvable(condition, det) {
        return Err(Error::Singular {
            kind: Singularity::RankDeficientJacobian,
        });
    }
    let mut residual = sqrt(rr);
    if residual == f64::INFINITY {
        // The squares overflow (residuals beyond about 1e154 N m): sum
        // them scaled by the largest.
        let m = e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        residual = m * sqrt(e.iter().map(|v| (v / m) * (v / m)).sum::<f64>());
    }
    if !(f.iter().all(|v| v.is_finite()) && residual.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "measured torques",
            value: measured.amax(),
            reason: "are so large that the estimate overflows",
        });
    }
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
    let j = match arm.chain() {
        Some(_) => jacobian(arm, q)?,
        None => jacobian_right(&arm.lengths(), &Links::new(&Trig::checked(q)?)),
    };
    let a = j * j.transpose();
    let a: [[f64; 3]; 3] = core::array::from_fn(|r| core::array::from_fn(|c| a[(r, c)]));
    let (lmax, lmin) = sym3_extreme_eigenvalues(&a);
    Ok(if lmin > 0.0 {
        sqrt(lmax / lmin)
    } else {
        f64::INFINITY
    })
}
