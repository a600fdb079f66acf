"""Checkpoints of :func:`vswim.optimise.optimise`'s loop: the whole :class:`LoopState` on disk.

A checkpoint is a zip archive (stored, not compressed; fixed timestamps, so that the same state
gives the same bytes; written by :func:`vswim.app.io.npz_bytes`) that ``numpy.load`` can open:

``checkpoint.json``
    ``format`` (``"vswim-checkpoint"``), ``version`` (:data:`VERSION`), ``step`` (updates
    done), the caller's metadata (``vswim run`` records the config with its defaults and
    overrides, the seed, the options of the run and the versions of vswim, JAX, NumPy and
    optax), ``treedef`` (the structure of the state) and ``leaves``: for each leaf, in
    ``jax.tree_util`` order, its path in the state (e.g. ``.opt_state[0].diff_params_memory``),
    dtype and shape.
``leaves/NNNN.npy``
    leaf ``NNNN``, bit for bit (float64 stays float64; no pickles).

The state holds the step counter, every start's parameters, optax state (L-BFGS memory and
line-search state, or Adam's moments), loss and gradient, the loss and gradient-norm
histories, and the per-start flags and counters of the stopping rules: everything the loop
carries from one step to the next. Random starting points are drawn once, before step 0, and
are part of that state. Resuming from it therefore continues the run bit for bit.

:func:`write` is durable as well as atomic (:func:`vswim.app.io.write_atomic`): the bytes go to
a temporary file in the same folder, which is flushed, ``fsync``-ed and renamed over the
checkpoint with ``os.replace`` (and the folder ``fsync``-ed), so that a reader, or a run killed
at any instant, finds either the previous checkpoint or the new one, never a mixture.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import jax
import numpy as np

from vswim.app.io import npz_bytes, write_atomic
from vswim.optimise import LoopState

__all__ = [
    "FORMAT",
    "NAME",
    "VERSION",
    "CheckpointError",
    "decode",
    "encode",
    "read",
    "read_header",
    "write",
]

FORMAT = "vswim-checkpoint"
VERSION = 1
#: The file name ``vswim run`` gives its checkpoint in the output folder.
NAME = "checkpoint.npz"
_HEADER = "checkpoint.json"


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable, or does not fit the run that would resume it."""


def _leaf_spec(leaf: Any) -> tuple[str, list[int]]:
    dtype = leaf.dtype if hasattr(leaf, "dtype") else np.asarray(leaf).dtype
    return np.dtype(dtype).str, [int(n) for n in np.shape(leaf)]


def encode(state: LoopState, meta: Mapping[str, Any]) -> bytes:
    """The checkpoint bytes of ``state`` with the JSON-able ``meta`` in its header."""
    paths, treedef = jax.tree_util.tree_flatten_with_path(state)
    arrays = {f"leaves/{i:04d}": np.asarray(leaf) for i, (_, leaf) in enumerate(paths)}
    leaves = []
    for (path, _), array in zip(paths, arrays.values(), strict=True):
        dtype, shape = _leaf_spec(array)
        leaves.append({"path": jax.tree_util.keystr(path), "dtype": dtype, "shape": shape})
    header = {
        "format": FORMAT,
        "version": VERSION,
        "step": int(state.step),
        **dict(meta),
        "treedef": str(treedef),
        "leaves": leaves,
    }
    text = json.dumps(header, indent=1, allow_nan=False) + "\n"
    return npz_bytes(arrays, files={_HEADER: text.encode()})


def _open(data: bytes, where: str) -> tuple[zipfile.ZipFile, dict[str, Any]]:
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
        header = json.loads(archive.read(_HEADER))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as err:
        raise CheckpointError(f"{where} is not a readable vswim checkpoint ({err})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise CheckpointError(f"{where} is not a vswim checkpoint")
    if header.get("version") != VERSION:
        raise CheckpointError(
            f"{where} has checkpoint format version {header.get('version')!r}; this vswim "
            f"reads version {VERSION}"
        )
    return archive, header


def decode(data: bytes, template: LoopState, where: str = "the checkpoint") -> LoopState:
    """The :class:`LoopState` stored in ``data``, checked leaf by leaf against ``template``
    (:func:`vswim.optimise.state_template` at the stored step): same structure, dtypes, shapes.
    """
    archive, header = _open(data, where)
    specs, treedef = jax.tree_util.tree_flatten(template)
    stored = header.get("leaves", [])
    if header.get("treedef") != str(treedef) or len(stored) != len(specs):
        raise CheckpointError(
            f"{where} holds an optimiser state of another structure than this run's (another "
            "optimiser, problem or optax version?)"
        )
    leaves = []
    for i, (spec, entry) in enumerate(zip(specs, stored, strict=True)):
        with archive.open(f"leaves/{i:04d}.npy") as handle:
            array = np.lib.format.read_array(handle, allow_pickle=False)
        expected = _leaf_spec(spec)
        if _leaf_spec(array) != expected or [entry["dtype"], entry["shape"]] != list(expected):
            raise CheckpointError(
                f"{where}: {entry['path']} is {_leaf_spec(array)}, this run needs {expected}"
            )
        leaves.append(array)
    state = jax.tree_util.tree_unflatten(treedef, leaves)
    return state._replace(step=int(state.step))


def read_header(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON header of the checkpoint at ``path`` (step, metadata, leaf list)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"{str(path.parent)!r} has no {path.name}") from None
    except OSError as err:
        raise CheckpointError(f"cannot read {str(path)!r}: {err.strerror or err}") from None
    return _open(data, repr(str(path)))[1]


def read(path: str | os.PathLike[str], template: LoopState) -> LoopState:
    """The :class:`LoopState` of the checkpoint at ``path`` (see :func:`decode`)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise CheckpointError(f"cannot read {str(path)!r}: {err.strerror or err}") from None
    return decode(data, template, repr(str(path)))


def write(path: str | os.PathLike[str], state: LoopState, meta: Mapping[str, Any]) -> Path:
    """Write the checkpoint of ``state`` (:func:`encode`) to ``path``, atomically and durably."""
    return write_atomic(path, encode(state, meta), durable=True)
