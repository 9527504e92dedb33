"""The paper's single-wheel testbed, rebuilt in the multibody solver (PyBullet + the C coupler).

:class:`SingleWheelRig` is the check that the MBS coupling of :class:`~wtim_gym.sim.Simulation`
reproduces the terramechanics core's steady state: one wheel on a carriage, driven at a fixed slip
(and optionally a fixed slip angle) over flat soil, with every wheel–soil force and torque from the
same C coupler (:class:`wtim_gym._wtim_sim.Coupler`) the rovers use.

The rig (its own DIRECT client, gravity −z)::

    world (fixed base)
      └─ x-stage   prismatic along world x, VELOCITY motor at the travel speed V (stiff)
          └─ z-stage   prismatic along world z, free (motor released): the carriage, mass m_c
              └─ wheel     revolute about its own y axis (the axle), VELOCITY motor at a fixed
                           spin ω (stiff); mounted yawed by −β so that the travel direction
                           makes the slip angle β with the wheel's heading

* Load: the z-stage and the wheel are the only masses free to move vertically, so in steady state
  the soil carries W = (m_c + m_w) g. The rig sets m_w = ``wheel_mass`` and m_c = W/g − m_w.
* Kinematics (the paper's eq. 20 and the sign convention of Σ2): with the carriage moving at V
  along world x and the wheel heading yawed by −β, the wheel-frame velocity is
  vx = V cos β, vy = V sin β = vx tan β (> 0 for β > 0, Fy < 0); the spin
  ω = vx / ((1 − s) r) gives the slip ratio s = (r ω − vx) / (r ω).
* Soil forces: every physics step the wheel's link state is read with forward kinematics
  (Bullet's cached poses are one step stale otherwise), ``Coupler.compute`` returns the soil
  force and torque at the wheel centre in the world frame, and they are applied there
  (WORLD_FRAME) before ``stepSimulation`` — exactly as :class:`Simulation` does. A soil damping
  along the ground normal (``damping_ratio`` of critical on the soil's static stiffness, as in
  Simulation) lets the carriage settle; it vanishes in steady state (no vertical velocity).
  Soil memory (ruts, digging) is off by default: the testbed's steady state is a single pass into
  undisturbed soil.
* Measurements, averaged over the last ``average`` seconds of :meth:`run`:
  the drawbar pull as the force the x-stage motor applies to hold the carriage at V
  (``carriage_force``: in steady state it balances the soil's world-x force, so at β = 0 it equals
  −Fx), the driving torque as the torque the wheel's motor applies (``motor_torque``: it balances
  the soil torque about the axle), and the soil's own Σ2 force/torque, slip and sinkage from
  ``Coupler.results``.
* Link damping (Bullet's default 0.04) is switched off, and no link has a collision shape, so the
  motors carry only the soil loads.

Example::

    from wtim_gym.config import load_experiment
    exp = load_experiment("paper_fig12"); case = exp.cases[0]
    with SingleWheelRig(exp.soil, case.wheel, exp.load, slip=0.3, options=case.options) as rig:
        res = rig.run(3.0)
    res.drawbar_pull, res.driving_torque   # compare with steady_state(...)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wtim_gym.sim.bullet_client import connect, quiet_fds
from wtim_gym.sim.simulation import make_coupler
from wtim_gym.sim.terrain import SoilMemory, Terrain
from wtim_gym.terramechanics import (
    ModelOptions,
    Soil,
    Wheel,
    steady_state,
    wheel_forces,
)

__all__ = ["RigResult", "SingleWheelRig"]

GRAVITY = 9.80665


@dataclass(frozen=True)
class RigResult:
    """Means over the averaging window of a :meth:`SingleWheelRig.run` (SI units).

    Attributes:
        drawbar_pull: from the carriage: the x-stage motor force projected on the wheel heading
            (−carriage_force cos β + lateral reaction, see ``carriage_force``); at β = 0 it is
            −carriage_force [N].
        driving_torque: the wheel motor's applied torque about the axle [N m].
        carriage_force: the x-stage motor's applied force along world x [N] (holds the carriage
            back when the wheel pulls: negative for a positive drawbar pull).
        force, torque: the soil's force [N] and torque [N m] on the wheel in Σ2 (Coupler.results).
        slip, slip_angle: measured from the wheel state [-, rad].
        sinkage: mid-plane sinkage below the local surface [m].
        speed: carriage speed [m/s]; spin: wheel spin [rad/s].
        samples: number of physics steps averaged.
    """

    drawbar_pull: float
    driving_torque: float
    carriage_force: float
    force: np.ndarray
    torque: np.ndarray
    slip: float
    slip_angle: float
    sinkage: float
    speed: float
    spin: float
    samples: int


class SingleWheelRig:
    """One wheel on a carriage at fixed slip and slip angle, soil forces from the C coupler.

    The slip in Ding's slip-sinkage exponent is the instantaneous one (the coupler's default,
    unlike ``Simulation``'s relaxed slip): at the rig's fixed slip both give the same steady
    state, which is what the rig measures.

    Args:
        soil, wheel: the WTIM parameters (Wheel.radius is the shear radius r).
        load: vertical load W on the wheel [N] (carried by the carriage + wheel masses).
        slip: slip ratio s in [0, 1) (driving).
        slip_angle: β [rad], |β| < 60 deg.
        speed: carriage travel speed V [m/s] (> 0).
        options: WTIM model options (None: ModelOptions()).
        dt: physics step [s].
        wheel_mass: m_w [kg]; the carriage gets W/g − m_w (must be > 0).
        damping_ratio: soil damping along the normal, fraction of critical.
        length: terrain length along x [m] (None: enough for 20 s of travel + margins).
        soil_memory: let the wheel leave ruts / dig (SoilMemory defaults) instead of running on
            undisturbed soil.
        motor_force: maximum force/torque of the x-stage and wheel velocity motors [N, N m].
    """

    def __init__(self, soil: Soil, wheel: Wheel, load: float, *, slip: float = 0.0,
                 slip_angle: float = 0.0, speed: float = 0.1,
                 options: ModelOptions | None = None, dt: float = 1.0 / 400.0,
                 wheel_mass: float | None = None, damping_ratio: float = 1.0,
                 length: float | None = None, soil_memory: bool = False,
                 motor_force: float = 1e5) -> None:
        if not (math.isfinite(load) and load > 0.0):
            raise ValueError(f"load = {load!r} N must be > 0")
        if not (math.isfinite(slip) and 0.0 <= slip < 1.0):
            raise ValueError(f"slip = {slip!r} must be in [0, 1)")
        if not (math.isfinite(slip_angle) and abs(slip_angle) < math.radians(60.0)):
            raise ValueError(f"slip_angle = {slip_angle!r} rad must be in (-60, 60) deg")
        if not (math.isfinite(speed) and speed > 0.0):
            raise ValueError(f"speed = {speed!r} m/s must be > 0")
        if not (math.isfinite(dt) and 1e-5 <= dt <= 0.05):
            raise ValueError(f"dt = {dt!r} s must be in [1e-5, 0.05]")
        self.soil, self.wheel, self.load = soil, wheel, float(load)
        self.options = options or ModelOptions()
        self.slip, self.slip_angle, self.speed, self.dt = (float(slip), float(slip_angle),
                                                           float(speed), float(dt))
        total_mass = self.load / GRAVITY
        m_w = 0.15 * total_mass if wheel_mass is None else float(wheel_mass)
        if not (0.0 < m_w < total_mass):
            raise ValueError(f"wheel_mass = {m_w!r} kg must be in (0, W/g = {total_mass:g})")
        self.wheel_mass, self.carriage_mass = m_w, total_mass - m_w
        r = wheel.radius
        vx = self.speed * math.cos(self.slip_angle)
        self.spin = vx / ((1.0 - self.slip) * r)
        if length is None:
            length = self.speed * 20.0 + 4.0 * r + 2.0
        x_start = -0.5 * length + 2.0 * r + 0.5
        self.terrain = Terrain.flat(soil, (float(length), max(1.0, 4.0 * wheel.width)), 0.05,
                                    memory=SoilMemory() if soil_memory else None)
        self.soil_memory = bool(soil_memory)

        self.p, self.cid = connect(False)
        self._closed = False
        p, cid = self.p, self.cid
        p.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0, physicsClientId=cid)
        yaw = p.getQuaternionFromEuler([0.0, 0.0, -self.slip_angle])
        ident = [0.0, 0.0, 0.0, 1.0]
        # links: 0 x-stage, 1 z-stage (carriage), 2 wheel
        self.body = p.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=-1,
            basePosition=[x_start, 0.0, 0.0], baseOrientation=ident,
            linkMasses=[1.0, self.carriage_mass, self.wheel_mass],
            linkCollisionShapeIndices=[-1, -1, -1], linkVisualShapeIndices=[-1, -1, -1],
            linkPositions=[[0.0, 0.0, 0.0], [0.0, 0.0, r], [0.0, 0.0, 0.0]],
            linkOrientations=[ident, ident, list(yaw)],
            linkInertialFramePositions=[[0.0, 0.0, 0.0]] * 3,
            linkInertialFrameOrientations=[ident] * 3,
            linkParentIndices=[0, 1, 2],
            linkJointTypes=[p.JOINT_PRISMATIC, p.JOINT_PRISMATIC, p.JOINT_REVOLUTE],
            linkJointAxis=[[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
            physicsClientId=cid)
        self.x_joint, self.z_joint, self.wheel_link = 0, 1, 2
        i_axle = 0.5 * self.wheel_mass * r * r
        i_diam = self.wheel_mass * (3.0 * r * r + wheel.width ** 2) / 12.0
        inertias = ([1.0, 1.0, 1.0], [self.carriage_mass * 0.05] * 3, [i_diam, i_axle, i_diam])
        p.changeDynamics(self.body, -1, linearDamping=0.0, angularDamping=0.0,
                         physicsClientId=cid)
        for link, inertia in enumerate(inertias):
            p.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0,
                             jointDamping=0.0, maxJointVelocity=1e4, physicsClientId=cid)
            # separately: in pybullet 3.2.7 localInertiaDiagonal is silently dropped when the
            # same call also sets linearDamping or maxJointVelocity (measured)
            p.changeDynamics(self.body, link, localInertiaDiagonal=inertia, physicsClientId=cid)
            got = p.getDynamicsInfo(self.body, link, physicsClientId=cid)[2]
            if not np.allclose(got, inertia, rtol=1e-9, atol=0.0):
                raise RuntimeError(f"rig link {link}: inertia {got} was not set to {inertia}")
        # start rolling at the commanded kinematics, the wheel resting on the surface
        p.resetJointState(self.body, self.x_joint, 0.0, self.speed, physicsClientId=cid)
        p.resetJointState(self.body, self.wheel_link, 0.0, self.spin, physicsClientId=cid)
        p.setJointMotorControl2(self.body, self.x_joint, p.VELOCITY_CONTROL,
                                targetVelocity=self.speed, force=motor_force, physicsClientId=cid)
        p.setJointMotorControl2(self.body, self.z_joint, p.VELOCITY_CONTROL, targetVelocity=0.0,
                                force=0.0, physicsClientId=cid)
        p.setJointMotorControl2(self.body, self.wheel_link, p.VELOCITY_CONTROL,
                                targetVelocity=self.spin, force=motor_force, physicsClientId=cid)
        # the C coupler, as Simulation builds it
        self._coupler = make_coupler(self.terrain, [wheel], self.options, GRAVITY)
        self._coupler.set_damping(*self._damping(float(damping_ratio), total_mass))
        self._readout = np.zeros((1, 16))
        self.time = 0.0
        self.dug_volume = 0.0

    def _damping(self, ratio: float, mass: float) -> tuple[np.ndarray, np.ndarray]:
        """Critical-fraction normal damping on the static stiffness dFz/dh at the load."""
        try:
            h = steady_state(self.soil, self.wheel, self.load, 0.0, options=self.options).sinkage
        except ValueError:
            return np.zeros(1), np.full(1, 1e-3)
        dh = 0.05 * h
        f = [wheel_forces(self.soil, self.wheel, hh, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                          options=self.options).force[2] for hh in (h - dh, h + dh)]
        k = max((f[1] - f[0]) / (2.0 * dh), 0.0)
        return np.array([2.0 * ratio * math.sqrt(k * mass)]), np.array([h])

    # ------------------------------------------------------------------ stepping
    def step(self) -> tuple[float, float]:
        """One physics step; returns (x-stage motor force [N], wheel motor torque [N m])
        applied during it."""
        p, cid, body, link = self.p, self.cid, self.body, self.wheel_link
        states = p.getLinkStates(body, [link], computeLinkVelocity=1,
                                 computeForwardKinematics=1, physicsClientId=cid)
        pos, force, torque = self._coupler.compute(states)
        p.applyExternalForce(body, link, force[0], pos[0], p.WORLD_FRAME, physicsClientId=cid)
        p.applyExternalTorque(body, link, torque[0], p.WORLD_FRAME, physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
        if self.soil_memory:
            self.dug_volume += self._coupler.deform(self.dt)
        self.time += self.dt
        js = p.getJointStates(body, [self.x_joint, link], physicsClientId=cid)
        return js[0][3], js[1][3]

    def readout(self) -> np.ndarray:
        """Coupler.results row of the last step (16 values, see Coupler.results)."""
        self._coupler.results(self._readout)
        return self._readout[0].copy()

    def run(self, duration: float = 3.0, average: float | None = None) -> RigResult:
        """Run ``duration`` seconds; average the last ``average`` seconds (default: half)."""
        n = int(round(duration / self.dt))
        if n < 2:
            raise ValueError(f"duration = {duration!r} s is shorter than two steps")
        n_avg = max(1, min(n, int(round((0.5 * duration if average is None else average)
                                        / self.dt))))
        acc_cf = acc_mt = 0.0
        acc = np.zeros(16)
        for k in range(n):
            cf, mt = self.step()
            if k >= n - n_avg:
                acc_cf += cf
                acc_mt += mt
                acc += self.readout()
        cf, mt, row = acc_cf / n_avg, acc_mt / n_avg, acc / n_avg
        # the x-stage force balances the soil's world-x force; the lateral one is taken by the
        # stage's constraint. With the heading at yaw −β: Fx2 = Fxw cos β − Fyw sin β, and the
        # lateral world force follows from Σ2 Fy: use the soil's Σ2 Fy for that part.
        b = self.slip_angle
        fxw = -cf
        fy2 = row[1]
        # Fxw = Fx2 cos β + Fy2 sin β  (x2 = (cos β, −sin β), y2 = (sin β, cos β) in world)
        drawbar = (fxw - fy2 * math.sin(b)) / math.cos(b)
        return RigResult(drawbar_pull=float(drawbar), driving_torque=float(mt),
                         carriage_force=float(cf), force=row[0:3].copy(), torque=row[3:6].copy(),
                         slip=float(row[6]), slip_angle=float(row[7]), sinkage=float(row[11]),
                         speed=self.speed, spin=self.spin, samples=n_avg)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        if not self._closed:
            with quiet_fds():
                self.p.disconnect(physicsClientId=self.cid)
            self._closed = True

    def __enter__(self) -> SingleWheelRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
