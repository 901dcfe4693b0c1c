"""The MELARM chain built joint by joint in Pinocchio (PyPI package ``pin``).

Shared by the cross-check tests and ``benches/python_compare.py``. The model
is independent of melarm's formulas: only the chain's description is common.

- shoulder: revolute joints about x, y, z (t1, t2, t3) at the origin;
- elbow: revolute about x (t4) at (0, 0, -l1) in the upper arm's frame;
- wrist: revolute about z, y, x (t5, t6, t7) at (0, 0, -l2) in the forearm's;
- prehension frame ``hand`` at (0, 0, -l3) in the hand's frame;
- links: point-like masses m1, m2, m3 at (0, 0, -lam_i l_i) of each link's
  proximal joint frame (a tiny rotational inertia keeps the model regular;
  it does not enter gravity, FK or Jacobians);
- gravity (0, 0, -g) with the arm's own g (melarm.STANDARD_GRAVITY by
  default).

Pinocchio's generalized gravity g(q) is the torque an actuator must supply,
so it equals *minus* melarm's gravity torques (torques applied on the joints).
"""

from __future__ import annotations

from typing import Any

import numpy as np

import melarm


def build(arm: melarm.Arm) -> tuple[Any, Any, int]:
    """``(model, data, hand_frame_id)`` for the right-arm chain of ``arm``."""
    import pinocchio as pin

    l1, l2, l3 = arm.lengths
    m1, m2, m3 = arm.masses
    k1, k2, k3 = arm.com_ratios

    def point_mass(m: float, c: list[float]) -> Any:
        return pin.Inertia(m, np.array(c, dtype=float), np.eye(3) * 1e-9 * max(m, 1e-9))

    def at(z: float) -> Any:
        return pin.SE3(np.eye(3), np.array([0.0, 0.0, z]))

    model = pin.Model()
    model.name = "melarm"
    j1 = model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "t1")
    j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "t2")
    j3 = model.addJoint(j2, pin.JointModelRZ(), pin.SE3.Identity(), "t3")
    model.appendBodyToJoint(j3, point_mass(m1, [0.0, 0.0, -k1 * l1]), pin.SE3.Identity())
    j4 = model.addJoint(j3, pin.JointModelRX(), at(-l1), "t4")
    model.appendBodyToJoint(j4, point_mass(m2, [0.0, 0.0, -k2 * l2]), pin.SE3.Identity())
    j5 = model.addJoint(j4, pin.JointModelRZ(), at(-l2), "t5")
    j6 = model.addJoint(j5, pin.JointModelRY(), pin.SE3.Identity(), "t6")
    j7 = model.addJoint(j6, pin.JointModelRX(), pin.SE3.Identity(), "t7")
    model.appendBodyToJoint(j7, point_mass(m3, [0.0, 0.0, -k3 * l3]), pin.SE3.Identity())
    hand = model.addFrame(pin.Frame("hand", j7, at(-l3), pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("elbow", j4, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("wrist", j7, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model.gravity.linear = np.array([0.0, 0.0, -arm.gravity])
    return model, model.createData(), hand
