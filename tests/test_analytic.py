"""Closed forms against the paper's own reductions, its published numbers, and quadrature."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
from vswim import analytic


def test_U_at_open_angle_is_paper_eq_V1():
    rho = np.linspace(0.01, 5.0, 50)
    expected = 3 * rho * (4 + rho) / (2 * (1 + 2 * rho) ** 3)  # paper eq. (V1)
    np.testing.assert_allclose(analytic.U(np.pi / 2, rho), expected, rtol=1e-14)


def test_U_symmetric_about_open_angle():
    x = np.linspace(0.05, 1.4, 20)
    for rho in (0.2, 1.0, 3.0):
        np.testing.assert_allclose(
            analytic.U(np.pi / 2 + x, rho), analytic.U(np.pi / 2 - x, rho), rtol=1e-12
        )


def test_max_drift_rho_is_root_of_quadratic_and_value_published():
    rho = analytic.RHO_MAX_DRIFT
    assert rho**2 + 7 * rho - 2 == pytest.approx(0.0, abs=1e-14)
    dU = jax.grad(lambda r: analytic.U(np.pi / 2, r))(rho)
    assert abs(float(dU)) < 1e-12
    assert float(analytic.U(np.pi / 2, rho)) == pytest.approx(0.4735, abs=5e-5)  # docs/model.md §3
    grid = np.linspace(0.01, 3, 3001)
    assert float(jnp.max(analytic.U(np.pi / 2, grid))) <= float(analytic.U(np.pi / 2, rho)) + 1e-15


def test_reverse_swimming_minimum_published():
    Phi, rho = np.meshgrid(np.linspace(0.5, 0.9, 401), np.linspace(1.2, 2.2, 401))
    u = np.asarray(analytic.U(Phi, rho))
    j = np.unravel_index(np.argmin(u), u.shape)
    assert u[j] == pytest.approx(-0.2607, abs=5e-4)  # docs/model.md §3: -0.2607
    assert Phi[j] == pytest.approx(0.69, abs=0.01)
    assert rho[j] == pytest.approx(1.65, abs=0.02)


def test_harmonic_efficiency_maximum_is_0885_at_rho_0154():
    rho = np.linspace(0.05, 0.5, 9001)
    e = np.asarray(analytic.harmonic_efficiency(np.pi / 2, rho, 1.0, 1.0, np.pi / 2))
    j = int(np.argmax(e))
    assert e[j] == pytest.approx(0.885, abs=5e-4)
    assert rho[j] == pytest.approx(0.154, abs=1e-3)
    # The printed eq. P6 is off by a large factor: about 0.01 at the same point.
    printed = np.asarray(analytic.printed_efficiency(np.pi / 2, rho, 1.0, 1.0, np.pi / 2))
    assert 0.005 < printed.max() < 0.02


def _random_stroke(seed, modes=3):
    rng = np.random.default_rng(seed)
    return vswim.FourierStroke(cos=rng.normal(size=(2, modes)), sin=rng.normal(size=(2, modes)))


def _quadrature(stroke, n=4096):
    """Stroke and its derivative on a fine grid, written out with numpy."""
    tau = 2 * np.pi * np.arange(n) / n
    k = np.arange(1, stroke.modes + 1)
    c, s = np.asarray(stroke.cos), np.asarray(stroke.sin)
    q = np.einsum("ik,nk->ni", c, np.cos(np.outer(tau, k))) + np.einsum(
        "ik,nk->ni", s, np.sin(np.outer(tau, k))
    )
    dq = np.einsum("ik,nk->ni", s * k, np.cos(np.outer(tau, k))) - np.einsum(
        "ik,nk->ni", c * k, np.sin(np.outer(tau, k))
    )
    return q, dq


@pytest.mark.parametrize("theta", [0.0, 0.7, np.pi / 2, 2.5])
def test_harmonic_correlation_is_half_sin_theta(theta):
    stroke = vswim.harmonic_stroke(theta, theta1=0.4)
    assert float(analytic.shape_correlation(stroke)) == pytest.approx(
        0.5 * np.sin(theta), abs=1e-15
    )


def test_correlation_and_power_match_quadrature():
    stroke = _random_stroke(0)
    q, dq = _quadrature(stroke)
    corr = np.mean(q[:, 0] * dq[:, 1])
    assert float(analytic.shape_correlation(stroke)) == pytest.approx(corr, rel=1e-12)
    Phi, rho, eps = 1.1, 0.7, 0.01
    density = (
        dq[:, 0] ** 2
        + dq[:, 1] ** 2
        + 2 * rho * (dq[:, 0] * np.sin(Phi) + dq[:, 1] * np.cos(Phi)) ** 2
    )
    p = 6 * eps**2 * rho / (1 + 2 * rho) ** 2 * np.mean(density)
    assert float(analytic.power(Phi, rho, eps, stroke)) == pytest.approx(p, rel=1e-12)


@pytest.mark.parametrize("theta", [0.3, np.pi / 2, 2.0])
def test_general_power_reduces_to_harmonic_W(theta):
    stroke = vswim.harmonic_stroke(theta, theta1=1.1)
    for Phi, rho in ((0.4, 0.2), (1.2, 1.5)):
        assert float(analytic.power(Phi, rho, 0.1, stroke)) == pytest.approx(
            float(analytic.harmonic_power(Phi, rho, 0.1, theta)), rel=1e-13
        )


def test_linear_robot_equal_spheres_is_golestanian_ajdari():
    # V0 = (K/2) d^2 omega sin(theta) with Golestanian & Ajdari's K = 7 a / (12 L^2), so
    # K/2 = 7 a / (24 L^2); with a = (2/3) delta L, d = eps L: V = (7/36) eps^2 delta sin(theta).
    theta, eps, delta = 1.3, 0.01, 0.02
    v = analytic.linear_drift((2.0, 2.0, 2.0), delta, eps, vswim.harmonic_stroke(theta))
    assert float(v) == pytest.approx(7 / 36 * eps**2 * delta * np.sin(theta), rel=1e-14)
    v_paper = analytic.linear_drift((1, 1, 1), delta, eps, vswim.harmonic_stroke(theta), "paper")
    assert float(v_paper) == pytest.approx(2 * float(v), rel=1e-14)


def test_unknown_model_is_named():
    with pytest.raises(
        ValueError,
        match=r"hydro must be one of 'paper', 'oseen', 'rpy', 'wall', 'blake', got 'stokes'",
    ):
        analytic.coupling("stokes")
