"""Robots: radii normalisation, sphere positions, parameter checks, the x64 guard."""

import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
from vswim._pytree import pytree_dataclass
from vswim.robots import Robot, physical_radii


def test_v_robot_radii_follow_paper_eq_RRR():
    robot = vswim.VRobot(Phi=1.0, rho=0.25, delta=0.01)
    r0, r1, r2 = np.asarray(robot.drag_radii())
    assert r0 + r1 + r2 == pytest.approx(3.0, rel=1e-15)
    assert r1 / r0 == pytest.approx(0.25) and r1 == r2
    assert r0 == pytest.approx(3 / 1.5)
    np.testing.assert_allclose(physical_radii(robot), [2 * 0.01 / 3 * r for r in (r0, r1, r2)])


def test_v_robot_positions_are_paper_eq_notat():
    robot = vswim.VRobot(Phi=1.0, rho=0.5, delta=0.01)
    l, phi = 1.1, 0.9
    b = np.asarray(robot.body_positions(jnp.array([l, phi])))
    np.testing.assert_allclose(b[0], [0, 0])
    np.testing.assert_allclose(b[1], [l * np.cos(phi), l * np.sin(phi)])
    np.testing.assert_allclose(b[2], [l * np.cos(phi), -l * np.sin(phi)])
    assert np.linalg.norm(b[1] - b[0]) == pytest.approx(l)  # |r01| = l
    assert np.linalg.norm(b[1] - b[2]) == pytest.approx(2 * l * np.sin(phi))  # |r21| = 2 y


def test_linear_robot_radii_normalised_to_mean_one():
    robot = vswim.LinearRobot(delta=0.02, radii=(1.0, 2.0, 3.0))
    np.testing.assert_allclose(robot.drag_radii(), [0.5, 1.0, 1.5])
    b = np.asarray(robot.body_positions(jnp.array([0.9, 1.2])))
    np.testing.assert_allclose(b, [[0, 0], [0.9, 0], [2.1, 0]])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"Phi": 0.0}, r"Phi must lie in \(0, pi\), got 0.0"),
        ({"Phi": np.pi}, r"Phi must lie in \(0, pi\)"),
        ({"Phi": 4.0}, r"Phi must lie in \(0, pi\), got 4.0"),
        ({"Phi": -1.0}, r"Phi must lie in \(0, pi\)"),
        ({"rho": 0.0}, r"rho must lie in \(0, inf\), got 0.0"),
        ({"rho": -2.0}, r"rho must lie in \(0, inf\)"),
        ({"delta": 0.0}, r"delta must lie in \(0, inf\)"),
        ({"delta": float("nan")}, r"delta must be finite"),
        ({"rho": float("inf")}, r"rho must be finite"),
        ({"Phi": "wide"}, r"Phi must be a real number"),
        ({"Phi": True}, r"Phi must be a real number"),
    ],
)
def test_bad_v_robot_parameters_are_named(kwargs, match):
    params = {"Phi": 1.0, "rho": 0.5, "delta": 0.01} | kwargs
    with pytest.raises((ValueError, TypeError), match=match):
        vswim.VRobot(**params)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"delta": -0.1}, r"delta must lie in \(0, inf\)"),
        ({"radii": (1.0, 0.0, 1.0)}, r"radii must lie in \(0, inf\), got 0.0"),
        ({"radii": (1.0,)}, r"radii must be a vector of n >= 2 .*got shape \(1,\)"),
        (
            {"radii": (1.0, 1.0), "rest_lengths": (1.0, 1.0)},
            r"rest_lengths must have n - 1 = 1 entries .*got shape \(2,\)",
        ),
    ],
)
def test_bad_linear_robot_parameters_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        vswim.LinearRobot(**({"delta": 0.01} | kwargs))


def test_robot_rebuilt_inside_transformations_without_checks():
    robot = vswim.VRobot(Phi=1.0, rho=0.5, delta=0.01)
    # vmap builds robots from batched tracers; no concrete check may run on them
    phis = jnp.linspace(0.5, 2.5, 4)
    radii = jax.vmap(lambda p: vswim.VRobot(p, robot.rho, robot.delta).drag_radii())(phis)
    assert radii.shape == (4, 3)


def test_x64_off_is_a_clear_error():
    code = (
        "import vswim\n"
        "for call in (lambda: vswim.VRobot(Phi=1.0, rho=0.5, delta=0.01),\n"
        "             lambda: vswim.analytic.U(1.0, 0.5)):\n"
        "    try:\n"
        "        call()\n"
        "    except vswim.PrecisionError as e:\n"
        "        print('PrecisionError:', e)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"} | {"JAX_ENABLE_X64": "0"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert "PrecisionError: vswim.VRobot needs float64 but JAX's x64 mode is off" in out.stdout, (
        out.stdout + out.stderr
    )
    assert "PrecisionError: vswim.analytic.U needs float64" in out.stdout, out.stdout + out.stderr


def test_radii_that_float64_cannot_hold_are_refused():
    with pytest.raises(ValueError, match=r"rho gives drag radii .* float64 cannot hold"):
        vswim.VRobot(1.0, 1e308, 0.01)  # 1 + 2 rho overflows: R0 = 0
    with pytest.raises(ValueError, match=r"rho gives drag radii .* float64 cannot hold"):
        vswim.VRobot(1.0, 1e-320, 0.01)  # R1 = rho R0 underflows
    with pytest.raises(ValueError, match="underflows to 0"):
        vswim.LinearRobot(0.01, (1e308, 1e-10, 1.0))
    # huge but equal radii are fine: only their ratios matter
    np.testing.assert_array_equal(vswim.LinearRobot(0.01, (1e308,) * 3).radii, [1.0, 1.0, 1.0])


# --- a new robot is one class: no registration needed to simulate it ---------------------


@pytree_dataclass
class Dumbbell(Robot):
    """Two spheres (drag radii 1 and 2) on one arm of length ``l`` tilted by 0.3 rad: a
    reciprocal swimmer, whose every stroke retraces itself."""

    delta: jax.Array

    kind = "dumbbell"
    title = "dumbbell"
    shape_names = ("l",)
    shape_labels = (r"$l$",)
    shape_units = (r"$L$",)
    arm_pairs = ((0, 1),)

    def drag_radii(self):
        return jnp.array([1.0, 2.0])

    def reference_shape(self):
        return jnp.ones(1)

    def body_positions(self, q):
        return jnp.stack([jnp.zeros(2), q[0] * jnp.array([np.cos(0.3), np.sin(0.3)])])

    def arm_lengths(self, q):
        return q

    @classmethod
    def config_defaults(cls):
        return {"delta": 0.01}

    def describe(self, symbols):
        return f"dumbbell, {symbols['delta']} = {float(self.delta):.4g}"


@pytree_dataclass
class Chain(Robot):
    """Three equal spheres in a row written from scratch: no fast solve of its own."""

    delta: jax.Array

    kind = "chain"
    title = "chain"
    shape_names = ("l1", "l2")
    shape_labels = (r"$l_1$", r"$l_2$")
    shape_units = (r"$L$", r"$L$")
    arm_pairs = ((0, 1), (1, 2))

    def drag_radii(self):
        return jnp.ones(3)

    def reference_shape(self):
        return jnp.ones(2)

    def body_positions(self, q):
        zero = jnp.zeros_like(q[0])
        return jnp.stack(
            [jnp.stack([zero, zero]), jnp.stack([q[0], zero]), jnp.stack([q[0] + q[1], zero])]
        )

    def arm_lengths(self, q):
        return q

    @classmethod
    def config_defaults(cls):
        return {"delta": 0.01}

    def describe(self, symbols):
        return f"chain, {symbols['delta']} = {float(self.delta):.4g}"


@pytest.mark.parametrize("hydro", vswim.MODELS)
def test_a_reciprocal_robot_defined_outside_the_library_does_not_swim(hydro):
    """Purcell's scallop theorem: one shape coordinate draws no loop, so after a period the
    robot is back where it started (position and heading), at any amplitude and for any
    Fourier stroke, while it moves within the period."""
    stroke = vswim.FourierStroke(cos=[[0.7, 0.2, 0.1]], sin=[[0.3, -0.4, 0.05]])
    res = vswim.simulate(Dumbbell(delta=0.05), stroke, eps=0.3, hydro=hydro, samples=96)
    assert np.max(np.abs(res.body_velocity)) > 1e-3
    np.testing.assert_allclose(res.displacement, 0.0, atol=1e-14)
    assert abs(float(res.rotation)) < 1e-14


def test_a_robot_defined_outside_the_library_recovers_golestanian_ajdari():
    """Three equal spheres under ``oseen`` by the general solve: ``V = (7/36) eps^2 delta
    sin(theta)`` at small amplitude (Golestanian & Ajdari 2008, K = 7 a / (12 L^2))."""
    eps, delta, theta = 1e-3, 1e-3, 1.1
    res = vswim.simulate(
        Chain(delta=delta), vswim.harmonic_stroke(theta), eps=eps, hydro="oseen", samples=32
    )
    assert float(res.drift) == pytest.approx(7 / 36 * eps**2 * delta * np.sin(theta), rel=3e-3)


def test_a_stroke_with_the_wrong_number_of_rows_names_the_shape():
    with pytest.raises(ValueError, match=r"dumbbell has 1 shape coordinates \(l\).*got 2"):
        vswim.simulate(Dumbbell(delta=0.05), vswim.harmonic_stroke(1.0), eps=0.1)


def test_registry_maps_kinds_to_classes():
    assert vswim.robots.kinds()[:2] == ("v", "linear")
    assert vswim.robots.get("v") is vswim.VRobot
    with pytest.raises(ValueError, match=r"robot kind must be one of 'v', 'linear'") as err:
        vswim.robots.get("triangle")
    assert err.value.parameter == "kind"


def test_robots_read_and_write_their_config_tables():
    v = vswim.VRobot.from_config({"rho": 0.5})
    assert float(v.Phi) == pytest.approx(np.pi / 2) and float(v.rho) == 0.5
    assert v.to_config() == {"kind": "v", "Phi": np.pi / 2, "rho": 0.5, "delta": 0.01}
    lin = vswim.LinearRobot.from_config({"radii": [1.0, 2.0, 3.0]})
    assert lin.to_config() == {
        "kind": "linear", "delta": 0.01, "radii": [0.5, 1.0, 1.5], "rest_lengths": [1.0, 1.0]
    }  # fmt: skip
    with pytest.raises(ValueError, match="rho must lie in") as err:
        vswim.VRobot.from_config({"rho": -1.0})
    assert err.value.parameter == "rho"


def test_a_registered_robot_runs_from_a_config_with_figures(monkeypatch, tmp_path):
    """Registering a robot is all a config needs: ``[robot] kind = "chain"`` is read, checked,
    simulated, written and drawn by the app, whose drift is Golestanian & Ajdari's."""
    from vswim.app.config import parse_config
    from vswim.app.run import evaluate
    from vswim.robots import base

    monkeypatch.setitem(base.ROBOTS_BY_KIND._entries, Chain.kind, Chain)
    eps, delta, theta = 1e-3, 1e-3, 1.1
    cfg = parse_config(
        {
            "robot": {"kind": "chain", "delta": delta},
            "stroke": {"eps": eps, "initial": "harmonic", "theta": theta},
            "model": {"hydro": "oseen", "samples": 32},
        }
    )
    done = evaluate(cfg, tmp_path)
    assert done.payload["robot"]["kind"] == "chain"
    assert done.payload["drift"] == pytest.approx(7 / 36 * eps**2 * delta * np.sin(theta), rel=3e-3)
    assert {p.name for p in tmp_path.iterdir()} >= {"result.json", "stroke_loop.png"}
    with pytest.raises(ValueError, match=r"\[robot\] kind"):
        parse_config({"robot": {"kind": "triangle"}})
    with pytest.raises(ValueError, match=r"Phi.*applies only to kind = \"v\".*; the chain takes"):
        parse_config({"robot": {"kind": "chain", "Phi": 1.0}})
