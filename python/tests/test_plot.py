"""melarm.plot: the transfer loader, the figures' data, and the figures.

The data functions need only numpy and are checked against the model (FK,
limits, IK); the drawing functions are checked to return figures whose
images are non-trivial (skipped without matplotlib).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
import synthetic_run as syn

import melarm
from melarm import plot as mp
from melarm._run import REQUIRED

# --------------------------------------------------------------------------
# The loader.

QUANTITIES = list(syn.column_names())


def test_the_synthetic_log_has_the_logs_columns() -> None:
    log, _ = syn.make_log()
    assert list(log) == melarm.log_columns()


@pytest.mark.parametrize("phase_as", ["int", "str"])
def test_load_run_maps_columns_from_csv(tmp_path: Path, phase_as: str) -> None:
    cols = syn.write_run(tmp_path, phase_as)
    run = mp.load_run(tmp_path)
    assert len(run) == cols["t"].size
    for key in QUANTITIES:
        np.testing.assert_array_equal(getattr(run, key), cols[key], err_msg=key)
    assert run.phase_names == mp.PHASES == tuple(melarm.phase_names())
    assert run.extra == {}
    assert run.mode == "secant"
    assert [s[0] for s in run.phase_spans()] == ["approach", "search", "transfer", "place", "release"]
    # The log.csv path itself works too.
    assert len(mp.load_run(tmp_path / "log.csv")) == len(run)


def test_load_run_accepts_a_result_object_and_grouped_arrays() -> None:
    res = syn.FakeResult()
    run = mp.load_run(res)
    np.testing.assert_array_equal(run.q_left, res.columns["q_left"])
    np.testing.assert_array_equal(run.box_rpy, res.columns["box_rpy"])
    assert run.summary == res.summary
    # One (n, k) array per quantity, under its Run field's name.
    grouped = {k: v for k, v in res.columns.items()}
    run2 = mp.load_run({"log": grouped, "summary": {}})
    np.testing.assert_array_equal(run2.q_right, res.columns["q_right"])
    np.testing.assert_array_equal(run2.box_pos, res.columns["box_pos"])
    assert run2.extra == {}
    assert mp.load_run(run2) is run2


def test_load_run_names_missing_columns(tmp_path: Path) -> None:
    log, _ = syn.make_log()
    del log["q_left_3"]
    del log["box_yaw"]
    with pytest.raises(ValueError, match=r"missing columns: q_left_3, box_yaw \(the columns of melarm.log_columns\(\)\)$"):
        mp.load_run({"log": log, "summary": {}})
    with pytest.raises(FileNotFoundError):
        mp.load_run(tmp_path / "nowhere")
    with pytest.raises(TypeError):
        mp.load_run(42)


def test_load_run_refuses_columns_by_other_names() -> None:
    # Names that are not the log's are not guessed at: box_pos_x is not box_x.
    log, _ = syn.make_log()
    for a in "xyz":
        log[f"box_pos_{a}"] = log.pop(f"box_{a}")
    with pytest.raises(ValueError, match=r"missing columns: box_x, box_y, box_z") as info:
        mp.load_run({"log": log, "summary": {}})
    assert "not the log's: box_pos_x, box_pos_y, box_pos_z)" in str(info.value)
    # A 0-based joint numbering is not q_right_1..7 either.
    log, _ = syn.make_log()
    for i in range(1, 8):
        log[f"q_right_{i - 1}"] = log.pop(f"q_right_{i}")
    with pytest.raises(ValueError, match=r"missing columns: q_right_7 .*not the log's: q_right_0\)"):
        mp.load_run({"log": log, "summary": {}})


def test_load_run_refuses_part_of_an_optional_quantity() -> None:
    log, _ = syn.make_log()
    del log["internal_z"]
    with pytest.raises(ValueError, match=r"missing columns: internal_z"):
        mp.load_run({"log": log, "summary": {}})


def test_load_run_refuses_unknown_phases() -> None:
    log, cols = syn.make_log(phase_as="str")
    log["phase"] = np.where(cols["phase"] == 2, "Carry-Box", log["phase"])
    with pytest.raises(ValueError, match=r"unknown phase names 'Carry-Box'"):
        mp.load_run({"log": log, "summary": {}})
    log, _ = syn.make_log()
    log["phase"] = log["phase"] + 0.5
    with pytest.raises(ValueError, match=r"not the codes 0\.\.5 of melarm.phase_names"):
        mp.load_run({"log": log, "summary": {}})
    log, _ = syn.make_log()
    log["phase"][-1] = len(melarm.phase_names())
    with pytest.raises(ValueError, match=r"phase column holds 6\.0"):
        mp.load_run({"log": log, "summary": {}})


def test_load_run_without_optional_quantities_and_with_other_columns() -> None:
    assert REQUIRED == (
        "t", "phase", "q_right", "q_left", "tau_left", "force_est", "correction", "box_pos", "box_rpy"
    )
    optional = [k for k in QUANTITIES if k not in REQUIRED]
    assert "internal" in optional and "contact_left" in optional
    log, cols = syn.make_log(phase_as="str", drop=optional)
    log["wall_clock"] = np.arange(cols["t"].size, dtype=float)
    run = mp.load_run({"log": log, "summary": {}})
    for k in optional:
        assert getattr(run, k) is None, k
    np.testing.assert_array_equal(run.phase, cols["phase"])
    assert set(run.extra) == {"wall_clock"}
    t, mag, src = mp.internal_force_series(run, phase=None)
    assert src == "force_est"
    np.testing.assert_allclose(mag, np.linalg.norm(cols["force_est"], axis=1))


def test_layout_from_summary() -> None:
    assert mp.Layout.from_summary({}) == mp.Layout()
    lay = mp.Layout.from_summary({"config": {"layout": {"shoulder_separation": 0.9, "table_top": -1.3,
                                                        "box_size": [0.5, 0.3, 0.2]}}})
    assert lay.shoulder_separation == 0.9 and lay.table_top == -1.3 and lay.box_size == (0.5, 0.3, 0.2)
    np.testing.assert_allclose(lay.left_shoulder - lay.right_shoulder, [-0.9, 0, 0])
    # The left shoulder at x = -s in the right shoulder frame S.
    np.testing.assert_allclose(mp.Layout().left_shoulder - mp.Layout().right_shoulder, [-0.8, 0, 0])


def test_synthetic_postures_grip_the_box() -> None:
    """The fixture is plausible: while held, FK puts the hands on the faces."""
    cols = syn.make_columns()
    lay = mp.Layout()
    held = (cols["phase"] == 2) | (cols["phase"] == 3)
    hr = melarm.Arm("right").fk(cols["q_right"][held]).hand + lay.right_shoulder
    hl = melarm.Arm("left").fk(cols["q_left"][held]).hand + lay.left_shoulder
    np.testing.assert_allclose(hr - hl, np.tile([0.40, 0, 0], (held.sum(), 1)), atol=1e-9)
    np.testing.assert_allclose(0.5 * (hr + hl), cols["box_pos"][held], atol=1e-9)


# --------------------------------------------------------------------------
# Figure data.


@pytest.mark.parametrize("side", ["right", "left"])
def test_workspace_points_are_within_limits_and_fk(side: Literal["right", "left"]) -> None:
    arm = melarm.Arm(side)
    origin = mp.Layout().left_shoulder if side == "left" else mp.Layout().right_shoulder
    wp = mp.workspace_points(arm, 5000, seed=3, origin=origin)
    assert wp.q.shape == (5000, 7) and wp.wrist.shape == (5000, 3)
    assert np.all(arm.within_limits(wp.q))
    np.testing.assert_allclose(wp.wrist, arm.fk(wp.q).wrist + origin, atol=0)
    # The wrist stays in the shell t4's range allows around the shoulder.
    l1, l2, _ = arm.lengths
    r = np.linalg.norm(wp.wrist - origin, axis=1)
    lim = arm.limits
    assert lim is not None
    c4 = np.cos(np.clip(np.abs(lim[3]), 0, np.pi)).min()
    assert r.max() <= l1 + l2 + 1e-12
    assert r.min() >= np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * c4) - 1e-9
    vol = mp.workspace_volume(wp.wrist)
    assert 0 < vol < 4 / 3 * np.pi * (l1 + l2) ** 3


def test_workspace_points_without_limits_cover_the_circle() -> None:
    wp = mp.workspace_points(melarm.Arm(limits=None), 2000)
    assert np.abs(wp.q).max() > 3.0


WRISTS = [[0.25, 0.45, -0.95], [0.75, -0.02, -0.72], [-0.54, 0.01, -1.01]]


@pytest.mark.parametrize("wrist", WRISTS)
def test_elbow_circle_lowest_and_lowest_feasible(wrist: list[float]) -> None:
    arm = melarm.Arm("right")
    c = mp.elbow_circle(arm, wrist, n_swivel=721)
    l1, l2, _ = arm.lengths
    # Every circle point is a true elbow of that wrist.
    np.testing.assert_allclose(np.linalg.norm(c.elbows, axis=1), l1, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(c.elbows - c.wrist, axis=1), l2, atol=1e-9)
    np.testing.assert_allclose(arm.fk(c.q).wrist, np.tile(c.wrist, (c.q.shape[0], 1)), atol=1e-9)
    # The lowest elbow is below every sampled point of the circle.
    assert c.lowest_elbow[2] <= c.elbows[:, 2].min() + 1e-12
    np.testing.assert_array_equal(c.feasible, arm.within_limits(c.q))
    assert c.lowest_is_feasible == bool(arm.within_limits(c.lowest_q))
    if c.feasible_elbow is not None:
        assert c.feasible_q is not None and arm.within_limits(c.feasible_q)
        # ... and the lowest feasible elbow below every feasible sample (up
        # to the search's refinement).
        assert c.feasible_elbow[2] <= c.elbows[c.feasible, 2].min() + 1e-6
        assert c.feasible_elbow[2] >= c.lowest_elbow[2] - 1e-12


def test_a_default_fig5_target_needs_the_feasible_elbow() -> None:
    c = mp.elbow_circle(melarm.Arm("right"), WRISTS[1])
    assert not c.lowest_is_feasible and c.feasible_elbow is not None
    assert np.linalg.norm(c.feasible_elbow - c.lowest_elbow) > 0.05


def test_joint4_theory_and_rms() -> None:
    arm = melarm.Arm()
    t4 = np.linspace(-1.0, 1.0, 101)
    th = mp.joint4_theory(arm, t4)
    q = np.zeros((101, 7))
    q[:, 3] = t4
    np.testing.assert_allclose(th, arm.gravity_torques(q)[:, 3])
    assert th[50] == pytest.approx(0.0, abs=1e-9)
    rms, rel = mp.rms_difference(th, th + 0.5)
    assert rms == pytest.approx(0.5) and rel == pytest.approx(0.5 / np.ptp(th))


def test_correction_steps_show_the_force_shrinking_under_secant() -> None:
    cs = mp.correction_steps(syn.FakeResult(mode="secant"), max_steps=1000)
    assert cs.mode == "secant" and cs.t.size >= 10
    assert np.all(np.diff(cs.t) > 0)
    f = cs.force_norm
    third = f.size // 3
    assert f[-third:].mean() < 0.5 * f[:third].mean()
    run = mp.load_run(syn.FakeResult(mode="secant"))
    lay = mp.Layout()
    np.testing.assert_allclose(cs.hand, melarm.Arm("left").fk(run.q_left[cs.rows]).hand + lay.left_shoulder)
    ol = mp.correction_steps(syn.FakeResult(mode="open-loop"), max_steps=30)
    assert ol.t.size == 30 and np.all(ol.correction == 0)


def test_internal_force_series_uses_the_ground_truth_columns() -> None:
    res = syn.FakeResult()
    t, mag, src = mp.internal_force_series(res)
    held = res.columns["phase"] == 2
    assert src == "internal"
    np.testing.assert_allclose(t, res.columns["t"][held])
    np.testing.assert_allclose(mag, np.linalg.norm(res.columns["internal"][held], axis=1))


def test_import_melarm_needs_neither_matplotlib_nor_meshcat() -> None:
    code = (
        "import sys, melarm, melarm.plot, melarm.viz\n"
        "melarm.plot.workspace_points(melarm.Arm(), 10)\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib'\n"
        "assert 'meshcat' not in sys.modules, 'meshcat'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_missing_matplotlib_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(ImportError, match=r"pip install melarm\[plot\]"):
        mp.torque_vs_sensor([0, 1], [0, 1], [0, 1])


# --------------------------------------------------------------------------
# The figures.


def _png_ok(fig: object, path: Path) -> None:
    from matplotlib.figure import Figure

    assert isinstance(fig, Figure)
    fig.savefig(path, dpi=60)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_figures_are_drawn(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    runs = {m: syn.FakeResult(mode=m) for m in ("secant", "open-loop", "admittance")}
    d = tmp_path / "cli"
    syn.write_run(d)
    t4 = np.linspace(-1, 1, 50)
    th = mp.joint4_theory(melarm.Arm(), t4)
    figs = {
        "fig3": mp.workspace(n=3000),
        "fig5": mp.lowest_elbow(n_swivel=91),
        "fig8": mp.torque_vs_sensor(t4, th, th + 0.1),
        "fig11": mp.correction_path(runs),
        "internal": mp.internal_force(runs),
        "internal_arrays": mp.internal_force({"a": (t4, th), "b": (t4, np.c_[th, th, th])}),
        "overview": mp.transfer_overview(d),
    }
    for name, fig in figs.items():
        _png_ok(fig, tmp_path / f"{name}.png")


def test_workspace_figure_plots_the_given_points(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    pts = mp.workspace_points(melarm.Arm(), 500).wrist
    fig = mp.workspace({"right": pts})
    sag, front = fig.axes
    np.testing.assert_allclose(np.asarray(sag.collections[0].get_offsets(), dtype=float), pts[:, [1, 2]])
    np.testing.assert_allclose(np.asarray(front.collections[0].get_offsets(), dtype=float), pts[:, [0, 2]])
    assert f"{mp.workspace_volume(pts):.3f}" in getattr(fig, "_suptitle").get_text()
    _png_ok(mp.workspace(melarm.Arm("left"), n=500), tmp_path / "left.png")


def test_fig8_title_reports_the_rms(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    fig = mp.torque_vs_sensor([0, 1, 2], [0.0, 1.0, 2.0], [0.0, 1.0, 2.3])
    rms, _ = mp.rms_difference([0.0, 1.0, 2.0], [0.0, 1.0, 2.3])
    assert f"{rms:.3g} N m" in getattr(fig, "_suptitle").get_text()


def test_summary_json_roundtrip(tmp_path: Path) -> None:
    syn.write_run(tmp_path)
    assert mp.load_run(tmp_path).summary == json.loads((tmp_path / "summary.json").read_text())
