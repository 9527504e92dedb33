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
                       n_grades=11, n_headings=7)


def test_level_cost_is_the_steady_state_work(table):
    """On level ground (any heading) the cost is 4 wheels' T / (r (1 - s)) / 0.8 at the least
    slip of the grid that pulls >= 0, without crab."""
    s = table.slip[0, 0, 0]
    r = steady_state(FIRM, WHEEL, HUSKY.mass * 9.80665 / 4, float(s))
    assert r.drawbar_pull >= 0.0
    want = 4 * r.driving_torque / (WHEEL.radius * (1 - s)) / 0.8
    np.testing.assert_allclose(table.cost[0, 0], want, rtol=1e-12)
    np.testing.assert_array_equal(table.crab[:, 0], 0.0)


def test_fall_line_cost_rises_with_grade_and_the_loose_soil_costs_more(table):
    up = table.cost[:, :, 0]  # straight up the fall line
    for k in range(2):
        finite = np.isfinite(up[k])
        assert np.all(np.diff(up[k, finite]) > 0)
        assert not finite[-1]  # 20 deg: impassable for the Husky on both
    both = np.isfinite(up[1])
    assert np.all(up[1, both] > 2.0 * up[0, both])


def test_side_slope_needs_a_crab_that_grows_with_the_grade(table):
    """Along the contour the rover crabs uphill to hold its track, more on a steeper hillside,
    and from 6 deg pays more than on the level; straight down the fall line it needs no crab,
    and the braking wheels do little work."""
    j = int(np.argmin(np.abs(table.headings - math.pi / 2)))
    for k in range(2):
        crab = table.crab[k, :, j]
        fin = np.isfinite(crab)
        assert crab[0] == 0.0 and np.all(np.diff(crab[fin]) > 0)
        steep = fin & (table.grades >= math.radians(6.0))  # (within 2 % of it below)
        assert np.all(table.cost[k, steep, j] > table.cost[k, 0, j])
        np.testing.assert_array_equal(table.crab[k, :, -1], 0.0)
    i = int(np.argmin(np.abs(table.grades - math.radians(12.0))))
    assert table.cost[0, i, -1] < 0.2 * table.cost[0, 0, -1]


def test_interpolation(table):
    i = 2
    mid = 0.5 * (table.grades[i] + table.grades[i + 1])
    assert table.at(0, mid, 0.0) == pytest.approx(0.5 * (table.cost[0, i, 0]
                                                        + table.cost[0, i + 1, 0]))
    assert table.at(0, table.grades[i], -table.headings[2]) == pytest.approx(
        table.cost[0, i, 2])  # the heading's sign does not matter
    assert table.at(0, math.radians(25.0), 0.0) == math.inf  # beyond the table


def test_copper_losses_and_the_slip_limit():
    base = travel_cost([FIRM], WHEEL, HUSKY.mass, max_grade=math.radians(16.0), n_grades=5,
                       n_headings=3)
    wl = 0.32 / (0.11 * 28.0 * 0.8) ** 2  # the Husky's motor: R / (k_t N eta)^2
    hot = travel_cost([FIRM], WHEEL, HUSKY.mass, max_grade=math.radians(16.0), n_grades=5,
                      n_headings=3, winding_loss=wl, speed=0.3)
    fin = np.isfinite(base.cost)
    assert np.all(hot.cost[fin] >= base.cost[fin])
    assert hot.cost[0, -1, 0] > base.cost[0, -1, 0]  # uphill: the motors carry torque
    # on the level at the same slip: + 4 wl T^2 / v exactly
    s = hot.slip[0, 0, 0]
    r = steady_state(FIRM, WHEEL, HUSKY.mass * 9.80665 / 4, float(s))
    want = 4 * (r.driving_torque / (WHEEL.radius * (1 - s)) / 0.8
                + wl * r.driving_torque ** 2 / 0.3)
    assert hot.cost[0, 0, 0] == pytest.approx(want, rel=1e-12)
    limited = travel_cost([FIRM], WHEEL, HUSKY.mass, max_grade=math.radians(16.0),
                          n_grades=5, n_headings=3, max_slip=0.1)
    assert np.nanmax(limited.slip) <= 0.1 + 1e-12
    assert np.isfinite(limited.cost).sum() < fin.sum()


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


def test_no_switchbacks_pay_with_side_slope_forces(table):
    """On a 16 deg plane of LETE sand, the least-energy route to a goal straight up the hill is
    the fall line: with the side-slope forces, a heading off the fall line climbs at less
    grade but crabs, and costs more per metre climbed (16 deg: 4.1 kJ per metre of height up
    the fall line, 4.9 kJ at 60 deg from it). On 18 deg no uphill heading is passable."""
    terrain = Terrain.slope(FIRM, math.radians(16.0), size=(8.0, 10.0), spacing=0.1)
    start, goal = (-2.0, 0.0), (2.0, 0.0)
    straight = route_cost(terrain, np.array([start, goal]), table)
    route = energy_route(terrain, start, goal, table)
    assert math.isfinite(straight)
    assert route.energy == pytest.approx(straight, rel=0.05)
    assert route.length == pytest.approx(4.0, rel=0.05)
    steep = Terrain.slope(FIRM, math.radians(18.0), size=(8.0, 10.0), spacing=0.1)
    assert energy_route(steep, start, goal, table).energy == math.inf


def test_start_heading_and_turns_are_kept(table):
    """A start heading away from the goal: the route's first move keeps within one lattice
    turn (26.6 deg) of it, and it turns around gradually."""
    terrain = Terrain.flat(FIRM, size=10.0, spacing=0.1)
    start, goal = (0.0, 0.0), (3.0, 0.0)
    route = energy_route(terrain, start, goal, table, heading=math.pi)
    d = np.diff(route.points, axis=0)
    first = math.atan2(d[0, 1], d[0, 0])
    assert abs(math.remainder(first - math.pi, 2 * math.pi)) <= math.radians(26.6) + 1e-9
    turns = np.abs(np.angle(np.exp(1j * np.diff(np.arctan2(d[:, 1], d[:, 0])))))
    assert turns.max() <= math.radians(26.6) + 1e-6
    free = energy_route(terrain, start, goal, table)
    assert free.length < route.length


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
    with pytest.raises(ValueError, match="max_slip"):
        travel_cost([FIRM], WHEEL, 50.0, max_slip=0.0)
    with pytest.raises(ValueError, match="turn_cost"):
        energy_route(terrain, (0.0, 0.0), (1.0, 0.0), table, turn_cost=-1.0)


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
