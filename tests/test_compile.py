"""vswim._compile: vswim's programs compile with its XLA options at the top level and compose
with a user's own transformations inside any other trace."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
from vswim._compile import COMPILER_OPTIONS, Program, jit, prefer_classic_emitters


def test_the_flag_is_added_once_and_a_users_own_setting_wins():
    env: dict[str, str] = {}
    prefer_classic_emitters(env)
    assert env["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=false"
    prefer_classic_emitters(env)
    assert env["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=false"
    env = {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    prefer_classic_emitters(env)
    assert env["XLA_FLAGS"].split() == [
        "--xla_force_host_platform_device_count=2",
        "--xla_cpu_use_fusion_emitters=false",
    ]
    env = {"XLA_FLAGS": "--xla_cpu_use_fusion_emitters=true"}
    prefer_classic_emitters(env)
    assert env["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=true"


def _cube_sum(x, *, power):
    return jnp.sum(jnp.sin(x) ** power)


PROGRAM = jit(_cube_sum, static_argnames="power")


def test_a_program_is_jax_jit_with_the_options_at_the_top_and_plain_inside_a_trace():
    x = jnp.linspace(0.1, 1.0, 5)
    expected = float(np.sum(np.sin(np.linspace(0.1, 1.0, 5)) ** 3))
    assert isinstance(PROGRAM, Program) and PROGRAM.__name__ == "_cube_sum"
    assert float(PROGRAM(x, power=3)) == pytest.approx(expected, rel=1e-15)
    # the options reach XLA through the top-level jax.jit's lowering
    lowered = PROGRAM.lower(x, power=3)
    assert float(lowered.compile()(x)) == pytest.approx(expected, rel=1e-15)
    assert COMPILER_OPTIONS == {"xla_cpu_use_fusion_emitters": False}
    # inside a user's jit (arguments traced, or closed over), grad, vmap and their compositions
    assert float(jax.jit(lambda y: PROGRAM(y, power=3))(x)) == pytest.approx(expected, rel=1e-15)
    assert float(jax.jit(lambda: PROGRAM(x, power=3))()) == pytest.approx(expected, rel=1e-15)
    gradient = 3 * np.sin(np.asarray(x)) ** 2 * np.cos(np.asarray(x))
    np.testing.assert_allclose(jax.grad(lambda y: PROGRAM(y, power=3))(x), gradient, rtol=1e-14)
    np.testing.assert_allclose(
        jax.jit(jax.grad(lambda y: PROGRAM(y, power=3)))(x), gradient, rtol=1e-14
    )
    batched = jax.jit(jax.vmap(lambda y: PROGRAM(y, power=3)))(jnp.stack([x, 2 * x]))
    assert float(batched[0]) == pytest.approx(expected, rel=1e-15)


def test_an_error_of_the_function_itself_is_not_taken_for_a_refused_option():
    def fails(x):
        raise ValueError("the function's own error")

    with pytest.raises(ValueError, match="the function's own error"):
        jit(fails)(jnp.ones(2))


def test_simulate_composes_with_jit_grad_and_vmap():
    stroke = vswim.harmonic_stroke(np.pi / 2)

    def drift(phi):
        robot = vswim.VRobot(phi, 0.5, 0.02)
        return vswim.simulate(robot, stroke, eps=0.1, hydro="rpy", samples=16).drift

    top = float(drift(1.3))
    assert float(jax.jit(drift)(1.3)) == pytest.approx(top, rel=1e-12)
    slope = float(jax.grad(drift)(1.3))
    assert float(jax.jit(jax.grad(drift))(1.3)) == pytest.approx(slope, rel=1e-12)
    h = 1e-5
    central = (float(drift(1.3 + h)) - float(drift(1.3 - h))) / (2 * h)
    assert slope == pytest.approx(central, rel=1e-6)
    np.testing.assert_allclose(jax.vmap(drift)(jnp.array([1.3, 1.3])), [top, top], rtol=1e-12)
