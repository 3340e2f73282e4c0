"""skidder.bridge.campaign: many rollouts on dask.distributed, one tidy table, the answers.

A campaign file (`load_spec`) names the axes; `CampaignSpec.runs` expands them to one
`Scenario` each, seeded from the campaign seed and the run's coordinates;
`run_campaign` runs them on an embedded LocalCluster or a given scheduler and writes
the Parquet table, resuming where a previous run stopped; `campaign_report` turns
the table into the validity map, the paired design changes with confidence intervals
and the spread of Table 4 over the Eq. 10 draws (arrays and a summary; the figures
are skidder.bridge.display's). docs/campaigns.md.
"""

from . import _report, _runner, _spec, _table
from ._report import *   # noqa: F401,F403
from ._runner import *   # noqa: F401,F403
from ._spec import *     # noqa: F401,F403
from ._table import *    # noqa: F401,F403

__all__ = [name for mod in (_spec, _runner, _table, _report) for name in mod.__all__]

from . import _seatcols       # noqa: E402  linear columns at the seat interface (issue 28)
from ._seatcols import *      # noqa: F401,F403,E402
__all__ += _seatcols.__all__
