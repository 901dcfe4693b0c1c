"""The run options are declared once, in the simulator: every surface that
Python sees (``simulate_transfer``'s and ``Transfer``'s keywords, their
type stubs, the campaign parameters, the gym environment, the console
script's flags) offers each option the declaration offers it on."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import melarm
import melarm.campaign

OPTIONS = melarm.run_options()
PYTHON = [o for o in OPTIONS if "python" in o["surfaces"]]
#: ``goal`` and ``slave`` take Python objects of their own and come first.
KEYWORDS = [o["name"] for o in PYTHON if o["name"] not in ("goal", "slave")]
STUB = Path(melarm.__file__).parent / "_melarm.pyi"


def _stub_function(name: str, cls: str | None = None) -> ast.FunctionDef:
    tree = ast.parse(STUB.read_text())
    body = tree.body
    if cls is not None:
        body = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls).body
    return next(n for n in body if isinstance(n, ast.FunctionDef) and n.name == name)


def _sample(o: dict[str, Any]) -> Any:
    """A value of the option's kind that a run accepts."""
    special = {"physics_hz": 960.0, "calibration_error": 0.001, "control_jitter": 0.01}
    by_kind = {
        "flag": True,
        "seed": 3,
        "law": "open-loop",
        "engine": "mujoco",
        "point": [0.0, 0.6, -1.25],
        "push": [(1.0, 1.5, 0.0, 0.0, -100.0)],
    }
    return special.get(o["name"], by_kind.get(o["kind"], 0.1))


def test_the_declaration_is_whole() -> None:
    names = [o["name"] for o in OPTIONS]
    assert len(set(names)) == len(names)
    for o in OPTIONS:
        assert o["flag"] == "--" + o["name"].replace("_", "-")
        assert o["doc"] and o["default"] and o["surfaces"], o
    assert "plan_margin" in KEYWORDS


@pytest.mark.parametrize(("function", "cls"), [("simulate_transfer", None), ("__new__", "Transfer")])
def test_the_stubs_list_every_keyword(function: str, cls: str | None) -> None:
    f = _stub_function(function, cls)
    positional = [a.arg for a in f.args.args if a.arg != "cls"]
    assert positional == ["goal", "slave"]
    assert [a.arg for a in f.args.kwonlyargs] == KEYWORDS


@pytest.mark.parametrize("name", KEYWORDS)
def test_every_keyword_is_taken_and_sets_the_configuration(name: str) -> None:
    option = next(o for o in OPTIONS if o["name"] == name)
    base = melarm.Transfer().config
    changed = melarm.Transfer(**{name: _sample(option)}).config
    assert changed != base, name
    # None keeps the default.
    assert melarm.Transfer(**{name: None}).config == base


def test_an_unknown_keyword_is_a_type_error_naming_the_options() -> None:
    with pytest.raises(TypeError, match="plan_margin"):
        melarm.Transfer(plan_margn=3.0)
    with pytest.raises(TypeError):
        melarm.simulate_transfer(None, "secant", 0.005)  # type: ignore[misc]
    with pytest.raises(ValueError, match="sensor_noise must be a number"):
        melarm.Transfer(sensor_noise="loud")  # type: ignore[arg-type]


def test_the_plan_margin_is_refused_by_its_python_name() -> None:
    with pytest.raises(melarm.InvalidParameterError) as e:
        melarm.Transfer(plan_margin=50.0)
    assert e.value.name == "plan_margin"  # type: ignore[attr-defined]


def test_every_campaign_option_is_a_spec_parameter() -> None:
    for o in OPTIONS:
        spec = {"base": {o["name"]: _sample(o)}}
        if "campaign" in o["surfaces"]:
            melarm.campaign.spec_json(spec)
        else:
            with pytest.raises(melarm.InvalidParameterError):
                melarm.campaign.spec_json(spec)


def test_the_console_script_offers_every_transfer_option() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "melarm", "transfer", "--help"], capture_output=True, text=True, check=True
    ).stdout
    for o in OPTIONS:
        assert (o["flag"] in out) == ("transfer" in o["surfaces"]), o["name"]


def test_the_gym_environment_takes_the_options() -> None:
    gym_env = pytest.importorskip("melarm.gym")
    env = gym_env.TeleopTransferEnv(plan_margin=1.0, box_mass=8.0)
    assert env._kwargs == {"plan_margin": 1.0, "box_mass": 8.0}
