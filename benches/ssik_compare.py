#!/usr/bin/env python3
"""melarm's exact feasible swivel set against ssik on the KUKA iiwa.

Not a test: a script that prints a markdown table, on one machine, in one
run, on the same poses. The arm is the KUKA LBR iiwa of the ``pybullet``
wheel (``pybullet_data/kuka_iiwa/model.urdf``), loaded by both libraries
from that file. The poses are the tool frames of uniformly drawn in-limit
postures, so every pose has at least one solution within the limits.

- ssik: ``Manipulator.solve(T, respect_limits=True)``, every in-limit
  solution of the pose (its resolver samples the swivel);
- melarm: ``Arm.feasible_swivels(position, rotation)``, the exact feasible
  swivel arcs of the pose, and ``Arm.ik(..., swivel="lowest-feasible")``,
  one posture on them;
- empty answers: poses for which a library returns nothing (each pose has a
  solution);
- containment: for every in-limit ssik solution, melarm's nearest posture
  on its exact set (``swivel="nearest"`` seeded with that solution) is that
  solution itself (to 1e-6 rad), so the solution lies in melarm's set.

Timings are per call from Python, the mean over the poses: ssik's over one
pass, melarm's over ``--passes`` passes (default 20), each library's loop
on its own (timing a pose on each in turn would time melarm's calls with
the caches just emptied by ssik's). Usage::

    pip install ".[test]" pybullet "ssik[urdf]"
    python benches/ssik_compare.py [--n 100] [--seed 1] [--out docs/ssik.md]

With ``--out`` the table (and the line naming the machine) is also written
to that file; the README shows ``docs/ssik.md`` as this script wrote it.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import melarm


def iiwa_path() -> str:
    """The iiwa URDF inside the pybullet wheel."""
    import pybullet_data

    return os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100, help="poses (default 100)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the postures")
    ap.add_argument("--passes", type=int, default=20, help="melarm's passes over the poses")
    ap.add_argument("--out", help="also write the table to this markdown file")
    args = ap.parse_args()

    import ssik

    path = iiwa_path()
    base, tip = "lbr_iiwa_link_0", "lbr_iiwa_link_7"
    arm = melarm.Arm.from_urdf(path, base=base, tip=tip)
    man = ssik.Manipulator.from_urdf(path, base=base, ee=tip)
    lim = np.asarray(arm.limits)
    rng = np.random.default_rng(args.seed)
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(args.n, 7))
    pose = arm.fk(q)
    targets = []
    for i in range(args.n):
        t = np.eye(4)
        t[:3, :3] = pose.hand_rotation[i]
        t[:3, 3] = pose.hand[i]
        targets.append(t)
    # The two libraries' FK of the same file agree (else nothing compares).
    fk_gap = max(float(np.abs(np.asarray(man.fk(q[i])) - targets[i]).max()) for i in range(args.n))

    hands = [np.ascontiguousarray(pose.hand[i]) for i in range(args.n)]
    rots = [np.ascontiguousarray(pose.hand_rotation[i]) for i in range(args.n)]
    t0 = time.perf_counter()
    answers = [man.solve(t, respect_limits=True) for t in targets]
    t_ssik = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(args.passes):
        arcs = [arm.feasible_swivels(p, r) for p, r in zip(hands, rots)]
    t_set = (time.perf_counter() - t0) / args.passes
    t0 = time.perf_counter()
    for _ in range(args.passes):
        for p, r in zip(hands, rots):
            arm.ik(p, r, swivel="lowest-feasible")
    t_ik = (time.perf_counter() - t0) / args.passes

    empty_ssik = sum(len(a) == 0 for a in answers)
    empty_melarm = sum(len(a) == 0 for a in arcs)
    ssik_solutions = contained = 0
    worst_gap = 0.0
    for p, r, sols in zip(hands, rots, answers):
        for s in sols:
            qs = np.asarray(s.q, dtype=float)
            ssik_solutions += 1
            near = arm.ik(p, r, swivel="nearest", seed=qs)
            gap = float(np.abs((near - qs + np.pi) % (2 * np.pi) - np.pi).max())
            worst_gap = max(worst_gap, gap)
            contained += gap < 1e-6

    n = args.n
    cpu = cpu_name()
    lines = [
        f"KUKA iiwa (pybullet's `kuka_iiwa/model.urdf`), {n} in-limit poses (seed {args.seed}); "
        f"{cpu}, one core, Python {platform.python_version()}, ssik {ssik_version()}, "
        f"melarm {melarm.__version__} (the extension as `pip install .` builds it). "
        f"FK of the two libraries on the poses' postures: largest difference {fk_gap:.1e}.",
        "",
        "| | per pose | empty answers | ssik's in-limit solutions in melarm's set |",
        "|---|---|---|---|",
        f"| ssik `solve(respect_limits=True)` | {1e3 * t_ssik / n:.2f} ms | {empty_ssik} of {n} | |",
        f"| melarm `feasible_swivels` (exact arcs) | {1e6 * t_set / n:.1f} us | {empty_melarm} of {n} "
        f"| {contained} of {ssik_solutions} (worst {worst_gap:.1e} rad) |",
        f"| melarm `ik(swivel=\"lowest-feasible\")` | {1e6 * t_ik / n:.1f} us | | |",
        "",
        f"ssik's `solve` takes {t_ssik / t_set:.0f} times as long as melarm's feasible set.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text)


def cpu_name() -> str:
    """The CPU's model name (Linux), else the platform's."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def ssik_version() -> str:
    from importlib.metadata import version

    return version("ssik")


if __name__ == "__main__":
    main()
