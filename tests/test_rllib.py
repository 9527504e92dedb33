"""Ray RLlib: the env ids train on a local Ray, their metrics arrive, checkpoints restore and act.

Needs the ``rllib`` extra, which pins ``gymnasium==1.2.2``, so it runs in its own venv
(``pip install -e ".[test-rllib]"``; ``.ci/run`` has that step); elsewhere it is skipped.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ray.rllib", reason="needs the rllib extra: pip install -e '.[test-rllib]'")

import gymnasium as gym  # noqa: E402
import ray  # noqa: E402

import wtim_gym  # noqa: E402,F401
from agents.rllib_metrics import WtimMetricsCallback  # noqa: E402
from agents.rllib_policy import RLlibPolicy  # noqa: E402
from agents.rllib_train import build_config, gym_id, load_config, train  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MAIN_ENVS = {"wtim_gym/SinkageEscape-v1": "ppo_sinkage_escape_v1.yaml",
             "wtim_gym/SlopeTraversal-v1": "ppo_slope_traversal_v1.yaml",
             "wtim_gym/TractionControl-v1": "ppo_traction_control_v1.yaml"}
#: two tiny PPO iterations: 40-step episodes, so that each runner ends several in each
TINY = {"env_config": {"max_episode_steps": 40},
        "env_runners": {"num_env_runners": 2, "num_envs_per_env_runner": 1,
                        "rollout_fragment_length": 100},
        "training": {"train_batch_size_per_learner": 200, "minibatch_size": 100,
                     "num_epochs": 1}}


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def tiny_config(env_id: str) -> dict:
    hp = load_config(ROOT / "configs" / "rllib" / MAIN_ENVS[env_id], env_id)
    for key, section in TINY.items():
        hp[key] = {**hp.get(key, {}), **section}
    hp["total_timesteps"], hp["checkpoint_every"] = 400, 0
    return hp


@pytest.mark.parametrize("env_id", sorted(MAIN_ENVS))
def test_ppo_trains_two_iterations_and_its_checkpoint_acts(env_id, local_ray, tmp_path):
    summary = train(env_id, tiny_config(env_id), tmp_path, seed=0, verbose=False)
    assert summary["iterations"] == 2 and summary["env_steps"] >= 400
    final = summary["final"]
    # the env's own metrics arrived from both runners' finished episodes: none reached the
    # goal in 40 steps, so the success rate is exactly 0 and there is no energy per metre
    assert final["episodes"] >= 8
    assert final["wtim_success"] == 0.0
    assert final["wtim_energy_per_metre"] is None
    assert math.isfinite(final["wtim_distance_made_good"])
    assert abs(final["wtim_distance_made_good"]) < 3.0   # 2 s of driving at most
    assert (tmp_path / "progress.csv").read_text().count("\n") == 3
    # the checkpoint restores and acts like the trained module, deterministically
    env = gym.make(env_id)
    obs, _ = env.reset(seed=5)
    policy = RLlibPolicy.load(tmp_path / "checkpoint_final", env.action_space)
    a1, a2 = policy.act(obs), policy.act(obs)
    assert a1.shape == env.action_space.shape and env.action_space.contains(a1)
    np.testing.assert_array_equal(a1, a2)
    obs2, *_ = env.step(a1)
    assert not np.allclose(policy.act(obs2), a1) or np.all(np.abs(a1) == 1.0)
    env.close()


def test_checkpoint_restores_the_trained_weights(local_ray, tmp_path):
    """The restored module gives the trained module's action (Algorithm.get_module)."""
    import torch
    from ray.rllib.core.columns import Columns

    env_id = "wtim_gym/SinkageEscape-v1"
    algo = build_config(env_id, tiny_config(env_id)).build_algo()
    try:
        algo.train()
        algo.save_to_path(str(tmp_path.resolve()))
        module = algo.get_module()
        env = gym.make(env_id)
        obs, _ = env.reset(seed=7)
        with torch.no_grad():
            out = module.forward_inference(
                {Columns.OBS: torch.as_tensor(np.asarray(obs, dtype=np.float32)[None])})
        mean = module.get_inference_action_dist_cls().from_logits(
            out[Columns.ACTION_DIST_INPUTS]).to_deterministic().sample()[0].numpy()
        restored = RLlibPolicy.load(tmp_path, env.action_space).act(obs)
        np.testing.assert_allclose(restored, np.clip(mean, -1.0, 1.0), rtol=0, atol=1e-6)
        env.close()
    finally:
        algo.stop()


def test_agents_evaluate_runs_an_rllib_checkpoint(local_ray, tmp_path):
    from agents.evaluate import make_policy, parse_policy_spec
    from agents.rollout import evaluate_policy

    env_id = "wtim_gym/SinkageEscape-v1"
    train(env_id, tiny_config(env_id), tmp_path / "run", verbose=False)
    spec = f"rllib:{tmp_path / 'run' / 'checkpoint_final'}"
    assert parse_policy_spec(spec) == ("rllib:run/checkpoint_final", spec)
    env = gym.make(env_id)
    result = evaluate_policy(env, make_policy(spec, env), [2000, 2001], progress=False)
    assert len(result["episodes"]) == 2
    assert all(e["steps"] >= 1 and math.isfinite(e["energy"]) for e in result["episodes"])
    env.close()
    with pytest.raises(FileNotFoundError, match="no RLlib checkpoint"):
        make_policy(f"rllib:{tmp_path / 'nothing'}", env)


def test_env_runners_import_the_package_through_the_id():
    assert gym_id("wtim_gym/SinkageEscape-v1") == "wtim_gym:wtim_gym/SinkageEscape-v1"
    assert gym_id("wtim_gym:wtim_gym/SinkageEscape-v1") == "wtim_gym:wtim_gym/SinkageEscape-v1"


def test_config_errors_name_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("wtim_gym/SinkageEscape-v1:\n  trainig: {lr: 1.0e-3}\n")
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['trainig'\]"):
        load_config(bad, "wtim_gym/SinkageEscape-v1")
    with pytest.raises(ValueError, match="no section for env 'wtim_gym/SlopeTraversal-v1'"):
        load_config(bad, "wtim_gym/SlopeTraversal-v1")
    bad.write_text("wtim_gym/SinkageEscape-v1:\n  total_timesteps: 0\n")
    with pytest.raises(ValueError, match="total_timesteps = 0 is invalid"):
        load_config(bad, "wtim_gym/SinkageEscape-v1")
    with pytest.raises(ValueError, match="checkpoint_every = True is invalid"):
        train("wtim_gym/SinkageEscape-v1", {"checkpoint_every": True}, tmp_path / "x")
    with pytest.raises(ValueError, match="total_timesteps = 0 is invalid"):
        train("wtim_gym/SinkageEscape-v1", {}, tmp_path / "y", total_timesteps=0)


class _Episode:
    def __init__(self, info):
        self.info = info

    def get_infos(self, index):
        assert index == -1
        return self.info


class _Logger:
    def __init__(self):
        self.logged = {}

    def log_value(self, key, value, reduce, window):
        assert reduce == "mean" and window == 100
        self.logged.setdefault(key, []).append(value)


@pytest.mark.parametrize("info, expected", [
    ({"is_success": True, "distance_made_good": 4.0, "episode_energy_per_metre": 210.0},
     {"wtim_success": [1.0], "wtim_distance_made_good": [4.0],
      "wtim_energy_per_metre": [210.0]}),
    # below agents.rollout.MIN_DISTANCE, energy per metre is undefined
    ({"is_success": True, "distance_made_good": 0.01, "episode_energy_per_metre": 9e4},
     {"wtim_success": [1.0], "wtim_distance_made_good": [0.01]}),
    # a failed episode's energy per metre is not the successful ones' metric
    ({"is_success": False, "distance_made_good": 0.5, "episode_energy_per_metre": 800.0},
     {"wtim_success": [0.0], "wtim_distance_made_good": [0.5]}),
    ({"is_success": False, "distance_made_good": float("nan")}, {"wtim_success": [0.0]}),
])
def test_metrics_callback_follows_the_rollout_rules(info, expected):
    logger = _Logger()
    WtimMetricsCallback().on_episode_end(episode=_Episode(info), metrics_logger=logger,
                                         env_index=0)
    assert logger.logged == expected


def test_a_checkpoint_with_an_observation_filter_is_refused(local_ray, tmp_path):
    """RLlibPolicy feeds raw observations: a policy trained behind an observation filter
    would act on the wrong inputs, so its checkpoint is refused, naming the filter."""
    from ray.rllib.connectors.env_to_module import MeanStdFilter

    env_id = "wtim_gym/SinkageEscape-v1"
    cfg = build_config(env_id, tiny_config(env_id)).env_runners(
        env_to_module_connector=lambda env, spaces=None, device=None: MeanStdFilter())
    algo = cfg.build_algo()
    try:
        algo.save_to_path(str(tmp_path.resolve()))
    finally:
        algo.stop()
    with pytest.raises(ValueError, match=r"env_to_module connectors \['MeanStdFilter'\]"):
        RLlibPolicy.load(tmp_path)
