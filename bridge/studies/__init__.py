"""skidder.bridge.studies: questions answered with the models: one scenario through the
twin and the linear model (`run_twin`), its obstacle passages measured three ways
(`passage_analysis`), the Pareto optimisation
(Eq. 20, Table 6, engine confirmation), the reproduction of the paper's tables, and
records made by the engine. docs/optimisation.md, docs/reproduction.md.
"""

from . import _engine_record, _envelope, _optimize, _passage, _reproduce, _twin
from ._engine_record import *  # noqa: F401,F403
from ._envelope import *       # noqa: F401,F403
from ._optimize import *       # noqa: F401,F403
from ._passage import *        # noqa: F401,F403
from ._reproduce import *      # noqa: F401,F403
from ._twin import *           # noqa: F401,F403

__all__ = [name for mod in (_twin, _passage, _envelope, _optimize, _reproduce, _engine_record) for name in mod.__all__]

from . import _seatdesign      # noqa: E402  the design question: seat with axle (issue 28)
from ._seatdesign import *     # noqa: F401,F403,E402
__all__ += _seatdesign.__all__
from . import _terrain_file  # noqa: E402
from ._terrain_file import *  # noqa: F401,F403,E402  a scenario over a terrain file
__all__ += _terrain_file.__all__
