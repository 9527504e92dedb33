"""What ``observation="terrain"`` adds to an env step (issue 19: at most 20 %).

Run:  python benchmarks/bench_terrain_observation.py [--quick] [--steps 2000] [--repeats 3]

For each env id (default SlopeTraversal-v1 and SinkageEscape-v1), one process, uniformly random
actions, episodes to their end with their resets counted (what a training run sees;
``bench_training.env_alone``): env steps per second with the default ``"proprioceptive"``
observation and with ``"terrain"`` (9 × 9 heights and sinkage indices), interleaved repeat by
repeat so that both see the same machine load, and the best of ``--repeats`` of each.
``cost`` = terrain time per step / proprioceptive time per step − 1. A second row set uses a
21 × 21 patch (``cells=21``) to show how the cost grows with the patch. ``patch fill`` times
the patch's own code alone (the whole-step differences are within the machine's noise of a few
per cent). Timing only: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

import wtim_gym

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.bench_training import env_alone  # noqa: E402  (the repo root, above)

ENV_IDS = ("wtim_gym/SlopeTraversal-v1", "wtim_gym/SinkageEscape-v1")


def patch_fill_seconds(env_id: str, n: int = 5000) -> float:
    """Seconds per call of the 9 × 9 patch's ``fill`` alone (best of 3 runs of ``n``): the
    observation's own cost, without the noise of whole env steps."""
    env = gym.make(env_id, observation="terrain")
    env.reset(seed=0)
    u = env.unwrapped
    patch, terrain = u.terrain_patch, u.sim.terrain
    h, s = np.zeros(patch.size), np.zeros(patch.size)
    x, y, _ = u.sim.base_position()
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            patch.fill(h, s, terrain, x, y, 0.3)
        best = min(best, (time.perf_counter() - t0) / n)
    env.close()
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="200 steps, 1 repeat (smoke run)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.quick:
        args.steps, args.repeats = 200, 1
    warnings.simplefilter("ignore", RuntimeWarning)
    print(f"wtim_gym {wtim_gym.__version__}, gymnasium {gym.__version__}, Python "
          f"{platform.python_version()}, {os.cpu_count()} cores; {args.steps} steps incl. "
          f"resets, best of {args.repeats}, interleaved\n")
    variants = [("proprioceptive", {}), ("terrain 9x9", {"observation": "terrain"}),
                ("terrain 21x21", {"observation": "terrain",
                                   "terrain_observation": {"cells": 21, "spacing": 0.2}})]
    print(f"{'environment':<30} {'observation':<15} {'env steps/s':>11} {'cost':>7}")
    for env_id in ENV_IDS:
        best = {name: 0.0 for name, _ in variants}
        for _ in range(args.repeats):
            for name, kw in variants:
                best[name] = max(best[name], env_alone(env_id, args.steps, args.seed, **kw))
        base = best["proprioceptive"]
        for name, _ in variants:
            cost = base / best[name] - 1.0
            print(f"{env_id:<30} {name:<15} {best[name]:>11.0f} {cost:>+7.1%}")
        fill = patch_fill_seconds(env_id)
        print(f"{'':<30} {'patch fill':<15} {fill * 1e6:>9.1f} us = {fill * base:.1%} of a "
              "proprioceptive step")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
