"""Run (or read) transfers, save the figures as PNG and the 3D viewer as HTML.

    pip install "melarm[plot,viz]"

    # With the simulator in the Python package (melarm.simulate_transfer):
    python python/examples/transfer_plots.py --out figures

    # From folders the command line wrote (one per slave mode, or just one):
    melarm transfer --slave secant     --calibration-error 0.005 --sensor-noise 0.5 --out runs/secant
    melarm transfer --slave open-loop  --calibration-error 0.005 --sensor-noise 0.5 --out runs/open-loop
    melarm transfer --slave admittance --calibration-error 0.005 --sensor-noise 0.5 --out runs/admittance
    python python/examples/transfer_plots.py runs/secant runs/open-loop runs/admittance --out figures

Writes ``fig3_workspace.png``, ``fig5_lowest_elbow.png``,
``fig11_correction_path.png``, ``internal_force.png``, one
``overview_<mode>.png`` per run, and ``transfer_<mode>.html`` (open it in a
browser: it plays offline). Fig 8 needs the simulator's joint-4 sweep, so it
is drawn here from the model alone when no sweep data are given (theory
against itself plus the default 0.5 N m noise, as a placeholder), and only
with ``--fig8``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

import melarm
import melarm.plot as mp
import melarm.viz as mv

MODES = ("secant", "open-loop", "admittance")


def simulate(calibration_error: float, sensor_noise: float, seed: int) -> dict[str, Any]:
    """One transfer per slave mode with ``melarm.simulate_transfer``."""
    sim = getattr(melarm, "simulate_transfer", None)
    if sim is None:
        raise SystemExit(
            "this melarm has no simulate_transfer yet: pass folders written by "
            "`melarm transfer --out DIR` on the command line instead"
        )
    runs = {}
    for mode in MODES:
        print(f"simulating a transfer, slave {mode} ...", flush=True)
        runs[mode] = sim(slave=mode, calibration_error=calibration_error, sensor_noise=sensor_noise, seed=seed)
    return runs


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="*", help="transfer output folders (default: simulate one per slave mode)")
    p.add_argument("--out", default="figures", help="folder for the PNG and HTML files (default: figures)")
    p.add_argument("--calibration-error", type=float, default=0.005)
    p.add_argument("--sensor-noise", type=float, default=0.5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--fig8", action="store_true", help="also draw a model-only Fig 8 placeholder")
    p.add_argument("--dpi", type=int, default=120)
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    if a.runs:
        loaded = [mp.load_run(d) for d in a.runs]
        runs: dict[str, Any] = {}
        for i, r in enumerate(loaded):
            runs[r.mode or Path(a.runs[i]).name or f"run{i + 1}"] = r
    else:
        runs = simulate(a.calibration_error, a.sensor_noise, a.seed)

    def save(fig: Any, name: str) -> None:
        path = out / name
        fig.savefig(path, dpi=a.dpi)
        print(f"wrote {path}")

    first = mp.load_run(next(iter(runs.values())))
    save(mp.workspace(layout=first.layout), "fig3_workspace.png")
    save(mp.lowest_elbow(), "fig5_lowest_elbow.png")
    if a.fig8:
        t4 = np.linspace(-1.0, 1.0, 200)
        theory = mp.joint4_theory(melarm.Arm("right"), t4)
        noisy = theory + np.random.default_rng(a.seed).normal(0, a.sensor_noise, t4.shape)
        save(mp.torque_vs_sensor(t4, theory, noisy), "fig8_placeholder.png")
    save(mp.correction_path(runs), "fig11_correction_path.png")
    save(mp.internal_force(runs), "internal_force.png")
    for mode, run in runs.items():
        save(mp.transfer_overview(run), f"overview_{mode}.png")
        html = mv.save_html(run, out / f"transfer_{mode}.html")
        print(f"wrote {html}")
        r = mp.load_run(run)
        s = r.summary
        if s:
            print(
                f"  {mode}: success={s.get('success')} goal error={1000 * float(s.get('box_goal_error_m', float('nan'))):.1f} mm "
                f"internal force RMS={float(s.get('internal_force_rms_n', float('nan'))):.1f} N"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
