"""skidder.analytic: the linear reference (numpy and scipy only).

Parameters, the 3-DOF and 13-DOF ride models, terrain excitation, frequency
response and spectra, ISO 2631-1 exposure, accelerometer records, terrain
identification, the batch evaluator and the sensitivity studies. Units SI; PSDs
one-sided per Hz. Every error is a `SkidderError` (a ValueError).

Each private module lists its public names in ``__all__``; this package
re-exports exactly those (docs/architecture.md).
"""

from . import (_batch, _errors, _exposure, _identify, _iso2631, _json, _models, _params,
               _recfile, _recsynth, _response, _ride, _sensitivity, _terrain, _welch)
from . import _seat, _seatride
from . import _profile
from ._errors import *        # noqa: F401,F403  SkidderError, RecordError
from ._lazy import *          # noqa: F401,F403  scipy.signal & co. imported at first use
from ._json import *          # noqa: F401,F403  strict JSON (no NaN)
from ._params import *        # noqa: F401,F403  parameter sets (TOML with provenance)
from ._models import *        # noqa: F401,F403  M, C, K, CF, KF from the Appendix rows
from ._response import *      # noqa: F401,F403  modes, H(jw), output PSDs, tire forces
from ._terrain import *       # noqa: F401,F403  G(n), the two-track wheel input
from ._ride import *          # noqa: F401,F403  Table 4's seat z / pitch / roll
from ._iso2631 import *       # noqa: F401,F403  weightings, VDV, MTVV, a_v, A(8), EU class
from ._welch import *         # noqa: F401,F403  Welch PSDs, dof, band, expectation
from ._recfile import *       # noqa: F401,F403  record files, column maps, geometry
from ._exposure import *      # noqa: F401,F403  Eqs. (6), (7), (16); exposure summary
from ._recsynth import *      # noqa: F401,F403  records made by the linear model
from ._identify import *      # noqa: F401,F403  terrain identification (Eqs. 14-17)
from ._batch import *         # noqa: F401,F403  many designs at once
from ._sensitivity import *   # noqa: F401,F403  Table 5, Sobol indices
from ._seat import *          # noqa: F401,F403  the operator's seat and occupant
from ._seatride import *      # noqa: F401,F403  exposure at the seat-occupant interface
from ._profile import *       # noqa: F401,F403  measured profiles: PSD, fit, ISO 8608, coherence

__all__ = [name for mod in (_errors, _json, _params, _models, _response, _terrain, _ride, _iso2631,
                            _welch, _recfile, _exposure, _recsynth, _identify, _batch,
                            _sensitivity)
           for name in mod.__all__]
__all__ += _seat.__all__ + _seatride.__all__

from . import _seatclass      # noqa: E402  the standards' seat tests (classes, SEAT, damping)
from ._seatclass import *     # noqa: F401,F403,E402
__all__ += _seatclass.__all__
__all__ += _profile.__all__

from . import _seatbatch      # noqa: E402  exposure at the seat interface, many designs at once
from ._seatbatch import *     # noqa: F401,F403,E402
__all__ += _seatbatch.__all__
from . import _measured       # noqa: E402  a measured surface's four-wheel input
from ._measured import *      # noqa: F401,F403,E402
__all__ += _measured.__all__

from . import _seatrun        # noqa: E402  a seat's time run with stops and friction: SeatStats
from ._seatrun import *       # noqa: F401,F403,E402
__all__ += _seatrun.__all__

from . import _segwelch       # noqa: E402  Welch and detrend of a long profile in bounded memory
from ._segwelch import *      # noqa: F401,F403,E402
__all__ += _segwelch.__all__
