//! Arms built from a chain of joints: the S-R-S form against the chain's own
//! product of transforms (an independent computation with nalgebra's
//! rotations), finite differences, and IK round trips.

use melarm_core::{
    Arm, ArmParams, ChainSpec, Error, Frame, Joints, Mat3, Side, Swivel, Target, Vec3,
    external_torques, fk, gravity_torques, ik, ik_all, ik_wrist, jacobian, joint_axes,
    potential_energy, within_limits,
};
use nalgebra::{Isometry3, Rotation3, Translation3, Unit, UnitQuaternion};
use proptest::prelude::*;

#[path = "common/iiwa.rs"]
mod iiwa_model;
use iiwa_model::{iiwa, iiwa_with};

/// Table 1's right arm as a chain.
fn melarm_chain() -> ChainSpec {
    ChainSpec::melarm(&ArmParams::melarm(Side::Right))
}

/// The chain's own frames at `q`: each joint's frame, then the tool's
/// (nalgebra isometries, independent of melarm's rotations).
fn chain_fk(spec: &ChainSpec, q: &[f64; 7]) -> ([Isometry3<f64>; 7], Isometry3<f64>) {
    let iso = |f: &Frame| {
        let r = Rotation3::from_matrix_unchecked(f.rotation);
        Isometry3::from_parts(
            Translation3::from(f.translation),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    };
    let mut t = Isometry3::identity();
    let mut frames = [Isometry3::identity(); 7];
    for i in 0..7 {
        let j = &spec.joints[i];
        let turn = UnitQuaternion::from_axis_angle(&Unit::new_normalize(j.axis), q[i]);
        t = t * iso(&j.origin) * Isometry3::from_parts(Translation3::identity(), turn);
        frames[i] = t;
    }
    (frames, t * iso(&spec.tip))
}

fn in_limits(spec: &ChainSpec) -> impl Strategy<Value = [f64; 7]> {
    let r: [std::ops::RangeInclusive<f64>; 7] =
        core::array::from_fn(|i| spec.joints[i].lower..=spec.joints[i].upper);
    r
}

#[test]
fn table_1_as_a_chain_is_exactly_the_melarm_arm() {
    let arm = Arm::from_chain(&melarm_chain()).unwrap();
    assert_eq!(arm, Arm::melarm(Side::Right));
    assert!(!arm.is_chain());
}

#[test]
fn the_iiwa_is_an_srs_arm_within_rounding() {
    let arm = Arm::from_chain(&iiwa()).unwrap();
    assert!(arm.is_chain());
    assert!(arm.chain_residual() < 1e-10, "{}", arm.chain_residual());
    // S at joint 2's origin, E at joint 4's, W at joint 6's.
    let [l1, l2, l3] = arm.lengths();
    assert!(
        (l1 - 0.42).abs() < 1e-12 && (l2 - 0.4).abs() < 1e-12,
        "{l1} {l2}"
    );
    assert!((l3 - 0.126).abs() < 1e-12, "{l3}");
}

#[test]
fn a_chain_off_the_srs_form_names_its_joints() {
    let mut spec = iiwa();
    spec.joints[3].origin.translation.x += 1e-3;
    match Arm::from_chain(&spec) {
        Err(Error::NotSrs { joints, value, .. }) => {
            assert_eq!(joints, [3, 4], "{value}");
            assert!((value - 1e-3).abs() < 1e-9, "{value}");
        }
        other => panic!("{other:?}"),
    }
    let mut spec = iiwa();
    spec.joints[5].origin = Frame::from_xyz_rpy([0.0, 0.0, 0.2155], [1.4, 0.0, 0.0]);
    assert!(matches!(
        Arm::from_chain(&spec),
        Err(Error::NotSrs { joints: [5, 6], .. })
    ));
    let mut spec = iiwa();
    spec.joints[2].rate = 0.0;
    assert!(matches!(
        Arm::from_chain(&spec),
        Err(Error::InvalidParameter {
            name: "joints[2].rate",
            ..
        })
    ));
}

/// `n` postures drawn uniformly within the chain's limits (xorshift).
fn postures(spec: &ChainSpec, n: usize, seed: u64) -> Vec<Joints> {
    let mut rng = seed;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            Joints::from_fn(|i, _| {
                let j = &spec.joints[i];
                j.lower + (j.upper - j.lower) * next()
            })
        })
        .collect()
}

/// Whether some solution at `phi` is within the limits, by solving there.
fn solvable_at(arm: &Arm, hand: &Vec3, rot: &Mat3, phi: f64) -> bool {
    ik_all(arm, Target::Hand, hand, rot, phi)
        .is_ok_and(|s| s.as_slice().iter().any(|c| c.within_limits))
}

#[test]
fn the_feasible_set_is_what_solving_at_every_swivel_finds() {
    let arm = Arm::from_chain(&iiwa()).unwrap();
    let spec = iiwa();
    let (mut checked, mut arcs) = (0, 0);
    for q in postures(&spec, 200, 0x2545_f491_4f6c_dd1d) {
        let p = fk(&arm, &q).unwrap();
        let sets =
            melarm_core::feasible_swivels(&arm, Target::Hand, &p.hand, Some(&p.hand_rotation), 0.0)
                .unwrap();
        // The source posture's own swivel is feasible.
        let phi = swivel_of(&arm, &q);
        assert!(
            sets.union.contains(phi),
            "source swivel {phi} not in {:?}",
            sets.union
        );
        arcs += sets.union.len();
        // Brute force: 720 swivels, each solved; away from the arcs' ends
        // the set and the solver agree.
        for k in 0..720 {
            let phi = -core::f64::consts::PI + (k as f64 + 0.5) * core::f64::consts::PI / 360.0;
            let near_end = sets
                .union
                .arcs()
                .iter()
                .any(|a| (a.start - phi).abs() < 1e-6 || (a.end - phi).abs() < 1e-6);
            if near_end {
                continue;
            }
            let brute = solvable_at(&arm, &p.hand, &p.hand_rotation, phi);
            assert_eq!(sets.union.contains(phi), brute, "q {q:?} phi {phi}");
            checked += 1;
        }
    }
    assert!(checked > 100_000 && arcs >= 200, "{checked} {arcs}");
}

/// Postures for the lowest-feasible sweep: `MELARM_CHAIN_POSTURES`,
/// default 20,000 (a million takes seconds in release mode).
fn sweep_count() -> usize {
    std::env::var("MELARM_CHAIN_POSTURES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000)
}

/// The lowest feasible elbow for the pose of `q`, which must be found
/// within the limits, and its FK's distance from that pose (position and
/// rotation entries).
fn lowest_feasible_of(arm: &Arm, q: &Joints) -> (Joints, f64) {
    let p = fk(arm, q).unwrap();
    let low = ik(
        arm,
        Target::Hand,
        &p.hand,
        &p.hand_rotation,
        Swivel::LOWEST_FEASIBLE,
    )
    .unwrap_or_else(|e| panic!("{q:?}: {e}"));
    assert!(within_limits(arm, &low.q), "{:?}", low.q);
    let back = fk(arm, &low.q).unwrap();
    let e = (back.hand - p.hand)
        .norm()
        .max((back.hand_rotation - p.hand_rotation).amax());
    (low.q, e)
}

#[test]
fn the_lowest_feasible_elbow_solves_every_in_limit_posture() {
    let spec = iiwa();
    let arm = Arm::from_chain(&spec).unwrap();
    let n = sweep_count();
    let (mut worst_fk, mut higher) = (0.0f64, 0usize);
    for q in postures(&spec, n, 0x5851_f42d_4c95_7f2d) {
        let (low, e) = lowest_feasible_of(&arm, &q);
        worst_fk = worst_fk.max(e);
        // Never more potential energy than the source posture (which is
        // one of the feasible postures the minimum is taken over).
        let (el, es) = (
            potential_energy(&arm, &low).unwrap(),
            potential_energy(&arm, &q).unwrap(),
        );
        higher += usize::from(el > es + 1e-9);
    }
    println!(
        "{n} postures: FK round trip within {worst_fk:.1e}; {higher} with more potential energy than the source"
    );
    assert!(worst_fk < 1e-9, "{worst_fk:e}");
    assert_eq!(higher, 0);
}

#[test]
fn the_lowest_feasible_elbow_and_the_nearest_posture_solve_every_posture() {
    let arm = Arm::from_chain(&iiwa()).unwrap();
    let spec = iiwa();
    for q in postures(&spec, 100, 0x9e37_79b9_7f4a_7c15) {
        let p = fk(&arm, &q).unwrap();
        let low = ik(
            &arm,
            Target::Hand,
            &p.hand,
            &p.hand_rotation,
            Swivel::LOWEST_FEASIBLE,
        )
        .unwrap_or_else(|e| panic!("{q:?}: {e}"));
        assert!(within_limits(&arm, &low.q));
        let back = fk(&arm, &low.q).unwrap();
        assert!(
            (back.hand - p.hand).norm() < 1e-9
                && (back.hand_rotation - p.hand_rotation).amax() < 1e-9
        );
        // No feasible posture found by solving at 720 swivels has less
        // potential energy.
        let el = potential_energy(&arm, &low.q).unwrap();
        for k in 0..720 {
            let phi = -core::f64::consts::PI + (k as f64 + 0.5) * core::f64::consts::PI / 360.0;
            let all = ik_all(&arm, Target::Hand, &p.hand, &p.hand_rotation, phi).unwrap();
            for c in all.as_slice().iter().filter(|c| c.within_limits) {
                let e = potential_energy(&arm, &c.q).unwrap();
                assert!(el <= e + 1e-9, "{el} > {e} at {phi} for {q:?}");
            }
        }
        let near = ik(
            &arm,
            Target::Hand,
            &p.hand,
            &p.hand_rotation,
            Swivel::nearest(q),
        )
        .unwrap();
        assert!((near.q - q).amax() < 1e-6, "{:?} vs {q:?}", near.q);
    }
}

/// The potential energy of solution `i` of `ik_all` at `phi` (the branches
/// in their fixed order), or infinity where it breaks a limit or the
/// solver gives fewer than eight.
fn branch_energy(arm: &Arm, hand: &Vec3, rot: &Mat3, i: usize, phi: f64) -> f64 {
    match ik_all(arm, Target::Hand, hand, rot, phi) {
        Ok(all) if all.len() == 8 && all.as_slice()[i].within_limits => {
            potential_energy(arm, &all.as_slice()[i].q).unwrap()
        }
        _ => f64::INFINITY,
    }
}

#[test]
fn the_lowest_feasible_elbow_is_below_a_refined_dense_search() {
    // A search that could only ever be above the true minimum: 1,440
    // swivels on every branch, then golden-section refinement around each
    // branch's best sample, to a few micro-radians. The certified minimum
    // must be at or below each refined value (to 1e-9 J), which a search
    // that dropped the winning interval, or stopped short of the bottom of
    // a wide valley, would not be.
    let spec = iiwa();
    let arm = Arm::from_chain(&spec).unwrap();
    let n = 1440;
    let (mut compared, mut worst) = (0usize, f64::NEG_INFINITY);
    for q in postures(&spec, 60, 0xd1b5_4a32_d192_ed03) {
        let p = fk(&arm, &q).unwrap();
        let (hand, rot) = (p.hand, p.hand_rotation);
        let low = ik(&arm, Target::Hand, &hand, &rot, Swivel::LOWEST_FEASIBLE).unwrap();
        let el = potential_energy(&arm, &low.q).unwrap();
        let h = 2.0 * core::f64::consts::PI / n as f64;
        let mut best = [(f64::INFINITY, 0.0); 8];
        for k in 0..n {
            let phi = -core::f64::consts::PI + (k as f64 + 0.5) * h;
            if let Ok(all) = ik_all(&arm, Target::Hand, &hand, &rot, phi) {
                if all.len() != 8 {
                    continue;
                }
                for (i, c) in all.as_slice().iter().enumerate() {
                    if c.within_limits {
                        let e = potential_energy(&arm, &c.q).unwrap();
                        if e < best[i].0 {
                            best[i] = (e, phi);
                        }
                    }
                }
            }
        }
        for (i, &(e0, phi0)) in best.iter().enumerate() {
            if e0.is_infinite() {
                continue;
            }
            let f = |phi: f64| branch_energy(&arm, &hand, &rot, i, phi);
            let (mut a, mut b) = (phi0 - h, phi0 + h);
            let g = 0.5 * (5f64.sqrt() - 1.0);
            let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
            let (mut fc, mut fd) = (f(c), f(d));
            for _ in 0..30 {
                if fc < fd {
                    (b, d, fd) = (d, c, fc);
                    c = b - g * (b - a);
                    fc = f(c);
                } else {
                    (a, c, fc) = (c, d, fd);
                    d = a + g * (b - a);
                    fd = f(d);
                }
            }
            let refined = e0.min(fc).min(fd);
            worst = worst.max(el - refined);
            compared += 1;
            assert!(
                el <= refined + 1e-9,
                "branch {i}: {el} above {refined} near {phi0} for {q:?}"
            );
        }
    }
    println!(
        "{compared} branch minima compared; the certified one exceeds a refined search by at most {worst:e} J"
    );
    assert!(compared > 60);
}

/// The swivel of a posture: its elbow about the shoulder-wrist line, from
/// the lowest direction (base frame `-z`).
fn swivel_of(arm: &Arm, q: &Joints) -> f64 {
    let pose = fk(arm, q).unwrap();
    let s = joint_axes(arm, q).unwrap().points[0];
    let u = (pose.wrist - s).normalize();
    let down = -Vec3::z();
    let low = (down - u * u.dot(&down)).normalize();
    let bin = u.cross(&low);
    let e = pose.elbow - s;
    e.dot(&bin).atan2(e.dot(&low))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn fk_and_axes_are_the_chains(q in in_limits(&iiwa())) {
        // The file's right angles (11 digits) put its axes 5e-12 rad off
        // the exact S-R-S arm melarm solves it as; with exact right angles
        // the two agree to rounding.
        for (spec, tol) in [(iiwa(), 1e-10), (iiwa_with(core::f64::consts::FRAC_PI_2, core::f64::consts::PI), 1e-14)] {
            let arm = Arm::from_chain(&spec).unwrap();
            let pose = fk(&arm, &Joints::from(q)).unwrap();
            let (frames, tip) = chain_fk(&spec, &q);
            let d = (pose.hand - tip.translation.vector).norm();
            prop_assert!(d < tol, "{}", d);
            prop_assert!((pose.hand_rotation - tip.rotation.to_rotation_matrix().into_inner()).amax() < tol);
            prop_assert!((pose.elbow - frames[3].translation.vector).norm() < tol);
            prop_assert!((pose.wrist - frames[5].translation.vector).norm() < tol);
            let ax = joint_axes(&arm, &Joints::from(q)).unwrap();
            for (i, f) in frames.iter().enumerate() {
                let a = f.rotation * Vec3::z();
                prop_assert!((ax.axes[i] - a).norm() < tol, "joint {}", i + 1);
            }
        }
    }

    #[test]
    fn statics_are_the_bodies_weights(q in in_limits(&iiwa())) {
        let spec = iiwa();
        let arm = Arm::from_chain(&spec).unwrap();
        let q = Joints::from(q);
        // Gravity torques are minus the gradient of the potential energy,
        // sum m g z of the chain's own centres of gravity.
        let energy = |q: &Joints| -> f64 {
            let (frames, _) = chain_fk(&spec, &(*q).into());
            (0..7).map(|i| spec.joints[i].mass * spec.gravity * (frames[i] * nalgebra::Point3::from(spec.joints[i].com)).z).sum()
        };
        let g = gravity_torques(&arm, &q).unwrap();
        let h = 1e-6;
        for i in 0..7 {
            let mut a = q;
            let mut b = q;
            a[i] += h;
            b[i] -= h;
            let d = -(energy(&a) - energy(&b)) / (2.0 * h);
            prop_assert!((g[i] - d).abs() < 1e-7, "joint {}: {} vs {}", i + 1, g[i], d);
            let du = -(potential_energy(&arm, &a).unwrap() - potential_energy(&arm, &b).unwrap()) / (2.0 * h);
            prop_assert!((g[i] - du).abs() < 1e-7);
        }
        // The Jacobian is the tool point's derivative; external torques J^T F.
        let j = jacobian(&arm, &q).unwrap();
        for i in 0..7 {
            let mut a = q;
            let mut b = q;
            a[i] += h;
            b[i] -= h;
            let d = (fk(&arm, &a).unwrap().hand - fk(&arm, &b).unwrap().hand) / (2.0 * h);
            prop_assert!((j.column(i) - d).norm() < 1e-8);
        }
        let f = Vec3::new(3.0, -1.0, 2.0);
        prop_assert!((external_torques(&arm, &q, &f).unwrap() - j.transpose() * f).norm() < 1e-12);
    }

    #[test]
    fn every_posture_is_among_the_solutions_at_its_swivel(q in in_limits(&iiwa())) {
        let arm = Arm::from_chain(&iiwa()).unwrap();
        let q = Joints::from(q);
        let pose = fk(&arm, &q).unwrap();
        let phi = swivel_of(&arm, &q);
        let all = ik_all(&arm, Target::Hand, &pose.hand, &pose.hand_rotation, phi).unwrap();
        prop_assert_eq!(all.len(), 8);
        for c in all.as_slice() {
            prop_assert!(c.fk_error < 1e-9, "{}", c.fk_error);
        }
        let best = all.as_slice().iter().map(|c| (c.q - q).amax()).fold(f64::INFINITY, f64::min);
        prop_assert!(best < 1e-7, "{}", best);
        // IK at that swivel finds a posture within the limits there.
        let sol = ik(&arm, Target::Hand, &pose.hand, &pose.hand_rotation, Swivel::Angle(phi)).unwrap();
        prop_assert!(within_limits(&arm, &sol.q));
        let back = fk(&arm, &sol.q).unwrap();
        prop_assert!((back.hand - pose.hand).norm() < 1e-9);
        prop_assert!((back.hand_rotation - pose.hand_rotation).amax() < 1e-9);
        prop_assert!((sol.elbow - pose.elbow).norm() < 1e-9);
        let w = ik_wrist(&arm, &pose.wrist, Swivel::Angle(phi)).unwrap();
        prop_assert!((w.elbow - pose.elbow).norm() < 1e-9);
        // The elbow circle holds the elbow at that swivel, and the hand
        // angles turn the forearm frame into the tool frame.
        let c = melarm_core::elbow_circle(&arm, &pose.wrist).unwrap();
        prop_assert!((c.point(phi) - pose.elbow).norm() < 1e-9);
        let h = melarm_core::hand_angles(&arm, &pose.wrist_rotation, &pose.hand_rotation).unwrap();
        let mut q2 = q;
        q2[4] = h[0];
        q2[5] = h[1];
        q2[6] = h[2];
        prop_assert!((fk(&arm, &q2).unwrap().hand_rotation - pose.hand_rotation).amax() < 1e-9);
        let left = arm.with_side(Side::Left);
        let pl = fk(&left, &q).unwrap();
        let cl = melarm_core::elbow_circle(&left, &pl.wrist).unwrap();
        prop_assert!((cl.point(phi) - pl.elbow).norm() < 1e-9);
    }

    #[test]
    fn the_left_arm_is_the_mirror_image(q in in_limits(&iiwa())) {
        let right = Arm::from_chain(&iiwa()).unwrap();
        let left = right.with_side(Side::Left);
        let q = Joints::from(q);
        let (pr, pl) = (fk(&right, &q).unwrap(), fk(&left, &q).unwrap());
        prop_assert!((pr.mirrored().hand - pl.hand).norm() < 1e-15);
        prop_assert!((gravity_torques(&right, &q).unwrap() - gravity_torques(&left, &q).unwrap()).amax() < 1e-12);
        let sol = ik(&left, Target::Hand, &pl.hand, &pl.hand_rotation, Swivel::Lowest);
        if let Ok(sol) = sol {
            let back = fk(&left, &sol.q).unwrap();
            prop_assert!((back.hand - pl.hand).norm() < 1e-9);
        }
    }
}

#[test]
fn at_a_wrist_straight_target_the_least_energy_counts_the_gimbals_circle() {
    // Joint 6 at zero puts the wrist's gimbal on the swivel circle: at that
    // swivel the postures are a circle of their own (joints 5 and 7 trading
    // angle), the source posture among them, and each branch's energy
    // jumps there. The least energy is never above the source's, and a
    // dense search over the circle of trades finds nothing lower either.
    let spec = iiwa();
    let arm = Arm::from_chain(&spec).unwrap();
    let lim = *arm.limits().unwrap();
    let (mut lower, mut worst) = (0usize, f64::NEG_INFINITY);
    for q in postures(&spec, 300, 0x9e37_79b9_7f4a_7c15) {
        let mut q = q;
        q[5] = 0.0;
        let (low, e) = lowest_feasible_of(&arm, &q);
        assert!(e < 1e-9, "{q:?}: {e:e}");
        let el = potential_energy(&arm, &low).unwrap();
        // The source's own circle of trades, densely (the axes of joints 5
        // and 7 point alike at zero, so q5 + a, q7 - a keeps the hand).
        let mut dense = potential_energy(&arm, &q).unwrap();
        for k in 0..2000 {
            let a = -core::f64::consts::PI + (k as f64 + 0.5) * (core::f64::consts::PI / 1000.0);
            let mut t = q;
            t[4] += a;
            t[6] -= a;
            if (0..7).all(|j| lim.lower[j] <= t[j] && t[j] <= lim.upper[j]) {
                dense = dense.min(potential_energy(&arm, &t).unwrap());
            }
        }
        lower += usize::from(el < potential_energy(&arm, &q).unwrap() - 1e-6);
        worst = worst.max(el - dense);
        assert!(el <= dense + 1e-9, "{el} above {dense} for {q:?}");
    }
    println!("lower than the source for {lower} of 300; worst excess {worst:e} J");
}

#[test]
fn at_a_wrist_straight_target_the_nearest_posture_counts_the_gimbals_circle() {
    // With joint 6 at zero the source posture lies on the gimbal's circle
    // of postures (joints 5 and 7 trading angle), where every branch's
    // angles jump: seeded with it, the nearest posture is the source
    // itself; seeded a little off it, never farther than the source is.
    // (Elbows bent by at least 0.05 rad: a nearly straight one leaves the
    // swivel, and so the angles, a few digits fewer.)
    let spec = iiwa();
    let arm = Arm::from_chain(&spec).unwrap();
    let mut worst = 0.0f64;
    for (k, q) in postures(&spec, 300, 0x2545_f491_4f6c_dd1d)
        .into_iter()
        .enumerate()
    {
        let mut q = q;
        q[5] = 0.0;
        if q[3].abs() < 0.05 {
            q[3] = 0.05f64.copysign(q[3]);
        }
        let p = fk(&arm, &q).unwrap();
        let solve = |seed: Joints| {
            ik(
                &arm,
                Target::Hand,
                &p.hand,
                &p.hand_rotation,
                Swivel::nearest(seed),
            )
            .unwrap_or_else(|e| panic!("{q:?}: {e}"))
            .q
        };
        let same = solve(q);
        assert!((same - q).amax() < 1e-9, "{q:?} gave {same:?}");
        // Off in joints 5 and 7 (along the circle) and in the others.
        let off = [0.3, 0.01, -0.2][k % 3];
        let seed = q + Joints::from_fn(|i, _| {
            if i == 5 {
                0.0
            } else {
                off * (1.0 + i as f64 * 0.1)
            }
        });
        let near = solve(seed);
        let wrapped = |a: &Joints| {
            a.iter()
                .zip(seed.iter())
                .map(|(x, s)| {
                    (x - s + core::f64::consts::PI).rem_euclid(2.0 * core::f64::consts::PI)
                        - core::f64::consts::PI
                })
                .map(|d| d * d)
                .sum::<f64>()
        };
        worst = worst.max(wrapped(&near) - wrapped(&q));
        assert!(wrapped(&near) <= wrapped(&q) + 1e-9, "{q:?}: {near:?}");
    }
    println!("the nearest posture's distance less the source's: at most {worst:e}");
}
