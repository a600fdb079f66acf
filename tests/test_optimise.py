"""The optimiser against independent searches, the paper's optima and the small-amplitude theory."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
import vswim.optimise as optimise_module
from vswim import analytic, objectives
from vswim.app import checkpoint
from vswim.objectives import Problem, decode, random_parameters
from vswim.optimise import (
    FAILURES,
    Failure,
    LoopState,
    OptimisationError,
    Optimiser,
    _step,
    optimise,
    optimise_batch,
    state_template,
)

LBFGS = Optimiser("lbfgs", steps=200)


def make(robot, eps, objective, stroke, **kwargs):
    base = dict(
        robot=robot,
        eps=eps,
        fixed_stroke=vswim.harmonic_stroke(np.pi / 2),
        budget_value=np.sqrt(2.0),
        Phi_bounds=(np.pi / 6, 5 * np.pi / 6),
        rho_bounds=(0.01, 100.0),
        objective=objective,
        stroke=stroke,
        samples=16,
    )
    return Problem(**(base | kwargs))


def solve(pb, starts=4, optimiser=LBFGS, seed=0):
    res = optimise(pb, random_parameters(pb, jax.random.key(seed), starts), optimiser)
    robot, stroke = decode(pb, res.best_params)
    return res, robot, stroke


def phase_lag(stroke):
    lag = np.angle(stroke.cos[0, 0] - 1j * stroke.sin[0, 0]) - np.angle(
        stroke.cos[1, 0] - 1j * stroke.sin[1, 0]
    )
    return float(np.mod(lag, 2 * np.pi))


def golden_section_max(f, a, b, tol=1e-9):
    """Maximiser of a unimodal f on [a, b], written independently of vswim's optimiser."""
    g = (np.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


# --- the paper's phase problem -------------------------------------------------------------------


@pytest.fixture(scope="module")
def finite_phase():
    robot = vswim.VRobot(1.2, 0.3, 0.05)
    pb = make(robot, 0.2, "drift", "phase", hydro="rpy", samples=32)
    return robot, pb, solve(pb)


def test_phase_optimum_matches_golden_section(finite_phase):
    robot, _, (res, _, stroke) = finite_phase
    assert res.converged.all() and not res.failed.any()

    @jax.jit
    def drift(theta):
        return vswim.simulate(
            robot, vswim.harmonic_stroke(theta), eps=0.2, hydro="rpy", samples=32
        ).drift

    theta_gs = golden_section_max(lambda t: float(drift(t)), 0.5, 2.5)
    assert phase_lag(stroke) == pytest.approx(theta_gs, abs=1e-6)
    # every random start finds the same phase
    thetas = np.pi * jax.nn.sigmoid(res.params["theta"])
    np.testing.assert_allclose(thetas, theta_gs, atol=1e-6)


def test_phase_shift_from_half_pi_vanishes_with_eps_and_delta(finite_phase):
    _, _, (_, _, stroke) = finite_phase
    shift_large = abs(phase_lag(stroke) - np.pi / 2)
    robot = vswim.VRobot(1.2, 0.3, 0.005)
    _, _, small = solve(make(robot, 0.02, "drift", "phase", hydro="rpy", samples=32))
    shift_small = abs(phase_lag(small) - np.pi / 2)
    assert shift_large > 1e-4  # a real finite-amplitude effect, not round-off
    assert shift_small < shift_large / 50  # O(eps^2) or O(eps delta): tenfold smaller, >50x less


def test_open_v_optimal_phase_is_exactly_half_pi():
    # at Phi = pi/2 the mirror symmetry fixes theta = pi/2 at any amplitude
    robot = vswim.VRobot(np.pi / 2, 0.3, 0.05)
    _, _, stroke = solve(make(robot, 0.2, "drift", "phase", hydro="rpy", samples=32))
    assert phase_lag(stroke) == pytest.approx(np.pi / 2, abs=1e-7)


def test_adam_reaches_the_same_phase(finite_phase):
    _, pb, (_, _, stroke) = finite_phase
    adam = Optimiser("adam", learning_rate=0.05, steps=600, gtol=1e-8)
    _, _, adam_stroke = solve(pb, starts=2, optimiser=adam)
    assert phase_lag(adam_stroke) == pytest.approx(phase_lag(stroke), abs=1e-5)


# --- co-design and the paper's published optima ------------------------------------------------


@pytest.mark.slow  # also checked in CI by configs/paper_codesign.toml's [expect]
def test_codesign_finds_paper_max_drift():
    pb = make(vswim.VRobot(1.0, 1.0, 1e-4), 1e-4, "drift", "phase", geometry=("Phi", "rho"))
    res, robot, _ = solve(pb)
    assert float(robot.Phi) == pytest.approx(np.pi / 2, abs=1e-3)
    assert float(robot.rho) == pytest.approx((np.sqrt(57) - 7) / 2, abs=1e-3)
    assert float(res.evaluation.drift[res.best]) / 1e-12 == pytest.approx(0.4735, abs=1e-3)


def test_efficiency_equal_amplitudes_then_free_split():
    pb = make(vswim.VRobot(1.0, 1.0, 1e-4), 1e-4, "efficiency", "phase", geometry=("Phi", "rho"))
    res, robot, _ = solve(pb)
    equal = float(res.evaluation.efficiency[res.best]) / 1e-16
    assert float(robot.Phi) == pytest.approx(np.pi / 2, abs=1e-3)
    assert float(robot.rho) == pytest.approx(0.154, abs=1e-3)
    assert equal == pytest.approx(0.885, abs=1e-3)
    pb = make(vswim.VRobot(1.0, 1.0, 1e-4), 1e-4, "efficiency", "harmonic", geometry=("Phi", "rho"))
    res, robot, _ = solve(pb)
    free = float(res.evaluation.efficiency[res.best]) / 1e-16
    assert free > equal * 1.003  # the power's quadratic form weights l~ and phi~ differently
    # and the gain is what the closed form predicts at that geometry
    *_, e_split = analytic.best_split_efficiency(float(robot.Phi), float(robot.rho), 1e-4, 1e-4)
    assert free == pytest.approx(float(e_split) / 1e-16, rel=1e-3)


@pytest.mark.slow  # also checked in CI by configs/reverse.toml's [expect]
def test_reverse_swimming_minimum():
    pb = make(
        vswim.VRobot(1.0, 1.0, 1e-4), 1e-4, "reverse", "phase", geometry=("Phi", "rho"),
        Phi_bounds=(0.3, 1.5), rho_bounds=(0.1, 10.0),
    )  # fmt: skip
    res, robot, _ = solve(pb)
    assert float(res.evaluation.drift[res.best]) / 1e-12 == pytest.approx(-0.2607, abs=1e-3)
    assert float(robot.Phi) == pytest.approx(0.69, abs=0.01)
    assert float(robot.rho) == pytest.approx(1.65, abs=0.02)


# --- free Fourier strokes at small amplitude ---------------------------------------------------


def test_max_drift_at_fixed_power_is_the_eigenvalue_bound():
    p0 = 1e-8
    pb = make(vswim.VRobot(1.2, 0.3, 1e-4), 1e-4, "drift", "fourier", budget="power",
              budget_value=p0, modes=3)  # fmt: skip
    res, _, stroke = solve(pb, starts=3)
    best = res.best
    assert float(res.evaluation.power[best]) == pytest.approx(p0, rel=1e-12)
    bound = float(analytic.max_drift_at_power(1.2, 0.3, 1e-4, p0))
    assert float(res.evaluation.drift[best]) == pytest.approx(bound, rel=1e-3)
    # the optimum is a single first harmonic: higher modes are k times less efficient
    energy = np.asarray(stroke.cos) ** 2 + np.asarray(stroke.sin) ** 2
    assert energy[:, 1:].sum() < 1e-6 * energy.sum()


def test_max_efficiency_at_fixed_amplitude_is_the_best_split():
    pb = make(vswim.VRobot(1.2, 0.3, 1e-4), 1e-4, "efficiency", "fourier", budget="amplitude",
              modes=2)  # fmt: skip
    res, _, _ = solve(pb, starts=3)
    *_, e = analytic.best_split_efficiency(1.2, 0.3, 1e-4, 1e-4)
    assert float(res.evaluation.efficiency[res.best]) == pytest.approx(float(e), rel=1e-3)


def test_efficiency_pull_objective_improves_and_shares_the_efficiency_optimum():
    # E_pull / E = D / (sum R) is a constant at a given geometry: maximising E_pull from the
    # same starts must reach the stroke that maximises E, its value scaled by D / 3, with D the
    # paper model's rigid drag R0 + 2 R1 - 2 delta [2 R0 R1 (1 + cos^2 Phi) + R1^2 / (2 sin Phi)]
    # of the V frozen at l = 1, phi = Phi
    Phi, rho, delta, eps = 1.2, 0.3, 0.05, 0.05
    r0, r1 = 3 / (1 + 2 * rho), 3 * rho / (1 + 2 * rho)
    d = r0 + 2 * r1 - 2 * delta * (2 * r0 * r1 * (1 + np.cos(Phi) ** 2) + r1**2 / (2 * np.sin(Phi)))
    robot = vswim.VRobot(Phi, rho, delta)
    kw = dict(budget="amplitude", modes=2)
    pull = make(robot, eps, "efficiency_pull", "fourier", **kw)
    params = random_parameters(pull, jax.random.key(5), 3)
    start = jax.vmap(lambda p: objectives.evaluate(pull, p).value)(params)
    few = optimise(pull, params, Optimiser("lbfgs", steps=3))
    assert float(few.evaluation.efficiency_pull[few.best]) > 1.05 * float(np.max(start))
    res, _, stroke = solve(pull, starts=3, seed=5)
    ref, _, ref_stroke = solve(make(robot, eps, "efficiency", "fourier", **kw), starts=3, seed=5)
    e_pull = float(res.evaluation.efficiency_pull[res.best])
    assert e_pull == pytest.approx(float(ref.evaluation.efficiency[ref.best]) * d / 3, rel=1e-6)
    assert e_pull == pytest.approx(float(res.evaluation.efficiency[res.best]) * d / 3, rel=1e-12)
    # the same loop, up to its phase: the mean square excursions of each coordinate agree
    energy = np.sum(np.asarray(stroke.cos) ** 2 + np.asarray(stroke.sin) ** 2, axis=1)
    ref_energy = np.sum(np.asarray(ref_stroke.cos) ** 2 + np.asarray(ref_stroke.sin) ** 2, axis=1)
    np.testing.assert_allclose(energy, ref_energy, rtol=1e-3)


# --- the loop itself ---------------------------------------------------------------------------


def test_infeasible_start_is_reported_failed_and_others_proceed():
    robot = vswim.VRobot(0.5, 1.0, 0.3)  # big spheres: a closed V overlaps
    pb = make(robot, 0.05, "drift", "phase", geometry=("Phi",), Phi_bounds=(0.05, 3.0))
    params = {"theta": jnp.array([0.0, 0.0]), "Phi": jnp.array([-6.0, 0.0])}  # Phi ~ 0.06, 1.5
    res = optimise(pb, params, Optimiser("lbfgs", steps=20))
    assert bool(res.failed[0]) and not bool(res.failed[1]) and res.best == 1
    assert np.isfinite(res.loss_history[:, 1]).all()


def test_deterministic_and_compiled_once(finite_phase):
    _, pb, (res, _, _) = finite_phase
    size = _step._cache_size()
    again = optimise(pb, random_parameters(pb, jax.random.key(0), 4), LBFGS)
    np.testing.assert_array_equal(again.loss_history, res.loss_history)
    # a new amplitude is a new value, not a new program
    pb2 = make(vswim.VRobot(1.1, 0.4, 0.04), 0.15, "drift", "phase", hydro="rpy", samples=32)
    optimise(pb2, random_parameters(pb2, jax.random.key(1), 4), Optimiser("lbfgs", steps=3))
    assert _step._cache_size() == size


# --- resuming, and bad iterates ----------------------------------------------------------------

FOURIER = dict(
    robot=vswim.VRobot(np.pi / 2, 0.15, 0.05), eps=0.3, objective="efficiency", stroke="fourier",
    budget="amplitude", modes=2, hydro="rpy",
)  # fmt: skip


@pytest.mark.parametrize("name", ["lbfgs", "adam"])
def test_resuming_from_any_checkpointed_state_is_bit_identical(name):
    pb = make(**FOURIER)
    params = random_parameters(pb, jax.random.key(3), 2)
    optimiser = Optimiser(name, steps=30, learning_rate=0.05)
    saved: dict[int, bytes] = {}
    full = optimise(
        pb, params, optimiser, on_step=lambda s: saved.update({s.step: checkpoint.encode(s, {})})
    )
    assert sorted(saved) == list(range(full.steps_taken + 1)) and full.steps_taken >= 10
    for k in (0, 1, full.steps_taken // 2, full.steps_taken):
        state = checkpoint.decode(saved[k], state_template(pb, params, optimiser, k))
        again = optimise(pb, params, optimiser, resume=state)
        for a, b in zip(jax.tree.leaves(again.state), jax.tree.leaves(full.state), strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        assert again.best == full.best and again.steps_taken == full.steps_taken
    # the same state gives the same bytes: the format has no timestamps
    repeat: dict[int, bytes] = {}
    optimise(
        pb, params, optimiser, on_step=lambda s: repeat.update({s.step: checkpoint.encode(s, {})})
    )
    assert repeat == saved


def test_checkpoint_of_another_problem_is_refused():
    pb = make(**FOURIER)
    params = random_parameters(pb, jax.random.key(3), 2)
    state = optimise(pb, params, Optimiser("lbfgs", steps=2)).state
    data = checkpoint.encode(state, {})
    other = make(**(FOURIER | {"modes": 3}))
    other_params = random_parameters(other, jax.random.key(3), 2)
    template = state_template(other, other_params, Optimiser("lbfgs", steps=2), state.step)
    with pytest.raises(checkpoint.CheckpointError, match=r"\.params\['coefficients'\]"):
        checkpoint.decode(data, template)
    adam = state_template(pb, params, Optimiser("adam"), state.step)
    with pytest.raises(checkpoint.CheckpointError, match="another structure"):
        checkpoint.decode(data, adam)
    with pytest.raises(checkpoint.CheckpointError, match="not a readable vswim checkpoint"):
        checkpoint.decode(data[: len(data) // 2], template)


@pytest.fixture
def poison(monkeypatch):
    """``poison(evaluate)`` makes the optimiser see another objective (a fault injected into
    ``vswim.optimise``); compiled steps are dropped before and after."""

    def clear():
        for fn in (optimise_module._start, optimise_module._step,
                   optimise_module.optimise_batch):  # fmt: skip
            fn.clear_cache()

    def install(fn):
        monkeypatch.setattr(optimise_module.step, "evaluate", fn)
        monkeypatch.setattr(optimise_module.step, "loss", lambda pb, p: fn(pb, p).loss)
        clear()

    yield install
    monkeypatch.undo()
    clear()


def _theta_wall(kind, upper=np.pi):
    """The true objective, but for ``0.9 < theta = pi sigmoid(u) < upper`` its value is NaN
    (``kind = "value"``) or its gradient infinite (``"gradient"``)."""
    u0 = float(np.log(0.9 / (np.pi - 0.9)))
    u1 = float(np.log(upper / (np.pi - upper))) if upper < np.pi else np.inf

    def bad(u):
        return (u > u0) & (u < u1)

    @jax.custom_jvp
    def spike(u):
        return 0.0 * u

    @spike.defjvp
    def _(primals, tangents):
        (u,), (du,) = primals, tangents
        return 0.0 * u, jnp.where(bad(u), jnp.inf, 0.0) * du

    def evaluate(problem, params):
        ev = objectives.evaluate(problem, params)
        if kind == "value":
            return ev._replace(loss=jnp.where(bad(params["theta"]), jnp.nan, ev.loss))
        return ev._replace(loss=ev.loss + spike(params["theta"]))

    return evaluate, u0


PHASE = dict(robot=vswim.VRobot(1.2, 0.3, 0.05), eps=0.2, objective="drift", stroke="phase",
             hydro="rpy", samples=15)  # fmt: skip
BELOW = {"theta": jnp.array([-3.0, -2.5])}  # theta = 0.15, 0.23: both must cross theta = 0.9


@pytest.mark.parametrize(("kind", "name"), [("value", "adam"), ("gradient", "adam"),
                                            ("gradient", "lbfgs")])  # fmt: skip
def test_non_finite_objective_or_gradient_freezes_the_start_at_its_last_good_iterate(
    poison, kind, name
):
    evaluate, u0 = _theta_wall(kind)
    poison(evaluate)
    pb = make(**PHASE)
    seen: list[LoopState] = []
    with pytest.raises(OptimisationError, match="every start stopped on a bad iterate") as err:
        optimise(pb, BELOW, Optimiser(name, steps=60, learning_rate=0.3), on_step=seen.append)
    state = err.value.state
    reason = "objective" if kind == "value" else "gradient"
    assert f"the {reason} is not finite" in str(err.value)
    assert state.failed.all() and (state.failure == (1 if kind == "value" else 2)).all()
    # frozen at the last good iterate: finite, short of the wall, history all finite
    u = np.asarray(state.params["theta"])
    assert np.isfinite(u).all() and (u <= u0).all()
    assert np.isfinite(state.loss_history).all() and np.isfinite(state.grad_norm_history).all()
    for b in range(2):
        k = int(state.failure_step[b])
        assert k >= 1 and seen[-1].step >= k
        # the history of a frozen start repeats its last good row
        np.testing.assert_array_equal(state.loss_history[k:, b], state.loss_history[k - 1, b])


def test_one_start_failing_leaves_the_others_and_is_named(poison):
    evaluate, _ = _theta_wall("gradient", upper=1.2)
    poison(evaluate)
    pb = make(**PHASE)
    params = {"theta": jnp.array([-3.0, 2.0])}  # theta = 0.15 must cross 0.9..1.2, 2.76 need not
    res = optimise(pb, params, Optimiser("adam", steps=60, learning_rate=0.1))
    assert res.failed.tolist() == [True, False] and res.best == 1
    assert phase_lag(decode(pb, res.best_params)[1]) == pytest.approx(np.pi / 2, abs=0.1)
    assert res.state.failures(["configured", "random"]) == [
        f"start 0 (configured) at step {res.failure_step[0]}: the gradient is not finite"
    ]
    assert np.isfinite(res.evaluation.loss).all()


def test_lbfgs_line_search_stays_out_of_a_nan_region_and_says_so(poison):
    evaluate, u0 = _theta_wall("value")
    poison(evaluate)
    res = optimise(make(**PHASE), BELOW, Optimiser("lbfgs", steps=60))
    # the line search treats NaN as outside the domain: no start fails, none crosses the wall
    assert not res.failed.any() and res.converged.all() and res.state.edge.all()
    u = np.asarray(res.params["theta"])
    assert (u <= u0).all() and (u > u0 - 1e-3).all()
    assert np.isfinite(res.loss_history).all()
    # pressed against the wall, not at a stationary point
    assert (res.grad_norm_history[-1] > 1e-3).all()


def _push_phi_down(problem, params):
    """The true objective plus a strong pull towards small Phi, where the spheres overlap."""
    ev = objectives.evaluate(problem, params)
    return ev._replace(loss=ev.loss + 100.0 * params["Phi"])


@pytest.mark.parametrize("name", ["adam", "lbfgs"])
def test_iterate_that_makes_spheres_overlap_is_refused(poison, name):
    poison(_push_phi_down)
    robot = vswim.VRobot(1.0, 1.0, 0.3)  # big spheres (radii 0.2 L): a closed V overlaps
    pb = make(robot, 0.05, "drift", "fixed", geometry=("Phi",), Phi_bounds=(0.05, 3.0),
              hydro="rpy")  # fmt: skip
    params = {"Phi": jnp.array([-1.0])}  # Phi = 0.84, clearance 0.55 L
    if name == "adam":
        with pytest.raises(OptimisationError, match=r"at step \d+: the spheres overlap") as err:
            optimise(pb, params, Optimiser("adam", steps=200, learning_rate=0.2))
        state = err.value.state
        assert state.failure.tolist() == [3]
    else:
        # the loss is +inf where the spheres overlap: the line search keeps out, to the edge
        state = optimise(pb, params, Optimiser("lbfgs", steps=60)).state
        assert not state.failed.any() and state.edge.all()
    ev = objectives.evaluate(pb, jax.tree_util.tree_map(lambda x: x[0], state.params))
    assert 0 < float(ev.clearance) < 0.5 and np.isfinite(float(ev.loss))
    assert np.isfinite(state.loss_history).all()


# --- one optimiser, two drivers ---------------------------------------------------------------


def test_failure_codes_name_their_reasons():
    assert [int(f) for f in Failure] == list(range(7))
    assert Failure(3).message == "the spheres overlap (clearance <= 0)"
    assert Failure.NONE.message == ""
    assert tuple(f.message for f in Failure) == FAILURES


def _judged_points():
    """Eight iterates: good, then each way of being bad, with the loss ``+inf`` wherever the
    point is not feasible (as :func:`vswim.objectives.evaluate` makes it), and the code each
    must get (infeasibility first, in the order arm, angle, overlap, dissipation; a NaN
    clearance is not feasible, and not one of the named ways)."""
    inf, nan = np.inf, np.nan
    clearance = np.array([0.1, -0.1, -0.1, 0.1, 0.1, 0.1, 0.1, nan])
    min_arm = np.array([1.0, 1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    angle = np.array([0.5, 0.5, 0.5, -0.1, 0.5, 0.5, 0.5, 0.5])
    dissipative = np.array([True, True, True, True, False, True, True, True])
    value = np.array([1.0, inf, inf, inf, inf, nan, 2.0, inf])
    gnorm = np.array([1.0, nan, nan, nan, nan, nan, inf, nan])
    zero = np.zeros(8)
    ev = objectives.Evaluation(value, value, zero, zero, zero, zero, clearance, min_arm, angle,
                               dissipative, zero, zero, zero)  # fmt: skip
    expected = [Failure.NONE, Failure.OVERLAP, Failure.ARM, Failure.ANGLE,
                Failure.NOT_DISSIPATIVE, Failure.NON_FINITE_OBJECTIVE,
                Failure.NON_FINITE_GRADIENT, Failure.NON_FINITE_OBJECTIVE]  # fmt: skip
    return value, gnorm, ev, [int(f) for f in expected]


@pytest.mark.parametrize("xp", [np, jnp], ids=["numpy", "jax"])
def test_a_verdict_judged_on_the_loss_alone_and_diagnosed_is_the_full_verdict(xp):
    value, gnorm, ev, expected = _judged_points()
    ev = jax.tree_util.tree_map(xp.asarray, ev)
    full = optimise_module.step.verdict(xp.asarray(value), xp.asarray(gnorm), ev, xp=xp)
    alone = optimise_module.step.verdict(xp.asarray(value), xp.asarray(gnorm), xp=xp)
    assert np.asarray(full).tolist() == expected
    # the loss and gradient alone make the same good/bad decision, and name only that
    assert (np.asarray(alone) != 0).tolist() == [e != 0 for e in expected]
    assert set(np.asarray(alone).tolist()) <= {0, 1, 2}
    assert np.asarray(optimise_module.step.diagnose(alone, ev, xp=xp)).tolist() == expected


def _host_steps(states: list[LoopState]) -> np.ndarray:
    """Updates each start took in the host driver: the steps it entered still active."""
    return np.sum([~(s.failed | s.converged) for s in states[:-1]], axis=0)


_CLOSED_V = dict(robot=vswim.VRobot(0.5, 1.0, 0.3), eps=0.05, objective="drift", stroke="phase",
                 geometry=("Phi",), Phi_bounds=(0.05, 3.0))  # fmt: skip
DRIVER_CASES = {
    # L-BFGS, some starts converging by gtol or rtol, some by two refused steps
    "lbfgs": (FOURIER, None, Optimiser("lbfgs", steps=40)),
    # Adam, every start converging by gtol after 140-180 steps
    "adam": (PHASE, None, Optimiser("adam", steps=300, learning_rate=0.1, gtol=1e-6)),
    # a start that is infeasible from the outset (the closed V overlaps) next to a good one
    "infeasible start": (
        _CLOSED_V, {"theta": jnp.array([0.0, 0.0]), "Phi": jnp.array([-6.0, 0.0])},
        Optimiser("lbfgs", steps=20),
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", list(DRIVER_CASES))
def test_batch_driver_reaches_the_host_driver_optimum(case):
    kwargs, params, optimiser = DRIVER_CASES[case]
    pb = make(**kwargs)
    if params is None:
        params = random_parameters(pb, jax.random.key(3), 3)
    states: list[LoopState] = []
    host = optimise(pb, params, optimiser, on_step=states.append)
    batch = optimise_batch(pb, params, optimiser)
    for a, b in zip(jax.tree.leaves(batch.params), jax.tree.leaves(host.params), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=1e-10)
    np.testing.assert_allclose(batch.value, host.state.value, rtol=0, atol=1e-10)
    good = ~host.failed
    np.testing.assert_allclose(
        np.asarray(batch.evaluation.loss)[good], np.asarray(host.evaluation.loss)[good],
        rtol=0, atol=1e-10,
    )  # fmt: skip
    assert int(batch.best) == host.best
    np.testing.assert_array_equal(batch.converged, host.converged)
    np.testing.assert_array_equal(batch.failed, host.failed)
    np.testing.assert_array_equal(batch.failure, host.failure)
    np.testing.assert_array_equal(batch.failure_step, host.failure_step)
    np.testing.assert_array_equal(batch.edge, host.state.edge)
    np.testing.assert_array_equal(batch.steps, _host_steps(states))
    assert int(np.max(batch.steps)) == host.steps_taken
    if case in ("lbfgs", "adam"):
        assert host.converged.all() and host.steps_taken < optimiser.steps
    if case == "infeasible start":
        assert host.failed.tolist() == [True, False] and host.failure[0] == Failure.OVERLAP
