"""Checks of an environment's config values, each error naming the key and what it accepts.

The environments call these from ``_validate_config`` (at construction, before anything is built),
so that a bad value is a :class:`ValueError` there, never a NaN reward or observation, nor a
``TypeError`` or ``OverflowError`` from deep inside the terrain builder. Keys are dotted paths into
the config (``"reward.w_energy"``); units are SI except where the key says ``_deg``. The checks
themselves are :mod:`wtim_gym.validation`'s (one set for every layer): these look the dotted key
up in the config and add the terrain's own bounds.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from typing import Any

from wtim_gym import validation

__all__ = ["MAX_TERRAIN_SAMPLES", "check_bool", "check_choice", "check_goal_termination",
           "check_int", "check_mapping", "check_pair", "check_real", "check_terrain_grid",
           "check_terrain_size", "config_value"]

#: Largest height grid an environment builds (samples), as :class:`~wtim_gym.sim.terrain.Terrain`.
MAX_TERRAIN_SAMPLES = 4_000_000


def config_value(config: Mapping[str, Any], key: str) -> Any:
    """The value at dotted ``key`` of ``config``."""
    value: Any = config
    for part in key.split("."):
        value = value[part]
    return value


def check_real(config: Mapping[str, Any], key: str, lo: float = -math.inf, hi: float = math.inf,
               unit: str = "", *, lo_open: bool = False, hi_open: bool = False,
               allow_none: bool = False, why: str = "") -> float | None:
    """``config[key]`` must be a finite real number (not a bool) in the interval (or None if
    allowed): :func:`wtim_gym.validation.check_real` at the dotted ``key``."""
    return validation.check_real(config_value(config, key), key, lo, hi, unit, lo_open=lo_open,
                                 hi_open=hi_open, allow_none=allow_none, why=why)


def check_int(config: Mapping[str, Any], key: str, lo: int, hi: int, unit: str = "") -> int:
    """``config[key]`` must be an integer (not a bool) in [lo, hi]."""
    return validation.check_int(config_value(config, key), key, lo, hi, unit)


def check_pair(config: Mapping[str, Any], key: str, lo: float, hi: float, unit: str = "", *,
               ordered: bool = True, lo_open: bool = False, hi_open: bool = False,
               why: str = "") -> tuple[float, float]:
    """``config[key]`` must be two finite real numbers in the interval (``ordered``: first <=
    second, a range)."""
    return validation.check_pair(config_value(config, key), key, lo, hi, unit, ordered=ordered,
                                 lo_open=lo_open, hi_open=hi_open, why=why)


def check_bool(config: Mapping[str, Any], key: str) -> bool:
    """``config[key]`` must be True or False."""
    return validation.check_bool(config_value(config, key), key)


def check_choice(config: Mapping[str, Any], key: str, choices: Collection[str]) -> str:
    """``config[key]`` must be one of the words ``choices``."""
    return validation.check_choice(config_value(config, key), key, choices)


def check_mapping(config: Mapping[str, Any], key: str, what: str = "") -> Mapping[str, Any]:
    """``config[key]`` must be a mapping with text keys."""
    return validation.check_mapping(config_value(config, key), key, what=what)


def check_terrain_grid(config: Mapping[str, Any], size_x: float, size_y: float,
                       spacing_key: str = "terrain_spacing") -> None:
    """The spacing at ``spacing_key`` must be in (0.005, 0.5] m and the grid of a size_x x size_y m
    terrain at that spacing at most :data:`MAX_TERRAIN_SAMPLES` samples."""
    h = check_real(config, spacing_key, 0.005, 0.5, "m", lo_open=True)
    n = (int(round(size_x / h)) + 1) * (int(round(size_y / h)) + 1)
    if n > MAX_TERRAIN_SAMPLES:
        raise ValueError(f"{spacing_key} = {h!r} m is invalid for a {size_x:g} x {size_y:g} m "
                         f"terrain: {n} samples, at most {MAX_TERRAIN_SAMPLES} (a coarser spacing "
                         f"or a smaller terrain)")


def check_terrain_size(config: Mapping[str, Any]) -> tuple[float, float]:
    """``terrain_size`` must be two lengths in [2, 200] m and the grid at ``terrain_spacing``
    within :func:`check_terrain_grid`'s bounds; returns (length along x, width along y) [m]."""
    sx, sy = check_pair(config, "terrain_size", 2.0, 200.0, "m", ordered=False,
                        why=" (length along x, width along y)")
    check_terrain_grid(config, sx, sy)
    return sx, sy


def check_goal_termination(config: Mapping[str, Any]) -> None:
    """The goal tasks' termination keys (SlopeTraversal, HillsideTraversal): ``goal_radius`` in
    (0, 10] m, ``tip_angle`` in (0, 180] deg, ``slide_limit`` in (0, 100] m, ``stuck_time`` in
    (0, 1000] s."""
    check_real(config, "goal_radius", 0.0, 10.0, "m", lo_open=True)
    check_real(config, "tip_angle", 0.0, 180.0, "deg", lo_open=True)
    check_real(config, "slide_limit", 0.0, 100.0, "m", lo_open=True)
    check_real(config, "stuck_time", 0.0, 1000.0, "s", lo_open=True)
