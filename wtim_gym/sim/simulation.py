"""Simulation: one Bullet client, one Terrain, one rover, stepped with WTIM soil forces.

This is the multibody half of the paper's Fig. 1: PyBullet is the MBS solver and every wheel–soil
force and torque comes from the C core. One physics step (the hot path, ``_physics_step``):

1. ``getLinkStates`` of all wheels with velocities and forward kinematics (Bullet's cached link
   poses are one step stale otherwise, and WORLD_FRAME forces use that cache for the lever arm);
2. ``Coupler.compute`` (C): axle from each wheel's quaternion, height/normal/soil under it, the
   soil frame Σ2 and all wheels' forces in one call, back in the world frame;
3. the forces and torques are applied at the wheel centres (WORLD_FRAME), the belly's soil pressure
   on the chassis if it touches, and the motor torques (inner PI speed loop or torque/current
   command; libwtim's motor model, ``wtim_motor.h``, at the physics rate);
4. ``stepSimulation``; 5. ``Coupler.after_step``: ruts and digging on the shared height grid,
   then the books (time, path length, dug volume), the one end of every loop that steps physics.

The coupler is libwtim's (``wtim_coupler.h``, ``wtim_gym/csrc/src/wtim_coupler.c``): the soil
forces, the motors, the implicit steps, the belly and the ruts live there; ``_wtim_sim`` binds
it.

A rigid chassis (Husky, UGV) takes a shorter path: its wheels' states come from the base's pose
and velocity and the joint speeds (three reads), its soil forces go on the base lumped (two
writes) with the joint torques (one), and in a DIRECT connection the whole loop of
:meth:`Simulation.step` runs inside PyBullet: ``_wtim_sim`` is also a PyBullet plugin, and one
``executePluginCommand`` issues those Bullet commands through Bullet's C API, with one state
request for the three reads (``Simulation.bullet_loop``; the same commands with the same
doubles, so the motion is bit-identical to the Python loop, which the GUI and articulated
rovers use).

Time step. Bullet holds external forces constant over a step, so the soil model runs once per
step (default ``dt = 1/400 s``; 1/200 s is stable for the shipped Husky and UGV). The motor
torque is made semi-implicit in C (backward Euler on the motor's and the soil's torque slopes
against wheel spin, ``docs/physics.md``), which removes the explicit limit ``2 J / D`` of the PI
loop; ``MotorBank.max_stable_dt`` is still checked for the explicit case and warned about.

Ground contact. Wheels have no Bullet collisions with the ground: the soil forces are the only
wheel–ground forces. The chassis rests on the *deformed* soil through Bekker's plate pressure in C
(``wtim_plate_forces``) at sample points of its collision box, so the belly follows the ruts every
step without refreshing Bullet's heightfield (13–26 ms per refresh at 256², far above a step's
budget). Bullet's heightfield is kept for rendering and is refreshed from the soil state when a
frame is rendered.

Frames: world Σ0 (x forward at yaw 0, y left, z up). Body frame: the base's inertial frame.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from wtim_gym import _wtim_sim
from wtim_gym.sim.bullet_client import connect, disconnect
from wtim_gym.sim.motor import MotorBank
from wtim_gym.sim.portable import lstsq, matmul, norm
from wtim_gym.sim.power import PowerMeter
from wtim_gym.sim.readout import (
    MOTOR_FIELDS,
    Snapshot,
    WheelReadout,
    motor_readout,
    read_snapshot,
)
from wtim_gym.sim.rover_assets import (
    LoadedRover,
    add_reflected_inertia,
    composite_inertia,
    constrained_basis,
    load_rover,
    set_slides,
    set_steering,
    wheel_mobility,
)
from wtim_gym.sim.rover_config import RoverConfig, load_rover_config
from wtim_gym.sim.terrain import Terrain
from wtim_gym.terramechanics import (
    ModelOptions,
    Wheel,
    pack_options,
    pack_soils,
    pack_wheels,
    steady_state,
    wheel_forces,
)
from wtim_gym.validation import check_real

__all__ = ["Simulation", "SimulationError", "WheelReadout", "make_coupler"]

GRAVITY = 9.80665
CONTROL_MODES = ("speed", "torque", "current")
# an articulated suspension's effective wheel masses are recomputed this often [s] (its
# configuration and the wheels' headings change little over it below 0.2 m/s, the speed below
# which they are used; a refresh costs ~0.4 ms for MER)
MASS_REFRESH = 0.05
# the largest physics step validated for the soil coupling [s]: above it the coupling rings on
# soft soil at low speed (in the trap the explicit lateral forces alternate sign each step;
# measured on the Husky, docs/environments.md "Physics time step": on the converged trap of
# 4cb087a the slip controller escapes in 100 % of 24 episodes at dt = 1.25 to 6.25 ms (4.87-4.91
# s) and 0 % at 10 ms; SlopeTraversal's goal is reached in 100 % at 2.5 and 5 ms, 33 % at 10 ms)
SOIL_DT_LIMIT = 0.005


def make_coupler(terrain: Terrain, wheels: Sequence[Wheel], options: ModelOptions,
                 gravity: float) -> _wtim_sim.Coupler:
    """The C coupler of ``wheels`` (in the rover's wheel order) on ``terrain``: its soils and
    soil memory, the height grids and soil map it references in place (the ruts edit them, and
    the coupler reads the edits), and the compaction grid when the memory keeps one.
    ``gravity`` [m/s^2]."""
    return _wtim_sim.Coupler(
        pack_soils(terrain.soils), pack_wheels(wheels), pack_options(options),
        terrain.memory.astuple(), terrain.heights, terrain.heights0, (terrain.x0, terrain.y0),
        (terrain.dx, terrain.dy), terrain.soil_map, gravity=gravity,
        preload=terrain.preload if terrain.memory.compaction else None)


def check_gravity(gravity: float) -> None:
    """Raise ValueError unless ``gravity`` is a real number (not a bool) in (0, 100) m/s²
    (Simulation and the environments' config share this check)."""
    check_real(gravity, "gravity", 0.0, 100.0, "m/s^2", lo_open=True, hi_open=True,
               why=" (Earth 9.80665, Mars 3.721, Moon 1.62)")


def check_slip_sinkage_length(length: float) -> None:
    """Raise ValueError unless ``length`` is a real number (not a bool) in [0, 1000] wheel
    radii."""
    check_real(length, "slip_sinkage_length", 0.0, 1e3, "wheel radii",
               why=" (0: the instantaneous law)")


def _reset_client(client: tuple[Any, int]) -> tuple[Any, int]:
    """An open ``(pybullet, client id)`` with its world emptied (``resetSimulation``: no
    bodies, Bullet's default parameters), for a Simulation to build in."""
    try:
        p, cid = client
        connected = p.isConnected(physicsClientId=cid)
    except (TypeError, ValueError, AttributeError):
        connected = False
    if not connected:
        raise ValueError(f"client = {client!r} is invalid: must be (pybullet, client id) of a "
                         "connected client, e.g. wtim_gym.sim.bullet_client.connect()")
    p.resetSimulation(physicsClientId=cid)
    return p, cid


def _closed_run(n: int) -> None:
    raise RuntimeError("this Simulation is closed")


class SimulationError(RuntimeError):
    """The physics diverged (non-finite state); the simulation must be reset."""


def _diverged(exc: ValueError, motor: bool | None = None) -> SimulationError:
    """The SimulationError for a ValueError of the soil (``motor`` False) or motor (True)
    model; None: one of ``Coupler.rigid_step``, whose ``_wtim_sim.MotorModelError`` or
    ``SoilModelError`` says which and whose message starts "motor: " / "soil: "."""
    text = str(exc)
    if motor is None:
        motor = isinstance(exc, _wtim_sim.MotorModelError)
        text = text.partition(": ")[2] or text
    what = ("motor model rejected the wheel speeds" if motor
            else "soil model rejected the wheel state")
    return SimulationError(f"{what} ({text}); the physics has diverged, reset the simulation")


class _ReadoutBlock:
    """``Simulation.cached_readout()``'s context: the snapshot is shared inside (a class, not
    a generator context manager: that cost ~5 µs of an env step)."""

    __slots__ = ("_sim", "_first")

    def __init__(self, sim: Simulation) -> None:
        self._sim = sim
        self._first: Snapshot | None = None  # the block's snapshot if the caller has it

    def __enter__(self) -> None:
        self._sim._memo_on, self._sim._snap = True, self._first
        self._first = None

    def __exit__(self, *exc: object) -> None:
        self._sim._memo_on, self._sim._snap = False, None


class Simulation:
    """A rover on deformable WTIM soil in its own PyBullet client.

    Args:
        rover: a ``configs/rovers`` name (``"husky"``, ``"mer"``, ``"mer_inch"``, ``"ugv8"``) or
            a RoverConfig.
        terrain: the Terrain (shared, modified in place by the soil memory); default: 20 m of flat
            ``wong_lete_sand``.
        options: WTIM model options (default ModelOptions()).
        dt: physics step [s].
        control: ``"speed"`` (wheel speed commands through each motor's PI loop), ``"torque"``
            (wheel torque commands) or ``"current"`` (motor current commands).
        start: initial (x, y, yaw) [m, m, rad] of the base; wheels are placed on the surface:
            on sloped ground the rover is tilted onto the plane under its footprint (the
            slope's; on rough ground a least-squares plane, :meth:`_ground_plane`), its z axis
            on that plane's normal and its wheels on the plane.
        gui: open PyBullet's GUI instead of DIRECT (with ``client``: whether that client is a
            GUI one, which shows the terrain at once).
        client: ``(pybullet, client id)`` of an open connection
            (:func:`~wtim_gym.sim.bullet_client.connect`) to build in instead of connecting
            a new one (~2 ms): its world is emptied first (``resetSimulation``), and
            :meth:`close` leaves it connected. An environment keeps one for all its episodes.
        belly: model the chassis' soil contact (plate pressure); False lets it pass through.
        gravity: [m/s^2] (9.80665; 3.721 on Mars, 1.62 on the Moon).
        damping_ratio: soil damping along the ground normal as a fraction of critical for each
            wheel's share of the mass on its static soil stiffness (WTIM is quasi-static and
            has none; compaction is strongly dissipative, cf. Chrono SCM's damping term);
            0 disables it.
        slip_sinkage_length: relaxation of the slip in Ding's slip-sinkage exponent
            n = n0 + n1 |s| [wheel radii]: each wheel's |s| there follows the kinematic slip
            over this much travel (rim or centre speed, the larger) instead of instantly, so
            that a wheel at creep speed, whose slip ratio swings with mm/s of chassis motion,
            does not soften its soil by ~10x within one step (default 1 radius, about the
            contact length); 0 is the core's instantaneous law.
        bullet_loop: run the physics steps inside PyBullet (``_wtim_sim`` is also a PyBullet
            plugin: one ``executePluginCommand`` runs a whole :meth:`step` through Bullet's C
            API, ~6 µs per physics step less than a Python call per Bullet command; the same
            commands in the same order, so the motion is bit-identical). None (default):
            wherever it works (a DIRECT connection, a rigid chassis, the PyBullet API version
            it was built for), unless the environment variable ``WTIM_GYM_BULLET_LOOP=0``;
            False: the Python loop; True: ValueError where it does not work.
            :attr:`bullet_loop` says which runs.
    """

    def __init__(self, rover: str | RoverConfig = "husky", terrain: Terrain | None = None, *,
                 options: ModelOptions | None = None, dt: float = 1.0 / 400.0,
                 control: str = "speed", start: Sequence[float] = (0.0, 0.0, 0.0),
                 gui: bool = False, belly: bool = True, gravity: float = GRAVITY,
                 damping_ratio: float = 1.0, slip_sinkage_length: float = 1.0,
                 client: tuple[Any, int] | None = None,
                 bullet_loop: bool | None = None) -> None:
        if not (math.isfinite(dt) and 1e-4 <= dt <= 0.05):
            raise ValueError(f"dt = {dt!r} s is invalid: must be in [1e-4, 0.05]")
        check_slip_sinkage_length(slip_sinkage_length)
        if control not in CONTROL_MODES:
            raise ValueError(f"control = {control!r} is invalid: must be one of {CONTROL_MODES}")
        if not (math.isfinite(damping_ratio) and 0.0 <= damping_ratio <= 10.0):
            raise ValueError(f"damping_ratio = {damping_ratio!r} is invalid: must be in [0, 10]")
        check_gravity(gravity)
        self.cfg: RoverConfig = (rover if isinstance(rover, RoverConfig)
                                 else load_rover_config(rover))
        self.terrain = (terrain if terrain is not None
                        else Terrain.flat("wong_lete_sand", 20.0, 0.05))
        self.options = options or ModelOptions()
        self.dt = float(dt)
        self.control = control
        self.gravity = float(gravity)
        self.belly_enabled = bool(belly)
        if client is None:
            self.p, self.cid = connect(gui)
        else:
            self.p, self.cid = _reset_client(client)
        self._owns_client = client is None
        self._closed = False
        p, cid = self.p, self.cid
        p.setGravity(0.0, 0.0, -self.gravity, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0, physicsClientId=cid)
        # Bullet's heightfield only shows the soil (the rover does not collide with it), and
        # building it (its collision shape and TinyRenderer's visual mesh of the grid) took
        # most of an environment's reset: in DIRECT mode it is built when a frame is first
        # rendered (refresh_heightfield), with the GUI at once
        self._terrain_body: int | None = None
        self.rover: LoadedRover = self._load_rover(start)
        if gui:
            self._build_heightfield()
        self.wheels: tuple[Wheel, ...] = tuple(ws.to_wheel() for ws in self.cfg.wheels)
        self.motors = MotorBank.from_rover_config(self.cfg)
        self.wheel_axle_inertia = add_reflected_inertia(p, self.rover,
                                                        self.motors.reflected_inertia)
        self.power = PowerMeter(len(self.cfg.driven_wheels), self.cfg.mass,
                                self.cfg.avionics_power, self.gravity)
        self._mode = CONTROL_MODES.index(control)
        self._coupler = make_coupler(self.terrain, self.wheels, self.options, self.gravity)
        self._coupler.set_slip_sinkage(float(slip_sinkage_length))
        self._setup_belly()
        self._setup_damping(float(damping_ratio), start)
        # the implicit steps of travel and normal motion (Coupler.drive) need each wheel's
        # effective mass: on a rigid chassis its share M/n; on an articulated suspension (MER's
        # rocker-bogie) a bound from the suspension's mobility, refreshed as it moves
        n_w = len(self.wheels)
        self._articulated = len(self.cfg.passive_joints) > 0
        self._mass_every = max(1, int(round(MASS_REFRESH / self.dt)))
        self._mass_countdown = 0
        self._mobility_basis = (constrained_basis(p, self.rover) if self._articulated
                                else None)
        if not self._articulated:
            self._coupler.set_translation(np.full(n_w, self.cfg.mass / n_w))
        self._wheel_links = [int(j) for j in self.rover.wheel_joints]
        self._driven = [int(j) for j in self.rover.driven_joints]
        self._slides = [int(j) for j in self.rover.slide_joints]
        self._driven_pos = [self._wheel_links.index(j) for j in self._driven]
        self._setup_motors()
        self._lumped = self._can_lump()
        if self._lumped:
            self._setup_rigid()
        self._cmd = np.zeros(len(self._driven))  # changed in place: the step closure holds it
        #: True where the physics steps run inside PyBullet (``bullet_loop``)
        self.bullet_loop: bool = self._attach_bullet_loop(bullet_loop)
        self._lumped_run = self._make_lumped_run()
        # the snapshot shared inside a cached_readout() block (None outside: fresh reads)
        self._memo_on = False
        self._snap: Snapshot | None = None
        self._readout_block = _ReadoutBlock(self)
        self._heightfield_dirty = False
        self._end_state: tuple | None = None  # the state bullet_run's steps left (or None)
        #: mechanical work of the wheelbase slides' servos [J]: the positive part of force x
        #: velocity, summed each physics step; their electrical energy, that / the slides'
        #: ``efficiency``, is in ``power`` (:attr:`slide_energy`)
        self.slide_work = 0.0
        self._slide_efficiency = self.cfg.slides.efficiency if self.cfg.slides else 1.0
        self._slide_energy_due = 0.0  # electrical energy since the last _sync_power [J]
        self._slide_power = 0.0       # the last physics step's electrical power [W]
        # the books (time, dug volume, path) live in the coupler: every loop ends its physics
        # steps with Coupler.after_step
        self._coupler.set_books(0.0, 0.0, 0.0, 0.0, self.base_position())
        self._check_stability()

    # ---------------------------------------------------------------- building
    def _build_heightfield(self) -> None:
        """Build Bullet's heightfield of the terrain's present surface, for rendering only:
        the rover does not collide with it."""
        self._terrain_body = self._make_heightfield()
        self._exclude_heightfield_collisions()
        self._heightfield_dirty = False

    def _make_heightfield(self) -> int:
        """Bullet heightfield body of the terrain's present surface (:meth:`_build_heightfield`)."""
        p, cid, t = self.p, self.cid, self.terrain
        h = t.heights
        self._hf_range = (float(h.min()) - 1.0, float(h.max()) + 1.0)
        data = self._heightfield_data()
        shape = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD, meshScale=[t.dx, t.dy, 1.0], heightfieldData=data,
            numHeightfieldRows=t.nx, numHeightfieldColumns=t.ny, physicsClientId=cid)
        self._hf_shape = shape
        cx = t.x0 + 0.5 * (t.nx - 1) * t.dx
        cy = t.y0 + 0.5 * (t.ny - 1) * t.dy
        body = p.createMultiBody(0, shape, -1, [cx, cy, 0.5 * sum(self._hf_range)],
                                 physicsClientId=cid)
        p.changeVisualShape(body, -1, rgbaColor=[0.76, 0.66, 0.48, 1.0], physicsClientId=cid)
        return body

    def _heightfield_data(self) -> list[float]:
        # Bullet centres the shape on its height range and keeps the original bounding box when
        # updated in place, so two sentinel corner samples pin the range at +-1 m around the
        # terrain (PyBullet's heightfield behaviour, measured; docs/physics.md).
        h = self.terrain.heights.copy()
        lo, hi = self._hf_range
        h[0, 0], h[-1, -1] = lo, hi
        return h.ravel().tolist()

    def _exclude_heightfield_collisions(self) -> None:
        """No collisions between the rover and the heightfield: the soil model carries it."""
        body, cid = self.rover.body, self.cid
        for link in range(-1, self.p.getNumJoints(body, physicsClientId=cid)):
            self.p.setCollisionFilterPair(body, self._terrain_body, link, -1, 0,
                                          physicsClientId=cid)

    @property
    def heightfield_stale(self) -> bool:
        """True if the soil (ruts) changed since Bullet's heightfield was last copied from it
        (:meth:`refresh_heightfield`); the heightfield is only drawn, never collided with."""
        return bool(self._heightfield_dirty)

    def refresh_heightfield(self) -> None:
        """Copy the soil state (ruts) into Bullet's heightfield (for rendering); build it if
        no frame has been rendered yet."""
        if self._terrain_body is None:
            self._build_heightfield()
            return
        t = self.terrain
        self.p.createCollisionShape(
            self.p.GEOM_HEIGHTFIELD, meshScale=[t.dx, t.dy, 1.0],
            heightfieldData=self._heightfield_data(), numHeightfieldRows=t.nx,
            numHeightfieldColumns=t.ny, replaceHeightfieldIndex=self._hf_shape,
            physicsClientId=self.cid)
        self._heightfield_dirty = False

    def _load_rover(self, start: Sequence[float]) -> LoadedRover:
        x, y, yaw = (float(v) for v in start)
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError(f"start = {start!r} must be finite (x, y, yaw)")
        if not self.terrain.contains(x, y, margin=1.0):
            raise ValueError(f"start ({x}, {y}) is not at least 1 m inside the terrain "
                             f"{self.terrain.extent}")
        h, n = self._ground_plane(x, y, yaw)
        quat = self.p.getQuaternionFromEuler([0.0, 0.0, yaw])
        tilted = bool(n[2] < 1.0 - 1e-12)
        if tilted:
            # on sloped ground the rover starts on it, not level: its z axis on the normal of the
            # ground under its footprint (the smallest tilt of the yawed pose); level on a 12 deg
            # slope, MER's front wheels began 12 cm deep and the kick tipped it over at Mars g
            axis = np.cross([0.0, 0.0, 1.0], n)
            tilt = self.p.getQuaternionFromAxisAngle(axis / norm(axis),
                                                     math.acos(float(np.clip(n[2], -1.0, 1.0))))
            quat = self.p.multiplyTransforms([0, 0, 0], tilt, [0, 0, 0], quat)[1]
        rover = load_rover(self.p, self.cfg, None, quat, physics_client_id=self.cid,
                           ground_height=h)
        com, orn = self.p.getBasePositionAndOrientation(rover.body, physicsClientId=self.cid)
        lift = self._start_lift(rover, n, h) if tilted else 0.0
        self.p.resetBasePositionAndOrientation(rover.body, [com[0] + x, com[1] + y, com[2] + lift],
                                               orn, physicsClientId=self.cid)
        return rover

    def _ground_plane(self, x: float, y: float, yaw: float) -> tuple[float, np.ndarray]:
        """The plane a rover about to start at (x, y) heading ``yaw`` stands on: its height at
        (x, y) [m] and its unit normal. Where the terrain at the centre and at the four corners
        of the rover's wheelbase x track rectangle (``geometry`` of the rover file) lies on the
        surface's plane at the centre (to 1e-9 m: level ground, a slope), that plane; otherwise
        (rough ground) the least-squares plane through those five points, raised to the surface
        at the centre where that is higher (so the chassis never starts in the ground: over
        grooves or holes under its wheels the rover starts above them)."""
        h0, n0 = self.terrain.height(x, y)
        half_l = 0.5 * float(self.cfg.geometry.get("wheelbase", 0.0))
        half_w = 0.5 * float(self.cfg.geometry.get("track", 0.0))
        if not (half_l > 0.0 and half_w > 0.0):
            return float(h0[0]), n0[0]
        c, s = math.cos(yaw), math.sin(yaw)
        u = np.array([0.0, half_l, half_l, -half_l, -half_l])
        v = np.array([0.0, half_w, -half_w, half_w, -half_w])
        px, py = x + c * u - s * v, y + s * u + c * v
        z, _ = self.terrain.height(px, py)
        nc = n0[0]
        on_plane = h0[0] - (nc[0] * (px - x) + nc[1] * (py - y)) / nc[2]
        if np.all(np.abs(z - on_plane) <= 1e-9):
            return float(h0[0]), nc
        A = np.column_stack([np.ones(5), px - x, py - y])
        a, bx, by = lstsq(A, z)
        n = np.array([-bx, -by, 1.0])
        return max(float(a), float(h0[0])), n / norm(n)

    def _start_lift(self, rover: LoadedRover, normal: np.ndarray, height: float) -> float:
        """How far [m] to raise a tilted rover (centred at the origin) so that its wheels stand
        on the start plane (:meth:`_ground_plane`: through ``height`` at the centre, with
        ``normal``): each wheel's bottom is its centre less its radius along the normal. The
        plane, not the terrain under each wheel, so a rover started over grooves or holes
        starts above them, as on level ground."""
        states = self.p.getLinkStates(rover.body, [int(j) for j in rover.wheel_joints],
                                      computeForwardKinematics=1, physicsClientId=self.cid)
        bottoms = np.array([np.asarray(s[4]) - w.radius * normal
                            for s, w in zip(states, self.cfg.wheels, strict=True)])
        plane = height - (normal[0] * bottoms[:, 0] + normal[1] * bottoms[:, 1]) / normal[2]
        return float(np.max(plane - bottoms[:, 2]))

    def _can_lump(self) -> bool:
        """Whether the wheels' soil forces may go on the base as one force and torque (see
        ``Coupler.drive``'s lumped mode): a rigid chassis (no suspension, steering or geared
        rotor links) whose every wheel is driven, hangs on a revolute joint of the base about
        its link's y axis, and has its centre of mass on that axis."""
        p, cid, body, rv = self.p, self.cid, self.rover.body, self.rover
        if (len(rv.passive_joints) or len(rv.steer_joints) or len(rv.rotor_joints)
                or len(rv.slide_joints)):
            return False
        if sorted(self._driven) != sorted(self._wheel_links):
            return False
        for j in self._wheel_links:
            info = p.getJointInfo(body, j, physicsClientId=cid)
            if info[2] != p.JOINT_REVOLUTE or info[16] != -1:
                return False
            if max(abs(info[13][0]), abs(info[13][1] - 1.0), abs(info[13][2])) > 1e-9:
                return False
            com_local = p.getDynamicsInfo(body, j, physicsClientId=cid)[3]
            if math.hypot(com_local[0], com_local[2]) > 1e-9:
                return False
        return True

    def _setup_rigid(self) -> None:
        """The wheels' centres and axles in the base's inertial frame, for
        ``Coupler.compute_rigid`` (a rigid chassis: both are fixed there, whatever the wheels'
        joint angles)."""
        p, cid, body = self.p, self.cid, self.rover.body
        bpos, born = p.getBasePositionAndOrientation(body, physicsClientId=cid)
        Rb = np.array(p.getMatrixFromQuaternion(born)).reshape(3, 3)
        offsets, axles = [], []
        for s in p.getLinkStates(body, self._wheel_links, computeForwardKinematics=1,
                                 physicsClientId=cid):
            Rl = np.array(p.getMatrixFromQuaternion(s[1])).reshape(3, 3)
            offsets.append(matmul(Rb.T, np.asarray(s[0]) - np.asarray(bpos)))
            axles.append(matmul(Rb.T, Rl[:, 1]))  # the joint axis is the link's y (_can_lump)
        self._coupler.set_rigid(np.array(offsets), np.array(axles),
                                np.array([self._driven.index(j) for j in self._wheel_links]))

    def _setup_belly(self) -> None:
        """Sample points on the chassis collision box (bottom grid and all corners)."""
        p, cid, body = self.p, self.cid, self.rover.body
        shapes = p.getCollisionShapeData(body, -1, physicsClientId=cid)
        boxes = [s for s in shapes if s[2] == p.GEOM_BOX]
        if not boxes or not self.belly_enabled:
            self._coupler.set_belly(np.zeros((0, 3)), np.zeros(0), 1.0, 0.0)
            return
        box = boxes[0]
        half = 0.5 * np.asarray(box[3], dtype=float)
        centre = np.asarray(box[5], dtype=float)   # in the base's inertial frame
        nx, ny = 5, 3
        xs = np.linspace(-half[0], half[0], nx)
        ys = np.linspace(-half[1], half[1], ny)
        bottom = np.array([[x, y, -half[2]] for x in xs for y in ys]) + centre
        corners = np.array([[sx * half[0], sy * half[1], half[2]]
                            for sx in (-1, 1) for sy in (-1, 1)]) + centre
        pts = np.vstack([bottom, corners])
        area_bottom = 4 * half[0] * half[1] / len(bottom)
        areas = np.r_[np.full(len(bottom), area_bottom), np.full(len(corners), area_bottom)]
        # damping: critical for the whole rover on the plate's linear stiffness K A (n = 1)
        soil = self.terrain.soils[0]
        width = 2.0 * half[1]
        area = 4.0 * half[0] * half[1]
        k_lin = max(soil.kc / width + soil.kphi, 1e3) * area
        damping = 2.0 * math.sqrt(k_lin * self.cfg.mass) / area
        # the soil's shear under the belly is a state (an elastic-plastic spring of stiffness
        # (c + p tan phi) A / K), stepped implicitly with the whole rover as one rigid body
        # (wtim_plate_forces_implicit). The stateless friction regularised below 1 cm/s let a
        # high-centred rover creep out at 1 cm/s x push / bound, and held constant over a step
        # it was a damper that rang a sunken Husky at 5 ms: the trap's escape time depended on
        # both. Shear damper: critical for the rover on that spring with its whole weight on it.
        weight = self.cfg.mass * self.gravity
        k_shear = (soil.c * area + weight * math.tan(soil.phi)) / max(soil.K, 1e-4)
        shear_time = 2.0 * math.sqrt(self.cfg.mass / max(k_shear, 1e-9))
        inertia = composite_inertia(p, body, physics_client_id=cid)
        self._coupler.set_belly(pts, areas, width, damping, inertia, min(shear_time, 10.0))

    def _setup_motors(self) -> None:
        """The motor model is libwtim's (``MotorModel``, stepped by ``Coupler.drive``), with
        MotorBank's validated parameters and each wheel's axle inertia (semi-implicit step)."""
        m = self.motors
        model = _wtim_sim.MotorModel(m.wtim_params(self.wheel_axle_inertia))
        self._coupler.set_motors(model, self._driven_pos)
        self._motor_state = np.zeros((m.n, len(MOTOR_FIELDS)))
        self._path_z0: float | None = None  # the base's height when the path was restarted [m]

    def _setup_damping(self, ratio: float, start: Sequence[float]) -> None:
        """Critical-fraction soil damping per wheel from its static stiffness dFz/dhf."""
        n = len(self.wheels)
        soil = self.terrain.soil_at(float(start[0]), float(start[1]))
        load = self.cfg.mass * self.gravity / n
        coef = np.zeros(n)
        ref = np.full(n, 1e-3)
        for i, w in enumerate(self.wheels):
            try:
                h = steady_state(soil, w, load, 0.0, options=self.options).sinkage
            except ValueError:
                continue
            dh = 0.05 * h
            f = [wheel_forces(soil, w, hh, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                              options=self.options).force[2] for hh in (h - dh, h + dh)]
            k = max((f[1] - f[0]) / (2 * dh), 0.0)
            coef[i] = 2.0 * ratio * math.sqrt(k * self.cfg.mass / n)
            ref[i] = h
        self._coupler.set_damping(coef, ref)
        self.soil_damping = coef

    def _check_stability(self) -> None:
        """Warn about a step beyond what the coupling resolves: above ``SOIL_DT_LIMIT`` (where
        the soil coupling rings), or far beyond the motor loop's explicit limit (the motor
        coupling is semi-implicit, so ``MotorBank.max_stable_dt`` no longer bounds dt, but
        there the linearisation of one step is poor)."""
        if self.dt > SOIL_DT_LIMIT * (1.0 + 1e-9):
            warnings.warn(f"dt = {self.dt:g} s is above {SOIL_DT_LIMIT:g} s, the largest step "
                          "validated for the soil coupling: it rings on soft soil at low speed "
                          "(see docs/environments.md, 'Physics time step')", RuntimeWarning,
                          stacklevel=3)
        limit = float(np.min(self.motors.max_stable_dt(self.wheel_axle_inertia)))
        if self.control == "speed" and self.dt > 4.0 * limit:
            warnings.warn(f"dt = {self.dt:g} s is more than 4x the motor loop's explicit stability "
                          f"limit {limit:g} s for rover {self.cfg.name!r}; the semi-implicit "
                          "coupling keeps it stable but the loop's response is poorly resolved",
                          RuntimeWarning, stacklevel=3)

    # ---------------------------------------------------------------- commands
    def set_wheel_commands(self, command: Sequence[float] | np.ndarray) -> None:
        """Per driven wheel: speed [rad/s], torque [N m] or current [A], by ``control`` mode."""
        c = np.asarray(command, dtype=np.float64)
        if c.shape != self._cmd.shape:
            raise ValueError(f"command must have shape {self._cmd.shape} (driven wheels), got "
                             f"{c.shape}")
        if not all(map(math.isfinite, c.tolist())):
            raise ValueError(f"command must be finite, got {c.tolist()}")
        self._cmd[...] = c

    def set_steering(self, angles: Sequence[float] | np.ndarray) -> None:
        """Steering angles [rad] of the steerable wheels (position-controlled actuators)."""
        a = np.asarray(angles, dtype=np.float64)
        n = len(self.rover.steer_joints)
        if a.shape not in ((n,), ()):
            raise ValueError(f"angles must have shape ({n},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"steering angles must be finite, got {a.tolist()}")
        if n:
            set_steering(self.p, self.rover, a)

    def set_slides(self, positions: Sequence[float] | np.ndarray,
                   rate: float | None = None) -> None:
        """Targets [m] of the wheelbase slides (``cfg.slides``, position-controlled prismatic
        actuators; ``rover="mer_inch"``), reached at most at ``rate`` [m/s] (default and cap:
        the config's ``max_rate``)."""
        if not self._slides:
            raise ValueError(f"rover {self.cfg.name!r} has no wheelbase slides")
        set_slides(self.p, self.rover, positions, rate)  # checks shape, values and rate

    @property
    def slide_energy(self) -> float:
        """Electrical energy of the wheelbase slides [J] since :meth:`reset_meters`: their
        positive mechanical work (:attr:`slide_work`) / ``cfg.slides.efficiency`` (a
        self-locking lead screw holds a load for free), part of ``power``'s propulsion energy
        (0 for a rover without slides)."""
        return self.power.actuator_energy

    def slide_positions(self) -> np.ndarray:
        """Positions [m] of the wheelbase slides (``cfg.slides.joints`` order; empty for a rover
        without slides)."""
        if not self._slides:
            return np.zeros(0)
        js = self.p.getJointStates(self.rover.body, self._slides, physicsClientId=self.cid)
        return np.array([s[0] for s in js])

    # ---------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of ``dt`` with the current commands."""
        if self._path_z0 is None:
            self._path_z0 = self._coupler.books()[4][2]
        self._snap = None
        if self._lumped:
            self._lumped_run(int(n))
        else:
            for _ in range(int(n)):
                self._physics_step()
        self._sync_power()

    def step_and_snapshot(self, n: int = 1) -> Snapshot:
        """:meth:`step` ``n``, then the :meth:`snapshot` of the state it left. With
        :attr:`bullet_loop` the state is read inside PyBullet at the end of the same call (one
        request instead of three Python reads; the same values); otherwise it is read as
        :meth:`snapshot` reads it."""
        self._end_state = None
        self.step(n)
        state, self._end_state = self._end_state, None
        if state is None:
            return self.snapshot()
        snap = read_snapshot(self.p, self.cid, self.rover.body, self._driven, self._coupler,
                             len(self._wheel_links), self._slides, state)
        if self._memo_on:
            self._snap = snap
        return snap

    def reset_meters(self) -> None:
        """Restart the energy and odometry counters from the present state: the PowerMeter and
        :attr:`slide_work` are zeroed and the path length and climb are measured from the
        present pose (e.g. after an environment has settled the rover into its start pose)."""
        self.power.reset()
        self.slide_work = 0.0
        self._slide_energy_due = 0.0
        dug, _, _, t, _ = self._coupler.books()
        last = self.base_position()
        self._coupler.set_books(dug, 0.0, 0.0, t, last)
        self._path_z0 = last[2]

    def drive_problem(self, z0: float, edge_margin: float | None = None) -> str | None:
        """Why a drive looks unphysical, or None if it does not: a non-finite state, tilted over
        by more than 60°, the base height moved by more than 0.5 m from ``z0`` [m], a speed
        beyond 3× the rover's nominal one, or (with ``edge_margin`` [m]) off the terrain."""
        pos = np.asarray(self.base_position())
        lin, _ = self.base_velocity()
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(lin))):
            return "non-finite state"
        if self.is_upside_down(math.radians(60.0)):
            return "tipped over"
        if abs(pos[2] - z0) > 0.5:
            return f"base height moved by {pos[2] - z0:+.2f} m"
        nominal = self.cfg.nominal_speed
        if norm(lin) > 3.0 * max(nominal, 0.1):
            return f"speed {norm(lin):.2f} m/s >> nominal {nominal} m/s"
        if edge_margin is not None and self.off_terrain(edge_margin):
            return "drove off the terrain"
        return None

    def _sync_power(self) -> None:
        """Move the motor energies integrated in C (every physics step) into the PowerMeter."""
        dug, path, path_t, t, last = self._coupler.books()
        if path_t <= 0.0:
            return
        # the energies since the last sync and the last power, as lists (Coupler.motor_sync:
        # the scalar arithmetic this did in Python, without its per-call costs)
        drawn, returned, power = self._coupler.motor_sync()
        z = last[2]
        slides = (self._slide_energy_due, self._slide_power) if self._slides else None
        self.power.add_energy_floats(drawn, returned, path_t, path, z - self._path_z0, power,
                                     slides)
        self._slide_energy_due = 0.0
        self._coupler.set_books(dug, 0.0, 0.0, t, last)
        self._path_z0 = z

    def _physics_step_lumped(self) -> None:
        """:meth:`_physics_step` for a rigid chassis: the wheels' soil forces go on the base as
        one force and torque, their axle torques into the joint torques (``Coupler.drive``'s
        lumped mode; the same motion with 3 Bullet calls instead of 2n + 1)."""
        self._lumped_run(1)

    def _bullet_loop_unavailable(self) -> str | None:
        """Why the physics steps cannot run inside PyBullet here, or None."""
        p = self.p
        if not self._lumped:
            return "only a rigid chassis with a motor on every wheel steps inside PyBullet"
        if sys.platform == "win32":
            return "Bullet's C API is not resolved on Windows"
        if p.getConnectionInfo(physicsClientId=self.cid)["connectionMethod"] != p.DIRECT:
            return "only a DIRECT connection runs the plugin in this process"
        if p.getAPIVersion() != _wtim_sim.BULLET_API_VERSION:
            return (f"pybullet's API version {p.getAPIVersion()} is not the one the plugin was "
                    f"built for ({_wtim_sim.BULLET_API_VERSION})")
        return None

    def _attach_bullet_loop(self, want: bool | None) -> bool:
        """Load ``_wtim_sim`` as a PyBullet plugin on this client and attach the coupler to it
        (``bullet_loop``); returns whether the physics steps run inside PyBullet."""
        if want is False or (want is None and os.environ.get("WTIM_GYM_BULLET_LOOP") == "0"):
            return False
        why = self._bullet_loop_unavailable()
        if why is None:
            p, cid, body = self.p, self.cid, self.rover.body
            plugin = p.loadPlugin(_wtim_sim.__file__, "_wtim_gym", physicsClientId=cid)
            if plugin < 0:
                why = "pybullet could not load the plugin"
            else:
                joints = [p.getJointInfo(body, j, physicsClientId=cid) for j in self._driven]
                execute = functools.partial(p.executePluginCommand, plugin,
                                            physicsClientId=cid)
                try:
                    self._coupler.bullet_attach(p.__file__, body, [j[4] for j in joints],
                                                p.WORLD_FRAME, p.TORQUE_CONTROL, execute)
                except ValueError as exc:
                    why = str(exc)
        if why is not None and want:
            raise ValueError(f"bullet_loop=True is not possible here: {why}")
        return why is None

    def _make_lumped_run(self) -> Callable[[int], None]:
        """``run(n)``: n lumped physics steps, as a closure over the bound Bullet and coupler
        calls (attribute lookups, keyword parsing and calls cost ~20 % of a Husky step as
        methods): the soil and motor models in one call (``Coupler.rigid_step``), the step's
        end in another (``Coupler.after_step``: the ruts and the books). The wheels' states
        come from the base's pose and velocity and the joint speeds (``Coupler.compute_rigid``),
        not from ``getLinkStates``' forward kinematics: 4 Bullet reads instead of 4 + n link
        states, the same states to round-off. With :attr:`bullet_loop` the same steps run
        inside PyBullet (:meth:`_make_bullet_run`)."""
        if self.bullet_loop:
            return self._make_bullet_run()
        p, cid, body, coupler = self.p, self.cid, self.rover.body, self._coupler
        get_base, get_vel, get_joints = (p.getBasePositionAndOrientation, p.getBaseVelocity,
                                         p.getJointStates)
        apply_f, apply_t = p.applyExternalForce, p.applyExternalTorque
        set_joints, step_sim = p.setJointMotorControlArray, p.stepSimulation
        soil_and_motors, after_step = coupler.rigid_step, coupler.after_step
        driven, cmd, mode, dt = self._driven, self._cmd, self._mode, self.dt
        wf, torque_control = p.WORLD_FRAME, p.TORQUE_CONTROL

        def run(n: int) -> None:
            belly_on = self.belly_enabled
            done = 0
            try:
                for _ in range(n):
                    base_pos, base_orn = get_base(body, cid)
                    lin, ang = get_vel(body, cid)
                    joints = get_joints(body, driven, cid)
                    try:  # compute_rigid, the belly if near, drive's lumped mode: one C call
                        tau, force, torque = soil_and_motors(base_pos, base_orn, lin, ang, joints,
                                                             cmd, mode, dt, belly_on)
                    except ValueError as exc:
                        raise _diverged(exc) from None
                    apply_f(body, -1, force, base_pos, wf, cid)
                    apply_t(body, -1, torque, wf, cid)
                    set_joints(body, driven, torque_control, forces=tau, physicsClientId=cid)
                    step_sim(cid)
                    after_step(dt, base_pos)
                    done += 1
            finally:  # the steps done count, also when one failed
                if done:  # a step ran (stepped the ruts)
                    self._heightfield_dirty = True

        return run

    @contextlib.contextmanager
    def coupler_wrapped(self, wrap: Callable[[Any], Any]) -> Iterator[Any]:
        """For benchmarks and profiling: inside the block, the physics steps call the soil
        and motor models through ``wrap(coupler)`` instead of the C coupler itself, in the
        Python step loop (also where :attr:`bullet_loop` is True, since calls inside PyBullet
        cannot be wrapped). The wrapper must forward every coupler method it is asked for
        (e.g. timing each call: ``benchmarks/bench_sim.py``); it is yielded. The coupler and
        the loop are restored when the block ends, also on an error. Raises RuntimeError on a
        closed simulation (and one closed inside the block stays closed).
        """
        if self._closed:
            raise RuntimeError("this Simulation is closed")
        inner, loop = self._coupler, self.bullet_loop
        wrapper = wrap(inner)
        self._coupler, self.bullet_loop = wrapper, False
        try:
            self._lumped_run = self._make_lumped_run()  # the step closure binds the coupler
            yield wrapper
        finally:
            self._coupler, self.bullet_loop = inner, loop
            self._lumped_run = _closed_run if self._closed else self._make_lumped_run()

    def _make_bullet_run(self) -> Callable[[int], None]:
        """``run(n)`` of :meth:`_make_lumped_run` with the n physics steps inside PyBullet
        (``Coupler.bullet_run``): the same calls in C, ending each step with the same
        ``after_step``; the state the steps left is kept for :meth:`step_and_snapshot`."""
        bullet_run, cmd, mode, dt = self._coupler.bullet_run, self._cmd, self._mode, self.dt

        def run(n: int) -> None:
            t0 = self.time
            self._end_state, error = bullet_run(n, cmd, mode, dt, self.belly_enabled)
            if self.time != t0:  # a step ran (stepped the ruts)
                self._heightfield_dirty = True
            if isinstance(error, ValueError):
                raise _diverged(error) from None
            if error is not None:
                raise error

        return run

    def wheel_mobility(self) -> np.ndarray:
        """Mobility W = G M^-1 G^T (5n, 5n) of the wheels' rates at the present configuration,
        for ``Coupler.set_mobility``: rows 5 i .. 5 i + 4 of wheel i are its centre's velocity
        along its heading x2 and along the ground normal [m/s], its spin about the axle and its
        joint speed [rad/s], and the lateral velocity of its rim's bottom [m/s] (see
        :func:`~wtim_gym.sim.rover_assets.wheel_mobility`)."""
        basis = self._mobility_basis or constrained_basis(self.p, self.rover)
        states = self.p.getLinkStates(self.rover.body, self._wheel_links,
                                      computeForwardKinematics=1, physicsClientId=self.cid)
        pos = np.array([s[0] for s in states])
        axle = np.array([np.array(self.p.getMatrixFromQuaternion(s[1])).reshape(3, 3)[:, 1]
                         for s in states])
        _, normal = self.terrain.height(pos[:, 0], pos[:, 1])
        normal = np.asarray(normal, dtype=float).reshape(-1, 3)
        x2 = np.cross(axle, normal)
        x2 /= np.maximum(norm(x2, axis=1, keepdims=True), 1e-12)
        y2 = np.cross(normal, x2)
        return wheel_mobility(self.p, self.rover, basis, np.stack([x2, normal, y2], axis=1),
                              axle, np.array([w.radius for w in self.wheels]))

    def _physics_step(self) -> None:
        p, cid, body, coupler = self.p, self.cid, self.rover.body, self._coupler
        if self._articulated:
            self._mass_countdown -= 1
            if self._mass_countdown <= 0:
                coupler.set_mobility(self.wheel_mobility())
                self._mass_countdown = self._mass_every
        states = p.getLinkStates(body, self._wheel_links, computeLinkVelocity=1,
                                 computeForwardKinematics=1, physicsClientId=cid)
        wf = p.WORLD_FRAME
        apply_f, apply_t = p.applyExternalForce, p.applyExternalTorque
        base_pos, base_orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
        try:  # the soil model: the wheels (forces come back from drive()) and the belly
            pos, _, _ = coupler.compute(states)
            bpts, bforces = (), ()
            if self.belly_enabled and coupler.belly_near(base_pos, base_orn):
                lin, ang = p.getBaseVelocity(body, physicsClientId=cid)
                bpts, bforces = coupler.belly(base_pos, base_orn, lin, ang, True, self.dt)
        except ValueError as exc:
            raise _diverged(exc, motor=False) from None
        for pt, f in zip(bpts, bforces, strict=True):
            apply_f(body, -1, f, pt, wf, physicsClientId=cid)
        js = p.getJointStates(body, self._driven, physicsClientId=cid)
        try:
            # the soil forces with the coupled implicit step's corrections
            tau, force, torque = coupler.drive(js, self._cmd, self._mode, self.dt)
        except ValueError as exc:
            raise _diverged(exc, motor=True) from None
        for link, f, pt, t in zip(self._wheel_links, force, pos, torque, strict=True):
            apply_f(body, link, f, pt, wf, physicsClientId=cid)
            apply_t(body, link, t, wf, physicsClientId=cid)
        p.setJointMotorControlArray(body, self._driven, p.TORQUE_CONTROL, forces=tau,
                                    physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
        if self._slides:
            electric = 0.0
            for s in p.getJointStates(body, self._slides, physicsClientId=cid):
                w = s[3] * s[1]  # the servo's force [N] x speed [m/s]
                if w > 0.0:
                    self.slide_work += w * self.dt
                    electric += w / self._slide_efficiency
            self._slide_power = electric
            self._slide_energy_due += electric * self.dt
        self._after_step(base_pos)

    def _after_step(self, base_pos: Sequence[float]) -> None:
        """The end of a physics step (``Coupler.after_step``, the one every loop calls): ruts
        and digging, then the books (dug volume, path length from the base's position before
        the step [m], time)."""
        self._coupler.after_step(self.dt, base_pos)
        self._heightfield_dirty = True

    @property
    def time(self) -> float:
        """Simulated time [s]: the physics steps run so far × ``dt``."""
        return self._coupler.books()[3]

    @property
    def dug_volume(self) -> float:
        """Soil volume the wheels have excavated [m^3] (digging under slipping wheels)."""
        return self._coupler.books()[0]

    # ---------------------------------------------------------------- readout
    def snapshot(self) -> Snapshot:
        """The rover's state after the last physics step, read from Bullet once
        (:class:`~wtim_gym.sim.readout.Snapshot`). Inside a :meth:`cached_readout` block it is
        read once and shared by every readout method until the next :meth:`step`."""
        snap = self._snap
        if snap is None:
            snap = read_snapshot(self.p, self.cid, self.rover.body, self._driven, self._coupler,
                                 len(self._wheel_links), self._slides)
            if self._memo_on:
                self._snap = snap
        return snap

    def cached_readout(self, snapshot: Snapshot | None = None) -> _ReadoutBlock:
        """A block (``with sim.cached_readout(): ...``) in which the readout methods share one
        :meth:`snapshot` (an environment step reads the pose several times). Nothing may change
        the rover's state inside the block except :meth:`step` (which drops the snapshot).
        ``snapshot``: the present state's, if the caller has it (:meth:`step_and_snapshot`'s):
        the block serves it instead of reading."""
        self._readout_block._first = snapshot
        return self._readout_block

    def base_position(self) -> tuple[float, float, float]:
        """Base centre of mass in the world [m]."""
        if self._memo_on:
            return self.snapshot().position
        return self.p.getBasePositionAndOrientation(self.rover.body, physicsClientId=self.cid)[0]

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) [m], quaternion (4,) x y z w) of the base's inertial frame."""
        if self._memo_on:
            snap = self.snapshot()
            pos, orn = snap.position, snap.orientation
        else:
            pos, orn = self.p.getBasePositionAndOrientation(self.rover.body,
                                                            physicsClientId=self.cid)
        return np.array(pos), np.array(orn)

    def base_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """(linear (3,) [m/s], angular (3,) [rad/s]) velocity of the base, world frame."""
        if self._memo_on:
            snap = self.snapshot()
            lin, ang = snap.linear_velocity, snap.angular_velocity
        else:
            lin, ang = self.p.getBaseVelocity(self.rover.body, physicsClientId=self.cid)
        return np.array(lin), np.array(ang)

    def base_rotation(self) -> np.ndarray:
        """3x3 rotation matrix body -> world."""
        return self.snapshot().rotation

    def body_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Base linear and angular velocity in the body frame."""
        snap = self.snapshot()
        return np.array(snap.body_linear_velocity), np.array(snap.body_angular_velocity)

    def roll_pitch_yaw(self) -> np.ndarray:
        """(roll, pitch, yaw) of the base [rad] (Bullet's x-y-z Euler angles)."""
        return np.array(self.snapshot().rpy)

    def wheel_positions(self) -> np.ndarray:
        """(n_wheels, 3) world positions [m] of the wheel centres (each wheel link's centre of
        mass, which is its axle centre), in the rover's wheel order (``RoverConfig.wheels``)."""
        states = self.p.getLinkStates(self.rover.body, self._wheel_links,
                                      computeForwardKinematics=1, physicsClientId=self.cid)
        return np.array([st[0] for st in states], dtype=float)

    def wheel_speeds(self) -> np.ndarray:
        """Driven wheels' joint speeds [rad/s]."""
        return self.snapshot().wheel_speeds.copy()

    def motor_readout(self) -> dict[str, np.ndarray]:
        """Last physics step's motor quantities per driven wheel: torque [N m], current [A],
        voltage [V], power [W], motor speed [rad/s], saturated (bool)."""
        if self._memo_on:  # every caller in the block gets views of the same fresh array
            return self.snapshot().motor_readout()
        ms = np.empty_like(self._motor_state)  # fresh: the entries are views of it
        self._coupler.motor_state(ms)
        return motor_readout(ms)

    def wheels_readout(self) -> WheelReadout:
        """Soil quantities per wheel from the last physics step."""
        if self._memo_on:
            return self.snapshot().wheels()
        r = np.empty((len(self._wheel_links), 16))  # fresh: the fields are views of it
        self._coupler.results(r)
        return WheelReadout.from_results(r)

    def is_upside_down(self, limit: float = math.radians(90.0)) -> bool:
        """Tilt of the body z axis from world up beyond ``limit`` [rad] (tipped over)."""
        return float(self.base_rotation()[2, 2]) < math.cos(limit)

    def off_terrain(self, margin: float = 0.5) -> bool:
        """The base is within ``margin`` [m] of the grid edge or beyond (heights are clamped
        to the border there, so the soil continues as the edge's surface)."""
        x, y, _ = self.base_position()
        return not self.terrain.contains(x, y, margin)

    # ---------------------------------------------------------------- rendering
    def render(self, width: int = 320, height: int = 240, distance: float = 3.0,
               yaw: float = 45.0, pitch: float = -25.0) -> np.ndarray:
        """An RGB frame (height, width, 3) uint8 from a camera following the rover."""
        if self._heightfield_dirty or self._terrain_body is None:
            self.refresh_heightfield()
        p, cid = self.p, self.cid
        target = self.base_position()
        view = p.computeViewMatrixFromYawPitchRoll(target, distance, yaw, pitch, 0.0, 2,
                                                   physicsClientId=cid)
        proj = p.computeProjectionMatrixFOV(60.0, width / height, 0.05, 100.0,
                                            physicsClientId=cid)
        img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                               physicsClientId=cid)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()

    # ---------------------------------------------------------------- lifetime
    def close(self) -> None:
        """Disconnect the Bullet client, or for a borrowed one (``client``) leave it to its
        owner, whose next Simulation resets its world; either way this one is unusable."""
        if not self._closed:
            if self._owns_client:
                disconnect(self.p, self.cid)
            else:  # later calls must not reach the client's next world: client id -1,
                self.cid = -1  # which Bullet rejects ("Not connected to physics server")
                self._lumped_run = _closed_run
            self._closed = True

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
