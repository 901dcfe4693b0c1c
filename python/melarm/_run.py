"""Reading a transfer's log and summary (numpy and the standard library only).

A transfer is what ``melarm transfer --out DIR`` writes (``DIR/log.csv`` and
``DIR/summary.json``) or what ``melarm.simulate_transfer`` returns (an object
with ``.summary``, a dict, and ``.log``, a dict of numpy arrays with the same
column names). :func:`load_run` turns either into a :class:`Run` with one
array per logged quantity; :class:`Layout` holds where the shoulders, the
table and the box are, read from the summary's parameters when present.

Nothing is guessed: the columns are the log's own, in the order and with
the names of :func:`melarm.log_columns` (melarm-sim's ``LogRow``), the
phase codes index :func:`melarm.phase_names` and the summary is read by
the keys of :func:`melarm.summary_keys`. A quantity of several columns is
a prefix and one of the suffix sets of the log (``_1`` .. ``_7``, ``_x``
``_y`` ``_z``, ``_roll`` ``_pitch`` ``_yaw``), so ``q_right_1`` ..
``q_right_7`` load as ``Run.q_right`` and ``box_x`` .. ``box_z`` as
``Run.box_pos``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence, Union

import numpy as np
import numpy.typing as npt

from melarm._melarm import log_columns, phase_names

__all__ = [
    "PHASES",
    "Layout",
    "Run",
    "load_run",
    "log_schema",
    "rpy_to_matrix",
]

#: The procedure's phases, in the order of their integer codes in the log
#: (:func:`melarm.phase_names`).
PHASES: tuple[str, ...] = tuple(phase_names())

_F64 = npt.NDArray[np.float64]
RunSource = Union["Run", str, "os.PathLike[str]", Any]


@dataclass(frozen=True)
class Layout:
    """Where things are, in the robot frame R (metres).

    R has its origin midway between the shoulders at shoulder height, x to
    the robot's right, y forward, z up. The right shoulder frame S is R
    shifted to ``(+s/2, 0, 0)`` and the left shoulder frame S' to
    ``(-s/2, 0, 0)``, all parallel (``s`` is ``shoulder_separation``), so
    the left shoulder is at ``x = -s`` in S. The defaults are melarm-sim's
    default layout.
    """

    shoulder_separation: float = 0.8
    table_top: float = -1.40
    #: Table extent along y (forward), metres.
    table_y: tuple[float, float] = (0.15, 1.0)
    #: Half the table's width along x, metres.
    table_half_width: float = 0.6
    table_thickness: float = 0.10
    #: Box size (x = between the gripped faces, y, z), metres.
    box_size: tuple[float, float, float] = (0.40, 0.30, 0.30)

    @property
    def right_shoulder(self) -> _F64:
        """The right shoulder point in R."""
        return np.array([0.5 * self.shoulder_separation, 0.0, 0.0])

    @property
    def left_shoulder(self) -> _F64:
        """The left shoulder point in R."""
        return np.array([-0.5 * self.shoulder_separation, 0.0, 0.0])

    @classmethod
    def from_summary(cls, summary: Mapping[str, Any] | None) -> "Layout":
        """The layout recorded in a summary's parameters
        (``summary["config"]["layout"]``: ``shoulder_separation``,
        ``table_top`` and ``box_size``, as melarm-sim's ``Layout``), with
        the defaults for whatever it does not record."""
        base = cls()
        config = (summary or {}).get("config")
        layout = config.get("layout") if isinstance(config, Mapping) else None
        if not isinstance(layout, Mapping):
            return base
        sep = layout.get("shoulder_separation")
        top = layout.get("table_top")
        size = layout.get("box_size")
        kw: dict[str, Any] = {}
        if isinstance(sep, (int, float)) and math.isfinite(sep) and sep > 0:
            kw["shoulder_separation"] = float(sep)
        if isinstance(top, (int, float)) and math.isfinite(top):
            kw["table_top"] = float(top)
        if isinstance(size, (list, tuple)) and len(size) == 3:
            kw["box_size"] = tuple(float(v) for v in size)
        return dataclasses.replace(base, **kw)


@dataclass
class Run:
    """One transfer's log as arrays (one row per control tick) and its
    summary.

    Vectors are in the frames of the log: joint angles in radians,
    ``force_est`` (the slave's estimated force, N) in S' (parallel to R),
    ``correction`` (the slave's accumulated correction, m), ``box_pos`` in
    R (m), ``box_rpy`` (radians, ``R = Rz(yaw) Ry(pitch) Rx(roll)``).
    ``internal`` is the ground-truth internal force (N) when the log has it,
    else ``None``; likewise its parts (ground truth, along the line between
    the hands' grasp points: ``squeeze``, N, compression positive;
    ``shear_vertical`` and ``shear_horizontal``, N; ``twist``, N m) and
    ``internal_moment`` (N m, robot frame), ``tau_right`` (the master's torque readings,
    N m), ``target`` (the master's commanded box centre in R, m) and
    ``hold`` (1 from a refused target until the next one is accepted) and
    ``force_cond`` (the condition number of the slave's force estimate;
    ``force_est`` is NaN while the hand holds nothing or the estimate is
    ill-conditioned); ``sat_right``, ``sat_left`` (n, 7: 1 where an actuator
    is at its torque limit), ``slip_right``, ``slip_left`` (the pads' slip
    sensors, m) and ``contact_right``, ``contact_left`` (what each arm's
    links touch, ground truth: bit 1 the table, 2 the box, 4 the other
    arm). ``phase`` holds integer codes into ``phase_names``.
    """

    t: _F64
    phase: npt.NDArray[np.int64]
    q_right: _F64
    q_left: _F64
    tau_left: _F64
    force_est: _F64
    correction: _F64
    box_pos: _F64
    box_rpy: _F64
    internal: _F64 | None = None
    squeeze: _F64 | None = None
    shear_vertical: _F64 | None = None
    shear_horizontal: _F64 | None = None
    twist: _F64 | None = None
    internal_moment: _F64 | None = None
    tau_right: _F64 | None = None
    target: _F64 | None = None
    hold: _F64 | None = None
    force_cond: _F64 | None = None
    sat_right: _F64 | None = None
    sat_left: _F64 | None = None
    slip_right: _F64 | None = None
    slip_left: _F64 | None = None
    contact_right: _F64 | None = None
    contact_left: _F64 | None = None
    summary: dict[str, Any] = field(default_factory=dict)
    phase_names: tuple[str, ...] = PHASES
    #: Columns that are not the log's (:func:`melarm.log_columns`), by name.
    extra: dict[str, npt.NDArray[Any]] = field(default_factory=dict)
    #: Where the run came from (a directory, or a description).
    source: str = ""

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def layout(self) -> Layout:
        """The layout recorded in the summary (defaults otherwise)."""
        return Layout.from_summary(self.summary)

    @property
    def mode(self) -> str:
        """The slave law recorded in the summary (``summary["slave"]``:
        ``"secant"``, ``"open-loop"``, ...; "" if absent)."""
        m = self.summary.get("slave")
        return str(m) if m is not None else ""

    def phase_name(self, code: int) -> str:
        """The name of a phase code."""
        return self.phase_names[code] if 0 <= code < len(self.phase_names) else f"phase {code}"

    def phase_spans(self) -> list[tuple[str, float, float]]:
        """The phases as ``(name, t_start, t_end)``, in time order."""
        spans: list[tuple[str, float, float]] = []
        if len(self) == 0:
            return spans
        change = np.flatnonzero(np.diff(self.phase) != 0) + 1
        starts = np.concatenate([[0], change])
        ends = np.concatenate([change, [len(self)]])
        for s, e in zip(starts, ends):
            t_end = self.t[e] if e < len(self) else self.t[-1]
            spans.append((self.phase_name(int(self.phase[s])), float(self.t[s]), float(t_end)))
        return spans

    def in_phase(self, name: str) -> npt.NDArray[np.bool_]:
        """A row mask of the rows in the named phase."""
        if name not in self.phase_names:
            return np.zeros(len(self), dtype=bool)
        return np.asarray(self.phase == self.phase_names.index(name))


# --------------------------------------------------------------------------
# The log's schema.

#: The suffix sets of a quantity of several columns (melarm-sim's
#: ``Columns::SUFFIXES``): one per joint, a vector, an orientation.
_SUFFIXES: dict[str, tuple[str, ...]] = {
    "joint": tuple(f"_{i}" for i in range(1, 8)),
    "xyz": ("_x", "_y", "_z"),
    "rpy": ("_roll", "_pitch", "_yaw"),
}
#: The :class:`Run` field of a prefix whose name is not the field's: the
#: box's position and orientation share the prefix ``box``.
_FIELD_OF: dict[tuple[str, str], str] = {("box", "xyz"): "box_pos", ("box", "rpy"): "box_rpy"}


def log_schema(columns: Sequence[str] | None = None) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """The log's quantities as ``(field, column names)`` in column order:
    ``columns`` (default :func:`melarm.log_columns`) grouped by prefix and
    suffix set, each group under its :class:`Run` field (``("q_right",
    ("q_right_1", ..., "q_right_7"))``, ``("box_pos", ("box_x", "box_y",
    "box_z"))``, ``("t", ("t",))``)."""
    cols = list(log_columns() if columns is None else columns)
    out: list[tuple[str, tuple[str, ...]]] = []
    i = 0
    while i < len(cols):
        name = cols[i]
        for kind, suffixes in _SUFFIXES.items():
            if not name.endswith(suffixes[0]):
                continue
            prefix = name[: -len(suffixes[0])]
            group = tuple(prefix + s for s in suffixes)
            if prefix and tuple(cols[i : i + len(group)]) == group:
                out.append((_FIELD_OF.get((prefix, kind), prefix), group))
                i += len(group)
                break
        else:
            out.append((name, (name,)))
            i += 1
    return tuple(out)


_SCHEMA = log_schema()
#: The quantities a log must have (the :class:`Run` fields without a
#: default); the others are ``None`` when a log lacks them.
REQUIRED: tuple[str, ...] = tuple(
    f.name for f in dataclasses.fields(Run)
    if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
)
#: The :class:`Run` fields that hold a quantity of the log.
_RUN_FIELDS = frozenset(
    f.name for f in dataclasses.fields(Run) if f.name not in ("summary", "phase_names", "extra", "source")
)


def _phase_codes(values: npt.NDArray[Any], where: str) -> npt.NDArray[np.int64]:
    """Integer phase codes into :data:`PHASES`, from the log's codes (or,
    for arrays made by hand, the phases' names)."""
    if values.dtype.kind in "biuf":
        v = np.asarray(values, dtype=float)
        codes = np.rint(v).astype(np.int64) if np.all(np.isfinite(v)) else None
        if codes is None or not np.all(v == codes) or not np.all((codes >= 0) & (codes < len(PHASES))):
            bad = sorted({str(x) for x in v[~np.isin(v, np.arange(len(PHASES)))]})
            raise ValueError(
                f"{where}: the phase column holds {', '.join(bad[:5])}, not the codes "
                f"0..{len(PHASES) - 1} of melarm.phase_names()"
            )
        return codes
    names = np.char.strip(np.asarray(values, dtype=str))
    unknown = sorted(set(names.tolist()) - set(PHASES))
    if unknown:
        raise ValueError(
            f"{where}: unknown phase names {', '.join(map(repr, unknown[:5]))} "
            f"(melarm.phase_names(): {', '.join(PHASES)})"
        )
    return np.array([PHASES.index(n) for n in names.tolist()], dtype=np.int64)


def _as_column(value: Any) -> npt.NDArray[Any]:
    arr = np.asarray(value)
    if arr.dtype.kind in "OUS":
        try:
            return np.asarray(arr, dtype=float)
        except ValueError:
            return arr.astype(str)
    return np.asarray(arr, dtype=float) if arr.dtype.kind in "biuf" else arr


def _run_from_columns(
    columns: Mapping[str, Any], summary: Mapping[str, Any] | None, source: str
) -> Run:
    """A :class:`Run` of the log's columns by their names
    (:func:`melarm.log_columns`); a quantity of several columns may instead
    come as one ``(n, k)`` array under its :class:`Run` field's name."""
    cols = {str(k): _as_column(v) for k, v in columns.items()}
    data: dict[str, Any] = {}
    used: set[str] = set()
    missing: list[str] = []
    for fld, names in _SCHEMA:
        if fld not in _RUN_FIELDS:
            continue  # a quantity newer than this package: kept in ``extra``
        whole = cols.get(fld) if len(names) > 1 else None
        if whole is not None and whole.ndim == 2 and whole.shape[1] == len(names):
            data[fld] = np.asarray(whole, dtype=float)
            used.add(fld)
            continue
        present = [n for n in names if n in cols]
        if len(present) < len(names) and (present or fld in REQUIRED):
            missing.extend(n for n in names if n not in cols)
            continue
        if not present:
            continue
        if len(names) == 1:
            data[fld] = cols[names[0]].reshape(-1)
        else:
            data[fld] = np.stack([np.asarray(cols[n], dtype=float).reshape(-1) for n in names], axis=-1)
        used.update(names)

    where = f"transfer log {source}" if source else "transfer log"
    if missing:
        known = {n for _, names in _SCHEMA for n in names} | _RUN_FIELDS
        other = [c for c in cols if c not in known]
        raise ValueError(
            f"{where} is missing columns: {', '.join(missing)} (the columns of melarm.log_columns()"
            + (f"; present but not the log's: {', '.join(other)})" if other else ")")
        )

    t = np.asarray(data.pop("t"), dtype=float).reshape(-1)
    phase = _phase_codes(np.asarray(data.pop("phase")).reshape(-1), where)
    n = t.shape[0]
    if phase.shape[0] != n:
        raise ValueError(f"{where}: the phase column has {phase.shape[0]} rows, t has {n}")
    for fld, arr in data.items():
        if np.asarray(arr).shape[0] != n:
            raise ValueError(f"{where}: column group {fld!r} has {np.asarray(arr).shape[0]} rows, t has {n}")
    return Run(
        t=t,
        phase=phase,
        **{k: np.asarray(v, dtype=float) for k, v in data.items()},
        summary=dict(summary or {}),
        phase_names=PHASES,
        extra={k: v for k, v in cols.items() if k not in used},
        source=source,
    )


def _read_csv(path: Path) -> dict[str, npt.NDArray[Any]]:
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{path} is empty (no header)") from None
        header = [h.strip() for h in header]
        rows = [r for r in reader if r and any(c.strip() for c in r)]
    for i, r in enumerate(rows):
        if len(r) != len(header):
            raise ValueError(f"{path}: row {i + 2} has {len(r)} fields, the header {len(header)}")
    out: dict[str, npt.NDArray[Any]] = {}
    for j, name in enumerate(header):
        raw = [r[j].strip() for r in rows]
        try:
            out[name] = np.array([float(v) for v in raw], dtype=float)
        except ValueError:
            out[name] = np.array(raw, dtype=str)
    return out


def load_run(source: RunSource) -> Run:
    """Load a transfer as a :class:`Run`.

    ``source`` is a :class:`Run` (returned as is), a directory holding
    ``log.csv`` and (optionally) ``summary.json`` as written by
    ``melarm transfer --out DIR``, the path of such a ``log.csv``, or an
    object with ``.log`` (a mapping of column name to array) and
    ``.summary`` (a dict) such as ``melarm.TransferResult``. A plain mapping
    with ``"log"`` and ``"summary"`` keys works too.

    Raises:
        FileNotFoundError: no log.csv where one was expected.
        ValueError: a required column is missing (the message names it) or
            the columns disagree in length.
    """
    if isinstance(source, Run):
        return source
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        log = p / "log.csv" if p.is_dir() else p
        if not log.is_file():
            raise FileNotFoundError(f"no transfer log at {log}")
        summary_path = log.parent / "summary.json"
        summary: dict[str, Any] = {}
        if summary_path.is_file():
            with open(summary_path) as f:
                summary = json.load(f)
        return _run_from_columns(_read_csv(log), summary, str(log.parent))
    if isinstance(source, Mapping) and "log" in source:
        return _run_from_columns(source["log"], source.get("summary") or {}, "mapping")
    if hasattr(source, "log"):
        return _run_from_columns(
            dict(source.log), dict(getattr(source, "summary", None) or {}), type(source).__name__
        )
    raise TypeError(
        "expected a Run, a transfer output directory, a log.csv path or an object "
        f"with .log and .summary, got {type(source).__name__}"
    )


def rpy_to_matrix(rpy: npt.ArrayLike) -> _F64:
    """Rotation matrices ``Rz(yaw) Ry(pitch) Rx(roll)`` of (..., 3) angles."""
    a = np.asarray(rpy, dtype=float)
    r, p, y = a[..., 0], a[..., 1], a[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    m = np.empty(a.shape[:-1] + (3, 3))
    m[..., 0, 0] = cy * cp
    m[..., 0, 1] = cy * sp * sr - sy * cr
    m[..., 0, 2] = cy * sp * cr + sy * sr
    m[..., 1, 0] = sy * cp
    m[..., 1, 1] = sy * sp * sr + cy * cr
    m[..., 1, 2] = sy * sp * cr - cy * sr
    m[..., 2, 0] = -sp
    m[..., 2, 1] = cp * sr
    m[..., 2, 2] = cp * cr
    return m

