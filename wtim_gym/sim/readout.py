"""What a rover's sensors read after a physics step, in one consistent read.

:func:`read_snapshot` reads Bullet once (the base's pose and velocity, the driven joints'
speeds) and the coupler's last motor and wheel results, and derives the attitude and the body-
frame velocities from them: the :class:`Snapshot` an environment step builds its observation,
reward and ``info`` from (``Simulation.snapshot``). :class:`WheelReadout` is the per-wheel soil
part in named arrays.

Frames: world Σ0 (z up); body frame: the base's inertial frame; each wheel's soil frame Σ2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from wtim_gym import _wtim_sim

__all__ = ["MOTOR_FIELDS", "Snapshot", "WheelReadout", "motor_readout", "read_snapshot"]

#: Columns of ``Coupler.motor_state`` (and :attr:`Snapshot.motor`, ``MotorBank``'s state): the
#: fields of libwtim's ``wtimMotorState``, as its binding names them: integrator [V], wheel
#: torque [N m], current [A], voltage [V], power V·I [W], motor speed [rad/s], saturated (0/1),
#: energy drawn [J], energy returned [J, <= 0].
MOTOR_FIELDS: tuple[str, ...] = _wtim_sim.MOTOR_STATE_FIELDS
# their column indices, for the readers that index the array directly (the hot path)
(MOTOR_INTEGRATOR, MOTOR_TORQUE, MOTOR_CURRENT, MOTOR_VOLTAGE, MOTOR_POWER, MOTOR_OMEGA,
 MOTOR_SATURATED, MOTOR_ENERGY_DRAWN, MOTOR_ENERGY_RETURNED) = (
    MOTOR_FIELDS.index(name) for name in (
        "integrator", "torque", "current", "voltage", "power", "omega_motor", "saturated",
        "energy_drawn", "energy_returned"))


@dataclass
class WheelReadout:
    """Per-wheel soil quantities of the last physics step, arrays of shape (n_wheels,).

    force/torque are in each wheel's soil frame Σ2 (N, N m): drawbar pull force[:, 0], lateral
    force[:, 1], normal load force[:, 2], soil torque about the axle torque[:, 1].
    """

    force: np.ndarray
    torque: np.ndarray
    slip: np.ndarray          # slip ratio, eq. (20), [-1, 1]
    slip_angle: np.ndarray    # rad
    sinkage: np.ndarray       # mid-plane sinkage below the local surface [m]
    theta_f: np.ndarray       # entry angle [rad]
    contact: np.ndarray       # bool
    soil_index: np.ndarray    # index into Terrain.soils
    clearance: np.ndarray     # wheel-centre height above the surface [m]

    @classmethod
    def from_results(cls, r: np.ndarray) -> WheelReadout:
        """From ``Coupler.results``' (n, 16) array (the fields are views of it)."""
        flags = r[:, 12].astype(np.int64)
        return cls(force=r[:, 0:3], torque=r[:, 3:6], slip=r[:, 6], slip_angle=r[:, 7],
                   sinkage=r[:, 11], theta_f=r[:, 8], contact=(flags & 1) != 0,
                   soil_index=r[:, 13].astype(np.int64), clearance=r[:, 15])


_NO_SLIDES = np.zeros(0)
_NO_SLIDES.flags.writeable = False


class Snapshot(NamedTuple):
    """The rover's state after the last physics step (one Bullet read; see the module doc).

    Tuples are Bullet's own values; arrays are fresh and owned by the snapshot. (A named tuple:
    a frozen dataclass took ~3 µs of an env step to build.)
    """

    position: tuple[float, float, float]                #: base centre of mass, world [m]
    orientation: tuple[float, float, float, float]      #: base quaternion (x, y, z, w), world
    matrix: tuple[float, ...]                           #: body -> world rotation, 9 row-major
    rpy: tuple[float, float, float]                     #: Bullet's x-y-z Euler angles [rad]
    linear_velocity: tuple[float, float, float]         #: base, world [m/s]
    angular_velocity: tuple[float, float, float]        #: base, world [rad/s]
    body_linear_velocity: tuple[float, float, float]    #: base, body frame [m/s]
    body_angular_velocity: tuple[float, float, float]   #: base, body frame [rad/s]
    wheel_speeds: np.ndarray                            #: driven joints' speeds (nd,) [rad/s]
    motor: np.ndarray                                   #: (nd, 9), columns MOTOR_FIELDS
    results: np.ndarray                                 #: (n, 16), Coupler.results' layout
    slide_positions: np.ndarray = _NO_SLIDES            #: wheelbase slides (ns,) [m]

    @property
    def rotation(self) -> np.ndarray:
        """Body -> world rotation matrix (3, 3) (a fresh array)."""
        return np.array(self.matrix).reshape(3, 3)

    @property
    def slip(self) -> np.ndarray:
        """Per-wheel slip ratio [-1, 1] (a view of :attr:`results`)."""
        return self.results[:, 6]

    @property
    def sinkage(self) -> np.ndarray:
        """Per-wheel mid-plane sinkage [m] (negative where that is above the surface)."""
        return self.results[:, 11]

    def wheels(self) -> WheelReadout:
        """The per-wheel soil quantities as named arrays (views of :attr:`results`)."""
        return WheelReadout.from_results(self.results)

    def motor_readout(self) -> dict[str, np.ndarray]:
        """Per driven wheel: torque [N m], current [A], voltage [V], power [W], motor speed
        [rad/s], saturated (bool): views of :attr:`motor`."""
        return motor_readout(self.motor)


def motor_readout(ms: np.ndarray) -> dict[str, np.ndarray]:
    """The named per-motor quantities of a ``Coupler.motor_state`` array (n, 9): torque [N m],
    current [A], voltage [V], power [W], motor speed [rad/s] (views), saturated (bool)."""
    return {"torque": ms[:, MOTOR_TORQUE], "current": ms[:, MOTOR_CURRENT],
            "voltage": ms[:, MOTOR_VOLTAGE], "power": ms[:, MOTOR_POWER],
            "omega_motor": ms[:, MOTOR_OMEGA], "saturated": ms[:, MOTOR_SATURATED] != 0.0}


def body_frame(m: tuple[float, ...], v: tuple[float, float, float]) -> tuple[float, float, float]:
    """R^T v for R given row-major in ``m`` (9 floats), in scalars: a 3x3 numpy product goes
    through BLAS, whose idle threads then spin on the other cores."""
    x, y, z = v
    return (m[0] * x + m[3] * y + m[6] * z, m[1] * x + m[4] * y + m[7] * z,
            m[2] * x + m[5] * y + m[8] * z)


def read_snapshot(p: Any, cid: int, body: int, driven: list[int], coupler: Any,
                  n_wheels: int, slides: list[int] | None = None,
                  state: tuple | None = None) -> Snapshot:
    """Read a :class:`Snapshot` of ``body`` in Bullet client ``cid`` (pybullet module ``p``),
    its driven joints ``driven``, its wheelbase slide joints ``slides`` (if any) and the
    ``_wtim_sim.Coupler``'s last results. ``state``: the base's position, quaternion, linear and
    angular velocity and the driven joints' speeds as Bullet holds them now, already read
    (``Coupler.bullet_run``'s end state: the same doubles), instead of reading them."""
    if state is None:
        pos, orn = p.getBasePositionAndOrientation(body, cid)
        lin, ang = p.getBaseVelocity(body, cid)
        speeds = [s[1] for s in p.getJointStates(body, driven, cid)]
    else:
        pos, orn, lin, ang, speeds = state
    m = p.getMatrixFromQuaternion(orn)
    motor = np.empty((len(driven), len(MOTOR_FIELDS)))
    coupler.motor_state(motor)
    results = np.empty((n_wheels, 16))
    coupler.results(results)
    slide = (np.array([s[0] for s in p.getJointStates(body, slides, cid)]) if slides
             else _NO_SLIDES)
    return Snapshot(pos, orn, m, p.getEulerFromQuaternion(orn), lin, ang, body_frame(m, lin),
                    body_frame(m, ang), np.array(speeds), motor, results, slide)
