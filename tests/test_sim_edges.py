"""Clear behaviour at the edges (issue 3): bad commands, lift-off, the terrain edge, flipping,
divergence. Never a crash or a silent NaN.

Measured (husky, dt = 1/400): lifted 1 m, all soil forces and torques are exactly 0 and no wheel
is in contact (clearance 1.16 m); it falls back and is in contact again within 0.5 s. Driving
at 3 rad/s from x = 2.5 m on an 8 m grid, off_terrain() turns True at x = 3.50 m (0.5 m from the
edge) and the rover drives on over the border-clamped surface to x = 5.2 m with finite state.
Upside down (roll 180°) it rests on its top, reports is_upside_down() and stays finite for 2 s.
A NaN base velocity (Bullet accepts it) or an infinite position raise SimulationError at the
next step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wtim_gym.sim.simulation import Simulation, SimulationError
from wtim_gym.sim.terrain import Terrain

DT = 1.0 / 400.0


@pytest.fixture
def sim():
    s = Simulation("husky", Terrain.flat("paper_table6_clay", (8.0, 4.0), 0.05), dt=DT)
    s.step(100)
    yield s
    s.close()


def _finite_state(s: Simulation) -> bool:
    pos, orn = s.base_pose()
    lin, ang = s.base_velocity()
    r = s.wheels_readout()
    return bool(np.all(np.isfinite(np.r_[pos, orn, lin, ang, r.force.ravel(), r.torque.ravel(),
                                         s.wheel_speeds()])))


@pytest.mark.parametrize("command,words", [
    ([math.nan] * 4, "finite"),
    ([1.0, 2.0, 3.0, math.inf], "finite"),
    ([1.0, -math.inf, 0.0, 0.0], "finite"),
    ([1.0, 2.0, 3.0], "shape"),
    ([[1.0, 2.0], [3.0, 4.0]], "shape"),
    (1.0, "shape"),
])
def test_bad_wheel_commands_raise_and_leave_the_simulation_usable(sim, command, words):
    sim.set_wheel_commands([1.0] * 4)
    with pytest.raises(ValueError, match="command") as info:
        sim.set_wheel_commands(command)
    assert words in str(info.value)
    # the previous command is kept and the simulation steps on normally
    assert np.array_equal(sim._cmd, [1.0] * 4)
    sim.step(200)
    assert _finite_state(sim)
    assert np.all(sim.wheel_speeds() > 0.5)


def test_bad_steering_raises(sim):
    with pytest.raises(ValueError, match="shape"):
        sim.set_steering([0.1])          # husky has no steerable wheels
    sim.step(10)
    assert _finite_state(sim)


def test_nan_steering_raises_on_a_steerable_rover():
    s = Simulation("mer", Terrain.flat("paper_table6_clay", 8.0, 0.05), dt=DT)
    try:
        n = len(s.rover.steer_joints)
        assert n == 4
        with pytest.raises(ValueError, match="finite"):
            s.set_steering([0.0, math.nan, 0.0, 0.0])
        s.step(10)
        assert _finite_state(s)
    finally:
        s.close()


def test_lift_off_gives_zero_soil_force_and_no_contact(sim):
    assert np.all(sim.wheels_readout().contact)
    pos, orn = sim.base_pose()
    sim.p.resetBasePositionAndOrientation(sim.rover.body, pos + [0.0, 0.0, 1.0], orn,
                                          physicsClientId=sim.cid)
    sim.step(1)
    r = sim.wheels_readout()
    assert not np.any(r.contact)
    assert np.all(r.force == 0.0) and np.all(r.torque == 0.0)
    assert np.all(r.sinkage <= 0.0)
    assert np.all(r.clearance > 0.9)
    # it falls back and lands
    sim.step(int(0.8 / DT))
    assert np.all(sim.wheels_readout().contact)
    assert _finite_state(sim)


def test_driving_off_the_terrain_edge_is_reported():
    s = Simulation("husky", Terrain.flat("paper_table6_clay", (8.0, 4.0), 0.05), dt=DT,
                   start=(2.5, 0.0, 0.0))
    try:
        s.step(100)
        assert not s.off_terrain()
        s.set_wheel_commands(np.full(4, 3.0))
        x_edge = s.terrain.extent[1]
        x_off = None
        for _ in range(int(6.0 / DT)):
            s.step(1)
            if x_off is None and s.off_terrain():
                x_off = s.base_position()[0]
        # reported once the base is within the default 0.5 m margin of the edge
        assert x_off is not None
        assert x_off == pytest.approx(x_edge - 0.5, abs=0.01)
        # beyond the edge it goes on over the border-clamped surface: no crash, no NaN
        assert s.base_position()[0] > x_edge
        assert s.off_terrain()
        assert _finite_state(s)
    finally:
        s.close()


def test_upside_down_is_reported_and_stepping_stays_finite(sim):
    assert not sim.is_upside_down()
    q = sim.p.getQuaternionFromEuler([math.pi, 0.0, 0.0])
    sim.p.resetBasePositionAndOrientation(sim.rover.body, [0.0, 0.0, 0.4], q,
                                          physicsClientId=sim.cid)
    assert sim.is_upside_down()
    sim.set_wheel_commands(np.full(4, 3.0))
    sim.step(int(2.0 / DT))
    assert sim.is_upside_down()
    assert _finite_state(sim)
    # on its back: the wheels are in the air, the chassis rests on the soil
    r = sim.wheels_readout()
    assert not np.any(r.contact)
    assert 0.0 < sim.base_position()[2] < 0.4
    assert np.linalg.norm(sim.base_velocity()[0]) < 0.05


def test_nan_velocity_raises_simulation_error(sim):
    sim.p.resetBaseVelocity(sim.rover.body, [math.nan, 0.0, 0.0], [0.0, 0.0, 0.0],
                            physicsClientId=sim.cid)
    assert math.isnan(sim.base_velocity()[0][0])     # Bullet accepts it
    with pytest.raises(SimulationError, match="diverged"):
        sim.step(5)


def test_infinite_position_raises_simulation_error(sim):
    _, orn = sim.base_pose()
    sim.p.resetBasePositionAndOrientation(sim.rover.body, [math.inf, 0.0, 0.3], orn,
                                          physicsClientId=sim.cid)
    with pytest.raises(SimulationError):
        sim.step(5)


def test_invalid_constructor_arguments_are_named():
    t = Terrain.flat("paper_table6_clay", 4.0, 0.1)
    with pytest.raises(ValueError, match="dt"):
        Simulation("husky", t, dt=math.nan)
    with pytest.raises(ValueError, match="control"):
        Simulation("husky", t, control="voltage")
    with pytest.raises(ValueError, match="start"):
        Simulation("husky", t, start=(math.nan, 0.0, 0.0))
    with pytest.raises(ValueError, match="inside the terrain"):
        Simulation("husky", t, start=(1.9, 0.0, 0.0))


def test_a_step_beyond_the_soil_couplings_validated_range_warns():
    """Above SOIL_DT_LIMIT (5 ms) the explicit lateral coupling rings on soft soil (measured in
    docs/environments.md): the user is told; at the limit nothing is said."""
    import warnings

    from wtim_gym.sim.simulation import SOIL_DT_LIMIT

    t = Terrain.flat("paper_table6_clay", 4.0, 0.1)
    with pytest.warns(RuntimeWarning, match="validated for the soil coupling"):
        Simulation("husky", t, dt=2.0 * SOIL_DT_LIMIT).close()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        Simulation("husky", t, dt=SOIL_DT_LIMIT).close()


def test_nan_velocity_raises_simulation_error_on_an_articulated_rover():
    """The per-wheel physics step (MER's rocker-bogie, not lumped) turns the soil model's
    ValueErrors, wheels and belly alike, into SimulationError as the lumped step does."""
    s = Simulation("mer", Terrain.flat("paper_table6_clay", (8.0, 4.0), 0.05), dt=0.0025)
    try:
        assert not s._lumped
        s.step(20)
        s.p.resetBaseVelocity(s.rover.body, [math.nan, 0.0, 0.0], [0.0, 0.0, 0.0],
                              physicsClientId=s.cid)
        with pytest.raises(SimulationError, match="soil model rejected.*diverged"):
            s.step(5)
    finally:
        s.close()


@pytest.mark.parametrize("rover", ["husky", "mer"])
def test_a_rover_started_on_a_slope_stands_on_it(rover):
    """On sloped ground the rover starts tilted onto the slope with every wheel on the surface;
    braked, it stays put. Started level on a 12 deg slope at Mars gravity (before a1ee8fd),
    MER's front wheels began 12 cm deep, the kick pitched it back 81 deg within 1 s and the
    Husky 89 deg."""
    slope = math.radians(12.0)
    terrain = Terrain.slope("wong_lete_sand", slope, 0.0, (16.0, 8.0), 0.05)
    s = Simulation(rover, terrain, dt=0.005, start=(-6.5, 0.0, 0.0), gravity=3.721)
    try:
        assert s.roll_pitch_yaw()[1] == pytest.approx(-slope, abs=1e-6)  # nose up the slope
        assert np.all(np.abs(s.wheels_readout().clearance) < 1e-6)
        x0 = np.array(s.base_position())
        s.step(200)  # 1 s, wheels braked
        assert s.roll_pitch_yaw()[1] == pytest.approx(-slope, abs=0.01)
        assert np.linalg.norm(np.array(s.base_position()) - x0) < 0.03
    finally:
        s.close()


def test_on_rough_ground_the_rover_starts_on_the_plane_of_its_footprint():
    """Not on the tilt of the one triangle under its centre (11 deg here): on the least-squares
    plane through the ground under its centre and the corners of its wheelbase x track (3 deg),
    every wheel within 2 cm of the surface."""
    terrain = Terrain.rough("wong_lete_sand", rms=0.03, correlation=0.3, seed=1, size=(12.0, 6.0),
                            spacing=0.05)
    _, facet = terrain.height(0.0, 0.0)
    s = Simulation("husky", terrain, dt=DT, start=(0.0, 0.0, 0.3))
    try:
        s.step(1)
        rpy = s.roll_pitch_yaw()
        tilt = math.acos(math.cos(rpy[0]) * math.cos(rpy[1]))
        assert math.degrees(math.acos(facet[0][2])) > 10.0 and math.degrees(tilt) < 4.0
        assert np.all(np.abs(s.wheels_readout().sinkage) < 0.02)
    finally:
        s.close()


def test_a_borrowed_client_is_emptied_reused_and_left_connected():
    """Simulation(client=...) builds in an open connection (what an environment does for all
    its episodes): the world is emptied first, each build steps like one in a fresh client,
    close() leaves the client connected and the closed Simulation unusable."""
    from wtim_gym.sim.bullet_client import connect, disconnect

    terrain = Terrain.flat("wong_lete_sand", (6.0, 4.0), 0.05)
    fresh = Simulation("husky", terrain, dt=DT)
    fresh.set_wheel_commands([2.0] * 4)
    fresh.step(200)
    want = fresh.base_pose()[0]
    fresh.close()
    client = connect()
    try:
        for _ in range(2):  # the second build must not see the first one's rover
            terrain = Terrain.flat("wong_lete_sand", (6.0, 4.0), 0.05)
            s = Simulation("husky", terrain, dt=DT, client=client)
            assert s.p.getNumBodies(physicsClientId=s.cid) == 1  # the rover, no heightfield
            s.set_wheel_commands([2.0] * 4)
            s.step(200)
            assert np.array_equal(s.base_pose()[0], want)  # bit-identical to the fresh client
            s.close()
            assert client[0].isConnected(physicsClientId=client[1])
            with pytest.raises(RuntimeError, match="closed"):
                s.step(1)
            with pytest.raises(client[0].error):  # reads no other world either
                s.base_pose()
    finally:
        disconnect(*client)
    with pytest.raises(ValueError, match="client"):
        Simulation("husky", terrain, dt=DT, client=client)  # disconnected now
    with pytest.raises(ValueError, match="client"):
        Simulation("husky", terrain, dt=DT, client=42)


def test_a_gui_build_shows_the_soil_at_once_and_steps_as_a_direct_one():
    """With the GUI (here a DIRECT client told it is one: no screen on CI) the heightfield is
    built with the world, not at the first frame; the rover does not collide with it, so the
    motion is bit-identical to a build without it."""
    from wtim_gym.sim.bullet_client import connect, disconnect

    def drive(gui: bool, client) -> tuple[int, np.ndarray]:
        s = Simulation("husky", Terrain.flat("wong_lete_sand", (6.0, 4.0), 0.05), dt=DT,
                       gui=gui, client=client)
        bodies = s.p.getNumBodies(physicsClientId=s.cid)
        s.set_wheel_commands([2.0] * 4)
        s.step(200)
        pose = s.base_pose()[0]
        s.close()
        return bodies, pose

    client = connect()
    try:
        plain, shown = drive(False, client), drive(True, client)
    finally:
        disconnect(*client)
    assert (plain[0], shown[0]) == (1, 2)  # the rover; the rover and the heightfield
    assert np.array_equal(plain[1], shown[1])


@pytest.mark.parametrize("size, spacing", [(math.inf, 0.05), ((6.0, math.inf), 0.05),
                                           (math.nan, 0.05), (6.0, math.inf), (6.0, 0.0),
                                           (-1.0, 0.05)])
def test_terrain_grid_of_bad_size_or_spacing_is_a_value_error(size, spacing):
    with pytest.raises(ValueError, match="size .* and spacing .* must be finite and > 0 m"):
        Terrain.flat("wong_lete_sand", size, spacing)
