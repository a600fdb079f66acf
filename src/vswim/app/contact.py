"""How close the spheres of a run come, and how far the hydrodynamic model is from exact there.

The models of unbounded fluid (``oseen``, ``rpy``) are far-field mobilities: exact to
``O(a/r)`` (Oseen) and ``O((a/r)^3)`` (Rotne-Prager-Yamakawa) in each pair's coupling, with the
self mobility of an isolated sphere. Where two spheres come close the neglected terms grow: the
pair error of :func:`vswim.hydro.two_sphere.pair_error` (the largest relative error of the six
two-sphere mobility functions against a converged multipole solution) is 1% for equal spheres at
a gap of 2.3 radii under ``rpy``, 13% at a quarter of a radius. A run reports the closest
approach of any two of its spheres over the period and the model's pair error for that pair at
that instant (:func:`closest_approach`), and warns (:func:`warning`) where the error exceeds
:data:`TOLERANCE`: the drift, power and efficiency computed there can be off by about as much.

The pair error measures one pair alone; three spheres close together add many-body terms it
does not see. Under ``paper`` (the seed paper's own first-order coupling, twice the physical
Oseen value) and near a wall the error is not defined; the closest approach is still reported.
"""

from __future__ import annotations

import itertools
from typing import Any, NamedTuple

import numpy as np

import vswim
from vswim._checks import ParameterError
from vswim.hydro import Model, two_sphere
from vswim.robots import Robot
from vswim.robots.base import sphere_radii

__all__ = ["TOLERANCE", "ClosestApproach", "closest_approach", "warning"]

#: The pair error above which a run warns.
TOLERANCE = 0.01


class ClosestApproach(NamedTuple):
    """The two spheres that come closest over a period, and the model's error there.

    Attributes:
        spheres: their indices ``(nu, mu)``, ``nu < mu``.
        tau: the phase of the closest approach (radians, one of the samples).
        distance: the distance between their centres (``L``).
        gap: the gap between their surfaces, ``distance - a_nu - a_mu`` (``L``).
        radii: their physical radii ``(a_nu, a_mu)`` (``L``).
        gap_over_radius: ``gap / min(a_nu, a_mu)``.
        pair_error: the model's pair error there (dimensionless), ``None`` where it is not
            defined (see :attr:`reason`).
        reason: why there is no pair error (``""`` where there is one).
    """

    spheres: tuple[int, int]
    tau: float
    distance: float
    gap: float
    radii: tuple[float, float]
    gap_over_radius: float
    pair_error: float | None
    reason: str

    def to_json(self) -> dict[str, Any]:
        """The ``"closest_approach"`` entry of result.json."""
        out: dict[str, Any] = {
            "spheres": list(self.spheres),
            "tau": self.tau,
            "distance": self.distance,
            "gap": self.gap,
            "radii": list(self.radii),
            "gap_over_radius": self.gap_over_radius,
            "pair_error": self.pair_error,
        }
        if self.reason:
            out["pair_error_undefined"] = self.reason
        return out


def closest_approach(
    robot: Robot, result: vswim.SwimResult, model: Model
) -> ClosestApproach | None:
    """The closest approach of two spheres of ``robot`` over the simulated period ``result``,
    and the pair error of ``model`` for them there; ``None`` for a robot of one sphere."""
    positions = np.asarray(result.positions)
    radii = np.asarray(sphere_radii(robot)[1], dtype=float)
    n = positions.shape[1]
    best: tuple[float, int, int, int] | None = None
    for nu, mu in itertools.combinations(range(n), 2):
        dist = np.linalg.norm(positions[:, mu] - positions[:, nu], axis=-1)
        gap = dist - radii[nu] - radii[mu]
        k = int(np.argmin(gap))
        if best is None or gap[k] < best[0]:
            best = (float(gap[k]), k, nu, mu)
    if best is None:
        return None
    gap, k, nu, mu = best
    pair = (float(radii[nu]), float(radii[mu]))
    distance = float(np.linalg.norm(positions[k, mu] - positions[k, nu]))
    error: float | None = None
    reason = ""
    try:
        error = two_sphere.pair_error(model, pair, distance)
    except ParameterError as exc:
        reason = str(exc)
    return ClosestApproach(
        spheres=(nu, mu),
        tau=float(np.asarray(result.tau)[k]),
        distance=distance,
        gap=gap,
        radii=pair,
        gap_over_radius=gap / min(pair),
        pair_error=error,
        reason=reason,
    )


def warning(approach: ClosestApproach | None, hydro: str) -> str | None:
    """The warning for a closest approach whose pair error exceeds :data:`TOLERANCE`, naming
    the spheres, the gap and the error; ``None`` where there is nothing to warn of."""
    if approach is None or approach.pair_error is None or approach.pair_error <= TOLERANCE:
        return None
    nu, mu = approach.spheres
    return (
        f"spheres {nu} and {mu} come within {approach.gap:.3g} L of each other "
        f"({approach.gap_over_radius:.3g} times the smaller radius) at tau = {approach.tau:.3g}, "
        f"where the {hydro!r} pair mobility is off by {100 * approach.pair_error:.3g}% from the "
        f"exact two-sphere mobility (more than {100 * TOLERANCE:g}%; result.json: "
        "closest_approach): the results may be off by about as much; reduce eps or delta, or "
        "widen the robot"
    )
