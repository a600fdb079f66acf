"""Robots: spheres and arms in a plane, their shapes and how they read and write themselves.

Each robot is a :class:`Robot` (a small pytree of its float parameters) registered under a
``kind``, the value of a config's ``[robot] kind``: ``"v"`` the seed paper's V-robot,
``"linear"`` a linear chain of spheres, ``"steering_v"`` the V with independent arms,
``"tree"`` any tree of spheres described by data. A new robot is one module here with a registered
subclass of :class:`Robot`, imported below.
"""

# isort: off
# registration order is the order in which the kinds are listed
from vswim.robots import v as v
from vswim.robots import linear as linear
from vswim.robots import steering_v as steering_v
from vswim.robots import tree as tree

# isort: on
from vswim.robots.base import Robot as Robot
from vswim.robots.base import get as get
from vswim.robots.base import kinds as kinds
from vswim.robots.base import physical_radii as physical_radii
from vswim.robots.base import register as register
from vswim.robots.linear import LinearRobot as LinearRobot
from vswim.robots.steering_v import SteeringVRobot as SteeringVRobot
from vswim.robots.tree import TreeRobot as TreeRobot
from vswim.robots.v import VRobot as VRobot
