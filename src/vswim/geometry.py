"""Transitional: the robots now live in :mod:`vswim.robots` (to be removed once nothing
imports this module)."""

from vswim.robots import LinearRobot, Robot, VRobot, physical_radii

__all__ = ["LinearRobot", "Robot", "VRobot", "physical_radii"]
