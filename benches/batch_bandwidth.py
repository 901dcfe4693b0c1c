#!/usr/bin/env python3
"""Bytes per posture of the batch benches and the fraction of this
machine's write bandwidth they reach.

Not a test: a script that reads criterion's results and writes a markdown
table. The batch benches are ``benches/core.rs``' groups ``batch`` and
``batch_<level>`` (10,000 items an iteration); the bandwidth is
``benches/bandwidth.rs``' group ``bandwidth``: plain stores filling a
256 MiB buffer (``write_large``) and a buffer of each batch's output size
(``write_<bytes>``), one thread, as the benches run. That bench also writes
``melarm-batch-sizes.json`` (the size of every input and output slot, the
``Result`` slots of the ``*_batch`` forms included) next to the results.

For each batch: bytes read and written per posture (its input and output
slots), postures per second, GB/s (read plus written; 1 GB = 1e9 bytes),
and that rate as a fraction of the write bandwidth of the large buffer and
of a buffer the size of the batch's output. Times are criterion's typical
value (the slope estimate, else the mean) of the batch's iteration; with
``--runs`` naming several saved baselines, the lowest over them.

Usage (the whole table, in one sitting)::

    cargo bench --bench bandwidth && cargo bench --bench core -- 'batch' --save-baseline run1 \\
      && cargo bench --bench core -- 'batch' --save-baseline run2 \\
      && python benches/batch_bandwidth.py --runs run1 run2 --out docs/batch-bandwidth.md

``--criterion`` names criterion's directory (default:
``$CRITERION_HOME``, else ``$CARGO_TARGET_DIR/criterion``, else
``target/criterion``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

#: The SIMD levels of the ``batch_<level>`` groups, narrowest first.
LEVELS = ("portable", "avx2", "avx512")


@dataclass(frozen=True)
class Bench:
    """One batch bench: criterion's id, the function it times, its input
    slots and its output slot (names of ``melarm-batch-sizes.json``)."""

    id: str
    what: str
    inputs: tuple[str, ...]
    output: str


#: The ``batch`` group (the current SIMD level).
BATCH = (
    Bench("ik_full_10000", "`ik_batch` (lowest elbow, no limits)", ("Vec3", "Mat3"), "Result<IkSolution>"),
    Bench("ik_batch_lowest_10000", "`ik_batch` (lowest elbow, Table 1 limits)", ("Vec3", "Mat3"), "Result<IkSolution>"),
    Bench(
        "ik_batch_lowest_feasible_10000",
        "`ik_batch` (lowest feasible elbow)",
        ("Vec3", "Mat3"),
        "Result<IkSolution>",
    ),
    Bench("estimate_force_batch_10000", "`estimate_force_batch`", ("Joints", "Joints"), "Result<ForceEstimate>"),
    Bench("gravity_torques_into_10000", "`gravity_torques_into`", ("f64x7",), "f64x7"),
    Bench("gravity_torques_batch_10000", "`gravity_torques_batch`", ("Joints",), "Result<Joints>"),
    Bench("jacobian_into_10000", "`jacobian_into`", ("f64x7",), "f64x21"),
)

#: Each ``batch_<level>`` group.
PER_LEVEL = (
    Bench("fk_into_10000", "`fk_into` (rows)", ("f64x7",), "f64x36"),
    Bench("fk_into_soa_10000", "`fk_into_soa` (columns)", ("f64x7",), "f64x36"),
    Bench("gravity_torques_into_10000", "`gravity_torques_into`", ("f64x7",), "f64x7"),
    Bench("external_torques_into_10000", "`external_torques_into`", ("f64x7", "f64x3"), "f64x7"),
    Bench("jacobian_into_10000", "`jacobian_into`", ("f64x7",), "f64x21"),
    Bench("estimate_force_into_10000", "`estimate_force_into`", ("f64x7", "f64x7"), "f64x3"),
    Bench("ik_into_10000", "`ik_into` (lowest elbow)", ("f64x3", "f64x9"), "f64x7"),
)


def row_list() -> list[tuple[str, Bench]]:
    """Every (group, bench) the table can hold, in table order."""
    rows = [("batch", b) for b in BATCH]
    for level in LEVELS:
        rows += [(f"batch_{level}", b) for b in PER_LEVEL]
    return rows


#: The table's header and alignment rows.
HEADER = (
    "| batch | group | bytes in | bytes out | postures/s | GB/s | of write bw (256 MiB) | of write bw (output size) |",
    "|---|---|---:|---:|---:|---:|---:|---:|",
)


def items_of(bench_id: str) -> int:
    """The item count a bench id ends with (``fk_into_10000``: 10000)."""
    return int(bench_id.rsplit("_", 1)[1])


def criterion_dir() -> Path:
    """Criterion's output directory, found as criterion finds it."""
    if "CRITERION_HOME" in os.environ:
        return Path(os.environ["CRITERION_HOME"])
    return Path(os.environ.get("CARGO_TARGET_DIR", "target")) / "criterion"


def seconds(root: Path, group: str, bench_id: str, runs: list[str]) -> float | None:
    """The lowest typical time (seconds an iteration) over `runs`, or None
    if criterion has no result for the bench."""
    best = None
    for run in runs:
        path = root / group / bench_id / run / "estimates.json"
        if not path.is_file():
            continue
        est = json.loads(path.read_text(encoding="utf-8"))
        typical = est.get("slope") or est["mean"]
        t = float(typical["point_estimate"]) * 1e-9
        best = t if best is None else min(best, t)
    return best


@dataclass(frozen=True)
class Line:
    """One row of the table, its numbers as computed."""

    group: str
    bench: Bench
    bytes_in: int
    bytes_out: int
    postures_per_s: float
    gb_per_s: float
    of_large: float
    of_same: float | None


def lines(
    times: dict[tuple[str, str], float],
    sizes: dict[str, int],
    bandwidth: dict[str, float],
) -> list[Line]:
    """The table's rows from the batch times (seconds an iteration, by
    (group, id)), the slot sizes and the write bandwidths (bytes/s, by
    bench id of the ``bandwidth`` group). Benches without a time are left
    out."""
    out = []
    for group, b in row_list():
        t = times.get((group, b.id))
        if t is None:
            continue
        n = items_of(b.id)
        bytes_in = sum(sizes[s] for s in b.inputs)
        bytes_out = sizes[b.output]
        rate = n / t
        gbs = (bytes_in + bytes_out) * rate / 1e9
        same = bandwidth.get(f"write_{n * bytes_out}")
        out.append(
            Line(
                group,
                b,
                bytes_in,
                bytes_out,
                rate,
                gbs,
                gbs * 1e9 / bandwidth["write_large"],
                None if same is None else gbs * 1e9 / same,
            )
        )
    return out


def fmt_rate(v: float) -> str:
    """Postures per second, as `12.3 M`."""
    return f"{v / 1e6:.1f} M"


def fmt_frac(v: float | None) -> str:
    return "" if v is None else f"{100 * v:.0f}%"


def render(rows: list[Line], bandwidth: dict[str, float], machine: str) -> str:
    """The markdown: the machine line, the bandwidth line, the table."""
    same = sorted(
        (int(k.split("_", 1)[1]), v) for k, v in bandwidth.items() if k != "write_large"
    )
    sizes = ", ".join(f"{b / 1e6:.2f} MB {v / 1e9:.1f}" for b, v in same)
    text = [
        machine,
        "",
        f"Write bandwidth (plain stores, one thread, GB/s): 256 MiB {bandwidth['write_large'] / 1e9:.1f}"
        + (f"; buffers of the batches' output sizes: {sizes}" if sizes else "")
        + ".",
        "",
        *HEADER,
    ]
    for r in rows:
        text.append(
            f"| {r.bench.what} | `{r.group}` | {r.bytes_in} | {r.bytes_out} | {fmt_rate(r.postures_per_s)} "
            f"| {r.gb_per_s:.2f} | {fmt_frac(r.of_large)} | {fmt_frac(r.of_same)} |"
        )
    return "\n".join(text) + "\n"


def cpu_name() -> str:
    """The CPU's model name (/proc/cpuinfo), or the platform's word for it."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def build_name() -> str:
    """The compiler and the flags of the bench build."""
    try:
        rustc = subprocess.run(["rustc", "-V"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        rustc = "rustc (version unknown)"
    flags = os.environ.get("RUSTFLAGS", "").strip()
    return f"{rustc}, `cargo bench` (release: opt-level 3, thin LTO, one codegen unit)" + (
        f", RUSTFLAGS `{flags}`" if flags else ", no RUSTFLAGS"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--criterion", type=Path, default=None, help="criterion's output directory")
    ap.add_argument("--runs", nargs="+", default=["new"], help="criterion baselines to take the lowest of")
    ap.add_argument("--out", type=Path, help="also write the table to this markdown file")
    args = ap.parse_args()
    root = args.criterion or criterion_dir()
    sizes_path = root / "melarm-batch-sizes.json"
    if not sizes_path.is_file():
        sys.exit(f"{sizes_path} is missing: run `cargo bench --bench bandwidth` first")
    sizes = json.loads(sizes_path.read_text(encoding="utf-8"))["slots"]
    bandwidth = {}
    for d in sorted((root / "bandwidth").glob("write_*")):
        # The bandwidth bench's result is its latest run.
        t = seconds(root, "bandwidth", d.name, ["new"])
        if t is not None:
            bytes_ = 256 << 20 if d.name == "write_large" else int(d.name.split("_", 1)[1])
            bandwidth[d.name] = bytes_ / t
    if "write_large" not in bandwidth:
        sys.exit(f"no bandwidth results under {root / 'bandwidth'}: run `cargo bench --bench bandwidth`")
    times = {}
    for group, b in row_list():
        t = seconds(root, group, b.id, args.runs)
        if t is None:
            print(f"no result for {group}/{b.id}, left out", file=sys.stderr)
        else:
            times[(group, b.id)] = t
    runs = "the lowest of runs " + ", ".join(args.runs) if len(args.runs) > 1 else "one run"
    machine = (
        f"{cpu_name()}, {os.cpu_count()} logical CPUs; {build_name()}; criterion, {runs}. "
        "Bytes per posture are the input and output slots the batch reads and writes; "
        "GB/s counts both, against the write bandwidth of plain stores. "
        "The `batch` group runs at the process's SIMD level (the best this CPU has), "
        "each `batch_<level>` group at its level."
    )
    md = render(lines(times, sizes, bandwidth), bandwidth, machine)
    print(md, end="")
    if args.out:
        args.out.write_text(md, encoding="utf-8")


if __name__ == "__main__":
    main()
