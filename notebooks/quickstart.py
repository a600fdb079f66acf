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
# One period of the V-robot's swimming, the drift against the paper's asymptotic formula
# `V = eps^2 delta U(Phi, rho) sin(theta)`, and the three hydrodynamic models side by side.
# Open with Jupyter (jupytext) or run as a script: `python notebooks/quickstart.py`.

# %%
import jax

jax.config.update("jax_enable_x64", True)  # vswim computes in float64 only

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vswim  # noqa: E402
from vswim import analytic  # noqa: E402

# %% [markdown]
# ## The paper's fastest robot
# `Phi = pi/2` (arms perpendicular to the swimming direction), `rho = (sqrt(57) - 7)/2`.

# %%
robot = vswim.VRobot(Phi=np.pi / 2, rho=analytic.RHO_MAX_DRIFT, delta=1e-3)
stroke = vswim.harmonic_stroke(theta=np.pi / 2)
eps = 1e-3
res = vswim.simulate(robot, stroke, eps=eps, hydro="paper", samples=64)
print(f"V / (eps^2 delta) = {float(res.drift) / (eps**2 * 1e-3):.5f}")
print(f"paper's U         = {float(analytic.U(np.pi / 2, analytic.RHO_MAX_DRIFT)):.5f}")
expected = analytic.harmonic_drift(np.pi / 2, analytic.RHO_MAX_DRIFT, 1e-3, eps, np.pi / 2)
assert abs(float(res.drift / expected) - 1) < 5e-3  # the asymptotic error is O(eps^2 + delta)

# %% [markdown]
# ## Three models
# The `paper` coupling is twice the physical Oseen value, so `oseen` and `rpy` swim half as fast.

# %%
for hydro in vswim.MODELS:
    r = vswim.simulate(robot, stroke, eps=eps, hydro=hydro, samples=64)
    print(f"{hydro:>6}: V / (eps^2 delta) = {float(r.drift) / (eps**2 * 1e-3):.5f}")

# %% [markdown]
# ## U(Phi, rho) as a function of rho at three angles

# %%
rho = np.linspace(0.01, 3.0, 300)
fig, ax = plt.subplots(figsize=(6, 4))
for Phi, label in ((np.pi / 2, "pi/2"), (np.pi / 4, "pi/4"), (np.pi / 6, "pi/6")):
    ax.plot(rho, analytic.U(Phi, rho), label=f"Phi = {label}")
ax.axhline(0.0, color="k", lw=0.5)
ax.set_xlabel("rho = R1 / R0")
ax.set_ylabel("U(Phi, rho) = V / (eps^2 delta)")
ax.legend()
fig.tight_layout()
fig.savefig("quickstart_U.png", dpi=100)
