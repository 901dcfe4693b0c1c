//! The batch forms with one `Result` per item (`*_batch`) and
//! `batch::ik_path`: item by item the single calls, bit for bit, and an
//! input or `out` of the wrong length refused.

use std::fmt::Debug;

use melarm_core::batch::{self, PATH_STEP, PathPoint};
use melarm_core::{Arm, Error, IkSolution, JointLimits, Joints, Mat3, Swivel, Target, Vec3};

use crate::estimate_force::{estimate_input, judge_estimate};
use crate::fk::judge_fk;
use crate::ik::{WristIn, judge_ik, judge_ik_wrist};
use crate::statics::{judge_external, judge_gravity, judge_jacobian};
use crate::{Bits, Expect, G, IkIn, Tally, count, mismatch, outcome, scaled, wrap};

/// A batch over postures alone (`fk_batch`, `gravity_torques_batch`,
/// `jacobian_batch`): every item judged as the single call is, equal to
/// it bit for bit, and an `out` of the wrong length refused.
fn posture_batch<T: Clone + Debug>(
    name: &'static str,
    seed: u64,
    call: impl Fn(&Arm, &[Joints], &mut [Result<T, Error>]) -> Result<(), Error>,
    single: impl Fn(&Arm, &Joints) -> Result<T, Error>,
    judge: impl Fn(&mut Tally, &Arm, &Joints, &Result<T, Error>),
) where
    Result<T, Error>: Bits,
{
    let mut t = Tally::new(name);
    let mut g = G::new(seed);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q: Vec<Joints> = (0..n).map(|_| g.joints(&arm)).collect();
        let wrong = g.chance(0.1);
        t.run(&(arm, &q), |t| {
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + usize::from(wrong)];
            let r = call(&arm, &q, &mut out);
            if length_refused(t, &r, wrong, "out", n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                judge(t, &arm, &q[i], o);
                let one = single(&arm, &q[i]);
                check!(t, o.same(&one), "item {i}: {o:?} != {one:?}");
            }
        });
    }
    t.finish();
}

#[test]
fn adv_batch_fk_batch() {
    posture_batch(
        "batch::fk_batch",
        21,
        batch::fk_batch,
        melarm_core::fk,
        judge_fk,
    );
}

/// For a call made with one slice too long: the refusal; otherwise that
/// the call succeeded. True if the items are not to be checked.
fn length_refused(
    t: &mut Tally,
    r: &Result<(), Error>,
    wrong: bool,
    what: &'static str,
    n: usize,
) -> bool {
    if wrong {
        let want = Error::LengthMismatch {
            what,
            expected: n,
            actual: n + 1,
        };
        let mut e = Expect::new();
        e.end(&[mismatch(what)]);
        outcome(t, r, &e, &want);
        check!(t, *r == Err(want), "{r:?} instead of {want:?}");
        return true;
    }
    check!(t, r.is_ok(), "batch call failed: {r:?}");
    r.is_err()
}

#[test]
fn adv_batch_ik_wrist_batch() {
    let mut t = Tally::new("batch::ik_wrist_batch");
    let mut g = G::new(22);
    let mut done = 0;
    t.note = " (count/2)".to_string();
    while done < scaled(2) {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let swivel = g.any_swivel(&arm);
        let w: Vec<Vec3> = (0..n).map(|_| g.wrist_point(&arm)).collect();
        let wrong = g.chance(0.1);
        t.run(&(arm, swivel, &w), |t| {
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + usize::from(wrong)];
            let r = batch::ik_wrist_batch(&arm, &w, swivel, &mut out);
            if length_refused(t, &r, wrong, "out", n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                let inp = WristIn {
                    arm,
                    wrist: w[i],
                    swivel,
                };
                judge_ik_wrist(t, &inp, o);
                let single = melarm_core::ik_wrist(&arm, &w[i], swivel);
                check!(t, o.same(&single), "item {i}: {o:?} != {single:?}");
            }
        });
    }
    t.finish();
}

#[test]
fn adv_batch_ik_batch() {
    let mut t = Tally::new("batch::ik_batch");
    let mut g = G::new(23);
    let mut done = 0;
    t.note = " (count/2)".to_string();
    while done < scaled(2) {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let target = if g.chance(0.5) {
            Target::Hand
        } else {
            Target::Wrist
        };
        let swivel = g.any_swivel(&arm);
        let mut p = Vec::with_capacity(n);
        let mut k = Vec::with_capacity(n);
        for _ in 0..n {
            let (_, pi, ki, _) = g.ik_target(&arm);
            p.push(pi);
            k.push(ki);
        }
        // One slice too long: rotations first, then out.
        let wrong = match g.below(20) {
            0 => Some("rotations"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("rotations") {
            k.push(Mat3::identity());
        }
        t.run(&(arm, target, swivel, &p, &k), |t| {
            let extra = usize::from(wrong == Some("out"));
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + extra];
            let r = batch::ik_batch(&arm, target, &p, &k, swivel, &mut out);
            if length_refused(t, &r, wrong.is_some(), wrong.unwrap_or("out"), n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                let inp = IkIn {
                    arm,
                    target,
                    position: p[i],
                    rotation: k[i],
                    swivel,
                    source: None,
                };
                judge_ik(t, &inp, o);
                let single = melarm_core::ik(&arm, target, &p[i], &k[i], swivel);
                check!(t, o.same(&single), "item {i}: {o:?} != {single:?}");
            }
        });
    }
    t.finish();
}

/// A path: mostly small steps of a posture (continuous), some jumps and
/// hostile items.
fn path_input(g: &mut G, arm: &Arm) -> (Target, Vec<Vec3>, Vec<Mat3>, Joints) {
    let target = if g.chance(0.5) {
        Target::Hand
    } else {
        Target::Wrist
    };
    let lim = arm.limits().copied().unwrap_or(JointLimits::MELARM);
    let mut q = g.rng.joints_in(&lim);
    let seed = if g.chance(0.85) { q } else { g.joints(arm) };
    let n = g.below(7);
    let (mut p, mut k) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        match g.below(20) {
            0..=15 => {
                let d = g.rng.range(0.0, 0.04);
                q = Joints::from_fn(|i, _| q[i] + g.rng.range(-d, d));
            }
            16 => q = g.rng.joints_in(&lim),
            _ => {
                let (_, pi, ki, _) = g.ik_target(arm);
                p.push(pi);
                k.push(ki);
                continue;
            }
        }
        let pose = melarm_core::fk(arm, &q).expect("finite posture");
        p.push(match target {
            Target::Hand => pose.hand,
            Target::Wrist => pose.wrist,
        });
        k.push(pose.hand_rotation);
    }
    (target, p, k, seed)
}

#[test]
fn adv_batch_ik_path() {
    let mut t = Tally::new("batch::ik_path");
    let mut g = G::new(24);
    let mut done = 0;
    t.note = " (count/16)".to_string();
    while done < scaled(16) {
        let arm = g.arm();
        let (target, p, mut k, seed) = path_input(&mut g, &arm);
        let n = p.len();
        done += n.max(1);
        let wrong = match g.below(20) {
            0 => Some("rotations"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("rotations") {
            k.push(Mat3::identity());
        }
        t.run(&(arm, target, &p, &k, seed), |t| {
            let extra = usize::from(wrong == Some("out"));
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + extra];
            let r = batch::ik_path(&arm, target, &p, &k, &seed, &mut out);
            if length_refused(t, &r, wrong.is_some(), wrong.unwrap_or("out"), n) {
                return;
            }
            check_path(t, &arm, target, &p, &k, &seed, &out);
        });
    }
    t.finish();
}

fn check_path(
    t: &mut Tally,
    arm: &Arm,
    target: Target,
    p: &[Vec3],
    k: &[Mat3],
    seed: &Joints,
    out: &[Result<PathPoint, Error>],
) {
    // The posture the next item is seeded with: the last success's.
    let mut last: Option<Joints> = None;
    let mut failed = false;
    for (i, o) in out.iter().enumerate() {
        let s = last.unwrap_or(*seed);
        let inp = IkIn {
            arm: *arm,
            target,
            position: p[i],
            rotation: k[i],
            swivel: Swivel::nearest(s),
            source: None,
        };
        let as_ik = o.map(|pp| IkSolution {
            q: pp.q,
            elbow: Vec3::zeros(),
            wrist: inp.wrist(),
            swivel: pp.swivel,
        });
        // The elbow is not part of a path point: take FK's.
        let as_ik = as_ik.map(|mut s| {
            if let Ok(pose) = melarm_core::fk(arm, &s.q) {
                s.elbow = pose.elbow;
            }
            s
        });
        judge_ik(t, &inp, &as_ik);
        let single = melarm_core::ik(arm, target, &p[i], &k[i], Swivel::nearest(s));
        match (o, &single) {
            (Ok(pp), _) => {
                check!(
                    t,
                    pp.branch == u8::from(pp.q[3] < 0.0),
                    "item {i}: branch {} for t4 = {}",
                    pp.branch,
                    pp.q[3]
                );
                check!(t, !failed || pp.split, "item {i} after a failure is not split");
            }
            (Err(e), Ok(sol)) => t.fail(format!(
                "item {i} fails with {e:?}, but ik(Nearest) solves it ({:?}) for {arm:?} {target:?} {p:?} {k:?} {seed:?}",
                sol.q
            )),
            (Err(e), Err(se)) => check!(t, e.same(se), "item {i}: {e:?} but ik gives {se:?}"),
        }
        // Without a previous success, or with a small step, the item is the
        // single call itself.
        if let Ok(sol) = &single {
            let step = last.map_or(0.0, |q0| {
                (0..7).fold(0.0f64, |m, j| m.max(wrap(sol.q[j] - q0[j]).abs()))
            });
            if last.is_none() || step <= PATH_STEP * (1.0 - 1e-9) {
                let want = PathPoint {
                    q: sol.q,
                    swivel: sol.swivel,
                    branch: u8::from(sol.q[3] < 0.0),
                    split: failed,
                };
                check!(
                    t,
                    matches!(o, Ok(pp) if pp.same(&want)),
                    "item {i}: {o:?} but the single call gives {want:?}"
                );
            }
        }
        match o {
            Ok(pp) => {
                last = Some(pp.q);
                failed = false;
            }
            Err(_) => failed = true,
        }
    }
}

#[test]
fn adv_batch_gravity_torques_batch() {
    posture_batch(
        "batch::gravity_torques_batch",
        25,
        batch::gravity_torques_batch,
        melarm_core::gravity_torques,
        judge_gravity,
    );
}

#[test]
fn adv_batch_external_torques_batch() {
    let mut t = Tally::new("batch::external_torques_batch");
    let mut g = G::new(26);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q: Vec<Joints> = (0..n).map(|_| g.joints(&arm)).collect();
        let mut f: Vec<Vec3> = (0..n).map(|_| g.force()).collect();
        let wrong = match g.below(20) {
            0 => Some("forces"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("forces") {
            f.push(Vec3::zeros());
        }
        t.run(&(arm, &q, &f), |t| {
            let extra = usize::from(wrong == Some("out"));
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + extra];
            let r = batch::external_torques_batch(&arm, &q, &f, &mut out);
            if length_refused(t, &r, wrong.is_some(), wrong.unwrap_or("out"), n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                judge_external(t, &arm, &q[i], &f[i], o);
                let single = melarm_core::external_torques(&arm, &q[i], &f[i]);
                check!(t, o.same(&single), "item {i}: {o:?} != {single:?}");
            }
        });
    }
    t.finish();
}

#[test]
fn adv_batch_jacobian_batch() {
    posture_batch(
        "batch::jacobian_batch",
        27,
        batch::jacobian_batch,
        melarm_core::jacobian,
        judge_jacobian,
    );
}

#[test]
fn adv_batch_estimate_force_batch() {
    let mut t = Tally::new("batch::estimate_force_batch");
    let mut g = G::new(28);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let mut q = Vec::with_capacity(n);
        let mut m = Vec::with_capacity(n);
        let mut f = Vec::with_capacity(n);
        for _ in 0..n {
            let (qi, mi, fi) = estimate_input(&mut g, &arm);
            q.push(qi);
            m.push(mi);
            f.push(fi);
        }
        let wrong = match g.below(20) {
            0 => Some("measured"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("measured") {
            m.push(Joints::zeros());
        }
        t.run(&(arm, &q, &m), |t| {
            let extra = usize::from(wrong == Some("out"));
            let mut out = vec![Err(Error::NonFinite { what: "unset" }); n + extra];
            let r = batch::estimate_force_batch(&arm, &q, &m, &mut out);
            if length_refused(t, &r, wrong.is_some(), wrong.unwrap_or("out"), n) {
                return;
            }
            for (i, o) in out.iter().enumerate() {
                judge_estimate(t, &arm, &q[i], &m[i], f[i].as_ref(), o);
                let single = melarm_core::estimate_force(&arm, &q[i], &m[i]);
                check!(t, o.same(&single), "item {i}: {o:?} != {single:?}");
            }
        });
    }
    t.finish();
}
