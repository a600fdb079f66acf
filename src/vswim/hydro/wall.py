"""``wall`` and ``blake``: a no-slip plane wall at ``height`` below the robot, which is held in its
own plane, parallel to the wall (docs/model.md §7).

Geometry: ``z`` is the distance from the wall, the sphere centres lie at ``z = h`` (``h`` the
``height``, units of ``L``), ``e_z`` points from the wall into the fluid. The 3D mobility of the
spheres (units of docs/model.md §1: ``delta / 2`` times ``8 pi eta`` times the physical
mobility, lengths in ``L``) is

    M_nu,nu = self term (below),
    M_nu,mu = (delta / 2) [S(x_nu - x_mu) + W(x_nu, x_mu)],

``S`` the free-space pair tensor of the unbounded model the wall model tends to (``rpy`` for
``wall``, ``oseen`` for ``blake``) and ``W`` the image system of a point force above a no-slip
plane (Blake 1971, Proc. Camb. Phil. Soc. 70, 303). ``wall`` applies the Faxén operators
``(1 + a_nu^2 / 6 lap_x)(1 + a_mu^2 / 6 lap_y)`` of the two spheres to it, which is the
Rotne-Prager-Blake tensor of Swan & Brady (2007, Phys. Fluids 19, 113306) for spheres of any
radii; ``blake`` takes the point-force image as it is. For spheres at one height, with
in-plane separation ``rho = |x_nu - x_mu|``, ``e = (x_nu - x_mu) / rho`` and
``R = sqrt(rho^2 + 4 h^2)`` (the distance to the image), ``W`` has the blocks

    W_pp = A I + (B - A) e e^T,   W_pn = C e,   W_np = -C' e^T,   W_nn = D,

with ``p`` the two in-plane components, ``n`` the normal one, ``q = (a_nu^2 + a_mu^2) / 6`` and
``Q = a_nu^2 a_mu^2 / 36``:

    A = -(R^2 + 2h^2)/R^3 + 2 q (12h^2 - R^2)/R^5 + 24 Q (R^2 - 20h^2)/R^7
    B = -2(R^4 - 4R^2 h^2 + 12h^4)/R^5 + 4 q (R^4 - 30R^2 h^2 + 120h^4)/R^7
        - 96 Q (R^4 - 35R^2 h^2 + 140h^4)/R^9
    D = -(R^4 + 2R^2 h^2 + 24h^4)/R^5 - 2 q (R^4 + 24R^2 h^2 - 240h^4)/R^7
        - 24 Q (3R^4 - 120R^2 h^2 + 560h^4)/R^9
    C = rho h [-12h^2/R^5 + 40 a_nu^2 h^2/R^7 + 4 a_mu^2 (10h^2 - R^2)/R^7
        + 240 Q (3R^2 - 28h^2)/R^9]

(``C'`` is ``C`` with ``a_nu`` and ``a_mu`` swapped, so that ``M`` is symmetric; ``q = Q = 0``
for ``blake``). Their limit ``rho -> 0`` gives the self terms, which are ``1 / R_nu`` times the
Swan-Brady brackets (with ``a = a_nu = (2 delta / 3) R_nu``)

    parallel: 1 - 9a/(16h) + a^3/(8h^3) - a^5/(16h^5),
    normal:   1 - 9a/(8h) + a^3/(2h^3) - a^5/(8h^5),

and ``1 - 9a/(16h)``, ``1 - 9a/(8h)`` for ``blake`` (Faxén's series for the parallel one has
also ``-45 a^4 / (256 h^4)``, which a pairwise tensor misses).

The robot is held in its plane: every normal velocity is zero, and the normal forces are the
multipliers of that constraint. With ``F = -R v`` the friction forces of docs/model.md §1,
``v = -M F``: the normal rows give the normal forces ``F_n = -M_nn^-1 M_np F_p`` and the
in-plane rows the held mobility, the Schur complement ``M_pp - M_pn M_nn^-1 M_np`` (not ``M_pp``:
in-plane forces induce normal velocities near a wall), which :meth:`PlaneWall.coupling_matrix`
returns (:meth:`PlaneWall.held_matrix` with the normal blocks, :class:`vswim.hydro.
NormalConstraint`, from which :func:`vswim.balance.instantaneous_general` reports the normal
forces). Released, with the in-plane forces as they are, the spheres would move normally at
``-M_np F_p = M_nn F_n`` (positive: away from the wall). The model is dissipative where the 3D
mobility is positive definite: where ``M_nn`` and the held mobility both are.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import ParameterError, Real, as_float64, check_range, is_concrete
from vswim._linalg import solve
from vswim._pytree import pytree_dataclass
from vswim.hydro.base import (
    Model,
    NormalConstraint,
    block_matrix,
    pair_matrix,
    pair_separations,
    register,
    sphere_pairs,
)

__all__ = ["Blake", "PlaneWall", "Wall"]


def _image(
    rho: jax.Array, h: jax.Array, a_field: jax.Array | None, a_source: jax.Array | None
) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array, jax.Array]:
    """``(A, B, C, C', D)`` of the image system (module docstring) for spheres at height ``h``
    a distance ``rho`` apart, with Faxén radii ``a_field`` (the sphere whose velocity it is)
    and ``a_source`` (the sphere the force is on; ``C'`` with the two swapped); ``None`` for
    the point-force image. Written in ``t = h^2 / R^2`` and ``u = 1 / R^2``."""
    u = 1.0 / (rho**2 + 4.0 * h**2)
    w, t = jnp.sqrt(u), h**2 * u
    a = -(1.0 + 2.0 * t)
    b = -2.0 * (1.0 + t * (12.0 * t - 4.0))
    d = -(1.0 + t * (2.0 + 24.0 * t))
    c = c_swapped = -12.0 * t
    if a_field is not None and a_source is not None:
        f2, s2 = a_field**2, a_source**2
        q, big_q = u * (f2 + s2) / 6.0, u * u * f2 * s2 / 36.0
        a = a + 2.0 * q * (12.0 * t - 1.0) + 24.0 * big_q * (1.0 - 20.0 * t)
        b = b + 4.0 * q * (1.0 + t * (120.0 * t - 30.0))
        b = b - 96.0 * big_q * (1.0 + t * (140.0 * t - 35.0))
        d = d - 2.0 * q * (1.0 + t * (24.0 - 240.0 * t))
        d = d - 24.0 * big_q * (3.0 + t * (560.0 * t - 120.0))
        common = c + 240.0 * big_q * (3.0 - 28.0 * t)
        c = common + u * (40.0 * f2 * t + 4.0 * s2 * (10.0 * t - 1.0))
        c_swapped = common + u * (40.0 * s2 * t + 4.0 * f2 * (10.0 * t - 1.0))
    scale = rho * h * w * u
    return w * a, w * b, scale * c, scale * c_swapped, w * d


class PlaneWall(Model):
    """A no-slip plane wall at ``height`` below the robot, held in its plane (see the module
    docstring); the subclasses fix the spheres' finite size.

    Attributes:
        height: distance ``h`` from the wall to the plane of the sphere centres, units of
            ``L``; ``> 0``, and :func:`vswim.simulate` refuses ``h`` not above every sphere's
            radius. A pytree leaf: swept, vmapped and differentiated like a robot parameter.

    Class attributes:
        finite_size: whether the Faxén operators of the spheres act on the image (``wall``)
            or not (``blake``).
        far_field: the registered model it tends to as ``height`` grows.
    """

    height: jax.Array

    is_resistance = False
    pairwise = False
    closed_forms = False
    coupling = 0.5
    breakdown_hint = "raise the height or use a smaller delta"
    finite_size: ClassVar[bool]

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", as_float64("height", self.height))
        check_range("height", self.height, low=0.0)

    # ---- the pairwise interface does not apply ---------------------------------------------

    def self_coefficient(self, drag_radius: jax.Array) -> jax.Array:
        """Not defined: the held mobility is not built pair by pair (:attr:`pairwise`)."""
        raise TypeError(f"the {self.name!r} model is not pairwise: use coupling_matrix")

    def pair_coefficients(
        self, dist: jax.Array, drag_nu: jax.Array, drag_mu: jax.Array, delta: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        """Not defined: the held mobility is not built pair by pair (:attr:`pairwise`)."""
        raise TypeError(f"the {self.name!r} model is not pairwise: use coupling_matrix")

    # ---- the 3D mobility and the robot held in its plane ------------------------------------

    def blocks(
        self, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
    ) -> tuple[jax.Array, jax.Array, jax.Array]:
        """The blocks ``(M_pp, M_pn, M_nn)`` of the 3D mobility, shapes ``(2N, 2N)`` (in-plane,
        sphere-major as everywhere), ``(2N, N)`` and ``(N, N)``; ``M_np = M_pn^T``. Arguments
        as for :meth:`coupling_matrix`."""
        n = positions.shape[0]
        h = self.height
        a = (2.0 * delta / 3.0) * drag_radii
        x = a / h
        if self.finite_size:
            parallel = 1.0 - 9.0 / 16.0 * x + x**3 / 8.0 - x**5 / 16.0
            normal = 1.0 - 9.0 / 8.0 * x + x**3 / 2.0 - x**5 / 8.0
        else:
            parallel, normal = 1.0 - 9.0 / 16.0 * x, 1.0 - 9.0 / 8.0 * x
        c = 0.5 * delta
        # every pair nu < mu at once, sep = x_nu - x_mu
        nu, mu = sphere_pairs(n)
        minus_sep, rho = pair_separations(positions)
        e = -minus_sep / rho[:, None]
        # free space: Rotne-Prager-Yamakawa (Oseen for point forces) at equal heights
        if self.finite_size:
            s = (a[nu] ** 2 + a[mu] ** 2) / rho**2
            alpha, beta = (1.0 + s / 3.0) / rho, (1.0 - s) / rho
            big_a, big_b, c_nu_mu, c_mu_nu, d = _image(rho, h, a[nu], a[mu])
        else:
            alpha = beta = 1.0 / rho
            big_a, big_b, c_nu_mu, c_mu_nu, d = _image(rho, h, None, None)
        eye = jnp.eye(2)[None]
        outer = e[:, :, None] * e[:, None, :]
        isotropic = (alpha + big_a)[:, None, None]
        radial = (beta + big_b - big_a)[:, None, None]
        block = c * (isotropic * eye + radial * outer)
        m_pp = block_matrix(pair_matrix((parallel / drag_radii)[:, None, None] * eye, block, block))
        # in-plane velocity of nu from a normal force on mu, and of mu from one on nu
        pn = pair_matrix(jnp.zeros((n, 2)), c * c_nu_mu[:, None] * e, -c * c_mu_nu[:, None] * e)
        m_pn = pn.transpose(0, 2, 1).reshape(2 * n, n)
        coupling = c * (alpha + d)
        m_nn = pair_matrix(normal / drag_radii, coupling, coupling)
        return m_pp, m_pn, m_nn

    def held_matrix(
        self, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
    ) -> tuple[jax.Array, NormalConstraint]:
        """The held in-plane mobility ``M_pp - M_pn M_nn^-1 M_np``, shape ``(2N, 2N)``, and the
        normal blocks ``(M_pn, M_nn, M_nn^-1 M_np)`` (arguments as for
        :meth:`vswim.hydro.Model.coupling_matrix`)."""
        m_pp, m_pn, m_nn = self.blocks(positions, drag_radii, delta)
        solved = solve(m_nn, m_pn.T, symmetric=True)
        return m_pp - m_pn @ solved, NormalConstraint(m_pn, m_nn, solved)

    def coupling_matrix(
        self, positions: jax.Array, drag_radii: jax.Array, delta: jax.Array
    ) -> jax.Array:
        """The held in-plane mobility ``M_pp - M_pn M_nn^-1 M_np`` (:meth:`held_matrix`)."""
        return self.held_matrix(positions, drag_radii, delta)[0]

    def boundary_clearance(self, physical_radii: jax.Array) -> jax.Array:
        """``height - max(a_nu)``: the gap between the wall and the lowest sphere surface."""
        return self.height - jnp.max(physical_radii)

    def check_spheres(self, physical_radii: jax.Array) -> None:
        """``height`` must exceed every sphere radius ``a_nu = (2 delta / 3) R_nu``."""
        if not (is_concrete(self.height) and is_concrete(physical_radii)):
            return  # under a transformation: SwimResult.clearance counts the wall
        largest = float(np.max(np.asarray(physical_radii)))
        if not float(self.height) > largest:
            raise ParameterError(
                "height",
                f"height must exceed every sphere radius a = (2 delta / 3) R (the largest is "
                f"{largest:.4g} L): the spheres would cut the wall, got {float(self.height)!r}",
            )


@register
@pytree_dataclass
class Wall(PlaneWall):
    """The Rotne-Prager-Blake mobility of finite spheres above a no-slip wall, held in their
    plane (Swan & Brady 2007; tends to ``rpy`` as ``height`` grows). ``height`` in ``L``,
    default 1."""

    height: jax.Array = 1.0  # type: ignore[assignment]

    name = "wall"
    finite_size = True
    far_field = "rpy"

    if TYPE_CHECKING:  # the constructor takes any real number, stored as float64

        def __init__(self, height: Real = 1.0) -> None: ...


@register
@pytree_dataclass
class Blake(PlaneWall):
    """The point-force Blake tensor above a no-slip wall, held in their plane (Blake 1971; its
    far-field limit: tends to ``oseen`` as ``height`` grows). ``height`` in ``L``, default 1."""

    height: jax.Array = 1.0  # type: ignore[assignment]

    name = "blake"
    finite_size = False
    far_field = "oseen"
    breakdown_hint = "raise the height, use hydro = 'wall' (finite spheres) or a smaller delta"

    if TYPE_CHECKING:  # the constructor takes any real number, stored as float64

        def __init__(self, height: Real = 1.0) -> None: ...
