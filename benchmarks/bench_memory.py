"""Memory over many episodes: the resident set size of one environment reset again and again.

Run:  python benchmarks/bench_memory.py [--env SinkageEscape] [--resets 1000] [--every 100]

An environment keeps one Bullet client for all its episodes (``resetSimulation`` and a new
world each reset) and builds its soil's height grid anew every episode, so a leak in either
would grow with the episodes of a training run. This resets one env ``--resets`` times (one
step each, a rendered frame every ``--every`` resets, so that Bullet's heightfield and
TinyRenderer's meshes are rebuilt too) and prints the RSS (``/proc/self/status`` VmRSS, after
``gc.collect()``) every ``--every`` resets, and the growth per reset after the first block
(the first frame and the allocator's warm-up land there). Linux only. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import gc
import sys

import gymnasium as gym
import numpy as np

import wtim_gym  # noqa: F401  (registers the environments)
from wtim_gym.envs import ENVS


def rss_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc)."""
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="SinkageEscape", help="env ids containing this")
    ap.add_argument("--resets", type=int, default=1000)
    ap.add_argument("--every", type=int, default=100, help="print (and render) every N resets")
    args = ap.parse_args(argv)
    if args.resets < 1 or args.every < 1 or args.every > args.resets:
        ap.error("--resets and --every must be >= 1, with --every <= --resets")
    if not sys.platform.startswith("linux"):
        ap.error("reads /proc/self/status: Linux only")
    ids = [e for e in sorted(ENVS) if args.env in e]
    if not ids:
        ap.error(f"--env {args.env!r} matches none of {sorted(ENVS)}")
    for env_id in ids:
        env = gym.make(env_id, render_mode="rgb_array")
        zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
        marks = []
        for i in range(args.resets + 1):
            env.reset(seed=i)
            env.step(zero)
            if i % args.every == args.every - 1:
                env.render()
            if i % args.every == 0:
                gc.collect()
                marks.append(rss_mb())
        env.close()
        grow = (marks[-1] - marks[1]) / (args.resets - args.every) * 1024.0 if len(marks) > 2 \
            else float("nan")
        print(f"{env_id}: RSS [MB] every {args.every} resets: "
              f"{' '.join(f'{m:.0f}' for m in marks)}")
        print(f"  after the first {args.every}: {grow:+.1f} kB per reset")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
