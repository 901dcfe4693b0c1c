"""Shared fixtures and helpers of the melarm Python tests."""

from __future__ import annotations

import gc
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from hypothesis import settings

import melarm

sys.path.insert(0, str(Path(__file__).parent))

settings.register_profile("melarm", deadline=None, max_examples=200)
settings.load_profile("melarm")

#: The mirror across the sagittal plane, M = diag(-1, 1, 1).
M = np.diag([-1.0, 1.0, 1.0])


@pytest.fixture
def right() -> melarm.Arm:
    return melarm.Arm("right")


@pytest.fixture
def left() -> melarm.Arm:
    return melarm.Arm("left")


@pytest.fixture
def free() -> melarm.Arm:
    """Table 1's right arm without joint limits."""
    return melarm.Arm("right", limits=None)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def within_table1(rng: np.random.Generator, n: int, margin: float = 0.0) -> np.ndarray:
    """``n`` postures uniformly inside Table 1's ranges (shrunk by ``margin``)."""
    lim = melarm.Arm().limits
    assert lim is not None
    return rng.uniform(lim[:, 0] + margin, lim[:, 1] - margin, size=(n, 7))


def random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` uniformly random rotation matrices, (n, 3, 3)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.array([quat_to_rot(v) for v in q])


def quat_to_rot(v: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = v / np.linalg.norm(v)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def python_runs_during(call: Callable[[], object], attempts: int = 50) -> bool:
    """Whether a pure-Python loop in another thread makes progress while
    ``call()`` runs in this one: the test that ``call`` releases the GIL,
    decided by the interpreter's switching rules, not by timing.

    A counting thread increments a counter and gives up the GIL after every
    increment (``time.sleep(0)``). This thread reads the counter just before
    and just after ``call()``. The switch interval is raised to an hour
    meanwhile, so the interpreter never takes the GIL from a thread that
    holds it: the counting thread can only run when this thread gives the
    GIL up, and between the two reads (pure bytecode and ``call``) it gives
    it up only if ``call`` releases it. So if ``call`` holds the GIL, the
    counter cannot move between the reads, however loaded the machine (the
    answer is then ``False`` after every attempt). If ``call`` releases it,
    the counting thread, waiting for the GIL, runs as soon as the operating
    system schedules it; ``call`` is retried up to ``attempts`` times until
    that happens within one call, so a slow scheduler only costs retries.
    The cyclic garbage collector is off meanwhile: a collection inside the
    window could run a finalizer that releases the GIL (closing a file).
    """
    count = [0]
    counting = threading.Event()
    stop = threading.Event()

    def counter() -> None:
        counting.set()
        while not stop.is_set():
            count[0] += 1
            time.sleep(0)  # gives up the GIL: the only point of switching

    old = sys.getswitchinterval()
    collecting = gc.isenabled()
    gc.collect()
    gc.disable()
    sys.setswitchinterval(3600.0)
    th = threading.Thread(target=counter, daemon=True)
    try:
        th.start()
        counting.wait()
        for _ in range(attempts):
            before = count[0]
            call()
            if count[0] > before:
                return True
        return False
    finally:
        stop.set()
        th.join()
        sys.setswitchinterval(old)
        if collecting:
            gc.enable()
