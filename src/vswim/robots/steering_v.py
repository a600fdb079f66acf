"""The steering V: the V-shape three-sphere robot with independent arms (docs/model.md §5).

Sphere 0 (the apex, drag radius ``R0``) sits at the body origin; sphere 1 (``R1``) at
``l1 (cos phi1, +sin phi1)`` and sphere 2 (``R2``) at ``l2 (cos phi2, -sin phi2)`` in the body
frame. The shape is ``q = (l1, l2, phi1, phi2)``: the two arm lengths (units of ``L``) and the
angles of the arms from the body axis (radians), with mean ``q0 = (1, 1, Phi, Phi)``; a
:class:`~vswim.FourierStroke` for it has four rows, ``l~1, l~2, phi~1, phi~2``
(``l_i = 1 + eps l~_i``, ``phi_i = Phi + eps phi~_i``).

With ``R1 = R2``, ``l~1 = l~2`` and ``phi~1 = phi~2`` it is the seed paper's
:class:`~vswim.VRobot` (``rho = R1 / R0``). Otherwise it is not mirror symmetric and turns:
``U_x``, ``U_y`` and ``Omega`` all follow from the general ``2n x 2n`` force- and torque-free
balance of :mod:`vswim.balance`. With the angles held (``phi~1 = phi~2 = 0``) and the two lengths
out of phase it is the circle swimmer of Ledesma-Aguilar, Loewen & Yeomans (2012).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import ParameterError, Real, as_float64, check_range, is_concrete, require_x64
from vswim._pytree import pytree_dataclass
from vswim.robots.base import Robot, register

__all__ = ["SteeringVRobot"]


@register
@pytree_dataclass
class SteeringVRobot(Robot):
    """The V-shape three-sphere robot with independent arm lengths and angles.

    Args:
        Phi: mean angle ``Phi`` of both arms from the body axis, in ``(0, pi)``.
        radii: the drag radii ``(R0, R1, R2)`` of the apex and of the spheres on arms 1 and 2,
            in any unit; they are normalised to sum 3 (``R0 + R1 + R2 = 3``, as for the
            V-robot), and the physical radii are ``a = (2 delta / 3) R`` in units of ``L``.
        delta: ``3 R_char / (2 L) > 0``, the size of the spheres relative to the arms.
    """

    Phi: jax.Array
    radii: jax.Array = (1.0, 1.0, 1.0)  # type: ignore[assignment]
    delta: jax.Array = 0.01  # type: ignore[assignment]

    kind = "steering_v"
    title = "steering V-robot"
    shape_names = ("l1", "l2", "phi1", "phi2")
    shape_labels = (r"$l_1$", r"$l_2$", r"$\phi_1$", r"$\phi_2$")
    shape_units = (r"$L$", r"$L$", "rad", "rad")
    arm_pairs = ((0, 1), (0, 2))
    sphere_roles: ClassVar[Mapping[int, str]] = {0: "apex"}
    parameter_ndim: ClassVar[Mapping[str, int]] = {"radii": 1}

    if TYPE_CHECKING:  # the constructor takes any real number or array, stored as float64

        def __init__(
            self, Phi: Real, radii: Real = (1.0, 1.0, 1.0), delta: Real = 0.01
        ) -> None: ...

    def __post_init__(self) -> None:
        require_x64("vswim.SteeringVRobot")
        for name in ("Phi", "delta"):
            object.__setattr__(self, name, as_float64(name, getattr(self, name)))
        check_range("Phi", self.Phi, low=0.0, high=jnp.pi)
        check_range("delta", self.delta, low=0.0)
        radii = as_float64("radii", self.radii)
        if is_concrete(radii) and radii.shape != (3,):
            raise ParameterError(
                "radii", f"radii must have shape (3,) (R0, R1, R2), got shape {radii.shape}"
            )
        check_range("radii", radii, low=0.0)
        # scale to max 1 first, so that the sum cannot overflow (in two steps: XLA flushes
        # the subnormal 1 / max to zero for max > 4.5e307)
        root = jnp.sqrt(jnp.max(radii, axis=-1, keepdims=True))
        radii = radii / root / root
        object.__setattr__(self, "radii", 3.0 * radii / jnp.sum(radii, axis=-1, keepdims=True))
        if is_concrete(radii) and not np.all(np.asarray(self.radii) > 0):
            raise ParameterError(
                "radii",
                "radii normalised to sum 3 give "
                f"{np.array2string(np.asarray(self.radii), precision=3)}: one underflows to 0 "
                "in float64, so their ratios must stay below about 1e300",
            )

    def drag_radii(self) -> jax.Array:
        """``(R0, R1, R2)``, normalised to sum 3."""
        return self.radii

    def reference_shape(self) -> jax.Array:
        """``q0 = (1, 1, Phi, Phi)``."""
        one = jnp.ones_like(self.Phi)
        return jnp.stack([one, one, self.Phi, self.Phi])

    def reference_label(self) -> str:
        """``(1, 1, Phi, Phi)``."""
        return r"$(1, 1, \Phi, \Phi)$"

    def body_positions(self, q: jax.Array) -> jax.Array:
        """``[(0, 0), l1 (cos phi1, sin phi1), l2 (cos phi2, -sin phi2)]`` for
        ``q = (l1, l2, phi1, phi2)``, shape ``(3, 2)`` in units of ``L``."""
        l1, l2, phi1, phi2 = q[0], q[1], q[2], q[3]
        zero = jnp.zeros_like(l1)
        return jnp.stack(
            [
                jnp.stack([zero, zero]),
                jnp.stack([l1 * jnp.cos(phi1), l1 * jnp.sin(phi1)]),
                jnp.stack([l2 * jnp.cos(phi2), -l2 * jnp.sin(phi2)]),
            ]
        )

    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """``(l1, l2)``: the arms join the apex to spheres 1 and 2."""
        return q[:2]

    def angle_margin(self, q: jax.Array) -> jax.Array:
        """``min(phi_i, pi - phi_i)`` over both angles and the shapes ``q`` (shape
        ``(N, 4)``): an arm reaches the body axis at ``phi_i = 0`` or ``pi``."""
        phi = q[:, 2:]
        return jnp.min(jnp.minimum(phi, jnp.pi - phi))

    @classmethod
    def config_defaults(cls) -> dict[str, Any]:
        """``Phi = pi/2``, equal radii, ``delta = 0.01``."""
        return {"Phi": math.pi / 2, "radii": (1.0, 1.0, 1.0), "delta": 0.01}

    def describe(self, symbols: Mapping[str, str]) -> str:
        """``steering V-robot Phi = ..., radii ..., delta = ...`` (radii summing to 3)."""
        radii = ", ".join(f"{a:.4g}" for a in np.asarray(self.radii))
        return (
            f"steering V-robot {symbols['Phi']} = {float(self.Phi):.6g}, radii {radii}, "
            f"{symbols['delta']} = {float(self.delta):.4g}"
        )
