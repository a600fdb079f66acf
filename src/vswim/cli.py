"""Transitional: the command line moved to :mod:`vswim.app.cli` (remove once nothing imports
this module)."""

from vswim.app.cli import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.exit(main())
