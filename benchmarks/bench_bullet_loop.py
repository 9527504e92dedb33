"""The physics steps inside PyBullet against the Python loop: the speed-up, in one run.

Run:  python benchmarks/bench_bullet_loop.py [--env SinkageEscape] [--rounds 60] [--block 100]

``Simulation`` runs a rigid rover's physics steps inside PyBullet (``_wtim_sim`` is also a
PyBullet plugin; ``Simulation.bullet_loop``, docs/simulation.md) unless
``WTIM_GYM_BULLET_LOOP=0``. This makes two copies of each env, one per loop (the variable is
set before each of their resets), and in every round steps first one and then the other
``--block`` times with the same random actions, resets outside the timing; it prints the
median of the rounds' speed ratios with its quartiles and each loop's median env steps/s. The
two copies get the same seeds and actions, so their observations must be equal to the bit:
the bench counts the steps where they are not (0 expected). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import wtim_gym  # noqa: F401  (registers the environments)

RIGID_ENVS = ("wtim_gym/SinkageEscape-v0", "wtim_gym/SlopeTraversal-v0",
              "wtim_gym/TractionControl-v0")
LOOPS = {"inside PyBullet": "1", "Python loop": "0"}


def _reset(env: gym.Env, loop: str, seed: int):
    os.environ["WTIM_GYM_BULLET_LOOP"] = loop
    obs, _ = env.reset(seed=seed)
    if env.unwrapped.sim.bullet_loop is not (loop == "1"):
        raise SystemExit(f"bench_bullet_loop: WTIM_GYM_BULLET_LOOP={loop} did not select that "
                         "loop (a GUI or non-DIRECT client, or another pybullet API version?)")
    return obs


def bench(env_id: str, rounds: int, block: int, seed: int) -> dict:
    """Interleaved blocks of both loops; ratios (inside / Python), rates, differing steps."""
    envs = {name: gym.make(env_id) for name in LOOPS}
    resets = dict.fromkeys(LOOPS, 0)  # each copy's episodes so far: the next reset's seed
    rng = np.random.default_rng(seed)
    space = envs["inside PyBullet"].action_space
    rates: dict[str, list[float]] = {name: [] for name in LOOPS}
    ratios, differ = [], 0
    try:
        for name, env in envs.items():
            _reset(env, LOOPS[name], seed)
        for _ in range(rounds):
            actions = rng.uniform(space.low, space.high, (block, *space.shape)).astype(space.dtype)
            seen = {}
            for name, env in envs.items():
                t_steps, out = 0.0, []
                for a in actions:
                    t0 = time.perf_counter()
                    o, _, terminated, truncated, _ = env.step(a)
                    t_steps += time.perf_counter() - t0
                    out.append(o)
                    if terminated or truncated:
                        resets[name] += 1
                        out.append(_reset(env, LOOPS[name], seed + resets[name]))
                rates[name].append(block / t_steps)
                seen[name] = out
            a_out, b_out = seen.values()
            differ += sum(not np.array_equal(x, y) for x, y in zip(a_out, b_out, strict=False))
            differ += abs(len(a_out) - len(b_out))
            ratios.append(rates["inside PyBullet"][-1] / rates["Python loop"][-1])
    finally:
        for env in envs.values():
            env.close()
        os.environ.pop("WTIM_GYM_BULLET_LOOP", None)
    q = statistics.quantiles(ratios, n=4) if len(ratios) > 1 else [ratios[0]] * 3
    return {"ratio": statistics.median(ratios), "q1": q[0], "q3": q[2],
            "inside": statistics.median(rates["inside PyBullet"]),
            "python": statistics.median(rates["Python loop"]), "differ": differ}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="", help="only env ids containing this")
    ap.add_argument("--rounds", type=int, default=60)
    ap.add_argument("--block", type=int, default=100, help="env steps per block")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.block < 1:
        ap.error("--rounds and --block must be >= 1")
    ids = [e for e in RIGID_ENVS if args.env in e]
    if not ids:
        ap.error(f"--env {args.env!r} matches none of {list(RIGID_ENVS)} (the rigid-chassis envs)")
    print(f"{args.rounds} rounds x {args.block} env steps, each round the env inside PyBullet, "
          "then the Python loop; random actions, resets excluded")
    print(f"{'environment':26s} {'ratio median':>12s} {'quartiles':>11s} {'inside':>8s} "
          f"{'Python':>8s} {'obs differ':>10s}")
    for env_id in ids:
        r = bench(env_id, args.rounds, args.block, args.seed)
        print(f"{env_id.split('/')[1]:26s} {r['ratio']:12.3f} {r['q1']:5.2f}-{r['q3']:<5.2f} "
              f"{r['inside']:8.0f} {r['python']:8.0f} {r['differ']:10d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
