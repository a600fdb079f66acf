"""``vswim evaluate``: simulate the configured robot and initial stroke, print a summary."""

from __future__ import annotations

import argparse

import vswim
from vswim.app.cli._common import EXIT_OK, add_output_options
from vswim.app.results import describe
from vswim.app.run import evaluate

__all__ = ["DESCRIPTION", "EPILOG", "FILES", "add_arguments", "command", "period_lines"]

FILES = """\
  result.npz       time series over one period: one array per field of vswim.SwimResult
                   (tau, shape, shape_rate, body_velocity, multipliers, forces,
                   instantaneous_power, positions, heading, clearance, ...) plus drag_radii,
                   physical_radii, reference_shape, stroke_cos, stroke_sin and eps
  stroke_loop.png  the stroke's loop in shape space        (when [output] figures = true)
  time_series.png  shape, U_x and power over one period
  snapshots.png    the robot in the lab frame over one period"""

#: One line for ``vswim --help``.
SUMMARY = "simulate the configured robot and initial stroke, without optimising"

DESCRIPTION = f"""\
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
{FILES}"""

EPILOG = """\
examples:
  vswim evaluate configs/default.toml                  # writes to [output] dir
  vswim evaluate configs/default.toml --out /tmp/run1  # writes to /tmp/run1

exit status: 0 success, 2 usage or configuration error (nothing is written), 1 other failure."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``vswim evaluate``."""
    add_output_options(parser)


def command(args: argparse.Namespace) -> int:
    """``vswim evaluate``: :func:`vswim.app.run.evaluate`, then the summary on stdout."""
    done = evaluate(args.config, args.out, no_figures=args.no_figures)
    reference = done.payload["analytic"]
    asymptotic, relative = reference["drift"], reference["relative_difference"]
    rel = f"{relative:+.3e}" if relative is not None else "undefined (asymptotic drift is 0)"
    print(
        "\n".join(
            [
                f"vswim evaluate {args.config}",
                f"  run         {describe(done.config)}",
                *period_lines(done.result),
                f"  asymptotic  V0 = {asymptotic:.6e} L omega, relative difference "
                f"(V - V0)/V0 = {rel}",
                f"              from {reference['formula']}",
                f"  wrote       {done.out}/: {', '.join(done.files)}",
            ]
        )
    )
    return EXIT_OK


def period_lines(result: vswim.SwimResult) -> list[str]:
    return [
        f"  drift       V = {float(result.drift):.6e} L omega",
        f"  power       P = {float(result.power):.6e} (6 pi eta R_char L^2 omega^2)",
        f"  efficiency  E = 3 V^2 / P = {float(result.efficiency):.6e}",
    ]
