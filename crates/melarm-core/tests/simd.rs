//! Every SIMD level of the batch kernels gives the portable level's bits and
//! the single calls' bits, item by item, over random postures and forces
//! (in and beyond the joint ranges, both arms), with NaN, infinities and
//! huge angles mixed in so that the fallback paths run too.
//!
//! `MELARM_SIMD_DRAWS` sets the number of postures (default 200,000; CI runs
//! 1,000,000). Levels the CPU lacks are reported and skipped; `scripts/test`
//! also runs the whole core suite once per level the machine has, through
//! `MELARM_SIMD`.

mod common;
#[path = "common/iiwa.rs"]
mod iiwa_model;

use common::Rng;
use melarm_core::batch::{
    POSE_ROW, estimate_force_batch, estimate_force_into_at, external_torques_into_at, fk_into_at,
    gravity_torques_into_at, ik_batch, ik_into_at, jacobian_into_at,
};
use melarm_core::simd::SimdLevel;
use melarm_core::{
    Arm, Error, ForceEstimate, IkSolution, JointLimits, Joints, Mat3, Side, Swivel, Target, Vec3,
};

fn draws() -> usize {
    std::env::var("MELARM_SIMD_DRAWS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200_000)
}

/// Postures and forces: mostly within the limits, some anywhere in
/// (-4 pi, 4 pi), and one in 1,000 poisoned (NaN, an infinity, an angle
/// beyond the fast range, or a force of 1e300).
fn inputs(n: usize, seed: u64) -> (Vec<[f64; 7]>, Vec<[f64; 3]>) {
    let mut rng = Rng::new(seed);
    let lim = JointLimits::MELARM;
    let mut q = Vec::with_capacity(n);
    let mut f = Vec::with_capacity(n);
    for k in 0..n {
        let mut row: [f64; 7] = if k % 4 == 0 {
            rng.joints_any().into()
        } else {
            rng.joints_in(&lim).into()
        };
        let mut force = [
            rng.range(-200.0, 200.0),
            rng.range(-200.0, 200.0),
            rng.range(-200.0, 200.0),
        ];
        if k % 1000 == 999 {
            match (k / 1000) % 5 {
                0 => row[k % 7] = f64::NAN,
                1 => row[k % 7] = f64::NEG_INFINITY,
                2 => row[k % 7] = 3.0e5,
                3 => force[k % 3] = 1e300,
                _ => force[k % 3] = f64::NAN,
            }
        }
        q.push(row);
        f.push(force);
    }
    (q, f)
}

fn bits<const W: usize>(rows: &[[f64; W]]) -> Vec<[u64; W]> {
    rows.iter().map(|r| r.map(f64::to_bits)).collect()
}

/// Runs `f` at every available level and checks each against the portable
/// level, bit for bit, including the reported first failure.
fn same_at_every_level<const W: usize, E: PartialEq + std::fmt::Debug>(
    name: &str,
    n: usize,
    f: impl Fn(SimdLevel, &mut [[f64; W]]) -> E,
) -> Vec<[f64; W]> {
    let mut reference = vec![[0.0; W]; n];
    let first = f(SimdLevel::Portable, &mut reference);
    for level in SimdLevel::ALL {
        if !level.is_available() {
            println!("{name}: {level} not available on this CPU, skipped");
            continue;
        }
        let mut out = vec![[0.0; W]; n];
        assert_eq!(
            f(level, &mut out),
            first,
            "{name} at {level}: first failure"
        );
        let (a, b) = (bits(&out), bits(&reference));
        if let Some(i) = (0..n).find(|&i| a[i] != b[i]) {
            panic!(
                "{name} at {level}, item {i}: {:?} != portable {:?}",
                out[i], reference[i]
            );
        }
        // Run to run: the same bits again.
        let mut again = vec![[0.0; W]; n];
        f(level, &mut again);
        assert!(bits(&again) == a, "{name} at {level}: not repeatable");
        println!("{name}: {level} equals portable over {n} items");
    }
    reference
}

fn same_bits_or_both_fail<const W: usize>(
    name: &str,
    i: usize,
    row: &[f64; W],
    single: Option<[f64; W]>,
) {
    match single {
        Some(s) => assert!(
            row.map(f64::to_bits) == s.map(f64::to_bits),
            "{name} item {i}: batch {row:?} != single {s:?}"
        ),
        None => assert!(row.iter().all(|v| v.is_nan()), "{name} item {i}: {row:?}"),
    }
}

#[test]
fn every_level_equals_portable_and_the_single_calls() {
    let n = draws();
    for (side, seed) in [(Side::Right, 1), (Side::Left, 2)] {
        let arm = Arm::melarm(side);
        let (q, f) = inputs(n, seed);
        let g = same_at_every_level("gravity", n, |l, o| {
            gravity_torques_into_at(l, &arm, &q, o).err()
        });
        let j = same_at_every_level("jacobian", n, |l, o| jacobian_into_at(l, &arm, &q, o).err());
        let e = same_at_every_level("external", n, |l, o| {
            external_torques_into_at(l, &arm, &q, &f, o).err()
        });
        let p =
            same_at_every_level::<POSE_ROW, _>("fk", n, |l, o| fk_into_at(l, &arm, &q, o).err());
        // The portable batch equals the single calls (so every level does).
        for i in 0..n {
            let qi = Joints::from(q[i]);
            let s = melarm_core::gravity_torques(&arm, &qi).ok().map(Into::into);
            same_bits_or_both_fail("gravity", i, &g[i], s);
            let s = melarm_core::jacobian(&arm, &qi).ok().map(|m| {
                let mut r = [0.0; 21];
                for (k, v) in r.iter_mut().enumerate() {
                    *v = m[(k / 7, k % 7)];
                }
                r
            });
            same_bits_or_both_fail("jacobian", i, &j[i], s);
            let s = melarm_core::external_torques(&arm, &qi, &Vec3::from(f[i]))
                .ok()
                .map(Into::into);
            same_bits_or_both_fail("external", i, &e[i], s);
            let s = melarm_core::fk(&arm, &qi).ok().map(|p| {
                let mut r = [0.0; POSE_ROW];
                r[0..3].copy_from_slice(p.elbow.as_slice());
                r[3..6].copy_from_slice(p.wrist.as_slice());
                r[6..9].copy_from_slice(p.hand.as_slice());
                for (k, m) in [p.elbow_rotation, p.wrist_rotation, p.hand_rotation]
                    .iter()
                    .enumerate()
                {
                    for a in 0..3 {
                        for b in 0..3 {
                            r[9 + 9 * k + 3 * a + b] = m[(a, b)];
                        }
                    }
                }
                r
            });
            same_bits_or_both_fail("fk", i, &p[i], s);
        }
    }
}

#[test]
fn the_current_level_is_available_and_obeys_melarm_simd() {
    let current = SimdLevel::current();
    assert!(current.is_available());
    match std::env::var("MELARM_SIMD").ok().as_deref() {
        Some(name) if SimdLevel::from_name(name).is_some() => {
            assert_eq!(current, SimdLevel::from_name(name).unwrap().best_up_to())
        }
        _ => assert_eq!(current, SimdLevel::best()),
    }
}

/// Hand (or wrist) targets from FK of the postures, with one in 50 spoiled:
/// out of reach, at the shoulder, a matrix off a rotation, a NaN.
fn targets(arm: &Arm, q: &[[f64; 7]], target: Target) -> (Vec<[f64; 3]>, Vec<[f64; 9]>) {
    let mut pos = Vec::with_capacity(q.len());
    let mut rot = Vec::with_capacity(q.len());
    for (k, qk) in q.iter().enumerate() {
        let (mut p, mut r) = match melarm_core::fk(arm, &Joints::from(*qk)) {
            Ok(pose) => {
                let p = match target {
                    Target::Hand => pose.hand,
                    Target::Wrist => pose.wrist,
                };
                (p, pose.hand_rotation)
            }
            Err(_) => (Vec3::new(f64::NAN, 0.0, 0.0), Mat3::identity()),
        };
        if k % 50 == 49 {
            match (k / 50) % 5 {
                0 => p *= 3.0,
                1 => p = Vec3::zeros(),
                2 => r[(0, 0)] += 1e-3,
                3 => r[(2, 1)] = f64::NAN,
                _ => p = Vec3::new(1e-300, -1e-300, 0.0),
            }
        }
        pos.push(p.into());
        rot.push(core::array::from_fn(|i| r[(i / 3, i % 3)]));
    }
    (pos, rot)
}

#[test]
fn ik_at_every_level_equals_the_single_calls() {
    let n = draws() / 20;
    for (side, seed) in [(Side::Right, 3), (Side::Left, 4)] {
        for arm in [Arm::melarm(side), Arm::melarm(side).without_limits()] {
            let (q, _) = inputs(n, seed);
            for target in [Target::Hand, Target::Wrist] {
                let (pos, rot) = targets(&arm, &q, target);
                for swivel in [
                    Swivel::Lowest,
                    Swivel::Angle(0.3),
                    Swivel::Angle(-2.0),
                    Swivel::LOWEST_FEASIBLE,
                    Swivel::LowestFeasible { margin: 0.05 },
                ] {
                    let name = format!("ik {side:?} {target:?} {swivel:?}");
                    let r = same_at_every_level(&name, n, |l, o| {
                        ik_into_at(l, &arm, target, &pos, &rot, swivel, o).err()
                    });
                    for i in 0..n {
                        let m = Mat3::from_row_slice(&rot[i]);
                        let s = melarm_core::ik(&arm, target, &Vec3::from(pos[i]), &m, swivel)
                            .ok()
                            .map(|s| s.q.into());
                        same_bits_or_both_fail(&name, i, &r[i], s);
                    }
                }
            }
        }
    }
}

/// Digests of the bits of the single calls that find swivel sets, one per
/// arm and call (so a failure names them): each arc of `feasible_swivels`
/// (ends and bounds), the lowest-feasible IK and `ik_all`, on MELARM's two
/// arms and an iiwa-shaped chain arm.
fn swivel_calls_digest(n: usize) -> String {
    let chain = Arm::from_chain(&iiwa_model::iiwa()).unwrap();
    let mut out = Vec::new();
    for (k, arm) in [Arm::melarm(Side::Right), Arm::melarm(Side::Left), chain]
        .into_iter()
        .enumerate()
    {
        let mut h = [0xcbf2_9ce4_8422_2325u64; 3];
        let eat = |h: &mut u64, v: u64| {
            *h ^= v;
            *h = h.wrapping_mul(0x0100_0000_01b3);
        };
        let mut rng = Rng::new(11 + k as u64);
        let lim = *arm.limits().unwrap();
        for _ in 0..n {
            let q = rng.joints_in(&lim);
            let pose = melarm_core::fk(&arm, &q).unwrap();
            let (p, r) = (pose.hand, pose.hand_rotation);
            for margin in [0.0, 0.2] {
                match melarm_core::feasible_swivels(&arm, Target::Hand, &p, Some(&r), margin) {
                    Ok(s) => {
                        for set in s.branches.iter().chain([&s.union]) {
                            for a in set.arcs() {
                                eat(&mut h[0], a.start.to_bits());
                                eat(&mut h[0], a.end.to_bits());
                                let b = [a.start_bound, a.end_bound];
                                for b in b {
                                    eat(&mut h[0], u64::from(b.joint) << 1 | u64::from(b.upper));
                                }
                            }
                            eat(&mut h[0], set.len() as u64);
                        }
                    }
                    Err(_) => eat(&mut h[0], 1),
                }
                let swivel = Swivel::LowestFeasible { margin };
                match melarm_core::ik(&arm, Target::Hand, &p, &r, swivel) {
                    Ok(s) => {
                        for v in s.q.iter().chain([&s.swivel]) {
                            eat(&mut h[1], v.to_bits());
                        }
                    }
                    Err(_) => eat(&mut h[1], 2),
                }
            }
            let phi = rng.range(-3.0, 3.0);
            if let Ok(all) = melarm_core::ik_all(&arm, Target::Hand, &p, &r, phi) {
                for c in all.as_slice() {
                    for v in c.q.iter().chain([&c.fk_error]) {
                        eat(&mut h[2], v.to_bits());
                    }
                }
            }
        }
        for (call, h) in ["feasible_swivels", "lowest-feasible", "ik_all"]
            .iter()
            .zip(h)
        {
            out.push(format!("arm{k}:{call}:{h:016x}"));
        }
    }
    out.join(",")
}

/// The single calls run the code built for the process's SIMD level, so a
/// comparison takes one process per level: this test runs itself again
/// with `MELARM_SIMD` set to each level the CPU has, and every run must
/// print the same digest.
#[test]
fn swivel_single_calls_give_the_same_bits_at_every_level() {
    let n = draws() / 200;
    if std::env::var_os("MELARM_SIMD_DIGEST").is_some() {
        println!(
            "digest={} level={}",
            swivel_calls_digest(n),
            SimdLevel::single()
        );
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let mut seen: Vec<(SimdLevel, String)> = Vec::new();
    for level in SimdLevel::ALL.into_iter().filter(|l| l.is_available()) {
        let out = std::process::Command::new(&exe)
            .args([
                "swivel_single_calls_give_the_same_bits_at_every_level",
                "--exact",
                "--nocapture",
                "--test-threads=1",
            ])
            .env("MELARM_SIMD", level.name())
            .env("MELARM_SIMD_DIGEST", "1")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        let digest = text
            .lines()
            .find_map(|l| {
                l.split_once("digest=")
                    .and_then(|(_, d)| d.split_whitespace().next())
            })
            .unwrap_or_else(|| panic!("no digest at {level}: {text}"))
            .to_string();
        seen.push((level, digest));
    }
    for (level, digest) in &seen[1..] {
        let differ: Vec<_> = digest
            .split(',')
            .zip(seen[0].1.split(','))
            .filter(|(a, b)| a != b)
            .map(|(a, _)| a.rsplit_once(':').map_or(a, |x| x.0))
            .collect();
        assert!(
            differ.is_empty(),
            "{level} differs from {}: {differ:?}",
            seen[0].0
        );
    }
}

/// Measured torques for [`estimate_force`](melarm_core::estimate_force):
/// gravity plus a random hand force plus noise at each posture, with every
/// 100th item spoiled in turn (NaN, an infinity, torques so large the
/// estimate overflows, torques whose residual squares overflow, huge
/// negative ones) and some postures replaced by singular ones (hanging
/// straight down, elbow and wrist straight) or nearly singular ones.
fn force_inputs(arm: &Arm, n: usize, seed: u64) -> (Vec<[f64; 7]>, Vec<[f64; 7]>) {
    let (mut q, f) = inputs(n, seed);
    let mut rng = Rng::new(seed ^ 0x5eed);
    let mut tau = Vec::with_capacity(n);
    for k in 0..n {
        match k % 100 {
            10 => q[k] = [0.0; 7],
            20 => q[k] = [0.4, -0.3, 0.2, 0.0, 0.0, 0.0, 0.0],
            30 => q[k] = [0.4, -0.3, 0.2, 1e-9, 0.0, 1e-9, 0.0],
            40 => q[k] = [0.4, -0.3, 0.2, 1e-6, 0.1, -1e-6, 0.2],
            _ => {}
        }
        let qk = Joints::from(q[k]);
        let base = match (
            melarm_core::gravity_torques(arm, &qk),
            melarm_core::external_torques(arm, &qk, &Vec3::from(f[k])),
        ) {
            (Ok(g), Ok(e)) => g + e,
            _ => Joints::zeros(),
        };
        let mut t: [f64; 7] = core::array::from_fn(|i| base[i] + rng.range(-0.5, 0.5));
        match k % 100 {
            50 => t[k % 7] = f64::NAN,
            60 => t[k % 7] = f64::INFINITY,
            70 => t = [1e308; 7],
            80 => t[k % 7] = 1e160,
            90 => t[k % 7] = -1e305,
            _ => {}
        }
        tau.push(t);
    }
    (q, tau)
}

/// The single call's `estimate_force` as the flat row, or `None`.
fn force_single(arm: &Arm, q: &[f64; 7], t: &[f64; 7]) -> Result<ForceEstimate, Error> {
    melarm_core::estimate_force(arm, &Joints::from(*q), &Joints::from(*t))
}

fn same_estimate(
    name: &str,
    i: usize,
    a: &Result<ForceEstimate, Error>,
    b: &Result<ForceEstimate, Error>,
) {
    match (a, b) {
        (Ok(a), Ok(b)) => {
            let bits = |e: &ForceEstimate| {
                [e.force.x, e.force.y, e.force.z, e.condition, e.residual].map(f64::to_bits)
            };
            assert!(
                bits(a) == bits(b),
                "{name} item {i}: batch {a:?} != single {b:?}"
            );
        }
        (a, b) => assert_eq!(a, b, "{name} item {i}"),
    }
}

#[test]
fn estimate_force_at_every_level_equals_the_single_calls() {
    // Not a multiple of any level's lane count: the remainder runs too.
    let n = draws() / 20 + 5;
    for (side, seed) in [(Side::Right, 5), (Side::Left, 6)] {
        let arm = Arm::melarm(side);
        let (q, t) = force_inputs(&arm, n, seed);
        let name = format!("estimate_force {side:?}");
        let r = same_at_every_level(&name, n, |l, o| {
            estimate_force_into_at(l, &arm, &q, &t, o).err()
        });
        let mut first = None;
        let (mut ok, mut refused) = (0, [0usize; 3]);
        for i in 0..n {
            let s = force_single(&arm, &q[i], &t[i]);
            match &s {
                Ok(_) => ok += 1,
                Err(Error::NonFinite { .. }) => refused[0] += 1,
                Err(Error::Singular { .. }) => refused[1] += 1,
                Err(_) => refused[2] += 1,
            }
            if let (Err(e), None) = (&s, &first) {
                first = Some((i, *e));
            }
            same_bits_or_both_fail(&name, i, &r[i], s.ok().map(|e| e.force.into()));
        }
        // The batch's first failure is the first failing single call.
        let err = estimate_force_into_at(SimdLevel::Portable, &arm, &q, &t, &mut vec![[0.0; 3]; n]);
        let err = err.unwrap_err();
        assert_eq!(Some((err.index, err.error)), first, "{name}: first failure");
        // Every kind of outcome occurred, so every path ran.
        assert!(
            ok > n / 2 && refused.iter().all(|&c| c > 0),
            "{name}: {ok} {refused:?}"
        );
    }
}

/// The whole-result batches (`ik_batch`, `estimate_force_batch`) at the
/// process's SIMD level against the single calls, item by item: panics on
/// the first difference in bits or error, else returns a digest of every
/// result's bits.
fn whole_result_batches_digest(n: usize) -> String {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |v: u64| {
        h ^= v;
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    for (side, seed) in [(Side::Right, 7), (Side::Left, 8)] {
        let limited = Arm::melarm(side);
        let (q, t) = force_inputs(&limited, n, seed);
        let qj: Vec<Joints> = q.iter().map(|q| Joints::from(*q)).collect();
        let tj: Vec<Joints> = t.iter().map(|t| Joints::from(*t)).collect();
        let mut out = vec![Err(Error::NonFinite { what: "" }); n];
        estimate_force_batch(&limited, &qj, &tj, &mut out).unwrap();
        for i in 0..n {
            let s = force_single(&limited, &q[i], &t[i]);
            same_estimate(&format!("estimate_force_batch {side:?}"), i, &out[i], &s);
            match s {
                Ok(e) => [e.force.x, e.force.y, e.force.z, e.condition, e.residual]
                    .iter()
                    .for_each(|v| eat(v.to_bits())),
                Err(_) => eat(1),
            }
        }
        for arm in [limited, limited.without_limits()] {
            for target in [Target::Hand, Target::Wrist] {
                let (pos, rot) = targets(&arm, &q, target);
                let pos: Vec<Vec3> = pos.iter().map(|p| Vec3::from(*p)).collect();
                let rot: Vec<Mat3> = rot.iter().map(|r| Mat3::from_row_slice(r)).collect();
                for swivel in [
                    Swivel::Lowest,
                    Swivel::Angle(0.3),
                    Swivel::Angle(-2.0),
                    Swivel::Angle(f64::NAN),
                    Swivel::LOWEST_FEASIBLE,
                    Swivel::LowestFeasible { margin: 0.05 },
                    Swivel::LowestFeasible { margin: -1.0 },
                ] {
                    let name = format!("ik_batch {side:?} {target:?} {swivel:?}");
                    let mut out = vec![Err(Error::NonFinite { what: "" }); n];
                    ik_batch(&arm, target, &pos, &rot, swivel, &mut out).unwrap();
                    for i in 0..n {
                        let s = melarm_core::ik(&arm, target, &pos[i], &rot[i], swivel);
                        match (&out[i], &s) {
                            (Ok(a), Ok(b)) => {
                                let bits = |s: &IkSolution| -> Vec<u64> {
                                    s.q.iter()
                                        .chain(s.elbow.iter())
                                        .chain(s.wrist.iter())
                                        .chain([&s.swivel])
                                        .map(|v| v.to_bits())
                                        .collect()
                                };
                                assert!(
                                    bits(a) == bits(b),
                                    "{name} item {i}: batch {a:?} != single {b:?}"
                                );
                                bits(a).into_iter().for_each(&mut eat);
                            }
                            (a, b) => {
                                assert_eq!(a, b, "{name} item {i}");
                                eat(2);
                            }
                        }
                    }
                }
            }
        }
    }
    format!("{h:016x}")
}

/// `ik_batch` and `estimate_force_batch` run at the process's SIMD level
/// (they have no `*_at` form): this test runs itself again with
/// `MELARM_SIMD` set to each level the CPU has; every run must match the
/// single calls item by item and print the same digest.
#[test]
fn whole_result_batches_equal_the_single_calls_at_every_level() {
    // Not a multiple of any level's lane count.
    let n = draws() / 100 + 3;
    if std::env::var_os("MELARM_SIMD_WHOLE").is_some() {
        println!(
            "digest={} level={}",
            whole_result_batches_digest(n),
            SimdLevel::current()
        );
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let mut seen: Vec<(SimdLevel, String)> = Vec::new();
    for level in SimdLevel::ALL.into_iter().filter(|l| l.is_available()) {
        let out = std::process::Command::new(&exe)
            .args([
                "whole_result_batches_equal_the_single_calls_at_every_level",
                "--exact",
                "--nocapture",
                "--test-threads=1",
            ])
            .env("MELARM_SIMD", level.name())
            .env("MELARM_SIMD_WHOLE", "1")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "at {level}: {text}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let line = text
            .lines()
            .find_map(|l| l.split_once("digest=").map(|x| x.1.to_string()))
            .unwrap_or_else(|| panic!("no digest at {level}: {text}"));
        assert!(line.ends_with(&format!("level={level}")), "{line}");
        seen.push((level, line.split_whitespace().next().unwrap().to_string()));
    }
    for (level, digest) in &seen[1..] {
        assert_eq!(digest, &seen[0].1, "{level} differs from {}", seen[0].0);
    }
}
