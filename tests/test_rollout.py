"""``agents.rollout``: the one episode loop and metric set behind agents.evaluate,
agents.heuristics and agents.power_report. Short episodes (``max_episode_steps``)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the environments)
from agents import evaluate, heuristics, power_report
from agents.rollout import MIN_DISTANCE, RandomPolicy, run_episode, summarise

ENV_ID = "wtim_gym/SinkageEscape-v1"


@pytest.fixture(scope="module")
def env():
    e = gym.make(ENV_ID, max_episode_steps=12)
    yield e
    e.close()


def test_time_counts_from_the_first_step_not_the_settling(env):
    """SinkageEscape settles for 1 s inside reset(); an episode of 12 steps at 20 Hz lasts
    0.6 s of simulated time."""
    _, info = env.reset(seed=0)
    assert info["time"] == pytest.approx(1.0)
    ep = run_episode(env, heuristics.make_policy("slip", env), 0)
    assert ep["steps"] == 12 and not ep["success"]
    assert ep["time"] == pytest.approx(12 / 20.0)
    assert ep["time_to_goal"] is None
    assert ep["trace"]["time"][0] == pytest.approx(0.05) and len(ep["trace"]["time"]) == 12


def test_energy_per_metre_is_none_below_the_distance_floor(env):
    ep = run_episode(env, heuristics.make_policy("constant", env, value=0.0), 3, record=False)
    assert ep["distance_made_good"] < MIN_DISTANCE
    assert ep["energy_per_metre"] is None and ep["cost_of_transport"] is None
    assert "trace" not in ep
    moving = run_episode(env, heuristics.make_policy("naive", env), 3, record=False)
    assert moving["distance_made_good"] > MIN_DISTANCE
    assert moving["energy_per_metre"] == pytest.approx(
        moving["energy"] / moving["distance_made_good"])


def test_random_policy_is_reseeded_by_each_episode_seed(env):
    pol = RandomPolicy(env.action_space, seed=99)
    a, b = run_episode(env, pol, 5), run_episode(env, pol, 5)
    c = run_episode(env, pol, 6)
    assert a["return"] == b["return"] and a["trace"]["reward"] == b["trace"]["reward"]
    assert c["return"] != a["return"]
    # the heuristics' "random" and agents.evaluate's "random" are this class
    assert isinstance(heuristics.make_policy("random", env, seed=1), RandomPolicy)
    assert isinstance(evaluate.make_policy("random", env), RandomPolicy)


def test_every_tool_reports_the_same_episode(env):
    """agents.heuristics' command, agents.evaluate and agents.power_report run one loop: the
    same controller on the same seed gives the same metrics in each."""
    ours = run_episode(env, heuristics.make_policy("naive", env), 7, record=False)
    via_eval = evaluate.evaluate_policy(env, evaluate.make_policy("open_loop", env), [7],
                                        record=False)["episodes"][0]
    assert via_eval == ours
    via_heur = heuristics.evaluate(ENV_ID, "naive", episodes=1, seed=7,
                                   env_kwargs={"max_episode_steps": 12})
    assert via_heur["episodes"][0] == ours
    assert via_heur["summary"] == summarise([ours])
    rec = power_report.record_episode(env, heuristics.make_policy("naive", env), 7)
    assert rec["energy"] == ours["energy"] and rec["ret"] == ours["return"]
    assert rec["distance_made_good"] == ours["distance_made_good"]
    assert len(rec["time"]) == ours["steps"]


def test_open_loop_follows_the_drive_interface(env):
    """open_loop is the heuristics' naive controller: full forward on the twist drive of v1
    is (forward 1, turn 0), as on four wheel commands."""
    pol = evaluate.make_policy("open_loop", env)
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(pol.act(obs, info), [1.0, 0.0])
    wheels = gym.make(ENV_ID, drive_interface="wheels", max_episode_steps=2)
    try:
        obs, info = wheels.reset(seed=0)
        np.testing.assert_array_equal(evaluate.make_policy("open_loop", wheels).act(obs, info),
                                      np.ones(4))
    finally:
        wheels.close()
    foreign = gym.make("CartPole-v1")
    with pytest.raises(ValueError, match="heuristic:naive needs a wtim_gym environment, got "
                                         "CartPole-v1"):
        evaluate.make_policy("open_loop", foreign)


def test_summary_means_and_energy_per_metre_all():
    eps = [
        {"success": True, "return": 10.0, "time_to_goal": 4.0, "energy": 200.0,
         "distance_made_good": 2.0, "energy_per_metre": 100.0, "cost_of_transport": 0.5,
         "mean_slip": 0.2, "peak_slip": 0.4, "peak_sinkage": 0.02, "peak_current": 3.0,
         "failure": None},
        {"success": False, "return": -2.0, "time_to_goal": None, "energy": 100.0,
         "distance_made_good": -0.5, "energy_per_metre": None, "cost_of_transport": None,
         "mean_slip": 0.6, "peak_slip": 1.0, "peak_sinkage": 0.06, "peak_current": 5.0,
         "failure": "stuck"},
    ]
    s = summarise(eps)
    assert s["success_rate"] == 0.5 and s["return"] == 4.0
    assert s["time_to_goal"] == 4.0 and s["energy_per_metre"] == 100.0
    assert s["energy_per_metre_all"] == pytest.approx(300.0 / 2.0)  # Σ E / Σ positive d
    assert s["mean_slip"] == pytest.approx(0.4) and s["failures"] == {"stuck": 1}
    none = summarise(eps[1:])
    assert none["time_to_goal"] is None and none["energy_per_metre"] is None
    assert none["energy_per_metre_all"] is None  # no positive distance
    assert not any(isinstance(v, float) and not math.isfinite(v) for v in none.values())
