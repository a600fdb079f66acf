"""The unrolled solver against LAPACK, on the kinds of matrix the dynamics produces."""

import jax.numpy as jnp
import numpy as np

from vswim._linalg import smallest_pivot, solve_small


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
