"""skidder.bridge.display: results to skidder.viz, and the files they become.

Rollout scenes and playback pages, the engine-vs-analytic PSD figure, the analysis
figures; every file written atomically through skidder.bridge.io. docs/viewer.md.
"""

from . import _campaign, _figures, _playback, _rollout
from ._campaign import *   # noqa: F401,F403
from ._figures import *    # noqa: F401,F403
from ._playback import *   # noqa: F401,F403
from ._rollout import *    # noqa: F401,F403

__all__ = [name for mod in (_playback, _figures, _rollout, _campaign) for name in mod.__all__]
