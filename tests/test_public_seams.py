"""The public seams between the env, the simulation and the agents (issue 18): action scales
as env properties, wheel positions and the heightfield's staleness as Simulation members, a
temporary soil swap as a Terrain context manager, one SoilMemory and one grid type, errors that
name their field by id, so that no layer reads another's private state."""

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


# ------------------------------------------------------------------- one set of types
def test_one_soil_memory_and_one_grid_type():
    from wtim_gym import terramechanics as tm
    from wtim_gym.sim.terrain import SoilMemory, Terrain

    assert SoilMemory is tm.SoilMemory
    t = Terrain.flat("wong_lete_sand", 2.0, 0.1, memory=SoilMemory(compaction=True))
    assert isinstance(t.grid, tm.HeightGrid) and t.grid.heights is t.heights
    t.heights[5, 5] -= 0.01                       # a rut: the grid sees the edit
    h, _ = t.height(t.x0 + 5 * t.dx, t.y0 + 5 * t.dy)
    assert h[0] == pytest.approx(t.heights[5, 5])
    with pytest.raises(ValueError, match=r"SoilMemory\.compaction"):
        SoilMemory(compaction=1)


def test_restoring_undoes_the_blocks_marks_even_on_an_exception():
    from wtim_gym.sim.terrain import Terrain

    t = Terrain.patches(["wong_lete_sand", "lunar_nominal", "cmu_dry_sand"], n_patches=6,
                        seed=3, size=4.0, spacing=0.1)
    refs = (t.soil_map, t.heights, t.heights0, t.preload)
    before = [a.copy() for a in refs]
    ones = t.soil_map == 1
    assert ones.any()
    with pytest.raises(RuntimeError, match="inside"):
        with t.restoring(soil_swap={1: 2}):
            assert np.all(t.soil_map[ones] == 2) and not np.any(t.soil_map == 1)
            t.heights -= 0.02
            t.heights0[0, 0] = -1.0
            t.preload += 0.005
            raise RuntimeError("inside")
    for array, ref, old in zip((t.soil_map, t.heights, t.heights0, t.preload), refs, before,
                               strict=True):
        assert array is ref                        # in place: the coupler's references hold
        np.testing.assert_array_equal(array, old)
    with pytest.raises(ValueError, match=r"soil_swap value 3 is invalid: must be a soil index "
                                         r"in \[0, 3\)"):
        with t.restoring(soil_swap={1: 3}):
            pass


def test_core_errors_carry_the_field_id():
    """The C core names the field at fault in wtimError.field; Python maps it to its own
    name from that id (``_wtim.ModelError.field``), not by reading the message."""
    from wtim_gym import _wtim
    from wtim_gym import terramechanics as tm

    with pytest.raises(_wtim.ModelError) as info:
        _wtim.soil_memory_check((0.5, 1.5, 0.3, 1.0))
    assert info.value.field == "memory.dig_slip0" and info.value.status == _wtim.ERR_OPTIONS
    with pytest.raises(ValueError, match=r"^SoilMemory\.dig_slip0: memory\.dig_slip0 = 1\.5"):
        tm.SoilMemory(dig_slip0=1.5)
    soil = tm.Soil(c=800.0, phi=0.65, n=1.0, kc=1.37e3, kphi=8.14e5, K=0.025)
    wheel = tm.Wheel(radius=0.09, width=0.11)
    with pytest.raises(ValueError, match=r"^load = -1 is invalid"):
        tm.steady_state(soil, wheel, load=-1.0, slip=0.2)
    with pytest.raises(ValueError, match=r"^Wheel\.grouser_height: wheel\.hg = 0\.2"):
        tm.Wheel(radius=0.09, width=0.11, grouser_height=0.2)
    packed = tm.pack_options(tm.ModelOptions())
    assert len(packed) == _wtim.SIZEOF_OPTIONS
    assert packed != tm.pack_options(tm.ModelOptions(n_theta=6))
    with pytest.raises(TypeError, match="options must be a ModelOptions"):
        tm.pack_options({"n_theta": 4})
