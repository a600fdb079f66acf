"""The host driver: :func:`optimise` runs the optimiser from many starts at once in a Python
loop, with a progress callback, a callback after every step (checkpoints), resumption and the
whole history.

Contract. Every step is one call of the compiled update :func:`vswim.optimise.step._step`
(vmapped over the starts, compiled once per method: nothing recompiles inside the loop),
followed by the stopping rules :func:`vswim.optimise.step.advance` on the step's outputs, the
same rules the batch driver (:func:`vswim.optimise.optimise_batch`) applies inside its
``while_loop``. A start stops when the gradient norm of the scaled loss falls below ``gtol``,
or when the loss has changed by less than ``rtol`` (relative) over each of the last
``patience`` steps. An L-BFGS step that would go uphill (a failed line search) is refused and
the method restarted from the current point; a second refusal in a row ends the start as
converged (no descent direction found).

Bad iterates. The loss is ``+inf`` wherever spheres touch, an arm is not positive or the
V-robot's angle leaves ``(0, pi)`` (:func:`~vswim.objectives.evaluate`), so the L-BFGS line
search treats those points, like non-finite ones, as outside the domain and shortens its step
(a start that ends pressed against such a region is flagged ``edge``). Should an update still
land on a point whose loss or gradient is not finite, or that is infeasible (Adam has no line
search), that start is frozen at its last good iterate and reported as failed, with the step
and the reason (a :class:`~vswim.optimise.Failure`); its history keeps the last good values,
so nothing non-finite is ever reported as a result. If every start fails, :func:`optimise`
raises :class:`OptimisationError` carrying the last good state.

Resuming. The loop is a deterministic function of its :class:`LoopState`: the same state, fed
back through ``resume=``, continues the run bit for bit (same compiled step, same inputs), so
a run checkpointed at any step and resumed ends with exactly the arrays of an uninterrupted
run. :func:`optimise` hands the state to ``on_step`` after the start and after every step;
:mod:`vswim.app.checkpoint` writes and reads it.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import functools
import gc
import math
import threading
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import jax
import numpy as np

from vswim import _aot as aot
from vswim.objectives import Evaluation, Problem
from vswim.optimise.step import (
    Failure,
    Optimiser,
    Rules,
    Status,
    StepOutput,
    _start,
    _step,
    advance,
    diagnose,
    initial_status,
    is_active,
)

__all__ = [
    "LoopState",
    "OptimisationError",
    "OptimisationResult",
    "StepReport",
    "optimise",
    "state_template",
]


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
        failure: the :class:`~vswim.optimise.Failure` code of why each start was frozen (0:
            it was not).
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

    @property
    def status(self) -> Status:
        """The per-start flags and counters of the stopping rules."""
        return Status(self.failed, self.converged, self.quiet, self.stalls, self.failure,
                      self.failure_step, self.edge)  # fmt: skip

    def failures(self, origins: Sequence[str] | None = None) -> list[str]:
        """One phrase per failed start: ``"start 1 at step 7: the gradient is not finite"``."""
        out = []
        for b in np.flatnonzero(self.failed):
            name = f"start {b}" + (f" ({origins[int(b)]})" if origins is not None else "")
            step = int(self.failure_step[b])
            where = "at its starting point" if step == 0 else f"at step {step}"
            out.append(f"{name} {where}: {Failure(int(self.failure[b])).message}")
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

    @classmethod
    def of(cls, state: LoopState, evaluation: Evaluation) -> OptimisationResult:
        """The result of the final ``state`` of the starts and the ``evaluation`` of their
        parameters: the best is the lowest final loss among the starts that did not fail."""
        final = np.where(state.failed, np.inf, np.asarray(evaluation.loss))
        return cls(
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

    @property
    def best_params(self) -> dict[str, jax.Array]:
        """The unconstrained parameters of the best start."""
        # indexed in NumPy: a JAX index would compile a program for each leaf's shape
        return jax.tree_util.tree_map(
            lambda x: jax.device_put(np.asarray(x)[self.best]), self.params
        )


class OptimisationError(FloatingPointError):
    """No start could be optimised: every start was frozen on a bad iterate (or none had a
    good starting point). ``state`` is the loop's last state (the last good iterates), or
    ``None`` when no start had a good starting point."""

    def __init__(self, message: str, state: LoopState | None = None) -> None:
        super().__init__(message)
        self.state = state


def state_template(
    problem: Problem, params: dict[str, jax.Array], optimiser: Optimiser, step: int
) -> LoopState:
    """The shapes and dtypes (``jax.ShapeDtypeStruct`` leaves) of the :class:`LoopState` of
    ``optimise(problem, params, optimiser)`` after ``step`` updates; nothing is computed.

    :mod:`vswim.app.checkpoint` checks a stored state against it before resuming.
    """
    opt_state, value, *_ = jax.eval_shape(
        functools.partial(_start, method=optimiser.method), problem, params
    )

    def spec(x: Any) -> jax.ShapeDtypeStruct:
        return jax.ShapeDtypeStruct(np.shape(x), np.asarray(x).dtype if np.isscalar(x) else x.dtype)

    (starts,) = value.shape
    # (a template: shapes and dtypes where the state holds arrays)
    rows: Any = jax.ShapeDtypeStruct((step + 1, starts), value.dtype)
    flags: Any = jax.ShapeDtypeStruct((starts,), np.bool_)
    counts: Any = jax.ShapeDtypeStruct((starts,), np.int64)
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


#: The default settings (an :class:`Optimiser` is immutable).
_DEFAULT = Optimiser()


def _host(status: Status) -> Status:
    """``status`` as NumPy arrays (booleans, and ``int64`` counters and codes), as
    :class:`LoopState` holds and :mod:`vswim.app.checkpoint` stores them."""
    flags = ("failed", "converged", "edge")
    return Status(**{
        name: np.array(x, dtype=bool if name in flags else np.int64)
        for name, x in status._asdict().items()
    })  # fmt: skip


def _advance(
    status: Status, step: int, active: Any, previous: Any, out: StepOutput, rules: Rules
) -> Status:
    """:func:`~vswim.optimise.step.advance` on host (NumPy) arrays: the same decisions
    (comparisons and IEEE arithmetic), with no program to compile for them."""
    fields = ("value", "gnorm", "moved", "restarted", "verdict", "edge")
    arrays: dict[str, Any] = {name: np.asarray(getattr(out, name)) for name in fields}
    host = out._replace(**arrays)
    with np.errstate(invalid="ignore"):  # a start frozen at step 0 compares inf with inf
        return advance(status, step, active, previous, host, rules, xp=np)


def _diagnosed(problem: Problem, out: StepOutput, optimiser: Optimiser) -> np.ndarray:
    """The verdicts of a step (:func:`~vswim.optimise.step._step` judges a refused L-BFGS
    iterate on its loss and gradient alone) with each bad iterate's reason named from the
    evaluation of the proposed parameters: by the start's program, compiled anyway, instead
    of a third simulation in every step."""
    ev = aot.call(_start, "start", problem, out.proposed, method=optimiser.method)[-1]
    host = jax.tree_util.tree_map(np.asarray, ev)
    return np.asarray(diagnose(np.asarray(out.verdict), host, xp=np))


#: Threads that compile programs ahead of their first call (:func:`precompile`).
_COMPILERS: concurrent.futures.ThreadPoolExecutor | None = None


def _compilers() -> concurrent.futures.ThreadPoolExecutor:
    global _COMPILERS
    if _COMPILERS is None:
        _COMPILERS = concurrent.futures.ThreadPoolExecutor(
            max_workers=2, thread_name_prefix="vswim-compile"
        )
    return _COMPILERS


def compile_soon(lower: Callable[[], Any]) -> concurrent.futures.Future[Any]:
    """Lower and compile a program in a background thread: ``lower()`` returns a
    ``jax.stages.Lowered`` (``f.lower(*args)``, with the arguments, or their
    ``jax.ShapeDtypeStruct``, of the call to come). XLA compiles without holding the GIL, so
    two programs compile at once on two cores, and a later call of ``f`` with arguments of the
    same types finds the program compiled (the same program: the results are the same bits).
    Wait for the future (:func:`ready`) before that call, or it compiles the program again."""
    return _compilers().submit(lambda: lower().compile())


def ready(future: concurrent.futures.Future[Any] | None) -> None:
    """Wait for a :func:`compile_soon`; a program that failed to compile there is left for
    its call to compile (and to raise what it raises)."""
    if future is None:
        return
    with contextlib.suppress(Exception):  # the call compiles it again and reports the error
        future.result()


def precompile(
    problem: Problem, params: dict[str, jax.Array], optimiser: Optimiser = _DEFAULT
) -> dict[str, concurrent.futures.Future[Any]]:
    """Compile the two programs of ``optimise(problem, params, optimiser)`` in background
    threads, at once (:func:`compile_soon`): the start (which also evaluates the final
    parameters) and the step. The step's argument types are the start's results (from its
    lowering, in this thread). Returns the futures by name (``"start"``, ``"step"``)."""
    method = optimiser.method
    start, (opt_state, value, grad, *_) = aot.lower(_start, "start", problem, params, method=method)
    active = jax.ShapeDtypeStruct(value.shape, np.dtype(bool))

    def step() -> Any:
        args = (problem, params, opt_state, value, grad, active)
        return aot.lower(_step, "step", *args, method=method)[0]

    return {"step": compile_soon(step), "start": compile_soon(lambda: start)}


#: The argument types :func:`optimise` has compiled its programs for in this process.
_COMPILED_FOR: set[Any] = set()


def _first_time(problem: Problem, params: Any, optimiser: Optimiser) -> bool:
    """Whether :func:`optimise` meets these argument types (tree, shapes, dtypes, method) for
    the first time in this process: only then does it :func:`precompile` (lowering the three
    programs again would cost tens of milliseconds a call)."""
    try:
        leaves, tree = jax.tree_util.tree_flatten((problem, params))
        signature = (tree, tuple(jax.typeof(x) for x in leaves), optimiser.method)
        hash(signature)
    except Exception:  # an unhashable static field: compile ahead every time
        return True
    with _LOCK:
        first = signature not in _COMPILED_FOR
        _COMPILED_FOR.add(signature)
    return first


_LOCK = threading.Lock()


def _initial_state(problem: Problem, params: Any, optimiser: Optimiser) -> LoopState:
    opt_state, value, grad, gnorm, verdict, _ = aot.call(
        _start, "start", problem, params, method=optimiser.method
    )
    status = _host(initial_status(np.asarray(verdict), np.asarray(gnorm), optimiser.rules, xp=np))
    if status.failed.all():
        raise OptimisationError(
            "no starting point has a finite objective and gradient with the spheres apart and "
            "arms positive; check eps, delta and the geometry bounds"
        )
    return LoopState(
        0, params, opt_state, value, grad, np.asarray(value)[None], np.asarray(gnorm)[None],
        *status,
    )  # fmt: skip


def optimise(
    problem: Problem,
    params: dict[str, jax.Array],
    optimiser: Optimiser = _DEFAULT,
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
            very bits of the uninterrupted run (the compiled optimisers only: ``"lbfgsb"``
            cannot resume, a ``ValueError``).
        on_step: called with the :class:`LoopState` after the start (step 0, not when
            resuming) and after every step, e.g. to write a checkpoint; an exception it raises
            stops the loop and propagates. The state's arrays must not be modified.

    Raises:
        OptimisationError: (a ``FloatingPointError``) no start has a finite, feasible
            starting point, or every start was frozen on a bad iterate; in the second case
            its ``state`` holds the last good iterates.
    """
    if not optimiser.compiled:  # driven from the host: vswim.optimise.lbfgsb
        if resume is not None:
            raise ValueError(
                f"optimiser {optimiser.name!r} cannot resume a run: SciPy's L-BFGS-B cannot be "
                "restarted mid-run with its memory"
            )
        from vswim.optimise import lbfgsb

        return lbfgsb.optimise(problem, params, optimiser, progress=progress, on_step=on_step)
    compiling = {}
    if resume is None and _first_time(problem, params, optimiser):
        # (what cannot be traced here raises again, as it did, at the start's own call)
        with contextlib.suppress(Exception):
            compiling = precompile(problem, params, optimiser)
    if resume is None:
        ready(compiling.get("start"))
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
    status = state.status
    ready(compiling.get("step"))
    for k in range(state.step + 1, optimiser.steps + 1):
        active = is_active(status)
        if not active.any():
            break
        out = aot.call(_step, "step", problem, params, opt_state, value, grad,
                       jax.device_put(active), method=optimiser.method)  # fmt: skip
        if np.asarray(out.verdict).any():
            out = out._replace(verdict=_diagnosed(problem, out, optimiser))
        status = _host(_advance(status, k, active, losses[k - 1], out, optimiser.rules))
        params, opt_state, value, grad = out.params, out.state, out.value, out.grad
        loss_k, gnorm_k = np.asarray(out.value), np.asarray(out.gnorm)
        losses[k], gnorms[k] = loss_k, gnorm_k
        state = LoopState(
            k, params, opt_state, value, grad, losses[: k + 1], gnorms[: k + 1], *status
        )
        if progress is not None:
            good = ~status.failed
            best = float(loss_k[good].min()) if good.any() else math.inf
            progress(StepReport(k, loss_k, gnorm_k, is_active(status), best))
        if on_step is not None:
            on_step(state)
    if state.failed.all():
        raise OptimisationError(
            "every start stopped on a bad iterate: " + "; ".join(state.failures()), state
        )
    if compiling:
        # the garbage compiling left (lowered modules, traces) is collected now, not by a full
        # collection in the middle of the next, compiled solve (0.1 s there)
        gc.collect()
    evaluation = aot.call(_start, "start", problem, state.params, method=optimiser.method)[-1]
    return OptimisationResult.of(state, evaluation)
