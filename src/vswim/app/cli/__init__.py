"""The ``vswim`` command line: parse the arguments, call :mod:`vswim.app.run` (or the sweep or
the paper reproduction), print what was done.

JAX's 64-bit switch is turned on here, at import, before anything creates an array: the drift
is a 1e-6 fraction of the velocity it averages (docs/model.md §1), so single precision would
return noise. So is XLA's choice of loop emitters for the whole process
(:func:`vswim._compile.prefer_classic_emitters`: compiling is about twice as fast). The
subcommands live in one module each: :mod:`~vswim.app.cli.run`,
:mod:`~vswim.app.cli.evaluate`, :mod:`~vswim.app.cli.reproduce` and the sweep's.
"""

from __future__ import annotations

import os

from vswim._compile import prefer_classic_emitters

prefer_classic_emitters(os.environ)

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)


def _enable_compile_cache() -> None:
    """Keep compiled programs on disk (``VSWIM_JAX_CACHE``, default ``~/.cache/vswim/jax``;
    empty disables): compiling an optimiser step takes seconds, running one milliseconds.

    Every program is kept, however quick to compile: a run also compiles dozens of small
    ones (one per JAX operation applied outside a compiled function), 20-100 ms each, which
    together cost a second or more; read back from the cache they cost a few ms each."""
    cache = os.environ.get("VSWIM_JAX_CACHE", os.path.expanduser("~/.cache/vswim/jax"))
    if cache:
        jax.config.update("jax_compilation_cache_dir", cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)


_enable_compile_cache()

import argparse  # noqa: E402
import sys  # noqa: E402
from collections.abc import Sequence  # noqa: E402

import numpy as np  # noqa: E402

import vswim  # noqa: E402
from vswim import _aot  # noqa: E402
from vswim.app.cli import configs, evaluate, init, reproduce  # noqa: E402
from vswim.app.cli import run as run_command  # noqa: E402
from vswim.app.cli import sweep as sweep_command  # noqa: E402
from vswim.app.cli._common import (  # noqa: E402
    EXIT_FAILURE,
    EXIT_OK,
    EXIT_USAGE,
    Parser,
    UsageError,
    fail,
)
from vswim.app.config import ConfigError  # noqa: E402
from vswim.app.run import RunError, RunInterruptedError  # noqa: E402
from vswim.app.sweep import SweepUsageError  # noqa: E402

#: The subcommands in the order ``--help`` lists them, each a module with its help text
#: (``SUMMARY``, ``DESCRIPTION``, ``EPILOG``), ``add_arguments(parser)`` and ``command(args)``.
_COMMANDS = {
    "run": run_command,
    "evaluate": evaluate,
    "reproduce": reproduce,
    "sweep": sweep_command,
    "configs": configs,
    "init": init,
}

__all__ = ["build_parser", "main"]

_DESCRIPTION = """\
vswim: constrained Stokes dynamics of sphere-and-arm micro-robots (the V-shape three-sphere
robot of the seed paper, and the linear three-sphere robot), in float64 JAX, and
gradient-based optimisation of their strokes and geometry.

A run is described by a TOML config file with sections [robot], [stroke], [model],
[objective], [optimiser], [expect] and [output]; the example configs list the keys with their
meaning (`vswim configs` lists them, `vswim init NAME [DIR]` copies one, wherever vswim is
installed), and `python -m pydoc vswim.app.config` gives the full reference. Configs are
checked strictly before any work starts: an unknown or misspelt key, a wrong type, a value
out of range, an ill-posed optimisation problem or a stroke that makes spheres overlap is an
error naming the file, section and key.

Units throughout: lengths in L (mean arm length), time in 1/omega, velocities in L omega,
powers in 6 pi eta R_char L^2 omega^2."""

_EPILOG = """\
examples:
  vswim run configs/default.toml --out results/default     # optimise (what `make run` does)
  vswim run configs/paper_phase.toml --steps 20 --starts 2  # a quick variant
  vswim evaluate configs/default.toml --out results/eval    # simulate the initial stroke only
  vswim reproduce --out docs                                # the paper's claims, checked
  vswim configs                                             # the example configs shipped
  vswim init paper_phase runs/   # copies one to runs/paper_phase.toml, to run outside the repo

Run `vswim COMMAND --help` for the options of a command.
exit status: 0 success, 2 usage or configuration error (nothing is written), 1 other failure,
3 (vswim run) an [expect] check failed, the results written."""


def _version_text() -> str:
    return f"vswim {vswim.__version__} (jax {jax.__version__}, numpy {np.__version__})"


def build_parser() -> argparse.ArgumentParser:
    """The ``vswim`` argument parser with its subcommands."""
    parser = Parser(
        prog="vswim",
        description=_DESCRIPTION,
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=_version_text())
    commands = parser.add_subparsers(
        title="commands", dest="command", metavar="COMMAND", required=True
    )
    for name, module in _COMMANDS.items():
        command = commands.add_parser(
            name,
            help=module.SUMMARY,
            description=module.DESCRIPTION,
            epilog=module.EPILOG,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(command)
        command.set_defaults(handler=module.command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``vswim`` command line with ``argv`` (default ``sys.argv[1:]``); return the exit
    status: 0 on success, 2 for a usage or configuration error (one line on stderr, no file
    written), 1 for any other failure, 3 when ``vswim run`` wrote its results but an
    ``[expect]`` check failed, ``128 + N`` when signal ``N`` interrupted a run."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as err:
        return fail(str(err), EXIT_USAGE)
    except SystemExit as done:  # --help and --version print and exit
        return done.code if isinstance(done.code, int) else EXIT_OK
    cache = os.environ.get("VSWIM_JAX_CACHE", os.path.expanduser("~/.cache/vswim/jax"))
    if argv is None and cache and args.command in _EXPORTING:
        # the vswim command itself (not a call with arguments, as a test makes, which may have
        # patched what the programs compute): its programs are also kept exported, so that a
        # later run skips tracing them (vswim._aot)
        _aot.enable(os.path.join(cache, "exported"))
    try:
        return _run(args)
    finally:
        _aot.disable()


#: The commands whose programs :mod:`vswim._aot` keeps: one process on one device (a sweep
#: may span processes and devices).
_EXPORTING = ("run", "evaluate")


def _run(args: argparse.Namespace) -> int:
    """The handler of the parsed command, its errors reported as :func:`main` says."""
    try:
        return int(args.handler(args))
    except (ConfigError, UsageError, SweepUsageError) as err:
        return fail(str(err), EXIT_USAGE)
    except RunError as err:
        return fail(str(err), EXIT_FAILURE)
    except RunInterruptedError as err:
        print(f"vswim: {err}", file=sys.stderr)
        return 128 + err.signum
    except BrokenPipeError:
        # the summary's reader went away (e.g. `vswim run ... | head`): the files are written
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as err:  # e.g. --out names a path the file system refuses (too long)
        where = f"{err.filename!s}: " if err.filename is not None else ""
        return fail(f"{where}{err.strerror or err}", EXIT_FAILURE)
