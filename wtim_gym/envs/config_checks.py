"""Checks of an environment's numeric config values, each error naming the key and its valid range.

The environments call these from ``_validate_config`` (at construction, before anything is built),
so that a bad value is a :class:`ValueError` there, never a NaN reward or observation, nor a
``TypeError`` or ``OverflowError`` from deep inside the terrain builder. Keys are dotted paths into
the config (``"reward.w_energy"``); units are SI except where the key says ``_deg``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["MAX_TERRAIN_SAMPLES", "check_int", "check_pair", "check_real", "check_terrain_grid",
           "check_terrain_size", "config_value"]

#: Largest height grid an environment builds (samples), as :class:`~wtim_gym.sim.terrain.Terrain`.
MAX_TERRAIN_SAMPLES = 4_000_000


def config_value(config: Mapping[str, Any], key: str) -> Any:
    """The value at dotted ``key`` of ``config``."""
    value: Any = config
    for part in key.split("."):
        value = value[part]
    return value


def _is_real(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _inside(v: float, lo: float, hi: float, lo_open: bool, hi_open: bool) -> bool:
    return (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)


def check_real(config: Mapping[str, Any], key: str, lo: float = -math.inf, hi: float = math.inf,
               unit: str = "", *, lo_open: bool = False, hi_open: bool = False,
               allow_none: bool = False, why: str = "") -> None:
    """``config[key]`` must be a finite real number in the interval (or None if allowed)."""
    value = config_value(config, key)
    if allow_none and value is None:
        return
    if not (_is_real(value) and _inside(float(value), lo, hi, lo_open, hi_open)):
        rng = ("a finite real number" if math.isinf(lo) and math.isinf(hi)
               else f"a real number in {_interval(lo, hi, lo_open, hi_open)}")
        raise ValueError(f"{key} = {value!r}{' ' + unit if unit else ''} is invalid: must be "
                         f"{rng}{' or None' if allow_none else ''}{why}")


def check_int(config: Mapping[str, Any], key: str, lo: int, hi: int, unit: str = "") -> None:
    """``config[key]`` must be an integer in [lo, hi]."""
    value = config_value(config, key)
    if not (isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi):
        raise ValueError(f"{key} = {value!r}{' ' + unit if unit else ''} is invalid: must be an "
                         f"integer in [{lo}, {hi}]")


def check_pair(config: Mapping[str, Any], key: str, lo: float, hi: float, unit: str = "", *,
               ordered: bool = True, lo_open: bool = False, hi_open: bool = False) -> None:
    """``config[key]`` must be two finite real numbers in the interval (``ordered``: first <=
    second, a range)."""
    value = config_value(config, key)
    try:
        a, b = value
    except (TypeError, ValueError):
        a = b = None
    ok = (_is_real(a) and _is_real(b) and _inside(float(a), lo, hi, lo_open, hi_open)
          and _inside(float(b), lo, hi, lo_open, hi_open) and (not ordered or a <= b))
    if not ok:
        raise ValueError(f"{key} = {value!r}{' ' + unit if unit else ''} is invalid: must be two "
                         f"real numbers in {_interval(lo, hi, lo_open, hi_open)}"
                         f"{' with the first <= the second' if ordered else ''}")


def check_terrain_grid(config: Mapping[str, Any], size_x: float, size_y: float,
                       spacing_key: str = "terrain_spacing") -> None:
    """The spacing at ``spacing_key`` must be in (0.005, 0.5] m and the grid of a size_x x size_y m
    terrain at that spacing at most :data:`MAX_TERRAIN_SAMPLES` samples."""
    check_real(config, spacing_key, 0.005, 0.5, "m", lo_open=True)
    h = float(config_value(config, spacing_key))
    n = (int(round(size_x / h)) + 1) * (int(round(size_y / h)) + 1)
    if n > MAX_TERRAIN_SAMPLES:
        raise ValueError(f"{spacing_key} = {h!r} m is invalid for a {size_x:g} x {size_y:g} m "
                         f"terrain: {n} samples, at most {MAX_TERRAIN_SAMPLES} (a coarser spacing "
                         f"or a smaller terrain)")


def check_terrain_size(config: Mapping[str, Any]) -> tuple[float, float]:
    """``terrain_size`` must be two lengths in [2, 200] m and the grid at ``terrain_spacing``
    within :func:`check_terrain_grid`'s bounds; returns (length along x, width along y) [m]."""
    check_pair(config, "terrain_size", 2.0, 200.0, "m", ordered=False)
    sx, sy = (float(v) for v in config_value(config, "terrain_size"))
    check_terrain_grid(config, sx, sy)
    return sx, sy
