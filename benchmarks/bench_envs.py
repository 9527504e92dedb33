"""Environment steps per second and real-time factor of the wtim_gym environments (issue 4).

Run:  python benchmarks/bench_envs.py [--quick] [--steps 600] [--repeats 3] [--env Traction]

For each registered environment, with its default settings (20 Hz; the Husky at 5 ms, and for
SinkageEscapeInching-v0 the 6-wheel mer_inch at its 1.25 ms) and uniformly random actions:

* **single**: one ``gym.make`` env (with its registered wrappers), ``env.step`` timed;
* **sync N** (N = 2, 4): ``gym.make_vec(id, num_envs=N, vectorization_mode="sync")``, env
  steps/s = N × vector steps/s;
* **RTF**: real-time factor, simulated seconds per wall-clock second (single and per sub-env
  summed for vector envs: N × frame_skip × physics_dt per vector step);
* **reset**: ``env.reset`` wall time, reported separately; steps that reset (a vector env's
  autoreset step after an episode ended, or a single env's reset after termination) are
  excluded from the step figures;
* **bare**: in the same run, ``stepSimulation`` of the same rover in the env's own Bullet
  client with the motors released and nothing else (no soil model, no readout, no Python
  bookkeeping), × frame_skip: the floor of an env step. ``x bare`` = env step time / that.
* **sim share**: the fraction of a single env step spent in ``Simulation.step`` (the physics
  loop with the soil and motor models, timed by a wrapper in a separate pass); the rest is the
  environment's Python (action, observation, reward, info, wrappers);
* **w/ resets**: single-process env steps/s over episodes of the registered
  ``max_episode_steps`` with one reset each, from the step and median reset times above (what
  training sees when episodes run to truncation; shorter episodes weigh the reset more).

Every figure is the best of ``--repeats`` repeats (the machine is shared and noisy). Targets
(issue 4, single process, 4-wheel rover, default settings): >= 2,500 env steps/s at >= 10 Hz and
RTF >= 100. Timing only: nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
import warnings

import gymnasium as gym
import numpy as np

import wtim_gym
from wtim_gym.envs import ENVS

TARGET_STEPS = 2500.0
TARGET_RTF = 100.0


def _actions(space: gym.spaces.Box, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(space.low, space.high, (n, *space.shape)).astype(space.dtype)


def _sim_seconds_per_step(env: gym.Env) -> float:
    u = env.unwrapped
    return u.frame_skip * u.config["physics_dt"]


def bench_single(env_id: str, steps: int, seed: int) -> dict[str, float]:
    """Best-case timing of ``steps`` env steps (resets excluded) in one process."""
    env = gym.make(env_id)
    t0 = time.perf_counter()
    env.reset(seed=seed)
    reset_s = time.perf_counter() - t0
    acts = _actions(env.action_space, steps, seed)
    step = env.step
    elapsed = 0.0
    counted = 0
    resets = [reset_s]
    i = 0
    while counted < steps:
        a = acts[i % steps]
        i += 1
        t0 = time.perf_counter()
        _, _, term, trunc, _ = step(a)
        elapsed += time.perf_counter() - t0
        counted += 1
        if term or trunc:
            t0 = time.perf_counter()
            env.reset(seed=seed + i)
            resets.append(time.perf_counter() - t0)
    dt = _sim_seconds_per_step(env)
    env.close()
    return {"step_s": elapsed / counted, "rtf": counted * dt / elapsed,
            "reset_s": float(np.median(resets)), "episodes": len(resets)}


def bench_sim_share(env_id: str, steps: int, seed: int) -> float:
    """Fraction of an env step spent inside ``Simulation.step`` (separate, wrapped pass)."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    u = env.unwrapped
    acts = _actions(env.action_space, steps, seed)
    total = inner = 0.0
    n = 0
    while n < steps:
        sim = u.sim
        orig = sim.step
        acc = [0.0]

        def timed(k=1, _orig=orig, _acc=acc):
            t = time.perf_counter()
            _orig(k)
            _acc[0] += time.perf_counter() - t

        sim.step = timed
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(acts[n])
        total += time.perf_counter() - t0
        inner += acc[0]
        n += 1
        del sim.step
        if term or trunc:
            env.reset(seed=seed + n)
    env.close()
    return inner / total


def bench_bare(env_id: str, n: int, seed: int) -> float:
    """Seconds per bare ``stepSimulation`` of the env's rover, motors released."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    sim = env.unwrapped.sim
    p, cid, body = sim.p, sim.cid, sim.rover.body
    joints = [j for j in range(p.getNumJoints(body, physicsClientId=cid))
              if p.getJointInfo(body, j, physicsClientId=cid)[2] != p.JOINT_FIXED]
    if joints:
        p.setJointMotorControlArray(body, joints, p.VELOCITY_CONTROL, forces=[0.0] * len(joints),
                                    physicsClientId=cid)
    state = p.saveState(physicsClientId=cid)
    step = p.stepSimulation
    best = math.inf
    for _ in range(3):
        p.restoreState(state, physicsClientId=cid)
        t0 = time.perf_counter()
        for _ in range(n):
            step(physicsClientId=cid)
        best = min(best, (time.perf_counter() - t0) / n)
    env.close()
    return best


def bench_vec(env_id: str, num_envs: int, steps: int, seed: int,
              sim_dt: float) -> dict[str, float]:
    """Sync vector env: env steps/s = num_envs × vector steps/s, autoreset steps excluded;
    ``sim_dt``: simulated seconds per env step (for the RTF)."""
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync")
    t0 = time.perf_counter()
    venv.reset(seed=seed)
    reset_s = time.perf_counter() - t0
    acts = _actions(venv.action_space, steps, seed)
    done_prev = np.zeros(num_envs, dtype=bool)
    elapsed = 0.0
    counted = 0
    i = 0
    while counted < steps:
        t0 = time.perf_counter()
        _, _, term, trunc, _ = venv.step(acts[i % steps])
        t = time.perf_counter() - t0
        i += 1
        if not done_prev.any():  # no sub-env reset inside this call
            elapsed += t
            counted += 1
        done_prev = term | trunc
    venv.close()
    return {"step_s": elapsed / counted, "env_steps_per_s": num_envs * counted / elapsed,
            "rtf": num_envs * counted * sim_dt / elapsed, "reset_s": reset_s}


def _best(fn, repeats: int, key: str, *args):
    runs = [fn(*args) for _ in range(repeats)]
    return min(runs, key=lambda r: r[key])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="100 steps, 1 repeat (smoke run)")
    ap.add_argument("--steps", type=int, default=400, help="timed env steps per figure")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--bare-steps", type=int, default=4000)
    ap.add_argument("--env", default="", help="only env ids containing this text")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.quick:
        args.steps, args.repeats, args.bare_steps = 100, 1, 1000
    ids = [e for e in sorted(ENVS) if args.env in e]
    warnings.simplefilter("ignore", RuntimeWarning)

    print(f"wtim_gym {wtim_gym.__version__}, gymnasium {gym.__version__}, Python "
          f"{platform.python_version()}, {os.cpu_count()} cores; {args.steps} steps x best of "
          f"{args.repeats}, random actions, default settings (resets excluded)\n")
    hdr = (f"{'environment':<28} {'mode':<7} {'env steps/s':>11} {'RTF':>7} {'ms/step':>8} "
           f"{'x bare':>7} {'sim share':>9} {'reset ms':>9} {'w/ resets':>9}")
    print(hdr)
    print("-" * len(hdr))
    summary = []
    for env_id in ids:
        probe = gym.make(env_id)
        frame_skip = probe.unwrapped.frame_skip
        physics_dt = probe.unwrapped.config["physics_dt"]
        rover = probe.unwrapped.config["rover"]
        n_wheels = len(probe.unwrapped.rover_cfg.wheels)
        probe.close()
        bare = min(bench_bare(env_id, args.bare_steps, args.seed) for _ in range(args.repeats))
        bare_env_step = frame_skip * bare
        single = _best(bench_single, args.repeats, "step_s", env_id, args.steps, args.seed)
        share = max(bench_sim_share(env_id, min(args.steps, 200), args.seed)
                    for _ in range(args.repeats))
        name = env_id.split("/")[-1]
        sps = 1.0 / single["step_s"]
        episode = ENVS[env_id][1]  # registered max_episode_steps
        with_resets = episode / (episode * single["step_s"] + single["reset_s"])
        print(f"{name:<28} {'single':<7} {sps:>11.0f} {single['rtf']:>7.1f} "
              f"{1e3 * single['step_s']:>8.3f} {single['step_s'] / bare_env_step:>7.1f} "
              f"{share:>9.0%} {1e3 * single['reset_s']:>9.1f} {with_resets:>9.0f}")
        for n in (2, 4):
            v = _best(bench_vec, args.repeats, "step_s", env_id, n, args.steps, args.seed,
                      frame_skip * physics_dt)
            per_env = v["step_s"] / n
            print(f"{'':<28} {f'sync {n}':<7} {v['env_steps_per_s']:>11.0f} {v['rtf']:>7.1f} "
                  f"{1e3 * per_env:>8.3f} {per_env / bare_env_step:>7.1f} {'':>9} "
                  f"{1e3 * v['reset_s']:>9.1f}")
        print(f"{'':<28} {'bare':<7} {1.0 / bare_env_step:>11.0f} "
              f"{physics_dt / bare:>7.0f} "
              f"{1e3 * bare_env_step:>8.3f} {1.0:>7.1f}   ({rover}, frame_skip {frame_skip} x "
              f"{1e6 * bare:.1f} us stepSimulation)")
        summary.append((name, sps, single["rtf"], rover, n_wheels))
    print(f"\ntargets (single process, default settings): >= {TARGET_STEPS:.0f} env steps/s at "
          f">= 10 Hz, RTF >= {TARGET_RTF:.0f}")
    for name, sps, rtf, rover, n_wheels in summary:
        ok = sps >= TARGET_STEPS and rtf >= TARGET_RTF
        verdict = ("met" if ok else "NOT met") if n_wheels == 4 else \
            f"(no target: {rover} has {n_wheels} wheels; the targets are for a 4-wheel rover)"
        print(f"  {name:<26} {sps:>7.0f} steps/s  RTF {rtf:>6.1f}  {verdict}")
    print("(absolute figures move with the host's load, by up to 40 % within minutes here; "
          "benchmarks/bench_reference.py\n times pybullet's own HalfCheetahBulletEnv interleaved "
          "in one process and reports the ratio)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
