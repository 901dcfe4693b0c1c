"""Both engines' internal force on one seed (:func:`internal_force_traces`),
from a :class:`melarm.engines.EngineComparison`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from melarm.plot._style import figure, shade_phases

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
    ref = comparison.runs.get("rapier")
    if ref is not None:
        shade_phases(ax, ref, label=True)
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
