"""skidder.viz: display of arrays: 3-D playbacks (meshcat, trimesh) and figures (matplotlib).

viz knows nothing of the engine: it takes plain numpy arrays and small frozen
dataclasses, and writes no files. Scenes: `Playback` + `BodyShape` ->
`playback_html` (one offline HTML page, as a string) or `serve` / `LiveViewer` (a
browser viewer on 127.0.0.1). Figures: ``plot_*`` functions return a matplotlib
Figure; `figure_bytes` renders it as PNG or SVG. See ``docs/viewer.md``.
"""

from . import _demo, _figures, _scene, _served, _util, _viewer
from . import _profile
from ._demo import *      # noqa: F401,F403  a synthetic playback for examples
from ._figures import *   # noqa: F401,F403  figures of the paper's kind
from ._scene import *     # noqa: F401,F403  meshcat scenes, offline playback pages
from ._served import *    # noqa: F401,F403  what a served page refuses, a bounded log
from ._util import *      # noqa: F401,F403  errors
from ._viewer import *    # noqa: F401,F403  the live viewer on 127.0.0.1
from ._profile import *   # noqa: F401,F403  measured terrain profiles: PSDs, coherence

__all__ = [name for mod in (_demo, _figures, _scene, _served, _util, _viewer) for name in mod.__all__] + list(_profile.__all__)

from . import _seatfig        # noqa: E402  the seat's figures (four-way comparison)
from ._seatfig import *       # noqa: F401,F403,E402
__all__ += _seatfig.__all__
