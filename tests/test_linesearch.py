"""The zoom line search with one evaluation per trial step (vswim.optimise.linesearch): the
same trial steps and decisions as optax.lbfgs, the same iterates to rounding, one copy of the
loss in the program, and a loud answer where a branch would ask for another point."""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from vswim.optimise import linesearch


def rosenbrock(x):
    return jnp.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2)


def convex(x):
    """Strongly convex and far from quadratic (cosh), so that a step of 1 from afar overshoots
    and the line search zooms; rounding does not grow along its path as on Rosenbrock's."""
    scales = jnp.arange(1.0, x.shape[-1] + 1.0)
    return jnp.sum(scales * jnp.cosh(x - 0.5)) + 0.5 * jnp.sum(x) ** 2


def walk(opt, x, steps, f=convex):
    """``steps`` updates of ``opt`` on ``f`` from ``x``: iterates and state after each (any
    leading axes of ``x`` are vmapped)."""
    value_and_grad = optax.value_and_grad_from_state(f)

    def step(x, state):
        value, grad = value_and_grad(x, state=state)
        updates, state = opt.update(grad, state, x, value=value, grad=grad, value_fn=f)
        return optax.apply_updates(x, updates), state

    for _ in range(x.ndim - 1):
        step = jax.vmap(step)
    step = jax.jit(step)
    state = opt.init(x) if x.ndim == 1 else jax.vmap(opt.init)(x)
    path = []
    for _ in range(steps):
        x, state = step(x, state)
        path.append((x, state))
    return path


def assert_same_walk(ours, theirs):
    """The same number of trial steps at every update, and every iterate and state to
    rounding: the loss and its gradient are evaluated outside optax's ``cond``, where XLA may
    fuse their arithmetic otherwise (a last-bit difference, not a different decision)."""
    for (x, state), (x_ref, state_ref) in zip(ours, theirs, strict=True):
        np.testing.assert_array_equal(
            state[-1].info.num_linesearch_steps, state_ref[-1].info.num_linesearch_steps
        )
        np.testing.assert_allclose(x, x_ref, rtol=1e-13, atol=1e-15)
        assert jax.tree.structure(state) == jax.tree.structure(state_ref)
        for a, b in zip(jax.tree.leaves(state), jax.tree.leaves(state_ref), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)


def test_the_walk_is_optaxs():
    x0 = jnp.zeros(4)
    ours = walk(linesearch.lbfgs(memory_size=10), x0, 12)
    assert_same_walk(ours, walk(optax.lbfgs(memory_size=10), x0, 12))
    # the line search did work (more than one trial step somewhere) and the walk converged
    assert max(int(s[-1].info.num_linesearch_steps) for _, s in ours) >= 2
    grad = jax.grad(convex)(ours[-1][0])
    assert float(jnp.linalg.norm(grad)) < 1e-8


def test_the_first_steps_on_rosenbrock_are_optaxs_to_the_last_bits():
    # a hard valley where L-BFGS amplifies rounding at every step: before it has grown, the
    # two walks agree to a few units in the last place
    x0 = jnp.array([-1.2, 1.0, 0.5, -0.3])
    ours = walk(linesearch.lbfgs(memory_size=10), x0, 6, rosenbrock)
    theirs = walk(optax.lbfgs(memory_size=10), x0, 6, rosenbrock)
    for (x, _), (x_ref, _) in zip(ours, theirs, strict=True):
        np.testing.assert_allclose(x, x_ref, rtol=4e-16 * 4, atol=0)


def test_vmapped_over_starts_as_in_the_compiled_optimiser_step():
    # a batched condition makes optax's cond a select: the branches' trial points differ per
    # start, and each start must still get the evaluation at its own point
    x0 = jnp.array([[0.0, 0.0, 0.0], [2.0, -1.0, 0.3], [0.1, 0.2, 0.3], [1.5, 2.2, 4.9]])
    assert_same_walk(
        walk(linesearch.lbfgs(memory_size=5), x0, 10),
        walk(optax.lbfgs(memory_size=5), x0, 10),
    )


def traced_evaluations(opt):
    calls = []

    def loss(x):
        calls.append(None)
        return rosenbrock(x)

    x = jnp.array([-1.2, 1.0, 0.5])
    value, grad = jax.value_and_grad(rosenbrock)(x)
    jax.make_jaxpr(lambda x, s: opt.update(grad, s, x, value=value, grad=grad, value_fn=loss))(
        x, opt.init(x)
    )
    return len(calls)


def test_the_program_holds_one_copy_of_the_loss():
    assert traced_evaluations(optax.lbfgs(memory_size=3)) == 2  # the zoom and search branches
    assert traced_evaluations(linesearch.lbfgs(memory_size=3)) == 1


def test_a_branch_asking_for_another_point_gets_nan():
    x = jnp.array([0.3, -0.2])
    ls_init, _, _ = linesearch.zoom_linesearch(max_linesearch_steps=5)
    value, grad = jax.value_and_grad(rosenbrock)(x)
    state = ls_init(-grad, x, value=value, grad=grad)
    answers = []

    def wanders(ls, value_and_grad_fn, fn_kwargs):
        # a step that probes at one point and, with the measured numbers, asks for another
        point = optax.tree.add_scale(ls.params, 0.25 + 0.5 * len(answers), ls.updates)
        answers.append(value_and_grad_fn(point)[0])
        return ls._replace(stepsize=jnp.asarray(0.25))

    linesearch._one_evaluation(wanders, jax.value_and_grad(rosenbrock), state)
    assert np.isneginf(answers[0])  # the probe's free evaluation
    assert np.isnan(answers[1])


def test_extra_arguments_to_the_loss_are_refused():
    opt = linesearch.lbfgs(memory_size=3)
    x = jnp.array([0.3, -0.2])
    value, grad = jax.value_and_grad(rosenbrock)(x)
    with pytest.raises(TypeError, match="extra arguments"):
        opt.update(grad, opt.init(x), x, value=value, grad=grad, value_fn=rosenbrock, data=1.0)
