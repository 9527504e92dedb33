"""HillsideTraversal-v0 and -v1: the seeded layout, the observation, the config checks, the
soils' sinkage against the steady state, v1 as v0 at 2.5 Hz, and the ladder of controllers
(random, straight, oracle) on both."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the envs)
from agents.heuristics import make_policy
from agents.rollout import RandomPolicy, run_episode
from wtim_gym.sim.simulation import Simulation
from wtim_gym.sim.terrain import Terrain
from wtim_gym.terramechanics import steady_state

ENV_ID = "wtim_gym/HillsideTraversal-v0"
ENV_V1 = "wtim_gym/HillsideTraversal-v1"
#: a layout on which the straight line crosses its patch and the oracle goes around it
LADDER_SEED = 103


def _layout(seed: int):
    env = gym.make(ENV_ID)
    env.reset(seed=seed)
    u = env.unwrapped
    out = (u.layout, u.sim.terrain.soil_map.copy(), u.sim.terrain.heights0.copy())
    env.close()
    return out


def test_layout_is_a_function_of_the_seed():
    (a, map_a, h_a), (b, map_b, h_b) = _layout(5), _layout(5)
    np.testing.assert_array_equal(a.patches, b.patches)
    np.testing.assert_array_equal(map_a, map_b)
    np.testing.assert_array_equal(h_a, h_b)
    assert (a.grade, a.direct_grade) == (b.grade, b.direct_grade)
    c, map_c, _ = _layout(6)
    assert not np.array_equal(map_a, map_c) and c.grade != a.grade


def test_layout_geometry():
    """The hill's grade and the straight line's grade are in their ranges; the line's rise over
    its run is tan(direct grade); the first patch lies on the line; patches are soil 1."""
    for seed in range(4):
        lay, smap, _ = _layout(seed)
        assert math.radians(15.0) <= lay.grade <= math.radians(17.0)
        assert math.radians(7.0) <= lay.direct_grade <= math.radians(9.0)
        d = lay.goal - lay.start
        assert np.hypot(*d) == pytest.approx(10.0)
        rise = math.tan(lay.grade) * d[0]  # the plane rises along +x
        assert rise / np.hypot(*d) == pytest.approx(math.tan(lay.direct_grade), rel=1e-9)
        cx, cy = lay.patches[0, :2]
        t = np.dot(np.array([cx, cy]) - lay.start, d) / np.dot(d, d)
        rel = np.array([cx, cy]) - lay.start
        off = abs(d[0] * rel[1] - d[1] * rel[0]) / np.hypot(*d)
        assert 0.35 <= t <= 0.65 and off <= 0.3 + 1e-9
        assert 0.0 < (smap == 1).mean() < 0.5


def test_observation_sets():
    """22 proprioceptive entries; with the terrain patch 184. The rover starts facing the goal,
    so along the patch's centre column the ground rises at the straight line's grade, across it
    at the hill's cross-grade; the sinkage indices lie between the two soils'."""
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (22,) and env.action_space.shape == (2,)
    terr = gym.make(ENV_ID, observation="terrain")
    obs_t, _ = terr.reset(seed=0)
    u = terr.unwrapped
    idx = u.obs_index()
    assert obs_t.shape == (184,)
    np.testing.assert_array_equal(obs_t[:22], obs)
    h = obs_t[idx["terrain_height"]].reshape(9, 9)
    along = np.diff(h[:, 4]) / 0.5
    np.testing.assert_allclose(along, math.tan(u.layout.direct_grade), rtol=0.05)
    cross = math.tan(u.layout.grade) * math.sin(u.layout.yaw)  # body +y: world (-sin, cos)
    np.testing.assert_allclose(np.diff(h[4, :]) / 0.5, -cross, rtol=0.05)
    z = [u.terrain_patch.sinkage_index(s) for s in u.sim.terrain.soils]
    sink = obs_t[idx["terrain_sinkage"]]
    assert np.all((sink >= min(z) - 1e-12) & (sink <= max(z) + 1e-12))
    env.close()
    terr.close()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"n_patches": 1, "n_patches_on_line": 2}, "n_patches_on_line"),
    ({"direct_grade_range_deg": [14.0, 16.0]}, "direct_grade_range_deg"),
    ({"terrain_size": [5.0, 16.0]}, r"terrain_size\[0\]"),
    ({"goal_distance": 20.0}, "goal_distance"),
    ({"patch_half_width_range": [0.0, 1.0]}, "patch_half_width_range"),
    ({"patch_soil": "no_such_soil"}, "patch_soil"),
])
def test_bad_config_names_the_key(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ENV_ID, **kwargs)


@pytest.mark.parametrize("soil", ["paper_table2_dry_sand", "wong_lete_sand"])
def test_static_and_driving_sinkage_match_the_steady_state(soil):
    """Each of the task's soils on level ground, the Husky at the task's 5 ms: the static
    sinkage, and the sinkage driving at 3 rad/s at the slip it settles at, within 5 % of
    steady_state's at the measured wheel load (measured: 0.8 % and 1.4 % on the dry sand,
    0.05 % and 0.7 % on LETE)."""
    terrain = Terrain.flat(soil, size=(12.0, 4.0), spacing=0.1)
    sim = Simulation("husky", terrain, dt=0.005, start=(-4.0, 0.0, 0.0))
    sim.step(300)
    r = sim.wheels_readout()
    static = steady_state(terrain.soils[0], sim.wheels[0], float(r.force[:, 2].mean()), 0.0,
                          options=sim.options)
    assert r.sinkage.mean() == pytest.approx(static.sinkage, rel=0.05)
    sim.set_wheel_commands(np.full(4, 3.0))
    sim.step(400)
    z, s, fz = [], [], []
    for _ in range(200):
        sim.step(1)
        r = sim.wheels_readout()
        z.append(r.sinkage.mean())
        s.append(r.slip.mean())
        fz.append(r.force[:, 2].mean())
    driving = steady_state(terrain.soils[0], sim.wheels[0], float(np.mean(fz)),
                           float(np.mean(s)), options=sim.options)
    assert np.mean(z) == pytest.approx(driving.sinkage, rel=0.05)
    sim.close()


@pytest.fixture(scope="module", params=[ENV_ID, ENV_V1])
def ladder(request):
    env = gym.make(request.param)
    out = {name: run_episode(env, make_policy(name, env), LADDER_SEED, record=False)
           for name in ("straight", "oracle")}
    out["random"] = run_episode(env, RandomPolicy(env.action_space, LADDER_SEED), LADDER_SEED,
                                record=False)
    env.close()
    return out


def test_ladder_random_fails(ladder):
    assert not ladder["random"]["success"]
    assert ladder["random"]["distance_made_good"] < 3.0


def test_ladder_straight_succeeds_at_a_higher_energy_than_the_oracle(ladder):
    """On this seed the straight line crosses its LETE patch (crabbing, slipping) and the
    oracle's route goes around it: measured 31 % less energy per metre at 10 Hz (v0), 29 % at
    2.5 Hz (v1)."""
    straight, oracle = ladder["straight"], ladder["oracle"]
    assert straight["success"] and oracle["success"]
    assert oracle["energy_per_metre"] < 0.85 * straight["energy_per_metre"]


def test_v1_is_v0_at_two_and_a_half_hertz():
    """v1 acts every 0.4 s for the same 180 s; the layout of a seed, the spaces and the
    physics are v0's: v0 made with control_rate=2.5 steps bit-identically."""
    v1 = gym.make(ENV_V1)
    v0 = gym.make(ENV_ID, control_rate=2.5)
    assert v1.unwrapped.config["control_rate"] == 2.5
    v0_default = gym.make(ENV_ID)
    assert v0_default.unwrapped.config["control_rate"] == 10.0
    v0_default.close()
    assert v1.spec.max_episode_steps / 2.5 == gym.spec(ENV_ID).max_episode_steps / 10.0 == 180
    assert v1.observation_space == v0.observation_space
    assert v1.action_space == v0.action_space
    o1, _ = v1.reset(seed=7)
    o0, _ = v0.reset(seed=7)
    np.testing.assert_array_equal(v1.unwrapped.layout.patches, v0.unwrapped.layout.patches)
    np.testing.assert_array_equal(o1, o0)
    x0 = np.array(v1.unwrapped.sim.base_position()[:2])
    for a in ([1.0, 0.0], [0.6, 0.3], [0.6, -0.3]):
        r1, r0 = v1.step(np.array(a)), v0.step(np.array(a))
        np.testing.assert_array_equal(r1[0], r0[0])
        assert r1[1] == r0[1]
    # three steps of 0.4 s under the 2 /s slew limit: it has driven a few decimetres
    assert 0.1 < np.hypot(*(np.array(v1.unwrapped.sim.base_position()[:2]) - x0)) < 1.5
    v1.close()
    v0.close()


def test_plot_paths_draws_each_track(tmp_path):
    """agents.plot_paths: the recorded track starts at the env's start and has one point per
    step after it; the oracle's planned route ends at the goal; the map is written."""
    from agents.plot_paths import plot_paths, record_path

    env = gym.make(ENV_ID, max_episode_steps=30)
    paths = {name: record_path(env, make_policy(name, env), LADDER_SEED)
             for name in ("straight", "oracle")}
    env.close()
    for rec in paths.values():
        assert rec["xy"].shape == (31, 2)
        np.testing.assert_allclose(rec["xy"][0], rec["start"])
        assert np.hypot(*(rec["xy"][-1] - rec["xy"][0])) > 0.3  # it drove
    assert paths["straight"]["route"] is None
    np.testing.assert_allclose(paths["oracle"]["route"][-1], paths["oracle"]["goal"])
    out = plot_paths(paths, tmp_path / "paths.png", title="test")
    assert out.is_file() and out.stat().st_size > 10_000
