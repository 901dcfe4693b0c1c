//! Inverse kinematics with a fixed swivel rule: `elbow_circle`,
//! `hand_angles`, `ik_wrist` with `lowest_elbow`, and `ik` with `Lowest` or
//! `Angle`. The IK judges here also serve the swivel and batch sections.

use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Debug;

use melarm_core::{
    Arm, ElbowCircle, Error, IkSolution, JointLimits, Joints, MAX_SWIVEL, Mat3, Side, Swivel,
    Target, Vec3, WristSolution,
};

use crate::{
    Bits, Expect, G, IkIn, JOINT_LIMIT, Key, OK, ROT_TOL, Tally, close, count, deviation, finite_j,
    finite_v, invalid, non_finite, norm, outcome, reach_steps, rotation_steps, scaled, shrink,
    tol_pos, within,
};

pub(crate) fn swivel_angle_steps(e: &mut Expect, swivel: &Swivel) {
    if let Swivel::Angle(phi) = *swivel {
        e.when(!phi.is_finite(), non_finite("swivel"))
            .when(phi.abs() > MAX_SWIVEL, invalid("swivel"));
    }
}

fn bad_weight(w: &f64) -> bool {
    !(w.is_finite() && *w >= 0.0)
}

pub(crate) fn swivel_parameter_steps(e: &mut Expect, swivel: &Swivel) {
    match swivel {
        Swivel::LowestFeasible { margin } => {
            e.when(!(margin.is_finite() && *margin >= 0.0), invalid("margin"));
        }
        Swivel::Nearest { seed, weights } => {
            e.when(!finite_j(seed), non_finite("seed"))
                .when(weights.iter().any(bad_weight), invalid("weights"));
        }
        _ => {}
    }
}

/// The limits an IK call with this swivel checks (shrunk by a margin).
pub(crate) fn checked_limits(arm: &Arm, swivel: &Swivel) -> Option<JointLimits> {
    let lim = arm.limits()?;
    Some(match swivel {
        Swivel::LowestFeasible { margin } => shrink(lim, *margin),
        _ => *lim,
    })
}

pub(crate) fn tail(arm: &Arm) -> &'static [Key] {
    if arm.limits().is_some() {
        &[OK, JOINT_LIMIT]
    } else {
        &[OK]
    }
}

/// Field checks of an IK error: the reach, the limits, the offending value.
pub(crate) fn check_ik_error(
    t: &mut Tally,
    e: &Error,
    arm: &Arm,
    wrist: &Vec3,
    swivel: &Swivel,
    n: usize,
    input: &dyn Debug,
) {
    match *e {
        Error::Unreachable { distance, min, max } => {
            let (a, b) = arm.wrist_reach();
            let d = norm(wrist);
            check!(
                t,
                min.same(&a) && max.same(&b) && (close(distance, d, 1e-12, 1e-150)),
                "Unreachable fields {e:?} (true distance {d:e}) for {input:?}"
            );
        }
        Error::JointLimit {
            joint, min, max, ..
        } => {
            let lim = checked_limits(arm, swivel);
            let j = joint as usize;
            let good = matches!(lim, Some(l) if (1..=n).contains(&j)
                && min.same(&l.lower[j - 1]) && max.same(&l.upper[j - 1]));
            check!(t, good, "JointLimit fields {e:?} for {input:?}");
        }
        Error::InvalidParameter { name, value, .. } => {
            let want = match (name, swivel) {
                ("swivel", Swivel::Angle(phi)) => Some(*phi),
                ("margin", Swivel::LowestFeasible { margin }) => Some(*margin),
                ("weights", Swivel::Nearest { weights, .. }) => {
                    weights.iter().copied().find(bad_weight)
                }
                _ => None,
            };
            check!(
                t,
                want.is_some_and(|w| w.same(&value)),
                "InvalidParameter value {e:?} for {input:?}"
            );
        }
        _ => {}
    }
}

/// `ik`: expectation, error fields and the FK identity of a solution.
pub(crate) fn judge_ik(t: &mut Tally, inp: &IkIn, r: &Result<IkSolution, Error>) {
    let arm = &inp.arm;
    let wrist = inp.wrist();
    let mut e = Expect::new();
    e.when(!finite_v(&inp.position), non_finite("position"));
    rotation_steps(&mut e, &inp.rotation);
    e.when(!finite_v(&wrist), non_finite("wrist"));
    swivel_angle_steps(&mut e, &inp.swivel);
    reach_steps(&mut e, arm, &wrist);
    swivel_parameter_steps(&mut e, &inp.swivel);
    e.end(tail(arm));
    let ok = outcome(t, r, &e, inp);
    match r {
        Err(err) => check_ik_error(t, err, arm, &wrist, &inp.swivel, 7, inp),
        Ok(sol) if ok => check_ik_solution(t, inp, sol),
        Ok(_) => {}
    }
}

fn check_ik_solution(t: &mut Tally, inp: &IkIn, sol: &IkSolution) {
    let arm = &inp.arm;
    let good =
        finite_j(&sol.q) && finite_v(&sol.elbow) && finite_v(&sol.wrist) && sol.swivel.is_finite();
    check!(t, good, "non-finite solution {sol:?} for {inp:?}");
    let Ok(pose) = melarm_core::fk(arm, &sol.q) else {
        t.fail(format!("fk fails on the solution {sol:?} of {inp:?}"));
        return;
    };
    let tp = tol_pos(arm);
    let want = inp.wrist();
    let ew = norm(&(pose.wrist - want))
        .max(norm(&(pose.elbow - sol.elbow)))
        .max(norm(&(sol.wrist - want)));
    t.worst("wrist", ew / tp);
    check!(
        t,
        ew <= tp,
        "FK of the solution misses the wrist by {ew:e} for {inp:?}: {sol:?}"
    );
    let rerr = (pose.hand_rotation - inp.rotation).amax();
    let rtol = ROT_TOL + 10.0 * deviation(&inp.rotation);
    t.worst("rotation", rerr / rtol);
    check!(
        t,
        rerr <= rtol,
        "FK rotation off by {rerr:e} for {inp:?}: {sol:?}"
    );
    if inp.target == Target::Hand {
        let l3 = arm.lengths()[2];
        let eh = norm(&(pose.hand - inp.position));
        let bound = tp + 2.0 * l3 * rerr;
        t.worst("hand", eh / bound);
        check!(t, eh <= bound, "FK misses the hand by {eh:e} for {inp:?}");
    }
    if let Some(lim) = checked_limits(arm, &inp.swivel) {
        check!(
            t,
            melarm_core::within_limits(arm, &sol.q) && within(&lim, sol.q.as_slice(), 0.0),
            "solution {:?} outside the limits for {inp:?}",
            sol.q
        );
    }
    match inp.swivel {
        Swivel::Lowest => check!(
            t,
            sol.swivel == 0.0,
            "lowest elbow at swivel {}",
            sol.swivel
        ),
        Swivel::Angle(phi) => check!(
            t,
            sol.swivel.same(&phi),
            "swivel {} returned for Angle({phi})",
            sol.swivel
        ),
        _ => check!(
            t,
            sol.swivel.abs() <= PI,
            "swivel {} outside [-pi, pi] for {inp:?}",
            sol.swivel
        ),
    }
}

/// `ik_wrist`'s inputs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WristIn {
    pub(crate) arm: Arm,
    pub(crate) wrist: Vec3,
    pub(crate) swivel: Swivel,
}

pub(crate) fn judge_ik_wrist(t: &mut Tally, inp: &WristIn, r: &Result<WristSolution, Error>) {
    let arm = &inp.arm;
    let mut e = Expect::new();
    e.when(!finite_v(&inp.wrist), non_finite("wrist"));
    swivel_angle_steps(&mut e, &inp.swivel);
    reach_steps(&mut e, arm, &inp.wrist);
    swivel_parameter_steps(&mut e, &inp.swivel);
    e.end(tail(arm));
    let ok = outcome(t, r, &e, inp);
    let sol = match r {
        Err(err) => {
            check_ik_error(t, err, arm, &inp.wrist, &inp.swivel, 4, inp);
            return;
        }
        Ok(sol) if ok => sol,
        Ok(_) => return,
    };
    let a = sol.angles;
    check!(
        t,
        a.iter().all(|v| v.is_finite()) && finite_v(&sol.elbow) && sol.swivel.is_finite(),
        "non-finite solution {sol:?} for {inp:?}"
    );
    let q = Joints::from([a[0], a[1], a[2], a[3], 0.0, 0.0, 0.0]);
    let Ok(pose) = melarm_core::fk(arm, &q) else {
        t.fail(format!("fk fails on {sol:?} for {inp:?}"));
        return;
    };
    let tp = tol_pos(arm);
    let ew = norm(&(pose.wrist - inp.wrist)).max(norm(&(pose.elbow - sol.elbow)));
    t.worst("wrist", ew / tp);
    check!(
        t,
        ew <= tp,
        "FK misses the wrist by {ew:e} for {inp:?}: {sol:?}"
    );
    if let Some(lim) = checked_limits(arm, &inp.swivel) {
        check!(
            t,
            within(&lim, a.as_slice(), 0.0),
            "angles {a:?} outside the limits for {inp:?}"
        );
    }
    match inp.swivel {
        Swivel::Lowest => check!(t, sol.swivel == 0.0, "lowest at {}", sol.swivel),
        Swivel::Angle(phi) => check!(t, sol.swivel.same(&phi), "swivel {}", sol.swivel),
        _ => check!(t, sol.swivel.abs() <= PI, "swivel {}", sol.swivel),
    }
}

#[test]
fn adv_elbow_circle() {
    let mut t = Tally::new("elbow_circle (+ ElbowCircle::point)");
    let mut g = G::new(12);
    for _ in 0..count() {
        let arm = g.arm();
        let w = g.wrist_point(&arm);
        let phi = g.angle();
        t.run(&(arm, w, phi), |t| {
            let r = melarm_core::elbow_circle(&arm, &w);
            let mut e = Expect::new();
            e.when(!finite_v(&w), non_finite("wrist"));
            reach_steps(&mut e, &arm, &w);
            e.end(&[OK]);
            let ok = outcome(t, &r, &e, &(arm, w));
            match &r {
                Err(err) => check_ik_error(t, err, &arm, &w, &Swivel::Lowest, 4, &(arm, w)),
                Ok(c) if ok => check_circle(t, &arm, &w, c, phi),
                Ok(_) => {}
            }
        });
    }
    t.finish();
}

fn check_circle(t: &mut Tally, arm: &Arm, w: &Vec3, c: &ElbowCircle, phi: f64) {
    let input = (arm, w);
    let frame = [c.axis, c.lowest, c.binormal];
    let good = finite_v(&c.center)
        && c.radius.is_finite()
        && c.radius >= 0.0
        && frame.iter().all(finite_v);
    check!(t, good, "non-finite circle {c:?} for {input:?}");
    // The left arm's circle is the right one's mirror: a left-handed frame.
    let hand = if arm.side() == Side::Left { -1.0 } else { 1.0 };
    let m = Mat3::from_columns(&[c.axis, c.lowest, c.binormal * hand]);
    let dev = deviation(&m);
    // 1e-12: a wrist that close to the shoulder vertical takes the forward
    // plane (the documented convention), whose lowest direction is then
    // off the perpendicular by up to twice that.
    check!(
        t,
        dev <= 1e-11,
        "circle frame off by {dev:e} for {input:?}: {c:?}"
    );
    check!(
        t,
        c.lowest.z <= 0.0,
        "lowest points up: {c:?} for {input:?}"
    );
    let [l1, l2, _] = arm.lengths();
    let tp = tol_pos(arm);
    let ang = if phi.is_finite() && phi.abs() < 1e3 {
        phi
    } else {
        1.0
    };
    let mut worst = 0.0f64;
    for a in [0.0, ang, -ang, FRAC_PI_2] {
        let e = c.point(a);
        worst = worst
            .max((norm(&e) - l1).abs())
            .max((norm(&(w - e)) - l2).abs());
        check!(
            t,
            c.point(0.0).z <= e.z + tp,
            "point(0) is not the lowest for {input:?}"
        );
    }
    t.worst("elbow on circle", worst / tp);
    check!(
        t,
        worst <= tp,
        "circle points off the links by {worst:e} for {input:?}"
    );
    let _ = c.point(phi); // any angle, hostile ones included: no panic
    if arm.limits().is_none() {
        let low = melarm_core::lowest_elbow(arm, w);
        let d = low.map(|s| norm(&(s.elbow - c.point(0.0))));
        check!(
            t,
            matches!(d, Ok(d) if d <= tp),
            "lowest_elbow {d:?} away from point(0) for {input:?}"
        );
    }
}

#[test]
fn adv_hand_angles() {
    use melarm_core::{mirror_rotation, rot_x, rot_y, rot_z};
    let mut t = Tally::new("hand_angles");
    let mut g = G::new(13);
    for _ in 0..count() {
        let arm = g.arm();
        let (cw, k) = if g.chance(0.4) {
            let q = g.finite_joints(&arm);
            let p = melarm_core::fk(&arm, &q).expect("finite posture");
            let k = if g.chance(0.2) {
                p.hand_rotation + g.perturbation(-16.0, -6.0)
            } else {
                p.hand_rotation
            };
            (p.wrist_rotation, k)
        } else {
            (g.rotation(), g.rotation())
        };
        t.run(&(arm, cw, k), |t| {
            let r = melarm_core::hand_angles(&arm, &cw, &k);
            let mut e = Expect::new();
            rotation_steps(&mut e, &cw);
            rotation_steps(&mut e, &k);
            e.end(&[OK]);
            if !outcome(t, &r, &e, &(arm, cw, k)) {
                return;
            }
            let Ok(a) = r else { return };
            check!(
                t,
                a.iter().all(|v| v.is_finite() && v.abs() <= PI),
                "angles {a:?} for {cw:?} {k:?}"
            );
            let turn = rot_z(a[0]) * rot_y(a[1]) * rot_x(a[2]);
            let err = match arm.side() {
                Side::Right => (cw * turn - k).amax(),
                Side::Left => (mirror_rotation(&cw) * turn - mirror_rotation(&k)).amax(),
            };
            let tol = ROT_TOL + 10.0 * (deviation(&cw) + deviation(&k));
            t.worst("C_w A vs K", err / tol);
            check!(
                t,
                err <= tol,
                "C_w Cz Cy Cx misses K by {err:e} for {arm:?} {cw:?} {k:?}"
            );
        });
    }
    t.finish();
}

#[test]
fn adv_ik_wrist_and_lowest_elbow() {
    let mut t = Tally::new("ik_wrist, lowest_elbow");
    let mut g = G::new(14);
    let n = scaled(2);
    t.note = " (count/2)".to_string();
    for _ in 0..n {
        let arm = g.arm();
        let wrist = g.wrist_point(&arm);
        let swivel = g.any_swivel(&arm);
        let inp = WristIn { arm, wrist, swivel };
        t.run(&inp, |t| {
            let r = melarm_core::ik_wrist(&arm, &wrist, swivel);
            judge_ik_wrist(t, &inp, &r);
            if swivel == Swivel::Lowest {
                let l = melarm_core::lowest_elbow(&arm, &wrist);
                check!(
                    t,
                    l.same(&r),
                    "lowest_elbow {l:?} != ik_wrist(Lowest) {r:?}"
                );
            }
        });
    }
    t.finish();
}

#[test]
fn adv_ik_lowest_and_angle() {
    let mut t = Tally::new("ik (Lowest, Angle)");
    let mut g = G::new(15);
    for _ in 0..count() {
        let inp = g.ik_input(|g, _, _| g.lowest_or_angle());
        t.run(&inp, |t| {
            let r = melarm_core::ik(
                &inp.arm,
                inp.target,
                &inp.position,
                &inp.rotation,
                inp.swivel,
            );
            judge_ik(t, &inp, &r);
        });
    }
    t.finish();
}
