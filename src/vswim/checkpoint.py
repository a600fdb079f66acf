"""Checkpoints of :func:`vswim.optimise.optimise`'s loop: the whole :class:`LoopState` on disk.

A checkpoint is a zip archive (stored, not compressed; fixed timestamps, so that the same state
gives the same bytes) that ``numpy.load`` can open:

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

:func:`write` is durable as well as atomic: the bytes go to a temporary file in the same
folder, which is flushed, ``fsync``-ed and renamed over the checkpoint with ``os.replace``
(and the folder ``fsync``-ed), so that a reader, or a run killed at any instant, finds either
the previous checkpoint or the new one, never a mixture.
"""

from __future__ import annotations

import io
import json
import os
import re
import secrets
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import jax
import numpy as np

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
    "remove_stale_temporaries",
    "write",
    "write_durable",
]

FORMAT = "vswim-checkpoint"
VERSION = 1
#: The file name ``vswim run`` gives its checkpoint in the output folder.
NAME = "checkpoint.npz"
_HEADER = "checkpoint.json"
_DATE = (1980, 1, 1, 0, 0, 0)


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable, or does not fit the run that would resume it."""


def _leaf_spec(leaf: Any) -> tuple[str, list[int]]:
    dtype = leaf.dtype if hasattr(leaf, "dtype") else np.asarray(leaf).dtype
    return np.dtype(dtype).str, [int(n) for n in np.shape(leaf)]


def encode(state: LoopState, meta: Mapping[str, Any]) -> bytes:
    """The checkpoint bytes of ``state`` with the JSON-able ``meta`` in its header."""
    paths, treedef = jax.tree_util.tree_flatten_with_path(state)
    buffer = io.BytesIO()
    leaves = []
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for i, (path, leaf) in enumerate(paths):
            array = np.asarray(leaf)
            dtype, shape = _leaf_spec(array)
            leaves.append({"path": jax.tree_util.keystr(path), "dtype": dtype, "shape": shape})
            info = zipfile.ZipInfo(f"leaves/{i:04d}.npy", date_time=_DATE)
            with archive.open(info, "w", force_zip64=True) as handle:
                np.lib.format.write_array(handle, np.asarray(array, order="C"), allow_pickle=False)
        header = {
            "format": FORMAT,
            "version": VERSION,
            "step": int(state.step),
            **dict(meta),
            "treedef": str(treedef),
            "leaves": leaves,
        }
        info = zipfile.ZipInfo(_HEADER, date_time=_DATE)
        archive.writestr(info, json.dumps(header, indent=1, allow_nan=False) + "\n")
    return buffer.getvalue()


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


def write_durable(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and durably: a temporary file in the same folder,
    flushed and ``fsync``-ed, then ``os.replace``-d over ``path``, then the folder ``fsync``-ed.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "xb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:  # pragma: no cover - folders cannot be opened on some systems
        return path
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)
    return path


def write(path: str | os.PathLike[str], state: LoopState, meta: Mapping[str, Any]) -> Path:
    """Write the checkpoint of ``state`` (:func:`encode`) to ``path`` (:func:`write_durable`)."""
    return write_durable(path, encode(state, meta))


_TEMPORARY = re.compile(r"^\..+\.(\d+)\.[0-9a-f]{8}\.tmp$")


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files that a killed writer (``vswim run`` killed while writing a
    checkpoint or a result) left in ``folder``: those named ``.NAME.PID.XXXXXXXX.tmp`` whose
    process ``PID`` no longer runs. Returns the paths removed."""
    removed = []
    try:
        entries = list(Path(folder).iterdir())
    except OSError:
        return removed
    for entry in entries:
        match = _TEMPORARY.match(entry.name)
        if match is None or not entry.is_file():
            continue
        pid = int(match.group(1))
        if pid != os.getpid() and _running(pid):
            continue
        try:
            entry.unlink()
        except OSError:
            continue
        removed.append(entry)
    return removed


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # it exists but belongs to someone else
        return True
    return True
