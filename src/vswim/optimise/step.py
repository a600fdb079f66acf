"""One optimiser step and the rules that decide what happens after it, written once for both
drivers (:func:`vswim.optimise.optimise` on the host, :func:`vswim.optimise.optimise_batch`
inside a ``lax.while_loop``).

Contract:

* :func:`update` advances one start by one optax update (Adam, or L-BFGS with optax's zoom
  line search evaluating the loss once per trial step, :mod:`vswim.optimise.linesearch`) and
  judges the new iterate (:func:`verdict`); an update that lands on a bad iterate,
  or an L-BFGS update that would go uphill, is not taken. :func:`_step` is the same update
  vmapped over the starts and compiled; :func:`_start` measures the starting points.
* :func:`advance` is the one place the stopping rules live: given a start's :class:`Status`
  before a step and the step's :class:`StepOutput`, it returns the status after it (frozen on a
  bad iterate, converged by ``gtol``, by ``rtol`` over ``patience`` steps or by two refused
  L-BFGS steps in a row, pressed against the edge of the domain). It is a pure ``jnp``
  function, elementwise over the starts, so it gives the same decisions traced in a loop or
  evaluated on host arrays. :func:`initial_status` gives the status before the first step.
* :func:`feasible` and :func:`verdict` are the one feasibility test: spheres apart, arms
  positive, the V-robot's angle in ``(0, pi)``, a dissipative model, and (for an iterate) a
  finite loss and gradient. A bad iterate is named by a :class:`Failure`.

The objective the update differentiates is :func:`vswim.objectives.evaluate` (and its
``loss``), looked up in this module's namespace when a step is traced, so that a test can
substitute another objective by patching ``evaluate`` and ``loss`` here.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from vswim._checks import ParameterError
from vswim._compile import jit
from vswim.objectives import Evaluation, Problem, evaluate, loss
from vswim.optimise.linesearch import lbfgs

__all__ = [
    "COMPILED",
    "FAILURES",
    "HOST_DRIVEN",
    "OPTIMISERS",
    "Failure",
    "Optimiser",
    "Rules",
    "Status",
    "StepOutput",
    "advance",
    "diagnose",
    "feasible",
    "initial_status",
    "is_active",
    "update",
    "verdict",
]

#: The optimisers whose update is a compiled optax step, run by both drivers
#: (:func:`vswim.optimise.optimise` and :func:`vswim.optimise.optimise_batch`).
COMPILED: tuple[str, ...] = ("lbfgs", "adam")
#: The optimisers driven from the host around one compiled value-and-gradient of the scaled
#: loss (``"lbfgsb"``: SciPy's L-BFGS-B, :mod:`vswim.optimise.lbfgsb`): the host driver only,
#: and no resumption mid-run.
HOST_DRIVEN: tuple[str, ...] = ("lbfgsb",)
OPTIMISERS: tuple[str, ...] = COMPILED + HOST_DRIVEN


class Failure(enum.IntEnum):
    """Why a start was frozen on a bad iterate (:attr:`vswim.optimise.LoopState.failure`)."""

    NONE = 0
    NON_FINITE_OBJECTIVE = 1
    NON_FINITE_GRADIENT = 2
    OVERLAP = 3
    ARM = 4
    ANGLE = 5
    NOT_DISSIPATIVE = 6

    @property
    def message(self) -> str:
        """The reason in words (empty for :attr:`NONE`)."""
        return _MESSAGES[self]


_MESSAGES = {
    Failure.NONE: "",
    Failure.NON_FINITE_OBJECTIVE: "the objective is not finite",
    Failure.NON_FINITE_GRADIENT: "the gradient is not finite",
    Failure.OVERLAP: "the spheres overlap (clearance <= 0)",
    Failure.ARM: "an arm length is not positive",
    Failure.ANGLE: "the angle phi leaves (0, pi)",
    Failure.NOT_DISSIPATIVE: (
        "the model is not dissipative here (its resistance is not positive definite)"
    ),
}

#: :attr:`Failure.message` indexed by the failure code (kept for callers that index by code).
FAILURES: tuple[str, ...] = tuple(f.message for f in Failure)


class Rules(NamedTuple):
    """What the stopping rules depend on (see :class:`Optimiser`)."""

    gtol: float
    rtol: float
    patience: int


@dataclasses.dataclass(frozen=True)
class Optimiser:
    """Optimiser settings.

    Attributes:
        name: ``"lbfgs"`` (optax L-BFGS, zoom line search, compiled steps), ``"adam"``, or
            ``"lbfgsb"`` (SciPy's L-BFGS-B driven from the host around one compiled
            value-and-gradient, :mod:`vswim.optimise.lbfgsb`; host driver only).
        learning_rate: Adam's step size (L-BFGS chooses its own by line search).
        steps: the most updates per start.
        gtol: stop a start when ``|grad loss| <= gtol`` (loss scaled to order one).
        rtol: stop a start when ``|loss_k - loss_{k-1}| <= rtol * |loss_k|`` for ``patience``
            consecutive steps.
        patience: see ``rtol``.
        memory: L-BFGS history size (L-BFGS-B's ``maxcor``).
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
            raise ParameterError(
                "name", f"optimiser name must be one of {OPTIMISERS}, got {self.name!r}"
            )
        for field in ("learning_rate", "gtol", "rtol"):
            if not getattr(self, field) > 0:
                raise ParameterError(
                    field, f"optimiser {field} must be > 0, got {getattr(self, field)!r}"
                )
        for field in ("steps", "patience", "memory"):
            if not (isinstance(getattr(self, field), int) and getattr(self, field) >= 1):
                raise ParameterError(field, f"optimiser {field} must be an integer >= 1")

    @property
    def method(self) -> tuple[str, float, int]:
        """What the compiled update depends on (the stopping rules do not)."""
        return (self.name, self.learning_rate, self.memory)

    @property
    def compiled(self) -> bool:
        """Whether the update is a compiled optax step (:data:`COMPILED`: both drivers,
        resumable); otherwise the host drives it (:data:`HOST_DRIVEN`)."""
        return self.name in COMPILED

    @property
    def rules(self) -> Rules:
        """What the stopping rules depend on."""
        return Rules(self.gtol, self.rtol, self.patience)

    def transformation(self) -> optax.GradientTransformationExtraArgs:
        """The optax transformation these settings describe."""
        return _transformation(self.method)


def _transformation(method: tuple[str, float, int]) -> optax.GradientTransformationExtraArgs:
    name, learning_rate, memory = method
    if name not in COMPILED:
        raise ValueError(
            f"optimiser {name!r} is driven from the host (vswim.optimise.optimise), it has no "
            "compiled update (no optimise_batch, no compiled step)"
        )
    if name == "adam":
        return optax.adam(learning_rate)
    return lbfgs(memory_size=memory)


# --------------------------------------------------------------------------------------------
# The objective, and the one feasibility test
# --------------------------------------------------------------------------------------------


def _evaluate(problem: Problem, params: Any) -> Evaluation:
    """:func:`vswim.objectives.evaluate`, looked up in this module when a step is traced (so
    that a test may patch ``vswim.optimise.step.evaluate``)."""
    return evaluate(problem, params)


def _loss(problem: Problem, params: Any) -> jax.Array:
    """:func:`vswim.objectives.loss`, looked up as :func:`_evaluate` is."""
    return loss(problem, params)


def feasible(ev: Evaluation) -> jax.Array:
    """Whether the point ``ev`` describes is physically admissible: the spheres stay apart
    (clearance ``> 0``), every arm is positive, the V-robot's angle stays in ``(0, pi)``
    (angle margin ``> 0``) and the model dissipates at every sample."""
    return (ev.clearance > 0) & (ev.min_arm > 0) & (ev.angle_margin > 0) & ev.dissipative


def verdict(value: Any, gnorm: Any, ev: Evaluation | None = None, xp: Any = jnp) -> Any:
    """The :class:`Failure` code of an iterate with scaled loss ``value``, gradient norm
    ``gnorm`` and evaluation ``ev``: 0 (:attr:`Failure.NONE`) for a good iterate (finite loss
    and gradient, :func:`feasible`), else what is wrong (infeasibility first: it makes the loss
    ``+inf``). An ``int32`` array of the broadcast shape.

    Without ``ev`` only the loss and gradient are judged: the same decision, good or bad, for
    the loss of :func:`vswim.objectives.evaluate` (``+inf`` wherever the point is not
    feasible), but a bad iterate is only said to have a non-finite loss or gradient;
    :func:`diagnose` names the reason from its evaluation afterwards. ``xp`` is the array
    module, as for :func:`initial_status`."""
    finite_reason = xp.where(
        ~xp.isfinite(value), int(Failure.NON_FINITE_OBJECTIVE),
        xp.where(~xp.isfinite(gnorm), int(Failure.NON_FINITE_GRADIENT), 0),
    )  # fmt: skip
    if ev is None:
        return finite_reason.astype(xp.int32)
    bad = ~feasible(ev) | (finite_reason != 0)
    known = xp.where(finite_reason != 0, finite_reason, int(Failure.NON_FINITE_OBJECTIVE))
    return xp.where(bad, _named(ev, known, xp), 0).astype(xp.int32)


def diagnose(code: Any, ev: Evaluation, xp: Any = jnp) -> Any:
    """The codes ``code`` of iterates judged without their evaluation (:func:`verdict` with no
    ``ev``), with the reason of each bad one named from its evaluation ``ev``: what
    :func:`verdict` with the evaluation gives (for the loss of
    :func:`vswim.objectives.evaluate`, whose good iterates are feasible)."""
    return xp.where(code != 0, _named(ev, code, xp), 0).astype(xp.int32)


def _named(ev: Evaluation, otherwise: Any, xp: Any) -> Any:
    """The first way the point ``ev`` describes is not feasible (arm, angle, overlap, not
    dissipative), else ``otherwise``."""
    return xp.select(
        [ev.min_arm <= 0, ev.angle_margin <= 0, ev.clearance <= 0, ~ev.dissipative],
        [int(Failure.ARM), int(Failure.ANGLE), int(Failure.OVERLAP),
         int(Failure.NOT_DISSIPATIVE)],
        default=otherwise,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# The update
# --------------------------------------------------------------------------------------------


def _tree_where(mask: jax.Array, new: Any, old: Any) -> Any:
    return jax.tree_util.tree_map(lambda a, b: jnp.where(mask, a, b), new, old)


def _strong(tree: Any) -> Any:
    """``tree`` without weak types, so that the state a step returns has the types it took
    (optax's line-search state starts weakly typed, which would compile the step twice, and a
    ``while_loop`` carry must keep its types)."""
    return jax.tree_util.tree_map(
        lambda x: jax.lax.convert_element_type(x, jnp.result_type(x)), tree
    )


def measure(problem: Problem, params: Any) -> tuple[jax.Array, Any, jax.Array, jax.Array]:
    """Scaled loss, its gradient and the gradient's norm at ``params`` (one start), and the
    :func:`verdict` on that iterate."""
    return _measured(problem, params)[:4]


def _measured(problem: Problem, params: Any) -> tuple[Any, ...]:
    """:func:`measure` and the :class:`~vswim.objectives.Evaluation` it judged."""

    def scaled(p: Any) -> tuple[jax.Array, Evaluation]:
        ev = _evaluate(problem, p)
        return ev.loss, ev

    (value, ev), grad = jax.value_and_grad(scaled, has_aux=True)(params)
    gnorm = optax.tree.norm(grad)
    return value, grad, gnorm, verdict(value, gnorm, ev), ev


def begin(problem: Problem, params: Any, method: tuple[str, float, int]) -> tuple[Any, ...]:
    """The optimiser state of one start and its :func:`measure` at ``params``, with the
    evaluation there: ``(opt_state, value, grad, gnorm, verdict, evaluation)``."""
    value, grad, gnorm, code, ev = _measured(problem, params)
    return _strong(_transformation(method).init(params)), value, grad, gnorm, code, ev


class StepOutput(NamedTuple):
    """What one update of a start produced (:func:`update`).

    Attributes:
        params, state, value, grad: the start's parameters, optax state, scaled loss and
            gradient after the step (the old ones where the update was not taken).
        gnorm: the norm of ``grad``.
        moved: whether the update was taken.
        restarted: whether an uphill L-BFGS update was refused and the method restarted.
        verdict: the :class:`Failure` code of the iterate the update landed on (0 for an
            inactive start).
        edge: whether the L-BFGS line search met a non-finite or infeasible point at every
            trial step it kept.
        proposed: the parameters the update proposed (taken or not), where a refused
            update's :func:`verdict` can be looked into.
    """

    params: Any
    state: Any
    value: jax.Array
    grad: Any
    gnorm: jax.Array
    moved: jax.Array
    restarted: jax.Array
    verdict: jax.Array
    edge: jax.Array
    proposed: Any


def update(
    problem: Problem,
    params: Any,
    state: Any,
    value: jax.Array,
    grad: Any,
    active: jax.Array,
    method: tuple[str, float, int],
    name_reason: bool = True,
) -> StepOutput:
    """One update of one start (traceable; no leading axis). A start that is inactive, or
    whose update lands on a non-finite or infeasible iterate, keeps its parameters (and gets a
    non-zero verdict); an L-BFGS update that goes uphill (a failed line search) is refused and
    the method restarted from the current point.

    ``name_reason=False`` leaves out of an L-BFGS update the evaluation that only names why a
    refused iterate is bad (its verdict is then judged on the loss and gradient alone, the
    same decision: :func:`verdict`); the caller names the reason from the ``proposed``
    parameters. The line search has evaluated the loss and its gradient at the new iterate
    already; a third simulation in the compiled step would make it a quarter larger."""
    opt = _transformation(method)
    if method[0] == "lbfgs":
        updates, new_state = opt.update(
            grad, state, params, value=value, grad=grad,
            value_fn=functools.partial(_loss, problem),
        )  # fmt: skip
    else:
        updates, new_state = opt.update(grad, state, params)
    new_params = optax.apply_updates(params, updates)
    if method[0] == "lbfgs":
        # the line search has already evaluated the loss and its gradient at new_params
        new_value = optax.tree.get(new_state, "value")
        new_grad = optax.tree.get(new_state, "grad")
        new_gnorm = optax.tree.norm(new_grad)
        judged = _evaluate(problem, new_params) if name_reason else None
        code = verdict(new_value, new_gnorm, judged)
        # zoom marks a last trial outside the domain (non-finite) by an infinite error
        info = optax.tree.get(new_state, "info")
        edge = jnp.isinf(info.decrease_error) & (info.num_linesearch_steps > 0)
    else:
        new_value, new_grad, new_gnorm, code = measure(problem, new_params)
        edge = jnp.zeros((), dtype=bool)
    new_ok = code == 0
    # a line search that fails may return an uphill step: refuse it and restart the
    # method from the current point (for L-BFGS: forget the curvature pairs)
    # (Adam is not a descent method: its steps are taken as they come)
    downhill = (new_value <= value + 1e-13 * jnp.abs(value)) | (method[0] != "lbfgs")
    move = active & new_ok & downhill
    restart = active & new_ok & ~downhill
    new_state = _tree_where(restart, _strong(opt.init(params)), new_state)
    return StepOutput(
        _tree_where(move, new_params, params),
        _tree_where(move | restart, new_state, state),
        jnp.where(move, new_value, value),
        _tree_where(move, new_grad, grad),
        jnp.where(move, new_gnorm, optax.tree.norm(grad)),
        move,
        restart,
        jnp.where(active, code, 0),
        active & edge,
        new_params,
    )


@functools.partial(jit, static_argnames="method")
def _start(problem: Problem, params: Any, method: tuple[str, float, int]) -> tuple[Any, ...]:
    """:func:`begin` for every start (leading axis of ``params``): also the program that
    evaluates the starts' final parameters (its ``evaluation``), so that an optimisation
    compiles two programs, this and :func:`_step`."""
    return jax.vmap(lambda p: begin(problem, p, method))(params)


@functools.partial(jit, static_argnames="method")
def _step(
    problem: Problem,
    params: Any,
    state: Any,
    value: jax.Array,
    grad: Any,
    active: jax.Array,
    method: tuple[str, float, int],
) -> StepOutput:
    """:func:`update` of every start (leading axis), compiled once per ``method``; a refused
    L-BFGS update's reason is left to the caller (``name_reason=False``: :func:`diagnose`)."""
    return jax.vmap(functools.partial(update, problem, method=method, name_reason=False))(
        params, state, value, grad, active
    )


# --------------------------------------------------------------------------------------------
# The stopping rules
# --------------------------------------------------------------------------------------------


class Status(NamedTuple):
    """Where the stopping rules stand for each start (any leading shape; the fields of
    :class:`vswim.optimise.LoopState` of the same names).

    Attributes:
        failed: frozen on a bad iterate (at its last good one).
        converged: stopped by ``gtol``, by ``rtol`` over ``patience`` steps, or by two
            refused L-BFGS steps in a row.
        quiet: consecutive steps whose relative loss change was at most ``rtol``.
        stalls: consecutive refused (uphill) L-BFGS steps.
        failure: the :class:`Failure` code of why the start was frozen (0: it was not).
        failure_step: the step whose update was refused for that reason (-1: none; 0: the
            starting point was bad).
        edge: whether the start's last update ended against the edge of the domain.
    """

    failed: Any
    converged: Any
    quiet: Any
    stalls: Any
    failure: Any
    failure_step: Any
    edge: Any


def is_active(status: Status) -> Any:
    """Which starts the next step updates: neither failed nor converged."""
    return ~(status.failed | status.converged)


def initial_status(verdict: Any, gnorm: Any, rules: Rules, xp: Any = jnp) -> Status:
    """The :class:`Status` at the starting points, from their :func:`verdict` and gradient
    norm: a bad start has failed at step 0; a good one whose gradient norm is at most ``gtol``
    has converged already. ``xp`` is the array module: ``jax.numpy`` where traced, ``numpy``
    on the host (the same decisions, without compiling a program for each operation)."""
    verdict = xp.asarray(verdict, dtype=xp.int64)
    failed = verdict != 0
    zero = xp.zeros(failed.shape, dtype=xp.int64)
    return Status(
        failed=failed,
        converged=~failed & (xp.asarray(gnorm) <= rules.gtol),
        quiet=zero,
        stalls=zero,
        failure=verdict,
        failure_step=xp.where(failed, 0, -1).astype(xp.int64),
        edge=xp.zeros(failed.shape, dtype=bool),
    )


def advance(
    status: Status,
    step: Any,
    active: Any,
    previous: Any,
    out: StepOutput,
    rules: Rules,
    xp: Any = jnp,
) -> Status:
    """The :class:`Status` after update number ``step`` (1, 2, ...), elementwise over starts.

    Args:
        status: the status before the step.
        step: the step's number (recorded as ``failure_step`` of a start it freezes).
        active: which starts the step updated (:func:`is_active` of ``status``).
        previous: the scaled loss of each start before the step.
        out: the step's :class:`StepOutput`.
        rules: ``gtol``, ``rtol``, ``patience``.
        xp: the array module, ``jax.numpy`` (traced, or on device arrays) or ``numpy`` (on
            host arrays: exact comparisons and IEEE arithmetic, so the same decisions).

    A start the step updated is frozen (failed) if the update landed on a bad iterate; it
    counts a refused uphill step (a second in a row: converged, the line search cannot improve
    on the point); it counts a step whose loss changed by at most ``rtol`` relative
    (``patience`` in a row: converged, if the step moved); it converges if the step moved to a
    point with gradient norm at most ``gtol``. Inactive starts keep their flags; their
    counters are reset.
    """
    verdict = xp.asarray(out.verdict, dtype=xp.int64)
    frozen = active & (verdict != 0)
    failed = status.failed | frozen
    failure = xp.where(frozen, verdict, status.failure)
    failure_step = xp.where(frozen, step, status.failure_step)
    edge = xp.where(active, out.edge, status.edge)
    # a second restart in a row: the line search cannot improve on this point
    stalls = xp.where(active & out.restarted, status.stalls + 1, 0)
    converged = status.converged | (active & (stalls >= 2))
    # (a start frozen at step 0 compares inf with inf: NaN, not quiet)
    change = xp.abs(out.value - previous) <= rules.rtol * xp.abs(out.value)
    quiet = xp.where(active & change, status.quiet + 1, 0)
    converged = converged | (
        active & out.moved & ((out.gnorm <= rules.gtol) | (quiet >= rules.patience))
    )
    return Status(failed, converged, quiet, stalls, failure, failure_step, edge)
