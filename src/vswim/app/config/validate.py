"""Checks across the sections of a config, and loading a config file.

:func:`parse_config` reads each section (:mod:`vswim.app.config.sections`) and then runs
:func:`validate`: the configured stroke is simulated once, the optimisation problem is built,
budgets and starting strokes are checked, each ``[expect]`` key must apply. Every failure is a
one-line :class:`ConfigError` naming the file, section and key; a library error is mapped to
its key through the parameter it carries (:class:`vswim._checks.ParameterError`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from vswim import robots
from vswim.app.config.build import (
    build_problem,
    build_robot,
    build_stroke,
    compiled_coefficient_norm,
    compiled_decode,
    simulate_initial,
)
from vswim.app.config.sections import (
    MAX_SAMPLE_MODES,
    MAX_START_SAMPLES,
    MIN_RESOLVED,
    SECTIONS,
    Config,
    ModelConfig,
    ObjectiveConfig,
)
from vswim.app.config.toml import (
    ConfigError,
    Table,
    closest,
    describe_value,
    key_name,
    one_line,
    read_toml,
    toml_value,
)
from vswim.dynamics import ModelBreakdownError, StrokeInfeasibleError, SwimResult, simulate
from vswim.objectives import (
    Problem,
    asymptotic_reference,
    initial_parameters,
)
from vswim.stroke import FourierStroke

__all__ = ["load_config", "parse_config", "validate"]


def validate(cfg: Config, tables: Mapping[str, Table]) -> Config:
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
        initial = simulate_initial(cfg)
    except StrokeInfeasibleError as err:
        raise stroke_t.error(
            None,
            f"infeasible with eps = {cfg.stroke.eps!r} and this [robot]: {one_line(str(err))}",
        ) from err
    except FloatingPointError as err:
        raise tables["robot"].error(None, _non_finite(err)) from err
    except (TypeError, ValueError) as err:
        if isinstance(err, ModelBreakdownError):
            raise model_t.error("hydro", one_line(str(err))) from err
        table = model_t if getattr(err, "parameter", None) in ModelConfig.KEYS else stroke_t
        keys = {"eps": "eps", "hydro": "hydro", "samples": "samples"}
        keys |= {key: key for key in ModelConfig.KEYS}  # a model's parameters (height)
        if cfg.stroke.initial == "coefficients":
            keys["stroke"] = "cos"  # the coefficients do not fit the robot
        raise table.translate(err, keys, None) from err

    o = cfg.objective
    if o.budget == "power" and o.power is None:
        o = dataclasses.replace(o, power=float(initial.power))
    if (o.stroke == "harmonic" or o.budget == "amplitude") and o.amplitude is None:
        o = dataclasses.replace(o, amplitude=float(compiled_coefficient_norm(build_stroke(cfg))))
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
        f"({one_line(str(err))}): a value is too extreme for float64; use radii, rho, delta "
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
    cfg: Config, stroke: FourierStroke, t: Table, key: str | None, what: str = "initial stroke"
) -> None:
    """Refuse a stroke too small for float64 to resolve its drift (:data:`MIN_RESOLVED`)."""
    excursion = _excursion(cfg, stroke)
    if not excursion * cfg.robot.delta >= MIN_RESOLVED:
        raise t.error(key, _unresolved(excursion, cfg.robot.delta, what))


def _check_budget_start(cfg: Config, problem: Problem, initial: SwimResult, t: Table) -> None:
    """A given ``[objective] amplitude`` or ``power`` must give a feasible starting stroke that
    moves enough to be resolved (their defaults are the initial stroke's, checked already)."""
    o = cfg.objective
    key = "power" if o.budget == "power" else "amplitude"
    if key not in t.data or not (o.stroke == "harmonic" or o.budget is not None):
        return
    robot, stroke = build_robot(cfg), build_stroke(cfg)

    def run(candidate: FourierStroke) -> SwimResult:
        return simulate(
            robot, candidate, eps=cfg.stroke.eps, hydro=cfg.model.model(), samples=cfg.model.samples
        )

    try:
        if key == "amplitude":
            start = _starting_stroke(problem, stroke)
            run(start)
        else:
            # the power budget rescales the stroke: P ~ s^2, refined with the simulated power
            assert o.power is not None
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
    start = compiled_decode(problem, initial_parameters(problem, initial))[1]
    return FourierStroke(cos=np.asarray(start.cos), sin=np.asarray(start.sin))


def _check_phase_start(cfg: Config, problem: Problem, t: Table) -> None:
    """The ``"phase"`` family has unit amplitudes whatever the initial stroke: its starting
    stroke (the initial stroke's phase lag) must be feasible at ``[stroke] eps``."""
    if cfg.objective.stroke != "phase":
        return
    start = _starting_stroke(problem, build_stroke(cfg))
    try:
        simulate(build_robot(cfg), start, eps=cfg.stroke.eps, hydro=cfg.model.model(),
                 samples=cfg.model.samples)  # fmt: skip
    except (StrokeInfeasibleError, ModelBreakdownError) as err:
        raise t.error(
            "eps",
            'is too large for stroke = "phase", whose amplitudes are 1 (l~ = cos tau, phi~ = '
            f"cos(tau - theta)): {one_line(str(err))}",
        ) from err


#: The :class:`~vswim.objectives.Problem`'s parameter names -> their ``[objective]`` keys
#: (``budget_value`` is ``power`` or ``amplitude``, by the budget).
_OBJECTIVE_KEYS = {
    "stroke": "stroke", "geometry": "geometry", "budget": "budget",
    "min_clearance": "min_clearance", "Phi_bounds": "Phi_bounds", "rho_bounds": "rho_bounds",
}  # fmt: skip


def _objective_key(err: Exception, objective: ObjectiveConfig) -> str | None:
    """The ``[objective]`` key a :class:`~vswim.objectives.Problem` error is about (``None``:
    the section as a whole), from the parameter the error carries."""
    parameter = getattr(err, "parameter", None)
    if parameter == "budget_value":
        return "power" if objective.budget == "power" else "amplitude"
    if parameter in dict(objective.options):  # the objective's own keys keep their names
        return parameter
    return _OBJECTIVE_KEYS.get(parameter) if parameter is not None else None


def _checked_problem(cfg: Config, tables: Mapping[str, Table]) -> Problem:
    """:func:`build_problem` and the starting point of the initial stroke, with the library's
    ``ValueError`` reported against the ``[objective]`` key it is about."""
    t = tables["objective"]
    try:
        problem = build_problem(cfg)
        initial_parameters(problem, build_stroke(cfg))
    except (TypeError, ValueError) as err:
        message = one_line(str(err))
        parameter = getattr(err, "parameter", None)
        if parameter == "stroke_coefficients":
            raise tables["stroke"].error(None, message) from err  # the [stroke] initial stroke
        key = _objective_key(err, cfg.objective)
        reason = message
        for name in (key, "budget_value"):
            if reason.startswith(f"{name} must"):
                reason = reason.removeprefix(f"{name} ")
        if key in t.data:
            reason = re.sub(r", got [^;:]*$", "", reason)  # the value is printed in front
        elif parameter == "budget_value":
            what = "mean power" if key == "power" else "coefficient norm"
            reason += f" (the default, the initial stroke's {what})"
        raise t.error(key, reason) from err
    return problem


def _check_expect(cfg: Config, problem: Problem, t: Table) -> None:
    """Each ``[expect]`` key must apply: ``Phi``, ``rho`` to a robot that has them (the
    V-robot), ``theta`` to a ``"phase"`` or ``"harmonic"`` stroke, ``analytic_relative`` to a
    problem with a known small-amplitude reference."""
    given = {key for key, _, _ in cfg.expect.items()}
    for key in ("Phi", "rho"):
        if key in given and key not in cfg.robot.parameters:
            owners = [k for k in robots.kinds() if key in robots.get(k).config_defaults()]
            where = " or ".join(
                f"a {robots.get(k).title} ([robot] kind = {json.dumps(k)})" for k in owners
            )
            raise t.error(key, f"applies only to {where}")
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
        raise ConfigError(f"{source}: must be a table of sections, got {describe_value(data)}")
    names = tuple(SECTIONS)
    for name, value in data.items():
        if name not in SECTIONS:
            owners = [s for s, cls in SECTIONS.items() if name in cls.KEYS]
            if owners and not isinstance(value, dict):
                raise ConfigError(
                    f"{source}: {key_name(name)} = {toml_value(value)}: keys belong in a section; "
                    f"did you mean [{owners[0]}] {name}?"
                )
            match = closest(name, names)
            hint = f"did you mean [{match}]? " if match else ""
            valid = ", ".join(f"[{s}]" for s in names)
            if not isinstance(value, dict):
                raise ConfigError(
                    f"{source}: {key_name(name)} = {toml_value(value)}: unknown key outside any "
                    f"section; keys belong in one of the sections {valid}"
                )
            raise ConfigError(
                f"{source}: [{key_name(name)}]: unknown section; {hint}valid sections: {valid}"
            )
        if not isinstance(value, dict):
            raise ConfigError(
                f"{source}: [{name}]: must be a table (a [{name}] header followed by "
                f"key = value lines), got {describe_value(value)}"
            )
    tables = {name: Table(source, name, data.get(name, {})) for name in SECTIONS}
    sections = {name: cls.from_table(tables[name]) for name, cls in SECTIONS.items()}
    cfg = Config(**sections, source=source)
    return validate(cfg, tables)


def load_config(path: str | os.PathLike[str]) -> Config:
    """Read, parse and validate the TOML config file at ``path``.

    Raises:
        ConfigError: the file is missing or unreadable, is not UTF-8 text, is not valid TOML,
            or fails any check of :func:`parse_config`.
    """
    return parse_config(read_toml(path), str(path))
