"""Compile time against the size of the robot: a linear chain of n spheres, forward and gradient.

    .venv/bin/python benchmarks/compile.py [--spheres 3 6 10 16 32 50] [--models rpy wall]
        [--src /tmp/old/src] [--timeout 300] [--json PATH] [--plot PATH]

Each case runs in a fresh subprocess with no compilation cache: a :class:`vswim.LinearRobot` of
n equal spheres and arms (``delta = 0.01``), a stroke of K = 2 modes (``eps = 0.1``, fixed
random coefficients), N = 64 samples. It times ``jax.jit(f).lower(x)`` (tracing) and
``.compile()`` (XLA) for the drift ``f`` and for its gradient with respect to the stroke
coefficients and the radii, counts the instructions of the optimised HLO of each, and times one
compiled call of each (median of 20). ``--src DIR`` runs every case a second time with ``DIR``
(another revision's ``src/``) first on ``PYTHONPATH``, labelled ``before``, the cases of the two
trees taken in turns so that the machine's load hits them alike. A case that runs past
``--timeout`` seconds is reported as such. Prints one table per model and the ratios to the
3-sphere chain; ``--plot`` draws compile time against n.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent

CHILD = textwrap.dedent(
    """
    import json, statistics, sys, time
    import jax
    jax.config.update("jax_enable_x64", True)
    import numpy as np
    import vswim

    n, hydro, modes, samples = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    rng = np.random.default_rng(0)
    cos, sin = (0.3 * rng.standard_normal((n - 1, modes)) for _ in range(2))
    robot = vswim.LinearRobot(0.01, radii=np.ones(n))
    model = vswim.hydro.get(hydro)

    def drift(x):
        stroke_cos, stroke_sin, radii = x
        r = vswim.LinearRobot(0.01, radii=radii)
        return vswim.simulate(r, vswim.FourierStroke(stroke_cos, stroke_sin), eps=0.1,
                              hydro=model, samples=samples).drift

    x = (jax.numpy.asarray(cos), jax.numpy.asarray(sin), jax.numpy.ones(n))
    out = {}
    for name, f in (("forward", drift), ("gradient", jax.grad(drift))):
        t0 = time.perf_counter()
        lowered = jax.jit(f).lower(x)
        t1 = time.perf_counter()
        compiled = lowered.compile()
        t2 = time.perf_counter()
        hlo = compiled.as_text()
        ops = sum(1 for line in hlo.splitlines() if " = " in line)
        jax.block_until_ready(compiled(x))
        runs = []
        for _ in range(20):
            s = time.perf_counter()
            jax.block_until_ready(compiled(x))
            runs.append(time.perf_counter() - s)
        out[name] = {"trace_s": t1 - t0, "compile_s": t2 - t1, "hlo_ops": ops,
                     "run_ms": 1e3 * statistics.median(runs)}
    print(json.dumps(out))
    """
)


def _env(src: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "XLA_"))}
    env.pop("VSWIM_JAX_CACHE", None)
    if src is not None:
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def measure_case(
    n: int, hydro: str, src: str | None, timeout: float, modes: int = 2, samples: int = 64
) -> dict[str, Any]:
    """One case in a fresh process: ``{"forward": {...}, "gradient": {...}}`` or
    ``{"timeout": seconds}`` / ``{"error": text}``."""
    argv = [sys.executable, "-c", CHILD, str(n), hydro, str(modes), str(samples)]
    try:
        proc = subprocess.run(
            argv, env=_env(src), cwd=ROOT, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return {"timeout": timeout}
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _cell(case: dict[str, Any], part: str, key: str, fmt: str) -> str:
    if "timeout" in case:
        return f"> {case['timeout']:.0f} s"
    if "error" in case:
        return "error"
    return format(case[part][key], fmt)


def _total(case: dict[str, Any]) -> float | None:
    if "forward" not in case:
        return None
    return sum(case[p]["trace_s"] + case[p]["compile_s"] for p in ("forward", "gradient"))


def table(results: dict[str, dict[str, dict[int, dict[str, Any]]]], spheres: list[int]) -> str:
    """One markdown table per model: rows the trees and quantities, columns the sizes."""
    lines = []
    for hydro, trees in results.items():
        lines += [f"### `{hydro}`", "", "| | " + " | ".join(str(n) for n in spheres) + " |",
                  "| --- |" + " --- |" * len(spheres)]  # fmt: skip
        for tree, cases in trees.items():
            rows = (
                ("forward trace + compile (s)", None, None),
                ("gradient trace + compile (s)", None, None),
                ("forward HLO instructions", "forward", "hlo_ops"),
                ("gradient HLO instructions", "gradient", "hlo_ops"),
                ("forward run (ms)", "forward", "run_ms"),
                ("gradient run (ms)", "gradient", "run_ms"),
            )
            for label, part, key in rows:
                cells = []
                for n in spheres:
                    case = cases.get(n, {"error": "not run"})
                    if part is None:
                        which = "forward" if label.startswith("forward") else "gradient"
                        if which in case:
                            c = case[which]
                            cells.append(f"{c['trace_s'] + c['compile_s']:.2f}")
                        else:
                            cells.append(_cell(case, "", "", ""))
                    else:
                        cells.append(_cell(case, part, key, ".0f" if key == "hlo_ops" else ".3g"))
                lines.append(f"| {tree}: {label} | " + " | ".join(cells) + " |")
            base = _total(cases.get(spheres[0], {}))
            if base:
                ratios = []
                for n in spheres:
                    t = _total(cases.get(n, {}))
                    ratios.append(f"{t / base:.2f}x" if t else _cell(cases.get(n, {}), "", "", ""))
                lines.append(
                    f"| {tree}: forward + gradient, ratio to {spheres[0]} spheres | "
                    + " | ".join(ratios) + " |"
                )  # fmt: skip
        lines.append("")
    return "\n".join(lines)


def plot(results: dict[str, Any], spheres: list[int], path: Path) -> None:
    """Forward + gradient compile time against the number of spheres, per model and tree."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    series = 0
    for hydro, trees in results.items():
        for tree, cases in trees.items():
            xs = [n for n in spheres if _total(cases.get(n, {}))]
            ys = [_total(cases[n]) for n in xs]
            style = "-o" if tree == "after" else "--s"
            ax.plot(xs, ys, style, label=f"{hydro}, {tree}")
            timeouts = [n for n in spheres if "timeout" in cases.get(n, {})]
            if timeouts:  # each series' markers a little apart, so that none hides another
                limit = cases[timeouts[0]]["timeout"] * 1.12**series
                ax.plot(timeouts, [limit] * len(timeouts), "x", color=ax.lines[-1].get_color())
                series += 1
    ax.set_xlabel("spheres in the chain $n$")
    ax.set_ylabel("trace + compile, forward + gradient (s)")
    ax.set_yscale("log")
    ax.set_title("Compile time of a linear chain (K = 2, N = 64; x: past the time limit)")
    ax.legend()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> None:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spheres", type=int, nargs="+", default=[3, 6, 10, 16, 32, 50])
    parser.add_argument("--models", nargs="+", default=["rpy", "wall"])
    parser.add_argument("--src", help="another source tree, measured as 'before'")
    parser.add_argument("--timeout", type=float, default=300.0)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args(argv)
    trees: dict[str, str | None] = {"after": None}
    if args.src:
        trees = {"before": args.src, "after": None}
    results: dict[str, dict[str, dict[int, dict[str, Any]]]] = {
        hydro: {tree: {} for tree in trees} for hydro in args.models
    }
    for hydro in args.models:
        for n in args.spheres:
            for tree, src in trees.items():
                case = measure_case(n, hydro, src, args.timeout)
                results[hydro][tree][n] = case
                print(f"{hydro:>5} n = {n:>3} {tree:>6}: {json.dumps(case)}", flush=True)
    print()
    print(table(results, args.spheres))
    if args.json:
        machine = {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                   "load": os.getloadavg()}  # fmt: skip
        args.json.write_text(json.dumps({"machine": machine, "results": results}, indent=1))
    if args.plot:
        plot(results, args.spheres, args.plot)


if __name__ == "__main__":
    main()
