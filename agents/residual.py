"""Residual policy learning: PPO learns a correction on top of a heuristic controller.

The agent's action ``a`` (in [-1, 1] per actuator, like the environment's) is added to the
heuristic's action ``a_h`` and clipped::

    a_env = clip(a_h + scale · a, -1, 1)

and the agent observes the environment's observation followed by ``a_h`` (so it knows what the
controller is about to do). A freshly initialised PPO policy outputs ≈ 0, so training starts from
the heuristic's behaviour instead of from random wheel commands — residual policy learning
(Silver, Allen, Tenenbaum, Kaelbling, "Residual Policy Learning", arXiv:1812.06298, 2018;
Johannink et al., "Residual Reinforcement Learning for Robot Control", ICRA 2019).

Training uses :class:`ResidualActionWrapper` (rl_zoo3's ``env_wrapper`` hyperparameter, see
``configs/ppo/*.yaml``); evaluation of a trained model on the plain environment uses
:class:`ResidualPolicy`, which composes the same two actions outside the environment, so every
policy (heuristic, PPO, residual PPO) is evaluated by the same loop on the same env.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["ResidualActionWrapper", "ResidualPolicy", "compose"]


def compose(base_action: np.ndarray, residual: np.ndarray, scale: float) -> np.ndarray:
    """The environment action ``clip(base + scale · residual, -1, 1)`` (float32)."""
    a = np.asarray(base_action, dtype=np.float64) + scale * np.asarray(residual, dtype=np.float64)
    return np.clip(a, -1.0, 1.0).astype(np.float32)


def _base_policy(env: gym.Env, base: str, base_kwargs: Mapping[str, Any] | None):
    from agents.heuristics import make_policy

    return make_policy(base, env, **dict(base_kwargs or {}))


def _check_scale(scale: float) -> float:
    scale = float(scale)
    if not (np.isfinite(scale) and 0.0 < scale <= 2.0):
        raise ValueError(f"scale = {scale!r}: must be in (0, 2] (action units per unit of "
                         "residual)")
    return scale


class ResidualActionWrapper(gym.Wrapper):
    """Wrap an environment so that its action is a residual on a heuristic controller.

    Args:
        env: a wtim_gym environment (possibly wrapped).
        base: the heuristic's name for :func:`agents.heuristics.make_policy` (``"slip"``,
            ``"naive"``, ``"pushroll"``).
        scale: action units per unit of residual, in (0, 2]; 0.5 lets the agent move a
            command by half its range either way.
        base_kwargs: keyword arguments of the heuristic.

    Observation: ``Box`` of the env's observation (n,) followed by the heuristic's action (m,)
    in [-1, 1]. Action: ``Box(-1, 1, (m,))``, the residual. ``info["base_action"]`` and
    ``info["env_action"]`` record both actions of the step.
    """

    def __init__(self, env: gym.Env, base: str = "slip", scale: float = 0.5,
                 base_kwargs: Mapping[str, Any] | None = None) -> None:
        super().__init__(env)
        self.scale = _check_scale(scale)
        self.base_name = base
        self.base = _base_policy(env, base, base_kwargs)
        obs_sp, act_sp = env.observation_space, env.action_space
        if not (isinstance(obs_sp, spaces.Box) and isinstance(act_sp, spaces.Box)):
            raise TypeError("ResidualActionWrapper needs Box observation and action spaces")
        m = act_sp.shape[0]
        self.observation_space = spaces.Box(
            np.r_[np.broadcast_to(obs_sp.low, obs_sp.shape), -np.ones(m)],
            np.r_[np.broadcast_to(obs_sp.high, obs_sp.shape), np.ones(m)], dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (m,), np.float32)
        self._base_action = np.zeros(m, dtype=np.float32)

    def _augment(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(obs, dtype=np.float64), self._base_action])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.base.reset()
        self._base_action = np.asarray(self.base.act(obs, info), dtype=np.float32)
        return self._augment(obs), info

    def step(self, action):
        a = compose(self._base_action, action, self.scale)
        base_a = self._base_action
        obs, reward, terminated, truncated, info = self.env.step(a)
        info = dict(info)
        info["base_action"] = base_a
        info["env_action"] = a
        self._base_action = np.asarray(self.base.act(obs, info), dtype=np.float32)
        return self._augment(obs), reward, terminated, truncated, info


class ResidualPolicy:
    """A trained residual model as ``act(obs, info)`` on the plain environment: the heuristic
    acts on ``obs``, the model on ``obs`` + that action, and :func:`compose` adds them.

    ``model_policy`` is a policy over the augmented observation (e.g.
    :class:`agents.evaluate.SB3Policy`, which applies the saved VecNormalize statistics).
    """

    def __init__(self, model_policy: Any, env: gym.Env, base: str = "slip", scale: float = 0.5,
                 base_kwargs: Mapping[str, Any] | None = None) -> None:
        self.model_policy = model_policy
        self.scale = _check_scale(scale)
        self.base = _base_policy(env, base, base_kwargs)

    def reset(self, seed: int | None = None) -> None:
        self.base.reset()
        if hasattr(self.model_policy, "reset"):
            self.model_policy.reset(seed=seed)

    def act(self, obs, info=None) -> np.ndarray:
        base_a = np.asarray(self.base.act(obs, info), dtype=np.float32)
        o = np.concatenate([np.asarray(obs, dtype=np.float64), base_a])
        return compose(base_a, self.model_policy.act(o, info), self.scale)

    __call__ = act
