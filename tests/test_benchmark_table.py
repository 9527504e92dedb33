"""agents.benchmark_table: normalized scores aggregated with rliable, on synthetic results."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("rliable")

from agents import benchmark_table as bt  # noqa: E402
from wtim_gym.benchmark import reference_scores  # noqa: E402

ENV = "wtim_gym/SinkageEscape-v1"
SEEDS = list(range(2000, 2040))


def _results(path, controllers):
    """A results.json of agents.evaluate: label -> per-seed returns (success above 40)."""
    data = {"meta": {"env_id": ENV, "seeds": SEEDS}, "controllers": {}}
    for label, returns in controllers.items():
        eps = [{"seed": s, "return": float(r), "success": bool(r > 40.0),
                "energy_per_metre": 200.0 if r > 40.0 else None}
               for s, r in zip(SEEDS, returns, strict=True)]
        data["controllers"][label] = {"summary": {}, "episodes": eps}
    path.write_text(json.dumps(data))
    return path


def test_wilson_interval_known_values():
    lo, hi = bt.wilson_interval(97, 100)
    assert lo == pytest.approx(0.9154, abs=1e-3) and hi == pytest.approx(0.9897, abs=1e-3)
    assert bt.wilson_interval(0, 10)[0] == 0.0 and bt.wilson_interval(10, 10)[1] == 1.0
    with pytest.raises(ValueError, match="n = 0"):
        bt.wilson_interval(0, 0)


def test_groups_pool_runs_and_scores_are_normalized(tmp_path):
    ref = reference_scores(ENV)
    rng = np.random.default_rng(0)
    slip = ref.reference + rng.normal(0, 2, len(SEEDS))
    better = [slip + 5.0 + k for k in range(3)]  # three "training seeds", all above slip
    worse = np.full(len(SEEDS), ref.random)       # scores 0
    p = _results(tmp_path / "r.json", {"heuristic:slip": slip, "ppo_s0": better[0],
                                       "ppo_s1": better[1], "ppo_s2": better[2],
                                       "random": worse})
    scores = bt.load_scores([p], {"PPO": "ppo_s"})
    assert set(scores[ENV]) == {"heuristic:slip", "PPO", "random"}
    assert len(scores[ENV]["PPO"]["runs"]) == 3
    table = bt.build_table(scores, "heuristic:slip", reps=200)[ENV]
    assert table["random"]["score_mean"] == pytest.approx(0.0, abs=1e-9)
    assert table["heuristic:slip"]["score_mean"] == pytest.approx(
        100.0 * (slip.mean() - ref.random) / (ref.reference - ref.random))
    assert table["heuristic:slip"]["p_improvement"] == pytest.approx(0.5, abs=0.05)
    assert table["PPO"]["p_improvement"] > 0.95 and table["random"]["p_improvement"] < 0.05
    assert table["PPO"]["runs"] == 3 and table["PPO"]["episodes"] == 3 * len(SEEDS)
    lo, hi = table["PPO"]["score_iqm_ci"]
    assert lo <= table["PPO"]["score_iqm"] <= hi
    assert table["PPO"]["success_rate"] == 1.0 and table["random"]["success_rate"] == 0.0
    md = bt.format_table(bt.build_table(scores, "heuristic:slip", reps=200), "heuristic:slip")
    assert "| PPO | 3 × 40 |" in md and "PPO per run" in md


def test_other_seeds_and_a_missing_reference_are_errors(tmp_path):
    p = _results(tmp_path / "a.json", {"heuristic:slip": np.zeros(len(SEEDS))})
    data = json.loads(p.read_text())
    data["controllers"]["late"] = {"episodes": [dict(e, seed=e["seed"] + 1) for e in
                                                data["controllers"]["heuristic:slip"]
                                                ["episodes"]]}
    q = tmp_path / "b.json"
    q.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="other seeds"):
        bt.load_scores([q], {})
    scores = bt.load_scores([p], {})
    with pytest.raises(ValueError, match="no reference controller 'nope'"):
        bt.build_table(scores, "nope")
    with pytest.raises(ValueError, match="NAME=LABEL_PREFIX"):
        bt._parse_groups(["PPO"])


def test_cli_writes_the_table_and_the_profile(tmp_path, capsys):
    ref = reference_scores(ENV)
    p = _results(tmp_path / "r.json", {"heuristic:slip": np.full(len(SEEDS), ref.reference),
                                       "random": np.full(len(SEEDS), ref.random)})
    assert bt.main([str(p), "--reps", "200", "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "performance_profile.png").stat().st_size > 1000
    table = json.loads((tmp_path / "out" / "table.json").read_text())
    assert table[ENV]["heuristic:slip"]["score_mean"] == pytest.approx(100.0)
    assert "heuristic:slip" in (tmp_path / "out" / "table.md").read_text()
    assert bt.main([str(p), "--reps", "50", "--plot", "random", "--out",
                    str(tmp_path / "one")]) == 0
    with pytest.raises(SystemExit):
        bt.main([str(p), "--reps", "50", "--plot", "nope", "--out", str(tmp_path / "bad")])
    assert "--plot: unknown controller(s) ['nope']" in capsys.readouterr().err
