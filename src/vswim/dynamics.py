"""Constrained Stokes dynamics of a planar body of spheres with a prescribed stroke.

At zero Reynolds number and with massless spheres and arms the dynamics is instantaneous and
linear. For a shape ``q(tau)`` the sphere centres are ``x_nu = c + Rot(alpha) b_nu(q)`` with
``c`` the body origin, ``alpha`` the heading and ``b_nu`` the body-frame positions of the robot.
In the body frame (``alpha = 0``, ``c = 0``) the sphere velocities are

    v = T w + J dq/dtau,    w = (U_x, U_y, Omega),

with ``T`` the rigid-body modes (two translations and a rotation about the body origin) and
``J = db/dq``. The shape is enforced by the arms, so the only unknowns are ``w`` and the
Lagrange multipliers of the shape constraints (for the V-robot the arm tension ``f`` and the
bending moment ``g`` of eqs. Lagr-contstr ... eqns-main-final). With friction ``F = -R v``:

    T^T F = 0                      (no net force nor torque: generalised forces of X, Y, alpha)
    lambda = -J^T F                (multipliers: Q_alpha + lambda_alpha = 0 for shape coordinates)
    P = -F . v = lambda . dq/dtau  (power delivered by the arms)

Period means over ``N`` uniform samples converge spectrally for a smooth stroke. Units: time in
``1/omega`` (so ``t = tau``), lengths in ``L``, forces in ``6 pi eta R_char L omega``.
"""

from __future__ import annotations

import dataclasses
import itertools
import operator
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import as_float64, check_range, is_concrete, needs_x64, require_x64
from vswim._linalg import smallest_pivot, solve_small
from vswim.geometry import LinearRobot, Robot, VRobot, physical_radii
from vswim.hydrodynamics import (
    check_model,
    coupling_matrix,
    pair_coefficients,
    self_coefficient,
)
from vswim.stroke import FourierStroke, sample_times, synthesise

__all__ = [
    "Instant",
    "ModelBreakdownError",
    "StrokeInfeasibleError",
    "SwimResult",
    "instantaneous",
    "instantaneous_general",
    "is_dissipative",
    "mirror_instantaneous",
    "simulate",
]


class StrokeInfeasibleError(ValueError):
    """A stroke makes two spheres overlap, or an arm length non-positive, at some instant."""


class ModelBreakdownError(ValueError):
    """The hydrodynamic model is not dissipative (its resistance is not positive definite) at
    some instant of the stroke, so what it predicts there is not physics."""


class Instant(NamedTuple):
    """Solution of the instantaneous force and torque balance at one shape.

    Attributes:
        body_velocity: ``w = (U_x, U_y, Omega)`` of the body origin, in the body frame.
        velocities: sphere velocities ``v_nu``, shape ``(n, 2)``.
        forces: hydrodynamic friction forces ``F_nu`` on the spheres, shape ``(n, 2)``.
        multipliers: ``lambda = -J^T F``, one per shape coordinate (V-robot: ``(f, g)``).
        power: ``-sum_nu F_nu . v_nu``, the rate of work of the arms on the fluid.
        drag: the force that drags the frozen shape rigidly along ``x`` at unit speed,
            ``e_x . T^T R T e_x``; positive for any dissipative model.
        definiteness: the smallest pivot of the elimination of the model matrix restricted to
            the motions the robot can make (:func:`vswim._linalg.smallest_pivot`; the V-robot's
            mirror-symmetric motions, the linear robot's axial ones, any motion otherwise):
            positive exactly when the model dissipates power for every such motion.
    """

    body_velocity: jax.Array
    velocities: jax.Array
    forces: jax.Array
    multipliers: jax.Array
    power: jax.Array
    drag: jax.Array
    definiteness: jax.Array


class SwimResult(NamedTuple):
    """One period of swimming, sampled at ``N`` uniform phases.

    Scalars (float64): ``drift`` ``V = <U_x>`` (units ``L omega``; for robots that do not turn,
    the mean velocity of every point of the body), ``power`` ``P = <-sum F . v>`` (units
    ``6 pi eta R_char L^2 omega^2``) and Lighthill ``efficiency`` ``E = (sum_nu R_nu) V^2 / P``.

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
    """

    drift: jax.Array
    power: jax.Array
    efficiency: jax.Array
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


def rigid_modes(b: jax.Array) -> jax.Array:
    """Sphere velocities of unit ``U_x``, ``U_y`` and ``Omega`` (about the origin), ``(2n, 3)``."""
    ones, zeros = jnp.ones(b.shape[0]), jnp.zeros(b.shape[0])
    ux = jnp.stack([ones, zeros], axis=1).reshape(-1)
    uy = jnp.stack([zeros, ones], axis=1).reshape(-1)
    omega = jnp.stack([-b[:, 1], b[:, 0]], axis=1).reshape(-1)
    return jnp.stack([ux, uy, omega], axis=1)


@needs_x64
def instantaneous(robot: Robot, q: jax.Array, q_rate: jax.Array, hydro: str) -> Instant:
    """Solve the force- and torque-free motion of ``robot`` at shape ``q``, rate ``q_rate``.

    The symmetric V-robot takes the closed form of :func:`mirror_instantaneous`, the linear
    robot the ``3 x 3`` solve of :func:`collinear_instantaneous`, any other robot the general
    solve :func:`instantaneous_general`. All give the same numbers.
    """
    if isinstance(robot, VRobot):
        return mirror_instantaneous(robot, q, q_rate, hydro)
    if isinstance(robot, LinearRobot):
        return collinear_instantaneous(robot, q, q_rate, hydro)
    return instantaneous_general(robot, q, q_rate, hydro)


def instantaneous_general(robot: Robot, q: jax.Array, q_rate: jax.Array, hydro: str) -> Instant:
    """Force- and torque-free motion of any planar robot from the full ``2n x 2n`` model matrix.

    Solves ``T^T R (T w + v_shape) = 0`` for ``w = (U_x, U_y, Omega)``, with ``R`` the paper's
    resistance or the inverse of the ``oseen``/``rpy`` mobility (:mod:`vswim.hydrodynamics`).
    """
    b, v_shape = jax.jvp(robot.body_positions, (q,), (q_rate,))
    matrix = coupling_matrix(hydro, b, robot.drag_radii(), robot.delta)
    modes = rigid_modes(b)
    v_shape = v_shape.reshape(-1)
    # R [T | v_shape]: a product for the paper's resistance, a solve for a mobility
    rhs = jnp.concatenate([modes, v_shape[:, None]], axis=1)
    r_rhs = matrix @ rhs if hydro == "paper" else solve_small(matrix, rhs)
    balance = modes.T @ r_rhs  # T^T R [T | v_shape]
    w = solve_small(balance[:, :3], -balance[:, 3:])[:, 0]
    forces = -(r_rhs[:, :3] @ w + r_rhs[:, 3])
    v = modes @ w + v_shape
    _, pullback = jax.vjp(robot.body_positions, q)
    (j_t_f,) = pullback(forces.reshape(b.shape))
    return Instant(
        body_velocity=w,
        velocities=v.reshape(b.shape),
        forces=forces.reshape(b.shape),
        multipliers=-j_t_f,
        power=-(forces @ v),
        drag=balance[0, 0],
        definiteness=smallest_pivot(matrix),
    )


def collinear_instantaneous(
    robot: LinearRobot, q: jax.Array, q_rate: jax.Array, hydro: str
) -> Instant:
    """Force- and torque-free motion of the linear robot from its ``3 x 3`` axial system.

    With the spheres on the ``x`` axis every pair has ``n = e_x``, so the model matrix does not
    couple ``x`` to ``y`` and the stroke moves the spheres along ``x`` only: ``U_y = Omega = 0``
    and only the axial block ``X`` (``X_nu,nu = s_nu``, ``X_nu,mu = (alpha + beta) / r``)
    matters. With ``K = X`` (``paper``) or ``K = X^-1`` (``oseen``, ``rpy``) the axial forces
    are ``F = -K v`` and ``U_x = -(1 . K v_shape) / (1 . K 1)``.
    """
    x, v_shape = jax.jvp(lambda q: robot.body_positions(q)[:, 0], (q,), (q_rate,))
    drag_radii = robot.drag_radii()
    n = x.shape[0]
    rows = [[self_coefficient(hydro, drag_radii[nu]) if nu == mu else None for mu in range(n)]
            for nu in range(n)]  # fmt: skip
    for nu, mu in itertools.combinations(range(n), 2):
        dist = jnp.abs(x[mu] - x[nu])
        alpha, beta = pair_coefficients(hydro, dist, drag_radii[nu], drag_radii[mu], robot.delta)
        rows[nu][mu] = rows[mu][nu] = (alpha + beta) / dist
    matrix = jnp.stack([jnp.stack(row) for row in rows])
    rhs = jnp.stack([jnp.ones_like(v_shape), v_shape], axis=1)
    k_rhs = matrix @ rhs if hydro == "paper" else solve_small(matrix, rhs)
    drag = jnp.sum(k_rhs[:, 0])
    ux = -jnp.sum(k_rhs[:, 1]) / drag
    axial = -(ux * k_rhs[:, 0] + k_rhs[:, 1])
    v = ux + v_shape
    zero = jnp.zeros_like(axial)
    forces = jnp.stack([axial, zero], axis=1)
    _, pullback = jax.vjp(robot.body_positions, q)
    (j_t_f,) = pullback(forces)
    return Instant(
        body_velocity=jnp.stack([ux, zero[0], zero[0]]),
        velocities=jnp.stack([v, zero], axis=1),
        forces=forces,
        multipliers=-j_t_f,
        power=-(axial @ v),
        drag=drag,
        definiteness=smallest_pivot(matrix),
    )


def mirror_instantaneous(robot: VRobot, q: jax.Array, q_rate: jax.Array, hydro: str) -> Instant:
    """Force- and torque-free motion of the V-robot in closed form, by its mirror symmetry.

    The V-robot and its stroke are symmetric under ``y -> -y`` with spheres 1 and 2 swapped, so
    ``U_y = Omega = 0`` and every velocity and force field lies in the 3-dimensional symmetric
    subspace ``s = (a, b, c)``: ``v_0 = (a, 0)``, ``v_1 = (b, c)``, ``v_2 = (b, -c)``. With
    ``E`` its embedding in the ``6``-vectors and ``D = E^T E = diag(1, 2, 2)``, the model
    matrix ``X`` reduces to the arrowhead ``G = E^T X E`` (``G_bc = 0``), and the friction is
    ``D f = -K s`` with ``K = G`` (``paper``, a resistance) or ``K = D G^-1 D`` (``oseen``,
    ``rpy``, a mobility). Force balance along ``x`` with ``h = (1, 1, 0)`` (unit ``U_x``) gives

        U_x = -(h . K s_shape) / (h . K h),    s_shape = (0, dx_1/dtau, dy_1/dtau),

    a handful of elementwise operations per sample instead of a ``6 x 6`` solve.
    """
    l, phi = q[0], q[1]
    dl, dphi = q_rate[0], q_rate[1]
    # one complex exponential rather than jnp.cos and jnp.sin: XLA then evaluates the pair once
    # per sample in a gradient too, instead of copying it into every fused kernel (3x cheaper)
    rotation = jnp.exp(1j * phi)
    cos, sin = jnp.real(rotation), jnp.imag(rotation)
    u = dl * cos - l * sin * dphi  # velocity of sphere 1 relative to sphere 0
    w = dl * sin + l * cos * dphi
    radii = robot.drag_radii()
    r0, r1 = radii[0], radii[1]
    # |r| for the pairs (0, 1) = (0, 2) and (1, 2); n n^T does not depend on the orientation
    d01, d12 = jnp.abs(l), 2.0 * jnp.abs(l * sin)
    alpha01, beta01 = pair_coefficients(hydro, d01, r0, r1, robot.delta)
    alpha12, beta12 = pair_coefficients(hydro, d12, r1, r1, robot.delta)
    s1 = self_coefficient(hydro, r1)
    g_aa = self_coefficient(hydro, r0)
    g_ab = 2.0 * (alpha01 + beta01 * cos**2) / d01
    g_ac = 2.0 * beta01 * cos * sin / d01
    g_bb = 2.0 * s1 + 2.0 * alpha12 / d12
    g_cc = 2.0 * s1 - 2.0 * (alpha12 + beta12) / d12
    # the arrowhead's last pivot, eliminated in the order (b, c, a)
    schur = g_aa - g_ab**2 / g_bb - g_ac**2 / g_cc

    if hydro == "paper":

        def apply_k(x):
            a, b, c = x
            return g_aa * a + g_ab * b + g_ac * c, g_ab * a + g_bb * b, g_ac * a + g_cc * c

    else:

        def apply_k(x):  # D G^-1 D x, by the arrowhead's Schur complement
            a, b, c = x[0], 2.0 * x[1], 2.0 * x[2]
            za = (a - g_ab * b / g_bb - g_ac * c / g_cc) / schur
            return za, 2.0 * (b - g_ab * za) / g_bb, 2.0 * (c - g_ac * za) / g_cc

    zero = jnp.zeros_like(u)
    k_h = apply_k((jnp.ones_like(u), jnp.ones_like(u), zero))
    k_shape = apply_k((zero, u, w))
    ux = -(k_shape[0] + k_shape[1]) / (k_h[0] + k_h[1])
    fa, fb, fc = (-(ux * kh + ks) for kh, ks in zip(k_h, k_shape, strict=True))
    fb, fc = 0.5 * fb, 0.5 * fc
    forces = jnp.stack([jnp.stack([fa, zero]), jnp.stack([fb, fc]), jnp.stack([fb, -fc])])
    velocities = jnp.stack([jnp.stack([ux, zero]), jnp.stack([ux + u, w]), jnp.stack([ux + u, -w])])
    # lambda = -J^T F with J = db/dq, spheres 1 and 2 contributing alike
    tension = -2.0 * (fb * cos + fc * sin)
    moment = -2.0 * l * (fc * cos - fb * sin)
    return Instant(
        body_velocity=jnp.stack([ux, zero, zero]),
        velocities=velocities,
        forces=forces,
        multipliers=jnp.stack([tension, moment]),
        power=-(fa * ux + 2.0 * (fb * (ux + u) + fc * w)),
        drag=k_h[0] + k_h[1],
        definiteness=jnp.minimum(jnp.minimum(g_bb, g_cc), schur),
    )


def _clearance(robot: Robot, b: jax.Array) -> jax.Array:
    a = physical_radii(robot)
    gaps = [
        jnp.sqrt(jnp.sum((b[nu] - b[mu]) ** 2)) - a[nu] - a[mu]
        for nu, mu in itertools.combinations(range(b.shape[0]), 2)
    ]
    return jnp.min(jnp.stack(gaps))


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
    """``E = (sum_nu R_nu) V^2 / P``: the power to drag the robot at ``V`` over the power spent.

    A stroke of zero amplitude neither swims nor spends power; its efficiency is taken as 0.
    """
    spends = power > 0
    return jnp.where(spends, radii_sum * drift**2 / jnp.where(spends, power, 1.0), 0.0)


def _simulate(robot: Robot, stroke: FourierStroke, eps: jax.Array, hydro: str, samples: int):
    shape = synthesise(robot.reference_shape(), stroke, eps, samples)
    inst = jax.vmap(lambda q, dq: instantaneous(robot, q, dq, hydro))(shape.q, shape.q_rate)
    b = jax.vmap(robot.body_positions)(shape.q)
    heading, positions, displacement, rotation = _lab_frame(b, inst.body_velocity, shape.tau)
    drift = jnp.mean(inst.body_velocity[:, 0])
    power = jnp.mean(inst.power)
    return SwimResult(
        drift=drift,
        power=power,
        efficiency=lighthill_efficiency(jnp.sum(robot.drag_radii()), drift, power),
        tau=shape.tau,
        shape=shape.q,
        shape_rate=shape.q_rate,
        body_velocity=inst.body_velocity,
        multipliers=inst.multipliers,
        forces=inst.forces,
        instantaneous_power=inst.power,
        positions=positions,
        heading=heading,
        clearance=jax.vmap(lambda x: _clearance(robot, x))(b),
        arm_lengths=jax.vmap(robot.arm_lengths)(shape.q),
        drag=inst.drag,
        definiteness=inst.definiteness,
        displacement=displacement,
        rotation=rotation,
    )


_simulate_jit = jax.jit(_simulate, static_argnames=("hydro", "samples"))

_ROBOTS = (VRobot, LinearRobot)


def simulate(
    robot: Robot,
    stroke: FourierStroke,
    *,
    eps: float | jax.Array,
    hydro: str = "paper",
    samples: int = 256,
) -> SwimResult:
    """Simulate one period of ``robot`` running ``stroke`` at amplitude ``eps``.

    The shape is ``q(tau) = q0 + eps * q~(tau)`` (see :mod:`vswim.stroke`). At each of
    ``samples`` uniform phases the force- and torque-free motion is solved exactly within the
    hydrodynamic model ``hydro`` (:mod:`vswim.hydrodynamics`); the period means give the drift,
    power and efficiency. Jittable (``hydro`` and ``samples`` static), vmappable over robots and
    strokes, differentiable in every float input.

    Args:
        robot: a :class:`~vswim.VRobot` or :class:`~vswim.LinearRobot`.
        stroke: the shape oscillation, a :class:`~vswim.FourierStroke` with ``K`` modes.
        eps: stroke amplitude ``eps >= 0`` (units of ``L`` for lengths, radians for angles).
        hydro: ``"paper"``, ``"oseen"`` or ``"rpy"``.
        samples: number ``N >= 2 K + 1`` of uniform phases per period. ``2 K + 1`` resolves
            the stroke, not the drift: the integrand ``U_x(q, dq/dtau)`` is a nonlinear
            function of the stroke with harmonics beyond ``K``, which alias onto the mean
            (at ``K = 32``, ``N = 65`` the drift is off by ~0.2%). The period means converge
            spectrally in ``N``; take ``N >= 8 K`` and check by doubling it.

    Raises:
        PrecisionError: JAX's x64 mode is off.
        ValueError: an argument is out of range (the message names it).
        StrokeInfeasibleError: with concrete inputs, two spheres overlap or an arm length is
            non-positive at some sample.
        ModelBreakdownError: with concrete inputs, the model is not dissipative at some sample
            (:func:`is_dissipative`). Under ``jit``/``vmap`` check ``result.clearance > 0``,
            ``result.arm_lengths > 0`` and :func:`is_dissipative` instead.
    """
    require_x64("vswim.simulate")
    check_model(hydro)
    if not isinstance(robot, _ROBOTS):
        raise TypeError(f"robot must be a VRobot or LinearRobot, got {type(robot).__name__}")
    if not isinstance(stroke, FourierStroke):
        raise TypeError(f"stroke must be a FourierStroke, got {type(stroke).__name__}")
    try:
        samples = operator.index(samples)
    except TypeError:
        raise TypeError(f"samples must be an integer, got {samples!r}") from None
    if samples < 2 * stroke.modes + 1:
        raise ValueError(
            f"samples must be at least 2 K + 1 = {2 * stroke.modes + 1} to resolve a stroke of "
            f"K = {stroke.modes} modes, got {samples}"
        )
    for field in dataclasses.fields(robot):
        name, value = field.name, getattr(robot, field.name)
        if is_concrete(value) and jnp.ndim(value) != (1 if name == "radii" else 0):
            raise ValueError(
                f"robot.{name} must be a single value, got shape {jnp.shape(value)}; to simulate "
                "a batch of robots, jax.vmap over them"
            )
    eps = as_float64("eps", eps)
    check_range("eps", eps, low=0.0, low_open=False)
    if eps.shape != ():
        raise ValueError(f"eps must be a scalar, got shape {eps.shape}; vmap over it instead")
    result = _simulate_jit(robot, stroke, eps, hydro=hydro, samples=samples)
    leaves = jax.tree_util.tree_leaves((robot, stroke, eps))
    if all(is_concrete(x) for x in leaves):
        _check_feasible(robot, result, hydro)
    return result


def is_dissipative(result: SwimResult) -> jax.Array:
    """Whether the model dissipates at every sample: its matrix, restricted to the motions the
    robot can make, is positive definite (``result.definiteness > 0``). Where it is not (the
    paper's first-order resistance at large ``delta`` with spheres close, for instance) the
    drift is not physics: the drag of some motion vanishes and the drift has a pole nearby."""
    return jnp.min(result.definiteness) > 0


def _check_feasible(robot: Robot, result: SwimResult, hydro: str) -> None:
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
        j = int(np.argmin(clearance))
        raise StrokeInfeasibleError(
            f"the stroke makes spheres overlap (gap {clearance[j]:.4g} L between surfaces) at "
            f"tau = {float(result.tau[j]):.4g}; sphere centres must stay farther apart than the "
            "sum of their radii a = (2 delta / 3) R: reduce eps or delta, or open the angle Phi"
        )
    for name in ("drift", "power", "efficiency"):
        if not np.isfinite(float(getattr(result, name))):
            raise FloatingPointError(f"simulate produced a non-finite {name}; please report this")
    if not bool(is_dissipative(result)):
        margin = np.asarray(result.definiteness)
        j = int(np.argmin(margin))
        raise ModelBreakdownError(
            f"the {hydro!r} model is not dissipative for this robot and stroke at tau = "
            f"{float(result.tau[j]):.4g} (its matrix is not positive definite: smallest pivot "
            f"{margin[j]:.4g}) at delta = {float(robot.delta):.4g} with spheres this close, so "
            "its drift is meaningless; use hydro = 'rpy', a smaller delta or a wider V"
        )
