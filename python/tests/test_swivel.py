"""The exact feasible swivel set, every IK solution and IK that follows a
seed, from Python."""

from __future__ import annotations

import numpy as np
import pytest

import melarm

LIMITS_LO = np.radians([-30, -60, -60, -60, -150, -45, -45])
LIMITS_HI = np.radians([60, 30, 60, 60, 150, 90, 45])


def in_limits(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(LIMITS_LO, LIMITS_HI, (n, 7))


@pytest.mark.parametrize("side", ["right", "left"])
def test_lowest_feasible_solves_every_in_limit_posture(side: str) -> None:
    arm = melarm.Arm(side)
    q = in_limits(np.random.default_rng(1), 20_000)
    pose = arm.fk(q)
    sol = arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", errors="nan")
    assert not np.isnan(sol).any()
    back = arm.fk(sol)
    assert np.abs(back.hand - pose.hand).max() < 1e-9
    assert np.all(sol >= LIMITS_LO) and np.all(sol <= LIMITS_HI)
    # Never higher than the posture the target came from.
    assert np.all(arm.potential_energy(sol) <= arm.potential_energy(q) + 1e-9)


@pytest.mark.parametrize("side", ["right", "left"])
def test_feasible_swivels_are_where_ik_succeeds(side: str) -> None:
    arm = melarm.Arm(side)
    rng = np.random.default_rng(2)
    for q in in_limits(rng, 30):
        pose = arm.fk(q)
        arcs = arm.feasible_swivels(pose.hand, pose.hand_rotation)
        assert arcs.ndim == 2 and arcs.shape[1] == 2 and arcs.shape[0] >= 1
        assert np.all(arcs[:, 0] <= arcs[:, 1])
        assert np.all(np.diff(arcs[:, 0]) > 0)
        assert arcs.min() >= -np.pi and arcs.max() <= np.pi
        for phi in np.linspace(-np.pi, np.pi, 181)[1:-1]:
            if np.min(np.abs(arcs - phi)) < 1e-9:
                continue
            inside = bool(np.any((arcs[:, 0] <= phi) & (phi <= arcs[:, 1])))
            try:
                arm.ik(pose.hand, pose.hand_rotation, swivel=float(phi))
                ok = True
            except melarm.JointLimitError:
                ok = False
            assert ok == inside, (phi, arcs)
        # A margin shrinks the set.
        inner = arm.feasible_swivels(pose.hand, pose.hand_rotation, margin=np.radians(2))
        assert (inner[:, 1] - inner[:, 0]).sum() <= (arcs[:, 1] - arcs[:, 0]).sum() + 1e-12


def test_margin_keeps_lowest_feasible_inside() -> None:
    arm = melarm.Arm("right")
    q = in_limits(np.random.default_rng(3), 2000)
    pose = arm.fk(q)
    m = np.radians(2)
    sol = arm.ik(pose.hand, pose.hand_rotation, swivel="lowest-feasible", margin=m, errors="nan")
    ok = ~np.isnan(sol).any(axis=1)
    assert ok.sum() > 1000
    assert np.all(sol[ok] >= LIMITS_LO + m - 1e-9) and np.all(sol[ok] <= LIMITS_HI - m + 1e-9)
    with pytest.raises(ValueError):
        arm.ik(pose.hand[0], pose.hand_rotation[0], swivel=0.3, margin=0.1)
    with pytest.raises(ValueError):
        arm.ik(pose.hand[0], pose.hand_rotation[0], swivel="lowest-feasible", margin=-1.0)


@pytest.mark.parametrize("side", ["right", "left"])
def test_nearest_returns_the_seed_and_broadcasts(side: str) -> None:
    arm = melarm.Arm(side)
    q = in_limits(np.random.default_rng(4), 200)
    pose = arm.fk(q)
    near = arm.ik(pose.hand, pose.hand_rotation, swivel="nearest", seed=q)
    assert np.abs(near - q).max() < 1e-6
    # One seed for every target.
    one = arm.ik(pose.hand, pose.hand_rotation, swivel="nearest", seed=q[0])
    assert one.shape == (200, 7)
    assert np.abs(arm.fk(one).hand - pose.hand).max() < 1e-9
    # One target, many seeds.
    many = arm.ik(pose.hand[0], pose.hand_rotation[0], swivel="nearest", seed=q[:5])
    assert many.shape == (5, 7)
    with pytest.raises(ValueError, match="seed"):
        arm.ik(pose.hand, pose.hand_rotation, swivel="nearest")
    with pytest.raises(ValueError, match="nearest"):
        arm.ik(pose.hand, pose.hand_rotation, swivel=0.0, seed=q)
    with pytest.raises(ValueError):
        arm.ik(pose.hand, pose.hand_rotation, swivel="nearest", seed=q[:3])
    with pytest.raises(ValueError):
        arm.ik_wrist(pose.wrist, swivel="nearest")


@pytest.mark.parametrize("side", ["right", "left"])
def test_ik_all_gives_eight_postures_at_the_pose(side: str) -> None:
    arm = melarm.Arm(side)
    q = in_limits(np.random.default_rng(5), 1)[0]
    pose = arm.fk(q)
    all_ = arm.ik_all(pose.hand, pose.hand_rotation, swivel=0.4)
    assert all_.shape == (8, 7)
    back = arm.fk(all_)
    assert np.abs(back.hand - pose.hand).max() < 1e-9
    assert np.abs(back.hand_rotation - pose.hand_rotation).max() < 1e-9
    inside = arm.ik_all(pose.hand, pose.hand_rotation, swivel=0.4, within_limits=True)
    assert inside.shape[0] <= 8
    assert np.all(inside >= LIMITS_LO) and np.all(inside <= LIMITS_HI)
    with pytest.raises(ValueError):
        arm.ik_all(np.zeros((2, 3)), pose.hand_rotation)
    with pytest.raises(melarm.NonFiniteError):
        arm.feasible_swivels([np.nan, 0.0, 0.0], pose.hand_rotation)
    with pytest.raises(melarm.NotARotationError):
        arm.ik_all(pose.hand, 2.0 * pose.hand_rotation)
