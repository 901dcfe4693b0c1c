//! `Arm::new` and the accessors of `Arm` and `ArmParams`: random and
//! hostile parameters, every one at and beyond its bounds.

use melarm_core::{
    Arm, ArmParams, Error, JointLimits, Joints, MAX_GRAVITY, MAX_LENGTH, MAX_MASS, Side, Vec3,
};

use crate::statics::force_may_overflow;
use crate::{Bits, Expect, G, OK, Tally, count, finite_j, finite_v, invalid, outcome};

#[test]
fn adv_arm_new() {
    let mut t = Tally::new("Arm::new (+ accessors)");
    let mut g = G::new(1);
    for _ in 0..count() {
        let p = arm_params(&mut g);
        let q = g.finite_joints(&Arm::melarm(Side::Right));
        let f = g.force();
        t.run(&p, |t| {
            let r = Arm::new(p);
            let want = first_bad_parameter(&p);
            let mut e = Expect::new();
            if let Some((name, _)) = want {
                e.when(true, invalid(name));
            }
            e.end(&[OK]);
            let ok = outcome(t, &r, &e, &p);
            match (&r, want) {
                (Err(Error::InvalidParameter { value, .. }), Some((_, v))) => {
                    check!(
                        t,
                        value.same(&v),
                        "reported {value:e}, offending {v:e}: {p:?}"
                    );
                }
                (Ok(arm), _) if ok => check_valid_arm(t, arm, &p, &q, &f),
                _ => {}
            }
        });
    }
    // The constructors without validation.
    t.run("constructors", |t| {
        for side in [Side::Right, Side::Left] {
            let a = Arm::melarm(side);
            let p = ArmParams::melarm(side);
            check!(t, a.params() == &p, "melarm params");
            check!(t, Arm::new(p) == Ok(a), "Arm::new(melarm) differs");
            check!(t, a.with_side(side) == a, "with_side");
            check!(t, a.without_limits().limits().is_none(), "without_limits");
            t.count(OK);
        }
        check!(t, Arm::default() == Arm::melarm(Side::Right), "default");
        check!(
            t,
            ArmParams::default() == ArmParams::melarm(Side::Right),
            "default"
        );
    });
    t.finish();
}

/// Table 1 or random valid parameters with hostile values in a few fields.
fn arm_params(g: &mut G) -> ArmParams {
    let mut p = ArmParams::melarm(if g.chance(0.5) {
        Side::Right
    } else {
        Side::Left
    });
    if g.chance(0.5) {
        p.lengths = [0.0; 3].map(|_| g.pow10(-3.0, 6.0));
        p.masses = [0.0; 3].map(|_| g.pow10(-3.0, 9.0));
        p.com_ratios = [0.0; 3].map(|_| g.rng.unit());
        p.gravity = g.rng.range(0.0, MAX_GRAVITY);
        p.rates = [0.0; 7].map(|_| g.pow10(-3.0, 3.0));
    }
    if g.chance(0.2) {
        p.limits = None;
    }
    let hostile = |g: &mut G, bound: f64| -> f64 {
        match g.below(6) {
            0 => g.scalar(),
            1 => bound,
            2 => bound.next_up(),
            3 => [0.0, -0.0, 5e-324, -5e-324, 1e-300, 1.0f64.next_up()][g.below(6)],
            4 => -g.pow10(-5.0, 3.0),
            _ => g.pow10(-320.0, 10.0),
        }
    };
    for _ in 0..g.below(4) {
        match g.below(7) {
            0 => p.lengths[g.below(3)] = hostile(g, MAX_LENGTH),
            1 => p.masses[g.below(3)] = hostile(g, MAX_MASS),
            2 => p.com_ratios[g.below(3)] = hostile(g, 1.0),
            3 => p.rates[g.below(7)] = hostile(g, 1.0),
            4 => p.gravity = hostile(g, MAX_GRAVITY),
            _ => {
                let mut lim = p.limits.unwrap_or(JointLimits::MELARM);
                let j = g.below(7);
                match g.below(4) {
                    0 => lim.lower[j] = g.scalar(),
                    1 => lim.upper[j] = g.scalar(),
                    2 => lim.lower[j] = lim.upper[j],
                    _ => lim.lower[j] = lim.upper[j].next_up(),
                }
                p.limits = Some(lim);
            }
        }
    }
    p
}

/// The first parameter `Arm::new` must refuse, in its documented order.
fn first_bad_parameter(p: &ArmParams) -> Option<(&'static str, f64)> {
    const L: [&str; 3] = ["lengths[0]", "lengths[1]", "lengths[2]"];
    const M: [&str; 3] = ["masses[0]", "masses[1]", "masses[2]"];
    const C: [&str; 3] = ["com_ratios[0]", "com_ratios[1]", "com_ratios[2]"];
    const R: [&str; 7] = [
        "rates[0]", "rates[1]", "rates[2]", "rates[3]", "rates[4]", "rates[5]", "rates[6]",
    ];
    const LO: [&str; 7] = [
        "limits.lower[0]",
        "limits.lower[1]",
        "limits.lower[2]",
        "limits.lower[3]",
        "limits.lower[4]",
        "limits.lower[5]",
        "limits.lower[6]",
    ];
    const UP: [&str; 7] = [
        "limits.upper[0]",
        "limits.upper[1]",
        "limits.upper[2]",
        "limits.upper[3]",
        "limits.upper[4]",
        "limits.upper[5]",
        "limits.upper[6]",
    ];
    for (k, &v) in p.lengths.iter().enumerate() {
        if !(v.is_finite() && v > 0.0 && v <= MAX_LENGTH) {
            return Some((L[k], v));
        }
    }
    for (k, &v) in p.masses.iter().enumerate() {
        if !(v.is_finite() && (0.0..=MAX_MASS).contains(&v)) {
            return Some((M[k], v));
        }
    }
    for (k, &v) in p.com_ratios.iter().enumerate() {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            return Some((C[k], v));
        }
    }
    for (k, &v) in p.rates.iter().enumerate() {
        if !(v.is_finite() && v > 0.0) {
            return Some((R[k], v));
        }
    }
    if !(p.gravity.is_finite() && p.gravity >= 0.0 && p.gravity <= MAX_GRAVITY) {
        return Some(("gravity", p.gravity));
    }
    if let Some(l) = &p.limits {
        for j in 0..7 {
            if !l.lower[j].is_finite() {
                return Some((LO[j], l.lower[j]));
            }
            if !l.upper[j].is_finite() {
                return Some((UP[j], l.upper[j]));
            }
            if l.lower[j] > l.upper[j] {
                return Some((LO[j], l.lower[j]));
            }
        }
    }
    None
}

/// A valid arm keeps its parameters, and (as `ArmParams` promises) its
/// points, gravity torques, energy and Jacobian are finite at every finite
/// posture.
fn check_valid_arm(t: &mut Tally, arm: &Arm, p: &ArmParams, q: &Joints, f: &Vec3) {
    check!(t, arm.params() == p, "params changed: {p:?}");
    let [l1, l2, _] = p.lengths;
    let good = arm.side() == p.side
        && arm.lengths() == p.lengths
        && arm.masses() == p.masses
        && arm.com_ratios() == p.com_ratios
        && arm.limits() == p.limits.as_ref()
        && arm.rates() == p.rates
        && arm.gravity() == p.gravity
        && arm.wrist_reach() == ((l1 - l2).abs(), l1 + l2)
        && arm.with_side(Side::Left).side() == Side::Left
        && arm.without_limits().limits().is_none()
        && arm.without_limits().lengths() == p.lengths;
    check!(t, good, "accessors disagree with {p:?}");
    let pose = melarm_core::fk(arm, q);
    let fin =
        matches!(&pose, Ok(p) if finite_v(&p.hand) && finite_v(&p.wrist) && finite_v(&p.elbow));
    let g = melarm_core::gravity_torques(arm, q);
    let u = melarm_core::potential_energy(arm, q);
    let j = melarm_core::jacobian(arm, q);
    let fin = fin
        && matches!(&g, Ok(g) if finite_j(g))
        && matches!(u, Ok(u) if u.is_finite())
        && matches!(&j, Ok(j) if j.iter().all(|v| v.is_finite()));
    check!(
        t,
        fin,
        "non-finite statics {pose:?} {g:?} {u:?} for {p:?} at {q:?}"
    );
    if finite_v(f) && !force_may_overflow(arm, f) {
        let ext = melarm_core::external_torques(arm, q, f);
        check!(
            t,
            matches!(&ext, Ok(x) if finite_j(x)),
            "external torques {ext:?} for {p:?} {q:?} {f:?}"
        );
    }
}
