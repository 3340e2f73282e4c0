"""Modules imported at their first use, not with skidder.analytic.

scipy.signal (and scipy.stats, scipy.interpolate, scipy.integrate, which it loads) takes
~0.6 s to import, most of what `skidder rollout` spent before the engine's first step:
the engine needs it only for the window's weighting filters, which can wait for it
(skidder.bridge.engine, `_window`), and the analysis after the run. A `LazyModule`
stands where the module's name stood (``signal.sosfilt(...)`` reads the same); the
import system's own locks make a first use from two threads at once import it once.
"""

from __future__ import annotations

import importlib

__all__ = ["LazyModule"]


class LazyModule:
    """The module ``name``, imported at the first attribute read (then held)."""

    def __init__(self, name: str):
        self._name = name
        self._module = None

    def __getattr__(self, attr: str):
        m = self._module
        if m is None:
            m = self._module = importlib.import_module(self._name)
        return getattr(m, attr)

    def __repr__(self) -> str:
        return f"LazyModule({self._name!r}, {'loaded' if self._module else 'not loaded'})"
