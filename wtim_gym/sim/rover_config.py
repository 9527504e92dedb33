"""Rover parameter sets: ``configs/rovers/<name>.yaml`` -> :class:`RoverConfig`.

A rover file names its URDF (shipped in ``wtim_gym/assets/rovers``), its mass summary, the wheels
(joint and link names, radius, width, grousers, which are driven/steerable), the motor + gearbox
(:class:`~wtim_gym.sim.motor.MotorParams`, optionally from a preset), the speed-loop gains, the
avionics (hotel) load, the nominal speed, and for the rocker-bogie the steering actuators, the
passive suspension joints and the differential. SI units; angles only in ``_deg`` keys.
Unknown keys raise ValueError naming them. ``tests/test_rover_assets.py`` checks every shipped
file against its URDF.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wtim_gym.config import config_path, list_configs
from wtim_gym.sim.motor import (
    MotorParams,
    SpeedLoopGains,
    motor_params_from_mapping,
    speed_loop_from_mapping,
)
from wtim_gym.validation import check_bool, check_int, check_mapping, check_real, check_text

__all__ = [
    "DifferentialSpec",
    "RotorSpec",
    "RoverConfig",
    "SlideSpec",
    "SteeringSpec",
    "WheelSpec",
    "list_rovers",
    "load_rover_mapping",
    "load_rover_config",
    "rover_config_from_mapping",
    "rover_config_path",
]

_META = ("name", "description", "source", "notes")


def _num(value: Any, where: str, lo: float = -math.inf, hi: float = math.inf, *,
         lo_open: bool = False) -> float:
    """A YAML number (numeric text too, not a bool) in [lo, hi] (``lo_open``: (lo, hi])."""
    return check_real(value, where, lo, hi, lo_open=lo_open, strings=True)


def _text(value: Any, where: str) -> str:
    return check_text(value, where)


def _mapping(value: Any, where: str) -> Mapping[str, Any]:
    return check_mapping(value, where)


def _keys(data: Mapping[str, Any], allowed: set[str], where: str,
          required: set[str] = frozenset()) -> None:
    for key in data:
        if key not in allowed:
            raise ValueError(f"{where}.{key}: unknown key; expected one of "
                             f"{', '.join(sorted(allowed))}")
    for key in required:
        if key not in data:
            raise ValueError(f"{where}: missing required key {key!r}")


@dataclass(frozen=True)
class WheelSpec:
    """One wheel of a rover.

    Attributes:
        name: short name (``front_left``).
        joint: URDF name of the continuous wheel joint (axle = the wheel link's y axis).
        link: URDF name of the wheel link.
        side: ``"left"`` or ``"right"`` (skid-steer grouping).
        radius: shear radius r [m] (grouser tips), as ``terramechanics.Wheel.radius``.
        width: b [m].
        grouser_height: h_g [m] (grousers are parameters, not URDF geometry).
        grouser_ratio: tip area ratio mu [-] (given, or from count and thickness by eq. 43).
        grouser_count: number of grousers [-].
        grouser_thickness: grouser thickness l_w [m].
        driven: the wheel has a drive motor.
        steer_joint: URDF name of its steering joint, or None.
    """

    name: str
    joint: str
    link: str
    side: str
    radius: float
    width: float
    grouser_height: float = 0.0
    grouser_ratio: float = 0.0
    grouser_count: int = 0
    grouser_thickness: float = 0.0
    driven: bool = True
    steer_joint: str | None = None

    @property
    def steerable(self) -> bool:
        return self.steer_joint is not None

    def to_wheel(self):
        """The ``wtim_gym.terramechanics.Wheel`` of this wheel (imports the C extension)."""
        from wtim_gym.terramechanics import Wheel

        return Wheel(radius=self.radius, width=self.width, grouser_height=self.grouser_height,
                     grouser_ratio=self.grouser_ratio)


@dataclass(frozen=True)
class SteeringSpec:
    """Position-controlled steering actuators (PyBullet POSITION_CONTROL).

    Attributes: max_torque [N m] (> 0), max_rate [rad/s] (> 0), limit [rad] (+- range, > 0),
    position_gain and velocity_gain [-] (PyBullet's positionGain / velocityGain, > 0).
    """

    max_torque: float
    max_rate: float
    limit: float
    position_gain: float = 0.5
    velocity_gain: float = 1.0


@dataclass(frozen=True)
class SlideSpec:
    """Position-controlled linear actuators that change the wheelbase (PyBullet POSITION_CONTROL
    on prismatic joints; ``mer_inch``'s slides on the rockers' front arms).

    Attributes: joints (URDF names of the prismatic joints), max_force [N] (> 0), max_rate [m/s]
    (> 0), limit [m] (+- stroke, > 0), position_gain and velocity_gain [-] (PyBullet's),
    efficiency [-] in (0, 1]: the actuator's mechanical over electrical power while it does
    positive work (motor, gearing and lead screw). The electrical power is ``max(F v, 0) /
    efficiency`` (F the servo's force, v the slide's speed): a self-locking lead screw holds a
    load, and is pushed back, without drawing or returning energy.
    """

    joints: tuple[str, ...]
    max_force: float
    max_rate: float
    limit: float
    position_gain: float = 0.5
    velocity_gain: float = 1.0
    efficiency: float = 0.35


@dataclass(frozen=True)
class DifferentialSpec:
    """Rocker differential as a PyBullet JOINT_GEAR constraint: q_a + ratio * q_b = 0.

    Attributes: type (``"gear"``), joints (names of the two rocker joints), ratio [-] (+1 keeps the
    rocker angles opposite), max_force [N m] (constraint torque limit, > 0), erp [-] in [0, 1]
    (position drift correction of Bullet's gear constraint).
    """

    type: str
    joints: tuple[str, str]
    ratio: float = 1.0
    max_force: float = 1.0e4
    erp: float = 0.2


@dataclass(frozen=True)
class RotorSpec:
    """Motor rotors as their own links, geared to the wheels (PyBullet JOINT_GEAR constraints).

    The reflected rotor inertia J_r N^2 belongs on the wheel joint's *relative* coordinate (the
    rotor turns N times faster than the wheel, relative to the link carrying the motor). Added to
    the wheel link it becomes absolute inertia: a flywheel on the bogie/steering link, which the
    motor then drives as a reaction wheel (see :func:`wtim_gym.sim.rover_assets.load_rover`).
    The URDF carries a link ``<wheel link>_rotor`` on the wheel's parent for each driven wheel;
    the loader gears it to the wheel joint, ``qdot_rotor = gear_ratio * qdot_wheel``, and gives
    it the axle inertia J_r N^2 / gear_ratio^2, so the wheel joint sees J_r N^2 while the parent
    link sees only J_r N^2 / gear_ratio^2 as a flywheel.

    Attributes: gear_ratio [-] (>= 2; the physical N is exact but makes the rotor link's
    inertia tiny, ~1e-6 kg m^2), max_force [N m] (constraint torque limit, > 0),
    erp [-] (drift correction of the gear constraint; 0: the rotor angle is meaningless).
    """

    gear_ratio: float = 100.0
    max_force: float = 1.0e4
    erp: float = 0.0


@dataclass(frozen=True)
class RoverConfig:
    """Everything about one rover except the soil. See ``configs/rovers/*.yaml``.

    Attributes:
        name, description, source, notes: text (sources cited in ``source``/``notes``).
        urdf: name of the shipped URDF (``wtim_gym.assets.rover_urdf(urdf)``).
        chassis_link: URDF name of the base link (PyBullet index -1).
        drive: ``"skid_steer"`` or ``"rocker_bogie"``.
        mass: total mass [kg] (equals the URDF's sum of link masses within 1 %).
        mass_breakdown: per-part masses [kg] as written in the file (documentation).
        geometry: wheelbase, track, ground_clearance [m] as written in the file.
        nominal_speed: nominal driving speed [m/s].
        avionics_power: constant hotel load [W].
        physics_dt: the physics step [s] the rover is validated at by default (the environments'
            ``physics_dt=None``): 5 ms unless the file says otherwise (MER: 2.5 ms).
        wheels: all wheels in a fixed order (the order of every per-wheel array).
        motor: motor + gearbox of each driven wheel.
        speed_loop: PI speed-loop gains of each driven wheel.
        steering: steering actuators, or None.
        slides: wheelbase actuators (prismatic, position-controlled), or None.
        passive_joints: passive suspension joints (rocker, bogie): motors off, free.
        differential: the rocker differential, or None.
        rotors: motor rotors as geared links (RotorSpec), or None (the reflected inertia is
            then added to the wheel links, fine for wheels on a heavy chassis).
        wheel_config: name of a ``configs/wheels`` file the wheels must agree with, or None.
    """

    name: str
    urdf: str
    chassis_link: str
    drive: str
    mass: float
    nominal_speed: float
    avionics_power: float
    wheels: tuple[WheelSpec, ...]
    motor: MotorParams
    speed_loop: SpeedLoopGains
    steering: SteeringSpec | None = None
    slides: SlideSpec | None = None
    passive_joints: tuple[str, ...] = ()
    differential: DifferentialSpec | None = None
    rotors: RotorSpec | None = None
    wheel_config: str | None = None
    physics_dt: float = 0.005
    mass_breakdown: Mapping[str, float] = field(default_factory=dict)
    geometry: Mapping[str, float] = field(default_factory=dict)
    description: str = ""
    source: str = ""
    notes: str = ""

    @property
    def n_wheels(self) -> int:
        return len(self.wheels)

    @property
    def driven_wheels(self) -> tuple[WheelSpec, ...]:
        return tuple(w for w in self.wheels if w.driven)

    @property
    def steerable_wheels(self) -> tuple[WheelSpec, ...]:
        return tuple(w for w in self.wheels if w.steerable)

    @property
    def wheel_joints(self) -> tuple[str, ...]:
        return tuple(w.joint for w in self.wheels)

    @property
    def steer_joints(self) -> tuple[str, ...]:
        return tuple(w.steer_joint for w in self.wheels if w.steer_joint is not None)

    @property
    def nominal_wheel_speed(self) -> float:
        """Wheel speed [rad/s] for the nominal speed without slip, on the first wheel's radius."""
        return self.nominal_speed / self.wheels[0].radius


_WHEEL_KEYS = {"name", "joint", "link", "side", "radius", "width", "grouser_height",
               "grouser_ratio", "grouser_count", "grouser_thickness", "driven", "steer_joint"}


def _wheel(data: Mapping[str, Any], defaults: Mapping[str, Any], where: str) -> WheelSpec:
    _keys(data, _WHEEL_KEYS, where)
    d = {**defaults, **data}
    for key in ("name", "joint", "link", "side", "radius", "width"):
        if key not in d:
            raise ValueError(f"{where}: missing required key {key!r}")
    side = _text(d["side"], f"{where}.side")
    if side not in ("left", "right"):
        raise ValueError(f"{where}.side: must be 'left' or 'right', got {side!r}")
    radius = _num(d["radius"], f"{where}.radius", 0.0, 10.0, lo_open=True)
    width = _num(d["width"], f"{where}.width", 0.0, 10.0, lo_open=True)
    hg = _num(d.get("grouser_height", 0.0), f"{where}.grouser_height", 0.0, radius)
    count = check_int(d.get("grouser_count", 0), f"{where}.grouser_count", 0, strings=True,
                      integral_floats=True)
    thick = _num(d.get("grouser_thickness", 0.0), f"{where}.grouser_thickness", 0.0, radius)
    eq43 = count * thick / (2.0 * math.pi * radius)
    if "grouser_ratio" in d:
        mu = _num(d["grouser_ratio"], f"{where}.grouser_ratio", 0.0, 1.0)
        if count and thick and abs(mu - eq43) > 1e-6 + 1e-3 * eq43:
            raise ValueError(f"{where}.grouser_ratio: {mu} disagrees with eq. (43) from "
                             f"grouser_count and grouser_thickness ({eq43:.6g})")
    else:
        if eq43 > 1.0:
            raise ValueError(f"{where}: grousers cover more than the rim (mu = {eq43:.3f})")
        mu = eq43
    driven = check_bool(d.get("driven", True), f"{where}.driven")
    steer = d.get("steer_joint")
    if steer is not None:
        steer = _text(steer, f"{where}.steer_joint")
    return WheelSpec(name=_text(d["name"], f"{where}.name"),
                     joint=_text(d["joint"], f"{where}.joint"),
                     link=_text(d["link"], f"{where}.link"), side=side, radius=radius,
                     width=width, grouser_height=hg, grouser_ratio=mu, grouser_count=count,
                     grouser_thickness=thick, driven=driven, steer_joint=steer)


def _steering(data: Mapping[str, Any], where: str) -> SteeringSpec:
    data = _mapping(data, where)
    if "limit" in data:
        raise ValueError(f"{where}.limit: angles in YAML are written in degrees as 'limit_deg'")
    _keys(data, {"max_torque", "max_rate", "limit_deg", "position_gain", "velocity_gain"}, where,
          {"max_torque", "max_rate", "limit_deg"})
    return SteeringSpec(
        max_torque=_num(data["max_torque"], f"{where}.max_torque", 0.0, lo_open=True),
        max_rate=_num(data["max_rate"], f"{where}.max_rate", 0.0, lo_open=True),
        limit=math.radians(_num(data["limit_deg"], f"{where}.limit_deg", 0.0, 180.0,
                                lo_open=True)),
        position_gain=_num(data.get("position_gain", 0.5), f"{where}.position_gain", 0.0,
                           lo_open=True),
        velocity_gain=_num(data.get("velocity_gain", 1.0), f"{where}.velocity_gain", 0.0,
                           lo_open=True),
    )


def _slides(data: Mapping[str, Any], where: str) -> SlideSpec:
    data = _mapping(data, where)
    _keys(data, {"joints", "max_force", "max_rate", "limit", "position_gain", "velocity_gain",
                 "efficiency"}, where, {"joints", "max_force", "max_rate", "limit"})
    joints = data["joints"]
    if not (isinstance(joints, list | tuple) and joints):
        raise ValueError(f"{where}.joints: must be a non-empty list of joint names")
    return SlideSpec(
        joints=tuple(_text(j, f"{where}.joints[{i}]") for i, j in enumerate(joints)),
        max_force=_num(data["max_force"], f"{where}.max_force", 0.0, lo_open=True),
        max_rate=_num(data["max_rate"], f"{where}.max_rate", 0.0, lo_open=True),
        limit=_num(data["limit"], f"{where}.limit", 0.0, 10.0, lo_open=True),
        position_gain=_num(data.get("position_gain", 0.5), f"{where}.position_gain", 0.0,
                           lo_open=True),
        velocity_gain=_num(data.get("velocity_gain", 1.0), f"{where}.velocity_gain", 0.0,
                           lo_open=True),
        efficiency=_num(data.get("efficiency", 0.35), f"{where}.efficiency", 0.0, 1.0,
                        lo_open=True),
    )


def _differential(data: Mapping[str, Any], where: str) -> DifferentialSpec:
    data = _mapping(data, where)
    _keys(data, {"type", "joints", "ratio", "max_force", "erp"}, where, {"type", "joints"})
    kind = data["type"]
    if kind != "gear":
        raise ValueError(f"{where}.type: only 'gear' is supported, got {kind!r}")
    joints = data["joints"]
    if not (isinstance(joints, list | tuple) and len(joints) == 2):
        raise ValueError(f"{where}.joints: must be a list of two joint names, got {joints!r}")
    return DifferentialSpec(
        type=kind,
        joints=(_text(joints[0], f"{where}.joints[0]"), _text(joints[1], f"{where}.joints[1]")),
        ratio=_num(data.get("ratio", 1.0), f"{where}.ratio", -100.0, 100.0),
        max_force=_num(data.get("max_force", 1.0e4), f"{where}.max_force", 0.0, lo_open=True),
        erp=_num(data.get("erp", 0.2), f"{where}.erp", 0.0, 1.0),
    )

def _rotors(data: Mapping[str, Any], where: str) -> RotorSpec:
    data = _mapping(data, where)
    _keys(data, {"gear_ratio", "max_force", "erp"}, where)
    return RotorSpec(
        gear_ratio=_num(data.get("gear_ratio", 100.0), f"{where}.gear_ratio", 2.0, 1.0e5),
        max_force=_num(data.get("max_force", 1.0e4), f"{where}.max_force", 0.0, lo_open=True),
        erp=_num(data.get("erp", 0.0), f"{where}.erp", 0.0, 1.0),
    )


_TOP_KEYS = {*_META, "urdf", "chassis_link", "drive", "mass", "geometry", "nominal_speed",
             "avionics_power", "wheel_defaults", "wheels", "motor", "speed_loop", "steering",
             "suspension", "differential", "rotors", "wheel_config", "physics_dt",
             "slides"}
_REQUIRED = {"name", "urdf", "chassis_link", "drive", "mass", "nominal_speed", "avionics_power",
             "wheels", "motor", "speed_loop"}


def rover_config_from_mapping(data: Mapping[str, Any], *, src: str = "rover") -> RoverConfig:
    """Validate a parsed rover YAML mapping and build the :class:`RoverConfig`."""
    data = _mapping(data, src)
    _keys(data, _TOP_KEYS, src, _REQUIRED)
    drive = _text(data["drive"], f"{src}.drive")
    if drive not in ("skid_steer", "rocker_bogie"):
        raise ValueError(f"{src}.drive: must be 'skid_steer' or 'rocker_bogie', got {drive!r}")
    mass_map = _mapping(data["mass"], f"{src}.mass")
    if "total" not in mass_map:
        raise ValueError(f"{src}.mass: missing required key 'total'")
    breakdown = {k: _num(v, f"{src}.mass.{k}", 0.0) for k, v in mass_map.items()}
    total = _num(mass_map["total"], f"{src}.mass.total", 0.0, lo_open=True)
    geometry = {k: _num(v, f"{src}.geometry.{k}", 0.0)
                for k, v in _mapping(data.get("geometry", {}), f"{src}.geometry").items()}
    defaults = _mapping(data.get("wheel_defaults", {}), f"{src}.wheel_defaults")
    _keys(defaults, _WHEEL_KEYS - {"name", "joint", "link", "side", "steer_joint"},
          f"{src}.wheel_defaults")
    wheels_raw = data["wheels"]
    if not isinstance(wheels_raw, list) or not wheels_raw:
        raise ValueError(f"{src}.wheels: must be a non-empty list")
    wheels = tuple(_wheel(_mapping(w, f"{src}.wheels[{i}]"), defaults, f"{src}.wheels[{i}]")
                   for i, w in enumerate(wheels_raw))
    for attr in ("name", "joint", "link"):
        values = [getattr(w, attr) for w in wheels]
        if len(set(values)) != len(values):
            raise ValueError(f"{src}.wheels: duplicate wheel {attr}s in {values}")
    if not any(w.driven for w in wheels):
        raise ValueError(f"{src}.wheels: no driven wheel")
    steering = None
    if data.get("steering") is not None:
        steering = _steering(data["steering"], f"{src}.steering")
    if any(w.steerable for w in wheels) and steering is None:
        raise ValueError(f"{src}.steering: required when a wheel has a steer_joint")
    slides = None
    if data.get("slides") is not None:
        slides = _slides(data["slides"], f"{src}.slides")
    passive: tuple[str, ...] = ()
    if data.get("suspension") is not None:
        susp = _mapping(data["suspension"], f"{src}.suspension")
        _keys(susp, {"passive_joints"}, f"{src}.suspension")
        pj = susp.get("passive_joints", [])
        if not isinstance(pj, list):
            raise ValueError(f"{src}.suspension.passive_joints: must be a list of joint names")
        passive = tuple(_text(j, f"{src}.suspension.passive_joints[{i}]")
                        for i, j in enumerate(pj))
    differential = None
    if data.get("differential") is not None:
        differential = _differential(data["differential"], f"{src}.differential")
        for j in differential.joints:
            if j not in passive:
                raise ValueError(f"{src}.differential.joints: {j!r} is not a passive joint")
    rotors = None
    if data.get("rotors") is not None:
        rotors = _rotors(data["rotors"], f"{src}.rotors")
    wheel_config = data.get("wheel_config")
    if wheel_config is not None:
        wheel_config = _text(wheel_config, f"{src}.wheel_config")
    return RoverConfig(
        name=_text(data["name"], f"{src}.name"),
        urdf=_text(data["urdf"], f"{src}.urdf"),
        chassis_link=_text(data["chassis_link"], f"{src}.chassis_link"),
        drive=drive,
        mass=total,
        nominal_speed=_num(data["nominal_speed"], f"{src}.nominal_speed", 0.0, 100.0,
                           lo_open=True),
        avionics_power=_num(data["avionics_power"], f"{src}.avionics_power", 0.0),
        wheels=wheels,
        motor=motor_params_from_mapping(data["motor"], src=f"{src}.motor"),
        speed_loop=speed_loop_from_mapping(data["speed_loop"], src=f"{src}.speed_loop"),
        steering=steering,
        slides=slides,
        passive_joints=passive,
        differential=differential,
        rotors=rotors,
        wheel_config=wheel_config,
        physics_dt=_num(data.get("physics_dt", 0.005), f"{src}.physics_dt", 1e-4, 0.02),
        mass_breakdown=breakdown,
        geometry=geometry,
        description=str(data.get("description", "")).strip(),
        source=str(data.get("source", "")).strip(),
        notes=str(data.get("notes", "")).strip(),
    )


def list_rovers() -> list[str]:
    """Names of the rover files under ``configs/rovers``."""
    return list_configs("rovers")


def rover_config_path(name_or_path: str | os.PathLike[str]) -> Path:
    """Resolve a rover name (``"husky"``) or a path to an existing YAML file (else
    :class:`~wtim_gym.config.ConfigNotFoundError` listing the rovers there are)."""
    return config_path("rovers", name_or_path)


def _extend(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``update``: mappings merged key by key (recursively), everything else
    (numbers, text, lists such as ``wheels``) replaced."""
    out = dict(base)
    for k, v in update.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _extend(out[k], v)
        else:
            out[k] = v
    return out


def load_rover_mapping(name_or_path: str | os.PathLike[str],
                       _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The raw mapping of a rover file, with ``extends: <rover>`` resolved: a file that extends
    another (``mer_inch`` extends ``mer``) holds only what differs, merged over the other's
    mapping by :func:`_extend` (``extends`` names a rover of ``configs/rovers`` or a path
    relative to the file)."""
    from wtim_gym.config import load_yaml

    path = rover_config_path(name_or_path)
    data = load_yaml(path)
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: a rover file must be a mapping, got {type(data).__name__}")
    data = dict(data)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    parent = _text(parent, f"{path}.extends")
    if str(path) in _seen:
        raise ValueError(f"{path}.extends: circular ({' -> '.join((*_seen, str(path)))})")
    if parent.endswith((".yaml", ".yml")):
        parent = str(path.parent / parent)
    return _extend(load_rover_mapping(parent, (*_seen, str(path))), data)


def load_rover_config(name_or_path: str | os.PathLike[str]) -> RoverConfig:
    """Load and validate ``configs/rovers/<name>.yaml`` (or a YAML file path); a file may
    ``extends:`` another rover (:func:`load_rover_mapping`)."""
    path = rover_config_path(name_or_path)
    return rover_config_from_mapping(load_rover_mapping(path), src=str(path))
