"""What a hydrodynamic model is: the matrix that relates the forces on ``N`` spheres moving in
a plane to their velocities.

Every model gives the friction forces ``F = -R v`` on the spheres (``F`` and ``v`` stacked as
``2N``-vectors, sphere-major) in the units of docs/model.md §1: velocities in ``L omega``,
forces in ``6 pi eta R_char L omega``. A model is defined by one matrix: a resistance ``R``
(the paper's first-order model) or a mobility ``M = R^-1`` (``oseen``, ``rpy``), built from a
self block ``s_nu I`` per sphere and, for each pair with ``r = x_mu - x_nu``, ``n = r / |r|``,
an off-diagonal block

    (alpha I + beta n n^T) / |r|.

A model is a small immutable pytree (:func:`vswim._pytree.pytree_dataclass`): its parameters,
if it has any, are leaves that ``jit``, ``vmap`` and ``grad`` see; its class fixes the formulas.
A new model is one module with a subclass of :class:`Model` decorated with :func:`register`.
"""

from __future__ import annotations

import abc
import itertools
from typing import ClassVar, TypeVar

import jax
import jax.numpy as jnp

from vswim._checks import ParameterTypeError
from vswim._linalg import solve_small
from vswim._registry import Registry

__all__ = ["Mobility", "Model", "ModelLike", "get", "model_names", "register"]


class Model(abc.ABC):
    """A hydrodynamic model (see the module docstring).

    Class attributes:
        name: the model's name, accepted everywhere as a shorthand for ``Model()``.
        coupling: the leading-order strength of the interaction between spheres relative to
            the paper's printed coupling ``delta`` (so the asymptotic drift is ``coupling``
            times the paper's formula): 1 for ``paper``, 1/2 for the physical Oseen coupling.
        is_resistance: whether the defining matrix is a resistance (``True``) or a mobility.
    """

    name: ClassVar[str]
    coupling: ClassVar[float]
    is_resistance: ClassVar[bool]

    @abc.abstractmethod
    def self_coefficient(self, drag_radius: jax.Array) -> jax.Array:
        """Diagonal block ``s_nu I``: ``s = R_nu`` for a resistance, ``1 / R_nu`` for a
        mobility (``R_nu`` the dimensionless drag radius)."""

    @abc.abstractmethod
    def pair_coefficients(
        self, dist: jax.Array, drag_nu: jax.Array, drag_mu: jax.Array, delta: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        """``(alpha, beta)`` of the off-diagonal block ``(alpha I + beta n n^T) / r`` of the
        pair at distance ``r = dist`` (units of ``L``) with drag radii ``R_nu``, ``R_mu``.
        Elementwise in every argument, so that a solve can write a block out entry by entry
        where the geometry allows."""

    def apply(self, matrix: jax.Array, rhs: jax.Array) -> jax.Array:
        """``R rhs`` from the model's defining ``matrix``: a product for a resistance, a solve
        for a mobility."""
        return matrix @ rhs if self.is_resistance else solve_small(matrix, rhs)

    def pair_block(
        self, r: jax.Array, drag_nu: jax.Array, drag_mu: jax.Array, delta: jax.Array
    ) -> jax.Array:
        """Off-diagonal block ``(alpha I + beta n n^T) / |r|`` for separation ``r``, ``(2, 2)``."""
        dist = jnp.sqrt(r @ r)
        n = r / dist
        alpha, beta = self.pair_coefficients(dist, drag_nu, drag_mu, delta)
        return (alpha * jnp.eye(2) + beta * jnp.outer(n, n)) / dist

    def coupling_matrix(
        self, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
    ) -> jax.Array:
        """The matrix the model is defined by, shape ``(2N, 2N)``: the resistance ``R`` or the
        mobility ``M = R^-1``.

        Args:
            positions: sphere centres, shape ``(N, 2)``, units of ``L``.
            drag_radii: dimensionless drag radii ``R_nu``, shape ``(N,)``.
            delta: ``3 R_char / (2 L)``.
        """
        n = positions.shape[0]
        self_term = self.self_coefficient(drag_radii)
        blocks = [[jnp.zeros((2, 2))] * n for _ in range(n)]
        for nu in range(n):
            blocks[nu][nu] = self_term[nu] * jnp.eye(2)
        # Pair by pair, so that no tensor is ever evaluated at r = 0 (whose gradient would be
        # NaN even if masked out afterwards).
        for nu, mu in itertools.combinations(range(n), 2):
            r = positions[mu] - positions[nu]
            block = self.pair_block(r, drag_radii[nu], drag_radii[mu], delta)
            blocks[nu][mu], blocks[mu][nu] = block, block.T
        return jnp.block(blocks)

    def resistance_matrix(
        self, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
    ) -> jax.Array:
        """Resistance ``R`` (shape ``(2N, 2N)``) with friction forces ``F = -R v``; arguments
        as for :meth:`coupling_matrix` (a mobility is inverted)."""
        matrix = self.coupling_matrix(positions, drag_radii, delta)
        if self.is_resistance:
            return matrix
        return solve_small(matrix, jnp.eye(matrix.shape[0]))

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class Mobility(Model):
    """A model defined by its mobility ``M = R^-1``: the self block of sphere ``nu`` is
    ``I / R_nu`` (Stokes drag), the pairs are the subclass's."""

    is_resistance = False

    def self_coefficient(self, drag_radius: jax.Array) -> jax.Array:
        """``s = 1 / R_nu``."""
        return 1.0 / drag_radius


ModelLike = Model | str
M = TypeVar("M", bound=type[Model])

#: The models by name.
MODELS_BY_NAME: Registry[type[Model]] = Registry("hydro", "hydro", lambda cls: cls.name)


def register(cls: M) -> M:
    """Class decorator: make ``cls.name`` a shorthand for ``cls()`` everywhere."""
    MODELS_BY_NAME.register(cls)
    return cls


def model_names() -> tuple[str, ...]:
    """The names of the registered models, in the order they were registered."""
    return MODELS_BY_NAME.names()


def get(hydro: ModelLike) -> Model:
    """The model ``hydro`` stands for: a :class:`Model` as it is, or a registered name.

    Raises:
        ParameterError: (parameter ``"hydro"``) an unknown name.
        ParameterTypeError: neither a model nor a string.
    """
    if isinstance(hydro, Model):
        return hydro
    if not isinstance(hydro, str):
        raise ParameterTypeError(
            "hydro",
            f"hydro must be one of {MODELS_BY_NAME.allowed()} or a vswim.hydro.Model, "
            f"got {hydro!r}",
        )
    return MODELS_BY_NAME.get(hydro)()
