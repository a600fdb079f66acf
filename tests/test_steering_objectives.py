"""The lab-frame objectives of a robot that turns (docs/model.md §8): ``rotation``, ``pose``,
``circle``, their settings and budgets, the lab-frame entries of result.json and of a sweep.

The references are independent of the code under test: the mirror symmetry of the steering V
(arms 1 and 2 swapped turn it the other way), a Runge-Kutta integration of the sampled body
velocity over several periods (against the closed-form pose of the ``pose`` objective), the
circle through the period-end positions, and the optimiser's own starting point.
"""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
from vswim._checks import ParameterError
from vswim.app import sweep
from vswim.app.config import ConfigError, parse_config
from vswim.objectives import Problem, decode, evaluate, initial_parameters, kinds
from vswim.optimise import Optimiser, optimise
from vswim.trajectory import STRAIGHT_TOLERANCE, circle_radius, pose_after, turns

SAMPLES = 24
ROBOT = vswim.SteeringVRobot(1.2, radii=(1.0, 0.8, 1.3), delta=0.05)
MIRROR = vswim.SteeringVRobot(1.2, radii=(1.0, 1.3, 0.8), delta=0.05)
STROKE = vswim.FourierStroke(
    cos=[[1.0, 0.1], [0.2, 0.0], [0.0, 0.3], [0.5, 0.0]],
    sin=[[0.0, 0.0], [0.8, 0.2], [1.0, 0.0], [-0.3, 0.1]],
)
SWAP = [1, 0, 3, 2]  # l1 <-> l2, phi1 <-> phi2: the mirror image y -> -y


def _mirrored(stroke: vswim.FourierStroke) -> vswim.FourierStroke:
    return vswim.FourierStroke(np.asarray(stroke.cos)[SWAP], np.asarray(stroke.sin)[SWAP])


def _problem(objective: str, robot=ROBOT, stroke=STROKE, **kwargs) -> Problem:
    args = dict(
        robot=robot, eps=0.1, fixed_stroke=stroke, budget_value=0.004, Phi_bounds=(0.5, 2.5),
        rho_bounds=(0.1, 10.0), objective=objective, stroke="fourier", budget="power",
        modes=stroke.modes, hydro="rpy", samples=SAMPLES,
    )  # fmt: skip
    return Problem(**(args | kwargs))


# --------------------------------------------------------------------------------------------
# rotation
# --------------------------------------------------------------------------------------------


def test_rotation_changes_sign_under_the_mirror_and_with_sign():
    ccw, cw = _problem("rotation"), _problem("rotation", objective_options={"sign": -1})
    mirror = _problem("rotation", robot=MIRROR, stroke=_mirrored(STROKE))
    here = evaluate(ccw, initial_parameters(ccw, STROKE))
    there = evaluate(mirror, initial_parameters(mirror, _mirrored(STROKE)))
    other_way = evaluate(cw, initial_parameters(cw, STROKE))
    assert abs(float(here.rotation)) > 1e-4  # it turns
    np.testing.assert_allclose(there.rotation, -here.rotation, rtol=1e-10)
    np.testing.assert_allclose(there.value, -here.value, rtol=1e-10)
    assert float(here.value) == float(here.rotation)  # sign = 1: the rotation itself
    assert float(other_way.value) == -float(here.rotation)
    assert float(other_way.loss) == -float(here.loss)
    # the natural unit is eps^2: the steering V turns at zeroth order in delta (see below)
    assert float(here.loss) == pytest.approx(-float(here.rotation) / 0.1**2, rel=1e-14)
    assert ccw.settings == {"sign": 1.0} and cw.settings == {"sign": -1.0}


def test_symmetric_v_does_not_turn_and_the_symmetric_gradient_vanishes():
    """The paper's V-robot (mirror symmetric) has no rotation at all, so the rotation objective
    and its gradient are zero; a steering V with ``R1 = R2`` running a symmetric stroke turns
    only to rounding, and its gradient is odd under the mirror (no symmetric component)."""
    v = Problem(
        robot=vswim.VRobot(1.2, 0.3, 0.05), eps=0.1, fixed_stroke=vswim.harmonic_stroke(1.0),
        budget_value=np.sqrt(2.0), Phi_bounds=(0.5, 2.5), rho_bounds=(0.1, 10.0),
        objective="rotation", stroke="phase", samples=SAMPLES,
    )  # fmt: skip
    params = initial_parameters(v, vswim.harmonic_stroke(1.0))
    value, grad = jax.value_and_grad(lambda p: evaluate(v, p).value)(params)
    assert float(value) == 0.0 and float(grad["theta"]) == 0.0

    robot = vswim.SteeringVRobot(1.2, radii=(1.0, 0.7, 0.7), delta=0.05)
    symmetric = vswim.FourierStroke(
        cos=[[1.0], [1.0], [0.2], [0.2]], sin=[[0.0], [0.0], [0.9], [0.9]]
    )
    pb = _problem("rotation", robot=robot, stroke=symmetric)
    params = initial_parameters(pb, symmetric)
    value, grad = jax.value_and_grad(lambda p: evaluate(pb, p).value)(params)
    z = np.asarray(grad["coefficients"])  # all cos, then all sin, row-major
    swap = np.concatenate([np.array(SWAP), 4 + np.array(SWAP)])
    scale = float(np.max(np.abs(z)))
    assert abs(float(value)) < 1e-15
    assert scale > 1e-3  # breaking the symmetry does turn it ...
    np.testing.assert_allclose(z + z[swap], 0.0, atol=1e-12 * scale)  # ... oddly


def test_rotation_is_of_zeroth_order_in_delta():
    """Why the rotation's unit is eps^2, not eps^2 delta: moving the arm angles turns the V
    without any hydrodynamic coupling (torque-free reorientation, as of a falling cat), while
    with the angles held (the circle swimmer) it turns only through the coupling."""

    def turn(stroke, delta):
        robot = vswim.SteeringVRobot(1.2, radii=(1.0, 1.0, 1.0), delta=delta)
        return float(vswim.simulate(robot, stroke, eps=0.05, hydro="rpy", samples=SAMPLES).rotation)

    angles = vswim.FourierStroke(cos=[[1.0], [0.0], [0.0], [0.6]], sin=[[0.0], [0.0], [1.0], [0.0]])
    lengths = vswim.FourierStroke(
        cos=[[1.0], [0.0], [0.0], [0.0]], sin=[[0.0], [1.0], [0.0], [0.0]]
    )
    assert turn(angles, 0.002) == pytest.approx(turn(angles, 0.02), rel=0.05)
    assert turn(lengths, 0.002) / turn(lengths, 0.02) == pytest.approx(0.1, rel=0.05)


# --------------------------------------------------------------------------------------------
# pose
# --------------------------------------------------------------------------------------------


def _fourier(values: np.ndarray):
    """The trigonometric interpolant of uniform samples on ``[0, 2 pi)`` (Nyquist dropped)."""
    n = values.shape[0]
    c = np.fft.fft(values, axis=0) / n
    k = np.fft.fftfreq(n, d=1.0 / n)
    keep = np.abs(k) < n / 2
    return lambda t: np.real(np.tensordot(np.exp(1j * k[keep] * t), c[keep], axes=1))


def _rk4_pose(result: vswim.SwimResult, periods: int, steps: int = 300) -> np.ndarray:
    """``dalpha/dt = Omega``, ``d(x, y)/dt = Rot(alpha) (U_x, U_y)`` integrated with RK4 from
    the sampled body velocity over ``periods`` periods: the final pose."""
    u = _fourier(np.asarray(result.body_velocity))

    def rate(t, pose):
        ux, uy, omega = u(t)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        return np.array([c * ux - s * uy, s * ux + c * uy, omega])

    h, pose, t = 2.0 * np.pi / steps, np.zeros(3), 0.0
    for _ in range(periods * steps):
        k1 = rate(t, pose)
        k2 = rate(t + h / 2, pose + h / 2 * k1)
        k3 = rate(t + h / 2, pose + h / 2 * k2)
        k4 = rate(t + h, pose + h * k3)
        pose, t = pose + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + h
    return pose


def test_pose_after_m_periods_is_the_integrated_motion():
    eps, periods, target = 0.3, 4, np.array([0.01, -0.02, 0.3])
    pb = _problem("pose", eps=eps, objective_options={"target": target, "periods": periods})
    assert pb.settings == {"target": tuple(target), "periods": periods}
    assert float(pb.scale) == pytest.approx(periods * eps**2 * 0.05, rel=1e-15)
    robot, stroke = decode(pb, initial_parameters(pb, STROKE))
    result = vswim.simulate(robot, stroke, eps=eps, hydro="rpy", samples=64)
    reference = _rk4_pose(result, periods)
    assert abs(reference[2]) > 5e-3  # it turns
    np.testing.assert_allclose(
        pose_after(result.rotation, result.displacement, periods), reference, atol=1e-7
    )
    ev = evaluate(dataclasses.replace(pb, samples=64), initial_parameters(pb, STROKE))
    error = np.linalg.norm(reference - target)
    assert float(ev.value) == pytest.approx(error, rel=1e-6)
    assert float(ev.loss) == pytest.approx((error / float(pb.scale)) ** 2, rel=1e-6)
    assert float(pb.kind.from_loss(ev.loss)) == pytest.approx(error / float(pb.scale), rel=1e-6)


def test_pose_of_a_straight_swimmer_is_m_displacements():
    result = vswim.simulate(
        vswim.VRobot(1.2, 0.3, 0.01), vswim.harmonic_stroke(np.pi / 2), eps=0.1, samples=32
    )
    assert float(result.rotation) == 0.0
    pose = np.asarray(pose_after(result.rotation, result.displacement, 7))
    np.testing.assert_allclose(pose, [7 * 2 * np.pi * float(result.drift), 0.0, 0.0], rtol=1e-12)
    # smooth through dalpha = 0: the derivative in dalpha is that of sum_k e^{i k dalpha} d
    d = jnp.asarray(result.displacement)
    slope = jax.jacfwd(lambda a: pose_after(a, d, 7))(jnp.zeros(()))
    np.testing.assert_allclose(slope[:2], [0.0, 21.0 * float(d[0])], atol=1e-15)
    assert float(slope[2]) == 7.0


def test_pose_error_is_smooth_where_the_target_is_hit():
    """A reachable target (the pose the configured stroke reaches) gives zero loss, a finite
    zero gradient, and the error grows away from it."""
    reached = _problem("pose", objective_options={"target": [1.0, 0.0, 0.0], "periods": 3})
    params = initial_parameters(reached, STROKE)
    robot, stroke = decode(reached, params)
    result = vswim.simulate(robot, stroke, eps=0.1, hydro="rpy", samples=SAMPLES)
    target = np.asarray(pose_after(result.rotation, result.displacement, 3))
    pb = _problem("pose", objective_options={"target": target, "periods": 3})
    loss, grad = jax.value_and_grad(lambda p: evaluate(pb, p).loss)(params)
    assert float(loss) < 1e-20
    assert np.all(np.isfinite(grad["coefficients"]))
    assert float(np.max(np.abs(grad["coefficients"]))) < 1e-6


# --------------------------------------------------------------------------------------------
# circle
# --------------------------------------------------------------------------------------------


def test_circle_objective_is_the_arc_and_the_radius_penalty():
    pb = _problem("circle", objective_options={"radius": 0.5})
    ev = evaluate(pb, initial_parameters(pb, STROKE))
    traj = vswim.trajectory(
        vswim.simulate(*decode(pb, initial_parameters(pb, STROKE)), eps=0.1, hydro="rpy",
                       samples=SAMPLES),
        40,
    )  # fmt: skip
    radius = float(traj.radius)
    # the arc between consecutive period ends, on the circle through them
    arc = radius * abs(float(traj.rotation))
    assert float(ev.value) == pytest.approx(arc, rel=1e-12)
    assert float(ev.circle_radius) == pytest.approx(radius, rel=1e-12)
    penalty = kinds.CIRCLE_WEIGHT * (0.5 / radius - 1.0) ** 2
    assert float(ev.loss) == pytest.approx(-arc / (0.1**2 * 0.05) + penalty, rel=1e-12)


@pytest.mark.slow
def test_circle_objective_reaches_the_target_radius():
    """At fixed power, from a stroke that swims on a circle of radius 0.11 L: the radius
    reached is within 1% of the target (the penalty weight 100 leaves 0.07% here, docs/model.md
    §8)."""
    target = 1.0
    start = vswim.FourierStroke(cos=[[1.0], [0.0], [0.3], [0.0]], sin=[[0.0], [1.0], [0.0], [0.3]])
    pb = _problem("circle", robot=vswim.SteeringVRobot(1.2, delta=0.05), stroke=start,
                  objective_options={"radius": target})  # fmt: skip
    params = jax.tree_util.tree_map(lambda x: x[None], initial_parameters(pb, start))
    result = optimise(pb, params, Optimiser("lbfgs", steps=150, gtol=1e-8))
    robot, stroke = decode(pb, result.best_params)
    res = vswim.simulate(robot, stroke, eps=0.1, hydro="rpy", samples=SAMPLES)
    reached = float(vswim.trajectory(res, 3).radius)
    first = evaluate(pb, jax.tree_util.tree_map(lambda x: x[0], params))
    print(f"circle: target {target}, reached {reached:.6f}, start {float(first.circle_radius):.4f}")
    assert reached == pytest.approx(target, rel=0.01)
    assert float(res.power) == pytest.approx(0.004, rel=1e-9)


# --------------------------------------------------------------------------------------------
# budgets and settings
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "objective, options, words",
    [
        ("rotation", {}, "multiplies the rotation per period by k"),
        ("pose", {"target": [0.1, 0.0, 0.0]}, "repeats the period's motion k times"),
        ("circle", {"radius": 1.0}, "multiplies the speed along the circle by k"),
    ],
)
def test_an_amplitude_budget_is_refused_for_motion_objectives(objective, options, words):
    with pytest.raises(ParameterError, match="ill posed") as err:
        _problem(objective, budget="amplitude", budget_value=1.0, objective_options=options)
    assert err.value.parameter == "budget" and words in str(err.value)
    # fixed amplitudes (the phase family) are well posed as they are
    Problem(
        robot=ROBOT, eps=0.1, fixed_stroke=STROKE, budget_value=1.0, Phi_bounds=(0.5, 2.5),
        rho_bounds=(0.1, 10.0), objective=objective, stroke="phase", objective_options=options,
    )  # fmt: skip


@pytest.mark.parametrize(
    "objective, options, parameter, words",
    [
        ("drift", {"sign": 1}, "sign", "sign applies only to objective = 'rotation'"),
        ("rotation", {"radius": 1.0}, "radius", "radius applies only to objective = 'circle'"),
        ("rotation", {"sign": 0.5}, "sign", "sign must be 1 (counter-clockwise"),
        ("rotation", {"sign": True}, "sign", "sign must be a number"),
        ("pose", {}, "target", "target is required for objective = 'pose'"),
        ("pose", {"target": [1.0, 2.0]}, "target", "target must be an array of 3 numbers"),
        ("pose", {"target": [0, 0, 0]}, "target", "target must differ from the start pose"),
        ("pose", {"target": [1, 0, 0], "periods": 0}, "periods", "periods must be an integer in"),
        ("pose", {"target": [1, 0, 0], "periods": 2.0}, "periods", "periods must be an integer"),
        ("circle", {}, "radius", "radius is required"),
        ("circle", {"radius": -1.0}, "radius", "radius must be > 0"),
    ],
)
def test_bad_settings_are_refused_naming_the_key(objective, options, parameter, words):
    with pytest.raises(ParameterError) as err:
        _problem(objective, objective_options=options)
    assert err.value.parameter == parameter and words in str(err.value), str(err.value)


def _config(objective: dict) -> dict:
    return {
        "robot": {"kind": "steering_v", "Phi": 1.2, "radii": [1.0, 0.8, 1.3], "delta": 0.05},
        "stroke": {"eps": 0.1, "initial": "coefficients", "cos": [[1.0], [0.0], [0.0], [0.5]],
                   "sin": [[0.0], [1.0], [0.8], [0.0]]},
        "model": {"hydro": "rpy", "samples": SAMPLES},
        "objective": {"stroke": "fourier", "budget": "power"} | objective,
    }  # fmt: skip


@pytest.mark.parametrize(
    "objective, message",
    [
        ({"kind": "drift", "sign": -1},
         '[objective] sign = -1: applies only to kind = "rotation", not "drift"'),
        ({"kind": "rotation", "target": [1, 0, 0]},
         '[objective] target = [1, 0, 0]: applies only to kind = "pose", not "rotation"'),
        ({"kind": "pose"}, '[objective] target: required for kind = "pose": the pose [x, y'),
        ({"kind": "pose", "target": [1, 0, "a"]}, "[objective] target = [1, 0, \"a\"]: must be"),
        ({"kind": "rotation", "sign": 2}, "[objective] sign = 2: must be 1 (counter-clockwise"),
        ({"kind": "circle"}, '[objective] radius: required for kind = "circle"'),
        ({"kind": "circle", "radius": 0}, "[objective] radius = 0: must be > 0 (units of L)"),
        ({"kind": "rotation", "budget": "amplitude"},
         '[objective] budget = "amplitude": objective = "rotation" with a free Fourier'),
    ],
)  # fmt: skip
def test_config_keys_are_checked_by_the_objective(objective, message):
    with pytest.raises(ConfigError) as err:
        parse_config(_config(objective), "c.toml")
    assert str(err.value).startswith(f"c.toml: {message}"), str(err.value)


def test_config_settings_are_echoed_with_their_defaults():
    cfg = parse_config(_config({"kind": "pose", "target": [0.01, 0, 0.1]}))
    assert cfg.objective.options == (("target", (0.01, 0.0, 0.1)), ("periods", 1))
    echoed = cfg.to_dict()["objective"]
    assert echoed["target"] == [0.01, 0.0, 0.1] and echoed["periods"] == 1
    assert parse_config(cfg.to_dict()) == cfg
    assert "sign" not in parse_config(_config({"kind": "drift"})).to_dict()["objective"]


# --------------------------------------------------------------------------------------------
# straight or turning: the tolerance
# --------------------------------------------------------------------------------------------


def test_rounding_rotation_is_straight_and_a_small_real_one_turns():
    """A mirror-symmetric steering V turns by ~1e-17 rad per period (rounding), which must not
    put it on a circle of radius 1e16 L; a small real rotation (eps = delta = 1e-3, O(1e-9)
    rad) still turns."""
    symmetric = vswim.FourierStroke(
        cos=[[1.0], [1.0], [0.0], [0.0]], sin=[[0.0], [0.0], [1.0], [1.0]]
    )
    robot = vswim.SteeringVRobot(1.2, radii=(1.0, 1.0, 1.0), delta=0.05)
    straight = vswim.simulate(robot, symmetric, eps=0.2, hydro="rpy", samples=SAMPLES)
    assert 0 < abs(float(straight.rotation)) < 1e-15  # rounding, not zero
    assert not bool(turns(straight)) and np.isinf(float(circle_radius(straight)))
    traj = vswim.trajectory(straight, 3)
    assert np.isinf(float(traj.radius)) and np.all(np.isnan(np.asarray(traj.centre)))

    small = vswim.SteeringVRobot(1.2, radii=(1.0, 0.8, 1.3), delta=1e-3)
    result = vswim.simulate(small, STROKE, eps=1e-3, hydro="rpy", samples=SAMPLES)
    limit = STRAIGHT_TOLERANCE * 2 * np.pi * float(np.max(np.abs(result.body_velocity)))
    assert abs(float(result.rotation)) > 1e3 * limit
    d, dalpha = np.asarray(result.displacement), float(result.rotation)
    expected = np.hypot(*d) / (2 * abs(np.sin(dalpha / 2)))
    assert float(circle_radius(result)) == pytest.approx(expected, rel=1e-12)


# --------------------------------------------------------------------------------------------
# result.json and sweeps
# --------------------------------------------------------------------------------------------


def test_evaluate_writes_the_lab_frame_motion(tmp_path):
    from vswim.app.run import evaluate as evaluate_run

    cfg = parse_config(_config({"kind": "rotation"}))
    done = evaluate_run(cfg, tmp_path, no_figures=True)
    payload = json.loads((tmp_path / "result.json").read_text())
    rotation, d = float(done.result.rotation), np.asarray(done.result.displacement)
    assert payload["rotation"] == rotation and payload["displacement"] == d.tolist()
    assert payload["angular_velocity"] == pytest.approx(rotation / (2 * np.pi), rel=1e-15)
    expected = np.hypot(*d) / (2 * abs(np.sin(rotation / 2)))
    assert payload["circle_radius"] == pytest.approx(expected, rel=1e-12)
    straight = parse_config(
        {"robot": {"kind": "v", "delta": 0.01}, "stroke": {"eps": 0.05}, "model": {"samples": 32}}
    )
    payload = evaluate_run(straight, tmp_path / "v", no_figures=True).payload
    assert payload["circle_radius"] is None or np.isinf(payload["circle_radius"])
    text = json.loads((tmp_path / "v" / "result.json").read_text())
    assert text["circle_radius"] is None and text["rotation"] == 0.0


def _sweep_doc(axes: dict) -> dict:
    return {
        "sweep": {"mode": "evaluate", "axes": axes},
        "robot": {"kind": "steering_v", "Phi": 1.0, "radii": [1.0, 1.0, 1.0], "delta": 0.05},
        "stroke": {"eps": 0.1, "initial": "harmonic", "theta": 1.0},
        "model": {"hydro": "rpy", "samples": 16},
    }


def test_sweep_maps_rotation_over_lag_and_a_radius(tmp_path):
    spec = sweep.parse_sweep(
        _sweep_doc(
            {"theta": [0.5, 1.5], "radii_2": {"low": 0.5, "high": 2.0, "num": 3, "scale": "log"}}
        )
    )
    assert spec.names == ("theta", "radii_2")
    assert {"rotation", "angular_velocity", "circle_radius"} <= set(spec.fields)
    result = sweep.run_sweep(spec, tmp_path, figures=True)
    assert result is not None
    rotation, radius = result.fields["rotation"][0], result.fields["circle_radius"][0]
    for i, theta in enumerate((0.5, 1.5)):
        for j, r2 in enumerate((0.5, 1.0, 2.0)):
            robot = vswim.SteeringVRobot(1.0, radii=(1.0, 1.0, r2), delta=0.05)
            stroke = vswim.FourierStroke(
                cos=[[1.0], [np.cos(theta)], [0.0], [0.0]],
                sin=[[0.0], [np.sin(theta)], [0.0], [0.0]],
            )
            direct = vswim.simulate(robot, stroke, eps=0.1, hydro="rpy", samples=16)
            assert rotation[i, j] == pytest.approx(float(direct.rotation), rel=1e-10)
            assert radius[i, j] == pytest.approx(float(circle_radius(direct)), rel=1e-10)
    np.testing.assert_allclose(
        result.fields["angular_velocity"][0], rotation / (2 * np.pi), rtol=1e-15
    )
    described = result.description
    assert described["fields"]["efficiency"] == "E = 3 V^2 / P"
    assert described["rotation_summary"][0]["max"]["at"]["theta"] == 1.5
    assert {"rotation_map.png", "curvature_map.png"} <= set(described["figures"])


def test_sweep_entry_axes_name_the_robot_and_the_efficiency_its_radii():
    with pytest.raises(ConfigError, match=r"\[sweep.axes\] radii_3 = \[1.0, 2.0\]: unknown key"):
        sweep.parse_sweep(_sweep_doc({"radii_3": [1.0, 2.0]}), "s.toml")
    doc = _sweep_doc({"radii_0": {"low": 0.5, "high": 2.0}, "radii_1": {"low": 0.5, "high": 2.0}})
    doc["sweep"] |= {"kind": "random", "points": 64}
    coords = sweep.parse_sweep(doc).coordinates(0, 64)
    # two entry axes draw independent streams
    assert abs(np.corrcoef(coords["radii_0"], coords["radii_1"])[0, 1]) < 0.5
