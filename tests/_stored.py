"""The results main computed before the kernel was rebuilt for size (tests/data/stored), and
the comparison of a run's result.json with them; shared by test_stored_results and
test_cli_run."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

STORED = Path(__file__).resolve().parent / "data" / "stored"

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


def stored_run(name: str) -> dict[str, Any]:
    """The stored result.json of ``vswim run configs/NAME.toml --no-figures``."""
    return json.loads((STORED / "run" / f"{name}.json").read_text())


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


def assert_matches_stored(name: str, got: dict[str, Any]) -> None:
    """``got``, the result.json of ``vswim run configs/NAME.toml --no-figures``, holds the
    stored numbers: all of them to 1e-12 relative, or only the objective's value (1e-9
    relative, 1e-15 absolute) for a run in :data:`NOT_ISOLATED`."""
    stored = stored_run(name)
    got = dict(got)
    for entry in ("config_file", "files"):  # where the run was told to write, not physics
        got.pop(entry, None)
        stored.pop(entry, None)
    if name in NOT_ISOLATED:
        assert abs(got["value"] - stored["value"]) <= 1e-9 * abs(stored["value"]) + 1e-15
    else:
        _assert_same_numbers(got, stored, 1e-12, f"{name}: ")
