"""skidder.bridge.terrain: two-track heightfields synthesised from a terrain PSD, discrete
obstacles laid on them and the rolling-disc tire profile (numpy only).

The same cosines and cross-slope draws as the analytic input, laid on MuJoCo's
heightfield grid, with the traversed wheel path. docs/twin.md, 'Terrain'.
"""

from . import _heightfield, _obstacles
from . import _files
from ._heightfield import *  # noqa: F401,F403
from ._obstacles import *  # noqa: F401,F403
from ._files import *  # noqa: F401,F403  OpenCRG and CSV profiles in and out

__all__ = list(_heightfield.__all__) + list(_obstacles.__all__) + list(_files.__all__)

from . import _drive  # noqa: E402
from ._drive import *  # noqa: F401,F403,E402  a measured file as the engine's ground
__all__ += list(_drive.__all__)
