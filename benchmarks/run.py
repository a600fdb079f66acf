"""vswim performance benchmarks against the natural alternatives and the compiled limit.

    make bench                       # installs the bench extra, then runs this script
    python benchmarks/run.py [--quick] [--json PATH]

Every figure is a ratio measured in this run. Each timing warms up first, blocks on JAX's
results (``block_until_ready``), and repeats; competitors are timed round-robin (one repeat of
each in turn) so that load on a shared machine hits them alike. Tables show medians with the
spread (min-max of the per-repeat ratio, or of the time). Sections:

1. forward throughput (samples/s = B N / time) of ``jax.jit(jax.vmap(simulate))`` for the
   V-robot under ``paper`` and ``rpy`` against the NumPy and numba baselines (benchmarks/
   baselines.py), after checking that they agree with vswim.simulate to 1e-11 relative;
2. the cost of ``jax.grad`` of the drift (w.r.t. the stroke coefficients, Phi and rho, vmapped)
   relative to the forward evaluation of the drift;
3. time to optimum: vswim from a cold start in a fresh process (compilation included) against
   SciPy's L-BFGS-B with finite differences on the NumPy baseline (benchmarks/problems.py);
4. scaling with N, K and B (ns per sample) and the compile time (first call minus steady call);
5. where vswim's forward time goes (synthesis, the V-robot's closed-form solve against the
   general 6 x 6 solve, the rest of simulate).

Results are written to benchmarks/results.json (or --json PATH) with the machine they ran on.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import baselines  # noqa: E402
import problems  # noqa: E402

import vswim  # noqa: E402
from vswim.balance import instantaneous_general  # noqa: E402
from vswim.robots.v import mirror_instantaneous  # noqa: E402
from vswim.stroke import synthesise  # noqa: E402

CHECK_RTOL = 1e-11  # the drift is a ~1e-3 fraction of the velocities it averages


# --- timing -------------------------------------------------------------------------------


def _block(out):
    return jax.block_until_ready(out)


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "min": float(v.min()), "max": float(v.max()),
            "q1": float(q1), "q3": float(q3), "repeats": len(v)}  # fmt: skip


def time_round_robin(fns: dict, repeats: int, min_time: float) -> dict:
    """Seconds per call of each ``fns[name]()``, timed in turn ``repeats`` times.

    Returns ``{name: stats}`` plus ``{"per_repeat": {name: [seconds, ...]}}`` for ratios.
    Each function is warmed up twice (compilation excluded) and called ``loops`` times per
    repeat, enough to last ``min_time``.
    """
    loops = {}
    for name, fn in fns.items():
        _block(fn())
        t0 = time.perf_counter()
        _block(fn())
        once = time.perf_counter() - t0
        loops[name] = max(1, math.ceil(min_time / max(once, 1e-7)))
    per_repeat = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            n = loops[name]
            t0 = time.perf_counter()
            for _ in range(n):
                out = fn()
            _block(out)
            per_repeat[name].append((time.perf_counter() - t0) / n)
    result = {name: _stats(ts) for name, ts in per_repeat.items()}
    result["per_repeat"] = per_repeat
    return result


def ratio_stats(times: dict, slow: str, fast: str) -> dict:
    """``time[slow] / time[fast]`` repeat by repeat (timed side by side): median and spread."""
    r = np.asarray(times["per_repeat"][slow]) / np.asarray(times["per_repeat"][fast])
    return _stats(r)


# --- inputs ---------------------------------------------------------------------------------


def batch_inputs(batch: int, modes: int, seed: int = 0) -> dict:
    """``batch`` feasible V-robots and strokes (NumPy arrays), drawn at random."""
    rng = np.random.default_rng(seed)
    scale = 0.6 / np.sqrt(np.arange(1, modes + 1))  # decaying spectrum
    return {
        "Phi": rng.uniform(0.8, 2.0, batch),
        "rho": rng.uniform(0.2, 1.5, batch),
        "delta": rng.uniform(0.01, 0.05, batch),
        "eps": rng.uniform(0.05, 0.2, batch),
        "cos": rng.normal(size=(batch, 2, modes)) * scale,
        "sin": rng.normal(size=(batch, 2, modes)) * scale,
    }


ARGS = ("Phi", "rho", "delta", "eps", "cos", "sin")


def _one(hydro: str, samples: int, Phi, rho, delta, eps, cos, sin):
    res = vswim.simulate(vswim.VRobot(Phi, rho, delta), vswim.FourierStroke(cos, sin),
                         eps=eps, hydro=hydro, samples=samples)  # fmt: skip
    return res.drift, res.power


def vswim_batched(hydro: str, samples: int):
    """``jax.jit(jax.vmap(simulate))`` returning (drift, power), each ``(B,)``."""
    return jax.jit(jax.vmap(lambda *a: _one(hydro, samples, *a)))


def check_agreement(hydro: str, samples: int, inputs: dict) -> dict:
    """Max relative difference of the baselines from vswim.simulate; raises above CHECK_RTOL."""
    ref_d, ref_p = (np.asarray(x) for x in vswim_batched(hydro, samples)(*_jax(inputs)))
    out = {}
    impls = {"numpy": lambda: baselines.simulate_numpy(*_np(inputs), hydro=hydro, samples=samples)}
    if hydro == "paper" and baselines.numba_available:
        impls["numba"] = lambda: baselines.simulate_numba(*_np(inputs), samples=samples)
    for name, fn in impls.items():
        d, p = fn()
        err = max(np.max(np.abs(d / ref_d - 1)), np.max(np.abs(p / ref_p - 1)))
        if not err <= CHECK_RTOL:
            raise AssertionError(f"{name} baseline differs from vswim.simulate ({hydro}): {err}")
        out[name] = float(err)
    return out


def _np(inputs):
    return tuple(inputs[k] for k in ARGS)


def _jax(inputs):
    return tuple(jnp.asarray(inputs[k]) for k in ARGS)


# --- sections -------------------------------------------------------------------------------


def forward(cfg) -> list[dict]:
    rows = []
    samples = 64
    for hydro in ("paper", "rpy"):
        check = check_agreement(hydro, samples, batch_inputs(8, 3, seed=1))
        for batch in cfg["batches"]:
            inputs = batch_inputs(batch, 1)
            jargs, nargs = _jax(inputs), _np(inputs)
            fn = vswim_batched(hydro, samples)
            fns = {
                "vswim": lambda fn=fn, a=jargs: fn(*a),
                "numpy": lambda a=nargs, h=hydro: baselines.simulate_numpy(*a, hydro=h,
                                                                          samples=samples),
            }  # fmt: skip
            if hydro == "paper" and baselines.numba_available:
                fns["numba"] = lambda a=nargs: baselines.simulate_numba(*a, samples=samples)
            times = time_round_robin(fns, cfg["repeats"], cfg["min_time"])
            row = {"hydro": hydro, "B": batch, "N": samples, "K": 1, "check_rel_err": check}
            for name in fns:
                row[f"{name}_s"] = times[name]
                row[f"{name}_samples_per_s"] = batch * samples / times[name]["median"]
            row["speedup_vs_numpy"] = ratio_stats(times, "numpy", "vswim")
            if "numba" in fns:
                row["fraction_of_numba"] = ratio_stats(times, "numba", "vswim")
            rows.append(row)
            _print_forward(row)
    return rows


def gradient(cfg) -> list[dict]:
    rows = []
    samples = 64
    for hydro in cfg["grad_hydro"]:
        for batch in cfg["grad_batches"]:
            inputs = batch_inputs(batch, 1)
            jargs = _jax(inputs)

            def drift(*a, hydro=hydro):
                return _one(hydro, samples, *a)[0]

            fwd = jax.jit(jax.vmap(drift))
            grad = jax.jit(jax.vmap(jax.grad(drift, argnums=(0, 1, 4, 5))))
            times = time_round_robin(
                {"forward": lambda f=fwd, a=jargs: f(*a),
                 "gradient": lambda g=grad, a=jargs: g(*a)},
                cfg["repeats"], cfg["min_time"],
            )  # fmt: skip
            row = {"hydro": hydro, "B": batch, "N": samples, "K": 1,
                   "forward_s": times["forward"], "gradient_s": times["gradient"],
                   "gradient_over_forward": ratio_stats(times, "gradient", "forward")}  # fmt: skip
            rows.append(row)
            r = row["gradient_over_forward"]
            print(f"  grad/fwd  {hydro:5s} B={batch:5d}: {r['median']:6.2f}x "
                  f"[{r['min']:.2f}-{r['max']:.2f}]  (fwd {_us(times['forward'])}, "
                  f"grad {_us(times['gradient'])})")  # fmt: skip
    return rows


def cold_vswim(name: str, warm: bool, cache: str | None = None) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")}
    env["JAX_ENABLE_X64"] = "1"
    code = f"import sys; sys.path.insert(0, {str(HERE)!r}); import problems; " \
           f"problems.cold_main({name!r}, warm={warm}, cache={cache!r})"  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, check=True)  # fmt: skip
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["process_wall_s"] = time.perf_counter() - t0
    return out


def optimum(cfg) -> list[dict]:
    """Time to optimum: vswim in a fresh process with nothing compiled (``cold``), in a fresh
    process whose compiled programs a previous process left in a disk cache (``disk cache``,
    what ``vswim run`` does by default), and in-process once compiled (``warm``); SciPy."""
    rows = []
    for name in cfg["problems"]:
        runs = {"vswim": [], "vswim_disk_cache": [], "scipy": []}
        for _ in range(cfg["opt_repeats"]):  # alternate: load hits both alike
            runs["vswim"].append(cold_vswim(name, warm=cfg["warm_solve"]))
            with tempfile.TemporaryDirectory() as cache:
                cold_vswim(name, warm=False, cache=cache)  # fills the cache
                runs["vswim_disk_cache"].append(cold_vswim(name, warm=False, cache=cache))
            runs["scipy"].append(problems.solve_scipy(name))
        row = {"problem": name, "rtol": problems.RTOL}
        for side, rs in runs.items():
            row[side] = rs[int(np.argsort([r["wall_s"] for r in rs])[len(rs) // 2])]
            row[side]["wall_s_stats"] = _stats([r["wall_s"] for r in rs])
        scipy_s = np.array([s["wall_s"] for s in runs["scipy"]])
        for side, key in (("vswim", "scipy_over_vswim"),
                          ("vswim_disk_cache", "scipy_over_vswim_disk_cache")):  # fmt: skip
            row[key] = _stats(scipy_s / np.array([v["wall_s"] for v in runs[side]]))
        if cfg["warm_solve"]:
            row["scipy_over_vswim_warm"] = _stats(
                scipy_s / np.array([v["warm_s"] for v in runs["vswim"]]))  # fmt: skip
        rows.append(row)
        v, d, s = row["vswim"], row["vswim_disk_cache"], row["scipy"]
        print(f"  {name:12s} vswim {v['iterations']} it, loss {v['loss']:.12g}: cold "
              f"{v['wall_s']:.2f} s (+ import {v['import_s']:.2f} s), disk cache "
              f"{d['wall_s']:.2f} s, warm {v.get('warm_s', math.nan):.3f} s | scipy "
              f"{s['wall_s']:.2f} s ({s['iterations']} it, {s['function_evaluations']} fev, "
              f"loss {s['loss']:.12g}) | scipy/vswim cold "
              f"{row['scipy_over_vswim']['median']:.2f}x, disk cache "
              f"{row['scipy_over_vswim_disk_cache']['median']:.2f}x"
              + (f", warm {row['scipy_over_vswim_warm']['median']:.0f}x"
                 if cfg["warm_solve"] else ""))  # fmt: skip
    return rows


def scaling(cfg) -> list[dict]:
    rows = []
    hydro = "paper"
    for batch in cfg["scale_B"]:
        for modes in cfg["scale_K"]:
            for samples in cfg["scale_N"]:
                if samples < 2 * modes + 1:
                    continue
                jargs = _jax(batch_inputs(batch, modes))
                fn = vswim_batched(hydro, samples)
                t0 = time.perf_counter()
                _block(fn(*jargs))
                first = time.perf_counter() - t0
                times = time_round_robin({"vswim": lambda f=fn, a=jargs: f(*a)},
                                         cfg["repeats"], cfg["min_time"])  # fmt: skip
                steady = times["vswim"]["median"]
                row = {"hydro": hydro, "B": batch, "K": modes, "N": samples,
                       "steady_s": times["vswim"], "first_call_s": first,
                       "compile_s": first - steady,
                       "ns_per_sample": 1e9 * steady / (batch * samples)}  # fmt: skip
                rows.append(row)
                print(f"  B={batch:5d} K={modes:3d} N={samples:5d}: {row['ns_per_sample']:9.1f} "
                      f"ns/sample  compile {row['compile_s']:.2f} s")
    return rows


def breakdown(cfg) -> list[dict]:
    """Time of the parts of the forward pass, at B = cfg's largest, N = 64: the synthesis, the
    V-robot's closed-form solve, the general 6 x 6 solve it replaces, and simulate itself."""
    rows = []
    batch, samples = cfg["breakdown_B"], 64
    jargs = _jax(batch_inputs(batch, 1))
    for hydro in cfg["breakdown_hydro"]:

        def parts(Phi, rho, delta, eps, cos, sin, solve, hydro=hydro):
            robot = vswim.VRobot(Phi, rho, delta)
            shape = synthesise(robot.reference_shape(), vswim.FourierStroke(cos, sin), eps, samples)
            if solve is None:
                return jnp.sum(shape.q) + jnp.sum(shape.q_rate)
            inst = jax.vmap(lambda q, dq: solve(robot, q, dq, hydro))(shape.q, shape.q_rate)
            return jnp.mean(inst.body_velocity[:, 0]) + jnp.mean(inst.power)

        fns = {}
        solvers = {"synthesis": None, "synthesis + closed-form solve": mirror_instantaneous,
                   "synthesis + general 6x6 solve": instantaneous_general}  # fmt: skip
        for name, solve in solvers.items():
            f = jax.jit(jax.vmap(lambda *a, s=solve: parts(*a, solve=s)))
            fns[name] = lambda f=f: f(*jargs)
        full = vswim_batched(hydro, samples)
        fns["simulate (drift, power)"] = lambda f=full: f(*jargs)
        every = jax.jit(jax.vmap(lambda *a, h=hydro: jax.tree_util.tree_map(
            jnp.sum, vswim.simulate(vswim.VRobot(*a[:3]), vswim.FourierStroke(*a[4:]),
                                    eps=a[3], hydro=h, samples=samples))))  # fmt: skip
        fns["simulate (every field)"] = lambda f=every: f(*jargs)
        times = time_round_robin(fns, cfg["repeats"], cfg["min_time"])
        ref = times["simulate (drift, power)"]["median"]
        for name in fns:
            t = times[name]["median"]
            rows.append({"hydro": hydro, "B": batch, "N": samples, "part": name,
                         "time_s": times[name], "fraction_of_simulate": t / ref})  # fmt: skip
            print(f"  {hydro:5s} {name:30s} {_us(times[name]):>14s}  {t / ref:6.1%} of simulate")
    return rows


# --- report ---------------------------------------------------------------------------------


def _us(stats) -> str:
    return f"{1e6 * stats['median']:.1f} us"


def _print_forward(row):
    line = f"  {row['hydro']:5s} B={row['B']:5d} N={row['N']}: vswim " \
           f"{row['vswim_samples_per_s'] / 1e6:8.3f} M/s  numpy " \
           f"{row['numpy_samples_per_s'] / 1e6:8.3f} M/s"  # fmt: skip
    if "numba_samples_per_s" in row:
        line += f"  numba {row['numba_samples_per_s'] / 1e6:8.3f} M/s"
    s = row["speedup_vs_numpy"]
    line += f"  vswim/numpy {s['median']:6.2f}x [{s['min']:.2f}-{s['max']:.2f}]"
    if "fraction_of_numba" in row:
        f = row["fraction_of_numba"]
        line += f"  vswim/numba {f['median']:5.3f}x [{f['min']:.3f}-{f['max']:.3f}]"
    print(line)


def machine() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {"python": platform.python_version()}
    for mod in ("jax", "jaxlib", "numpy", "scipy", "numba", "optax", "vswim"):
        try:
            versions[mod] = __import__(mod).__version__
        except ImportError:
            versions[mod] = None
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "jax_devices": [str(d) for d in jax.devices()], "versions": versions,
            "load_average_start": list(os.getloadavg())}  # fmt: skip


def targets(results) -> dict:
    big = [r for r in results["forward"] if r["B"] >= 1024]
    out = {}
    numba_rows = [r["fraction_of_numba"]["median"] for r in big if "fraction_of_numba" in r]
    if numba_rows:
        out["forward >= 0.5x numba at B >= 1024"] = {"worst": min(numba_rows),
                                                      "met": min(numba_rows) >= 0.5}  # fmt: skip
    numpy_rows = [r["speedup_vs_numpy"]["median"] for r in big]
    if numpy_rows:
        out[">= 5x numpy at B >= 1024"] = {"worst": min(numpy_rows), "met": min(numpy_rows) >= 5}
    grads = [r["gradient_over_forward"]["median"] for r in results["gradient"]]
    if grads:
        out["gradient <= 4x forward"] = {"worst": max(grads), "met": max(grads) <= 4}
    eff = [r for r in results["optimum"] if r["problem"] == "efficiency8"]
    if eff:
        x = eff[0]["scipy_over_vswim"]["median"]
        out[">= 20x scipy, 8-mode problem, cold"] = {"worst": x, "met": x >= 20}
        x = eff[0]["scipy_over_vswim_disk_cache"]["median"]
        out["(>= 20x scipy, 8-mode, disk cache)"] = {"worst": x, "met": x >= 20}
    return out


def _cell(stats: dict, fmt: str = ".2f") -> str:
    return f"{stats['median']:{fmt}} [{stats['min']:{fmt}}-{stats['max']:{fmt}}]"


def markdown(results: dict) -> str:
    """The README's table: every ratio as median [min-max] over the repeats."""
    m = results["machine"]
    lines = [
        f"Measured with `{results['command']}` on {m['cpu']} ({m['cores']} cores, load "
        f"{m['load_average_start'][0]:.2f} at start), jax {m['versions']['jax']}, numba "
        f"{m['versions']['numba']}, scipy {m['versions']['scipy']}; median [min-max] of "
        f"{results['settings']['repeats']} round-robin repeats.",
        "",
        "| measurement | vswim | baseline | ratio | target |",
        "|---|---|---|---|---|",
    ]
    for r in results["forward"]:
        if r["B"] < 1024:
            continue
        size = f"B={r['B']}, N={r['N']}"
        vs = f"{r['vswim_samples_per_s'] / 1e6:.1f} M samples/s"
        lines.append(f"| forward `{r['hydro']}`, {size} | {vs} | NumPy "
                     f"{r['numpy_samples_per_s'] / 1e6:.2f} M/s | "
                     f"{_cell(r['speedup_vs_numpy'], '.0f')}x | >= 5x |")  # fmt: skip
        if "fraction_of_numba" in r:
            lines.append(f"| forward `{r['hydro']}`, {size} | {vs} | numba closed form "
                         f"{r['numba_samples_per_s'] / 1e6:.1f} M/s | "
                         f"{_cell(r['fraction_of_numba'])}x | >= 0.5x |")  # fmt: skip
    for r in results["gradient"]:
        lines.append(f"| gradient / forward, `{r['hydro']}`, B={r['B']} | "
                     f"{1e3 * r['gradient_s']['median']:.3g} ms | "
                     f"{1e3 * r['forward_s']['median']:.3g} ms | "
                     f"{_cell(r['gradient_over_forward'])}x | <= 4x |")  # fmt: skip
    for r in results["optimum"]:
        v, d, s = r["vswim"], r["vswim_disk_cache"], r["scipy"]
        lines.append(f"| time to optimum `{r['problem']}`, cold (compile included) | "
                     f"{v['wall_s']:.2f} s | SciPy L-BFGS-B + FD {s['wall_s']:.2f} s | "
                     f"{_cell(r['scipy_over_vswim'])}x | >= 20x (8-mode) |")  # fmt: skip
        lines.append(f"| time to optimum `{r['problem']}`, compiled programs on disk | "
                     f"{d['wall_s']:.2f} s | {s['wall_s']:.2f} s | "
                     f"{_cell(r['scipy_over_vswim_disk_cache'])}x | |")  # fmt: skip
        if "scipy_over_vswim_warm" in r:
            lines.append(f"| time to optimum `{r['problem']}`, in-process, compiled | "
                         f"{v['warm_s']:.3f} s | {s['wall_s']:.2f} s | "
                         f"{_cell(r['scipy_over_vswim_warm'], '.0f')}x | |")  # fmt: skip
    per_sample = [r["ns_per_sample"] for r in results["scaling"] if r["B"] >= 64]
    if per_sample:
        lines.append(f"| forward cost per sample over N, K, B (B >= 64) | "
                     f"{min(per_sample):.0f}-{max(per_sample):.0f} ns | | | flat |")  # fmt: skip
        compile_s = [r["compile_s"] for r in results["scaling"]]
        lines.append(f"| compile time of a batched simulate | {min(compile_s):.2f}-"
                     f"{max(compile_s):.2f} s | | | |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="reduced run (smoke test)")
    parser.add_argument("--json", type=Path, default=HERE / "results.json", help="output file")
    parser.add_argument("--repeats", type=int, help="override the number of repeats")
    parser.add_argument("--skip", nargs="*", default=[], help="sections to leave out",
                        choices=["forward", "gradient", "optimum", "scaling", "breakdown"])
    args = parser.parse_args(argv)
    if args.quick:
        cfg = dict(batches=[1, 64], grad_batches=[64], grad_hydro=["paper"], repeats=3,
                   min_time=0.005, opt_repeats=1, problems=["phase"], warm_solve=False,
                   scale_N=[16, 64], scale_K=[1], scale_B=[64], breakdown_B=64,
                   breakdown_hydro=["paper"])  # fmt: skip
    else:
        cfg = dict(batches=[1, 64, 1024, 4096], grad_batches=[1, 64, 1024],
                   grad_hydro=["paper", "rpy"], repeats=9, min_time=0.05, opt_repeats=3,
                   problems=list(problems.PROBLEMS), warm_solve=True,
                   scale_N=[16, 64, 256, 1024], scale_K=[1, 4, 16], scale_B=[1, 64, 1024],
                   breakdown_B=1024, breakdown_hydro=["paper", "rpy"])  # fmt: skip
    if args.repeats:
        cfg["repeats"] = cfg["opt_repeats"] = args.repeats
    results = {"machine": machine(), "mode": "quick" if args.quick else "full", "settings": cfg,
               "command": " ".join(["python", "benchmarks/run.py", *(argv or sys.argv[1:])])}
    if not baselines.numba_available:
        print("numba is not installed (pip install -e '.[bench]'): no compiled-limit column")
    t0 = time.perf_counter()
    m = results["machine"]
    print(f"vswim benchmarks ({results['mode']}) on {m['cpu']}, {m['cores']} cores, "
          f"jax {m['versions']['jax']}")
    sections = {"forward": forward, "gradient": gradient, "optimum": optimum,
                "scaling": scaling, "breakdown": breakdown}  # fmt: skip
    for name, fn in sections.items():
        if name in args.skip:
            results[name] = []
            continue
        print(f"\n[{name}]")
        results[name] = fn(cfg)
    results["targets"] = targets(results)
    results["machine"]["load_average_end"] = list(os.getloadavg())
    results["total_s"] = time.perf_counter() - t0
    print("\n[targets]")
    for name, t in results["targets"].items():
        print(f"  {name:40s} {t['worst']:8.3f}  {'met' if t['met'] else 'MISSED'}")
    for rows in (results[k] for k in sections):
        for row in rows:
            for v in row.values():
                if isinstance(v, dict):
                    v.pop("per_repeat", None)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=1) + "\n")
    table = markdown(results)
    args.json.with_suffix(".md").write_text(table)
    print(f"\n{table}\nwrote {args.json} and {args.json.with_suffix('.md')} in "
          f"{results['total_s']:.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
