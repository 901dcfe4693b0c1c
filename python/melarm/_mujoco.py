"""The transfer's physics on MuJoCo: the plant that stands in for rapier.

melarm's controllers, servo law, actuator lag and sensor models stay in the
Rust core of the simulator; what crosses to this module is what crosses the
engine boundary there. Once per physics step the simulator hands over each
joint's drive (spring stiffness, servo damping, rest point, constant torque
of a saturated actuator), the push on the box and the vise commands, and
gets back the joints' true angles and rates and the torques the actuators
applied; on the steps it reads its sensors it asks for the rest of the raw
state too: the pads' normal force, each pad's slide and turn since its
vise closed, the hands' wrenches on the box, the grasp points, the box pose
and what the links touch. So MuJoCo runs with the very noise, bias, latency and quantisation
draws that rapier runs with, from the same seeds.

The model is the project's own MJCF export of the scene (the arms, the
table, the free box), adjusted here to the simulator's rig: the carved
links and the shoulder and wrist bodies' inertia as joint armature, the
joints' viscous and Coulomb friction, the stops outside Table 1's ranges,
the servos as general actuators whose gains are set every step.

**The pads** hang from the hands on their rubber (the MJCF export's pads
as bodies on three slides and three hinges with the rubber's stiffness and
damping, as the simulator's grip joint has them), and touch the box through
MuJoCo's own contacts: six-dimensional, with sliding friction ``mu``,
torsional friction ``mu r`` (the pad's mean friction radius) and rolling
friction ``h`` (the pad's half side, where the wall rocks onto the pad's
edge); stiff, with MuJoCo's noslip pass, so that the contacts neither sink
nor creep under a constant load.

**The vise** clamps with ``2 N`` (both jaws' preload, ``N`` the clamping
force of each): a force pulling the wall into the pad at the grasp point,
its reaction on the pad, so that neither the hand nor the rubber carries
the preload (the simulator's grip joint is the rubber alone). Both jaws'
friction acts on the one wall, so the pad carrying both jaws' normal load
holds what the simulator's vise holds under a push ``p``, ``mu (2 N +
p)``; under a stretch ``s`` it holds ``mu (2 N - s)``, where the
simulator's far jaw takes the stretch on a rigid stop (``mu (2 N + s)``):
there is no second geometric jaw inside the solid box. The vise closes over
``closing_time`` (the force rising smoothly: a step would set the pad
ringing on its contact) and, as the simulator's grip joint, at rest: the
rubber's deflection from the search's touch becomes its rest.

An equality constraint with a friction cap would hold the box as rapier's
element does, by construction; contacts make the grip an independent model
(MuJoCo's friction cones, solved with the rest of the constraints), which
is what a second engine is for. The ground truth is MuJoCo's: the contact
forces and moments of ``mj_contactForce`` plus the clamp.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

try:
    import mujoco
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise ImportError(
        "engine='mujoco' needs the mujoco package: pip install 'melarm[mujoco]'"
    ) from exc

# The state vector's layout (see MujocoEngine.state).
STATE_LEN = 84

# Bits of the contact word, as the simulator's CONTACT_TABLE, CONTACT_BOX and
# CONTACT_OTHER_ARM.
_TABLE, _BOX, _OTHER = 1, 2, 4

_SIDES = ("right", "left")


class MujocoEngine:
    """The scene of one transfer on MuJoCo.

    Built by the simulator (``engine="mujoco"``), not by hand: it takes
    the parameters of the Rust ``melarm_sim::export::MujocoRig``.

    Args:
        mjcf: the MJCF text of the run's scene, the pads on their rubber.
        params: the rig as the simulator builds it: ``dt`` (the physics
            step, s), ``substeps`` (MuJoCo steps per physics step),
            ``coulomb``, ``viscous`` and ``armature`` (per joint),
            ``stop_margin`` (rad outside the ranges), ``clamp_force`` (N,
            each jaw's), ``pad_friction`` (sliding, torsional, rolling),
            ``constraint_solref`` and ``constraint_solimp`` (the pads', the
            box's and the table's contacts, the joints' dry friction), ``noslip`` (MuJoCo's noslip iterations),
            ``closing_time`` (s) and ``bodies``: ``(body name, mass, centre
            of mass in the body frame, diagonal inertia)`` to set.
    """

    def __init__(self, mjcf: str, params: dict[str, Any]) -> None:
        m = mujoco.MjModel.from_xml_string(mjcf)
        self.model = m
        self.substeps = int(params["substeps"])
        m.opt.timestep = float(params["dt"]) / self.substeps
        m.opt.noslip_iterations = int(params["noslip"])
        m.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        for name, mass, com, inertia in params["bodies"]:
            b = m.body(name).id
            m.body_mass[b] = mass
            m.body_ipos[b] = com
            m.body_inertia[b] = inertia
        self.joint_ids = [[m.joint(f"{s}_joint{i + 1}").id for i in range(7)] for s in _SIDES]
        self.qadr = np.array([[m.jnt_qposadr[j] for j in js] for js in self.joint_ids])
        self.vadr = np.array([[m.jnt_dofadr[j] for j in js] for js in self.joint_ids])
        margin = float(params["stop_margin"])
        for k in range(2):
            for i, j in enumerate(self.joint_ids[k]):
                if m.jnt_limited[j]:
                    m.jnt_range[j] = m.jnt_range[j] + np.array([-margin, margin])
                d = self.vadr[k, i]
                m.dof_damping[d] = params["viscous"][i]
                m.dof_frictionloss[d] = params["coulomb"][i]
                m.dof_armature[d] = params["armature"][i]
        self.act = np.array([[m.actuator(f"{s}_servo{i + 1}").id for i in range(7)] for s in _SIDES])
        m.actuator_ctrllimited[:] = 0
        m.actuator_forcelimited[:] = 0
        m.actuator_gainprm[:, :3] = 0.0
        m.actuator_biasprm[:, :3] = 0.0
        self.box_body = m.body("box").id
        self.box_geom = m.geom("box").id
        self.table_geom = m.geom("table").id
        self.pads = [m.geom(f"{s}_pad").id for s in _SIDES]
        # The pads hang from the hands on their rubber: the far jaw's force
        # acts between the box and the pad, the slide is the box's on the
        # pad's face.
        self.pad_bodies = [m.body(f"{s}_pad").id for s in _SIDES]
        # Each pad's six rubber joints, by their positions in qpos.
        self.pad_qadr = [
            [m.jnt_qposadr[m.joint(f"{s}_pad_{a}").id] for a in ("x", "y", "z", "rx", "ry", "rz")]
            for s in _SIDES
        ]
        self.hand_sites = [m.site(f"{s}_hand").id for s in _SIDES]
        self.sites = [m.site(f"{s}_pad_face").id for s in _SIDES]
        # Six-dimensional pad contacts (sliding, torsional and rolling
        # friction); the pads, the box and the table stiff.
        for g in self.pads:
            m.geom_condim[g] = 6
            m.geom_friction[g] = params["pad_friction"]
        for g in (*self.pads, self.box_geom, self.table_geom):
            m.geom_solref[g] = params["constraint_solref"]
            m.geom_solimp[g, :3] = params["constraint_solimp"]
        # The joints' dry friction as stiff: it sticks while the load stays
        # under it, as rapier's does (MuJoCo's default lets it creep).
        dofs = self.vadr.reshape(-1)
        m.dof_solref[dofs] = params["constraint_solref"]
        m.dof_solimp[dofs, :3] = params["constraint_solimp"]
        # Which arm each link geom belongs to (-1: not a link; pads are
        # apart, they touch only the box).
        self.link_arm = np.full(m.ngeom, -1)
        for k, s in enumerate(_SIDES):
            for link in (3, 4, 7):
                self.link_arm[m.geom(f"{s}_link{link}").id] = k
        self.pad_arm = {g: k for k, g in enumerate(self.pads)}
        # The pad's normal into the box, in the pad's frame: the box lies
        # on the right hand's -x side and the left hand's +x side.
        self.normal = [np.array([-1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])]
        # Each jaw's preload (the vise's clamping force), N.
        self.preload = float(params["clamp_force"])
        # How long the vise takes to close to its preload, s.
        self.closing = float(params["closing_time"])
        # The force pulling each wall into its pad for the coming step
        # (the far jaw's), N.
        self.clamp = np.zeros(2)
        self._closed_at = [0.0, 0.0]
        self.data = mujoco.MjData(m)
        self._bad_qacc = 0
        self._applied = np.zeros(14)
        # The grip of each closed vise: the grasp point in the box's frame,
        # the pad face's rotation relative to the box when it closed.
        self.grips: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None] = [None, None]
        self._wrench = np.zeros(6)
        mujoco.mj_forward(m, self.data)

    def place_arm(self, k: int, q: npt.ArrayLike) -> None:
        """Puts arm ``k`` (0 right, 1 left) at rest at the true angles ``q``."""
        d = self.data
        d.qpos[self.qadr[k]] = np.asarray(q, dtype=np.float64)
        d.qvel[self.vadr[k]] = 0.0
        mujoco.mj_forward(self.model, d)

    def _clamp_forces(self) -> None:
        """Sets and applies each closed vise's clamp for the coming step:
        on the box at the grasp point, toward the pad, and its reaction on
        the pad (the jaws squeeze the wall between them: neither the hand
        nor the rubber carries the preload). It is both jaws' preload
        ``2 N``, the pad carrying both jaws' normal load (see the module
        docs); the vise closes over ``closing_time``, its preload rising
        smoothly from nothing."""
        d = self.data
        for k, g in enumerate(self.grips):
            if g is None:
                self.clamp[k] = 0.0
                continue
            u = 1.0 if self.closing <= 0 else min((d.time - self._closed_at[k]) / self.closing, 1.0)
            self.clamp[k] = 2.0 * self.preload * 0.5 * (1.0 - np.cos(np.pi * u))
            r_face = d.site_xmat[self.sites[k]].reshape(3, 3)
            pull = -self.clamp[k] * (r_face @ self.normal[k])
            point = self._grasp_point(k)
            mujoco.mj_applyFT(self.model, d, pull, np.zeros(3), point, self.box_body, d.qfrc_applied)
            mujoco.mj_applyFT(self.model, d, -pull, np.zeros(3), point, self.pad_bodies[k], d.qfrc_applied)

    def step(
        self,
        drive: npt.NDArray[np.float64],
        push: npt.NDArray[np.float64],
        grip: npt.NDArray[np.float64],
        release: bool,
    ) -> npt.NDArray[np.float64]:
        """One physics step of ``dt``: ``drive`` (2, 7, 4) holds each joint's
        stiffness, servo damping, rest point and constant torque; ``push``
        the force on the box's centre; ``grip`` closes the vises flagged
        (where the hands are now), ``release`` opens both first. Returns
        :meth:`joints` after the step (the simulator asks for the rest of
        :meth:`state` only on the steps it reads the sensors)."""
        m, d = self.model, self.data
        if release:
            self.grips = [None, None]
            # The pads leave the box alone once the vises have opened, as in
            # the simulator: they start inside the contact and would kick it.
            for g in self.pads:
                m.geom_contype[g] = 0
                m.geom_conaffinity[g] = 0
            for k in range(2):
                m.qpos_spring[self.pad_qadr[k]] = 0.0
        for k in range(2):
            if grip[k] and self.grips[k] is None:
                r_box = d.xmat[self.box_body].reshape(3, 3)
                r_face = d.site_xmat[self.sites[k]].reshape(3, 3)
                anchor = r_box.T @ (d.site_xpos[self.sites[k]] - d.xpos[self.box_body])
                self.grips[k] = (anchor, r_face.T @ r_box)
                self._closed_at[k] = d.time
                self.clamp[k] = 0.0
                # The grip starts at rest, as the simulator's grip joint
                # does: whatever the search's touch had deflected the
                # rubber by is its new rest, so that what the pad carries
                # from here on is what the hands and the box do after the
                # vise closed.
                m.qpos_spring[self.pad_qadr[k]] = d.qpos[self.pad_qadr[k]]
        a = self.act.reshape(-1)
        dr = drive.reshape(14, 4)
        m.actuator_gainprm[a, 0] = dr[:, 0]
        m.actuator_biasprm[a, 1] = -dr[:, 0]
        m.actuator_biasprm[a, 2] = -dr[:, 1]
        d.ctrl[a] = dr[:, 2]
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self.vadr.reshape(-1)] = dr[:, 3]
        d.xfrc_applied[self.box_body, :3] = push
        self._clamp_forces()
        # The actuators' torque as applied, averaged over the sub-steps: the
        # springs are explicit, each sub-step pulling from where the joint
        # stood at its start.
        applied = np.zeros(14)
        acts = self.act.reshape(-1)
        for _ in range(self.substeps):
            mujoco.mj_step(m, d)
            applied += d.actuator_force[acts]
        self._applied = applied / self.substeps + dr[:, 3]
        bad = d.warning[mujoco.mjtWarning.mjWARN_BADQACC]
        if bad.number > self._bad_qacc:
            # MuJoCo resets the state on a non-finite acceleration and goes
            # on; a run must not carry on from a reset it did not ask for.
            raise RuntimeError(f"MuJoCo's accelerations became non-finite at t = {d.time:.4f} s")
        # mj_step leaves the contacts of the step's last sub-step, their
        # forces solved; the positions have moved on since, by one sub-step.
        return self.joints()

    def joints(self) -> npt.NDArray[np.float64]:
        """The joints' true angles (right 7, left 7), rates (14) and the
        torque each actuator applied over the last step (14): what the
        servo law reads on every step, the first 28 and the last 14 numbers
        of :meth:`state`."""
        d = self.data
        return np.concatenate([d.qpos[self.qadr.reshape(-1)], d.qvel[self.vadr.reshape(-1)], self._applied])

    def _grasp_point(self, k: int) -> npt.NDArray[np.float64]:
        d = self.data
        g = self.grips[k]
        if g is None:
            return d.site_xpos[self.hand_sites[k]].copy()
        r_box = d.xmat[self.box_body].reshape(3, 3)
        return d.xpos[self.box_body] + r_box @ g[0]

    def _pad_contacts(
        self, points: list[npt.NDArray[np.float64]]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Per arm: the normal force on the pad, and the force and moment
        (about the grasp point) the pad's contacts apply on the box, robot
        frame."""
        m, d = self.model, self.data
        normal = np.zeros(2)
        force = np.zeros((2, 3))
        moment = np.zeros((2, 3))
        f6 = self._wrench
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if g1 == self.box_geom and g2 in self.pad_arm:
                k, sign = self.pad_arm[g2], -1.0
            elif g2 == self.box_geom and g1 in self.pad_arm:
                k, sign = self.pad_arm[g1], 1.0
            else:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            frame = c.frame.reshape(3, 3)
            # The contact force in the contact frame acts on geom2 along the
            # normal (geom1 to geom2) and on geom1 opposite.
            f = frame.T @ f6[:3] * sign
            normal[k] += f6[0]
            force[k] += f
            # The force about the grasp point, and the contact's torsional
            # and rolling friction torques (its last three components).
            r = c.pos - points[k]
            # r x f, written out: numpy's cross costs more than the rest of
            # the loop on three-vectors.
            moment[k] += (r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0])
            if c.dim > 3:
                moment[k] += frame.T @ f6[3:6] * sign
        return normal, force, moment

    def _contacts(self) -> list[int]:
        d = self.data
        bits = [0, 0]
        for i in range(d.ncon):
            c = d.contact[i]
            for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                k = self.link_arm[a]
                if k < 0:
                    continue
                if b == self.table_geom:
                    bits[k] |= _TABLE
                elif b == self.box_geom:
                    bits[k] |= _BOX
                elif self.link_arm[b] == 1 - k:
                    bits[k] |= _OTHER
        return bits

    def state(self) -> npt.NDArray[np.float64]:
        """The raw state, one vector of ``STATE_LEN``: the true angles
        (right 7, left 7) and rates (14); the tactile signal of each pad
        (2: the normal force on it, less the far jaw's clamp while
        closed); whether each vise is closed (2); each pad's slide along its
        two axes and turn about its normal since it closed (2 x 3); the
        force (2 x 3) and moment (2 x 3) each hand applies on the box, robot
        frame, the moment about its grasp point; the grasp points (2 x 3);
        the box centre (3) and rotation (9, row by row); the contact words
        of the two arms' links (2); the torque each actuator applied over
        the last step, its sub-steps' mean, in the joint's positive sense
        (right 7, left 7; zeros before the first step)."""
        d = self.data
        out = np.empty(STATE_LEN)
        out[0:14] = d.qpos[self.qadr.reshape(-1)]
        out[14:28] = d.qvel[self.vadr.reshape(-1)]
        points = [self._grasp_point(k) for k in range(2)]
        normal, force, moment = self._pad_contacts(points)
        r_box = d.xmat[self.box_body].reshape(3, 3)
        for k in range(2):
            g = self.grips[k]
            tactile = normal[k]
            slide = np.zeros(3)
            if g is not None:
                r_face = d.site_xmat[self.sites[k]].reshape(3, 3)
                # The near jaw's reading: its preload plus the push (less
                # the stretch), as the simulator's pad reads.
                tactile = tactile - self.clamp[k] + self.preload
                # The clamp acts at the grasp point: no moment about it.
                force[k] += -self.clamp[k] * (r_face @ self.normal[k])
                rel = r_face.T @ (points[k] - d.site_xpos[self.sites[k]])
                turn = r_face.T @ r_box @ g[1].T
                # The turn about the pad's normal (its face's x axis).
                angle = np.arctan2(turn[2, 1] - turn[1, 2], turn[1, 1] + turn[2, 2])
                slide = np.array([rel[1], rel[2], angle])
            out[28 + k] = max(tactile, 0.0)
            out[30 + k] = float(g is not None)
            out[32 + 3 * k : 35 + 3 * k] = slide
        out[38:44] = force.reshape(-1)
        out[44:50] = moment.reshape(-1)
        out[50:56] = np.concatenate(points)
        out[56:59] = d.xpos[self.box_body]
        out[59:68] = r_box.reshape(-1)
        out[68:70] = self._contacts()
        out[70:84] = self._applied
        return out
