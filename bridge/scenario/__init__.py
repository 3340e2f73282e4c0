"""skidder.bridge.scenario: the one unit of engine work, a frozen serialisable `Scenario`,
and the obstacle SPEC language it stores (`parse_obstacle`).

Imports skidder.analytic only: the command line builds one without loading the engine.
"""

from . import _errors, _obstacles, _scenario
from ._errors import *  # noqa: F401,F403
from ._obstacles import *  # noqa: F401,F403
from ._scenario import *  # noqa: F401,F403

__all__ = list(_errors.__all__) + list(_scenario.__all__) + list(_obstacles.__all__)
