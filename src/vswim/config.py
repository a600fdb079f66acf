"""Strict TOML configuration files for the ``vswim`` command line.

A config file is read with the standard library's :mod:`tomllib` into frozen dataclasses. Every
key is optional and has the default below; anything else is an error. Sections and keys:

``[robot]``
    ``kind``: ``"v"`` (the seed paper's V-robot) or ``"linear"`` (Najafi & Golestanian's
    three-sphere robot). ``Phi``: mean half-angle between the arms in radians (V only, default
    ``pi/2``). ``rho``: radius ratio ``R1 / R0`` (V only, default ``(sqrt(57) - 7)/2``, the
    ratio of maximal drift, :data:`vswim.analytic.RHO_MAX_DRIFT`). ``delta``: sphere size
    ``3 R_char / (2 L)`` (default ``0.01``). ``radii``: three positive sphere radii in any unit,
    normalised to mean 1 (linear only, default ``[1, 1, 1]``).
``[stroke]``
    ``eps``: stroke amplitude (units of ``L`` for lengths, radians for angles; default 0.05).
    ``modes``: number ``K >= 1`` of Fourier modes (default 1). ``initial``: how the
    coefficients are set, one of

    * ``"harmonic"`` (default): the paper's stroke ``q~_1 = cos(tau + theta1)``,
      ``q~_2 = cos(tau + theta1 - theta)`` in mode 1 (``theta`` default ``pi/2``, ``theta1``
      default 0), zeros in modes ``2..K``;
    * ``"random"``: ``z = numpy.random.default_rng(seed).standard_normal((2, 2, K))``,
      ``cos = z[0]``, ``sin = z[1]``, then each row ``i`` (shape coordinate) is divided by its
      root mean square over a period, ``sqrt((1/2) sum_k (cos[i,k]^2 + sin[i,k]^2))``, so that
      ``<q~_i^2> = 1``. Note that the harmonic stroke's rows have RMS ``1/sqrt(2)``;
    * ``"coefficients"``: ``cos`` and ``sin`` given as 2 x K arrays (row 0: first shape
      coordinate, ``l`` or ``l1``; row 1: second, ``phi`` or ``l2``; column ``k-1``: mode ``k``).

    ``seed`` (default 0, in ``[0, 2^63)``): seed of the random initial stroke and of the random
    starting points ``1..`` of ``vswim run`` (``jax.random.key(seed)``).
``[model]``
    ``hydro``: hydrodynamic model, one of :data:`vswim.MODELS` (default ``"rpy"``, the physical
    one). ``samples``: uniform phases per period (default 256).
``[objective]`` (used by ``vswim run``; see :class:`ObjectiveConfig`, DESIGN.md §4)
    ``kind``: ``"drift"`` (default), ``"reverse"`` or ``"efficiency"``. ``stroke``:
    ``"phase"`` (default; the paper's unit-amplitude harmonic stroke, ``theta`` free),
    ``"harmonic"`` (also the amplitude split free), ``"fourier"`` (all ``4 K`` coefficients,
    ``K`` = ``[stroke] modes``) or ``"fixed"`` (the initial stroke; geometry only).
    ``budget``: ``"power"`` or ``"amplitude"`` (required for ``"fourier"`` only; an amplitude
    budget is refused for drift, where it is ill posed). ``amplitude``: coefficient norm ``A``
    (``"harmonic"``, or ``"fourier"`` with the amplitude budget; default: the initial
    stroke's). ``power``: mean power ``P0`` (the power budget; default: the initial stroke's).
    ``geometry``: array from ``"Phi"``, ``"rho"`` (default ``[]``); ``Phi_bounds`` (default
    ``[pi/6, 5 pi/6]``) and ``rho_bounds`` (default ``[0.01, 100]``) where they apply.
``[optimiser]`` (see :class:`OptimiserConfig`)
    ``name``: ``"lbfgs"`` (default) or ``"adam"``; ``learning_rate`` (Adam only, default
    0.05); ``memory`` (L-BFGS only, default 10); ``steps`` (default 200); ``tolerance`` on the
    gradient norm of the scaled objective (default ``1e-9``); ``rtol`` (default ``1e-13``) and
    ``patience`` (default 5) on its relative change; ``starts`` (default 1).
``[expect]`` (optional, see :class:`ExpectConfig`)
    Reference values ``[value, atol]`` that a run is checked against: ``Phi``, ``rho``,
    ``theta``, ``scaled_value``, and ``analytic_relative = [0, atol]``.
``[output]``
    ``dir``: directory for the results, relative to the working directory (default
    ``"results"``). ``figures``: whether to draw the PNG figures (default ``true``).

Rules: an unknown section or key is an error (with the closest valid name suggested); booleans
are not numbers; an integer is accepted where a float is expected but not the reverse; numbers
must be finite. Ranges of physical parameters are those of the library's own constructors and of
:func:`vswim.simulate`, which are run during validation, so that no range is re-typed here; the
configured stroke is simulated once with the configured number of samples to check that no
sphere overlaps another and no arm length reaches zero; the optimisation problem is built with
:class:`vswim.objectives.Problem`, which refuses ill-posed combinations. Defaults that depend on
other sections (``[objective] amplitude`` and ``power``) are filled in, so that the echoed config
(:meth:`Config.to_dict`) states them. Every failure raises :class:`ConfigError` with one line
naming the file, section, key and what is allowed.

Limits that keep a run within memory and float64: ``samples <= MAX_SAMPLES`` (``2^20``),
``modes <= MAX_MODES`` (2048), ``samples * modes <= MAX_SAMPLE_MODES`` (``2^24``),
``starts * samples <= MAX_START_SAMPLES`` (``2^21``),
``memory <= MAX_MEMORY`` (1000); each stroke simulated (the initial one, and the starting stroke
of a given ``amplitude`` or ``power`` budget, or of the unit-amplitude ``"phase"`` stroke) must
satisfy ``eps max |q~| delta >= MIN_RESOLVED`` (``1e-10``), since its drift is that fraction of
the velocities it averages; the drag radii must be finite and positive in float64; the model
must dissipate at the configured geometry (:class:`vswim.ModelBreakdownError`: the ``paper``
model's first-order resistance is not positive definite there); ``[output] dir`` holds no
control characters nor a name over 255 bytes.

To add a section: write a frozen dataclass with ``KEYS``, ``from_table`` and ``to_dict`` like
those below, add it as a field of :class:`Config` and to :data:`SECTIONS`, and put checks that
involve other sections in :func:`_validate`.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import re
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np

from vswim.analytic import RHO_MAX_DRIFT
from vswim.dynamics import ModelBreakdownError, StrokeInfeasibleError, SwimResult, simulate
from vswim.geometry import LinearRobot, VRobot
from vswim.hydrodynamics import MODELS, check_model
from vswim.objectives import (
    BUDGETS,
    GEOMETRY,
    OBJECTIVES,
    STROKES,
    Problem,
    asymptotic_reference,
    coefficient_norm,
    decode,
    initial_parameters,
)
from vswim.optimise import OPTIMISERS, Optimiser
from vswim.stroke import FourierStroke, harmonic_stroke

__all__ = [
    "SECTIONS",
    "Config",
    "ConfigError",
    "ExpectConfig",
    "ModelConfig",
    "ObjectiveConfig",
    "OptimiserConfig",
    "OutputConfig",
    "RobotConfig",
    "StrokeConfig",
    "build_optimiser",
    "build_problem",
    "build_robot",
    "build_stroke",
    "load_config",
    "parse_config",
    "read_toml",
]

T = TypeVar("T")

ROBOT_KINDS: tuple[str, ...] = ("v", "linear")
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


class ConfigError(ValueError):
    """A config file cannot be read or is invalid. The message is one line: file, section, key."""


# --------------------------------------------------------------------------------------------
# Reading typed values from one TOML table
# --------------------------------------------------------------------------------------------


def _quote(text: str) -> str:
    """``text`` as a TOML basic string, with every non-printable character escaped."""
    return "".join(
        c if c.isprintable() else f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"
        for c in json.dumps(text, ensure_ascii=False)
    )


def _toml(value: Any, limit: int = 60) -> str:
    """``value`` written as TOML would write it, shortened to about ``limit`` characters."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = _quote(value)
    elif isinstance(value, float) and math.isnan(value):
        text = "nan"
    elif isinstance(value, float) and math.isinf(value):
        text = "inf" if value > 0 else "-inf"
    elif isinstance(value, list):
        text = "[" + ", ".join(_toml(v, limit) for v in value) + "]"
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{_name(k)} = {_toml(v, limit)}" for k, v in value.items()) + "}"
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _describe(value: Any) -> str:
    """What kind of TOML value ``value`` is, for error messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return f"a {type(value).__name__}"


def _closest(name: str, valid: tuple[str, ...]) -> str | None:
    """The valid name closest to ``name`` (case-insensitive), or ``None`` if none is close."""
    lower = {v.lower(): v for v in valid}
    if name.lower() in lower:
        return lower[name.lower()]
    match = difflib.get_close_matches(name.lower(), list(lower), n=1, cutoff=0.6)
    return lower[match[0]] if match else None


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _name(key: str, limit: int = 40) -> str:
    """A key or section name as TOML writes it (bare if it can be, else quoted), shortened to
    about ``limit`` characters."""
    text = key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _quote(key)
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclasses.dataclass(frozen=True)
class _Table:
    """One section of a config file, with typed getters that raise :class:`ConfigError`."""

    source: str
    section: str
    data: Mapping[str, Any]

    def error(self, key: str | None, reason: str) -> ConfigError:
        """A one-line error about ``key`` (or the whole section when ``key`` is ``None``)."""
        where = f"{self.source}: [{_name(self.section)}]"
        if key is None:
            return ConfigError(_one_line(f"{where}: {reason}"))
        if key in self.data:
            value = _toml(self.data[key])
            return ConfigError(_one_line(f"{where} {_name(key)} = {value}: {reason}"))
        return ConfigError(_one_line(f"{where} {_name(key)}: {reason}"))

    def check_keys(self, valid: tuple[str, ...]) -> None:
        """Reject keys not in ``valid``, suggesting the closest valid one."""
        for key in self.data:
            if key not in valid:
                match = _closest(key, valid)
                hint = f"did you mean {match!r}? " if match else ""
                raise self.error(key, f"unknown key; {hint}valid keys: {', '.join(valid)}")

    def forbid(self, key: str, reason: str) -> None:
        """Reject ``key`` if present (a key that does not apply to the chosen variant)."""
        if key in self.data:
            raise self.error(key, reason)

    def get_float(self, key: str, default: float) -> float:
        """A finite real number; an integer is accepted and converted."""
        if key not in self.data:
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"must be a number, got {_describe(value)}")
        if not math.isfinite(value):
            raise self.error(key, "must be a finite number")
        return float(value)

    def get_int(self, key: str, default: int) -> int:
        """An integer (a float such as ``256.0`` is refused: write ``256``)."""
        if key not in self.data:
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {_describe(value)}")
        return value

    def get_bool(self, key: str, default: bool) -> bool:
        """``true`` or ``false``."""
        if key not in self.data:
            return default
        value = self.data[key]
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {_describe(value)}")
        return value

    def get_str(self, key: str, default: str, choices: tuple[str, ...] | None = None) -> str:
        """A non-empty string, one of ``choices`` if given."""
        if key not in self.data:
            return default
        value = self.data[key]
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {_describe(value)}")
        if choices is not None and value not in choices:
            match = _closest(value, choices)
            hint = f"; did you mean {json.dumps(match)}?" if match else ""
            allowed = ", ".join(json.dumps(c) for c in choices)
            raise self.error(key, f"must be one of {allowed}{hint}")
        if not value:
            raise self.error(key, "must not be empty")
        return value

    def get_strings(self, key: str, choices: tuple[str, ...]) -> tuple[str, ...]:
        """A flat array of strings, each one of ``choices``."""
        value = self.data[key]
        allowed = ", ".join(json.dumps(c) for c in choices)
        if not isinstance(value, list):
            raise self.error(key, f"must be an array of strings from {allowed}")
        for item in value:
            if not isinstance(item, str):
                raise self.error(key, f"must be an array of strings, found {_describe(item)}")
            if item not in choices:
                match = _closest(item, choices)
                hint = f"; did you mean {json.dumps(match)}?" if match else ""
                raise self.error(key, f"{json.dumps(item)} is not one of {allowed}{hint}")
        return tuple(value)

    def get_floats(self, key: str) -> tuple[float, ...]:
        """A flat array of finite real numbers."""
        value = self.data[key]
        if not isinstance(value, list):
            raise self.error(key, f"must be an array of numbers, got {_describe(value)}")
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                raise self.error(key, f"must be an array of numbers, found {_describe(item)}")
            if not math.isfinite(item):
                raise self.error(key, "must contain only finite numbers")
        return tuple(float(v) for v in value)

    def get_matrix(self, key: str) -> tuple[tuple[float, ...], ...]:
        """A nested array (rows of equal length) of finite real numbers."""
        value = self.data[key]
        shape_hint = "an array of rows, e.g. [[1.0, 0.0], [0.0, 0.5]]"
        if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
            raise self.error(key, f"must be {shape_hint}")
        rows = []
        for row in value:
            for item in row:
                if isinstance(item, bool) or not isinstance(item, (int, float)):
                    raise self.error(key, f"must contain only numbers, found {_describe(item)}")
                if not math.isfinite(item):
                    raise self.error(key, "must contain only finite numbers")
            rows.append(tuple(float(v) for v in row))
        if len({len(r) for r in rows}) > 1:
            raise self.error(key, "rows must all have the same length (K, the number of modes)")
        return tuple(rows)

    def library(
        self, build: Callable[[], T], keys: tuple[str, ...], fallback: str | None = None
    ) -> T:
        """Run a library constructor or check, turning its ``ValueError``/``TypeError`` into
        a :class:`ConfigError` about the key its message names (or ``fallback``)."""
        try:
            return build()
        except (TypeError, ValueError) as err:
            raise self.translate(err, keys, fallback) from err

    def translate(self, err: Exception, keys: tuple[str, ...], fallback: str | None) -> ConfigError:
        """Re-word a library message ``"<name> must ..., got <value>"`` for ``[section] key``."""
        message = _one_line(str(err))
        head, _, rest = message.partition(" ")
        quoted = [q for q in re.findall(r"'(\w+)'", message) if q in keys]
        if head in keys and rest:
            key, reason = head, rest
        elif quoted:
            key, reason = quoted[0], message
        else:
            key, reason = fallback, message
        if key is not None and key in self.data:
            # The value is already printed in front of the reason.
            reason = re.sub(r", got [^;]*$", "", reason)
        return self.error(key, reason)


# --------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: which robot, and its dimensionless geometry (DESIGN.md §1).

    Attributes:
        kind: ``"v"`` or ``"linear"``.
        Phi: mean half-angle ``Phi`` between the arms, radians (V-robot; ``None`` otherwise).
        rho: radius ratio ``R1 / R0`` (V-robot; ``None`` otherwise).
        delta: ``3 R_char / (2 L)``, sphere size relative to the mean arm length ``L``.
        radii: the three sphere radii, any unit (linear robot; ``None`` otherwise).
    """

    kind: str = "v"
    Phi: float | None = math.pi / 2
    rho: float | None = float(RHO_MAX_DRIFT)
    delta: float = 0.01
    radii: tuple[float, ...] | None = None

    KEYS: ClassVar[tuple[str, ...]] = ("kind", "Phi", "rho", "delta", "radii")

    @classmethod
    def from_table(cls, t: _Table) -> RobotConfig:
        """Read and check ``[robot]``; ranges come from :class:`~vswim.VRobot` and
        :class:`~vswim.LinearRobot`."""
        t.check_keys(cls.KEYS)
        kind = t.get_str("kind", cls.kind, ROBOT_KINDS)
        delta = t.get_float("delta", cls.delta)
        if kind == "v":
            t.forbid("radii", 'applies only to kind = "linear"; the V-robot takes Phi and rho')
            cfg = cls(
                kind,
                t.get_float("Phi", math.pi / 2),
                t.get_float("rho", float(RHO_MAX_DRIFT)),
                delta,
            )
        else:
            for key in ("Phi", "rho"):
                t.forbid(key, 'applies only to kind = "v"; the linear robot takes radii')
            radii = t.get_floats("radii") if "radii" in t.data else (1.0, 1.0, 1.0)
            cfg = cls(kind, None, None, delta, radii)
        # the constructor refuses drag radii that float64 cannot hold, naming rho or radii
        t.library(lambda: _robot_from(cfg), cls.KEYS)
        return cfg

    def to_dict(self) -> dict[str, Any]:
        """The keys that apply to this kind, as a TOML-able dict."""
        if self.kind == "v":
            return {"kind": self.kind, "Phi": self.Phi, "rho": self.rho, "delta": self.delta}
        return {"kind": self.kind, "delta": self.delta, "radii": list(self.radii or ())}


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
    def from_table(cls, t: _Table) -> StrokeConfig:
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

    def coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """The Fourier coefficients ``(C, S)``, each of shape ``(2, K)`` (dimensionless)."""
        k = self.modes
        if self.initial == "coefficients":
            return np.array(self.cos, dtype=float), np.array(self.sin, dtype=float)
        if self.initial == "harmonic":
            first = harmonic_stroke(self.theta, self.theta1)
            cos, sin = np.zeros((2, k)), np.zeros((2, k))
            cos[:, 0], sin[:, 0] = np.asarray(first.cos)[:, 0], np.asarray(first.sin)[:, 0]
            return cos, sin
        z = np.random.default_rng(self.seed).standard_normal((2, 2, k))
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


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """``[model]``: hydrodynamic model and period discretisation.

    Attributes:
        hydro: one of :data:`vswim.MODELS`.
        samples: number of uniform phases per period.
    """

    hydro: str = "rpy"
    samples: int = 256

    KEYS: ClassVar[tuple[str, ...]] = ("hydro", "samples")

    @classmethod
    def from_table(cls, t: _Table) -> ModelConfig:
        """Read ``[model]``; ``hydro`` is checked against :data:`vswim.MODELS` here and
        ``samples`` by :func:`vswim.simulate` during validation."""
        t.check_keys(cls.KEYS)
        hydro = t.get_str("hydro", cls.hydro)
        try:
            check_model(hydro)
        except ValueError as err:
            match = _closest(hydro, MODELS)
            hint = f"; did you mean {json.dumps(match)}?" if match else ""
            raise ConfigError(f"{t.translate(err, ('hydro',), 'hydro')}{hint}") from err
        samples = t.get_int("samples", cls.samples)
        if samples > MAX_SAMPLES:
            raise t.error(
                "samples",
                f"must be at most {MAX_SAMPLES} (one period's time series is held in memory); a "
                "smooth stroke of K modes converges with far fewer than 64 K",
            )
        return cls(hydro, samples)

    def to_dict(self) -> dict[str, Any]:
        """The section as a TOML-able dict."""
        return {"hydro": self.hydro, "samples": self.samples}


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
    def from_table(cls, t: _Table) -> OutputConfig:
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


def _bounds(t: _Table, key: str, default: tuple[float, float]) -> tuple[float, float]:
    """A box ``[low, high]`` (two finite numbers; ``low < high`` is checked by the Problem)."""
    if key not in t.data:
        return default
    values = t.get_floats(key)
    if len(values) != 2:
        raise t.error(key, f"must be [low, high], two numbers, got {len(values)}")
    return values[0], values[1]


@dataclasses.dataclass(frozen=True)
class ObjectiveConfig:
    """``[objective]``: what ``vswim run`` optimises, over which stroke family, under which
    budget (DESIGN.md §4; :class:`vswim.objectives.Problem` has the reasons).

    Attributes:
        kind: ``"drift"`` (maximise ``V``), ``"reverse"`` (minimise ``V``) or ``"efficiency"``
            (maximise Lighthill's ``E = 3 V^2 / P``).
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

    KEYS: ClassVar[tuple[str, ...]] = (
        "kind", "stroke", "budget", "amplitude", "power", "geometry", "Phi_bounds", "rho_bounds",
        "min_clearance",
    )  # fmt: skip
    PHI_BOUNDS: ClassVar[tuple[float, float]] = (math.pi / 6, 5 * math.pi / 6)
    RHO_BOUNDS: ClassVar[tuple[float, float]] = (0.01, 100.0)

    @classmethod
    def from_table(cls, t: _Table) -> ObjectiveConfig:
        """Read ``[objective]``; combinations and ranges are checked by
        :class:`vswim.objectives.Problem` in :func:`_validate` (defaults of ``amplitude`` and
        ``power`` need the other sections and are filled in there)."""
        t.check_keys(cls.KEYS)
        kind = t.get_str("kind", cls.kind, OBJECTIVES)
        stroke = t.get_str("stroke", cls.stroke, STROKES)
        if stroke == "fourier":
            if "budget" not in t.data:
                raise t.error(
                    "budget",
                    'required when stroke = "fourier": "power" (a mean-power budget, for any '
                    'kind) or "amplitude" (an L2 bound on the coefficients, efficiency only)',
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
                   min_clearance=min_clearance)  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The keys that apply to this problem, as a TOML-able dict."""
        out: dict[str, Any] = {"kind": self.kind, "stroke": self.stroke}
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
        name: ``"lbfgs"`` (optax L-BFGS with a zoom line search) or ``"adam"``.
        learning_rate: Adam's step size (``"adam"`` only; default 0.05).
        memory: L-BFGS history size (``"lbfgs"`` only; default 10).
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
    def from_table(cls, t: _Table) -> OptimiserConfig:
        """Read ``[optimiser]``; ranges are those of :class:`vswim.optimise.Optimiser`."""
        t.check_keys(cls.KEYS)
        name = t.get_str("name", cls.name, OPTIMISERS)
        if name == "adam":
            t.forbid("memory", 'applies only to name = "lbfgs"')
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
            match = re.match(r"optimiser (\w+) (.*)", _one_line(str(err)))
            key = cls._FIELDS.get(match.group(1)) if match else None
            reason = match.group(2) if match and key else _one_line(str(err))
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
            or ``E / (eps^2 delta^2)`` (efficiency).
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
    def from_table(cls, t: _Table) -> ExpectConfig:
        """Read ``[expect]``; which keys apply to the problem is checked in :func:`_validate`."""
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
        return [(k, *getattr(self, k)) for k in self.KEYS if getattr(self, k) is not None]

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


# --------------------------------------------------------------------------------------------
# Building the physics objects
# --------------------------------------------------------------------------------------------


def _robot_from(robot: RobotConfig) -> VRobot | LinearRobot:
    """The robot a ``[robot]`` section describes (the constructors check the ranges)."""
    if robot.kind == "v":
        return VRobot(Phi=robot.Phi, rho=robot.rho, delta=robot.delta)
    return LinearRobot(delta=robot.delta, radii=np.array(robot.radii, dtype=float))


def build_robot(cfg: Config) -> VRobot | LinearRobot:
    """The :class:`~vswim.VRobot` or :class:`~vswim.LinearRobot` of ``cfg``."""
    return _robot_from(cfg.robot)


def build_stroke(cfg: Config) -> FourierStroke:
    """The initial :class:`~vswim.FourierStroke` of ``cfg`` (coefficients of shape ``(2, K)``)."""
    cos, sin = cfg.stroke.coefficients()
    return FourierStroke(cos=cos, sin=sin)


def _simulate_initial(cfg: Config) -> SwimResult:
    """One period of the configured robot running the initial stroke (checks included)."""
    return simulate(
        build_robot(cfg),
        build_stroke(cfg),
        eps=cfg.stroke.eps,
        hydro=cfg.model.hydro,
        samples=cfg.model.samples,
    )


def _budget_value(cfg: Config, initial_power: Callable[[], float]) -> float:
    """The budget of the configured problem: ``[objective] power`` or ``amplitude``, or their
    defaults (the initial stroke's mean power, or its coefficient norm ``A``; ``A`` also for
    the strokes without a budget, where the Problem does not use it)."""
    o = cfg.objective
    if o.budget == "power":
        return o.power if o.power is not None else initial_power()
    if o.amplitude is not None:
        return o.amplitude
    return float(coefficient_norm(build_stroke(cfg)))


def build_problem(cfg: Config) -> Problem:
    """The :class:`vswim.objectives.Problem` of ``[objective]`` for the configured robot,
    initial stroke (``[stroke]``, whose mode count ``K`` a Fourier stroke keeps) and model.

    Raises:
        ValueError: the combination is ill posed or out of range (:func:`parse_config`
            reports it as a :class:`ConfigError` naming the key).
    """
    o = cfg.objective
    return Problem(
        robot=build_robot(cfg),
        eps=cfg.stroke.eps,
        fixed_stroke=build_stroke(cfg),
        budget_value=_budget_value(cfg, lambda: float(_simulate_initial(cfg).power)),
        Phi_bounds=np.array(o.Phi_bounds or ObjectiveConfig.PHI_BOUNDS, dtype=float),
        rho_bounds=np.array(o.rho_bounds or ObjectiveConfig.RHO_BOUNDS, dtype=float),
        objective=o.kind,
        stroke=o.stroke,
        budget=o.budget,
        geometry=o.geometry,
        modes=cfg.stroke.modes,
        hydro=cfg.model.hydro,
        samples=cfg.model.samples,
        min_clearance=o.min_clearance,
    )


def build_optimiser(cfg: Config) -> Optimiser:
    """The :class:`vswim.optimise.Optimiser` of ``[optimiser]`` (``starts`` is not part of it:
    it is the number of starting points passed to :func:`vswim.optimise.optimise`)."""
    return cfg.optimiser.optimiser()


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------


def _validate(cfg: Config, tables: Mapping[str, _Table]) -> Config:
    """Checks across sections; returns ``cfg`` with the budget defaults filled in.

    1. Run :func:`vswim.simulate` once on the configured stroke. This applies simulate's own
       checks of ``eps``, ``samples`` (at least ``2 K + 1``) and ``hydro``, and its
       feasibility check at every one of the configured samples: sphere surfaces must not touch
       (gap ``|x_nu - x_mu| - a_nu - a_mu > 0``) and arm lengths must stay positive; and the
       model must dissipate (:class:`vswim.ModelBreakdownError`, reported against
       ``[model] hydro``: the ``paper`` model's first-order resistance is not positive
       definite for spheres close compared with ``delta``, and then its drift means nothing).
    2. Fill in ``[objective] amplitude`` / ``power`` from the initial stroke where they apply
       and are not given, build the :class:`vswim.objectives.Problem` (which refuses ill-posed
       combinations) and its starting point from the initial stroke. A given ``amplitude`` or
       ``power`` must give a feasible starting stroke too.
    3. Every stroke simulated must move enough for float64 to resolve its drift:
       ``eps max |q~| delta >= MIN_RESOLVED``.
    4. ``starts * samples <= MAX_START_SAMPLES``, and each ``[expect]`` key applies to the
       problem.
    """
    stroke_t, model_t = tables["stroke"], tables["model"]
    size = cfg.model.samples * cfg.stroke.modes
    if size > MAX_SAMPLE_MODES:
        raise model_t.error(
            "samples",
            f"times [stroke] modes = {cfg.stroke.modes} is {size}; it must be at most "
            f"{MAX_SAMPLE_MODES} (the stroke is synthesised as arrays of that size)",
        )
    try:
        initial = _simulate_initial(cfg)
    except StrokeInfeasibleError as err:
        raise stroke_t.error(
            None,
            f"infeasible with eps = {cfg.stroke.eps!r} and this [robot]: {_one_line(str(err))}",
        ) from err
    except FloatingPointError as err:
        raise tables["robot"].error(None, _non_finite(err)) from err
    except (TypeError, ValueError) as err:
        if isinstance(err, ModelBreakdownError):
            raise model_t.error("hydro", _one_line(str(err))) from err
        name = str(err).partition(" ")[0]
        table = model_t if name in ModelConfig.KEYS else stroke_t
        raise table.translate(err, ("eps", "hydro", "samples"), None) from err

    o = cfg.objective
    if o.budget == "power" and o.power is None:
        o = dataclasses.replace(o, power=float(initial.power))
    if (o.stroke == "harmonic" or o.budget == "amplitude") and o.amplitude is None:
        o = dataclasses.replace(o, amplitude=float(coefficient_norm(build_stroke(cfg))))
    cfg = dataclasses.replace(cfg, objective=o)
    problem = _checked_problem(cfg, tables)
    _check_budget_start(cfg, problem, initial, tables["objective"])
    _check_resolved(cfg, build_stroke(cfg), stroke_t, "eps" if "eps" in stroke_t.data else None)
    if cfg.objective.stroke == "phase" and cfg.stroke.eps * cfg.robot.delta < MIN_RESOLVED:
        raise stroke_t.error("eps", _unresolved(cfg.stroke.eps, cfg.robot.delta, "phase"))
    _check_phase_start(cfg, problem, stroke_t)
    work = cfg.optimiser.starts * cfg.model.samples
    if work > MAX_START_SAMPLES:
        raise tables["optimiser"].error(
            "starts",
            f"times [model] samples = {cfg.model.samples} is {work}; it must be at most "
            f"{MAX_START_SAMPLES} (every sample of every start is held in memory)",
        )
    _check_expect(cfg, problem, tables["expect"])
    return cfg


def _non_finite(err: Exception) -> str:
    return (
        f"simulating this robot with the configured stroke gives non-finite numbers "
        f"({_one_line(str(err))}): a value is too extreme for float64; use radii, rho, delta "
        "and eps closer to order one"
    )


def _excursion(cfg: Config, stroke: FourierStroke) -> float:
    """The stroke's largest excursion ``eps max |q~|`` over the configured samples (``L`` or
    radians), from its coefficients (the shape ``q0 + eps q~`` would round it away)."""
    tau = 2.0 * np.pi * np.arange(cfg.model.samples) / cfg.model.samples
    k = np.arange(1, stroke.modes + 1)
    ktau = tau[:, None] * k[None, :]
    q = np.cos(ktau) @ np.asarray(stroke.cos).T + np.sin(ktau) @ np.asarray(stroke.sin).T
    return cfg.stroke.eps * float(np.max(np.abs(q)))


def _unresolved(excursion: float, delta: float, what: str) -> str:
    if excursion == 0:
        return (
            f"the {what} does not move (its amplitude eps max |q~| is 0 in float64): nothing "
            "swims; use eps > 0 and non-zero coefficients"
        )
    return (
        f"the {what} moves by at most {excursion:.3g} (eps max |q~|), so with delta = "
        f"{delta:.3g} its drift, of order (eps |q~|)^2 delta, is a fraction "
        f"{excursion * delta:.2g} of the velocities it averages: float64 cannot resolve "
        f"it; eps max|q~| delta must be at least {MIN_RESOLVED:g}"
    )


def _check_resolved(
    cfg: Config, stroke: FourierStroke, t: _Table, key: str | None, what: str = "initial stroke"
) -> None:
    """Refuse a stroke too small for float64 to resolve its drift (:data:`MIN_RESOLVED`)."""
    excursion = _excursion(cfg, stroke)
    if not excursion * cfg.robot.delta >= MIN_RESOLVED:
        raise t.error(key, _unresolved(excursion, cfg.robot.delta, what))


def _check_budget_start(cfg: Config, problem: Problem, initial: SwimResult, t: _Table) -> None:
    """A given ``[objective] amplitude`` or ``power`` must give a feasible starting stroke that
    moves enough to be resolved (their defaults are the initial stroke's, checked already)."""
    o = cfg.objective
    key = "power" if o.budget == "power" else "amplitude"
    if key not in t.data or not (o.stroke == "harmonic" or o.budget is not None):
        return
    robot, stroke = build_robot(cfg), build_stroke(cfg)

    def run(candidate: FourierStroke) -> SwimResult:
        return simulate(
            robot, candidate, eps=cfg.stroke.eps, hydro=cfg.model.hydro, samples=cfg.model.samples
        )

    try:
        if key == "amplitude":
            start = _starting_stroke(problem, stroke)
            run(start)
        else:
            # the power budget rescales the stroke: P ~ s^2, refined with the simulated power
            result, scale, start = initial, 1.0, stroke
            for _ in range(3):
                if not float(result.power) > 0:
                    break  # too small to spend any power: refused as unresolved below
                scale *= math.sqrt(float(o.power) / float(result.power))
                if not math.isfinite(scale):
                    raise StrokeInfeasibleError("the stroke would have to grow without bound")
                start = FourierStroke(cos=scale * stroke.cos, sin=scale * stroke.sin)
                result = run(start)
    except StrokeInfeasibleError as err:
        raise t.error(key, f"the starting stroke it gives is infeasible: {err}") from err
    except (FloatingPointError, ValueError) as err:
        raise t.error(key, f"the starting stroke it gives cannot be simulated: {err}") from err
    _check_resolved(cfg, start, t, key, "starting stroke")


def _starting_stroke(problem: Problem, initial: FourierStroke) -> FourierStroke:
    """The stroke the optimiser starts from: ``initial`` brought into the problem's family and
    budget, as concrete arrays (so that :func:`simulate` checks it)."""
    start = decode(problem, initial_parameters(problem, initial))[1]
    return FourierStroke(cos=np.asarray(start.cos), sin=np.asarray(start.sin))


def _check_phase_start(cfg: Config, problem: Problem, t: _Table) -> None:
    """The ``"phase"`` family has unit amplitudes whatever the initial stroke: its starting
    stroke (the initial stroke's phase lag) must be feasible at ``[stroke] eps``."""
    if cfg.objective.stroke != "phase":
        return
    start = _starting_stroke(problem, build_stroke(cfg))
    try:
        simulate(build_robot(cfg), start, eps=cfg.stroke.eps, hydro=cfg.model.hydro,
                 samples=cfg.model.samples)  # fmt: skip
    except (StrokeInfeasibleError, ModelBreakdownError) as err:
        raise t.error(
            "eps",
            'is too large for stroke = "phase", whose amplitudes are 1 (l~ = cos tau, phi~ = '
            f"cos(tau - theta)): {_one_line(str(err))}",
        ) from err


def _objective_key(message: str, objective: ObjectiveConfig) -> str | None:
    """The ``[objective]`` key a :class:`~vswim.objectives.Problem` message is about."""
    head = message.partition(" ")[0]
    if "ill posed" in message:
        return "budget"
    if "run backwards" in message:
        return "stroke"
    if head == "budget_value":
        return "power" if objective.budget == "power" else "amplitude"
    for key in ("Phi_bounds", "rho_bounds"):
        if key in message:
            return key
    if head in ("stroke", "geometry", "budget", "min_clearance"):
        return head
    return None


def _checked_problem(cfg: Config, tables: Mapping[str, _Table]) -> Problem:
    """:func:`build_problem` and the starting point of the initial stroke, with the library's
    ``ValueError`` reported against the ``[objective]`` key it is about."""
    t = tables["objective"]
    try:
        problem = build_problem(cfg)
        initial_parameters(problem, build_stroke(cfg))
    except (TypeError, ValueError) as err:
        message = _one_line(str(err))
        if "all coefficients zero" in message:
            raise tables["stroke"].error(None, message) from err
        key = _objective_key(message, cfg.objective)
        reason = message
        for name in (key, "budget_value"):
            if reason.startswith(f"{name} must"):
                reason = reason.removeprefix(f"{name} ")
        if key in t.data:
            reason = re.sub(r", got [^;:]*$", "", reason)  # the value is printed in front
        elif message.startswith("budget_value"):
            what = "mean power" if key == "power" else "coefficient norm"
            reason += f" (the default, the initial stroke's {what})"
        raise t.error(key, reason) from err
    return problem


def _check_expect(cfg: Config, problem: Problem, t: _Table) -> None:
    """Each ``[expect]`` key must apply: ``Phi``, ``rho`` to a V-robot, ``theta`` to a
    ``"phase"`` or ``"harmonic"`` stroke, ``analytic_relative`` to a problem with a known
    small-amplitude reference."""
    given = {key for key, _, _ in cfg.expect.items()}
    if cfg.robot.kind != "v":
        for key in ("Phi", "rho"):
            if key in given:
                raise t.error(key, 'applies only to a V-robot ([robot] kind = "v")')
    if "theta" in given and cfg.objective.stroke not in ("phase", "harmonic"):
        raise t.error("theta", 'applies only to [objective] stroke = "phase" or "harmonic"')
    if "analytic_relative" in given and asymptotic_reference(problem, problem.robot) is None:
        raise t.error(
            "analytic_relative",
            f"no small-amplitude reference is known for kind = {json.dumps(cfg.objective.kind)}"
            f" with stroke = {json.dumps(cfg.objective.stroke)}"
            + (f", budget = {json.dumps(cfg.objective.budget)}" if cfg.objective.budget else ""),
        )


def parse_config(data: Mapping[str, Any], source: str = "<config>") -> Config:
    """Check a parsed TOML document (a dict of sections) and return the :class:`Config`.

    Raises:
        ConfigError: the first problem found, in one line starting with ``source``.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: must be a table of sections, got {_describe(data)}")
    names = tuple(SECTIONS)
    for name, value in data.items():
        if name not in SECTIONS:
            owners = [s for s, cls in SECTIONS.items() if name in cls.KEYS]
            if owners and not isinstance(value, dict):
                raise ConfigError(
                    f"{source}: {_name(name)} = {_toml(value)}: keys belong in a section; "
                    f"did you mean [{owners[0]}] {name}?"
                )
            match = _closest(name, names)
            hint = f"did you mean [{match}]? " if match else ""
            valid = ", ".join(f"[{s}]" for s in names)
            if not isinstance(value, dict):
                raise ConfigError(
                    f"{source}: {_name(name)} = {_toml(value)}: unknown key outside any "
                    f"section; keys belong in one of the sections {valid}"
                )
            raise ConfigError(
                f"{source}: [{_name(name)}]: unknown section; {hint}valid sections: {valid}"
            )
        if not isinstance(value, dict):
            raise ConfigError(
                f"{source}: [{name}]: must be a table (a [{name}] header followed by "
                f"key = value lines), got {_describe(value)}"
            )
    tables = {name: _Table(source, name, data.get(name, {})) for name in SECTIONS}
    sections = {name: cls.from_table(tables[name]) for name, cls in SECTIONS.items()}
    cfg = Config(**sections, source=source)
    return _validate(cfg, tables)


def read_toml(path: str | Path) -> dict[str, Any]:
    """The TOML table of the file at ``path``, every failure a one-line :class:`ConfigError`
    (missing, unreadable, not UTF-8, not TOML) that starts with the path."""
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such config file") from None
    except IsADirectoryError:
        raise ConfigError(f"{source}: is a directory, not a config file") from None
    except OSError as err:
        raise ConfigError(f"{source}: cannot read the config file: {err.strerror}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{source}: not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start}); "
            "config files must be UTF-8 TOML"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: invalid TOML: {_one_line(str(err))}") from None


def load_config(path: str | Path) -> Config:
    """Read, parse and validate the TOML config file at ``path``.

    Raises:
        ConfigError: the file is missing or unreadable, is not UTF-8 text, is not valid TOML,
            or fails any check of :func:`parse_config`.
    """
    return parse_config(read_toml(path), str(path))
