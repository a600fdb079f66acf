"""The example configs shipped with vswim, reachable wherever vswim is installed.

The repository's top-level ``configs/`` folder is their one source. A wheel (``pip install``,
not editable) carries a copy as the package data ``vswim/configs``, made at build time (the
``force-include`` of ``pyproject.toml``); an editable install or a source tree reads the
checkout's ``configs/`` itself. :func:`directory` says which, :func:`names` lists them
(``"default.toml"``, ``"sweeps/paper_map.toml"``), :func:`summary` gives each one's first
sentence, :func:`copy` writes one into a folder (``vswim configs``, ``vswim init``).
"""

from __future__ import annotations

import os
import re
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

__all__ = ["UnknownExampleError", "copy", "directory", "names", "read_bytes", "summary"]

SUFFIX = ".toml"


class UnknownExampleError(LookupError):
    """No example config has this name."""


def directory() -> Traversable:
    """The folder of the example configs: the installed package data ``vswim/configs``, or,
    for an editable install or a source tree, the checkout's ``configs/``.

    Raises:
        FileNotFoundError: neither is there (an installation without its package data).
    """
    packaged = resources.files("vswim") / "configs"
    if packaged.is_dir():
        return packaged
    checkout = Path(__file__).resolve().parents[3] / "configs"  # src/vswim/app/examples.py
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(
        f"the example configs are missing: neither {packaged} nor {checkout} is a folder"
    )


def _walk(folder: Traversable, prefix: str = "") -> list[str]:
    found = []
    for entry in folder.iterdir():
        if entry.is_dir():
            found += _walk(entry, f"{prefix}{entry.name}/")
        elif entry.name.endswith(SUFFIX):
            found.append(prefix + entry.name)
    return found


def names() -> list[str]:
    """The example configs, as paths relative to :func:`directory` (``"default.toml"``,
    ``"sweeps/paper_map.toml"``), the top folder's first, each group sorted."""
    return sorted(_walk(directory()), key=lambda name: (name.count("/"), name))


def _entry(name: str) -> tuple[str, Traversable]:
    """The canonical name of ``name`` (``.toml`` optional) and its file."""
    wanted = name if name.endswith(SUFFIX) else name + SUFFIX
    if wanted not in names():
        raise UnknownExampleError(f"no example config {name!r} (`vswim configs` lists them)")
    entry = directory()
    for part in wanted.split("/"):
        entry = entry / part
    return wanted, entry


def read_bytes(name: str) -> bytes:
    """The content of example config ``name`` (``"default"`` or ``"default.toml"``)."""
    return _entry(name)[1].read_bytes()


def summary(name: str, width: int = 76) -> str:
    """The first sentence of the comment that opens example config ``name`` (up to its first
    full stop or colon), shortened to ``width`` characters."""
    words = []
    for line in read_bytes(name).decode("utf-8").splitlines():
        text = line[1:].strip() if line.startswith("#") else None
        if not text:
            break
        words.append(text)
    match = re.match(r"(.*?)[.:](\s|$)", " ".join(words))
    first = match.group(1) if match else " ".join(words)
    return first if len(first) <= width else first[: width - 3].rstrip() + "..."


def copy(name: str, folder: str | os.PathLike[str] = ".") -> Path:
    """Write example config ``name`` into ``folder`` (created if missing) under its own file
    name (``sweeps/paper_map.toml`` as ``paper_map.toml``); return the path written.

    Raises:
        UnknownExampleError: there is no such example.
        FileExistsError: the file is there already (it is never overwritten).
    """
    wanted, entry = _entry(name)
    target = Path(folder) / wanted.rsplit("/", 1)[-1]
    data = entry.read_bytes()
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target, "xb") as file:  # "x": refuse to replace an existing file
        file.write(data)
    return target
