"""Shared by the tests that drive the command line in-process."""

import contextlib
import io

from vswim.app.cli import main


class Terminal(io.StringIO):
    """A text stream that says it is a terminal, so that progress bars draw into it."""

    def isatty(self) -> bool:
        return True


def run_cli(argv: list[str], *, tty: bool = False) -> tuple[int, str, str]:
    """``vswim ARGV`` in this process: ``(exit status, stdout, stderr)``; with ``tty``, stderr
    claims to be a terminal."""
    out, err = io.StringIO(), Terminal() if tty else io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()
