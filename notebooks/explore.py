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
# Four parameter studies, each with what it shows:
#
# 1. **the drift map**: the paper's drift function `U(Phi, rho)` over the whole domain, and an
#    exact simulation along a cut through it;
# 2. **the stroke loop**: how the phase lag `theta` between the two oscillations shapes the loop
#    in shape space, and with it the drift, at small and at finite amplitude;
# 3. **an optimisation**: the most efficient harmonic stroke at a finite amplitude, from three
#    starts, with its convergence;
# 4. **the robot in motion**: snapshots of the optimised robot over one period.
#
# Change a parameter at the top of a section and run it again: each section stands on its own.
# The figures come from `vswim.app.plots` (a `Figure`, drawn inline as the last line of a
# cell; pass a path to write it too) or from matplotlib directly. Runs as a script too:
# `python notebooks/explore.py`.
#
# Units: lengths in `L` (the mean arm length), angles in radians, time in `1/omega`,
# velocities in `L omega`; drifts are shown as `V / (eps^2 delta)`, efficiencies as
# `E / (eps^2 delta^2)`, the scales of the paper's small-amplitude theory.

# %%
import jax

jax.config.update("jax_enable_x64", True)  # vswim computes in float64 only

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vswim  # noqa: E402
from vswim import analytic  # noqa: E402
from vswim.app import plots  # noqa: E402
from vswim.app.results import objective_of_loss  # noqa: E402
from vswim.objectives import Problem, decode, initial_parameters, random_parameters  # noqa: E402
from vswim.optimise import Optimiser, optimise  # noqa: E402

# %% [markdown]
# ## 1. The drift map
# For the paper's stroke at `theta = pi/2` and small `eps`, `delta` the V-robot drifts at
# `V = eps^2 delta U(Phi, rho)` (paper model; half of it under the physical models), with `Phi`
# the mean half-angle between the arms and `rho = R1 / R0` the ratio of the arm-end spheres'
# radius to the apex sphere's.

# %%
Phi = np.linspace(np.pi / 6, 5 * np.pi / 6, 241)
rho = np.logspace(-2, 1, 241)
u = np.asarray(analytic.U(Phi[None, :], rho[:, None]))
fastest = (np.pi / 2, float(analytic.RHO_MAX_DRIFT))
reverse = (0.6917, 1.654)  # the paper's fastest reverse swimmer (and its mirror image)
plots.plot_sweep_map(
    Phi,
    rho,
    u,
    x_label=r"mean half-angle between the arms $\Phi$ [rad]",
    y_label=r"radius ratio $\rho = R_1 / R_0$",
    z_label=r"$U(\Phi, \rho) = V / (\varepsilon^2 \delta)$",
    title=r"The paper's drift function $U(\Phi, \rho)$ (eq. V)",
    subtitle=r"closed form, paper model; harmonic stroke $\theta = \pi/2$; "
    r"small $\varepsilon$ and $\delta$",
    x_angle=True,
    y_log=True,
    centre=0.0,
    zero_label=r"$U = 0$: the direction of swimming reverses",
    marks=[
        plots.SweepMark(*fastest, r"fastest forward: $U = 0.474$ at $\Phi = \pi/2$, $\rho = 0.27$"),
        plots.SweepMark(
            *reverse, r"fastest reverse: $U = -0.261$ at $\Phi = 0.69$, $\rho = 1.65$", "v", "cyan"
        ),
        plots.SweepMark(np.pi - reverse[0], reverse[1], "its mirror image", "v", "cyan"),
    ],
)

# %% [markdown]
# What the map shows: the map is symmetric about `Phi = pi/2` (mirroring the V does not change
# its speed). Red swims forwards, towards `+x`; small arm-end spheres (`rho < 0.4`) always swim
# forwards, fastest at `Phi = pi/2`, `rho = 0.27` (the star). Above, the thick zero curve
# encloses two islands of reverse swimming at intermediate angles (the triangles), where the
# large arm-end spheres drag the robot the other way. Outside this window, towards
# `Phi -> 0, pi`, the arm-end spheres approach each other and `U` grows without bound: the
# formula's assumptions fail before the spheres touch.
#
# **Is the formula right?** An exact simulation (every sphere's motion solved within the
# `paper` model at each of 16 phases) along the cut `Phi = pi/4` and along `Phi = pi/2`,
# vectorised over `rho` with `jax.vmap` and compiled once with `jax.jit`:

# %%
eps_small, delta_small = 1e-2, 1e-3


@jax.jit
def simulated_U(Phi, rho):
    """``V / (eps^2 delta)`` simulated under the paper model at small eps and delta."""

    def one(r):
        robot = vswim.VRobot(Phi, r, delta_small)
        res = vswim.simulate(
            robot, vswim.harmonic_stroke(np.pi / 2), eps=eps_small, hydro="paper", samples=16
        )
        return res.drift / (eps_small**2 * delta_small)

    return jax.vmap(one)(rho)


cut = np.logspace(-2, 1, 25)
fig, ax = plt.subplots(figsize=(7, 4.2), layout="constrained")
for angle, name, colour in ((np.pi / 2, r"\pi/2", "C0"), (np.pi / 4, r"\pi/4", "C1")):
    ax.plot(
        rho,
        analytic.U(angle, rho),
        color=colour,
        lw=1.6,
        label=rf"closed form $U(\Phi = {name}, \rho)$",
    )
    ax.plot(
        cut,
        simulated_U(angle, cut),
        "o",
        color=colour,
        mfc="none",
        label=rf"simulated, $\Phi = {name}$",
    )
ax.axhline(0.0, color="k", lw=0.6)
ax.set_xscale("log")
ax.set_xlabel(r"radius ratio $\rho = R_1 / R_0$")
ax.set_ylabel(r"$V / (\varepsilon^2 \delta)$")
ax.set_title(
    rf"Exact simulation against the formula ($\varepsilon = {eps_small:g}$, "
    rf"$\delta = {delta_small:g}$, paper model)",
    fontsize=11,
)
ax.grid(alpha=0.3, which="both")
ax.legend(fontsize=9)
plt.show()
gap = np.max(np.abs(simulated_U(np.pi / 4, cut) - analytic.U(np.pi / 4, cut)))
print(f"largest difference along Phi = pi/4: {gap:.2e} (the corrections are O(eps^2 + delta))")
assert gap < 0.01

# %% [markdown]
# The dots sit on the curves: at `eps = 0.01`, `delta = 0.001` the formula holds to about a
# per mille, forward and reverse swimming alike.
#
# ## 2. The stroke loop: the phase lag
# The paper's stroke oscillates the arm length and the half-angle with unit amplitudes,
# `l = 1 + eps cos t`, `phi = Phi + eps cos(t - theta)`. The lag `theta` turns the loop that
# the shape `(l, phi)` runs through from a line (`theta = 0`: no area, no net motion) into an
# ellipse (`theta = pi/2`: the largest area) and back, run clockwise for `theta > pi`. Here at
# `Phi = 1.2`, `rho = 0.3`, `delta = 0.01` under physical (`rpy`) hydrodynamics:

# %%
loop_robot = vswim.VRobot(Phi=1.2, rho=0.3, delta=0.01)
lags = (np.pi / 6, np.pi / 2, 5 * np.pi / 6, 4 * np.pi / 3)
names = (r"\pi/6", r"\pi/2", r"5\pi/6", r"4\pi/3")
fig, ax = plt.subplots(figsize=(6.5, 6.2), layout="constrained")
for k, (theta, name) in enumerate(zip(lags, names, strict=True)):
    res = vswim.simulate(loop_robot, vswim.harmonic_stroke(theta), eps=0.1, hydro="rpy", samples=64)
    q = np.concatenate([res.shape, res.shape[:1]])
    area = 2 * np.pi * float(np.mean(res.shape[:, 0] * res.shape_rate[:, 1]))
    (line,) = ax.plot(q[:, 0], q[:, 1], lw=1.8, label=rf"$\theta = {name}$: area {area:+.4f}")
    arrow = {"arrowstyle": "-|>", "color": line.get_color(), "lw": 1.5, "mutation_scale": 18}
    for j in (4 + 4 * k, 36 + 4 * k):  # arrows: the direction of time
        ax.annotate("", xy=q[j + 1], xytext=q[j], arrowprops=arrow)
ax.plot(1.0, 1.2, "k+", ms=12, label="mean shape")
ax.set_xlabel(r"arm length $l$ [$L$]")
ax.set_ylabel(r"half-angle $\phi$ [rad]")
ax.set_title(r"Stroke loops at $\varepsilon = 0.1$ for four phase lags $\theta$", fontsize=11)
ax.set_aspect("equal")
ax.grid(alpha=0.3)
fig.legend(fontsize=9, loc="outside lower center", ncol=2)
plt.show()

# %% [markdown]
# The signed area `∮ l dphi` is `pi eps^2 sin(theta)`: largest at `theta = pi/2`, zero at
# `theta = 0` and `pi`, negative (a clockwise loop) beyond. At small amplitude the drift is the
# area times a geometric factor, `V = eps^2 delta U(Phi, rho) sin(theta)`. The drift over all
# lags, simulated at a small and a finite amplitude (`jax.vmap` over `theta`):


# %%
@jax.jit
def drift_over_lag(theta, eps):
    def one(t):
        res = vswim.simulate(loop_robot, vswim.harmonic_stroke(t), eps=eps, hydro="rpy", samples=64)
        return res.drift / (eps**2 * loop_robot.delta)

    return jax.vmap(one)(theta)


theta = np.linspace(0.0, 2 * np.pi, 49)
small = np.asarray(analytic.harmonic_drift(1.2, 0.3, 0.01, 1.0, theta, "rpy")) / 0.01
fig, (top, bottom) = plt.subplots(
    2, 1, figsize=(7, 6), sharex=True, height_ratios=(2, 1), layout="constrained"
)
top.plot(
    theta, small, "k", lw=1.2, label=r"small amplitude: $\frac{1}{2} U(\Phi, \rho) \sin\theta$"
)
away = np.abs(np.sin(theta)) > 0.1  # the relative difference, where the drift is not ~0
for eps, marker in ((0.05, "o"), (0.3, "s")):
    v = np.asarray(drift_over_lag(theta, eps))
    label = rf"simulated, $\varepsilon = {eps:g}$"
    top.plot(theta, v, marker, ms=4, mfc="none", label=label)
    bottom.plot(theta[away], 100 * (v[away] / small[away] - 1), marker, ms=4, mfc="none")
top.axhline(0.0, color="k", lw=0.6)
top.set_ylabel(r"$V / (\varepsilon^2 \delta)$ (rpy)")
top.legend(fontsize=9)
bottom.set_ylabel("difference from\nsmall amplitude [%]")
bottom.set_xticks(np.pi * np.arange(5) / 2, ["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])
bottom.set_xlabel(r"phase lag $\theta$ [rad]")
for ax in (top, bottom):
    ax.grid(alpha=0.3)
fig.suptitle(
    r"Drift against the phase lag ($\Phi = 1.2$, $\rho = 0.3$, $\delta = 0.01$)", fontsize=11
)
plt.show()

# %% [markdown]
# Both amplitudes follow `sin(theta)` (top), half of the paper's `U`: `rpy` is a physical
# model, the paper's coupling is twice the physical one. The relative difference (bottom) shows
# the corrections: at `eps = 0.05` a constant offset, the `O(delta)` correction of finite
# spheres; at `eps = 0.3` an `O(eps^2)` correction on top that is not symmetric about
# `theta = pi/2`, so that the best lag moves a little away from `pi/2` (by about `0.4 eps^2`:
# `vswim reproduce` measures it).
#
# ## 3. An optimisation: the most efficient harmonic stroke at `eps = 0.2`
# Lighthill's efficiency `E = (sum R) V^2 / P` rewards speed over dissipated power. Free: the
# lag `theta` and the split of the amplitude between `l~` and `phi~` (the L2 norm of the
# coefficients held at `sqrt(2)`, the paper's stroke). Three starts: the paper's stroke and two
# random ones, L-BFGS.

# %%
eps = 0.2
robot = vswim.VRobot(Phi=1.2, rho=0.3, delta=0.05)
paper_stroke = vswim.harmonic_stroke(theta=np.pi / 2)
problem = Problem(
    robot=robot,
    eps=eps,
    fixed_stroke=paper_stroke,
    budget_value=analytic.PAPER_AMPLITUDE,
    Phi_bounds=(0.5, 2.5),
    rho_bounds=(0.01, 10.0),
    objective="efficiency",
    stroke="harmonic",
    hydro="rpy",
    samples=64,
)
first = initial_parameters(problem, paper_stroke)
rest = random_parameters(problem, jax.random.key(0), 2)
starts = jax.tree_util.tree_map(lambda a, b: jax.numpy.concatenate([a[None], b]), first, rest)
result = optimise(problem, starts, Optimiser("lbfgs", steps=40))
plots.plot_convergence(
    objective_of_loss("efficiency", result.loss_history),
    result.grad_norm_history,
    best=result.best,
    converged=result.converged,
    failed=result.failed,
    label=r"$E/(\varepsilon^2\delta^2)$",
    origins=["the paper's stroke", "random", "random"],
    subtitle=r"most efficient harmonic stroke; $\Phi = 1.2$, $\rho = 0.3$, $\delta = 0.05$, "
    r"$\varepsilon = 0.2$; rpy",
)

# %% [markdown]
# All three starts reach the same efficiency (top panel); the middle panel shows how many digits
# each start has at every step, the bottom one the gradient going to zero. The optimum against
# the paper's stroke and the small-amplitude theory (`vswim.analytic.best_split_efficiency`):

# %%
best_robot, best_stroke = decode(problem, result.best_params)
best = vswim.simulate(best_robot, best_stroke, eps=eps, hydro="rpy", samples=64)
paper = vswim.simulate(robot, paper_stroke, eps=eps, hydro="rpy", samples=64)
unit = eps**2 * 0.05**2
_, beta, e_small = analytic.best_split_efficiency(1.2, 0.3, 0.05, eps, hydro="rpy")
print(
    f"E / (eps^2 delta^2): the paper's stroke {float(paper.efficiency) / unit:.4f}, "
    f"optimised {float(best.efficiency) / unit:.4f}, small-amplitude optimum "
    f"{float(e_small) / unit:.4f} (split beta = {float(beta):.3f}; equal: 0.785)"
)
assert best.efficiency >= paper.efficiency
caption = r"most efficient harmonic stroke at $\varepsilon = 0.2$; rpy"
plots.plot_stroke_loop(best, best_robot, subtitle=caption)

# %% [markdown]
# The optimal loop is an ellipse again, but tilted: its amplitude is split unequally between
# the length and the angle (the power weights them differently), and its lag is no longer
# exactly `pi/2`. The gain over the paper's equal split is about one per cent here; it grows for
# large arm-end spheres (`vswim reproduce`, section (d)).
#
# ## 4. The robot in motion
# Snapshots of the optimised robot over one period in the lab frame, spheres to scale and
# coloured by time; the zooms follow the apex sphere and an arm-end sphere.

# %%
plots.plot_snapshots(best, best_robot, subtitle=caption)

# %% [markdown]
# The apex sphere slides back and forth along the swimming direction `x` (the left zoom), the
# arm-end spheres run round loops (the right zoom); the net displacement per period (in the
# title) is a small fraction of that swing: the robot gains a sliver each period.
# `vswim evaluate CONFIG --periods 100` draws many periods in a row (trajectory.png).
