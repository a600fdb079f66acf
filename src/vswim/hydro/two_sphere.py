"""The exact mobility of two rigid spheres in unbounded Stokes flow: a converged reference.

What is computed. Two rigid spheres of radii ``a1``, ``a2`` with centres ``x1``, ``x2`` at
distance ``r = |x2 - x1| > a1 + a2`` in unbounded fluid of viscosity ``mu`` at zero Reynolds
number. The forces ``F_i`` and torques ``T_i`` the spheres exert on the fluid are linear in their
velocities ``U_i`` and angular velocities ``Omega_i``: ``(F, T) = R (U, Omega)`` with the
``12 x 12`` grand resistance ``R`` (symmetric positive definite). With the spheres free to
rotate (``T_1 = T_2 = 0``) the translations follow from the forces through the ``6 x 6``
translational mobility ``U_i = sum_j M_ij F_j``, the force-to-translation block of ``R^-1``.
With ``e = (x2 - x1) / r`` each ``3 x 3`` block is, by symmetry,

    6 pi mu a1 M_ij = x_ij e e^T + y_ij (I - e e^T),

which defines the six dimensionless mobility functions ``x11, x12, x22, y11, y12, y22``
(Batchelor 1976; Jeffrey & Onishi 1984 write them ``x^a_ij``, ``y^a_ij``). **Every one of them
is normalised by the Stokes drag coefficient of sphere 1, 6 pi mu a1**, so that far apart
``x11, y11 -> 1``, ``x22, y22 -> a1 / a2`` and ``x12 ~ 3 a1 / (2 r)``, ``y12 ~ 3 a1 / (4 r)``.
The functions depend only on ``a2 / a1`` and ``r / a1``; lengths may be in any unit, the same for
radii and distance.

Method: multipole collocation with Lamb's general solution. About each centre the flow is
expanded in the decaying Lamb solutions of degree ``n = 1 .. n_i`` (``xi = (x - x_i) / a_i``,
``rho = |xi|``, viscosity 1)

    u = sum_n [ curl(xi chi_{-n-1}) + grad Phi_{-n-1}
                - (n - 2) / (2 n (2n - 1)) rho^2 grad p_{-n-1}
                + (n + 1) / (n (2n - 1)) xi p_{-n-1} ],

``p``, ``Phi``, ``chi`` spanned by the real decaying solid harmonics
``rho^(-n-1) P_n^m(cos theta) {cos, sin}(m phi)``; ``p_{-n-1}`` is the pressure (times
``1 / a_i``). Each basis field is an exact Stokes flow decaying at infinity (verified by
tests/test_two_sphere.py); the degree-1 terms are the Stokeslet (``p = A . xi / rho^3`` gives
``u = (A / rho + (A . xi) xi / rho^3) / 2``, force ``F = 4 pi mu a_i A`` on the fluid), the
potential dipole and the rotlet (``chi = B . xi / rho^3``, torque ``T = 8 pi mu a_i^2 B``). The
rigid-body velocities ``U_i + Omega_i x (x - x_i)`` of the 12 unit motions are imposed at
collocation points on both surfaces (Gauss-Legendre in ``cos theta`` times uniform ``phi``, the
line of centres as polar axis, weighted by the quadrature weights so that the residual
approximates its surface ``L2`` norm; about 2.5 times more equations than unknowns), the
coefficients are found by :func:`numpy.linalg.lstsq`, and ``R`` is read off the degree-1
coefficients of each sphere. The spheres share an axis, so only azimuthal orders ``m <= 1``
are excited by a rigid motion; the columns then split into four classes (axial, swirl, and the
two transverse planes) orthogonal on the grid, solved separately (identical to one solve with
every column and higher ``m``, to rounding: ``split=False``, ``m_max > 1``).

Convergence (measured; the defaults are checked by tests/test_two_sphere.py). The image
singularities of sphere ``i`` accumulate at the limit point of the coaxal system inside it, at
distance ``q_i a_i`` from its centre (the bispherical foci; equal spheres at
``r = 2 a cosh(alpha)`` have ``q = exp(-alpha)``). The boundary residual falls like ``q^n`` and
the forces, being variational, like ``q^(2n)``. With ``q`` the larger ratio and ``n`` its
sphere's degree (the other sphere is truncated where its ``q_i^(n_i)`` matches,
``n_i = n ln q / ln q_i``), the largest relative error of the six functions against a reference
at ``n + 30 .. n + 50`` was measured for radius ratios ``a2 / a1`` of 0.2, 0.5, 1, 2, 5 and
gaps of 0.05-5 times the smaller radius at ``0.004-0.64`` times
:func:`error_estimate` ``= 0.1 n q^(2n) / (1 - q)^3`` (equal spheres at gap ``0.1 a``:
``2.6e-7, 6.8e-10, 1.6e-12`` at ``n = 30, 40, 50``). By default ``n_max`` is the smallest
degree with an estimate at most ``tol = 1e-10``, and the measured errors of the default are
``0.8-3.1e-11`` on that grid: converged to better than ``1e-10`` (so to ``1e-8`` with a wide
margin) at every gap of at least ``0.05 min(a1, a2)``. Cost on one core: equal spheres need
``n_max = 46`` at gap ``0.1 a`` (0.15 s), 28 at ``0.25 a`` (0.05 s), 13 at ``a`` (0.02 s); radii
1:2 need 83 at gap ``0.1 a1`` (0.25 s) and 123 at ``0.05 a1`` (0.9 s), radii 1:5 need 203 (and
42 for the small sphere) at gap ``0.1 a1`` (1-2 s). The default stops where ``n_1 + n_2`` would
exceed 320 (about 4 s), at gaps of ``0.0106``, ``0.019`` and ``0.063`` times the smaller
radius for radius ratios 1, 2 and 5: closer spheres raise, with the ``n_max`` they would need.

A reference, not on the differentiable path: the solver is float64 NumPy, without JAX.
:func:`pair_error` compares a registered model's pair mobility (``oseen``, ``rpy``, evaluated by
the model's own JAX code) with this one.

References: H. Lamb, *Hydrodynamics* (1932), §335; J. Happel & H. Brenner, *Low Reynolds Number
Hydrodynamics* (1965), §3.2; G. K. Batchelor (1976), J. Fluid Mech. 74, 1; D. J. Jeffrey &
Y. Onishi (1984), J. Fluid Mech. 139, 261; M. Stimson & G. B. Jeffery (1926), Proc. R. Soc. A
111, 110.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import jax
import numpy as np
from numpy.typing import ArrayLike, NDArray

from vswim._checks import ParameterError, ParameterTypeError, require_x64
from vswim._compile import jit
from vswim.hydro.base import Model, ModelLike, get

__all__ = [
    "DEFAULT_TOL",
    "MAX_DEFAULT_TERMS",
    "LambLabel",
    "TwoSphereMobility",
    "collocation_resistance",
    "error_estimate",
    "lamb_basis",
    "limit_point_ratios",
    "model_mobility",
    "pair_error",
    "pair_errors",
    "required_n_max",
    "two_sphere_mobility",
    "two_sphere_resistance",
]

Float = NDArray[np.float64]

#: The estimated relative error (:func:`error_estimate`) the default ``n_max`` reaches.
DEFAULT_TOL = 1e-10
#: The largest total degree ``n_1 + n_2`` chosen by default (about 4 s per pair on one core);
#: smaller gaps raise.
MAX_DEFAULT_TERMS = 320
#: The smallest truncation degree of either expansion.
MIN_N = 4
#: Collocation rings per degree (``n_theta = ceil(OVERSAMPLE (n + 2))``).
OVERSAMPLE = 1.25
#: The constant of :func:`error_estimate` (the measured errors are ``0.0004-0.064 n
#: q^(2n) / (1 - q)^3``).
ESTIMATE_FACTOR = 0.1

Family = Literal["p", "phi", "chi"]
Kind = Literal["cos", "sin"]


class LambLabel(NamedTuple):
    """One field of Lamb's decaying solution: degree ``n``, azimuthal order ``m``, ``kind``
    (``cos`` or ``sin`` of ``m phi``; ``cos`` for ``m = 0``) and ``family``: ``p`` (the
    pressure harmonic), ``phi`` (the potential ``grad Phi``) or ``chi`` (the toroidal
    ``curl(xi chi)``)."""

    n: int
    m: int
    kind: Kind
    family: Family


# ---- Lamb's decaying solution ----------------------------------------------------------------


def _legendre_derivatives(mu: Float, n_top: int, k_top: int) -> Float:
    """``D[k, n] = d^k P_n / dmu^k`` at ``mu``, ``k <= k_top``, ``n <= n_top``, from Bonnet's
    recurrence differentiated ``k`` times:
    ``(n + 1) P_{n+1}^(k) = (2n + 1)(mu P_n^(k) + k P_n^(k-1)) - n P_{n-1}^(k)``."""
    d = np.zeros((k_top + 1, n_top + 2, *mu.shape))
    d[0, 0] = 1.0
    d[0, 1] = mu
    for k in range(k_top + 1):
        for n in range(1 if k == 0 else 0, n_top + 1):
            lower = k * d[k - 1, n] if k else 0.0
            before = n * d[k, n - 1] if n else 0.0
            d[k, n + 1] = ((2 * n + 1) * (mu * d[k, n] + lower) - before) / (n + 1)
    return d


def lamb_basis(
    points: ArrayLike, n_max: int, m_max: int = 1
) -> tuple[list[LambLabel], Float, Float]:
    """Lamb's decaying Stokes flows at ``points`` (shape ``(P, 3)``, units of the sphere's
    radius about its centre; viscosity 1).

    The harmonic of ``(n, m, kind)`` is ``rho^(-n-1-m) P_n^(m)(z / rho) Re/Im (x + i y)^m``
    (``P_n^(m)`` the ``m``-th derivative of the Legendre polynomial: the unnormalised
    ``rho^(-n-1) P_n^m(cos theta) {cos, sin}(m phi)``, regular off the origin, the axis
    included). Its three flows are, with ``f`` the harmonic (see the module docstring),
    ``p``: ``-(n - 2) / (2n(2n - 1)) rho^2 grad f + (n + 1) / (n(2n - 1)) xi f`` with pressure
    ``f``; ``phi``: ``grad f``; ``chi``: ``curl(xi f) = grad f x xi``, both without pressure.

    Returns:
        ``(labels, velocity, pressure)``: ``K`` labels, the velocities (shape ``(K, P, 3)``)
        and pressures (shape ``(K, P)``) of the fields, in ``n``, ``m``, kind, family order.
    """
    xi = np.asarray(points, dtype=np.float64)
    x, y, z = xi[:, 0], xi[:, 1], xi[:, 2]
    rho = np.sqrt(x * x + y * y + z * z)
    mu = z / rho
    d = _legendre_derivatives(mu, n_max, m_max + 1)
    w = x + 1j * y
    rho2 = (rho * rho)[:, None]
    # d(z / rho) / dxi
    dmu = -(z / rho**3)[:, None] * xi
    dmu[:, 2] += 1.0 / rho
    labels: list[LambLabel] = []
    velocities: list[Float] = []
    pressures: list[Float] = []
    for n in range(1, n_max + 1):
        c_grad = -(n - 2) / (2 * n * (2 * n - 1))
        c_pos = (n + 1) / (n * (2 * n - 1))
        for m in range(min(n, m_max) + 1):
            power = rho ** (-n - 1 - m)
            g = power * d[m, n]
            grad_g = (-(n + 1 + m) * g / rho**2)[:, None] * xi + (power * d[m + 1, n])[
                :, None
            ] * dmu
            wm = w**m
            wm1 = m * w ** (m - 1) if m else np.zeros_like(w)
            zero = np.zeros_like(x)
            # d/dx (x + iy)^m = m w^(m-1), d/dy = i m w^(m-1)
            pairs: list[tuple[Kind, Float, Float]] = [
                ("cos", wm.real, np.stack([wm1.real, -wm1.imag, zero], axis=1))
            ]
            if m:
                pairs.append(("sin", wm.imag, np.stack([wm1.imag, wm1.real, zero], axis=1)))
            for kind, h, grad_h in pairs:
                f = g * h
                grad_f = h[:, None] * grad_g + g[:, None] * grad_h
                labels += [LambLabel(n, m, kind, fam) for fam in ("p", "phi", "chi")]
                velocities += [
                    c_grad * rho2 * grad_f + c_pos * xi * f[:, None],
                    grad_f,
                    np.cross(grad_f, xi),
                ]
                pressures += [f, zero, zero]
    return labels, np.stack(velocities), np.stack(pressures)


def _symmetry_class(label: LambLabel) -> str | None:
    """Which rigid motions of coaxial spheres (axis ``z``) the field can take part in:
    ``axial`` (``U_z``), ``swirl`` (``Omega_z``), ``xz`` (``U_x``, ``Omega_y``), ``yz``
    (``U_y``, ``Omega_x``); ``None`` for ``m >= 2``, which no rigid motion excites."""
    if label.m == 0:
        return "swirl" if label.family == "chi" else "axial"
    if label.m == 1:
        # chi's flow grad f x xi has the parity opposite to its harmonic's
        return "xz" if (label.kind == "cos") != (label.family == "chi") else "yz"
    return None


#: The unit rigid motions (0-2 translation, 3-5 rotation of a sphere) of each class.
_CLASS_MOTIONS = {"axial": (2,), "swirl": (5,), "xz": (0, 4), "yz": (1, 3)}


def _surface_grid(n_theta: int, n_phi: int) -> tuple[Float, Float]:
    """Unit-sphere points (Gauss-Legendre in ``cos theta`` x uniform ``phi``) and weights."""
    t, wt = np.polynomial.legendre.leggauss(n_theta)
    phi = 2.0 * np.pi * (np.arange(n_phi) + 0.5) / n_phi
    tt, pp = np.meshgrid(t, phi, indexing="ij")
    s = np.sqrt(1.0 - tt**2)
    points = np.stack([s * np.cos(pp), s * np.sin(pp), tt], axis=-1).reshape(-1, 3)
    weights = np.repeat(wt, n_phi) * (2.0 * np.pi / n_phi)
    return points, weights


def collocation_resistance(
    radii: Sequence[float],
    heights: Sequence[float],
    n_max: int | Sequence[int],
    *,
    m_max: int = 1,
    split: bool = True,
) -> Float:
    """The grand resistance of rigid spheres on a common axis by Lamb-solution collocation.

    Args:
        radii: sphere radii ``a_i``.
        heights: their centres ``(0, 0, z_i)`` on the ``z`` axis (non-overlapping spheres).
        n_max: the truncation degree of each sphere's expansion (one for all, or one each).
        m_max: the highest azimuthal order kept; only ``m <= 1`` is excited (``m_max > 1``
            needs ``split=False`` and checks that).
        split: solve the four symmetry classes separately (:func:`_symmetry_class`) rather
            than all columns at once; the same result, several times faster.

    Returns:
        ``R``, shape ``(6N, 6N)``, with viscosity ``mu = 1``: ``(F_1, T_1, F_2, T_2, ...)`` the
        forces and torques (about the centres) the spheres exert on the fluid, of the motions
        ``(U_1, Omega_1, U_2, Omega_2, ...)``. A single sphere gives ``6 pi a I`` and
        ``8 pi a^3 I``.
    """
    count = len(radii)
    degrees = [int(n) for n in n_max] if isinstance(n_max, Sequence) else [int(n_max)] * count
    if len(heights) != count or len(degrees) != count:
        raise ParameterError("heights", "radii, heights and n_max need one entry per sphere")
    if split and m_max != 1:
        raise ParameterError("m_max", "m_max > 1 adds nothing to a split solve; pass split=False")
    n_phi = 2 * m_max + 4
    centres = [np.array([0.0, 0.0, float(z)]) for z in heights]
    grids = [_surface_grid(math.ceil(OVERSAMPLE * (n + 2)), n_phi) for n in degrees]
    points = [centres[j] + radii[j] * grids[j][0] for j in range(count)]
    root_w = [radii[j] * np.sqrt(grids[j][1]) for j in range(count)]
    columns: list[Float] = []
    labels: list[tuple[int, LambLabel]] = []
    for i in range(count):
        rows = []
        for j in range(count):
            found, vel, _ = lamb_basis((points[j] - centres[i]) / radii[i], degrees[i], m_max)
            rows.append((root_w[j][None, :, None] * vel).reshape(len(found), -1).T)
        labels += [(i, lab) for lab in found]
        columns.append(np.concatenate(rows, axis=0))
    a_mat = np.concatenate(columns, axis=1)
    scale = np.linalg.norm(a_mat, axis=0)
    a_mat /= scale
    rhs = np.zeros((a_mat.shape[0], 6 * count))
    start = 0
    for j in range(count):
        rel = points[j] - centres[j]
        stop = start + rel.size
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1.0
            rhs[start:stop, 6 * j + k] = (
                root_w[j][:, None] * np.broadcast_to(e, rel.shape)
            ).ravel()
            rhs[start:stop, 6 * j + 3 + k] = (root_w[j][:, None] * np.cross(e, rel)).ravel()
        start = stop
    coef: Float = np.zeros((a_mat.shape[1], 6 * count))
    if split:
        classes = [_symmetry_class(lab) for _, lab in labels]
        for name, motions in _CLASS_MOTIONS.items():
            cols = [q for q, c in enumerate(classes) if c == name]
            motion = [6 * j + k for j in range(count) for k in motions]
            solution = np.linalg.lstsq(a_mat[:, cols], rhs[:, motion], rcond=None)[0]
            coef[np.ix_(cols, motion)] = solution
    else:
        coef = np.asarray(np.linalg.lstsq(a_mat, rhs, rcond=None)[0], dtype=np.float64)
    coef /= scale[:, None]
    index = {lab: q for q, lab in enumerate(labels)}
    resistance = np.zeros((6 * count, 6 * count))
    for i in range(count):
        # the x, y, z harmonics of degree 1
        dipoles: list[tuple[int, Kind]] = [(1, "cos"), (1, "sin"), (0, "cos")]
        for k, (m, kind) in enumerate(dipoles):
            a = radii[i]
            resistance[6 * i + k] = 4.0 * np.pi * a * coef[index[(i, LambLabel(1, m, kind, "p"))]]
            resistance[6 * i + 3 + k] = (
                8.0 * np.pi * a**2 * coef[index[(i, LambLabel(1, m, kind, "chi"))]]
            )
    return resistance


# ---- convergence control ---------------------------------------------------------------------


def _check_pair(a1: float, a2: float, dist: float) -> tuple[float, float, float]:
    values = []
    for name, value in (("a1", a1), ("a2", a2), ("dist", dist)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ParameterTypeError(name, f"{name} must be a real number, got {value!r}")
        v = float(value)
        if not math.isfinite(v) or v <= 0.0:
            raise ParameterError(name, f"{name} must be positive and finite, got {v!r}")
        values.append(v)
    a1, a2, dist = values
    gap = dist - a1 - a2
    if gap <= 0.0:
        raise ParameterError(
            "dist",
            f"the spheres overlap or touch: centre distance {dist!r} <= a1 + a2 = {a1 + a2!r} "
            f"(gap {gap!r}); the mobility is defined for separated spheres only",
        )
    return a1, a2, dist


def limit_point_ratios(a1: float, a2: float, dist: float) -> tuple[float, float]:
    """``(q1, q2)``: the distance of the limit point (bispherical focus) inside each sphere from
    its centre, over its radius; sphere ``i``'s expansion converges like ``q_i^n``.

    The limit points are the pair inverse in both spheres: on the axis at ``z0 -+ c`` from
    sphere 1's centre, with ``z0 = (r^2 + a1^2 - a2^2) / (2 r)`` (the radical plane) and
    ``c^2 = z0^2 - a1^2``.
    """
    a1, a2, dist = _check_pair(a1, a2, dist)
    z0 = (dist * dist + a1 * a1 - a2 * a2) / (2.0 * dist)
    # z0 - c and r - z0 - c written without cancellation: (z0 - c)(z0 + c) = a1^2
    c = math.sqrt(max(z0 * z0 - a1 * a1, 0.0))
    z1 = dist - z0
    return a1 / (z0 + c), a2 / (z1 + c)


def error_estimate(a1: float, a2: float, dist: float, n_max: int) -> float:
    """The a-priori estimate ``0.1 n q^(2n) / (1 - q)^3`` of the largest relative error of the
    six mobility functions at truncation ``n = n_max`` (``q`` the larger of
    :func:`limit_point_ratios`); the measured errors are 0.01-0.65 times it (module docstring).
    """
    q = max(limit_point_ratios(a1, a2, dist))
    return ESTIMATE_FACTOR * n_max * q ** (2 * n_max) / (1.0 - q) ** 3


def required_n_max(a1: float, a2: float, dist: float, tol: float = DEFAULT_TOL) -> int:
    """The smallest ``n_max >= 4`` whose :func:`error_estimate` is at most ``tol``."""
    q = max(limit_point_ratios(a1, a2, dist))
    if q <= 0.0:
        return MIN_N
    factor = ESTIMATE_FACTOR / (1.0 - q) ** 3
    # the smallest n with factor q^(2n) <= tol: no smaller n can have factor n q^(2n) <= tol
    n = max(MIN_N, math.ceil(math.log(tol / factor) / (2.0 * math.log(q))))
    while factor * n * q ** (2 * n) > tol:
        n += 1
    return n


def _degrees(a1: float, a2: float, dist: float, n_max: int) -> tuple[int, int]:
    """Each sphere's truncation: ``n_max`` for the slower one, ``n_max ln q / ln q_i`` else."""
    q1, q2 = limit_point_ratios(a1, a2, dist)
    q = max(q1, q2)

    def degree(qi: float) -> int:
        if qi >= q:
            return n_max
        return max(MIN_N, min(n_max, math.ceil(n_max * math.log(q) / math.log(qi))))

    return degree(q1), degree(q2)


def _resolve_n_max(a1: float, a2: float, dist: float, n_max: int | None, tol: float) -> int:
    if not (isinstance(tol, (int, float)) and 0.0 < tol < 1.0):
        raise ParameterError("tol", f"tol must lie in (0, 1), got {tol!r}")
    needed = required_n_max(a1, a2, dist, tol)
    gap = dist - a1 - a2
    where = f"gap {gap:.3g} = {gap / min(a1, a2):.3g} x the smaller radius (radii {a1}, {a2})"
    if n_max is None:
        if sum(_degrees(a1, a2, dist, needed)) > MAX_DEFAULT_TERMS:
            raise ParameterError(
                "n_max",
                f"{where}: the multipole expansion needs n_max = {needed} to reach an estimated "
                f"relative error {tol:g}, beyond the default limit (n_1 + n_2 <= "
                f"{MAX_DEFAULT_TERMS}; the cost grows like the cube); pass n_max={needed} "
                "explicitly to run it anyway, loosen tol, or use the lubrication asymptotics "
                "(Jeffrey & Onishi 1984) at such gaps",
            )
        return needed
    if isinstance(n_max, bool) or not isinstance(n_max, (int, np.integer)) or n_max < 1:
        raise ParameterError("n_max", f"n_max must be a positive integer, got {n_max!r}")
    if int(n_max) < needed:
        estimate = error_estimate(a1, a2, dist, int(n_max))
        raise ParameterError(
            "n_max",
            f"{where}: n_max = {int(n_max)} is not converged (estimated relative error "
            f"{estimate:.1e} > tol = {tol:g}); use n_max >= {needed} (or n_max=None), or "
            "loosen tol",
        )
    return int(n_max)


# ---- the pair ----------------------------------------------------------------------------------


def two_sphere_resistance(
    a1: float,
    a2: float,
    dist: float,
    *,
    n_max: int | None = None,
    tol: float = DEFAULT_TOL,
) -> Float:
    """The ``12 x 12`` grand resistance of the pair, sphere 1 at the origin, sphere 2 at
    ``dist e_z``, viscosity 1 (:func:`collocation_resistance`); ``n_max`` and ``tol`` as for
    :func:`two_sphere_mobility`."""
    a1, a2, dist = _check_pair(a1, a2, dist)
    n = _resolve_n_max(a1, a2, dist, n_max, tol)
    return collocation_resistance([a1, a2], [0.0, dist], list(_degrees(a1, a2, dist, n)))


@dataclasses.dataclass(frozen=True)
class TwoSphereMobility:
    """The translational mobility of two torque-free spheres (see the module docstring).

    Attributes:
        a1, a2: the radii; dist: the centre distance (one length unit).
        n_max: the truncation degree used; error_estimate: :func:`error_estimate` at it.
        x11, x12, x22: ``6 pi mu a1`` times the mobility along the line of centres: velocity
            of sphere 1 per unit force on sphere 1, of sphere 1 per force on 2 (= of 2 per
            force on 1), of sphere 2 per force on 2.
        y11, y12, y22: the same perpendicular to the line of centres.
    """

    a1: float
    a2: float
    dist: float
    n_max: int
    error_estimate: float
    x11: float
    x12: float
    x22: float
    y11: float
    y12: float
    y22: float

    def functions(self) -> dict[str, float]:
        """The six functions by name."""
        names = ("x11", "x12", "x22", "y11", "y12", "y22")
        return {name: getattr(self, name) for name in names}

    def _blocks(self, e: Float) -> Float:
        ee = np.outer(e, e)
        perp = np.eye(e.size) - ee
        b11 = self.x11 * ee + self.y11 * perp
        b12 = self.x12 * ee + self.y12 * perp
        b22 = self.x22 * ee + self.y22 * perp
        return np.block([[b11, b12], [b12, b22]])

    def matrix(self, direction: ArrayLike = (1.0, 0.0, 0.0)) -> Float:
        """``6 pi mu a1 M``, shape ``(6, 6)``: ``(U_1, U_2) = M (F_1, F_2)`` for sphere 2 at
        ``x1 + dist e``, ``e`` the unit vector along ``direction`` (3D)."""
        e = np.asarray(direction, dtype=np.float64)
        if e.shape != (3,) or not np.linalg.norm(e) > 0.0:
            raise ParameterError("direction", f"direction must be a nonzero 3-vector, got {e!r}")
        return self._blocks(e / np.linalg.norm(e))

    def planar(self, positions: ArrayLike) -> Float:
        """``6 pi mu a1 M`` restricted to the plane of the centres, shape ``(4, 4)``,
        sphere-major ``(x_1, y_1, x_2, y_2)`` as the project's planar models give it, for
        ``positions`` (shape ``(2, 2)``: sphere 1's and sphere 2's centres, in the plane) at the
        distance :attr:`dist`."""
        p = np.asarray(positions, dtype=np.float64)
        if p.shape != (2, 2):
            raise ParameterError("positions", f"positions must have shape (2, 2), got {p.shape}")
        sep = p[1] - p[0]
        length = float(np.linalg.norm(sep))
        if not abs(length - self.dist) <= 1e-9 * self.dist:
            raise ParameterError(
                "positions",
                f"the centres are {length!r} apart, this mobility is for distance {self.dist!r}",
            )
        return self._blocks(sep / length)


def two_sphere_mobility(
    a1: float,
    a2: float,
    dist: float,
    *,
    n_max: int | None = None,
    tol: float = DEFAULT_TOL,
) -> TwoSphereMobility:
    """The exact translational mobility of two torque-free rigid spheres.

    Args:
        a1, a2: the radii.
        dist: the centre distance, ``> a1 + a2`` (same unit as the radii).
        n_max: the truncation degree of the (slower) expansion; ``None``: the smallest with an
            :func:`error_estimate` below ``tol`` (46 for equal spheres at gap ``0.1 a``).
        tol: the estimated relative error to reach (default ``1e-10``).

    Raises:
        ParameterError: overlapping or touching spheres (``"dist"``); a gap too small for
            ``n_max`` (or, by default, for ``n_1 + n_2 <= 320``) to reach ``tol``
            (``"n_max"``; the message says which ``n_max`` would).
    """
    a1, a2, dist = _check_pair(a1, a2, dist)
    n = _resolve_n_max(a1, a2, dist, n_max, tol)
    resistance = collocation_resistance([a1, a2], [0.0, dist], list(_degrees(a1, a2, dist, n)))
    mobility = np.linalg.inv(resistance) * (6.0 * np.pi * a1)
    # sphere 1 at the origin, sphere 2 on +z: z is along the line of centres, x across it
    return TwoSphereMobility(
        a1=a1,
        a2=a2,
        dist=dist,
        n_max=n,
        error_estimate=error_estimate(a1, a2, dist, n),
        x11=float(mobility[2, 2]),
        x12=float(0.5 * (mobility[2, 8] + mobility[8, 2])),
        x22=float(mobility[8, 8]),
        y11=float(mobility[0, 0]),
        y12=float(0.5 * (mobility[0, 6] + mobility[6, 0])),
        y22=float(mobility[6, 6]),
    )


# ---- the project's models against it -----------------------------------------------------------


def model_mobility(model: ModelLike, radii: Sequence[float], dist: float) -> dict[str, float]:
    """A project model's six pair mobility functions, normalised as :class:`TwoSphereMobility`.

    The spheres (radii ``radii = (a1, a2)``, centre distance ``dist``, one length unit: for a
    robot, ``Robot.physical_radii()`` and distances in ``L``) are given to the model as drag
    radii ``R_i = a_i / R_char`` with ``R_char = (a1 + a2) / 2`` and
    ``delta = 3 R_char / (2 L)`` (so that ``a_i = (2 delta / 3) R_i``, docs/model.md §1); the
    model's mobility, in units of ``1 / (6 pi mu R_char)``, is multiplied by ``a1 / R_char``.
    The result does not depend on the choice of ``R_char``.

    Raises:
        ParameterError: (``"hydro"``) a model :func:`pair_error` refuses (see there).
        PrecisionError: JAX's x64 mode is off (the models are evaluated in JAX).
    """
    require_x64("vswim.hydro.two_sphere.model_mobility")
    resolved = get(model)
    if resolved.far_field is not None:
        raise ParameterError(
            "hydro",
            f"the {resolved.name!r} model has a wall below the spheres, so its pair mobility "
            "depends on the height as well; the two-sphere reference is for unbounded fluid",
        )
    if type(resolved).coupling != 0.5:
        raise ParameterError(
            "hydro",
            f"the {resolved.name!r} model's coupling is defined in the seed paper's convention, "
            f"{type(resolved).coupling / 0.5:g} times the physical Oseen value (docs/model.md "
            "§2), so its pair mobility differs from Stokes flow by O(1) at every distance, not "
            "by a near-field error; compare 'oseen' or 'rpy'",
        )
    a1, a2, dist = _check_pair(radii[0], radii[1], dist)
    r_char = 0.5 * (a1 + a2)
    # NumPy arrays into the program (jnp.array of Python floats would compile one per array)
    positions = np.array([[0.0, 0.0], [dist, 0.0]], dtype=np.float64)
    drag = np.array([a1 / r_char, a2 / r_char], dtype=np.float64)
    delta = np.float64(1.5 * r_char)
    matrix = np.asarray(_pair_matrix(resolved, positions, drag, delta, resolved.is_resistance))
    m = np.linalg.inv(matrix) if resolved.is_resistance else matrix
    m = m * (a1 / r_char)
    return {
        "x11": float(m[0, 0]),
        "x12": float(m[0, 2]),
        "x22": float(m[2, 2]),
        "y11": float(m[1, 1]),
        "y12": float(m[1, 3]),
        "y22": float(m[3, 3]),
    }


@functools.partial(jit, static_argnums=4)
def _pair_matrix(
    model: Model, positions: jax.Array, drag: jax.Array, delta: jax.Array, resistance: bool
) -> jax.Array:
    """The model's resistance (``resistance``) or coupling matrix of two spheres, compiled as
    one program (applied eagerly, its operations would compile a program each)."""
    if resistance:
        return model.resistance_matrix(positions, drag, delta)
    return model.coupling_matrix(positions, drag, delta)


def pair_errors(
    model: ModelLike,
    radii: Sequence[float],
    dist: float,
    *,
    n_max: int | None = None,
    exact: TwoSphereMobility | None = None,
) -> dict[str, float]:
    """The signed relative errors ``(f_model - f) / f`` of a model's six pair mobility functions
    (:func:`model_mobility`) against the exact ones; arguments as for :func:`pair_error`."""
    got = model_mobility(model, radii, dist)
    if exact is None:
        exact = two_sphere_mobility(float(radii[0]), float(radii[1]), float(dist), n_max=n_max)
    elif not np.allclose([exact.a1, exact.a2, exact.dist], [radii[0], radii[1], dist]):
        raise ParameterError("exact", "exact is the mobility of another pair")
    want = exact.functions()
    return {k: (got[k] - want[k]) / want[k] for k in want}


def pair_error(
    model: ModelLike,
    radii: Sequence[float],
    dist: float,
    *,
    n_max: int | None = None,
    exact: TwoSphereMobility | None = None,
) -> float:
    """The relative error of a model's pair mobility: ``max |f_model - f| / |f|`` over the six
    functions ``f`` in ``x11, x12, x22, y11, y12, y22`` (:func:`pair_errors` gives each).

    Why this measure: the self functions and the coupling functions are compared each with
    itself, so the error of the coupling (which drives every hydrodynamic interaction effect,
    the drift of a swimmer included) counts in full. A matrix norm of the ``4 x 4`` in-plane
    difference over the exact norm would be dominated by the self blocks, of order ``r / a``
    larger than the couplings, and would understate a coupling error by that factor. It is
    scale free (the same in any normalisation of the functions) and the same for any placement
    of the pair in the plane.

    What dominates it: far apart, ``rpy``'s error is that of ``x11`` (or ``x22``),
    ``(15/4) a1 a2^3 / r^4`` relative, and ``oseen``'s that of ``x12``,
    ``(a1^2 + a2^2) / (3 r^2)``. Both models keep the isolated-sphere self mobility, so both
    miss the reflected self term, which grows fastest as the gap closes: below a gap of about
    the smaller radius (equal spheres) both errors are the same ``x11`` error, and they tell
    the models apart only in their couplings (:func:`pair_errors`).

    Args:
        model: a registered model name or :class:`vswim.hydro.Model` of spheres in unbounded
            fluid in the physical convention (``oseen``, ``rpy``). ``paper`` is refused with a
            :class:`~vswim._checks.ParameterError` (``"hydro"``): its coupling is twice the
            physical Oseen value by the paper's convention, so its "error" is ``O(1)`` at every
            distance; ``wall`` and ``blake`` are refused too (not unbounded fluid).
        radii: ``(a1, a2)``, the physical radii (for a robot ``Robot.physical_radii()``, in
            ``L``); dist: the centre distance in the same unit.
        n_max: passed to :func:`two_sphere_mobility` (default: converged to ``1e-10``).
        exact: the exact mobility of this pair, if already computed.
    """
    errors = pair_errors(model, radii, dist, n_max=n_max, exact=exact)
    return max(abs(v) for v in errors.values())
