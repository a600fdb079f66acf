"""The instantaneous force and torque balance of a planar body of spheres.

At zero Reynolds number and with massless spheres and arms the dynamics is instantaneous and
linear. In the body frame the sphere velocities are ``v = T w + J dq/dtau`` with
``w = (U_x, U_y, Omega)``, ``T`` the rigid-body modes (two translations and a rotation about
the body origin) and ``J = db/dq``; with friction ``F = -R v`` the balance is

    T^T F = 0                      (no net force nor torque)
    lambda = -J^T F                (multipliers of the shape constraints)
    P = -F . v = lambda . dq/dtau  (power delivered by the arms)

solved here for any robot from its ``2n x 2n`` model matrix; a robot may bring a faster solve
of its own (:meth:`vswim.robots.Robot.instantaneous`), taken for the models built pair by pair
(:attr:`vswim.hydro.Model.pairwise`). A robot held in its plane near a wall also has normal
forces, the multipliers of that constraint (:class:`vswim.hydro.NormalConstraint`). Units as in
docs/model.md §1.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax
import jax.numpy as jnp

from vswim import hydro as hydro_models
from vswim._checks import needs_x64
from vswim._compile import at_the_edge
from vswim._linalg import smallest_pivot, solve
from vswim.hydro import ModelLike

if TYPE_CHECKING:
    from vswim.robots import Robot

__all__ = ["Instant", "instantaneous", "instantaneous_general", "rigid_modes"]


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
            positive exactly when the model dissipates power for every such motion (``-inf``
            where a matrix beyond :data:`vswim._linalg.UNROLLED_MAX` has no Cholesky factor).
        normal_forces: for a robot held in its plane near a wall, the normal friction forces
            ``F_n`` on the spheres, shape ``(n,)`` (positive: the fluid pushes a sphere away
            from the wall); ``None`` in unbounded fluid.
        normal_velocities: the normal velocities the spheres would take if released with the
            same in-plane forces, shape ``(n,)`` (positive: away from the wall); ``None`` in
            unbounded fluid.
    """

    body_velocity: jax.Array
    velocities: jax.Array
    forces: jax.Array
    multipliers: jax.Array
    power: jax.Array
    drag: jax.Array
    definiteness: jax.Array
    normal_forces: jax.Array | None = None
    normal_velocities: jax.Array | None = None


def rigid_modes(b: jax.Array) -> jax.Array:
    """Sphere velocities of unit ``U_x``, ``U_y`` and ``Omega`` (about the origin), ``(2n, 3)``."""
    ones, zeros = jnp.ones(b.shape[0]), jnp.zeros(b.shape[0])
    ux = jnp.stack([ones, zeros], axis=1).reshape(-1)
    uy = jnp.stack([zeros, ones], axis=1).reshape(-1)
    omega = jnp.stack([-b[:, 1], b[:, 0]], axis=1).reshape(-1)
    return jnp.stack([ux, uy, omega], axis=1)


@needs_x64
def instantaneous(robot: Robot, q: jax.Array, q_rate: jax.Array, hydro: ModelLike) -> Instant:
    """Solve the force- and torque-free motion of ``robot`` at shape ``q``, rate ``q_rate``.

    A robot with a faster solve of its own (:meth:`vswim.robots.Robot.instantaneous`: the
    V-robot's mirror-symmetric closed form, the linear robot's axial system) takes it under a
    model built pair by pair (:attr:`vswim.hydro.Model.pairwise`); any other robot, or any
    other model (a wall), the general solve :func:`instantaneous_general`. Both give the same
    numbers. Called with concrete arguments, one compiled program; inside a transformation
    (:func:`jax.vmap` in :func:`vswim.simulate`, a user's :func:`jax.grad`), traced inline.
    """
    return _instantaneous(robot, q, q_rate, hydro_models.get(hydro))


def _solve(robot: Robot, q: jax.Array, q_rate: jax.Array, model: hydro_models.Model) -> Instant:
    fast = robot.instantaneous(q, q_rate, model) if model.pairwise else None
    return fast if fast is not None else _solve_general(robot, q, q_rate, model)


_instantaneous = at_the_edge(_solve)


def instantaneous_general(
    robot: Robot, q: jax.Array, q_rate: jax.Array, hydro: ModelLike
) -> Instant:
    """Force- and torque-free motion of any planar robot from the full ``2n x 2n`` model matrix.

    Solves ``T^T R (T w + v_shape) = 0`` for ``w = (U_x, U_y, Omega)``, with ``R`` the model's
    resistance, or the inverse of its mobility (:mod:`vswim.hydro`). Near a wall that is the
    mobility of the spheres held in their plane, the Schur complement of their 3D mobility
    (:meth:`vswim.hydro.Model.held_matrix`); the normal friction forces are then
    ``F_n = -M_nn^-1 M_np F_p``, the normal velocities of the spheres released with the same
    in-plane forces ``-M_np F_p``, and the definiteness is that of the 3D mobility (the pivots
    of ``M_nn``, then those of the held mobility). Compiled or traced inline as
    :func:`instantaneous` is.
    """
    return _instantaneous_general(robot, q, q_rate, hydro_models.get(hydro))


def _solve_general(
    robot: Robot, q: jax.Array, q_rate: jax.Array, model: hydro_models.Model
) -> Instant:
    b, v_shape = jax.jvp(robot.body_positions, (q,), (q_rate,))
    matrix, held = model.held_matrix(b, robot.drag_radii(), robot.delta)
    modes = rigid_modes(b)
    v_shape = v_shape.reshape(-1)
    # R [T | v_shape]: a product for the paper's resistance, a solve for a mobility
    rhs = jnp.concatenate([modes, v_shape[:, None]], axis=1)
    r_rhs = model.apply(matrix, rhs)
    balance = modes.T @ r_rhs  # T^T R [T | v_shape]
    w = solve(balance[:, :3], -balance[:, 3:], symmetric=True)[:, 0]
    forces = -(r_rhs[:, :3] @ w + r_rhs[:, 3])
    v = modes @ w + v_shape
    _, pullback = jax.vjp(robot.body_positions, q)
    (j_t_f,) = pullback(forces.reshape(b.shape))
    definiteness = smallest_pivot(matrix)
    normal_forces = normal_velocities = None
    if held is not None:
        definiteness = jnp.minimum(smallest_pivot(held.mobility), definiteness)
        normal_forces, normal_velocities = -(held.solved @ forces), -(held.coupling.T @ forces)
    return Instant(
        body_velocity=w,
        velocities=v.reshape(b.shape),
        forces=forces.reshape(b.shape),
        multipliers=-j_t_f,
        power=-(forces @ v),
        drag=balance[0, 0],
        definiteness=definiteness,
        normal_forces=normal_forces,
        normal_velocities=normal_velocities,
    )


_instantaneous_general = at_the_edge(_solve_general)
