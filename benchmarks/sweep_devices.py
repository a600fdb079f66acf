"""Throughput of ``vswim sweep`` on one forced CPU device against two, measured in one run.

    python benchmarks/sweep_devices.py [--side N] [--chunk C] [--repeats R] [--rounds K]
                                       [--json PATH] [--quick]

The sweep is configs/sweeps/paper_map.toml (the paper model at eps = delta = 1e-3, 16 samples
per period) on an N x N grid (default 512 x 512 = 262144 points in chunks of 16384). XLA reads
``--xla_force_host_platform_device_count`` once, at start-up, so every device count runs in its
own subprocess; the subprocesses alternate (1, 2, 1, 2, ...) for ``--rounds`` rounds so that load
from other users of the machine hits both alike. Each subprocess runs the whole sweep
(:func:`vswim.sweep.run_sweep`, figures off) ``repeats + 1`` times and reports the points per
second of the chunk phase of each run after the first (``run.seconds`` of sweep.json: chunks
evaluated under ``jit(vmap)``, sharded over the devices, and written; compilation excluded).

Two XLA settings are measured: ``default`` (XLA's own threading: one device may already spread
a large fused loop over several cores) and ``one-thread-per-device``
(``--xla_cpu_multi_thread_eigen=false``, which also stops XLA splitting a fused loop across
threads, so that n devices are the only source of parallelism). Printed: the median points/s
per device count and variant, the ratio of medians, the median of the per-round ratios, the load
average before and after, and the cores; written to benchmarks/sweep_devices.json (or --json).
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
VARIANTS = {"default": "", "one-thread-per-device": "--xla_cpu_multi_thread_eigen=false"}


def _worker(side: int, chunk: int, repeats: int) -> None:
    """Run in the subprocess: print one JSON line with the points/s of each repeat."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from vswim import sweep

    doc = tomllib.loads(CONFIG.read_text())
    doc["sweep"]["chunk"] = chunk
    for axis in ("Phi", "rho"):
        doc["sweep"]["axes"][axis]["num"] = side
    spec = sweep.parse_sweep(doc, str(CONFIG))
    rates, compile_s = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats + 1):
            result = sweep.run_sweep(spec, Path(tmp) / str(r), figures=False)
            run = result.description["run"]
            compile_s.append(run["compile_seconds"])
            if r > 0:  # the first run warms up (compilation cache, page cache)
                rates.append(run["points"] / run["seconds"])
    print(json.dumps({"devices": len(jax.local_devices()), "points": spec.total,
                      "rates": rates, "compile_seconds": compile_s[0]}))  # fmt: skip


def _run_worker(devices: int, variant: str, args: argparse.Namespace) -> dict:
    flags = f"--xla_force_host_platform_device_count={devices} {VARIANTS[variant]}".strip()
    env = dict(os.environ, XLA_FLAGS=flags, JAX_PLATFORMS="cpu")
    command = [sys.executable, __file__, "--worker", "--side", str(args.side),
               "--chunk", str(args.chunk), "--repeats", str(args.repeats)]  # fmt: skip
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"worker ({devices} devices, {variant}) failed:\n{done.stderr}")
    report = json.loads(done.stdout.strip().splitlines()[-1])
    if report["devices"] != devices:
        raise RuntimeError(f"asked for {devices} devices, the worker saw {report['devices']}")
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--side", type=int, default=512, help="grid points per axis")
    parser.add_argument("--chunk", type=int, default=16384, help="points per chunk")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per subprocess")
    parser.add_argument("--rounds", type=int, default=3, help="alternations of 1 and 2 devices")
    parser.add_argument("--variants", nargs="+", choices=sorted(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--json", type=Path, default=HERE / "sweep_devices.json")
    parser.add_argument("--quick", action="store_true", help="128 x 128 points, 2 repeats, 1 round")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        _worker(args.side, args.chunk, args.repeats)
        return
    if args.quick:
        args.side, args.chunk, args.repeats, args.rounds = 128, 4096, 2, 1
    load_before = os.getloadavg()
    started = time.perf_counter()
    rates: dict[str, dict[int, list[float]]] = {v: {1: [], 2: []} for v in args.variants}
    paired: dict[str, list[float]] = {v: [] for v in args.variants}
    points = compile_seconds = None
    for _ in range(args.rounds):
        for variant in args.variants:
            medians = {}
            for devices in (1, 2):
                report = _run_worker(devices, variant, args)
                rates[variant][devices] += report["rates"]
                medians[devices] = statistics.median(report["rates"])
                points, compile_seconds = report["points"], report["compile_seconds"]
            paired[variant].append(medians[2] / medians[1])
    load_after = os.getloadavg()
    results = {}
    print(f"vswim sweep throughput, {points} points of configs/sweeps/paper_map.toml "
          f"(chunks of {args.chunk}), {args.rounds} round(s) x {args.repeats} repeats")  # fmt: skip
    print(f"cores: {os.cpu_count()}; load average before {load_before[0]:.2f}, after "
          f"{load_after[0]:.2f} (1 min)")  # fmt: skip
    for variant in args.variants:
        one, two = (statistics.median(rates[variant][d]) for d in (1, 2))
        results[variant] = {
            "points_per_second": {"1": one, "2": two},
            "all_rates": {str(d): rates[variant][d] for d in (1, 2)},
            "ratio_of_medians": two / one,
            "median_of_round_ratios": statistics.median(paired[variant]),
            "round_ratios": paired[variant],
        }
        print(f"  {variant:>22}: 1 device {one:12,.0f} points/s, 2 devices {two:12,.0f} "
              f"points/s, ratio {two / one:.2f} (per round: "
              f"{', '.join(f'{r:.2f}' for r in paired[variant])})")  # fmt: skip
    payload = {
        "benchmark": "vswim sweep, 1 vs 2 forced CPU devices",
        "config": str(CONFIG.relative_to(HERE.parent)),
        "points": points,
        "chunk": args.chunk,
        "repeats": args.repeats,
        "rounds": args.rounds,
        "compile_seconds": compile_seconds,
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
