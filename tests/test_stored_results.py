"""Every shipped config against the numbers main gave before the kernel was rebuilt for size
(broadcast model matrices, LAPACK beyond the unrolled elimination, implicitly differentiated
solves): ``tests/data/stored`` holds the result.json of each ``vswim run configs/NAME.toml
--no-figures`` and the sweep.json of each ``vswim sweep configs/sweeps/NAME.toml`` as they were
computed then. Those numbers are the reference here, not anything this code computes.

Two checks:

* the kernel: each stored optimum (robot, stroke, model, eps, samples) simulated again gives the
  stored drift, power, efficiencies, pull drag, motion per period and clearance to 1e-12
  relative (a quantity that is rounding noise, such as the drift of a robot that only turns,
  to 1e-12 of the scale of its family). Fast: one simulation each.
* the whole run (slow): result.json again, every number to 1e-12 relative, but for the runs
  whose reported optimum is not determined beyond rounding (:data:`NOT_ISOLATED`), where only
  the objective's value is compared (1e-9 relative, 1e-15 absolute).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from _cli import run_cli
from vswim.app.config import parse_config, simulate_initial

ROOT = Path(__file__).resolve().parents[1]
STORED = Path(__file__).resolve().parent / "data" / "stored"
RUNS = sorted(p.stem for p in (STORED / "run").glob("*.json"))
#: One config per robot family and kind of solve, for the fast suite (the rest are marked slow).
FAST = ("default", "four_sphere_turn", "linear_four_spheres", "steer_turn", "wall_v")

#: Runs whose reported optimum is not determined beyond rounding, so that the last bits of the
#: gradients (which the implicitly differentiated solves changed) move it while the objective's
#: value stays: two starts reach optima of equal value (mirror images or the same loop) and the
#: 15th digit picks the best (circle_swimmer, four_sphere_turn, linear_four_spheres, where the
#: drift's sign flips with it, and wall_v); the top eigenvalue of the small-amplitude
#: certificate is degenerate, so its eigenvector is any of the eigenspace (steer_turn's
#: ``analytic.stroke_cos``); the objective is a residual driven from order one to ~1e-12, its
#: value rounding noise (steer_pose). Only the objective's value is compared for them.
NOT_ISOLATED = {"circle_swimmer", "four_sphere_turn", "linear_four_spheres", "steer_pose",
                "steer_turn", "wall_v"}  # fmt: skip

#: The period quantities of result.json a simulation gives, each with the family whose scale
#: bounds its rounding noise.
KERNEL = {
    "drift": "velocity", "displacement_per_period": "velocity", "rotation_per_period": "angle",
    "power": "power", "efficiency": "efficiency", "efficiency_pull": "efficiency",
    "pull_drag": "drag", "min_clearance": "length",
}  # fmt: skip


def _stored(name: str) -> dict[str, Any]:
    return json.loads((STORED / "run" / f"{name}.json").read_text())


def _optimum_config(stored: dict[str, Any]) -> dict[str, Any]:
    """The config of the stored optimum: the run's robot with its optimised geometry, its final
    stroke coefficients, its model."""
    robot = dict(stored["config"]["robot"])
    for name in stored["robot"]["optimised"]:
        robot[name] = stored["robot"][name]
    stroke = {
        "eps": stored["eps"], "modes": stored["stroke"]["modes"], "initial": "coefficients",
        "cos": stored["stroke"]["cos"], "sin": stored["stroke"]["sin"],
    }  # fmt: skip
    return {"robot": robot, "stroke": stroke, "model": stored["config"]["model"]}


def _values(x: Any) -> np.ndarray:
    return np.atleast_1d(np.asarray(x, dtype=float))


@pytest.mark.parametrize(
    "name", [n if n in FAST else pytest.param(n, marks=pytest.mark.slow) for n in RUNS]
)
def test_the_stored_optimum_simulates_to_the_stored_numbers(name):
    stored = _stored(name)
    result = simulate_initial(parse_config(_optimum_config(stored), f"{name}.toml"))
    got = {
        "drift": result.drift, "displacement_per_period": result.displacement,
        "rotation_per_period": result.rotation, "power": result.power,
        "efficiency": result.efficiency, "efficiency_pull": result.efficiency_pull,
        "pull_drag": result.pull_drag, "min_clearance": np.min(result.clearance),
    }  # fmt: skip
    # the scale of each family: a noise-level entry (|x| far below it) is compared absolutely
    scale = {
        "velocity": float(stored["eps"]) * float(np.abs(result.body_velocity).max()),
        "angle": float(stored["eps"]), "power": abs(stored["power"]),
        "efficiency": max(abs(stored["efficiency"]), abs(stored["efficiency_pull"])),
        "drag": abs(stored["pull_drag"]), "length": abs(stored["min_clearance"]),
    }  # fmt: skip
    for key, family in KERNEL.items():
        want, have = _values(stored[key]), _values(got[key])
        np.testing.assert_allclose(
            have, want, rtol=1e-12, atol=1e-12 * scale[family], err_msg=f"{name}: {key}"
        )


def _leaves(x: Any, path: str = ""):
    if isinstance(x, dict):
        for k, v in x.items():
            if k == "versions" or "seconds" in k:
                continue
            yield from _leaves(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, x


def _assert_same_numbers(got: Any, want: Any, rtol: float, where: str) -> None:
    g, w = dict(_leaves(got)), dict(_leaves(want))
    assert g.keys() == w.keys(), f"{where}: entries differ: {sorted(g.keys() ^ w.keys())[:5]}"
    for key, expected in w.items():
        value = g[key]
        if isinstance(expected, bool) or not isinstance(expected, (int, float)):
            assert value == expected, f"{where}{key}: {value!r} != {expected!r}"
        elif isinstance(expected, float) and math.isnan(expected):
            assert math.isnan(value), f"{where}{key}: {value!r} is not NaN"
        else:
            close = abs(value - expected) <= rtol * max(abs(value), abs(expected))
            assert close, f"{where}{key}: {value!r} != {expected!r} (rtol {rtol})"


@pytest.mark.slow
@pytest.mark.parametrize("name", RUNS)
def test_the_shipped_run_gives_the_stored_result(tmp_path, name):
    run_cli(["run", str(ROOT / "configs" / f"{name}.toml"), "--out", str(tmp_path),
             "--no-figures"])  # fmt: skip
    got = json.loads((tmp_path / "result.json").read_text())
    stored = _stored(name)
    for entry in ("config_file", "files"):  # where this run wrote, not what it computed
        got.pop(entry, None)
        stored.pop(entry, None)
    if name in NOT_ISOLATED:
        assert abs(got["value"] - stored["value"]) <= 1e-9 * abs(stored["value"]) + 1e-15
    else:
        _assert_same_numbers(got, stored, 1e-12, f"{name}: ")


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.stem for p in (STORED / "sweep").glob("*.json")))
def test_the_shipped_sweep_gives_the_stored_summary(tmp_path, name):
    run_cli(["sweep", str(ROOT / "configs" / "sweeps" / f"{name}.toml"), "--out",
             str(tmp_path), "--no-figures", "-q"])  # fmt: skip
    got = json.loads((tmp_path / "sweep.json").read_text())
    want = json.loads((STORED / "sweep" / f"{name}.json").read_text())
    for part in ("summary", "resolution_error"):
        _assert_same_numbers(got.get(part), want.get(part), 1e-12, f"{name}.{part}")
