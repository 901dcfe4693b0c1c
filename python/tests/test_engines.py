"""The transfer on MuJoCo: the same API and outputs as on rapier, the
agreement of the two engines on a few seeds, the slave law's gain on both,
and the errors (the extra missing, an engine that fails mid-run)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import melarm
import melarm.engines

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def both() -> dict[str, Any]:
    """The default transfer (seed 0) on each engine."""
    return {e: melarm.simulate_transfer(engine=e) for e in melarm.engines.ENGINES}


def test_mujoco_runs_the_default_transfer_with_the_same_keys_and_columns(both: dict[str, Any]) -> None:
    r, m = both["rapier"], both["mujoco"]
    assert m.success, m.summary["failure_reason"]
    assert set(m.summary) == set(r.summary)
    assert list(m.log) == list(r.log)
    assert m.summary["engine"] == "mujoco" and r.summary["engine"] == "rapier"
    assert m.summary["config"]["engine"] == "mujoco"
    # The same columns are undefined in places (the force estimate before
    # the grip, the internal wrench's parts without a grasp) on both.
    def gaps(log: dict[str, Any]) -> set[str]:
        return {k for k, v in log.items() if not np.isfinite(v).all()}

    assert gaps(m.log) == gaps(r.log)
    assert all(np.isfinite(m.log[k]).all() for k in ("t", "box_x", "box_z", "tau_left_1", "internal_x"))


def test_the_sensor_draws_are_the_same_on_both_engines(both: dict[str, Any]) -> None:
    # Before anything moves, the encoders read the same placed posture with
    # the same offsets and quantisation: the same seed's draws.
    r, m = both["rapier"].log, both["mujoco"].log
    for c in [f"q_right_{i}" for i in range(1, 8)] + [f"q_left_{i}" for i in range(1, 8)]:
        assert abs(r[c][0] - m[c][0]) < 1e-4, c


def test_the_engines_agree_on_a_few_seeds(tmp_path: Path) -> None:
    # At the defaults, seed by seed: the same successes, the goal errors
    # within 1 mm, the internal force's RMS within 20 %, the load share
    # within 0.05 (the README's table gives all twenty seeds).
    c = melarm.engines.compare_engines(seeds=[1, 2], out=tmp_path)
    s = c.summary
    tol = melarm.engines.TOLERANCES
    assert s["same_success"] and s["successes_mujoco"] == 2, c.pairs
    assert s["goal_error_diff_max_mm"] <= tol["goal_error_diff_mm"], c.pairs
    assert s["internal_rms_rel_max"] <= tol["internal_rms_rel"], c.pairs
    assert s["load_share_diff_max"] <= tol["load_share_diff"], c.pairs
    for name in ("engines.csv", "engines.json", "engines.md"):
        assert (tmp_path / name).stat().st_size > 0, name
    doc = json.loads((tmp_path / "engines.json").read_text())
    assert len(doc["rows"]) == 4 and len(doc["pairs"]) == 2
    assert "| successes |" in (tmp_path / "engines.md").read_text()
    pytest.importorskip("matplotlib")
    assert (tmp_path / "engines.svg").read_text().count("<path") > 2


def test_a_comparison_refuses_its_own_options_and_no_seeds() -> None:
    with pytest.raises(TypeError, match="engine="):
        melarm.engines.compare_engines(seeds=[0], engine="mujoco")
    with pytest.raises(TypeError, match="seed="):
        melarm.engines.compare_engines(seeds=[0], seed=3)
    with pytest.raises(ValueError, match="at least one seed"):
        melarm.engines.compare_engines(seeds=[])
    assert melarm.compare_engines is melarm.engines.compare_engines


def test_the_carry_is_the_box_up_in_the_hands(both: dict[str, Any]) -> None:
    log = both["rapier"].log
    c = melarm.engines.carry(log)
    assert c.any() and (log["phase"][c] == 2).all()
    # Up by at least nine tenths of the lift, which is 5 cm.
    assert (log["box_z"][c] - log["box_z"][0]).min() > 0.04
    held = melarm.engines.held_torques(log)
    assert held is not None and held.shape == (14,) and np.isfinite(held).all()


def test_the_slave_law_beats_open_loop_on_mujoco() -> None:
    secant = melarm.simulate_transfer(engine="mujoco", seed=4)
    open_loop = melarm.simulate_transfer(slave="open-loop", engine="mujoco", seed=4)
    assert secant.success
    assert secant.summary["internal_force_rms_n"] < 0.5 * open_loop.summary["internal_force_rms_n"]


def test_a_mujoco_transfer_steps_from_python_and_the_gym_takes_the_engine() -> None:
    run = melarm.Transfer(engine="mujoco", duration=3.0)
    assert run.step(10)
    obs = run.observation
    assert obs["q_right"].shape == (7,) and np.isfinite(obs["tau_left"]).all()
    assert run.config["engine"] == "mujoco"
    gym = pytest.importorskip("gymnasium")
    del gym
    from melarm.gym import TeleopTransferEnv

    env = TeleopTransferEnv(engine="mujoco", max_episode_steps=2)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_without_mujoco_the_error_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)
    monkeypatch.delitem(sys.modules, "melarm._mujoco", raising=False)
    with pytest.raises(ImportError, match=r"melarm\[mujoco\]"):
        melarm.simulate_transfer(engine="mujoco")
    with pytest.raises(ImportError, match=r"melarm\[mujoco\]"):
        melarm.Transfer(engine="mujoco")
    # rapier needs nothing of it.
    assert melarm.Transfer().config["engine"] == "rapier"


def test_an_unknown_engine_is_a_value_error_naming_both() -> None:
    with pytest.raises(ValueError, match="rapier, mujoco"):
        melarm.Transfer(engine="bullet")
    with pytest.raises(ValueError, match="engine's name"):
        melarm.Transfer(engine=3)  # type: ignore[arg-type]


def test_an_engine_failing_mid_run_is_a_simulation_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import melarm._mujoco as mj

    calls = {"n": 0}
    step = mj.MujocoEngine.step

    def failing(self: Any, *args: Any) -> Any:
        calls["n"] += 1
        if calls["n"] > 20:
            raise RuntimeError("the engine broke")
        return step(self, *args)

    monkeypatch.setattr(mj.MujocoEngine, "step", failing)
    run = melarm.Transfer(engine="mujoco")
    with pytest.raises(melarm.SimulationError, match="RuntimeError: the engine broke"):
        while run.step(5):
            pass
    assert run.done
    with pytest.raises(melarm.SimulationError, match="stopped on an error"):
        run.step()


def test_the_console_script_runs_the_transfer_on_mujoco(tmp_path: Path) -> None:
    out = tmp_path / "run"
    p = subprocess.run(
        [sys.executable, "-m", "melarm", "transfer", "--engine", "mujoco", "--quiet", "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert p.returncode == 0, p.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["engine"] == "mujoco" and summary["success"]
    header = (out / "log.csv").read_text().splitlines()[0]
    assert header.startswith("t,phase,q_right_1")


def test_the_readme_shows_the_generated_comparison() -> None:
    # The README's tables are docs/engines/engines.md as python -m
    # melarm.engines wrote it, and that file is what the comparison's own
    # outputs say.
    root = Path(__file__).resolve().parents[2]
    md = (root / "docs/engines/engines.md").read_text()
    readme = (root / "README.md").read_text()
    for table in md.strip().split("\n\n"):
        assert table in readme, table.splitlines()[0]
    doc = json.loads((root / "docs/engines/secant/engines.json").read_text())
    assert doc["summary"]["seeds"] == 20 and doc["summary"]["same_success"]
    assert f"{doc['summary']['goal_error_diff_max_mm']:.2f} mm" in md
    assert (root / "docs/engines/engines.svg").stat().st_size > 1000
