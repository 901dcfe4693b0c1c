"""The figures' colours, from the one palette (:func:`melarm.palette`, the
same as the command line's SVG figures), and what every figure shares: a
matplotlib Figure without pyplot and the phases shaded behind a run."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Union

import numpy as np
import numpy.typing as npt

from melarm._melarm import palette
from melarm._run import PHASES, Run

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

_F64 = npt.NDArray[np.float64]
#: What the drawing functions take as a run (see :func:`melarm.plot.load_run`).
RunLike = Union[Run, str, Any]

PALETTE: dict[str, str] = palette()
#: The right arm's colour (the master), in plots and in the 3D viewer.
RIGHT_COLOR: str = PALETTE["right"]
#: The left arm's colour (the slave).
LEFT_COLOR: str = PALETTE["left"]
#: The background shade of each phase, in the order of :data:`PHASES`.
PHASE_COLORS: tuple[str, ...] = tuple(PALETTE.get(f"phase.{k}", "#ffffff") for k in range(len(PHASES)))
#: Colours of the goal map: ``"accepted"``, ``"none"`` (refused, no joint
#: named: out of reach) and the binding joints 1-7 (as ``melarm goals``).
GOAL_COLORS: dict[Any, str] = {
    "accepted": PALETTE["goal.accepted"],
    "none": PALETTE["goal.no_joint"],
    **{j: PALETTE[f"joint.{j}"] for j in range(1, 8)},
}


def law_color(law: str, default: str) -> str:
    """The colour of a slave law by its name (``"secant"``, ``"open-loop"``,
    ...), ``default`` for a name the palette has no colour for."""
    return PALETTE.get(f"law.{law}", default)


def target_color(k: int) -> str:
    """The colour of Fig 5's ``k``-th target (matplotlib's cycle past the
    palette's)."""
    return PALETTE.get(f"target.{k}", f"C{k}")


def side_color(side: str) -> str:
    """The colour of an arm by its side."""
    return RIGHT_COLOR if side == "right" else LEFT_COLOR


def figure(**kw: Any) -> "Figure":
    """A new matplotlib Figure (no pyplot), or a clear ImportError."""
    try:
        from matplotlib.figure import Figure
    except ImportError as e:  # pragma: no cover - exercised without matplotlib
        raise ImportError(
            "melarm.plot needs matplotlib; install it with: pip install melarm[plot]"
        ) from e
    return Figure(**kw)


def shade_phases(ax: "Axes", r: Run, label: bool) -> None:
    """The run's phases as background bands on ``ax`` (named above the
    axes when ``label``)."""
    for name, t0, t1 in r.phase_spans():
        code = r.phase_names.index(name) if name in r.phase_names else -1
        color = PHASE_COLORS[code] if 0 <= code < len(PHASE_COLORS) else "#ffffff"
        ax.axvspan(t0, t1, color=color, lw=0, zorder=0)
        if label and t1 > t0:
            ax.text(0.5 * (t0 + t1), 1.01, name, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8)


def blend(color: str, alpha: float) -> tuple[float, float, float, float]:
    """``color`` at ``alpha`` over white, opaque."""
    from matplotlib.colors import to_rgb

    r, g, b = to_rgb(color)
    return (1 - alpha + alpha * r, 1 - alpha + alpha * g, 1 - alpha + alpha * b, 1.0)
