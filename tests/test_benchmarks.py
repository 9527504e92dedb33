"""The benchmark scripts still run against the current API (smoke runs with a handful of steps;
nothing is timed or asserted about speed here — the figures are the scripts' output)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("rover", ["husky", "mer"])
def test_bench_sim_runs(rover, capsys):
    mod = _load("bench_sim")
    assert mod.main(["--rover", rover, "--steps", "20", "--repeats", "1"]) in (0, None)
    out = capsys.readouterr().out
    assert rover in out and "ratio" in out


def test_bench_envs_runs(capsys):
    mod = _load("bench_envs")
    assert mod.main(["--steps", "5", "--repeats", "1", "--bare-steps", "20",
                     "--env", "SlopeTraversal"]) in (0, None)
    out = capsys.readouterr().out
    assert "SlopeTraversal-v0" in out and "bare" in out
