"""A campaign's results (:mod:`melarm.campaign`) against one of its
parameters, per slave law."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Mapping

import numpy as np
import numpy.typing as npt

from melarm.plot._style import figure, law_color

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["campaign"]


def campaign(
    table: Mapping[str, npt.ArrayLike] | str | os.PathLike[str],
    parameter: str | None = None,
    *,
    bins: int = 5,
) -> "Figure":
    """A campaign's results (:func:`melarm.campaign.run` or
    :func:`melarm.campaign.load`, or its directory): each law's success
    rate (top) and internal-force RMS over its successful runs (bottom:
    median, with a bar from the first to the third quartile) against
    ``parameter``.

    ``parameter`` is a column of the table (default: the first column
    other than ``slave`` whose values vary). A column with more than
    ``bins`` distinct numbers is cut into ``bins`` equal bins, drawn at
    their centres.

    Raises:
        ValueError: ``parameter`` is not a column, or nothing varies.
    """
    from melarm.campaign import load

    t = load(table) if isinstance(table, (str, os.PathLike)) else table
    cols = {k: np.asarray(v) for k, v in t.items()}
    n = len(cols["index"])
    laws = cols["slave"] if "slave" in cols else np.full(n, "secant")
    skip = {"id", "index", "seed", "command", "error", "refused", "wall_time_s", "slave"}
    from melarm.campaign import SUMMARY_COLUMNS

    candidates = [
        k for k, v in cols.items() if k not in skip and k not in SUMMARY_COLUMNS and len(np.unique(v)) > 1
    ]
    if parameter is None:
        if not candidates:
            raise ValueError("nothing but the law varies in this campaign; pass parameter=")
        parameter = candidates[0]
    if parameter not in cols:
        raise ValueError(f"parameter must be a column of the table, got {parameter!r}")
    x = cols[parameter].astype(float)
    values = np.unique(x[np.isfinite(x)])
    if values.size > bins:
        edges = np.linspace(values[0], values[-1], bins + 1)
        k = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
        x = 0.5 * (edges[k] + edges[k + 1])
        values = np.unique(x)
    fig = figure(figsize=(6.4, 6.4), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    ok = cols["success"].astype(bool)
    rms = cols["internal_force_rms_n"].astype(float)
    # A run refused before it started is no failure of its law: it is in
    # no rate.
    ran = ~cols["refused"].astype(bool) if "refused" in cols else np.ones(n, dtype=bool)
    for law in dict.fromkeys(laws.tolist()):
        mine = (laws == law) & ran
        rate, q = [], []
        for v in values:
            at = mine & (x == v)
            rate.append(ok[at].mean() if at.any() else np.nan)
            good = rms[at & ok]
            good = good[np.isfinite(good)]
            q.append(np.percentile(good, [25, 50, 75]) if good.size else [np.nan] * 3)
        qa = np.array(q, dtype=float).reshape(-1, 3)
        color = law_color(str(law), "#333333")
        top.plot(values, rate, "o-", color=color, label=str(law))
        bottom.errorbar(
            values,
            qa[:, 1],
            yerr=[qa[:, 1] - qa[:, 0], qa[:, 2] - qa[:, 1]],
            fmt="o-",
            color=color,
            capsize=3,
            label=str(law),
        )
    top.set_ylim(-0.03, 1.03)
    top.set_ylabel("successful runs (fraction)")
    top.set_title(f"{n} runs: success rate and internal force against {parameter}")
    top.legend(fontsize=8)
    bottom.set_ylabel("internal force RMS, successful runs (N)")
    bottom.set_xlabel(parameter)
    return fig
