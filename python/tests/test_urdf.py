"""``melarm.Arm.from_urdf``: any spherical-revolute-spherical arm from a URDF
file, checked against independent libraries on the KUKA LBR iiwa that ships
with PyBullet: Pinocchio (``pin``) for the tool frame, the Jacobian and the
generalized gravity, and ssik's forward kinematics. melarm's own export
loads back as Table 1's arm; every error names what is wrong."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

import melarm
import melarm.export

TOL = 1e-9
IIWA_BASE, IIWA_TIP = "lbr_iiwa_link_0", "lbr_iiwa_link_7"


@pytest.fixture(scope="module")
def iiwa_path() -> Path:
    pybullet_data = pytest.importorskip("pybullet_data")
    path = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"
    if not path.is_file():
        pytest.skip(f"{path} is not in this pybullet_data")
    return path


def in_limits(arm: melarm.Arm, n: int, seed: int) -> np.ndarray:
    """``n`` postures drawn uniformly within the arm's limits."""
    lim = arm.limits
    assert lim is not None
    rng = np.random.default_rng(seed)
    return rng.uniform(lim[:, 0], lim[:, 1], size=(n, 7))


def pinocchio_reference(path: Path, tip: str, q: np.ndarray) -> tuple[np.ndarray, ...]:
    """Pinocchio's tool point, rotation, linear Jacobian (world-aligned)
    and generalized gravity at each posture of ``q``."""
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    assert model.nq == 7
    frame = model.getFrameId(tip)
    n = len(q)
    pos, rot = np.empty((n, 3)), np.empty((n, 3, 3))
    jac, g = np.empty((n, 3, 7)), np.empty((n, 7))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(model, data, qi)
        pos[i] = data.oMf[frame].translation
        rot[i] = data.oMf[frame].rotation
        jac[i] = pin.computeFrameJacobian(model, data, qi, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        g[i] = pin.computeGeneralizedGravity(model, data, qi)
    return pos, rot, jac, g


def max_errors(arm: melarm.Arm, path: Path, tip: str, q: np.ndarray) -> dict[str, float]:
    pos, rot, jac, g = pinocchio_reference(path, tip, q)
    pose = arm.fk(q)
    return {
        "tool point": float(np.abs(pose.hand - pos).max()),
        "tool rotation": float(np.abs(pose.hand_rotation - rot).max()),
        "jacobian": float(np.abs(arm.jacobian(q) - jac).max()),
        # melarm's torques are those of gravity on the joints: minus g(q).
        "gravity": float(np.abs(arm.gravity_torques(q) + g).max()),
    }


def test_the_iiwa_agrees_with_pinocchio_on_10000_postures(iiwa_path: Path) -> None:
    # Pinocchio's gravity is 9.81.
    arm = melarm.Arm.from_urdf(iiwa_path, base=IIWA_BASE, tip=IIWA_TIP, gravity=9.81)
    assert arm.is_chain
    assert 0.0 <= arm.chain_residual < 1e-9
    q = in_limits(arm, 10_000, seed=20260)
    errors = max_errors(arm, iiwa_path, IIWA_TIP, q)
    print("max |melarm - Pinocchio| (iiwa):", errors)
    assert all(e < TOL for e in errors.values()), errors


def test_defaults_find_the_iiwas_root_and_leaf(iiwa_path: Path) -> None:
    assert melarm.Arm.from_urdf(iiwa_path) == melarm.Arm.from_urdf(
        iiwa_path, base=IIWA_BASE, tip=IIWA_TIP
    )
    arm = melarm.Arm.from_urdf(str(iiwa_path))
    assert arm.gravity == melarm.STANDARD_GRAVITY
    np.testing.assert_array_equal(arm.rates, np.full(7, 10.0))
    lim = arm.limits
    assert lim is not None and lim[0, 1] == 2.96705972839 and lim[6, 0] == -3.05432619099


def test_a_heavy_base_and_a_fixed_tool_agree_with_pinocchio(iiwa_path: Path, tmp_path: Path) -> None:
    # The base link given 5 kg (it does not move: no torque), and a tool
    # link fixed to link 7, off its axis and turned, with 1.5 kg of its own
    # and a fixed 0.4 kg sensor hanging off it: the tool frame is the
    # tool's, its mass and the sensor's join body 7.
    text = iiwa_path.read_text()
    assert text.count('<mass value="0.0"/>') == 1
    text = text.replace('<mass value="0.0"/>', '<mass value="5.0"/>')
    inertia = '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>'
    extra = f"""
  <link name="tool"><inertial><origin xyz="0.01 0.02 0.05"/><mass value="1.5"/>{inertia}</inertial></link>
  <joint name="tool_mount" type="fixed"><parent link="lbr_iiwa_link_7"/><child link="tool"/>
    <origin xyz="0.02 -0.01 0.126" rpy="0.3 -0.2 0.5"/></joint>
  <link name="sensor"><inertial><origin xyz="0 0.03 0"/><mass value="0.4"/>{inertia}</inertial></link>
  <joint name="sensor_mount" type="fixed"><parent link="tool"/><child link="sensor"/>
    <origin xyz="0.05 0 0.02" rpy="0 0.7 0"/></joint>
  <link name="tcp"/>
  <joint name="tcp_mount" type="fixed"><parent link="tool"/><child link="tcp"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
</robot>"""
    text = text.replace("</robot>", extra)
    path = tmp_path / "iiwa_tool.urdf"
    path.write_text(text)
    arm = melarm.Arm.from_urdf(path, base=IIWA_BASE, tip="tcp", gravity=9.81)
    q = in_limits(arm, 2000, seed=7)
    errors = max_errors(arm, path, "tcp", q)
    print("max |melarm - Pinocchio| (iiwa with a tool):", errors)
    assert all(e < TOL for e in errors.values()), errors
    # Two leaves below the base now: the tip must be named.
    with pytest.raises(melarm.UrdfError, match="leaf links") as info:
        melarm.Arm.from_urdf(path)
    assert info.value.kind == "several-leaves"
    assert set(info.value.names) == {"sensor", "tcp"}


def test_the_iiwa_agrees_with_ssik_forward_kinematics(iiwa_path: Path) -> None:
    ssik = pytest.importorskip("ssik")
    pytest.importorskip("urchin")
    manip = ssik.Manipulator.from_urdf(str(iiwa_path), base=IIWA_BASE, ee=IIWA_TIP)
    arm = melarm.Arm.from_urdf(iiwa_path, base=IIWA_BASE, tip=IIWA_TIP)
    q = in_limits(arm, 300, seed=11)
    pose = arm.fk(q)
    worst = 0.0
    for i, qi in enumerate(q):
        t = np.asarray(manip.fk(qi))
        worst = max(worst, np.abs(t[:3, 3] - pose.hand[i]).max(), np.abs(t[:3, :3] - pose.hand_rotation[i]).max())
    print("max |melarm - ssik| (iiwa FK):", worst)
    assert worst < TOL


@pytest.fixture(scope="module")
def export_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("urdf") / "melarm.urdf"
    path.write_text(melarm.export.urdf("both"))
    return path


def test_melarms_export_loads_back_as_table_1(export_path: Path) -> None:
    arm = melarm.Arm.from_urdf(export_path, base="right_shoulder", tip="right_hand")
    assert arm == melarm.Arm("right")
    assert not arm.is_chain and arm.chain_residual == 0.0
    # The left arm's axes are mirrored in the export: a right-handed chain
    # arm whose angles are the left arm's, with the same points.
    left = melarm.Arm.from_urdf(export_path, base="left_shoulder", tip="left_hand")
    assert left.is_chain and left.side == "right"
    q = np.random.default_rng(3).uniform(-3, 3, size=(2000, 7))
    a, b = left.fk(q), melarm.Arm("left").fk(q)
    for name in ("elbow", "wrist", "hand", "hand_rotation"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        left.gravity_torques(q), melarm.Arm("left").gravity_torques(q), rtol=0, atol=1e-12
    )
    # From the torso, the right shoulder is 0.4 m to the right.
    torso = melarm.Arm.from_urdf(export_path, base="torso", tip="right_hand")
    np.testing.assert_allclose(
        torso.fk(q).hand, melarm.Arm("right").fk(q).hand + [0.4, 0.0, 0.0], rtol=0, atol=1e-12
    )


def test_a_chain_that_is_not_srs_raises_naming_the_joints(export_path: Path, tmp_path: Path) -> None:
    text = export_path.read_text()
    start = text.index('<joint name="right_joint3"')
    end = text.index("</joint>", start)
    joint = text[start:end]
    assert joint.count('xyz="0 0 0"') == 1
    moved = text[:start] + joint.replace('xyz="0 0 0"', 'xyz="0.001 0 0"') + text[end:]
    path = tmp_path / "moved.urdf"
    path.write_text(moved)
    with pytest.raises(melarm.NotSrsError, match="joints right_joint1 and right_joint3") as info:
        melarm.Arm.from_urdf(path, base="right_shoulder", tip="right_hand")
    e = info.value
    assert isinstance(e, melarm.UrdfError) and isinstance(e, melarm.MelarmError)
    assert isinstance(e, ValueError)
    assert e.joints == ("right_joint1", "right_joint3")
    assert e.kind == "not-srs" and 1e-4 < e.value < 1e-3 and e.tolerance == 1e-9
    assert e.path == str(path)


def test_file_errors(export_path: Path, tmp_path: Path) -> None:
    missing = tmp_path / "missing.urdf"
    with pytest.raises(FileNotFoundError) as info:
        melarm.Arm.from_urdf(missing)
    assert info.value.filename == str(missing)
    assert "cannot read URDF file" in str(info.value)
    with pytest.raises(IsADirectoryError):
        melarm.Arm.from_urdf(tmp_path)
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="x"><link name="a"></robot>')
    with pytest.raises(melarm.UrdfError, match="cannot parse URDF file") as parse:
        melarm.Arm.from_urdf(bad)
    assert parse.value.kind == "parse" and isinstance(parse.value, ValueError)
    with pytest.raises(melarm.UrdfError, match='no link named "shoulder"') as link:
        melarm.Arm.from_urdf(export_path, base="shoulder")
    assert link.value.kind == "missing-link" and "right_hand" in link.value.names
    with pytest.raises(melarm.UrdfError, match="has 6 moving joints") as count:
        melarm.Arm.from_urdf(export_path, base="right_shoulder", tip="right_link6")
    assert count.value.names == tuple(f"right_joint{i}" for i in range(1, 7))
    # A value the arm's model refuses: the model's exception is the cause.
    with pytest.raises(melarm.UrdfError) as model:
        melarm.Arm.from_urdf(export_path, base="right_shoulder", gravity=-1.0)
    assert model.value.kind == "model"
    assert isinstance(model.value.cause, melarm.InvalidParameterError)
    assert model.value.__cause__ is model.value.cause


def test_chain_arms_pickle_and_keep_their_chain(iiwa_path: Path) -> None:
    arm = melarm.Arm.from_urdf(iiwa_path)
    for a in (arm, arm.with_side("left"), arm.without_limits()):
        b = pickle.loads(pickle.dumps(a))
        assert b == a and b.is_chain and b.side == a.side
        assert (b.limits is None) == (a.limits is None)
        q = np.linspace(-1, 1, 7)
        np.testing.assert_array_equal(b.fk(q).hand, a.fk(q).hand)
    assert repr(arm).startswith('Arm(<chain>, side="right"')
    with pytest.raises(melarm.ChainUnsupportedError) as info:
        melarm.export.urdf("right", model=arm)
    assert isinstance(info.value, NotImplementedError) and info.value.function == "export"


def test_the_left_mirror_of_a_chain_arm_mirrors_its_points(iiwa_path: Path) -> None:
    arm = melarm.Arm.from_urdf(iiwa_path)
    q = in_limits(arm, 100, seed=5)
    m = np.diag([-1.0, 1.0, 1.0])
    np.testing.assert_allclose(
        arm.with_side("left").fk(q).hand, arm.fk(q).hand @ m, rtol=0, atol=1e-12
    )


def test_every_entry_point_serves_a_chain_arm(iiwa_path: Path) -> None:
    arm = melarm.Arm.from_urdf(iiwa_path)
    q = in_limits(arm, 64, seed=2)
    pose = arm.fk(q)
    assert pose.hand.shape == (64, 3) and pose.hand_rotation.shape == (64, 3, 3)
    np.testing.assert_array_equal(arm.fk(q[5]).hand, pose.hand[5])
    for f, out in (
        (arm.gravity_torques, (64, 7)),
        (arm.jacobian, (64, 3, 7)),
        (arm.potential_energy, (64,)),
        (arm.within_limits, (64,)),
    ):
        r = f(q)
        assert np.shape(r) == out and np.all(np.isfinite(r)), f
        np.testing.assert_array_equal(np.asarray(f(q[3])), np.asarray(r)[3])
    assert bool(np.all(arm.within_limits(q)))
    force = np.array([1.0, -2.0, 3.0])
    tau = arm.external_torques(q, force)
    np.testing.assert_allclose(tau, np.einsum("nij,i->nj", arm.jacobian(q), force), rtol=0, atol=1e-12)
    est = arm.estimate_force(q, tau + arm.gravity_torques(q))
    np.testing.assert_allclose(est, np.broadcast_to(force, (64, 3)), rtol=0, atol=1e-6)
    # The inverse kinematics solves each posture's own tool pose.
    pos, rot = pose.hand, pose.hand_rotation
    wrist = pose.wrist
    results = {
        "ik_wrist": arm.ik_wrist(wrist, errors="nan"),
        "ik": arm.ik(pos, rot, errors="nan"),
        "ik lowest-feasible": arm.ik(pos, rot, swivel="lowest-feasible"),
        "ik nearest": arm.ik(pos, rot, swivel="nearest", seed=q),
        "ik_all": arm.ik_all(pos[0], rot[0]),
        "feasible_swivels": arm.feasible_swivels(pos[0], rot[0]),
    }
    assert results["ik_wrist"].shape == (64, 4)
    for key in ("ik", "ik lowest-feasible", "ik nearest"):
        sol = results[key]
        ok = np.all(np.isfinite(sol), axis=1)
        assert ok.any(), key
        np.testing.assert_allclose(arm.fk(sol[ok]).hand, pos[ok], rtol=0, atol=1e-9)
    # Every in-limit posture's pose has a feasible swivel: the lowest
    # feasible elbow solves all of them, within the limits.
    assert np.all(np.isfinite(results["ik lowest-feasible"]))
    assert bool(np.all(arm.within_limits(results["ik lowest-feasible"])))
    np.testing.assert_allclose(results["ik nearest"], q, rtol=0, atol=1e-6)
    assert results["feasible_swivels"].shape[1] == 2 and len(results["feasible_swivels"]) > 0
    if results["ik_all"] is not None:
        sols = results["ik_all"]
        assert sols.shape[1] == 7 and len(sols) > 0
        np.testing.assert_allclose(arm.fk(sols).hand, np.broadcast_to(pos[0], (len(sols), 3)), rtol=0, atol=1e-9)


def test_the_readme_shows_the_generated_ssik_comparison() -> None:
    # The README's comparison with ssik is docs/ssik.md as
    # benches/ssik_compare.py wrote it (the script's own output).
    root = Path(__file__).resolve().parents[2]
    md = (root / "docs/ssik.md").read_text(encoding="utf-8")
    readme = (root / "README.md").read_text(encoding="utf-8")
    for block in md.strip().split("\n\n"):
        assert block in readme, block.splitlines()[0]
    # Every ssik solution lay in melarm's exact set, and melarm answered
    # every pose.
    row = next(line for line in md.splitlines() if line.startswith("| melarm `feasible_swivels`"))
    found, total = (int(v) for v in row.split("|")[4].split("(")[0].split(" of "))
    assert found == total > 0 and " 0 of " in row
