"""Campaigns: thousands of transfers over a grid of parameters, random
draws and seeds, on every local core or on a Ray cluster.

A spec is a dict, or a TOML or JSON file (by its extension), with the keys
``base`` (fixed parameters), ``grid`` (lists: every combination runs),
``random`` (``{"box_mass": {"uniform": [5.0, 15.0]}}``: drawn for each run
from its seed) and ``seeds`` (a count: seeds 0 to N - 1, a range
``{"first": F, "count": N}``, or a list of seeds); at most
1,000,000 runs (grid points times seeds) in all, a larger spec is refused
with how to split it::

    spec = {
        "base": {"sensor_noise": 0.5},
        "grid": {"slave": ["secant", "open-loop"], "calibration_error": [0.0, 0.005]},
        "random": {"box_mass": {"uniform": [5.0, 15.0]}},
        "seeds": 3,
    }
    table = melarm.campaign.run(spec, out="campaign")  # 2 x 2 x 3 = 12 runs

The parameters are the run options offered to campaigns: those of
:func:`melarm.run_options` whose ``surfaces`` include ``"campaign"`` (the
options of ``melarm transfer`` in snake case, the seed aside: each run's
seed comes from ``seeds``). Each run stores the ``melarm transfer`` command
that replays it alone (``table["command"]``); its id is a hash of its
parameters and seed. A malformed spec raises :class:`melarm.InvalidParameterError` naming
the key (``err.name``, e.g. ``"grid.box_mass"``) before anything runs or is
written.

``out`` receives ``runs.jsonl`` (one line per finished run, appended as it
finishes), ``spec.json``, ``report.csv``, ``refused.csv`` and
``campaign.svg``. A run that ``melarm transfer`` would refuse (an
unreachable goal, a path the planner refuses) is written as refused
(``"refused": true``, the reason in ``error``), listed in ``refused.csv``,
counted in the report's ``refused`` column and left out of its success
rates; the local backend checks every run's goal before any run starts and
warns on stderr, the Ray backend finds them as it runs them. Running the
same spec into the same ``out`` again skips what is there, so an
interrupted campaign loses nothing that finished.

Backends:

- ``"local"`` (default): the Rust runner on ``jobs`` threads (every core by
  default), the GIL released; the same as ``melarm campaign SPEC --out DIR``.
- ``"ray"`` (``pip install "melarm[ray]"``): batches of runs as Ray tasks.
  It uses the Ray already initialised in this process if there is one (your
  own ``ray.init(...)``, or the one an earlier call started), and leaves it
  running; otherwise it calls ``ray.init(address=ray_address)``: a local
  Ray without an address, the cluster at the address with one (``"auto"``
  on a node of the cluster, or ``"ray://head:10001"``). A Ray it started
  stays up for the next call, as Ray's own libraries leave the Ray they
  start: starting one takes seconds, often longer than a small campaign.
  Ray shuts it down when the interpreter exits; ``ray.shutdown()`` does so
  sooner. ``ray_address`` is only used to start Ray: a call whose
  ``ray_address`` differs from the address of the Ray an earlier call
  started raises ``ValueError`` (call ``ray.shutdown()`` first to change
  clusters), and a Ray you initialised yourself is used as it is. Every node
  needs this very melarm installed. Results are written as each batch comes
  back; a task whose worker dies is retried (``max_retries``); a failure
  that outlives the retries is raised after everything finished so far is
  written, and the next call resumes. The lines are the same, bit for bit,
  as the local backend's (``wall_time_s`` aside).

Progress (``progress=``), the same on both backends: ``True`` draws a bar
(runs done of the campaign's total, elapsed time, estimated time left) on
standard error when it is a terminal, and nothing otherwise (a log file
stays clean); a callable is called as ``progress(done, total)`` on the
calling thread once for each run written, ``done`` counting the runs a
previous call finished too, so that a notebook or a logger can show it::

    melarm.campaign.run(spec, "campaign", progress=lambda done, total: print(f"{done}/{total}"))

An exception raised by the callable stops the campaign as Ctrl-C does:
nothing new starts, what is written stays, and the next call resumes.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal, TextIO, Union

import numpy as np

from melarm import _melarm

__all__ = ["run", "load", "spec_json", "SUMMARY_COLUMNS"]

Spec = Union[Mapping[str, Any], str, "os.PathLike[str]"]

#: ``progress(done, total)``: called once for each run written.
ProgressCallback = Callable[[int, int], object]

#: The summary fields each table has a column of.
SUMMARY_COLUMNS: tuple[str, ...] = (
    "success",
    "failure_reason",
    "phase_reached",
    "internal_force_rms_n",
    "internal_force_peak_n",
    "box_goal_error_m",
    "box_final_error_m",
    "box_tilt_max_deg",
    "slave_load_share_mean",
    "sim_time_s",
)


def spec_json(spec: Spec) -> str:
    """The spec checked and normalised, as JSON text.

    Raises:
        InvalidParameterError: a malformed spec (``name`` is the key).
        TypeError: ``spec`` is neither a mapping nor a path.
    """
    if isinstance(spec, Mapping):
        try:
            text = json.dumps(spec, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise _melarm.InvalidParameterError(f"campaign spec, spec: not JSON data: {e}") from None
        return _melarm._campaign_spec(text)
    if isinstance(spec, (str, os.PathLike)):
        return _melarm._campaign_spec_file(spec)
    raise TypeError(f"spec must be a mapping or a path, got {type(spec).__name__}")


def run(
    spec: Spec,
    out: str | os.PathLike[str],
    *,
    backend: Literal["local", "ray"] = "local",
    ray_address: str | None = None,
    jobs: int | None = None,
    batch_size: int = 8,
    max_retries: int = 3,
    progress: bool | ProgressCallback = False,
    dataframe: bool = False,
) -> Any:
    """Runs every run of ``spec`` not yet in ``out`` and returns the whole
    campaign's table (see :func:`load`).

    Args:
        spec: a dict, or the path of a TOML or JSON spec.
        out: the campaign's directory (created; resumed when it holds the
            same campaign).
        backend: ``"local"`` or ``"ray"``.
        ray_address: the Ray cluster to join when this process has no Ray
            initialised yet (``backend="ray"`` only; see the module
            docstring).
        jobs: local threads (default: every core).
        batch_size: runs per Ray task.
        max_retries: Ray retries of a task whose worker died.
        progress: ``True``: a progress bar on stderr when it is a terminal;
            a callable: ``progress(done, total)`` once for each run written
            (see the module docstring).
        dataframe: return a pandas DataFrame instead of a dict of arrays.

    Raises:
        InvalidParameterError: a malformed spec, or ``out`` holds another
            campaign.
        ValueError: an unknown backend, ``jobs`` or ``batch_size`` below 1,
            ``ray_address`` without the Ray backend, or another address
            than that of the Ray an earlier call started.
        TypeError: ``progress`` neither a bool nor a callable.
    """
    text = spec_json(spec)
    if jobs is not None and jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs}")
    if batch_size < 1:
        raise ValueError(f"batch_size must be at least 1, got {batch_size}")
    if not (isinstance(progress, bool) or callable(progress)):
        raise TypeError(f"progress must be a bool or a callable, got {type(progress).__name__}")
    if backend == "local":
        if ray_address is not None:
            raise ValueError("ray_address needs backend='ray'")
        if callable(progress):
            _melarm._campaign_run(text, out, jobs or 0, False, progress)
        else:
            _melarm._campaign_run(text, out, jobs or 0, progress)
    elif backend == "ray":
        _run_ray(text, out, ray_address, batch_size, max_retries, progress)
    else:
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
    return load(out, dataframe=dataframe)


def _execute(runs: list[str]) -> list[str]:
    """A Ray task: runs executed by the Rust runner, their result lines."""
    from melarm import _melarm as m

    return m._campaign_execute(runs)


class _Bar:
    """The local backend's progress bar, drawn from Python for the Ray
    backend: ``{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}``
    on one line of ``stream``, cleared at the end."""

    def __init__(self, stream: TextIO, done: int, total: int) -> None:
        self.stream = stream
        self.start = time.monotonic()
        # The time left is estimated from the runs of this call only.
        self.first = done
        self.draw(done, total)

    @staticmethod
    def _duration(seconds: float) -> str:
        s = max(0, int(seconds))
        if s < 60:
            return f"{s}s"
        if s < 3600:
            return f"{s // 60}m {s % 60}s"
        return f"{s // 3600}h {s % 3600 // 60}m"

    def draw(self, done: int, total: int) -> None:
        filled = 40 * done // total if total else 40
        elapsed = time.monotonic() - self.start
        ran = done - self.first
        eta = elapsed / ran * (total - done) if ran else 0.0
        line = (
            f"{'█' * filled}{'░' * (40 - filled)} {done}/{total} runs, "
            f"{self._duration(elapsed)} elapsed, eta {self._duration(eta)}"
        )
        self.stream.write(f"\r\x1b[2K{line}")
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\r\x1b[2K")
        self.stream.flush()


# The Ray this module started (its session and the address it was started
# with), so that a later call can tell it from a Ray the caller started.
_started_ray: tuple[Any, str | None] | None = None


def _ray_session(ray: Any) -> Any:
    """What tells one Ray session from another: the job and the node ids
    (a node's id is drawn when it starts; job ids restart with a cluster)."""
    try:
        ctx = ray.get_runtime_context()
        return (ctx.get_job_id(), ctx.get_node_id())
    except Exception:  # noqa: BLE001 - an unknown session is no session
        return None


def _ensure_ray(ray: Any, address: str | None) -> None:
    """Starts Ray unless this process has it, and leaves it running."""
    global _started_ray
    if ray.is_initialized():
        session = _ray_session(ray)
        ours = _started_ray is not None and session is not None and _started_ray[0] == session
        if ours and _started_ray is not None and address is not None and address != _started_ray[1]:
            raise ValueError(
                f"Ray is already running here, started by an earlier call with "
                f"ray_address={_started_ray[1]!r}; call ray.shutdown() first to use "
                f"ray_address={address!r}"
            )
        return
    ray.init(address=address)
    _started_ray = (_ray_session(ray), address)


def _run_ray(
    text: str,
    out: str | os.PathLike[str],
    address: str | None,
    batch_size: int,
    max_retries: int,
    progress: bool | ProgressCallback,
) -> None:
    try:
        import ray  # type: ignore[import-untyped, unused-ignore]
    except ImportError:
        raise ImportError('backend="ray" needs Ray: pip install "melarm[ray]"') from None
    _ensure_ray(ray, address)
    # Every run's goal is checked here first, on this machine's cores, as
    # the local backend does: refused runs are written as refused (and
    # warned about) and never sent to the cluster.
    _melarm._campaign_refuse(text, out, 0)
    pending = _melarm._campaign_pending(text, out)
    total = _melarm._campaign_len(text)
    done = total - len(pending)
    bar = _Bar(sys.stderr, done, total) if progress is True and sys.stderr.isatty() else None
    task = ray.remote(max_retries=max_retries)(_execute)
    refs = [task.remote(pending[i : i + batch_size]) for i in range(0, len(pending), batch_size)]
    failure: BaseException | None = None
    try:
        while refs:
            ready, refs = ray.wait(refs, num_returns=1)
            try:
                lines = ray.get(ready[0])
            except Exception as e:  # noqa: BLE001 - keep the others' results
                failure = failure or e
                continue
            _melarm._campaign_append(text, out, lines)
            for _ in lines:
                done += 1
                if bar is not None:
                    bar.draw(done, total)
                elif callable(progress):
                    progress(done, total)
    except BaseException:
        # Ctrl-C, or the progress callback raised: nothing new is wanted.
        for r in refs:
            ray.cancel(r)
        raise
    finally:
        if bar is not None:
            bar.close()
    if failure is not None:
        raise failure
    _melarm._campaign_report(text, out)


def load(out: str | os.PathLike[str], *, dataframe: bool = False) -> Any:
    """The table of a campaign directory's ``runs.jsonl``, one entry per
    run, sorted by run index: a dict of 1-D numpy arrays (or a pandas
    DataFrame with ``dataframe=True``).

    Columns: ``id``, ``index``, ``seed``, ``command``, ``error`` (str: why a
    run was refused before it started, or ``""``), ``refused`` (bool: the
    run was refused before it started, and is in no success rate),
    ``wall_time_s``, one per
    spec parameter (``slave`` as str, ``goal`` as ``goal_x``, ``goal_y``,
    ``goal_z``, ``ideal`` as bool, numbers as float64), and the summary
    fields of :data:`SUMMARY_COLUMNS` (NaN or ``""`` for a refused run).
    """
    path = Path(out) / "runs.jsonl"
    records = []
    if path.exists():
        with path.open(encoding="utf-8") as f:
            for line in f:
                if line.endswith("\n"):  # a line cut short by a kill is not a result
                    records.append(json.loads(line))
    records.sort(key=lambda r: r["index"])
    table: dict[str, np.ndarray] = {
        "id": np.array([r["id"] for r in records], dtype=str),
        "index": np.array([r["index"] for r in records], dtype=np.int64),
        "seed": np.array([r["seed"] for r in records], dtype=np.uint64),
        "command": np.array([r["command"] for r in records], dtype=str),
        "error": np.array([r["error"] or "" for r in records], dtype=str),
        "refused": np.array([bool(r.get("refused")) for r in records], dtype=bool),
        "wall_time_s": np.array([r["wall_time_s"] for r in records], dtype=float),
    }
    names = sorted({k for r in records for k in r["params"]})
    for name in names:
        values = [r["params"].get(name) for r in records]
        if name == "goal":
            g = np.array([v if v is not None else [np.nan] * 3 for v in values], dtype=float)
            for k, axis in enumerate("xyz"):
                table[f"goal_{axis}"] = g[:, k] if len(g) else np.zeros(0)
        elif name == "slave":
            table[name] = np.array([v or "" for v in values], dtype=str)
        elif name == "ideal":
            table[name] = np.array([bool(v) for v in values], dtype=bool)
        else:
            table[name] = np.array([np.nan if v is None else v for v in values], dtype=float)
    for col in SUMMARY_COLUMNS:
        values = [(r["summary"] or {}).get(col) for r in records]
        if col == "success":
            table[col] = np.array([bool(v) for v in values], dtype=bool)
        elif col in ("failure_reason", "phase_reached"):
            table[col] = np.array([v or "" for v in values], dtype=str)
        else:
            table[col] = np.array([np.nan if v is None else v for v in values], dtype=float)
    if dataframe:
        try:
            import pandas as pd  # type: ignore[import-untyped, unused-ignore]
        except ImportError:
            raise ImportError("dataframe=True needs pandas: pip install pandas") from None
        return pd.DataFrame(table)
    return table
