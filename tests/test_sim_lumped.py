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


@pytest.mark.parametrize("rover, drop, steps", [("husky", 0.0, 120), ("ugv8", 0.0, 120),
                                                ("husky", 0.2, 0)])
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
    np.testing.assert_allclose(sa, sb, rtol=0, atol=1e-9)
    a.close()
    b.close()
