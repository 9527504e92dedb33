"""The benchmark table: normalized scores aggregated with rliable (Agarwal et al. 2021).

::

    python -m agents.benchmark_table runs/eval/se_v1/results.json \\
        --group PPO=ppo_s --reference heuristic:slip --out docs/figures/benchmark_se_v1

Input: ``results.json`` files of :mod:`agents.evaluate` (one or several envs; each controller's
per-episode returns on the protocol's seeds). Labels starting with a ``--group`` prefix are the
runs (training seeds) of one algorithm and are pooled under the group's name; every other label
is a controller of its own.

Each episode's return becomes a normalized score (:func:`wtim_gym.benchmark.normalized_score`:
random = 0, the task's reference controller = 100). Per controller and env the table gives:

* the success rate with a 95 % Wilson interval over the episodes;
* the mean and the interquartile mean (IQM) of the normalized score, each with a 95 %
  stratified-bootstrap interval (rliable's ``get_interval_estimates``, 2,000 resamples) over
  the evaluation episodes (for a group: the episodes of all its runs);
* for a group, each run's success rate and mean score, so that the spread between training
  seeds is visible beside the pooled interval;
* the energy per metre of the successful episodes [J/m];
* the probability of improvement P(X > reference) of each controller's episode scores over
  the reference's (rliable's Mann-Whitney estimate), with a bootstrap interval.

It writes ``table.md``, ``table.json`` and ``performance_profile.png`` (the fraction of
episodes scoring above each threshold τ, per env). Needs the ``benchmark`` extra
(``pip install -e ".[benchmark]"``: rliable).
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import jsonable, positive_int, run

__all__ = ["build_table", "load_scores", "main", "wilson_interval"]

BOOTSTRAP_REPS = 2000
CONFIDENCE = 0.95


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate (successes of n trials)."""
    if n <= 0:
        raise ValueError(f"n = {n!r} is invalid: must be a positive number of trials")
    p = successes / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if successes == 0 else max(0.0, mid - half)
    hi = 1.0 if successes == n else min(1.0, mid + half)
    return lo, hi


def _parse_groups(items: Sequence[str]) -> dict[str, str]:
    groups = {}
    for item in items:
        name, sep, prefix = item.partition("=")
        if not sep or not name or not prefix:
            raise ValueError(f"--group {item!r} is invalid: must be NAME=LABEL_PREFIX")
        groups[name] = prefix
    return groups


def load_scores(paths: Sequence[str | Path], groups: dict[str, str]) -> dict[str, Any]:
    """``{env_id: {controller: {"runs": {label: [episode dicts]}}}}`` from results files, with
    the labels of each group pooled under its name; the episodes gain ``score``."""
    from wtim_gym.benchmark import normalized_score

    out: dict[str, Any] = {}
    for path in paths:
        data = json.loads(Path(path).read_text())
        env_id = data.get("meta", {}).get("env_id")
        if not env_id:
            raise ValueError(f"{path}: no meta.env_id (not a results.json of agents.evaluate)")
        table = out.setdefault(env_id, {})
        for label, res in data["controllers"].items():
            name = next((g for g, pre in groups.items() if label.startswith(pre)), label)
            eps = [dict(e, score=float(normalized_score(env_id, e["return"])))
                   for e in res["episodes"]]
            runs = table.setdefault(name, {"runs": {}})["runs"]
            if label in runs:
                raise ValueError(f"{path}: controller {label!r} of {env_id} given twice")
            runs[label] = eps
    for env_id, table in out.items():  # every controller on the same seeds
        seeds = None
        for entry in table.values():
            for label, eps in entry["runs"].items():
                s = sorted(e["seed"] for e in eps)
                if seeds is None:
                    seeds = s
                elif s != seeds:
                    raise ValueError(f"{env_id}: {label!r} was evaluated on other seeds than "
                                     "the rest; the table compares the same episodes")
    return out


def _intervals(rly, metrics, x, ref, reps, seed):
    point, ci = rly.get_interval_estimates(
        {"x": x}, lambda s: np.array([metrics.aggregate_mean(s), metrics.aggregate_iqm(s)]),
        reps=reps, confidence_interval_size=CONFIDENCE, random_state=np.random.RandomState(seed))
    p_point, p_ci = rly.get_interval_estimates(
        {"x,ref": (x, ref)}, metrics.probability_of_improvement, reps=reps,
        confidence_interval_size=CONFIDENCE, random_state=np.random.RandomState(seed))
    return point, ci, p_point, p_ci


def build_table(scores: dict[str, Any], reference: str, seed: int = 0,
                reps: int = BOOTSTRAP_REPS) -> dict[str, Any]:
    """The table's figures (see the module docstring) per env and controller; ``reps``
    bootstrap resamples per interval, drawn from a RandomState seeded with ``seed``."""
    from rliable import library as rly
    from rliable import metrics

    rng_seed = int(seed)
    result: dict[str, Any] = {}
    for env_id, table in scores.items():
        if reference not in table:
            raise ValueError(f"{env_id}: no reference controller {reference!r} among "
                             f"{sorted(table)}")
        ref = np.array([[e["score"]] for eps in table[reference]["runs"].values() for e in eps])
        rows = {}
        for name, entry in table.items():
            eps = [e for run_eps in entry["runs"].values() for e in run_eps]
            x = np.array([[e["score"]] for e in eps])
            n_succ = sum(bool(e["success"]) for e in eps)
            with warnings.catch_warnings():  # rliable passes arch a RandomState, as arch 7 warns
                warnings.filterwarnings("ignore", "random_state is deprecated", FutureWarning)
                point, ci, p_point, p_ci = _intervals(rly, metrics, x, ref, reps, rng_seed)
            epm = [e["energy_per_metre"] for e in eps if e["success"]
                   and e.get("energy_per_metre") is not None]
            rows[name] = {
                "runs": len(entry["runs"]), "episodes": len(eps),
                "success_rate": n_succ / len(eps),
                "success_ci": wilson_interval(n_succ, len(eps)),
                "score_mean": float(point["x"][0]), "score_mean_ci": ci["x"][:, 0].tolist(),
                "score_iqm": float(point["x"][1]), "score_iqm_ci": ci["x"][:, 1].tolist(),
                "p_improvement": float(np.ravel(p_point["x,ref"])[0]),
                "p_improvement_ci": np.ravel(p_ci["x,ref"]).tolist(),
                "energy_per_metre": float(np.mean(epm)) if epm else None,
                "per_run": {label: {"success_rate": float(np.mean([e["success"] for e in r])),
                                    "score_mean": float(np.mean([e["score"] for e in r]))}
                            for label, r in entry["runs"].items()},
            }
        result[env_id] = rows
    return result


def format_table(table: dict[str, Any], reference: str) -> str:
    lines = []
    for env_id, rows in table.items():
        lines += [f"### {env_id}", "",
                  "| controller | runs × episodes | success [95 % CI] | score mean [95 % CI] | "
                  f"score IQM [95 % CI] | P(> {reference}) [95 % CI] | E/m (succ.) [J/m] |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        for name, r in rows.items():
            lo, hi = r["success_ci"]
            m_lo, m_hi = r["score_mean_ci"]
            i_lo, i_hi = r["score_iqm_ci"]
            p_lo, p_hi = r["p_improvement_ci"]
            epm = "–" if r["energy_per_metre"] is None else f"{r['energy_per_metre']:.0f}"
            lines.append(
                f"| {name} | {r['runs']} × {r['episodes'] // r['runs']} | "
                f"{r['success_rate']:.0%} [{lo:.0%}, {hi:.0%}] | "
                f"{r['score_mean']:.1f} [{m_lo:.1f}, {m_hi:.1f}] | "
                f"{r['score_iqm']:.1f} [{i_lo:.1f}, {i_hi:.1f}] | "
                f"{r['p_improvement']:.2f} [{p_lo:.2f}, {p_hi:.2f}] | {epm} |")
        per_run = [(n, r["per_run"]) for n, r in rows.items() if r["runs"] > 1]
        for name, runs in per_run:
            parts = ", ".join(f"{label} {v['success_rate']:.0%} / {v['score_mean']:.1f}"
                              for label, v in runs.items())
            lines += ["", f"{name} per run (success / mean score): {parts}."]
        lines.append("")
    return "\n".join(lines)


def plot_profiles(scores: dict[str, Any], path: Path,
                  controllers: Sequence[str] | None = None) -> Path:
    """Performance profiles (fraction of episodes with a normalized score > τ), one panel per
    env; ``controllers``: the ones to draw (default: all)."""
    from rliable import library as rly

    from agents.evaluate import pyplot, save_figure

    plt = pyplot()

    envs = list(scores)
    fig, axes = plt.subplots(1, len(envs), figsize=(5.5 * len(envs), 3.8), squeeze=False)
    taus = np.linspace(-20.0, 140.0, 161)
    for ax, env_id in zip(axes[0], envs, strict=True):
        table = scores[env_id]
        sd = {name: np.array([[e["score"]] for eps in entry["runs"].values() for e in eps])
              for name, entry in table.items() if controllers is None or name in controllers}
        prof, _ = rly.create_performance_profile(sd, taus)
        for k, (name, y) in enumerate(prof.items()):
            ax.plot(taus, y, label=name, ls=("-", "--", ":", "-.")[k // 10 % 4])
        ax.set_xlabel("normalized score τ (random 0, reference 100)")
        ax.set_ylabel("fraction of episodes > τ")
        ax.set_title(env_id, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=110)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.benchmark_table", description=__doc__
                                 .split("\n\n")[0])
    ap.add_argument("results", nargs="+", help="results.json files of agents.evaluate")
    ap.add_argument("--group", action="append", default=[],
                    help="NAME=LABEL_PREFIX: pool the labels with that prefix as runs of NAME")
    ap.add_argument("--reference", default="heuristic:slip",
                    help="the controller the probability of improvement compares with")
    ap.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    ap.add_argument("--reps", type=positive_int, default=BOOTSTRAP_REPS,
                    help="bootstrap resamples per interval")
    ap.add_argument("--plot", default=None,
                    help="comma-separated controllers to draw in the profiles (default: all)")
    ap.add_argument("--out", required=True, help="output folder")
    return run(ap, _run, argv)


def _run(args: argparse.Namespace) -> int:
    scores = load_scores(args.results, _parse_groups(args.group))
    table = build_table(scores, args.reference, args.seed, args.reps)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    md = format_table(table, args.reference)
    (out / "table.md").write_text(md)
    (out / "table.json").write_text(json.dumps(jsonable(table), indent=1))
    names = [n.strip() for n in args.plot.split(",")] if args.plot else None
    if names:
        known = {n for table in scores.values() for n in table}
        unknown = sorted(set(names) - known)
        if unknown:
            raise ValueError(f"--plot: unknown controller(s) {unknown}; known: {sorted(known)}")
    plot_profiles(scores, out / "performance_profile.png", names)
    print(md)
    print(f"wrote {out / 'table.md'}, {out / 'table.json'}, {out / 'performance_profile.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
