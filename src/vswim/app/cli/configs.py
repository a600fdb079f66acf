"""``vswim configs``: list the example configs shipped with vswim (:mod:`vswim.app.examples`)."""

from __future__ import annotations

import argparse

from vswim.app import examples
from vswim.app.cli._common import EXIT_OK

__all__ = ["DESCRIPTION", "EPILOG", "add_arguments", "command"]

#: One line for ``vswim --help``.
SUMMARY = "list the example configs shipped with vswim (copy one with vswim init)"

DESCRIPTION = """\
List the example configs shipped with vswim, each with the first sentence of its opening
comment: the configs/ folder of the repository, installed with the package (so that they are
there after a plain `pip install`). Copy one into a folder with `vswim init NAME [DIR]` and run
it with `vswim run DIR/NAME.toml`; configs under sweeps/ are for `vswim sweep`."""

EPILOG = """\
examples:
  vswim configs                        # the names and what each one does
  vswim configs --path                 # the folder they are in
  vswim init paper_phase runs/         # writes runs/paper_phase.toml

exit status: 0 success, 2 usage error."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``vswim configs``."""
    parser.add_argument(
        "--path", action="store_true", help="print only the folder that holds the configs"
    )


def command(args: argparse.Namespace) -> int:
    """``vswim configs``: one line per example config (or their folder, with ``--path``)."""
    folder = examples.directory()
    if args.path:
        print(folder)
        return EXIT_OK
    names = examples.names()
    width = max(len(name) for name in names)
    print(f"example configs in {folder} (copy one with: vswim init NAME [DIR]):")
    for name in names:
        print(f"  {name:<{width}}  {examples.summary(name, width=max(40, 96 - width))}")
    return EXIT_OK
