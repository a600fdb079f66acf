"""The ``vswim`` command line: evaluate a configured robot and stroke, write result files.

All file I/O and JAX's 64-bit switch live here; the physics modules stay pure. x64 is turned on
at import, before anything creates an array: the drift is a 1e-6 fraction of the velocity it
averages (DESIGN.md §1), so single precision would return noise.
"""

from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)


def _enable_compile_cache() -> None:
    """Keep compiled programs on disk (``VSWIM_JAX_CACHE``, default ``~/.cache/vswim/jax``;
    empty disables): compiling an optimiser step takes seconds, running one milliseconds."""
    import os

    cache = os.environ.get("VSWIM_JAX_CACHE", os.path.expanduser("~/.cache/vswim/jax"))
    if cache:
        jax.config.update("jax_compilation_cache_dir", cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


_enable_compile_cache()

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import shlex  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
import zipfile  # noqa: E402
from collections.abc import Callable, Mapping, Sequence  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, NoReturn  # noqa: E402

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402
from tqdm import tqdm  # noqa: E402

import vswim  # noqa: E402
from vswim import analytic, checkpoint, objectives  # noqa: E402
from vswim.config import (  # noqa: E402
    MAX_START_SAMPLES,
    Config,
    ConfigError,
    build_optimiser,
    build_problem,
    build_robot,
    build_stroke,
    load_config,
)
from vswim.geometry import LinearRobot, Robot, VRobot, physical_radii  # noqa: E402
from vswim.optimise import (  # noqa: E402
    FAILURES,
    LoopState,
    OptimisationError,
    OptimisationResult,
    Optimiser,
    StepReport,
    optimise,
    state_template,
)
from vswim.plots import (  # noqa: E402
    CONVERGENCE,
    FIGURES,
    plot_convergence,
    write_atomic,
    write_figures,
)
from vswim.sweep import positive_int  # noqa: E402

__all__ = ["build_parser", "main"]

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2
#: ``vswim run``'s default seconds between checkpoints (``--checkpoint-every``).
_CHECKPOINT_SECONDS = 10.0

_UNITS = {
    "length": "L (mean arm length)",
    "time": "1/omega (one period is 2 pi)",
    "velocity": "L omega",
    "force": "6 pi eta R_char L omega",
    "power": "6 pi eta R_char L^2 omega^2",
    "efficiency": "E = 3 V^2 / P, dimensionless",
}

_MAIN_DESCRIPTION = """\
vswim: constrained Stokes dynamics of sphere-and-arm micro-robots (the V-shape three-sphere
robot of the seed paper, and the linear three-sphere robot), in float64 JAX, and
gradient-based optimisation of their strokes and geometry.

A run is described by a TOML config file with sections [robot], [stroke], [model],
[objective], [optimiser], [expect] and [output]; configs/*.toml list the keys with their
meaning, and `python -m pydoc vswim.config` gives the full reference. Configs are checked
strictly before any work starts: an unknown or misspelt key, a wrong type, a value out of
range, an ill-posed optimisation problem or a stroke that makes spheres overlap is an error
naming the file, section and key.

Units throughout: lengths in L (mean arm length), time in 1/omega, velocities in L omega,
powers in 6 pi eta R_char L^2 omega^2."""

_MAIN_EPILOG = """\
examples:
  vswim run configs/default.toml --out results/default     # optimise (what `make run` does)
  vswim run configs/paper_phase.toml --steps 20 --starts 2  # a quick variant
  vswim evaluate configs/default.toml --out results/eval    # simulate the initial stroke only
  vswim reproduce --out docs                                # the paper's claims, checked

Run `vswim COMMAND --help` for the options of a command.
exit status: 0 success, 2 usage or configuration error (nothing is written), 1 other failure."""

_FILES_EVALUATE = """\
  result.npz       time series over one period: one array per field of vswim.SwimResult
                   (tau, shape, shape_rate, body_velocity, multipliers, forces,
                   instantaneous_power, positions, heading, clearance, ...) plus drag_radii,
                   physical_radii, reference_shape, stroke_cos, stroke_sin and eps
  stroke_loop.png  the stroke's loop in shape space        (when [output] figures = true)
  time_series.png  shape, U_x and power over one period
  snapshots.png    the robot in the lab frame over one period"""

_EVALUATE_DESCRIPTION = f"""\
Simulate one period of the robot running the initial stroke of CONFIG ([stroke] initial:
harmonic, random or coefficients) with the hydrodynamic model of [model], print a summary and
write the results to DIR. The sections [objective], [optimiser] and [expect] are checked but
not used.

The summary gives the drift V = <U_x> (mean swimming velocity, L omega), the mean power P
(6 pi eta R_char L^2 omega^2), the Lighthill efficiency E = 3 V^2 / P, and the small-amplitude
asymptotic drift with its relative difference from V: for the V-robot the paper's eq. V,
V = 2 eps^2 delta U(Phi, rho) <l~ dphi~/dtau> (halved for the physical 'oseen' and 'rpy'
couplings), for the linear robot Golestanian & Ajdari's formula.

Files written to DIR (each atomically: a partial file is never left behind):
  result.json      drift, power, efficiency, eps, hydro, samples, robot parameters (with drag
                   and physical sphere radii), the stroke's Fourier coefficients cos and sin
                   (2 x K, row 0: l or l1, row 1: phi or l2), the asymptotic drift and relative
                   difference, versions, and the config echoed back with its defaults
{_FILES_EVALUATE}"""

_EVALUATE_EPILOG = """\
examples:
  vswim evaluate configs/default.toml                  # writes to [output] dir
  vswim evaluate configs/default.toml --out /tmp/run1  # writes to /tmp/run1

exit status: 0 success, 2 usage or configuration error (nothing is written), 1 other failure."""

_RUN_DESCRIPTION = f"""\
Optimise the stroke (and optionally the geometry Phi, rho) of CONFIG, print a summary and
write the results to DIR.

[objective] says what is optimised (DESIGN.md section 4 explains why each needs its budget):
  kind      "drift" (maximise V), "reverse" (minimise V) or "efficiency" (maximise
            Lighthill's E = 3 V^2 / P)
  stroke    "phase"     the paper's l~ = cos(tau), phi~ = cos(tau - theta), theta free
            "harmonic"  also the amplitude split free, at coefficient norm `amplitude`
            "fourier"   all 4 K coefficients free ([stroke] modes = K), under budget =
                        "power" (mean power P0 = `power`) or "amplitude" (efficiency only)
            "fixed"     the [stroke] initial stroke; only the geometry is free
  geometry  e.g. ["Phi", "rho"], within Phi_bounds and rho_bounds
[optimiser] says how: name ("lbfgs" or "adam"), steps, tolerance (on the gradient norm of
the scaled objective), rtol and patience (relative change), starts. Start 0 is the [stroke]
initial stroke; starts 1.. are random (seed [stroke] seed), all optimised at once. The best
start is reported, and simulated again with vswim.simulate: the drift, power and efficiency
written are exactly what simulate gives for the written robot and stroke.

The objective is scaled to natural units: V / (eps^2 delta) for drift and reverse,
E / (eps^2 delta^2) for efficiency. Progress (best scaled objective, starts still running)
is shown on stderr when it is a terminal. [expect] lists reference values [value, atol]
(Phi, rho, theta, scaled_value, analytic_relative) that the run checks: a failed check prints
a FAILED line and is recorded in result.json, but the exit status stays 0.

Files written to DIR (each atomically: a partial file is never left behind):
  result.json      the objective and its budget, value (V or E, unscaled) and scaled_value,
                   drift, power, efficiency, eps, hydro, samples, the optimised robot (with
                   drag and physical sphere radii) and stroke (cos and sin, 2 x K; for phase
                   and harmonic strokes also theta and the amplitudes), the history (per
                   step: best scaled objective and gradient norm; per start: final value,
                   converged and failed flags), the small-amplitude analytic optimum and the
                   relative difference where one is known, the [expect] checks, versions,
                   and the config echoed back with its defaults and overrides
{_FILES_EVALUATE}
                   (result.npz also: loss_history, grad_norm_history, per step and start)
  {CONVERGENCE}  objective, distance to the best value and gradient norm per step, for
                   every start
  {checkpoint.NAME}   the optimiser's whole state (see vswim.checkpoint), written durably
                   after the start, every --checkpoint-every seconds, on SIGINT or SIGTERM and
                   at the end; `vswim run CONFIG --resume DIR` continues from it and writes
                   the same result.json as an uninterrupted run

A start whose update lands on a non-finite objective or gradient, or on an infeasible stroke
(spheres overlapping, an arm not positive, the angle leaving (0, pi)), is frozen at its last
good iterate, left out of the result and named in a warning; if every start fails, nothing
is written but the checkpoint (exit status 1)."""

_RUN_EPILOG = """\
examples:
  vswim run configs/default.toml                          # writes to [output] dir
  vswim run configs/paper_codesign.toml --out /tmp/cd     # writes to /tmp/cd
  vswim run configs/finite_amplitude.toml --steps 30 --starts 2 --no-figures

  vswim run configs/default.toml --out r   # interrupted with Ctrl-C (progress is saved) ...
  vswim run configs/default.toml --resume r   # ... continues, and gives the same files

The same config and seed give a byte-identical result.json (it holds no timestamps), also
when the run was interrupted (Ctrl-C, SIGTERM or even SIGKILL) and resumed.
exit status: 0 success (also when an [expect] check fails: look for FAILED), 2 usage or
configuration error (nothing is written; also a --resume whose checkpoint is missing or was
written for another config), 1 other failure (e.g. no feasible starting point, or every start
failed), 130 interrupted by SIGINT (143: SIGTERM) after saving a checkpoint."""


_REPRODUCE_DESCRIPTION = """\
Recompute every numeric claim of the seed paper (DESIGN.md section 3) with vswim's closed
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

_REPRODUCE_EPILOG = """\
examples:
  vswim reproduce                      # writes docs/reproduction.md and docs/figures/
  vswim reproduce --out /tmp/r --quick # a quick variant (about a minute on 2 cores)

exit status: 0 success, 2 usage error, 1 other failure (e.g. the directory cannot be written)."""


class _UsageError(Exception):
    """A command-line usage error, reported as one line with exit status 2."""


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` that raises :class:`_UsageError` instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _version_text() -> str:
    return f"vswim {vswim.__version__} (jax {jax.__version__}, numpy {np.__version__})"


def _non_negative_float(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def _add_output_options(command: argparse.ArgumentParser) -> None:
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


def build_parser() -> argparse.ArgumentParser:
    """The ``vswim`` argument parser with its subcommands."""
    parser = _Parser(
        prog="vswim",
        description=_MAIN_DESCRIPTION,
        epilog=_MAIN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=_version_text())
    commands = parser.add_subparsers(
        title="commands", dest="command", metavar="COMMAND", required=True
    )
    run = commands.add_parser(
        "run",
        help="optimise the configured stroke (and geometry); write result.json, result.npz, "
        "figures",
        description=_RUN_DESCRIPTION,
        epilog=_RUN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_output_options(run)
    run.add_argument(
        "--steps",
        metavar="N",
        type=positive_int,
        help="the most optimiser steps per start (overrides [optimiser] steps)",
    )
    run.add_argument(
        "--starts",
        metavar="N",
        type=positive_int,
        help="number of starting points (overrides [optimiser] starts)",
    )
    run.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the interrupted run whose output folder is DIR from DIR/"
        f"{checkpoint.NAME} (CONFIG must be the same; the run's --steps, --starts and "
        "--no-figures are taken from the checkpoint) and write the results to DIR",
    )
    run.add_argument(
        "--checkpoint-every",
        metavar="SECONDS",
        type=_non_negative_float,
        default=_CHECKPOINT_SECONDS,
        help=f"seconds between checkpoints (default {_CHECKPOINT_SECONDS:g}; 0: after every "
        "step); one is also written after the start, on SIGINT or SIGTERM, and at the end",
    )
    run.set_defaults(handler=_run)
    evaluate = commands.add_parser(
        "evaluate",
        help="simulate the configured robot and initial stroke, without optimising",
        description=_EVALUATE_DESCRIPTION,
        epilog=_EVALUATE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_output_options(evaluate)
    evaluate.set_defaults(handler=_evaluate)
    reproduce = commands.add_parser(
        "reproduce",
        help="recompute every numeric claim of the seed paper; write DIR/reproduction.md and "
        "DIR/figures/*.png",
        description=_REPRODUCE_DESCRIPTION,
        epilog=_REPRODUCE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    reproduce.add_argument(
        "--out", metavar="DIR", default="docs", help="output directory (default: docs)"
    )
    reproduce.add_argument(
        "--quick",
        action="store_true",
        help="coarser grids and fewer optimiser steps in the 'Beyond the paper' section (the "
        "claims table and the comparison with the linear robot are unchanged)",
    )
    reproduce.set_defaults(handler=_reproduce)
    from vswim import sweep as sweep_module

    sweep = commands.add_parser(
        "sweep",
        help="a grid or random sample over Phi, rho, theta, eps, delta and the model, "
        "evaluated or optimised in sharded chunks; write DIR/sweep.npz, sweep.json, maps",
        description=sweep_module.DESCRIPTION,
        epilog=sweep_module.EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sweep_module.add_arguments(sweep)
    sweep.set_defaults(handler=_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``vswim`` command line with ``argv`` (default ``sys.argv[1:]``); return the exit
    status: 0 on success, 2 for a usage or configuration error (one line on stderr, no file
    written), 1 for any other failure."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as err:
        return _fail(str(err), EXIT_USAGE)
    except SystemExit as done:  # --help and --version print and exit
        return done.code if isinstance(done.code, int) else EXIT_OK
    try:
        return args.handler(args)
    except (ConfigError, _UsageError) as err:
        return _fail(str(err), EXIT_USAGE)
    except BrokenPipeError:
        # the summary's reader went away (e.g. `vswim run ... | head`): the files are written
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as err:  # e.g. --out names a path the file system refuses (too long)
        where = f"{err.filename!s}: " if err.filename is not None else ""
        return _fail(f"{where}{err.strerror or err}", EXIT_FAILURE)


def _fail(message: str, status: int) -> int:
    print(f"vswim: error: {' '.join(message.split())}", file=sys.stderr)
    return status


# --------------------------------------------------------------------------------------------
# Shared by the commands: output directory, result entries, writing
# --------------------------------------------------------------------------------------------


def _output_dir(args: argparse.Namespace, cfg: Config) -> Path:
    """``--out`` or ``[output] dir``; an existing non-directory is a usage error."""
    if args.out is not None and not args.out:
        raise _UsageError("--out DIR must not be empty")
    out = Path(args.out) if args.out is not None else Path(cfg.output.dir)
    if out.exists() and not out.is_dir():
        where = "--out" if args.out is not None else f"{cfg.source}: [output] dir"
        raise _UsageError(f"{where} {str(out)!r} exists and is not a directory")
    return out


def _robot_entry(cfg: Config, robot: Robot) -> dict[str, Any]:
    """The robot's parameters (those of ``robot``, which may be optimised), its drag radii
    ``R_nu`` (units of ``R_char``) and physical radii ``a_nu = (2 delta / 3) R_nu`` (``L``)."""
    entry: dict[str, Any] = dict(cfg.robot.to_dict())
    if isinstance(robot, VRobot):
        entry |= {"Phi": float(robot.Phi), "rho": float(robot.rho), "delta": float(robot.delta)}
    entry["drag_radii"] = np.asarray(robot.drag_radii()).tolist()
    entry["physical_radii"] = np.asarray(physical_radii(robot)).tolist()
    return entry


def _stroke_entry(cfg: Config, robot: Robot, stroke: vswim.FourierStroke) -> dict[str, Any]:
    return {
        "initial": cfg.stroke.initial,
        "modes": stroke.modes,
        "shape_names": list(type(robot).shape_names),
        "cos": np.asarray(stroke.cos).tolist(),
        "sin": np.asarray(stroke.sin).tolist(),
    }


def _period_entry(result: vswim.SwimResult) -> dict[str, Any]:
    """Period means of one simulation (``L omega``, ``6 pi eta R_char L^2 omega^2``, ``L``)."""
    return {
        "drift": float(result.drift),
        "power": float(result.power),
        "efficiency": float(result.efficiency),
    }


def _motion_entry(result: vswim.SwimResult) -> dict[str, Any]:
    return {
        "displacement_per_period": np.asarray(result.displacement).tolist(),
        "rotation_per_period": float(result.rotation),
        "min_clearance": float(np.min(np.asarray(result.clearance))),
    }


def _versions() -> dict[str, str]:
    return {
        "vswim": vswim.__version__,
        "jax": jax.__version__,
        "numpy": np.__version__,
        "optax": optax.__version__,
    }


def _finite_or_none(value: Any) -> Any:
    """Replace non-finite floats by ``None`` so that the JSON stays standard."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


def _json_bytes(payload: Mapping[str, Any]) -> bytes:
    return (json.dumps(_finite_or_none(dict(payload)), indent=2, allow_nan=False) + "\n").encode()


def _result_arrays(
    cfg: Config, robot: Robot, stroke: vswim.FourierStroke, result: vswim.SwimResult
) -> dict[str, np.ndarray]:
    arrays = {name: np.asarray(getattr(result, name)) for name in result._fields}
    arrays |= {
        "drag_radii": np.asarray(robot.drag_radii()),
        "physical_radii": np.asarray(physical_radii(robot)),
        "reference_shape": np.asarray(robot.reference_shape()),
        "stroke_cos": np.asarray(stroke.cos),
        "stroke_sin": np.asarray(stroke.sin),
        "eps": np.asarray(cfg.stroke.eps),
    }
    return arrays


def _npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """An ``.npz`` archive (readable by ``numpy.load``) with fixed timestamps: byte-identical
    for identical arrays, unlike ``numpy.savez``."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for name, array in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with archive.open(info, "w", force_zip64=True) as handle:
                np.lib.format.write_array(handle, np.asarray(array, order="C"), allow_pickle=False)
    return buffer.getvalue()


def _write_results(
    out: Path,
    payload: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
    draw: Callable[[Path], None] | None,
) -> int | None:
    """Write result.npz, the figures (``draw(out)``) and, last, result.json (its presence
    marks a complete run). Returns ``None``, or the exit status after reporting an OS error."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "result.npz", _npz_bytes(arrays))
        if draw is not None:
            draw(out)
        write_atomic(out / "result.json", _json_bytes(payload))
    except OSError as err:
        return _fail(f"cannot write results to {str(out)!r}: {err}", EXIT_FAILURE)
    return None


_ASCII = {"Phi": "Phi", "rho": "rho", "delta": "delta", "theta": "theta", "theta1": "theta1",
          "eps": "eps", "beta": "beta"}  # fmt: skip
_MATHTEXT = {"Phi": r"$\Phi$", "rho": r"$\rho$", "delta": r"$\delta$", "theta": r"$\theta$",
             "theta1": r"$\theta_1$", "eps": r"$\varepsilon$", "beta": r"$\beta$"}  # fmt: skip


def _describe_robot(cfg: Config, robot: Robot, sym: Mapping[str, str]) -> str:
    if isinstance(robot, VRobot):
        text = (
            f"V-robot {sym['Phi']} = {float(robot.Phi):.6g}, {sym['rho']} = {float(robot.rho):.6g}"
        )
    else:
        text = f"linear robot, radii {', '.join(f'{a:.4g}' for a in cfg.robot.radii or ())}"
    return text + f", {sym['delta']} = {cfg.robot.delta:.4g}"


def _describe(cfg: Config, *, mathtext: bool = False) -> str:
    """One line describing the configured run (symbols in mathtext for figure titles)."""
    sym = _MATHTEXT if mathtext else _ASCII
    s, m = cfg.stroke, cfg.model
    if s.initial == "harmonic":
        stroke = f"harmonic stroke {sym['theta']} = {s.theta:.6g}, {sym['theta1']} = {s.theta1:.4g}"
    elif s.initial == "random":
        stroke = f"random stroke (seed {s.seed})"
    else:
        stroke = "stroke from given coefficients"
    return (
        f"{_describe_robot(cfg, build_robot(cfg), sym)}; {stroke}, K = {s.modes}, "
        f"{sym['eps']} = {s.eps:.4g}; {m.hydro} hydrodynamics, {m.samples} samples"
    )


# --------------------------------------------------------------------------------------------
# evaluate
# --------------------------------------------------------------------------------------------


def _sweep(args: argparse.Namespace) -> int:
    """``vswim sweep``: run by :func:`vswim.sweep.command`; its usage errors exit with 2."""
    from vswim.sweep import SweepUsageError, command

    try:
        return command(args)
    except SweepUsageError as err:
        raise _UsageError(str(err)) from err


def _reproduce(args: argparse.Namespace) -> int:
    from vswim.report import write_report

    if not args.out:
        raise _UsageError("--out DIR must not be empty")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise _UsageError(f"--out {str(out)!r} exists and is not a directory")
    try:
        written = write_report(out, quick=args.quick)
    except OSError as err:
        return _fail(f"cannot write the report to {str(out)!r}: {err}", EXIT_FAILURE)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def _evaluate(args: argparse.Namespace) -> int:
    """``vswim evaluate``: validate the config, simulate one period of its initial stroke, and
    write result.json, result.npz and the figures (drift in ``L omega``, power in
    ``6 pi eta R_char L^2 omega^2``). Config errors propagate as :class:`ConfigError`."""
    cfg = load_config(args.config)
    out = _output_dir(args, cfg)
    figures = cfg.output.figures and not args.no_figures

    robot, stroke = build_robot(cfg), build_stroke(cfg)
    result = vswim.simulate(
        robot, stroke, eps=cfg.stroke.eps, hydro=cfg.model.hydro, samples=cfg.model.samples
    )
    asymptotic, formula = _asymptotic_drift(cfg, robot, stroke)
    drift = float(result.drift)
    relative = (drift - asymptotic) / asymptotic if asymptotic != 0.0 else None
    names = ["result.json", "result.npz", *(FIGURES if figures else ())]
    payload = {
        "command": "evaluate",
        "config_file": str(args.config),
        **_period_entry(result),
        "eps": cfg.stroke.eps,
        "hydro": cfg.model.hydro,
        "samples": cfg.model.samples,
        **_motion_entry(result),
        "robot": _robot_entry(cfg, robot),
        "stroke": _stroke_entry(cfg, robot, stroke),
        "analytic": {"drift": asymptotic, "relative_difference": relative, "formula": formula},
        "units": dict(_UNITS),
        "versions": _versions(),
        "config": cfg.to_dict(),
        "files": names,
    }

    def draw(directory: Path) -> None:
        write_figures(result, robot, directory, subtitle=_describe(cfg, mathtext=True))

    failed = _write_results(
        out, payload, _result_arrays(cfg, robot, stroke, result), draw if figures else None
    )
    if failed is not None:
        return failed
    rel = f"{relative:+.3e}" if relative is not None else "undefined (asymptotic drift is 0)"
    print(
        "\n".join(
            [
                f"vswim evaluate {args.config}",
                f"  run         {_describe(cfg)}",
                *_period_lines(result),
                f"  asymptotic  V0 = {asymptotic:.6e} L omega, relative difference "
                f"(V - V0)/V0 = {rel}",
                f"              from {formula}",
                f"  wrote       {out}/: {', '.join(names)}",
            ]
        )
    )
    return EXIT_OK


def _period_lines(result: vswim.SwimResult) -> list[str]:
    return [
        f"  drift       V = {float(result.drift):.6e} L omega",
        f"  power       P = {float(result.power):.6e} (6 pi eta R_char L^2 omega^2)",
        f"  efficiency  E = 3 V^2 / P = {float(result.efficiency):.6e}",
    ]


def _asymptotic_drift(cfg: Config, robot: Robot, stroke: vswim.FourierStroke) -> tuple[float, str]:
    """Leading-order drift (units ``L omega``) for the configured robot, and its formula."""
    eps, hydro = cfg.stroke.eps, cfg.model.hydro
    if isinstance(robot, VRobot):
        value = analytic.drift(robot.Phi, robot.rho, robot.delta, eps, stroke, hydro)
        formula = "V = 2 eps^2 delta U(Phi, rho) <l~ dphi~/dtau> (paper eq. V, coupling delta)"
        if hydro != "paper":
            formula += " x 1/2 for the physical Oseen coupling delta/2"
    else:
        value = analytic.linear_drift(robot.radii, robot.delta, eps, stroke, hydro)
        formula = (
            "V = (7/2) R1 R2 R3 / (R1 + R2 + R3)^2 eps^2 delta <l~1 dl~2/dtau> "
            "(Golestanian & Ajdari 2008, Oseen coupling delta/2)"
        )
        if hydro == "paper":
            formula += " x 2 for the paper's coupling delta"
    return float(value), formula


# --------------------------------------------------------------------------------------------
# run
# --------------------------------------------------------------------------------------------

#: The objective in natural units, by kind: symbol (ASCII, mathtext) and the unit's formula.
_OBJECTIVE_SYMBOLS = {
    "drift": ("V / (eps^2 delta)", r"$V / (\varepsilon^2\delta)$", "eps^2 delta"),
    "reverse": ("V / (eps^2 delta)", r"$V / (\varepsilon^2\delta)$", "eps^2 delta"),
    "efficiency": ("E / (eps^2 delta^2)", r"$E / (\varepsilon^2\delta^2)$", "eps^2 delta^2"),
}


def _with_overrides(cfg: Config, args: argparse.Namespace) -> Config:
    """``cfg`` with ``--steps`` and ``--starts`` applied to ``[optimiser]``."""
    changes = {k: getattr(args, k) for k in ("steps", "starts") if getattr(args, k) is not None}
    if not changes:
        return cfg
    starts = changes.get("starts", cfg.optimiser.starts)
    if starts * cfg.model.samples > MAX_START_SAMPLES:
        raise _UsageError(
            f"--starts {starts} times [model] samples = {cfg.model.samples} is "
            f"{starts * cfg.model.samples}; it must be at most {MAX_START_SAMPLES} (every start "
            "is optimised at once, each sample held in memory)"
        )
    return dataclasses.replace(cfg, optimiser=dataclasses.replace(cfg.optimiser, **changes))


def _starting_points(
    cfg: Config, problem: objectives.Problem
) -> tuple[dict[str, jax.Array], list[str]]:
    """Start 0 from the ``[stroke]`` initial stroke (and the configured geometry), starts
    ``1..B-1`` random over the feasible box (``jax.random.key([stroke] seed)``); leading axis
    ``B``. Also a short description of each start."""
    starts = cfg.optimiser.starts
    first = objectives.initial_parameters(problem, build_stroke(cfg))
    params = jax.tree_util.tree_map(lambda x: jnp.asarray(x)[None], first)
    if starts > 1:
        rest = objectives.random_parameters(problem, jax.random.key(cfg.stroke.seed), starts - 1)
        params = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a, b], axis=0), params, rest)
    return params, ["configured"] + ["random"] * (starts - 1)


def _objective_of_loss(kind: str, loss: np.ndarray) -> np.ndarray:
    """The scaled objective from the scaled loss (the loss is ``-V``, ``+V`` or ``-E``)."""
    return np.asarray(loss) if kind == "reverse" else -np.asarray(loss)


class _Progress:
    """A tqdm bar on stderr (quiet unless stderr is a terminal), advanced once per step."""

    def __init__(self, kind: str, steps: int, starts: int) -> None:
        self.kind, self.starts = kind, starts
        self.symbol = _OBJECTIVE_SYMBOLS[kind][0]
        self.bar = tqdm(
            total=steps, desc="optimising", unit="step", file=sys.stderr, disable=None,
            dynamic_ncols=True,
        )  # fmt: skip

    def __call__(self, report: StepReport) -> None:
        best = float(_objective_of_loss(self.kind, np.asarray(report.best)))
        active = int(np.sum(report.active))
        self.bar.set_postfix_str(
            f"best {self.symbol} = {best:.8g}, {active}/{self.starts} starts running",
            refresh=False,
        )
        self.bar.update(1)

    def close(self) -> None:
        """End the bar; when every start stopped early, at 100% of the steps taken."""
        if self.bar.n < (self.bar.total or 0):
            self.bar.total = self.bar.n
            self.bar.refresh()
        self.bar.close()


def _concrete(robot: Robot, stroke: vswim.FourierStroke) -> tuple[Robot, vswim.FourierStroke]:
    """The decoded robot and stroke as plain float64 values (what result.json holds)."""
    if isinstance(robot, VRobot):
        robot = VRobot(Phi=float(robot.Phi), rho=float(robot.rho), delta=float(robot.delta))
    else:
        robot = LinearRobot(delta=float(robot.delta), radii=np.asarray(robot.radii, dtype=float))
    stroke = vswim.FourierStroke(
        cos=np.asarray(stroke.cos, dtype=float), sin=np.asarray(stroke.sin, dtype=float)
    )
    return robot, stroke


def _mode_one(stroke: vswim.FourierStroke) -> dict[str, Any]:
    """Phase lag and amplitudes of mode 1: ``q~_i = a_i cos(tau + phase_i)``, ``theta`` the lag
    of the second coordinate behind the first in ``[0, 2 pi)``, ``beta = atan2(a_2, a_1)``."""
    c, s = np.asarray(stroke.cos)[:, 0], np.asarray(stroke.sin)[:, 0]
    phases = np.angle(c - 1j * s)
    theta = float(np.mod(phases[0] - phases[1], 2.0 * np.pi))
    amplitudes = np.hypot(c, s)
    return {
        "theta": theta,
        "amplitudes": amplitudes.tolist(),
        "beta": float(np.arctan2(amplitudes[1], amplitudes[0])),
    }


def _history_entry(kind: str, opt: OptimisationResult, origins: Sequence[str]) -> dict[str, Any]:
    """Per step: the best scaled objective over the starts that did not fail, and the
    gradient norm of the start that is best at that step; per start: the full curves, the final
    value, the flags and, for a failed start, why and at which step it was frozen
    (``at_domain_edge``: its last line search met only non-finite or infeasible points)."""
    objective = _objective_of_loss(kind, opt.loss_history)
    loss = np.where(opt.failed[None, :], np.inf, np.asarray(opt.loss_history))
    loss = np.where(np.isfinite(loss), loss, np.inf)
    leader = np.argmin(loss, axis=1)
    rows = np.arange(loss.shape[0])
    final = _objective_of_loss(kind, np.asarray(opt.evaluation.loss))
    return {
        "steps_taken": int(opt.steps_taken),
        "best_start": int(opt.best),
        "best_scaled_value": objective[rows, leader].tolist(),
        "best_grad_norm": np.asarray(opt.grad_norm_history)[rows, leader].tolist(),
        "starts": [
            {
                "origin": origins[b],
                "final_scaled_value": float(final[b]),
                "converged": bool(opt.converged[b]),
                "failed": bool(opt.failed[b]),
                "failure": FAILURES[int(opt.failure[b])] if opt.failed[b] else None,
                "failure_step": int(opt.failure_step[b]) if opt.failed[b] else None,
                "at_domain_edge": bool(opt.state.edge[b]),
            }
            for b in range(len(origins))
        ],
        "scaled_value_per_start": objective.tolist(),
        "grad_norm_per_start": np.asarray(opt.grad_norm_history).tolist(),
    }


def _analytic_entry(
    problem: objectives.Problem, robot: Robot, value: float, mode_one: Mapping[str, Any] | None
) -> dict[str, Any] | None:
    """The small-amplitude optimum at the returned geometry
    (:func:`vswim.objectives.asymptotic_reference`), and how far the result is from it."""
    ref = objectives.asymptotic_reference(problem, robot)
    if ref is None:
        return None
    entry = dict(ref)
    entry["relative_difference"] = (value - ref["value"]) / ref["value"] if ref["value"] else None
    if ref.get("equal_split_value"):
        # what freeing the split between l~ and phi~ gains over the paper's equal amplitudes
        entry["gain_over_equal_split"] = value / ref["equal_split_value"] - 1.0
    for key in ("theta", "beta"):
        if key in ref and mode_one is not None and problem.stroke in ("phase", "harmonic"):
            entry[f"{key}_shift"] = mode_one[key] - ref[key]
    return entry


def _expect_entry(
    cfg: Config,
    robot: Robot,
    scaled: float,
    mode_one: Mapping[str, Any] | None,
    analytic_entry: Mapping[str, Any] | None,
) -> dict[str, dict[str, Any]]:
    """Each ``[expect]`` check: expected value, tolerance, what was found, and whether
    ``|got - expected| <= atol`` (``analytic_relative``: ``got = |value/analytic - 1| <= atol``)."""
    got: dict[str, float | None] = {"scaled_value": scaled}
    if isinstance(robot, VRobot):
        got |= {"Phi": float(robot.Phi), "rho": float(robot.rho)}
    if mode_one is not None:
        got["theta"] = mode_one["theta"]
    relative = analytic_entry.get("relative_difference") if analytic_entry else None
    got["analytic_relative"] = abs(relative) if relative is not None else None
    checks = {}
    for key, expected, atol in cfg.expect.items():
        value = got.get(key)
        if value is None:
            ok = False
        elif key == "analytic_relative":
            ok = value <= atol
        else:
            ok = abs(value - expected) <= atol
        checks[key] = {"expected": expected, "atol": atol, "got": value, "ok": bool(ok)}
    return checks


class _Signals:
    """SIGINT and SIGTERM during ``vswim run``. The first only records :attr:`signum`, which the
    checkpointer looks at after every step (it then saves the state and stops the run); a
    second one raises ``KeyboardInterrupt`` at once. Installed only in the main thread."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> _Signals:
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: object) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum


class _StopSignalError(Exception):
    """Raised by :class:`_Checkpointer` after saving the state, when a signal asked to stop."""


class _Checkpointer:
    """``on_step`` of :func:`vswim.optimise.optimise`: writes ``DIR/checkpoint.npz`` after the
    start, whenever ``every`` seconds have passed since the last one, and when a signal asked
    to stop (then raises :class:`_StopSignalError`)."""

    def __init__(self, out: Path, meta: Mapping[str, Any], every: float, signals: _Signals):
        self.path, self.meta, self.every, self.signals = out / checkpoint.NAME, meta, every, signals
        self.step: int | None = None  # step of the last checkpoint written
        self.last = time.monotonic()

    def write(self, state: LoopState) -> None:
        if self.step == state.step:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        checkpoint.write(self.path, state, self.meta)
        self.step, self.last = state.step, time.monotonic()

    def __call__(self, state: LoopState) -> None:
        stop = self.signals.signum is not None
        if stop or state.step == 0 or time.monotonic() - self.last >= self.every:
            self.write(state)
        if stop:
            raise _StopSignalError

    def resume_hint(self, config: str) -> str:
        """Where the last checkpoint is and how to continue from it (part of one line)."""
        if self.step is None:
            return "no checkpoint was written yet: nothing to resume, run it again"
        out = shlex.quote(str(self.path.parent))
        return (
            f"step {self.step} is saved in {self.path}; continue with: "
            f"vswim run {shlex.quote(config)} --resume {out}"
        )


def _json_normal(value: Any) -> Any:
    """``value`` as JSON would give it back (tuples become lists)."""
    return json.loads(json.dumps(value))


def _first_difference(stored: Any, here: Any, where: str = "") -> str | None:
    """The first key at which two config dicts differ, as ``[section] key = A there, B here``."""
    if isinstance(stored, dict) and isinstance(here, dict):
        for key in [*stored, *(k for k in here if k not in stored)]:
            inner = f"[{key}]" if not where else f"{where} {key}"
            found = _first_difference(stored.get(key), here.get(key), inner)
            if found is not None:
                return found
        return None
    if stored == here:
        return None

    def show(value: Any) -> str:
        return "unset" if value is None else json.dumps(value)

    return f"{where} = {show(stored)} in the checkpoint, {show(here)} here"


def _resume_header(args: argparse.Namespace) -> dict[str, Any] | None:
    """For ``--resume DIR``: DIR's checkpoint header, after setting ``--out DIR`` and the
    interrupted run's ``--steps``, ``--starts`` and ``--no-figures`` (where not given)."""
    if args.resume is None:
        return None
    if not args.resume:
        raise _UsageError("--resume DIR must not be empty")
    if args.out is not None and Path(args.out) != Path(args.resume):
        raise _UsageError(
            f"--out {args.out!r} and --resume {args.resume!r} differ: a resumed run writes to "
            "the folder it resumes"
        )
    args.out = args.resume
    try:
        header = checkpoint.read_header(Path(args.resume) / checkpoint.NAME)
    except checkpoint.CheckpointError as err:
        raise _UsageError(f"cannot resume: {err}") from None
    overrides = header.get("overrides") or {}
    for key in ("steps", "starts"):
        if getattr(args, key) is None:
            setattr(args, key, overrides.get(key))
    args.no_figures = args.no_figures or bool(header.get("no_figures"))
    return header


def _check_resumable(header: Mapping[str, Any], meta: Mapping[str, Any], where: Path) -> None:
    """Refuse (usage error) to resume a checkpoint written for another config or versions."""
    difference = _first_difference(header.get("config"), _json_normal(meta["config"]))
    if difference is not None:
        raise _UsageError(
            f"cannot resume {str(where)!r}: its checkpoint was written for another config "
            f"({difference}); run without --resume to start afresh"
        )
    stored = header.get("versions") or {}
    if stored != meta["versions"]:
        there = ", ".join(f"{k} {v}" for k, v in sorted(stored.items()))
        here = ", ".join(f"{k} {v}" for k, v in sorted(meta["versions"].items()))
        raise _UsageError(
            f"cannot resume {str(where)!r}: its checkpoint was written by {there}, this is "
            f"{here}; the continued run would not be bit-identical"
        )


def _run(args: argparse.Namespace) -> int:
    """``vswim run``: validate the config, optimise from all starts at once (checkpointing the
    loop; see :func:`_optimise_run`), re-simulate the best robot and stroke with
    :func:`vswim.simulate`, check ``[expect]``, and write result.json, result.npz and the
    figures. Config errors propagate as :class:`ConfigError`, bad ``--resume`` as
    :class:`_UsageError`."""
    with _Signals() as signals:
        checkpointer: _Checkpointer | None = None
        try:
            header = _resume_header(args)
            cfg = _with_overrides(load_config(args.config), args)
            out = _output_dir(args, cfg)
            problem, optimiser = build_problem(cfg), build_optimiser(cfg)
            params, origins = _starting_points(cfg, problem)
            meta = {
                "command": "run",
                "config_file": str(args.config),
                "config": cfg.to_dict(),
                "overrides": {"steps": args.steps, "starts": args.starts},
                "no_figures": bool(args.no_figures),
                "origins": origins,
                "versions": _versions(),
            }
            resume = None
            if header is not None:
                _check_resumable(header, meta, out)
                template = state_template(problem, params, optimiser, int(header["step"]))
                try:
                    resume = checkpoint.read(out / checkpoint.NAME, template)
                except checkpoint.CheckpointError as err:
                    raise _UsageError(f"cannot resume: {err}") from None
            checkpoint.remove_stale_temporaries(out)
            checkpointer = _Checkpointer(out, meta, args.checkpoint_every, signals)
            opt = _optimise_run(args, cfg, out, problem, optimiser, params, origins,
                                resume, checkpointer)  # fmt: skip
            if isinstance(opt, int):
                return opt
        except KeyboardInterrupt:  # a second signal: stop at once
            hint = checkpointer.resume_hint(args.config) if checkpointer else "nothing saved"
            print(f"vswim: interrupted; {hint}", file=sys.stderr)
            return 128 + (signals.signum or signal.SIGINT)
    # the optimisation is finished and saved: the results are written whatever comes
    try:
        return _write_run(args, cfg, out, problem, origins, opt)
    except KeyboardInterrupt:
        print(
            "vswim: interrupted while writing the results; "
            + checkpointer.resume_hint(args.config),
            file=sys.stderr,
        )
        return 128 + signal.SIGINT


def _optimise_run(
    args: argparse.Namespace,
    cfg: Config,
    out: Path,
    problem: objectives.Problem,
    optimiser: Optimiser,
    params: dict[str, jax.Array],
    origins: list[str],
    resume: LoopState | None,
    checkpointer: _Checkpointer,
) -> OptimisationResult | int:
    """Optimise with a progress bar and checkpoints; the result, or the exit status of a run
    that was stopped (by a signal: 128 + its number, after saving) or failed (1)."""
    progress = _Progress(problem.objective, optimiser.steps, cfg.optimiser.starts)
    if resume is not None:
        progress.bar.update(resume.step)
    try:
        opt = optimise(
            problem, params, optimiser, progress=progress, resume=resume, on_step=checkpointer
        )
        checkpointer.write(opt.state)
    except _StopSignalError:
        progress.close()
        hint = checkpointer.resume_hint(args.config)
        print(f"vswim: interrupted; {hint}", file=sys.stderr)
        return 128 + (checkpointer.signals.signum or signal.SIGINT)
    except OptimisationError as err:
        progress.close()
        if err.state is None:
            return _fail(str(err), EXIT_FAILURE)
        try:
            checkpointer.write(err.state)
        except OSError as write_err:
            return _fail(f"{err}; cannot save the last good iterates: {write_err}", EXIT_FAILURE)
        return _fail(
            f"{err}; nothing is written but the last good iterates, in {checkpointer.path}",
            EXIT_FAILURE,
        )
    except OSError as err:
        progress.close()
        return _fail(f"cannot write the checkpoint {str(checkpointer.path)!r}: {err}", EXIT_FAILURE)
    progress.close()
    for line in opt.state.failures(origins):
        print(f"vswim: warning: {line}; that start is left out of the result", file=sys.stderr)
    if opt.state.edge[opt.best]:
        print(
            f"vswim: warning: the best start ({opt.best}) stopped against the edge of the domain "
            "(its line search met only a non-finite objective or an infeasible stroke): the "
            "result is its last good iterate, not a stationary point (gradient norm "
            f"{float(opt.grad_norm_history[-1, opt.best]):.3g})",
            file=sys.stderr,
        )
    if checkpointer.signals.signum is not None:
        hint = checkpointer.resume_hint(args.config)
        print(f"vswim: interrupted before writing the results; {hint}", file=sys.stderr)
        return 128 + checkpointer.signals.signum
    return opt


def _write_run(
    args: argparse.Namespace,
    cfg: Config,
    out: Path,
    problem: objectives.Problem,
    origins: list[str],
    opt: OptimisationResult,
) -> int:
    """Simulate the best start again, check ``[expect]``, write the results, print the summary."""
    figures = cfg.output.figures and not args.no_figures
    kind = problem.objective
    robot, stroke = _concrete(*objectives.decode(problem, opt.best_params))
    try:
        result = vswim.simulate(
            robot, stroke, eps=cfg.stroke.eps, hydro=cfg.model.hydro, samples=cfg.model.samples
        )
    except (ValueError, FloatingPointError) as err:  # StrokeInfeasibleError is a ValueError
        return _fail(f"the optimised stroke does not simulate: {err}", EXIT_FAILURE)
    value = float(result.efficiency if kind == "efficiency" else result.drift)
    scale = float(problem.scale)
    scaled = value / scale
    mode_one = _mode_one(stroke) if problem.stroke in ("phase", "harmonic") else None
    analytic_entry = _analytic_entry(problem, robot, value, mode_one)
    checks = _expect_entry(cfg, robot, scaled, mode_one, analytic_entry)
    names = ["result.json", "result.npz", *((*FIGURES, CONVERGENCE) if figures else ())]
    names.append(checkpoint.NAME)

    stroke_entry = _stroke_entry(cfg, robot, stroke) | {"family": problem.stroke}
    if mode_one is not None:
        stroke_entry |= mode_one
    budget_value = None
    if problem.stroke == "harmonic" or problem.budget is not None:
        budget_value = float(problem.budget_value)
    payload = {
        "command": "run",
        "config_file": str(args.config),
        "overrides": {"steps": args.steps, "starts": args.starts},
        "objective": {
            "kind": kind,
            "stroke": problem.stroke,
            "budget": problem.budget,
            "budget_value": budget_value,
            "geometry": list(problem.geometry),
            "modes": problem.modes if problem.stroke == "fourier" else 1,
            "scale": scale,
            "scale_formula": _OBJECTIVE_SYMBOLS[kind][2],
            "seed": cfg.stroke.seed,
            "starts": cfg.optimiser.starts,
        },
        "value": value,
        "scaled_value": scaled,
        **_period_entry(result),
        "eps": cfg.stroke.eps,
        "hydro": cfg.model.hydro,
        "samples": cfg.model.samples,
        **_motion_entry(result),
        "robot": _robot_entry(cfg, robot) | {"optimised": list(problem.geometry)},
        "stroke": stroke_entry,
        "history": _history_entry(kind, opt, origins),
        "analytic": analytic_entry,
        "expect": checks,
        "units": dict(_UNITS),
        "versions": _versions(),
        "config": cfg.to_dict(),
        "files": names,
    }
    arrays = _result_arrays(cfg, robot, stroke, result)
    arrays |= {
        "loss_history": np.asarray(opt.loss_history),
        "grad_norm_history": np.asarray(opt.grad_norm_history),
    }
    subtitle = _describe_run(cfg, problem, robot, mode_one, mathtext=True)

    def draw(directory: Path) -> None:
        write_figures(result, robot, directory, subtitle=subtitle)
        plot_convergence(
            _objective_of_loss(kind, opt.loss_history),
            np.asarray(opt.grad_norm_history),
            directory / CONVERGENCE,
            best=opt.best,
            converged=np.asarray(opt.converged),
            failed=np.asarray(opt.failed),
            label=_OBJECTIVE_SYMBOLS[kind][1],
            origins=origins,
            subtitle=subtitle,
        )

    failed = _write_results(out, payload, arrays, draw if figures else None)
    if failed is not None:
        return failed
    _print_run_summary(args.config, cfg, problem, payload, out)
    return EXIT_OK


def _describe_run(
    cfg: Config,
    problem: objectives.Problem,
    robot: Robot,
    mode_one: Mapping[str, Any] | None,
    *,
    mathtext: bool = False,
) -> str:
    """One line describing an optimised run: problem, result, model."""
    sym = _MATHTEXT if mathtext else _ASCII
    free = f" ({', '.join(sym[g] for g in problem.geometry)} optimised)" if problem.geometry else ""
    if mode_one is not None:
        stroke = f"{problem.stroke} stroke {sym['theta']} = {mode_one['theta']:.6g}"
        if problem.stroke == "harmonic":
            stroke += f", {sym['beta']} = {mode_one['beta']:.4g}"
    elif problem.stroke == "fourier":
        stroke = f"Fourier stroke, K = {problem.modes}, {problem.budget} budget"
    else:
        stroke = "fixed stroke"
    return (
        f"{cfg.objective.kind} optimum: {_describe_robot(cfg, robot, sym)}{free}; {stroke}, "
        f"{sym['eps']} = {cfg.stroke.eps:.4g}; {cfg.model.hydro} hydrodynamics, "
        f"{cfg.model.samples} samples"
    )


def _print_run_summary(
    config_path: str,
    cfg: Config,
    problem: objectives.Problem,
    payload: Mapping[str, Any],
    out: Path,
) -> None:
    kind = problem.objective
    symbol, _, unit = _OBJECTIVE_SYMBOLS[kind]
    history = payload["history"]
    starts = history["starts"]
    n_conv = sum(s["converged"] for s in starts)
    n_fail = sum(s["failed"] for s in starts)
    robot = payload["robot"]
    lines = [
        f"vswim run {config_path}",
        f"  problem     {kind} over a {problem.stroke} stroke"
        + (
            f", {problem.budget} budget {payload['objective']['budget_value']:.6g}"
            if problem.budget
            else ""
        )
        + (f", geometry {', '.join(problem.geometry)} free" if problem.geometry else ""),
        f"  optimiser   {cfg.optimiser.name}, {len(starts)} start(s): {n_conv} converged, "
        f"{n_fail} failed, {history['steps_taken']} steps; best is start {history['best_start']}",
        f"  result      {symbol} = {payload['scaled_value']:.7g}  (unit {unit} = "
        f"{payload['objective']['scale']:.4g})",
    ]
    if robot["kind"] == "v":
        lines.append(f"  robot       Phi = {robot['Phi']:.7g}, rho = {robot['rho']:.7g}")
    stroke = payload["stroke"]
    if "theta" in stroke:
        lines.append(
            f"  stroke      theta = {stroke['theta']:.9g}, amplitudes "
            f"{stroke['amplitudes'][0]:.6g}, {stroke['amplitudes'][1]:.6g}"
        )
    lines += [
        f"  drift       V = {payload['drift']:.6e} L omega",
        f"  power       P = {payload['power']:.6e} (6 pi eta R_char L^2 omega^2)",
        f"  efficiency  E = 3 V^2 / P = {payload['efficiency']:.6e}",
    ]
    ref = payload["analytic"]
    if ref is not None:
        rel = ref["relative_difference"]
        rel_text = f"{rel:+.3e}" if rel is not None else "undefined"
        lines.append(
            f"  analytic    {ref['value'] / payload['objective']['scale']:.7g} ({ref['formula']}); "
            f"relative difference {rel_text}"
        )
        if "theta_shift" in ref:
            lines.append(
                f"              theta - theta_analytic = {ref['theta_shift']:+.3e} rad "
                f"(analytic theta = {ref['theta']:.9g})"
            )
        if "gain_over_equal_split" in ref:
            equal = ref["equal_split_value"] / payload["objective"]["scale"]
            lines.append(
                f"              free split gains {ref['gain_over_equal_split']:+.3%} over the "
                f"paper's equal amplitudes ({equal:.7g} at the same norm, small amplitude)"
            )
    for key, check in payload["expect"].items():
        got = check["got"]
        got_text = f"{got:.7g}" if got is not None else "unavailable"
        verdict = "ok" if check["ok"] else "FAILED"
        target = (
            f"<= {check['atol']:.3g}"
            if key == "analytic_relative"
            else f"{check['expected']:.7g} +- {check['atol']:.3g}"
        )
        lines.append(f"  expect      {key}: {got_text}, expected {target}: {verdict}")
    lines.append(f"  wrote       {out}/: {', '.join(payload['files'])}")
    print("\n".join(lines))
    for key, check in payload["expect"].items():
        if not check["ok"]:
            print(
                f"vswim: FAILED expectation [expect] {key}: got {check['got']}, expected "
                f"{check['expected']} within {check['atol']}",
                file=sys.stderr,
            )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
