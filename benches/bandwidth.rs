//! This machine's sustained write bandwidth, the yardstick of the batch
//! benches' bytes per posture (`benches/batch_bandwidth.py` reads both
//! from criterion's results and writes `docs/batch-bandwidth.md`).
//!
//! Each benchmark fills a buffer of `f64` with plain stores (a value that is
//! not a byte pattern, so the compiler writes a vector store loop rather
//! than calling `memset`, which may switch to non-temporal stores): the
//! kind of store a batch kernel makes. `write_large` fills 256 MiB, far
//! beyond the caches; `write_<bytes>` fills a buffer of each size a batch
//! bench writes (its item count times the size of its output slot), which
//! may stay in a cache as the batch's own output does between its
//! iterations.
//!
//! The run also writes `melarm-batch-sizes.json` into criterion's output
//! directory: the size in memory of every input and output slot the batch
//! benches use (the `*_batch` forms write `Result`s, whose size only the
//! compiler knows), for the generator to count bytes with.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use melarm::batch::POSE_ROW;
use melarm::{Error, ForceEstimate, IkSolution, Joints, Mat3, Vec3};

/// Postures a batch bench processes (`benches/core.rs`' batch groups).
const ITEMS: usize = 10_000;

/// The large buffer: 256 MiB.
const LARGE: usize = 256 << 20;

/// Every slot type of the batch benches and its size in bytes.
fn slot_sizes() -> Vec<(&'static str, usize)> {
    use std::mem::size_of;
    vec![
        ("f64x3", size_of::<[f64; 3]>()),
        ("f64x7", size_of::<[f64; 7]>()),
        ("f64x9", size_of::<[f64; 9]>()),
        ("f64x21", size_of::<[f64; 21]>()),
        ("f64x36", size_of::<[f64; POSE_ROW]>()),
        ("Vec3", size_of::<Vec3>()),
        ("Mat3", size_of::<Mat3>()),
        ("Joints", size_of::<Joints>()),
        ("Result<Joints>", size_of::<Result<Joints, Error>>()),
        ("Result<IkSolution>", size_of::<Result<IkSolution, Error>>()),
        (
            "Result<ForceEstimate>",
            size_of::<Result<ForceEstimate, Error>>(),
        ),
    ]
}

/// Criterion's output directory, found as criterion finds it (without
/// asking `cargo metadata`): `CRITERION_HOME`, else `CARGO_TARGET_DIR`'s
/// `criterion`, else `target/criterion` (the bench runs in the workspace
/// root).
fn criterion_dir() -> PathBuf {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(home);
    }
    std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| PathBuf::from("target"), PathBuf::from)
        .join("criterion")
}

/// Writes the slot sizes (and the item count) as JSON for the generator.
fn write_sizes() {
    let fields: Vec<String> = slot_sizes()
        .iter()
        .map(|(name, bytes)| format!("    \"{name}\": {bytes}"))
        .collect();
    let json = format!(
        "{{\n  \"items\": {ITEMS},\n  \"slots\": {{\n{}\n  }}\n}}\n",
        fields.join(",\n")
    );
    let dir = criterion_dir();
    let path = dir.join("melarm-batch-sizes.json");
    if let Err(e) = std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, json)) {
        eprintln!("bandwidth: could not write {}: {e}", path.display());
    }
}

/// Fills `buf` with plain stores of `v`.
#[inline(never)]
fn fill(buf: &mut [f64], v: f64) {
    buf.fill(v);
}

fn bandwidth(c: &mut Criterion) {
    write_sizes();
    let mut sizes: Vec<usize> = slot_sizes()
        .iter()
        .map(|(_, bytes)| ITEMS * bytes)
        .collect();
    sizes.sort_unstable();
    sizes.dedup();
    let mut g = c.benchmark_group("bandwidth");
    let mut buf = vec![0.0f64; LARGE / 8];
    g.throughput(Throughput::Bytes(LARGE as u64));
    let mut v = 1.0;
    g.bench_function("write_large", |b| {
        b.iter(|| {
            v += 1.0;
            fill(&mut buf, black_box(v));
        })
    });
    black_box(&buf);
    for bytes in sizes {
        let mut buf = vec![0.0f64; bytes / 8];
        g.throughput(Throughput::Bytes(bytes as u64));
        g.bench_function(format!("write_{bytes}"), |b| {
            b.iter(|| {
                v += 1.0;
                fill(&mut buf, black_box(v));
            })
        });
        black_box(&buf);
    }
    g.finish();
}

criterion_group!(benches, bandwidth);
criterion_main!(benches);
