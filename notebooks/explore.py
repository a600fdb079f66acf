# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Exploring the V-robot
#
# The paper's drift function `U(Phi, rho)` over the whole domain, one stroke simulated and drawn,
# a short stroke optimisation and its loop in shape space, and the robot over one period.
# Runs top to bottom as a script too: `python notebooks/explore.py` (figures go to the cwd).

# %%
import jax

jax.config.update("jax_enable_x64", True)  # vswim computes in float64 only

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vswim  # noqa: E402
from vswim import analytic  # noqa: E402
from vswim.app import plots  # noqa: E402
from vswim.objectives import Problem, decode, initial_parameters  # noqa: E402
from vswim.optimise import Optimiser, optimise  # noqa: E402

# %% [markdown]
# ## The drift function U(Phi, rho)
# `V = eps^2 delta U(Phi, rho)` for the paper's stroke at `theta = pi/2` (paper model). The thick
# curve is `U = 0`, where the direction of swimming reverses; the star is the fastest forward
# swimmer, the triangles the fastest reverse swimmer and its mirror image.

# %%
Phi = np.linspace(0.2, np.pi - 0.2, 300)
rho = np.logspace(-2, 1, 300)
P, R = np.meshgrid(Phi, rho)
u = np.asarray(analytic.U(P, R))
fig, ax = plt.subplots(figsize=(7, 5))
filled = ax.contourf(P, R, u, levels=np.linspace(-0.5, 0.5, 21), cmap="RdBu_r", extend="both")
ax.contour(P, R, u, levels=[0.0], colors="k", linewidths=2)
ax.plot(np.pi / 2, analytic.RHO_MAX_DRIFT, "*", color="gold", mec="k", ms=15, label="max 0.474")
ax.plot([0.6917, np.pi - 0.6917], [1.654, 1.654], "v", color="cyan", mec="k", ms=10,
        label="min -0.261")  # fmt: skip
ax.set_yscale("log")
ax.set_xlabel("Phi [rad]")
ax.set_ylabel("rho = R1 / R0")
ax.legend(loc="lower center")
fig.colorbar(filled, label="U(Phi, rho)")
fig.savefig("explore_U_map.png", dpi=100)
print(f"max U = {float(analytic.U(np.pi / 2, analytic.RHO_MAX_DRIFT)):.4f}")
assert float(analytic.U(0.6917, 1.654)) < -0.26

# %% [markdown]
# ## One stroke, simulated and drawn
# The paper's harmonic stroke at a finite amplitude, physical (`rpy`) hydrodynamics.

# %%
robot = vswim.VRobot(Phi=1.2, rho=0.3, delta=0.05)
stroke = vswim.harmonic_stroke(theta=np.pi / 2)
res = vswim.simulate(robot, stroke, eps=0.2, hydro="rpy", samples=64)
print(f"V = {float(res.drift):.3e} L omega, P = {float(res.power):.3e}")
print(f"E = {float(res.efficiency):.3e}")
asym = analytic.harmonic_drift(1.2, 0.3, 0.05, 0.2, np.pi / 2, hydro="rpy")
print(f"V / V_asymptotic = {float(res.drift / asym):.4f}")
plots.plot_stroke_loop(res, robot, "explore_stroke_loop.png", subtitle="harmonic stroke, eps = 0.2")
plots.plot_time_series(res, robot, "explore_time_series.png", subtitle="harmonic stroke, eps = 0.2")

# %% [markdown]
# ## A short optimisation: the most efficient harmonic stroke at eps = 0.2
# Phase `theta` and amplitude split free at a fixed L2 norm of the coefficients (`sqrt(2)`, the
# paper's stroke); the small-amplitude answer is `vswim.analytic.best_split_efficiency`.

# %%
problem = Problem(
    robot=robot, eps=0.2, fixed_stroke=stroke, budget_value=analytic.PAPER_AMPLITUDE,
    Phi_bounds=(0.5, 2.5), rho_bounds=(0.01, 10.0), objective="efficiency", stroke="harmonic",
    hydro="rpy", samples=64,
)  # fmt: skip
start = jax.tree_util.tree_map(lambda a: a[None], initial_parameters(problem, stroke))
result = optimise(problem, start, Optimiser("lbfgs", steps=30))
best_robot, best_stroke = decode(problem, result.best_params)
best = vswim.simulate(best_robot, best_stroke, eps=0.2, hydro="rpy", samples=64)
unit = 0.2**2 * 0.05**2
_, beta, e_small = analytic.best_split_efficiency(1.2, 0.3, 0.05, 0.2, hydro="rpy")
print(f"E / (eps^2 delta^2): paper's stroke {float(res.efficiency) / unit:.4f}, "
      f"optimised {float(best.efficiency) / unit:.4f}, small-amplitude optimum "
      f"{float(e_small) / unit:.4f} (beta = {float(beta):.3f})")  # fmt: skip
assert best.efficiency >= res.efficiency
plots.plot_stroke_loop(best, best_robot, "explore_optimised_loop.png",
                       subtitle="most efficient harmonic stroke, eps = 0.2")  # fmt: skip

# %% [markdown]
# ## The robot over one period
# Snapshots in the lab frame, spheres to scale.

# %%
plots.plot_snapshots(best, best_robot, "explore_snapshots.png",
                     subtitle="most efficient harmonic stroke, eps = 0.2")  # fmt: skip
