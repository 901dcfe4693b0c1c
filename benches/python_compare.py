#!/usr/bin/env python3
"""melarm's batch calls against what a Python user reaches for otherwise.

Not a test: a script that prints timings and ratios, on one machine, in one
run, on the same inputs.

- gravity torques and hand Jacobians on N postures (default 100,000):
  one melarm batch call vs a Python loop over Pinocchio
  (``computeGeneralizedGravity``, ``computeFrameJacobian``), and vs a Python
  loop over melarm's own single-item calls (the per-call overhead);
- full 7-joint IK (hand position and rotation): one melarm batch call vs
  Pinocchio's damped-least-squares Jacobian IK (the CLIK loop of Pinocchio's
  documentation, written here) and, if installed, ikpy.

Usage::

    pip install ".[test]"          # melarm, numpy, pin (Pinocchio)
    pip install ikpy               # optional
    python benches/python_compare.py [--n 100000] [--ik-n 2000] [--ikpy-n 200]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

import melarm

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python" / "tests"))
import pin_model  # noqa: E402  (the Pinocchio chain shared with the tests)


def best_of(f: Callable[[], Any], repeat: int) -> float:
    """Smallest wall time of ``repeat`` runs of ``f``, seconds."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def report(name: str, n: int, rows: list[tuple[str, float]]) -> None:
    base = rows[0][1]
    print(f"\n{name} ({n:,} items)")
    for label, t in rows:
        ratio = "" if t == base else f"  {t / base:8.1f}x slower than melarm batch"
        print(f"  {label:38s} {t * 1e3:10.2f} ms  {t / n * 1e9:10.1f} ns/item{ratio}")


def pinocchio_dls_ik(
    model: Any, data: Any, frame: int, target: Any, q0: np.ndarray, eps: float, it_max: int
) -> tuple[np.ndarray, bool, int]:
    """Pinocchio's documented CLIK: damped least squares on the SE(3) log
    error of the hand frame, full steps, damping 1e-6."""
    import pinocchio as pin

    q = q0.copy()
    damp = 1e-6
    for i in range(it_max):
        pin.framesForwardKinematics(model, data, q)
        imd = data.oMf[frame].actInv(target)
        err = pin.log(imd).vector
        if np.linalg.norm(err) < eps:
            return q, True, i
        j = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)
        j = -pin.Jlog6(imd.inverse()) @ j
        v = -j.T @ np.linalg.solve(j @ j.T + damp * np.eye(6), err)
        q = pin.integrate(model, q, v)
    return q, False, it_max


def ikpy_chain(arm: melarm.Arm) -> Any:
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    l1, l2, l3 = arm.lengths
    x, y, z = [1, 0, 0], [0, 1, 0], [0, 0, 1]
    zero = [0.0, 0.0, 0.0]

    def rev(name: str, t: list[float], axis: list[int]) -> Any:
        return URDFLink(name=name, origin_translation=t, origin_orientation=zero, rotation=axis)

    links = [
        OriginLink(),
        rev("t1", zero, x),
        rev("t2", zero, y),
        rev("t3", zero, z),
        rev("t4", [0, 0, -l1], x),
        rev("t5", [0, 0, -l2], z),
        rev("t6", zero, y),
        rev("t7", zero, x),
        URDFLink(
            name="hand", origin_translation=[0, 0, -l3], origin_orientation=zero, joint_type="fixed"
        ),
    ]
    return Chain(links, active_links_mask=[False] + [True] * 7 + [False])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000, help="postures for gravity and Jacobians")
    ap.add_argument("--ik-n", type=int, default=2_000, help="targets for the Pinocchio IK")
    ap.add_argument("--ikpy-n", type=int, default=200, help="targets for ikpy (0 to skip)")
    ap.add_argument("--repeat", type=int, default=5, help="runs of each batch call (best kept)")
    args = ap.parse_args()

    import pinocchio as pin

    print(f"melarm {melarm.__version__}, pinocchio {pin.__version__}, numpy {np.__version__}")
    import os

    print(
        f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, "
        f"MELARM_NUM_THREADS={os.environ.get('MELARM_NUM_THREADS', '<unset: all CPUs>')}"
    )
    rng = np.random.default_rng(1974)
    arm = melarm.Arm("right")
    lim = arm.limits
    assert lim is not None
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(args.n, 7))
    model, data, hand = pin_model.build(arm)

    # --- gravity torques -------------------------------------------------
    t_batch = best_of(lambda: arm.gravity_torques(q), args.repeat)
    out = np.empty((args.n, 7))

    def pin_gravity() -> None:
        for i, qi in enumerate(q):
            out[i] = pin.computeGeneralizedGravity(model, data, qi)

    t_pin = best_of(pin_gravity, 2)
    assert np.allclose(out, -arm.gravity_torques(q), atol=1e-9)
    t_loop = best_of(lambda: [arm.gravity_torques(qi) for qi in q], 2)
    report(
        "gravity torques",
        args.n,
        [
            ("melarm arm.gravity_torques(q) batch", t_batch),
            ("Pinocchio loop computeGeneralizedGravity", t_pin),
            ("melarm loop of single calls", t_loop),
        ],
    )
    gravity_ratio = t_pin / t_batch

    # --- Jacobians -------------------------------------------------------
    t_batch = best_of(lambda: arm.jacobian(q), args.repeat)
    jout = np.empty((args.n, 3, 7))
    world = pin.LOCAL_WORLD_ALIGNED

    def pin_jac() -> None:
        for i, qi in enumerate(q):
            jout[i] = pin.computeFrameJacobian(model, data, qi, hand, world)[:3]

    t_pin = best_of(pin_jac, 2)
    assert np.allclose(jout, arm.jacobian(q), atol=1e-9)
    t_loop = best_of(lambda: [arm.jacobian(qi) for qi in q], 2)
    report(
        "hand Jacobian (3x7)",
        args.n,
        [
            ("melarm arm.jacobian(q) batch", t_batch),
            ("Pinocchio loop computeFrameJacobian", t_pin),
            ("melarm loop of single calls", t_loop),
        ],
    )
    jac_ratio = t_pin / t_batch

    # --- full 7-joint IK -------------------------------------------------
    pose = arm.fk(q)
    t_ik = best_of(
        lambda: arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", errors="nan"),
        args.repeat,
    )
    sol = arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", errors="nan")
    ok = ~np.isnan(sol[:, 0])
    back = arm.fk(sol[ok])
    err = np.abs(back.hand - pose.hand[ok]).max()
    t_ik0 = best_of(lambda: arm.ik(pose.hand, pose.hand_rotation, errors="nan"), args.repeat)
    print(f"\nfull 7-joint IK (hand position + rotation), targets = FK of the postures above")
    print(
        f"  melarm ik(swivel='lowest-feasible') batch: {t_ik * 1e3:9.2f} ms for {args.n:,} "
        f"= {t_ik / args.n * 1e6:7.3f} us/target; solved {ok.mean():.1%} within all "
        f"7 limits, max |P_h error| {err:.1e} m"
    )
    print(
        f"  melarm ik(swivel=0, lowest elbow) batch:   {t_ik0 * 1e3:9.2f} ms "
        f"= {t_ik0 / args.n * 1e6:7.3f} us/target"
    )
    per_melarm = t_ik / args.n

    m = min(args.ik_n, args.n)
    q0 = (lim[:, 0] + lim[:, 1]) / 2
    q0[3] = 0.5  # off the straight-arm singularity
    targets = [pin.SE3(pose.hand_rotation[i], pose.hand[i]) for i in range(m)]
    iters = []
    conv = 0
    worst = 0.0
    t = time.perf_counter()
    for i in range(m):
        qs, good, it = pinocchio_dls_ik(model, data, hand, targets[i], q0, 1e-10, 200)
        conv += good
        iters.append(it)
    t_pin_ik = time.perf_counter() - t
    for i in range(min(m, 200)):
        qs, good, _ = pinocchio_dls_ik(model, data, hand, targets[i], q0, 1e-10, 200)
        if good:
            worst = max(worst, float(np.abs(arm.fk(qs).hand - pose.hand[i]).max()))
    per_pin = t_pin_ik / m
    print(
        f"  Pinocchio DLS IK (Python loop, eps 1e-10, <=200 its): {per_pin * 1e6:9.1f} us/target "
        f"on {m:,}; converged {conv / m:.1%}, mean {np.mean(iters):.1f} iterations, "
        f"max |P_h error| {worst:.1e} m; joint limits not enforced"
    )
    print(
        f"  ratio Pinocchio DLS / melarm batch: {per_pin / per_melarm:,.0f}x (lowest feasible), "
        f"{per_pin / (t_ik0 / args.n):,.0f}x (lowest elbow, no limit search)"
    )
    ikpy_ratio = None
    if args.ikpy_n > 0:
        try:
            import ikpy  # noqa: F401
        except ImportError:
            print("  ikpy: not installed (pip install ikpy), skipped")
        else:
            chain = ikpy_chain(arm)
            k = min(args.ikpy_n, args.n)
            init = np.concatenate([[0.0], q0, [0.0]])
            worst = 0.0
            t = time.perf_counter()
            sols = []
            for i in range(k):
                sols.append(
                    chain.inverse_kinematics(
                        pose.hand[i],
                        pose.hand_rotation[i],
                        orientation_mode="all",
                        initial_position=init,
                    )
                )
            t_ikpy = time.perf_counter() - t
            for i, s in enumerate(sols):
                worst = max(worst, float(np.abs(arm.fk(s[1:8]).hand - pose.hand[i]).max()))
            per = t_ikpy / k
            ikpy_ratio = per / per_melarm
            print(
                f"  ikpy inverse_kinematics (orientation_mode='all'): {per * 1e6:9.1f} us/target "
                f"on {k:,}; max |P_h error| {worst:.1e} m"
            )
            print(f"  ratio ikpy / melarm batch: {ikpy_ratio:,.0f}x")

    print("\nsummary")
    print(f"  gravity torques: melarm batch is {gravity_ratio:.1f}x faster than the Pinocchio loop (goal >= 50x)")
    print(f"  Jacobians:       melarm batch is {jac_ratio:.1f}x faster than the Pinocchio loop")
    print(
        f"  full IK:         melarm batch is {per_pin / per_melarm:,.0f}x faster than Pinocchio DLS IK "
        f"({per_pin / (t_ik0 / args.n):,.0f}x with swivel=0)"
    )
    if ikpy_ratio is not None:
        print(f"                   and {ikpy_ratio:,.0f}x faster than ikpy")


if __name__ == "__main__":
    main()
