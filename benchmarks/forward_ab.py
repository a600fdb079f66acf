"""The V-robot's forward throughput of two source trees side by side (before/after a change).

    .venv/bin/python benchmarks/forward_ab.py --src /tmp/before/src [--repeats 7]
        [--models paper rpy] [--batch 4096] [--modes 4] [--samples 128]

Each tree runs in its own warm subprocess: ``jax.jit(jax.vmap(simulate(...).drift))`` over B
V-robots (the inputs of ``benchmarks/run.py``), compiled once, then timed in turns with the
other tree (one call each per repeat); prints the median samples/s of each and the median of
the per-repeat ratios after / before.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHILD = r"""
import json, sys, time
import jax
jax.config.update("jax_enable_x64", True)
import numpy as np
sys.path.insert(0, sys.argv[1])
import run as bench
import vswim

hydro, batch, modes, samples = sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
x = bench.batch_inputs(batch, modes, seed=0)

def drift(Phi, rho, delta, eps, cos, sin):
    return vswim.simulate(vswim.VRobot(Phi, rho, delta), vswim.FourierStroke(cos, sin), eps=eps,
                          hydro=hydro, samples=samples).drift

f = jax.jit(jax.vmap(drift))
args = tuple(jax.numpy.asarray(x[k]) for k in ("Phi", "rho", "delta", "eps", "cos", "sin"))
jax.block_until_ready(f(*args))
print("ready", flush=True)
for line in sys.stdin:
    start = time.perf_counter()
    jax.block_until_ready(f(*args))
    print(json.dumps(time.perf_counter() - start), flush=True)
"""


def spawn(child: str, args: list[str], env: dict[str, str]) -> tuple[subprocess.Popen, str]:
    """Start ``python -c child BENCHMARKS *args`` in the checkout, with this process's
    environment less its ``JAX_*`` and ``XLA_*`` variables and updated by ``env``; return the
    process and the first line it prints (once it is ready to be timed)."""
    environ = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "XLA_"))}
    environ |= env
    argv = [sys.executable, "-c", child, str(ROOT / "benchmarks"), *args]
    proc = subprocess.Popen(argv, env=environ, cwd=ROOT, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    return proc, proc.stdout.readline()


def time_call(proc: subprocess.Popen) -> float:
    """Seconds of one timed call in a child :func:`spawn` started (it reads a line, runs the
    call and prints the seconds)."""
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write("go\n")
    proc.stdin.flush()
    return float(json.loads(proc.stdout.readline()))


def _worker(src: str | None, hydro: str, batch: int, modes: int, samples: int):
    env = {} if src is None else {"PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc, first = spawn(CHILD, [hydro, str(batch), str(modes), str(samples)], env)
    assert first.strip() == "ready"
    return proc


def main(argv: list[str] | None = None) -> None:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--src", required=True, help="the other source tree ('before')")
    parser.add_argument("--models", nargs="+", default=["paper", "rpy"])
    parser.add_argument("--batch", type=int, default=4096)
    parser.add_argument("--modes", type=int, default=4)
    parser.add_argument("--samples", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    work = args.batch * args.samples
    for hydro in args.models:
        before = _worker(args.src, hydro, args.batch, args.modes, args.samples)
        after = _worker(None, hydro, args.batch, args.modes, args.samples)
        times: dict[str, list[float]] = {"before": [], "after": []}
        for _ in range(args.repeats):
            times["before"].append(time_call(before))
            times["after"].append(time_call(after))
        for proc in (before, after):
            proc.terminate()
        ratios = [b / a for b, a in zip(times["before"], times["after"], strict=True)]
        rate = {k: work / statistics.median(v) / 1e6 for k, v in times.items()}
        print(f"{hydro}: B = {args.batch}, K = {args.modes}, N = {args.samples}: before "
              f"{rate['before']:.1f} M samples/s, after {rate['after']:.1f} M samples/s, "
              f"after / before {statistics.median(ratios):.2f}x "
              f"[{min(ratios):.2f}-{max(ratios):.2f}]")  # fmt: skip


if __name__ == "__main__":
    main()
