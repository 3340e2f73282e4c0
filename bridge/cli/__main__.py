"""``python -m skidder.bridge.cli``: the same as the ``skidder`` command."""

from skidder.bridge.cli import run

run()
