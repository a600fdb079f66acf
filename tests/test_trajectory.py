"""Trajectories over many periods (docs/model.md §5): the exact SE(2) composition against an
independent time integration of the body velocities, the circle of a turning robot, and a
straight swimmer."""

import numpy as np
import pytest

import vswim

PERIODS = 5


@pytest.fixture(scope="module")
def turning():
    robot = vswim.SteeringVRobot(1.2, radii=(1.0, 0.7, 1.3), delta=0.05)
    stroke = vswim.FourierStroke(
        cos=[[1.0, 0.2], [0.0, 0.0], [0.0, 0.3], [0.5, 0.0]],
        sin=[[0.0, 0.0], [1.0, 0.1], [0.8, 0.0], [0.0, 0.2]],
    )
    return vswim.simulate(robot, stroke, eps=0.3, hydro="rpy", samples=64)


def _fourier(values: np.ndarray):
    """The trigonometric interpolant of uniform samples on ``[0, 2 pi)`` (Nyquist dropped)."""
    n = values.shape[0]
    c = np.fft.fft(values, axis=0) / n
    k = np.fft.fftfreq(n, d=1.0 / n)
    keep = np.abs(k) < n / 2

    def at(t: float) -> np.ndarray:
        return np.real(np.tensordot(np.exp(1j * k[keep] * t), c[keep], axes=1))

    return at


def _rk4_poses(result, periods: int, steps_per_period: int = 400) -> np.ndarray:
    """Integrate ``dalpha/dt = Omega``, ``d(x, y)/dt = Rot(alpha) (U_x, U_y)`` with RK4 from
    the Fourier series of the sampled body velocity; the pose at the end of each period."""
    u = _fourier(np.asarray(result.body_velocity))

    def rate(t: float, pose: np.ndarray) -> np.ndarray:
        ux, uy, omega = u(t)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        return np.array([c * ux - s * uy, s * ux + c * uy, omega])

    h = 2.0 * np.pi / steps_per_period
    pose, t, out = np.zeros(3), 0.0, [np.zeros(3)]
    for _ in range(periods):
        for _ in range(steps_per_period):
            k1 = rate(t, pose)
            k2 = rate(t + h / 2, pose + h / 2 * k1)
            k3 = rate(t + h / 2, pose + h / 2 * k2)
            k4 = rate(t + h, pose + h * k3)
            pose = pose + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        out.append(pose)
    return np.array(out)


def test_composition_matches_time_integration(turning):
    traj = vswim.trajectory(turning, PERIODS)
    assert traj.poses.shape == (PERIODS + 1, 3)
    n, n_spheres = turning.positions.shape[:2]
    assert traj.positions.shape == (PERIODS * n, n_spheres, 2)
    assert traj.origin.shape == (PERIODS * n, 2) and traj.tau.shape == (PERIODS * n,)
    np.testing.assert_array_equal(traj.poses[0], [0.0, 0.0, 0.0])
    assert abs(float(turning.rotation)) > 1e-3  # it turns visibly
    reference = _rk4_poses(turning, PERIODS)
    scale = float(np.max(np.abs(reference[:, :2])))
    np.testing.assert_allclose(traj.poses[:, 2], reference[:, 2], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(traj.poses[:, :2], reference[:, :2], rtol=0, atol=1e-6 * scale)
    # the within-period path is continuous across period ends and starts each period at g_k
    np.testing.assert_allclose(traj.origin[::n], traj.poses[:-1, :2], atol=1e-15)
    np.testing.assert_allclose(traj.heading[::n], traj.poses[:-1, 2], atol=1e-15)
    np.testing.assert_allclose(np.diff(traj.tau), 2 * np.pi / n, rtol=1e-12)


def test_period_ends_lie_on_the_circle(turning):
    traj = vswim.trajectory(turning, 12)
    radius, centre = float(traj.radius), np.asarray(traj.centre)
    d, dalpha = np.asarray(turning.displacement), float(turning.rotation)
    assert radius == pytest.approx(np.hypot(*d) / (2 * abs(np.sin(dalpha / 2))), rel=1e-14)
    distance = np.hypot(*(np.asarray(traj.poses[:, :2]) - centre).T)
    np.testing.assert_allclose(distance, radius, rtol=1e-10)


def test_straight_swimmer():
    robot = vswim.VRobot(1.2, rho=0.3, delta=0.01)
    result = vswim.simulate(robot, vswim.harmonic_stroke(np.pi / 2), eps=0.1, samples=32)
    traj = vswim.trajectory(result, 4)
    np.testing.assert_array_equal(traj.poses[:, 2], 0.0)
    np.testing.assert_array_equal(traj.poses[:, 1], 0.0)
    v = float(result.drift)
    np.testing.assert_allclose(traj.poses[:, 0], np.arange(5) * 2 * np.pi * v, rtol=1e-12)
    assert np.isinf(float(traj.radius)) and np.all(np.isnan(np.asarray(traj.centre)))


def test_bad_periods_are_named(turning):
    with pytest.raises(ValueError, match="periods must be at least 1"):
        vswim.trajectory(turning, 0)
    with pytest.raises(TypeError, match="periods must be an integer"):
        vswim.trajectory(turning, 2.5)


def test_evaluate_writes_the_trajectory(tmp_path):
    from vswim.app.config import parse_config
    from vswim.app.run import evaluate

    cfg = parse_config(
        {
            "robot": {"kind": "steering_v", "Phi": 1.2, "radii": [1.0, 0.7, 1.3], "delta": 0.05},
            "stroke": {
                "eps": 0.3, "initial": "coefficients",
                "cos": [[1.0], [0.0], [0.0], [0.5]], "sin": [[0.0], [1.0], [0.8], [0.0]],
            },
            "model": {"hydro": "rpy", "samples": 32},
            "objective": {"kind": "drift", "stroke": "fourier", "budget": "power"},
        }
    )  # fmt: skip
    done = evaluate(cfg, tmp_path, periods=3)
    assert {"trajectory.npz", "trajectory.png"} <= set(done.files)
    entry = done.payload["trajectory"]
    expected = vswim.trajectory(done.result, 3)
    np.testing.assert_array_equal(entry["final_pose"], np.asarray(expected.poses[-1]))
    assert entry["circle_radius"] == float(expected.radius)
    with np.load(tmp_path / "trajectory.npz") as npz:
        np.testing.assert_array_equal(npz["poses"], np.asarray(expected.poses))
    assert (tmp_path / "trajectory.png").read_bytes()[:4] == b"\x89PNG"
