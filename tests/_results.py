"""Shared by the CLI tests: rebuild a result.json's robot and stroke and simulate them again."""

import numpy as np

import vswim


def resimulate(result: dict) -> vswim.SwimResult:
    """``vswim.simulate`` of the robot and stroke written in ``result`` (a parsed result.json)."""
    r, s = result["robot"], result["stroke"]
    cls = vswim.robots.get(r["kind"])  # the robot's keys, its optimised geometry included
    robot = cls.from_config({key: r[key] for key in cls.config_defaults()})
    stroke = vswim.FourierStroke(cos=np.array(s["cos"]), sin=np.array(s["sin"]))
    return vswim.simulate(
        robot, stroke, eps=result["eps"], hydro=result["hydro"], samples=result["samples"]
    )
