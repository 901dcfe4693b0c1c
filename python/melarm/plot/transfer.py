"""A transfer's plots: the overview of a run, the internal force by slave
law and the slave's correction path (Fig 11), from a
:class:`~melarm.TransferResult`, a ``melarm transfer --out DIR`` folder or
arrays (:func:`melarm.plot.load_run`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from melarm._melarm import Arm
from melarm._run import Layout, Run, load_run
from melarm.plot._style import (
    LEFT_COLOR,
    RIGHT_COLOR,
    RunLike,
    figure,
    law_color,
    shade_phases,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "CorrectionSteps",
    "correction_steps",
    "correction_path",
    "internal_force_series",
    "internal_force",
    "transfer_overview",
]

_F64 = npt.NDArray[np.float64]


# --------------------------------------------------------------------------
# Fig 11: the correction path.


@dataclass
class CorrectionSteps:
    """The slave's transfer, one entry per step.

    ``hand`` is the slave hand (FK of q_left) in R: the point it actually
    aims at, since the posture tracks the command; ``correction`` the
    slave's accumulated correction (m); ``force`` its estimated force (N).
    Steps are the transfer-phase rows where the correction changes, or
    (when it never does, as under ``open-loop``) ``max_steps`` evenly
    spaced transfer rows.
    """

    mode: str
    t: _F64
    rows: npt.NDArray[np.int64]
    hand: _F64
    correction: _F64
    force: _F64

    @property
    def force_norm(self) -> _F64:
        """``|force|`` per step (N)."""
        return np.asarray(np.linalg.norm(self.force, axis=-1))


def correction_steps(run: RunLike, *, max_steps: int = 80, layout: Layout | None = None) -> CorrectionSteps:
    """The data of Fig 11 for one run (see :class:`CorrectionSteps`)."""
    r = load_run(run)
    layout = layout or r.layout
    rows = np.flatnonzero(r.in_phase("transfer"))
    if rows.size == 0:
        rows = np.arange(len(r))
    if rows.size:
        d = np.linalg.norm(np.diff(r.correction[rows], axis=0), axis=-1)
        changed = rows[1:][d > 0]
        if changed.size >= 2:
            rows = changed
        if rows.size > max_steps:
            rows = rows[np.unique(np.linspace(0, rows.size - 1, max_steps).round().astype(int))]
    hand = Arm("left").fk(r.q_left[rows]).hand + layout.left_shoulder if rows.size else np.zeros((0, 3))
    return CorrectionSteps(
        mode=r.mode or "run",
        t=r.t[rows],
        rows=rows.astype(np.int64),
        hand=np.asarray(hand),
        correction=r.correction[rows],
        force=r.force_est[rows],
    )


def _runs_by_mode(runs: RunLike | Mapping[str, RunLike] | Sequence[RunLike]) -> dict[str, Run]:
    if isinstance(runs, Mapping) and not ("log" in runs and "summary" in runs):
        return {str(k): load_run(v) for k, v in runs.items()}
    if isinstance(runs, (list, tuple)):
        out: dict[str, Run] = {}
        for i, v in enumerate(runs):
            r = load_run(v)
            out[r.mode or f"run {i + 1}"] = r
        return out
    r = load_run(runs)
    return {r.mode or "run": r}


def correction_path(runs: RunLike | Mapping[str, RunLike] | Sequence[RunLike], *, max_steps: int = 80) -> "Figure":
    """Fig 11: per slave mode (one column each; ``runs`` maps mode to a
    run, or is one run or a list of runs named by their summaries), the
    slave's aiming points relative to its nominal (uncorrected) path in the
    x-z plane, i.e. the correction path, with the measured force at each
    step drawn as an arrow; the correction per step; and the measured
    force per step (components and magnitude)."""
    by_mode = _runs_by_mode(runs)
    fig = figure(figsize=(4.2 * max(1, len(by_mode)), 9), layout="constrained")
    axes = fig.subplots(3, len(by_mode), squeeze=False)
    for j, (mode, r) in enumerate(by_mode.items()):
        cs = correction_steps(r, max_steps=max_steps)
        color = law_color(mode, f"C{j}")
        ax_p, ax_c, ax_f = axes[:, j]
        k = np.arange(cs.t.size)
        if cs.t.size:
            cx, cz = 1000 * cs.correction[:, 0], 1000 * cs.correction[:, 2]
            ax_p.plot(cx, cz, ".-", color=color, ms=5, lw=0.8, label="aiming point − nominal")
            fxz = np.hypot(cs.force[:, 0], cs.force[:, 2])
            span = max(float(np.ptp(cx)), float(np.ptp(cz)), 1.0)
            ref = float(np.percentile(fxz, 90)) if fxz.size else 0.0
            per_mm = ref / (0.2 * span) if ref > 0 else 1.0  # N per mm of arrow
            ax_p.quiver(cx, cz, cs.force[:, 0], cs.force[:, 2], angles="xy", scale_units="xy",
                        scale=per_mm, color="k", width=0.004,
                        label=f"measured force (x, z), {per_mm:.3g} N per mm")
            ax_p.plot(cx[0], cz[0], "o", color=color, mec="k", ms=8)
            # At least the arrows' reference length around the points (an
            # open-loop run's points all sit at 0).
            half = 0.65 * span
            mx, mz = 0.5 * float(cx.min() + cx.max()), 0.5 * float(cz.min() + cz.max())
            ax_p.set_xlim(mx - half, mx + half)
            ax_p.set_ylim(mz - half, mz + half)
        ax_p.set(xlabel="x: grip axis (mm)", ylabel="z: up (mm)",
                 title=f"{mode}: aim − nominal path (x–z)")
        ax_p.legend(fontsize=7)
        for i, lab in enumerate("xyz"):
            ax_c.plot(k, 1000 * cs.correction[:, i], label=f"correction {lab}", color=f"C{i}")
            ax_f.plot(k, cs.force[:, i], label=f"F {lab}", color=f"C{i}", lw=0.8)
        ax_f.plot(k, cs.force_norm, color="k", lw=1.8, label="|F|")
        ax_c.set(xlabel="step", ylabel="correction (mm)", title="correction per step")
        ax_f.set(xlabel="step", ylabel="estimated force (N)", title="measured force per step")
        for ax in (ax_p, ax_c, ax_f):
            ax.grid(True, lw=0.3)
        ax_c.legend(fontsize=7)
        ax_f.legend(fontsize=7)
    fig.suptitle("Fig 11 — the slave's correction path")
    return fig


# --------------------------------------------------------------------------
# Internal force.


def internal_force_series(run: RunLike, *, phase: str | None = "transfer") -> tuple[_F64, _F64, str]:
    """``(t, |f|, source)`` of a run's internal force over the rows of
    ``phase`` (all rows if ``None`` or if that phase never occurs).

    ``source`` says what the magnitude is: ``"internal"`` (the log's
    ground-truth ``internal_x``, ``internal_y``, ``internal_z``,
    ``(f_r - f_l) / 2``) or, for a log without them, ``"force_est"``: the
    slave's estimated force, a proxy."""
    r = load_run(run)
    mask = r.in_phase(phase) if phase else np.ones(len(r), dtype=bool)
    if not mask.any():
        mask = np.ones(len(r), dtype=bool)
    if r.internal is not None:
        mag, src = np.linalg.norm(r.internal, axis=-1), "internal"
    else:
        mag, src = np.linalg.norm(r.force_est, axis=-1), "force_est"
    return r.t[mask], np.asarray(mag[mask], dtype=float), src


def internal_force(
    runs: RunLike | Mapping[str, RunLike | tuple[npt.ArrayLike, npt.ArrayLike]] | Sequence[RunLike],
    *,
    phase: str | None = "transfer",
) -> "Figure":
    """The internal force's magnitude over time, one line per slave mode.

    ``runs`` maps a mode to a run (see :func:`load_run`) or to a
    ``(t, force)`` pair of arrays (``force`` either ``(N,)`` magnitudes or
    ``(N, 3)`` vectors); it may also be one run or a list of runs. The
    legend gives each line's RMS and peak."""
    if isinstance(runs, Mapping) and not ("log" in runs and "summary" in runs):
        items = list(runs.items())
    else:
        items = list(_runs_by_mode(runs).items())
    fig = figure(figsize=(9, 4.5), layout="constrained")
    ax = fig.subplots()
    sources = set()
    for j, (mode, v) in enumerate(items):
        if isinstance(v, tuple) and len(v) == 2:
            t = np.asarray(v[0], dtype=float)
            f = np.asarray(v[1], dtype=float)
            mag = np.linalg.norm(f, axis=-1) if f.ndim == 2 else np.abs(f)
            src = "arrays"
        else:
            t, mag, src = internal_force_series(v, phase=phase)
        sources.add(src)
        rms = float(np.sqrt(np.mean(mag**2))) if mag.size else float("nan")
        peak = float(mag.max()) if mag.size else float("nan")
        ax.plot(t, mag, color=law_color(str(mode), f"C{j}"), lw=1.2,
                label=f"{mode}: RMS {rms:.1f} N, peak {peak:.1f} N")
    what = "internal force |(f_r − f_l)/2|" if sources <= {"internal", "arrays"} else (
        "force magnitude (" + ", ".join(sorted(sources)) + ")"
    )
    ax.set(xlabel="t (s)", ylabel=f"{what} (N)", title=f"{what} over the {phase or 'whole'} phase, by slave mode")
    ax.grid(True, lw=0.3)
    ax.legend()
    return fig


# --------------------------------------------------------------------------
# Transfer overview.


def transfer_overview(run: RunLike) -> "Figure":
    """A transfer at a glance: both arms' joint angles (degrees), the
    slave's estimated force (the axis scaled to the transfer and place
    phases) and the box centre's displacement from its start (mm, robot
    frame) over time, with the phases shaded and named."""
    r = load_run(run)
    fig = figure(figsize=(10, 10), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    ax_r, ax_l, ax_f, ax_b = axes
    for i in range(7):
        ax_r.plot(r.t, np.degrees(r.q_right[:, i]), lw=1, label=f"q{i + 1}")
        ax_l.plot(r.t, np.degrees(r.q_left[:, i]), lw=1, label=f"q{i + 1}")
    ax_r.set_ylabel("right (master) joints (deg)", color=RIGHT_COLOR)
    ax_l.set_ylabel("left (slave) joints (deg)", color=LEFT_COLOR)
    ax_r.legend(ncol=7, fontsize=7, loc="upper left")
    box0 = r.box_pos[0] if len(r) else np.zeros(3)
    for i, lab in enumerate("xyz"):
        ax_f.plot(r.t, r.force_est[:, i], lw=0.8, label=f"F {lab}")
        ax_b.plot(r.t, 1000 * (r.box_pos[:, i] - box0[i]), lw=1.2, label=f"box {lab}")
    fnorm = np.linalg.norm(r.force_est, axis=-1)
    ax_f.plot(r.t, fnorm, "k", lw=1.2, label="|F|")
    held = r.in_phase("transfer") | r.in_phase("place")
    if held.any() and np.isfinite(fnorm[held]).all():
        # Scale to the held phases: start-up transients would flatten the plot.
        top = 1.15 * float(fnorm[held].max()) + 1e-9
        ax_f.set_ylim(-top, top)
    ax_f.set_ylabel("slave's estimated force (N)")
    ax_b.set_ylabel("box centre − start (mm)")
    ax_b.set_xlabel("t (s)")
    ax_f.legend(ncol=4, fontsize=7, loc="upper left")
    ax_b.legend(ncol=3, fontsize=7, loc="upper left")
    for i, ax in enumerate(axes):
        shade_phases(ax, r, label=i == 0)
        ax.grid(True, lw=0.3)
    s = r.summary
    bits = [f"slave {r.mode}" if r.mode else ""]
    if "success" in s:
        bits.append("success" if s["success"] else f"failed: {s.get('failure_reason')}")
    if "box_goal_error_m" in s:
        bits.append(f"goal error {1000 * float(s['box_goal_error_m']):.1f} mm")
    if "internal_force_rms_n" in s:
        bits.append(f"internal force RMS {float(s['internal_force_rms_n']):.1f} N")
    fig.suptitle("Transfer overview — " + ", ".join(b for b in bits if b))
    return fig
