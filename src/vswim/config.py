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
      ``<q~_i^2> = 1`` (``seed`` default 0). Note that the harmonic stroke's rows have RMS
      ``1/sqrt(2)``;
    * ``"coefficients"``: ``cos`` and ``sin`` given as 2 x K arrays (row 0: first shape
      coordinate, ``l`` or ``l1``; row 1: second, ``phi`` or ``l2``; column ``k-1``: mode ``k``).
``[model]``
    ``hydro``: hydrodynamic model, one of :data:`vswim.MODELS` (default ``"rpy"``, the physical
    one). ``samples``: uniform phases per period (default 256).
``[output]``
    ``dir``: directory for the results, relative to the working directory (default
    ``"results"``). ``figures``: whether to draw the PNG figures (default ``true``).

Rules: an unknown section or key is an error (with the closest valid name suggested); booleans
are not numbers; an integer is accepted where a float is expected but not the reverse; numbers
must be finite. Ranges of physical parameters are those of the library's own constructors and of
:func:`vswim.simulate`, which are run during validation, so that no range is re-typed here; the
configured stroke is simulated once with the configured number of samples to check that no
sphere overlaps another and no arm length reaches zero. Every failure raises :class:`ConfigError`
with one line naming the file, section, key and what is allowed.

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
from vswim.dynamics import StrokeInfeasibleError, simulate
from vswim.geometry import LinearRobot, VRobot
from vswim.hydrodynamics import MODELS, check_model
from vswim.stroke import FourierStroke, harmonic_stroke

__all__ = [
    "SECTIONS",
    "Config",
    "ConfigError",
    "ModelConfig",
    "OutputConfig",
    "RobotConfig",
    "StrokeConfig",
    "build_robot",
    "build_stroke",
    "load_config",
    "parse_config",
]

T = TypeVar("T")

ROBOT_KINDS: tuple[str, ...] = ("v", "linear")
INITIAL_STROKES: tuple[str, ...] = ("harmonic", "random", "coefficients")


class ConfigError(ValueError):
    """A config file cannot be read or is invalid. The message is one line: file, section, key."""


# --------------------------------------------------------------------------------------------
# Reading typed values from one TOML table
# --------------------------------------------------------------------------------------------


def _toml(value: Any, limit: int = 60) -> str:
    """``value`` written as TOML would write it, shortened to about ``limit`` characters."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = json.dumps(value)
    elif isinstance(value, float) and math.isnan(value):
        text = "nan"
    elif isinstance(value, float) and math.isinf(value):
        text = "inf" if value > 0 else "-inf"
    elif isinstance(value, list):
        text = "[" + ", ".join(_toml(v, limit) for v in value) + "]"
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{k} = {_toml(v, limit)}" for k, v in value.items()) + "}"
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


@dataclasses.dataclass(frozen=True)
class _Table:
    """One section of a config file, with typed getters that raise :class:`ConfigError`."""

    source: str
    section: str
    data: Mapping[str, Any]

    def error(self, key: str | None, reason: str) -> ConfigError:
        """A one-line error about ``key`` (or the whole section when ``key`` is ``None``)."""
        where = f"{self.source}: [{self.section}]"
        if key is None:
            return ConfigError(_one_line(f"{where}: {reason}"))
        if key in self.data:
            return ConfigError(_one_line(f"{where} {key} = {_toml(self.data[key])}: {reason}"))
        return ConfigError(_one_line(f"{where} {key}: {reason}"))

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
        seed: seed of ``numpy.random.default_rng`` (random).
        cos, sin: 2 x K coefficients of ``cos(k tau)`` and ``sin(k tau)`` (coefficients).
    """

    eps: float = 0.05
    modes: int = 1
    initial: str = "harmonic"
    theta: float | None = math.pi / 2
    theta1: float | None = 0.0
    seed: int | None = None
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
        "theta": "harmonic", "theta1": "harmonic", "seed": "random",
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
            if "modes" in t.data and modes != k:
                raise t.error("modes", f"must equal the number of columns of cos and sin, {k}")
            return cls(eps, k, initial, None, None, None, cos, sin)
        empty = np.zeros((2, max(modes, 0)))
        t.library(lambda: FourierStroke(cos=empty, sin=empty), (), fallback="modes")
        if initial == "harmonic":
            theta, theta1 = t.get_float("theta", math.pi / 2), t.get_float("theta1", 0.0)
            return cls(eps, modes, initial, theta, theta1)
        seed = t.get_int("seed", 0)
        t.library(lambda: np.random.default_rng(seed), (), fallback="seed")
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
        out: dict[str, Any] = {"eps": self.eps, "modes": self.modes, "initial": self.initial}
        if self.initial == "harmonic":
            out |= {"theta": self.theta, "theta1": self.theta1}
        elif self.initial == "random":
            out["seed"] = self.seed
        else:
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
        return cls(hydro, t.get_int("samples", cls.samples))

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
        return cls(t.get_str("dir", cls.dir), t.get_bool("figures", cls.figures))

    def to_dict(self) -> dict[str, Any]:
        """The section as a TOML-able dict."""
        return {"dir": self.dir, "figures": self.figures}


@dataclasses.dataclass(frozen=True)
class Config:
    """A validated config file: one attribute per section (see :data:`SECTIONS`).

    ``source`` is the file it came from (for messages); it takes no part in comparisons.
    """

    robot: RobotConfig = RobotConfig()
    stroke: StrokeConfig = StrokeConfig()
    model: ModelConfig = ModelConfig()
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


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------


def _validate(cfg: Config, tables: Mapping[str, _Table]) -> None:
    """Checks across sections: run :func:`vswim.simulate` once on the configured stroke.

    This applies simulate's own checks of ``eps``, ``samples`` (at least ``2 K + 1``) and
    ``hydro``, and its feasibility check at every one of the configured samples: sphere surfaces
    must not touch (gap ``|x_nu - x_mu| - a_nu - a_mu > 0``) and arm lengths must stay positive.
    """
    stroke_t, model_t = tables["stroke"], tables["model"]
    try:
        simulate(
            build_robot(cfg),
            build_stroke(cfg),
            eps=cfg.stroke.eps,
            hydro=cfg.model.hydro,
            samples=cfg.model.samples,
        )
    except StrokeInfeasibleError as err:
        raise stroke_t.error(
            None,
            f"infeasible with eps = {cfg.stroke.eps!r} and this [robot]: {_one_line(str(err))}",
        ) from err
    except (TypeError, ValueError) as err:
        name = str(err).partition(" ")[0]
        table = model_t if name in ModelConfig.KEYS else stroke_t
        raise table.translate(err, ("eps", "hydro", "samples"), None) from err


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
                    f"{source}: {name} = {_toml(value)}: keys belong in a section; "
                    f"did you mean [{owners[0]}] {name}?"
                )
            match = _closest(name, names)
            hint = f"did you mean [{match}]? " if match else ""
            valid = ", ".join(f"[{s}]" for s in names)
            raise ConfigError(f"{source}: [{name}]: unknown section; {hint}valid sections: {valid}")
        if not isinstance(value, dict):
            raise ConfigError(
                f"{source}: [{name}]: must be a table (a [{name}] header followed by "
                f"key = value lines), got {_describe(value)}"
            )
    tables = {name: _Table(source, name, data.get(name, {})) for name in SECTIONS}
    sections = {name: cls.from_table(tables[name]) for name, cls in SECTIONS.items()}
    cfg = Config(**sections, source=source)
    _validate(cfg, tables)
    return cfg


def load_config(path: str | Path) -> Config:
    """Read, parse and validate the TOML config file at ``path``.

    Raises:
        ConfigError: the file is missing or unreadable, is not UTF-8 text, is not valid TOML,
            or fails any check of :func:`parse_config`.
    """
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
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: invalid TOML: {_one_line(str(err))}") from None
    return parse_config(data, source)
