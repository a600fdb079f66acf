"""Small-amplitude theory of any robot: local connection, curvature, power metric, optimal strokes.

At zero Reynolds number the body velocity ``xi = (U_x, U_y, Omega)`` is linear in the shape
rate (:mod:`vswim.balance`):

    xi = -A(q) dq/dtau,          P = dq/dtau . G(q) dq/dtau,

with ``A`` the *local connection* (``3 x m``, one column ``A_j`` per shape coordinate) and ``G``
the *power metric* (``m x m``, symmetric positive definite: the dissipation of the shape motions
with the body's reaction included). Both are computed here for any robot and model by
differentiating the exact instantaneous solve, not from a formula of the robot's.

For a stroke ``q = q0 + eps q~(tau)`` the body frame moves by ``dg/dtau = g xi`` in SE(2).
Expanding in ``eps`` (Magnus), the net motion over one period is, to ``O(eps^3)``,

    log g(2 pi) = eps^2 sum_{j<k} F_jk a_jk,        a_jk = oint q~_j dq~_k,

with the *curvature* ``F_jk = -(d_j A_k - d_k A_j) + [A_j, A_k]`` of the connection at ``q0``
(the exterior derivative, plus the Lie bracket of se(2), ``[X, Y] = (w_Y u^y_X - w_X u^y_Y,
w_X u^x_Y - w_Y u^x_X, 0)``, which makes a turning robot's translation depend on its rotation)
and ``a_jk`` the signed area the loop encloses in the ``(q_j, q_k)`` plane. Since the net motion
is ``O(eps^2)``, ``log g`` is the displacement ``(d_x, d_y)`` and the rotation ``dalpha`` of
:func:`vswim.simulate` up to ``O(eps^4)``. The body-frame mean ``<U_x>`` (``SwimResult.drift``)
is the first term alone, divided by ``2 pi``. The mean power is ``eps^2 <q~_tau . G(q0) q~_tau>``.

**Optimal strokes.** Write one harmonic as ``q~ = Re(z e^{i tau})`` (``z = C - i S`` over the
rows). For a direction ``c`` in se(2) (``(1, 0, 0)`` drift, ``(0, 0, 1)`` rotation) let
``Omega_c[j, k] = c . F_jk`` (antisymmetric) and ``H = i Omega_c`` (Hermitian). Then the motion
along ``c`` per period is ``eps^2 (pi / 2) z^H H z`` and the mean power ``eps^2 (1/2) z^H G z``:
mode ``k`` moves ``k`` times as far for ``k^2`` times the power, so at a fixed power the best
stroke is a single harmonic, the top eigenvector of the generalised Hermitian eigenproblem
``H z = sigma G z``; the best mean velocity along ``c`` is ``sigma_max P0 / 2`` and the best
efficiency ``(sum R) sigma_max^2 P0 / 4``. Under a bound ``|z| = A`` on the coefficients instead,
the efficiency ``(sum R) eps^2 (z^H H z)^2 / (8 z^H G z)`` is largest at a top eigenvector of
``H z = sigma (G + mu I) z`` for some ``mu > 0`` (its stationarity condition), found by a
one-dimensional search over ``mu``. These are *certificates*: no stroke does better at small
amplitude, and the gradient optimiser must reach them.

Units as in docs/model.md §1: lengths in ``L``, time in ``1/omega``, forces in
``6 pi eta R_char L omega``; ``A`` is dimensionless per unit of each shape coordinate, ``G`` in
``6 pi eta R_char L^2 omega`` per unit rate squared.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim import hydro as hydro_models
from vswim._checks import ParameterError, needs_x64
from vswim._compile import jit
from vswim.balance import instantaneous
from vswim.hydro import ModelLike
from vswim.robots.base import reference_shape, sphere_radii
from vswim.stroke import FourierStroke

if TYPE_CHECKING:
    from vswim.robots import Robot

__all__ = [
    "DIRECTIONS",
    "OptimalStroke",
    "best_at_power",
    "best_efficiency_at_amplitude",
    "connection",
    "curvature",
    "curvature_map",
    "loop_areas",
    "mean_power",
    "net_motion",
    "power_metric",
    "problem_optimum",
    "pulled_reference",
    "small_amplitude_drift",
]

#: Unit directions in se(2) of the motions an objective may ask for: the body-frame drift
#: along ``x``, the sideways drift along ``y`` and the rotation.
DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "rotation": (0.0, 0.0, 1.0),
}


def _shape(robot: Robot, q: jax.Array | None) -> jax.Array:
    return reference_shape(robot) if q is None else jnp.asarray(q, dtype=jnp.float64)


@needs_x64
def connection(robot: Robot, hydro: ModelLike = "paper", q: jax.Array | None = None) -> jax.Array:
    """The local connection ``A(q)``, shape ``(3, m)``: ``(U_x, U_y, Omega) = -A dq/dtau``.

    From the exact force- and torque-free solve at shape ``q`` (default the reference shape
    ``q0``), which is linear in the rate, by forward-mode differentiation in the rate.
    Traceable and differentiable in ``q`` and every robot and model parameter.
    """
    return _connection(robot, hydro_models.get(hydro), _shape(robot, q))


@jit
def _connection(robot: Robot, model: Any, q: jax.Array) -> jax.Array:
    def body_velocity(rate: jax.Array) -> jax.Array:
        return instantaneous(robot, q, rate, model).body_velocity

    return -jax.jacfwd(body_velocity)(jnp.zeros_like(q))


@needs_x64
def power_metric(robot: Robot, hydro: ModelLike = "paper", q: jax.Array | None = None) -> jax.Array:
    """The power metric ``G(q)``, shape ``(m, m)``: ``P = dq/dtau . G dq/dtau``.

    The multipliers of the shape constraints are ``lambda = G dq/dtau``
    (:class:`vswim.balance.Instant`), so ``G`` is their derivative in the rate (symmetrised:
    it is symmetric up to rounding for every reciprocal model).
    """
    return _power_metric(robot, hydro_models.get(hydro), _shape(robot, q))


@jit
def _power_metric(robot: Robot, model: Any, q: jax.Array) -> jax.Array:
    def multipliers(rate: jax.Array) -> jax.Array:
        return instantaneous(robot, q, rate, model).multipliers

    g = jax.jacfwd(multipliers)(jnp.zeros_like(q))
    return 0.5 * (g + g.T)


def _bracket(x: jax.Array, y: jax.Array) -> jax.Array:
    """The se(2) Lie bracket ``[X, Y]`` of ``(u_x, u_y, w)`` along the leading axis."""
    return jnp.stack([y[2] * x[1] - x[2] * y[1], x[2] * y[0] - y[2] * x[0], jnp.zeros_like(x[0])])


@needs_x64
def curvature(
    robot: Robot,
    hydro: ModelLike = "paper",
    q: jax.Array | None = None,
    *,
    bracket: bool = True,
) -> jax.Array:
    """The curvature ``F_jk = -(d_j A_k - d_k A_j) + [A_j, A_k]`` of the connection at ``q``,
    shape ``(3, m, m)``, antisymmetric in the last two axes (see the module docstring).

    ``F[:, j, k]`` is the net motion ``(d_x, d_y, dalpha)`` per unit of the area
    ``oint q~_j dq~_k`` per ``eps^2``. ``bracket = False`` leaves out the Lie bracket: what
    remains is the body-frame mean velocity's form (``<U_x> = eps^2 sum_{j<k} F_jk a_jk /
    (2 pi)``), the same for a robot that does not rotate.
    """
    return _curvature(robot, hydro_models.get(hydro), _shape(robot, q), bracket)


@functools.partial(jit, static_argnums=3)
def _curvature(robot: Robot, model: Any, q: jax.Array, bracket: bool) -> jax.Array:
    exterior, bracket_term = _curvature_parts(robot, model, q)
    return -exterior + bracket_term if bracket else -exterior


@jit
def _curvature_parts(robot: Robot, model: Any, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``d_j A_k - d_k A_j`` and ``[A_j, A_k]``, each ``(3, m, m)``."""
    a = _connection(robot, model, q)
    # da[:, k, j] = d A_k / d q_j
    da = jax.jacfwd(lambda x: _connection(robot, model, x))(q)
    exterior = jnp.swapaxes(da, 1, 2) - da  # [:, j, k] = d_j A_k - d_k A_j
    return exterior, jax.vmap(jax.vmap(_bracket, (None, 1), 1), (1, None), 1)(a, a)


@needs_x64
def loop_areas(stroke: FourierStroke) -> jax.Array:
    """Signed areas ``a_jk = oint q~_j dq~_k = pi sum_k k (C_jk S_lk - S_jk C_lk)`` of the
    stroke's loop projected onto each pair of shape coordinates, shape ``(m, m)``
    (antisymmetric; ``2 pi <q~_j dq~_k/dtau>``)."""
    k = jnp.arange(1, stroke.modes + 1, dtype=jnp.float64)
    c, s = stroke.cos, stroke.sin
    return jnp.pi * (jnp.einsum("k,jk,lk->jl", k, c, s) - jnp.einsum("k,jk,lk->jl", k, s, c))


@needs_x64
def net_motion(
    robot: Robot, stroke: FourierStroke, eps: Any, hydro: ModelLike = "paper"
) -> jax.Array:
    """The net motion per period ``(d_x, d_y, dalpha)`` at leading order, ``O(eps^2)``:
    ``eps^2 sum_{j<k} F_jk a_jk`` (lengths in ``L``, the angle in radians; compare with
    ``SwimResult.displacement`` and ``SwimResult.rotation``, equal up to ``O(eps^3)``)."""
    f = curvature(robot, hydro)
    return 0.5 * eps**2 * jnp.einsum("cjk,jk->c", f, loop_areas(stroke))


@needs_x64
def small_amplitude_drift(
    robot: Robot, stroke: FourierStroke, eps: Any, hydro: ModelLike = "paper"
) -> jax.Array:
    """The body-frame mean velocity ``<U_x>`` (``SwimResult.drift``, units ``L omega``) at
    leading order, ``O(eps^2)``, for any robot and model."""
    f = curvature(robot, hydro, bracket=False)
    return 0.25 / jnp.pi * eps**2 * jnp.einsum("jk,jk->", f[0], loop_areas(stroke))


@needs_x64
def mean_power(
    robot: Robot, stroke: FourierStroke, eps: Any, hydro: ModelLike = "paper"
) -> jax.Array:
    """The mean power ``eps^2 <q~_tau . G(q0) q~_tau> = eps^2 (1/2) sum_k k^2 (C_k . G C_k +
    S_k . G S_k)`` at leading order (units ``6 pi eta R_char L^2 omega^2``)."""
    g = power_metric(robot, hydro)
    k2 = jnp.arange(1, stroke.modes + 1, dtype=jnp.float64) ** 2
    c, s = stroke.cos, stroke.sin
    quad = jnp.einsum("k,jk,jl,lk->", k2, c, g, c) + jnp.einsum("k,jk,jl,lk->", k2, s, g, s)
    return 0.5 * eps**2 * quad


class OptimalStroke(NamedTuple):
    """A small-amplitude optimum: the best single harmonic and what it achieves.

    Attributes:
        stroke: the optimal stroke, one mode (``z = C - i S``, time shift fixed so that
            ``C[0]`` is its largest real part), scaled to the budget.
        motion: its net motion along the direction per period, ``eps^2 (pi / 2) z^H H z``
            (``L`` or radians).
        velocity: ``motion / (2 pi)``, the mean velocity along the direction.
        power: its mean power at ``eps``.
        efficiency: ``(sum R) velocity^2 / power`` (Lighthill's, for the drift direction).
        sigma: the top generalised eigenvalue of ``H z = sigma (G + mu I) z``.
        mu: the shift ``mu`` (0 for the power budget).
    """

    stroke: FourierStroke
    motion: float
    velocity: float
    power: float
    efficiency: float
    sigma: float
    mu: float


def _direction(direction: str | Any) -> np.ndarray:
    """The se(2) direction ``c``, shape ``(3,)``, of a name in :data:`DIRECTIONS` or a 3-vector.

    Raises:
        ParameterError: (``"direction"``) an unknown name or a vector of another shape.
    """
    if isinstance(direction, str):
        if direction not in DIRECTIONS:
            raise ParameterError(
                "direction",
                f"direction must be one of {', '.join(map(repr, DIRECTIONS))} or a 3-vector, "
                f"got {direction!r}",
            )
        direction = DIRECTIONS[direction]
    c = np.asarray(direction, dtype=float)
    if c.shape != (3,):
        raise ParameterError("direction", f"direction must have shape (3,), got {c.shape}")
    return c


def _forms(
    robot: Robot, hydro: ModelLike, direction: str | Any, bracket: bool
) -> tuple[np.ndarray, np.ndarray]:
    c = _direction(direction)
    f = np.asarray(curvature(robot, hydro, bracket=bracket))
    omega = np.einsum("c,cjk->jk", c, f)
    h = 1j * 0.5 * (omega - omega.T)
    return h, np.asarray(power_metric(robot, hydro))


def _top(h: np.ndarray, g: np.ndarray) -> tuple[float, np.ndarray]:
    """The largest ``sigma`` of ``h z = sigma g z`` and its ``z``, on the range of ``g``.

    ``g`` may be singular: a shape motion that is a rigid motion of the whole robot (the
    steering V turning both arms the same way about the apex) costs no power. Such a motion
    moves the body frame but not the robot, so a lab-frame form ``h`` vanishes on it and the
    problem lives on the range of ``g``; a form that does not vanish there (a body-frame mean of
    a robot with such a motion) is unbounded at fixed power.

    Raises:
        ParameterError: (``"direction"``) ``h`` does not vanish on the null space of ``g``.
    """
    values, vectors = np.linalg.eigh(g)
    keep = values > 1e-10 * values[-1]
    rest, null = vectors[:, keep], vectors[:, ~keep]
    if null.size and np.linalg.norm(h @ null) > 1e-8 * np.linalg.norm(h):
        raise ParameterError(
            "direction",
            "the motion is unbounded at fixed power: a shape motion that costs no power (a "
            "rigid motion of the whole robot) changes it; optimise a lab-frame quantity",
        )
    scale = 1.0 / np.sqrt(values[keep])
    b = (scale[:, None] * (rest.conj().T @ h @ rest)) * scale[None, :]
    top, eigenvectors = np.linalg.eigh(0.5 * (b + b.conj().T))
    return float(top[-1]), rest @ (scale * eigenvectors[:, -1])


def _harmonic(z: np.ndarray) -> FourierStroke:
    """The one-mode stroke ``Re(z e^{i tau})``, with the time shift that makes ``C`` largest."""
    # rotating z by a phase is a time shift; choose it so that the largest entry is real > 0
    j = int(np.argmax(np.abs(z)))
    z = z * np.exp(-1j * np.angle(z[j]))
    return FourierStroke(cos=np.real(z)[:, None], sin=-np.imag(z)[:, None])


def _outcome(
    robot: Robot, h: np.ndarray, g: np.ndarray, z: np.ndarray, eps: float, sigma: float, mu: float
) -> OptimalStroke:
    motion = float(eps**2 * 0.5 * np.pi * np.real(z.conj() @ h @ z))
    power = float(eps**2 * 0.5 * np.real(z.conj() @ g @ z))
    velocity = motion / (2.0 * np.pi)
    radii_sum = float(np.sum(sphere_radii(robot)[0]))
    return OptimalStroke(
        stroke=_harmonic(z),
        motion=motion,
        velocity=velocity,
        power=power,
        efficiency=radii_sum * velocity**2 / power if power > 0 else 0.0,
        sigma=sigma,
        mu=mu,
    )


@needs_x64
def best_at_power(
    robot: Robot,
    power: float,
    *,
    direction: str | Any = "x",
    hydro: ModelLike = "paper",
    eps: float = 1.0,
    bracket: bool = True,
) -> OptimalStroke:
    """The stroke of mean power ``power`` (``P0``, at amplitude ``eps``) that moves the robot
    farthest along ``direction`` per period at small amplitude (see the module docstring).

    ``direction``: ``"x"``, ``"y"``, ``"rotation"`` or a 3-vector in se(2). ``bracket =
    False`` optimises the body-frame mean velocity (``SwimResult.drift`` for ``"x"``) rather
    than the lab-frame net motion. The result's ``velocity`` is ``sigma_max P0 / 2`` and its
    ``efficiency`` ``(sum R) sigma_max^2 P0 / 4``. Concrete inputs only (NumPy eigensolver).
    """
    h, g = _forms(robot, hydro, direction, bracket)
    sigma, z = _top(h, g)
    # scale so that eps^2 (1/2) z^H G z = P0
    z = z * np.sqrt(2.0 * power / (eps**2 * np.real(z.conj() @ g @ z)))
    return _outcome(robot, h, g, z, eps, sigma, 0.0)


@needs_x64
def best_efficiency_at_amplitude(
    robot: Robot,
    amplitude: float,
    *,
    direction: str | Any = "x",
    hydro: ModelLike = "paper",
    eps: float = 1.0,
    bracket: bool = False,
) -> OptimalStroke:
    """The stroke whose coefficients have L2 norm ``amplitude`` (``|z| = A``) with the largest
    efficiency ``(sum R) V^2 / P`` along ``direction`` at small amplitude.

    The optimum is a top eigenvector of ``H z = sigma (G + mu I) z`` for the ``mu > 0`` that
    makes its efficiency largest, found by a grid over ``log mu`` refined by golden-section
    search (the efficiency is smooth and unimodal in ``log mu`` where it matters). ``bracket``
    defaults to ``False``: Lighthill's efficiency is made of the body-frame drift.
    """
    h, g = _forms(robot, hydro, direction, bracket)
    scale = float(np.trace(g)) / g.shape[0]

    def at(log_mu: float) -> tuple[float, OptimalStroke]:
        mu = scale * float(np.exp(log_mu))
        sigma, z = _top(h, g + mu * np.eye(g.shape[0]))
        z = z * amplitude / np.linalg.norm(z)
        out = _outcome(robot, h, g, z, eps, sigma, mu)
        return out.efficiency, out

    grid = np.linspace(np.log(1e-8), np.log(1e8), 321)
    values = [at(x)[0] for x in grid]
    i = int(np.argmax(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    ratio = 0.5 * (np.sqrt(5.0) - 1.0)
    a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    fa, fb = at(a)[0], at(b)[0]
    for _ in range(80):
        if fa > fb:
            hi, b, fb = b, a, fa
            a = hi - ratio * (hi - lo)
            fa = at(a)[0]
        else:
            lo, a, fa = a, b, fb
            b = lo + ratio * (hi - lo)
            fb = at(b)[0]
    return at(0.5 * (lo + hi))[1]


def _phase_family(h: np.ndarray, g: np.ndarray) -> tuple[float, float, float]:
    """For two shape coordinates and the paper's stroke ``q~_1 = cos(tau)``,
    ``q~_2 = cos(tau - theta)`` (``z = (1, e^{-i theta})``): ``z^H H z = 2 w sin(theta)`` and
    ``z^H G z = c + d cos(theta)``; returns ``(w, c, d)``."""
    return float(np.real(-1j * h[0, 1])), float(np.real(g[0, 0] + g[1, 1])), float(2 * g[0, 1])


@needs_x64
def pulled_reference(
    problem: Any, robot: Robot, reference: Callable[[Any, Robot], dict[str, Any] | None]
) -> dict[str, Any] | None:
    """The small-amplitude optimum of a problem of ``objective = "efficiency_pull"``: the one
    ``reference`` gives for the same problem with ``objective = "efficiency"``, its values
    (``"value"``, ``"equal_split_value"``) times ``D / (sum_nu R_nu)``.

    At a given geometry ``E_pull / E = D / (sum_nu R_nu)`` does not depend on the stroke
    (``D``, :func:`vswim.dynamics.pull_drag`, is the drag of the rigid mean shape ``q0``
    under the problem's model), so the two objectives share their optimal strokes and their
    optima are in that ratio; the ratio is reported as ``"pull_ratio"``. ``None`` where
    ``reference`` knows no optimum.
    """
    from vswim.dynamics import pull_drag

    ref = reference(dataclasses.replace(problem, objective="efficiency"), robot)
    if ref is None:
        return None
    radii_sum = float(np.sum(sphere_radii(robot)[0]))
    ratio = float(pull_drag(robot, problem.hydro)) / radii_sum
    out = dict(ref)
    for key in ("value", "equal_split_value"):
        if key in out:
            out[key] = float(out[key]) * ratio
    out["formula"] = f"E_pull = D / (sum R) x E, E: {ref['formula']}"
    out["pull_ratio"] = ratio
    return out


@needs_x64
def problem_optimum(problem: Any, robot: Robot) -> dict[str, Any] | None:
    """The small-amplitude optimum of an optimisation problem (:class:`vswim.objectives.
    Problem`) at ``robot``'s geometry, from the curvature and power metric: a certificate no
    stroke of the problem's family beats at small amplitude.

    Covers free Fourier strokes under a power budget (drift, efficiency, rotation) and under an
    amplitude budget (efficiency), and, for robots of two shape coordinates, the paper's phase
    and harmonic families; ``efficiency_pull`` as ``efficiency`` (:func:`pulled_reference`).
    Returns ``None`` elsewhere, or a dict with ``"value"`` (comparable with
    :attr:`vswim.objectives.Evaluation.value`), ``"formula"`` and, for a Fourier stroke, the
    optimal stroke's coefficients (``"stroke_cos"``, ``"stroke_sin"``).
    """
    kind = problem.kind
    if kind.quantity == "efficiency_pull":
        return pulled_reference(problem, robot, problem_optimum)
    if kind.direction is None:
        return None
    direction, bracket = kind.direction, kind.lab_frame
    eps, hydro = float(problem.eps), problem.hydro
    budget = float(problem.budget_value)
    efficiency = kind.quantity == "efficiency"
    rows = len(robot.shape_names)
    radii_sum = float(np.sum(sphere_radii(robot)[0]))
    per = "per period" if kind.quantity == "rotation" else "mean velocity"

    def out(value: float, formula: str, best: OptimalStroke | None = None, **extra: float):
        entry: dict[str, Any] = {"value": float(value), "formula": formula}
        if best is not None:
            entry["stroke_cos"] = np.asarray(best.stroke.cos).tolist()
            entry["stroke_sin"] = np.asarray(best.stroke.sin).tolist()
        return entry | {k: float(v) for k, v in extra.items()}

    if problem.stroke == "fourier" and problem.budget == "power":
        try:
            best = best_at_power(
                robot, budget, direction=direction, hydro=hydro, eps=eps, bracket=bracket
            )
        except ParameterError:
            return None  # unbounded at small amplitude: no certificate
        if efficiency:
            return out(best.efficiency, "E = (sum R) sigma_max^2 P0 / 4, H z = sigma G z", best)
        if kind.quantity == "rotation":
            return out(
                kind.sign * abs(best.motion),
                "dalpha = pi sigma_max P0 per period, H z = sigma G z",
                best,
            )
        return out(kind.sign * best.velocity, f"{per} sigma_max P0 / 2, H z = sigma G z", best)
    if efficiency and (
        (problem.stroke == "fourier" and problem.budget == "amplitude")
        or (problem.stroke == "harmonic" and rows == 2)
    ):
        best = best_efficiency_at_amplitude(
            robot, budget, direction=direction, hydro=hydro, eps=eps, bracket=bracket
        )
        return out(
            best.efficiency,
            "max over mu of E at the top eigenvector of H z = sigma (G + mu I) z, |z| = A",
            best if problem.stroke == "fourier" else None,
        )
    if rows != 2 or problem.stroke not in ("phase", "harmonic"):
        return None
    h, g = _forms(robot, hydro, direction, bracket)
    w, c, d = _phase_family(h, g)
    # the value is the rotation per period, eps^2 (pi/2) z^H H z, or a mean velocity, a 2 pi-th
    factor = 0.5 * np.pi if kind.quantity == "rotation" else 0.25
    if kind.sign * w <= 0 and not efficiency:
        return None  # the family's loops (0 < theta < pi) all run the other way
    if problem.stroke == "harmonic":  # |z| = A, theta and split free: z^H H z <= A^2 |w|
        return out(
            factor * eps**2 * budget**2 * w, "A^2 lambda_max(H) at theta = pi/2, beta = pi/4",
            theta=np.pi / 2, beta=np.pi / 4,
        )  # fmt: skip
    if not efficiency:  # z^H H z = 2 w sin(theta)
        return out(factor * eps**2 * 2 * w, "2 w sin(theta) at theta = pi/2", theta=np.pi / 2)
    # E(theta) ~ sin^2(theta) / (c + d cos theta), largest where d cos^2 + 2 c cos + d = 0
    cos_theta = -d / (np.sqrt(c**2 - d**2) + c) if d != 0 else 0.0
    theta = float(np.arccos(cos_theta))
    velocity = 0.25 * eps**2 * 2 * w * np.sin(theta)
    power = 0.5 * eps**2 * (c + d * cos_theta)
    return out(
        radii_sum * velocity**2 / power,
        "E = (sum R) V^2 / P at the best theta (d cos^2 + 2 c cos + d = 0)",
        theta=theta,
    )


@needs_x64
def curvature_map(
    robot: Robot,
    pair: tuple[int, int],
    values: tuple[Any, Any],
    *,
    direction: str | Any = "x",
    hydro: ModelLike = "paper",
    bracket: bool = True,
) -> np.ndarray:
    """The curvature ``c . F_jk(q)`` of the motion along ``direction`` over a grid of the shape
    coordinates ``(q_j, q_k) = pair``, the others held at ``q0``: what geometric-mechanics gait
    tools draw, the motion per unit of loop area near each shape (a small loop around ``q``
    moves the robot by ``eps^2 c . F_jk(q)`` times its signed area ``oint q~_j dq~_k``).

    Args:
        pair: the two shape coordinates, by index.
        values: the grid values of ``q_j`` and ``q_k`` (1-D arrays, units of the coordinates).
    Returns:
        ``(len(values[1]), len(values[0]))``: row ``b``, column ``a`` at ``q_j = values[0][a]``,
        ``q_k = values[1][b]``.
    """
    j, k = pair
    c = _direction(direction)
    model = hydro_models.get(hydro)
    qj, qk = np.meshgrid(np.asarray(values[0], float), np.asarray(values[1], float))
    q = np.tile(np.asarray(reference_shape(robot), dtype=float), (qj.size, 1))
    q[:, j], q[:, k] = qj.ravel(), qk.ravel()
    exterior, bracket_term = jax.vmap(lambda x: _curvature_parts(robot, model, x))(jnp.asarray(q))
    f = -exterior + bracket_term if bracket else -exterior
    return np.einsum("c,nc->n", c, np.asarray(f)[:, :, j, k]).reshape(qj.shape)
