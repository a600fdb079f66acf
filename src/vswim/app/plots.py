"""Figures of one simulated period, of an optimisation and of a sweep.

Each period figure takes a :class:`vswim.SwimResult` and the robot it was computed for, draws one
figure with matplotlib's Agg renderer on a private :class:`matplotlib.figure.Figure` (pyplot and
its global state are never used, so no backend is chosen) and returns it; given a ``path``, it
also writes the figure atomically there as a PNG. :func:`plot_convergence` takes the per-step
history of an optimisation instead. In a notebook the returned figure is drawn inline (it
shows itself as the same PNG, whatever the backend):

    fig = plots.plot_stroke_loop(result, robot)      # drawn inline when last in a cell
    plots.plot_stroke_loop(result, robot, "loop.png")  # and written to loop.png

Units: lengths in ``L`` (mean arm length), angles in radians, time in ``1/omega``
(so one period is ``t = 2 pi``), velocities in ``L omega``, power in
``6 pi eta R_char L^2 omega^2``.
"""

from __future__ import annotations

import io
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.colors import Normalize
from matplotlib.contour import ContourSet
from matplotlib.figure import Figure, FigureBase
from matplotlib.image import imsave
from matplotlib.path import Path as MplPath
from matplotlib.ticker import FuncFormatter, MaxNLocator

from vswim._compile import jit
from vswim.app.figure_files import CONVERGENCE, CURVATURE, FIGURES, TRAJECTORY
from vswim.app.io import write_atomic
from vswim.dynamics import SwimResult
from vswim.robots import Robot
from vswim.stroke import FourierStroke
from vswim.trajectory import Trajectory, turns

__all__ = [
    "CONVERGENCE",
    "CURVATURE",
    "FIGURES",
    "TRAJECTORY",
    "SweepMark",
    "label_contours",
    "plot_convergence",
    "plot_curvature_map",
    "plot_snapshots",
    "plot_stroke_loop",
    "plot_sweep_line",
    "plot_sweep_map",
    "plot_sweep_scatter",
    "plot_time_series",
    "plot_trajectory",
    "write_figures",
]

_DPI = 120
_PHASE_CMAP = "viridis"
_TIME_LABEL = r"time $t$ [$1/\omega$]"
_POWER_UNIT = r"$6\pi\eta R_{\mathrm{char}} L^2\omega^2$"

#: :func:`vswim.trajectory.turns` compiled as one program (applied eagerly, each of its
#: operations would compile one).
_turns = jit(turns)


def _shape_labels(robot: Robot) -> tuple[tuple[str, str], tuple[str, str]]:
    """``(symbol, unit)`` of the first two shape coordinates, in mathtext (the pair the
    stroke-loop figure draws)."""
    (s1, s2), (u1, u2) = robot.shape_labels[:2], robot.shape_units[:2]
    return (s1, u1), (s2, u2)


def _unit_groups(robot: Robot) -> list[list[int]]:
    """The shape coordinates grouped by unit, in order of first appearance (one panel each)."""
    groups: dict[str, list[int]] = {}
    for i, unit in enumerate(robot.shape_units):
        groups.setdefault(unit, []).append(i)
    return list(groups.values())


class _Figure(Figure):
    """A :class:`~matplotlib.figure.Figure` that a notebook (IPython's display) draws as the
    PNG that :func:`_save` writes, without pyplot and whatever the backend."""

    def _repr_png_(self) -> bytes:
        return _png(self)


def _new_figure(width: float, height: float, caption: str | None = None) -> FigureBase:
    """A ``width x height`` inch surface to draw on. With a ``caption`` (a run's parameters,
    ``"; "``-separated) the figure grows by a grey caption under that surface, which is then
    the upper :class:`~matplotlib.figure.SubFigure` (the title, legends and colour bars laid
    out on it keep clear of the caption); :func:`_save` saves and returns the whole figure."""
    lines = _wrap(caption, int(15 * width)) if caption else []
    extra = (len(lines) * 1.3 * _CAPTION_SIZE + 8.0) / 72.0 if lines else 0.0  # inches
    fig = _Figure(figsize=(width, height + extra), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    if not lines:
        return fig
    grid = fig.add_gridspec(2, 1, height_ratios=(height, extra), hspace=0.0)
    body, foot = fig.add_subfigure(grid[0]), fig.add_subfigure(grid[1])
    foot.text(0.5, 0.5, "\n".join(lines), ha="center", va="center", fontsize=_CAPTION_SIZE,
              color="dimgrey")  # fmt: skip
    return body


def _png(fig: Figure) -> bytes:
    """The PNG of ``fig`` at its own resolution, drawn once: ``savefig`` would draw a laid-out
    figure twice (once without rendering, for the layout, then to render it)."""
    canvas = fig.canvas
    assert isinstance(canvas, FigureCanvasAgg)
    canvas.draw()  # lays the figure out, then renders it
    buffer = io.BytesIO()
    # zlib level 1, not 6: a third quicker to encode, files about 5% larger
    imsave(buffer, canvas.buffer_rgba(), format="png", origin="upper", dpi=fig.dpi,
           pil_kwargs={"compress_level": 1})  # fmt: skip
    return buffer.getvalue()


def _save(fig: FigureBase, path: str | os.PathLike[str] | None) -> Figure:
    """Write the figure of ``fig`` (a surface of :func:`_new_figure`) to ``path`` as a PNG
    (atomically), unless ``path`` is ``None``; return that figure."""
    root = fig if isinstance(fig, Figure) else fig.figure
    assert isinstance(root, Figure)
    if path is not None:
        write_atomic(Path(path), _png(root), durable=False)
    return root


def _shown_length(text: str) -> int:
    """Roughly how many characters ``text`` shows once mathtext such as ``$\\rho$`` is set."""
    return len(re.sub(r"\$\\?(\w+)\$", "x", text))


def _wrap(text: str, width: int) -> list[str]:
    """``text`` broken at its ``"; "`` separators into lines of about ``width`` characters."""
    lines: list[str] = []
    for part in text.split("; "):
        if lines and _shown_length(lines[-1]) + 2 + _shown_length(part) <= width:
            lines[-1] += "; " + part
        else:
            lines.append(part)
    return lines


#: Font size of the titles and of the captions (points).
_TITLE_SIZE, _CAPTION_SIZE = 11.0, 8.5


def _title(fig: FigureBase, title: str) -> None:
    """Set the title: at most two lines, what the figure shows and its headline numbers (the
    run's parameters go into the caption of :func:`_new_figure`)."""
    if title.count("\n") > 1:
        raise ValueError(f"a title has at most two lines: {title!r}")
    fig.suptitle(title, fontsize=_TITLE_SIZE)


def _period_ticks(ax) -> None:
    ax.set_xlim(0.0, 2.0 * np.pi)
    ax.set_xticks(np.pi * np.arange(5) / 2)
    ax.set_xticklabels(["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])


def _closed(x: np.ndarray) -> np.ndarray:
    """Append the first sample so that a periodic series is drawn over the full period."""
    return np.concatenate([x, x[:1]], axis=0)


#: Phases at which :func:`_fourier_dense` draws a stroke (per period).
_DENSE = 720


def _fourier_dense(q: np.ndarray, points: int = _DENSE) -> np.ndarray:
    """The trigonometric interpolant of ``N`` uniform samples ``q`` (shape ``(N, m)``) at
    ``points`` uniform phases from ``t = 0``: for a Fourier stroke of ``K < N/2`` modes sampled
    at ``N`` phases (:func:`vswim.stroke.synthesise`), the stroke itself, to rounding."""
    n = q.shape[0]
    if n >= points:
        return q
    spectrum = np.fft.rfft(q, axis=0)
    if n % 2 == 0:  # the Nyquist term of N samples is shared by +-N/2: half of it at each
        spectrum[n // 2] *= 0.5
    return np.fft.irfft(spectrum, n=points, axis=0) * (points / n)


def plot_stroke_loop(
    result: SwimResult,
    robot: Robot,
    path: str | os.PathLike[str] | None = None,
    *,
    subtitle: str | None = None,
) -> Figure:
    """The loop the stroke draws in shape space, ``(l, phi)`` or ``(l1, l2)`` (the first two
    shape coordinates of a robot with more; the title then says whether the others move).

    The loop is the Fourier stroke drawn densely (:func:`_fourier_dense`, the trigonometric
    interpolant of the ``N`` samples: the stroke itself, its ``K < N/2`` modes resolved), not a
    polygon through the samples. Arrows show the direction of travel (increasing ``t``), a dot
    the shape at ``t = 0`` and a cross the mean shape ``q0``. The title gives the signed area
    ``A = ∮ q_1 dq_2 = 2 pi <q_1 dq_2/dt>`` (positive: counter-clockwise), which sets the drift
    at small amplitude: in Stokes flow the displacement per period depends only on this loop.
    """
    q = np.asarray(result.shape)[:, :2]
    rate = np.asarray(result.shape_rate)[:, :2]
    q0 = np.asarray(robot.reference_shape())[:2]
    (s1, u1), (s2, u2) = _shape_labels(robot)
    area = 2.0 * np.pi * float(np.mean(q[:, 0] * rate[:, 1]))
    sense = "counter-clockwise" if area > 0 else "clockwise" if area < 0 else "no area"

    area_unit = f"{u1}$^2$" if u1 == u2 else rf"{u1}$\cdot${u2}"
    fig = _new_figure(7.0, 6.2, subtitle)
    ax = fig.add_subplot()
    dense = _fourier_dense(q)
    loop = _closed(dense)
    ax.plot(loop[:, 0], loop[:, 1], color="tab:blue", lw=1.8,
            label=r"stroke $q(t)$ (arrows: direction of time)")  # fmt: skip
    n = dense.shape[0]
    step = max(1, n // 360)
    for j in (np.arange(8) * n + n // 2) // 8:
        ax.annotate(
            "",
            xy=dense[(j + step) % n],
            xytext=dense[j],
            arrowprops={"arrowstyle": "-|>", "color": "tab:blue", "lw": 1.5, "mutation_scale": 18},
        )
    ax.plot(*q[0], "o", color="tab:orange", ms=7, label=r"$t = 0$")
    mean_label = f"mean shape {robot.reference_label()}"
    ax.plot(*q0, "x", color="black", ms=10, mew=2, label=mean_label)
    ax.set_xlabel(f"{s1} [{u1}]")
    ax.set_ylabel(f"{s2} [{u2}]")
    if u1 == u2:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", ncol=3, fontsize=9)
    where = "in shape space"
    others = np.asarray(result.shape)[:, 2:]
    if others.shape[1]:  # a robot of more than two shape coordinates: say what is not drawn
        rest = ", ".join(robot.shape_labels[2:])
        moving = bool(np.any(np.ptp(others, axis=0) > 1e-12))
        verb = ("moves too", "is held") if others.shape[1] == 1 else ("move too", "are held")
        where = f"projected on ({s1}, {s2}); {rest} {verb[0] if moving else verb[1]}"
    _title(
        fig,
        f"Stroke loop {where} ({sense})\n"
        rf"signed area $\oint$ {s1} d{s2} = {area:.3g} {area_unit}",
    )
    return _save(fig, path)


def plot_time_series(
    result: SwimResult,
    robot: Robot,
    path: str | os.PathLike[str] | None = None,
    *,
    subtitle: str | None = None,
) -> Figure:
    """Shape coordinates, body velocity ``U_x`` and power over one period ``t in [0, 2 pi)``.

    The shape coordinates share a panel per unit, one line each.

    ``U_x`` is the velocity of the body origin (sphere 0) along the body axis, in ``L omega``;
    its period mean, dashed, is the drift ``V``. The instantaneous power
    ``P(t) = -sum_nu F_nu . v_nu`` is in ``6 pi eta R_char L^2 omega^2``; its mean is dashed.
    """
    t = np.append(np.asarray(result.tau), 2.0 * np.pi)
    q = _closed(np.asarray(result.shape))
    ux = _closed(np.asarray(result.body_velocity)[:, 0])
    power = _closed(np.asarray(result.instantaneous_power))
    drift, mean_power = float(result.drift), float(result.power)
    q0 = np.asarray(robot.reference_shape())

    groups = _unit_groups(robot)
    rows = len(groups) + 2
    fig = _new_figure(7.5, 2.0 * rows + 1.0, subtitle)
    axes = fig.subplots(rows, 1, sharex=True)
    colours = ("tab:blue", "tab:green", "tab:orange", "tab:brown", "tab:pink", "tab:olive")
    for ax, group in zip(axes, groups, strict=False):
        for i in group:
            sym, unit = robot.shape_labels[i], robot.shape_units[i]
            colour = colours[i % len(colours)]
            ax.plot(t, q[:, i], color=colour, lw=1.6, label=sym)
            ax.axhline(q0[i], color=colour, ls=":", lw=1.0)
            ax.set_ylabel(f"{sym} [{unit}]" if len(group) == 1 else f"shape [{unit}]")
        if len(group) > 1:
            ax.legend(loc="upper right", fontsize=9, ncol=len(group))

    ax_u, ax_p = axes[-2], axes[-1]
    amplitude = float(np.max(np.abs(ux)))
    ax_u.plot(t, ux, color="tab:purple", lw=1.6, label=r"$U_x(t)$")
    if bool(_turns(result)):
        # a robot that turns: its body-frame mean <U_x> is not a lab-frame drift
        w = np.asarray(result.body_velocity)
        ax_u.plot(t, _closed(w[:, 1]), color="tab:cyan", lw=1.2, label=r"$U_y(t)$")
        ax_u.plot(t, _closed(w[:, 2]), color="tab:gray", lw=1.2, label=r"$\Omega(t)$ [$\omega$]")
        mean_label = (
            rf"body-frame $\langle U_x \rangle$ = {drift:.3g} $L\omega$, not a drift: it turns "
            rf"by $\Delta\alpha$ = {float(result.rotation):.3g} rad per period"
        )
        ax_u.set_ylabel(r"body velocity [$L\omega$]")
    else:
        mean_label = (
            rf"drift $V = \langle U_x \rangle$ = {drift:.3g} $L\omega$"
            f" ({100 * abs(drift) / amplitude:.2g}% of max $|U_x|$)"
        )
        ax_u.set_ylabel(r"$U_x$ [$L\omega$]")
    ax_u.axhline(drift, color="black", ls="--", lw=1.2, label=mean_label)
    ax_u.legend(loc="best", fontsize=9)

    ax_p.plot(t, power, color="tab:red", lw=1.6, label=r"$P(t)$")
    ax_p.axhline(
        mean_power,
        color="black",
        ls="--",
        lw=1.2,
        label=rf"mean $\langle P \rangle$ = {mean_power:.3g}",
    )
    ax_p.set_ylabel(f"power [{_POWER_UNIT}]")
    ax_p.legend(loc="best", fontsize=9)
    ax_p.set_xlabel(_TIME_LABEL)
    for ax in axes:
        ax.margins(y=0.25)  # room for the legends above the curves
        ax.grid(alpha=0.3)
        _period_ticks(ax)
    _title(fig, "One period of the stroke: shape, body velocity and power")
    return _save(fig, path)


def _draw_robots(
    ax,
    robots: Sequence[tuple[np.ndarray, Any]],
    radii: np.ndarray,
    arms: Sequence[tuple[int, int]],
) -> None:
    """Draw each ``(centres, colour)`` of ``robots`` on ``ax``: its spheres of ``radii`` as
    translucent discs, its ``arms`` as lines above every disc."""
    # one collection of discs and one of arms, not a patch per sphere and a line per arm: each
    # artist costs its own setup and draw call
    centres = np.concatenate([c for c, _ in robots])
    size = np.tile(radii, len(robots))
    spheres = EllipseCollection(
        2.0 * size, 2.0 * size, 0.0, units="xy", offsets=centres, offset_transform=ax.transData,
        linewidths=1.2, facecolors=[(*colour[:3], 0.3) for _, colour in robots for _ in radii],
        edgecolors=[colour for _, colour in robots for _ in radii],
    )  # fmt: skip
    ax.add_collection(spheres)
    # the collection's data limits hold only the centres: the autoscaled view takes the discs
    ax.update_datalim(np.concatenate([centres - size[:, None], centres + size[:, None]]))
    lines = LineCollection(
        [c[[nu, mu]] for c, _ in robots for nu, mu in arms],
        colors=[colour for _, colour in robots for _ in arms],
        linewidths=1.2, capstyle="projecting", joinstyle="round", zorder=2,
    )  # fmt: skip
    ax.add_collection(lines)


def _swing(x: np.ndarray, scale: float) -> float:
    """Peak-to-peak range of ``x``, with rounding noise below ``1e-12 scale`` shown as 0."""
    swing = float(np.ptp(x))
    return swing if swing > 1e-12 * max(scale, 1.0) else 0.0


def plot_snapshots(
    result: SwimResult,
    robot: Robot,
    path: str | os.PathLike[str] | None = None,
    *,
    snapshots: int = 8,
    subtitle: str | None = None,
) -> Figure:
    """Snapshots of the robot in the lab frame over one period, coloured by time.

    Spheres are drawn with their physical radii ``a_nu = (2 delta / 3) R_nu`` (units of ``L``),
    arms as lines, and the paths of the spheres as black lines. The left panel shows the whole
    robot (as wide as the robot's extent allows at equal scales, so that it is not mostly
    empty), the others zoom onto the first sphere (the apex of the V-robot) and the last one.
    The net displacement per period, ``2 pi V``, is far smaller than the swing of the body
    (order ``eps``); the title gives both numbers. A collinear robot would draw every snapshot
    on one line, so each of its snapshots is shifted down (time runs downwards).
    """
    positions = np.asarray(result.positions)  # (N, n, 2)
    radii = np.asarray(robot.physical_radii())
    tau = np.asarray(result.tau)
    n, n_spheres = positions.shape[:2]
    apex = positions[:, 0, :]
    net = float(np.hypot(*np.asarray(result.displacement)))
    swing = float(np.ptp(apex[:, 0]))
    extent = float(np.ptp(positions[..., 0]))
    collinear = float(np.ptp(positions[..., 1])) <= 1e-9 * max(extent, 1.0)

    norm = Normalize(0.0, 2.0 * np.pi)
    cmap = mpl.colormaps[_PHASE_CMAP]
    idx = np.linspace(0, n, snapshots, endpoint=False).astype(int)
    zooms = (0, n_spheres - 1)
    # the whole robot's panel as wide as what it draws (at equal scales) allows, so that it is
    # not mostly empty; the zooms are square
    whole = (
        positions[idx]
        - np.array([0.0, 0.25 if collinear else 0.0]) * np.arange(snapshots)[:, None, None]
    )
    pad = float(radii.max())
    low, high = whole.min(axis=(0, 1)) - pad, whole.max(axis=(0, 1)) + pad
    low, high = low - 0.06 * (high - low), high + 0.06 * (high - low)
    aspect = float(np.clip((high[0] - low[0]) / (high[1] - low[1]), 0.3, 2.5))
    size = np.maximum(high - low, [aspect * (high[1] - low[1]), 0.0])
    size[1] = max(size[1], size[0] / aspect)
    box = (0.5 * (low + high) - 0.5 * size, 0.5 * (low + high) + 0.5 * size)  # that aspect
    fig = _new_figure(3.6 * (aspect + len(zooms)) + 2.2, 5.2, subtitle)
    axes = fig.subplots(1, 1 + len(zooms), width_ratios=(aspect, *(1.0,) * len(zooms)))
    for ax, zoom in zip(axes, (None, *zooms), strict=True):
        # Shift per snapshot (collinear robots only): a few radii in a zoom, 0.25 L otherwise.
        spacing = 0.0 if not collinear else 0.25 if zoom is None else 3.0 * float(radii.max())
        shifts = np.array([0.0, -spacing]) * np.arange(snapshots)[:, None]
        _draw_robots(ax, [(positions[j] + shift, cmap(norm(tau[j])))
                          for j, shift in zip(idx, shifts, strict=True)],
                     radii, robot.arm_pairs)  # fmt: skip
        drop = spacing * tau * snapshots / (2.0 * np.pi)
        for nu in range(n_spheres):
            ax.plot(positions[:, nu, 0], positions[:, nu, 1] - drop, color="black", lw=0.8,
                    label="paths of the spheres" if nu == 0 and zoom is None else None)  # fmt: skip
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(r"lab-frame $x$ [$L$]")
        shift_note = f", shifted by -{spacing:.2g} per snapshot" if collinear else ""
        ax.set_ylabel(rf"lab-frame $y$ [$L$]{shift_note}")
        ax.xaxis.set_major_locator(MaxNLocator(5 if zoom is not None or aspect > 0.6 else 2))
        ax.grid(alpha=0.3)
        if zoom is None:
            ax.set_xlim(box[0][0], box[1][0])
            ax.set_ylim(box[0][1], box[1][1])
            ax.set_title("whole robot", fontsize=10)
            continue
        track = positions[:, zoom, :]
        lo, hi = track.min(axis=0), track.max(axis=0)
        if collinear:
            lo[1] -= spacing * (snapshots - 1)
        half = 0.5 * float(np.max(hi - lo)) + 2.0 * float(radii[zoom])
        mid = 0.5 * (lo + hi)
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        role = robot.sphere_roles.get(zoom)
        name = f"{role}, " if role else ""
        sx, sy = (_swing(track[:, i], extent) for i in (0, 1))
        ax.set_title(
            f"zoom on sphere {zoom} ({name}radius {radii[zoom]:.2g} $L$)\n"
            f"its swing: {sx:.2g} $L$ in $x$, {sy:.2g} $L$ in $y$",
            fontsize=10,
        )
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cmap),
        ax=list(axes),
        label=_TIME_LABEL,
        ticks=np.pi * np.arange(5) / 2,
        shrink=0.8,
    ).ax.set_yticklabels(["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])
    fig.legend(loc="outside lower center", fontsize=9)
    ratio = net / swing if swing > 0 else float("nan")
    if ratio < 0.05:
        comparison = (
            f"only {ratio:.2g} times the {swing:.3g} $L$ swing of sphere 0 in $x$: "
            "invisible at this scale"
        )
    else:
        comparison = f"{ratio:.2g} times the {swing:.3g} $L$ swing of sphere 0 in $x$"
    if bool(_turns(result)):  # the net motion is d and a turn, not 2 pi V
        net_text = (
            rf"net displacement per period $|d|$ = {net:.3g} $L$ and rotation "
            rf"$\Delta\alpha$ = {float(result.rotation):.3g} rad"
        )
        # the comparison in brief: with the rotation the full one is wider than the figure
        comparison = f"{ratio:.2g} times the swing of sphere 0 in $x$"
    else:
        net_text = rf"net displacement per period $2\pi V$ = {net:.3g} $L$"
    _title(
        fig,
        f"Robot over one period in the lab frame ({snapshots} snapshots, spheres to scale)\n"
        f"{net_text}, {comparison}",
    )
    return _save(fig, path)


def write_figures(
    result: SwimResult,
    robot: Robot,
    directory: str | os.PathLike[str],
    *,
    subtitle: str | None = None,
) -> list[Path]:
    """Write all figures of :data:`FIGURES` into ``directory`` (which must exist); return the
    files written."""
    directory = Path(directory)
    paths = [directory / name for name in FIGURES]
    for draw, file in zip((plot_stroke_loop, plot_time_series, plot_snapshots), paths, strict=True):
        draw(result, robot, file, subtitle=subtitle)
    return paths


#: A trajectory's circle is drawn whole up to this many times the extent of the path drawn;
#: a larger one only along the path.
_WHOLE_CIRCLE = 10.0


def plot_trajectory(
    traj: Trajectory,
    robot: Robot,
    path: str | os.PathLike[str] | None = None,
    *,
    subtitle: str | None = None,
) -> Figure:
    """The robot over ``M`` periods in the lab frame (:func:`vswim.trajectory`).

    The path of the body origin (sphere 0) is a black line; the robot is drawn, spheres to
    scale (``a_nu = (2 delta / 3) R_nu``, units of ``L``), at the start of every period,
    coloured by period; the period-end positions of the origin are dots, and for a robot that
    turns (:func:`vswim.trajectory.turns`) the circle they lie on (radius
    ``|d| / (2 |sin(dalpha / 2)|)``) is dashed: whole, with its centre, when it is at most
    ten times the size of the path drawn, else only its arc along the path.
    """
    poses = np.asarray(traj.poses)
    positions = np.asarray(traj.positions)
    origin = np.asarray(traj.origin)
    radii = np.asarray(robot.physical_radii())
    periods = poses.shape[0] - 1
    n = positions.shape[0] // periods
    cmap = mpl.colormaps[_PHASE_CMAP]
    fig = _new_figure(7.5, 7.0, subtitle)
    ax = fig.add_subplot()
    colours = [cmap(k / max(periods, 1)) for k in range(periods)]
    _draw_robots(ax, [(positions[k * n], colours[k]) for k in range(periods)], radii,
                 robot.arm_pairs)  # fmt: skip
    ax.plot(origin[:, 0], origin[:, 1], color="black", lw=0.8, label="path of sphere 0")
    ax.plot(poses[:, 0], poses[:, 1], "o", color="tab:red", ms=4, label="end of each period")
    radius = float(traj.radius)
    extent = max(float(np.max(np.ptp(positions.reshape(-1, 2), axis=0))), 1e-300)
    if np.isfinite(radius):
        centre = np.asarray(traj.centre)
        label = f"circle, radius {radius:.3g} $L$"
        if radius <= _WHOLE_CIRCLE * extent:
            angle = np.linspace(0.0, 2.0 * np.pi, 400)
        else:
            # a circle far larger than the path: only its arc along the path, so that the
            # view stays on the robot (its centre lies off the figure)
            start = float(np.angle(complex(*(poses[0, :2] - centre))))
            turned = float(traj.rotation) * periods
            margin = 0.25 * abs(turned) + extent / radius
            angle = start + np.linspace(min(0.0, turned) - margin, max(0.0, turned) + margin, 400)
            label += ", its arc (centre off the figure)"
        circle = centre[:, None] + radius * np.stack([np.cos(angle), np.sin(angle)])
        ax.plot(*circle, ls="--", color="tab:blue", lw=1.0, label=label)
        if radius <= _WHOLE_CIRCLE * extent:
            ax.plot(*centre, "+", color="tab:blue", ms=10)
        motion = rf"radius {radius:.3g} $L$"
    else:
        motion = "straight (no rotation beyond rounding)"
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(r"lab-frame $x$ [$L$]")
    ax.set_ylabel(r"lab-frame $y$ [$L$]")
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", ncol=3, fontsize=9)
    d = np.asarray(traj.displacement)
    _title(
        fig,
        f"{periods} periods in the lab frame: {motion}\n"
        rf"per period: rotation $\Delta\alpha$ = {float(traj.rotation):.3g} rad, "
        rf"displacement $|d|$ = {float(np.hypot(*d)):.3g} $L$",
    )
    return _save(fig, path)


def _stop_steps(loss: np.ndarray, grad_norm: np.ndarray) -> np.ndarray:
    """The last iterate at which each start moved: a start that has stopped repeats its row."""
    changed = (loss[1:] != loss[:-1]) | (grad_norm[1:] != grad_norm[:-1])
    steps = np.zeros(loss.shape[1], dtype=int)
    for b in range(loss.shape[1]):
        moved = np.flatnonzero(changed[:, b])
        steps[b] = moved[-1] + 1 if moved.size else 0
    return steps


def _log_panel(ax, series: np.ndarray, empty: str) -> None:
    """A log scale for ``series``, or (nothing positive to draw: a run that stops at its first
    iterate, a start exactly at its optimum) a linear axis that says ``empty`` instead."""
    if np.any(np.isfinite(series) & (series > 0)):
        ax.set_yscale("log")
        return
    ax.set_yticks([])
    ax.text(0.5, 0.5, empty, transform=ax.transAxes, ha="center", va="center", fontsize=9,
            color="dimgrey")  # fmt: skip


def plot_convergence(
    objective: np.ndarray,
    grad_norm: np.ndarray,
    path: str | os.PathLike[str] | None = None,
    *,
    best: int,
    converged: np.ndarray,
    failed: np.ndarray,
    label: str,
    origins: Sequence[str] | None = None,
    subtitle: str | None = None,
) -> Figure:
    """Convergence of every start of an optimisation, three panels against the step number.

    Args:
        objective: shape ``(steps + 1, B)``, the objective in natural units at every iterate of
            every start (``V / (eps^2 delta)`` or ``E / (eps^2 delta^2)``; not the loss, whose
            sign may be flipped).
        grad_norm: shape ``(steps + 1, B)``, the gradient norm of the scaled loss with respect
            to the unconstrained parameters.
        path: the PNG file to write (none without it: the figure is returned either way).
        best: index of the reported start (drawn thick).
        converged, failed: shape ``(B,)`` flags; each start's curve ends with a dot
            (converged), a cross (failed: frozen at its last feasible iterate) or a square
            (stopped by the step limit).
        label: the objective's symbol, in mathtext, for the axis labels.
        origins: a short description of each start (e.g. ``"configured"``, ``"random"``).
        subtitle: second title line.

    The panels: the objective itself; its distance ``|f_k - f_best|`` to the best final
    value on a log scale (how many digits each start has); the gradient norm on a log scale.
    """
    objective = np.asarray(objective, dtype=float)
    grad_norm = np.asarray(grad_norm, dtype=float)
    n_iter, n_starts = objective.shape
    stops = _stop_steps(objective, grad_norm)
    steps = np.arange(n_iter)
    final = float(objective[stops[best], best])
    gap = np.abs(objective - final)
    tiny = np.finfo(float).eps * max(abs(final), np.finfo(float).tiny)
    gap = np.where(gap > tiny, gap, np.nan)  # exactly the best value: not on a log scale

    fig = _new_figure(8.0, 9.0, subtitle)
    axes = fig.subplots(3, 1, sharex=True)
    colours = mpl.colormaps["tab10"]
    order = [b for b in range(n_starts) if b != best] + [best]  # best drawn on top
    ends = ["x" if failed[b] else "o" if converged[b] else "s" for b in range(n_starts)]
    for b in order:
        end = stops[b] + 1
        is_best = b == best
        colour = "black" if is_best else colours(b % 10)
        origin = f", {origins[b]}" if origins is not None else ""
        name = f"start {b}{origin}" + (" (best, reported)" if is_best else "")
        marker = ends[b]
        style = {"color": colour, "lw": 2.4 if is_best else 1.2, "alpha": 1.0 if is_best else 0.8}
        for ax, series in zip(axes, (objective, gap, grad_norm), strict=True):
            ax.plot(steps[:end], series[:end, b], label=name if ax is axes[0] else None, **style)
            ax.plot(steps[end - 1], series[end - 1, b], marker, color=colour, ms=7, mfc="none")
    axes[0].set_ylabel(label)
    axes[0].axhline(final, color="black", ls=":", lw=1.0)
    _log_panel(axes[1], gap, "every start is at the best final value at every step drawn")
    axes[1].set_ylabel(f"|{label} $-$ best final|")
    _log_panel(axes[2], grad_norm, "the gradient is zero at every step drawn")
    axes[2].set_ylabel("gradient norm\n(unconstrained parameters)")
    axes[2].set_xlabel("optimiser step")
    if n_iter == 1:  # every start stopped at step 0 (already optimal): one point each
        axes[2].set_xlim(-0.5, 0.5)
        axes[2].set_xticks([0])
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        if n_iter > 1:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    markers = [  # only the ends that some start has
        axes[0].plot([], [], m, color="grey", mfc="none", label=text)[0]
        for m, text in (("o", "converged"), ("s", "step limit"), ("x", "failed"))
        if m in ends
    ]
    handles, labels = axes[0].get_legend_handles_labels()
    curves = sorted(
        (i for i, h in enumerate(handles) if h not in markers),
        key=lambda i: int(labels[i].split()[1].rstrip(",")),  # by start number
    )
    fig.legend(
        [handles[i] for i in curves] + markers,
        [labels[i] for i in curves] + [m.get_label() for m in markers],
        loc="outside lower center",
        ncol=min(4, len(curves) + 1),
        fontsize=9,
    )
    axes[1].set_title(
        "distance to the best final value (a start exactly at it is not drawn: log scale)",
        fontsize=9, loc="right", color="dimgrey",
    )  # fmt: skip
    n_conv = int(np.sum(converged))
    _title(
        fig,
        f"Convergence of {n_starts} start{'s' if n_starts > 1 else ''} "
        f"({n_conv} converged, {int(np.sum(failed))} failed): best final {label} = {final:.7g}",
    )
    return _save(fig, path)


# --------------------------------------------------------------------------------------------
# Sweeps (vswim sweep): maps, lines and scatter plots over swept parameters
# --------------------------------------------------------------------------------------------


class SweepMark(NamedTuple):
    """A point marked on a sweep figure (e.g. one of the paper's extrema).

    Attributes:
        x, y: its coordinates on the figure's axes (``y`` is the value on a line plot).
        label: legend text.
        marker: a matplotlib marker (``"*"``, ``"v"``, ``"+"``, ...).
        colour: its face colour.
    """

    x: float
    y: float
    label: str
    marker: str = "*"
    colour: str = "gold"


def label_contours(ax: Axes, lines: ContourSet, fmt: str, *, margin: float = 0.04) -> None:
    """Label the lines of ``lines`` (drawn on ``ax``, whose scales and limits are set), each
    connected piece of each level once, at its point farthest from the edges of the axes, so
    that no label is clipped by an edge; a piece that never comes ``margin`` (a fraction of the
    axes) away from the edges is left unlabelled."""
    to_axes = ax.transData + ax.transAxes.inverted()
    points = []
    for path in lines.get_paths():
        vertices = np.asarray(path.vertices, dtype=float)
        starts = [0] if path.codes is None else list(np.flatnonzero(path.codes == MplPath.MOVETO))
        for a, b in zip(starts, [*starts[1:], len(vertices)], strict=True):
            piece = vertices[a:b]
            if piece.shape[0] < 2:
                continue
            where = to_axes.transform(piece)
            inside = np.min(np.concatenate([where, 1.0 - where], axis=1), axis=1)
            best = int(np.argmax(inside))
            if inside[best] >= margin:
                points.append((float(piece[best][0]), float(piece[best][1])))
    if points:
        ax.clabel(lines, fmt=fmt, fontsize=8, manual=points)


def _pi_ticks(axis, lo: float, hi: float) -> None:
    """Ticks at multiples of ``pi/12`` labelled as fractions of ``pi``, for angle axes."""
    names = {1: r"\pi/12", 2: r"\pi/6", 3: r"\pi/4", 4: r"\pi/3", 6: r"\pi/2", 8: r"2\pi/3",
             9: r"3\pi/4", 10: r"5\pi/6", 12: r"\pi"}  # fmt: skip
    picks = [k for k in names if lo - 1e-9 <= k * np.pi / 12 <= hi + 1e-9]
    if len(picks) < 3:
        return
    if len(picks) > 5:
        picks = [k for k in picks if k in (2, 3, 6, 9, 10)] or picks
    axis.set_ticks([k * np.pi / 12 for k in picks])
    axis.set_ticklabels([f"${names[k]}$" for k in picks])


def _plain_log_labels(axis, lo: float, hi: float) -> None:
    """Label a log axis spanning at most two decades with plain numbers (0.2, 0.5, 1, 2),
    minor ticks at 2 and 5 included, rather than powers of ten."""
    if hi / lo > 100.0:
        return

    def minor(v: float, _: object) -> str:
        text = f"{v:g}"
        return text if text.lstrip("0.")[:1] in ("2", "5") else ""

    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(FuncFormatter(minor))


def _robust_limit(z: np.ndarray, centre: float) -> float:
    """Half-width of a diverging colour scale: the 98th percentile of ``|z - centre|``, so
    that a few extreme points do not wash the map out."""
    dev = np.abs(z[np.isfinite(z)] - centre)
    if dev.size == 0:
        return 1.0
    limit = float(np.percentile(dev, 98.0))
    return limit if limit > 0 else float(max(dev.max(), 1e-12))


def plot_sweep_map(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    path: str | os.PathLike[str] | None = None,
    *,
    x_label: str,
    y_label: str,
    z_label: str,
    title: str,
    subtitle: str | None = None,
    x_log: bool = False,
    y_log: bool = False,
    x_angle: bool = False,
    y_angle: bool = False,
    centre: float | None = None,
    zero: np.ndarray | None = None,
    zero_label: str | None = None,
    marks: Sequence[SweepMark] = (),
) -> Figure:
    """A filled-contour map of ``z[j, i]`` at ``(x[i], y[j])`` with labelled contour lines.

    Args:
        x, y: the grid values of the two axes, increasing.
        z: the mapped quantity, shape ``(len(y), len(x))``; NaN where it is undefined
            (drawn grey, e.g. infeasible points).
        path: the PNG file to write (none without it: the figure is returned either way).
        x_label, y_label, z_label: axis and colour-bar labels (mathtext).
        title, subtitle: the figure's title lines.
        x_log, y_log: logarithmic axes.
        x_angle, y_angle: tick an angle axis at fractions of ``pi``.
        centre: a diverging colour scale centred here (e.g. 0 for a drift, 1 for a ratio)
            when ``z`` lies on both sides of it; otherwise (or ``None``) a sequential scale.
        zero: a field whose zero curve is drawn thick (default ``z`` itself when ``centre`` is
            0); ``zero_label`` its legend text.
        marks: points to mark (the paper's extrema, the sweep's own).
    """
    x, y, z = (np.asarray(a, dtype=float) for a in (x, y, z))
    fig = _new_figure(8.0, 6.4, subtitle)
    ax = fig.subplots()
    ax.set_facecolor("0.82")
    finite = z[np.isfinite(z)]
    if centre is not None and finite.size and not finite.min() < centre < finite.max():
        centre = None  # all on one side: a sequential scale shows more
    if centre is not None:
        limit = _robust_limit(z, centre)
        levels = np.asarray(MaxNLocator(20, symmetric=True).tick_values(-limit, limit)) + centre
        cmap = "RdBu_r"
    else:
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        levels = np.asarray(MaxNLocator(20).tick_values(lo, hi if hi > lo else lo + 1.0))
        cmap = "viridis"
    filled = ax.contourf(x, y, z, levels=levels, cmap=cmap, extend="both")
    if zero is None and centre == 0.0:
        zero = z
    # about eight labelled lines; none at 0 when the zero curve is drawn thick instead
    span = float(levels[-1] - levels[0])
    line_levels = [v for v in levels[:: max(1, len(levels) // 8)]
                   if zero is None or abs(v) > 1e-9 * span]  # fmt: skip
    lines = ax.contour(x, y, z, levels=line_levels, colors="k", linewidths=0.5)
    decimals = max(0, -math.floor(math.log10(float(levels[1] - levels[0]))))
    if zero is not None:
        zero = np.asarray(zero, dtype=float)
        if np.nanmin(zero) < 0 < np.nanmax(zero):
            ax.contour(x, y, zero, levels=[0.0], colors="k", linewidths=2.2)
            ax.plot([], [], "k", lw=2.2, label=zero_label or "zero curve")
    for mark in marks:
        own = mark.marker in ("+", "x", "P", "X")
        ax.plot(mark.x, mark.y, mark.marker, color=mark.colour, mec="k",
                ms=9 if own else 15, mew=1.0, label=mark.label)  # fmt: skip
    for log, axis, v in ((x_log, ax.xaxis, x), (y_log, ax.yaxis, y)):
        if log:
            (ax.set_xscale if axis is ax.xaxis else ax.set_yscale)("log")
            _plain_log_labels(axis, float(v[0]), float(v[-1]))
    if x_angle:
        _pi_ticks(ax.xaxis, float(x[0]), float(x[-1]))
    if y_angle:
        _pi_ticks(ax.yaxis, float(y[0]), float(y[-1]))
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(y[0], y[-1])
    label_contours(ax, lines, f"%.{decimals}f")
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    fig.colorbar(filled, ax=ax, label=z_label)
    if ax.get_legend_handles_labels()[0]:
        fig.legend(loc="outside lower center", ncol=2, fontsize=8.5)
    _title(fig, title)
    return _save(fig, path)


def plot_sweep_line(
    x: np.ndarray,
    curves: Sequence[tuple[np.ndarray, str]],
    path: str | os.PathLike[str] | None = None,
    *,
    x_label: str,
    y_label: str,
    title: str,
    subtitle: str | None = None,
    x_log: bool = False,
    x_angle: bool = False,
    reference: float | None = None,
    marks: Sequence[SweepMark] = (),
    levels: Sequence[tuple[float, str]] = (),
    y_log: bool = False,
) -> Figure:
    """A one-axis sweep: each ``(y, label)`` of ``curves`` against ``x`` (NaN breaks a curve),
    a dotted horizontal line at ``reference`` (e.g. 0 or 1), a dashed labelled one at each
    ``(value, label)`` of ``levels`` (a limit the curves tend to) and the ``marks``; ``y_log``
    for a log-log plot of differences that decay."""
    fig = _new_figure(8.0, 5.0, subtitle)
    ax = fig.subplots()
    for y, label in curves:
        ax.plot(x, y, lw=1.8, label=label)
    if reference is not None:
        ax.axhline(reference, color="k", ls=":", lw=1.0)
    for value, label in levels:
        ax.axhline(value, color="tab:red", ls="--", lw=1.2, label=label)
    for mark in marks:
        ax.plot(mark.x, mark.y, mark.marker, color=mark.colour, mec="k", ms=12, label=mark.label)
    if x_log:
        ax.set_xscale("log")
        _plain_log_labels(ax.xaxis, float(np.min(x)), float(np.max(x)))
    if y_log:
        ax.set_yscale("log")
    if x_angle:
        _pi_ticks(ax.xaxis, float(x[0]), float(x[-1]))
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=9)
    _title(fig, title)
    return _save(fig, path)


def plot_sweep_scatter(
    x: np.ndarray,
    y: np.ndarray,
    c: np.ndarray,
    path: str | os.PathLike[str] | None = None,
    *,
    x_label: str,
    y_label: str,
    c_label: str,
    title: str,
    subtitle: str | None = None,
    x_log: bool = False,
    y_log: bool = False,
    centre: float | None = None,
    marks: Sequence[SweepMark] = (),
) -> Figure:
    """A random sample: one dot per point at ``(x, y)`` coloured by ``c`` (NaN not drawn),
    on a diverging scale centred at ``centre`` or a sequential one."""
    x, y, c = (np.asarray(a, dtype=float) for a in (x, y, c))
    keep = np.isfinite(c)
    if centre is not None and keep.any() and not c[keep].min() < centre < c[keep].max():
        centre = None  # all on one side: a sequential scale shows more
    fig = _new_figure(8.0, 5.8, subtitle)
    ax = fig.subplots()
    if centre is not None:
        limit = _robust_limit(c, centre)
        norm = Normalize(centre - limit, centre + limit)
        cmap = "RdBu_r"
    else:
        norm, cmap = None, "viridis"
    size = float(np.clip(4e4 / max(int(keep.sum()), 1), 0.3, 30.0))
    dots = ax.scatter(x[keep], y[keep], c=c[keep], s=size, cmap=cmap, norm=norm, lw=0)
    for mark in marks:
        ax.plot(mark.x, mark.y, mark.marker, color=mark.colour, mec="k", ms=13, label=mark.label)
    for log, axis, v in ((x_log, ax.xaxis, x), (y_log, ax.yaxis, y)):
        if log:
            (ax.set_xscale if axis is ax.xaxis else ax.set_yscale)("log")
            _plain_log_labels(axis, float(np.min(v)), float(np.max(v)))
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    fig.colorbar(dots, ax=ax, label=c_label)
    if marks:
        fig.legend(loc="outside lower center", ncol=2, fontsize=8.5)
    _title(fig, title)
    return _save(fig, path)


def plot_curvature_map(
    robot: Robot,
    hydro: Any,
    stroke: FourierStroke,
    eps: float,
    path: str | os.PathLike[str] | None = None,
    *,
    direction: str = "x",
    optimum: FourierStroke | None = None,
    title: str | None = None,
) -> Figure:
    """The constraint-curvature map over the pair of shape coordinates where ``stroke``'s loop
    moves the robot most, with the loop (and the small-amplitude ``optimum``, if given) drawn
    on it; the colour is ``c . F_jk(q)`` (:func:`vswim.small_amplitude.curvature_map`), so a
    loop run anticlockwise over red moves the robot along ``+c``."""
    from vswim import small_amplitude

    f0 = np.asarray(small_amplitude.curvature(robot, hydro))
    c = np.asarray(small_amplitude.DIRECTIONS[direction])
    areas = np.asarray(small_amplitude.loop_areas(optimum if optimum is not None else stroke))
    weight = np.abs(np.einsum("c,cjk->jk", c, f0) * areas)
    j, k = np.unravel_index(int(np.argmax(np.triu(weight, 1))), weight.shape)
    q0 = np.asarray(robot.reference_shape(), dtype=float)
    tau = np.linspace(0.0, 2.0 * np.pi, 257)

    def loop(s: FourierStroke) -> np.ndarray:
        modes = np.arange(1, s.modes + 1)
        arg = np.outer(tau, modes)
        return q0 + eps * (np.cos(arg) @ np.asarray(s.cos).T + np.sin(arg) @ np.asarray(s.sin).T)

    loops = [loop(stroke)] + ([loop(optimum)] if optimum is not None else [])
    span = 1.6 * max(float(np.max(np.abs(x[:, [j, k]] - q0[[j, k]]))) for x in loops)
    span = max(span, 1e-3)
    grid_j = np.linspace(q0[j] - span, q0[j] + span, 41)
    grid_k = np.linspace(q0[k] - span, q0[k] + span, 41)
    values = small_amplitude.curvature_map(
        robot, (int(j), int(k)), (grid_j, grid_k), direction=direction, hydro=hydro
    )
    gain = {"x": "moves the robot along +x", "y": "moves the robot along +y",
            "rotation": "turns the robot anticlockwise"}[direction]  # fmt: skip
    caption = (
        f"{robot.title}, {getattr(hydro, 'name', hydro)} model; other coordinates at rest; "
        f"a loop run anticlockwise over red {gain}"
    )
    fig = _new_figure(6.4, 5.4, caption)
    ax = fig.add_subplot(1, 1, 1)
    limit = float(np.max(np.abs(values))) or 1.0
    mesh = ax.pcolormesh(
        grid_j, grid_k, values, cmap="RdBu_r", vmin=-limit, vmax=limit, shading="gouraud"
    )
    what = {"x": "motion along $x$", "y": "motion along $y$", "rotation": "rotation"}[direction]
    unit = "rad" if direction == "rotation" else "$L$"
    fig.colorbar(mesh, ax=ax, label=f"curvature $F_{{jk}}$ of the {what} [{unit} per unit area]")
    labels = robot.shape_labels
    ax.plot(*loops[0][:, [j, k]].T, color="black", lw=1.8, label="stroke")
    ax.annotate(
        "", xy=tuple(loops[0][8, [j, k]]), xytext=tuple(loops[0][0, [j, k]]),
        arrowprops={"arrowstyle": "->", "color": "black", "lw": 1.5},
    )  # fmt: skip
    if optimum is not None:
        ax.plot(*loops[1][:, [j, k]].T, color="tab:green", lw=1.4, ls="--",
                label="small-amplitude optimum")  # fmt: skip
    ax.plot(q0[j], q0[k], "k+", ms=10)
    ax.set_xlabel(f"{labels[j]} [{robot.shape_units[j]}]")
    ax.set_ylabel(f"{labels[k]} [{robot.shape_units[k]}]")
    ax.set_aspect("equal", adjustable="box")
    ax.legend(loc="upper right", fontsize=9)
    _title(fig, title or f"Constraint curvature of the {what} over ({labels[j]}, {labels[k]})")
    return _save(fig, path)
