"""What the agents' command lines share.

* count arguments (``--episodes``, ``--n-envs``, ...) that argparse itself checks, so that
  ``--episodes 0`` is a usage error instead of an empty table of NaNs or an ``IndexError``;
* :func:`run`: errors in what the user gave (a bad config value, an unknown environment id, a
  missing file, malformed JSON) are printed as one line, ``<prog>: error: <message>``, with exit
  status 2, as argparse does for its own errors. Set ``WTIM_GYM_TRACEBACK=1`` to get the
  traceback instead.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence

import gymnasium as gym

__all__ = ["USER_ERRORS", "non_negative_int", "positive_int", "run"]

#: Exceptions that describe a problem with the user's input rather than a bug: ValueError (which
#: includes json.JSONDecodeError and wtim_gym.config.ConfigNotFoundError), missing files, and
#: gymnasium's own errors (an unregistered environment id).
USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError, gym.error.Error)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is invalid: must be >= 1")
    return value


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is invalid: must be >= 0")
    return value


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
