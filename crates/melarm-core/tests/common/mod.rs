//! Shared helpers of the integration tests: a tiny deterministic generator
//! (so failures reproduce without a seed file) and reference computations.
#![allow(dead_code)]

use melarm_core::{Arm, JointLimits, Joints, Mat3, Vec3};
use nalgebra::{Rotation3, Unit};

/// xorshift64*: deterministic, dependency-free sampling for the tests.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Joint angles uniformly within the given limits.
    pub fn joints_in(&mut self, lim: &JointLimits) -> Joints {
        Joints::from_fn(|i, _| self.range(lim.lower[i], lim.upper[i]))
    }
    /// Joint angles uniformly in (-pi, pi) each.
    pub fn joints_any(&mut self) -> Joints {
        Joints::from_fn(|_, _| self.range(-3.1, 3.1))
    }
    /// A uniformly random rotation (from a random unit quaternion).
    pub fn rotation(&mut self) -> Mat3 {
        loop {
            let q = nalgebra::Vector4::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let n = q.norm();
            if n > 0.1 && n <= 1.0 {
                let uq = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    q[0], q[1], q[2], q[3],
                ));
                return *uq.to_rotation_matrix().matrix();
            }
        }
    }
}

/// Rotation about a unit axis by nalgebra's own axis-angle code: an
/// independent reference for Eq 4.
pub fn axis_angle(axis: Vec3, angle: f64) -> Mat3 {
    *Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).matrix()
}

/// Forward kinematics built from nalgebra's axis-angle rotations, joint by
/// joint (right arm): an independent reference for Eqs 1-6.
pub fn reference_fk(arm: &Arm, q: &Joints) -> (Mat3, Mat3, Mat3, Vec3, Vec3, Vec3) {
    let [l1, l2, l3] = arm.lengths();
    let (x, y, z) = (Vec3::x(), Vec3::y(), Vec3::z());
    let ce = axis_angle(x, q[0]) * axis_angle(y, q[1]) * axis_angle(z, q[2]);
    let cw = ce * axis_angle(x, q[3]);
    let ch = cw * axis_angle(z, q[4]) * axis_angle(y, q[5]) * axis_angle(x, q[6]);
    let pe = ce * Vec3::new(0.0, 0.0, -l1);
    let pw = pe + cw * Vec3::new(0.0, 0.0, -l2);
    let ph = pw + ch * Vec3::new(0.0, 0.0, -l3);
    (ce, cw, ch, pe, pw, ph)
}

pub fn max_abs(m: &Mat3) -> f64 {
    m.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

/// Rotation distance: largest entry of `A - B`.
pub fn rot_err(a: &Mat3, b: &Mat3) -> f64 {
    max_abs(&(a - b))
}

pub const DEG: f64 = std::f64::consts::PI / 180.0;
