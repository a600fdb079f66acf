"""Fourier strokes: construction, the paper's harmonic stroke, synthesis and its derivative."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
from vswim.stroke import sample_times, synthesise


def test_harmonic_stroke_is_paper_eq_harmonic():
    theta, theta1, eps = 0.8, 0.3, 0.1
    q0 = jnp.array([1.0, 1.2])
    shape = synthesise(q0, vswim.harmonic_stroke(theta, theta1), jnp.asarray(eps), 32)
    tau = np.asarray(shape.tau)
    np.testing.assert_allclose(shape.q[:, 0], 1.0 + eps * np.cos(tau + theta1), atol=1e-15)
    np.testing.assert_allclose(shape.q[:, 1], 1.2 + eps * np.cos(tau + theta1 - theta), atol=1e-15)
    np.testing.assert_allclose(shape.q_rate[:, 0], -eps * np.sin(tau + theta1), atol=1e-15)


def test_rate_is_derivative_of_shape():
    rng = np.random.default_rng(1)
    stroke = vswim.FourierStroke(cos=rng.normal(size=(2, 4)), sin=rng.normal(size=(2, 4)))
    k = np.arange(1, 5)

    def q_of_tau(t):
        return jnp.cos(k * t) @ stroke.cos.T + jnp.sin(k * t) @ stroke.sin.T

    shape = synthesise(jnp.zeros(2), stroke, jnp.asarray(1.0), 16)
    expected = jax.vmap(jax.jacfwd(q_of_tau))(shape.tau)
    np.testing.assert_allclose(shape.q_rate, expected, atol=1e-13)


def test_sample_times_uniform_over_one_period():
    tau = np.asarray(sample_times(8))
    np.testing.assert_allclose(tau, np.arange(8) * np.pi / 4)


def test_time_reversal_runs_the_loop_backwards():
    rng = np.random.default_rng(2)
    stroke = vswim.FourierStroke(cos=rng.normal(size=(2, 3)), sin=rng.normal(size=(2, 3)))
    fwd = synthesise(jnp.zeros(2), stroke, jnp.asarray(1.0), 12)
    bwd = synthesise(jnp.zeros(2), stroke.time_reversed(), jnp.asarray(1.0), 12)
    # q_rev(tau_j) = q(-tau_j) = q(tau_{N-j})
    np.testing.assert_allclose(bwd.q, np.roll(np.asarray(fwd.q)[::-1], 1, axis=0), atol=1e-14)


def test_coefficients_stored_as_float64():
    stroke = vswim.FourierStroke(cos=[[1, 0], [0, 1]], sin=[[0, 0], [1, 0]])
    assert stroke.cos.dtype == jnp.float64 and stroke.modes == 2


@pytest.mark.parametrize(
    ("cos", "sin", "match"),
    [
        (np.ones(3), np.ones(3), r"'cos' must have shape \(m, K\).*got shape \(3,\)"),
        (np.ones((0, 2)), np.ones((0, 2)), r"'cos' must have shape \(m, K\).*\(0, 2\)"),
        (np.ones((2, 0)), np.ones((2, 0)), r"K >= 1"),
        (np.ones((2, 2)), np.ones((2, 3)), r"same shape, got \(2, 2\) and \(2, 3\)"),
        (np.full((2, 1), np.nan), np.ones((2, 1)), r"cos must be finite"),
        ([["a"], ["b"]], np.ones((2, 1)), r"cos must be a real number"),
    ],
)
def test_bad_coefficients_are_named(cos, sin, match):
    with pytest.raises((ValueError, TypeError), match=match):
        vswim.FourierStroke(cos=cos, sin=sin)


def test_stroke_is_a_pytree_that_survives_jit():
    stroke = vswim.harmonic_stroke(1.0)
    leaves = jax.tree_util.tree_leaves(stroke)
    assert len(leaves) == 2
    doubled = jax.jit(lambda s: jax.tree_util.tree_map(lambda x: 2 * x, s))(stroke)
    assert isinstance(doubled, vswim.FourierStroke)
    np.testing.assert_allclose(doubled.cos, 2 * stroke.cos)
