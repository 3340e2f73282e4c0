"""Errors, input checks and atomic file writes shared by the viz modules."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = ["VizError", "ViewerError", "as_array", "atomic_write"]


class VizError(ValueError):
    """Bad input to a viz function; the message names the argument, the value and
    what was expected."""


class ViewerError(VizError):
    """The live viewer cannot start (e.g. its port is taken); the message names
    the address and port."""


def as_array(name: str, value, *, ndim: int | None = None, shape: tuple | None = None,
             finite: bool = True) -> np.ndarray:
    """``value`` as a float array, checked; raises `VizError` naming ``name``.

    ``shape`` may hold ``None`` for free axes, e.g. ``(None, 7)``.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise VizError(f"{name}: expected an array of numbers, got {type(value).__name__}") from exc
    if ndim is not None and arr.ndim != ndim:
        raise VizError(f"{name}: expected a {ndim}-D array, got shape {arr.shape}")
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
            raise VizError(f"{name}: expected shape {want}, got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise VizError(f"{name}: expected finite values, got {int(np.sum(~np.isfinite(arr)))} non-finite")
    return arr


def atomic_write(path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it over
    ``path`` (``os.replace``), so a reader never sees a half-written file."""
    path = Path(path)
    if path.parent and not path.parent.is_dir():
        raise VizError(f"path: directory {str(path.parent)!r} does not exist")
    # a short fixed prefix: the temporary name fits wherever the final name does
    fd, tmp = tempfile.mkstemp(prefix=".~", suffix=path.suffix[-8:], dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
