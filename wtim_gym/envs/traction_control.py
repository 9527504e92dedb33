"""TractionControl-v0: hold a commanded speed over changing soils with least slip and energy."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wtim_gym.envs.base import TWIST_DRIVE, RoverEnv
from wtim_gym.envs.config_checks import check_bool, check_pair, check_real, check_terrain_grid
from wtim_gym.sim.terrain import SoilMemory, Terrain

__all__ = ["TractionControlEnv", "TractionControlV1Env"]

# the terrain runs this far behind the start (x = 0) and beyond the course's end [m]; the
# strips count from its beginning
RUN_UP = 3.0


class TractionControlEnv(RoverEnv):
    r"""Traction control over a course of changing soils (``wtim_gym/TractionControl-v0``).

    **Scenario.** A level course along +x made of strips of the soils in ``soils``, each
    ``strip_length`` m long in a seeded random order (a new order every episode). The rover must
    hold the forward speed ``target_speed`` [m/s] with per-wheel torque commands (the default
    ``control="torque"``), with the least slip and energy: the classic traction-control problem.

    **Success**: the base reaches the end of the course (``course_length`` m).
    **Termination**: success, tipping over, leaving the terrain (``info["off_terrain"]``), or
    the physics diverging (``info["diverged"]``, with the tip penalty; RoverEnv's doc).
    **Truncation**: ``max_episode_steps = 1000``
    (50 s at the default 20 Hz; the course takes 40 s at the target speed).

    **Action**: per driven wheel a torque ``a · τ_max`` [N m] (or a speed with
    ``control="speed"``), then steering (MER) and slide targets (``mer_inch``) as in
    SinkageEscape-v0. **Observation**: as the other tasks, plus the target speed [m/s] (1).

    **Reward** (each term in ``info["reward_<term>"]``):
    ``speed`` = ``−w_speed · (v_x − v_target)² · Δt`` [(m/s)² s] (body-frame forward speed,
    Δt = 1/control_rate the control period, so the return does not depend on the rate);
    ``slip`` = ``−w_slip ·`` mean over wheels of slip² ``· Δt``; ``energy`` = ``−w_energy ·``
    energy this step / (m g · 1 m); ``success`` = ``+w_success``; ``tip`` = ``−w_tip``; and
    when the ``reward`` mapping has ``w_progress`` (v1), ``progress`` = ``w_progress ·``
    decrease of the distance to the course's end [m].

    **Task config keys**: ``soils`` (["wong_lete_sand", "wong_dry_sand", "paper_table3_fjs1",
    "lunar_nominal"]), ``strip_length`` (4.0 m), ``course_length`` (24.0 m), ``target_speed``
    (0.6 m/s), ``target_speed_range`` (None; [lo, hi] m/s draws a target per strip at reset, the
    observation and the ``speed`` term then use the target of the strip under the base;
    :meth:`target_speed`), ``off_terrain_fails`` (False; True: leaving the terrain is a failure
    and pays the tip penalty), ``terrain_spacing`` (0.05 m), ``tip_angle`` (50°), ``memory``
    (SoilMemory fields: the library's defaults, dig_rate 2e-3, dig_slip0 0.2, max_dig 0.3 m,
    spoil_length 1; ``compaction`` False: the calibration's, True keeps the multi-pass
    compaction memory).
    Types and valid ranges, checked at ``gym.make`` (else ``ValueError`` naming the key, an
    entry of ``soils`` as ``soils[i]``; a bool is not a number): ``soils`` a non-empty list (or
    tuple) of :class:`~wtim_gym.terramechanics.Soil` objects, names of ``configs/soils`` or
    paths to soil YAML files (loaded at construction; an unknown name is a
    ``ConfigNotFoundError`` listing the names); reals: ``strip_length`` [0.1, 1000] m,
    ``course_length`` (0, 1000] m, ``target_speed`` (0, 5] m/s, ``target_speed_range`` None or
    two reals in (0, 5] m/s with lo <= hi, ``off_terrain_fails`` a bool, ``terrain_spacing``
    (0.005, 0.5] m and at most 4e6 samples, ``tip_angle`` (0, 180]; ``memory`` a mapping of
    :class:`~wtim_gym.sim.terrain.SoilMemory` fields (reals in SoilMemory's ranges,
    ``compaction`` a bool); ``reward`` a mapping of ``w_speed``, ``w_slip``, ``w_energy``,
    ``w_success``, ``w_tip`` (and in v1 ``w_progress``) to reals in [−1e6, 1e6].
    """

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg.update({
            "control": "torque",
            "soils": ["wong_lete_sand", "wong_dry_sand", "paper_table3_fjs1", "lunar_nominal"],
            "strip_length": 4.0,
            "course_length": 24.0,
            "target_speed": 0.6,
            "target_speed_range": None,
            "off_terrain_fails": False,
            "terrain_spacing": 0.05,
            "tip_angle": 50.0,
            "memory": {"dig_rate": 2e-3, "dig_slip0": 0.2, "max_dig": 0.3, "spoil_length": 1.0,
                       "compaction": False},
            "reward": {"w_speed": 1.0, "w_slip": 0.5, "w_energy": 1.0, "w_success": 5.0,
                       "w_tip": 10.0},
        })
        return cfg

    def _validate_config(self) -> None:
        super()._validate_config()
        c = self.config
        soils = c["soils"]
        if isinstance(soils, str) or not isinstance(soils, list | tuple) or not soils:
            raise ValueError(f"soils = {soils!r} is invalid: must be a list of one or more soil "
                             "names (configs/soils) or Soil objects")
        self._course_soils = [self._resolve_soil(f"soils[{i}]", s) for i, s in enumerate(soils)]
        check_real(c, "strip_length", 0.1, 1000.0, "m")
        check_real(c, "course_length", 0.0, 1000.0, "m", lo_open=True)
        check_real(c, "target_speed", 0.0, 5.0, "m/s", lo_open=True)
        check_bool(c, "off_terrain_fails")
        if c["target_speed_range"] is not None:
            check_pair(c, "target_speed_range", 0.0, 5.0, "m/s", lo_open=True,
                       why=" (or None: target_speed on every strip)")
        check_terrain_grid(c, float(c["course_length"]) + 2.0 * RUN_UP, 4.0)
        check_real(c, "tip_angle", 0.0, 180.0, "deg", lo_open=True)
        self._check_memory()

    def _observation_size(self) -> int:
        return super()._observation_size() + 1

    def obs_index(self) -> dict[str, slice]:
        idx = super().obs_index()
        n = super()._observation_size()
        idx["target_speed"] = slice(n, n + 1)
        return idx

    def _extra_observation(self, obs: np.ndarray) -> None:
        obs[self._obs_slices["target_speed"]] = self.target_speed()

    def target_speed(self) -> float:
        """The target forward speed [m/s] where the base is now: ``target_speed``, or with a
        ``target_speed_range`` the target of the strip under the base (drawn per strip at
        reset; the first strip's before the course, the last one's beyond it)."""
        if self._strip_targets is None:
            return float(self.config["target_speed"])
        x = self.sim.snapshot().position[0]
        k = int((x + RUN_UP) // self.config["strip_length"])
        return float(self._strip_targets[min(max(k, 0), len(self._strip_targets) - 1)])

    def _make_terrain(self) -> Terrain:
        c = self.config
        soils = self._randomised_soils(list(self._course_soils))
        L = c["course_length"] + 2.0 * RUN_UP
        h = c["terrain_spacing"]
        nx, ny = int(round(L / h)) + 1, int(round(4.0 / h)) + 1
        x = np.arange(nx) * h - RUN_UP
        n_strips = int(math.ceil(L / c["strip_length"])) + 1
        order = self.np_random.integers(0, len(soils), n_strips)
        strip = np.clip(((x + RUN_UP) // c["strip_length"]).astype(int), 0, n_strips - 1)
        smap = np.repeat(order[strip][None, :], ny, axis=0).astype(np.int32)
        self.strip_soils = [soils[i].name for i in order]
        rng_range = c["target_speed_range"]
        self._strip_targets = (None if rng_range is None else
                               self.np_random.uniform(rng_range[0], rng_range[1], n_strips))
        return Terrain(np.zeros((ny, nx)), h, soils, smap, origin=(-RUN_UP, -2.0),
                       memory=SoilMemory(**c["memory"]))

    def _start_pose(self) -> tuple[float, float, float]:
        return (0.0, 0.0, 0.0)

    def _goal(self) -> np.ndarray:
        return np.array([self.config["course_length"], 0.0])

    def _prepare_episode(self) -> None:
        self._success = False
        self._tip_cos = math.cos(math.radians(self.config["tip_angle"]))
        self.sim.step(int(round(0.5 / self.sim.dt)))
        self.sim.reset_meters()

    def _reward(self, action: np.ndarray, step: dict[str, Any]) -> tuple[dict[str, float], bool]:
        c, w, sim = self.config, self.config["reward"], self.sim
        snap = sim.snapshot()
        vx = snap.body_linear_velocity[0]
        slip = snap.slip
        tipped = snap.matrix[8] < self._tip_cos or step["diverged"]  # R[2, 2]: body z . up
        if c["off_terrain_fails"] and step["off_terrain"]:
            tipped = True  # a failure like tipping over: the tip penalty
        self._success = (snap.position[0] >= self.goal[0] and not tipped
                         and not step["off_terrain"])
        mg = self.rover_cfg.mass * sim.gravity
        terms = {
            "speed": -w["w_speed"] * (vx - self.target_speed()) ** 2 / c["control_rate"],
            "slip": -w["w_slip"] * float(np.mean(slip ** 2)) / c["control_rate"],
            "energy": -w["w_energy"] * step["energy"] / mg,
            "success": w["w_success"] if self._success else 0.0,
            "tip": -w["w_tip"] if tipped else 0.0,
        }
        if "w_progress" in w:  # v1: pays the course, so that ending early forgoes its rest
            terms["progress"] = w["w_progress"] * step["progress"]
        return terms, self._success or tipped


class TractionControlV1Env(TractionControlEnv):
    """Traction control with a target speed per strip (``wtim_gym/TractionControl-v1``).

    The course, observation, reward and termination of :class:`TractionControlEnv` (its
    docstring is the specification), with these changes:

    * **Action** ``Box(-1, 1, (2,))``: ``control="speed"`` and ``drive_interface="twist"``, a
      forward command u and a turn command t; each wheel's speed command is
      clip(u ∓ t/2, −1, 1) · ω_nom (left −, right +), with the slew-rate limit
      ``command_rate_limit = 2`` per second (observed as ``drive_command``).
    * **A target speed per strip**, drawn at reset uniformly from ``target_speed_range`` =
      [0.3, 0.9] m/s; the observation's ``target_speed`` is the target of the strip under the
      base, and the ``speed`` reward term compares with it. The course is 16 m (four 4 m
      strips) and the time limit 1200 steps (60 s at 20 Hz): at 0.3 m/s on every strip the
      course takes 53 s.
    * **Reward weight** ``w_speed = 20`` (v0: 1), so that the tracking error, not the energy
      (nearly the same for every controller that finishes), decides the return.
    * **Leaving the terrain is a failure** (``off_terrain_fails=True``: the tip penalty), and a
      ``progress`` term ``w_progress = 2`` per metre of progress towards the course's end
      (``info["reward_progress"]``). In v0 every term but the success bonus is a cost, so an
      episode that ends early pays less; PPO found both ways out (docs/benchmark.md).

    Why (measured in ``docs/benchmark.md``): on v0 full throttle scored as well as the
    reference; with a target that changes along the course no constant command tracks it.

    Config keys: :class:`TractionControlEnv`'s, with the defaults above;
    ``target_speed_range`` (None in v0: ``target_speed`` on every strip) two reals in
    (0, 5] m/s, lo <= hi.

    **Version History**

    * v1: speed control through the twist interface with a slew-rate limit, a target speed
      per strip, a 16 m course, 60 s time limit, w_speed 20, leaving the terrain fails, a
      progress term.
    * v0: per-wheel torque commands, one target speed, 24 m, 50 s.
    """

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg.update({
            "control": "speed",
            **TWIST_DRIVE,
            "course_length": 16.0,
            "target_speed_range": [0.3, 0.9],
            "reward": {**cfg["reward"], "w_speed": 20.0, "w_progress": 2.0},
            "off_terrain_fails": True,
        })
        return cfg
