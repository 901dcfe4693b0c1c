"""docs/batch-bandwidth.md is what benches/batch_bandwidth.py writes: its
header, rows the generator's row list holds, and numbers consistent with
each other; and the generator itself on synthetic criterion results. No
timing is asserted."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[2]


def generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location("batch_bandwidth", ROOT / "benches/batch_bandwidth.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    # dataclasses looks the module up by name.
    sys.modules["batch_bandwidth"] = mod
    spec.loader.exec_module(mod)
    return mod


def table(md: str) -> list[list[str]]:
    """The table's body rows, split into cells."""
    lines = md.splitlines()
    gen = generator()
    start = lines.index(gen.HEADER[0])
    assert lines[start + 1] == gen.HEADER[1]
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines[start + 2 :] if line.startswith("|")]


def check_consistent(md: str) -> None:
    gen = generator()
    known = {(b.what, f"`{g}`"): b for g, b in gen.row_list()}
    order = [(b.what, f"`{g}`") for g, b in gen.row_list()]
    lines = md.splitlines()
    assert lines[0].strip() and "logical CPUs" in lines[0], lines[0]
    bw_line = next(line for line in lines if line.startswith("Write bandwidth"))
    large = float(bw_line.split("256 MiB ")[1].split(";")[0].rstrip("."))
    rows = table(md)
    assert rows, "no rows"
    seen = []
    for what, group, b_in, b_out, rate, gbs, of_large, of_same in rows:
        assert (what, group) in known, (what, group)
        seen.append((what, group))
        assert int(b_in) > 0 and int(b_out) > 0
        assert rate.endswith(" M")
        # GB/s is the bytes times the rate (to the rounding shown).
        want = (int(b_in) + int(b_out)) * float(rate[:-2]) * 1e6 / 1e9
        assert abs(float(gbs) - want) <= 0.01 + want * 0.001 + (int(b_in) + int(b_out)) * 0.05e6 / 1e9
        frac = float(of_large.rstrip("%")) / 100
        assert abs(frac - float(gbs) / large) <= 0.006 + 0.05 * frac, (what, group)
        if of_same:
            assert of_same.endswith("%")
    # In the generator's order, each row once.
    assert seen == [k for k in order if k in seen]
    assert len(set(seen)) == len(seen)


def test_the_generated_file_is_well_formed() -> None:
    md = (ROOT / "docs/batch-bandwidth.md").read_text(encoding="utf-8")
    check_consistent(md)
    # The FK rows of both layouts are there for the level the file has.
    whats = {r[0] for r in table(md)}
    assert "`fk_into` (rows)" in whats and "`fk_into_soa` (columns)" in whats


def test_the_generator_on_synthetic_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    gen = generator()
    slots = {
        "f64x3": 24, "f64x7": 56, "f64x9": 72, "f64x21": 168, "f64x36": 288,
        "Vec3": 24, "Mat3": 72, "Joints": 56, "Result<Joints>": 64, "Result<IkSolution>": 96,
        "Result<ForceEstimate>": 48,
    }
    (tmp_path / "melarm-batch-sizes.json").write_text(json.dumps({"items": 10000, "slots": slots}))

    def put(group: str, bench_id: str, ns: float, run: str = "new") -> None:
        d = tmp_path / group / bench_id / run
        d.mkdir(parents=True, exist_ok=True)
        est = {"mean": {"point_estimate": ns * 1.1}, "slope": {"point_estimate": ns}}
        (d / "estimates.json").write_text(json.dumps(est))

    put("bandwidth", "write_large", (256 << 20) / 10.0)  # 10 B/ns = 10 GB/s
    put("bandwidth", "write_2880000", 2880000 / 20.0)
    for g, b in gen.row_list():
        if g != "batch_avx512":
            put(g, b.id, 1e6, "run1")
            put(g, b.id, 2e6, "run2")
    out = tmp_path / "out.md"
    monkeypatch.setattr(sys, "argv", ["x", "--criterion", str(tmp_path), "--runs", "run1", "run2", "--out", str(out)])
    gen.main()
    md = out.read_text(encoding="utf-8")
    check_consistent(md)
    rows = table(md)
    assert len(rows) == len(gen.BATCH) + 2 * len(gen.PER_LEVEL)
    fk = next(r for r in rows if r[0] == "`fk_into` (rows)")
    # 10,000 postures in the lower time (1 ms), 344 bytes each.
    assert fk[2:6] == ["56", "288", "10.0 M", "3.44"]
    assert fk[6:] == ["34%", "17%"]
    assert "the lowest of runs run1, run2" in md.splitlines()[0]
