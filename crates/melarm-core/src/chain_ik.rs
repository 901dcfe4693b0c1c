//! Inverse kinematics of an arm built from a chain ([`crate::Arm::from_chain`]).
//!
//! The target is carried into melarm's right-arm shoulder frame (the base
//! rotation and shoulder point removed, the tool offset and rotation taken
//! off to give the wrist point and the hand frame `C_h`), solved there by
//! the MELARM solver's own steps (the elbow circle of Eq 7, the arm angles
//! of Eq 8, the hand angles of Eqs 9-11), and each of melarm's angles
//! `t_i` turned back into the arm's own `q_i = d_i (t_i - o_i)`, shifted
//! by whole turns into the joint's range.
//!
//! Two things differ from MELARM's form. The lowest elbow is the point of
//! the elbow circle lowest along the base frame's `-z` (for MELARM that is
//! the shoulder frame's `-k`); a wrist straight above or below the shoulder
//! takes the plane through the base frame's `x` axis. And the shoulder's
//! and the wrist's second branches, `(t1 + pi, pi - t2, t3 + pi)` and
//! `(t5 + pi, pi - t6, t7 + pi)`, which Table 1's ranges exclude, are
//! within many arms' ranges (the iiwa's shoulder and wrist cross their
//! singular postures `q2 = 0`, `q6 = 0` mid-range), so every solution at
//! a swivel is a candidate.

use core::f64::consts::{PI, TAU};

use crate::error::{Error, Result};
use crate::ik::{Candidates, ElbowCircle, IkSolution, Swivel, Target, WristSolution, right_circle};
use crate::math::{check_rotation, finite3, mirror_rotation, mirror_vector, wrap_angle};
use crate::model::{Arm, JointLimits, Side};
use crate::srs::Srs;
use crate::swivel::{Choice, Solutions};
use crate::{Joints, Mat3, ROTATION_TOLERANCE, Vec3, Vec4};

/// A chain arm's target in melarm's right-arm shoulder frame.
pub(crate) struct ChainTarget {
    circle: ElbowCircle,
    wrist: Vec3,
    k: Option<Mat3>,
}

/// The elbow circle of wrist `w` (melarm's frame) with its lowest
/// direction along `down`.
fn circle(arm: &Arm, w: &Vec3, down: &Vec3) -> Result<ElbowCircle> {
    let mut c = right_circle(&arm.lengths(), w)?;
    let mut low = down - c.axis * c.axis.dot(down);
    if low.norm() <= 1e-12 {
        // The wrist straight above or below the shoulder: the plane through
        // the base frame's x axis.
        let x = Vec3::x();
        low = x - c.axis * c.axis.dot(&x);
        if low.norm() <= 1e-12 {
            let y = Vec3::y();
            low = y - c.axis * c.axis.dot(&y);
        }
    }
    c.lowest = low.normalize();
    c.binormal = c.axis.cross(&c.lowest);
    Ok(c)
}

impl ChainTarget {
    /// The target of `position` (the tool point, or the wrist with
    /// [`Target::Wrist`]) and the tool rotation, given in the base frame.
    pub(crate) fn new(
        arm: &Arm,
        srs: &Srs,
        target: Target,
        position: &Vec3,
        rotation: Option<&Mat3>,
    ) -> Result<ChainTarget> {
        finite3(position, "position")?;
        if let Some(r) = rotation {
            check_rotation(r, ROTATION_TOLERANCE)?;
        }
        let left = arm.side() == Side::Left;
        let (p, r) = if left {
            (mirror_vector(position), rotation.map(mirror_rotation))
        } else {
            (*position, rotation.copied())
        };
        // The hand frame C_h in the base frame, and the wrist.
        let hand = r.map(|r| r * srs.tool_rotation.transpose());
        let wrist = match (target, &hand) {
            (Target::Hand, Some(h)) => p - h * srs.tool,
            _ => p,
        };
        let bt = srs.base.transpose();
        let w = bt * (wrist - srs.shoulder);
        let down = bt * -Vec3::z();
        Ok(ChainTarget {
            circle: circle(arm, &w, &down)?,
            wrist: w,
            k: hand.map(|h| bt * h),
        })
    }

    /// Every solution at swivel `phi`, in the arm's own angles (placed in
    /// the joints' ranges where a whole turn can put them there), in the
    /// order (elbow, shoulder, wrist) as binary digits; the wrist's branch
    /// only with a hand rotation. Returns how many (8 or 4), the postures,
    /// the elbow in melarm's frame, and how many joints are solved.
    fn solutions(&self, arm: &Arm, srs: &Srs, phi: f64) -> ([[f64; 7]; 8], usize, Vec3, usize) {
        let cand = Candidates::at(&self.circle, &self.wrist, phi, self.k.as_ref());
        let n = cand.n;
        let wrists = if n == 7 { 2 } else { 1 };
        let mut out = [[0.0; 7]; 8];
        let mut m = 0;
        for elbow in 0..2 {
            for shoulder in 0..2 {
                for wrist in 0..wrists {
                    let mut t = cand.q[elbow];
                    if shoulder == 1 {
                        t[0] += PI;
                        t[1] = PI - t[1];
                        t[2] += PI;
                    }
                    if wrist == 1 {
                        t[4] += PI;
                        t[5] = PI - t[5];
                        t[6] += PI;
                    }
                    out[m] = own_angles(srs, &t, n, arm.limits());
                    m += 1;
                }
            }
        }
        (out, m, cand.elbow, n)
    }

    /// A point of melarm's frame in the base frame (mirrored for the left
    /// arm).
    fn to_base(&self, arm: &Arm, srs: &Srs, p: &Vec3) -> Vec3 {
        let b = srs.shoulder + srs.base * p;
        match arm.side() {
            Side::Right => b,
            Side::Left => mirror_vector(&b),
        }
    }
}

/// melarm's angles `t` as the arm's own `q = d (t - o)`, each moved by whole
/// turns to the middle of its range (so into the range wherever a turn can
/// put it there), or into `(-pi, pi]` without limits; the first `n`.
fn own_angles(srs: &Srs, t: &[f64; 7], n: usize, limits: Option<&JointLimits>) -> [f64; 7] {
    let mut q = [0.0; 7];
    for i in 0..n {
        let v = srs.dir[i] * (t[i] - srs.offset[i]);
        q[i] = match limits {
            None => wrap_angle(wrap_angle(v)),
            Some(l) => {
                let mid = 0.5 * (l.lower[i] + l.upper[i]);
                v + ((mid - v) / TAU).round() * TAU
            }
        };
    }
    q
}

/// The first of `qs` within the limits (after snapping rounding onto
/// them), or the error of the one that misses by least.
fn select(qs: &mut [[f64; 7]], n: usize, limits: Option<&JointLimits>) -> Result<[f64; 7]> {
    let Some(lim) = limits else {
        return Ok(qs[0]);
    };
    let mut best: Option<(Error, f64)> = None;
    for q in qs.iter_mut() {
        lim.snap(&mut q[..n], 0);
        match lim.check(&q[..n], 0) {
            Ok(()) => return Ok(*q),
            Err(e) => {
                let v = lim.violation(&q[..n], 0);
                if best.as_ref().is_none_or(|b| v < b.1) {
                    best = Some((e, v));
                }
            }
        }
    }
    Err(best.map_or(Error::NonFinite { what: "q" }, |b| b.0))
}

/// The swivel of a rule that chain arms support.
fn fixed_swivel(swivel: Swivel, function: &'static str) -> Result<f64> {
    match swivel {
        Swivel::Lowest => Ok(0.0),
        Swivel::Angle(phi) => {
            crate::ik::check_swivel(phi)?;
            Ok(phi)
        }
        _ => Err(Error::ChainUnsupported { function }),
    }
}

/// [`crate::ik`] for a chain arm.
pub(crate) fn ik(
    arm: &Arm,
    srs: &Srs,
    target: Target,
    position: &Vec3,
    rotation: &Mat3,
    swivel: Swivel,
) -> Result<IkSolution> {
    let phi = fixed_swivel(swivel, "ik with this swivel rule")?;
    let t = ChainTarget::new(arm, srs, target, position, Some(rotation))?;
    let (mut qs, m, elbow, n) = t.solutions(arm, srs, phi);
    let q = select(&mut qs[..m], n, arm.limits())?;
    Ok(IkSolution {
        q: Joints::from(q),
        elbow: t.to_base(arm, srs, &elbow),
        wrist: t.to_base(arm, srs, &t.wrist),
        swivel: phi,
    })
}

/// [`crate::ik_wrist`] for a chain arm.
pub(crate) fn ik_wrist(arm: &Arm, srs: &Srs, wrist: &Vec3, swivel: Swivel) -> Result<WristSolution> {
    let phi = fixed_swivel(swivel, "ik_wrist with this swivel rule")?;
    let t = ChainTarget::new(arm, srs, Target::Wrist, wrist, None)?;
    let (mut qs, m, elbow, n) = t.solutions(arm, srs, phi);
    let q = select(&mut qs[..m], n, arm.limits())?;
    Ok(WristSolution {
        angles: Vec4::new(q[0], q[1], q[2], q[3]),
        elbow: t.to_base(arm, srs, &elbow),
        swivel: phi,
    })
}

/// [`crate::ik_all`] for a chain arm.
pub(crate) fn ik_all(
    arm: &Arm,
    srs: &Srs,
    target: Target,
    position: &Vec3,
    rotation: &Mat3,
    phi: f64,
) -> Result<Solutions> {
    crate::ik::check_swivel(phi)?;
    let t = ChainTarget::new(arm, srs, target, position, Some(rotation))?;
    let (qs, m, _, _) = t.solutions(arm, srs, phi);
    let mut out = Solutions::default();
    for q in &qs[..m] {
        let q = Joints::from(*q);
        let pose = crate::fk(arm, &q)?;
        let point = match target {
            Target::Hand => pose.hand,
            Target::Wrist => pose.wrist,
        };
        let fk_error = (point - position)
            .norm()
            .max((pose.hand_rotation - rotation).amax());
        let mut snapped = q;
        if let Some(l) = arm.limits() {
            l.snap(snapped.as_mut_slice(), 0);
        }
        out.push(Choice {
            q: snapped,
            within_limits: crate::within_limits(arm, &snapped),
            fk_error,
        });
    }
    Ok(out)
}
