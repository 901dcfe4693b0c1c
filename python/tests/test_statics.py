"""Statics through Python: gravity is minus the gradient of the potential,
external torques are J^T F, the force estimate recovers F, left = mirror."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import M, within_table1
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import melarm

angles = arrays(np.float64, 7, elements=st.floats(-np.pi, np.pi))
forces = arrays(np.float64, 3, elements=st.floats(-100, 100))


def grad(f: object, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central finite differences of ``f`` along each joint (batched)."""
    steps = np.eye(7) * h
    plus = f(q + steps)  # type: ignore[operator]
    minus = f(q - steps)  # type: ignore[operator]
    return np.moveaxis((plus - minus) / (2 * h), 0, -1)


def test_hanging_straight_down_has_no_gravity_torque(right: melarm.Arm) -> None:
    np.testing.assert_allclose(right.gravity_torques(np.zeros(7)), 0.0, atol=1e-12)


@given(angles)
def test_gravity_is_minus_the_gradient_of_the_potential(q: np.ndarray) -> None:
    arm = melarm.Arm()
    tau = arm.gravity_torques(q)
    np.testing.assert_allclose(tau, -grad(arm.potential_energy, q), rtol=0, atol=1e-6)
    # And the potential from FK, independently of melarm's own function.
    l1, l2, l3 = arm.lengths
    m1, m2, m3 = arm.masses
    k1, k2, k3 = arm.com_ratios

    def potential(qs: np.ndarray) -> np.ndarray:
        p = arm.fk(qs)
        z1 = k1 * p.elbow[..., 2]
        z2 = p.elbow[..., 2] + k2 * (p.wrist[..., 2] - p.elbow[..., 2])
        z3 = p.wrist[..., 2] + k3 * (p.hand[..., 2] - p.wrist[..., 2])
        return arm.gravity * (m1 * z1 + m2 * z2 + m3 * z3)

    np.testing.assert_allclose(arm.potential_energy(q), potential(q), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(tau, -grad(potential, q), rtol=0, atol=1e-6)


def test_gravity_with_custom_parameters(rng: np.random.Generator) -> None:
    arm = melarm.Arm(lengths=(0.4, 0.7, 0.1), masses=(3, 40, 9), com_ratios=(0.1, 0.8, 1.0), gravity=3.7)
    q = rng.uniform(-2, 2, (20, 7))
    for qi in q:
        np.testing.assert_allclose(
            arm.gravity_torques(qi), -grad(arm.potential_energy, qi), rtol=0, atol=1e-6
        )


@given(angles)
def test_left_gravity_equals_right_gravity(q: np.ndarray) -> None:
    np.testing.assert_allclose(
        melarm.Arm("left").gravity_torques(q), melarm.Arm("right").gravity_torques(q), atol=1e-12
    )


@given(angles)
def test_jacobian_is_the_derivative_of_the_hand(q: np.ndarray) -> None:
    for side in ("right", "left"):
        arm = melarm.Arm(side)
        fd = grad(lambda qs: arm.fk(qs).hand, q)
        np.testing.assert_allclose(arm.jacobian(q), fd, rtol=0, atol=1e-8)


@given(angles, forces)
def test_external_torques_are_j_transpose_f(q: np.ndarray, f: np.ndarray) -> None:
    for side in ("right", "left"):
        arm = melarm.Arm(side)
        np.testing.assert_allclose(
            arm.external_torques(q, f), arm.jacobian(q).T @ f, rtol=0, atol=1e-10
        )
    # Left torques for F are the right ones for the mirrored force M F.
    np.testing.assert_allclose(
        melarm.Arm("left").external_torques(q, f),
        melarm.Arm("right").external_torques(q, M @ f),
        atol=1e-10,
    )


def test_estimate_force_recovers_the_force(rng: np.random.Generator) -> None:
    q = within_table1(rng, 1000, margin=0.05)
    f = rng.normal(size=(1000, 3)) * 50
    for side in ("right", "left"):
        arm = melarm.Arm(side)
        tau = arm.gravity_torques(q) + arm.external_torques(q, f)
        est = arm.estimate_force(q, tau)
        np.testing.assert_allclose(est, f, rtol=0, atol=1e-7)
        info = arm.estimate_force(q, tau, return_info=True)
        assert isinstance(info, melarm.ForceEstimate)
        np.testing.assert_array_equal(info.force, est)
        assert isinstance(info.condition, np.ndarray) and info.condition.shape == (1000,)
        assert np.all(info.condition >= 1.0)
        assert isinstance(info.residual, np.ndarray)
        np.testing.assert_allclose(info.residual, 0.0, atol=1e-8)


def test_estimate_force_single_with_info(right: melarm.Arm) -> None:
    q = np.array([0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1])
    f = np.array([1.0, -2.0, 3.0])
    noise = np.array([0.5, 0, 0, 0, 0, 0, 0])
    tau = right.gravity_torques(q) + right.external_torques(q, f) + noise
    info = right.estimate_force(q, tau, return_info=True)
    assert info.force.shape == (3,)
    assert isinstance(info.condition, float) and info.condition >= 1
    assert isinstance(info.residual, float) and 0 < info.residual <= 0.5
    assert "ForceEstimate(force=" in repr(info)


def test_estimate_force_singular_posture(right: melarm.Arm) -> None:
    # Hanging straight down the hand cannot move vertically: rank 2.
    with pytest.raises(melarm.SingularityError) as info:
        right.estimate_force(np.zeros(7), np.zeros(7))
    assert info.value.kind == "rank-deficient-jacobian"
    assert info.value.index is None
    q = np.zeros((3, 7))
    q[0] = [0.3, -0.2, 0.1, 0.5, 0.2, 0.1, -0.1]
    with pytest.raises(melarm.SingularityError, match="item 1 of the batch") as info:
        right.estimate_force(q, np.zeros(7))
    assert info.value.index == 1
    est = right.estimate_force(q, np.zeros(7), errors="nan", return_info=True)
    assert np.isfinite(est.force[0]).all() and np.isnan(est.force[1:]).all()
    assert np.isnan(est.condition[1:]).all()
