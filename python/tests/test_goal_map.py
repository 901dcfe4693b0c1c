"""melarm.goal_map: the accepted box goals, as the transfer checks them, and
their picture (melarm.plot.goal_map)."""

from __future__ import annotations

import io
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import melarm
from melarm import plot as mp
from melarm.plot._style import blend

KEYS = ("x", "y", "z", "accepted", "joint", "arm", "reason")


@pytest.fixture(scope="module")
def gm() -> dict[str, np.ndarray]:
    return melarm.goal_map()


def _at(gm: dict[str, np.ndarray], x: float, y: float, z: float) -> int:
    hit = np.flatnonzero(np.isclose(gm["x"], x) & np.isclose(gm["y"], y) & np.isclose(gm["z"], z))
    assert hit.size == 1, (x, y, z)
    return int(hit[0])


def test_default_map_shapes_and_the_default_goal(gm: dict[str, np.ndarray]) -> None:
    assert set(KEYS) <= set(gm)
    n = 17 * 18 * 8
    for k in KEYS:
        assert gm[k].shape == (n,), k
    assert gm["x"].dtype == np.float64 and gm["accepted"].dtype == np.bool_
    assert gm["joint"].dtype == np.int64
    assert gm["z"].min() == pytest.approx(-1.25) and gm["z"].max() == pytest.approx(-0.90)
    assert gm["accepted"][_at(gm, 0.0, 0.6, -1.25)]
    acc = gm["accepted"]
    assert 20 < acc.sum() < 300
    assert np.abs(gm["x"][acc]).max() <= 0.3 and gm["z"][acc].max() <= -1.0
    # Accepted goals name nothing; refused ones name their arm; a joint
    # exactly where a limit or a jump binds.
    assert (gm["joint"][acc] == 0).all() and (gm["arm"][acc] == "").all()
    assert (gm["reason"][acc] == "accepted").all()
    ref = ~acc
    assert np.isin(gm["arm"][ref], ["right", "left"]).all()
    named = np.isin(gm["reason"], ["joint_limit", "branch_jump"])
    assert ((gm["joint"] > 0) == named).all()
    assert ((gm["joint"] >= 0) & (gm["joint"] <= 7)).all()


def test_map_agrees_with_the_transfer_check(gm: dict[str, np.ndarray]) -> None:
    rng = np.random.default_rng(3)
    acc = np.flatnonzero(gm["accepted"])
    ref = np.flatnonzero(~gm["accepted"])
    for i in rng.choice(acc, 6, replace=False):
        goal = [gm["x"][i], gm["y"][i], gm["z"][i]]
        melarm.Transfer(goal=goal)  # accepted: no exception
    for i in rng.choice(ref, 12, replace=False):
        goal = [gm["x"][i], gm["y"][i], gm["z"][i]]
        with pytest.raises(melarm.GoalRefusedError) as info:
            melarm.Transfer(goal=goal)
        assert info.value.arm == gm["arm"][i]


def test_a_goal_far_forward_is_refused() -> None:
    gm = melarm.goal_map(0.05, x_range=(0.0, 0.0), y_range=(0.6, 1.2), z_range=(-1.25, -1.25))
    assert gm["y"].size == 13
    i = int(np.argmin(np.abs(gm["y"] - 1.2)))
    assert gm["y"][i] == pytest.approx(1.2)
    assert not gm["accepted"][i] and gm["arm"][i] in ("right", "left")
    assert gm["accepted"][0]


@pytest.mark.parametrize("step", [0.0, -0.1, float("nan"), 1e-4])
def test_bad_steps_are_refused(step: float) -> None:
    with pytest.raises(melarm.InvalidParameterError):
        melarm.goal_map(step)
    with pytest.raises(ValueError):
        melarm.goal_map(step)


def test_goal_map_releases_the_gil() -> None:
    t0 = time.perf_counter()
    melarm.goal_map(0.025)
    call = time.perf_counter() - t0
    ticks: list[float] = []
    done = threading.Event()

    def work() -> None:
        melarm.goal_map(0.025)
        done.set()

    th = threading.Thread(target=work)
    th.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
        time.sleep(0.0005)
    th.join()
    assert len(ticks) > 3, (len(ticks), call)
    assert np.diff(ticks).max() < 0.6 * call, (np.diff(ticks).max(), call)


def test_cli_csv_is_the_same_map(tmp_path: Path, gm: dict[str, np.ndarray]) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "melarm", "goals", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{int(gm['accepted'].sum())} of {gm['x'].size} goals accepted" in r.stdout
    d = mp.goal_map_data(tmp_path)
    for k in ("x", "y", "z"):
        np.testing.assert_allclose(d[k], gm[k], atol=1e-4)
    for k in ("accepted", "joint", "arm", "reason"):
        np.testing.assert_array_equal(d[k], gm[k], err_msg=k)
    assert (tmp_path / "goals.svg").stat().st_size > 50_000


def test_plot_goal_map_draws_one_panel_per_level(gm: dict[str, np.ndarray]) -> None:
    pytest.importorskip("matplotlib")
    fig = mp.goal_map(gm)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 8
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "accepted" in labels and "default goal" in labels
    assert any(lab.startswith("refused: joint") for lab in labels)
    assert "robot frame R" in fig._suptitle.get_text()  # type: ignore[union-attr]
    # The resting level shows the accepted (green) cells.
    img = visible[0].get_images()[0].get_array()
    rgb = blend(mp.GOAL_COLORS["accepted"], 1.0)[:3]
    green = np.all(np.isclose(img[..., :3], rgb), axis=-1)
    assert green.sum() == int((gm["accepted"] & np.isclose(gm["z"], -1.25)).sum())
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=50)
    assert buf.tell() > 10_000
    with pytest.raises(ValueError, match="lacks"):
        mp.goal_map_data({"x": [0.0]})
