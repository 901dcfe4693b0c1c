"""The MELARM pair as URDF and MJCF text, for Pinocchio, RViz, MoveIt,
PyBullet (URDF) and MuJoCo (MJCF); ``melarm export urdf|mjcf`` on the
command line writes the same text.

Both formats describe the same model, in the robot frame R (origin midway
between the shoulders, x right, y forward, z up; SI units, radians), each
arm hanging from its shoulder point at ``(+-0.4, 0, 0)``:

- joints ``right_joint1`` .. ``right_joint7`` (and ``left_...``): the
  paper's chain (Eqs 1-4), Table 1's position limits, its rates as
  velocity limits (rad/s) and the simulator's actuator torque limits as
  URDF efforts (N m). The left arm's axes 2, 3, 5 and 6 point the other
  way, so that the same angles give the mirror-image posture, as in
  :class:`melarm.Arm`.
- links ``right_link3``, ``right_link4`` and ``right_link7`` are the upper
  arm, forearm and hand, each with the model's mass at its centre of
  gravity; their rotational inertia is that of a uniform solid cylinder of
  the link's length and the simulator's capsule radius (0.08, 0.05,
  0.03 m) about the centre of gravity. URDF links 1, 2, 5 and 6 are
  massless (MJCF bodies carry several joints instead).
- the prehension point, with the hand's frame ``C_h``: the URDF link
  (MJCF site) ``right_hand`` / ``left_hand``. MJCF also has the sites
  ``right_shoulder``, ``right_elbow`` and ``right_wrist``.
- gravity ``(0, 0, -g)`` with the model's ``g`` (MJCF; URDF has none, so
  set ``model.gravity`` in Pinocchio, whose default is 9.81).

**Joint order.** melarm's two-arm vectors put the right arm first
(``right_joint1`` .. ``right_joint7``, then ``left_joint1`` ..
``left_joint7``), and so do both files and MuJoCo's ``qpos``. Pinocchio
puts the **left arm first**: its URDF parser takes a link's children by
joint name, so its ``q``, ``v``, generalized gravity and Jacobian columns
run ``left_joint1`` .. ``left_joint7``, ``right_joint1`` ..
``right_joint7`` (``model.names[1:]``). :func:`pinocchio_order` gives the
permutation, which is its own inverse::

    import numpy as np
    import pinocchio as pin
    import melarm.export

    model = pin.buildModelFromXML(melarm.export.urdf())
    order = melarm.export.pinocchio_order()
    q = np.concatenate([q_right, q_left])[order]  # melarm -> Pinocchio
    g = pin.computeGeneralizedGravity(model, model.createData(), q)[order]  # and back

This holds for the models with joint limits (Table 1's and any ``model``
with limits). An arm without limits is exported with ``continuous``
joints, which Pinocchio stores as ``(cos, sin)`` in ``q`` (``nq`` 28,
``nv`` 14): the order then applies to ``v`` and the torques, not to ``q``.

``scene=True`` adds the table and the box. In MJCF the box is free (10 kg),
the table, box and links collide as in the simulator, each joint has a
position actuator with the simulator's stiffness, damping and torque limit
(``right_servo1`` ..), and the keyframes ``home`` (hanging) and
``approach`` (the planned pre-grasp posture, controls offset by the
gravity torques over the stiffness, the simulator's gravity feed-forward)
hold the postures. In URDF, which describes one robot and no free objects,
the table and the box are fixed links at the box's starting pose.

Pinocchio's generalized gravity is the torque the actuators must supply,
so it equals *minus* :meth:`melarm.Arm.gravity_torques` (the torques
gravity applies), and so does MuJoCo's ``qfrc_bias`` at rest.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from melarm._melarm import Arm, _export

__all__ = ["urdf", "mjcf", "pinocchio_order"]

Arms = Literal["right", "left", "both"]


def urdf(arm: Arms = "both", *, scene: bool = False, model: Arm | None = None) -> str:
    """The URDF text of ``arm`` (``"right"``, ``"left"`` or ``"both"``).

    The file lists the right arm first; Pinocchio loads the two arms left
    first (see :func:`pinocchio_order`).

    Args:
        arm: which arms.
        scene: add the table and the box (fixed links).
        model: an :class:`melarm.Arm` whose parameters both arms get (its
            side is ignored); default Table 1's, the simulated arm.

    Raises:
        ValueError: an unknown ``arm``.
    """
    return _export("urdf", arm, scene=scene, model=model)


def mjcf(arm: Arms = "both", *, scene: bool = False, model: Arm | None = None) -> str:
    """The MJCF text of ``arm`` (``"right"``, ``"left"`` or ``"both"``).

    Args:
        arm: which arms.
        scene: add the table, the free box, the position actuators and the
            keyframes ``home`` and ``approach``.
        model: an :class:`melarm.Arm` whose parameters both arms get (its
            side is ignored); default Table 1's, the simulated arm.

    Raises:
        ValueError: an unknown ``arm``.
        InvalidParameterError: a model with a massless segment (MuJoCo
            refuses a moving body without mass), or a model with which the
            scene's approach posture cannot be planned.
    """
    return _export("mjcf", arm, scene=scene, model=model)


def pinocchio_order(arm: Arms = "both") -> npt.NDArray[np.intp]:
    """Where Pinocchio puts melarm's joints in the model it loads from
    :func:`urdf`: ``x[pinocchio_order()]`` turns a melarm vector of both
    arms (right 1..7, then left 1..7, as ``np.concatenate([q_right,
    q_left])``) into Pinocchio's order (left 1..7, then right 1..7), and
    back, since the permutation is its own inverse (for Pinocchio's ``q``
    of limited joints, ``v``, torques and, on the last axis, Jacobian
    columns). One arm alone is in the same order in both.

    Args:
        arm: which arms the URDF holds.

    Raises:
        ValueError: an unknown ``arm``.
    """
    if arm == "both":
        return np.r_[7:14, 0:7].astype(np.intp)
    if arm in ("right", "left"):
        return np.arange(7, dtype=np.intp)
    raise ValueError(f'arm must be "right", "left" or "both", got {arm!r}')
