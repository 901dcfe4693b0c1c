"""``melarm.simulate_transfer`` and the ``melarm`` console script: the
same runs, summaries and logs from Python and from the installed command
line, refused goals as errors, failed runs as results.

Each default transfer takes well under a second in a release build; the
module runs about ten of them.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import python_runs_during

import melarm

#: Keys summary.json must have: the outcome, the internal force, the times,
#: the seed.
REQUIRED_KEYS = (
    "success",
    "phase_reached",
    "failure_reason",
    "box_goal_error_m",
    "box_tilt_max_deg",
    "internal_force_peak_n",
    "internal_force_rms_n",
    "sim_time_s",
    "wall_time_s",
    "real_time_factor",
    "seed",
)
#: The parameters of ``melarm transfer`` / ``simulate_transfer``.
PARAMETER_KEYS = ("goal", "slave", "calibration_error", "sensor_noise", "box_mass", "duration")
#: Not deterministic.
WALL_CLOCK_KEYS = ("wall_time_s", "real_time_factor")
#: Far out of reach of both arms.
UNREACHABLE_GOAL = (0.0, 2.5, -1.25)


def deterministic(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k not in WALL_CLOCK_KEYS}


def melarm_command() -> list[str]:
    """The installed console script, or the same entry point through the
    interpreter when the script directory is not on PATH."""
    exe = shutil.which("melarm")
    if exe is None:
        cand = Path(sys.executable).parent / ("melarm.exe" if os.name == "nt" else "melarm")
        if cand.is_file():
            exe = str(cand)
    return [exe] if exe else [sys.executable, "-m", "melarm._cli"]


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*melarm_command(), *args], capture_output=True, text=True, timeout=120
    )


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.fixture(scope="module")
def default() -> melarm.TransferResult:
    return melarm.simulate_transfer()


# --------------------------------------------------------------------------
# simulate_transfer


def test_default_transfer_succeeds(default: melarm.TransferResult) -> None:
    s = default.summary
    assert s["success"] is True and default.success
    assert s["phase_reached"] == "done"
    assert s["failure_reason"] is None
    assert s["box_goal_error_m"] < 0.01
    assert s["box_tilt_max_deg"] < 3.0
    assert "success=True" in repr(default)


def test_summary_has_every_key_and_the_parameters(default: melarm.TransferResult) -> None:
    s = default.summary
    assert isinstance(s, dict)
    for k in REQUIRED_KEYS + PARAMETER_KEYS + ("config",):
        assert k in s, k
    # The defaults are the command line's: the layout's goal, 60 s, 10 kg.
    assert s["goal"] == pytest.approx([0.0, 0.6, -1.25])
    assert s["slave"] == "secant"
    # The realistic robot by default: 5 mm calibration error, 0.5 N m noise.
    assert s["calibration_error"] == 0.005 and s["sensor_noise"] == 0.5
    assert s["box_mass"] == 10.0 and s["seed"] == 0 and s["duration"] == 60.0
    assert s["config"]["goal"] == s["goal"]
    assert s["log_rows"] == len(default.log["t"])
    assert s["sim_time_s"] > 0 and s["wall_time_s"] > 0 and s["real_time_factor"] > 0


def test_log_is_columns_of_float64_without_nan(default: melarm.TransferResult) -> None:
    # Only the slave's force estimate and its condition number may be NaN:
    # while the hand holds nothing (or the estimate is ill-conditioned).
    log = default.log
    assert isinstance(log, dict)
    names = list(log)
    assert names[:2] == ["t", "phase"]
    for group in ("q_right", "q_left", "tau_left"):
        assert [f"{group}_{i}" for i in range(1, 8)] == [n for n in names if n.startswith(group)]
    n = default.summary["log_rows"]
    for name, col in log.items():
        assert isinstance(col, np.ndarray), name
        assert col.dtype == np.float64 and col.shape == (n,), name
        if not name.startswith("force_"):
            assert np.all(np.isfinite(col)), name
    held = (log["phase"] >= 2) & (log["phase"] <= 3)
    assert np.all(np.isfinite(log["force_est_x"][held]))
    assert np.all(np.isnan(log["force_est_x"][~held]))
    assert np.all(np.diff(log["t"]) > 0)


def test_same_seed_same_summary_and_log(default: melarm.TransferResult) -> None:
    again = melarm.simulate_transfer(seed=0)
    assert deterministic(again.summary) == deterministic(default.summary)
    assert list(again.log) == list(default.log)
    for k in default.log:
        np.testing.assert_array_equal(again.log[k], default.log[k], err_msg=k)


def test_disturbed_transfer_records_its_parameters() -> None:
    r = melarm.simulate_transfer(
        goal=np.array([0.0, 0.55, -1.25]),
        slave="admittance",
        calibration_error=0.003,
        sensor_noise=0.2,
        box_mass=8.0,
        seed=3,
        duration=40.0,
    )
    s = r.summary
    assert s["slave"] == "admittance" and s["seed"] == 3 and s["box_mass"] == 8.0
    assert s["goal"] == [0.0, 0.55, -1.25] and s["duration"] == 40.0
    assert s["calibration_error"] == 0.003 and s["sensor_noise"] == 0.2
    assert math.isclose(float(np.linalg.norm(s["calibration_offset_m"])), 0.003)


def test_a_failed_transfer_is_a_result_not_an_exception() -> None:
    # Too short to finish: stopped safely with the reason and the log so far.
    r = melarm.simulate_transfer(duration=0.5)
    assert r.success is False and r.summary["success"] is False
    assert r.summary["failure_reason"]
    assert r.summary["failure"]["kind"] == "timeout"
    assert 0 < len(r.log["t"]) == r.summary["log_rows"]
    assert r.log["t"][-1] <= 0.5 + 1e-9
    assert "success=False" in repr(r)


def test_refused_goal_raises_goal_refused_error() -> None:
    with pytest.raises(melarm.GoalRefusedError) as info:
        melarm.simulate_transfer(goal=UNREACHABLE_GOAL)
    e = info.value
    assert isinstance(e, ValueError) and isinstance(e, melarm.MelarmError)
    assert e.goal == UNREACHABLE_GOAL
    assert e.kind == "out-of-reach" and e.arm in ("right", "left")
    assert e.point == UNREACHABLE_GOAL
    assert isinstance(e.cause, melarm.UnreachableError) and e.__cause__ is e.cause
    assert e.exit_code == 2
    assert "refused" in str(e) and e.arm in str(e)


def test_a_goal_beyond_reach_is_refused_for_what_it_is() -> None:
    # Regression: (5, 5, 5) was blamed on "joint 4 at a point 3 mm from the
    # start"; the goal is simply out of reach.
    # The ideal robot: its reach is Table 1's (the default robot's model of
    # itself is 0.1 % off in length).
    with pytest.raises(melarm.GoalRefusedError) as info:
        melarm.simulate_transfer(goal=(5.0, 5.0, 5.0), ideal=True)
    e = info.value
    assert e.kind == "out-of-reach" and e.arm == "right" and e.joint is None
    assert e.reach == pytest.approx(1.18)
    assert e.distance is not None and 8.5 < e.distance < 8.6
    assert isinstance(e.cause, melarm.UnreachableError)
    assert e.cause.distance == e.distance and e.cause.max == e.reach
    msg = str(e)
    assert "out of reach" in msg and "8.436 m from the right shoulder" in msg, msg
    assert "8.897 m from the left" in msg and "1.18 m" in msg, msg
    assert "joint" not in msg, msg
    # The same from Transfer.
    with pytest.raises(melarm.GoalRefusedError) as info:
        melarm.Transfer(goal=(5.0, 5.0, 5.0))
    assert info.value.kind == "out-of-reach"


def test_a_joint_limit_on_the_path_names_the_joint() -> None:
    # Lifted 15 cm and drawn in: the wrist comes too close to the shoulder
    # for joint 4 (checked keeping the 2 deg planning margin).
    with pytest.raises(melarm.GoalRefusedError) as info:
        melarm.simulate_transfer(goal=(0.0, 0.3, -1.1))
    e = info.value
    assert e.kind == "unreachable" and e.arm == "right"
    assert isinstance(e.cause, melarm.JointLimitError)
    assert e.joint == e.cause.joint == 4
    assert e.distance is None and e.reach is None
    assert e.point is not None and len(e.point) == 3
    # Four significant digits in the message, full precision in the fields;
    # the range is Table 1's less the margin.
    assert "[-1.012, 1.012] rad" in str(e) and repr(e.cause.max) not in str(e), str(e)
    assert "planning margin" in str(e)
    assert e.cause.max == pytest.approx(np.radians(58.0), abs=1e-15)


def test_goal_below_the_table_is_refused() -> None:
    with pytest.raises(melarm.GoalRefusedError) as info:
        melarm.simulate_transfer(goal=(0.0, 0.6, -1.6))
    assert info.value.kind == "below-table"
    assert info.value.min_z == pytest.approx(-1.25)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"box_mass": -1.0}, "box_mass"),
        ({"box_mass": float("nan")}, "box_mass"),
        ({"calibration_error": -0.001}, "calibration_error"),
        ({"sensor_noise": float("inf")}, "sensor_noise"),
        ({"duration": 0.0}, "duration"),
        ({"goal": (0.0, float("nan"), -1.25)}, "goal.y"),
    ],
)
def test_bad_values_raise_invalid_parameter_error(kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(melarm.InvalidParameterError) as info:
        melarm.simulate_transfer(**kwargs)
    assert isinstance(info.value, ValueError)
    assert info.value.name == name
    assert name in str(info.value)
    # Transfer takes the same keywords and names them the same way.
    with pytest.raises(melarm.InvalidParameterError) as info:
        melarm.Transfer(**kwargs)
    assert info.value.name == name and name in str(info.value)


@pytest.mark.parametrize("make", [melarm.simulate_transfer, melarm.Transfer])
def test_bad_values_name_the_keyword_not_the_config_key(make: Any) -> None:
    # Regression: sensor_noise=-1 was refused as "sensors.torque_noise".
    with pytest.raises(melarm.InvalidParameterError) as info:
        make(sensor_noise=-1.0)
    e = info.value
    assert e.name == "sensor_noise" and e.value == -1.0
    assert "sensor_noise" in str(e) and "torque_noise" not in str(e)
    # A huge value is printed short.
    with pytest.raises(melarm.InvalidParameterError) as info:
        make(box_mass=-1e300)
    assert len(str(info.value)) < 120 and "-1e300" in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"slave": "secnat"}, "unknown slave mode"),
        ({"slave": "open_loop"}, "open-loop"),
        ({"goal": (0.0, 0.6)}, "three numbers"),
        ({"goal": "far"}, "three numbers"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
    ],
)
def test_bad_arguments_raise_value_error(kwargs: dict[str, Any], words: str) -> None:
    with pytest.raises(ValueError, match=words):
        melarm.simulate_transfer(**kwargs)


def test_simulation_releases_the_gil() -> None:
    # Deterministic, not a timing: see conftest.python_runs_during.
    assert python_runs_during(lambda: melarm.simulate_transfer(duration=0.5), attempts=20)


def test_load_run_accepts_a_transfer_result(default: melarm.TransferResult) -> None:
    run = melarm.plot.load_run(default)
    n = len(default.log["t"])
    assert len(run) == n
    assert run.q_right.shape == (n, 7) and run.tau_left.shape == (n, 7)
    assert run.box_pos.shape == (n, 3) and run.internal is not None
    assert run.tau_right is not None and run.tau_right.shape == (n, 7)
    assert run.target is not None and run.target.shape == (n, 3)
    assert run.hold is not None and run.hold.shape == (n,)
    np.testing.assert_array_equal(run.target[:, 2], default.log["target_z"])
    np.testing.assert_array_equal(run.box_pos[:, 2], default.log["box_z"])
    assert run.mode == "secant"
    assert run.layout.shoulder_separation == 0.8
    assert run.layout.box_size == (0.4, 0.3, 0.3)
    assert [p[0] for p in run.phase_spans()] == [
        "approach", "search", "transfer", "place", "release", "done"
    ][: len(run.phase_spans())]
    assert not run.extra


# --------------------------------------------------------------------------
# The console script


def test_console_script_transfer_matches_simulate_transfer(
    tmp_path: Path, default: melarm.TransferResult
) -> None:
    out = tmp_path / "run"
    r = run_cli("transfer", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    summary = json.loads((out / "summary.json").read_text())
    assert deterministic(summary) == deterministic(default.summary)
    header, rows = read_csv(out / "log.csv")
    assert header == list(default.log)
    for j, name in enumerate(header):
        np.testing.assert_array_equal(rows[:, j], default.log[name], err_msg=name)
    # The folder loads like the in-memory result.
    np.testing.assert_array_equal(melarm.plot.load_run(out).t, default.log["t"])


def test_console_script_options_map_like_simulate_transfer(tmp_path: Path) -> None:
    args: dict[str, Any] = dict(
        goal=(0.02, 0.62, -1.22), slave="open-loop", calibration_error=0.002,
        sensor_noise=0.3, box_mass=12.0, seed=7, duration=30.0,
    )
    r = run_cli(
        "transfer", "--out", str(tmp_path), "--goal", "0.02,0.62,-1.22",
        "--slave", "open-loop", "--calibration-error", "0.002", "--sensor-noise", "0.3",
        "--box-mass", "12", "--seed", "7", "--duration", "30",
    )
    assert r.returncode in (0, 1), r.stderr
    assert "melarm transfer:" in r.stdout and "summary.json" in r.stdout
    py = melarm.simulate_transfer(**args)
    cli = json.loads((tmp_path / "summary.json").read_text())
    assert deterministic(cli) == deterministic(py.summary)
    assert r.returncode == (0 if py.success else 1)


def test_console_script_refuses_an_unreachable_goal(tmp_path: Path) -> None:
    goal = ",".join(str(v) for v in UNREACHABLE_GOAL)
    r = run_cli("transfer", "--out", str(tmp_path / "x"), "--quiet", f"--goal={goal}")
    assert r.returncode == 2
    assert "refused" in r.stderr
    # Refused before simulating: no summary (melarm-sim opens the output
    # folder and the log's header before it checks the path).
    assert not (tmp_path / "x" / "summary.json").exists()
    bad = run_cli("transfer", "--slave", "secnat", "--out", str(tmp_path / "y"))
    assert bad.returncode == 2 and "secnat" in bad.stderr


def test_console_script_kinematics_queries() -> None:
    r = run_cli("fk", "0.3,-0.2,0.1,0.5,0.2,0.1,-0.1", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    pose = melarm.Arm("right").fk([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    np.testing.assert_allclose(out["hand"], pose.hand, atol=1e-12)
    np.testing.assert_allclose(out["elbow"], pose.elbow, atol=1e-12)
    r = run_cli("torques", "0,0,0,1.2,0,0,0", "--arm", "left", "--json")
    assert r.returncode == 0, r.stderr
    np.testing.assert_allclose(
        json.loads(r.stdout)["gravity_nm"],
        melarm.Arm("left").gravity_torques([0, 0, 0, 1.2, 0, 0, 0]),
        atol=1e-9,
    )
    v = run_cli("--version")
    assert v.returncode == 0 and v.stdout.startswith("melarm ")
    assert melarm.__version__ in v.stdout


def test_cli_main_in_process_returns_the_exit_code() -> None:
    # The same argv as `python -m melarm` (melarm._cli.main): no program name.
    assert melarm.cli_main(["--version"]) == 0
    assert melarm.cli_main(["no-such-command"]) == 2
    assert melarm.cli_main(["fk", "0,0,0,0,0,0,0"]) == 0
    # A program name in front is now an unknown command.
    assert melarm.cli_main(["melarm", "--version"]) == 2


def test_the_disturbance_arguments_reach_the_config() -> None:
    # The default is the realistic robot; ideal=True turns every
    # disturbance off, and the arguments given apply on top.
    real = melarm.Transfer().config
    assert real["calibration_error"] == 0.005 and real["model_error"]["mass"] == 0.05
    assert real["sensors"]["torque_bias"] == 0.5 and real["physics"]["dt"] == 1 / 480
    ideal = melarm.Transfer(ideal=True).config
    assert ideal["calibration_error"] == 0.0 and ideal["model_error"]["mass"] == 0.0
    assert ideal["sensors"]["torque_noise"] == 0.0 and ideal["sensors"]["encoder_offset"] == 0.0
    c = melarm.Transfer(
        ideal=True, sensor_bias=1.0, model_error=0.02, physics_hz=960, calibration_error=0.002
    ).config
    assert c["sensors"]["torque_bias"] == 1.0 and c["physics"]["dt"] == 1 / 960
    assert c["model_error"] == {"mass": 0.02, "com": 0.02, "length": 0.02}
    assert c["calibration_error"] == 0.002 and c["sensors"]["torque_noise"] == 0.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"physics_hz": 1000.0}, "physics_hz"),
        ({"physics_hz": -1.0}, "physics_hz"),
        ({"model_error": 0.7}, "model_error"),
        ({"sensor_bias": -0.1}, "sensor_bias"),
    ],
)
def test_bad_disturbances_name_the_argument(kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(melarm.InvalidParameterError) as info:
        melarm.simulate_transfer(**kwargs)
    assert info.value.name == name, info.value
    assert isinstance(info.value, ValueError)


def test_a_box_too_heavy_for_the_vises_slips_as_the_pads_sense_it() -> None:
    r = melarm.simulate_transfer(box_mass=45.0)
    assert not r.success
    assert r.summary["failure"]["kind"] == "grip_slip"
    assert r.summary["failure"]["slip_m"] > 0.005
    assert np.nanmax(r.log["slip_left"]) > 0.005
