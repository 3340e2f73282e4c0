"""The scenario room's error: its own module, so that the obstacle parser (which raises
it) and `Scenario` (which stores the parser's SPECs) import each other in one direction."""

from __future__ import annotations

from skidder.analytic import SkidderError

__all__ = ["ScenarioError"]


class ScenarioError(SkidderError):
    """A scenario field is invalid; the message names the field, the value and what is expected."""
