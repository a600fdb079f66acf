"""Dense linear algebra for the model matrices: small systems unrolled, large ones by LAPACK.

The systems of the dynamics are solved once per time sample: ``2n x 2n`` mobilities,
``3 x 3`` rigid-body balances, the ``n x n`` axial systems of chains and the normal blocks of a
wall. Up to :data:`UNROLLED_MAX` unknowns, Gaussian elimination written out element by element
is a fixed sequence of elementwise operations that XLA fuses across the whole batch of samples,
which is faster on the CPU than a batched LAPACK call per sample; its program grows as the cube
of the size, so beyond it LAPACK takes over (``jnp.linalg.solve``, LU with partial pivoting,
and a Cholesky factorisation for the definiteness). The crossover was measured with
``benchmarks/crossover.py`` (benchmarks/README.md).

No pivoting is needed in the unrolled elimination: the matrices have dominant positive
diagonals (the self-mobility ``1 / R_nu`` or self-resistance ``R_nu`` of each sphere against
couplings of order ``delta``, and ``T^T R T``), so no leading minor vanishes; they need not be
positive definite (the paper's first-order resistance is not, for large ``delta``).

Every solve is differentiated implicitly (``jax.lax.custom_linear_solve``): the derivative of
``x = m^-1 b`` is one more solve with ``m`` or its transpose, not the derivative of the
elimination's operations, so a gradient's program grows no faster than the solve's.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["UNROLLED_MAX", "smallest_pivot", "solve", "solve_small"]

#: Systems of up to this many unknowns are solved by the unrolled elimination; larger ones by
#: LAPACK (the crossover of ``benchmarks/crossover.py`` on the development machine).
UNROLLED_MAX = 6


def _eliminate(m: jax.Array) -> tuple[list[jax.Array], dict[tuple[int, int], jax.Array]]:
    """The unrolled elimination of ``m`` (``(n, n)``) without pivoting: the rows of ``U`` (the
    entries on and above the diagonal are used) and the multipliers ``L_ij``, ``i > j``, of
    ``m = L U`` with ``L`` unit lower triangular."""
    n = m.shape[-1]
    rows = [m[i] for i in range(n)]
    factors = {}
    for j in range(n):  # eliminate column j below the diagonal
        for i in range(j + 1, n):
            factors[i, j] = rows[i][j] / rows[j][j]
            rows[i] = rows[i] - factors[i, j] * rows[j]
    return rows, factors


def _substitute(
    rows: list[jax.Array], factors: dict[tuple[int, int], jax.Array], b: jax.Array
) -> jax.Array:
    """``x = U^-1 L^-1 b`` from :func:`_eliminate`'s factors (``b`` of shape ``(n, k)``)."""
    n = len(rows)
    rhs = [b[i] for i in range(n)]
    for j in range(n):
        for i in range(j + 1, n):
            rhs[i] = rhs[i] - factors[i, j] * rhs[j]
    x: list[jax.Array] = [rhs[0]] * n
    for i in reversed(range(n)):
        s = rhs[i]
        for k in range(i + 1, n):
            s = s - rows[i][k] * x[k]
        x[i] = s / rows[i][i]
    return jnp.stack(x)


def _substitute_transposed(
    rows: list[jax.Array], factors: dict[tuple[int, int], jax.Array], b: jax.Array
) -> jax.Array:
    """``x = L^-T U^-T b``, the solve with ``m^T = U^T L^T``, from the same factors."""
    n = len(rows)
    y: list[jax.Array] = [b[0]] * n
    for i in range(n):
        s = b[i]
        for k in range(i):
            s = s - rows[k][i] * y[k]
        y[i] = s / rows[i][i]
    x: list[jax.Array] = [y[0]] * n
    for i in reversed(range(n)):
        s = y[i]
        for k in range(i + 1, n):
            s = s - factors[k, i] * x[k]
        x[i] = s
    return jnp.stack(x)


def solve_small(m: jax.Array, b: jax.Array) -> jax.Array:
    """Solve ``m x = b`` for ``m`` of shape ``(n, n)`` and ``b`` of shape ``(n, k)`` by the
    unrolled elimination (differentiated through its operations; :func:`solve` is the
    implicitly differentiated solve to call)."""
    return _substitute(*_eliminate(m), b)


def solve(m: jax.Array, b: jax.Array, *, symmetric: bool = False) -> jax.Array:
    """``x = m^-1 b`` for ``m`` of shape ``(n, n)`` and ``b`` of shape ``(n, k)``.

    Up to :data:`UNROLLED_MAX` unknowns by the unrolled elimination, beyond by LAPACK's LU
    (``jnp.linalg.solve``). Either way ``m`` is factored once and differentiated implicitly:
    a derivative is one more substitution with the same factors (with those of ``m^T``; of
    ``m`` itself where ``symmetric``, which the caller guarantees), not the derivative of the
    elimination's operations.
    """
    if m.shape[-1] > UNROLLED_MAX:
        return jnp.linalg.solve(m, b)
    rows, factors = _eliminate(jax.lax.stop_gradient(m))
    return jax.lax.custom_linear_solve(
        lambda x: m @ x,
        b,
        solve=lambda _, rhs: _substitute(rows, factors, rhs),
        transpose_solve=lambda _, rhs: _substitute_transposed(rows, factors, rhs),
        symmetric=symmetric,
    )


def smallest_pivot(m: jax.Array) -> jax.Array:
    """The smallest pivot of the unpivoted elimination of a symmetric ``m`` (``(n, n)``).

    By Sylvester's criterion all pivots (ratios of successive leading minors) are positive
    exactly when ``m`` is positive definite, so the sign of the result decides definiteness.
    Up to :data:`UNROLLED_MAX` unknowns the elimination is unrolled; beyond, the pivots are
    the squares of the diagonal of the Cholesky factor ``L`` of ``m = L L^T`` (the same
    numbers: ``L_jj^2 = d_j``), and ``-inf`` where the factorisation fails (``m`` not positive
    definite). The result is not differentiated (a sign for checks, not an objective).
    """
    m = jax.lax.stop_gradient(m)
    n = m.shape[-1]
    if n > UNROLLED_MAX:
        diagonal = jnp.diagonal(jnp.linalg.cholesky(m))
        smallest = jnp.min(diagonal) ** 2
        return jnp.where(jnp.all(jnp.isfinite(diagonal)), smallest, -jnp.inf)
    rows, _ = _eliminate(m)
    return jnp.min(jnp.stack([rows[j][j] for j in range(n)]))
