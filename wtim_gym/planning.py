"""Energy-optimal routes on a terrain: a travel-cost table from the core's steady state, with
side-slope forces, and a grid search (Dijkstra) over the terrain's heights and soil map.

**The cost model.** A rover drives at constant speed along a *track* on a hillside of grade
``θ`` [rad] (the local surface's steepest slope), the track at ``ψ`` [rad] from the uphill fall
line (0: straight up, π/2: along the contour, π: straight down). Its ``n_wheels`` wheels carry
``m g cos θ / n_wheels`` each. To hold the track against gravity's across-track component the
rover *crabs*: its heading turns uphill of the track by a crab angle ``β`` (>= 0), so that each
wheel runs at slip angle β and its lateral force (the core's ``Fy`` at that slip angle) holds
its share ``m g sin θ |sin(ψ − β)| / n_wheels``, while the ``n_driven`` driven wheels pull
gravity's along-heading component ``m g sin θ cos(ψ − β) / n_driven`` each (negative: braking).
On a grid of longitudinal slips ``s`` and crab angles β, the rover crabs at the least β whose
lateral force (:func:`wtim_gym.terramechanics.steady_state`) holds its share at that slip (the
equilibrium crab); a slip whose drawbar pull at its crab meets the along-heading share is
feasible, and the cost is the least over the feasible slips of the electrical energy per
metre of track::

    E = n_driven · (max(T, 0) · cos β / (r (1 − s)) / efficiency + winding_loss · T² / v)

[J/m] (T the driving torque, −My; the longitudinal speed ω r (1 − s) is the track speed × cos β;
the second term, the motors' copper losses at the track speed v, is optional; a braking wheel
does no work: no regeneration). No feasible (s, β): the move is impassable
(``inf``). Neglected: the skid-steer's yaw moment, load transfer between the wheels, transients.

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
_SLIPS = np.concatenate([-np.arange(0.5, 0.0, -0.05), np.arange(0.0, 0.951, 0.02)])
_CRABS = np.radians(np.arange(0.0, 50.1, 2.0))


@dataclass(frozen=True)
class TravelCost:
    """Electrical energy per metre of track [J/m], per soil, grade and heading.

    Attributes:
        grades: (n_g,) increasing hillside grades θ [rad], from 0.
        headings: (n_h,) track angles ψ from the uphill fall line [rad], 0 to π.
        cost: (n_soils, n_g, n_h) energy per metre of track [J/m]; ``inf`` where impassable.
        slip: (n_soils, n_g, n_h) the longitudinal slip at that cost [-] (NaN: impassable).
        crab: (n_soils, n_g, n_h) the crab angle β [rad] (NaN: impassable).
    """

    grades: np.ndarray
    headings: np.ndarray
    cost: np.ndarray
    slip: np.ndarray
    crab: np.ndarray

    def at(self, soil: int | np.ndarray, grade: float | np.ndarray,
           heading: float | np.ndarray) -> np.ndarray:
        """Cost [J/m] of soil index ``soil`` at hillside ``grade`` [rad] and track ``heading``
        [rad from the uphill fall line; its sign is ignored]: bilinear in (grade, heading) over
        the passable corners of its cell; ``inf`` beyond the grades or where the nearest corner
        is impassable."""
        k = np.asarray(soil)
        g = np.asarray(grade, dtype=float)
        h = np.abs(np.asarray(heading, dtype=float))
        h = np.where(h > math.pi, 2.0 * math.pi - h, h)
        pg = np.interp(g, self.grades, np.arange(self.grades.size), right=-1.0)
        ph = np.interp(h, self.headings, np.arange(self.headings.size))
        beyond = (pg < 0.0) | (g > self.grades[-1])
        pg = np.clip(pg, 0.0, self.grades.size - 1.0)
        i0 = np.minimum(np.floor(pg).astype(int), self.grades.size - 2)
        j0 = np.minimum(np.floor(ph).astype(int), self.headings.size - 2)
        fg, fh = pg - i0, ph - j0
        shape = np.broadcast(k, g, h).shape
        num, den = np.zeros(shape), np.zeros(shape)
        nearest, w_max = np.zeros(shape), np.full(shape, -1.0)
        for di, wi in ((0, 1.0 - fg), (1, fg)):
            for dj, wj in ((0, 1.0 - fh), (1, fh)):
                w = np.broadcast_to(wi * wj, shape)
                c = np.broadcast_to(self.cost[k, i0 + di, j0 + dj], shape)
                fin = np.isfinite(c)
                num = num + np.where(fin, w * np.where(fin, c, 0.0), 0.0)
                den = den + np.where(fin, w, 0.0)
                take = w > w_max
                nearest, w_max = np.where(take, c, nearest), np.where(take, w, w_max)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = np.where(np.isfinite(nearest) & (den > 0.0), num / den, np.inf)
        return np.where(beyond, np.inf, out)


def travel_cost(soils: Sequence[Soil], wheel: Wheel, mass: float, *, n_wheels: int = 4,
                n_driven: int = 4, efficiency: float = 0.8, gravity: float = 9.80665,
                max_grade: float = math.radians(30.0), n_grades: int = 16,
                n_headings: int = 19, winding_loss: float = 0.0, speed: float = 0.5,
                max_slip: float = 0.95, options: ModelOptions | None = None) -> TravelCost:
    """The :class:`TravelCost` table of ``soils`` for a rover of ``mass`` [kg] on ``wheel``s.

    Grades from 0 to ``max_grade`` [rad] in ``n_grades`` steps, headings from 0 to π in
    ``n_headings``; slips searched on a grid (−0.5 to 0 every 0.05, 0 to 0.95 every 0.02) and
    crab angles from 0 to 50° every 2°. ``efficiency`` in (0, 1] is the drive's (motor and
    gearbox), from wheel work to electrical energy. ``winding_loss`` [W/(N m)²] adds the
    motors' copper losses, ``winding_loss · T²`` per driven wheel at wheel torque T, over the
    time a metre takes at the track ``speed`` [m/s]: for a DC motor of resistance R, torque
    constant k_t and gear ratio N behind a gearbox of efficiency η, R / (k_t N η)². A move
    that needs a longitudinal slip above ``max_slip`` (in (0, 0.95]) is impassable: for a
    slip-limiting traction controller, which would crawl there. About 1 s per soil at the
    defaults.
    """
    check_real(max_slip, "max_slip", 0.0, 0.95, lo_open=True)
    check_real(winding_loss, "winding_loss", 0.0, 1e6, "W/(N m)^2")
    check_real(speed, "speed", 0.0, 100.0, "m/s", lo_open=True)
    check_real(mass, "mass", 0.0, 1e6, "kg", lo_open=True)
    check_real(efficiency, "efficiency", 0.0, 1.0, lo_open=True)
    check_real(gravity, "gravity", 0.0, 100.0, "m/s^2", lo_open=True)
    check_real(max_grade, "max_grade", 0.0, math.radians(60.0), "rad", lo_open=True)
    if not (isinstance(n_wheels, int) and isinstance(n_driven, int)
            and 1 <= n_driven <= n_wheels):
        raise ValueError(f"n_wheels = {n_wheels!r} and n_driven = {n_driven!r} are invalid: "
                         "integers with 1 <= n_driven <= n_wheels")
    for name, n in (("n_grades", n_grades), ("n_headings", n_headings)):
        if not (isinstance(n, int) and n >= 2):
            raise ValueError(f"{name} = {n!r} is invalid: an integer >= 2")
    grades = np.linspace(0.0, max_grade, n_grades)
    headings = np.linspace(0.0, math.pi, n_headings)
    shape = (len(soils), n_grades, n_headings)
    cost, slip, crab = np.full(shape, np.inf), np.full(shape, np.nan), np.full(shape, np.nan)
    for k, soil in enumerate(soils):
        for i, theta in enumerate(grades):
            fx, fy, work, torque = _force_grid(
                soil, wheel, mass * gravity * math.cos(theta) / n_wheels, options)
            copper = winding_loss * np.maximum(torque, 0.0) ** 2 / speed  # [J/m] per wheel
            weight = mass * gravity * math.sin(theta)
            for j, psi in enumerate(headings):
                rel = psi - _CRABS  # the heading's angle from the uphill fall line
                need_x = weight * np.cos(rel) / n_driven
                need_y = weight * np.abs(np.sin(rel)) / n_wheels
                # the equilibrium crab at each slip: the least crab whose lateral force holds
                # the rover (pointing uphill: the heading may not turn past the fall line)
                holds = ((np.abs(fy) >= need_y[None, :] - 1e-9)
                         & ((rel >= 0.0) | (_CRABS == 0.0))[None, :])
                b_eq = np.argmax(holds, axis=1)
                rows = np.arange(_SLIPS.size)
                ok = (holds[rows, b_eq] & (fx[rows, b_eq] >= need_x[b_eq])
                      & (_SLIPS <= max_slip + 1e-12))
                energy = np.where(ok, n_driven * (work[rows, b_eq] * np.cos(_CRABS[b_eq])
                                                  / efficiency + copper[rows, b_eq]), np.inf)
                a = int(np.argmin(energy))
                if math.isfinite(energy[a]):
                    cost[k, i, j] = energy[a]
                    slip[k, i, j] = _SLIPS[a]
                    crab[k, i, j] = _CRABS[b_eq[a]]
    return TravelCost(grades, headings, cost, slip, crab)


def _force_grid(soil: Soil, wheel: Wheel, load: float, options: ModelOptions | None):
    """Drawbar pull Fx [N], lateral force Fy [N], work per metre of longitudinal travel
    max(T, 0) / (r (1 − s)) [J/m] and driving torque T [N m] of one wheel under ``load``, over
    (_SLIPS, _CRABS); NaN where the core finds no steady state (never feasible)."""
    shape = (_SLIPS.size, _CRABS.size)
    fx, fy, work = np.full(shape, np.nan), np.full(shape, np.nan), np.full(shape, np.nan)
    torque = np.full(shape, np.nan)
    for a, s in enumerate(_SLIPS):
        for b, beta in enumerate(_CRABS):
            try:
                r = steady_state(soil, wheel, load, float(s), float(beta), options=options)
            except ValueError:
                continue
            fx[a, b], fy[a, b] = r.force[0], r.force[1]
            work[a, b] = max(r.driving_torque, 0.0) / (wheel.radius * (1.0 - s))
            torque[a, b] = r.driving_torque
    return fx, fy, work, torque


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


def _slope_terms(terrain, x: np.ndarray, y: np.ndarray):
    """Heights [m], hillside grade θ [rad] and uphill azimuth [rad] at world points."""
    h, n = terrain.height(x.ravel(), y.ravel())
    gx, gy = -n[:, 0] / n[:, 2], -n[:, 1] / n[:, 2]
    shape = np.shape(x)
    return (h.reshape(shape), np.arctan(np.hypot(gx, gy)).reshape(shape),
            np.arctan2(gy, gx).reshape(shape))


def _move_cost(table: TravelCost, soil: tuple, grade: tuple, uphill: tuple, direction, run,
               rise):
    """Energy [J] of straight moves of horizontal length ``run`` [m] in the world direction
    ``direction`` [rad], from their start and end nodes' soil index, hillside grade and uphill
    azimuth (each a pair (start, end)): the mean of both soils' cost at the mean grade and the
    heading from the mean uphill direction, times the slope length."""
    soil_a, soil_b = soil
    grade = 0.5 * (grade[0] + grade[1])
    uphill = np.arctan2(np.sin(uphill[0]) + np.sin(uphill[1]),
                        np.cos(uphill[0]) + np.cos(uphill[1]))
    psi = direction - uphill
    per_m = 0.5 * (table.at(soil_a, grade, psi) + table.at(soil_b, grade, psi))
    return per_m * np.hypot(run, rise)


def _clearance_soils(terrain, X: np.ndarray, Y: np.ndarray, table: TravelCost,
                     clearance: float) -> np.ndarray:
    """Per node, the soil index that prices it: of the soils within ``clearance`` m of the
    node, the costliest (by its mean cost over the table's grades and headings, an impassable
    entry counting 1e6 J/m), so that a route keeps that far from a costlier patch (the rover's
    half-width and its crabbing)."""
    soil = terrain.soil_indices(X, Y)
    if clearance <= 0.0:
        return soil
    rank = np.argsort(np.minimum(table.cost, 1e6).mean(axis=(1, 2)))  # cheapest first
    angles = np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)
    probes = [(0.0, 0.0)] + [(r * math.cos(a), r * math.sin(a))
                             for r in (0.5 * clearance, clearance) for a in angles]
    position = np.argsort(rank)  # of each soil in the ranking
    worst = np.full(soil.shape, -1)
    for dx, dy in probes:
        worst = np.maximum(worst, position[terrain.soil_indices(X + dx, Y + dy)])
    return rank[worst]


def energy_route(terrain, start: Sequence[float], goal: Sequence[float], table: TravelCost, *,
                 cell: float = 0.25, margin: float = 0.5, clearance: float = 0.0,
                 heading: float | None = None, turn_cost: float = 0.0) -> Route:
    """The least-energy route from ``start`` to ``goal`` (world (x, y) [m]) over ``terrain``.

    Dijkstra's search on a heading lattice: nodes every ``cell`` m (at least ``margin`` m
    inside the terrain's edge) times the 16 directions of :data:`_MOVES` (the 8 neighbours and
    the 8 knight's moves, in angular order); a move goes on in its direction or turns to an
    adjacent one (at most 26.6°), so that the route bends no tighter than a rover on a slope
    can follow. A move costs the cost model's energy (the module docstring) at the mean of its
    end nodes' grade and uphill direction, over its slope length, plus ``turn_cost`` [J/rad]
    times its turn. ``heading`` [rad, world] is the start direction (None: any). A node within
    ``clearance`` m of a costlier soil is priced as that soil (:func:`_clearance_soils`), so the
    route keeps its distance from costlier patches. The start and goal snap to their nearest
    nodes; the route's first and last points are ``start`` and ``goal``.
    """
    check_real(cell, "cell", 0.01, 10.0, "m")
    check_real(clearance, "clearance", 0.0, 10.0, "m")
    check_real(turn_cost, "turn_cost", 0.0, 1e9, "J/rad")
    check_real(heading, "heading", allow_none=True)
    xmin, xmax, ymin, ymax = terrain.extent
    xs = np.arange(xmin + margin, xmax - margin + 1e-9, cell)
    ys = np.arange(ymin + margin, ymax - margin + 1e-9, cell)
    X, Y = np.meshgrid(xs, ys)
    h, grade, uphill = _slope_terms(terrain, X, Y)
    soil = _clearance_soils(terrain, X, Y, table, clearance)
    ny, nx = h.shape

    def node(p: Sequence[float], name: str) -> tuple[int, int]:
        x, y = float(p[0]), float(p[1])
        if not terrain.contains(x, y, margin - 1e-9):
            raise ValueError(f"{name} = ({x:g}, {y:g}) is invalid: must lie at least "
                             f"{margin:g} m inside the terrain {terrain.extent}")
        return (min(max(int(round((y - ys[0]) / cell)), 0), ny - 1),
                min(max(int(round((x - xs[0]) / cell)), 0), nx - 1))

    s_node, g_node = node(start, "start"), node(goal, "goal")
    angles = np.arctan2(_MOVES[:, 1], _MOVES[:, 0])
    order = np.argsort(angles)
    moves, angles = _MOVES[order], angles[order]
    n_dir = len(moves)
    turn = np.abs(np.angle(np.exp(1j * (np.roll(angles, -1) - angles))))  # to the next one
    # every move's energy from every node, (n_dir, ny, nx), inf off the grid
    edge = np.full((n_dir, ny, nx), np.inf)
    for m, (dx, dy) in enumerate(moves):
        ya, yb = slice(max(0, -dy), ny - max(0, dy)), slice(max(0, dy), ny - max(0, -dy) or None)
        xa, xb = slice(max(0, -dx), nx - max(0, dx)), slice(max(0, dx), nx - max(0, -dx) or None)
        edge[m][ya, xa] = _move_cost(table, (soil[ya, xa], soil[yb, xb]),
                                     (grade[ya, xa], grade[yb, xb]),
                                     (uphill[ya, xa], uphill[yb, xb]), float(angles[m]),
                                     cell * math.hypot(dx, dy), h[yb, xb] - h[ya, xa])
    edge_l = edge.tolist()  # python floats: the search's inner loop indexes them
    # states (direction arrived in, iy, ix); the start's "arrival" directions
    if heading is None:
        first = list(range(n_dir))
    else:
        d0 = int(np.argmin(np.abs(np.angle(np.exp(1j * (angles - heading))))))
        first = [d0]
    dist: dict[tuple[int, int, int], float] = {}
    prev: dict[tuple[int, int, int], tuple[int, int, int] | None] = {}
    heap: list[tuple[float, int, int, int]] = []
    for d in first:
        dist[(d, *s_node)] = 0.0
        prev[(d, *s_node)] = None
        heap.append((0.0, d, *s_node))
    heapq.heapify(heap)
    mv = moves.tolist()
    turn_l = turn.tolist()
    end = None
    while heap:
        c, d, iy, ix = heapq.heappop(heap)
        if c > dist[(d, iy, ix)]:
            continue
        if (iy, ix) == g_node:
            end = (d, iy, ix)
            break
        for step in (-1, 0, 1):
            e = (d + step) % n_dir
            w = edge_l[e][iy][ix]
            if w == math.inf:
                continue
            if step:
                w += turn_cost * turn_l[d if step > 0 else e]
            jy, jx = iy + mv[e][1], ix + mv[e][0]
            key = (e, jy, jx)
            nc = c + w
            if nc < dist.get(key, math.inf):
                dist[key] = nc
                prev[key] = (d, iy, ix)
                heapq.heappush(heap, (nc, e, jy, jx))
    if end is None:
        return Route(np.array([start, goal], dtype=float), math.inf, math.nan)
    path: list[tuple[int, int, int]] = [end]
    while prev[path[-1]] is not None:
        path.append(prev[path[-1]])  # type: ignore[arg-type]
    pts = np.array([(xs[ix], ys[iy]) for _, iy, ix in reversed(path)])
    pts[0], pts[-1] = start, goal
    return Route(pts, float(dist[end]), float(np.hypot(*np.diff(pts, axis=0).T).sum()))


def route_cost(terrain, points: np.ndarray, table: TravelCost, step: float = 0.1) -> float:
    """The cost model's energy [J] of driving the polyline ``points`` ((k, 2) world x, y [m]),
    resampled every ``step`` m: for comparing a route with the straight line on one model."""
    pts = np.asarray(points, dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(math.ceil(s[-1] / step)) + 1)
    t = np.linspace(0.0, s[-1], n)
    x, y = np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])
    h, grade, uphill = _slope_terms(terrain, x, y)
    k = terrain.soil_indices(x, y)
    direction = np.arctan2(np.diff(y), np.diff(x))
    return float(np.sum(_move_cost(table, (k[:-1], k[1:]), (grade[:-1], grade[1:]),
                                   (uphill[:-1], uphill[1:]), direction, np.diff(t),
                                   np.diff(h))))
