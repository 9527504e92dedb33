"""Baselines tooling: PPO configs parse (and rl_zoo3 accepts them), a PPO smoke run learns,
saves, reloads and evaluates deterministically, evaluate.py and power_report.py write their
files. Short episodes (``max_episode_steps``) keep the whole module well under a minute."""

from __future__ import annotations

import inspect
import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PPO_CONFIGS = sorted((ROOT / "configs" / "ppo").glob("*.yaml"))
SAC_CONFIGS = sorted((ROOT / "configs" / "sac").glob("*.yaml"))
SHORT = {"max_episode_steps": 25}


def test_ppo_configs_exist_for_the_benchmarks():
    names = {p.stem for p in PPO_CONFIGS}
    assert {"sinkage_escape", "slope_traversal"} <= names


@pytest.mark.parametrize("path", PPO_CONFIGS, ids=lambda p: p.stem)
def test_ppo_config_parses(path):
    import yaml

    from wtim_gym.envs import ENVS

    data = yaml.safe_load(path.read_text())
    assert isinstance(data, dict) and len(data) == 1
    (env_id, hp), = data.items()
    assert env_id in ENVS, f"{path.name}: top-level key must be a registered env id"
    assert {"n_envs", "n_timesteps", "policy", "normalize"} <= set(hp)
    pytest.importorskip("torch")
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from agents.train import load_hyperparams, preprocess_hyperparams

    proc = preprocess_hyperparams(load_hyperparams(path, env_id))
    assert proc["n_timesteps"] > 0 and proc["n_envs"] >= 1
    assert isinstance(proc["ppo"]["policy_kwargs"], dict)
    ppo_args = set(inspect.signature(PPO.__init__).parameters)
    unknown = set(proc["ppo"]) - ppo_args
    assert not unknown, f"{path.name}: not PPO arguments: {unknown}"


@pytest.mark.parametrize("path", PPO_CONFIGS, ids=lambda p: p.stem)
def test_rl_zoo3_accepts_ppo_config(path, tmp_path):
    pytest.importorskip("rl_zoo3")
    import argparse

    import yaml
    from rl_zoo3.exp_manager import ExperimentManager
    from stable_baselines3 import PPO

    import wtim_gym  # noqa: F401

    (env_id,) = yaml.safe_load(path.read_text())
    em = ExperimentManager(argparse.Namespace(), "ppo", env_id, str(tmp_path), config=str(path),
                           verbose=0)
    hp, _ = em.read_hyperparameters()
    hp, *_ = em._preprocess_hyperparams(hp)
    assert set(hp) <= set(inspect.signature(PPO.__init__).parameters)


# ---------------------------------------------------------------------------------- PPO smoke
@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    pytest.importorskip("torch")
    pytest.importorskip("stable_baselines3")
    from agents.train import load_hyperparams, train

    out = tmp_path_factory.mktemp("ppo_smoke")
    env_id = "wtim_gym/SlopeTraversal-v0"
    hp = load_hyperparams(ROOT / "configs" / "ppo" / "slope_traversal.yaml", env_id)
    hp.update(n_steps=128, batch_size=64, n_epochs=2,
              env_kwargs={**SHORT, "slope_deg": 12.0})
    summary = train(env_id, hp, out, seed=0, total_timesteps=1024, n_envs=2, eval_freq=512,
                    eval_episodes=1, checkpoint_freq=256, progress_bar=False)
    return env_id, out, summary, hp["env_kwargs"]


def test_ppo_smoke_trains_and_saves(smoke_run):
    _, out, summary, _ = smoke_run
    assert summary["timesteps"] >= 1024
    for f in ("final_model.zip", "vecnormalize.pkl", "best_model.zip", "config.json",
              "train_summary.json", "eval/evaluations.json"):
        assert (out / f).is_file(), f
    assert list((out / "checkpoints").glob("*.zip"))
    assert list((out / "tb").rglob("events.out.tfevents.*"))
    mon = sorted((out / "monitor").glob("*.monitor.csv"))
    assert len(mon) == 2
    assert "is_success" in mon[0].read_text().splitlines()[1]
    ev = json.loads((out / "eval" / "evaluations.json").read_text())
    assert len(ev) >= 2 and {"success_rate", "energy_per_metre_all"} <= set(ev[0])
    # the wall time's breakdown adds up, and the periodic evaluations are in it
    parts = summary["wall_time_breakdown_s"]
    assert sum(parts.values()) == pytest.approx(summary["wall_time_s"], rel=1e-9)
    assert all(v >= 0.0 for v in parts.values()) and parts["evaluations"] > 0.0
    assert summary["vec_env_step_timings"] is None  # DummyVecEnv


def test_ppo_reload_is_deterministic(smoke_run):
    from agents.evaluate import SB3Policy, evaluate_policy, make_env

    env_id, out, _, env_kwargs = smoke_run
    env = make_env(env_id, env_kwargs)
    seeds = [7, 8]
    a = evaluate_policy(env, SB3Policy.load(out / "final_model.zip"), seeds, record=False)
    b = evaluate_policy(env, SB3Policy.load(out / "final_model.zip"), seeds, record=False)
    env.close()
    ra = [e["return"] for e in a["episodes"]]
    assert ra == [e["return"] for e in b["episodes"]]
    assert [e["energy"] for e in a["episodes"]] == [e["energy"] for e in b["episodes"]]
    assert all(np.isfinite(ra))


def test_learning_curve_plot(smoke_run, tmp_path):
    from agents.evaluate import load_learning_curves, plot_learning_curves

    _, out, _, _ = smoke_run
    c = load_learning_curves(out)
    assert len(c["timesteps"]) == len(c["return"]) > 0
    assert np.all(np.diff(c["timesteps"]) > 0)
    p = plot_learning_curves([out], tmp_path / "lc.png")
    assert p.stat().st_size > 1000


# ---------------------------------------------------------------------------------- evaluate
def test_evaluate_cli_heuristics(tmp_path):
    from agents import evaluate

    rc = evaluate.main(["--env", "wtim_gym/SinkageEscape-v0", "--policy", "random",
                        "--policy", "open_loop", "--policy", "heuristic:slip", "--episodes", "2",
                        "--seed", "3", "--env-kwargs", json.dumps(SHORT), "--out",
                        str(tmp_path), "--quiet"])
    assert rc == 0
    data = json.loads((tmp_path / "results.json").read_text())
    assert set(data["controllers"]) == {"random", "open_loop", "heuristic:slip"}
    for res in data["controllers"].values():
        s = res["summary"]
        assert s["episodes"] == 2 and 0.0 <= s["success_rate"] <= 1.0
        for k in ("energy", "mean_slip", "peak_slip", "peak_sinkage", "peak_current"):
            assert s[k] is not None and s[k] >= 0.0, k
        assert [e["seed"] for e in res["episodes"]] == [3, 4]
    md = (tmp_path / "results.md").read_text()
    assert "| heuristic:slip |" in md and "E/m" in md
    assert (tmp_path / "traces.png").stat().st_size > 1000


def test_evaluate_same_seed_same_episode():
    from agents.evaluate import RandomPolicy, make_env, run_episode

    env = make_env("wtim_gym/SinkageEscape-v0", SHORT)
    pol = RandomPolicy(env.action_space)
    a = run_episode(env, pol, 11)
    b = run_episode(env, pol, 11)
    env.close()
    assert a["return"] == b["return"] and a["trace"]["power"] == b["trace"]["power"]


# ---------------------------------------------------------------------------------- power report
def test_power_report_writes_files(tmp_path):
    from agents import power_report

    rc = power_report.main(["--env", "wtim_gym/SlopeTraversal-v0", "--policy", "heuristic:slip",
                            "--env-kwargs", json.dumps({**SHORT, "slope_deg": 12.0}),
                            "--seed", "0", "--out", str(tmp_path)])
    assert rc == 0
    for f in ("power_report.md", "power_report.json", "power_timeseries.png",
              "operating_points.png"):
        assert (tmp_path / f).is_file(), f
    d = json.loads((tmp_path / "power_report.json").read_text())
    ep = d["episodes"][0]
    n_motors = len(ep["motors"])
    assert n_motors == len(d["timeseries"][0]["current"][0])
    assert ep["energy"] > 0 and ep["peak_current"] > 0
    assert ep["rms_current"] <= ep["peak_current"] + 1e-12
    # the envelope at stall is the current-limit torque (driving side)
    env = d["envelope"]
    i0 = int(np.argmin(np.abs(np.asarray(env["wheel_speed"]) - 0.05)))
    assert env["torque_max"][i0] == pytest.approx(d["motor"]["current_limit_torque_wheel"],
                                                  rel=0.05)
    # the motors' drawn powers add up to the propulsion bus power without regeneration
    ts = d["timeseries"][0]
    drawn = np.sum(np.maximum(ts["power"], 0.0), axis=1)
    assert np.allclose(drawn, ts["bus_power"], rtol=1e-9, atol=1e-9)
    counts = np.asarray(d["operating_point_histogram"]["counts"])
    assert counts.sum() == n_motors * ep["steps"]


# ---------------------------------------------------------------------------------- pretrained
PRETRAINED = sorted((ROOT / "agents" / "pretrained").glob("*.zip"))


@pytest.mark.parametrize("path", PRETRAINED, ids=lambda p: p.stem)
def test_pretrained_model_loads_and_acts(path):
    """Each shipped model loads with its VecNormalize statistics (the documented command) and
    drives its env deterministically, for 25 steps or to the goal (SlopeTraversal-v2's model
    arrives in 24 steps of 0.4 s)."""
    pytest.importorskip("stable_baselines3")
    from agents.evaluate import SB3Policy, make_env, make_policy, run_episode

    meta = json.loads(path.with_suffix(".json").read_text())
    assert path.with_name(path.stem + "_vecnormalize.pkl").is_file()
    assert SB3Policy.load(path).normalize_obs is not None
    env = make_env(meta["env_id"], {**meta.get("env_kwargs", {}), **SHORT})
    pol = make_policy(str(path), env)  # the documented spec: wrapper from <stem>_config.json
    a = run_episode(env, pol, 1000, record=False)
    b = run_episode(env, pol, 1000, record=False)
    env.close()
    assert a["steps"] == SHORT["max_episode_steps"] or a["success"]
    assert a["return"] == b["return"]
    assert a["distance_made_good"] > 0.05  # it drives towards the goal from the first second


def test_heuristics_cli_keeps_every_set_override(monkeypatch):
    """`--set a=1 --set b=2` passes both overrides (a repeated flag used to replace the first)."""
    from agents import heuristics

    seen = {}

    def fake_evaluate(env_id, policy, episodes, seed, env_kwargs, policy_kwargs):
        seen.update(env_kwargs=env_kwargs, policy_kwargs=policy_kwargs)
        return {}

    monkeypatch.setattr(heuristics, "evaluate", fake_evaluate)
    heuristics.main(["--set", "physics_dt=0.0025", "--set", "control=torque",
                     "observation=privileged", "--param", "cruise=0.5", "--param",
                     "slip_target=0.2", "--json"])
    assert seen["env_kwargs"] == {"physics_dt": 0.0025, "control": "torque",
                                  "observation": "privileged"}
    assert seen["policy_kwargs"] == {"cruise": 0.5, "slip_target": 0.2}


def test_switchback_policy_zigzags_to_the_goal_and_costs_more_when_skid_steered():
    """The switchback heuristic leaves the fall line (legs at 30 deg), still reaches the goal,
    and on a mild slope the skid-steer Husky pays for the longer path and the turns (1252 vs
    937 J at 4 deg, seed 0; docs/environments.md has 8-14 deg)."""
    import gymnasium as gym

    import wtim_gym  # noqa: F401
    from agents.heuristics import make_policy
    from agents.rollout import run_episode

    env = gym.make("wtim_gym/SlopeTraversal-v0", slope_deg=4.0, terrain_size=[16.0, 12.0],
                   max_episode_steps=1200)
    try:
        pol = make_policy("switchback", env, leg=1.5)
        obs, info = env.reset(seed=0)
        pol.reset()
        ys = []
        while True:
            obs, _, term, trunc, info = env.step(pol(obs, info))
            ys.append(env.unwrapped.sim.base_position()[1])
            if term or trunc:
                break
        assert info["is_success"] and min(ys) < -0.3, (info["is_success"], min(ys), max(ys))
        straight = run_episode(env, make_policy("slip", env), seed=0)
        assert straight["success"] and info["episode_energy"] > 1.1 * straight["energy"]
    finally:
        env.close()
    with pytest.raises(ValueError, match="angle"):
        make_policy("switchback", env, angle=2.0)
    with pytest.raises(ValueError, match="leg"):
        make_policy("switchback", env, leg=0.0)


def test_a_hyperparameter_file_that_gives_a_key_twice_is_refused(tmp_path):
    """rl_zoo3-format files are read by wtim_gym.config.load_yaml: a duplicate key (PyYAML
    keeps the last one silently) is a ValueError naming the key and its lines."""
    from agents.train import load_hyperparams

    path = tmp_path / "dup.yaml"
    path.write_text("wtim_gym/SinkageEscape-v0:\n  n_timesteps: 1000\n  n_timesteps: 2000\n")
    with pytest.raises(ValueError, match=r"duplicate key 'n_timesteps' \(lines 2 and 3\)"):
        load_hyperparams(path, "wtim_gym/SinkageEscape-v0")
    path.write_text("- a list\n")
    with pytest.raises(ValueError, match="mapping"):
        load_hyperparams(path, "wtim_gym/SinkageEscape-v0")


# ---------------------------------------------------------------------------------- SAC
@pytest.mark.parametrize("path", SAC_CONFIGS, ids=lambda p: p.stem)
def test_sac_config_parses_and_rl_zoo3_accepts_it(path, tmp_path):
    pytest.importorskip("stable_baselines3")
    import yaml
    from stable_baselines3 import SAC

    from agents.train import load_hyperparams, preprocess_hyperparams
    from wtim_gym.envs import ENVS

    (env_id,) = yaml.safe_load(path.read_text())
    assert env_id in ENVS
    proc = preprocess_hyperparams(load_hyperparams(path, env_id))
    assert not set(proc["ppo"]) - set(inspect.signature(SAC.__init__).parameters)
    pytest.importorskip("rl_zoo3")
    import argparse

    from rl_zoo3.exp_manager import ExperimentManager

    import wtim_gym  # noqa: F401

    em = ExperimentManager(argparse.Namespace(), "sac", env_id, str(tmp_path), config=str(path),
                           verbose=0)
    hp, _ = em.read_hyperparameters()
    hp, *_ = em._preprocess_hyperparams(hp)
    assert set(hp) <= set(inspect.signature(SAC.__init__).parameters)


def test_sac_smoke_trains_and_evaluates_as_sac(tmp_path):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import SAC

    from agents.evaluate import SB3Policy, evaluate_policy, make_env, parse_policy_spec
    from agents.train import load_hyperparams, train

    env_id = "wtim_gym/SinkageEscape-v1"
    hp = load_hyperparams(ROOT / "configs" / "sac" / "sinkage_escape_v1.yaml", env_id)
    hp.update(learning_starts=100, buffer_size=2000, env_kwargs=SHORT)
    summary = train(env_id, hp, tmp_path, seed=0, total_timesteps=400, n_envs=2, eval_freq=0,
                    checkpoint_freq=0, progress_bar=False, algo="sac")
    assert summary["algo"] == "sac" and summary["timesteps"] >= 400
    model = tmp_path / "final_model.zip"
    pol = SB3Policy.load(model)
    assert isinstance(pol.model, SAC)
    assert parse_policy_spec(str(model))[0] == f"sac:{tmp_path.name}/final_model"
    env = make_env(env_id, SHORT)
    try:
        a = evaluate_policy(env, pol, [2000], record=False)["episodes"][0]
        b = evaluate_policy(env, SB3Policy.load(model), [2000], record=False)["episodes"][0]
    finally:
        env.close()
    assert a["return"] == b["return"]  # deterministic actions


def test_train_refuses_an_unknown_algorithm(tmp_path):
    from agents.train import train

    with pytest.raises(ValueError, match="algo = 'dqn' is invalid"):
        train("wtim_gym/SinkageEscape-v1", {"n_timesteps": 10}, tmp_path, algo="dqn")


@pytest.mark.parametrize("path", [p for p in PRETRAINED if "first_episodes" in json.loads(
    p.with_suffix(".json").read_text()).get("evaluation_100", {})], ids=lambda p: p.stem)
def test_pretrained_model_reproduces_its_recorded_episodes(path):
    """A shipped model run as its .json says (``agents.evaluate``, deterministic, the protocol's
    seeds) reaches the recorded outcome on each of the first five protocol seeds, and the mean
    return of the five agrees with the recorded one to 5 %.

    Why the mean and not each episode: under a 1e-12 start perturbation (docs/benchmark.md,
    ``agents.perturbation``) TractionControl-v1's model moves one episode's return by up to
    2.2 (10 %), the mean of five by at most 0.5 (2 %); SinkageEscape-v1's by 0.4 and 0.07,
    SlopeTraversal-v1's by 0.02 and 0.002. No outcome of these five seeds flipped in any
    perturbed variant."""
    pytest.importorskip("stable_baselines3")
    from agents.evaluate import make_env, make_policy, run_episode

    meta = json.loads(path.with_suffix(".json").read_text())
    env = make_env(meta["env_id"], meta.get("env_kwargs", {}))
    pol = make_policy(str(path), env)
    try:
        recs = meta["evaluation_100"]["first_episodes"][:5]
        got = [run_episode(env, pol, rec["seed"], record=False) for rec in recs]
        assert [g["success"] for g in got] == [r["success"] for r in recs]
        mean_got = float(np.mean([g["return"] for g in got]))
        mean_rec = float(np.mean([r["return"] for r in recs]))
        assert mean_got == pytest.approx(mean_rec, rel=0.05, abs=0.5), (got, recs)
    finally:
        env.close()


def test_a_model_trained_on_another_observation_is_refused_naming_it(tmp_path):
    """A model whose training config has env_kwargs observation="terrain" is refused on an env
    made without it (SB3 would only report a shape); reward weights may differ."""
    pytest.importorskip("stable_baselines3")
    import shutil

    from agents.evaluate import SB3Policy, make_env, wrap_trained

    model = tmp_path / "final_model.zip"
    shutil.copy(ROOT / "agents" / "pretrained" / "ppo_slope_traversal_v1.zip", model)
    cfg = {"hyperparams": {"env_kwargs": {"observation": "terrain",
                                          "reward": {"w_energy": 4.0}}}}
    (tmp_path / "config.json").write_text(json.dumps(cfg))
    env = make_env("wtim_gym/SlopeTraversal-v1", {})
    try:
        with pytest.raises(ValueError, match=r"observation='terrain' \(this env: "
                                             r"'proprioceptive'\).*--env-kwargs"):
            wrap_trained(SB3Policy.load(model), model, env)
        cfg["hyperparams"]["env_kwargs"].pop("observation")
        (tmp_path / "config.json").write_text(json.dumps(cfg))
        wrap_trained(SB3Policy.load(model), model, env)  # the reward alone: accepted
        # a policy's action lasts one control period: another control rate is refused too
        cfg["hyperparams"]["env_kwargs"]["control_rate"] = 10.0
        (tmp_path / "config.json").write_text(json.dumps(cfg))
        with pytest.raises(ValueError, match=r"control_rate=10\.0 \(this env: 20\.0\)"):
            wrap_trained(SB3Policy.load(model), model, env)
    finally:
        env.close()


def test_a_model_trained_at_the_default_rate_of_another_version_is_refused():
    """The settings a model was trained with include its training env's defaults: the
    HillsideTraversal-v1 model (2.5 Hz, v1's default, not in its env_kwargs) is refused on v0
    (10 Hz), naming control_rate, and accepted on v0 made at 2.5 Hz."""
    pytest.importorskip("stable_baselines3")
    from agents.evaluate import make_env, make_policy, trained_interface

    path = ROOT / "agents" / "pretrained" / "ppo_hillside_traversal_v1.zip"
    cfg = json.loads(path.with_name(path.stem + "_config.json").read_text())
    got = trained_interface(cfg)
    assert got["control_rate"] == 2.5 and got["observation"] == "terrain"
    assert got["drive_interface"] == "twist" and got["rover"] == "husky"
    v0 = make_env("wtim_gym/HillsideTraversal-v0", {"observation": "terrain"})
    ok = make_env("wtim_gym/HillsideTraversal-v0", {"observation": "terrain",
                                                    "control_rate": 2.5})
    try:
        with pytest.raises(ValueError, match=r"control_rate=2\.5 \(this env: 10\.0\).*"
                                             r"--env-kwargs '\{\"control_rate\": 2\.5\}'"):
            make_policy(str(path), v0)
        make_policy(str(path), ok)
    finally:
        v0.close()
        ok.close()


def test_a_partial_terrain_observation_setting_matches_the_env_that_merges_it(tmp_path):
    """A training config's ``terrain_observation`` names only the settings it changed; the env
    merges them into its defaults. The same settings are accepted, another value is refused."""
    pytest.importorskip("stable_baselines3")
    import shutil

    from agents.evaluate import SB3Policy, make_env, wrap_trained

    model = tmp_path / "final_model.zip"
    shutil.copy(ROOT / "agents" / "pretrained" / "ppo_slope_traversal_v1.zip", model)
    wide = {"observation": "terrain", "terrain_observation": {"cells": 9, "spacing": 1.0}}
    cfg = {"hyperparams": {"env_kwargs": wide}}
    (tmp_path / "config.json").write_text(json.dumps(cfg))
    env = make_env("wtim_gym/SlopeTraversal-v1", wide)
    other = make_env("wtim_gym/SlopeTraversal-v1", {"observation": "terrain"})
    try:
        assert env.unwrapped.config["terrain_observation"]["height_noise"] == 0.0  # merged
        wrap_trained(SB3Policy.load(model), model, env)
        with pytest.raises(ValueError, match=r"terrain_observation=.*'spacing': 1\.0.*"
                                             r"this env: .*'spacing': 0\.5"):
            wrap_trained(SB3Policy.load(model), model, other)
    finally:
        env.close()
        other.close()
