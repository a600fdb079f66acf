"""The results main computed before the kernel was rebuilt for size (tests/data/stored), and
the comparison of a run's result.json with them; shared by test_stored_results and
test_cli_run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

STORED = Path(__file__).resolve().parent / "data" / "stored"

#: How far a run's objective value may move with the last digits of the kernel: an optimiser
#: stops where its gradient tolerance says (``[optimiser] tolerance``, 1e-7 to 1e-9 of the
#: scaled loss), so its iterates, its step count and the optimum it reports move with any
#: change in the last bits of the gradient (XLA's loop emitters, vswim._compile, moved the
#: geometry of max_efficiency by 1e-6 relative), while the objective's value, flat to first
#: order there, moves by at most a few 1e-9 (max_efficiency and paper_codesign; every other
#: run by less than 1e-13). Some optima are not even unique: two starts reach optima of equal
#: value (mirror images, the same loop) and the last digits pick the best, or the objective is
#: a residual whose value is rounding noise (steer_pose). The kernel itself is held to 1e-12
#: at the stored optima (test_stored_results).
VALUE_RTOL, VALUE_ATOL = 1e-8, 1e-15


def stored_run(name: str) -> dict[str, Any]:
    """The stored result.json of ``vswim run configs/NAME.toml --no-figures``."""
    return json.loads((STORED / "run" / f"{name}.json").read_text())


def assert_matches_stored(name: str, got: dict[str, Any]) -> None:
    """``got``, the result.json of ``vswim run configs/NAME.toml --no-figures``, reports the
    stored objective value to :data:`VALUE_RTOL` relative (:data:`VALUE_ATOL` absolute), the
    same objective, model, resolution and amplitude, and the same shape of result."""
    stored = stored_run(name)
    for entry in ("hydro", "samples", "eps"):
        assert got[entry] == stored[entry], f"{name}: {entry} {got[entry]!r} != {stored[entry]!r}"
    for entry in ("kind", "stroke", "budget", "geometry", "modes"):
        assert got["objective"][entry] == stored["objective"][entry], f"{name}: {entry}"
    # (the stored files were written without the versions of the packages)
    assert got.keys() - {"versions"} == stored.keys(), f"{name}: {got.keys() ^ stored.keys()}"
    error = abs(got["value"] - stored["value"])
    bound = VALUE_RTOL * abs(stored["value"]) + VALUE_ATOL
    assert error <= bound, f"{name}: value {got['value']!r}, stored {stored['value']!r}"
