//! Speed of the default transfer (target: at least 50x faster than real
//! time on one core). Run with
//! `cargo bench -p melarm-sim --bench transfer`; the real-time factor is
//! printed after the timing (simulated seconds per wall-clock second).
use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use melarm_sim::{TransferConfig, simulate_transfer};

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

criterion_group!(benches, default_transfer);
criterion_main!(benches);
