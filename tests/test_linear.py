"""Linear chains of n >= 2 spheres (``vswim.LinearRobot(delta, radii, rest_lengths)``).

Every expected number comes from outside the code: Golestanian & Ajdari (2008)'s closed form,
written out here in their symbols and mapped to the model's units (``a_i = (2 delta / 3) R_i``
with the radii normalised to mean 1, lengths in the mean rest arm length ``L``, arm amplitudes
``d_i = eps`` and ``omega = 1``); the scallop theorem; time reversal; and the general
``2n x 2n`` solve for the axial one.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import vswim
from vswim._linalg import UNROLLED_MAX
from vswim.balance import instantaneous_general
from vswim.robots.linear import collinear_instantaneous

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def golestanian_ajdari(radii, rest_lengths, delta, eps, theta, hydro):
    """``V0 = (K/2) d1 d2 omega sin(phi1 - phi2)``,
    ``K = 3 a1 a2 a3 / (a1 + a2 + a3)^2 [1/L1^2 + 1/L2^2 - 1/(L1 + L2)^2]`` (Oseen coupling;
    twice that for the paper's, which is twice as strong): for the harmonic stroke
    ``l~1 = cos(tau)``, ``l~2 = cos(tau - theta)`` the phases are ``phi1 = 0``,
    ``phi2 = -theta`` and ``d1 = d2 = eps``."""
    r = np.asarray(radii, dtype=float)
    a = (2.0 * delta / 3.0) * r * len(r) / r.sum()
    l1, l2 = np.asarray(rest_lengths, dtype=float) * 2.0 / np.sum(rest_lengths)
    k = 3.0 * a[0] * a[1] * a[2] / a.sum() ** 2 * (1 / l1**2 + 1 / l2**2 - 1 / (l1 + l2) ** 2)
    factor = 2.0 if hydro == "paper" else 1.0
    return factor * 0.5 * k * eps * eps * np.sin(theta)


UNEQUAL = {"radii": (0.8, 1.5, 0.7), "rest_lengths": (0.7, 1.3)}


@pytest.mark.parametrize(("hydro", "rtol"), [("oseen", 1e-4), ("rpy", 1e-4), ("paper", 1e-2)])
def test_golestanian_ajdari_for_unequal_radii_and_rest_lengths(hydro, rtol):
    eps = delta = 1e-3
    theta = 1.1
    robot = vswim.LinearRobot(delta, **UNEQUAL)
    stroke = vswim.harmonic_stroke(theta)
    want = golestanian_ajdari(UNEQUAL["radii"], UNEQUAL["rest_lengths"], delta, eps, theta, hydro)
    got = float(vswim.simulate(robot, stroke, eps=eps, hydro=hydro, samples=32).drift)
    print(f"{hydro}: simulate {got:.10e}, Golestanian & Ajdari {want:.10e}, "
          f"relative error {got / want - 1:.3e}")  # fmt: skip
    assert got == pytest.approx(want, rel=rtol)
    # the closed form the robot reports is the same formula
    closed = robot.asymptotic_drift(eps, stroke, vswim.hydro.get(hydro))
    assert float(closed) == pytest.approx(want, rel=1e-12)
    assert vswim.analytic.linear_drift(
        UNEQUAL["radii"], delta, eps, stroke, hydro, rest_lengths=(7.0, 13.0)
    ) == pytest.approx(want, rel=1e-12)


def test_default_robot_is_the_equal_three_sphere_swimmer():
    eps = delta = 1e-3
    theta = 0.9
    robot = vswim.LinearRobot(delta)
    np.testing.assert_array_equal(robot.reference_shape(), [1.0, 1.0])
    assert robot.shape_names == ("l1", "l2") and robot.arm_pairs == ((0, 1), (1, 2))
    # K = 7 a / (12 L^2) with a = 2 delta / 3: V0 = (K/2) eps^2 sin(theta) = 7/36 eps^2 delta
    want = 7.0 / 36.0 * eps**2 * delta * np.sin(theta)
    got = vswim.simulate(robot, vswim.harmonic_stroke(theta), eps=eps, hydro="oseen", samples=32)
    assert float(got.drift) == pytest.approx(want, rel=1e-4)
    closed = robot.asymptotic_drift(eps, vswim.harmonic_stroke(theta), vswim.hydro.get("oseen"))
    assert float(closed) == pytest.approx(want, rel=1e-13)


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_two_spheres_do_not_swim_scallop_theorem(hydro):
    robot = vswim.LinearRobot(0.1, radii=(1.0, 2.5))
    assert robot.shape_names == ("l1",) and robot.arm_pairs == ((0, 1),)
    # a one-arm stroke with several modes: reciprocal whatever its time course
    stroke = vswim.FourierStroke(cos=np.array([[1.0, 0.3, -0.2]]), sin=np.array([[0.5, 0.4, 0.1]]))
    res = vswim.simulate(robot, stroke, eps=0.3, hydro=hydro, samples=96)
    speed = float(np.max(np.abs(np.asarray(res.shape_rate)))) * 0.3  # arm speed, L omega
    assert speed > 0.1  # the spheres do move
    assert abs(float(res.drift)) < 1e-13 * speed
    assert float(np.max(np.abs(np.asarray(res.displacement)))) < 1e-13
    assert robot.asymptotic_drift(0.3, stroke, vswim.hydro.get(hydro)) is None


FOUR = {"radii": (1.0, 1.4, 0.8, 1.2), "rest_lengths": (1.0, 0.8, 1.2)}
STROKE3 = vswim.FourierStroke(
    cos=np.array([[1.0, 0.0], [0.0, 0.3], [-0.5, 0.0]]),
    sin=np.array([[0.0, 0.2], [1.0, 0.0], [0.5, -0.1]]),
)


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_four_spheres_swim_and_time_reversal_reverses_them(hydro):
    robot = vswim.LinearRobot(0.05, **FOUR)
    assert robot.shape_names == ("l1", "l2", "l3")
    assert robot.shape_labels == ("$l_{1}$", "$l_{2}$", "$l_{3}$")
    assert robot.arm_pairs == ((0, 1), (1, 2), (2, 3))
    np.testing.assert_allclose(robot.reference_shape(), [1.0, 0.8, 1.2], rtol=1e-15)
    res = vswim.simulate(robot, STROKE3, eps=0.2, hydro=hydro, samples=32)
    back = vswim.simulate(
        robot, vswim.FourierStroke(cos=STROKE3.cos, sin=-STROKE3.sin), eps=0.2, hydro=hydro,
        samples=32,
    )  # fmt: skip
    assert abs(float(res.drift)) > 1e-5  # of order eps^2 delta = 2e-3
    assert float(back.drift) == pytest.approx(-float(res.drift), rel=1e-10)
    assert float(back.power) == pytest.approx(float(res.power), rel=1e-10)
    assert robot.asymptotic_drift(0.2, STROKE3, vswim.hydro.get(hydro)) is None
    # only the axial solve moves the spheres along the axis: no rotation, no sideways drift
    assert float(res.rotation) == 0.0 and float(np.asarray(res.displacement)[1]) == 0.0


def _check_same(fast, full):
    for name in ("body_velocity", "velocities", "forces", "multipliers", "power", "drag"):
        want, got = np.asarray(getattr(full, name)), np.asarray(getattr(fast, name))
        np.testing.assert_allclose(
            got, want, rtol=0, atol=1e-12 * (1 + np.abs(want).max()), err_msg=name
        )


@pytest.mark.parametrize("hydro", vswim.MODELS)
@pytest.mark.parametrize("n", [4, UNROLLED_MAX + 2])
def test_axial_solve_equals_the_general_solve(hydro, n):
    rng = np.random.default_rng(n)
    batch = 4
    deltas = rng.uniform(0.01, 0.1, batch)
    radii = rng.uniform(0.5, 2.0, (batch, n))
    lengths = rng.uniform(0.7, 1.3, (batch, n - 1))
    robots = jax.vmap(vswim.LinearRobot)(deltas, radii, lengths)
    q = jnp.asarray(lengths * 2.0 + rng.uniform(-0.3, 0.3, (batch, n - 1)))  # not normalised
    dq = jnp.asarray(rng.standard_normal((batch, n - 1)))

    def solve(method):
        return jax.vmap(lambda r, a, b: method(r, a, b, hydro))(robots, q, dq)

    fast = solve(collinear_instantaneous)
    _check_same(fast, solve(instantaneous_general))
    # the definiteness has the sign of the axial block's smallest eigenvalue (the general
    # solve's pivots are of the whole 2n x 2n matrix, so not compared)
    model = vswim.hydro.get(hydro)
    for i in range(batch):
        robot = jax.tree.map(lambda leaf, i=i: leaf[i], robots)
        matrix = model.coupling_matrix(robot.body_positions(q[i]), robot.drag_radii(), robot.delta)
        smallest = np.linalg.eigvalsh(np.asarray(matrix)[0::2, 0::2]).min()
        assert (float(fast.definiteness[i]) > 0) == (smallest > 0)


@pytest.mark.parametrize(
    ("hydro", "radii", "lengths"),
    [
        ("oseen", (1.0, 1.5, 0.8), (0.9, 1.2)),
        ("paper", (1.0, 1.5, 0.8), (0.9, 1.2)),
        ("rpy", (1.0, 1.4, 0.8, 1.2), (1.0, 0.8, 1.2)),
    ],
)
def test_gradients_in_radii_and_rest_lengths(hydro, radii, lengths):
    n = len(radii)
    stroke = vswim.FourierStroke(cos=STROKE3.cos[: n - 1, :1], sin=STROKE3.sin[: n - 1, :1])

    def drift_and_power(radii, lengths):
        robot = vswim.LinearRobot(0.1, radii, lengths)
        res = vswim.simulate(robot, stroke, eps=0.2, hydro=hydro, samples=8)
        return res.drift + 0.01 * res.power

    check_grads(drift_and_power, (jnp.array(radii), jnp.array(lengths)), order=1, modes=("rev",))


@pytest.mark.parametrize(
    ("kwargs", "parameter", "match"),
    [
        ({"radii": (1.0,)}, "radii", r"n >= 2"),
        ({"radii": np.ones((2, 3))}, "radii", r"shape \(2, 3\)"),
        ({"radii": (1.0, -1.0, 1.0)}, "radii", r"\(0, inf\)"),
        (
            {"radii": (1.0, 1.0, 1.0, 1.0), "rest_lengths": (1.0, 1.0)},
            "rest_lengths",
            r"n - 1 = 3 entries .* 4 radii",
        ),
        ({"rest_lengths": (1.0, 0.0)}, "rest_lengths", r"\(0, inf\)"),
        ({"rest_lengths": (1.0, 1.0, 1.0)}, "rest_lengths", r"n - 1 = 2"),
        # a = (2 delta / 3) R = 0.2 each: the first arm 0.3 < 0.4 at rest
        ({"delta": 0.3, "rest_lengths": (0.3, 1.7)}, "rest_lengths", r"spheres 0 and 1 overlap"),
    ],
)
def test_bad_descriptions_name_the_parameter(kwargs, parameter, match):
    with pytest.raises(ValueError, match=match) as err:
        vswim.LinearRobot(**({"delta": 0.01} | kwargs))
    assert err.value.parameter == parameter


def test_four_sphere_robot_from_a_config(tmp_path):
    from vswim.app.config import parse_config
    from vswim.app.run import evaluate

    cos, sin = np.asarray(STROKE3.cos)[:, :1], np.asarray(STROKE3.sin)[:, :1]
    cfg = parse_config(
        {
            "robot": {"kind": "linear", "delta": 0.05, "radii": [1.0, 1.4, 0.8, 1.2],
                      "rest_lengths": [1.0, 0.8, 1.2]},
            "stroke": {"eps": 0.2, "initial": "coefficients", "cos": cos.tolist(),
                       "sin": sin.tolist()},
            "model": {"hydro": "oseen", "samples": 32},
            # the default objective stroke "phase" is a 2-row family
            "objective": {"stroke": "fourier", "budget": "power"},
            "output": {"figures": False},
        }
    )  # fmt: skip
    done = evaluate(cfg, tmp_path)
    robot = vswim.LinearRobot(0.05, **FOUR)
    want = vswim.simulate(robot, vswim.FourierStroke(cos=cos, sin=sin), eps=0.2, hydro="oseen",
                          samples=32)  # fmt: skip
    assert done.payload["drift"] == pytest.approx(float(want.drift), rel=1e-12)
    assert done.payload["robot"]["rest_lengths"] == [1.0, 0.8, 1.2]
    assert "result.json" in {p.name for p in tmp_path.iterdir()}


def test_the_efficiency_is_written_with_the_robots_own_sum_of_radii(tmp_path):
    """Lighthill's ``E = (sum R) V^2 / P``: a chain of four spheres of mean radius 1 has
    ``sum R = 4``, and result.json and the summary say so."""
    from vswim.app.config import load_config
    from vswim.app.run import evaluate

    done = evaluate(load_config(CONFIGS / "linear_four_spheres.toml"), tmp_path, no_figures=True)
    assert done.payload["units"]["efficiency"] == "E = 4 V^2 / P, dimensionless"
    v, p = done.payload["drift"], done.payload["power"]
    assert done.payload["efficiency"] == pytest.approx(4 * v**2 / p, rel=1e-12)
