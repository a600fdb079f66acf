"""``vswim init``: copy an example config into a folder (:func:`vswim.app.examples.copy`)."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from vswim.app import examples
from vswim.app.cli._common import EXIT_OK, UsageError
from vswim.app.io import output_folder_problem

__all__ = ["DESCRIPTION", "EPILOG", "add_arguments", "command"]

#: One line for ``vswim --help``.
SUMMARY = "copy an example config (see vswim configs) into a folder, to run or edit it"

DESCRIPTION = """\
Copy the example config NAME (one of those `vswim configs` lists; the .toml is optional, e.g.
default, paper_phase.toml or sweeps/paper_map) into DIR (default: the current folder, created
if missing) under its own file name, byte for byte. An existing file is never overwritten."""

EPILOG = """\
examples:
  vswim init default                   # writes ./default.toml
  vswim init paper_phase runs/         # writes runs/paper_phase.toml
  vswim run runs/paper_phase.toml --out runs/paper_phase

exit status: 0 success, 2 usage error (an unknown NAME, a file that exists already, a DIR that
cannot be a folder; nothing is written), 1 other failure (the file cannot be written)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``vswim init``."""
    parser.add_argument("name", metavar="NAME", help="an example config, e.g. default")
    parser.add_argument(
        "dir", metavar="DIR", nargs="?", default=".", help="where to write it (default: .)"
    )


def command(args: argparse.Namespace) -> int:
    """``vswim init NAME [DIR]``: write DIR/NAME.toml, say how to run it."""
    if not args.dir:
        raise UsageError("DIR must not be empty")
    problem = output_folder_problem(args.dir)
    if problem is not None:
        raise UsageError(f"DIR {args.dir!r} {problem}")
    try:
        target = examples.copy(args.name, args.dir)
    except examples.UnknownExampleError as err:
        raise UsageError(str(err.args[0])) from None
    except FileExistsError as err:
        where = err.filename if err.filename is not None else Path(args.dir)
        raise UsageError(f"{str(where)!r} exists already; it is not overwritten") from None
    command = "sweep" if args.name.startswith("sweeps/") else "run"
    print(f"wrote {target}")
    print(f"run it with: vswim {command} {shlex.quote(str(target))}")
    return EXIT_OK
