"""Every numeric claim of the seed paper, recomputed: the rows of the reproduction report.

Each :class:`Claim` pairs a value as printed in the paper with vswim's: from the closed form
``U(Phi, rho)`` (the paper's own eq. V, located by grid search refined with Newton's method)
and, where a simulation adds something, from :func:`vswim.simulate` under the paper's printed
model at ``eps = delta = 1e-3``. A claim agrees when the two differ by at most one unit in the
paper's last printed digit; every disagreement carries its reason.

:mod:`vswim.paper.comparison` redoes the paper's comparison with the linear three-sphere robot,
both robots under the same model, each at its own optimum.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from vswim import analytic
from vswim._compile import jit
from vswim.dynamics import simulate
from vswim.robots import VRobot
from vswim.stroke import harmonic_stroke

__all__ = ["PAPER_LINEAR", "SMALL", "Claim", "claims"]

#: Amplitude and sphere size of the simulations that check the asymptotic claims.
SMALL = 1e-3


@dataclasses.dataclass(frozen=True)
class Claim:
    """One numeric claim of the paper and vswim's value for it.

    Attributes:
        claim: what is claimed, in words.
        paper: the value as printed (a string, with the paper's digits).
        ours: vswim's value from the closed forms.
        simulated: vswim's simulation under the ``paper`` model at ``eps = delta = 1e-3``,
            in the same units (``None`` where a simulation adds nothing).
        agrees: ``|ours - paper| <=`` one unit in the paper's last printed digit.
        note: why not, or what the number means.
        where: the paper's equation or section.
    """

    claim: str
    paper: str
    ours: float
    simulated: float | None
    agrees: bool
    note: str
    where: str


def _unit(printed: str) -> float:
    digits = printed.split(".")[1] if "." in printed else ""
    return 10.0 ** (-len(digits))


def _claim(claim, paper, ours, where, note_ok="", note_bad="", simulated=None, atol=None) -> Claim:
    """A row; agreement within ``atol`` if given, else one unit in the last printed digit."""
    tol = _unit(paper) * (1 + 1e-9) if atol is None else atol
    agrees = abs(float(ours) - float(paper)) <= tol
    note = note_ok if agrees else note_bad
    sim = None if simulated is None else float(simulated)
    return Claim(claim, paper, float(ours), sim, bool(agrees), note, where)


def _refine(f: Callable[[jax.Array], jax.Array], x: jax.Array, steps: int = 40) -> jax.Array:
    """Newton's method on ``grad f = 0`` from ``x`` (an extremum found on a grid)."""
    grad, hess = jax.grad(f), jax.hessian(f)

    def newton(_, x):
        step = jnp.linalg.solve(jnp.atleast_2d(hess(x)), jnp.atleast_1d(grad(x)))
        return x - step.reshape(x.shape)

    return jit(lambda x: jax.lax.fori_loop(0, steps, newton, x))(x)


def _extremum_1d(f, lo: float, hi: float, sign: float) -> tuple[float, float]:
    """``(argext, ext)`` of ``f`` on ``[lo, hi]`` (``sign = 1``: maximum, ``-1``: minimum)."""
    grid = jnp.linspace(lo, hi, 20001)
    values = sign * jax.vmap(f)(grid)
    x = _refine(lambda t: sign * f(t), grid[jnp.argmax(values)])
    return float(x), float(f(x))


def _zero_1d(f, lo: float, hi: float) -> float:
    """The sign change of ``f`` in ``[lo, hi]``, by bisection."""
    a, b = lo, hi
    fa = float(f(a))
    for _ in range(200):
        m = 0.5 * (a + b)
        fm = float(f(m))
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def _cut(Phi: float, rho_max_below: float) -> tuple[float, float, float, float, float]:
    """On the cut ``U(Phi, rho)``: ``rho`` and value of the maximum (``rho < rho_max_below``),
    of the minimum (``0.5 < rho < 5``), and the zero between them."""
    r_hi, u_hi = _extremum_1d(lambda r: analytic.U(Phi, r), 0.01, rho_max_below, 1.0)
    r_lo, u_lo = _extremum_1d(lambda r: analytic.U(Phi, r), 0.5, 5.0, -1.0)
    return r_hi, u_hi, r_lo, u_lo, _zero_1d(lambda r: analytic.U(Phi, r), 0.2, 1.0)


def _simulated_U(Phi: float, rho: float) -> float:
    """``V / (eps^2 delta)`` under ``paper`` at ``theta = pi/2`` and ``eps = delta = SMALL``."""
    res = simulate(
        VRobot(Phi, rho, SMALL), harmonic_stroke(np.pi / 2), eps=SMALL, hydro="paper", samples=32
    )
    return float(res.drift) / (SMALL**2 * SMALL)


def claims() -> list[Claim]:
    """Every numeric claim of the seed paper (docs/model.md §3) with vswim's value."""

    rows: list[Claim] = []
    # -- fastest forward swimming, Phi = pi/2 (eqs. V1, Vmax)
    rho_max, u_max = _extremum_1d(lambda r: analytic.U(np.pi / 2, r), 0.01, 3.0, 1.0)
    rows += [
        _claim("max V / (eps^2 delta) over Phi, rho (theta = pi/2)", "0.47", u_max, "eq. Vmax",
               "exact: U(pi/2, rho*) = 0.47355 with rho* = (sqrt(57) - 7)/2",
               simulated=_simulated_U(np.pi / 2, rho_max)),
        _claim("rho of the fastest robot", "0.27", rho_max, "eq. Vmax",
               "root of rho^2 + 7 rho - 2 = 0: (sqrt(57) - 7)/2 = 0.27492"),
        _claim("R0 / R1 of the fastest robot ('about 4 times smaller')", "4", 1 / rho_max,
               "sect. 3 (vi)", "1 / 0.2749 = 3.64"),
    ]  # fmt: skip
    # -- the global reverse-swimming minimum (eq. VminA)
    grid = jnp.stack(jnp.meshgrid(jnp.linspace(0.4, 1.2, 401), jnp.linspace(0.5, 4.0, 701)), -1)
    grid = grid.reshape(-1, 2)
    u_grid = jax.vmap(lambda x: analytic.U(x[0], x[1]))(grid)
    x = _refine(lambda x: analytic.U(x[0], x[1]), grid[jnp.argmin(u_grid)])
    phi_min, rho_min, u_min = float(x[0]), float(x[1]), float(analytic.U(x[0], x[1]))
    rows += [
        _claim("min V / (eps^2 delta) over the domain (reverse swimming)", "-0.26", u_min,
               "eq. VminA", f"{u_min:.4f}", simulated=_simulated_U(phi_min, rho_min)),
        _claim("Phi of the fastest reverse swimmer", "0.69", phi_min, "eq. VminA"),
        _claim("rho of the fastest reverse swimmer", "1.65", rho_min, "eq. VminA"),
    ]  # fmt: skip
    # -- the cut Phi = pi/4 (sect. 3 (vii), eq. Vmin)
    r_hi, u_hi, r_lo, u_lo, zero = _cut(np.pi / 4, 1.0)
    rows += [
        _claim("Phi = pi/4: max U", "0.19", u_hi, "sect. 3 (vii)"),
        _claim("Phi = pi/4: rho of max U", "0.13", r_hi, "sect. 3 (vii)"),
        _claim("Phi = pi/4: U = 0 at rho", "0.43", zero, "sect. 3 (vii)",
               "0.4361: the paper truncates rather than rounds"),
        _claim("Phi = pi/4: min U", "-0.24", u_lo, "sect. 3 (vii), eq. Vmin",
               f"{u_lo:.4f}: within one unit of the printed digit",
               simulated=_simulated_U(np.pi / 4, r_lo)),
        _claim("Phi = pi/4: rho of min U (text: U(1.75))", "1.75", r_lo, "sect. 3 (vii)"),
        _claim("Phi = pi/4: rho of min U (displayed eq. Vmin)", "2.10", r_lo, "eq. Vmin",
               note_bad=f"the minimum is at rho = {r_lo:.3f}, as the text says; U(pi/4, 2.10) = "
               f"{float(analytic.U(np.pi / 4, 2.10)):.4f} is not it: a misprint in eq. Vmin"),
    ]  # fmt: skip
    # -- three equal spheres, rho = 1 (sect. 3 (viii)): local max at pi/2 (U -> inf as Phi -> 0)
    u_open = float(analytic.U(np.pi / 2, 1.0))
    p_lo, u_lo1 = _extremum_1d(lambda p: analytic.U(p, 1.0), 0.3, np.pi / 2, -1.0)
    rows += [
        _claim("rho = 1: max V / (eps^2 delta), at Phi = pi/2", "0.28", u_open, "eq. V1 (rho = 1)",
               "U(pi/2, 1) = 15/54, a local maximum in Phi",
               simulated=_simulated_U(np.pi / 2, 1.0)),
        _claim("rho = 1: min V / (eps^2 delta)", "-0.23", u_lo1, "sect. 3 (viii)"),
        _claim("rho = 1: Phi of min", "0.68", p_lo, "sect. 3 (viii)"),
    ]  # fmt: skip
    # -- the cut Phi = pi/6 (sect. 3 (ix))
    r6_hi, u6_hi, r6_lo, u6_lo, zero6 = _cut(np.pi / 6, 0.5)
    below = (
        _zero_1d(lambda r: analytic.U(np.pi / 6, r) + 0.18, 0.5, r6_lo),
        _zero_1d(lambda r: analytic.U(np.pi / 6, r) + 0.18, r6_lo, 10.0),
    )
    rows += [
        _claim("Phi = pi/6: max U", "0.13", u6_hi, "sect. 3 (ix)"),
        _claim("Phi = pi/6: rho of max U", "0.13", r6_hi, "sect. 3 (ix)",
               note_bad=f"the maximum is at rho = {r6_hi:.3f}; 0.13 repeats the Phi = pi/4 value"),
        _claim("Phi = pi/6: U = 0 at rho", "0.40", zero6, "sect. 3 (ix)"),
        _claim("Phi = pi/6: min U", "-0.18", u6_lo, "sect. 3 (ix)",
               note_bad=f"U(pi/6, rho) has its minimum {u6_lo:.4f} at rho = {r6_lo:.3f} and "
               f"U < -0.18 for {below[0]:.2f} < rho < {below[1]:.2f}: -0.18 is not the minimum",
               simulated=_simulated_U(np.pi / 6, r6_lo)),
        _claim("Phi = pi/6: rho of min U", "1.65", r6_lo, "sect. 3 (ix)",
               note_bad="1.68 to two decimals; 1.65 repeats the global minimum's rho"),
    ]  # fmt: skip

    # -- efficiency (eqs. P5, P6, Emax)
    def e_rho(r):
        return analytic.harmonic_efficiency(np.pi / 2, r, 1.0, 1.0, np.pi / 2)

    rho_e, e_max = _extremum_1d(e_rho, 0.02, 1.0, 1.0)
    # the maximum over both Phi and rho: a grid over the whole domain, refined
    e_grid = jnp.stack(jnp.meshgrid(jnp.linspace(0.3, 2.8, 251), jnp.linspace(0.02, 2.0, 199)), -1)
    e_grid = e_grid.reshape(-1, 2)

    def e_2d(x):
        return analytic.harmonic_efficiency(x[0], x[1], 1.0, 1.0, np.pi / 2)

    x_e = _refine(e_2d, e_grid[jnp.argmax(jax.vmap(e_2d)(e_grid))])
    phi_e = float(x_e[0])
    _, printed = _extremum_1d(
        lambda r: analytic.printed_efficiency(np.pi / 2, r, 1.0, 1.0, np.pi / 2), 0.02, 2.0, 1.0
    )
    sim_e = simulate(VRobot(np.pi / 2, rho_e, SMALL), harmonic_stroke(np.pi / 2), eps=SMALL,
                     hydro="paper", samples=32).efficiency / SMALL**4  # fmt: skip
    rows += [
        _claim("max E / (eps^2 delta^2) (theta = pi/2, Phi = pi/2)", "0.89", e_max, "eq. Emax",
               "E = 3 V^2 / P from eqs. VV and P5", simulated=sim_e),
        _claim("Phi of max E over Phi and rho", "1.5708", phi_e, "eq. Emax",
               note_ok="a search over the whole (Phi, rho) domain lands on Phi = pi/2",
               note_bad="the maximum over (Phi, rho) is not at Phi = pi/2"),
        _claim("rho of max E", "0.15", rho_e, "eq. Emax"),
        _claim("max E from eq. P6 as printed", "0.89", printed, "eq. P6",
               note_bad="eq. P6's prefactor 9 rho / (8 (1 + 2 rho)^4) is not 3 V^2 / P; the "
               "correct one is (1 + 2 rho)^2 / (2 rho): the quoted 0.89 follows from it"),
        _claim("R0 / R1 of the most efficient robot ('about 7 times smaller')", "7", 1 / rho_e,
               "sect. 3.3", note_bad=f"1 / {rho_e:.3f} = {1 / rho_e:.2f}: 'about 6.5'"),
    ]  # fmt: skip
    # -- symmetry (sect. 3 (iii)) and the dimensional speed (Discussion (vi))
    x = jnp.linspace(0.01, 1.5, 300)
    rhos = jnp.linspace(0.05, 4.0, 300)
    gap = float(
        jnp.max(
            jnp.abs(
                jax.vmap(lambda r: analytic.U(np.pi / 2 + x, r) - analytic.U(np.pi / 2 - x, r))(
                    rhos
                )
            )
        )
    )
    speed = u_max * 30.0 * 0.2**2 * 0.2
    sim_speed = simulate(VRobot(np.pi / 2, rho_max, 0.2), harmonic_stroke(np.pi / 2), eps=0.2,
                         hydro="paper", samples=64).drift * 30.0  # fmt: skip
    rows += [
        _claim("V(pi/2 + x) - V(pi/2 - x), max over x, rho", "0", gap, "sect. 3 (iii)",
               "exact for U (to round-off); the simulator has it at leading order in eps",
               atol=1e-12),
        _claim("dimensional speed at eps = delta = 0.2, omega = 30/s, in L per second", "0.1",
               speed, "Discussion (vi)",
               f"U x 30 x 0.2^3 = {speed:.3f} L/s from the formula; the paper's own model "
               f"simulated at this amplitude swims at {float(sim_speed):.3f} L/s: eps = delta = "
               "0.2 is outside the asymptotics", simulated=sim_speed),
    ]  # fmt: skip
    return rows


#: The paper's numbers for the linear robot, quoted from Vladimirov (2012b), and its ratios.
PAPER_LINEAR = {"drift": 0.19, "efficiency": 0.18, "speed_ratio": 2.5, "efficiency_ratio": 5.0}
