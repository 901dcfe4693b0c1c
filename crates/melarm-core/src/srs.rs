//! Any spherical-revolute-spherical (S-R-S) arm, from a chain of joints.
//!
//! MELARM is one arm of a family: three shoulder axes that meet at one point
//! S, an elbow axis, three wrist axes that meet at one point W, the upper
//! arm along the third shoulder axis and the forearm along the first wrist
//! axis (the KUKA LBR iiwa, the DLR LWR and many humanoid arms). Every such
//! arm is MELARM's chain of Eqs 1-6 seen through fixed transforms: a base
//! rotation `R_b` that carries melarm's shoulder frame into the arm's base
//! frame, a sign and a zero offset on each joint (`t_i = d_i q_i + o_i`,
//! where `t` are the angles of Eqs 1-3 and `q` the arm's own), link lengths
//! `l1 = |SE|` and `l2 = |EW|`, and a tool offset and rotation fixed to the
//! last body. [`Arm::from_chain`] finds those transforms from the joints as a
//! robot description (URDF) states them, refuses an arm that is not S-R-S
//! with an error naming the joints and how far off they are, and checks the
//! result against the chain it came from.
//!
//! The bodies' masses and centres of gravity may lie anywhere (a URDF's
//! inertials), not only on the link lines as in Eqs 12-18; the statics of
//! such an arm sum the seven bodies' weights directly.

use crate::error::{Error, Result};
use crate::math::{atan2, finite3, rot_x, rot_y, rot_z, sin_cos};
use crate::model::{Arm, ArmParams, JointLimits, MAX_GRAVITY, MAX_LENGTH, MAX_MASS, Side};
use crate::{Mat3, Vec3};

/// How far an arm may be from an exact S-R-S arm and still be taken as one:
/// the cosine between axes that must be perpendicular, and the distances
/// between axes that must meet, as a fraction of the arm's reach
/// (`l1 + l2` plus the tool offset). The arm is then solved as the exact
/// S-R-S arm nearest to it, whose points differ from the chain's by at most
/// about this fraction of the reach ([`Arm::chain_residual`] gives the
/// actual difference).
pub const SRS_TOLERANCE: f64 = 1e-9;

/// A rigid transform: `x -> rotation * x + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// The rotation, a proper orthonormal matrix.
    pub rotation: Mat3,
    /// The translation, metres.
    pub translation: Vec3,
}

impl Default for Frame {
    fn default() -> Self {
        Frame::IDENTITY
    }
}

impl Frame {
    /// The identity transform.
    pub const IDENTITY: Frame = Frame {
        rotation: Mat3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vec3::new(0.0, 0.0, 0.0),
    };

    /// A transform from a translation and URDF's fixed-axis roll, pitch and
    /// yaw (radians): `rotation = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Frame {
        Frame {
            rotation: rot_z(rpy[2]) * rot_y(rpy[1]) * rot_x(rpy[0]),
            translation: Vec3::new(xyz[0], xyz[1], xyz[2]),
        }
    }

    /// `self * other`: first `other`, then `self`.
    pub fn then(&self, other: &Frame) -> Frame {
        Frame {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// The image of point `p`.
    pub fn point(&self, p: &Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }
}

/// One revolute joint of a chain, as a robot description states it, with
/// the body it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainJoint {
    /// The joint's frame in its parent body's frame at zero angle (URDF's
    /// joint `origin`; for joint 1, the parent is the arm's base frame).
    pub origin: Frame,
    /// The joint's axis in its own frame (URDF's `axis`), any non-zero
    /// length: the positive sense of the angle.
    pub axis: Vec3,
    /// Lower limit, radians (used when [`ChainSpec::limited`]).
    pub lower: f64,
    /// Upper limit, radians.
    pub upper: f64,
    /// Largest rate, rad/s.
    pub rate: f64,
    /// Mass of the body the joint moves up to the next joint (its child
    /// link and every link fixed to it), kilograms.
    pub mass: f64,
    /// That body's centre of gravity in the joint's frame, metres.
    pub com: Vec3,
}

impl Default for ChainJoint {
    fn default() -> Self {
        ChainJoint {
            origin: Frame::IDENTITY,
            axis: Vec3::z(),
            lower: -core::f64::consts::PI,
            upper: core::f64::consts::PI,
            rate: 1.0,
            mass: 0.0,
            com: Vec3::zeros(),
        }
    }
}

/// A seven-joint chain: the input of [`Arm::from_chain`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChainSpec {
    /// The joints from the base outwards.
    pub joints: [ChainJoint; 7],
    /// The tool frame (the point IK places and FK reports, and its
    /// orientation) in the last joint's frame.
    pub tip: Frame,
    /// Whether the joints' `lower` and `upper` limits apply.
    pub limited: bool,
    /// Magnitude of gravity, m/s^2, along `-z` of the base frame.
    pub gravity: f64,
}

/// The joint axes of Table 1's chain at zero angle, each in its own frame:
/// `x, y, z` at the shoulder, `x` at the elbow, `z, y, x` at the wrist.
const MELARM_AXES: [Vec3; 7] = [
    Vec3::new(1.0, 0.0, 0.0),
    Vec3::new(0.0, 1.0, 0.0),
    Vec3::new(0.0, 0.0, 1.0),
    Vec3::new(1.0, 0.0, 0.0),
    Vec3::new(0.0, 0.0, 1.0),
    Vec3::new(0.0, 1.0, 0.0),
    Vec3::new(1.0, 0.0, 0.0),
];

impl ChainSpec {
    /// Table 1's chain (Eqs 1-6) with the numbers of `p` (the right arm:
    /// `p.side` is not used): identity joint origins but for the elbow's
    /// and the wrist's, `l1` and `l2` along `-z`, the tool `l3` along
    /// `-z`, the three links' masses on bodies 3, 4 and 7 at their
    /// centres of gravity. [`Arm::from_chain`] gives it back as the
    /// MELARM-form arm of `p`; a variant of it (a moved base, an offset)
    /// as a chain arm.
    pub fn melarm(p: &ArmParams) -> ChainSpec {
        let lim = p.limits;
        let mut joints = [ChainJoint::default(); 7];
        for (i, j) in joints.iter_mut().enumerate() {
            *j = ChainJoint {
                origin: Frame::IDENTITY,
                axis: MELARM_AXES[i],
                lower: lim.map_or(-core::f64::consts::PI, |l| l.lower[i]),
                upper: lim.map_or(core::f64::consts::PI, |l| l.upper[i]),
                rate: p.rates[i],
                mass: 0.0,
                com: Vec3::zeros(),
            };
        }
        let [l1, l2, l3] = p.lengths;
        joints[3].origin.translation = Vec3::new(0.0, 0.0, -l1);
        joints[4].origin.translation = Vec3::new(0.0, 0.0, -l2);
        for (body, link, l) in [(2, 0, l1), (3, 1, l2), (6, 2, l3)] {
            joints[body].mass = p.masses[link];
            joints[body].com = Vec3::new(0.0, 0.0, -p.com_ratios[link] * l);
        }
        ChainSpec {
            joints,
            tip: Frame {
                rotation: Mat3::identity(),
                translation: Vec3::new(0.0, 0.0, -l3),
            },
            limited: lim.is_some(),
            gravity: p.gravity,
        }
    }
}

/// The fixed transforms that make a chain MELARM's chain of Eqs 1-6, found
/// by [`Arm::from_chain`]. Crate-private: the arm's public accessors give
/// what a caller needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Srs {
    /// `R_b`: melarm's shoulder frame in the base frame.
    pub base: Mat3,
    /// The shoulder point S in the base frame.
    pub shoulder: Vec3,
    /// `d_i`: +1 or -1.
    pub dir: [f64; 7],
    /// `o_i`, radians.
    pub offset: [f64; 7],
    /// The tool point from W in the hand frame `C_h`.
    pub tool: Vec3,
    /// The tool frame in the hand frame `C_h`.
    pub tool_rotation: Mat3,
    /// Body masses, kilograms.
    pub mass: [f64; 7],
    /// Each body's centre of gravity from its joint's centre (S for bodies
    /// 1-3, E for 4, W for 5-7), in the body's melarm frame.
    pub com: [Vec3; 7],
    /// Largest distance between the chain's points and the solved arm's
    /// over the check postures, metres.
    pub residual: f64,
}

/// Everything about a posture of a chain arm, in the base frame of the
/// right-handed arm (a left arm mirrors it at the boundary).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChainPose {
    /// melarm's body frames `G_1 .. G_7` in the base frame.
    pub frames: [Mat3; 7],
    /// Joint axes in the arm's own sense of each angle.
    pub axes: [Vec3; 7],
    /// S, E, W.
    pub shoulder: Vec3,
    pub elbow: Vec3,
    pub wrist: Vec3,
    /// The tool point and frame.
    pub tip: Vec3,
    pub tip_rotation: Mat3,
}

impl ChainPose {
    /// The point on joint `i`'s axis about which the statics take moments.
    pub(crate) fn centre(&self, i: usize) -> Vec3 {
        match i {
            0..=2 => self.shoulder,
            3 => self.elbow,
            _ => self.wrist,
        }
    }
}

impl Srs {
    /// melarm's angles `t = d q + o`.
    #[inline]
    pub(crate) fn melarm_angles(&self, q: &[f64; 7]) -> [f64; 7] {
        core::array::from_fn(|i| self.dir[i] * q[i] + self.offset[i])
    }

    /// The posture at the arm's own angles `q` (right-handed), from the
    /// lengths `l1`, `l2`.
    pub(crate) fn pose(&self, lengths: &[f64; 3], q: &[f64; 7]) -> ChainPose {
        let t = self.melarm_angles(q);
        let sc: [(f64, f64); 7] = core::array::from_fn(|i| sin_cos(t[i]));
        let rx = |(s, c): (f64, f64)| Mat3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c);
        let ry = |(s, c): (f64, f64)| Mat3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
        let rz = |(s, c): (f64, f64)| Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let g1 = self.base * rx(sc[0]);
        let g2 = g1 * ry(sc[1]);
        let g3 = g2 * rz(sc[2]);
        let g4 = g3 * rx(sc[3]);
        let g5 = g4 * rz(sc[4]);
        let g6 = g5 * ry(sc[5]);
        let g7 = g6 * rx(sc[6]);
        let melarm_axes = [
            self.base.column(0).into_owned(),
            g1.column(1).into_owned(),
            g2.column(2).into_owned(),
            g3.column(0).into_owned(),
            g4.column(2).into_owned(),
            g5.column(1).into_owned(),
            g6.column(0).into_owned(),
        ];
        let axes = core::array::from_fn(|i| melarm_axes[i] * self.dir[i]);
        let [l1, l2, _] = *lengths;
        let elbow = self.shoulder - g3.column(2) * l1;
        let wrist = elbow - g4.column(2) * l2;
        ChainPose {
            frames: [g1, g2, g3, g4, g5, g6, g7],
            axes,
            shoulder: self.shoulder,
            elbow,
            wrist,
            tip: wrist + g7 * self.tool,
            tip_rotation: g7 * self.tool_rotation,
        }
    }

    /// Each body's centre of gravity in the base frame.
    pub(crate) fn coms(&self, p: &ChainPose) -> [Vec3; 7] {
        core::array::from_fn(|i| p.centre(i) + p.frames[i] * self.com[i])
    }
}

/// The chain's own forward kinematics: each joint's frame at angles `q`, the
/// tool frame last (base frame; used to find and check the S-R-S form).
fn chain_frames(spec: &ChainSpec, axes: &[Vec3; 7], q: &[f64; 7]) -> ([Frame; 7], Frame) {
    let mut frames = [Frame::IDENTITY; 7];
    let mut parent = Frame::IDENTITY;
    for i in 0..7 {
        let at_zero = parent.then(&spec.joints[i].origin);
        let turn = Frame {
            rotation: axis_rotation(&axes[i], q[i]),
            translation: Vec3::zeros(),
        };
        frames[i] = at_zero.then(&turn);
        parent = frames[i];
    }
    (frames, parent.then(&spec.tip))
}

/// Rotation by `angle` about the unit `axis` (Rodrigues).
fn axis_rotation(axis: &Vec3, angle: f64) -> Mat3 {
    let (s, c) = sin_cos(angle);
    let k = Mat3::new(
        0.0, -axis.z, axis.y, axis.z, 0.0, -axis.x, -axis.y, axis.x, 0.0,
    );
    Mat3::identity() + k * s + k * k * (1.0 - c)
}

/// The point nearest (least squares) to the lines through `points` along
/// the unit `axes`, and its largest distance from any of them.
fn nearest_point(points: &[Vec3], axes: &[Vec3]) -> (Vec3, f64) {
    let mut a = Mat3::zeros();
    let mut b = Vec3::zeros();
    for (p, u) in points.iter().zip(axes) {
        let m = Mat3::identity() - u * u.transpose();
        a += m;
        b += m * p;
    }
    let x = a.try_inverse().map_or(points[0], |inv| inv * b);
    let miss = points
        .iter()
        .zip(axes)
        .map(|(p, u)| line_distance(&x, p, u))
        .fold(0.0, f64::max);
    (x, miss)
}

/// Distance from `x` to the line through `p` along unit `u`.
fn line_distance(x: &Vec3, p: &Vec3, u: &Vec3) -> f64 {
    let d = x - p;
    (d - u * u.dot(&d)).norm()
}

/// The closest points of two lines (through `p` along unit `u`, through `r`
/// along unit `v`); `None` for parallel lines.
fn closest_points(p: &Vec3, u: &Vec3, r: &Vec3, v: &Vec3) -> Option<(Vec3, Vec3)> {
    let w = p - r;
    let b = u.dot(v);
    let den = 1.0 - b * b;
    if den <= 1e-12 {
        return None;
    }
    let (d, e) = (u.dot(&w), v.dot(&w));
    let s = (b * e - d) / den;
    let t = (e - b * d) / den;
    Some((p + u * s, r + v * t))
}

fn not_srs(joints: [u8; 2], what: &'static str, value: f64) -> Error {
    Error::NotSrs {
        joints,
        what,
        value,
        tolerance: SRS_TOLERANCE,
    }
}

/// A check posture for the solved form against the chain: every joint away
/// from zero, none at a special angle.
const CHECKS: [[f64; 7]; 3] = [
    [0.0; 7],
    [0.3, -0.7, 1.1, 0.9, -1.3, 0.5, 2.1],
    [-1.9, 1.2, -0.4, -1.7, 2.6, -0.8, -0.6],
];

fn check_joint(i: usize, j: &ChainJoint, limited: bool) -> Result<()> {
    const NAMES: [[&str; 4]; 7] = [
        [
            "joints[0].axis",
            "joints[0].origin",
            "joints[0].rate",
            "joints[0].mass",
        ],
        [
            "joints[1].axis",
            "joints[1].origin",
            "joints[1].rate",
            "joints[1].mass",
        ],
        [
            "joints[2].axis",
            "joints[2].origin",
            "joints[2].rate",
            "joints[2].mass",
        ],
        [
            "joints[3].axis",
            "joints[3].origin",
            "joints[3].rate",
            "joints[3].mass",
        ],
        [
            "joints[4].axis",
            "joints[4].origin",
            "joints[4].rate",
            "joints[4].mass",
        ],
        [
            "joints[5].axis",
            "joints[5].origin",
            "joints[5].rate",
            "joints[5].mass",
        ],
        [
            "joints[6].axis",
            "joints[6].origin",
            "joints[6].rate",
            "joints[6].mass",
        ],
    ];
    const LIMITS: [[&str; 2]; 7] = [
        ["joints[0].lower", "joints[0].upper"],
        ["joints[1].lower", "joints[1].upper"],
        ["joints[2].lower", "joints[2].upper"],
        ["joints[3].lower", "joints[3].upper"],
        ["joints[4].lower", "joints[4].upper"],
        ["joints[5].lower", "joints[5].upper"],
        ["joints[6].lower", "joints[6].upper"],
    ];
    let [axis, origin, rate, mass] = NAMES[i];
    let bad = |name, value, reason| {
        Err(Error::InvalidParameter {
            name,
            value,
            reason,
        })
    };
    finite3(&j.axis, axis)?;
    finite3(&j.origin.translation, origin)?;
    finite3(&j.com, "com")?;
    if !j.origin.rotation.iter().all(|v| v.is_finite()) {
        return Err(Error::NonFinite { what: origin });
    }
    crate::math::check_rotation(&j.origin.rotation, 1e-9)?;
    let n = j.axis.norm();
    if n.is_nan() || n <= 1e-12 {
        return bad(axis, n, "must not be zero");
    }
    if j.origin.translation.amax() > MAX_LENGTH || j.com.amax() > MAX_LENGTH {
        return bad(origin, j.origin.translation.amax(), "must be within 1e6 m");
    }
    if !(j.rate.is_finite() && j.rate > 0.0) {
        return bad(rate, j.rate, "must be finite and positive");
    }
    if !(j.mass.is_finite() && (0.0..=MAX_MASS).contains(&j.mass)) {
        return bad(mass, j.mass, "must lie in [0, 1e9] kg");
    }
    if limited {
        let [lo, hi] = LIMITS[i];
        if !j.lower.is_finite() {
            return bad(lo, j.lower, "must be finite");
        }
        if !j.upper.is_finite() {
            return bad(hi, j.upper, "must be finite");
        }
        if j.lower > j.upper {
            return bad(lo, j.lower, "lower limit exceeds upper limit");
        }
        if j.upper - j.lower > 2.0 * core::f64::consts::PI {
            return bad(hi, j.upper, "a range wider than a turn is not supported");
        }
    }
    Ok(())
}

impl Arm {
    /// An arm from a chain of seven revolute joints that is
    /// spherical-revolute-spherical within [`SRS_TOLERANCE`].
    ///
    /// The chain must have: axes 1-3 meeting at one point S and axes 5-7 at
    /// one point W, consecutive axes perpendicular (1-2, 2-3, 3-4, 4-5,
    /// 5-6, 6-7); the elbow axis 4 meeting axis 3 and axis 5 at one point
    /// E, so that the upper arm SE lies along axis 3 and the forearm EW
    /// along axis 5. Joint origins, axis signs, zero angles and the base
    /// transform are free. The bodies' centres of gravity may lie anywhere.
    ///
    /// The arm is right-handed ([`Side::Right`]); `with_side(Side::Left)`
    /// gives its mirror image across the base frame's `x = 0` plane.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] or [`Error::NonFinite`] for a value out
    /// of its domain (non-finite, a zero axis, a non-positive rate, a
    /// negative mass, a limit pair out of order, a range wider than a turn);
    /// [`Error::NotARotation`] for an origin whose rotation is not proper;
    /// [`Error::NotSrs`] naming the two joints whose axes miss the S-R-S
    /// form and by how much.
    pub fn from_chain(spec: &ChainSpec) -> Result<Arm> {
        for (i, j) in spec.joints.iter().enumerate() {
            check_joint(i, j, spec.limited)?;
        }
        if let Some(p) = melarm_params(spec) {
            // Exactly Table 1's chain with its own numbers: the MELARM-form
            // arm, with its closed forms and SIMD kernels.
            return Arm::new(p);
        }
        finite3(&spec.tip.translation, "tip")?;
        crate::math::check_rotation(&spec.tip.rotation, 1e-9)?;
        if !(spec.gravity.is_finite() && (0.0..=MAX_GRAVITY).contains(&spec.gravity)) {
            return Err(Error::InvalidParameter {
                name: "gravity",
                value: spec.gravity,
                reason: "must lie in [0, 1e3] m/s^2",
            });
        }
        // Scaled by the largest entry first, so that an axis of 1e300 does
        // not overflow its norm.
        let unit: [Vec3; 7] = core::array::from_fn(|i| {
            let a = spec.joints[i].axis;
            (a / a.amax()).normalize()
        });
        let (f0, tip0) = chain_frames(spec, &unit, &[0.0; 7]);
        let a: [Vec3; 7] = core::array::from_fn(|i| f0[i].rotation * unit[i]);
        let o: [Vec3; 7] = core::array::from_fn(|i| f0[i].translation);
        let pts = srs_points(&a, &o, &tip0.translation)?;
        let (s, e, w) = (pts.shoulder, pts.elbow, pts.wrist);
        let (base, dir, offset, frames0) =
            melarm_frames(&a, &((e - s) / pts.l1), &((w - e) / pts.l2));
        let g7 = frames0[6];
        let centre = |i: usize| match i {
            0..=2 => s,
            3 => e,
            _ => w,
        };
        let mut srs = Srs {
            base,
            shoulder: s,
            dir,
            offset,
            tool: g7.transpose() * (tip0.translation - w),
            tool_rotation: g7.transpose() * tip0.rotation,
            mass: core::array::from_fn(|i| spec.joints[i].mass),
            com: core::array::from_fn(|i| {
                frames0[i].transpose() * (f0[i].point(&spec.joints[i].com) - centre(i))
            }),
            residual: 0.0,
        };
        let lengths = [pts.l1, pts.l2, srs.tool.norm()];
        let residual = chain_residual(spec, &unit, &srs, &lengths, pts.reach);
        // Within a hundred times the tolerance (the rounding of the fixed
        // transforms grows with the chain); beyond it the solved form is
        // not the chain's.
        if residual.is_nan() || residual > 100.0 * SRS_TOLERANCE * pts.reach {
            return Err(not_srs(
                [1, 7],
                "the solved S-R-S arm does not reproduce the chain (m)",
                residual,
            ));
        }
        srs.residual = residual;
        let limits = spec.limited.then(|| JointLimits {
            lower: core::array::from_fn(|i| spec.joints[i].lower),
            upper: core::array::from_fn(|i| spec.joints[i].upper),
        });
        let (masses, com_ratios) = segments(spec, &f0, &srs, &pts, &tip0.translation, lengths[2]);
        let p = ArmParams {
            side: Side::Right,
            lengths,
            masses,
            com_ratios,
            limits,
            rates: core::array::from_fn(|i| spec.joints[i].rate),
            gravity: spec.gravity,
        };
        Ok(Arm::with_chain(p, srs))
    }
}

/// The shoulder, elbow and wrist points of a chain at zero angle, its link
/// lengths and reach.
struct Points {
    shoulder: Vec3,
    elbow: Vec3,
    wrist: Vec3,
    l1: f64,
    l2: f64,
    reach: f64,
}

/// The S-R-S points of a chain from its axes `a` and a point `o` on each
/// (base frame, zero angle), and its tool point.
///
/// # Errors
/// [`Error::NotSrs`] for axes that are not consecutive right angles or do
/// not meet where an S-R-S arm's meet; [`Error::InvalidParameter`] for a
/// reach that is zero or beyond 3e6 m.
fn srs_points(a: &[Vec3; 7], o: &[Vec3; 7], tip: &Vec3) -> Result<Points> {
    // Perpendicular consecutive axes (a right angle holds at every
    // posture once it holds at one: each axis turns about its
    // neighbour).
    for i in 0..6 {
        let c = a[i].dot(&a[i + 1]).abs();
        if c.is_nan() || c > SRS_TOLERANCE {
            return Err(not_srs(
                [i as u8 + 1, i as u8 + 2],
                "consecutive axes are not perpendicular (the value is their angle's cosine)",
                c,
            ));
        }
    }
    let (s, miss_s) = nearest_point(&o[..3], &a[..3]);
    let (w, miss_w) = nearest_point(&o[4..], &a[4..]);
    let e3 = closest_points(&o[2], &a[2], &o[3], &a[3]);
    let e5 = closest_points(&o[3], &a[3], &o[4], &a[4]);
    let (Some((e_on3, e_on4)), Some((e_on4b, e_on5))) = (e3, e5) else {
        return Err(not_srs([3, 4], "the elbow axis is parallel to a link", 1.0));
    };
    let e = (e_on4 + e_on4b) * 0.5;
    let (l1, l2) = ((e - s).norm(), (w - e).norm());
    let reach = l1 + l2 + (*tip - w).norm();
    if !(reach > 0.0 && reach <= 3.0 * MAX_LENGTH) {
        return Err(Error::InvalidParameter {
            name: "joints",
            value: reach,
            reason: "the arm's reach must be positive and within 3e6 m",
        });
    }
    let tol = SRS_TOLERANCE * reach;
    let offsets = [
        (
            [1, 3],
            "the shoulder axes do not meet at one point (m)",
            miss_s,
        ),
        (
            [5, 7],
            "the wrist axes do not meet at one point (m)",
            miss_w,
        ),
        (
            [3, 4],
            "the elbow axis misses the upper arm's axis (m)",
            (e_on3 - e_on4).norm(),
        ),
        (
            [4, 5],
            "the elbow axis misses the forearm's axis (m)",
            (e_on4b - e_on5).norm(),
        ),
        (
            [3, 5],
            "the upper arm and forearm axes cross the elbow axis at different points (m)",
            (e_on4 - e_on4b).norm(),
        ),
    ];
    for (joints, what, value) in offsets {
        if value.is_nan() || value > tol {
            return Err(not_srs(joints, what, value));
        }
    }
    if !(l1 > tol && l2 > tol) {
        return Err(not_srs([3, 5], "a link has zero length (m)", l1.min(l2)));
    }
    Ok(Points {
        shoulder: s,
        elbow: e,
        wrist: w,
        l1,
        l2,
        reach,
    })
}

/// melarm's frames at zero angle from a chain's axes `a` and the unit
/// upper arm `u` and forearm `v`: the base rotation, each joint's sign and
/// zero offset, and the seven body frames `G_1 .. G_7`.
fn melarm_frames(a: &[Vec3; 7], u: &Vec3, v: &Vec3) -> (Mat3, [f64; 7], [f64; 7], [Mat3; 7]) {
    // melarm's shoulder frame: x along axis 1, y along axis 2 at zero.
    let bx = a[0];
    let by = (a[1] - bx * bx.dot(&a[1])).normalize();
    let base = Mat3::from_columns(&[bx, by, bx.cross(&by)]);
    let mut dir = [1.0; 7];
    let mut offset = [0.0; 7];
    // C_e's z is -u (the upper arm along -z, Eq 5); axis 3 is that z.
    let r = base.transpose() * -u;
    offset[1] = atan2(r.x, r.z);
    dir[2] = if a[2].dot(&-u) >= 0.0 { 1.0 } else { -1.0 };
    let g2 = base * rot_y(offset[1]);
    // C_e's x is the elbow axis.
    let r = g2.transpose() * a[3];
    offset[2] = atan2(r.y, r.x);
    let g3 = g2 * rot_z(offset[2]);
    // C_w's z is -v (the forearm along -z); axis 5 is that z.
    let r = g3.transpose() * -v;
    offset[3] = atan2(-r.y, r.z);
    let g4 = g3 * rot_x(offset[3]);
    dir[4] = if a[4].dot(&-v) >= 0.0 { 1.0 } else { -1.0 };
    // Axis 6 is y of C_w Cz(t5); axis 7 is x of C_w Cz(t5) Cy(t6).
    let r = g4.transpose() * a[5];
    offset[4] = atan2(-r.x, r.y);
    let g5 = g4 * rot_z(offset[4]);
    let r = g5.transpose() * a[6];
    offset[5] = atan2(-r.z, r.x);
    let g7 = g5 * rot_y(offset[5]);
    (base, dir, offset, [base, g2, g3, g4, g5, g7, g7])
}

/// The largest distance (metres, rotations and axes scaled by `reach`)
/// between the chain's tool, axes, elbow, wrist and centres of gravity and
/// the solved arm's, over [`CHECKS`]; NaN if any is NaN.
fn chain_residual(
    spec: &ChainSpec,
    unit: &[Vec3; 7],
    srs: &Srs,
    lengths: &[f64; 3],
    reach: f64,
) -> f64 {
    let mut residual: f64 = 0.0;
    for q in &CHECKS {
        let (f, tip) = chain_frames(spec, unit, q);
        let p = srs.pose(lengths, q);
        let coms = srs.coms(&p);
        let mut d = (p.tip - tip.translation).norm();
        d = d.max((p.tip_rotation - tip.rotation).amax() * reach);
        for i in 0..7 {
            d = d.max((p.axes[i] - f[i].rotation * unit[i]).norm() * reach);
            d = d.max((coms[i] - f[i].point(&spec.joints[i].com)).norm());
        }
        d = d.max(line_distance(
            &p.elbow,
            &f[3].translation,
            &(f[3].rotation * unit[3]),
        ));
        d = d.max(line_distance(
            &p.wrist,
            &f[4].translation,
            &(f[4].rotation * unit[4]),
        ));
        // Not `f64::max`, which drops a NaN.
        if d.is_nan() || d > residual {
            residual = d;
        }
    }
    residual
}

/// The segments' total masses (bodies 1-3, 4 and 5-7) and where each
/// total's centre of gravity projects onto its link, as a fraction of it:
/// the MELARM-shaped accessors of a chain arm.
fn segments(
    spec: &ChainSpec,
    f0: &[Frame; 7],
    srs: &Srs,
    pts: &Points,
    tip: &Vec3,
    tool_len: f64,
) -> ([f64; 3], [f64; 3]) {
    let (s, e, w) = (pts.shoulder, pts.elbow, pts.wrist);
    let (u, v) = ((e - s) / pts.l1, (w - e) / pts.l2);
    // The segments' totals, for the MELARM-shaped accessors.
    let seg = |r: core::ops::Range<usize>| r.map(|i| srs.mass[i]).sum::<f64>();
    let masses = [seg(0..3), seg(3..4), seg(4..7)];
    let along = |r: core::ops::Range<usize>, from: Vec3, dir: Vec3, len: f64, m: f64| {
        if m > 0.0 && len > 0.0 {
            r.map(|i| srs.mass[i] * (f0[i].point(&spec.joints[i].com) - from).dot(&dir))
                .sum::<f64>()
                / (m * len)
        } else {
            0.5
        }
    };
    let hand_dir = if tool_len > 0.0 {
        (tip - w) / tool_len
    } else {
        v
    };
    let com_ratios = [
        along(0..3, s, u, pts.l1, masses[0]),
        along(3..4, e, v, pts.l2, masses[1]),
        along(4..7, w, hand_dir, tool_len, masses[2]),
    ];
    (masses, com_ratios)
}

/// The parameters of a chain that is exactly MELARM's right arm (Eqs 1-6:
/// axes x, y, z, x, z, y, x with identity origins, the shoulder at the base
/// origin, the links and the tool along `-z`, bodies only on the links and
/// their centres of gravity on the link lines), read from the chain's own
/// numbers so that nothing is lost to rounding.
fn melarm_params(spec: &ChainSpec) -> Option<ArmParams> {
    let j = &spec.joints;
    let axes = MELARM_AXES;
    let identity = Mat3::identity();
    let along_z = |v: &Vec3| (v.x == 0.0 && v.y == 0.0 && v.z < 0.0).then_some(-v.z);
    let shaped = (0..7).all(|i| j[i].axis == axes[i] && j[i].origin.rotation == identity)
        && spec.tip.rotation == identity
        && [0, 1, 2, 5, 6]
            .iter()
            .all(|&i| j[i].origin.translation == Vec3::zeros())
        && [0, 1, 4, 5].iter().all(|&i| j[i].mass == 0.0);
    if !shaped {
        return None;
    }
    let l1 = along_z(&j[3].origin.translation)?;
    let l2 = along_z(&j[4].origin.translation)?;
    let l3 = along_z(&spec.tip.translation)?;
    // A massless body's centre is immaterial; a massive one must lie on
    // its link, between its ends.
    let ratio = |b: &ChainJoint, l: f64| -> Option<f64> {
        if b.mass == 0.0 {
            return Some(0.5);
        }
        let on_link = b.com.x == 0.0 && b.com.y == 0.0 && b.com.z <= 0.0;
        let r = -b.com.z / l;
        (on_link && r <= 1.0).then_some(r)
    };
    let com_ratios = [ratio(&j[2], l1)?, ratio(&j[3], l2)?, ratio(&j[6], l3)?];
    Some(ArmParams {
        side: Side::Right,
        lengths: [l1, l2, l3],
        masses: [j[2].mass, j[3].mass, j[6].mass],
        com_ratios,
        limits: spec.limited.then(|| JointLimits {
            lower: core::array::from_fn(|i| j[i].lower),
            upper: core::array::from_fn(|i| j[i].upper),
        }),
        rates: core::array::from_fn(|i| j[i].rate),
        gravity: spec.gravity,
    })
}

/// The gravity torques of a chain arm at a posture (right-handed; a mirror
/// leaves them unchanged), N m on each joint about its positive axis.
pub(crate) fn chain_gravity(srs: &Srs, p: &ChainPose, gravity: f64) -> [f64; 7] {
    let coms = srs.coms(p);
    let mut out = [0.0; 7];
    // Suffix sums of mass and first moment: the weight beyond joint i acts
    // at its centre of gravity.
    let mut m = 0.0;
    let mut first = Vec3::zeros();
    for i in (0..7).rev() {
        m += srs.mass[i];
        first += coms[i] * srs.mass[i];
        let lever = first - p.centre(i) * m;
        // (lever x (0, 0, -g)) = g (-lever.y, lever.x, 0).
        let moment = Vec3::new(-lever.y, lever.x, 0.0) * gravity;
        out[i] = p.axes[i].dot(&moment);
    }
    out
}

/// Potential energy of a chain arm's bodies relative to the shoulder's
/// height, joules.
pub(crate) fn chain_energy(srs: &Srs, p: &ChainPose, gravity: f64) -> f64 {
    let coms = srs.coms(p);
    (0..7)
        .map(|i| srs.mass[i] * gravity * (coms[i].z - p.shoulder.z))
        .sum()
}

/// The Jacobian columns of the tool point.
pub(crate) fn chain_jacobian_columns(p: &ChainPose) -> [Vec3; 7] {
    core::array::from_fn(|i| p.axes[i].cross(&(p.tip - p.centre(i))))
}
