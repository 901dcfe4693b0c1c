"""melarm.campaign: the issue's 12-run spec locally and on Ray (the same
lines bit for bit), resume after SIGINT (the command line killed at once,
the Python call stopped cleanly), replay through ``melarm transfer``, and
malformed specs refused before anything is written."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import melarm
import melarm.campaign

SPEC: dict[str, Any] = {
    "base": {"sensor_noise": 0.5},
    "grid": {"slave": ["secant", "open-loop"], "calibration_error": [0.0, 0.005]},
    "random": {"box_mass": {"uniform": [5.0, 15.0]}},
    "seeds": 3,
}
TOML = """\
base   = { sensor_noise = 0.5 }
grid   = { slave = ["secant", "open-loop"], calibration_error = [0.0, 0.005] }
random = { box_mass = { uniform = [5.0, 15.0] } }
seeds  = 3
"""
# 24 runs: long enough (about 2 s on two cores) to be interrupted.
LONGER = {**SPEC, "seeds": 6}


def lines(out: Path) -> list[str]:
    """runs.jsonl without the wall clock, sorted by run id."""
    rows = []
    for line in (out / "runs.jsonl").read_text().splitlines():
        r = json.loads(line)
        del r["wall_time_s"]
        rows.append(r)
    rows.sort(key=lambda r: r["id"])
    return [json.dumps(r, sort_keys=True) for r in rows]


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, np.ndarray]]:
    out = tmp_path_factory.mktemp("local")
    return out, melarm.campaign.run(SPEC, out, jobs=2)


@pytest.fixture(scope="module")
def longer(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The 24-run campaign, uninterrupted."""
    out = tmp_path_factory.mktemp("longer")
    melarm.campaign.run(LONGER, out, jobs=2)
    return out


def test_the_table_has_every_run_in_order(local: tuple[Path, dict[str, np.ndarray]]) -> None:
    out, t = local
    assert list(t["index"]) == list(range(12))
    assert len(set(t["id"])) == 12
    assert list(t["seed"][:4]) == [0, 1, 2, 0]
    assert set(t["slave"]) == {"secant", "open-loop"}
    assert ((t["box_mass"] >= 5.0) & (t["box_mass"] <= 15.0)).all()
    # The same seed draws the same box for every grid point.
    for s in range(3):
        assert len(set(t["box_mass"][t["seed"] == s])) == 1
    assert t["success"].all(), t["failure_reason"]
    assert np.isfinite(t["internal_force_rms_n"]).all()
    for f in ("spec.json", "runs.jsonl", "report.csv", "campaign.svg"):
        assert (out / f).exists(), f
    report = (out / "report.csv").read_text().splitlines()
    assert report[0].startswith("parameter,value,slave,runs,refused,successes,success_rate")
    # Per law: 2 calibration errors and the box masses in their bins.
    assert len(report) > 1 + 2 * 2


def test_a_toml_file_is_the_same_spec_as_the_dict(tmp_path: Path) -> None:
    path = tmp_path / "spec.toml"
    path.write_text(TOML)
    assert melarm.campaign.spec_json(path) == melarm.campaign.spec_json(SPEC)
    (tmp_path / "spec.json").write_text(json.dumps(SPEC))
    assert melarm.campaign.spec_json(tmp_path / "spec.json") == melarm.campaign.spec_json(SPEC)


def test_ray_gives_the_local_runs_bit_for_bit(local: tuple[Path, dict[str, np.ndarray]], tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        t = melarm.campaign.run(SPEC, tmp_path, backend="ray", batch_size=5)
    finally:
        ray.shutdown()
    assert lines(tmp_path) == lines(local[0])
    assert list(t["id"]) == list(local[1]["id"])
    assert (tmp_path / "report.csv").read_text() == (local[0] / "report.csv").read_text()


def wait_for_lines(path: Path, n: int, proc: subprocess.Popen[bytes], timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and path.read_text().count("\n") >= n:
            return
        assert proc.poll() is None, "the campaign ended before it could be interrupted"
        time.sleep(0.02)
    raise AssertionError(f"fewer than {n} runs after {timeout} s")


def assert_resumes_to(out: Path, reference: Path, interrupted: int) -> None:
    """``interrupted`` runs were there after the interruption; a rerun
    finishes the campaign with every run once, equal to ``reference``."""
    assert 0 < interrupted < 24
    assert melarm.cli_main(["campaign", str(out / "spec.toml"), "--out", str(out / "run"), "--quiet"]) == 0
    ids = [json.loads(line)["id"] for line in (out / "run" / "runs.jsonl").read_text().splitlines()]
    assert len(ids) == len(set(ids)) == 24
    assert lines(out / "run") == lines(reference)


def longer_spec(tmp_path: Path) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(TOML.replace("seeds  = 3", "seeds  = 6"))
    return path


def test_sigint_kills_the_command_line_and_a_rerun_resumes(tmp_path: Path, longer: Path) -> None:
    spec = longer_spec(tmp_path)
    runs = tmp_path / "run" / "runs.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "melarm", "campaign", str(spec), "--out", str(tmp_path / "run"), "--jobs", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    wait_for_lines(runs, 3, proc)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) != 0
    assert_resumes_to(tmp_path, longer, runs.read_text().count("\n"))


def test_ctrl_c_stops_a_python_campaign_cleanly_and_a_rerun_resumes(tmp_path: Path, longer: Path) -> None:
    spec = longer_spec(tmp_path)
    runs = tmp_path / "run" / "runs.jsonl"
    # Python's own Ctrl-C in the child even when this run inherited an ignored
    # SIGINT (a shell's background job), which Python would keep.
    code = (
        "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
        f"import melarm.campaign as c; c.run({str(spec)!r}, {str(tmp_path / 'run')!r}, jobs=2)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for_lines(runs, 3, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert b"KeyboardInterrupt" in err, err.decode()
    # The runs under way finished and were written whole.
    text = runs.read_text()
    assert text.endswith("\n")
    assert all(json.loads(line)["summary"] for line in text.splitlines())
    assert_resumes_to(tmp_path, longer, text.count("\n"))


def test_a_run_replays_alone_through_melarm_transfer(
    local: tuple[Path, dict[str, np.ndarray]], tmp_path: Path
) -> None:
    out, _ = local
    record = json.loads((out / "runs.jsonl").read_text().splitlines()[-1])
    args = record["command"].split()[1:] + ["--out", str(tmp_path), "--quiet"]
    assert melarm.cli_main(args) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    for k in ("wall_time_s", "real_time_factor", "config"):
        del summary[k]
    assert summary == record["summary"]


@pytest.mark.parametrize(
    ("spec", "key"),
    [
        ({"bsae": {"box_mass": 5.0}}, "bsae"),
        ({"base": {"box_mass": -5.0}}, "base.box_mass"),
        ({"grid": {}}, "grid"),
        ({"grid": {"box_mass": []}}, "grid.box_mass"),
        ({"grid": {"slave": ["secant"]}, "seeds": -1}, "seeds"),
    ],
)
def test_a_malformed_spec_names_its_key_and_writes_nothing(spec: dict[str, Any], key: str, tmp_path: Path) -> None:
    out = tmp_path / "out"
    with pytest.raises(melarm.InvalidParameterError, match=key.replace(".", r"\.")) as e:
        melarm.campaign.run(spec, out)
    assert e.value.name == key
    assert isinstance(e.value, ValueError)
    assert not out.exists()
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    assert melarm.cli_main(["campaign", str(path), "--out", str(out)]) == 2
    assert not out.exists()


def test_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="backend"):
        melarm.campaign.run(SPEC, tmp_path, backend="dask")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="jobs"):
        melarm.campaign.run(SPEC, tmp_path, jobs=0)
    with pytest.raises(ValueError, match="ray_address"):
        melarm.campaign.run(SPEC, tmp_path, ray_address="auto")
    with pytest.raises(TypeError):
        melarm.campaign.run(3, tmp_path)  # type: ignore[arg-type]
    with pytest.raises(melarm.InvalidParameterError, match="not JSON"):
        melarm.campaign.run({"base": {"box_mass": float("nan")}}, tmp_path)
    assert not (tmp_path / "runs.jsonl").exists()


def test_a_directory_of_another_campaign_is_refused(local: tuple[Path, dict[str, np.ndarray]]) -> None:
    with pytest.raises(melarm.InvalidParameterError, match="another campaign"):
        melarm.campaign.run({"seeds": 2}, local[0])


def test_dataframe_and_plot(local: tuple[Path, dict[str, np.ndarray]]) -> None:
    out, t = local
    pd = pytest.importorskip("pandas")
    df = melarm.campaign.load(out, dataframe=True)
    assert isinstance(df, pd.DataFrame) and len(df) == 12
    pytest.importorskip("matplotlib")
    from melarm import plot

    fig = plot.campaign(t)
    assert len(fig.axes) == 2
    assert "box_mass" in fig.axes[0].get_title() or "calibration_error" in fig.axes[0].get_title()
    fig = plot.campaign(out, "calibration_error")
    lines_ = fig.axes[0].get_lines()
    assert len(lines_) == 2  # one per law
    with pytest.raises(ValueError, match="column"):
        plot.campaign(t, "no_such")


# --- Progress and the Ray a call leaves running ----------------------------

#: 4 short runs.
SMALL: dict[str, Any] = {"grid": {"slave": ["secant", "open-loop"]}, "seeds": 2}


class Calls:
    """A progress callback that records its calls (and can stop the
    campaign by raising once ``stop_at`` runs are done)."""

    def __init__(self, stop_at: int | None = None) -> None:
        self.calls: list[tuple[int, int]] = []
        self.stop_at = stop_at

    def __call__(self, done: int, total: int) -> None:
        self.calls.append((done, total))
        if done == self.stop_at:
            raise RuntimeError("enough")


class Terminal:
    """A stand-in for a terminal's stderr: records what is written."""

    def __init__(self) -> None:
        self.text = ""

    def write(self, s: str) -> int:
        self.text += s
        return len(s)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return True


def test_the_progress_callback_is_called_once_per_run_and_counts_a_resumed_campaign(tmp_path: Path) -> None:
    every = Calls()
    melarm.campaign.run(SMALL, tmp_path / "all", jobs=2, progress=every)
    assert every.calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    # A callback that raises stops the campaign as Ctrl-C does: what was
    # written stays, and a rerun counts on from it.
    out = tmp_path / "stopped"
    first = Calls(stop_at=1)
    with pytest.raises(RuntimeError, match="enough"):
        melarm.campaign.run(SMALL, out, jobs=1, progress=first)
    assert first.calls == [(1, 4)]
    written = (out / "runs.jsonl").read_text().count("\n")
    assert 1 <= written < 4
    rest = Calls()
    melarm.campaign.run(SMALL, out, jobs=2, progress=rest)
    assert rest.calls == [(k, 4) for k in range(written + 1, 5)]
    assert lines(out) == lines(tmp_path / "all")
    with pytest.raises(TypeError, match="progress"):
        melarm.campaign.run(SMALL, out, progress="yes")  # type: ignore[arg-type]


def test_progress_bar_is_for_a_terminal_only(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    # Captured stderr is no terminal: no bar, on either backend's rule.
    melarm.campaign.run(SMALL, tmp_path, jobs=2, progress=True)
    assert capfd.readouterr().err == ""


def ray_job(ray: Any) -> Any:
    """The running Ray session: its job and its node (drawn at start)."""
    ctx = ray.get_runtime_context()
    return ctx.get_job_id(), ctx.get_node_id()


def test_a_ray_the_caller_started_is_reused_and_left_running(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        job = ray_job(ray)
        calls = Calls()
        melarm.campaign.run(SMALL, tmp_path / "a", backend="ray", batch_size=1, progress=calls)
        assert ray.is_initialized() and ray_job(ray) == job
        assert calls.calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
        # The bar, on a terminal: one drawing per run after the first.
        term = Terminal()
        monkeypatch.setattr(sys, "stderr", term)
        melarm.campaign.run(SMALL, tmp_path / "b", backend="ray", batch_size=3, ray_address="auto", progress=True)
        monkeypatch.undo()
        assert ray.is_initialized() and ray_job(ray) == job
        for k in range(5):
            assert term.text.count(f" {k}/4 runs, ") == 1, term.text
        assert term.text.endswith("\r\x1b[2K")  # cleared at the end
        assert lines(tmp_path / "a") == lines(tmp_path / "b")
    finally:
        ray.shutdown()


def test_a_ray_melarm_started_stays_up_for_the_next_call(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        ray.shutdown()
    try:
        melarm.campaign.run(SMALL, tmp_path / "a", backend="ray")
        assert ray.is_initialized()
        job = ray_job(ray)
        calls = Calls()
        melarm.campaign.run(SMALL, tmp_path / "b", backend="ray", progress=calls)
        assert ray.is_initialized() and ray_job(ray) == job
        assert calls.calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
        # Another cluster than the one it started on is refused, not
        # silently replaced by the running one.
        with pytest.raises(ValueError, match="ray.shutdown"):
            melarm.campaign.run(SMALL, tmp_path / "c", backend="ray", ray_address="ray://elsewhere:10001")
        assert ray.is_initialized() and ray_job(ray) == job
        assert not (tmp_path / "c").exists()
        # Ray shut down by the caller: the next call starts one again.
        ray.shutdown()
        melarm.campaign.run(SMALL, tmp_path / "c", backend="ray")
        assert ray.is_initialized()
    finally:
        ray.shutdown()


def test_a_refused_run_is_marked_and_in_no_rate_of_the_plot(tmp_path: Path) -> None:
    import melarm.plot

    spec = {"grid": {"goal": [[0.0, 0.6, -1.25], [0.0, 1.5, -1.2]]}, "seeds": 1}
    table = melarm.campaign.run(spec, tmp_path / "c")
    assert table["refused"].tolist() == [False, True]
    assert table["error"][0] == "" and table["error"][1] != ""
    assert table["success"].tolist() == [True, False]
    assert (tmp_path / "c" / "refused.csv").exists()
    assert melarm.campaign.load(tmp_path / "c")["refused"].tolist() == [False, True]
    # The refused goal has no success rate (NaN), not a rate of 0.
    fig = melarm.plot.campaign(table, "goal_y")
    rate = fig.axes[0].lines[0].get_ydata()
    assert rate[0] == 1.0 and np.isnan(rate[1])


def test_ray_refuses_the_same_runs_before_sending_any(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    ray = pytest.importorskip("ray")
    spec = {"grid": {"goal": [[0.0, 0.6, -1.25], [0.0, 1.5, -1.2]]}, "seeds": 2}
    melarm.campaign.run(spec, tmp_path / "local")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        capfd.readouterr()
        melarm.campaign.run(spec, tmp_path / "ray", backend="ray", batch_size=1)
        err = capfd.readouterr().err
    finally:
        ray.shutdown()
    assert "2 of 4 runs refused before starting" in err
    assert lines(tmp_path / "ray") == lines(tmp_path / "local")
    assert (tmp_path / "ray" / "refused.csv").read_text() == (tmp_path / "local" / "refused.csv").read_text()


def test_an_in_process_campaign_leaves_ctrl_c_to_python(tmp_path: Path) -> None:
    # melarm.cli_main in a Python session installs no signal handler (one
    # could never be removed): a Ctrl-C afterwards is Python's own. The
    # session's own handler first, even when this run inherited an ignored
    # SIGINT (a shell's background job), which Python would keep.
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        ctrl_c_after_a_campaign(tmp_path)
    finally:
        signal.signal(signal.SIGINT, before)


def ctrl_c_after_a_campaign(tmp_path: Path) -> None:
    (tmp_path / "spec.json").write_text(json.dumps({"seeds": 1}))
    assert melarm.cli_main(["campaign", str(tmp_path / "spec.json"), "--out", str(tmp_path / "c"), "--quiet"]) == 0
    with pytest.raises(KeyboardInterrupt):
        signal.raise_signal(signal.SIGINT)
        time.sleep(5)
