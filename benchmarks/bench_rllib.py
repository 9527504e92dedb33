"""RLlib's sampling and training throughput with 1 and 2 env runners, beside SB3 PPO's.

    python benchmarks/bench_rllib.py                 # SinkageEscape-v1, one run of every row
    python benchmarks/bench_rllib.py --env wtim_gym/SlopeTraversal-v1 --steps 16384

Needs the ``rllib`` extra for the RLlib rows (and the ``rl`` extra for the SB3 row; without it
that row is skipped). Rows, each measured once in this run, so compare the ratios:

* **env alone**: one ``gym.make`` env stepped with uniformly random actions, resets included
  (``benchmarks/bench_training.py``'s reference);
* **RLlib sampling, K env runners**: a local Ray with as many CPUs as the machine has; each of
  the K runners (4 envs each, the configs' ``num_envs_per_env_runner``) samples
  ``steps / K`` env steps with the untrained policy, all at once; env steps/s over the wall
  time of that call;
* **RLlib PPO training, K env runners**: ``Algorithm.train()`` iterations of
  ``configs/rllib/ppo_*.yaml`` (after one warm-up iteration): sampling, the learner's update
  and the weight sync, env steps/s over their wall time;
* **SB3 PPO training**: ``agents.train`` with ``--vec-env batched`` (8 envs, one worker per
  core), as ``benchmarks/bench_training.py`` measures it.

The last column divides by the 1-runner figure of the same kind, which is the scaling per
added runner (on a 2-core machine the second runner shares the cores with the driver and the
learner, so expect less than 2x; on a cluster each runner brings its own core).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CONFIGS = {
    "wtim_gym/SinkageEscape-v1": "ppo_sinkage_escape_v1.yaml",
    "wtim_gym/SlopeTraversal-v1": "ppo_slope_traversal_v1.yaml",
    "wtim_gym/TractionControl-v1": "ppo_traction_control_v1.yaml",
}


def rllib_rates(env_id: str, steps: int, runners: int, iterations: int) -> tuple[float, float]:
    """(sampling env steps/s, training env steps/s) with ``runners`` env runners."""
    from agents.rllib_train import build_config, load_config

    hp = load_config(ROOT / "configs" / "rllib" / CONFIGS[env_id], env_id)
    algo = build_config(env_id, hp, seed=0, num_env_runners=runners).build_algo()
    try:
        group = algo.env_runner_group
        per = max(1, steps // runners)
        group.foreach_env_runner(lambda r: len(r.sample(num_timesteps=256)),
                                 local_env_runner=False)  # warm-up: first resets
        t0 = time.perf_counter()
        group.foreach_env_runner(lambda r: len(r.sample(num_timesteps=per)),
                                 local_env_runner=False)
        sampling = per * runners / (time.perf_counter() - t0)
        algo.train()  # warm-up iteration
        first = algo.train()["env_runners"]["num_env_steps_sampled_lifetime"]
        t0 = time.perf_counter()
        last = first
        for _ in range(iterations):
            last = algo.train()["env_runners"]["num_env_steps_sampled_lifetime"]
        training = (last - first) / (time.perf_counter() - t0)
    finally:
        algo.stop()
    return sampling, training


def sb3_rate(env_id: str, steps: int) -> float | None:
    """SB3 PPO's training env steps/s as bench_training measures it (batched, 8 envs, a worker
    per core); None without the ``rl`` extra."""
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        return None
    from benchmarks.bench_training import ppo_training

    return ppo_training(env_id, steps, "batched", 8, os.cpu_count() or 1)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="wtim_gym/SinkageEscape-v1", choices=sorted(CONFIGS))
    ap.add_argument("--steps", type=int, default=16_384, help="env steps sampled per row")
    ap.add_argument("--iterations", type=int, default=4, help="timed training iterations")
    args = ap.parse_args(argv)
    if args.steps < 256 or args.iterations < 1:
        ap.error("--steps must be >= 256 and --iterations >= 1")
    warnings.simplefilter("ignore")
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    import ray

    from benchmarks.bench_training import env_alone

    rows: list[tuple[str, float | None, float | None]] = []
    alone = env_alone(args.env, 3000)
    rows.append(("env alone (1 process, resets included)", alone, None))
    ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
    try:
        rates = {k: rllib_rates(args.env, args.steps, k, args.iterations) for k in (1, 2)}
    finally:
        ray.shutdown()
    for k in (1, 2):
        rows.append((f"RLlib sampling, {k} env runner(s) x 4 envs", rates[k][0],
                     rates[k][0] / rates[1][0]))
    for k in (1, 2):
        rows.append((f"RLlib PPO training, {k} env runner(s)", rates[k][1],
                     rates[k][1] / rates[1][1]))
    sb3 = sb3_rate(args.env, 4 * 8 * 256)
    rows.append(("SB3 PPO training, batched 8 envs / 2 workers", sb3, None))
    print(f"{args.env}, {os.cpu_count()} cores, ray {ray.__version__}")
    print(f"{'':46s} {'env steps/s':>11s}  {'/ 1 runner':>10s}")
    for name, rate, ratio in rows:
        r = "-" if rate is None else f"{rate:.0f}"
        q = "" if ratio is None else f"{ratio:.2f}"
        print(f"{name:46s} {r:>11s}  {q:>10s}")


if __name__ == "__main__":
    main()
