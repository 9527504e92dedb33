"""Train PPO with Ray RLlib (new API stack) on a wtim_gym environment, locally or on a cluster.

    python -m agents.rllib_train --env wtim_gym/SinkageEscape-v1 \\
        --config configs/rllib/ppo_sinkage_escape_v1.yaml --seed 0 --out runs/rllib_se_v1_s0
    python -m agents.rllib_train ... --address auto          # an existing Ray cluster

Needs the ``rllib`` extra (``pip install -e ".[rllib]"``; Ray pins ``gymnasium==1.2.2``).
Every env runner builds its envs from the id ``"wtim_gym:<env id>"``: Gymnasium imports
``wtim_gym`` in that process first, which registers the envs, so nothing needs registering on
the nodes by hand. ``env_config`` holds the env's keyword arguments (and ``max_episode_steps``).

The YAML config (``configs/rllib/``) has one top-level key, the env id, whose sections are
``PPOConfig`` methods called with their keyword arguments: ``env_config``, ``env_runners``,
``training``, ``rl_module`` (``model_config``), plus ``total_timesteps`` (env steps to train) and
``checkpoint_every`` (iterations). See ``configs/rllib/ppo_sinkage_escape_v1.yaml``.

Outputs in ``--out``: ``checkpoint_<iteration>/`` every ``checkpoint_every`` iterations and
``checkpoint_final/`` (``Algorithm.save_to_path``), ``progress.csv`` (a row per iteration:
env steps, wall time, mean return and the env's own metrics), ``config.json`` (env, seed,
hyperparameters, command, commit) and ``train_summary.json`` (wall time, env steps/s).

The env's metrics reach RLlib's results through ``agents.rllib_metrics.WtimMetricsCallback``,
under ``result["env_runners"]``: ``wtim_success`` (fraction of episodes that reached the goal),
``wtim_energy_per_metre`` [J/m] (successful episodes that made good at least
``agents.rollout.MIN_DISTANCE``), ``wtim_distance_made_good`` [m]; means over the last
100 episodes of each env runner. Evaluate a checkpoint with
``python -m agents.evaluate --env <id> --policy rllib:<out>/checkpoint_final ...``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["build_config", "check_config", "gym_id", "load_config", "main", "train"]

#: The env's metrics in RLlib's results (logged by agents.rllib_metrics.WtimMetricsCallback),
#: with the info key each comes from. Here, so that this module imports without Ray.
METRICS = {"wtim_success": "is_success", "wtim_distance_made_good": "distance_made_good",
           "wtim_energy_per_metre": "episode_energy_per_metre"}
#: Sections of a config that are PPOConfig methods, and the keys that are not.
SECTIONS = ("env_runners", "training", "rl_module")
KEYS = ("env_config", *SECTIONS, "total_timesteps", "checkpoint_every")


def load_config(path: str | Path, env_id: str) -> dict[str, Any]:
    """The section of ``env_id`` in an RLlib YAML config, with its keys checked."""
    import yaml

    data = yaml.safe_load(Path(path).read_text())
    if not isinstance(data, dict) or env_id not in data:
        keys = ", ".join(map(str, data)) if isinstance(data, dict) else "none"
        raise ValueError(f"{path}: no section for env {env_id!r} (sections: {keys})")
    return check_config(dict(data[env_id] or {}), f"{path}: {env_id}")


def check_config(hp: dict[str, Any], where: str = "config") -> dict[str, Any]:
    """``hp`` (a config section) if its keys and values are valid, else a ValueError naming
    the key and what it accepts."""
    unknown = set(hp) - set(KEYS)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}: valid are "
                         f"{', '.join(KEYS)}")
    for key in ("env_config", *SECTIONS):
        if not isinstance(hp.get(key, {}), dict):
            raise ValueError(f"{where}: {key} must be a mapping")
    steps = hp.get("total_timesteps", 1_000_000)
    if isinstance(steps, bool) or not (isinstance(steps, (int, float)) and steps >= 1):
        raise ValueError(f"{where}: total_timesteps = {steps!r} is invalid: must be >= 1")
    every = hp.get("checkpoint_every", 10)
    if isinstance(every, bool) or not (isinstance(every, int) and every >= 0):
        raise ValueError(f"{where}: checkpoint_every = {every!r} is invalid: must be an int >= 0 "
                         "(0: only the final checkpoint)")
    return hp


def gym_id(env_id: str) -> str:
    """``env_id`` with the ``wtim_gym:`` module prefix that makes each process import the
    package (and so register the envs) before Gymnasium looks the id up."""
    return env_id if ":" in env_id else f"wtim_gym:{env_id}"


def build_config(env_id: str, hp: dict[str, Any], seed: int = 0,
                 num_env_runners: int | None = None):
    """The ``PPOConfig`` of a config section (``load_config``), with the metrics callback."""
    from ray.rllib.algorithms.ppo import PPOConfig

    cfg = PPOConfig().environment(gym_id(env_id), env_config=dict(hp.get("env_config", {})))
    runners = dict(hp.get("env_runners", {}))
    if num_env_runners is not None:
        runners["num_env_runners"] = int(num_env_runners)
    cfg = cfg.env_runners(**runners).training(**hp.get("training", {}))
    if hp.get("rl_module"):
        cfg = cfg.rl_module(**hp["rl_module"])
    from agents.rllib_metrics import WtimMetricsCallback

    return cfg.callbacks(WtimMetricsCallback).debugging(seed=int(seed))


def _row(result: dict[str, Any], wall: float, iteration: int) -> dict[str, Any]:
    runners = result.get("env_runners", {})
    row: dict[str, Any] = {
        "iteration": iteration,
        "env_steps": int(runners.get("num_env_steps_sampled_lifetime", 0)),
        "wall_time_s": wall,
        "episodes": int(runners.get("num_episodes_lifetime", 0)),
        "episode_return_mean": runners.get("episode_return_mean"),
    }
    for key in METRICS:
        row[key] = runners.get(key)
    return row


def train(env_id: str, config: str | Path | dict[str, Any], out: str | Path, *, seed: int = 0,
          address: str = "local", total_timesteps: int | None = None,
          num_env_runners: int | None = None, num_cpus: int | None = None,
          verbose: bool = True) -> dict[str, Any]:
    """Train PPO with RLlib; returns the summary written to ``<out>/train_summary.json``.

    ``address``: ``"local"`` starts a Ray instance in this process (``num_cpus`` CPUs, default
    all) and stops it at the end; anything else (``"auto"``, ``"ray://host:10001"``,
    ``"host:6379"``) joins that cluster, ships the ``agents`` package to its workers
    (``runtime_env``'s ``py_modules``; ``wtim_gym`` must be installed on every node) and leaves
    the cluster running.
    """
    import ray

    from agents.evaluate import git_commit

    hp = (load_config(config, env_id) if not isinstance(config, dict)
          else check_config(dict(config)))
    steps = int(hp.get("total_timesteps", 1_000_000) if total_timesteps is None
                else total_timesteps)
    if steps < 1:
        raise ValueError(f"total_timesteps = {steps} is invalid: must be >= 1")
    every = int(hp.get("checkpoint_every", 10))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = False
    if not ray.is_initialized():
        if address == "local":
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=verbose)
        else:  # the env runners on other nodes import agents (the metrics callback) from here
            ray.init(address=address, log_to_driver=verbose,
                     runtime_env={"py_modules": [str(Path(__file__).resolve().parent)]})
        started = True
    meta = {"env_id": env_id, "algo": "ppo (rllib)", "seed": seed, "total_timesteps": steps,
            "address": address, "hyperparams": hp, "config": None if isinstance(config, dict)
            else str(config), "command": " ".join(sys.argv), "git_commit": git_commit(),
            "ray": ray.__version__}
    (out / "config.json").write_text(json.dumps(meta, indent=1, default=str))
    algo = build_config(env_id, hp, seed, num_env_runners).build_algo()
    rows: list[dict[str, Any]] = []
    t0 = time.time()
    try:
        with open(out / "progress.csv", "w", newline="") as f:
            writer = None
            iteration = 0
            while not rows or rows[-1]["env_steps"] < steps:
                iteration += 1
                result = algo.train()
                row = _row(result, time.time() - t0, iteration)
                rows.append(row)
                if writer is None:
                    writer = csv.DictWriter(f, fieldnames=list(row))
                    writer.writeheader()
                writer.writerow(row)
                f.flush()
                if verbose:
                    metrics = " ".join(f"{k[5:]} {row[k]:.3g}" for k in METRICS
                                       if row[k] is not None)
                    ret = row["episode_return_mean"]
                    print(f"[iter {iteration}] {row['env_steps']} env steps, return "
                          f"{'-' if ret is None else f'{ret:.2f}'} {metrics} "
                          f"({row['wall_time_s']:.0f} s)", flush=True)
                if every and iteration % every == 0:
                    algo.save_to_path(str((out / f"checkpoint_{iteration:04d}").resolve()))
        final = algo.save_to_path(str((out / "checkpoint_final").resolve()))
    finally:
        algo.stop()
        if started:
            ray.shutdown()
    wall = time.time() - t0
    summary = {"env_id": env_id, "algo": "ppo (rllib)", "seed": seed,
               "env_steps": rows[-1]["env_steps"], "iterations": len(rows),
               "wall_time_s": wall, "steps_per_s": rows[-1]["env_steps"] / wall,
               "final": rows[-1], "checkpoint": str(final), "git_commit": meta["git_commit"]}
    (out / "train_summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    from agents.cli import run

    ap = argparse.ArgumentParser(prog="python -m agents.rllib_train",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", required=True, help="environment id, e.g. wtim_gym/SinkageEscape-v1")
    ap.add_argument("--config", required=True, help="configs/rllib/<file>.yaml")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--address", default="local",
                    help="'local' (start Ray here, the default), 'auto' or a cluster address")
    ap.add_argument("--total-timesteps", type=int, default=None,
                    help="env steps (default: the config's total_timesteps)")
    ap.add_argument("--num-env-runners", type=int, default=None,
                    help="default: the config's env_runners.num_env_runners")
    ap.add_argument("--num-cpus", type=int, default=None,
                    help="CPUs of a local Ray instance (default: all)")
    ap.add_argument("--quiet", action="store_true")

    def go(args: argparse.Namespace) -> int:
        summary = train(args.env, args.config, args.out, seed=args.seed, address=args.address,
                        total_timesteps=args.total_timesteps,
                        num_env_runners=args.num_env_runners, num_cpus=args.num_cpus,
                        verbose=not args.quiet)
        print(json.dumps({k: summary[k] for k in ("env_steps", "wall_time_s", "steps_per_s",
                                                  "checkpoint")}, indent=1))
        return 0

    return run(ap, go, argv)


if __name__ == "__main__":
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    raise SystemExit(main())
