"""The reproduction report written by ``vswim reproduce``: Markdown and its figures.

:func:`write_report` turns :func:`vswim.paper.claims.claims` and
:func:`vswim.paper.comparison.robot_comparison` into tables, adds a few computations that go
beyond the paper (each with a figure), and writes ``reproduction.md`` and ``figures/*.png`` into a
directory, every file atomically. The claims table and the comparison section do not depend on
``quick``; only the "Beyond the paper" computations use coarser grids and fewer optimiser steps
under it, so that a test can regenerate the report and compare the tables with the committed ones.
"""

from __future__ import annotations

import functools
import io
import os
from pathlib import Path
from typing import Any, cast

import jax
import jax.numpy as jnp
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vswim import analytic
from vswim._compile import jit
from vswim._search import golden_max
from vswim.app.io import write_atomic
from vswim.app.plots import label_contours
from vswim.dynamics import simulate
from vswim.objectives import Problem, decode, initial_parameters, random_parameters
from vswim.optimise import Optimiser, optimise
from vswim.paper.claims import PAPER_LINEAR, SMALL, Claim, claims
from vswim.paper.comparison import (
    DELTA,
    PROBLEMS,
    RHO_BOX,
    ModelComparison,
    Optimum,
    robot_comparison,
)
from vswim.robots import VRobot
from vswim.stroke import harmonic_stroke

__all__ = [
    "CLAIMS_HEADING",
    "COMPARISON_HEADING",
    "REPORT",
    "claims_section",
    "comparison_section",
    "sections",
    "write_report",
]

#: File name of the report inside the output directory.
REPORT = "reproduction.md"
CLAIMS_HEADING = "## The paper's claims"
COMPARISON_HEADING = "## V-robot against the linear three-sphere robot"
BEYOND_HEADING = "## Beyond the paper"

_DPI = 120
FOURIER = "fourier_stroke.png"
_FASTEST = (np.pi / 2, analytic.RHO_MAX_DRIFT)  # the paper's fastest robot
_REVERSE = (0.6917, 1.654)  # the paper's fastest reverse swimmer
_RHO = RHO_BOX[0]


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=_DPI)
    return write_atomic(path, buffer.getvalue())


def _num(x: float) -> str:
    """Four decimals, or two significant digits for tiny numbers."""
    if x != 0.0 and abs(x) < 1e-3:
        return f"{x:.1e}"
    return f"{x:.4f}"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


# --------------------------------------------------------------------------------------------
# The tables
# --------------------------------------------------------------------------------------------


def claims_section(rows: list[Claim]) -> str:
    """The claims table (the section headed :data:`CLAIMS_HEADING`)."""
    n_bad = sum(not r.agrees for r in rows)
    lines = [
        CLAIMS_HEADING,
        "",
        f"{len(rows)} claims; {len(rows) - n_bad} agree, {n_bad} do not. Drifts are "
        "`V / (eps^2 delta)`, efficiencies `E / (eps^2 delta^2)`, harmonic stroke at "
        "`theta = pi/2` unless stated. *Closed form*: the paper's own formulas (eq. V and "
        "`E = 3 V^2 / P`), extrema located by a grid search refined by Newton's method. "
        f"*Simulated*: `vswim.simulate` under the `paper` model at `eps = delta = {SMALL:g}` "
        "(shown where a simulation adds something).",
        "",
        "| claim | where in the paper | paper | vswim (closed form) "
        "| vswim (simulated, `paper` model) | agrees | note |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        sim = "" if r.simulated is None else _num(r.simulated)
        cells = (r.claim, r.where, r.paper, _num(r.ours), sim, "yes" if r.agrees else "**no**",
                 r.note)  # fmt: skip
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


_PROBLEM_WORDS = {
    "speed": "speed, harmonic stroke of norm sqrt(2)",
    "efficiency": "efficiency, harmonic stroke of norm sqrt(2)",
    "efficiency_paper_stroke": "efficiency, the paper's stroke",
    "speed_at_power": "speed at fixed power, any stroke",
    "efficiency_at_power": "efficiency at fixed power, any stroke",
}


def _parameters(best: Optimum) -> str:
    """An optimum's geometry and stroke, in words for a table cell."""
    geometry = best.geometry
    if "radii" in geometry:
        radii = cast(tuple[float, ...], geometry["radii"])
        shape = "radii (" + ", ".join(f"{r:.3f}" for r in radii) + ")"
    else:
        shape = f"Phi = {geometry['Phi']:.4f}, rho = {geometry['rho']:.4f}"
    stroke = f"theta = {best.theta:.4f}, beta = {best.split:.4f}"
    edge = f" (box edge {best.bound})" if best.bound else ""
    return f"{shape}{edge}; {stroke}"


def _value(best: Optimum) -> str:
    if best.limit is None:
        return f"{best.value:.4f}"
    return f"{best.value:.4f} (sup {best.limit:.4f})"


def comparison_section(models: tuple[ModelComparison, ...]) -> str:
    """The V-robot against the linear robot (the section headed :data:`COMPARISON_HEADING`)."""
    by = {m.hydro: m for m in models}
    paper, oseen = by["paper"], by["oseen"]
    ranges = {
        problem: (min(m.ratio(problem) for m in models), max(m.ratio(problem) for m in models))
        for problem in PROBLEMS
    }

    def span(problem: str) -> str:
        lo, hi = ranges[problem]
        return f"{lo:.3f}" if f"{lo:.3f}" == f"{hi:.3f}" else f"{lo:.3f} to {hi:.3f}"

    def supremum_ratio(problem: str) -> str:
        ratios = sorted(
            cast(float, m.v_robot[problem].limit) / m.linear[problem].value for m in models
        )
        lo, hi = f"{ratios[0]:.3f}", f"{ratios[-1]:.3f}"
        return lo if lo == hi else f"{lo} to {hi}"

    v_paper_eff = paper.v_robot["efficiency_paper_stroke"].value
    v_paper_speed = paper.v_robot["speed"].value
    lin_theta, lin_best = oseen.linear_best_phase
    mixed_speed = v_paper_speed / oseen.linear["speed"].value
    mixed_eff = v_paper_eff / lin_best
    free, held = (oseen.v_robot[p].value for p in ("efficiency", "efficiency_paper_stroke"))
    split_gain = 100 * (free / held - 1)
    lines = [
        COMPARISON_HEADING,
        "",
        "Both robots under the same hydrodynamic model, each at its own small-amplitude optimum "
        "over everything a user chooses: the phase lag `theta` and the amplitude split `beta` of "
        "a harmonic stroke `q~_1 = A cos(beta) cos(tau)`, `q~_2 = A sin(beta) cos(tau - theta)` "
        "(the paper's stroke is `A = sqrt(2)`, `beta = pi/4`, `theta = pi/2`), and the geometry: "
        f"`Phi` in the paper's domain `[pi/6, 5 pi/6]` and `rho` in `[{_RHO:g}, {1 / _RHO:g}]` "
        "for the V-robot, the radii (summing to 3, each ratio within `[0.1, 10]`) for the "
        "linear robot, both with two equal arms (`vswim.paper.comparison`). At a fixed power "
        "the stroke is any Fourier stroke (one harmonic is best, the small-amplitude "
        "certificate `vswim.small_amplitude.best_at_power`). All values from the curvature and "
        f"power metric of the exact solve at `delta = {DELTA:g}`, the geometry by a grid search "
        "refined by Nelder-Mead. Units: speed `V / (eps^2 delta)`, efficiency "
        "`E / (eps^2 delta^2)`; at fixed power `P0` (units `6 pi eta R_char L^2 omega^2`), "
        "`V / (delta P0)` and `E / (delta^2 P0)`.",
        "",
        "| model | problem | V-robot | its optimum | linear robot | its optimum | ratio |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in models:
        for problem in PROBLEMS:
            v, lin = m.v_robot[problem], m.linear[problem]
            lines.append(
                f"| `{m.hydro}` | {_PROBLEM_WORDS[problem]} | {_value(v)} | {_parameters(v)} | "
                f"{_value(lin)} | {_parameters(lin)} | **{m.ratio(problem):.3f}** |"
            )
    lines += [
        "",
        f"Each at its own optimum the V-robot swims {span('speed')} times faster and is "
        f"{span('efficiency')} times more efficient than the linear robot with harmonic strokes "
        "of the same amplitude norm, under every model: the ratios hardly depend on the model, "
        "because at leading order every drift scales with the coupling's strength and every "
        "power is independent of it. Holding both robots to the paper's stroke "
        f"(`theta = pi/2`) gives {span('efficiency_paper_stroke')} in efficiency instead: the "
        "linear robot is then away from its optimum (its best phase lag is "
        f"`theta = {oseen.linear['efficiency'].theta:.3f}`), the V-robot is not (`theta = pi/2` "
        f"is its best phase at `Phi = pi/2`; its best split gains {split_gain:.2f}%).",
        "",
        f"At a fixed power the V-robot is {span('speed_at_power')} times faster and "
        f"{span('efficiency_at_power')} times more efficient (the square of the speed ratio), "
        f"at the edge `rho = {_RHO:g}` of its box: its arms cost less power the smaller their "
        "spheres, and its speed at fixed power grows as `rho -> 0` to the supremum "
        "`V = coupling delta P0` (`1` in these units under `paper`, `0.5` under `oseen` and "
        f"`rpy`), {supremum_ratio('speed_at_power')} times the linear robot's "
        f"({supremum_ratio('efficiency_at_power')} in efficiency). The linear robot's best at "
        f"fixed power has equal spheres and `theta = {oseen.linear['speed_at_power'].theta:.4f}` "
        "(`2 pi / 3`): its speed `(7/36) sqrt(3) = 0.3368` under `oseen`.",
        "",
        '### Where the paper\'s "2.5 times faster" and "5 times more efficient" come from',
        "",
        "The paper divides its V-robot numbers, computed in its own `paper` convention "
        "(coupling `delta`, twice the physical Oseen value: 0.47 and 0.89, the paper's stroke) "
        "by linear-robot numbers quoted from Vladimirov (2012b) "
        f"({PAPER_LINEAR['drift']:.2f} and {PAPER_LINEAR['efficiency']:.2f}), which are in the "
        "Oseen convention: 0.19 is the linear robot's drift with equal spheres at "
        f"`theta = pi/2`, `7/36 = {7 / 36:.4f}` (vswim under `oseen`: "
        f"{oseen.linear['speed'].value:.4f}), and 0.18 is its efficiency with equal spheres and "
        f"equal amplitudes at its own best phase `theta = {lin_theta:.3f}` "
        f"({np.degrees(lin_theta):.1f} degrees; vswim: {lin_best:.4f}; at `theta = pi/2` it "
        f"would be {oseen.linear_paper_stroke:.4f}). Mixing the conventions reproduces the "
        "paper's ratios:",
        "",
        "| ratio | paper | paper's own numbers | vswim, mixed (`paper` V-robot / `oseen` linear) "
        "| vswim, consistent, each at its optimum (range over the models) |",
        "|---|---|---|---|---|",
        f"| speed | {PAPER_LINEAR['speed_ratio']:g} | 0.47 / {PAPER_LINEAR['drift']:.2f} = "
        f"{0.47 / PAPER_LINEAR['drift']:.2f} | {v_paper_speed:.4f} / "
        f"{oseen.linear['speed'].value:.4f} = **{mixed_speed:.2f}** | {span('speed')} |",
        f"| efficiency | {PAPER_LINEAR['efficiency_ratio']:g} | 0.89 / "
        f"{PAPER_LINEAR['efficiency']:.2f} = {0.89 / PAPER_LINEAR['efficiency']:.2f} | "
        f"{v_paper_eff:.4f} / {lin_best:.4f} = **{mixed_eff:.2f}** | {span('efficiency')} |",
        "",
        "The speed ratio of the mixed comparison is off by the factor 2 of the coupling; the "
        "efficiency ratio (`E ~ V^2`) by the factor 4. The true advantage of the V-robot at a "
        f"fixed amplitude is about {np.mean([m.speed_ratio for m in models]):.2f} in speed and "
        f"{np.mean([m.efficiency_ratio for m in models]):.2f} in efficiency.",
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# Beyond the paper
# --------------------------------------------------------------------------------------------


def _u_map(path: Path, quick: bool) -> str:
    """(a) the map of U(Phi, rho) with its zero curve and the paper's extrema."""
    n = 200 if quick else 500
    phi = np.linspace(0.2, np.pi - 0.2, n)
    rho = np.logspace(-2, 1, n)
    P, R = np.meshgrid(phi, rho)
    u = np.asarray(analytic.U(P, R))
    rho_neg = float(np.min(R[u < 0]))
    fig = _figure(8.0, 5.6)
    ax = fig.subplots()
    lim = 0.5
    filled = ax.contourf(P, R, u, levels=np.linspace(-lim, lim, 21), cmap="RdBu_r", extend="both")
    # thin labelled lines every 0.1 but at 0, where the thick zero curve is drawn
    levels = [k / 10 for k in range(-4, 5) if k != 0]
    lines = ax.contour(P, R, u, levels=levels, colors="k", linewidths=0.5)
    ax.contour(P, R, u, levels=[0.0], colors="k", linewidths=2.2)
    ax.plot([], [], "k", lw=2.2, label=r"$U = 0$: the direction of swimming reverses")
    fastest = rf"max $U = 0.474$ at $\Phi = \pi/2$, $\rho = {analytic.RHO_MAX_DRIFT:.4f}$"
    ax.plot(*_FASTEST, "*", color="gold", mec="k", ms=16, label=fastest)
    reverse = r"min $U = -0.261$ at $\Phi = 0.6917$, $\rho = 1.654$, and its mirror"
    ax.plot([_REVERSE[0], np.pi - _REVERSE[0]], [_REVERSE[1]] * 2, "v", color="cyan", mec="k",
            ms=11, label=reverse)  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlim(phi[0], phi[-1])
    ax.set_ylim(rho[0], rho[-1])
    label_contours(ax, lines, "%.1f")
    ax.set_xlabel(r"mean half-angle between the arms $\Phi$ [rad] (from 0.2 to $\pi - 0.2$)")
    ax.set_ylabel(r"radius ratio $\rho = R_1 / R_0$")
    ticks = (1, 6 / 4, 2, 3, 4, 4.5, 5)  # multiples of pi/6, none crowding another
    ax.set_xticks([k * np.pi / 6 for k in ticks])
    ax.set_xticklabels([r"$\pi/6$", r"$\pi/4$", r"$\pi/3$", r"$\pi/2$", r"$2\pi/3$", r"$3\pi/4$",
                        r"$5\pi/6$"])  # fmt: skip
    ax.legend(loc="lower center", fontsize=9, framealpha=0.9)
    fig.colorbar(filled, ax=ax, label=r"$U(\Phi, \rho) = V / (\varepsilon^2 \delta)$ (paper model)")
    fig.suptitle(r"The paper's drift function $U$ (eq. V): red swims forwards ($+x$), blue "
                 "backwards", fontsize=11)  # fmt: skip
    _save(fig, path)
    return (
        f"![U map](figures/{path.name})\n\n"
        "The paper's drift function over the whole domain, symmetric about `Phi = pi/2`. "
        "Forward swimming (`U > 0`: along `+x`, from the apex towards the arms' ends for "
        f"`Phi < pi/2`) is all there is for `rho < {rho_neg:.2f}`; above, the thick curve "
        "`U = 0` encloses two islands of reverse swimming at intermediate angles on either side "
        "of `Phi = pi/2`. As `Phi -> 0` with `rho` fixed, `U` "
        "grows without bound (`rho / sin^2 Phi`): the arm-end spheres then collide, so the "
        "maximum worth quoting is the one at `Phi = pi/2`.\n"
    )


_B_PHI, _B_RHO = _FASTEST


@functools.partial(jit, static_argnames=("hydro", "samples"))
def _drift_ratio(eps, delta, hydro: str, samples: int):
    """``V_sim / (eps^2 delta U coupling)`` at the fastest geometry, vmapped over eps, delta."""
    stroke = harmonic_stroke(np.pi / 2)

    def one(e, d):
        res = simulate(VRobot(_B_PHI, _B_RHO, d), stroke, eps=e, hydro=hydro, samples=samples)
        return res.drift / analytic.harmonic_drift(_B_PHI, _B_RHO, d, e, np.pi / 2, hydro)

    return jax.vmap(one)(eps, delta)


def _asymptotics(path: Path, quick: bool) -> str:
    """(b) exact simulation against V = eps^2 delta U, per model."""
    n = 8 if quick else 30
    eps = np.logspace(-2, np.log10(0.4), n)
    deltas = np.logspace(-3, np.log10(0.3), n)
    models = ("paper", "oseen", "rpy")
    ratio = {}
    for hydro in models:
        e = np.concatenate([eps, np.full(n, 0.01)])
        d = np.concatenate([np.full(n, 0.01), deltas])
        r = np.asarray(_drift_ratio(jnp.asarray(e), jnp.asarray(d), hydro, 64))
        ratio[hydro] = (r[:n], r[n:])
    fig = _figure(11.0, 4.6)
    axes = fig.subplots(1, 2)
    styles = {"paper": ("C3", "-", "o"), "oseen": ("C0", "--", "s"), "rpy": ("C2", ":", "^")}
    label = {"paper": r"paper (against $\varepsilon^2 \delta U$)",
             "oseen": r"oseen (against $\varepsilon^2 \delta U / 2$)",
             "rpy": r"rpy (against $\varepsilon^2 \delta U / 2$)"}  # fmt: skip
    for hydro in models:
        c, ls, mk = styles[hydro]
        for ax, x, y in zip(axes, (eps, deltas), ratio[hydro], strict=True):
            ax.plot(x, y, color=c, ls=ls, marker=mk, ms=4, lw=1.6, label=label[hydro])
    sweeps = ((r"$\varepsilon$", r"$\delta = 0.01$"), (r"$\delta$", r"$\varepsilon = 0.01$"))
    for ax, (name, fixed) in zip(axes, sweeps, strict=True):
        ax.set_xscale("log")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xlabel(f"{name} (at {fixed})")
        ax.grid(alpha=0.3, which="both")
    for ax in axes:
        ax.set_ylabel(r"$V_\mathrm{sim} / V_\mathrm{asym}$")
    axes[0].set_title("growing stroke amplitude", fontsize=10)
    axes[1].set_title("growing spheres", fontsize=10)
    axes[0].legend(fontsize=9)
    fig.suptitle(
        r"Exact simulation against the asymptotic drift at $\Phi = \pi/2$, "
        rf"$\rho = {_B_RHO:.4f}$, $\theta = \pi/2$",
        fontsize=11,
    )
    _save(fig, path)
    rp_e, rp_d = ratio["paper"]
    rr_e, rr_d = ratio["rpy"]
    ro_d = ratio["oseen"][1]
    return (
        f"![asymptotics](figures/{path.name})\n\n"
        "How far `V = eps^2 delta U` (halved for the physical couplings) holds, at the paper's "
        "fastest geometry, from `jax.vmap(vswim.simulate)` under `jax.jit` (64 samples per "
        f"period). At `eps = {eps[-1]:.2f}`, `delta = 0.01` the simulated drift is "
        f"{rp_e[-1]:.3f} (`paper`) and {rr_e[-1]:.3f} (`rpy`) times the formula: the amplitude "
        "corrections are `O(eps^2)` with a small coefficient, and the remaining offset at small "
        f"`eps` ({rp_e[0]:.4f}, {rr_e[0]:.4f}) is the `O(delta)` correction. The sphere size "
        f"matters more: at `delta = {deltas[-1]:.2f}`, `eps = 0.01` the ratio is "
        f"{rp_d[-1]:.3f} (`paper`), {ro_d[-1]:.3f} (`oseen`) and {rr_d[-1]:.3f} (`rpy`). The "
        "`paper` model, a first-order resistance used as if exact, drifts furthest from its "
        "own asymptote; `oseen` and `rpy` (mobilities inverted exactly) differ only once the "
        "spheres' finite size matters.\n"
    )


def _phase_problem(eps: float, hydro: str) -> Problem:
    return Problem(
        robot=VRobot(1.2, 0.3, 0.01), eps=eps, fixed_stroke=harmonic_stroke(np.pi / 2),
        budget_value=analytic.PAPER_AMPLITUDE, Phi_bounds=(np.pi / 6, 5 * np.pi / 6),
        rho_bounds=(0.01, 100.0), objective="drift", stroke="phase", hydro=hydro, samples=64,
    )  # fmt: skip


def _starts(problem: Problem, stroke, random: int, seed: int = 0):
    """Start 0 from ``stroke``, then ``random`` random starts."""
    first = initial_parameters(problem, stroke)
    if random == 0:
        return jax.tree_util.tree_map(lambda a: a[None], first)
    rest = random_parameters(problem, jax.random.key(seed), random)
    return jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), first, rest)


def _phase_shift(path: Path, quick: bool) -> str:
    """(c) the optimal phase shift theta* - pi/2 against eps."""
    eps = np.array([0.3] if quick else [0.03, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4])
    models = ("rpy",) if quick else ("paper", "rpy")
    shift = {}
    for hydro in models:
        out = []
        for e in eps:
            problem = _phase_problem(float(e), hydro)
            res = optimise(problem, _starts(problem, harmonic_stroke(np.pi / 2), 1),
                           Optimiser("lbfgs", steps=20 if quick else 60))  # fmt: skip
            theta = float(np.pi * jax.nn.sigmoid(res.best_params["theta"]))
            out.append(theta - np.pi / 2)
        shift[hydro] = np.array(out)
    coef = {h: float(np.median(shift[h] / eps**2)) for h in models}
    fig = _figure(7.0, 4.8)
    ax = fig.subplots()
    fine = np.linspace(0.0, eps[-1], 100)
    for hydro, c, mk in (("paper", "C3", "o"), ("rpy", "C2", "^")):
        if hydro not in shift:
            continue
        ax.plot(eps, shift[hydro], mk, color=c, ms=7, label=f"{hydro}: optimiser")
        if len(eps) > 1:  # a law through one point would show nothing
            ax.plot(fine, coef[hydro] * fine**2, color=c, lw=1,
                    label=rf"{hydro}: ${coef[hydro]:.3f}\,\varepsilon^2$")  # fmt: skip
    if len(eps) == 1:  # one point: show it against zero, the paper's answer
        ax.set_xlim(0.0, 1.1 * eps[-1])
        ax.set_ylim(0.0, 1.3 * max(float(np.max(shift[h])) for h in models))
    ax.set_xlabel(r"stroke amplitude $\varepsilon$")
    ax.set_ylabel(r"optimal phase $\theta^* - \pi/2$ [rad]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    fig.suptitle(
        "Optimal phase of the harmonic stroke at finite amplitude\n"
        r"$\Phi = 1.2$, $\rho = 0.3$, $\delta = 0.01$ (the paper: $\theta^* = \pi/2$)",
        fontsize=11,
    )
    _save(fig, path)
    rows = "; ".join(
        f"`eps = {e:g}`: " + " / ".join(f"`{shift[h][i]:+.2e}`" for h in models)
        for i, e in enumerate(eps)
    )
    fits = " and ".join(f"`{coef[h]:.2f} eps^2` (`{h}`)" for h in models)
    values = [coef[h] for h in models]
    if len(eps) > 1:
        found = f"finds a shift growing like `eps^2`: about {fits}"
    else:  # one amplitude: a ratio, not a law
        found = f"finds at `eps = {eps[0]:g}` a shift of {fits}"
    if len(models) > 1 and max(values) - min(values) <= 0.05 * max(abs(v) for v in values):
        found += ", nearly independent of the model"
    elif len(models) == 1:
        found += f", under the `{models[0]}` model only"
    if quick:
        found += (" (`--quick`: the full report fits the `eps^2` law over seven amplitudes and "
                  "compares two models)")  # fmt: skip
    return (
        f"![phase shift](figures/{path.name})\n\n"
        "The paper maximises the drift over the phase `theta` of its harmonic stroke and finds "
        "`theta = pi/2`; that holds as `eps -> 0` (and at `Phi = pi/2` by symmetry). At "
        '`Phi = 1.2`, `rho = 0.3` the optimiser (`Problem(stroke="phase")`, L-BFGS, 2 starts) '
        f"{found}. Shift `theta* - pi/2` ({' / '.join(models)}): {rows}.\n"
    )


def _split(path: Path, quick: bool) -> str:
    """(d) best efficiency with the amplitude split free against the equal split."""
    rho = np.logspace(-2, 1, 12 if quick else 60)
    phases, splits, betas = [], [], []
    for r in rho:
        phases.append(float(analytic.best_phase_efficiency(np.pi / 2, r, 1.0, 1.0)[1]))
        _, b, e = analytic.best_split_efficiency(np.pi / 2, r, 1.0, 1.0)
        splits.append(float(e))
        betas.append(float(b))
    phase, split, beta = map(np.array, (phases, splits, betas))
    # the paper's most efficient robot: equal split, best rho (eq. P5)
    rho_paper, e_paper = golden_max(
        lambda r: float(analytic.best_phase_efficiency(np.pi / 2, r, 1.0, 1.0)[1]), 0.05, 0.5
    )
    _, b_opt, e_opt = analytic.best_split_efficiency(np.pi / 2, rho_paper, 1.0, 1.0)
    rho_best, e_best = golden_max(
        lambda r: float(analytic.best_split_efficiency(np.pi / 2, r, 1.0, 1.0)[2]), 0.05, 0.5
    )
    gain = split / phase - 1.0
    j = int(np.argmax(gain))
    fig = _figure(7.5, 6.4)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    top.plot(rho, phase, "C0-", lw=2, label="equal amplitudes (the paper's stroke)")
    top.plot(rho, split, "C3--", lw=2, label="amplitude split free, same L2 norm")
    top.set_ylabel(r"max $E / (\varepsilon^2 \delta^2)$ (paper model)")
    top.legend(fontsize=9)
    top.grid(alpha=0.3, which="both")
    bottom.plot(rho, beta, "C3-", lw=2, label=r"optimal split $\beta^*$")
    bottom.axhline(np.pi / 4, color="C0", lw=1, label=r"equal split $\beta = \pi/4$")
    bottom.set_ylabel(r"$\beta$ [rad]")
    bottom.set_xlabel(r"radius ratio $\rho = R_1/R_0$")
    bottom.set_xscale("log")
    bottom.legend(fontsize=9)
    bottom.grid(alpha=0.3, which="both")
    fig.suptitle(
        r"Best small-amplitude efficiency at $\Phi = \pi/2$: $\tilde l = A\cos\beta\cos\tau$, "
        r"$\tilde\phi = A\sin\beta\cos(\tau - \theta)$, $A = \sqrt{2}$",
        fontsize=10,
    )
    _save(fig, path)
    return (
        f"![split](figures/{path.name})\n\n"
        "At fixed L2 norm of the coefficients the best small-amplitude stroke is one harmonic "
        "(docs/model.md §4), but its amplitude split need not be equal: the power weights `l~` "
        "and `phi~` differently (`vswim.analytic.best_split_efficiency` against "
        f"`best_phase_efficiency`). At the paper's most efficient robot (`rho = {rho_paper:.4f}`) "
        f"the free split `beta = {float(b_opt):.4f}` (equal: `pi/4 = {np.pi / 4:.4f}`) gives "
        f"`E = {float(e_opt):.4f} eps^2 delta^2` against {e_paper:.4f}, a gain of "
        f"{100 * (float(e_opt) / e_paper - 1):.1f}%; optimising `rho` too gives "
        f"`{e_best:.4f}` at `rho = {rho_best:.4f}`. So near the paper's optimum its equal split "
        "is nearly the best; the gain grows with `rho` (a small apex sphere), to "
        f"{100 * gain[j]:.0f}% at `rho = {rho[j]:.3g}`, where the optimal split puts more "
        f"amplitude into `{'phi~' if beta[j] > np.pi / 4 else 'l~'}` "
        f"(`beta* = {beta[j]:.3f}`; `tan(beta)` is the ratio of the `phi~` to the `l~` amplitude)."
        "\n"
    )


def _fourier(path: Path, quick: bool) -> str:
    """(e) an optimal non-harmonic stroke at finite amplitude against the best harmonic one."""
    robot = VRobot(np.pi / 2, 0.15, 0.05)
    eps, hydro = 0.3, "rpy"
    common: dict[str, Any] = dict(robot=robot, eps=eps, fixed_stroke=harmonic_stroke(np.pi / 2),
                  budget_value=analytic.PAPER_AMPLITUDE, Phi_bounds=(0.5, 2.5),
                  rho_bounds=(0.01, 10.0), objective="efficiency", hydro=hydro,
                  samples=64)  # fmt: skip
    steps, random = 200, 3
    fourier = Problem(stroke="fourier", budget="amplitude", modes=4, **common)
    harmonic = Problem(stroke="harmonic", **common)
    found = {}
    for name, problem in (("fourier", fourier), ("harmonic", harmonic)):
        res = optimise(problem, _starts(problem, harmonic_stroke(np.pi / 2), random),
                       Optimiser("lbfgs", steps=steps))  # fmt: skip
        r, s = decode(problem, res.best_params)
        found[name] = simulate(r, s, eps=eps, hydro=hydro, samples=256)
    unit = eps**2 * 0.05**2
    small = float(analytic.best_split_efficiency(np.pi / 2, 0.15, 0.05, eps, hydro=hydro)[2]) / unit
    e_f, e_h = (float(found[k].efficiency) / unit for k in ("fourier", "harmonic"))
    fig = _figure(11.0, 4.8)
    loop, series = fig.subplots(1, 2)
    for name, c, label in (("harmonic", "C0", f"best harmonic, E = {e_h:.3f}"),
                           ("fourier", "C3", f"best 4-mode stroke, E = {e_f:.3f}")):  # fmt: skip
        q = np.asarray(found[name].shape)
        q = np.concatenate([q, q[:1]])
        loop.plot(q[:, 0], q[:, 1], color=c, lw=2, label=label)
        k = len(q) // 8
        for j in range(0, len(q) - 1, k):
            loop.annotate("", q[j + 1], q[j], arrowprops=dict(arrowstyle="->", color=c, lw=1.5))
        t = np.concatenate([np.asarray(found[name].tau), [2 * np.pi]])
        series.plot(t, q[:, 0], color=c, lw=2, label=f"{name}: $l$")
        series.plot(t, q[:, 1] - np.pi / 2 + 1.0, color=c, lw=1.2, ls="--",
                    label=rf"{name}: $\phi - \pi/2 + 1$")  # fmt: skip
    loop.plot(1.0, np.pi / 2, "k+", ms=12, label="mean shape")
    loop.set_xlabel(r"arm length $l$ [$L$]")
    loop.set_ylabel(r"half-angle $\phi$ [rad]")
    loop.set_title("loops in shape space (arrows: direction of travel)", fontsize=10)
    loop.legend(fontsize=8, loc="best")
    loop.grid(alpha=0.3)
    series.set_xlabel(r"time $t$ [$1/\omega$]")
    series.set_xlim(0, 2 * np.pi)
    series.set_title("one period", fontsize=10)
    series.set_ylabel(r"$l$ [$L$] (solid), $\phi - \pi/2 + 1$ [rad] (dashed)")
    series.legend(fontsize=8, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    series.grid(alpha=0.3)
    fig.suptitle(
        r"Most efficient strokes at finite amplitude $\varepsilon = 0.3$ (rpy, $\Phi = \pi/2$, "
        r"$\rho = 0.15$, $\delta = 0.05$), coefficient norm $\sqrt{2}$; "
        r"$E$ in $\varepsilon^2\delta^2$",
        fontsize=10,
    )
    _save(fig, path)
    l_min = float(np.min(np.asarray(found["fourier"].shape)[:, 0]))
    gap = float(np.min(np.asarray(found["fourier"].clearance)))
    return (
        f"![fourier](figures/{path.name})\n\n"
        "At `eps = 0.3` the small-amplitude theory (one harmonic is best, "
        f"`E = {small:.3f}` under `rpy`) no longer holds. With four free modes of `l~` and "
        '`phi~` at the same coefficient norm (`Problem(stroke="fourier", '
        'budget="amplitude")`, L-BFGS), the optimiser finds '
        f"`E = {e_f:.3f} eps^2 delta^2`, {e_f / e_h:.2f} times the best harmonic stroke's "
        f"`{e_h:.3f}`: a lopsided loop that dwells near `l = 1.1` with small fast wiggles (the "
        f"higher modes) and makes one large excursion, down to `l = {l_min:.2f} L` (smallest "
        f"gap between sphere surfaces `{gap:.3f} L`). The L2 budget bounds the mean square "
        "excursion, not the peak one, so a stricter bound on the loop would change this answer "
        "(`configs/finite_amplitude.toml` runs the same problem with six modes).\n"
    )


def beyond_section(figures: Path, quick: bool) -> str:
    """The "Beyond the paper" section; draws its figures into ``figures``."""
    parts = [
        BEYOND_HEADING,
        "",
        "Computations the paper does not make"
        + (" (coarse `--quick` settings)." if quick else "."),
        "",
        "### (a) The drift function over the whole domain",
        "",
        _u_map(figures / "U_map.png", quick),
        "### (b) How far the asymptotic drift holds",
        "",
        _asymptotics(figures / "asymptotics.png", quick),
        "### (c) The optimal phase at finite amplitude",
        "",
        _phase_shift(figures / "phase_shift.png", quick),
        "### (d) Efficiency with the amplitude split free",
        "",
        _split(figures / "split_efficiency.png", quick),
        "### (e) A non-harmonic optimal stroke at finite amplitude",
        "",
        "Not computed under `--quick`.\n" if quick else _fourier(figures / FOURIER, quick),
    ]
    return "\n".join(parts)


_INTRO = f"""\
# Reproduction of "Self-propulsion of V-shape micro-robot"

Generated by `vswim reproduce`; do not edit by hand (`tests/test_reproduce.py` regenerates the
tables and fails when a number moves).

What is compared: every numeric claim of the paper (docs/model.md §3), as printed, against vswim's
closed forms (the paper's eq. V for the drift, `E = 3 V^2 / P` with eq. P5 for the efficiency)
and against vswim's exact simulation of the paper's printed model (`hydro = "paper"`,
coupling `delta`) at `eps = delta = {SMALL:g}`. A claim **agrees** when vswim's closed-form value
is within one unit of the paper's last printed digit. Drifts are in `eps^2 delta L omega`,
efficiencies in `eps^2 delta^2`.

The paper's printed model has twice the physical Oseen coupling (docs/model.md §2); the claims are
checked in its own convention, and the comparison with the linear robot below is redone
consistently under `paper`, `oseen` and `rpy`.
"""


def sections(text: str) -> dict[str, str]:
    """Split a report into its ``## `` sections, keyed by heading (the intro under ``""``)."""
    out: dict[str, str] = {}
    key, lines = "", list[str]()
    for line in text.splitlines(keepends=True):
        if line.startswith("## "):
            out[key] = "".join(lines)
            key, lines = line.rstrip("\n"), []
        lines.append(line)
    out[key] = "".join(lines)
    return out


def write_report(directory: str | os.PathLike[str], *, quick: bool = False) -> list[Path]:
    """Write ``reproduction.md`` and ``figures/*.png`` into ``directory``; return the paths.

    Every file is written atomically; the Markdown last.
    """
    directory = Path(directory)
    figures = directory / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    text = "\n".join(
        [_INTRO, claims_section(claims()), comparison_section(robot_comparison()),
         beyond_section(figures, quick)]
    )  # fmt: skip
    report = write_atomic(directory / REPORT, text.encode())
    names = ["U_map.png", "asymptotics.png", "phase_shift.png", "split_efficiency.png"]
    return [report, *(figures / n for n in names + ([] if quick else [FOURIER]))]
