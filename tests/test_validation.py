"""Regression tests of issue 16's validation gaps (D1-D7 and the minor items).

Every environment/config key is checked at ``gym.make`` (a ValueError naming the key and what it
accepts; booleans are not numbers; soil names resolved there), the core checks ``tol`` and the
slip edge of ``steady_state``, index lists are not truncated, duplicate YAML keys are refused and
a non-finite physics state ends the episode with ``info["diverged"]`` instead of being masked.
"""

from __future__ import annotations

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the environments)
from wtim_gym import validation
from wtim_gym.config import ConfigNotFoundError, DuplicateKeyError, load_soil, load_yaml
from wtim_gym.sim.simulation import SimulationError
from wtim_gym.terramechanics import (
    ModelOptions,
    Soil,
    Wheel,
    steady_state,
    wheel_forces,
    wheel_forces_batch,
)

SE = "wtim_gym/SinkageEscape-v0"
ST = "wtim_gym/SlopeTraversal-v0"
TC = "wtim_gym/TractionControl-v0"
SEI = "wtim_gym/SinkageEscapeInching-v0"
ENV_IDS = [SE, ST, TC, SEI]


def _make(env_id, **kwargs):
    return gym.make(env_id, disable_env_checker=True, **kwargs)


def _raises_naming(key: str, env_id: str = SE, exc=ValueError, **kwargs):
    """gym.make(env_id, **kwargs) raises ``exc`` whose message names ``key`` (as a word)."""
    with pytest.raises(exc) as info:
        _make(env_id, **kwargs).close()
    assert re.search(rf"(?<!\w){re.escape(key)}(?!\w)", str(info.value)), str(info.value)
    return str(info.value)


# ------------------------------------------------------------------------------- the helper
def test_one_helper_rejects_bools_and_names_the_key():
    for check in (lambda v: validation.check_real(v, "k", 0, 10),
                  lambda v: validation.check_int(v, "k", 0, 10)):
        for bad in (True, False, np.bool_(True), math.nan, "3", None, [1]):
            with pytest.raises(ValueError, match=r"^k = .* is invalid: must be "):
                check(bad)
    assert validation.check_real(np.float32(2.5), "k", 0, 10) == 2.5
    assert validation.check_int(np.int64(3), "k", 0, 10) == 3
    assert validation.check_bool(np.bool_(False), "k") is False
    with pytest.raises(ValueError, match=r"^k = 'false' is invalid: must be True or False"):
        validation.check_bool("false", "k")
    with pytest.raises(ValueError, match=r"^k = 'x' is invalid: must be one of 'a', 'b'"):
        validation.check_choice("x", "k", ("a", "b"))
    with pytest.raises(ValueError, match=r"^k = \[1\] is invalid: must be a mapping"):
        validation.check_mapping([1], "k")


def test_the_four_old_helpers_are_the_one_helper():
    """config_checks.check_real, rover_config._num, motor._check and config._number reject a
    bool and word the error the same way."""
    from wtim_gym import config
    from wtim_gym.envs import config_checks
    from wtim_gym.sim import motor, rover_config

    calls = [lambda v: config_checks.check_real({"k": v}, "k"),
             lambda v: rover_config._num(v, "k"),
             lambda v: motor._check("k", v, 0.0, math.inf),
             lambda v: config._number(v, "k", "")]
    for call in calls:
        with pytest.raises(ValueError, match=r"k'? = True is invalid: must be a"):
            call(True)
    # the YAML layers still read numeric text (PyYAML's 1.5e3), the env layer does not
    assert rover_config._num("1.5e3", "k") == 1500.0
    assert config._number("1.5e3", "k", "") == 1500.0
    with pytest.raises(ValueError, match="k = '1.5e3' is invalid"):
        config_checks.check_real({"k": "1.5e3"}, "k")


# ------------------------------------------------------------------------------------- D1
@pytest.mark.parametrize("value", ["false", "no", "", math.nan, [1], [], 0, 1, 0.0, None])
def test_d1_domain_randomization_must_be_a_bool(value):
    msg = _raises_naming("domain_randomization", observation="privileged",
                         domain_randomization=value)
    assert "must be True or False" in msg


def test_d1_no_randomisation_gives_the_same_soil_on_every_seed():
    env = _make(SE, observation="privileged", domain_randomization=np.bool_(False))
    try:
        soil = env.unwrapped.obs_index()["soil"]
        first = [env.reset(seed=s)[0][soil] for s in (0, 1)]
        assert np.array_equal(first[0], first[1])
    finally:
        env.close()


# ------------------------------------------------------------------------------------- D2
@pytest.mark.parametrize("key", ["control_rate", "gravity", "slip_sinkage_length", "trap_n1",
                                 "exit_grade", "trap_length", "physics_dt", "exit_margin",
                                 "start_sinkage", "tip_angle", "settle_time", "render_width",
                                 "terrain_spacing"])
@pytest.mark.parametrize("value", [True, False])
def test_d2_booleans_are_not_numbers(key, value):
    _raises_naming(key, **{key: value})


def test_d2_control_rate_true_is_not_1_hz():
    msg = _raises_naming("control_rate", control_rate=True)
    assert msg.startswith("control_rate = True Hz is invalid: must be a real number in [1, 100]")


@pytest.mark.parametrize("key, value", [("reward", {"w_energy": True}),
                                        ("memory", {"dig_rate": True}),
                                        ("memory", {"compaction": 1}),
                                        ("dr_ranges", {"c": [True, 1.2]}),
                                        ("terrain_size", [True, 6.0])])
def test_d2_booleans_in_nested_keys(key, value):
    leaf = next(iter(value)) if isinstance(value, dict) else key
    _raises_naming(leaf, **{key: value})


def _numeric_keys(cfg: dict, prefix: str = ""):
    for k, v in cfg.items():
        if isinstance(v, dict):
            yield from _numeric_keys(v, f"{prefix}{k}.")
        elif isinstance(v, int | float) and not isinstance(v, bool):
            yield f"{prefix}{k}"


def _nested(key: str, value):
    *path, last = key.split(".")
    out = {last: value}
    for part in reversed(path):
        out = {part: out}
    return out


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_d2_every_numeric_key_refuses_true_at_make(env_id):
    env = _make(env_id)
    cfg = env.unwrapped.config
    env.close()
    keys = list(_numeric_keys(cfg))
    assert len(keys) >= 20
    for key in keys:
        _raises_naming(key.split(".")[-1], env_id, **_nested(key, True))


# ------------------------------------------------------------------------------------- D3
WRONG = [None, 3, ["husky"], True]


@pytest.mark.parametrize("value", WRONG)
def test_d3_rover_of_a_wrong_type(value):
    msg = _raises_naming("rover", rover=value)
    assert "rover name of configs/rovers" in msg


@pytest.mark.parametrize("env_id, key", [(SE, "trap_soil"), (SE, "firm_soil"), (ST, "soil"),
                                         (SEI, "trap_soil")])
@pytest.mark.parametrize("value", WRONG)
def test_d3_soil_of_a_wrong_type(env_id, key, value):
    msg = _raises_naming(key, env_id, **{key: value})
    assert "soil name of configs/soils" in msg


@pytest.mark.parametrize("key, value", [
    ("reward", None), ("reward", [1.0]), ("dr_ranges", [1, 2]), ("dr_ranges", "c"),
    ("soil_options", "x"), ("soil_options", None), ("memory", "x"), ("memory", None),
    ("memory", [1])])
def test_d3_mappings_of_a_wrong_type(key, value):
    msg = _raises_naming(key, **{key: value})
    assert "must be a mapping" in msg


def test_d3_unknown_soil_option_names_the_key_not_model_options_init():
    msg = _raises_naming("soil_options.bogus", soil_options={"bogus": 1})
    assert "__init__" not in msg and "valid: a0" in msg
    msg = _raises_naming("soil_options", soil_options={"n_theta": True})
    assert "ModelOptions.n_theta" in msg


@pytest.mark.parametrize("value", [[1, 2, 3], ["wong_lete_sand", None], [True]])
def test_d3_soils_of_a_wrong_type(value):
    bad = next(i for i, v in enumerate(value) if not isinstance(v, str))
    _raises_naming(f"soils[{bad}]", TC, soils=value)


def test_d3_memory_is_checked_at_make_not_at_reset():
    _raises_naming("memory", memory={"dig_rate": -1.0})  # SoilMemory's range, at make


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_d3_every_key_refuses_an_object_at_make(env_id):
    """Every top-level key of the config, set to an object of no accepted type, is a
    ValueError naming it at gym.make."""
    env = _make(env_id)
    keys = list(env.unwrapped.config)
    env.close()
    for key in keys:
        _raises_naming(key, env_id, **{key: object()})


@pytest.mark.parametrize("value", [5, ["a"], True])
def test_d3_config_of_a_wrong_type(value):
    _raises_naming("config", config=value)


# ------------------------------------------------------------------------------------- D4
@pytest.mark.parametrize("env_id, key", [(SE, "firm_soil"), (SE, "trap_soil"), (ST, "soil"),
                                         (SEI, "firm_soil")])
def test_d4_unknown_soil_names_fail_at_make(env_id, key):
    msg = _raises_naming(key, env_id, exc=ConfigNotFoundError, **{key: "bogus"})
    assert "no soil named 'bogus'; available:" in msg


def test_d4_unknown_soil_in_a_list_fails_at_make():
    msg = _raises_naming("soils[1]", TC, exc=ConfigNotFoundError,
                         soils=["wong_lete_sand", "bogus"])
    assert "no soil named 'bogus'" in msg


def test_d4_soils_are_checked_against_soil_options_at_make():
    msg = _raises_naming("firm_soil", soil_options={"shear_law": "wong"})
    assert "Kw" in msg and "shear_law=wong" in msg


def test_d4_a_soil_path_and_a_soil_object_are_accepted(tmp_path):
    from wtim_gym.config import config_dir

    path = config_dir() / "soils" / "lunar_nominal.yaml"
    env = _make(SE, trap_soil=path, firm_soil=load_soil("wong_lete_sand"))
    env.close()


# ------------------------------------------------------------------------------------- D5
SOIL = Soil(c=800.0, phi=0.5, n=1.0, kc=1370.0, kphi=814e3, K=0.025)
WHEEL = Wheel(0.1, 0.1)


def _batch(**kw):
    n = 2
    return wheel_forces_batch([SOIL, SOIL.replace(c=0.0)], [WHEEL, Wheel(0.12, 0.1)],
                              np.full(n, 0.01), np.tile([0.1, 0.0, 0.0], (n, 1)),
                              np.tile([0.0, 1.5, 0.0], (n, 1)), **kw)


@pytest.mark.parametrize("key", ["soil_index", "wheel_index"])
@pytest.mark.parametrize("value", [[1.9, 0.5], [1.0, 0.0], np.array([1.0, 0.0]),
                                   [True, False]])
def test_d5_index_lists_of_floats_or_bools_are_refused_not_truncated(key, value):
    other = "wheel_index" if key == "soil_index" else "soil_index"
    with pytest.raises(ValueError, match=rf"{key.split('_')[0]} index must be an integer array"):
        _batch(**{key: value, other: [0, 1]})


def test_d5_integer_index_lists_and_arrays_agree():
    a = _batch(soil_index=[1, 0], wheel_index=[0, 1])
    b = _batch(soil_index=np.array([1, 0], dtype=np.int32),
               wheel_index=np.array([0, 1], dtype=np.uint8))
    assert np.array_equal(a.force, b.force)


# ------------------------------------------------------------------------------------- D6
ANISO = dict(Krt=0.8, Kwt=0.02, Krl=0.9, Kwl=0.03)


def test_d6_a_soil_with_only_the_anisotropic_hump_law_is_valid():
    soil = SOIL.replace(**ANISO)
    assert soil.Kw is None and soil.Kr is None
    opts = ModelOptions(shear="anisotropic", shear_law="wong", side_walls=False)
    soil.check(opts)
    f = wheel_forces(soil, WHEEL, 0.01, (0.1, 0.0, 0.0), (0.0, 1.5, 0.0), opts)
    # the isotropic Kr, Kw are not read under the anisotropic law without side walls
    g = wheel_forces(soil.replace(Kr=0.5, Kw=0.007), WHEEL, 0.01, (0.1, 0.0, 0.0),
                     (0.0, 1.5, 0.0), opts)
    assert np.array_equal(f.force, g.force) and np.array_equal(f.torque, g.torque)
    assert f.force[2] > 0.0


def test_d6_with_side_walls_the_message_says_why_kw_is_needed():
    soil = SOIL.replace(**ANISO)
    with pytest.raises(ValueError, match=r"Soil\.Kw.*side walls' shear.*isotropic.*"
                                         r"side_walls=False"):
        wheel_forces(soil, WHEEL, 0.01, (0.1, 0.0, 0.0), (0.0, 1.5, 0.0),
                     ModelOptions(shear="anisotropic", shear_law="wong"))
    with pytest.raises(ValueError, match=r"Soil\.Krt"):  # the anisotropic group is still checked
        SOIL.replace(Krt=0.0, Kwt=0.02)


# ------------------------------------------------------------------------------------- D7
@pytest.mark.parametrize("tol", [math.nan, -1.0, 0.0, math.inf, 1e9, 0.6])
def test_d7_tol_is_validated_by_the_core(tol):
    with pytest.raises(ValueError, match=r"^tol = .* N is invalid: must be finite and in "
                                         r"\(0, 0\.5\] N"):
        steady_state(SOIL, WHEEL, 50.0, 0.3, tol=tol)


def test_d7_tol_in_range_and_the_default():
    r = steady_state(SOIL, WHEEL, 50.0, 0.3, tol=0.5)
    assert abs(r.force[2] - 50.0) <= 0.5
    d = steady_state(SOIL, WHEEL, 50.0, 0.3)
    assert d.sinkage == steady_state(SOIL, WHEEL, 50.0, 0.3, tol=5e-5).sinkage  # 1e-6 * load
    with pytest.raises(ValueError, match=r"steady_state\.tol"):
        steady_state(SOIL, WHEEL, 50.0, 0.3, tol=True)


@pytest.mark.parametrize("slip", [0.9999999, 0.9991, 1.0, 1.5, -1.5, math.nan])
def test_d7_slip_at_the_edge_names_slip_and_its_range(slip):
    with pytest.raises(ValueError, match=r"^slip = .* is invalid: must be in \[-1, 0\.999\]"):
        steady_state(SOIL, WHEEL, 50.0, slip)


def test_d7_slip_just_inside_the_edge_solves():
    r = steady_state(SOIL, WHEEL, 50.0, 0.999)
    assert abs(r.force[2] - 50.0) < 1e-3


# ---------------------------------------------------------------------------------- minor
def test_minor_a_short_terrain_names_terrain_size_and_the_length_it_needs():
    msg = _raises_naming("terrain_size", terrain_size=[6, 12])
    assert msg.startswith("terrain_size = [6, 12] m is invalid") and "= 8 m" in msg
    msg = _raises_naming("exit_margin", exit_margin=100.0)  # the terrain has room: exit_margin
    assert "in [0, 3]" in msg and "terrain_size[0] = 12 m" in msg


def test_minor_duplicate_yaml_keys_are_refused_naming_key_and_file(tmp_path):
    p = tmp_path / "twice.yaml"
    p.write_text("c: 800\nphi_deg: 30\nn: 1\nkc: 1370\nkphi: 814000\nK: 0.025\nc: 900\n")
    with pytest.raises(DuplicateKeyError, match=rf"{re.escape(str(p))}: duplicate key 'c' "
                                                r"\(lines 1 and 7\)"):
        load_soil(p)
    q = tmp_path / "nested.yaml"
    q.write_text("a:\n  b: 1\n  b: 2\n")
    with pytest.raises(ValueError, match="duplicate key 'b'"):
        load_yaml(q)
    m = tmp_path / "merge.yaml"  # a '<<' merge may be overridden: not a duplicate
    m.write_text("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  x: 5\n")
    assert load_yaml(m)["d"] == {"x": 5, "y": 2}


def _diverge_next_step(env, how: str):
    sim = env.unwrapped.sim
    orig = sim.step_and_snapshot

    def step_and_snapshot(n):
        snap = orig(n)
        if how == "raise":
            raise SimulationError("soil model rejected the state; the physics has diverged")
        return snap._replace(body_linear_velocity=(math.nan, 0.0, 0.0))

    sim.step_and_snapshot = step_and_snapshot


@pytest.mark.parametrize("env_id", [TC, SE])
@pytest.mark.parametrize("how", ["nan", "raise"])
def test_minor_a_non_finite_state_is_reported_not_masked(env_id, how):
    env = _make(env_id)
    try:
        _, info = env.reset(seed=0)
        assert info["diverged"] is False
        zero = np.zeros(env.action_space.shape)
        for _ in range(2):
            obs, _, terminated, _, info = env.step(zero)
            assert info["diverged"] is False and not terminated
        _diverge_next_step(env, how)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            obs2, reward, terminated, truncated, info = env.step(zero)
        assert terminated and not truncated and info["diverged"] is True
        assert np.array_equal(obs2, obs)  # the last finite observation, not NaN or zeros
        assert math.isfinite(reward) and not info["is_success"]
        assert all(math.isfinite(v) for k, v in info.items() if k.startswith("reward_"))
        msgs = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
        assert len(msgs) == 1 and "diverged" in msgs[0]
        assert ("'lin_vel'" in msgs[0]) if how == "nan" else ("SimulationError" in msgs[0])
        env.reset(seed=1)  # usable again
        assert env.step(zero)[4]["diverged"] is False
    finally:
        env.close()
