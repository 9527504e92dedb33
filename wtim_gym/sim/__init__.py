"""Multibody side of wtim_gym: rovers, motors and power (PyBullet is imported only where used).

Building blocks (issue 3):

* :mod:`wtim_gym.sim.motor` -- :class:`MotorBank`, a vectorised DC motor + gearbox model of all
  wheels of a rover (speed PI loop, torque/current/voltage commands, limits, V I power).
* :mod:`wtim_gym.sim.power` -- :class:`PowerMeter`, energy with/without regeneration, hotel load,
  distance, J/m and cost of transport.
* :mod:`wtim_gym.sim.rover_config` -- :class:`RoverConfig` from ``configs/rovers/*.yaml``.
* :mod:`wtim_gym.sim.rover_assets` -- :func:`load_rover` into a PyBullet client (inertia from
  file, joint maps, released motors, steering, rocker differential).
* :mod:`wtim_gym.sim.readout` -- :class:`Snapshot` (the rover's state after a step, read once)
  and :class:`WheelReadout` (per-wheel soil quantities).
"""

from wtim_gym.sim.motor import (
    MOTOR_PRESETS,
    MotorBank,
    MotorParams,
    SpeedLoopGains,
    magmotor_s28_like,
)
from wtim_gym.sim.power import PowerMeter
from wtim_gym.sim.readout import Snapshot, WheelReadout
from wtim_gym.sim.rover_assets import LoadedRover, load_rover
from wtim_gym.sim.rover_config import (
    DifferentialSpec,
    RoverConfig,
    SteeringSpec,
    WheelSpec,
    list_rovers,
    load_rover_config,
)

__all__ = [
    "MOTOR_PRESETS",
    "DifferentialSpec",
    "LoadedRover",
    "MotorBank",
    "MotorParams",
    "PowerMeter",
    "RoverConfig",
    "Snapshot",
    "SpeedLoopGains",
    "SteeringSpec",
    "WheelReadout",
    "WheelSpec",
    "list_rovers",
    "load_rover",
    "load_rover_config",
    "magmotor_s28_like",
]
