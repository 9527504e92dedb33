"""Terrain: a height grid with a soil map and soil memory (the paper's "road module").

Frames and layout
-----------------
World frame Σ0: x east/forward, y north/left, z up, metres. The grid holds heights
``h[iy, ix]`` [m] at ``x = x0 + ix * dx``, ``y = y0 + iy * dy`` — the layout of a Bullet
heightfield (rows along y, ``numHeightfieldRows = nx``), triangulated like Bullet along the
(ix+1, iy)–(ix, iy+1) diagonal, so the soil model and Bullet see the same surface.
``soil_map[iy, ix]`` indexes :attr:`Terrain.soils`.

Soil memory
-----------
:attr:`Terrain.heights` is the current (deformed) surface and :attr:`Terrain.heights0` the
undisturbed one. The C core lowers cells to the rim's exit line where they leave a wheel's contact
patch (ruts, with the rut recovery that the exit angle encodes) and excavates under wheels that
slip above :attr:`SoilMemory.dig_slip0`, throwing the spoil behind them (see ``docs/physics.md``).
With :attr:`SoilMemory.compaction` on, :attr:`Terrain.preload` [m] keeps how deep each cell was
compacted (a rut adds its depth, spoil resets it, digging leaves it), and a later wheel reloads
that soil stiffly instead of sinking into the rut floor as into fresh soil (multi-pass).
All generators are seeded and deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager

import numpy as np

from wtim_gym.sim import portable
from wtim_gym.terramechanics import HeightGrid, Soil, SoilMemory

__all__ = ["SoilMemory", "Terrain"]  # SoilMemory: wtim_gym.terramechanics's, the one type


def _as_soil(soil: Soil | str) -> Soil:
    if isinstance(soil, Soil):
        return soil
    if isinstance(soil, str):
        from wtim_gym.config import load_soil

        return load_soil(soil)
    raise ValueError(f"soil must be a Soil or the name of a configs/soils file, got {soil!r}")


class Terrain:
    """Height grid + soil map + soil memory.

    Args:
        heights: (ny, nx) heights [m], copied; ny, nx >= 2.
        spacing: cell size [m], one number or (dx, dy).
        soils: the soils the map refers to (a Soil or a configs/soils name, or a sequence).
        soil_map: (ny, nx) int indices into ``soils``; None = soil 0 everywhere.
        origin: world (x, y) of sample (0, 0) [m]; None centres the grid on (0, 0).
        memory: soil memory parameters.
    """

    def __init__(self, heights: np.ndarray, spacing: float | Sequence[float],
                 soils: Soil | str | Sequence[Soil | str], soil_map: np.ndarray | None = None,
                 origin: Sequence[float] | None = None,
                 memory: SoilMemory | None = None) -> None:
        h = np.array(heights, dtype=np.float64, copy=True, order="C")
        if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
            raise ValueError(f"heights must be a 2-D array with at least 2 x 2 samples, got shape "
                             f"{h.shape}")
        if not np.all(np.isfinite(h)):
            raise ValueError("heights must be finite")
        sp = (float(spacing), float(spacing)) if np.isscalar(spacing) else tuple(
            float(s) for s in spacing)  # type: ignore[arg-type]
        if len(sp) != 2 or not all(math.isfinite(s) and s > 0 for s in sp):
            raise ValueError(f"spacing must be > 0 m (one value or (dx, dy)), got {spacing!r}")
        self.dx, self.dy = sp
        self.ny, self.nx = h.shape
        if origin is None:
            origin = (-0.5 * (self.nx - 1) * self.dx, -0.5 * (self.ny - 1) * self.dy)
        if len(origin) != 2 or not all(math.isfinite(float(o)) for o in origin):
            raise ValueError(f"origin must be two finite numbers, got {origin!r}")
        self.x0, self.y0 = float(origin[0]), float(origin[1])
        if isinstance(soils, Soil | str):
            soils = [soils]
        self.soils: tuple[Soil, ...] = tuple(_as_soil(s) for s in soils)
        if not self.soils:
            raise ValueError("soils must name at least one soil")
        if soil_map is None:
            smap = np.zeros(h.shape, dtype=np.int32)
        else:
            smap = np.array(soil_map, dtype=np.int32, copy=True, order="C")
            if smap.shape != h.shape:
                raise ValueError(f"soil_map shape {smap.shape} must equal heights shape {h.shape}")
            if smap.min() < 0 or smap.max() >= len(self.soils):
                raise ValueError(f"soil_map values must be in [0, {len(self.soils)})")
        self.soil_map = smap
        self.memory = memory or SoilMemory()
        self.heights0 = h
        self.heights = h.copy()
        #: the current surface as the API's grid type (it references :attr:`heights`: the
        #: ruts and digging edit that array in place, and every query sees them)
        self.grid = HeightGrid(self.heights, self.x0, self.y0, self.dx, self.dy)
        #: (ny, nx) compaction memory [m]: how deep each cell's soil was compacted below the
        #: present surface (read and updated by the core when ``memory.compaction`` is on)
        self.preload = np.zeros_like(h)

    # ------------------------------------------------------------------ queries
    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the grid [m]."""
        return (self.x0, self.x0 + (self.nx - 1) * self.dx, self.y0,
                self.y0 + (self.ny - 1) * self.dy)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        xmin, xmax, ymin, ymax = self.extent
        return xmin + margin <= x <= xmax - margin and ymin + margin <= y <= ymax - margin

    def height(self, x: np.ndarray | float, y: np.ndarray | float
               ) -> tuple[np.ndarray, np.ndarray]:
        """Current surface height [m] and unit upward normal at world points (x, y), as 1-D
        arrays (points outside are clamped to the border; :meth:`HeightGrid.query`)."""
        h, n, _ = self.grid.query(np.atleast_1d(np.asarray(x, dtype=np.float64)),
                                  np.atleast_1d(np.asarray(y, dtype=np.float64)))
        return h, n

    def soil_index(self, x: float, y: float) -> int:
        """Index of the soil at the cell nearest to (x, y) (clamped to the grid)."""
        ix = min(max(int(math.floor((x - self.x0) / self.dx + 0.5)), 0), self.nx - 1)
        iy = min(max(int(math.floor((y - self.y0) / self.dy + 0.5)), 0), self.ny - 1)
        return int(self.soil_map[iy, ix])

    def soil_indices(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """:meth:`soil_index` at arrays of points (x, y) [m], as an int array of their shape."""
        ix = np.clip(np.floor((np.asarray(x) - self.x0) / self.dx + 0.5), 0, self.nx - 1)
        iy = np.clip(np.floor((np.asarray(y) - self.y0) / self.dy + 0.5), 0, self.ny - 1)
        return self.soil_map[iy.astype(np.intp), ix.astype(np.intp)]

    def soil_at(self, x: float, y: float) -> Soil:
        return self.soils[self.soil_index(x, y)]

    def deformation(self) -> np.ndarray:
        """heights0 − heights [m]: rut and excavation depth (negative where spoil was laid)."""
        return self.heights0 - self.heights

    def reset(self) -> None:
        """Undo all soil memory (ruts, digging, compaction) in place (buffers keep their
        identity)."""
        self.heights[...] = self.heights0
        self.preload[...] = 0.0

    @contextmanager
    def restoring(self, soil_swap: Mapping[int, int] | None = None) -> Iterator[Terrain]:
        """A block whose marks on the soil are undone when it ends, also by an exception.

        Inside, the cells of soil ``i`` read as soil ``soil_swap[i]`` (indices into
        :attr:`soils`). On exit the soil map, :attr:`heights`, :attr:`heights0` and
        :attr:`preload` get their values from the block's start back, in place, so the
        simulation's references stay valid. For example, to let a rover settle on a firmer
        soil than the one it then drives on, leaving no footprint::

            with terrain.restoring(soil_swap={1: 2}):
                sim.step(n_settle)
        """
        swap = dict(soil_swap or {})
        for src, dst in swap.items():
            for name, k in (("soil_swap key", src), ("soil_swap value", dst)):
                if not (isinstance(k, int | np.integer) and 0 <= k < len(self.soils)):
                    raise ValueError(f"{name} {k!r} is invalid: must be a soil index in "
                                     f"[0, {len(self.soils)})")
        cells = {src: self.soil_map == src for src in swap}
        saved = (self.soil_map.copy(), self.heights.copy(), self.heights0.copy(),
                 self.preload.copy())
        for src, dst in swap.items():
            self.soil_map[cells[src]] = dst
        try:
            yield self
        finally:
            for array, value in zip((self.soil_map, self.heights, self.heights0, self.preload),
                                    saved, strict=True):
                array[...] = value

    def cell_xy(self) -> tuple[np.ndarray, np.ndarray]:
        """World x (nx,) and y (ny,) coordinates of the samples [m]."""
        return (self.x0 + self.dx * np.arange(self.nx), self.y0 + self.dy * np.arange(self.ny))

    # --------------------------------------------------------------- generators
    @classmethod
    def _grid(cls, size: Sequence[float] | float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
        sx, sy = (float(size), float(size)) if np.isscalar(size) else map(float, size)  # type: ignore[arg-type]
        if not (0 < sx < math.inf and 0 < sy < math.inf and 0 < spacing < math.inf):
            raise ValueError(f"size {size!r} and spacing {spacing!r} must be finite and > 0 m")
        nx = int(round(sx / spacing)) + 1
        ny = int(round(sy / spacing)) + 1
        if nx < 2 or ny < 2:
            raise ValueError(f"size {size!r} holds fewer than 2 samples at spacing {spacing} m")
        if nx * ny > 4_000_000:
            raise ValueError(f"grid of {nx} x {ny} samples is too large (max 4e6 samples)")
        x = (np.arange(nx) - 0.5 * (nx - 1)) * spacing
        y = (np.arange(ny) - 0.5 * (ny - 1)) * spacing
        return np.meshgrid(x, y)

    @classmethod
    def flat(cls, soil: Soil | str, size: Sequence[float] | float = 20.0, spacing: float = 0.05,
             memory: SoilMemory | None = None) -> Terrain:
        """Level ground of one soil, centred on the origin."""
        X, _ = cls._grid(size, spacing)
        return cls(np.zeros_like(X), spacing, soil, memory=memory)

    @classmethod
    def slope(cls, soil: Soil | str, angle: float, azimuth: float = 0.0,
              size: Sequence[float] | float = 20.0, spacing: float = 0.05,
              memory: SoilMemory | None = None) -> Terrain:
        """A plane rising at ``angle`` [rad] towards the direction ``azimuth`` [rad from +x]."""
        if not (math.isfinite(angle) and abs(angle) < math.radians(60)):
            raise ValueError(f"angle = {angle!r} rad must be finite and in (-60, 60) deg")
        if not math.isfinite(azimuth):
            raise ValueError(f"azimuth = {azimuth!r} must be finite")
        X, Y = cls._grid(size, spacing)
        h = math.tan(angle) * (X * math.cos(azimuth) + Y * math.sin(azimuth))
        return cls(h, spacing, soil, memory=memory)

    @classmethod
    def soft_patch(cls, firm: Soil | str, soft: Soil | str, center: Sequence[float] = (0.0, 0.0),
                   radius: float = 2.0, depth: float = 0.0, size: Sequence[float] | float = 20.0,
                   spacing: float = 0.05, memory: SoilMemory | None = None) -> Terrain:
        """A round patch (a sand pit) of ``soft`` soil in ``firm`` ground.

        ``depth`` [m] optionally lowers the patch's surface with a smooth (cosine) rim, the
        shape of a wind-filled hollow.
        """
        if not (radius > 0 and math.isfinite(radius)):
            raise ValueError(f"radius = {radius!r} must be > 0 m")
        if not (depth >= 0 and math.isfinite(depth)):
            raise ValueError(f"depth = {depth!r} must be >= 0 m")
        X, Y = cls._grid(size, spacing)
        r = np.hypot(X - center[0], Y - center[1])
        smap = (r <= radius).astype(np.int32)
        h = -depth * 0.5 * (1 + portable.cos(np.pi * np.clip(r / radius, 0, 1)))
        return cls(h, spacing, [firm, soft], smap, memory=memory)

    @classmethod
    def rough(cls, soil: Soil | str, rms: float = 0.02, correlation: float = 0.5,
              hurst: float = 0.8, seed: int = 0, size: Sequence[float] | float = 20.0,
              spacing: float = 0.05, memory: SoilMemory | None = None) -> Terrain:
        """Seeded fractal (fBm) roughness by spectral synthesis.

        Power spectrum ∝ (1 + (k ℓ)²)^−(H+1) with correlation length ℓ = ``correlation`` [m] and
        Hurst exponent ``hurst``; scaled to the standard deviation ``rms`` [m].
        """
        if not (rms >= 0 and correlation > 0 and 0 < hurst <= 1):
            raise ValueError(f"rms >= 0 m ({rms!r}), correlation > 0 m ({correlation!r}) and "
                             f"hurst in (0, 1] ({hurst!r}) are required")
        X, _ = cls._grid(size, spacing)
        ny, nx = X.shape
        rng = np.random.default_rng(seed)
        kx = 2 * np.pi * np.fft.rfftfreq(nx, spacing)
        ky = 2 * np.pi * np.fft.fftfreq(ny, spacing)
        K = np.hypot(*np.meshgrid(kx, ky))
        amp = portable.power(1.0 + (K * correlation) ** 2, -(hurst + 1.0) / 2.0)
        phase = rng.uniform(0, 2 * np.pi, K.shape)
        spec = amp * (rng.standard_normal(K.shape) * portable.cis(phase))
        spec[0, 0] = 0.0
        h = np.fft.irfft2(spec, s=(ny, nx))
        sd = h.std()
        h = h * (rms / sd) if sd > 0 else h * 0.0
        return cls(h, spacing, soil, memory=memory)

    @classmethod
    def hillside(cls, firm: Soil | str, loose: Soil | str, grade: float,
                 drifts: Sequence[Sequence[float]] = (), size: Sequence[float] | float = 16.0,
                 spacing: float = 0.1, memory: SoilMemory | None = None) -> Terrain:
        """A plane rising at ``grade`` [rad] towards +x, of ``firm`` soil with elliptical drifts
        of ``loose`` soil (soil index 1).

        Each drift is ``(cx, cy, a, b, angle)``: centre (x, y) [m], semi-axes a, b [m] (> 0)
        and the direction of ``a`` [rad from +x]. The surface stays the plane: a drift changes
        the soil, not the height.
        """
        if not (math.isfinite(grade) and abs(grade) < math.radians(60)):
            raise ValueError(f"grade = {grade!r} rad must be finite and in (-60, 60) deg")
        X, Y = cls._grid(size, spacing)
        smap = np.zeros(X.shape, dtype=np.int32)
        for i, d in enumerate(drifts):
            if len(d) != 5 or not all(math.isfinite(float(v)) for v in d):
                raise ValueError(f"drifts[{i}] = {d!r} is invalid: must be 5 finite numbers "
                                 "(cx, cy, a, b, angle)")
            cx, cy, a, b, ang = map(float, d)
            if not (a > 0.0 and b > 0.0):
                raise ValueError(f"drifts[{i}]: semi-axes a = {a!r}, b = {b!r} must be > 0 m")
            ca, sa = math.cos(ang), math.sin(ang)
            u = (X - cx) * ca + (Y - cy) * sa
            v = -(X - cx) * sa + (Y - cy) * ca
            smap[(u / a) ** 2 + (v / b) ** 2 <= 1.0] = 1
        return cls(math.tan(grade) * X, spacing, [firm, loose], smap, memory=memory)

    @classmethod
    def patches(cls, soils: Sequence[Soil | str], n_patches: int = 12, seed: int = 0,
                size: Sequence[float] | float = 20.0, spacing: float = 0.05,
                memory: SoilMemory | None = None) -> Terrain:
        """Level ground split into ``n_patches`` seeded Voronoi cells of the given soils."""
        if len(soils) < 1 or n_patches < 1:
            raise ValueError("patches needs at least one soil and n_patches >= 1")
        X, Y = cls._grid(size, spacing)
        rng = np.random.default_rng(seed)
        cx = rng.uniform(X.min(), X.max(), n_patches)
        cy = rng.uniform(Y.min(), Y.max(), n_patches)
        which = rng.integers(0, len(soils), n_patches)
        d2 = (X[..., None] - cx) ** 2 + (Y[..., None] - cy) ** 2
        smap = which[np.argmin(d2, axis=-1)].astype(np.int32)
        return cls(np.zeros_like(X), spacing, list(soils), smap, memory=memory)
