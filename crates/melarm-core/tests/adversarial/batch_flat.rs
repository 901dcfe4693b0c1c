//! The flat batch forms (`*_into`, `*_into_at`): the single calls' rows,
//! NaN rows for failing items, the first failure as the call's error, the
//! same bits at every SIMD level, and an `out` of the wrong length refused.

use melarm_core::batch::{self, BatchError};
use melarm_core::simd::SimdLevel;
use melarm_core::{Arm, Error, Jacobian, Joints, Pose, Swivel, Target, Vec3};

use crate::estimate_force::{estimate_input, judge_estimate};
use crate::fk::judge_fk;
use crate::ik::judge_ik;
use crate::statics::{judge_external, judge_gravity, judge_jacobian};
use crate::{Bits, Expect, G, IkIn, Tally, count, mismatch, outcome, scaled};

/// A flat batch's rows against the single calls: the same numbers, NaN
/// rows where they fail, and the first failure as the call's error.
fn check_flat<const W: usize>(
    t: &mut Tally,
    r: Result<(), BatchError>,
    out: &[[f64; W]],
    singles: &[Result<[f64; W], Error>],
) {
    for (i, (row, s)) in out.iter().zip(singles).enumerate() {
        match s {
            Ok(v) => check!(t, row.same(v), "row {i}: {row:?} != {v:?}"),
            Err(_) => check!(
                t,
                row.iter().all(|v| v.is_nan()),
                "row {i} of a failing item: {row:?}"
            ),
        }
    }
    let first = singles.iter().enumerate().find_map(|(i, s)| {
        s.as_ref().err().map(|e| BatchError {
            index: i,
            error: *e,
        })
    });
    match (r, first) {
        (Ok(()), None) => {}
        (Err(e), Some(f)) => check!(
            t,
            e.index == f.index && e.error.same(&f.error) && !e.to_string().is_empty(),
            "flat batch error {e:?}, first failing item {f:?}"
        ),
        (r, f) => t.fail(format!(
            "flat batch returned {r:?}, first failing item {f:?}"
        )),
    }
}

/// A flat call with `out` one row short or long: refused, nothing written.
fn check_flat_mismatch<const W: usize>(
    t: &mut Tally,
    r: Result<(), BatchError>,
    out: &[[f64; W]],
    n: usize,
) {
    let want = BatchError {
        index: n.min(out.len()),
        error: Error::LengthMismatch {
            what: "out",
            expected: n,
            actual: out.len(),
        },
    };
    let mut e = Expect::new();
    e.end(&[mismatch("out")]);
    outcome(t, &r.map_err(|e| e.error), &e, &want);
    check!(t, r == Err(want), "{r:?} instead of {want:?}");
    check!(
        t,
        out.iter().all(|row| row.iter().all(|v| *v == 12345.0)),
        "a refused flat batch wrote its output"
    );
}

fn flat_rows(g: &mut G, arm: &Arm, n: usize) -> Vec<[f64; 7]> {
    (0..n).map(|_| g.joints(arm).into()).collect()
}

/// A flat batch over postures alone (`fk_into`, `gravity_torques_into`,
/// `jacobian_into`): the same bits at every SIMD level, an `out` of the
/// wrong length refused, and every row the single call's (judged as the
/// single call is), laid out by `row`.
fn posture_into<T, const W: usize>(
    name: &'static str,
    seed: u64,
    call: impl Fn(&Arm, &[[f64; 7]], &mut [[f64; W]]) -> Result<(), BatchError>,
    at: impl Fn(SimdLevel, &Arm, &[[f64; 7]], &mut [[f64; W]]) -> Result<(), BatchError>,
    single: impl Fn(&Arm, &Joints) -> Result<T, Error>,
    judge: impl Fn(&mut Tally, &Arm, &Joints, &Result<T, Error>),
    row: impl Fn(&T) -> [f64; W],
) {
    let mut t = Tally::new(name);
    let mut g = G::new(seed);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q = flat_rows(&mut g, &arm, n);
        let len = match g.below(10) {
            0 if n > 0 => n - 1,
            1 => n + 1,
            _ => n,
        };
        t.run(&(arm, &q), |t| {
            let mut out = vec![[12345.0; W]; len];
            let r = call(&arm, &q, &mut out);
            check_levels(t, &r, &out, |l, o| at(l, &arm, &q, o));
            if len != n {
                check_flat_mismatch(t, r, &out, n);
                return;
            }
            let singles: Vec<Result<[f64; W], Error>> = q
                .iter()
                .map(|qi| {
                    let r = single(&arm, &Joints::from(*qi));
                    judge(t, &arm, &Joints::from(*qi), &r);
                    r.map(|v| row(&v))
                })
                .collect();
            check_flat(t, r, &out, &singles);
        });
    }
    t.finish();
}

#[test]
fn adv_batch_gravity_torques_into() {
    posture_into(
        "batch::gravity_torques_into",
        29,
        batch::gravity_torques_into,
        batch::gravity_torques_into_at,
        melarm_core::gravity_torques,
        judge_gravity,
        |g: &Joints| (*g).into(),
    );
}

#[test]
fn adv_batch_jacobian_into() {
    posture_into(
        "batch::jacobian_into",
        30,
        batch::jacobian_into,
        batch::jacobian_into_at,
        melarm_core::jacobian,
        judge_jacobian,
        |j: &Jacobian| core::array::from_fn(|k| j[(k / 7, k % 7)]),
    );
}

/// The flat call at every SIMD level this CPU has gives the bits and the
/// first failure of the call at the current level.
fn check_levels<const W: usize>(
    t: &mut Tally,
    r: &Result<(), BatchError>,
    out: &[[f64; W]],
    f: impl Fn(SimdLevel, &mut [[f64; W]]) -> Result<(), BatchError>,
) {
    for level in SimdLevel::ALL.into_iter().filter(|l| l.is_available()) {
        let mut o = vec![[12345.0; W]; out.len()];
        let r2 = f(level, &mut o);
        let agree = match (&r2, r) {
            (Ok(()), Ok(())) => true,
            (Err(a), Err(b)) => a.index == b.index && a.error.same(&b.error),
            _ => false,
        };
        check!(t, agree, "at {level}: {r2:?} != {r:?}");
        let same = o
            .iter()
            .zip(out)
            .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits));
        check!(
            t,
            same,
            "at {level}: the rows differ from the current level's"
        );
    }
}

/// The [`batch::POSE_ROW`] numbers of a pose, as `batch::fk_into` lays
/// them out.
fn pose_row(p: &Pose) -> [f64; batch::POSE_ROW] {
    let mut r = [0.0; batch::POSE_ROW];
    for i in 0..3 {
        r[i] = p.elbow[i];
        r[3 + i] = p.wrist[i];
        r[6 + i] = p.hand[i];
        for (k, m) in [p.elbow_rotation, p.wrist_rotation, p.hand_rotation]
            .iter()
            .enumerate()
        {
            for j in 0..3 {
                r[9 + 9 * k + 3 * i + j] = m[(i, j)];
            }
        }
    }
    r
}

#[test]
fn adv_batch_fk_into() {
    posture_into(
        "batch::fk_into",
        31,
        batch::fk_into,
        batch::fk_into_at,
        melarm_core::fk,
        judge_fk,
        pose_row,
    );
}

#[test]
fn adv_batch_external_torques_into() {
    let mut t = Tally::new("batch::external_torques_into");
    let mut g = G::new(32);
    let mut done = 0;
    while done < count() {
        let arm = g.arm();
        let n = g.batch_len();
        done += n.max(1);
        let q = flat_rows(&mut g, &arm, n);
        let mut f: Vec<[f64; 3]> = (0..n).map(|_| g.force().into()).collect();
        // One slice too long: the forces first, then out.
        let wrong = match g.below(20) {
            0 => Some("force"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("force") {
            f.push([0.0; 3]);
        }
        t.run(&(arm, &q, &f), |t| {
            let len = n + usize::from(wrong == Some("out"));
            let mut out = vec![[12345.0; 7]; len];
            let r = batch::external_torques_into(&arm, &q, &f, &mut out);
            check_levels(t, &r, &out, |l, o| {
                batch::external_torques_into_at(l, &arm, &q, &f, o)
            });
            match wrong {
                Some("out") => return check_flat_mismatch(t, r, &out, n),
                Some(what) => {
                    let want = BatchError {
                        index: n,
                        error: Error::LengthMismatch {
                            what,
                            expected: n,
                            actual: n + 1,
                        },
                    };
                    check!(t, r == Err(want), "{r:?} instead of {want:?}");
                    check!(
                        t,
                        out.iter().all(|row| row.iter().all(|v| *v == 12345.0)),
                        "a refused flat batch wrote its output"
                    );
                    return;
                }
                None => {}
            }
            let singles: Vec<Result<[f64; 7], Error>> = q
                .iter()
                .zip(&f)
                .map(|(qi, fi)| {
                    let (qi, fi) = (Joints::from(*qi), Vec3::from(*fi));
                    let r = melarm_core::external_torques(&arm, &qi, &fi);
                    judge_external(t, &arm, &qi, &fi, &r);
                    r.map(Into::into)
                })
                .collect();
            check_flat(t, r, &out, &singles);
        });
    }
    t.finish();
}

#[test]
fn adv_batch_ik_into() {
    let mut t = Tally::new("batch::ik_into");
    let mut g = G::new(33);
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
        // Mostly the vectorised rules (lowest, a fixed swivel, lowest
        // feasible), sometimes any rule.
        let swivel = match g.below(4) {
            0 => g.any_swivel(&arm),
            1 => Swivel::LowestFeasible { margin: g.margin() },
            _ => g.lowest_or_angle(),
        };
        let mut p = Vec::with_capacity(n);
        let mut k = Vec::with_capacity(n);
        for _ in 0..n {
            let (_, pi, ki, _) = g.ik_target(&arm);
            p.push(pi);
            k.push(ki);
        }
        let p3: Vec<[f64; 3]> = p.iter().map(|v| (*v).into()).collect();
        let k9: Vec<[f64; 9]> = k
            .iter()
            .map(|m| core::array::from_fn(|i| m[(i / 3, i % 3)]))
            .collect();
        let short = g.chance(0.05) && n > 0;
        t.run(&(arm, target, swivel, &p, &k), |t| {
            let len = if short { n - 1 } else { n };
            let mut out = vec![[12345.0; 7]; len];
            let r = batch::ik_into(&arm, target, &p3, &k9, swivel, &mut out);
            check_levels(t, &r, &out, |l, o| {
                batch::ik_into_at(l, &arm, target, &p3, &k9, swivel, o)
            });
            if short {
                return check_flat_mismatch(t, r, &out, n);
            }
            let singles: Vec<Result<[f64; 7], Error>> = (0..n)
                .map(|i| {
                    let inp = IkIn {
                        arm,
                        target,
                        position: p[i],
                        rotation: k[i],
                        swivel,
                        source: None,
                    };
                    let r = melarm_core::ik(&arm, target, &p[i], &k[i], swivel);
                    judge_ik(t, &inp, &r);
                    r.map(|s| s.q.into())
                })
                .collect();
            check_flat(t, r, &out, &singles);
        });
    }
    t.finish();
}

#[test]
fn adv_batch_estimate_force_into() {
    let mut t = Tally::new("batch::estimate_force_into");
    let mut g = G::new(34);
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
            q.push(<[f64; 7]>::from(qi));
            m.push(<[f64; 7]>::from(mi));
            f.push(fi);
        }
        // One slice too long: the measured torques first, then out.
        let wrong = match g.below(20) {
            0 => Some("measured"),
            1 => Some("out"),
            _ => None,
        };
        if wrong == Some("measured") {
            m.push([0.0; 7]);
        }
        t.run(&(arm, &q, &m), |t| {
            let len = n + usize::from(wrong == Some("out"));
            let mut out = vec![[12345.0; 3]; len];
            let r = batch::estimate_force_into(&arm, &q, &m, &mut out);
            check_levels(t, &r, &out, |l, o| {
                batch::estimate_force_into_at(l, &arm, &q, &m, o)
            });
            match wrong {
                Some("out") => return check_flat_mismatch(t, r, &out, n),
                Some(what) => {
                    let want = BatchError {
                        index: n,
                        error: Error::LengthMismatch {
                            what,
                            expected: n,
                            actual: n + 1,
                        },
                    };
                    check!(t, r == Err(want), "{r:?} instead of {want:?}");
                    check!(
                        t,
                        out.iter().all(|row| row.iter().all(|v| *v == 12345.0)),
                        "a refused flat batch wrote its output"
                    );
                    return;
                }
                None => {}
            }
            let singles: Vec<Result<[f64; 3], Error>> = (0..n)
                .map(|i| {
                    let (qi, mi) = (Joints::from(q[i]), Joints::from(m[i]));
                    let r = melarm_core::estimate_force(&arm, &qi, &mi);
                    judge_estimate(t, &arm, &qi, &mi, f[i].as_ref(), &r);
                    r.map(|e| e.force.into())
                })
                .collect();
            check_flat(t, r, &out, &singles);
        });
    }
    t.finish();
}
