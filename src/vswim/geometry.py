"""Robots: sphere radii and body-frame sphere positions as functions of the shape.

A robot is a small immutable pytree of float parameters. It knows

* its dimensionless drag radii ``R_nu`` (Stokes drag ``6 pi eta R_char R_nu``, so the
  single-sphere friction is ``-R_nu v`` in the units of DESIGN.md §1), summing to 3;
* its physical radii ``a_nu = (2 delta / 3) R_nu`` in units of the mean arm length ``L``;
* its reference shape ``q0`` and the body-frame positions ``b_nu(q)`` of the sphere centres for
  a shape ``q``, with sphere 0 at the body origin and the body axis along ``x``.

Units: lengths in ``L``, so ``l = 1`` is the mean arm length. ``delta = 3 R_char / (2 L)``.
"""

from __future__ import annotations

from typing import ClassVar, Protocol

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import as_float64, check_range, is_concrete, require_x64
from vswim._pytree import pytree_dataclass

__all__ = ["LinearRobot", "Robot", "VRobot", "physical_radii"]


class Robot(Protocol):
    """What the dynamics needs of a robot (``VRobot`` and ``LinearRobot`` implement it)."""

    delta: jax.Array
    shape_names: ClassVar[tuple[str, ...]]
    arm_pairs: ClassVar[tuple[tuple[int, int], ...]]

    def drag_radii(self) -> jax.Array:
        """Dimensionless drag radii ``R_nu``, shape ``(n,)``, summing to 3."""
        ...

    def reference_shape(self) -> jax.Array:
        """Mean shape ``q0``, shape ``(m,)``, about which the stroke oscillates."""
        ...

    def body_positions(self, q: jax.Array) -> jax.Array:
        """Sphere centres in the body frame for shape ``q`` (shape ``(m,)``), shape ``(n, 2)``."""
        ...

    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """Lengths of the arms for shape ``q``; each must stay positive."""
        ...


def physical_radii(robot: Robot) -> jax.Array:
    """Sphere radii ``a_nu = (2 delta / 3) R_nu`` in units of ``L``, shape ``(n,)``."""
    return (2.0 * robot.delta / 3.0) * robot.drag_radii()


@pytree_dataclass
class VRobot:
    """The symmetric V-shape three-sphere robot of the seed paper.

    Sphere 0 (apex, drag radius ``R0``) sits at the body origin; spheres 1 and 2 (``R1 = R2``) at
    ``l (cos phi, +sin phi)`` and ``l (cos phi, -sin phi)``. The shape is ``q = (l, phi)``: the arm
    length (units of ``L``) and the half-angle between the arms (radians).

    Args:
        Phi: mean half-angle ``Phi``, in ``(0, pi)``.
        rho: radius ratio ``rho = R1 / R0 > 0``; with ``R0 + 2 R1 = 3`` this gives
            ``R0 = 3 / (1 + 2 rho)`` and ``R1 = 3 rho / (1 + 2 rho)``.
        delta: ``3 R_char / (2 L) > 0``, the size of the spheres relative to the arms.
    """

    Phi: jax.Array
    rho: jax.Array
    delta: jax.Array

    shape_names: ClassVar[tuple[str, ...]] = ("l", "phi")
    arm_pairs: ClassVar[tuple[tuple[int, int], ...]] = ((0, 1), (0, 2))

    def __post_init__(self) -> None:
        require_x64("vswim.VRobot")
        for name in ("Phi", "rho", "delta"):
            object.__setattr__(self, name, as_float64(name, getattr(self, name)))
        check_range("Phi", self.Phi, low=0.0, high=jnp.pi)
        check_range("rho", self.rho, low=0.0)
        check_range("delta", self.delta, low=0.0)
        if is_concrete(self.rho) and not np.all(np.asarray(self.drag_radii()) > 0):
            r0, r1 = (float(x) for x in np.asarray(self.drag_radii())[:2])
            raise ValueError(
                f"rho gives drag radii R0 = 3 / (1 + 2 rho) = {r0:.3g}, R1 = rho R0 = {r1:.3g} "
                "that float64 cannot hold (both must be positive and finite): keep rho between "
                "about 1e-300 and 1e300"
            )

    def drag_radii(self) -> jax.Array:
        """``(R0, R1, R1)`` with ``R0 = 3/(1 + 2 rho)``, ``R1 = 3 rho/(1 + 2 rho)``."""
        r0 = 3.0 / (1.0 + 2.0 * self.rho)
        r1 = self.rho * r0
        return jnp.stack([r0, r1, r1])

    def reference_shape(self) -> jax.Array:
        """``q0 = (1, Phi)``."""
        return jnp.stack([jnp.ones_like(self.Phi), self.Phi])

    def body_positions(self, q: jax.Array) -> jax.Array:
        """``[(0, 0), l (cos phi, sin phi), l (cos phi, -sin phi)]`` for ``q = (l, phi)``."""
        l, phi = q[0], q[1]
        xi, y = l * jnp.cos(phi), l * jnp.sin(phi)
        zero = jnp.zeros_like(l)
        return jnp.stack([jnp.stack([zero, zero]), jnp.stack([xi, y]), jnp.stack([xi, -y])])

    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """Both arms have length ``l``."""
        return jnp.stack([q[0], q[0]])


@pytree_dataclass
class LinearRobot:
    """The linear three-sphere robot of Najafi & Golestanian (2004).

    Spheres at ``x = 0``, ``l1`` and ``l1 + l2`` on the body axis; the shape is ``q = (l1, l2)``
    with mean ``(1, 1)``: both arms have mean length ``L``.

    Args:
        delta: ``3 R_char / (2 L) > 0`` with ``R_char`` the mean sphere radius.
        radii: the three sphere radii in any unit; they are normalised to mean 1, so that the
            friction forces are in units of ``6 pi eta R_char L omega`` as for the V-robot.
    """

    delta: jax.Array
    radii: jax.Array = (1.0, 1.0, 1.0)  # type: ignore[assignment]

    shape_names: ClassVar[tuple[str, ...]] = ("l1", "l2")
    arm_pairs: ClassVar[tuple[tuple[int, int], ...]] = ((0, 1), (1, 2))

    def __post_init__(self) -> None:
        require_x64("vswim.LinearRobot")
        object.__setattr__(self, "delta", as_float64("delta", self.delta))
        radii = as_float64("radii", self.radii)
        if radii.shape != (3,):
            raise ValueError(f"radii must have shape (3,), got shape {radii.shape}")
        check_range("delta", self.delta, low=0.0)
        check_range("radii", radii, low=0.0)
        # scale to max 1 first, so that the sum cannot overflow (in two steps: XLA flushes
        # the subnormal 1 / max to zero for max > 4.5e307)
        root = jnp.sqrt(jnp.max(radii))
        radii = radii / root / root
        object.__setattr__(self, "radii", 3.0 * radii / jnp.sum(radii))
        if is_concrete(radii) and not np.all(np.asarray(self.radii) > 0):
            raise ValueError(
                "radii normalised to mean 1 give "
                f"{np.array2string(np.asarray(self.radii), precision=3)}: one underflows to 0 "
                "in float64, so their ratios must stay below about 1e300"
            )

    def drag_radii(self) -> jax.Array:
        """The radii normalised to mean 1."""
        return self.radii

    def reference_shape(self) -> jax.Array:
        """``q0 = (1, 1)``."""
        return jnp.ones(2, dtype=self.radii.dtype)

    def body_positions(self, q: jax.Array) -> jax.Array:
        """``[(0, 0), (l1, 0), (l1 + l2, 0)]`` for ``q = (l1, l2)``."""
        zero = jnp.zeros_like(q[0])
        return jnp.stack(
            [jnp.stack([zero, zero]), jnp.stack([q[0], zero]), jnp.stack([q[0] + q[1], zero])]
        )

    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """``(l1, l2)``."""
        return q
