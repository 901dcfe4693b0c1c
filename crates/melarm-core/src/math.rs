//! Elementary rotations (Eq 4), the mirror map, and the scalar math the core
//! uses (through `libm`, so the crate needs no `std`).

use crate::{Mat3, Vec3};

/// `sin` and `cos` of one angle in one call.
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

#[inline(always)]
pub(crate) fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

#[inline(always)]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// Wraps an angle into `(-pi, pi]`.
#[inline]
pub(crate) fn wrap_angle(a: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    if a > PI {
        a - TAU
    } else if a <= -PI {
        a + TAU
    } else {
        a
    }
}

/// `Cx(theta)` of Eq 4: rotation about the x axis.
pub fn rot_x(theta: f64) -> Mat3 {
    let (s, c) = sin_cos(theta);
    Mat3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// `Cy(theta)` of Eq 4: rotation about the y axis.
pub fn rot_y(theta: f64) -> Mat3 {
    let (s, c) = sin_cos(theta);
    Mat3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// `Cz(theta)` of Eq 4: rotation about the z axis.
pub fn rot_z(theta: f64) -> Mat3 {
    let (s, c) = sin_cos(theta);
    Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Mirror of a point or free vector across the sagittal plane:
/// `(x, y, z) -> (-x, y, z)`, i.e. `M v` with `M = diag(-1, 1, 1)`.
#[inline]
pub fn mirror_vector(v: &Vec3) -> Vec3 {
    Vec3::new(-v.x, v.y, v.z)
}

/// Mirror of a rotation across the sagittal plane: `M R M`, again a proper
/// rotation. It negates the entries with exactly one index equal to x.
#[inline]
pub fn mirror_rotation(r: &Mat3) -> Mat3 {
    let mut m = *r;
    m[(0, 1)] = -m[(0, 1)];
    m[(0, 2)] = -m[(0, 2)];
    m[(1, 0)] = -m[(1, 0)];
    m[(2, 0)] = -m[(2, 0)];
    m
}

/// Checks that `r` is a proper rotation within `tol` (entries of `R^T R - I`
/// and `det R - 1`).
pub(crate) fn check_rotation(r: &Mat3, tol: f64) -> crate::Result<()> {
    if !r.iter().all(|v| v.is_finite()) {
        return Err(crate::Error::NonFinite { what: "rotation" });
    }
    let e = r.transpose() * r - Mat3::identity();
    let orth = e.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let det = r.determinant();
    if orth > tol || (det - 1.0).abs() > tol {
        return Err(crate::Error::NotARotation {
            orthogonality_error: orth,
            determinant: det,
            tolerance: tol,
        });
    }
    Ok(())
}

#[inline]
pub(crate) fn finite3(v: &Vec3, what: &'static str) -> crate::Result<()> {
    if v.x.is_finite() && v.y.is_finite() && v.z.is_finite() {
        Ok(())
    } else {
        Err(crate::Error::NonFinite { what })
    }
}

#[inline]
pub(crate) fn finite_joints(q: &crate::Joints, what: &'static str) -> crate::Result<()> {
    // One sum is finite only if every term is; cheaper than seven branches.
    let s: f64 = q.iter().map(|v| v * 0.0).sum();
    if s == 0.0 {
        Ok(())
    } else {
        Err(crate::Error::NonFinite { what })
    }
}
