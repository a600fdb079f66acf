"""Programs kept exported (vswim._aot) give the function's own results to the bit, are read
back by a later call instead of traced, and fall back to the function's own call where they
cannot be used; the start-up benchmark's summary (benchmarks/startup.py)."""

import importlib.util
import pickle
from pathlib import Path

import jax
import numpy as np
import pytest

import vswim
from vswim import _aot
from vswim.dynamics import _simulate_jit
from vswim.optimise import Optimiser, optimise
from vswim.optimise import host as optimise_host

ROBOT = vswim.VRobot(1.2, 0.3, 0.01)
STROKE = vswim.harmonic_stroke(1.0)


@pytest.fixture
def exported(tmp_path):
    """Programs kept exported in a fresh folder for the test."""
    _aot.enable(tmp_path)
    yield tmp_path
    _aot.disable()


def _phase_problem(samples):
    return vswim.objectives.Problem(
        robot=ROBOT, eps=0.05, fixed_stroke=STROKE, budget_value=np.sqrt(2.0),
        Phi_bounds=(0.1, 3.0), rho_bounds=(0.05, 5.0), objective="drift", stroke="phase",
        hydro="paper", samples=samples,
    )  # fmt: skip


def _leaves(result):
    return [np.asarray(x) for x in jax.tree_util.tree_leaves(result)]


def test_an_exported_program_gives_the_same_bits_and_is_read_back(exported):
    plain = _simulate_jit(ROBOT, STROKE, np.float64(0.1), vswim.hydro.get("rpy"), samples=32)
    _aot.disable()
    _aot.enable(exported)
    got = vswim.simulate(ROBOT, STROKE, eps=0.1, hydro="rpy", samples=32)
    files = sorted(exported.glob("simulate-*.pickle"))
    assert len(files) == 1
    for a, b in zip(_leaves(got), _leaves(plain), strict=True):
        np.testing.assert_array_equal(a, b)
    # a later process reads the program back: here, with the in-memory entries forgotten
    _aot.disable()
    _aot.enable(exported)
    again = vswim.simulate(ROBOT, STROKE, eps=0.1, hydro="rpy", samples=32)
    assert sorted(exported.glob("simulate-*.pickle")) == files
    for a, b in zip(_leaves(again), _leaves(plain), strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_file_for_another_tree_is_not_used(exported):
    vswim.simulate(ROBOT, STROKE, eps=0.1, hydro="rpy", samples=32)
    (path,) = exported.glob("simulate-*.pickle")
    signature, program, out_tree = pickle.loads(path.read_bytes())
    name, tree, types, _ = signature
    path.write_bytes(pickle.dumps(((name, tree, types, [("samples", 64)]), program, out_tree)))
    _aot.disable()
    _aot.enable(exported)
    got = vswim.simulate(ROBOT, STROKE, eps=0.1, hydro="rpy", samples=32)
    assert got.tau.shape == (32,)  # exported afresh, not the recorded program


def test_tracers_and_a_disabled_cache_call_the_function_itself(exported):
    drift = jax.jit(lambda e: vswim.simulate(ROBOT, STROKE, eps=e, hydro="paper", samples=16).drift)
    assert np.isfinite(float(drift(0.1)))
    assert not list(exported.glob("*.pickle"))  # traced: not exported
    _aot.disable()
    assert not _aot.enabled()
    assert np.isfinite(float(vswim.simulate(ROBOT, STROKE, eps=0.1, samples=16).drift))
    assert not list(exported.glob("*.pickle"))


def test_optimise_through_exported_programs_matches_the_plain_run(exported):
    problem = _phase_problem(32)
    params = vswim.objectives.random_parameters(problem, jax.random.key(3), 2)
    optimiser = Optimiser("lbfgs", steps=6)
    through = optimise(problem, params, optimiser)
    assert {p.name.split("-")[0] for p in exported.glob("*.pickle")} >= {"start", "step"}
    _aot.disable()
    plain = optimise(problem, params, optimiser)
    np.testing.assert_array_equal(through.loss_history, plain.loss_history)
    np.testing.assert_array_equal(through.grad_norm_history, plain.grad_norm_history)


def test_precompile_is_for_the_first_call_of_a_signature():
    problem = _phase_problem(24)
    params = vswim.objectives.random_parameters(problem, jax.random.key(4), 2)
    optimiser = Optimiser("lbfgs", steps=2)
    assert optimise_host._first_time(problem, params, optimiser)
    assert not optimise_host._first_time(problem, params, optimiser)


def _startup_module():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "startup.py"
    spec = importlib.util.spec_from_file_location("startup", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_startup_summary_gives_medians_ratios_and_the_figures_cost():
    startup = _startup_module()
    times = {
        "jax": [1.0, 2.0, 1.0],
        "after:x:cold": [3.0, 4.0, 5.0],
        "after:x:warm": [1.5, 3.0, 2.0],
        "after:x:warm+figures": [2.5, 3.5, 3.0],
    }
    summary = startup.summarise(times)
    assert summary["jax"]["median"] == 1.0
    assert summary["after:x:cold"]["over_jax"]["median"] == 3.0
    assert summary["after:x:warm+figures"]["figures_s"]["median"] == 1.0
    assert "after:x:warm+figures" in startup.table(summary)


def test_a_damaged_file_is_exported_afresh(exported):
    first = vswim.simulate(ROBOT, STROKE, eps=0.1, hydro="paper", samples=24)
    (path,) = exported.glob("simulate-*.pickle")
    path.write_bytes(b"not a program")
    _aot.disable()
    _aot.enable(exported)
    again = vswim.simulate(ROBOT, STROKE, eps=0.1, hydro="paper", samples=24)
    for a, b in zip(_leaves(again), _leaves(first), strict=True):
        np.testing.assert_array_equal(a, b)
    signature, program, _ = pickle.loads(path.read_bytes())  # written again, whole
    assert signature[0] == "simulate" and isinstance(program, bytes | bytearray)
