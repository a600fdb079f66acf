"""The steering V (docs/model.md §5): it is the paper's V-robot under symmetry, it turns
otherwise, and it runs from a config.

Every reference below comes from another computation: the V-robot's mirror-symmetric closed-form
solve (a different code path from the general ``2n x 2n`` solve the steering V uses), the mirror
image of the robot, the scallop theorem, and the ``eps^2`` law of small strokes.
"""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import vswim
from vswim.app.config import parse_config
from vswim.app.run import evaluate

SAMPLES = 32

# name -> (Phi, R0, R1, delta, eps, 2-row stroke (l~, phi~) as (cos, sin))
SYMMETRIC = {
    "harmonic": (1.2, 1.0, 0.4, 0.01, 0.1, ([[1.0], [0.0]], [[0.0], [1.0]])),
    "two-mode": (
        2.0, 1.0, 2.5, 0.02, 0.3,
        ([[0.6, -0.2], [0.3, 0.25]], [[0.1, 0.3], [-0.7, 0.15]]),
    ),
}  # fmt: skip
FIELDS = ("drift", "power", "efficiency", "body_velocity", "forces", "displacement")


def _relative(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _symmetric_pair(case: str, hydro: str):
    Phi, r0, r1, delta, eps, (c, s) = SYMMETRIC[case]
    c, s = np.asarray(c), np.asarray(s)
    v = vswim.simulate(
        vswim.VRobot(Phi, rho=r1 / r0, delta=delta), vswim.FourierStroke(c, s),
        eps=eps, hydro=hydro, samples=SAMPLES,
    )  # fmt: skip
    rows = [0, 0, 1, 1]  # l~1 = l~2 = l~, phi~1 = phi~2 = phi~
    steering = vswim.simulate(
        vswim.SteeringVRobot(Phi, radii=(r0, r1, r1), delta=delta),
        vswim.FourierStroke(c[rows], s[rows]), eps=eps, hydro=hydro, samples=SAMPLES,
    )  # fmt: skip
    return steering, v


@pytest.mark.parametrize("hydro", ["paper", "oseen", "rpy"])
def test_symmetric_steering_v_is_the_paper_robot(hydro):
    worst = 0.0
    for case in SYMMETRIC:
        steering, v = _symmetric_pair(case, hydro)
        for name in FIELDS:
            diff = _relative(getattr(steering, name), getattr(v, name))
            # the drift (E ~ V^2, the displacement) is a mean of U_x some 100 times smaller
            # than U_x: its rounding is that much larger relative to it
            tol = 5e-12 if name in ("drift", "efficiency", "displacement") else 1e-12
            assert diff < tol, (case, name, diff)
            worst = max(worst, diff)
        # the V-robot's closed form has U_y = Omega = 0 exactly; the general solve to rounding
        assert abs(float(steering.rotation)) < 1e-14
        assert float(np.max(np.abs(steering.body_velocity[:, 1:]))) < 1e-14
    print(f"{hydro}: largest relative difference steering V vs V-robot {worst:.3g}")


def _circle_stroke(lag: float) -> vswim.FourierStroke:
    """Angles held, ``l~1 = cos(tau)``, ``l~2 = cos(tau - lag)``."""
    return vswim.FourierStroke(
        cos=[[1.0], [np.cos(lag)], [0.0], [0.0]], sin=[[0.0], [np.sin(lag)], [0.0], [0.0]]
    )


CIRCLE = vswim.SteeringVRobot(np.pi / 3, radii=(1.0, 1.0, 1.0), delta=0.02)


def _mirror(stroke: vswim.FourierStroke) -> vswim.FourierStroke:
    """Arms 1 and 2 swapped: ``y -> -y`` maps sphere 1 at ``l1 (cos phi1, sin phi1)`` onto
    sphere 2's place ``l1 (cos phi1, -sin phi1)``."""
    swap = [1, 0, 3, 2]
    return vswim.FourierStroke(np.asarray(stroke.cos)[swap], np.asarray(stroke.sin)[swap])


def test_mirror_image_turns_the_other_way():
    robot = vswim.SteeringVRobot(1.1, radii=(1.0, 0.7, 1.3), delta=0.02)
    mirror_robot = vswim.SteeringVRobot(1.1, radii=(1.0, 1.3, 0.7), delta=0.02)
    stroke = vswim.FourierStroke(
        cos=[[1.0, 0.1], [0.2, 0.0], [0.0, 0.3], [0.5, 0.0]],
        sin=[[0.0, 0.0], [0.8, 0.2], [1.0, 0.0], [-0.3, 0.1]],
    )
    a = vswim.simulate(robot, stroke, eps=0.2, hydro="rpy", samples=SAMPLES)
    b = vswim.simulate(mirror_robot, _mirror(stroke), eps=0.2, hydro="rpy", samples=SAMPLES)
    assert abs(float(a.rotation)) > 1e-4  # it does turn
    np.testing.assert_allclose(b.rotation, -a.rotation, rtol=1e-12)
    np.testing.assert_allclose(b.drift, a.drift, rtol=1e-12)
    np.testing.assert_allclose(b.body_velocity[:, 1], -a.body_velocity[:, 1], atol=1e-15)
    np.testing.assert_allclose(b.body_velocity[:, 2], -a.body_velocity[:, 2], atol=1e-15)
    np.testing.assert_allclose(np.asarray(b.displacement) * [1, -1], a.displacement, rtol=1e-12)


def test_rigid_rotation_of_the_shape_moves_nothing():
    """``phi~1 = -phi~2`` turns the whole V rigidly about the apex in the body frame: the fluid
    sees a body that does not deform, so it spends no power and neither moves nor turns in the
    lab, while the body frame it is measured in swings by ``-eps (phi~1(tau) - phi~1(0))``."""
    rigid = vswim.FourierStroke(cos=[[0.0], [0.0], [1.0], [-1.0]], sin=np.zeros((4, 1)))
    result = vswim.simulate(CIRCLE, rigid, eps=0.1, hydro="rpy", samples=SAMPLES)
    assert float(result.power) < 1e-25
    assert abs(float(result.rotation)) < 1e-15
    assert float(np.max(np.abs(result.displacement))) < 1e-15
    np.testing.assert_allclose(result.heading, -0.1 * (np.cos(result.tau) - 1), atol=1e-12)


def _rotation(lag: float, eps: float = 0.1, hydro: str = "oseen") -> float:
    result = vswim.simulate(CIRCLE, _circle_stroke(lag), eps=eps, hydro=hydro, samples=SAMPLES)
    return float(result.rotation)


def test_circle_swimmer_turns_oddly_in_the_lag():
    turn = _rotation(np.pi / 2)
    assert abs(turn) > 1e-5
    for lag in (0.4, np.pi / 2, 2.5):
        np.testing.assert_allclose(_rotation(-lag), -_rotation(lag), rtol=1e-10)
    # lag 0 (equal arms: mirror symmetric) and lag pi (the loop in (l1, l2) is a segment run
    # back and forth: reciprocal, the scallop theorem) do not turn
    for lag in (0.0, np.pi):
        assert abs(_rotation(lag)) < 1e-12 * abs(turn)
    # with equal radii the stroke is its own mirror image run backwards (up to a phase shift),
    # which reverses U_x and keeps Omega: no mean U_x
    result = vswim.simulate(CIRCLE, _circle_stroke(1.0), eps=0.1, hydro="oseen", samples=SAMPLES)
    assert abs(float(result.drift)) < 1e-12 * float(np.max(np.abs(result.body_velocity[:, 0])))


def test_circle_swimmer_turns_like_eps_squared():
    small, double = _rotation(np.pi / 2, eps=0.01), _rotation(np.pi / 2, eps=0.02)
    assert double / small == pytest.approx(4.0, rel=0.02)


@pytest.mark.parametrize("mode", ["fwd", "rev"])
def test_rotation_gradients(mode):
    def rotation(Phi, c11):
        robot = vswim.SteeringVRobot(Phi, radii=(1.0, 0.8, 1.2), delta=0.02)
        stroke = vswim.FourierStroke(
            cos=jnp.stack([jnp.array([1.0]), c11[None], jnp.zeros(1), jnp.zeros(1)]),
            sin=jnp.array([[0.0], [1.0], [0.3], [0.0]]),
        )
        return vswim.simulate(robot, stroke, eps=0.1, hydro="oseen", samples=24).rotation

    args = (jnp.asarray(1.2), jnp.asarray(0.3))
    check_grads(rotation, args, order=1, modes=(mode,))


def test_parameters_are_checked_and_normalised():
    robot = vswim.SteeringVRobot(1.0, radii=(2.0, 1.0, 3.0), delta=0.01)
    np.testing.assert_allclose(robot.drag_radii(), [1.0, 0.5, 1.5])
    np.testing.assert_allclose(robot.physical_radii(), np.array([1.0, 0.5, 1.5]) * 0.02 / 3)
    huge = vswim.SteeringVRobot(1.0, radii=(1e308, 1e308, 1e308))
    np.testing.assert_allclose(huge.drag_radii(), [1.0, 1.0, 1.0])
    l1, l2, phi1, phi2 = 1.1, 0.9, 0.7, 1.3
    b = np.asarray(robot.body_positions(jnp.array([l1, l2, phi1, phi2])))
    np.testing.assert_allclose(
        b, [[0, 0], [l1 * np.cos(phi1), l1 * np.sin(phi1)], [l2 * np.cos(phi2), -l2 * np.sin(phi2)]]
    )
    q = jnp.array([[1.0, 1.0, 0.2, 3.0], [1.0, 1.0, 1.0, 1.0]])
    assert float(robot.angle_margin(q)) == pytest.approx(np.pi - 3.0)
    for kwargs, match in [
        ({"Phi": 0.0}, r"Phi must lie in \(0, pi\)"),
        ({"Phi": np.pi}, r"Phi must lie in \(0, pi\)"),
        ({"radii": (1.0, 0.0, 1.0)}, r"radii must lie in \(0, inf\)"),
        ({"radii": (1.0, 1.0)}, r"radii must have shape \(3,\)"),
        ({"radii": (1e-300, 1e300, 1.0)}, r"radii normalised to sum 3"),
        ({"delta": -1.0}, r"delta must lie in \(0, inf\)"),
    ]:
        with pytest.raises(vswim._checks.ParameterError, match=match) as err:
            vswim.SteeringVRobot(**({"Phi": 1.0} | kwargs))
        assert err.value.parameter == next(iter(kwargs))


def test_config_round_trip_and_evaluate(tmp_path):
    robot = vswim.SteeringVRobot(1.3, radii=(1.0, 2.0, 3.0), delta=0.02)
    table = robot.to_config()
    assert table == {"kind": "steering_v", "Phi": 1.3, "radii": [0.5, 1.0, 1.5], "delta": 0.02}
    back = vswim.SteeringVRobot.from_config({k: v for k, v in table.items() if k != "kind"})
    assert back.to_config() == table
    assert vswim.robots.get("steering_v") is vswim.SteeringVRobot
    assert "steering_v" in vswim.robots.kinds()

    cos = [[1.0], [0.0], [0.0], [0.0]]
    sin = [[0.0], [1.0], [0.0], [0.0]]
    cfg = parse_config(
        {
            "robot": table,
            "stroke": {"eps": 0.1, "initial": "coefficients", "cos": cos, "sin": sin},
            "model": {"hydro": "rpy", "samples": SAMPLES},
            "objective": {"kind": "efficiency", "stroke": "fourier", "budget": "amplitude"},
        }
    )
    result = evaluate(cfg, tmp_path)
    payload = json.loads((tmp_path / "result.json").read_text())
    assert payload  # written and valid JSON
    for name in result.files:
        assert (tmp_path / name).stat().st_size > 0
    assert any(name.endswith(".png") for name in result.files)
    direct = vswim.simulate(
        back, vswim.FourierStroke(cos, sin), eps=0.1, hydro="rpy", samples=SAMPLES
    )
    np.testing.assert_allclose(result.result.rotation, direct.rotation, rtol=1e-12)
    assert abs(float(direct.rotation)) > 1e-5


def test_jit_and_vmap_over_phi():
    stroke = _circle_stroke(np.pi / 2)

    def turn(Phi):
        robot = vswim.SteeringVRobot(Phi, radii=(1.0, 1.0, 1.0), delta=0.02)
        return vswim.simulate(robot, stroke, eps=0.1, hydro="oseen", samples=SAMPLES).rotation

    phis = jnp.array([np.pi / 3, 1.3])
    batch = jax.jit(jax.vmap(turn))(phis)
    np.testing.assert_allclose(batch[0], _rotation(np.pi / 2), rtol=1e-12)
