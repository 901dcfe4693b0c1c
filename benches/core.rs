//! Criterion benchmarks of melarm-core's hot functions (one group per
//! algorithm; inputs prepared outside the timed closures).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use melarm::batch::{
    POSE_ROW, estimate_force_batch, estimate_force_into_at, external_torques_into_at, fk_into_at,
    fk_into_soa_at, gravity_torques_batch, gravity_torques_into, gravity_torques_into_at, ik_batch,
    ik_into_at, jacobian_into, jacobian_into_at,
};
use melarm::simd::SimdLevel;
use melarm::{
    Arm, Error, ForceEstimate, IkSolution, JointLimits, Joints, Mat3, Side, Swivel, Target, Vec3,
    estimate_force, external_torques, feasible_swivels, fk, gravity_torques, ik, ik_all, ik_wrist,
    jacobian,
};

const N: usize = 1024;

/// Deterministic postures within Table 1's ranges and their hand poses.
struct Inputs {
    q: Vec<Joints>,
    wrist: Vec<Vec3>,
    hand: Vec<Vec3>,
    rot: Vec<Mat3>,
    force: Vec<Vec3>,
    tau: Vec<Joints>,
}

fn inputs(arm: &Arm) -> Inputs {
    inputs_in(arm, &JointLimits::MELARM)
}

/// [`inputs`] within the given ranges.
fn inputs_in(arm: &Arm, l: &JointLimits) -> Inputs {
    let mut state = 0x1234_5678_u64;
    let mut unit = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let q: Vec<Joints> = (0..N)
        .map(|_| Joints::from_fn(|i, _| l.lower[i] + (l.upper[i] - l.lower[i]) * unit()))
        .collect();
    let poses: Vec<_> = q.iter().map(|q| fk(arm, q).unwrap()).collect();
    let force: Vec<Vec3> = (0..N)
        .map(|_| Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5) * 100.0)
        .collect();
    let tau = q
        .iter()
        .zip(&force)
        .map(|(q, f)| gravity_torques(arm, q).unwrap() + external_torques(arm, q, f).unwrap())
        .collect();
    Inputs {
        wrist: poses.iter().map(|p| p.wrist).collect(),
        hand: poses.iter().map(|p| p.hand).collect(),
        rot: poses.iter().map(|p| p.hand_rotation).collect(),
        q,
        force,
        tau,
    }
}

/// One call of each hot function, cycling through the inputs.
fn benches(c: &mut Criterion) {
    let arm = Arm::melarm(Side::Right);
    let free = arm.without_limits();
    let d = inputs(&arm);
    let mut i = 0usize;
    let mut next = || {
        i = (i + 1) % N;
        i
    };

    c.bench_function("fk", |b| b.iter(|| fk(&arm, black_box(&d.q[next()]))));
    c.bench_function("ik_wrist_lowest_elbow", |b| {
        b.iter(|| ik_wrist(&free, black_box(&d.wrist[next()]), Swivel::Lowest))
    });
    c.bench_function("ik_full_7_joint", |b| {
        b.iter(|| {
            let k = next();
            ik(
                &free,
                Target::Hand,
                black_box(&d.hand[k]),
                black_box(&d.rot[k]),
                Swivel::Lowest,
            )
        })
    });
    c.bench_function("ik_lowest_feasible_elbow", |b| {
        b.iter(|| {
            let k = next();
            ik(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                black_box(&d.rot[k]),
                Swivel::LOWEST_FEASIBLE,
            )
        })
    });
    c.bench_function("feasible_swivels", |b| {
        b.iter(|| {
            let k = next();
            feasible_swivels(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                Some(black_box(&d.rot[k])),
                0.0,
            )
        })
    });
    c.bench_function("ik_all", |b| {
        b.iter(|| {
            let k = next();
            ik_all(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                black_box(&d.rot[k]),
                0.3,
            )
        })
    });
    c.bench_function("ik_nearest", |b| {
        b.iter(|| {
            let k = next();
            // Seeded a little off the source posture, as along a path.
            let seed = d.q[k].map(|v| v + 0.01);
            ik(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                black_box(&d.rot[k]),
                Swivel::nearest(seed),
            )
        })
    });
    c.bench_function("gravity_torques", |b| {
        b.iter(|| gravity_torques(&arm, black_box(&d.q[next()])))
    });
    c.bench_function("external_torques", |b| {
        b.iter(|| {
            let k = next();
            external_torques(&arm, black_box(&d.q[k]), black_box(&d.force[k]))
        })
    });
    c.bench_function("jacobian", |b| {
        b.iter(|| jacobian(&arm, black_box(&d.q[next()])))
    });
    c.bench_function("estimate_force", |b| {
        b.iter(|| {
            let k = next();
            estimate_force(&arm, black_box(&d.q[k]), black_box(&d.tau[k]))
        })
    });
}

/// The batch forms over 10,000 items, then the flat kernels at each SIMD
/// level this CPU has.
fn batches(c: &mut Criterion) {
    let arm = Arm::melarm(Side::Right);
    let free = arm.without_limits();
    let d = inputs(&arm);
    let m = 10_000;
    let pos: Vec<Vec3> = (0..m).map(|k| d.hand[k % N]).collect();
    let rot: Vec<Mat3> = (0..m).map(|k| d.rot[k % N]).collect();
    let mut out: Vec<Result<IkSolution, Error>> = vec![Err(Error::NonFinite { what: "" }); m];
    let mut g = c.benchmark_group("batch");
    g.throughput(Throughput::Elements(m as u64));
    g.bench_function("ik_full_10000", |b| {
        b.iter(|| {
            ik_batch(
                &free,
                Target::Hand,
                black_box(&pos),
                black_box(&rot),
                Swivel::Lowest,
                &mut out,
            )
        })
    });
    // The same targets under the limits (Table 1): the lowest elbow, and the
    // lowest feasible one, which equals it wherever it keeps the limits.
    for (name, swivel) in [
        ("ik_batch_lowest_10000", Swivel::Lowest),
        ("ik_batch_lowest_feasible_10000", Swivel::LOWEST_FEASIBLE),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                ik_batch(
                    &arm,
                    Target::Hand,
                    black_box(&pos),
                    black_box(&rot),
                    swivel,
                    &mut out,
                )
            })
        });
    }
    // What ik_batch did before it ran in lanes: the single calls in a loop.
    for (name, swivel) in [
        ("ik_loop_lowest_10000", Swivel::Lowest),
        ("ik_loop_lowest_feasible_10000", Swivel::LOWEST_FEASIBLE),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                for ((o, p), r) in out.iter_mut().zip(black_box(&pos)).zip(&rot) {
                    *o = ik(&arm, Target::Hand, p, r, swivel);
                }
            })
        });
    }
    let qs: Vec<Joints> = (0..m).map(|k| d.q[k % N]).collect();
    let flat: Vec<[f64; 7]> = qs.iter().map(|q| (*q).into()).collect();
    let taus: Vec<Joints> = (0..m).map(|k| d.tau[k % N]).collect();
    let mut fe: Vec<Result<ForceEstimate, Error>> = vec![Err(Error::NonFinite { what: "" }); m];
    g.bench_function("estimate_force_batch_10000", |b| {
        b.iter(|| estimate_force_batch(&arm, black_box(&qs), black_box(&taus), &mut fe))
    });
    // What estimate_force_batch did before it ran in lanes.
    g.bench_function("estimate_force_loop_10000", |b| {
        b.iter(|| {
            for ((o, q), t) in fe.iter_mut().zip(black_box(&qs)).zip(&taus) {
                *o = estimate_force(&arm, q, t);
            }
        })
    });
    let mut g7 = vec![[0.0; 7]; m];
    g.bench_function("gravity_torques_into_10000", |b| {
        b.iter(|| gravity_torques_into(&arm, black_box(&flat), &mut g7))
    });
    let mut gr: Vec<Result<Joints, Error>> = vec![Ok(Joints::zeros()); m];
    g.bench_function("gravity_torques_batch_10000", |b| {
        b.iter(|| gravity_torques_batch(&arm, black_box(&qs), &mut gr))
    });
    let mut j21 = vec![[0.0; 21]; m];
    g.bench_function("jacobian_into_10000", |b| {
        b.iter(|| jacobian_into(&arm, black_box(&flat), &mut j21))
    });
    g.finish();

    // The flat kernels at each SIMD level this CPU has (the level the
    // functions above use is SimdLevel::current(), the best one unless
    // MELARM_SIMD says otherwise).
    let forces: Vec<[f64; 3]> = (0..m).map(|k| d.force[k % N].into()).collect();
    let pos3: Vec<[f64; 3]> = pos.iter().map(|p| (*p).into()).collect();
    let rot9: Vec<[f64; 9]> = rot
        .iter()
        .map(|r| core::array::from_fn(|k| r[(k / 3, k % 3)]))
        .collect();
    let tau7: Vec<[f64; 7]> = taus.iter().map(|t| (*t).into()).collect();
    let mut f3 = vec![[0.0; 3]; m];
    let mut p36 = vec![[0.0; POSE_ROW]; m];
    let mut q7 = vec![[0.0; 7]; m];
    for level in SimdLevel::ALL.into_iter().filter(|l| l.is_available()) {
        let mut g = c.benchmark_group(format!("batch_{level}"));
        g.throughput(Throughput::Elements(m as u64));
        g.bench_function("fk_into_10000", |b| {
            b.iter(|| fk_into_at(level, &arm, black_box(&flat), &mut p36))
        });
        g.bench_function("gravity_torques_into_10000", |b| {
            b.iter(|| gravity_torques_into_at(level, &arm, black_box(&flat), &mut g7))
        });
        g.bench_function("external_torques_into_10000", |b| {
            b.iter(|| external_torques_into_at(level, &arm, black_box(&flat), &forces, &mut g7))
        });
        g.bench_function("jacobian_into_10000", |b| {
            b.iter(|| jacobian_into_at(level, &arm, black_box(&flat), &mut j21))
        });
        g.bench_function("estimate_force_into_10000", |b| {
            b.iter(|| estimate_force_into_at(level, &arm, black_box(&flat), &tau7, &mut f3))
        });
        g.bench_function("ik_into_10000", |b| {
            b.iter(|| {
                ik_into_at(
                    level,
                    &free,
                    Target::Hand,
                    black_box(&pos3),
                    &rot9,
                    Swivel::Lowest,
                    &mut q7,
                )
            })
        });
        // fk_into's numbers in structure-of-arrays form (36 columns of m),
        // against fk_into_10000's rows.
        let mut soa = vec![0.0; POSE_ROW * m];
        g.bench_function("fk_into_soa_10000", |b| {
            b.iter(|| fk_into_soa_at(level, &arm, black_box(&flat), &mut soa))
        });
        g.finish();
    }
}

#[path = "../crates/melarm-core/tests/common/iiwa.rs"]
mod iiwa_model;

/// The same single calls on an S-R-S arm built from a chain: an arm shaped
/// as the KUKA iiwa (centres of gravity off the link lines, limits that
/// admit the shoulder's and wrist's second branches).
fn chain_arm(c: &mut Criterion) {
    let arm = Arm::from_chain(&iiwa_model::iiwa()).unwrap();
    let d = inputs_in(&arm, arm.limits().unwrap());
    let mut i = 0usize;
    let mut next = || {
        i = (i + 1) % N;
        i
    };
    let mut g = c.benchmark_group("iiwa");
    g.bench_function("fk", |b| b.iter(|| fk(&arm, black_box(&d.q[next()]))));
    g.bench_function("ik_full_7_joint", |b| {
        b.iter(|| {
            let k = next();
            ik(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                black_box(&d.rot[k]),
                Swivel::Angle(0.3),
            )
        })
    });
    g.bench_function("ik_lowest_feasible_elbow", |b| {
        b.iter(|| {
            let k = next();
            ik(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                black_box(&d.rot[k]),
                Swivel::LOWEST_FEASIBLE,
            )
        })
    });
    g.bench_function("feasible_swivels", |b| {
        b.iter(|| {
            let k = next();
            feasible_swivels(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                Some(black_box(&d.rot[k])),
                0.0,
            )
        })
    });
    // The wrist straight (joint 6 at zero): the circle passes through the
    // wrist's gimbal, where the energy's wrist term is 0 / 0.
    let straight_q: Vec<Joints> =
        d.q.iter()
            .map(|q| {
                let mut q = *q;
                q[5] = 0.0;
                q
            })
            .collect();
    let straight: Vec<_> = straight_q.iter().map(|q| fk(&arm, q).unwrap()).collect();
    g.bench_function("ik_lowest_feasible_wrist_straight", |b| {
        b.iter(|| {
            let p = &straight[next()];
            ik(
                &arm,
                Target::Hand,
                black_box(&p.hand),
                black_box(&p.hand_rotation),
                Swivel::LOWEST_FEASIBLE,
            )
        })
    });
    g.bench_function("ik_all", |b| {
        b.iter(|| {
            let k = next();
            ik_all(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                black_box(&d.rot[k]),
                0.3,
            )
        })
    });
    g.bench_function("ik_nearest", |b| {
        b.iter(|| {
            let k = next();
            let seed = d.q[k].map(|v| v + 0.01);
            ik(
                &arm,
                Target::Hand,
                black_box(&d.hand[k]),
                black_box(&d.rot[k]),
                Swivel::nearest(seed),
            )
        })
    });
    g.bench_function("ik_nearest_wrist_straight", |b| {
        b.iter(|| {
            let k = next();
            let seed = straight_q[k].map(|v| v + 0.01);
            ik(
                &arm,
                Target::Hand,
                black_box(&straight[k].hand),
                black_box(&straight[k].hand_rotation),
                Swivel::nearest(seed),
            )
        })
    });
    g.bench_function("gravity_torques", |b| {
        b.iter(|| gravity_torques(&arm, black_box(&d.q[next()])))
    });
    g.bench_function("jacobian", |b| {
        b.iter(|| jacobian(&arm, black_box(&d.q[next()])))
    });
    g.bench_function("estimate_force", |b| {
        b.iter(|| {
            let k = next();
            estimate_force(&arm, black_box(&d.q[k]), black_box(&d.tau[k]))
        })
    });
    g.finish();
}

criterion_group!(core, benches, batches, chain_arm);
criterion_main!(core);
