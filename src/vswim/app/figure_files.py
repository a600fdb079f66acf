"""The file names of the figures a run writes, apart from :mod:`vswim.app.plots` so that what
names them does not import matplotlib (about 0.35 s): it is imported only to draw."""

from __future__ import annotations

__all__ = ["CONVERGENCE", "CURVATURE", "FIGURES", "TRAJECTORY"]

#: File names written by :func:`vswim.app.plots.write_figures`.
FIGURES: tuple[str, ...] = ("stroke_loop.png", "time_series.png", "snapshots.png")
#: File name of the convergence figure written by ``vswim run``
#: (:func:`vswim.app.plots.plot_convergence`).
CONVERGENCE = "convergence.png"
#: File name of the many-period figure of ``vswim evaluate --periods``
#: (:func:`vswim.app.plots.plot_trajectory`).
TRAJECTORY = "trajectory.png"
#: File name of the curvature map of a free Fourier stroke
#: (:func:`vswim.app.plots.plot_curvature_map`).
CURVATURE = "curvature.png"
