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
"""

from __future__ import annotations

import operator
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import ParameterError, ParameterTypeError
from vswim.dynamics import SwimResult

__all__ = ["Trajectory", "trajectory"]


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
            for a robot that does not turn (``dalpha = 0``).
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

    turns = dalpha != 0
    one_minus = jnp.where(turns, -jnp.expm1(1j * dalpha), 1.0)
    centre = jnp.where(turns, d / one_minus, jnp.nan * (1 + 1j))
    radius = jnp.where(
        turns, jnp.abs(d) / (2.0 * jnp.abs(jnp.sin(0.5 * jnp.where(turns, dalpha, 1.0)))), jnp.inf
    )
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


_trajectory_jit = jax.jit(_trajectory, static_argnames="periods")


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
