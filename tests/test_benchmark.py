"""wtim_gym.benchmark: normalized scores (random = 0, the reference controller = 100)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the environments)
from wtim_gym.benchmark import (
    EVALUATION_SEEDS,
    REFERENCE_SCORES,
    normalized_score,
    reference_scores,
)


def test_the_anchors_score_0_and_100_and_the_scale_is_linear():
    for env_id, ref in REFERENCE_SCORES.items():
        assert normalized_score(env_id, ref.random) == pytest.approx(0.0, abs=1e-12)
        assert normalized_score(env_id, ref.reference) == pytest.approx(100.0)
        mid = 0.5 * (ref.random + ref.reference)
        assert normalized_score(env_id, mid) == pytest.approx(50.0)
        arr = normalized_score(env_id, np.array([ref.random, ref.reference]))
        np.testing.assert_allclose(arr, [0.0, 100.0], atol=1e-12)
        assert ref.reference > ref.random  # the reference is better than random
        assert normalized_score(f"wtim_gym:{env_id}", ref.reference) == pytest.approx(100.0)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), True, "1.0", [1.0, float("nan")]])
def test_a_bad_return_is_refused(value):
    with pytest.raises(ValueError, match="episode_return"):
        normalized_score("wtim_gym/SinkageEscape-v0", value)


def test_an_id_without_reference_scores_names_those_that_have_them():
    with pytest.raises(ValueError, match="SlopeTraversal-v0"):
        reference_scores("wtim_gym/SinkageEscapeInching-v0")
    with pytest.raises(TypeError, match="env_id"):
        reference_scores(None)  # type: ignore[arg-type]


def test_the_ids_are_registered_and_the_protocol_seeds_are_fresh():
    for env_id in REFERENCE_SCORES:
        assert env_id in gym.registry
    assert EVALUATION_SEEDS == (2000, 2099)


def _protocol_scores(env_id: str, n: int) -> tuple[dict, dict]:
    """Normalized scores and episodes of the slip controller, full throttle and random on the
    first ``n`` protocol seeds: ({spec: scores}, {spec: episodes})."""
    from agents.evaluate import evaluate_policy, make_env, make_policy

    env = make_env(env_id, {})
    seeds = list(range(EVALUATION_SEEDS[0], EVALUATION_SEEDS[0] + n))
    scores, episodes = {}, {}
    try:
        for spec in ("heuristic:slip", "open_loop", "random"):
            res = evaluate_policy(env, make_policy(spec, env, seed=seeds[0]), seeds, record=False)
            episodes[spec] = res["episodes"]
            scores[spec] = normalized_score(env_id, [e["return"] for e in res["episodes"]])
    finally:
        env.close()
    return scores, episodes


def test_the_ladder_holds_on_protocol_seeds():
    """Full throttle and the reference on the first protocol seeds of SinkageEscape, scored:
    the reference escapes (a score near 100; 100 is the 100-seed mean), full throttle digs in
    (0 % success) and random scores about 0. Over all 100 seeds, unperturbed and in the three
    perturbed variants of docs/reproducibility.md, single episodes scored 99.6-100.4 (slip),
    7.5-12.5 (full throttle) and -0.9-1.2 (random): the bounds hold with wide margins."""
    env_id = "wtim_gym/SinkageEscape-v0"
    scores, episodes = _protocol_scores(env_id, 3)
    assert all(e["success"] for e in episodes["heuristic:slip"])
    assert np.all(np.abs(scores["heuristic:slip"] - 100.0) < 5.0), scores
    assert np.all(scores["open_loop"] < 20.0) and np.all(scores["open_loop"] > -10.0), scores
    assert np.all(np.abs(scores["random"]) < 10.0), scores


def test_v1_scores_on_the_first_ten_protocol_seeds():
    """SinkageEscape-v1 draws a trap per episode, so single returns spread (the slip
    controller's 81-121 on seeds 2000..2009); the means over ten seeds: slip 105, full
    throttle 3.6, random 0.2. The bounds leave wide margins."""
    scores, _ = _protocol_scores("wtim_gym/SinkageEscape-v1", 10)
    mean = {spec: float(np.mean(v)) for spec, v in scores.items()}
    assert 85.0 < mean["heuristic:slip"] < 125.0, mean
    assert -5.0 < mean["open_loop"] < 25.0, mean
    assert abs(mean["random"]) < 10.0, mean
