"""skidder.bridge.io: output paths checked before the work, atomic writes, JSON, npz with
JSON metadata (numpy only)."""

from . import _io, _outpath
from ._io import *       # noqa: F401,F403
from ._outpath import *  # noqa: F401,F403

__all__ = [*_io.__all__, *_outpath.__all__]
