"""vswim: constrained Stokes dynamics and stroke optimisation of sphere-and-arm micro-robots.

Everything is float64: enable JAX's x64 mode (``JAX_ENABLE_X64=1`` or
``jax.config.update("jax_enable_x64", True)``) before creating any array.
"""

from importlib.metadata import PackageNotFoundError, version

from vswim import analytic as analytic
from vswim import hydro as hydro
from vswim import robots as robots
from vswim._checks import PrecisionError as PrecisionError
from vswim.balance import Instant as Instant
from vswim.balance import instantaneous as instantaneous
from vswim.dynamics import ModelBreakdownError as ModelBreakdownError
from vswim.dynamics import StrokeInfeasibleError as StrokeInfeasibleError
from vswim.dynamics import SwimResult as SwimResult
from vswim.dynamics import is_dissipative as is_dissipative
from vswim.dynamics import simulate as simulate
from vswim.hydro import MODELS as MODELS
from vswim.robots import LinearRobot as LinearRobot
from vswim.robots import Robot as Robot
from vswim.robots import SteeringVRobot as SteeringVRobot
from vswim.robots import TreeRobot as TreeRobot
from vswim.robots import VRobot as VRobot
from vswim.stroke import FourierStroke as FourierStroke
from vswim.stroke import harmonic_stroke as harmonic_stroke
from vswim.trajectory import Trajectory as Trajectory
from vswim.trajectory import trajectory as trajectory

try:
    __version__ = version("vswim")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"
