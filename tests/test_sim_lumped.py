"""The lumped force application of a rigid chassis (Coupler.drive with com) moves the rover as
the per-wheel application does: same state in, same state out to round-off."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from wtim_gym.sim.simulation import Simulation
from wtim_gym.sim.terrain import Terrain


def _state(sim: Simulation) -> np.ndarray:
    p, cid, body = sim.p, sim.cid, sim.rover.body
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
    lin, ang = p.getBaseVelocity(body, physicsClientId=cid)
    js = [s[1] for s in p.getJointStates(body, sim._driven, physicsClientId=cid)]
    return np.r_[pos, orn, lin, ang, js]


def _pair(rover: str, steps: int, cmd: np.ndarray, drop: float = 0.0):
    """Two identical simulations driven identically for ``steps`` per-wheel steps."""
    sims = []
    for _ in range(2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t = Terrain.soft_patch("wong_lete_sand", "wong_dry_sand", center=(1.0, 0.0),
                                   radius=1.5, size=12.0, spacing=0.05)
            sim = Simulation(rover, t, dt=0.005)
        if drop:
            # push the chassis down into the soil so the belly carries load
            p, cid, body = sim.p, sim.cid, sim.rover.body
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            p.resetBasePositionAndOrientation(body, [pos[0], pos[1], pos[2] - drop], orn,
                                              physicsClientId=cid)
        sim.set_wheel_commands(cmd)
        for _ in range(steps):
            sim._physics_step()
        sims.append(sim)
    return sims


@pytest.mark.parametrize("rover", ["husky", "ugv8"])
def test_rigid_rovers_use_the_lumped_path(rover):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = Simulation(rover)
    assert sim._lumped
    sim.close()


def test_mer_keeps_per_wheel_forces():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = Simulation("mer")
    assert not sim._lumped  # suspension and steering joints: the wheels are not on the base
    sim.close()


@pytest.mark.parametrize("rover, drop, steps", [
    ("husky", 0.0, 120), ("ugv8", 0.0, 120),
    # from rest, off the x axis, the rover rings sideways and amplifies the two paths' round-off
    # (4e-16) past 1e-12 within the 5 compared steps: test_sim_settling.
    # test_a_rigid_rover_at_rest_off_the_x_axis_does_not_ring
    pytest.param("husky", 0.2, 0, marks=pytest.mark.symmetric_start("at rest: the ring"))])
def test_lumped_step_equals_per_wheel_step(rover, drop, steps):
    n = 4 if rover == "husky" else 8
    cmd = np.linspace(1.0, 5.0, n)  # a skid-steer turn: lateral, yaw and roll moments
    a, b = _pair(rover, steps, cmd, drop)
    if drop:
        p = a.p
        pos, orn = p.getBasePositionAndOrientation(a.rover.body, physicsClientId=a.cid)
        lin, ang = p.getBaseVelocity(a.rover.body, physicsClientId=a.cid)
        points, forces = a._coupler.belly(pos, orn, lin, ang)
        assert len(points) > 0 and sum(f[2] for f in forces) > 10.0  # the belly carries load
    np.testing.assert_allclose(_state(a), _state(b), rtol=0, atol=1e-12)  # identical inputs
    for _ in range(5):
        a._physics_step()
        b._physics_step_lumped()
    sa, sb = _state(a), _state(b)
    assert np.abs(sa[7:]).max() > 0.1  # the rover is moving
    np.testing.assert_allclose(sa, sb, rtol=0, atol=1e-12)  # measured: 4e-16 husky, 1e-14 ugv8
    a.close()
    b.close()


@pytest.mark.parametrize("rover", ["husky", "ugv8"])
def test_rigid_wheel_states_equal_bullets_link_states(rover):
    """compute_rigid (wheel states from the base's pose and velocity and the joint speeds)
    gives getLinkStates' forces to round-off, in a turn on a soft patch."""
    n = 4 if rover == "husky" else 8
    a, _ = _pair(rover, 120, np.linspace(1.0, 5.0, n))
    p, cid, body, c = a.p, a.cid, a.rover.body, a._coupler
    links = p.getLinkStates(body, a._wheel_links, 1, 1, cid)
    c.compute(links, False)
    r_links = np.zeros((n, 16))
    c.results(r_links)
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
    lin, ang = p.getBaseVelocity(body, physicsClientId=cid)
    c.compute_rigid(pos, orn, lin, ang, p.getJointStates(body, a._driven, physicsClientId=cid))
    r_rigid = np.zeros((n, 16))
    c.results(r_rigid)
    assert np.abs(r_links[:, 2]).max() > 10.0 and np.abs(r_links[:, 7]).max() > 1e-3  # loaded,
    scale = np.abs(r_links).max(axis=0) + 1e-12                                         # turning
    np.testing.assert_allclose(r_rigid / scale, r_links / scale, rtol=0, atol=1e-9)


def test_rigid_setup_is_validated():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = Simulation("husky")
    c = sim._coupler
    good_o, good_a, good_j = np.zeros((4, 3)), np.tile([0.0, 1.0, 0.0], (4, 1)), np.arange(4)
    with pytest.raises(ValueError, match=r"\(4, 3\)"):
        c.set_rigid(np.zeros((3, 3)), good_a, good_j)
    with pytest.raises(ValueError, match="unit axle"):
        c.set_rigid(good_o, 2.0 * good_a, good_j)
    with pytest.raises(ValueError, match="joint index"):
        c.set_rigid(good_o, good_a, np.array([0, 1, 2, 4]))
    with pytest.raises(ValueError, match="joint_states has 3 entries"):
        c.compute_rigid((0, 0, 0.5), (0, 0, 0, 1), (0, 0, 0), (0, 0, 0), [(0.0, 0.0)] * 3)
    # a failed call stores nothing: the rover steps as a fresh one does
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fresh = Simulation("husky")
    for s in (sim, fresh):
        s.set_wheel_commands(np.full(4, 2.0))
        s.step(40)
    np.testing.assert_array_equal(_state(sim), _state(fresh))
    sim.close()
    fresh.close()


def test_rigid_step_names_the_model_that_failed():
    """Coupler.rigid_step (the lumped step's one C call) raises SoilModelError ('soil: ...') or
    MotorModelError ('motor: ...'), both ValueErrors, and Simulation turns them into the
    matching SimulationError."""
    from wtim_gym._wtim_sim import MotorModelError, SoilModelError

    from wtim_gym.sim.simulation import SimulationError, _diverged

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = Simulation("husky")
    p, cid, body, c = sim.p, sim.cid, sim.rover.body, sim._coupler
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
    lin, ang = p.getBaseVelocity(body, physicsClientId=cid)
    js = p.getJointStates(body, sim._driven, physicsClientId=cid)
    with pytest.raises(SoilModelError, match="^soil: joint_states has 3 entries") as e:
        c.rigid_step(pos, orn, lin, ang, js[:3], sim._cmd, 0, sim.dt, True)
    assert isinstance(e.value, ValueError) and not isinstance(e.value, MotorModelError)
    assert "soil model" in str(_diverged(e.value))
    with pytest.raises(MotorModelError, match="^motor: commands must be a float64 array") as e:
        c.rigid_step(pos, orn, lin, ang, js, np.zeros(3), 0, sim.dt, True)
    assert isinstance(e.value, ValueError) and not isinstance(e.value, SoilModelError)
    assert "motor model" in str(_diverged(e.value))
    p.resetBaseVelocity(body, [float("nan"), 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=cid)
    with pytest.raises(SimulationError, match="soil model rejected"):
        sim.step(1)
    sim.close()


def test_switching_a_mobility_on_and_off_keeps_the_rigid_setup():
    """set_mobility(W) then set_mobility(None) on a rigid chassis frees only the mobility's
    buffers: the rover then steps exactly as a fresh one (a shared free once left
    compute_rigid reading released memory)."""
    sims = []
    for toggle in (True, False):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sim = Simulation("husky")
        if toggle:
            sim._coupler.set_mobility(sim.wheel_mobility())
            sim._coupler.set_mobility(None)
            _ = [np.zeros(64) for _ in range(50)]  # reuse freed small blocks, as a run would
        sim.set_wheel_commands(np.full(4, 2.0))
        sim.step(60)
        sims.append(sim)
    np.testing.assert_array_equal(_state(sims[0]), _state(sims[1]))
    for s in sims:
        s.close()
