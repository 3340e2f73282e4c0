"""Errors and input checks shared by the viz modules."""

from __future__ import annotations

import numpy as np

from skidder.analytic import SkidderError

__all__ = ["VizError", "ViewerError", "PortInUseError"]


class VizError(SkidderError):
    """Bad input to a viz function; the message names the argument, the value and
    what was expected."""


class ViewerError(VizError):
    """The live viewer cannot start or is closed; the message names the address and port."""


class PortInUseError(ViewerError):
    """The viewer's port is taken on 127.0.0.1."""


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
