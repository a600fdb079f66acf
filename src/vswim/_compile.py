"""How vswim's programs are compiled: :func:`jax.jit` with XLA options of vswim's choosing.

On the CPU, XLA (jaxlib 0.10) emits each fused loop through its newer MLIR "fusion emitters"
unless told otherwise. For vswim's programs (hundreds of small fusions over 2n-vectors and
2n x 2n matrices) that is the slow choice twice over: measured on a 2-core x86 machine, one
period of the V-robot above a wall (``hydro = "wall"``, 64 samples) compiled in 6.9 s and ran
in 1.1 ms with them, in 3.5 s and 0.52 ms with XLA's classic loop emitters
(``xla_cpu_use_fusion_emitters = False``); its drift and power came out with the same digits.
``vswim run configs/wall_v.toml`` went from 66 s to 34 s with an empty compilation cache. The
emitters generate loops differently, so some results differ in their last bits: every shipped
config's optimum simulates to its former numbers within 1e-12 relative, while an optimiser's
path, which its tolerance ends, moves further (CHANGELOG.md says by how much).

* :func:`jit` is :func:`jax.jit` with :data:`COMPILER_OPTIONS`; every program vswim compiles
  goes through it, whatever the process's ``XLA_FLAGS``. JAX takes compiler options only from
  the outermost :func:`jax.jit`: called inside another trace (a user's own :func:`jax.jit`
  around a vswim function), the function is staged into the caller's program as a plain
  :func:`jax.jit` would be, and compiles with the caller's options.
* :func:`at_the_edge` is for a public function that is also a building block of vswim's
  programs (:func:`vswim.instantaneous`): called with concrete arguments it runs as one
  compiled :class:`Program` (applied operation by operation, the wall model's force balance
  compiled some 180 single operations, 10 s, for one call); called with traced ones (inside
  :func:`vswim.simulate`, or a user's transformation) it is traced inline, as any function.
* :func:`prefer_classic_emitters` puts the same choice into ``XLA_FLAGS`` for a whole process,
  so that the single operations JAX compiles outside any program, and optax's programs,
  compile faster too (about 2x). The ``vswim`` command and the test suite call it before JAX
  starts its CPU backend; a flag the user already set in ``XLA_FLAGS`` wins.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, MutableMapping
from typing import Any

import jax

__all__ = ["COMPILER_OPTIONS", "Program", "at_the_edge", "jit", "prefer_classic_emitters"]

#: XLA options of every program :func:`jit` compiles (fields of XLA's ``DebugOptions``).
COMPILER_OPTIONS: dict[str, Any] = {"xla_cpu_use_fusion_emitters": False}

_FLAG = "--xla_cpu_use_fusion_emitters"


class Program:
    """A function compiled by :func:`jax.jit` with :data:`COMPILER_OPTIONS` where it is called
    at the top level, and staged into the caller's program (no options) where it is called
    inside another :func:`jax.jit`. Attributes other than the call (``lower``, ``trace``,
    ...) are those of the top-level :func:`jax.jit`."""

    def __init__(self, fun: Callable[..., Any], **kwargs: Any) -> None:
        options = {**COMPILER_OPTIONS, **(kwargs.pop("compiler_options", None) or {})}
        self._top = jax.jit(fun, compiler_options=options, **kwargs)
        self._nested = jax.jit(fun, **kwargs)
        functools.update_wrapper(self, fun)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        try:
            return self._top(*args, **kwargs)
        except ValueError as err:
            if not _refused_inside_a_trace(err):
                raise
        return self._nested(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._top, name)


def _refused_inside_a_trace(err: ValueError) -> bool:
    """Whether JAX refused ``compiler_options`` because the call was inside another trace (it
    checks before tracing anything: nothing has been computed)."""
    message = str(err)
    return "compiler_options" in message and "top-level" in message


def jit(fun: Callable[..., Any], /, **kwargs: Any) -> Program:
    """The :class:`Program` of ``fun`` (keywords as for :func:`jax.jit`): a decorator, alone or
    through :func:`functools.partial` with the keywords."""
    return Program(fun, **kwargs)


def at_the_edge(fun: Callable[..., Any], /, **kwargs: Any) -> Callable[..., Any]:
    """``fun`` compiled as a :class:`Program` (keywords as for :func:`jax.jit`) where no
    argument is traced, and ``fun`` itself where one is."""
    program = Program(fun, **kwargs)

    @functools.wraps(fun)
    def call(*args: Any, **kw: Any) -> Any:
        leaves = jax.tree_util.tree_leaves((args, kw))
        if any(isinstance(x, jax.core.Tracer) for x in leaves):
            return fun(*args, **kw)
        return program(*args, **kw)

    return call


def prefer_classic_emitters(environ: MutableMapping[str, str]) -> None:
    """Add ``--xla_cpu_use_fusion_emitters=false`` to ``environ["XLA_FLAGS"]`` unless that flag
    is there already. XLA reads the variable once, when JAX starts its CPU backend (the first
    array a process creates): call this before."""
    flags = environ.get("XLA_FLAGS", "")
    if _FLAG not in flags:
        environ["XLA_FLAGS"] = f"{flags} {_FLAG}=false".strip()
