"""Standard JSON: no NaN or infinity (strict parsers and a browser's JSON.parse refuse them)."""

from __future__ import annotations

import json

import numpy as np

__all__ = ["strict_json", "finite_or_none"]


def finite_or_none(obj):
    """``obj`` with every non-finite float (numpy's included) as None, containers walked;
    numpy arrays become lists."""
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return finite_or_none(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj


def strict_json(obj, **kwargs) -> str:
    """``json.dumps`` of `finite_or_none(obj)` with ``allow_nan=False``: a missing value
    is null (say beside it why, where it is not obvious). ``kwargs`` go to json.dumps."""
    return json.dumps(finite_or_none(obj), allow_nan=False, **kwargs)
