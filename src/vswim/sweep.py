"""Parameter sweeps: a grid or random sample over ``Phi``, ``rho``, ``theta``, ``eps``, ``delta``
and the hydrodynamic model, cut into chunks evaluated under ``jit(vmap)``, sharded over the
local devices and split across processes under :mod:`jax.distributed`.

A sweep config is a ``vswim`` config (its sections ``[robot]``, ``[stroke]``, ``[model]``,
``[objective]``, ``[optimiser]`` and ``[output]`` give the base point and are checked by
:mod:`vswim.config`) plus a ``[sweep]`` table:

``[sweep]``
    ``mode``: ``"evaluate"`` (default: simulate the configured ``[stroke]`` at every point) or
    ``"optimise"`` (optimise the stroke of ``[objective]`` at every point from
    ``[optimiser] starts`` starting points, all points and starts at once).
    ``kind``: ``"grid"`` (default: the product of the axes) or ``"random"`` (``points``
    points, each coordinate drawn independently, uniform or log-uniform between the axis's
    bounds). ``points``, ``seed`` (random only; default seed 0). ``chunk``: points per chunk
    (default 8192 for evaluate, 256 for optimise); what is held in memory is proportional to
    it, whatever the size of the sweep.
``[sweep.axes]``
    ``Phi``, ``rho`` (V-robot), ``theta`` (the phase lag of the harmonic stroke
    ``l~ = cos(tau + theta1)``, ``phi~ = cos(tau + theta1 - theta)``; needs ``[stroke]
    initial = "harmonic"``, or ``[objective] stroke = "fixed"`` when optimising), ``eps`` and
    ``delta``: an array of increasing values (grid only), or a table ``{low, high, num,
    scale}`` with ``num >= 2`` points (grid only) spaced ``"linear"`` (default) or ``"log"``.
    ``model``: an array of hydrodynamic models (default: ``[model] hydro``). An axis not
    given keeps the base point's value. Axes that ``[objective] geometry`` optimises cannot
    be swept.

Layout: the model is the outermost axis, then the numeric axes in the order written (grid:
C order, the last fastest). Point ``j`` of model block ``m`` belongs to chunk
``m * C + j // chunk`` (``C`` chunks per model), so a chunk never mixes models (``hydro`` is
a compile-time constant) and the chunks do not depend on the number of processes or devices.
The random coordinates of point ``j`` are a hash of ``(seed, axis, j)``: the same for any
chunk size, resumption or split across processes.

Execution: each process evaluates the chunks ``c`` with ``c % P == process index`` (``P``
processes under :func:`jax.distributed.initialize`, else one), every chunk padded to a fixed
size and sharded over the process's devices with a
:class:`~jax.sharding.NamedSharding` over a one-axis :class:`~jax.sharding.Mesh`
(``jax.local_devices()``); forcing ``--xla_force_host_platform_device_count=n`` gives ``n``
CPU devices. Each finished chunk is written atomically to ``DIR/chunks/chunk_NNNNNN.npz``
(with the sweep's fingerprint); ``resume=True`` skips the chunks already there. When every
process is done (a barrier over :func:`jax.experimental.multihost_utils.sync_global_devices`),
process 0 streams the chunks into ``DIR/sweep.npz`` one field and one chunk at a time (so
memory stays bounded by the chunk size; the figures read at most :data:`MAP_POINTS` squared
points of a field), draws the figures and writes ``DIR/sweep.json`` last. All processes must
see ``DIR`` (a shared file system across hosts). Results do not depend on the number of
processes; with another number of devices per process the per-device shards have another
shape, which changes the rounding (differences of about ``1e-10`` of the largest drift at
``eps = delta = 1e-3``, where the drift is a ``1e-6`` fraction of the velocities it averages).

Fields (per point, float64 unless said; units of DESIGN.md §1):

evaluate
    ``drift`` ``V`` (``L omega``), ``power`` ``P`` (``6 pi eta R_char L^2 omega^2``),
    ``efficiency`` ``E = 3 V^2 / P``, ``clearance`` (smallest gap between sphere surfaces over
    the period, ``L``), ``min_arm`` (shortest arm, ``L``), ``drift_asymptotic`` (leading
    order: V-robot ``2 eps^2 delta U(Phi, rho) <l~ phi~_tau>`` times the model's coupling,
    :func:`vswim.analytic.drift`; linear robot :func:`vswim.analytic.linear_drift`).
optimise
    ``value`` (``V`` or ``E``), ``scaled_value`` (``V / (eps^2 delta)`` or
    ``E / (eps^2 delta^2)``), ``drift``, ``power``, ``efficiency``, ``clearance``, ``min_arm``
    of the best start; ``grad_norm`` (of the scaled loss), ``steps`` (int), ``converged``
    (bool: stopped by the gradient or relative-change rule rather than the step limit);
    ``theta`` (phase lag of mode 1) and ``beta`` (amplitude split ``atan2(|phi~|, |l~|)``) of
    the optimal stroke; ``Phi_opt``, ``rho_opt`` where the geometry is optimised; for
    ``stroke = "phase"`` at a given geometry also ``value_asymptotic`` and
    ``theta_asymptotic``, the small-amplitude optimum (drift: ``theta = pi/2``,
    ``V = eps^2 delta U``; efficiency: :func:`vswim.analytic.best_phase_efficiency`).
``feasible`` (bool) marks points whose spheres stay apart and arms positive (and, when
evaluating, where the model dissipates, :func:`vswim.dynamics.is_dissipative`, and the results
are finite); the summary and the figures leave the others out.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import hashlib
import io
import itertools
import json
import math
import os
import secrets
import sys
import time
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.sharding import Mesh, NamedSharding, PartitionSpec

import vswim
from vswim import analytic, objectives
from vswim.config import (
    Config,
    ConfigError,
    _describe,
    _one_line,
    _Table,
    build_optimiser,
    build_problem,
    build_stroke,
    parse_config,
    read_toml,
)
from vswim.dynamics import ModelBreakdownError, StrokeInfeasibleError, is_dissipative, simulate
from vswim.geometry import LinearRobot, VRobot
from vswim.hydrodynamics import MODELS
from vswim.optimise import Optimiser
from vswim.stroke import FourierStroke, harmonic_stroke

__all__ = [
    "AXES",
    "Axis",
    "ChunkReport",
    "NpzFields",
    "SweepResult",
    "SweepSpec",
    "SweepUsageError",
    "add_arguments",
    "command",
    "evaluate_chunk",
    "initialise_distributed",
    "load_result",
    "load_sweep",
    "parse_sweep",
    "run_sweep",
]

#: Numeric axes a sweep may vary (the model is the categorical axis ``model``).
AXES: tuple[str, ...] = ("Phi", "rho", "theta", "eps", "delta")
MODES: tuple[str, ...] = ("evaluate", "optimise")
KINDS: tuple[str, ...] = ("grid", "random")
SCALES: tuple[str, ...] = ("linear", "log")
DEFAULT_CHUNK: dict[str, int] = {"evaluate": 8192, "optimise": 256}

#: Written into every chunk file and sweep.json; bump when the chunk layout changes.
FORMAT = 1

EVALUATE_FIELDS: tuple[str, ...] = (
    "drift", "power", "efficiency", "clearance", "min_arm", "drift_asymptotic", "feasible",
)  # fmt: skip


class SweepUsageError(Exception):
    """The output directory cannot take this sweep (reported as a usage error, exit status 2)."""


# --------------------------------------------------------------------------------------------
# The sweep definition
# --------------------------------------------------------------------------------------------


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
        names = ["value", "scaled_value", "drift", "power", "efficiency", "clearance"]
        names += ["min_arm", "grad_norm", "steps", "converged", "theta", "beta"]
        names += [f"{g}_opt" for g in o.geometry]
        if _phase_reference(self.base):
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
        return {a.name: a.sample(_uniform(self.seed, AXES.index(a.name), index)) for a in self.axes}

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


# --------------------------------------------------------------------------------------------
# Reading a sweep config
# --------------------------------------------------------------------------------------------


class _SweepTable(_Table):
    """A :class:`vswim.config._Table` for ``[sweep]``, ``[sweep.axes]`` and
    ``[sweep.axes.NAME]``: the dotted section is written as TOML writes it (each part is a
    bare key), not quoted as one name."""

    def error(self, key: str | None, reason: str) -> ConfigError:
        """The base class's one-line error, with the section shown as ``[sweep.axes]``."""
        message = str(super().error(key, reason))
        shown = str(super().error(None, "")).removeprefix(f"{self.source}: ").rstrip(": ")
        return ConfigError(message.replace(shown, f"[{self.section}]", 1))


_SWEEP_KEYS = ("mode", "kind", "points", "seed", "chunk", "axes")
_AXIS_KEYS = ("low", "high", "num", "scale")


def _axis(t: _Table, name: str, value: Any, kind: str) -> Axis:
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
            f"{_describe(value)}"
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
        raise ConfigError(f"{source}: must be a table of sections, got {_describe(data)}")
    if "sweep" not in data:
        raise ConfigError(
            f"{source}: [sweep]: missing; a sweep config needs a [sweep] table with "
            "[sweep.axes] (see vswim sweep --help)"
        )
    raw = data["sweep"]
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: [sweep]: must be a table, got {_describe(raw)}")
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
    at.check_keys((*AXES, "model"))
    models = (base.model.hydro,)
    if "model" in axes_raw:
        models = at.get_strings("model", MODELS)
        if not models or len(set(models)) != len(models):
            raise at.error("model", "must list each model once, at least one")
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


def _check_axes(base: Config, mode: str, axes: tuple[Axis, ...], t: _Table) -> None:
    """Which axes apply to the base point's robot, stroke and objective."""
    o = base.objective
    for axis in axes:
        name = axis.name
        if name in ("Phi", "rho") and base.robot.kind != "v":
            raise t.error(name, 'applies only to the V-robot ([robot] kind = "v")')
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


def _check_end(spec: SweepSpec, model: str, axis: Axis, value: float, t: _Table) -> None:
    """Build the robot and stroke at the base point with ``axis = value`` and simulate once:
    the library refuses out-of-range values with a message naming the parameter."""
    base = spec.base
    x = {a.name: np.float64(a.low) for a in spec.axes} | {axis.name: np.float64(value)}
    try:
        robot, stroke, eps = _point(base, _base_coefficients(base), x)
        simulate(robot, stroke, eps=eps, hydro=model, samples=base.model.samples)
    except (StrokeInfeasibleError, ModelBreakdownError):
        pass  # recorded per point (feasible = false), not refused
    except (TypeError, ValueError, FloatingPointError) as err:
        raise t.error(axis.name, f"at {axis.name} = {value!r}: {_one_line(str(err))}") from err


def _check_optimise(spec: SweepSpec, t: _Table) -> None:
    """The base problem and its starting points exist (the base config checked them)."""
    try:
        _starting_points(spec.base, build_problem(spec.base))
    except (TypeError, ValueError) as err:  # pragma: no cover - parse_config checked these
        raise t.error("mode", _one_line(str(err))) from err


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read, parse and validate the sweep config file at ``path`` (see :func:`parse_sweep`).

    Raises:
        ConfigError: the file is missing, unreadable, not TOML, or fails a check.
    """
    return parse_sweep(read_toml(path), str(path))


# --------------------------------------------------------------------------------------------
# One point: evaluate or optimise
# --------------------------------------------------------------------------------------------


def _base_coefficients(base: Config) -> tuple[np.ndarray, np.ndarray]:
    """The ``[stroke]`` initial coefficients ``(C, S)`` as host arrays (computed before any
    tracing: under ``jit`` the library's constructors would return tracers)."""
    stroke = build_stroke(base)
    return np.asarray(stroke.cos), np.asarray(stroke.sin)


def _point(
    base: Config, coefficients: tuple[np.ndarray, np.ndarray], x: Mapping[str, Any]
) -> tuple[VRobot | LinearRobot, FourierStroke, Any]:
    """The robot, stroke and ``eps`` at the base point with the swept coordinates ``x``
    (``coefficients``: :func:`_base_coefficients`)."""
    r = base.robot
    delta = x.get("delta", r.delta)
    if r.kind == "v":
        robot: VRobot | LinearRobot = VRobot(
            Phi=x.get("Phi", r.Phi), rho=x.get("rho", r.rho), delta=delta
        )
    else:
        robot = LinearRobot(delta=delta, radii=np.array(r.radii, dtype=float))
    if "theta" in x:
        first = harmonic_stroke(x["theta"], base.stroke.theta1 or 0.0)
        pad = jnp.zeros((2, base.stroke.modes - 1))
        stroke = FourierStroke(
            cos=jnp.concatenate([first.cos, pad], axis=1),
            sin=jnp.concatenate([first.sin, pad], axis=1),
        )
    else:
        stroke = FourierStroke(cos=coefficients[0], sin=coefficients[1])
    return robot, stroke, x.get("eps", base.stroke.eps)


def _asymptotic_drift(
    robot: VRobot | LinearRobot, stroke: FourierStroke, eps: Any, hydro: str
) -> jax.Array:
    """Leading-order drift in ``eps`` and ``delta`` (eq. V, or Golestanian & Ajdari's)."""
    if isinstance(robot, VRobot):
        return analytic.drift(robot.Phi, robot.rho, robot.delta, eps, stroke, hydro)
    return analytic.linear_drift(robot.radii, robot.delta, eps, stroke, hydro)


def _evaluate_point(base: Config, hydro: str) -> Callable[[dict], dict]:
    """Per-point function of an evaluation sweep: one :func:`vswim.simulate`."""

    coefficients = _base_coefficients(base)

    def point(x: dict[str, jax.Array]) -> dict[str, jax.Array]:
        robot, stroke, eps = _point(base, coefficients, x)
        res = simulate(robot, stroke, eps=eps, hydro=hydro, samples=base.model.samples)
        clearance = jnp.min(res.clearance)
        min_arm = jnp.min(jax.vmap(robot.arm_lengths)(res.shape))
        return {
            "drift": res.drift,
            "power": res.power,
            "efficiency": res.efficiency,
            "clearance": clearance,
            "min_arm": min_arm,
            "drift_asymptotic": _asymptotic_drift(robot, stroke, eps, hydro),
            "feasible": (clearance > 0)
            & (min_arm > 0)
            & is_dissipative(res)
            & jnp.isfinite(res.drift)
            & jnp.isfinite(res.power),
        }

    return point


def _phase_reference(base: Config) -> bool:
    """Whether the small-amplitude optimum is known per point in closed form (phase problem
    of the V-robot at a given geometry, drift or efficiency)."""
    o = base.objective
    return (
        base.robot.kind == "v"
        and o.stroke == "phase"
        and not o.geometry
        and o.kind in ("drift", "efficiency")
    )


def _starting_points(base: Config, problem: objectives.Problem) -> dict[str, jax.Array]:
    """The starts of ``vswim run``: start 0 from the ``[stroke]`` initial stroke, starts
    ``1..S-1`` random (``jax.random.key([stroke] seed)``); leading axis ``S``. The same at
    every point (the unconstrained parameters do not depend on the swept values)."""
    first = objectives.initial_parameters(problem, build_stroke(base))
    params = jax.tree_util.tree_map(lambda v: jnp.asarray(v)[None], first)
    starts = base.optimiser.starts
    if starts > 1:
        key = jax.random.key(base.stroke.seed)
        rest = objectives.random_parameters(problem, key, starts - 1)
        params = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a, b]), params, rest)
    return jax.tree_util.tree_map(np.asarray, params)


def _strong(tree: Any) -> Any:
    """``tree`` without weak types (a ``while_loop`` carry must keep its types)."""
    return jax.tree_util.tree_map(
        lambda v: jax.lax.convert_element_type(v, jnp.result_type(v)), tree
    )


class _Descent(NamedTuple):
    step: jax.Array
    params: Any
    state: Any
    value: jax.Array
    grad: Any
    quiet: jax.Array
    stalls: jax.Array
    done: jax.Array
    converged: jax.Array


def _descend(problem: objectives.Problem, params: Any, opt: Optimiser) -> _Descent:
    """Minimise :func:`vswim.objectives.loss` from ``params`` inside one ``while_loop``.

    The rules of :func:`vswim.optimise.optimise`, for one start: optax L-BFGS (zoom line
    search) or Adam; an update that lands on a non-finite or infeasible iterate is refused and
    the start stops at its last good iterate; an L-BFGS update that goes uphill restarts the
    method, a second one in a row ends the start (converged: no descent direction found); a
    start converges when ``|grad| <= gtol`` or the loss changed by at most ``rtol``
    (relative) over ``patience`` steps in a row; at most ``steps`` updates.
    """
    transform = opt.transformation()
    lbfgs = opt.name == "lbfgs"
    value_fn = functools.partial(objectives.loss, problem)

    def measure(p):
        def scaled(q):
            ev = objectives.evaluate(problem, q)
            return ev.loss, ev

        (value, ev), grad = jax.value_and_grad(scaled, has_aux=True)(p)
        return value, grad, _acceptable(value, grad, ev)

    value, grad, ok = measure(params)
    small = optax.tree.norm(grad) <= opt.gtol
    zero = jnp.zeros((), dtype=jnp.int64)
    start = _Descent(
        zero, params, _strong(transform.init(params)), value, grad, zero, zero, ~ok | small, small
    )

    def body(c: _Descent) -> _Descent:
        if lbfgs:
            updates, state = transform.update(
                c.grad, c.state, c.params, value=c.value, grad=c.grad, value_fn=value_fn
            )
        else:
            updates, state = transform.update(c.grad, c.state, c.params)
        params = optax.apply_updates(c.params, updates)
        if lbfgs:
            value = optax.tree.get(state, "value")
            grad = optax.tree.get(state, "grad")
            ok = _acceptable(value, grad, objectives.evaluate(problem, params))
        else:
            value, grad, ok = measure(params)
        downhill = (value <= c.value + 1e-13 * jnp.abs(c.value)) | (not lbfgs)
        move = ok & downhill
        restart = ok & ~downhill
        state = _tree_where(restart, _strong(transform.init(c.params)), _strong(state))
        stalls = jnp.where(restart, c.stalls + 1, 0)
        change = jnp.abs(value - c.value) <= opt.rtol * jnp.abs(value)
        quiet = jnp.where(move & change, c.quiet + 1, 0)
        gnorm = optax.tree.norm(grad)
        converged = (stalls >= 2) | (move & ((gnorm <= opt.gtol) | (quiet >= opt.patience)))
        return _Descent(
            c.step + 1,
            _tree_where(move, params, c.params),
            _tree_where(move | restart, state, c.state),
            jnp.where(move, value, c.value),
            _tree_where(move, grad, c.grad),
            quiet,
            stalls,
            ~ok | converged,
            converged,
        )

    return jax.lax.while_loop(lambda c: (c.step < opt.steps) & ~c.done, body, start)


def _acceptable(value: jax.Array, grad: Any, ev: objectives.Evaluation) -> jax.Array:
    """A finite loss and gradient, spheres apart and arms positive."""
    finite = jnp.isfinite(value) & jnp.isfinite(optax.tree.norm(grad))
    return finite & (ev.clearance > 0) & (ev.min_arm > 0)


def _tree_where(mask: jax.Array, new: Any, old: Any) -> Any:
    return jax.tree_util.tree_map(lambda a, b: jnp.where(mask, a, b), new, old)


def _mode_one(stroke: FourierStroke) -> tuple[jax.Array, jax.Array]:
    """Phase lag ``theta`` in ``[0, 2 pi)`` of mode 1's second coordinate behind its first
    (``q~_i = a_i cos(tau + phase_i)``) and the split ``beta = atan2(a_2, a_1)``."""
    c, s = stroke.cos[:, 0], stroke.sin[:, 0]
    phases = jnp.arctan2(-s, c)
    theta = jnp.mod(phases[0] - phases[1], 2.0 * jnp.pi)
    return theta, jnp.arctan2(jnp.hypot(c[1], s[1]), jnp.hypot(c[0], s[0]))


def _optimise_point(base: Config, hydro: str) -> Callable[[dict], dict]:
    """Per-point function of an optimisation sweep: every start descended at once, the best
    feasible one reported (see :func:`_descend`)."""
    problem0 = dataclasses.replace(build_problem(base), hydro=hydro)  # checked, concrete
    starts = _starting_points(base, problem0)
    opt = build_optimiser(base)
    o = base.objective
    coefficients = _base_coefficients(base)

    def point(x: dict[str, jax.Array]) -> dict[str, jax.Array]:
        robot, stroke, eps = _point(base, coefficients, x)
        # the swept values replace the base problem's leaves (a pytree rebuilt by JAX: no
        # constructor runs on tracers)
        new = {".eps": eps, ".fixed_stroke.cos": stroke.cos, ".fixed_stroke.sin": stroke.sin}
        new |= {f".robot.{f.name}": getattr(robot, f.name) for f in dataclasses.fields(robot)}
        problem = jax.tree_util.tree_map_with_path(
            lambda path, leaf: jnp.asarray(new.get(jax.tree_util.keystr(path), leaf)), problem0
        )
        runs = jax.vmap(lambda p: _descend(problem, p, opt))(starts)
        ev = jax.vmap(lambda p: objectives.evaluate(problem, p))(runs.params)
        good = (ev.clearance > 0) & (ev.min_arm > 0) & jnp.isfinite(ev.loss)
        best = jnp.argmin(jnp.where(good, ev.loss, jnp.inf))
        pick = functools.partial(jax.tree_util.tree_map, lambda v: v[best])
        e, params = pick(ev), pick(runs.params)
        best_robot, best_stroke = objectives.decode(problem, params)
        theta, beta = _mode_one(best_stroke)
        out = {
            "value": e.value,
            "scaled_value": e.value / problem.scale,
            "drift": e.drift,
            "power": e.power,
            "efficiency": e.efficiency,
            "clearance": e.clearance,
            "min_arm": e.min_arm,
            "grad_norm": optax.tree.norm(pick(runs.grad)),
            "steps": pick(runs.step),
            "converged": pick(runs.converged),
            "theta": theta,
            "beta": beta,
        }
        for g in o.geometry:
            out[f"{g}_opt"] = getattr(best_robot, g)
        if _phase_reference(base):
            Phi, rho, delta = robot.Phi, robot.rho, robot.delta
            if o.kind == "drift":
                out["value_asymptotic"] = analytic.harmonic_drift(
                    Phi, rho, delta, eps, jnp.pi / 2, hydro
                )
                out["theta_asymptotic"] = jnp.full_like(theta, jnp.pi / 2)
            else:
                th, value = analytic.best_phase_efficiency(Phi, rho, delta, eps, hydro)
                out["value_asymptotic"], out["theta_asymptotic"] = value, th
        out["feasible"] = good[best]
        return out

    return point


# --------------------------------------------------------------------------------------------
# Chunks: sharded evaluation, atomic files
# --------------------------------------------------------------------------------------------


@functools.cache
def _mesh(devices: tuple[jax.Device, ...]) -> Mesh:
    return Mesh(np.array(devices), ("points",))


def _compiled(spec: SweepSpec, hydro: str, devices: tuple[jax.Device, ...]):
    """``jit(vmap(point))`` with inputs and outputs sharded over ``devices`` along the points."""
    sharding = NamedSharding(_mesh(devices), PartitionSpec("points"))
    make = _evaluate_point if spec.mode == "evaluate" else _optimise_point
    fn = jax.jit(jax.vmap(make(spec.base, hydro)), in_shardings=sharding, out_shardings=sharding)
    return fn, sharding


def _padded_size(chunk: int, devices: int) -> int:
    """Every chunk is evaluated at this fixed size (one compilation), a multiple of the device
    count so that each device gets an equal shard."""
    return -(-chunk // devices) * devices


def evaluate_chunk(
    spec: SweepSpec, c: int, devices: Sequence[jax.Device] | None = None
) -> dict[str, np.ndarray]:
    """The fields of chunk ``c`` (each of shape ``(n,)``, ``n`` its points), computed on
    ``devices`` (default ``jax.local_devices()``). Synchronous; :func:`run_sweep` overlaps
    the host work of one chunk with the device work of the next."""
    devs = tuple(devices) if devices is not None else tuple(jax.local_devices())
    evaluator = _Evaluator(spec, devs)
    return evaluator.finish(evaluator.launch(c))


class _Pending(NamedTuple):
    chunk: int
    n: int
    outputs: dict[str, jax.Array]


class _Evaluator:
    """Compiles the per-model programs ahead of time, then launches chunks asynchronously
    (JAX's dispatch returns before the work is done)."""

    def __init__(self, spec: SweepSpec, devices: tuple[jax.Device, ...]) -> None:
        self.spec, self.devices = spec, devices
        # a sweep smaller than a chunk is not padded up to one
        self.size = _padded_size(min(spec.chunk, spec.points), len(devices))
        started = time.perf_counter()
        self.programs = {}
        for model in spec.models:
            fn, sharding = _compiled(spec, model, devices)
            shapes = {
                name: jax.ShapeDtypeStruct((self.size,), jnp.float64, sharding=sharding)
                for name in spec.names
            }
            self.programs[model] = (fn.lower(shapes).compile(), sharding)
        self.compile_seconds = time.perf_counter() - started

    def launch(self, c: int) -> _Pending:
        m, start, stop = self.spec.chunk_range(c)
        program, sharding = self.programs[self.spec.models[m]]
        coords = self.spec.coordinates(start, stop)
        # pad by repeating the last point: valid inputs, results dropped
        padded = {k: np.pad(v, (0, self.size - (stop - start)), mode="edge")
                  for k, v in coords.items()}  # fmt: skip
        return _Pending(c, stop - start, program(jax.device_put(padded, sharding)))

    def finish(self, pending: _Pending) -> dict[str, np.ndarray]:
        return {k: np.asarray(v)[: pending.n] for k, v in pending.outputs.items()}


def _chunk_path(out: Path, c: int) -> Path:
    return out / "chunks" / f"chunk_{c:06d}.npz"


def _npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """An uncompressed ``.npz`` with fixed timestamps (byte-identical for identical arrays)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for name, array in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with archive.open(info, "w", force_zip64=True) as handle:
                np.lib.format.write_array(handle, np.asarray(array, order="C"), allow_pickle=False)
    return buffer.getvalue()


class _AtomicFile:
    """A file written next to ``path`` and renamed onto it on success (never a partial file)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")

    def __enter__(self) -> io.BufferedWriter:
        self.handle = open(self.tmp, "xb")
        return self.handle

    def __exit__(self, kind: type | None, value: object, traceback: object) -> None:
        self.handle.close()
        if kind is None:
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)


def _write_chunk(
    out: Path, spec: SweepSpec, fingerprint: str, c: int, fields: Mapping[str, np.ndarray]
) -> None:
    m, start, stop = spec.chunk_range(c)
    meta = {"fingerprint": np.array(fingerprint), "chunk": np.array(c),
            "model": np.array(m), "start": np.array(start), "stop": np.array(stop)}  # fmt: skip
    with _AtomicFile(_chunk_path(out, c)) as handle:
        handle.write(_npz_bytes(meta | fields))


def _chunk_done(out: Path, spec: SweepSpec, fingerprint: str, c: int) -> bool:
    """Whether chunk ``c`` has a complete file of this sweep (a file of another sweep, or an
    unreadable one, counts as not done and is overwritten)."""
    path = _chunk_path(out, c)
    if not path.exists():
        return False
    _, start, stop = spec.chunk_range(c)
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["fingerprint"]) != fingerprint:
                return False
            return all(data[f].shape == (stop - start,) for f in spec.fields)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError):
        return False


# --------------------------------------------------------------------------------------------
# Processes: jax.distributed
# --------------------------------------------------------------------------------------------


def initialise_distributed(
    coordinator: str | None = None,
    num_processes: int | None = None,
    process_id: int | None = None,
    auto: bool = False,
) -> tuple[int, int]:
    """Start :mod:`jax.distributed` when asked and return ``(process index, process count)``.

    Asked means: any of ``coordinator``, ``num_processes``, ``process_id`` given, or the
    environment variables ``JAX_COORDINATOR_ADDRESS``, ``JAX_NUM_PROCESSES``,
    ``JAX_PROCESS_ID`` set, or ``auto`` (then JAX detects Slurm, Open MPI and the like). Must
    run before JAX creates any array. Without any of these, one process.

    Raises:
        SweepUsageError: :func:`jax.distributed.initialize` refused (e.g. ``auto`` outside a
            cluster it knows, or an incomplete set of arguments).
    """
    env = os.environ
    coordinator = coordinator or env.get("JAX_COORDINATOR_ADDRESS") or None
    if num_processes is None and env.get("JAX_NUM_PROCESSES"):
        num_processes = int(env["JAX_NUM_PROCESSES"])
    if process_id is None and env.get("JAX_PROCESS_ID"):
        process_id = int(env["JAX_PROCESS_ID"])
    asked = auto or any(v is not None for v in (coordinator, num_processes, process_id))
    if asked and not jax.distributed.is_initialized():
        try:
            jax.distributed.initialize(
                coordinator_address=coordinator, num_processes=num_processes,
                process_id=process_id,
            )  # fmt: skip
        except (ValueError, RuntimeError) as err:
            message = f"jax.distributed.initialize failed: {_one_line(str(err))}"
            raise SweepUsageError(message) from err
    return jax.process_index(), jax.process_count()


def _barrier(name: str) -> None:
    """Wait for every process (a no-op for one)."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        multihost_utils.sync_global_devices(name)


# --------------------------------------------------------------------------------------------
# Running a sweep
# --------------------------------------------------------------------------------------------


class ChunkReport(NamedTuple):
    """What :func:`run_sweep` tells its ``progress`` callback after each chunk it computes.

    Attributes:
        chunk: the chunk index; model: its model; points: its points.
        seconds: wall time since the previous chunk finished (or since the start).
        rate: ``points / seconds``.
        done, todo: points computed by this process so far, and in all this run.
        process: this process's index.
        chunks: total number of chunks of the sweep.
        elapsed: seconds since this process started computing.
    """

    chunk: int
    model: str
    points: int
    seconds: float
    rate: float
    done: int
    todo: int
    process: int
    chunks: int
    elapsed: float


class SweepResult(NamedTuple):
    """An assembled sweep (see :func:`load_result`).

    Attributes:
        fields: every per-point field, shape ``spec.shape`` (random sweeps also hold the
            coordinates as fields named after the axes), read from sweep.npz on lookup.
        axes: grid values of each numeric axis (empty for a random sample).
        models: the model of each block (the leading axis of every field).
        description: the contents of sweep.json.
    """

    fields: Mapping[str, np.ndarray]
    axes: dict[str, np.ndarray]
    models: tuple[str, ...]
    description: dict[str, Any]


def _existing_chunks(out: Path) -> list[Path]:
    return sorted((out / "chunks").glob("chunk_*.npz")) if (out / "chunks").is_dir() else []


def _prepare(out: Path, spec: SweepSpec, fingerprint: str, resume: bool) -> None:
    """Refuse an output directory that holds another sweep, or finished chunks without
    ``resume`` (run by every process before any writes, so that all agree)."""
    if out.exists() and not out.is_dir():
        raise SweepUsageError(f"--out {str(out)!r} exists and is not a directory")
    marker = out / "chunks" / "spec.json"
    chunks = _existing_chunks(out)
    if marker.exists() and chunks:
        try:
            theirs = json.loads(marker.read_text()).get("fingerprint")
        except (OSError, ValueError):
            theirs = None
        if theirs != fingerprint:
            raise SweepUsageError(
                f"{str(out)!r} holds the chunks of another sweep (its config, axes or chunk "
                "size differ); choose another --out"
            )
    if chunks and not resume:
        raise SweepUsageError(
            f"{str(out)!r} already holds {len(chunks)} finished chunk(s) of this sweep; pass "
            "--resume to continue it, or choose another --out"
        )


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike[str],
    *,
    resume: bool = False,
    figures: bool = True,
    progress: Callable[[ChunkReport], None] | None = None,
    devices: Sequence[jax.Device] | None = None,
) -> SweepResult | None:
    """Compute every chunk of ``spec`` that is not done, then (process 0) assemble.

    Each process computes the chunks ``c`` with ``c % jax.process_count() ==
    jax.process_index()`` on ``devices`` (default: its local devices), writes each
    atomically to ``out/chunks/``, and waits for the others; process 0 then writes
    ``out/sweep.npz``, the figures (``figures=True``) and ``out/sweep.json``, and returns the
    :class:`SweepResult`; the other processes return ``None``.

    Raises:
        SweepUsageError: ``out`` holds another sweep, or finished chunks and not ``resume``.
        OSError: a file cannot be written.
    """
    out = Path(out)
    fingerprint = spec.fingerprint()
    process, processes = jax.process_index(), jax.process_count()
    devs = tuple(devices) if devices is not None else tuple(jax.local_devices())
    _prepare(out, spec, fingerprint, resume)
    if process == 0:
        (out / "chunks").mkdir(parents=True, exist_ok=True)
        marker = {"fingerprint": fingerprint, "format": FORMAT, "sweep": spec.to_dict()}
        with _AtomicFile(out / "chunks" / "spec.json") as handle:
            handle.write((json.dumps(marker, indent=2) + "\n").encode())
    _barrier("vswim-sweep-start")
    mine = [c for c in range(process, spec.chunks, processes)]
    todo = [c for c in mine if not (resume and _chunk_done(out, spec, fingerprint, c))]
    started = time.perf_counter()
    computed, compiling = _compute(spec, out, fingerprint, todo, devs, process, progress)
    seconds = time.perf_counter() - started - compiling
    stats = {"process": process, "chunks": len(todo), "points": computed, "seconds": seconds,
             "compile_seconds": compiling}  # fmt: skip
    _barrier("vswim-sweep-done")
    if process != 0:
        return None
    missing = [c for c in range(spec.chunks) if not _chunk_done(out, spec, fingerprint, c)]
    if missing:
        raise OSError(f"chunk files missing or unreadable in {out / 'chunks'}: {missing[:5]}")
    for stale in (out / "chunks").glob(".chunk_*.tmp"):  # torn writes of interrupted runs
        stale.unlink(missing_ok=True)
    return _assemble(spec, out, fingerprint, figures, stats, processes, len(devs))


def _compute(
    spec: SweepSpec,
    out: Path,
    fingerprint: str,
    todo: list[int],
    devices: tuple[jax.Device, ...],
    process: int,
    progress: Callable[[ChunkReport], None] | None,
) -> tuple[int, float]:
    """Evaluate the chunks ``todo`` in order, one launched ahead of the one being written;
    return the points computed and the seconds spent compiling (before the first chunk)."""
    if not todo:
        return 0, 0.0
    evaluator = _Evaluator(spec, devices)
    total = sum(spec.chunk_range(c)[2] - spec.chunk_range(c)[1] for c in todo)
    start = last = time.perf_counter()
    done = 0
    pending = evaluator.launch(todo[0])
    for k in range(len(todo)):
        current = pending
        if k + 1 < len(todo):  # queued behind the current one: its inputs made meanwhile
            pending = evaluator.launch(todo[k + 1])
        fields = evaluator.finish(current)
        _write_chunk(out, spec, fingerprint, current.chunk, fields)
        now = time.perf_counter()
        done += current.n
        if progress is not None:
            model = spec.models[spec.chunk_range(current.chunk)[0]]
            seconds = now - last
            rate = current.n / seconds if seconds > 0 else math.inf
            progress(ChunkReport(current.chunk, model, current.n, seconds, rate, done, total,
                                 process, spec.chunks, now - start))  # fmt: skip
        last = now
    return done, evaluator.compile_seconds


# --------------------------------------------------------------------------------------------
# Assembly: sweep.npz streamed chunk by chunk, figures, sweep.json
# --------------------------------------------------------------------------------------------


def _chunk_field(out: Path, c: int, name: str) -> np.ndarray:
    with np.load(_chunk_path(out, c), allow_pickle=False) as data:
        return data[name]


def _stream_npz(path: Path, spec: SweepSpec, out: Path, extra: Mapping[str, np.ndarray]) -> None:
    """Write sweep.npz one field at a time, each from the chunks in order: nothing larger
    than a chunk is held in memory. Uncompressed, fixed timestamps: byte-identical for
    identical results."""
    with _AtomicFile(path) as handle, zipfile.ZipFile(handle, "w", zipfile.ZIP_STORED) as zf:
        for name in spec.fields:
            dtype = _chunk_field(out, 0, name).dtype
            _stream_entry(zf, name, dtype, spec.shape,
                          (_chunk_field(out, c, name) for c in range(spec.chunks)))  # fmt: skip
        if spec.kind == "random":
            for axis in spec.axes:
                parts = (spec.coordinates(*spec.chunk_range(c)[1:])[axis.name]
                         for c in range(spec.chunks))  # fmt: skip
                _stream_entry(zf, axis.name, np.dtype(np.float64), spec.shape, parts)
        for name, array in extra.items():
            _stream_entry(zf, name, array.dtype, array.shape, iter([array]))


def _stream_entry(
    zf: zipfile.ZipFile, name: str, dtype: np.dtype, shape: tuple[int, ...], parts: Iterable[Any]
) -> None:
    info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
    header = {"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)), "fortran_order": False,
              "shape": tuple(shape)}  # fmt: skip
    written = 0
    with zf.open(info, "w", force_zip64=True) as entry:
        np.lib.format.write_array_header_2_0(entry, header)
        for part in parts:
            part = np.ascontiguousarray(part, dtype=dtype)
            entry.write(part.tobytes())
            written += part.size
    if written != math.prod(shape):  # pragma: no cover - guarded by _chunk_done
        raise OSError(f"{name}: wrote {written} values for shape {shape}")


def _versions() -> dict[str, str]:
    return {"vswim": vswim.__version__, "jax": jax.__version__, "numpy": np.__version__,
            "optax": optax.__version__}  # fmt: skip


#: Fields and what they are, for sweep.json.
_FIELD_DOC = {
    "drift": "V = <U_x>, L omega",
    "power": "P = <-sum F . v>, 6 pi eta R_char L^2 omega^2",
    "efficiency": "E = 3 V^2 / P",
    "clearance": "smallest gap between sphere surfaces over the period, L",
    "min_arm": "shortest arm over the period, L",
    "drift_asymptotic": "leading-order drift (analytic), L omega",
    "feasible": "spheres apart, arms positive (evaluate: model dissipative, finite) (bool)",
    "value": "optimised objective (V or E), unscaled",
    "scaled_value": "V / (eps^2 delta) or E / (eps^2 delta^2)",
    "grad_norm": "gradient norm of the scaled loss at the best start",
    "steps": "updates taken by the best start (int)",
    "converged": "stopped by the gradient or relative-change rule (bool)",
    "theta": "phase lag of mode 1 of the optimal stroke, rad",
    "beta": "amplitude split atan2(|phi~|, |l~|) of mode 1",
    "Phi_opt": "optimised Phi, rad",
    "rho_opt": "optimised rho",
    "value_asymptotic": "small-amplitude optimum of the objective (analytic)",
    "theta_asymptotic": "small-amplitude optimal theta (analytic), rad",
}


def main_field(spec: SweepSpec) -> str:
    """The field whose extrema a sweep reports: the drift, or the optimised objective."""
    return "drift" if spec.mode == "evaluate" else "scaled_value"


def _scaled_label(spec: SweepSpec) -> str:
    if spec.mode == "optimise" and spec.base.objective.kind == "efficiency":
        return "E / (eps^2 delta^2)"
    return "V / (eps^2 delta)"


def _natural_unit(spec: SweepSpec, coords: Mapping[str, np.ndarray], n: int) -> np.ndarray:
    """``eps^2 delta`` at each point: the drift's natural unit (DESIGN.md §3)."""
    eps = coords.get("eps", np.full(n, spec.base.stroke.eps))
    delta = coords.get("delta", np.full(n, spec.base.robot.delta))
    return eps**2 * delta


def _gather(out: Path, spec: SweepSpec, m: int, name: str, index: np.ndarray) -> np.ndarray:
    """Field ``name`` at the flat points ``index`` of model block ``m``, read chunk by chunk
    (memory: the chunk and the result)."""
    index = np.asarray(index, dtype=np.int64)
    flat = index.ravel()
    which = flat // spec.chunk
    result: np.ndarray | None = None
    for k in np.unique(which):
        data = _chunk_field(out, m * spec.chunks_per_model + int(k), name)
        if result is None:
            result = np.empty(flat.shape, dtype=data.dtype)
        sel = which == k
        result[sel] = data[flat[sel] - int(k) * spec.chunk]
    assert result is not None
    return result.reshape(index.shape)


def _scaled_main(spec: SweepSpec, out: Path, m: int, index: np.ndarray) -> np.ndarray:
    """The main field in natural units at the points ``index``; NaN where infeasible."""
    value = _gather(out, spec, m, main_field(spec), index).astype(float)
    if spec.mode == "evaluate":
        coords = spec.coordinates_at(index.ravel())
        value = value / _natural_unit(spec, coords, index.size).reshape(index.shape)
    ok = _gather(out, spec, m, "feasible", index)
    return np.where(ok & np.isfinite(value), value, np.nan)


def _parabola(t: np.ndarray, f: np.ndarray) -> tuple[float, float] | None:
    """Vertex ``(t*, f(t*))`` of the parabola through three points, if it lies between the
    outer two (an extremum inside the bracket)."""
    (t0, t1, t2), (f0, f1, f2) = t, f
    d01, d12 = (f1 - f0) / (t1 - t0), (f2 - f1) / (t2 - t1)
    curvature = (d12 - d01) / (t2 - t0)
    if not np.isfinite(curvature) or curvature == 0:
        return None
    slope = d01 + curvature * (t1 - t0)  # derivative at t1 of the parabola
    vertex = t1 - slope / (2.0 * curvature)
    if not t0 <= vertex <= t2:
        return None
    return float(vertex), float(f1 - slope**2 / (4.0 * curvature))


def _refine(spec: SweepSpec, out: Path, m: int, index: int) -> dict[str, Any] | None:
    """A grid extremum refined by a parabola along each axis through the point and its two
    neighbours (in the axis's own scale, log for a log axis; cross terms neglected)."""
    grids = [a.grid() for a in spec.axes]
    shape = tuple(len(g) for g in grids)
    multi = np.unravel_index(index, shape)
    f1 = float(_scaled_main(spec, out, m, np.array([index]))[0])
    at: dict[str, float] = {}
    value = f1
    for k, (axis, g) in enumerate(zip(spec.axes, grids, strict=True)):
        i = int(multi[k])
        at[axis.name] = float(g[i])
        if not 0 < i < len(g) - 1:
            continue
        near = []
        for j in (i - 1, i + 1):
            pos = list(multi)
            pos[k] = j
            near.append(int(np.ravel_multi_index(tuple(pos), shape)))
        fm, fp = _scaled_main(spec, out, m, np.array(near))
        t = np.log(g[i - 1 : i + 2]) if axis.scale == "log" else g[i - 1 : i + 2]
        top = _parabola(t, np.array([fm, f1, fp]))
        if top is not None:
            at[axis.name] = float(np.exp(top[0]) if axis.scale == "log" else top[0])
            value += top[1] - f1
    return {"value": value, "at": at}


def _summary(spec: SweepSpec, out: Path) -> list[dict[str, Any]]:
    """Per model: the extrema of the main field in natural units over the feasible points,
    where they are (grid: also refined between grid points), and the infeasible count; read
    chunk by chunk."""
    rows = []
    for m, model in enumerate(spec.models):
        best = {"max": (-math.inf, -1), "min": (math.inf, -1)}
        infeasible = 0
        for k in range(spec.chunks_per_model):
            _, start, stop = spec.chunk_range(m * spec.chunks_per_model + k)
            value = _scaled_main(spec, out, m, np.arange(start, stop))
            infeasible += int(np.sum(np.isnan(value)))
            if np.all(np.isnan(value)):
                continue
            i, j = int(np.nanargmax(value)), int(np.nanargmin(value))
            if value[i] > best["max"][0]:
                best["max"] = (float(value[i]), start + i)
            if value[j] < best["min"][0]:
                best["min"] = (float(value[j]), start + j)
        row: dict[str, Any] = {"model": model, "field": main_field(spec)}
        row |= {"scaled": _scaled_label(spec), "infeasible": infeasible}
        for key, (value, index) in best.items():
            if index < 0:
                continue
            at = {k: float(v[0]) for k, v in spec.coordinates_at(np.array([index])).items()}
            row[key] = {"value": value, "at": at}
            if spec.kind == "grid":
                row[key]["refined"] = _refine(spec, out, m, index)
        rows.append(row)
    return rows


# --- figures ---------------------------------------------------------------------------------

#: Largest number of points drawn along one axis of a map (a finer grid is strided).
MAP_POINTS = 1000
#: Largest number of points of a random sample drawn in a scatter plot.
SCATTER_POINTS = 200_000

_AXIS_LABELS = {
    "Phi": r"mean half-angle between the arms $\Phi$ [rad]",
    "rho": r"radius ratio $\rho = R_1 / R_0$",
    "theta": r"phase lag $\theta$ of the harmonic stroke [rad]",
    "eps": r"stroke amplitude $\varepsilon$",
    "delta": r"sphere size $\delta = 3 R_\mathrm{char} / (2L)$",
}
_SYMBOLS = {"Phi": r"$\Phi$", "rho": r"$\rho$", "theta": r"$\theta$", "eps": r"$\varepsilon$",
            "delta": r"$\delta$"}  # fmt: skip
_PAPER_DRIFT = (  # DESIGN.md §3, the paper's printed values (paper model, theta = pi/2)
    (math.pi / 2, 0.27, "*", "gold",
     r"max $V = 0.47\,\varepsilon^2\delta$ at $\Phi = \pi/2$, $\rho = 0.27$"),
    (0.69, 1.65, "v", "cyan",
     r"min $V = -0.26\,\varepsilon^2\delta$ at $\Phi = 0.69$, $\rho = 1.65$ (and mirror)"),
    (math.pi - 0.69, 1.65, "v", "cyan", None),
)  # fmt: skip
_PAPER_EFFICIENCY = (
    (math.pi / 2, 0.15, "*", "gold",
     r"max $E = 0.89\,\varepsilon^2\delta^2$ at $\Phi = \pi/2$, $\rho = 0.15$"),
)  # fmt: skip


class _Plane(NamedTuple):
    """The points a figure shows: flat indices within a model block, and what they are."""

    index: np.ndarray  # (ny, nx) for a map, (n,) for a line or a scatter
    axes: tuple[str, ...]  # the axes drawn: (x, y) for a map, (x,) for a line
    values: tuple[np.ndarray, ...]  # their grid values (grid) or coordinates (random)
    fixed: dict[str, float]  # other axes with several values, at their middle value


def _plane(spec: SweepSpec) -> _Plane | None:
    """The first two axes with several values as a map (strided to :data:`MAP_POINTS` per
    axis), one as a line; other varying axes at their middle value. ``None``: nothing varies."""
    if spec.kind == "random":
        n = min(spec.points, SCATTER_POINTS)
        index = np.arange(n, dtype=np.int64)
        coords = spec.coordinates_at(index)
        names = spec.names[:2]
        return _Plane(index, names, tuple(coords[a] for a in names), {})
    grids = [a.grid() for a in spec.axes]
    shape = tuple(len(g) for g in grids)
    varying = [k for k, n in enumerate(shape) if n > 1]
    if not varying:
        return None
    drawn = varying[:2]
    picks: list[np.ndarray] = []
    for k, n in enumerate(shape):
        if k in drawn:  # strided, the last value kept so that the map spans the axis
            picks.append(np.unique(np.append(np.arange(0, n, -(-n // MAP_POINTS)), n - 1)))
        else:
            picks.append(np.array([n // 2]))
    mesh = np.meshgrid(*picks, indexing="ij")
    flat = np.ravel_multi_index(tuple(mesh), shape).reshape([len(picks[k]) for k in drawn])
    if len(drawn) == 2:
        flat = flat.T  # rows: y (the second drawn axis), columns: x
    fixed = {spec.axes[k].name: float(grids[k][shape[k] // 2])
             for k in varying[2:]}  # fmt: skip
    return _Plane(
        flat,
        tuple(spec.axes[k].name for k in drawn),
        tuple(grids[k][picks[k]] for k in drawn),
        fixed,
    )


def _paper_marks(plane: _Plane, table: tuple) -> list:
    """The paper's extrema, where the figure's axes are ``(Phi, rho)`` and they lie inside."""
    from vswim.plots import SweepMark

    if plane.axes not in (("Phi", "rho"), ("rho", "Phi")) or len(plane.values) != 2:
        return []
    (x0, x1), (y0, y1) = ((float(np.min(v)), float(np.max(v))) for v in plane.values)
    marks = []
    for phi, rho, marker, colour, label in table:
        x, y = (phi, rho) if plane.axes[0] == "Phi" else (rho, phi)
        if x0 <= x <= x1 and y0 <= y <= y1:
            text = None if label is None else f"paper: {label}"
            marks.append(SweepMark(x, y, text or "_mirror", marker, colour))
    return marks


def _own_marks(plane: _Plane, z: np.ndarray, which: tuple[str, ...]) -> list:
    """This sweep's own extrema of ``z`` on the figure."""
    from vswim.plots import SweepMark

    marks = []
    if not np.any(np.isfinite(z)) or len(plane.values) != 2:
        return marks
    for key in which:
        flat = int(np.nanargmax(z) if key == "max" else np.nanargmin(z))
        if plane.index.ndim == 2:
            j, i = np.unravel_index(flat, z.shape)
            x, y = float(plane.values[0][i]), float(plane.values[1][j])
        else:
            x, y = float(plane.values[0][flat]), float(plane.values[1][flat])
        at = ", ".join(f"{_SYMBOLS[n]} = {v:.4g}" for n, v in zip(plane.axes, (x, y), strict=True))
        marker, colour = ("P", "white") if key == "max" else ("X", "white")
        marks.append(SweepMark(x, y, f"this sweep: {key} {z.flat[flat]:.4g} at {at}", marker,
                               colour))  # fmt: skip
    return marks


def _angle(value: float) -> str:
    """An angle as mathtext: ``pi/2`` and the like when it is one, else 4 digits."""
    for k, text in ((6, r"\pi/2"), (2, r"\pi/6"), (3, r"\pi/4"), (4, r"\pi/3"), (12, r"\pi")):
        if abs(value - k * math.pi / 12) < 1e-12:
            return f"${text}$"
    return f"{value:.4g}"


def _subtitle(spec: SweepSpec, model: str, plane: _Plane) -> str:
    b = spec.base
    parts = [f"{model} model"]
    if b.robot.kind == "v":
        for name in ("Phi", "rho"):
            if name not in spec.names:
                value = getattr(b.robot, name)
                text = _angle(value) if name == "Phi" else f"{value:.4g}"
                parts.append(f"{_SYMBOLS[name]} = {text}")
    else:
        parts.append("linear robot")
    for name, value in (("eps", b.stroke.eps), ("delta", b.robot.delta)):
        if name not in spec.names:
            parts.append(f"{_SYMBOLS[name]} = {value:.3g}")
    fixed_stroke = spec.mode == "evaluate" or b.objective.stroke == "fixed"
    if b.stroke.initial == "harmonic" and "theta" not in spec.names and fixed_stroke:
        parts.append(f"harmonic stroke {_SYMBOLS['theta']} = {_angle(b.stroke.theta or 0.0)}")
    if spec.mode == "optimise":
        o = b.objective
        parts.append(f"best {o.kind}, {o.stroke} stroke, {b.optimiser.starts} start(s)")
    parts.append(f"{b.model.samples} samples")
    for name, value in plane.fixed.items():
        parts.append(f"{_SYMBOLS[name]} = {value:.4g} (middle of its axis)")
    shape = "x".join(str(n) for n in spec.shape[1:]) if spec.kind == "grid" else spec.points
    parts.append(f"{shape} points" + (" (strided)" if plane.index.size < spec.points else ""))
    return "; ".join(parts)


_RATIO_BAND = r"$V_\mathrm{asym} = 0$ (grey: $|V_\mathrm{asym}|$ < 5% of its maximum)"


class _Figure(NamedTuple):
    """One figure of a model block: what is mapped and how."""

    stem: str
    title: str
    label: str
    z: np.ndarray
    centre: float | None = None
    zero: np.ndarray | None = None
    zero_label: str | None = None
    paper: tuple = ()
    own: tuple[str, ...] = ()
    paper_values: bool = False  # the colour scale is what the paper's values are of


def _figures(spec: SweepSpec, get: Callable[[str], np.ndarray], unit: np.ndarray,
             delta: np.ndarray) -> list[_Figure]:  # fmt: skip
    """The figures of one model block: ``get(name)`` gives a field on the figure's points,
    ``unit`` is ``eps^2 delta`` there."""
    e_label, v_label = r"$E / (\varepsilon^2 \delta^2)$", r"$V / (\varepsilon^2 \delta)$"
    if spec.mode == "evaluate":
        v, v0 = get("drift"), get("drift_asymptotic")
        defined = np.abs(v0 / unit) > 0.05 * np.nanmax(np.abs(v0 / unit))
        return [
            _Figure(
                "drift_map", "Drift of the simulated robot", v_label, v / unit, centre=0.0,
                zero_label="V = 0: the direction of swimming reverses", paper=_PAPER_DRIFT,
                own=("max", "min"), paper_values=True,
            ),
            _Figure(
                "drift_ratio_map", "Exact over asymptotic drift (leading order in eps, delta)",
                r"$V / V_\mathrm{asym}$", np.where(defined, v / v0, np.nan), centre=1.0,
                zero=v0, zero_label=_RATIO_BAND,
                paper=_PAPER_DRIFT,
            ),
            _Figure(
                "efficiency_map", "Lighthill efficiency of the simulated robot", e_label,
                get("efficiency") / (unit * delta), paper=_PAPER_EFFICIENCY, own=("max",),
                paper_values=True,
            ),
        ]  # fmt: skip
    kind, stroke = spec.base.objective.kind, spec.base.objective.stroke
    eff = kind == "efficiency"
    out = [
        _Figure(
            "best_value_map", f"Optimal {kind} at every point", e_label if eff else v_label,
            get("scaled_value"), centre=None if eff else 0.0, zero_label="V = 0",
            paper=_PAPER_EFFICIENCY if eff else _PAPER_DRIFT,
            own=("min",) if kind == "reverse" else ("max",), paper_values=True,
        )
    ]  # fmt: skip
    asym = get("value_asymptotic") if "value_asymptotic" in spec.fields else None
    if stroke in ("phase", "harmonic"):
        shift = get("theta") - np.pi / 2
        if asym is not None and kind == "drift":
            # where U < 0 the best forward phase sits on the boundary of (0, pi): not drawn
            shift = np.where(asym > 0, shift, np.nan)
        out.append(
            _Figure(
                "phase_shift_map", "Shift of the optimal phase from the paper's pi/2",
                r"$\theta^* - \pi/2$ [rad]", shift, centre=0.0,
                zero_label=r"$\theta^* = \pi/2$", paper=_PAPER_DRIFT,
            )
        )  # fmt: skip
    if asym is not None:
        scaled = asym / (unit * delta if eff else unit)
        defined = np.abs(scaled) > 0.05 * np.nanmax(np.abs(scaled))
        out.append(
            _Figure(
                "value_ratio_map", "Optimum over its small-amplitude value",
                "optimum / asymptotic optimum", np.where(defined, get("value") / asym, np.nan),
                centre=1.0, zero=asym, zero_label="asymptotic optimum = 0",
            )
        )  # fmt: skip
    return out


def _write_figures(out: Path, spec: SweepSpec) -> list[Path]:
    """The maps (or lines, or scatter plots) of each model block; see :func:`run_sweep`."""
    from vswim import plots

    plane = _plane(spec)
    if plane is None:
        return []
    written: list[Path] = []
    coords = spec.coordinates_at(plane.index.ravel())
    unit = _natural_unit(spec, coords, plane.index.size).reshape(plane.index.shape)
    delta = coords.get("delta", np.full(plane.index.size, spec.base.robot.delta))
    delta = delta.reshape(plane.index.shape)
    names = [_AXIS_LABELS[a] for a in plane.axes]
    logs = [_is_log(spec, a) for a in plane.axes]
    angles = [a in _ANGLES for a in plane.axes]
    for m, model in enumerate(spec.models):
        suffix = f"_{model}" if len(spec.models) > 1 else ""
        get = functools.partial(_gather, out, spec, m, index=plane.index)
        ok = get("feasible")
        with np.errstate(divide="ignore", invalid="ignore"):
            figures = _figures(spec, get, unit, delta)
        for f in figures:
            z = np.where(ok, f.z, np.nan)
            paper = _paper_marks(plane, f.paper)
            title = f.title
            scale = _COUPLING[model] ** (2 if f.paper is _PAPER_EFFICIENCY else 1)
            if paper and f.paper_values and scale != 1.0:
                title += f" (the paper's values are for its model: x{scale:g} here)"
            marks = paper + _own_marks(plane, z, f.own)
            path = out / f"{f.stem}{suffix}.png"
            sub = _subtitle(spec, model, plane)
            if len(plane.axes) == 2 and spec.kind == "random":
                plots.plot_sweep_scatter(
                    *plane.values, z, path, x_label=names[0], y_label=names[1],
                    c_label=f.label, title=title, subtitle=sub, x_log=logs[0], y_log=logs[1],
                    centre=f.centre, marks=marks,
                )  # fmt: skip
            elif len(plane.axes) == 2:
                plots.plot_sweep_map(
                    *plane.values, z, path, x_label=names[0], y_label=names[1],
                    z_label=f.label, title=title, subtitle=sub, x_log=logs[0], y_log=logs[1],
                    x_angle=angles[0], y_angle=angles[1], centre=f.centre, zero=f.zero,
                    zero_label=f.zero_label, marks=marks,
                )  # fmt: skip
            else:
                order = np.argsort(plane.values[0])
                plots.plot_sweep_line(
                    plane.values[0][order], [(z[order], f.label)], path, x_label=names[0],
                    y_label=f.label, title=title, subtitle=sub, x_log=logs[0],
                    x_angle=angles[0], reference=f.centre,
                )  # fmt: skip
            written.append(path)
    return written


_COUPLING = {"paper": 1.0, "oseen": 0.5, "rpy": 0.5}
_ANGLES = ("Phi", "theta")


def _is_log(spec: SweepSpec, name: str) -> bool:
    return next(a for a in spec.axes if a.name == name).scale == "log"


def _assemble(
    spec: SweepSpec,
    out: Path,
    fingerprint: str,
    figures: bool,
    stats: dict[str, Any],
    processes: int,
    devices: int,
) -> SweepResult:
    axes = {f"axis_{a.name}": a.grid() for a in spec.axes} if spec.kind == "grid" else {}
    extra = axes | {"models": np.array(spec.models)}
    _stream_npz(out / "sweep.npz", spec, out, extra)
    description: dict[str, Any] = {
        "format": FORMAT,
        "fingerprint": fingerprint,
        "shape": list(spec.shape),
        "dims": ["model", *(spec.names if spec.kind == "grid" else ["point"])],
        "points": spec.total,
        "chunks": spec.chunks,
        "sweep": spec.to_dict(),
        "fields": {f: _FIELD_DOC.get(f, "") for f in spec.fields},
        "summary": _summary(spec, out),
        "config": spec.base.to_dict(),
        "versions": _versions(),
        "run": stats | {"processes": processes, "devices_per_process": devices},
    }
    written = _write_figures(out, spec) if figures else []
    description["figures"] = [p.name for p in written]
    with _AtomicFile(out / "sweep.json") as handle:
        handle.write((json.dumps(description, indent=2, allow_nan=False) + "\n").encode())
    return load_result(out)


class NpzFields(Mapping[str, np.ndarray]):
    """The arrays of an ``.npz`` file, each read from disk when it is looked up (so that
    holding a :class:`SweepResult` costs nothing until a field is used)."""

    def __init__(self, path: str | os.PathLike[str], names: Sequence[str]) -> None:
        self.path, self.names = Path(path), tuple(names)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.names:
            raise KeyError(name)
        with np.load(self.path, allow_pickle=False) as data:
            return data[name]

    def __iter__(self):
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def load_result(out: str | os.PathLike[str]) -> SweepResult:
    """Read an assembled sweep from ``out`` (sweep.npz and sweep.json); the fields are read
    lazily, one at a time."""
    path = Path(out) / "sweep.npz"
    with np.load(path, allow_pickle=False) as data:
        names = list(data.files)
        models = tuple(str(m) for m in data["models"])
        axes = {k.removeprefix("axis_"): data[k] for k in names if k.startswith("axis_")}
    fields = [k for k in names if k != "models" and not k.startswith("axis_")]
    description = json.loads((Path(out) / "sweep.json").read_text())
    return SweepResult(NpzFields(path, fields), axes, models, description)


# --------------------------------------------------------------------------------------------
# Command line (registered by vswim.cli)
# --------------------------------------------------------------------------------------------

DESCRIPTION = """\
Sweep a grid or random sample over Phi, rho, theta, eps, delta and the hydrodynamic model.
At every point either simulate the configured stroke ([sweep] mode = "evaluate") or optimise
the stroke of [objective] from [optimiser] starts starting points ("optimise"). The work is cut
into chunks of [sweep] chunk points, each evaluated under jax.jit(jax.vmap(...)) sharded over
this process's devices; under jax.distributed each process takes every P-th chunk. Every
finished chunk is written atomically to DIR/chunks/; --resume skips the chunks already there.
Memory stays bounded by the chunk size, whatever the number of points.

CONFIG is a vswim config (the base point: [robot], [stroke], [model], [objective],
[optimiser], [output]) with a [sweep] table:
  [sweep]  mode = "evaluate" | "optimise"; kind = "grid" | "random"; points, seed (random);
           chunk (default 8192 evaluate, 256 optimise)
  [sweep.axes]  Phi, rho, theta, eps, delta = [values...] or {low, high, num, scale =
           "linear" | "log"} (random: {low, high, scale}); model = ["paper", "oseen", "rpy"]
`python -m pydoc vswim.sweep` has the details; configs/sweep_*.toml are examples.

Files written to DIR (each atomically; sweep.json last, marking a complete sweep):
  sweep.npz   every per-point field with shape (models, *grid) or (models, points), the grid
              values axis_<name>, the models (and a random sample's coordinates)
  sweep.json  the axes, fields and their units, the extrema of the scaled drift or objective
              per model, the base config with its defaults, timings, versions
  *_map.png   maps with contours and the zero curve (V / (eps^2 delta), the exact-to-
              asymptotic drift ratio, efficiency; optimise: the best value, the optimal
              phase's shift from pi/2), the paper's extrema marked
  chunks/     one chunk_NNNNNN.npz per chunk, and spec.json (kept for --resume)

Progress: one line per chunk on stderr with the points per second achieved (--quiet: none).

Several processes (one per host, or several on one host) share the work through
jax.distributed: start the same command in every process with --coordinator HOST:PORT (the
address of process 0), --num-processes P and --process-id I (or the environment variables
JAX_COORDINATOR_ADDRESS, JAX_NUM_PROCESSES, JAX_PROCESS_ID; under Slurm or Open MPI just
--distributed). DIR must be on a file system every process sees."""

EPILOG = """\
examples:
  vswim sweep configs/sweep_paper_map.toml --out results/map        # 10^6 points
  vswim sweep configs/sweep_paper_map.toml --out results/map --resume
  XLA_FLAGS=--xla_force_host_platform_device_count=2 vswim sweep CONFIG   # 2 CPU devices
  # two processes on one machine (each uses its own CPU devices):
  vswim sweep CONFIG --out d --coordinator 127.0.0.1:12345 --num-processes 2 --process-id 0 &
  vswim sweep CONFIG --out d --coordinator 127.0.0.1:12345 --num-processes 2 --process-id 1

exit status: 0 success, 2 usage or configuration error (nothing is written), 1 other failure."""


def non_negative_int(text: str) -> int:
    """An argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {value}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    value = non_negative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``vswim sweep``."""
    parser.add_argument(
        "config", metavar="CONFIG", help="sweep config file, e.g. configs/sweeps/paper_map.toml"
    )
    parser.add_argument(
        "--out", metavar="DIR", help="output directory (overrides [output] dir of CONFIG)"
    )
    parser.add_argument(
        "--resume", action="store_true", help="keep the finished chunks in DIR, compute the rest"
    )
    parser.add_argument("--no-figures", action="store_true", help="do not draw the PNG maps")
    parser.add_argument(
        "-q", "--quiet", action="store_true", help="no per-chunk progress on stderr"
    )
    group = parser.add_argument_group("several processes (jax.distributed)")
    group.add_argument(
        "--coordinator", metavar="HOST:PORT", help="address of process 0's coordinator service"
    )
    group.add_argument("--num-processes", metavar="P", type=positive_int, help="processes")
    group.add_argument(
        "--process-id", metavar="I", type=non_negative_int, help="this process, 0 .. P-1"
    )
    group.add_argument(
        "--distributed",
        action="store_true",
        help="initialise jax.distributed from the cluster environment (Slurm, Open MPI, ...)",
    )


def _print_progress(report: ChunkReport) -> None:
    left = (report.todo - report.done) / report.rate if report.rate > 0 else math.inf
    print(
        f"sweep [process {report.process}]: chunk {report.chunk + 1}/{report.chunks} "
        f"({report.model}): {report.points} points in {report.seconds:.3g} s, "
        f"{report.rate:,.0f} points/s; {report.done}/{report.todo} points, "
        f"{report.elapsed:.1f} s elapsed, ~{left:.0f} s left",
        file=sys.stderr,
        flush=True,
    )


def command(args: argparse.Namespace) -> int:
    """``vswim sweep``: start jax.distributed if asked, load CONFIG, run, print a summary.

    Raises:
        ConfigError: the config is invalid (exit status 2).
        SweepUsageError: the output directory cannot take this sweep (exit status 2).
    """
    if args.out is not None and not args.out:
        raise SweepUsageError("--out DIR must not be empty")
    if None not in (args.num_processes, args.process_id) and args.process_id >= args.num_processes:
        raise SweepUsageError("--process-id must be smaller than --num-processes")
    initialise_distributed(args.coordinator, args.num_processes, args.process_id, args.distributed)
    spec = load_sweep(args.config)
    out = Path(args.out) if args.out is not None else Path(spec.base.output.dir)
    figures = spec.base.output.figures and not args.no_figures
    try:
        result = run_sweep(
            spec, out, resume=args.resume, figures=figures,
            progress=None if args.quiet else _print_progress,
        )  # fmt: skip
    except OSError as err:
        print(f"vswim: error: cannot write the sweep to {str(out)!r}: {err}", file=sys.stderr)
        return 1
    if result is None:
        return 0
    for line in summary_lines(result):
        print(line)
    for name in ("sweep.npz", *result.description["figures"], "sweep.json"):
        print(f"wrote {out / name}")
    return 0


def summary_lines(result: SweepResult) -> list[str]:
    """A few lines: points, time and rate of this run, and the extrema per model."""
    d = result.description
    run = d["run"]
    rate = run["points"] / run["seconds"] if run["seconds"] > 0 else 0.0
    lines = [
        f"sweep: {d['points']} points in {d['chunks']} chunks, shape {tuple(d['shape'])}; "
        f"this run computed {run['points']} points on process 0 in {run['seconds']:.2f} s "
        f"({rate:,.0f} points/s; {run['processes']} process(es) x "
        f"{run['devices_per_process']} device(s))"
    ]
    for row in d["summary"]:
        for key in ("max", "min"):
            if key in row:
                at = ", ".join(f"{k} = {v:.6g}" for k, v in row[key]["at"].items())
                lines.append(
                    f"  {row['model']}: {key} {row['scaled']} = {row[key]['value']:.6g} at {at}"
                )
        if row["infeasible"]:
            lines.append(f"  {row['model']}: {row['infeasible']} infeasible points (masked)")
    return lines
