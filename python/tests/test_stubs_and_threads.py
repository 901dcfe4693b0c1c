"""The type stubs match the module (mypy.stubtest), and batches release the
GIL (checked by the interpreter's switching rules, not by timing)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import python_runs_during

import melarm
import melarm._melarm as ext


def test_stubtest(tmp_path: Path) -> None:
    pytest.importorskip("mypy")
    # The run options reach the extension as **options (see the allowlist).
    args = [sys.executable, "-m", "mypy.stubtest", "melarm._melarm", "--allowlist", "stubtest_allowlist.txt"]
    if hasattr(ext, "_kernel_seconds"):
        # A build with the cargo feature `bench`: its benchmark timer is not
        # in the stubs (they describe the shipped module).
        allow = tmp_path / "bench-allowlist.txt"
        allow.write_text("melarm._melarm._kernel_seconds\nmelarm._melarm.__all__\n")
        args += ["--allowlist", str(allow)]
    r = subprocess.run(args, capture_output=True, text=True, cwd=Path(__file__).parent)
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


@pytest.mark.parametrize(
    "method",
    ["fk", "gravity_torques", "jacobian", "external_torques", "ik", "ik_nearest", "estimate_force"],
)
def test_batches_release_the_gil(method: str) -> None:
    # Flat core kernels (fk, gravity, Jacobian, external torques, ik) and
    # item-by-item batches (ik "nearest", estimate_force) alike. See
    # python_runs_during: deterministic, not a timing.
    arm = melarm.Arm()
    q = np.random.default_rng(0).uniform(-1, 1, (100_000, 7))
    pose = arm.fk(q[:20_000])
    calls = {
        "fk": lambda: arm.fk(q),
        "gravity_torques": lambda: arm.gravity_torques(q),
        "jacobian": lambda: arm.jacobian(q),
        "external_torques": lambda: arm.external_torques(q, [0.0, 0.0, -10.0]),
        "ik": lambda: arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", errors="nan"),
        "ik_nearest": lambda: arm.ik(
            pose.hand[:2_000], pose.hand_rotation[:2_000], swivel="nearest", seed=q[:2_000], errors="nan"
        ),
        "estimate_force": lambda: arm.estimate_force(q, np.zeros(7)),
    }
    assert python_runs_during(calls[method])


def test_the_gil_probe_sees_a_call_that_holds_the_gil() -> None:
    # The same probe on calls that hold the GIL throughout (pure Python, and
    # a single-item call, which does not release it): never any progress.
    if not getattr(sys, "_is_gil_enabled", lambda: True)():
        pytest.skip("no GIL to hold (free-threaded build)")

    def spin() -> None:
        x = 0
        for i in range(20_000):
            x += i

    arm = melarm.Arm()
    q = np.zeros(7)
    assert not python_runs_during(spin, attempts=20)
    assert not python_runs_during(lambda: [arm.jacobian(q) for _ in range(200)], attempts=20)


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


def test_simd_level_names_the_level_and_obeys_melarm_simd() -> None:
    import os

    assert melarm.simd_level() in ("portable", "avx2", "avx512")
    code = "import melarm; print(melarm.simd_level())"
    env = dict(os.environ, MELARM_SIMD="portable")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "portable", out
    # Every level gives the same bits.
    q = np.random.default_rng(5).uniform(-2, 2, (1000, 7))
    here = melarm.Arm().gravity_torques(q)
    code = (
        "import numpy as np, melarm, sys; "
        "q = np.random.default_rng(5).uniform(-2, 2, (1000, 7)); "
        "sys.stdout.buffer.write(melarm.Arm().gravity_torques(q).tobytes())"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True)
    assert out.returncode == 0 and out.stdout == here.tobytes()
