"""Every notebook (a jupytext percent-format .py in notebooks/) runs top to bottom as a real
notebook: converted by jupytext and executed cell by cell in a Jupyter kernel by nbclient, as
`make notebooks` opens it, with the kernel's own (inline) matplotlib backend; every cell that
draws a figure shows it inline as an image. The quickstart also runs as a plain script."""

import os
import re
import subprocess
import sys
from pathlib import Path

import jax
import jupytext
import nbclient
import pytest

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.py"))

#: A cell that draws: a vswim.app.plots figure as its last statement (a Figure, shown inline),
#: or a pyplot figure shown with plt.show().
FIGURE_CELL = re.compile(r"^(plots\.plot_\w+\(|plt\.show\(\))", re.MULTILINE)


def _share_compile_cache(monkeypatch) -> None:
    """Let the notebook's process use the suite's compile cache (conftest.py)."""
    cache = jax.config.jax_compilation_cache_dir
    if cache:
        monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", cache)
        monkeypatch.setenv("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")


def test_there_are_notebooks():
    assert {p.stem for p in NOTEBOOKS} >= {"quickstart", "explore"}


def test_notebooks_choose_no_backend():
    for notebook in NOTEBOOKS:
        text = notebook.read_text()
        assert "matplotlib.use(" not in text, notebook.name
        assert "savefig(" not in text, f"{notebook.name}: figures are shown inline, not written"


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_in_a_kernel_and_shows_its_figures(notebook, tmp_path, monkeypatch):
    _share_compile_cache(monkeypatch)
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend, as in Jupyter
    nb = jupytext.read(notebook)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # raises CellExecutionError, with the traceback, if a cell fails
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    images = [
        sum("image/png" in out.get("data", {}) for out in cell.get("outputs", [])) for cell in code
    ]
    for cell, n in zip(code, images, strict=True):
        if FIGURE_CELL.search(cell.source):
            assert n >= 1, f"{notebook.name}: a figure cell showed no image:\n{cell.source}"
    expected = sum(bool(FIGURE_CELL.search(cell.source)) for cell in code)
    assert sum(images) == expected, f"{notebook.name}: {sum(images)} images, {expected} figures"
    assert not list(tmp_path.iterdir()), "a notebook wrote files into its working directory"


def test_quickstart_runs_as_a_script(tmp_path, monkeypatch):
    _share_compile_cache(monkeypatch)
    monkeypatch.setenv("MPLBACKEND", "Agg")  # no display: plt.show() does nothing
    out = subprocess.run(
        [sys.executable, str(NOTEBOOKS[0].parent / "quickstart.py")],
        cwd=tmp_path, env=os.environ.copy(), capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
