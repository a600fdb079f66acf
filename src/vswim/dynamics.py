"""One period of a planar body of spheres running a prescribed stroke.

For a shape ``q(tau) = q0 + eps q~(tau)`` the sphere centres are ``x_nu = c + Rot(alpha) b_nu(q)``
with ``c`` the body origin, ``alpha`` the heading and ``b_nu`` the body-frame positions of the
robot. At each of ``N`` uniform phases the force- and torque-free balance
(:mod:`vswim.balance`) gives the body velocity ``w = (U_x, U_y, Omega)``, the multipliers of the
shape constraints (for the V-robot the arm tension ``f`` and the bending moment ``g`` of eqs.
Lagr-contstr ... eqns-main-final) and the power; the period means give the drift, power and
efficiency, and the lab-frame path follows from ``w`` mode by mode. Period means converge
spectrally for a smooth stroke. Units: time in ``1/omega`` (so ``t = tau``), lengths in ``L``,
forces in ``6 pi eta R_char L omega`` (docs/model.md §1).
"""

from __future__ import annotations

import operator
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim import _aot as aot
from vswim import hydro as hydro_models
from vswim._checks import (
    ParameterError,
    ParameterTypeError,
    as_float64,
    check_range,
    is_concrete,
    require_x64,
)
from vswim._compile import jit
from vswim.balance import Instant, instantaneous
from vswim.hydro import Model, ModelLike
from vswim.hydro.base import pair_separations, sphere_pairs
from vswim.robots.base import Robot, sphere_radii
from vswim.stroke import FourierStroke, ShapeSamples, sample_times, synthesise

__all__ = [
    "BOUNDARY_FIELDS",
    "Instant",
    "ModelBreakdownError",
    "StrokeInfeasibleError",
    "SwimResult",
    "is_dissipative",
    "pull_drag",
    "simulate",
]


class StrokeInfeasibleError(ParameterError):
    """A stroke makes two spheres overlap, or an arm length non-positive, at some instant
    (``parameter``: ``"eps"``, the amplitude that makes it so)."""

    def __init__(self, message: str) -> None:
        super().__init__("eps", message)


class ModelBreakdownError(ParameterError):
    """The hydrodynamic model is not dissipative (its resistance is not positive definite) at
    some instant of the stroke, so what it predicts there is not physics (``parameter``:
    ``"hydro"``)."""

    def __init__(self, message: str) -> None:
        super().__init__("hydro", message)


class SwimResult(NamedTuple):
    """One period of swimming, sampled at ``N`` uniform phases.

    Scalars (float64): ``drift`` ``V = <U_x>`` (units ``L omega``; for robots that do not turn,
    the mean velocity of every point of the body), ``power`` ``P = <-sum F . v>`` (units
    ``6 pi eta R_char L^2 omega^2``), Lighthill ``efficiency`` ``E = (sum_nu R_nu) V^2 / P``
    (against the drag of isolated spheres), ``efficiency_pull`` ``E_pull = D V^2 / P`` (against
    the drag of the rigid robot, interactions included) and ``pull_drag`` ``D``, the force that
    pulls the robot frozen in its mean shape ``q0`` rigidly along ``x`` at unit speed (units
    ``6 pi eta R_char``; :func:`pull_drag`, docs/model.md §1). Both efficiencies are
    dimensionless and 0 for a stroke of zero amplitude.

    Time series, leading axis ``N``: ``tau``; ``shape`` ``q`` and ``shape_rate`` ``dq/dtau``,
    ``(N, m)``; ``body_velocity`` ``(U_x, U_y, Omega)`` in the body frame, ``(N, 3)``;
    ``multipliers`` ``(N, m)`` (V-robot: arm tension ``f``, bending moment ``g``);
    ``forces`` on the spheres in the body frame, ``(N, n, 2)``; ``instantaneous_power``, ``(N,)``;
    ``positions`` of the sphere centres in the lab frame, starting from the body origin at
    ``(0, 0)`` with heading 0, ``(N, n, 2)``; ``heading`` ``alpha``, ``(N,)``; ``clearance``,
    the smallest gap ``|x_nu - x_mu| - a_nu - a_mu`` between sphere surfaces, ``(N,)``;
    ``arm_lengths``, ``(N, number of arms)``; ``drag``, the force that drags the frozen shape
    rigidly along ``x`` at unit speed, ``(N,)``; ``definiteness``, ``(N,)``, positive where the
    model dissipates for every motion of the shape (see :class:`Instant`).

    Over the whole period: ``displacement`` of the body origin, ``(2,)``, and ``rotation``.

    Near a wall (:data:`BOUNDARY_FIELDS`; ``None`` in unbounded fluid, docs/model.md §7):
    ``normal_force``, ``(N, n)``, the normal friction force on each sphere of the robot held
    in its plane (positive: the fluid pushes it away from the wall; the holding force is its
    negative), and ``normal_velocity``, ``(N, n)``, the normal velocity each sphere would take
    if released with the same in-plane forces (positive: away from the wall). ``clearance``
    then also counts the gap between the wall and the sphere surfaces.
    """

    drift: jax.Array
    power: jax.Array
    efficiency: jax.Array
    efficiency_pull: jax.Array
    pull_drag: jax.Array
    tau: jax.Array
    shape: jax.Array
    shape_rate: jax.Array
    body_velocity: jax.Array
    multipliers: jax.Array
    forces: jax.Array
    instantaneous_power: jax.Array
    positions: jax.Array
    heading: jax.Array
    clearance: jax.Array
    arm_lengths: jax.Array
    drag: jax.Array
    definiteness: jax.Array
    displacement: jax.Array
    rotation: jax.Array
    normal_force: jax.Array | None = None
    normal_velocity: jax.Array | None = None


#: The fields of :class:`SwimResult` that only a model with a boundary (a wall) fills; they are
#: ``None`` in unbounded fluid.
BOUNDARY_FIELDS: tuple[str, ...] = ("normal_force", "normal_velocity")


def _clearance(robot: Robot, b: jax.Array, model: Model) -> jax.Array:
    a = robot.physical_radii()
    nu, mu = sphere_pairs(b.shape[0])
    gap = jnp.min(pair_separations(b)[1] - a[nu] - a[mu])
    wall = model.boundary_clearance(a)
    return gap if wall is None else jnp.minimum(gap, wall)


def _phase_integral(rate_hat: jax.Array, shift: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``int_0^tau exp(i shift s) f(s) ds`` at the sample phases ``tau_j`` and at ``2 pi``,
    for ``f`` given by its FFT ``rate_hat / N``.

    Exact for a trigonometric polynomial of degree below ``N / 2``: each mode ``exp(i k s)``
    integrates to ``(exp(i mu tau) - 1) / (i mu)`` with ``mu = k + shift`` (``tau`` when
    ``mu = 0``). Since ``exp(i mu tau_j) = exp(i shift tau_j) exp(i k tau_j)``, the sum over
    modes is one inverse FFT: ``O(N log N)``. The Nyquist mode of an even ``N`` is dropped.
    """
    n = rate_hat.shape[0]
    k_np = np.fft.fftfreq(n, d=1.0 / n)
    keep = jnp.asarray(np.abs(k_np) < n / 2, dtype=jnp.float64)
    c = keep * rate_hat / n
    mu = jnp.asarray(k_np) + shift
    small = jnp.abs(mu) < 1e-9
    d = jnp.where(small, 0.0, c / (1j * jnp.where(small, 1.0, mu)))
    # modes with mu ~ 0 integrate to tau + i mu tau^2 / 2
    linear = jnp.sum(jnp.where(small, c, 0.0))
    quadratic = 0.5j * jnp.sum(jnp.where(small, c * mu, 0.0))
    tau = sample_times(n)
    d_sum = jnp.sum(d)
    at_samples = (
        jnp.exp(1j * shift * tau) * (n * jnp.fft.ifft(d)) - d_sum
        + linear * tau + quadratic * tau**2
    )  # fmt: skip
    period = 2.0 * np.pi
    at_period = jnp.expm1(1j * shift * period) * d_sum + linear * period + quadratic * period**2
    return at_samples, at_period


def _lab_frame(b: jax.Array, w: jax.Array, tau: jax.Array):
    """Heading, origin path and sphere positions in the lab frame from body-frame velocities
    sampled at the uniform phases ``tau``."""
    n = tau.shape[0]
    omega_hat = jnp.fft.fft(w[:, 2])
    mean_rate = jnp.real(omega_hat[0]) / n
    heading = jnp.real(_phase_integral(omega_hat, jnp.zeros(()))[0])
    # With alpha = mean_rate * tau + alpha~, the lab velocity exp(i alpha) u is
    # exp(i mean_rate tau) times the periodic exp(i alpha~) u, integrated mode by mode.
    periodic = jnp.exp(1j * (heading - mean_rate * tau)) * (w[:, 0] + 1j * w[:, 1])
    origin, end = _phase_integral(jnp.fft.fft(periodic), mean_rate)
    spheres = origin[:, None] + jnp.exp(1j * heading)[:, None] * (b[..., 0] + 1j * b[..., 1])
    positions = jnp.stack([jnp.real(spheres), jnp.imag(spheres)], axis=-1)
    displacement = jnp.stack([jnp.real(end), jnp.imag(end)])
    return heading, positions, displacement, 2.0 * np.pi * mean_rate


def lighthill_efficiency(radii_sum: jax.Array, drift: jax.Array, power: jax.Array) -> jax.Array:
    """``E = C V^2 / P``: the power ``C V^2`` to drag the robot at ``V`` over the power spent,
    for a drag coefficient ``C`` (units ``6 pi eta R_char``): ``sum_nu R_nu`` (isolated spheres)
    or the rigid robot's :func:`pull_drag` ``D``.

    A stroke of zero amplitude neither swims nor spends power; its efficiency is taken as 0.
    """
    spends = power > 0
    return jnp.where(spends, radii_sum * drift**2 / jnp.where(spends, power, 1.0), 0.0)


def _pull_drag(robot: Robot, model: Model) -> jax.Array:
    q0 = robot.reference_shape()
    return instantaneous(robot, q0, jnp.zeros_like(q0), model).drag


def pull_drag(robot: Robot, hydro: ModelLike = "paper") -> jax.Array:
    """``D = e_x . T^T R T e_x`` at the mean shape ``q0`` (:meth:`~vswim.robots.Robot.
    reference_shape`): the force along ``x`` that pulls the robot, frozen in ``q0``, rigidly
    along ``x`` at unit speed without rotating, hydrodynamic interactions included (units
    ``6 pi eta R_char``, so that spheres without interactions give ``D = sum_nu R_nu``).

    ``T`` holds the rigid modes of the spheres at ``b(q0)`` (:func:`vswim.balance.rigid_modes`)
    and ``R`` is the resistance of the model ``hydro`` (the inverse of its mobility; near a wall,
    of the spheres held in their plane): :attr:`vswim.Instant.drag` at ``q0``. The lateral force
    and torque that hold the heading do no work, so ``D V^2`` is the power of pulling at ``V``.
    Pulled by a force alone, free to drift sideways and rotate, the robot would take no more,
    ``1 / [(T^T R T)^-1]_xx`` for the ``x``-velocity of its origin (which then depends on the
    choice of origin); for a robot mirror symmetric about ``x`` (the V-robot, linear chains)
    ``T^T R T`` does not couple ``U_x`` to ``U_y`` and ``Omega`` and the two agree
    (docs/model.md §1). Scalar float64, traceable and differentiable in every parameter of
    ``robot`` and ``hydro``.
    """
    require_x64("vswim.pull_drag")
    if not isinstance(robot, Robot):
        raise ParameterTypeError(
            "robot", f"robot must be a vswim.robots.Robot, got {type(robot).__name__}"
        )
    return _pull_drag(robot, hydro_models.get(hydro))


def _simulate(robot: Robot, stroke: FourierStroke, eps: jax.Array, hydro: Model, samples: int):
    shape = synthesise(robot.reference_shape(), stroke, eps, samples)
    inst = jax.vmap(lambda q, dq: instantaneous(robot, q, dq, hydro))(shape.q, shape.q_rate)
    return _period(robot, hydro, shape, inst)


def _period(robot: Robot, hydro: Model, shape: ShapeSamples, inst: Instant) -> SwimResult:
    """The :class:`SwimResult` of the instants ``inst`` at the samples ``shape``."""
    b = jax.vmap(robot.body_positions)(shape.q)
    heading, positions, displacement, rotation = _lab_frame(b, inst.body_velocity, shape.tau)
    drift = jnp.mean(inst.body_velocity[:, 0])
    power = jnp.mean(inst.power)
    drag0 = _pull_drag(robot, hydro)
    return SwimResult(
        drift=drift,
        power=power,
        efficiency=lighthill_efficiency(jnp.sum(robot.drag_radii()), drift, power),
        efficiency_pull=lighthill_efficiency(drag0, drift, power),
        pull_drag=drag0,
        tau=shape.tau,
        shape=shape.q,
        shape_rate=shape.q_rate,
        body_velocity=inst.body_velocity,
        multipliers=inst.multipliers,
        forces=inst.forces,
        instantaneous_power=inst.power,
        positions=positions,
        heading=heading,
        clearance=jax.vmap(lambda x: _clearance(robot, x, hydro))(b),
        arm_lengths=jax.vmap(robot.arm_lengths)(shape.q),
        drag=inst.drag,
        definiteness=inst.definiteness,
        displacement=displacement,
        rotation=rotation,
        normal_force=inst.normal_forces,
        normal_velocity=inst.normal_velocities,
    )


_simulate_jit = jit(_simulate, static_argnames="samples")


def simulate(
    robot: Robot,
    stroke: FourierStroke,
    *,
    eps: float | jax.Array,
    hydro: ModelLike = "paper",
    samples: int = 256,
) -> SwimResult:
    """Simulate one period of ``robot`` running ``stroke`` at amplitude ``eps``.

    The shape is ``q(tau) = q0 + eps * q~(tau)`` (see :mod:`vswim.stroke`). At each of
    ``samples`` uniform phases the force- and torque-free motion is solved exactly within the
    hydrodynamic model ``hydro`` (:mod:`vswim.hydro`); the period means give the drift, power
    and efficiency. Jittable (``samples`` static), vmappable over robots, strokes and model
    parameters, differentiable in every float input.

    Args:
        robot: any :class:`vswim.robots.Robot` (:class:`~vswim.VRobot`,
            :class:`~vswim.LinearRobot`, ...).
        stroke: the shape oscillation, a :class:`~vswim.FourierStroke` with one row per shape
            coordinate of the robot and ``K`` modes.
        eps: stroke amplitude ``eps >= 0`` (units of ``L`` for lengths, radians for angles).
        hydro: a :class:`vswim.hydro.Model` or the name of one (``"paper"``, ``"oseen"``,
            ``"rpy"``, ``"wall"``, ``"blake"``; a name stands for the model with its default
            parameters: ``vswim.hydro.Wall(height=0.5)`` for another height).
        samples: number ``N >= 2 K + 1`` of uniform phases per period. ``2 K + 1`` resolves
            the stroke, not the drift: the integrand ``U_x(q, dq/dtau)`` is a nonlinear
            function of the stroke with harmonics beyond ``K``, which alias onto the mean
            (at ``K = 32``, ``N = 65`` the drift is off by ~0.2%). The period means converge
            spectrally in ``N``; take ``N >= 8 K`` and check by doubling it.

    Raises:
        PrecisionError: JAX's x64 mode is off.
        ValueError: an argument is out of range (the message names it; ``height``: a wall
            not below every sphere's surface).
        StrokeInfeasibleError: with concrete inputs, two spheres overlap or an arm length is
            non-positive at some sample.
        ModelBreakdownError: with concrete inputs, the model is not dissipative at some sample
            (:func:`is_dissipative`). Under ``jit``/``vmap`` check ``result.clearance > 0``,
            ``result.arm_lengths > 0`` and :func:`is_dissipative` instead.
    """
    require_x64("vswim.simulate")
    model = hydro_models.get(hydro)
    if not isinstance(robot, Robot):
        raise ParameterTypeError(
            "robot", f"robot must be a vswim.robots.Robot, got {type(robot).__name__}"
        )
    if not isinstance(stroke, FourierStroke):
        raise ParameterTypeError(
            "stroke", f"stroke must be a FourierStroke, got {type(stroke).__name__}"
        )
    rows = len(robot.shape_names)
    if stroke.cos.shape[0] != rows:
        raise ParameterError(
            "stroke",
            f"the {robot.title} has {rows} shape coordinates ({', '.join(robot.shape_names)}), "
            f"so the stroke needs {rows} rows of coefficients, got {stroke.cos.shape[0]}",
        )
    try:
        samples = operator.index(samples)
    except TypeError:
        raise ParameterTypeError(
            "samples", f"samples must be an integer, got {samples!r}"
        ) from None
    if samples < 2 * stroke.modes + 1:
        raise ParameterError(
            "samples",
            f"samples must be at least 2 K + 1 = {2 * stroke.modes + 1} to resolve a stroke of "
            f"K = {stroke.modes} modes, got {samples}",
        )
    for name, value in robot.parameters().items():
        if is_concrete(value) and jnp.ndim(value) != robot.parameter_ndim.get(name, 0):
            raise ParameterError(
                name,
                f"robot.{name} must be a single value, got shape {jnp.shape(value)}; to simulate "
                "a batch of robots, jax.vmap over them",
            )
    for name, value in model.parameters().items():
        if is_concrete(value) and jnp.ndim(value) != 0:
            raise ParameterError(
                name,
                f"hydro.{name} must be a single value, got shape {jnp.shape(value)}; to simulate "
                "a batch of models, jax.vmap over them",
            )
    if all(is_concrete(x) for x in jax.tree_util.tree_leaves((robot, model))):
        model.check_spheres(sphere_radii(robot)[1])
    eps = as_float64("eps", eps)
    check_range("eps", eps, low=0.0, low_open=False)
    if eps.shape != ():
        raise ParameterError(
            "eps", f"eps must be a scalar, got shape {eps.shape}; vmap over it instead"
        )
    result = aot.call(_simulate_jit, "simulate", robot, stroke, eps, model, samples=samples)
    leaves = jax.tree_util.tree_leaves((robot, stroke, eps, model))
    if all(is_concrete(x) for x in leaves):
        _check_feasible(robot, result, model)
    return result


def is_dissipative(result: SwimResult) -> jax.Array:
    """Whether the model dissipates at every sample: its matrix, restricted to the motions the
    robot can make, is positive definite (``result.definiteness > 0``). Where it is not (the
    paper's first-order resistance at large ``delta`` with spheres close, for instance) the
    drift is not physics: the drag of some motion vanishes and the drift has a pole nearby."""
    return jnp.min(result.definiteness) > 0


def _check_feasible(robot: Robot, result: SwimResult, model: Model) -> None:
    """Raise :class:`StrokeInfeasibleError`, :class:`ModelBreakdownError` or
    ``FloatingPointError`` for a bad concrete result."""
    arms = np.asarray(result.arm_lengths)
    if np.any(arms <= 0):
        j, i = np.unravel_index(np.argmin(arms), arms.shape)
        raise StrokeInfeasibleError(
            f"the stroke makes arm {i} non-positive (length {arms[j, i]:.4g}) at tau = "
            f"{float(result.tau[j]):.4g}; arm lengths must stay > 0: reduce eps or the "
            "amplitude of the length coefficients"
        )
    clearance = np.asarray(result.clearance)
    if np.any(clearance <= 0):
        k = int(np.argmin(clearance))
        raise StrokeInfeasibleError(
            f"the stroke makes spheres overlap (gap {clearance[k]:.4g} L between surfaces) at "
            f"tau = {float(result.tau[k]):.4g}; sphere centres must stay farther apart than the "
            "sum of their radii a = (2 delta / 3) R: reduce eps or delta, or open the angle Phi"
        )
    for name in ("drift", "power", "efficiency", "efficiency_pull"):
        if not np.isfinite(float(getattr(result, name))):
            raise FloatingPointError(f"simulate produced a non-finite {name}; please report this")
    margin = np.asarray(result.definiteness)
    if not np.min(margin) > 0:  # is_dissipative, in NumPy: no program compiled for it
        k = int(np.argmin(margin))
        # a large matrix reports -inf where its Cholesky factorisation fails (vswim._linalg)
        pivot = (
            f"smallest pivot {margin[k]:.4g}" if np.isfinite(margin[k]) else "no Cholesky factor"
        )
        raise ModelBreakdownError(
            f"the {model.name!r} model is not dissipative for this robot and stroke at tau = "
            f"{float(result.tau[k]):.4g} (its matrix is not positive definite: {pivot}) at "
            f"delta = {float(robot.delta):.4g} with spheres this close, so its drift is "
            f"meaningless; {model.breakdown_hint}"
        )
