//! `estimate_force`: torques made from a known force give it back when
//! the condition is good. Its judge also serves the batch section.

use melarm_core::{Arm, Error, ForceEstimate, Joints, MAX_FORCE_CONDITION, Vec3};

use crate::{
    Expect, G, OK, RANK_DEFICIENT, S, Tally, close, count, finite_j, finite_v, invalid, non_finite,
    outcome, total_length,
};

pub(crate) fn judge_estimate(
    t: &mut Tally,
    arm: &Arm,
    q: &Joints,
    measured: &Joints,
    applied: Option<&Vec3>,
    r: &Result<ForceEstimate, Error>,
) {
    let input = (arm, q, measured);
    let cond = melarm_core::jacobian_condition(arm, q).unwrap_or(f64::NAN);
    let mut e = Expect::new();
    e.when(!finite_j(q), non_finite("q"))
        .when(!finite_j(measured), non_finite("measured torques"));
    let rank = if cond.is_nan() || cond > 1e13 {
        S::Yes
    } else if cond < 1e11 {
        S::No
    } else {
        S::Maybe
    };
    e.step(rank, RANK_DEFICIENT);
    let huge = measured.amax() >= 1e200 || arm.masses().iter().any(|&m| m > 1e6);
    e.step(
        if huge { S::Maybe } else { S::No },
        invalid("measured torques"),
    )
    .end(&[OK]);
    if !outcome(t, r, &e, &input) {
        return;
    }
    let Ok(est) = r else { return };
    check!(
        t,
        finite_v(&est.force)
            && est.condition.is_finite()
            && est.condition >= 1.0 - 1e-9
            && est.condition <= MAX_FORCE_CONDITION
            && est.residual.is_finite()
            && est.residual >= 0.0,
        "bad estimate {est:?} for {input:?}"
    );
    check!(
        t,
        close(est.condition, cond, 1e-6 * cond.max(1.0), 0.0),
        "estimate's condition {} differs from jacobian_condition {cond} for {input:?}",
        est.condition
    );
    if let Some(f) = applied
        && est.condition <= 1e4
    {
        let g = melarm_core::gravity_torques(arm, q).unwrap_or_default();
        let scale = f.amax() + g.amax() / total_length(arm);
        let bound = 1e-13 * est.condition * est.condition * scale + 1e-300;
        let err = (est.force - f).amax();
        t.worst("recovered force", err / bound);
        check!(
            t,
            err <= bound,
            "estimate {:?} misses the applied force {f:?} by {err:e} (condition {}) for {input:?}",
            est.force,
            est.condition
        );
    }
}

/// A posture, measured torques, and the force that made them (when they
/// are gravity plus `J^T f`).
pub(crate) fn estimate_input(g: &mut G, arm: &Arm) -> (Joints, Joints, Option<Vec3>) {
    let q = g.joints(arm);
    if g.chance(0.6) {
        let f = Vec3::from_fn(|_, _| g.rng.range(-200.0, 200.0));
        if let (Ok(gr), Ok(ex)) = (
            melarm_core::gravity_torques(arm, &q),
            melarm_core::external_torques(arm, &q, &f),
        ) {
            return (q, gr + ex, Some(f));
        }
    }
    (q, g.torques(), None)
}

#[test]
fn adv_estimate_force() {
    let mut t = Tally::new("estimate_force");
    let mut g = G::new(11);
    for _ in 0..count() {
        let arm = g.arm();
        let (q, m, f) = estimate_input(&mut g, &arm);
        t.run(&(arm, q, m), |t| {
            let r = melarm_core::estimate_force(&arm, &q, &m);
            judge_estimate(t, &arm, &q, &m, f.as_ref(), &r);
        });
    }
    t.finish();
}
