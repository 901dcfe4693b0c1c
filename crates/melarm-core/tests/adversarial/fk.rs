//! Forward kinematics: `fk` (and `Pose::mirrored`) against an independent
//! chain of nalgebra rotations, and `joint_axes` against the Jacobian. Its
//! judge also serves the batch sections.

use melarm_core::{Arm, Error, Joints, Mat3, Pose, Side, Vec3};

use crate::common::reference_fk;
use crate::{
    Expect, G, OK, Tally, count, deviation, finite_j, finite_m, finite_v, non_finite, norm,
    outcome, tol_pos, total_length,
};

/// Independent rotation test of an FK output.
fn orthonormal(m: &Mat3) -> f64 {
    deviation(m)
}

pub(crate) fn judge_fk(t: &mut Tally, arm: &Arm, q: &Joints, r: &Result<Pose, Error>) {
    let input = (arm, q);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q")).end(&[OK]);
    if !outcome(t, r, &e, &input) {
        return;
    }
    let Ok(p) = r else { return };
    let fin = [p.elbow_rotation, p.wrist_rotation, p.hand_rotation]
        .iter()
        .all(finite_m)
        && [p.elbow, p.wrist, p.hand].iter().all(finite_v);
    check!(t, fin, "non-finite pose {p:?} for {input:?}");
    let dev = orthonormal(&p.elbow_rotation)
        .max(orthonormal(&p.wrist_rotation))
        .max(orthonormal(&p.hand_rotation));
    t.worst("rotation deviation", dev / 1e-13);
    check!(t, dev <= 1e-13, "FK rotations off by {dev:e} for {input:?}");
    let [l1, l2, l3] = arm.lengths();
    let tp = tol_pos(arm);
    let links = (norm(&p.elbow) - l1)
        .abs()
        .max((norm(&(p.wrist - p.elbow)) - l2).abs())
        .max((norm(&(p.hand - p.wrist)) - l3).abs());
    check!(
        t,
        links <= tp,
        "link lengths off by {links:e} for {input:?}"
    );
    // An independent chain of nalgebra axis-angle rotations (right arm).
    let (ce, cw, ch, pe, pw, ph) = reference_fk(arm, q);
    let right = match arm.side() {
        Side::Right => *p,
        Side::Left => p.mirrored(),
    };
    let rot = (right.elbow_rotation - ce)
        .amax()
        .max((right.wrist_rotation - cw).amax())
        .max((right.hand_rotation - ch).amax());
    let pts = (right.elbow - pe)
        .amax()
        .max((right.wrist - pw).amax())
        .max((right.hand - ph).amax());
    t.worst("vs reference", (rot / 1e-12).max(pts / tp));
    check!(
        t,
        rot <= 1e-12 && pts <= tp,
        "FK differs from the reference chain by {rot:e} / {pts:e} for {input:?}"
    );
    // The left arm's pose is the right one's mirror, exactly.
    let other = melarm_core::fk(&arm.with_side(Side::Right), q);
    if let (Side::Left, Ok(o)) = (arm.side(), other) {
        // Equal values (a mirrored zero may differ in sign only).
        check!(
            t,
            *p == o.mirrored(),
            "left pose is not the mirror of the right one for {input:?}"
        );
    }
}

#[test]
fn adv_fk() {
    let mut t = Tally::new("fk (+ Pose::mirrored)");
    let mut g = G::new(4);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            judge_fk(t, &arm, &q, &melarm_core::fk(&arm, &q))
        });
    }
    t.finish();
}

#[test]
fn adv_joint_axes() {
    let mut t = Tally::new("joint_axes");
    let mut g = G::new(5);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::joint_axes(&arm, &q);
            let mut e = Expect::new();
            e.when(!finite_j(&q), non_finite("q")).end(&[OK]);
            if !outcome(t, &r, &e, &(arm, q)) {
                return;
            }
            let Ok(ax) = r else { return };
            let (Ok(pose), Ok(jac)) = (melarm_core::fk(&arm, &q), melarm_core::jacobian(&arm, &q))
            else {
                t.fail(format!(
                    "fk or jacobian fails where joint_axes works: {q:?}"
                ));
                return;
            };
            let tp = tol_pos(&arm);
            let unit = ax
                .axes
                .iter()
                .map(|a| (a.norm() - 1.0).abs())
                .fold(0.0, f64::max);
            check!(t, unit <= 1e-13, "axes not unit ({unit:e}) for {q:?}");
            let want = [
                Vec3::zeros(),
                Vec3::zeros(),
                Vec3::zeros(),
                pose.elbow,
                pose.wrist,
                pose.wrist,
                pose.wrist,
            ];
            let pts = (0..7)
                .map(|i| norm(&(ax.points[i] - want[i])))
                .fold(0.0, f64::max);
            check!(t, pts <= tp, "axis points off by {pts:e} for {q:?}");
            // Column i of the Jacobian is j_i x (P_h - p_i).
            let mut worst = 0.0f64;
            for i in 0..7 {
                let c = ax.axes[i].cross(&(pose.hand - ax.points[i]));
                worst = worst.max((c - jac.column(i)).amax());
            }
            let bound = 1e-12 * total_length(&arm);
            t.worst("J columns", worst / bound);
            check!(
                t,
                worst <= bound,
                "Jacobian columns off by {worst:e} for {arm:?} {q:?}"
            );
        });
    }
    t.finish();
}
