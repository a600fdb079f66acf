"""The documentation site builds offline with every warning an error (make docs)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_docs_site_builds_strictly(tmp_path):
    """mkdocs --strict fails on a broken link, a missing page or a docstring mkdocstrings cannot
    read (a documented parameter that is not in the signature, one without a type)."""
    site = tmp_path / "site"
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT, capture_output=True, text=True, env={"NO_MKDOCS_2_WARNING": "1", "PATH": ""},
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    pages = sorted(p.relative_to(site).as_posix() for p in site.rglob("index.html"))
    assert "index.html" in pages and "model/index.html" in pages
    assert "reproduction/index.html" in pages and "api/robots/index.html" in pages
    home = (site / "index.html").read_text(encoding="utf-8")
    assert "make test" in home  # the README is the home page
    api = (site / "api" / "small_amplitude" / "index.html").read_text(encoding="utf-8")
    assert "best_at_power" in api  # generated from the docstrings
