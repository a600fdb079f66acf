"""Objective kinds: what a run optimises, in which direction, and in which natural unit.

An :class:`Objective` names what it is made of (a period mean of :class:`vswim.SwimResult`,
``drift`` ``V`` or ``efficiency`` ``E``, or a function of the lab-frame motion per period), the
direction it is optimised in, the unit that makes it of order one, ``eps^2 delta^p`` (the
paper's natural units: ``V / (eps^2 delta)``, ``E / (eps^2 delta^2)``), the budgets under which
it is well posed, and the extra ``[objective]`` keys it takes (:class:`Option`). The problem,
the run, the sweep, the printed summary and the figures read all of that here: nothing outside
this module asks which objective it holds. A new objective is one :func:`register` call.

The registered objectives (docs/model.md §4 and §8):

``drift``, ``reverse``
    ``V = <U_x>``, maximised or minimised. For a robot that turns, ``<U_x>`` is the body-frame
    mean, not a lab-frame drift: use the objectives below.
``efficiency``
    Lighthill's ``E = (sum R) V^2 / P``, maximised.
``efficiency_pull``
    Lighthill's efficiency against the rigid robot pulled at ``V`` in its mean shape,
    ``E_pull = D V^2 / P`` (:func:`vswim.dynamics.pull_drag`: ``D`` includes the hydrodynamic
    interactions), maximised; unit and budgets those of ``efficiency``. At a given geometry
    ``D`` is a constant, so the two share their optimal strokes; they differ where the geometry
    is optimised too.
``rotation``
    The rotation per period in the direction ``sign`` (``+1``: counter-clockwise, ``-1``:
    clockwise), ``sign * dalpha`` (radians per period), maximised; unit ``eps^2``: moving its
    arm angles turns a steering V at zeroth order in ``delta`` (a torque-free reorientation,
    as of a falling cat), while holding them (the circle swimmer) it turns only through the
    hydrodynamic coupling, ``O(eps^2 delta)``.
``pose``
    The pose error ``e = sqrt(|p_M - p*|^2 + (alpha_M - alpha*)^2)`` after ``M = periods``
    periods, ``(p_M, alpha_M) = g_1^M`` composed exactly in SE(2) from the lab-frame
    ``(dalpha, d)`` of one period, against ``target = [x*, y*, alpha*]`` (lengths in ``L``,
    the heading unwrapped, in radians: weighted one to one), minimised; unit
    ``M eps^2 delta``, the size of a pose reached in ``M`` periods. The loss is the square of
    the scaled error (smooth where the target is hit exactly).
``circle``
    The speed along a circle of radius ``R = radius``: the arc length per period
    ``s = |d| (dalpha / 2) / sin(dalpha / 2)`` of the circle the robot swims on, maximised,
    while its curvature ``kappa = 2 |sin(dalpha / 2)| / |d|`` is held at ``1 / R`` by the
    penalty ``CIRCLE_WEIGHT (kappa R - 1)^2`` added to the scaled loss ``-s / (eps^2 delta)``:
    at the optimum ``kappa R - 1`` is about ``(d (s / eps^2 delta) / d(kappa R)) /
    (2 CIRCLE_WEIGHT)``, the price in speed of a tighter circle over twice the weight, so the
    radius reached is off by a fraction of a percent where that price is of order one
    (result.json reports the radius reached).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from vswim._checks import ParameterError
from vswim._registry import Registry
from vswim.dynamics import SwimResult
from vswim.trajectory import pose_after

__all__ = [
    "CIRCLE_WEIGHT",
    "MAX_PERIODS",
    "Objective",
    "Option",
    "get",
    "names",
    "option_names",
    "register",
]

#: Weight of the curvature penalty of the ``circle`` objective (see the module docstring).
CIRCLE_WEIGHT = 100.0
#: Most ``periods`` of the ``pose`` objective (its pose is a closed form in ``periods``; beyond
#: this the target lies many turns away and the error is no longer a useful landscape).
MAX_PERIODS = 10**6

#: An objective's extra settings, by option name (:attr:`Objective.options`).
Settings = Mapping[str, Any]


def _is_number(value: Any) -> bool:
    """A real number (a Python or NumPy int or float, or a 0-d array of one), not a bool."""
    if isinstance(value, (bool, np.bool_, str)):
        return False
    if isinstance(value, (int, float, np.integer, np.floating)):
        return True
    return bool(np.ndim(value) == 0 and np.issubdtype(np.asarray(value).dtype, np.number))


def _no_check(value: Any) -> str | None:
    del value
    return None


@dataclasses.dataclass(frozen=True)
class Option:
    """An extra ``[objective]`` key of an objective kind (``Problem.objective_options``).

    Attributes:
        name: the key.
        kind: ``"number"`` (a float), ``"integer"`` or ``"numbers"`` (an array of ``length``
            floats).
        default: the value when the key is not given; ``None``: the key is required.
        description: what it is, with its unit, for messages and docs.
        length: the number of entries of a ``"numbers"`` option.
        check: ``None`` for an admissible value, else why not, phrased to follow
            ``"<name> must "`` (e.g. ``"be > 0 (units of L)"``).
    """

    name: str
    kind: str
    default: Any
    description: str
    length: int = 0
    check: Callable[[Any], str | None] = _no_check

    def settle(self, value: Any) -> Any:
        """``value`` checked and normalised (a float, an int or a tuple of floats).

        Raises:
            ParameterError: (parameter :attr:`name`) of the wrong type, length or range.
        """
        shown = repr(value)
        if self.kind == "integer":
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
                raise ParameterError(self.name, f"{self.name} must be an integer, got {shown}")
            out: Any = int(value)
        elif self.kind == "number":
            if not _is_number(value):
                raise ParameterError(self.name, f"{self.name} must be a number, got {shown}")
            out = float(value)
            if not math.isfinite(out):
                raise ParameterError(self.name, f"{self.name} must be finite, got {shown}")
        else:
            items = list(np.ravel(value)) if np.ndim(value) == 1 else None
            if items is None or len(items) != self.length or not all(map(_is_number, items)):
                raise ParameterError(
                    self.name,
                    f"{self.name} must be an array of {self.length} numbers ({self.description})"
                    f", got {shown}",
                )
            out = tuple(float(v) for v in items)
            if not all(math.isfinite(v) for v in out):
                raise ParameterError(self.name, f"{self.name} must be finite, got {shown}")
        reason = self.check(out)
        if reason is not None:
            raise ParameterError(self.name, f"{self.name} must {reason}, got {shown}")
        return out


def _default_value(objective: Objective, result: SwimResult, settings: Settings) -> jax.Array:
    del settings
    return getattr(result, objective.quantity)


@dataclasses.dataclass(frozen=True)
class Objective:
    """One objective kind.

    Attributes:
        name: its name in ``Problem.objective`` and a config's ``[objective] kind``.
        quantity: what it is made of: the :class:`vswim.SwimResult` field (``"drift"``, ...)
            that is its value unless :attr:`measure` says otherwise.
        sign: ``+1`` to maximise the value, ``-1`` to minimise it; unless :attr:`penalised`
            or :attr:`squared`, the loss minimised is ``-sign * value / unit``.
        delta_power: ``p`` of the natural unit ``eps^2 delta^p`` (0: ``eps^2``).
        symbol: the value's symbol (``"V"``), and ``mathtext`` the same for figures.
        unit: the natural unit in ASCII (``"eps^2 delta"``).
        description: what is optimised, in a few words.
        options: the extra ``[objective]`` keys it takes.
        measure: the value, unscaled, from one simulated period and the settings (default:
            the field :attr:`quantity`).
        squared: the loss is ``(value / unit)^2`` (an error driven to zero, ``sign = -1``).
        penalty: a term added to the scaled loss (a constraint held by a penalty), from the
            period and the settings.
        unit_factor: a factor of the natural unit that depends on the settings (default 1).
        amplitude_budget: whether an amplitude bound alone makes a free Fourier stroke well
            posed (the value does not grow when the loop is run ``k`` times per period).
        grows: what running the loop ``k`` times per period does to the value, for the
            message refusing an amplitude budget.
        fourier_refusal: why a free Fourier stroke is refused whatever its budget (``None``:
            it is not).
        report: objective-specific entries of result.json (the target and what is reached),
            from one period and the settings.
        direction: the direction in se(2) of the motion the value is made of (``"x"``,
            ``"y"``, ``"rotation"``, see :data:`vswim.small_amplitude.DIRECTIONS`), for the
            small-amplitude certificates; ``None`` where the value is not one motion.
        lab_frame: whether that motion is the lab-frame net motion per period (the rotation)
            rather than a body-frame mean (``<U_x>``).
    """

    name: str
    quantity: str
    sign: float
    delta_power: int
    symbol: str
    mathtext: str
    unit: str
    description: str
    options: tuple[Option, ...] = ()
    measure: Callable[[SwimResult, Settings], jax.Array] | None = None
    squared: bool = False
    penalty: Callable[[SwimResult, Settings], jax.Array] | None = None
    unit_factor: Callable[[Settings], float] | None = None
    amplitude_budget: bool = False
    grows: str = ""
    fourier_refusal: str | None = None
    report: Callable[[SwimResult, Settings], dict[str, Any]] | None = None
    direction: str | None = None
    lab_frame: bool = False

    def scale(self, eps: Any, delta: Any, settings: Settings | None = None) -> Any:
        """The natural unit ``eps^2 delta^p`` (times the :attr:`unit_factor` of the settled
        ``settings``, which an objective with one needs), of JAX or NumPy arrays."""
        xp = jnp if isinstance(eps, jax.Array) or isinstance(delta, jax.Array) else np
        unit = eps**2 * xp.ones_like(delta) if self.delta_power == 0 else eps**2 * delta
        for _ in range(self.delta_power - 1):
            unit = unit * delta
        if self.unit_factor is not None:
            if settings is None:
                raise ParameterError(
                    "objective_options", f"the unit of objective = {self.name!r} needs its settings"
                )
            unit = unit * self.unit_factor(settings)
        return unit

    @property
    def label(self) -> str:
        """The scaled quantity in ASCII: ``V / (eps^2 delta)``."""
        return f"{self.symbol} / ({self.unit})"

    @property
    def mathtext_label(self) -> str:
        """The scaled quantity in mathtext: ``$V / (\\varepsilon^2\\delta)$``."""
        powers = {0: "", 1: r"\delta"}
        unit = r"\varepsilon^2" + powers.get(self.delta_power, rf"\delta^{self.delta_power}")
        if self.unit_factor is not None:
            unit = "M" + unit
        return f"${self.mathtext} / ({unit})$"

    def value(self, result: SwimResult, settings: Settings) -> jax.Array:
        """The objective's value, unscaled, for one simulated period."""
        if self.measure is None:
            return _default_value(self, result, settings)
        return self.measure(result, settings)

    def loss(
        self, value: jax.Array, result: SwimResult, settings: Settings, unit: jax.Array | np.ndarray
    ) -> jax.Array:
        """The scaled loss minimised: ``-sign * value / unit``, its square (:attr:`squared`),
        plus the :attr:`penalty`."""
        scaled = (value / unit) ** 2 if self.squared else -self.sign * value / unit
        if self.penalty is not None:
            scaled = scaled + self.penalty(result, settings)
        return scaled

    def from_loss(self, loss: jax.Array) -> jax.Array:
        """The scaled value ``value / unit`` from the loss (for a :attr:`penalty`: the
        penalised scaled value, equal to it where the constraint holds)."""
        if self.squared:  # NumPy's square root of a NumPy loss: correctly rounded, as XLA's
            return jnp.sqrt(loss) if isinstance(loss, jax.Array) else np.sqrt(loss)
        return -self.sign * loss

    def settle(self, given: Settings) -> dict[str, Any]:
        """The settings of this objective: ``given`` checked, defaults filled in, in the order
        of :attr:`options`.

        Raises:
            ParameterError: (parameter: the option) a key this objective does not take, a
                required key missing, a value of the wrong type or out of range.
        """
        own = {o.name: o for o in self.options}
        for key in given:
            if key not in own:
                owners = [n for n in names() if key in {o.name for o in get(n).options}]
                where = " or ".join(f"objective = {n!r}" for n in owners) or "no objective"
                takes = ", ".join(own) if own else "none"
                raise ParameterError(
                    key,
                    f"{key} applies only to {where}, not to objective = {self.name!r} "
                    f"(its options: {takes})",
                )
        out: dict[str, Any] = {}
        for option in self.options:
            if option.name in given:
                out[option.name] = option.settle(given[option.name])
            elif option.default is None:
                raise ParameterError(
                    option.name,
                    f"{option.name} is required for objective = {self.name!r}: "
                    f"{option.description}",
                )
            else:
                out[option.name] = option.settle(option.default)
        return out


#: The objectives by name.
OBJECTIVES_BY_NAME: Registry[Objective] = Registry("objective", "objective", lambda o: o.name)


def register(objective: Objective) -> Objective:
    """Make ``objective`` known by its name."""
    return OBJECTIVES_BY_NAME.register(objective)


def names() -> tuple[str, ...]:
    """The registered objective names, in the order they were registered."""
    return OBJECTIVES_BY_NAME.names()


def get(name: str) -> Objective:
    """The objective called ``name``.

    Raises:
        ParameterError: (parameter ``"objective"``) no objective of that name.
    """
    return OBJECTIVES_BY_NAME.get(name)


def option_names() -> tuple[str, ...]:
    """Every option some registered objective takes, each once, in registration order."""
    return tuple(dict.fromkeys(o.name for n in names() for o in get(n).options))


DRIFT = register(
    Objective(
        "drift", "drift", 1.0, 1, "V", "V", "eps^2 delta", "fastest drift",
        grows="multiplies the drift by k", direction="x",
    )
)  # fmt: skip
REVERSE = register(
    Objective(
        "reverse", "drift", -1.0, 1, "V", "V", "eps^2 delta", "fastest backward drift",
        grows="multiplies the drift by k", direction="x",
        fourier_refusal=(
            'objective = "reverse" with a free Fourier stroke is the forward optimum run '
            'backwards: use stroke = "phase", "harmonic" or "fixed" to find geometries '
            "that swim backwards with <l~ phi~_tau> > 0"
        ),
    )
)  # fmt: skip
EFFICIENCY = register(
    Objective(
        "efficiency", "efficiency", 1.0, 2, "E", "E", "eps^2 delta^2", "Lighthill efficiency",
        amplitude_budget=True, direction="x",
    )
)  # fmt: skip
EFFICIENCY_PULL = register(
    Objective(
        "efficiency_pull", "efficiency_pull", 1.0, 2, "E_pull", r"E_\mathrm{pull}",
        "eps^2 delta^2", "Lighthill efficiency against the pulled rigid robot",
        amplitude_budget=True, direction="x",
    )
)  # fmt: skip


# --------------------------------------------------------------------------------------------
# Lab-frame objectives of a robot that turns (docs/model.md §8)
# --------------------------------------------------------------------------------------------


def _sign(value: float) -> str | None:
    if value in (1.0, -1.0):
        return None
    return "be 1 (counter-clockwise, dalpha > 0) or -1 (clockwise, dalpha < 0)"


def _rotation(result: SwimResult, settings: Settings) -> jax.Array:
    return settings["sign"] * result.rotation


ROTATION = register(
    Objective(
        "rotation", "rotation", 1.0, 0, "dalpha", r"\Delta\alpha", "eps^2",
        "largest rotation per period (in the direction sign)",
        options=(
            Option(
                "sign", "number", 1.0,
                "the direction of turning: 1 counter-clockwise (dalpha > 0), -1 clockwise",
                check=_sign,
            ),
        ),
        measure=_rotation,
        grows="multiplies the rotation per period by k",
        direction="rotation",
        lab_frame=True,
    )
)  # fmt: skip


def _target(value: tuple[float, ...]) -> str | None:
    if math.hypot(*value) > 0:
        return None
    return "differ from the start pose [0, 0, 0] (x, y in L, alpha in rad)"


def _periods(value: int) -> str | None:
    if 1 <= value <= MAX_PERIODS:
        return None
    return f"be an integer in [1, {MAX_PERIODS}]"


def _pose(result: SwimResult, settings: Settings) -> jax.Array:
    """``(x, y, alpha)`` after ``periods`` periods."""
    return pose_after(result.rotation, result.displacement, settings["periods"])


def _pose_error(result: SwimResult, settings: Settings) -> jax.Array:
    error = _pose(result, settings) - jnp.asarray(settings["target"])
    square = jnp.sum(error**2)
    hit = square > 0  # a zero gradient, not 0 / 0, where the target is hit exactly
    return jnp.where(hit, jnp.sqrt(jnp.where(hit, square, 1.0)), 0.0)


def _pose_report(result: SwimResult, settings: Settings) -> dict[str, Any]:
    return {
        "pose": [float(v) for v in _pose(result, settings)],
        "error": float(_pose_error(result, settings)),
    }


POSE = register(
    Objective(
        "pose", "pose", -1.0, 1, "e", "e", "M eps^2 delta",
        "closest to a target pose after M periods",
        options=(
            Option(
                "target", "numbers", None,
                "the pose [x, y, alpha] to reach: the body origin (x, y) in L and the "
                "unwrapped heading alpha in rad, from the start pose [0, 0, 0]",
                length=3, check=_target,
            ),
            Option(
                "periods", "integer", 1, "the number M of periods after which it is reached",
                check=_periods,
            ),
        ),
        measure=_pose_error,
        squared=True,
        unit_factor=lambda settings: float(settings["periods"]),
        grows="repeats the period's motion k times, so the bound does not bound where it goes",
        report=_pose_report,
    )
)  # fmt: skip


def _positive(value: float) -> str | None:
    return None if value > 0 else "be > 0 (units of L)"


def _arc(result: SwimResult, settings: Settings) -> jax.Array:
    """The arc length per period ``|d| (dalpha / 2) / sin(dalpha / 2)`` (``|d|`` straight)."""
    del settings
    d = result.displacement
    return jnp.sqrt(jnp.sum(d**2)) / jnp.sinc(result.rotation / (2.0 * jnp.pi))


def _curvature_times_radius(result: SwimResult, settings: Settings) -> jax.Array:
    """``kappa R = 2 R |sin(dalpha / 2)| / |d|``."""
    d = result.displacement
    chord = jnp.sqrt(jnp.sum(d**2))
    return 2.0 * settings["radius"] * jnp.abs(jnp.sin(0.5 * result.rotation)) / chord


def _circle_penalty(result: SwimResult, settings: Settings) -> jax.Array:
    return CIRCLE_WEIGHT * (_curvature_times_radius(result, settings) - 1.0) ** 2


def _circle_report(result: SwimResult, settings: Settings) -> dict[str, Any]:
    ratio = float(_curvature_times_radius(result, settings))
    reached = settings["radius"] / ratio if ratio > 0 else None
    return {
        "radius": reached,
        "relative_radius_error": reached / settings["radius"] - 1.0 if reached else None,
        "arc_per_period": float(_arc(result, settings)),
        "penalty": float(_circle_penalty(result, settings)),
        "penalty_weight": CIRCLE_WEIGHT,
    }


CIRCLE = register(
    Objective(
        "circle", "circle", 1.0, 1, "s", "s", "eps^2 delta",
        "fastest along a circle of a given radius",
        options=(
            Option(
                "radius", "number", None, "the radius R of the circle to swim on, in L",
                check=_positive,
            ),
        ),
        measure=_arc,
        penalty=_circle_penalty,
        grows="multiplies the speed along the circle by k",
        report=_circle_report,
    )
)  # fmt: skip
