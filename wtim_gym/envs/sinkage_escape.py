"""SinkageEscape-v0: a rover dug into a loose-soil trap must get out to firm ground."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from wtim_gym.envs.base import MAX_SINKAGE_EXPONENT, OFF_TERRAIN_MARGIN, TWIST_DRIVE, RoverEnv
from wtim_gym.envs.config_checks import (
    check_mapping,
    check_pair,
    check_real,
    check_terrain_size,
)
from wtim_gym.sim import portable
from wtim_gym.sim.terrain import SoilMemory, Terrain
from wtim_gym.terramechanics import Soil

__all__ = ["SinkageEscapeEnv", "SinkageEscapeV1Env"]

# width of one band of the graded exit [m] (5 cells of the default 0.04 m grid)
GRADE_BAND = 0.2
# the trap's parameters a ``trap_ranges`` entry may draw per episode
TRAP_RANGE_KEYS = ("trap_length", "trap_n1", "start_sinkage", "dig_rate")


def blend_soils(a: Soil, b: Soil, f: float) -> Soil:
    """The soil a fraction ``f`` in [0, 1] of the way from ``a`` to ``b``: the moduli kc, kphi
    geometrically (when both are > 0, else linearly), c, phi, n, K, gamma and Ding's n1
    linearly; the other fields are a's below f = 0.5 and b's from it."""
    def lin(x: float, y: float) -> float:
        return x + (y - x) * f

    def geo(x: float, y: float) -> float:
        return x * (y / x) ** f if x > 0 and y > 0 else lin(x, y)

    base = a if f < 0.5 else b
    return dataclasses.replace(base, c=lin(a.c, b.c), phi=lin(a.phi, b.phi), n=lin(a.n, b.n),
                               kc=geo(a.kc, b.kc), kphi=geo(a.kphi, b.kphi), K=lin(a.K, b.K),
                               gamma=lin(a.gamma, b.gamma), n1=lin(a.n1, b.n1),
                               name=f"{a.name} -> {b.name} ({f:.2f})")


class SinkageEscapeEnv(RoverEnv):
    r"""Escape from a loose-sand trap (``wtim_gym/SinkageEscape-v0``).

    **Scenario.** Level ground of firm soil (``firm_soil``) crossed by a trench of loose soil
    (``trap_soil``, ``trap_length`` m long in x, across the whole terrain) whose last
    ``exit_grade`` m firm up towards the firm soil (bands of 0.2 m; the moduli interpolated
    geometrically, the rest linearly, Ding's n1 down to the firm soil's). The rover starts
    inside the trench, heading +x, each wheel already dug ``start_sinkage`` wheel radii deep
    with its rut behind it (randomised ±``start_sinkage_jitter``), as after a drive that ended
    in high slip. Loose soil remembers (``docs/physics.md``): wheels slipping above the
    ``memory.dig_slip0`` threshold excavate their patch and throw the spoil back, so full
    throttle digs the rover deeper (the MER experience at Troy and Purgatory); slip-aware
    driving climbs out. Calibrated for the Husky (not for MER: its trap is
    ``wtim_gym/SinkageEscapeInching-v0``; why, ``docs/environments.md``).

    **Goal and success.** The base's centre of mass reaches ``x >= goal_x`` (firm ground,
    ``exit_margin`` m beyond the trench): ``terminated = True, info["is_success"] = True``.

    **Action** (``Box(-1, 1, (n_drive + n_steer + n_slide,))``): per driven wheel a speed
    command ``a · ω_nom`` [rad/s] (``control="speed"``, ω_nom the rover's nominal wheel speed)
    or a torque command ``a · τ_max`` [N m] (``control="torque"``); then per steerable wheel
    (MER) a steering angle ``a · 30°``; then per wheelbase slide (``mer_inch`` only) a position
    target ``a · stroke`` [m] (±0.15 m, reached at the slide's rate limit, 5 cm/s).

    **Observation** (``Box(-inf, inf)``, float64), ``"proprioceptive"``:
    roll, pitch [rad] (2) · body angular rate [rad/s] (3) · body linear velocity [m/s] (3) ·
    driven wheel speeds / ω_nom (n_drive) · motor currents / I_max (n_drive) · previous action
    (n_act) · goal position in the body frame [m] (2) · for ``mer_inch`` the slide positions /
    stroke (n_slide). ``"privileged"`` adds per wheel the true
    slip ratio and sinkage / r (2 n_wheels), and the soil under the base: c [kPa], φ [rad], n,
    log10 kφ, signed log10(1 + |kc|), K [cm] (6).

    **Reward** (each term in ``info["reward_<term>"]``):

    * ``progress``: ``w_progress ·`` decrease of the distance to the goal [m] this step;
    * ``energy``: ``−w_energy ·`` propulsion energy this step [J] / (m g · 1 m) (the drive
      motors' and, for ``mer_inch``, the wheelbase slides' electrical energy);
    * ``success``: ``+w_success`` on reaching the goal;
    * ``tip``: ``−w_tip`` when the rover tips over (roll or pitch beyond ``tip_angle``).

    **Termination**: success, tipped over, left the terrain (``info["off_terrain"]``), or the
    physics diverged (``info["diverged"]``, with the tip penalty; :class:`RoverEnv`'s doc).
    **Truncation**: ``max_episode_steps = 600`` (30 s at the default 20 Hz) in the
    registration.

    **Task config keys** (besides :class:`~wtim_gym.envs.base.RoverEnv`'s):
    ``firm_soil`` (``"wong_lete_sand"``), ``trap_soil`` (``"lunar_nominal"``: loose regolith,
    static Husky sinkage 28 mm), ``trap_n1`` (1.2, Ding's slip-sinkage coefficient n = n0 +
    n1·|s| given to the trap soil, with the slip in it relaxed over ``slip_sinkage_length`` = 1
    wheel radius of travel: Husky steady sinkage 3.9× the static at s = 0.6, so a wheel at full
    spin digs in and cannot pull), ``trap_length`` (5.0 m; the rover starts in its middle, so
    2.5 m of trap + ``exit_margin`` to the goal), ``exit_grade`` (1.0 m, at most half the
    trap_length; 0: an abrupt edge, on which the belly high-centres every controller),
    ``exit_margin`` (1.0 m), ``start_sinkage`` (0.05 r: the extra depth of the start hole and
    rut below the surface, randomised ±``start_sinkage_jitter`` = 0.03 r per wheel),
    ``start_wall_deg`` (15°: steepest slope of the hole's front wall, a raised-cosine ramp),
    ``memory`` (SoilMemory fields; default dig_rate 4e-3 m per metre of slip travel,
    dig_slip0 0.2, max_dig 0.3 m, spoil_length 1, compaction False: the calibration's; True
    keeps the multi-pass compaction memory, not calibrated),
    ``trap_ranges`` ({}: v0's one trap; v1 draws three of them): a mapping of trap parameters
    to (lo, hi) ranges drawn uniformly per episode from its seed, in this order —
    ``trap_length`` [m, within trap_length's range; the terrain and the exit_margin are
    checked against hi, exit_grade against lo], ``trap_n1`` [0, 3 − n of trap_soil],
    ``start_sinkage`` [0, 1] wheel radii, ``dig_rate`` [0, 1] m per metre of slip travel
    (SoilMemory's); each drawn value replaces the key's own (``memory.dig_rate`` for
    ``dig_rate``), and :meth:`trap_parameters` returns the episode's,
    ``terrain_size`` ((12, 6) m), ``terrain_spacing`` (0.04 m), ``tip_angle`` (50°),
    ``settle_time`` (1.0 s, wheels braked, on the trap soil with n1 = 0; the start holes are
    restored afterwards, so the rover starts at its static sinkage in the designed geometry).
    Types and valid ranges, checked at ``gym.make`` (else ``ValueError`` naming the key; a bool
    is not a number): ``firm_soil``, ``trap_soil`` a :class:`~wtim_gym.terramechanics.Soil`, a
    name of ``configs/soils`` or a path to a soil YAML file (loaded at construction; an unknown
    name is a ``ConfigNotFoundError`` listing the names); ``terrain_size`` two reals, each in
    [2, 200] m (length along x, width along y); ``terrain_spacing`` a real in (0.005, 0.5] m
    and at most 4e6 samples; the other numbers reals: ``trap_length`` [0.5, 0.9 × the
    terrain's length] m, ``exit_grade`` [0, trap_length / 2] m, ``trap_n1`` [0, 5] with n +
    trap_n1 <= 3 (n the trap soil's), ``exit_margin`` [0, (terrain length − trap_length) / 2
    − 0.5] m (a terrain too short for any margin names ``terrain_size`` and the length it
    needs, trap_length + 2 (exit_margin + 0.5)), ``start_sinkage`` and ``start_sinkage_jitter``
    [0, 1] r, ``start_wall_deg`` (0, 90), ``tip_angle`` (0, 180], ``settle_time`` [0, 60] s;
    ``memory`` a mapping of :class:`~wtim_gym.sim.terrain.SoilMemory` fields (``dig_rate``,
    ``dig_slip0``, ``max_dig``, ``spoil_length`` reals in SoilMemory's ranges, ``compaction`` a
    bool); ``reward`` a mapping of ``w_progress``, ``w_energy``, ``w_success``, ``w_tip`` to
    reals in [−1e6, 1e6].

    **Calibration** (Husky, 20 Hz): full throttle spins the wheels and digs in (0 % success;
    random 0 % too); the slip-regulating controller of ``agents.heuristics`` escapes in every
    episode; the figures are converged in the physics step from 0.625 to 6.25 ms. The
    measurements and their history: ``docs/environments.md``.
    """

    OPEN_CONFIG_KEYS = ("trap_ranges",)

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg.update({
            "firm_soil": "wong_lete_sand",
            "trap_soil": "lunar_nominal",
            "trap_n1": 1.2,
            "trap_length": 5.0,
            "exit_grade": 1.0,
            "exit_margin": 1.0,
            "start_sinkage": 0.05,
            "start_sinkage_jitter": 0.03,
            "start_wall_deg": 15.0,
            "memory": {"dig_rate": 4e-3, "dig_slip0": 0.2, "max_dig": 0.3, "spoil_length": 1.0,
                       "compaction": False},
            "terrain_size": [12.0, 6.0],
            "terrain_spacing": 0.04,
            "tip_angle": 50.0,
            "settle_time": 1.0,
            "trap_ranges": {},
            "reward": {"w_progress": 10.0, "w_energy": 1.0, "w_success": 10.0, "w_tip": 10.0},
        })
        return cfg

    def _validate_config(self) -> None:
        super()._validate_config()
        c = self.config
        self._resolve_soil("firm_soil")
        self._resolve_soil("trap_soil")
        sx, _ = check_terrain_size(c)
        length = check_real(c, "trap_length", 0.5, 0.9 * sx, "m",
                            why=f" (0.9 x the terrain's length, terrain_size[0] = {sx:g} m)")
        check_real(c, "trap_n1", 0.0, 5.0)
        self._check_slip_sinkage("trap_n1", "trap_soil")
        ranges = check_mapping(c, "trap_ranges", "of trap parameters to (lo, hi) ranges")
        for k in ranges:
            if k not in TRAP_RANGE_KEYS:
                raise ValueError(f"trap_ranges.{k}: unknown trap parameter; valid: "
                                 f"{', '.join(TRAP_RANGE_KEYS)}")
        shortest = length
        if "trap_length" in ranges:
            shortest, length = check_pair(c, "trap_ranges.trap_length", 0.5, 0.9 * sx, "m")
        check_real(c, "exit_grade", 0.0, 0.5 * shortest, "m",
                   why=" (half the (shortest) trap_length)")
        if "trap_n1" in ranges:
            n0 = self._soils["trap_soil"].n
            check_pair(c, "trap_ranges.trap_n1", 0.0, MAX_SINKAGE_EXPONENT - n0,
                       why=f" (n + n1 <= {MAX_SINKAGE_EXPONENT:g}, n = {n0:g} of trap_soil)")
        if "start_sinkage" in ranges:
            check_pair(c, "trap_ranges.start_sinkage", 0.0, 1.0, "wheel radii")
        if "dig_rate" in ranges:
            check_pair(c, "trap_ranges.dig_rate", 0.0, 1.0, "m/m")
        margin = check_real(c, "exit_margin", 0.0, math.inf, "m")
        room = 0.5 * (sx - length) - OFF_TERRAIN_MARGIN  # from the trap's end to the goal's limit
        if margin > room and room > 0.0:  # exit_margin too long for this terrain and trap
            check_real(c, "exit_margin", 0.0, room, "m",
                       why=f" (the goal at least {OFF_TERRAIN_MARGIN:g} m inside the terrain's "
                           f"end: (terrain_size[0] - trap_length) / 2 - {OFF_TERRAIN_MARGIN:g} "
                           f"with terrain_size[0] = {sx:g} m, trap_length = {length:g} m)")
        elif margin > room:  # no room for any margin: the terrain is too short for the trap
            need = length + 2.0 * (margin + OFF_TERRAIN_MARGIN)
            raise ValueError(
                f"terrain_size = {c['terrain_size']!r} m is invalid for trap_length = "
                f"{length:g} m and exit_margin = {margin:g} m: the terrain's length along x "
                f"(terrain_size[0] = {sx:g} m) must be >= trap_length + 2 (exit_margin + "
                f"{OFF_TERRAIN_MARGIN:g}) = {need:g} m, so that the goal lies "
                f"{OFF_TERRAIN_MARGIN:g} m inside the terrain's end (terrain_size is (length "
                f"along x, width along y); or a shorter trap_length)")
        check_real(c, "start_sinkage", 0.0, 1.0, "wheel radii")
        check_real(c, "start_sinkage_jitter", 0.0, 1.0, "wheel radii")
        check_real(c, "start_wall_deg", 0.0, 90.0, "deg", lo_open=True, hi_open=True)
        check_real(c, "tip_angle", 0.0, 180.0, "deg", lo_open=True)
        check_real(c, "settle_time", 0.0, 60.0, "s")
        self._check_memory()

    def trap_parameters(self) -> dict[str, float]:
        """This episode's trap: ``trap_length`` [m], ``trap_n1`` [-], ``start_sinkage`` [wheel
        radii], ``dig_rate`` [m per m of slip travel] (the config's, or drawn from
        ``trap_ranges`` at reset). Raises ``gymnasium.error.ResetNeeded`` before the first
        reset."""
        if not hasattr(self, "_trap"):
            import gymnasium

            raise gymnasium.error.ResetNeeded("call reset() first: the trap is drawn at reset")
        return dict(self._trap)

    def _draw_trap(self) -> None:
        c = self.config
        self._trap = {"trap_length": float(c["trap_length"]), "trap_n1": float(c["trap_n1"]),
                      "start_sinkage": float(c["start_sinkage"]),
                      "dig_rate": float(c["memory"].get("dig_rate", SoilMemory().dig_rate))}
        for k in TRAP_RANGE_KEYS:  # in this order, so that a seed draws the same trap
            if k in c["trap_ranges"]:
                lo, hi = c["trap_ranges"][k]
                self._trap[k] = float(self.np_random.uniform(lo, hi))

    def _make_terrain(self) -> Terrain:
        c = self.config
        self._draw_trap()
        trap_par = self._trap
        firm = self._soils["firm_soil"]
        trap = self._soils["trap_soil"]
        trap = dataclasses.replace(trap, n1=trap_par["trap_n1"])
        firm, trap = self._randomised_soils([firm, trap])
        # soil 2: the trap soil without slip-sinkage, used only while the rover settles into its
        # start holes (wheels braked): at rest the slip ratio flips between +-1 with the
        # chassis' jitter, and with n1 > 0 that would sink the braked wheels far below the
        # static sinkage (docs/environments.md); the start state is set by start_sinkage
        settle = dataclasses.replace(trap, n1=0.0, name=f"{trap.name} (static, settling)")
        sx, sy = c["terrain_size"]
        h = c["terrain_spacing"]
        nx, ny = int(round(sx / h)) + 1, int(round(sy / h)) + 1
        x = (np.arange(nx) - 0.5 * (nx - 1)) * h
        smap = np.zeros((ny, nx), dtype=np.int32)
        half = 0.5 * trap_par["trap_length"]
        smap[:, np.abs(x) <= half] = 1
        # soils 3..: the graded exit, the last exit_grade m of the trench firming up towards the
        # firm soil in bands of GRADE_BAND m. With an abrupt edge the rover's own ruts (each
        # following wheel sinks from the rut floor: ~2x the front wheels' depth) end in a
        # 70-100 mm step at the firm soil, on which the converged belly contact high-centres
        # every controller (docs/environments.md)
        grade = float(c["exit_grade"])
        bands = int(math.ceil(grade / GRADE_BAND - 1e-9)) if grade > 0 else 0
        soils = [firm, trap, settle]
        for k in range(bands):
            soils.append(blend_soils(trap, firm, (k + 0.5) / bands))
            x0 = half - grade + k * grade / bands
            smap[:, (x > x0) & (x <= x0 + grade / bands) & (np.abs(x) <= half)] = 3 + k
        self._trap_x = (-half, half)
        memory = SoilMemory(**{**c["memory"], "dig_rate": trap_par["dig_rate"]})
        return Terrain(np.zeros((ny, nx)), h, soils, smap, memory=memory)

    def _start_pose(self) -> tuple[float, float, float]:
        return (0.0, 0.0, 0.0)

    def _goal(self) -> np.ndarray:
        return np.array([self._trap_x[1] + self.config["exit_margin"], 0.0])

    def _prepare_episode(self) -> None:
        """Dig every wheel in: a hole of the start sinkage under it and its rut behind it."""
        c = self.config
        sim, t = self.sim, self.terrain
        X, Y = np.meshgrid(*t.cell_xy())
        centres = sim.wheel_positions()
        depth = []
        for ws, st in zip(self.rover_cfg.wheels, centres, strict=True):
            r, b = ws.radius, ws.width
            d = (self._trap["start_sinkage"]
                 + self.np_random.uniform(-1, 1) * c["start_sinkage_jitter"]) * r
            d = max(0.0, d)
            depth.append(d)
            cx, cy = st[0], st[1]
            # the hole: the rut behind the wheel at depth d (from the trench's start) and in
            # front of it a raised-cosine wall up to the undisturbed surface whose steepest
            # slope is ``start_wall_deg`` (WTIM measures sinkage from the surface under the
            # wheel centre, so a wall of the wheel's own circle would be a vertical step)
            band = np.abs(Y - cy) <= 0.5 * b
            rut = band & (X >= self._trap_x[0]) & (X <= cx)
            t.heights[rut] = np.minimum(t.heights[rut], -d)
            if d > 0:
                ell = math.pi * d / (2.0 * math.tan(math.radians(c["start_wall_deg"])))
                ahead = band & (X > cx) & (X < cx + ell)
                wall = -0.5 * d * (1.0 + portable.cos(math.pi * (X[ahead] - cx) / ell))
                t.heights[ahead] = np.minimum(t.heights[ahead], wall)
        # the dug state is the new reference of the episode's soil memory floor
        t.heights0[...] = np.minimum(t.heights0, t.heights + 0.0)
        # lower the rover into its holes and let it settle with the wheels braked (speed 0)
        p, body = sim.p, sim.rover.body
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=sim.cid)
        p.resetBasePositionAndOrientation(body, [pos[0], pos[1], pos[2] - float(np.mean(depth))],
                                          orn, physicsClientId=sim.cid)
        sim.set_wheel_commands(np.zeros(self.n_drive))
        # settle on the static trap soil (soil 2) and then restore the designed start geometry:
        # the soil memory stamps the footprint of a jittering wheel at rest into a hole of the
        # wheel's own circle (a near-vertical wall under WTIM's sinkage measured at the wheel
        # centre), which no controller climbs; the rover keeps its settled pose and static
        # sinkage in the start holes (the coupler reads the map and the heights in place)
        # (the start holes were dug, loosened, not compacted: the preload stays 0)
        with t.restoring(soil_swap={1: 2}):
            sim.step(int(round(c["settle_time"] / sim.dt)))
        sim.reset_meters()
        self._success = False
        self._tip_cos = math.cos(math.radians(c["tip_angle"]))

    def _reward(self, action: np.ndarray, step: dict[str, Any]) -> tuple[dict[str, float], bool]:
        w = self.config["reward"]
        sim = self.sim
        snap = sim.snapshot()
        x = snap.position[0]
        tipped = snap.matrix[8] < self._tip_cos or step["diverged"]  # R[2, 2]: body z . up
        self._success = bool(x >= self.goal[0]) and not tipped and not step["off_terrain"]
        mg = self.rover_cfg.mass * sim.gravity
        terms = {
            "progress": w["w_progress"] * step["progress"],
            "energy": -w["w_energy"] * step["energy"] / mg,
            "success": w["w_success"] if self._success else 0.0,
            "tip": -w["w_tip"] if tipped else 0.0,
        }
        return terms, self._success or tipped


class SinkageEscapeV1Env(SinkageEscapeEnv):
    """Escape from a loose-sand trap that varies per episode (``wtim_gym/SinkageEscape-v1``).

    The scenario, observation, reward and termination of :class:`SinkageEscapeEnv` (its
    docstring is the specification), with three changes:

    * **Action** ``Box(-1, 1, (2,))``: ``drive_interface="twist"``, a forward command u and a
      turn command t; each wheel's speed command is clip(u ∓ t/2, −1, 1) · ω_nom (left −,
      right +), as a skid-steer rover's velocity interface drives its two sides.
    * **Slew-rate limit** ``command_rate_limit = 2`` per second on (u, t): from rest to full
      command in 0.5 s. The observation gains ``drive_command`` (u, t after the limit, 2).
    * **A trap drawn per episode** from ``trap_ranges`` (uniform, from the episode's seed):
      trap_length [3, 9] m (so 2.5–5.5 m to the goal), trap_n1 [1.2, 2.0], start_sinkage
      [0.05, 0.2] wheel radii; and a time limit of 170 steps (8.5 s at 20 Hz).

    Why (measured in ``docs/benchmark.md``): exploration noise on four independent wheel
    commands kept PPO from moving at all; the slew limit also removed the spin-up through which
    v0's trap held full throttle, hence the softer traps. No single constant command escapes
    them all in time: a slow one runs out of time on the long traps, a fast one digs in on the
    soft ones.

    Config keys: :class:`SinkageEscapeEnv`'s, with the defaults above.

    **Version History**

    * v1: twist drive interface with a slew-rate limit, traps drawn per episode, 8.5 s time
      limit.
    * v0: per-wheel commands without a slew limit; one trap (trap_length 5 m, n1 1.2);
      30 s time limit.
    """

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg.update({
            **TWIST_DRIVE,
            "trap_ranges": {"trap_length": [3.0, 9.0], "trap_n1": [1.2, 2.0],
                            "start_sinkage": [0.05, 0.2]},
        })
        return cfg
