"""The shared base of the wtim_gym environments: a rover on WTIM soil driven at a control rate.

A task subclass provides its terrain, start pose, goal, reward terms and termination; the base
owns the :class:`~wtim_gym.sim.simulation.Simulation` (one Bullet client), the action and
observation spaces, domain randomisation, the ``info`` bookkeeping and rendering. Physics lives
in :mod:`wtim_gym.sim`; environments describe tasks.

Configuration follows HighwayEnv: :meth:`RoverEnv.default_config` returns the documented defaults,
merged (recursively) with a ``config`` mapping or a ``configs/envs/*.yaml`` file and then with
keyword arguments. See each task's class docstring for the task-specific keys and
``docs/environments.md`` for the full specification.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wtim_gym.envs.config_checks import (
    check_bool,
    check_choice,
    check_int,
    check_mapping,
    check_pair,
    check_real,
    config_value,
)
from wtim_gym.envs.terrain_observation import (
    TERRAIN_PATCH_DEFAULTS,
    TerrainPatch,
    check_terrain_patch,
)
from wtim_gym.sim.bullet_client import BulletConnection
from wtim_gym.sim.readout import (
    MOTOR_CURRENT,
    MOTOR_OMEGA,
    MOTOR_POWER,
    MOTOR_TORQUE,
    MOTOR_VOLTAGE,
)
from wtim_gym.sim.simulation import SimulationError, check_gravity, check_slip_sinkage_length
from wtim_gym.terramechanics import ModelOptions, Soil
from wtim_gym.validation import check_real as check_value
from wtim_gym.validation import invalid

__all__ = ["TWIST_DRIVE", "RoverEnv", "goal_outcome", "merge_config", "load_env_config",
           "resolve_soil"]

_UNSET: Any = object()

OBSERVATION_SETS = ("proprioceptive", "privileged", "terrain")
# the episode ends when the base comes this close to the terrain's edge [m]: beyond the grid the
# soil continues as the edge's surface, which is not the designed task
OFF_TERRAIN_MARGIN = 0.5
CONTROL_MODES = ("speed", "torque")
DRIVE_INTERFACES = ("wheels", "twist")
#: the drive of the v1 tasks: forward and turn commands under a slew-rate limit of 2 per second
TWIST_DRIVE: dict[str, Any] = {"drive_interface": "twist", "command_rate_limit": 2.0}
# the core's upper bound on the sinkage exponent n + n1 |s| (at |s| = 1)
MAX_SINKAGE_EXPONENT = 3.0

#: Multiplicative ranges of the soil parameters randomised per episode when
#: ``domain_randomization`` is on (uniform in [lo, hi] × the nominal value; phi additive in rad,
#: then clipped to [0.05, 1.3] rad; n clipped to 3 − n1, the core's bound on Ding's n + n1|s|).
DEFAULT_DR_RANGES: dict[str, tuple[float, float]] = {
    "c": (0.7, 1.3),
    "phi": (-0.05, 0.05),
    "kc": (0.7, 1.3),
    "kphi": (0.7, 1.3),
    "n": (0.9, 1.1),
    "K": (0.7, 1.3),
}


def merge_config(base: Mapping[str, Any], update: Mapping[str, Any] | None,
                 open_keys: tuple[str, ...] = ()) -> dict[str, Any]:
    """A deep copy of ``base`` updated recursively by ``update``; unknown keys are errors, except
    inside the mappings named in ``open_keys`` (whose keys the task validates itself)."""
    out = copy.deepcopy(dict(base))
    for key, value in (update or {}).items():
        if key not in out:
            raise ValueError(f"unknown config key {key!r}; valid keys: {sorted(out)}")
        if isinstance(out[key], dict) and isinstance(value, Mapping):
            sub = out[key]
            for k in value:
                if k not in sub and sub and key not in open_keys:
                    raise ValueError(f"unknown config key {key}.{k!r}; valid: {sorted(sub)}")
            out[key] = {**sub, **copy.deepcopy(dict(value))}
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_env_config(name_or_path: str | Path) -> dict[str, Any]:
    """A ``configs/envs`` file (by name or path) as a config mapping (without meta keys)."""
    from wtim_gym.config import config_path, load_yaml

    # a name (listed if unknown: ConfigNotFoundError) or a path
    p = config_path("envs", name_or_path)
    data = dict(load_yaml(p))
    for meta in ("name", "description", "env_id", "source", "notes"):
        data.pop(meta, None)
    return data


def resolve_soil(value: Any, key: str) -> Soil:
    """The :class:`Soil` of the config value at ``key``: a Soil, a name of ``configs/soils`` or
    a path to a soil YAML file; anything else, an unknown name or a bad file is a ValueError
    naming ``key`` (an unknown name: :class:`~wtim_gym.config.ConfigNotFoundError`, listing
    the soils there are)."""
    if isinstance(value, Soil):
        return value
    from wtim_gym.config import ConfigNotFoundError, list_soils, load_soil

    if not (isinstance(value, str | os.PathLike) and os.fspath(value)):
        raise invalid(key, value, "a Soil, a soil name of configs/soils (" + ", ".join(
            list_soils()) + ") or a path to a soil YAML file")
    try:
        return load_soil(value)
    except ConfigNotFoundError as e:
        raise ConfigNotFoundError(f"{key}: {e}") from None
    except ValueError as e:
        raise ValueError(f"{key}: {e}") from None


def goal_outcome(step: Mapping[str, Any], weights: Mapping[str, float], weight: float, *,
                 reached: bool, tipped: bool, slid: bool, stuck: bool,
                 progress_floor: float | None = None) -> tuple[dict[str, float], bool, str | None]:
    """The goal tasks' outcome and reward terms (SlopeTraversal, HillsideTraversal).

    Success: ``reached`` (the goal within its radius), not tipped and not off the terrain
    (``step["off_terrain"]``). A failure, unless a success: tipped, off the terrain, slid back
    or stuck, named in that order of precedence. Terms: ``progress`` = w_progress ×
    ``step["progress"]`` [m], ``energy`` = −w_energy × ``step["energy"]`` [J] / ``weight``
    (m g [N], over 1 m), ``success`` = w_success, ``fail`` = −w_fail. With ``progress_floor``
    (a distance [m], the goal radius) the progress counts only down to it: the decrease of
    max(distance to the goal, ``progress_floor``), so the step that arrives is not paid for
    the overshoot inside the radius and every success earns the same progress. Returns (terms,
    success, the failure's name or None)."""
    off = step["off_terrain"]
    success = reached and not tipped and not off
    failed = (tipped or off or slid or stuck) and not success
    failure = ("tipped" if tipped else "off_terrain" if off else "slid_back" if slid
               else "stuck") if failed else None
    progress = step["progress"]
    if progress_floor is not None:
        d = step["goal_dist"]
        progress = max(d + progress, progress_floor) - max(d, progress_floor)
    terms = {
        "progress": weights["w_progress"] * progress,
        "energy": -weights["w_energy"] * step["energy"] / weight,
        "success": weights["w_success"] if success else 0.0,
        "fail": -weights["w_fail"] if failed else 0.0,
    }
    return terms, success, failure


def _check_rover(value: Any) -> None:
    """``rover`` must be a name of ``configs/rovers`` or a path to a rover YAML file (whether
    one exists is :func:`~wtim_gym.sim.rover_config.load_rover_config`'s to say)."""
    if not (isinstance(value, str | os.PathLike) and os.fspath(value)):
        from wtim_gym.sim.rover_config import list_rovers

        raise invalid("rover", value, "a rover name of configs/rovers (" + ", ".join(
            list_rovers()) + ") or a path to a rover YAML file")


class RoverEnv(gym.Env):
    """Base class; see the task classes for the specification.

    Common config keys (all tasks), with the type and range each accepts:

    ====================  ======================  ==============================================
    key                   default                 type, range: meaning
    ====================  ======================  ==============================================
    rover                 ``"husky"``             text or path: a name of configs/rovers
                                                  (``husky``, ``mer``, ``mer_inch``, ``ugv8``)
                                                  or a rover YAML file
    control               ``"speed"``             ``"speed"`` or ``"torque"``: action → wheel
                                                  speed commands (PI) / wheel torque commands
    drive_interface       ``"wheels"``            ``"wheels"``: one command per driven wheel;
                                                  ``"twist"`` (skid-steer rovers only: no
                                                  steering, no slides): two commands, forward
                                                  u and turn t, each wheel getting
                                                  clip(u ∓ t/2, −1, 1) (left −, right +; t > 0
                                                  turns left), as a skid-steer rover's
                                                  velocity interface (Husky's cmd_vel) drives
                                                  both sides
    control_rate          20.0                    real in [1, 100] [Hz]: agent decisions per
                                                  simulated second
    physics_dt            None                    None or real in [1e-4, 0.02] [s], at most
                                                  1/control_rate: physics step (frame skip
                                                  1/(rate·dt)); None: the rover's
                                                  (``configs/rovers``: 5 ms, MER 2.5 ms), stored
                                                  resolved in ``config``; above 0.005 the soil
                                                  coupling rings (warned)
    gravity               9.80665                 real in (0, 100) [m/s²] (Mars 3.721, Moon
                                                  1.62)
    observation           ``"proprioceptive"``    or ``"privileged"`` (+ slip, sinkage, soil),
                                                  or ``"terrain"`` (+ a local patch of heights
                                                  and sinkage indices around the rover, in its
                                                  heading frame:
                                                  :mod:`wtim_gym.envs.terrain_observation`)
    terrain_observation   9 cells, 0.5 m, 1 m     mapping: ``cells`` integer in [1, 41] (the
                          ahead, no noise         patch is cells × cells points), ``spacing``
                                                  real in [0.05, 5] m, ``ahead`` [−10, 10] m
                                                  (the patch centre ahead of the base),
                                                  ``height_noise`` [0, 10] m and
                                                  ``sinkage_noise`` [0, 10] (Gaussian standard
                                                  deviations); read with ``"terrain"`` only
    domain_randomization  False                   bool (True or False, numpy's too; not text,
                                                  0/1 or None): randomise the soils per episode
    dr_ranges             DEFAULT_DR_RANGES       mapping of soil parameters (c, phi, kc, kphi,
                                                  n, K) to [lo, hi] pairs of reals:
                                                  multiplicative factors in (0, 10]; phi
                                                  additive, in [−0.5, 0.5] rad (φ clipped to
                                                  [0.05, 1.3], n to 3 − n1)
    reward                task-specific           mapping of the task's weights to reals,
                                                  |w| <= 1e6 (each term is in ``info``)
    soil_options          {}                      mapping of ModelOptions fields (keyword
                                                  arguments for the core; each field's type and
                                                  range: ModelOptions'); every soil of the task
                                                  must carry the parameters they need
    slip_sinkage_length   1.0                     real in [0, 1000] [wheel radii]: travel over
                                                  which the slip in Ding's n = n0 + n1|s|
                                                  follows the kinematic slip (0:
                                                  instantaneous; Simulation's doc)
    render_width/height   320 / 240               integer in [16, 4096] [px]: rgb_array frame
                                                  size
    command_rate_limit    None                    None or real in (0, 1000] [1/s]: the drive
                                                  controller's slew-rate limit on each drive
                                                  command (per wheel, or u and t of "twist"),
                                                  in action units per second (from rest to
                                                  full command in 1/limit s; as the
                                                  acceleration limits of ROS's
                                                  diff_drive_controller); observed as
                                                  ``drive_command``. None: the command is the
                                                  action at once
    start_offset          (0, 0, 0)               a sequence of 3 reals, each in [−0.1, 0.1]:
                                                  added to the task's start pose (x [m], y [m],
                                                  yaw [rad]) for perturbation studies
                                                  (docs/reproducibility.md)
    ====================  ======================  ==============================================

    Every value is checked at construction (``gym.make``), before anything is built: a bad
    one, of the wrong type or out of range, raises :class:`ValueError` naming the key and what
    it accepts (the tasks' own keys too, in their docstrings; the checks are
    :mod:`wtim_gym.validation`'s). A bool is never a number (``control_rate=True`` is refused,
    not 1 Hz), and numbers must be finite. Soil keys take a :class:`Soil`, a name of
    ``configs/soils`` or a path to a soil YAML file; the soils are loaded at construction (an
    unknown name is a :class:`~wtim_gym.config.ConfigNotFoundError`, also a ``ValueError``,
    listing the soils there are) and checked against ``soil_options``, and the ``memory``
    mapping is built as a :class:`~wtim_gym.sim.terrain.SoilMemory` there too. ``reset``
    takes no ``options`` (None or ``{}``; anything else is a ``ValueError``): the config holds
    for every episode, and the seed draws what varies between episodes.

    :meth:`obs_index` names the slices of the observation vector.

    ``info`` on every step: ``reward_<term>`` for each reward term (they sum to the reward);
    ``power`` / ``power_regen`` [W] (propulsion bus power, without / with regeneration credited),
    ``energy`` / ``energy_regen`` / ``hotel_energy`` [J] (cumulative in the episode),
    ``distance`` [m] (path length), ``distance_made_good`` [m] (towards the goal), per wheel
    ``slip`` [-] and ``sinkage`` [m] (at the mid-plane; negative where that is above the
    surface), per motor ``motor_current`` [A], ``motor_torque`` [N m, wheel side],
    ``motor_voltage`` [V], ``motor_power`` [W, V·I], ``motor_speed`` [rad/s, motor side],
    ``is_success``, ``off_terrain`` (the base came within ``OFF_TERRAIN_MARGIN`` = 0.5 m of the
    terrain's edge: the episode terminates, never a success), ``diverged`` (False, at reset
    and on every step until the physics diverges: see below), ``time`` [s] (the simulation
    clock; it includes a task's settling before the first step: SinkageEscape's 1 s), and the
    episode
    totals so far ``episode_energy`` [J],
    ``episode_energy_per_metre`` [J/m] and ``episode_cost_of_transport`` [-] (inf until the
    rover has made good > 1 µm; at the last step they are the episode's totals). For a rover
    with wheelbase slides (``mer_inch``) also ``slide_position`` [m], ``slide_work`` [J] (the
    slides' cumulative mechanical work, positive part of force × speed) and ``slide_energy``
    [J] (their electrical energy, ``slide_work`` / the slides' ``efficiency``; part of
    ``energy``, which is the drive motors' and the slides' electrical energy).

    **A diverged physics state** (the simulation raised
    :class:`~wtim_gym.sim.simulation.SimulationError`, or the observation, the base position,
    the energy or a reward term is not finite) ends the episode: ``terminated = True``,
    ``info["diverged"] = True`` (the task counts it as its tip/fail outcome, never a
    success), and a :class:`RuntimeWarning` names what diverged. Nothing non-finite reaches the
    agent: the observation returned is the last finite one (the previous step's, or the
    reset's), a non-finite reward term counts 0 (its ``info["reward_<term>"]`` too); the other
    ``info`` readouts are the state as it is. Call ``reset`` to go on. A non-finite state at
    ``reset`` raises ``SimulationError``.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 20}
    #: config mappings that may gain keys their default lacks (the task checks them)
    OPEN_CONFIG_KEYS: tuple[str, ...] = ()

    # ------------------------------------------------------------------ configuration
    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {
            "rover": "husky",
            "control": "speed",
            "drive_interface": "wheels",
            "control_rate": 20.0,
            "physics_dt": None,
            "gravity": 9.80665,
            "observation": "proprioceptive",
            "domain_randomization": False,
            "dr_ranges": dict(DEFAULT_DR_RANGES),
            "reward": {},
            "soil_options": {},
            "slip_sinkage_length": 1.0,
            "render_width": 320,
            "render_height": 240,
            "start_offset": (0.0, 0.0, 0.0),
            "command_rate_limit": None,
            "terrain_observation": dict(TERRAIN_PATCH_DEFAULTS),
        }

    def __init__(self, render_mode: str | None = None,
                 config: Mapping[str, Any] | str | None = None, **kwargs: Any) -> None:
        super().__init__()
        if isinstance(config, str | Path):
            config = load_env_config(config)
        elif config is not None and not isinstance(config, Mapping):
            raise invalid("config", config, "None, a mapping of config keys, a name of "
                          "configs/envs or a path to an env YAML file")
        cfg = merge_config(self.default_config(), config, self.OPEN_CONFIG_KEYS)
        self.config = merge_config(cfg, kwargs, self.OPEN_CONFIG_KEYS)
        from wtim_gym.sim.rover_config import load_rover_config

        _check_rover(self.config["rover"])
        self.rover_cfg = load_rover_config(self.config["rover"])
        if self.config["physics_dt"] is None:
            self.config["physics_dt"] = self.rover_cfg.physics_dt
        self._validate_config()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}: must be None or one of "
                             f"{self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(self.config["control_rate"]))}
        self.frame_skip = max(1, int(round(1.0 / (self.config["control_rate"]
                                                  * self.config["physics_dt"]))))
        n_drive = len(self.rover_cfg.driven_wheels)
        n_steer = len(self.rover_cfg.steerable_wheels)
        slides = self.rover_cfg.slides
        n_slide = len(slides.joints) if slides is not None else 0
        self.n_drive, self.n_steer, self.n_slide = n_drive, n_steer, n_slide
        self.drive_interface = self.config["drive_interface"]
        twist = self.drive_interface == "twist"
        if twist and (n_steer or n_slide):
            raise ValueError(f"drive_interface = 'twist' is invalid for rover "
                             f"{self.config['rover']!r}: it needs a skid-steer rover (no "
                             f"steerable wheels, no wheelbase slides; this one has {n_steer} "
                             f"and {n_slide}); use 'wheels'")
        #: number of drive commands at the head of the action (2 for "twist")
        self.n_command = 2 if twist else n_drive
        # per driven wheel: -1 left, +1 right (the turn command's sign on it)
        self._turn_sign = np.array([-1.0 if w.side == "left" else 1.0
                                    for w in self.rover_cfg.driven_wheels])
        n_act = self.n_command + n_steer + n_slide
        self._slide_limit = slides.limit if slides is not None else 1.0
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self.terrain_patch: TerrainPatch | None = None
        if self.config["observation"] == "terrain":
            self.terrain_patch = TerrainPatch(
                self.config["terrain_observation"], self.rover_cfg.wheels[0].to_wheel(),
                self.rover_cfg.mass, len(self.rover_cfg.wheels), self.config["gravity"])
        self._obs_dim = self._observation_size()
        self._obs_slices = self.obs_index()
        idx = self._obs_slices
        if not (idx["roll_pitch"].stop == idx["ang_vel"].start
                and idx["ang_vel"].stop == idx["lin_vel"].start):
            raise TypeError("obs_index(): roll_pitch, ang_vel and lin_vel must be contiguous")
        self._obs_attitude_rates = slice(idx["roll_pitch"].start, idx["lin_vel"].stop)
        self._wheel_radii = np.array([ws.radius for ws in self.rover_cfg.wheels])
        self.observation_space = spaces.Box(-np.inf, np.inf, (self._obs_dim,), np.float64)
        self.sim = None
        # the Bullet client every episode's Simulation is built in (connected at the first
        # reset, emptied by each next one; disconnected by close() or with the env)
        self._bullet: BulletConnection | None = None
        self._prev_action = np.zeros(n_act)
        # the drive commands after the slew-rate limit (action units), the drive's own state
        self._drive_command = np.zeros(self.n_command)
        limit = self.config["command_rate_limit"]
        self._command_step = None if limit is None else float(limit) / self.config["control_rate"]
        self._steer_limit = math.radians(30.0)
        self._omega_max = self.rover_cfg.nominal_wheel_speed
        from wtim_gym.sim.motor import MotorBank

        bank = MotorBank.from_rover_config(self.rover_cfg)
        self._torque_max = np.asarray(bank.k_t * bank.I_max * bank.N * bank.eta, dtype=float)
        self._current_max = np.asarray(bank.I_max, dtype=float)

    def _validate_config(self) -> None:
        """Check every common key's type and range (a ValueError naming the key and what it
        accepts); build :attr:`options` from ``soil_options``. The tasks extend this with their
        own keys and resolve their soils (:meth:`_resolve_soil`)."""
        c = self.config
        self._soils: dict[str, Soil] = {}
        check_choice(c, "control", CONTROL_MODES)
        check_choice(c, "drive_interface", DRIVE_INTERFACES)
        check_choice(c, "observation", OBSERVATION_SETS)
        check_terrain_patch(c)
        check_real(c, "control_rate", 1.0, 100.0, "Hz")
        check_real(c, "physics_dt", 1e-4, 0.02, "s", why=" (None: the rover's)")
        check_slip_sinkage_length(c["slip_sinkage_length"])
        check_gravity(c["gravity"])
        if c["physics_dt"] * c["control_rate"] > 1.0:
            raise ValueError(f"physics_dt = {c['physics_dt']!r} s is invalid: must not exceed "
                             f"the control period 1/control_rate = {1.0 / c['control_rate']:g} s")
        check_bool(c, "domain_randomization")
        check_mapping(c, "dr_ranges", "of soil parameter names to (lo, hi) ranges")
        for k in c["dr_ranges"]:
            if k not in DEFAULT_DR_RANGES:
                raise ValueError(f"dr_ranges.{k}: unknown soil parameter; valid: "
                                 f"{sorted(DEFAULT_DR_RANGES)}")
            if k == "phi":  # added to the friction angle [rad]
                check_pair(c, "dr_ranges.phi", -0.5, 0.5, "rad")
            else:  # factors on the soil's value
                check_pair(c, f"dr_ranges.{k}", 0.0, 10.0, lo_open=True)
        check_mapping(c, "reward", "of reward weight names to numbers")
        for k in c["reward"]:
            check_real(c, f"reward.{k}", -1e6, 1e6)
        self.options = self._model_options()
        check_real(c, "command_rate_limit", 0.0, 1000.0, "1/s", lo_open=True, allow_none=True)
        check_int(c, "render_width", 16, 4096, "px")
        check_int(c, "render_height", 16, 4096, "px")
        offset = c["start_offset"]
        if not (isinstance(offset, list | tuple) and len(offset) == 3):
            raise invalid("start_offset", offset, "(x [m], y [m], yaw [rad]), each a real "
                          "number in [-0.1, 0.1]")
        for part, value in zip(("x", "y", "yaw"), offset, strict=True):
            check_value(value, f"start_offset.{part}", -0.1, 0.1, "rad" if part == "yaw" else "m")

    def _model_options(self) -> ModelOptions:
        """``soil_options`` as :class:`ModelOptions` (errors naming ``soil_options``)."""
        opts = check_mapping(self.config, "soil_options", "of ModelOptions fields")
        fields = [f.name for f in dataclasses.fields(ModelOptions) if f.init]
        for k in opts:
            if k not in fields:
                raise ValueError(f"soil_options.{k}: unknown ModelOptions field; valid: "
                                 f"{', '.join(fields)}")
        try:
            return ModelOptions(**opts)
        except ValueError as e:
            raise ValueError(f"soil_options: {e}") from None

    def _resolve_soil(self, key: str, value: Any = _UNSET) -> Soil:
        """The soil of the config key ``key`` (``value``: given instead of looked up, for an
        entry of a list such as ``soils[1]``), loaded once at construction and checked against
        ``soil_options``; kept in ``self._soils[key]`` for the episodes' terrains."""
        soil = resolve_soil(config_value(self.config, key) if value is _UNSET else value, key)
        try:
            soil.check(self.options)
        except ValueError as e:
            raise ValueError(f"{key} ({soil.name or 'a Soil'}) does not fit soil_options: "
                             f"{e}") from None
        self._soils[key] = soil
        return soil

    def _check_memory(self) -> None:
        """``memory`` must be a mapping of :class:`~wtim_gym.sim.terrain.SoilMemory` fields
        whose values SoilMemory accepts."""
        from wtim_gym.sim.terrain import SoilMemory

        fields = {f.name for f in dataclasses.fields(SoilMemory)}
        mem = check_mapping(self.config, "memory", "of SoilMemory fields")
        for k in mem:
            if k not in fields:
                raise ValueError(f"memory.{k}: unknown SoilMemory field; valid: "
                                 f"{', '.join(sorted(fields))}")
        try:
            SoilMemory(**mem)
        except ValueError as e:
            raise ValueError(f"memory: {e}") from None

    def _check_slip_sinkage(self, n1_key: str, soil_key: str) -> None:
        """Ding's n = n0 + n1 |s| of the soil at ``soil_key`` with the n1 at ``n1_key`` (None:
        the soil's own) must stay <= MAX_SINKAGE_EXPONENT."""
        c = self.config
        n1 = c[n1_key]
        if n1 is None:
            return
        n0 = self._soils[soil_key].n
        if n0 + n1 > MAX_SINKAGE_EXPONENT:
            raise ValueError(f"{n1_key} = {n1!r} is invalid for {soil_key} {c[soil_key]!r} "
                             f"(n = {n0:g}): n + {n1_key} must be <= {MAX_SINKAGE_EXPONENT:g}, "
                             f"so {n1_key} in [0, {MAX_SINKAGE_EXPONENT - n0:g}]")

    # ------------------------------------------------------------------ task hooks
    def _make_terrain(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def _start_pose(self) -> tuple[float, float, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _goal(self) -> np.ndarray:  # pragma: no cover - abstract
        """Goal position (x, y) in the world [m]."""
        raise NotImplementedError

    def _prepare_episode(self) -> None:
        """Task hook after the rover is placed (e.g. dig it in)."""

    def _reward(self, action: np.ndarray, step: dict[str, Any]) -> tuple[dict[str, float], bool]:
        """Reward terms and whether the episode terminated (physical outcome)."""
        raise NotImplementedError  # pragma: no cover

    # ------------------------------------------------------------------ episode
    def _randomised_soils(self, soils: list[Soil]) -> list[Soil]:
        if not self.config["domain_randomization"]:
            return soils
        rng = self.np_random
        out = []
        for s in soils:
            kw = {}
            for k, (lo, hi) in self.config["dr_ranges"].items():
                val = getattr(s, k)
                kw[k] = val + rng.uniform(lo, hi) if k == "phi" else val * rng.uniform(lo, hi)
            kw["phi"] = min(max(kw.get("phi", s.phi), 0.05), 1.3)
            if "n" in kw:  # the core's range of Ding's exponent at full slip: n + n1 <= 3
                skid = s.n1 if s.n2 is None else s.n2  # and n + n2 <= 3 at full skid
                kw["n"] = min(kw["n"], MAX_SINKAGE_EXPONENT - max(s.n1, skid))
            out.append(dataclasses.replace(s, **kw))
        return out

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options:  # None or {} (what wrappers and vector envs pass): nothing is read from it
            raise ValueError(f"reset options {sorted(options)!r} are not supported: the task is "
                             "configured when the environment is made (gym.make(id, key=value) "
                             "or config=...), the same for every episode")
        super().reset(seed=seed)
        from wtim_gym.sim.simulation import Simulation

        if self.sim is not None:
            self.sim.close()
            self.sim = None
        if self._bullet is None or self._bullet.client is None:
            self._bullet = BulletConnection(gui=self.render_mode == "human")
        terrain = self._make_terrain()
        self.terrain = terrain
        x, y, yaw = self._start_pose()
        dx, dy, dyaw = (float(v) for v in self.config["start_offset"])
        start = (x + dx, y + dy, yaw + dyaw)
        if self.terrain_patch is not None:
            self.terrain_patch.prepare(terrain)
        self.sim = Simulation(self.rover_cfg, terrain, options=self.options,
                              dt=self.config["physics_dt"], control=self.config["control"],
                              start=start, gui=self.render_mode == "human",
                              gravity=self.config["gravity"],
                              slip_sinkage_length=self.config["slip_sinkage_length"],
                              client=self._bullet.client)
        self._prepare_episode()
        self.goal = np.asarray(self._goal(), dtype=float)
        self._prev_action[...] = 0.0
        self._drive_command[...] = 0.0
        self._steps = 0
        pos = np.asarray(self.sim.base_position())
        self._start_xy = pos[:2].copy()
        self._start_goal_dist = math.hypot(self.goal[0] - pos[0], self.goal[1] - pos[1])
        self._last_goal_dist = self._start_goal_dist
        self._energy_prev = 0.0
        self._off_terrain = False
        self._diverged = False
        with self.sim.cached_readout():
            obs = self._observation()
            if not math.isfinite(obs.sum()):
                bad = self._nonfinite_parts(obs, 0.0, 0.0)
                raise SimulationError(f"non-finite {', '.join(bad)} at reset: the episode's "
                                      "start state diverged (settling on this soil)")
            self._last_obs = obs.copy()
            return obs, self._info({}, False)

    def step(self, action):
        if self.sim is None:
            raise gym.error.ResetNeeded("call reset() before step() (and again after close())")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        vals = a.tolist()  # (scalar checks and clipping: numpy's per-call cost dominates here)
        if not all(map(math.isfinite, vals)):
            raise ValueError(f"action must be finite, got {vals}")
        a = np.array([-1.0 if v < -1.0 else (1.0 if v > 1.0 else v) for v in vals])
        self._apply_action(a)
        sim = self.sim
        snap, error = None, None
        try:
            snap = sim.step_and_snapshot(self.frame_skip)
        except SimulationError as exc:
            error = exc
        self._steps += 1
        with sim.cached_readout(snap):
            return self._finish_step(a, error)

    def _finish_step(self, a: np.ndarray, error: SimulationError | None):
        sim = self.sim
        pos = sim.snapshot().position
        goal_dist = math.hypot(self.goal[0] - pos[0], self.goal[1] - pos[1])
        energies = sim.power.propulsion_energies()
        energy = energies[0]
        self._prev_action[...] = a
        obs = self._observation()
        # a non-finite state (NaN or inf anywhere the observation or reward reads it) is the
        # physics diverging, like a SimulationError: reported, never handed to the agent
        bad = ([] if math.isfinite(obs.sum() + goal_dist + energy)
               else self._nonfinite_parts(obs, goal_dist, energy))
        diverged = error is not None or bool(bad)
        off = math.isfinite(pos[0] + pos[1]) and not sim.terrain.contains(pos[0], pos[1],
                                                                           OFF_TERRAIN_MARGIN)
        self._off_terrain = off
        step = {"goal_dist": goal_dist, "progress": self._last_goal_dist - goal_dist,
                "energy": energy - self._energy_prev, "diverged": diverged, "off_terrain": off}
        terms, terminated = self._reward(a, step)
        reward = float(sum(terms.values()))
        if not math.isfinite(reward):  # a term the observation does not show (e.g. the slip)
            bad += [f"reward_{k}" for k, v in terms.items() if not math.isfinite(v)]
            terms = {k: (v if math.isfinite(v) else 0.0) for k, v in terms.items()}
            reward = float(sum(terms.values()))
            diverged = True
        if diverged or off:
            terminated = True
        self._last_goal_dist = goal_dist
        self._energy_prev = energy
        self._diverged = diverged
        if diverged:
            obs = self._last_obs.copy()
            self._warn_diverged(error, bad)
        else:
            self._last_obs = obs.copy()
        info = self._info(terms, bool(terminated), energies)
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(terminated), False, info

    def _nonfinite_parts(self, obs: np.ndarray, goal_dist: float, energy: float) -> list[str]:
        """Names of what is not finite: observation entries (:meth:`obs_index`'s keys), the
        base position, the energy meter."""
        bad = [f"observation {k!r}" for k, sl in self._obs_slices.items()
               if not np.isfinite(obs[sl]).all()]
        if not math.isfinite(goal_dist):
            bad.append("position")
        if not math.isfinite(energy):
            bad.append("energy")
        return bad

    def _warn_diverged(self, error: SimulationError | None, bad: list[str]) -> None:
        name = self.spec.id if getattr(self, "spec", None) is not None else type(self).__name__
        what = (f"the simulation raised SimulationError ({error})" if error is not None
                else f"non-finite {', '.join(bad)}")
        warnings.warn(f"{name}: the physics diverged at step {self._steps} (t = "
                      f"{self.sim.time:.4g} s): {what}; the episode ends (terminated, "
                      "info['diverged'] = True), the observation returned is the last finite "
                      "one and non-finite reward terms count 0", RuntimeWarning, stacklevel=4)

    @property
    def start_position(self) -> np.ndarray:
        """World (x, y) [m] of the base at the episode's start (after the task's settling), a
        copy; the distance made good is measured from it."""
        return self._start_xy.copy()

    @property
    def wheel_speed_scale(self) -> float:
        """Wheel speed [rad/s] that a drive command of 1 asks for under ``control="speed"``
        (the rover's nominal wheel speed); the observation's wheel speeds are divided by it."""
        return float(self._omega_max)

    @property
    def wheel_torque_scale(self) -> np.ndarray:
        """Wheel torque [N m] per driven wheel that a drive command of 1 asks for under
        ``control="torque"``: each motor's k_t · I_max · gear ratio · efficiency (a copy)."""
        return self._torque_max.copy()

    def command_from_wheels(self, wheels: np.ndarray) -> np.ndarray:
        """The drive part of an action (its first :attr:`n_command` entries) that commands the
        driven wheels ``wheels`` (action units, one per driven wheel): the same for
        ``drive_interface="wheels"``; for ``"twist"`` (u, t) = (the mean over the wheels, the
        right side's mean minus the left's), exact for equal commands per side."""
        w = np.asarray(wheels, dtype=float).reshape(-1)
        if w.shape != (self.n_drive,):
            raise ValueError(f"wheels must have shape ({self.n_drive},), got {w.shape}")
        if self.drive_interface == "wheels":
            return w.copy()
        right = self._turn_sign > 0
        return np.array([float(w.mean()), float(w[right].mean() - w[~right].mean())])

    def _apply_action(self, a: np.ndarray) -> None:
        drive = a[: self.n_command]
        if self._command_step is not None:  # the drive's slew-rate limit, per control step
            cmd, du = self._drive_command, self._command_step
            drive = cmd + np.clip(drive - cmd, -du, du)
        self._drive_command[...] = drive
        if self.drive_interface == "twist":
            drive = np.clip(drive[0] + 0.5 * drive[1] * self._turn_sign, -1.0, 1.0)
        if self.config["control"] == "speed":
            self.sim.set_wheel_commands(drive * self._omega_max)
        else:
            self.sim.set_wheel_commands(drive * self._torque_max)
        ns = self.n_command + self.n_steer
        if self.n_steer:
            self.sim.set_steering(a[self.n_command:ns] * self._steer_limit)
        if self.n_slide:  # position targets, reached at the actuators' own rate limit
            self.sim.set_slides(a[ns:] * self._slide_limit)

    # ------------------------------------------------------------------ observation
    def _observation_size(self) -> int:
        n_w = len(self.rover_cfg.wheels)
        n_act = self.n_command + self.n_steer + self.n_slide
        n = 2 + 3 + 3 + self.n_drive + self.n_drive + n_act + 2 + self.n_slide
        if self.config["command_rate_limit"] is not None:
            n += self.n_command
        if self.config["observation"] == "privileged":
            n += 2 * n_w + 6
        if self.terrain_patch is not None:
            n += 2 * self.terrain_patch.size
        return n

    def obs_index(self) -> dict[str, slice]:
        """Slices of the observation vector by name (for scripted controllers and analysis).

        Keys: ``roll_pitch``, ``ang_vel``, ``lin_vel`` (body frame), ``wheel_speed`` (/ ω_nom),
        ``motor_current`` (/ I_max), ``prev_action``, ``goal``, and for a rover with wheelbase
        slides (``mer_inch``) ``slide`` (their positions / stroke); with a
        ``command_rate_limit`` ``drive_command`` (the drive commands after the limit, in action
        units: one per driven wheel, or u and t of ``"twist"``); with ``"privileged"`` also
        ``slip``, ``sinkage`` (/ r) and ``soil``; with ``"terrain"`` ``terrain_height`` [m]
        and ``terrain_sinkage`` [-] (cells² entries each, row-major from back to front and
        right to left: :mod:`wtim_gym.envs.terrain_observation`); tasks may add keys
        (TractionControl: ``target_speed``).
        """
        nd, nw = self.n_drive, len(self.rover_cfg.wheels)
        na = self.n_command + self.n_steer + self.n_slide
        sizes = [("roll_pitch", 2), ("ang_vel", 3), ("lin_vel", 3), ("wheel_speed", nd),
                 ("motor_current", nd), ("prev_action", na), ("goal", 2)]
        if self.n_slide:
            sizes.append(("slide", self.n_slide))
        if self.config["command_rate_limit"] is not None:
            sizes.append(("drive_command", self.n_command))
        if self.config["observation"] == "privileged":
            sizes += [("slip", nw), ("sinkage", nw), ("soil", 6)]
        if self.terrain_patch is not None:
            sizes += [("terrain_height", self.terrain_patch.size),
                      ("terrain_sinkage", self.terrain_patch.size)]
        out, i = {}, 0
        for name, n in sizes:
            out[name] = slice(i, i + n)
            i += n
        return out

    def _observation(self) -> np.ndarray:
        sim = self.sim
        snap = sim.snapshot()
        obs = np.empty(self._obs_dim)
        idx = self._obs_slices
        # roll_pitch, ang_vel, lin_vel: 8 contiguous entries (obs_index's order), in one go
        obs[self._obs_attitude_rates] = (snap.rpy[:2] + snap.body_angular_velocity
                                         + snap.body_linear_velocity)
        obs[idx["wheel_speed"]] = snap.wheel_speeds / self._omega_max
        obs[idx["motor_current"]] = snap.motor[:, MOTOR_CURRENT] / self._current_max
        obs[idx["prev_action"]] = self._prev_action
        m, pos = snap.matrix, snap.position  # the goal in the body frame: R^T (dx, dy, 0)[:2]
        dx, dy = self.goal[0] - pos[0], self.goal[1] - pos[1]
        g = idx["goal"].start
        obs[g] = m[0] * dx + m[3] * dy
        obs[g + 1] = m[1] * dx + m[4] * dy
        if self.n_slide:
            obs[idx["slide"]] = snap.slide_positions / self._slide_limit
        if self._command_step is not None:
            obs[idx["drive_command"]] = self._drive_command
        if self.config["observation"] == "privileged":
            s = sim.terrain.soil_at(pos[0], pos[1])
            obs[idx["slip"]] = snap.slip
            obs[idx["sinkage"]] = snap.sinkage / self._wheel_radii
            obs[idx["soil"]] = (s.c / 1e3, s.phi, s.n, math.log10(max(s.kphi, 1.0)),
                                math.copysign(math.log10(1.0 + abs(s.kc)), s.kc), s.K * 100.0)
        if self.terrain_patch is not None:  # in the heading frame: yaw of R's first column
            self.terrain_patch.fill(obs[idx["terrain_height"]], obs[idx["terrain_sinkage"]],
                                    sim.terrain, pos[0], pos[1], math.atan2(m[3], m[0]),
                                    self.np_random)
        self._extra_observation(obs)
        return obs

    def _extra_observation(self, obs: np.ndarray) -> None:
        """Task hook: fill the task's own observation entries (beyond :meth:`obs_index`'s
        common keys) in place."""

    # ------------------------------------------------------------------ info
    def _info(self, terms: dict[str, float], terminated: bool,
              energies: tuple[float, float] | None = None) -> dict[str, Any]:
        """``info`` of the present state; ``energies``: the power meter's
        ``propulsion_energies()`` if the caller has them."""
        sim = self.sim
        snap = sim.snapshot()
        pm = sim.power
        pos = snap.position
        made_good = self._start_goal_dist - math.hypot(self.goal[0] - pos[0],
                                                       self.goal[1] - pos[1])
        energy, energy_regen = energies if energies is not None else pm.propulsion_energies()
        ms = snap.motor
        info: dict[str, Any] = {f"reward_{k}": float(v) for k, v in terms.items()}
        moved = made_good > 1e-6
        info.update({
            "power": float(pm.power),
            "power_regen": float(pm.power_regen),
            "energy": energy,
            "energy_regen": energy_regen,
            "hotel_energy": pm.hotel_energy,
            "distance": pm.distance,
            "distance_made_good": made_good,
            "slip": snap.slip,
            "sinkage": snap.sinkage,
            "motor_current": ms[:, MOTOR_CURRENT],
            "motor_torque": ms[:, MOTOR_TORQUE],
            "motor_voltage": ms[:, MOTOR_VOLTAGE],
            "motor_power": ms[:, MOTOR_POWER],
            "motor_speed": ms[:, MOTOR_OMEGA],
            "is_success": bool(getattr(self, "_success", False)),
            "off_terrain": bool(getattr(self, "_off_terrain", False)),
            "diverged": bool(getattr(self, "_diverged", False)),
            "episode_energy": energy,
            "episode_energy_per_metre": energy / made_good if moved else math.inf,
            "episode_cost_of_transport": energy / (self.rover_cfg.mass * sim.gravity
                                                   * made_good) if moved else math.inf,
            "time": sim.time,
        })
        if self.n_slide:
            info["slide_position"] = snap.slide_positions
            info["slide_work"] = sim.slide_work
            info["slide_energy"] = sim.slide_energy
        return info

    # ------------------------------------------------------------------ render / close
    def render(self):
        if self.render_mode is None or self.sim is None:
            return None
        if self.render_mode == "rgb_array":
            return self.sim.render(self.config["render_width"], self.config["render_height"])
        # human: the GUI shows the client; keep the camera on the rover and the ruts fresh
        sim = self.sim
        if sim.heightfield_stale:
            sim.refresh_heightfield()
        sim.p.resetDebugVisualizerCamera(3.0, 45.0, -25.0, sim.base_position(),
                                         physicsClientId=sim.cid)
        return None

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None
        if self._bullet is not None:
            self._bullet.close()
            self._bullet = None

    # pickling (spawn-safe vector envs): rebuild from the config
    def __getstate__(self) -> dict[str, Any]:
        return {"render_mode": self.render_mode, "config": self.config,
                "spec": getattr(self, "spec", None)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(render_mode=state["render_mode"], config=state["config"])
        if state.get("spec") is not None:
            self.spec = state["spec"]

