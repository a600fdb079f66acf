"""What a run writes: the entries of result.json and the arrays of result.npz.

:func:`evaluate_payload` and :func:`run_payload` give the JSON document of ``vswim evaluate``
and ``vswim run``, :func:`result_arrays` the arrays, and :func:`write_results` writes them
with the figures. The JSON holds no timestamps: the same config and seed give the same bytes.
Units: drift in ``L omega``, power in ``6 pi eta R_char L^2 omega^2``, lengths in ``L``.
"""

from __future__ import annotations

import contextlib
import gc
import json
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import jax
import numpy as np
import optax

import vswim
from vswim import objectives
from vswim._compile import jit
from vswim.app.config import Config, build_robot
from vswim.app.io import npz_bytes, write_atomic
from vswim.optimise import Failure, OptimisationResult
from vswim.robots import Robot
from vswim.robots.base import reference_shape, sphere_radii
from vswim.trajectory import circle_radius

#: :func:`vswim.trajectory.circle_radius` compiled as one program (applied eagerly, each of its
#: operations would compile one).
_circle_radius = jit(circle_radius)


def objective_value(problem: objectives.Problem, period: vswim.SwimResult) -> Any:
    """The objective's value (unscaled) for one simulated period, computed on its NumPy
    arrays: a value that is a field, or a product of one, needs no JAX operation (each would
    compile a program); one that applies JAX functions to them does so as before."""
    return problem.kind.value(jax.tree_util.tree_map(np.asarray, period), problem.settings)


def _boundary_clearance(model: Any, physical_radii: Any) -> jax.Array:
    return model.boundary_clearance(physical_radii)


#: the model's :meth:`~vswim.hydro.Model.boundary_clearance`, compiled as one program
_clearance = jit(_boundary_clearance)


__all__ = [
    "JSON",
    "NPZ",
    "UNITS",
    "analytic_entry",
    "asymptotic_drift",
    "concrete",
    "describe",
    "describe_run",
    "efficiency_formula",
    "evaluate_payload",
    "expect_entry",
    "history_entry",
    "json_bytes",
    "mode_one",
    "objective_of_loss",
    "objective_value",
    "result_arrays",
    "run_payload",
    "units",
    "versions",
    "wall_entry",
    "write_results",
]

#: The file names of the results in the output folder; result.json is written last.
JSON, NPZ = "result.json", "result.npz"

UNITS = {
    "length": "L (mean arm length)",
    "time": "1/omega (one period is 2 pi)",
    "velocity": "L omega",
    "force": "6 pi eta R_char L omega",
    "power": "6 pi eta R_char L^2 omega^2",
    "efficiency": "E = 3 V^2 / P, dimensionless",
    "efficiency_pull": "E_pull = D V^2 / P, dimensionless; D = pull_drag",
    "pull_drag": "D, the force that pulls the robot frozen in its mean shape rigidly along x at "
    "unit speed, interactions included, 6 pi eta R_char",
}


def efficiency_formula(drag_radii: Any) -> str:
    """Lighthill's efficiency for a robot of these drag radii, ``E = (sum R) V^2 / P``, with the
    sum written out (3 for the three-sphere robots, ``n`` for a chain of ``n`` spheres)."""
    return f"E = {float(np.sum(np.asarray(drag_radii))):g} V^2 / P"


def units(robot: Robot) -> dict[str, str]:
    """:data:`UNITS`, with the robot's own efficiency formula (that of ``efficiency_pull``,
    ``E_pull = D V^2 / P``, holds for every robot)."""
    efficiency = f"{efficiency_formula(sphere_radii(robot)[0])}, dimensionless"
    return dict(UNITS) | {"efficiency": efficiency}


def robot_entry(cfg: Config, robot: Robot) -> dict[str, Any]:
    """The robot's parameters (those of ``robot``, which may be optimised), its drag radii
    ``R_nu`` (units of ``R_char``) and physical radii ``a_nu = (2 delta / 3) R_nu`` (``L``)."""
    entry: dict[str, Any] = dict(cfg.robot.to_dict())
    entry |= {name: float(getattr(robot, name)) for name in robot.geometry}
    drag, physical = sphere_radii(robot)
    entry["drag_radii"] = np.asarray(drag).tolist()
    entry["physical_radii"] = np.asarray(physical).tolist()
    return entry


def wall_entry(cfg: Config, robot: Robot, result: vswim.SwimResult) -> dict[str, Any]:
    """Near a wall (docs/model.md §7; nothing in unbounded fluid): the ``"wall"`` entry, with
    the model's parameters (``height``, ``L``), the gap between the wall and the lowest surface
    of the spheres of ``robot`` (``L``), and per sphere the period mean and the largest
    magnitude of the normal force ``F_n`` that the fluid exerts on the held robot (positive:
    away from the wall; units
    ``6 pi eta R_char L omega``; the holding force is ``-F_n``) and of the normal velocity it
    would take if released (positive: away from the wall, ``L omega``), and the period mean of
    the net normal force."""
    if result.normal_force is None or result.normal_velocity is None:
        return {}
    force, release = np.asarray(result.normal_force), np.asarray(result.normal_velocity)
    model = cfg.model.model()
    gap = _clearance(model, sphere_radii(robot)[1])
    return {
        "wall": {
            "model": cfg.model.hydro,
            **dict(cfg.model.parameters),
            "wall_clearance": None if gap is None else float(gap),
            "normal_force_mean": force.mean(axis=0).tolist(),
            "normal_force_max": np.abs(force).max(axis=0).tolist(),
            "net_normal_force_mean": float(force.sum(axis=1).mean()),
            "release_velocity_mean": release.mean(axis=0).tolist(),
            "release_velocity_max": np.abs(release).max(axis=0).tolist(),
        }
    }


def stroke_entry(cfg: Config, robot: Robot, stroke: vswim.FourierStroke) -> dict[str, Any]:
    return {
        "initial": cfg.stroke.initial,
        "modes": stroke.modes,
        "shape_names": list(robot.shape_names),
        "cos": np.asarray(stroke.cos).tolist(),
        "sin": np.asarray(stroke.sin).tolist(),
    }


def period_entry(result: vswim.SwimResult) -> dict[str, Any]:
    """Period means of one simulation (``L omega``, ``6 pi eta R_char L^2 omega^2``, ``L``):
    the drift, the power, Lighthill's efficiencies ``E = (sum R) V^2 / P`` and
    ``E_pull = D V^2 / P`` (dimensionless) and the drag ``D`` of the rigid mean shape
    (``pull_drag``, ``6 pi eta R_char``; :func:`vswim.dynamics.pull_drag`)."""
    return {
        "drift": float(result.drift),
        "power": float(result.power),
        "efficiency": float(result.efficiency),
        "efficiency_pull": float(result.efficiency_pull),
        "pull_drag": float(result.pull_drag),
    }


def motion_entry(result: vswim.SwimResult) -> dict[str, Any]:
    """The lab-frame motion of one period (docs/model.md §5): ``displacement_per_period`` and
    ``rotation_per_period`` (kept from earlier versions), and the same under the names the
    objectives and sweeps use, ``rotation`` (rad per period) and ``displacement`` (``[x, y]``
    per period, ``L``), with the mean angular velocity ``angular_velocity = rotation / 2 pi``
    (``omega``) and the ``circle_radius`` (``L``) of the circle a robot repeating the period
    swims on, ``null`` for a straight swimmer (:func:`vswim.trajectory.turns`); and the
    smallest clearance between sphere surfaces."""
    rotation, radius = float(result.rotation), float(_circle_radius(result))
    return {
        "displacement_per_period": np.asarray(result.displacement).tolist(),
        "rotation_per_period": rotation,
        "min_clearance": float(np.min(np.asarray(result.clearance))),
        "rotation": rotation,
        "displacement": np.asarray(result.displacement).tolist(),
        "angular_velocity": rotation / (2.0 * math.pi),
        "circle_radius": radius if math.isfinite(radius) else None,
    }


def versions() -> dict[str, str]:
    return {
        "vswim": vswim.__version__,
        "jax": jax.__version__,
        "numpy": np.__version__,
        "optax": optax.__version__,
    }


def _finite_or_none(value: Any) -> Any:
    """Replace non-finite floats by ``None`` so that the JSON stays standard."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


def json_bytes(payload: Mapping[str, Any]) -> bytes:
    return (json.dumps(_finite_or_none(dict(payload)), indent=2, allow_nan=False) + "\n").encode()


def result_arrays(
    cfg: Config, robot: Robot, stroke: vswim.FourierStroke, result: vswim.SwimResult
) -> dict[str, np.ndarray]:
    # the fields a model of unbounded fluid leaves None (vswim.dynamics.BOUNDARY_FIELDS) are
    # written only where they are filled
    arrays = {name: np.asarray(value) for name, value in result._asdict().items()
              if value is not None}  # fmt: skip
    drag, physical = sphere_radii(robot)
    arrays |= {
        "drag_radii": np.asarray(drag),
        "physical_radii": np.asarray(physical),
        "reference_shape": np.asarray(reference_shape(robot)),
        "stroke_cos": np.asarray(stroke.cos),
        "stroke_sin": np.asarray(stroke.sin),
        "eps": np.asarray(cfg.stroke.eps),
    }
    return arrays


_ASCII = {"Phi": "Phi", "rho": "rho", "delta": "delta", "theta": "theta", "theta1": "theta1",
          "eps": "eps", "beta": "beta"}  # fmt: skip
_MATHTEXT = {"Phi": r"$\Phi$", "rho": r"$\rho$", "delta": r"$\delta$", "theta": r"$\theta$",
             "theta1": r"$\theta_1$", "eps": r"$\varepsilon$", "beta": r"$\beta$"}  # fmt: skip


def describe(cfg: Config, *, mathtext: bool = False) -> str:
    """One line describing the configured run (symbols in mathtext for figure titles)."""
    sym = _MATHTEXT if mathtext else _ASCII
    s, m = cfg.stroke, cfg.model
    if s.initial == "harmonic":
        stroke = f"harmonic stroke {sym['theta']} = {s.theta:.6g}, {sym['theta1']} = {s.theta1:.4g}"
    elif s.initial == "random":
        stroke = f"random stroke (seed {s.seed})"
    else:
        stroke = "stroke from given coefficients"
    return (
        f"{build_robot(cfg).describe(sym)}; {stroke}, K = {s.modes}, "
        f"{sym['eps']} = {s.eps:.4g}; {m.label()} hydrodynamics, {m.samples} samples"
    )


# --------------------------------------------------------------------------------------------
# evaluate
# --------------------------------------------------------------------------------------------


def asymptotic_drift(cfg: Config, robot: Robot, stroke: vswim.FourierStroke) -> tuple[float, str]:
    """Leading-order drift (units ``L omega``) for the configured robot, and its formula
    (:meth:`vswim.robots.Robot.asymptotic_drift`; ``nan`` where none is known, and for a
    model the closed forms of an unbounded fluid do not describe, :attr:`vswim.hydro.Model.
    closed_forms`: a wall)."""
    model = cfg.model.model()
    if not model.closed_forms:
        return math.nan, (
            f"no closed form under {cfg.model.hydro!r} (those of docs/model.md §3 and §5 are "
            "for unbounded fluid)"
        )
    eps: Any = cfg.stroke.eps  # a float, as the closed forms take it
    value = robot.asymptotic_drift(eps, stroke, model)
    formula = robot.asymptotic_drift_formula(model)
    return (float(value) if value is not None else math.nan), formula


# --------------------------------------------------------------------------------------------
# run


def objective_of_loss(kind: str, loss: np.ndarray) -> np.ndarray:
    """The scaled objective of ``kind`` from the scaled loss (``-V``, ``+V`` or ``-E``)."""
    values: Any = np.asarray(loss)  # from_loss is elementwise: NumPy in, NumPy out
    return np.asarray(objectives.kinds.get(kind).from_loss(values))


def concrete(robot: Robot, stroke: vswim.FourierStroke) -> tuple[Robot, vswim.FourierStroke]:
    """The decoded robot and stroke as plain float64 values (what result.json holds)."""
    stroke = vswim.FourierStroke(
        cos=np.asarray(stroke.cos, dtype=float), sin=np.asarray(stroke.sin, dtype=float)
    )
    return robot.concrete(), stroke


def mode_one(stroke: vswim.FourierStroke) -> dict[str, Any]:
    """Phase lag and amplitudes of mode 1: ``q~_i = a_i cos(tau + phase_i)``, ``theta`` the lag
    of the second coordinate behind the first in ``[0, 2 pi)``, ``beta = atan2(a_2, a_1)``."""
    c, s = np.asarray(stroke.cos)[:, 0], np.asarray(stroke.sin)[:, 0]
    phases = np.angle(c - 1j * s)
    theta = float(np.mod(phases[0] - phases[1], 2.0 * np.pi))
    amplitudes = np.hypot(c, s)
    return {
        "theta": theta,
        "amplitudes": amplitudes.tolist(),
        "beta": float(np.arctan2(amplitudes[1], amplitudes[0])),
    }


def history_entry(kind: str, opt: OptimisationResult, origins: Sequence[str]) -> dict[str, Any]:
    """Per step: the best scaled objective over the starts that did not fail, and the
    gradient norm of the start that is best at that step; per start: the full curves, the final
    value, the flags and, for a failed start, why and at which step it was frozen
    (``at_domain_edge``: its last line search met only non-finite or infeasible points)."""
    objective = objective_of_loss(kind, opt.loss_history)
    loss = np.where(opt.failed[None, :], np.inf, np.asarray(opt.loss_history))
    loss = np.where(np.isfinite(loss), loss, np.inf)
    leader = np.argmin(loss, axis=1)
    rows = np.arange(loss.shape[0])
    final = objective_of_loss(kind, np.asarray(opt.evaluation.loss))
    return {
        "steps_taken": int(opt.steps_taken),
        "best_start": int(opt.best),
        "best_scaled_value": objective[rows, leader].tolist(),
        "best_grad_norm": np.asarray(opt.grad_norm_history)[rows, leader].tolist(),
        "starts": [
            {
                "origin": origins[b],
                "final_scaled_value": float(final[b]),
                "converged": bool(opt.converged[b]),
                "failed": bool(opt.failed[b]),
                "failure": Failure(int(opt.failure[b])).message if opt.failed[b] else None,
                "failure_step": int(opt.failure_step[b]) if opt.failed[b] else None,
                "at_domain_edge": bool(opt.state.edge[b]),
            }
            for b in range(len(origins))
        ],
        "scaled_value_per_start": objective.tolist(),
        "grad_norm_per_start": np.asarray(opt.grad_norm_history).tolist(),
    }


def analytic_entry(
    problem: objectives.Problem, robot: Robot, value: float, mode_one: Mapping[str, Any] | None
) -> dict[str, Any] | None:
    """The small-amplitude optimum at the returned geometry
    (:func:`vswim.objectives.asymptotic_reference`), and how far the result is from it."""
    ref = objectives.asymptotic_reference(problem, robot)
    if ref is None:
        return None
    entry = dict(ref)
    entry["relative_difference"] = (value - ref["value"]) / ref["value"] if ref["value"] else None
    # the optimiser's value over the small-amplitude certificate (1 at small eps)
    entry["ratio"] = value / ref["value"] if ref["value"] else None
    if ref.get("equal_split_value"):
        # what freeing the split between l~ and phi~ gains over the paper's equal amplitudes
        entry["gain_over_equal_split"] = value / ref["equal_split_value"] - 1.0
    for key in ("theta", "beta"):
        if key in ref and mode_one is not None and problem.stroke in ("phase", "harmonic"):
            entry[f"{key}_shift"] = mode_one[key] - ref[key]
    return entry


def expect_entry(
    cfg: Config,
    robot: Robot,
    scaled: float,
    mode_one: Mapping[str, Any] | None,
    analytic_entry: Mapping[str, Any] | None,
) -> dict[str, dict[str, Any]]:
    """Each ``[expect]`` check: expected value, tolerance, what was found, and whether
    ``|got - expected| <= atol`` (``analytic_relative``: ``got = |value/analytic - 1| <= atol``)."""
    got: dict[str, float | None] = {"scaled_value": scaled}
    got |= {name: float(getattr(robot, name)) for name in robot.geometry}
    if mode_one is not None:
        got["theta"] = mode_one["theta"]
    relative = analytic_entry.get("relative_difference") if analytic_entry else None
    got["analytic_relative"] = abs(relative) if relative is not None else None
    checks = {}
    for key, expected, atol in cfg.expect.items():
        value = got.get(key)
        if value is None:
            ok = False
        elif key == "analytic_relative":
            ok = value <= atol
        else:
            ok = abs(value - expected) <= atol
        checks[key] = {"expected": expected, "atol": atol, "got": value, "ok": bool(ok)}
    return checks


def describe_run(
    cfg: Config,
    problem: objectives.Problem,
    robot: Robot,
    mode_one: Mapping[str, Any] | None,
    *,
    mathtext: bool = False,
) -> str:
    """One line describing an optimised run: problem, result, model."""
    sym = _MATHTEXT if mathtext else _ASCII
    free = f" ({', '.join(sym[g] for g in problem.geometry)} optimised)" if problem.geometry else ""
    if mode_one is not None:
        stroke = f"{problem.stroke} stroke {sym['theta']} = {mode_one['theta']:.6g}"
        if problem.stroke == "harmonic":
            stroke += f", {sym['beta']} = {mode_one['beta']:.4g}"
    elif problem.stroke == "fourier":
        stroke = f"Fourier stroke, K = {problem.modes}, {problem.budget} budget"
    else:
        stroke = "fixed stroke"
    return (
        f"{cfg.objective.kind} optimum: {robot.describe(sym)}{free}; {stroke}, "
        f"{sym['eps']} = {cfg.stroke.eps:.4g}; {cfg.model.label()} hydrodynamics, "
        f"{cfg.model.samples} samples"
    )


def evaluate_payload(
    cfg: Config,
    config_file: str,
    robot: Robot,
    stroke: vswim.FourierStroke,
    result: vswim.SwimResult,
    files: Sequence[str],
) -> dict[str, Any]:
    """The result.json of ``vswim evaluate``: the period means of ``result`` (one period of
    ``robot`` running ``stroke``), the robot and stroke, the small-amplitude asymptotic drift
    and the relative difference from it, units, versions and the config with its defaults."""
    asymptotic, formula = asymptotic_drift(cfg, robot, stroke)
    drift = float(result.drift)
    relative = (drift - asymptotic) / asymptotic if asymptotic != 0.0 else None
    return {
        "command": "evaluate",
        "config_file": config_file,
        **period_entry(result),
        "eps": cfg.stroke.eps,
        "hydro": cfg.model.hydro,
        "samples": cfg.model.samples,
        **motion_entry(result),
        **wall_entry(cfg, robot, result),
        "robot": robot_entry(cfg, robot),
        "stroke": stroke_entry(cfg, robot, stroke),
        "analytic": {"drift": asymptotic, "relative_difference": relative, "formula": formula},
        "units": units(robot),
        "versions": versions(),
        "config": cfg.to_dict(),
        "files": list(files),
    }


def objective_extras(problem: objectives.Problem, result: vswim.SwimResult) -> dict[str, Any]:
    """For an objective with settings (:attr:`vswim.objectives.kinds.Objective.options`): its
    ``options`` and what the optimum reaches (``reached``: the pose, the circle's radius, ...);
    nothing for the others."""
    objective, settings = problem.kind, problem.settings
    out: dict[str, Any] = {}
    if objective.options:
        out["options"] = {k: list(v) if isinstance(v, tuple) else v for k, v in settings.items()}
    if objective.report is not None:
        out["reached"] = objective.report(result, settings)
    return out


def run_payload(
    cfg: Config,
    config_file: str,
    overrides: Mapping[str, Any],
    problem: objectives.Problem,
    robot: Robot,
    stroke: vswim.FourierStroke,
    result: vswim.SwimResult,
    opt: OptimisationResult,
    origins: Sequence[str],
    files: Sequence[str],
) -> dict[str, Any]:
    """The result.json of ``vswim run``: the objective and its budget, the value of the best
    start's ``robot`` and ``stroke`` as :func:`vswim.simulate` gives it (``result``), the
    optimisation history, the small-amplitude reference, the ``[expect]`` checks, units,
    versions and the config with its defaults and ``overrides``."""
    kind = problem.objective
    value = float(objective_value(problem, result))
    scale = float(problem.scale)
    scaled = value / scale
    mode = mode_one(stroke) if problem.stroke in ("phase", "harmonic") else None
    reference = analytic_entry(problem, robot, value, mode)
    stroke_json = stroke_entry(cfg, robot, stroke) | {"family": problem.stroke}
    if mode is not None:
        stroke_json |= mode
    budget_value = None
    if problem.stroke == "harmonic" or problem.budget is not None:
        budget_value = float(problem.budget_value)
    return {
        "command": "run",
        "config_file": config_file,
        "overrides": dict(overrides),
        "objective": {
            "kind": kind,
            "stroke": problem.stroke,
            "budget": problem.budget,
            "budget_value": budget_value,
            "geometry": list(problem.geometry),
            "modes": problem.modes if problem.stroke == "fourier" else 1,
            "scale": scale,
            "scale_formula": objectives.kinds.get(kind).unit,
            "seed": cfg.stroke.seed,
            "starts": cfg.optimiser.starts,
            **objective_extras(problem, result),
        },
        "value": value,
        "scaled_value": scaled,
        **period_entry(result),
        "eps": cfg.stroke.eps,
        "hydro": cfg.model.hydro,
        "samples": cfg.model.samples,
        **motion_entry(result),
        **wall_entry(cfg, robot, result),
        "robot": robot_entry(cfg, robot) | {"optimised": list(problem.geometry)},
        "stroke": stroke_json,
        "history": history_entry(kind, opt, origins),
        "analytic": reference,
        "expect": expect_entry(cfg, robot, scaled, mode, reference),
        "units": units(robot),
        "versions": versions(),
        "config": cfg.to_dict(),
        "files": list(files),
    }


@contextlib.contextmanager
def _heap_frozen() -> Iterator[None]:
    """Exempt the objects alive on entry from garbage collection until exit (``gc.freeze``).

    Importing matplotlib and drawing create enough objects to set off full collections, and
    each one walks the whole heap of JAX and the run (about 0.07 s each, three per run);
    frozen, they walk only what the drawing made. A heap someone else froze is left as it is.
    """
    if gc.get_freeze_count():
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def write_results(
    out: Path,
    payload: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
    draw: Callable[[Path], object] | None = None,
) -> list[Path]:
    """Create ``out`` and write result.npz, the figures (``draw(out)``) and, last, result.json
    (its presence marks a complete run), each atomically. Returns the paths of the two result
    files. Raises ``OSError`` when a file cannot be written."""
    out.mkdir(parents=True, exist_ok=True)
    npz = write_atomic(out / NPZ, npz_bytes(arrays), durable=False)
    if draw is not None:
        with _heap_frozen():
            draw(out)
    return [write_atomic(out / JSON, json_bytes(payload), durable=False), npz]
