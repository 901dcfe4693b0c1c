//! Forward kinematics, Eqs 1-6, and the joint axes.

use crate::math::{
    fast_range, finite_joints, mirror_rotation, mirror_vector, sin_cos_fast_n, sin_cos_n,
};
use crate::model::{Arm, Side};
use crate::simd::{Real, SimdLevel, dispatch};
use crate::{Joints, Mat3, Result, Vec3};

/// A 3-vector of a kernel number type (`f64`, or one number per posture).
pub(crate) type V3<T> = nalgebra::Vector3<T>;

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

/// Sines and cosines of the seven joint angles, from one padded
/// eight-lane pass of the vectorised kernel (no remainder loop).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Trig<T = f64> {
    pub s: [T; 7],
    pub c: [T; 7],
}

impl Trig {
    #[inline(always)]
    pub(crate) fn new(q: &Joints) -> Trig {
        Trig::from_lanes(sin_cos_n(&Trig::lanes(q)))
    }

    /// [`finite_joints`] and [`Trig::new`] in one: the fast kernel's range
    /// test already rejects NaN and infinities, so the finiteness check only
    /// runs off the fast path (same error, same result).
    ///
    /// # Errors
    /// [`crate::Error::NonFinite`] (`"q"`) if `q` holds a NaN or an infinity.
    #[inline(always)]
    pub(crate) fn checked(q: &Joints) -> Result<Trig> {
        let x = Trig::lanes(q);
        if fast_range(&x) {
            Ok(Trig::from_lanes(sin_cos_fast_n(&x)))
        } else {
            finite_joints(q, "q")?;
            Ok(Trig::from_lanes(sin_cos_n(&x)))
        }
    }

    /// The seven angles padded to eight lanes so the vectorised kernel has
    /// no remainder.
    #[inline(always)]
    fn lanes(q: &Joints) -> [f64; 8] {
        [q[0], q[1], q[2], q[3], q[4], q[5], q[6], 0.0]
    }

    #[inline(always)]
    pub(crate) fn from_lanes((s, c): ([f64; 8], [f64; 8])) -> Trig {
        Trig {
            s: [s[0], s[1], s[2], s[3], s[4], s[5], s[6]],
            c: [c[0], c[1], c[2], c[3], c[4], c[5], c[6]],
        }
    }
}

/// The right arm's frame columns and joint axes, written out as scalar
/// expressions of the sines and cosines (Eqs 1-3).
///
/// Everything is built from `Vec3::new` of products, never from matrix
/// products: after inlining, LLVM keeps each entry a scalar and drops the
/// ones a caller does not read (gravity reads only x and y), where a
/// `Mat3` product would be packed and shuffled as a whole.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Links<T: Real = f64> {
    /// Columns of `C_e`.
    pub e0: V3<T>,
    pub e1: V3<T>,
    pub e2: V3<T>,
    /// Columns 1 and 2 of `C_w` (column 0 is `e0`).
    pub w1: V3<T>,
    pub w2: V3<T>,
    /// Columns of `C_h`; `h0` is also the axis of joint 7.
    pub h0: V3<T>,
    pub h1: V3<T>,
    pub h2: V3<T>,
    /// Axis of joint 6, `C_w Cz(t5) j`.
    pub j6: V3<T>,
    /// `(c1, s1)`: joint 2's axis is `(0, c1, s1)`.
    pub c1: T,
    pub s1: T,
}

/// Columns of `C_e = Cx(t1) Cy(t2) Cz(t3)` (Eq 1) and columns 1 and 2 of
/// `C_w = C_e Cx(t4)` (Eq 2; column 0 is `e0`), `[e0, e1, e2, w1, w2]`, from
/// the sines and cosines of t1..t4 as scalar expressions. Shared by FK, the
/// statics and IK (which has the sines and cosines without the angles).
#[inline(always)]
pub(crate) fn upper_frames<T: Real>(s: [T; 4], c: [T; 4]) -> [V3<T>; 5] {
    let [s1, s2, s3, s4] = s;
    let [c1, c2, c3, c4] = c;
    let s1s2 = s1 * s2;
    let c1s2 = c1 * s2;
    let e0 = V3::new(c2 * c3, c1 * s3 + s1s2 * c3, s1 * s3 - c1s2 * c3);
    let e1 = V3::new(-c2 * s3, c1 * c3 - s1s2 * s3, s1 * c3 + c1s2 * s3);
    let e2 = V3::new(s2, -s1 * c2, c1 * c2);
    let w1 = V3::new(
        e1.x * c4 + e2.x * s4,
        e1.y * c4 + e2.y * s4,
        e1.z * c4 + e2.z * s4,
    );
    let w2 = V3::new(
        e2.x * c4 - e1.x * s4,
        e2.y * c4 - e1.y * s4,
        e2.z * c4 - e1.z * s4,
    );
    [e0, e1, e2, w1, w2]
}

/// `C_w a` for a column `a` of the wrist's turn, from the columns of `C_w`.
#[inline(always)]
fn turn<T: Real>(e0: &V3<T>, w1: &V3<T>, w2: &V3<T>, a: [T; 3]) -> V3<T> {
    V3::new(
        e0.x * a[0] + w1.x * a[1] + w2.x * a[2],
        e0.y * a[0] + w1.y * a[1] + w2.y * a[2],
        e0.z * a[0] + w1.z * a[1] + w2.z * a[2],
    )
}

impl<T: Real> Links<T> {
    #[inline(always)]
    pub(crate) fn new(t: &Trig<T>) -> Links<T> {
        let [s1, _, _, _, s5, s6, s7] = t.s;
        let [c1, _, _, _, c5, c6, c7] = t.c;
        let [e0, e1, e2, w1, w2] = upper_frames(
            [t.s[0], t.s[1], t.s[2], t.s[3]],
            [t.c[0], t.c[1], t.c[2], t.c[3]],
        );
        // A = Cz(t5) Cy(t6) Cx(t7), the wrist's own turn; C_h = C_w A, Eq 3.
        let s6s7 = s6 * s7;
        let s6c7 = s6 * c7;
        let a0 = [c5 * c6, s5 * c6, -s6];
        let a1 = [c5 * s6s7 - s5 * c7, s5 * s6s7 + c5 * c7, c6 * s7];
        let a2 = [c5 * s6c7 + s5 * s7, s5 * s6c7 - c5 * s7, c6 * c7];
        // `turn` is a function, not a closure: closures are not always
        // inlined into the SIMD kernels, and a call there passes every lane
        // through memory.
        let j6 = V3::new(
            w1.x * c5 - e0.x * s5,
            w1.y * c5 - e0.y * s5,
            w1.z * c5 - e0.z * s5,
        );
        Links {
            e0,
            e1,
            e2,
            w1,
            w2,
            h0: turn(&e0, &w1, &w2, a0),
            h1: turn(&e0, &w1, &w2, a1),
            h2: turn(&e0, &w1, &w2, a2),
            j6,
            c1,
            s1,
        }
    }

    /// Elbow, wrist and prehension points (Eqs 5-6): every link lies along
    /// `-z` of its own frame.
    #[inline(always)]
    pub(crate) fn points(&self, lengths: &[f64; 3]) -> (V3<T>, V3<T>, V3<T>) {
        let [l1, l2, l3] = lengths.map(T::splat);
        let pe = V3::new(-l1 * self.e2.x, -l1 * self.e2.y, -l1 * self.e2.z);
        let pw = V3::new(
            pe.x - l2 * self.w2.x,
            pe.y - l2 * self.w2.y,
            pe.z - l2 * self.w2.z,
        );
        let ph = V3::new(
            pw.x - l3 * self.h2.x,
            pw.y - l3 * self.h2.y,
            pw.z - l3 * self.h2.z,
        );
        (pe, pw, ph)
    }

    /// The left arm's columns from the right arm's: `M C M` negates the x
    /// row of columns 1 and 2 and the y and z rows of column 0, so the pose
    /// built from them is [`Pose::mirrored`] of the right one, exactly.
    /// (Mirroring here, before the pose is built, keeps `fk` to one
    /// construction of its 216-byte result instead of a build and a copy.)
    #[inline(always)]
    pub(crate) fn mirrored(&self) -> Links<T> {
        let col0 = |v: &V3<T>| V3::new(v.x, -v.y, -v.z);
        let col12 = |v: &V3<T>| V3::new(-v.x, v.y, v.z);
        Links {
            e0: col0(&self.e0),
            e1: col12(&self.e1),
            e2: col12(&self.e2),
            w1: col12(&self.w1),
            w2: col12(&self.w2),
            h0: col0(&self.h0),
            h1: col12(&self.h1),
            h2: col12(&self.h2),
            // Not part of a pose; kept as the right arm's.
            j6: self.j6,
            c1: self.c1,
            s1: self.s1,
        }
    }

    /// The numbers of [`Links::pose`] as one flat row: elbow, wrist and
    /// hand points, then `C_e`, `C_w` and `C_h`, each row-major (the layout
    /// of [`crate::batch::fk_into`]). The same values as the pose's, read
    /// from the same columns.
    #[inline(always)]
    pub(crate) fn pose_row(&self, lengths: &[f64; 3]) -> [T; 36] {
        let (pe, pw, ph) = self.points(lengths);
        let z = T::splat(0.0);
        let mut r = [z; 36];
        for i in 0..3 {
            r[i] = pe[i];
            r[3 + i] = pw[i];
            r[6 + i] = ph[i];
            let frames = [
                [self.e0, self.e1, self.e2],
                [self.e0, self.w1, self.w2],
                [self.h0, self.h1, self.h2],
            ];
            for (k, cols) in frames.iter().enumerate() {
                for (j, col) in cols.iter().enumerate() {
                    r[9 + 9 * k + 3 * i + j] = col[i];
                }
            }
        }
        r
    }
}

impl Links {
    /// The seven joint axes (right arm).
    #[inline(always)]
    pub(crate) fn axes(&self) -> [Vec3; 7] {
        [
            Vec3::x(),
            Vec3::new(0.0, self.c1, self.s1),
            self.e2,
            self.e0,
            self.w2,
            self.j6,
            self.h0,
        ]
    }

    /// The pose these columns describe (right arm, or left after
    /// [`Links::mirrored`]).
    #[inline(always)]
    pub(crate) fn pose(&self, lengths: &[f64; 3]) -> Pose {
        let (elbow, wrist, hand) = self.points(lengths);
        Pose {
            elbow_rotation: Mat3::from_columns(&[self.e0, self.e1, self.e2]),
            wrist_rotation: Mat3::from_columns(&[self.e0, self.w1, self.w2]),
            hand_rotation: Mat3::from_columns(&[self.h0, self.h1, self.h2]),
            elbow,
            wrist,
            hand,
        }
    }
}

/// The right arm's chain with its points and axes, for the functions that
/// use most of it (potential energy, joint axes).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chain {
    pub pe: Vec3,
    pub pw: Vec3,
    pub ph: Vec3,
    /// Axes of joints 1..7 (right arm).
    pub axes: [Vec3; 7],
}

impl Chain {
    #[inline]
    pub(crate) fn new(lengths: &[f64; 3], q: &Joints) -> Chain {
        let l = Links::new(&Trig::new(q));
        let (pe, pw, ph) = l.points(lengths);
        Chain {
            pe,
            pw,
            ph,
            axes: l.axes(),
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
/// For an arm built from a chain ([`Arm::from_chain`]) everything is in the
/// chain's base frame: `elbow_rotation` and `wrist_rotation` are melarm's
/// frames of the upper arm and forearm (`z` along minus the link, `x` the
/// elbow axis), `hand_rotation` the tool frame and `hand` the tool point.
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
pub fn fk(arm: &Arm, q: &Joints) -> Result<Pose> {
    if let Some(srs) = arm.chain() {
        finite_joints(q, "q")?;
        let p = srs.pose(&arm.lengths(), &(*q).into());
        let pose = Pose {
            elbow_rotation: p.frames[2],
            wrist_rotation: p.frames[3],
            hand_rotation: p.tip_rotation,
            elbow: p.elbow,
            wrist: p.wrist,
            hand: p.tip,
        };
        return Ok(match arm.side() {
            Side::Right => pose,
            Side::Left => pose.mirrored(),
        });
    }
    // The same code built for each SIMD level (see crate::simd), at most
    // AVX2 for one posture (SimdLevel::single); every level gives the same
    // bits.
    dispatch!(SimdLevel::single(), _N => fk_impl(arm, q))
}

#[inline(always)]
fn fk_impl(arm: &Arm, q: &Joints) -> Result<Pose> {
    let l = Links::new(&Trig::checked(q)?);
    let l = match arm.side() {
        Side::Right => l,
        Side::Left => l.mirrored(),
    };
    Ok(l.pose(&arm.lengths()))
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
    let (mut axes, mut points) = match arm.chain() {
        Some(srs) => {
            let p = srs.pose(&arm.lengths(), &(*q).into());
            (p.axes, core::array::from_fn(|i| p.centre(i)))
        }
        None => {
            let ch = Chain::new(&arm.lengths(), q);
            (ch.axes, core::array::from_fn(|i| ch.point(i)))
        }
    };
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
