//! `within_limits` and `check_limits`: postures on, a few ulp beyond and
//! far beyond the limits.

use melarm_core::Error;

use crate::{Bits, Expect, G, JOINT_LIMIT, OK, Tally, count, finite_j, non_finite, outcome};

#[test]
fn adv_limits() {
    let mut t = Tally::new("within_limits, check_limits");
    let mut g = G::new(3);
    for _ in 0..count() {
        let arm = g.arm();
        let q = g.joints(&arm);
        t.run(&(arm, q), |t| {
            let r = melarm_core::check_limits(&arm, &q);
            let w = melarm_core::within_limits(&arm, &q);
            let bad = arm
                .limits()
                .and_then(|l| (0..7).find(|&j| !(l.lower[j] <= q[j] && q[j] <= l.upper[j])));
            let mut e = Expect::new();
            e.when(!finite_j(&q), non_finite("q"))
                .when(bad.is_some(), JOINT_LIMIT)
                .end(&[OK]);
            outcome(t, &r, &e, &(arm, q));
            check!(
                t,
                w == r.is_ok(),
                "within_limits {w} but check_limits {r:?}"
            );
            if let (
                Err(Error::JointLimit {
                    joint,
                    value,
                    min,
                    max,
                }),
                Some(j),
                Some(l),
            ) = (r, bad, arm.limits())
            {
                check!(
                    t,
                    joint as usize == j + 1
                        && value.same(&q[j])
                        && min.same(&l.lower[j])
                        && max.same(&l.upper[j]),
                    "check_limits {r:?} but joint {} is the first outside for {q:?}",
                    j + 1
                );
            }
        });
    }
    t.finish();
}
