"""Forward and inverse kinematics through Python: IK then FK reaches the
target, the swivel family, the left arm as the mirror image, shapes."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import M, quat_to_rot, random_rotations, within_table1
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import melarm

TOL = 1e-9

angles = arrays(np.float64, 7, elements=st.floats(-np.pi, np.pi))
quaternions = arrays(np.float64, 4, elements=st.floats(-1, 1)).filter(
    lambda v: np.linalg.norm(v) > 0.1
)


def rot_x(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def reference_fk(arm: melarm.Arm, q: np.ndarray) -> tuple[np.ndarray, ...]:
    """Eqs 1-6 written out with numpy (right arm)."""
    l1, l2, l3 = arm.lengths
    ce = rot_x(q[0]) @ rot_y(q[1]) @ rot_z(q[2])
    cw = ce @ rot_x(q[3])
    ch = cw @ rot_z(q[4]) @ rot_y(q[5]) @ rot_x(q[6])
    k = np.array([0.0, 0.0, 1.0])
    pe = -l1 * ce @ k
    pw = pe - l2 * cw @ k
    ph = pw - l3 * ch @ k
    return pe, pw, ph, ce, cw, ch


def test_zero_posture_hangs_straight_down(right: melarm.Arm) -> None:
    pose = right.fk(np.zeros(7))
    np.testing.assert_allclose(pose.elbow, [0, 0, -0.63], atol=1e-15)
    np.testing.assert_allclose(pose.wrist, [0, 0, -1.18], atol=1e-15)
    np.testing.assert_allclose(pose.hand, [0, 0, -1.48], atol=1e-15)
    for r in (pose.elbow_rotation, pose.wrist_rotation, pose.hand_rotation):
        np.testing.assert_allclose(r, np.eye(3), atol=1e-15)


def test_positive_t1_swings_forward_negative_t2_outward(right: melarm.Arm) -> None:
    assert right.fk([0.3, 0, 0, 0, 0, 0, 0]).hand[1] > 0
    assert right.fk([0, -0.3, 0, 0, 0, 0, 0]).hand[0] > 0


@given(angles)
def test_fk_matches_the_equations(q: np.ndarray) -> None:
    arm = melarm.Arm()
    pose = arm.fk(q)
    pe, pw, ph, ce, cw, ch = reference_fk(arm, q)
    for got, want in [
        (pose.elbow, pe),
        (pose.wrist, pw),
        (pose.hand, ph),
        (pose.elbow_rotation, ce),
        (pose.wrist_rotation, cw),
        (pose.hand_rotation, ch),
    ]:
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@given(angles)
def test_ik_then_fk_reaches_the_target_free_arm(q: np.ndarray) -> None:
    arm = melarm.Arm(limits=None)
    pose = arm.fk(q)
    for swivel in (0.0, 0.7, -2.0):
        sol = arm.ik(pose.hand, pose.hand_rotation, swivel=swivel)
        back = arm.fk(sol)
        np.testing.assert_allclose(back.hand, pose.hand, rtol=0, atol=TOL)
        np.testing.assert_allclose(back.hand_rotation, pose.hand_rotation, rtol=0, atol=TOL)
    sol = arm.ik(pose.wrist, pose.hand_rotation, target="wrist")
    back = arm.fk(sol)
    np.testing.assert_allclose(back.wrist, pose.wrist, rtol=0, atol=TOL)
    np.testing.assert_allclose(back.hand_rotation, pose.hand_rotation, rtol=0, atol=TOL)


@given(st.floats(0.1, 1.17), st.floats(-np.pi, np.pi), st.floats(-1, 1), quaternions)
def test_ik_wrist_and_ik_on_random_targets(
    r: float, azimuth: float, zdir: float, quat: np.ndarray
) -> None:
    arm = melarm.Arm(limits=None)
    s = np.sqrt(1 - zdir * zdir)
    wrist = r * np.array([s * np.cos(azimuth), s * np.sin(azimuth), zdir])
    t = arm.ik_wrist(wrist)
    q = np.concatenate([t, np.zeros(3)])
    np.testing.assert_allclose(arm.fk(q).wrist, wrist, rtol=0, atol=TOL)
    k = quat_to_rot(quat)
    q = arm.ik(wrist, k, target="wrist")
    pose = arm.fk(q)
    np.testing.assert_allclose(pose.wrist, wrist, rtol=0, atol=TOL)
    np.testing.assert_allclose(pose.hand_rotation, k, rtol=0, atol=TOL)


def test_ik_then_fk_within_table1_limits(right: melarm.Arm, rng: np.random.Generator) -> None:
    q = within_table1(rng, 2000)
    pose = right.fk(q)
    sol = right.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible")
    assert sol.shape == (2000, 7)
    assert right.within_limits(sol).all()
    back = right.fk(sol)
    np.testing.assert_allclose(back.hand, pose.hand, rtol=0, atol=TOL)
    np.testing.assert_allclose(back.hand_rotation, pose.hand_rotation, rtol=0, atol=TOL)
    # Lowest feasible: never above the posture it came from (minimum
    # potential energy within the limits).
    assert np.all(right.potential_energy(sol) <= right.potential_energy(q) + 1e-9)


def test_lowest_elbow_is_lowest_on_the_circle(free: melarm.Arm) -> None:
    wrist = np.array([0.1, 0.6, -0.9])
    low = free.fk(np.concatenate([free.ik_wrist(wrist), np.zeros(3)]))
    assert np.linalg.norm(low.elbow) == pytest.approx(0.63, abs=1e-12)
    for phi in np.linspace(-3, 3, 13):
        t = free.ik_wrist(wrist, phi)
        p = free.fk(np.concatenate([t, np.zeros(3)]))
        np.testing.assert_allclose(p.wrist, wrist, atol=TOL)
        assert p.elbow[2] >= low.elbow[2] - 1e-12
    np.testing.assert_array_equal(free.ik_wrist(wrist, "lowest"), free.ik_wrist(wrist, 0.0))


def test_lowest_feasible_wrist_is_within_limits(right: melarm.Arm, rng: np.random.Generator) -> None:
    q = within_table1(rng, 500)
    wrists = right.fk(q).wrist
    t = right.ik_wrist(wrists, swivel="lowest-feasible")
    full = np.concatenate([t, np.zeros((500, 3))], axis=1)
    assert right.within_limits(full).all()
    np.testing.assert_allclose(right.fk(full).wrist, wrists, atol=TOL)


@given(angles)
def test_left_is_the_mirror_of_the_right(q: np.ndarray) -> None:
    right, left = melarm.Arm("right"), melarm.Arm("left")
    pr, pl = right.fk(q), left.fk(q)
    for a, b in [(pr.elbow, pl.elbow), (pr.wrist, pl.wrist), (pr.hand, pl.hand)]:
        np.testing.assert_allclose(b, M @ a, rtol=0, atol=1e-15)
    for a, b in [
        (pr.elbow_rotation, pl.elbow_rotation),
        (pr.wrist_rotation, pl.wrist_rotation),
        (pr.hand_rotation, pl.hand_rotation),
    ]:
        np.testing.assert_allclose(b, M @ a @ M, rtol=0, atol=1e-15)
    # The same angles solve the mirrored target.
    rf, lf = right.without_limits(), left.without_limits()
    np.testing.assert_allclose(
        lf.ik(pl.hand, pl.hand_rotation, swivel=0.4),
        rf.ik(pr.hand, pr.hand_rotation, swivel=0.4),
        rtol=0,
        atol=1e-12,
    )


def test_left_ik_then_fk(left: melarm.Arm, rng: np.random.Generator) -> None:
    q = within_table1(rng, 500)
    pose = left.fk(q)
    sol = left.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible")
    back = left.fk(sol)
    np.testing.assert_allclose(back.hand, pose.hand, atol=TOL)
    np.testing.assert_allclose(back.hand_rotation, pose.hand_rotation, atol=TOL)


def test_shapes(right: melarm.Arm, free: melarm.Arm, rng: np.random.Generator) -> None:
    for lead in [(), (5,), (0,), (2, 3)]:
        q = rng.uniform(-0.5, 0.5, lead + (7,))
        pose = right.fk(q)
        assert pose.elbow.shape == pose.wrist.shape == pose.hand.shape == lead + (3,)
        assert pose.hand_rotation.shape == lead + (3, 3)
        assert right.gravity_torques(q).shape == lead + (7,)
        assert right.jacobian(q).shape == lead + (3, 7)
        assert right.external_torques(q, np.ones(lead + (3,))).shape == lead + (7,)
        assert right.external_torques(q, np.ones(3)).shape == lead + (7,)
        assert free.ik_wrist(pose.wrist).shape == lead + (4,)
        assert free.ik(pose.hand, pose.hand_rotation).shape == lead + (7,)
        if lead:
            assert right.within_limits(q).shape == lead
            assert right.potential_energy(q).shape == lead
        else:
            assert isinstance(right.within_limits(q), bool)
            assert isinstance(right.potential_energy(q), float)
    # One rotation for many positions, and the other way round.
    pos = right.fk(rng.uniform(-0.3, 0.3, (4, 7))).hand
    assert free.ik(pos, np.eye(3), errors="nan").shape == (4, 7)
    assert free.ik(pos[0], np.broadcast_to(np.eye(3), (4, 3, 3)), errors="nan").shape == (4, 7)


def test_batch_equals_loop_of_singles(right: melarm.Arm, rng: np.random.Generator) -> None:
    q = within_table1(rng, 64)
    f = rng.normal(size=(64, 3)) * 10
    pose = right.fk(q)
    free = right.without_limits()
    tau = right.gravity_torques(q) + right.external_torques(q, f)
    batch = {
        "fk": np.concatenate([pose.hand, pose.hand_rotation.reshape(64, 9)], axis=1),
        "gravity": right.gravity_torques(q),
        "potential": right.potential_energy(q),
        "external": right.external_torques(q, f),
        "jacobian": right.jacobian(q),
        "estimate": right.estimate_force(q, tau),
        "ik_wrist": free.ik_wrist(pose.wrist, 0.3),
        "ik": right.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible"),
        "within": right.within_limits(q * 1.5),
    }
    for i in range(64):
        p = right.fk(q[i])
        single = {
            "fk": np.concatenate([p.hand, p.hand_rotation.reshape(9)]),
            "gravity": right.gravity_torques(q[i]),
            "potential": right.potential_energy(q[i]),
            "external": right.external_torques(q[i], f[i]),
            "jacobian": right.jacobian(q[i]),
            "estimate": right.estimate_force(q[i], tau[i]),
            "ik_wrist": free.ik_wrist(pose.wrist[i], 0.3),
            "ik": right.ik(pose.hand[i], pose.hand_rotation[i], swivel="lowest-feasible"),
            "within": right.within_limits(q[i] * 1.5),
        }
        for k, v in single.items():
            np.testing.assert_array_equal(batch[k][i], v, err_msg=k)


def test_strided_and_fortran_inputs(right: melarm.Arm, rng: np.random.Generator) -> None:
    q = rng.uniform(-0.5, 0.5, (10, 7))
    want = right.gravity_torques(q)
    np.testing.assert_array_equal(right.gravity_torques(np.asfortranarray(q)), want)
    wide = np.zeros((10, 14))
    wide[:, ::2] = q
    np.testing.assert_array_equal(right.gravity_torques(wide[:, ::2]), want)
    np.testing.assert_array_equal(right.gravity_torques(q[::-1])[::-1], want)
    np.testing.assert_array_equal(right.gravity_torques(q.tolist()), want)
    np.testing.assert_array_equal(
        right.gravity_torques(q.astype(np.float32)), right.gravity_torques(q.astype(np.float32).astype(float))
    )
    np.testing.assert_array_equal(right.fk(np.zeros(7, dtype=int)).hand, right.fk(np.zeros(7)).hand)
    # Big-endian float64 is converted too.
    np.testing.assert_array_equal(right.gravity_torques(q.astype(">f8")), want)


def test_random_rotations_helper(rng: np.random.Generator) -> None:
    r = random_rotations(rng, 10)
    np.testing.assert_allclose(r @ r.transpose(0, 2, 1), np.broadcast_to(np.eye(3), (10, 3, 3)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0)
