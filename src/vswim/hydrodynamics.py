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
    "oseen_tensor",
    "pair_mobility",
    "resistance_matrix",
]

MODELS: tuple[str, ...] = ("paper", "oseen", "rpy")


def check_model(hydro: str) -> None:
    """Raise ``ValueError`` unless ``hydro`` names one of :data:`MODELS`."""
    if not isinstance(hydro, str) or hydro not in MODELS:
        raise ValueError(f"hydro must be one of {', '.join(map(repr, MODELS))}, got {hydro!r}")


def oseen_tensor(r: jax.Array) -> jax.Array:
    """``S(r) = (I + n n^T) / |r|`` for a separation ``r`` of shape ``(2,)``; shape ``(2, 2)``."""
    dist = jnp.sqrt(r @ r)
    n = r / dist
    return (jnp.eye(2) + jnp.outer(n, n)) / dist


def pair_mobility(hydro: str, r: jax.Array, a_nu: jax.Array, a_mu: jax.Array, delta: jax.Array):
    """Off-diagonal mobility block ``M_nu,mu``, shape ``(2, 2)``, of ``oseen`` or ``rpy``."""
    if hydro == "oseen":
        return 0.5 * delta * oseen_tensor(r)
    if hydro == "rpy":
        r2 = r @ r
        dist = jnp.sqrt(r2)
        n = r / dist
        s2 = (a_nu**2 + a_mu**2) / r2
        return 0.5 * delta * ((1.0 + s2 / 3.0) * jnp.eye(2) + (1.0 - s2) * jnp.outer(n, n)) / dist
    raise ValueError(f"pair_mobility has no model {hydro!r}; use one of 'oseen', 'rpy'")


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
    radii = (2.0 * delta / 3.0) * drag_radii
    self_term = drag_radii if hydro == "paper" else 1.0 / drag_radii
    blocks = [[jnp.zeros((2, 2))] * n for _ in range(n)]
    for nu in range(n):
        blocks[nu][nu] = self_term[nu] * jnp.eye(2)
    # Pair by pair, so that no tensor is ever evaluated at r = 0 (whose gradient would be NaN
    # even if masked out afterwards).
    for nu, mu in itertools.combinations(range(n), 2):
        r = positions[mu] - positions[nu]
        if hydro == "paper":
            block = -delta * drag_radii[nu] * drag_radii[mu] * oseen_tensor(r)
        else:
            block = pair_mobility(hydro, r, radii[nu], radii[mu], delta)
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
