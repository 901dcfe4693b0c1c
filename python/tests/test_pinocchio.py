"""Cross-check against Pinocchio (PyPI ``pin``), an independent rigid-body
library, on the same chain built joint by joint (see ``pin_model.py``): FK,
the prehension-point Jacobian and the generalized gravity agree to 1e-9.
Pinocchio's g(q) is minus melarm's gravity torques."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import M
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import melarm

pin = pytest.importorskip("pinocchio")
import pin_model  # noqa: E402

TOL = 1e-9
angles = arrays(np.float64, 7, elements=st.floats(-np.pi, np.pi))

ARMS = {
    "table1": melarm.Arm(),
    "custom": melarm.Arm(lengths=(0.45, 0.7, 0.15), masses=(12.0, 30.0, 2.5), com_ratios=(0.2, 0.65, 1.0)),
    "moon": melarm.Arm(gravity=1.62, com_ratios=(0.0, 0.3, 0.9)),
}
MODELS = {k: pin_model.build(a) for k, a in ARMS.items()}


def pin_all(key: str, q: np.ndarray) -> tuple[np.ndarray, ...]:
    model, data, hand = MODELS[key]
    pin.framesForwardKinematics(model, data, q)
    elbow = data.oMi[model.getJointId("t4")]
    wrist = data.oMi[model.getJointId("t7")]
    h = data.oMf[hand]
    jac = pin.computeFrameJacobian(model, data, q, hand, pin.LOCAL_WORLD_ALIGNED)[:3]
    g = pin.computeGeneralizedGravity(model, data, q)
    return (
        elbow.translation.copy(),
        wrist.translation.copy(),
        h.translation.copy(),
        h.rotation.copy(),
        jac.copy(),
        g.copy(),
    )


@pytest.mark.parametrize("key", sorted(ARMS))
@given(q=angles)
def test_agrees_with_pinocchio(key: str, q: np.ndarray) -> None:
    arm = ARMS[key]
    elbow, wrist, hand, rot, jac, g = pin_all(key, q)
    pose = arm.fk(q)
    np.testing.assert_allclose(pose.elbow, elbow, rtol=0, atol=TOL)
    np.testing.assert_allclose(pose.wrist, wrist, rtol=0, atol=TOL)
    np.testing.assert_allclose(pose.hand, hand, rtol=0, atol=TOL)
    np.testing.assert_allclose(pose.hand_rotation, rot, rtol=0, atol=TOL)
    np.testing.assert_allclose(arm.jacobian(q), jac, rtol=0, atol=TOL)
    np.testing.assert_allclose(arm.gravity_torques(q), -g, rtol=0, atol=TOL)
    # Pinocchio's RNEA at rest is the same generalized gravity.
    model, data, _ = MODELS[key]
    z = np.zeros(7)
    np.testing.assert_allclose(pin.rnea(model, data, q, z, z), g, rtol=0, atol=1e-9)


def test_left_arm_is_the_mirrored_pinocchio_chain(rng: np.random.Generator) -> None:
    left = melarm.Arm("left")
    q = rng.uniform(-np.pi, np.pi, (200, 7))
    pose = left.fk(q)
    jac = left.jacobian(q)
    tau = left.gravity_torques(q)
    for i in range(len(q)):
        _, _, hand, rot, j, g = pin_all("table1", q[i])
        np.testing.assert_allclose(pose.hand[i], M @ hand, rtol=0, atol=TOL)
        np.testing.assert_allclose(pose.hand_rotation[i], M @ rot @ M, rtol=0, atol=TOL)
        np.testing.assert_allclose(jac[i], M @ j, rtol=0, atol=TOL)
        np.testing.assert_allclose(tau[i], -g, rtol=0, atol=TOL)


def test_batch_agrees_with_a_pinocchio_loop(rng: np.random.Generator) -> None:
    arm = ARMS["table1"]
    q = rng.uniform(-np.pi, np.pi, (2000, 7))
    model, data, hand = MODELS["table1"]
    g = np.array([pin.computeGeneralizedGravity(model, data, qi) for qi in q])
    jac = np.array(
        [pin.computeFrameJacobian(model, data, qi, hand, pin.LOCAL_WORLD_ALIGNED)[:3] for qi in q]
    )
    np.testing.assert_allclose(arm.gravity_torques(q), -g, rtol=0, atol=TOL)
    np.testing.assert_allclose(arm.jacobian(q), jac, rtol=0, atol=TOL)


def test_same_gravity_constant() -> None:
    model, _, _ = MODELS["table1"]
    assert model.gravity.linear[2] == -melarm.STANDARD_GRAVITY
