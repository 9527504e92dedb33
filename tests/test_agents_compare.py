"""agents.compare: paired bootstrap comparisons of evaluated controllers (synthetic results
with known differences)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents import compare


def _episodes(seeds, success, energy, made_good):
    out = []
    for s, ok, e, d in zip(seeds, success, energy, made_good, strict=True):
        out.append({"seed": int(s), "success": bool(ok), "energy": float(e),
                    "distance_made_good": float(d),
                    "energy_per_metre": float(e / d) if d > 0.05 else None})
    return {"episodes": out}


def _controllers(n=40):
    rng = np.random.default_rng(1)
    seeds = np.arange(100, 100 + n)
    energy = rng.uniform(500.0, 1500.0, n)
    dist = rng.uniform(2.0, 4.0, n)
    half = np.arange(n) % 2 == 0
    return {
        "base": _episodes(seeds, np.ones(n), energy, dist),
        "cheap": _episodes(seeds, np.ones(n), 0.8 * energy, dist),  # 20 % less, same paths
        "half": _episodes(seeds, half, energy, np.where(half, dist, 0.0)),
        "ppo_s0": _episodes(seeds, np.ones(n), 0.9 * energy, dist),
        "ppo_s1": _episodes(seeds, np.ones(n), 0.7 * energy, dist),
    }


def test_a_known_energy_ratio_is_recovered_with_a_degenerate_interval():
    c = compare.paired_bootstrap(_controllers(), ["cheap"], ["base"], n_boot=200)
    assert c["n_seeds"] == 40
    for key in ("energy_per_metre_all", "energy_per_metre"):
        m = c[key]
        assert m["delta"] == pytest.approx(-0.2, abs=1e-12)
        # paired: every resample has the same ratio, so the interval is the point
        assert m["low"] == pytest.approx(-0.2, abs=1e-12)
        assert m["high"] == pytest.approx(-0.2, abs=1e-12)
    assert c["success"]["delta"] == 0.0


def test_a_success_gap_is_bracketed_and_excludes_zero():
    c = compare.paired_bootstrap(_controllers(), ["base"], ["half"], n_boot=1000)
    s = c["success"]
    assert s["a"] == 1.0 and s["b"] == 0.5 and s["delta"] == 0.5
    assert 0.0 < s["low"] < 0.5 < s["high"] <= 1.0
    # the failed episodes made no progress: B's energy per metre over all episodes is twice
    # its energy per metre over its successes' distance share
    assert c["energy_per_metre_all"]["delta"] < 0.0


def test_a_pooled_group_counts_all_its_episodes():
    ctl = _controllers()
    name, labels = compare.group_members(ctl, "PPO=ppo_s")
    assert name == "PPO" and labels == ["ppo_s0", "ppo_s1"]
    c = compare.paired_bootstrap(ctl, labels, ["base"], n_boot=200)
    assert c["energy_per_metre_all"]["delta"] == pytest.approx(-0.2, abs=1e-12)  # (0.9+0.7)/2


def test_bad_arguments_name_the_problem():
    ctl = _controllers()
    with pytest.raises(ValueError, match="nope"):
        compare.group_members(ctl, "nope")
    with pytest.raises(ValueError, match="no controller 'nope'"):
        compare.paired_bootstrap(ctl, ["nope"], ["base"])
    with pytest.raises(ValueError, match="n_boot"):
        compare.paired_bootstrap(ctl, ["cheap"], ["base"], n_boot=10)
    with pytest.raises(ValueError, match="level"):
        compare.paired_bootstrap(ctl, ["cheap"], ["base"], level=1.5)
    other = {"x": _episodes([1, 2], [1, 1], [1.0, 1.0], [1.0, 1.0]), **ctl}
    with pytest.raises(ValueError, match="fewer than 2"):
        compare.paired_bootstrap(other, ["x"], ["base"])


def test_cli_prints_a_markdown_row_per_pair(tmp_path, capsys):
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"meta": {}, "controllers": _controllers()}))
    assert compare.main([str(path), "--group", "PPO=ppo_s", "--group", "cheap", "--vs", "base",
                         "--n-boot", "200"]) == 0
    out = capsys.readouterr().out
    assert "| PPO vs base | 40 |" in out and "| cheap vs base | 40 |" in out
    assert "-20.0 % [-20.0, -20.0]" in out
