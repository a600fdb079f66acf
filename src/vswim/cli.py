"""The ``vswim`` command line: evaluate a configured robot and stroke, write result files.

All file I/O and JAX's 64-bit switch live here; the physics modules stay pure. x64 is turned on
at import, before anything creates an array: the drift is a 1e-6 fraction of the velocity it
averages (DESIGN.md §1), so float32 would return noise.
"""

from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)

import argparse  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import zipfile  # noqa: E402
from collections.abc import Mapping, Sequence  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, NoReturn  # noqa: E402

import numpy as np  # noqa: E402

import vswim  # noqa: E402
from vswim import analytic  # noqa: E402
from vswim.config import Config, ConfigError, build_robot, build_stroke, load_config  # noqa: E402
from vswim.geometry import Robot, VRobot, physical_radii  # noqa: E402
from vswim.plots import FIGURES, write_atomic, write_figures  # noqa: E402

__all__ = ["build_parser", "main"]

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2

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
robot of the seed paper, and the linear three-sphere robot), in float64 JAX.

A run is described by a TOML config file with sections [robot], [stroke], [model] and [output];
configs/default.toml lists every key with its meaning, and `python -m pydoc vswim.config` gives
the full reference. Configs are checked strictly before any work starts: an unknown or
misspelt key, a wrong type, a value out of range or a stroke that makes spheres overlap is an
error naming the file, section and key.

Units throughout: lengths in L (mean arm length), time in 1/omega, velocities in L omega,
powers in 6 pi eta R_char L^2 omega^2."""

_MAIN_EPILOG = """\
example:
  vswim evaluate configs/default.toml --out results/default

Run `vswim COMMAND --help` for the options of a command.
exit status: 0 success, 2 usage or configuration error (nothing is written), 1 other failure."""

_EVALUATE_DESCRIPTION = """\
Simulate one period of the robot running the initial stroke of CONFIG ([stroke] initial:
harmonic, random or coefficients) with the hydrodynamic model of [model], print a summary and
write the results to DIR.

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
  result.npz       time series over one period: one array per field of vswim.SwimResult
                   (tau, shape, shape_rate, body_velocity, multipliers, forces,
                   instantaneous_power, positions, heading, clearance, ...) plus drag_radii,
                   physical_radii, reference_shape, stroke_cos, stroke_sin and eps
  stroke_loop.png  the stroke's loop in shape space        (when [output] figures = true)
  time_series.png  shape, U_x and power over one period
  snapshots.png    the robot in the lab frame over one period"""

_EVALUATE_EPILOG = """\
examples:
  vswim evaluate configs/default.toml                  # writes to [output] dir
  vswim evaluate configs/default.toml --out /tmp/run1  # writes to /tmp/run1

exit status: 0 success, 2 usage or configuration error (nothing is written), 1 other failure."""


class _UsageError(Exception):
    """A command-line usage error, reported as one line with exit status 2."""


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` that raises :class:`_UsageError` instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _version_text() -> str:
    return f"vswim {vswim.__version__} (jax {jax.__version__}, numpy {np.__version__})"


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
    evaluate = commands.add_parser(
        "evaluate",
        help="simulate the configured robot and stroke, write result.json, result.npz, figures",
        description=_EVALUATE_DESCRIPTION,
        epilog=_EVALUATE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    evaluate.add_argument(
        "config", metavar="CONFIG", help="TOML config file, e.g. configs/default.toml"
    )
    evaluate.add_argument(
        "--out",
        metavar="DIR",
        help="output directory (created if missing; overrides [output] dir of CONFIG)",
    )
    evaluate.add_argument(
        "--no-figures",
        action="store_true",
        help="do not draw the PNG figures (overrides [output] figures = true)",
    )
    evaluate.set_defaults(handler=_evaluate)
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


def _fail(message: str, status: int) -> int:
    print(f"vswim: error: {' '.join(message.split())}", file=sys.stderr)
    return status


# --------------------------------------------------------------------------------------------
# evaluate
# --------------------------------------------------------------------------------------------


def _evaluate(args: argparse.Namespace) -> int:
    """``vswim evaluate``: validate the config, simulate one period of its initial stroke, and
    write result.json, result.npz and the figures (drift in ``L omega``, power in
    ``6 pi eta R_char L^2 omega^2``). Config errors propagate as :class:`ConfigError`."""
    cfg = load_config(args.config)
    out = Path(args.out) if args.out is not None else Path(cfg.output.dir)
    if args.out is not None and not args.out:
        raise _UsageError("--out DIR must not be empty")
    if out.exists() and not out.is_dir():
        where = "--out" if args.out is not None else f"{cfg.source}: [output] dir"
        raise _UsageError(f"{where} {str(out)!r} exists and is not a directory")
    figures = cfg.output.figures and not args.no_figures

    robot, stroke = build_robot(cfg), build_stroke(cfg)
    result = vswim.simulate(
        robot, stroke, eps=cfg.stroke.eps, hydro=cfg.model.hydro, samples=cfg.model.samples
    )
    asymptotic, formula = _asymptotic_drift(cfg, robot, stroke)
    drift = float(result.drift)
    relative = (drift - asymptotic) / asymptotic if asymptotic != 0.0 else None
    names = ["result.json", "result.npz", *(FIGURES if figures else ())]
    payload = _result_json(cfg, args.config, robot, stroke, result, asymptotic, relative, formula)
    payload["files"] = names
    text = json.dumps(_finite_or_none(payload), indent=2, allow_nan=False) + "\n"
    arrays = _result_arrays(cfg, robot, stroke, result)

    try:
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "result.npz", _npz_bytes(arrays))
        if figures:
            write_figures(result, robot, out, subtitle=_describe(cfg, mathtext=True))
        write_atomic(out / "result.json", text.encode())  # last: marks a complete run
    except OSError as err:
        return _fail(f"cannot write results to {str(out)!r}: {err}", EXIT_FAILURE)

    _print_summary(cfg, args.config, result, asymptotic, relative, formula, out, names)
    return EXIT_OK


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


_ASCII = {"Phi": "Phi", "rho": "rho", "delta": "delta", "theta": "theta", "theta1": "theta1",
          "eps": "eps"}  # fmt: skip
_MATHTEXT = {"Phi": r"$\Phi$", "rho": r"$\rho$", "delta": r"$\delta$", "theta": r"$\theta$",
             "theta1": r"$\theta_1$", "eps": r"$\varepsilon$"}  # fmt: skip


def _describe(cfg: Config, *, mathtext: bool = False) -> str:
    """One line describing the configured run (symbols in mathtext for figure titles)."""
    sym = _MATHTEXT if mathtext else _ASCII
    r, s, m = cfg.robot, cfg.stroke, cfg.model
    if r.kind == "v":
        robot = f"V-robot {sym['Phi']} = {r.Phi:.6g}, {sym['rho']} = {r.rho:.6g}"
    else:
        robot = f"linear robot, radii {', '.join(f'{a:.4g}' for a in r.radii or ())}"
    robot += f", {sym['delta']} = {r.delta:.4g}"
    if s.initial == "harmonic":
        stroke = f"harmonic stroke {sym['theta']} = {s.theta:.6g}, {sym['theta1']} = {s.theta1:.4g}"
    elif s.initial == "random":
        stroke = f"random stroke (seed {s.seed})"
    else:
        stroke = "stroke from given coefficients"
    return (
        f"{robot}; {stroke}, K = {s.modes}, {sym['eps']} = {s.eps:.4g}; "
        f"{m.hydro} hydrodynamics, {m.samples} samples"
    )


def _result_json(
    cfg: Config,
    config_path: str,
    robot: Robot,
    stroke: vswim.FourierStroke,
    result: vswim.SwimResult,
    asymptotic: float,
    relative: float | None,
    formula: str,
) -> dict[str, Any]:
    robot_entry: dict[str, Any] = dict(cfg.robot.to_dict())
    robot_entry["drag_radii"] = np.asarray(robot.drag_radii()).tolist()
    robot_entry["physical_radii"] = np.asarray(physical_radii(robot)).tolist()
    return {
        "command": "evaluate",
        "config_file": str(config_path),
        "drift": float(result.drift),
        "power": float(result.power),
        "efficiency": float(result.efficiency),
        "eps": cfg.stroke.eps,
        "hydro": cfg.model.hydro,
        "samples": cfg.model.samples,
        "displacement_per_period": np.asarray(result.displacement).tolist(),
        "rotation_per_period": float(result.rotation),
        "min_clearance": float(np.min(np.asarray(result.clearance))),
        "robot": robot_entry,
        "stroke": {
            "initial": cfg.stroke.initial,
            "modes": stroke.modes,
            "shape_names": list(type(robot).shape_names),
            "cos": np.asarray(stroke.cos).tolist(),
            "sin": np.asarray(stroke.sin).tolist(),
        },
        "analytic": {"drift": asymptotic, "relative_difference": relative, "formula": formula},
        "units": dict(_UNITS),
        "versions": {"vswim": vswim.__version__, "jax": jax.__version__, "numpy": np.__version__},
        "config": cfg.to_dict(),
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


def _print_summary(
    cfg: Config,
    config_path: str,
    result: vswim.SwimResult,
    asymptotic: float,
    relative: float | None,
    formula: str,
    out: Path,
    names: Sequence[str],
) -> None:
    rel = f"{relative:+.3e}" if relative is not None else "undefined (asymptotic drift is 0)"
    lines = [
        f"vswim evaluate {config_path}",
        f"  run         {_describe(cfg)}",
        f"  drift       V = {float(result.drift):.6e} L omega",
        f"  asymptotic  V0 = {asymptotic:.6e} L omega, relative difference (V - V0)/V0 = {rel}",
        f"              from {formula}",
        f"  power       P = {float(result.power):.6e} (6 pi eta R_char L^2 omega^2)",
        f"  efficiency  E = 3 V^2 / P = {float(result.efficiency):.6e}",
        f"  wrote       {out}/: {', '.join(names)}",
    ]
    print("\n".join(lines))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
