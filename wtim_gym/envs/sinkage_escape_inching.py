"""SinkageEscapeInching-v0: the 6-wheel rover with an actuated wheelbase dug into a deep trap."""

from __future__ import annotations

from typing import Any

from wtim_gym.envs.sinkage_escape import SinkageEscapeEnv

__all__ = ["SinkageEscapeInchingEnv"]


class SinkageEscapeInchingEnv(SinkageEscapeEnv):
    r"""Escape by gait: ``rover="mer_inch"`` in a trap where full throttle digs in
    (``wtim_gym/SinkageEscapeInching-v0``).

    :class:`~wtim_gym.envs.sinkage_escape.SinkageEscapeEnv` with other defaults: the rover is
    MER with a slide on each rocker's front arm (``configs/rovers/mer_inch.yaml``: the front
    wheels move ±0.15 m relative to the bogie wheels at up to 5 cm/s), the trap is shorter
    and softer. MER's 1500:1 speed-looped wheels turn at their command whatever the load, so in
    this rate-independent soil every constant command follows full throttle's slip and sinkage
    path (``docs/environments.md``): in the trap below they spin in place (slip ~1) and sink to
    the axle; the slip controller creeps, slowly and at a high cost (its figures are not
    converged in the step: it stays in at 1.25 ms and gets out of half the episodes at
    0.3125 ms).
    What gets the rover out in every episode is a gait: braking one wheel group as an anchor
    while the slides move the other group at zero slip (inching,
    ``agents.heuristics.InchingPolicy``).

    **Scenario, goal, reward, termination**: as SinkageEscape-v0's, with these defaults:
    ``rover = "mer_inch"``, ``trap_n1 = 2.0`` (Ding's n = n0 + n1·|s| of the trap soil,
    ``lunar_nominal``: n rises from 1 at rest to 3 at full spin), ``trap_length = 3.0`` m (the
    rover starts in its middle: 1.5 m of trap and a 0.5 m graded exit, ``exit_grade``, then
    ``exit_margin = 0.3`` m to the goal, 1.8 m in all), Earth gravity (a test-bed rover),
    ``physics_dt = None`` (the rover's: 1.25 ms, at which the braked anchors hold; at MER's
    2.5 ms they slide back, ``docs/environments.md``). **Truncation**: ``max_episode_steps =
    3600`` (180 s at 20 Hz: inching at 5 cm/s strokes needs ~80 s for the 1.8 m).

    **Action** (``Box(-1, 1, (12,))``): six wheel speed commands (``a · ω_nom``, ω_nom 0.385
    rad/s), four steering angles (``a · 30°``: left front, left rear, right front, right rear)
    and two slide targets (``a · 0.15`` m, left and right: reached at the slides' 5 cm/s).
    **Observation**: SinkageEscape-v0's, with ``prev_action`` of 12 entries and the slide
    positions / 0.15 m (2, ``obs_index()["slide"]``). ``info`` adds ``slide_position`` [m],
    ``slide_work`` and ``slide_energy`` [J]: the slides' mechanical work and electrical energy
    (``max(F v, 0) / efficiency``, 0.35 in the rover file), which is part of ``energy`` and the
    reward's energy term.

    **Baselines** (``docs/environments.md``, seeds 0..7 at 1.25 ms): full throttle 0 % (0.29
    m made good, slip 0.95), the slip controller 0 % (0.61 m; at 0.3125 ms 4 of 8 in 90-142 s
    at ~2,400 J/m of wheel energy), inching 100 % (77.9 s, 1,614 J/m with the slides'
    energy; 895 J/m of it the wheels'). Every key of
    the parent can be overridden.
    """

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        cfg = super().default_config()
        cfg.update({
            "rover": "mer_inch",
            "trap_n1": 2.0,
            "trap_length": 3.0,
            "exit_grade": 0.5,
            "exit_margin": 0.3,
        })
        return cfg
