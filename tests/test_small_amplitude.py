"""The small-amplitude theory of any robot against the paper, Golestanian & Ajdari, the exact
simulation (the eps^3 slope) and the gradient optimiser."""

import jax
import numpy as np
import pytest

import vswim
from vswim import analytic, small_amplitude
from vswim._checks import ParameterError
from vswim.objectives import Problem, decode, random_parameters
from vswim.optimise import Optimiser, optimise

COUPLING = {"paper": 1.0, "oseen": 0.5, "rpy": 0.5}


def u_paper(Phi, rho):
    """The paper's eq. V, typed in from the paper."""
    s, c = np.sin(Phi), np.cos(Phi)
    return 3 * rho / (2 * (1 + 2 * rho) ** 3) * (4 * s * (1 - 6 * rho * c**2) + rho / s**2)


def golden_max(f, a, b, iterations=80):
    g = (np.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return 0.5 * (a + b), f(0.5 * (a + b))


@pytest.mark.parametrize("hydro", ["paper", "oseen", "rpy"])
@pytest.mark.parametrize(("Phi", "rho"), [(np.pi / 2, 0.27), (0.7, 1.6), (2.2, 0.05)])
def test_v_robot_curvature_is_the_papers_drift_function(hydro, Phi, rho):
    """V = 2 eps^2 delta U <l~ phi~_tau>: the curvature's x component is 2 delta U (times the
    model's coupling), and a mirror-symmetric robot neither rotates nor drifts sideways."""
    delta = 1e-6
    f = np.asarray(small_amplitude.curvature(vswim.VRobot(Phi, rho, delta), hydro))
    expected = COUPLING[hydro] * 2 * delta * u_paper(Phi, rho)
    assert f[0, 0, 1] == pytest.approx(expected, rel=2e-5)
    assert f[0, 1, 0] == pytest.approx(-expected, rel=2e-5)
    assert np.max(np.abs(f[1:])) < 1e-12 * abs(expected)


def test_power_metric_is_the_papers_power():
    """Eq. P4 (the power at leading order, the same in every model)."""
    stroke = vswim.FourierStroke(cos=[[1.0, 0.3], [0.2, 0.5]], sin=[[0.1, 0.4], [1.0, -0.2]])
    Phi, rho, eps = 1.2, 0.4, 0.1
    k2 = np.array([1.0, 4.0])
    c, s = np.asarray(stroke.cos), np.asarray(stroke.sin)
    ll = 0.5 * np.sum(k2 * (c[0] ** 2 + s[0] ** 2))
    pp = 0.5 * np.sum(k2 * (c[1] ** 2 + s[1] ** 2))
    lp = 0.5 * np.sum(k2 * (c[0] * c[1] + s[0] * s[1]))
    mixed = ll * np.sin(Phi) ** 2 + pp * np.cos(Phi) ** 2 + 2 * lp * np.sin(Phi) * np.cos(Phi)
    p4 = 6 * eps**2 * rho / (1 + 2 * rho) ** 2 * (ll + pp + 2 * rho * mixed)
    for hydro in ("paper", "rpy"):
        robot = vswim.VRobot(Phi, rho, 1e-6)
        assert float(small_amplitude.mean_power(robot, stroke, eps, hydro)) == pytest.approx(
            p4, rel=1e-5
        )
        g = np.asarray(small_amplitude.power_metric(robot, hydro))
        assert np.all(np.linalg.eigvalsh(g) > 0)


@pytest.mark.parametrize(
    ("radii", "rest"), [((1.0, 1.0, 1.0), (1.0, 1.0)), ((0.6, 1.5, 0.9), (0.7, 1.3))]
)
def test_linear_robot_curvature_is_golestanian_ajdari(radii, rest):
    """K = 3 a1 a2 a3 / (a1 + a2 + a3)^2 [1/L1^2 + 1/L2^2 - 1/(L1 + L2)^2] with Oseen coupling:
    the drift is K <l1 dl2/dt>, so the curvature is K (7 a / (12 L^2) for equal spheres)."""
    delta = 1e-6
    robot = vswim.LinearRobot(delta, radii=radii, rest_lengths=rest)
    r = np.array(radii) / np.mean(radii)
    length = np.array(rest) / np.mean(rest)
    a = 2 * delta / 3 * r
    k = (
        3
        * np.prod(a)
        / np.sum(a) ** 2
        * (1 / length[0] ** 2 + 1 / length[1] ** 2 - 1 / np.sum(length) ** 2)
    )
    f = np.asarray(small_amplitude.curvature(robot, "oseen"))
    assert f[0, 0, 1] == pytest.approx(k, rel=1e-5)
    if radii == (1.0, 1.0, 1.0):
        assert k == pytest.approx(7 * (2 * delta / 3) / 12)  # 7/36 eps^2 delta sin(theta)


TURNING = vswim.SteeringVRobot(1.3, radii=(1.0, 0.7, 1.3), delta=0.05)
#: two modes, so that no time shift maps the stroke onto its negative (that would cancel the
#: eps^3 term and hide the slope)
TURNING_STROKE = vswim.FourierStroke(
    cos=[[1.0, 0.2], [0.0, 0.3], [0.3, 0.0], [0.0, 0.5]],
    sin=[[0.0, 0.1], [1.0, 0.0], [0.5, 0.2], [-0.4, 0.1]],
)


def _motion_errors(bracket):
    f = np.asarray(small_amplitude.curvature(TURNING, "rpy", bracket=bracket))
    areas = np.asarray(small_amplitude.loop_areas(TURNING_STROKE))
    errors = []
    for eps in (0.02, 0.01, 0.005):
        res = vswim.simulate(TURNING, TURNING_STROKE, eps=eps, hydro="rpy", samples=64)
        exact = np.r_[np.asarray(res.displacement), float(res.rotation)]
        theory = 0.5 * eps**2 * np.einsum("cjk,jk->c", f, areas)
        errors.append(np.max(np.abs(exact - theory)) / np.max(np.abs(exact)))
    return np.array(errors)


def test_turning_robot_net_motion_error_falls_like_eps_cubed():
    """The SE(2) net motion (displacement and rotation) of a steering V from the curvature,
    bracket included, against the exact simulation: the relative error halves with eps, so the
    absolute error falls like eps^3; without the Lie bracket it does not fall at all."""
    errors = _motion_errors(bracket=True)
    slopes = np.diff(np.log(errors)) / np.diff(np.log([0.02, 0.01, 0.005]))
    assert np.all(np.abs(slopes + 2 - 3) < 0.1), slopes + 2  # error / eps^2 ~ eps
    without = _motion_errors(bracket=False)
    assert np.all(without > 10 * errors)
    assert without[-1] > 0.5 * without[0]


def test_net_motion_matches_loop_area_formula_for_the_paper_stroke():
    """net_motion for the paper's harmonic stroke (loop area pi) is pi eps^2 F_12."""
    robot = vswim.VRobot(np.pi / 2, 0.27, 1e-6)
    stroke = vswim.harmonic_stroke(np.pi / 2)
    motion = np.asarray(small_amplitude.net_motion(robot, stroke, 0.1, "paper"))
    drift = float(small_amplitude.small_amplitude_drift(robot, stroke, 0.1, "paper"))
    v = 0.1**2 * 1e-6 * u_paper(np.pi / 2, 0.27)  # eq. VV at theta = pi/2
    assert motion[0] == pytest.approx(2 * np.pi * v, rel=1e-5)
    assert drift == pytest.approx(v, rel=1e-5)


def test_curvature_is_differentiable_in_the_geometry():
    def f_x(Phi):
        return small_amplitude.curvature(vswim.VRobot(Phi, 0.4, 1e-3), "rpy")[0, 0, 1]

    grad = float(jax.grad(f_x)(1.1))
    h = 1e-5
    fd = (float(f_x(1.1 + h)) - float(f_x(1.1 - h))) / (2 * h)
    assert grad == pytest.approx(fd, rel=1e-6)


# --- certificates ------------------------------------------------------------------------


def test_power_certificate_is_the_v_robots_closed_form():
    """At fixed power, sigma_max P0 / 2 is the V-robot's 2 delta |U| P0 lambda_max(Q^-1 J)."""
    robot = vswim.VRobot(1.1, 0.5, 1e-6)
    best = small_amplitude.best_at_power(robot, 2e-3, hydro="paper", eps=0.1, bracket=False)
    expected = float(analytic.max_drift_at_power(1.1, 0.5, 1e-6, 2e-3, "paper"))
    assert best.velocity == pytest.approx(expected, rel=1e-5)
    assert best.power == pytest.approx(2e-3, rel=1e-12)
    # the optimal stroke simulated: the drift and power of the certificate
    res = vswim.simulate(robot, best.stroke, eps=0.1, hydro="paper", samples=64)
    assert float(res.drift) == pytest.approx(best.velocity, rel=1e-3)


def test_paper_efficiency_at_equal_amplitudes_and_with_the_split_free():
    """The paper's best efficiency 0.885 eps^2 delta^2 (Phi = pi/2, rho = 0.154, quoted as 0.89)
    from the curvature and the power metric alone, and the higher free-split value (Oseen:
    0.2215 at equal amplitudes, 0.2225 free, so a gain of 0.45 %)."""
    eps, delta = 0.1, 1e-6
    unit = eps**2 * delta**2

    def value(rho, stroke, hydro="paper", **kw):
        pb = Problem(
            robot=vswim.VRobot(np.pi / 2, rho, delta), eps=eps,
            fixed_stroke=vswim.harmonic_stroke(np.pi / 2), budget_value=np.sqrt(2.0),
            Phi_bounds=(0.5, 2.5), rho_bounds=(0.01, 10.0), objective="efficiency",
            stroke=stroke, hydro=hydro, **kw,
        )  # fmt: skip
        return small_amplitude.problem_optimum(pb, pb.robot)["value"] / unit

    rho, equal = golden_max(lambda r: value(r, "phase"), 0.05, 0.5, 40)
    assert equal == pytest.approx(0.885, abs=5e-4)
    assert rho == pytest.approx(0.154, abs=1e-3)
    free = value(rho, "fourier", budget="amplitude", modes=2)
    assert value(rho, "harmonic") == pytest.approx(free, rel=1e-9)
    assert free / equal - 1 == pytest.approx(0.2225 / 0.2215 - 1, abs=5e-4)
    # the Oseen coupling is half the paper's, so the efficiency a quarter
    assert value(rho, "phase", "oseen") == pytest.approx(equal / 4, rel=1e-5)


def test_amplitude_certificate_is_the_v_robots_best_split():
    robot = vswim.VRobot(1.1, 0.5, 1e-6)
    best = small_amplitude.best_efficiency_at_amplitude(robot, 1.3, hydro="rpy", eps=0.1)
    _, _, expected = analytic.best_split_efficiency(1.1, 0.5, 1e-6, 0.1, 1.3, "rpy")
    assert best.efficiency == pytest.approx(float(expected), rel=1e-5)
    c, s = np.asarray(best.stroke.cos), np.asarray(best.stroke.sin)
    assert np.sqrt(np.sum(c**2 + s**2)) == pytest.approx(1.3)


def test_optimiser_reaches_the_certificate_of_a_four_sphere_chain():
    """At small eps the gradient optimiser over all three arms' coefficients reaches the
    eigenvalue bound of a four-sphere chain's drift at fixed power, and does not beat it."""
    robot = vswim.LinearRobot(0.05, radii=(1.0, 0.8, 1.2, 1.0), rest_lengths=(1.0, 1.2, 0.8))
    stroke = vswim.FourierStroke(cos=np.eye(3)[:, :1], sin=np.roll(np.eye(3), 1, 0)[:, :1])
    pb = Problem(
        robot=robot, eps=0.01, fixed_stroke=stroke, budget_value=1e-4,
        Phi_bounds=(0.5, 2.5), rho_bounds=(0.1, 10.0), objective="drift",
        stroke="fourier", budget="power", modes=1, hydro="rpy", samples=16,
    )  # fmt: skip
    res = optimise(pb, random_parameters(pb, jax.random.key(0), 4), Optimiser("lbfgs", steps=150))
    found, found_stroke = decode(pb, res.best_params)
    reached = float(vswim.simulate(found, found_stroke, eps=0.01, hydro="rpy", samples=64).drift)
    bound = small_amplitude.problem_optimum(pb, robot)["value"]
    assert reached / bound == pytest.approx(1.0, abs=2e-3)
    assert robot.small_amplitude_optimum(pb)["value"] == bound  # what result.json reports


def test_steering_v_body_frame_drift_is_unbounded_at_fixed_power():
    """Turning both arms of the steering V the same way about the apex is a rigid rotation: it
    costs no power and moves nothing in the lab (the lab-frame curvature vanishes on it), but it
    turns the body frame, so the body-frame mean <U_x> has no bound at fixed power."""
    g = np.asarray(small_amplitude.power_metric(TURNING, "rpy"))
    rigid = np.array([0.0, 0.0, 1.0, -1.0]) / np.sqrt(2.0)
    assert np.linalg.norm(g @ rigid) < 1e-12 * np.linalg.norm(g)
    lab = np.asarray(small_amplitude.curvature(TURNING, "rpy"))
    assert np.max(np.abs(np.einsum("cjk,k->cj", lab, rigid))) < 1e-12 * np.max(np.abs(lab))
    with pytest.raises(ParameterError, match="unbounded"):
        small_amplitude.best_at_power(TURNING, 1e-4, direction="x", hydro="rpy", bracket=False)
    for direction in ("x", "y", "rotation"):  # lab frame: bounded, on the range of G
        best = small_amplitude.best_at_power(TURNING, 1e-4, direction=direction, hydro="rpy")
        z = np.asarray(best.stroke.cos)[:, 0] - 1j * np.asarray(best.stroke.sin)[:, 0]
        assert abs(np.vdot(rigid, z)) < 1e-9 * np.linalg.norm(z)
        assert best.power == pytest.approx(1e-4)


def test_problem_optimum_is_none_where_no_certificate_applies():
    pb = Problem(
        robot=TURNING, eps=0.01, fixed_stroke=TURNING_STROKE, budget_value=1.0,
        Phi_bounds=(0.5, 2.5), rho_bounds=(0.1, 10.0), objective="drift", stroke="phase",
        hydro="rpy",
    )  # fmt: skip
    assert small_amplitude.problem_optimum(pb, TURNING) is None  # 4 rows: no phase family


def test_direction_is_checked():
    with pytest.raises(ParameterError, match="direction"):
        small_amplitude.best_at_power(TURNING, 1.0, direction="z")


def test_curvature_map_is_the_curvature_over_the_grid(tmp_path):
    """At q0 the map is the curvature; elsewhere it is the curvature of the robot whose rest
    shape is that point (a V-robot with a different Phi: F depends on q only through it)."""
    robot = vswim.VRobot(np.pi / 2, 0.27, 0.01)
    grid_l, grid_phi = np.array([0.9, 1.0]), np.array([1.2, np.pi / 2])
    values = small_amplitude.curvature_map(robot, (0, 1), (grid_l, grid_phi), hydro="rpy")
    f0 = np.asarray(small_amplitude.curvature(robot, "rpy"))
    assert values[1, 1] == pytest.approx(f0[0, 0, 1], rel=1e-12)
    other = np.asarray(small_amplitude.curvature(vswim.VRobot(1.2, 0.27, 0.01), "rpy"))
    assert values[0, 1] == pytest.approx(other[0, 0, 1], rel=1e-10)
    from vswim.app.plots import plot_curvature_map

    best = small_amplitude.best_at_power(robot, 1e-3, hydro="rpy", eps=0.2)
    fig = plot_curvature_map(
        robot, "rpy", vswim.harmonic_stroke(np.pi / 2), 0.2, tmp_path / "c.png",
        optimum=best.stroke,
    )  # fmt: skip
    assert (tmp_path / "c.png").stat().st_size > 10_000
    assert fig._repr_png_().startswith(b"\x89PNG")  # a notebook draws it inline
