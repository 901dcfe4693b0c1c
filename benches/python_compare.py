#!/usr/bin/env python3
"""melarm from Python against what a Python user reaches for otherwise.

Not a test: a script that prints timings and ratios (markdown tables), on one
machine, in one run, on the same inputs.

- single calls (one posture, one target, as float64 arrays of exactly the
  item's shape or as lists): every method of ``Arm`` (``ik`` with each
  swivel form: a float, ``"lowest"``, ``"lowest-feasible"`` with and
  without ``margin=``, ``"nearest"`` with ``seed=``), against the Pinocchio
  call (or the shortest Pinocchio + numpy composition) that computes the
  same thing where there is one, and melarm's overhead above its own Rust
  code (what the single call runs, timed inside Rust by ``_kernel_seconds``),
  also net of the timing loop's own cost per call (``lambda: None``); with
  the feature ``bench``, the floors of a call that does no work (read one
  posture, return ``None`` or a new (7,) array);
- batches of N items (default 100,000): one melarm batch call against a
  Python loop over the Pinocchio call, the ratio (goal: gravity >= 50x), and
  melarm's overhead per item above its Rust batch kernel (the flat
  ``melarm_core::batch::*_into`` function over the same thread split, timed
  inside Rust);
- the lowest-feasible IK batch against the plain one (swivel 0.0), both
  with their Rust kernels alone;
- full 7-joint IK (hand position and rotation): one melarm batch call vs
  Pinocchio's damped-least-squares Jacobian IK (the CLIK loop of Pinocchio's
  documentation, written here) and, if installed, ikpy.

Single calls are timed in interleaved rounds (melarm, then Pinocchio, again
and again; the best round of each kept), so that a machine busy with other
work slows both alike. ``OPENBLAS_NUM_THREADS=1`` is set before numpy is
imported (the idle BLAS threads otherwise spin on a small machine).

Usage::

    pip install ".[test]"          # melarm, numpy, pin (Pinocchio)
    pip install ikpy               # optional
    python benches/python_compare.py [--n 100000] [--ik-n 2000] [--ikpy-n 200]
    python benches/python_compare.py --sections single      # the single calls only

The "Rust" and "overhead" columns need the Rust-side timer
``melarm._melarm._kernel_seconds``, which only a build with the cargo
feature ``bench`` of melarm-py has (the shipped module does not)::

    MATURIN_PEP517_ARGS="--features bench" pip install --no-build-isolation ".[test]"

Without it those columns show "-" and the rest is measured as usual.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Callable  # noqa: E402

import numpy as np  # noqa: E402

import melarm  # noqa: E402

try:  # the Rust-side timer: only in builds with the cargo feature `bench`
    from melarm._melarm import _kernel_seconds  # noqa: E402
except ImportError:
    _kernel_seconds = None  # type: ignore[assignment]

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


def calls_of(f: Callable[[], Any], number: int) -> Callable[[], float]:
    """A timer: ``number`` calls of ``f``, seconds per call."""

    def timer() -> float:
        t = time.perf_counter()
        for _ in range(number):
            f()
        return (time.perf_counter() - t) / number

    return timer


def interleaved(timers: list[Callable[[], float]], rounds: int) -> list[float]:
    """Best result of each timer over ``rounds`` rounds that run them one
    after the other (a busy machine slows them alike)."""
    best = [float("inf")] * len(timers)
    for _ in range(rounds):
        for k, timer in enumerate(timers):
            best[k] = min(best[k], timer())
    return best


def rust_timer(arm: melarm.Arm, kernel: tuple[Any, ...], m: int) -> Callable[[], float]:
    """A timer of the Rust side of a single call, seconds per call:
    ``kernel`` is ``(method, a, b, c, swivel, margin)`` (trailing ones may
    be left off) of ``_kernel_seconds``, whose first item is used ``m``
    times."""
    method, a, b, c, sw, margin = tuple(kernel) + ("", None, None, None, 0.0, 0.0)[len(kernel) :]

    def first(x: Any) -> Any:
        return None if x is None else np.repeat(x[:1], m, axis=0)

    a, b, c = first(a), first(b), first(c)
    assert _kernel_seconds is not None
    ks = _kernel_seconds

    def timer() -> float:
        return ks(arm, method, a, b, c, swivel=sw, margin=margin, repeat=1, single=True) / m

    return timer


def ns(t: float | None) -> str:
    return "-" if t is None else f"{t * 1e9:,.0f}"


def ns1(t: float | None) -> str:
    return "-" if t is None else f"{t * 1e9:,.1f}"


def ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None else f"{a / b:,.1f}x"


def fk_fields(p: melarm.Pose) -> list[np.ndarray]:
    """All six arrays of a pose."""
    return [p.elbow, p.wrist, p.hand, p.elbow_rotation, p.wrist_rotation, p.hand_rotation]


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


@dataclass
class Bench:
    """The inputs every section times on, made once."""

    args: argparse.Namespace
    arm: melarm.Arm
    pin: Any
    model: Any
    data: Any
    hand: int
    world: Any
    q: np.ndarray
    force: np.ndarray
    tau: np.ndarray
    pose: Any
    # The start posture of the iterative IKs.
    q0: np.ndarray

    @property
    def n(self) -> int:
        return len(self.q)


def setup(args: argparse.Namespace) -> Bench:
    import pinocchio as pin

    print(f"melarm {melarm.__version__}, pinocchio {pin.__version__}, numpy {np.__version__}")
    threads = os.environ.get("MELARM_NUM_THREADS", "<unset: all CPUs>")
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, MELARM_NUM_THREADS={threads}")
    if _kernel_seconds is None:
        print('(no Rust-side timer: build with MATURIN_PEP517_ARGS="--features bench" for the Rust columns)')
    rng = np.random.default_rng(1974)
    arm = melarm.Arm("right")
    lim = arm.limits
    assert lim is not None
    n = args.n
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(n, 7))
    force = rng.normal(scale=30.0, size=(n, 3))
    tau = arm.gravity_torques(q) + arm.external_torques(q, force)
    model, data, hand = pin_model.build(arm)
    q0 = (lim[:, 0] + lim[:, 1]) / 2
    q0[3] = 0.5  # off the straight-arm singularity
    return Bench(args, arm, pin, model, data, hand, pin.LOCAL_WORLD_ALIGNED, q, force, tau, arm.fk(q), q0)


def single_calls(b: Bench) -> tuple[float, float] | None:
    """The single-call table; returns (melarm, Pinocchio) seconds of fk."""
    args, arm, pin, model, data, hand, world, q, force, tau, pose, n = b.args, b.arm, b.pin, b.model, b.data, b.hand, b.world, b.q, b.force, b.tau, b.pose, b.n
    # The item of the single calls: the first that every form of ik solves
    # (a call that raised would time the exception instead).
    k = min(n, 1000)
    ph, pr, pw = pose.hand[:k], pose.hand_rotation[:k], pose.wrist[:k]
    ok = np.ones(k, dtype=bool)
    for sols in (
        arm.ik(ph, pr, errors="nan"),
        arm.ik(ph, pr, swivel=0.7, errors="nan"),
        arm.ik(ph, pr, swivel="lowest-feasible", margin=0.01, errors="nan"),
        arm.ik(ph, pr, swivel="nearest", seed=q[:k], errors="nan"),
        arm.ik_wrist(pw, "lowest-feasible", errors="nan"),
    ):
        ok &= ~np.isnan(sols).any(axis=-1)
    i0 = int(np.argmax(ok))
    one = slice(i0, i0 + 1)
    q1, f1, t1 = q[i0].copy(), force[i0].copy(), tau[i0].copy()
    h1, r1 = pose.hand[i0].copy(), pose.hand_rotation[i0].copy()

    def pin_fk() -> None:
        pin.framesForwardKinematics(model, data, q1)

    def pin_gravity() -> None:
        pin.computeGeneralizedGravity(model, data, q1)

    def pin_jacobian() -> None:
        pin.computeFrameJacobian(model, data, q1, hand, world)

    def pin_external() -> None:
        pin.computeFrameJacobian(model, data, q1, hand, world)[:3].T @ f1

    def pin_estimate() -> None:
        j = pin.computeFrameJacobian(model, data, q1, hand, world)[:3]
        g = pin.computeGeneralizedGravity(model, data, q1)
        np.linalg.lstsq(j.T, t1 + g, rcond=None)

    # Cross-checks of the compositions (paper sign: melarm = -g(q)).
    pin.framesForwardKinematics(model, data, q1)
    assert np.allclose(data.oMf[hand].translation, arm.fk(q1).hand, atol=1e-12)
    j = pin.computeFrameJacobian(model, data, q1, hand, world)[:3]
    assert np.allclose(j.T @ f1, arm.external_torques(q1, f1), atol=1e-9)
    g = pin.computeGeneralizedGravity(model, data, q1)
    est = np.linalg.lstsq(j.T, t1 + g, rcond=None)[0]
    assert np.allclose(est, arm.estimate_force(q1, t1), atol=1e-6)

    w1 = pose.wrist[0].copy()
    ql, hl, rl, fl = q1.tolist(), h1.tolist(), r1.tolist(), f1.tolist()
    # Every single call: (label, call, (method, a, b, c, swivel, margin) of
    # the Rust side or None for a row without one, Pinocchio label,
    # Pinocchio call).
    qs, hs, rs, ws = q[one], pose.hand[one], pose.hand_rotation[one], pose.wrist[one]
    Row = tuple[str, Callable[[], Any], tuple[Any, ...] | None, str, Callable[[], Any] | None]  # noqa: N806
    ik_pin = "DLS IK (iterative, below)"
    singles: list[Row] = [
        # The floors: the timing loop's own cost per call, and (a build
        # with the feature bench) a method that reads q and returns None or
        # a new (7,) array, with no work.
        ("the timing loop (lambda: None)", lambda: None, None, "", None),
    ]
    if hasattr(arm, "_floor_call"):
        singles += [
            ("floor: read q, return None", lambda: arm._floor_call(q1), None, "", None),
            ("floor: read q, errors='raise' by keyword, return None",
             lambda: arm._floor_call(q1, errors="raise"), None, "", None),
            ("floor: read q, return a new (7,) array", lambda: arm._floor_array(q1), None, "", None),
        ]
    singles += [
        ("fk(q)", lambda: arm.fk(q1), ("fk", qs), "framesForwardKinematics", pin_fk),
        ("fk(list)", lambda: arm.fk(ql), ("fk", qs), "", None),
        ("gravity_torques(q)", lambda: arm.gravity_torques(q1), ("gravity_torques", qs),
         "computeGeneralizedGravity", pin_gravity),
        ("gravity_torques(list)", lambda: arm.gravity_torques(ql), ("gravity_torques", qs), "", None),
        ("gravity_torques(q, errors='nan')", lambda: arm.gravity_torques(q1, errors="nan"),
         ("gravity_torques", qs), "", None),
        ("potential_energy(q)", lambda: arm.potential_energy(q1), ("potential_energy", qs), "", None),
        ("jacobian(q)", lambda: arm.jacobian(q1), ("jacobian", qs), "computeFrameJacobian", pin_jacobian),
        ("external_torques(q, f)", lambda: arm.external_torques(q1, f1), ("external_torques", qs, force[one]),
         "computeFrameJacobian[:3].T @ f", pin_external),
        ("external_torques(list, list)", lambda: arm.external_torques(ql, fl),
         ("external_torques", qs, force[one]), "", None),
        ("estimate_force(q, tau)", lambda: arm.estimate_force(q1, t1), ("estimate_force", qs, tau[one]),
         "gravity + Jacobian + numpy lstsq", pin_estimate),
        ("estimate_force(q, tau, return_info=True)", lambda: arm.estimate_force(q1, t1, return_info=True),
         ("estimate_force", qs, tau[one]), "", None),
        ("ik(p, R)", lambda: arm.ik(h1, r1), ("ik", hs, rs), ik_pin, None),
        ("ik(list, list)", lambda: arm.ik(hl, rl), ("ik", hs, rs), "", None),
        ("ik(p, R, swivel=0.7)", lambda: arm.ik(h1, r1, swivel=0.7), ("ik", hs, rs, None, 0.7), "", None),
        ("ik(p, R, swivel='lowest')", lambda: arm.ik(h1, r1, swivel="lowest"),
         ("ik", hs, rs, None, "lowest"), "", None),
        ("ik(p, R, swivel='lowest-feasible')", lambda: arm.ik(h1, r1, swivel="lowest-feasible"),
         ("ik", hs, rs, None, "lowest-feasible"), ik_pin, None),
        ("ik(p, R, swivel='lowest-feasible', margin=0.01)",
         lambda: arm.ik(h1, r1, swivel="lowest-feasible", margin=0.01),
         ("ik", hs, rs, None, "lowest-feasible", 0.01), "", None),
        ("ik(p, R, swivel='nearest', seed=q)", lambda: arm.ik(h1, r1, swivel="nearest", seed=q1),
         ("ik", hs, rs, qs, "nearest"), "", None),
        ("ik_wrist(w)", lambda: arm.ik_wrist(w1), ("ik_wrist", ws), "", None),
        ("ik_wrist(w, 'lowest-feasible')", lambda: arm.ik_wrist(w1, "lowest-feasible"),
         ("ik_wrist", ws, None, None, "lowest-feasible"), "", None),
        ("feasible_swivels(p, R)", lambda: arm.feasible_swivels(h1, r1), ("feasible_swivels", hs, rs), "", None),
        ("feasible_swivels(w)", lambda: arm.feasible_swivels(w1), ("feasible_swivels", ws), "", None),
        ("ik_all(p, R)", lambda: arm.ik_all(h1, r1), ("ik_all", hs, rs), "", None),
    ]
    m = min(n, 20_000)
    print(f"\n### Single calls (one item; Rust: what the call runs on that item, timed in Rust, mean of {m:,} runs)\n")
    print(
        "| call | melarm ns | Rust ns | overhead ns | overhead net of the loop ns "
        "| Pinocchio equivalent | Pinocchio ns | melarm vs Pinocchio |"
    )
    print("|---|---:|---:|---:|---:|---|---:|---:|")
    single_fk: tuple[float, float] | None = None
    loop: float | None = None
    for label, call, kernel, pin_label, pin_call in singles:
        timers = [calls_of(call, args.calls)]
        if _kernel_seconds is not None and kernel is not None:
            timers.append(rust_timer(arm, kernel, m))
        if pin_call is not None:
            timers.append(calls_of(pin_call, args.calls))
        times = interleaved(timers, args.rounds)
        rust = times[1] if len(timers) > 1 + (pin_call is not None) else None
        tp = times[-1] if pin_call is not None else None
        faster = "-" if tp is None else (f"{tp / times[0]:.2f}x faster" if tp > times[0] else f"{times[0] / tp:.2f}x slower")
        if kernel is None and loop is None:
            loop = times[0]
        over = None if rust is None else times[0] - rust
        net = None if over is None or loop is None else over - loop
        print(
            f"| `{label}` | {ns(times[0])} | {ns(rust)} | {ns(over)} | {ns(net)} "
            f"| {pin_label or '-'} | {ns(tp)} | {faster} |"
        )
        if label == "fk(q)" and tp is not None:
            single_fk = (times[0], tp)

    return single_fk


def batch_calls(b: Bench) -> dict[str, float]:
    """The batch table; returns the speed-ups over the Pinocchio loops."""
    args, arm, pin, model, data, hand, world, q, force, tau, pose, n = b.args, b.arm, b.pin, b.model, b.data, b.hand, b.world, b.q, b.force, b.tau, b.pose, b.n
    out7 = np.empty((n, 7))
    out21 = np.empty((n, 3, 7))
    out3 = np.empty((n, 3))
    hand_pos = np.empty((n, 3))

    def loop_fk() -> None:
        for i, qi in enumerate(q):
            pin.framesForwardKinematics(model, data, qi)
            hand_pos[i] = data.oMf[hand].translation

    def loop_gravity() -> None:
        for i, qi in enumerate(q):
            out7[i] = pin.computeGeneralizedGravity(model, data, qi)

    def loop_jacobian() -> None:
        for i, qi in enumerate(q):
            out21[i] = pin.computeFrameJacobian(model, data, qi, hand, world)[:3]

    def loop_external() -> None:
        for i, qi in enumerate(q):
            out7[i] = pin.computeFrameJacobian(model, data, qi, hand, world)[:3].T @ force[i]

    # The slowest loop runs on every 10th item only (the same per-item cost).
    q_est, tau_est = q[::10], tau[::10]

    def loop_estimate() -> None:
        for i, qi in enumerate(q_est):
            jt = pin.computeFrameJacobian(model, data, qi, hand, world)[:3].T
            g = pin.computeGeneralizedGravity(model, data, qi)
            out3[i] = np.linalg.lstsq(jt, tau_est[i] + g, rcond=None)[0]

    batches: list[tuple[str, Callable[[], Any], str, tuple[Any, ...], str, Callable[[], None] | None, int]] = [
        ("fk(q)", lambda: arm.fk(q), "fk", (q, None), "framesForwardKinematics + oMf[hand]", loop_fk, n),
        ("fk(q) + read all six fields", lambda: fk_fields(arm.fk(q)), "fk", (q, None), "", None, n),
        ("gravity_torques(q)", lambda: arm.gravity_torques(q), "gravity_torques", (q, None),
         "computeGeneralizedGravity", loop_gravity, n),
        ("jacobian(q)", lambda: arm.jacobian(q), "jacobian", (q, None), "computeFrameJacobian", loop_jacobian, n),
        ("external_torques(q, f)", lambda: arm.external_torques(q, force), "external_torques", (q, force),
         "computeFrameJacobian[:3].T @ f", loop_external, n),
        ("external_torques(q, f[0]) (broadcast)", lambda: arm.external_torques(q, force[0]),
         "external_torques", (q, np.repeat(force[:1], n, axis=0)), "", None, n),
        ("estimate_force(q, tau)", lambda: arm.estimate_force(q, tau), "estimate_force", (q, tau),
         "gravity + Jacobian + numpy lstsq", loop_estimate, len(q_est)),
        ("ik(p, R) (swivel 0)", lambda: arm.ik(pose.hand, pose.hand_rotation, errors="nan"), "ik",
         (pose.hand, pose.hand_rotation), "DLS IK (below)", None, n),
        ("ik(p, R, 'lowest-feasible')",
         lambda: arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", errors="nan"), "ik",
         (pose.hand, pose.hand_rotation, "lowest-feasible"), "DLS IK (below)", None, n),
    ]
    print(f"\n### Batches of {n:,} items (Rust: the batch kernel over the same threads, timed in Rust)\n")
    print("| batch call | melarm ns/item | Rust ns/item | overhead ns/item | Python loop over Pinocchio | Pinocchio ns/item | speed-up |")
    print("|---|---:|---:|---:|---|---:|---:|")
    ratios: dict[str, float] = {}
    for label, call, method, ins, pin_label, loop, loop_items in batches:
        sw = ins[2] if len(ins) > 2 else 0.0
        # Whole best-of runs, interleaved only twice: the Rust timer allocates
        # its output once per run, which would disturb each next Python call.
        timers = [lambda: best_of(call, args.repeat) / n]
        if _kernel_seconds is not None:
            timers.append(lambda: _kernel_seconds(arm, method, ins[0], ins[1], swivel=sw, repeat=args.repeat) / n)  # type: ignore[arg-type]
        times = interleaved(timers, 2)
        t_batch = times[0]
        rust = times[1] if _kernel_seconds is not None else None
        t_pin = None if loop is None else best_of(loop, 2) / loop_items
        if loop is loop_gravity:
            assert np.allclose(out7, -arm.gravity_torques(q), atol=1e-9)
            ratios["gravity"] = t_pin / t_batch  # type: ignore[operator]
        if loop is loop_jacobian:
            assert np.allclose(out21, arm.jacobian(q), atol=1e-9)
            ratios["jacobian"] = t_pin / t_batch  # type: ignore[operator]
        if loop is loop_fk:
            assert np.allclose(hand_pos, pose.hand, atol=1e-12)
            ratios["fk"] = t_pin / t_batch  # type: ignore[operator]
        print(
            f"| `{label}` | {t_batch * 1e9:,.1f} | {ns1(rust)} | {ns1(None if rust is None else t_batch - rust)} "
            f"| {pin_label or '-'} | {ns(t_pin)} | {ratio(t_pin, t_batch)} |"
        )

    return ratios


def full_ik(b: Bench) -> tuple[float, float, float]:
    """The IK table; returns seconds per target: melarm lowest-feasible,
    melarm swivel 0, Pinocchio DLS."""
    args, arm, pin, model, data, hand, pose, q0, n = b.args, b.arm, b.pin, b.model, b.data, b.hand, b.pose, b.q0, b.n
    t_ik = best_of(
        lambda: arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", errors="nan"),
        args.repeat,
    )
    sol = arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", errors="nan")
    ok = ~np.isnan(sol[:, 0])
    back = arm.fk(sol[ok])
    err = np.abs(back.hand - pose.hand[ok]).max()
    t_ik0 = best_of(lambda: arm.ik(pose.hand, pose.hand_rotation, errors="nan"), args.repeat)
    per_melarm = t_ik / n
    k = min(args.ik_n, n)
    targets = [pin.SE3(pose.hand_rotation[i], pose.hand[i]) for i in range(k)]
    iters = []
    conv = 0
    worst = 0.0
    t = time.perf_counter()
    for i in range(k):
        qs, good, it = pinocchio_dls_ik(model, data, hand, targets[i], q0, 1e-10, 200)
        conv += good
        iters.append(it)
    t_pin_ik = time.perf_counter() - t
    for i in range(min(k, 200)):
        qs, good, _ = pinocchio_dls_ik(model, data, hand, targets[i], q0, 1e-10, 200)
        if good:
            worst = max(worst, float(np.abs(arm.fk(qs).hand - pose.hand[i]).max()))
    per_pin = t_pin_ik / k
    print("\n### Full 7-joint IK (hand position + rotation; targets: FK of the postures above)\n")
    print("| solver | us/target | solved | max abs(P_h error) m | Pinocchio DLS / this |")
    print("|---|---:|---|---:|---:|")
    print(
        f"| melarm `ik(swivel='lowest-feasible')` batch | {per_melarm * 1e6:.3f} | {ok.mean():.1%} within "
        f"all 7 limits | {err:.1e} | {per_pin / per_melarm:,.0f}x |"
    )
    print(f"| melarm `ik(swivel=0)` batch (lowest elbow) | {t_ik0 / n * 1e6:.3f} | - | - | {per_pin / (t_ik0 / n):,.0f}x |")
    print(
        f"| Pinocchio DLS IK, Python loop (eps 1e-10, <=200 its) | {per_pin * 1e6:.1f} | {conv / k:.1%} converged "
        f"(mean {np.mean(iters):.1f} its; limits not enforced) | {worst:.1e} | 1x |"
    )
    if args.ikpy_n > 0:
        ikpy_row(b, per_pin)
    return per_melarm, t_ik0 / n, per_pin


def lowest_feasible_batch(b: Bench) -> None:
    """The lowest-feasible IK batch against the plain one (swivel 0.0) on
    the same targets: wall times per target, their ratio, and the same for
    the Rust kernels alone (the rest is the binding's, per target)."""
    args, arm, pose, n = b.args, b.arm, b.pose, b.n
    p, r = pose.hand, pose.hand_rotation
    forms = [("swivel=0.0", 0.0), ("swivel='lowest-feasible'", "lowest-feasible")]
    timers: list[Callable[[], float]] = []
    for _, sw in forms:
        timers.append(lambda sw=sw: best_of(lambda: arm.ik(p, r, swivel=sw, errors="nan"), args.repeat) / n)
        if _kernel_seconds is not None:
            ks = _kernel_seconds
            timers.append(lambda sw=sw: ks(arm, "ik", p, r, swivel=sw, repeat=args.repeat) / n)
    times = interleaved(timers, 3)
    step = 2 if _kernel_seconds is not None else 1
    print(f"\n### Lowest-feasible IK batch against the plain one ({n:,} targets, errors='nan')\n")
    print("| batch call | melarm ns/target | Rust ns/target | overhead ns/target |")
    print("|---|---:|---:|---:|")
    for k, (label, _) in enumerate(forms):
        t = times[step * k]
        rust = times[step * k + 1] if step == 2 else None
        print(f"| `ik(P, R, {label})` | {ns1(t)} | {ns1(rust)} | {ns1(None if rust is None else t - rust)} |")
    print(f"\nlowest-feasible / plain: melarm {ratio(times[step], times[0])}", end="")
    if step == 2:
        print(f", Rust kernels {ratio(times[3], times[1])}")
    else:
        print()


def ikpy_row(b: Bench, per_pin: float) -> None:
    """The ikpy row of the IK table, if ikpy is installed."""
    args, arm, pose, q0, n = b.args, b.arm, b.pose, b.q0, b.n
    try:
        import ikpy  # noqa: F401
    except ImportError:
        print("| ikpy | not installed (pip install ikpy) | | | |")
        return
    chain = ikpy_chain(arm)
    kk = min(args.ikpy_n, n)
    init = np.concatenate([[0.0], q0, [0.0]])
    worst = 0.0
    t = time.perf_counter()
    sols = [
        chain.inverse_kinematics(
            pose.hand[i], pose.hand_rotation[i], orientation_mode="all", initial_position=init
        )
        for i in range(kk)
    ]
    t_ikpy = time.perf_counter() - t
    for i, s in enumerate(sols):
        worst = max(worst, float(np.abs(arm.fk(s[1:8]).hand - pose.hand[i]).max()))
    per = t_ikpy / kk
    print(f"| ikpy `inverse_kinematics(orientation_mode='all')` | {per * 1e6:.1f} | - | {worst:.1e} | {per_pin / per:.2f}x |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000, help="items of each batch")
    ap.add_argument("--calls", type=int, default=20_000, help="single calls per timing round")
    ap.add_argument("--rounds", type=int, default=15, help="interleaved rounds of single calls (best kept)")
    ap.add_argument("--ik-n", type=int, default=2_000, help="targets for the Pinocchio IK")
    ap.add_argument("--ikpy-n", type=int, default=200, help="targets for ikpy (0 to skip)")
    ap.add_argument("--repeat", type=int, default=7, help="runs of each batch call (best kept)")
    ap.add_argument(
        "--sections",
        default="single,batch,lf,ik",
        help="comma-separated sections to run: single, batch, lf (lowest-feasible batch against the plain one), ik",
    )
    args = ap.parse_args()
    sections = set(args.sections.split(","))

    b = setup(args)
    single_fk = single_calls(b) if "single" in sections else None
    if "lf" in sections:
        lowest_feasible_batch(b)
    if not {"batch", "ik"} <= sections:
        return
    ratios = batch_calls(b)
    per_melarm, per_melarm0, per_pin = full_ik(b)
    print("\n### Summary\n")
    if single_fk is not None:
        t_me, t_pin1 = single_fk
        verdict = "faster" if t_me < t_pin1 else "slower"
        print(
            f"- single `fk`: melarm {t_me * 1e9:,.0f} ns vs Pinocchio framesForwardKinematics "
            f"{t_pin1 * 1e9:,.0f} ns ({verdict})"
        )
    print(f"- gravity torques: melarm batch is {ratios['gravity']:.1f}x faster than the Pinocchio loop (goal >= 50x)")
    print(f"- Jacobians: melarm batch is {ratios['jacobian']:.1f}x faster than the Pinocchio loop")
    print(f"- FK: melarm batch is {ratios['fk']:.1f}x faster than the Pinocchio loop")
    print(
        f"- full IK: melarm batch is {per_pin / per_melarm:,.0f}x faster than Pinocchio DLS IK "
        f"({per_pin / per_melarm0:,.0f}x with swivel=0)"
    )




if __name__ == "__main__":
    main()
