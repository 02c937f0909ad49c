"""The live Foxglove server's error: one line saying what to do."""
from __future__ import annotations

from rtdb.errors import RtcosimError  # the one error tree's root (bottom layer)

__all__ = ["FoxgloveError"]


class FoxgloveError(RtcosimError):
    """The live server could not start (port taken, bad address, no system, SDK missing)."""

    exit_code = 2
