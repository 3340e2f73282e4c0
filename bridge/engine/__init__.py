"""skidder.bridge.engine: the MuJoCo twin (mujoco + skidder.analytic + the terrain room).

The MjSpec builder (`build`, `write_mjcf`), native rollouts (`simulate`) and the
linearisation of the engine model at equilibrium (`linearise`). Imports no viz.
docs/engine.md, docs/twin.md.
"""

from . import _linearise, _mjcf, _rollout
from ._linearise import *   # noqa: F401,F403  level 1-2 cross-check: M, K, C, modes
from ._mjcf import *        # noqa: F401,F403  the multibody built with mujoco.MjSpec
from ._rollout import *     # noqa: F401,F403  native, chunked rollouts

__all__ = [name for mod in (_mjcf, _rollout, _linearise) for name in mod.__all__]
