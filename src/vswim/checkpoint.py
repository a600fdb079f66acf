"""Transitional: checkpoints moved to :mod:`vswim.app.checkpoint` (remove once nothing imports
this module)."""

from vswim.app.checkpoint import (
    FORMAT,
    NAME,
    VERSION,
    CheckpointError,
    decode,
    encode,
    read,
    read_header,
    write,
)

__all__ = [
    "FORMAT",
    "NAME",
    "VERSION",
    "CheckpointError",
    "decode",
    "encode",
    "read",
    "read_header",
    "write",
]
