"""vswim performance benchmarks against the natural alternatives and the compiled limit.

    make bench                       # installs the bench extra, then runs this script
    python benchmarks/run.py [--quick] [--json PATH]

Every figure is a ratio measured in this run. Each timing warms up first, blocks on JAX's
results (``block_until_ready``), and repeats; competitors are timed round-robin (one repeat of
each in turn) so that load on a shared machine hits them alike. Tables show medians with the
spread (min-max of the per-repeat ratio, or of the time). Sections:

1. forward throughput (samples/s = B N / time) of ``jax.jit(jax.vmap(simulate(...).drift))``
   for the V-robot under ``paper`` and ``rpy``, K = 1 and 4 modes, N = 64 and 128 samples,
   against the NumPy baseline and the compiled limit, the faster of the C loop and the numba
   loop (benchmarks/baselines.py), after checking that every baseline agrees with
   vswim.simulate to 1e-12 relative (the power; the drift relative to the velocities it
   averages, see check_agreement); without a C compiler the limit is numba's, and the run says
   so;
2. the cost of ``jax.grad`` of the drift (w.r.t. the stroke coefficients, Phi and rho, vmapped)
   relative to the forward evaluation of the drift, for the same K and N;
3. time to optimum: vswim from a cold start in a fresh process (compilation included) against
   SciPy's L-BFGS-B with finite differences on the NumPy baseline (benchmarks/problems.py);
4. scaling with N, K and B (ns per sample) and the compile time (first call minus steady call);
5. where vswim's forward time goes (synthesis, the V-robot's closed-form solve against the
   general 6 x 6 solve, the rest of simulate);
6. the compiled program of the batched forward drift (``jax.jit(...).lower(...).compile()``,
   its optimised HLO): kernels, fusions, transcendental evaluations per sample and the bytes
   its kernels write and read, next to the C loop's work per sample.

Results are written to benchmarks/results.json (or --json PATH) with the machine they ran on.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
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

CHECK_RTOL = 1e-12  # relative to the power, and to the velocities the drift averages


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


def vswim_drift(hydro: str, samples: int):
    """``jax.jit(jax.vmap(simulate(...).drift))``, ``(B,)``: the forward pass that is timed."""
    return jax.jit(jax.vmap(lambda *a: _one(hydro, samples, *a)[0]))


def check_agreement(hydro: str, samples: int, inputs: dict) -> dict:
    """How far the baselines are from vswim.simulate; raises above CHECK_RTOL.

    The power is compared relative to itself. The drift is a mean of velocities about a
    thousand times larger than itself (``O(eps^2 delta)`` against ``O(eps)``) that cancel, so
    its own relative error measures the cancellation more than the baseline (it reaches 1e-9
    for every baseline on some draws): it is compared relative to the largest ``|U_x|`` it
    averages, which is the precision a baseline computes it to. Both must be within
    CHECK_RTOL; the drift's plain relative error is reported too.
    """
    ref_d, ref_p = (np.asarray(x) for x in vswim_batched(hydro, samples)(*_jax(inputs)))
    scale = np.asarray(jax.jit(jax.vmap(lambda *a: jnp.max(jnp.abs(vswim.simulate(
        vswim.VRobot(*a[:3]), vswim.FourierStroke(*a[4:]), eps=a[3], hydro=hydro,
        samples=samples).body_velocity[:, 0]))))(*_jax(inputs)))  # fmt: skip
    out = {}
    impls = {"numpy": lambda: baselines.simulate_numpy(*_np(inputs), hydro=hydro, samples=samples)}
    if baselines.c_available():
        impls["c"] = lambda: baselines.simulate_c(*_np(inputs), hydro=hydro, samples=samples)
        impls["c_drift"] = lambda: baselines.simulate_c(
            *_np(inputs), hydro=hydro, samples=samples, power=False
        )
    if hydro == "paper" and baselines.numba_available:
        impls["numba"] = lambda: baselines.simulate_numba(*_np(inputs), samples=samples)
    for name, fn in impls.items():
        d, p = fn()
        err = float(np.max(np.abs(d - ref_d) / scale))
        if p is not None:
            err = max(err, float(np.max(np.abs(p / ref_p - 1))))
        if not err <= CHECK_RTOL:
            raise AssertionError(f"{name} baseline differs from vswim.simulate ({hydro}): {err}")
        out[name] = {"error": err, "drift_relative": float(np.max(np.abs(d / ref_d - 1)))}
    return out


def _np(inputs):
    return tuple(inputs[k] for k in ARGS)


def _jax(inputs):
    return tuple(jnp.asarray(inputs[k]) for k in ARGS)


# --- sections -------------------------------------------------------------------------------


def forward(cfg) -> list[dict]:
    """Forward throughput of vswim's drift, NumPy and the compiled limit, round-robin."""
    rows = []
    have_c = baselines.c_available()
    for hydro in ("paper", "rpy"):
        checks = {n: check_agreement(hydro, n, batch_inputs(8, 3, seed=1))
                  for n in sorted({n for _, _, n in cfg["forward"]})}  # fmt: skip
        for batch, modes, samples in cfg["forward"]:
            inputs = batch_inputs(batch, modes)
            jargs, nargs = _jax(inputs), _np(inputs)
            fn = vswim_drift(hydro, samples)
            fns = {
                "vswim": lambda fn=fn, a=jargs: fn(*a),
                "numpy": lambda a=nargs, h=hydro, n=samples: baselines.simulate_numpy(
                    *a, hydro=h, samples=n),
            }  # fmt: skip
            if have_c:
                fns["c"] = lambda a=nargs, h=hydro, n=samples: baselines.simulate_c(
                    *a, hydro=h, samples=n, power=False)  # fmt: skip
            if hydro == "paper" and baselines.numba_available:
                fns["numba"] = lambda a=nargs, n=samples: baselines.simulate_numba(*a, samples=n)
            times = time_round_robin(fns, cfg["repeats"], cfg["min_time"])
            row = {"hydro": hydro, "B": batch, "K": modes, "N": samples,
                   "check_rel_err": checks[samples]}  # fmt: skip
            for name in fns:
                row[f"{name}_s"] = times[name]
                row[f"{name}_samples_per_s"] = batch * samples / times[name]["median"]
            row["speedup_vs_numpy"] = ratio_stats(times, "numpy", "vswim")
            for name in ("c", "numba"):
                if name in fns:
                    row[f"fraction_of_{name}"] = ratio_stats(times, name, "vswim")
            compiled = [name for name in ("c", "numba") if name in fns]
            if compiled:
                limit = min(compiled, key=lambda name: times[name]["median"])
                row["limit"] = limit
                row["limit_samples_per_s"] = row[f"{limit}_samples_per_s"]
                row["fraction_of_limit"] = row[f"fraction_of_{limit}"]
            rows.append(row)
            _print_forward(row)
    return rows


def gradient(cfg) -> list[dict]:
    rows = []
    for hydro in cfg["grad_hydro"]:
        for batch, modes, samples in cfg["grad"]:
            inputs = batch_inputs(batch, modes)
            jargs = _jax(inputs)

            def drift(*a, hydro=hydro, samples=samples):
                return _one(hydro, samples, *a)[0]

            fwd = jax.jit(jax.vmap(drift))
            grad = jax.jit(jax.vmap(jax.grad(drift, argnums=(0, 1, 4, 5))))
            times = time_round_robin(
                {"forward": lambda f=fwd, a=jargs: f(*a),
                 "gradient": lambda g=grad, a=jargs: g(*a)},
                cfg["repeats"], cfg["min_time"],
            )  # fmt: skip
            row = {"hydro": hydro, "B": batch, "N": samples, "K": modes,
                   "forward_s": times["forward"], "gradient_s": times["gradient"],
                   "gradient_over_forward": ratio_stats(times, "gradient", "forward")}  # fmt: skip
            rows.append(row)
            r = row["gradient_over_forward"]
            print(f"  grad/fwd  {hydro:5s} B={batch:5d} K={modes} N={samples:3d}: "
                  f"{r['median']:6.2f}x [{r['min']:.2f}-{r['max']:.2f}]  (fwd "
                  f"{_us(times['forward'])}, grad {_us(times['gradient'])})")  # fmt: skip
    return rows


def cold_vswim(name: str, warm: bool, cache: str | None = None, method: str = "lbfgs") -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")}
    env["JAX_ENABLE_X64"] = "1"
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); import problems; "
            f"problems.cold_main({name!r}, warm={warm}, cache={cache!r}, "
            f"method={method!r})")  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, check=True)  # fmt: skip
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["process_wall_s"] = time.perf_counter() - t0
    return out


def _median_run(rs: list[dict], key: str = "wall_s") -> dict:
    row = dict(rs[int(np.argsort([r[key] for r in rs])[len(rs) // 2])])
    row[f"{key}_stats"] = _stats([r[key] for r in rs])
    return row


def optimum(cfg) -> list[dict]:
    """Time to optimum, for each vswim optimiser of ``cfg["methods"]``: in a fresh process with
    nothing compiled (``cold``), in a fresh process whose compiled programs a previous process
    left in a disk cache (``disk cache``, what ``vswim run`` does by default), and in-process
    once compiled (``warm``); against SciPy's L-BFGS-B with finite differences on the NumPy
    model, with OpenBLAS's default threads and with one BLAS thread. Every run is taken in turn
    with the others, repeat by repeat (load hits them alike); ratios are per repeat."""
    rows = []
    for name in cfg["problems"]:
        runs: dict[str, list[dict]] = {"scipy": [], "scipy_one_thread": []}
        for method in cfg["methods"]:
            runs[f"{method}_cold"], runs[f"{method}_disk_cache"] = [], []
        for _ in range(cfg["opt_repeats"]):
            for method in cfg["methods"]:
                runs[f"{method}_cold"].append(
                    cold_vswim(name, warm=cfg["warm_solve"], method=method))  # fmt: skip
                with tempfile.TemporaryDirectory() as cache:
                    cold_vswim(name, warm=False, cache=cache, method=method)  # fills the cache
                    runs[f"{method}_disk_cache"].append(
                        cold_vswim(name, warm=False, cache=cache, method=method))  # fmt: skip
            runs["scipy"].append(problems.solve_scipy(name))
            runs["scipy_one_thread"].append(problems.solve_scipy(name, one_thread=True))
        row: dict = {"problem": name, "rtol": problems.RTOL, "agree_rtol": problems.AGREE_RTOL}
        for side, rs in runs.items():
            row[side] = _median_run(rs)
        reference = row[f"{cfg['methods'][0]}_cold"]["loss"]
        for side in runs:
            loss = row[side]["loss"]
            row[side]["relative_to_reference"] = abs(loss - reference) / abs(reference)
        row["reference"] = f"{cfg['methods'][0]}_cold"
        ratios = {}
        for base in ("scipy", "scipy_one_thread"):
            t_base = np.array([s["wall_s"] for s in runs[base]])
            for method in cfg["methods"]:
                for kind in ("cold", "disk_cache"):
                    t = np.array([v["wall_s"] for v in runs[f"{method}_{kind}"]])
                    ratios[f"{base}_over_{method}_{kind}"] = _stats(t_base / t)
                if cfg["warm_solve"]:
                    t = np.array([v["warm_s"] for v in runs[f"{method}_cold"]])
                    ratios[f"{base}_over_{method}_warm"] = _stats(t_base / t)
        row["ratios"] = ratios
        if cfg["warm_solve"]:
            for method in cfg["methods"]:
                row[f"{method}_warm_s_stats"] = _stats(
                    [x for v in runs[f"{method}_cold"] for x in v["warm_s_all"]])  # fmt: skip
        rows.append(row)
        s1, s0 = row["scipy_one_thread"], row["scipy"]
        print(f"  {name:12s} scipy {s0['wall_s']:.2f} s, one BLAS thread {s1['wall_s']:.2f} s "
              f"({s1['iterations']} it, {s1['function_evaluations']} fev, loss "
              f"{s1['loss']:.12g}, {s1['relative_to_reference']:.1e} from the "
              "reference)")  # fmt: skip
        for method in cfg["methods"]:
            v, d = row[f"{method}_cold"], row[f"{method}_disk_cache"]
            r = ratios
            print(f"  {name:12s} {method:6s} {v['iterations']} it, loss {v['loss']:.12g}: cold "
                  f"{v['wall_s']:.2f} s (+ import {v['import_s']:.2f} s), disk cache "
                  f"{d['wall_s']:.2f} s, warm {v.get('warm_s', math.nan):.3f} s | scipy(1 "
                  f"thread)/vswim cold {r[f'scipy_one_thread_over_{method}_cold']['median']:.2f}x, "
                  f"disk cache {r[f'scipy_one_thread_over_{method}_disk_cache']['median']:.2f}x"
                  + (f", warm {r[f'scipy_one_thread_over_{method}_warm']['median']:.0f}x"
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


# --- the compiled program ---------------------------------------------------------------

_HLO_INSTRUCTION = re.compile(r"^\s*(?:ROOT )?%?([\w.\-]+) = (.+?) ([a-z][\w\-]*)\((.*)$")
_HLO_COMPUTATION = re.compile(r"^(?:ENTRY )?%?([\w.\-]+) .*\{$")
_TRANSCENDENTAL = ("sine", "cosine", "exponential", "divide", "sqrt", "rsqrt", "power", "log")
_BYTES = {"f64": 8, "c128": 16, "f32": 4, "s64": 8, "s32": 4, "u32": 4, "pred": 1}
#: Work per sample of the C loop (baselines.C_SOURCE), by inspection of its source: one sincos
#: of phi; the divisions; multiply-adds of the synthesis (8 per mode) and of the closed form.
C_WORK_PER_SAMPLE = {
    "paper": {"sincos": 1, "divide": 1, "fma_synthesis_per_mode": 8, "other_flops": 22},
    "rpy": {"sincos": 1, "divide": 6, "fma_synthesis_per_mode": 8, "other_flops": 55},
}


def _hlo_shapes(shape: str) -> list[tuple[int, int]]:
    """(elements, bytes per element) of each array in an HLO shape string."""
    out = []
    for dtype, dims in re.findall(r"(\w+)\[([\d,]*)\]", shape):
        if dtype in _BYTES:
            out.append((math.prod(int(d) for d in dims.split(",") if d), _BYTES[dtype]))
    return out


def hlo_summary(text: str, samples_total: int) -> dict:
    """Kernels of an optimised HLO module (``compile().as_text()``): how many, how many are
    fusions, the transcendental evaluations (and divisions) they make per sample, and the bytes
    the kernels write (every intermediate they materialise) and read, per sample."""
    comps: dict[str, list[tuple[str, str, str, str]]] = {}
    entry, current = None, None
    for line in text.splitlines():
        m = _HLO_COMPUTATION.match(line)
        if m and not line.startswith(" "):
            current = comps.setdefault(m.group(1), [])
            entry = m.group(1) if line.startswith("ENTRY") else entry
            continue
        if line.startswith("}"):
            current = None
        elif current is not None and (m := _HLO_INSTRUCTION.match(line)):
            current.append(m.groups())

    def ops(name: str) -> dict:
        count: dict = {}
        for _, shape, op, rest in comps.get(name, []):
            if op in _TRANSCENDENTAL:
                count[op] = count.get(op, 0) + sum(n for n, _ in _hlo_shapes(shape))
            for sub in re.findall(r"calls=%?([\w.\-]+)", rest):
                for k, v in ops(sub).items():
                    count[k] = count.get(k, 0) + v
        return count

    free = {"parameter", "constant", "tuple", "get-tuple-element", "bitcast"}
    shapes, kernels, fusions, written, read, evaluations = {}, 0, 0, 0, 0, {}
    for name, shape, op, rest in comps[entry]:
        shapes[name] = shape
        if op in free:
            continue
        kernels += 1
        fusions += op == "fusion"
        written += sum(n * b for n, b in _hlo_shapes(shape))
        operands = re.findall(r"%([\w.\-]+)", rest.split("),")[0])
        read += sum(n * b for a in operands for n, b in _hlo_shapes(shapes.get(a, "")))
        for sub in re.findall(r"calls=%?([\w.\-]+)", rest):
            for k, v in ops(sub).items():
                evaluations[k] = evaluations.get(k, 0) + v
    return {
        "kernels": kernels,
        "fusions": fusions,
        "per_sample": {k: v / samples_total for k, v in sorted(evaluations.items())},
        "bytes_written_per_sample": written / samples_total,
        "bytes_read_per_sample": read / samples_total,
    }


def program(cfg) -> list[dict]:
    """The optimised HLO of vswim's batched forward drift, summarised (:func:`hlo_summary`)."""
    rows = []
    batch, modes, samples = cfg["hlo"]
    jargs = _jax(batch_inputs(batch, modes))
    for hydro in ("paper", "rpy"):
        text = vswim_drift(hydro, samples).lower(*jargs).compile().as_text()
        row = {"hydro": hydro, "B": batch, "K": modes, "N": samples}
        row |= hlo_summary(text, batch * samples)
        row["c_work_per_sample"] = C_WORK_PER_SAMPLE[hydro]
        rows.append(row)
        ev = ", ".join(f"{k} {v:.2f}" for k, v in row["per_sample"].items())
        print(f"  {hydro:5s} B={batch} K={modes} N={samples}: {row['kernels']} kernels "
              f"({row['fusions']} fusions); per sample: {ev}; writes "
              f"{row['bytes_written_per_sample']:.0f} B, reads "
              f"{row['bytes_read_per_sample']:.0f} B (C loop: none beyond its inputs)")  # fmt: skip
    return rows


# --- report ---------------------------------------------------------------------------------


def _us(stats) -> str:
    return f"{1e6 * stats['median']:.1f} us"


def _print_forward(row):
    line = (f"  {row['hydro']:5s} B={row['B']:5d} K={row['K']} N={row['N']:3d}: vswim "
            f"{row['vswim_samples_per_s'] / 1e6:7.2f} M/s  numpy "
            f"{row['numpy_samples_per_s'] / 1e6:6.2f} M/s")  # fmt: skip
    for name in ("c", "numba"):
        if f"{name}_samples_per_s" in row:
            line += f"  {name} {row[f'{name}_samples_per_s'] / 1e6:6.2f} M/s"
    s = row["speedup_vs_numpy"]
    line += f"  vswim/numpy {s['median']:5.1f}x [{s['min']:.1f}-{s['max']:.1f}]"
    if "fraction_of_limit" in row:
        f = row["fraction_of_limit"]
        line += f"  vswim/limit ({row['limit']}) {f['median']:5.3f}x "
        line += f"[{f['min']:.3f}-{f['max']:.3f}]"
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
    """The issue's targets, each with its worst case over the rows it covers: forward drift at
    B >= 1024 at least the compiled limit and at least 30x NumPy, gradient at most 3x forward;
    and time to optimum on the 8-mode problem at least 1x SciPy's L-BFGS-B with finite
    differences from cold (compile included) and at least 50x in-process, compiled."""
    big = [r for r in results["forward"] if r["B"] >= 1024]
    out = {}
    limit_rows = [r["fraction_of_limit"]["median"] for r in big if "fraction_of_limit" in r]
    if limit_rows:
        out["forward >= 1.0x the compiled limit, B >= 1024"] = {
            "worst": min(limit_rows), "met": min(limit_rows) >= 1.0}  # fmt: skip
    numpy_rows = [r["speedup_vs_numpy"]["median"] for r in big]
    if numpy_rows:
        out["forward >= 30x numpy, B >= 1024"] = {
            "worst": min(numpy_rows), "met": min(numpy_rows) >= 30}  # fmt: skip
    grads = [r["gradient_over_forward"]["median"] for r in results["gradient"]]
    if grads:
        out["gradient <= 3x forward"] = {"worst": max(grads), "met": max(grads) <= 3}
    eff = [r for r in results["optimum"] if r["problem"] == "efficiency8"]
    if eff:
        r = eff[0]["ratios"]
        for base, label in (("scipy_one_thread", "scipy 1 thread"), ("scipy", "scipy")):
            for method in results["settings"]["methods"]:
                x = r[f"{base}_over_{method}_cold"]["median"]
                out[f">= 1x {label}, 8-mode, cold, {method}"] = {"worst": x, "met": x >= 1}
                if f"{base}_over_{method}_warm" in r:
                    x = r[f"{base}_over_{method}_warm"]["median"]
                    out[f">= 50x {label}, 8-mode, warm, {method}"] = {"worst": x, "met": x >= 50}
    return out


def _cell(stats: dict, fmt: str = ".2f") -> str:
    return f"{stats['median']:{fmt}} [{stats['min']:{fmt}}-{stats['max']:{fmt}}]"


def markdown(results: dict) -> str:
    """The README's table: every ratio as median [min-max] over the repeats."""
    m = results["machine"]
    lines = [
        f"Measured with `{results['command']}` on {m['cpu']} ({m['cores']} cores, load "
        f"{m['load_average_start'][0]:.2f} at start), jax {m['versions']['jax']}, numba "
        f"{m['versions']['numba']}, scipy {m['versions']['scipy']}, C limit: "
        f"{m.get('c_compiler', 'unknown')}; median [min-max] of "
        f"{results['settings']['repeats']} round-robin repeats. The compiled limit is the "
        "faster of the C and numba loops; vswim's forward is `simulate(...).drift` under "
        "`jax.jit(jax.vmap(...))`.",
        "",
        "| measurement | vswim | baseline | ratio | target |",
        "|---|---|---|---|---|",
    ]
    for r in results["forward"]:
        if r["B"] < 1024:
            continue
        size = f"B={r['B']}, K={r['K']}, N={r['N']}"
        vs = f"{r['vswim_samples_per_s'] / 1e6:.1f} M samples/s"
        if "fraction_of_limit" in r:
            others = [f"{name} {r[f'{name}_samples_per_s'] / 1e6:.1f} M/s"
                      for name in ("c", "numba") if f"{name}_samples_per_s" in r]  # fmt: skip
            lines.append(f"| forward `{r['hydro']}`, {size} | {vs} | compiled limit "
                         f"({', '.join(others)}) | {_cell(r['fraction_of_limit'])}x | "
                         ">= 1.0x |")  # fmt: skip
        lines.append(f"| forward `{r['hydro']}`, {size} | {vs} | NumPy "
                     f"{r['numpy_samples_per_s'] / 1e6:.2f} M/s | "
                     f"{_cell(r['speedup_vs_numpy'], '.0f')}x | >= 30x |")  # fmt: skip
    for r in results["gradient"]:
        lines.append(f"| gradient / forward, `{r['hydro']}`, B={r['B']}, K={r['K']}, "
                     f"N={r['N']} | {1e3 * r['gradient_s']['median']:.3g} ms | "
                     f"{1e3 * r['forward_s']['median']:.3g} ms | "
                     f"{_cell(r['gradient_over_forward'])}x | <= 3x |")  # fmt: skip
    for r in results["optimum"]:
        s1, s0 = r["scipy_one_thread"], r["scipy"]
        base = (f"SciPy L-BFGS-B + FD {s1['wall_s']:.2f} s (1 BLAS thread; "
                f"{s0['wall_s']:.2f} s default threads)")  # fmt: skip
        for method in results["settings"]["methods"]:
            v, d, q = r[f"{method}_cold"], r[f"{method}_disk_cache"], r["ratios"]
            what = f"time to optimum `{r['problem']}`, `{method}`"
            lines.append(f"| {what}, cold (compile included) | {v['wall_s']:.2f} s | {base} | "
                         f"{_cell(q[f'scipy_one_thread_over_{method}_cold'])}x "
                         f"({_cell(q[f'scipy_over_{method}_cold'])}x default threads) | "
                         ">= 1x (8-mode) |")  # fmt: skip
            lines.append(f"| {what}, compiled programs on disk | {d['wall_s']:.2f} s | | "
                         f"{_cell(q[f'scipy_one_thread_over_{method}_disk_cache'])}x | |")
            if f"scipy_one_thread_over_{method}_warm" in q:
                lines.append(f"| {what}, in-process, compiled | {v['warm_s']:.3f} s | | "
                             f"{_cell(q[f'scipy_one_thread_over_{method}_warm'], '.0f')}x | "
                             ">= 50x (8-mode) |")  # fmt: skip
    for r in results.get("program", []):
        ev = r["per_sample"]
        trig = ev.get("sine", 0) + ev.get("cosine", 0)
        c = r["c_work_per_sample"]
        lines.append(f"| compiled forward drift `{r['hydro']}`, B={r['B']}, K={r['K']}, "
                     f"N={r['N']}: per sample | {r['kernels']} kernels ({r['fusions']} "
                     f"fusions), {trig:.2f} sin/cos, {ev.get('exponential', 0):.2f} exp, "
                     f"{ev.get('divide', 0):.2f} div, writes "
                     f"{r['bytes_written_per_sample']:.0f} B, reads "
                     f"{r['bytes_read_per_sample']:.0f} B | C loop: {c['sincos']} sincos, "
                     f"{c['divide']} div, no intermediates | | |")  # fmt: skip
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
                        choices=["forward", "gradient", "optimum", "scaling", "breakdown",
                                 "program"])  # fmt: skip
    args = parser.parse_args(argv)
    big = [(b, k, n) for b in (1024, 4096) for k in (1, 4) for n in (64, 128)]
    if args.quick:
        cfg = dict(forward=[(64, 1, 64), (64, 4, 64)], grad=[(64, 1, 64)], grad_hydro=["paper"],
                   repeats=3, min_time=0.005, opt_repeats=1, problems=["phase"],
                   methods=["lbfgsb"],
                   warm_solve=False, scale_N=[16, 64], scale_K=[1], scale_B=[64],
                   breakdown_B=64, breakdown_hydro=["paper"], hlo=(64, 4, 64))  # fmt: skip
    else:
        cfg = dict(forward=[(1, 1, 64), (64, 1, 64), *big],
                   grad=[(1, 1, 64), (64, 1, 64), *[(1024, k, n) for _, k, n in big[:4]]],
                   grad_hydro=["paper", "rpy"], repeats=9, min_time=0.05, opt_repeats=3,
                   problems=list(problems.PROBLEMS), warm_solve=True,
                   methods=["lbfgs", "lbfgsb"],
                   scale_N=[16, 64, 256, 1024], scale_K=[1, 4, 16], scale_B=[1, 64, 1024],
                   breakdown_B=1024, breakdown_hydro=["paper", "rpy"],
                   hlo=(4096, 4, 128))  # fmt: skip
    if args.repeats:
        cfg["repeats"] = cfg["opt_repeats"] = args.repeats
    results = {"machine": machine(), "mode": "quick" if args.quick else "full", "settings": cfg,
               "command": " ".join(["python", "benchmarks/run.py", *(argv or sys.argv[1:])])}
    results["machine"]["c_compiler"] = baselines.c_status()
    if not baselines.c_available():
        print(f"C limit {results['machine']['c_compiler']}: the compiled limit is numba's")
    if not baselines.numba_available:
        print("numba is not installed (pip install -e '.[bench]'): no numba column")
    if not baselines.c_available() and not baselines.numba_available:
        print("no compiled limit at all: the forward section has no limit column")
    t0 = time.perf_counter()
    m = results["machine"]
    print(f"vswim benchmarks ({results['mode']}) on {m['cpu']}, {m['cores']} cores, "
          f"jax {m['versions']['jax']}")
    sections = {"forward": forward, "gradient": gradient, "optimum": optimum,
                "scaling": scaling, "breakdown": breakdown, "program": program}  # fmt: skip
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
