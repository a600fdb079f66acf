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
* the whole run (slow): result.json again, its objective's value to ``_stored.VALUE_RTOL``
  relative: an optimiser stops at its tolerance, so the optimum it reports moves with the last
  bits of the gradient (there, the kernel is what is held to 1e-12);
* each shipped sweep again (slow): the extrema of its summary to 1e-12 of each field's scale.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from _cli import run_cli
from _stored import STORED, assert_matches_stored, stored_run
from vswim.app.config import parse_config, simulate_initial

ROOT = Path(__file__).resolve().parents[1]
RUNS = sorted(p.stem for p in (STORED / "run").glob("*.json"))
#: One config per robot family and kind of solve, for the fast suite (the rest are marked slow).
FAST = ("default", "four_sphere_turn", "linear_four_spheres", "steer_turn", "wall_v")

#: The period quantities of result.json a simulation gives, each with the family whose scale
#: bounds its rounding noise.
KERNEL = {
    "drift": "velocity", "displacement_per_period": "velocity", "rotation_per_period": "angle",
    "power": "power", "efficiency": "efficiency", "efficiency_pull": "efficiency",
    "pull_drag": "drag", "min_clearance": "length",
}  # fmt: skip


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
    stored = stored_run(name)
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


@pytest.mark.slow
@pytest.mark.parametrize("name", RUNS)
def test_the_shipped_run_gives_the_stored_result(tmp_path, name):
    run_cli(["run", str(ROOT / "configs" / f"{name}.toml"), "--out", str(tmp_path),
             "--no-figures"])  # fmt: skip
    assert_matches_stored(name, json.loads((tmp_path / "result.json").read_text()))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.stem for p in (STORED / "sweep").glob("*.json")))
def test_the_shipped_sweep_gives_the_stored_summary(tmp_path, name):
    run_cli(["sweep", str(ROOT / "configs" / "sweeps" / f"{name}.toml"), "--out",
             str(tmp_path), "--no-figures", "-q"])  # fmt: skip
    got = json.loads((tmp_path / "sweep.json").read_text())["summary"]
    want = json.loads((STORED / "sweep" / f"{name}.json").read_text())["summary"]
    assert len(got) == len(want)
    # each extremum to 1e-12 of the field's scale (its largest extremum): the kernel's rounding
    # is absolute, so a small extremum (the drift near the wall) keeps fewer relative digits
    for g, w in zip(got, want, strict=True):
        where = f"{name}: {w['model']} {w['field']}"
        scale = max(abs(w[end]["value"]) for end in ("max", "min") if end in w)
        for end in ("max", "min"):
            if end not in w:
                continue
            assert g[end]["at"] == pytest.approx(w[end]["at"], rel=1e-9), where
            for value in ("value", "refined"):
                have = g[end][value] if value == "value" else g[end][value]["value"]
                expected = w[end][value] if value == "value" else w[end][value]["value"]
                assert abs(have - expected) <= 1e-12 * scale, f"{where} {end} {value}"
