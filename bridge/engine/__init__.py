"""skidder.bridge.engine: the MuJoCo twin (mujoco + skidder.analytic + the terrain room).

The MjSpec builder (`build`, `write_mjcf`), native rollouts (`simulate`) and the
linearisation of the engine model at equilibrium (`linearise`). Imports no viz.
docs/engine.md (its table 'The modules' says which private module does what), docs/twin.md.
"""

from . import _build, _ground, _linearise, _model, _monitor, _result, _rollout, _window
from ._build import *       # noqa: F401,F403  build: spec, equilibrium, tables; write_mjcf
from ._ground import *      # noqa: F401,F403  the ground under the wheels (bonded schedule)
from ._linearise import *   # noqa: F401,F403  level 1-2 cross-check: M, K, C, modes
from ._model import *       # noqa: F401,F403  EngineModel, EngineError, the model's constants
from ._monitor import *     # noqa: F401,F403  numerical failure told from honest motion
from ._result import *      # noqa: F401,F403  RunSpec, RolloutResult
from ._rollout import *     # noqa: F401,F403  native, chunked rollouts
from ._window import *      # noqa: F401,F403  the analysed window's statistics
from . import _seat, _shaker
from ._seat import *        # noqa: F401,F403  the operator's seat: stops and friction mapping
from ._shaker import *      # noqa: F401,F403  the seat alone on a shaker platform

__all__ = [name for mod in (_model, _build, _ground, _result, _rollout, _monitor, _window, _linearise)
           for name in mod.__all__]
__all__ += _seat.__all__ + _shaker.__all__
