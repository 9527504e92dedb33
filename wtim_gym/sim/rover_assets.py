"""Load a shipped rover into a PyBullet client and wire up its joints.

Building blocks for the soil coupling (which owns the client and the stepping): loading the URDF
with the file's inertia, name -> index maps in the config's wheel order, releasing PyBullet's
default joint velocity motors, position-controlled steering, and the rocker differential.

The ``p`` argument is the ``pybullet`` module (then pass ``physics_client_id``) or a
``pybullet_utils.bullet_client.BulletClient`` (then leave it None). Nothing here imports pybullet.

Rocker differential
-------------------
MER's differential bar over the body makes the body pitch the mean of the two rockers' pitches,
i.e. the rocker angles *relative to the body* stay opposite. It is modelled by a ``JOINT_GEAR``
constraint between the two rocker joints (both axes +y): Bullet's multibody gear constraint
enforces ``qdot_a + ratio * qdot_b = 0`` on the joint velocities and, with ``erp > 0``, drives
``q_a + ratio * q_b`` back to 0 against drift, so ``ratio = +1`` keeps ``q_left = -q_right``. When
one side's front wheel is lifted by h, that rocker turns by about +a, the other by -a, and the body
pitches by half the angle a single rocker would have turned. (The real bar also has a small
linkage nonlinearity, neglected.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wtim_gym.assets import rover_urdf
from wtim_gym.sim.portable import matmul, solve
from wtim_gym.sim.rover_config import RoverConfig, load_rover_config

__all__ = [
    "LoadedRover",
    "add_differential",
    "add_reflected_inertia",
    "add_rotor_gears",
    "composite_inertia",
    "constrained_basis",
    "joint_maps",
    "load_rover",
    "release_joint_motors",
    "set_slides",
    "set_steering",
    "total_mass",
    "wheel_mobility",
]


def _kw(physics_client_id: int | None) -> dict[str, Any]:
    return {} if physics_client_id is None else {"physicsClientId": physics_client_id}


@dataclass
class LoadedRover:
    """A rover body in a PyBullet client.

    Attributes:
        body: PyBullet body id.
        cfg: its RoverConfig.
        joint_index / link_index: URDF name -> PyBullet index (the base link is -1).
        wheel_joints: wheel joint indices in ``cfg.wheels`` order (= the wheel link indices).
        driven_joints: wheel joint indices of the driven wheels (the MotorBank's order).
        steer_joints: steering joint indices in ``cfg.steerable_wheels`` order.
        passive_joints: suspension joint indices.
        differential: constraint id of the rocker differential, or None.
        physics_client_id: the client id passed at load (None for a BulletClient).
        rotor_joints: per driven wheel, the joint index of its geared rotor link (empty when
            the config has no ``rotors``: the reflected inertia then goes on the wheel link).
        rotor_constraints: the JOINT_GEAR constraint ids tying each rotor to its wheel.
        slide_joints: the wheelbase actuators' prismatic joint indices (``cfg.slides``), held
            by position control like the steering.
    """

    body: int
    cfg: RoverConfig
    joint_index: dict[str, int]
    link_index: dict[str, int]
    wheel_joints: np.ndarray
    driven_joints: np.ndarray
    steer_joints: np.ndarray
    passive_joints: np.ndarray
    differential: int | None
    physics_client_id: int | None = None
    rotor_joints: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    rotor_constraints: tuple[int, ...] = ()
    slide_joints: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def joint_maps(p, body: int, physics_client_id: int | None = None
               ) -> tuple[dict[str, int], dict[str, int]]:
    """(joint name -> index, link name -> index) of a body; the base link maps to -1."""
    kw = _kw(physics_client_id)
    joints: dict[str, int] = {}
    links: dict[str, int] = {p.getBodyInfo(body, **kw)[0].decode(): -1}
    for j in range(p.getNumJoints(body, **kw)):
        info = p.getJointInfo(body, j, **kw)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    return joints, links


def total_mass(p, body: int, physics_client_id: int | None = None) -> float:
    """Sum of the masses of all links of a body [kg]."""
    kw = _kw(physics_client_id)
    return sum(p.getDynamicsInfo(body, j, **kw)[0]
               for j in range(-1, p.getNumJoints(body, **kw)))


def composite_inertia(p, body: int, physics_client_id: int | None = None) -> np.ndarray:
    """The whole body's spatial inertia (6, 6) as one rigid body in its present configuration,
    about the base's centre of mass and in the base's inertial frame.

    Blocks ``[[m I, -m [c]x], [m [c]x, I_o]]``: m the total mass [kg], c the centre of mass of
    all links from the base's [m], I_o the rotational inertia about the base's centre of mass
    [kg m^2] (each link's inertia tensor from its inertial frame, moved by the parallel-axis
    theorem), ``[c]x`` the cross-product matrix. This is the mass matrix of the twist (velocity of
    the base's centre of mass, angular velocity) with the joints locked.
    """
    kw = _kw(physics_client_id)
    bpos, born = p.getBasePositionAndOrientation(body, **kw)
    Rb = np.array(p.getMatrixFromQuaternion(born)).reshape(3, 3)
    frames = [(np.asarray(bpos, dtype=float), Rb)]
    links = list(range(p.getNumJoints(body, **kw)))
    for st in p.getLinkStates(body, links, computeForwardKinematics=1, **kw) if links else ():
        frames.append((np.asarray(st[0], dtype=float),
                       np.array(p.getMatrixFromQuaternion(st[1])).reshape(3, 3)))
    m_tot, first, rot = 0.0, np.zeros(3), np.zeros((3, 3))
    for link, (pos, R) in zip([-1, *links], frames, strict=True):
        info = p.getDynamicsInfo(body, link, **kw)
        m = float(info[0])
        r = matmul(Rb.T, pos - frames[0][0])     # the link's COM from the base's, base frame
        Rl = matmul(Rb.T, R)                     # its inertial frame in the base frame
        rot += (matmul(matmul(Rl, np.diag(info[2])), Rl.T)
                + m * (float(matmul(r, r)) * np.eye(3) - np.outer(r, r)))
        m_tot += m
        first += m * r
    c = first / m_tot
    cx = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3] = m_tot * np.eye(3)
    out[:3, 3:] = -m_tot * cx
    out[3:, :3] = m_tot * cx
    out[3:, 3:] = rot
    return out


def release_joint_motors(p, body: int, joints, physics_client_id: int | None = None) -> None:
    """Switch off PyBullet's default velocity motors on ``joints`` (they act as brakes)."""
    joints = [int(j) for j in joints]
    if joints:
        p.setJointMotorControlArray(body, joints, p.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * len(joints),
                                    forces=[0.0] * len(joints), **_kw(physics_client_id))


def add_differential(p, body: int, spec, joint_index: dict[str, int],
                     physics_client_id: int | None = None) -> int:
    """Create the JOINT_GEAR rocker differential of ``spec`` (a DifferentialSpec); its id."""
    kw = _kw(physics_client_id)
    a, b = (joint_index[j] for j in spec.joints)
    cid = p.createConstraint(body, a, body, b, jointType=p.JOINT_GEAR, jointAxis=[0, 1, 0],
                             parentFramePosition=[0, 0, 0], childFramePosition=[0, 0, 0], **kw)
    p.changeConstraint(cid, gearRatio=spec.ratio, maxForce=spec.max_force, erp=spec.erp, **kw)
    return cid


def add_reflected_inertia(p, rover: LoadedRover, reflected) -> np.ndarray:
    """Put the motors' reflected rotor inertia J_r N^2 [kg m^2] on the driven wheel joints.

    ``reflected``: one value per driven wheel (``MotorBank.reflected_inertia``). Returns, per
    driven wheel, the inertia about the axle that the wheel *joint* then carries (wheel + J_r
    N^2), the J of the motor coupling. Call once after loading.

    * With geared rotor links (``rover.rotor_joints``, config ``rotors``): the rotor link gets
      J_r N^2 / k^2 about its axle, replacing the URDF's placeholder (k =
      ``cfg.rotors.gear_ratio``, ``qdot_rotor = k qdot_wheel``), so the wheel joint sees J_r N^2
      on its relative coordinate, as the real rotor in its housing on the wheel's parent link,
      and that parent sees only J_r N^2 / k^2 as a flywheel.
    * Otherwise it is added to the wheel link's own axle inertia (the y entry of PyBullet's
      ``localInertiaDiagonal``; the wheel's inertial frame is its link frame). That makes it
      *absolute* inertia: harmless for wheels on a heavy chassis, but on a light link (a bogie or a
      steering bracket) the wheel becomes a flywheel the motor turns the link against.
    """
    kw = _kw(rover.physics_client_id)
    extra = np.broadcast_to(np.asarray(reflected, dtype=float), rover.driven_joints.shape)
    if not (np.isfinite(extra).all() and (extra >= 0).all()):
        raise ValueError("reflected inertia must be finite and >= 0")
    out = np.empty(len(extra))
    geared = len(rover.rotor_joints) == len(extra) and len(extra) > 0
    k = rover.cfg.rotors.gear_ratio if geared and rover.cfg.rotors is not None else 1.0
    for i, (j, jr) in enumerate(zip(rover.driven_joints.tolist(), extra.tolist(), strict=True)):
        diag = list(p.getDynamicsInfo(rover.body, j, **kw)[2])
        if geared:
            rj = int(rover.rotor_joints[i])
            own = list(p.getDynamicsInfo(rover.body, rj, **kw)[2])
            # the rotor link *is* the rotor: its axle inertia becomes J_r N^2 / k^2 (the URDF's
            # value is a placeholder, replaced rather than added to)
            axle = jr / (k * k)
            # a thin disc about y: keeps the tensor physical (triangle inequality)
            p.changeDynamics(rover.body, rj, localInertiaDiagonal=[
                max(own[0], 0.5 * axle), axle, max(own[2], 0.5 * axle)], **kw)
            out[i] = diag[1] + k * k * axle
        else:
            diag[1] += jr
            p.changeDynamics(rover.body, j, localInertiaDiagonal=diag, **kw)
            out[i] = diag[1]
    return out


def add_rotor_gears(p, body: int, spec, wheel_joints, rotor_joints,
                    physics_client_id: int | None = None) -> tuple[int, ...]:
    """JOINT_GEAR constraints ``qdot_rotor = spec.gear_ratio * qdot_wheel`` (a RotorSpec); ids.

    Bullet's gear constraint enforces ``qdot_a + ratio * qdot_b = 0``: a = rotor, b = wheel,
    ratio = -k. The rotor joints' velocity limit is raised (PyBullet clamps joint speeds at
    100 rad/s by default; the rotor turns k times the wheel)."""
    kw = _kw(physics_client_id)
    ids = []
    for wj, rj in zip(list(wheel_joints), list(rotor_joints), strict=True):
        p.changeDynamics(body, int(rj), maxJointVelocity=1.0e5, **kw)
        cid = p.createConstraint(body, int(rj), body, int(wj), jointType=p.JOINT_GEAR,
                                 jointAxis=[0, 1, 0], parentFramePosition=[0, 0, 0],
                                 childFramePosition=[0, 0, 0], **kw)
        p.changeConstraint(cid, gearRatio=-spec.gear_ratio, maxForce=spec.max_force,
                           erp=spec.erp, **kw)
        ids.append(cid)
    return tuple(ids)


def set_steering(p, rover: LoadedRover, angles) -> None:
    """Position-control the steering joints to ``angles`` [rad] (``cfg.steerable_wheels`` order),
    clipped to the steering range, with the config's torque and rate limits."""
    st = rover.cfg.steering
    n = len(rover.steer_joints)
    if st is None or n == 0:
        return
    a = np.asarray(angles, dtype=float)
    a = np.broadcast_to(a, (n,))
    if not np.isfinite(a).all():
        raise ValueError("steering angles must be finite")
    a = np.clip(a, -st.limit, st.limit)
    kw = _kw(rover.physics_client_id)
    for j, target in zip(rover.steer_joints.tolist(), a.tolist(), strict=True):
        # setJointMotorControlArray has no per-joint maxVelocity: one call per joint (4 joints,
        # not in the physics hot path: steering targets change at the control rate)
        p.setJointMotorControl2(rover.body, j, p.POSITION_CONTROL, targetPosition=target,
                                force=st.max_torque, maxVelocity=st.max_rate,
                                positionGain=st.position_gain, velocityGain=st.velocity_gain,
                                **kw)


def set_slides(p, rover: LoadedRover, positions, rate: float | None = None) -> None:
    """Position-control the wheelbase slides to ``positions`` [m] (``cfg.slides.joints`` order),
    clipped to the stroke, with the config's force limit and at most ``rate`` [m/s] (default
    and cap: the config's ``max_rate``): targeting a stroke's end at a rate makes the slide a
    rate-limited actuator (PyBullet's maxVelocity caps the servo's speed)."""
    sl = rover.cfg.slides
    n = len(rover.slide_joints)
    if sl is None or n == 0:
        return
    x = np.asarray(positions, dtype=float)
    if x.shape not in ((n,), ()):
        raise ValueError(f"slide positions must have shape ({n},) or be a scalar, got {x.shape}")
    x = np.broadcast_to(x, (n,))
    if not np.isfinite(x).all():
        raise ValueError("slide positions must be finite")
    v = sl.max_rate if rate is None else float(rate)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"slide rate = {rate!r} m/s must be finite and > 0")
    v = min(v, sl.max_rate)
    x = np.clip(x, -sl.limit, sl.limit)
    kw = _kw(rover.physics_client_id)
    for j, target in zip(rover.slide_joints.tolist(), x.tolist(), strict=True):
        p.setJointMotorControl2(rover.body, j, p.POSITION_CONTROL, targetPosition=target,
                                force=sl.max_force, maxVelocity=v,
                                positionGain=sl.position_gain, velocityGain=sl.velocity_gain,
                                **kw)


def load_rover(p, cfg: RoverConfig | str, base_position=None, base_orientation=(0, 0, 0, 1), *,
               physics_client_id: int | None = None, fixed_base: bool = False,
               zero_damping: bool = True, ground_height: float = 0.0) -> LoadedRover:
    """Load a shipped rover and prepare its joints.

    * The URDF is loaded with ``URDF_USE_INERTIA_FROM_FILE`` (otherwise PyBullet recomputes the
      inertia from the collision AABB).
    * ``base_position=None`` places the rover upright with the wheel bottoms at ``ground_height``
      (before any sinkage); otherwise the URDF base link origin (not its centre of mass, which
      is what ``resetBasePositionAndOrientation`` takes) goes to ``base_position``.
    * All wheel and passive joints have their default velocity motors released (forces 0): the
      coupling applies the motor torques; steering joints are position-controlled at 0.
    * ``zero_damping`` sets PyBullet's default linear/angular damping (0.04) of every link to 0,
      so that all dissipation comes from the soil and the motors.
    * The rocker differential (if any) is created as a JOINT_GEAR constraint.
    """
    if isinstance(cfg, str):
        cfg = load_rover_config(cfg)
    kw = _kw(physics_client_id)
    flags = p.URDF_USE_INERTIA_FROM_FILE
    with rover_urdf(cfg.urdf) as path:
        body = p.loadURDF(str(path), [0, 0, 0], list(base_orientation),
                          useFixedBase=bool(fixed_base), flags=flags, **kw)
    joints, links = joint_maps(p, body, physics_client_id)
    missing = [n for w in cfg.wheels for n in (w.joint, w.steer_joint) if n and n not in joints]
    missing += [n for n in cfg.passive_joints if n not in joints]
    missing += [n for n in (cfg.slides.joints if cfg.slides else ()) if n not in joints]
    missing += [w.link for w in cfg.wheels if w.link not in links]
    if cfg.chassis_link not in links or links[cfg.chassis_link] != -1:
        missing.append(f"{cfg.chassis_link} (as the base link)")
    if missing:
        p.removeBody(body, **kw)
        raise ValueError(f"rover {cfg.name!r}: names not in {cfg.urdf}.urdf: {missing}")
    wheel_joints = np.array([joints[w.joint] for w in cfg.wheels], dtype=np.int64)
    driven = np.array([joints[w.joint] for w in cfg.driven_wheels], dtype=np.int64)
    steer = np.array([joints[w.steer_joint] for w in cfg.steerable_wheels], dtype=np.int64)
    passive = np.array([joints[j] for j in cfg.passive_joints], dtype=np.int64)
    slides = np.array([joints[j] for j in (cfg.slides.joints if cfg.slides else ())],
                      dtype=np.int64)
    if zero_damping:
        for link in range(-1, p.getNumJoints(body, **kw)):
            p.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, **kw)
    rotors = np.zeros(0, dtype=np.int64)
    gears: tuple[int, ...] = ()
    if cfg.rotors is not None:
        names = [f"{w.link}_rotor" for w in cfg.driven_wheels]
        absent = [n for n in names if n not in links]
        if absent:
            p.removeBody(body, **kw)
            raise ValueError(f"rover {cfg.name!r}: config has rotors but {cfg.urdf}.urdf lacks "
                             f"the rotor links {absent}")
        rotors = np.array([links[n] for n in names], dtype=np.int64)
    release_joint_motors(p, body, np.concatenate([wheel_joints, passive, rotors]),
                         physics_client_id)
    if len(rotors):
        gears = add_rotor_gears(p, body, cfg.rotors, driven, rotors, physics_client_id)
    differential = None
    if cfg.differential is not None:
        differential = add_differential(p, body, cfg.differential, joints, physics_client_id)
    rover = LoadedRover(body=body, cfg=cfg, joint_index=joints, link_index=links,
                        wheel_joints=wheel_joints, driven_joints=driven, steer_joints=steer,
                        passive_joints=passive, differential=differential,
                        physics_client_id=physics_client_id, rotor_joints=rotors,
                        rotor_constraints=gears, slide_joints=slides)
    set_steering(p, rover, 0.0)
    set_slides(p, rover, 0.0)
    if base_position is None:
        states = p.getLinkStates(body, wheel_joints.tolist(), computeForwardKinematics=1, **kw)
        lowest = min(s[4][2] - w.radius for s, w in zip(states, cfg.wheels, strict=True))
        base_position = (0.0, 0.0, ground_height - lowest)
    # PyBullet's reset/getBasePosition work on the base's centre of mass, loadURDF on the URDF
    # link origin: the body was loaded with its origin at (0, 0, 0), so shift the COM by the
    # wanted origin.
    com = p.getBasePositionAndOrientation(body, **kw)[0]
    target = [c + float(b) for c, b in zip(com, base_position, strict=True)]
    p.resetBasePositionAndOrientation(body, target, list(base_orientation), **kw)
    return rover


def constrained_basis(p, rover: LoadedRover) -> tuple[np.ndarray, list[int]]:
    """Generalised velocities that respect the rover's rigid couplings, u = T v.

    Returns (T, movable): T (ndof, nv) maps free velocities v to PyBullet's generalised
    velocities u (the floating base's 6 first, then one per movable joint in index order, as in
    ``calculateMassMatrix`` / ``calculateJacobian``), and the movable joint indices. Couplings:
    each geared rotor turns ``cfg.rotors.gear_ratio`` times its wheel, the rocker differential
    keeps ``q_a + ratio q_b = 0``, and the position-controlled steering joints and wheelbase
    slides are held (their servo is stiff on the time scale of a step)."""
    kw = _kw(rover.physics_client_id)
    body = rover.body
    movable = [j for j in range(p.getNumJoints(body, **kw))
               if p.getJointInfo(body, j, **kw)[2] != p.JOINT_FIXED]
    q = [s[0] for s in p.getJointStates(body, movable, **kw)]
    base = len(p.calculateMassMatrix(body, q, **kw)) - len(movable)  # 6 floating, 0 fixed
    col = {j: base + k for k, j in enumerate(movable)}
    ndof = base + len(movable)
    rotor_of = {int(w): int(r) for w, r in zip(rover.driven_joints.tolist(),
                                                rover.rotor_joints.tolist(), strict=False)}
    k = rover.cfg.rotors.gear_ratio if rover.cfg.rotors is not None else 1.0
    held = ({int(j) for j in rover.steer_joints.tolist()} | set(rotor_of.values())
            | {int(j) for j in rover.slide_joints.tolist()})
    cols: list[dict[int, float]] = [{i: 1.0} for i in range(base)]
    diff = rover.cfg.differential
    if diff is not None and rover.differential is not None:
        a, b = (rover.joint_index[j] for j in diff.joints)
        cols.append({col[a]: 1.0, col[b]: -1.0 / diff.ratio})
        held |= {a, b}
    for j in movable:
        if j in held:
            continue
        c = {col[j]: 1.0}
        if j in rotor_of:
            c[col[rotor_of[j]]] = k
        cols.append(c)
    T = np.zeros((ndof, len(cols)))
    for i, c in enumerate(cols):
        for r, v in c.items():
            T[r, i] = v
    return T, movable


def wheel_mobility(p, rover: LoadedRover, basis: tuple[np.ndarray, list[int]],
                   directions: np.ndarray, axles: np.ndarray,
                   radii: np.ndarray) -> np.ndarray:
    """Mobility W = G M^-1 G^T of the wheels' rates at the present configuration.

    Per wheel i (rows and columns 5 i .. 5 i + 4): the velocity of its centre along
    ``directions[i, 0]`` and ``directions[i, 1]`` (world unit vectors, (n, 3, 3)), its angular
    velocity about ``axles[i]`` ((n, 3)), its joint speed and the velocity along
    ``directions[i, 2]`` of its rim's bottom, ``radii[i]`` below the centre along
    ``directions[i, 1]`` (where the lateral shear acts); W maps forces along those
    directions at the centre, a torque about the axle on the wheel and a torque on its joint to
    the rates' derivatives. M is the mass matrix and G the rates' Jacobian in the free velocities
    of :func:`constrained_basis` (``basis``, its result). The inverse of W's linear block is the
    operational-space inertia of the stacked wheel points (singular for a rigid chassis with
    more than two wheels; W is not)."""
    kw = _kw(rover.physics_client_id)
    T, movable = basis
    q = [s[0] for s in p.getJointStates(rover.body, movable, **kw)]
    M = np.asarray(p.calculateMassMatrix(rover.body, q, **kw))
    zero = [0.0] * len(q)
    d = np.asarray(directions, dtype=float)
    a = np.asarray(axles, dtype=float)
    base = M.shape[0] - len(movable)
    col = {j: base + k for k, j in enumerate(movable)}
    rows = []
    for i, link in enumerate(rover.wheel_joints.tolist()):
        lin, ang = p.calculateJacobian(rover.body, int(link), [0.0, 0.0, 0.0], q, zero, zero,
                                       **kw)
        lin_t, ang_t = matmul(lin, T), matmul(ang, T)
        rows.extend([matmul(d[i, 0], lin_t), matmul(d[i, 1], lin_t), matmul(a[i], ang_t),
                     T[col[int(link)]],
                     matmul(d[i, 2], lin_t) + radii[i] * matmul(d[i, 0], ang_t)])
    G = np.vstack(rows)
    Mr = matmul(matmul(T.T, M), T)
    return matmul(G, solve(Mr, G.T))
