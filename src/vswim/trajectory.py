"""Lab-frame trajectories over many periods: the per-period motion composed in SE(2).

One period of a stroke (:func:`vswim.simulate`) moves the body frame by an element
``g_1 = (Rot(dalpha), d)`` of SE(2): the rotation ``dalpha = int_0^{2 pi} Omega dtau``
(``SwimResult.rotation``) and the displacement ``d = int_0^{2 pi} Rot(alpha) (U_x, U_y) dtau``
of the body origin (``SwimResult.displacement``), in the lab frame that starts aligned with the
body frame (docs/model.md §5). In Stokes flow every period repeats the body-frame motion, so the
pose after ``k`` periods is ``g_k = g_1^k``, composed exactly by the group law

    (Rot_a, d_a) (Rot_b, d_b) = (Rot_a Rot_b, d_a + Rot_a d_b),

and period ``k`` is period 0's path (``SwimResult.positions``, ``heading``) moved by ``g_k``.
A robot that turns (``dalpha != 0``) has its period-end poses on the circle of the fixed point
of ``g_1``: centre ``c = (1 - e^{i dalpha})^{-1} d`` (in complex notation) and radius
``|c| = |d| / (2 |sin(dalpha / 2)|)``. Units: lengths in ``L``, angles in radians, time in
``1/omega`` (one period is ``2 pi``).

A straight swimmer's rotation is zero only to rounding (``1e-17`` rad for a mirror-symmetric
steering V), which would put it on a circle of radius ``1e16 L``. So a period counts as turning
(:func:`turns`) only when ``|dalpha| > STRAIGHT_TOLERANCE * 2 pi max_j |w_j|``, ``w_j`` the
sampled body velocities ``(U_x, U_y, Omega)`` (units ``L omega``, ``omega``): the rounding of
a period mean of ``Omega`` is a few ``1e-16`` of the largest velocity it is solved with, and
a real rotation of a stroke of amplitude ``eps`` is of order ``eps^2 delta``, far above
``1e-12 eps`` for any ``eps delta`` that float64 resolves (``>= 1e-10``). A straight swimmer
has no circle: centre ``nan``, radius ``inf`` (result.json: ``null``).
"""

from __future__ import annotations

import operator
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import ParameterError, ParameterTypeError
from vswim._compile import jit
from vswim.dynamics import SwimResult

__all__ = ["STRAIGHT_TOLERANCE", "Trajectory", "circle_radius", "pose_after", "trajectory", "turns"]

#: A period turns when ``|dalpha| > STRAIGHT_TOLERANCE * 2 pi max_j |w_j|`` (module docstring).
STRAIGHT_TOLERANCE = 1e-12


class Trajectory(NamedTuple):
    """A robot's lab-frame motion over ``M`` periods of ``N`` samples each (``n`` spheres).

    Attributes:
        poses: the pose ``(x, y, alpha)`` of the body frame at the end of each period,
            ``(M + 1, 3)``: row ``k`` is ``g_k = g_1^k``, row 0 the start ``(0, 0, 0)``;
            ``(x, y)`` is the body origin in ``L``, ``alpha`` the heading in radians,
            unwrapped (``alpha_k = k dalpha``).
        tau: the times ``t = 2 pi k + tau_j`` of the samples, ``(M N,)``, units ``1/omega``.
        origin: the lab-frame path of the body origin at those times, ``(M N, 2)``.
        heading: the heading ``alpha`` at those times (unwrapped), ``(M N,)``.
        positions: the lab-frame sphere centres at those times, ``(M N, n, 2)``.
        rotation: ``dalpha``, the heading change per period (radians).
        displacement: ``d``, the displacement of the body origin per period in the lab frame
            aligned with the body frame at the start of the period, ``(2,)``.
        centre: the centre of the circle the period-end positions lie on, ``(2,)``; ``nan``
            for a robot that does not turn (:func:`turns` false: ``dalpha`` zero to rounding).
        radius: that circle's radius ``|d| / (2 |sin(dalpha / 2)|)`` in ``L``; ``inf`` for a
            robot that does not turn (a straight swimmer).
    """

    poses: jax.Array
    tau: jax.Array
    origin: jax.Array
    heading: jax.Array
    positions: jax.Array
    rotation: jax.Array
    displacement: jax.Array
    centre: jax.Array
    radius: jax.Array


def _complex(xy: jax.Array) -> jax.Array:
    return xy[..., 0] + 1j * xy[..., 1]


def _planar(z: jax.Array) -> jax.Array:
    return jnp.stack([jnp.real(z), jnp.imag(z)], axis=-1)


def _turns(rotation: jax.Array, body_velocity: jax.Array) -> jax.Array:
    scale = 2.0 * np.pi * jnp.max(jnp.abs(body_velocity))
    return jnp.abs(rotation) > STRAIGHT_TOLERANCE * scale


def turns(result: SwimResult) -> jax.Array:
    """Whether the period turns the robot: ``|dalpha| > STRAIGHT_TOLERANCE * 2 pi max |w|``
    (the module docstring says why a tolerance); traceable."""
    return _turns(jnp.asarray(result.rotation), jnp.asarray(result.body_velocity))


def _radius(dalpha: jax.Array, d: jax.Array, turning: jax.Array) -> jax.Array:
    half = 0.5 * jnp.where(turning, dalpha, 1.0)
    return jnp.where(turning, jnp.abs(d) / (2.0 * jnp.abs(jnp.sin(half))), jnp.inf)


def circle_radius(result: SwimResult) -> jax.Array:
    """The radius ``|d| / (2 |sin(dalpha / 2)|)`` (units of ``L``) of the circle a robot
    repeating ``result``'s period swims on; ``inf`` where it does not turn (:func:`turns`).
    Traceable."""
    d = _complex(jnp.asarray(result.displacement))
    return _radius(jnp.asarray(result.rotation), d, turns(result))


def pose_after(rotation: jax.Array, displacement: jax.Array, periods: int) -> jax.Array:
    """The pose ``(x, y, alpha)`` after ``periods`` periods of rotation ``dalpha`` and
    displacement ``d`` each: ``g_1^M`` in closed form, ``alpha_M = M dalpha`` (unwrapped) and
    ``p_M = d sum_{k<M} e^{i k dalpha} = d e^{i (M-1) dalpha / 2} sin(M dalpha / 2) /
    sin(dalpha / 2)``, written with ``sinc`` so that it is smooth through ``dalpha = 0``
    (``p_M = M d``). Traceable and differentiable; ``periods`` is a Python integer."""
    dalpha = jnp.asarray(rotation)
    d = _complex(jnp.asarray(displacement))
    m = float(periods)
    # sin(M a / 2) / sin(a / 2) = M sinc(M a / 2 pi) / sinc(a / 2 pi)
    ratio = m * jnp.sinc(m * dalpha / (2.0 * np.pi)) / jnp.sinc(dalpha / (2.0 * np.pi))
    p = d * jnp.exp(0.5j * (m - 1.0) * dalpha) * ratio
    return jnp.stack([jnp.real(p), jnp.imag(p), m * dalpha])


def _trajectory(result: SwimResult, periods: int) -> Trajectory:
    dalpha = jnp.asarray(result.rotation)
    d = _complex(jnp.asarray(result.displacement))
    k = jnp.arange(periods + 1, dtype=dalpha.dtype)
    alpha = k * dalpha  # Rot_k Rot_1 = Rot(alpha_k + dalpha)
    # p_{k+1} = p_k + Rot(alpha_k) d: the group law g_{k+1} = g_k g_1
    steps = jnp.exp(1j * alpha[:-1]) * d
    p = jnp.concatenate([jnp.zeros(1, dtype=steps.dtype), jnp.cumsum(steps)])
    poses = jnp.stack([jnp.real(p), jnp.imag(p), alpha], axis=1)

    # period k is period 0 moved by g_k: x -> p_k + Rot(alpha_k) x, alpha -> alpha_k + alpha
    rot = jnp.exp(1j * alpha[:-1])
    spheres = (
        p[:-1, None, None] + rot[:, None, None] * _complex(jnp.asarray(result.positions))[None]
    )
    n_samples, n_spheres = result.positions.shape[:2]
    positions = _planar(spheres).reshape(periods * n_samples, n_spheres, 2)
    heading = (alpha[:-1, None] + jnp.asarray(result.heading)[None, :]).reshape(-1)
    tau = (2.0 * np.pi * k[:-1, None] + jnp.asarray(result.tau)[None, :]).reshape(-1)

    turning = _turns(dalpha, jnp.asarray(result.body_velocity))
    one_minus = jnp.where(turning, -jnp.expm1(1j * dalpha), 1.0)
    centre = jnp.where(turning, d / one_minus, jnp.nan * (1 + 1j))
    radius = _radius(dalpha, d, turning)
    return Trajectory(
        poses=poses,
        tau=tau,
        origin=positions[:, 0, :],
        heading=heading,
        positions=positions,
        rotation=dalpha,
        displacement=jnp.asarray(result.displacement),
        centre=_planar(centre),
        radius=radius,
    )


_trajectory_jit = jit(_trajectory, static_argnames="periods")


def trajectory(result: SwimResult, periods: int) -> Trajectory:
    """The lab-frame motion of ``result``'s robot over ``periods`` repetitions of its stroke.

    The per-period SE(2) element ``g_1 = (Rot(dalpha), d)`` (``result.rotation``,
    ``result.displacement``) is composed exactly, ``g_{k+1} = g_k g_1``, and period ``k``'s
    path is period 0's (``result.positions``, whose sphere 0 is the body origin, and
    ``result.heading``) moved by ``g_k``; see :class:`Trajectory` for the shapes and units.
    Jittable (``periods`` static) and differentiable in ``result``.

    Args:
        result: one simulated period (:func:`vswim.simulate`).
        periods: the number ``M >= 1`` of periods.

    Raises:
        ParameterTypeError: ``result`` is not a :class:`~vswim.SwimResult` or ``periods`` not
            an integer.
        ParameterError: ``periods < 1``.
    """
    if not isinstance(result, SwimResult):
        raise ParameterTypeError(
            "result", f"result must be a vswim.SwimResult, got {type(result).__name__}"
        )
    try:
        periods = operator.index(periods)
    except TypeError:
        raise ParameterTypeError(
            "periods", f"periods must be an integer, got {periods!r}"
        ) from None
    if periods < 1:
        raise ParameterError("periods", f"periods must be at least 1, got {periods}")
    return _trajectory_jit(result, periods=periods)
