"""A program whose shapes do not change is compiled once: an optimisation or a sweep of any
length compiles a fixed number of programs, counted in JAX's compile log (``jax_log_compiles``:
one "Compiling ..." record per program handed to XLA, whether or not the persistent cache then
has it)."""

from __future__ import annotations

import contextlib
import logging

import jax
import numpy as np
import pytest

import vswim
from vswim.app import sweep
from vswim.objectives import Problem, random_parameters
from vswim.optimise import Optimiser, optimise


class _Compiles(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.names: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        if message.startswith("Compiling "):
            self.names.append(message.split()[1])


@contextlib.contextmanager
def _counting():
    """The names of the programs compiled inside the block."""
    handler = _Compiles()
    logger = logging.getLogger("jax._src.interpreters.pxla")
    logger.addHandler(handler)
    previous = jax.config.jax_log_compiles
    jax.config.update("jax_log_compiles", True)
    try:
        yield handler.names
    finally:
        jax.config.update("jax_log_compiles", previous)
        logger.removeHandler(handler)


def _problem(eps: float) -> Problem:
    return Problem(
        robot=vswim.VRobot(1.3, 0.5, 0.05), eps=eps, objective="efficiency", stroke="fourier",
        budget="amplitude", budget_value=np.sqrt(2.0), modes=2, hydro="rpy", samples=16,
        fixed_stroke=vswim.harmonic_stroke(np.pi / 2), Phi_bounds=(np.pi / 6, 5 * np.pi / 6),
        rho_bounds=(0.01, 100.0),
    )  # fmt: skip


def test_an_optimisation_of_any_length_compiles_the_same_programs_once():
    counts = []
    for steps, eps, seed in ((2, 0.1, 0), (9, 0.2, 1)):
        jax.clear_caches()
        pb = _problem(eps)
        with _counting() as names:
            optimise(
                pb, random_parameters(pb, jax.random.key(seed), 3), Optimiser("lbfgs", steps=steps)
            )
        counts.append(sorted(names))
    assert counts[0] and counts[0] == counts[1]
    # in the same process, another run of the same shapes compiles nothing
    pb = _problem(0.15)
    with _counting() as names:
        optimise(pb, random_parameters(pb, jax.random.key(2), 3), Optimiser("lbfgs", steps=5))
    assert names == []


def _sweep(points: int) -> sweep.SweepSpec:
    doc = {
        "sweep": {"kind": "random", "points": points, "chunk": 64, "seed": 3,
                  "axes": {"Phi": {"low": 0.6, "high": 2.5}, "rho": {"low": 0.2, "high": 2.0}}},
        "robot": {"delta": 1e-3},
        "stroke": {"eps": 1e-3},
        "model": {"hydro": "paper", "samples": 16},
    }  # fmt: skip
    return sweep.parse_sweep(doc, "test.toml")


@pytest.mark.parametrize("points", [64 * 2])
def test_a_sweep_of_any_length_compiles_the_same_programs(tmp_path, points):
    counts = []
    for n in (points, 5 * points):
        jax.clear_caches()
        with _counting() as names:
            sweep.run_sweep(_sweep(n), tmp_path / str(n), figures=False)
        counts.append(sorted(names))
    assert counts[0] and counts[0] == counts[1]


def test_the_force_balance_called_with_concrete_arguments_is_one_program():
    # applied operation by operation, the wall's general solve compiled about 180 programs
    robot = vswim.VRobot(1.4, 0.7, 0.02)
    q, rate = robot.reference_shape(), jax.numpy.asarray([0.1, -0.2])
    model = vswim.hydro.get("wall").replace(height=0.3)
    jax.clear_caches()
    with _counting() as names:
        concrete = vswim.instantaneous(robot, q, rate, model)
    assert names.count("jit(_solve)") == 1 and len(names) <= 3, names
    # the same numbers as the solve traced inline in a caller's program
    traced = jax.jit(lambda x: vswim.instantaneous(robot, x, rate, model))(q)
    np.testing.assert_allclose(concrete.body_velocity, traced.body_velocity, rtol=1e-13)
    np.testing.assert_allclose(concrete.forces, traced.forces, rtol=1e-13, atol=1e-16)
