"""Shared by the tests that drive the command line in-process."""

import contextlib
import io

from vswim.app.cli import main


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``vswim ARGV`` in this process: ``(exit status, stdout, stderr)``."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()
