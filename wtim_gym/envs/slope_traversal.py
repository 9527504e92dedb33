"""SlopeTraversal-v0: reach a goal up (or across) a soft-soil slope with the least energy."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from wtim_gym.envs.base import TWIST_DRIVE, RoverEnv, goal_outcome
from wtim_gym.envs.config_checks import (
    check_goal_termination,
    check_pair,
    check_real,
    check_terrain_size,
)
from wtim_gym.sim.terrain import Terrain

__all__ = ["SlopeTraversalEnv", "SlopeTraversalV1Env", "SlopeTraversalV2Env"]


class SlopeTraversalEnv(RoverEnv):
    r"""Energy-efficient slope traversal (``wtim_gym/SlopeTraversal-v0``).

    **Scenario.** A plane of ``soil`` (default Wong's LETE sand) rising at ``slope`` towards +x.
    Unless ``slope_deg`` is set, the angle is drawn per episode uniformly from
    ``slope_range_deg`` (default 3–7°, where both heuristics reach the goal within the 30 s
    episodes; the rover starts on the slope, and on LETE with ``soil_n1`` = 1 full throttle
    climbs up to 12° in about 10 s while the slip controller needs 12 s at 8° and 40–44 s at
    10–12°, beyond the episode; the Husky's steady limit in Wong dry sand is ≈ 9°).
    ``soil_n1`` (default 1.0) replaces the soil's Ding slip-sinkage coefficient,
    n = n0 + n1·|s|: the soil softens under a slipping wheel, so spinning the wheels sinks and
    bulldozes (with the soil memory's digging) and costs energy — the slip-limited controller
    climbs cheaper per metre than full throttle (docs/environments.md); ``None`` keeps the
    soil's own n1. The rover starts ``start_distance`` m below the goal (horizontal), heading
    +x; ``goal_offset`` (m, along y) puts the goal across as well as up the slope. Switchbacks
    (``agents.heuristics.SwitchbackPolicy``) did not pay off for the skid-steer Husky: 37–85 %
    more energy at 8–12°, and out of time at 14° where straight driving arrives
    (docs/environments.md).

    **Success**: the base comes within ``goal_radius`` m of the goal (horizontal distance).

    **Failure modes** (terminated, with the ``fail`` penalty): tipping over (tilt beyond
    ``tip_angle``); leaving the terrain (``"off_terrain"``: within 0.5 m of its edge); sliding
    back more than ``slide_limit`` m below the best progress; stuck —
    less than ``stuck_progress`` m of progress over the last ``stuck_time`` s; the physics
    diverging (``info["diverged"]``, counted as ``"tipped"``; RoverEnv's doc).

    **Action, observation**: as :class:`~wtim_gym.envs.sinkage_escape.SinkageEscapeEnv`.

    **Reward** (each term in ``info["reward_<term>"]``): ``progress`` =
    ``w_progress ·`` decrease of the horizontal distance to the goal [m]; ``energy`` =
    ``−w_energy ·`` propulsion energy this step / (m g · 1 m) — the cost of transport's
    numerator, so an episode's energy term is −CoT × distance; ``success`` = ``+w_success``;
    ``fail`` = ``−w_fail`` on a failure.

    **Truncation**: ``max_episode_steps = 600`` (30 s at the default 20 Hz) in the registration.

    **Task config keys**: ``soil`` (``"wong_lete_sand"``), ``slope_deg`` (None: random),
    ``slope_range_deg`` ([3, 7]), ``soil_n1`` (1.0; None: the soil's own), ``start_distance``
    (6.0 m), ``goal_offset`` (0.0 m), ``goal_radius`` (0.5 m), ``tip_angle`` (50°),
    ``slide_limit`` (1.0 m), ``stuck_time`` (10 s), ``stuck_progress`` (0.1 m),
    ``terrain_size`` ((16, 8) m), ``terrain_spacing`` (0.05 m), ``memory`` (SoilMemory
    fields; ``compaction`` False: the calibration's, True keeps the multi-pass compaction
    memory). Types and valid ranges, checked at ``gym.make`` (else ``ValueError`` naming the
    key; a bool is not a number): ``soil`` a :class:`~wtim_gym.terramechanics.Soil`, a name of
    ``configs/soils`` or a path to a soil YAML file (loaded at construction; an unknown name is
    a ``ConfigNotFoundError`` listing the names); ``terrain_size`` two reals, each in
    [2, 200] m (length along x, width along y); ``terrain_spacing`` a real in (0.005, 0.5] m
    and at most 4e6 samples; ``slope_deg`` None or a real in (−60, 60); ``slope_range_deg`` two
    reals in (−60, 60), the first <= the second; ``soil_n1`` None or a real in [0, 5] with
    n + soil_n1 <= 3; the other numbers reals: ``start_distance`` (0, terrain length − 2] m,
    ``goal_offset`` |·| <= terrain width − 2 m, ``goal_radius`` (0, 10] m, ``tip_angle``
    (0, 180], ``slide_limit`` (0, 100] m, ``stuck_time`` (0, 1000] s, ``stuck_progress``
    [0, 100] m; ``memory`` a mapping of :class:`~wtim_gym.sim.terrain.SoilMemory` fields
    (reals in SoilMemory's ranges, ``compaction`` a bool); ``reward`` a mapping of
    ``w_progress``, ``w_energy``, ``w_success``, ``w_fail`` to reals in [−1e6, 1e6].
    """

    #: Whether the progress term stops counting at ``goal_radius`` (v2) or pays the overshoot
    #: of the arriving step inside it (v0, v1).
    progress_stops_at_goal_radius: bool = False

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg.update({
            "soil": "wong_lete_sand",
            "slope_deg": None,
            "slope_range_deg": [3.0, 7.0],
            "soil_n1": 1.0,
            "start_distance": 6.0,
            "goal_offset": 0.0,
            "goal_radius": 0.5,
            "tip_angle": 50.0,
            "slide_limit": 1.0,
            "stuck_time": 10.0,
            "stuck_progress": 0.1,
            "terrain_size": [16.0, 8.0],
            "terrain_spacing": 0.05,
            "memory": {"dig_rate": 2e-3, "dig_slip0": 0.2, "max_dig": 0.3, "spoil_length": 1.0,
                       "compaction": False},
            "reward": {"w_progress": 1.0, "w_energy": 1.0, "w_success": 10.0, "w_fail": 10.0},
        })
        return cfg

    def _validate_config(self) -> None:
        super()._validate_config()
        c = self.config
        self._resolve_soil("soil")
        sx, sy = check_terrain_size(c)
        check_real(c, "slope_deg", -60.0, 60.0, "deg", lo_open=True, hi_open=True,
                   allow_none=True)
        check_pair(c, "slope_range_deg", -60.0, 60.0, "deg", lo_open=True, hi_open=True)
        check_real(c, "soil_n1", 0.0, 5.0, allow_none=True)
        self._check_slip_sinkage("soil_n1", "soil")
        check_real(c, "start_distance", 0.0, sx - 2.0, "m", lo_open=True,
                   why=f" (the goal at least 0.5 m inside the terrain, terrain_size[0] = "
                       f"{sx:g} m)")
        check_real(c, "goal_offset", -(sy - 2.0), sy - 2.0, "m",
                   why=f" (start and goal at least 1 m inside the terrain's sides, "
                       f"terrain_size[1] = {sy:g} m)")
        check_goal_termination(c)
        check_real(c, "stuck_progress", 0.0, 100.0, "m")
        self._check_memory()

    def _make_terrain(self) -> Terrain:
        from wtim_gym.sim.terrain import SoilMemory

        c = self.config
        if c["slope_deg"] is None:
            lo, hi = c["slope_range_deg"]
            self.slope = math.radians(self.np_random.uniform(lo, hi))
        else:
            self.slope = math.radians(float(c["slope_deg"]))
        soil = self._soils["soil"]
        if c.get("soil_n1") is not None:
            soil = dataclasses.replace(soil, n1=float(c["soil_n1"]))
        (soil,) = self._randomised_soils([soil])
        return Terrain.slope(soil, self.slope, 0.0, c["terrain_size"], c["terrain_spacing"],
                             memory=SoilMemory(**c["memory"]))

    def _start_pose(self) -> tuple[float, float, float]:
        sx = self.config["terrain_size"][0]
        x0 = -0.5 * sx + 1.5
        return (x0, -0.5 * self.config["goal_offset"], 0.0)

    def _goal(self) -> np.ndarray:
        x0, y0, _ = self._start_pose()
        return np.array([x0 + self.config["start_distance"], y0 + self.config["goal_offset"]])

    def _prepare_episode(self) -> None:
        c = self.config
        self._success = False
        self._tip_cos = math.cos(math.radians(c["tip_angle"]))
        self._best_dist = None
        self._history: list[float] = []
        self._window = max(1, int(round(c["stuck_time"] * c["control_rate"])))
        self.sim.step(int(round(0.5 / self.sim.dt)))
        self.sim.reset_meters()

    def _reward(self, action: np.ndarray, step: dict[str, Any]) -> tuple[dict[str, float], bool]:
        c, sim = self.config, self.sim
        d = step["goal_dist"]
        self._best_dist = d if self._best_dist is None else min(self._best_dist, d)
        self._history.append(d)
        tipped = sim.snapshot().matrix[8] < self._tip_cos or step["diverged"]  # R[2, 2]
        slid = d > self._best_dist + c["slide_limit"]
        stuck = (len(self._history) > self._window
                 and self._history[-self._window - 1] - d < c["stuck_progress"])
        terms, self._success, self.failure = goal_outcome(
            step, self.config["reward"], self.rover_cfg.mass * sim.gravity,
            reached=d <= c["goal_radius"], tipped=tipped, slid=slid, stuck=stuck,
            progress_floor=c["goal_radius"] if self.progress_stops_at_goal_radius else None)
        return terms, self._success or self.failure is not None

    def _info(self, terms: dict[str, float], terminated: bool,
              energies: tuple[float, float] | None = None) -> dict[str, Any]:
        info = super()._info(terms, terminated, energies)
        info["slope"] = float(getattr(self, "slope", 0.0))
        info["failure"] = getattr(self, "failure", None)
        return info


class SlopeTraversalV1Env(SlopeTraversalEnv):
    """Energy-efficient slope traversal through the twist interface
    (``wtim_gym/SlopeTraversal-v1``).

    The scenario, observation, reward and termination of :class:`SlopeTraversalEnv` (its
    docstring is the specification), with the action of ``SinkageEscape-v1``:
    ``drive_interface="twist"``, ``Box(-1, 1, (2,))``, a forward command u and a turn command
    t, each wheel's speed command clip(u ∓ t/2, −1, 1) · ω_nom (left −, right +), with the
    slew-rate limit ``command_rate_limit = 2`` per second (observed as ``drive_command``).

    Why: per-wheel commands with per-step exploration noise leave PPO unable to move
    (``docs/benchmark.md``). The slope itself is v0's, on which every controller reaches the
    goal within a few per cent of each other's energy per metre.

    Config keys: :class:`SlopeTraversalEnv`'s, with the defaults above.

    **Version History**

    * v2 (:class:`SlopeTraversalV2Env`): 2.5 Hz, the progress stops at the goal radius, the
      weights (3, 1, 10, 10).
    * v1: the twist interface with a slew-rate limit.
    * v0: per-wheel commands without a slew limit.
    """

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg.update(TWIST_DRIVE)
        return cfg


class SlopeTraversalV2Env(SlopeTraversalV1Env):
    """Energy-efficient slope traversal at 2.5 Hz, on a reward that ranks arrivals by their
    energy (``wtim_gym/SlopeTraversal-v2``).

    The scenario, observation, success, failure modes and config keys of
    :class:`SlopeTraversalEnv` (its docstring is the specification) and the twist action of
    :class:`SlopeTraversalV1Env`, with three changes:

    * the agent acts every 0.4 s (``control_rate = 2.5`` Hz, 80 physics steps of 5 ms per env
      step), as in ``HillsideTraversal-v1``; the limits in seconds are v1's, and the time limit
      is the same 30 s, ``max_episode_steps = 75``;
    * the ``progress`` term counts the decrease of max(distance to the goal, ``goal_radius``):
      the step that arrives is not paid for how far it overshoots into the goal's radius, so
      every success earns the same w_progress × (start distance − ``goal_radius``);
    * the reward weights are ``w_progress`` 3, ``w_energy`` 1, ``w_success`` 10, ``w_fail``
      10 (the hillside's), so that a metre of progress pays for its energy.

    The undiscounted return of a successful episode is therefore a constant less
    w_energy × E / (m g): among the episodes that arrive from one start it ranks them exactly by
    their energy, E [J].

    Why: on v1 every controller that arrives scores within 1 % of the others, and the faster
    one wins. A discount over 20 Hz steps values the success bonus of an early arrival far
    above the few per cent of energy a slower drive saves; undiscounted, at 2.5 Hz, the
    arriving step's overshoot into the goal radius, which v1 pays as progress, is worth more
    than that energy. PPO with γ = 1 learns v2 and spends less energy per metre than the slip
    controller (``docs/benchmark.md``).

    **Version History**

    * v2: the control rate 2.5 Hz (``max_episode_steps`` 75), the progress stops at the goal
      radius, the weights (3, 1, 10, 10).
    * v1: the twist interface with a slew-rate limit.
    * v0: per-wheel commands without a slew limit.
    """

    progress_stops_at_goal_radius = True

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg["control_rate"] = 2.5
        cfg["reward"] = {"w_progress": 3.0, "w_energy": 1.0, "w_success": 10.0, "w_fail": 10.0}
        return cfg
