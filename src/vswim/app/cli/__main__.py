"""``python -m vswim.app.cli``: the ``vswim`` command line."""

import sys

from vswim.app.cli import main

sys.exit(main())
