"""melarm: closed-form kinematics and statics of the 1974 MELARM 7-joint arm.

MELARM is the anthropomorphous arm of Nakano, Ozaki, Ishida and Kato (4th
ISIR, 1974). This package is the Python face of the ``melarm-core`` Rust
crate: forward and inverse kinematics (the paper's lowest elbow, the swivel
family and the lowest posture within the joint limits), gravity and
external-force joint torques, the hand Jacobian and the hand force estimated
from joint torques.

Conventions: SI units (m, kg, N, N m) and radians; float64 arrays. The
right shoulder frame S has i to the robot's right, j forward, k up; with all
angles zero the arm hangs straight down. Torques are those applied *on* the
joints (minus a rigid-body library's generalized gravity).

Every method of :class:`Arm` accepts one item or a batch (leading shapes are
carried through), runs batches with the GIL released, and raises the
exceptions below (all subclasses of :class:`MelarmError`, and of
``ValueError`` where the input is at fault).

Example::

    import numpy as np
    import melarm

    arm = melarm.Arm("right")             # Table 1; Arm("left") is its mirror
    pose = arm.fk([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    q = arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible")
    tau = arm.gravity_torques(q)          # (7,) N m, applied on the joints
    qs = np.random.default_rng(0).uniform(-0.5, 0.5, (100_000, 7))
    J = arm.jacobian(qs)                  # (100000, 3, 7), GIL released

The simulated box transfer of Section 4 (melarm-sim, rapier3d physics)::

    result = melarm.simulate_transfer(calibration_error=0.005, sensor_noise=0.5)
    result.summary["internal_force_rms_n"]   # the keys of summary.json
    result.log["box_z"]                      # the columns of log.csv, numpy

``simulate_transfer`` takes the options of ``melarm transfer`` (the
console script, the same Rust command line as ``cargo run -p melarm-cli``)
with the same defaults: ``melarm.run_options()`` lists them, from the one
declaration both use. A transfer that runs and fails returns with
``summary["success"] == False``; a goal refused before simulating raises
:class:`GoalRefusedError`.

:class:`Transfer` takes the same keyword arguments and is the same run,
stepped from Python one sensing tick (1/120 s) at a time: watch its
``observation`` (the sensors, never ground truth), steer the master with
``set_master_target`` (teleoperation), drive the slave with a Python law
(``slave=`` any object whose ``step(observation)`` returns the correction
*step* for the tick), and take ``result()`` at any time::

    run = melarm.Transfer(calibration_error=0.005, sensor_noise=0.5)
    while run.phase != "transfer":              # approach, tactile search
        run.step()
    run.set_master_target([0.0, 0.40, -1.20])   # lift the box 5 cm
    run.step(240)                               # 2 s at 120 Hz
    run.set_master_target([0.0, 0.50, -1.25])   # forward and back down
    run.place()                                 # then set it down, release
    while run.step():
        obs = run.observation                   # sensors only
    run.result().summary["success"]

Stepped to the end, a :class:`Transfer` gives exactly the log and summary
of ``simulate_transfer`` with the same arguments.

Which goals can be asked for: ``melarm.goal_map(step=0.05)`` checks every
box-centre goal of a grid (robot frame R) as ``simulate_transfer`` checks
its goal and returns numpy arrays ``x``, ``y``, ``z``, ``accepted`` and
the binding ``joint``, ``arm`` and ``reason`` of each refused goal
(``melarm goals`` on the command line; ``melarm.plot.goal_map`` draws it).

The formats, as the Rust that writes them defines them:
``melarm.log_columns()`` (the columns of ``log.csv`` and
``TransferResult.log``, in order), ``melarm.summary_keys()`` (the top-level
keys of ``summary.json``), ``melarm.phase_names()`` (the phase of each code
in the log's ``phase`` column) and ``melarm.palette()`` (the one colour
palette of every figure, name to ``"#rrggbb"``).

Other tools: ``import melarm.export`` gives ``melarm.export.urdf()`` and
``melarm.export.mjcf()``, the arms as URDF (Pinocchio, RViz, MoveIt,
PyBullet) or MJCF (MuJoCo) text, with ``scene=True`` the table, the box and
(MJCF) the servos (``melarm export urdf|mjcf`` on the command line).

Campaigns: ``import melarm.campaign``; ``melarm.campaign.run(spec,
out=DIR)`` runs a spec's grid of parameters, random draws and seeds on
every core (or on Ray, ``backend="ray"``, extra ``melarm[ray]``), resumable,
and returns a table of numpy columns (``melarm campaign SPEC --out DIR`` on
the command line).

Reinforcement learning (optional extra ``pip install melarm[gym]``, not
imported by ``import melarm``): ``import melarm.gym`` provides
:class:`melarm.gym.TeleopTransferEnv`, a Gymnasium environment whose
action moves the master's box target once the box is gripped and whose
reward is minus the internal force (registered as
``"melarm/TeleopTransfer-v0"``).

Pictures (optional extras; neither is imported by ``import melarm``):

- :mod:`melarm.plot` (``pip install melarm[plot]``, matplotlib): the paper's
  figures (working space, lowest elbow, theory against the sensor, the
  correction path) and a transfer's plots, as matplotlib figures, from a
  transfer result, a ``melarm transfer --out DIR`` folder or arrays.
- :mod:`melarm.engines` (``pip install melarm[mujoco]``): the transfer on
  MuJoCo beside rapier, ``melarm.compare_engines(seeds=range(20))``; every
  run takes ``engine="mujoco"``.
- :mod:`melarm.viz` (``pip install melarm[viz]``, meshcat's three.js
  viewer): ``melarm.viz.save_html(result_or_dir, "run.html")`` writes one
  self-contained HTML file that plays a transfer in 3D offline;
  ``python -m melarm.viz OUT_DIR -o run.html`` does the same from the shell.
"""

from typing import Any as _Any

from melarm._melarm import (
    STANDARD_GRAVITY,
    Arm,
    ChainUnsupportedError,
    ForceEstimate,
    GoalRefusedError,
    InvalidParameterError,
    JointLimitError,
    MelarmError,
    NonFiniteError,
    NotARotationError,
    NotSrsError,
    Pose,
    SimulationError,
    SingularityError,
    TeleopInputError,
    Transfer,
    TransferResult,
    UnreachableError,
    UrdfError,
    __version__,
    cli_main,
    goal_map,
    log_columns,
    palette,
    phase_names,
    run_options,
    simd_level,
    simulate_transfer,
    summary_keys,
)

__all__ = [
    # Model and results.
    "Arm",
    "Pose",
    "ForceEstimate",
    "STANDARD_GRAVITY",
    "simd_level",
    # The simulated transfer.
    "simulate_transfer",
    "run_options",
    "Transfer",
    "TransferResult",
    "cli_main",
    "goal_map",
    "compare_engines",
    # The file formats and the colours, as Rust defines them.
    "log_columns",
    "summary_keys",
    "phase_names",
    "palette",
    # Exceptions.
    "MelarmError",
    "UnreachableError",
    "JointLimitError",
    "SingularityError",
    "NonFiniteError",
    "NotARotationError",
    "InvalidParameterError",
    "GoalRefusedError",
    "TeleopInputError",
    "UrdfError",
    "NotSrsError",
    "ChainUnsupportedError",
    "SimulationError",
    "__version__",
]


def __getattr__(name: str) -> _Any:
    # ``melarm.plot`` and ``melarm.viz`` load on first use (they import
    # nothing heavy themselves; matplotlib and meshcat only when drawing).
    if name in ("plot", "viz", "engines"):
        import importlib

        return importlib.import_module(f"melarm.{name}")
    # The engine comparison loads with its module (``melarm.engines``).
    if name == "compare_engines":
        from melarm.engines import compare_engines

        return compare_engines
    raise AttributeError(f"module 'melarm' has no attribute {name!r}")
