"""The V-robot against the linear three-sphere robot, each at its own optimum, under each model.

The paper compares its V-robot with the linear robot of Najafi & Golestanian. A fair comparison
puts both robots under the same hydrodynamic model and lets each choose everything a user could
choose. Two robots with two arms of rest length ``L`` each and three spheres whose radii sum to
``3 R_char`` are compared at small amplitude on four problems:

``speed``, ``efficiency``
    The best harmonic stroke ``q~_1 = A cos(beta) cos(tau)``, ``q~_2 = A sin(beta)
    cos(tau - theta)`` with the paper's amplitude norm ``A = sqrt(2)`` (its stroke is ``beta =
    pi/4``): the drift ``V / (eps^2 delta)`` and Lighthill's efficiency ``E / (eps^2 delta^2)``
    (``E = 3 V^2 / P``), maximised over the phase ``theta``, the split ``beta`` and the
    geometry.
``efficiency_paper_stroke``
    The efficiency of the paper's stroke itself (``beta = pi/4``, ``theta = pi/2``), the
    geometry alone free: what the paper's comparison holds both robots to.
``speed_at_power``, ``efficiency_at_power``
    The best stroke of any Fourier form at a fixed mean power ``P0`` (one harmonic is best,
    :func:`vswim.small_amplitude.best_at_power`): ``V / (delta P0)`` and ``E / (delta^2 P0)``
    (``P0`` in ``6 pi eta R_char L^2 omega^2``). At fixed power ``E = 3 V^2 / P0``, so the same
    stroke and geometry are best for both and the efficiency ratio is the speed ratio squared.
    The V-robot's speed at fixed power grows as its arm spheres shrink: its supremum, as
    ``rho -> 0`` at ``Phi = pi/2``, is ``V = coupling delta P0`` (from eq. P4: ``U ~ 6 rho`` and
    ``P ~ 3 rho eps^2 |z|^2``, so that ``V / P0`` tends to ``coupling delta``), approached but
    not reached in any box ``rho >= rho_min``; :attr:`Optimum.limit` gives it.

The geometry is ``(Phi, rho)`` for the V-robot, with ``Phi`` in the paper's domain
``pi/6 <= Phi <= 5 pi/6`` (its drift grows without bound as the arms close, ``Phi -> 0``, where
the spheres at their ends collide at any finite ``delta``), and the radii ``(R1, R2, R3)`` for
the linear robot (normalised to sum 3; its arms are kept equal, as the V's are: the drift of a
linear robot grows without bound as one rest arm shortens).

Everything follows from the curvature ``F^x_12`` of the local connection and the power metric
``G`` at the rest shape (:mod:`vswim.small_amplitude`, derivatives of the exact solve, at
``delta = 1e-4`` where the ``O(delta)`` corrections are below the digits shown): with ``w =
F^x_12``, ``V = eps^2 w <q~_1 dq~_2/dtau>`` and ``P = eps^2 <dq~/dtau . G dq~/dtau>``, so

* ``speed``: ``|w| A^2 / 4`` at ``theta = pi/2``, ``beta = pi/4`` (the correlation is largest
  there at a fixed norm, for any two shape coordinates);
* ``efficiency``: ``max 3 w^2 A^2 sin^2(2 beta) sin^2(theta) / (8 (a + b cos theta))`` with
  ``a = G11 cos^2 beta + G22 sin^2 beta``, ``b = G12 sin(2 beta)``; the best phase is
  ``cos theta = -b / (a + sqrt(a^2 - b^2))``, the split is found by golden-section search;
* ``efficiency_paper_stroke``: ``3 (w / 2)^2 / ((G11 + G22) / 2)``;
* ``speed_at_power``: ``|w| / (2 sqrt(det G))`` per unit power (the top eigenvalue of
  ``H z = sigma G z`` for two shape coordinates is ``|w| / sqrt(det G)``), and
  ``efficiency_at_power`` ``3 w^2 / (4 det G)``.

The geometry is searched on a grid (vmapped) and refined by Nelder-Mead (SciPy).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from scipy import optimize

from vswim import hydro as hydro_models
from vswim import small_amplitude
from vswim._checks import require_x64
from vswim._compile import jit
from vswim._search import golden_max
from vswim.hydro import MODELS
from vswim.robots import LinearRobot, Robot, VRobot

__all__ = [
    "AMPLITUDE",
    "DELTA",
    "PHI_DOMAIN",
    "PROBLEMS",
    "RHO_BOX",
    "ModelComparison",
    "Optimum",
    "robot_comparison",
]

#: ``delta`` at which the curvature and metric are evaluated (the leading order to ~1e-4).
DELTA = 1e-4
#: The amplitude norm ``A = sqrt(sum C^2 + S^2)`` of the harmonic problems: the paper's stroke.
AMPLITUDE = float(np.sqrt(2.0))
#: The paper's domain of the V's half-angle ``Phi``.
PHI_DOMAIN = (np.pi / 6, 5 * np.pi / 6)
#: The problems compared, with the unit each value is given in.
PROBLEMS: dict[str, str] = {
    "speed": "eps^2 delta",
    "efficiency": "eps^2 delta^2",
    "efficiency_paper_stroke": "eps^2 delta^2",
    "speed_at_power": "delta P0",
    "efficiency_at_power": "delta^2 P0",
}
#: The box of the V-robot's ``rho`` (that of a config's ``rho_bounds`` by default).
RHO_BOX = (0.01, 100.0)
_RADIUS_BOX = (0.1, 10.0)


@dataclasses.dataclass(frozen=True)
class Optimum:
    """One robot's best at one problem.

    Attributes:
        value: the best value, in the unit of :data:`PROBLEMS`.
        geometry: the best geometry: ``{"Phi": ..., "rho": ...}`` (V-robot) or
            ``{"radii": (R1, R2, R3)}`` (linear robot, summing to 3).
        theta: the best phase lag of the second shape coordinate (radians).
        split: ``beta``, the best amplitude split (``pi/4``: equal amplitudes).
        bound: where the optimum sits on the edge of the geometry's box, which edge
            (``"rho = 0.01"``); ``""`` inside.
        limit: where it sits on an edge beyond which the value keeps growing to a finite
            supremum, that supremum (the V-robot at fixed power as ``rho -> 0``); else ``None``.
    """

    value: float
    geometry: dict[str, float | tuple[float, ...]]
    theta: float
    split: float
    bound: str = ""
    limit: float | None = None


@dataclasses.dataclass(frozen=True)
class ModelComparison:
    """Both robots under one hydrodynamic model, each at its own optimum of every problem.

    Attributes:
        hydro: the model's name.
        v_robot: the V-robot's :class:`Optimum` per problem (keys of :data:`PROBLEMS`).
        linear: the linear robot's.
        linear_paper_stroke: the linear robot with equal spheres and the paper's stroke
            (equal amplitudes, ``theta = pi/2``): its efficiency ``E / (eps^2 delta^2)``.
        linear_best_phase: ``(theta, E / (eps^2 delta^2))`` with equal spheres and equal
            amplitudes at the best phase (Oseen convention: the linear robot's 0.18 the paper
            quotes).
    """

    hydro: str
    v_robot: dict[str, Optimum]
    linear: dict[str, Optimum]
    linear_paper_stroke: float
    linear_best_phase: tuple[float, float]

    def ratio(self, problem: str) -> float:
        """How many times better the V-robot does at ``problem``."""
        return self.v_robot[problem].value / self.linear[problem].value

    @property
    def speed_ratio(self) -> float:
        """How many times faster the V-robot swims (harmonic strokes, fixed amplitude norm)."""
        return self.ratio("speed")

    @property
    def efficiency_ratio(self) -> float:
        """How many times more efficient the V-robot is (harmonic strokes, fixed norm)."""
        return self.ratio("efficiency")


def _forms(robot: Robot, model: hydro_models.Model) -> tuple[jax.Array, jax.Array]:
    """``(w, G)``: the drift curvature ``F^x_12`` (body frame) and the power metric at rest."""
    f = small_amplitude.curvature(robot, model, bracket=False)
    return f[0, 0, 1], small_amplitude.power_metric(robot, model)


def _best_phase(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``theta`` maximising ``sin^2(theta) / (a + b cos theta)`` (``a > |b|``), and the maximum."""
    cos = -b / (a + np.sqrt(a**2 - b**2))
    return np.arccos(cos), (1.0 - cos**2) / (a + b * cos)


def _split_efficiency(w, g, beta) -> tuple[np.ndarray, np.ndarray]:
    """``E / eps^2`` at the best phase for split ``beta`` (broadcasting), and that phase."""
    a = g[..., 0, 0] * np.cos(beta) ** 2 + g[..., 1, 1] * np.sin(beta) ** 2
    b = g[..., 0, 1] * np.sin(2.0 * beta)
    theta, best = _best_phase(a, b)
    return 3.0 * w**2 * AMPLITUDE**2 * np.sin(2.0 * beta) ** 2 * best / 8.0, theta


_BETA = np.linspace(1e-3, np.pi / 2 - 1e-3, 157)


def _values(w: np.ndarray, g: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Every problem's ``(value, theta, beta)`` from ``w`` (shape ``(B,)``) and ``G``
    (``(B, 2, 2)``), the efficiency's split on a grid."""
    det = g[:, 0, 0] * g[:, 1, 1] - g[:, 0, 1] ** 2
    quarter, half = np.full_like(w, np.pi / 4), np.full_like(w, np.pi / 2)
    eff, theta = _split_efficiency(w[:, None], g[:, None], _BETA[None, :])
    k = np.argmax(eff, axis=1)
    rows = np.arange(w.size)
    d = DELTA
    return {
        "speed": (np.abs(w) * AMPLITUDE**2 / 4.0 / d, half, quarter),
        "efficiency": (eff[rows, k] / d**2, theta[rows, k], _BETA[k]),
        "efficiency_paper_stroke": (
            3.0 * (0.5 * w) ** 2 / (0.5 * (g[:, 0, 0] + g[:, 1, 1])) / d**2,
            half,
            quarter,
        ),
        "speed_at_power": (np.abs(w) / (2.0 * np.sqrt(det)) / d, half, quarter),
        "efficiency_at_power": (3.0 * w**2 / (4.0 * det) / d**2, half, quarter),
    }


def _at_power_stroke(w: float, g: np.ndarray) -> tuple[float, float]:
    """``(theta, beta)`` of the best stroke at fixed power (one harmonic) for ``w``, ``G``."""
    h = np.array([[0.0, 1j * w], [-1j * w, 0.0]])
    values, vectors = np.linalg.eigh(g)
    root = vectors @ np.diag(values**-0.5) @ vectors.T
    _, z = np.linalg.eigh(root @ h @ root)
    z = root @ z[:, -1]
    z = z * np.exp(-1j * np.angle(z[0]))
    # q~_2 = A sin(beta) cos(tau - theta) is Re(z_2 e^{i tau}) with z_2 = |z_2| e^{-i theta}
    return float(np.mod(-np.angle(z[1]), 2 * np.pi)), float(np.arctan2(abs(z[1]), abs(z[0])))


@dataclasses.dataclass(frozen=True)
class _Family:
    """A robot family: the robot at geometry coordinates ``x``, their box and search grid,
    ``x`` in words, the name and value of each edge of the box (for :attr:`Optimum.bound`),
    and the robot towards which the value grows past an edge, if any."""

    build: Callable
    box: list[tuple[float, float]]
    grid: np.ndarray
    describe: Callable
    edges: Callable[[np.ndarray], str]
    beyond: Callable[[str], Robot | None]


def _v_robot(x):
    return VRobot(x[0], jnp.exp(x[1]), DELTA)


def _linear_robot(x):
    radii = jnp.exp(jnp.stack([x[0], jnp.zeros_like(x[0]), x[1]]))
    return LinearRobot(DELTA, 3.0 * radii / jnp.sum(radii))


def _v_geometry(x) -> dict[str, float | tuple[float, ...]]:
    return {"Phi": float(x[0]), "rho": float(np.exp(x[1]))}


def _linear_geometry(x) -> dict[str, float | tuple[float, ...]]:
    radii = np.exp(np.array([x[0], 0.0, x[1]]))
    return {"radii": tuple(float(r) for r in 3.0 * radii / radii.sum())}


def _grid(box: list[tuple[float, float]], counts: tuple[int, int]) -> np.ndarray:
    """A ``counts[0] x counts[1]`` grid over a 2D ``box``, shape ``(n, 2)``."""
    axes = [np.linspace(lo, hi, n) for (lo, hi), n in zip(box, counts, strict=True)]
    a, b = np.meshgrid(*axes, indexing="ij")
    return np.stack([a.ravel(), b.ravel()], axis=-1)


def _on_edge(x, box, names) -> str:
    """The coordinates of ``x`` on an edge of ``box`` (relative tolerance 1e-6), in words."""
    out = []
    for value, (lo, hi), (name, shown) in zip(x, box, names, strict=True):
        for edge in (lo, hi):
            if abs(value - edge) <= 1e-6 * max(1.0, abs(edge)):
                out.append(f"{name} = {shown(edge):.4g}")
    return ", ".join(out)


def _v_beyond(bound: str) -> Robot | None:
    # only the lower rho edge opens onto a supremum (arm spheres vanishing), at Phi = pi/2
    return VRobot(np.pi / 2, 1e-9, DELTA) if bound == f"rho = {RHO_BOX[0]:.4g}" else None


_V_BOX = [PHI_DOMAIN, (float(np.log(RHO_BOX[0])), float(np.log(RHO_BOX[1])))]
_LINEAR_BOX = [(float(np.log(_RADIUS_BOX[0])), float(np.log(_RADIUS_BOX[1])))] * 2
_FAMILIES = {
    "v_robot": _Family(
        _v_robot,
        _V_BOX,
        _grid(_V_BOX, (49, 93)),
        _v_geometry,
        lambda x: _on_edge(x, _V_BOX, [("Phi", float), ("rho", np.exp)]),
        _v_beyond,
    ),
    "linear": _Family(
        _linear_robot,
        _LINEAR_BOX,
        _grid(_LINEAR_BOX, (47, 47)),
        _linear_geometry,
        lambda x: _on_edge(x, _LINEAR_BOX, [("R1 / R2", np.exp), ("R3 / R2", np.exp)]),
        lambda bound: None,
    ),
}


def _optimise(family: _Family, model: hydro_models.Model) -> dict[str, Optimum]:
    """Every problem's optimum of one robot family under ``model``: grid, then Nelder-Mead."""
    forms = jit(jax.vmap(lambda x: _forms(family.build(x), model)))
    w, g = (np.asarray(a) for a in forms(jnp.asarray(family.grid)))
    on_grid = _values(w, g)
    out = {}
    for problem in PROBLEMS:

        def value(x, problem=problem):
            wx, gx = (np.asarray(a) for a in forms(jnp.asarray(x)[None]))
            return float(_values(wx, gx)[problem][0][0])

        start = family.grid[int(np.argmax(on_grid[problem][0]))]
        best = optimize.minimize(
            lambda x: -value(x), start, method="Nelder-Mead", bounds=family.box,
            options={"xatol": 1e-9, "fatol": 1e-13, "maxiter": 4000},
        )  # fmt: skip
        x = best.x
        wx, gx = (np.asarray(a)[0] for a in forms(jnp.asarray(x)[None]))
        bound = family.edges(x)
        beyond = family.beyond(bound)
        limit = None
        if beyond is not None:
            wl, gl = (np.asarray(a) for a in _forms(beyond, model))
            limit = float(_values(wl[None], gl[None])[problem][0][0])
        if problem == "efficiency":
            split = lambda b, w=wx, g=gx: float(_split_efficiency(w, g, b)[0])  # noqa: E731
            beta, _ = golden_max(split, 1e-3, np.pi / 2, steps=80)
            e, theta = _split_efficiency(wx, gx, beta)
            value_x, theta_x = float(e) / DELTA**2, float(theta)
        elif problem in ("speed_at_power", "efficiency_at_power"):
            theta_x, beta = _at_power_stroke(float(wx), gx)
            value_x = value(x)
        else:
            value_x, theta_x, beta = value(x), np.pi / 2, np.pi / 4
        out[problem] = Optimum(value_x, family.describe(x), theta_x, float(beta), bound, limit)
    return out


def robot_comparison() -> tuple[ModelComparison, ...]:
    """The V-robot against the linear robot under each model, each at its own optimum of every
    problem of :data:`PROBLEMS` (see the module docstring). Computed once per process (about
    ten seconds).

    Raises:
        PrecisionError: JAX's x64 mode is off.
    """
    require_x64("vswim.paper.comparison.robot_comparison")
    return _robot_comparison()


@functools.cache
def _robot_comparison() -> tuple[ModelComparison, ...]:
    out = []
    for hydro in MODELS:
        model = hydro_models.get(hydro)
        w, g = (np.asarray(a) for a in _forms(LinearRobot(DELTA), model))
        a, b = 0.5 * (g[0, 0] + g[1, 1]), g[0, 1]
        theta, best = _best_phase(np.asarray(a), np.asarray(b))
        out.append(
            ModelComparison(
                hydro=hydro,
                v_robot=_optimise(_FAMILIES["v_robot"], model),
                linear=_optimise(_FAMILIES["linear"], model),
                linear_paper_stroke=float(3.0 * (0.5 * w) ** 2 / a / DELTA**2),
                linear_best_phase=(float(theta), float(3.0 * (0.5 * w) ** 2 * best / DELTA**2)),
            )
        )
    return tuple(out)
