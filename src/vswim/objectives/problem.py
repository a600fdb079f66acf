"""Optimisation problems: which stroke and geometry are free, under which budget, to what end.

In Stokes flow the displacement per cycle depends only on the loop the stroke draws in shape
space, not on how fast it is run (docs/model.md §4), so each objective needs a budget that makes it
well posed:

``objective = "drift"`` (maximise ``V``) and ``"reverse"`` (minimise ``V``)
    * ``stroke = "phase"``: the paper's problem: the harmonic stroke ``l~ = cos(tau)``,
      ``phi~ = cos(tau - theta)`` with fixed unit amplitudes and ``theta`` in ``(0, pi)`` free
      (``<l~ phi~_tau> > 0``, the paper's domain eq. domain). Answer at small amplitude:
      ``theta = pi/2``.
    * ``stroke = "harmonic"``: also the amplitude split free, ``l~ = A cos(beta) cos(tau)``,
      ``phi~ = A sin(beta) cos(tau - theta)`` with ``beta`` in ``(0, pi/2)`` and the L2 norm
      ``A`` of the coefficients fixed (``budget_value``; ``sqrt(2)`` is the paper's stroke).
    * ``stroke = "fourier"``, ``budget = "power"``: all ``4 K`` coefficients free at a fixed
      mean power ``P = P0``. An amplitude bound alone is refused: running the loop ``k`` times
      per period multiplies ``V`` by ``k``. ``"reverse"`` with a free Fourier stroke is the
      forward optimum run backwards and is refused too.
    * ``stroke = "fixed"``: the given stroke; only the geometry is free.
``objective = "efficiency"`` (maximise Lighthill's ``E = 3 V^2 / P``)
    ``E`` does not change when the loop is run faster or ``k`` times, and grows with the loop's
    size, so it needs a bound on the loop: ``"phase"`` and ``"harmonic"`` as above, or
    ``"fourier"`` with ``budget = "amplitude"`` (L2 norm of the coefficients ``= A``) or
    ``budget = "power"`` (then the same problem as maximal drift at fixed power).
``objective = "efficiency_pull"`` (maximise ``E_pull = D V^2 / P``)
    Lighthill's efficiency against the drag ``D`` of the rigid robot pulled in its mean shape,
    interactions included (:func:`vswim.dynamics.pull_drag`); the budgets of ``"efficiency"``.
``objective = "rotation"``, ``"pose"``, ``"circle"`` (a robot that turns; docs/model.md §8)
    Built on the lab-frame rotation ``dalpha`` and displacement ``d`` of one period, not on the
    body-frame ``<U_x>``: the largest rotation per period in the direction ``sign``, the
    closest approach to a ``target`` pose after ``periods`` periods, the fastest swimming along
    a circle of a given ``radius`` (:mod:`vswim.objectives.kinds`; their settings are
    ``objective_options``). Like the drift they grow ``k``-fold when the loop is run ``k``
    times per period, so a free Fourier stroke needs ``budget = "power"``; ``"phase"``,
    ``"harmonic"`` and ``"fixed"`` are well posed as they are.

The ``"phase"`` and ``"harmonic"`` families drive the robot's first two shape coordinates
(the V-robot's ``l`` and ``phi``; the steering V's arm lengths ``l1`` and ``l2``, its angles
held) and hold any others at their reference values.

The geometry ``Phi`` and ``rho`` of a V-robot may be optimised too (``geometry``), within boxes
``Phi_bounds`` and ``rho_bounds``. Every bound is a smooth reparameterisation of unconstrained
parameters (a logistic map; ``rho`` on a log scale), so any first- or second-order optimiser
applies; the power budget is met exactly by rescaling the stroke (Newton's method on the scale,
differentiated implicitly).

Objectives are scaled to order one for the optimiser: ``V / (eps^2 delta)`` and
``E / (eps^2 delta^2)``, the paper's natural units, and the units of the lab-frame objectives
(:mod:`vswim.objectives.kinds`).

Feasibility (docs/model.md §4: spheres must not overlap, arms stay positive) is part of the
formulation rather than something an iterate may violate: ``Phi``, ``rho`` and the phase are
boxed by the reparameterisation, and the loss is ``+inf`` wherever, at some sample, two sphere
surfaces touch (clearance ``g = |x_nu - x_mu| - a_nu - a_mu <= 0``), an arm is not positive,
or the V-robot's angle ``phi = Phi + eps phi~`` leaves ``(0, pi)`` (spheres 1 and 2 would have
passed through each other at ``phi = 0`` or ``pi``, possibly between two samples). A line
search treats such a point as outside the domain and shortens its step; the optimiser freezes
any start that lands on one anyway (:mod:`vswim.optimise`). Contact between two samples is
not seen: the samples must resolve the stroke.

That keeps the spheres apart, but arbitrarily close: an amplitude budget bounds the mean square
excursion ``<l~^2 + phi~^2>``, not the peak one, so at large ``eps`` the best loop may dip an
arm far down (``configs/finite_amplitude.toml``: to ``l = 0.16 L``, a gap of ``0.07 L``), where
the far-field models (``paper``, ``oseen``, ``rpy``, no lubrication) are least accurate. No
margin is imposed by default, since any margin is a modelling choice that changes the optimum;
``Problem.min_clearance = c`` adds the barrier ``mean over samples of ((c - g) / g)^2`` for
``g < c`` (zero where every gap is at least ``c``, infinite as a gap closes) to the scaled loss.
An optimum pressed against it keeps a gap a little below ``c``; ``Evaluation.clearance`` says
how much.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim import hydro as hydro_models
from vswim import robots
from vswim._checks import ParameterError, Real, as_float64, is_concrete, needs_x64, require_x64
from vswim._compile import at_the_edge
from vswim._pytree import pytree_dataclass, static_field
from vswim.dynamics import SwimResult, is_dissipative, simulate
from vswim.hydro import Model, ModelLike
from vswim.objectives import kinds
from vswim.robots import Robot
from vswim.stroke import FourierStroke, harmonic_stroke
from vswim.trajectory import circle_radius

__all__ = [
    "BUDGETS",
    "GEOMETRY",
    "OBJECTIVES",
    "STROKES",
    "Evaluation",
    "Problem",
    "asymptotic_reference",
    "coefficient_norm",
    "decode",
    "evaluate",
    "initial_parameters",
    "loss",
    "random_parameters",
]

OBJECTIVES: tuple[str, ...] = kinds.names()
STROKES: tuple[str, ...] = ("fixed", "phase", "harmonic", "fourier")
BUDGETS: tuple[str, ...] = ("amplitude", "power")
#: Every geometry parameter some registered robot can optimise (:attr:`Robot.geometry`).
GEOMETRY: tuple[str, ...] = tuple(
    dict.fromkeys(name for kind in robots.kinds() for name in robots.get(kind).geometry)
)

#: Newton steps on log(scale) that meet the power budget (quadratic convergence from the exact
#: small-amplitude guess P ~ scale^2).
_POWER_NEWTON_STEPS = 3


@pytree_dataclass
class Problem:
    """A well-posed stroke (and geometry) optimisation problem.

    Attributes:
        robot: the robot; its ``Phi`` and ``rho`` are used where they are not optimised.
        eps: stroke amplitude ``eps``.
        fixed_stroke: the stroke for ``stroke = "fixed"``, and the reference whose L2 norm
            or power sets the default budget.
        budget_value: the L2 norm ``A`` of the coefficients (``"harmonic"``, or ``"fourier"``
            with ``budget = "amplitude"``) or the mean power ``P0`` (``budget = "power"``).
        Phi_bounds, rho_bounds: boxes for the optimised geometry, each shape ``(2,)``.
        objective: one of :data:`OBJECTIVES` (:mod:`vswim.objectives.kinds`).
        stroke: one of :data:`STROKES`.
        budget: one of :data:`BUDGETS` (``"fourier"`` only; ``None`` otherwise).
        geometry: the optimised geometry parameters, a tuple of names from the robot's
            :attr:`~vswim.robots.Robot.geometry` (the V-robot's ``Phi`` and ``rho``).
        modes: number ``K`` of Fourier modes of a ``"fourier"`` stroke.
        hydro: hydrodynamic model, a :class:`vswim.hydro.Model` or its name; samples: phases
            per period.
        min_clearance: the gap ``c`` between sphere surfaces (units of ``L``) below which a
            barrier ``((c - g) / g)^2``, averaged over the samples, is added to the scaled loss;
            0 (the default) adds none (see the module docstring).
        objective_options: the objective's settings (its
            :attr:`~vswim.objectives.kinds.Objective.options`: ``sign`` of ``"rotation"``,
            ``target`` and ``periods`` of ``"pose"``, ``radius`` of ``"circle"``), a mapping or
            ``(name, value)`` pairs; checked, with the defaults filled in, and kept as pairs.
    """

    robot: Robot
    eps: jax.Array
    fixed_stroke: FourierStroke
    budget_value: jax.Array
    Phi_bounds: jax.Array
    rho_bounds: jax.Array
    objective: str = static_field(default="drift")
    stroke: str = static_field(default="phase")
    budget: str | None = static_field(default=None)
    geometry: tuple[str, ...] = static_field(default=())
    modes: int = static_field(default=1)
    hydro: Model = "paper"  # type: ignore[assignment]  # a name becomes its Model
    samples: int = static_field(default=64)
    min_clearance: float = static_field(default=0.0)
    objective_options: tuple[tuple[str, Any], ...] = static_field(default=())

    if TYPE_CHECKING:  # the constructor takes real numbers, arrays and model names

        def __init__(
            self,
            robot: Robot,
            eps: Real,
            fixed_stroke: FourierStroke,
            budget_value: Real,
            Phi_bounds: Real,
            rho_bounds: Real,
            objective: str = "drift",
            stroke: str = "phase",
            budget: str | None = None,
            geometry: Sequence[str] = (),
            modes: int = 1,
            hydro: ModelLike = "paper",
            samples: int = 64,
            min_clearance: float = 0.0,
            objective_options: Mapping[str, Any] | Sequence[tuple[str, Any]] = (),
        ) -> None: ...

    def __post_init__(self) -> None:
        require_x64("vswim.objectives.Problem")
        kind = kinds.get(self.objective)  # any registered objective, not only OBJECTIVES
        options: Any = self.objective_options
        given = dict(options.items() if isinstance(options, Mapping) else options)
        object.__setattr__(self, "objective_options", tuple(kind.settle(given).items()))
        _choice("stroke", self.stroke, STROKES)
        object.__setattr__(self, "hydro", hydro_models.get(self.hydro))
        object.__setattr__(self, "geometry", tuple(self.geometry))
        for name in self.geometry:
            _choice("geometry entry", name, GEOMETRY)
        if len(set(self.geometry)) != len(self.geometry):
            raise ParameterError("geometry", f"geometry lists a parameter twice: {self.geometry}")
        for name in self.geometry:
            if name not in type(self.robot).geometry:
                owners = [cls for cls in map(robots.get, robots.kinds()) if name in cls.geometry]
                raise ParameterError(
                    "geometry",
                    f"geometry can be optimised for the {' or '.join(c.title for c in owners)} "
                    f"only ({', '.join(owners[0].geometry) if owners else name}), not for the "
                    f"{self.robot.title}",
                )
        if self.stroke == "fixed" and not self.geometry:
            raise ParameterError(
                "stroke", 'stroke = "fixed" with no geometry to optimise leaves nothing free'
            )
        if self.stroke == "fourier":
            _choice("budget", self.budget, BUDGETS)
            if not kind.amplitude_budget and self.budget == "amplitude":
                grows = kind.grows or f"multiplies {kind.symbol} by k"
                raise ParameterError(
                    "budget",
                    f'objective = "{self.objective}" with a free Fourier stroke under an amplitude '
                    f"budget is ill posed (running the loop k times per period {grows}): use "
                    'budget = "power"',
                )
            if kind.fourier_refusal is not None:
                raise ParameterError("stroke", kind.fourier_refusal)
        elif self.budget is not None:
            raise ParameterError(
                "budget", f'budget applies only to stroke = "fourier", not "{self.stroke}"'
            )
        if not isinstance(self.modes, int) or self.modes < 1:
            raise ParameterError("modes", f"modes must be an integer >= 1, got {self.modes!r}")
        c = self.min_clearance
        if isinstance(c, bool) or not (isinstance(c, (int, float)) and 0 <= c < 1):
            raise ParameterError(
                "min_clearance", f"min_clearance must be a number in [0, 1) (units of L), got {c!r}"
            )
        object.__setattr__(self, "min_clearance", float(self.min_clearance))
        object.__setattr__(self, "eps", as_float64("eps", self.eps))
        object.__setattr__(self, "budget_value", as_float64("budget_value", self.budget_value))
        for name in ("Phi_bounds", "rho_bounds"):
            bounds = as_float64(name, getattr(self, name))
            lo, hi = np.asarray(bounds)
            if bounds.shape != (2,) or not lo < hi:
                raise ParameterError(
                    name, f"{name} must be [low, high] with low < high, got {bounds}"
                )
            object.__setattr__(self, name, bounds)
        phi_lo, phi_hi = np.asarray(self.Phi_bounds)
        if "Phi" in self.geometry and not (phi_lo > 0.0 and phi_hi < math.pi):
            raise ParameterError(
                "Phi_bounds", f"Phi_bounds must lie within (0, pi), got [{phi_lo}, {phi_hi}]"
            )
        if "rho" in self.geometry and not np.asarray(self.rho_bounds)[0] > 0.0:
            raise ParameterError(
                "rho_bounds", f"rho_bounds must be positive, got {np.asarray(self.rho_bounds)}"
            )
        if float(self.budget_value) <= 0.0 and self.stroke in ("harmonic", "fourier"):
            raise ParameterError(
                "budget_value", f"budget_value must be > 0, got {float(self.budget_value)}"
            )

    @property
    def scale(self) -> jax.Array | np.ndarray:
        """The natural unit of the objective (:meth:`Objective.scale`): ``eps^2 delta``
        (drift, circle), ``eps^2 delta^2`` (efficiency, efficiency_pull), ``eps^2``
        (rotation) or ``M eps^2 delta`` (pose after ``M`` periods); a NumPy array where
        ``eps`` and ``delta`` are concrete."""
        eps: Any = self.eps
        delta: Any = self.robot.delta
        if is_concrete(eps) and is_concrete(delta):
            # in NumPy: the same IEEE products, without a program per JAX operation
            eps, delta = np.asarray(eps), np.asarray(delta)
        return kinds.get(self.objective).scale(eps, delta, self.settings)

    @property
    def settings(self) -> dict[str, Any]:
        """The objective's settings (:attr:`objective_options`) as a dict."""
        return dict(self.objective_options)

    @property
    def kind(self) -> kinds.Objective:
        """The :class:`~vswim.objectives.kinds.Objective` optimised."""
        return kinds.get(self.objective)


def _choice(name: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ParameterError(
            name.split()[0],
            f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}",
        )


@needs_x64
def coefficient_norm(stroke: FourierStroke) -> jax.Array:
    """L2 norm ``A = sqrt(sum C^2 + S^2)`` of all coefficients (``sqrt(2)``: the paper's stroke).

    ``A^2 / 2 = <l~^2 + phi~^2>``, the mean square excursion in shape space per ``eps^2``.
    """
    return jnp.sqrt(jnp.sum(stroke.cos**2) + jnp.sum(stroke.sin**2))


def _between(u: jax.Array, bounds: jax.Array) -> jax.Array:
    return bounds[0] + (bounds[1] - bounds[0]) * jax.nn.sigmoid(u)


def _logit_between(x: jax.Array, bounds: jax.Array) -> jax.Array:
    t = (x - bounds[0]) / (bounds[1] - bounds[0])
    return jnp.log(t) - jnp.log1p(-t)


def _robot(problem: Problem, params: dict[str, jax.Array]) -> Robot:
    robot = problem.robot
    if not problem.geometry:
        return robot
    values = {}
    for name in problem.geometry:
        bounds = getattr(problem, f"{name}_bounds")
        if type(robot).geometry[name] == "log":
            values[name] = jnp.exp(_between(params[name], jnp.log(bounds)))
        else:
            values[name] = _between(params[name], bounds)
    return robot.with_geometry(**values)


def _harmonic(theta: jax.Array, a_first: jax.Array, a_second: jax.Array) -> FourierStroke:
    """``q~_1 = a_first cos(tau)``, ``q~_2 = a_second cos(tau - theta)``."""
    zero = jnp.zeros_like(theta)
    cos = jnp.stack([a_first, a_second * jnp.cos(theta)])[:, None]
    sin = jnp.stack([zero, a_second * jnp.sin(theta)])[:, None]
    return FourierStroke(cos=cos, sin=sin)


def _rows(problem: Problem) -> int:
    """The number ``m`` of shape coordinates of the problem's robot (rows of its strokes)."""
    return len(problem.robot.shape_names)


def _unit_fourier(z: jax.Array, modes: int, rows: int = 2) -> FourierStroke:
    """The unit-norm stroke of the ``2 m K`` coefficients ``z`` (all ``cos``, then ``sin``)."""
    z = z / jnp.sqrt(jnp.sum(z**2))
    half = rows * modes
    return FourierStroke(cos=z[:half].reshape(rows, modes), sin=z[half:].reshape(rows, modes))


def _driving_first_two(stroke: FourierStroke, rows: int) -> FourierStroke:
    """A two-row stroke of the phase and harmonic families for a robot of ``rows`` shape
    coordinates: the first two driven, the others held (zero rows)."""
    if rows == 2:
        return stroke
    pad = jnp.zeros((rows - 2, stroke.modes))
    return FourierStroke(
        cos=jnp.concatenate([stroke.cos, pad]), sin=jnp.concatenate([stroke.sin, pad])
    )


def _scaled(stroke: FourierStroke, s: jax.Array) -> FourierStroke:
    return FourierStroke(cos=s * stroke.cos, sin=s * stroke.sin)


def _power_scale(problem: Problem, robot, unit: FourierStroke) -> jax.Array:
    """Scale ``s`` with ``P(s * unit) = P0``: Newton on ``log s``, then one implicit step.

    The Newton iterates are constants for differentiation; the last step, taken with the frozen
    slope ``d log P / d log s``, carries the implicit-function derivative
    ``ds/dp = -s (d log P / dp) / (d log P / d log s)`` for every other input ``p``.
    """

    def log_power(robot, unit, eps, log_s):
        stroke = _scaled(unit, jnp.exp(log_s))
        res = simulate(robot, stroke, eps=eps, hydro=problem.hydro, samples=problem.samples)
        return jnp.log(res.power)

    target = jnp.log(problem.budget_value)
    frozen = jax.lax.stop_gradient((robot, unit, problem.eps))

    def frozen_log_power(log_s):
        return log_power(*frozen, log_s)

    def newton(step, carry):
        log_s, _ = carry
        value, slope = jax.jvp(frozen_log_power, (log_s,), (jnp.ones_like(log_s),))
        # the first step, from s = 1, takes the small-amplitude slope 2 (exact if P ~ s^2)
        # rather than the measured one: the same guess as a separate evaluation would give,
        # without a second copy of the simulation in the program
        slope = jnp.where(step == 0, 2.0, slope)
        return log_s - (value - target) / slope, slope

    # a loop rather than unrolled steps: the simulation is compiled once, not once per step
    log_s, slope = jax.lax.fori_loop(
        0, 1 + _POWER_NEWTON_STEPS, newton, (jnp.zeros_like(target), jnp.full_like(target, 2.0))
    )
    log_s, slope = jax.lax.stop_gradient((log_s, slope))
    return jnp.exp(log_s - (log_power(robot, unit, problem.eps, log_s) - target) / slope)


def decode(problem: Problem, params: dict[str, jax.Array]) -> tuple[Robot, FourierStroke]:
    """The robot and stroke that unconstrained ``params`` stand for.

    ``params`` holds (as applicable): ``"theta"`` with ``theta = pi * sigmoid(theta)``,
    ``"split"`` with ``beta = (pi/2) * sigmoid(split)``, ``"coefficients"`` (``2 m K``
    numbers, normalised and scaled to the budget), ``"Phi"`` and ``"rho"`` mapped into their
    boxes. The phase and harmonic strokes drive the first two of the robot's ``m`` shape
    coordinates and hold the others.
    """
    robot = _robot(problem, params)
    if problem.stroke == "fixed":
        return robot, problem.fixed_stroke
    if problem.stroke == "phase":
        theta = jnp.pi * jax.nn.sigmoid(params["theta"])
        return robot, _driving_first_two(harmonic_stroke(theta), _rows(problem))
    if problem.stroke == "harmonic":
        theta = jnp.pi * jax.nn.sigmoid(params["theta"])
        beta = 0.5 * jnp.pi * jax.nn.sigmoid(params["split"])
        a = problem.budget_value
        stroke = _harmonic(theta, a * jnp.cos(beta), a * jnp.sin(beta))
        return robot, _driving_first_two(stroke, _rows(problem))
    unit = _unit_fourier(params["coefficients"], problem.modes, _rows(problem))
    if problem.budget == "amplitude":
        return robot, _scaled(unit, problem.budget_value)
    return robot, _scaled(unit, _power_scale(problem, robot, unit))


class Evaluation(NamedTuple):
    """An objective evaluated at one point.

    Attributes:
        loss: the scaled quantity minimised (``-V``, ``V`` or ``-E`` over :attr:`Problem.scale`,
            or the objective's own loss, :meth:`~vswim.objectives.kinds.Objective.loss`, plus
            the clearance barrier if :attr:`Problem.min_clearance` is set); ``+inf`` where the
            stroke is infeasible (clearance, an arm length or the angle margin not positive at
            a sample).
        value: the objective itself, unscaled (``V`` in ``L omega``, ``E``, a rotation in
            rad, a pose error, an arc length per period in ``L``).
        drift, power, efficiency, efficiency_pull: of the decoded robot and stroke
            (:class:`vswim.SwimResult`).
        rotation, displacement: the lab-frame rotation ``dalpha`` (rad) and displacement
            ``d`` (``L``, shape ``(2,)``) of one period.
        circle_radius: the radius of the circle it swims on, ``inf`` where it does not turn
            (:func:`vswim.trajectory.circle_radius`).
        clearance: the smallest gap between sphere surfaces over the period (> 0 if feasible).
        min_arm: the smallest arm length over the period (> 0 if feasible).
        angle_margin: for the V-robot, the smallest of ``phi`` and ``pi - phi`` over the period
            (> 0 if feasible); ``pi / 2`` for robots without an angle.
        dissipative: whether the model dissipates at every sample
            (:func:`vswim.dynamics.is_dissipative`; the paper's first-order resistance does not
            at large ``delta`` with spheres close, where its drift has a pole).
    """

    loss: jax.Array
    value: jax.Array
    drift: jax.Array
    power: jax.Array
    efficiency: jax.Array
    efficiency_pull: jax.Array
    clearance: jax.Array
    min_arm: jax.Array
    angle_margin: jax.Array
    dissipative: jax.Array
    rotation: jax.Array
    displacement: jax.Array
    circle_radius: jax.Array


def evaluate(problem: Problem, params: dict[str, jax.Array]) -> Evaluation:
    """Decode ``params``, simulate, and return the objective with its ingredients."""
    robot, stroke = decode(problem, params)
    res: SwimResult = simulate(
        robot, stroke, eps=problem.eps, hydro=problem.hydro, samples=problem.samples
    )
    objective, settings = problem.kind, problem.settings
    value = objective.value(res, settings)
    scaled = objective.loss(value, res, settings, problem.scale)
    clearance = jnp.min(res.clearance)
    min_arm = jnp.min(res.arm_lengths)
    angle_margin = robot.angle_margin(res.shape)
    if problem.min_clearance > 0:
        scaled = scaled + _clearance_barrier(res.clearance, problem.min_clearance)
    dissipative = is_dissipative(res)
    feasible = (clearance > 0) & (min_arm > 0) & (angle_margin > 0) & dissipative
    return Evaluation(
        loss=jnp.where(feasible, scaled, jnp.inf),
        value=value,
        drift=res.drift,
        power=res.power,
        efficiency=res.efficiency,
        efficiency_pull=res.efficiency_pull,
        clearance=clearance,
        min_arm=min_arm,
        angle_margin=angle_margin,
        dissipative=dissipative,
        rotation=res.rotation,
        displacement=res.displacement,
        circle_radius=circle_radius(res),
    )


def _clearance_barrier(gaps: jax.Array, c: float) -> jax.Array:
    """``mean_j ((c - g_j) / g_j)^2`` over the samples with ``0 < g_j < c``: continuously
    differentiable, zero for ``g >= c``, unbounded as ``g -> 0``."""
    inside = (gaps < c) & (gaps > 0)
    safe = jnp.where(inside, gaps, c)  # no 1/0 in the branch that is not taken
    return jnp.mean(jnp.where(inside, ((c - safe) / safe) ** 2, 0.0))


def loss(problem: Problem, params: dict[str, jax.Array]) -> jax.Array:
    """The scaled objective to minimise (see :class:`Evaluation`)."""
    return evaluate(problem, params).loss


@needs_x64
def initial_parameters(problem: Problem, stroke: FourierStroke) -> dict[str, jax.Array]:
    """Unconstrained parameters reproducing ``stroke`` (as far as the family allows) and the
    problem's robot.

    ``"phase"`` and ``"harmonic"`` take the phase lag of mode 1 (clipped into ``(0, pi)``) and,
    for ``"harmonic"``, its amplitude split; ``"fourier"`` takes the coefficients as they are
    (the budget rescales them).
    """
    params: dict[str, jax.Array] = {}
    c, s = np.asarray(stroke.cos, dtype=float), np.asarray(stroke.sin, dtype=float)
    if problem.stroke in ("phase", "harmonic"):
        lag = np.angle(c[0, 0] - 1j * s[0, 0]) - np.angle(c[1, 0] - 1j * s[1, 0])
        theta = float(np.clip(np.mod(lag, 2 * np.pi), 1e-3, np.pi - 1e-3))
        params["theta"] = jax.device_put(np.log(theta / (np.pi - theta)))
        if problem.stroke == "harmonic":
            a1, a2 = np.hypot(c[0, 0], s[0, 0]), np.hypot(c[1, 0], s[1, 0])
            beta = float(np.clip(np.arctan2(a2, a1), 1e-3, np.pi / 2 - 1e-3))
            params["split"] = jax.device_put(np.log(beta / (np.pi / 2 - beta)))
    elif problem.stroke == "fourier":
        cos = np.zeros((_rows(problem), problem.modes))
        sin = np.zeros((_rows(problem), problem.modes))
        k = min(problem.modes, c.shape[1])
        cos[:, :k], sin[:, :k] = c[:, :k], s[:, :k]
        z = np.concatenate([cos.ravel(), sin.ravel()])
        if not np.any(z):
            raise ParameterError(
                "stroke_coefficients",
                "the initial stroke has all coefficients zero: it has no direction",
            )
        params["coefficients"] = jax.device_put(z)
    robot = problem.robot
    for name in problem.geometry:
        bounds = np.asarray(getattr(problem, f"{name}_bounds"), dtype=float)
        value = float(getattr(robot, name))
        lo, hi = (float(b) for b in bounds)
        if not lo < value < hi:
            raise ParameterError(
                f"{name}_bounds",
                f"the robot's {name} = {value} lies outside {name}_bounds [{lo}, {hi}]",
            )
        log = type(robot).geometry[name] == "log"
        params[name] = _initial_logit(np.log(value) if log else np.float64(value), bounds, log)
    return params


def _geometry_logit(x: jax.Array, bounds: jax.Array, log: bool) -> jax.Array:
    """The unconstrained parameter of a geometry value ``x`` in ``bounds`` (``x`` and the
    bounds' logarithms for a ``"log"`` parameter)."""
    return _logit_between(x, jnp.log(bounds) if log else bounds)


#: :func:`_geometry_logit` as one program (applied eagerly, each of its operations would
#: compile one).
_initial_logit = at_the_edge(_geometry_logit, static_argnums=2)


@needs_x64
def random_parameters(problem: Problem, key: jax.Array, starts: int) -> dict[str, jax.Array]:
    """``starts`` random starting points (leading axis), spread over the whole feasible box:

    ``theta`` and ``beta`` uniform in their ranges, Fourier coefficients standard normal,
    ``Phi`` uniform and ``rho`` log-uniform in their boxes.
    """
    keys = dict(
        zip(("theta", "split", "coefficients", "Phi", "rho"), jax.random.split(key, 5), strict=True)
    )
    params: dict[str, jax.Array] = {}

    def uniform_logit(name):
        t = jax.random.uniform(keys[name], (starts,), minval=0.02, maxval=0.98)
        return jnp.log(t) - jnp.log1p(-t)

    if problem.stroke in ("phase", "harmonic"):
        params["theta"] = uniform_logit("theta")
    if problem.stroke == "harmonic":
        params["split"] = uniform_logit("split")
    if problem.stroke == "fourier":
        params["coefficients"] = jax.random.normal(
            keys["coefficients"], (starts, 2 * _rows(problem) * problem.modes)
        )
    for name in problem.geometry:
        params[name] = uniform_logit(name)
    return params


def asymptotic_reference(problem: Problem, robot: Robot) -> dict[str, Any] | None:
    """The small-amplitude optimum of ``problem`` at ``robot``'s geometry, where one is known.

    Returns ``None`` or a dict with ``"value"`` (the objective, unscaled, comparable with
    :attr:`Evaluation.value`), ``"formula"`` and, where the optimal stroke is known, ``"theta"``
    (phase lag of mode 1) and ``"beta"`` (amplitude split). Leading order in ``eps`` and
    ``delta``, from the robot's :meth:`~vswim.robots.Robot.small_amplitude_optimum`; the
    geometry is taken as given (for co-design, pass the optimised robot: the reference is then
    the best stroke at that geometry). Under a model the robots' closed forms do not describe
    (:attr:`vswim.hydro.Model.closed_forms` false: a wall), the certificate of
    :func:`vswim.small_amplitude.problem_optimum`, from the exact solve, whatever the robot.
    For ``efficiency_pull``, that of ``efficiency`` times ``D / (sum R)``
    (:func:`vswim.small_amplitude.pulled_reference`).
    """
    if problem.kind.quantity == "efficiency_pull":
        from vswim.small_amplitude import pulled_reference

        return pulled_reference(problem, robot, asymptotic_reference)
    if not problem.hydro.closed_forms:
        from vswim.small_amplitude import problem_optimum

        return problem_optimum(problem, robot)
    return robot.small_amplitude_optimum(problem)
