"""The benchmark harness (benchmarks/): its baselines agree with vswim.simulate, and the quick
run completes and writes its JSON."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vswim

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))

import baselines  # noqa: E402
import run  # noqa: E402


def _inputs(seed=1):
    # the inputs run.py checks the baselines on (drifts well away from zero, so that the
    # relative tolerance is not eaten by cancellation in the period mean)
    return run.batch_inputs(4, 3, seed=seed)


def _reference(x, hydro, samples):
    out = [
        vswim.simulate(
            vswim.VRobot(x["Phi"][i], x["rho"][i], x["delta"][i]),
            vswim.FourierStroke(x["cos"][i], x["sin"][i]),
            eps=x["eps"][i],
            hydro=hydro,
            samples=samples,
        )
        for i in range(len(x["Phi"]))
    ]
    return np.array([float(r.drift) for r in out]), np.array([float(r.power) for r in out])


def _args(x):
    return tuple(x[k] for k in ("Phi", "rho", "delta", "eps", "cos", "sin"))


@pytest.mark.parametrize("hydro", ["paper", "rpy"])
def test_numpy_baseline_matches_simulate(hydro):
    x = _inputs()
    drift, power = _reference(x, hydro, 32)
    d, p = baselines.simulate_numpy(*_args(x), hydro=hydro, samples=32)
    # the drift is a mean of O(eps) velocities a thousand times larger than itself: rounding
    # in two orders of operation differs by ~1e-16 of those, i.e. ~1e-13 of the drift
    np.testing.assert_allclose(d, drift, rtol=1e-11, atol=0)
    np.testing.assert_allclose(p, power, rtol=1e-12, atol=0)


@pytest.mark.slow
def test_quick_benchmark_runs_and_writes_json(tmp_path):
    out = tmp_path / "results.json"
    subprocess.run(
        [sys.executable, str(BENCH / "run.py"), "--quick", "--json", str(out)],
        check=True, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    results = json.loads(out.read_text())
    assert results["machine"]["cores"] >= 1 and results["machine"]["cpu"]
    assert {"forward", "gradient", "optimum", "scaling", "breakdown", "targets"} <= set(results)
    assert all(row["speedup_vs_numpy"]["median"] > 0 for row in results["forward"])


@pytest.mark.parametrize("hydro", ["paper", "rpy"])
def test_c_limit_matches_simulate(hydro):
    if not baselines.c_available():
        pytest.skip(baselines.c_status())
    x = _inputs()
    drift, power = _reference(x, hydro, 32)
    d, p = baselines.simulate_c(*_args(x), hydro=hydro, samples=32)
    d_only, none = baselines.simulate_c(*_args(x), hydro=hydro, samples=32, power=False)
    assert none is None
    # the same closed form in scalar C: rounding differs by ~1e-16 of the velocities averaged
    for value in (d, d_only):
        np.testing.assert_allclose(value, drift, rtol=1e-12, atol=0)
    np.testing.assert_allclose(p, power, rtol=1e-13, atol=0)
