"""Optimisation problems: which stroke and geometry are free, under which budget, to what end.

:mod:`vswim.objectives.kinds` holds the registry of objective kinds (name, direction, natural
unit, labels); :mod:`vswim.objectives.problem` the well-posed :class:`Problem`, the map from
unconstrained parameters to a robot and stroke, and the scaled loss.
"""

from vswim.objectives import kinds as kinds
from vswim.objectives.kinds import Objective as Objective
from vswim.objectives.problem import BUDGETS as BUDGETS
from vswim.objectives.problem import GEOMETRY as GEOMETRY
from vswim.objectives.problem import OBJECTIVES as OBJECTIVES
from vswim.objectives.problem import STROKES as STROKES
from vswim.objectives.problem import Evaluation as Evaluation
from vswim.objectives.problem import Problem as Problem
from vswim.objectives.problem import asymptotic_reference as asymptotic_reference
from vswim.objectives.problem import coefficient_norm as coefficient_norm
from vswim.objectives.problem import decode as decode
from vswim.objectives.problem import evaluate as evaluate
from vswim.objectives.problem import initial_parameters as initial_parameters
from vswim.objectives.problem import loss as loss
from vswim.objectives.problem import random_parameters as random_parameters

__all__ = [
    "BUDGETS",
    "GEOMETRY",
    "OBJECTIVES",
    "STROKES",
    "Evaluation",
    "Objective",
    "Problem",
    "asymptotic_reference",
    "coefficient_norm",
    "decode",
    "evaluate",
    "initial_parameters",
    "kinds",
    "loss",
    "random_parameters",
]
