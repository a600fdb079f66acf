"""Transitional: the report moved to :mod:`vswim.paper.report` (remove once the CLI imports it)."""

from vswim.paper.report import REPORT, write_report

__all__ = ["REPORT", "write_report"]
