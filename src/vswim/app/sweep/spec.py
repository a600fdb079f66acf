"""The definition of a sweep: its axes, how its points are laid out and cut into chunks, and
reading it from a config's ``[sweep]`` table.

Contract. :func:`parse_sweep` (and :func:`load_sweep`, from a file) turns a sweep config into
a validated :class:`SweepSpec`, or raises a one-line :class:`~vswim.app.config.ConfigError`
naming the file, table and key. A :class:`SweepSpec` is pure description: the coordinates of
any point (:meth:`SweepSpec.coordinates_at`, the same for any chunk size, resumption or split
across processes), the chunk a point belongs to, the names of the result fields, and the
fingerprint of everything the results depend on. Nothing here computes a result.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from vswim import robots
from vswim.app.config import (
    Config,
    ConfigError,
    Table,
    build_problem,
    build_robot,
    parse_config,
    read_toml,
)
from vswim.app.config.sections import model_parameter_keys
from vswim.app.config.toml import describe_value, one_line
from vswim.app.sweep.points import (
    base_point,
    phase_reference,
    point,
    point_model,
    starting_points,
)
from vswim.dynamics import ModelBreakdownError, StrokeInfeasibleError, simulate
from vswim.hydro import ALL_MODELS, model_class
from vswim.optimise.step import COMPILED

__all__ = [
    "AXES",
    "DEFAULT_CHUNK",
    "EVALUATE_FIELDS",
    "FORMAT",
    "KINDS",
    "MODEL_AXES",
    "MODES",
    "MOTION_FIELDS",
    "SCALES",
    "Axis",
    "SweepSpec",
    "SweepUsageError",
    "entry_axes",
    "load_sweep",
    "natural_unit",
    "parse_sweep",
]

#: Numeric axes a sweep may vary (the model is the categorical axis ``model``), besides one
#: per entry of each array parameter of the robot (:func:`entry_axes`: ``radii_0``, ...) and
#: one per parameter of the hydrodynamic models (:data:`MODEL_AXES`).
AXES: tuple[str, ...] = ("Phi", "rho", "theta", "eps", "delta")
#: The parameters of the registered hydrodynamic models, each an axis of the sweeps whose
#: models all have it (``height``: the wall's, ``[model] hydro = "wall"`` or ``"blake"``).
MODEL_AXES: tuple[str, ...] = model_parameter_keys()
MODES: tuple[str, ...] = ("evaluate", "optimise")
KINDS: tuple[str, ...] = ("grid", "random")
SCALES: tuple[str, ...] = ("linear", "log")
DEFAULT_CHUNK: dict[str, int] = {"evaluate": 8192, "optimise": 256}

#: Written into every chunk file and sweep.json; bump when the chunk layout changes.
FORMAT = 1

EVALUATE_FIELDS: tuple[str, ...] = (
    "drift", "power", "efficiency", "efficiency_pull", "clearance", "min_arm", "drift_asymptotic",
    "rotation", "angular_velocity", "circle_radius", "feasible",
)  # fmt: skip
#: The lab-frame fields of every sweep: rotation per period, mean angular velocity and the
#: radius of the circle swum on (``inf`` for a straight swimmer).
MOTION_FIELDS: tuple[str, ...] = ("rotation", "angular_velocity", "circle_radius")


class SweepUsageError(Exception):
    """The output directory cannot take this sweep (reported as a usage error, exit status 2)."""


@dataclasses.dataclass(frozen=True)
class Axis:
    """One numeric axis.

    Attributes:
        name: one of :data:`AXES`.
        low, high: the bounds (grid: the first and last values).
        num: number of grid values (``None`` for a random sample).
        scale: ``"linear"`` or ``"log"`` spacing (grid) or distribution (random).
        values: explicit grid values, increasing (``None`` when spaced by ``scale``).
    """

    name: str
    low: float
    high: float
    num: int | None
    scale: str = "linear"
    values: tuple[float, ...] | None = None

    def grid(self) -> np.ndarray:
        """The grid values, shape ``(num,)``; the ends are exactly ``low`` and ``high``."""
        if self.values is not None:
            return np.array(self.values, dtype=float)
        assert self.num is not None
        if self.scale == "log":
            return np.geomspace(self.low, self.high, self.num)
        return np.linspace(self.low, self.high, self.num)

    def sample(self, u: np.ndarray) -> np.ndarray:
        """Map ``u`` uniform in ``[0, 1)`` to the axis: ``low + u (high - low)``, or
        ``low (high / low)^u`` on a log scale."""
        if self.scale == "log":
            return np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low)))
        return self.low + u * (self.high - self.low)

    def to_dict(self) -> dict[str, Any]:
        """The axis as a JSON-able dict (grid values included)."""
        out: dict[str, Any] = {"name": self.name, "low": self.low, "high": self.high}
        out |= {"scale": self.scale}
        if self.num is not None:
            out |= {"num": self.num, "values": self.grid().tolist()}
        return out


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the base point, the axes, and how the work is cut.

    Attributes:
        base: the base point's :class:`~vswim.config.Config`.
        mode: ``"evaluate"`` or ``"optimise"``.
        kind: ``"grid"`` or ``"random"``.
        axes: the numeric axes, in layout order.
        models: the values of the model axis (outermost).
        points: points per model block (grid: the product of the axis lengths).
        seed: seed of a random sample.
        chunk: points per chunk.
        source: the config file, for messages.
    """

    base: Config
    mode: str
    kind: str
    axes: tuple[Axis, ...]
    models: tuple[str, ...]
    points: int
    seed: int
    chunk: int
    source: str = dataclasses.field(default="<sweep>", compare=False)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the numeric axes."""
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of every field in sweep.npz: ``(models, *grid)`` or ``(models, points)``."""
        if self.kind == "grid":
            return (len(self.models), *(len(a.grid()) for a in self.axes))
        return (len(self.models), self.points)

    @property
    def total(self) -> int:
        """Number of points over all models."""
        return len(self.models) * self.points

    @property
    def chunks_per_model(self) -> int:
        """Chunks in one model block."""
        return -(-self.points // self.chunk)

    @property
    def chunks(self) -> int:
        """Number of chunks."""
        return len(self.models) * self.chunks_per_model

    @property
    def fields(self) -> tuple[str, ...]:
        """Names of the per-point result fields (see the module docstring)."""
        if self.mode == "evaluate":
            return EVALUATE_FIELDS
        o = self.base.objective
        names = ["value", "scaled_value", "drift", "power", "efficiency", "efficiency_pull"]
        names += ["clearance"]
        names += ["min_arm", *MOTION_FIELDS, "grad_norm", "steps", "converged", "theta", "beta"]
        names += [f"{g}_opt" for g in o.geometry]
        if phase_reference(self.base):
            names += ["value_asymptotic", "theta_asymptotic"]
        return (*names, "feasible")

    def chunk_range(self, c: int) -> tuple[int, int, int]:
        """``(model index, first point, end point)`` of chunk ``c`` within its model block."""
        m, k = divmod(c, self.chunks_per_model)
        start = k * self.chunk
        return m, start, min(start + self.chunk, self.points)

    def coordinates(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """The numeric coordinates of points ``start .. stop - 1`` of a model block."""
        return self.coordinates_at(np.arange(start, stop, dtype=np.int64))

    def coordinates_at(self, index: np.ndarray) -> dict[str, np.ndarray]:
        """The numeric coordinates of the points ``index`` (flat, within a model block)."""
        index = np.asarray(index, dtype=np.int64)
        if self.kind == "grid":
            grids = [a.grid() for a in self.axes]
            multi = np.unravel_index(index, tuple(len(g) for g in grids))
            return {a.name: g[i] for a, g, i in zip(self.axes, grids, multi, strict=True)}
        streams = _streams(self.base)
        return {a.name: a.sample(_uniform(self.seed, streams[a.name], index)) for a in self.axes}

    def to_dict(self) -> dict[str, Any]:
        """The ``[sweep]`` table with its defaults, the axes (grid values included)."""
        out: dict[str, Any] = {"mode": self.mode, "kind": self.kind, "chunk": self.chunk}
        if self.kind == "random":
            out |= {"points": self.points, "seed": self.seed}
        out["models"] = list(self.models)
        out["axes"] = [a.to_dict() for a in self.axes]
        return out

    def fingerprint(self) -> str:
        """SHA-256 of everything the results depend on (not ``[output]``): a chunk file with
        another fingerprint belongs to another sweep."""
        config = {k: v for k, v in self.base.to_dict().items() if k not in ("output", "expect")}
        text = json.dumps({"format": FORMAT, "sweep": self.to_dict(), "config": config},
                          sort_keys=True)  # fmt: skip
        return hashlib.sha256(text.encode()).hexdigest()


def entry_axes(base: Config) -> dict[str, tuple[str, int]]:
    """The axes ``<name>_<i>``, one per entry ``i`` of each array parameter of the base
    config's robot (the steering V's ``radii_0 .. radii_2``, a chain's ``radii_i`` and
    ``rest_lengths_i``), each mapped to its ``(parameter, i)``. A swept entry replaces entry
    ``i`` of the parameter as the base robot holds it (normalised: the steering V's radii sum
    to 3, a chain's to ``n``) and the robot normalises the array again: with the other entries
    equal, it is the ratio of entry ``i`` to them."""
    out: dict[str, tuple[str, int]] = {}
    for name, value in build_robot(base).parameters().items():
        if np.ndim(value) == 1:
            out |= {f"{name}_{i}": (name, i) for i in range(np.shape(value)[0])}
    return out


def _streams(base: Config) -> dict[str, int]:
    """The random stream of each axis: its index in :data:`AXES`, then the entry axes in
    order (the same for every sweep of one robot), then :data:`MODEL_AXES`."""
    names = (*AXES, *entry_axes(base), *MODEL_AXES)
    return {name: k for k, name in enumerate(names)}


def _splitmix64(x: np.ndarray) -> np.ndarray:
    """The SplitMix64 finaliser (Steele, Lea & Flood 2014), elementwise on ``uint64``."""
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _uniform(seed: int, stream: int, index: np.ndarray) -> np.ndarray:
    """Uniform numbers in ``[0, 1)`` that depend only on ``(seed, stream, index)``: 53 bits
    of a double SplitMix64 hash."""
    key = _splitmix64(np.array([seed], dtype=np.uint64) ^ np.uint64(stream << 56))
    bits = _splitmix64(key + index.astype(np.uint64))
    return (bits >> np.uint64(11)).astype(np.float64) * 2.0**-53


class _SweepTable(Table):
    """A :class:`vswim.app.config.Table` for ``[sweep]``, ``[sweep.axes]`` and
    ``[sweep.axes.NAME]``: the dotted section is written as TOML writes it (each part is a
    bare key), not quoted as one name."""

    def error(self, key: str | None, reason: str) -> ConfigError:
        """The base class's one-line error, with the section shown as ``[sweep.axes]``."""
        message = str(super().error(key, reason))
        shown = str(super().error(None, "")).removeprefix(f"{self.source}: ").rstrip(": ")
        return ConfigError(message.replace(shown, f"[{self.section}]", 1))


_SWEEP_KEYS = ("mode", "kind", "points", "seed", "chunk", "axes")
_AXIS_KEYS = ("low", "high", "num", "scale")


def _axis(t: Table, name: str, value: Any, kind: str) -> Axis:
    """One entry of ``[sweep.axes]``: an array of values or a ``{low, high, num, scale}``."""
    if isinstance(value, list):
        if kind == "random":
            raise t.error(name, "a random sample takes {low, high, scale}, not a list of values")
        values = _SweepTable(t.source, t.section, {name: value}).get_floats(name)
        if not values:
            raise t.error(name, "must list at least one value")
        if any(b <= a for a, b in itertools.pairwise(values)):
            raise t.error(name, "values must be strictly increasing")
        return Axis(name, values[0], values[-1], len(values), "linear", values)
    if not isinstance(value, dict):
        raise t.error(
            name, f"must be an array of values or a table {{low, high, num, scale}}, got "
            f"{describe_value(value)}"
        )  # fmt: skip
    sub = _SweepTable(t.source, f"{t.section}.{name}", value)
    sub.check_keys(_AXIS_KEYS)
    for key in ("low", "high"):
        if key not in value:
            raise sub.error(key, "required")
    low, high = sub.get_float("low", 0.0), sub.get_float("high", 0.0)
    if not low < high:
        raise sub.error("high", f"must be greater than low = {low!r}")
    scale = sub.get_str("scale", "linear", SCALES)
    if scale == "log" and not low > 0:
        raise sub.error("low", 'must be > 0 for scale = "log"')
    if kind == "random":
        sub.forbid("num", "a random sample draws [sweep] points; num applies to a grid")
        return Axis(name, low, high, None, scale)
    if "num" not in value:
        raise sub.error("num", "required for a grid: the number of values, >= 2")
    num = sub.get_int("num", 0)
    if num < 2:
        raise sub.error("num", "must be an integer >= 2 (for one value write an array)")
    return Axis(name, low, high, num, scale)


def parse_sweep(data: Mapping[str, Any], source: str = "<sweep>") -> SweepSpec:
    """Check a parsed sweep TOML document and return the :class:`SweepSpec`.

    The base sections go to :func:`vswim.config.parse_config`; ``[sweep]`` is checked here,
    each axis end against the library's own ranges (by building the robot and stroke there
    and simulating once; an overlap at an end is not an error, it is recorded per point).

    Raises:
        ConfigError: the first problem found, in one line naming the file, table and key.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: must be a table of sections, got {describe_value(data)}")
    if "sweep" not in data:
        raise ConfigError(
            f"{source}: [sweep]: missing; a sweep config needs a [sweep] table with "
            "[sweep.axes] (see vswim sweep --help)"
        )
    raw = data["sweep"]
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: [sweep]: must be a table, got {describe_value(raw)}")
    base = parse_config({k: v for k, v in data.items() if k != "sweep"}, source)
    t = _SweepTable(source, "sweep", raw)
    t.check_keys(_SWEEP_KEYS)
    mode = t.get_str("mode", "evaluate", MODES)
    kind = t.get_str("kind", "grid", KINDS)
    chunk = t.get_int("chunk", DEFAULT_CHUNK[mode])
    if chunk < 1:
        raise t.error("chunk", "must be an integer >= 1")
    if kind == "random":
        if "points" not in raw:
            raise t.error("points", 'required for kind = "random": the number of points')
        points = t.get_int("points", 0)
        if points < 1:
            raise t.error("points", "must be an integer >= 1")
        seed = t.get_int("seed", 0)
        if not 0 <= seed < 2**63:
            raise t.error("seed", "must be an integer in [0, 2^63)")
    else:
        for key in ("points", "seed"):
            t.forbid(key, 'applies only to kind = "random"')
        points, seed = 0, 0
    axes_raw = raw.get("axes", {})
    if not isinstance(axes_raw, dict) or not axes_raw:
        raise t.error("axes", "must be a table [sweep.axes] naming at least one axis")
    at = _SweepTable(source, "sweep.axes", axes_raw)
    at.check_keys((*AXES, *entry_axes(base), *MODEL_AXES, "model"))
    models: tuple[str, ...] = (base.model.hydro,)
    if "model" in axes_raw:
        models = at.get_strings("model", ALL_MODELS)
        if not models or len(set(models)) != len(models):
            raise at.error("model", "must list each model once, at least one")
    for name in MODEL_AXES:
        lacking = [m for m in models if name not in model_class(m).parameter_names()]
        if name in axes_raw and lacking:
            owners = [m for m in ALL_MODELS if name in model_class(m).parameter_names()]
            raise at.error(
                name,
                f"is a parameter of the models {', '.join(map(json.dumps, owners))}, not of "
                f"{', '.join(map(json.dumps, lacking))} (the models swept: [model] hydro or "
                "[sweep.axes] model)",
            )
    axes = tuple(_axis(at, n, v, kind) for n, v in axes_raw.items() if n != "model")
    if not axes and kind == "random":
        raise at.error(None, "a random sample needs at least one numeric axis")
    _check_axes(base, mode, axes, at)
    if kind == "grid":
        points = math.prod(len(a.grid()) for a in axes)
    spec = SweepSpec(base, mode, kind, axes, tuple(models), points, seed, chunk, source)
    for model in spec.models:
        for axis in axes:
            for value in (axis.low, axis.high):
                _check_end(spec, model, axis, value, at)
    if mode == "optimise":
        _check_optimise(spec, t)
    return spec


def _robot_axes(kind: str) -> tuple[str, ...]:
    """The numeric axes that are scalar parameters of the robot of ``kind`` (its config keys)."""
    defaults = robots.get(kind).config_defaults()
    return tuple(a for a in AXES if isinstance(defaults.get(a), float))


def _check_axes(base: Config, mode: str, axes: tuple[Axis, ...], t: Table) -> None:
    """Which axes apply to the base point's robot, stroke and objective."""
    o = base.objective
    for axis in axes:
        name = axis.name
        owners = [k for k in robots.kinds() if name in _robot_axes(k)]
        if owners and base.robot.kind not in owners:
            titles = " or the ".join(robots.get(k).title for k in owners)
            kinds = " or ".join(json.dumps(k) for k in owners)
            raise t.error(name, f"applies only to the {titles} ([robot] kind = {kinds})")
        if name in o.geometry and mode == "optimise":
            raise t.error(name, f"is optimised ([objective] geometry = {list(o.geometry)})")
        if name == "theta":
            if mode == "optimise" and o.stroke != "fixed":
                raise t.error(
                    name,
                    f'is optimised by [objective] stroke = "{o.stroke}"; sweeping the '
                    'harmonic stroke\'s theta needs stroke = "fixed"',
                )
            if base.stroke.initial != "harmonic":
                raise t.error(name, 'needs [stroke] initial = "harmonic" (it sets its theta)')


def _check_end(spec: SweepSpec, model: str, axis: Axis, value: float, t: Table) -> None:
    """Build the robot and stroke at the base point with ``axis = value`` and simulate once:
    the library refuses out-of-range values with a message naming the parameter."""
    base = spec.base
    x = {a.name: np.float64(a.low) for a in spec.axes} | {axis.name: np.float64(value)}
    try:
        robot, stroke, eps = point(base, base_point(base), x)
        hydro = point_model(base, model, x)
        simulate(robot, stroke, eps=eps, hydro=hydro, samples=base.model.samples)
    except (StrokeInfeasibleError, ModelBreakdownError):
        pass  # recorded per point (feasible = false), not refused
    except (TypeError, ValueError, FloatingPointError) as err:
        raise t.error(axis.name, f"at {axis.name} = {value!r}: {one_line(str(err))}") from err


def _check_optimise(spec: SweepSpec, t: Table) -> None:
    """The base problem and its starting points exist (the base config checked them), and
    its optimiser runs in the sweep's compiled loop (:func:`vswim.optimise.optimise_batch`)."""
    name = spec.base.optimiser.name
    if name not in COMPILED:
        raise t.error(
            "mode",
            f"optimises every point in one compiled program, by the optimisers "
            f'{", ".join(map(json.dumps, COMPILED))}; [optimiser] name = "{name}" is driven '
            "from the host, for vswim run only",
        )
    try:
        starting_points(spec.base, build_problem(spec.base))
    except (TypeError, ValueError) as err:  # pragma: no cover - parse_config checked these
        raise t.error("mode", one_line(str(err))) from err


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read, parse and validate the sweep config file at ``path`` (see :func:`parse_sweep`).

    Raises:
        ConfigError: the file is missing, unreadable, not TOML, or fails a check.
    """
    return parse_sweep(read_toml(path), str(path))


def natural_unit(spec: SweepSpec, coords: Mapping[str, np.ndarray], n: int) -> np.ndarray:
    """``eps^2 delta`` at each of the ``n`` points with coordinates ``coords``: the drift's
    natural unit (docs/model.md §3)."""
    eps = coords.get("eps", np.full(n, spec.base.stroke.eps))
    delta = coords.get("delta", np.full(n, spec.base.robot.delta))
    return eps**2 * delta
