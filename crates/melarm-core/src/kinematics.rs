//! Forward kinematics, Eqs 1-6, and the joint axes.

use crate::math::{finite_joints, mirror_rotation, mirror_vector, sin_cos_n};
use crate::model::{Arm, Side};
use crate::{Joints, Mat3, Result, Vec3};

/// Where the arm is: the three rotation matrices of Eqs 1-3 and the three
/// points of Eq 6, in the arm's own shoulder frame (S for the right arm, S'
/// for the left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// `C_e = Cx(t1) Cy(t2) Cz(t3)`, Eq 1: the upper arm's frame.
    pub elbow_rotation: Mat3,
    /// `C_w = C_e Cx(t4)`, Eq 2: the forearm's frame.
    pub wrist_rotation: Mat3,
    /// `C_h = C_w Cz(t5) Cy(t6) Cx(t7)`, Eq 3: the hand's frame, the `K` of
    /// Eqs 9-11.
    pub hand_rotation: Mat3,
    /// Elbow point `P_e = y10`, metres.
    pub elbow: Vec3,
    /// Wrist point `P_w = y10 + y20`, metres.
    pub wrist: Vec3,
    /// Prehension point `P_h = y10 + y20 + y30`, metres.
    pub hand: Vec3,
}

/// The seven joint axes (unit vectors, the positive sense of each angle) and
/// one point on each, in the arm's shoulder frame.
///
/// Joints 1-3 turn about axes through S, joint 4 through E, joints 5-7
/// through W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointAxes {
    /// Unit axis of joint `i + 1`.
    pub axes: [Vec3; 7],
    /// A point on the axis of joint `i + 1`.
    pub points: [Vec3; 7],
}

/// The right arm's chain, evaluated once and shared by FK, statics and IK
/// checks. Left-arm results are mirrored from it at the boundary.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chain {
    pub ce: Mat3,
    pub cw: Mat3,
    pub ch: Mat3,
    pub pe: Vec3,
    pub pw: Vec3,
    pub ph: Vec3,
    /// Axes of joints 1..7 (right arm).
    pub axes: [Vec3; 7],
}

impl Chain {
    /// Evaluates the right-arm chain. Products are written out because most
    /// entries of `Cx Cy Cz` are single products of sines and cosines.
    #[inline]
    pub(crate) fn new(lengths: &[f64; 3], q: &Joints) -> Chain {
        // Padded to eight lanes so the vectorised kernel has no remainder.
        let (s, c) = sin_cos_n(&[q[0], q[1], q[2], q[3], q[4], q[5], q[6], 0.0]);
        let [s1, s2, s3, s4, s5, s6, s7, _] = s;
        let [c1, c2, c3, c4, c5, c6, c7, _] = c;
        Chain::from_sin_cos(
            lengths,
            [s1, s2, s3, s4, s5, s6, s7],
            [c1, c2, c3, c4, c5, c6, c7],
        )
    }

    #[inline]
    pub(crate) fn from_sin_cos(lengths: &[f64; 3], s: [f64; 7], c: [f64; 7]) -> Chain {
        let [s1, s2, s3, s4, s5, s6, s7] = s;
        let [c1, c2, c3, c4, c5, c6, c7] = c;
        let [l1, l2, l3] = *lengths;
        // C_e = Cx(t1) Cy(t2) Cz(t3), Eq 1.
        let s1s2 = s1 * s2;
        let c1s2 = c1 * s2;
        let e0 = Vec3::new(c2 * c3, c1 * s3 + s1s2 * c3, s1 * s3 - c1s2 * c3);
        let e1 = Vec3::new(-c2 * s3, c1 * c3 - s1s2 * s3, s1 * c3 + c1s2 * s3);
        let e2 = Vec3::new(s2, -s1 * c2, c1 * c2);
        // C_w = C_e Cx(t4), Eq 2: only columns 1 and 2 change.
        let w1 = e1 * c4 + e2 * s4;
        let w2 = e2 * c4 - e1 * s4;
        // Cz(t5) Cy(t6) Cx(t7), the wrist's own turn.
        let s6s7 = s6 * s7;
        let s6c7 = s6 * c7;
        let a0 = Vec3::new(c5 * c6, s5 * c6, -s6);
        let a1 = Vec3::new(c5 * s6s7 - s5 * c7, s5 * s6s7 + c5 * c7, c6 * s7);
        let a2 = Vec3::new(c5 * s6c7 + s5 * s7, s5 * s6c7 - c5 * s7, c6 * c7);
        let cw = Mat3::from_columns(&[e0, w1, w2]);
        let ch = cw * Mat3::from_columns(&[a0, a1, a2]);
        // Eqs 5-6: every link lies along -z of its own frame.
        let pe = e2 * -l1;
        let pw = pe - w2 * l2;
        let ph = pw - ch.column(2) * l3;
        let axes = [
            Vec3::x(),
            Vec3::new(0.0, c1, s1),
            e2,
            e0,
            w2,
            w1 * c5 - e0 * s5,
            cw * a0,
        ];
        Chain {
            ce: Mat3::from_columns(&[e0, e1, e2]),
            cw,
            ch,
            pe,
            pw,
            ph,
            axes,
        }
    }

    /// The point on joint `i`'s axis used by the statics: S, E or W.
    #[inline]
    pub(crate) fn point(&self, i: usize) -> Vec3 {
        match i {
            0..=2 => Vec3::zeros(),
            3 => self.pe,
            _ => self.pw,
        }
    }

    pub(crate) fn pose(&self) -> Pose {
        Pose {
            elbow_rotation: self.ce,
            wrist_rotation: self.cw,
            hand_rotation: self.ch,
            elbow: self.pe,
            wrist: self.pw,
            hand: self.ph,
        }
    }
}

impl Pose {
    /// The mirror image across the sagittal plane (right pose to left pose
    /// and back).
    pub fn mirrored(&self) -> Pose {
        Pose {
            elbow_rotation: mirror_rotation(&self.elbow_rotation),
            wrist_rotation: mirror_rotation(&self.wrist_rotation),
            hand_rotation: mirror_rotation(&self.hand_rotation),
            elbow: mirror_vector(&self.elbow),
            wrist: mirror_vector(&self.wrist),
            hand: mirror_vector(&self.hand),
        }
    }
}

/// Forward kinematics, Eqs 1-6: the rotations `C_e`, `C_w`, `C_h` and the
/// points `P_e`, `P_w`, `P_h` for joint angles `q` (radians).
///
/// Joint limits are not checked here (see [`crate::within_limits`]): FK is
/// defined for every angle.
///
/// # Errors
/// [`crate::Error::NonFinite`] if `q` holds a NaN or an infinity.
///
/// # Example
/// ```
/// use melarm_core::{Arm, Joints, Side, fk};
/// let arm = Arm::melarm(Side::Right);
/// // All angles zero: the arm hangs straight down.
/// let pose = fk(&arm, &Joints::zeros()).unwrap();
/// assert!((pose.hand.z + 0.630 + 0.550 + 0.300).abs() < 1e-12);
/// ```
#[inline]
pub fn fk(arm: &Arm, q: &Joints) -> Result<Pose> {
    finite_joints(q, "q")?;
    let pose = Chain::new(&arm.lengths(), q).pose();
    Ok(match arm.side() {
        Side::Right => pose,
        Side::Left => pose.mirrored(),
    })
}

/// The seven joint axes and a point on each (S for joints 1-3, E for 4, W
/// for 5-7), in the arm's shoulder frame.
///
/// Right arm: `j1 = i`, `j2 = Cx(t1) j`, `j3 = Cx(t1) Cy(t2) k`,
/// `j4 = C_e i`, `j5 = C_w k`, `j6 = C_w Cz(t5) j`, `j7 = C_w Cz(t5) Cy(t6) i`
/// (the vectors that Eqs 12-25 dot the moments with). For the left arm the
/// points are mirrored and the axes are `-M j`, because a mirror turns the
/// positive sense of a rotation around.
///
/// # Errors
/// [`crate::Error::NonFinite`] if `q` holds a NaN or an infinity.
pub fn joint_axes(arm: &Arm, q: &Joints) -> Result<JointAxes> {
    finite_joints(q, "q")?;
    let ch = Chain::new(&arm.lengths(), q);
    let mut axes = ch.axes;
    let mut points = [Vec3::zeros(); 7];
    for (i, p) in points.iter_mut().enumerate() {
        *p = ch.point(i);
    }
    if arm.side() == Side::Left {
        for a in &mut axes {
            *a = -mirror_vector(a);
        }
        for p in &mut points {
            *p = mirror_vector(p);
        }
    }
    Ok(JointAxes { axes, points })
}
