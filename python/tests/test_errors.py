"""Bad inputs give the documented exceptions; ``errors="nan"``."""

from __future__ import annotations

from typing import Callable

import numpy as np
import pytest

import melarm


@pytest.mark.parametrize(
    "q",
    [np.zeros(6), np.zeros((3, 6)), np.zeros((7, 3)), np.zeros(()), 1.0, [[1, 2], [3]], []],
)
def test_wrong_shapes_raise_value_error(right: melarm.Arm, q: object) -> None:
    with pytest.raises(ValueError):
        right.fk(q)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        right.gravity_torques(q)  # type: ignore[arg-type]


def test_shape_message(right: melarm.Arm) -> None:
    with pytest.raises(ValueError, match=r"q must have shape \(7,\) or \(N, 7\), got shape \[3\]"):
        right.jacobian(np.zeros(3))
    with pytest.raises(ValueError, match=r"rotation must have shape \(3, 3\) or \(N, 3, 3\)"):
        right.ik(np.zeros(3), np.eye(4))
    with pytest.raises(ValueError, match="different batch shapes"):
        right.external_torques(np.zeros((4, 7)), np.zeros((5, 3)))


@pytest.mark.parametrize(
    "q",
    [
        np.zeros(7, dtype=complex),
        np.zeros(7, dtype=bool),
        np.array(["0"] * 7),
        np.array([None] * 7),
        "abcdefg",
        [object()] * 7,
    ],
)
def test_wrong_dtypes_raise_value_error(right: melarm.Arm, q: object) -> None:
    with pytest.raises(ValueError, match="real numbers|must have shape"):
        right.gravity_torques(q)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_inputs(right: melarm.Arm, bad: float) -> None:
    q = np.zeros(7)
    q[3] = bad
    for f in (right.fk, right.gravity_torques, right.jacobian, right.potential_energy):
        with pytest.raises(melarm.NonFiniteError) as info:
            f(q)
        assert isinstance(info.value, ValueError)
        assert info.value.what == "q" and info.value.index is None
    with pytest.raises(melarm.NonFiniteError) as info:
        right.external_torques(np.zeros(7), [0, bad, 0])
    assert info.value.what == "force"
    with pytest.raises(melarm.NonFiniteError):
        right.ik_wrist([0.1, bad, -1.0])
    with pytest.raises(melarm.NonFiniteError):
        right.ik([0.1, 0.5, -1.0], np.full((3, 3), bad))
    with pytest.raises(melarm.NonFiniteError):
        right.estimate_force(q, np.zeros(7))
    assert right.within_limits(q) is False
    batch = np.zeros((4, 7))
    batch[2, 0] = bad
    with pytest.raises(melarm.NonFiniteError, match="item 2 of the batch") as info:
        right.gravity_torques(batch)
    assert info.value.index == 2
    # errors="nan": NaN in, NaN out, row by row.
    out = right.gravity_torques(batch, errors="nan")
    assert np.isnan(out[2]).all() and np.isfinite(np.delete(out, 2, axis=0)).all()
    np.testing.assert_array_equal(right.within_limits(batch), [True, True, False, True])


def test_unreachable(right: melarm.Arm) -> None:
    with pytest.raises(melarm.UnreachableError) as info:
        right.ik_wrist([0.0, 2.0, 0.0])
    e = info.value
    assert isinstance(e, ValueError) and isinstance(e, melarm.MelarmError)
    assert e.distance == pytest.approx(2.0)
    assert e.min == pytest.approx(0.08) and e.max == pytest.approx(1.18)
    assert e.index is None
    assert "is 2 m from the shoulder" in str(e) and "0.08 m to 1.18 m" in str(e), str(e)
    with pytest.raises(melarm.UnreachableError):
        right.ik_wrist([0.0, 0.01, -0.05])  # inside the inner shell


def test_joint_limit_names_the_joint(right: melarm.Arm, free: melarm.Arm) -> None:
    # The lowest elbow for a wrist far out to the side needs t2 beyond -60 deg.
    wrist = np.array([1.1, 0.0, -0.2])
    with pytest.raises(melarm.JointLimitError) as info:
        right.ik_wrist(wrist)
    e = info.value
    assert 1 <= e.joint <= 7
    assert not (e.min <= e.value <= e.max)
    assert f"joint {e.joint}" in str(e) and "deg" in str(e)
    free.ik_wrist(wrist)  # no limits: fine


def test_batch_raises_first_failing_item_and_nan_mode(right: melarm.Arm) -> None:
    ok = right.fk(np.array([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]))
    pos = np.array([ok.hand, [0.0, 3.0, 0.0], ok.hand, [0.0, 0.0, 5.0]])
    rot = np.broadcast_to(ok.hand_rotation, (4, 3, 3))
    with pytest.raises(melarm.UnreachableError, match="item 1 of the batch") as info:
        right.ik(pos, rot, swivel="lowest-feasible")
    assert info.value.index == 1
    sol = right.ik(pos, rot, swivel="lowest-feasible", errors="nan")
    assert np.isnan(sol[[1, 3]]).all() and np.isfinite(sol[[0, 2]]).all()
    np.testing.assert_allclose(right.fk(sol[0]).hand, ok.hand, atol=1e-9)
    w = right.ik_wrist(pos, errors="nan")
    assert w.shape == (4, 4) and np.isnan(w[1]).all()
    # Multi-dimensional batches name the flat index and the multi-index.
    with pytest.raises(melarm.UnreachableError, match=r"item 1 \(index \(0, 1\)\)") as info:
        right.ik(pos.reshape(2, 2, 3), rot.reshape(2, 2, 3, 3), errors="raise")
    assert info.value.index == 1  # item 1 fails first in C order
    nan2 = right.ik(pos.reshape(2, 2, 3), rot.reshape(2, 2, 3, 3), errors="nan")
    assert nan2.shape == (2, 2, 7)


def test_not_a_rotation(right: melarm.Arm) -> None:
    with pytest.raises(melarm.NotARotationError) as info:
        right.ik([0.1, 0.5, -1.0], np.eye(3) * 2)
    e = info.value
    assert e.orthogonality_error == pytest.approx(3.0)
    assert e.determinant == pytest.approx(8.0)
    assert e.tolerance == 1e-6
    with pytest.raises(melarm.NotARotationError):
        right.ik([0.1, 0.5, -1.0], np.diag([1.0, 1.0, -1.0]))  # a reflection


def test_bad_options(right: melarm.Arm) -> None:
    with pytest.raises(ValueError, match="errors must be"):
        right.fk(np.zeros(7), errors="ignore")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="swivel"):
        right.ik_wrist([0.1, 0.5, -1.0], swivel="highest")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="swivel"):
        right.ik_wrist([0.1, 0.5, -1.0], swivel=np.nan)
    with pytest.raises(ValueError, match="swivel"):
        right.ik_wrist([0.1, 0.5, -1.0], swivel=[0.1])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="target"):
        right.ik([0.1, 0.5, -1.0], np.eye(3), target="elbow")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        right.fk()  # type: ignore[call-arg]


def test_threaded_batches_write_in_place_and_report_the_first_failure() -> None:
    """Batches big enough to split over threads (> 2 x 16,384 items) write
    every output once, in place (no intermediate per-item buffer), with the
    same results, NaN rows and first failure as a serial run."""
    arm = melarm.Arm("right")
    q = np.random.default_rng(7).uniform(-0.5, 0.5, (40_000, 7))
    q[30_000, 2] = np.nan
    q[35_000, 5] = np.inf
    with pytest.raises(melarm.NonFiniteError) as e:
        arm.fk(q)
    assert e.value.index == 30_000
    pose = arm.fk(q, errors="nan")
    bad = np.isnan(pose.hand).any(axis=1)
    assert np.flatnonzero(bad).tolist() == [30_000, 35_000]
    for i in (0, 16_383, 16_384, 20_000, 39_999):
        one = arm.fk(q[i])
        np.testing.assert_array_equal(pose.hand[i], one.hand)
        np.testing.assert_array_equal(pose.hand_rotation[i], one.hand_rotation)
        np.testing.assert_array_equal(pose.elbow[i], one.elbow)
    est = arm.estimate_force(q, np.zeros((40_000, 7)), errors="nan", return_info=True)
    assert np.isnan(est.force[30_000]).all() and np.isfinite(est.force[0]).all()


# --------------------------------------------------------------------------
# What a new user trips over: non-finite or huge swivels, parameters whose
# torques overflow, messages with four significant digits


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_swivel_is_a_non_finite_error(right: melarm.Arm, bad: float) -> None:
    # Regression: a plain ValueError, unlike every other non-finite input.
    pose = right.fk([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    with pytest.raises(melarm.NonFiniteError) as info:
        right.ik_wrist(pose.wrist, swivel=bad)
    assert info.value.what == "swivel" and info.value.index is None
    with pytest.raises(melarm.NonFiniteError):
        right.ik(pose.hand, pose.hand_rotation, swivel=bad)
    with pytest.raises(melarm.NonFiniteError):
        right.ik_all(pose.hand, pose.hand_rotation, swivel=bad)


@pytest.mark.parametrize("phi", [1e6 + 1.0, -1e7, 1e16, 1e300])
def test_a_swivel_beyond_1e6_rad_is_refused(right: melarm.Arm, phi: float) -> None:
    pose = right.fk([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    calls: list[Callable[[], object]] = [
        lambda: right.ik_wrist(pose.wrist, swivel=phi),
        lambda: right.ik(pose.hand, pose.hand_rotation, swivel=phi),
        lambda: right.ik_all(pose.hand, pose.hand_rotation, swivel=phi),
    ]
    for call in calls:
        with pytest.raises(melarm.InvalidParameterError) as info:
            call()
        e = info.value
        assert e.name == "swivel" and e.value == phi
        assert len(str(e)) < 120, str(e)
    # At the bound: accepted, the angle modulo 2 pi.
    q = right.ik_wrist(pose.wrist, swivel=1e6, errors="nan")
    assert q.shape == (4,)


def test_parameters_whose_torques_overflow_are_refused() -> None:
    # Regression: gravity_torques returned -inf and NaN under errors="raise".
    with pytest.raises(melarm.InvalidParameterError) as info:
        melarm.Arm(lengths=[1e300] * 3, masses=[1e300] * 3)
    e = info.value
    assert e.name == "lengths[0]" and e.value == 1e300
    assert len(str(e)) < 120 and "1e300" in str(e), str(e)
    for kw, name in [
        ({"masses": [81.0, 18.0, 2e9]}, "masses[2]"),
        ({"lengths": [0.63, 2e6, 0.3]}, "lengths[1]"),
        ({"gravity": 1e4}, "gravity"),
    ]:
        with pytest.raises(melarm.InvalidParameterError) as info:
            melarm.Arm(**kw)  # type: ignore[arg-type]
        assert info.value.name == name
    # At the bounds every result is finite.
    big = melarm.Arm(lengths=[1e6] * 3, masses=[1e9] * 3, gravity=1e3)
    q = np.random.default_rng(1).uniform(-3, 3, (1000, 7))
    assert np.isfinite(big.gravity_torques(q)).all()
    assert np.isfinite(big.potential_energy(q)).all()
    assert np.isfinite(big.jacobian(q)).all()
    # A force whose torques would overflow is refused, not returned as inf.
    with pytest.raises(melarm.InvalidParameterError) as info:
        big.external_torques(q[0], [1e305, 0.0, 0.0])
    assert info.value.name == "force"


def test_messages_print_four_significant_digits(right: melarm.Arm) -> None:
    with pytest.raises(melarm.UnreachableError) as info:
        right.ik_wrist([10.0, 10.0, 10.0])
    e = info.value
    assert "17.32 m" in str(e) and e.distance == pytest.approx(300**0.5, rel=1e-15)
    with pytest.raises(melarm.UnreachableError) as info:
        right.ik_wrist([1e300, 0.0, 0.0])
    assert len(str(info.value)) < 120 and "1e300" in str(info.value), str(info.value)
    with pytest.raises(melarm.JointLimitError) as limit:
        right.ik_wrist([1.1, 0.0, -0.2])
    msg = str(limit.value)
    # Limits of Table 1, e.g. 60 deg = 1.047 rad: never 1.0471975511965976.
    assert "1.0471975511965976" not in msg and "0.5235987755982988" not in msg, msg
    with pytest.raises(melarm.NotARotationError) as rot:
        right.ik([0.1, 0.5, -1.0], np.eye(3) * 1e300)
    assert len(str(rot.value)) < 160, str(rot.value)
