"""The figures as a reader meets them (vswim.app.plots, vswim.paper.report): a run that stops at
its first iterate still draws and finishes; plot functions return a matplotlib Figure and write
a file only when given a path; titles of at most two lines; stroke loops drawn from the Fourier
stroke, not through the samples; legends that list only what is drawn; contour and tick labels
that neither leave the axes nor collide; a whole-robot panel that its robot fills."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Text

import vswim
from _cli import run_cli
from vswim import analytic
from vswim.app import plots
from vswim.paper import report
from vswim.stroke import synthesise


@pytest.mark.parametrize(
    "text", ["", "[stroke]\neps = 0.9\n"], ids=["empty config", "only [stroke] eps"]
)
def test_a_run_that_stops_at_step_0_draws_and_finishes(tmp_path, text):
    """Every key is optional: the default problem starts at its optimum (the paper's stroke at
    theta = pi/2 maximises the drift), so the optimiser stops at step 0 with one iterate."""
    config = tmp_path / "c.toml"
    config.write_text(text)
    status, out, err = run_cli(["run", str(config), "--out", str(tmp_path / "o")])
    assert status == 0, out + err
    assert "Traceback" not in err
    payload = json.loads((tmp_path / "o" / "result.json").read_text())
    assert payload["history"]["steps_taken"] == 0
    for name in (*plots.FIGURES, plots.CONVERGENCE, "result.npz"):
        assert (tmp_path / "o" / name).stat().st_size > 1000, name


def _all_axes(fig: Figure):
    return [ax for f in (fig, *fig.subfigs) for ax in f.axes]


def _titles(fig: Figure) -> list[str]:
    return [f._suptitle.get_text() for f in (fig, *fig.subfigs) if f._suptitle is not None]


def _texts(fig: Figure) -> list[str]:
    return [t.get_text() for t in fig.findobj(Text)]


@pytest.fixture(scope="module")
def period():
    """One period of the paper's fastest V-robot (Phi = pi/2: a narrow robot)."""
    robot = vswim.VRobot(np.pi / 2, analytic.RHO_MAX_DRIFT, 0.01)
    return vswim.simulate(robot, vswim.harmonic_stroke(np.pi / 2), eps=0.1, hydro="rpy",
                          samples=32), robot  # fmt: skip


def test_plots_return_a_figure_and_write_only_when_given_a_path(period, tmp_path, monkeypatch):
    result, robot = period
    monkeypatch.chdir(tmp_path)
    for draw in (plots.plot_stroke_loop, plots.plot_time_series, plots.plot_snapshots):
        fig = draw(result, robot, subtitle="the run; its parameters")
        assert isinstance(fig, Figure)
        assert not list(tmp_path.iterdir()), f"{draw.__name__} wrote a file without a path"
        png = fig._repr_png_()  # what a notebook shows inline, whatever the backend
        assert png.startswith(b"\x89PNG")
        draw(result, robot, tmp_path / "f.png", subtitle="the run; its parameters")
        assert (tmp_path / "f.png").read_bytes() == png  # the file is what the notebook shows
        (tmp_path / "f.png").unlink()
        titles = _titles(fig)
        assert len(titles) == 1 and titles[0].count("\n") <= 1, titles
        assert "the run; its parameters" in _texts(fig)  # the subtitle: a caption


def test_a_title_has_at_most_two_lines():
    with pytest.raises(ValueError, match="two lines"):
        plots._title(plots._new_figure(4.0, 3.0), "one\ntwo\nthree")


def test_stroke_loop_is_the_fourier_stroke_drawn_densely():
    """Six modes sampled at 16 phases: the loop is drawn through the stroke itself."""
    robot = vswim.VRobot(1.2, 0.3, 0.01)
    rng = np.random.default_rng(0)
    stroke = vswim.FourierStroke(
        cos=0.3 * rng.normal(size=(2, 6)), sin=0.3 * rng.normal(size=(2, 6))
    )
    result = vswim.simulate(robot, stroke, eps=0.05, hydro="rpy", samples=16)
    fig = plots.plot_stroke_loop(result, robot)
    line = fig.axes[0].lines[0]
    drawn = np.column_stack([line.get_xdata(), line.get_ydata()])
    exact = np.asarray(synthesise(robot.reference_shape(), stroke, 0.05, plots._DENSE).q)
    assert drawn.shape[0] == plots._DENSE + 1  # closed
    np.testing.assert_allclose(drawn[:-1], exact, rtol=0, atol=1e-12)
    np.testing.assert_allclose(drawn[::45][:16], np.asarray(result.shape), atol=1e-12)


def _legend_texts(fig: Figure) -> list[str]:
    return [t.get_text() for f in (fig, *fig.subfigs) for leg in f.legends for t in leg.texts]


@pytest.mark.parametrize(
    ("converged", "failed", "shown"),
    [
        ([True, True], [False, False], {"converged"}),
        ([True, False], [False, False], {"converged", "step limit"}),
        ([False, False], [True, False], {"failed", "step limit"}),
    ],
)
def test_convergence_legend_lists_only_the_ends_drawn(converged, failed, shown):
    objective = np.array([[0.1, 0.2], [0.3, 0.25], [0.31, 0.26]])
    grad = np.array([[1.0, 1.0], [1e-3, 1e-1], [1e-9, 1e-2]])
    fig = plots.plot_convergence(
        objective, grad, best=0, converged=np.array(converged), failed=np.array(failed),
        label="$f$",
    )  # fmt: skip
    ends = set(_legend_texts(fig)) & {"converged", "step limit", "failed"}
    assert ends == shown


def test_convergence_of_a_single_iterate_draws():
    """All starts stopped at step 0 at the same value: nothing positive for the log panels."""
    fig = plots.plot_convergence(
        np.array([[0.5, 0.5]]), np.array([[0.0, 0.0]]), best=1,
        converged=np.array([True, True]), failed=np.array([False, False]), label="$f$",
    )  # fmt: skip
    assert fig._repr_png_().startswith(b"\x89PNG")
    texts = _texts(fig)
    assert "every start is at the best final value at every step drawn" in texts
    assert "the gradient is zero at every step drawn" in texts


def _inside(inner, outer, slack: float = 1.0) -> bool:
    return (inner.x0 >= outer.x0 - slack and inner.x1 <= outer.x1 + slack
            and inner.y0 >= outer.y0 - slack and inner.y1 <= outer.y1 + slack)  # fmt: skip


def test_contour_labels_stay_inside_the_map():
    Phi = np.linspace(np.pi / 6, 5 * np.pi / 6, 121)
    rho = np.logspace(-2, 1, 121)
    u = np.asarray(analytic.U(Phi[None, :], rho[:, None]))
    fig = plots.plot_sweep_map(
        Phi, rho, u, x_label="x", y_label="y", z_label="z", title="t", x_angle=True, y_log=True,
        centre=0.0,
    )  # fmt: skip
    fig._repr_png_()  # lay out and draw
    ax = _all_axes(fig)[0]
    renderer = fig.canvas.get_renderer()
    labels = [t for t in ax.texts if t.get_text()]
    assert len(labels) >= 6
    box = ax.get_window_extent(renderer)
    for label in labels:
        assert _inside(label.get_window_extent(renderer), box), label.get_text()


def test_report_u_map_ticks_do_not_collide_and_legends_are_mathtext(tmp_path, monkeypatch):
    drawn = []
    monkeypatch.setattr(report, "_save", lambda fig, path: drawn.append(fig))
    report._u_map(tmp_path / "U_map.png", quick=True)
    (fig,) = drawn
    fig.canvas.draw()
    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer) for t in ax.get_xticklabels() if t.get_text()]
    for a, b in itertools.pairwise(boxes):
        assert a.x1 + 4 < b.x0, "x tick labels collide"
    legend = ax.get_legend()
    assert all("$" in t.get_text() for t in legend.texts)
    box = ax.get_window_extent(renderer)
    for label in ax.texts:
        assert _inside(label.get_window_extent(renderer), box), label.get_text()


def test_snapshots_whole_robot_panel_fits_its_robot(period):
    """The panel of the whole robot takes the shape of what it draws: narrow for the
    Phi = pi/2 V (arms across the swimming direction), not a square mostly empty."""
    result, robot = period
    fig = plots.plot_snapshots(result, robot)
    fig._repr_png_()
    axes = {ax.get_title(): ax for ax in _all_axes(fig) if ax.get_title()}
    whole = axes.pop("whole robot")
    zoom = next(iter(axes.values()))
    assert whole.get_position().width < 0.45 * zoom.get_position().width
    (y0, y1), positions = whole.get_ylim(), np.asarray(result.positions)
    assert np.ptp(positions[..., 1]) > 0.8 * (y1 - y0)
