"""Heuristic controllers for the wtim_gym environments, and a command to measure them.

Every controller is a policy object with ``reset()`` and ``act(obs, info) -> action``; calling it
(``policy(obs, info)``) is ``act``. Build one for an environment with :func:`make_policy`::

    import gymnasium as gym, wtim_gym
    from agents.heuristics import make_policy

    env = gym.make("wtim_gym/SinkageEscape-v0")
    policy = make_policy("slip", env)          # or "naive", "random", "pushroll", "constant"
    obs, info = env.reset(seed=0)
    policy.reset()
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        if terminated or truncated:
            break

The controllers (but ``oracle``) read only the proprioceptive observation (body velocity, wheel
speeds, goal in the body frame: the slices of ``env.unwrapped.obs_index()``) plus the rover's
geometry and control mode taken from the environment when the policy is built (wheel radius,
nominal wheel speed, which wheel is where). The ``info`` argument is accepted for interface
compatibility and ignored, so a policy behaves the same on a real rover's sensor set.

Policies (``make_policy`` names):

* ``naive`` / ``constant`` — :class:`ConstantPolicy`: the open-loop constant command (default
  full +1 on every wheel, steering straight): the operational "just drive" baseline.
* ``random`` — :class:`agents.rollout.RandomPolicy`: uniform random actions, from a generator
  seeded with each episode's seed.
* ``slip`` — :class:`SlipControlPolicy`: slip-regulating traction controller (PI on the
  estimated slip with a speed-holding outer loop, goal steering, slip-triggered back-off);
  works in speed and torque control.
* ``pushroll`` — :class:`PushRollPolicy`: push-roll / inching gait for a rover with front,
  middle and rear wheel groups (MER); on a 4-wheel rover the groups are front and rear.
* ``switchback`` — :class:`SwitchbackPolicy`: the slip controller driving switchbacks up a
  slope (legs at ``angle`` to the goal bearing, sides changed every ``leg`` m).
* ``straight`` — the slip controller steering straight at the goal (``slip``'s class), the
  straight-line reference of HillsideTraversal.
* ``oracle`` — :class:`OraclePolicy`: the least-energy route on the episode's true terrain
  (:mod:`wtim_gym.planning`), followed by the slip controller; it reads the true state, so it
  is a ceiling, not a controller for a real rover.
* ``inch`` — :class:`InchingPolicy`: inching with an actuated wheelbase (``rover="mer_inch"``:
  the front wheels on slides); one group is braked as an anchor while the slides move the
  other, rolling, group.

Command line (``python -m agents.heuristics`` or ``python agents/heuristics.py``)::

    python -m agents.heuristics --env wtim_gym/SinkageEscape-v0 --policy slip --episodes 20 --seed 0

runs seeds ``S .. S+N-1`` and prints success rate, mean return, energy, energy per metre made
good, cost of transport and time to goal (``--json`` for machine-readable output, ``--rover``,
``--config`` and ``--set key=value`` to change the environment).
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from agents.cli import fmt_or_dash as _f
from agents.cli import jsonable, positive_int, run
from agents.rollout import RandomPolicy, evaluate_policy

__all__ = [
    "Policy",
    "ConstantPolicy",
    "RandomPolicy",
    "SlipControlPolicy",
    "PushRollPolicy",
    "SwitchbackPolicy",
    "InchingPolicy",
    "POLICIES",
    "make_policy",
    "evaluate",
    "main",
]


class Policy:
    """Interface: ``reset()`` at the start of each episode, ``act(obs, info)`` each step."""

    def __init__(self, env: Any) -> None:
        u = env.unwrapped
        self.action_space = env.action_space
        self.n_drive = int(u.n_drive)
        self.n_command = int(u.n_command)
        self._command_from_wheels = u.command_from_wheels
        self.n_steer = int(u.n_steer)
        self.n_slide = int(getattr(u, "n_slide", 0))
        self.index = u.obs_index()
        self.control = u.config["control"]
        self.control_period = 1.0 / float(u.config["control_rate"])
        cfg = u.rover_cfg
        self.omega_nom = u.wheel_speed_scale
        self.torque_max = u.wheel_torque_scale
        driven = cfg.driven_wheels
        self.radius = np.array([w.radius for w in driven])
        self.side = np.array([1.0 if w.side == "left" else -1.0 for w in driven])
        self.group = np.array([_group(w.name) for w in driven])
        self.steer_group = np.array([_group(w.name) for w in cfg.steerable_wheels])
        self.nominal_speed = float(cfg.nominal_speed)

    def reset(self) -> None:
        """Start of an episode (clear integrators, phases)."""

    def act(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        return self.act(obs, info)

    # helpers
    def _goal_steering(self, gain: float, bearing: float) -> np.ndarray | float:
        """Steering actions (normalised) that turn towards a goal at ``bearing`` [rad, body
        frame]: ``gain`` × bearing, within ±30°, front wheels one way and rear the other (turn
        in place about the middle); 0 for a rover without steering."""
        if not self.n_steer:
            return 0.0
        lim = math.radians(30.0)
        ang = float(np.clip(gain * bearing, -lim, lim))
        return np.where(self.steer_group == "rear", -1.0, 1.0) * ang / lim

    def _goal_bearing(self, obs: np.ndarray) -> float:
        """Bearing of the goal in the body frame [rad] from the observation (0 at the goal)."""
        gx, gy = obs[self.index["goal"]]
        return math.atan2(gy, gx) if math.hypot(gx, gy) > 1e-6 else 0.0

    def _action(self, drive: np.ndarray, steer: np.ndarray | float = 0.0,
                slide: np.ndarray | float = 0.0) -> np.ndarray:
        """The env's action: drive (one command per driven wheel, mapped to the env's
        ``drive_interface``), steering and (for a rover with wheelbase slides) slide targets,
        each in normalised units; slides default to the stroke's middle."""
        nd, ns = self.n_command, self.n_command + self.n_steer
        a = np.zeros(ns + self.n_slide, dtype=np.float32)
        wheels = np.clip(np.broadcast_to(np.asarray(drive, dtype=float), (self.n_drive,)), -1, 1)
        a[:nd] = self._command_from_wheels(wheels)
        if self.n_steer:
            a[nd:ns] = np.clip(steer, -1.0, 1.0)
        if self.n_slide:
            a[ns:] = np.clip(slide, -1.0, 1.0)
        return a


def _group(name: str) -> str:
    for g in ("front", "middle", "rear"):
        if g in name:
            return g
    return "middle"


class ConstantPolicy(Policy):
    """Open-loop constant command: ``value`` on every driven wheel, ``steer`` on every steering
    actuator (normalised action units). Default full +1: the naive full-throttle policy (in
    torque control it is full torque)."""

    def __init__(self, env: Any, value: float = 1.0, steer: float = 0.0) -> None:
        super().__init__(env)
        self.value, self.steer = float(value), float(steer)

    def act(self, obs, info=None):
        return self._action(np.full(self.n_drive, self.value), self.steer)


def _random_policy(env: Any, seed: int = 0) -> RandomPolicy:
    """``random``: :class:`agents.rollout.RandomPolicy` over the env's action space."""
    return RandomPolicy(env.action_space, seed)


class SlipControlPolicy(Policy):
    r"""Slip-regulating traction controller with goal steering and slip-triggered back-off.

    Signals (proprioceptive only): body forward speed :math:`v_x` (``lin_vel[0]``), the driven
    wheels' speeds :math:`\omega_i` (``wheel_speed · ω_nom``), the goal in the body frame.
    Estimated slip per wheel :math:`\hat s_i = (\omega_i r - v_x) / \max(\omega_i r, v_x,
    v_\epsilon)` and the controller regulates the mean driving slip :math:`\hat s`.

    *Wheel-surface speed reference* (the same in both control modes):

    .. math::
        v_w = \min\big(v_{ref},\; \max(v_x, v_{min}) / (1 - s^*) \cdot (1 + k_p e + I)\big),
        \quad e = s^* - \hat s,\quad \dot I = k_i e

    i.e. a feed-forward to the slip target ``slip_target`` from the measured body speed, with a
    PI correction on the slip error (anti-windup: I clipped to ±``i_max``); ``v_min`` (a
    fraction ``v_min_frac`` = 0.2 of the rover's nominal speed) lets it start from rest
    (0.4 spun the wheels at slip 1 long enough to dig in on SinkageEscape: 58–75 % vs 92 %).
    ``v_ref`` is the cruise speed (``cruise`` × nominal speed; TractionControl: the observed
    target speed).

    *Steering* towards the goal bearing β (body frame): skid-steer rovers add the differential
    ``±k_steer·β·v_w`` to the right/left wheel speeds (left slower for a goal to the left is
    wrong, so: left ``(1 − k β)``, right ``(1 + k β)``, k β clipped to ±``max_diff``); rovers
    with steerable corner wheels (MER) turn the front wheels by ``k_steer_angle·β`` and the rear
    ones the opposite way (clipped to the action's ±30°).

    *Back-off*: when :math:`\hat s` stays above ``backoff_slip`` for ``backoff_after`` s, the
    wheels are commanded ``backoff_command`` (default 0: stop spinning, stop digging) for
    ``backoff_time`` s, then the controller restarts from ``v_min`` (integrator cleared).

    *Torque control* (``control="torque"``): an inner proportional wheel-speed loop
    τ_i = τ_ff + k_ω(ω_ref,i − ω_i), τ_ff the torque that held the last speed (a slow average),
    in fractions of τ_max.
    """

    def __init__(self, env: Any, slip_target: float = 0.3, kp: float = 1.0, ki: float = 0.5,
                 i_max: float = 0.5, cruise: float = 1.0, v_min_frac: float = 0.2,
                 vx_filter: float = 0.1, k_steer: float = 0.8, max_diff: float = 0.5,
                 k_steer_angle: float = 1.5, backoff_slip: float = 0.6,
                 backoff_after: float = 3.0, backoff_time: float = 1.0,
                 backoff_command: float = 0.0, k_omega: float = 0.5, ff_rate: float = 0.2,
                 v_eps: float = 0.01) -> None:
        super().__init__(env)
        self.slip_target, self.kp, self.ki, self.i_max = slip_target, kp, ki, i_max
        self.cruise, self.v_min_frac, self.vx_filter = cruise, v_min_frac, vx_filter
        self.k_steer, self.max_diff, self.k_steer_angle = k_steer, max_diff, k_steer_angle
        self.backoff_slip, self.backoff_after = backoff_slip, backoff_after
        self.backoff_time, self.backoff_command = backoff_time, backoff_command
        self.k_omega, self.ff_rate, self.v_eps = k_omega, ff_rate, v_eps
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self.high_slip_time = 0.0
        self.backoff_left = 0.0
        self.tau_ff = np.zeros(self.n_drive)
        self.slip_estimate = 0.0
        self.vx_hat = None

    def act(self, obs, info=None):
        obs = np.asarray(obs, dtype=float)
        ix, dt = self.index, self.control_period
        vx_raw = float(obs[ix["lin_vel"]][0])
        alpha = dt / (self.vx_filter + dt) if self.vx_filter > 0 else 1.0
        self.vx_hat = vx_raw if self.vx_hat is None else self.vx_hat + alpha * (vx_raw
                                                                                  - self.vx_hat)
        vx = self.vx_hat
        omega = obs[ix["wheel_speed"]] * self.omega_nom
        vw_mean = float(np.mean(omega * self.radius))
        s_hat = (vw_mean - vx) / max(abs(vw_mean), abs(vx), self.v_eps)
        s_hat = float(np.clip(s_hat, -1.0, 1.0))
        self.slip_estimate = s_hat
        bearing = self._goal_bearing(obs)
        if "target_speed" in ix:
            v_ref = float(obs[ix["target_speed"]][0])
        else:
            v_ref = self.cruise * self.nominal_speed
        v_min = min(self.v_min_frac * self.nominal_speed, v_ref)

        # slip-triggered back-off
        if self.backoff_left > 0.0:
            self.backoff_left -= dt
            vw = self.backoff_command * self.nominal_speed
            return self._command(np.full(self.n_drive, vw), omega, bearing, backoff=True)
        self.high_slip_time = self.high_slip_time + dt if s_hat > self.backoff_slip else 0.0
        if self.backoff_after > 0 and self.high_slip_time >= self.backoff_after:
            self.high_slip_time = 0.0
            self.backoff_left = self.backoff_time
            self.integral = 0.0
            return self.act(obs, info)

        e = self.slip_target - s_hat
        scale = self.nominal_speed
        self.integral = float(np.clip(self.integral + self.ki * e * dt * scale,
                                      -self.i_max * scale, self.i_max * scale))
        vw = max(vx, 0.0) / (1.0 - self.slip_target) + self.kp * e * scale * 0.1 + self.integral
        vw = float(np.clip(vw, v_min, v_ref))
        return self._command(np.full(self.n_drive, vw), omega, bearing)

    def _command(self, vw: np.ndarray, omega: np.ndarray, bearing: float,
                 backoff: bool = False) -> np.ndarray:
        steer = self._goal_steering(self.k_steer_angle, bearing)
        if not self.n_steer and not backoff:
            diff = float(np.clip(self.k_steer * bearing, -self.max_diff, self.max_diff))
            vw = vw * (1.0 - self.side * diff)
        omega_ref = vw / self.radius
        if self.control == "speed":
            return self._action(omega_ref / self.omega_nom, steer)
        # torque control: inner wheel-speed loop around a slowly adapted feed-forward
        u = self.tau_ff + self.k_omega * (omega_ref - omega) / self.omega_nom
        u = np.clip(u, -1.0, 1.0)
        self.tau_ff += self.ff_rate * (u - self.tau_ff)
        return self._action(u, steer)


class SwitchbackPolicy(SlipControlPolicy):
    r"""Switchbacks up a slope: :class:`SlipControlPolicy` steering so that the goal stays
    ``angle`` [rad] to one side of the heading, changing sides after every ``leg`` m of forward
    travel (integrated from the body speed), and heading straight at the goal once it is
    within ``final_approach`` m. On a plane of slope θ a leg at ψ to the fall line climbs the
    grade atan(tan θ cos ψ) over a path 1/cos ψ as long.

    Measured on SlopeTraversal-v0 (Husky, LETE sand, ``soil_n1`` 1, goal 6 m straight up,
    seeds 0..3, ``docs/environments.md``): it did not pay off for the skid-steer Husky. At 8–12°
    legs of 2 m at 30° cost 37–48 % more energy than driving straight up (at 45°: 64–85 % at
    8–10°), and at 14° (45°: from 11°) they run out of the 60 s in which straight driving
    arrives. Not measured with steered wheels: MER's slip-controlled climb is not converged in
    the physics step (``docs/environments.md``).
    Other keyword arguments go to :class:`SlipControlPolicy`.
    """

    def __init__(self, env: Any, angle: float = math.radians(30.0), leg: float = 2.0,
                 final_approach: float = 1.0, **kwargs: Any) -> None:
        if not (0.0 <= angle < math.pi / 2):
            raise ValueError(f"angle = {angle!r} rad must be in [0, pi/2)")
        if not (leg > 0.0 and math.isfinite(leg)):
            raise ValueError(f"leg = {leg!r} m must be finite and > 0")
        if not (final_approach >= 0.0 and math.isfinite(final_approach)):
            raise ValueError(f"final_approach = {final_approach!r} m must be finite and >= 0")
        self.angle, self.leg, self.final_approach = angle, leg, final_approach
        super().__init__(env, **kwargs)

    def reset(self) -> None:
        super().reset()
        self.leg_side = 1.0   # +1: the goal to the left of the heading
        self.leg_travel = 0.0

    def act(self, obs, info=None):
        obs = np.array(obs, dtype=float)
        ix = self.index
        gx, gy = obs[ix["goal"]]
        self.leg_travel += max(float(obs[ix["lin_vel"]][0]), 0.0) * self.control_period
        if self.leg_travel >= self.leg:
            self.leg_travel = 0.0
            self.leg_side = -self.leg_side
        d = math.hypot(gx, gy)
        if d > self.final_approach:
            b = math.atan2(gy, gx) - self.leg_side * self.angle
            obs[ix["goal"]] = (d * math.cos(b), d * math.sin(b))
        return super().act(obs, info)


_TRAVEL_COSTS: dict[tuple[Any, ...], Any] = {}
#: the env's off-terrain margin [m] (wtim_gym.envs.base.OFF_TERRAIN_MARGIN): the oracle's
#: route keeps its clearance beyond it
OFF_TERRAIN_MARGIN = 0.5
#: the track speed at which the oracle prices the motors' copper losses, × the nominal speed
ORACLE_SPEED = 0.3
#: the oracle plans only moves whose steady slip is at most this: below the slip controller's
#: target (0.3), above which it crawls at its minimum wheel speed
ORACLE_MAX_SLIP = 0.4


def _travel_cost_for(env: Any) -> Any:
    """The :func:`wtim_gym.planning.travel_cost` table of ``env``'s present terrain soils and
    rover, computed once per (soils, rover, gravity) in this process (about 1 s per soil)."""
    from wtim_gym.planning import travel_cost

    u = env.unwrapped
    cfg = u.rover_cfg
    m = cfg.motor
    key = (u.sim.terrain.soils, cfg.name, float(u.sim.gravity))
    if key not in _TRAVEL_COSTS:
        if len(_TRAVEL_COSTS) >= 16:
            _TRAVEL_COSTS.clear()
        _TRAVEL_COSTS[key] = travel_cost(
            list(u.sim.terrain.soils), cfg.wheels[0].to_wheel(), cfg.mass,
            n_wheels=len(cfg.wheels), n_driven=len(cfg.driven_wheels),
            efficiency=float(cfg.motor.efficiency), gravity=float(u.sim.gravity),
            winding_loss=m.R / (m.k_t * m.gear_ratio * m.efficiency) ** 2,
            speed=ORACLE_SPEED * float(cfg.nominal_speed), max_slip=ORACLE_MAX_SLIP)
    return _TRAVEL_COSTS[key]


class OraclePolicy(SlipControlPolicy):
    r"""The oracle planner: the least-energy route on the true terrain, followed by the slip
    controller (``heuristic:oracle``).

    At its first action of an episode it plans with :func:`wtim_gym.planning.energy_route`
    from the rover's position to the env's goal, on the cost map of the episode's true heights
    and soil map priced by the core's steady state (:func:`wtim_gym.planning.travel_cost`,
    side-slope forces included). Then at each step it steers the
    :class:`SlipControlPolicy` at a point ``lookahead`` m ahead along the route (pure pursuit:
    the route's point nearest the rover, not behind the last one, and the first point beyond
    it at least ``lookahead`` m away; the goal itself at the end). It reads the true state
    (``env.unwrapped.sim``): an oracle, the ceiling of what route choice can save, not a
    controller for a real rover. ``cell`` [m] is the search's node spacing, ``clearance`` [m]
    the distance it keeps from costlier soil (the rover's half-width, 0.29 m, plus its
    crabbing on the side slope). Other keyword
    arguments go to :class:`SlipControlPolicy`.
    """

    def __init__(self, env: Any, cell: float = 0.25, lookahead: float = 1.0,
                 clearance: float = 0.6, turn_cost: float = 100.0, **kwargs: Any) -> None:
        if not (lookahead > 0.0 and math.isfinite(lookahead)):
            raise ValueError(f"lookahead = {lookahead!r} m must be finite and > 0")
        self._env, self.cell, self.lookahead = env, float(cell), float(lookahead)
        self.clearance, self.turn_cost = float(clearance), float(turn_cost)
        super().__init__(env, **kwargs)

    def reset(self) -> None:
        super().reset()
        self.route = None  # planned at the first action, after the env's reset
        self._progress = 0

    def plan(self) -> Any:
        """Plan the episode's route from the rover's present position (a
        :class:`wtim_gym.planning.Route`)."""
        from wtim_gym.planning import energy_route

        u = self._env.unwrapped
        x, y, _ = u.sim.base_position()
        yaw = float(u.sim.roll_pitch_yaw()[2])
        self.route = energy_route(u.sim.terrain, (x, y), u.goal, _travel_cost_for(self._env),
                                  cell=self.cell, clearance=self.clearance, heading=yaw,
                                  margin=OFF_TERRAIN_MARGIN + self.clearance,
                                  turn_cost=self.turn_cost)
        self._progress = 0
        return self.route

    def target(self, x: float, y: float) -> np.ndarray:
        """The pure-pursuit point (world x, y [m]) for the rover at world (``x``, ``y``) [m]."""
        pts = self.route.points
        d = np.hypot(pts[:, 0] - x, pts[:, 1] - y)
        ahead = slice(self._progress, min(len(pts), self._progress + 40))
        self._progress += int(np.argmin(d[ahead]))
        far = np.flatnonzero(d[self._progress:] >= self.lookahead)
        return pts[self._progress + far[0]] if far.size else pts[-1]

    def act(self, obs, info=None):
        if self.route is None:
            self.plan()
        obs = np.array(obs, dtype=float)
        if math.isfinite(self.route.energy):
            x, y, _ = self._env.unwrapped.sim.base_position()
            tx, ty = self.target(x, y)
            r = self._env.unwrapped.sim.base_rotation()  # body -> world
            dx, dy = tx - x, ty - y
            obs[self.index["goal"]] = (r[0, 0] * dx + r[1, 0] * dy, r[0, 1] * dx + r[1, 1] * dy)
        return super().act(obs, info)


class PushRollPolicy(Policy):
    r"""Push-roll (inching) gait for escaping sinkage with a rover of wheel groups.

    The wheels are grouped front / middle / rear by name. The gait cycles through phases; in
    each phase one group is braked (speed command 0: the motor loop holds it, an anchor that
    mobilises the soil's passive resistance instead of its shear strength) while the others
    drive at ``push`` × nominal wheel speed, pushing (or pulling) the chassis and the braked
    group through the rocker-bogie's compliance; a final ``roll`` phase drives every wheel
    together at ``roll`` × nominal. Default cycle: front braked (rear and middle push), rear
    braked (front and middle pull), roll — each ``phase_time`` s. Steering (MER) towards the
    goal as in :class:`SlipControlPolicy`.

    Inching / push-roll beats normal driving in loose soil once slip exceeds about 20 % (Orton,
    "Inching locomotion for planetary rover mobility", CMU-RI-TR-19-41, 2019); wheel stepping +
    rolling gave up to ~4× the drawbar pull of rolling on granular media (Shrivastava et al.,
    "Material remodeling and unconventional gaits facilitate locomotion of a robophysical rover
    over granular terrain", Science Robotics 5, eaba3499, 2020).

    Measured here it does not beat rolling (SinkageEscape: 0 % for the Husky and for MER in a
    shortened trap, where rolling escapes): the gait gains where an actuator moves one group
    relative to the other, and neither rover has one, so the braked group is dragged at slip -1
    instead of anchoring (``docs/environments.md``). With the actuator (``rover="mer_inch"``)
    the gait is :class:`InchingPolicy`. This one is kept as a baseline and a template.

    If ``switch_slip`` is set, the gait rolls normally (slip-regulated through an internal
    :class:`SlipControlPolicy`) while the estimated slip stays below it and inches otherwise.
    """

    def __init__(self, env: Any, push: float = 1.0, roll: float = 1.0,
                 phase_time: float = 2.0,
                 phases: Sequence[str] = ("brake_front", "brake_rear", "roll"),
                 k_steer_angle: float = 1.5, switch_slip: float | None = None) -> None:
        super().__init__(env)
        for ph in phases:
            if ph not in ("brake_front", "brake_middle", "brake_rear", "roll"):
                raise ValueError(f"unknown push-roll phase {ph!r}")
        self.push, self.roll, self.phase_time = push, roll, phase_time
        self.phases = tuple(phases)
        self.k_steer_angle = k_steer_angle
        self.switch_slip = switch_slip
        self._slip = SlipControlPolicy(env, backoff_after=0.0) if switch_slip is not None \
            else None
        self.reset()

    def reset(self) -> None:
        self.t = 0.0
        if self._slip is not None:
            self._slip.reset()

    @property
    def phase(self) -> str:
        k = int(self.t // self.phase_time) % len(self.phases)
        return self.phases[k]

    def act(self, obs, info=None):
        obs = np.asarray(obs, dtype=float)
        if self._slip is not None:
            a = self._slip.act(obs, info)
            if self._slip.slip_estimate < self.switch_slip:
                return a
        ph = self.phase
        self.t += self.control_period
        drive = np.full(self.n_drive, self.roll if ph == "roll" else self.push)
        if ph != "roll":
            drive[self.group == ph.split("_")[1]] = 0.0
        steer = self._goal_steering(self.k_steer_angle, self._goal_bearing(obs))
        if self.control == "torque":
            drive = drive * 1.0  # fractions of τ_max: braked group gets 0 torque (free)
        return self._action(drive, steer)


class InchingPolicy(Policy):
    r"""Inching with an actuated wheelbase (``rover="mer_inch"``: each rocker's front arm ends
    in a slide that moves the front wheel ±stroke relative to the bogie wheels).

    Two strokes alternate:

    * ``reach``: the bogie wheels (middle and rear) are braked (speed command 0: their motor
      loops hold them, an anchor) while the slides extend to ``+reach`` × stroke; the front
      wheels roll at ``roll`` × the slides' rate / r, so they move at near-zero slip;
    * ``pull``: the front wheels are braked while the slides retract to ``-reach`` × stroke,
      pulling the chassis and the bogies forward; the bogie wheels roll at the same speed.

    A stroke ends when every slide is within ``tol`` [m] of its end, or after ``timeout`` ×
    the stroke's nominal time (an anchor that slips or a roller that is held). The slides move
    at their actuators' rate limit (``slides.max_rate`` of the rover file, 5 cm/s for
    ``mer_inch``), so a full cycle advances the rover by up to 2 × reach × stroke at that
    speed: half of MER's nominal 5 cm/s on average, with no wheel ever spinning in the soil.
    Steering (the corner wheels) towards the goal as in :class:`PushRollPolicy`.

    Reads the observation's ``slide`` entries (positions / stroke) and ``goal``; needs speed
    control (braking is a speed command of 0) and a rover with slides (``ValueError``
    otherwise). Orton, "Inching locomotion for planetary rover mobility", CMU-RI-TR-19-41
    (2019): inching beats rolling in loose soil once slip exceeds about 20 %.
    """

    def __init__(self, env: Any, reach: float = 1.0, roll: float = 1.0, tol: float = 0.002,
                 timeout: float = 3.0, k_steer_angle: float = 1.5) -> None:
        super().__init__(env)
        u = env.unwrapped
        if self.n_slide == 0:
            raise ValueError(f"InchingPolicy needs a rover with wheelbase slides (rover = "
                             f"{u.rover_cfg.name!r} has none; use rover='mer_inch')")
        if self.control != "speed":
            raise ValueError(f"InchingPolicy needs control='speed' (braking is a speed "
                             f"command of 0), got control={self.control!r}")
        for name, v, lo, hi in (("reach", reach, 0.0, 1.0), ("roll", roll, 0.0, 5.0),
                                ("timeout", timeout, 1.0, 100.0)):
            if not (math.isfinite(v) and lo < v <= hi):
                raise ValueError(f"{name} = {v!r} is invalid: must be in ({lo:g}, {hi:g}]")
        sl = u.rover_cfg.slides
        if not (math.isfinite(tol) and 0.0 < tol < reach * sl.limit):
            raise ValueError(f"tol = {tol!r} m is invalid: must be in (0, reach x stroke = "
                             f"{reach * sl.limit:g})")
        self.reach, self.roll, self.tol, self.k_steer_angle = reach, roll, tol, k_steer_angle
        self.stroke, self.rate = float(sl.limit), float(sl.max_rate)
        self.timeout = timeout * 2.0 * reach * self.stroke / self.rate
        self.front = self.group == "front"
        self.reset()

    def reset(self) -> None:
        self.phase = "reach"
        self.t_phase = 0.0
        self.strokes = 0  # completed strokes in the episode

    def act(self, obs, info=None):
        obs = np.asarray(obs, dtype=float)
        x = obs[self.index["slide"]] * self.stroke
        target = self.reach * self.stroke * (1.0 if self.phase == "reach" else -1.0)
        if np.all(np.abs(x - target) <= self.tol) or self.t_phase >= self.timeout:
            self.phase = "pull" if self.phase == "reach" else "reach"
            self.t_phase = 0.0
            self.strokes += 1
            target = -target
        self.t_phase += self.control_period
        rolling = ~self.front if self.phase == "pull" else self.front
        w = self.roll * self.rate / self.radius
        drive = np.where(rolling, w / self.omega_nom, 0.0)
        steer = self._goal_steering(self.k_steer_angle, self._goal_bearing(obs))
        return self._action(drive, steer, target / self.stroke)


#: ``make_policy`` names -> the class (or, for ``random``, the factory) that builds the policy.
POLICIES: dict[str, Callable[..., Any]] = {
    "naive": ConstantPolicy,
    "constant": ConstantPolicy,
    "random": _random_policy,
    "slip": SlipControlPolicy,
    "straight": SlipControlPolicy,
    "oracle": OraclePolicy,
    "pushroll": PushRollPolicy,
    "switchback": SwitchbackPolicy,
    "inch": InchingPolicy,
}


def make_policy(name: str, env: Any, **kwargs: Any) -> Any:
    """A heuristic policy by name (``naive``, ``constant``, ``random``, ``slip``, ``straight``,
    ``oracle``, ``pushroll``, ``switchback``, ``inch``) for ``env`` (a Gymnasium env, wrapped or
    not); kwargs go to its class."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; choose from {sorted(POLICIES)}")
    cls = POLICIES[name]
    params = inspect.signature(cls).parameters
    if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        valid = [k for k, p in params.items() if k != "env" and p.kind is not p.VAR_POSITIONAL]
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ValueError(f"unknown parameter(s) {unknown} of policy {name!r}; valid: {valid}")
    return cls(env, **kwargs)


# ----------------------------------------------------------------------------- evaluation
def evaluate(env_id: str, policy: str, episodes: int = 20, seed: int = 0,
             env_kwargs: Mapping[str, Any] | None = None,
             policy_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Run ``episodes`` seeded episodes (seeds ``seed .. seed+episodes-1``) through
    :func:`agents.rollout.run_episode`: ``{"env", "policy", "seeds", "env_kwargs",
    "policy_kwargs", "wall_time", "summary", "episodes"}``, with the summary and the episode
    metrics of :mod:`agents.rollout`."""
    import gymnasium as gym

    import wtim_gym  # noqa: F401  (registers the environments)

    env = gym.make(env_id, **dict(env_kwargs or {}))
    try:
        pol = make_policy(policy, env, **({"seed": seed} if policy == "random" else {}),
                          **dict(policy_kwargs or {}))
        t0 = time.perf_counter()
        result = evaluate_policy(env, pol, range(seed, seed + episodes), record=False)
        wall = time.perf_counter() - t0
    finally:
        env.close()
    return {"env": env_id, "policy": policy, "seeds": [seed, seed + episodes - 1],
            "env_kwargs": dict(env_kwargs or {}), "policy_kwargs": dict(policy_kwargs or {}),
            "wall_time": wall, **result}


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _kv(items: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"expected key=value, got {item!r}")
        k, v = item.split("=", 1)
        keys = k.split(".")
        d = out
        for kk in keys[:-1]:
            d = d.setdefault(kk, {})
        d[keys[-1]] = _parse_value(v)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--env", default="wtim_gym/SinkageEscape-v0")
    ap.add_argument("--policy", default="slip", choices=sorted(POLICIES))
    ap.add_argument("--episodes", type=positive_int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rover", default=None, help="husky, mer, mer_inch or ugv8 (env config key)")
    ap.add_argument("--config", default=None, help="configs/envs name or YAML path")
    ap.add_argument("--set", nargs="*", action="extend", default=[], metavar="KEY=VALUE",
                    help="env config overrides (JSON values; dotted keys for sub-dicts)")
    ap.add_argument("--param", nargs="*", action="extend", default=[], metavar="KEY=VALUE",
                    help="policy keyword arguments (JSON values)")
    ap.add_argument("--json", action="store_true",
                    help="print the summary as JSON (non-finite values, e.g. J/m without a "
                         "success, as null)")
    ap.add_argument("--per-episode", action="store_true", help="also print each episode")
    return run(ap, lambda args: _run(ap, args), argv)


def _run(ap: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    env_kwargs = _kv(args.set)
    if args.rover:
        env_kwargs["rover"] = args.rover
    if args.config:
        env_kwargs["config"] = args.config
    s = evaluate(args.env, args.policy, args.episodes, args.seed, env_kwargs, _kv(args.param))
    if args.json:
        print(json.dumps(jsonable(s), indent=1, default=float))
        return 0
    if args.per_episode:
        for e in s["episodes"]:
            print(f"  seed {e['seed']:3d}  ok {int(e['success'])}  R {e['return']:8.2f}  "
                  f"E {e['energy']:8.1f} J  d {e['distance_made_good']:6.2f} m  "
                  f"t {e['time']:5.1f} s  slip {e['mean_slip']:.2f}  "
                  f"sink {1000 * e['peak_sinkage']:.0f} mm  {e['failure'] or ''}")
    m = s["summary"]
    print(f"{s['env']}  policy={s['policy']}  rover={env_kwargs.get('rover', 'default')}  "
          f"seeds {s['seeds'][0]}..{s['seeds'][1]}")
    print("| success | return | energy [J] | made good [m] | J/m (all) | J/m (succ.) "
          "| CoT (succ.) | time to goal [s] | mean slip | peak sinkage [mm] |")
    print(f"| {100 * m['success_rate']:.0f} % | {_f(m['return'])} | {_f(m['energy'], '{:.0f}')} "
          f"| {_f(m['distance_made_good'])} | {_f(m['energy_per_metre_all'], '{:.0f}')} "
          f"| {_f(m['energy_per_metre'], '{:.0f}')} | {_f(m['cost_of_transport'])} "
          f"| {_f(m['time_to_goal'], '{:.1f}')} | {_f(m['mean_slip'])} "
          f"| {_f(m['peak_sinkage'], '{:.0f}', 1000.0)} |")
    print(f"({s['wall_time']:.1f} s wall)")
    return 0


if __name__ == "__main__":
    if __package__ in (None, ""):
        import os

        sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    sys.exit(main())
