"""The ``observation="terrain"`` patch: its shape, frame, soil index, noise and config checks."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the envs)
from wtim_gym.config import load_soil
from wtim_gym.envs.terrain_observation import TerrainPatch
from wtim_gym.sim.rover_config import load_rover_config
from wtim_gym.sim.terrain import Terrain
from wtim_gym.terramechanics import steady_state

HUSKY = load_rover_config("husky")
WHEEL = HUSKY.wheels[0].to_wheel()
G = 9.80665


def _patch(**settings) -> TerrainPatch:
    return TerrainPatch(settings, WHEEL, HUSKY.mass, len(HUSKY.wheels), G)


def test_points_are_row_major_in_the_heading_frame():
    p = _patch(cells=3, spacing=0.5, ahead=1.0)
    assert p.size == 9
    np.testing.assert_allclose(p.points_x, [0.5] * 3 + [1.0] * 3 + [1.5] * 3)
    np.testing.assert_allclose(p.points_y, [-0.5, 0.0, 0.5] * 3)


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, -2.0])
def test_heights_on_a_slope_follow_the_heading(yaw):
    """On a plane rising at 10 deg towards +x, a point at heading-frame (px, py) of a base
    heading ``yaw`` lies tan(10 deg) (px cos yaw - py sin yaw) above the base's ground."""
    grade = math.radians(10.0)
    terrain = Terrain.slope("wong_lete_sand", grade, size=(16.0, 16.0), spacing=0.1)
    p = _patch()
    p.prepare(terrain)
    h, s = np.zeros(p.size), np.zeros(p.size)
    p.fill(h, s, terrain, 0.3, -0.2, yaw)
    want = math.tan(grade) * (p.points_x * math.cos(yaw) - p.points_y * math.sin(yaw))
    np.testing.assert_allclose(h, want, atol=1e-9)


def test_sinkage_index_is_the_static_sinkage_over_the_radius():
    firm, soft = load_soil("wong_lete_sand"), load_soil("wong_dry_sand")
    terrain = Terrain.soft_patch(firm, soft, center=(2.0, 0.0), radius=1.0, size=12.0,
                                 spacing=0.05)
    p = _patch(cells=5, spacing=0.25, ahead=2.0)  # points within 0.5 m of (2, 0): soft
    p.prepare(terrain)
    h, s = np.zeros(p.size), np.zeros(p.size)
    p.fill(h, s, terrain, 0.0, 0.0, 0.0)
    load = HUSKY.mass * G / len(HUSKY.wheels)
    z_soft = steady_state(soft, WHEEL, load, 0.0).sinkage / WHEEL.radius
    z_firm = steady_state(firm, WHEEL, load, 0.0).sinkage / WHEEL.radius
    np.testing.assert_allclose(s, z_soft, rtol=1e-12)
    assert z_soft > 5 * z_firm  # the loose soil sinks deeper: the index ranks it
    p.fill(h, s, terrain, -4.0, 0.0, 0.0)  # all on the firm ground
    np.testing.assert_allclose(s, z_firm, rtol=1e-12)


def test_fill_needs_prepare():
    p = _patch()
    with pytest.raises(RuntimeError, match="prepare"):
        p.fill(np.zeros(p.size), np.zeros(p.size), Terrain.flat("wong_lete_sand", 4.0),
               0.0, 0.0, 0.0)


def test_env_observation_shape_and_slices():
    env = gym.make("wtim_gym/SlopeTraversal-v1", observation="terrain", slope_deg=8.0)
    base = gym.make("wtim_gym/SlopeTraversal-v1", slope_deg=8.0)
    obs, _ = env.reset(seed=3)
    obs0, _ = base.reset(seed=3)
    u = env.unwrapped
    idx = u.obs_index()
    assert env.observation_space.shape == (obs0.size + 2 * 81,)
    assert idx["terrain_height"] == slice(obs0.size, obs0.size + 81)
    assert idx["terrain_sinkage"] == slice(obs0.size + 81, obs0.size + 162)
    np.testing.assert_array_equal(obs[:obs0.size], obs0)  # the rest is unchanged
    # the rover starts heading +x up the 8 deg slope: the row ahead is higher, rows level
    h = obs[idx["terrain_height"]].reshape(9, 9)
    rise = math.tan(math.radians(8.0)) * 0.5  # per 0.5 m row
    np.testing.assert_allclose(np.diff(h, axis=0), rise, atol=0.02 * rise + 1e-4)
    np.testing.assert_allclose(h - h[:, :1], 0.0, atol=0.003)  # level across (y)
    env.close()
    base.close()


def test_noise_is_seeded_and_changes_the_patch():
    kw = {"observation": "terrain", "slope_deg": 5.0,
          "terrain_observation": {"height_noise": 0.02, "sinkage_noise": 0.01}}
    a, b = gym.make("wtim_gym/SlopeTraversal-v1", **kw), gym.make("wtim_gym/SlopeTraversal-v1",
                                                                 **kw)
    clean = gym.make("wtim_gym/SlopeTraversal-v1", observation="terrain", slope_deg=5.0)
    oa, _ = a.reset(seed=7)
    ob, _ = b.reset(seed=7)
    oc, _ = clean.reset(seed=7)
    np.testing.assert_array_equal(oa, ob)
    sl = a.unwrapped.obs_index()["terrain_height"]
    dev = oa[sl] - oc[sl]
    assert 0.01 < dev.std() < 0.04
    for env in (a, b, clean):
        env.close()


@pytest.mark.parametrize(("setting", "value", "match"), [
    ("cells", 0, r"terrain_observation\.cells"),
    ("spacing", 0.0, r"terrain_observation\.spacing"),
    ("height_noise", -1.0, r"terrain_observation\.height_noise"),
    ("colour", 1, r"terrain_observation.*colour"),
])
def test_bad_settings_name_the_key(setting, value, match):
    with pytest.raises(ValueError, match=match):
        gym.make("wtim_gym/SlopeTraversal-v1", observation="terrain",
                 terrain_observation={setting: value})
