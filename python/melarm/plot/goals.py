"""Which box goals a transfer accepts (``melarm goals``,
:func:`melarm.goal_map`), as data and as a figure."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np
import numpy.typing as npt

from melarm._melarm import goal_map as _goal_map
from melarm._run import Layout
from melarm.plot._style import GOAL_COLORS, blend, figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["GOAL_COLORS", "goal_map_data", "goal_map"]

#: The default layout's box start and goal (x, y) in R; the goal is at the
#: resting height.
_BOX_START = (0.0, 0.40)
_DEFAULT_GOAL = (0.0, 0.60)
_GOAL_KEYS = ("x", "y", "z", "accepted", "joint", "arm", "reason")


def goal_map_data(
    source: Mapping[str, npt.ArrayLike] | str | os.PathLike[str] | None = None,
    *,
    step: float = 0.05,
) -> dict[str, np.ndarray]:
    """The goal map as a dict of 1-D arrays ``x``, ``y``, ``z`` (float),
    ``accepted`` (bool), ``joint`` (int, 0: none), ``arm`` and ``reason``
    (str).

    ``source`` is ``None`` (computed by :func:`melarm.goal_map` with
    ``step``), the dict :func:`melarm.goal_map` returns (or any mapping
    with at least ``x``, ``y``, ``z`` and ``accepted``), or the path of a
    ``goals.csv`` written by ``melarm goals --out DIR`` (or of ``DIR``).
    """
    if source is None:
        raw: Mapping[str, Any] = _goal_map(step)
    elif isinstance(source, (str, os.PathLike)):
        import csv
        from pathlib import Path

        path = Path(source)
        if path.is_dir():
            path = path / "goals.csv"
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        raw = {
            "x": [float(r["x"]) for r in rows],
            "y": [float(r["y"]) for r in rows],
            "z": [float(r["z"]) for r in rows],
            "accepted": [r["accepted"] in ("1", "true", "True") for r in rows],
            "joint": [int(r["joint"]) if r.get("joint") else 0 for r in rows],
            "arm": [r.get("arm") or "" for r in rows],
            "reason": [r.get("reason") or "" for r in rows],
        }
    else:
        raw = source
    missing = [k for k in ("x", "y", "z", "accepted") if k not in raw]
    if missing:
        raise ValueError(f"goal map data lacks {', '.join(missing)}")
    x = np.asarray(raw["x"], dtype=float).reshape(-1)
    n = x.size
    out: dict[str, np.ndarray] = {
        "x": x,
        "y": np.asarray(raw["y"], dtype=float).reshape(-1),
        "z": np.asarray(raw["z"], dtype=float).reshape(-1),
        "accepted": np.asarray(raw["accepted"], dtype=bool).reshape(-1),
        "joint": np.asarray(raw["joint"], dtype=np.int64).reshape(-1)
        if "joint" in raw
        else np.zeros(n, dtype=np.int64),
        "arm": np.asarray(raw["arm"], dtype=str).reshape(-1) if "arm" in raw else np.full(n, ""),
        "reason": np.asarray(raw["reason"], dtype=str).reshape(-1)
        if "reason" in raw
        else np.where(np.asarray(raw["accepted"], dtype=bool).reshape(-1), "accepted", "refused"),
    }
    for k in _GOAL_KEYS:
        if out[k].shape != (n,):
            raise ValueError(f"goal map arrays differ in length: {k} has {out[k].size}, x has {n}")
    return out


def goal_map(
    source: Mapping[str, npt.ArrayLike] | str | os.PathLike[str] | None = None,
    *,
    step: float = 0.05,
    layout: Layout | None = None,
    columns: int = 4,
) -> "Figure":
    """Which box goals a transfer accepts (``melarm goals``): one top view
    (x-y, robot frame R, metres) per z level of the map; accepted goals
    green, refused ones coloured by the binding joint (pale where the left
    arm binds, grey where no joint is named: out of reach), the box start
    (ring) and the default goal (cross) on the resting level.

    ``source`` as :func:`goal_map_data` (``None``: computed with ``step``).
    The title gives the number accepted and their ranges.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    d = goal_map_data(source, step=step)
    layout = layout or Layout()
    resting = layout.table_top + 0.5 * layout.box_size[2]
    zs = np.unique(np.round(d["z"], 9))
    xs = np.unique(np.round(d["x"], 9))
    ys = np.unique(np.round(d["y"], 9))
    spacing = [np.min(np.diff(v)) for v in (xs, ys) if v.size > 1]
    h = 0.5 * (min(spacing) if spacing else step)
    cols = max(1, min(columns, zs.size))
    rows = max(1, -(-zs.size // cols))
    fig = figure(figsize=(3.2 * cols + 2.6, 3.4 * rows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).reshape(-1)
    colors = np.zeros((d["x"].size, 4))
    for i in range(d["x"].size):
        if d["accepted"][i]:
            colors[i] = blend(GOAL_COLORS["accepted"], 1.0)
        else:
            c = GOAL_COLORS.get(int(d["joint"][i]), GOAL_COLORS["none"])
            colors[i] = blend(c, 0.45 if d["arm"][i] == "left" else 1.0)
    ix = np.searchsorted(xs, np.round(d["x"], 9))
    iy = np.searchsorted(ys, np.round(d["y"], 9))
    for k, ax in enumerate(axes):
        if k >= zs.size:
            ax.set_visible(False)
            continue
        z = zs[k]
        on = np.isclose(d["z"], z)
        img = np.zeros((ys.size, xs.size, 4))
        img[iy[on], ix[on]] = colors[on]
        ax.imshow(
            img,
            origin="lower",
            extent=(xs[0] - h, xs[-1] + h, ys[0] - h, ys[-1] + h),
            interpolation="nearest",
        )
        if abs(z - resting) < 1e-6:
            ax.plot(*_BOX_START, "o", mfc="none", mec="k", ms=9, mew=1.8)
            ax.plot(*_DEFAULT_GOAL, "x", color="k", ms=9, mew=2)
            ax.set_title(f"z = {z:.2f} m (resting on the table)", fontsize=9)
        else:
            ax.set_title(f"z = {z:.2f} m ({1000 * (z - resting):+.0f} mm)", fontsize=9)
        ax.set_xlabel("x right, R (m)", fontsize=8)
        ax.set_ylabel("y forward, R (m)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_aspect("equal")
    handles: list[Any] = [Patch(color=GOAL_COLORS["accepted"], label="accepted")]
    refused = ~d["accepted"]
    for j in range(1, 8):
        if np.any(refused & (d["joint"] == j)):
            handles.append(Patch(color=GOAL_COLORS[j], label=f"refused: joint {j} binds"))
    if np.any(refused & (d["joint"] == 0)):
        handles.append(Patch(color=GOAL_COLORS["none"], label="refused: out of reach"))
    if np.any(refused & (d["arm"] == "left")):
        named = d["joint"][refused & (d["joint"] > 0)]
        first = GOAL_COLORS.get(int(named.min()), GOAL_COLORS["none"]) if named.size else GOAL_COLORS["none"]
        handles.append(Patch(color=blend(first, 0.45), label="pale: the left arm binds"))
    handles += [
        Line2D([], [], marker="o", mfc="none", mec="k", ls="", ms=8, label="box start"),
        Line2D([], [], marker="x", color="k", ls="", ms=8, mew=2, label="default goal"),
    ]
    fig.legend(handles=handles, loc="outside right upper", fontsize=8)
    acc = d["accepted"]
    if acc.any():
        rng = ", ".join(
            f"{a} {d[a][acc].min():.2f} to {d[a][acc].max():.2f}" for a in ("x", "y", "z")
        )
        title = f"Accepted box-centre goals, robot frame R (m): {int(acc.sum())} of {acc.size}; {rng}"
    else:
        title = f"Accepted box-centre goals: none of {acc.size}"
    fig.suptitle(title, fontsize=10)
    return fig
