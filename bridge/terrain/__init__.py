"""skidder.bridge.terrain: two-track heightfields synthesised from a terrain PSD (numpy only).

The same cosines and cross-slope draws as the analytic input, laid on MuJoCo's
heightfield grid, with the traversed wheel path. docs/twin.md, 'Terrain'.
"""

from . import _heightfield
from ._heightfield import *  # noqa: F401,F403

__all__ = list(_heightfield.__all__)
