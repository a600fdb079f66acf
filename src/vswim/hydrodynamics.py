"""Transitional: the string-keyed functions of the old hydrodynamics module, delegating to
:mod:`vswim.hydro` (to be removed once nothing imports them)."""

from __future__ import annotations

import jax

from vswim.hydro import MODELS, ModelLike, get

__all__ = ["MODELS", "check_model", "coupling_matrix", "resistance_matrix"]


def check_model(hydro: ModelLike) -> None:
    """Raise unless ``hydro`` is a model or names one."""
    get(hydro)


def coupling_matrix(
    hydro: ModelLike, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
) -> jax.Array:
    """:meth:`vswim.hydro.Model.coupling_matrix` of ``hydro``."""
    return get(hydro).coupling_matrix(positions, drag_radii, delta)


def resistance_matrix(
    hydro: ModelLike, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
) -> jax.Array:
    """:meth:`vswim.hydro.Model.resistance_matrix` of ``hydro``."""
    return get(hydro).resistance_matrix(positions, drag_radii, delta)
