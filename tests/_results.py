"""Shared by the CLI tests: rebuild a result.json's robot and stroke and simulate them again."""

import numpy as np

import vswim


def resimulate(result: dict) -> vswim.SwimResult:
    """``vswim.simulate`` of the robot and stroke written in ``result`` (a parsed result.json)."""
    r, s = result["robot"], result["stroke"]
    if r["kind"] == "v":
        robot = vswim.VRobot(Phi=r["Phi"], rho=r["rho"], delta=r["delta"])
    else:
        robot = vswim.LinearRobot(
            delta=r["delta"], radii=np.array(r["radii"]), rest_lengths=r.get("rest_lengths")
        )
    stroke = vswim.FourierStroke(cos=np.array(s["cos"]), sin=np.array(s["sin"]))
    return vswim.simulate(
        robot, stroke, eps=result["eps"], hydro=result["hydro"], samples=result["samples"]
    )
