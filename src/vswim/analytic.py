"""Closed-form small-amplitude results: the seed paper's formulas and the linear robot's.

All leading order in ``eps`` (stroke amplitude) and ``delta`` (sphere size), in the units of
docs/model.md §1. The paper's formulas hold for its printed coupling (model ``paper``); the physical
Oseen coupling is half as strong, so at leading order the ``oseen`` and ``rpy`` drifts are half
of these (``coupling(hydro)``). Powers are zeroth order in ``delta`` and so the same for every
model.

The same method for any robot and model, computed from the exact solve rather than from closed
forms (connection, curvature, power metric, eigenvalue certificates), is
:mod:`vswim.small_amplitude`; its functions are re-exported here.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from vswim import hydro as hydro_models
from vswim._checks import needs_x64
from vswim._compile import at_the_edge, jit
from vswim.hydro import ModelLike
from vswim.small_amplitude import (
    best_at_power,
    best_efficiency_at_amplitude,
    connection,
    curvature,
    curvature_map,
    loop_areas,
    mean_power,
    net_motion,
    power_metric,
    problem_optimum,
    small_amplitude_drift,
)
from vswim.stroke import FourierStroke

__all__ = [
    "PAPER_AMPLITUDE",
    "RHO_MAX_DRIFT",
    "U",
    "best_at_power",
    "best_efficiency_at_amplitude",
    "best_phase_efficiency",
    "best_split_efficiency",
    "connection",
    "coupling",
    "curvature",
    "curvature_map",
    "drift",
    "harmonic_drift",
    "harmonic_efficiency",
    "harmonic_power",
    "linear_drift",
    "loop_areas",
    "max_drift_at_power",
    "mean_power",
    "net_motion",
    "power",
    "power_metric",
    "printed_efficiency",
    "problem_optimum",
    "shape_correlation",
    "small_amplitude_drift",
]

#: ``rho`` maximising ``U(pi/2, rho) = 3 rho (4 + rho) / (2 (1 + 2 rho)^3)``: the root of
#: ``rho^2 + 7 rho - 2 = 0``.
RHO_MAX_DRIFT: float = float((np.sqrt(57.0) - 7.0) / 2.0)

#: L2 norm ``sqrt(sum C^2 + S^2)`` of the coefficients of the paper's harmonic stroke.
PAPER_AMPLITUDE: float = float(np.sqrt(2.0))


@needs_x64
def coupling(hydro: ModelLike) -> float:
    """Leading-order hydrodynamic coupling relative to the paper's
    (:attr:`vswim.hydro.Model.coupling`): 1 for ``paper``, 1/2 for ``oseen`` and ``rpy``."""
    return hydro_models.get(hydro).coupling


@needs_x64
def U(Phi: ArrayLike, rho: ArrayLike) -> jax.Array:
    """The paper's drift function (eq. V)::

    U(Phi, rho) = 3 rho / (2 (1 + 2 rho)^3) [4 sin(Phi) (1 - 6 rho cos^2 Phi) + rho / sin^2 Phi]
    """
    return _drift_function(Phi, rho)


def _U(Phi: ArrayLike, rho: ArrayLike) -> jax.Array:
    Phi, rho = jnp.asarray(Phi), jnp.asarray(rho)
    s, c = jnp.sin(Phi), jnp.cos(Phi)
    return (
        3.0
        * rho
        / (2.0 * (1.0 + 2.0 * rho) ** 3)
        * (4.0 * s * (1.0 - 6.0 * rho * c**2) + rho / s**2)
    )


# The closed forms below are evaluated as one program each where their arguments are concrete
# (applied eagerly, each of their operations would compile one) and traced inline where they
# are not; the model enters through its coupling, a number.
_drift_function = at_the_edge(_U)


@needs_x64
def shape_correlation(stroke: FourierStroke) -> jax.Array:
    """Correlation ``<q~_1 dq~_2/dtau>`` (V-robot: ``<l~ phi~_tau>``) of a Fourier stroke:

    ``(1/2) sum_k k (C[0,k] S[1,k] - S[0,k] C[1,k])``.
    """
    k = jnp.arange(1, stroke.modes + 1)
    c, s = stroke.cos, stroke.sin
    return 0.5 * jnp.sum(k * (c[0] * s[1] - s[0] * c[1]))


@needs_x64
def drift(Phi, rho, delta, eps, stroke: FourierStroke, hydro: ModelLike = "paper") -> jax.Array:
    """V-robot drift ``V = 2 eps^2 delta U(Phi, rho) <l~ phi~_tau>`` (eq. V), times ``coupling``."""
    return coupling(hydro) * 2.0 * eps**2 * delta * U(Phi, rho) * shape_correlation(stroke)


@needs_x64
def harmonic_drift(Phi, rho, delta, eps, theta, hydro: ModelLike = "paper") -> jax.Array:
    """Harmonic-stroke V-robot drift ``V = eps^2 delta U(Phi, rho) sin(theta)`` (eq. VV)."""
    return _harmonic_drift_program(coupling(hydro), Phi, rho, delta, eps, theta)


def _harmonic_drift(k, Phi, rho, delta, eps, theta) -> jax.Array:
    return k * eps**2 * delta * _U(Phi, rho) * jnp.sin(theta)


_harmonic_drift_program = at_the_edge(_harmonic_drift)


@needs_x64
def power(Phi, rho, eps, stroke: FourierStroke) -> jax.Array:
    """V-robot mean power (eq. P4) for any Fourier stroke::

    P = 6 eps^2 rho / (1 + 2 rho)^2
        * <l~_tau^2 + phi~_tau^2 + 2 rho (l~_tau sin Phi + phi~_tau cos Phi)^2>
    """
    k = jnp.arange(1, stroke.modes + 1)
    c, s = stroke.cos, stroke.sin
    # <a_tau b_tau> = (1/2) sum_k k^2 (C_a C_b + S_a S_b) for a, b in {l~, phi~}
    ll = 0.5 * jnp.sum(k**2 * (c[0] ** 2 + s[0] ** 2))
    pp = 0.5 * jnp.sum(k**2 * (c[1] ** 2 + s[1] ** 2))
    lp = 0.5 * jnp.sum(k**2 * (c[0] * c[1] + s[0] * s[1]))
    sn, cs = jnp.sin(Phi), jnp.cos(Phi)
    mixed = ll * sn**2 + pp * cs**2 + 2.0 * lp * sn * cs
    return 6.0 * eps**2 * rho / (1.0 + 2.0 * rho) ** 2 * (ll + pp + 2.0 * rho * mixed)


@needs_x64
def harmonic_power(Phi, rho, eps, theta) -> jax.Array:
    """Harmonic-stroke power (eq. P5): ``P = 6 eps^2 rho W / (1 + 2 rho)^2``,
    ``W = 1 + rho (1 + sin(2 Phi) cos(theta))``."""
    return _harmonic_power_program(Phi, rho, eps, theta)


def _harmonic_power(Phi, rho, eps, theta) -> jax.Array:
    w = 1.0 + rho * (1.0 + jnp.sin(2.0 * Phi) * jnp.cos(theta))
    return 6.0 * eps**2 * rho * w / (1.0 + 2.0 * rho) ** 2


_harmonic_power_program = at_the_edge(_harmonic_power)


@needs_x64
def harmonic_efficiency(Phi, rho, delta, eps, theta, hydro: ModelLike = "paper") -> jax.Array:
    """Lighthill efficiency ``E = 3 V^2 / P`` of the harmonic stroke, from eqs. VV and P5:

    ``E = eps^2 delta^2 sin^2(theta) U^2 (1 + 2 rho)^2 / (2 rho W)`` (times ``coupling^2``).
    The paper's printed eq. P6 has a different, wrong prefactor: see :func:`printed_efficiency`.
    """
    return _harmonic_efficiency_program(coupling(hydro), Phi, rho, delta, eps, theta)


def _harmonic_efficiency(k, Phi, rho, delta, eps, theta) -> jax.Array:
    v = _harmonic_drift(k, Phi, rho, delta, eps, theta)
    return 3.0 * v**2 / _harmonic_power(Phi, rho, eps, theta)


_harmonic_efficiency_program = at_the_edge(_harmonic_efficiency)


@needs_x64
def printed_efficiency(Phi, rho, delta, eps, theta) -> jax.Array:
    """Eq. P6 exactly as printed: ``eps^2 delta^2 9 rho / (8 (1 + 2 rho)^4) U^2 sin^2(theta) / W``.

    Kept to document the slip: it is not ``3 V^2 / P`` (its maximum is about 0.01, not 0.89).
    """
    w = 1.0 + rho * (1.0 + jnp.sin(2.0 * Phi) * jnp.cos(theta))
    pref = 9.0 * rho / (8.0 * (1.0 + 2.0 * rho) ** 4)
    return eps**2 * delta**2 * pref * U(Phi, rho) ** 2 / w * jnp.sin(theta) ** 2


@needs_x64
def linear_drift(
    radii: ArrayLike,
    delta: ArrayLike,
    eps: ArrayLike,
    stroke: FourierStroke,
    hydro: ModelLike = "oseen",
    rest_lengths: ArrayLike | tuple[float, ...] = (1.0, 1.0),
) -> jax.Array:
    """Drift of the linear three-sphere robot at leading order in ``eps`` and ``delta``
    (units ``L omega``; Golestanian & Ajdari 2008).

    Golestanian & Ajdari's swimmer has spheres of radii ``a_i`` joined by arms
    ``L_i + d_i cos(omega t + phi_i)`` and swims at ``V0 = (K/2) d1 d2 omega sin(phi1 - phi2)``
    with Oseen coupling, ``K = 3 a1 a2 a3 / (a1 + a2 + a3)^2 [1/L1^2 + 1/L2^2 - 1/(L1 + L2)^2]``.
    For one harmonic ``(1/2) d1 d2 omega sin(phi1 - phi2) = <l1 dl2/dt>``, and the drift, an
    antisymmetric bilinear form of the arm rates, is ``K <l1 dl2/dt>`` for any stroke. In the
    model's units (lengths in the mean rest arm length ``L``, ``omega = 1``, ``l_i = L_i +
    eps l~_i``, ``a_i = (2 delta / 3) R_i`` with the radii normalised to mean 1) that is

    ``V = 2 R1 R2 R3 / (R1 + R2 + R3)^2 [1/L1^2 + 1/L2^2 - 1/(L1 + L2)^2] eps^2 delta
    <l~1 dl~2/dtau>``,

    times ``2 coupling(hydro)`` (twice this for the ``paper`` coupling). Equal mean arms give
    ``V = (7/2) R1 R2 R3 / (sum R)^2 eps^2 delta <l~1 dl~2/dtau>`` (equal spheres:
    ``(7/18) eps^2 delta <l~1 dl~2/dtau>``, i.e. ``(7/36) eps^2 delta sin(theta)`` for the
    harmonic stroke).

    Args:
        radii: ``(R1, R2, R3)``, any unit (normalised to mean 1 here).
        delta: ``3 R_char / (2 L)``.
        eps: stroke amplitude, units of ``L``.
        stroke: the 2-row stroke ``(l~1, l~2)``.
        hydro: the model, for its coupling.
        rest_lengths: ``(L1, L2)``, any unit (normalised to mean 1 here).
    """
    r = jnp.asarray(radii)
    r = 3.0 * r / jnp.sum(r)
    rest = jnp.asarray(rest_lengths, dtype=jnp.float64)
    rest = 2.0 * rest / jnp.sum(rest)
    # the bracket is exactly 7/4 for unit arms, so that 2 * bracket = 3.5 exactly
    bracket = 1.0 / rest[0] ** 2 + 1.0 / rest[1] ** 2 - 1.0 / (rest[0] + rest[1]) ** 2
    kappa = 2.0 * bracket * r[0] * r[1] * r[2] / jnp.sum(r) ** 2
    return 2.0 * coupling(hydro) * kappa * eps**2 * delta * shape_correlation(stroke)


# --- small-amplitude optima ----------------------------------------------------------------------


@needs_x64
def best_phase_efficiency(
    Phi, rho, delta, eps, hydro: ModelLike = "paper"
) -> tuple[jax.Array, jax.Array]:
    """The phase ``theta`` maximising the harmonic-stroke efficiency, and that efficiency.

    ``E ~ sin^2(theta) / W(theta)`` with ``W = a + s cos(theta)``, ``a = 1 + rho``,
    ``s = rho sin(2 Phi)``; ``dE/dtheta = 0`` gives ``s cos^2 + 2 a cos + s = 0``, so
    ``cos(theta) = (sqrt(a^2 - s^2) - a) / s`` (``theta = pi/2`` at ``Phi = pi/2``). Not ``pi/2``
    in general: the power's cross term ``l~_tau phi~_tau sin(2 Phi)`` rewards a phase shift.
    """
    return _best_phase_program(coupling(hydro), Phi, rho, delta, eps)


def _best_phase(k, Phi, rho, delta, eps) -> tuple[jax.Array, jax.Array]:
    a = 1.0 + rho
    s = rho * jnp.sin(2.0 * Phi)
    safe = jnp.where(jnp.abs(s) > 1e-300, s, 1.0)
    # (sqrt(a^2 - s^2) - a) / s, written without cancellation: -s / (sqrt(a^2 - s^2) + a)
    cos_theta = jnp.where(jnp.abs(s) > 1e-300, -safe / (jnp.sqrt(a**2 - safe**2) + a), 0.0)
    theta = jnp.arccos(cos_theta)
    return theta, _harmonic_efficiency(k, Phi, rho, delta, eps, theta)


_best_phase_program = at_the_edge(_best_phase)


def _split_stroke(theta, beta, amplitude) -> FourierStroke:
    """``l~ = A cos(beta) cos(tau)``, ``phi~ = A sin(beta) cos(tau - theta)``."""
    a1, a2 = amplitude * jnp.cos(beta), amplitude * jnp.sin(beta)
    cos = jnp.stack([a1, a2 * jnp.cos(theta)])[:, None]
    sin = jnp.stack([jnp.zeros_like(a1), a2 * jnp.sin(theta)])[:, None]
    return FourierStroke(cos=cos, sin=sin)


@needs_x64
def best_split_efficiency(
    Phi, rho, delta, eps, amplitude=PAPER_AMPLITUDE, hydro: ModelLike = "paper"
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Largest efficiency over all strokes whose coefficients have L2 norm ``amplitude``.

    Up to a time shift every one-mode stroke is ``l~ = A cos(beta) cos(tau)``,
    ``phi~ = A sin(beta) cos(tau - theta)``; and no mixture of modes does better at fixed
    ``A`` (``E ~ (sum_k k c_k)^2 / sum_k k^2 q_k`` with each mode's correlation ``c_k`` and power
    ``q_k`` quadratic: Cauchy-Schwarz). So this is the small-amplitude optimum of a free Fourier
    stroke under an amplitude budget; ``beta = pi/4`` is the paper's equal split. Computed from
    eqs. V and P4 by a grid search refined with Newton's method. Returns
    ``(theta, beta, efficiency)``.
    """

    # the model is a pytree argument, not a static one: its class is part of the trace
    return _best_split(Phi, rho, delta, eps, amplitude, hydro_models.get(hydro))


@jit
def _best_split(Phi, rho, delta, eps, amplitude, hydro):
    def efficiency(x):
        stroke = _split_stroke(x[0], x[1], amplitude)
        v = drift(Phi, rho, delta, eps, stroke, hydro)
        return 3.0 * v**2 / power(Phi, rho, eps, stroke)

    theta = jnp.linspace(0.01, np.pi - 0.01, 157)
    beta = jnp.linspace(0.01, np.pi / 2 - 0.01, 79)
    grid = jnp.stack(jnp.meshgrid(theta, beta), axis=-1).reshape(-1, 2)
    x = grid[jnp.argmax(jax.vmap(efficiency)(grid))]
    grad, hess = jax.grad(efficiency), jax.hessian(efficiency)
    x = jax.lax.fori_loop(0, 30, lambda _, x: x - jnp.linalg.solve(hess(x), grad(x)), x)
    return x[0], x[1], efficiency(x)


@needs_x64
def max_drift_at_power(Phi, rho, delta, power_budget, hydro: ModelLike = "paper") -> jax.Array:
    """Largest V-robot drift over all strokes of mean power ``P0``, at small amplitude.

    With ``V = 2 eps^2 delta U <l~ phi~_tau>`` bilinear and ``P = eps^2 x^T Q x`` quadratic in
    the coefficients ``x`` (eq. P4), mode 1 is best (mode ``k`` has ``V / P`` smaller by ``k``)
    and ``max V = 2 delta |U| P0 lambda_max``, ``lambda_max`` the largest generalised eigenvalue
    of the correlation form ``J`` against ``Q`` for ``x = (C_l, S_l, C_phi, S_phi)``. Independent
    of ``eps``; times ``coupling(hydro)``.
    """
    k = 6.0 * rho / (1.0 + 2.0 * rho) ** 2
    alpha = 1.0 + 2.0 * rho * jnp.sin(Phi) ** 2
    beta = 1.0 + 2.0 * rho * jnp.cos(Phi) ** 2
    gamma = rho * jnp.sin(2.0 * Phi)
    zero = jnp.zeros_like(alpha)
    q = 0.5 * k * jnp.array(
        [[alpha, zero, gamma, zero], [zero, alpha, zero, gamma],
         [gamma, zero, beta, zero], [zero, gamma, zero, beta]]
    )  # fmt: skip
    j = 0.25 * jnp.array([[0.0, 0, 0, 1], [0, 0, -1, 0], [0, -1, 0, 0], [1, 0, 0, 0]])
    chol = jnp.linalg.cholesky(q)
    m = jax.scipy.linalg.solve_triangular(chol, j, lower=True)
    m = jax.scipy.linalg.solve_triangular(chol, m.T, lower=True)
    lam = jnp.max(jnp.linalg.eigvalsh(0.5 * (m + m.T)))
    return coupling(hydro) * 2.0 * delta * jnp.abs(U(Phi, rho)) * power_budget * lam
