"""PPO training throughput beside the plain environment's own speed, in one run (issue 17).

Run:  python benchmarks/bench_training.py [--env wtim_gym/SinkageEscape-v1] [--steps 40960]
      [--variants dummy:8 subproc:8 batched:8:2 batched:16:2]

Prints, for one environment with its default settings:

* **env alone**: one ``gym.make`` env stepped with uniformly random actions, resets included
  (each episode runs to termination or truncation and the reset is timed with it): the env
  steps/s a training loop could at best see from one process;
* **env alone x P**: P such envs stepped at once, one per process (P = the cores, 2 here),
  each as above; their summed steps/s is the ceiling of any vectorisation on this machine
  (on a shared virtual machine it is less than P times one env: the cores are not idle);
* **PPO**: stable-baselines3 PPO trained for ``--steps`` env steps with the project's
  hyperparameters (``configs/ppo/<task>.yaml``, as ``agents.train``: VecNormalize, one torch
  thread) in each vectorisation: ``DummyVecEnv`` with 2 envs (the config's), and
  ``SubprocVecEnv`` with 2 and 4 worker processes. Training steps/s = env steps / the wall time
  of ``model.learn`` (rollouts and updates; building the envs is not counted), and its ratio to
  the env alone.

The machine is shared and noisy; compare the ratios of one run. Timing only: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

import wtim_gym  # noqa: F401  (registers the environments)

CONFIGS = {
    "wtim_gym/SinkageEscape-v1": "configs/ppo/sinkage_escape_v1.yaml",
    "wtim_gym/SlopeTraversal-v1": "configs/ppo/slope_traversal_v1.yaml",
    "wtim_gym/TractionControl-v1": "configs/ppo/traction_control_v1.yaml",
    "wtim_gym/SinkageEscape-v0": "configs/ppo/sinkage_escape.yaml",
    "wtim_gym/SlopeTraversal-v0": "configs/ppo/slope_traversal.yaml",
    "wtim_gym/TractionControl-v0": "configs/ppo/traction_control.yaml",
}


def env_alone(env_id: str, steps: int, seed: int = 0, **make_kwargs: Any) -> float:
    """Env steps/s of one env (``gym.make(env_id, **make_kwargs)``) under random actions,
    resets included."""
    env = gym.make(env_id, **make_kwargs)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    env.reset(seed=seed)
    episode = 0
    for _ in range(steps):
        a = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            episode += 1
            env.reset(seed=seed + episode)
    wall = time.perf_counter() - t0
    env.close()
    return steps / wall


def env_alone_parallel(env_id: str, steps: int, processes: int) -> float:
    """Summed env steps/s of ``processes`` envs stepped at once, one per process (this script
    re-run with ``--alone-only``, so nothing needs pickling)."""
    import subprocess
    import sys

    cmd = [sys.executable, __file__, "--env", env_id, "--steps", str(steps), "--alone-only"]
    procs = [subprocess.Popen([*cmd, "--alone-seed", str(k)], stdout=subprocess.PIPE, text=True)
             for k in range(processes)]
    rates = []
    for proc in procs:
        out, _ = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"env-alone process failed ({proc.returncode})")
        rates.append(float(out.split()[-1]))
    return float(sum(rates))


def ppo_training(env_id: str, steps: int, vec_env: str, n_envs: int,
                 n_workers: int | None = None) -> float:
    """Training env steps/s of agents.train's PPO (no evaluation, no checkpoints)."""
    from pathlib import Path

    from agents.train import train

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as out:
        summary = train(env_id, root / CONFIGS[env_id], out, seed=0, total_timesteps=steps,
                        n_envs=n_envs, vec_env=vec_env, n_workers=n_workers, eval_freq=0,
                        checkpoint_freq=0,
                        progress_bar=False)
    return float(summary["steps_per_s"])


def _variant(text: str) -> tuple[str, int, int | None]:
    parts = text.split(":")
    ok = (len(parts) == 2 and parts[0] in ("dummy", "subproc")) or (
        len(parts) == 3 and parts[0] == "batched")
    if not ok or not all(p.isdigit() and int(p) >= 1 for p in parts[1:]) or (
            len(parts) == 3 and int(parts[2]) > int(parts[1])):
        raise argparse.ArgumentTypeError(
            f"{text!r}: must be dummy:N, subproc:N or batched:N:W (1 <= W <= N)")
    return parts[0], int(parts[1]), int(parts[2]) if len(parts) == 3 else None


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="wtim_gym/SinkageEscape-v1", choices=sorted(CONFIGS))
    ap.add_argument("--steps", type=int, default=40_960, help="env steps per measurement")
    ap.add_argument("--variants", nargs="+", type=_variant,
                    default=[("dummy", 8, None), ("subproc", 8, None), ("batched", 8, 2),
                             ("batched", 16, 2)],
                    help="vectorisations to train with: dummy:N, subproc:N, batched:N:W")
    ap.add_argument("--alone-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--alone-seed", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.alone_only:  # one process of the "env alone x P" row
        print(env_alone(args.env, args.steps, args.alone_seed))
        return
    alone = env_alone(args.env, args.steps)
    rows = [("env alone (1 process, resets included)", alone)]
    cores = os.cpu_count() or 1
    if cores > 1:
        rows.append((f"env alone x {cores} processes (summed)",
                     env_alone_parallel(args.env, args.steps, cores)))
    for vec_env, n, w in args.variants:
        name = f"PPO, {vec_env} x {n}" + (f" in {w} workers" if w else "")
        rows.append((name, ppo_training(args.env, args.steps, vec_env, n, w)))
    print(f"{args.env}, {args.steps} env steps per row")
    print(f"{'':42s} {'env steps/s':>12s} {'/ env alone':>12s}")
    for name, v in rows:
        print(f"{name:42s} {v:12.0f} {v / alone:12.2f}")


if __name__ == "__main__":
    main()
