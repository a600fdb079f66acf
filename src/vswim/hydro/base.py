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
if it has any, are leaves that ``jit``, ``vmap`` and ``grad`` see (the wall's ``height``); its
class fixes the formulas. A new model is one module with a subclass of :class:`Model` decorated
with :func:`register`.

What a model can do beyond its matrix is said by class attributes and hooks with defaults for
spheres in unbounded fluid: :attr:`Model.pairwise` (its matrix is built pair by pair from
:meth:`Model.self_coefficient` and :meth:`Model.pair_coefficients`, which the robots' fast
solves use), :attr:`Model.closed_forms` (the small-amplitude closed forms of docs/model.md §3
and §5 hold), :meth:`Model.held_matrix` (with the normal blocks of a 3D mobility whose spheres
are held in their plane, :class:`NormalConstraint`), :meth:`Model.boundary_clearance` and
:meth:`Model.check_spheres` (a boundary of the fluid the spheres must not cut).
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar, NamedTuple, TypeVar, cast

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import ParameterError, ParameterTypeError
from vswim._linalg import solve
from vswim._registry import Registry

__all__ = [
    "Mobility",
    "Model",
    "ModelLike",
    "NormalConstraint",
    "block_matrix",
    "get",
    "model_class",
    "model_names",
    "pair_matrix",
    "pair_separations",
    "register",
    "sphere_pairs",
]


def sphere_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The pairs ``(nu, mu)``, ``nu < mu``, of ``n`` spheres, as two static index vectors of
    length ``P = n (n - 1) / 2`` (row-major: ``(0, 1), (0, 2), ..., (n - 2, n - 1)``)."""
    nu, mu = np.triu_indices(n, 1)
    return nu, mu


def pair_separations(positions: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``r_p = x_mu - x_nu`` for every pair ``p = (nu, mu)`` of :func:`sphere_pairs`, shape
    ``(P, d)``, and its length, ``(P,)``: all pairs at once, so that the program does not grow
    with the number of spheres, and no pair at zero separation (whose tensor and gradient
    would be infinite or NaN)."""
    nu, mu = sphere_pairs(positions.shape[0])
    r = positions[mu] - positions[nu]
    return r, jnp.sqrt(jnp.sum(r * r, axis=-1))


def pair_matrix(diagonal: jax.Array, upper: jax.Array, lower: jax.Array) -> jax.Array:
    """The ``(n, n, ...)`` array with ``diagonal[nu]`` at ``(nu, nu)``, ``upper[p]`` at
    ``(nu, mu)`` and ``lower[p]`` at ``(mu, nu)`` for the pairs ``p = (nu, mu)`` of
    :func:`sphere_pairs` (entries of any trailing shape): one gather with static indices."""
    n = diagonal.shape[0]
    nu, mu = sphere_pairs(n)
    index = np.empty((n, n), dtype=int)
    index[np.arange(n), np.arange(n)] = np.arange(n)
    index[nu, mu] = n + np.arange(nu.size)
    index[mu, nu] = n + nu.size + np.arange(nu.size)
    return jnp.concatenate([diagonal, upper, lower])[index]


def block_matrix(blocks: jax.Array) -> jax.Array:
    """``(n, n, d, d)`` blocks as the ``(n d, n d)`` matrix, sphere-major."""
    n, _, d, _ = blocks.shape
    return blocks.transpose(0, 2, 1, 3).reshape(n * d, n * d)


class NormalConstraint(NamedTuple):
    """The normal blocks of the 3D mobility of ``N`` spheres held in their plane by normal
    forces (the multipliers of zero normal velocities; near a wall, docs/model.md §7).

    Attributes:
        coupling: ``M_pn``, shape ``(2N, N)``: in-plane velocities (sphere-major) of unit normal
            forces; ``M_np = M_pn^T``.
        mobility: ``M_nn``, shape ``(N, N)``: normal velocities of unit normal forces.
        solved: ``M_nn^-1 M_np``, shape ``(N, 2N)``: with friction forces ``F_p`` in the plane,
            the normal friction forces are ``F_n = -solved F_p``.
    """

    coupling: jax.Array
    mobility: jax.Array
    solved: jax.Array


class Model(abc.ABC):
    """A hydrodynamic model (see the module docstring).

    Class attributes:
        name: the model's name, accepted everywhere as a shorthand for ``Model()``.
        coupling: the leading-order strength of the interaction between spheres relative to
            the paper's printed coupling ``delta`` (so the asymptotic drift is ``coupling``
            times the paper's formula): 1 for ``paper``, 1/2 for the physical Oseen coupling.
        is_resistance: whether the defining matrix is a resistance (``True``) or a mobility.
        pairwise: whether :meth:`coupling_matrix` is built pair by pair from
            :meth:`self_coefficient` and :meth:`pair_coefficients` (spheres in unbounded
            fluid). Only then do the robots' fast solves (:meth:`vswim.robots.Robot.
            instantaneous`), which write those blocks out, apply; otherwise the general
            ``2n x 2n`` solve of :mod:`vswim.balance` is taken.
        closed_forms: whether the small-amplitude closed forms of an unbounded fluid
            (docs/model.md §3, §5), times :attr:`coupling`, are this model's leading order.
        breakdown_hint: what to change where the model is not dissipative (for messages).
        far_field: the registered model this one tends to far from every boundary of the
            fluid (``None`` for a model of unbounded fluid).
    """

    name: ClassVar[str]
    coupling: ClassVar[float]
    is_resistance: ClassVar[bool]
    pairwise: ClassVar[bool] = True
    closed_forms: ClassVar[bool] = True
    breakdown_hint: ClassVar[str] = "use hydro = 'rpy', a smaller delta or a wider V"
    far_field: ClassVar[str | None] = None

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
        return matrix @ rhs if self.is_resistance else solve(matrix, rhs, symmetric=True)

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

        The blocks of all pairs ``nu < mu`` are evaluated at once (:func:`pair_separations`), so
        that the program does not grow with ``N``, and placed by one gather
        (:func:`pair_matrix`): the block of ``(nu, mu)`` there, its transpose at ``(mu, nu)``,
        so that the matrix is symmetric to the bit.

        Args:
            positions: sphere centres, shape ``(N, 2)``, units of ``L``.
            drag_radii: dimensionless drag radii ``R_nu``, shape ``(N,)``.
            delta: ``3 R_char / (2 L)``.
        """
        nu, mu = sphere_pairs(positions.shape[0])
        r, dist = pair_separations(positions)
        unit = r / dist[:, None]
        alpha, beta = self.pair_coefficients(dist, drag_radii[nu], drag_radii[mu], delta)
        eye = jnp.eye(2)[None]
        outer = unit[:, :, None] * unit[:, None, :]
        blocks = (alpha[:, None, None] * eye + beta[:, None, None] * outer) / dist[:, None, None]
        self_blocks = self.self_coefficient(drag_radii)[:, None, None] * eye
        return block_matrix(pair_matrix(self_blocks, blocks, jnp.swapaxes(blocks, 1, 2)))

    def resistance_matrix(
        self, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
    ) -> jax.Array:
        """Resistance ``R`` (shape ``(2N, 2N)``) with friction forces ``F = -R v``; arguments
        as for :meth:`coupling_matrix` (a mobility is inverted)."""
        matrix = self.coupling_matrix(positions, drag_radii, delta)
        if self.is_resistance:
            return matrix
        return solve(matrix, jnp.eye(matrix.shape[0]), symmetric=True)

    # ---- what a model may add to its matrix ------------------------------------------------

    def held_matrix(
        self, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
    ) -> tuple[jax.Array, NormalConstraint | None]:
        """:meth:`coupling_matrix`, and the :class:`NormalConstraint` of spheres held in their
        plane by normal forces (near a wall), from one evaluation of the 3D mobility; ``None``
        in unbounded fluid, where the plane is a plane of symmetry and no normal force arises.
        Arguments as for :meth:`coupling_matrix`."""
        return self.coupling_matrix(positions, drag_radii, delta), None

    def boundary_clearance(self, physical_radii: jax.Array) -> jax.Array | None:
        """The smallest gap (units of ``L``) between a sphere's surface (radii
        ``physical_radii``) and a boundary of the fluid; ``None`` for unbounded fluid."""
        del physical_radii
        return None

    def check_spheres(self, physical_radii: jax.Array) -> None:
        """Raise :class:`~vswim._checks.ParameterError` (naming the model parameter) where the
        spheres of radii ``physical_radii`` (units of ``L``, concrete) do not fit the fluid's
        domain; nothing to check in unbounded fluid."""
        del physical_radii

    # ---- parameters -------------------------------------------------------------------------

    def parameters(self) -> dict[str, jax.Array]:
        """The model's parameters (its pytree leaves), by name; empty for most models."""
        return {name: getattr(self, name) for name in self.parameter_names()}

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """The names of the model's parameters (the keys a config's ``[model]`` may give)."""
        fields = dataclasses.fields(cast(Any, cls))
        return tuple(f.name for f in fields if not f.metadata.get("static", False))

    def replace(self, **values: Any) -> Model:
        """This model with some of its parameters replaced (through the constructor, so
        concrete values are checked; traced values pass through)."""
        for name in values:
            if name not in self.parameter_names():
                has = ", ".join(self.parameter_names()) or "none"
                raise ParameterError(
                    name, f"the {self.name!r} model has no parameter {name!r} (it has {has})"
                )
        return type(self)(**(self.parameters() | values))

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


def model_class(name: str) -> type[Model]:
    """The class of the model registered as ``name`` (its class attributes and parameter names
    without building one).

    Raises:
        ParameterError: (parameter ``"hydro"``) an unknown name.
    """
    return MODELS_BY_NAME.get(name)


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
