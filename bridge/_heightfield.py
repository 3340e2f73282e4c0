"""Heightfield terrains for the engine twin.

Grid convention (shared by the MJCF builder, the synthesis and the viewer):
world x is the direction of travel, y to the left, z up. ``z_m[iy, ix]`` is the
elevation at ``x = x0_m + ix * dx_m``, ``y = y0_m + iy * dy_m`` (row 0 the -y
edge, as MuJoCo's hfield rows). Right wheels run at y = -T, left at y = +T.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Heightfield"]


@dataclass(frozen=True)
class Heightfield:
    """A regular elevation grid, m. ``meta`` records every generation parameter and the seed."""

    x0_m: float
    dx_m: float
    y0_m: float
    dy_m: float
    z_m: np.ndarray
    meta: dict = field(default_factory=dict)

    @property
    def x_m(self) -> np.ndarray:
        """(nx,) grid x coordinates, m."""
        return self.x0_m + self.dx_m * np.arange(self.z_m.shape[1])

    @property
    def y_m(self) -> np.ndarray:
        """(ny,) grid y coordinates, m."""
        return self.y0_m + self.dy_m * np.arange(self.z_m.shape[0])
