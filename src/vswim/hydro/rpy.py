"""``rpy``: the Rotne-Prager-Yamakawa mobility for unequal, non-overlapping spheres.

Radii ``a_nu = (2 delta / 3) R_nu`` (units of ``L``; Zuk et al. 2014, J. Fluid Mech. 741 R5):

    M_nu,nu = I / R_nu,
    M_nu,mu = (delta / 2) [(1 + (a_nu^2 + a_mu^2) / (3 r^2)) I
              + (1 - (a_nu^2 + a_mu^2) / r^2) n n^T] / r,

inverted exactly. Tends to ``oseen`` as ``a / r -> 0`` with a relative difference
``O(delta^2)``.
"""

from __future__ import annotations

import jax

from vswim._pytree import pytree_dataclass
from vswim.hydro.base import Mobility, register

__all__ = ["RPY"]


@register
@pytree_dataclass
class RPY(Mobility):
    """The Rotne-Prager-Yamakawa mobility; no parameters."""

    name = "rpy"
    coupling = 0.5

    def pair_coefficients(
        self, dist: jax.Array, drag_nu: jax.Array, drag_mu: jax.Array, delta: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        """``alpha = (delta / 2)(1 + s / 3)``, ``beta = (delta / 2)(1 - s)`` with
        ``s = (a_nu^2 + a_mu^2) / r^2`` and ``a = (2 delta / 3) R``."""
        a_scale = 2.0 * delta / 3.0
        s = a_scale**2 * (drag_nu**2 + drag_mu**2) / dist**2
        return 0.5 * delta * (1.0 + s / 3.0), 0.5 * delta * (1.0 - s)
