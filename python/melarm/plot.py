"""The paper's figures and a transfer's plots, drawn with matplotlib.

Needs the optional extra ``pip install melarm[plot]`` (matplotlib); nothing
here is imported by ``import melarm``. Every drawing function returns a
:class:`matplotlib.figure.Figure` (created without pyplot, so it displays
in a notebook and saves with ``fig.savefig(...)`` without touching pyplot's
global state). The data behind each figure come from separate functions
that need only numpy, so they can be checked or written to CSV:

==========================  ==========================================
figure                      data
==========================  ==========================================
:func:`workspace` (Fig 3)   :func:`workspace_points`, :func:`workspace_volume`
:func:`lowest_elbow` (Fig 5) :func:`elbow_circle`
:func:`torque_vs_sensor` (8) :func:`joint4_theory`, :func:`rms_difference`
:func:`correction_path` (11) :func:`correction_steps`
:func:`internal_force`      :func:`internal_force_series`
:func:`transfer_overview`   :func:`load_run`
:func:`goal_map`            :func:`goal_map_data` (:func:`melarm.goal_map`)
==========================  ==========================================

Frames: the robot frame R has its origin midway between the shoulders, x to
the robot's right, y forward, z up; the right shoulder is at ``+s/2`` and the
left at ``-s/2`` along x (:class:`Layout`, ``s = 0.8`` m by default).

Example::

    import melarm, melarm.plot as mp
    run = mp.load_run("out")             # melarm transfer --out out
    mp.transfer_overview(run).savefig("overview.png")
    mp.workspace().savefig("fig3.png")
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping, Sequence, Union

import numpy as np
import numpy.typing as npt

from melarm._melarm import Arm, JointLimitError, MelarmError
from melarm._melarm import goal_map as _goal_map
from melarm._run import PHASES, Layout, Run, load_run, rpy_to_matrix

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "RIGHT_COLOR",
    "LEFT_COLOR",
    "Layout",
    "Run",
    "load_run",
    "rpy_to_matrix",
    "WorkspacePoints",
    "workspace_points",
    "workspace_volume",
    "workspace",
    "ElbowCircle",
    "elbow_circle",
    "lowest_elbow",
    "joint4_theory",
    "rms_difference",
    "torque_vs_sensor",
    "CorrectionSteps",
    "correction_steps",
    "correction_path",
    "internal_force_series",
    "internal_force",
    "transfer_overview",
    "goal_map_data",
    "goal_map",
    "campaign",
    "GOAL_COLORS",
    "PHASES",
]

#: The right arm's colour (orange-red), in plots and in the 3D viewer.
RIGHT_COLOR = "#e4572e"
#: The left arm's colour (blue).
LEFT_COLOR = "#2e86de"
_MODE_COLORS = {"secant": "#2ca02c", "open-loop": "#7f7f7f", "open_loop": "#7f7f7f", "admittance": "#9467bd"}
_PHASE_COLORS = ("#f0f0f0", "#fff4d6", "#e3f2e1", "#e1ecf7", "#f3e1f0", "#ffffff")

_F64 = npt.NDArray[np.float64]
RunLike = Union[Run, str, Any]


def _figure(**kw: Any) -> "Figure":
    """A new matplotlib Figure (no pyplot), or a clear ImportError."""
    try:
        from matplotlib.figure import Figure
    except ImportError as e:  # pragma: no cover - exercised without matplotlib
        raise ImportError(
            "melarm.plot needs matplotlib; install it with: pip install melarm[plot]"
        ) from e
    return Figure(**kw)


def _side_color(side: str) -> str:
    return RIGHT_COLOR if side == "right" else LEFT_COLOR


def _shoulder(side: str, layout: Layout) -> _F64:
    return layout.right_shoulder if side == "right" else layout.left_shoulder


def _pad7(q4: npt.ArrayLike) -> _F64:
    q = np.asarray(q4, dtype=float)
    out = np.zeros(q.shape[:-1] + (7,))
    out[..., : q.shape[-1]] = q
    return out


# --------------------------------------------------------------------------
# Fig 3: working space.


@dataclass
class WorkspacePoints:
    """Sampled postures within the limits and their wrist points.

    ``wrist = arm.fk(q).wrist + origin``: ``origin`` is the arm's shoulder
    in the plotting frame (R), zero for the arm's own shoulder frame.
    """

    side: str
    q: _F64
    wrist: _F64
    origin: _F64


def workspace_points(
    arm: Arm, n: int = 20_000, *, seed: int = 0, origin: npt.ArrayLike | None = None
) -> WorkspacePoints:
    """Sample ``n`` postures uniformly within the arm's joint limits
    (Table 1's, or ±pi where the arm has none) and return their wrist
    points (FK, batched), shifted by ``origin`` (default: none)."""
    rng = np.random.default_rng(seed)
    lim = arm.limits
    if lim is None:
        lim = np.tile([-np.pi, np.pi], (7, 1))
    lo, hi = lim[:, 0], lim[:, 1]
    q = lo + (hi - lo) * rng.random((n, 7))
    org = np.zeros(3) if origin is None else np.asarray(origin, dtype=float).reshape(3)
    wrist = arm.fk(q).wrist + org
    return WorkspacePoints(side=arm.side, q=q, wrist=wrist, origin=org)


def workspace_volume(points: npt.ArrayLike, voxel: float = 0.02) -> float:
    """An estimate of the volume (m^3) a point cloud fills: the number of
    occupied ``voxel``-sized cubes times their volume (converges from below
    as the sampling gets denser)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if p.shape[0] == 0:
        return 0.0
    cells = np.unique(np.floor(p / voxel).astype(np.int64), axis=0)
    return float(cells.shape[0] * voxel**3)


def workspace(
    arm_or_points: Arm | Sequence[Arm] | Mapping[str, npt.ArrayLike] | npt.ArrayLike | None = None,
    *,
    n: int = 20_000,
    layout: Layout | None = None,
    seed: int = 0,
    voxel: float = 0.02,
) -> "Figure":
    """Fig 3: the wrist's reachable region, sagittal (y-z) and front (x-z)
    views, in the robot frame R.

    ``arm_or_points`` is ``None`` (both Table 1 arms, each at its shoulder
    of ``layout``), an :class:`~melarm.Arm` or a sequence of them (each
    placed at its side's shoulder), a mapping ``label -> (N, 3)`` points
    already in R, or one ``(N, 3)`` array. Arms are sampled with
    :func:`workspace_points` (``n`` postures each, within the limits). The
    titles give the reachable volume from :func:`workspace_volume`.
    """
    layout = layout or Layout()
    clouds: list[tuple[str, _F64, str]] = []
    if arm_or_points is None:
        arm_or_points = [Arm("right"), Arm("left")]
    if isinstance(arm_or_points, Arm):
        arm_or_points = [arm_or_points]
    if isinstance(arm_or_points, Mapping):
        for i, (label, pts) in enumerate(arm_or_points.items()):
            color = _side_color(str(label)) if str(label) in ("right", "left") else f"C{i}"
            clouds.append((str(label), np.asarray(pts, dtype=float).reshape(-1, 3), color))
    elif isinstance(arm_or_points, Sequence) and all(isinstance(a, Arm) for a in arm_or_points):
        for a in arm_or_points:
            assert isinstance(a, Arm)
            wp = workspace_points(a, n, seed=seed, origin=_shoulder(a.side, layout))
            clouds.append((f"{a.side} arm", wp.wrist, _side_color(a.side)))
    else:
        clouds.append(("wrist", np.asarray(arm_or_points, dtype=float).reshape(-1, 3), "C0"))

    fig = _figure(figsize=(10, 5.2), layout="constrained")
    ax_s, ax_f = fig.subplots(1, 2)
    vols = []
    for label, pts, color in clouds:
        vol = workspace_volume(pts, voxel)
        vols.append(f"{label} {vol:.3f} m³")
        kw = dict(s=1.0, alpha=0.25, color=color, rasterized=True, linewidths=0)
        ax_s.scatter(pts[:, 1], pts[:, 2], label=label, **kw)
        ax_f.scatter(pts[:, 0], pts[:, 2], label=label, **kw)
    for side in ("right", "left"):
        s = _shoulder(side, layout)
        ax_f.plot(s[0], s[2], "o", color=_side_color(side), mec="k", ms=8)
    ax_s.plot(0, 0, "o", color="k", ms=6)
    y0, y1 = layout.table_y
    hw = layout.table_half_width
    ax_s.plot([y0, y1], [layout.table_top] * 2, color="0.45", lw=3, label="table top")
    ax_f.plot([-hw, hw], [layout.table_top] * 2, color="0.45", lw=3)
    ax_s.set(xlabel="y forward (m)", ylabel="z up (m)", title="sagittal view (y–z)", aspect="equal")
    ax_f.set(xlabel="x to the robot's right (m)", ylabel="z up (m)", title="front view (x–z)", aspect="equal")
    for ax in (ax_s, ax_f):
        ax.grid(True, lw=0.3)
    leg = ax_s.legend(loc="upper right", markerscale=8, fontsize=8)
    for h in leg.legend_handles:
        if h is not None and hasattr(h, "set_alpha"):
            h.set_alpha(1.0)
    fig.suptitle("Fig 3 — wrist working space within Table 1's limits; volume: " + ", ".join(vols))
    return fig


# --------------------------------------------------------------------------
# Fig 5: lowest elbow.


@dataclass
class ElbowCircle:
    """The elbow circle of one wrist target (arm's shoulder frame).

    ``elbows[i]`` is the elbow at swivel ``swivel[i]`` (``arm.ik_wrist``
    without limits), ``feasible[i]`` whether those t1..t4 are within the
    limits. ``lowest_*`` is swivel 0, the paper's lowest elbow;
    ``feasible_*`` is ``ik_wrist(..., swivel="lowest-feasible")``, ``None``
    where no posture is within the limits.
    """

    wrist: _F64
    swivel: _F64
    q: _F64
    elbows: _F64
    feasible: npt.NDArray[np.bool_]
    lowest_q: _F64
    lowest_elbow: _F64
    lowest_is_feasible: bool
    feasible_q: _F64 | None
    feasible_elbow: _F64 | None


def elbow_circle(arm: Arm, wrist: npt.ArrayLike, n_swivel: int = 361) -> ElbowCircle:
    """The elbow circle, lowest elbow and lowest feasible elbow for one
    wrist target (in the arm's shoulder frame, metres).

    Raises:
        melarm.UnreachableError: the wrist is out of reach.
    """
    w = np.asarray(wrist, dtype=float).reshape(3)
    free = arm.without_limits()
    swivel = np.linspace(-np.pi, np.pi, n_swivel)
    q4 = np.stack([free.ik_wrist(w, swivel=float(s)) for s in swivel])
    q = _pad7(q4)
    elbows = arm.fk(q).elbow
    feasible = np.asarray(arm.within_limits(q), dtype=bool)
    lq = _pad7(free.ik_wrist(w, swivel=0.0))
    low_elbow = arm.fk(lq).elbow
    fq: _F64 | None
    try:
        fq = _pad7(arm.ik_wrist(w, swivel="lowest-feasible"))
        f_elbow: _F64 | None = arm.fk(fq).elbow
    except JointLimitError:
        fq, f_elbow = None, None
    return ElbowCircle(
        wrist=w,
        swivel=swivel,
        q=q,
        elbows=elbows,
        feasible=feasible,
        lowest_q=lq,
        lowest_elbow=low_elbow,
        lowest_is_feasible=bool(arm.within_limits(lq)),
        feasible_q=fq,
        feasible_elbow=f_elbow,
    )


def lowest_elbow(
    arm: Arm | None = None,
    wrists: npt.ArrayLike | None = None,
    *,
    n_swivel: int = 361,
) -> "Figure":
    """Fig 5: for each wrist target (``(k, 3)``, the arm's shoulder frame;
    default: three targets in front of and below the right shoulder), the
    elbow circle (solid where t1..t4 are within the limits, dotted where
    not), the lowest elbow (star) and, where the lowest violates a limit,
    the lowest feasible elbow (square), with the arm drawn in both
    postures. Front (x-z) and sagittal (y-z) views."""
    arm = arm or Arm("right")
    if wrists is None:
        wrists = [[0.25, 0.45, -0.95], [0.75, -0.02, -0.72], [-0.54, 0.01, -1.01]]
    W = np.asarray(wrists, dtype=float).reshape(-1, 3)
    fig = _figure(figsize=(10, 5.2), layout="constrained")
    ax_f, ax_s = fig.subplots(1, 2)
    lines = []
    for i, w in enumerate(W):
        c = elbow_circle(arm, w, n_swivel)
        color = f"C{i}"
        for ax, (a, b) in ((ax_f, (0, 2)), (ax_s, (1, 2))):
            ok = np.where(c.feasible, 1.0, np.nan)
            bad = np.where(c.feasible, np.nan, 1.0)
            ax.plot(c.elbows[:, a] * ok, c.elbows[:, b] * ok, "-", color=color, lw=1.8)
            ax.plot(c.elbows[:, a] * bad, c.elbows[:, b] * bad, ":", color=color, lw=1.2)
            ax.plot(*_links(arm, c.lowest_q, (a, b)), "-", color=color, lw=0.8, alpha=0.6)
            ax.plot(c.lowest_elbow[a], c.lowest_elbow[b], "*", color=color, ms=13, mec="k")
            ax.plot(w[a], w[b], "x", color=color, ms=9, mew=2)
            if not c.lowest_is_feasible and c.feasible_elbow is not None and c.feasible_q is not None:
                ax.plot(*_links(arm, c.feasible_q, (a, b)), "--", color=color, lw=1.0)
                ax.plot(c.feasible_elbow[a], c.feasible_elbow[b], "s", color=color, ms=8, mec="k")
        tag = "feasible" if c.lowest_is_feasible else (
            "violates a limit; lowest feasible shown" if c.feasible_elbow is not None else "no feasible elbow"
        )
        lines.append(f"wrist {i + 1} ({w[0]:+.2f}, {w[1]:+.2f}, {w[2]:+.2f}) m: lowest elbow {tag}")
    for ax in (ax_f, ax_s):
        ax.plot(0, 0, "ko", ms=6)
        ax.grid(True, lw=0.3)
        ax.set_aspect("equal")
    ax_f.set(xlabel="x (m)", ylabel="z (m)", title="front view (x–z)")
    ax_s.set(xlabel="y (m)", ylabel="z (m)", title="sagittal view (y–z)")
    from matplotlib.lines import Line2D

    ax_s.legend(
        handles=[
            Line2D([], [], color="k", lw=1.8, label="elbow circle, within limits"),
            Line2D([], [], color="k", ls=":", label="elbow circle, violates a limit"),
            Line2D([], [], color="k", marker="*", ls="", ms=11, label="lowest elbow"),
            Line2D([], [], color="k", marker="s", ls="", label="lowest feasible elbow"),
            Line2D([], [], color="k", marker="x", ls="", label="wrist target"),
        ],
        fontsize=8,
        loc="lower right",
    )
    fig.suptitle(f"Fig 5 — lowest elbow ({arm.side} arm, shoulder frame)\n" + "\n".join(lines), fontsize=9)
    return fig


def _links(arm: Arm, q: _F64, axes: tuple[int, int]) -> tuple[_F64, _F64]:
    p = arm.fk(q)
    pts = np.stack([np.zeros(3), p.elbow, p.wrist])
    return pts[:, axes[0]], pts[:, axes[1]]


# --------------------------------------------------------------------------
# Fig 8: theory against the sensor.


def joint4_theory(arm: Arm, t4: npt.ArrayLike) -> _F64:
    """Eq 15's gravity torque on joint 4 (N m, applied on the joint) with
    every other joint at zero (the arm straight down) and joint 4 at
    ``t4`` (radians)."""
    t = np.asarray(t4, dtype=float)
    q = np.zeros(t.shape + (7,))
    q[..., 3] = t
    return np.asarray(arm.gravity_torques(q)[..., 3])


def rms_difference(theory: npt.ArrayLike, measured: npt.ArrayLike) -> tuple[float, float]:
    """RMS of ``measured - theory`` and that RMS as a fraction of the
    theory's range (``max - min``; ``inf`` for a constant theory)."""
    a = np.asarray(theory, dtype=float)
    b = np.asarray(measured, dtype=float)
    rms = float(np.sqrt(np.mean((b - a) ** 2)))
    rng = float(np.ptp(a)) if a.size else 0.0
    return rms, (rms / rng if rng > 0 else float("inf"))


def torque_vs_sensor(t4: npt.ArrayLike, theory: npt.ArrayLike, measured: npt.ArrayLike) -> "Figure":
    """Fig 8: the theoretical joint-4 torque (line) against the torsion-bar
    readings (dots) over joint 4's angle (radians, shown in degrees), with
    their difference below and the RMS difference in the title."""
    t = np.degrees(np.asarray(t4, dtype=float))
    a = np.asarray(theory, dtype=float)
    b = np.asarray(measured, dtype=float)
    rms, rel = rms_difference(a, b)
    fig = _figure(figsize=(7, 6), layout="constrained")
    ax, ax_d = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    ax.plot(t, b, ".", ms=3, color="C1", alpha=0.6, label="sensor (torsion bar, simulated)")
    ax.plot(t, a, "-", color="C0", lw=2, label="theory (Eq 15)")
    ax.set(ylabel="joint 4 torque (N m)")
    ax.legend()
    ax.grid(True, lw=0.3)
    ax_d.plot(t, b - a, ".", ms=2, color="C3")
    ax_d.axhline(0, color="k", lw=0.6)
    ax_d.set(xlabel="joint 4 angle t4 (deg)", ylabel="sensor − theory (N m)")
    ax_d.grid(True, lw=0.3)
    fig.suptitle(f"Fig 8 — theory against the sensor: RMS difference {rms:.3g} N m ({100 * rel:.2f}% of range)")
    return fig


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
    fig = _figure(figsize=(4.2 * max(1, len(by_mode)), 9), layout="constrained")
    axes = fig.subplots(3, len(by_mode), squeeze=False)
    for j, (mode, r) in enumerate(by_mode.items()):
        cs = correction_steps(r, max_steps=max_steps)
        color = _MODE_COLORS.get(mode, f"C{j}")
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
    ground-truth ``internal_*`` columns, ``(f_r - f_l) / 2``), a one-column
    magnitude (e.g. ``internal_force_n``), or, if the log has neither,
    ``"force_est"``: the slave's estimated force, a proxy."""
    r = load_run(run)
    mask = r.in_phase(phase) if phase else np.ones(len(r), dtype=bool)
    if not mask.any():
        mask = np.ones(len(r), dtype=bool)
    if r.internal is not None:
        mag, src = np.linalg.norm(r.internal, axis=-1), "internal"
    else:
        single = next((k for k in r.extra if k.lower().startswith("internal")), None)
        if single is not None and r.extra[single].dtype.kind == "f":
            mag, src = np.abs(r.extra[single]), single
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
    fig = _figure(figsize=(9, 4.5), layout="constrained")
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
        ax.plot(t, mag, color=_MODE_COLORS.get(str(mode), f"C{j}"), lw=1.2,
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


def _shade_phases(ax: "Axes", r: Run, label: bool) -> None:
    for name, t0, t1 in r.phase_spans():
        code = r.phase_names.index(name) if name in r.phase_names else 0
        ax.axvspan(t0, t1, color=_PHASE_COLORS[code % len(_PHASE_COLORS)], lw=0, zorder=0)
        if label and t1 > t0:
            ax.text(0.5 * (t0 + t1), 1.01, name, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8)


def transfer_overview(run: RunLike) -> "Figure":
    """A transfer at a glance: both arms' joint angles (degrees), the
    slave's estimated force (the axis scaled to the transfer and place
    phases) and the box centre's displacement from its start (mm, robot
    frame) over time, with the phases shaded and named."""
    r = load_run(run)
    fig = _figure(figsize=(10, 10), layout="constrained")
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
        _shade_phases(ax, r, label=i == 0)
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


# --------------------------------------------------------------------------
# Accepted box goals.

#: Colours of the goal map: ``"accepted"``, ``"none"`` (refused, no joint
#: named: out of reach) and the binding joints 1-7 (as ``melarm goals``).
GOAL_COLORS: dict[Any, str] = {
    "accepted": "#3cb043",
    "none": "#b0b0b0",
    1: "#e4572e",
    2: "#2e86de",
    3: "#8e44ad",
    4: "#f39c12",
    5: "#8b5a2b",
    6: "#d63a9a",
    7: "#1a9e9e",
}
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


def _blend(color: str, alpha: float) -> tuple[float, float, float, float]:
    """``color`` at ``alpha`` over white, opaque."""
    from matplotlib.colors import to_rgb

    r, g, b = to_rgb(color)
    return (1 - alpha + alpha * r, 1 - alpha + alpha * g, 1 - alpha + alpha * b, 1.0)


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
    fig = _figure(figsize=(3.2 * cols + 2.6, 3.4 * rows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).reshape(-1)
    colors = np.zeros((d["x"].size, 4))
    for i in range(d["x"].size):
        if d["accepted"][i]:
            colors[i] = _blend(GOAL_COLORS["accepted"], 1.0)
        else:
            c = GOAL_COLORS.get(int(d["joint"][i]), GOAL_COLORS["none"])
            colors[i] = _blend(c, 0.45 if d["arm"][i] == "left" else 1.0)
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
        handles.append(Patch(color=_blend(first, 0.45), label="pale: the left arm binds"))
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
    skip = {"id", "index", "seed", "command", "error", "wall_time_s", "slave"}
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
    fig = _figure(figsize=(6.4, 6.4), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    ok = cols["success"].astype(bool)
    rms = cols["internal_force_rms_n"].astype(float)
    for law in dict.fromkeys(laws.tolist()):
        mine = laws == law
        rate, q = [], []
        for v in values:
            at = mine & (x == v)
            rate.append(ok[at].mean() if at.any() else np.nan)
            good = rms[at & ok]
            good = good[np.isfinite(good)]
            q.append(np.percentile(good, [25, 50, 75]) if good.size else [np.nan] * 3)
        qa = np.array(q, dtype=float).reshape(-1, 3)
        color = _MODE_COLORS.get(str(law), "#333333")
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
