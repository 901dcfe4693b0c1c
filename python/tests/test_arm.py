"""The Arm model: Table 1 defaults, overrides, validation, value semantics."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import melarm

DEG = np.pi / 180


def test_table1_defaults(right: melarm.Arm) -> None:
    assert right.side == "right"
    assert right.lengths == (0.630, 0.550, 0.300)
    assert right.masses == (81.0, 18.0, 3.0)
    assert right.com_ratios == (0.5, 0.5, 0.5)
    assert right.gravity == melarm.STANDARD_GRAVITY == 9.80665
    lim = right.limits
    assert lim is not None and lim.shape == (7, 2) and lim.dtype == np.float64
    table = [(-30, 60), (-60, 30), (-60, 60), (-60, 60), (-150, 150), (-45, 90), (-45, 45)]
    np.testing.assert_allclose(lim, np.array(table) * DEG, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        right.rates, np.array([12, 10, 75, 20, 31, 33, 7.5]) * DEG, rtol=0, atol=1e-15
    )


def test_left_is_the_same_model_mirrored(left: melarm.Arm, right: melarm.Arm) -> None:
    assert left.side == "left"
    assert left.lengths == right.lengths and left.masses == right.masses
    assert left != right
    assert left.with_side("right") == right
    assert right.with_side("left") == left


def test_overrides() -> None:
    lim = np.tile([-1.0, 1.0], (7, 1))
    arm = melarm.Arm(
        "left",
        lengths=(0.5, 0.4, 0.2),
        masses=[10, 5, 1],  # ints are converted
        com_ratios=np.array([0.3, 0.6, 0.9]),
        limits=lim,
        rates=np.full(7, 0.5),
        gravity=1.62,
    )
    assert arm.side == "left"
    assert arm.lengths == (0.5, 0.4, 0.2)
    assert arm.masses == (10.0, 5.0, 1.0)
    assert arm.com_ratios == (0.3, 0.6, 0.9)
    np.testing.assert_array_equal(arm.limits, lim)
    np.testing.assert_array_equal(arm.rates, np.full(7, 0.5))
    assert arm.gravity == 1.62


def test_limits_none_turns_the_check_off(free: melarm.Arm, right: melarm.Arm) -> None:
    assert free.limits is None
    assert right.without_limits() == free
    q = np.full(7, 2.0)  # outside every Table 1 range but t5's
    assert free.within_limits(q) is True
    assert right.within_limits(q) is False


def test_properties_are_read_only_copies(right: melarm.Arm) -> None:
    with pytest.raises(AttributeError):
        right.lengths = (1.0, 1.0, 1.0)  # type: ignore[misc]
    lim = right.limits
    assert lim is not None
    lim[:] = 0.0
    assert right.limits is not None and right.limits[0, 1] == pytest.approx(60 * DEG)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"lengths": (0.6, -0.5, 0.3)}, "lengths[1]"),
        ({"lengths": (0.6, np.nan, 0.3)}, "lengths[1]"),
        ({"masses": (81, 18, -3)}, "masses[2]"),
        ({"com_ratios": (0.5, 1.5, 0.5)}, "com_ratios[1]"),
        ({"rates": np.zeros(7)}, "rates[0]"),
        ({"gravity": -9.8}, "gravity"),
        ({"limits": np.tile([1.0, -1.0], (7, 1))}, "limits.lower[0]"),
    ],
)
def test_invalid_parameters(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(melarm.InvalidParameterError) as info:
        melarm.Arm(**kwargs)  # type: ignore[arg-type]
    e = info.value
    assert isinstance(e, ValueError) and isinstance(e, melarm.MelarmError)
    assert e.name == name
    assert e.index is None
    assert name in str(e) and e.reason in str(e)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"lengths": (0.6, 0.5)},
        {"lengths": np.ones((2, 3))},
        {"limits": np.zeros((2, 7))},
        {"rates": np.ones(3)},
        {"masses": "heavy"},
    ],
)
def test_bad_parameter_shapes(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        melarm.Arm(**kwargs)  # type: ignore[arg-type]


def test_bad_side() -> None:
    with pytest.raises(ValueError, match="right"):
        melarm.Arm("middle")  # type: ignore[arg-type]


def test_repr_eq_pickle_copy(right: melarm.Arm) -> None:
    assert repr(right).startswith('Arm(side="right", lengths=(0.63, 0.55, 0.3)')
    assert "limits=None" in repr(right.without_limits())
    custom = melarm.Arm("left", lengths=(0.5, 0.4, 0.2), limits=None, gravity=3.0)
    for arm in (right, custom, right.with_side("left")):
        assert pickle.loads(pickle.dumps(arm)) == arm
        assert copy.deepcopy(arm) == arm
    assert melarm.Arm() == melarm.Arm("right")


def test_public_api_is_documented() -> None:
    assert melarm.__version__
    for name in melarm.__all__:
        obj = getattr(melarm, name)
        if name in ("STANDARD_GRAVITY", "__version__"):
            continue
        assert obj.__doc__, name
    for name in dir(melarm.Arm):
        if not name.startswith("_"):
            assert getattr(melarm.Arm, name).__doc__, name
    for cls in (melarm.Pose, melarm.ForceEstimate):
        for name in dir(cls):
            if not name.startswith("_"):
                assert getattr(cls, name).__doc__, f"{cls.__name__}.{name}"


def test_exception_hierarchy() -> None:
    for cls in (
        melarm.UnreachableError,
        melarm.JointLimitError,
        melarm.SingularityError,
        melarm.NonFiniteError,
        melarm.NotARotationError,
        melarm.InvalidParameterError,
    ):
        assert issubclass(cls, melarm.MelarmError)
        assert issubclass(cls, ValueError)
        assert cls.__module__ == "melarm"
        assert cls.__doc__
    assert issubclass(melarm.MelarmError, Exception)
    assert not issubclass(melarm.MelarmError, ValueError)
