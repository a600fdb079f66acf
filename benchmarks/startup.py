"""Start-up time of ``vswim run``: each case in fresh subprocesses, taken in turns.

    .venv/bin/python benchmarks/startup.py [--repeats N] [--configs NAME ...] [--json PATH]
    .venv/bin/python benchmarks/startup.py --src /tmp/old/src   # also time another source tree

Cases, per config (``configs/NAME.toml``):

* ``cold``: ``vswim run CONFIG --no-figures`` with an empty compile cache (a fresh temporary
  ``VSWIM_JAX_CACHE`` folder each time);
* ``warm``: the same with the compile cache a previous run of the same config filled;
* ``warm+figures``: warm, drawing the figures;

and once, the baseline ``jax``: a fresh process that imports JAX (64-bit) and runs one jitted
op. The cases are taken round-robin, one repeat of each in turn, so that load on a shared
machine hits them alike; the tables give medians with min-max, and the ratios of the medians to
the baseline (``figures_s``: the median of warm+figures minus warm, per repeat).

``--src DIR`` runs every vswim case a second time with ``DIR`` (a copy of ``src/`` from
another revision) first on ``PYTHONPATH``, labelled ``before``, so that a before/after
comparison shares the machine's load. ``--profile`` prints, for one cold run of the first
config, the programs compiled and their compile times (``jax_log_compiles``) instead (the
programs ``vswim._aot`` keeps exported are compiled as ``jit(call)``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
VSWIM = [sys.executable, "-c", "import sys; from vswim.app.cli import main; sys.exit(main())"]
BASELINE = (
    "import jax; jax.config.update('jax_enable_x64', True); import jax.numpy as jnp; "
    "jax.jit(lambda x: x + 1)(jnp.ones(3)).block_until_ready()"
)


def _env(cache: str | None, src: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "XLA_"))}
    env["VSWIM_JAX_CACHE"] = cache if cache is not None else ""
    if src is not None:
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _timed(argv: list[str], env: dict[str, str]) -> float:
    """Wall seconds of one subprocess (which must succeed: exit status 0 or 3)."""
    start = time.perf_counter()
    proc = subprocess.run(argv, env=env, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode not in (0, 3):
        raise RuntimeError(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return wall


def _run_args(config: str, out: str, figures: bool) -> list[str]:
    args = [*VSWIM, "run", str(ROOT / "configs" / f"{config}.toml"), "--out", out]
    return args if figures else [*args, "--no-figures"]


def measure(configs: list[str], repeats: int, sources: dict[str, str | None]) -> dict[str, Any]:
    """Round-robin timings (seconds) of every case: ``{case: [wall, ...]}``."""
    times: dict[str, list[float]] = defaultdict(list)
    with tempfile.TemporaryDirectory(prefix="vswim-startup-") as tmp:
        warm_caches = {}
        for label, src in sources.items():  # fill one cache per config and source tree
            for config in configs:
                cache = os.path.join(tmp, f"warm-{label}-{config}")
                _timed(_run_args(config, os.path.join(tmp, "out"), False), _env(cache, src))
                warm_caches[label, config] = cache
        for r in range(repeats):
            times["jax"].append(_timed([sys.executable, "-c", BASELINE], _env(None, None)))
            for label, src in sources.items():
                for config in configs:
                    out = os.path.join(tmp, f"out-{r}")
                    cold = tempfile.mkdtemp(dir=tmp, prefix="cold-")
                    warm = warm_caches[label, config]
                    key = f"{label}:{config}"
                    times[f"{key}:cold"].append(_timed(_run_args(config, out, False),
                                                       _env(cold, src)))  # fmt: skip
                    times[f"{key}:warm"].append(_timed(_run_args(config, out, False),
                                                       _env(warm, src)))  # fmt: skip
                    times[f"{key}:warm+figures"].append(
                        _timed(_run_args(config, out, True), _env(warm, src))
                    )
            print(f"  repeat {r + 1}/{repeats} done", file=sys.stderr)
    return dict(times)


def _stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "repeats": len(values)}  # fmt: skip


def summarise(times: dict[str, list[float]]) -> dict[str, Any]:
    """Medians with min-max of every case, the ratios to the JAX baseline (of the medians, and
    per repeat for the spread) and the time the figures add."""
    base = times["jax"]
    out: dict[str, Any] = {"jax": _stats(base)}
    for key, values in times.items():
        if key == "jax":
            continue
        ratios = [v / b for v, b in zip(values, base, strict=True)]
        out[key] = _stats(values) | {"over_jax": _stats(ratios)}
        if key.endswith(":warm+figures"):
            warm = times[key.removesuffix("+figures")]
            out[key]["figures_s"] = _stats([f - w for f, w in zip(values, warm, strict=True)])
    return out


def _cell(s: dict[str, float], fmt: str = ".2f", unit: str = "") -> str:
    return f"{s['median']:{fmt}}{unit} ({s['min']:{fmt}}-{s['max']:{fmt}})"


def table(summary: dict[str, Any]) -> str:
    """A markdown table of :func:`summarise`."""
    lines = [
        f"JAX import + one jitted op: {_cell(summary['jax'], unit=' s')}",
        "",
        "| case | wall | / JAX baseline | figures add |",
        "| --- | --- | --- | --- |",
    ]
    for key, s in summary.items():
        if key == "jax":
            continue
        figures = _cell(s["figures_s"], unit=" s") if "figures_s" in s else ""
        lines.append(f"| {key} | {_cell(s, unit=' s')} | {_cell(s['over_jax'], unit='x')} | "
                     f"{figures} |")  # fmt: skip
    return "\n".join(lines)


def profile(config: str, src: str | None) -> None:
    """One cold run of ``config`` with ``JAX_LOG_COMPILES``: the programs compiled, by name,
    with their count and XLA compile time, and the wall time."""
    with tempfile.TemporaryDirectory(prefix="vswim-startup-") as tmp:
        env = _env(os.path.join(tmp, "cache"), src) | {"JAX_LOG_COMPILES": "1"}
        start = time.perf_counter()
        proc = subprocess.run(_run_args(config, os.path.join(tmp, "out"), False), env=env,
                              cwd=ROOT, capture_output=True, text=True)  # fmt: skip
        wall = time.perf_counter() - start
    compiles: dict[str, list[float]] = defaultdict(list)
    for line in proc.stderr.splitlines():
        found = re.search(r"Finished XLA compilation of (\S+) in ([0-9.]+) sec", line)
        if found:
            compiles[found.group(1)].append(float(found.group(2)))
    total = sum(map(sum, compiles.values()))
    count = sum(map(len, compiles.values()))
    print(f"cold run of {config}: {wall:.2f} s, {count} programs compiled in {total:.2f} s")
    for name, seconds in sorted(compiles.items(), key=lambda kv: -sum(kv[1])):
        print(f"  {sum(seconds):7.3f} s  x{len(seconds):<3d} {name}")


def main(argv: list[str] | None = None) -> None:
    """Parse the arguments, measure, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--configs", nargs="+", default=["paper_phase", "default"])
    parser.add_argument("--src", help="another source tree, timed as 'before'")
    parser.add_argument("--json", type=Path, help="write the timings and summary here")
    parser.add_argument("--profile", action="store_true",
                        help="count the programs a cold run compiles")  # fmt: skip
    args = parser.parse_args(argv)
    if args.profile:
        profile(args.configs[0], None)
        return
    sources: dict[str, str | None] = {"after": None}
    if args.src:
        sources = {"before": str(Path(args.src).resolve()), "after": None}
    load = os.getloadavg()
    times = measure(args.configs, args.repeats, sources)
    summary = summarise(times)
    print(table(summary))
    print(
        f"\nload average at start {load[0]:.2f}, at end {os.getloadavg()[0]:.2f}; "
        f"{os.cpu_count()} CPUs; {platform.processor() or platform.machine()}"
    )
    if args.json:
        record = {
            "times": times,
            "summary": summary,
            "load_average_start": list(load),
            "load_average_end": list(os.getloadavg()),
            "cpus": os.cpu_count(),
        }
        args.json.write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
