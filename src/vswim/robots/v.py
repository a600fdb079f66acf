"""The symmetric V-shape three-sphere robot of the seed paper (Vladimirov 2012).

Sphere 0 (the apex, drag radius ``R0``) sits at the body origin; spheres 1 and 2 (``R1 = R2``)
at ``l (cos phi, +sin phi)`` and ``l (cos phi, -sin phi)``. The shape is ``q = (l, phi)``: the
arm length (units of ``L``) and the half-angle between the arms (radians). Mirror symmetry
gives its force balance in closed form (:func:`mirror_instantaneous`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from vswim import analytic
from vswim import hydro as hydro_models
from vswim._checks import ParameterError, Real, as_float64, check_range, is_concrete, require_x64
from vswim._pytree import pytree_dataclass
from vswim.balance import Instant
from vswim.hydro import Model, ModelLike
from vswim.robots.base import Robot, register, sphere_radii
from vswim.stroke import FourierStroke

if TYPE_CHECKING:
    from vswim.objectives import Problem

__all__ = ["VRobot", "mirror_instantaneous"]


@register
@pytree_dataclass
class VRobot(Robot):
    """The symmetric V-shape three-sphere robot of the seed paper.

    Args:
        Phi: mean half-angle ``Phi``, in ``(0, pi)``.
        rho: radius ratio ``rho = R1 / R0 > 0``; with ``R0 + 2 R1 = 3`` this gives
            ``R0 = 3 / (1 + 2 rho)`` and ``R1 = 3 rho / (1 + 2 rho)``.
        delta: ``3 R_char / (2 L) > 0``, the size of the spheres relative to the arms.
    """

    Phi: jax.Array
    rho: jax.Array
    delta: jax.Array

    kind = "v"
    title = "V-robot"
    shape_names = ("l", "phi")
    shape_labels = (r"$l$", r"$\phi$")
    shape_units = (r"$L$", "rad")
    arm_pairs = ((0, 1), (0, 2))
    sphere_roles: ClassVar[Mapping[int, str]] = {0: "apex"}
    geometry: ClassVar[Mapping[str, str]] = {"Phi": "linear", "rho": "log"}

    if TYPE_CHECKING:  # the constructor takes any real number or array, stored as float64

        def __init__(self, Phi: Real, rho: Real, delta: Real) -> None: ...

    def __post_init__(self) -> None:
        require_x64("vswim.VRobot")
        for name in ("Phi", "rho", "delta"):
            object.__setattr__(self, name, as_float64(name, getattr(self, name)))
        check_range("Phi", self.Phi, low=0.0, high=jnp.pi)
        check_range("rho", self.rho, low=0.0)
        check_range("delta", self.delta, low=0.0)
        # the radii as the simulation computes them (XLA flushes a subnormal R1 to zero), in
        # one program rather than one per operation
        radii = sphere_radii(self)[0] if is_concrete(self.rho) else None
        if isinstance(radii, np.ndarray) and not np.all(radii > 0):
            r0, r1 = (float(x) for x in radii[:2])
            raise ParameterError(
                "rho",
                f"rho gives drag radii R0 = 3 / (1 + 2 rho) = {r0:.3g}, R1 = rho R0 = {r1:.3g} "
                "that float64 cannot hold (both must be positive and finite): keep rho between "
                "about 1e-300 and 1e300",
            )

    def drag_radii(self) -> jax.Array:
        """``(R0, R1, R1)`` with ``R0 = 3/(1 + 2 rho)``, ``R1 = 3 rho/(1 + 2 rho)``."""
        r0 = 3.0 / (1.0 + 2.0 * self.rho)
        r1 = self.rho * r0
        return jnp.stack([r0, r1, r1])

    def reference_shape(self) -> jax.Array:
        """``q0 = (1, Phi)``."""
        return jnp.stack([jnp.ones_like(self.Phi), self.Phi])

    def reference_label(self) -> str:
        """``(1, Phi)``."""
        return r"$(1, \Phi)$"

    def body_positions(self, q: jax.Array) -> jax.Array:
        """``[(0, 0), l (cos phi, sin phi), l (cos phi, -sin phi)]`` for ``q = (l, phi)``."""
        l, phi = q[0], q[1]
        xi, y = l * jnp.cos(phi), l * jnp.sin(phi)
        zero = jnp.zeros_like(l)
        return jnp.stack([jnp.stack([zero, zero]), jnp.stack([xi, y]), jnp.stack([xi, -y])])

    def arm_lengths(self, q: jax.Array) -> jax.Array:
        """Both arms have length ``l``."""
        return jnp.stack([q[0], q[0]])

    def angle_margin(self, q: jax.Array) -> jax.Array:
        """``min(phi, pi - phi)`` over the shapes ``q`` (shape ``(N, 2)``): spheres 1 and 2
        pass through each other at ``phi = 0`` or ``pi``."""
        phi = q[:, 1]
        return jnp.min(jnp.minimum(phi, jnp.pi - phi))

    def instantaneous(self, q: jax.Array, q_rate: jax.Array, model: Model) -> Instant:
        """The closed form of :func:`mirror_instantaneous`."""
        return mirror_instantaneous(self, q, q_rate, model)

    def asymptotic_drift(self, eps: jax.Array, stroke: FourierStroke, model: Model) -> jax.Array:
        """``V = 2 eps^2 delta U(Phi, rho) <l~ phi~_tau>`` (paper eq. V) times the model's
        coupling (:func:`vswim.analytic.drift`)."""
        return analytic.drift(self.Phi, self.rho, self.delta, eps, stroke, model)

    def asymptotic_drift_formula(self, model: Model) -> str:
        """The paper's eq. V, with the factor of the model's coupling."""
        formula = "V = 2 eps^2 delta U(Phi, rho) <l~ dphi~/dtau> (paper eq. V, coupling delta)"
        if model.coupling != 1.0:
            formula += " x 1/2 for the physical Oseen coupling delta/2"
        return formula

    def phase_optimum(
        self, objective: str, eps: jax.Array, model: Model
    ) -> tuple[jax.Array, jax.Array] | None:
        """Drift: ``V = eps^2 delta U(Phi, rho)`` at ``theta = pi/2`` (paper eq. VV);
        efficiency: the best ``theta`` of ``E = 3 V^2 / P`` (eqs. V, P4), times the model's
        coupling."""
        if objective == "drift":
            value = analytic.harmonic_drift(self.Phi, self.rho, self.delta, eps, jnp.pi / 2, model)
            return value, jnp.full_like(value, jnp.pi / 2)
        if objective == "efficiency":
            theta, value = analytic.best_phase_efficiency(
                self.Phi, self.rho, self.delta, eps, model
            )
            return value, theta
        return None

    def small_amplitude_optimum(self, problem: Problem) -> dict[str, Any] | None:
        """The paper's optima (phase, amplitude split, power budget) at this geometry, from
        :mod:`vswim.analytic`; none for an objective made of other than the drift or the
        efficiency (the V-robot does not turn)."""
        if problem.kind.quantity not in ("drift", "efficiency"):
            return None
        eps, hydro, kind = float(problem.eps), problem.hydro, problem.objective
        Phi, rho, delta = float(self.Phi), float(self.rho), float(self.delta)
        amplitude = float(problem.budget_value)
        free_split = problem.stroke == "harmonic" or (
            problem.stroke == "fourier" and problem.budget == "amplitude"
        )
        if problem.stroke == "phase" and kind in ("drift", "reverse"):
            value = analytic.harmonic_drift(Phi, rho, delta, eps, np.pi / 2, hydro)
            formula = "V = eps^2 delta U(Phi, rho) at theta = pi/2 (paper eq. VV)"
            return _reference(value, formula, theta=np.pi / 2)
        if problem.stroke == "phase":
            theta, value = analytic.best_phase_efficiency(Phi, rho, delta, eps, hydro)
            formula = (
                "E = eps^2 delta^2 sin^2(theta) U^2 (1 + 2 rho)^2 / (2 rho W) at the best theta"
            )
            return _reference(value, formula, theta=theta)
        if problem.stroke == "harmonic" and kind in ("drift", "reverse"):
            value = (
                analytic.harmonic_drift(Phi, rho, delta, eps, np.pi / 2, hydro) * amplitude**2 / 2
            )
            formula = "V = eps^2 delta U(Phi, rho) A^2 / 2 at theta = pi/2, beta = pi/4"
            return _reference(value, formula, theta=np.pi / 2, beta=np.pi / 4)
        if free_split and kind == "efficiency":
            theta, beta, value = analytic.best_split_efficiency(
                Phi, rho, delta, eps, amplitude, hydro
            )
            _, equal = analytic.best_phase_efficiency(Phi, rho, delta, eps, hydro)
            formula = "max over theta, beta of 3 V^2 / P (eqs. V, P4) at coefficient norm A"
            # the paper's equal unit amplitudes, rescaled to the same norm (E ~ A^2)
            equal_split = float(equal) * amplitude**2 / 2.0
            return _reference(value, formula, theta=theta, beta=beta, equal_split_value=equal_split)
        if problem.stroke == "fourier" and problem.budget == "power":
            v = float(analytic.max_drift_at_power(Phi, rho, delta, amplitude, hydro))
            if kind == "drift":
                return _reference(v, "V = 2 delta |U| P0 lambda_max(Q^-1 J) (eqs. V, P4)")
            return _reference(
                3.0 * v**2 / amplitude, "E = 3 V^2 / P0, V = 2 delta |U| P0 lambda_max"
            )
        return None

    @classmethod
    def config_defaults(cls) -> dict[str, Any]:
        """``Phi = pi/2``, ``rho = (sqrt(57) - 7)/2`` (the paper's fastest robot),
        ``delta = 0.01``."""
        return {"Phi": math.pi / 2, "rho": float(analytic.RHO_MAX_DRIFT), "delta": 0.01}

    def describe(self, symbols: Mapping[str, str]) -> str:
        """``V-robot Phi = ..., rho = ..., delta = ...``."""
        Phi, rho, delta = (symbols[name] for name in ("Phi", "rho", "delta"))
        return (
            f"V-robot {Phi} = {float(self.Phi):.6g}, {rho} = {float(self.rho):.6g}, "
            f"{delta} = {float(self.delta):.4g}"
        )


def _reference(value: Any, formula: str, **stroke: Any) -> dict[str, Any]:
    return {"value": float(value), "formula": formula} | {k: float(v) for k, v in stroke.items()}


def mirror_instantaneous(
    robot: VRobot, q: jax.Array, q_rate: jax.Array, hydro: ModelLike
) -> Instant:
    """Force- and torque-free motion of the V-robot in closed form, by its mirror symmetry.

    The V-robot and its stroke are symmetric under ``y -> -y`` with spheres 1 and 2 swapped, so
    ``U_y = Omega = 0`` and every velocity and force field lies in the 3-dimensional symmetric
    subspace ``s = (a, b, c)``: ``v_0 = (a, 0)``, ``v_1 = (b, c)``, ``v_2 = (b, -c)``. With
    ``E`` its embedding in the ``6``-vectors and ``D = E^T E = diag(1, 2, 2)``, the model
    matrix ``X`` reduces to the arrowhead ``G = E^T X E`` (``G_bc = 0``), and the friction is
    ``D f = -K s`` with ``K = G`` (a resistance such as ``paper``) or ``K = D G^-1 D`` (a
    mobility such as ``oseen``, ``rpy``). Force balance along ``x`` with ``h = (1, 1, 0)``
    (unit ``U_x``) gives

        U_x = -(h . K s_shape) / (h . K h),    s_shape = (0, dx_1/dtau, dy_1/dtau),

    a handful of elementwise operations per sample instead of a ``6 x 6`` solve.
    """
    hydro = hydro_models.get(hydro)
    l, phi = q[0], q[1]
    dl, dphi = q_rate[0], q_rate[1]
    # one complex exponential rather than jnp.cos and jnp.sin: XLA then evaluates the pair once
    # per sample in a gradient too, instead of copying it into every fused kernel (3x cheaper)
    rotation = jnp.exp(1j * phi)
    cos, sin = jnp.real(rotation), jnp.imag(rotation)
    u = dl * cos - l * sin * dphi  # velocity of sphere 1 relative to sphere 0
    w = dl * sin + l * cos * dphi
    radii = robot.drag_radii()
    r0, r1 = radii[0], radii[1]
    # |r| for the pairs (0, 1) = (0, 2) and (1, 2); n n^T does not depend on the orientation
    d01, d12 = jnp.abs(l), 2.0 * jnp.abs(l * sin)
    alpha01, beta01 = hydro.pair_coefficients(d01, r0, r1, robot.delta)
    alpha12, beta12 = hydro.pair_coefficients(d12, r1, r1, robot.delta)
    s1 = hydro.self_coefficient(r1)
    g_aa = hydro.self_coefficient(r0)
    g_ab = 2.0 * (alpha01 + beta01 * cos**2) / d01
    g_ac = 2.0 * beta01 * cos * sin / d01
    g_bb = 2.0 * s1 + 2.0 * alpha12 / d12
    g_cc = 2.0 * s1 - 2.0 * (alpha12 + beta12) / d12
    # the arrowhead's last pivot, eliminated in the order (b, c, a)
    schur = g_aa - g_ab**2 / g_bb - g_ac**2 / g_cc

    if hydro.is_resistance:

        def apply_k(x):
            a, b, c = x
            return g_aa * a + g_ab * b + g_ac * c, g_ab * a + g_bb * b, g_ac * a + g_cc * c

    else:

        def apply_k(x):  # D G^-1 D x, by the arrowhead's Schur complement
            a, b, c = x[0], 2.0 * x[1], 2.0 * x[2]
            za = (a - g_ab * b / g_bb - g_ac * c / g_cc) / schur
            return za, 2.0 * (b - g_ab * za) / g_bb, 2.0 * (c - g_ac * za) / g_cc

    zero = jnp.zeros_like(u)
    k_h = apply_k((jnp.ones_like(u), jnp.ones_like(u), zero))
    k_shape = apply_k((zero, u, w))
    ux = -(k_shape[0] + k_shape[1]) / (k_h[0] + k_h[1])
    fa, fb, fc = (-(ux * kh + ks) for kh, ks in zip(k_h, k_shape, strict=True))
    fb, fc = 0.5 * fb, 0.5 * fc
    forces = jnp.stack([jnp.stack([fa, zero]), jnp.stack([fb, fc]), jnp.stack([fb, -fc])])
    velocities = jnp.stack([jnp.stack([ux, zero]), jnp.stack([ux + u, w]), jnp.stack([ux + u, -w])])
    # lambda = -J^T F with J = db/dq, spheres 1 and 2 contributing alike
    tension = -2.0 * (fb * cos + fc * sin)
    moment = -2.0 * l * (fc * cos - fb * sin)
    return Instant(
        body_velocity=jnp.stack([ux, zero, zero]),
        velocities=velocities,
        forces=forces,
        multipliers=jnp.stack([tension, moment]),
        power=-(fa * ux + 2.0 * (fb * (ux + u) + fc * w)),
        drag=k_h[0] + k_h[1],
        definiteness=jnp.minimum(jnp.minimum(g_bb, g_cc), schur),
    )
