"""``python -m skidder.bridge.cli``: the same as the ``skidder`` command."""

import sys

from skidder.bridge.cli import main

sys.exit(main())
