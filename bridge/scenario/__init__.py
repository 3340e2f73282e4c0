"""skidder.bridge.scenario: the one unit of engine work, a frozen serialisable `Scenario`.

Imports skidder.analytic only: the command line builds one without loading the engine.
"""

from . import _scenario
from ._scenario import *  # noqa: F401,F403

__all__ = list(_scenario.__all__)
