//! The pure pieces of the cooperative transfer (Section 4): the grasp
//! geometry of Eq 26 as rigid transforms, and the guarded per-axis secant
//! correction of Eq 27.
//!
//! Frames: S is the right shoulder frame, S' the left one, parallel to S
//! (same handedness) with its origin at [`DualArm::left_shoulder`] in S. The
//! box frame B has its x axis from the left grip face to the right grip face.

use crate::math::{finite3, mirror_rotation};
use crate::{Error, Mat3, Result, Vec3};

/// Where the two shoulders are relative to each other.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DualArm {
    /// The left shoulder point S' in the right shoulder frame S, metres
    /// (the frames are parallel).
    pub left_shoulder: Vec3,
}

impl DualArm {
    /// Shoulders `separation` metres apart along `i`, the left one at
    /// `-separation i`.
    pub fn with_separation(separation: f64) -> DualArm {
        DualArm {
            left_shoulder: Vec3::new(-separation, 0.0, 0.0),
        }
    }
    /// A point given in S, expressed in S'.
    #[inline]
    pub fn right_to_left(&self, p: &Vec3) -> Vec3 {
        p - self.left_shoulder
    }
    /// A point given in S', expressed in S.
    #[inline]
    pub fn left_to_right(&self, p: &Vec3) -> Vec3 {
        p + self.left_shoulder
    }
}

/// A box pose in the right shoulder frame S.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxPose {
    /// Centre of the box, metres.
    pub center: Vec3,
    /// Box frame B in S (x from the left grip face to the right one).
    pub rotation: Mat3,
}

/// How the two hands hold the box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// `l0`: distance between the two prehension points, metres (the box's
    /// width between the gripped faces).
    pub width: f64,
    /// The right hand's rotation in the box frame. The left hand's is its
    /// mirror image `M H M`, so a symmetric box is held symmetrically.
    pub right_hand_in_box: Mat3,
}

impl Grasp {
    /// Hands with their x axes along the box's x axis, pointing forward and
    /// `pitch` radians below the horizontal (`pi/2`: straight down, the
    /// zero-angle hand; the 45-degree band of feasible boxes of
    /// `docs/paper.md` uses `pi/4`).
    pub fn pointing(width: f64, pitch: f64) -> Grasp {
        let (s, c) = crate::math::sin_cos(pitch);
        // -k3 is where the hand points: (0, cos p, -sin p).
        let k1 = Vec3::x();
        let k3 = Vec3::new(0.0, -c, s);
        let k2 = k3.cross(&k1);
        Grasp {
            width,
            right_hand_in_box: Mat3::from_columns(&[k1, k2, k3]),
        }
    }

    /// The left hand's rotation in the box frame, `M H M`.
    #[inline]
    pub fn left_hand_in_box(&self) -> Mat3 {
        mirror_rotation(&self.right_hand_in_box)
    }
}

/// Hand targets for both arms, each in its own shoulder frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandTargets {
    /// Right prehension point in S.
    pub right_position: Vec3,
    /// Right hand rotation (same in S and S').
    pub right_rotation: Mat3,
    /// Left prehension point in S'.
    pub left_position: Vec3,
    /// Left hand rotation.
    pub left_rotation: Mat3,
}

/// Where the hands must be to hold a box at `pose`: the prehension points at
/// `center +/- (l0 / 2) x_B`, the hand rotations `R_B H` and `R_B M H M`.
pub fn grasp_targets(arms: &DualArm, grasp: &Grasp, pose: &BoxPose) -> HandTargets {
    let half = pose.rotation.column(0) * (0.5 * grasp.width);
    HandTargets {
        right_position: pose.center + half,
        right_rotation: pose.rotation * grasp.right_hand_in_box,
        left_position: arms.right_to_left(&(pose.center - half)),
        left_rotation: pose.rotation * grasp.left_hand_in_box(),
    }
}

/// The box pose (in S) implied by the left hand's pose (prehension point in
/// S' and rotation), if the box is rigidly held as `grasp` says.
pub fn box_from_left_hand(
    arms: &DualArm,
    grasp: &Grasp,
    left_position: &Vec3,
    left_rotation: &Mat3,
) -> BoxPose {
    let rotation = left_rotation * grasp.left_hand_in_box().transpose();
    let center = arms.left_to_right(left_position) + rotation.column(0) * (0.5 * grasp.width);
    BoxPose { center, rotation }
}

/// Eq 26 as a rigid transform: the right prehension point, expressed in the
/// left shoulder frame S', implied by the left hand's pose through the held
/// box: `P'_h + l0 x_B`, with `x_B` the box's x axis recovered from the left
/// hand's rotation. (The paper prints `-l0 h1`, measuring x the other way.)
pub fn right_point_in_left_frame(
    grasp: &Grasp,
    left_position: &Vec3,
    left_rotation: &Mat3,
) -> Vec3 {
    let rotation = left_rotation * grasp.left_hand_in_box().transpose();
    left_position + rotation.column(0) * grasp.width
}

/// Guards of the Eq 27 secant correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecantGuard {
    /// Largest correction per axis and step, metres.
    pub max_step: f64,
    /// Smallest force change (newtons) the secant may divide by; below it the
    /// compliance fallback is used.
    pub min_force_change: f64,
    /// Fallback compliance, metres per newton: the step `compliance * F`
    /// used to start the secant and whenever it is undefined or unphysical.
    pub compliance: f64,
    /// Forces below this magnitude (newtons) are not corrected (noise floor).
    pub deadband: f64,
}

impl Default for SecantGuard {
    /// 2 mm per step, 0.5 N, 0.1 mm/N, 1 N.
    fn default() -> Self {
        SecantGuard {
            max_step: 0.002,
            min_force_change: 0.5,
            compliance: 1e-4,
            deadband: 1.0,
        }
    }
}

/// Eq 27, the per-axis secant step toward zero force, guarded.
///
/// `force` is the force the box exerts on the slave's prehension point at
/// step j (the `z_f` of Eqs 19-25, expected load already subtracted),
/// `previous_force` at step j-1, and `previous_correction` the correction
/// applied between them. Per axis the secant is
/// `d_{j+1} = -F_j / (F_j - F_{j-1}) d_j` (the sign the printed form drops).
/// It is used only when the force change is at least `min_force_change`, the
/// previous correction is non-zero, and the implied stiffness
/// `(F_j - F_{j-1}) / d_j` is negative (pushing into the box makes it push
/// back); otherwise the step is `compliance * F_j`. Every step is clamped to
/// `+/- max_step`, and forces within the deadband give no step.
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite input, [`Error::InvalidParameter`]
/// for a negative or non-finite guard value.
pub fn secant_correction(
    guard: &SecantGuard,
    force: &Vec3,
    previous_force: &Vec3,
    previous_correction: &Vec3,
) -> Result<Vec3> {
    finite3(force, "force")?;
    finite3(previous_force, "previous force")?;
    finite3(previous_correction, "previous correction")?;
    for (name, v) in [
        ("max_step", guard.max_step),
        ("min_force_change", guard.min_force_change),
        ("compliance", guard.compliance),
        ("deadband", guard.deadband),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(Error::InvalidParameter {
                name,
                value: v,
                reason: "must be finite and not negative",
            });
        }
    }
    let mut d = Vec3::zeros();
    for a in 0..3 {
        let f = force[a];
        if f.abs() <= guard.deadband {
            continue;
        }
        let df = f - previous_force[a];
        let dp = previous_correction[a];
        let step = if df.abs() >= guard.min_force_change && dp != 0.0 && df / dp < 0.0 {
            -f / df * dp
        } else {
            guard.compliance * f
        };
        d[a] = step.clamp(-guard.max_step, guard.max_step);
    }
    Ok(d)
}
