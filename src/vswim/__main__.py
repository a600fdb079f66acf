"""``python -m vswim``: the ``vswim`` command line (the same as the ``vswim`` script)."""

import sys

from vswim.app.cli import main

if __name__ == "__main__":
    sys.exit(main())
