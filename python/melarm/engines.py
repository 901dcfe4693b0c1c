"""The same transfer on two physics engines: :func:`compare_engines`.

A simulated result is believed when two independent engines give it.
melarm's transfer runs on rapier (built in) and on MuJoCo
(``engine="mujoco"``, the ``melarm[mujoco]`` extra) with the same
controllers, servo law, actuator lag and sensor models, drawn from the same
seeds: what differs is the physics under them (the contact and grip model,
the integrator). :func:`compare_engines` runs both on the same seeds and
reports, per seed and over all of them, how far apart the engines land::

    import melarm.engines
    c = melarm.engines.compare_engines(seeds=range(20), out="engines")
    c.summary["same_success"], c.summary["goal_error_diff_max_mm"]

``out`` gets ``engines.csv`` (a row per seed and engine), ``engines.json``
(every figure), ``engines.md`` (the agreement table) and, with matplotlib,
``engines.svg`` (both engines' internal force on one seed).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

import melarm
from melarm._run import Run, load_run

#: The engines compared, rapier first (the reference).
ENGINES: tuple[Literal["rapier"], Literal["mujoco"]] = ("rapier", "mujoco")

#: The log's phase number of "transfer" (the master moving the box).
_TRANSFER = 2

#: The agreement a comparison is held to at the defaults: the goal errors
#: within 1 mm, the internal force's RMS within 20 %, the slave's load share
#: within 0.05, the torques held during the carry within 2 %.
TOLERANCES = {
    "goal_error_diff_mm": 1.0,
    "internal_rms_rel": 0.20,
    "load_share_diff": 0.05,
    "held_torque_rel": 0.02,
}


def carry(log: Mapping[str, npt.NDArray[np.float64]]) -> npt.NDArray[np.bool_]:
    """The sensing ticks of the carry: the transfer phase while the box is
    up in the air, within a tenth of its highest lift (the hands alone hold
    it: it has left the table and not yet come down to it)."""
    moving = log["phase"] == _TRANSFER
    if not moving.any():
        return moving
    z = log["box_z"]
    z0, top = z[0], z[moving].max()
    if top - z0 < 1e-3:
        return np.zeros_like(moving)
    return moving & (z >= z0 + 0.9 * (top - z0))


def held_torques(log: Mapping[str, npt.NDArray[np.float64]]) -> npt.NDArray[np.float64] | None:
    """The torque sensors' mean over the carry (:func:`carry`), right 1..7
    then left 1..7, N m; ``None`` when the run never carried the box."""
    held = carry(log)
    if not held.any():
        return None
    cols = [f"tau_right_{i}" for i in range(1, 8)] + [f"tau_left_{i}" for i in range(1, 8)]
    return np.array([float(np.mean(log[c][held])) for c in cols])


def _row(seed: int, engine: str, result: Any, seconds: float) -> dict[str, Any]:
    s = result.summary
    held = held_torques(result.log)
    return {
        "seed": seed,
        "engine": engine,
        "success": bool(s["success"]),
        "failure": s["failure_reason"] or "",
        "goal_error_mm": 1e3 * s["box_goal_error_m"],
        "tilt_max_deg": s["box_tilt_max_deg"],
        "internal_rms_n": s["internal_force_rms_n"],
        "internal_peak_n": s["internal_force_peak_n"],
        "squeeze_rms_n": s["squeeze_rms_n"],
        "load_share": s["slave_load_share_mean"],
        "held_torques": None if held is None else held.tolist(),
        "wall_s": seconds,
        "sim_s": s["sim_time_s"],
    }


def _mean(rows: Iterable[Mapping[str, Any]], engine: str, key: str) -> float:
    """The mean of ``key`` over the rows of ``engine``."""
    return float(np.mean([r[key] for r in rows if r["engine"] == engine]))


def _rel(a: float, b: float) -> float:
    """``|a - b| / |b|`` (NaN for b 0)."""
    return abs(a - b) / abs(b) if b != 0 else math.nan


@dataclass
class EngineComparison:
    """Both engines on the same seeds.

    Attributes:
        rows: a dict per seed and engine (``seed``, ``engine``, ``success``,
            ``failure``, ``goal_error_mm``, ``tilt_max_deg``,
            ``internal_rms_n``, ``internal_peak_n``, ``squeeze_rms_n``,
            ``load_share``, ``held_torques`` (14 N m, or None), ``wall_s``,
            ``sim_s``).
        pairs: a dict per seed of the differences (MuJoCo against rapier):
            ``same_success``, ``goal_error_diff_mm``, ``tilt_diff_deg``,
            ``internal_rms_rel``, ``internal_peak_rel``,
            ``load_share_diff``, ``held_torque_rel`` (the norm of the
            difference of the 14 held torques over the norm of rapier's).
        summary: the worst of each difference over the seeds
            (``..._max``), the difference of the engines' means over the
            seeds (``internal_rms_mean_rel``, ``load_share_mean_diff``,
            ``goal_error_mean_diff_mm``, and ``held_torque_rel_mean``, the
            seeds' mean), the success counts, each engine's mean wall time
            per run, and ``agree``: whether every seed's differences are
            within :data:`TOLERANCES`.
        traces: the internal force's magnitude against time on
            ``trace_seed``, per engine (``t``, ``internal``).
        runs: the trace seed's run on each engine, as
            :func:`melarm.plot.load_run` gives it.
    """

    rows: list[dict[str, Any]]
    pairs: list[dict[str, Any]]
    summary: dict[str, Any]
    traces: dict[str, dict[str, npt.NDArray[np.float64]]] = field(default_factory=dict)
    trace_seed: int = 0
    options: dict[str, Any] = field(default_factory=dict)
    runs: dict[str, Run] = field(default_factory=dict)

    def table(self) -> str:
        """The agreement as a Markdown table: each figure's mean on each
        engine, the difference of the means, the worst seed's difference,
        and the tolerance the worst seed is held to."""
        s = self.summary
        n = s["seeds"]

        def mean(engine: str, key: str) -> float:
            return _mean(self.rows, engine, key)

        def pct(v: float) -> str:
            return f"{100 * v:.1f} %"

        lines = [
            "| figure | rapier (mean) | MuJoCo (mean) | means differ by | worst seed differs by | tolerance |",
            "|---|---|---|---|---|---|",
            f"| successes | {s['successes_rapier']} of {n} | {s['successes_mujoco']} of {n} | | "
            f"{'none: the same seeds' if s['same_success'] else 'different seeds'} | the same seeds |",
            f"| box's goal error (mm) | {mean('rapier', 'goal_error_mm'):.2f} | {mean('mujoco', 'goal_error_mm'):.2f} "
            f"| {s['goal_error_mean_diff_mm']:.2f} mm | {s['goal_error_diff_max_mm']:.2f} mm | 1 mm |",
            f"| largest tilt (deg) | {mean('rapier', 'tilt_max_deg'):.3f} | {mean('mujoco', 'tilt_max_deg'):.3f} "
            f"| | {s['tilt_diff_max_deg']:.3f} deg | |",
            f"| internal force RMS (N) | {mean('rapier', 'internal_rms_n'):.2f} | {mean('mujoco', 'internal_rms_n'):.2f} "
            f"| {pct(s['internal_rms_mean_rel'])} | {pct(s['internal_rms_rel_max'])} | 20 % |",
            f"| internal force peak (N) | {mean('rapier', 'internal_peak_n'):.1f} | {mean('mujoco', 'internal_peak_n'):.1f} "
            f"| | {pct(s['internal_peak_rel_max'])} | |",
            f"| slave's load share | {mean('rapier', 'load_share'):.3f} | {mean('mujoco', 'load_share'):.3f} "
            f"| {s['load_share_mean_diff']:.3f} | {s['load_share_diff_max']:.3f} | 0.05 |",
            f"| torques held in the carry | | | {pct(s['held_torque_rel_mean'])} (mean of the seeds) "
            f"| {pct(s['held_torque_rel_max'])} | 2 % |",
            f"| wall time per run (s) | {s['wall_s_rapier']:.2f} | {s['wall_s_mujoco']:.2f} | | | |",
        ]
        return "\n".join(lines) + "\n"

    def write(self, out: str | Path) -> Path:
        """Writes ``engines.csv``, ``engines.json``, ``engines.md`` and (with
        matplotlib) ``engines.svg`` into ``out``; returns ``out``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        keys = [k for k in self.rows[0] if k != "held_torques"] if self.rows else []
        with open(out / "engines.csv", "w") as f:
            f.write(",".join(keys) + "\n")
            for r in self.rows:
                f.write(",".join(_csv(r[k]) for k in keys) + "\n")
        doc = {"options": self.options, "summary": self.summary, "pairs": self.pairs, "rows": self.rows}
        (out / "engines.json").write_text(json.dumps(doc, indent=1, default=repr) + "\n")
        (out / "engines.md").write_text(self.table())
        try:
            from melarm.plot.engines import internal_force_traces
        except ImportError:
            return out
        fig = internal_force_traces(self)
        fig.savefig(out / "engines.svg")
        return out


def _csv(v: Any) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return repr(v)
    s = str(v)
    return f'"{s}"' if ("," in s or '"' in s) else s


def compare_engines(
    seeds: Iterable[int] = range(20),
    *,
    out: str | Path | None = None,
    trace_seed: int | None = None,
    **options: Any,
) -> EngineComparison:
    """Runs the transfer on rapier and on MuJoCo on each of ``seeds`` with
    the same ``options`` (the keyword arguments of
    :func:`melarm.simulate_transfer`, ``slave`` included; the defaults are
    the realistic robot) and compares them (see :class:`EngineComparison`).

    Args:
        seeds: the seeds, each run on both engines.
        out: a directory to write the comparison into
            (:meth:`EngineComparison.write`); ``None`` writes nothing.
        trace_seed: the seed whose internal-force traces are kept (default
            the first).
        **options: as :func:`melarm.simulate_transfer`; ``engine`` and
            ``seed`` are the comparison's own.

    Raises:
        TypeError: ``engine`` or ``seed`` among ``options``.
        ImportError: MuJoCo is not installed (``pip install 'melarm[mujoco]'``).
        ValueError: no seeds.
        GoalRefusedError, InvalidParameterError: as ``simulate_transfer``.
    """
    for own in ("engine", "seed"):
        if own in options:
            raise TypeError(f"compare_engines runs every engine on every seed: do not pass {own}=")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("compare_engines needs at least one seed")
    trace_seed = seeds[0] if trace_seed is None else int(trace_seed)
    rows: list[dict[str, Any]] = []
    pairs: list[dict[str, Any]] = []
    traces: dict[str, dict[str, npt.NDArray[np.float64]]] = {}
    runs: dict[str, Run] = {}
    for seed in seeds:
        by: dict[str, dict[str, Any]] = {}
        for engine in ENGINES:
            t0 = time.perf_counter()
            r = melarm.simulate_transfer(engine=engine, seed=seed, **options)
            row = _row(seed, engine, r, time.perf_counter() - t0)
            rows.append(row)
            by[engine] = row
            if seed == trace_seed:
                log = r.log
                f = np.sqrt(log["internal_x"] ** 2 + log["internal_y"] ** 2 + log["internal_z"] ** 2)
                traces[engine] = {"t": log["t"].copy(), "internal": f}
                # The run itself, for the figure's phase bands.
                runs[engine] = load_run(r)
        a, b = by["mujoco"], by["rapier"]
        held = math.nan
        if a["held_torques"] is not None and b["held_torques"] is not None:
            ta, tb = np.array(a["held_torques"]), np.array(b["held_torques"])
            held = float(np.linalg.norm(ta - tb) / np.linalg.norm(tb))
        pairs.append(
            {
                "seed": seed,
                "same_success": a["success"] == b["success"],
                "goal_error_diff_mm": abs(a["goal_error_mm"] - b["goal_error_mm"]),
                "tilt_diff_deg": abs(a["tilt_max_deg"] - b["tilt_max_deg"]),
                "internal_rms_rel": _rel(a["internal_rms_n"], b["internal_rms_n"]),
                "internal_peak_rel": _rel(a["internal_peak_n"], b["internal_peak_n"]),
                "load_share_diff": abs(a["load_share"] - b["load_share"]),
                "held_torque_rel": held,
            }
        )

    def worst(key: str) -> float:
        vals = [p[key] for p in pairs]
        return math.nan if any(math.isnan(v) for v in vals) else max(vals)

    summary: dict[str, Any] = {
        "seeds": len(seeds),
        "successes_rapier": sum(r["success"] for r in rows if r["engine"] == "rapier"),
        "successes_mujoco": sum(r["success"] for r in rows if r["engine"] == "mujoco"),
        "same_success": all(p["same_success"] for p in pairs),
        "goal_error_diff_max_mm": worst("goal_error_diff_mm"),
        "tilt_diff_max_deg": worst("tilt_diff_deg"),
        "internal_rms_rel_max": worst("internal_rms_rel"),
        "internal_peak_rel_max": worst("internal_peak_rel"),
        "load_share_diff_max": worst("load_share_diff"),
        "held_torque_rel_max": worst("held_torque_rel"),
        "wall_s_rapier": _mean(rows, "rapier", "wall_s"),
        "wall_s_mujoco": _mean(rows, "mujoco", "wall_s"),
    }

    def mean(engine: str, key: str) -> float:
        return _mean(rows, engine, key)

    # Over the seeds: the engines' means against each other (what a study
    # of many seeds reports), beside the worst seed above.
    summary["internal_rms_mean_rel"] = _rel(mean("mujoco", "internal_rms_n"), mean("rapier", "internal_rms_n"))
    summary["load_share_mean_diff"] = abs(mean("mujoco", "load_share") - mean("rapier", "load_share"))
    summary["goal_error_mean_diff_mm"] = abs(mean("mujoco", "goal_error_mm") - mean("rapier", "goal_error_mm"))
    summary["held_torque_rel_mean"] = float(np.mean([p["held_torque_rel"] for p in pairs]))
    summary["agree"] = bool(
        summary["same_success"]
        and summary["goal_error_diff_max_mm"] <= TOLERANCES["goal_error_diff_mm"]
        and summary["internal_rms_rel_max"] <= TOLERANCES["internal_rms_rel"]
        and summary["load_share_diff_max"] <= TOLERANCES["load_share_diff"]
        and summary["held_torque_rel_max"] <= TOLERANCES["held_torque_rel"]
    )
    c = EngineComparison(rows, pairs, summary, traces, trace_seed, {"seeds": seeds, **options}, runs)
    if out is not None:
        c.write(out)
    return c


def slave_gain(comparisons: Mapping[str, EngineComparison]) -> str:
    """The slave law against open loop on each engine, as a Markdown table:
    the mean internal force RMS over the seeds of each law's comparison
    (``comparisons`` by law name) and the ratio of open loop's to the
    law's."""
    def mean(c: EngineComparison, engine: str) -> float:
        return _mean(c.rows, engine, "internal_rms_n")

    laws = [k for k in comparisons if k != "open-loop"]
    lines = ["| law | rapier: internal force RMS (N) | MuJoCo: internal force RMS (N) |", "|---|---|---|"]
    for law in [*laws, "open-loop"]:
        c = comparisons[law]
        lines.append(f"| {law} | {mean(c, 'rapier'):.1f} | {mean(c, 'mujoco'):.1f} |")
    if "open-loop" in comparisons:
        o = comparisons["open-loop"]
        for law in laws:
            c = comparisons[law]
            lines.append(
                f"| open loop / {law} | {mean(o, 'rapier') / mean(c, 'rapier'):.2f}x "
                f"| {mean(o, 'mujoco') / mean(c, 'mujoco'):.2f}x |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m melarm.engines [--seeds N] [--out DIR]``: the secant
    slave and open loop on both engines over seeds 0..N-1 (default 20),
    and the secant slave with frictionless joints (``--joint-friction 0``),
    written to ``DIR`` (default ``engines``): ``secant/``, ``open-loop/``
    and ``frictionless/`` (each :meth:`EngineComparison.write`),
    ``engines.md`` (the agreement table of the secant law, the slave's gain
    on each engine, the agreement with frictionless joints) and
    ``engines.svg`` (the secant law's traces)."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m melarm.engines", description=main.__doc__)
    p.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 (default 20)")
    p.add_argument("--out", default="engines", help="output directory (default engines)")
    a = p.parse_args(argv)
    if a.seeds < 1:
        p.error("--seeds must be at least 1")
    out = Path(a.out)
    runs = {}
    for law in ("secant", "open-loop"):
        runs[law] = compare_engines(seeds=range(a.seeds), slave=law, out=out / law)
    # The same seeds with frictionless joints: how much of the difference
    # is the engines' joint friction.
    frictionless = compare_engines(seeds=range(a.seeds), joint_friction=0.0, out=out / "frictionless")
    (out / "engines.md").write_text(
        runs["secant"].table() + "\n" + slave_gain(runs) + "\n" + frictionless.table()
    )
    svg = out / "secant" / "engines.svg"
    if svg.exists():
        (out / "engines.svg").write_bytes(svg.read_bytes())
    print((out / "engines.md").read_text(), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
