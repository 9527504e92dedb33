"""Energy-optimal routes on a terrain: a travel-cost table from the core's steady state, and a
grid search (Dijkstra) over the terrain's heights and soil map.

The cost model is the steady state of :func:`wtim_gym.terramechanics.steady_state` for a rover
driving straight at constant speed along a grade ``g`` [rad] (positive uphill along the direction
of travel; side-slope forces ignored): each of the ``n_wheels`` wheels carries
``m g cos(g) / n_wheels``, the ``n_driven`` driven wheels together pull ``m g sin(g)``, and each
runs at the smallest slip (on a grid of slips) that gives its share of that pull. The electrical
energy per metre of slope travelled is the driven wheels' mechanical work per metre, torque ·
ω / v = T / (r (1 − s)), divided by the drive's efficiency; a braking wheel (negative torque) costs
nothing (no regeneration). A grade that no slip in the grid carries is impassable (``inf``).

Frames: world Σ0 (x, y horizontal, z up) [m], as :class:`~wtim_gym.sim.terrain.Terrain`.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wtim_gym.terramechanics import ModelOptions, Soil, Wheel, steady_state
from wtim_gym.validation import check_real

__all__ = ["TravelCost", "Route", "travel_cost", "energy_route", "route_cost"]

#: the 16 moves of the search: the 8 neighbours and the 8 knight's moves (headings every
#: 22.5°–26.6°, so that a route need not zigzag to follow a bearing)
_MOVES = np.array([(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1),
                   (2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1)])


@dataclass(frozen=True)
class TravelCost:
    """Electrical energy per metre of slope travelled [J/m], per soil and grade.

    Attributes:
        grades: (n,) increasing grades [rad] along the direction of travel (positive uphill).
        cost: (n_soils, n) energy per metre [J/m]; ``inf`` where the grade is impassable.
        slip: (n_soils, n) the steady slip at each grade [-] (NaN where impassable).
    """

    grades: np.ndarray
    cost: np.ndarray
    slip: np.ndarray

    def at(self, soil: int | np.ndarray, grade: float | np.ndarray) -> np.ndarray:
        """Cost [J/m] of soil index ``soil`` at ``grade`` [rad], linear between the table's
        grades; ``inf`` beyond the table or where either neighbour is impassable."""
        g = np.asarray(grade, dtype=float)
        k = np.asarray(soil)
        pos = np.interp(g, self.grades, np.arange(self.grades.size), left=-1.0, right=-1.0)
        lo = np.clip(np.floor(pos).astype(int), 0, self.grades.size - 2)
        f = pos - lo
        c0, c1 = self.cost[k, lo], self.cost[k, lo + 1]
        with np.errstate(invalid="ignore"):
            mix = np.where(np.isfinite(c0) & np.isfinite(c1), c0 + f * (c1 - c0), np.inf)
        out = np.where(f <= 0.0, c0, np.where(f >= 1.0, c1, mix))
        return np.where(pos < 0.0, np.inf, out)


def travel_cost(soils: Sequence[Soil], wheel: Wheel, mass: float, *, n_wheels: int = 4,
                n_driven: int = 4, efficiency: float = 0.8, gravity: float = 9.80665,
                max_grade: float = math.radians(30.0), n_grades: int = 61,
                options: ModelOptions | None = None) -> TravelCost:
    """The :class:`TravelCost` table of ``soils`` for a rover of ``mass`` [kg] on ``wheel``s.

    Grades from −``max_grade`` to +``max_grade`` [rad] in ``n_grades`` steps; slips searched on a
    grid of 0.01 (uphill: 0 to 0.95; downhill: 0 to −0.95). ``efficiency`` in (0, 1] is the
    drive's (motor and gearbox) from wheel work to electrical energy.
    """
    check_real(mass, "mass", 0.0, 1e6, "kg", lo_open=True)
    check_real(efficiency, "efficiency", 0.0, 1.0, lo_open=True)
    check_real(gravity, "gravity", 0.0, 100.0, "m/s^2", lo_open=True)
    check_real(max_grade, "max_grade", 0.0, math.radians(60.0), "rad", lo_open=True)
    if not (isinstance(n_wheels, int) and isinstance(n_driven, int)
            and 1 <= n_driven <= n_wheels):
        raise ValueError(f"n_wheels = {n_wheels!r} and n_driven = {n_driven!r} are invalid: "
                         "integers with 1 <= n_driven <= n_wheels")
    if not (isinstance(n_grades, int) and n_grades >= 3):
        raise ValueError(f"n_grades = {n_grades!r} is invalid: an integer >= 3")
    grades = np.linspace(-max_grade, max_grade, n_grades)
    cost = np.full((len(soils), n_grades), np.inf)
    slip = np.full((len(soils), n_grades), np.nan)
    for k, soil in enumerate(soils):
        for j, g in enumerate(grades):
            load = mass * gravity * math.cos(g) / n_wheels
            need = mass * gravity * math.sin(g) / n_driven
            for s in (np.arange(0.0, 0.951, 0.01) if need >= 0 else -np.arange(0.0, 0.951, 0.01)):
                try:
                    r = steady_state(soil, wheel, load, float(s), options=options)
                except ValueError:
                    continue
                if (r.drawbar_pull >= need) if need >= 0 else (r.drawbar_pull <= need):
                    work = max(r.driving_torque, 0.0) / (wheel.radius * (1.0 - s))
                    cost[k, j] = n_driven * work / efficiency
                    slip[k, j] = s
                    break
    return TravelCost(grades, cost, slip)


@dataclass(frozen=True)
class Route:
    """A route found by :func:`energy_route`.

    Attributes:
        points: (k, 2) world (x, y) waypoints [m], from the start to the goal.
        energy: the cost model's energy of the route [J] (``inf`` if none exists).
        length: its horizontal length [m].
    """

    points: np.ndarray
    energy: float
    length: float


def _nodes(terrain, cell: float, margin: float):
    xmin, xmax, ymin, ymax = terrain.extent
    xs = np.arange(xmin + margin, xmax - margin + 1e-9, cell)
    ys = np.arange(ymin + margin, ymax - margin + 1e-9, cell)
    X, Y = np.meshgrid(xs, ys)
    h, _ = terrain.height(X.ravel(), Y.ravel())
    ix = np.clip(np.floor((X - terrain.x0) / terrain.dx + 0.5).astype(int), 0, terrain.nx - 1)
    iy = np.clip(np.floor((Y - terrain.y0) / terrain.dy + 0.5).astype(int), 0, terrain.ny - 1)
    return xs, ys, h.reshape(X.shape), terrain.soil_map[iy, ix]


def _edge_cost(table: TravelCost, h: np.ndarray, soil: np.ndarray,
               a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray],
               run: float) -> np.ndarray:
    """Energy [J] of the straight moves from nodes ``a`` to nodes ``b`` (index arrays), over the
    horizontal distance ``run`` [m]: the mean of both end soils' cost at the move's grade,
    times the slope length."""
    rise = h[b] - h[a]
    grade = np.arctan2(rise, run)
    per_m = 0.5 * (table.at(soil[a], grade) + table.at(soil[b], grade))
    return per_m * np.hypot(run, rise)


def energy_route(terrain, start: Sequence[float], goal: Sequence[float], table: TravelCost, *,
                 cell: float = 0.25, margin: float = 0.5) -> Route:
    """The least-energy route from ``start`` to ``goal`` (world (x, y) [m]) over ``terrain``.

    Dijkstra's search on nodes every ``cell`` m (at least ``margin`` m inside the terrain's
    edge), each linked to its 16 neighbours (:data:`_MOVES`) by a straight move whose energy is
    :func:`_edge_cost`'s, from the terrain's current heights and soil map. The start and goal
    snap to their nearest nodes; the route's first and last points are ``start`` and ``goal``.
    """
    check_real(cell, "cell", 0.01, 10.0, "m")
    xs, ys, h, soil = _nodes(terrain, cell, margin)
    ny, nx = h.shape

    def node(p: Sequence[float], name: str) -> tuple[int, int]:
        x, y = float(p[0]), float(p[1])
        if not terrain.contains(x, y, margin - 1e-9):
            raise ValueError(f"{name} = ({x:g}, {y:g}) is invalid: must lie at least "
                             f"{margin:g} m inside the terrain {terrain.extent}")
        return (min(max(int(round((y - ys[0]) / cell)), 0), ny - 1),
                min(max(int(round((x - xs[0]) / cell)), 0), nx - 1))

    s_node, g_node = node(start, "start"), node(goal, "goal")
    # every move's energy, per move, as (ny, nx) arrays (inf off the grid)
    edge = np.full((len(_MOVES), ny, nx), np.inf)
    for m, (dx, dy) in enumerate(_MOVES):
        ya, yb = slice(max(0, -dy), ny - max(0, dy)), slice(max(0, dy), ny - max(0, -dy) or None)
        xa, xb = slice(max(0, -dx), nx - max(0, dx)), slice(max(0, dx), nx - max(0, -dx) or None)
        run = cell * math.hypot(dx, dy)
        iy_a, ix_a = np.mgrid[ya, xa]
        iy_b, ix_b = np.mgrid[yb, xb]
        edge[m][ya, xa] = _edge_cost(table, h, soil, (iy_a, ix_a), (iy_b, ix_b), run)
    dist = np.full((ny, nx), np.inf)
    prev = np.full((ny, nx), -1, dtype=np.int64)
    dist[s_node] = 0.0
    heap = [(0.0, s_node[0], s_node[1])]
    while heap:
        d, iy, ix = heapq.heappop(heap)
        if d > dist[iy, ix]:
            continue
        if (iy, ix) == g_node:
            break
        costs = edge[:, iy, ix]
        for m in np.flatnonzero(np.isfinite(costs)):
            jy, jx = iy + _MOVES[m, 1], ix + _MOVES[m, 0]
            nd = d + costs[m]
            if nd < dist[jy, jx]:
                dist[jy, jx] = nd
                prev[jy, jx] = iy * nx + ix
                heapq.heappush(heap, (nd, jy, jx))
    if not math.isfinite(dist[g_node]):
        return Route(np.array([start, goal], dtype=float), math.inf, math.nan)
    path = [g_node]
    while path[-1] != s_node:
        k = int(prev[path[-1]])
        path.append((k // nx, k % nx))
    pts = np.array([(xs[ix], ys[iy]) for iy, ix in reversed(path)])
    pts[0], pts[-1] = start, goal
    return Route(pts, float(dist[g_node]), float(np.hypot(*np.diff(pts, axis=0).T).sum()))


def route_cost(terrain, points: np.ndarray, table: TravelCost, step: float = 0.1) -> float:
    """The cost model's energy [J] of driving the polyline ``points`` ((k, 2) world x, y [m]),
    resampled every ``step`` m: for comparing a route with the straight line on one model."""
    pts = np.asarray(points, dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(math.ceil(s[-1] / step)) + 1)
    t = np.linspace(0.0, s[-1], n)
    x, y = np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])
    h, _ = terrain.height(x, y)
    k = np.array([terrain.soil_index(a, b) for a, b in zip(x, y, strict=True)])
    run = np.diff(t)
    rise = np.diff(h)
    grade = np.arctan2(rise, run)
    per_m = 0.5 * (table.at(k[:-1], grade) + table.at(k[1:], grade))
    return float(np.sum(per_m * np.hypot(run, rise)))
