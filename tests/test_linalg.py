"""The solves and the definiteness test against NumPy, on the kinds of matrix the dynamics
produces, unrolled and by LAPACK (below and above :data:`vswim._linalg.UNROLLED_MAX`)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from vswim._linalg import UNROLLED_MAX, smallest_pivot, solve, solve_small


def test_solve_small_matches_lapack_on_a_dominant_6x6():
    rng = np.random.default_rng(0)
    coupling = rng.normal(size=(6, 6))
    m = np.diag(rng.uniform(0.5, 2.0, 6)) + 0.1 * (coupling + coupling.T)
    b = rng.normal(size=(6, 4))
    got = solve_small(jnp.asarray(m), jnp.asarray(b))
    np.testing.assert_allclose(got, np.linalg.solve(m, b), rtol=1e-12, atol=1e-13)


def test_solve_small_needs_no_positive_definiteness():
    # eigenvalues 1 and 1 +- 0.9 sqrt(2): indefinite, but no leading minor vanishes
    m = np.array([[1.0, 0.9, 0.0], [0.9, 1.0, 0.9], [0.0, 0.9, 1.0]])
    assert np.linalg.eigvalsh(m).min() < 0
    b = np.eye(3)
    np.testing.assert_allclose(
        solve_small(jnp.asarray(m), jnp.asarray(b)), np.linalg.inv(m), atol=1e-14
    )


def test_smallest_pivot_is_positive_exactly_for_positive_definite_matrices():
    rng = np.random.default_rng(3)
    seen = set()
    for n in (3, 6):
        for _ in range(50):
            a = rng.normal(size=(n, n))
            m = a @ a.T + rng.uniform(-2.0, 2.0) * np.eye(n)  # definite or not
            want = np.linalg.eigvalsh(m).min() > 0
            assert (float(smallest_pivot(jnp.asarray(m))) > 0) == want
            seen.add(want)
    assert seen == {True, False}


def _pivots(m):
    """The pivots of the unpivoted elimination, in NumPy (an independent reference)."""
    a = np.array(m, dtype=float)
    out = []
    for j in range(a.shape[0]):
        out.append(a[j, j])
        a[j + 1 :] -= np.outer(a[j + 1 :, j] / a[j, j], a[j])
    return np.array(out)


def _dominant(n, seed):
    rng = np.random.default_rng(seed)
    coupling = rng.normal(size=(n, n))
    return np.diag(rng.uniform(0.5, 2.0, n)) + (0.3 / np.sqrt(n)) * (coupling + coupling.T)


@pytest.mark.parametrize("n", [3, UNROLLED_MAX, UNROLLED_MAX + 1, 3 * UNROLLED_MAX])
def test_solve_matches_numpy_on_both_sides_of_the_crossover(n):
    m = _dominant(n, n)
    b = np.random.default_rng(1).normal(size=(n, 4))
    got = solve(jnp.asarray(m), jnp.asarray(b), symmetric=True)
    np.testing.assert_allclose(got, np.linalg.solve(m, b), rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("n", [4, UNROLLED_MAX + 4])
def test_the_gradient_of_a_solve_is_the_adjoint_solve(n):
    # d/dm of c . m^-1 b is -(m^-T c) x^T, d/db is m^-T c: a formula, not the code's own
    # derivative; an unsymmetric m checks that the transposed solve is the transpose's
    rng = np.random.default_rng(n)
    m = _dominant(n, n + 1) + 0.05 * rng.normal(size=(n, n))
    b, c = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    grad_m, grad_b = jax.grad(lambda m, b: jnp.sum(jnp.asarray(c) * solve(m, b)), argnums=(0, 1))(
        jnp.asarray(m), jnp.asarray(b)
    )
    adjoint = np.linalg.solve(m.T, c)
    x = np.linalg.solve(m, b)
    np.testing.assert_allclose(grad_b, adjoint, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(grad_m, -adjoint @ x.T, rtol=1e-11, atol=1e-13)


@pytest.mark.parametrize("n", [UNROLLED_MAX, UNROLLED_MAX + 1, 3 * UNROLLED_MAX])
def test_smallest_pivot_is_the_eliminations_on_both_sides_of_the_crossover(n):
    m = _dominant(n, 7 * n)
    want = _pivots(m).min()
    assert want > 0
    np.testing.assert_allclose(float(smallest_pivot(jnp.asarray(m))), want, rtol=1e-12)
    indefinite = m - (np.linalg.eigvalsh(m)[0] + 0.1) * np.eye(n)
    assert float(smallest_pivot(jnp.asarray(indefinite))) <= 0 < want


def test_smallest_pivot_is_the_same_batched():
    ms = np.stack([_dominant(UNROLLED_MAX + 3, s) for s in range(3)])
    ms[1] -= 5.0 * np.eye(UNROLLED_MAX + 3)  # not definite
    got = np.asarray(jax.vmap(smallest_pivot)(jnp.asarray(ms)))
    assert got[0] > 0 and got[2] > 0 and got[1] <= 0
    np.testing.assert_allclose(
        got[[0, 2]], [_pivots(ms[0]).min(), _pivots(ms[2]).min()], rtol=1e-12
    )
