"""How well the period means of a run are resolved in time: the same robot and stroke simulated
again at :data:`FACTOR` times the samples, and how far each reported quantity moves.

The period means that result.json and sweep.json report (drift ``V``, power ``P``, efficiency
``E``, the lab-frame ``rotation`` and ``displacement`` per period, the objective's ``value``)
are averages over ``N = [model] samples`` uniform phases. Their integrands are smooth and
periodic, so they converge spectrally in ``N``: the error at ``N`` is the aliasing of the
harmonics ``>= N`` onto the mean, and the difference between ``N`` and ``4 N`` samples is the
error at ``N`` to within a small fraction of itself.

The error of a quantity ``q`` (:func:`errors`; dimensionless) is

    ``|q_N - q_4N| / max(|q_N|, |q_4N|, floor_q)``

(for the displacement, a vector, ``|.|`` is the Euclidean norm): relative, except for a
quantity far smaller than the motion it is made of, whose relative difference measures
rounding, not resolution (the rotation of a robot that does not turn, the drift of a reciprocal
stroke: about ``1e-16`` of the velocities they average, whatever ``N``). With
``S = <|(U_x, U_y, Omega)|>``, the period mean of the magnitude of the body velocity at ``4 N``
samples (``L omega``; the rotation rate in ``omega``, ``L = 1``), the floors
(:func:`floors`) are

* ``drift``: ``FLOOR S`` (``L omega``);
* ``rotation``, ``displacement``: ``2 pi FLOOR S`` per period (rad, ``L``);
* ``power``: ``FLOOR <|p|>``, ``p`` the instantaneous power (``6 pi eta R_char L^2 omega^2``);
* ``efficiency``: ``(sum R) (FLOOR S)^2 / P`` and ``efficiency_pull``: ``D (FLOOR S)^2 / P``,
  the efficiencies of a drift at its floor;
* ``value``: the objective's natural unit (``eps^2 delta``, ..., what makes ``scaled_value``
  of order one): below it the error is the change of ``scaled_value``, as for a pose error
  driven to zero, whose relative change is rounding.

``max`` is the largest of them; a run warns when it exceeds :data:`TOLERANCE`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import numpy as np

import vswim
from vswim.app.config import MAX_SAMPLE_MODES, MAX_SAMPLES
from vswim.hydro import Model
from vswim.robots import Robot
from vswim.robots.base import sphere_radii

__all__ = [
    "FACTOR",
    "FLOOR",
    "MEANS",
    "TOLERANCE",
    "Check",
    "check",
    "check_samples",
    "errors",
    "floors",
    "period_values",
    "warning",
    "within_limits",
    "worst",
]

#: The check simulates ``FACTOR`` times ``[model] samples``.
FACTOR = 4
#: The largest ``resolution_error`` (``max``) that is not warned about.
TOLERANCE = 1e-6
#: Below ``FLOOR`` times its scale a quantity's difference is measured against that scale
#: (see the module docstring); ``1e-8`` keeps rounding (about ``1e-16`` of the scale) far
#: below :data:`TOLERANCE`.
FLOOR = 1e-8

#: The period means of :class:`vswim.SwimResult` that are checked, where the result has them.
MEANS = ("drift", "power", "efficiency", "efficiency_pull")


def check_samples(samples: int) -> int:
    """The samples of the check: ``FACTOR * samples``."""
    return FACTOR * int(samples)


def within_limits(samples: int, modes: int) -> bool:
    """Whether :func:`check` simulates at all: ``4 N`` samples within the limits of a config
    (``MAX_SAMPLES``, ``MAX_SAMPLE_MODES``) for a stroke of ``modes`` modes."""
    fine = check_samples(samples)
    return fine <= MAX_SAMPLES and fine * modes <= MAX_SAMPLE_MODES


def period_values(result: vswim.SwimResult, value: float | None = None) -> dict[str, Any]:
    """The checked quantities of one simulated period: its period means (:data:`MEANS`, as
    floats), ``rotation`` (rad per period), ``displacement`` (``[x, y]`` per period, ``L``) and,
    where given, the objective's ``value`` (unscaled)."""
    out: dict[str, Any] = {
        name: float(getattr(result, name)) for name in MEANS if name in result._fields
    }
    out["rotation"] = float(result.rotation)
    out["displacement"] = np.asarray(result.displacement, dtype=float).tolist()
    if value is not None:
        out["value"] = float(value)
    return out


def floors(fine: vswim.SwimResult, drag_radii: Any, unit: float | None = None) -> dict[str, float]:
    """The floor of each quantity of :func:`period_values` (its own units; see the module
    docstring), from the period simulated at ``4 N`` samples, the robot's drag radii ``R_nu``
    (shape ``(n,)``) and the objective's natural unit (``None``: no ``value``)."""
    speed = float(np.mean(np.linalg.norm(np.asarray(fine.body_velocity), axis=-1)))
    power = float(fine.power)
    drift_floor = FLOOR * speed
    efficiency = float(np.sum(np.asarray(drag_radii))) * drift_floor**2 / power if power else 0.0
    out = {
        "drift": drift_floor,
        "power": FLOOR * float(np.mean(np.abs(np.asarray(fine.instantaneous_power)))),
        "efficiency": efficiency,
    }
    if "efficiency_pull" in fine._fields:
        pull = float(getattr(fine, "pull_drag", 0.0))
        out["efficiency_pull"] = pull * drift_floor**2 / power if power else 0.0
    out["rotation"] = out["displacement"] = 2.0 * math.pi * drift_floor
    if unit is not None:
        out["value"] = abs(float(unit))
    return out


def errors(
    coarse: Mapping[str, Any], fine: Mapping[str, Any], floor: Mapping[str, float]
) -> dict[str, float]:
    """``|q_N - q_4N| / max(|q_N|, |q_4N|, floor_q)`` for each quantity of ``coarse`` (at
    ``N`` samples) and ``fine`` (at ``4 N``), and their ``max``; dimensionless. A quantity
    that is not finite at either gives ``nan`` (and so does ``max``)."""
    out: dict[str, float] = {}
    for name, a in coarse.items():
        x, y = np.asarray(a, dtype=float), np.asarray(fine[name], dtype=float)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            out[name] = math.nan
            continue
        scale = max(float(np.linalg.norm(x)), float(np.linalg.norm(y)), floor.get(name, 0.0))
        difference = float(np.linalg.norm(x - y))
        out[name] = difference / scale if scale > 0 else 0.0
    values = list(out.values())
    out["max"] = math.nan if any(map(math.isnan, values)) else max(values, default=0.0)
    return out


def worst(error: Mapping[str, float]) -> str | None:
    """The quantity of the largest error (``None`` where there is none, or one is ``nan``)."""
    items = {k: v for k, v in error.items() if k != "max"}
    if not items or any(math.isnan(v) for v in items.values()):
        return None
    return max(items, key=lambda k: items[k])


class Check(NamedTuple):
    """The resolution check of one robot and stroke.

    Attributes:
        samples, check_samples: ``N`` and ``4 N``.
        at_samples, at_check_samples: :func:`period_values` at each (empty when not checked).
        floor: :func:`floors`.
        error: :func:`errors` (with ``max``); empty when not checked.
        skipped: why the check was not made (``4 N`` beyond the limits of a config, or the
            stroke does not simulate at ``4 N`` samples), else ``None``.
        failed: whether the stroke does not simulate at ``4 N`` samples (an overlap, or a
            model breakdown, between the ``N`` samples: warned about).
    """

    samples: int
    check_samples: int
    at_samples: dict[str, Any]
    at_check_samples: dict[str, Any]
    floor: dict[str, float]
    error: dict[str, float]
    skipped: str | None = None
    failed: bool = False

    @property
    def max(self) -> float | None:
        """The overall error, ``None`` when not checked."""
        return self.error.get("max")

    @property
    def worst(self) -> str | None:
        """The quantity of the largest error."""
        return worst(self.error)

    @property
    def ok(self) -> bool:
        """Not warned about: checked with ``max <= TOLERANCE``, or skipped (not failed)."""
        if self.failed:
            return False
        value = self.max
        return value is None or value <= TOLERANCE

    def entry(self) -> dict[str, Any]:
        """result.json's ``"resolution"``: both sample counts, the values at each, the floors,
        the tolerance, the worst quantity, ``ok``, and why it was skipped (or ``null``)."""
        return {
            "samples": self.samples,
            "check_samples": self.check_samples,
            "tolerance": TOLERANCE,
            "measure": "|q_N - q_4N| / max(|q_N|, |q_4N|, floor)",
            "worst": self.worst,
            "ok": self.ok,
            "skipped": self.skipped,
            "at_samples": self.at_samples,
            "at_check_samples": self.at_check_samples,
            "floor": self.floor,
        }


def check(
    robot: Robot,
    stroke: vswim.FourierStroke,
    *,
    eps: Any,
    hydro: Model,
    samples: int,
    value: Callable[[vswim.SwimResult], Any] | None = None,
    unit: float | None = None,
    coarse: vswim.SwimResult | None = None,
) -> Check:
    """Simulate ``robot`` running ``stroke`` at ``4 N`` samples (and at ``N``, unless
    ``coarse`` is that simulation already) and compare (:func:`errors`); ``value`` gives the
    objective's value of a period, ``unit`` its natural unit.

    The check is skipped where ``4 N`` samples exceed the limits of a config
    (``MAX_SAMPLES``, ``MAX_SAMPLE_MODES``), and fails (``failed``, ``skipped`` saying why)
    where the stroke does not simulate at ``4 N`` samples.
    """
    fine_samples = check_samples(samples)
    if not within_limits(samples, stroke.modes):
        why = (
            f"not checked: {fine_samples} samples exceed the limits of a config "
            f"(samples <= {MAX_SAMPLES}, samples * modes <= {MAX_SAMPLE_MODES})"
        )
        return Check(samples, fine_samples, {}, {}, {}, {}, why)
    if coarse is None:
        coarse = vswim.simulate(robot, stroke, eps=eps, hydro=hydro, samples=samples)
    try:
        fine = vswim.simulate(robot, stroke, eps=eps, hydro=hydro, samples=fine_samples)
    except (ValueError, FloatingPointError) as err:  # StrokeInfeasibleError is a ValueError
        why = f"the stroke does not simulate at {fine_samples} samples: {err}"
        return Check(samples, fine_samples, {}, {}, {}, {}, why, failed=True)

    def values(result: vswim.SwimResult) -> dict[str, Any]:
        return period_values(result, None if value is None else float(value(result)))

    at_n, at_4n = values(coarse), values(fine)
    floor = floors(fine, sphere_radii(robot)[0], unit if value is not None else None)
    return Check(samples, fine_samples, at_n, at_4n, floor, errors(at_n, at_4n, floor))


def warning(
    result: Check,
    *,
    where: str = "",
    document: str = "result.json",
    again: str = "run it again",
) -> str | None:
    """The warning about a check that is not :attr:`~Check.ok` (``None`` for one that is):
    which quantity, by how much, and what to do (raise ``[model] samples``). ``where`` says
    where (a sweep's point), ``document`` which file records it."""
    at = f" at {where}" if where else ""
    higher = 2 * result.samples
    if result.failed:
        return (
            f"the period is not resolved in time{at}: {result.skipped} (the "
            f"[model] samples = {result.samples} phases miss it); raise samples in [model] "
            f"(e.g. to {higher}) and {again}"
        )
    value = result.max
    if value is None or value <= TOLERANCE:
        return None
    if math.isnan(value):
        return (
            f"the period means are not resolved in time{at}: one is not finite at "
            f"{result.check_samples} samples ({document}: resolution); raise samples in [model] "
            f"(e.g. to {higher}) and {again}"
        )
    return (
        f"the period means are not resolved in time{at}: the {result.worst} changes by "
        f"{value:.2g} (relative) from [model] samples = {result.samples} to "
        f"{result.check_samples} samples, more than {TOLERANCE:g} ({document}: "
        f"resolution_error); raise samples in [model] (e.g. to {higher}) and {again}"
    )
