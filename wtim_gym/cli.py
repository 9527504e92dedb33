"""The ``wtim-gym`` command line (console entry point ``wtim_gym.cli:main``).

Subcommands are registered by functions in :data:`COMMANDS`; each takes the argparse subparsers
object, adds its parser and sets ``func`` (a callable ``(args) -> int``) as a default. Later
features add a command by appending its register function here.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from wtim_gym import testbed
from wtim_gym.testbed import calibration_command

#: Register functions of the top-level subcommands, in help order.
COMMANDS: list[Callable[[argparse._SubParsersAction], object]] = [
    testbed.register, calibration_command.register,
]


def build_parser() -> argparse.ArgumentParser:
    """The ``wtim-gym`` parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="wtim-gym",
        description="WTIM terramechanics gym: testbed experiments, calibration and tools.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for register in COMMANDS:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``), run the chosen command, return its status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv  # the command line, recorded by commands that write a summary
    return testbed.dispatch(args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
