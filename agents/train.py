"""Train PPO or SAC (stable-baselines3) on a wtim_gym environment.

::

    python -m agents.train --env wtim_gym/SinkageEscape-v0 \\
        --config configs/ppo/sinkage_escape.yaml --seed 0 --total-timesteps 50000 \\
        --n-envs 2 --out runs/ppo_sinkage_s0

The hyperparameter file is rl_zoo3's format (top-level key = env id; ``n_envs``,
``n_timesteps``, ``policy``, ``normalize``, ``policy_kwargs`` as a Python string, schedules as
``lin_<value>``, ``env_kwargs``, then any PPO keyword), so the same file also runs with
rl_zoo3::

    python -m rl_zoo3.train --algo ppo --env wtim_gym/SinkageEscape-v0 --gym-packages wtim_gym \\
        --conf-file configs/ppo/sinkage_escape.yaml

Output folder: ``final_model.zip`` + ``vecnormalize.pkl`` (the observation/reward
normalisation, needed to run the model), ``best_model.zip`` + ``best_vecnormalize.pkl`` (best
periodic evaluation: success rate, then lower energy per metre, then return), ``checkpoints/``,
``monitor/*.monitor.csv`` (every training episode with its success and energy per metre),
``eval/evaluations.json`` (periodic evaluations with the env's own metrics), ``tb/``
(TensorBoard: ``tensorboard --logdir runs``), ``config.json`` (resolved hyperparameters, command
line, git commit, versions), ``train_summary.json`` (wall time of ``learn`` [s], env steps/s,
and where the wall time went: ``wall_time_breakdown_s`` splits it into ``setup`` (before the
first rollout: every env's first reset), ``rollouts`` (stepping the envs, choosing the
actions, saving the checkpoints), ``evaluations`` (the periodic ones) and ``updates`` (the
gradient steps); with ``--vec-env batched``, ``vec_env_step_timings`` is
``BatchedSubprocVecEnv.step_timings()``).

``--algo sac`` trains SAC with a ``configs/sac/*.yaml`` file (the same format; SAC's keyword
arguments, ``train_freq`` and ``gradient_steps`` counted in vector steps as SB3 does).

``--vec-env batched --n-workers 2`` steps the envs in two worker processes, several envs
each (``agents.vec_env.BatchedSubprocVecEnv``): the fastest on a 2-core machine
(``benchmarks/bench_training.py``). The run is the same as with the default ``dummy``: the envs,
their seeds and the order of their steps do not change. ``--step-in-main`` lets the main
process step the first slice itself, so that ``--n-workers 2`` starts one worker process and
two processes share the two cores; ``--pin-workers`` binds each worker process to one core.
``--n-envs 32 --hp n_steps=64 --vec-env batched --n-workers 2 --step-in-main --pin-workers``
(the config's 2,048 samples per update in 32 envs) is the fastest setting measured on 2 cores
(docs/benchmark.md, "Training throughput").

Evaluate a result with ``python -m agents.evaluate --env ... --policy <out>/final_model.zip``.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import jsonable, non_negative_int, positive_int, run

__all__ = ["EnvMetricsEvalCallback", "load_hyperparams", "preprocess_hyperparams", "train"]

ZOO_KEYS = ("n_envs", "n_timesteps", "normalize", "env_kwargs", "monitor_kwargs", "policy",
            "policy_kwargs", "frame_stack", "env_wrapper", "vec_env_wrapper", "callback")
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
ALGORITHMS = ("ppo", "sac")
VEC_ENVS = ("dummy", "subproc", "batched")


# ---------------------------------------------------------------------------------- config
def load_hyperparams(path: str | Path, env_id: str) -> dict[str, Any]:
    """The raw hyperparameters of ``env_id`` from an rl_zoo3-format YAML file (falls back to a
    ``default`` entry, as rl_zoo3 does). A file whose top level is not a mapping of env ids, or
    that gives a key twice, is a ValueError naming it (:func:`wtim_gym.config.load_yaml`)."""
    from wtim_gym.config import load_yaml

    data = load_yaml(path)
    if env_id in data:
        return copy.deepcopy(data[env_id])
    if "default" in data:
        return copy.deepcopy(data["default"])
    raise ValueError(f"{path}: no hyperparameters for {env_id!r} (has {sorted(data)})")


def _linear_schedule(initial: float):
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    schedule.__name__ = f"lin_{initial}"
    return schedule


def _eval_namespace() -> dict[str, Any]:
    import torch.nn as nn

    return {"dict": dict, "nn": nn, "__builtins__": {}}


def preprocess_hyperparams(hp: dict[str, Any]) -> dict[str, Any]:
    """Split rl_zoo3 hyperparameters into what :func:`train` needs.

    Returns a dict with ``n_envs``, ``n_timesteps``, ``normalize`` (None or VecNormalize
    kwargs), ``env_kwargs``, ``monitor_kwargs``, ``wrapper`` (the ``env_wrapper`` entry as
    ``(class name, kwargs)`` of :data:`agents.wrappers.WRAPPERS`, or None) and ``ppo`` (the
    algorithm's constructor kwargs, PPO's or SAC's, with ``policy``; schedules and
    ``policy_kwargs`` converted as rl_zoo3 does).
    """
    from agents.wrappers import wrapper_spec

    hp = copy.deepcopy(hp)
    unsupported = [k for k in ("frame_stack", "vec_env_wrapper", "callback") if k in hp]
    if unsupported:
        raise ValueError(f"agents.train does not support {unsupported} (use rl_zoo3)")
    wrapper = hp.pop("env_wrapper", None)
    out: dict[str, Any] = {
        "wrapper": wrapper_spec(wrapper) if wrapper is not None else None,
        "n_envs": int(hp.pop("n_envs", 1)),
        "n_timesteps": int(float(hp.pop("n_timesteps", 0))),
        "env_kwargs": hp.pop("env_kwargs", None) or {},
        "monitor_kwargs": hp.pop("monitor_kwargs", None) or {},
    }
    norm = hp.pop("normalize", False)
    if isinstance(norm, str):
        norm = eval(norm, _eval_namespace())  # rl_zoo3 semantics: a Python dict literal
    if norm is True:
        norm = {}
    if isinstance(norm, dict):
        norm = dict(norm)
        if "gamma" in hp:
            norm["gamma"] = hp["gamma"]
    out["normalize"] = norm if isinstance(norm, dict) else None
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = eval(hp["policy_kwargs"], _eval_namespace())
    for key in SCHEDULE_KEYS:
        v = hp.get(key)
        if isinstance(v, str):
            kind, val = v.split("_", 1)
            if kind != "lin":
                raise ValueError(f"{key} = {v!r}: only lin_<value> schedules")
            hp[key] = _linear_schedule(float(val))
    hp.setdefault("policy", "MlpPolicy")
    out["ppo"] = hp
    return out


# ---------------------------------------------------------------------------------- callback
def _callback_base():
    from stable_baselines3.common.callbacks import BaseCallback

    return BaseCallback


class EnvMetricsEvalCallback(_callback_base()):  # type: ignore[misc]
    """Every ``eval_freq`` env steps: deterministic episodes on fixed seeds of a separate env,
    scored with the env's own metrics (success rate, energy per metre, ...); logged to
    TensorBoard (``eval/*``) and ``eval/evaluations.json``; the best model is saved."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any], out: Path, eval_freq: int,
                 seeds: Sequence[int], verbose: int = 1,
                 wrapper: tuple[str, dict[str, Any]] | None = None) -> None:
        super().__init__(verbose)
        self.env_id, self.env_kwargs = env_id, env_kwargs
        self.wrapper = wrapper
        self.out, self.eval_freq, self.seeds = Path(out), int(eval_freq), list(seeds)
        self.history: list[dict[str, Any]] = []
        self.best_key: tuple | None = None
        self._next = self.eval_freq
        self._env = None

    def _init_callback(self) -> None:
        from agents.evaluate import make_env

        self._env = make_env(self.env_id, self.env_kwargs)
        (self.out / "eval").mkdir(parents=True, exist_ok=True)

    def _normalizer(self):
        vn = self.model.get_vec_normalize_env()
        return None if vn is None else vn.normalize_obs

    def evaluate_now(self) -> dict[str, Any]:
        from agents.evaluate import SB3Policy, evaluate_policy

        t0 = time.time()
        from agents.wrappers import wrap_policy

        pol = wrap_policy(SB3Policy(self.model, self._normalizer(), deterministic=True),
                          self._env, self.wrapper)
        res = evaluate_policy(self._env, pol, self.seeds, record=False)
        s = res["summary"]
        entry = {"timesteps": int(self.num_timesteps), "wall_time": time.time() - t0,
                 **{k: s[k] for k in ("success_rate", "return", "energy", "energy_per_metre",
                                      "energy_per_metre_all", "distance_made_good",
                                      "mean_slip", "peak_sinkage")},
                 "returns": [e["return"] for e in res["episodes"]]}
        self.history.append(entry)
        for k in ("success_rate", "return", "energy", "distance_made_good", "mean_slip"):
            if entry[k] is not None:
                self.logger.record(f"eval/{k}", entry[k])
        if entry["energy_per_metre_all"] is not None:
            self.logger.record("eval/energy_per_metre", entry["energy_per_metre_all"])
        (self.out / "eval" / "evaluations.json").write_text(
            json.dumps(jsonable(self.history), indent=1))
        epm = entry["energy_per_metre_all"]
        key = (entry["success_rate"], -(epm if epm is not None else math.inf), entry["return"])
        if self.best_key is None or key > self.best_key:
            self.best_key = key
            self.model.save(self.out / "best_model.zip")
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                vn.save(str(self.out / "best_vecnormalize.pkl"))
        if self.verbose:
            print(f"[eval @ {self.num_timesteps}] success {entry['success_rate']:.0%} "
                  f"return {entry['return']:.2f} E/m {epm} ({entry['wall_time']:.1f} s)",
                  file=sys.stderr, flush=True)
        return entry

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self.evaluate_now()
        return True

    def _on_training_end(self) -> None:
        if self._env is not None:
            self._env.close()


class PhaseClock(_callback_base()):  # type: ignore[misc]
    """Wall time [s] of the rollouts (``time.perf_counter`` from each rollout's start to its
    end, summed) and the time before the first one (``learn``'s set-up, which resets every
    env); the rest of ``learn`` is the updates."""

    def __init__(self) -> None:
        super().__init__(0)
        self.first_rollout: float | None = None
        self.rollouts = 0.0
        self._start = 0.0

    def _on_rollout_start(self) -> None:
        self._start = time.perf_counter()
        if self.first_rollout is None:
            self.first_rollout = self._start

    def _on_rollout_end(self) -> None:
        self.rollouts += time.perf_counter() - self._start

    def _on_step(self) -> bool:
        return True


# ---------------------------------------------------------------------------------- train
def make_env_fn(env_id: str, env_kwargs: dict[str, Any], monitor_file: str | None,
                info_keywords: tuple[str, ...],
                wrapper: tuple[str, dict[str, Any]] | None = None):
    """A builder of one training env (picklable with cloudpickle, as SB3 pickles env builders):
    ``gym.make(env_id, **env_kwargs)`` in SB3's ``Monitor`` (logging ``info_keywords`` at each
    episode's end to ``monitor_file``, or nowhere if None), then ``wrapper`` (an
    ``env_wrapper`` spec of :mod:`agents.wrappers`)."""
    def _init():
        from stable_baselines3.common.monitor import Monitor

        from agents.evaluate import make_env
        from agents.wrappers import apply_wrapper

        env = Monitor(make_env(env_id, env_kwargs), monitor_file, info_keywords=info_keywords)
        return apply_wrapper(env, wrapper)  # as rl_zoo3's env_wrapper: around the Monitor

    return _init


def train(env_id: str, config: str | Path | dict[str, Any], out: str | Path, *, seed: int = 0,
          total_timesteps: int | None = None, n_envs: int | None = None,
          vec_env: str = "dummy", n_workers: int | None = None, eval_freq: int = 10_000,
          eval_episodes: int = 5,
          eval_seed: int = 10_000, checkpoint_freq: int = 25_000, progress_bar: bool = True,
          overrides: dict[str, Any] | None = None, verbose: int = 0,
          algo: str = "ppo", pin_workers: bool = False,
          step_in_main: bool = False) -> dict[str, Any]:
    """Train PPO (``algo="ppo"``) or SAC (``"sac"``); returns the summary written to
    ``<out>/train_summary.json``.

    ``config`` is a YAML path (rl_zoo3 format) or an already-loaded hyperparameter dict;
    ``overrides`` updates the hyperparameters (e.g. ``{"n_steps": 64}``). ``eval_freq`` and
    ``checkpoint_freq`` count total env steps (all envs); 0 disables them. ``pin_workers``
    and ``step_in_main`` (``vec_env="batched"`` only) are ``BatchedSubprocVecEnv``'s.
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    from agents.evaluate import MONITOR_INFO_KEYS, git_commit

    if algo not in ALGORITHMS:
        raise ValueError(f"algo = {algo!r} is invalid: must be one of {', '.join(ALGORITHMS)}")
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env = {vec_env!r} is invalid: must be one of {', '.join(VEC_ENVS)}")
    if pin_workers and vec_env != "batched":
        raise ValueError(f"pin_workers = True is invalid with vec_env = {vec_env!r}: it needs "
                         "vec_env = 'batched'")
    if step_in_main and vec_env != "batched":
        raise ValueError(f"step_in_main = True is invalid with vec_env = {vec_env!r}: it needs "
                         "vec_env = 'batched'")
    algo_cls = {"ppo": PPO, "sac": SAC}[algo]
    torch.set_num_threads(1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    raw = load_hyperparams(config, env_id) if not isinstance(config, dict) else copy.deepcopy(
        config)
    raw.update(overrides or {})
    hp = preprocess_hyperparams(raw)
    n_envs = int(n_envs or hp["n_envs"])
    steps = int(total_timesteps or hp["n_timesteps"])
    if steps <= 0:
        raise ValueError("total timesteps must be > 0 (config n_timesteps or --total-timesteps)")
    env_kwargs = hp["env_kwargs"]
    info_kw = tuple(hp["monitor_kwargs"].get("info_keywords", MONITOR_INFO_KEYS))
    (out / "monitor").mkdir(exist_ok=True)
    fns = [make_env_fn(env_id, env_kwargs, str(out / "monitor" / str(i)), info_kw,
                        hp["wrapper"]) for i in range(n_envs)]
    batched = None  # the BatchedSubprocVecEnv, for its step timings
    if vec_env == "batched":
        from agents.vec_env import BatchedSubprocVecEnv

        n_workers = int(n_workers or min(os.cpu_count() or 1, n_envs))
        venv = batched = BatchedSubprocVecEnv(fns, n_workers, pin_workers=pin_workers,
                                              step_in_main=step_in_main)
    else:
        venv = SubprocVecEnv(fns) if vec_env == "subproc" else DummyVecEnv(fns)
    venv.seed(seed)
    if hp["normalize"] is not None:
        venv = VecNormalize(venv, **hp["normalize"])
    ppo_kwargs = dict(hp["ppo"])
    policy = ppo_kwargs.pop("policy")
    model = algo_cls(policy, venv, seed=seed, verbose=verbose, device="cpu",
                     tensorboard_log=str(out / "tb"), **ppo_kwargs)
    meta = {"env_id": env_id, "algo": algo, "seed": seed, "total_timesteps": steps,
            "n_envs": n_envs,
            "vec_env": vec_env, "n_workers": n_workers if vec_env == "batched" else None,
            "pin_workers": bool(pin_workers), "step_in_main": bool(step_in_main),
            "hyperparams": jsonable(_jsonable_hp(raw)),
            "config": str(config) if not isinstance(config, dict) else None,
            "argv": sys.argv, "git_commit": git_commit(),
            "versions": _versions()}
    (out / "config.json").write_text(json.dumps(meta, indent=1))
    callbacks = []
    eval_cb = None
    if eval_freq > 0 and eval_episodes > 0:
        eval_cb = EnvMetricsEvalCallback(env_id, env_kwargs, out, eval_freq,
                                         range(eval_seed, eval_seed + eval_episodes),
                                         verbose=1, wrapper=hp["wrapper"])
        callbacks.append(eval_cb)
    if checkpoint_freq > 0:
        callbacks.append(CheckpointCallback(max(checkpoint_freq // n_envs, 1),
                                            str(out / "checkpoints"), name_prefix=algo,
                                            save_vecnormalize=True))
    clock = PhaseClock()
    callbacks.insert(0, clock)
    t0 = time.perf_counter()
    model.learn(steps, callback=CallbackList(callbacks), progress_bar=progress_bar,
                tb_log_name=algo)
    wall = time.perf_counter() - t0
    evals = sum(e["wall_time"] for e in eval_cb.history) if eval_cb is not None else 0.0
    setup = (clock.first_rollout if clock.first_rollout is not None else t0 + wall) - t0
    breakdown = {"setup": setup, "rollouts": clock.rollouts - evals, "evaluations": evals,
                 "updates": wall - setup - clock.rollouts}
    step_timings = batched.step_timings() if batched is not None else None
    if eval_cb is not None and (not eval_cb.history
                                or eval_cb.history[-1]["timesteps"] != model.num_timesteps):
        eval_cb.evaluate_now()
    model.save(out / "final_model.zip")
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(out / "vecnormalize.pkl"))
    venv.close()
    summary = {"env_id": env_id, "algo": algo, "seed": seed, "timesteps": int(model.num_timesteps),
               "wall_time_s": wall, "steps_per_s": model.num_timesteps / wall,
               "wall_time_breakdown_s": breakdown, "vec_env_step_timings": step_timings,
               "final_eval": eval_cb.history[-1] if eval_cb and eval_cb.history else None,
               "git_commit": meta["git_commit"]}
    (out / "train_summary.json").write_text(json.dumps(jsonable(summary), indent=1))
    return summary


def _jsonable_hp(hp: dict[str, Any]) -> dict[str, Any]:
    return {k: (v if isinstance(v, int | float | str | bool | list | dict | type(None))
                else str(v)) for k, v in hp.items()}


def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    return {"python": sys.version.split()[0], "numpy": np.__version__,
            "torch": torch.__version__, "stable_baselines3": stable_baselines3.__version__,
            "gymnasium": gymnasium.__version__}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.train", description=__doc__.split(
        "\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", required=True, help="environment id")
    ap.add_argument("--config", required=True,
                    help="configs/ppo/<env>.yaml or configs/sac/<env>.yaml (rl_zoo3 format)")
    ap.add_argument("--algo", choices=ALGORITHMS, default="ppo")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--total-timesteps", type=positive_int, default=None,
                    help="default: the config's n_timesteps")
    ap.add_argument("--n-envs", type=positive_int, default=None,
                    help="default: the config's n_envs")
    ap.add_argument("--vec-env", choices=VEC_ENVS, default="dummy",
                    help="dummy (in-process), subproc (SB3: one process per env) or batched "
                         "(agents.vec_env: --n-workers processes, several envs each)")
    ap.add_argument("--n-workers", type=positive_int, default=None,
                    help="worker processes of --vec-env batched (default: min(cores, n_envs))")
    ap.add_argument("--pin-workers", action="store_true",
                    help="bind each worker of --vec-env batched to one core (Linux)")
    ap.add_argument("--step-in-main", action="store_true",
                    help="--vec-env batched: the main process steps the first of the "
                         "--n-workers slices itself (one worker process fewer)")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--eval-freq", type=non_negative_int, default=10_000, help="env steps; 0 = off")
    ap.add_argument("--eval-episodes", type=positive_int, default=5)
    ap.add_argument("--eval-seed", type=int, default=10_000,
                    help="first seed of the periodic evaluations (kept apart from test seeds)")
    ap.add_argument("--checkpoint-freq", type=non_negative_int, default=25_000,
                    help="env steps; 0 = off")
    ap.add_argument("--hp", action="append", default=[],
                    help="override a hyperparameter: key=value (YAML value), repeatable")
    ap.add_argument("--no-progress-bar", action="store_true")
    ap.add_argument("-v", "--verbose", type=int, default=0)
    return run(ap, lambda args: _run(ap, args), argv)


def _run(ap: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    import yaml

    overrides = {}
    for kv in args.hp:
        k, v = kv.split("=", 1)
        overrides[k] = yaml.safe_load(v)
    summary = train(args.env, args.config, args.out, seed=args.seed,
                    total_timesteps=args.total_timesteps, n_envs=args.n_envs,
                    vec_env=args.vec_env, n_workers=args.n_workers, eval_freq=args.eval_freq,
                    eval_episodes=args.eval_episodes, eval_seed=args.eval_seed,
                    checkpoint_freq=args.checkpoint_freq,
                    progress_bar=not args.no_progress_bar, overrides=overrides,
                    verbose=args.verbose, algo=args.algo, pin_workers=args.pin_workers,
                    step_in_main=args.step_in_main)
    print(json.dumps(jsonable(summary), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
