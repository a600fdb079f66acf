"""Trees of spheres described by data (``vswim.TreeRobot``, docs/model.md §5).

Every reference comes from another computation: the steering V's own positions (sphere 2 at
``l2 (cos phi2, -sin phi2)``, written out in its module), the V-robot's mirror-symmetric
closed-form solve, the linear chain's axial ``n x n`` solve, the same physical robot described
from another root sphere (whose frame differs by a fixed rotation and a moving origin, worked
out by hand below), central finite differences, and geometry written out by hand.
"""

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
from vswim._checks import ParameterError, ParameterTypeError
from vswim.app.config import ConfigError, build_robot, parse_config

SAMPLES = 32
MODELS = ("paper", "oseen", "rpy")
FIELDS = ("drift", "power", "body_velocity", "rotation", "displacement")
V_DRIVEN = ("length 1", "length 2", "angle 1", "angle 2")


def _relative(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a)))


def _steering_tree(Phi, radii, delta):
    """The steering V as a tree: arm 2's angle measured clockwise."""
    return vswim.TreeRobot(
        radii=radii, arms=((0, 1), (0, 2)), driven=V_DRIVEN, rest_angles=(Phi, Phi),
        clockwise=(2,), delta=delta,
    )  # fmt: skip


TURNING_STROKE = vswim.FourierStroke(
    cos=[[1.0, 0.1], [0.2, 0.0], [0.0, 0.3], [0.5, 0.0]],
    sin=[[0.0, 0.0], [0.8, 0.2], [1.0, 0.0], [-0.3, 0.1]],
)


@pytest.mark.parametrize("hydro", MODELS)
def test_steering_v_is_a_tree(hydro):
    radii, Phi, delta = (1.0, 0.7, 1.3), 1.1, 0.02
    want = vswim.simulate(
        vswim.SteeringVRobot(Phi, radii=radii, delta=delta), TURNING_STROKE, eps=0.2,
        hydro=hydro, samples=SAMPLES,
    )  # fmt: skip
    got = vswim.simulate(
        _steering_tree(Phi, radii, delta), TURNING_STROKE, eps=0.2, hydro=hydro, samples=SAMPLES
    )
    assert abs(float(want.rotation)) > 1e-3  # it turns
    worst = max(_relative(getattr(got, name), getattr(want, name)) for name in FIELDS)
    print(f"{hydro}: largest relative difference tree vs steering V {worst:.3g}")
    assert worst < 1e-12


@pytest.mark.parametrize("hydro", MODELS)
def test_symmetric_tree_is_the_paper_v_robot(hydro):
    """The mirror-symmetric tree (``R1 = R2``, equal rows per arm) is the V-robot, whose force
    balance is solved in closed form (another code path than the tree's general solve)."""
    Phi, rho, delta = 1.2, 0.4, 0.01
    c, s = np.array([[0.6, -0.2], [0.3, 0.25]]), np.array([[0.1, 0.3], [-0.7, 0.15]])
    v = vswim.simulate(
        vswim.VRobot(Phi, rho, delta), vswim.FourierStroke(c, s), eps=0.2, hydro=hydro,
        samples=SAMPLES,
    )  # fmt: skip
    rows = [0, 0, 1, 1]  # l~1 = l~2 = l~, phi~1 = phi~2 = phi~
    tree = vswim.simulate(
        _steering_tree(Phi, (1.0, rho, rho), delta), vswim.FourierStroke(c[rows], s[rows]),
        eps=0.2, hydro=hydro, samples=SAMPLES,
    )  # fmt: skip
    worst = 0.0
    for name in ("drift", "power", "body_velocity", "displacement"):
        diff = _relative(getattr(tree, name), getattr(v, name))
        # the drift is a mean of U_x much smaller than U_x: its rounding is larger relative to it
        assert diff < (5e-12 if name in ("drift", "displacement") else 1e-12), (name, diff)
        worst = max(worst, diff)
    assert abs(float(tree.rotation)) < 1e-14
    print(f"{hydro}: largest relative difference tree vs V-robot {worst:.3g}")


CHAINS = {
    "three unequal": ((0.8, 1.5, 0.7), (0.7, 1.3), vswim.harmonic_stroke(1.1)),
    "four unequal": (
        (1.0, 1.4, 0.8, 1.2), (1.0, 0.8, 1.2),
        vswim.FourierStroke(cos=[[1.0], [0.0], [-1.0]], sin=[[0.0], [1.0], [0.0]]),
    ),
}  # fmt: skip


@pytest.mark.parametrize("hydro", MODELS)
@pytest.mark.parametrize("chain", list(CHAINS))
def test_linear_chain_is_a_tree(hydro, chain):
    radii, lengths, stroke = CHAINS[chain]
    n = len(radii)
    want = vswim.simulate(
        vswim.LinearRobot(0.05, radii=radii, rest_lengths=lengths), stroke, eps=0.2,
        hydro=hydro, samples=SAMPLES,
    )  # fmt: skip
    tree = vswim.TreeRobot(
        radii=radii, arms=[(i, i + 1) for i in range(n - 1)], rest_lengths=lengths,
        driven=[f"length {j}" for j in range(1, n)], delta=0.05,
    )  # fmt: skip
    got = vswim.simulate(tree, stroke, eps=0.2, hydro=hydro, samples=SAMPLES)
    worst = 0.0
    for name in ("drift", "power", "body_velocity", "displacement"):
        diff = _relative(getattr(got, name), getattr(want, name))
        assert diff < (5e-12 if name in ("drift", "displacement") else 1e-12), (name, diff)
        worst = max(worst, diff)
    assert abs(float(got.rotation)) < 1e-14
    print(f"{chain}, {hydro}: largest relative difference tree vs linear robot {worst:.3g}")


# --- a four-sphere tree that turns --------------------------------------------------------------

#: A Y: a stem 0-1 along the body axis, two branches at sphere 1 at +-1.2 rad from it; the stroke
#: drives the stem's length and the branches' angles.
Y_RADII = (1.0, 1.2, 0.8, 1.0)
Y_STROKE = vswim.FourierStroke(cos=[[1.0], [0.0], [0.5]], sin=[[0.0], [1.0], [0.0]])
Y_DRIVEN = ("length 1", "angle 2", "angle 3")


def _y_robot(radii=Y_RADII, lengths=(1.0, 1.0, 1.0), angles=(0.0, 1.2, -1.2), delta=0.05):
    return vswim.TreeRobot(
        radii=radii, arms=((0, 1), (1, 2), (1, 3)), rest_lengths=lengths, rest_angles=angles,
        driven=Y_DRIVEN, delta=delta,
    )  # fmt: skip


def _y_from_sphere_1():
    """The same robot with old sphere 1 as the root (sphere 0 of this description).

    Spheres renumbered old 1, 0, 2, 3 -> 0, 1, 2, 3. Its body axis points from old sphere 1 to
    old sphere 0: the old frame turned by pi, the stem never turning in it. All three arms now
    leave the root: the stem (arm 1) at angle 0, the branches at their old directions minus pi,
    ``phi2 - pi`` and ``phi3 - pi`` (written ``phi3 + pi``): the same stroke rows drive them.
    """
    r0, r1, r2, r3 = Y_RADII
    return vswim.TreeRobot(
        radii=(r1, r0, r2, r3), arms=((0, 1), (0, 2), (0, 3)), rest_lengths=(1.0, 1.0, 1.0),
        rest_angles=(0.0, 1.2 - math.pi, math.pi - 1.2), driven=Y_DRIVEN, delta=0.05,
    )  # fmt: skip


def test_four_sphere_tree_turns_and_its_motion_does_not_depend_on_the_root():
    a = vswim.simulate(_y_robot(), Y_STROKE, eps=0.2, hydro="rpy", samples=SAMPLES)
    b = vswim.simulate(_y_from_sphere_1(), Y_STROKE, eps=0.2, hydro="rpy", samples=SAMPLES)
    assert abs(float(a.rotation)) > 1e-2 and float(np.hypot(*a.displacement)) > 1e-2
    # the same spheres at every instant, in both lab frames: b's lab frame is a's body frame at
    # tau = 0 turned by pi about a's sphere 1 there (a rigid map, the same for all samples)
    start = np.asarray(a.positions)[0, 1]
    mapped = start - np.asarray(b.positions)[:, [1, 0, 2, 3]]
    np.testing.assert_allclose(mapped, a.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.rotation, a.rotation, rtol=1e-12)
    np.testing.assert_allclose(b.instantaneous_power, a.instantaneous_power, rtol=1e-11)
    # one rigid motion per period: the circle the path follows is the same for both
    np.testing.assert_allclose(
        np.hypot(*b.displacement) / abs(np.sin(float(b.rotation) / 2)),
        # the origin of b is sphere 1 of a, whose displacement per period is
        np.hypot(*(np.asarray(a.positions)[0, 1] - _period_end(a, 1)))
        / abs(np.sin(float(a.rotation) / 2)),
        rtol=1e-9,
    )


def _period_end(result, sphere):
    """Where ``sphere`` is at ``tau = 2 pi``: the rigid motion of the period applied to where it
    was at ``tau = 0`` (the shape is back where it started)."""
    alpha, d = float(result.rotation), np.asarray(result.displacement)
    x = np.asarray(result.positions)[0, sphere]
    return d + np.array([[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]]) @ x


def test_rigidly_turned_description_turns_the_body_velocity():
    """Adding a constant to the angle of the one arm leaving the root turns the whole body in
    its frame: ``(U_x, U_y)`` turn by that angle, ``Omega`` and the power do not change."""
    turn = 0.7
    a = vswim.simulate(_y_robot(), Y_STROKE, eps=0.2, hydro="oseen", samples=SAMPLES)
    b = vswim.simulate(
        _y_robot(angles=(turn, 1.2, -1.2)), Y_STROKE, eps=0.2, hydro="oseen", samples=SAMPLES
    )
    u, w = np.asarray(a.body_velocity), np.asarray(b.body_velocity)
    rotated = np.stack(
        [np.cos(turn) * u[:, 0] - np.sin(turn) * u[:, 1],
         np.sin(turn) * u[:, 0] + np.cos(turn) * u[:, 1]], axis=1,
    )  # fmt: skip
    np.testing.assert_allclose(w[:, :2], rotated, rtol=0, atol=1e-13)
    np.testing.assert_allclose(w[:, 2], u[:, 2], rtol=0, atol=1e-13)
    np.testing.assert_allclose(b.power, a.power, rtol=1e-12)
    np.testing.assert_allclose(b.rotation, a.rotation, rtol=1e-11)


def test_drift_gradients_match_central_differences():
    def drift(radii, lengths, angles):
        robot = _y_robot(radii, lengths, angles)
        return vswim.simulate(robot, Y_STROKE, eps=0.2, hydro="oseen", samples=16).drift

    x0 = (jnp.array(Y_RADII), jnp.array([1.0, 0.9, 1.1]), jnp.array([0.1, 1.2, -1.1]))
    grads = jax.grad(drift, argnums=(0, 1, 2))(*x0)
    h = 1e-5
    for arg, grad in enumerate(grads):
        for i in range(x0[arg].shape[0]):
            up, down = list(x0), list(x0)
            up[arg] = x0[arg].at[i].add(h)
            down[arg] = x0[arg].at[i].add(-h)
            central = (float(drift(*up)) - float(drift(*down))) / (2 * h)
            scale = float(jnp.max(jnp.abs(grad)))
            assert abs(float(grad[i]) - central) < 1e-6 * scale, (arg, i, grad[i], central)


def test_jit_and_vmap_over_radii():
    def rotation(radii):
        return vswim.simulate(_y_robot(radii), Y_STROKE, eps=0.2, hydro="rpy", samples=16).rotation

    batch = jnp.array([Y_RADII, (1.0, 1.0, 1.0, 1.0)])
    turns = jax.jit(jax.vmap(rotation))(batch)
    for radii, turn in zip(batch, turns, strict=True):
        np.testing.assert_allclose(turn, rotation(tuple(map(float, radii))), rtol=1e-12)
    assert abs(float(turns[0])) > 1e-3 and abs(float(turns[1])) > 1e-3


# --- geometry, margins, structure ---------------------------------------------------------------


def test_positions_walk_the_tree():
    robot = _y_robot()
    l1, phi2, phi3 = 1.1, 1.0, -1.4
    b = np.asarray(robot.body_positions(jnp.array([l1, phi2, phi3])))
    want = [[0, 0], [l1, 0], [l1 + np.cos(phi2), np.sin(phi2)], [l1 + np.cos(phi3), np.sin(phi3)]]
    np.testing.assert_allclose(b, want, atol=1e-15)
    np.testing.assert_allclose(robot.arm_lengths(jnp.array([l1, phi2, phi3])), [l1, 1.0, 1.0])
    # a joint angle is relative to the parent arm; a clockwise one turns the other way
    bent = vswim.TreeRobot(
        radii=(1, 1, 1), arms=((0, 1), (1, 2)), rest_angles=(0.5, 0.3), clockwise=(2,),
        driven=("angle 1",),
    )  # fmt: skip
    b = np.asarray(bent.body_positions(jnp.array([0.5])))
    np.testing.assert_allclose(b[2] - b[1], [np.cos(0.5 - 0.3), np.sin(0.5 - 0.3)], atol=1e-15)
    assert robot.shape_names == ("l1", "phi2", "phi3")
    assert robot.shape_labels == ("$l_{1}$", r"$\phi_{2}$", r"$\phi_{3}$")
    assert robot.shape_units == ("$L$", "rad", "rad")
    assert robot.arm_pairs == ((0, 1), (1, 2), (1, 3))
    np.testing.assert_allclose(robot.reference_shape(), [1.0, 1.2, -1.2])


def test_rest_lengths_and_radii_are_normalised_to_mean_one():
    robot = vswim.TreeRobot(
        radii=(2, 4, 6), arms=((0, 1), (0, 2)), rest_lengths=(3, 1), rest_angles=(1, -1),
        driven=("length 2",), delta=0.03,
    )  # fmt: skip
    np.testing.assert_allclose(robot.drag_radii(), [0.5, 1.0, 1.5])
    np.testing.assert_allclose(robot.physical_radii(), np.array([0.5, 1.0, 1.5]) * 0.02)
    np.testing.assert_allclose(robot.reference_shape(), [0.5])  # (3, 1) -> (1.5, 0.5)


def test_angle_margin():
    # two arms at the root, measured as in the steering V: they meet when phi1 + phi2 = 0 or
    # 2 pi, whatever the body axis
    v = _steering_tree(1.0, (1, 1, 1), 0.01)
    q = jnp.array([[1.0, 1.0, 0.2, 3.0], [1.0, 1.0, -0.5, 0.9]])
    assert float(v.angle_margin(q)) == pytest.approx(min(0.2 + 3.0, 2 * np.pi - 3.2, 0.4))
    # a joint: the angle to the parent arm stays in (-pi, pi); the two branches keep their order
    y = _y_robot()
    q = jnp.array([[1.0, 1.2, -1.2], [1.0, 2.9, -1.2], [1.0, 0.3, 0.1]])
    assert float(y.angle_margin(q[:1])) == pytest.approx(np.pi - 1.2)
    assert float(y.angle_margin(q[1:2])) == pytest.approx(np.pi - 2.9)
    assert float(y.angle_margin(q[2:])) == pytest.approx(0.3 - 0.1)
    assert float(y.angle_margin(q)) == pytest.approx(0.2)
    # crossed: negative
    assert float(y.angle_margin(jnp.array([[1.0, -1.3, -1.2]]))) == pytest.approx(-0.1)
    # only lengths driven: no angle to keep in range
    chain = vswim.TreeRobot(radii=(1, 1, 1), arms=((0, 1), (1, 2)), driven=("length 1",))
    assert float(chain.angle_margin(jnp.ones((2, 1)))) == pytest.approx(np.pi / 2)


def test_parameters_replace_concrete_and_config_round_trip():
    robot = vswim.TreeRobot(
        radii=(1.0, 2.0, 3.0, 2.0), arms=[[0, 1], [0, 2], [2, 3]],
        rest_lengths=(1.0, 2.0, 1.5), rest_angles=(1.0, 1.2, 0.4), clockwise=[2],
        driven=["angle 3", ("length", 1)], delta=0.02,
    )  # fmt: skip
    assert robot.arms == ((0, 1), (0, 2), (2, 3)) and robot.clockwise == (2,)
    assert robot.driven == (("angle", 3), ("length", 1))
    assert set(robot.parameters()) == {"radii", "rest_lengths", "rest_angles", "delta"}
    assert robot.structure() == {
        "arms": robot.arms, "driven": robot.driven, "clockwise": robot.clockwise,
    }  # fmt: skip
    other = robot.replace(delta=0.03)
    assert isinstance(other, vswim.TreeRobot) and other.arms == robot.arms
    assert float(other.delta) == 0.03
    concrete = robot.concrete()
    for name, value in robot.parameters().items():
        np.testing.assert_array_equal(getattr(concrete, name), value)  # not normalised again
    table = robot.to_config()
    assert table == {
        "kind": "tree", "delta": 0.02, "radii": pytest.approx([0.5, 1.0, 1.5, 1.0], rel=1e-15),
        "arms": [[0, 1], [0, 2], [2, 3]], "rest_lengths": pytest.approx([2 / 3, 4 / 3, 1.0]),
        "rest_angles": [1.0, 1.2, 0.4], "clockwise": [2], "driven": ["angle 3", "length 1"],
    }  # fmt: skip
    json.dumps(table)
    back = vswim.TreeRobot.from_config({k: v for k, v in table.items() if k != "kind"})
    again = back.to_config()  # normalised once more: equal up to rounding
    for key, value in table.items():
        assert again[key] == (
            pytest.approx(value, rel=1e-15) if key in robot.parameters() else value
        )
    assert vswim.robots.get("tree") is vswim.TreeRobot is vswim.robots.TreeRobot
    assert "tree" in vswim.robots.kinds()
    # the pytree: static structure, float leaves
    leaves, treedef = jax.tree_util.tree_flatten(robot)
    assert len(leaves) == 4
    assert jax.tree_util.tree_unflatten(treedef, leaves).driven == robot.driven


# --- bad descriptions -----------------------------------------------------------------------

GOOD = {
    "radii": (1.0, 1.0, 1.0, 1.0), "arms": ((0, 1), (0, 2), (1, 3)),
    "rest_angles": (1.2, -1.2, 0.5), "driven": ("length 1", "angle 3"), "delta": 0.05,
}  # fmt: skip

BAD = {
    "too few arms": ({"arms": ((0, 1), (0, 2))}, "arms", r"n - 1 = 3 arms for the 4 spheres"),
    "too many arms": (
        {"arms": ((0, 1), (0, 2), (1, 3), (2, 3))}, "arms", r"n - 1 = 3 arms.*got 4",
    ),
    "no such sphere": ({"arms": ((0, 1), (0, 2), (1, 4))}, "arms", r"arm 3 .*sphere 4, which"),
    "negative sphere": ({"arms": ((0, 1), (0, 2), (-1, 3))}, "arms", r"sphere -1, which does"),
    "self-loop": ({"arms": ((0, 1), (0, 2), (3, 3))}, "arms", r"joins sphere 3 to itself"),
    "ends at the root": ({"arms": ((1, 0), (0, 2), (1, 3))}, "arms", r"ends at sphere 0"),
    "two parents": (
        {"arms": ((0, 1), (1, 2), (0, 2))}, "arms", r"sphere 2 hangs from two arms, arm 2",
    ),
    "cycle, disconnected": (
        {"arms": ((0, 1), (2, 3), (3, 2))}, "arms", r"spheres 2, 3 form a cycle not connected",
    ),
    "long cycle": (
        {"radii": (1,) * 5, "arms": ((0, 1), (2, 3), (3, 4), (4, 2)),
         "rest_angles": (0, 0, 0, 0)},
        "arms", r"spheres 2, 3, 4 form a cycle",
    ),
    "no such arm": (
        {"driven": ("length 1", "angle 4")}, "driven", r'driven\[1\] = "angle 4": arm 4',
    ),
    "arm 0": ({"driven": (("length", 0),)}, "driven", r"arm 0 does not exist"),
    "no such kind": ({"driven": ("width 1",)}, "driven", r'"width" is not a kind'),
    "not a coordinate": ({"driven": ("length",)}, "driven", r'must be "length J" or "angle J"'),
    "twice": ({"driven": ("angle 3", "length 1", "angle 3")}, "driven", r"repeats driven\[0\]"),
    "nothing driven": ({"driven": ()}, "driven", r"at least one coordinate"),
    "no such clockwise arm": ({"clockwise": (5,)}, "clockwise", r"arm 5 does not exist"),
    "clockwise twice": ({"clockwise": (1, 1)}, "clockwise", r"lists arm 1 twice"),
    "one radius": ({"radii": (1.0,)}, "radii", r"n >= 2"),
    "zero radius": ({"radii": (1.0, 0.0, 1.0, 1.0)}, "radii", r"radii must lie in \(0, inf\)"),
    "zero length": ({"rest_lengths": (1.0, 0.0, 1.0)}, "rest_lengths", r"lie in \(0, inf\)"),
    "lengths per arm": ({"rest_lengths": (1.0, 1.0)}, "rest_lengths", r"n - 1 = 3 entries"),
    "angles per arm": ({"rest_angles": (1.0,)}, "rest_angles", r"n - 1 = 3 entries"),
    "delta": ({"delta": 0.0}, "delta", r"delta must lie in \(0, inf\)"),
    "overlap along an arm": (
        {"rest_lengths": (0.05, 1.45, 1.5)}, "rest_lengths",
        r"spheres 0 and 1 overlap at rest.*lengthen arm 1",
    ),
    "overlap across arms": (
        {"rest_angles": (0.02, -0.02, 0.5)}, "rest_angles",
        r"spheres 1 and 2 overlap at rest.*open the angles",
    ),
    "arms in one direction": (
        {"rest_angles": (0.3, 0.3, 0.5), "rest_lengths": (1.0, 2.0, 1.0)}, "rest_angles",
        r"arm 1 and arm 2 leave sphere 0 in the same direction",
    ),
    "folded back": (
        {"rest_angles": (1.2, -1.2, math.pi), "rest_lengths": (1.0, 1.0, 2.0)}, "rest_angles",
        r"arm 3 folds back onto the arm sphere 1 hangs from \(arm 1\)",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BAD))
def test_bad_descriptions_are_refused_naming_the_parameter(case):
    change, parameter, match = BAD[case]
    with pytest.raises(ParameterError, match=match) as err:
        vswim.TreeRobot(**(GOOD | change))
    assert err.value.parameter == parameter


@pytest.mark.parametrize(
    ("change", "parameter"),
    [({"arms": ((0, 1), (0, 2.0), (1, 3))}, "arms"), ({"arms": "0-1"}, "arms"),
     ({"driven": "length 1"}, "driven"), ({"driven": (("length", 1.0),)}, "driven"),
     ({"clockwise": (True,)}, "clockwise"), ({"radii": ("a", "b")}, "radii")],
)  # fmt: skip
def test_wrong_types_are_refused_naming_the_parameter(change, parameter):
    with pytest.raises(ParameterTypeError) as err:
        vswim.TreeRobot(**(GOOD | change))
    assert err.value.parameter == parameter


# --- configs ----------------------------------------------------------------------------------

TABLE = {
    "kind": "tree", "delta": 0.05, "radii": [1.0, 1.0, 1.0, 1.0], "arms": [[0, 1], [0, 2], [1, 3]],
    "rest_angles": [1.2, -1.2, 0.5], "driven": ["length 1", "angle 3"],
}  # fmt: skip


def _config(robot: dict) -> dict:
    return {
        "robot": robot,
        "stroke": {"eps": 0.1},  # the harmonic stroke: two rows, l~1 and phi~3
        "model": {"hydro": "rpy", "samples": 16},
        "objective": {"kind": "drift", "stroke": "fourier", "budget": "power"},
    }


def test_config_builds_the_tree():
    cfg = parse_config(_config(TABLE), "x.toml")
    robot = build_robot(cfg)
    assert isinstance(robot, vswim.TreeRobot)
    assert robot.arms == ((0, 1), (0, 2), (1, 3)) and robot.clockwise == ()
    assert robot.driven == (("length", 1), ("angle", 3))
    assert cfg.robot.arms == ((0, 1), (0, 2), (1, 3))
    assert cfg.robot.rest_lengths == ()  # the default: one per arm, all 1
    np.testing.assert_array_equal(robot.rest_lengths, [1.0, 1.0, 1.0])
    # the echoed config reads back to the same config
    again = parse_config(json.loads(json.dumps(cfg.to_dict())), "x.toml")
    assert again == cfg


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"arms": [[0, 1], [0, 2], [3, 3]]}, "[robot] arms = [[0, 1], [0, 2], [3, 3]]: arm 3"),
        (
            {"arms": [[0, 1], [0, 2], [1, 3.0]]},
            "[robot] arms = [[0, 1], [0, 2], [1, 3.0]]: must be",
        ),
        ({"arms": [[0, 1], [0, 2]]}, "[robot] arms = [[0, 1], [0, 2]]: must list n - 1 = 3 arms"),
        ({"arms": 3}, "[robot] arms = 3: must be an array of [parent, child] pairs"),
        (
            {"driven": ["length 1", "angle 3", "angle 7"]},
            '[robot] driven = ["length 1", "angle 3", "angle 7"]: driven[2] = "angle 7": arm 7 '
            "does not exist",
        ),
        ({"driven": ["length 1", 3]}, "driven[1] is an integer"),
        ({"driven": "length 1"}, '[robot] driven = "length 1": must be an array of strings'),
        ({"clockwise": [1.5]}, "[robot] clockwise = [1.5]: must be an array of arm numbers"),
        ({"clockwise": [4]}, "[robot] clockwise = [4]: clockwise[0] = 4: arm 4 does not exist"),
        ({"rest_angles": [1.2, "a", 0.5]}, '[robot] rest_angles = [1.2, "a", 0.5]: must be an'),
        ({"delta": True}, "[robot] delta = true: must be a number, got a boolean"),
        ({"rest_lengths": [1.0, 1.0]}, "[robot] rest_lengths = [1.0, 1.0]: must have n - 1 = 3"),
    ],
)
def test_config_errors_name_the_key(change, message):
    with pytest.raises(ConfigError) as err:
        parse_config(_config(TABLE | change), "x.toml")
    assert str(err.value).startswith("x.toml: ") and message in str(err.value), str(err.value)
    assert "\n" not in str(err.value)


def test_tree_keys_apply_only_to_the_tree():
    with pytest.raises(
        ConfigError, match=r'\[robot\] arms = \[\[0, 1\]\]: applies only to kind = "tree"'
    ):
        parse_config({"robot": {"kind": "linear", "arms": [[0, 1]]}})
