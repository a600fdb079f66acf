"""Compiled programs that a later process calls without tracing them again.

A warm ``vswim run`` finds its compiled programs in JAX's on-disk compilation cache, but JAX
can only look them up by the program itself, so it first traces and lowers each one again:
about a second for the optimiser's step and start and the simulation. With
:func:`enable`, :func:`call` and :func:`lower` keep each program they are asked for in a folder
as a ``jax.export.Exported`` (its StableHLO, in JAX's own serialised form), under a key made of
what determines the traced program: the function's name, the tree structure of its arguments
(with their static fields), their shapes and dtypes, the static arguments, the source of every
module of the vswim package, the versions of Python, JAX, jaxlib, optax and NumPy, and JAX's
tracing settings; a file is used only where the tree, types and static arguments it records
equal the call's. A later process with the same key reads the exported program back and calls
it (``jax.jit(exported.call)``): the same StableHLO, compiled by XLA to the same code (or read
from the compilation cache), so the same results to the bit, without tracing.

What the key cannot see is a function replaced at run time (a test that patches the
objective): :func:`enable` is for a process that runs vswim as it is installed, the ``vswim``
command; a library call of :func:`call` without it is the function's own call. Anything that
cannot be exported or read back (a tracer argument, a static argument that does not pickle, a
stale or damaged file) falls back to the function's own call.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import pickle
import platform
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import numpy as np

from vswim._compile import jit

__all__ = ["call", "disable", "enable", "enabled", "lower"]

_DIRECTORY: Path | None = None
_ENTRIES: dict[str, _Entry] = {}
_LOCK = threading.Lock()


def enable(directory: str | os.PathLike[str]) -> None:
    """Keep exported programs in ``directory`` (created when first written)."""
    global _DIRECTORY
    _DIRECTORY = Path(directory)


def disable() -> None:
    """Call the functions themselves again; forget the programs read back in this process."""
    global _DIRECTORY
    _DIRECTORY = None
    with _LOCK:
        _ENTRIES.clear()


def enabled() -> bool:
    """Whether :func:`enable` is in force."""
    return _DIRECTORY is not None


class _Entry(NamedTuple):
    """An exported program, ready to call on the flattened arguments."""

    call: Any
    out_tree: Any
    signature: Any


@functools.cache
def _fingerprint() -> str:
    """A hash of what decides a traced program besides its arguments: the vswim sources, the
    versions of the libraries that trace it, and JAX's tracing settings."""
    import jaxlib
    import optax

    config: Any = jax.config
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parent
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    settings = (
        platform.python_version(),
        jax.__version__,
        jaxlib.__version__,
        optax.__version__,
        np.__version__,
        *(
            str(getattr(config, name))
            for name in (
                "jax_enable_x64",
                "jax_numpy_rank_promotion",
                "jax_numpy_dtype_promotion",
                "jax_default_matmul_precision",
            )
        ),
    )
    digest.update(repr(settings).encode())
    return digest.hexdigest()


@functools.cache
def _sharding() -> jax.sharding.SingleDeviceSharding:
    """Where every argument of an exported program is placed: the default device. (An array
    that a program returned is committed to it and a fresh one is not; a program compiled for
    the one would be compiled again for the other.)"""
    return jax.sharding.SingleDeviceSharding(jax.local_devices()[0])


def _aval(x: Any) -> jax.ShapeDtypeStruct:
    if isinstance(x, jax.ShapeDtypeStruct):
        shape, dtype, weak = x.shape, x.dtype, bool(x.weak_type)
    else:
        t = jax.typeof(x)
        shape, dtype, weak = t.shape, t.dtype, bool(getattr(t, "weak_type", False))
    return jax.ShapeDtypeStruct(shape, dtype, weak_type=weak, sharding=_sharding())


def _entry(fn: Callable[..., Any], name: str, args: tuple[Any, ...], static: dict[str, Any]):
    """The exported program of ``fn(*args, **static)`` and the leaves to call it on, or
    ``None`` where it cannot be had (the caller then calls ``fn``)."""
    assert _DIRECTORY is not None
    leaves, treedef = jax.tree_util.tree_flatten(args)
    if any(isinstance(x, jax.core.Tracer) for x in leaves):
        return None
    avals = [_aval(x) for x in leaves]
    types = [(a.shape, str(a.dtype), a.weak_type) for a in avals]
    # the tree's text names its static fields; a file is used only where the tree it was
    # exported for equals this one (PyTreeDef equality compares the static fields themselves)
    signature = (name, treedef, types, sorted(static.items()))
    text = repr((name, str(treedef), types, sorted(static.items()), _fingerprint()))
    key = hashlib.sha256(text.encode()).hexdigest()
    with _LOCK:
        entry = _ENTRIES.get(key)
    if entry is not None and entry.signature == signature:
        return entry, leaves
    path = _DIRECTORY / f"{name}-{key[:40]}.pickle"
    exported = out_tree = None
    try:
        stored, program, out_tree = pickle.loads(path.read_bytes())
        exported = jax.export.deserialize(program) if stored == signature else None
    except Exception:  # missing, or written by something else: export it afresh
        exported = None
    refused = path.with_suffix(".refused")
    if exported is None and refused.exists():
        return None  # an earlier process found that this program does not export
    if exported is None:
        trees: list[Any] = []

        def flat(*xs: Any) -> list[Any]:
            out = fn(*jax.tree_util.tree_unflatten(treedef, xs), **static)
            out_leaves, tree = jax.tree_util.tree_flatten(out)
            trees.append(tree)
            return out_leaves

        try:
            exported = jax.export.export(jax.jit(flat))(*avals)
        except Exception:
            _write(refused, b"")
            raise
        out_tree = trees[0]
        with contextlib.suppress(Exception):  # what does not serialise is only not kept
            # (no derivative is kept with it: nothing differentiates a program read back)
            program = exported.serialize(vjp_order=0)
            _write(path, pickle.dumps((signature, program, out_tree)))
    entry = _Entry(jit(exported.call), out_tree, signature)
    with _LOCK:
        _ENTRIES[key] = entry
    return entry, leaves


def _write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (another process may read it at any time); a
    folder that cannot be written is no error: the program is only not kept."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except OSError:
        pass


def _found(fn: Callable[..., Any], name: str, args: tuple[Any, ...], static: dict[str, Any]):
    if _DIRECTORY is None:
        return None
    try:
        return _entry(fn, name, args, static)
    except Exception:  # e.g. a program export refuses: the function's own call
        return None


def call(fn: Callable[..., Any], name: str, *args: Any, **static: Any) -> Any:
    """``fn(*args, **static)`` (``fn`` jitted, ``static`` its static arguments), through its
    exported program where :func:`enable` is in force (``name`` names it on disk)."""
    found = _found(fn, name, args, static)
    if found is None:
        return fn(*args, **static)
    entry, leaves = found
    placed = jax.device_put(leaves, _sharding())
    return jax.tree_util.tree_unflatten(entry.out_tree, entry.call(*placed))


def lower(fn: Any, name: str, *args: Any, **static: Any) -> tuple[Any, Any]:
    """The ``jax.stages.Lowered`` program that :func:`call` with these arguments (or their
    ``jax.ShapeDtypeStruct``) will run, and the shapes and dtypes of its results as the tree
    ``fn`` returns (to compile it ahead of the call: :func:`vswim.optimise.compile_soon`)."""
    found = _found(fn, name, args, static)
    if found is None:
        lowered = fn.lower(*args, **static)
        return lowered, lowered.out_info
    entry, leaves = found
    lowered = entry.call.lower(*[_aval(x) for x in leaves])
    return lowered, jax.tree_util.tree_unflatten(entry.out_tree, lowered.out_info)
