"""Record whole episodes of every registered env x rover, and compare them with a record.

A refactoring tool (issue 18: "behaviour unchanged"): record before a change, compare after,
on the same machine and build. The record holds, per case (env id, rover, seed), every step's
observation, reward, termination flags and numeric ``info`` values, so a comparison names the
first step and the first quantity that differ and by how many units in the last place.

    python benchmarks/trajectory_record.py --out /tmp/before.npz            # record
    python benchmarks/trajectory_record.py --compare /tmp/before.npz        # after the change

Bit-identity is a property of one machine and one build (compiler, libm, FMA contraction), so
a record is not portable and is not committed; the portable physics checks are in ``tests/``.
The actions are a fixed pseudo-random sequence per seed, biased forward so that the rover
drives, digs and climbs rather than dithering in place.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

import wtim_gym  # noqa: F401  (registers the envs)
from wtim_gym.sim.rover_config import list_rovers

#: env ids whose rover is fixed by the task (no ``rover`` argument)
FIXED_ROVER = {"wtim_gym/SinkageEscapeInching-v0": "mer_inch"}


def cases(steps: int, seeds: tuple[int, ...]) -> list[tuple[str, str, int, int]]:
    """(env id, rover, seed, steps) for every registered env x rover preset."""
    ids = sorted(k for k in gym.registry if k.startswith("wtim_gym/"))
    out = []
    for env_id in ids:
        rovers = [FIXED_ROVER[env_id]] if env_id in FIXED_ROVER else [
            r for r in list_rovers() if r != "mer_inch"]
        out += [(env_id, rover, seed, steps) for rover in rovers for seed in seeds]
    return out


def make(env_id: str, rover: str) -> gym.Env:
    """The env with this rover; a rover the twist interface cannot drive (steered wheels)
    gets ``drive_interface="wheels"``."""
    if env_id in FIXED_ROVER:
        return gym.make(env_id)
    try:
        return gym.make(env_id, rover=rover)
    except ValueError as err:
        if not str(err).startswith("drive_interface = 'twist' is invalid"):
            raise
        return gym.make(env_id, rover=rover, drive_interface="wheels")


def record_case(env_id: str, rover: str, seed: int, steps: int) -> dict[str, np.ndarray]:
    """One episode (at most ``steps`` steps): arrays keyed by quantity, one row per step."""
    env = make(env_id, rover)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    rows: dict[str, list] = {"obs": [np.asarray(obs, dtype=np.float64)]}
    for _ in range(steps):
        a = np.clip(rng.uniform(-1.0, 1.0, env.action_space.shape) + 0.6, -1.0, 1.0)
        obs, reward, terminated, truncated, info = env.step(a.astype(np.float32))
        rows["obs"].append(np.asarray(obs, dtype=np.float64))
        rows.setdefault("reward", []).append(float(reward))
        rows.setdefault("flags", []).append([terminated, truncated])
        for key in sorted(info):
            value = info[key]
            if isinstance(value, (bool, int, float, np.floating, np.integer, np.ndarray)):
                rows.setdefault(f"info.{key}", []).append(np.asarray(value, dtype=np.float64))
        if terminated or truncated:
            break
    env.close()
    return {key: np.asarray(value, dtype=np.float64) for key, value in rows.items()}


def _key(env_id: str, rover: str, seed: int) -> str:
    return f"{env_id.split('/')[1]}|{rover}|{seed}"


def ulps(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between ``a`` and ``b`` in units in the last place of float64."""
    ia = np.ascontiguousarray(a, dtype=np.float64).view(np.int64)
    ib = np.ascontiguousarray(b, dtype=np.float64).view(np.int64)
    def line(i: int) -> int:  # IEEE sign-magnitude order onto a monotone integer line
        return i if i >= 0 else -(2**63) - i
    return float(max((abs(line(x) - line(y)) for x, y in zip(ia.tolist(), ib.tolist(),
                                                             strict=True)), default=0))


def compare(case: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> str | None:
    """None when the two records are bit-identical, else where they first differ."""
    if set(case) != set(ref):
        return f"quantities differ: {sorted(set(case) ^ set(ref))}"
    first: tuple[int, str, float] | None = None
    for key in sorted(case):
        a, b = case[key], ref[key]
        if a.shape != b.shape:
            return f"{key}: shape {a.shape} against {b.shape}"
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        rows = np.flatnonzero(~same.reshape(len(a), -1).all(axis=1)) if a.ndim else (
            np.array([0]) if not same else np.array([], dtype=int))
        if rows.size and (first is None or rows[0] < first[0]):
            step = int(rows[0])
            first = (step, key, ulps(np.atleast_1d(a[step]), np.atleast_1d(b[step])))
    if first is None:
        return None
    return f"first differs at step {first[0]} in {first[1]} ({first[2]:.0f} ulp)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--out", type=Path, help="write the record to this .npz")
    group.add_argument("--compare", type=Path, help="compare with the record in this .npz")
    ap.add_argument("--steps", type=int, default=200, help="steps per episode (at most)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    args = ap.parse_args(argv)
    if args.steps < 1:
        ap.error(f"--steps = {args.steps} is invalid: must be >= 1")
    warnings.simplefilter("ignore")
    ref = np.load(args.compare) if args.compare else None
    store: dict[str, np.ndarray] = {}
    differing = 0
    for env_id, rover, seed, steps in cases(args.steps, tuple(args.seeds)):
        case = record_case(env_id, rover, seed, steps)
        key = _key(env_id, rover, seed)
        n = len(case["obs"]) - 1
        line = f"{key:40s} steps {n:4d}"
        if ref is not None:
            mine = {f.split("#", 1)[1]: ref[f] for f in ref.files if f.startswith(key + "#")}
            verdict = compare(case, mine) if mine else "not in the record"
            differing += verdict is not None
            line += "  identical" if verdict is None else f"  DIFFERS: {verdict}"
        print(line, flush=True)
        store.update({f"{key}#{q}": v for q, v in case.items()})
    if args.out:
        np.savez_compressed(args.out, **store)
        print(f"wrote {args.out}")
        return 0
    print(f"{differing} case(s) differ")
    return 1 if differing else 0


if __name__ == "__main__":
    sys.exit(main())
