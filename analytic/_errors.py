"""The one error family: every error of ours is a `SkidderError` (a ValueError).

Each kind names its field, the value and what was expected. Callers (the command
line above all) catch the type, never a module name or the words of a message.
"""

from __future__ import annotations

import reprlib

__all__ = ["SkidderError", "RecordError", "quoted", "cut_message", "QUOTE_MAX", "MESSAGE_MAX"]

#: Characters of a value a message quotes: a value of megabytes must not be echoed whole.
QUOTE_MAX = 80
#: Characters of a whole message: the last guard, for values quoted without `quoted`.
MESSAGE_MAX = 1000


class SkidderError(ValueError):
    """Base of every error skidder raises for bad input or an impossible request."""


class RecordError(SkidderError):
    """A record, its column map or its geometry is invalid; the message names the
    file, the column and the row where they apply."""


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxtuple = 3, 8, 8, 8


def quoted(value, limit: int = QUOTE_MAX, *, tail: bool = False) -> str:
    """``repr(value)`` for a message, cut to about ``limit`` characters with its full
    length stated: a 50 MB name, or a list nested 900 deep, is shown by its first
    characters (containers through reprlib: never recursed into whole).

    ``quoted("x" * 100, 40)`` gives ``'xxxxxxxxxxxxxxxxxxxxx… (100 characters)`` (40 in all).
    ``tail``: keep the end of a string instead, ``…xxxx'`` (a path: its file name says most).
    """
    if isinstance(value, (str, bytes)):
        if len(value) <= limit:
            return repr(value)
        # cut before repr: repr of a 50 MB string would itself be 50 MB
        if tail:
            return "…" + repr(value[-max(limit - 3, 1):])[1:]
        suffix = f"… ({len(value):,} characters)"
        return repr(value[:max(limit - len(suffix) - 1, 8)])[:-1] + suffix
    text = _REPR.repr(value)
    if len(text) > limit:
        return text[:max(limit - 3, 1)] + "…"
    return text


def cut_message(text: str, limit: int = MESSAGE_MAX) -> str:
    """``text`` on one line, at most about ``limit`` characters (the rest said, not shown)."""
    text = " ".join(str(text).split("\n")) if "\n" in str(text) else str(text)
    if len(text) <= limit:
        return text
    return text[:limit] + f"... ({len(text) - limit:,} more characters)"
