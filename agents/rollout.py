"""One rollout for every tool: the policy interface, an episode, and the metrics.

``agents.evaluate``, ``agents.heuristics`` (its command line), ``agents.power_report``,
``agents.perturbation`` and the training's periodic evaluation all run their episodes through
:func:`run_episode` and summarise them with :func:`summarise`, so a metric has one definition.

**Policy interface.** A policy has ``act(obs, info) -> action`` and ``reset()`` (called at the
start of each episode; ``reset(seed=s)`` if it accepts a seed, as :class:`RandomPolicy` does).
:func:`reset_policy` and :func:`act` call either form.

**Metrics per episode** (keys of :func:`run_episode`'s result), all from the env's ``info``:

* ``seed``, ``success`` (``info["is_success"]`` at the end), ``return`` (sum of rewards),
  ``steps`` (env steps), ``failure`` (the env's failure label, or None);
* ``time`` [s]: simulated time from the reset to the episode's end. It starts at the first
  step: the settling that a task runs inside ``reset()`` (SinkageEscape 1 s, SlopeTraversal and
  TractionControl 0.5 s) is not counted;
* ``time_to_goal`` [s]: ``time`` of a successful episode, else None;
* ``energy`` [J]: electrical propulsion energy drawn from the bus (``info["energy"]``);
* ``distance_made_good`` [m]: towards the goal (``info["distance_made_good"]``);
* ``energy_per_metre`` [J/m]: energy / distance made good; None if the rover made less than
  :data:`MIN_DISTANCE`;
* ``cost_of_transport`` [-]: ``info["episode_cost_of_transport"]``; None below
  :data:`MIN_DISTANCE` or if not finite;
* ``mean_slip`` (|slip| averaged over wheels, then steps), ``peak_slip`` (max over wheels and
  steps), ``peak_sinkage`` [m] (max over wheels and steps), ``peak_current`` [A] (max |I| over
  motors and steps);
* ``trace`` (with ``record=True``): per-step time, speed, mean slip, peak sinkage, bus power,
  motor currents, distance made good and reward, for plots.

**Summary** (:func:`summarise`): the success rate; means over *all* episodes of the rest,
except ``time_to_goal``, ``energy_per_metre`` and ``cost_of_transport`` (means over the
*successful* episodes: what a controller needs to actually get there) and
``energy_per_metre_all`` (Σ energy / Σ positive distance made good over all episodes; None if
that sum is below :data:`MIN_DISTANCE`). A mean of no values is None; ``failures`` counts the
failure labels.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "MIN_DISTANCE",
    "RandomPolicy",
    "act",
    "evaluate_policy",
    "reset_policy",
    "run_episode",
    "summarise",
]

MIN_DISTANCE = 0.05  # [m] below this, energy per metre is undefined (None)


class RandomPolicy:
    """Uniform random actions from ``action_space``'s box, from a generator seeded with the
    episode's seed at each ``reset(seed)`` (``seed`` of the constructor if none is given), so
    every episode is reproducible on its own."""

    def __init__(self, action_space: Any, seed: int = 0) -> None:
        self.action_space = action_space
        self._seed = int(seed)
        self.rng = np.random.default_rng(self._seed)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(self._seed if seed is None else seed)

    def act(self, obs: Any, info: Mapping[str, Any] | None = None) -> np.ndarray:
        lo, hi = self.action_space.low, self.action_space.high
        return self.rng.uniform(lo, hi).astype(self.action_space.dtype)

    def __call__(self, obs: Any, info: Mapping[str, Any] | None = None) -> np.ndarray:
        return self.act(obs, info)


def reset_policy(policy: Any, seed: int | None) -> None:
    """``policy.reset(seed=seed)``, or ``policy.reset()`` for a policy that takes no seed."""
    try:
        policy.reset(seed=seed)
    except TypeError:
        policy.reset()


def act(policy: Any, obs: Any, info: Mapping[str, Any]) -> Any:
    """``policy.act(obs, info)``, or ``policy.act(obs)`` for a policy that takes no info."""
    try:
        return policy.act(obs, info)
    except TypeError:
        return policy.act(obs)


def _finite_or_none(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def run_episode(env: Any, policy: Any, seed: int | None, *, record: bool = True,
                max_steps: int | None = None,
                on_step: Callable[[Mapping[str, Any]], None] | None = None) -> dict[str, Any]:
    """One episode from ``env.reset(seed=seed)`` until it terminates or is truncated (or
    after ``max_steps`` steps); returns the metrics of the module docstring.

    ``on_step(info)`` is called after every step with that step's ``info`` (for recorders such
    as ``agents.power_report``)."""
    obs, info = env.reset(seed=seed)
    reset_policy(policy, seed)
    t_reset = float(info.get("time", 0.0))
    ret, steps = 0.0, 0
    slip_sum, peak_slip, peak_sink, peak_cur = 0.0, 0.0, -math.inf, 0.0
    tr: dict[str, list] = {k: [] for k in ("time", "speed", "slip", "sinkage", "power",
                                          "current", "distance_made_good", "reward")}
    t_prev, d_prev = t_reset, float(info.get("distance", 0.0))
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(act(policy, obs, info))
        ret += float(reward)
        steps += 1
        slip = np.abs(np.asarray(info["slip"], dtype=float))
        sink = np.asarray(info["sinkage"], dtype=float)
        cur = np.abs(np.asarray(info["motor_current"], dtype=float))
        slip_sum += float(slip.mean())
        peak_slip = max(peak_slip, float(slip.max()))
        peak_sink = max(peak_sink, float(sink.max()))
        peak_cur = max(peak_cur, float(cur.max()))
        if on_step is not None:
            on_step(info)
        if record:
            t, d = float(info["time"]), float(info["distance"])
            tr["time"].append(t - t_reset)
            tr["speed"].append((d - d_prev) / (t - t_prev) if t > t_prev else 0.0)
            t_prev, d_prev = t, d
            tr["slip"].append(float(slip.mean()))
            tr["sinkage"].append(float(sink.max()))
            tr["power"].append(float(info["power"]))
            tr["current"].append(np.asarray(info["motor_current"], dtype=float).tolist())
            tr["distance_made_good"].append(float(info["distance_made_good"]))
            tr["reward"].append(float(reward))
        if max_steps is not None and steps >= max_steps:
            break
    success = bool(info.get("is_success", False))
    elapsed = float(info["time"]) - t_reset
    energy = float(info["energy"])
    dmg = float(info["distance_made_good"])
    far_enough = dmg >= MIN_DISTANCE
    out: dict[str, Any] = {
        "seed": None if seed is None else int(seed), "success": success, "return": ret,
        "steps": steps, "time": elapsed, "time_to_goal": elapsed if success else None,
        "energy": energy, "distance_made_good": dmg,
        "energy_per_metre": energy / dmg if far_enough else None,
        "cost_of_transport": _finite_or_none(info.get("episode_cost_of_transport"))
        if far_enough else None,
        "mean_slip": slip_sum / max(steps, 1), "peak_slip": peak_slip,
        "peak_sinkage": peak_sink if steps else None, "peak_current": peak_cur,
        "failure": info.get("failure"),
    }
    if record:
        out["trace"] = tr
    return out


def _mean(values: Sequence[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return float(np.mean(v)) if v else None


def summarise(episodes: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The summary of a controller over its episodes (the module docstring defines it)."""
    succ = [e for e in episodes if e["success"]]
    pos = [e for e in episodes if e["distance_made_good"] > 0]
    d_sum = sum(e["distance_made_good"] for e in pos)
    failures: dict[str, int] = {}
    for e in episodes:
        if e.get("failure"):
            failures[e["failure"]] = failures.get(e["failure"], 0) + 1
    return {
        "episodes": len(episodes),
        "success_rate": len(succ) / max(len(episodes), 1),
        "return": _mean([e["return"] for e in episodes]),
        "time_to_goal": _mean([e["time_to_goal"] for e in succ]),
        "energy": _mean([e["energy"] for e in episodes]),
        "distance_made_good": _mean([e["distance_made_good"] for e in episodes]),
        "energy_per_metre": _mean([e["energy_per_metre"] for e in succ]),
        "energy_per_metre_all": (sum(e["energy"] for e in episodes) / d_sum
                                 if d_sum >= MIN_DISTANCE else None),
        "cost_of_transport": _mean([e["cost_of_transport"] for e in succ]),
        "mean_slip": _mean([e["mean_slip"] for e in episodes]),
        "peak_slip": _mean([e["peak_slip"] for e in episodes]),
        "peak_sinkage": _mean([e["peak_sinkage"] for e in episodes]),
        "peak_current": _mean([e["peak_current"] for e in episodes]),
        "failures": failures,
    }


def evaluate_policy(env: Any, policy: Any, seeds: Sequence[int], *, record: bool = True,
                    progress: bool = False) -> dict[str, Any]:
    """Episodes on ``seeds`` and their summary: ``{"summary": ..., "episodes": [...]}``."""
    eps = []
    for i, s in enumerate(seeds):
        eps.append(run_episode(env, policy, int(s), record=record))
        if progress:
            e = eps[-1]
            print(f"  episode {i + 1}/{len(seeds)} seed {s}: success={e['success']} "
                  f"return={e['return']:.2f} E={e['energy']:.0f} J "
                  f"d={e['distance_made_good']:.2f} m", file=sys.stderr, flush=True)
    return {"summary": summarise(eps), "episodes": eps}
