"""SlopeTraversal-v2: v1's slope at 2.5 Hz with the progress floored at the goal radius, so that
the undiscounted return of every arrival is one constant less its energy; and the ladder (random
fails, the slip controller arrives on less energy per metre than full throttle).

The ladder's figures on the protocol's 100 seeds are in docs/benchmark.md; the properties here
hold exactly (identities of the reward) or with margins far wider than a last-bit change."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the environments)
from agents.heuristics import make_policy
from agents.rollout import RandomPolicy, run_episode

V1 = "wtim_gym/SlopeTraversal-v1"
V2 = "wtim_gym/SlopeTraversal-v2"
WEIGHTS = {"w_progress": 3.0, "w_energy": 1.0, "w_success": 10.0, "w_fail": 10.0}
SEEDS = range(3000, 3006)


@pytest.fixture(scope="module")
def env():
    e = gym.make(V2)
    yield e
    e.close()


def _episode(env, policy, seed):
    """One episode through :func:`agents.rollout.run_episode`: the start's distance to the goal
    [m] (the final distance plus the distance made good), each step's reward terms, and the
    episode's metrics."""
    steps = []
    res = run_episode(env, policy, seed, record=False, on_step=lambda info: steps.append(
        {k: v for k, v in info.items() if k.startswith("reward_")}))
    u = env.unwrapped
    x, y, _ = u.sim.base_position()
    d0 = res["distance_made_good"] + math.hypot(u.goal[0] - x, u.goal[1] - y)
    return d0, steps, res


def test_v2_is_v1_at_two_and_a_half_hertz_with_the_progress_floored():
    """Same spaces, physics and time limit in seconds as v1 made at 2.5 Hz with the same
    weights; the rewards differ only on the step that arrives, where v2 does not pay the
    overshoot into the goal's radius."""
    v2 = gym.make(V2)
    v1 = gym.make(V1, control_rate=2.5, reward=WEIGHTS)
    assert v2.unwrapped.config["control_rate"] == 2.5
    assert v2.unwrapped.config["reward"] == WEIGHTS
    assert v2.spec.max_episode_steps / 2.5 == gym.spec(V1).max_episode_steps / 20.0 == 30.0
    assert v2.observation_space == v1.observation_space
    assert v2.action_space == v1.action_space
    _, s2, r2 = _episode(v2, make_policy("naive", v2), 7)
    _, s1, r1 = _episode(v1, make_policy("naive", v1), 7)
    assert len(s1) == len(s2) and r2["success"] and r1["success"]  # a success terminates
    for a, b in zip(s2[:-1], s1[:-1], strict=True):
        assert a == b
    assert s2[-1]["reward_energy"] == s1[-1]["reward_energy"]
    assert s2[-1]["reward_success"] == s1[-1]["reward_success"] == 10.0
    # full throttle overshoots: v1 pays it, v2 does not
    assert s2[-1]["reward_progress"] < s1[-1]["reward_progress"] - 0.01
    v1.close()
    v2.close()


@pytest.mark.parametrize("name, kw", [("naive", {}), ("slip", {}), ("constant", {"value": 0.5})])
def test_an_arrival_returns_a_constant_less_its_energy(env, name, kw):
    """Each success earns w_progress × (start distance − goal radius) of progress, whatever its
    speed, so its return is that + w_success − E / (m g)."""
    d0, steps, res = _episode(env, make_policy(name, env, **kw), 3000)
    u = env.unwrapped
    assert res["success"]
    progress = sum(s["reward_progress"] for s in steps)
    assert progress == pytest.approx(3.0 * (d0 - u.config["goal_radius"]), rel=1e-9)
    weight = u.rover_cfg.mass * u.sim.gravity
    assert res["return"] == pytest.approx(progress + 10.0 - res["energy"] / weight, rel=1e-9)


def test_the_ladder_random_fails_and_slip_control_saves_energy(env):
    """On the protocol's seeds: random 0 %, full throttle and the slip controller 100 %, the slip
    controller on 7 % less energy per metre (docs/benchmark.md); here a 3 % margin."""
    for s in SEEDS[:3]:
        res = run_episode(env, RandomPolicy(env.action_space, s), s, record=False)
        assert not res["success"] and res["distance_made_good"] < 2.0
    naive, slip = make_policy("naive", env), make_policy("slip", env)
    e_naive = e_slip = 0.0
    for s in SEEDS:
        a, b = run_episode(env, naive, s, record=False), run_episode(env, slip, s, record=False)
        assert a["success"] and b["success"], s
        e_naive += a["energy_per_metre"]
        e_slip += b["energy_per_metre"]
    assert e_slip < 0.97 * e_naive
    assert np.isfinite(e_slip)
