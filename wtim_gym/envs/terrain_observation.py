"""The ``observation="terrain"`` patch: heights and a soil-strength index around the rover.

What a rover's stereo cameras and terrain classifier give: a square grid of ``cells`` × ``cells``
points every ``spacing`` m in the rover's **heading frame** (x forward along the body's heading
projected on the horizontal, y to the left, z up; the patch does not pitch or roll with the
body), centred ``ahead`` m in front of the base. At each point, in row-major order (rows along x
from back to front, columns along y from right to left, so entry ``i * cells + j`` is at
``x = ahead + (i − (cells − 1)/2) · spacing``, ``y = (j − (cells − 1)/2) · spacing``):

- ``terrain_height`` [m]: the current surface height (ruts included) minus the surface height
  under the base;
- ``terrain_sinkage`` [-]: the soil's *sinkage index*, the static sinkage of one wheel under its
  share of the rover's weight (m g / n_wheels, level ground, slip 0;
  :func:`wtim_gym.terramechanics.steady_state`) divided by the wheel radius, interpolated
  linearly between the grid's samples (so it blends two soils over one cell at a boundary).
  It ranks the soils as a traversability class does: loose soil sinks deeper. It is at most 1
  (a soil on which no sinkage carries the load reads 1: the wheel is buried).

Noise (``height_noise`` [m], ``sinkage_noise`` [-]): the standard deviations of independent
Gaussian noise added to each entry at every observation, drawn from the env's ``np_random``.
Points beyond the terrain read its edge (the grid's clamping).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from wtim_gym.envs.config_checks import check_int, check_mapping, check_real

__all__ = ["TERRAIN_PATCH_DEFAULTS", "TerrainPatch", "check_terrain_patch"]

#: the ``terrain_observation`` defaults: a 9 × 9 grid every 0.5 m (4 m × 4 m), centred 1 m ahead
TERRAIN_PATCH_DEFAULTS: dict[str, Any] = {"cells": 9, "spacing": 0.5, "ahead": 1.0,
                                          "height_noise": 0.0, "sinkage_noise": 0.0}


def check_terrain_patch(config: Mapping[str, Any], key: str = "terrain_observation") -> None:
    """Check the ``terrain_observation`` mapping: ``cells`` an integer in [1, 41], ``spacing`` a
    real in [0.05, 5] m, ``ahead`` in [−10, 10] m, the noises reals in [0, 10] (a ValueError
    naming the key)."""
    sub = check_mapping(config, key, "of terrain patch settings (cells, spacing, ahead, "
                        "height_noise, sinkage_noise)")
    for k in sub:
        if k not in TERRAIN_PATCH_DEFAULTS:
            raise ValueError(f"{key}.{k}: unknown setting; valid: "
                             f"{', '.join(TERRAIN_PATCH_DEFAULTS)}")
    check_int(config, f"{key}.cells", 1, 41)
    check_real(config, f"{key}.spacing", 0.05, 5.0, "m")
    check_real(config, f"{key}.ahead", -10.0, 10.0, "m")
    check_real(config, f"{key}.height_noise", 0.0, 10.0, "m")
    check_real(config, f"{key}.sinkage_noise", 0.0, 10.0)


class TerrainPatch:
    """The patch of the module docstring for one rover; :meth:`prepare` once per terrain,
    :meth:`fill` at every observation."""

    def __init__(self, settings: Mapping[str, Any], wheel: Any, mass: float, n_wheels: int,
                 gravity: float) -> None:
        s = {**TERRAIN_PATCH_DEFAULTS, **settings}
        self.cells = int(s["cells"])
        self.spacing = float(s["spacing"])
        self.ahead = float(s["ahead"])
        self.height_noise = float(s["height_noise"])
        self.sinkage_noise = float(s["sinkage_noise"])
        self.size = self.cells * self.cells
        offsets = (np.arange(self.cells) - 0.5 * (self.cells - 1)) * self.spacing
        px, py = np.meshgrid(self.ahead + offsets, offsets, indexing="ij")
        #: (size,) heading-frame x and y of the points [m], in the observation's order
        self.points_x = px.ravel().copy()
        self.points_y = py.ravel().copy()
        # the points and, last, the base itself (offset 0), queried in one call
        self._px = np.append(self.points_x, 0.0)
        self._py = np.append(self.points_y, 0.0)
        self._wheel, self._load = wheel, mass * gravity / n_wheels
        self._index_cache: dict[Any, float] = {}
        self._sinkage_grid: Any = None

    def sinkage_index(self, soil: Any) -> float:
        """The sinkage index of ``soil`` (static sinkage / wheel radius) [-]."""
        if soil not in self._index_cache:
            from wtim_gym.terramechanics import steady_state

            try:
                z = steady_state(soil, self._wheel, self._load, 0.0).sinkage / self._wheel.radius
            except ValueError:  # no sinkage carries the load: the wheel is buried
                z = 1.0
            if len(self._index_cache) >= 256:  # randomised soils: a new pair every episode
                self._index_cache.clear()
            self._index_cache[soil] = min(float(z), 1.0)
        return self._index_cache[soil]

    def prepare(self, terrain: Any) -> None:
        """Map ``terrain``'s soil map to sinkage indices (once per terrain: a later change of
        its soil map is not seen until the next call)."""
        from wtim_gym.terramechanics import HeightGrid

        table = np.array([self.sinkage_index(s) for s in terrain.soils])
        g = terrain.grid
        self._sinkage_grid = HeightGrid(np.ascontiguousarray(table[terrain.soil_map]),
                                        g.x0, g.y0, g.dx, g.dy)

    def fill(self, height: np.ndarray, sinkage: np.ndarray, terrain: Any, x: float, y: float,
             yaw: float, rng: np.random.Generator | None = None) -> None:
        """Write the patch of a base at world (x, y) [m] heading ``yaw`` [rad] into the
        (size,) views ``height`` and ``sinkage``; ``rng`` draws the noise (if any).

        The sinkage index is interpolated linearly between the grid's samples (on its
        triangles, as the heights are): at a soil boundary it blends the two soils' indices
        over one grid cell."""
        if self._sinkage_grid is None:
            raise RuntimeError("TerrainPatch.prepare(terrain) must be called before fill()")
        c, s = math.cos(yaw), math.sin(yaw)
        wx = x + c * self._px - s * self._py
        wy = y + s * self._px + c * self._py
        h = terrain.grid.query(wx, wy)[0]
        height[:] = h[:-1]
        height -= h[-1]
        sinkage[:] = self._sinkage_grid.query(wx[:-1], wy[:-1])[0]
        if rng is not None and self.height_noise > 0.0:
            height += rng.normal(0.0, self.height_noise, self.size)
        if rng is not None and self.sinkage_noise > 0.0:
            sinkage += rng.normal(0.0, self.sinkage_noise, self.size)
