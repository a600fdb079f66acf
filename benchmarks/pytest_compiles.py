"""Where the test suite's time goes: a pytest plugin that records, per test, its wall time and
the XLA compilations it caused (from JAX's compile log), split into single operations applied
outside any program (``jit(<operation>)``, by name: a heuristic) and named programs.

    PYTHONPATH=benchmarks VSWIM_JAX_CACHE= .venv/bin/python -m pytest -p pytest_compiles \\
        -n 2 --dist loadfile [tests ...]
    .venv/bin/python benchmarks/pytest_compiles.py [DIR]   # the summary of the last run

Each worker writes ``compiles_<worker>.json`` into ``VSWIM_COMPILE_PROFILE`` (default
``/tmp/vswim-compiles``). An empty ``VSWIM_JAX_CACHE`` turns the persistent cache off, so that
every compilation is seen (with it on, a program another test compiled is read back, not
compiled). Background compilations (``vswim.optimise.precompile``) are charged to the test
that started them.
"""

from __future__ import annotations

import collections
import json
import logging
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

import pytest

_FINISHED = re.compile(r"Finished XLA compilation of (\S+) in ([0-9.e+-]+) sec")
_OUT = Path(os.environ.get("VSWIM_COMPILE_PROFILE", "/tmp/vswim-compiles"))
_current: dict[str, str | None] = {"test": None}
_stats: dict[str, dict[str, Any]] = {}
_primitives: set[str] = set()


def _entry(test: str) -> dict[str, Any]:
    return _stats.setdefault(
        test, {"wall": 0.0, "compile": 0.0, "eager": 0.0, "eager_count": 0, "programs": {}}
    )


class _Handler(logging.Handler):
    def emit(self, record: logging.LogRecord) -> None:
        found = _FINISHED.search(record.getMessage())
        test = _current["test"]
        if not found or test is None:
            return
        name, seconds = found.group(1), float(found.group(2))
        inner = name[4:-1] if name.startswith("jit(") else name
        entry = _entry(test)
        entry["compile"] += seconds
        if inner in _primitives:
            entry["eager"] += seconds
            entry["eager_count"] += 1
        else:
            entry["programs"][inner] = entry["programs"].get(inner, 0.0) + seconds


def pytest_configure(config: pytest.Config) -> None:
    import jax
    from jax.extend import core

    del config
    for module in list(sys.modules.values()):
        for value in list(getattr(module, "__dict__", {}).values()):
            if isinstance(value, core.Primitive):
                _primitives.add(value.name)
    # an operation applied outside any program compiles under its function's name
    for namespace in (jax.numpy, jax.lax, jax.nn, jax.random, jax.numpy.linalg):
        _primitives.update(n for n in dir(namespace) if not n.startswith("__"))
    _primitives.update({"_where", "_reduce_sum", "_reduce_max", "_reduce_min", "_unstack"})
    jax.config.update("jax_log_compiles", True)
    for name in ("jax._src.dispatch", "jax._src.interpreters.pxla", "jax._src.compiler"):
        logger = logging.getLogger(name)
        logger.addHandler(_Handler())
        logger.setLevel(logging.DEBUG)
        logger.propagate = False


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None):
    _current["test"] = item.nodeid
    start = time.perf_counter()
    yield
    _entry(item.nodeid)["wall"] = time.perf_counter() - start


def pytest_unconfigure(config: pytest.Config) -> None:
    del config
    _OUT.mkdir(parents=True, exist_ok=True)
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    (_OUT / f"compiles_{worker}.json").write_text(json.dumps(_stats))


def summary(directory: Path) -> None:
    """Print the totals, the files by wall time and the programs by compile time."""
    stats: dict[str, dict[str, Any]] = {}
    for path in sorted(directory.glob("compiles_*.json")):
        stats |= json.loads(path.read_text())
    total = {k: sum(s[k] for s in stats.values()) for k in ("wall", "compile", "eager")}
    print(f"{len(stats)} tests: {total['wall']:.0f} s of worker time, {total['compile']:.0f} s "
          f"compiling, {total['eager']:.0f} s of it single operations")  # fmt: skip
    files: dict[str, list[float]] = collections.defaultdict(lambda: [0.0, 0.0, 0.0])
    programs: collections.Counter[str] = collections.Counter()
    for test, s in stats.items():
        row = files[test.split("::")[0]]
        row[0], row[1], row[2] = row[0] + s["wall"], row[1] + s["compile"], row[2] + s["eager"]
        programs.update(s["programs"])
    print("\n| file | wall | compile | single operations |\n| --- | --- | --- | --- |")
    for name, (wall, compile_s, eager) in sorted(files.items(), key=lambda x: -x[1][0])[:20]:
        print(f"| {name} | {wall:.0f} s | {compile_s:.0f} s | {eager:.0f} s |")
    print("\n| program | compile |\n| --- | --- |")
    for name, seconds in programs.most_common(15):
        print(f"| {name} | {seconds:.0f} s |")


if __name__ == "__main__":
    summary(Path(sys.argv[1]) if len(sys.argv) > 1 else _OUT)
