//! The exact feasible swivel set: the lowest feasible elbow solves every
//! posture drawn inside the limits and is never higher than it; membership
//! agrees with the solver sampled densely; each boundary puts its joint on
//! its limit; narrow arcs are found; every IK solution; IK that follows a
//! seed; the binding limit when nothing is feasible.

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use common::{DEG, Rng, rot_err};
use melarm_core::{
    Arm, Error, FeasibleSwivels, JointLimits, Joints, Mat3, Side, Swivel, Target, Vec3,
    feasible_swivels, fk, ik, ik_all, potential_energy,
};

/// How many source postures per arm the coverage test draws; the release
/// run of `scripts/test` sets `MELARM_COVERAGE=1000000`.
fn coverage_count() -> usize {
    std::env::var("MELARM_COVERAGE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000)
}

#[test]
fn lowest_feasible_solves_every_in_limit_posture_and_is_never_higher() {
    let n = coverage_count();
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side);
        let lim = *arm.limits().unwrap();
        let mut rng = Rng::new(77 + side as u64);
        let (mut worst_p, mut worst_r, mut worst_u) = (0.0f64, 0.0f64, f64::NEG_INFINITY);
        for i in 0..n {
            let q0 = rng.joints_in(&lim);
            let pose = fk(&arm, &q0).unwrap();
            let sol = ik(
                &arm,
                Target::Hand,
                &pose.hand,
                &pose.hand_rotation,
                Swivel::LOWEST_FEASIBLE,
            )
            .unwrap_or_else(|e| panic!("{side:?} item {i}: {q0:?} -> {e}"));
            assert!(
                melarm_core::within_limits(&arm, &sol.q),
                "{side:?} {i}: {:?}",
                sol.q
            );
            let p = fk(&arm, &sol.q).unwrap();
            worst_p = worst_p.max((p.hand - pose.hand).norm());
            worst_r = worst_r.max(rot_err(&p.hand_rotation, &pose.hand_rotation));
            let du = potential_energy(&arm, &sol.q).unwrap() - potential_energy(&arm, &q0).unwrap();
            worst_u = worst_u.max(du);
            assert!(
                du <= 1e-9,
                "{side:?} {i}: {du} J higher than the source {q0:?}"
            );
        }
        eprintln!(
            "{side:?}: {n} postures, all solved; worst position {worst_p:.1e} m, rotation \
             {worst_r:.1e}, energy above the source {worst_u:.1e} J"
        );
        assert!(worst_p < 1e-9 && worst_r < 1e-9);
    }
}

/// Whether the solver finds a posture within the limits at `phi`.
fn solver_ok(arm: &Arm, h: &Vec3, k: &Mat3, phi: f64) -> bool {
    ik(arm, Target::Hand, h, k, Swivel::Angle(phi)).is_ok()
}

fn random_target(rng: &mut Rng, arm: &Arm) -> (Vec3, Mat3) {
    // Half from postures inside the limits (feasible somewhere), half from
    // anywhere (often infeasible, often narrow).
    let q = if rng.unit() < 0.5 {
        rng.joints_in(arm.limits().unwrap())
    } else {
        rng.joints_any()
    };
    let p = fk(arm, &q).unwrap();
    (p.hand, p.hand_rotation)
}

fn distance_to_boundary(sets: &FeasibleSwivels, phi: f64) -> f64 {
    let mut d = f64::INFINITY;
    for set in sets.branches.iter().chain([&sets.union]) {
        for a in set.arcs() {
            d = d.min((phi - a.start).abs()).min((phi - a.end).abs());
        }
    }
    d
}

#[test]
fn membership_agrees_with_the_solver_sampled_densely() {
    // `scripts/test` runs the full check: 10,000 targets, 100,000 swivels
    // each (MELARM_BRUTE_TARGETS, MELARM_BRUTE_SAMPLES).
    let env = |k: &str, d: usize| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let targets = env("MELARM_BRUTE_TARGETS", 300);
    let samples = env("MELARM_BRUTE_SAMPLES", 10_000);
    let mut rng = Rng::new(5);
    let cases: Vec<(Side, Vec3, Mat3)> = (0..targets)
        .map(|t| {
            let side = if t % 2 == 0 { Side::Right } else { Side::Left };
            let (h, k) = random_target(&mut rng, &Arm::melarm(side));
            (side, h, k)
        })
        .collect();
    // Two threads: the machine's two cores.
    let check = |part: &[(Side, Vec3, Mat3)]| -> (usize, usize) {
        let (mut checked, mut narrow) = (0usize, 0usize);
        for (t, (side, h, k)) in part.iter().enumerate() {
            let arm = Arm::melarm(*side);
            let Ok(sets) = feasible_swivels(&arm, Target::Hand, h, Some(k), 0.0) else {
                continue;
            };
            narrow += sets.union.arcs().iter().filter(|a| a.len() < DEG).count();
            for i in 0..samples {
                let phi = -PI + (i as f64 + 0.5) * (2.0 * PI / samples as f64);
                if distance_to_boundary(&sets, phi) <= 1e-9 {
                    continue;
                }
                assert_eq!(
                    sets.union.contains(phi),
                    solver_ok(&arm, h, k, phi),
                    "{side:?} target {t} at phi {phi}: {:?}",
                    sets.union.arcs()
                );
                checked += 1;
            }
        }
        (checked, narrow)
    };
    let (a, b) = cases.split_at(cases.len() / 2);
    let (ra, rb) = std::thread::scope(|s| {
        let ha = s.spawn(|| check(a));
        let hb = s.spawn(|| check(b));
        (ha.join().unwrap(), hb.join().unwrap())
    });
    eprintln!(
        "{} targets x {samples} swivels: {} samples agree; {} arcs narrower than a degree",
        targets,
        ra.0 + rb.0,
        ra.1 + rb.1
    );
}

#[test]
fn every_boundary_puts_its_joint_on_its_limit() {
    let mut rng = Rng::new(6);
    let mut seen = [0usize; 7];
    for t in 0..2000 {
        let side = if t % 2 == 0 { Side::Right } else { Side::Left };
        let arm = Arm::melarm(side);
        let lim = *arm.limits().unwrap();
        let (h, k) = random_target(&mut rng, &arm);
        let Ok(sets) = feasible_swivels(&arm, Target::Hand, &h, Some(&k), 0.0) else {
            continue;
        };
        for (branch, set) in sets.branches.iter().enumerate() {
            for a in set.arcs() {
                for (phi, b) in [(a.start, a.start_bound), (a.end, a.end_bound)] {
                    if b.joint == 0 {
                        continue;
                    }
                    let j = (b.joint - 1) as usize;
                    // The solver's posture of that branch at the boundary.
                    let all = ik_all(&arm, Target::Hand, &h, &k, phi).unwrap();
                    let q = all.as_slice()[branch * 4].q;
                    let l = if b.upper { lim.upper[j] } else { lim.lower[j] };
                    assert!(
                        (q[j] - l).abs() < 1e-12,
                        "{side:?} target {t}: joint {} at {} vs limit {l}",
                        b.joint,
                        q[j]
                    );
                    seen[j] += 1;
                }
            }
        }
    }
    eprintln!("boundaries checked per joint: {seen:?}");
    assert!(seen.iter().filter(|&&n| n > 0).count() >= 5, "{seen:?}");
}

#[test]
fn a_feasible_arc_narrower_than_a_hundredth_of_a_degree_is_found() {
    // Build a target, then set joint 1's limits around its value at one
    // swivel so that only a sliver of the circle stays feasible.
    let base = Arm::melarm(Side::Right);
    let q = Joints::from([0.3, -0.2, 0.4, 0.8, -0.3, 0.2, 0.1]);
    let pose = fk(&base, &q).unwrap();
    let open = JointLimits {
        lower: [-PI; 7],
        upper: [PI; 7],
    };
    // How fast t1 moves with the swivel here.
    let at = |phi: f64| {
        ik(
            &base.without_limits(),
            Target::Hand,
            &pose.hand,
            &pose.hand_rotation,
            Swivel::Angle(phi),
        )
        .unwrap()
        .q
    };
    let phi0 = ik(
        &base.without_limits(),
        Target::Hand,
        &pose.hand,
        &pose.hand_rotation,
        Swivel::nearest(q),
    )
    .unwrap()
    .swivel;
    let rate = (at(phi0 + 1e-6)[0] - at(phi0 - 1e-6)[0]) / 2e-6;
    let width = 0.005 * DEG; // the arc we want, radians of swivel
    let mut lim = open;
    let t1 = at(phi0)[0];
    let half = 0.5 * width * rate.abs();
    lim.lower[0] = t1 - half;
    lim.upper[0] = t1 + half;
    let params = melarm_core::ArmParams {
        limits: Some(lim),
        ..*base.params()
    };
    let arm = Arm::new(params).unwrap();
    let sets = feasible_swivels(
        &arm,
        Target::Hand,
        &pose.hand,
        Some(&pose.hand_rotation),
        0.0,
    )
    .unwrap();
    let arcs = sets.union.arcs();
    assert!(!arcs.is_empty(), "the narrow arc was missed");
    let a = arcs.iter().find(|a| a.contains(phi0)).expect("arc at phi0");
    assert!(a.len() < 0.01 * DEG && a.len() > 0.001 * DEG, "{a:?}");
    assert_eq!(a.start_bound.joint, 1);
    // And the lowest feasible elbow lands on it.
    let sol = ik(
        &arm,
        Target::Hand,
        &pose.hand,
        &pose.hand_rotation,
        Swivel::LOWEST_FEASIBLE,
    )
    .unwrap();
    assert!(melarm_core::within_limits(&arm, &sol.q));
}

#[test]
fn a_margin_shrinks_the_set_and_keeps_the_solution_inside() {
    let arm = Arm::melarm(Side::Right);
    let lim = *arm.limits().unwrap();
    let mut rng = Rng::new(8);
    let margin = 2.0 * DEG;
    let mut tried = 0;
    for _ in 0..500 {
        let q = rng.joints_in(&lim);
        let p = fk(&arm, &q).unwrap();
        let full =
            feasible_swivels(&arm, Target::Hand, &p.hand, Some(&p.hand_rotation), 0.0).unwrap();
        let inner =
            feasible_swivels(&arm, Target::Hand, &p.hand, Some(&p.hand_rotation), margin).unwrap();
        assert!(inner.union.measure() <= full.union.measure() + 1e-12);
        if let Ok(sol) = ik(
            &arm,
            Target::Hand,
            &p.hand,
            &p.hand_rotation,
            Swivel::LowestFeasible { margin },
        ) {
            tried += 1;
            for j in 0..7 {
                assert!(
                    sol.q[j] >= lim.lower[j] + margin - 1e-9
                        && sol.q[j] <= lim.upper[j] - margin + 1e-9,
                    "joint {} at {} too near its limit",
                    j + 1,
                    sol.q[j]
                );
            }
        }
    }
    assert!(tried > 100, "{tried}");
    assert!(matches!(
        feasible_swivels(&arm, Target::Wrist, &Vec3::new(0.1, 0.5, -0.9), None, -1.0),
        Err(Error::InvalidParameter { name: "margin", .. })
    ));
}

#[test]
fn ik_all_gives_eight_postures_at_the_same_pose() {
    let mut rng = Rng::new(9);
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side);
        for _ in 0..500 {
            let q = rng.joints_any();
            let p = fk(&arm, &q).unwrap();
            let phi = rng.range(-PI, PI);
            let all = ik_all(&arm, Target::Hand, &p.hand, &p.hand_rotation, phi).unwrap();
            assert_eq!(all.len(), 8);
            for (i, c) in all.as_slice().iter().enumerate() {
                assert!(c.fk_error < 1e-9, "{side:?} solution {i}: {}", c.fk_error);
                assert_eq!(c.within_limits, melarm_core::within_limits(&arm, &c.q));
                assert!(c.q.iter().all(|v| *v > -PI - 1e-12 && *v <= PI + 1e-12));
            }
            // The solver's own answer at phi is one of them.
            if let Ok(sol) = ik(
                &arm,
                Target::Hand,
                &p.hand,
                &p.hand_rotation,
                Swivel::Angle(phi),
            ) {
                assert!(
                    all.as_slice().iter().any(|c| (c.q - sol.q).amax() < 1e-12),
                    "{side:?}"
                );
            }
        }
    }
}

#[test]
fn nearest_follows_a_path_and_jumps_only_where_the_set_splits() {
    let (mut jumps, mut fast, mut splits, mut points) = (0, 0, 0, 0);
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side);
        let mut rng = Rng::new(10 + side as u64);
        let lim = *arm.limits().unwrap();
        for _ in 0..20 {
            // A smooth random path through the workspace: the hand poses of
            // a quadratic Bezier curve in joint space between three postures
            // inside the limits (so every pose on it is reachable).
            let a = rng.joints_in(&lim);
            let b = rng.joints_in(&lim);
            let c = rng.joints_in(&lim);
            let n = 300;
            let poses: Vec<_> = (0..=n)
                .map(|i| {
                    let s = i as f64 / n as f64;
                    let q = a * (1.0 - s) * (1.0 - s) + b * 2.0 * s * (1.0 - s) + c * s * s;
                    fk(&arm, &q).unwrap()
                })
                .collect();
            let positions: Vec<Vec3> = poses.iter().map(|p| p.hand).collect();
            let rotations: Vec<Mat3> = poses.iter().map(|p| p.hand_rotation).collect();
            let mut out = vec![Ok(melarm_core::batch::PathPoint::default()); positions.len()];
            melarm_core::batch::ik_path(&arm, Target::Hand, &positions, &rotations, &a, &mut out)
                .unwrap();
            let pts: Vec<_> = out.iter().map(|r| *r.as_ref().unwrap()).collect();
            let steps: Vec<f64> = pts.windows(2).map(|w| (w[1].q - w[0].q).amax()).collect();
            let mut sorted = steps.clone();
            sorted.sort_by(f64::total_cmp);
            let median = sorted[sorted.len() / 2];
            for (i, s) in steps.iter().enumerate() {
                if *s <= 5.0 * median.max(1e-6) {
                    continue;
                }
                // A big step is a jump only if it stays big however finely
                // the path is followed: near the wrist gimbal the joints
                // move fast but continuously. Follow the stretch between
                // the two poses in 64 sub-steps.
                let sq = |t: f64| a * (1.0 - t) * (1.0 - t) + b * 2.0 * t * (1.0 - t) + c * t * t;
                let sub: Vec<_> = (0..=64)
                    .map(|k| fk(&arm, &sq((i as f64 + k as f64 / 64.0) / n as f64)).unwrap())
                    .collect();
                let sp: Vec<Vec3> = sub.iter().map(|p| p.hand).collect();
                let sr: Vec<Mat3> = sub.iter().map(|p| p.hand_rotation).collect();
                let mut so = vec![Ok(melarm_core::batch::PathPoint::default()); sp.len()];
                melarm_core::batch::ik_path(&arm, Target::Hand, &sp, &sr, &pts[i].q, &mut so)
                    .unwrap();
                let fine = so
                    .windows(2)
                    .map(|w| (w[1].as_ref().unwrap().q - w[0].as_ref().unwrap().q).amax())
                    .fold(0.0, f64::max);
                if fine > 0.5 * s {
                    jumps += 1;
                    assert!(
                        pts[i + 1].split,
                        "{side:?}: jump {s} at {} not reported\n{:?}\n{:?}\n{:?}",
                        i + 1,
                        pts[i],
                        pts[i + 1],
                        feasible_swivels(
                            &arm,
                            Target::Hand,
                            &positions[i + 1],
                            Some(&rotations[i + 1]),
                            0.0
                        )
                        .unwrap()
                        .branches[pts[i + 1].branch as usize]
                            .arcs()
                    );
                } else {
                    fast += 1;
                }
            }
            splits += pts.iter().filter(|p| p.split).count();
            points += pts.len();
            for (p, r) in pts.iter().zip(&poses) {
                assert!(melarm_core::within_limits(&arm, &p.q));
                assert!((fk(&arm, &p.q).unwrap().hand - r.hand).norm() < 1e-9);
            }
        }
        // Seeded with the posture itself, nearest returns it.
        for _ in 0..200 {
            let q = rng.joints_in(&lim);
            let p = fk(&arm, &q).unwrap();
            let sol = ik(
                &arm,
                Target::Hand,
                &p.hand,
                &p.hand_rotation,
                Swivel::nearest(q),
            )
            .unwrap();
            assert!((sol.q - q).amax() < 1e-6, "{side:?}: {:?} vs {q:?}", sol.q);
        }
    }
    eprintln!(
        "{points} path points: {jumps} jumps, {splits} reported splits, {fast} big but \
         continuous steps"
    );
}

#[test]
fn when_nothing_is_feasible_the_error_names_the_binding_joint() {
    let base = Arm::melarm(Side::Right);
    let mut rng = Rng::new(12);
    let postures: Vec<Joints> = [
        Joints::from([0.3, -0.2, 0.4, 0.8, -0.3, 0.2, 0.1]),
        Joints::from([0.1, -0.5, -0.3, 1.2, 0.9, -0.4, 0.3]),
    ]
    .into_iter()
    .chain((0..60).map(|_| rng.joints_any()))
    .collect();
    let mut tested = [0usize; 7];
    for side in [Side::Right, Side::Left] {
        let arm0 = base.with_side(side);
        // Joint by joint, a range that no swivel reaches: inside a gap of
        // the values the joint takes around the circle (found by sampling
        // both branches), on the first posture that leaves such a gap.
        for (j, count) in tested.iter_mut().enumerate() {
            for q in &postures {
                let p = fk(&arm0, q).unwrap();
                if feasible_swivels(&arm0, Target::Hand, &p.hand, Some(&p.hand_rotation), 0.0)
                    .is_err()
                {
                    continue;
                }
                let mut vals = Vec::new();
                for i in 0..3600 {
                    let phi = -PI + i as f64 * (2.0 * PI / 3600.0);
                    let all = ik_all(&arm0, Target::Hand, &p.hand, &p.hand_rotation, phi).unwrap();
                    vals.push(all.as_slice()[0].q[j]);
                    vals.push(all.as_slice()[4].q[j]);
                }
                vals.sort_by(f64::total_cmp);
                // The middle of a gap of at least 0.3 rad, away from +/-pi.
                let mid = vals
                    .windows(2)
                    .map(|w| (w[0], w[1]))
                    .chain(std::iter::once((vals[vals.len() - 1], vals[0] + 2.0 * PI)))
                    .filter(|g| g.1 - g.0 >= 0.3)
                    .map(|g| {
                        let m = 0.5 * (g.0 + g.1);
                        if m > PI { m - 2.0 * PI } else { m }
                    })
                    .find(|m| m - 0.1 > -PI && m + 0.1 < PI);
                let Some(mid) = mid else { continue };
                let mut lim = JointLimits {
                    lower: [-PI; 7],
                    upper: [PI; 7],
                };
                lim.lower[j] = mid - 0.1;
                lim.upper[j] = mid + 0.1;
                let arm = Arm::new(melarm_core::ArmParams {
                    limits: Some(lim),
                    ..*arm0.params()
                })
                .unwrap();
                let r = ik(
                    &arm,
                    Target::Hand,
                    &p.hand,
                    &p.hand_rotation,
                    Swivel::LOWEST_FEASIBLE,
                );
                match r {
                    Err(Error::JointLimit { joint, .. }) => {
                        assert_eq!(joint as usize, j + 1, "{side:?}");
                        *count += 1;
                    }
                    r => panic!("{side:?} joint {}: {r:?}", j + 1),
                }
                break;
            }
        }
    }
    eprintln!("binding joint named, per joint: {tested:?}");
    assert!(
        tested.iter().all(|&n| n == 2),
        "every joint on both arms: {tested:?}"
    );
}

#[test]
fn edge_cases_behave() {
    for side in [Side::Right, Side::Left] {
        let arm = Arm::melarm(side);
        let lim = *arm.limits().unwrap();
        // Postures exactly on a limit.
        for j in 0..7 {
            for l in [lim.lower[j], lim.upper[j]] {
                let mut q = Joints::from([0.1, -0.2, 0.3, 0.5, 0.2, 0.1, 0.05]);
                q[j] = l;
                let p = fk(&arm, &q).unwrap();
                let sol = ik(
                    &arm,
                    Target::Hand,
                    &p.hand,
                    &p.hand_rotation,
                    Swivel::LOWEST_FEASIBLE,
                )
                .unwrap_or_else(|e| panic!("{side:?} joint {} on {l}: {e}", j + 1));
                assert!(melarm_core::within_limits(&arm, &sol.q));
            }
        }
        // Wrist on the shoulder vertical, straight elbow, wrist gimbal.
        let k = Mat3::identity();
        for (what, w) in [
            ("vertical", Vec3::new(0.0, 0.0, -0.9)),
            ("straight", Vec3::new(0.0, 0.0, -1.18)),
        ] {
            let r = feasible_swivels(&arm, Target::Wrist, &w, Some(&k), 0.0);
            let r = r.unwrap_or_else(|e| panic!("{side:?} {what}: {e}"));
            let ok = ik(&arm, Target::Wrist, &w, &k, Swivel::LOWEST_FEASIBLE);
            assert_eq!(ok.is_ok(), !r.union.is_empty(), "{side:?} {what}");
        }
        let q = Joints::from([0.2, -0.1, 0.3, 0.6, 0.4, 90.0 * DEG, 0.0]);
        let p = fk(&arm, &q).unwrap();
        let sol = ik(
            &arm,
            Target::Hand,
            &p.hand,
            &p.hand_rotation,
            Swivel::LOWEST_FEASIBLE,
        )
        .unwrap();
        assert!((fk(&arm, &sol.q).unwrap().hand - p.hand).norm() < 1e-9);
        // Rotations just inside and just outside the tolerance.
        let h = p.hand;
        let mut inside = p.hand_rotation;
        inside[(0, 0)] += 0.4 * melarm_core::ROTATION_TOLERANCE;
        assert!(feasible_swivels(&arm, Target::Hand, &h, Some(&inside), 0.0).is_ok());
        let mut outside = p.hand_rotation;
        outside[(0, 0)] += 3.0 * melarm_core::ROTATION_TOLERANCE;
        assert!(matches!(
            feasible_swivels(&arm, Target::Hand, &h, Some(&outside), 0.0),
            Err(Error::NotARotation { .. })
        ));
        assert!(matches!(
            feasible_swivels(
                &arm,
                Target::Hand,
                &Vec3::new(f64::NAN, 0.0, 0.0),
                Some(&k),
                0.0
            ),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            ik_all(&arm, Target::Hand, &h, &p.hand_rotation, f64::INFINITY),
            Err(Error::NonFinite { .. })
        ));
    }
}

/// An arm with joints 3 and 7 locked (zero-width ranges: t3 = 0, t7 = 0.1).
fn locked_arm() -> Arm {
    let mut lim = JointLimits::MELARM;
    lim.lower[2] = 0.0;
    lim.upper[2] = 0.0;
    lim.lower[6] = 0.1;
    lim.upper[6] = 0.1;
    Arm::new(melarm_core::ArmParams {
        limits: Some(lim),
        ..melarm_core::ArmParams::melarm(Side::Right)
    })
    .unwrap()
}

/// The solver's two branches at `phi` before the limit check: `t4 >= 0`
/// (what it returns without limits) and its flip.
fn both_branches(arm: &Arm, p: &Vec3, k: &Mat3, phi: f64) -> [Joints; 2] {
    let wrap = |a: f64| if a > PI { a - 2.0 * PI } else { a };
    let a = ik(
        &arm.without_limits(),
        Target::Hand,
        p,
        k,
        Swivel::Angle(phi),
    )
    .unwrap()
    .q;
    let mut b = a;
    b[2] = wrap(a[2] + PI);
    b[3] = -a[3];
    b[4] = wrap(a[4] + PI);
    [a, b]
}

/// Regressions (adversarial harness) for locked joints: the limit test of
/// a tangent joint also accepted the opposite direction (t = L + pi) when
/// the range had zero width, and the map counted up to sqrt(2) (tangent
/// joints) or 1/cos(L) (sine joints) times `LIMIT_SNAP` as inside where the
/// solver counts `LIMIT_SNAP`, so the sets held arcs on which the joint is
/// at L + pi or just beyond the snap; and the binding limit named a locked
/// joint whose value at swivel 0 is on its (zero-width) range.
#[test]
fn locked_joints_give_sets_that_solve_and_a_true_binding_limit() {
    let arm = locked_arm();
    let lim = *arm.limits().unwrap();
    let mut rng = Rng::new(91);
    let mut arcs = 0;
    for _ in 0..3000 {
        let mut q = rng.joints_in(&JointLimits::MELARM);
        q[2] = 0.0;
        q[6] = 0.1;
        let p = fk(&arm, &q).unwrap();
        let (h, k) = (p.hand, p.hand_rotation);
        let fs = feasible_swivels(&arm, Target::Hand, &h, Some(&k), 0.0).unwrap();
        for (b, set) in fs.branches.iter().enumerate() {
            for a in set.arcs() {
                arcs += 1;
                let v = both_branches(&arm, &h, &k, 0.5 * (a.start + a.end))[b];
                assert!(
                    (0..7).all(|j| lim.lower[j] - 1e-9 <= v[j] && v[j] <= lim.upper[j] + 1e-9),
                    "branch {b} arc {a:?}: {v:?}"
                );
            }
        }
    }
    assert!(arcs > 1000, "{arcs} arcs");
    // Wrists on the shoulder vertical and axes (t3 = 0 there by convention)
    // and anywhere: a JointLimit names a value outside its range.
    for i in 0..4000 {
        let dir = match i % 4 {
            0 => Vec3::new(0.0, 0.0, -1.0),
            1 => Vec3::new(-1.0, 0.0, 0.0),
            2 => Vec3::new(0.0, 1.0, 0.0),
            _ => Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ),
        };
        let w = dir / dir.norm() * rng.range(0.08, 1.18);
        let k = rng.rotation();
        for sw in [Swivel::LOWEST_FEASIBLE, Swivel::nearest(Joints::zeros())] {
            for r in [
                melarm_core::ik_wrist(&arm, &w, sw).map(|_| ()),
                ik(&arm, Target::Wrist, &w, &k, sw).map(|_| ()),
            ] {
                if let Err(
                    e @ Error::JointLimit {
                        value, min, max, ..
                    },
                ) = r
                {
                    assert!(!(min <= value && value <= max), "{e:?} for {w:?}");
                }
            }
        }
    }
}

/// Regression (adversarial harness): with a straight (or folded) elbow the
/// solver takes t3 = 0 at every swivel, but the swivel map turned t3 and t5
/// with the swivel, so the set held arcs on which ik gives the same,
/// infeasible, posture (and the searches on them failed with a `JointLimit`
/// naming joint 0).
#[test]
fn a_straight_elbow_is_feasible_everywhere_or_nowhere() {
    let arm = Arm::melarm(Side::Right);
    let full = melarm_core::SwivelSet::full();
    let down = Vec3::new(0.0, 0.0, -arm.wrist_reach().1);
    let fs = feasible_swivels(&arm, Target::Wrist, &down, None, 0.0).unwrap();
    assert_eq!(fs.branches[0], full);
    assert!(fs.branches[1].is_empty(), "{:?}", fs.branches[1].arcs());
    // Stretched towards the side with the hand turned: the postures are
    // the same at every swivel, so are the sets.
    let side = Vec3::new(-arm.wrist_reach().1, 0.0, 0.0);
    let k = melarm_core::rot_y(-FRAC_PI_2) * melarm_core::rot_z(0.4);
    let fs = feasible_swivels(&arm, Target::Wrist, &side, Some(&k), 0.0).unwrap();
    for set in fs.branches.iter().chain([&fs.union]) {
        assert!(set.is_empty() || *set == full, "{:?}", set.arcs());
    }
    for phi in [0.0, 1.0, -2.0, 3.0] {
        let r = ik(&arm, Target::Wrist, &side, &k, Swivel::Angle(phi));
        assert_eq!(r.is_ok(), !fs.union.is_empty(), "{r:?}");
    }
}

/// Regressions (adversarial harness): inputs on which the feasible swivel
/// set and the solver disagreed.
#[test]
fn feasible_sets_and_the_solver_agree_at_the_edges() {
    let col = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        Mat3::from_columns(&[Vec3::from(a), Vec3::from(b), Vec3::from(c)])
    };
    let params = melarm_core::ArmParams::melarm(Side::Right);
    let equal = Arm::new(melarm_core::ArmParams {
        lengths: [0.5, 0.5, 0.2],
        ..params
    })
    .unwrap();
    // A sine limit at +/-90 degrees (t6 of an arm without limits, or
    // Table 1's upper t6) bounded the sine at 1, which a hand rotation
    // within the rotation tolerance exceeds: the whole set was empty, and
    // nearest failed with a JointLimit naming joint 0.
    let free = Arm::melarm(Side::Right).without_limits();
    let p = Vec3::new(
        -1.1800000000000002,
        0.24545320444809535,
        -0.17248978064268475,
    );
    let k = col(
        [
            -1.0000000000200713,
            -1.519423814686234e-11,
            2.4472974407224497e-11,
        ],
        [
            -3.7035095962840806e-11,
            -0.574965935439647,
            -0.8181773481332505,
        ],
        [
            6.155698871616473e-11,
            -0.8181773481731657,
            0.5749659354830118,
        ],
    );
    for kk in [k, k.transpose()] {
        let sol = ik(
            &free,
            Target::Hand,
            &p,
            &kk,
            Swivel::nearest(Joints::zeros()),
        );
        assert!(sol.is_ok(), "{sol:?}");
    }
    // A sliver (an arc of 3e-15 rad the solver cannot land on) nearest to
    // 0 hid the wide arc: lowest feasible, and nearest, gave up.
    let p = Vec3::new(
        -0.36561628059651585,
        -0.5813455980699602,
        -0.6941464794926397,
    );
    let k = col(
        [
            -0.49141522326861226,
            -0.6772821818980101,
            -0.5475398838653953,
        ],
        [-0.29242607637068274, -0.463876029140265, 0.8362451909861772],
        [
            -0.8203645946762377,
            0.5710585571309925,
            0.029900771380710404,
        ],
    );
    let sol = ik(&equal, Target::Wrist, &p, &k, Swivel::LOWEST_FEASIBLE).unwrap();
    assert!(melarm_core::within_limits(&equal, &sol.q));
    let p = Vec3::new(0.2709624201342571, 0.5443308977946455, -0.6820269617274076);
    let k = col(
        [
            0.44488642151194985,
            0.22672348053218097,
            -0.8664136052311653,
        ],
        [
            0.36685353553696826,
            -0.9286724894913504,
            -0.05464330449345137,
        ],
        [
            -0.8170033998817374,
            -0.2935368301207047,
            -0.49632809102887826,
        ],
    );
    let seed = Joints::from([
        1.0471975511960976,
        -0.0971913607032614,
        0.5398549898163909,
        -0.8369174214777423,
        2.6179938779934946,
        FRAC_PI_2,
        -0.6387203136867698,
    ]);
    let sol = ik(&equal, Target::Wrist, &p, &k, Swivel::nearest(seed)).unwrap();
    assert!(melarm_core::within_limits(&equal, &sol.q));
    // A hand rotation 1.4e-8 off orthonormal moves the solver's t6 bound
    // 2e-5 rad from the map's: the search from the arc's end now reaches
    // that far in.
    let left = Arm::melarm(Side::Left);
    let p = Vec3::new(0.3, -0.22173913895967431, -1.1333207270254446);
    let k = col(
        [
            -7.851097497236954e-9,
            0.4031620506691315,
            0.9151285993343256,
        ],
        [
            9.488031120950386e-9,
            0.9151285719244151,
            -0.40316204876468387,
        ],
        [
            -1.000000014428413,
            1.9349956585897733e-8,
            -1.7061675874642413e-8,
        ],
    );
    let margin = 0.0006478827273195931;
    let sol = ik(
        &left,
        Target::Hand,
        &p,
        &k,
        Swivel::LowestFeasible { margin },
    )
    .unwrap();
    assert!(melarm_core::within_limits(&left, &sol.q));
    // A first limit root at exactly -pi left a zero-length arc [-pi, -pi],
    // a point at which (limits past +/-pi) the solver's t3 = pi is outside.
    let wide = Arm::new(melarm_core::ArmParams {
        side: Side::Left,
        limits: Some(JointLimits {
            lower: [-PI, -2.0, -3.5, -PI, -3.0, -1.0, -PI],
            upper: [PI, 2.5, 0.5, PI, 3.0, 2.0, 3.5],
        }),
        ..melarm_core::ArmParams::melarm(Side::Left)
    })
    .unwrap();
    let p = Vec3::new(
        -1.1799999999999998e-300,
        1.1799999999999998e-300,
        -1.1799999999999997,
    );
    let k = col(
        [0.3821393228527877, -0.6708666031463937, -0.6355372048215839],
        [0.7893251373448886, -0.1206800922074861, 0.6019984575563838],
        [
            -0.48055734879937634,
            -0.7316927744126026,
            0.48341526495064535,
        ],
    );
    let fs = feasible_swivels(&wide, Target::Wrist, &p, Some(&k), 0.0).unwrap();
    for set in fs.branches.iter().chain([&fs.union]) {
        assert!(set.arcs().iter().all(|a| a.end > -PI), "{:?}", set.arcs());
    }
}

/// Weighted distance `sum w_i wrap(a_i - b_i)^2`.
fn distance(a: &Joints, b: &Joints, w: &Joints) -> f64 {
    (0..7)
        .map(|i| {
            let d = (a[i] - b[i] + PI).rem_euclid(2.0 * PI) - PI;
            w[i] * d * d
        })
        .sum()
}

/// The least distance to `seed` over the solutions within the limits of
/// both elbow branches at `n` swivels, and at every feasible arc's ends.
fn dense_nearest(arm: &Arm, h: &Vec3, k: &Mat3, seed: &Joints, w: &Joints, n: usize) -> f64 {
    let sets = feasible_swivels(arm, Target::Hand, h, Some(k), 0.0).unwrap();
    let mut phis: Vec<f64> = (0..n)
        .map(|i| -PI + 2.0 * PI * (i as f64 + 0.5) / n as f64)
        .collect();
    for a in sets.union.arcs() {
        phis.extend([a.start, a.end]);
    }
    let mut best = f64::INFINITY;
    for phi in phis {
        let all = ik_all(arm, Target::Hand, h, k, phi).unwrap();
        // MELARM's own two elbow branches: (elbow, shoulder, wrist) = (e, 0, 0).
        for c in [all.as_slice()[0], all.as_slice()[4]] {
            if c.within_limits {
                best = best.min(distance(&c.q, seed, w));
            }
        }
    }
    best
}

#[test]
fn nearest_is_never_beaten_by_a_dense_search_and_round_trips() {
    let mut rng = Rng::new(0x00c0_ffee);
    let lim = JointLimits::MELARM;
    for i in 0..300 {
        let side = if i % 2 == 0 { Side::Right } else { Side::Left };
        let arm = Arm::melarm(side);
        let q = rng.joints_in(&lim);
        let p = fk(&arm, &q).unwrap();
        let spread = [0.0, 0.01, 0.3, 3.0][i % 4];
        let seed = q.map(|v| v + rng.range(-spread, spread));
        let w = Joints::from_fn(|_, _| rng.range(0.0, 2.0));
        let sol = ik(
            &arm,
            Target::Hand,
            &p.hand,
            &p.hand_rotation,
            Swivel::Nearest { seed, weights: w },
        )
        .unwrap();
        assert!(melarm_core::within_limits(&arm, &sol.q), "{i}: {:?}", sol.q);
        let back = fk(&arm, &sol.q).unwrap();
        assert!(
            (back.hand - p.hand).norm() < 1e-9
                && rot_err(&back.hand_rotation, &p.hand_rotation) < 1e-9
        );
        let got = distance(&sol.q, &seed, &w);
        let best = dense_nearest(&arm, &p.hand, &p.hand_rotation, &seed, &w, 2000);
        assert!(got <= best + 1e-9, "{i}: {got} > {best}");
        if spread == 0.0 {
            assert!((sol.q - q).amax() < 1e-9, "{i}: {:?} vs {q:?}", sol.q);
        }
    }
}

#[test]
fn nearest_finds_the_narrow_dip_that_sampling_every_tenth_of_a_radian_missed() {
    // An elbow almost straight (t4 = -0.006), where t3 and t5 turn fast
    // with the swivel: the former sampler (every 0.1 rad, then golden
    // section about the best sample) returned a distance of 7.27e-4; the
    // least is 3.60e-4.
    let arm = Arm::melarm(Side::Right);
    let q = Joints::from([
        0.8502392712578276,
        -0.6528385693357444,
        0.2124362026143225,
        -0.00604412368206475,
        -2.279386777059324,
        -0.2526544305113072,
        -0.5675752482277684,
    ]);
    let seed = Joints::from([
        0.84392416096901,
        -0.654669854013582,
        0.20777984224403775,
        -0.014154053561881633,
        -2.288301455586865,
        -0.2448386629783163,
        -0.5629765546480487,
    ]);
    let w = Joints::from([
        1.4742266734036416,
        0.9495261990058408,
        0.7798087224323796,
        1.0386890836737226,
        2.9535440940169333,
        1.6144472469540025,
        0.8225774934361846,
    ]);
    let p = fk(&arm, &q).unwrap();
    let sol = ik(
        &arm,
        Target::Hand,
        &p.hand,
        &p.hand_rotation,
        Swivel::Nearest { seed, weights: w },
    )
    .unwrap();
    let got = distance(&sol.q, &seed, &w);
    assert!(got < 3.61e-4, "{got}");
    let best = dense_nearest(&arm, &p.hand, &p.hand_rotation, &seed, &w, 20_000);
    assert!(got <= best + 1e-9, "{got} > {best}");
}

#[test]
fn nearest_seeded_at_an_arc_end_returns_that_posture() {
    let mut rng = Rng::new(0x0a4c_e4d5);
    let lim = JointLimits::MELARM;
    let arm = Arm::melarm(Side::Right);
    let mut ends = 0;
    for _ in 0..200 {
        let q = rng.joints_in(&lim);
        let p = fk(&arm, &q).unwrap();
        let sets =
            feasible_swivels(&arm, Target::Hand, &p.hand, Some(&p.hand_rotation), 0.0).unwrap();
        for (b, set) in sets.branches.iter().enumerate() {
            for a in set.arcs().iter().filter(|a| a.start_bound.joint != 0) {
                // The posture at the arc's start, on its branch: a joint on
                // its limit.
                let all = ik_all(&arm, Target::Hand, &p.hand, &p.hand_rotation, a.start).unwrap();
                let c = all.as_slice()[4 * b];
                if !c.within_limits {
                    continue;
                }
                let sol = ik(
                    &arm,
                    Target::Hand,
                    &p.hand,
                    &p.hand_rotation,
                    Swivel::nearest(c.q),
                )
                .unwrap();
                assert!(melarm_core::within_limits(&arm, &sol.q));
                assert!(
                    distance(&sol.q, &c.q, &Joints::repeat(1.0)) < 1e-18,
                    "{:?} vs {:?}",
                    sol.q,
                    c.q
                );
                ends += 1;
            }
        }
    }
    assert!(ends > 50, "{ends}");
}
