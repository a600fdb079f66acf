"""``vswim run``: optimise the configured stroke (and geometry), print a summary."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from vswim import objectives, robots
from vswim.app import checkpoint
from vswim.app.cli._common import (
    EXIT_EXPECT,
    EXIT_OK,
    add_output_options,
    non_negative_float,
    positive_int,
)
from vswim.app.cli._progress import Bar
from vswim.app.cli.evaluate import FILES, pull_line, wall_lines
from vswim.app.config import Config
from vswim.app.figure_files import CONVERGENCE
from vswim.app.results import efficiency_formula
from vswim.app.run import CHECKPOINT_SECONDS, run

__all__ = ["DESCRIPTION", "EPILOG", "add_arguments", "command"]

#: One line for ``vswim --help``.
SUMMARY = "optimise the configured stroke (and geometry); write result.json, result.npz, figures"

DESCRIPTION = f"""\
Optimise the stroke (and optionally the geometry Phi, rho) of CONFIG, print a summary and
write the results to DIR.

[objective] says what is optimised (docs/model.md section 4: why each needs its budget):
  kind      "drift" (maximise V), "reverse" (minimise V), "efficiency" (maximise
            Lighthill's E = 3 V^2 / P) or "efficiency_pull" (maximise E_pull = D V^2 / P,
            D the drag of the rigid robot pulled in its mean shape, section 1); for a robot
            that turns, on its lab-frame motion per period (section 8): "rotation"
            (largest rotation, direction `sign` = 1 or -1), "pose" (closest to `target` =
            [x, y, alpha] after `periods` periods) or "circle" (fastest along a circle of
            `radius`)
  stroke    "phase"     the paper's l~ = cos(tau), phi~ = cos(tau - theta), theta free
            "harmonic"  also the amplitude split free, at coefficient norm `amplitude`
            "fourier"   all 4 K coefficients free ([stroke] modes = K), under budget =
                        "power" (mean power P0 = `power`) or "amplitude" (efficiencies
                        only)
            "fixed"     the [stroke] initial stroke; only the geometry is free
  geometry  e.g. ["Phi", "rho"], within Phi_bounds and rho_bounds
[optimiser] says how: name ("lbfgs", "adam", or "lbfgsb": SciPy's L-BFGS-B around one
compiled gradient, quickest from cold, no --resume), steps, tolerance (on the gradient norm
of the scaled objective), rtol and patience (relative change), starts. Start 0 is the [stroke]
initial stroke; starts 1.. are random (seed [stroke] seed), all optimised at once. The best
start is reported, and simulated again with vswim.simulate: the drift, power and efficiency
written are exactly what simulate gives for the written robot and stroke.

The objective is scaled to natural units: V / (eps^2 delta) for drift and reverse,
E / (eps^2 delta^2) for efficiency and efficiency_pull, dalpha / eps^2 for rotation, the
pose error over M eps^2 delta, the arc length per period over eps^2 delta for circle.
Progress is shown on stderr when it is a terminal: "compiling" until the first step is
done, then the best scaled objective and the starts still running, then the final
simulation and the figures.
[expect] lists reference values [value, atol] (Phi, rho, theta, scaled_value,
analytic_relative) that the run checks: a failed check prints a FAILED line, is recorded in
result.json (ok: false) with every file still written, and makes the exit status 3.

Files written to DIR (each atomically: a partial file is never left behind):
  result.json      the objective and its budget (and its options and what it reached), value
                   (unscaled) and scaled_value, drift, power, efficiency, efficiency_pull
                   and pull_drag (D), the lab-frame rotation, displacement,
                   angular_velocity and circle_radius (null when straight) per period,
                   eps, hydro, samples, the optimised robot (with drag and physical
                   sphere radii) and stroke (cos and sin, 2 x K; for phase and harmonic
                   strokes also theta and the amplitudes), the history (per
                   step: best scaled objective and gradient norm; per start: final value,
                   converged and failed flags), the small-amplitude analytic optimum and the
                   relative difference where one is known, the [expect] checks,
                   resolution_error (the optimum simulated again at 4 x [model] samples:
                   the relative change of each period mean and their max; a warning on
                   stderr names the quantity when it exceeds 1e-6: raise [model] samples),
                   versions, and the config echoed back with its defaults and overrides
{FILES}
                   (result.npz also: loss_history, grad_norm_history, per step and start)
  {CONVERGENCE}  objective, distance to the best value and gradient norm per step, for
                   every start
  {checkpoint.NAME}   the optimiser's whole state (see vswim.app.checkpoint), written durably
                   after the start, every --checkpoint-every seconds, on SIGINT or SIGTERM and
                   at the end; `vswim run CONFIG --resume DIR` continues from it and writes
                   the same result.json as an uninterrupted run

A start whose update lands on a non-finite objective or gradient, or on an infeasible stroke
(spheres overlapping, an arm not positive, the angle leaving (0, pi)), is frozen at its last
good iterate, left out of the result and named in a warning; if every start fails, nothing
is written but the checkpoint (exit status 1)."""

EPILOG = """\
examples:
  vswim run configs/default.toml                          # writes to [output] dir
  vswim run configs/paper_codesign.toml --out /tmp/cd     # writes to /tmp/cd
  vswim run configs/finite_amplitude.toml --steps 30 --starts 2 --no-figures

  vswim run configs/default.toml --out r   # interrupted with Ctrl-C (progress is saved) ...
  vswim run configs/default.toml --resume r   # ... continues, and gives the same files

The same config and seed give a byte-identical result.json (it holds no timestamps), also
when the run was interrupted (Ctrl-C, SIGTERM or even SIGKILL) and resumed.
exit status: 0 success, 3 an [expect] check failed (the results are written; look for
FAILED), 2 usage or configuration error (nothing is written; also an --out under a file, or a
--resume whose checkpoint is missing or was written for another config), 1 other failure
(e.g. no feasible starting point, or every start failed), 130 interrupted by SIGINT (143:
SIGTERM) after saving a checkpoint."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``vswim run``."""
    add_output_options(parser)
    parser.add_argument(
        "--steps",
        metavar="N",
        type=positive_int,
        help="the most optimiser steps per start (overrides [optimiser] steps)",
    )
    parser.add_argument(
        "--starts",
        metavar="N",
        type=positive_int,
        help="number of starting points (overrides [optimiser] starts)",
    )
    parser.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the interrupted run whose output folder is DIR from DIR/"
        f"{checkpoint.NAME} (CONFIG must be the same; the run's --steps, --starts and "
        "--no-figures are taken from the checkpoint) and write the results to DIR",
    )
    parser.add_argument(
        "--checkpoint-every",
        metavar="SECONDS",
        type=non_negative_float,
        default=CHECKPOINT_SECONDS,
        help=f"seconds between checkpoints (default {CHECKPOINT_SECONDS:g}; 0: after every "
        "step); one is also written after the start, on SIGINT or SIGTERM, and at the end",
    )


class _Progress:
    """The progress bar on stderr (:class:`~vswim.app.cli._progress.Bar`: shown only when
    stderr is a terminal), advanced once per step; "compiling" until the first step is done,
    then a line for the final simulation and the figures."""

    bar: Bar | None = None

    def start(self, *, done: int, total: int, starts: int, symbol: str) -> None:
        self.starts, self.symbol = starts, symbol
        self.bar = Bar(desc="optimising", waiting="compiling", unit="step", total=total,
                       done=done)  # fmt: skip

    def update(self, best: float, active: int) -> None:
        assert self.bar is not None
        self.bar.update(
            postfix=f"best {self.symbol} = {best:.8g}, {active}/{self.starts} starts running"
        )

    def close(self) -> None:
        """End the bar; when every start stopped early, at 100% of the steps taken."""
        if self.bar is not None:
            self.bar.finish_bar()

    def stage(self, text: str) -> None:
        """What the run does after the optimisation (simulating, drawing, writing)."""
        if self.bar is not None:
            self.bar.stage(text)

    def end(self) -> None:
        """The run is over (written, failed or interrupted)."""
        if self.bar is not None:
            self.bar.close()


def _warn(text: str) -> None:
    print(f"vswim: warning: {text}", file=sys.stderr)


def command(args: argparse.Namespace) -> int:
    """``vswim run``: :func:`vswim.app.run.run` with a progress bar, checkpoints and signal
    handling, then the summary on stdout and a ``FAILED`` line on stderr for each failed
    ``[expect]`` check; the exit status is :data:`EXIT_EXPECT` (3) when one failed."""
    progress = _Progress()
    try:
        done = run(
            args.config,
            args.out,
            steps=args.steps,
            starts=args.starts,
            no_figures=args.no_figures,
            resume=args.resume,
            checkpoint_every=args.checkpoint_every,
            progress=progress,
            warn=_warn,
            handle_signals=True,
        )
    finally:
        progress.end()
    _print_summary(args.config, done.config, done.problem, done.payload, done.out)
    failed = any(not check["ok"] for check in done.payload["expect"].values())
    return EXIT_EXPECT if failed else EXIT_OK


def _shown(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.7g}"
    if isinstance(value, list):
        return "[" + ", ".join(_shown(v) for v in value) + "]"
    return "null" if value is None else str(value)


def _objective_lines(entry: Mapping[str, Any]) -> list[str]:
    """What an objective with settings asked for and what the optimum reaches (result.json's
    ``objective.options`` and ``objective.reached``), one line each."""
    lines = []
    for label, key in (("options", "options"), ("reached", "reached")):
        if key in entry:
            text = ", ".join(f"{k} = {_shown(v)}" for k, v in entry[key].items())
            lines.append(f"  {label:<11} {text}")
    return lines


def _gain_lines(problem: objectives.Problem, payload: Mapping[str, Any]) -> list[str]:
    """What the optimum gains over the paper's equal amplitudes, saying what is compared: the
    simulated optimum (its modes, at its eps) and, apart, the free split alone at small
    amplitude (the analytic optimum), each against one mode with equal amplitudes, the best
    phase, the same coefficient norm, at small amplitude."""
    ref = payload["analytic"]
    equal = ref["equal_split_value"] / payload["objective"]["scale"]
    split = ref["value"] / ref["equal_split_value"] - 1.0
    modes = len(payload["stroke"]["cos"][0])
    if problem.stroke == "harmonic":
        what = "one mode, split free"
    else:
        what = f"{modes} free mode{'s' if modes > 1 else ''}"
    return [
        f"  vs equal    the paper's equal amplitudes (one mode, best theta, same norm, small "
        f"amplitude): {equal:.7g};",
        f"              this optimum ({what}, eps = {payload['eps']:.4g}, simulated) is "
        f"{ref['gain_over_equal_split']:+.3%} above it;",
        f"              the free split alone (one mode, small amplitude) is {split:+.3%} above it",
    ]


def _print_summary(
    config_path: str,
    cfg: Config,
    problem: objectives.Problem,
    payload: Mapping[str, Any],
    out: Path,
) -> None:
    kind = problem.objective
    objective = objectives.kinds.get(kind)
    symbol, unit = objective.label, objective.unit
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
    geometry = robots.get(robot["kind"]).geometry
    if geometry:
        lines.append("  robot       " + ", ".join(f"{k} = {robot[k]:.7g}" for k in geometry))
    stroke = payload["stroke"]
    if "theta" in stroke:
        lines.append(
            f"  stroke      theta = {stroke['theta']:.9g}, amplitudes "
            f"{stroke['amplitudes'][0]:.6g}, {stroke['amplitudes'][1]:.6g}"
        )
    lines += _objective_lines(payload["objective"])
    lines += [
        f"  drift       V = {payload['drift']:.6e} L omega",
        f"  power       P = {payload['power']:.6e} (6 pi eta R_char L^2 omega^2)",
        f"  efficiency  {efficiency_formula(payload['robot']['drag_radii'])} = "
        f"{payload['efficiency']:.6e}",
        pull_line(payload["efficiency_pull"], payload["pull_drag"]),
    ]
    if payload.get("circle_radius") is not None:
        dx, dy = payload["displacement"]
        lines += [
            f"  rotation    dalpha = {payload['rotation']:.6e} rad per period, displacement "
            f"d = ({dx:.6e}, {dy:.6e}) L",
            f"  circle      radius |d| / (2 |sin(dalpha / 2)|) = {payload['circle_radius']:.6e} L",
        ]
    lines += wall_lines(payload)
    error, checked = payload.get("resolution_error") or {}, payload.get("resolution") or {}
    if error.get("max") is not None:
        lines.append(
            f"  resolution  largest relative change {error['max']:.2g} ({checked['worst']}) at "
            f"{checked['check_samples']} samples against {checked['samples']}"
        )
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
            lines += _gain_lines(problem, payload)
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
