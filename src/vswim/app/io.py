"""Writing files: one atomic writer and one deterministic ``.npz`` writer.

Every file vswim writes (result.json, result.npz, figures, checkpoints, sweep chunks and
sweep results) goes through :func:`open_atomic` or :func:`write_atomic`: the bytes go to a
temporary file in the target's folder, named ``.NAME.PID.XXXXXXXX.tmp`` (the pattern that
:func:`remove_stale_temporaries` recognises), which is renamed over the target with
``os.replace`` only once it is complete. A reader, or a process killed at any instant, finds
either the previous file or the new one, never a partial one; on failure the temporary file
is removed. With ``durable=True`` the temporary file is also flushed and ``fsync``-ed before
the rename, and the folder ``fsync``-ed after it, so that the new file survives a crash of the
machine. The new file's permissions follow the umask, as for a plain ``open``.

``.npz`` archives are written by :class:`NpzWriter` (:func:`npz_bytes` for small ones held in
memory): uncompressed, every entry with the fixed timestamp :data:`ZIP_DATE`, entries in the
order given, so that the same arrays always give the same bytes (unlike ``numpy.savez``).
``numpy.load`` reads them; no entry needs pickles.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import secrets
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "ZIP_DATE",
    "NpzWriter",
    "npz_bytes",
    "open_atomic",
    "output_folder_problem",
    "remove_stale_temporaries",
    "temporary_path",
    "write_atomic",
]

#: The timestamp of every entry of the ``.npz`` archives vswim writes (the earliest a zip
#: file can hold).
ZIP_DATE = (1980, 1, 1, 0, 0, 0)

_TEMPORARY = re.compile(r"^\..+\.(\d+)\.[0-9a-f]{8}\.tmp$")


def temporary_path(path: str | os.PathLike[str]) -> Path:
    """A fresh temporary file name next to ``path``: ``.NAME.PID.XXXXXXXX.tmp``."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def output_folder_problem(path: str | os.PathLike[str]) -> str | None:
    """Why ``path`` cannot be made an output folder, or ``None``: it, or the nearest of its
    parents that exists, is not a directory (``afile`` and ``afile/sub`` alike). Checked
    before any work, so that a run does not fail on its first write."""
    path = Path(path)
    for folder in (path, *path.parents):
        if folder.exists():
            if folder.is_dir():
                return None
            if folder == path:
                return "exists and is not a directory"
            return f"cannot be created: {str(folder)!r} is not a directory"
    return None


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - folders cannot be opened on some systems
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def open_atomic(path: str | os.PathLike[str], *, durable: bool = True) -> Iterator[IO[bytes]]:
    """A binary file to write ``path``'s new content into, renamed onto ``path`` when the
    ``with`` block ends without an exception (and removed when it raises).

    ``durable``: flush and ``fsync`` the file before the rename and ``fsync`` the folder after
    it, so that the new content survives a crash of the machine, not only of the process.
    """
    path = Path(path)
    tmp = temporary_path(path)
    try:
        with open(tmp, "xb") as handle:
            yield handle
            if durable:
                handle.flush()
                os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if durable:
        _fsync_folder(path.parent)


def write_atomic(path: str | os.PathLike[str], data: bytes, *, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`open_atomic`); returns ``path``."""
    path = Path(path)
    with open_atomic(path, durable=durable) as handle:
        handle.write(data)
    return path


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files that a killed writer left in ``folder``: those named
    ``.NAME.PID.XXXXXXXX.tmp`` whose process ``PID`` no longer runs (or is this one). Returns
    the paths removed."""
    removed: list[Path] = []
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


class NpzWriter:
    """An uncompressed zip archive with fixed timestamps written to ``handle``, entry by entry
    in the order they are added: the same content always gives the same bytes.

    Use as a context manager (the archive's directory is written when it closes)::

        with open_atomic(path) as handle, NpzWriter(handle) as npz:
            npz.add("drift", drift)            # entry drift.npy
            with npz.open("big.npy") as entry:  # or streamed, e.g. a header and then parts
                ...
    """

    def __init__(self, handle: IO[bytes]) -> None:
        self.archive = zipfile.ZipFile(handle, "w", compression=zipfile.ZIP_STORED)

    def __enter__(self) -> NpzWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.archive.close()

    def open(self, name: str) -> IO[bytes]:
        """A writable stream for the entry ``name`` (the whole file name, e.g. ``x.npy``),
        large entries allowed (zip64)."""
        info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
        return self.archive.open(info, "w", force_zip64=True)

    def add(self, name: str, array: Any) -> None:
        """The array ``array`` as the entry ``name.npy`` (``.npy`` format, C order, no pickles:
        ``numpy.load(...)[name]`` gives it back bit for bit)."""
        with self.open(f"{name}.npy") as handle:
            np.lib.format.write_array(handle, np.asarray(array, order="C"), allow_pickle=False)

    def add_bytes(self, name: str, data: bytes) -> None:
        """``data`` as the entry ``name`` (the whole file name, e.g. ``header.json``)."""
        self.archive.writestr(zipfile.ZipInfo(name, date_time=ZIP_DATE), data)


def npz_bytes(arrays: Mapping[str, Any], *, files: Mapping[str, bytes] | None = None) -> bytes:
    """The ``.npz`` archive of ``arrays`` (entry ``NAME.npy`` for each, in the mapping's order),
    followed by the raw entries ``files`` (file name -> bytes); see :class:`NpzWriter`."""
    buffer = io.BytesIO()
    with NpzWriter(buffer) as npz:
        for name, array in arrays.items():
            npz.add(name, array)
        for name, data in (files or {}).items():
            npz.add_bytes(name, data)
    return buffer.getvalue()
