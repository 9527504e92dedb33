"""How much benchmark figures move when the last bits of every trajectory change.

A figure that flips with the last bit of a float is not a result. This study evaluates the same
controllers on the same seeds as ``agents.evaluate`` several times:

* ``base``: as documented;
* ``jitter<k>``: with the start pose moved by up to ``--jitter`` (default 1e-12 m and rad, the
  env's ``start_offset``, drawn with seed k): a perturbation of the initial state that a
  different machine's rounding would also make;
* ``libm``: (``--libm``, on x86-64 with glibc) in a subprocess on glibc's non-FMA code paths of
  sin, cos, exp, log, atan2 and pow (``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA``): what an
  x86-64 without FMA computes, PyBullet's and the core's calls included.

For each controller and variant it reports success rate, E/m over all episodes and over the
successful ones, how many seeds changed outcome, and a paired bootstrap of the variant against
``base`` (``agents.compare``). ``--vs A:B`` also compares controllers A and B within every
variant, so that a documented difference and its interval can be checked against each one.

Command line::

    python -m agents.perturbation --env wtim_gym/SinkageEscape-v0 --policy naive=open_loop \\
        --policy slip=heuristic:slip --episodes 100 --seed 2000 --draws 2 --libm \\
        --vs slip:naive --out runs/perturb_sinkage

writes ``perturbation.json`` and ``perturbation.md`` to ``--out`` and prints the Markdown.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import fmt_or_dash as _f
from agents.cli import jsonable, positive_int, run
from agents.compare import paired_bootstrap

__all__ = ["LIBM_TUNABLES", "evaluate_variant", "perturbation_study", "format_study", "main"]

#: glibc's x86-64 libm without its FMA/AVX2 variants (what a CPU without them runs)
LIBM_TUNABLES = "glibc.cpu.hwcaps=-AVX2,-FMA"


def start_offset(jitter: float, draw: int) -> tuple[float, float, float]:
    """The start-pose offset (x, y, yaw) of draw ``draw``: uniform in ±``jitter``."""
    return tuple(float(v) for v in np.random.default_rng(draw).uniform(-1.0, 1.0, 3) * jitter)


def evaluate_variant(env_id: str, policies: Mapping[str, str], seeds: Sequence[int],
                     env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Every controller (label -> ``agents.evaluate`` policy spec) on ``seeds``: the
    ``"controllers"`` mapping of an ``agents.evaluate`` results.json (summary and episodes)."""
    from agents.evaluate import evaluate_policy, make_env, make_policy

    env = make_env(env_id, dict(env_kwargs or {}))
    out: dict[str, Any] = {}
    try:
        for label, spec in policies.items():  # a model .zip: deterministic, its stats beside it
            pol = make_policy(spec, env, seed=int(seeds[0]))
            out[label] = evaluate_policy(env, pol, seeds, record=False)
    finally:
        env.close()
    return out


def _libm_variant(env_id: str, policies: Mapping[str, str], seeds: Sequence[int],
                  env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "libm.json"
        cmd = [sys.executable, "-m", "agents.perturbation", "--env", env_id,
               "--episodes", str(len(seeds)), "--seed", str(seeds[0]),
               "--env-kwargs", json.dumps(dict(env_kwargs)), "--only-base", str(path),
               *[a for lab, spec in policies.items() for a in ("--policy", f"{lab}={spec}")]]
        env = {**os.environ, "GLIBC_TUNABLES": LIBM_TUNABLES}
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"the libm variant failed:\n{proc.stderr[-3000:]}")
        return json.loads(path.read_text())


def perturbation_study(env_id: str, policies: Mapping[str, str], seeds: Sequence[int], *,
                       jitter: float = 1e-12, draws: int = 2, libm: bool = False,
                       env_kwargs: Mapping[str, Any] | None = None,
                       versus: Sequence[tuple[str, str]] = ()) -> dict[str, Any]:
    """Evaluate ``policies`` on ``seeds`` in each variant (see the module docstring) and
    compare every variant with ``base``. Returns ``{"variants": {name: controllers},
    "shifts": {label: {variant: ...}}, "versus": {...}}``."""
    if not (0.0 < jitter <= 1e-3):
        raise ValueError(f"jitter = {jitter!r} is invalid: must be in (0, 1e-3] (m and rad)")
    kw = dict(env_kwargs or {})
    if "start_offset" in kw:
        raise ValueError("env_kwargs must not set start_offset: the study draws it")
    for a, b in versus:
        for lab in (a, b):
            if lab not in policies:
                raise ValueError(f"--vs {a}:{b}: no controller {lab!r}; have {sorted(policies)}")
    variants: dict[str, dict[str, Any]] = {"base": evaluate_variant(env_id, policies, seeds, kw)}
    for k in range(1, draws + 1):
        variants[f"jitter{k}"] = evaluate_variant(
            env_id, policies, seeds, {**kw, "start_offset": start_offset(jitter, k)})
    if libm:
        variants["libm"] = _libm_variant(env_id, policies, seeds, kw)
    shifts: dict[str, dict[str, Any]] = {}
    base = variants["base"]
    for label in policies:
        shifts[label] = {}
        for name, ctrl in variants.items():
            if name == "base":
                continue
            both = {"v": ctrl[label], "base": base[label]}
            flips = sum(e["success"] != f["success"] for e, f in
                        zip(ctrl[label]["episodes"], base[label]["episodes"], strict=True))
            rel = [abs(e["energy_per_metre"] / f["energy_per_metre"] - 1.0) for e, f in
                   zip(ctrl[label]["episodes"], base[label]["episodes"], strict=True)
                   if e["energy_per_metre"] and f["energy_per_metre"]]
            shifts[label][name] = {"flips": flips, "max_seed_epm_change": max(rel, default=None),
                                   **paired_bootstrap(both, ["v"], ["base"])}
    vs: dict[str, dict[str, Any]] = {}
    for a, b in versus:
        vs[f"{a} vs {b}"] = {name: paired_bootstrap(ctrl, [a], [b])
                            for name, ctrl in variants.items()}
    return {"env_id": env_id, "seeds": [int(seeds[0]), int(seeds[-1])], "jitter": jitter,
            "env_kwargs": kw, "policies": dict(policies), "variants": variants,
            "shifts": shifts, "versus": vs}


def format_study(study: Mapping[str, Any]) -> str:
    """Markdown tables of a :func:`perturbation_study` result."""
    lines = [f"### {study['env_id']} (seeds {study['seeds'][0]}..{study['seeds'][1]}, "
             f"jitter {study['jitter']:g})", "",
             "| controller | variant | success | E/m (all) [J/m] | E/m (succ.) [J/m] | "
             "flipped seeds | largest change of one seed's E/m | Δ success vs base [95 % CI] | "
             "Δ E/m all vs base [95 % CI] |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for label in study["policies"]:
        for name, ctrl in study["variants"].items():
            s = ctrl[label]["summary"]
            row = [label, name, _f(s["success_rate"], "{:.0%}"),
                   _f(s["energy_per_metre_all"], "{:.1f}"), _f(s["energy_per_metre"], "{:.1f}")]
            if name == "base":
                row += ["–", "–", "–", "–"]
            else:
                sh = study["shifts"][label][name]
                su, em = sh["success"], sh["energy_per_metre_all"]
                row += [str(sh["flips"]), _f(sh["max_seed_epm_change"], "{:.1e}"),
                        f"{100 * su['delta']:+.1f} pts [{100 * su['low']:+.1f}, "
                        f"{100 * su['high']:+.1f}]",
                        f"{100 * em['delta']:+.2f} % [{100 * em['low']:+.2f}, "
                        f"{100 * em['high']:+.2f}]"]
            lines.append("| " + " | ".join(row) + " |")
    for pair, per in study["versus"].items():
        lines += ["", f"{pair}, in each variant:", "",
                  "| variant | Δ success [95 % CI] | Δ E/m all [95 % CI] |", "|---|---:|---:|"]
        for name, c in per.items():
            su, em = c["success"], c["energy_per_metre_all"]
            lines.append(f"| {name} | {100 * su['delta']:+.1f} pts [{100 * su['low']:+.1f}, "
                         f"{100 * su['high']:+.1f}] | {100 * em['delta']:+.2f} % "
                         f"[{100 * em['low']:+.2f}, {100 * em['high']:+.2f}] |")
    return "\n".join(lines)


def _parse_versus(text: str) -> tuple[str, str]:
    a, sep, b = text.partition(":")
    if not (sep and a and b):
        raise argparse.ArgumentTypeError(f"--vs {text!r}: must be A:B (two controller labels)")
    return a, b


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.perturbation",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", required=True, help="environment id")
    ap.add_argument("--policy", action="append", default=[], required=True,
                    help="LABEL=SPEC as in agents.evaluate (random, open_loop, heuristic:NAME, "
                         "model.zip); repeatable")
    ap.add_argument("--episodes", type=positive_int, default=100)
    ap.add_argument("--seed", type=int, default=2000, help="first evaluation seed")
    ap.add_argument("--env-kwargs", default="{}", help="JSON dict passed to gymnasium.make")
    ap.add_argument("--jitter", type=float, default=1e-12,
                    help="start-pose jitter amplitude [m, rad] (default 1e-12)")
    ap.add_argument("--draws", type=positive_int, default=2, help="jittered repetitions")
    ap.add_argument("--libm", action="store_true",
                    help="also the variant on glibc's non-FMA libm (x86-64, glibc)")
    ap.add_argument("--vs", action="append", default=[], type=_parse_versus,
                    help="A:B: compare controllers A and B within every variant")
    ap.add_argument("--out", default=None, help="folder for perturbation.json/.md")
    ap.add_argument("--only-base", default=None, help=argparse.SUPPRESS)  # the libm subprocess
    return run(ap, lambda args: _run(ap, args), argv)


def _run(ap: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    from agents.evaluate import parse_policy_spec

    policies = dict(parse_policy_spec(s) for s in args.policy)
    env_kwargs = json.loads(args.env_kwargs)
    seeds = list(range(args.seed, args.seed + args.episodes))
    if args.only_base:
        ctrl = evaluate_variant(args.env, policies, seeds, env_kwargs)
        Path(args.only_base).write_text(json.dumps(jsonable(ctrl)))
        return 0
    if args.out is None:
        ap.error("--out is required")
    study = perturbation_study(args.env, policies, seeds, jitter=args.jitter, draws=args.draws,
                               libm=args.libm, env_kwargs=env_kwargs, versus=args.vs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "perturbation.json").write_text(json.dumps(jsonable(study), indent=1))
    text = format_study(study)
    (out / "perturbation.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
