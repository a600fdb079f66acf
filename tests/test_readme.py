"""The README's library example runs and type-checks, as a user would paste it."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.fixture(scope="module")
def example(tmp_path_factory) -> Path:
    """The README's Python blocks, one after the other, as one script."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) >= 2
    path = tmp_path_factory.mktemp("readme") / "example.py"
    path.write_text("".join(blocks))
    return path


def test_the_example_runs(example):
    done = subprocess.run(
        [sys.executable, str(example)], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr


def test_the_example_type_checks(example):
    mypy = pytest.importorskip("mypy.api")
    # mypy's own cache of the project (`make test` has just checked src into it): what the
    # example imports is read back if unchanged, and only the example is checked afresh
    cache = README.parent / ".mypy_cache"
    stdout, stderr, status = mypy.run([str(example), "--cache-dir", str(cache)])
    assert status == 0, stdout + stderr
