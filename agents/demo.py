"""The suite's main job in one command: a rover dug into soft sand, and two ways to drive out.

::

    python -m agents.demo [--seed 2000] [--out wtim_output/demo] [--no-gif]

Runs one ``wtim_gym/SinkageEscape-v1`` episode (the trap is drawn from the seed) twice: with
full throttle (``open_loop``, the heuristics' ``naive``) and with the slip controller
(``heuristic:slip``), through :func:`agents.rollout.run_episode`. It prints, per controller,
success, the time to the goal, the distance made good, the electrical energy and the energy
per metre made good, and writes to ``--out``:

* ``traces.png``: speed, mean |slip|, peak sinkage and electrical power over time, both
  controllers (``agents.evaluate.plot_traces``);
* ``escape.gif``: the slip controller's episode, 5 frames per simulated second, rendered with
  PyBullet's CPU renderer (no display needed);
* ``results.json``: both episodes' metrics (``agents.rollout``) and the trap's parameters.

On the default seed full throttle spins the wheels and digs the rover in; the slip controller
keeps the slip low and climbs out. Needs only the base install (``pip install -e .``); it runs
in a few seconds.
"""

from __future__ import annotations

import argparse
import itertools
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import fmt_or_dash as _f
from agents.cli import jsonable, run

__all__ = ["demo", "main"]

ENV_ID = "wtim_gym/SinkageEscape-v1"
CONTROLLERS = {"full throttle": "open_loop", "slip controller": "heuristic:slip"}
GIF_RATE = 5.0  # [frames per simulated second]


def _save_gif(frames: list[np.ndarray], path: Path, fps: float) -> None:
    from PIL import Image

    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=int(round(1000.0 / fps)), loop=0)


def _frame_recorder(env: Any, frames: list[np.ndarray]) -> Callable[[Any], None]:
    """An ``on_step`` hook that appends ``env.render()`` to ``frames`` at :data:`GIF_RATE`."""
    every = max(1, int(round(env.unwrapped.config["control_rate"] / GIF_RATE)))
    step = itertools.count(1)

    def on_step(info: Any) -> None:
        if next(step) % every == 0:
            frames.append(env.render())

    return on_step


def demo(seed: int = 2000, out: str | Path = "wtim_output/demo",
         gif: bool = True) -> dict[str, Any]:
    """Run the demo (the module docstring says what); returns what ``results.json`` holds."""
    import gymnasium as gym

    import wtim_gym  # noqa: F401  (registers the environments)
    from agents.evaluate import make_policy, plot_traces
    from agents.rollout import run_episode

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    episodes: dict[str, dict[str, Any]] = {}
    frames: list[np.ndarray] = []
    trap: dict[str, float] = {}
    for label, spec in CONTROLLERS.items():
        record_gif = gif and spec == "heuristic:slip"
        env = gym.make(ENV_ID, render_mode="rgb_array" if record_gif else None)
        try:
            on_step = _frame_recorder(env, frames) if record_gif else None
            episodes[label] = run_episode(env, make_policy(spec, env, seed=seed), seed,
                                          on_step=on_step)
            trap = env.unwrapped.trap_parameters()
        finally:
            env.close()
    plot_traces({k: {"episodes": [e]} for k, e in episodes.items()}, out / "traces.png",
                title=f"{ENV_ID}, seed {seed}")
    files = ["traces.png"]
    if frames:
        _save_gif(frames, out / "escape.gif", GIF_RATE)
        files.append("escape.gif")
    record = {"env_id": ENV_ID, "seed": int(seed), "trap": trap, "files": files,
              "episodes": {k: {kk: v for kk, v in e.items() if kk != "trace"}
                           for k, e in episodes.items()}}
    (out / "results.json").write_text(json.dumps(jsonable(record), indent=1) + "\n")
    return record


def _table(record: dict[str, Any]) -> str:
    lines = ["| controller | success | time to goal [s] | made good [m] | energy [J] | E/m [J/m] |",
             "|---|---|---:|---:|---:|---:|"]
    for label, e in record["episodes"].items():
        lines.append(f"| {label} | {'yes' if e['success'] else 'no'} "
                     f"| {_f(e['time_to_goal'], '{:.1f}')} | {e['distance_made_good']:.2f} "
                     f"| {e['energy']:.0f} | {_f(e['energy_per_metre'], '{:.0f}')} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.demo",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2000, help="the episode's seed (its trap)")
    ap.add_argument("--out", default="wtim_output/demo", help="output folder")
    ap.add_argument("--no-gif", action="store_true", help="skip the rendered GIF")
    return run(ap, _run, argv)


def _run(args: argparse.Namespace) -> int:
    record = demo(args.seed, args.out, gif=not args.no_gif)
    t = record["trap"]
    print(f"{ENV_ID}, seed {record['seed']}: a trench of {t['trap_length']:.1f} m, "
          f"n1 = {t['trap_n1']:.2f}, wheels dug {t['start_sinkage']:.2f} r deep")
    print(_table(record))
    print("wrote " + ", ".join(str(Path(args.out) / f) for f in record["files"])
          + f", {Path(args.out) / 'results.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
