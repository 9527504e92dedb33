"""PPO training throughput beside the plain environment's own speed, in one run (issue 17).

Run:  python benchmarks/bench_training.py [--env wtim_gym/SinkageEscape-v0] [--steps 20000]
      [--variants dummy:2 subproc:2 subproc:4]

Prints, for one environment with its default settings:

* **env alone**: one ``gym.make`` env stepped with uniformly random actions, resets included
  (each episode runs to termination or truncation and the reset is timed with it): the env
  steps/s a training loop could at best see from one process;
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
import tempfile
import time
import warnings

import gymnasium as gym
import numpy as np

import wtim_gym  # noqa: F401  (registers the environments)

CONFIGS = {
    "wtim_gym/SinkageEscape-v0": "configs/ppo/sinkage_escape.yaml",
    "wtim_gym/SlopeTraversal-v0": "configs/ppo/slope_traversal.yaml",
    "wtim_gym/TractionControl-v0": "configs/ppo/traction_control.yaml",
}


def env_alone(env_id: str, steps: int, seed: int = 0) -> float:
    """Env steps/s of one env under random actions, resets included."""
    env = gym.make(env_id)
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


def ppo_training(env_id: str, steps: int, vec_env: str, n_envs: int) -> float:
    """Training env steps/s of agents.train's PPO (no evaluation, no checkpoints)."""
    from pathlib import Path

    from agents.train import train

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as out:
        summary = train(env_id, root / CONFIGS[env_id], out, seed=0, total_timesteps=steps,
                        n_envs=n_envs, vec_env=vec_env, eval_freq=0, checkpoint_freq=0,
                        progress_bar=False)
    return float(summary["steps_per_s"])


def _variant(text: str) -> tuple[str, int]:
    kind, _, n = text.partition(":")
    if kind not in ("dummy", "subproc") or not n.isdigit() or int(n) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be dummy:N or subproc:N (N >= 1)")
    return kind, int(n)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="wtim_gym/SinkageEscape-v0", choices=sorted(CONFIGS))
    ap.add_argument("--steps", type=int, default=20_000, help="env steps per measurement")
    ap.add_argument("--variants", nargs="+", type=_variant,
                    default=[("dummy", 2), ("subproc", 2), ("subproc", 4)],
                    help="vectorisations to train with, as dummy:N / subproc:N")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    alone = env_alone(args.env, args.steps)
    rows = [("env alone (1 process, resets included)", alone)]
    for vec_env, n in args.variants:
        rows.append((f"PPO, {vec_env} x {n}", ppo_training(args.env, args.steps, vec_env, n)))
    print(f"{args.env}, {args.steps} env steps per row")
    print(f"{'':42s} {'env steps/s':>12s} {'/ env alone':>12s}")
    for name, v in rows:
        print(f"{name:42s} {v:12.0f} {v / alone:12.2f}")


if __name__ == "__main__":
    main()
