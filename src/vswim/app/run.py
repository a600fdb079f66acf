"""A whole run as one library call: :func:`run` and :func:`evaluate`.

:func:`run` loads a config (or takes a :class:`~vswim.app.config.Config`), optimises every
start at once (:func:`vswim.optimise.optimise`) with a progress callback and checkpoints
(:mod:`vswim.app.checkpoint`; ``resume`` continues an interrupted run bit for bit), simulates
the best robot and stroke again with :func:`vswim.simulate` (and once more at four times the
samples, to report how well its period means are resolved: :mod:`vswim.app.resolution`),
checks ``[expect]`` and writes result.json, result.npz and the figures, each atomically.
The programs it runs are compiled ahead of their first call in background threads, two at a
time (:func:`vswim.optimise.precompile`; the resolution check's simulation while the optimiser
runs): the same programs, so the same results, in less time on two cores.
:func:`evaluate` simulates the configured stroke and writes the same files. ``vswim run``
and ``vswim evaluate`` are these functions with argument parsing and printing around them.

Errors: :class:`~vswim.app.config.ConfigError` (an invalid config) and :class:`UsageError`
(a request that cannot be carried out as given, e.g. an output path that is a file, or a
``resume`` whose checkpoint is missing or was written for another config) before anything is
written; :class:`RunError` for a run that failed (its message says what, if anything, was
saved); :class:`RunInterruptedError` when a signal (with ``handle_signals``) or
``KeyboardInterrupt`` stopped the run, after saving a checkpoint where there was one to save.
Messages name the options as the command line spells them (``--out``, ``--starts``,
``--resume``).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shlex
import signal
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol

import jax
import numpy as np

import vswim
from vswim import _aot as aot
from vswim import objectives
from vswim._checks import as_float64
from vswim._compile import jit
from vswim.app import checkpoint, contact, resolution
from vswim.app.config import (
    MAX_START_SAMPLES,
    Config,
    build_optimiser,
    build_problem,
    build_robot,
    build_stroke,
    load_config,
)
from vswim.app.config.build import compiled_decode
from vswim.app.figure_files import CONVERGENCE, CURVATURE, FIGURES, TRAJECTORY
from vswim.app.io import (
    npz_bytes,
    output_folder_problem,
    remove_stale_temporaries,
    write_atomic,
)
from vswim.app.results import (
    JSON,
    NPZ,
    concrete,
    describe,
    describe_run,
    evaluate_payload,
    mode_one,
    objective_of_loss,
    objective_value,
    result_arrays,
    run_payload,
    versions,
    write_results,
)
from vswim.dynamics import _simulate_jit as _simulate_program
from vswim.optimise import (
    LoopState,
    OptimisationError,
    OptimisationResult,
    Optimiser,
    StepReport,
    compile_soon,
    optimise,
    ready,
    state_template,
)
from vswim.robots import Robot

__all__ = [
    "CHECKPOINT_SECONDS",
    "EvaluateResult",
    "Progress",
    "RunError",
    "RunInterruptedError",
    "RunResult",
    "UsageError",
    "evaluate",
    "output_dir",
    "run",
]

#: Default seconds between two checkpoints of :func:`run`.
CHECKPOINT_SECONDS = 10.0

ConfigLike = Config | str | os.PathLike[str]


class UsageError(ValueError):
    """A request that cannot be carried out as given; nothing is written (exit status 2)."""


class RunError(RuntimeError):
    """A run that failed; the message says why and what, if anything, was saved (exit
    status 1)."""


class RunInterruptedError(Exception):
    """A run stopped by a signal or ``KeyboardInterrupt`` (exit status ``128 + signum``); the
    message says which step is saved and how to continue."""

    def __init__(self, signum: int, message: str) -> None:
        super().__init__(message)
        self.signum = signum


class Progress(Protocol):
    """What :func:`run` reports its progress to."""

    def start(self, *, done: int, total: int, starts: int, symbol: str) -> None:
        """The optimisation starts: ``done`` of at most ``total`` steps are taken already (a
        resumed run), ``starts`` starting points, the objective called ``symbol``."""

    def update(self, best: float, active: int) -> None:
        """One more step: the best scaled objective so far and the starts still running."""

    def close(self) -> None:
        """The optimisation stopped (finished, failed or interrupted).

        A progress object may also have a method ``stage(text)``: :func:`run` then tells it,
        after :meth:`close`, what it does next (``"simulating the optimum"``, ``"drawing the
        figures"``, ...), for a status line."""


@dataclasses.dataclass(frozen=True)
class EvaluateResult:
    """What :func:`evaluate` did.

    Attributes:
        config: the validated config.
        out: the output folder.
        files: the names of the files written in ``out``.
        payload: the content of result.json.
        robot, stroke: what was simulated.
        result: the simulated period.
    """

    config: Config
    out: Path
    files: tuple[str, ...]
    payload: dict[str, Any]
    robot: Robot
    stroke: vswim.FourierStroke
    result: vswim.SwimResult

    @property
    def drift(self) -> float:
        """The drift ``V = <U_x>`` in ``L omega``."""
        return float(self.payload["drift"])

    @property
    def power(self) -> float:
        """The mean power ``P`` in ``6 pi eta R_char L^2 omega^2``."""
        return float(self.payload["power"])

    @property
    def efficiency(self) -> float:
        """Lighthill's efficiency ``E = 3 V^2 / P``."""
        return float(self.payload["efficiency"])

    @property
    def efficiency_pull(self) -> float:
        """Lighthill's efficiency ``E_pull = D V^2 / P`` against the pulled rigid robot."""
        return float(self.payload["efficiency_pull"])


@dataclasses.dataclass(frozen=True)
class RunResult:
    """What :func:`run` did.

    Attributes:
        config: the validated config, with the ``steps`` and ``starts`` of the run.
        out: the output folder.
        files: the names of the files written in ``out``.
        payload: the content of result.json.
        problem: the optimisation problem.
        robot, stroke: the best start's robot and stroke, as plain float64 values.
        result: their period, simulated again with :func:`vswim.simulate`.
        optimisation: the optimiser's result (every start, histories, final state).
        warnings: the warnings issued (failed starts, a best start at the domain's edge, a
            result not resolved in time: :mod:`vswim.app.resolution`).
    """

    config: Config
    out: Path
    files: tuple[str, ...]
    payload: dict[str, Any]
    problem: objectives.Problem
    robot: Robot
    stroke: vswim.FourierStroke
    result: vswim.SwimResult
    optimisation: OptimisationResult
    warnings: tuple[str, ...]

    @property
    def value(self) -> float:
        """The optimised objective, unscaled (``V`` or ``E``)."""
        return float(self.payload["value"])

    @property
    def scaled_value(self) -> float:
        """The optimised objective in natural units (``V / (eps^2 delta)``, ...)."""
        return float(self.payload["scaled_value"])

    @property
    def drift(self) -> float:
        """The drift ``V = <U_x>`` of the optimum in ``L omega``."""
        return float(self.payload["drift"])

    @property
    def power(self) -> float:
        """The mean power ``P`` of the optimum in ``6 pi eta R_char L^2 omega^2``."""
        return float(self.payload["power"])

    @property
    def efficiency(self) -> float:
        """Lighthill's efficiency ``E = 3 V^2 / P`` of the optimum."""
        return float(self.payload["efficiency"])

    @property
    def efficiency_pull(self) -> float:
        """Lighthill's efficiency ``E_pull = D V^2 / P`` of the optimum against the pulled
        rigid robot."""
        return float(self.payload["efficiency_pull"])


def _load(config: ConfigLike) -> tuple[Config, str]:
    """The config and the name of its file, as result.json records it."""
    if isinstance(config, Config):
        return config, config.source
    return load_config(config), str(config)


def output_dir(cfg: Config, out: str | os.PathLike[str] | None) -> Path:
    """``out``, or ``[output] dir`` when it is ``None``; an existing non-directory, or a path
    under one, is a :class:`UsageError`."""
    if out is not None and not out:
        raise UsageError("--out DIR must not be empty")
    path = Path(out) if out is not None else Path(cfg.output.dir)
    problem = output_folder_problem(path)
    if problem is not None:
        where = "--out" if out is not None else f"{cfg.source}: [output] dir"
        raise UsageError(f"{where} {str(path)!r} {problem}")
    return path


def _simulate(cfg: Config, robot: Robot, stroke: vswim.FourierStroke) -> vswim.SwimResult:
    return vswim.simulate(
        robot, stroke, eps=cfg.stroke.eps, hydro=cfg.model.model(), samples=cfg.model.samples
    )


def evaluate(
    config: ConfigLike,
    out: str | os.PathLike[str] | None = None,
    *,
    no_figures: bool = False,
    periods: int | None = None,
) -> EvaluateResult:
    """Simulate one period of the configured robot running its initial stroke, and write
    result.json, result.npz and (unless ``no_figures`` or ``[output] figures = false``) the
    figures to ``out`` (default ``[output] dir``). With ``periods = M``, also the trajectory
    over ``M`` periods (:func:`vswim.trajectory`): trajectory.npz (its fields), a
    ``"trajectory"`` entry in result.json (final pose, circle centre and radius) and
    trajectory.png.

    Raises:
        ConfigError: the config is invalid.
        UsageError: ``out`` cannot be the output folder, or ``periods < 1``.
        RunError: a file cannot be written.
    """
    if periods is not None and (not isinstance(periods, int) or periods < 1):
        raise UsageError(f"--periods must be an integer >= 1, got {periods!r}")
    cfg, config_file = _load(config)
    folder = output_dir(cfg, out)
    figures = cfg.output.figures and not no_figures
    robot, stroke = build_robot(cfg), build_stroke(cfg)
    result = _simulate(cfg, robot, stroke)
    traj = vswim.trajectory(result, periods) if periods is not None else None
    extra = () if traj is None else (TRAJECTORY_NPZ, *((TRAJECTORY,) if figures else ()))
    names = (JSON, NPZ, *(FIGURES if figures else ()), *extra)
    payload = evaluate_payload(cfg, config_file, robot, stroke, result, names)
    if traj is not None:
        payload = dict(payload) | {"trajectory": _trajectory_entry(traj)}

    def draw(directory: Path) -> None:
        from vswim.app.plots import plot_trajectory, write_figures  # matplotlib: only to draw

        subtitle = describe(cfg, mathtext=True)
        if figures:
            write_figures(result, robot, directory, subtitle=subtitle)
        if traj is not None:
            arrays = {name: np.asarray(value) for name, value in traj._asdict().items()}
            write_atomic(directory / TRAJECTORY_NPZ, npz_bytes(arrays), durable=False)
            if figures:
                plot_trajectory(traj, robot, directory / TRAJECTORY, subtitle=subtitle)

    drawn = draw if figures or traj is not None else None
    _write(folder, payload, result_arrays(cfg, robot, stroke, result), drawn)
    return EvaluateResult(cfg, folder, names, payload, robot, stroke, result)


#: File name of the trajectory arrays of ``vswim evaluate --periods``.
TRAJECTORY_NPZ = "trajectory.npz"


def _trajectory_entry(traj: vswim.Trajectory) -> dict[str, Any]:
    """result.json's summary of a trajectory (a straight swimmer's centre and radius: null)."""
    radius = float(traj.radius)
    finite = bool(np.isfinite(radius))
    return {
        "periods": int(np.asarray(traj.poses).shape[0] - 1),
        "final_pose": np.asarray(traj.poses[-1]).tolist(),
        "rotation_per_period": float(traj.rotation),
        "circle_centre": np.asarray(traj.centre).tolist() if finite else None,
        "circle_radius": radius if finite else None,
    }


def _write(
    out: Path,
    payload: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
    draw: Callable[[Path], None] | None,
) -> None:
    try:
        write_results(out, payload, arrays, draw)
    except OSError as err:
        raise RunError(f"cannot write results to {str(out)!r}: {err}") from err


# --------------------------------------------------------------------------------------------
# run: configuration, starting points, signals, checkpoints
# --------------------------------------------------------------------------------------------


def _with_overrides(cfg: Config, steps: int | None, starts: int | None) -> Config:
    """``cfg`` with ``steps`` and ``starts`` (where given) applied to ``[optimiser]``."""
    if steps is None and starts is None:
        return cfg
    count = starts if starts is not None else cfg.optimiser.starts
    if count * cfg.model.samples > MAX_START_SAMPLES:
        raise UsageError(
            f"--starts {count} times [model] samples = {cfg.model.samples} is "
            f"{count * cfg.model.samples}; it must be at most {MAX_START_SAMPLES} (every start "
            "is optimised at once, each sample held in memory)"
        )
    optimiser = dataclasses.replace(
        cfg.optimiser,
        steps=steps if steps is not None else cfg.optimiser.steps,
        starts=count,
    )
    return dataclasses.replace(cfg, optimiser=optimiser)


def _seeded_random_parameters(
    problem: objectives.Problem, seed: int, starts: int
) -> dict[str, jax.Array]:
    """:func:`vswim.objectives.random_parameters` from ``jax.random.key(seed)``."""
    return objectives.random_parameters(problem, jax.random.key(seed), starts)


#: :func:`_seeded_random_parameters` compiled as one program, the key made inside it (applied
#: eagerly, each of their operations would compile one).
_random_parameters = jit(_seeded_random_parameters, static_argnums=2)


def _starting_points(
    cfg: Config, problem: objectives.Problem
) -> tuple[dict[str, jax.Array], list[str]]:
    """Start 0 from the ``[stroke]`` initial stroke (and the configured geometry), starts
    ``1..B-1`` random over the feasible box (``jax.random.key([stroke] seed)``); leading axis
    ``B``. Also a short description of each start."""
    starts = cfg.optimiser.starts
    first = objectives.initial_parameters(problem, build_stroke(cfg))
    # stacked in NumPy (exact), not by JAX ops that would each compile a program
    params = jax.tree_util.tree_map(lambda x: np.asarray(x)[None], first)
    if starts > 1:
        rest = _random_parameters(problem, cfg.stroke.seed, starts - 1)
        params = jax.tree_util.tree_map(
            lambda a, b: np.concatenate([a, np.asarray(b)], axis=0), params, rest
        )
    origins = ["configured"] + ["random"] * (starts - 1)
    return jax.tree_util.tree_map(jax.device_put, params), origins


class _Signals:
    """SIGINT and SIGTERM during the optimisation. The first only records :attr:`signum`, which
    the checkpointer looks at after every step (it then saves the state and stops the run); a
    second one raises ``KeyboardInterrupt`` at once. Installed only when ``enabled`` and in
    the main thread."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> _Signals:
        if self.enabled and threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: object) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum


class _StopSignalError(Exception):
    """Raised by :class:`_Checkpointer` after saving the state, when a signal asked to stop."""


class _Checkpointer:
    """``on_step`` of :func:`vswim.optimise.optimise`: writes ``DIR/checkpoint.npz`` after the
    start, whenever ``every`` seconds have passed since the last one, and when a signal asked
    to stop (then raises :class:`_StopSignalError`)."""

    def __init__(
        self, out: Path, meta: Mapping[str, Any], every: float, signals: _Signals, config: str
    ) -> None:
        self.path, self.meta, self.every, self.signals = out / checkpoint.NAME, meta, every, signals
        self.config = config
        self.step: int | None = None  # step of the last checkpoint written
        self.last = time.monotonic()

    def write(self, state: LoopState) -> None:
        if self.step == state.step:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        checkpoint.write(self.path, state, self.meta)
        self.step, self.last = state.step, time.monotonic()

    def __call__(self, state: LoopState) -> None:
        stop = self.signals.signum is not None
        if stop or state.step == 0 or time.monotonic() - self.last >= self.every:
            self.write(state)
        if stop:
            raise _StopSignalError

    def resume_hint(self) -> str:
        """Where the last checkpoint is and how to continue from it (part of one line)."""
        if self.step is None:
            return "no checkpoint was written yet: nothing to resume, run it again"
        out = shlex.quote(str(self.path.parent))
        return (
            f"step {self.step} is saved in {self.path}; continue with: "
            f"vswim run {shlex.quote(self.config)} --resume {out}"
        )

    def interrupted(self, what: str = "interrupted") -> RunInterruptedError:
        """The :class:`RunInterruptedError` of the signal received (SIGINT if none was)."""
        signum = self.signals.signum or signal.SIGINT
        return RunInterruptedError(signum, f"{what}; {self.resume_hint()}")


def _json_normal(value: Any) -> Any:
    """``value`` as JSON would give it back (tuples become lists)."""
    return json.loads(json.dumps(value))


def _first_difference(stored: Any, here: Any, where: str = "") -> str | None:
    """The first key at which two config dicts differ, as ``[section] key = A there, B here``."""
    if isinstance(stored, dict) and isinstance(here, dict):
        for key in [*stored, *(k for k in here if k not in stored)]:
            inner = f"[{key}]" if not where else f"{where} {key}"
            found = _first_difference(stored.get(key), here.get(key), inner)
            if found is not None:
                return found
        return None
    if stored == here:
        return None

    def show(value: Any) -> str:
        return "unset" if value is None else json.dumps(value)

    return f"{where} = {show(stored)} in the checkpoint, {show(here)} here"


@dataclasses.dataclass
class _Request:
    """The options of one :func:`run`, after a resumed run's have been filled in."""

    out: str | os.PathLike[str] | None
    steps: int | None
    starts: int | None
    no_figures: bool
    header: dict[str, Any] | None = None


def _resume_request(request: _Request, resume: str | os.PathLike[str]) -> _Request:
    """For ``resume = DIR``: DIR's checkpoint header, with ``out = DIR`` and the interrupted
    run's ``steps``, ``starts`` and ``no_figures`` (where not given)."""
    if not resume:
        raise UsageError("--resume DIR must not be empty")
    out = request.out
    if out is not None and Path(out) != Path(resume):
        raise UsageError(
            f"--out {str(out)!r} and --resume {str(resume)!r} differ: a resumed run writes to "
            "the folder it resumes"
        )
    try:
        header = checkpoint.read_header(Path(resume) / checkpoint.NAME)
    except checkpoint.CheckpointError as err:
        raise UsageError(f"cannot resume: {err}") from None
    overrides = header.get("overrides") or {}
    return _Request(
        out=resume,
        steps=request.steps if request.steps is not None else overrides.get("steps"),
        starts=request.starts if request.starts is not None else overrides.get("starts"),
        no_figures=request.no_figures or bool(header.get("no_figures")),
        header=header,
    )


def _check_resumable(header: Mapping[str, Any], meta: Mapping[str, Any], where: Path) -> None:
    """Refuse (usage error) to resume a checkpoint written for another config or versions."""
    difference = _first_difference(header.get("config"), _json_normal(meta["config"]))
    if difference is not None:
        raise UsageError(
            f"cannot resume {str(where)!r}: its checkpoint was written for another config "
            f"({difference}); run without --resume to start afresh"
        )
    stored = header.get("versions") or {}
    if stored != meta["versions"]:
        there = ", ".join(f"{k} {v}" for k, v in sorted(stored.items()))
        here = ", ".join(f"{k} {v}" for k, v in sorted(meta["versions"].items()))
        raise UsageError(
            f"cannot resume {str(where)!r}: its checkpoint was written by {there}, this is "
            f"{here}; the continued run would not be bit-identical"
        )


# --------------------------------------------------------------------------------------------
# run
# --------------------------------------------------------------------------------------------


def run(
    config: ConfigLike,
    out: str | os.PathLike[str] | None = None,
    *,
    steps: int | None = None,
    starts: int | None = None,
    no_figures: bool = False,
    resume: str | os.PathLike[str] | None = None,
    checkpoint_every: float = CHECKPOINT_SECONDS,
    progress: Progress | None = None,
    warn: Callable[[str], None] | None = None,
    handle_signals: bool = False,
) -> RunResult:
    """Optimise the configured problem from all starts at once, simulate the best robot and
    stroke again with :func:`vswim.simulate` (and once more at four times ``[model] samples``,
    result.json's ``resolution_error``: :mod:`vswim.app.resolution`), check ``[expect]`` and
    write result.json, result.npz, the figures and checkpoint.npz to ``out`` (default
    ``[output] dir``).

    Args:
        config: a validated config, or the path of a config file.
        out: the output folder (created if missing).
        steps: overrides ``[optimiser] steps``.
        starts: overrides ``[optimiser] starts``.
        no_figures: draw no figures, whatever ``[output] figures`` says.
        resume: continue the interrupted run whose output folder this is, from its
            checkpoint (the config must be the same; ``steps``, ``starts`` and ``no_figures``
            not given are the interrupted run's); the results go to that folder.
        checkpoint_every: seconds between checkpoints (0: after every step); one is also
            written after the start, when a signal asks to stop, and at the end.
        progress: told of every step (see :class:`Progress`).
        warn: called with the text of each warning (a start that failed and is left out, a
            best start stopped at the edge of the domain, period means that move by more than
            :data:`vswim.app.resolution.TOLERANCE` at four times the samples), as soon as it
            arises.
        handle_signals: on SIGINT or SIGTERM, save a checkpoint after the current step and
            stop (:class:`RunInterruptedError`); a second signal stops at once. Main thread only.

    Raises:
        ConfigError, UsageError: before anything is written.
        RunError: every start failed (only the checkpoint is written), the optimum does not
            simulate, or a file cannot be written.
        RunInterruptedError: a signal or ``KeyboardInterrupt`` stopped the run.
    """
    request = _Request(out, steps, starts, no_figures)
    checkpointer: _Checkpointer | None = None
    with _Signals(handle_signals) as signals:
        try:
            if resume is not None:
                request = _resume_request(request, resume)
            loaded, config_file = _load(config)
            cfg = _with_overrides(loaded, request.steps, request.starts)
            folder = output_dir(cfg, request.out)
            problem, optimiser = build_problem(cfg), build_optimiser(cfg)
            params, origins = _starting_points(cfg, problem)
            meta = {
                "command": "run",
                "config_file": config_file,
                "config": cfg.to_dict(),
                "overrides": {"steps": request.steps, "starts": request.starts},
                "no_figures": bool(request.no_figures),
                "origins": origins,
                "versions": versions(),
            }
            state = None
            if request.header is not None and not optimiser.compiled:
                raise UsageError(
                    f'cannot resume {str(folder)!r}: [optimiser] name = "{optimiser.name}" '
                    "(SciPy's L-BFGS-B) cannot continue a run mid-way; run it without --resume "
                    'to start afresh, or use name = "lbfgs" for a resumable run'
                )
            if request.header is not None:
                _check_resumable(request.header, meta, folder)
                step = int(request.header["step"])
                template = state_template(problem, params, optimiser, step)
                try:
                    state = checkpoint.read(folder / checkpoint.NAME, template)
                except checkpoint.CheckpointError as err:
                    raise UsageError(f"cannot resume: {err}") from None
            remove_stale_temporaries(folder)
            checkpointer = _Checkpointer(folder, meta, checkpoint_every, signals, config_file)
            fine = _FineProgram(cfg, problem, params)
            opt, warnings = _optimise(cfg, problem, optimiser, params, origins, state,
                                      checkpointer, progress, warn, fine)  # fmt: skip
        except KeyboardInterrupt:  # a second signal: stop at once
            hint = checkpointer.resume_hint() if checkpointer else "nothing saved"
            signum = signals.signum or signal.SIGINT
            raise RunInterruptedError(signum, f"interrupted; {hint}") from None
    # the optimisation is finished and saved: the results are written whatever comes
    try:
        return _write_run(cfg, config_file, folder, problem, origins, opt, request, warnings,
                          progress, warn, fine)  # fmt: skip
    except KeyboardInterrupt:
        message = "interrupted while writing the results; " + checkpointer.resume_hint()
        raise RunInterruptedError(signal.SIGINT, message) from None


def _optimise(
    cfg: Config,
    problem: objectives.Problem,
    optimiser: Optimiser,
    params: dict[str, jax.Array],
    origins: list[str],
    resume: LoopState | None,
    checkpointer: _Checkpointer,
    progress: Progress | None,
    warn: Callable[[str], None] | None,
    fine: _FineProgram | None = None,
) -> tuple[OptimisationResult, tuple[str, ...]]:
    """Optimise with progress reports and checkpoints; the result and the warnings issued.
    Once the optimiser's own programs are compiling (at the first checkpoint), ``fine``
    starts compiling the resolution check's simulation too."""
    kind = problem.objective
    report_to = progress if progress is not None else _NoProgress()
    report_to.start(
        done=resume.step if resume is not None else 0,
        total=optimiser.steps,
        starts=cfg.optimiser.starts,
        symbol=objectives.kinds.get(kind).label,
    )

    def on_report(report: StepReport) -> None:
        best = float(objective_of_loss(kind, np.asarray(report.best)))
        report_to.update(best, int(np.sum(report.active)))

    def on_step(state: LoopState) -> None:
        if fine is not None:
            fine.submit()
        checkpointer(state)

    try:
        opt = optimise(
            problem, params, optimiser, progress=on_report, resume=resume, on_step=on_step
        )
        checkpointer.write(opt.state)
    except _StopSignalError:
        report_to.close()
        raise checkpointer.interrupted() from None
    except OptimisationError as err:
        report_to.close()
        if err.state is None:
            raise RunError(str(err)) from err
        try:
            checkpointer.write(err.state)
        except OSError as write_err:
            raise RunError(f"{err}; cannot save the last good iterates: {write_err}") from err
        raise RunError(
            f"{err}; nothing is written but the last good iterates, in {checkpointer.path}"
        ) from err
    except OSError as err:
        report_to.close()
        raise RunError(f"cannot write the checkpoint {str(checkpointer.path)!r}: {err}") from err
    report_to.close()
    warnings = [f"{line}; that start is left out of the result"
                for line in opt.state.failures(origins)]  # fmt: skip
    if opt.state.edge[opt.best]:
        warnings.append(
            f"the best start ({opt.best}) stopped against the edge of the domain "
            "(its line search met only a non-finite objective or an infeasible stroke): the "
            "result is its last good iterate, not a stationary point (gradient norm "
            f"{float(opt.grad_norm_history[-1, opt.best]):.3g})"
        )
    for text in warnings:
        if warn is not None:
            warn(text)
    if checkpointer.signals.signum is not None:
        raise checkpointer.interrupted("interrupted before writing the results")
    return opt, tuple(warnings)


def _stage(progress: Progress | None, text: str) -> None:
    """Tell ``progress`` what the run does now, where it has a ``stage`` method."""
    stage = getattr(progress, "stage", None)
    if stage is not None:
        stage(text)


class _NoProgress:
    def start(self, *, done: int, total: int, starts: int, symbol: str) -> None:
        pass

    def update(self, best: float, active: int) -> None:
        pass

    def close(self) -> None:
        pass


class _FineProgram:
    """The simulation of the resolution check (``4 N`` samples, :func:`_resolution`), compiled
    in a background thread (:func:`vswim.optimise.compile_soon`) while the optimiser runs: the
    program :func:`vswim.simulate` will call on the optimum, lowered for arguments of the same
    types (the configured robot made concrete, as the optimum will be; a stroke of the shape
    the problem decodes to). Nothing is compiled where the check is skipped."""

    def __init__(
        self, cfg: Config, problem: objectives.Problem, params: dict[str, jax.Array]
    ) -> None:
        self.cfg, self.problem, self.params = cfg, problem, params
        self.future: Any = None

    def _lowered(self, shape: tuple[int, int]) -> Any:
        stroke = vswim.FourierStroke(cos=np.zeros(shape), sin=np.zeros(shape))
        eps = as_float64("eps", self.cfg.stroke.eps)
        samples = resolution.check_samples(self.cfg.model.samples)
        robot, model = self.problem.robot.concrete(), self.cfg.model.model()
        return aot.lower(_simulate_program, "simulate", robot, stroke, eps, model,
                         samples=samples)[0]  # fmt: skip

    def submit(self) -> None:
        """Start compiling (once)."""
        if self.future is not None:
            return
        self.future = False
        first = jax.tree_util.tree_map(
            lambda x: jax.ShapeDtypeStruct(np.shape(x)[1:], x.dtype), self.params
        )
        try:
            shape = jax.eval_shape(objectives.decode, self.problem, first)[1].cos.shape
        except Exception:  # nothing to compile ahead: the check goes on as it did
            return
        if resolution.within_limits(self.cfg.model.samples, shape[1]):
            self.future = compile_soon(lambda: self._lowered(shape))

    def wait(self) -> None:
        """Wait until it is compiled (or failed to: the check compiles it itself)."""
        ready(self.future or None)


def _resolution(
    cfg: Config,
    problem: objectives.Problem,
    robot: Robot,
    stroke: vswim.FourierStroke,
    result: vswim.SwimResult,
) -> resolution.Check:
    """The optimum simulated once more at ``4 N`` samples and compared with ``result`` (its
    period at ``N = [model] samples``): drift, power, efficiencies, rotation, displacement and
    the objective's value (:mod:`vswim.app.resolution`)."""
    return resolution.check(
        robot, stroke, eps=cfg.stroke.eps, hydro=cfg.model.model(), samples=cfg.model.samples,
        value=lambda period: objective_value(problem, period), unit=float(problem.scale),
        coarse=result,
    )  # fmt: skip


def _after(payload: Mapping[str, Any], key: str, entries: Mapping[str, Any]) -> dict[str, Any]:
    """``payload`` with ``entries`` inserted right after ``key`` (at the end without it)."""
    out: dict[str, Any] = {}
    for name, value in payload.items():
        out[name] = value
        if name == key:
            out |= entries
    return out | dict(entries) if key not in payload else out


def _write_run(
    cfg: Config,
    config_file: str,
    out: Path,
    problem: objectives.Problem,
    origins: list[str],
    opt: OptimisationResult,
    request: _Request,
    warnings: tuple[str, ...],
    progress: Progress | None = None,
    warn: Callable[[str], None] | None = None,
    fine: _FineProgram | None = None,
) -> RunResult:
    """Simulate the best start again, check its resolution (:func:`_resolution`) and
    ``[expect]``, write the results (``fine``: the check's program, compiling)."""
    figures = cfg.output.figures and not request.no_figures
    kind = problem.objective
    robot, stroke = concrete(*compiled_decode(problem, opt.best_params))
    _stage(progress, "simulating the optimum")
    try:
        result = _simulate(cfg, robot, stroke)
    except (ValueError, FloatingPointError) as err:  # StrokeInfeasibleError is a ValueError
        raise RunError(f"the optimised stroke does not simulate: {err}") from err
    _stage(progress, f"checking the resolution at {resolution.check_samples(cfg.model.samples)} "
           "samples")  # fmt: skip
    if fine is not None:
        fine.wait()
    checked = _resolution(cfg, problem, robot, stroke, result)
    approach = contact.closest_approach(robot, result, cfg.model.model())
    for text in (resolution.warning(checked), contact.warning(approach, cfg.model.hydro)):
        if text is not None:
            warnings = (*warnings, text)
            if warn is not None:
                warn(text)
    # the curvature map, where a free Fourier stroke moves the robot along one direction
    direction = problem.kind.direction
    curvature = figures and direction is not None and problem.stroke == "fourier"
    drawn = (*FIGURES, CONVERGENCE, *((CURVATURE,) if curvature else ()))
    names = (JSON, NPZ, *(drawn if figures else ()), checkpoint.NAME)
    overrides = {"steps": request.steps, "starts": request.starts}
    payload = run_payload(cfg, config_file, overrides, problem, robot, stroke, result, opt,
                          origins, names)  # fmt: skip
    payload = _after(payload, "samples", {"resolution_error": checked.error or None,
                                          "resolution": checked.entry()})  # fmt: skip
    if approach is not None:
        payload = _after(payload, "min_clearance", {"closest_approach": approach.to_json()})
    arrays = result_arrays(cfg, robot, stroke, result)
    arrays |= {
        "loss_history": np.asarray(opt.loss_history),
        "grad_norm_history": np.asarray(opt.grad_norm_history),
    }
    mode = mode_one(stroke) if problem.stroke in ("phase", "harmonic") else None
    subtitle = describe_run(cfg, problem, robot, mode, mathtext=True)

    def draw(directory: Path) -> None:
        from vswim.app.plots import plot_convergence, plot_curvature_map, write_figures

        write_figures(result, robot, directory, subtitle=subtitle)
        plot_convergence(
            objective_of_loss(kind, opt.loss_history),
            np.asarray(opt.grad_norm_history),
            directory / CONVERGENCE,
            best=opt.best,
            converged=np.asarray(opt.converged),
            failed=np.asarray(opt.failed),
            label=objectives.kinds.get(kind).mathtext_label,
            origins=origins,
            subtitle=subtitle,
        )
        if curvature and direction is not None:
            certificate = payload.get("analytic") or {}
            optimum = (
                vswim.FourierStroke(cos=certificate["stroke_cos"], sin=certificate["stroke_sin"])
                if "stroke_cos" in certificate else None
            )  # fmt: skip
            plot_curvature_map(
                robot, problem.hydro, stroke, float(problem.eps), directory / CURVATURE,
                direction=direction, optimum=optimum,
            )  # fmt: skip

    _stage(progress, "drawing the figures and writing the results" if figures
           else "writing the results")  # fmt: skip
    _write(out, payload, arrays, draw if figures else None)
    return RunResult(cfg, out, names, payload, problem, robot, stroke, result, opt, warnings)
