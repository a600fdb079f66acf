"""Strokes: the prescribed periodic shape oscillation as a truncated Fourier series.

For a robot with shape ``q = (q_1, q_2)`` and reference shape ``q0`` the stroke is

    q_i(tau) = q0_i + eps * sum_{k=1..K} ( C[i, k-1] cos(k tau) + S[i, k-1] sin(k tau) ),

with ``tau = omega t`` the phase in radians (one period is ``2 pi``). For the V-robot row 0 is
``l~`` and row 1 is ``phi~``; for the linear robot row 0 is ``l~1`` and row 1 is ``l~2``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import ParameterError, Real, as_float64, require_x64
from vswim._compile import at_the_edge
from vswim._pytree import pytree_dataclass

__all__ = ["FourierStroke", "ShapeSamples", "harmonic_stroke", "sample_times", "synthesise"]


@pytree_dataclass
class FourierStroke:
    """Fourier coefficients of the shape oscillation, each of shape ``(m, K)``: one row per
    shape coordinate of the robot (the V-robot's ``l~``, ``phi~``), one column per mode.

    Args:
        cos: ``C``, coefficients of ``cos(k tau)``; column ``k-1`` is mode ``k``.
        sin: ``S``, coefficients of ``sin(k tau)``; same shape as ``cos``.
    """

    cos: jax.Array
    sin: jax.Array

    if TYPE_CHECKING:  # the constructor takes any real arrays, stored as float64

        def __init__(self, cos: Real, sin: Real) -> None: ...

    def __post_init__(self) -> None:
        require_x64("vswim.FourierStroke")
        c = as_float64("cos", self.cos)
        s = as_float64("sin", self.sin)
        for name, arr in (("cos", c), ("sin", s)):
            if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
                raise ParameterError(
                    name,
                    f"stroke coefficients {name!r} must have shape (m, K) with one row per "
                    "shape coordinate and K >= 1 modes (column k-1: mode k), "
                    f"got shape {tuple(arr.shape)}",
                )
        if c.shape != s.shape:
            raise ParameterError(
                "cos",
                f"stroke coefficients 'cos' and 'sin' must have the same shape, got "
                f"{tuple(c.shape)} and {tuple(s.shape)}",
            )
        object.__setattr__(self, "cos", c)
        object.__setattr__(self, "sin", s)

    @property
    def modes(self) -> int:
        """Number of Fourier modes ``K``."""
        return self.cos.shape[-1]

    def time_reversed(self) -> FourierStroke:
        """The same loop run backwards: ``q(tau) -> q(-tau)``, i.e. ``S -> -S``."""
        return FourierStroke(cos=self.cos, sin=-self.sin)


def harmonic_stroke(theta: float | jax.Array, theta1: float | jax.Array = 0.0) -> FourierStroke:
    """The paper's harmonic stroke (eq. harmonic).

    ``q~_1 = cos(tau + theta1)`` and ``q~_2 = cos(tau + theta1 - theta)``, so that for the V-robot
    ``l~ = cos(tau + theta1)``, ``phi~ = cos(tau + theta2)`` with ``theta = theta1 - theta2`` and
    ``2 <l~ d(phi~)/dtau> = sin(theta)``.

    Args:
        theta: phase lag ``theta`` of the second shape coordinate behind the first (radians).
        theta1: phase of the first shape coordinate (radians); does not change the drift.
    """
    require_x64("vswim.harmonic_stroke")
    theta = as_float64("theta", theta)
    theta1 = as_float64("theta1", theta1)
    cos, sin = _harmonic_coefficients(theta, theta1)
    return FourierStroke(cos=cos, sin=sin)


def _harmonic(theta: jax.Array, theta1: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The ``(2, 1)`` coefficients of :func:`harmonic_stroke`."""
    phases = jnp.stack([theta1, theta1 - theta])
    # cos(tau + a) = cos(a) cos(tau) - sin(a) sin(tau)
    return jnp.cos(phases)[:, None], -jnp.sin(phases)[:, None]


#: :func:`_harmonic` as one program where its arguments are concrete (applied eagerly, each of
#: its operations would compile one), traced inline where they are not.
_harmonic_coefficients = at_the_edge(_harmonic)


class ShapeSamples(NamedTuple):
    """The shape and its rate at the sample phases.

    Attributes:
        tau: phases ``tau_j = 2 pi j / N``, shape ``(N,)``.
        q: shape ``q(tau_j)``, shape ``(N, m)``.
        q_rate: ``dq/dtau (tau_j)``, shape ``(N, m)``.
    """

    tau: jax.Array
    q: jax.Array
    q_rate: jax.Array


def sample_times(samples: int) -> jax.Array:
    """Uniform phases ``tau_j = 2 pi j / N`` for ``j = 0..N-1``, shape ``(N,)``."""
    return jnp.asarray(2.0 * np.pi * np.arange(samples) / samples, dtype=jnp.float64)


def synthesise(q0: jax.Array, stroke: FourierStroke, eps: jax.Array, samples: int) -> ShapeSamples:
    """Evaluate the stroke and its phase derivative at ``samples`` uniform phases."""
    tau = sample_times(samples)
    k = jnp.arange(1, stroke.modes + 1, dtype=jnp.float64)
    ktau = tau[:, None] * k[None, :]  # (N, K)
    cos_kt, sin_kt = jnp.cos(ktau), jnp.sin(ktau)
    q = q0[None, :] + eps * (cos_kt @ stroke.cos.T + sin_kt @ stroke.sin.T)
    q_rate = eps * ((k[None, :] * cos_kt) @ stroke.sin.T - (k[None, :] * sin_kt) @ stroke.cos.T)
    return ShapeSamples(tau=tau, q=q, q_rate=q_rate)
