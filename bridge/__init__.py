"""skidder.bridge: the engine side and the glue, in rooms with one job each.

- ``io``: atomic writes, JSON, npz with JSON metadata (numpy only)
- ``scenario``: `Scenario`, the one unit of engine work (analytic only)
- ``terrain``: two-track heightfields from a terrain PSD (numpy, analytic)
- ``engine``: the MuJoCo twin: MjSpec builder, rollouts, linearisation
- ``compare``: the engine against the linear model (levels 3 and 4)
- ``studies``: one scenario through the twin, optimisation, reproduction
- ``display``: results to skidder.viz, figures and playbacks to files
- ``cli``: the ``skidder`` command line (nothing imports it)

docs/architecture.md has the map and the rules a test enforces.
"""
