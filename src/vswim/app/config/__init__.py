"""Strict TOML configuration files for the ``vswim`` command line and :mod:`vswim.app.run`.

A config file is read with the standard library's :mod:`tomllib` into frozen dataclasses. Every
key is optional and has the default below; anything else is an error. Sections and keys:

``[robot]``
    ``kind``: ``"v"`` (the seed paper's V-robot) or ``"linear"`` (Najafi & Golestanian's
    three-sphere robot). ``Phi``: mean half-angle between the arms in radians (V only, default
    ``pi/2``). ``rho``: radius ratio ``R1 / R0`` (V only, default ``(sqrt(57) - 7)/2``, the
    ratio of maximal drift, :data:`vswim.analytic.RHO_MAX_DRIFT`). ``delta``: sphere size
    ``3 R_char / (2 L)`` (default ``0.01``). ``radii``: three positive sphere radii in any unit,
    normalised to mean 1 (linear only, default ``[1, 1, 1]``). ``kind = "tree"`` (a tree of
    spheres described by data, :class:`vswim.TreeRobot`, docs/model.md §5) takes ``radii``,
    ``arms`` (an array of ``[parent, child]`` pairs of sphere indices, a tree rooted at sphere
    0), ``rest_lengths`` and ``rest_angles`` (one per arm; ``[]``, the default, for all 1 and
    all 0), ``clockwise`` (the arm numbers, from 1, whose angles are measured clockwise) and
    ``driven`` (the stroke's rows: strings ``"length J"`` or ``"angle J"``, ``J`` an arm
    number), and ``delta``.
``[stroke]``
    ``eps``: stroke amplitude (units of ``L`` for lengths, radians for angles; default 0.05).
    ``modes``: number ``K >= 1`` of Fourier modes (default 1). ``initial``: how the
    coefficients are set, one of

    * ``"harmonic"`` (default): the paper's stroke ``q~_1 = cos(tau + theta1)``,
      ``q~_2 = cos(tau + theta1 - theta)`` in mode 1 (``theta`` default ``pi/2``, ``theta1``
      default 0), zeros in modes ``2..K``;
    * ``"random"``: ``z = numpy.random.default_rng(seed).standard_normal((2, 2, K))``,
      ``cos = z[0]``, ``sin = z[1]``, then each row ``i`` (shape coordinate) is divided by its
      root mean square over a period, ``sqrt((1/2) sum_k (cos[i,k]^2 + sin[i,k]^2))``, so that
      ``<q~_i^2> = 1``. Note that the harmonic stroke's rows have RMS ``1/sqrt(2)``;
    * ``"coefficients"``: ``cos`` and ``sin`` given as 2 x K arrays (row 0: first shape
      coordinate, ``l`` or ``l1``; row 1: second, ``phi`` or ``l2``; column ``k-1``: mode ``k``).

    ``seed`` (default 0, in ``[0, 2^63)``): seed of the random initial stroke and of the random
    starting points ``1..`` of ``vswim run`` (``jax.random.key(seed)``).
``[model]``
    ``hydro``: hydrodynamic model, one of :data:`vswim.MODELS` (default ``"rpy"``, the physical
    one) or, with a no-slip wall below the robot, ``"wall"`` or ``"blake"``
    (:data:`vswim.hydro.WALL_MODELS`, docs/model.md §7). ``samples``: uniform phases per period
    (default 256). ``height`` (``"wall"`` and ``"blake"`` only): the distance from the wall to
    the plane of the sphere centres, in ``L``, above every sphere radius (default 1).
``[objective]`` (used by ``vswim run``; see :class:`ObjectiveConfig`, docs/model.md §4, §8)
    ``kind``: ``"drift"`` (default), ``"reverse"``, ``"efficiency"``, ``"efficiency_pull"``
    (against the drag of the rigid robot pulled in its mean shape), or, built on the
    lab-frame motion per period of a robot that turns, ``"rotation"`` (its own key ``sign``:
    1, the default, counter-clockwise, or -1), ``"pose"`` (``target = [x, y, alpha]``,
    required, and ``periods``, default 1) or ``"circle"`` (``radius``, required); a kind's own
    keys are refused for the other kinds. ``stroke``:
    ``"phase"`` (default; the paper's unit-amplitude harmonic stroke, ``theta`` free),
    ``"harmonic"`` (also the amplitude split free), ``"fourier"`` (all ``4 K`` coefficients,
    ``K`` = ``[stroke] modes``) or ``"fixed"`` (the initial stroke; geometry only).
    ``budget``: ``"power"`` or ``"amplitude"`` (required for ``"fourier"`` only; an amplitude
    budget is refused for drift, where it is ill posed). ``amplitude``: coefficient norm ``A``
    (``"harmonic"``, or ``"fourier"`` with the amplitude budget; default: the initial
    stroke's). ``power``: mean power ``P0`` (the power budget; default: the initial stroke's).
    ``geometry``: array from ``"Phi"``, ``"rho"`` (default ``[]``); ``Phi_bounds`` (default
    ``[pi/6, 5 pi/6]``) and ``rho_bounds`` (default ``[0.01, 100]``) where they apply.
``[optimiser]`` (see :class:`OptimiserConfig`)
    ``name``: ``"lbfgs"`` (default), ``"adam"`` or ``"lbfgsb"`` (SciPy's L-BFGS-B around one
    compiled value-and-gradient; ``vswim run`` only, no ``--resume``); ``learning_rate`` (Adam
    only, default 0.05); ``memory`` (L-BFGS and L-BFGS-B, default 10); ``steps`` (default
    200); ``tolerance`` on the gradient norm of the scaled objective (default ``1e-9``);
    ``rtol`` (default ``1e-13``) and ``patience`` (default 5) on its relative change;
    ``starts`` (default 1).
``[expect]`` (optional, see :class:`ExpectConfig`)
    Reference values ``[value, atol]`` that a run is checked against: ``Phi``, ``rho``,
    ``theta``, ``scaled_value``, and ``analytic_relative = [0, atol]``.
``[output]``
    ``dir``: directory for the results, relative to the working directory (default
    ``"results"``). ``figures``: whether to draw the PNG figures (default ``true``).

Rules: an unknown section or key is an error (with the closest valid name suggested); booleans
are not numbers; an integer is accepted where a float is expected but not the reverse; numbers
must be finite. Ranges of physical parameters are those of the library's own constructors and of
:func:`vswim.simulate`, which are run during validation, so that no range is re-typed here; the
configured stroke is simulated once with the configured number of samples to check that no
sphere overlaps another and no arm length reaches zero; the optimisation problem is built with
:class:`vswim.objectives.Problem`, which refuses ill-posed combinations. Defaults that depend on
other sections (``[objective] amplitude`` and ``power``) are filled in, so that the echoed config
(:meth:`Config.to_dict`) states them. Every failure raises :class:`ConfigError` with one line
naming the file, section, key and what is allowed.

Limits that keep a run within memory and float64: ``samples <= MAX_SAMPLES`` (``2^20``),
``modes <= MAX_MODES`` (2048), ``samples * modes <= MAX_SAMPLE_MODES`` (``2^24``),
``starts * samples <= MAX_START_SAMPLES`` (``2^21``),
``memory <= MAX_MEMORY`` (1000); each stroke simulated (the initial one, and the starting stroke
of a given ``amplitude`` or ``power`` budget, or of the unit-amplitude ``"phase"`` stroke) must
satisfy ``eps max |q~| delta >= MIN_RESOLVED`` (``1e-10``), since its drift is that fraction of
the velocities it averages; the drag radii must be finite and positive in float64; the model
must dissipate at the configured geometry (:class:`vswim.ModelBreakdownError`: the ``paper``
model's first-order resistance is not positive definite there); ``[output] dir`` holds no
control characters nor a name over 255 bytes.

The modules: :mod:`~vswim.app.config.toml` reads files and typed values out of one table,
:mod:`~vswim.app.config.sections` holds the section dataclasses, :mod:`~vswim.app.config.build`
builds the robot, stroke, problem and optimiser, and :mod:`~vswim.app.config.validate` checks
across sections and loads a file. To add a section: write a frozen dataclass with ``KEYS``,
``from_table`` and ``to_dict`` like those in :mod:`~vswim.app.config.sections`, add it as a
field of :class:`Config` and to :data:`SECTIONS`, and put checks that involve other sections in
:func:`~vswim.app.config.validate.validate`.
"""

from vswim.app.config.build import (
    build_optimiser,
    build_problem,
    build_robot,
    build_stroke,
    simulate_initial,
)
from vswim.app.config.sections import (
    INITIAL_STROKES,
    MAX_MEMORY,
    MAX_MODES,
    MAX_SAMPLE_MODES,
    MAX_SAMPLES,
    MAX_START_SAMPLES,
    MIN_RESOLVED,
    SECTIONS,
    Config,
    ExpectConfig,
    ModelConfig,
    ObjectiveConfig,
    OptimiserConfig,
    OutputConfig,
    RobotConfig,
    StrokeConfig,
    robot_keys,
)
from vswim.app.config.toml import ConfigError, Table, read_toml
from vswim.app.config.validate import load_config, parse_config, validate

__all__ = [
    "INITIAL_STROKES",
    "MAX_MEMORY",
    "MAX_MODES",
    "MAX_SAMPLES",
    "MAX_SAMPLE_MODES",
    "MAX_START_SAMPLES",
    "MIN_RESOLVED",
    "SECTIONS",
    "Config",
    "ConfigError",
    "ExpectConfig",
    "ModelConfig",
    "ObjectiveConfig",
    "OptimiserConfig",
    "OutputConfig",
    "RobotConfig",
    "StrokeConfig",
    "Table",
    "build_optimiser",
    "build_problem",
    "build_robot",
    "build_stroke",
    "load_config",
    "parse_config",
    "read_toml",
    "robot_keys",
    "simulate_initial",
    "validate",
]
