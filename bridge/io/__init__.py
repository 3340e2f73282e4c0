"""skidder.bridge.io: atomic writes, JSON, npz with JSON metadata (numpy only)."""

from . import _io
from ._io import *  # noqa: F401,F403

__all__ = list(_io.__all__)
