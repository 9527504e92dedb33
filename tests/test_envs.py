"""The Gymnasium environments (issue 4, "What every environment has"): registration and config,
Gymnasium's and stable-baselines3's checkers, the step/reset/info contract, seeding, rendering
and a physical sanity check per task.

Vector envs, pickling and SB3's SubprocVecEnv are in ``test_envs_vector.py``. Everything here
runs short episodes (tens of steps at the default 20 Hz); the whole env test set stays well under
three minutes on two cores.
"""

from __future__ import annotations

import gc
import math
import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym
from wtim_gym.envs import ENVS, register_envs

ENV_IDS = sorted(ENVS)
ROOT = Path(__file__).resolve().parents[1]
ENV_CONFIG_DIR = ROOT / "configs" / "envs"

#: info keys every step must carry (issue 4), besides the reward terms
INFO_KEYS = ("power", "energy", "distance_made_good", "slip", "sinkage", "is_success",
             "episode_energy", "episode_energy_per_metre", "episode_cost_of_transport")

# small frames: the tiny renderer's cost grows with the pixel count
SMALL_FRAME = {"render_width": 64, "render_height": 48}

#: settings under which full throttle makes real progress (SlopeTraversal's default, Wong dry
#: sand at 10-22 deg, is beyond the Husky: docs/environments.md)
DRIVABLE = {"wtim_gym/SlopeTraversal-v0": {"soil": "wong_lete_sand", "slope_deg": 5.0}}


def _make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, **kwargs)


def _rollout(env: gym.Env, seed: int, n: int, action_seed: int = 0):
    """(observations, rewards) over ``n`` random-action steps after reset(seed); stops early on
    termination/truncation."""
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    observations, rewards = [obs], []
    for _ in range(n):
        a = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        obs, r, term, trunc, _ = env.step(a)
        observations.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(observations), np.array(rewards)


# ---------------------------------------------------------------------------- registration
def test_import_registers_the_three_ids_in_a_fresh_interpreter():
    code = (
        "import gymnasium as gym\n"
        f"ids = {ENV_IDS!r}\n"
        "assert not any(i in gym.registry for i in ids), 'registered before import'\n"
        "import wtim_gym\n"
        "missing = [i for i in ids if i not in gym.registry]\n"
        "assert not missing, missing\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "ok" in out.stdout


def test_registration_ids_and_max_episode_steps():
    assert set(ENV_IDS) >= {"wtim_gym/SinkageEscape-v0", "wtim_gym/SlopeTraversal-v0",
                            "wtim_gym/TractionControl-v0"}
    for env_id, (entry_point, steps) in ENVS.items():
        spec = gym.spec(env_id)
        assert spec.entry_point == entry_point
        assert spec.max_episode_steps == steps


def test_register_envs_again_is_a_no_op():
    before = {k: gym.registry[k] for k in ENV_IDS}
    n = len(gym.registry)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # re-registering would warn "Overriding environment"
        register_envs()
        wtim_gym.envs.register_envs()
    assert len(gym.registry) == n
    for k in ENV_IDS:
        assert gym.registry[k] is before[k]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_with_kwargs(env_id):
    env = _make(env_id, control_rate=5.0, physics_dt=0.0025, observation="privileged")
    try:
        u = env.unwrapped
        assert u.config["control_rate"] == 5.0 and u.config["physics_dt"] == 0.0025
        assert u.frame_skip == 80
        obs, _ = env.reset(seed=0)
        assert obs.shape == env.observation_space.shape
        # privileged adds 2 per wheel (slip, sinkage/r) and 6 soil parameters
        n_w = len(u.rover_cfg.wheels)
        plain = _make(env_id)
        assert obs.shape[0] == plain.observation_space.shape[0] + 2 * n_w + 6
        plain.close()
    finally:
        env.close()


def _config_files():
    return sorted(ENV_CONFIG_DIR.glob("*.yaml")) if ENV_CONFIG_DIR.is_dir() else []


@pytest.mark.parametrize("path", _config_files() or [None], ids=lambda p: p.stem if p else "none")
def test_make_with_config_file(path):
    if path is None:
        pytest.skip("no configs/envs/*.yaml files")
    from wtim_gym.config import load_yaml

    meta = dict(load_yaml(path))
    env_id = meta.get("env_id")
    if env_id is None:
        pytest.skip(f"{path.name} has no env_id")
    assert env_id in ENVS, f"{path.name}: env_id {env_id!r} is not registered"
    for config in (path.stem, str(path)):  # by name and by path
        env = _make(env_id, config=config, control_rate=5.0)
        try:
            cfg = env.unwrapped.config
            assert cfg["control_rate"] == 5.0  # kwargs override the file
            for key, value in meta.items():
                if key in cfg and key != "control_rate" and not isinstance(value, dict | list):
                    if key == "physics_dt" and value is None:  # the rover's, resolved
                        value = env.unwrapped.rover_cfg.physics_dt
                    assert cfg[key] == value, key
            obs, _ = env.reset(seed=0)
            assert env.observation_space.contains(obs)
        finally:
            env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_with_config_dict_and_kwargs_override(env_id):
    env = _make(env_id, config={"control_rate": 5.0, "physics_dt": 0.002}, physics_dt=0.004)
    try:
        assert env.unwrapped.config["control_rate"] == 5.0
        assert env.unwrapped.config["physics_dt"] == 0.004
        assert env.unwrapped.frame_skip == 50
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unknown_config_keys_raise_naming_the_key(env_id):
    with pytest.raises(ValueError, match="not_a_key"):
        _make(env_id, not_a_key=1.0)
    with pytest.raises(ValueError, match="also_not_a_key"):
        _make(env_id, config={"also_not_a_key": 1})
    with pytest.raises(ValueError, match="w_nonsense"):
        _make(env_id, reward={"w_nonsense": 1.0})


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_invalid_config_values_raise(env_id):
    for kwargs in ({"control": "voltage"}, {"observation": "pixels"}, {"control_rate": 0.0},
                   {"physics_dt": 1.0}, {"rover": "no_such_rover"}):
        with pytest.raises(ValueError):
            _make(env_id, **kwargs)


def _numeric_keys(cfg: dict, prefix: str = ""):
    """Dotted keys of the config's numbers and lists of numbers (bools excluded)."""
    for k, v in cfg.items():
        if isinstance(v, dict):
            yield from _numeric_keys(v, f"{prefix}{k}.")
        elif isinstance(v, int | float) and not isinstance(v, bool):
            yield f"{prefix}{k}", v
        elif (isinstance(v, list | tuple) and v
              and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)):
            yield f"{prefix}{k}", v


def _nested(key: str, value):
    *path, last = key.split(".")
    out = {last: value}
    for part in reversed(path):
        out = {part: out}
    return out


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_numeric_config_value_is_checked(env_id):
    """NaN, infinity or text in any numeric config value (every task's keys, rewards, DR ranges,
    soil memory, render size) is a ValueError naming the key by the first reset, never a NaN
    reward or a TypeError from inside the terrain builder."""
    env = _make(env_id)
    cfg = env.unwrapped.config
    env.close()
    keys = list(_numeric_keys(cfg))
    assert len(keys) >= 20
    for key, value in keys:
        for bad in (math.nan, math.inf, "x"):
            v = [bad] * len(value) if isinstance(value, list | tuple) else bad
            with pytest.raises(ValueError, match=rf"\b{re.escape(key.split('.')[-1])}\b"):
                e = _make(env_id, **_nested(key, v))
                try:
                    e.reset(seed=0)
                finally:
                    e.close()


def test_step_before_reset_or_after_close_asks_for_a_reset():
    env = _make("wtim_gym/TractionControl-v0").unwrapped  # no OrderEnforcing wrapper
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(zero)
    env.reset(seed=0)
    env.step(zero)
    env.close()
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(zero)
    env.reset(seed=0)  # usable again
    env.step(zero)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reset_options_are_refused_not_ignored(env_id):
    env = _make(env_id)
    try:
        with pytest.raises(ValueError, match="slope_deg"):
            env.reset(seed=0, options={"slope_deg": 10.0})
        obs, _ = env.reset(seed=0, options={})  # what wrappers and vector envs pass
        assert env.observation_space.contains(obs)
    finally:
        env.close()


def test_unknown_rover_and_soil_names_are_value_errors_listing_the_names():
    from wtim_gym.config import ConfigNotFoundError

    with pytest.raises(ValueError, match="available: husky") as info:
        _make("wtim_gym/SlopeTraversal-v0", rover="no_such_rover")
    assert isinstance(info.value, ConfigNotFoundError | FileNotFoundError)
    with pytest.raises(ValueError, match="no soil named 'no_such_soil'"):
        _make("wtim_gym/TractionControl-v0", soils=["wong_lete_sand", "no_such_soil"])
    with pytest.raises(ValueError, match="no env named 'no_such_env'; available: .*sinkage_escape"):
        _make("wtim_gym/SinkageEscape-v0", config="no_such_env")


@pytest.mark.parametrize("key, value", [("exit_grade", -0.1), ("exit_grade", 3.0),
                                        ("trap_length", 0.1), ("trap_length", "5"),
                                        ("trap_n1", -1.0), ("trap_n1", math.nan)])
def test_invalid_sinkage_escape_trap_raises_naming_the_key(key, value):
    with pytest.raises(ValueError, match=f"{key} = "):
        _make("wtim_gym/SinkageEscape-v0", **{key: value})


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_leaving_the_terrain_terminates_and_is_no_success(env_id):
    env = _make(env_id)
    try:
        env.reset(seed=0)
        u = env.unwrapped
        sim = u.sim
        xmax = sim.terrain.extent[1]
        # past every goal in x, but 0.3 m from the grid's edge (within the 0.5 m margin)
        pos, orn = sim.p.getBasePositionAndOrientation(sim.rover.body, physicsClientId=sim.cid)
        h, _ = sim.terrain.height(np.array([xmax - 0.3]), np.array([pos[1]]))
        sim.p.resetBasePositionAndOrientation(sim.rover.body, [xmax - 0.3, pos[1],
                                                               float(h[0]) + 0.3], orn,
                                              physicsClientId=sim.cid)
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        assert terminated and not truncated
        assert info["off_terrain"] and not info["is_success"]
    finally:
        env.close()


@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf, 2e3, "1"])
def test_invalid_slip_sinkage_length_raises_naming_it(value):
    with pytest.raises(ValueError, match="slip_sinkage_length"):
        _make("wtim_gym/SinkageEscape-v0", slip_sinkage_length=value)


@pytest.mark.parametrize("value", [0.0, -9.81, math.nan, math.inf, 150.0, "9.81"])
def test_invalid_gravity_raises_naming_it(value):
    with pytest.raises(ValueError, match="gravity"):
        _make("wtim_gym/TractionControl-v0", gravity=value)


def test_gravity_key_sets_the_world():
    """On the Moon the soil carries m * 1.62 N and the wheels sink less than on Earth."""
    sink = {}
    for g in (9.80665, 1.62):
        env = _make("wtim_gym/TractionControl-v0", gravity=g)
        try:
            env.reset(seed=0)
            sim = env.unwrapped.sim
            assert sim.gravity == g
            r = sim.wheels_readout()
            assert r.force[:, 2].sum() == pytest.approx(sim.cfg.mass * g, rel=0.03)
            sink[g] = float(np.mean(r.sinkage))
        finally:
            env.close()
    assert 0.0 < sink[1.62] < 0.6 * sink[9.80665]


# ---------------------------------------------------------------------------- checkers
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_env_checker(env_id):
    from gymnasium.utils.env_checker import check_env

    env = _make(env_id)
    try:
        with warnings.catch_warnings():
            # unbounded Box observations are deliberate (physical quantities); the checker warns
            warnings.filterwarnings("ignore", message=".*infinity.*")
            # The render check makes a render_mode="human" env, i.e. PyBullet's GUI: without an
            # X display pybullet calls exit(1) and kills the interpreter (reported to H9/lead;
            # see test_human_render_without_display_fails_cleanly). rgb_array rendering is
            # checked below with Gymnasium's render checker.
            check_env(env.unwrapped, skip_render_check=not os.environ.get("DISPLAY"))
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_render_checker_rgb_array(env_id):
    from gymnasium.utils.passive_env_checker import env_render_passive_checker

    env = _make(env_id, render_mode="rgb_array", **SMALL_FRAME)
    try:
        env.reset(seed=0)
        env_render_passive_checker(env.unwrapped)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_env_checker(env_id):
    sb3_checker = pytest.importorskip(
        "stable_baselines3.common.env_checker",
        reason="stable-baselines3 is not installed (pip install 'stable-baselines3>=2.3')")
    env = _make(env_id)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)  # SB3 warns about real problems
            warnings.filterwarnings("ignore", message=".*infinity.*")
            sb3_checker.check_env(env.unwrapped, warn=True)
    finally:
        env.close()


def test_human_render_without_display_fails_cleanly():
    """Making a human-rendering env with no display must raise a Python error, not end the
    process (a headless training script or check_env must survive it)."""
    code = (
        "import gymnasium as gym, wtim_gym\n"
        "try:\n"
        "    env = gym.make('wtim_gym/TractionControl-v0', render_mode='human')\n"
        "    env.reset(seed=0)\n"
        "except Exception as exc:\n"
        "    print('raised', type(exc).__name__)\n"
        "else:\n"
        "    print('opened')\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         cwd=ROOT, env=env)
    assert out.returncode == 0, f"process ended with {out.returncode}: {out.stdout[-300:]}"
    assert "raised" in out.stdout or "opened" in out.stdout


@pytest.mark.skipif(shutil.which("xvfb-run") is None,
                    reason="needs xvfb-run (Debian's xvfb) for a virtual display")
def test_human_render_in_pybullets_gui_matches_direct():
    """render_mode="human" on a virtual display: PyBullet's GUI client (connection method 1)
    with the heightfield shown from the start, one client for both episodes, disconnected by
    close(), and the episode bit-identical to the DIRECT one (the GUI only shows it; the GUI
    client steps in Python, the DIRECT one inside PyBullet)."""
    code = (
        "import numpy as np, gymnasium as gym, wtim_gym\n"
        "env = gym.make('wtim_gym/SinkageEscape-v0', render_mode='human')\n"
        "for ep in range(2):\n"
        "    env.reset(seed=1)\n"
        "    u = env.unwrapped; p, cid = u.sim.p, u.sim.cid\n"
        "    print('GUI', p.getConnectionInfo(physicsClientId=cid)['connectionMethod'], cid,\n"
        "          p.getNumBodies(physicsClientId=cid), u.sim.bullet_loop)\n"
        "    for t in range(10): obs, *_ = env.step(np.full(4, 0.5, np.float32))\n"
        "env.close()\n"
        "print('CLOSED', p.isConnected(physicsClientId=cid))\n"
        "d = gym.make('wtim_gym/SinkageEscape-v0'); d.reset(seed=1)\n"
        "for t in range(10): o2, *_ = d.step(np.full(4, 0.5, np.float32))\n"
        "print('SAME', np.array_equal(obs, o2), d.unwrapped.sim.bullet_loop)\n"
    )
    out = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 640x480x24", sys.executable, "-c",
                          code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    lines = [ln for ln in out.stdout.splitlines() if ln.split(" ")[0] in ("GUI", "CLOSED", "SAME")]
    assert out.returncode == 0, out.stderr[-500:]
    # the GUI steps in Python, DIRECT inside PyBullet (Simulation.bullet_loop): the same motion
    assert lines == ["GUI 1 0 2 False", "GUI 1 0 2 False", "CLOSED 0", "SAME True True"], \
        out.stdout[-500:]


# ---------------------------------------------------------------------------- API contract
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reset_step_info_contract(env_id):
    env = _make(env_id)
    try:
        u = env.unwrapped
        obs, info = env.reset(seed=3, options={})
        assert isinstance(info, dict)
        assert obs.dtype == env.observation_space.dtype
        assert env.observation_space.contains(obs)
        n_w = len(u.rover_cfg.wheels)
        energy_prev = info["energy"]
        assert energy_prev == 0.0
        rng = np.random.default_rng(1)
        for _ in range(15):
            a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            out = env.step(a)
            assert len(out) == 5
            obs, reward, terminated, truncated, info = out
            assert env.observation_space.contains(obs)
            assert isinstance(reward, float) and math.isfinite(reward)
            assert isinstance(terminated, bool) and isinstance(truncated, bool)
            for key in INFO_KEYS:
                assert key in info, key
            terms = {k: v for k, v in info.items() if k.startswith("reward_")}
            assert terms, "no reward_* terms in info"
            assert sum(terms.values()) == pytest.approx(reward, rel=1e-12, abs=1e-12)
            assert isinstance(info["is_success"], bool)
            assert math.isfinite(info["power"])
            assert info["energy"] >= energy_prev  # cumulative, non-decreasing
            energy_prev = info["energy"]
            assert math.isfinite(info["distance_made_good"])
            for key in ("slip", "sinkage"):
                arr = np.asarray(info[key])
                assert arr.shape == (n_w,), key
                assert np.all(np.isfinite(arr)), key
            # mid-plane sinkage: below the rim's radius; negative where the mid-plane is above
            # the surface (a wheel lifting off, or touching only with a side)
            assert np.all(np.asarray(info["sinkage"]) < u._wheel_radii)
            if terminated or truncated:
                break
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_terms_are_the_same_every_step(env_id):
    """Monitor-style loggers need a fixed set of keys: the reward terms must not come and go."""
    env = _make(env_id)
    try:
        env.reset(seed=0)
        keys = None
        for _ in range(5):
            *_, info = env.step(env.action_space.sample())
            k = {k for k in info if k.startswith("reward_")}
            keys = k if keys is None else keys
            assert k == keys
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_truncation_comes_from_the_time_limit(env_id):
    env = _make(env_id, max_episode_steps=4)
    try:
        assert isinstance(env, gym.wrappers.TimeLimit) or any(
            isinstance(w, gym.wrappers.TimeLimit) for w in _wrappers(env))
        env.reset(seed=0)
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        for i in range(4):
            _, _, terminated, truncated, _ = env.step(zero)
            assert not terminated, "a standing rover terminated within 0.4 s"
            assert truncated == (i == 3)
        # the environment itself never truncates
        u = env.unwrapped
        for _ in range(3):
            assert u.step(zero)[3] is False
    finally:
        env.close()
    default = _make(env_id)
    try:
        assert default.spec.max_episode_steps == ENVS[env_id][1]
        limits = [w for w in _wrappers(default) if isinstance(w, gym.wrappers.TimeLimit)]
        assert limits and limits[0]._max_episode_steps == ENVS[env_id][1]
    finally:
        default.close()


def _wrappers(env):
    while isinstance(env, gym.Wrapper):
        yield env
        env = env.env


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_actions_raise_value_error(env_id):
    env = _make(env_id)
    try:
        env.reset(seed=0)
        n = env.action_space.shape[0]
        u = env.unwrapped
        for bad in (np.full(n, np.nan), np.r_[np.zeros(n - 1), np.inf], np.zeros(n + 1),
                    np.zeros(max(n - 1, 1)), np.zeros((2, n))):
            with pytest.raises(ValueError):
                u.step(bad.astype(np.float32))
        # out-of-range but finite actions are clipped, not rejected
        u.step(np.full(n, 5.0, dtype=np.float32))
    finally:
        env.close()


# ---------------------------------------------------------------------------- seeding
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_bit_identical_in_two_instances(env_id):
    a = _make(env_id, domain_randomization=True)
    b = _make(env_id, domain_randomization=True)
    try:
        oa, ra = _rollout(a, seed=11, n=30)
        ob, rb = _rollout(b, seed=11, n=30)
        assert oa.shape == ob.shape and ra.shape == rb.shape
        assert np.array_equal(oa, ob)  # bit-identical, not approx
        assert np.array_equal(ra, rb)
        # and a second episode of the same instance with the same seed repeats the first
        oa2, ra2 = _rollout(a, seed=11, n=30)
        assert np.array_equal(oa, oa2) and np.array_equal(ra, ra2)
    finally:
        a.close()
        b.close()


def test_one_bullet_client_serves_every_episode_and_close_disconnects_it():
    env = _make("wtim_gym/TractionControl-v0")
    u = env.unwrapped
    env.reset(seed=0)
    p, cid = u._bullet.client
    first = u.sim
    env.reset(seed=1)
    assert u._bullet.client == (p, cid) and u.sim.cid == cid and first is not u.sim
    assert p.getNumBodies(physicsClientId=cid) == 1  # the last episode's rover is gone
    env.close()
    assert u._bullet is None and not p.isConnected(physicsClientId=cid)
    env.close()  # a second close is harmless
    env.reset(seed=2)  # and a closed env can be reset again (a new client)
    p, cid = u._bullet.client
    assert p.isConnected(physicsClientId=cid)
    del env, u
    gc.collect()  # an env dropped without close() does not leave its client connected
    assert not p.isConnected(physicsClientId=cid)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_different_seeds_differ(env_id):
    env = _make(env_id, domain_randomization=True)
    try:
        o1, r1 = _rollout(env, seed=1, n=10)
        o2, r2 = _rollout(env, seed=2, n=10)  # same actions, different episode randomness
        assert not (np.array_equal(o1, o2) and np.array_equal(r1, r2))
    finally:
        env.close()


# ---------------------------------------------------------------------------- rendering
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rgb_array_frames_change_as_the_rover_moves(env_id):
    env = _make(env_id, render_mode="rgb_array", **SMALL_FRAME, **DRIVABLE.get(env_id, {}))
    try:
        env.reset(seed=0)
        f0 = env.render()
        assert isinstance(f0, np.ndarray) and f0.dtype == np.uint8
        assert f0.shape == (SMALL_FRAME["render_height"], SMALL_FRAME["render_width"], 3)
        assert f0.std() > 0  # not a blank image
        full = np.ones(env.action_space.shape, dtype=np.float32)
        for _ in range(20):
            *_, terminated, truncated, _ = env.step(full)
            if terminated or truncated:
                break
        f1 = env.render()
        assert f1.shape == f0.shape and f1.dtype == np.uint8
        assert np.mean(np.abs(f1.astype(int) - f0.astype(int))) > 0.5
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rendering_leaves_the_episode_bit_identical(env_id):
    """The rendered heightfield is built at the first frame (not at reset) and never touches
    the rover: an episode rendered every step, or from its middle on, is the unrendered one."""
    runs = []
    for render_from in (None, 0, 5):
        env = _make(env_id, render_mode=None if render_from is None else "rgb_array",
                    **SMALL_FRAME)
        try:
            obs, _ = env.reset(seed=3)
            assert env.unwrapped.sim._terrain_body is None  # nothing built for rendering yet
            rng = np.random.default_rng(0)
            out = [obs]
            for i in range(10):
                if render_from is not None and i >= render_from:
                    assert env.render().std() > 0
                    assert env.unwrapped.sim._terrain_body is not None
                out.append(env.step(rng.uniform(-1, 1, env.action_space.shape)
                                    .astype(np.float32))[0])
            runs.append(np.array(out))
        finally:
            env.close()
    assert all(np.array_equal(runs[0], r) for r in runs[1:])


def test_render_none_mode_returns_none():
    env = _make(ENV_IDS[0])
    try:
        env.reset(seed=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert env.render() is None
    finally:
        env.close()


def test_record_video_writes_a_file(tmp_path):
    pytest.importorskip("moviepy", reason="gymnasium's RecordVideo needs moviepy "
                                          "(pip install moviepy)")
    env = _make("wtim_gym/TractionControl-v0", render_mode="rgb_array", max_episode_steps=8,
                **SMALL_FRAME)
    folder = tmp_path / "videos"  # a new folder: RecordVideo warns when it exists
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda ep: True,
                                   disable_logger=True)
    try:
        env.reset(seed=0)
        full = np.ones(env.action_space.shape, dtype=np.float32)
        for _ in range(8):
            *_, terminated, truncated, _ = env.step(full)
            if terminated or truncated:
                break
    finally:
        env.close()
    videos = list(folder.glob("*.mp4"))
    assert videos, f"no video in {list(folder.iterdir())}"
    assert videos[0].stat().st_size > 0


# ---------------------------------------------------------------------------- physics sanity
def _drive_full_throttle(env: gym.Env, seconds: float):
    """Reset (seed 0) and command +1 on every driven wheel (steering 0) for ``seconds``."""
    u = env.unwrapped
    obs, info0 = env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    a[: u.n_drive] = 1.0
    x0 = np.asarray(u.sim.base_position())
    sink0 = np.asarray(u.sim.wheels_readout().sinkage).copy()
    info = info0
    for _ in range(int(round(seconds * u.config["control_rate"]))):
        obs, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            break
    x1 = np.asarray(u.sim.base_position())
    return x0, x1, sink0, info


def test_sinkage_escape_full_throttle_digs_in():
    env = _make("wtim_gym/SinkageEscape-v0")
    try:
        x0, x1, sink0, info = _drive_full_throttle(env, 3.0)
        sink1 = np.asarray(info["sinkage"])
        assert info["energy"] > 0.0
        assert np.mean(sink1) > np.mean(sink0), (sink0, sink1)
        assert np.all(np.isfinite(x1)) and abs(x1[2] - x0[2]) < 0.5  # no launch, no NaN
    finally:
        env.close()


def test_slope_traversal_full_throttle_moves_up_a_mild_slope():
    env = _make("wtim_gym/SlopeTraversal-v0", **DRIVABLE["wtim_gym/SlopeTraversal-v0"])
    try:
        x0, x1, _, info = _drive_full_throttle(env, 3.0)
        assert info["energy"] > 0.0
        assert x1[0] - x0[0] > 0.5, (x0, x1)
        assert x1[2] > x0[2]  # up the slope
        assert info["distance_made_good"] > 0.5
    finally:
        env.close()


def test_slope_traversal_default_full_throttle_moves_or_digs_in():
    """At the steep end of the default slope range (LETE sand with slip-sinkage, 3-7 deg) full
    throttle either climbs or digs in; it must not slide back below its start."""
    env = _make("wtim_gym/SlopeTraversal-v0", slope_deg=7.0)
    try:
        x0, x1, sink0, info = _drive_full_throttle(env, 3.0)
        assert info["energy"] > 0.0
        moved = x1[0] - x0[0] > 0.2
        dug = np.mean(info["sinkage"]) > np.mean(sink0)
        assert moved or dug, (x0, x1, sink0, info["sinkage"])
        assert x1[0] > x0[0] - 0.05
    finally:
        env.close()


def test_traction_control_full_torque_moves_forward():
    env = _make("wtim_gym/TractionControl-v0")
    try:
        x0, x1, _, info = _drive_full_throttle(env, 3.0)
        assert info["energy"] > 0.0
        assert x1[0] - x0[0] > 0.5, (x0, x1)
        assert info["distance_made_good"] > 0.5
    finally:
        env.close()


def test_standing_still_costs_little_and_stays_put():
    """Zero command on level firm soil (TractionControl's start): no drift, little energy."""
    env = _make("wtim_gym/TractionControl-v0", control="speed")
    try:
        u = env.unwrapped
        env.reset(seed=0)
        x0 = np.asarray(u.sim.base_position())
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        for _ in range(20):
            *_, info = env.step(zero)
        x1 = np.asarray(u.sim.base_position())
        assert np.linalg.norm(x1[:2] - x0[:2]) < 0.05
        assert info["energy"] < 0.05 * u.rover_cfg.mass * 9.81  # < 5 % of m g x 1 m
    finally:
        env.close()


# ---------------------------------------------------------------------------- other rovers
@pytest.mark.parametrize("rover", ["mer", "ugv8"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_other_rovers_step_in_every_env(env_id, rover):
    """Each rover of the simulation issue works in each task, in speed and torque control
    (physics_dt 4 ms: below the MER/UGV speed loops' stability limits)."""
    # the twist interface of the v1 tasks is for skid-steer rovers: MER drives per wheel
    per_wheel = {"drive_interface": "wheels"} if rover == "mer" else {}
    for control in ("speed", "torque"):
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            env = _make(env_id, rover=rover, control=control, physics_dt=0.004, **per_wheel)
        try:
            u = env.unwrapped
            assert env.action_space.shape == (u.n_command + u.n_steer,)
            if rover == "mer":
                assert u.n_steer > 0
            obs, _ = env.reset(seed=0)
            assert env.observation_space.contains(obs)
            rng = np.random.default_rng(0)
            for _ in range(5):
                obs, reward, terminated, _, info = env.step(
                    rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
                assert env.observation_space.contains(obs) and math.isfinite(reward)
                assert np.asarray(info["slip"]).shape == (len(u.rover_cfg.wheels),)
                if terminated:
                    break
        finally:
            env.close()


@pytest.mark.parametrize("rover,dt", [("husky", 0.005), ("ugv8", 0.005), ("mer", 0.0025)])
def test_the_default_physics_step_is_the_rovers(rover, dt):
    """physics_dt=None (the default) takes the rover's validated step (configs/rovers: MER
    2.5 ms, where its suspension neither rings at rest nor wobbles on slopes); a value wins."""
    env = _make("wtim_gym/TractionControl-v0", rover=rover)
    try:
        assert env.unwrapped.config["physics_dt"] == dt
        assert env.unwrapped.frame_skip == round(1.0 / (20.0 * dt))
    finally:
        env.close()
    env = _make("wtim_gym/TractionControl-v0", rover=rover, physics_dt=0.004)
    try:
        assert env.unwrapped.config["physics_dt"] == 0.004
    finally:
        env.close()


def test_a_rover_file_with_a_bad_physics_step_names_it():
    from wtim_gym.config import load_yaml
    from wtim_gym.sim.rover_config import rover_config_from_mapping

    data = dict(load_yaml(ROOT / "configs" / "rovers" / "mer.yaml"))
    data["physics_dt"] = 0.5
    with pytest.raises(ValueError, match="physics_dt"):
        rover_config_from_mapping(data, src="mer")


@pytest.mark.parametrize("rover", ["mer", "ugv8"])
def test_default_settings_are_valid_for_every_rover(rover):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        env = _make("wtim_gym/TractionControl-v0", rover=rover, control="speed")
        try:
            env.reset(seed=0)
        finally:
            env.close()


@pytest.mark.parametrize("seed", [0, 1])
def test_sinkage_escape_is_a_benchmark_at_the_defaults(seed):
    """The task's calibration (docs/environments.md, converged in the physics step): full
    throttle digs in and never leaves its holes; the slip-limiting controller drives out in
    about 5 s."""
    from agents.heuristics import make_policy
    from agents.rollout import run_episode

    env = _make("wtim_gym/SinkageEscape-v0")
    try:
        slip = run_episode(env, make_policy("slip", env), seed=seed)
        assert slip["success"] and slip["time"] < 10.0, slip
        naive = run_episode(env, make_policy("naive", env), seed=seed)
        assert not naive["success"] and naive["distance_made_good"] < 0.5, naive
        assert naive["peak_sinkage"] > 2.0 * slip["peak_sinkage"]  # it dug in
    finally:
        env.close()


def test_slope_traversal_slip_control_saves_energy_at_the_defaults():
    """SlopeTraversal's calibration: both reach the goal, the slip controller at less energy per
    metre than full throttle (199 vs 222 J/m over seeds 0..9)."""
    from agents.heuristics import make_policy
    from agents.rollout import run_episode

    env = _make("wtim_gym/SlopeTraversal-v0")
    try:
        slip = run_episode(env, make_policy("slip", env), seed=0)
        naive = run_episode(env, make_policy("naive", env), seed=0)
        assert slip["success"] and naive["success"]
        assert slip["energy_per_metre"] < 0.95 * naive["energy_per_metre"], (slip, naive)
    finally:
        env.close()


def _path_in_distance(env: gym.Env, command: float, distance: float, seed: int = 0):
    """Constant speed command until ``distance`` m made good: (time [s], distance [m], mean slip,
    largest sinkage [m]) per env step."""
    from agents.heuristics import ConstantPolicy

    pol = ConstantPolicy(env, command)
    obs, info = env.reset(seed=seed)
    rows = []
    dt = 1.0 / env.unwrapped.config["control_rate"]
    while not rows or rows[-1][1] < distance:
        obs, _, term, trunc, info = env.step(pol(obs, info))
        rows.append((len(rows) * dt + dt, info["distance_made_good"],
                     float(np.mean(info["slip"])), float(np.max(info["sinkage"]))))
        assert not (term or trunc), info
    return np.array(rows)


def test_mer_in_the_trap_traces_the_same_path_at_any_wheel_speed():
    """Why no constant command frees MER where full throttle fails (docs/environments.md): the
    soil model is rate-independent and MER's 1500:1 speed-looped wheels turn at the command
    whatever the load, so at half the command MER takes twice the time along the same path:
    the same slip and sinkage at each distance made good. Measured (shortened trap, Mars, seed
    0, MER's default 2.5 ms), commands 1 / 0.5: slip 0.070 / 0.069, 0.062 / 0.066, 0.068 /
    0.067 and sinkage 36.3 / 35.6, 36.7 / 36.3, 36.3 / 36.1 mm at 0.1, 0.2, 0.3 m (at 5 ms the
    same to 0.001 and 0.2 mm). The Husky's torque-limited wheels
    are the contrast that makes its task: at 5 cm made good full throttle has spun up to slip
    0.82 and sunk 94 mm, half throttle 0.31 and 58 mm."""
    env = _make("wtim_gym/SinkageEscape-v0", rover="mer", trap_length=1.5, exit_grade=0.5,
                exit_margin=0.3, gravity=3.721, max_episode_steps=1000)
    try:
        full = _path_in_distance(env, 1.0, 0.3)
        half = _path_in_distance(env, 0.5, 0.3)
    finally:
        env.close()
    assert full[-1, 3] > 0.03  # it is in the trap, 3 cm deep
    for d in (0.1, 0.2, 0.3):
        at = [np.interp(d, p[:, 1], p[:, k]) for p in (full, half) for k in (0, 2, 3)]
        t_full, s_full, z_full, t_half, s_half, z_half = at
        assert t_half / t_full == pytest.approx(2.0, rel=0.05), (d, at)
        assert s_half == pytest.approx(s_full, abs=0.01), (d, at)
        assert z_half == pytest.approx(z_full, abs=1.5e-3), (d, at)
    env = _make("wtim_gym/SinkageEscape-v0", max_episode_steps=1000)
    try:
        full = _path_in_distance(env, 1.0, 0.05)
        half = _path_in_distance(env, 0.5, 0.05)
    finally:
        env.close()
    assert full[-1, 2] > 2.0 * half[-1, 2] and full[-1, 3] > half[-1, 3] + 0.02, (full, half)
