"""The training wrappers of agents/ (residual and set-point actions) and the policies that run
their models on the plain env: the neutral action reproduces the heuristic exactly, the spaces
are right, and the spec parser accepts only what agents.train applies."""

from __future__ import annotations

import numpy as np
import pytest

from agents.evaluate import make_env
from agents.heuristics import make_policy
from agents.residual import ResidualActionWrapper, ResidualPolicy, compose
from agents.setpoint import SetpointActionWrapper, SetpointPolicy, setpoints
from agents.wrappers import apply_wrapper, wrap_policy, wrapper_spec

ENV = "wtim_gym/SlopeTraversal-v0"
SHORT = {"max_episode_steps": 40}


def _heuristic_episode(seed: int) -> list[np.ndarray]:
    env = make_env(ENV, SHORT)
    pol = make_policy("slip", env)
    obs, info = env.reset(seed=seed)
    pol.reset()
    out = [obs]
    while True:
        obs, _, term, trunc, info = env.step(pol(obs, info))
        out.append(obs)
        if term or trunc:
            env.close()
            return out


def _wrapped_episode(env, action, seed: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    n = env.unwrapped.observation_space.shape[0]
    out = [obs[:n]]
    while True:
        obs, _, term, trunc, _ = env.step(action)
        out.append(obs[:n])
        if term or trunc:
            return out


def test_compose_adds_and_clips():
    a = compose(np.array([0.5, -0.9, 0.0]), np.array([1.0, -1.0, 0.2]), 0.5)
    np.testing.assert_allclose(a, [1.0, -1.0, 0.1], rtol=0, atol=1e-7)
    assert a.dtype == np.float32


def test_zero_residual_is_the_heuristic():
    ref = _heuristic_episode(3)
    env = ResidualActionWrapper(make_env(ENV, SHORT), base="slip", scale=0.5)
    m = env.action_space.shape[0]
    assert env.observation_space.shape == (env.unwrapped.observation_space.shape[0] + m,)
    got = _wrapped_episode(env, np.zeros(m, dtype=np.float32), 3)
    env.close()
    assert len(got) == len(ref)
    np.testing.assert_array_equal(np.array(got), np.array(ref))


def test_residual_moves_the_command():
    env = ResidualActionWrapper(make_env(ENV, SHORT), base="slip", scale=0.5)
    env.reset(seed=0)
    m = env.action_space.shape[0]
    _, _, _, _, info = env.step(-np.ones(m, dtype=np.float32))
    np.testing.assert_allclose(info["env_action"],
                               np.clip(info["base_action"] - 0.5, -1.0, 1.0), atol=1e-6)
    env.close()


def test_setpoint_mapping_and_the_default_controller():
    assert setpoints(np.array([-1.0, 1.0]), (0.05, 0.5), (0.2, 1.0)) == pytest.approx((0.05, 1.0))
    # the heuristic's own set-points (slip target 0.3, cruise 1.0) as a constant action
    a0 = 2.0 * (0.3 - 0.05) / 0.45 - 1.0
    ref = _heuristic_episode(5)
    env = SetpointActionWrapper(make_env(ENV, SHORT))
    assert env.action_space.shape == (2,)
    got = _wrapped_episode(env, np.array([a0, 1.0]), 5)  # float64: the exact set-points
    env.close()
    np.testing.assert_allclose(np.array(got), np.array(ref), rtol=0, atol=1e-9)


def test_low_setpoints_drive_slower():
    env = SetpointActionWrapper(make_env(ENV, {"max_episode_steps": 160}))
    slow = _wrapped_episode(env, np.array([-1.0, -1.0], dtype=np.float32), 1)
    fast = _wrapped_episode(env, np.array([0.0, 1.0], dtype=np.float32), 1)
    env.close()
    idx = env.unwrapped.obs_index()["lin_vel"]
    v_slow = np.mean([o[idx][0] for o in slow[-40:]])  # the last 2 s of 8 s
    v_fast = np.mean([o[idx][0] for o in fast[-40:]])
    assert v_slow < 0.6 * v_fast and v_slow > 0.0


@pytest.mark.parametrize("name, policy_cls", [("ResidualActionWrapper", ResidualPolicy),
                                              ("SetpointActionWrapper", SetpointPolicy)])
def test_policy_on_plain_env_matches_the_wrapper(name, policy_cls):
    """A model's policy run through wrap_policy on the plain env takes the same actions as the
    same model inside the training wrapper."""
    spec = (name, {})
    wrapped = apply_wrapper(make_env(ENV, SHORT), spec)
    rng = np.random.default_rng(0)
    m = wrapped.action_space.shape[0]
    W = rng.normal(0.0, 0.05, (m, wrapped.observation_space.shape[0]))

    class Linear:
        def act(self, o, info=None):
            return np.tanh(W @ np.asarray(o))

    plain = make_env(ENV, SHORT)
    pol = wrap_policy(Linear(), plain, spec)
    assert isinstance(pol, policy_cls)
    o_w, _ = wrapped.reset(seed=2)
    o_p, info = plain.reset(seed=2)
    pol.reset()
    for _ in range(15):
        a_p = pol.act(o_p, info)
        o_p, _, _, _, info = plain.step(a_p)
        o_w, _, _, _, info_w = wrapped.step(Linear().act(o_w))
        np.testing.assert_allclose(info_w["env_action"], a_p, rtol=0, atol=1e-6)
    wrapped.close()
    plain.close()


def test_wrapper_spec_parsing():
    assert wrapper_spec("agents.residual.ResidualActionWrapper") == ("ResidualActionWrapper", {})
    assert wrapper_spec([{"agents.setpoint.SetpointActionWrapper": {"cruise_range": [0.1, 1]}}]) \
        == ("SetpointActionWrapper", {"cruise_range": [0.1, 1]})
    with pytest.raises(ValueError, match="supports only"):
        wrapper_spec("gymnasium.wrappers.TimeLimit")
    with pytest.raises(ValueError, match="one wrapper"):
        wrapper_spec(["agents.residual.ResidualActionWrapper",
                      "agents.setpoint.SetpointActionWrapper"])


def test_bad_wrapper_arguments_name_the_parameter():
    env = make_env(ENV, SHORT)
    with pytest.raises(ValueError, match="scale"):
        ResidualActionWrapper(env, scale=0.0)
    with pytest.raises(ValueError, match="slip_range"):
        SetpointActionWrapper(env, slip_range=(0.5, 0.1))
    with pytest.raises(ValueError, match="cruise_range"):
        SetpointActionWrapper(env, cruise_range=(0.1, 9.0))
    env.close()
