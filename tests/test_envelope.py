"""The twin across the operating envelope: every shipped terrain x 2-15 km/h x both vehicles
x both tire modes (skidder.bridge.studies.envelope_sweep; the table in docs/engine.md, 'Envelope').

Short runs (DURATION_S analysed after the ~25-30 s lead-in) keep the sweep within a few
minutes on two cores. What must hold:

- every run finishes: no EngineError (numerical failure), every output finite;
- bonded runs never leave the ground: lift-off exactly 0 by construction (the ground
  points are prescribed, there is no contact to open);
- bonded agreement with the analytic spectra, with tolerances from the Welch statistics
  of the short window (see the assertions).
"""

import pytest

from skidder.analytic import RIDE_CHANNELS as CHANNELS
from skidder.bridge.engine import ENERGY_LIMIT
from skidder.bridge.studies import envelope_sweep

pytestmark = [pytest.mark.engine, pytest.mark.slow]

DURATION_S = 24.0          # 9 Welch segments of 8 s at 75 % overlap: nu ~ 10 per bin
SEED = 7
IN_BAND_MIN = 0.90


@pytest.fixture(scope="module")
def rows():
    return envelope_sweep(duration_s=DURATION_S, seed=SEED, progress=False)


def test_every_run_finishes_with_finite_outputs(rows):
    assert len(rows) == 9 * 4 * 2
    for r in rows:
        for mode in ("bonded", "contact"):
            d = r[mode]
            assert d["finite"], (r["terrain"], r["speed_kmh"], r["vehicle"], mode)
            # honest motion stays far below the numerical-failure threshold
            assert d["peak_energy_ratio"] < ENERGY_LIMIT / 10, (r["terrain"], mode, d)


def test_bonded_tires_never_leave_the_ground(rows):
    for r in rows:
        assert r["bonded"]["lift_off"] == 0.0 and r["bonded"]["airborne_s"] == 0.0, r["terrain"]


def test_bonded_agrees_with_the_analytic_spectra(rows):
    # Band rms: the ratio's interval from the band power's dof (nu N_eff / 1.5,
    # skidder.bridge.compare.band_rms_interval) at the family-wise 5 % level over all
    # 72 cases x 3 channels (Bonferroni: two-sided q = 1 - 0.05/216 each); the 300 s
    # runs of tests/test_engine_rollout.py hold the issue's +-5 %.
    from skidder.bridge.compare import band_rms_interval  # noqa: F401  (documents the source)
    from scipy import stats
    n_checks = len(rows) * len(CHANNELS)
    q = 1 - 0.05 / n_checks
    z = stats.norm.ppf(1 - (1 - q) / 2) / stats.norm.ppf(0.975)
    for r in rows:
        b = r["bonded"]
        for ch in CHANNELS:
            lo, hi = b["interval"][ch]              # 95 % interval, widened to q
            lo_q, hi_q = 1 - z * (1 - lo), 1 + z * (hi - 1)
            assert lo_q <= b["ratio"][ch] <= hi_q, (r["terrain"], r["speed_kmh"], r["vehicle"],
                                                    ch, b["ratio"][ch], (lo_q, hi_q))
            # each bin has its own 95 % band (nu ~ 10), conservative for cosines with
            # fixed amplitudes; over ~157 bins the expected fraction is >= 95 % with a
            # binomial spread of ~2 %: the 90 % is >= 2.5 sigma below
            assert b["in_band"][ch] >= IN_BAND_MIN, (r["terrain"], r["speed_kmh"], r["vehicle"],
                                                      ch, b["in_band"][ch])
