"""skidder.bridge.explorer: the live design explorer, a Bokeh page on 127.0.0.1.

Sliders for the suspension, tires, speed and terrain; on every move the linear
model's spectra, Table 4 rms, ISO 2631-1 exposure, modes and validity against the
loaded design; a background MuJoCo check of the current design with its 3-D
playback; export of the design as a parameter set. ``skidder explore`` serves it
(docs/explorer.md).
"""

from ._design import ExplorerError as ExplorerError, Control as Control, CONTROLS as CONTROLS
from ._design import Design as Design, Evaluation as Evaluation, evaluate as evaluate
from ._design import vehicle_model as vehicle_model, export_toml as export_toml
from ._design import engine_scenario as engine_scenario
from ._design import ParetoFront as ParetoFront, load_pareto as load_pareto
from ._design import pareto_point as pareto_point, parse_value as parse_value
from ._design import BAND_HZ as BAND_HZ, TENSILE_WARN as TENSILE_WARN
from ._engine import EngineJob as EngineJob, EngineState as EngineState
from ._engine import DEFAULT_ENGINE_DURATION_S as DEFAULT_ENGINE_DURATION_S
from ._server import ExplorerApp as ExplorerApp, serve as serve, HOST as HOST
from ._server import DEFAULT_PORT as DEFAULT_PORT

__all__ = ["ExplorerError", "Control", "CONTROLS", "Design", "Evaluation", "evaluate",
           "vehicle_model", "engine_scenario", "export_toml", "ParetoFront", "load_pareto", "pareto_point",
           "parse_value", "BAND_HZ", "TENSILE_WARN", "EngineJob", "EngineState",
           "DEFAULT_ENGINE_DURATION_S", "ExplorerApp", "serve", "HOST", "DEFAULT_PORT"]

from ._seat import SEAT_CONTROLS as SEAT_CONTROLS, SEAT_CHOICES as SEAT_CHOICES  # noqa: E402
from ._seat import seated_params as seated_params, seat_html as seat_html  # noqa: E402
from ._seat import engine_end_stops_html as engine_end_stops_html  # noqa: E402
__all__ += ["SEAT_CONTROLS", "SEAT_CHOICES", "seated_params", "seat_html", "engine_end_stops_html"]
from ._design import MeasuredTerrain as MeasuredTerrain, measured_terrain as measured_terrain  # noqa: E402
__all__ += ["MeasuredTerrain", "measured_terrain"]
