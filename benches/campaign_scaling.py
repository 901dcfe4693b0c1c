#!/usr/bin/env python3
"""How a campaign scales: one spec of N runs (default 200) run locally on one
and on two threads, and on a local Ray with two CPUs.

Not a test: a script that prints wall times, speed-ups, the cost of a run in
core-seconds and what 1,000,000 runs would need in cores for one hour, on
one machine, in one run. Each configuration runs ``--repeat`` times into a
fresh directory (the best kept). The Ray figure excludes ``ray.init()``
(printed apart): a cluster is started once for many campaigns.

Usage::

    pip install ".[ray]"
    python benches/campaign_scaling.py [--runs 200] [--repeat 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import melarm.campaign


def spec(runs: int) -> dict[str, object]:
    # Two laws, two calibration errors: runs / 4 seeds.
    return {
        "base": {"sensor_noise": 0.5},
        "grid": {"slave": ["secant", "open-loop"], "calibration_error": [0.0, 0.005]},
        "seeds": max(1, runs // 4),
    }


def timed(fn: object, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            fn(Path(d))  # type: ignore[operator]
            best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--repeat", type=int, default=2)
    a = p.parse_args()
    s = spec(a.runs)
    n = 4 * int(s["seeds"])  # type: ignore[call-overload]
    one = timed(lambda d: melarm.campaign.run(s, d, jobs=1), a.repeat)
    two = timed(lambda d: melarm.campaign.run(s, d, jobs=2), a.repeat)
    print(f"{n} runs: jobs 1 {one:.2f} s, jobs 2 {two:.2f} s, speed-up {one / two:.2f}x")
    import ray

    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    init = time.perf_counter() - t0
    try:
        on_ray = timed(lambda d: melarm.campaign.run(s, d, backend="ray"), a.repeat)
    finally:
        ray.shutdown()
    print(f"ray (2 CPUs, ray.init {init:.1f} s apart): {on_ray:.2f} s, {100 * (on_ray / two - 1):+.1f} % over local jobs 2")
    per_run = one / n
    print(f"cost per run: {per_run:.3f} core-seconds; 1,000,000 runs in one hour: {1e6 * per_run / 3600:.0f} cores")


if __name__ == "__main__":
    main()
