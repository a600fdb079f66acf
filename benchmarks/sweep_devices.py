"""Throughput of ``vswim sweep`` on one forced CPU device against two, measured in one run.

    python benchmarks/sweep_devices.py [--side N] [--chunk C] [--pairs K] [--json PATH] [--quick]
                                       [--pin]

The sweep is configs/sweeps/paper_map.toml (the paper model at eps = delta = 1e-3, 16 samples
per period) on an N x N grid (default 512 x 512 = 262144 points in chunks of 8192). XLA reads
``--xla_force_host_platform_device_count`` once, at start-up, so each device count runs in its
own subprocess. Both subprocesses are started, compile and run the sweep once to warm up, then
take turns, one run each, ``--pairs`` times (the one waiting is idle), so that load from other
users of the machine hits both alike and every 2-device run has a 1-device run next to it. A
run is the whole sweep (:func:`vswim.app.sweep.run_sweep`, figures off) and its rate is the points
per second of its chunk phase (``run.seconds`` of sweep.json: chunks evaluated under
``jit(vmap)``, sharded over the devices, and written; compilation excluded).

XLA:CPU runs one device's program on all the cores the process may use, so on this 2-core
machine one device already takes both cores and a second device has little left to add.
``--pin`` restricts each worker to as many cores as it has devices (CPU affinity, from which
JAX sizes its thread pool): one core per device, as on a machine with more cores than
devices, which measures how the sharded sweep scales with the devices themselves.

Two comparisons are made. ``same chunk``: both with chunks of ``--chunk`` points, each of the
2 devices taking half of every chunk (what ``XLA_FLAGS=...=2 vswim sweep`` does with the same
config). ``same shard``: the 1-device run with chunks of half that size, so that every device
works on shards of the same size in both runs (a shard that fits the CPU caches is faster by
itself: on the 2-core machine 8192-point chunks ran about 1.4 times faster than 32768-point
ones on one device). Printed: the median points/s per device count, the ratio of the medians,
the median and quartiles of the paired ratios, the cores each process actually used (its CPU
time over the wall time of a run; XLA:CPU already runs one device's program on several
threads, and on a shared machine this is also what the other users left), the load average
before and after, and the cores; written to benchmarks/sweep_devices.json (or --json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parent / "configs" / "sweeps" / "paper_map.toml"
#: comparison -> divisor of --chunk for the 1-device run (the 2-device run takes --chunk)
VARIANTS = {"same chunk": 1, "same shard": 2}


def _worker(side: int, chunk: int) -> None:
    """Run in the subprocess: warm up, print ``ready``, then one sweep per ``run`` line read
    from stdin, printing its points/s as one JSON line; stop at end of input."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from vswim.app import sweep

    doc = tomllib.loads(CONFIG.read_text())
    doc["sweep"]["chunk"] = chunk
    for axis in ("Phi", "rho"):
        doc["sweep"]["axes"][axis]["num"] = side
    spec = sweep.parse_sweep(doc, str(CONFIG))
    with tempfile.TemporaryDirectory() as tmp:
        runs = 0

        def once() -> dict:
            nonlocal runs
            runs += 1
            wall, cpu = time.perf_counter(), time.process_time()
            run = sweep.run_sweep(spec, Path(tmp) / str(runs), figures=False).description["run"]
            cores = (time.process_time() - cpu) / (time.perf_counter() - wall)
            return {"rate": run["points"] / run["seconds"], "compile": run["compile_seconds"],
                    "cores": cores}  # fmt: skip

        warm = once()  # compilation, caches
        print(json.dumps({"devices": len(jax.local_devices()), "points": spec.total,
                          "compile_seconds": warm["compile"]}), flush=True)  # fmt: skip
        for line in sys.stdin:
            if line.strip() == "run":
                print(json.dumps(once()), flush=True)


class _Worker:
    """A warm subprocess with ``devices`` forced CPU devices, for one comparison."""

    def __init__(self, devices: int, variant: str, args: argparse.Namespace) -> None:
        flags = f"--xla_force_host_platform_device_count={devices}"
        env = dict(os.environ, XLA_FLAGS=flags, JAX_PLATFORMS="cpu")
        chunk = args.chunk // VARIANTS[variant] if devices == 1 else args.chunk
        command = [sys.executable, __file__, "--worker", "--side", str(args.side),
                   "--chunk", str(chunk)]  # fmt: skip
        self.name = f"{devices} device(s), {variant}"
        self.chunk = chunk
        # --pin: as many cores as devices (JAX sizes its thread pool from the affinity), so
        # that each device runs on one core, as on a machine with one core per device
        cores = set(range(devices)) if args.pin else None
        self.proc = subprocess.Popen(command, env=env, text=True, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE,
                                     preexec_fn=(lambda: os.sched_setaffinity(0, cores))
                                     if cores else None)  # fmt: skip
        self.ready = self._read()
        if self.ready["devices"] != devices:
            raise RuntimeError(f"{self.name}: the worker saw {self.ready['devices']} devices")

    def _read(self) -> dict:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"worker ({self.name}) failed (exit {self.proc.wait()})")
        return json.loads(line)

    def run(self) -> tuple[float, float]:
        """One sweep: its points/s and the cores it used (process CPU time / wall time)."""
        assert self.proc.stdin is not None
        self.proc.stdin.write("run\n")
        self.proc.stdin.flush()
        report = self._read()
        return float(report["rate"]), float(report["cores"])

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait()


def _quartiles(values: list[float]) -> tuple[float, float, float]:
    q = statistics.quantiles(values, n=4) if len(values) > 1 else [values[0]] * 3
    return q[0], statistics.median(values), q[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--side", type=int, default=512, help="grid points per axis")
    parser.add_argument("--chunk", type=int, default=8192, help="points per chunk")
    parser.add_argument("--pairs", type=int, default=15, help="1-device/2-device run pairs")
    parser.add_argument(
        "--compare", nargs="+", choices=list(VARIANTS), default=list(VARIANTS), dest="variants"
    )
    parser.add_argument("--json", type=Path, default=HERE / "sweep_devices.json")
    parser.add_argument("--quick", action="store_true", help="128 x 128 points, 3 pairs")
    parser.add_argument(
        "--pin",
        action="store_true",
        help="pin the 1-device worker to one core and the 2-device one to two (one core each)",
    )
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        _worker(args.side, args.chunk)
        return
    if args.quick:
        args.side, args.chunk, args.pairs = 128, 4096, 3
    load_before = os.getloadavg()
    started = time.perf_counter()
    results: dict[str, dict] = {}
    points = None
    for variant in args.variants:
        workers = {d: _Worker(d, variant, args) for d in (1, 2)}
        rates: dict[int, list[float]] = {1: [], 2: []}
        cores: dict[int, list[float]] = {1: [], 2: []}
        for k in range(args.pairs):
            order = (1, 2) if k % 2 == 0 else (2, 1)  # neither always runs first
            for d in order:
                rate, used = workers[d].run()
                rates[d].append(rate)
                cores[d].append(used)
        for w in workers.values():
            w.close()
        points = workers[1].ready["points"]
        ratios = [b / a for a, b in zip(rates[1], rates[2], strict=True)]
        one, two = statistics.median(rates[1]), statistics.median(rates[2])
        results[variant] = {
            "points_per_second": {"1": one, "2": two},
            "ratio_of_medians": two / one,
            "paired_ratio_quartiles": _quartiles(ratios),
            "chunk": {str(d): workers[d].chunk for d in (1, 2)},
            "cores_used": {str(d): statistics.median(cores[d]) for d in (1, 2)},
            "compile_seconds": {str(d): workers[d].ready["compile_seconds"] for d in (1, 2)},
            "rates": {str(d): rates[d] for d in (1, 2)},
        }
    load_after = os.getloadavg()
    print(f"vswim sweep throughput, {points} points of configs/sweeps/paper_map.toml, "
          f"{args.pairs} pairs of runs per comparison")  # fmt: skip
    print(f"cores: {os.cpu_count()}; load average (1 min) before {load_before[0]:.2f}, after "
          f"{load_after[0]:.2f}; pinned one core per device: {args.pin}")  # fmt: skip
    for variant, r in results.items():
        one, two = r["points_per_second"]["1"], r["points_per_second"]["2"]
        lo, mid, hi = r["paired_ratio_quartiles"]
        used = r["cores_used"]
        chunks = r["chunk"]
        print(f"  {variant} (chunks {chunks['1']} and {chunks['2']}): 1 device {one:,.0f} "
              f"points/s, 2 devices {two:,.0f} "
              f"points/s (medians); ratio {two / one:.2f}; paired ratios: median {mid:.2f}, "
              f"quartiles {lo:.2f} .. {hi:.2f}; cores used (CPU time / wall) "
              f"{used['1']:.2f} and {used['2']:.2f}")  # fmt: skip
    payload = {
        "benchmark": "vswim sweep, 1 vs 2 forced CPU devices",
        "config": str(CONFIG.relative_to(HERE.parent)),
        "points": points,
        "chunk": args.chunk,
        "pairs": args.pairs,
        "pinned_one_core_per_device": args.pin,
        "machine": {
            "cores": os.cpu_count(),
            "processor": platform.processor() or None,
            "load_average_before": load_before,
            "load_average_after": load_after,
        },
        "wall_seconds": time.perf_counter() - started,
        "variants": results,
    }
    args.json.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
