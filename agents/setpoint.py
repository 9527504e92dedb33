"""PPO over the slip controller's set-points: the agent chooses, every control step, the slip
target and the cruise speed of :class:`agents.heuristics.SlipControlPolicy`, which turns them into
wheel commands.

Action (2,) in [-1, 1], mapped linearly to

* ``slip_target`` in ``slip_range`` (default 0.05 … 0.5) and
* ``cruise`` (fraction of the rover's nominal speed) in ``cruise_range`` (default 0.2 … 1.0).

Observation: the environment's observation followed by the controller's state (3,): its slip
estimate [-], its integrator / nominal speed [-] and 1 while it backs off (else 0).

Every action is a slip-regulated command, so exploration never spins the wheels at full
throttle, and the fixed heuristic (slip target 0.3, cruise 1.0) is one constant action: the
agent can learn *when* to ask for less slip or speed — a hierarchical policy over a
hand-designed low-level controller, as in the "action parameterised as a slip target" of the
earlier baseline notes. Training uses :class:`SetpointActionWrapper` (rl_zoo3 ``env_wrapper``);
evaluation on the plain environment uses :class:`SetpointPolicy`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["SetpointActionWrapper", "SetpointPolicy", "setpoints"]


def _range(name: str, r: Sequence[float], lo: float, hi: float) -> tuple[float, float]:
    a, b = (float(v) for v in r)
    if not (np.isfinite(a) and np.isfinite(b) and lo <= a < b <= hi):
        raise ValueError(f"{name} = {tuple(r)!r}: must be (low, high) with {lo} <= low < high "
                         f"<= {hi}")
    return a, b


def setpoints(action: np.ndarray, slip_range: tuple[float, float],
              cruise_range: tuple[float, float]) -> tuple[float, float]:
    """(slip target, cruise) for an action in [-1, 1]^2 (clipped)."""
    a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
    if a.shape != (2,):
        raise ValueError(f"action must have shape (2,), got {a.shape}")
    u = 0.5 * (a + 1.0)
    return (slip_range[0] + u[0] * (slip_range[1] - slip_range[0]),
            cruise_range[0] + u[1] * (cruise_range[1] - cruise_range[0]))


class _Setpoints:
    """The controller and its set-point mapping, shared by the wrapper and the policy."""

    def __init__(self, env: gym.Env, slip_range: Sequence[float],
                 cruise_range: Sequence[float], base_kwargs: Mapping[str, Any] | None) -> None:
        from agents.heuristics import SlipControlPolicy

        self.slip_range = _range("slip_range", slip_range, 0.0, 0.95)
        self.cruise_range = _range("cruise_range", cruise_range, 0.0, 1.5)
        self.ctrl = SlipControlPolicy(env, **dict(base_kwargs or {}))

    def state(self) -> np.ndarray:
        c = self.ctrl
        return np.array([c.slip_estimate, c.integral / c.nominal_speed,
                         1.0 if c.backoff_left > 0.0 else 0.0])

    def command(self, action: np.ndarray, obs: np.ndarray, info: Any) -> np.ndarray:
        self.ctrl.slip_target, self.ctrl.cruise = setpoints(action, self.slip_range,
                                                            self.cruise_range)
        return np.asarray(self.ctrl.act(obs, info), dtype=np.float32)


class SetpointActionWrapper(gym.Wrapper):
    """Wrap an environment so that its action is the slip controller's set-points.

    Args:
        env: a wtim_gym environment (possibly wrapped).
        slip_range: (low, high) of the slip target, within [0, 0.95].
        cruise_range: (low, high) of the cruise speed as a fraction of the rover's nominal
            speed, within [0, 1.5].
        base_kwargs: other keyword arguments of :class:`agents.heuristics.SlipControlPolicy`.

    ``info["slip_target"]``, ``info["cruise"]`` and ``info["env_action"]`` record each step.
    """

    def __init__(self, env: gym.Env, slip_range: Sequence[float] = (0.05, 0.5),
                 cruise_range: Sequence[float] = (0.2, 1.0),
                 base_kwargs: Mapping[str, Any] | None = None) -> None:
        super().__init__(env)
        self.sp = _Setpoints(env, slip_range, cruise_range, base_kwargs)
        obs_sp = env.observation_space
        if not isinstance(obs_sp, spaces.Box):
            raise TypeError("SetpointActionWrapper needs a Box observation space")
        self.observation_space = spaces.Box(
            np.r_[np.broadcast_to(obs_sp.low, obs_sp.shape), -np.inf * np.ones(3)],
            np.r_[np.broadcast_to(obs_sp.high, obs_sp.shape), np.inf * np.ones(3)],
            dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._obs: np.ndarray | None = None
        self._info: Any = None

    def _augment(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(obs, dtype=np.float64), self.sp.state()])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.sp.ctrl.reset()
        self._obs, self._info = obs, info
        return self._augment(obs), info

    def step(self, action):
        a = self.sp.command(action, self._obs, self._info)
        obs, reward, terminated, truncated, info = self.env.step(a)
        info = dict(info)
        info["slip_target"], info["cruise"] = self.sp.ctrl.slip_target, self.sp.ctrl.cruise
        info["env_action"] = a
        self._obs, self._info = obs, info
        return self._augment(obs), reward, terminated, truncated, info


class SetpointPolicy:
    """A trained set-point model as ``act(obs, info)`` on the plain environment: the model acts
    on ``obs`` + the controller's state, the controller turns its set-points into commands."""

    def __init__(self, model_policy: Any, env: gym.Env,
                 slip_range: Sequence[float] = (0.05, 0.5),
                 cruise_range: Sequence[float] = (0.2, 1.0),
                 base_kwargs: Mapping[str, Any] | None = None) -> None:
        self.model_policy = model_policy
        self.sp = _Setpoints(env, slip_range, cruise_range, base_kwargs)

    def reset(self, seed: int | None = None) -> None:
        self.sp.ctrl.reset()
        if hasattr(self.model_policy, "reset"):
            self.model_policy.reset(seed=seed)

    def act(self, obs, info=None) -> np.ndarray:
        o = np.concatenate([np.asarray(obs, dtype=np.float64), self.sp.state()])
        return self.sp.command(self.model_policy.act(o, info), obs, info)

    __call__ = act
