"""The zoom line search with one evaluation per trial step (vswim.optimise.linesearch) against
optax's own (two evaluations in the program: one per branch of its ``cond``), side by side in
one process: the compile time and the run time of one L-BFGS update of S starts, vmapped as in
vswim's compiled optimiser step.

    .venv/bin/python benchmarks/linesearch.py [--problem efficiency8] [--starts 4]
        [--repeats 7]

The problem is one of ``benchmarks/problems.py`` (its loss, scaled as vswim's optimiser
scales it). The S starts are its starting point and S - 1 perturbations of it; every update
runs from the same state (the first update of each start). Compiles alternate between the two
line searches (the persistent cache is off), runs alternate within each repeat; prints the
medians and the medians of the per-repeat ratios.
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax
import problems

from vswim._compile import jit
from vswim.objectives import loss
from vswim.optimise import linesearch


def _step_program(opt, problem):
    value_fn = functools.partial(loss, problem)

    def one(params, state):
        value, grad = jax.value_and_grad(value_fn)(params)
        updates, state = opt.update(grad, state, params, value=value, grad=grad, value_fn=value_fn)
        return optax.apply_updates(params, updates), state

    return jit(jax.vmap(one))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="efficiency8", choices=sorted(problems.PROBLEMS))
    parser.add_argument("--starts", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", help="write the numbers to this file")
    args = parser.parse_args()
    jax.config.update("jax_enable_x64", True)

    problem, params = problems.vswim_problem(args.problem)
    rng = np.random.default_rng(0)
    starts = jax.tree.map(
        lambda p: jnp.asarray(
            np.asarray(p)[None] * (1 + 0.1 * rng.standard_normal((args.starts, *np.shape(p))))
        ),
        jax.tree.map(lambda p: p[0], params),  # the batch of one, without its axis
    )
    kinds = {"optax": optax.lbfgs(memory_size=10), "one evaluation": linesearch.lbfgs(10)}
    compiled, compile_s = {}, {k: [] for k in kinds}
    for _ in range(2):
        for name, opt in kinds.items():
            program = _step_program(opt, problem)
            state = jax.vmap(opt.init)(starts)
            jax.clear_caches()
            start = time.perf_counter()
            compiled[name] = (program.lower(starts, state).compile(), state)
            compile_s[name].append(time.perf_counter() - start)
    run_s = {k: [] for k in kinds}
    outputs = {}
    for name, (program, state) in compiled.items():
        outputs[name] = jax.block_until_ready(program(starts, state))
    for _ in range(args.repeats):
        for name, (program, state) in compiled.items():
            start = time.perf_counter()
            jax.block_until_ready(program(starts, state))
            run_s[name].append(time.perf_counter() - start)
    agree = max(
        float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))
        for a, b in zip(
            jax.tree.leaves(outputs["one evaluation"][0]), jax.tree.leaves(outputs["optax"][0]),
            strict=True,
        )
    )  # fmt: skip
    ours, theirs = "one evaluation", "optax"
    result = {
        "problem": args.problem,
        "starts": args.starts,
        "compile_s": {k: statistics.median(v) for k, v in compile_s.items()},
        "run_ms": {k: 1e3 * statistics.median(v) for k, v in run_s.items()},
        "compile_ratio": statistics.median(compile_s[ours]) / statistics.median(compile_s[theirs]),
        "run_ratio": statistics.median(
            a / b for a, b in zip(run_s[ours], run_s[theirs], strict=True)
        ),
        "iterates_relative_difference": agree,
    }
    print(f"L-BFGS update of {args.starts} starts, problem {args.problem!r} (medians)")
    for name in kinds:
        print(
            f"  {name:>15}: compile {result['compile_s'][name]:6.2f} s, "
            f"run {result['run_ms'][name]:8.2f} ms"
        )
    print(
        f"  one evaluation / optax: compile {result['compile_ratio']:.2f}x, "
        f"run {result['run_ratio']:.2f}x; iterates agree to {agree:.1e} relative"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    main()
