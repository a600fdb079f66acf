"""Gradient-based optimisation of a :class:`~vswim.objectives.Problem` from many starts at once.

One jitted step, vmapped over the starts, advances every start by one optax update (Adam, or
L-BFGS with a zoom line search); the Python loop around it only records the history and decides
convergence, so nothing recompiles inside the loop. A start stops when the gradient norm of the
scaled loss falls below ``gtol``, or when the loss has changed by less than ``rtol`` (relative)
over each of the last ``patience`` steps. A start whose loss or gradient is not finite, or whose
iterate makes spheres overlap or an arm non-positive, is frozen at its last good iterate and
reported as failed. An L-BFGS step that would go uphill (a failed line search) is refused and
the method restarted from the current point; a second refusal in a row ends the start as
converged (no descent direction found).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from vswim.objectives import Evaluation, Problem, evaluate, loss

__all__ = ["OPTIMISERS", "OptimisationResult", "Optimiser", "StepReport", "optimise"]

OPTIMISERS: tuple[str, ...] = ("lbfgs", "adam")


@dataclasses.dataclass(frozen=True)
class Optimiser:
    """Optimiser settings.

    Attributes:
        name: ``"lbfgs"`` (optax L-BFGS, zoom line search) or ``"adam"``.
        learning_rate: Adam's step size (L-BFGS chooses its own by line search).
        steps: the most updates per start.
        gtol: stop a start when ``|grad loss| <= gtol`` (loss scaled to order one).
        rtol: stop a start when ``|loss_k - loss_{k-1}| <= rtol * |loss_k|`` for ``patience``
            consecutive steps.
        patience: see ``rtol``.
        memory: L-BFGS history size.
    """

    name: str = "lbfgs"
    learning_rate: float = 0.05
    steps: int = 200
    gtol: float = 1e-9
    rtol: float = 1e-13
    patience: int = 5
    memory: int = 10

    def __post_init__(self) -> None:
        if self.name not in OPTIMISERS:
            raise ValueError(f"optimiser name must be one of {OPTIMISERS}, got {self.name!r}")
        for field in ("learning_rate", "gtol", "rtol"):
            if not getattr(self, field) > 0:
                raise ValueError(f"optimiser {field} must be > 0, got {getattr(self, field)!r}")
        for field in ("steps", "patience", "memory"):
            if not (isinstance(getattr(self, field), int) and getattr(self, field) >= 1):
                raise ValueError(f"optimiser {field} must be an integer >= 1")

    @property
    def method(self) -> tuple[str, float, int]:
        """What the compiled update depends on (the stopping rules do not)."""
        return (self.name, self.learning_rate, self.memory)

    def transformation(self) -> optax.GradientTransformationExtraArgs:
        """The optax transformation these settings describe."""
        return _transformation(self.method)


def _transformation(method: tuple[str, float, int]) -> optax.GradientTransformationExtraArgs:
    name, learning_rate, memory = method
    if name == "adam":
        return optax.adam(learning_rate)
    return optax.lbfgs(memory_size=memory)


class StepReport(NamedTuple):
    """What the loop knows after a step (passed to the ``progress`` callback)."""

    step: int
    loss: np.ndarray
    grad_norm: np.ndarray
    active: np.ndarray
    best: float


class OptimisationResult(NamedTuple):
    """Outcome of :func:`optimise` over ``B`` starts.

    Attributes:
        params: final (last good) unconstrained parameters of every start, leading axis ``B``.
        evaluation: the :class:`~vswim.objectives.Evaluation` of every start's final parameters.
        best: index of the start with the lowest final loss among those that did not fail.
        loss_history, grad_norm_history: shape ``(steps_taken + 1, B)``; row ``k`` is the loss
            (scaled) and gradient norm at iterate ``k``; frozen starts repeat their last row.
        converged: which starts met ``gtol`` or ``rtol``.
        failed: which starts were frozen on a non-finite or infeasible iterate.
        steps_taken: updates performed (the longest-running start).
    """

    params: dict[str, jax.Array]
    evaluation: Evaluation
    best: int
    loss_history: np.ndarray
    grad_norm_history: np.ndarray
    converged: np.ndarray
    failed: np.ndarray
    steps_taken: int

    @property
    def best_params(self) -> dict[str, jax.Array]:
        """The unconstrained parameters of the best start."""
        return jax.tree_util.tree_map(lambda x: x[self.best], self.params)


def _tree_where(mask: jax.Array, new: Any, old: Any) -> Any:
    return jax.tree_util.tree_map(lambda a, b: jnp.where(mask, a, b), new, old)


def _measure(problem: Problem, params):
    """Scaled loss, its gradient and norm, and whether the iterate is finite and feasible."""

    def scaled(p):
        ev = evaluate(problem, p)
        return ev.loss, ev

    (value, ev), grad = jax.value_and_grad(scaled, has_aux=True)(params)
    gnorm = optax.tree.norm(grad)
    return value, grad, gnorm, _acceptable(value, gnorm, ev)


def _acceptable(value: jax.Array, gnorm: jax.Array, ev: Evaluation) -> jax.Array:
    """A finite loss and gradient, spheres apart and arms positive."""
    return jnp.isfinite(value) & jnp.isfinite(gnorm) & (ev.clearance > 0) & (ev.min_arm > 0)


def _strong(tree: Any) -> Any:
    """``tree`` without weak types, so that the state a step returns has the types it took
    (optax's line-search state starts weakly typed, which would compile the step twice)."""
    return jax.tree_util.tree_map(
        lambda x: jax.lax.convert_element_type(x, jnp.result_type(x)), tree
    )


@functools.partial(jax.jit, static_argnames="method")
def _start(problem: Problem, params, method: tuple[str, float, int]):
    def one(p):
        value, grad, gnorm, ok = _measure(problem, p)
        return _strong(_transformation(method).init(p)), value, grad, gnorm, ok

    return jax.vmap(one)(params)


@functools.partial(jax.jit, static_argnames="method")
def _step(problem: Problem, params, state, value, grad, active, method: tuple[str, float, int]):
    """One update of every start; starts that are inactive, or whose update lands on a
    non-finite or infeasible iterate, keep their parameters."""
    opt = _transformation(method)

    def one(params, state, value, grad, active):
        if method[0] == "lbfgs":
            updates, new_state = opt.update(
                grad, state, params, value=value, grad=grad,
                value_fn=functools.partial(loss, problem),
            )  # fmt: skip
        else:
            updates, new_state = opt.update(grad, state, params)
        new_params = optax.apply_updates(params, updates)
        if method[0] == "lbfgs":
            # the line search has already evaluated the loss and its gradient at new_params
            new_value = optax.tree.get(new_state, "value")
            new_grad = optax.tree.get(new_state, "grad")
            new_gnorm = optax.tree.norm(new_grad)
            new_ok = _acceptable(new_value, new_gnorm, evaluate(problem, new_params))
        else:
            new_value, new_grad, new_gnorm, new_ok = _measure(problem, new_params)
        # a line search that fails may return an uphill step: refuse it and restart the
        # method from the current point (for L-BFGS: forget the curvature pairs)
        # (Adam is not a descent method: its steps are taken as they come)
        downhill = (new_value <= value + 1e-13 * jnp.abs(value)) | (method[0] != "lbfgs")
        move = active & new_ok & downhill
        restart = active & new_ok & ~downhill
        new_state = _tree_where(restart, _strong(opt.init(params)), new_state)
        return (
            _tree_where(move, new_params, params),
            _tree_where(move | restart, new_state, state),
            jnp.where(move, new_value, value),
            _tree_where(move, new_grad, grad),
            jnp.where(move, new_gnorm, optax.tree.norm(grad)),
            move,
            restart,
        )

    return jax.vmap(one)(params, state, value, grad, active)


@jax.jit
def _evaluate_all(problem: Problem, params) -> Evaluation:
    return jax.vmap(lambda p: evaluate(problem, p))(params)


def optimise(
    problem: Problem,
    params: dict[str, jax.Array],
    optimiser: Optimiser = Optimiser(),
    *,
    progress: Callable[[StepReport], None] | None = None,
) -> OptimisationResult:
    """Minimise the scaled loss of ``problem`` from every start in ``params`` (leading axis).

    Args:
        problem: the :class:`~vswim.objectives.Problem`.
        params: unconstrained starting parameters, each leaf with leading axis ``B`` (see
            :func:`~vswim.objectives.initial_parameters`, ``random_parameters``).
        optimiser: the :class:`Optimiser` settings.
        progress: called after every step with a :class:`StepReport` (for a progress bar).

    Raises:
        FloatingPointError: no start has a finite, feasible starting point.
    """
    state, value, grad, gnorm, ok = _start(problem, params, optimiser.method)
    ok = np.asarray(ok)
    if not ok.any():
        raise FloatingPointError(
            "no starting point has a finite objective and gradient with the spheres apart and "
            "arms positive; check eps, delta and the geometry bounds"
        )
    losses, gnorms = [np.asarray(value)], [np.asarray(gnorm)]
    failed = ~ok
    converged = np.asarray(gnorm) <= optimiser.gtol
    quiet = np.zeros(ok.shape, dtype=int)
    stalls = np.zeros(ok.shape, dtype=int)
    steps_taken = 0
    for k in range(1, optimiser.steps + 1):
        active = ~(failed | converged)
        if not active.any():
            break
        params, state, value, grad, gnorm, moved, restarted = _step(
            problem, params, state, value, grad, jnp.asarray(active), optimiser.method
        )
        loss_k, gnorm_k = np.asarray(value), np.asarray(gnorm)
        moved, restarted = np.asarray(moved), np.asarray(restarted)
        failed |= active & ~moved & ~restarted
        # a second restart in a row: the line search cannot improve on this point
        stalls = np.where(active & restarted, stalls + 1, 0)
        converged |= active & (stalls >= 2)
        change = np.abs(loss_k - losses[-1]) <= optimiser.rtol * np.abs(loss_k)
        quiet = np.where(active & change, quiet + 1, 0)
        converged |= active & moved & ((gnorm_k <= optimiser.gtol) | (quiet >= optimiser.patience))
        losses.append(loss_k)
        gnorms.append(gnorm_k)
        steps_taken = k
        if progress is not None:
            good = ~failed
            progress(
                StepReport(k, loss_k, gnorm_k, ~(failed | converged), float(loss_k[good].min()))
            )
    evaluation = _evaluate_all(problem, params)
    final = np.where(failed, np.inf, np.asarray(evaluation.loss))
    return OptimisationResult(
        params=params,
        evaluation=evaluation,
        best=int(np.argmin(final)),
        loss_history=np.stack(losses),
        grad_norm_history=np.stack(gnorms),
        converged=converged,
        failed=failed,
        steps_taken=steps_taken,
    )
