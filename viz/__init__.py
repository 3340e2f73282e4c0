"""Display of arrays: 3-D playbacks (meshcat, trimesh) and figures (matplotlib).

viz knows nothing of the engine: it takes plain numpy arrays and small frozen
dataclasses. Scenes: `Playback` + `BodyShape` -> `write_playback_html` (one
offline HTML file) or `serve` / `LiveViewer` (a browser viewer on 127.0.0.1).
Figures: ``plot_*`` functions return a matplotlib Figure and optionally save
PNG or SVG. See ``docs/viewer.md``.
"""

from ._demo import demo_playback as demo_playback
from ._figures import (
    plot_identification as plot_identification,
    plot_modes as plot_modes,
    plot_pareto as plot_pareto,
    plot_psd_comparison as plot_psd_comparison,
    plot_spectra as plot_spectra,
    plot_terrain_psds as plot_terrain_psds,
    save_figure as save_figure,
)
from ._scene import (
    BodyShape as BodyShape,
    Playback as Playback,
    exaggerate_poses as exaggerate_poses,
    playback_html as playback_html,
    resample_poses as resample_poses,
    terrain_mesh as terrain_mesh,
    write_playback_html as write_playback_html,
)
from ._util import ViewerError as ViewerError, VizError as VizError
from ._viewer import LiveViewer as LiveViewer, serve as serve

__all__ = [
    # scenes
    "BodyShape",
    "Playback",
    "write_playback_html",
    "playback_html",
    "LiveViewer",
    "serve",
    "terrain_mesh",
    "resample_poses",
    "exaggerate_poses",
    "demo_playback",
    # figures
    "plot_psd_comparison",
    "plot_spectra",
    "plot_terrain_psds",
    "plot_modes",
    "plot_pareto",
    "plot_identification",
    "save_figure",
    # errors
    "VizError",
    "ViewerError",
]
