"""Paired bootstrap comparison of controllers evaluated on the same seeds.

``agents.evaluate`` runs every controller on the same seeded episodes; this module says how
sure a difference is. It resamples the evaluation *seeds* with replacement (the same resample
for both sides, so the comparison is paired) and reports, for controller (or pooled group) A
against B:

* ``success``: success rate, A − B [fraction];
* ``energy_per_metre_all``: Σ energy / Σ positive distance made good over all episodes, A / B − 1
  (the fair energy figure when success rates differ: failed episodes cost energy too);
* ``energy_per_metre``: mean energy per metre over the successful episodes, A / B − 1;

each with a percentile confidence interval. A group is several labels pooled (e.g. the PPO
training seeds): at each resampled seed all of its episodes count.

Command line::

    python -m agents.compare runs/eval/results.json --group PPO=ppo_s --vs slip --vs naive

(``--group LABEL=PREFIX`` pools the controllers whose labels start with PREFIX; plain labels
work too: ``--group ppo:run/final_model``; ``--json`` for machine-readable output.)
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import jsonable, positive_int, run

__all__ = ["METRICS", "group_members", "paired_bootstrap", "format_comparisons", "main"]

#: metric -> how A is compared with B ("diff": A - B, "ratio": A / B - 1)
METRICS = {"success": "diff", "energy_per_metre_all": "ratio", "energy_per_metre": "ratio"}


def group_members(controllers: Mapping[str, Any], spec: str) -> tuple[str, list[str]]:
    """(name, labels) of ``spec``: ``LABEL=PREFIX`` (every label starting with PREFIX), an
    exact label, or a prefix. Raises ValueError naming the spec if nothing matches."""
    name, key = spec.split("=", 1) if "=" in spec else (spec, spec)
    if key in controllers:
        return name, [key]
    labels = [k for k in controllers if k.startswith(key)]
    if not labels:
        raise ValueError(f"{spec!r} matches no controller; have {sorted(controllers)}")
    return name, labels


def _table(controllers: Mapping[str, Any], labels: Sequence[str], seeds: Sequence[int]
           ) -> dict[str, np.ndarray]:
    """Per (label, seed) arrays of shape (len(labels), len(seeds)) in the order of ``seeds``."""
    cols: dict[str, list[list[float]]] = {k: [] for k in
                                          ("success", "energy", "made_good", "epm")}
    for lab in labels:
        by_seed = {e["seed"]: e for e in controllers[lab]["episodes"]}
        missing = [s for s in seeds if s not in by_seed]
        if missing:
            raise ValueError(f"controller {lab!r} has no episode for seeds {missing[:5]}")
        eps = [by_seed[s] for s in seeds]
        cols["success"].append([float(bool(e["success"])) for e in eps])
        cols["energy"].append([float(e["energy"]) for e in eps])
        cols["made_good"].append([max(float(e["distance_made_good"]), 0.0) for e in eps])
        cols["epm"].append([math.nan if e["energy_per_metre"] is None
                            else float(e["energy_per_metre"]) for e in eps])
    return {k: np.asarray(v, dtype=float) for k, v in cols.items()}


def _metrics(t: dict[str, np.ndarray], idx: np.ndarray) -> np.ndarray:
    """(success rate, E/m over all, E/m over successes) at the seed indices ``idx``."""
    succ = t["success"][:, idx]
    dist = t["made_good"][:, idx].sum()
    epm = t["epm"][:, idx][(succ > 0) & np.isfinite(t["epm"][:, idx])]
    return np.array([succ.mean(),
                     t["energy"][:, idx].sum() / dist if dist > 0 else math.nan,
                     epm.mean() if epm.size else math.nan])


def paired_bootstrap(controllers: Mapping[str, Any], a: Sequence[str], b: Sequence[str], *,
                     n_boot: int = 2000, level: float = 0.95, seed: int = 0
                     ) -> dict[str, Any]:
    """Compare the pooled controllers ``a`` with ``b`` (lists of labels of ``controllers``,
    the ``"controllers"`` mapping of an ``agents.evaluate`` results.json) on the seeds they
    share, resampling seeds ``n_boot`` times.

    Returns ``n_seeds`` (the number of shared seeds) and per metric of :data:`METRICS` a dict
    with ``a``, ``b`` (the values on all seeds), ``delta`` (A − B, or A / B − 1), and ``low``,
    ``high`` (the ``level`` percentile interval of ``delta``; resamples that leave a side
    without the episodes a metric needs are left out of its interval)."""
    if not (isinstance(n_boot, int) and n_boot >= 100):
        raise ValueError(f"n_boot = {n_boot!r}: must be an integer >= 100")
    if not 0.5 <= level < 1.0:
        raise ValueError(f"level = {level!r}: must be in [0.5, 1)")
    for lab in [*a, *b]:
        if lab not in controllers:
            raise ValueError(f"no controller {lab!r}; have {sorted(controllers)}")
    seed_sets = [{e["seed"] for e in controllers[lab]["episodes"]} for lab in [*a, *b]]
    seeds = sorted(set.intersection(*seed_sets))
    if len(seeds) < 2:
        raise ValueError("the controllers share fewer than 2 evaluation seeds")
    ta, tb = _table(controllers, a, seeds), _table(controllers, b, seeds)
    n = len(seeds)
    full = np.arange(n)
    va, vb = _metrics(ta, full), _metrics(tb, full)
    rng = np.random.default_rng(seed)
    deltas = np.empty((n_boot, len(METRICS)))
    with np.errstate(invalid="ignore", divide="ignore"):
        for k in range(n_boot):
            idx = rng.integers(0, n, n)
            ma, mb = _metrics(ta, idx), _metrics(tb, idx)
            deltas[k] = [ma[j] - mb[j] if kind == "diff" else ma[j] / mb[j] - 1.0
                         for j, kind in enumerate(METRICS.values())]
    lo_q, hi_q = 50.0 * (1.0 - level), 50.0 * (1.0 + level)
    out: dict[str, Any] = {"n_seeds": n}
    for j, (name, kind) in enumerate(METRICS.items()):
        col = deltas[:, j][np.isfinite(deltas[:, j])]
        delta = va[j] - vb[j] if kind == "diff" else va[j] / vb[j] - 1.0
        low, high = (np.percentile(col, [lo_q, hi_q]) if col.size else (math.nan, math.nan))
        out[name] = {"a": float(va[j]), "b": float(vb[j]), "delta": float(delta),
                     "low": float(low), "high": float(high)}
    return out


def format_comparisons(rows: Sequence[tuple[str, str, dict[str, Any]]],
                       level: float = 0.95) -> str:
    """Markdown table of ``(name A, name B, paired_bootstrap(...))`` rows."""
    pct = f"{100 * level:.0f} %"
    lines = [f"| A vs B | seeds | success A / B | Δ success [{pct} CI] | E/m all A / B [J/m] "
             f"| Δ E/m all [{pct} CI] | E/m succ. A / B [J/m] | Δ E/m succ. [{pct} CI] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]

    def fmt(m: dict[str, float], kind: str) -> str:
        if kind == "diff":
            return (f"{100 * m['delta']:+.1f} pts [{100 * m['low']:+.1f}, "
                    f"{100 * m['high']:+.1f}]")
        return f"{100 * m['delta']:+.1f} % [{100 * m['low']:+.1f}, {100 * m['high']:+.1f}]"

    for a, b, c in rows:
        s, e, m = c["success"], c["energy_per_metre_all"], c["energy_per_metre"]
        lines.append(f"| {a} vs {b} | {c['n_seeds']} "
                     f"| {100 * s['a']:.0f} % / {100 * s['b']:.0f} % | {fmt(s, 'diff')} "
                     f"| {e['a']:.0f} / {e['b']:.0f} | {fmt(e, 'ratio')} "
                     f"| {m['a']:.0f} / {m['b']:.0f} | {fmt(m, 'ratio')} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.compare",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("results", help="results.json of agents.evaluate")
    ap.add_argument("--group", action="append", required=True,
                    help="controller A: a label, a label prefix, or NAME=PREFIX (pooled); "
                         "repeatable")
    ap.add_argument("--vs", action="append", required=True,
                    help="controller B (same forms); repeatable")
    ap.add_argument("--n-boot", type=positive_int, default=2000)
    ap.add_argument("--level", type=float, default=0.95)
    ap.add_argument("--seed", type=int, default=0, help="seed of the resampling")
    ap.add_argument("--json", action="store_true", help="print JSON instead of Markdown")
    return run(ap, lambda args: _run(ap, args), argv)


def _run(ap: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    controllers = json.loads(Path(args.results).read_text())["controllers"]
    rows = []
    for ga in args.group:
        name_a, a = group_members(controllers, ga)
        for gb in args.vs:
            name_b, b = group_members(controllers, gb)
            rows.append((name_a, name_b, paired_bootstrap(
                controllers, a, b, n_boot=args.n_boot, level=args.level, seed=args.seed)))
    if args.json:
        print(json.dumps(jsonable([{"a": a, "b": b, **c} for a, b, c in rows]), indent=1))
    else:
        print(format_comparisons(rows, args.level))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
