"""The v1 tasks (issue 17): the twist drive interface, the command slew-rate limit, the traps
drawn per episode, and the ladder that keeps the benchmark honest (full throttle fails, the slip
controller escapes, no constant command escapes every trap).

The ladder's rates on the 100 protocol seeds are in docs/benchmark.md; here ten seeds are
counted with margins that a change of the last bit of the trajectories does not cross.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the environments)
from agents.heuristics import make_policy
from agents.rollout import run_episode

V1 = "wtim_gym/SinkageEscape-v1"
LADDER_SEEDS = range(3000, 3010)


@pytest.fixture(scope="module")
def env():
    e = gym.make(V1)
    yield e
    e.close()


def test_v1_spaces_and_the_drive_command_observation(env):
    u = env.unwrapped
    assert env.action_space.shape == (2,)
    assert u.n_command == 2 and u.n_drive == 4
    idx = u.obs_index()
    assert idx["prev_action"].stop - idx["prev_action"].start == 2
    assert idx["drive_command"].stop - idx["drive_command"].start == 2
    assert env.spec.max_episode_steps == 170
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape
    np.testing.assert_array_equal(obs[idx["drive_command"]], 0.0)


def test_the_slew_rate_limit_bounds_every_command_change(env):
    """2 per second at 20 Hz: at most 0.1 per step, from rest to full command in 10 steps, and
    the observation shows the limited command, not the action."""
    u = env.unwrapped
    idx = u.obs_index()["drive_command"]
    obs, _ = env.reset(seed=1)
    cmds = [obs[idx].copy()]
    for _ in range(12):
        obs, *_ = env.step(np.array([1.0, 0.0], dtype=np.float32))
        cmds.append(obs[idx].copy())
    cmds = np.array(cmds)
    np.testing.assert_allclose(cmds[:11, 0], np.linspace(0.0, 1.0, 11), atol=1e-12)
    np.testing.assert_allclose(cmds[11:, 0], 1.0)
    obs, *_ = env.step(np.array([-1.0, 1.0], dtype=np.float32))  # a reversal is limited too
    np.testing.assert_allclose(obs[idx], [0.9, 0.1], atol=1e-12)


def test_twist_turn_command_drives_the_sides_apart():
    e = gym.make(V1, command_rate_limit=None)
    u = e.unwrapped
    e.reset(seed=2)
    speeds = []
    for _ in range(10):
        _, _, term, trunc, info = e.step(np.array([0.2, 0.3], dtype=np.float32))
        speeds.append(info["motor_speed"])
    left = np.array([w.side == "left" for w in u.rover_cfg.driven_wheels])
    s = np.mean(speeds[-3:], axis=0)
    # u -/+ t/2: left 0.05, right 0.35 of the nominal wheel speed (motor side, same gear)
    assert s[~left].min() > 3.0 * s[left].max() > 0.0
    np.testing.assert_allclose(u.command_from_wheels(np.array([0.05, 0.35, 0.05, 0.35])),
                               [0.2, 0.3])
    e.close()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"command_rate_limit": 0.0}, "command_rate_limit"),
    ({"command_rate_limit": -1.0}, "command_rate_limit"),
    ({"command_rate_limit": True}, "command_rate_limit"),
    ({"command_rate_limit": "fast"}, "command_rate_limit"),
    ({"drive_interface": "tank"}, "drive_interface"),
    ({"rover": "mer"}, "drive_interface = 'twist' is invalid for rover 'mer'"),
    ({"trap_ranges": {"depth": [0, 1]}}, r"trap_ranges.depth.*valid: trap_length"),
    ({"trap_ranges": {"trap_length": [3.0, 20.0]}}, "trap_ranges.trap_length"),
    ({"trap_ranges": {"trap_length": [5.0, 3.0]}}, "trap_ranges.trap_length"),
    ({"trap_ranges": {"trap_n1": [1.0, 2.5]}}, r"trap_ranges.trap_n1.*n \+ n1 <= 3"),
    ({"trap_ranges": {"start_sinkage": [0.0, 1.5]}}, "trap_ranges.start_sinkage"),
    ({"trap_ranges": [1, 2]}, "trap_ranges"),
])
def test_bad_v1_keys_name_the_key(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(V1, **kwargs)


def test_traps_are_drawn_from_the_seed_within_their_ranges(env):
    fresh = gym.make(V1)
    with pytest.raises(gym.error.ResetNeeded):
        fresh.unwrapped.trap_parameters()
    fresh.close()
    u = env.unwrapped
    ranges = u.config["trap_ranges"]
    draws = {}
    for seed in (5, 6, 7, 5):
        env.reset(seed=seed)
        p = u.trap_parameters()
        for k, (lo, hi) in ranges.items():
            assert lo <= p[k] <= hi
        if seed in draws:
            assert p == draws[seed]
        draws[seed] = p
    assert len({d["trap_length"] for d in draws.values()}) == 3
    # the goal sits exit_margin beyond this episode's trap
    np.testing.assert_allclose(u.goal[0], 0.5 * u.trap_parameters()["trap_length"]
                               + u.config["exit_margin"])


def test_v0_keeps_its_single_trap_and_per_wheel_commands():
    e = gym.make("wtim_gym/SinkageEscape-v0")
    u = e.unwrapped
    assert e.action_space.shape == (4,) and "drive_command" not in u.obs_index()
    e.reset(seed=0)
    assert u.trap_parameters() == {"trap_length": 5.0, "trap_n1": 1.2, "start_sinkage": 0.05,
                                   "dig_rate": 4e-3}
    e.close()


def _successes(env, name, **kw):
    pol = make_policy(name, env, **kw)
    return sum(run_episode(env, pol, s)["success"] for s in LADDER_SEEDS)


def test_the_ladder_closed_loop_escapes_and_no_constant_command_escapes_them_all(env):
    """On the protocol's 100 seeds: slip controller 97 %, the best constant command 43 %, full
    throttle 6 % (docs/benchmark.md)."""
    assert _successes(env, "slip") >= 8
    assert _successes(env, "naive") <= 3
    for value in (0.3, 0.55, 0.8):
        assert _successes(env, "constant", value=value) <= 8, value


# ---------------------------------------------------------------------------- the other v1 tasks
@pytest.mark.parametrize("env_id", ["wtim_gym/SlopeTraversal-v1", "wtim_gym/TractionControl-v1"])
def test_the_other_v1_tasks_take_twist_commands_with_the_slew_limit(env_id):
    e = gym.make(env_id)
    u = e.unwrapped
    assert e.action_space.shape == (2,)
    assert u.config["drive_interface"] == "twist" and u.config["command_rate_limit"] == 2.0
    assert u.config["control"] == "speed"
    e.close()


def test_traction_control_v1_targets_change_from_strip_to_strip():
    e = gym.make("wtim_gym/TractionControl-v1", command_rate_limit=None)
    u = e.unwrapped
    idx = u.obs_index()["target_speed"]
    obs, _ = e.reset(seed=3)
    lo, hi = u.config["target_speed_range"]
    seen = [float(obs[idx][0])]
    for _ in range(400):  # full command: about 8 m, past the first two strips (4 m each)
        obs, reward, term, trunc, info = e.step(np.array([1.0, 0.0], dtype=np.float32))
        seen.append(float(obs[idx][0]))
        # the speed term compares the body's forward speed with the strip's target
        assert info["reward_speed"] <= 0.0
        if term or trunc:
            break
    assert all(lo <= v <= hi for v in seen)
    assert len(set(seen)) >= 2
    e.close()
    v0 = gym.make("wtim_gym/TractionControl-v0")
    obs, _ = v0.reset(seed=3)
    assert obs[v0.unwrapped.obs_index()["target_speed"]][0] == 0.6
    v0.close()


def test_traction_control_v1_bad_target_range_names_the_key():
    with pytest.raises(ValueError, match="target_speed_range"):
        gym.make("wtim_gym/TractionControl-v1", target_speed_range=[0.9, 0.3])
    with pytest.raises(ValueError, match="target_speed_range"):
        gym.make("wtim_gym/TractionControl-v1", target_speed_range=[0.0, 0.5])


@pytest.mark.parametrize(("env_id", "penalty"), [("wtim_gym/TractionControl-v1", -10.0),
                                                 ("wtim_gym/TractionControl-v0", 0.0)])
def test_leaving_the_course_fails_in_traction_control_v1(env_id, penalty):
    """Turn a quarter and drive off the 4 m wide course: v1 counts it as a failure (the tip
    penalty), so that ending an episode early is no way around the tracking cost."""
    e = gym.make(env_id)
    u = e.unwrapped
    e.reset(seed=0)
    turn = np.array([-1.0 if w.side == "left" else 1.0 for w in u.rover_cfg.driven_wheels])
    for i in range(1200):
        wheels = turn if i < 30 else np.ones(u.n_drive)
        _, _, term, trunc, info = e.step(u.command_from_wheels(wheels).astype(np.float32))
        if term or trunc:
            break
    assert term and info["off_terrain"] and not info["is_success"]
    assert info["reward_tip"] == penalty
    e.close()
