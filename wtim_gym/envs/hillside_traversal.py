"""HillsideTraversal-v0 and -v1: reach a goal up and across a steep hillside with slippery
soil patches, on the least energy per metre."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wtim_gym.envs.base import TWIST_DRIVE, RoverEnv, goal_outcome
from wtim_gym.envs.config_checks import (
    check_goal_termination,
    check_int,
    check_pair,
    check_real,
    check_terrain_size,
)
from wtim_gym.sim.terrain import Terrain

__all__ = ["HillsideTraversalEnv", "HillsideTraversalV1Env", "HillsideLayout"]


class HillsideLayout:
    """One episode's hillside, drawn from the env's seed (world frame Σ0, metres, radians).

    Attributes:
        grade: the hillside's grade [rad], rising towards +x.
        direct_grade: the grade along the straight start-to-goal line [rad].
        start, goal: world (x, y) [m]; ``yaw`` the start heading [rad], at the goal.
        patches: (k, 5) patch ellipses (cx, cy, a, b, angle) of :meth:`Terrain.hillside` [m,
            m, m, m, rad].
    """

    def __init__(self, grade: float, direct_grade: float, start: np.ndarray, goal: np.ndarray,
                 patches: np.ndarray) -> None:
        self.grade, self.direct_grade = grade, direct_grade
        self.start, self.goal, self.patches = start, goal, patches
        d = goal - start
        self.yaw = math.atan2(d[1], d[0])


class HillsideTraversalEnv(RoverEnv):
    r"""Energy-efficient traversal of a steep hillside with patchy soil
    (``wtim_gym/HillsideTraversal-v0``).

    **Scenario.** A plane of ``ground_soil`` (default the paper's Table 2 dry sand, which grips
    on side slopes) rising towards +x at a grade drawn per episode from ``grade_range_deg``
    (15–17°), about as steep as the Husky can climb straight up the fall line. The goal lies
    ``goal_distance`` m (horizontal) from the start, up and across the hill, on a bearing whose
    grade along the straight line is drawn from ``direct_grade_range_deg`` (7–9°), to the left
    or the right of the fall line at random; the rover starts facing it. Elliptical **patches
    of** ``patch_soil`` (default Wong's LETE sand: stiff, but its short contact patch mobilises
    little lateral shear, so on the side slope the rover crabs downhill and slips) lie on the
    hill, aligned with
    the straight line's bearing: ``n_patches_on_line`` of them centred on the straight line
    (evenly spread along it, each at a random fraction, and up to 0.3 m to its side), the rest
    (``n_patches`` in total) anywhere at least 1.5 m plus their half-length from the start and
    the goal and 1 m plus both half-lengths from each on-line patch (so a detour around it
    stays open). Half-lengths (along the bearing) and half-widths are drawn from
    ``patch_half_length_range`` and ``patch_half_width_range``. The layout (:attr:`layout`) is
    a pure function of the reset seed.

    The choice that saves energy is the route around the slippery patches (contouring and
    switchbacks do not pay for this rover in sand; ``docs/environments.md`` says why):
    ``heuristic:oracle`` (the least-energy route on the true soil and slope, then the slip
    controller) against ``heuristic:straight`` (the slip controller steering at the goal);
    ``docs/environments.md`` has their figures.

    **Success**: the base comes within ``goal_radius`` m of the goal (horizontal distance).
    The score is the electrical energy per metre of straight start-to-goal distance
    (``info["energy_per_straight_metre"]``: the episode's energy / ``goal_distance``), so a
    longer route pays off only if it saves energy.

    **Failure modes** (terminated, with the ``fail`` penalty; ``info["failure"]``): tipping over
    (``"tipped"``: the body's z axis beyond ``tip_angle`` from the vertical, or the physics
    diverging); leaving the terrain (``"off_terrain"``: within 0.5 m of its edge); sliding back
    (``"slid_back"``: more than ``slide_limit`` m of travel against the heading within the last
    ``stuck_time`` s, pushed down the hill or reversing; a detour that descends is no
    failure); stuck
    (``"stuck"``: the base moved less than ``stuck_distance`` m horizontally over the last
    ``stuck_time`` s).

    **Action**: the v1 tasks' twist drive (:data:`~wtim_gym.envs.base.TWIST_DRIVE`):
    ``Box(-1, 1, (2,))``, forward u and turn t, each wheel's speed command
    clip(u ∓ t/2, −1, 1) · ω_nom (left −, right +), under the slew-rate limit 2 per second.

    **Observation**: :class:`~wtim_gym.envs.base.RoverEnv`'s (``obs_index()`` names the
    slices): roll, pitch (2), body angular rate (3) and linear velocity (3), wheel speeds / ω_nom
    (4), motor currents / I_max (4), the previous action (2), the goal in the body frame [m]
    (2), the drive command (2): 22 entries. ``observation="terrain"`` adds the local patch of
    :mod:`wtim_gym.envs.terrain_observation` (9 × 9 heights [m] and sinkage indices, every
    0.5 m, centred 1 m ahead, in the heading frame: 162 entries; ``terrain_observation`` sets
    its size, resolution and noise), through which a policy can see the patches.

    **Reward** (each term in ``info["reward_<term>"]``): ``progress`` =
    ``w_progress ·`` decrease of the horizontal distance to the goal [m]; ``energy`` =
    ``−w_energy ·`` propulsion energy this step / (m g · 1 m); ``success`` = ``+w_success``;
    ``fail`` = ``−w_fail`` on a failure. An episode's return is thus w_progress × the distance
    made good − w_energy × E / (m g) plus the success or fail term: among successes, the return
    ranks episodes by their energy. ``w_progress`` is 3, not SlopeTraversal's 1, so that a metre
    of progress pays for its energy on this hill (``docs/development.md``).

    **Truncation**: ``max_episode_steps = 1800`` (180 s at the default 10 Hz) in the
    registration.

    **Task config keys** (besides RoverEnv's; checked at ``gym.make``, else a ``ValueError``
    naming the key): ``ground_soil`` (``"paper_table2_dry_sand"``), ``patch_soil``
    (``"wong_lete_sand"``): a :class:`~wtim_gym.terramechanics.Soil`, a name of
    ``configs/soils`` or a path to a soil YAML file; ``grade_range_deg`` ([15, 17]) two reals
    in [0, 40], the first <= the second; ``direct_grade_range_deg`` ([7, 9]) two reals in
    [0, 40), the second below the first of ``grade_range_deg``; ``goal_distance`` (10.0 m), a
    real in [2, 100], at most the terrain's width − 3 m; ``n_patches`` (4) and
    ``n_patches_on_line`` (1) integers in [0, 50], on-line <= total;
    ``patch_half_length_range`` ([2.0, 3.0] m) and ``patch_half_width_range`` ([1.0, 1.5] m)
    two reals in (0, 20]; ``goal_radius`` (0.5 m) in (0, 10]; ``tip_angle`` (50°) in
    (0, 180]; ``slide_limit`` (1.0 m) in (0, 100]; ``stuck_time`` (10 s) in (0, 1000];
    ``stuck_distance`` (0.1 m) in [0, 100]; ``terrain_size`` ((12, 16) m) two reals in
    [2, 200] (x along the fall line, y across), long enough along x for the start-to-goal line
    with 2 m to spare each side (checked); ``terrain_spacing`` (0.1 m) in (0.005, 0.5];
    ``memory`` SoilMemory fields; ``reward``: ``w_progress``, ``w_energy``, ``w_success``,
    ``w_fail`` (3, 1, 10, 10), reals in [−1e6, 1e6]. The control rate defaults to 10 Hz.

    **Version History**

    * v1 (:class:`HillsideTraversalV1Env`): the control rate 2.5 Hz, at which PPO learns it.
    * v0: this task, added because SlopeTraversal's uniform slope leaves no choice that saves
      energy.
    """

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg.update(TWIST_DRIVE)
        cfg.update({
            "control_rate": 10.0,
            "ground_soil": "paper_table2_dry_sand",
            "patch_soil": "wong_lete_sand",
            "grade_range_deg": [15.0, 17.0],
            "direct_grade_range_deg": [7.0, 9.0],
            "goal_distance": 10.0,
            "n_patches": 4,
            "n_patches_on_line": 1,
            "patch_half_length_range": [2.0, 3.0],
            "patch_half_width_range": [1.0, 1.5],
            "goal_radius": 0.5,
            "tip_angle": 50.0,
            "slide_limit": 1.0,
            "stuck_time": 10.0,
            "stuck_distance": 0.1,
            "terrain_size": [12.0, 16.0],
            "terrain_spacing": 0.1,
            "memory": {"dig_rate": 2e-3, "dig_slip0": 0.2, "max_dig": 0.3, "spoil_length": 1.0,
                       "compaction": False},
            "reward": {"w_progress": 3.0, "w_energy": 1.0, "w_success": 10.0, "w_fail": 10.0},
        })
        return cfg

    def _validate_config(self) -> None:
        super()._validate_config()
        c = self.config
        self._resolve_soil("ground_soil")
        self._resolve_soil("patch_soil")
        sx, sy = check_terrain_size(c)
        g_lo, _ = check_pair(c, "grade_range_deg", 0.0, 40.0, "deg")
        check_pair(c, "direct_grade_range_deg", 0.0, g_lo, "deg", hi_open=True,
                   why=" (below the hillside's grade, grade_range_deg[0])")
        check_real(c, "goal_distance", 2.0, min(100.0, sy - 3.0), "m",
                   why=f" (terrain_size[1] = {sy:g} m less 3 m)")
        n = check_int(c, "n_patches", 0, 50)
        check_int(c, "n_patches_on_line", 0, n)
        check_pair(c, "patch_half_length_range", 0.0, 20.0, "m", lo_open=True)
        check_pair(c, "patch_half_width_range", 0.0, 20.0, "m", lo_open=True)
        check_goal_termination(c)
        check_real(c, "stuck_distance", 0.0, 100.0, "m")
        # the start-to-goal line's extent along x at the steepest direct line on the gentlest hill
        d = c["goal_distance"]
        dx = d * self._cos_bearing(math.radians(c["direct_grade_range_deg"][1]),
                                   math.radians(g_lo))
        if dx + 4.0 > sx:
            raise ValueError(f"terrain_size[0] = {sx:g} m is invalid: the start-to-goal line "
                             f"spans up to {dx:.3g} m along x, which needs {dx + 4.0:.3g} m "
                             "(2 m each side)")
        self._check_memory()

    @staticmethod
    def _cos_bearing(direct_grade: float, grade: float) -> float:
        """cos of the bearing from the fall line at which a plane of ``grade`` rises at
        ``direct_grade``."""
        return math.tan(direct_grade) / math.tan(grade) if grade > 0.0 else 0.0

    # ------------------------------------------------------------------ layout
    def _draw_layout(self) -> HillsideLayout:
        c, rng = self.config, self.np_random
        grade = math.radians(rng.uniform(*c["grade_range_deg"]))
        direct = math.radians(rng.uniform(*c["direct_grade_range_deg"]))
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        cb = self._cos_bearing(direct, grade)
        d = float(c["goal_distance"])
        delta = np.array([d * cb, side * d * math.sqrt(max(0.0, 1.0 - cb * cb))])
        start, goal = -0.5 * delta, 0.5 * delta
        sx, sy = c["terrain_size"]
        patches = []
        bearing = math.atan2(delta[1], delta[0])
        n_on = int(c["n_patches_on_line"])
        for i in range(int(c["n_patches"])):
            a = rng.uniform(*c["patch_half_length_range"])
            b = rng.uniform(*c["patch_half_width_range"])
            if i < n_on:
                off = rng.uniform(-0.3, 0.3)
                centre = (start + (i + rng.uniform(0.35, 0.65)) / n_on * delta
                          + off * np.array([-math.sin(bearing), math.cos(bearing)]))
            else:  # clear of the start, the goal and the on-line patches (a gap >= 1 m)
                for _ in range(100):
                    centre = np.array([rng.uniform(-0.5 * sx + 1.0, 0.5 * sx - 1.0),
                                       rng.uniform(-0.5 * sy + 1.0, 0.5 * sy - 1.0)])
                    clear = min(np.hypot(*(centre - start)), np.hypot(*(centre - goal))) > 1.5 + a
                    apart = all(np.hypot(centre[0] - q[0], centre[1] - q[1]) > a + q[2] + 1.0
                                for q in patches[:n_on])
                    if clear and apart:
                        break
            patches.append((centre[0], centre[1], a, b, bearing))
        return HillsideLayout(grade, direct, start, goal, np.array(patches).reshape(-1, 5))

    def _make_terrain(self) -> Terrain:
        from wtim_gym.sim.terrain import SoilMemory

        c = self.config
        self.layout = self._draw_layout()
        ground, patch = self._randomised_soils([self._soils["ground_soil"],
                                                self._soils["patch_soil"]])
        return Terrain.hillside(ground, patch, self.layout.grade, self.layout.patches,
                                c["terrain_size"], c["terrain_spacing"],
                                memory=SoilMemory(**c["memory"]))

    def _start_pose(self) -> tuple[float, float, float]:
        lay = self.layout
        return (float(lay.start[0]), float(lay.start[1]), lay.yaw)

    def _goal(self) -> np.ndarray:
        return self.layout.goal.copy()

    # ------------------------------------------------------------------ episode
    def _prepare_episode(self) -> None:
        c = self.config
        self._success = False
        self.failure: str | None = None
        self._tip_cos = math.cos(math.radians(c["tip_angle"]))
        self.sim.step(int(round(0.5 / self.sim.dt)))
        self.sim.reset_meters()
        pos = self.sim.base_position()
        self._window = max(1, int(round(c["stuck_time"] * c["control_rate"])))
        self._track: list[tuple[float, float]] = [(pos[0], pos[1])]
        self._backward: list[float] = []  # per step: travel against the heading [m], >= 0

    def _reward(self, action: np.ndarray, step: dict[str, Any]) -> tuple[dict[str, float], bool]:
        c, sim = self.config, self.sim
        snap = sim.snapshot()
        pos, m = snap.position, snap.matrix
        x0, y0 = self._track[-1]
        # travel against the heading (the body x axis on the horizontal) this step
        self._backward.append(max(0.0, -((pos[0] - x0) * m[0] + (pos[1] - y0) * m[3])))
        self._track.append((pos[0], pos[1]))
        tipped = m[8] < self._tip_cos or step["diverged"]  # R[2, 2]
        slid = sum(self._backward[-self._window:]) > c["slide_limit"]
        stuck = False
        if len(self._track) > self._window:
            x0, y0 = self._track[-self._window - 1]
            stuck = math.hypot(pos[0] - x0, pos[1] - y0) < c["stuck_distance"]
        terms, self._success, self.failure = goal_outcome(
            step, self.config["reward"], self.rover_cfg.mass * sim.gravity,
            reached=step["goal_dist"] <= c["goal_radius"], tipped=tipped, slid=slid, stuck=stuck)
        return terms, self._success or self.failure is not None

    def _info(self, terms: dict[str, float], terminated: bool,
              energies: tuple[float, float] | None = None) -> dict[str, Any]:
        info = super()._info(terms, terminated, energies)
        lay = getattr(self, "layout", None)
        info["grade"] = float(lay.grade) if lay is not None else 0.0
        info["failure"] = getattr(self, "failure", None)
        info["energy_per_straight_metre"] = info["energy"] / float(self.config["goal_distance"])
        return info


class HillsideTraversalV1Env(HillsideTraversalEnv):
    """The hillside at a 2.5 Hz control rate (``wtim_gym/HillsideTraversal-v1``).

    The scenario, observation, reward, success, failure modes and config keys of
    :class:`HillsideTraversalEnv` (its docstring is the specification), with one change: the
    agent acts every 0.4 s (``control_rate = 2.5`` Hz, 80 physics steps of 5 ms per env
    step) instead of every 0.1 s. The physics, the slew-rate limit (2 per second, so a
    command moves by at most 0.8 per step) and every limit in seconds are v0's; the time limit
    is the same 180 s, ``max_episode_steps = 450``.

    Why: PPO with the terrain observation learns the task at 2.5 Hz, and at 10 Hz only with
    exploration noise held over several steps (``docs/benchmark.md`` has the figures). A
    rover's navigation layer commands its drive at a few hertz and its motor controllers track
    the command in between; 2.5 Hz is such a rate. The reference controllers
    (``heuristic:straight``, ``heuristic:oracle``) run at the env's rate.

    **Version History**

    * v1: the control rate 2.5 Hz (from 10 Hz), ``max_episode_steps`` 450 (from 1800).
    * v0: 10 Hz.
    """

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg["control_rate"] = 2.5
        return cfg
