"""The wtim_gym environments' speed as a ratio to pybullet's own HalfCheetahBulletEnv, in one run.

Run:  python benchmarks/bench_reference.py --gym-path DIR [--rounds 60] [--block 100]

Issue 4's speed target, ">= 2,500 env steps/s (pybullet's own HalfCheetahBulletEnv runs ~2,300
here)", is absolute, but the shared 2-core machines this runs on change speed by tens of per cent
within seconds (consecutive bench_envs runs of one build have differed by 40 %). This script
measures the reference in the same process, interleaved with each wtim_gym env in short blocks:
each round times ``--block`` env steps of HalfCheetahBulletEnv and then as many of the wtim_gym
env (random actions, resets outside the timing), so the two blocks of a round see the same machine.
It prints, per env, the median over rounds of the steps/s ratio env / HalfCheetah (and its
quartiles), the best block of each, and the target ratio 2,500 / 2,300 = 1.09 that the issue's
figures imply.

HalfCheetahBulletEnv (``pybullet_envs``, shipped with pybullet) needs the legacy ``gym`` package,
which wtim_gym does not depend on: install it into a folder of its own and point ``--gym-path`` at
it (nothing is downloaded at run time)::

    pip install --no-deps --target /tmp/oldgym "gym==0.23.1" "setuptools<67" cloudpickle
    python benchmarks/bench_reference.py --gym-path /tmp/oldgym

Timing only: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import wtim_gym  # noqa: F401  (registers the environments)
from wtim_gym.sim.bullet_client import quiet_fds

TARGET_STEPS = 2500.0
REFERENCE_STEPS = 2300.0  # the figure for HalfCheetahBulletEnv on these machines
ENV_IDS = ("wtim_gym/SinkageEscape-v0", "wtim_gym/SlopeTraversal-v0",
           "wtim_gym/TractionControl-v0")


def halfcheetah(gym_path: str | None) -> object:
    """pybullet_envs' HalfCheetahBulletEnv (legacy gym API), reset once; ``gym_path``: a folder
    holding the legacy gym package, put first on ``sys.path``. Exits with the install command
    if the package is missing."""
    if gym_path:
        sys.path.insert(0, os.path.abspath(gym_path))
    try:
        from pybullet_envs.gym_locomotion_envs import HalfCheetahBulletEnv
    except ImportError as exc:
        raise SystemExit(
            f"bench_reference: pybullet_envs' HalfCheetahBulletEnv needs the legacy gym package "
            f"({exc}); install it with\n  pip install --no-deps --target /tmp/oldgym "
            f"\"gym==0.23.1\" \"setuptools<67\" cloudpickle\nand pass --gym-path /tmp/oldgym"
        ) from None
    with quiet_fds():  # pybullet prints its argv at connect (in the first reset)
        env = HalfCheetahBulletEnv()
        env.reset()
    return env


class Stepper:
    """Times blocks of env steps with random actions; episodes that end are reset untimed."""

    def __init__(self, step: Callable, reset: Callable, done: Callable, low, high,
                 seed: int) -> None:
        self._step, self._reset, self._done = step, reset, done
        rng = np.random.default_rng(seed)
        self._acts = rng.uniform(low, high, (4096, len(low))).astype(np.float32)
        self._i = 0
        self._reset()

    def block(self, n: int) -> float:
        """Env steps per second over ``n`` steps (resets excluded)."""
        elapsed = 0.0
        for _ in range(n):
            a = self._acts[self._i % len(self._acts)]
            self._i += 1
            t0 = time.perf_counter()
            out = self._step(a)
            elapsed += time.perf_counter() - t0
            if self._done(out):
                self._reset()
        return n / elapsed


def reference_stepper(gym_path: str | None, seed: int) -> Stepper:
    """A :class:`Stepper` of HalfCheetahBulletEnv (:func:`halfcheetah`), seeded."""
    env = halfcheetah(gym_path)
    env.seed(seed)
    space = env.action_space
    return Stepper(env.step, env.reset, lambda out: bool(out[2]), space.low, space.high, seed)


def _wtim_stepper(env_id: str, seed: int) -> tuple[Stepper, gym.Env]:
    env = gym.make(env_id)
    seeds = iter(range(seed, seed + 10**6))
    space = env.action_space
    return (Stepper(env.step, lambda: env.reset(seed=next(seeds)),
                     lambda out: bool(out[2] or out[3]), space.low, space.high, seed), env)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gym-path", default=None,
                    help="folder holding the legacy gym package (pip install --target)")
    ap.add_argument("--rounds", type=int, default=60, help="interleaved rounds per env")
    ap.add_argument("--block", type=int, default=100, help="env steps per block")
    ap.add_argument("--env", default=None, help="only env ids containing this")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.block < 1:
        ap.error("--rounds and --block must be >= 1")
    ids = [e for e in ENV_IDS if args.env is None or args.env in e]
    if not ids:
        ap.error(f"--env {args.env!r} matches none of {ENV_IDS}")

    ref = reference_stepper(args.gym_path, args.seed)
    ref.block(args.block)  # warm up
    target_ratio = TARGET_STEPS / REFERENCE_STEPS
    print(f"{args.rounds} rounds x {args.block} env steps, each round HalfCheetahBulletEnv then "
          f"the env; random actions, resets excluded; {os.cpu_count()} cores")
    print(f"target ratio: {TARGET_STEPS:,.0f} / {REFERENCE_STEPS:,.0f} = {target_ratio:.2f}\n")
    head = (f"{'environment':28s} {'ratio median':>12s} {'quartiles':>11s} "
            f"{'env best':>9s} {'ref best':>9s} {'env med':>8s} {'ref med':>8s}  target")
    print(head)
    print("-" * len(head))
    for env_id in ids:
        stepper, env = _wtim_stepper(env_id, args.seed)
        stepper.block(args.block)  # warm up
        ref_rates, env_rates = [], []
        for _ in range(args.rounds):
            ref_rates.append(ref.block(args.block))
            env_rates.append(stepper.block(args.block))
        env.close()
        ratios = np.array(env_rates) / np.array(ref_rates)
        q1, med, q3 = np.percentile(ratios, [25, 50, 75])
        verdict = "met" if med >= target_ratio else "NOT met"
        print(f"{env_id.split('/')[1]:28s} {med:12.2f} {q1:5.2f}-{q3:<5.2f} "
              f"{max(env_rates):9.0f} {max(ref_rates):9.0f} {np.median(env_rates):8.0f} "
              f"{np.median(ref_rates):8.0f}  {verdict}", flush=True)


if __name__ == "__main__":
    main()
