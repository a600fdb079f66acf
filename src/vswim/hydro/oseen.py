"""``oseen``: the Oseen mobility of point forces, inverted exactly.

``M_nu,nu = I / R_nu``, ``M_nu,mu = (delta / 2) S`` with ``S = (I + n n^T) / r``: the flow
``u = (8 pi eta r)^-1 (I + n n^T) f`` of a point force in the units of docs/model.md §1.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from vswim._pytree import pytree_dataclass
from vswim.hydro.base import Mobility, register

__all__ = ["Oseen"]


@register
@pytree_dataclass
class Oseen(Mobility):
    """The Oseen mobility; no parameters."""

    name = "oseen"
    coupling = 0.5

    def pair_coefficients(
        self, dist: jax.Array, drag_nu: jax.Array, drag_mu: jax.Array, delta: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        """``alpha = beta = delta / 2``."""
        c = 0.5 * delta * jnp.ones_like(dist)
        return c, c
