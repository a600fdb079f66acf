"""Small dense linear algebra written out element by element.

The systems of the dynamics are tiny (6 x 6 mobilities, 3 x 3 rigid-body balances) and solved
once per time sample, so a batched LAPACK call per sample is mostly overhead on the CPU. Gaussian
elimination unrolled into a fixed sequence of elementwise operations is fused by XLA across the
whole batch. No pivoting is needed: the matrices have dominant positive diagonals (the
self-mobility ``1 / R_nu`` or self-resistance ``R_nu`` of each sphere against couplings of order
``delta``, and ``T^T R T``), so no leading minor vanishes; they need not be positive definite
(the paper's first-order resistance is not, for large ``delta``).
"""

from __future__ import annotations

import jax

__all__ = ["smallest_pivot", "solve_small"]


def solve_small(m: jax.Array, b: jax.Array) -> jax.Array:
    """Solve ``m x = b`` for ``m`` of shape ``(n, n)`` and ``b`` of shape ``(n, k)``."""
    n = m.shape[-1]
    rows = [m[i] for i in range(n)]
    rhs = [b[i] for i in range(n)]
    for j in range(n):  # eliminate column j below the diagonal
        for i in range(j + 1, n):
            factor = rows[i][j] / rows[j][j]
            rows[i] = rows[i] - factor * rows[j]
            rhs[i] = rhs[i] - factor * rhs[j]
    x: list[jax.Array] = [rhs[0]] * n
    for i in reversed(range(n)):
        s = rhs[i]
        for k in range(i + 1, n):
            s = s - rows[i][k] * x[k]
        x[i] = s / rows[i][i]
    return jax.numpy.stack(x)


def smallest_pivot(m: jax.Array) -> jax.Array:
    """The smallest pivot of the unpivoted elimination of a symmetric ``m`` (``(n, n)``).

    By Sylvester's criterion all pivots (ratios of successive leading minors) are positive
    exactly when ``m`` is positive definite, so the sign of the result decides definiteness.
    """
    n = m.shape[-1]
    rows = [m[i] for i in range(n)]
    pivots = []
    for j in range(n):
        pivots.append(rows[j][j])
        for i in range(j + 1, n):
            rows[i] = rows[i] - (rows[i][j] / rows[j][j]) * rows[j]
    return jax.numpy.min(jax.numpy.stack(pivots))
