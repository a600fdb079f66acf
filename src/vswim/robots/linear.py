"""The linear three-sphere robot of Najafi & Golestanian (2004).

Spheres at ``x = 0``, ``l1`` and ``l1 + l2`` on the body axis; the shape is ``q = (l1, l2)``
with mean ``(1, 1)``: both arms have mean length ``L``. Collinear spheres never couple motion
along the axis to motion across it, so its force balance is a ``3 x 3`` axial system
(:func:`collinear_instantaneous`).
"""

from __future__ import annotations

import itertools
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
from vswim.robots.base import Robot, register
from vswim.stroke import FourierStroke, harmonic_stroke

if TYPE_CHECKING:
    from vswim.objectives import Problem

__all__ = ["LinearRobot", "collinear_instantaneous"]


@register
@pytree_dataclass
class LinearRobot(Robot):
    """The linear three-sphere robot of Najafi & Golestanian (2004).

    Args:
        delta: ``3 R_char / (2 L) > 0`` with ``R_char`` the mean sphere radius.
        radii: the three sphere radii in any unit; they are normalised to mean 1, so that the
            friction forces are in units of ``6 pi eta R_char L omega`` as for the V-robot.
    """

    delta: jax.Array
    radii: jax.Array = (1.0, 1.0, 1.0)  # type: ignore[assignment]

    kind = "linear"
    title = "linear robot"
    shape_names = ("l1", "l2")
    shape_labels = (r"$l_1$", r"$l_2$")
    shape_units = (r"$L$", r"$L$")
    arm_pairs = ((0, 1), (1, 2))
    parameter_ndim: ClassVar[Mapping[str, int]] = {"radii": 1}

    if TYPE_CHECKING:  # the constructor takes any real numbers, stored as float64

        def __init__(self, delta: Real, radii: Real = (1.0, 1.0, 1.0)) -> None: ...

    def __post_init__(self) -> None:
        require_x64("vswim.LinearRobot")
        object.__setattr__(self, "delta", as_float64("delta", self.delta))
        radii = as_float64("radii", self.radii)
        if radii.shape != (3,):
            raise ParameterError("radii", f"radii must have shape (3,), got shape {radii.shape}")
        check_range("delta", self.delta, low=0.0)
        check_range("radii", radii, low=0.0)
        # scale to max 1 first, so that the sum cannot overflow (in two steps: XLA flushes
        # the subnormal 1 / max to zero for max > 4.5e307)
        root = jnp.sqrt(jnp.max(radii))
        radii = radii / root / root
        object.__setattr__(self, "radii", 3.0 * radii / jnp.sum(radii))
        if is_concrete(radii) and not np.all(np.asarray(self.radii) > 0):
            raise ParameterError(
                "radii",
                "radii normalised to mean 1 give "
                f"{np.array2string(np.asarray(self.radii), precision=3)}: one underflows to 0 "
                "in float64, so their ratios must stay below about 1e300",
            )

    def drag_radii(self) -> jax.Array:
        """The radii normalised to mean 1."""
        return self.radii

    def reference_shape(self) -> jax.Array:
        """``q0 = (1, 1)``."""
        return jnp.ones(2, dtype=self.radii.dtype)

    def body_positions(self, q: jax.Array) -> jax.Array:
        """``[(0, 0), (l1, 0), (l1 + l2, 0)]`` for ``q = (l1, l2)``."""
        zero = jnp.zeros_like(q[0])
        return jnp.stack(
            [jnp.stack([zero, zero]), jnp.stack([q[0], zero]), jnp.stack([q[0] + q[1], zero])]
        )

    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """``(l1, l2)``."""
        return q

    def instantaneous(self, q: jax.Array, q_rate: jax.Array, model: Model) -> Instant:
        """The axial ``3 x 3`` solve of :func:`collinear_instantaneous`."""
        return collinear_instantaneous(self, q, q_rate, model)

    def asymptotic_drift(self, eps: jax.Array, stroke: FourierStroke, model: Model) -> jax.Array:
        """Golestanian & Ajdari's leading-order drift (:func:`vswim.analytic.linear_drift`)."""
        return analytic.linear_drift(self.radii, self.delta, eps, stroke, model)

    def asymptotic_drift_formula(self, model: Model) -> str:
        """Golestanian & Ajdari (2008), with the factor of the model's coupling."""
        formula = (
            "V = (7/2) R1 R2 R3 / (R1 + R2 + R3)^2 eps^2 delta <l~1 dl~2/dtau> "
            "(Golestanian & Ajdari 2008, Oseen coupling delta/2)"
        )
        if model.coupling != 0.5:
            formula += " x 2 for the paper's coupling delta"
        return formula

    def small_amplitude_optimum(self, problem: Problem) -> dict[str, Any] | None:
        """The drift of the phase problem at ``theta = pi/2``; no other optimum is known in
        closed form."""
        if problem.stroke == "phase" and problem.objective == "drift":
            value = analytic.linear_drift(
                self.radii, float(self.delta), float(problem.eps), harmonic_stroke(np.pi / 2),
                problem.hydro,
            )  # fmt: skip
            formula = "V = (7/4) R1 R2 R3 / (sum R)^2 eps^2 delta at theta = pi/2"
            return {"value": float(value), "formula": formula, "theta": float(np.pi / 2)}
        return None

    @classmethod
    def config_defaults(cls) -> dict[str, Any]:
        """``delta = 0.01``, equal radii."""
        return {"delta": 0.01, "radii": (1.0, 1.0, 1.0)}

    def describe(self, symbols: Mapping[str, str]) -> str:
        """``linear robot, radii ..., delta = ...`` (the radii normalised to mean 1)."""
        radii = ", ".join(f"{a:.4g}" for a in np.asarray(self.radii))
        return f"linear robot, radii {radii}, {symbols['delta']} = {float(self.delta):.4g}"


def collinear_instantaneous(
    robot: LinearRobot, q: jax.Array, q_rate: jax.Array, hydro: ModelLike
) -> Instant:
    """Force- and torque-free motion of the linear robot from its ``3 x 3`` axial system.

    With the spheres on the ``x`` axis every pair has ``n = e_x``, so the model matrix does not
    couple ``x`` to ``y`` and the stroke moves the spheres along ``x`` only: ``U_y = Omega = 0``
    and only the axial block ``X`` (``X_nu,nu = s_nu``, ``X_nu,mu = (alpha + beta) / r``)
    matters. With ``K = X`` (a resistance) or ``K = X^-1`` (a mobility) the axial forces are
    ``F = -K v`` and ``U_x = -(1 . K v_shape) / (1 . K 1)``.
    """
    hydro = hydro_models.get(hydro)
    x, v_shape = jax.jvp(lambda q: robot.body_positions(q)[:, 0], (q,), (q_rate,))
    drag_radii = robot.drag_radii()
    n = x.shape[0]
    rows: list[list[Any]] = [
        [hydro.self_coefficient(drag_radii[nu]) if nu == mu else None for mu in range(n)]
        for nu in range(n)
    ]
    for nu, mu in itertools.combinations(range(n), 2):
        dist = jnp.abs(x[mu] - x[nu])
        alpha, beta = hydro.pair_coefficients(dist, drag_radii[nu], drag_radii[mu], robot.delta)
        rows[nu][mu] = rows[mu][nu] = (alpha + beta) / dist
    matrix = jnp.stack([jnp.stack(row) for row in rows])
    rhs = jnp.stack([jnp.ones_like(v_shape), v_shape], axis=1)
    k_rhs = hydro.apply(matrix, rhs)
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
        definiteness=smallest_pivot(matrix),
    )
