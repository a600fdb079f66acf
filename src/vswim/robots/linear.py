"""The linear sphere chains of Najafi & Golestanian (2004): ``n >= 2`` collinear spheres.

Spheres at ``x_0 = 0``, ``x_i = l_1 + ... + l_i`` on the body axis (units of ``L``, the mean
rest arm length); the shape is ``q = (l_1, ..., l_{n-1})`` with mean ``(L_1, ..., L_{n-1})``,
the rest lengths normalised to mean 1, and ``l_i = L_i + eps l~_i``. The default is the
three-sphere robot with equal spheres and arms. Collinear spheres never couple motion along
the axis to motion across it, so the force balance is an ``n x n`` axial system
(:func:`collinear_instantaneous`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from vswim import analytic
from vswim import hydro as hydro_models
from vswim._checks import ParameterError, Real, as_float64, check_range, is_concrete, require_x64
from vswim._linalg import smallest_pivot
from vswim._pytree import pytree_dataclass
from vswim.balance import Instant
from vswim.hydro import Model, ModelLike
from vswim.hydro.base import pair_matrix, sphere_pairs
from vswim.robots.base import Robot, register
from vswim.stroke import FourierStroke, harmonic_stroke

if TYPE_CHECKING:
    from vswim.objectives import Problem

__all__ = ["LinearRobot", "collinear_instantaneous"]


def _normalised_to_mean_one(name: str, values: jax.Array, what: str) -> jax.Array:
    """``values`` (shape ``(m,)``, positive) scaled to mean 1, without overflow.

    Scaled to max 1 first, so that the sum cannot overflow (in two steps: XLA flushes the
    subnormal ``1 / max`` to zero for ``max > 4.5e307``); a value that then underflows to 0 is
    refused, naming ``name``.
    """
    root = jnp.sqrt(jnp.max(values))
    scaled = values / root / root
    out = float(values.shape[0]) * scaled / jnp.sum(scaled)
    if is_concrete(out) and not np.all(np.asarray(out) > 0):
        raise ParameterError(
            name,
            f"{what} normalised to mean 1 give "
            f"{np.array2string(np.asarray(out), precision=3)}: one underflows to 0 "
            "in float64, so their ratios must stay below about 1e300",
        )
    return out


@register
@pytree_dataclass
class LinearRobot(Robot):
    """A linear chain of ``n >= 2`` spheres joined by ``n - 1`` arms along the body axis
    (Najafi & Golestanian 2004; ``n = 3`` is their three-sphere swimmer, the default).

    Args:
        delta: ``3 R_char / (2 L) > 0`` with ``R_char`` the mean sphere radius and ``L`` the
            mean rest arm length.
        radii: the sphere radii ``(R_1, ..., R_n)``, shape ``(n,)``, in any unit; normalised
            to mean 1, so that the friction forces are in units of ``6 pi eta R_char L omega``
            as for the V-robot and the physical radii are ``a_i = (2 delta / 3) R_i`` (``L``).
            Their number ``n`` is static (part of the robot's structure); their values are
            pytree leaves (differentiable).
        rest_lengths: the rest arm lengths ``(L_1, ..., L_{n-1})``, shape ``(n - 1,)``, in any
            unit; normalised to mean 1 (units of ``L``). Default all 1. Pytree leaves.

    Raises:
        ParameterError: naming ``radii`` (fewer than 2, not a vector, not positive) or
            ``rest_lengths`` (not ``n - 1`` of them, not positive, or spheres overlapping at
            rest: ``L_i <= a_i + a_{i+1}``).
    """

    delta: jax.Array
    radii: jax.Array = (1.0, 1.0, 1.0)  # type: ignore[assignment]
    rest_lengths: jax.Array = None  # type: ignore[assignment]

    kind = "linear"
    title = "linear robot"
    parameter_ndim: ClassVar[Mapping[str, int]] = {"radii": 1, "rest_lengths": 1}

    if TYPE_CHECKING:  # the constructor takes any real numbers, stored as float64

        def __init__(
            self, delta: Real, radii: Real = (1.0, 1.0, 1.0), rest_lengths: Real | None = None
        ) -> None: ...

    def __post_init__(self) -> None:
        require_x64("vswim.LinearRobot")
        object.__setattr__(self, "delta", as_float64("delta", self.delta))
        radii = as_float64("radii", self.radii)
        if radii.ndim != 1 or radii.shape[0] < 2:
            raise ParameterError(
                "radii",
                "radii must be a vector of n >= 2 sphere radii (shape (n,)), "
                f"got shape {radii.shape}",
            )
        n = radii.shape[0]
        if self.rest_lengths is None:
            lengths = jnp.ones(n - 1, dtype=jnp.float64)
        else:
            lengths = as_float64("rest_lengths", self.rest_lengths)
        if lengths.shape != (n - 1,):
            raise ParameterError(
                "rest_lengths",
                f"rest_lengths must have n - 1 = {n - 1} entries (shape ({n - 1},)) for the "
                f"{n} radii, got shape {lengths.shape}: give one rest length per arm",
            )
        check_range("delta", self.delta, low=0.0)
        check_range("radii", radii, low=0.0)
        check_range("rest_lengths", lengths, low=0.0)
        object.__setattr__(self, "radii", _normalised_to_mean_one("radii", radii, "radii"))
        object.__setattr__(
            self, "rest_lengths", _normalised_to_mean_one("rest_lengths", lengths, "rest lengths")
        )
        if is_concrete(self.delta) and is_concrete(self.radii) and is_concrete(self.rest_lengths):
            a = np.asarray(self.physical_radii())
            rest = np.asarray(self.rest_lengths)
            gap = rest - a[:-1] - a[1:]
            if np.any(gap <= 0):
                i = int(np.argmin(gap))
                raise ParameterError(
                    "rest_lengths",
                    f"spheres {i} and {i + 1} overlap at rest: rest_lengths normalised to mean 1 "
                    f"give L_{i + 1} = {rest[i]:.4g} <= a_{i} + a_{i + 1} = {a[i] + a[i + 1]:.4g} "
                    "(a = (2 delta / 3) R with the radii normalised to mean 1); lengthen that "
                    "arm or reduce delta",
                )

    # ---- the shape coordinates, one per arm -----------------------------------------------

    @property
    def sphere_count(self) -> int:
        """The number ``n`` of spheres (static)."""
        return int(jnp.shape(self.radii)[-1])

    @property
    def shape_names(self) -> tuple[str, ...]:  # type: ignore[override]
        """``("l1", ..., "l{n-1}")``."""
        return tuple(f"l{i}" for i in range(1, self.sphere_count))

    @property
    def shape_labels(self) -> tuple[str, ...]:  # type: ignore[override]
        """``("$l_1$", ...)``."""
        return tuple(f"$l_{{{i}}}$" for i in range(1, self.sphere_count))

    @property
    def shape_units(self) -> tuple[str, ...]:  # type: ignore[override]
        """``$L$`` for every arm."""
        return (r"$L$",) * (self.sphere_count - 1)

    @property
    def arm_pairs(self) -> tuple[tuple[int, int], ...]:  # type: ignore[override]
        """``((0, 1), (1, 2), ...)``."""
        return tuple((i, i + 1) for i in range(self.sphere_count - 1))

    # ---- geometry -------------------------------------------------------------------------

    def drag_radii(self) -> jax.Array:
        """The radii normalised to mean 1, shape ``(n,)``."""
        return self.radii

    def reference_shape(self) -> jax.Array:
        """``q0 = (L_1, ..., L_{n-1})``, the rest lengths normalised to mean 1."""
        return self.rest_lengths

    def body_positions(self, q: jax.Array) -> jax.Array:
        """``[(0, 0), (l1, 0), (l1 + l2, 0), ...]`` for ``q = (l1, ..., l_{n-1})``, ``(n, 2)``."""
        x = jnp.concatenate([jnp.zeros_like(q[:1]), jnp.cumsum(q)])
        return jnp.stack([x, jnp.zeros_like(x)], axis=1)

    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """``(l1, ..., l_{n-1})``."""
        return q

    # ---- dynamics -------------------------------------------------------------------------

    def instantaneous(self, q: jax.Array, q_rate: jax.Array, model: Model) -> Instant:
        """The axial ``n x n`` solve of :func:`collinear_instantaneous`."""
        return collinear_instantaneous(self, q, q_rate, model)

    def asymptotic_drift(
        self, eps: jax.Array, stroke: FourierStroke, model: Model
    ) -> jax.Array | None:
        """Golestanian & Ajdari's leading-order drift (:func:`vswim.analytic.linear_drift`)
        for three spheres; ``None`` for other ``n``."""
        if self.sphere_count != 3:
            return None
        return analytic.linear_drift(
            self.radii, self.delta, eps, stroke, model, rest_lengths=self.rest_lengths
        )

    def asymptotic_drift_formula(self, model: Model) -> str:
        """Golestanian & Ajdari (2008), with the factor of the model's coupling."""
        if self.sphere_count != 3:
            return ""
        if np.all(np.asarray(self.rest_lengths) == 1.0):
            formula = (
                "V = (7/2) R1 R2 R3 / (R1 + R2 + R3)^2 eps^2 delta <l~1 dl~2/dtau> "
                "(Golestanian & Ajdari 2008, Oseen coupling delta/2)"
            )
        else:
            formula = (
                "V = 2 R1 R2 R3 / (R1 + R2 + R3)^2 [1/L1^2 + 1/L2^2 - 1/(L1 + L2)^2] "
                "eps^2 delta <l~1 dl~2/dtau> (Golestanian & Ajdari 2008, Oseen coupling "
                "delta/2)"
            )
        if model.coupling != 0.5:
            formula += " x 2 for the paper's coupling delta"
        return formula

    def small_amplitude_optimum(self, problem: Problem) -> dict[str, Any] | None:
        """The drift of the phase problem at ``theta = pi/2`` (three spheres) in closed form;
        any other problem from the curvature of the connection (the base class's)."""
        if self.sphere_count == 3 and problem.stroke == "phase" and problem.objective == "drift":
            value = analytic.linear_drift(
                self.radii, float(self.delta), float(problem.eps), harmonic_stroke(np.pi / 2),
                problem.hydro, rest_lengths=self.rest_lengths,
            )  # fmt: skip
            if np.all(np.asarray(self.rest_lengths) == 1.0):
                formula = "V = (7/4) R1 R2 R3 / (sum R)^2 eps^2 delta at theta = pi/2"
            else:
                formula = (
                    "V = R1 R2 R3 / (sum R)^2 [1/L1^2 + 1/L2^2 - 1/(L1 + L2)^2] eps^2 delta "
                    "at theta = pi/2"
                )
            return {"value": float(value), "formula": formula, "theta": float(np.pi / 2)}
        return super().small_amplitude_optimum(problem)

    # ---- configs --------------------------------------------------------------------------

    def concrete(self) -> LinearRobot:
        """This robot with plain float64 values, not normalised again: the radii and rest
        lengths are normalised already, and normalising them twice could change their last
        bits (so that result.json's numbers would not be those of the configured robot)."""
        return jax.tree.map(lambda leaf: jnp.asarray(np.asarray(leaf, dtype=float)), self)

    @classmethod
    def config_defaults(cls) -> dict[str, Any]:
        """``delta = 0.01``, three equal radii, two unit rest lengths."""
        return {"delta": 0.01, "radii": (1.0, 1.0, 1.0), "rest_lengths": (1.0, 1.0)}

    def describe(self, symbols: Mapping[str, str]) -> str:
        """``linear robot, radii ..., delta = ...`` (radii and rest lengths normalised to mean
        1; the rest lengths only where they are not all 1)."""
        radii = ", ".join(f"{a:.4g}" for a in np.asarray(self.radii))
        text = f"linear robot, radii {radii}"
        rest = np.asarray(self.rest_lengths)
        if not np.all(rest == 1.0):
            text += ", rest lengths " + ", ".join(f"{x:.4g}" for x in rest)
        return text + f", {symbols['delta']} = {float(self.delta):.4g}"


def collinear_instantaneous(
    robot: LinearRobot, q: jax.Array, q_rate: jax.Array, hydro: ModelLike
) -> Instant:
    """Force- and torque-free motion of a linear robot from its ``n x n`` axial system.

    With the spheres on the ``x`` axis every pair has ``n = e_x``, so the model matrix does not
    couple ``x`` to ``y`` and the stroke moves the spheres along ``x`` only: ``U_y = Omega = 0``
    and only the axial block ``X`` (``X_nu,nu = s_nu``, ``X_nu,mu = (alpha + beta) / r``,
    broadcast over the pairs) matters. With ``K = X`` (a resistance) or ``K = X^-1`` (a
    mobility) the axial forces are ``F = -K v`` and ``U_x = -(1 . K v_shape) / (1 . K 1)``;
    the solve and the definiteness are :mod:`vswim._linalg`'s (unrolled for small chains,
    LAPACK for long ones).

    Args:
        robot: the chain.
        q: its shape ``(l_1, ..., l_{n-1})``, units of ``L``, shape ``(n - 1,)``.
        q_rate: ``dq/dtau``, same shape.
        hydro: the hydrodynamic model.
    """
    hydro = hydro_models.get(hydro)
    x, v_shape = jax.jvp(lambda q: robot.body_positions(q)[:, 0], (q,), (q_rate,))
    drag_radii = robot.drag_radii()
    nu, mu = sphere_pairs(x.shape[0])
    dist = jnp.abs(x[mu] - x[nu])
    alpha, beta = hydro.pair_coefficients(dist, drag_radii[nu], drag_radii[mu], robot.delta)
    pairs = (alpha + beta) / dist
    matrix = pair_matrix(hydro.self_coefficient(drag_radii), pairs, pairs)
    rhs = jnp.stack([jnp.ones_like(v_shape), v_shape], axis=1)
    k_rhs = hydro.apply(matrix, rhs)
    definiteness = smallest_pivot(matrix)
    drag = jnp.sum(k_rhs[:, 0])
    ux = -jnp.sum(k_rhs[:, 1]) / drag
    axial = -(ux * k_rhs[:, 0] + k_rhs[:, 1])
    v = ux + v_shape
    zero = jnp.zeros_like(axial)
    forces = jnp.stack([axial, zero], axis=1)
    _, pullback = jax.vjp(robot.body_positions, q)
    (j_t_f,) = pullback(forces)
    return Instant(
        body_velocity=jnp.stack([ux, zero[0], zero[0]]),
        velocities=jnp.stack([v, zero], axis=1),
        forces=forces,
        multipliers=-j_t_f,
        power=-(axial @ v),
        drag=drag,
        definiteness=definiteness,
    )
