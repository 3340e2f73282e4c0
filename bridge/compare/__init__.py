"""skidder.bridge.compare: the engine against the linear model, levels 3 and 4.

Welch spectra as the reference sees them, the confidence band, the same-realisation
error and its budget, the linear model's validity (tensile tire forces).
docs/twin.md.
"""

from . import _compare
from ._compare import *  # noqa: F401,F403

__all__ = list(_compare.__all__)
