"""A Gymnasium environment of the MELARM box transfer: teleoperate the
master while the slave corrects by force, and keep the box unsqueezed.

Needs the ``gym`` extra (``pip install "melarm[gym]"``, Gymnasium >= 1.0);
``import melarm`` never imports Gymnasium, ``import melarm.gym`` does, and
registers the environment as ``"melarm/TeleopTransfer-v0"``::

    import gymnasium as gym
    import melarm.gym

    env = gym.make("melarm/TeleopTransfer-v0", calibration_error=0.005, sensor_noise=0.5)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

:class:`TeleopTransferEnv` in short:

- **Episode**: ``reset(seed=s)`` makes a :class:`melarm.Transfer` with
  ``seed=s`` (and the constructor's keyword arguments), switches its master
  to streamed targets and steps it through the approach and the tactile
  search until the grips close (phase ``"transfer"``, both ``"gripped"``
  readings 1); the box rests on the table at its start, held by both
  hands. With ``seed=None`` the transfer's
  seed is drawn from the environment's generator.
- **Action**: ``Box(-1, 1, (3,), float64)``, the change of the master's box
  target (robot frame: x right, y forward, z up), each component scaled by
  ``max_increment`` metres. The default is the master's step per tick
  (``speed / rates.master`` of the transfer's config: 2 mm at the default
  0.04 m/s and 20 Hz), so a target moved along one axis is followed
  exactly. The environment keeps the target: new target = previous target
  + increment. A target the arms cannot reach along a straight move is
  refused (``info["target_status"] == "refused"``) and changes nothing: the
  master goes on to the last accepted target, which stays the environment's
  target.
- **Step**: one master tick, ``rates.sensing / rates.master`` sensing ticks
  of the transfer (6 at the default 120 Hz and 20 Hz, 0.05 s).
- **Observation**: the sensors only, a ``Dict`` of float64 ``Box`` spaces:
  ``"t"`` () s; ``"q_right"``, ``"q_left"`` (7,) joint encoders, rad,
  bounded by the simulated arm's joint limits (``melarm.Arm(side).limits``,
  Table 1's) widened by the safety monitor's margin
  (``config["safety"]["joint_limit_margin"]``, 0.02 rad): an encoder reads
  the joint plus its offset, so a joint held at its limit can read a little
  past it, and a reading past the margin stops the run. With the default
  sensor latency the observation is the snapshot the controllers see, one
  tick older than the one the monitor stopped on, so every observation
  lies inside; with ``sensor_latency=0`` the last observation of an episode
  that ended on ``"joint_limit"`` is the reading that passed the margin;
  ``"tau_right"``, ``"tau_left"`` (7,) joint torque sensors, N m (with the
  configured noise, bias and gain error); ``"tactile"`` (2,) pad forces,
  N; ``"gripped"`` (2,) 1.0 where a vise is closed; ``"slip"`` (2,) m and
  ``"slip_angle"`` (2,) rad, the pads' slip sensors; ``"saturated"`` (2, 7)
  1.0 where an actuator is at its torque limit. The slave's own correction
  is not in it (it
  runs inside the transfer with its law, ``slave=``).
- **Reward**: minus the magnitude of the internal force squeezing or
  stretching the box, N (ground truth, :attr:`melarm.Transfer.internal_force`,
  used for the reward only and reported in ``info``).
- **Termination**: the transfer ended, which with streamed targets means it
  stopped safely on a failure (force or joint limit, slip, torque
  saturation, collision, tilt, timeout;
  ``info["failure"]`` says which). **Truncation**: after
  ``max_episode_steps`` steps (200 by default, 10 s). Through
  ``gymnasium.make`` the ``TimeLimit`` wrapper truncates instead (the
  registration's ``max_episode_steps=200``; ``make(...,
  max_episode_steps=N)`` changes it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - exercised without the extra
    raise ImportError(
        'melarm.gym needs Gymnasium >= 1.0: pip install "melarm[gym]"'
    ) from e

import melarm

__all__ = ["ENV_ID", "OBSERVATION_KEYS", "TeleopTransferEnv"]

#: The registered id.
ENV_ID = "melarm/TeleopTransfer-v0"

#: The observation's keys: exactly those of :attr:`melarm.Transfer.observation`.
OBSERVATION_KEYS = (
    "t", "q_right", "q_left", "tau_right", "tau_left", "tactile", "gripped", "slip", "slip_angle",
    "saturated",
)


def _box(low: float, high: float, shape: tuple[int, ...]) -> spaces.Box:
    return spaces.Box(low, high, shape, dtype=np.float64)


class TeleopTransferEnv(gymnasium.Env):  # type: ignore[type-arg]
    """Teleoperated MELARM box transfer (see the module docstring).

    Args:
        max_episode_steps: steps before the episode is truncated (``None``:
            never; ``gymnasium.make`` passes ``None`` and lets its
            ``TimeLimit`` wrapper truncate).
        max_increment: metres of target motion per unit of action and step;
            ``None``: the master's step per tick, ``speed / rates.master``.
        render_mode: must be ``None`` (nothing to render; use
            ``melarm.viz.save_html(env.unwrapped.transfer.result(), ...)``
            for a 3D replay).
        **transfer_kwargs: keyword arguments of :class:`melarm.Transfer`
            (``goal``, ``slave`` and the run options that
            ``melarm.run_options()`` lists) except ``seed``, which comes
            from ``reset``. They are checked here, by planning one transfer.

    Attributes:
        transfer: the episode's :class:`melarm.Transfer` (``None`` before the
            first ``reset``).
        ticks_per_step: sensing ticks (``Transfer.step`` calls) per step.
        max_increment: as the argument, resolved.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        max_episode_steps: int | None = 200,
        max_increment: float | None = None,
        render_mode: str | None = None,
        **transfer_kwargs: Any,
    ) -> None:
        if "seed" in transfer_kwargs:
            raise TypeError("pass the seed to reset(seed=...), not to the environment")
        if render_mode is not None:
            raise ValueError(f"TeleopTransferEnv renders nothing; got render_mode={render_mode!r}")
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool) or int(max_episode_steps) != max_episode_steps
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps must be a positive int or None, got {max_episode_steps!r}")
        self.render_mode = None
        self._kwargs = dict(transfer_kwargs)
        config = melarm.Transfer(**self._kwargs).config
        rates = config["rates"]
        ratio = rates["sensing"] / rates["master"]
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"the sensing rate {rates['sensing']} Hz is not a multiple of the master rate "
                f"{rates['master']} Hz"
            )
        self.ticks_per_step = int(round(ratio))
        if max_increment is None:
            max_increment = config["speed"] / rates["master"]
        if not (math.isfinite(max_increment) and max_increment > 0):
            raise ValueError(f"max_increment must be finite and positive, got {max_increment!r}")
        self.max_increment = float(max_increment)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        inf = math.inf
        q_low, q_high = {}, {}
        margin = float(config["safety"]["joint_limit_margin"])
        for side in ("right", "left"):
            # The simulator's arms are melarm.Arm's Table 1 models.
            limits = melarm.Arm(side).limits
            assert limits is not None
            q_low[side], q_high[side] = limits[:, 0] - margin, limits[:, 1] + margin
        self.action_space = _box(-1.0, 1.0, (3,))
        self.observation_space = spaces.Dict(
            {
                "t": _box(0.0, inf, ()),
                "q_right": spaces.Box(q_low["right"], q_high["right"], dtype=np.float64),
                "q_left": spaces.Box(q_low["left"], q_high["left"], dtype=np.float64),
                "tau_right": _box(-inf, inf, (7,)),
                "tau_left": _box(-inf, inf, (7,)),
                "tactile": _box(0.0, inf, (2,)),
                "gripped": _box(0.0, 1.0, (2,)),
                "slip": _box(0.0, inf, (2,)),
                "slip_angle": _box(0.0, math.pi, (2,)),
                "saturated": _box(0.0, 1.0, (2, 7)),
            }
        )
        self.transfer: melarm.Transfer | None = None
        self._target = np.zeros(3)
        self._steps = 0

    def _observation(self) -> dict[str, np.ndarray]:
        assert self.transfer is not None
        obs = self.transfer.observation
        obs["t"] = np.array(obs["t"], dtype=np.float64)
        return obs

    def _info(self, status: str | None) -> dict[str, Any]:
        t = self.transfer
        assert t is not None
        info: dict[str, Any] = {
            "phase": t.phase,
            "time": t.time,
            "target": self._target.copy(),
            "target_status": status,
            "internal_force": t.internal_force,
        }
        if t.done:
            info["failure"] = t.result().summary["failure"]
        return info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Starts an episode: a new transfer (``seed``: its seed), stepped
        until the grips close. ``options`` is not used."""
        super().reset(seed=seed)
        transfer_seed = seed if seed is not None else int(self.np_random.integers(0, 2**63))
        t = melarm.Transfer(seed=transfer_seed, **self._kwargs)
        # Streamed targets from the start: the master holds its commanded
        # pose when the grip closes instead of starting along the path.
        t.use_stream()
        # Until the grips have closed and the sensors have read them closed
        # (the tick that closes them reads the vises open).
        while (t.phase in ("approach", "search") or not all(t.observation["gripped"])) and t.step():
            pass
        if t.phase != "transfer":
            reason = t.result().summary["failure_reason"]
            raise RuntimeError(f"the transfer did not reach its grip: {reason}")
        self.transfer = t
        self._target = np.array(t.master_command[0], dtype=np.float64)
        self._steps = 0
        return self._observation(), self._info(None)

    def step(
        self, action: Any
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Moves the target by ``action * max_increment`` and runs one
        master tick."""
        t = self.transfer
        if t is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (3,):
            raise ValueError(f"action must have shape (3,), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a}")
        target = self._target + self.max_increment * np.clip(a, -1.0, 1.0)
        status = t.set_master_target(target)
        # A refused target changes nothing: the master keeps to the last
        # accepted one, and so does the environment's target.
        if status != "refused":
            self._target = target
        running = t.step(self.ticks_per_step)
        self._steps += 1
        terminated = not running
        truncated = (
            not terminated
            and self.max_episode_steps is not None
            and self._steps >= self.max_episode_steps
        )
        reward = -float(np.linalg.norm(t.internal_force))
        return self._observation(), reward, terminated, truncated, self._info(status)


if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="melarm.gym:TeleopTransferEnv",
        max_episode_steps=200,
        kwargs={"max_episode_steps": None},
    )
