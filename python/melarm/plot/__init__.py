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
:func:`campaign`            :func:`melarm.campaign.load`
==========================  ==========================================

By subject: :mod:`melarm.plot.paper` (Figs 3, 5 and 8, from the model),
:mod:`melarm.plot.transfer` (a run's overview, the internal force, Fig 11),
:mod:`melarm.plot.goals` (the goal map) and :mod:`melarm.plot.campaigns`
(a campaign's results); every public name is also here. Colours come from
the one palette, :func:`melarm.palette` (the command line's SVG figures use
the same): :data:`RIGHT_COLOR`, :data:`LEFT_COLOR`, :data:`GOAL_COLORS`,
one colour per slave law and a shade per phase.

Frames: the robot frame R has its origin midway between the shoulders, x to
the robot's right, y forward, z up; the right shoulder is at ``+s/2`` and the
left at ``-s/2`` along x (:class:`Layout`, ``s = 0.8`` m by default).

Example::

    import melarm, melarm.plot as mp
    run = mp.load_run("out")             # melarm transfer --out out
    mp.transfer_overview(run).savefig("overview.png")
    mp.workspace().savefig("fig3.png")
"""

from melarm._run import PHASES, Layout, Run, load_run, rpy_to_matrix
from melarm.plot._style import GOAL_COLORS, LEFT_COLOR, RIGHT_COLOR
from melarm.plot.campaigns import campaign
from melarm.plot.goals import goal_map, goal_map_data
from melarm.plot.paper import (
    ElbowCircle,
    WorkspacePoints,
    elbow_circle,
    joint4_theory,
    lowest_elbow,
    rms_difference,
    torque_vs_sensor,
    workspace,
    workspace_points,
    workspace_volume,
)
from melarm.plot.transfer import (
    CorrectionSteps,
    correction_path,
    correction_steps,
    internal_force,
    internal_force_series,
    transfer_overview,
)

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
