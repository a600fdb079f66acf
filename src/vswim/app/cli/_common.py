"""What the ``vswim`` subcommands share: exit statuses, the one-line error report, argparse
types and the options of the commands that write result files."""

from __future__ import annotations

import argparse
import math
import sys
from typing import NoReturn

from vswim.app.run import UsageError

__all__ = [
    "EXIT_EXPECT",
    "EXIT_FAILURE",
    "EXIT_OK",
    "EXIT_USAGE",
    "Parser",
    "UsageError",
    "add_output_options",
    "fail",
    "non_negative_float",
    "non_negative_int",
    "positive_int",
]

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2
#: ``vswim run``: the run finished and wrote its results, but an ``[expect]`` check failed.
EXIT_EXPECT = 3


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` that raises :class:`UsageError` instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


def fail(message: str, status: int) -> int:
    """Report ``message`` on stderr as one ``vswim: error:`` line; return ``status``."""
    print(f"vswim: error: {' '.join(message.split())}", file=sys.stderr)
    return status


def _int_at_least(text: str, low: int) -> int:
    """``text`` as an integer ``>= low``; anything else (not an integer, or too small) is one
    message, the same for ``abc``, ``-3`` and ``0``."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or value < low:
        raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """An argparse type: an integer >= 0."""
    return _int_at_least(text, 0)


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _int_at_least(text, 1)


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def add_output_options(command: argparse.ArgumentParser) -> None:
    """CONFIG, ``--out DIR`` and ``--no-figures``."""
    command.add_argument(
        "config", metavar="CONFIG", help="TOML config file, e.g. configs/default.toml"
    )
    command.add_argument(
        "--out",
        metavar="DIR",
        help="output directory (created if missing; overrides [output] dir of CONFIG)",
    )
    command.add_argument(
        "--no-figures",
        action="store_true",
        help="do not draw the PNG figures (overrides [output] figures = true)",
    )
