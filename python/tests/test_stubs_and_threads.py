"""The type stubs match the module (mypy.stubtest), and batches release the
GIL."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import melarm
import melarm._melarm as ext


def test_stubtest() -> None:
    pytest.importorskip("mypy")
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "melarm._melarm"],
        capture_output=True,
        text=True,
        cwd=Path(__file__).parent,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_stub_file_ships_with_the_package() -> None:
    pkg = Path(melarm.__file__).parent
    assert (pkg / "_melarm.pyi").is_file()
    assert (pkg / "py.typed").is_file()


def test_package_reexports_the_extension() -> None:
    for name in melarm.__all__:
        assert hasattr(melarm, name), name
    public = {n for n in ext.__all__ if not n.startswith("_")}
    assert public <= set(melarm.__all__)


def test_batches_release_the_gil() -> None:
    arm = melarm.Arm()
    q = np.random.default_rng(0).uniform(-1, 1, (400_000, 7))
    t0 = time.perf_counter()
    arm.jacobian(q)
    call = time.perf_counter() - t0
    ticks: list[float] = []
    done = threading.Event()

    def work() -> None:
        arm.jacobian(q)
        done.set()

    th = threading.Thread(target=work)
    th.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
        time.sleep(0.0005)
    th.join()
    gaps = np.diff(ticks)
    # Had the call held the GIL, this loop would have stalled for the whole
    # call (switch interval 5 ms does not apply inside a C call).
    assert len(ticks) > 3, (len(ticks), call)
    assert gaps.max() < 0.6 * call, (gaps.max(), call)


def test_large_batches_split_over_threads_give_the_serial_results() -> None:
    # 100,000 items is above the threading threshold (16,384 per thread);
    # chunks of 1,000 run serially.
    arm = melarm.Arm()
    q = np.random.default_rng(1).uniform(-2, 2, (100_000, 7))
    for f in (arm.gravity_torques, arm.jacobian, lambda x: arm.fk(x).hand_rotation):
        whole = f(q)
        parts = np.concatenate([f(q[i : i + 1000]) for i in range(0, len(q), 1000)])
        np.testing.assert_array_equal(whole, parts)
    bad = q.copy()
    bad[[20_000, 70_000, 99_999], 2] = np.nan
    with pytest.raises(melarm.NonFiniteError) as info:
        arm.gravity_torques(bad)
    assert info.value.index == 20_000
    out = arm.gravity_torques(bad, errors="nan")
    rows = np.flatnonzero(np.isnan(out).any(axis=1))
    np.testing.assert_array_equal(rows, [20_000, 70_000, 99_999])
    pose = arm.fk(q[:40_000])
    sol = arm.ik(pose.hand, pose.hand_rotation, errors="nan")
    parts = np.concatenate(
        [arm.ik(pose.hand[i : i + 1000], pose.hand_rotation[i : i + 1000], errors="nan") for i in range(0, 40_000, 1000)]
    )
    np.testing.assert_array_equal(sol, parts)
