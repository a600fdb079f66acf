"""Hydrodynamic models: the resistance matrix of N spheres moving in a plane.

Every model gives the friction forces ``F = -R v`` on the spheres (``F`` and ``v`` stacked as
``2N``-vectors, sphere-major) in the units of DESIGN.md §1: velocities in ``L omega``, forces in
``6 pi eta R_char L omega``. With ``r = x_mu - x_nu``, ``n = r / |r|`` and the Oseen pair tensor

    S(r) = (I + n n^T) / |r|,

the models are, by name:

``paper``
    The seed paper's printed first-order resistance (eq. forces-Stokes), used as it stands:
    ``R_nu,nu = R_nu I`` and ``R_nu,mu = -delta R_nu R_mu S``. Its coupling coefficient
    ``delta`` is twice the physical Oseen value (DESIGN.md §2).
``oseen``
    The Oseen mobility of point forces, ``M_nu,nu = I / R_nu``, ``M_nu,mu = (delta / 2) S``,
    inverted exactly: ``R = M^-1``. (``u = (8 pi eta r)^-1 (I + n n^T) f`` in these units.)
``rpy``
    The Rotne-Prager-Yamakawa mobility for unequal, non-overlapping spheres of radii
    ``a_nu = (2 delta / 3) R_nu`` (units of ``L``; Zuk et al. 2014, J. Fluid Mech. 741 R5),
    ``M_nu,mu = (delta / 2) [(1 + (a_nu^2 + a_mu^2) / (3 r^2)) I
    + (1 - (a_nu^2 + a_mu^2) / r^2) n n^T] / r``, inverted exactly. Tends to ``oseen`` as
    ``a / r -> 0`` with a relative difference ``O(delta^2)``.
"""

from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp

from vswim._linalg import solve_small

__all__ = [
    "MODELS",
    "check_model",
    "coupling_matrix",
    "pair_block",
    "pair_coefficients",
    "resistance_matrix",
    "self_coefficient",
]

MODELS: tuple[str, ...] = ("paper", "oseen", "rpy")


def check_model(hydro: str) -> None:
    """Raise ``ValueError`` unless ``hydro`` names one of :data:`MODELS`."""
    if not isinstance(hydro, str) or hydro not in MODELS:
        raise ValueError(f"hydro must be one of {', '.join(map(repr, MODELS))}, got {hydro!r}")


def self_coefficient(hydro: str, drag_radius: jax.Array) -> jax.Array:
    """Diagonal block ``s_nu I`` of the model's matrix: ``s = R_nu`` (``paper``, a resistance)
    or ``s = 1 / R_nu`` (``oseen``, ``rpy``, a mobility)."""
    return drag_radius if hydro == "paper" else 1.0 / drag_radius


def pair_coefficients(
    hydro: str,
    dist: jax.Array,
    drag_nu: jax.Array,
    drag_mu: jax.Array,
    delta: jax.Array,
) -> tuple[jax.Array, jax.Array]:
    """``(alpha, beta)`` of the off-diagonal block ``(alpha I + beta n n^T) / r`` of each model.

    ``paper``: ``alpha = beta = -delta R_nu R_mu``; ``oseen``: ``alpha = beta = delta / 2``;
    ``rpy``: ``alpha = (delta / 2)(1 + s / 3)``, ``beta = (delta / 2)(1 - s)`` with
    ``s = (a_nu^2 + a_mu^2) / r^2`` and ``a = (2 delta / 3) R``. Elementwise in every argument,
    so the dynamics can write a block out entry by entry where the geometry allows.
    """
    if hydro == "paper":
        c = -delta * drag_nu * drag_mu
        return c, c
    if hydro == "oseen":
        c = 0.5 * delta * jnp.ones_like(dist)
        return c, c
    if hydro == "rpy":
        a_scale = 2.0 * delta / 3.0
        s = a_scale**2 * (drag_nu**2 + drag_mu**2) / dist**2
        return 0.5 * delta * (1.0 + s / 3.0), 0.5 * delta * (1.0 - s)
    raise ValueError(f"hydro must be one of {', '.join(map(repr, MODELS))}, got {hydro!r}")


def pair_block(
    hydro: str, r: jax.Array, drag_nu: jax.Array, drag_mu: jax.Array, delta: jax.Array
) -> jax.Array:
    """Off-diagonal block ``(alpha I + beta n n^T) / |r|`` for separation ``r``, ``(2, 2)``."""
    dist = jnp.sqrt(r @ r)
    n = r / dist
    alpha, beta = pair_coefficients(hydro, dist, drag_nu, drag_mu, delta)
    return (alpha * jnp.eye(2) + beta * jnp.outer(n, n)) / dist


def coupling_matrix(
    hydro: str, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
) -> jax.Array:
    """The matrix each model is defined by, shape ``(2N, 2N)``: the resistance ``R`` for
    ``paper``, the mobility ``M = R^-1`` for ``oseen`` and ``rpy``.

    Args:
        hydro: model name, one of :data:`MODELS`.
        positions: sphere centres, shape ``(N, 2)``, units of ``L``.
        drag_radii: dimensionless drag radii ``R_nu``, shape ``(N,)``.
        delta: ``3 R_char / (2 L)``.
    """
    check_model(hydro)
    n = positions.shape[0]
    self_term = self_coefficient(hydro, drag_radii)
    blocks = [[jnp.zeros((2, 2))] * n for _ in range(n)]
    for nu in range(n):
        blocks[nu][nu] = self_term[nu] * jnp.eye(2)
    # Pair by pair, so that no tensor is ever evaluated at r = 0 (whose gradient would be NaN
    # even if masked out afterwards).
    for nu, mu in itertools.combinations(range(n), 2):
        r = positions[mu] - positions[nu]
        block = pair_block(hydro, r, drag_radii[nu], drag_radii[mu], delta)
        blocks[nu][mu], blocks[mu][nu] = block, block.T
    return jnp.block(blocks)


def resistance_matrix(
    hydro: str, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
) -> jax.Array:
    """Resistance matrix ``R`` (shape ``(2N, 2N)``) such that the friction forces are ``F = -R v``.

    Arguments as for :func:`coupling_matrix`; ``oseen`` and ``rpy`` invert their mobility.
    """
    matrix = coupling_matrix(hydro, positions, drag_radii, delta)
    if hydro == "paper":
        return matrix
    return solve_small(matrix, jnp.eye(matrix.shape[0]))
