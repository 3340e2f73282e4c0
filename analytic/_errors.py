"""The one error family: every error of ours is a `SkidderError` (a ValueError).

Each kind names its field, the value and what was expected. Callers (the command
line above all) catch the type, never a module name or the words of a message.
"""

from __future__ import annotations

__all__ = ["SkidderError", "RecordError"]


class SkidderError(ValueError):
    """Base of every error skidder raises for bad input or an impossible request."""


class RecordError(SkidderError):
    """A record, its column map or its geometry is invalid; the message names the
    file, the column and the row where they apply."""
