"""Reading a transfer's log and summary (numpy and the standard library only).

A transfer is what ``melarm transfer --out DIR`` writes (``DIR/log.csv`` and
``DIR/summary.json``) or what ``melarm.simulate_transfer`` returns (an object
with ``.summary``, a dict, and ``.log``, a dict of numpy arrays with the same
column names). :func:`load_run` turns either into a :class:`Run` with one
array per logged quantity; :class:`Layout` holds where the shoulders, the
table and the box are, read from the summary's parameters when present.

Columns are matched by prefix and suffix, so that ``q_right_1..7`` and
``q_right_0..6`` (or ``q_right[0]``), ``box_x`` and ``box_pos_x``,
``box_roll`` and ``box_rpy_0`` all load the same way.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence, Union

import numpy as np
import numpy.typing as npt

__all__ = [
    "PHASES",
    "Layout",
    "Run",
    "load_run",
    "rpy_to_matrix",
]

#: The procedure's phases, in the order of their integer codes in the log.
PHASES: tuple[str, ...] = ("approach", "search", "transfer", "place", "release", "done")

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
        """The layout recorded in a summary's parameters (searched at any
        depth for ``shoulder_separation``, ``table_top`` and ``box_size``),
        with the defaults for whatever it does not record."""
        base = cls()
        if not summary:
            return base
        sep = _find_key(summary, ("shoulder_separation", "shoulder_separation_m"))
        top = _find_key(summary, ("table_top", "table_top_m", "table_height"))
        size = _find_key(summary, ("box_size", "box_size_m"))
        kw: dict[str, Any] = {}
        if isinstance(sep, (int, float)) and math.isfinite(sep) and sep > 0:
            kw["shoulder_separation"] = float(sep)
        if isinstance(top, (int, float)) and math.isfinite(top):
            kw["table_top"] = float(top)
        if isinstance(size, (int, float)) and size > 0:
            kw["box_size"] = (float(size), base.box_size[1], base.box_size[2])
        elif isinstance(size, (list, tuple)) and len(size) == 3:
            kw["box_size"] = tuple(float(v) for v in size)
        return cls(**{**base.__dict__, **kw})


def _find_key(obj: Any, names: Sequence[str], depth: int = 0) -> Any:
    """The first value stored under one of ``names`` in nested dicts/lists
    (breadth first, so a top-level key wins over a nested one)."""
    if depth > 8:
        return None
    if isinstance(obj, Mapping):
        for n in names:
            if n in obj:
                return obj[n]
        children: Iterable[Any] = obj.values()
    elif isinstance(obj, (list, tuple)):
        children = obj
    else:
        return None
    for child in children:
        if isinstance(child, (Mapping, list, tuple)):
            found = _find_key(child, names, depth + 1)
            if found is not None:
                return found
    return None


@dataclass
class Run:
    """One transfer's log as arrays (one row per control tick) and its
    summary.

    Vectors are in the frames of the log: joint angles in radians,
    ``force_est`` (the slave's estimated force, N) in S' (parallel to R),
    ``correction`` (the slave's accumulated correction, m), ``box_pos`` in
    R (m), ``box_rpy`` (radians, ``R = Rz(yaw) Ry(pitch) Rx(roll)``).
    ``internal`` is the ground-truth internal force (N) when the log has it,
    else ``None``; likewise ``tau_right`` (the master's torque readings,
    N m), ``target`` (the master's commanded box centre in R, m) and
    ``hold`` (1 while the master holds on a refused target) and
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
    #: Columns the loader did not map, by name.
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
        """The slave mode recorded in the summary ("" if absent)."""
        m = self.summary.get("slave", _find_key(self.summary, ("slave_mode", "mode")))
        if isinstance(m, Mapping):
            m = m.get("mode", "")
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
# Column matching.

_XYZ = ("x", "y", "z")
_RPY = ("roll", "pitch", "yaw")

# (field, width, prefixes, allowed named suffixes). Prefixes are tried in
# order, longest first where one is a prefix of another.
_GROUPS: tuple[tuple[str, int, tuple[str, ...], tuple[tuple[str, ...], ...]], ...] = (
    ("q_right", 7, ("q_right", "qright", "q_r", "right_q"), ()),
    ("q_left", 7, ("q_left", "qleft", "q_l", "left_q"), ()),
    ("tau_left", 7, ("tau_left", "tauleft", "tau_l", "left_tau", "torque_left"), ()),
    ("force_est", 3, ("force_est", "force_estimate", "f_est", "force"), (_XYZ,)),
    ("correction", 3, ("correction", "corr"), (_XYZ,)),
    ("box_pos", 3, ("box_pos", "box_position", "box_p", "box"), (_XYZ,)),
    ("box_rpy", 3, ("box_rpy", "box_rot", "box_euler", "box"), (_RPY,)),
    ("internal", 3, ("internal_force", "internal", "f_int"), (_XYZ,)),
    ("tau_right", 7, ("tau_right", "tauright", "tau_r", "right_tau", "torque_right"), ()),
    ("target", 3, ("target",), (_XYZ,)),
    ("sat_right", 7, ("sat_right",), ()),
    ("sat_left", 7, ("sat_left",), ()),
)
#: Optional one-column quantities (field, accepted names).
_SCALARS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("hold", ("hold",)),
    ("force_cond", ("force_cond", "force_condition")),
    ("slip_right", ("slip_right",)),
    ("slip_left", ("slip_left",)),
    ("contact_right", ("contact_right",)),
    ("contact_left", ("contact_left",)),
)
_REQUIRED = ("t", "phase", "q_right", "q_left", "tau_left", "force_est", "correction", "box_pos", "box_rpy")


def _norm(name: str) -> str:
    return name.strip().lower()


def _suffix_index(
    suffix: str, width: int, named: tuple[tuple[str, ...], ...]
) -> tuple[str, int] | None:
    """Classify a column-name suffix: ("num", i) for a digit, ("name", i) for
    a component name, None otherwise."""
    s = suffix.strip("_.[]() ")
    if s.isdigit():
        return ("num", int(s))
    for names in named:
        if s in names:
            return ("name", names.index(s))
    return None


def _match_group(
    names: Sequence[str], prefixes: Sequence[str], width: int, named: tuple[tuple[str, ...], ...]
) -> list[str] | None:
    """The ``width`` column names of a group, ordered, or None."""
    for prefix in prefixes:
        found: dict[tuple[str, int], str] = {}
        for name in names:
            n = _norm(name)
            if not n.startswith(prefix):
                continue
            rest = n[len(prefix):]
            if not rest or rest[0] not in "_.[(":
                continue
            key = _suffix_index(rest, width, named)
            if key is not None:
                found[key] = name
        for kind in ("name", "num"):
            items = sorted((i, nm) for (k, i), nm in found.items() if k == kind)
            if len(items) >= width:
                idx = [i for i, _ in items[:width]]
                # 0-based or 1-based consecutive indices.
                if kind == "name" or idx == list(range(idx[0], idx[0] + width)):
                    return [nm for _, nm in items[:width]]
    return None


def _phase_codes(values: npt.NDArray[Any]) -> tuple[npt.NDArray[np.int64], tuple[str, ...]]:
    """Integer phase codes and the names they index, from numbers or names."""
    names = list(PHASES)
    if values.dtype.kind in "fiu":
        v = np.asarray(values, dtype=float)
        if not np.all(np.isfinite(v)):
            raise ValueError("the phase column holds non-finite values")
        return np.rint(v).astype(np.int64), tuple(names)
    codes = np.empty(values.shape[0], dtype=np.int64)
    for i, raw in enumerate(values):
        s = str(raw).strip()
        try:
            codes[i] = int(float(s))
            continue
        except ValueError:
            pass
        key = s.lower().replace("-", "_").replace(" ", "_")
        if key not in names:
            names.append(key)
        codes[i] = names.index(key)
    return codes, tuple(names)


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
    cols = {str(k): _as_column(v) for k, v in columns.items()}
    names = list(cols)
    lower = {_norm(n): n for n in names}
    data: dict[str, Any] = {}
    used: set[str] = set()
    missing: list[str] = []

    optional = {k for k, _ in _SCALARS}
    for key, alts in (
        ("t", ("t", "time", "time_s", "t_s")),
        ("phase", ("phase", "phase_code")),
        *_SCALARS,
    ):
        hit = next((lower[a] for a in alts if a in lower), None)
        if hit is None:
            if key not in optional:
                missing.append(key)
        else:
            data[key] = cols[hit]
            used.add(hit)

    for fld, width, prefixes, named in _GROUPS:
        # A (N, width) array stored under the group's own name.
        whole = next((lower[p] for p in (fld, *prefixes) if p in lower), None)
        if whole is not None and cols[whole].ndim == 2 and cols[whole].shape[1] == width:
            data[fld] = np.asarray(cols[whole], dtype=float)
            used.add(whole)
            continue
        avail = [n for n in names if n not in used]
        group = _match_group(avail, prefixes, width, named)
        if group is None:
            if fld in _REQUIRED:
                missing.append(f"{fld}[{width}]")
            continue
        data[fld] = np.stack([np.asarray(cols[n], dtype=float) for n in group], axis=-1)
        used.update(group)

    if missing:
        raise ValueError(
            f"transfer log {source or ''} is missing columns: {', '.join(missing)} "
            f"(columns present: {', '.join(names) or 'none'})".replace("  ", " ")
        )

    t = np.asarray(data["t"], dtype=float).reshape(-1)
    phase, phase_names = _phase_codes(np.asarray(data["phase"]).reshape(-1))
    n = t.shape[0]
    for fld, arr in data.items():
        if np.asarray(arr).shape[0] != n:
            raise ValueError(f"transfer log column group {fld!r} has {np.asarray(arr).shape[0]} rows, t has {n}")
    extra = {k: v for k, v in cols.items() if k not in used}
    return Run(
        t=t,
        phase=phase,
        q_right=data["q_right"],
        q_left=data["q_left"],
        tau_left=data["tau_left"],
        force_est=data["force_est"],
        correction=data["correction"],
        box_pos=data["box_pos"],
        box_rpy=data["box_rpy"],
        internal=data.get("internal"),
        tau_right=data.get("tau_right"),
        target=data.get("target"),
        sat_right=data.get("sat_right"),
        sat_left=data.get("sat_left"),
        **{
            k: None if k not in data else np.asarray(data[k], dtype=float).reshape(-1)
            for k in optional
        },
        summary=dict(summary or {}),
        phase_names=phase_names,
        extra=extra,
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

