"""Driving physics (issue 3, "Coupling and stability"): straight driving on firm soil, a 20° slope
of loose sand, skid-steer turning.

Every run: the rover settles for 0.5 s on a 12 m x 4 m (12 m x 12 m for turning) grid at 5 cm,
then gets constant wheel-speed commands; quantities are averaged over the last 1 s of a 3 s drive.

Measured (speed commands 3 rad/s husky, 4 rad/s ugv8):
* firm, level soil: husky vx 0.442 m/s, kinematic slip 1 − vx/(ω r) 0.107 (clay) / 0.106 (LETE
  sand), ugv8 0.924 / 0.934 m/s, slip 0.076 / 0.066. steady_state's free-rolling slip (drawbar
  pull = 0 at the static wheel load: what level driving at constant speed must settle at) is
  0.105 / 0.105 (husky) and 0.079 / 0.072 (ugv8): agreement within 0.006.
* 20° slope of wong_lete_sand, uphill: husky slip 0.98 (steady_state's largest drawbar pull
  0.31 W < W sin 20° = 0.34 W, so it cannot climb), ugv8 0.91 (0.375 W > 0.34 W: it creeps up).
* left wheels at half speed: yaw rate +0.173 rad/s (husky) and +0.087 rad/s (ugv8), i.e. 40 % and
  21 % of the no-skid kinematic r (ωR − ωL) / track (skid-steer loses yaw to lateral scrubbing,
  more so for the long 8-wheeler); right side slower: −0.168 / −0.079 rad/s.

The ugv8 on level paper_table2_dry_sand (a loose sand) case failed until the ruts were stamped
from net travel and the coupled spin-travel step was bounded (cbb2db5): it drove at slip 0.084
where steady_state's free-rolling slip is −0.003, its rear wheels 53.6 mm deep in self-dug holes.
MER (0.6 rad/s = 7.8 cm/s) was xfail until the coupled step of its whole suspension
(Coupler.set_mobility): vx 0.0727 m/s on clay at 1/400 and 1/200, slip 0.068.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from wtim_gym.sim.rover_config import load_rover_config
from wtim_gym.sim.simulation import Simulation
from wtim_gym.sim.terrain import Terrain
from wtim_gym.terramechanics import steady_state

SPEED_CMD = {"husky": 3.0, "ugv8": 4.0, "mer": 0.6}


def _drive(rover, terrain, command, dt, start=(-4.0, 0.0, 0.0), duration=2.0, average=1.0):
    sim = Simulation(rover, terrain, dt=dt, start=start)
    sim.step(int(round(0.5 / dt)))
    sim.set_wheel_commands(command)
    sim.step(int(round(duration / dt)))
    n = int(round(average / dt))
    lin = np.empty((n, 3))
    ang = np.empty((n, 3))
    w = np.empty((n, len(command)))
    for k in range(n):
        sim.step(1)
        lin[k], ang[k] = sim.body_velocity()
        w[k] = sim.wheel_speeds()
    return sim, lin.mean(axis=0), ang.mean(axis=0), w.mean(axis=0)


def _free_rolling_slip(sim: Simulation) -> float:
    """steady_state slip at which the drawbar pull vanishes under the static wheel load."""
    soil, wheel = sim.terrain.soils[0], sim.wheels[0]
    load = sim.cfg.mass * sim.gravity / len(sim.wheels)
    return brentq(lambda s: steady_state(soil, wheel, load, s, options=sim.options).drawbar_pull,
                  -0.3, 0.6, xtol=1e-5)


FIRM = [
    pytest.param("husky", "paper_table6_clay", 1 / 400, id="husky-clay-400"),
    pytest.param("husky", "paper_table6_clay", 1 / 200, id="husky-clay-200"),
    pytest.param("husky", "wong_lete_sand", 1 / 400, id="husky-lete-400"),
    pytest.param("ugv8", "paper_table6_clay", 1 / 400, id="ugv8-clay-400"),
    pytest.param("ugv8", "wong_lete_sand", 1 / 400, id="ugv8-lete-400"),
    pytest.param("ugv8", "paper_table2_dry_sand", 1 / 400, id="ugv8-table2sand-400"),
    pytest.param("mer", "paper_table6_clay", 1 / 400, id="mer-clay-400"),
    pytest.param("mer", "paper_table6_clay", 1 / 200, id="mer-clay-200"),
    pytest.param("mer", "wong_lete_sand", 1 / 400, id="mer-lete-400"),
]


@pytest.mark.parametrize("rover,soil,dt", FIRM)
def test_drives_straight_at_commanded_speed(rover, soil, dt):
    terrain = Terrain.flat(soil, (12.0, 4.0), 0.05)
    cmd_speed = SPEED_CMD[rover]
    n_driven = len(load_rover_config(rover).driven_wheels)
    sim, lin, ang, w = _drive(rover, terrain, np.full(n_driven, cmd_speed), dt)
    try:
        r = sim.wheels[0].radius
        # the speed loops hold the commanded wheel speed
        assert np.all(np.abs(w / cmd_speed - 1.0) < 0.10), f"wheel speeds {w}"
        slip = 1.0 - lin[0] / (w.mean() * r)
        assert 0.0 < slip < 0.15, f"slip {slip:.3f} (vx {lin[0]:.3f} m/s)"
        # constant speed on level ground: zero net traction, i.e. steady_state's free-rolling slip
        s0 = _free_rolling_slip(sim)
        assert slip == pytest.approx(s0, abs=0.03), (slip, s0)
        # straight: no yaw, no sideways drift
        assert abs(ang[2]) < 0.01
        assert abs(lin[1]) < 0.01
        assert abs(sim.base_position()[1]) < 0.02
    finally:
        sim.close()


SLOPE = [
    pytest.param("husky", 1 / 400, id="husky"),
    pytest.param("ugv8", 1 / 400, id="ugv8"),
]


@pytest.mark.parametrize("rover,dt", SLOPE)
def test_slip_rises_sharply_on_a_20_degree_loose_sand_slope(rover, dt):
    soil = "wong_lete_sand"
    cmd = np.full(len(load_rover_config(rover).driven_wheels), SPEED_CMD[rover])
    slips = {}
    for angle in (0.0, math.radians(20.0)):
        terrain = (Terrain.slope(soil, angle, size=(12.0, 4.0), spacing=0.05) if angle
                   else Terrain.flat(soil, (12.0, 4.0), 0.05))
        sim, lin, _, w = _drive(rover, terrain, cmd, dt)
        slips[angle] = 1.0 - lin[0] / (w.mean() * sim.wheels[0].radius)
        sim.close()
    level, slope = slips[0.0], slips[math.radians(20.0)]
    assert level < 0.15
    assert slope > 0.6, f"slip on the slope {slope:.3f}"
    assert slope > 4.0 * level


TURN = [pytest.param("husky", 1 / 400, 0.25, id="husky"),
        pytest.param("ugv8", 1 / 400, 0.12, id="ugv8")]


@pytest.mark.parametrize("rover,dt,min_efficiency", TURN)
def test_skid_steer_turns_toward_the_slower_side(rover, dt, min_efficiency):
    cfg_sim = Simulation(rover, Terrain.flat("paper_table6_clay", 4.0, 0.5), dt=dt)
    left = np.array(["left" in ws.side for ws in cfg_sim.cfg.wheels])[cfg_sim._driven_pos]
    track = float(cfg_sim.cfg.geometry["track"])
    r = cfg_sim.wheels[0].radius
    cfg_sim.close()
    fast = SPEED_CMD[rover]
    yaw = {}
    for slow_side in ("left", "right"):
        slow = left if slow_side == "left" else ~left
        cmd = np.where(slow, 0.5 * fast, fast)
        terrain = Terrain.flat("paper_table6_clay", (12.0, 12.0), 0.05)
        sim, lin, ang, w = _drive(rover, terrain, cmd, dt, start=(0.0, 0.0, 0.0),
                                  duration=1.5)
        kinematic = r * (w[~slow].mean() - w[slow].mean()) / track
        yaw[slow_side] = ang[2]
        assert lin[0] > 0.0
        # rough magnitude: a fraction of the no-skid kinematic yaw rate, never more
        assert min_efficiency * kinematic < abs(ang[2]) < 1.0 * kinematic, (ang[2], kinematic)
        sim.close()
    assert yaw["left"] > 0.0 > yaw["right"]       # counter-clockwise when the left side is slower
    # mirror symmetry (measured: husky 3 %, ugv8 9 %: the ruts the turning rover runs in are
    # stamped on the grid, which is not mirror-symmetric about the rover's path)
    assert yaw["left"] == pytest.approx(-yaw["right"], rel=0.15)


@pytest.mark.symmetric_start("it starts from 0.5 s at rest, where a rigid rover off the x axis "
                              "rings sideways: test_sim_settling."
                              "test_a_rigid_rover_at_rest_off_the_x_axis_does_not_ring")
@pytest.mark.parametrize("rover", ["husky", "ugv8"])
def test_full_throttle_spin_up_rides_the_current_limit_at_any_step(rover):
    """A full speed command from rest saturates the motors at the current limit; the implicit
    spin step must integrate that limited torque (and its slope), not the speed loop's unlimited
    one. It took the PI law's: the Husky's wheels reached 3.9-4.4 rad/s after 50 ms at dt = 5 ms
    but 2.0 rad/s at 0.625 ms (SinkageEscape's full throttle dug in at 5 ms and escaped in 75 %
    of the episodes at 0.625 ms)."""
    speeds = {}
    for dt in (0.005, 0.00125):
        sim = Simulation(rover, Terrain.flat("lunar_nominal", 6.0, 0.05), dt=dt)
        try:
            sim.step(int(round(0.5 / dt)))
            sim.set_wheel_commands(np.full(len(sim._driven), sim.cfg.nominal_wheel_speed))
            sim.step(1)
            m = sim.motor_readout()
            bank = sim.motors
            assert np.all(m["saturated"])
            assert np.allclose(np.abs(m["current"]), bank.I_max, rtol=1e-6)
            sim.step(int(round(0.05 / dt)) - 1)
            w = np.asarray(sim.wheel_speeds())
            # no faster than the current-limited torque alone could spin the wheel and rotor
            limit = np.asarray(bank.k_t * bank.I_max * bank.N * bank.eta)
            assert np.all(w <= limit * 0.05 / sim.wheel_axle_inertia * 1.01)
            speeds[dt] = w
        finally:
            sim.close()
    assert np.allclose(speeds[0.005], speeds[0.00125], rtol=0.05), speeds
