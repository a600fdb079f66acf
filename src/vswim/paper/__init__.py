"""The seed paper reproduced: every numeric claim recomputed (:mod:`vswim.paper.claims`) and
the report ``docs/reproduction.md`` with its figures (:mod:`vswim.paper.report`), written by
``vswim reproduce``."""
