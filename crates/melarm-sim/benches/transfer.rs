//! Speed of the default transfer (target: at least 50x faster than real
//! time on one core), and what the link colliders and the grips cost. Run with
//! `cargo bench -p melarm-sim --bench transfer`; the real-time factor is
//! printed after the timing (simulated seconds per wall-clock second).
use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use melarm_sim::{Status, Transfer, TransferConfig, simulate_transfer};

fn default_transfer(c: &mut Criterion) {
    let cfg = TransferConfig::default();
    let sim_time = simulate_transfer(&cfg)
        .expect("default transfer")
        .summary
        .sim_time_s;
    let mut group = c.benchmark_group("transfer");
    group.sample_size(10);
    group.bench_function("default", |b| {
        b.iter(|| simulate_transfer(black_box(&cfg)).expect("default transfer"))
    });
    group.finish();
    // A plain timing of a few runs for the real-time factor.
    let runs = 5;
    let t0 = Instant::now();
    for _ in 0..runs {
        black_box(simulate_transfer(&cfg).expect("default transfer"));
    }
    let wall = t0.elapsed().as_secs_f64() / runs as f64;
    println!(
        "default transfer: {sim_time:.2} s simulated in {wall:.3} s wall: {:.0}x real time",
        sim_time / wall
    );
}

/// The cost of one `Transfer::step` (one sensing tick: six physics steps
/// at the default rates), over a whole default run stepped by hand.
fn stepped(c: &mut Criterion) {
    let cfg = TransferConfig::default();
    let mut group = c.benchmark_group("transfer");
    group.sample_size(10);
    let mut steps = 0usize;
    group.bench_function("default_stepped", |b| {
        b.iter(|| {
            let mut t = Transfer::new(black_box(&cfg)).expect("default transfer");
            steps = 0;
            while t.step().expect("step") == Status::Running {
                steps += 1;
            }
            t
        })
    });
    group.finish();
    let t0 = Instant::now();
    let mut t = Transfer::new(&cfg).expect("default transfer");
    while t.step().expect("step") == Status::Running {}
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "stepped: {steps} steps, {:.1} us per step ({:.0} steps/s)",
        wall / steps as f64 * 1e6,
        steps as f64 / wall
    );
}

/// What the link colliders and the friction grip cost: the default run
/// with the links' capsules switched off, and the wall time of a sensing
/// tick per phase (the grips are closed in the transfer and place phases
/// only; the approach has the same arms and servos without them).
fn physics_costs(c: &mut Criterion) {
    let mut cfg = TransferConfig::default();
    cfg.physics.link_colliders = false;
    let mut group = c.benchmark_group("transfer");
    group.sample_size(10);
    group.bench_function("no_link_colliders", |b| {
        b.iter(|| simulate_transfer(black_box(&cfg)).expect("default transfer"))
    });
    group.finish();
    let cfg = TransferConfig::default();
    let mut per_phase = [(0.0f64, 0usize); 6];
    for _ in 0..5 {
        let mut t = Transfer::new(&cfg).expect("default transfer");
        loop {
            let phase = t.phase() as usize;
            let t0 = Instant::now();
            let s = t.step().expect("step");
            per_phase[phase].0 += t0.elapsed().as_secs_f64();
            per_phase[phase].1 += 1;
            if s != Status::Running {
                break;
            }
        }
    }
    for (k, name) in ["approach", "search", "transfer", "place", "release"]
        .iter()
        .enumerate()
    {
        let (w, n) = per_phase[k];
        if n > 0 {
            println!("{name}: {:.1} us per sensing tick", w / n as f64 * 1e6);
        }
    }
}

criterion_group!(benches, default_transfer, stepped, physics_costs);
criterion_main!(benches);
