"""Normalized scores of the wtim_gym tasks, as D4RL defines them: random = 0, reference = 100.

``normalized_score(env_id, episode_return) = 100 (R - R_random) / (R_reference - R_random)``,
where R_random and R_reference are the mean episode returns of uniform random actions and of the
task's reference controller under the evaluation protocol of docs/benchmark.md:

* the environment as registered, with its default config (no keyword arguments);
* evaluation seeds 2000..2099, one episode each (``env.reset(seed=s)``);
* deterministic controllers (``agents.evaluate`` policy specs; ``random`` draws its actions from a
  generator seeded with each episode's seed).

A score compares returns of that protocol only: another config (rover, reward weights, domain
randomisation) changes the returns and needs its own reference. The constants were measured with
``python -m agents.perturbation`` (v0) and ``python -m agents.evaluate`` (v1) on those seeds;
docs/benchmark.md has the commands, and how much the v0 anchors move under a 1e-12
perturbation of the start pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EVALUATION_SEEDS", "REFERENCE_SCORES", "ReferenceScores", "normalized_score",
           "reference_scores"]

#: the protocol's evaluation seeds (inclusive range)
EVALUATION_SEEDS: tuple[int, int] = (2000, 2099)


@dataclass(frozen=True)
class ReferenceScores:
    """The two anchors of a task's normalized score (mean episode returns over the protocol's
    seeds) and the controller that defines 100."""

    random: float            #: mean return of uniform random actions (score 0)
    reference: float         #: mean return of the reference controller (score 100)
    reference_policy: str    #: the reference as an ``agents.evaluate`` policy spec


#: per registered id, the protocol's anchors (docs/benchmark.md)
REFERENCE_SCORES: dict[str, ReferenceScores] = {
    "wtim_gym/SinkageEscape-v0": ReferenceScores(-10.439, 43.420, "heuristic:slip"),
    "wtim_gym/SinkageEscape-v1": ReferenceScores(-0.867, 49.072, "heuristic:slip"),
    "wtim_gym/SlopeTraversal-v0": ReferenceScores(-15.998, 13.308, "heuristic:slip"),
    "wtim_gym/SlopeTraversal-v1": ReferenceScores(-11.436, 13.308, "heuristic:slip"),
    "wtim_gym/SlopeTraversal-v2": ReferenceScores(-13.954, 24.241, "heuristic:slip"),
    "wtim_gym/TractionControl-v0": ReferenceScores(-62.494, -7.556, "heuristic:slip"),
    "wtim_gym/TractionControl-v1": ReferenceScores(-554.527, 14.664, "heuristic:slip"),
    "wtim_gym/HillsideTraversal-v0": ReferenceScores(-14.737, 19.073, "heuristic:straight"),
    "wtim_gym/HillsideTraversal-v1": ReferenceScores(-14.376, 19.266, "heuristic:straight"),
}


def reference_scores(env_id: str) -> ReferenceScores:
    """The anchors of ``env_id`` (``"wtim_gym/X-v0"``, or with the module prefix
    ``"wtim_gym:wtim_gym/X-v0"``); a ValueError naming the ids that have them otherwise."""
    if not isinstance(env_id, str):
        raise TypeError(f"env_id = {env_id!r} is invalid: must be an environment id (text)")
    key = env_id.split(":", 1)[1] if ":" in env_id else env_id
    if key not in REFERENCE_SCORES:
        raise ValueError(f"env_id = {env_id!r} has no reference scores; the ids with them: "
                         f"{', '.join(sorted(REFERENCE_SCORES))}")
    return REFERENCE_SCORES[key]


def normalized_score(env_id: str, episode_return: float | np.ndarray) -> float | np.ndarray:
    """``100 (R - R_random) / (R_reference - R_random)`` of one return (a float) or of an array
    of returns (an array of the same shape). Raises ValueError for an id without reference
    scores or a non-finite return."""
    ref = reference_scores(env_id)
    raw = np.asarray(episode_return)
    if raw.dtype.kind not in "iuf" or not np.all(np.isfinite(raw)):  # a bool is no return
        raise ValueError(f"episode_return = {episode_return!r} is invalid: must be a finite "
                         "real number or an array of them")
    score = 100.0 * (raw.astype(float) - ref.random) / (ref.reference - ref.random)
    return float(score) if score.ndim == 0 else score
