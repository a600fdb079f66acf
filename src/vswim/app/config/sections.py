"""The sections of a config file: one frozen dataclass each, read from its TOML table.

Each section class has ``KEYS`` (its valid keys), ``from_table`` (read and check the table:
types, choices, keys that do not apply to the chosen variant, and ranges by running the
library's own constructors) and ``to_dict`` (the section with its defaults, as TOML and JSON
can hold it). :class:`Config` holds one of each; :data:`SECTIONS` lists them in file order.
Checks that involve several sections are in :mod:`vswim.app.config.validate`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vswim import hydro as hydro_models
from vswim import robots
from vswim.app.config.toml import ConfigError, Table, closest, one_line
from vswim.objectives import BUDGETS, GEOMETRY, OBJECTIVES, STROKES, kinds
from vswim.optimise import OPTIMISERS, Optimiser
from vswim.robots import Robot
from vswim.stroke import FourierStroke, harmonic_stroke

__all__ = [
    "INITIAL_STROKES",
    "MAX_MEMORY",
    "MAX_MODES",
    "MAX_SAMPLES",
    "MAX_SAMPLE_MODES",
    "MAX_START_SAMPLES",
    "MIN_RESOLVED",
    "SECTIONS",
    "Config",
    "ExpectConfig",
    "ModelConfig",
    "ObjectiveConfig",
    "OptimiserConfig",
    "OutputConfig",
    "RobotConfig",
    "StrokeConfig",
]

INITIAL_STROKES: tuple[str, ...] = ("harmonic", "random", "coefficients")

#: Most ``[model] samples``: one period's time series is held in memory (about 1 kB a
#: sample: 2^20 samples take 1.3 GB and 9 s on a 2-core CPU).
MAX_SAMPLES: int = 2**20
#: Most ``[stroke] modes`` (``K`` modes need ``samples >= 2 K + 1``).
MAX_MODES: int = 2048
#: Most ``samples * modes``: the stroke is synthesised as arrays of that size (``2^24``:
#: about 0.8 GB).
MAX_SAMPLE_MODES: int = 2**24
#: Most ``[optimiser] starts`` times ``[model] samples``: ``vswim run`` optimises every start
#: at once, holding each sample of each start in memory (about 2 kB each with its gradient).
MAX_START_SAMPLES: int = 2**21
#: Most ``[optimiser] memory``: L-BFGS keeps ``2 memory`` vectors the size of the parameters.
MAX_MEMORY: int = 1000
#: Least ``a delta``, ``a`` the stroke's largest excursion ``eps max |q~|``: the drift, of order
#: ``a^2 delta``, is a fraction ``a delta`` of the velocities it averages, and float64 rounds
#: those to about ``1e-16``, so below this the drift's relative error exceeds about ``1e-6``.
MIN_RESOLVED: float = 1e-10
#: Longest file name (one path component, in bytes) most file systems allow.
_NAME_MAX = 255


# --------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------


def robot_keys() -> tuple[str, ...]:
    """The keys of ``[robot]``: ``kind``, then every registered robot's keys
    (:meth:`vswim.robots.Robot.config_defaults`), each once, in registration order."""
    keys = ["kind"]
    for kind in robots.kinds():
        keys += [k for k in robots.get(kind).config_defaults() if k not in keys]
    return tuple(keys)


def _kind_values(kind: str) -> tuple[tuple[str, Any], ...]:
    return tuple(robots.get(kind).config_defaults().items())


def _plain(value: Any) -> Any:
    """``value`` with its tuples, nested ones included, as lists (as TOML and JSON hold them)."""
    return [_plain(v) for v in value] if isinstance(value, (tuple, list)) else value


def _and(names: list[str]) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: which robot, and its dimensionless geometry (docs/model.md §1).

    The keys besides ``kind`` are those of the robot class registered under ``kind``
    (:meth:`vswim.robots.Robot.config_defaults`): for the V-robot ``Phi`` (mean half-angle
    between the arms, radians), ``rho`` (radius ratio ``R1 / R0``) and ``delta``; for the
    linear robot ``delta``, ``radii`` (the ``n >= 2`` sphere radii, any unit) and
    ``rest_lengths`` (the ``n - 1`` rest arm lengths, any unit; default two unit arms, so a
    chain of other than three spheres needs them); for the tree robot (``kind = "tree"``,
    :class:`vswim.TreeRobot`) ``radii``, ``arms`` (``[parent, child]`` pairs of sphere indices),
    ``rest_lengths``, ``rest_angles`` (``[]``: all 1, all 0), ``clockwise`` (arm numbers) and
    ``driven`` (strings ``"length J"``, ``"angle J"``, ``J`` an arm number from 1). Each robot
    says how its keys are typed (:meth:`vswim.robots.Robot.config_value`). ``delta`` is
    ``3 R_char / (2 L)``, the sphere size relative to the mean arm length ``L``, for every
    robot. Each key reads as an attribute (``cfg.robot.Phi``), ``None`` for a key of another
    kind of robot.

    Attributes:
        kind: the robot kind, one of :func:`vswim.robots.kinds` (``"v"``, ``"linear"``).
        values: ``(key, value)`` of each of the robot's keys, defaults filled in, in the
            order of its :meth:`~vswim.robots.Robot.config_defaults` (arrays as tuples).
    """

    kind: str = "v"
    values: tuple[tuple[str, Any], ...] = _kind_values("v")

    KEYS: ClassVar[tuple[str, ...]] = robot_keys()

    def __getattr__(self, name: str) -> Any:
        if not name.startswith("_") and name in robot_keys():
            return dict(self.values).get(name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def parameters(self) -> dict[str, Any]:
        """The robot's keys and values."""
        return dict(self.values)

    @classmethod
    def from_table(cls, t: Table) -> RobotConfig:
        """Read and check ``[robot]``; ranges come from the robot's constructor."""
        keys = robot_keys()
        t.check_keys(keys)
        kind = t.get_str("kind", cls.kind, robots.kinds())
        robot = robots.get(kind)
        defaults = robot.config_defaults()

        def read(key: str) -> Any:
            # the robot says how its keys are typed (Robot.config_value)
            if key not in t.data:
                return defaults[key]
            try:
                return robot.config_value(key, t.data[key])
            except (TypeError, ValueError) as err:
                raise t.error(key, one_line(str(err)).removeprefix(f"{key} ")) from err

        values: dict[str, Any] = {"delta": read("delta")}
        for key in keys[1:]:
            if key not in defaults and key in t.data:
                owners = [k for k in robots.kinds() if key in robots.get(k).config_defaults()]
                own = [k for k in defaults if k != "delta"]
                takes = _and(own) if own else "only delta"
                where = " or ".join(json.dumps(k) for k in owners)
                t.forbid(key, f"applies only to kind = {where}; the {robot.title} takes {takes}")
        for key in defaults:
            if key != "delta":
                values[key] = read(key)
        cfg = cls(kind, tuple((k, values[k]) for k in defaults))
        # the constructor refuses drag radii that float64 cannot hold, naming rho or radii
        t.library(cfg.robot, keys)
        return cfg

    def robot(self) -> Robot:
        """The robot this section describes (its constructor checks the ranges)."""
        return robots.get(self.kind).from_config(self.parameters)

    def to_dict(self) -> dict[str, Any]:
        """The keys that apply to this kind, as a TOML-able dict (arrays as lists)."""
        return {"kind": self.kind} | {k: _plain(v) for k, v in self.values}


@dataclasses.dataclass(frozen=True)
class StrokeConfig:
    """``[stroke]``: amplitude and initial Fourier coefficients of the shape oscillation.

    Attributes:
        eps: stroke amplitude ``eps`` (``L`` for lengths, radians for angles).
        modes: number of Fourier modes ``K``.
        initial: ``"harmonic"``, ``"random"`` or ``"coefficients"``.
        theta, theta1: phase lag and first phase of the harmonic stroke, radians (harmonic).
        seed: seed of ``numpy.random.default_rng`` (random initial stroke) and of
            ``jax.random.key`` (the random starting points of ``vswim run``).
        cos, sin: 2 x K coefficients of ``cos(k tau)`` and ``sin(k tau)`` (coefficients).
    """

    eps: float = 0.05
    modes: int = 1
    initial: str = "harmonic"
    theta: float | None = math.pi / 2
    theta1: float | None = 0.0
    seed: int = 0
    cos: tuple[tuple[float, ...], ...] | None = None
    sin: tuple[tuple[float, ...], ...] | None = None

    KEYS: ClassVar[tuple[str, ...]] = (
        "eps",
        "modes",
        "initial",
        "theta",
        "theta1",
        "seed",
        "cos",
        "sin",
    )
    _ONLY: ClassVar[dict[str, str]] = {
        "theta": "harmonic", "theta1": "harmonic",
        "cos": "coefficients", "sin": "coefficients",
    }  # fmt: skip

    @classmethod
    def from_table(cls, t: Table) -> StrokeConfig:
        """Read and check ``[stroke]``; coefficient shapes are checked by
        :class:`~vswim.FourierStroke`, ``eps`` later by :func:`vswim.simulate`."""
        t.check_keys(cls.KEYS)
        eps = t.get_float("eps", cls.eps)
        initial = t.get_str("initial", cls.initial, INITIAL_STROKES)
        for key, only in cls._ONLY.items():
            if only != initial:
                t.forbid(key, f"applies only to initial = {json.dumps(only)}")
        modes = t.get_int("modes", cls.modes)
        if modes > MAX_MODES:
            raise t.error("modes", f"must be at most {MAX_MODES}")
        seed = t.get_int("seed", cls.seed)
        if not 0 <= seed < 2**63:
            raise t.error("seed", "must be an integer in [0, 2^63) (numpy and JAX random seeds)")
        if initial == "coefficients":
            for key in ("cos", "sin"):
                if key not in t.data:
                    raise t.error(
                        key,
                        'required when initial = "coefficients": a 2 x K array (row 0: first '
                        "shape coordinate, row 1: second; column k-1: mode k)",
                    )
            cos, sin = t.get_matrix("cos"), t.get_matrix("sin")
            t.library(lambda: FourierStroke(cos=np.array(cos), sin=np.array(sin)), ("cos", "sin"))
            k = len(cos[0])
            if k > MAX_MODES:
                raise t.error("cos", f"must have at most {MAX_MODES} columns (modes K)")
            if "modes" in t.data and modes != k:
                raise t.error("modes", f"must equal the number of columns of cos and sin, {k}")
            return cls(eps, k, initial, None, None, seed, cos, sin)
        empty = np.zeros((2, max(modes, 0)))
        t.library(lambda: FourierStroke(cos=empty, sin=empty), (), fallback="modes")
        if initial == "harmonic":
            theta, theta1 = t.get_float("theta", math.pi / 2), t.get_float("theta1", 0.0)
            return cls(eps, modes, initial, theta, theta1, seed)
        return cls(eps, modes, initial, None, None, seed)

    def coefficients(self, rows: int = 2) -> tuple[np.ndarray, np.ndarray]:
        """The Fourier coefficients ``(C, S)`` (dimensionless): as given (``"coefficients"``),
        of shape ``(2, K)`` (``"harmonic"``: the first two shape coordinates), or ``(rows, K)``
        random ones with unit mean square per row (``"random"``, for a robot of ``rows``
        shape coordinates)."""
        k = self.modes
        if self.initial == "coefficients":
            return np.array(self.cos, dtype=float), np.array(self.sin, dtype=float)
        if self.initial == "harmonic":
            assert self.theta is not None and self.theta1 is not None
            first = harmonic_stroke(self.theta, self.theta1)
            cos, sin = np.zeros((2, k)), np.zeros((2, k))
            cos[:, 0], sin[:, 0] = np.asarray(first.cos)[:, 0], np.asarray(first.sin)[:, 0]
            return cos, sin
        z = np.random.default_rng(self.seed).standard_normal((2, rows, k))
        rms = np.sqrt(0.5 * np.sum(z[0] ** 2 + z[1] ** 2, axis=1))
        return z[0] / rms[:, None], z[1] / rms[:, None]

    def to_dict(self) -> dict[str, Any]:
        """The keys that apply to this initial stroke, as a TOML-able dict."""
        out: dict[str, Any] = {
            "eps": self.eps, "modes": self.modes, "initial": self.initial, "seed": self.seed,
        }  # fmt: skip
        if self.initial == "harmonic":
            out |= {"theta": self.theta, "theta1": self.theta1}
        elif self.initial == "coefficients":
            out |= {
                "cos": [list(r) for r in self.cos or ()],
                "sin": [list(r) for r in self.sin or ()],
            }
        return out


def model_parameter_keys() -> tuple[str, ...]:
    """The parameters of every registered hydrodynamic model (the wall's ``height``), each
    once, in registration order: the keys of ``[model]`` besides ``hydro`` and ``samples``."""
    keys: list[str] = []
    for name in hydro_models.model_names():
        keys += [k for k in hydro_models.model_class(name).parameter_names() if k not in keys]
    return tuple(keys)


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """``[model]``: hydrodynamic model and period discretisation.

    Attributes:
        hydro: the name of a registered hydrodynamic model (:func:`vswim.hydro.model_names`:
            ``"paper"``, ``"oseen"``, ``"rpy"``, ``"wall"``, ``"blake"``).
        samples: number of uniform phases per period.
        parameters: the model's parameters as ``(name, value)`` pairs, every one of them with
            its default filled in (``height`` for ``"wall"`` and ``"blake"``, units of ``L``,
            default 1); empty for a model without any. A key of another model is refused.
    """

    hydro: str = "rpy"
    samples: int = 256
    parameters: tuple[tuple[str, float], ...] = ()

    KEYS: ClassVar[tuple[str, ...]] = ("hydro", "samples", *model_parameter_keys())

    @classmethod
    def from_table(cls, t: Table) -> ModelConfig:
        """Read ``[model]``; ``hydro`` is checked against the registered models here, its
        parameters by the model's constructor (an error names the key, ``[model] height``)
        and ``samples`` by :func:`vswim.simulate` during validation."""
        t.check_keys(cls.KEYS)
        hydro = t.get_str("hydro", cls.hydro)
        try:
            model = hydro_models.get(hydro)
        except ValueError as err:
            match = closest(hydro, hydro_models.model_names())
            hint = f"; did you mean {json.dumps(match)}?" if match else ""
            raise ConfigError(f"{t.translate(err, ('hydro',), 'hydro')}{hint}") from err
        own = model.parameter_names()
        for key in cls.KEYS[2:]:
            if key not in own:
                owners = [n for n in hydro_models.model_names()
                          if key in hydro_models.model_class(n).parameter_names()]  # fmt: skip
                allowed = " or ".join(json.dumps(n) for n in owners)
                t.forbid(key, f"applies only to hydro = {allowed}, not {json.dumps(hydro)}")
        given = {key: t.get_float(key, 0.0) for key in own if key in t.data}
        model = t.library(lambda: model.replace(**given), own)
        parameters = tuple((k, float(v)) for k, v in model.parameters().items())
        samples = t.get_int("samples", cls.samples)
        if samples > MAX_SAMPLES:
            raise t.error(
                "samples",
                f"must be at most {MAX_SAMPLES} (one period's time series is held in memory); a "
                "smooth stroke of K modes converges with far fewer than 64 K",
            )
        return cls(hydro, samples, parameters)

    def model(self, name: str | None = None) -> hydro_models.Model:
        """The :class:`vswim.hydro.Model` of ``hydro`` (or of the model named ``name``, as a
        sweep's model axis gives it) with the parameters of this section that it has."""
        model = hydro_models.get(self.hydro if name is None else name)
        own = {k: v for k, v in self.parameters if k in model.parameter_names()}
        return model.replace(**own) if own else model

    def label(self) -> str:
        """The model and its parameters in words, for summaries (``wall, height 0.5 L``)."""
        return ", ".join([self.hydro, *(f"{k} {v:.4g} L" for k, v in self.parameters)])

    def to_dict(self) -> dict[str, Any]:
        """The section as a TOML-able dict."""
        return {"hydro": self.hydro, "samples": self.samples, **dict(self.parameters)}


@dataclasses.dataclass(frozen=True)
class OutputConfig:
    """``[output]``: where results go.

    Attributes:
        dir: output directory, relative to the working directory.
        figures: whether to write the PNG figures.
    """

    dir: str = "results"
    figures: bool = True

    KEYS: ClassVar[tuple[str, ...]] = ("dir", "figures")

    @classmethod
    def from_table(cls, t: Table) -> OutputConfig:
        """Read ``[output]``."""
        t.check_keys(cls.KEYS)
        directory = t.get_str("dir", cls.dir)
        if any(ord(c) < 32 or ord(c) == 127 for c in directory):
            raise t.error("dir", "must not contain control characters (such as \\n or \\u0000)")
        for part in Path(directory).parts:
            if len(part.encode("utf-8", "surrogatepass")) > _NAME_MAX:
                raise t.error(
                    "dir", f"each folder name must be at most {_NAME_MAX} bytes long, one is longer"
                )
        return cls(directory, t.get_bool("figures", cls.figures))

    def to_dict(self) -> dict[str, Any]:
        """The section as a TOML-able dict."""
        return {"dir": self.dir, "figures": self.figures}


def _bounds(t: Table, key: str, default: tuple[float, float]) -> tuple[float, float]:
    """A box ``[low, high]`` (two finite numbers; ``low < high`` is checked by the Problem)."""
    if key not in t.data:
        return default
    values = t.get_floats(key)
    if len(values) != 2:
        raise t.error(key, f"must be [low, high], two numbers, got {len(values)}")
    return values[0], values[1]


def _objective_options(t: Table, kind: str) -> tuple[tuple[str, Any], ...]:
    """The keys of ``[objective]`` that belong to the objective ``kind`` (its
    :attr:`~vswim.objectives.kinds.Objective.options`), checked by the objective itself, with
    defaults filled in; the other objectives' keys are refused."""
    objective = kinds.get(kind)
    own = {o.name: o for o in objective.options}
    for key in kinds.option_names():
        if key not in own:
            owners = [n for n in OBJECTIVES if key in {o.name for o in kinds.get(n).options}]
            where = " or ".join(json.dumps(n) for n in owners)
            t.forbid(key, f"applies only to kind = {where}, not {json.dumps(kind)}")
    for name, option in own.items():
        if option.default is None and name not in t.data:
            raise t.error(name, f"required for kind = {json.dumps(kind)}: {option.description}")
    given = {name: t.data[name] for name in own if name in t.data}
    return tuple(t.library(lambda: objective.settle(given), tuple(own)).items())


@dataclasses.dataclass(frozen=True)
class ObjectiveConfig:
    """``[objective]``: what ``vswim run`` optimises, over which stroke family, under which
    budget (docs/model.md §4; :class:`vswim.objectives.Problem` has the reasons).

    Attributes:
        kind: ``"drift"`` (maximise ``V``), ``"reverse"`` (minimise ``V``), ``"efficiency"``
            (maximise Lighthill's ``E = 3 V^2 / P``), ``"efficiency_pull"`` (maximise
            ``E_pull = D V^2 / P``, ``D`` the drag of the rigid robot pulled in its mean shape,
            :func:`vswim.dynamics.pull_drag`), or, for a robot that turns (lab-frame
            motion per period, docs/model.md §8), ``"rotation"`` (largest rotation per period
            in the direction ``sign``), ``"pose"`` (closest to ``target`` after ``periods``
            periods) or ``"circle"`` (fastest along a circle of ``radius``).
        stroke: ``"fixed"`` (the ``[stroke]`` initial stroke; only the geometry is free),
            ``"phase"`` (the paper's ``l~ = cos(tau)``, ``phi~ = cos(tau - theta)``, ``theta``
            free), ``"harmonic"`` (also the amplitude split free at coefficient norm
            ``amplitude``) or ``"fourier"`` (all ``4 K`` coefficients free, ``K`` =
            ``[stroke] modes``).
        budget: ``"amplitude"`` or ``"power"`` (``"fourier"`` only; ``None`` otherwise).
        amplitude: L2 norm ``A = sqrt(sum C^2 + S^2)`` of all coefficients (``"harmonic"``, or
            ``"fourier"`` with ``budget = "amplitude"``; ``None`` otherwise). Default: that of
            the ``[stroke]`` initial stroke (``sqrt(2)`` for the paper's harmonic stroke).
        power: mean power ``P0`` in ``6 pi eta R_char L^2 omega^2`` (``"fourier"`` with
            ``budget = "power"``; ``None`` otherwise). Default: the initial stroke's.
        geometry: the V-robot parameters optimised with the stroke, from ``("Phi", "rho")``.
        Phi_bounds: box for ``Phi`` in radians when optimised (default ``[pi/6, 5 pi/6]``, the
            paper's "secure" domain); ``None`` when ``Phi`` is not optimised.
        rho_bounds: box for ``rho`` when optimised (default ``[0.01, 100]``); ``None``
            otherwise.
        min_clearance: gap between sphere surfaces, in ``L``, in ``[0, 1)``, below which the
            loss gains the barrier of :attr:`vswim.objectives.Problem.min_clearance` (default
            0: none; overlap is always refused).
        options: ``(key, value)`` of the kind's own keys, defaults filled in
            (:attr:`vswim.objectives.kinds.Objective.options`): ``sign`` (rotation: 1
            counter-clockwise, the default, or -1 clockwise), ``target`` (pose, required:
            ``[x, y, alpha]`` in ``L``, ``L``, rad), ``periods`` (pose: an integer >= 1,
            default 1), ``radius`` (circle, required: ``R > 0`` in ``L``); each is refused for
            the kinds it does not apply to.
    """

    kind: str = "drift"
    stroke: str = "phase"
    budget: str | None = None
    amplitude: float | None = None
    power: float | None = None
    geometry: tuple[str, ...] = ()
    Phi_bounds: tuple[float, float] | None = None
    rho_bounds: tuple[float, float] | None = None
    min_clearance: float = 0.0
    options: tuple[tuple[str, Any], ...] = ()

    KEYS: ClassVar[tuple[str, ...]] = (
        "kind", "stroke", "budget", "amplitude", "power", "geometry", "Phi_bounds", "rho_bounds",
        "min_clearance", *kinds.option_names(),
    )  # fmt: skip
    PHI_BOUNDS: ClassVar[tuple[float, float]] = (math.pi / 6, 5 * math.pi / 6)
    RHO_BOUNDS: ClassVar[tuple[float, float]] = (0.01, 100.0)

    @classmethod
    def from_table(cls, t: Table) -> ObjectiveConfig:
        """Read ``[objective]``; combinations and ranges are checked by
        :class:`vswim.objectives.Problem` during validation (defaults of ``amplitude`` and
        ``power`` need the other sections and are filled in there)."""
        t.check_keys(cls.KEYS)
        kind = t.get_str("kind", cls.kind, OBJECTIVES)
        options = _objective_options(t, kind)
        stroke = t.get_str("stroke", cls.stroke, STROKES)
        if stroke == "fourier":
            if "budget" not in t.data:
                raise t.error(
                    "budget",
                    'required when stroke = "fourier": "power" (a mean-power budget, for any '
                    'kind) or "amplitude" (an L2 bound on the coefficients, efficiencies only)',
                )
            budget: str | None = t.get_str("budget", "power", BUDGETS)
        else:
            t.forbid("budget", 'applies only to stroke = "fourier"')
            budget = None
        uses_amplitude = stroke == "harmonic" or budget == "amplitude"
        if not uses_amplitude:
            t.forbid(
                "amplitude",
                'applies only to stroke = "harmonic", or "fourier" with budget = "amplitude" '
                '(the "phase" stroke has unit amplitudes)',
            )
        if budget != "power":
            t.forbid("power", 'applies only to stroke = "fourier" with budget = "power"')
        amplitude = t.get_float("amplitude", 0.0) if "amplitude" in t.data else None
        power = t.get_float("power", 0.0) if "power" in t.data else None
        geometry = t.get_strings("geometry", GEOMETRY) if "geometry" in t.data else ()
        if len(set(geometry)) != len(geometry):
            raise t.error(
                "geometry", 'lists a parameter twice; each of "Phi", "rho" must appear at most once'
            )
        bounds: dict[str, tuple[float, float] | None] = {}
        for name, default in (("Phi", cls.PHI_BOUNDS), ("rho", cls.RHO_BOUNDS)):
            key = f"{name}_bounds"
            if name in geometry:
                bounds[key] = _bounds(t, key, default)
            else:
                t.forbid(key, f'applies only when geometry includes "{name}"')
                bounds[key] = None
        min_clearance = t.get_float("min_clearance", cls.min_clearance)
        return cls(kind, stroke, budget, amplitude, power, geometry, **bounds,
                   min_clearance=min_clearance, options=options)  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The keys that apply to this problem, as a TOML-able dict."""
        out: dict[str, Any] = {"kind": self.kind}
        out |= {key: list(v) if isinstance(v, tuple) else v for key, v in self.options}
        out["stroke"] = self.stroke
        for key in ("budget", "amplitude", "power"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        out["geometry"] = list(self.geometry)
        for key in ("Phi_bounds", "rho_bounds"):
            if getattr(self, key) is not None:
                out[key] = list(getattr(self, key))
        out["min_clearance"] = self.min_clearance
        return out


@dataclasses.dataclass(frozen=True)
class OptimiserConfig:
    """``[optimiser]``: how ``vswim run`` optimises (:class:`vswim.optimise.Optimiser`).

    Attributes:
        name: ``"lbfgs"`` (optax L-BFGS with a zoom line search), ``"adam"``, or ``"lbfgsb"``
            (SciPy's L-BFGS-B driven from the host around one compiled value-and-gradient:
            the quickest from cold; ``vswim run`` only, no ``--resume``;
            :mod:`vswim.optimise.lbfgsb`).
        learning_rate: Adam's step size (``"adam"`` only; default 0.05).
        memory: L-BFGS history size (``"lbfgs"`` and ``"lbfgsb"``; default 10).
        steps: the most updates per start.
        tolerance: a start stops when the gradient norm of the scaled objective (order one:
            ``V / (eps^2 delta)`` or ``E / (eps^2 delta^2)``) is at most this.
        rtol: ... or when the scaled objective changed by at most ``rtol`` relative over each
            of the last ``patience`` steps.
        patience: see ``rtol``.
        starts: number of starting points optimised at once: the configured initial stroke,
            then ``starts - 1`` random ones (seed ``[stroke] seed``).
    """

    name: str = "lbfgs"
    learning_rate: float | None = None
    memory: int | None = 10
    steps: int = 200
    tolerance: float = 1e-9
    rtol: float = 1e-13
    patience: int = 5
    starts: int = 1

    KEYS: ClassVar[tuple[str, ...]] = (
        "name", "learning_rate", "memory", "steps", "tolerance", "rtol", "patience", "starts",
    )  # fmt: skip
    #: Optimiser field -> config key, for translating the library's messages.
    _FIELDS: ClassVar[dict[str, str]] = {
        "name": "name", "learning_rate": "learning_rate", "memory": "memory", "steps": "steps",
        "gtol": "tolerance", "rtol": "rtol", "patience": "patience",
    }  # fmt: skip

    @classmethod
    def from_table(cls, t: Table) -> OptimiserConfig:
        """Read ``[optimiser]``; ranges are those of :class:`vswim.optimise.Optimiser`."""
        t.check_keys(cls.KEYS)
        name = t.get_str("name", cls.name, OPTIMISERS)
        if name == "adam":
            t.forbid("memory", 'applies only to name = "lbfgs" or "lbfgsb"')
            learning_rate, memory = t.get_float("learning_rate", 0.05), None
        else:
            t.forbid("learning_rate", 'applies only to name = "adam" (L-BFGS uses a line search)')
            learning_rate, memory = None, t.get_int("memory", 10)
        cfg = cls(
            name,
            learning_rate,
            memory,
            t.get_int("steps", cls.steps),
            t.get_float("tolerance", cls.tolerance),
            t.get_float("rtol", cls.rtol),
            t.get_int("patience", cls.patience),
            t.get_int("starts", cls.starts),
        )
        try:
            cfg.optimiser()
        except ValueError as err:
            # "optimiser <field> must ...": name the config key, drop the prefix.
            message = one_line(str(err))
            field = getattr(err, "parameter", None)
            key = cls._FIELDS.get(field) if field is not None else None
            reason = message.removeprefix(f"optimiser {field} ") if key else message
            raise t.error(key, re.sub(r", got [^;]*$", "", reason)) from err
        if cfg.starts < 1:
            raise t.error("starts", "must be an integer >= 1")
        if cfg.memory is not None and cfg.memory > MAX_MEMORY:
            raise t.error("memory", f"must be at most {MAX_MEMORY} (L-BFGS history size)")
        return cfg

    def optimiser(self) -> Optimiser:
        """The :class:`vswim.optimise.Optimiser` these settings describe."""
        extra: dict[str, Any] = {}
        if self.learning_rate is not None:
            extra["learning_rate"] = self.learning_rate
        if self.memory is not None:
            extra["memory"] = self.memory
        return Optimiser(
            name=self.name,
            steps=self.steps,
            gtol=self.tolerance,
            rtol=self.rtol,
            patience=self.patience,
            **extra,
        )

    def to_dict(self) -> dict[str, Any]:
        """The keys that apply to this optimiser, as a TOML-able dict."""
        return {k: getattr(self, k) for k in self.KEYS if getattr(self, k) is not None}


@dataclasses.dataclass(frozen=True)
class ExpectConfig:
    """``[expect]``: reference values a ``vswim run`` must meet (published targets, not our own
    output). Each given key is ``[value, atol]``; ``None`` where not given.

    Attributes:
        Phi, rho: the optimised (or configured) geometry: ``|got - value| <= atol``.
        theta: the optimised phase lag of mode 1, radians (``"phase"``, ``"harmonic"``).
        scaled_value: the objective in natural units, ``V / (eps^2 delta)`` (drift, reverse)
            or ``E / (eps^2 delta^2)`` (efficiency; ``E_pull / (eps^2 delta^2)``,
            efficiency_pull).
        analytic_relative: ``|value / analytic - 1| <= atol`` against the small-amplitude
            reference :func:`vswim.objectives.asymptotic_reference`; the first entry is unused
            and must be 0.
    """

    Phi: tuple[float, float] | None = None
    rho: tuple[float, float] | None = None
    theta: tuple[float, float] | None = None
    scaled_value: tuple[float, float] | None = None
    analytic_relative: tuple[float, float] | None = None

    KEYS: ClassVar[tuple[str, ...]] = ("Phi", "rho", "theta", "scaled_value", "analytic_relative")

    @classmethod
    def from_table(cls, t: Table) -> ExpectConfig:
        """Read ``[expect]``; which keys apply to the problem is checked during validation."""
        t.check_keys(cls.KEYS)
        found: dict[str, tuple[float, float]] = {}
        for key in cls.KEYS:
            if key not in t.data:
                continue
            values = t.get_floats(key)
            if len(values) != 2:
                raise t.error(key, "must be [value, atol], two numbers")
            if values[1] < 0:
                raise t.error(key, "the tolerance atol (second entry) must be >= 0")
            if key == "analytic_relative" and values[0] != 0:
                raise t.error(
                    key,
                    "the first entry is unused and must be 0; the check is "
                    "|value / analytic - 1| <= atol (second entry)",
                )
            found[key] = (values[0], values[1])
        return cls(**found)

    def items(self) -> list[tuple[str, float, float]]:
        """``(key, value, atol)`` of every given key, in :attr:`KEYS` order."""
        given = ((k, getattr(self, k)) for k in self.KEYS)
        return [(k, pair[0], pair[1]) for k, pair in given if pair is not None]

    def to_dict(self) -> dict[str, Any]:
        """The given keys, as a TOML-able dict."""
        return {k: [v, a] for k, v, a in self.items()}


@dataclasses.dataclass(frozen=True)
class Config:
    """A validated config file: one attribute per section (see :data:`SECTIONS`).

    ``source`` is the file it came from (for messages); it takes no part in comparisons.
    """

    robot: RobotConfig = RobotConfig()
    stroke: StrokeConfig = StrokeConfig()
    model: ModelConfig = ModelConfig()
    objective: ObjectiveConfig = ObjectiveConfig()
    optimiser: OptimiserConfig = OptimiserConfig()
    expect: ExpectConfig = ExpectConfig()
    output: OutputConfig = OutputConfig()
    source: str = dataclasses.field(default="<config>", compare=False)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Every section with its defaults filled in, as a dict that TOML (and JSON) can hold.

        ``parse_config(cfg.to_dict())`` gives back an equal config.
        """
        return {name: getattr(self, name).to_dict() for name in SECTIONS}


#: Section name -> dataclass; the attribute of :class:`Config` has the same name.
SECTIONS: dict[str, Any] = {
    "robot": RobotConfig,
    "stroke": StrokeConfig,
    "model": ModelConfig,
    "objective": ObjectiveConfig,
    "optimiser": OptimiserConfig,
    "expect": ExpectConfig,
    "output": OutputConfig,
}
