"""Small dense linear algebra written out element by element.

The systems of the dynamics are tiny (6 x 6 mobilities, 3 x 3 rigid-body balances) and solved
once per time sample, so a batched LAPACK call per sample is mostly overhead on the CPU. An
unrolled Cholesky factorisation is a fixed sequence of elementwise operations that XLA fuses
across the whole batch. The matrices are symmetric positive definite: mobilities and
resistances of non-overlapping spheres, and ``T^T R T`` for a positive definite ``R``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["spd_solve"]


def spd_solve(m: jax.Array, b: jax.Array) -> jax.Array:
    """Solve ``m x = b`` for a symmetric positive definite ``m`` (``(n, n)``), ``b`` ``(n, k)``."""
    n = m.shape[-1]
    chol: list[list[jax.Array]] = [[] for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            s = m[i, j] - sum((chol[i][k] * chol[j][k] for k in range(j)), jnp.zeros_like(m[i, j]))
            chol[i].append(jnp.sqrt(s) if i == j else s / chol[j][j])
    y: list[jax.Array] = []
    for i in range(n):
        s = b[i] - sum((chol[i][k] * y[k] for k in range(i)), jnp.zeros_like(b[i]))
        y.append(s / chol[i][i])
    x: list[jax.Array | None] = [None] * n
    for i in reversed(range(n)):
        s = y[i] - sum((chol[k][i] * x[k] for k in range(i + 1, n)), jnp.zeros_like(y[i]))
        x[i] = s / chol[i][i]
    return jnp.stack(x)
