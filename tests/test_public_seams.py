"""The public seams between the env, the simulation and the agents (issue 18): action scales
as env properties, wheel positions and the heightfield's staleness as Simulation members, so
that no layer reads another's private state."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the environments)
from wtim_gym.sim.motor import MotorBank


@pytest.fixture(scope="module")
def env():
    e = gym.make("wtim_gym/SinkageEscape-v1", max_episode_steps=5)
    yield e.unwrapped
    e.close()


def test_action_scales_are_the_rover_and_motor_limits(env):
    cfg = env.rover_cfg
    assert env.wheel_speed_scale == cfg.nominal_wheel_speed > 0.0
    bank = MotorBank.from_rover_config(cfg)
    np.testing.assert_allclose(env.wheel_torque_scale,
                               bank.k_t * bank.I_max * bank.N * bank.eta)
    scale = env.wheel_torque_scale
    scale[:] = 0.0  # a copy: the env's own scale is unchanged
    assert np.all(env.wheel_torque_scale > 0.0)
    # the observation's wheel speeds are in units of the speed scale
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(np.array([1.0, 0.0], np.float32))
    speeds = env.sim.wheel_speeds()
    np.testing.assert_allclose(obs[env.obs_index()["wheel_speed"]],
                               speeds / env.wheel_speed_scale, rtol=1e-6, atol=1e-7)


def test_wheel_positions_are_the_wheel_centres(env):
    env.reset(seed=0)
    sim = env.sim
    pos = sim.wheel_positions()
    cfg = env.rover_cfg
    assert pos.shape == (len(cfg.wheels), 3)
    base = np.asarray(sim.base_position())
    # the wheels straddle the base: left wheels on +y, right on -y (body and world agree at
    # the start, yaw 0), and every centre about one radius above the soil it sits in
    for w, p in zip(cfg.wheels, pos, strict=True):
        assert (p[1] - base[1]) * (1.0 if w.side == "left" else -1.0) > 0.0
        ground = float(env.terrain.height(p[0], p[1])[0][0])
        assert 0.5 * w.radius < p[2] - ground < 1.5 * w.radius


def test_heightfield_goes_stale_when_the_wheels_dig():
    env = gym.make("wtim_gym/SinkageEscape-v1", max_episode_steps=40).unwrapped
    try:
        env.reset(seed=0)
        sim = env.sim
        sim.refresh_heightfield()
        assert not sim.heightfield_stale
        for _ in range(20):
            env.step(np.array([1.0, 0.0], np.float32))
        assert sim.heightfield_stale  # the ruts changed the soil since
        sim.refresh_heightfield()
        assert not sim.heightfield_stale
    finally:
        env.close()
