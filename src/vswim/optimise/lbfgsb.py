"""The ``"lbfgsb"`` optimiser: SciPy's L-BFGS-B (``scipy.optimize.minimize(method="L-BFGS-B",
jac=True)``) driven from the host around one compiled value-and-gradient of the scaled loss.

Contract. :func:`optimise` takes the arguments of :func:`vswim.optimise.optimise` (which calls
it for ``Optimiser(name="lbfgsb")``) and returns the same
:class:`~vswim.optimise.OptimisationResult`. It compiles one program,
:func:`_value_and_grad` (the scaled loss of one start, its gradient, the gradient's norm, the
:func:`~vswim.optimise.step.verdict` and the :class:`~vswim.objectives.Evaluation`, for the
parameters flattened into one vector), and SciPy calls it at every point it needs. That one
program is all there is to compile: no line search, no optimiser state and no loop are
traced, which is what makes the method quick from cold; on the host, an L-BFGS-B iteration
costs SciPy's few tens of microseconds on a few dozen parameters.

The starts run one after the other (L-BFGS-B is a loop that calls the objective, not a step
that can be batched), each through the same compiled program (compiled once: every start has
the same shapes). ``progress`` is told of every iteration of every start (``step`` is the
iteration of the start being optimised; the other starts show their current values and
only that start is active); ``on_step`` is called after the start and after every iteration
(the :class:`~vswim.optimise.LoopState` has no optimiser state: ``opt_state`` is ``()``).

Settings. ``steps`` is L-BFGS-B's ``maxiter`` (one iteration, one accepted step, counts as
one step) and ``memory`` its ``maxcor``. The stopping rules are those of the compiled
optimisers (:func:`vswim.optimise.step.advance`), applied exactly, after every L-BFGS-B
iteration, to the accepted iterate (SciPy's ``callback``, which stops the run): ``gtol`` on
the Euclidean norm of the gradient of the scaled loss, ``rtol`` over ``patience`` steps.
SciPy's own tests are switched off (``ftol = gtol = 0``) but for the ones that remain at
zero: L-BFGS-B also stops when an iteration does not decrease the loss at all, and when its
line search fails; both end the start as converged, as two refused L-BFGS steps in a row do.
``maxfun`` is ``(maxls + 1) * steps``, so that ``steps`` is what binds.

Bad points. Where the loss is not finite or the point is infeasible (spheres touching, an arm
not positive, the angle out of ``(0, pi)``, a model that does not dissipate: the loss is
``+inf`` there), SciPy is given ``+inf``: its line search then ends the start at its last
accepted iterate, as converged and flagged ``edge`` (pressed against the edge of the domain,
not at a stationary point), as the compiled L-BFGS does. Where the loss is finite and
feasible but its gradient is not, the start is frozen at its last accepted iterate and
reported failed (:attr:`~vswim.optimise.Failure.NON_FINITE_GRADIENT`, at the iteration in
progress); a bad starting point fails at step 0 with its reason. Should every start fail,
:class:`~vswim.optimise.OptimisationError` is raised, as from the compiled optimisers.

Not supported: ``resume`` (SciPy's L-BFGS-B cannot be restarted mid-run with its memory;
:func:`vswim.optimise.optimise` refuses it) and :func:`vswim.optimise.optimise_batch`.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import glob
import math
import os
import threading
import warnings
from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim import _aot as aot
from vswim._compile import jit
from vswim.objectives import Evaluation, Problem
from vswim.optimise import step as _step_module
from vswim.optimise.step import Failure, Optimiser, StepOutput, advance, initial_status

__all__ = ["MAXLS", "one_blas_thread", "optimise"]

#: L-BFGS-B's most line-search evaluations per iteration (SciPy's default).
MAXLS = 20


#: (get, set) of the thread count of each OpenBLAS that NumPy and SciPy bundle (found once).
_BLAS: list[tuple[Any, Any]] | None = None
_SYMBOLS = (
    ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
)


def _blas_libraries() -> list[tuple[Any, Any]]:
    global _BLAS
    if _BLAS is None:
        found = []
        import numpy
        import scipy

        for package in (scipy, numpy):
            # the libraries the wheels bundle
            folder = os.path.dirname(str(package.__file__)) + ".libs"
            for path in sorted(glob.glob(os.path.join(folder, "*openblas*.so*"))):
                with contextlib.suppress(OSError, AttributeError):
                    lib = ctypes.CDLL(path)  # already loaded: the same library
                    for get, set_ in _SYMBOLS:
                        if hasattr(lib, get) and hasattr(lib, set_):
                            found.append((getattr(lib, get), getattr(lib, set_)))
                            break
        _BLAS = found
    return _BLAS


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the body with one thread in each OpenBLAS that NumPy and SciPy bundle (where they
    do; elsewhere it does nothing), and restore the thread counts after.

    L-BFGS-B's iteration is a few small dense products on a few dozen parameters; OpenBLAS
    hands them to its thread pool, and on a loaded two-core machine the hand-over costs
    milliseconds (measured: 7.7 ms an iteration on 32 parameters, against 0.03 ms with one
    thread; benchmarks/README.md, Time to optimum).
    """
    libs = _blas_libraries()
    before = []
    for get, set_ in libs:
        before.append(get())
        set_(1)
    try:
        yield
    finally:
        for (_, set_), n in zip(libs, before, strict=True):
            set_(n)


class _Layout(NamedTuple):
    """How one start's parameters (a dict of arrays) are flattened into a vector: the names
    in the order of ``jax.tree_util`` and their shapes (hashable and picklable: a static
    argument, part of the key of the exported program, :mod:`vswim._aot`)."""

    names: tuple[str, ...]
    shapes: tuple[tuple[int, ...], ...]

    @property
    def sizes(self) -> tuple[int, ...]:
        return tuple(math.prod(s) for s in self.shapes)

    def unflatten(self, x: Any, lead: tuple[int, ...] = ()) -> dict[str, Any]:
        """The dict of ``x`` (flat over its last axis; ``lead`` the shape of the others)."""
        out, at = {}, 0
        for name, shape, size in zip(self.names, self.shapes, self.sizes, strict=True):
            out[name] = x[..., at : at + size].reshape((*lead, *shape))
            at += size
        return out


@functools.partial(jit, static_argnames="layout")
def _value_and_grad(
    problem: Problem, x: jax.Array, layout: _Layout
) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array, Evaluation]:
    """Scaled loss of one start at the flat parameters ``x``, its gradient (flat), the
    gradient's norm, the :func:`~vswim.optimise.step.verdict` and the evaluation."""

    def scaled(flat: jax.Array) -> tuple[jax.Array, Evaluation]:
        ev = _step_module._evaluate(problem, layout.unflatten(flat))
        return ev.loss, ev

    (value, ev), grad = jax.value_and_grad(scaled, has_aux=True)(x)
    gnorm = jnp.sqrt(jnp.sum(grad**2))
    return value, grad, gnorm, _step_module.verdict(value, gnorm, ev), ev


class _FrozenError(Exception):
    """Raised from SciPy's objective to stop a start on a bad iterate."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


class _Point(NamedTuple):
    value: float
    grad: np.ndarray
    gnorm: float
    code: int
    evaluation: Evaluation


#: XLA options the value-and-gradient program is compiled with: backend optimisation level 0
#: compiles it about 1 s (30%) faster on the 8-mode problem, for a program that is called a
#: few dozen times (benchmarks/README.md, Time to optimum). ``{}``: XLA's defaults.
COMPILER_OPTIONS: dict[str, Any] = {"xla_backend_optimization_level": 0}

#: The compiled programs of this process, by argument types (:func:`clear_cache`).
_PROGRAMS: dict[Any, Callable[..., Any]] = {}
_PROGRAMS_LOCK = threading.Lock()


def clear_cache() -> None:
    """Forget the compiled programs (a test that patches the objective calls it)."""
    with _PROGRAMS_LOCK:
        _PROGRAMS.clear()
    _value_and_grad.clear_cache()  # type: ignore[attr-defined]


def _program(problem: Problem, x: jax.Array, layout: _Layout) -> Callable[..., Any]:
    """The compiled :func:`_value_and_grad` for these argument types, compiled with
    :data:`COMPILER_OPTIONS` (through its exported program, :mod:`vswim._aot`, where that is
    enabled: a warm ``vswim run`` does not trace it)."""
    leaves, treedef = jax.tree_util.tree_flatten((problem, x))
    key = (treedef, tuple(jax.typeof(v) for v in leaves), layout, aot.enabled(),
           tuple(sorted(COMPILER_OPTIONS.items())))  # fmt: skip
    with _PROGRAMS_LOCK:
        program = _PROGRAMS.get(key)
    if program is not None:
        return program
    lowered, out_info = aot.lower(_value_and_grad, "lbfgsb_value_and_grad", problem, x,
                                  layout=layout)  # fmt: skip
    compiled = lowered.compile(compiler_options=dict(COMPILER_OPTIONS) or None)
    if compiled.in_tree == jax.tree_util.tree_structure(((problem, x), {})):

        def program(problem: Problem, x: jax.Array) -> Any:
            return compiled(problem, x)

    else:  # the exported program: flat arguments on the default device, flat results
        out_tree = jax.tree_util.tree_structure(out_info)
        device = jax.local_devices()[0]

        def program(problem: Problem, x: jax.Array) -> Any:
            flat = jax.device_put(jax.tree_util.tree_leaves((problem, x)), device)
            return jax.tree_util.tree_unflatten(out_tree, compiled(*flat))

    with _PROGRAMS_LOCK:
        _PROGRAMS[key] = program
    return program


def _measure(program: Callable[..., Any], problem: Problem, x: np.ndarray) -> _Point:
    value, grad, gnorm, code, ev = program(problem, jnp.asarray(x))
    return _Point(float(value), np.asarray(grad, dtype=np.float64), float(gnorm), int(code), ev)


def _stack(evaluations: list[Evaluation]) -> Evaluation:
    """The starts' evaluations as one with a leading axis (stacked in NumPy: no program)."""
    columns = zip(*evaluations, strict=True)
    return Evaluation(*(jnp.asarray(np.stack([np.asarray(f) for f in c])) for c in columns))


class _Run:
    """The host state of :func:`optimise`: every start's history, last accepted point and
    stopping-rule flags, and SciPy's objective and callback for the start being optimised."""

    def __init__(
        self, problem: Problem, program: Callable[..., Any], layout: _Layout,
        xs: list[np.ndarray], optimiser: Optimiser,
        progress: Callable[[Any], None] | None, on_step: Callable[[Any], None] | None,
    ) -> None:  # fmt: skip
        self.problem, self.program, self.layout, self.optimiser = (
            problem,
            program,
            layout,
            optimiser,
        )
        self.progress, self.on_step = progress, on_step
        self.starts = len(xs)
        first = [_measure(program, problem, x) for x in xs]
        codes, norms = np.array([p.code for p in first]), np.array([p.gnorm for p in first])
        status = initial_status(codes, norms, optimiser.rules, xp=np)
        self.fields = {k: np.array(v) for k, v in status._asdict().items()}
        self.losses = [[p.value] for p in first]
        self.gnorms = [[p.gnorm] for p in first]
        self.x = [x.copy() for x in xs]  # the last accepted point of each start
        self.point = list(first)  # and its measure
        self.steps = np.zeros(self.starts, dtype=np.int64)
        self.longest = 0  # the most steps any start took
        # the start being optimised: its stopping rules, its last evaluation (SciPy calls
        # back with the point it accepted, the last it evaluated), a bad point met since
        self.b = 0
        self.one = status
        self.seen: dict[bytes, _Point] = {}  # this iteration's evaluations, by point
        self.met_bad = False  # this iteration met a bad point
        self.edge = False  # the last iteration did

    def state(self) -> Any:
        """The :class:`~vswim.optimise.LoopState` now (``opt_state`` is ``()``)."""
        from vswim.optimise.host import LoopState

        k, starts, f = self.longest, self.starts, self.fields
        hist = np.empty((2, k + 1, starts))
        for b in range(starts):
            for i, h in enumerate((self.losses[b], self.gnorms[b])):
                hist[i, : len(h), b] = h
                hist[i, len(h) :, b] = h[-1]  # a start that stopped repeats its last row

        def tree(flat: np.ndarray) -> dict[str, jax.Array]:
            return {n: jnp.asarray(v) for n, v in self.layout.unflatten(flat, (starts,)).items()}

        return LoopState(
            k, tree(np.stack(self.x)), (), jnp.asarray(np.array([p.value for p in self.point])),
            tree(np.stack([p.grad for p in self.point])), hist[0], hist[1],
            f["failed"].copy(), f["converged"].copy(), f["quiet"].copy(), f["stalls"].copy(),
            f["failure"].copy(), f["failure_step"].copy(), f["edge"].copy(),
        )  # fmt: skip

    def fun(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """SciPy's objective: the scaled loss and its gradient; ``+inf`` outside the domain
        (the line search stops there), :class:`_FrozenError` on a non-finite gradient."""
        key = x.tobytes()
        p = self.seen.get(key)
        if p is None:  # (after a bad trial L-BFGS-B asks again for the last good one)
            p = self.seen[key] = _measure(self.program, self.problem, x)
        if p.code == int(Failure.NON_FINITE_GRADIENT):
            raise _FrozenError(p.code)
        if p.code != 0:
            self.met_bad = True
            return math.inf, np.zeros_like(x)
        return p.value, p.grad

    def callback(self, xk: np.ndarray) -> None:
        """After every L-BFGS-B iteration: record the accepted iterate, apply the stopping
        rules (:func:`~vswim.optimise.step.advance`), report; ``StopIteration`` stops SciPy."""
        from vswim.optimise.host import StepReport

        b, x = self.b, np.asarray(xk, dtype=np.float64)
        p = self.seen.get(x.tobytes()) or _measure(self.program, self.problem, x)
        k = int(self.steps[b]) + 1
        yes, no = np.ones(1, dtype=bool), np.zeros(1, dtype=bool)
        out = StepOutput._make(
            [None, None, np.array([p.value]), None, np.array([p.gnorm]), yes, no,
             np.array([p.code]), no, None]
        )  # fmt: skip
        previous = np.array([self.losses[b][-1]])
        self.one = advance(self.one, k, yes, previous, out, self.optimiser.rules, xp=np)
        self.steps[b], self.longest = k, max(self.longest, k)
        self.losses[b].append(p.value)
        self.gnorms[b].append(p.gnorm)
        self.x[b], self.point[b] = x.copy(), p
        self.edge, self.met_bad = self.met_bad, False
        self.seen = {x.tobytes(): p}
        converged = bool(self.one.converged[0])
        self.fields["converged"][b] = converged
        self.fields["quiet"][b] = int(self.one.quiet[0])
        if self.progress is not None:
            current = np.array([h[-1] for h in self.losses])
            active = np.zeros(self.starts, dtype=bool)
            active[b] = not converged
            good = ~self.fields["failed"]
            self.progress(StepReport(k, current, np.array([h[-1] for h in self.gnorms]), active,
                                     float(current[good].min())))  # fmt: skip
        if self.on_step is not None:
            self.on_step(self.state())
        if converged:
            raise StopIteration

    def solve(self, b: int) -> None:
        """Optimise start ``b`` with L-BFGS-B from its starting point."""
        from scipy.optimize import minimize

        opt, f = self.optimiser, self.fields
        self.b, self.seen = b, {self.x[b].tobytes(): self.point[b]}
        self.met_bad = self.edge = False
        self.one = initial_status(np.zeros(1), np.full(1, np.inf), opt.rules, xp=np)
        try:
            with warnings.catch_warnings(), one_blas_thread():
                warnings.simplefilter("ignore", RuntimeWarning)
                res = minimize(
                    self.fun, self.x[b], jac=True, method="L-BFGS-B", callback=self.callback,
                    options={"maxiter": opt.steps, "maxcor": opt.memory, "ftol": 0.0,
                             "gtol": 0.0, "maxls": MAXLS, "maxfun": (MAXLS + 1) * opt.steps},
                )  # fmt: skip
        except _FrozenError as frozen:
            step = int(self.steps[b]) + 1  # the iteration whose point was bad
            f["failed"][b], f["failure"][b], f["failure_step"][b] = True, frozen.code, step
            f["converged"][b] = False
            self.longest = max(self.longest, step)
            return
        stopped = bool(self.one.converged[0])  # by gtol or rtol
        limit = int(self.steps[b]) >= opt.steps or res.status == 1  # maxiter, maxfun
        # L-BFGS-B's own stops (no decrease at all, a failed line search) end a start as
        # converged, as two refused L-BFGS steps in a row do; one whose last iteration met a
        # bad point ended against the edge of the domain
        f["converged"][b] = stopped or not limit
        f["edge"][b] = self.met_bad or self.edge


def optimise(
    problem: Problem,
    params: dict[str, jax.Array],
    optimiser: Optimiser,
    *,
    progress: Callable[[Any], None] | None = None,
    on_step: Callable[[Any], None] | None = None,
) -> Any:
    """:func:`vswim.optimise.optimise` for ``optimiser.name == "lbfgsb"`` (see the module):
    returns its :class:`~vswim.optimise.OptimisationResult`, raises its
    :class:`~vswim.optimise.OptimisationError`."""
    from vswim.optimise.host import OptimisationError, OptimisationResult

    if not isinstance(params, dict):
        raise TypeError("params must be a dict of arrays (vswim.objectives.initial_parameters)")
    names = tuple(sorted(params))
    leaves = [np.asarray(params[name], dtype=np.float64) for name in names]
    starts = leaves[0].shape[0]
    layout = _Layout(names, tuple(tuple(leaf.shape[1:]) for leaf in leaves))
    xs = [np.concatenate([leaf[b].ravel() for leaf in leaves]) for b in range(starts)]
    program = _program(problem, jnp.asarray(xs[0]), layout)
    run = _Run(problem, program, layout, xs, optimiser, progress, on_step)
    if run.fields["failed"].all():
        raise OptimisationError(
            "no starting point has a finite objective and gradient with the spheres apart and "
            "arms positive; check eps, delta and the geometry bounds"
        )
    if on_step is not None:
        on_step(run.state())
    for b in range(starts):
        if not (run.fields["failed"][b] or run.fields["converged"][b]):
            run.solve(b)
    state = run.state()
    if state.failed.all():
        raise OptimisationError(
            "every start stopped on a bad iterate: " + "; ".join(state.failures()), state
        )
    return OptimisationResult.of(state, _stack([p.evaluation for p in run.point]))
