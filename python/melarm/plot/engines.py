"""Both engines' internal force on one seed (:func:`internal_force_traces`),
from a :class:`melarm.engines.EngineComparison`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from melarm._run import PHASES
from melarm.plot._style import PHASE_COLORS, figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Each engine's line: colour and dash.
ENGINE_STYLE = {"rapier": ("#1f77b4", "-"), "mujoco": ("#d62728", "--")}


def internal_force_traces(comparison: Any) -> "Figure":
    """The magnitude of the internal force against time on the comparison's
    trace seed, one line per engine, with rapier's phases shaded behind."""
    fig = figure(figsize=(8.0, 3.6), layout="constrained")
    ax = fig.add_subplot()
    traces = comparison.traces
    ref = traces.get("rapier")
    if ref is not None:
        phase = ref["phase"].astype(int)
        t = ref["t"]
        edges = np.flatnonzero(np.diff(phase)) + 1
        starts = np.concatenate([[0], edges])
        ends = np.concatenate([edges, [len(t) - 1]])
        for a, b in zip(starts, ends):
            code = phase[a]
            if 0 <= code < len(PHASE_COLORS):
                ax.axvspan(t[a], t[b], color=PHASE_COLORS[code], lw=0, zorder=0)
                if b > a:
                    ax.text(0.5 * (t[a] + t[b]), 1.01, PHASES[code], transform=ax.get_xaxis_transform(),
                            ha="center", va="bottom", fontsize=8)
    for engine, tr in traces.items():
        color, dash = ENGINE_STYLE.get(engine, ("k", ":"))
        name = "MuJoCo" if engine == "mujoco" else engine
        ax.plot(tr["t"], tr["internal"], color=color, ls=dash, lw=1.2, label=name, zorder=2)
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("internal force |f| (N)")
    ax.set_title(f"The same transfer on two engines, seed {comparison.trace_seed}", fontsize=10, pad=16)
    ax.legend(loc="upper left", frameon=False)
    ax.set_ylim(bottom=0.0)
    return fig
