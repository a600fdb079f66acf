"""``vswim reproduce``: recompute the seed paper's claims, write reproduction.md and figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from vswim.app.cli._common import EXIT_FAILURE, EXIT_OK, UsageError, fail
from vswim.app.io import output_folder_problem

__all__ = ["DESCRIPTION", "EPILOG", "OUT", "QUICK_OUT", "add_arguments", "command"]

#: Where the report goes without ``--out``: the committed docs/, or for ``--quick`` (coarse
#: figures that must not replace them) a folder of its own.
OUT, QUICK_OUT = "docs", "results/reproduce-quick"

#: One line for ``vswim --help``.
SUMMARY = (
    "recompute every numeric claim of the seed paper; write DIR/reproduction.md and "
    "DIR/figures/*.png"
)

DESCRIPTION = """\
Recompute every numeric claim of the seed paper (docs/model.md section 3) with vswim's closed
forms and with a simulation of the paper's printed model at eps = delta = 1e-3, compare the
V-robot with the linear three-sphere robot under each hydrodynamic model (paper, oseen, rpy),
and go beyond the paper (the U(Phi, rho) map, exact simulation against the asymptotic drift,
the optimal phase at finite amplitude, the free amplitude split, an optimal non-harmonic
stroke). A claim agrees when vswim's value is within one unit of the paper's last printed digit.

Files written to DIR (each atomically; reproduction.md last):
  reproduction.md              the claims table, the V-versus-linear comparison, and the
                               "Beyond the paper" section with its figures
  figures/U_map.png            U(Phi, rho) with its zero curve and the paper's extrema
  figures/asymptotics.png      V_sim / V_asym against eps and delta, per model
  figures/phase_shift.png      the optimal phase theta* - pi/2 against eps
  figures/split_efficiency.png best efficiency with the amplitude split free
  figures/fourier_stroke.png   an optimal 4-mode stroke at eps = 0.3 (not under --quick)"""

EPILOG = f"""\
examples:
  vswim reproduce                      # writes docs/reproduction.md and docs/figures/
  vswim reproduce --quick              # a quick variant (about a minute on 2 cores) in
                                       # {QUICK_OUT}/, never over the committed docs/
  vswim reproduce --out /tmp/r --quick

exit status: 0 success, 2 usage error, 1 other failure (e.g. the directory cannot be written)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``vswim reproduce``."""
    parser.add_argument(
        "--out",
        metavar="DIR",
        help=f"output directory (default: {OUT}; with --quick: {QUICK_OUT})",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="coarser grids and fewer optimiser steps in the 'Beyond the paper' section (the "
        "claims table and the comparison with the linear robot are unchanged)",
    )


def command(args: argparse.Namespace) -> int:
    """``vswim reproduce``: :func:`vswim.paper.report.write_report`, then the files written."""
    from vswim.paper.report import write_report

    if args.out is not None and not args.out:
        raise UsageError("--out DIR must not be empty")
    out = Path(args.out if args.out is not None else QUICK_OUT if args.quick else OUT)
    problem = output_folder_problem(out)
    if problem is not None:
        raise UsageError(f"--out {str(out)!r} {problem}")
    try:
        written = write_report(out, quick=args.quick)
    except OSError as err:
        return fail(f"cannot write the report to {str(out)!r}: {err}", EXIT_FAILURE)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK
