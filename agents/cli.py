"""What the agents' command lines share.

* count arguments (``--episodes``, ``--n-envs``, ...) that argparse itself checks, so that
  ``--episodes 0`` is a usage error instead of an empty table of NaNs or an ``IndexError``;
* :func:`jsonable`: results as strict JSON (non-finite numbers as null);
* :func:`fmt_or_dash`: a table cell of a number that may be missing (None or non-finite: "–");
* :func:`run`: errors in what the user gave (a bad config value, an unknown environment id, a
  missing file, malformed JSON) are printed as one line, ``<prog>: error: <message>``, with exit
  status 2, as argparse does for its own errors. Set ``WTIM_GYM_TRACEBACK=1`` to get the
  traceback instead.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["USER_ERRORS", "fmt_or_dash", "jsonable", "non_negative_int", "positive_int", "run"]

#: Exceptions that describe a problem with the user's input rather than a bug: ValueError (which
#: includes json.JSONDecodeError and wtim_gym.config.ConfigNotFoundError), missing files, and
#: gymnasium's own errors (an unregistered environment id).
USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError, gym.error.Error)


def _int_at_least(lo: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"{value} is invalid: must be >= {lo}")
        return value

    return parse


#: argparse type: an integer >= 1.
positive_int = _int_at_least(1)
#: argparse type: an integer >= 0.
non_negative_int = _int_at_least(0)


def run(parser: argparse.ArgumentParser, body: Callable[[argparse.Namespace], int],
        argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and return ``body(args)``; a :data:`USER_ERRORS` exception becomes
    ``parser``'s usage error (one line on stderr, exit status 2)."""
    args = parser.parse_args(argv)
    try:
        return body(args)
    except USER_ERRORS as exc:
        if os.environ.get("WTIM_GYM_TRACEBACK"):
            raise
        msg = str(exc) or type(exc).__name__
        if isinstance(exc, FileNotFoundError) and exc.filename and str(exc.filename) not in msg:
            msg = f"{msg}: {exc.filename}"
        parser.exit(2, f"{parser.prog}: error: {msg}\n")
        raise AssertionError("unreachable") from None  # parser.exit raises SystemExit


def fmt_or_dash(value: float | None, spec: str = "{:.2f}", scale: float = 1.0) -> str:
    """``spec.format(scale * value)``, or "–" if ``value`` is None or not finite (a J/m with no
    distance made, a time to goal never reached)."""
    if value is None or not math.isfinite(float(value)):
        return "–"
    return spec.format(scale * value)


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy arrays and scalars as Python lists and numbers, and non-finite floats
    (a J/m with no success, a time to goal never reached) as None: strict JSON, which ``jq``
    and other parsers read (``json.dumps`` would write NaN and Infinity)."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
