"""PPO training throughput beside the plain environment's own speed, in one run (issue 17).

Run:  python benchmarks/bench_training.py [--env wtim_gym/SinkageEscape-v1] [--steps 40960]
      [--variants dummy:8 subproc:8 batched:8:2 batched:32:2 batched:32:2:pin
       batched:32:2:main] [--repeats 1] [--breakdown]

Prints, for one environment with its default settings:

* **env alone**: one ``gym.make`` env stepped with uniformly random actions, resets included
  (each episode runs to termination or truncation and the reset is timed with it): the env
  steps/s a training loop could at best see from one process;
* **env alone x P**: P such envs stepped at once, one per process (P = the cores, 2 here),
  each as above; their summed steps/s is the ceiling of any vectorisation on this machine
  (on a shared virtual machine it is less than P times one env: the cores are not idle);
* **PPO**: stable-baselines3 PPO trained for ``--steps`` env steps with the project's
  hyperparameters (``configs/ppo/<task>.yaml``, as ``agents.train``: VecNormalize, one torch
  thread) in each vectorisation of ``--variants``: ``dummy:N`` (``DummyVecEnv``, N envs in
  this process), ``subproc:N`` (SB3's ``SubprocVecEnv``, one process per env) and
  ``batched:N:W`` (``agents.vec_env.BatchedSubprocVecEnv``, N envs in W worker processes)
  with the suffixes ``:pin`` (each worker process bound to one core, ``--pin-workers``) and
  ``:main`` (the main process steps the first of the W slices itself, ``--step-in-main``),
  alone or both (``batched:N:W:pin:main``).
  Every row keeps the config's samples per update (its ``n_envs × n_steps``, 8 × 256 = 2048
  for SinkageEscape-v1): with N envs, ``n_steps`` = 2048 / N, so that every row trains the same
  algorithm and only the parallelism differs (N must divide it). Training steps/s = env steps /
  the wall time of ``model.learn`` (rollouts, auto-resets and updates; building the envs is
  not counted), and its ratio to the env alone.

The machine is shared and noisy; compare the ratios of one round. ``--repeats R`` measures every
row R times, round by round (env alone first), and prints each row's median and range of
steps/s and of its ratio to the same round's env alone, then every round's figures (to pair two
rows round by round). ``--breakdown`` also prints, for every PPO row and round, where its wall
time went, per vector step: the main process stepping its own slice and waiting for the
workers (``BatchedSubprocVecEnv.step_timings()``), the rest of the rollout (choosing the
actions, normalising, the buffers), the updates (``train_summary.json``'s
``wall_time_breakdown_s``).

The issue's target, >= 2,000 training env steps/s, was set where the env alone made ~2,500 and
pybullet's own HalfCheetahBulletEnv ~2,300 (issue 4), and the host's speed has changed
since. ``--gym-path DIR`` (a folder holding the legacy gym package, as for
``benchmarks/bench_reference.py``) also times HalfCheetahBulletEnv, in a process of its own,
for ``--reference-steps`` steps (random actions, resets untimed) before the first row and after
every row; each row's reference is the mean of the blocks before and after it, and every row
gets its ratio to it. The script then prints, for every PPO row, the target three ways, round
by round: the absolute 2,000; the ratio to the same round's env alone, 2,000 / 2,500 = 0.80;
the ratio to HalfCheetahBulletEnv, 2,000 / 2,300 = 0.87 (the issue's host speed). Timing only:
nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import wtim_gym  # noqa: F401  (registers the environments)

ROOT = Path(__file__).resolve().parents[1]

TARGET_STEPS = 2000.0  # issue 17: PPO training env steps/s on the 2 cores
ENV_ALONE_STEPS = 2500.0  # the env alone when the target was set
REFERENCE_STEPS = 2300.0  # pybullet's HalfCheetahBulletEnv on the same host (issue 4)

CONFIGS = {
    "wtim_gym/SinkageEscape-v1": "configs/ppo/sinkage_escape_v1.yaml",
    "wtim_gym/SlopeTraversal-v1": "configs/ppo/slope_traversal_v1.yaml",
    "wtim_gym/SlopeTraversal-v2": "configs/ppo/slope_traversal_v2.yaml",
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


def reference_speed(gym_path: str, steps: int, seed: int = 0) -> float:
    """Steps/s of pybullet's HalfCheetahBulletEnv over ``steps`` steps with random actions
    (resets untimed; :mod:`benchmarks.bench_reference`'s stepper, after 200 warm-up steps), in
    a process of its own (this script re-run with ``--reference-only``): the host's speed,
    measured beside the rows."""
    cmd = [sys.executable, __file__, "--reference-only", "--gym-path", gym_path,
           "--steps", str(steps), "--alone-seed", str(seed)]
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"the HalfCheetahBulletEnv process failed ({proc.returncode})")
    return float(proc.stdout.split()[-1])


def _reference_only(gym_path: str, steps: int, seed: int) -> float:
    sys.path.insert(0, str(ROOT))
    from benchmarks.bench_reference import reference_stepper

    stepper = reference_stepper(gym_path, seed)
    stepper.block(200)  # warm up
    return stepper.block(steps)


def bracketed(blocks: list[float]) -> list[float]:
    """Each row's reference from the blocks measured before the first row and after every
    row: the mean of the blocks on either side of it (``len(blocks) - 1`` rows)."""
    if len(blocks) < 2:
        raise ValueError(f"blocks must hold at least 2 figures, got {len(blocks)}")
    return [0.5 * (a + b) for a, b in zip(blocks[:-1], blocks[1:], strict=True)]


def samples_per_update(env_id: str) -> int:
    """The config's PPO samples per update, ``n_envs × n_steps``."""
    from agents.train import load_hyperparams

    hp = load_hyperparams(ROOT / CONFIGS[env_id], env_id)
    return int(hp["n_envs"]) * int(hp["n_steps"])


def ppo_training(env_id: str, steps: int, vec_env: str, n_envs: int, n_steps: int,
                 n_workers: int | None = None, pin_workers: bool = False,
                 step_in_main: bool = False) -> dict[str, Any]:
    """agents.train's summary of a PPO training (no evaluation, no checkpoints) with
    ``n_steps`` per env and update: its ``steps_per_s`` is the training env steps/s."""
    from agents.train import train

    with tempfile.TemporaryDirectory() as out:
        summary = train(env_id, ROOT / CONFIGS[env_id], out, seed=0, total_timesteps=steps,
                        n_envs=n_envs, vec_env=vec_env, n_workers=n_workers, eval_freq=0,
                        checkpoint_freq=0, progress_bar=False,
                        overrides={"n_steps": n_steps}, pin_workers=pin_workers,
                        step_in_main=step_in_main)
    return summary


def breakdown(summary: dict[str, Any], n_envs: int) -> str:
    """Where a training's wall time went, per vector step (one step of all ``n_envs``) in ms:
    for ``batched`` the main process stepping its own slice and waiting for the workers, the
    rest of the rollouts (choosing the actions, normalising, buffers; for other vector envs
    all of the rollouts), the updates; and the set-up before the first rollout in s."""
    b = summary["wall_time_breakdown_s"]
    n = summary["timesteps"] / n_envs
    parts = []
    rest = b["rollouts"]
    t = summary.get("vec_env_step_timings")
    if t is not None:
        parts += [f"main slice {t['main_slice_s'] / n * 1e3:.2f}",
                  f"waiting for workers {t['wait_s'] / n * 1e3:.2f}"]
        rest -= t["main_slice_s"] + t["wait_s"]
    parts += [f"rest of rollout {rest / n * 1e3:.2f}", f"updates {b['updates'] / n * 1e3:.2f}"]
    return "ms per vector step: " + ", ".join(parts) + f"; set-up {b['setup']:.2f} s"


SUFFIXES = ("pin", "main")


def _variant(text: str) -> tuple[str, int, int | None, bool, bool]:
    """``dummy:N``, ``subproc:N`` or ``batched:N:W`` with the optional suffixes ``:pin`` and
    ``:main`` → (vec_env, N, W, pinned, stepped in main)."""
    parts = text.split(":")
    flags = parts[3:] if parts[0] == "batched" else []
    nums = parts[1:3] if parts[0] == "batched" else parts[1:]
    ok = ((len(parts) == 2 and parts[0] in ("dummy", "subproc"))
          or (parts[0] == "batched" and len(parts) >= 3 and len(set(flags)) == len(flags)
              and set(flags) <= set(SUFFIXES)))
    if not ok or not all(p.isdigit() and int(p) >= 1 for p in nums) or (
            len(nums) == 2 and int(nums[1]) > int(nums[0])):
        raise argparse.ArgumentTypeError(
            f"{text!r}: must be dummy:N, subproc:N or batched:N:W, the last optionally with "
            ":pin and/or :main (1 <= W <= N)")
    return (parts[0], int(nums[0]), int(nums[1]) if len(nums) == 2 else None, "pin" in flags,
            "main" in flags)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="wtim_gym/SinkageEscape-v1", choices=sorted(CONFIGS))
    ap.add_argument("--steps", type=int, default=40_960, help="env steps per measurement")
    ap.add_argument("--variants", nargs="+", type=_variant,
                    default=[("dummy", 8, None, False, False),
                             ("subproc", 8, None, False, False),
                             ("batched", 8, 2, False, False), ("batched", 32, 2, False, False),
                             ("batched", 32, 2, True, False), ("batched", 32, 2, False, True)],
                    help="vectorisations to train with: dummy:N, subproc:N, batched:N:W, "
                         "batched:N:W:pin, batched:N:W:main, batched:N:W:pin:main")
    ap.add_argument("--repeats", type=int, default=1,
                    help="rounds of every row (the env alone first in each); > 1 prints the "
                         "median and range of each row over the rounds")
    ap.add_argument("--breakdown", action="store_true",
                    help="also print, for every PPO row and round, where its wall time went "
                         "(per vector step: the main process's own slice, waiting for the "
                         "workers, the rest of the rollout, the updates)")
    ap.add_argument("--gym-path", default=None,
                    help="folder holding the legacy gym package (pip install --no-deps --target "
                         "DIR \"gym==0.23.1\" \"setuptools<67\" cloudpickle): also time "
                         "pybullet's HalfCheetahBulletEnv around every row, as the host's speed")
    ap.add_argument("--reference-steps", type=int, default=3000,
                    help="HalfCheetahBulletEnv steps per reference block (with --gym-path)")
    ap.add_argument("--alone-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--reference-only", action="store_true",
                    help="only time HalfCheetahBulletEnv for --steps steps (with --gym-path) "
                         "and print its steps/s: the host's speed, e.g. before and after a "
                         "training run")
    ap.add_argument("--alone-seed", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error(f"--repeats = {args.repeats} is invalid: must be >= 1")
    if args.reference_steps < 1:
        ap.error(f"--reference-steps = {args.reference_steps} is invalid: must be >= 1")
    warnings.simplefilter("ignore")
    if args.alone_only:  # one process of the "env alone x P" row
        print(env_alone(args.env, args.steps, args.alone_seed))
        return
    if args.reference_only:  # one reference block
        print(_reference_only(args.gym_path, args.steps, args.alone_seed))
        return
    total = samples_per_update(args.env)
    for _, n, *_ in args.variants:  # refuse a bad variant before measuring anything
        if total % n:
            ap.error(f"--variants: {n} envs do not divide {args.env}'s {total} samples per update")
    gym_path = None if args.gym_path is None else os.path.abspath(args.gym_path)
    if gym_path is not None:  # fail before the rows if the reference cannot run
        try:
            reference_speed(gym_path, 1)
        except RuntimeError as exc:
            ap.error(f"--gym-path {args.gym_path}: {exc} (its message is above)")
    names: list[str] = []
    speeds, ratios, refs, ref_ratios = [], [], [], []  # [r][i]: round r, row i
    lines = []  # --breakdown: one per PPO row and round
    for r in range(args.repeats):
        rows, blocks = _round(args, total, gym_path, r, lines)
        names = [name for name, _ in rows]
        speeds.append([v for _, v in rows])
        ratios.append([v / rows[0][1] for _, v in rows])
        if gym_path is not None:
            refs.append(bracketed(blocks))
            ref_ratios.append([v / h for (_, v), h in zip(rows, refs[-1], strict=True)])
    print(f"{args.env}, {args.steps} env steps per row, {args.repeats} round(s)")
    if args.repeats == 1:
        ref_head = f" {'/ HalfCheetah':>14s}" if refs else ""
        print(f"{'':56s} {'env steps/s':>12s} {'/ env alone':>12s}{ref_head}")
        for i, (name, v, q) in enumerate(zip(names, speeds[0], ratios[0], strict=True)):
            ref_col = f" {ref_ratios[0][i]:14.2f}" if refs else ""
            print(f"{name:56s} {v:12.0f} {q:12.2f}{ref_col}")
    else:
        _print_rounds(names, speeds, ratios, refs, ref_ratios)
    if refs:
        print(_verdicts(names, speeds, ratios, ref_ratios))
    if args.breakdown:
        print("\nwhere the wall time went:")
        print("\n".join(lines))


def _round(args: argparse.Namespace, total: int, gym_path: str | None, r: int,
           lines: list[str]) -> tuple[list[tuple[str, float]], list[float]]:
    """One round: (row name, env steps/s) for the env alone first, then every variant, and
    the reference blocks around them (none without ``gym_path``); appends the PPO rows'
    breakdowns to ``lines``."""
    blocks = [] if gym_path is None else [reference_speed(gym_path, args.reference_steps)]
    rows: list[tuple[str, float]] = []

    def measured(name: str, value: float) -> None:
        rows.append((name, value))
        if gym_path is not None:
            blocks.append(reference_speed(gym_path, args.reference_steps))

    measured("env alone (1 process, resets included)", env_alone(args.env, args.steps))
    cores = os.cpu_count() or 1
    if cores > 1:
        measured(f"env alone x {cores} processes (summed)",
                 env_alone_parallel(args.env, args.steps, cores))
    for vec_env, n, w, pin, in_main in args.variants:
        name = (f"PPO, {vec_env} x {n}" + (f" in {w} workers" if w else "")
                + (" pinned" if pin else "") + (", 1st in main" if in_main else "")
                + f", n_steps {total // n}")
        summary = ppo_training(args.env, args.steps, vec_env, n, total // n, w, pin, in_main)
        measured(name, float(summary["steps_per_s"]))
        lines.append(f"round {r + 1}, {name}: {breakdown(summary, n)}")
    return rows, blocks


def _median_range(x: np.ndarray, fmt: str) -> str:
    return f"{np.median(x):{fmt}} ({x.min():{fmt}}-{x.max():{fmt}})"


def _print_rounds(names: list[str], speeds: list[list[float]], ratios: list[list[float]],
                  refs: list[list[float]], ref_ratios: list[list[float]]) -> None:
    """Each row's median and range over the rounds, then every round's figures."""
    # the host's speed drifts between rounds: the ratio to the same round's env alone (or to
    # the reference around the row) is the figure to compare; the range shows how far a row
    # moves from round to round
    v, q = np.array(speeds), np.array(ratios)
    width = max(56, *map(len, names))
    ref_head = f" {'/ HalfCheetah: median (range)':>30s}" if refs else ""
    print(f"{'':{width}s} {'env steps/s: median (range)':>28s} "
          f"{'/ env alone: median (range)':>28s}{ref_head}")
    for i, name in enumerate(names):
        ref_col = f" {_median_range(np.array(ref_ratios)[:, i], '.2f'):>30s}" if refs else ""
        print(f"{name:{width}s} {_median_range(v[:, i], '.0f'):>28s} "
              f"{_median_range(q[:, i], '.2f'):>28s}{ref_col}")
    # each round's figures, so that two rows can be compared round by round (paired)
    print("\nenv steps/s per round (rows in the order above):")
    for r, row in enumerate(speeds):
        print(f"round {r + 1}: " + " ".join(f"{x:6.0f}" for x in row))
    if refs:
        print("HalfCheetahBulletEnv steps/s around each row (the mean of the blocks before and "
              "after it), per round:")
        for r, row in enumerate(refs):
            print(f"round {r + 1}: " + " ".join(f"{x:6.0f}" for x in row))


def _verdicts(names: list[str], speeds: list[list[float]], ratios: list[list[float]],
              ref_ratios: list[list[float]]) -> str:
    """Issue 17's target for every PPO row, three ways, with the rounds that meet it."""
    alone_ratio, ref_ratio = TARGET_STEPS / ENV_ALONE_STEPS, TARGET_STEPS / REFERENCE_STEPS
    out = [f"\nthe target: PPO >= {TARGET_STEPS:,.0f} env steps/s, set where the env alone "
           f"made ~{ENV_ALONE_STEPS:,.0f} and HalfCheetahBulletEnv ~{REFERENCE_STEPS:,.0f}: "
           f">= {TARGET_STEPS:,.0f} absolute, >= {alone_ratio:.2f} x the env alone, >= "
           f"{ref_ratio:.2f} x HalfCheetahBulletEnv (rounds meeting each)"]
    v, q, h = np.array(speeds), np.array(ratios), np.array(ref_ratios)
    n = len(speeds)
    for i, name in enumerate(names):
        if not name.startswith("PPO"):
            continue
        out.append(f"{name}: absolute {int((v[:, i] >= TARGET_STEPS).sum())}/{n}, "
                   f"env alone {int((q[:, i] >= alone_ratio).sum())}/{n} (min "
                   f"{q[:, i].min():.2f}), HalfCheetah {int((h[:, i] >= ref_ratio).sum())}/{n} "
                   f"(min {h[:, i].min():.2f})")
    return "\n".join(out)


if __name__ == "__main__":
    main()
