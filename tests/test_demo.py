"""``python -m agents.demo``, the README's first command: full throttle digs the rover in on
the default seed, the slip controller climbs out, and the files are written. (Seed 2000 keeps
both outcomes under the CI's perturbed pass: docs/benchmark.md's perturbation study flipped
none of the two controllers' episodes on it.)"""

from __future__ import annotations

import json

import pytest

from agents import demo


def test_demo_full_throttle_digs_in_and_the_slip_controller_escapes(tmp_path, capsys):
    assert demo.main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| full throttle | no |" in out and "| slip controller | yes |" in out
    rec = json.loads((tmp_path / "results.json").read_text())
    naive, slip = rec["episodes"]["full throttle"], rec["episodes"]["slip controller"]
    assert not naive["success"] and naive["distance_made_good"] < 1.0
    assert naive["mean_slip"] > 0.7  # spinning in place
    assert slip["success"] and slip["time_to_goal"] < 8.5
    assert slip["energy_per_metre"] < 0.5 * naive["energy"] / naive["distance_made_good"]
    assert (tmp_path / "traces.png").stat().st_size > 10_000
    pil = pytest.importorskip("PIL.Image")
    gif = pil.open(tmp_path / "escape.gif")
    # 5 frames per simulated second over the slip controller's episode (an encoder may merge
    # identical consecutive frames, so at most that many)
    assert 10 <= gif.n_frames <= int(slip["steps"] // 4) and gif.size == (320, 240)


def test_demo_without_gif(tmp_path):
    rec = demo.demo(seed=2001, out=tmp_path, gif=False)
    assert rec["files"] == ["traces.png"] and not (tmp_path / "escape.gif").exists()
    assert rec["trap"]["trap_length"] > 0
