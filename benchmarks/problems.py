"""The two optimisation problems of the time-to-optimum benchmark, for vswim and for SciPy.

(i) the paper's phase problem (configs/paper_phase.toml): maximise the drift over the phase lag
theta of the harmonic stroke, ``Phi = 1.2``, ``rho = 0.3``, ``eps = delta = 1e-3``, ``paper``;
(ii) an 8-mode efficiency problem: maximise Lighthill's efficiency over all 32 Fourier
coefficients at a fixed L2 norm ``A = sqrt(2)`` (amplitude budget), ``rpy``, ``eps = 0.1``,
``delta = 0.01``, ``Phi = pi/2``, ``rho = 0.15``. Both at ``N = 64`` samples, in the same
unconstrained parameters and the same scaled loss as :mod:`vswim.objectives`, and both stopped
when the relative change of the loss falls below :data:`RTOL`.

``cold_main(NAME, method=METHOD)``, run by ``run.py`` in a fresh ``python -c`` process, solves
problem NAME with vswim's optimiser METHOD (``"lbfgs"``: optax L-BFGS in compiled steps;
``"lbfgsb"``: SciPy's L-BFGS-B around one compiled value-and-gradient) and prints one JSON
line: its timing includes JAX's compilation (a cold start).

SciPy's baseline runs with OpenBLAS's default threads and, for a fair comparison with
``"lbfgsb"`` (which runs L-BFGS-B with one BLAS thread), with one thread in each OpenBLAS
(``vswim.optimise.lbfgsb.one_blas_thread``): on a loaded two-core machine the thread hand-over
of L-BFGS-B's small products costs milliseconds an iteration.
"""

from __future__ import annotations

import json
import math
import sys
import time

import baselines
import numpy as np

RTOL = 1e-10
#: Each solver's optimum must agree with vswim's "lbfgs" optimum to this relative tolerance
#: (SciPy's finite differences reach it to about 1e-7).
AGREE_RTOL = 1e-6
SAMPLES = 64
PROBLEMS = {
    "phase": dict(
        Phi=1.2, rho=0.3, delta=1e-3, eps=1e-3, hydro="paper", modes=1, theta0=0.5
    ),
    "efficiency8": dict(
        Phi=math.pi / 2, rho=0.15, delta=0.01, eps=0.1, hydro="rpy", modes=8,
        amplitude=math.sqrt(2.0), seed=0,
    ),
}  # fmt: skip


def initial_point(name: str) -> np.ndarray:
    """The common starting point, in the unconstrained parameters of vswim.objectives."""
    spec = PROBLEMS[name]
    if name == "phase":
        t = spec["theta0"] / math.pi
        return np.array([math.log(t / (1.0 - t))])
    return np.random.default_rng(spec["seed"]).normal(size=4 * spec["modes"])


def _stroke_np(name: str, x: np.ndarray):
    spec = PROBLEMS[name]
    if name == "phase":
        theta = math.pi / (1.0 + math.exp(-x[0]))
        return np.array([[1.0], [math.cos(theta)]]), np.array([[0.0], [math.sin(theta)]])
    k = spec["modes"]
    z = spec["amplitude"] * x / np.sqrt(np.sum(x**2))
    return z[: 2 * k].reshape(2, k), z[2 * k :].reshape(2, k)


def loss_numpy(name: str, x: np.ndarray) -> float:
    """The scaled loss of vswim.objectives (``-V / (eps^2 delta)`` or ``-E / (eps^2 delta^2)``)
    from the NumPy baseline."""
    spec = PROBLEMS[name]
    cos, sin = _stroke_np(name, np.asarray(x, dtype=float))
    args = [np.array([spec[k]]) for k in ("Phi", "rho", "delta", "eps")]
    drift, power = baselines.simulate_numpy(
        *args, cos[None], sin[None], hydro=spec["hydro"], samples=SAMPLES
    )
    eps, delta = spec["eps"], spec["delta"]
    if name == "phase":
        return float(-drift[0] / (eps**2 * delta))
    efficiency = 3.0 * drift[0] ** 2 / power[0] if power[0] > 0 else 0.0
    return float(-efficiency / (eps**2 * delta**2))


def solve_scipy(name: str, one_thread: bool = False) -> dict:
    """L-BFGS-B with SciPy's default finite-difference gradient on the NumPy baseline (with
    ``one_thread``: one thread in each OpenBLAS, as vswim's ``"lbfgsb"`` runs it)."""
    import contextlib

    from scipy.optimize import minimize

    from vswim.optimise.lbfgsb import one_blas_thread

    start = time.perf_counter()
    with one_blas_thread() if one_thread else contextlib.nullcontext():
        res = minimize(
            lambda x: loss_numpy(name, x),
            initial_point(name),
            method="L-BFGS-B",
            options={"ftol": RTOL, "gtol": 1e-14, "maxiter": 100_000, "maxfun": 10**7},
        )
    return {
        "wall_s": time.perf_counter() - start,
        "iterations": int(res.nit),
        "function_evaluations": int(res.nfev),
        "loss": float(res.fun),
        "message": str(res.message),
    }


def vswim_problem(name: str):
    """The vswim Problem and its (batch of one) starting parameters."""
    import jax.numpy as jnp

    import vswim
    from vswim.objectives import Problem

    spec = PROBLEMS[name]
    robot = vswim.VRobot(spec["Phi"], spec["rho"], spec["delta"])
    common = dict(
        robot=robot, eps=spec["eps"], fixed_stroke=vswim.harmonic_stroke(math.pi / 2),
        Phi_bounds=[0.1, 3.0], rho_bounds=[0.05, 5.0], hydro=spec["hydro"], samples=SAMPLES,
    )  # fmt: skip
    if name == "phase":
        problem = Problem(budget_value=math.sqrt(2.0), objective="drift", stroke="phase", **common)
        params = {"theta": jnp.asarray(initial_point(name))}
    else:
        problem = Problem(
            budget_value=spec["amplitude"], objective="efficiency", stroke="fourier",
            budget="amplitude", modes=spec["modes"], **common,
        )  # fmt: skip
        params = {"coefficients": jnp.asarray(initial_point(name))[None, :]}
    return problem, params


def solve_vswim(name: str, method: str = "lbfgs") -> dict:
    """vswim.optimise with optimiser ``method`` (``"lbfgs"``: optax L-BFGS, zoom line search,
    compiled steps; ``"lbfgsb"``: SciPy's L-BFGS-B around one compiled value-and-gradient)
    from one start, stopped by RTOL only."""
    from vswim.optimise import Optimiser, optimise

    start = time.perf_counter()
    problem, params = vswim_problem(name)
    optimiser = Optimiser(name=method, steps=10_000, gtol=1e-300, rtol=RTOL, patience=1)
    res = optimise(problem, params, optimiser)
    loss = float(res.evaluation.loss[res.best])
    return {
        "wall_s": time.perf_counter() - start,
        "iterations": int(res.steps_taken),
        # the zoom line search counts its evaluations inside the compiled step; each step
        # evaluates the loss and its gradient at least once
        "function_evaluations": None,
        "loss": loss,
        "converged": bool(res.converged[res.best]),
        "failed": bool(res.failed[res.best]),
    }


def cold_main(
    name: str, warm: bool = True, cache: str | None = None, method: str = "lbfgs"
) -> None:
    """Solve ``name`` with vswim in this (fresh) process; print one JSON line.

    With ``cache`` a folder, JAX's persistent compilation cache is kept there (as ``vswim run``
    does by default): a second process finds the compiled programs on disk.
    """
    t0 = time.perf_counter()
    import jax

    jax.config.update("jax_enable_x64", True)
    if cache is not None:
        jax.config.update("jax_compilation_cache_dir", cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    import vswim  # noqa: F401

    imported = time.perf_counter() - t0
    out = solve_vswim(name, method)
    out["import_s"] = imported
    out["method"] = method
    if warm:  # the same solve again in this process: compiled programs reused
        warm_s = [solve_vswim(name, method)["wall_s"] for _ in range(3)]
        out["warm_s"], out["warm_s_all"] = float(np.median(warm_s)), warm_s
    print(json.dumps(out))


if __name__ == "__main__":
    cold_main(sys.argv[1])
