"""The checks of argument and config values that every layer of wtim_gym shares.

One helper per kind of value (a real number in an interval, an integer, a bool, one of a set of
words, a mapping, a pair of numbers, text), each raising a :class:`ValueError` whose message
names the key and what it accepts::

    <key> = <value!r>[ <unit>] is invalid: must be <what it accepts>[<why>]

The environments' config (``wtim_gym.envs``), the YAML loaders (:mod:`wtim_gym.config`, rover
files in :mod:`wtim_gym.sim.rover_config`), the motor model (:mod:`wtim_gym.sim.motor`) and the
simulation's own arguments all call these, so a value is judged the same way wherever it enters.

Conventions:

* A bool is never a number: ``True`` is rejected wherever a real number or an integer is
  expected (``control_rate=True`` is not 1 Hz). numpy's scalars are numbers (``np.float32``,
  ``np.int64``), ``np.bool_`` is a bool.
* Numbers must be finite unless a check allows infinity (``allow_inf``).
* Text that spells a number (``"1.5e3"``: PyYAML reads an exponent without a sign as a string) is
  a number only where a check says ``strings=True`` (the YAML file loaders); a keyword argument
  ``"5"`` is not a number.
* The key is a caller's label: a config path (``"reward.w_energy"``), a field
  (``"MotorParams.k_t"``) or a file and key (``"configs/soils/x.yaml: 'kc'"``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "check_bool",
    "check_choice",
    "check_int",
    "check_mapping",
    "check_pair",
    "check_real",
    "check_text",
    "interval",
    "invalid",
    "is_bool",
    "is_real",
]


def invalid(key: str, value: Any, must: str, unit: str = "", why: str = "") -> ValueError:
    """The ValueError ``<key> = <value!r>[ <unit>] is invalid: must be <must><why>``."""
    return ValueError(f"{key} = {value!r}{' ' + unit if unit else ''} is invalid: must be "
                      f"{must}{why}")


def is_bool(value: Any) -> bool:
    """``value`` is a bool (Python's or numpy's)."""
    return isinstance(value, bool | np.bool_)


def is_real(value: Any, allow_inf: bool = False) -> bool:
    """``value`` is a real number (not a bool), finite unless ``allow_inf`` (never NaN)."""
    if is_bool(value) or not isinstance(value, numbers.Real):
        return False
    v = float(value)
    return not math.isnan(v) and (allow_inf or not math.isinf(v))


def interval(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> str:
    """``[lo, hi]``, ``(lo, hi)``... as text (``%g``)."""
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _inside(v: float, lo: float, hi: float, lo_open: bool, hi_open: bool) -> bool:
    return (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)


def _to_float(value: Any, strings: bool, allow_inf: bool, allow_nan: bool = False) -> float | None:
    """The float of a real number (or, if ``strings``, of numeric text); None if it is none."""
    if strings and isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            return None
    if allow_nan and not is_bool(value) and isinstance(value, numbers.Real) \
            and math.isnan(float(value)):
        return math.nan
    if not is_real(value, allow_inf):
        return None
    return float(value)


def _real_words(lo: float, hi: float, lo_open: bool, hi_open: bool, allow_inf: bool) -> str:
    if math.isinf(lo) and math.isinf(hi) and lo < 0 < hi:
        return "a real number" if allow_inf else "a finite real number"
    return f"a real number in {interval(lo, hi, lo_open, hi_open)}"


def check_real(value: Any, key: str, lo: float = -math.inf, hi: float = math.inf,
               unit: str = "", *, lo_open: bool = False, hi_open: bool = False,
               allow_none: bool = False, allow_inf: bool = False, allow_nan: bool = False,
               strings: bool = False, why: str = "") -> float | None:
    """``value`` as a float: a real number (not a bool) in the interval from ``lo`` to ``hi``
    (``lo_open``/``hi_open``: that bound excluded), finite unless ``allow_inf``; None passes if
    ``allow_none``; NaN if ``allow_nan`` (for a caller whose own check reports it). Else a
    ValueError naming ``key``, the interval, ``unit`` and ``why``."""
    if allow_none and value is None:
        return None
    v = _to_float(value, strings, allow_inf, allow_nan)
    if v is not None and math.isnan(v):
        return v
    if v is None or not _inside(v, lo, hi, lo_open, hi_open):
        raise invalid(key, value, _real_words(lo, hi, lo_open, hi_open, allow_inf)
                      + (" or None" if allow_none else ""), unit, why)
    return v


def check_int(value: Any, key: str, lo: float = -math.inf, hi: float = math.inf,
              unit: str = "", *, allow_none: bool = False, strings: bool = False,
              integral_floats: bool = False, why: str = "") -> int | None:
    """``value`` as an int: an integer (not a bool) in [lo, hi]. ``integral_floats``: a float
    with an integer value (``4.0``) counts too; ``strings``: numeric text too (YAML)."""
    if allow_none and value is None:
        return None
    out: int | None = None
    v: Any = value
    if strings and isinstance(v, str):
        try:
            v = float(v.strip()) if any(ch in v for ch in ".eE") else int(v.strip())
        except ValueError:
            v = None
    if is_bool(v):
        out = None
    elif isinstance(v, numbers.Integral):
        out = int(v)
    elif ((integral_floats or isinstance(value, str)) and isinstance(v, numbers.Real)
          and math.isfinite(float(v)) and float(v).is_integer()):
        out = int(v)
    if out is None or not (lo <= out <= hi):
        if math.isinf(lo) and math.isinf(hi):
            must = "an integer"
        elif math.isinf(hi):
            must = f"an integer >= {lo:g}"
        else:
            must = f"an integer in [{lo:g}, {hi:g}]"
        raise invalid(key, value, must + (" or None" if allow_none else ""), unit, why)
    return out


def check_bool(value: Any, key: str, why: str = "") -> bool:
    """``value`` as a bool: True or False (numpy's too), not a number, text or None."""
    if not is_bool(value):
        raise invalid(key, value, "True or False", why=why)
    return bool(value)


def check_text(value: Any, key: str, *, nonempty: bool = True, allow_none: bool = False,
               why: str = "") -> str | None:
    """``value``: text (non-empty unless ``nonempty`` is False); None passes if ``allow_none``."""
    if allow_none and value is None:
        return None
    if not isinstance(value, str) or (nonempty and not value):
        raise invalid(key, value, ("non-empty text" if nonempty else "text")
                      + (" or None" if allow_none else ""), why=why)
    return value


def check_choice(value: Any, key: str, choices: Collection[str], why: str = "") -> str:
    """``value``: one of the words ``choices`` (exactly)."""
    if not (isinstance(value, str) and value in choices):
        raise invalid(key, value, "one of " + ", ".join(repr(c) for c in choices), why=why)
    return value


def check_mapping(value: Any, key: str, *, keys: Collection[str] | None = None,
                  what: str = "", why: str = "") -> Mapping[str, Any]:
    """``value``: a mapping with text keys, each in ``keys`` if given (an unknown one is a
    ValueError naming ``<key>.<unknown>`` and the valid keys). ``what`` describes the
    entries (``"of reward weights"``)."""
    if not isinstance(value, Mapping):
        raise invalid(key, value, "a mapping" + (f" {what}" if what else ""), why=why)
    for k in value:
        if not isinstance(k, str):
            raise invalid(key, value, "a mapping with text keys" + (f" {what}" if what else ""),
                          why=why)
        if keys is not None and k not in keys:
            raise ValueError(f"{key}.{k}: unknown key; valid: {', '.join(sorted(keys))}")
    return value


def check_pair(value: Any, key: str, lo: float = -math.inf, hi: float = math.inf,
               unit: str = "", *, ordered: bool = True, lo_open: bool = False,
               hi_open: bool = False, why: str = "") -> tuple[float, float]:
    """``value`` as two floats: a list or tuple of two real numbers (not bools) in the interval
    (``ordered``: the first <= the second, a range)."""
    ok = (isinstance(value, Sequence | np.ndarray) and not isinstance(value, str)
          and np.ndim(value) == 1 and len(value) == 2)
    if ok:
        a, b = value
        ok = (is_real(a) and is_real(b) and _inside(float(a), lo, hi, lo_open, hi_open)
              and _inside(float(b), lo, hi, lo_open, hi_open) and (not ordered or a <= b))
    if not ok:
        rng = ("finite" if math.isinf(lo) and math.isinf(hi)
               else f"in {interval(lo, hi, lo_open, hi_open)}")
        raise invalid(key, value, f"two real numbers {rng}"
                      f"{' with the first <= the second' if ordered else ''}", unit, why)
    return float(a), float(b)
