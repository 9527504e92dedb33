"""The readouts (``Simulation.snapshot`` and the methods built on it): one consistent read per
step inside ``cached_readout()``, the same values as fresh Bullet reads, fresh arrays, and the
body-frame quantities a rover driving straight ahead must show."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wtim_gym.sim.readout import MOTOR_FIELDS, Snapshot, WheelReadout
from wtim_gym.sim.simulation import Simulation
from wtim_gym.sim.terrain import Terrain


@pytest.fixture(scope="module")
def sim():
    """A Husky driving straight ahead at 3 rad/s on flat sand for 1.5 s (dt 5 ms)."""
    s = Simulation("husky", Terrain.flat("wong_lete_sand", (12.0, 4.0), 0.05), dt=0.005)
    s.set_wheel_commands([3.0] * 4)
    s.step(300)
    yield s
    s.close()


def _fresh(s: Simulation) -> dict[str, object]:
    """What pybullet and the coupler say, read directly."""
    p, cid, body = s.p, s.cid, s.rover.body
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
    lin, ang = p.getBaseVelocity(body, physicsClientId=cid)
    js = p.getJointStates(body, s._driven, physicsClientId=cid)
    R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
    return {"pos": pos, "orn": orn, "lin": lin, "ang": ang, "R": R,
            "rpy": p.getEulerFromQuaternion(orn), "w": [j[1] for j in js]}


def test_block_readouts_equal_fresh_reads(sim):
    f = _fresh(sim)
    outside = (sim.base_position(), sim.wheels_readout(), sim.motor_readout())
    with sim.cached_readout():
        snap = sim.snapshot()
        assert sim.snapshot() is snap  # one read per block
        assert sim.base_position() == f["pos"] == outside[0]
        pos, orn = sim.base_pose()
        assert np.array_equal(pos, f["pos"]) and np.array_equal(orn, f["orn"])
        lin, ang = sim.base_velocity()
        assert np.array_equal(lin, f["lin"]) and np.array_equal(ang, f["ang"])
        assert np.array_equal(sim.base_rotation(), f["R"])
        assert np.array_equal(sim.roll_pitch_yaw(), f["rpy"])
        assert np.array_equal(sim.wheel_speeds(), f["w"])
        lb, ab = sim.body_velocity()
        assert np.allclose(lb, f["R"].T @ np.asarray(f["lin"]), rtol=0, atol=1e-15)
        assert np.allclose(ab, f["R"].T @ np.asarray(f["ang"]), rtol=0, atol=1e-15)
        w_in, m_in = sim.wheels_readout(), sim.motor_readout()
    for name in ("force", "torque", "slip", "sinkage", "contact", "soil_index", "clearance"):
        assert np.array_equal(getattr(w_in, name), getattr(outside[1], name)), name
    assert m_in.keys() == outside[2].keys()
    for k in m_in:
        assert np.array_equal(m_in[k], outside[2][k]), k
    # the snapshot's raw motor columns are MOTOR_FIELDS
    assert np.array_equal(snap.motor[:, MOTOR_FIELDS.index("current")], m_in["current"])
    assert np.array_equal(snap.slip, w_in.slip) and np.array_equal(snap.sinkage, w_in.sinkage)


def test_step_inside_a_block_drops_the_snapshot(sim):
    with sim.cached_readout():
        before = sim.snapshot()
        sim.step(20)
        after = sim.snapshot()
        assert after is not before
        assert after.position == _fresh(sim)["pos"] != before.position
        assert sim.time > 0


def test_outside_a_block_every_read_is_fresh(sim):
    a = sim.snapshot()
    sim.step(5)
    b = sim.snapshot()
    assert a is not b and a.position != b.position
    assert b.position == sim.base_position() == _fresh(sim)["pos"]


def test_readouts_are_fresh_arrays_and_the_snapshot_is_immutable(sim):
    with sim.cached_readout():
        w = sim.wheel_speeds()
        w[:] = 99.0
        assert not np.any(sim.wheel_speeds() == 99.0)
        R = sim.base_rotation()
        R[:] = 0.0
        assert np.allclose(sim.base_rotation() @ sim.base_rotation().T, np.eye(3), atol=1e-12)
        snap = sim.snapshot()
        with pytest.raises(AttributeError):
            snap.position = (0.0, 0.0, 0.0)  # type: ignore[misc]
    assert isinstance(snap, Snapshot) and isinstance(snap.wheels(), WheelReadout)


def test_an_exception_inside_a_block_ends_it(sim):
    with pytest.raises(RuntimeError):
        with sim.cached_readout():
            sim.snapshot()
            raise RuntimeError("boom")
    assert not sim._memo_on and sim._snap is None
    a = sim.snapshot()
    assert sim.snapshot() is not a  # no memo left behind


def test_body_frame_of_a_rover_driving_straight(sim):
    """Driving straight ahead on flat ground: the body-frame velocity is forward (x), level
    attitude, the wheels spin forwards and each motor draws power."""
    snap = sim.snapshot()
    vx, vy, vz = snap.body_linear_velocity
    speed = math.hypot(*snap.linear_velocity)
    assert vx > 0.2 and abs(vy) < 0.05 * vx and abs(vz) < 0.1 * vx
    assert vx == pytest.approx(speed, rel=0.01)
    assert abs(snap.rpy[0]) < 0.05 and abs(snap.rpy[1]) < 0.1
    assert np.all(snap.wheel_speeds > 2.0)
    # the wheels' rim speed exceeds the travel speed: positive slip, as on the sand it must be
    r = sim.cfg.wheels[0].radius
    assert np.all(snap.wheel_speeds * r > vx)
    assert np.all(snap.slip > 0.0) and np.all(snap.sinkage > 0.0)
    assert np.all(snap.motor[:, MOTOR_FIELDS.index("power")] > 0.0)
    # R from the Euler angles (x-y-z, Bullet) is the snapshot's rotation
    roll, pitch, yaw = snap.rpy
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    R = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                  [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                  [-sp, cp * sr, cp * cr]])
    assert np.allclose(snap.rotation, R, atol=1e-9)
