"""The paper's figures from the model alone: Fig 3 (the working space),
Fig 5 (the lowest elbow) and Fig 8 (theory against the sensor), each with
the numpy-only function that computes its data."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from melarm._melarm import Arm, JointLimitError
from melarm._run import Layout
from melarm.plot._style import figure, side_color, target_color

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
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
]

_F64 = npt.NDArray[np.float64]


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
            color = side_color(str(label)) if str(label) in ("right", "left") else f"C{i}"
            clouds.append((str(label), np.asarray(pts, dtype=float).reshape(-1, 3), color))
    elif isinstance(arm_or_points, Sequence) and all(isinstance(a, Arm) for a in arm_or_points):
        for a in arm_or_points:
            assert isinstance(a, Arm)
            wp = workspace_points(a, n, seed=seed, origin=_shoulder(a.side, layout))
            clouds.append((f"{a.side} arm", wp.wrist, side_color(a.side)))
    else:
        clouds.append(("wrist", np.asarray(arm_or_points, dtype=float).reshape(-1, 3), "C0"))

    fig = figure(figsize=(10, 5.2), layout="constrained")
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
        ax_f.plot(s[0], s[2], "o", color=side_color(side), mec="k", ms=8)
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
    fig = figure(figsize=(10, 5.2), layout="constrained")
    ax_f, ax_s = fig.subplots(1, 2)
    lines = []
    for i, w in enumerate(W):
        c = elbow_circle(arm, w, n_swivel)
        color = target_color(i)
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
    fig = figure(figsize=(7, 6), layout="constrained")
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
