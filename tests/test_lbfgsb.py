"""The ``"lbfgsb"`` optimiser (vswim.optimise.lbfgsb): SciPy's L-BFGS-B around one compiled
value-and-gradient, checked against the small-amplitude theory, the compiled L-BFGS's optimum
and the stopping and failure rules the compiled optimisers follow."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
import vswim.optimise as optimise_module
from vswim import objectives
from vswim.app import checkpoint
from vswim.objectives import Problem, decode, random_parameters
from vswim.optimise import (
    COMPILED,
    HOST_DRIVEN,
    OPTIMISERS,
    Failure,
    LoopState,
    OptimisationError,
    Optimiser,
    lbfgsb,
    optimise,
    optimise_batch,
)

LBFGSB = Optimiser("lbfgsb", steps=200)


def make(robot, eps, objective, stroke, **kwargs):
    base = dict(
        robot=robot, eps=eps, fixed_stroke=vswim.harmonic_stroke(np.pi / 2),
        budget_value=np.sqrt(2.0), Phi_bounds=(np.pi / 6, 5 * np.pi / 6),
        rho_bounds=(0.01, 100.0), objective=objective, stroke=stroke, samples=16,
    )  # fmt: skip
    return Problem(**(base | kwargs))


def phase_lag(stroke):
    lag = np.angle(stroke.cos[0, 0] - 1j * stroke.sin[0, 0]) - np.angle(
        stroke.cos[1, 0] - 1j * stroke.sin[1, 0]
    )
    return float(np.mod(lag, 2 * np.pi))


def test_registered_as_a_host_driven_optimiser():
    assert OPTIMISERS == ("lbfgs", "adam", "lbfgsb")
    assert COMPILED == ("lbfgs", "adam") and HOST_DRIVEN == ("lbfgsb",)
    assert not LBFGSB.compiled and Optimiser("lbfgs").compiled


def test_small_amplitude_phase_optimum_is_half_pi():
    # drift = eps^2 delta U sin(theta) + O(eps^4, eps^2 delta^2): the optimum theta -> pi/2
    robot = vswim.VRobot(1.2, 0.3, 1e-3)
    pb = make(robot, 1e-3, "drift", "phase", hydro="paper", samples=32)
    res = optimise(pb, random_parameters(pb, jax.random.key(0), 3), LBFGSB)
    assert res.converged.all() and not res.failed.any() and not res.state.edge.any()
    thetas = np.pi * jax.nn.sigmoid(np.asarray(res.params["theta"]))
    np.testing.assert_allclose(thetas, np.pi / 2, atol=1e-5)
    _, stroke = decode(pb, res.best_params)
    assert phase_lag(stroke) == pytest.approx(np.pi / 2, abs=1e-5)


EIGHT = dict(
    robot=vswim.VRobot(np.pi / 2, 0.15, 0.01), eps=0.1, objective="efficiency",
    stroke="fourier", budget="amplitude", modes=8, hydro="rpy", samples=32,
)  # fmt: skip


def test_eight_mode_efficiency_optimum_agrees_with_the_compiled_lbfgs():
    pb = make(**EIGHT)
    params = {"coefficients": jnp.asarray(np.random.default_rng(0).normal(size=(1, 32)))}
    rules = dict(steps=500, gtol=1e-300, rtol=1e-12, patience=2)
    ours = optimise(pb, params, Optimiser("lbfgsb", **rules))
    theirs = optimise(pb, params, Optimiser("lbfgs", **rules))
    assert ours.converged.all() and theirs.converged.all()
    # the same optimum: the loss to 1e-9 relative, the stroke (scale-free parameters: the
    # coefficients are normalised to the amplitude budget) to 1e-4 of its norm
    loss, ref = float(ours.evaluation.loss[0]), float(theirs.evaluation.loss[0])
    assert loss == pytest.approx(ref, rel=1e-9)
    a, b = (decode(pb, r.best_params)[1] for r in (ours, theirs))
    za = np.concatenate([np.ravel(a.cos), np.ravel(a.sin)])
    zb = np.concatenate([np.ravel(b.cos), np.ravel(b.sin)])
    assert np.linalg.norm(za - zb) <= 1e-4 * np.linalg.norm(zb)
    # the result carries what the compiled optimiser's does, shaped alike
    assert ours.loss_history.shape == (ours.steps_taken + 1, 1)
    assert ours.grad_norm_history.shape == ours.loss_history.shape
    assert ours.loss_history[-1, 0] == pytest.approx(loss, rel=1e-12)
    assert np.all(np.diff(ours.loss_history[:, 0]) <= 0)  # L-BFGS-B descends
    assert set(ours.evaluation._fields) == set(theirs.evaluation._fields)
    for x, y in zip(ours.evaluation, theirs.evaluation, strict=True):
        assert np.shape(x) == np.shape(y)


def test_stopping_rules_steps_gtol_and_rtol():
    pb = make(**EIGHT)
    params = random_parameters(pb, jax.random.key(1), 2)
    # steps is L-BFGS-B's maxiter: not converged when it binds
    short = optimise(pb, params, Optimiser("lbfgsb", steps=3, gtol=1e-300, rtol=1e-300))
    assert short.steps_taken == 3 and not short.converged.any() and not short.failed.any()
    assert short.loss_history.shape == (4, 2)
    # gtol is on the Euclidean norm of the gradient, tested after every iteration
    loose = optimise(pb, params, Optimiser("lbfgsb", steps=200, gtol=1e-3))
    assert loose.converged.all()
    for b in range(2):
        g = loose.grad_norm_history[:, b]
        k = int(np.argmax(g <= 1e-3))
        assert g[k] <= 1e-3 and (g[:k] > 1e-3).all()
        np.testing.assert_array_equal(g[k:], g[k])  # stopped there: the row repeats
    # a start whose gradient is already below gtol takes no step
    done = optimise(pb, params, Optimiser("lbfgsb", gtol=1e6))
    assert done.steps_taken == 0 and done.converged.all()
    # rtol over patience steps, as advance() counts them
    quiet = optimise(pb, params, Optimiser("lbfgsb", steps=500, gtol=1e-300, rtol=1e-6,
                                           patience=3))  # fmt: skip
    for b in range(2):
        h = quiet.loss_history[:, b]
        change = np.abs(np.diff(h)) <= 1e-6 * np.abs(h[1:])
        last = int(np.flatnonzero(np.diff(h) != 0)[-1]) + 1 if np.any(np.diff(h)) else 0
        assert change[last - 3 : last].all()


def test_progress_and_on_step_see_every_iteration():
    pb = make(**EIGHT)
    params = random_parameters(pb, jax.random.key(1), 2)
    reports, states = [], []
    res = optimise(pb, params, Optimiser("lbfgsb", steps=8, gtol=1e-300),
                   progress=reports.append, on_step=states.append)  # fmt: skip
    assert len(reports) == 16 and [r.step for r in reports] == [*range(1, 9)] * 2
    assert [r.active.tolist() for r in reports[:1] + reports[8:9]] == [[True, False],
                                                                       [False, True]]  # fmt: skip
    assert all(isinstance(s, LoopState) for s in states) and states[0].step == 0
    assert len(states) == 17 and states[-1].step == res.steps_taken == 8
    # the state is what a checkpoint stores (no optimiser state: it cannot be resumed)
    assert states[-1].opt_state == ()
    checkpoint.encode(states[-1], {})


def test_resume_and_the_batch_driver_are_refused():
    pb = make(**EIGHT)
    params = random_parameters(pb, jax.random.key(1), 1)
    state = optimise(pb, params, Optimiser("lbfgsb", steps=2)).state
    with pytest.raises(ValueError, match="'lbfgsb' cannot resume"):
        optimise(pb, params, Optimiser("lbfgsb", steps=4), resume=state)
    with pytest.raises(ValueError, match="driven from the host"):
        optimise_batch(pb, params, Optimiser("lbfgsb"))


def test_infeasible_start_is_reported_failed_and_others_proceed():
    robot = vswim.VRobot(0.5, 1.0, 0.3)  # big spheres: a closed V overlaps
    pb = make(robot, 0.05, "drift", "phase", geometry=("Phi",), Phi_bounds=(0.05, 3.0))
    params = {"theta": jnp.array([0.0, 0.0]), "Phi": jnp.array([-6.0, 0.0])}  # Phi ~ 0.06, 1.5
    res = optimise(pb, params, Optimiser("lbfgsb", steps=20))
    assert res.failed.tolist() == [True, False] and res.best == 1
    assert res.failure[0] == Failure.OVERLAP and res.failure_step[0] == 0
    assert np.isfinite(res.loss_history[:, 1]).all()


# --- bad points (the faults of tests/test_optimise.py, injected into the objective) --------


@pytest.fixture
def poison(monkeypatch):
    def clear():
        lbfgsb.clear_cache()

    def install(fn):
        monkeypatch.setattr(optimise_module.step, "evaluate", fn)
        clear()

    yield install
    monkeypatch.undo()
    clear()


def _theta_wall(kind):
    """The true objective, but for ``theta = pi sigmoid(u) > 0.9`` its value is NaN
    (``kind = "value"``) or its gradient infinite (``"gradient"``)."""
    u0 = float(np.log(0.9 / (np.pi - 0.9)))

    @jax.custom_jvp
    def spike(u):
        return 0.0 * u

    @spike.defjvp
    def _(primals, tangents):
        (u,), (du,) = primals, tangents
        return 0.0 * u, jnp.where(u > u0, jnp.inf, 0.0) * du

    def evaluate(problem, params):
        ev = objectives.evaluate(problem, params)
        if kind == "value":
            return ev._replace(loss=jnp.where(params["theta"] > u0, jnp.nan, ev.loss))
        return ev._replace(loss=ev.loss + spike(params["theta"]))

    return evaluate, u0


PHASE = dict(robot=vswim.VRobot(1.2, 0.3, 0.05), eps=0.2, objective="drift", stroke="phase",
             hydro="rpy", samples=15)  # fmt: skip
BELOW = {"theta": jnp.array([-3.0, -2.5])}  # theta = 0.15, 0.23: both must cross theta = 0.9


def test_non_finite_gradient_freezes_the_start_at_its_last_good_iterate(poison):
    evaluate, u0 = _theta_wall("gradient")
    poison(evaluate)
    seen: list[LoopState] = []
    with pytest.raises(OptimisationError, match="the gradient is not finite") as err:
        optimise(make(**PHASE), BELOW, Optimiser("lbfgsb", steps=60), on_step=seen.append)
    state = err.value.state
    assert state.failed.all() and (state.failure == Failure.NON_FINITE_GRADIENT).all()
    u = np.asarray(state.params["theta"])
    assert np.isfinite(u).all() and (u <= u0).all()
    assert np.isfinite(state.loss_history).all() and np.isfinite(state.grad_norm_history).all()
    for b in range(2):
        k = int(state.failure_step[b])
        assert k >= 1
        np.testing.assert_array_equal(state.loss_history[k:, b], state.loss_history[k - 1, b])


def test_nan_region_stops_the_line_search_at_the_edge(poison):
    evaluate, u0 = _theta_wall("value")
    poison(evaluate)
    res = optimise(make(**PHASE), BELOW, Optimiser("lbfgsb", steps=60))
    # like the compiled L-BFGS: no start fails, none crosses the wall, flagged edge
    assert not res.failed.any() and res.converged.all() and res.state.edge.all()
    u = np.asarray(res.params["theta"])
    assert (u <= u0).all()
    assert np.isfinite(res.loss_history).all()
    assert (res.grad_norm_history[-1] > 1e-3).all()  # not at a stationary point


def test_overlapping_spheres_are_never_an_iterate(poison):
    def push_phi_down(problem, params):
        ev = objectives.evaluate(problem, params)
        return ev._replace(loss=ev.loss + 100.0 * params["Phi"])

    poison(push_phi_down)
    robot = vswim.VRobot(1.0, 1.0, 0.3)  # big spheres (radii 0.2 L): a closed V overlaps
    pb = make(robot, 0.05, "drift", "fixed", geometry=("Phi",), Phi_bounds=(0.05, 3.0),
              hydro="rpy")  # fmt: skip
    state = optimise(pb, {"Phi": jnp.array([-1.0])}, Optimiser("lbfgsb", steps=60)).state
    assert not state.failed.any() and state.edge.all()
    ev = objectives.evaluate(pb, jax.tree_util.tree_map(lambda x: x[0], state.params))
    assert 0 < float(ev.clearance) < 0.55 and np.isfinite(float(ev.loss))
    assert np.isfinite(state.loss_history).all()


def test_one_blas_thread_restores_the_thread_counts():
    libs = lbfgsb._blas_libraries()
    before = [get() for get, _ in libs]
    with lbfgsb.one_blas_thread():
        assert all(get() == 1 for get, _ in libs)
    assert [get() for get, _ in libs] == before
