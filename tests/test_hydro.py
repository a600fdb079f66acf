"""Hydrodynamic models: printed resistance, Oseen and RPY mobilities, their limits."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import vswim
from vswim._pytree import pytree_dataclass
from vswim.hydro import MODELS, Model, get

POSITIONS = np.array([[0.0, 0.0], [0.4, 0.9], [0.5, -0.8]])
RADII = np.array([1.4, 0.7, 0.9])  # drag radii R_nu, summing to 3


def _pair_tensor(r):
    """(delta_ik + n_i n_k) / |r| written out component by component."""
    d = np.hypot(r[0], r[1])
    n = r / d
    return np.array([[1 + n[0] * n[0], n[0] * n[1]], [n[1] * n[0], 1 + n[1] * n[1]]]) / d


def _blocks(diag, offdiag):
    m = np.zeros((6, 6))
    for nu in range(3):
        m[2 * nu : 2 * nu + 2, 2 * nu : 2 * nu + 2] = diag[nu] * np.eye(2)
    for nu, mu in itertools.permutations(range(3), 2):
        m[2 * nu : 2 * nu + 2, 2 * mu : 2 * mu + 2] = offdiag(nu, mu)
    return m


def test_paper_is_printed_eq_forces_stokes():
    delta = 0.03
    expected = _blocks(
        RADII,
        lambda nu, mu: -delta * RADII[nu] * RADII[mu] * _pair_tensor(POSITIONS[mu] - POSITIONS[nu]),
    )
    got = get("paper").resistance_matrix(
        jnp.asarray(POSITIONS), jnp.asarray(RADII), jnp.asarray(delta)
    )
    np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-16)


def test_oseen_mobility_is_point_force_flow_in_these_units():
    # Dimensional Oseen: u = (8 pi eta r)^-1 (I + n n) f; self: u = f / (6 pi eta a).
    eta, r_char, length, omega = 1.3e-3, 2e-6, 5e-5, 30.0
    delta = 3 * r_char / (2 * length)
    force_unit = 6 * np.pi * eta * r_char * length * omega
    velocity_unit = length * omega

    def dimensional_mobility(nu, mu):
        r = (POSITIONS[mu] - POSITIONS[nu]) * length
        d = np.linalg.norm(r)
        return (np.eye(2) + np.outer(r, r) / d**2) / (8 * np.pi * eta * d)

    mobility = _blocks(1 / (6 * np.pi * eta * r_char * RADII), dimensional_mobility)
    expected = np.linalg.inv(mobility * force_unit / velocity_unit)
    got = get("oseen").resistance_matrix(
        jnp.asarray(POSITIONS), jnp.asarray(RADII), jnp.asarray(delta)
    )
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_rpy_equal_spheres_is_rotne_prager_1969():
    # M = (6 pi eta a)^-1 [ (3a/4r)(I + nn) + (a^3/2r^3)(I - 3nn) ] for r >= 2a, equal radii a.
    delta = 0.2
    radii = np.ones(3)
    a = 2 * delta / 3  # physical radius in units of L for R_nu = 1

    def rp(nu, mu):
        """Rotne-Prager mobility times 6 pi eta a: dimensionless, as the self term is 1."""
        r = POSITIONS[mu] - POSITIONS[nu]
        d = np.linalg.norm(r)
        nn = np.outer(r, r) / d**2
        return 3 * a / (4 * d) * (np.eye(2) + nn) + a**3 / (2 * d**3) * (np.eye(2) - 3 * nn)

    expected = np.linalg.inv(_blocks(np.ones(3), rp))
    got = get("rpy").resistance_matrix(
        jnp.asarray(POSITIONS), jnp.asarray(radii), jnp.asarray(delta)
    )
    np.testing.assert_allclose(got, expected, rtol=1e-12)


@pytest.mark.parametrize("hydro", MODELS)
def test_resistance_symmetric_positive_definite(hydro):
    got = np.asarray(get(hydro).resistance_matrix(jnp.asarray(POSITIONS), jnp.asarray(RADII), 0.2))
    np.testing.assert_allclose(got, got.T, atol=1e-14)
    assert np.linalg.eigvalsh(got).min() > 0


def _gap(hydro_a, hydro_b, delta, scale=1.0):
    ra = get(hydro_a).resistance_matrix(jnp.asarray(POSITIONS), jnp.asarray(RADII), delta * scale)
    rb = get(hydro_b).resistance_matrix(jnp.asarray(POSITIONS), jnp.asarray(RADII), delta)
    return float(np.max(np.abs(np.asarray(ra) - np.asarray(rb))))


def test_oseen_is_paper_at_half_coupling_to_first_order():
    # paper with coefficient delta/2 equals the Oseen resistance up to O(delta^2)
    ratios = _gap("paper", "oseen", 1e-2, 0.5) / _gap("paper", "oseen", 1e-3, 0.5)
    assert 90 < ratios < 110


def test_rpy_tends_to_oseen_at_second_order():
    ratio = _gap("rpy", "oseen", 1e-2) / _gap("rpy", "oseen", 1e-3)
    assert (
        900 < ratio < 1100
    )  # the RPY corrections are (a/r)^2 ~ delta^2 times the O(delta) coupling


def test_unknown_model_is_named():
    with pytest.raises(
        ValueError,
        match=r"hydro must be one of 'paper', 'oseen', 'rpy', 'wall', 'blake', got 'lamb'",
    ):
        get("lamb").resistance_matrix(jnp.asarray(POSITIONS), jnp.asarray(RADII), 0.1)


@pytree_dataclass
class ScaledOseen(Model):
    """The Oseen mobility with its coupling multiplied by a parameter: a model whose
    parameter is a pytree leaf (as a wall's height will be)."""

    strength: jax.Array

    name = "scaled_oseen"
    coupling = 0.5
    is_resistance = False

    def self_coefficient(self, drag_radius):
        return 1.0 / drag_radius

    def pair_coefficients(self, dist, drag_nu, drag_mu, delta):
        c = 0.5 * delta * self.strength * jnp.ones_like(dist)
        return c, c


def _drift(strength):
    robot = vswim.VRobot(1.2, 0.3, 1e-3)
    stroke = vswim.harmonic_stroke(np.pi / 2)
    return vswim.simulate(robot, stroke, eps=1e-3, hydro=ScaledOseen(strength), samples=32).drift


def test_a_model_with_a_parameter_is_swept_and_differentiated():
    """At leading order the drift is linear in the coupling (paper eq. V): vmapped over the
    strength it doubles and triples, and its derivative is the ``oseen`` drift; the gradient
    agrees with finite differences."""
    oseen = float(
        vswim.simulate(
            vswim.VRobot(1.2, 0.3, 1e-3), vswim.harmonic_stroke(np.pi / 2), eps=1e-3,
            hydro="oseen", samples=32,
        ).drift
    )  # fmt: skip
    assert float(_drift(1.0)) == oseen
    drifts = np.asarray(jax.jit(jax.vmap(_drift))(jnp.array([1.0, 2.0, 3.0])))
    np.testing.assert_allclose(drifts / oseen, [1.0, 2.0, 3.0], rtol=5e-3)
    np.testing.assert_allclose(float(jax.grad(_drift)(1.0)), oseen, rtol=5e-3)
    check_grads(_drift, (1.0,), order=1, modes=("fwd", "rev"))


def test_models_are_registered_by_name():
    assert get("rpy") is not get("rpy") and isinstance(get("rpy"), vswim.hydro.RPY)
    model = ScaledOseen(2.0)
    assert get(model) is model
    with pytest.raises(TypeError, match="hydro must be one of") as err:
        get(3)
    assert err.value.parameter == "hydro"
