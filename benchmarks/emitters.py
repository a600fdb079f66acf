"""XLA's CPU loop emitters: compile time and throughput of vswim's programs with the newer
fusion emitters (jaxlib's default) and with the classic ones that vswim chooses
(``--xla_cpu_use_fusion_emitters=false``, :mod:`vswim._compile`), side by side.

    .venv/bin/python benchmarks/emitters.py [--models paper rpy wall] [--repeats 7]
        [--batch 4096] [--modes 4] [--samples 128]

For each model, two warm subprocesses with an empty compilation cache, one per setting of
``XLA_FLAGS``, each compile ``jax.jit(jax.vmap(simulate))`` (drift and power) over B
V-robots (``run.vswim_batched`` on the inputs of ``benchmarks/run.py``) and the gradient of
one robot's drift in its stroke coefficients (K = 2, N = 64), then run the batch in turns
with the other. Prints the compile
times, the median samples/s of each and the medians of the per-repeat ratios.
"""

from __future__ import annotations

import argparse
import json
import statistics

from forward_ab import spawn, time_call

FLAG = "--xla_cpu_use_fusion_emitters"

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
args = tuple(jax.numpy.asarray(x[k]) for k in bench.ARGS)

def one(cos, sin):
    return vswim.simulate(vswim.VRobot(1.2, 0.5, 0.02), vswim.FourierStroke(cos, sin), eps=0.1,
                          hydro=hydro, samples=64).drift

start = time.perf_counter()
compiled = bench.vswim_batched(hydro, samples).lower(*args).compile()
forward = time.perf_counter() - start
c = jax.numpy.asarray(np.full((2, 2), 0.3))
start = time.perf_counter()
jax.jit(jax.grad(one, argnums=(0, 1))).lower(c, c).compile()
gradient = time.perf_counter() - start
jax.block_until_ready(compiled(*args))
print(json.dumps({"forward": forward, "gradient": gradient}), flush=True)
for line in sys.stdin:
    start = time.perf_counter()
    jax.block_until_ready(compiled(*args))
    print(json.dumps(time.perf_counter() - start), flush=True)
"""


def _worker(classic: bool, hydro: str, batch: int, modes: int, samples: int):
    env = {"XLA_FLAGS": f"{FLAG}={'false' if classic else 'true'}"}
    proc, first = spawn(CHILD, [hydro, str(batch), str(modes), str(samples)], env)
    return proc, json.loads(first)


def main(argv: list[str] | None = None) -> None:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", default=["paper", "rpy", "wall"])
    parser.add_argument("--batch", type=int, default=4096)
    parser.add_argument("--modes", type=int, default=4)
    parser.add_argument("--samples", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    work = args.batch * args.samples
    for hydro in args.models:
        fusion, fusion_compile = _worker(False, hydro, args.batch, args.modes, args.samples)
        classic, classic_compile = _worker(True, hydro, args.batch, args.modes, args.samples)
        times: dict[str, list[float]] = {"fusion": [], "classic": []}
        for _ in range(args.repeats):
            times["fusion"].append(time_call(fusion))
            times["classic"].append(time_call(classic))
        for proc in (fusion, classic):
            proc.terminate()
        ratios = [f / c for f, c in zip(times["fusion"], times["classic"], strict=True)]
        rate = {k: work / statistics.median(v) / 1e6 for k, v in times.items()}
        print(f"{hydro}: compile forward {fusion_compile['forward']:.2f} s -> "
              f"{classic_compile['forward']:.2f} s "
              f"({fusion_compile['forward'] / classic_compile['forward']:.2f}x), gradient "
              f"{fusion_compile['gradient']:.2f} s -> {classic_compile['gradient']:.2f} s "
              f"({fusion_compile['gradient'] / classic_compile['gradient']:.2f}x); "
              f"B = {args.batch}, K = {args.modes}, N = {args.samples}: fusion emitters "
              f"{rate['fusion']:.1f} M samples/s, classic {rate['classic']:.1f} M samples/s, "
              f"classic / fusion {statistics.median(ratios):.2f}x "
              f"[{min(ratios):.2f}-{max(ratios):.2f}]", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
