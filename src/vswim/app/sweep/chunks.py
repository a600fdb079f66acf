"""Chunks: the unit of work of a sweep, computed sharded over a process's devices and kept as
one file each.

Contract. A chunk is a fixed run of points of one model block (:meth:`SweepSpec.chunk_range`).
:class:`Evaluator` compiles the chunk program of each model once, ahead of time
(``jit(vmap(point function))`` with inputs and outputs sharded along the points over a
one-axis :class:`~jax.sharding.Mesh` of the devices; every chunk padded to one size), and
launches chunks asynchronously. :func:`write_chunk` writes a chunk's fields atomically to
``DIR/chunks/chunk_NNNNNN.npz`` with the sweep's fingerprint (:func:`vswim.app.io.write_atomic`,
:func:`vswim.app.io.npz_bytes`: the same fields give the same bytes); :func:`chunk_done` says
whether a complete file of this sweep is there, which is what resuming skips. Assembly reads
fields back chunk by chunk (:func:`chunk_field`, :func:`gather`), so memory stays bounded by
the chunk size.
"""

from __future__ import annotations

import functools
import time
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from vswim._compile import jit
from vswim.app.io import npz_bytes, write_atomic
from vswim.app.sweep.points import evaluate_point, optimise_point
from vswim.app.sweep.spec import SweepSpec

__all__ = [
    "Evaluator",
    "chunk_done",
    "chunk_field",
    "chunk_path",
    "evaluate_chunk",
    "existing_chunks",
    "gather",
    "padded_size",
    "write_chunk",
]


@functools.cache
def _mesh(devices: tuple[jax.Device, ...]) -> Mesh:
    return Mesh(np.array(devices), ("points",))


def _compiled(
    spec: SweepSpec, model: str, devices: tuple[jax.Device, ...]
) -> tuple[Any, NamedSharding]:
    """``jit(vmap(point))`` under the model named ``model``, with inputs and outputs sharded
    over ``devices`` along the points, and that sharding."""
    sharding = NamedSharding(_mesh(devices), PartitionSpec("points"))
    make = evaluate_point if spec.mode == "evaluate" else optimise_point
    fn = jit(jax.vmap(make(spec.base, model)), in_shardings=sharding, out_shardings=sharding)
    return fn, sharding


def padded_size(chunk: int, devices: int) -> int:
    """Every chunk is evaluated at this fixed size (one compilation), a multiple of the device
    count so that each device gets an equal shard."""
    return -(-chunk // devices) * devices


def evaluate_chunk(
    spec: SweepSpec, c: int, devices: Sequence[jax.Device] | None = None
) -> dict[str, np.ndarray]:
    """The fields of chunk ``c`` (each of shape ``(n,)``, ``n`` its points), computed on
    ``devices`` (default ``jax.local_devices()``). Synchronous;
    :func:`~vswim.app.sweep.run_sweep` overlaps
    the host work of one chunk with the device work of the next."""
    devs = tuple(devices) if devices is not None else tuple(jax.local_devices())
    evaluator = Evaluator(spec, devs)
    return evaluator.finish(evaluator.launch(c))


class Pending(NamedTuple):
    """A launched chunk: its index, its number of points and its (not yet ready) outputs."""

    chunk: int
    n: int
    outputs: dict[str, jax.Array]


class Evaluator:
    """Compiles the per-model programs ahead of time, then launches chunks asynchronously
    (JAX's dispatch returns before the work is done)."""

    def __init__(self, spec: SweepSpec, devices: tuple[jax.Device, ...]) -> None:
        self.spec, self.devices = spec, devices
        # a sweep smaller than a chunk is not padded up to one
        self.size = padded_size(min(spec.chunk, spec.points), len(devices))
        started = time.perf_counter()
        self.programs: dict[str, tuple[Any, NamedSharding]] = {}
        for model in spec.models:
            fn, sharding = _compiled(spec, model, devices)
            shapes = {
                name: jax.ShapeDtypeStruct((self.size,), jnp.float64, sharding=sharding)
                for name in spec.names
            }
            self.programs[model] = (fn.lower(shapes).compile(), sharding)
        self.compile_seconds = time.perf_counter() - started

    def launch(self, c: int) -> Pending:
        """Start computing chunk ``c`` (returns before the devices are done)."""
        m, start, stop = self.spec.chunk_range(c)
        program, sharding = self.programs[self.spec.models[m]]
        coords = self.spec.coordinates(start, stop)
        # pad by repeating the last point: valid inputs, results dropped
        padded = {k: np.pad(v, (0, self.size - (stop - start)), mode="edge")
                  for k, v in coords.items()}  # fmt: skip
        return Pending(c, stop - start, program(jax.device_put(padded, sharding)))

    def finish(self, pending: Pending) -> dict[str, np.ndarray]:
        """The fields of a launched chunk, as host arrays of its points (padding dropped)."""
        return {k: np.asarray(v)[: pending.n] for k, v in pending.outputs.items()}


def chunk_path(out: Path, c: int) -> Path:
    """The file of chunk ``c`` in the sweep's output directory ``out``."""
    return out / "chunks" / f"chunk_{c:06d}.npz"


def write_chunk(
    out: Path, spec: SweepSpec, fingerprint: str, c: int, fields: Mapping[str, np.ndarray]
) -> None:
    """Write chunk ``c``'s ``fields`` atomically to its file, after the sweep's
    ``fingerprint`` and where the chunk lies (its model index, first and end point)."""
    m, start, stop = spec.chunk_range(c)
    meta = {"fingerprint": np.array(fingerprint), "chunk": np.array(c),
            "model": np.array(m), "start": np.array(start), "stop": np.array(stop)}  # fmt: skip
    write_atomic(chunk_path(out, c), npz_bytes(meta | dict(fields)))


def chunk_done(out: Path, spec: SweepSpec, fingerprint: str, c: int) -> bool:
    """Whether chunk ``c`` has a complete file of this sweep (a file of another sweep, or an
    unreadable one, counts as not done and is overwritten)."""
    path = chunk_path(out, c)
    if not path.exists():
        return False
    _, start, stop = spec.chunk_range(c)
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["fingerprint"]) != fingerprint:
                return False
            return all(data[f].shape == (stop - start,) for f in spec.fields)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError):
        return False


def existing_chunks(out: Path) -> list[Path]:
    """The chunk files in ``out/chunks``, in order."""
    return sorted((out / "chunks").glob("chunk_*.npz")) if (out / "chunks").is_dir() else []


def chunk_field(out: Path, c: int, name: str) -> np.ndarray:
    """Field ``name`` of chunk ``c``, read from its file."""
    with np.load(chunk_path(out, c), allow_pickle=False) as data:
        return data[name]


def gather(out: Path, spec: SweepSpec, m: int, name: str, index: np.ndarray) -> np.ndarray:
    """Field ``name`` at the flat points ``index`` of model block ``m``, read chunk by chunk
    (memory: the chunk and the result)."""
    index = np.asarray(index, dtype=np.int64)
    flat = index.ravel()
    which = flat // spec.chunk
    result: np.ndarray | None = None
    for k in np.unique(which):
        data = chunk_field(out, m * spec.chunks_per_model + int(k), name)
        if result is None:
            result = np.empty(flat.shape, dtype=data.dtype)
        sel = which == k
        result[sel] = data[flat[sel] - int(k) * spec.chunk]
    assert result is not None
    return result.reshape(index.shape)
