"""Building the physics objects a validated :class:`Config` describes: the robot, the initial
stroke, the optimisation problem and the optimiser."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vswim._compile import jit
from vswim.app.config.sections import Config, ObjectiveConfig
from vswim.dynamics import SwimResult, simulate
from vswim.objectives import Problem, coefficient_norm, decode
from vswim.optimise import Optimiser
from vswim.robots import Robot
from vswim.stroke import FourierStroke

#: :func:`vswim.objectives.coefficient_norm` compiled as one program (applied eagerly, each of
#: its operations would compile one).
compiled_coefficient_norm = jit(coefficient_norm)
#: :func:`vswim.objectives.decode` compiled as one program (applied eagerly, each of its
#: operations would compile one).
compiled_decode = jit(decode)

__all__ = ["build_optimiser", "build_problem", "build_robot", "build_stroke", "simulate_initial"]


def build_robot(cfg: Config) -> Robot:
    """The robot of ``cfg`` (a :class:`~vswim.VRobot`, :class:`~vswim.LinearRobot`, ...)."""
    return cfg.robot.robot()


def build_stroke(cfg: Config) -> FourierStroke:
    """The initial :class:`~vswim.FourierStroke` of ``cfg`` (coefficients of shape ``(m, K)``).

    The harmonic stroke drives the robot's first two shape coordinates and holds any others
    (zero rows), like the ``"phase"`` and ``"harmonic"`` families of
    :class:`vswim.objectives.Problem`: for the steering V, ``l~1 = cos(tau + theta1)``,
    ``l~2 = cos(tau + theta1 - theta)`` with the angles held, the circle swimmer."""
    rows = len(build_robot(cfg).shape_names)
    cos, sin = cfg.stroke.coefficients(rows)
    if cfg.stroke.initial == "harmonic" and rows > cos.shape[0]:
        pad = np.zeros((rows - cos.shape[0], cos.shape[1]))
        cos, sin = np.concatenate([cos, pad]), np.concatenate([sin, pad])
    return FourierStroke(cos=cos, sin=sin)


def simulate_initial(cfg: Config) -> SwimResult:
    """One period of the configured robot running the initial stroke (checks included)."""
    return simulate(
        build_robot(cfg),
        build_stroke(cfg),
        eps=cfg.stroke.eps,
        hydro=cfg.model.model(),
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
    return float(compiled_coefficient_norm(build_stroke(cfg)))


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
        budget_value=_budget_value(cfg, lambda: float(simulate_initial(cfg).power)),
        Phi_bounds=np.array(o.Phi_bounds or ObjectiveConfig.PHI_BOUNDS, dtype=float),
        rho_bounds=np.array(o.rho_bounds or ObjectiveConfig.RHO_BOUNDS, dtype=float),
        objective=o.kind,
        stroke=o.stroke,
        budget=o.budget,
        geometry=o.geometry,
        modes=cfg.stroke.modes,
        hydro=cfg.model.model(),
        samples=cfg.model.samples,
        min_clearance=o.min_clearance,
        objective_options=o.options,
    )


def build_optimiser(cfg: Config) -> Optimiser:
    """The :class:`vswim.optimise.Optimiser` of ``[optimiser]`` (``starts`` is not part of it:
    it is the number of starting points passed to :func:`vswim.optimise.optimise`)."""
    return cfg.optimiser.optimiser()
