"""A top-down map of one episode's terrain (soil map and height contours) with the path each
controller drove: the picture of a route choice (``agents.evaluate --plot-paths``).

::

    python -m agents.evaluate --env wtim_gym/HillsideTraversal-v0 --policy heuristic:straight \\
        --policy heuristic:oracle --episodes 1 --seed 103 --out runs/paths --plot-paths

The map is the world frame (x along the fall line for the hillside, y across, metres): the soils
as shaded cells (named in the legend), the height contours every 0.25 m, the start (circle) and
the goal (star), each controller's base track (solid, ending in a cross where the episode
failed) and, for a planner with a ``route`` (``heuristic:oracle``), its planned route (dashed).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.rollout import run_episode

__all__ = ["record_path", "plot_paths"]


def record_path(env: Any, policy: Any, seed: int) -> dict[str, Any]:
    """One episode of ``policy`` from ``env.reset(seed=seed)``: the base's world (x, y) [m] from
    the start on (``xy``), the episode's metrics (``episode``, ``agents.rollout``'s), the start
    and goal, and the policy's planned route if it has one (``route``, (k, 2) [m]) or None."""
    u = env.unwrapped
    track: list[tuple[float, float]] = []

    def on_step(_info: Mapping[str, Any]) -> None:
        if not track:
            track.append(tuple(u.start_position))
        x, y, _ = u.sim.base_position()
        track.append((x, y))

    ep = run_episode(env, policy, seed, record=False, on_step=on_step)
    route = getattr(policy, "route", None)
    return {"xy": np.array(track), "episode": ep, "start": np.asarray(u.start_position),
            "goal": np.asarray(u.goal), "terrain": u.sim.terrain,
            "route": None if route is None else np.asarray(route.points)}


def plot_paths(paths: Mapping[str, Mapping[str, Any]], path: Path,
               title: str | None = None) -> Path:
    """Draw :func:`record_path` results of one seed (one terrain) into ``path`` (PNG)."""
    from agents.evaluate import pyplot, save_figure

    plt = pyplot()
    first = next(iter(paths.values()))
    terrain = first["terrain"]
    xmin, xmax, ymin, ymax = terrain.extent
    fig, ax = plt.subplots(figsize=(6.4, 7.2))
    n_soils = len(terrain.soils)
    cmap = plt.get_cmap("YlOrBr", max(n_soils, 2))
    ax.imshow(terrain.soil_map.T, origin="lower", extent=(ymin, ymax, xmin, xmax),
              cmap=cmap, vmin=-0.5, vmax=max(n_soils, 2) - 0.5, alpha=0.55, aspect="equal")
    x, y = terrain.cell_xy()
    h = terrain.heights0
    levels = np.arange(np.floor(h.min() / 0.25) * 0.25, h.max() + 0.25, 0.25)
    cs = ax.contour(y, x, h.T, levels=levels, colors="0.45", linewidths=0.5)
    ax.clabel(cs, fontsize=6, fmt="%.2f m")
    for k, soil in enumerate(terrain.soils):
        ax.plot([], [], "s", color=cmap(k), alpha=0.55, ms=10, label=soil.name or f"soil {k}")
    for label, rec in paths.items():
        xy, ep = rec["xy"], rec["episode"]
        jm = ep.get("energy_per_metre")
        tag = (f"{label}: {jm:.0f} J/m" if ep["success"] and jm is not None
               else f"{label}: failed ({ep.get('failure') or 'time'})")
        (line,) = ax.plot(xy[:, 1], xy[:, 0], lw=1.8, label=tag)
        if not ep["success"]:
            ax.plot(xy[-1, 1], xy[-1, 0], "x", color=line.get_color(), ms=9, mew=2)
        if rec.get("route") is not None:
            ax.plot(rec["route"][:, 1], rec["route"][:, 0], "--", lw=1.0,
                    color=line.get_color(), alpha=0.8)
    s, g = first["start"], first["goal"]
    ax.plot(s[1], s[0], "o", color="k", ms=8, label="start")
    ax.plot(g[1], g[0], "*", color="k", ms=13, label="goal")
    ax.set_xlim(ymax, ymin)  # y to the left, as seen looking up the hill (+x up the page)
    ax.set_ylim(xmin, xmax)
    ax.set_xlabel("y [m] (across the hill)")
    ax.set_ylabel("x [m] (up the fall line)")
    ax.legend(fontsize=7, loc="lower left")
    if title:
        ax.set_title(title, fontsize=9)
    return save_figure(fig, path, dpi=100)
