"""Running a sweep: compute the chunks that are not done, wait for the other processes, and
(process 0) assemble.

Contract. :func:`run_sweep` is the whole sweep as one library call. Each process computes the
chunks ``c`` with ``c % P == process index`` that are not done (all of them, unless
``resume``), one launched ahead of the one being written, reporting each to ``progress``
(:class:`ChunkReport`); after a barrier, process 0 checks that every chunk file is there and
assembles sweep.npz, the figures and sweep.json (:mod:`vswim.app.sweep.assemble`). An output
directory that holds another sweep, or finished chunks without ``resume``, is refused before
anything is written.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import jax

from vswim.app.io import output_folder_problem, write_atomic
from vswim.app.sweep.assemble import SweepResult, assemble
from vswim.app.sweep.chunks import Evaluator, chunk_done, existing_chunks, write_chunk
from vswim.app.sweep.distributed import barrier
from vswim.app.sweep.spec import FORMAT, SweepSpec, SweepUsageError

__all__ = ["ChunkReport", "run_sweep"]


class ChunkReport(NamedTuple):
    """What :func:`run_sweep` tells its ``progress`` callback after each chunk it computes.

    Attributes:
        chunk: the chunk index; model: its model; points: its points.
        seconds: wall time since the previous chunk finished (or since the start).
        rate: ``points / seconds``.
        done, todo: points computed by this process so far, and in all this run.
        process: this process's index.
        chunks: total number of chunks of the sweep.
        elapsed: seconds since this process started computing.
    """

    chunk: int
    model: str
    points: int
    seconds: float
    rate: float
    done: int
    todo: int
    process: int
    chunks: int
    elapsed: float


def _prepare(out: Path, spec: SweepSpec, fingerprint: str, resume: bool) -> None:
    """Refuse an output directory that holds another sweep, or finished chunks without
    ``resume`` (run by every process before any writes, so that all agree)."""
    problem = output_folder_problem(out)
    if problem is not None:
        raise SweepUsageError(f"--out {str(out)!r} {problem}")
    marker = out / "chunks" / "spec.json"
    chunks = existing_chunks(out)
    if marker.exists() and chunks:
        try:
            theirs = json.loads(marker.read_text()).get("fingerprint")
        except (OSError, ValueError):
            theirs = None
        if theirs != fingerprint:
            raise SweepUsageError(
                f"{str(out)!r} holds the chunks of another sweep (its config, axes or chunk "
                "size differ); choose another --out"
            )
    if chunks and not resume:
        raise SweepUsageError(
            f"{str(out)!r} already holds {len(chunks)} finished chunk(s) of this sweep; pass "
            "--resume to continue it, or choose another --out"
        )


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike[str],
    *,
    resume: bool = False,
    figures: bool = True,
    progress: Callable[[ChunkReport], None] | None = None,
    devices: Sequence[jax.Device] | None = None,
) -> SweepResult | None:
    """Compute every chunk of ``spec`` that is not done, then (process 0) assemble.

    Each process computes the chunks ``c`` with ``c % jax.process_count() ==
    jax.process_index()`` on ``devices`` (default: its local devices), writes each
    atomically to ``out/chunks/``, and waits for the others; process 0 then writes
    ``out/sweep.npz``, the figures (``figures=True``) and ``out/sweep.json``, and returns the
    :class:`SweepResult`; the other processes return ``None``.

    Raises:
        SweepUsageError: ``out`` holds another sweep, or finished chunks and not ``resume``.
        OSError: a file cannot be written.
    """
    out = Path(out)
    fingerprint = spec.fingerprint()
    process, processes = jax.process_index(), jax.process_count()
    devs = tuple(devices) if devices is not None else tuple(jax.local_devices())
    _prepare(out, spec, fingerprint, resume)
    if process == 0:
        (out / "chunks").mkdir(parents=True, exist_ok=True)
        marker = {"fingerprint": fingerprint, "format": FORMAT, "sweep": spec.to_dict()}
        write_atomic(out / "chunks" / "spec.json", (json.dumps(marker, indent=2) + "\n").encode())
    barrier("vswim-sweep-start")
    mine = [c for c in range(process, spec.chunks, processes)]
    todo = [c for c in mine if not (resume and chunk_done(out, spec, fingerprint, c))]
    started = time.perf_counter()
    computed, compiling = _compute(spec, out, fingerprint, todo, devs, process, progress)
    seconds = time.perf_counter() - started - compiling
    stats = {"process": process, "chunks": len(todo), "points": computed, "seconds": seconds,
             "compile_seconds": compiling}  # fmt: skip
    barrier("vswim-sweep-done")
    if process != 0:
        return None
    missing = [c for c in range(spec.chunks) if not chunk_done(out, spec, fingerprint, c)]
    if missing:
        raise OSError(f"chunk files missing or unreadable in {out / 'chunks'}: {missing[:5]}")
    for stale in (out / "chunks").glob(".chunk_*.tmp"):  # torn writes of interrupted runs
        stale.unlink(missing_ok=True)
    return assemble(spec, out, fingerprint, figures, stats, processes, len(devs))


def _compute(
    spec: SweepSpec,
    out: Path,
    fingerprint: str,
    todo: list[int],
    devices: tuple[jax.Device, ...],
    process: int,
    progress: Callable[[ChunkReport], None] | None,
) -> tuple[int, float]:
    """Evaluate the chunks ``todo`` in order, one launched ahead of the one being written;
    return the points computed and the seconds spent compiling (before the first chunk)."""
    if not todo:
        return 0, 0.0
    evaluator = Evaluator(spec, devices)
    total = sum(spec.chunk_range(c)[2] - spec.chunk_range(c)[1] for c in todo)
    start = last = time.perf_counter()
    done = 0
    pending = evaluator.launch(todo[0])
    for k in range(len(todo)):
        current = pending
        if k + 1 < len(todo):  # queued behind the current one: its inputs made meanwhile
            pending = evaluator.launch(todo[k + 1])
        fields = evaluator.finish(current)
        write_chunk(out, spec, fingerprint, current.chunk, fields)
        now = time.perf_counter()
        done += current.n
        if progress is not None:
            model = spec.models[spec.chunk_range(current.chunk)[0]]
            seconds = now - last
            rate = current.n / seconds if seconds > 0 else math.inf
            progress(ChunkReport(current.chunk, model, current.n, seconds, rate, done, total,
                                 process, spec.chunks, now - start))  # fmt: skip
        last = now
    return done, evaluator.compile_seconds
