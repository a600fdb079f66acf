"""``paper``: the seed paper's printed first-order resistance (eq. forces-Stokes).

``R_nu,nu = R_nu I`` and ``R_nu,mu = -delta R_nu R_mu S`` with ``S = (I + n n^T) / r``, used as
it stands. Its coupling coefficient ``delta`` is twice the physical Oseen value
(docs/model.md §2), so every drift it gives is twice the physical one at leading order.
"""

from __future__ import annotations

import jax

from vswim._pytree import pytree_dataclass
from vswim.hydro.base import Model, register

__all__ = ["Paper"]


@register
@pytree_dataclass
class Paper(Model):
    """The paper's first-order resistance; no parameters."""

    name = "paper"
    coupling = 1.0
    is_resistance = True

    def self_coefficient(self, drag_radius: jax.Array) -> jax.Array:
        """``s = R_nu`` (a resistance)."""
        return drag_radius

    def pair_coefficients(
        self, dist: jax.Array, drag_nu: jax.Array, drag_mu: jax.Array, delta: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        """``alpha = beta = -delta R_nu R_mu``."""
        c = -delta * drag_nu * drag_mu
        return c, c
