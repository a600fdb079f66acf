"""Gradient-based optimisation of a :class:`~vswim.objectives.Problem` from many starts at once.

One jitted step, vmapped over the starts, advances every start by one optax update (Adam, or
L-BFGS with a zoom line search); the Python loop around it only records the history and decides
convergence, so nothing recompiles inside the loop. A start stops when the gradient norm of the
scaled loss falls below ``gtol``, or when the loss has changed by less than ``rtol`` (relative)
over each of the last ``patience`` steps. An L-BFGS step that would go uphill (a failed line
search) is refused and the method restarted from the current point; a second refusal in a row
ends the start as converged (no descent direction found).

Bad iterates. The loss is ``+inf`` wherever spheres touch, an arm is not positive or the
V-robot's angle leaves ``(0, pi)`` (:func:`~vswim.objectives.evaluate`), so the L-BFGS line
search treats those points, like non-finite ones, as outside the domain and shortens its step
(a start that ends pressed against such a region is flagged ``edge``). Should an update still
land on a point whose loss or gradient is not finite, or that is infeasible (Adam has no line
search), that start is frozen at its last good iterate and reported as failed, with the step
and the reason (:data:`FAILURES`); its history keeps the last good values, so nothing
non-finite is ever reported as a result. If every start fails, :func:`optimise` raises
:class:`OptimisationError` carrying the last good state.

Resuming. The loop is a deterministic function of its :class:`LoopState`: the same state, fed
back through ``resume=``, continues the run bit for bit (same compiled step, same inputs), so
a run checkpointed at any step and resumed ends with exactly the arrays of an uninterrupted
run. :func:`optimise` hands the state to ``on_step`` after the start and after every step;
:mod:`vswim.checkpoint` writes and reads it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from vswim.objectives import Evaluation, Problem, evaluate, loss

__all__ = [
    "FAILURES",
    "OPTIMISERS",
    "LoopState",
    "OptimisationError",
    "OptimisationResult",
    "Optimiser",
    "StepReport",
    "optimise",
    "state_template",
]

OPTIMISERS: tuple[str, ...] = ("lbfgs", "adam")

#: Why a start was frozen on a bad iterate, indexed by :attr:`LoopState.failure` (0: it was not).
FAILURES: tuple[str, ...] = (
    "",
    "the objective is not finite",
    "the gradient is not finite",
    "the spheres overlap (clearance <= 0)",
    "an arm length is not positive",
    "the angle phi leaves (0, pi)",
    "the model is not dissipative here (its resistance is not positive definite)",
)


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


class LoopState(NamedTuple):
    """The state of :func:`optimise`'s loop after ``step`` updates, for ``B`` starts.

    Passing it back as ``optimise(..., resume=state)`` continues the run exactly where it was:
    the loop is deterministic given this state, so the continued run is bit-identical to an
    uninterrupted one.

    Attributes:
        step: updates performed so far, ``k``.
        params: the current (last good) unconstrained parameters, leading axis ``B``.
        opt_state: the optax state of every start (L-BFGS memory and line-search state, or
            Adam's moments), leading axis ``B``.
        value, grad: the scaled loss and its gradient at ``params``.
        loss_history, grad_norm_history: shape ``(k + 1, B)``, row ``j`` at iterate ``j``.
        failed, converged: per start, as in :class:`OptimisationResult`.
        quiet: consecutive steps whose relative loss change was at most ``rtol``.
        stalls: consecutive refused (uphill) L-BFGS steps.
        failure: index into :data:`FAILURES` of why each start was frozen (0: it was not).
        failure_step: the step whose update was refused for that reason (-1: none).
        edge: whether the last update of each start ended against the edge of the domain:
            its L-BFGS line search met a non-finite or infeasible point at every trial step
            it kept (the start then stops by ``rtol``, not at a stationary point).
    """

    step: int
    params: dict[str, Any]
    opt_state: Any
    value: Any
    grad: dict[str, Any]
    loss_history: np.ndarray
    grad_norm_history: np.ndarray
    failed: np.ndarray
    converged: np.ndarray
    quiet: np.ndarray
    stalls: np.ndarray
    failure: np.ndarray
    failure_step: np.ndarray
    edge: np.ndarray

    def failures(self, origins: Sequence[str] | None = None) -> list[str]:
        """One phrase per failed start: ``"start 1 at step 7: the gradient is not finite"``."""
        out = []
        for b in np.flatnonzero(self.failed):
            name = f"start {b}" + (f" ({origins[b]})" if origins is not None else "")
            step = int(self.failure_step[b])
            where = "at its starting point" if step == 0 else f"at step {step}"
            out.append(f"{name} {where}: {FAILURES[int(self.failure[b])]}")
        return out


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
        failure, failure_step: why and when each failed start was frozen (:class:`LoopState`).
        state: the final :class:`LoopState` (``resume=`` it, with more steps, to go on).
    """

    params: dict[str, jax.Array]
    evaluation: Evaluation
    best: int
    loss_history: np.ndarray
    grad_norm_history: np.ndarray
    converged: np.ndarray
    failed: np.ndarray
    steps_taken: int
    failure: np.ndarray
    failure_step: np.ndarray
    state: LoopState

    @property
    def best_params(self) -> dict[str, jax.Array]:
        """The unconstrained parameters of the best start."""
        return jax.tree_util.tree_map(lambda x: x[self.best], self.params)


class OptimisationError(FloatingPointError):
    """No start could be optimised: every start was frozen on a bad iterate (or none had a
    good starting point). ``state`` is the loop's last state (the last good iterates), or
    ``None`` when no start had a good starting point."""

    def __init__(self, message: str, state: LoopState | None = None) -> None:
        super().__init__(message)
        self.state = state


def _tree_where(mask: jax.Array, new: Any, old: Any) -> Any:
    return jax.tree_util.tree_map(lambda a, b: jnp.where(mask, a, b), new, old)


def _measure(problem: Problem, params):
    """Scaled loss, its gradient and norm, and the verdict on the iterate (:func:`_verdict`)."""

    def scaled(p):
        ev = evaluate(problem, p)
        return ev.loss, ev

    (value, ev), grad = jax.value_and_grad(scaled, has_aux=True)(params)
    gnorm = optax.tree.norm(grad)
    return value, grad, gnorm, _verdict(value, gnorm, ev)


def _verdict(value: jax.Array, gnorm: jax.Array, ev: Evaluation) -> jax.Array:
    """0 for a good iterate (finite loss and gradient, spheres apart, arms positive, the angle
    in ``(0, pi)``, a dissipative model), else the index into :data:`FAILURES` of what is wrong
    (infeasibility first: it makes the loss ``+inf``)."""
    feasible = (ev.clearance > 0) & (ev.min_arm > 0) & (ev.angle_margin > 0) & ev.dissipative
    good = jnp.isfinite(value) & jnp.isfinite(gnorm) & feasible
    reason = jnp.select(
        [ev.min_arm <= 0, ev.angle_margin <= 0, ev.clearance <= 0, ~ev.dissipative,
         ~jnp.isfinite(value), ~jnp.isfinite(gnorm)],
        [4, 5, 3, 6, 1, 2],
        default=1,
    )  # fmt: skip
    return jnp.where(good, 0, reason).astype(jnp.int32)


def _strong(tree: Any) -> Any:
    """``tree`` without weak types, so that the state a step returns has the types it took
    (optax's line-search state starts weakly typed, which would compile the step twice)."""
    return jax.tree_util.tree_map(
        lambda x: jax.lax.convert_element_type(x, jnp.result_type(x)), tree
    )


@functools.partial(jax.jit, static_argnames="method")
def _start(problem: Problem, params, method: tuple[str, float, int]):
    def one(p):
        value, grad, gnorm, verdict = _measure(problem, p)
        return _strong(_transformation(method).init(p)), value, grad, gnorm, verdict

    return jax.vmap(one)(params)


@functools.partial(jax.jit, static_argnames="method")
def _step(problem: Problem, params, state, value, grad, active, method: tuple[str, float, int]):
    """One update of every start; starts that are inactive, or whose update lands on a
    non-finite or infeasible iterate, keep their parameters (and get a non-zero verdict)."""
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
            verdict = _verdict(new_value, new_gnorm, evaluate(problem, new_params))
            # zoom marks a last trial outside the domain (non-finite) by an infinite error
            info = optax.tree.get(new_state, "info")
            edge = jnp.isinf(info.decrease_error) & (info.num_linesearch_steps > 0)
        else:
            new_value, new_grad, new_gnorm, verdict = _measure(problem, new_params)
            edge = jnp.zeros((), dtype=bool)
        new_ok = verdict == 0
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
            jnp.where(active, verdict, 0),
            active & edge,
        )

    return jax.vmap(one)(params, state, value, grad, active)


@jax.jit
def _evaluate_all(problem: Problem, params) -> Evaluation:
    return jax.vmap(lambda p: evaluate(problem, p))(params)


def state_template(
    problem: Problem, params: dict[str, jax.Array], optimiser: Optimiser, step: int
) -> LoopState:
    """The shapes and dtypes (``jax.ShapeDtypeStruct`` leaves) of the :class:`LoopState` of
    ``optimise(problem, params, optimiser)`` after ``step`` updates; nothing is computed.

    :mod:`vswim.checkpoint` checks a stored state against it before resuming.
    """
    opt_state, value, *_ = jax.eval_shape(
        functools.partial(_start, method=optimiser.method), problem, params
    )

    def spec(x: Any) -> jax.ShapeDtypeStruct:
        return jax.ShapeDtypeStruct(np.shape(x), np.asarray(x).dtype if np.isscalar(x) else x.dtype)

    (starts,) = value.shape
    rows = jax.ShapeDtypeStruct((step + 1, starts), value.dtype)
    flags = jax.ShapeDtypeStruct((starts,), np.bool_)
    counts = jax.ShapeDtypeStruct((starts,), np.int64)
    params_spec = jax.tree_util.tree_map(spec, params)
    return LoopState(
        step=step,
        params=params_spec,
        opt_state=jax.tree_util.tree_map(spec, opt_state),
        value=spec(value),
        grad=params_spec,
        loss_history=rows,
        grad_norm_history=rows,
        failed=flags,
        converged=flags,
        quiet=counts,
        stalls=counts,
        failure=counts,
        failure_step=counts,
        edge=flags,
    )


def _initial_state(problem: Problem, params, optimiser: Optimiser) -> LoopState:
    opt_state, value, grad, gnorm, verdict = _start(problem, params, optimiser.method)
    verdict = np.asarray(verdict, dtype=np.int64)
    if not (verdict == 0).any():
        raise OptimisationError(
            "no starting point has a finite objective and gradient with the spheres apart and "
            "arms positive; check eps, delta and the geometry bounds"
        )
    failed = verdict != 0
    starts = failed.shape[0]
    return LoopState(
        step=0,
        params=params,
        opt_state=opt_state,
        value=value,
        grad=grad,
        loss_history=np.asarray(value)[None],
        grad_norm_history=np.asarray(gnorm)[None],
        failed=failed,
        converged=~failed & (np.asarray(gnorm) <= optimiser.gtol),
        quiet=np.zeros(starts, dtype=np.int64),
        stalls=np.zeros(starts, dtype=np.int64),
        failure=verdict,
        failure_step=np.where(failed, 0, -1).astype(np.int64),
        edge=np.zeros(starts, dtype=bool),
    )


def optimise(
    problem: Problem,
    params: dict[str, jax.Array],
    optimiser: Optimiser = Optimiser(),
    *,
    progress: Callable[[StepReport], None] | None = None,
    resume: LoopState | None = None,
    on_step: Callable[[LoopState], None] | None = None,
) -> OptimisationResult:
    """Minimise the scaled loss of ``problem`` from every start in ``params`` (leading axis).

    Args:
        problem: the :class:`~vswim.objectives.Problem`.
        params: unconstrained starting parameters, each leaf with leading axis ``B`` (see
            :func:`~vswim.objectives.initial_parameters`, ``random_parameters``).
        optimiser: the :class:`Optimiser` settings.
        progress: called after every step with a :class:`StepReport` (for a progress bar).
        resume: a :class:`LoopState` of an earlier call with the same ``problem``, ``params``
            and ``optimiser``: the loop continues from it (and ``params`` is not used), to the
            very bits of the uninterrupted run.
        on_step: called with the :class:`LoopState` after the start (step 0, not when
            resuming) and after every step, e.g. to write a checkpoint; an exception it raises
            stops the loop and propagates. The state's arrays must not be modified.

    Raises:
        OptimisationError: (a ``FloatingPointError``) no start has a finite, feasible
            starting point, or every start was frozen on a bad iterate; in the second case
            its ``state`` holds the last good iterates.
    """
    if resume is None:
        state = _initial_state(problem, params, optimiser)
        if on_step is not None:
            on_step(state)
    else:
        state = resume
    rows = max(optimiser.steps, state.step) + 1
    losses = np.full((rows, state.failed.shape[0]), np.nan)
    gnorms = np.full_like(losses, np.nan)
    losses[: state.step + 1] = state.loss_history
    gnorms[: state.step + 1] = state.grad_norm_history
    params, opt_state, value, grad = state.params, state.opt_state, state.value, state.grad
    failed, converged, quiet, stalls = state.failed, state.converged, state.quiet, state.stalls
    failure, failure_step, edge = state.failure, state.failure_step, state.edge
    for k in range(state.step + 1, optimiser.steps + 1):
        active = ~(failed | converged)
        if not active.any():
            break
        params, opt_state, value, grad, gnorm, moved, restarted, verdict, edge_k = _step(
            problem, params, opt_state, value, grad, jnp.asarray(active), optimiser.method
        )
        loss_k, gnorm_k = np.asarray(value), np.asarray(gnorm)
        moved, restarted = np.asarray(moved), np.asarray(restarted)
        verdict = np.asarray(verdict, dtype=np.int64)
        frozen = active & (verdict != 0)
        failed = failed | frozen
        failure = np.where(frozen, verdict, failure)
        failure_step = np.where(frozen, k, failure_step)
        edge = np.where(active, np.asarray(edge_k), edge)
        # a second restart in a row: the line search cannot improve on this point
        stalls = np.where(active & restarted, stalls + 1, 0)
        converged = converged | (active & (stalls >= 2))
        with np.errstate(invalid="ignore"):  # inf - inf of a start frozen at step 0
            change = np.abs(loss_k - losses[k - 1]) <= optimiser.rtol * np.abs(loss_k)
        quiet = np.where(active & change, quiet + 1, 0)
        converged = converged | (
            active & moved & ((gnorm_k <= optimiser.gtol) | (quiet >= optimiser.patience))
        )
        losses[k], gnorms[k] = loss_k, gnorm_k
        state = LoopState(
            k, params, opt_state, value, grad, losses[: k + 1], gnorms[: k + 1],
            failed, converged, quiet, stalls, failure, failure_step, edge,
        )  # fmt: skip
        if progress is not None:
            good = ~failed
            best = float(loss_k[good].min()) if good.any() else math.inf
            progress(StepReport(k, loss_k, gnorm_k, ~(failed | converged), best))
        if on_step is not None:
            on_step(state)
    if state.failed.all():
        raise OptimisationError(
            "every start stopped on a bad iterate: " + "; ".join(state.failures()), state
        )
    evaluation = _evaluate_all(problem, state.params)
    final = np.where(state.failed, np.inf, np.asarray(evaluation.loss))
    return OptimisationResult(
        params=state.params,
        evaluation=evaluation,
        best=int(np.argmin(final)),
        loss_history=state.loss_history,
        grad_norm_history=state.grad_norm_history,
        converged=state.converged,
        failed=state.failed,
        steps_taken=state.step,
        failure=state.failure,
        failure_step=state.failure_step,
        state=state,
    )
