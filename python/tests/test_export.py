"""melarm.export against two independent libraries: the URDF loaded by
Pinocchio (and parsed by yourdfpy), the MJCF compiled by MuJoCo.

Each must reproduce melarm's kinematics and statics to 1e-9 over 1,000
random postures per arm, the MuJoCo scene must hold the approach posture
with its own actuators, and the left arm's export must be the mirror image
of the right's.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pytest

import melarm
import melarm.export

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

SIDES = ("right", "left")
DRAWS = 1000
TOL = 1e-9
# The shoulders in the robot frame R (the layout's 0.8 m separation).
SHOULDER = {"right": np.array([0.4, 0.0, 0.0]), "left": np.array([-0.4, 0.0, 0.0])}


def postures(arm: melarm.Arm, n: int, seed: int) -> np.ndarray:
    """``n`` postures drawn uniformly over Table 1's ranges, plus a band of
    0.3 rad outside them (the formulas hold for any angle)."""
    lim = arm.limits
    assert lim is not None
    rng = np.random.default_rng(seed)
    return rng.uniform(lim[:, 0] - 0.3, lim[:, 1] + 0.3, size=(n, 7))


# --- Pinocchio -------------------------------------------------------------


def pin_model(text: str) -> Any:
    model = pin.buildModelFromXML(text)
    # URDF carries no gravity; Pinocchio's default is 9.81.
    model.gravity.linear = np.array([0.0, 0.0, -melarm.STANDARD_GRAVITY])
    return model


def pin_q(model: Any, q: dict[str, np.ndarray]) -> np.ndarray:
    """Pinocchio's configuration from each arm's 7 angles, by joint name."""
    out = np.zeros(model.nq)
    for side, angles in q.items():
        for i in range(7):
            j = model.joints[model.getJointId(f"{side}_joint{i + 1}")]
            if j.nq == 2:  # a URDF "continuous" joint: (cos, sin)
                out[j.idx_q : j.idx_q + 2] = np.cos(angles[i]), np.sin(angles[i])
            else:
                out[j.idx_q] = angles[i]
    return out


def pin_cols(model: Any, side: str) -> list[int]:
    return [model.joints[model.getJointId(f"{side}_joint{i + 1}")].idx_v for i in range(7)]


@pytest.mark.parametrize("which", ["both", "right", "left"])
def test_pinocchio_matches_fk_gravity_and_jacobian(which: str) -> None:
    model = pin_model(melarm.export.urdf(which))
    data = model.createData()
    sides = SIDES if which == "both" else (which,)
    assert model.nq == 7 * len(sides)
    arms = {s: melarm.Arm(s) for s in sides}
    qs = {s: postures(arms[s], DRAWS, seed=k) for k, s in enumerate(sides)}
    want = {s: (arms[s].fk(qs[s]), arms[s].gravity_torques(qs[s]), arms[s].jacobian(qs[s])) for s in sides}
    frames = {s: model.getFrameId(f"{s}_hand") for s in sides}
    worst = np.zeros(3)
    for n in range(DRAWS):
        q = pin_q(model, {s: qs[s][n] for s in sides})
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        g = pin.computeGeneralizedGravity(model, data, q)
        for s in sides:
            pose, grav, jac = want[s]
            m = data.oMf[frames[s]]
            cols = pin_cols(model, s)
            j = pin.getFrameJacobian(model, data, frames[s], pin.LOCAL_WORLD_ALIGNED)[:3]
            err = [
                max(
                    np.abs(m.translation - SHOULDER[s] - pose.hand[n]).max(),
                    np.abs(m.rotation - pose.hand_rotation[n]).max(),
                ),
                # The actuator torque is minus the torque gravity applies.
                np.abs(g[cols] + grav[n]).max(),
                np.abs(j[:, cols] - jac[n]).max(),
            ]
            worst = np.maximum(worst, err)
            # The other arm's joints do not move this hand.
            others = np.setdiff1d(np.arange(model.nv), cols)
            assert not j[:, others].any()
    assert (worst < TOL).all(), f"placement, gravity, Jacobian errors {worst}"


def test_urdf_limits_and_rates_are_table_1() -> None:
    model = pin_model(melarm.export.urdf())
    arm = melarm.Arm()
    lim = arm.limits
    assert lim is not None
    for s in SIDES:
        idx = [model.joints[model.getJointId(f"{s}_joint{i + 1}")].idx_q for i in range(7)]
        np.testing.assert_array_equal(model.lowerPositionLimit[idx], lim[:, 0])
        np.testing.assert_array_equal(model.upperPositionLimit[idx], lim[:, 1])
        np.testing.assert_array_equal(model.velocityLimit[idx], arm.rates)
        assert (model.effortLimit[idx] > 0).all()
    # Links 3, 4 and 7 carry Table 1's masses; everything else nothing.
    total = sum(i.mass for i in model.inertias)
    assert total == pytest.approx(2 * sum(arm.masses), abs=1e-12)


def test_urdf_parses_with_yourdfpy() -> None:
    yourdfpy = pytest.importorskip("yourdfpy")
    import io

    for scene in (False, True):
        robot = yourdfpy.URDF.load(
            io.BytesIO(melarm.export.urdf(scene=scene).encode()), build_scene_graph=False, load_meshes=False
        )
        assert robot.validate(), robot.errors
        assert len(robot.actuated_joint_names) == 14
        assert {"right_hand", "left_hand"} <= set(robot.link_map)
        assert ({"table", "box"} <= set(robot.link_map)) == scene


def test_custom_model_and_an_arm_without_limits() -> None:
    arm = melarm.Arm(lengths=[0.5, 0.4, 0.2], masses=[10, 5, 1], com_ratios=[0.4, 0.6, 0.5], limits=None)
    model = pin_model(melarm.export.urdf("right", model=arm))
    assert model.nv == 7  # continuous joints: nq is 14, (cos, sin) each
    data = model.createData()
    q = np.random.default_rng(7).uniform(-4, 4, size=(100, 7))
    pose, grav = arm.fk(q), arm.gravity_torques(q)
    hand = model.getFrameId("right_hand")
    for n in range(len(q)):
        qn = pin_q(model, {"right": q[n]})
        pin.framesForwardKinematics(model, data, qn)
        assert np.abs(data.oMf[hand].translation - SHOULDER["right"] - pose.hand[n]).max() < TOL
        g = pin.computeGeneralizedGravity(model, data, qn)
        assert np.abs(g + grav[n]).max() < TOL
    text = melarm.export.mjcf("right", model=arm)
    assert "range=" not in text
    mujoco.MjModel.from_xml_string(text)
    assert 'type="continuous"' in melarm.export.urdf("right", model=arm)


# --- MuJoCo ----------------------------------------------------------------


def compile_mjcf(text: str, capfd: pytest.CaptureFixture[str]) -> Any:
    """The compiled model; fails on any warning MuJoCo prints or raises."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = mujoco.MjModel.from_xml_string(text)
    out, err = capfd.readouterr()
    assert "warning" not in (out + err).lower(), out + err
    return model


def mj_dofs(model: Any, side: str) -> list[int]:
    return [model.jnt_dofadr[model.joint(f"{side}_joint{i + 1}").id] for i in range(7)]


@pytest.mark.parametrize("which", ["both", "right", "left"])
def test_mujoco_matches_fk_gravity_and_ranges(which: str, capfd: pytest.CaptureFixture[str]) -> None:
    model = compile_mjcf(melarm.export.mjcf(which), capfd)
    data = mujoco.MjData(model)
    sides = SIDES if which == "both" else (which,)
    assert model.nq == 7 * len(sides)
    assert model.opt.gravity[2] == -melarm.STANDARD_GRAVITY
    worst = np.zeros(2)
    for k, s in enumerate(sides):
        arm = melarm.Arm(s)
        lim = arm.limits
        assert lim is not None
        jids = [model.joint(f"{s}_joint{i + 1}").id for i in range(7)]
        np.testing.assert_array_equal(model.jnt_range[jids], lim)
        assert model.jnt_limited[jids].all()
        q = postures(arm, DRAWS, seed=10 + k)
        pose, grav = arm.fk(q), arm.gravity_torques(q)
        adr = [model.jnt_qposadr[j] for j in jids]
        dofs = mj_dofs(model, s)
        sites = {name: model.site(f"{s}_{name}").id for name in ("elbow", "wrist", "hand")}
        for n in range(DRAWS):
            data.qpos[:] = 0.0
            data.qpos[adr] = q[n]
            data.qvel[:] = 0.0
            mujoco.mj_forward(model, data)
            pts = np.array([data.site_xpos[sites[p]] for p in ("elbow", "wrist", "hand")]) - SHOULDER[s]
            want = np.array([pose.elbow[n], pose.wrist[n], pose.hand[n]])
            rot = data.site_xmat[sites["hand"]].reshape(3, 3)
            fk_err = max(np.abs(pts - want).max(), np.abs(rot - pose.hand_rotation[n]).max())
            # At rest the bias force is gravity's: what the actuators must
            # supply, minus the torque gravity applies.
            g_err = np.abs(data.qfrc_bias[dofs] + grav[n]).max()
            worst = np.maximum(worst, [fk_err, g_err])
    assert (worst < TOL).all(), f"FK, gravity errors {worst}"


@pytest.mark.parametrize(("which", "feed_forward"), [("both", True), ("right", True), ("left", True), ("both", False)])
def test_mujoco_scene_holds_the_approach_posture(
    which: str, feed_forward: bool, capfd: pytest.CaptureFixture[str]
) -> None:
    """The keyframe's controls carry the gravity feed-forward; without it
    (controls = the posture) the servos sag by gravity over stiffness,
    under 0.4 mrad, and still hold."""
    model = compile_mjcf(melarm.export.mjcf(which, scene=True), capfd)
    data = mujoco.MjData(model)
    sides = SIDES if which == "both" else (which,)
    assert model.nu == 7 * len(sides)
    mujoco.mj_resetDataKeyframe(model, data, model.key("approach").id)
    arm_q = slice(0, 7 * len(sides))
    q0 = data.qpos[arm_q].copy()
    if not feed_forward:
        data.ctrl[:] = q0
    drift = 0.0
    for _ in range(round(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        drift = max(drift, np.abs(data.qpos[arm_q] - q0).max())
    assert drift < 1e-3, f"drifted {drift} rad"
    assert not data.warning.number.any()
    for k, s in enumerate(sides):
        q = q0[7 * k : 7 * k + 7]
        want = -melarm.Arm(s).gravity_torques(q)
        acts = [model.actuator(f"{s}_servo{i + 1}").id for i in range(7)]
        force = data.actuator_force[acts]
        # 1 % of each torque, and 1 mN m for the joint gravity leaves idle.
        assert (np.abs(force - want) <= 0.01 * np.abs(want) + 1e-3).all(), (force, want)
        assert np.abs(want).max() > 10.0  # the check has something to check
    # The arms touch nothing: only the box rests on the table.
    names = {(model.geom(c.geom1).name, model.geom(c.geom2).name) for c in data.contact[: data.ncon]}
    assert names == {("table", "box")}, names


def test_mujoco_scene_actuators_are_the_simulators_servos(capfd: pytest.CaptureFixture[str]) -> None:
    model = compile_mjcf(melarm.export.mjcf(scene=True), capfd)
    kp = [1e5] * 4 + [2e4] * 3
    limit = [810.0, 800.0, 200.0, 230.0, 60.0, 60.0, 60.0]
    for s in SIDES:
        for i in range(7):
            a = model.actuator(f"{s}_servo{i + 1}")
            assert a.gainprm[0] == kp[i]
            assert a.biasprm[1] == -kp[i]
            assert a.biasprm[2] == -kp[i] * 0.005
            np.testing.assert_array_equal(a.forcerange, [-limit[i], limit[i]])
    box = model.body("box")
    assert box.mass[0] == 10.0


# --- The left arm is the mirror of the right ------------------------------


def mirror_attr(tag: str, key: str, value: str) -> str:
    """An attribute of the right arm's export as the left arm's should be:
    names swapped, points ``M p`` and axes ``-M a`` (a mirror turns a
    rotation's sense around), ``M = diag(-1, 1, 1)``; products of inertia
    with one x change sign."""
    if "right" in value:
        return value.replace("right", "left")
    if key in ("contype", "conaffinity"):
        # The arms' own collision bits (8 right, 16 left) swap.
        bits = int(value)
        return str(bits & ~24 | (bits & 8) << 1 | (bits & 16) >> 1)
    axial = key == "axis" or (tag == "axis" and key == "xyz")
    if not axial and key not in ("xyz", "pos", "fromto", "ixy", "ixz"):
        return value
    v = np.array([float(t) for t in value.split()])
    if key in ("ixy", "ixz"):
        v = -v
    elif axial:
        v = v * np.array([1.0, -1.0, -1.0])
    else:  # one point, or the two of a capsule's fromto
        v = v * np.tile([-1.0, 1.0, 1.0], len(v) // 3)
    return " ".join(map(repr, v.tolist()))


def canonical(e: ET.Element, mirror: bool) -> Any:
    def num_or_str(v: str) -> Any:
        try:
            return tuple(float(t) + 0.0 for t in v.split())  # -0.0 == 0.0
        except ValueError:
            return v

    attrs = {k: num_or_str(mirror_attr(e.tag, k, v) if mirror else v) for k, v in e.attrib.items()}
    return (e.tag, sorted(attrs.items()), [canonical(c, mirror) for c in e])


@pytest.mark.parametrize("fmt", ["urdf", "mjcf"])
def test_left_export_is_the_mirror_of_the_right(fmt: str) -> None:
    export = getattr(melarm.export, fmt)
    right = ET.fromstring(export("right"))
    left = ET.fromstring(export("left"))
    assert canonical(left, mirror=False) == canonical(right, mirror=True)
    # And the test can fail: the right arm is not its own mirror.
    assert canonical(right, mirror=False) != canonical(right, mirror=True)


def test_left_arm_in_pinocchio_is_the_mirrored_right() -> None:
    model = pin_model(melarm.export.urdf())
    data = model.createData()
    q = postures(melarm.Arm(), 200, seed=3)
    m = np.diag([-1.0, 1.0, 1.0])
    r, l_ = model.getFrameId("right_hand"), model.getFrameId("left_hand")
    for n in range(len(q)):
        pin.framesForwardKinematics(model, data, pin_q(model, {"right": q[n], "left": q[n]}))
        assert np.abs(data.oMf[l_].translation - m @ data.oMf[r].translation).max() < TOL
        assert np.abs(data.oMf[l_].rotation - m @ data.oMf[r].rotation @ m).max() < TOL


def test_pinocchio_puts_the_left_arm_first() -> None:
    # The order export.py's docstring and pinocchio_order promise: the file
    # lists the right arm first, Pinocchio loads the left arm first.
    melarm_names = [f"{s}_joint{i}" for s in SIDES for i in range(1, 8)]
    left_first = melarm_names[7:] + melarm_names[:7]
    for scene in (False, True):
        text = melarm.export.urdf(scene=scene)
        assert text.index("right_joint1") < text.index("left_joint1")
        model = pin_model(text)
        assert list(model.names)[1:] == left_first
        assert [model.joints[model.getJointId(n)].idx_q for n in left_first] == list(range(14))
        assert [model.joints[model.getJointId(n)].idx_v for n in left_first] == list(range(14))
    order = melarm.export.pinocchio_order()
    assert [melarm_names[k] for k in order] == left_first
    np.testing.assert_array_equal(order[order], np.arange(14))  # its own inverse
    for s in SIDES:
        model = pin_model(melarm.export.urdf(s))
        assert list(model.names)[1:] == [f"{s}_joint{i}" for i in range(1, 8)]
        np.testing.assert_array_equal(melarm.export.pinocchio_order(s), np.arange(7))
    with pytest.raises(ValueError, match="arm must be"):
        melarm.export.pinocchio_order("middle")  # type: ignore[arg-type]


def test_pinocchio_order_maps_melarm_vectors_both_ways() -> None:
    # The docstring's example: right-then-left angles indexed by the order
    # are Pinocchio's q; Pinocchio's gravity indexed by it is melarm's.
    model = pin_model(melarm.export.urdf())
    data = model.createData()
    order = melarm.export.pinocchio_order()
    arms = {s: melarm.Arm(s) for s in SIDES}
    qs = {s: postures(arms[s], 50, seed=10 + k) for k, s in enumerate(SIDES)}
    frames = {s: model.getFrameId(f"{s}_hand") for s in SIDES}
    for n in range(50):
        q = np.concatenate([qs["right"][n], qs["left"][n]])[order]
        np.testing.assert_array_equal(q, pin_q(model, {s: qs[s][n] for s in SIDES}))
        pin.framesForwardKinematics(model, data, q)
        for s in SIDES:
            want = arms[s].fk(qs[s][n]).hand + SHOULDER[s]
            assert np.abs(data.oMf[frames[s]].translation - want).max() < TOL
        g = pin.computeGeneralizedGravity(model, data, q)[order]
        tau = np.concatenate([arms[s].gravity_torques(qs[s][n]) for s in SIDES])
        assert np.abs(g + tau).max() < TOL


# --- Command line and errors ----------------------------------------------


def test_command_line_writes_the_same_text(tmp_path: Any) -> None:
    out = tmp_path / "melarm.xml"
    code = melarm.cli_main(["export", "mjcf", "--arm", "left", "--scene", "-o", str(out)])
    assert code == 0
    assert out.read_text() == melarm.export.mjcf("left", scene=True)
    run = subprocess.run(
        [sys.executable, "-m", "melarm", "export", "urdf"], capture_output=True, text=True, check=True
    )
    assert run.stdout == melarm.export.urdf()


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="arm must be"):
        melarm.export.urdf("middle")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="format must be"):
        melarm._melarm._export("sdf")  # type: ignore[arg-type]
    with pytest.raises(melarm.InvalidParameterError, match=r"masses\[2\]"):
        melarm.export.mjcf(model=melarm.Arm(masses=[1.0, 1.0, 0.0]))
    # A massless segment is fine in URDF (Pinocchio takes it).
    pin.buildModelFromXML(melarm.export.urdf(model=melarm.Arm(masses=[1.0, 1.0, 0.0])))
    with pytest.raises(TypeError):
        melarm.export.urdf(model="right")  # type: ignore[arg-type]
    assert melarm.cli_main(["export", "sdf"]) == 2
