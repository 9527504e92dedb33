"""Evaluate controllers (trained PPO models, heuristics, random) on seeded episodes.

Everything measured here comes from the environment's ``info`` dict (never from the simulation
behind it), so the numbers mean the same for every controller and for users' own agents.

Examples::

    # heuristics and random on the same 10 seeds, a Markdown + JSON table and trace plots
    python -m agents.evaluate --env wtim_gym/SinkageEscape-v0 \\
        --policy random --policy open_loop --policy heuristic:traction \\
        --episodes 10 --out runs/eval/sinkage

    # a trained model (its VecNormalize statistics are found next to it)
    python -m agents.evaluate --env wtim_gym/SinkageEscape-v0 \\
        --policy runs/ppo_sinkage_s0/final_model.zip --episodes 10 --out runs/eval/ppo

    # several result files in one table, PPO seeds pooled into one row
    python -m agents.evaluate --merge runs/eval/sinkage/results.json runs/eval/ppo/results.json \\
        --pool ppo --out runs/eval/table

    # learning curves of training runs (monitor + periodic-evaluation logs)
    python -m agents.evaluate --learning-curve runs/ppo_sinkage_s0 runs/ppo_sinkage_s1 \\
        --out runs/eval/curves

Policy specs (``--policy``): ``random``, ``open_loop`` (constant full forward command:
``heuristic:naive``), ``heuristic:<name>`` (a controller of :mod:`agents.heuristics`, for
wtim_gym envs only; ``heuristic:slip:cruise=0.6,slip_target=0.2`` sets its parameters), or a
path to an SB3 model ``.zip`` (its VecNormalize statistics beside it: ``<stem>_vecnormalize.pkl``,
``best_vecnormalize.pkl`` for ``best_model.zip``, or ``vecnormalize.pkl``; or
``--vecnormalize``), or ``rllib:<checkpoint folder>`` (an RLlib PPO checkpoint of
:mod:`agents.rllib_train`, acting deterministically; :mod:`agents.rllib_policy`, needs the
``rllib`` extra). A model trained with an ``env_wrapper`` (residual or set-point action,
:mod:`agents.wrappers`; read from the training's ``config.json`` or ``<stem>_config.json``
beside the model) is run through the matching policy on the plain environment. A label may be
given as ``label=spec``. Every policy exposes ``act(obs, info) -> action`` and ``reset()``.

Episodes, their metrics and the summary row come from :mod:`agents.rollout` (its docstring
defines every metric: success, return, time and time to goal from the first step, energy,
distance made good, energy per metre, cost of transport, slip, sinkage, current); the same
functions serve ``agents.heuristics``, ``agents.power_report`` and the training's periodic
evaluation, and are re-exported here (``run_episode``, ``summarise``, ``evaluate_policy``,
``RandomPolicy``).
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import pickle
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import fmt_or_dash as _f
from agents.cli import jsonable, positive_int, run
from agents.rollout import (  # noqa: F401  (MIN_DISTANCE: part of this module's API)
    MIN_DISTANCE,
    RandomPolicy,
    evaluate_policy,
    run_episode,
    summarise,
)

__all__ = [
    "RandomPolicy",
    "SB3Policy",
    "evaluate_policy",
    "format_markdown",
    "load_learning_curves",
    "make_env",
    "make_policy",
    "merge_results",
    "parse_policy_spec",
    "plot_learning_curves",
    "plot_traces",
    "run_episode",
    "summarise",
]

#: ``info`` keys the Monitor wrapper logs at the end of each training episode.
MONITOR_INFO_KEYS = ("is_success", "episode_energy", "episode_energy_per_metre",
                     "distance_made_good")


# ---------------------------------------------------------------------------------- env
def git_commit() -> str | None:
    """The commit of the checkout these modules run from (recorded with every result)."""
    import subprocess

    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              check=True, cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def make_env(env_id: str, env_kwargs: dict[str, Any] | None = None, **make_kwargs: Any):
    """``gymnasium.make`` after registering the wtim_gym environments."""
    import gymnasium as gym

    import wtim_gym  # noqa: F401  (registers the environments)

    return gym.make(env_id, **(env_kwargs or {}), **make_kwargs)


# ---------------------------------------------------------------------------------- policies
def _sb3_algorithm(path: Path):
    """SB3's algorithm class of a saved model: SAC if its policy class is SAC's, else PPO."""
    import zipfile

    from stable_baselines3 import PPO, SAC

    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
        module = str(data.get("policy_class", {}).get("__module__", ""))
    except (zipfile.BadZipFile, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: not a stable-baselines3 model ({exc})") from None
    return SAC if ".sac." in module else PPO


class SB3Policy:
    """A stable-baselines3 model as ``act(obs, info)``: observations are normalised with the
    saved VecNormalize statistics (if any) before ``model.predict``."""

    def __init__(self, model, normalize_obs: Callable[[np.ndarray], np.ndarray] | None = None,
                 deterministic: bool = True) -> None:
        self.model = model
        self.normalize_obs = normalize_obs
        self.deterministic = deterministic

    @classmethod
    def load(cls, path: str | Path, vecnormalize: str | Path | None = None,
             deterministic: bool = True) -> SB3Policy:
        """A PPO or SAC model (which one: read from the zip's policy class)."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no trained model at {path}")
        if vecnormalize and not Path(vecnormalize).is_file():
            raise FileNotFoundError(f"no VecNormalize statistics at {vecnormalize}")
        model = _sb3_algorithm(path).load(path, device="cpu")
        norm = None
        cand = [Path(vecnormalize)] if vecnormalize else [
            path.with_name(path.stem + "_vecnormalize.pkl"),
            path.with_name(path.stem.replace("model", "vecnormalize") + ".pkl"),
            path.with_name("vecnormalize.pkl")]
        for c in cand:
            if c.is_file():
                with open(c, "rb") as f:
                    vn = pickle.load(f)
                norm = vn.normalize_obs
                break
        else:
            if vecnormalize:
                raise FileNotFoundError(vecnormalize)
        return cls(model, norm, deterministic)

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs, info=None) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float64)
        if self.normalize_obs is not None:
            o = self.normalize_obs(o)
        action, _ = self.model.predict(o, deterministic=self.deterministic)
        return action


def training_config(model_path: str | Path) -> dict[str, Any] | None:
    """The ``config.json`` that ``agents.train`` wrote beside a model (``<stem>_config.json``
    or ``config.json`` in its folder), or None."""
    path = Path(model_path)
    for c in (path.with_name(path.stem + "_config.json"), path.with_name("config.json")):
        if c.is_file():
            return json.loads(c.read_text())
    return None


#: env config keys that change what a policy sees or commands (its observation and action,
#: and how long an action lasts)
INTERFACE_KEYS = ("observation", "terrain_observation", "drive_interface", "control",
                  "command_rate_limit", "control_rate", "rover")


def _same_setting(trained: Any, here: Any) -> bool:
    """Whether an env config value ``here`` is what the training's ``env_kwargs`` value
    ``trained`` set: equal, or for a mapping (e.g. ``terrain_observation``), which the env
    merges into its defaults, every key of ``trained`` the same in ``here``."""
    if isinstance(trained, Mapping) and isinstance(here, Mapping):
        return all(k in here and _same_setting(v, here[k]) for k, v in trained.items())
    return bool(trained == here)


def trained_interface(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The :data:`INTERFACE_KEYS` settings a model was trained with, from its training config
    (``agents.train``'s ``config.json``): its ``env_kwargs``, and for the keys they leave out
    the defaults of the env it was trained on (``env_id``), so that a model trained on
    HillsideTraversal-v1 (2.5 Hz by default) is told from one trained on v0 (10 Hz). With a
    ``config`` file among the ``env_kwargs``, or an env id that is not one of
    :data:`wtim_gym.envs.ENVS`, only the ``env_kwargs`` themselves."""
    from wtim_gym.envs import ENVS

    kwargs = (cfg.get("hyperparams") or {}).get("env_kwargs") or {}
    out = {k: v for k, v in kwargs.items() if k in INTERFACE_KEYS}
    env_id = cfg.get("env_id")
    if "config" in kwargs or not isinstance(env_id, str) or env_id not in ENVS:
        return out
    module, _, name = ENVS[env_id][0].partition(":")
    defaults = getattr(importlib.import_module(module), name).default_config()
    return {**{k: defaults[k] for k in INTERFACE_KEYS if k in defaults}, **out}


def wrap_trained(policy: SB3Policy, model_path: str | Path, env):
    """``policy`` as the environment's policy: a model trained with an ``env_wrapper`` (its
    training config says so) is run through the matching policy of :mod:`agents.wrappers`. A
    model trained with settings of :data:`INTERFACE_KEYS` (:func:`trained_interface`: e.g.
    ``observation="terrain"``, or another control rate) other than ``env``'s is refused, naming
    them (reward weights may differ)."""
    from agents.wrappers import wrap_policy, wrapper_spec

    cfg = training_config(model_path)
    hp = (cfg or {}).get("hyperparams") or {}
    trained_on = trained_interface(cfg or {})
    here = env.unwrapped.config
    mismatch = {k: (v, here.get(k)) for k, v in trained_on.items()
                if k in here and not _same_setting(v, here[k])}
    if mismatch:
        want = ", ".join(f"{k}={v!r} (this env: {h!r})" for k, (v, h) in mismatch.items())
        fix = json.dumps({k: v for k, (v, _) in mismatch.items()})
        raise ValueError(f"{model_path} was trained with settings this env lacks: {want}; make "
                         f"the env with them (agents.evaluate --env-kwargs '{fix}')")
    wrapper = hp.get("env_wrapper")
    return wrap_policy(policy, env, wrapper_spec(wrapper) if wrapper is not None else None)


def _heuristic(spec: str, env):
    """``name`` or ``name:key=value,key=value`` (values parsed as YAML) of agents.heuristics."""
    import yaml

    from agents import heuristics

    name, _, params = spec.partition(":")
    kwargs = {}
    for item in filter(None, params.split(",")):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"heuristic:{spec}: parameters must be key=value, got {item!r}")
        kwargs[key.strip()] = yaml.safe_load(value)
    if not hasattr(env.unwrapped, "command_from_wheels"):
        spec_id = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
        raise ValueError(f"heuristic:{spec} needs a wtim_gym environment, got {spec_id}")
    try:
        return heuristics.make_policy(name, env, **kwargs)
    except TypeError as exc:
        raise ValueError(f"heuristic:{spec}: {exc}") from None


def make_policy(spec: str, env, seed: int = 0):
    """A policy from a spec string (see the module docstring) for ``env``."""
    if spec == "random":
        return RandomPolicy(env.action_space, seed)
    if spec in ("open_loop", "constant", "full"):
        return _heuristic("naive", env)
    if spec.startswith("heuristic:"):
        return _heuristic(spec.split(":", 1)[1], env)
    if spec.startswith("rllib:"):
        from agents.rllib_policy import RLlibPolicy

        return RLlibPolicy.load(spec.split(":", 1)[1], env.action_space)
    if spec.endswith(".zip") or Path(spec).suffix == ".zip" or Path(spec + ".zip").is_file():
        path = Path(spec if spec.endswith(".zip") else spec + ".zip")
        return wrap_trained(SB3Policy.load(path), path, env)
    raise ValueError(f"unknown policy spec {spec!r}: random, open_loop, heuristic:<name>, "
                     "rllib:<checkpoint> or a model .zip")


# ---------------------------------------------------------------------------------- tables
#: Columns of the results table: (summary key, header, format[, scale]).
COLUMNS = [
    ("success_rate", "success", "{:.0%}"),
    ("time_to_goal", "time to goal [s]", "{:.1f}"),
    ("energy", "energy [J]", "{:.0f}"),
    ("distance_made_good", "made good [m]", "{:.2f}"),
    ("energy_per_metre", "E/m (succ.) [J/m]", "{:.0f}"),
    ("energy_per_metre_all", "E/m (all) [J/m]", "{:.0f}"),
    ("cost_of_transport", "CoT (succ.)", "{:.2f}"),
    ("mean_slip", "mean slip", "{:.2f}"),
    ("peak_slip", "peak slip", "{:.2f}"),
    ("peak_sinkage", "peak sinkage [cm]", "{:.1f}", 100.0),
    ("peak_current", "peak current [A]", "{:.1f}"),
    ("return", "return", "{:.1f}"),
]


def format_markdown(results: dict[str, dict[str, Any]], title: str | None = None) -> str:
    """A Markdown table, one row per controller (``results[label]["summary"]``)."""
    lines = [f"### {title}", ""] if title else []
    lines.append("| controller | " + " | ".join(c[1] for c in COLUMNS) + " |")
    lines.append("|---|" + "---:|" * len(COLUMNS))
    for label, res in results.items():
        s = res["summary"]
        lines.append(f"| {label} | " + " | ".join(_f(s.get(c[0]), *c[2:]) for c in COLUMNS)
                     + " |")
    return "\n".join(lines) + "\n"


def write_results(results: dict[str, dict[str, Any]], out: Path, meta: dict[str, Any],
                  traces: bool = False) -> None:
    """``results.json`` (summaries, per-episode metrics, ``meta``) and ``results.md``."""
    out.mkdir(parents=True, exist_ok=True)
    data = {"meta": meta, "controllers": {}}
    for label, res in results.items():
        eps = [{k: v for k, v in e.items() if traces or k != "trace"} for e in res["episodes"]]
        data["controllers"][label] = {"summary": res["summary"], "episodes": eps}
    (out / "results.json").write_text(json.dumps(jsonable(data), indent=1))
    md = format_markdown(results, meta.get("env_id"))
    seeds = meta.get("seeds")
    if seeds:
        md += f"\nEvaluation seeds: {seeds[0]}..{seeds[-1]} ({len(seeds)} episodes).\n"
    (out / "results.md").write_text(md)


# ---------------------------------------------------------------------------------- plots
def pyplot():
    """matplotlib's pyplot on the non-interactive Agg backend (figures go to files)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: Path, dpi: int) -> Path:
    """Lay ``fig`` out tightly, write it to ``path`` (its folder made if need be) and close it."""
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path


def plot_traces(results: dict[str, dict[str, Any]], path: Path, episode: int = 0,
                title: str | None = None) -> Path:
    """Speed, mean |slip|, peak sinkage and electrical power of one episode per controller."""
    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(7, 7.5), sharex=True)
    panels = [("speed", "path speed [m/s]", 1.0), ("slip", "mean |slip|", 1.0),
              ("sinkage", "max sinkage [cm]", 100.0), ("power", "power [W]", 1.0)]
    for label, res in results.items():
        eps = res["episodes"]
        if not eps or "trace" not in eps[min(episode, len(eps) - 1)]:
            continue
        tr = eps[min(episode, len(eps) - 1)]["trace"]
        for ax, (key, _, scale) in zip(axes, panels, strict=True):
            ax.plot(tr["time"], np.asarray(tr[key]) * scale, lw=1.0, label=label)
    for ax, (_, ylabel, _) in zip(axes, panels, strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(fontsize=8, loc="best")
    if title:
        axes[0].set_title(title)
    return save_figure(fig, path, dpi=90)


def _read_monitor(path: Path) -> dict[str, np.ndarray]:
    with open(path) as f:
        first = f.readline()
        if not first.startswith("#"):
            f.seek(0)
        rows = list(csv.DictReader(f))
    out: dict[str, np.ndarray] = {}
    for key in rows[0].keys() if rows else []:
        vals = []
        for r in rows:
            try:
                vals.append(float(r[key]) if r[key] not in ("", "None") else math.nan)
            except ValueError:
                vals.append(1.0 if r[key] == "True" else 0.0 if r[key] == "False" else math.nan)
        out[key] = np.asarray(vals)
    return out


def load_learning_curves(run_dir: str | Path) -> dict[str, Any]:
    """A training run's curves: episodes from its Monitor CSVs (return, success, energy/m vs the
    cumulative env steps), and its periodic evaluations (``eval/evaluations.json``)."""
    run_dir = Path(run_dir)
    files = sorted(run_dir.glob("monitor/*.monitor.csv"))
    eps: list[tuple[float, float, float, float]] = []  # (wall t, r, l, success)
    extra: list[float] = []
    for fpath in files:
        m = _read_monitor(fpath)
        if not m:
            continue
        succ = m.get("is_success", np.full_like(m["r"], math.nan))
        epm = m.get("episode_energy_per_metre", np.full_like(m["r"], math.nan))
        for i in range(len(m["r"])):
            eps.append((m["t"][i], m["r"][i], m["l"][i], succ[i]))
            extra.append(epm[i])
    order = np.argsort([e[0] for e in eps]) if eps else np.array([], dtype=int)
    arr = np.asarray(eps, dtype=float).reshape(-1, 4)[order]
    epm_arr = np.asarray(extra, dtype=float)[order] if extra else np.array([])
    curves: dict[str, Any] = {
        "timesteps": np.cumsum(arr[:, 2]) if len(arr) else np.array([]),
        "return": arr[:, 1] if len(arr) else np.array([]),
        "success": arr[:, 3] if len(arr) else np.array([]),
        "energy_per_metre": epm_arr,
        "eval": None,
    }
    ev = run_dir / "eval" / "evaluations.json"
    if ev.is_file():
        curves["eval"] = json.loads(ev.read_text())
    return curves


def _smooth(y: np.ndarray, k: int) -> np.ndarray:
    if len(y) < k or k <= 1:
        return y
    c = np.convolve(np.nan_to_num(y), np.ones(k) / k, mode="valid")
    return np.r_[np.full(k - 1, np.nan), c]


def plot_learning_curves(run_dirs: Sequence[str | Path], path: Path, title: str | None = None,
                         baselines: dict[str, dict[str, float]] | None = None,
                         smooth: int = 10) -> Path:
    """Training episode return (smoothed, per run) and the periodic evaluations' success rate,
    distance made good and energy per metre made good (Σ E / Σ d) vs env steps, with the wall
    time on a top axis (the runs' mean ``steps_per_s`` from ``train_summary.json``, when they
    have one).

    ``baselines`` maps a label to reference values (keys ``return``, ``success_rate``,
    ``distance_made_good``, ``energy_per_metre_all``) drawn as dashed lines."""
    plt = pyplot()
    fig, axs = plt.subplots(2, 2, figsize=(9, 5.6))
    axes = axs.ravel()
    keys = [None, "success_rate", "distance_made_good", "energy_per_metre_all"]
    for i, rd in enumerate(run_dirs):
        c = load_learning_curves(rd)
        color = f"C{i}"
        name = Path(rd).name
        if len(c["timesteps"]):
            axes[0].plot(c["timesteps"], _smooth(c["return"], smooth), color=color, lw=1,
                         label=name)
        ev = c["eval"]
        if ev:
            t = [e["timesteps"] for e in ev]
            for ax, k in zip(axes[1:], keys[1:], strict=True):
                ax.plot(t, [e.get(k) if e.get(k) is not None else np.nan for e in ev], "o-",
                        color=color, ms=3, lw=1)
    for j, (label, vals) in enumerate((baselines or {}).items()):
        for ax, k in zip(axes, ["return", *keys[1:]], strict=True):
            v = vals.get(k)
            if v is not None:
                ax.axhline(v, ls="--", lw=0.8, color=f"C{len(run_dirs) + j}", label=label)
    axes[0].set_ylabel("training episode return")
    axes[1].set_ylabel("eval success rate")
    axes[1].set_ylim(-0.05, 1.05)
    axes[2].set_ylabel("eval distance made good [m]")
    axes[3].set_ylabel("eval energy / metre made good [J/m]")
    axes[3].set_yscale("log")
    rates = []
    for rd in run_dirs:
        f = Path(rd) / "train_summary.json"
        if f.is_file():
            sps = json.loads(f.read_text()).get("steps_per_s")
            if isinstance(sps, int | float) and sps > 0:
                rates.append(float(sps))
    rate = float(np.mean(rates)) if rates else None
    for ax in axes:
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        if rate is not None:
            top = ax.secondary_xaxis("top", functions=(lambda n, r=rate: n / r / 60.0,
                                                       lambda m, r=rate: m * 60.0 * r))
            top.set_xlabel("wall time [min]", fontsize=7)
            top.tick_params(labelsize=7)
    axes[0].legend(fontsize=6, ncol=2)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi=72)


def merge_results(paths: Sequence[str | Path], pool: Sequence[str] = ()) -> tuple[
        dict[str, dict[str, Any]], dict[str, Any]]:
    """Controllers of several ``results.json`` files in one table (they must share the env and
    the seeds); each prefix in ``pool`` adds a row ``<prefix> (pooled)`` summarising the
    episodes of every controller whose label starts with it (e.g. PPO over its seeds);
    ``"label=prefix"`` names the row."""
    results: dict[str, dict[str, Any]] = {}
    meta: dict[str, Any] | None = None
    for p in paths:
        d = json.loads(Path(p).read_text())
        if meta is None:
            meta = dict(d["meta"])
        elif (d["meta"]["env_id"], d["meta"]["seeds"]) != (meta["env_id"], meta["seeds"]):
            raise ValueError(f"{p}: different env or seeds than {paths[0]}")
        results.update(d["controllers"])
    for item in pool:
        label, prefix = item.split("=", 1) if "=" in item else (f"{item} (pooled)", item)
        eps = [e for k, r in results.items() if k.startswith(prefix) for e in r["episodes"]]
        if eps:
            results[label] = {"summary": summarise(eps), "episodes": eps}
    return results, meta or {}


# ---------------------------------------------------------------------------------- CLI
def parse_policy_spec(spec: str) -> tuple[str, str]:
    """(label, spec) of a ``--policy`` argument: ``LABEL=SPEC``, a model ``.zip`` (labelled
    ``ppo:<folder>/<stem>`` or ``sac:...`` by its algorithm) or a plain spec (its own
    label)."""
    head = spec.split("=", 1)[0]
    if "=" in spec and ":" not in head and not Path(spec).exists():  # label=spec
        label, s = spec.split("=", 1)
        return label, s
    if spec.endswith(".zip"):
        p = Path(spec)
        kind = _sb3_algorithm(p).__name__.lower() if p.is_file() else "model"
        return f"{kind}:{p.parent.name}/{p.stem}", spec
    if spec.startswith("rllib:"):
        p = Path(spec.split(":", 1)[1])
        return f"rllib:{p.parent.name}/{p.name}", spec
    return spec, spec


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.evaluate", description=__doc__.split(
        "\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", help="environment id, e.g. wtim_gym/SinkageEscape-v0")
    ap.add_argument("--policy", action="append", default=[],
                    help="random | open_loop | heuristic:<name> | model.zip | "
                         "rllib:<checkpoint> (label=spec ok); repeatable")
    ap.add_argument("--vecnormalize", default=None, help="VecNormalize stats for a single model")
    ap.add_argument("--episodes", type=positive_int, default=10)
    ap.add_argument("--seed", type=int, default=1000, help="first evaluation seed")
    ap.add_argument("--env-kwargs", default="{}", help="JSON dict passed to gymnasium.make")
    ap.add_argument("--stochastic", action="store_true", help="sample PPO actions")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--learning-curve", nargs="*", default=None,
                    help="training run folders: plot their learning curves")
    ap.add_argument("--merge", nargs="*", default=None,
                    help="results.json files to merge into one table (same env and seeds)")
    ap.add_argument("--pool", action="append", default=[],
                    help="with --merge: a pooled row for the labels starting with PREFIX "
                         "(LABEL=PREFIX names it)")
    ap.add_argument("--plot-paths", action="store_true",
                    help="also write paths.png: a top-down map of the first seed's terrain "
                         "with each controller's path (agents.plot_paths)")
    ap.add_argument("--quiet", action="store_true")
    return run(ap, lambda args: _run(ap, args), argv)


def _run(ap: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    if args.learning_curve:
        p = plot_learning_curves(args.learning_curve, out / "learning_curve.png",
                                 title=args.env)
        print(f"wrote {p}")
    if args.merge:
        results, meta = merge_results(args.merge, args.pool)
        write_results(results, out, meta)
        print(format_markdown(results, meta.get("env_id")))
        return 0
    if not args.policy:
        if not args.learning_curve:
            ap.error("give --policy (and --env), --merge or --learning-curve")
        return 0
    if not args.env:
        ap.error("--env is required with --policy")
    env_kwargs = json.loads(args.env_kwargs)
    env = make_env(args.env, env_kwargs)
    seeds = list(range(args.seed, args.seed + args.episodes))
    results: dict[str, dict[str, Any]] = {}
    for spec in args.policy:
        label, s = parse_policy_spec(spec)
        if not args.quiet:
            print(f"{label}:", file=sys.stderr)
        if s.endswith(".zip"):
            pol = wrap_trained(SB3Policy.load(s, args.vecnormalize,
                                              deterministic=not args.stochastic), s, env)
        else:
            pol = make_policy(s, env, seed=args.seed)
        results[label] = evaluate_policy(env, pol, seeds, progress=not args.quiet)
    if args.plot_paths:
        from agents.plot_paths import plot_paths, record_path

        paths = {}
        for spec in args.policy:
            label, s = parse_policy_spec(spec)
            pol = (wrap_trained(SB3Policy.load(s, args.vecnormalize,
                                               deterministic=not args.stochastic), s, env)
                   if s.endswith(".zip") else make_policy(s, env, seed=args.seed))
            paths[label] = record_path(env, pol, seeds[0])
        p = plot_paths(paths, out / "paths.png", title=f"{args.env} (seed {seeds[0]})")
        print(f"wrote {p}")
    env.close()
    meta = {"env_id": args.env, "env_kwargs": env_kwargs, "seeds": seeds,
            "git_commit": git_commit(),
            "policies": dict(parse_policy_spec(s) for s in args.policy)}
    write_results(results, out, meta)
    plot_traces(results, out / "traces.png", title=f"{args.env} (seed {seeds[0]})")
    print(format_markdown(results, args.env))
    print(f"wrote {out / 'results.md'}, {out / 'results.json'}, {out / 'traces.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
