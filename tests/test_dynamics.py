"""The simulator against the paper's asymptotics, physical invariants, gradients and bad input.

Reference numbers come from closed forms (vswim.analytic, checked in test_analytic against the
paper's reductions and published values), from Golestanian & Ajdari, from symmetry, or from
finite differences; never from the simulator itself.
"""

import functools
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import vswim
from vswim import analytic
from vswim.balance import instantaneous_general, rigid_modes
from vswim.dynamics import _lab_frame
from vswim.robots.linear import collinear_instantaneous
from vswim.robots.v import mirror_instantaneous

SMALL = [  # (Phi, rho, theta): spread over the domain, away from the zeros of U
    (1.2, 0.3, np.pi / 2),
    (np.pi / 2, analytic.RHO_MAX_DRIFT, 1.0),
    (0.7, 1.65, 2.0),
    (2.0, 0.5, 2.5),
]


def _drift_ratio(Phi, rho, theta, eps, delta, hydro="paper"):
    res = vswim.simulate(
        vswim.VRobot(Phi, rho, delta),
        vswim.harmonic_stroke(theta),
        eps=eps,
        hydro=hydro,
        samples=32,
    )
    return res, float(res.drift) / (eps**2 * delta * np.sin(theta) * float(analytic.U(Phi, rho)))


# --- small amplitude: the paper's asymptotic result ------------------------------------------


@pytest.mark.parametrize(("Phi", "rho", "theta"), SMALL)
def test_small_amplitude_drift_and_power_match_paper(Phi, rho, theta):
    res, ratio = _drift_ratio(Phi, rho, theta, 1e-3, 1e-3)
    assert ratio == pytest.approx(1.0, abs=5e-3)
    p = float(analytic.harmonic_power(Phi, rho, 1e-3, theta))
    assert float(res.power) == pytest.approx(p, rel=5e-3)
    # and the error is first order: ten times smaller eps and delta, ten times smaller error
    res_small, ratio_small = _drift_ratio(Phi, rho, theta, 1e-4, 1e-4)
    assert 8.0 < abs(ratio - 1) / abs(ratio_small - 1) < 12.0
    p_err = abs(float(res.power) / p - 1)
    p_err_small = abs(
        float(res_small.power) / float(analytic.harmonic_power(Phi, rho, 1e-4, theta)) - 1
    )
    assert 8.0 < p_err / p_err_small < 12.0


def test_general_stroke_drift_matches_correlation_formula():
    rng = np.random.default_rng(3)
    stroke = vswim.FourierStroke(cos=rng.normal(size=(2, 3)) / 3, sin=rng.normal(size=(2, 3)) / 3)
    Phi, rho, eps, delta = 1.3, 0.4, 1e-3, 1e-3
    res = vswim.simulate(vswim.VRobot(Phi, rho, delta), stroke, eps=eps, samples=64)
    assert float(res.drift) == pytest.approx(
        float(analytic.drift(Phi, rho, delta, eps, stroke)), rel=5e-3
    )
    assert float(res.power) == pytest.approx(float(analytic.power(Phi, rho, eps, stroke)), rel=5e-3)


def test_efficiency_is_sum_of_radii_times_v2_over_p():
    res = vswim.simulate(
        vswim.VRobot(1.0, 0.6, 0.05), vswim.harmonic_stroke(1.2), eps=0.2, samples=32
    )
    assert float(res.efficiency) == pytest.approx(
        3 * float(res.drift) ** 2 / float(res.power), rel=1e-14
    )
    e_small = vswim.simulate(
        vswim.VRobot(np.pi / 2, 0.154, 1e-3), vswim.harmonic_stroke(np.pi / 2), eps=1e-3, samples=32
    ).efficiency
    assert float(e_small) / 1e-12 == pytest.approx(0.885, abs=5e-3)  # docs/model.md §3


# --- hydrodynamic models -----------------------------------------------------------------------


def test_oseen_drift_tends_to_half_paper_drift():
    Phi, rho, theta = 1.2, 0.3, np.pi / 2
    gaps = []
    for delta in (1e-2, 1e-3):
        _, paper = _drift_ratio(Phi, rho, theta, 1e-3, delta, "paper")
        _, oseen = _drift_ratio(Phi, rho, theta, 1e-3, delta, "oseen")
        gaps.append(abs(oseen / paper - 0.5))
    assert gaps[1] < 2e-3
    assert 6.0 < gaps[0] / gaps[1] < 14.0  # first order in delta


def test_rpy_tends_to_oseen_at_second_order():
    rel = []
    for delta in (4e-2, 4e-3):
        robot = vswim.VRobot(1.2, 0.3, delta)
        d = {
            h: float(
                vswim.simulate(
                    robot, vswim.harmonic_stroke(1.0), eps=1e-2, hydro=h, samples=32
                ).drift
            )
            for h in ("oseen", "rpy")
        }
        rel.append(abs(d["rpy"] / d["oseen"] - 1))
    assert 70.0 < rel[0] / rel[1] < 130.0


def test_linear_robot_oseen_is_golestanian_ajdari():
    theta = 1.1
    for eps, delta in ((1e-3, 1e-3), (1e-4, 1e-4)):
        res = vswim.simulate(
            vswim.LinearRobot(delta),
            vswim.harmonic_stroke(theta),
            eps=eps,
            hydro="oseen",
            samples=32,
        )
        ratio = float(res.drift) / (7 / 36 * eps**2 * delta * np.sin(theta))
        assert ratio == pytest.approx(1.0, abs=5e-3 if eps == 1e-3 else 5e-4)


def test_linear_robot_unequal_spheres_match_perturbation_formula():
    robot = vswim.LinearRobot(1e-3, radii=(0.5, 2.0, 1.0))
    stroke = vswim.harmonic_stroke(0.8)
    res = vswim.simulate(robot, stroke, eps=1e-3, hydro="oseen", samples=32)
    v = float(analytic.linear_drift((0.5, 2.0, 1.0), 1e-3, 1e-3, stroke))
    assert float(res.drift) == pytest.approx(v, rel=5e-3)


# --- invariants ----------------------------------------------------------------------------------


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_reciprocal_stroke_gives_no_drift(hydro):
    robot = vswim.VRobot(1.1, 0.7, 0.05)
    res = vswim.simulate(
        robot, vswim.harmonic_stroke(0.0, theta1=0.3), eps=0.3, hydro=hydro, samples=64
    )
    scale = float(jnp.max(jnp.abs(res.body_velocity[:, 0])))
    assert abs(float(res.drift)) < 1e-15 * scale


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_time_reversal_reverses_drift(hydro):
    rng = np.random.default_rng(4)
    stroke = vswim.FourierStroke(cos=rng.normal(size=(2, 2)) / 2, sin=rng.normal(size=(2, 2)) / 2)
    robot = vswim.VRobot(0.9, 1.3, 0.04)
    fwd = vswim.simulate(robot, stroke, eps=0.2, hydro=hydro, samples=64)
    bwd = vswim.simulate(robot, stroke.time_reversed(), eps=0.2, hydro=hydro, samples=64)
    assert float(bwd.drift) == pytest.approx(-float(fwd.drift), rel=1e-12)
    assert float(bwd.power) == pytest.approx(float(fwd.power), rel=1e-12)


def test_mirror_symmetry_about_open_angle():
    x, rho, delta, eps = 0.5, 0.6, 0.05, 0.2
    stroke = vswim.harmonic_stroke(1.0)
    mirrored = vswim.FourierStroke(
        cos=stroke.cos * jnp.array([[1.0], [-1.0]]), sin=stroke.sin * jnp.array([[1.0], [-1.0]])
    )
    for hydro in vswim.MODELS:
        v_minus = vswim.simulate(
            vswim.VRobot(np.pi / 2 - x, rho, delta), stroke, eps=eps, hydro=hydro
        )
        v_plus_m = vswim.simulate(
            vswim.VRobot(np.pi / 2 + x, rho, delta), mirrored, eps=eps, hydro=hydro
        )
        # exact: reflecting x -> -x maps (pi/2 - x, phi~) onto (pi/2 + x, -phi~) swimming backwards
        assert float(v_plus_m.drift) == pytest.approx(-float(v_minus.drift), rel=1e-12)
    # the paper's V(pi/2 + x) = V(pi/2 - x) holds at leading order in eps
    gaps = []
    for eps in (1e-2, 1e-3):
        v = [
            vswim.simulate(vswim.VRobot(np.pi / 2 + s * x, rho, 1e-3), stroke, eps=eps).drift
            for s in (1, -1)
        ]
        gaps.append(abs(float(v[0] / v[1]) - 1))
    assert gaps[1] < 1e-4 and 50 < gaps[0] / gaps[1] < 200


@pytest.mark.parametrize("hydro", vswim.MODELS)
@pytest.mark.parametrize(
    "robot", [vswim.VRobot(0.8, 1.4, 0.08), vswim.LinearRobot(0.08, (1, 2, 0.5))]
)
def test_force_and_torque_free_and_power_balance(robot, hydro):
    rng = np.random.default_rng(5)
    stroke = vswim.FourierStroke(cos=rng.normal(size=(2, 2)) / 2, sin=rng.normal(size=(2, 2)) / 2)
    res = vswim.simulate(robot, stroke, eps=0.2, hydro=hydro, samples=48)
    forces = np.asarray(res.forces)
    b = np.asarray(jax.vmap(robot.body_positions)(res.shape))
    scale = np.abs(forces).max()
    np.testing.assert_allclose(forces.sum(axis=1), 0.0, atol=1e-14 * scale)
    torque = np.sum(b[..., 0] * forces[..., 1] - b[..., 1] * forces[..., 0], axis=1)
    np.testing.assert_allclose(torque, 0.0, atol=1e-14 * scale)
    # the arms' power equals multipliers times shape rates, and is never negative
    arms = np.sum(np.asarray(res.multipliers) * np.asarray(res.shape_rate), axis=1)
    np.testing.assert_allclose(res.instantaneous_power, arms, rtol=1e-12, atol=1e-16)
    assert np.all(np.asarray(res.instantaneous_power) >= 0) and float(res.power) > 0
    # symmetric robots neither turn nor drift sideways
    np.testing.assert_allclose(res.body_velocity[:, 1:], 0.0, atol=1e-15)


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_v_robot_closed_form_equals_general_solve(hydro):
    # the mirror-reduced closed form against the full 6 x 6 solve, values and gradients, over
    # wide shapes (open and closed V, phi beyond pi / 2, a fast and a slow arm)
    rng = np.random.default_rng(11)
    n = 8
    robots = vswim.VRobot(
        rng.uniform(0.3, 2.8, n), rng.uniform(0.1, 3.0, n), rng.uniform(0.01, 0.3, n)
    )
    q = jnp.stack([rng.uniform(0.6, 1.4, n), rng.uniform(0.3, 2.8, n)], axis=1)
    dq = jnp.asarray(rng.normal(size=(n, 2)))

    _assert_same_solution(*_solutions(robots, q, dq, hydro, mirror_instantaneous))


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_linear_robot_axial_solve_equals_general_solve(hydro):
    rng = np.random.default_rng(12)
    n = 6
    robots = jax.vmap(vswim.LinearRobot)(rng.uniform(0.01, 0.3, n), rng.uniform(0.5, 2.0, (n, 3)))
    q = jnp.asarray(rng.uniform(0.6, 1.4, (n, 2)))
    dq = jnp.asarray(rng.normal(size=(n, 2)))

    _assert_same_solution(*_solutions(robots, q, dq, hydro, collinear_instantaneous))


@functools.partial(jax.jit, static_argnums=(3, 4))
def _solutions(robots, q, dq, hydro, fast_solve):
    """Instants and their gradients by ``fast_solve`` and by the general solve, vmapped."""

    def one(solve):
        inst = jax.vmap(lambda r, a, b: solve(r, a, b, hydro))(robots, q, dq)
        grads = jax.vmap(jax.grad(_drift_plus_power, (0, 1, 2)), (0, 0, 0, None, None))(
            robots, q, dq, solve, hydro
        )
        return inst, grads

    return one(fast_solve), one(instantaneous_general)


def _assert_same_solution(fast, full):
    """Every field equal to rounding, except the definiteness margin, tested against the
    eigenvalues above: the closed forms restrict the matrix to the robot's motions, the
    general solve does not, and a different elimination has different pivots."""
    for (path, want), got in zip(
        jax.tree_util.tree_leaves_with_path(full), jax.tree.leaves(fast), strict=True
    ):
        want, got = np.asarray(want), np.asarray(got)
        if "definiteness" in str(path):
            continue
        np.testing.assert_allclose(
            got, want, rtol=0, atol=1e-12 * (1 + np.abs(want).max()), err_msg=str(path)
        )


def _drift_plus_power(robot, q, dq, solve, hydro):
    inst = solve(robot, q, dq, hydro)
    return inst.body_velocity[0] + inst.power


def test_multipliers_match_first_order_tension_and_bending_moment():
    # zeroth order in delta: F_nu = -R_nu v_nu with X~ = -(2 R1 / 3) xi~, so
    # F+ = -(2 R0 R1 / 3) xi_t and F- = -2 R1 y_t; then f = -(F+ cos phi + F- sin phi),
    # g / l = F+ sin phi - F- cos phi (from lambda = F+, sigma = F-, paper eqs. eqns-main-final).
    Phi, rho, eps = 1.1, 0.4, 1e-4
    robot = vswim.VRobot(Phi, rho, 1e-6)
    res = vswim.simulate(robot, vswim.harmonic_stroke(0.9), eps=eps, samples=32)
    r0, r1, _ = np.asarray(robot.drag_radii())
    l, phi = np.asarray(res.shape).T
    dl, dphi = np.asarray(res.shape_rate).T
    xi_t = dl * np.cos(phi) - l * np.sin(phi) * dphi
    y_t = dl * np.sin(phi) + l * np.cos(phi) * dphi
    f_plus, f_minus = -2 * r0 * r1 / 3 * xi_t, -2 * r1 * y_t
    f = -(f_plus * np.cos(phi) + f_minus * np.sin(phi))
    g = l * (f_plus * np.sin(phi) - f_minus * np.cos(phi))
    np.testing.assert_allclose(res.multipliers[:, 0], f, rtol=1e-3, atol=1e-3 * np.abs(f).max())
    np.testing.assert_allclose(res.multipliers[:, 1], g, rtol=1e-3, atol=1e-3 * np.abs(g).max())


def test_trajectory_integrates_velocity_and_starts_at_the_shape():
    robot = vswim.VRobot(1.0, 0.5, 0.05)
    stroke = vswim.harmonic_stroke(1.3)
    coarse = vswim.simulate(robot, stroke, eps=0.2, hydro="rpy", samples=32)
    fine = vswim.simulate(robot, stroke, eps=0.2, hydro="rpy", samples=2048)
    # trapezoidal cumulative integral of the fine velocity: independent of the spectral path
    u = np.asarray(fine.body_velocity[:, 0])
    u = np.append(u, u[0])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (u[1:] + u[:-1]) * (2 * np.pi / 2048))])
    np.testing.assert_allclose(coarse.positions[:, 0, 0], x[:-1:64], atol=1e-6 * np.abs(x).max())
    np.testing.assert_allclose(
        coarse.displacement, [2 * np.pi * float(coarse.drift), 0.0], atol=1e-15
    )
    b0 = robot.body_positions(coarse.shape[0])
    np.testing.assert_allclose(coarse.positions[0], b0, atol=1e-15)
    np.testing.assert_allclose(coarse.heading, 0.0, atol=1e-15)


def test_lab_frame_of_a_turning_body_is_a_circle_arc():
    # constant body velocity u along x and turning rate w: origin on a circle of radius u / w
    n, u, w = 32, 0.7, 0.37
    tau = jnp.asarray(2 * np.pi * np.arange(n) / n)
    body = jnp.stack([jnp.full(n, u), jnp.zeros(n), jnp.full(n, w)], axis=1)
    b = jnp.zeros((n, 1, 2))
    heading, positions, displacement, rotation = _lab_frame(b, body, tau)
    t = np.asarray(tau)
    np.testing.assert_allclose(heading, w * t, atol=1e-13)
    np.testing.assert_allclose(positions[:, 0, 0], u / w * np.sin(w * t), atol=1e-13)
    np.testing.assert_allclose(positions[:, 0, 1], u / w * (1 - np.cos(w * t)), atol=1e-13)
    np.testing.assert_allclose(
        displacement,
        [u / w * np.sin(2 * np.pi * w), u / w * (1 - np.cos(2 * np.pi * w))],
        atol=1e-13,
    )
    assert float(rotation) == pytest.approx(2 * np.pi * w)


def test_period_mean_converges_spectrally():
    robot = vswim.VRobot(1.0, 0.5, 0.1)
    stroke = vswim.harmonic_stroke(1.3)
    exact = float(vswim.simulate(robot, stroke, eps=0.3, hydro="rpy", samples=256).drift)
    errors = [
        abs(float(vswim.simulate(robot, stroke, eps=0.3, hydro="rpy", samples=n).drift) / exact - 1)
        for n in (8, 16, 32)
    ]
    # each doubling of N at least squares the error's smallness: geometric, not algebraic decay
    assert errors[0] < 1e-2 and errors[1] < errors[0] ** 1.5 and errors[2] < 1e-13


# --- transformations and gradients ------------------------------------------------------------


def test_vmap_over_robots_and_strokes_equals_loop():
    phis = jnp.array([0.7, 1.2, 2.0])
    rhos = jnp.array([0.3, 1.0, 2.0])
    thetas = jnp.array([0.5, 1.5, 2.5])

    def drift(Phi, rho, theta):
        return vswim.simulate(
            vswim.VRobot(Phi, rho, 0.05),
            vswim.harmonic_stroke(theta),
            eps=0.2,
            hydro="rpy",
            samples=32,
        ).drift

    batched = jax.jit(jax.vmap(drift))(phis, rhos, thetas)
    loop = [float(drift(p, r, t)) for p, r, t in zip(phis, rhos, thetas, strict=True)]
    np.testing.assert_allclose(batched, loop, rtol=1e-13)
    robots = jax.vmap(lambda p, r: vswim.VRobot(p, r, 0.05))(phis, rhos)
    strokes = jax.vmap(vswim.harmonic_stroke)(thetas)
    direct = jax.vmap(lambda r, s: vswim.simulate(r, s, eps=0.2, hydro="rpy", samples=32).drift)(
        robots, strokes
    )
    np.testing.assert_allclose(direct, loop, rtol=1e-13)


def _outputs(res):
    return jnp.stack([res.drift, res.power, res.efficiency, res.efficiency_pull])


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_gradients_v_robot_every_float_input(hydro):
    rng = np.random.default_rng(6)
    c, s = rng.normal(size=(2, 2)) / 2, rng.normal(size=(2, 2)) / 2

    @jax.jit
    def f(Phi, rho, delta, eps, cos, sin):
        robot = vswim.VRobot(Phi, rho, delta)
        return _outputs(
            vswim.simulate(robot, vswim.FourierStroke(cos, sin), eps=eps, hydro=hydro, samples=16)
        )

    check_grads(f, (1.1, 0.6, 0.08, 0.15, c, s), order=1, modes=("fwd", "rev"))


def test_gradients_linear_robot_radii_and_eps():
    @jax.jit
    def f(delta, radii, eps, theta):
        robot = vswim.LinearRobot(delta, radii)
        return _outputs(
            vswim.simulate(robot, vswim.harmonic_stroke(theta), eps=eps, hydro="rpy", samples=16)
        )

    check_grads(f, (0.08, jnp.array([1.0, 1.5, 0.7]), 0.15, 1.0), order=1, modes=("fwd", "rev"))


@pytest.mark.slow
@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_second_order_gradients(hydro):
    @jax.jit
    def f(Phi, rho, delta, eps, theta):
        robot = vswim.VRobot(Phi, rho, delta)
        return _outputs(
            vswim.simulate(robot, vswim.harmonic_stroke(theta), eps=eps, hydro=hydro, samples=16)
        )

    check_grads(f, (1.1, 0.6, 0.08, 0.15, 1.0), order=2, modes=("fwd", "rev"))


def test_gradient_of_drift_in_theta_is_analytic_at_small_amplitude():
    # dV/dtheta = eps^2 delta U cos(theta) from eq. VV; a derivative the simulator never saw
    Phi, rho, eps, delta, theta = 1.2, 0.3, 1e-3, 1e-3, 0.6
    g = jax.grad(
        lambda t: (
            vswim.simulate(
                vswim.VRobot(Phi, rho, delta), vswim.harmonic_stroke(t), eps=eps, samples=32
            ).drift
        )
    )(theta)
    expected = eps**2 * delta * float(analytic.U(Phi, rho)) * np.cos(theta)
    assert float(g) == pytest.approx(expected, rel=5e-3)


# --- bad input ---------------------------------------------------------------------------------


ROBOT = vswim.VRobot(1.2, 0.3, 0.05)
STROKE = vswim.harmonic_stroke(1.0)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"eps": -0.1}, ValueError, r"eps must lie in \[0, inf\), got -0.1"),
        ({"eps": float("nan")}, ValueError, r"eps must be finite"),
        ({"eps": [0.1, 0.2]}, ValueError, r"eps must be a scalar"),
        (
            {"hydro": "stokeslet"},
            ValueError,
            r"hydro must be one of 'paper', 'oseen', 'rpy', 'wall', 'blake', got 'stokeslet'",
        ),
        ({"samples": 2}, ValueError, r"samples must be at least 2 K \+ 1 = 3"),
        ({"samples": 32.0}, TypeError, r"samples must be an integer"),
        ({"stroke": "harmonic"}, TypeError, r"stroke must be a FourierStroke"),
        ({"robot": (1.2, 0.3)}, TypeError, r"robot must be a vswim.robots.Robot"),
        (
            {"robot": vswim.VRobot([1.0, 1.2], 0.3, 0.05)},
            ValueError,
            r"robot.Phi must be a single value, got shape \(2,\); .* jax.vmap",
        ),
    ],
)
def test_bad_simulate_arguments_are_named(kwargs, error, match):
    args = {"robot": ROBOT, "stroke": STROKE, "eps": 0.1, "hydro": "paper", "samples": 16} | kwargs
    with pytest.raises(error, match=match):
        vswim.simulate(args.pop("robot"), args.pop("stroke"), **args)


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_overlapping_spheres_are_refused(hydro):
    # nearly closed V: sphere surfaces 1 and 2 meet when 2 l sin(phi) = 2 a1
    robot = vswim.VRobot(0.05, 1.0, 0.1)  # a1 = 2 delta / 3 = 0.067 > l sin(Phi) = 0.05
    with pytest.raises(vswim.StrokeInfeasibleError, match=r"spheres overlap .* at tau = "):
        vswim.simulate(robot, STROKE, eps=0.01, hydro=hydro, samples=16)
    # fine at rest, but the stroke closes the angle through phi = Phi - eps
    robot = vswim.VRobot(0.3, 1.0, 0.1)
    vswim.simulate(robot, STROKE, eps=0.1, hydro=hydro, samples=16)
    with pytest.raises(vswim.StrokeInfeasibleError, match=r"spheres overlap"):
        vswim.simulate(robot, STROKE, eps=0.25, hydro=hydro, samples=16)


def test_zero_amplitude_stroke_neither_swims_nor_spends():
    res = vswim.simulate(ROBOT, STROKE, eps=0.0, samples=16)
    assert float(res.drift) == 0.0 and float(res.power) == 0.0 and float(res.efficiency) == 0.0
    assert float(res.efficiency_pull) == 0.0 and float(res.pull_drag) > 0.0
    for name in ("efficiency", "efficiency_pull"):
        g = jax.grad(
            lambda e, n=name: getattr(vswim.simulate(ROBOT, STROKE, eps=e, samples=16), n)
        )(0.0)
        assert np.isfinite(float(g))


def test_non_positive_arm_is_refused():
    with pytest.raises(
        vswim.StrokeInfeasibleError, match=r"arm 0 non-positive \(length -0.2\) at tau = 3.142"
    ):
        vswim.simulate(vswim.LinearRobot(0.01), STROKE, eps=1.2, samples=16)


def test_drag_is_the_rigid_translation_resistance():
    # paper model: dragging the frozen V along x at unit speed takes
    # R0 + 2 R1 - 2 delta [2 R0 R1 (1 + cos^2 phi) / l + R1^2 / (2 l sin phi)]
    robot = vswim.VRobot(0.9, 0.7, 0.05)
    res = vswim.simulate(robot, vswim.harmonic_stroke(1.0), eps=0.2, samples=16)
    r0, r1 = 3 / (1 + 2 * 0.7), 3 * 0.7 / (1 + 2 * 0.7)
    l, phi = np.asarray(res.shape).T
    want = (
        r0
        + 2 * r1
        - 2 * 0.05 * (2 * r0 * r1 * (1 + np.cos(phi) ** 2) / l + r1**2 / (2 * l * np.sin(phi)))
    )
    np.testing.assert_allclose(res.drag, want, rtol=1e-13)
    # and for the linear robot (general solve) under oseen it is the sum of the
    # resistances of a rigid rod: positive and below sum R = 3
    lin = vswim.simulate(vswim.LinearRobot(0.1), STROKE, eps=0.2, hydro="oseen", samples=16)
    assert np.all((np.asarray(lin.drag) > 0) & (np.asarray(lin.drag) < 3))


# --- Lighthill's efficiency against the pulled rigid robot -------------------------------------


def _chain_pull_drag(hydro, delta):
    """``D`` of the rigid chain of three equal spheres (centres 0, L, 2L) pulled along its axis,
    in units of ``6 pi eta a`` (= ``6 pi eta R_char``: the drag radii are 1), derived by hand.

    Sphere radius ``a = (2 delta / 3) L``. Along the line the pair mobility is the ``xx`` entry
    of the Oseen tensor, ``1 / (4 pi eta r)``, that is ``3 a / (2 r)`` self mobilities
    ``1 / (6 pi eta a)``; Rotne-Prager-Yamakawa for equal spheres adds ``(a^2 / 3) Laplacian``,
    giving ``(1 / (4 pi eta r)) (1 - 2 a^2 / (3 r^2))``, that is ``3 a / (2 r) - a^3 / r^3``.
    Forces ``f = M^-1 1`` pull every sphere at unit speed; ``D = 1 . M^-1 1``. The paper's
    first-order resistance couples the axial forces by ``-delta R_nu R_mu 2 / r`` instead, so
    ``D = 3 - delta (2 + 2 + 2 / 2) 2 = 3 - 10 delta`` exactly.
    """
    if hydro == "paper":
        return 3.0 - 10.0 * delta, 3.0 - 10.0 * delta
    a = 2.0 * delta / 3.0
    c = {"oseen": lambda r: 1.5 * a / r, "rpy": lambda r: 1.5 * a / r - a**3 / r**3}[hydro]
    c1, c2 = c(1.0), c(2.0)
    mobility = np.array([[1.0, c1, c2], [c1, 1.0, c1], [c2, c1, 1.0]])
    by_inverse = float(np.linalg.inv(mobility).sum())
    # by the mirror symmetry f = (x, y, x): x (1 + c2) + c1 y = 1, 2 c1 x + y = 1
    by_hand = 1.0 + 2.0 * (1.0 - c1) ** 2 / (1.0 + c2 - 2.0 * c1**2)
    return by_inverse, by_hand


@pytest.mark.parametrize("hydro", ["oseen", "rpy", "paper"])
def test_pull_efficiency_of_the_chain_is_its_rigid_drag_over_the_sum_of_radii(hydro):
    delta = 0.1
    by_inverse, by_hand = _chain_pull_drag(hydro, delta)
    assert by_inverse == pytest.approx(by_hand, rel=1e-14)
    # oseen at delta = 0.1: c1 = 0.1, c2 = 0.05, D = 1 + 2 (0.9)^2 / 1.03 = 2.57281553...
    if hydro == "oseen":
        assert by_hand == pytest.approx(1.0 + 1.62 / 1.03, rel=1e-15)
    robot = vswim.LinearRobot(delta)
    res = vswim.simulate(robot, vswim.harmonic_stroke(1.1), eps=0.2, hydro=hydro, samples=32)
    assert float(res.pull_drag) == pytest.approx(by_hand, rel=1e-13)
    assert float(vswim.dynamics.pull_drag(robot, hydro)) == pytest.approx(by_hand, rel=1e-13)
    # the ratio holds exactly, at any amplitude
    ratio = float(res.efficiency_pull) / float(res.efficiency)
    assert ratio == pytest.approx(by_hand / 3.0, rel=1e-13)
    assert float(res.efficiency_pull) == pytest.approx(
        by_hand * float(res.drift) ** 2 / float(res.power), rel=1e-13
    )
    # the interactions lower the rigid chain's drag: E_pull < E (doubly so under paper's
    # coupling delta, twice the physical delta / 2)
    assert ratio < 1.0


def test_pull_drag_of_the_v_robot_under_paper_is_the_first_order_sum():
    # as the drag test above, frozen at the mean shape l = 1, phi = Phi
    Phi, rho, delta = 0.9, 0.7, 0.05
    r0, r1 = 3 / (1 + 2 * rho), 3 * rho / (1 + 2 * rho)
    want = (
        r0 + 2 * r1 - 2 * delta * (2 * r0 * r1 * (1 + np.cos(Phi) ** 2) + r1**2 / (2 * np.sin(Phi)))
    )
    res = vswim.simulate(vswim.VRobot(Phi, rho, delta), STROKE, eps=0.2, samples=16)
    assert float(res.pull_drag) == pytest.approx(want, rel=1e-13)
    assert float(res.efficiency_pull) / float(res.efficiency) == pytest.approx(want / 3, rel=1e-13)


def test_pull_efficiency_tends_to_the_efficiency_as_delta_vanishes():
    # To first order the Oseen resistance couples the spheres by -(delta / 2) R_nu R_mu S, so
    # D = 3 - delta [2 R0 R1 (1 + cos^2 Phi) + R1^2 / (2 sin Phi)] + O(delta^2) for the V at
    # l = 1 (pairs (0, 1), (0, 2) at distance 1, pair (1, 2) at 2 sin Phi across x):
    # 1 - E_pull / E = 1 - D / 3 -> delta k with k below.
    Phi, rho = 1.2, 0.3
    r0, r1 = 3 / (1 + 2 * rho), 3 * rho / (1 + 2 * rho)
    k = (2 * r0 * r1 * (1 + np.cos(Phi) ** 2) + r1**2 / (2 * np.sin(Phi))) / 3
    errors = []
    for delta in (1e-2, 1e-3, 1e-4):
        res = vswim.simulate(
            vswim.VRobot(Phi, rho, delta), STROKE, eps=1e-2, hydro="oseen", samples=32
        )
        gap = 1.0 - float(res.efficiency_pull) / float(res.efficiency)
        assert 0.0 < gap < 1.2 * k * delta
        errors.append(abs(gap / delta - k))
    assert errors[2] < 1e-3 * k
    assert 8.0 < errors[0] / errors[1] < 12.0 and 8.0 < errors[1] / errors[2] < 12.0


def _rigid_resistance(robot, hydro):
    """``T^T R T`` at the mean shape, ``(3, 3)``: force, force and torque of the rigid modes."""
    model = vswim.hydro.get(hydro)
    b = robot.body_positions(robot.reference_shape())
    matrix, _ = model.held_matrix(b, robot.drag_radii(), robot.delta)
    modes = rigid_modes(b)
    return np.asarray(modes.T @ model.apply(matrix, modes))


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_pulled_without_rotation_or_free_agree_for_robots_symmetric_about_x(hydro):
    # D holds the heading; pulled by a force alone the body could also drift sideways and turn,
    # taking 1 / [(T^T R T)^-1]_xx. Mirror symmetry about x decouples U_x from U_y and Omega.
    for robot in (vswim.VRobot(1.0, 0.6, 0.1), vswim.LinearRobot(0.1, [1.0, 2.0, 0.5])):
        k = _rigid_resistance(robot, hydro)
        d = float(vswim.dynamics.pull_drag(robot, hydro))
        assert d == pytest.approx(k[0, 0], rel=1e-13)
        assert d == pytest.approx(1.0 / np.linalg.inv(k)[0, 0], rel=1e-12)
    # a steering V with unequal arms is not symmetric: the free body takes less force
    robot = vswim.SteeringVRobot(1.0, [1.0, 0.5, 1.5], 0.1)
    k = _rigid_resistance(robot, hydro)
    d = float(vswim.dynamics.pull_drag(robot, hydro))
    assert d == pytest.approx(k[0, 0], rel=1e-13)
    assert 1.0 / np.linalg.inv(k)[0, 0] < 0.95 * d


def test_gradient_of_pull_efficiency_matches_central_differences():
    rng = np.random.default_rng(11)
    cos, sin = rng.normal(size=(2, 2)) / 2, rng.normal(size=(2, 2)) / 2

    @jax.jit
    def e_pull(cos, sin, rho):
        robot = vswim.VRobot(1.1, rho, 0.08)
        stroke = vswim.FourierStroke(cos, sin)
        return vswim.simulate(robot, stroke, eps=0.15, hydro="rpy", samples=16).efficiency_pull

    grads = jax.grad(e_pull, argnums=(0, 1, 2))(cos, sin, 0.6)
    h = 1e-5
    for i, x in enumerate((cos, sin)):
        for index in np.ndindex(x.shape):
            step = np.zeros_like(x)
            step[index] = h
            args_plus, args_minus = [cos, sin, 0.6], [cos, sin, 0.6]
            args_plus[i], args_minus[i] = x + step, x - step
            fd = (float(e_pull(*args_plus)) - float(e_pull(*args_minus))) / (2 * h)
            assert float(grads[i][index]) == pytest.approx(fd, rel=1e-6, abs=1e-12)
    fd = (float(e_pull(cos, sin, 0.6 + h)) - float(e_pull(cos, sin, 0.6 - h))) / (2 * h)
    assert float(grads[2]) == pytest.approx(fd, rel=1e-6)
    # and vmap over the geometry is the loop
    rhos = jnp.array([0.3, 0.6, 1.5])
    batched = jax.vmap(lambda r: e_pull(cos, sin, r))(rhos)
    np.testing.assert_allclose(batched, [float(e_pull(cos, sin, r)) for r in rhos], rtol=1e-12)


# the symmetric motions of the V-robot (v_0 = (a, 0), v_1 = (b, c), v_2 = (b, -c)) and the
# axial ones of the linear robot, as columns over the 6 sphere-velocity components
V_SYMMETRIC = np.array([[1, 0, 0, 0, 0, 0], [0, 0, 1, 0, 1, 0], [0, 0, 0, 1, 0, -1]]).T
AXIAL = np.eye(6)[:, 0::2]


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_definiteness_has_the_sign_of_the_restricted_model_matrix_smallest_eigenvalue(hydro):
    # over random shapes, many with spheres close enough to break the paper and oseen models
    rng = np.random.default_rng(13)
    cases = []
    for _ in range(40):
        robot = vswim.VRobot(rng.uniform(0.05, 3.0), rng.uniform(0.1, 3.0), rng.uniform(0.01, 0.5))
        cases.append((robot, [rng.uniform(0.5, 1.5), rng.uniform(0.05, 3.0)], V_SYMMETRIC))
        delta, radii = rng.uniform(0.05, 0.9), rng.uniform(0.3, 3.0, 3)
        # no closer than touching at rest (the constructor refuses overlapping spheres there):
        # a_i + a_{i+1} = (2 delta / 3) (R_i + R_{i+1}) <= 0.99 L with R normalised to mean 1
        pair = np.max(radii[:-1] + radii[1:]) * 3.0 / np.sum(radii)
        delta = min(delta, 0.99 * 1.5 / pair)
        cases.append((vswim.LinearRobot(delta, radii), rng.uniform(0.2, 1.5, 2), AXIAL))
    signs = []
    for robot, q, basis in cases:
        q = jnp.asarray(q)
        matrix = vswim.hydro.get(hydro).coupling_matrix(
            robot.body_positions(q), robot.drag_radii(), robot.delta
        )
        want = np.linalg.eigvalsh(basis.T @ np.asarray(matrix) @ basis).min() > 0
        got = float(vswim.instantaneous(robot, q, jnp.ones(2), hydro).definiteness) > 0
        assert got == want, (robot, q)
        signs.append(want)
    if hydro == "paper":
        assert 0 < sum(signs) < len(signs)  # both signs were exercised


def test_non_dissipative_model_is_refused():
    # delta = 0.3, rho = 1, Phi = 0.35: by the formula above the paper's drag of the frozen
    # shape is negative where the arms close (l sin phi ~ 0.3), so its drift means nothing
    robot = vswim.VRobot(0.35, 1.0, 0.3)
    stroke = vswim.harmonic_stroke(np.pi / 2)
    with pytest.raises(vswim.ModelBreakdownError, match="'paper' model is not dissipative"):
        vswim.simulate(robot, stroke, eps=0.1, samples=32)
    res = jax.jit(lambda r: vswim.simulate(r, stroke, eps=0.1, samples=32))(robot)
    assert not bool(vswim.is_dissipative(res)) and float(jnp.min(res.drag)) < 0
    # the physical models stay dissipative there
    assert bool(vswim.is_dissipative(vswim.simulate(robot, stroke, eps=0.1, hydro="rpy")))


def test_simulate_with_x64_off_is_a_clear_error():
    code = (
        "import jax, numpy as np\n"
        "jax.config.update('jax_enable_x64', True)\n"
        "import vswim\n"
        "robot = vswim.VRobot(1.0, 0.5, 0.01); stroke = vswim.harmonic_stroke(1.0)\n"
        "jax.config.update('jax_enable_x64', False)\n"
        "try:\n"
        "    vswim.simulate(robot, stroke, eps=0.1)\n"
        "except vswim.PrecisionError as e:\n"
        "    print('PrecisionError:', e)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert "PrecisionError: vswim.simulate needs float64" in out.stdout, out.stdout + out.stderr


def test_no_recompilation_for_new_values():
    from vswim.dynamics import _simulate_jit

    vswim.simulate(ROBOT, STROKE, eps=0.1, samples=20)
    before = _simulate_jit._cache_size()
    for phi in (0.9, 1.4, 2.1):
        vswim.simulate(
            vswim.VRobot(phi, 0.5, 0.02), vswim.harmonic_stroke(phi), eps=0.05, samples=20
        )
    assert _simulate_jit._cache_size() == before
