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


def test_bench_terrain_observation_runs(capsys):
    mod = _load("bench_terrain_observation")
    assert mod.main(["--steps", "20", "--repeats", "1"]) in (0, None)
    out = capsys.readouterr().out
    assert "terrain 9x9" in out and "patch fill" in out


def test_bench_reference_names_the_missing_legacy_gym(monkeypatch):
    mod = _load("bench_reference")
    monkeypatch.setitem(sys.modules, "pybullet_envs", None)  # as where gym is not installed
    monkeypatch.setitem(sys.modules, "pybullet_envs.gym_locomotion_envs", None)
    with pytest.raises(SystemExit, match="(?s)gym==0.23.1.*--gym-path"):
        mod.main(["--rounds", "1", "--block", "1", "--env", "Traction"])


def test_bench_reference_interleaves_the_reference_and_the_env(monkeypatch, capsys):
    """A stand-in for HalfCheetahBulletEnv (the legacy gym API): each round steps it, then the
    env; its episodes end every 4 steps and are reset outside the timing."""
    import types

    import numpy as np

    calls = {"step": 0, "reset": 0}

    class Reference:
        action_space = types.SimpleNamespace(low=-np.ones(6), high=np.ones(6))

        def seed(self, seed):
            pass

        def reset(self):
            calls["reset"] += 1
            return np.zeros(26)

        def step(self, action):
            calls["step"] += 1
            return np.zeros(26), 0.0, calls["step"] % 4 == 0, {}

    fake = types.ModuleType("pybullet_envs.gym_locomotion_envs")
    fake.HalfCheetahBulletEnv = Reference
    monkeypatch.setitem(sys.modules, "pybullet_envs", types.ModuleType("pybullet_envs"))
    monkeypatch.setitem(sys.modules, "pybullet_envs.gym_locomotion_envs", fake)
    mod = _load("bench_reference")
    mod.main(["--rounds", "2", "--block", "3", "--env", "Traction"])
    out = capsys.readouterr().out
    assert "TractionControl-v0" in out and "target ratio: 2,500 / 2,300 = 1.09" in out
    assert calls["step"] == 3 * (1 + 2)  # warm-up block + two rounds
    assert calls["reset"] == 1 + 1 + 9 // 4  # at build, in _halfcheetah, after steps 4 and 8


def test_bench_memory_runs(capsys):
    mod = _load("bench_memory")
    assert mod.main(["--env", "TractionControl", "--resets", "4", "--every", "2"]) == 0
    out = capsys.readouterr().out
    assert "TractionControl-v0: RSS [MB] every 2 resets:" in out and "kB per reset" in out
    assert mod.rss_mb() > 10.0  # this process: Python, numpy, pybullet


def test_bench_bullet_loop_runs_both_loops_on_the_same_motion(monkeypatch, capsys):
    """Both loops, interleaved (2 rounds of 3 steps): the two copies' observations match to the
    bit (the bench counts the steps where they differ), and the variable is left unset."""
    monkeypatch.delenv("WTIM_GYM_BULLET_LOOP", raising=False)
    mod = _load("bench_bullet_loop")
    assert mod.main(["--env", "Traction", "--rounds", "2", "--block", "3"]) == 0
    out = capsys.readouterr().out
    row = [ln for ln in out.splitlines() if ln.startswith("TractionControl-v0")]
    assert len(row) == 1 and row[0].split()[-1] == "0", out  # no step's obs differ
    import os
    assert "WTIM_GYM_BULLET_LOOP" not in os.environ


def test_bench_training_runs(capsys):
    pytest.importorskip("stable_baselines3")
    mod = _load("bench_training")
    mod.main(["--steps", "64", "--variants", "dummy:2", "batched:2:2:pin", "batched:2:2:main",
              "--breakdown"])
    out = capsys.readouterr().out
    assert "env alone" in out and "PPO, dummy x 2" in out
    assert "batched x 2 in 2 workers pinned, n_steps" in out
    assert "batched x 2 in 2 workers, 1st in main, n_steps" in out
    # every row trains with the config's 8 x 256 samples per update, shared by its envs
    assert out.count("n_steps 1024") == 6, out  # 3 rows, each also in the breakdown
    lines = out.split("where the wall time went:")[1].strip().splitlines()
    assert len(lines) == 3 and all(ln.startswith("round 1, PPO, ") for ln in lines), out
    assert "main slice" not in lines[0] and "rest of rollout" in lines[0]  # dummy
    assert all("main slice" in ln and "waiting for workers" in ln for ln in lines[1:])
    assert all("updates" in ln and "set-up" in ln for ln in lines)


def test_bench_training_repeats_report_each_rows_median_and_range(capsys):
    pytest.importorskip("stable_baselines3")
    mod = _load("bench_training")
    mod.main(["--steps", "64", "--variants", "dummy:2", "--repeats", "2"])
    out = capsys.readouterr().out
    assert "2 round(s)" in out and "median (range)" in out
    row = [ln for ln in out.splitlines() if ln.startswith("env alone (1 process")][0]
    assert row.split()[-2:] == ["1.00", "(1.00-1.00)"]  # each round's own reference
    rounds = [ln.split() for ln in out.splitlines() if ln.startswith("round ")]
    assert [r[:2] for r in rounds] == [["round", "1:"], ["round", "2:"]]
    import os
    rows = 3 if (os.cpu_count() or 1) > 1 else 2  # env alone (x cores where > 1), PPO
    assert all(len(r) == 2 + rows for r in rounds)


def test_bench_training_refuses_a_variant_that_splits_an_update_unevenly(capsys):
    pytest.importorskip("stable_baselines3")
    mod = _load("bench_training")
    with pytest.raises(SystemExit):
        mod.main(["--steps", "64", "--variants", "batched:24:2"])
    assert "24 envs do not divide" in capsys.readouterr().err
    for bad in ("batched:2:2:fast", "batched:2:2:pin:pin", "dummy:2:main"):
        with pytest.raises(SystemExit):
            mod.main(["--steps", "64", "--variants", bad])
        assert "optionally with :pin and/or :main" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        mod.main(["--steps", "64", "--repeats", "0"])
    assert "--repeats = 0 is invalid: must be >= 1" in capsys.readouterr().err


def test_bench_training_brackets_each_row_by_the_reference_blocks_around_it():
    mod = _load("bench_training")
    assert mod.bracketed([100.0, 200.0, 400.0]) == [150.0, 300.0]
    with pytest.raises(ValueError, match="at least 2"):
        mod.bracketed([100.0])


def test_bench_training_rates_every_row_against_the_reference(monkeypatch, capsys):
    """With --gym-path, a reference block is timed before the first row and after every row
    (here a stand-in returning 10, 20, ...): each row's figure is divided by the mean of the
    blocks around it, and every PPO row gets the target's three verdicts."""
    pytest.importorskip("stable_baselines3")
    mod = _load("bench_training")
    blocks = []

    def fake_reference(gym_path, steps, seed=0):
        if steps == 1:  # the check before the rows
            return 1.0
        blocks.append(10.0 * (len(blocks) + 1))  # low: any machine's PPO row is faster
        return blocks[-1]

    monkeypatch.setattr(mod, "reference_speed", fake_reference)
    mod.main(["--steps", "64", "--variants", "dummy:2", "--gym-path", "somewhere"])
    out = capsys.readouterr().out
    import os
    rows = 3 if (os.cpu_count() or 1) > 1 else 2
    assert len(blocks) == rows + 1
    table = [ln for ln in out.splitlines()
             if ln.startswith(("env alone", "PPO, dummy")) and "absolute" not in ln]
    assert len(table) == rows and "/ HalfCheetah" in out
    for i, ln in enumerate(table):  # steps/s, / env alone, / HalfCheetah
        v, ratio = float(ln.split()[-3]), float(ln.split()[-1])
        ref = 10.0 * i + 15.0  # the mean of blocks i and i + 1
        # both printed rounded: steps/s to 1 (0.5 / ref in the ratio), the ratio to 0.01
        assert ratio == pytest.approx(v / ref, abs=0.5 / ref + 0.005), ln
    assert ">= 2,000 absolute, >= 0.80 x the env alone, >= 0.87 x HalfCheetahBulletEnv" in out
    verdict = [ln for ln in out.splitlines() if ln.startswith("PPO, dummy x 2, n_steps 1024: ")]
    assert len(verdict) == 1, out
    import re  # the absolute verdict depends on the machine's speed; the others on the stand-in
    assert re.fullmatch(r"PPO, dummy x 2, n_steps 1024: absolute [01]/1, env alone [01]/1 "
                        r"\(min \d+\.\d\d\), HalfCheetah 1/1 \(min \d+\.\d\d\)",
                        verdict[0]), verdict[0]


def test_bench_training_reference_names_the_missing_legacy_gym(monkeypatch):
    mod = _load("bench_training")
    monkeypatch.setitem(sys.modules, "pybullet_envs", None)  # as where gym is not installed
    monkeypatch.setitem(sys.modules, "pybullet_envs.gym_locomotion_envs", None)
    with pytest.raises(SystemExit, match="(?s)gym==0.23.1.*--gym-path"):
        mod.main(["--reference-only", "--steps", "10"])
    with pytest.raises(SystemExit):
        mod.main(["--reference-steps", "0", "--gym-path", "x"])
