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
# # vswim quickstart
#
# One period of the V-robot's swimming, drawn; its drift against the paper's asymptotic
# formula `V = eps^2 delta U(Phi, rho) sin(theta)`; the three hydrodynamic models side by side;
# and the drift function `U` itself.
#
# Open it as a notebook (`make notebooks` starts JupyterLab on this folder; the file is a
# jupytext percent script: right-click it, *Open With > Notebook*) or run it as a script:
# `python notebooks/quickstart.py`. The figures of `vswim.app.plots` are matplotlib `Figure`s:
# the last line of a cell draws one inline, and `plots.plot_time_series(res, robot,
# "series.png")` also writes the file. No backend is chosen here.
#
# Units: lengths in `L` (the mean arm length), time in `1/omega` (one period is `2 pi`),
# velocities in `L omega`.

# %%
import jax

jax.config.update("jax_enable_x64", True)  # vswim computes in float64 only

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vswim  # noqa: E402
from vswim import analytic  # noqa: E402
from vswim.app import plots  # noqa: E402

# %% [markdown]
# ## The paper's fastest robot
# Arms at `Phi = pi/2` to the swimming direction, radius ratio `rho = R1/R0 = (sqrt(57) - 7)/2`,
# small spheres (`delta = 0.01`) and the paper's harmonic stroke `l~ = cos t`,
# `phi~ = cos(t - theta)` at `theta = pi/2`, amplitude `eps = 0.1`, physical (`rpy`)
# hydrodynamics.

# %%
delta, eps = 0.01, 0.1
robot = vswim.VRobot(Phi=np.pi / 2, rho=analytic.RHO_MAX_DRIFT, delta=delta)
stroke = vswim.harmonic_stroke(theta=np.pi / 2)
res = vswim.simulate(robot, stroke, eps=eps, hydro="rpy", samples=64)
expected = analytic.harmonic_drift(np.pi / 2, analytic.RHO_MAX_DRIFT, delta, eps, np.pi / 2, "rpy")
print(f"drift V = {float(res.drift):.4e} L omega, asymptotic {float(expected):.4e}")
print(f"V / V_asymptotic = {float(res.drift / expected):.4f}")
assert abs(float(res.drift / expected) - 1) < 0.05  # the corrections are O(eps^2 + delta)

# %% [markdown]
# ## One period
# The body oscillates back and forth with a velocity of order `eps` (the purple curve); its
# mean over the period, the drift (dashed), is of order `eps * delta` times smaller, well under
# a per cent of the peak velocity (in the legend). The power is positive at every instant: the
# fluid only dissipates.

# %%
plots.plot_time_series(res, robot)

# %% [markdown]
# ## The stroke loop
# In Stokes flow the net motion depends only on the loop the shape draws, not on how fast it is
# run: at small amplitude the drift is proportional to the signed area of the loop in
# `(l, phi)` (in the title). The phase `theta = pi/2` makes the loop an ellipse of the largest
# area for the given amplitudes; run clockwise, the robot would swim backwards.

# %%
plots.plot_stroke_loop(res, robot)

# %% [markdown]
# ## Three hydrodynamic models
# The `paper` model takes the coupling between spheres twice the physical Oseen value, so the
# physical models `oseen` and `rpy` swim half as fast; `oseen` and `rpy` differ only once the
# spheres' finite size matters.

# %%
unit = eps**2 * delta
for hydro in ("paper", "oseen", "rpy"):
    r = vswim.simulate(robot, stroke, eps=eps, hydro=hydro, samples=64)
    print(f"{hydro:>6}: V / (eps^2 delta) = {float(r.drift) / unit:.4f}")
print(f" paper's U(pi/2, rho*) = {float(analytic.U(np.pi / 2, analytic.RHO_MAX_DRIFT)):.4f}")

# %% [markdown]
# ## The drift function U(Phi, rho)
# `U` against the radius ratio at three arm angles: at `Phi = pi/2` it peaks at the fastest
# robot (`rho = 0.27`); at smaller angles the peak moves and `U` turns negative for large `rho`
# (a large apex sphere), where the robot swims backwards. `explore.py` maps the whole domain.

# %%
rho = np.logspace(-2, 1, 300)
fig, ax = plt.subplots(figsize=(6.5, 4.2), layout="constrained")
for Phi, label in ((np.pi / 2, r"\pi/2"), (np.pi / 4, r"\pi/4"), (np.pi / 6, r"\pi/6")):
    ax.plot(rho, analytic.U(Phi, rho), lw=1.8, label=rf"$\Phi = {label}$")
ax.axhline(0.0, color="k", lw=0.6)
ax.plot(analytic.RHO_MAX_DRIFT, analytic.U(np.pi / 2, analytic.RHO_MAX_DRIFT), "*", ms=12,
        color="gold", mec="k", label=r"fastest: $U = 0.474$")  # fmt: skip
ax.set_xscale("log")
ax.set_xlabel(r"radius ratio $\rho = R_1 / R_0$")
ax.set_ylabel(r"$U(\Phi, \rho) = V / (\varepsilon^2 \delta)$ (paper model)")
ax.set_title(r"The paper's drift function at three arm angles $\Phi$", fontsize=11)
ax.grid(alpha=0.3, which="both")
ax.legend()
plt.show()
