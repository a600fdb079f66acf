"""The batch driver: :func:`optimise_batch` runs the optimiser from many starts at once entirely
on the device, each start in its own ``lax.while_loop``, so that it can itself be vmapped (the
sweep optimises thousands of points at once, each from several starts).

Contract. Each start takes the steps of the host driver :func:`vswim.optimise.optimise`: the
same update (:func:`vswim.optimise.step.update`) and the same stopping rules
(:func:`vswim.optimise.step.advance`), from the same starting points, at most
``optimiser.steps`` updates, so that the two drivers reach the same optimum (to rounding: a
vmapped ``while_loop`` is compiled differently from the host driver's vmapped step) with the
same ``converged``, ``failed`` and step counts. What the batch driver does not have is the host
driver's history, callbacks, checkpoints and resumption; instead of raising when every start
fails it reports that (``failed.all()``) and leaves the choice to the caller.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from vswim._compile import jit
from vswim.objectives import Evaluation, Problem
from vswim.optimise.step import (
    Optimiser,
    Status,
    StepOutput,
    _evaluate,
    advance,
    begin,
    initial_status,
    is_active,
    update,
)

__all__ = ["BatchResult", "Descent", "descend", "optimise_batch"]


class Descent(NamedTuple):
    """One start of :func:`descend` (the carry of its ``while_loop``).

    Attributes:
        step: updates this start performed (the last may have been refused).
        params, opt_state: its current (last good) unconstrained parameters and optax state.
        value, grad, gnorm: the scaled loss, its gradient and the gradient's norm there.
        status: the :class:`~vswim.optimise.step.Status` of the stopping rules.
    """

    step: jax.Array
    params: Any
    opt_state: Any
    value: jax.Array
    grad: Any
    gnorm: jax.Array
    status: Status


def descend(problem: Problem, params: Any, optimiser: Optimiser) -> Descent:
    """Minimise the scaled loss of ``problem`` from one start ``params`` (no leading axis) in a
    ``lax.while_loop`` that stops when the start is no longer active (failed or converged) or
    after ``optimiser.steps`` updates. Traceable; vmap it over starts."""
    method, rules = optimiser.method, optimiser.rules
    opt_state, value, grad, gnorm, verdict, _ = begin(problem, params, method)
    first = Descent(
        jnp.zeros((), dtype=jnp.int64), params, opt_state, value, grad, gnorm,
        initial_status(verdict, gnorm, rules),
    )  # fmt: skip

    def going(c: Descent) -> jax.Array:
        return (c.step < optimiser.steps) & is_active(c.status)

    def body(c: Descent) -> Descent:
        active = jnp.ones((), dtype=bool)  # the loop runs active starts only
        out: StepOutput = update(problem, c.params, c.opt_state, c.value, c.grad, active, method)
        step = c.step + 1
        status = advance(c.status, step, active, c.value, out, rules)
        return Descent(step, out.params, out.state, out.value, out.grad, out.gnorm, status)

    return jax.lax.while_loop(going, body, first)


class BatchResult(NamedTuple):
    """Outcome of :func:`optimise_batch` over ``B`` starts (each field with leading axis
    ``B`` but ``best``), as :class:`vswim.optimise.OptimisationResult` has it.

    Attributes:
        params: final (last good) unconstrained parameters of every start.
        evaluation: the :class:`~vswim.objectives.Evaluation` of every start's final
            parameters.
        best: index of the start with the lowest final loss among those that did not fail
            (0 when every start failed).
        value, grad_norm: the scaled loss and its gradient norm at the final parameters.
        steps: updates each start performed.
        converged, failed, failure, failure_step, edge: per start, as in
            :class:`vswim.optimise.LoopState`.
    """

    params: Any
    evaluation: Evaluation
    best: jax.Array
    value: jax.Array
    grad_norm: jax.Array
    steps: jax.Array
    converged: jax.Array
    failed: jax.Array
    failure: jax.Array
    failure_step: jax.Array
    edge: jax.Array

    @property
    def best_params(self) -> Any:
        """The unconstrained parameters of the best start."""
        return jax.tree_util.tree_map(lambda x: x[self.best], self.params)


@functools.partial(jit, static_argnames="optimiser")
def optimise_batch(problem: Problem, params: Any, optimiser: Optimiser) -> BatchResult:
    """Minimise the scaled loss of ``problem`` from every start in ``params`` (leading axis
    ``B``), each start by :func:`descend`, and evaluate the final points. Compiled per
    ``optimiser``; inside a traced function (a vmap over sweep points) it is traced with it."""
    runs = jax.vmap(lambda p: descend(problem, p, optimiser))(params)
    evaluation = jax.vmap(lambda p: _evaluate(problem, p))(runs.params)
    s = runs.status
    return BatchResult(
        params=runs.params,
        evaluation=evaluation,
        best=jnp.argmin(jnp.where(s.failed, jnp.inf, evaluation.loss)),
        value=runs.value,
        grad_norm=runs.gnorm,
        steps=runs.step,
        converged=s.converged,
        failed=s.failed,
        failure=s.failure,
        failure_step=s.failure_step,
        edge=s.edge,
    )
