//! Statics: `gravity_torques` (the negative gradient of the potential
//! energy), `potential_energy`, `jacobian` (the derivative of FK),
//! `jacobian_condition` (against an SVD) and `external_torques`
//! (`J^T f`). Its judges also serve the batch sections.

use melarm_core::{Arm, Error, Jacobian, Joints, Side, Vec3};

use crate::{
    Bits, Expect, G, OK, S, Tally, close, count, finite_j, finite_v, invalid, non_finite, outcome,
    total_length,
};

pub(crate) fn judge_gravity(t: &mut Tally, arm: &Arm, q: &Joints, r: &Result<Joints, Error>) {
    let input = (arm, q);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q")).end(&[OK]);
    if !outcome(t, r, &e, &input) {
        return;
    }
    let Ok(g) = r else { return };
    check!(
        t,
        finite_j(g),
        "non-finite gravity torques {g:?} for {input:?}"
    );
}

/// Gravity torques are the negative gradient of the potential energy
/// (central differences, for ordinary postures).
fn gravity_is_gradient(t: &mut Tally, arm: &Arm, q: &Joints, g: &Joints) {
    let h = 1e-6;
    let [m1, m2, m3] = arm.masses();
    let scale = arm.gravity() * (m1 + m2 + m3) * total_length(arm) + 1e-300;
    let mut worst = 0.0f64;
    for i in 0..7 {
        let mut a = *q;
        let mut b = *q;
        a[i] += h;
        b[i] -= h;
        let (Ok(ua), Ok(ub)) = (
            melarm_core::potential_energy(arm, &a),
            melarm_core::potential_energy(arm, &b),
        ) else {
            t.fail(format!("potential energy fails near {q:?}"));
            return;
        };
        let d = -(ua - ub) / (2.0 * h);
        worst = worst.max((d - g[i]).abs() / scale);
    }
    t.worst("gradient", worst / 1e-7);
    check!(
        t,
        worst <= 1e-7,
        "gravity torques are not -dU/dq ({worst:e}) for {arm:?} {q:?}"
    );
}

pub(crate) fn judge_jacobian(t: &mut Tally, arm: &Arm, q: &Joints, r: &Result<Jacobian, Error>) {
    let input = (arm, q);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q")).end(&[OK]);
    if !outcome(t, r, &e, &input) {
        return;
    }
    let Ok(j) = r else { return };
    check!(
        t,
        j.iter().all(|v| v.is_finite()),
        "non-finite Jacobian for {input:?}"
    );
}

/// The Jacobian is the derivative of the prehension point (central
/// differences, for ordinary postures).
fn jacobian_is_derivative(t: &mut Tally, arm: &Arm, q: &Joints, j: &Jacobian) {
    let h = 1e-6;
    let mut worst = 0.0f64;
    for i in 0..7 {
        let mut a = *q;
        let mut b = *q;
        a[i] += h;
        b[i] -= h;
        let (Ok(pa), Ok(pb)) = (melarm_core::fk(arm, &a), melarm_core::fk(arm, &b)) else {
            t.fail(format!("fk fails near {q:?}"));
            return;
        };
        let d = (pa.hand - pb.hand) / (2.0 * h);
        worst = worst.max((d - j.column(i)).amax() / total_length(arm));
    }
    t.worst("derivative", worst / 1e-7);
    check!(
        t,
        worst <= 1e-7,
        "jacobian is not dP/dq ({worst:e}) for {arm:?} {q:?}"
    );
}

/// Whether `6 L |f|` could overflow: only then may `external_torques`
/// refuse a finite force.
pub(crate) fn force_may_overflow(arm: &Arm, f: &Vec3) -> bool {
    6.0 * total_length(arm) * f.amax() >= f64::MAX
}

pub(crate) fn judge_external(
    t: &mut Tally,
    arm: &Arm,
    q: &Joints,
    f: &Vec3,
    r: &Result<Joints, Error>,
) {
    let input = (arm, q, f);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q"))
        .when(!finite_v(f), non_finite("force"))
        .step(
            if force_may_overflow(arm, f) {
                S::Maybe
            } else {
                S::No
            },
            invalid("force"),
        )
        .end(&[OK]);
    let ok = outcome(t, r, &e, &input);
    if let Err(Error::InvalidParameter { value, .. }) = r {
        check!(
            t,
            value.same(&f.amax()),
            "refused force reports {value:e} for {input:?}"
        );
    }
    if !ok {
        return;
    }
    let Ok(tau) = r else { return };
    check!(t, finite_j(tau), "non-finite torques {tau:?} for {input:?}");
    let Ok(j) = melarm_core::jacobian(arm, q) else {
        t.fail(format!(
            "jacobian fails where external_torques works: {input:?}"
        ));
        return;
    };
    // Scaled, so that the reference does not overflow where the library's
    // torques do not.
    let s = if f.amax() > 0.0 { f.amax() } else { 1.0 };
    let jt = (j.transpose() * (f / s)) * s;
    let bound = 1e-13 * total_length(arm) * f.amax() + 1e-300;
    let err = (tau - jt).amax();
    t.worst("J^T f", err / bound);
    check!(
        t,
        err <= bound,
        "external torques differ from J^T f by {err:e} for {input:?}"
    );
    // The left arm mirrors the force, nothing else.
    if arm.side() == Side::Left {
        let right = melarm_core::external_torques(
            &arm.with_side(Side::Right),
            q,
            &melarm_core::mirror_vector(f),
        );
        check!(
            t,
            matches!(&right, Ok(o) if o.same(tau)),
            "left torques are not the right ones of the mirrored force for {input:?}"
        );
    }
}

#[test]
fn adv_gravity_torques() {
    let mut t = Tally::new("gravity_torques");
    let mut g = G::new(6);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::gravity_torques(&arm, &q);
            judge_gravity(t, &arm, &q, &r);
            if let Ok(tau) = &r {
                // The mirror keeps heights: both sides give the same torques.
                let other = melarm_core::gravity_torques(&arm.with_side(Side::Left), &q);
                check!(
                    t,
                    matches!(&other, Ok(o) if o.same(tau)),
                    "left != right for {q:?}"
                );
                if q.amax() < 10.0 {
                    gravity_is_gradient(t, &arm, &q, tau);
                }
            }
        });
    }
    t.finish();
}

#[test]
fn adv_potential_energy() {
    let mut t = Tally::new("potential_energy");
    let mut g = G::new(7);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::potential_energy(&arm, &q);
            let mut e = Expect::new();
            e.when(!finite_j(&q), non_finite("q")).end(&[OK]);
            if !outcome(t, &r, &e, &(arm, q)) {
                return;
            }
            let Ok(u) = r else { return };
            let Ok(p) = melarm_core::fk(&arm, &q) else {
                t.fail(format!("fk fails where potential_energy works: {q:?}"));
                return;
            };
            let [m1, m2, m3] = arm.masses();
            let [k1, k2, k3] = arm.com_ratios();
            let z = [
                p.elbow.z * k1,
                p.elbow.z + (p.wrist.z - p.elbow.z) * k2,
                p.wrist.z + (p.hand.z - p.wrist.z) * k3,
            ];
            let want = arm.gravity() * (m1 * z[0] + m2 * z[1] + m3 * z[2]);
            let scale = arm.gravity() * (m1 + m2 + m3) * total_length(&arm);
            check!(
                t,
                u.is_finite() && (u - want).abs() <= 1e-12 * scale + 1e-300,
                "potential energy {u} but sum m g z = {want} for {arm:?} {q:?}"
            );
        });
    }
    t.finish();
}

#[test]
fn adv_jacobian() {
    let mut t = Tally::new("jacobian");
    let mut g = G::new(8);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::jacobian(&arm, &q);
            judge_jacobian(t, &arm, &q, &r);
            let Ok(j) = &r else { return };
            // Left: the right arm's Jacobian with its x row negated.
            let mut right = match melarm_core::jacobian(&arm.with_side(Side::Right), &q) {
                Ok(j) => j,
                Err(e) => {
                    t.fail(format!("right jacobian {e:?} for {q:?}"));
                    return;
                }
            };
            if arm.side() == Side::Left {
                right.row_mut(0).neg_mut();
            }
            check!(t, right.same(j), "left Jacobian is not M J_right for {q:?}");
            if q.amax() < 10.0 {
                jacobian_is_derivative(t, &arm, &q, j);
            }
        });
    }
    t.finish();
}

#[test]
fn adv_jacobian_condition() {
    let mut t = Tally::new("jacobian_condition");
    let mut g = G::new(9);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::jacobian_condition(&arm, &q);
            let mut e = Expect::new();
            e.when(!finite_j(&q), non_finite("q")).end(&[OK]);
            if !outcome(t, &r, &e, &(arm, q)) {
                return;
            }
            let Ok(c) = r else { return };
            check!(
                t,
                !c.is_nan() && c >= 1.0 - 1e-9,
                "condition {c} for {arm:?} {q:?}"
            );
            // Against the singular values (nalgebra's SVD of J^T).
            let Ok(j) = melarm_core::jacobian(&arm, &q) else {
                return;
            };
            let sv = j.transpose().svd(false, false).singular_values;
            let want = sv.max() / sv.min();
            if want < 1e6 {
                // The eigenvalues of J J^T in closed form: relative error
                // about eps cond^2, and up to sqrt(eps) where two of them
                // (nearly) coincide.
                let rel = 5e-14 * want * want + 1e-8;
                t.worst("vs SVD", (c - want).abs() / want / rel);
                check!(
                    t,
                    close(c, want, rel, 0.0),
                    "condition {c} but the SVD gives {want} for {arm:?} {q:?}"
                );
            }
        });
    }
    t.finish();
}

#[test]
fn adv_external_torques() {
    let mut t = Tally::new("external_torques");
    let mut g = G::new(10);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        let f = g.force();
        t.run(&(arm, q, f), |t| {
            judge_external(
                t,
                &arm,
                &q,
                &f,
                &melarm_core::external_torques(&arm, &q, &f),
            );
        });
    }
    t.finish();
}
