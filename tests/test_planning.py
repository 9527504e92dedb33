"""wtim_gym.planning: the steady-state travel cost and the least-energy route search."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wtim_gym.config import load_soil
from wtim_gym.planning import energy_route, route_cost, travel_cost
from wtim_gym.sim.rover_config import load_rover_config
from wtim_gym.sim.terrain import Terrain
from wtim_gym.terramechanics import steady_state

HUSKY = load_rover_config("husky")
WHEEL = HUSKY.wheels[0].to_wheel()
FIRM, LOOSE = load_soil("wong_lete_sand"), load_soil("wong_dry_sand")


@pytest.fixture(scope="module")
def table():
    return travel_cost([FIRM, LOOSE], WHEEL, HUSKY.mass, max_grade=math.radians(20.0),
                       n_grades=41)


def test_level_cost_is_the_steady_state_work(table):
    """At grade 0 the cost is 4 wheels' T / (r (1 - s)) / 0.8 at the slip that pulls >= 0."""
    j = int(np.argmin(np.abs(table.grades)))
    s = table.slip[0, j]
    r = steady_state(FIRM, WHEEL, HUSKY.mass * 9.80665 / 4, float(s))
    assert r.drawbar_pull >= 0.0
    want = 4 * r.driving_torque / (WHEEL.radius * (1 - s)) / 0.8
    assert table.cost[0, j] == pytest.approx(want, rel=1e-12)


def test_cost_rises_uphill_and_the_loose_soil_costs_more(table):
    up = table.grades >= 0
    for k in range(2):
        c = table.cost[k, up]
        finite = np.isfinite(c)
        assert np.all(np.diff(c[finite]) > 0)
        assert not finite[-1]  # 20 deg: impassable for the Husky on both
    both = up & np.isfinite(table.cost[1])
    assert np.all(table.cost[1, both] > 2.0 * table.cost[0, both])
    # interpolation: halfway between two grades, halfway between their costs
    j = int(np.flatnonzero(up)[2])
    mid = 0.5 * (table.grades[j] + table.grades[j + 1])
    assert table.at(0, mid) == pytest.approx(0.5 * (table.cost[0, j] + table.cost[0, j + 1]))
    assert table.at(0, math.radians(25.0)) == math.inf  # beyond the table


def test_route_goes_around_a_loose_patch(table):
    """Flat firm ground with a loose disc on the straight line: the route avoids the disc and
    costs less than the straight line, by the same cost model."""
    terrain = Terrain.soft_patch(FIRM, LOOSE, center=(0.0, 0.0), radius=1.5, size=12.0,
                                 spacing=0.1)
    start, goal = (-4.0, 0.0), (4.0, 0.0)
    route = energy_route(terrain, start, goal, table)
    straight = route_cost(terrain, np.array([start, goal]), table)
    assert np.hypot(route.points[:, 0], route.points[:, 1]).min() > 1.4
    assert route.energy < 0.7 * straight
    assert route.length > 8.0
    np.testing.assert_allclose(route.points[0], start)
    np.testing.assert_allclose(route.points[-1], goal)
    # the route's own energy, re-measured along its polyline, agrees with the search's
    assert route_cost(terrain, route.points, table, step=0.05) == pytest.approx(
        route.energy, rel=0.05)


def test_uniform_ground_route_is_straight(table):
    terrain = Terrain.flat(FIRM, size=10.0, spacing=0.1)
    start, goal = (-3.0, -1.0), (3.0, 2.0)
    route = energy_route(terrain, start, goal, table)
    assert route.length == pytest.approx(math.hypot(6.0, 3.0), rel=0.03)
    straight = route_cost(terrain, np.array([start, goal]), table)
    assert route.energy == pytest.approx(straight, rel=0.03)


def test_steep_slope_route_contours(table):
    """Straight up an 18 deg plane is impassable in the cost model; the search finds a route
    that climbs at a passable grade, longer than the straight line."""
    terrain = Terrain.slope(FIRM, math.radians(18.0), size=(8.0, 14.0), spacing=0.1)
    start, goal = (-2.0, 0.0), (2.0, 0.0)
    assert route_cost(terrain, np.array([start, goal]), table) == math.inf
    route = energy_route(terrain, start, goal, table)
    assert math.isfinite(route.energy)
    assert route.length > 1.5 * 4.0


def test_bad_input_names_the_parameter(table):
    terrain = Terrain.flat(FIRM, size=6.0, spacing=0.1)
    with pytest.raises(ValueError, match="start"):
        energy_route(terrain, (10.0, 0.0), (0.0, 0.0), table)
    with pytest.raises(ValueError, match="cell"):
        energy_route(terrain, (0.0, 0.0), (1.0, 0.0), table, cell=0.0)
    with pytest.raises(ValueError, match="mass"):
        travel_cost([FIRM], WHEEL, -1.0)
    with pytest.raises(ValueError, match="n_driven"):
        travel_cost([FIRM], WHEEL, 50.0, n_wheels=4, n_driven=5)


def test_hillside_terrain_and_vector_soil_lookup():
    grade = math.radians(15.0)
    drifts = [(1.0, 2.0, 1.0, 2.0, 0.0), (-3.0, -3.0, 0.5, 0.5, 0.3)]
    t = Terrain.hillside(FIRM, LOOSE, grade, drifts, size=(10.0, 12.0), spacing=0.1)
    x, y = t.cell_xy()
    np.testing.assert_allclose(t.heights0[0], math.tan(grade) * x, atol=1e-12)
    assert t.soil_index(1.0, 2.0) == 1 and t.soil_index(1.0, 3.9) == 1
    assert t.soil_index(2.1, 2.0) == 0 and t.soil_index(-3.0, -3.0) == 1
    rng = np.random.default_rng(0)
    px, py = rng.uniform(-6, 6, 200), rng.uniform(-7, 7, 200)
    want = [t.soil_index(a, b) for a, b in zip(px, py, strict=True)]
    np.testing.assert_array_equal(t.soil_indices(px, py), want)
    with pytest.raises(ValueError, match=r"drifts\[0\]"):
        Terrain.hillside(FIRM, LOOSE, grade, [(0.0, 0.0, -1.0, 1.0, 0.0)])
    with pytest.raises(ValueError, match="grade"):
        Terrain.hillside(FIRM, LOOSE, math.radians(70.0))
