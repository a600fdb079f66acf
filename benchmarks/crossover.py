"""Where LAPACK overtakes the unrolled elimination of ``vswim._linalg``.

    .venv/bin/python benchmarks/crossover.py [--sizes 3 4 6 8 10 12 16 24] [--batch 64 4096]
        [--repeats 7]

For each size ``n`` and batch ``B``: ``B`` symmetric, diagonally dominant ``n x n`` systems
with 4 right-hand sides (a mobility of ``n / 2`` spheres and the rigid modes), solved under
``jax.jit(jax.vmap(...))`` by the unrolled elimination (:func:`vswim._linalg.solve_small`,
inside ``custom_linear_solve`` as :func:`vswim._linalg.solve` takes it) and by LAPACK
(``jnp.linalg.solve``); and their definiteness, the unrolled smallest pivot against Cholesky.
Prints per case the compile seconds of the solve and of its gradient and the run time of the
solve (median of the repeats, the two methods taken in turns), and the ratio LAPACK / unrolled
(above 1: the unrolled elimination is faster).
"""

from __future__ import annotations

import argparse
import statistics
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from vswim import _linalg  # noqa: E402


def _systems(n: int, batch: int) -> tuple[jax.Array, jax.Array]:
    rng = np.random.default_rng(n)
    a = 0.05 * rng.standard_normal((batch, n, n))
    m = np.eye(n) + 0.5 * (a + np.swapaxes(a, 1, 2))
    return jnp.asarray(m), jnp.asarray(rng.standard_normal((batch, n, 4)))


def _unrolled(m: jax.Array, b: jax.Array) -> jax.Array:
    return jax.lax.custom_linear_solve(
        lambda x: m @ x, b, solve=lambda _, r: _linalg.solve_small(m, r),
        transpose_solve=lambda _, r: _linalg.solve_small(m, r), symmetric=True,
    )  # fmt: skip


def _pivot_unrolled(m: jax.Array) -> jax.Array:
    n = m.shape[-1]
    rows = [m[i] for i in range(n)]
    pivots = []
    for j in range(n):
        pivots.append(rows[j][j])
        for i in range(j + 1, n):
            rows[i] = rows[i] - (rows[i][j] / rows[j][j]) * rows[j]
    return jnp.min(jnp.stack(pivots))


def _pivot_cholesky(m: jax.Array) -> jax.Array:
    return jnp.min(jnp.diagonal(jnp.linalg.cholesky(m))) ** 2


METHODS = {
    "solve": {"unrolled": _unrolled, "lapack": jnp.linalg.solve},
    "pivot": {"unrolled": _pivot_unrolled, "lapack": _pivot_cholesky},
}


def measure(n: int, batch: int, repeats: int) -> dict[str, dict[str, float]]:
    """Compile and run seconds of each method of each task at one size and batch."""
    m, b = _systems(n, batch)
    out: dict[str, dict[str, float]] = {}
    for task, methods in METHODS.items():
        args = (m, b) if task == "solve" else (m,)
        compiled, times = {}, {}
        for name, f in methods.items():
            batched = jax.vmap(f)
            start = time.perf_counter()
            compiled[name] = jax.jit(batched).lower(*args).compile()
            compile_s = time.perf_counter() - start
            grad_s = float("nan")
            if task == "solve":
                loss = jax.grad(lambda m, b, g=batched: jnp.sum(g(m, b) ** 2))
                start = time.perf_counter()
                jax.jit(loss).lower(*args).compile()
                grad_s = time.perf_counter() - start
            out[f"{task}/{name}"] = {"compile_s": compile_s, "grad_compile_s": grad_s}
            jax.block_until_ready(compiled[name](*args))
            times[name] = []
        for _ in range(repeats):
            for name in methods:
                start = time.perf_counter()
                jax.block_until_ready(compiled[name](*args))
                times[name].append(time.perf_counter() - start)
        for name in methods:
            out[f"{task}/{name}"]["run_us"] = 1e6 * statistics.median(times[name])
    return out


def main(argv: list[str] | None = None) -> None:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 4, 6, 8, 10, 12, 16, 24])
    parser.add_argument("--batch", type=int, nargs="+", default=[64, 4096])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    print(
        "| task | n | B | unrolled: compile / gradient compile (s) | LAPACK: compile / "
        "gradient compile (s) | unrolled run (us) | LAPACK run (us) | LAPACK / unrolled |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for n in args.sizes:
        for batch in args.batch:
            res = measure(n, batch, args.repeats)
            for task in METHODS:
                u, la = res[f"{task}/unrolled"], res[f"{task}/lapack"]

                def c(x: dict[str, float]) -> str:
                    g = "" if np.isnan(x["grad_compile_s"]) else f" / {x['grad_compile_s']:.2f}"
                    return f"{x['compile_s']:.2f}{g}"

                ratio = la["run_us"] / u["run_us"]
                print(f"| {task} | {n} | {batch} | {c(u)} | {c(la)} | {u['run_us']:.0f} | "
                      f"{la['run_us']:.0f} | {ratio:.2f} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
