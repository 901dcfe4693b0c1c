"""Type stubs of the ``melarm._melarm`` extension module (checked by
``python -m mypy.stubtest melarm._melarm``)."""

import os
from collections.abc import Callable, Sequence
from typing import Any, Literal, Protocol, final, overload

import numpy as np
import numpy.typing as npt

_F64 = npt.NDArray[np.float64]
_Errors = Literal["raise", "nan"]
_Swivel = float | Literal["lowest", "lowest-feasible", "nearest"]
_Phase = Literal["approach", "search", "transfer", "place", "release", "done"]

class _SlaveLaw(Protocol):
    """A slave correction law written in Python: anything with this method.

    ``step`` is called at every slave tick while the box is held with the
    sensor arrays of ``Transfer.observation`` plus ``"force_est"`` (3,),
    ``"correction"`` (3,) and ``"period"`` (float), and returns the
    correction **step** for this tick: three numbers (metres, left shoulder
    frame S') *added* to the accumulated correction, not the new total.
    Zeros are the open-loop law; for example a proportional law::

        class Admittance:
            def step(self, obs):
                return np.clip(1.25e-6 * obs["force_est"], -0.002, 0.002)
    """

    def step(self, observation: dict[str, Any], /) -> npt.ArrayLike: ...

_Slave = Literal["secant", "open-loop", "admittance"] | _SlaveLaw
#: The physics engines: rapier (built in) and MuJoCo (``melarm[mujoco]``).
_Engine = Literal["rapier", "mujoco"]

__all__ = [
    "Arm",
    "Pose",
    "ForceEstimate",
    "_arm_from_state",
    "_arm_from_chain",
    "_campaign_append",
    "_campaign_execute",
    "_campaign_len",
    "_campaign_pending",
    "_campaign_refuse",
    "_campaign_report",
    "_campaign_run",
    "_campaign_spec",
    "_campaign_spec_file",
    "_export",
    "simd_level",
    "log_columns",
    "summary_keys",
    "phase_names",
    "palette",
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
    "TransferResult",
    "Transfer",
    "simulate_transfer",
    "run_options",
    "cli_main",
    "goal_map",
    "STANDARD_GRAVITY",
    "__version__",
]

__version__: str
STANDARD_GRAVITY: float

class MelarmError(Exception):
    """Base class of every error raised by melarm's computations."""

    index: int | None

class UnreachableError(MelarmError, ValueError):
    """The wrist target lies outside the reachable shell."""

    distance: float
    min: float
    max: float

class JointLimitError(MelarmError, ValueError):
    """A joint angle is outside the arm's limits."""

    joint: int
    value: float
    min: float
    max: float

class SingularityError(MelarmError, ValueError):
    """A singular posture with no answer."""

    kind: Literal["wrist-at-shoulder", "rank-deficient-jacobian"]

class NonFiniteError(MelarmError, ValueError):
    """An input holds a NaN or an infinity."""

    what: str

class NotARotationError(MelarmError, ValueError):
    """A rotation argument is not a proper rotation matrix."""

    orthogonality_error: float
    determinant: float
    tolerance: float

class InvalidParameterError(MelarmError, ValueError):
    """A parameter passed to ``Arm`` or ``simulate_transfer`` is out of its
    domain, or a campaign spec is malformed (``name`` is then the spec's
    dotted key, e.g. ``"grid.box_mass"``, and ``value`` is ``None``)."""

    name: str
    value: float | None
    reason: str

class GoalRefusedError(MelarmError, ValueError):
    """``simulate_transfer`` refused the goal before simulating."""

    goal: tuple[float, float, float]
    kind: Literal[
        "out-of-reach",
        "unreachable",
        "path-discontinuous",
        "below-table",
        "start-unreachable",
        "search-out-of-stroke",
    ]
    arm: Literal["right", "left"] | None
    point: tuple[float, float, float] | None
    cause: MelarmError | None
    joint: int | None
    jump_rad: float | None
    distance: float | None
    reach: float | None
    min_z: float | None
    exit_code: int

class TeleopInputError(MelarmError, ValueError):
    """A streamed teleoperation target could not be read."""

    line: int
    message: str
    exit_code: int

class UrdfError(MelarmError, ValueError):
    """``Arm.from_urdf`` could not make an arm of the URDF file."""

    kind: Literal[
        "parse",
        "duplicate-name",
        "undeclared-link",
        "two-parents",
        "roots",
        "missing-link",
        "several-leaves",
        "no-chain",
        "joint-count",
        "unsupported-joint",
        "mixed-limits",
        "velocity",
        "inertial",
        "not-srs",
        "model",
    ]
    path: str
    joint: str | None
    names: tuple[str, ...]
    cause: MelarmError | None

class NotSrsError(UrdfError):
    """The URDF's chain is not a spherical-revolute-spherical arm."""

    joints: tuple[str, str]
    what: str
    value: float
    tolerance: float

class ChainUnsupportedError(MelarmError, NotImplementedError):
    """The function does not yet serve an arm built from a chain of joints."""

    function: str

class SimulationError(MelarmError):
    """The simulation could not run or produce its result."""

    cause: MelarmError | None
    exit_code: int

@final
class Pose:
    """The result of ``Arm.fk``: points (..., 3) and rotations (..., 3, 3),
    or (3, ...) and (3, 3, ...) for ``layout="soa"``.

    Each attribute is a C-contiguous, writable float64 array, not a view of
    the input nor of another attribute (no two share an element); reading
    it twice gives the same array. A single pose makes each array when it
    is first read. A batch's six arrays are the six parts of one allocation
    (each a view of its own part), freed when none of them is referenced:
    to keep one alone, copy it (``pose.hand.copy()``)."""

    @property
    def elbow(self) -> _F64: ...
    @property
    def wrist(self) -> _F64: ...
    @property
    def hand(self) -> _F64: ...
    @property
    def elbow_rotation(self) -> _F64: ...
    @property
    def wrist_rotation(self) -> _F64: ...
    @property
    def hand_rotation(self) -> _F64: ...

@final
class ForceEstimate:
    """The result of ``Arm.estimate_force(..., return_info=True)``."""

    @property
    def force(self) -> _F64: ...
    # float for a single item, (...,) float64 array for a batch (a union
    # return would force every caller to narrow it).
    @property
    def condition(self) -> Any: ...
    @property
    def residual(self) -> Any: ...

@final
class Arm:
    """A MELARM arm: Table 1's model, or a variant of it."""

    def __new__(
        cls,
        side: Literal["right", "left"] = "right",
        *,
        lengths: npt.ArrayLike | None = None,
        masses: npt.ArrayLike | None = None,
        com_ratios: npt.ArrayLike | None = None,
        limits: npt.ArrayLike | None = ...,
        rates: npt.ArrayLike | None = None,
        gravity: float | None = None,
    ) -> Arm: ...
    @property
    def side(self) -> Literal["right", "left"]: ...
    @property
    def lengths(self) -> tuple[float, float, float]: ...
    @property
    def masses(self) -> tuple[float, float, float]: ...
    @property
    def com_ratios(self) -> tuple[float, float, float]: ...
    @property
    def limits(self) -> _F64 | None: ...
    @property
    def rates(self) -> _F64: ...
    @property
    def gravity(self) -> float: ...
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        base: str | None = None,
        tip: str | None = None,
        gravity: float = 9.80665,
    ) -> Arm: ...
    @property
    def is_chain(self) -> bool: ...
    @property
    def chain_residual(self) -> float: ...
    def with_side(self, side: Literal["right", "left"]) -> Arm: ...
    def without_limits(self) -> Arm: ...
    def fk(
        self,
        q: npt.ArrayLike,
        *,
        errors: _Errors = "raise",
        layout: Literal["rows", "soa"] = "rows",
    ) -> Pose:
        """Forward kinematics. ``layout="soa"`` puts a batch's axes last:
        ``hand`` (3, ...), ``hand_rotation`` (3, 3, ...), each coordinate of
        every posture contiguous (the rows' numbers transposed, bit for bit)."""
    def ik_wrist(
        self, wrist: npt.ArrayLike, swivel: _Swivel = 0.0, *, errors: _Errors = "raise"
    ) -> _F64: ...
    def ik(
        self,
        position: npt.ArrayLike,
        rotation: npt.ArrayLike,
        target: Literal["hand", "wrist"] = "hand",
        swivel: _Swivel = 0.0,
        *,
        seed: npt.ArrayLike | None = None,
        margin: float = 0.0,
        errors: _Errors = "raise",
    ) -> _F64: ...
    def feasible_swivels(
        self,
        position: npt.ArrayLike,
        rotation: npt.ArrayLike | None = None,
        target: Literal["hand", "wrist"] = "hand",
        *,
        margin: float = 0.0,
    ) -> _F64:
        """The exact feasible swivel arcs of one target, (k, 2) [start, end] radians."""
    def ik_all(
        self,
        position: npt.ArrayLike,
        rotation: npt.ArrayLike,
        target: Literal["hand", "wrist"] = "hand",
        swivel: float = 0.0,
        *,
        within_limits: bool = False,
    ) -> _F64:
        """Every IK solution at one swivel, (m, 7) radians (m = 8, or fewer with within_limits)."""
    def gravity_torques(self, q: npt.ArrayLike, *, errors: _Errors = "raise") -> _F64: ...
    def potential_energy(self, q: npt.ArrayLike, *, errors: _Errors = "raise") -> Any:
        """A float for a single posture, a (...,) float64 array for a batch."""
    def external_torques(
        self, q: npt.ArrayLike, force: npt.ArrayLike, *, errors: _Errors = "raise"
    ) -> _F64: ...
    def jacobian(self, q: npt.ArrayLike, *, errors: _Errors = "raise") -> _F64: ...
    @overload
    def estimate_force(
        self,
        q: npt.ArrayLike,
        measured_torques: npt.ArrayLike,
        *,
        return_info: Literal[False] = False,
        errors: _Errors = "raise",
    ) -> _F64: ...
    @overload
    def estimate_force(
        self,
        q: npt.ArrayLike,
        measured_torques: npt.ArrayLike,
        *,
        return_info: Literal[True],
        errors: _Errors = "raise",
    ) -> ForceEstimate: ...
    def within_limits(self, q: npt.ArrayLike) -> Any:
        """A bool for a single posture, a (...,) bool array for a batch."""
    def __eq__(self, value: object, /) -> bool: ...
    def __reduce__(self) -> tuple[object, ...]: ...

def _arm_from_state(
    side: str,
    lengths: npt.ArrayLike,
    masses: npt.ArrayLike,
    com_ratios: npt.ArrayLike,
    limits: npt.ArrayLike | None,
    rates: npt.ArrayLike,
    gravity: float,
) -> Arm: ...
def _arm_from_chain(
    side: str, limits: bool, spec_limited: bool, values: Sequence[float]
) -> Arm: ...
def simd_level() -> Literal["portable", "avx2", "avx512"]:
    """The SIMD level the batch calls use, chosen once per process from the
    CPU or forced with ``MELARM_SIMD=portable|avx2|avx512|auto`` (a level
    the CPU lacks falls back to the best one below it). Every level gives
    the same bits; single calls use at most ``"avx2"``."""

def _export(
    format: Literal["urdf", "mjcf"],
    arm: Literal["right", "left", "both"] = "both",
    *,
    scene: bool = False,
    model: Arm | None = None,
) -> str: ...
def _campaign_spec_file(path: str | os.PathLike[str]) -> str: ...
def _campaign_spec(spec_json: str) -> str: ...
def _campaign_run(
    spec_json: str,
    out: str | os.PathLike[str],
    jobs: int = 0,
    progress: bool = False,
    on_run: Callable[[int, int], object] | None = None,
) -> tuple[int, int, int]: ...
def _campaign_len(spec_json: str) -> int: ...
def _campaign_pending(spec_json: str, out: str | os.PathLike[str]) -> list[str]: ...
def _campaign_refuse(spec_json: str, out: str | os.PathLike[str], jobs: int) -> int: ...
def _campaign_execute(runs: list[str]) -> list[str]: ...
def _campaign_append(spec_json: str, out: str | os.PathLike[str], lines: list[str]) -> None: ...
def _campaign_report(spec_json: str, out: str | os.PathLike[str]) -> None: ...
# ``_kernel_seconds(arm, method, a, b=None, c=None, *, swivel=0.0,
# margin=0.0, repeat=5, single=False) -> float``, the Rust-side timer of benches/python_compare.py,
# is only in builds with the cargo feature ``bench`` (see
# crates/melarm-py/Cargo.toml), not in the shipped module.

def log_columns() -> list[str]:
    """The column names of a transfer's log, in order: the header of
    ``log.csv`` (``melarm transfer --out DIR``) and the keys of
    ``TransferResult.log``. A quantity of several columns is a prefix and
    the suffixes ``_1`` .. ``_7`` (per joint), ``_x``, ``_y``, ``_z`` or
    ``_roll``, ``_pitch``, ``_yaw``; ``phase`` holds the codes of
    :func:`phase_names`."""

def summary_keys() -> list[str]:
    """The top-level keys of a transfer's summary, in order: those of
    ``summary.json`` and of ``TransferResult.summary`` (read from the
    serialisation of a real summary)."""

def phase_names() -> list[_Phase]:
    """The phases by their code: ``phase_names()[code]`` names the code the
    log's ``phase`` column holds."""

def palette() -> dict[str, str]:
    """The one colour palette of melarm's figures: dotted names (``right``,
    ``left``, ``law.secant``, ``goal.accepted``, ``joint.4``, ``target.0``,
    ``phase.2``, ``scene.box``, ...) to ``"#rrggbb"``, the same as the
    command line's SVG figures."""

@final
class TransferResult:
    """The result of ``simulate_transfer`` or ``Transfer.result()``: one
    transfer's summary and log."""

    @property
    def summary(self) -> dict[str, Any]: ...
    @property
    def log(self) -> dict[str, _F64]: ...
    @property
    def success(self) -> bool: ...

@final
class Transfer:
    """A box transfer stepped from Python, one sensing tick at a time: the
    run of ``simulate_transfer`` with the same keyword arguments.

    ``observation`` is the sensors only (``"t"`` float; ``"q_right"``,
    ``"q_left"``, ``"tau_right"``, ``"tau_left"`` (7,); ``"tactile"``,
    ``"gripped"``, ``"slip"``, ``"slip_angle"`` (2,); ``"saturated"``
    (2, 7)); ``internal_force`` is ground truth, for rewards and metrics. A Python ``slave`` law's ``step(observation)`` returns the
    correction *step* (increment, m, S') for the tick, not the new total.
    """

    def __new__(
        cls,
        goal: npt.ArrayLike | None = None,
        slave: _Slave = "secant",
        *,
        engine: _Engine | None = None,
        ideal: bool | None = None,
        calibration_error: float | None = None,
        sensor_noise: float | None = None,
        sensor_bias: float | None = None,
        model_error: float | None = None,
        mass_error: float | None = None,
        com_error: float | None = None,
        length_error: float | None = None,
        sensor_latency: float | None = None,
        sensor_drift: float | None = None,
        control_jitter: float | None = None,
        physics_hz: float | None = None,
        joint_friction: float | None = None,
        box_mass: float | None = None,
        seed: int | None = None,
        duration: float | None = None,
        plan_margin: float | None = None,
        push: Sequence[Sequence[float]] | None = None,
    ) -> Transfer: ...
    def step(self, n: int = 1) -> bool:
        """Advance ``n`` sensing ticks (GIL released); ``True`` while running."""
    @property
    def done(self) -> bool: ...
    @property
    def phase(self) -> _Phase: ...
    @property
    def time(self) -> float: ...
    @property
    def observation(self) -> dict[str, Any]:
        """``"t"`` (float) and float64 arrays of the sensors; no ground truth."""
    @property
    def internal_force(self) -> _F64:
        """Ground truth (3,) N, for rewards and metrics: not an observation.

        The force of the internal wrench (the part of the hands' wrenches
        that does not move the box), ``(f_r - f_l) / 2``."""
    @property
    def master_command(self) -> tuple[_F64, _F64]: ...
    @property
    def master_holding(self) -> bool: ...
    @property
    def grip_time(self) -> float | None: ...
    @property
    def config(self) -> dict[str, Any]: ...
    @property
    def events(self) -> list[dict[str, Any]]: ...
    def set_master_target(
        self, position: npt.ArrayLike, rotation: npt.ArrayLike | None = None
    ) -> Literal["accepted", "pending", "refused"]: ...
    def push(self, t0: float, t1: float, force: npt.ArrayLike) -> None:
        """Push the box's centre with ``force`` (N, robot frame) from ``t0``
        to ``t1`` s of simulated time; at most 8 pushes a run."""
    def use_stream(self) -> None: ...
    def place(self) -> None: ...
    def result(self) -> TransferResult: ...

def simulate_transfer(
    goal: npt.ArrayLike | None = None,
    slave: _Slave = "secant",
    *,
    engine: _Engine | None = None,
    ideal: bool | None = None,
    calibration_error: float | None = None,
    sensor_noise: float | None = None,
    sensor_bias: float | None = None,
    model_error: float | None = None,
    mass_error: float | None = None,
    com_error: float | None = None,
    length_error: float | None = None,
    sensor_latency: float | None = None,
    sensor_drift: float | None = None,
    control_jitter: float | None = None,
    physics_hz: float | None = None,
    joint_friction: float | None = None,
    box_mass: float | None = None,
    seed: int | None = None,
    duration: float | None = None,
    plan_margin: float | None = None,
    push: Sequence[Sequence[float]] | None = None,
) -> TransferResult: ...
def run_options() -> list[dict[str, Any]]:
    """The run options, declared once in the simulator: ``name``, ``flag``,
    ``kind``, ``default``, ``unit``, ``doc`` and ``surfaces`` of each."""
def cli_main(args: list[str], own_signals: bool = False) -> int:
    """Run the ``melarm`` command line on ``args`` (without the program
    name, as ``sys.argv[1:]``) and return its exit code; with
    ``own_signals`` it handles Ctrl-C as the binary does, else the
    process's Ctrl-C stays Python's."""
def goal_map(
    step: float = 0.05,
    *,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    z_range: tuple[float, float] | None = None,
) -> dict[str, npt.NDArray[Any]]:
    """Map which box goals a transfer accepts: one entry per grid goal
    (robot frame R), arrays ``x``, ``y``, ``z``, ``accepted``, ``joint``
    (0: none), ``arm`` and ``reason``."""
