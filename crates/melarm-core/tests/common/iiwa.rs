//! An arm shaped as the KUKA LBR iiwa 7 of pybullet's model, as numbers
//! (shared by the core's chain tests and the criterion benchmarks).
// Each includer uses part of it.
#![allow(dead_code)]

use melarm_core::{ChainJoint, ChainSpec, Frame, Vec3};

// The file's 11-digit right angle and half turn, not the constants.
#[allow(clippy::approx_constant)]
const HALF_PI: f64 = 1.57079632679;
#[allow(clippy::approx_constant)]
const PI_ISH: f64 = 3.14159265359;

/// A seven-joint arm shaped as the KUKA LBR iiwa 7 of pybullet's model
/// (its joint origins, axes, limits, masses and centres of gravity, with
/// the same 11-digit right angles, so the S-R-S form holds to about 5e-12).
pub fn iiwa() -> ChainSpec {
    iiwa_with(HALF_PI, PI_ISH)
}

/// [`iiwa`] with its right angles and half turns given as `half_pi` and
/// `pi`.
pub fn iiwa_with(half_pi: f64, pi: f64) -> ChainSpec {
    let j = |xyz: [f64; 3], rpy: [f64; 3], lim: f64, mass: f64, com: [f64; 3]| ChainJoint {
        origin: Frame::from_xyz_rpy(xyz, rpy),
        axis: Vec3::z(),
        lower: -lim,
        upper: lim,
        rate: 10.0,
        mass,
        com: Vec3::from(com),
    };
    let (a, b) = (2.96705972839, 2.09439510239);
    ChainSpec {
        joints: [
            j([0.0, 0.0, 0.1575], [0.0; 3], a, 4.0, [0.0, -0.03, 0.12]),
            j(
                [0.0, 0.0, 0.2025],
                [half_pi, 0.0, pi],
                b,
                4.0,
                [0.0003, 0.059, 0.042],
            ),
            j(
                [0.0, 0.2045, 0.0],
                [half_pi, 0.0, pi],
                a,
                3.0,
                [0.0, 0.03, 0.13],
            ),
            j(
                [0.0, 0.0, 0.2155],
                [half_pi, 0.0, 0.0],
                b,
                2.7,
                [0.0, 0.067, 0.034],
            ),
            j(
                [0.0, 0.1845, 0.0],
                [-half_pi, pi, 0.0],
                a,
                1.7,
                [0.0001, 0.021, 0.076],
            ),
            j(
                [0.0, 0.0, 0.2155],
                [half_pi, 0.0, 0.0],
                b,
                1.8,
                [0.0, 0.0006, 0.0004],
            ),
            j(
                [0.0, 0.081, 0.0],
                [-half_pi, pi, 0.0],
                3.05432619099,
                0.3,
                [0.0, 0.0, 0.02],
            ),
        ],
        tip: Frame::from_xyz_rpy([0.0, 0.0, 0.045], [0.0, 0.0, 0.0]),
        limited: true,
        gravity: 9.81,
    }
}
