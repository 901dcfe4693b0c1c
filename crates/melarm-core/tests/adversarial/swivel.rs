//! The exact feasible swivel set and what is checked against it: `ik` with
//! `LowestFeasible` and `Nearest`, `lowest_feasible_swivel`,
//! `feasible_swivels` (with `SwivelSet` and `Arc`) and `ik_all`.

use std::f64::consts::{FRAC_PI_2, PI};

use melarm_core::{
    Arm, Error, FeasibleSwivels, JointLimits, Joints, LIMIT_SNAP, Mat3, Swivel, SwivelSet, Target,
    Vec3,
};

use crate::ik::{
    check_ik_error, checked_limits, judge_ik, swivel_angle_steps, swivel_parameter_steps, tail,
};
use crate::{
    Bits, Expect, G, OK, ROT_TOL, Tally, deviation, finite_j, finite_v, invalid, non_finite,
    outcome, reach_steps, rotation_steps, scaled, shrink, tol_pos, within, wrap,
};

/// Arcs shorter than this (radians) are slivers: at a tangency of two
/// limits, or next to a singular posture (the wrist gimbal, the upper arm
/// sideways, a nearly straight elbow) where a joint angle is known only to
/// about 1e-16 over the distance from the singularity, an arc that narrow
/// is within the swivel map's rounding, and the solver (whose conventions
/// take over within 1e-12 of a singularity) may find no solution on it.
const SLIVER: f64 = 1e-6;

/// Whether the set has an arc that is more than a sliver.
fn has_arc(set: &SwivelSet) -> bool {
    set.arcs().iter().any(|a| a.len() > SLIVER)
}

/// The nearest proper rotation to `k` (its polar factor, by SVD).
fn nearest_rotation(k: &Mat3) -> Mat3 {
    let svd = k.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v)) => u * v,
        _ => *k,
    }
}

/// Checks an agreement between the feasible swivel set and the solver:
/// `problem(k)` describes the disagreement, if any, for hand rotation `k`.
/// With a rotation off orthonormal (the library accepts up to 1e-6) the
/// swivel map, which uses `K` as given, and the solver, which normalises
/// it, describe slightly different rotations, and next to the wrist gimbal
/// a difference of 1e-8 moves t5 and t7 by 1e-2: a disagreement that goes
/// away for the nearest exact rotation is counted, not failed.
///
/// Also counted, not failed: any disagreement when a sine joint (t2, t6)
/// has a limit within 1e-6 rad inside +/-90 degrees (`lim`, shrunk by the
/// margin), which the map, working with the sine, resolves only to about
/// `sqrt(2 eps)` = 1.5e-8 rad: the sine is flat there.
fn consistent(
    t: &mut Tally,
    k: Option<&Mat3>,
    lim: Option<&JointLimits>,
    problem: impl Fn(Option<&Mat3>) -> Option<String>,
) {
    let Some(p) = problem(k) else {
        return;
    };
    let flat = lim.is_some_and(|l| {
        [1, 5].iter().any(|&j| {
            [l.lower[j], l.upper[j]].iter().any(|v| {
                let d = FRAC_PI_2 - v.abs();
                d > 0.0 && d < 1e-6
            })
        })
    });
    match k.filter(|k| deviation(k) > 1e-13).map(nearest_rotation) {
        Some(exact) if problem(Some(&exact)).is_none() => {
            let key = ("(set vs solver, rotation off orthonormal)", "");
            *t.outcomes.entry(key).or_insert(0) += 1;
        }
        _ if flat => {
            let key = ("(set vs solver, sine limit next to 90 deg)", "");
            *t.outcomes.entry(key).or_insert(0) += 1;
        }
        _ => t.fail(p),
    }
}

/// Whether the solver itself accepts swivel `phi`: a branch within `lim`
/// (the solver's snap included).
fn solver_accepts(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    lim: &JointLimits,
    phi: f64,
) -> bool {
    branches_at(arm, target, position, rotation, phi)
        .is_some_and(|q| q.iter().any(|q| within(lim, q, LIMIT_SNAP)))
}

/// What is wrong, if anything, with a lowest feasible swivel result `r`
/// against the feasible set of the same target: an answer off the set
/// (unless the set is degenerate there: slivers, or isolated points as a
/// locked joint gives), a strictly nearer swivel the solver accepts, or a
/// `JointLimit` while the set has arcs.
fn lowest_feasible_problem(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    margin: f64,
    r: &Result<f64, Error>,
) -> Option<String> {
    let lim = shrink(arm.limits()?, margin);
    let fs = melarm_core::feasible_swivels(arm, target, position, rotation, margin).ok()?;
    match r {
        Ok(phi) => {
            let near_arc = fs
                .union
                .arcs()
                .iter()
                .any(|a| a.len() > SLIVER && arc_distance(a, *phi) <= 1e-5);
            let d = distance_to_set(&fs.union, *phi);
            if d > 1e-5 && near_arc {
                return Some(format!(
                    "lowest feasible swivel {phi} is {d:e} off the set {:?}",
                    fs.union.arcs()
                ));
            }
            for a in fs.union.arcs().iter().filter(|a| a.len() > SLIVER) {
                let p = if a.contains(0.0) {
                    0.0
                } else if a.start > 0.0 {
                    a.start
                } else {
                    a.end
                };
                if p.abs() < phi.abs() - 1e-9
                    && solver_accepts(arm, target, position, rotation, &lim, p)
                {
                    return Some(format!(
                        "lowest feasible swivel {phi}, but the solver accepts {p} on {a:?}"
                    ));
                }
            }
            None
        }
        Err(Error::JointLimit { .. }) if has_arc(&fs.union) => Some(format!(
            "JointLimit though the feasible set is {:?}",
            fs.union.arcs()
        )),
        Err(_) => None,
    }
}

/// Distance from `phi` to the arc `a`.
fn arc_distance(a: &melarm_core::Arc, phi: f64) -> f64 {
    (a.start - phi).max(phi - a.end).max(0.0)
}

/// Distance from `phi` to the nearest arc of `set`.
fn distance_to_set(set: &SwivelSet, phi: f64) -> f64 {
    set.arcs()
        .iter()
        .map(|a| arc_distance(a, phi))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn adv_ik_lowest_feasible() {
    let mut t = Tally::new("ik (LowestFeasible)");
    let mut g = G::new(16);
    let n = scaled(4);
    t.note = " (count/4)".to_string();
    for _ in 0..n {
        let inp = g.ik_input(|g, _, _| Swivel::LowestFeasible { margin: g.margin() });
        t.run(&inp, |t| {
            let r = melarm_core::ik(
                &inp.arm,
                inp.target,
                &inp.position,
                &inp.rotation,
                inp.swivel,
            );
            judge_ik(t, &inp, &r);
            let Swivel::LowestFeasible { margin } = inp.swivel else {
                return;
            };
            if inp.arm.limits().is_none() {
                if let Ok(sol) = &r {
                    check!(t, sol.swivel == 0.0, "no limits but swivel {}", sol.swivel);
                }
                return;
            }
            let (arm, target, p) = (&inp.arm, inp.target, &inp.position);
            let lim = checked_limits(arm, &inp.swivel);
            consistent(t, Some(&inp.rotation), lim.as_ref(), |k| {
                let k = k?;
                let r = melarm_core::ik(arm, target, p, k, inp.swivel).map(|s| s.swivel);
                lowest_feasible_problem(arm, target, p, Some(k), margin, &r)
                    .map(|m| format!("{m} for {inp:?}"))
            });
        });
    }
    t.finish();
}

#[test]
fn adv_ik_nearest() {
    let mut t = Tally::new("ik (Nearest, Swivel::nearest)");
    let mut g = G::new(17);
    let n = scaled(8);
    t.note = " (count/8)".to_string();
    for _ in 0..n {
        let inp = g.ik_input(|g, arm, source| g.nearest(arm, source));
        t.run(&inp, |t| {
            let r = melarm_core::ik(
                &inp.arm,
                inp.target,
                &inp.position,
                &inp.rotation,
                inp.swivel,
            );
            judge_ik(t, &inp, &r);
            let Swivel::Nearest { seed, weights } = inp.swivel else {
                return;
            };
            match &r {
                Ok(sol) => {
                    let (arm, target, p) = (&inp.arm, inp.target, &inp.position);
                    consistent(t, Some(&inp.rotation), inp.arm.limits(), |k| {
                        let k = k?;
                        let phi = melarm_core::ik(arm, target, p, k, inp.swivel).ok()?.swivel;
                        let fs =
                            melarm_core::feasible_swivels(arm, target, p, Some(k), 0.0).ok()?;
                        let d = distance_to_set(&fs.union, phi);
                        let near_arc = fs
                            .union
                            .arcs()
                            .iter()
                            .any(|a| a.len() > SLIVER && arc_distance(a, phi) <= 1e-5);
                        (d > 1e-9 && near_arc).then(|| {
                            format!(
                                "nearest's swivel {phi} is {d:e} off the feasible set for {inp:?}"
                            )
                        })
                    });
                    // Seeded with the posture that made the target, it finds
                    // it again (unless the posture is one where a convention
                    // fixes a free angle: a straight or folded elbow, the
                    // upper arm sideways, the wrist gimbal).
                    // The solver's own conventions: cos t2 >= 0, cos t6 >= 0.
                    // Angles beyond +/-pi it cannot return at all.
                    let regular = seed[3].sin().abs() > 1e-6
                        && seed[1].cos() > 1e-6
                        && seed[5].cos() > 1e-6
                        && seed.iter().all(|v| v.abs() < PI);
                    // Strictly inside: a posture on two limits at once can
                    // be an isolated feasible point, not on any arc.
                    let inside = regular
                        && inp
                            .arm
                            .limits()
                            .is_none_or(|l| within(l, seed.as_slice(), -1e-9));
                    if inp.source == Some(seed) && weights == Joints::repeat(1.0) && inside {
                        let d = (0..7)
                            .map(|i| wrap(sol.q[i] - seed[i]).abs())
                            .fold(0.0, f64::max);
                        t.worst("seed recovered", d / 1e-6);
                        check!(
                            t,
                            d <= 1e-6,
                            "nearest to its own source is {d:e} away for {inp:?}"
                        );
                    }
                }
                Err(Error::JointLimit { .. }) => {
                    let (arm, target, p) = (&inp.arm, inp.target, &inp.position);
                    consistent(t, Some(&inp.rotation), inp.arm.limits(), |k| {
                        let k = k?;
                        let r = melarm_core::ik(arm, target, p, k, inp.swivel);
                        let fs =
                            melarm_core::feasible_swivels(arm, target, p, Some(k), 0.0).ok()?;
                        (matches!(r, Err(Error::JointLimit { .. })) && has_arc(&fs.union)).then(
                            || {
                                format!(
                                    "JointLimit though the feasible set is {:?} for {inp:?}",
                                    fs.union.arcs()
                                )
                            },
                        )
                    });
                }
                Err(_) => {}
            }
        });
    }
    t.finish();
}

/// `lowest_feasible_swivel`'s inputs.
#[derive(Debug, Clone, Copy)]
struct LfsIn {
    arm: Arm,
    wrist: Vec3,
    rotation: Option<Mat3>,
    margin: f64,
}

#[test]
fn adv_lowest_feasible_swivel() {
    let mut t = Tally::new("lowest_feasible_swivel");
    let mut g = G::new(18);
    let n = scaled(4);
    t.note = " (count/4)".to_string();
    for _ in 0..n {
        let mut inp = g.ik_input(|g, _, _| Swivel::LowestFeasible { margin: g.margin() });
        let rotation = if g.chance(0.3) {
            None
        } else {
            Some(inp.rotation)
        };
        inp.target = Target::Wrist;
        inp.position = inp.wrist();
        let Swivel::LowestFeasible { margin } = inp.swivel else {
            unreachable!()
        };
        let li = LfsIn {
            arm: inp.arm,
            wrist: inp.position,
            rotation,
            margin,
        };
        t.run(&li, |t| {
            let arm = &li.arm;
            let r = melarm_core::lowest_feasible_swivel(
                arm,
                &li.wrist,
                li.rotation.as_ref(),
                li.margin,
            );
            let mut e = Expect::new();
            e.when(!finite_v(&li.wrist), non_finite("wrist"));
            if let Some(k) = &li.rotation {
                rotation_steps(&mut e, k);
            }
            reach_steps(&mut e, arm, &li.wrist);
            swivel_parameter_steps(&mut e, &inp.swivel);
            e.end(tail(arm));
            let ok = outcome(t, &r, &e, &li);
            let phi = match &r {
                Err(err) => {
                    let n = if li.rotation.is_some() { 7 } else { 4 };
                    check_ik_error(t, err, arm, &li.wrist, &inp.swivel, n, &li);
                    if matches!(err, Error::JointLimit { .. }) {
                        lfs_consistent(t, &li);
                    }
                    return;
                }
                Ok(phi) if ok => *phi,
                Ok(_) => return,
            };
            lfs_consistent(t, &li);
            check!(
                t,
                phi.is_finite() && phi.abs() <= PI,
                "swivel {phi} for {li:?}"
            );
            let Some(lim) = checked_limits(arm, &inp.swivel) else {
                check!(t, phi == 0.0, "no limits, but swivel {phi}");
                return;
            };
            // The swivel solves within the (shrunk) limits on a branch.
            let q = branches_at(arm, Target::Wrist, &li.wrist, li.rotation.as_ref(), phi);
            check!(
                t,
                q.as_ref()
                    .is_some_and(|q| q.iter().any(|q| within(&lim, q, 1e-9))),
                "swivel {phi} does not solve within the limits ({q:?}) for {li:?}"
            );
        });
    }
    t.finish();
}

/// `lowest_feasible_swivel` agrees with the feasible set (see
/// [`lowest_feasible_problem`]).
fn lfs_consistent(t: &mut Tally, li: &LfsIn) {
    let (arm, w, margin) = (&li.arm, &li.wrist, li.margin);
    let problem = |k: Option<&Mat3>| {
        let r = melarm_core::lowest_feasible_swivel(arm, w, k, margin);
        lowest_feasible_problem(arm, Target::Wrist, w, k, margin, &r)
            .map(|m| format!("{m} for {li:?}"))
    };
    let lim = arm.limits().map(|l| shrink(l, margin));
    consistent(t, li.rotation.as_ref(), lim.as_ref(), problem);
}

/// The solver's wrap into `(-pi, pi]` (one turn at most).
fn solver_wrap(a: f64) -> f64 {
    if a > PI {
        a - 2.0 * PI
    } else if a <= -PI {
        a + 2.0 * PI
    } else {
        a
    }
}

/// Both elbow branches' postures at swivel `phi` (joints 1-7, or 1-4
/// without a rotation), exactly as the solver makes them before it checks
/// the limits: `t4 >= 0` (what it returns without limits) and the flip
/// `(t3 + pi, -t4, t5 + pi)`. (Not `ik_all`'s, which wraps `-pi` to `pi`:
/// that matters for limits past +/-pi.)
fn branches_at(
    arm: &Arm,
    target: Target,
    position: &Vec3,
    rotation: Option<&Mat3>,
    phi: f64,
) -> Option<[Vec<f64>; 2]> {
    let free = arm.without_limits();
    let a: Vec<f64> = match rotation {
        Some(k) => melarm_core::ik(&free, target, position, k, Swivel::Angle(phi))
            .ok()?
            .q
            .as_slice()
            .to_vec(),
        None => melarm_core::ik_wrist(&free, position, Swivel::Angle(phi))
            .ok()?
            .angles
            .as_slice()
            .to_vec(),
    };
    let mut b = a.clone();
    b[2] = solver_wrap(a[2] + PI);
    b[3] = -a[3];
    if b.len() == 7 {
        b[4] = solver_wrap(a[4] + PI);
    }
    Some([a, b])
}

/// `feasible_swivels`' inputs.
#[derive(Debug, Clone, Copy)]
struct FsIn {
    arm: Arm,
    target: Target,
    position: Vec3,
    rotation: Option<Mat3>,
    margin: f64,
}

#[test]
fn adv_feasible_swivels() {
    let mut t = Tally::new("feasible_swivels (+ SwivelSet, Arc)");
    let mut g = G::new(19);
    let n = scaled(8);
    t.note = " (count/8)".to_string();
    for _ in 0..n {
        let inp = g.ik_input(|_, _, _| Swivel::Lowest);
        let rotation = if g.chance(0.25) {
            None
        } else {
            Some(inp.rotation)
        };
        let fi = FsIn {
            arm: inp.arm,
            target: inp.target,
            position: if rotation.is_some() {
                inp.position
            } else {
                inp.wrist()
            },
            rotation,
            margin: g.margin(),
        };
        t.run(&fi, |t| check_feasible(t, &fi));
    }
    t.finish();
}

fn check_feasible(t: &mut Tally, fi: &FsIn) {
    let arm = &fi.arm;
    let r = melarm_core::feasible_swivels(
        arm,
        fi.target,
        &fi.position,
        fi.rotation.as_ref(),
        fi.margin,
    );
    let wrist = match (fi.target, &fi.rotation) {
        (Target::Hand, Some(k)) => fi.position + k.column(2) * arm.lengths()[2],
        _ => fi.position,
    };
    let mut e = Expect::new();
    e.when(
        !(fi.margin.is_finite() && fi.margin >= 0.0),
        invalid("margin"),
    )
    .when(!finite_v(&fi.position), non_finite("position"));
    if let Some(k) = &fi.rotation {
        rotation_steps(&mut e, k);
    }
    reach_steps(&mut e, arm, &wrist);
    e.end(&[OK]);
    let ok = outcome(t, &r, &e, fi);
    let fs = match &r {
        Err(err) => {
            let sw = Swivel::LowestFeasible { margin: fi.margin };
            check_ik_error(t, err, arm, &wrist, &sw, 7, fi);
            return;
        }
        Ok(fs) if ok => fs,
        Ok(_) => return,
    };
    let Some(lim) = arm.limits() else {
        let full = SwivelSet::full();
        check!(
            t,
            fs.union == full && fs.branches == [full, full],
            "an arm without limits has {fs:?}"
        );
        return;
    };
    let lim = shrink(lim, fi.margin);
    for set in fs.branches.iter().chain([&fs.union]) {
        let arcs = set.arcs();
        let good = arcs.len() == set.len()
            && set.is_empty() == arcs.is_empty()
            && arcs.iter().all(|a| {
                -PI <= a.start
                    && a.start <= a.end
                    && a.end <= PI
                    && a.start_bound.joint <= 7
                    && a.end_bound.joint <= 7
                    && a.len() >= 0.0
                    && a.is_empty() == (a.end <= a.start)
                    && a.contains(0.5 * (a.start + a.end))
            })
            && arcs.windows(2).all(|w| w[0].end <= w[1].start);
        check!(t, good, "malformed swivel set {arcs:?} for {fi:?}");
        let m: f64 = arcs.iter().map(|a| a.len()).sum();
        check!(
            t,
            set.measure() == m && m <= 2.0 * PI + 1e-12,
            "measure of {arcs:?}"
        );
        match set.nearest_to_zero() {
            None => check!(t, set.is_empty(), "no nearest in {arcs:?}"),
            Some((p, a)) => check!(
                t,
                a.contains(p) && set.contains(p) && arcs.contains(&a),
                "nearest_to_zero {p} not in {arcs:?}"
            ),
        }
    }
    check!(
        t,
        fs.branches[0].union(&fs.branches[1]) == fs.union,
        "union of the branches differs from the union for {fi:?}"
    );
    let slivers = fs.union.arcs().iter().filter(|a| a.len() <= SLIVER).count();
    if slivers > 0 {
        *t.outcomes.entry(("(sets with slivers)", "")).or_insert(0) += 1;
    }
    let (target, p, margin) = (fi.target, &fi.position, fi.margin);
    let problem = |k: Option<&Mat3>| {
        let fs = melarm_core::feasible_swivels(arm, target, p, k, margin).ok()?;
        midpoint_problem(arm, target, p, k, &lim, &fs).map(|m| format!("{m} for {fi:?}"))
    };
    consistent(t, fi.rotation.as_ref(), Some(&lim), problem);
}

/// Whether every arc's midpoint (not a sliver's, see `SLIVER`) solves
/// within the (shrunk) limits `lim` on the arc's own branch, and `ik` at a
/// union arc's midpoint succeeds; the first that does not, if any.
fn midpoint_problem(
    arm: &Arm,
    target: Target,
    p: &Vec3,
    rot: Option<&Mat3>,
    lim: &JointLimits,
    fs: &FeasibleSwivels,
) -> Option<String> {
    for (b, set) in fs.branches.iter().enumerate() {
        for a in set.arcs().iter().filter(|a| a.len() > SLIVER) {
            let mid = 0.5 * (a.start + a.end);
            if !fs.union.contains(mid) {
                return Some(format!("branch arc {a:?} not in the union"));
            }
            let q = branches_at(arm, target, p, rot, mid);
            if !q.as_ref().is_some_and(|q| within(lim, &q[b], 1e-9)) {
                return Some(format!(
                    "branch {b} arc {a:?}: midpoint {mid} gives {q:?}, outside the limits"
                ));
            }
        }
    }
    for a in fs.union.arcs().iter().filter(|a| a.len() > SLIVER) {
        let mid = 0.5 * (a.start + a.end);
        let r = match rot {
            Some(k) => melarm_core::ik(arm, target, p, k, Swivel::Angle(mid)).map(|_| ()),
            None => melarm_core::ik_wrist(arm, p, Swivel::Angle(mid)).map(|_| ()),
        };
        if let Err(e) = r {
            return Some(format!("arc {a:?}: ik at its midpoint {mid} gives {e:?}"));
        }
    }
    None
}

#[test]
fn adv_ik_all() {
    let mut t = Tally::new("ik_all (+ Solutions)");
    let mut g = G::new(20);
    let n = scaled(2);
    t.note = " (count/2)".to_string();
    for _ in 0..n {
        let inp = g.ik_input(|g, _, _| Swivel::Angle(g.angle()));
        let Swivel::Angle(phi) = inp.swivel else {
            unreachable!()
        };
        t.run(&inp, |t| {
            let arm = &inp.arm;
            let r = melarm_core::ik_all(arm, inp.target, &inp.position, &inp.rotation, phi);
            let wrist = inp.wrist();
            let mut e = Expect::new();
            swivel_angle_steps(&mut e, &inp.swivel);
            e.when(!finite_v(&inp.position), non_finite("position"));
            rotation_steps(&mut e, &inp.rotation);
            reach_steps(&mut e, arm, &wrist);
            e.end(&[OK]);
            let ok = outcome(t, &r, &e, &inp);
            let sols = match &r {
                Err(err) => {
                    check_ik_error(t, err, arm, &wrist, &inp.swivel, 7, &inp);
                    return;
                }
                Ok(s) if ok => s,
                Ok(_) => return,
            };
            check!(
                t,
                sols.len() == 8 && sols.as_slice().len() == 8 && !sols.is_empty(),
                "{} solutions for {inp:?}",
                sols.len()
            );
            let tp = tol_pos(arm);
            let rtol = ROT_TOL + 10.0 * deviation(&inp.rotation);
            let l3 = arm.lengths()[2];
            for c in sols.as_slice() {
                let good = finite_j(&c.q) && c.q.iter().all(|v| -PI < *v && *v <= PI);
                check!(
                    t,
                    good,
                    "solution {:?} not finite in (-pi, pi] for {inp:?}",
                    c.q
                );
                let Ok(pose) = melarm_core::fk(arm, &c.q) else {
                    continue;
                };
                let point = match inp.target {
                    Target::Hand => pose.hand,
                    Target::Wrist => pose.wrist,
                };
                let err = (point - inp.position)
                    .norm()
                    .max((pose.hand_rotation - inp.rotation).amax());
                check!(
                    t,
                    c.fk_error.same(&err),
                    "fk_error {} but FK gives {err} for {inp:?}",
                    c.fk_error
                );
                let bound = tp + rtol * (1.0 + 2.0 * l3);
                t.worst("fk_error", c.fk_error / bound);
                check!(
                    t,
                    c.fk_error <= bound,
                    "solution {:?} misses by {} for {inp:?}",
                    c.q,
                    c.fk_error
                );
                check!(
                    t,
                    c.within_limits == melarm_core::within_limits(arm, &c.q),
                    "within_limits flag wrong for {:?}",
                    c.q
                );
            }
            // The solver's own answer is the first solution or its flip.
            if let Ok(s) =
                melarm_core::ik(arm, inp.target, &inp.position, &inp.rotation, inp.swivel)
            {
                let d = |k: usize| {
                    let c = sols.as_slice()[k].q;
                    (0..7)
                        .map(|i| wrap(c[i] - s.q[i]).abs())
                        .fold(0.0, f64::max)
                };
                check!(
                    t,
                    d(0) <= 1e-11 || d(4) <= 1e-11,
                    "ik's answer {:?} is not among ik_all's first solutions for {inp:?}",
                    s.q
                );
            }
        });
    }
    t.finish();
}
