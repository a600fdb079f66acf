"""optax's zoom line search (Nocedal & Wright, Algorithms 3.5 and 3.6) with one evaluation of
the loss and its gradient per trial step.

optax's step of the line search is ``lax.cond(interval_found, zoom, search)``, and each
branch evaluates the loss and its gradient at its own trial step. The program therefore holds
two copies of the simulation and its adjoint; and under ``vmap`` over the starts (the compiled
optimiser step) the condition is batched, the ``cond`` becomes a ``select``, and both
simulations run at every trial.

Which trial step a branch takes does not depend on what the evaluation returns. So each step
of the line search here runs optax's own step twice around one evaluation:

1. a probe, with an evaluation that costs nothing (value ``-inf``, gradient zero: both of the
   strong Wolfe conditions hold, so the probe ends "done" and never takes optax's fallback to
   the safe step), which yields the trial step size ``eta`` that the branch would take;
2. the loss and its gradient at ``w + eta u``, computed once, outside any ``cond``;
3. optax's step again, its evaluation answering with those numbers.

Step 3 does optax's arithmetic on the numbers optax's evaluation would return, so the
trial steps and the line search's decisions are optax's. The loss and its gradient are
evaluated outside optax's ``cond``, where XLA may fuse their arithmetic otherwise: they can
differ from optax's in the last bit, and an optimisation carries that along as rounding
(``tests/test_linesearch.py`` compares the walk with ``optax.lbfgs``). Should a branch ever ask
for a point other than the probed one, its evaluation answers NaN, which the optimiser refuses
as a bad iterate, rather than a value belonging to another point.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import optax

# optax exports the transformation (scale_by_zoom_linesearch) but not the three functions it
# is made of; the test of this module checks, against optax.lbfgs, that they still mean what
# this module takes them to mean
from optax._src.linesearch import zoom_linesearch

__all__ = ["lbfgs", "scale_by_zoom_linesearch"]

#: The line search's settings in ``optax.lbfgs`` (its default ``linesearch``).
MAX_LINESEARCH_STEPS = 20


def scale_by_zoom_linesearch(
    max_linesearch_steps: int = MAX_LINESEARCH_STEPS,
    initial_guess_strategy: str = "one",
) -> optax.GradientTransformationExtraArgs:
    """``optax.scale_by_zoom_linesearch`` (its other settings at optax's defaults) with one
    evaluation of ``value_fn`` and its gradient per trial step, and otherwise the same
    transformation: the same state and the same trial steps (numbers to rounding).

    Args:
        max_linesearch_steps: the most trial steps per update.
        initial_guess_strategy: ``"one"`` (each line search starts from a step of 1, as in
            ``optax.lbfgs``) or ``"keep"`` (from the last step size taken).
    """
    reference = optax.scale_by_zoom_linesearch(
        max_linesearch_steps, initial_guess_strategy=initial_guess_strategy
    )
    init_ls, step_ls, cond_ls = zoom_linesearch(max_linesearch_steps=max_linesearch_steps)

    def update_fn(
        updates: Any,
        state: Any,
        params: Any,
        *,
        value: jax.Array,
        grad: Any,
        value_fn: Callable[[Any], jax.Array],
        **extra_args: Any,
    ) -> tuple[Any, Any]:
        if extra_args:
            raise TypeError(
                f"the loss takes the parameters alone; got extra arguments {sorted(extra_args)}"
            )
        value_and_grad = jax.value_and_grad(value_fn)
        start = init_ls(
            updates, params, value=value, grad=grad,
            prev_stepsize=state.learning_rate, initial_guess_strategy=initial_guess_strategy,
        )  # fmt: skip
        final = jax.lax.while_loop(
            cond_ls, functools.partial(_one_evaluation, step_ls, value_and_grad), start
        )
        info = type(state.info)(
            num_linesearch_steps=final.count,
            decrease_error=final.decrease_error,
            curvature_error=final.curvature_error,
        )
        new_state = state._replace(
            learning_rate=final.stepsize, value=final.value, grad=final.grad, info=info
        )
        scaled = optax.tree.scale(final.stepsize, updates)
        return scaled, optax.tree.cast_like(new_state, other_tree=state)

    return optax.GradientTransformationExtraArgs(reference.init, update_fn)


def _one_evaluation(
    step_ls: Callable[..., Any], value_and_grad: Callable[[Any], tuple[jax.Array, Any]], ls: Any
) -> Any:
    """One step of the zoom line search from its state ``ls``, evaluating the loss once."""

    def free(point: Any) -> tuple[jax.Array, Any]:
        # both Wolfe conditions hold at a value of -inf with a flat slope: the probe is "done"
        return jnp.asarray(-jnp.inf, ls.value.dtype), optax.tree.zeros_like(point)

    probe = step_ls(ls, value_and_grad_fn=free, fn_kwargs={})
    point = optax.tree.add_scale(ls.params, probe.stepsize, ls.updates)
    value, grad = value_and_grad(point)

    def measured(asked: Any) -> tuple[jax.Array, Any]:
        same = jnp.all(jnp.stack([jnp.all(a == p) for a, p in zip(
            jax.tree.leaves(asked), jax.tree.leaves(point), strict=True)]))  # fmt: skip
        return jnp.where(same, value, jnp.nan), grad

    return step_ls(ls, value_and_grad_fn=measured, fn_kwargs={})


def lbfgs(memory_size: int) -> optax.GradientTransformationExtraArgs:
    """``optax.lbfgs(memory_size=...)``, its zoom line search evaluating once per trial step
    (:func:`scale_by_zoom_linesearch`); the same iterates as optax's, to rounding."""
    return optax.lbfgs(memory_size=memory_size, linesearch=scale_by_zoom_linesearch())
