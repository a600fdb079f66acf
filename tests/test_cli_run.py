"""``vswim run``: every shipped config optimises, meets its [expect] targets, and reports what
``vswim.simulate`` gives for the returned robot and stroke; run in-process through ``main``.

Each distinct problem compiles its optimiser step once (several seconds), so every config is
run once per module and shared between the tests; reruns of the same problem hit JAX's cache.
"""

from __future__ import annotations

import ast
import json
import logging
import math
import re
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import vswim
import vswim.optimise as optimise_module
from _cli import run_cli
from _results import resimulate
from _stored import assert_matches_stored
from vswim import objectives
from vswim.analytic import best_phase_efficiency
from vswim.app.cli import main
from vswim.app.config import load_config
from vswim.app.plots import CONVERGENCE, FIGURES
from vswim.app.run import run as run_library

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: Extra arguments per shipped config: the four paper configs run as shipped (their [expect]
#: must hold); the others in a reduced variant. Only default.toml draws its figures.
VARIANTS: dict[str, list[str]] = {
    "paper_phase.toml": ["--no-figures"],
    "paper_codesign.toml": ["--no-figures"],
    "max_efficiency.toml": ["--no-figures"],
    "reverse.toml": ["--no-figures"],
    "finite_amplitude.toml": ["--steps", "12", "--starts", "2", "--no-figures"],
    "default.toml": ["--steps", "20", "--starts", "2"],
    "linear_four_spheres.toml": ["--steps", "3", "--starts", "2", "--no-figures"],
    "circle_swimmer.toml": ["--no-figures"],
    "steer_turn.toml": ["--starts", "1", "--no-figures"],
    "steer_pose.toml": ["--starts", "1", "--no-figures"],
    "four_sphere_turn.toml": ["--steps", "3", "--starts", "2", "--no-figures"],
    "wall_v.toml": ["--no-figures"],
}


def test_every_shipped_config_is_covered():
    assert sorted(p.name for p in CONFIGS.glob("*.toml")) == sorted(VARIANTS)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """``run(name)``: ``vswim run configs/NAME --out DIR`` with its variant's arguments, once
    per module; returns ``(status, DIR, stdout, result.json as a dict)``."""
    done: dict[str, tuple[int, Path, str, dict]] = {}

    def get(name: str):
        if name not in done:
            out = tmp_path_factory.mktemp(name.removesuffix(".toml")) / "run"
            status, stdout, _ = run_cli(
                ["run", str(CONFIGS / name), "--out", str(out), *VARIANTS[name]]
            )
            result = json.loads((out / "result.json").read_text()) if status == 0 else {}
            done[name] = (status, out, stdout, result)
        return done[name]

    return get


@pytest.mark.parametrize("name", list(VARIANTS))
def test_config_runs_and_meets_its_expectations(run, name):
    status, _, stdout, result = run(name)
    assert status == 0
    for key in (
        "command", "objective", "value", "scaled_value", "drift", "power", "efficiency", "eps",
        "hydro", "samples", "robot", "stroke", "history", "analytic", "expect", "versions",
        "config",
    ):  # fmt: skip
        assert key in result, key
    cfg = load_config(CONFIGS / name)
    assert result["command"] == "run"
    assert result["config"]["objective"] == cfg.to_dict()["objective"]
    assert set(result["expect"]) == {key for key, _, _ in cfg.expect.items()}
    for key, check in result["expect"].items():
        assert check["ok"], (name, key, check)
        assert f"expect      {key}:" in stdout and "FAILED" not in stdout
    if name in ("paper_phase.toml", "paper_codesign.toml", "max_efficiency.toml", "reverse.toml"):
        assert cfg.expect.items(), "the paper configs document their published targets"


@pytest.mark.parametrize("name", [n for n, args in VARIANTS.items() if args == ["--no-figures"]])
def test_a_config_run_as_shipped_gives_the_value_stored_before_the_kernel_changed(run, name):
    # the result.json main wrote before the kernel was rebuilt for size (tests/_stored.py)
    assert_matches_stored(name.removesuffix(".toml"), run(name)[3])


@pytest.mark.parametrize("name", list(VARIANTS))
def test_reported_values_are_those_of_simulate(run, name):
    _, _, _, result = run(name)
    r = result["robot"]
    again = resimulate(result)
    assert float(again.drift) == result["drift"]
    assert float(again.power) == result["power"]
    assert float(again.efficiency) == result["efficiency"]
    kind = result["objective"]["kind"]
    options = result["objective"].get("options", {})
    eps, delta = result["eps"], r["delta"]
    # each objective's value and natural unit, written out here (docs/model.md §4, §8)
    if kind == "rotation":
        assert result["value"] == options["sign"] * float(again.rotation) == result["rotation"]
        unit = eps**2
    elif kind == "pose":  # the pose error after M periods, the poses composed step by step
        end = np.asarray(vswim.trajectory(again, options["periods"]).poses[-1])
        error = np.linalg.norm(end - np.array(options["target"]))
        assert result["value"] == pytest.approx(error, rel=1e-6, abs=1e-12)
        unit = options["periods"] * eps**2 * delta
    else:
        assert result["value"] == result["efficiency" if kind == "efficiency" else "drift"]
        unit = eps**2 * delta * (delta if kind == "efficiency" else 1.0)
    assert result["scaled_value"] == result["value"] / result["objective"]["scale"]
    assert result["objective"]["scale"] == pytest.approx(unit, rel=1e-15)
    # the lab-frame motion of one period, every run
    assert result["rotation"] == float(again.rotation) == result["rotation_per_period"]
    assert result["displacement"] == np.asarray(again.displacement).tolist()
    assert result["angular_velocity"] == pytest.approx(result["rotation"] / (2 * np.pi))
    radius = result["circle_radius"]
    if radius is None:  # a straight swimmer
        assert abs(result["rotation"]) < 1e-12 * float(np.max(np.abs(again.body_velocity)))
    else:
        chord = np.hypot(*result["displacement"])
        assert radius == pytest.approx(chord / (2 * abs(np.sin(result["rotation"] / 2))))


@pytest.mark.parametrize("name", list(VARIANTS))
def test_history_is_consistent_with_the_result(run, name):
    _, out, _, result = run(name)
    history = result["history"]
    steps = history["steps_taken"]
    starts = result["config"]["optimiser"]["starts"]
    assert len(history["starts"]) == starts == result["objective"]["starts"]
    assert [s["origin"] for s in history["starts"]] == ["configured"] + ["random"] * (starts - 1)
    assert len(history["best_scaled_value"]) == len(history["best_grad_norm"]) == steps + 1
    per_start = np.array(history["scaled_value_per_start"])
    assert per_start.shape == (steps + 1, starts)
    best = history["starts"][history["best_start"]]
    assert not best["failed"]
    # The optimiser's final value of the best start is what simulate gives again (same samples),
    # up to rounding: at eps = delta = 1e-4 the drift is a 1e-8 fraction of the velocity it
    # averages, and the batched and the concrete computation round differently.
    assert best["final_scaled_value"] == pytest.approx(result["scaled_value"], rel=1e-7)
    assert history["best_scaled_value"][-1] == pytest.approx(result["scaled_value"], rel=1e-7)
    with np.load(out / "result.npz") as npz:
        assert npz["loss_history"].shape == (steps + 1, starts)
        assert float(npz["drift"]) == result["drift"]
        assert npz["tau"].shape == (result["samples"],)


def test_paper_phase_finds_pi_over_2_and_reports_the_shift(run):
    _, _, stdout, result = run("paper_phase.toml")
    stroke, ref = result["stroke"], result["analytic"]
    assert stroke["family"] == "phase" and stroke["amplitudes"] == pytest.approx([1.0, 1.0])
    assert ref["theta"] == pytest.approx(math.pi / 2, abs=1e-12)
    assert ref["theta_shift"] == pytest.approx(stroke["theta"] - ref["theta"], abs=1e-15)
    assert abs(ref["theta_shift"]) < 1e-5  # eps = delta = 1e-3: a tiny, but finite, shift
    assert ref["relative_difference"] == pytest.approx(
        (result["value"] - ref["value"]) / ref["value"], rel=1e-12
    )
    # Every start converged to the same phase.
    finals = [s["final_scaled_value"] for s in result["history"]["starts"]]
    assert all(s["converged"] for s in result["history"]["starts"])
    assert np.ptp(finals) < 1e-9
    assert "theta - theta_analytic" in stdout


def test_overrides_are_applied_and_echoed(run):
    _, _, _, result = run("finite_amplitude.toml")
    assert result["overrides"] == {"steps": 12, "starts": 2}
    assert result["config"]["optimiser"]["steps"] == 12
    assert result["config"]["optimiser"]["starts"] == 2
    assert result["history"]["steps_taken"] <= 12
    assert result["objective"]["budget"] == "amplitude"
    assert result["objective"]["budget_value"] == pytest.approx(math.sqrt(2), rel=1e-15)
    coefficients = np.concatenate(
        [np.ravel(result["stroke"]["cos"]), np.ravel(result["stroke"]["sin"])]
    )
    assert np.linalg.norm(coefficients) == pytest.approx(math.sqrt(2), rel=1e-12)


def test_default_run_writes_the_figures(run):
    status, out, stdout, result = run("default.toml")
    assert status == 0
    expected = ["result.json", "result.npz", *FIGURES, CONVERGENCE, "checkpoint.npz"]
    assert sorted(p.name for p in out.iterdir()) == sorted(expected)  # no temporary files
    assert result["files"] == expected
    for name in (*FIGURES, CONVERGENCE):
        data = (out / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000
    assert result["stroke"]["family"] == "harmonic" and "beta" in result["stroke"]
    assert result["robot"]["optimised"] == ["rho"]
    assert "wrote" in stdout


def test_four_sphere_tree_from_a_config_swims_and_turns(run):
    """configs/four_sphere_turn.toml describes its robot only by data ([robot] kind = "tree")."""
    status, _, _, result = run("four_sphere_turn.toml")
    assert status == 0 and result["robot"]["kind"] == "tree"
    assert result["robot"]["arms"] == [[0, 1], [1, 2], [1, 3]]
    assert result["stroke"]["shape_names"] == ["l1", "phi2", "phi3"]
    assert result["drift"] > 0  # the drift was maximised from a stroke that swims backwards
    assert abs(result["rotation_per_period"]) > 1e-3
    assert np.hypot(*result["displacement_per_period"]) > 1e-3


def test_circle_swimmer_turns_fastest_at_a_quarter_period_lag(run):
    """configs/circle_swimmer.toml: the loop in (l1, l2) is largest at theta = pi/2 (its
    [expect]); equal spheres make the body-frame <U_x> vanish while the lab-frame motion is a
    circle of a couple of arm lengths, counter-clockwise."""
    _, _, stdout, result = run("circle_swimmer.toml")
    assert result["stroke"]["family"] == "phase"
    assert result["stroke"]["sin"][2:] == [[0.0], [0.0]]  # the angles are held
    assert result["rotation"] > 0 and result["value"] == result["rotation"]
    assert abs(result["drift"]) < 1e-12 * np.hypot(*result["displacement"])
    assert 1.0 < result["circle_radius"] < 4.0
    assert "circle      radius" in stdout


def test_steer_turn_improves_on_its_start_at_the_same_power(run):
    _, _, _, result = run("steer_turn.toml")
    history = result["history"]
    start, final = history["scaled_value_per_start"][0][0], history["best_scaled_value"][-1]
    assert final > 10 * start > 0  # from the circle swimmer's stroke: angles free turn faster
    assert result["power"] == pytest.approx(result["objective"]["budget_value"], rel=1e-10)
    amplitudes = np.hypot(result["stroke"]["cos"], result["stroke"]["sin"])
    assert np.max(amplitudes[:, 1]) < 0.05 * np.max(amplitudes[:, 0])  # one harmonic


def test_steer_pose_reaches_its_target(run):
    _, _, stdout, result = run("steer_pose.toml")
    options, reached = result["objective"]["options"], result["objective"]["reached"]
    end = np.asarray(vswim.trajectory(resimulate(result), options["periods"]).poses[-1])
    np.testing.assert_allclose(end, options["target"], atol=1e-9)
    np.testing.assert_allclose(reached["pose"], end, atol=1e-12)
    assert reached["error"] == result["value"] < 1e-9
    assert "reached     pose = [" in stdout


def test_wall_v_swims_slower_than_unbounded_and_reports_its_normal_forces(run):
    """configs/wall_v.toml: the fastest V-robot at h = 0.5 L above a wall (docs/model.md §7)."""
    _, _, stdout, result = run("wall_v.toml")
    assert result["hydro"] == "wall" and result["config"]["model"]["height"] == 0.5
    wall = result["wall"]
    assert wall["height"] == 0.5 and len(wall["normal_force_max"]) == 3
    assert 1e-5 < max(wall["normal_force_max"]) < 1e-3  # O(eps delta / h^2)
    assert wall["wall_clearance"] == pytest.approx(0.5 - max(result["robot"]["physical_radii"]))
    again = resimulate(result)
    stroke = vswim.FourierStroke(cos=np.array(result["stroke"]["cos"]),
                                 sin=np.array(result["stroke"]["sin"]))  # fmt: skip
    robot = vswim.VRobot(result["robot"]["Phi"], result["robot"]["rho"], result["robot"]["delta"])
    unbounded = vswim.simulate(robot, stroke, eps=result["eps"], hydro="rpy", samples=64)
    assert 0.5 < float(again.drift) / float(unbounded.drift) < 0.9
    assert np.max(np.abs(np.asarray(again.normal_force))) == max(wall["normal_force_max"])
    # no closed form near a wall: the small-amplitude certificate of the exact solve instead
    assert result["analytic"]["ratio"] == pytest.approx(1.0, abs=0.03)
    assert "wall        height 0.5 L, normal force |F_n| <=" in stdout


def test_same_config_and_seed_give_identical_files(run, tmp_path):
    _, first, _, _ = run("paper_phase.toml")
    argv = ["run", str(CONFIGS / "paper_phase.toml"), "--out", str(tmp_path), "--no-figures"]
    assert run_cli(argv)[0] == 0
    for name in ("result.json", "result.npz"):
        assert (tmp_path / name).read_bytes() == (first / name).read_bytes(), name


def test_library_run_writes_what_the_command_writes(run, tmp_path):
    """:func:`vswim.app.run.run` is ``vswim run`` without the printing: same files, and the
    summary values of result.json on the result object."""
    _, first, _, expected = run("paper_phase.toml")
    done = run_library(load_config(CONFIGS / "paper_phase.toml"), tmp_path, no_figures=True)
    assert done.out == tmp_path and done.files == ("result.json", "result.npz", "checkpoint.npz")
    for name in ("result.json", "result.npz"):
        assert (tmp_path / name).read_bytes() == (first / name).read_bytes(), name
    assert done.payload == json.loads((tmp_path / "result.json").read_text()) == expected
    assert (done.scaled_value, done.drift) == (expected["scaled_value"], expected["drift"])
    assert done.optimisation.best == expected["history"]["best_start"] and done.warnings == ()


def test_failed_expectation_prints_failed_exits_3_and_writes_the_result(tmp_path):
    text = (CONFIGS / "paper_phase.toml").read_text()
    text = text.replace("analytic_relative = [0, 5e-3]", "scaled_value = [0.5, 1e-3]")
    config = tmp_path / "wrong.toml"
    config.write_text(text)
    status, stdout, stderr = run_cli(
        ["run", str(config), "--out", str(tmp_path / "o"), "--no-figures"]
    )
    assert status == 3  # documented: vswim run --help, README
    assert "scaled_value" in stdout and "FAILED" in stdout
    written = sorted(p.name for p in (tmp_path / "o").iterdir())
    assert written == ["checkpoint.npz", "result.json", "result.npz"]
    assert "FAILED expectation [expect] scaled_value" in stderr
    checks = json.loads((tmp_path / "o" / "result.json").read_text())["expect"]
    assert checks["theta"]["ok"] is True
    assert checks["scaled_value"]["ok"] is False
    assert checks["scaled_value"]["expected"] == 0.5


def test_ill_posed_config_exits_2_and_writes_nothing(tmp_path):
    config = tmp_path / "ill.toml"
    config.write_text('[objective]\nkind = "drift"\nstroke = "fourier"\nbudget = "amplitude"\n')
    out = tmp_path / "out"
    status, stdout, stderr = run_cli(["run", str(config), "--out", str(out)])
    assert status == 2 and stdout == ""
    assert stderr.startswith(f"vswim: error: {config}: [objective] budget")
    assert "ill posed" in stderr and stderr.count("\n") == 1
    assert not out.exists()


def test_infeasible_phase_family_is_a_config_error(tmp_path):
    # The configured small stroke is feasible, but the phase problem's unit amplitudes at
    # eps = 1.2 make the arm length 1 - 1.2 < 0: refused before any work, naming eps.
    config = tmp_path / "infeasible.toml"
    config.write_text(
        '[stroke]\neps = 1.2\ninitial = "coefficients"\n'
        "cos = [[0.1], [0.0]]\nsin = [[0.0], [0.1]]\n[model]\nsamples = 16\n"
    )
    out = tmp_path / "out"
    status, _, stderr = run_cli(["run", str(config), "--out", str(out)])
    assert status == 2 and stderr.count("\n") == 1
    assert '[stroke] eps = 1.2: is too large for stroke = "phase"' in stderr
    assert "arm 0 non-positive (length -0.2)" in stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "argv", [["run"], ["run", "x.toml", "--steps", "0"], ["run", "x.toml", "--starts", "two"]]
)
def test_run_usage_errors_exit_2(argv):
    status, _, stderr = run_cli(argv)
    assert status == 2 and stderr.startswith("vswim: error: ") and "--help" in stderr


def test_run_help_is_complete(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "run" in text and "evaluate" in text and "[objective]" in text
    assert main(["run", "--help"]) == 0
    text = capsys.readouterr().out
    for word in (
        "CONFIG", "--out", "--steps", "--starts", "--no-figures", "--resume", "--checkpoint-every",
        "checkpoint.npz", "SIGINT", "130", "[objective]", "[optimiser]",
        "[expect]", "drift", "reverse", "efficiency", "phase", "harmonic", "fourier", "fixed",
        "budget", "result.json", "result.npz", CONVERGENCE, *FIGURES, "FAILED", "exit status",
        "3 an [expect] check failed", "compiling",
    ):  # fmt: skip
        assert word in text, word


def test_free_split_run_reports_its_gain_over_equal_amplitudes(run):
    _, _, stdout, result = run("default.toml")
    analytic = result["analytic"]
    # the small-amplitude equal split at this norm and geometry is the paper's formula
    robot = result["robot"]
    _, equal = best_phase_efficiency(
        robot["Phi"], robot["rho"], robot["delta"], result["eps"], "rpy"
    )
    assert analytic["equal_split_value"] == pytest.approx(float(equal), rel=1e-12)
    assert analytic["gain_over_equal_split"] > 0
    equal = analytic["equal_split_value"] / result["objective"]["scale"]
    split = analytic["value"] / analytic["equal_split_value"] - 1
    lines = stdout.splitlines()
    start = lines.index(
        "  vs equal    the paper's equal amplitudes (one mode, best theta, same norm, small "
        f"amplitude): {equal:.7g};"
    )
    assert lines[start + 1 : start + 3] == [
        "              this optimum (one mode, split free, eps = 0.1, simulated) is "
        f"{analytic['gain_over_equal_split']:+.3%} above it;",
        f"              the free split alone (one mode, small amplitude) is {split:+.3%} above it",
    ]


def test_finite_amplitude_summary_says_its_gain_comes_from_six_free_modes(run):
    # the gain over equal amplitudes there is that of six free modes at eps = 0.3 (+142%), not
    # of the split, which alone gains under 1% at small amplitude
    _, _, stdout, result = run("finite_amplitude.toml")
    analytic = result["analytic"]
    gain = analytic["gain_over_equal_split"]
    split = analytic["value"] / analytic["equal_split_value"] - 1
    assert gain > 1.0 and 0 < split < 0.01
    assert "free split gains" not in stdout
    assert f"this optimum (6 free modes, eps = 0.3, simulated) is {gain:+.3%} above" in stdout
    assert f"the free split alone (one mode, small amplitude) is {split:+.3%} above it" in stdout


def test_a_run_that_stops_at_step_0_finishes(tmp_path):
    # every start converged at its starting point (gradient norm below the tolerance): no
    # step is taken, and the run still writes its results (the bar closes at 0 steps)
    config = tmp_path / "done.toml"
    config.write_text("[optimiser]\ntolerance = 1e3\nstarts = 2\n")
    status, stdout, stderr = run_cli(
        ["run", str(config), "--out", str(tmp_path / "o"), "--no-figures"], tty=True
    )
    assert status == 0, stderr
    assert "optimising (compiling)" in stderr and "writing the results" in stderr
    result = json.loads((tmp_path / "o" / "result.json").read_text())
    assert result["history"]["steps_taken"] == 0 and "0 steps" in stdout


def test_progress_on_a_terminal_says_compiling_then_the_final_stages(tmp_path):
    argv = ["run", str(CONFIGS / "paper_phase.toml"), "--out", str(tmp_path / "o"),
            "--starts", "1"]  # fmt: skip
    status, _, stderr = run_cli(argv, tty=True)
    assert status == 0, stderr
    stages = [
        "optimising (compiling) [",  # before the first step is done
        "optimising: ",  # the bar, from the first step on
        "best V / (eps^2 delta) = ",
        "simulating the optimum [",
        "drawing the figures and writing the results [",
    ]
    where = [stderr.find(text) for text in stages]
    assert -1 not in where and where == sorted(where), stderr
    status, _, stderr = run_cli([*argv, "--no-figures"], tty=True)
    assert status == 0 and "writing the results [" in stderr and "drawing" not in stderr
    status, _, stderr = run_cli([*argv, "--no-figures"])  # not a terminal: no bar
    assert (status, stderr) == (0, "")


# --- a NaN in the objective is never a result ----------------------------------------------------

NAN_CONFIG = """\
[robot]
kind = "v"
Phi = 1.2
rho = 0.3
delta = 0.05
[stroke]
eps = 0.2
initial = "harmonic"
theta = 0.15
seed = {seed}
[model]
hydro = "rpy"
samples = 15
[objective]
kind = "drift"
stroke = "phase"
[optimiser]
name = "adam"
learning_rate = 0.1
steps = 60
starts = 2
[output]
figures = false
"""


@pytest.fixture
def nan_between(monkeypatch):
    """``nan_between(lo, hi)``: the objective the optimiser sees is NaN for ``lo < theta < hi``
    (a fault injected into ``vswim.optimise``; compiled steps are dropped before and after)."""

    def clear():
        for fn in (optimise_module._start, optimise_module._step):
            fn.clear_cache()

    def install(lo, hi):
        def evaluate(problem, params):
            ev = objectives.evaluate(problem, params)
            theta = jnp.pi * jax.nn.sigmoid(params["theta"])
            return ev._replace(loss=jnp.where((theta > lo) & (theta < hi), jnp.nan, ev.loss))

        monkeypatch.setattr(optimise_module.step, "evaluate", evaluate)
        monkeypatch.setattr(optimise_module.step, "loss", lambda pb, p: evaluate(pb, p).loss)
        clear()

    yield install
    monkeypatch.undo()
    clear()


def test_nan_in_every_start_exits_1_writes_no_result_and_keeps_the_last_good_iterates(
    tmp_path, nan_between
):
    nan_between(0.9, math.pi)  # both starts (theta = 0.15 and 0.58) must cross theta = 0.9
    config = tmp_path / "nan.toml"
    config.write_text(NAN_CONFIG.format(seed=3))
    out = tmp_path / "out"
    status, stdout, stderr = run_cli(["run", str(config), "--out", str(out)])
    assert status == 1 and stdout == "" and stderr.count("\n") == 1
    assert stderr.startswith("vswim: error: every start stopped on a bad iterate: start 0 at step")
    assert stderr.count("the objective is not finite") == 2
    assert f"nothing is written but the last good iterates, in {out / 'checkpoint.npz'}" in stderr
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.npz"]
    with np.load(out / "checkpoint.npz") as npz:
        header = json.loads(npz["checkpoint.json"])
        leaves = {leaf["path"]: npz[f"leaves/{i:04d}"] for i, leaf in enumerate(header["leaves"])}
    theta = np.pi / (1 + np.exp(-leaves[".params['theta']"]))
    assert np.isfinite(theta).all() and (theta <= 0.9).all() and (theta > 0.5).all()
    assert np.isfinite(leaves[".loss_history"]).all() and leaves[".failed"].all()


def test_nan_in_one_start_leaves_it_out_of_the_result_with_a_warning(tmp_path, nan_between):
    nan_between(0.9, 1.2)  # start 0 (theta = 0.15) must cross it; start 1 (2.66) need not
    config = tmp_path / "nan.toml"
    config.write_text(NAN_CONFIG.format(seed=1))
    out = tmp_path / "out"
    status, _, stderr = run_cli(["run", str(config), "--out", str(out)])
    assert status == 0
    warning = [line for line in stderr.splitlines() if "warning" in line]
    assert len(warning) == 1 and warning[0].startswith(
        "vswim: warning: start 0 (configured) at step "
    )
    assert warning[0].endswith("the objective is not finite; that start is left out of the result")
    result = json.loads((out / "result.json").read_text())
    history = result["history"]
    first, second = history["starts"]
    assert first["failed"] and first["failure"] == "the objective is not finite"
    assert isinstance(first["failure_step"], int) and first["failure_step"] >= 1
    assert not second["failed"] and second["failure"] is None and history["best_start"] == 1
    for key in ("value", "scaled_value", "drift", "power", "efficiency"):
        assert math.isfinite(result[key]), key
    # the failed start's curve stops at its last good value instead of recording the NaN
    assert None not in np.ravel(history["scaled_value_per_start"]).tolist()
    assert 1.2 < result["stroke"]["theta"] < 2.0


# --- resolution_error: the optimum simulated again at four times the samples ------------------


def _relative_change(a, b, floor: float) -> float:
    """``|a - b| / max(|a|, |b|, floor)``, a vector by its Euclidean norm (README, result.json's
    ``resolution_error``)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(a), np.linalg.norm(b), floor))


def _objective_value(result: dict, period: vswim.SwimResult) -> float | None:
    """The objective's value of a simulated period, written out per kind (as in
    test_reported_values_are_those_of_simulate); ``None`` for the pose error, which this
    module composes another way (to 1e-6, too coarse for a change between sample counts)."""
    kind = result["objective"]["kind"]
    if kind == "rotation":
        return result["objective"]["options"]["sign"] * float(period.rotation)
    field = {"drift": "drift", "reverse": "drift", "efficiency": "efficiency",
             "efficiency_pull": "efficiency_pull"}.get(kind)  # fmt: skip
    return None if field is None else float(getattr(period, field))


def _expected_resolution(result: dict) -> dict[str, float]:
    """resolution_error computed here: the written robot and stroke simulated by
    ``vswim.simulate`` at N and 4 N samples, each quantity's change over the larger of its
    magnitudes and its floor (1e-8 of the mean body speed S for the drift, 2 pi of that for the
    rotation and displacement per period, 1e-8 of <|p|> for the power, the efficiency of a
    drift at its floor, the objective's natural unit for the value)."""
    n = result["samples"]
    coarse, fine = resimulate(result), resimulate(result, samples=4 * n)
    floor = 1e-8 * float(np.mean(np.linalg.norm(np.asarray(fine.body_velocity), axis=1)))
    power = float(fine.power)
    floors = {
        "drift": floor,
        "power": 1e-8 * float(np.mean(np.abs(np.asarray(fine.instantaneous_power)))),
        "efficiency": sum(result["robot"]["drag_radii"]) * floor**2 / power,
        "rotation": 2 * np.pi * floor,
        "displacement": 2 * np.pi * floor,
    }
    if "efficiency_pull" in result:  # E_pull = D V^2 / P, its floor that of D
        floors["efficiency_pull"] = float(fine.pull_drag) * floor**2 / power
    expected = {
        name: _relative_change(getattr(coarse, name), getattr(fine, name), floors[name])
        for name in floors
    }
    value_n, value_4n = _objective_value(result, coarse), _objective_value(result, fine)
    if value_n is not None:
        unit = result["objective"]["scale"]
        expected["value"] = _relative_change(value_n, value_4n, unit)
    return expected


@pytest.mark.parametrize("name", list(VARIANTS))
def test_resolution_error_is_the_change_at_four_times_the_samples(run, name):
    _, _, _, result = run(name)
    error, entry = result["resolution_error"], result["resolution"]
    n = result["samples"]
    assert (entry["samples"], entry["check_samples"]) == (n, 4 * n)
    pull = {"efficiency_pull"} if "efficiency_pull" in result else set()
    assert set(error) == {"drift", "power", "efficiency", "rotation", "displacement", "value",
                          "max"} | pull  # fmt: skip
    for key, value in _expected_resolution(result).items():
        assert error[key] == pytest.approx(value, rel=1e-9, abs=1e-15), key
    # the pose error: its values at N are the written ones, its change the same measure
    at_n, at_4n = entry["at_samples"], entry["at_check_samples"]
    assert at_n["value"] == result["value"] and at_n["drift"] == result["drift"]
    unit = result["objective"]["scale"]
    assert error["value"] == pytest.approx(
        _relative_change(at_n["value"], at_4n["value"], unit), rel=1e-12
    )
    assert error["max"] == max(v for k, v in error.items() if k != "max")
    assert entry["worst"] == max((k for k in error if k != "max"), key=error.get)
    # the shipped configs are resolved (in these reduced variants too): no warning
    assert entry["ok"] and error["max"] <= 1e-6, (name, entry["worst"], error["max"])


UNDER_RESOLVED = """\
[robot]
kind = "v"
Phi = 1.2
rho = 0.3
delta = 0.05
[stroke]
eps = 0.3
initial = "harmonic"
[model]
hydro = "rpy"
samples = 6
[objective]
kind = "drift"
stroke = "phase"
[optimiser]
steps = 3
starts = 1
[output]
figures = false
"""


def test_an_under_resolved_run_warns_and_names_samples(tmp_path):
    config = tmp_path / "coarse.toml"
    config.write_text(UNDER_RESOLVED)
    status, _, stderr = run_cli(["run", str(config), "--out", str(tmp_path / "o")])
    assert status == 0, stderr
    result = json.loads((tmp_path / "o" / "result.json").read_text())
    expected = _expected_resolution(result)
    worst = max(expected, key=expected.get)
    assert expected[worst] > 1e-6  # a one-mode stroke at eps = 0.3 needs more than 6 samples
    assert result["resolution_error"]["max"] == pytest.approx(expected[worst], rel=1e-9)
    assert not result["resolution"]["ok"] and result["resolution"]["worst"] == worst
    lines = [line for line in stderr.splitlines() if "warning" in line]
    assert lines == [
        "vswim: warning: the period means are not resolved in time: the "
        f"{worst} changes by {expected[worst]:.2g} (relative) from [model] samples = 6 to 24 "
        "samples, more than 1e-06 (result.json: resolution_error); raise samples in [model] "
        "(e.g. to 12) and run it again"
    ]
    # the library reports it through warn and in RunResult.warnings
    seen: list[str] = []
    done = run_library(config, tmp_path / "lib", warn=seen.append)
    assert seen == [lines[0].removeprefix("vswim: warning: ")] and done.warnings == tuple(seen)
    # 12 samples resolve it better, by orders of magnitude (spectral convergence)
    config.write_text(UNDER_RESOLVED.replace("samples = 6", "samples = 12"))
    status, _, _ = run_cli(["run", str(config), "--out", str(tmp_path / "fine")])
    finer = json.loads((tmp_path / "fine" / "result.json").read_text())
    assert status == 0 and finer["resolution_error"]["max"] < 1e-2 * expected[worst]


def _program_names() -> set[str]:
    """The functions vswim compiles as programs, read from its sources: decorated with ``jit``
    (or ``functools.partial(jit, ...)``), or passed to ``jit(...)`` or ``at_the_edge(...)``
    (``jit(jax.vmap(f))`` is named after ``f``)."""

    def named(node: ast.expr) -> str | None:
        while isinstance(node, ast.Call) and node.args:
            node = node.args[0]
        if isinstance(node, ast.Name):
            return node.id
        if isinstance(node, ast.Attribute):
            return node.attr
        return "<lambda>" if isinstance(node, ast.Lambda) else None

    def compiles(node: ast.expr) -> bool:
        name = named(node) if isinstance(node, (ast.Name, ast.Attribute)) else None
        return name in ("jit", "at_the_edge")

    names: set[str] = set()
    for path in (ROOT / "src" / "vswim").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and any(
                compiles(d)
                or (
                    isinstance(d, ast.Call)
                    and (compiles(d.func) or (d.args and compiles(d.args[0])))
                )
                for d in node.decorator_list
            ):
                names.add(node.name)
            elif isinstance(node, ast.Call) and compiles(node.func) and node.args:
                names.add(named(node.args[0]) or "")
    return names


@pytest.mark.parametrize(
    "name",
    ["paper_phase.toml", "default.toml", "wall_v.toml"],
)
def test_a_run_applies_no_jax_operation_outside_its_programs(tmp_path, name):
    """Every program a run compiles (or reads from the cache) is one of vswim's: no JAX
    operation is applied on its own (each would trace, lower and compile a program of one
    operation, about 10-20 ms apiece, also on a warm start). The in-memory caches are cleared
    first, so that what an earlier test compiled is compiled, and logged, again. The V-robot
    in free space and near the wall; the constructors of the steering V, the linear chain and
    the tree (their radii normalisation, which as one program rounds differently) and the
    pose objective's report still apply single operations."""
    programs = _program_names()
    assert {"_simulate", "_start", "_step", "decode"} <= programs  # the reader finds them
    compiled: list[str] = []

    class Log(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            found = re.search(r"Finished XLA compilation of jit\((.+?)\) in", record.getMessage())
            if found:
                compiled.append(found.group(1))

    handler, logger = Log(), logging.getLogger("jax._src.dispatch")  # where JAX logs it
    logger.addHandler(handler)
    jax.clear_caches()
    args = [a for a in VARIANTS[name] if a != "--no-figures"] + ["--no-figures"]
    # for every thread (the optimiser's programs compile in the background)
    previous = jax.config.jax_log_compiles
    jax.config.update("jax_log_compiles", True)
    try:
        status = main(["run", str(CONFIGS / name), "--out", str(tmp_path / "o"), *args])
    finally:
        jax.config.update("jax_log_compiles", previous)
        logger.removeHandler(handler)
    assert status == 0
    assert {"_start", "_step"} <= set(compiled)  # the log was read
    assert [n for n in compiled if n not in programs] == []
