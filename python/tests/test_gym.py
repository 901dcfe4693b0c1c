"""``melarm.gym.TeleopTransferEnv``: the Gymnasium environment passes
Gymnasium's checker, its spaces come from the config, actions move the
master's target and the same seed gives the same episode. Gymnasium is a
test dependency (``scripts/test`` installs it), so
these tests run in CI rather than being skipped."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import melarm
import melarm.gym
from melarm.gym import ENV_ID, OBSERVATION_KEYS, TeleopTransferEnv

#: check_env's warnings that this environment earns by design: most sensor
#: readings (torques, pad forces, time) have no finite bound, and an environment made without
#: ``gymnasium.make`` has no spec to try render modes with.
EXPECTED_WARNINGS = ("infinity", "not having a spec")


def checked(env: gymnasium.Env) -> None:  # type: ignore[type-arg]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    unexpected = [
        str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED_WARNINGS)
    ]
    assert not unexpected, unexpected


def test_import_melarm_does_not_import_gymnasium() -> None:
    code = (
        "import sys, melarm; "
        "assert 'gymnasium' not in sys.modules, 'gymnasium'; "
        "assert 'melarm.gym' not in sys.modules, 'melarm.gym'"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_check_env_passes() -> None:
    env = TeleopTransferEnv(max_episode_steps=20, calibration_error=0.005, sensor_noise=0.5)
    checked(env.unwrapped)


def test_check_env_passes_through_make() -> None:
    env = gymnasium.make(ENV_ID)
    assert isinstance(env.unwrapped, TeleopTransferEnv)
    assert env.spec is not None and env.spec.max_episode_steps == 200
    checked(env.unwrapped)
    env.close()


def test_spaces_and_step_scale_come_from_the_config() -> None:
    env = TeleopTransferEnv()
    assert env.ticks_per_step == 6  # 120 Hz sensing, 20 Hz master
    assert env.max_increment == pytest.approx(0.002)  # 0.04 m/s / 20 Hz
    act = env.action_space
    assert isinstance(act, gymnasium.spaces.Box)
    assert act.shape == (3,) and act.dtype == np.float64
    assert np.all(act.low == -1.0) and np.all(act.high == 1.0)
    space = env.observation_space
    assert isinstance(space, gymnasium.spaces.Dict)
    assert set(space.spaces) == set(OBSERVATION_KEYS)
    assert set(OBSERVATION_KEYS) == set(melarm.Transfer().observation)
    assert all(s.dtype == np.float64 for s in space.spaces.values())


def test_joint_readings_are_bounded_by_the_arms_limits() -> None:
    env = TeleopTransferEnv()
    margin = melarm.Transfer().config["safety"]["joint_limit_margin"]
    assert margin == 0.02
    space = env.observation_space
    assert isinstance(space, gymnasium.spaces.Dict)
    for side in ("right", "left"):
        lim = melarm.Arm(side).limits
        assert lim is not None
        box = space[f"q_{side}"]
        assert isinstance(box, gymnasium.spaces.Box) and box.shape == (7,)
        # Table 1's ranges, widened by the band the safety monitor lets a
        # reading pass before it stops the run.
        np.testing.assert_array_equal(box.low, lim[:, 0] - margin)
        np.testing.assert_array_equal(box.high, lim[:, 1] + margin)
        assert box.is_bounded("both")
    # The torque readings have no certain bound (noise, bias, drift).
    assert not space["tau_right"].is_bounded("both")


def test_a_joint_held_at_its_limit_reads_past_it_and_stays_in_the_space() -> None:
    # Without the planning margin, random moves drive a joint of the right
    # arm onto its limit, where the servo holds it; its encoder (the angle
    # plus its fixed offset, quantised) can read past Table 1's range,
    # inside the safety margin. A space of the bare ranges would not hold
    # such an observation. Whether the offset points outward depends on the
    # seed: the episodes run until one does (every observation of every
    # episode inside the space).
    lim = melarm.Arm().limits
    assert lim is not None
    past = -1.0
    for seed in range(40):
        env = TeleopTransferEnv(max_increment=0.01, plan_margin=0.0, max_episode_steps=60)
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        assert obs in env.observation_space
        for k in range(60):
            if k % 20 == 0:
                action = rng.uniform(-1, 1, 3)
            obs, _, terminated, truncated, _ = env.step(action)
            assert obs in env.observation_space
            q = obs["q_right"]
            past = max(past, float(np.max(q - lim[:, 1])), float(np.max(lim[:, 0] - q)))
            if terminated or truncated:
                break
        assert truncated and not terminated
        if past > 0.0:
            break
    assert 0.0 < past < 0.02


def test_reset_reaches_the_grip_and_actions_move_the_target() -> None:
    env = TeleopTransferEnv(max_episode_steps=30)
    obs, info = env.reset(seed=0)
    assert info["phase"] == "transfer" and info["target_status"] is None
    assert obs in env.observation_space
    np.testing.assert_array_equal(obs["gripped"], [1.0, 1.0])
    start = info["target"]
    np.testing.assert_allclose(start, [0.0, 0.40, -1.25], atol=1e-9)
    t0 = float(obs["t"])
    up = np.array([0.0, 0.0, 1.0])
    for k in range(1, 26):
        obs, reward, terminated, truncated, info = env.step(up)
        assert info["target_status"] == "accepted"
        assert not terminated and not truncated
        assert reward == pytest.approx(-np.linalg.norm(info["internal_force"]))
        assert reward <= 0.0
    # 25 steps of 2 mm: the target is 5 cm up; 25 master ticks took 1.25 s.
    np.testing.assert_allclose(info["target"], start + [0.0, 0.0, 0.05], atol=1e-12)
    assert float(obs["t"]) - t0 == pytest.approx(25 * 0.05)
    # The master follows one step behind at most; the box rises with it.
    assert env.transfer is not None
    log = env.transfer.result().log
    assert log["target_z"][-1] == pytest.approx(-1.20, abs=0.0021)
    assert log["box_z"][-1] > -1.25 + 0.035
    # The observation is the sensors: no ground truth.
    assert set(obs) == set(OBSERVATION_KEYS)
    for _ in range(5):
        *_, truncated, info = env.step(np.zeros(3))
    assert truncated and env._steps == 30


def test_a_refused_target_leaves_the_last_accepted_one() -> None:
    env = TeleopTransferEnv(max_increment=1.0)  # 1 m per step: out of reach
    _, info = env.reset(seed=1)
    start = info["target"]
    obs, reward, terminated, truncated, info = env.step(np.array([0.0, 1.0, 0.0]))
    assert info["target_status"] == "refused"
    assert not terminated and not truncated
    np.testing.assert_allclose(info["target"], start, atol=1e-12)
    assert env.transfer is not None and len(env.transfer.events) == 1


def test_a_random_episode_ends_cleanly() -> None:
    env = gymnasium.make(ENV_ID, max_episode_steps=80, calibration_error=0.005, sensor_noise=0.5)
    env.action_space.seed(0)
    obs, info = env.reset(seed=0)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        assert obs in env.observation_space
        assert math.isfinite(float(reward)) and float(reward) <= 0.0
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 80
    assert info["phase"] == "transfer"
    env.close()


def test_same_seed_same_episode() -> None:
    env = TeleopTransferEnv(max_episode_steps=10, sensor_noise=0.5)
    actions = np.random.default_rng(3).uniform(-1, 1, (10, 3))

    def episode(seed: int) -> list[float]:
        env.reset(seed=seed)
        return [env.step(a)[1] for a in actions]

    assert episode(5) == episode(5)
    assert episode(5) != episode(6)


def test_bad_arguments() -> None:
    with pytest.raises(TypeError, match="reset"):
        TeleopTransferEnv(seed=3)
    with pytest.raises(ValueError):
        TeleopTransferEnv(max_episode_steps=0)
    with pytest.raises(ValueError):
        TeleopTransferEnv(max_increment=-0.001)
    with pytest.raises(ValueError):
        TeleopTransferEnv(render_mode="human")
    with pytest.raises(melarm.InvalidParameterError):
        TeleopTransferEnv(box_mass=-1.0)
    env = TeleopTransferEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, math.nan, 0.0]))
