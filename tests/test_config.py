"""The strict TOML config loader: defaults, round trips, and one clear line per bad input."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import vswim
from vswim import analytic
from vswim.app.config import (
    SECTIONS,
    Config,
    ConfigError,
    ObjectiveConfig,
    build_optimiser,
    build_problem,
    build_robot,
    build_stroke,
    load_config,
    parse_config,
)
from vswim.optimise import Optimiser

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "configs" / "default.toml"


def write(tmp_path: Path, text: str, name: str = "c.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def load_error(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message


# ---------------------------------------------------------------------------------------------
# Valid configs
# ---------------------------------------------------------------------------------------------


def test_default_file_optimises_efficiency_from_the_papers_maximal_drift_case():
    cfg = load_config(DEFAULT)
    assert cfg.robot.kind == "v"
    assert cfg.robot.Phi == pytest.approx(math.pi / 2, abs=1e-15)
    assert cfg.robot.rho == pytest.approx(analytic.RHO_MAX_DRIFT, abs=1e-12)
    assert (cfg.robot.delta, cfg.stroke.eps, cfg.model.hydro, cfg.model.samples) == (
        0.01,
        0.1,
        "rpy",
        64,
    )
    assert cfg.stroke.initial == "harmonic"
    assert cfg.stroke.theta == pytest.approx(math.pi / 2, abs=1e-15)
    o = cfg.objective
    assert (o.kind, o.stroke, o.geometry) == ("efficiency", "harmonic", ("rho",))
    assert o.amplitude == pytest.approx(math.sqrt(2), rel=1e-15)


def test_empty_file_gives_the_documented_defaults(tmp_path):
    cfg = load_config(write(tmp_path, "# nothing\n"))
    assert cfg == Config()
    assert cfg.robot.rho == analytic.RHO_MAX_DRIFT
    assert cfg.output == SECTIONS["output"]("results", True)
    assert cfg.source == str(tmp_path / "c.toml")


def test_sections_match_config_fields():
    fields = [f.name for f in Config.__dataclass_fields__.values() if f.name != "source"]
    assert list(SECTIONS) == fields


@pytest.mark.parametrize(
    "data",
    [
        {},
        {"robot": {"kind": "linear", "radii": [1, 2, 1.5], "delta": 0.02}},
        {"stroke": {"initial": "random", "modes": 3, "seed": 7}},
        {"stroke": {"initial": "coefficients", "cos": [[1, 0], [0, 0.5]], "sin": [[0, 0], [1, 0]]}},
        {"stroke": {"modes": 2, "theta": 1.0, "theta1": 0.3}, "model": {"hydro": "paper"}},
    ],
)
def test_to_dict_round_trips_through_parse_and_json(data):
    cfg = parse_config(data)
    echoed = cfg.to_dict()
    assert parse_config(echoed) == cfg
    assert parse_config(json.loads(json.dumps(echoed))) == cfg
    np.testing.assert_array_equal(build_stroke(parse_config(echoed)).cos, build_stroke(cfg).cos)


def test_int_is_accepted_where_a_float_is_expected():
    cfg = parse_config({"robot": {"Phi": 1, "rho": 1}, "stroke": {"theta": 2}})
    assert isinstance(cfg.robot.Phi, float) and cfg.robot.Phi == 1.0
    assert isinstance(cfg.stroke.theta, float)


def test_harmonic_with_several_modes_puts_the_harmonic_in_mode_one():
    stroke = build_stroke(parse_config({"stroke": {"modes": 3, "theta": 1.2, "theta1": 0.4}}))
    first = vswim.harmonic_stroke(1.2, 0.4)
    assert stroke.cos.shape == (2, 3)
    np.testing.assert_allclose(stroke.cos[:, :1], first.cos, rtol=0, atol=0)
    np.testing.assert_allclose(stroke.sin[:, :1], first.sin, rtol=0, atol=0)
    assert not np.any(stroke.cos[:, 1:]) and not np.any(stroke.sin[:, 1:])


def test_random_stroke_has_unit_rms_rows_and_depends_only_on_the_seed():
    def stroke(seed):
        data = {"stroke": {"initial": "random", "modes": 3, "seed": seed}}
        return build_stroke(parse_config(data))

    a, b, c = stroke(5), stroke(5), stroke(6)
    np.testing.assert_array_equal(a.cos, b.cos)
    assert not np.allclose(a.cos, c.cos)
    # <q~_i^2> over a period, sampled on a fine grid, is 1 for each row.
    tau = 2 * np.pi * np.arange(64) / 64
    k = np.arange(1, 4)
    q = (
        np.cos(np.outer(tau, k)) @ np.asarray(a.cos).T
        + np.sin(np.outer(tau, k)) @ np.asarray(a.sin).T
    )
    np.testing.assert_allclose(np.mean(q**2, axis=0), 1.0, rtol=1e-12)
    # Documented recipe: default_rng(seed).standard_normal((2, 2, K)), rows scaled.
    z = np.random.default_rng(5).standard_normal((2, 2, 3))
    rms = np.sqrt(0.5 * np.sum(z[0] ** 2 + z[1] ** 2, axis=1))
    np.testing.assert_allclose(a.cos, z[0] / rms[:, None], rtol=1e-15)


def test_coefficients_infer_modes_and_build_the_robots():
    cfg = parse_config(
        {
            "robot": {"kind": "linear", "radii": [1, 1, 1]},
            "stroke": {
                "initial": "coefficients",
                "cos": [[1, 0, 0], [0, 0, 0]],
                "sin": [[0] * 3, [1, 0, 0]],
            },
        }
    )
    assert cfg.stroke.modes == 3
    assert isinstance(build_robot(cfg), vswim.LinearRobot)
    assert cfg.robot.Phi is None and cfg.robot.rho is None


# ---------------------------------------------------------------------------------------------
# Bad configs: one line naming file, section, key and what is allowed
# ---------------------------------------------------------------------------------------------

BAD = {
    # unknown keys and sections, with the closest valid name
    "unknown key": ("[robot]\nPhy = 1.0\n", ["[robot] Phy = 1.0", "did you mean 'Phi'?"]),
    "unknown key, case": ("[stroke]\nEPS = 0.1\n", ["[stroke] EPS", "did you mean 'eps'?"]),
    "unknown section": ("[robt]\nPhi = 1.0\n", ["[robt]", "did you mean [robot]?"]),
    "key outside a section": ("eps = 0.1\n", ["eps = 0.1", "did you mean [stroke] eps?"]),
    "sub-table": ("[robot.extra]\na = 1\n", ["[robot] extra", "unknown key"]),
    "variant key": ('[robot]\nkind = "linear"\nPhi = 1.0\n', ["[robot] Phi = 1.0", 'kind = "v"']),
    "variant key 2": (
        '[stroke]\ninitial = "random"\ntheta = 1.0\n',
        ["[stroke] theta", "harmonic"],
    ),
    "choice": ('[robot]\nkind = "V-shape"\n', ['[robot] kind = "V-shape"', '"v", "linear"']),
    "hydro": ('[model]\nhydro = "RPY"\n', ['[model] hydro = "RPY"', "'rpy'", 'did you mean "rpy"']),
    "missing coefficients": ('[stroke]\ninitial = "coefficients"\n', ["[stroke] cos", "required"]),
    "modes mismatch": (
        '[stroke]\ninitial = "coefficients"\nmodes = 2\n'
        "cos = [[1.0], [0.0]]\nsin = [[0.0], [1.0]]\n",
        ["[stroke] modes = 2", "must equal"],
    ),
    # wrong types
    "bool for float": ("[robot]\nPhi = true\n", ["[robot] Phi = true", "must be a number"]),
    "string for float": ('[stroke]\neps = "0.1"\n', ['[stroke] eps = "0.1"', "must be a number"]),
    "float for int": ("[model]\nsamples = 256.0\n", ["[model] samples = 256.0", "integer"]),
    "bool for int": ("[stroke]\nmodes = true\n", ["[stroke] modes = true", "integer"]),
    "int for bool": ("[output]\nfigures = 1\n", ["[output] figures = 1", "true or false"]),
    "table for section": ("robot = 3\n", ["[robot]", "must be a table"]),
    "ragged rows": (
        '[stroke]\ninitial = "coefficients"\n'
        "cos = [[1.0, 0.0], [0.0]]\nsin = [[0.0, 0.0], [1.0, 0.0]]\n",
        ["[stroke] cos", "same length"],
    ),
    # non-finite
    "nan": ("[robot]\nPhi = nan\n", ["[robot] Phi = nan", "finite"]),
    "inf": ("[stroke]\neps = inf\n", ["[stroke] eps = inf", "finite"]),
    "inf in array": (
        '[robot]\nkind = "linear"\nradii = [1.0, inf, 1.0]\n',
        ["[robot] radii", "finite"],
    ),
    # out of range (the reasons are the library's own, see test_ranges_come_from_the_library)
    "Phi": ("[robot]\nPhi = 4.0\n", ["[robot] Phi = 4.0: must lie in (0, pi)"]),
    "rho": ("[robot]\nrho = 0\n", ["[robot] rho = 0: must lie in (0, inf)"]),
    "delta": ("[robot]\ndelta = -0.01\n", ["[robot] delta = -0.01: must lie in (0, inf)"]),
    "radii": ('[robot]\nkind = "linear"\nradii = [1, -1, 1]\n', ["[robot] radii", "(0, inf)"]),
    "radii shape": ('[robot]\nkind = "linear"\nradii = [1]\n', ["[robot] radii", "n >= 2"]),
    "rest_lengths shape": (
        '[robot]\nkind = "linear"\nradii = [1, 1, 1, 1]\n',
        ["[robot] rest_lengths", "n - 1 = 3 entries", "one rest length per arm"],
    ),
    "overlap at rest": (
        '[robot]\nkind = "linear"\ndelta = 0.3\nrest_lengths = [0.3, 1.7]\n',
        ["[robot] rest_lengths", "overlap at rest"],
    ),
    "eps": ("[stroke]\neps = -0.1\n", ["[stroke] eps = -0.1: must lie in [0, inf)"]),
    "modes": ("[stroke]\nmodes = 0\n", ["[stroke] modes = 0", "K >= 1"]),
    "samples": ("[model]\nsamples = 2\n", ["[model] samples = 2: must be at least 2 K + 1 = 3"]),
    "samples for modes": ("[stroke]\nmodes = 200\n", ["[model] samples", "2 K + 1 = 401"]),
    "seed": ('[stroke]\ninitial = "random"\nseed = -1\n', ["[stroke] seed = -1"]),
    "empty dir": ('[output]\ndir = ""\n', ['[output] dir = ""', "empty"]),
    # infeasible strokes
    "overlap": ("[robot]\ndelta = 0.7\n", ["[stroke]", "infeasible", "spheres overlap"]),
    "arm length": ("[stroke]\neps = 1.5\n", ["[stroke]", "infeasible", "arm 0 non-positive"]),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_value_is_one_line_naming_section_and_key(tmp_path, name):
    text, expected = BAD[name]
    message = load_error(write(tmp_path, text))
    for part in expected:
        assert part in message, message


def test_ranges_come_from_the_library():
    for kwargs, key, value in [
        ({"Phi": 4.0, "rho": 0.3, "delta": 0.01}, "Phi", 4.0),
        ({"Phi": 1.0, "rho": -2.0, "delta": 0.01}, "rho", -2.0),
    ]:
        with pytest.raises(ValueError) as lib:
            vswim.VRobot(**kwargs)
        reason = str(lib.value).removeprefix(f"{key} ").split(", got")[0]
        with pytest.raises(ConfigError) as ours:
            parse_config({"robot": {key: value}}, "x.toml")
        assert str(ours.value) == f"x.toml: [robot] {key} = {value!r}: {reason}"


def test_overlap_is_checked_at_every_configured_sample(tmp_path):
    # A stroke whose arm length dips sharply between the points of a 9-sample grid: a cheap
    # 9-sample check misses the overlap, the check at the configured 256 samples finds it.
    k = np.arange(1, 5)
    dip = np.pi / 9
    cos = [list(-np.cos(k * dip) / 4), [0.0] * 4]
    sin = [list(-np.sin(k * dip) / 4), [0.0] * 4]
    data = {
        "robot": {"delta": 0.36},
        "stroke": {"initial": "coefficients", "eps": 0.5, "cos": cos, "sin": sin},
        "model": {"samples": 256},
        # optimised as given (at its own power), not as the unit-amplitude phase family
        "objective": {"stroke": "fourier", "budget": "power"},
    }
    coarse = parse_config({**data, "model": {"samples": 9}})
    few = vswim.simulate(build_robot(coarse), build_stroke(coarse), eps=0.5, hydro="rpy", samples=9)
    assert float(np.min(few.clearance)) > 0
    with pytest.raises(ConfigError, match=r"infeasible .*spheres overlap"):
        parse_config(data)


def test_missing_file(tmp_path):
    assert "no such config file" in load_error(tmp_path / "absent.toml")


def test_directory(tmp_path):
    assert "is a directory" in load_error(tmp_path)


def test_non_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(
        "[robot]\n# angle \u03c6 in degr\u00e9s\nPhi = 1.0\n".encode("latin-1", "replace")
    )
    assert "not UTF-8" in load_error(path)


def test_invalid_toml(tmp_path):
    message = load_error(write(tmp_path, "[robot]\nPhi = 1.0 rad\n"))
    assert "invalid TOML" in message and "line 2" in message


def test_utf8_with_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf[robot]\nPhi = 1.0\n")
    assert load_config(path).robot.Phi == 1.0


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)


# ---------------------------------------------------------------------------------------------
# [objective], [optimiser], [expect]
# ---------------------------------------------------------------------------------------------

BAD_RUN = {
    # ill-posed problems, refused by vswim.objectives.Problem with its reason
    "drift with an amplitude budget": (
        '[objective]\nkind = "drift"\nstroke = "fourier"\nbudget = "amplitude"\n',
        ['[objective] budget = "amplitude"', "ill posed", "multiplies the drift by k"],
    ),
    "reverse with a free stroke": (
        '[objective]\nkind = "reverse"\nstroke = "fourier"\nbudget = "power"\n',
        ['[objective] stroke = "fourier"', "run backwards"],
    ),
    "fixed stroke, no geometry": (
        '[objective]\nstroke = "fixed"\n',
        ['[objective] stroke = "fixed"', "leaves nothing free"],
    ),
    "geometry of the linear robot": (
        '[robot]\nkind = "linear"\n[objective]\ngeometry = ["rho"]\n',
        ["[objective] geometry", "V-robot only"],
    ),
    "fourier needs a budget": (
        '[objective]\nstroke = "fourier"\n',
        ["[objective] budget", "required"],
    ),
    "budget for a phase stroke": (
        '[objective]\nbudget = "power"\n',
        ['[objective] budget = "power"', 'only to stroke = "fourier"'],
    ),
    "amplitude for a phase stroke": (
        "[objective]\namplitude = 1.0\n",
        ["[objective] amplitude = 1.0", "applies only to", "unit amplitudes"],
    ),
    "power with an amplitude budget": (
        '[objective]\nkind = "efficiency"\nstroke = "fourier"\nbudget = "amplitude"\npower = 1.0\n',
        ["[objective] power = 1.0", 'budget = "power"'],
    ),
    # ranges, from the Problem
    "amplitude": (
        '[objective]\nstroke = "harmonic"\namplitude = 0\n',
        ["[objective] amplitude = 0: must be > 0"],
    ),
    "default amplitude": (
        '[stroke]\ninitial = "coefficients"\ncos = [[0.0], [0.0]]\nsin = [[0.0], [0.0]]\n'
        '[objective]\nstroke = "harmonic"\n',
        ["[objective] amplitude: must be > 0", "the default, the initial stroke's"],
    ),
    "Phi_bounds order": (
        '[objective]\ngeometry = ["Phi"]\nPhi_bounds = [2.0, 1.0]\n',
        ["[objective] Phi_bounds = [2.0, 1.0]: must be [low, high] with low < high"],
    ),
    "Phi_bounds range": (
        '[objective]\ngeometry = ["Phi"]\nPhi_bounds = [0.0, 2.0]\n',
        ["[objective] Phi_bounds = [0.0, 2.0]: must lie within (0, pi)"],
    ),
    "robot outside the box": (
        '[objective]\ngeometry = ["Phi", "rho"]\nPhi_bounds = [0.3, 1.5]\n',
        ["[objective] Phi_bounds = [0.3, 1.5]", "Phi = 1.57", "lies outside"],
    ),
    "rho_bounds sign": (
        '[objective]\ngeometry = ["rho"]\nrho_bounds = [-1.0, 2.0]\n',
        ["[objective] rho_bounds = [-1.0, 2.0]: must be positive"],
    ),
    "bounds length": (
        '[objective]\ngeometry = ["rho"]\nrho_bounds = [1.0]\n',
        ["[objective] rho_bounds = [1.0]", "two numbers"],
    ),
    "bounds that do not apply": (
        '[objective]\ngeometry = ["rho"]\nPhi_bounds = [0.5, 2.5]\n',
        ["[objective] Phi_bounds", 'geometry includes "Phi"'],
    ),
    # choices and types
    "kind": ('[objective]\nkind = "speed"\n', ['[objective] kind = "speed"', '"drift"']),
    "stroke choice": ('[objective]\nstroke = "Phase"\n', ['did you mean "phase"']),
    "geometry entry": ('[objective]\ngeometry = ["rh"]\n', ['"rh" is not one of', '"rho"']),
    "geometry type": ('[objective]\ngeometry = "rho"\n', ["[objective] geometry", "array"]),
    "geometry twice": ('[objective]\ngeometry = ["rho", "rho"]\n', ["twice"]),
    "objective key": ("[objective]\nknd = 1\n", ["[objective] knd", "did you mean 'kind'?"]),
    "optimiser name": ('[optimiser]\nname = "sgd"\n', ['[optimiser] name = "sgd"', '"lbfgs"']),
    "learning rate for lbfgs": (
        "[optimiser]\nlearning_rate = 0.1\n",
        ["[optimiser] learning_rate = 0.1", 'name = "adam"'],
    ),
    "memory for adam": ('[optimiser]\nname = "adam"\nmemory = 5\n', ['name = "lbfgs"']),
    "learning rate": (
        '[optimiser]\nname = "adam"\nlearning_rate = -0.1\n',
        ["[optimiser] learning_rate = -0.1: must be > 0"],
    ),
    "steps": ("[optimiser]\nsteps = 0\n", ["[optimiser] steps = 0: must be an integer >= 1"]),
    "tolerance": ("[optimiser]\ntolerance = 0\n", ["[optimiser] tolerance = 0: must be > 0"]),
    "rtol": ("[optimiser]\nrtol = -1e-9\n", ["[optimiser] rtol = -1e-09: must be > 0"]),
    "patience": ("[optimiser]\npatience = 0\n", ["[optimiser] patience = 0"]),
    "starts": ("[optimiser]\nstarts = 0\n", ["[optimiser] starts = 0: must be an integer >= 1"]),
    "starts type": ("[optimiser]\nstarts = 2.0\n", ["[optimiser] starts = 2.0", "integer"]),
    "tolerance misspelt": ("[optimiser]\ntolerence = 1e-9\n", ["did you mean 'tolerance'?"]),
    "expect shape": ("[expect]\nrho = 0.15\n", ["[expect] rho = 0.15", "array"]),
    "expect length": ("[expect]\nrho = [0.15]\n", ["[expect] rho = [0.15]", "[value, atol]"]),
    "expect atol": ("[expect]\nrho = [0.15, -1]\n", ["[expect] rho", "atol", ">= 0"]),
    "expect key": ("[expect]\nscaled = [1, 0.1]\n", ["did you mean 'scaled_value'?"]),
    "expect theta": (
        '[objective]\nstroke = "fixed"\ngeometry = ["rho"]\n[expect]\ntheta = [1.5, 0.1]\n',
        ["[expect] theta", '"phase" or "harmonic"'],
    ),
    "expect Phi of a linear robot": (
        '[robot]\nkind = "linear"\n[expect]\nPhi = [1.5, 0.1]\n',
        ["[expect] Phi", "V-robot"],
    ),
    "expect analytic value": (
        "[expect]\nanalytic_relative = [1, 0.1]\n",
        ["[expect] analytic_relative", "must be 0"],
    ),
    "expect analytic without a reference": (
        '[objective]\nstroke = "fixed"\ngeometry = ["rho"]\n[expect]\n'
        "analytic_relative = [0, 0.1]\n",
        ["[expect] analytic_relative", "no small-amplitude reference"],
    ),
    "seed": ("[stroke]\nseed = -1\n", ["[stroke] seed = -1", "[0, 2^63)"]),
    "min_clearance": (
        "[objective]\nmin_clearance = 1.5\n",
        ["[objective] min_clearance = 1.5", "[0, 1)"],
    ),
}


@pytest.mark.parametrize("name", list(BAD_RUN))
def test_bad_run_section_is_one_line_naming_section_and_key(tmp_path, name):
    text, expected = BAD_RUN[name]
    message = load_error(write(tmp_path, text))
    for part in expected:
        assert part in message, message


def test_min_clearance_reaches_the_problem_and_the_echoed_config(tmp_path):
    cfg = load_config(write(tmp_path, '[objective]\nstroke = "harmonic"\nmin_clearance = 0.05\n'))
    assert build_problem(cfg).min_clearance == 0.05
    assert cfg.to_dict()["objective"]["min_clearance"] == 0.05
    assert build_problem(load_config(write(tmp_path, "", "empty.toml"))).min_clearance == 0.0


def test_ill_posedness_reason_is_the_problems_own():
    with pytest.raises(ValueError) as lib:
        build_problem(
            dataclasses.replace(
                Config(),
                objective=ObjectiveConfig("drift", "fourier", "amplitude", amplitude=1.0),
            )
        )
    with pytest.raises(ConfigError) as ours:
        parse_config(
            {"objective": {"kind": "drift", "stroke": "fourier", "budget": "amplitude"}}, "x.toml"
        )
    assert str(ours.value) == f'x.toml: [objective] budget = "amplitude": {lib.value}'


def test_run_sections_default_to_the_papers_phase_problem_and_one_lbfgs_start():
    cfg = parse_config({})
    assert cfg.objective == ObjectiveConfig("drift", "phase")
    assert cfg.optimiser.starts == 1 and cfg.optimiser.name == "lbfgs"
    assert cfg.expect.items() == []
    problem = build_problem(cfg)
    assert (problem.objective, problem.stroke, problem.budget, problem.geometry) == (
        "drift", "phase", None, (),
    )  # fmt: skip
    optimiser = build_optimiser(cfg)
    assert optimiser == Optimiser()  # the library's defaults


def test_budget_defaults_are_the_initial_strokes_and_are_echoed():
    amplitude = parse_config({"objective": {"stroke": "harmonic"}, "stroke": {"theta": 1.0}})
    assert amplitude.objective.amplitude == pytest.approx(math.sqrt(2), rel=1e-15)
    assert amplitude.to_dict()["objective"]["amplitude"] == amplitude.objective.amplitude
    data = {
        "objective": {"kind": "efficiency", "stroke": "fourier", "budget": "power"},
        "stroke": {"modes": 2, "eps": 0.05},
        "model": {"samples": 32},
    }
    cfg = parse_config(data)
    robot, stroke = build_robot(cfg), build_stroke(cfg)
    power = vswim.simulate(robot, stroke, eps=0.05, hydro="rpy", samples=32).power
    assert cfg.objective.power == float(power)
    problem = build_problem(cfg)
    assert float(problem.budget_value) == float(power)
    assert problem.modes == 2 and problem.budget == "power"


def test_lbfgsb_is_a_config_optimiser_and_bad_names_list_it(tmp_path):
    cfg = parse_config({"optimiser": {"name": "lbfgsb", "memory": 7, "steps": 9}})
    assert build_optimiser(cfg) == Optimiser(name="lbfgsb", memory=7, steps=9)
    with pytest.raises(ConfigError, match='must be one of "lbfgs", "adam", "lbfgsb"'):
        parse_config({"optimiser": {"name": "bfgs"}})
    with pytest.raises(ConfigError, match=r"learning_rate.*applies only to name = .adam."):
        parse_config({"optimiser": {"name": "lbfgsb", "learning_rate": 0.1}})


def test_problem_and_optimiser_are_built_from_the_config():
    cfg = parse_config(
        {
            "robot": {"Phi": 1.0, "rho": 1.0},
            "objective": {
                "kind": "reverse",
                "geometry": ["Phi", "rho"],
                "Phi_bounds": [0.3, 1.5],
                "rho_bounds": [0.1, 10],
            },
            "optimiser": {
                "name": "adam",
                "learning_rate": 0.02,
                "steps": 7,
                "tolerance": 1e-6,
                "rtol": 1e-8,
                "patience": 3,
                "starts": 5,
            },
            "model": {"hydro": "paper", "samples": 16},
        }
    )
    problem = build_problem(cfg)
    assert problem.objective == "reverse" and problem.geometry == ("Phi", "rho")
    np.testing.assert_array_equal(problem.Phi_bounds, [0.3, 1.5])
    np.testing.assert_array_equal(problem.rho_bounds, [0.1, 10.0])
    assert (problem.hydro.name, problem.samples) == ("paper", 16)
    assert build_optimiser(cfg) == Optimiser(
        name="adam", learning_rate=0.02, steps=7, gtol=1e-6, rtol=1e-8, patience=3
    )
    assert cfg.optimiser.starts == 5


def test_efficiency_pull_is_a_config_objective_with_the_budgets_of_the_efficiency():
    for budget in ("amplitude", "power"):
        data = {
            "objective": {"kind": "efficiency_pull", "stroke": "fourier", "budget": budget},
            "stroke": {"modes": 2},
        }
        problem = build_problem(parse_config(data))
        assert (problem.objective, problem.stroke, problem.budget) == (
            "efficiency_pull", "fourier", budget,
        )  # fmt: skip
    problem = build_problem(parse_config({"objective": {"kind": "efficiency_pull"}}))
    assert (problem.objective, problem.stroke) == ("efficiency_pull", "phase")


@pytest.mark.parametrize(
    "data",
    [
        {"objective": {"kind": "efficiency", "stroke": "harmonic", "geometry": ["rho"]}},
        {"objective": {"kind": "efficiency_pull", "stroke": "harmonic", "geometry": ["rho"]}},
        {
            "objective": {"kind": "efficiency", "stroke": "fourier", "budget": "amplitude"},
            "stroke": {"modes": 3},
        },
        {
            "objective": {"stroke": "fixed", "geometry": ["Phi"], "Phi_bounds": [1.0, 2.0]},
            "optimiser": {"name": "adam", "learning_rate": 0.1, "starts": 3},
            "expect": {"Phi": [1.5, 0.1], "scaled_value": [0.2, 0.05]},
        },
        {"expect": {"theta": [1.57, 1e-3], "analytic_relative": [0, 1e-2]}},
    ],
)
def test_run_sections_round_trip_through_parse_and_json(data):
    cfg = parse_config(data)
    assert parse_config(cfg.to_dict()) == cfg
    assert parse_config(json.loads(json.dumps(cfg.to_dict()))) == cfg


def test_expect_items_keep_the_documented_order():
    cfg = parse_config({"expect": {"scaled_value": [0.47, 1e-3], "Phi": [1.57, 1e-3]}})
    assert cfg.expect.items() == [("Phi", 1.57, 1e-3), ("scaled_value", 0.47, 1e-3)]


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.toml")), ids=lambda p: p.name)
def test_shipped_configs_load(path):
    cfg = load_config(path)
    assert parse_config(cfg.to_dict()) == cfg


@pytest.mark.parametrize(("kind", "rows"), [("v", 2), ("steering_v", 4), ("linear", 2)])
def test_random_initial_stroke_has_one_row_per_shape_coordinate(tmp_path, kind, rows):
    """``initial = "random"``: seeded standard normal coefficients, one row per shape
    coordinate of the robot, each row scaled to unit mean square over its cos and sin."""
    text = f'[robot]\nkind = "{kind}"\n[stroke]\ninitial = "random"\nmodes = 3\nseed = 7\n'
    stroke = build_stroke(load_config(write(tmp_path, text)))
    z = np.random.default_rng(7).standard_normal((2, rows, 3))
    rms = np.sqrt(0.5 * np.sum(z[0] ** 2 + z[1] ** 2, axis=1))
    np.testing.assert_array_equal(np.asarray(stroke.cos), z[0] / rms[:, None])
    np.testing.assert_array_equal(np.asarray(stroke.sin), z[1] / rms[:, None])
