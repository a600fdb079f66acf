"""Issue 16, side by side in one process: the batched forward drift with the V-robot's
``cos phi, sin phi`` evaluated directly (vswim.robots.v._cos_sin, as shipped) and as the parts
of ``exp(i phi)`` (vswim.robots.v._rotation, as before; bit-identical results), the C limit
(drift only), and the gradient of the drift, round-robin so that load hits all alike.

    python benchmarks/forward_ab.py [--repeats R] [--json PATH]

Also reports the time of ``cos`` and ``sin`` of ``B N`` angles alone under ``jax.jit`` (the
transcendental floor of any program that evaluates them per sample) against the forward.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import baselines  # noqa: E402
import run  # noqa: E402

from vswim.robots import v  # noqa: E402

SIZES = [(b, k, n) for b in (1024, 4096) for k in (1, 4) for n in (64, 128)]


def compiled(hydro, samples, jargs, cos_sin):
    """The batched forward drift and its gradient, compiled with ``v._cos_sin = cos_sin``."""
    shipped = v._cos_sin
    v._cos_sin = cos_sin
    jax.clear_caches()  # simulate's inner jit would otherwise reuse the other trace
    try:
        fwd = run.vswim_drift(hydro, samples).lower(*jargs).compile()

        def drift(*a):
            return run._one(hydro, samples, *a)[0]

        # as run.py's gradient section: w.r.t. Phi, rho and the stroke, per robot
        grad = jax.jit(jax.vmap(jax.grad(drift, argnums=(0, 1, 4, 5)))).lower(*jargs).compile()
    finally:
        v._cos_sin = shipped
        jax.clear_caches()
    return fwd, grad


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    trig = jax.jit(lambda x: jnp.sum(jnp.cos(x) + jnp.sin(x)))
    rows = []
    print(f"load {os.getloadavg()}, C limit {baselines.c_status()}")
    for hydro in ("paper", "rpy"):
        for batch, modes, samples in SIZES:
            inputs = run.batch_inputs(batch, modes)
            jargs, nargs = run._jax(inputs), run._np(inputs)
            new_fwd, grad = compiled(hydro, samples, jargs, v._cos_sin)
            old_fwd, _ = compiled(hydro, samples, jargs, v._rotation)
            assert np.array_equal(np.asarray(new_fwd(*jargs)), np.asarray(old_fwd(*jargs)))
            angles = jnp.linspace(0.5, 2.5, batch * samples)
            fns = {
                "after": lambda f=new_fwd, a=jargs: f(*a),
                "before": lambda f=old_fwd, a=jargs: f(*a),
                "c": lambda a=nargs, h=hydro, n=samples: baselines.simulate_c(
                    *a, hydro=h, samples=n, power=False
                ),
                "gradient": lambda g=grad, a=jargs: g(*a),
                "cos_sin_only": lambda x=angles: trig(x),
            }
            t = run.time_round_robin(fns, args.repeats, 0.05)
            row = {"hydro": hydro, "B": batch, "K": modes, "N": samples}
            for name in fns:
                row[f"{name}_Msps"] = batch * samples / t[name]["median"] / 1e6
            row["after_over_before"] = run.ratio_stats(t, "before", "after")
            row["after_over_c"] = run.ratio_stats(t, "c", "after")
            row["before_over_c"] = run.ratio_stats(t, "c", "before")
            row["gradient_over_after"] = run.ratio_stats(t, "gradient", "after")
            row["cos_sin_fraction_of_after"] = run.ratio_stats(t, "cos_sin_only", "after")
            rows.append(row)
            cell = run._cell
            print(f"{hydro:5s} B={batch:4d} K={modes} N={samples:3d}: after "
                  f"{row['after_Msps']:5.1f} before {row['before_Msps']:5.1f} C "
                  f"{row['c_Msps']:5.1f} M/s | after/before {cell(row['after_over_before'])} "
                  f"after/C {cell(row['after_over_c'])} before/C {cell(row['before_over_c'])} "
                  f"grad/after {cell(row['gradient_over_after'])} cos+sin alone / after "
                  f"{cell(row['cos_sin_fraction_of_after'])}", flush=True)  # fmt: skip
    print(f"load {os.getloadavg()}")
    if args.json:
        for row in rows:
            for value in row.values():
                if isinstance(value, dict):
                    value.pop("per_repeat", None)
        args.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
