"""ISO 2631-1 constants against the standard's numbers, typed here."""

from __future__ import annotations

from skidder import analytic


def test_nominal_bands_are_the_standards():
    # ISO 2631-1:1997 Sec. 6.4 / Annex A: 0.5-80 Hz for health, comfort and perception
    # (Wk, Wd, We, Wc, Wj), 0.1-0.5 Hz for motion sickness (Wf)
    assert dict(analytic.NOMINAL_BAND_HZ) == {"Wk": (0.5, 80.0), "Wd": (0.5, 80.0),
                                              "We": (0.5, 80.0), "Wc": (0.5, 80.0),
                                              "Wj": (0.5, 80.0), "Wf": (0.1, 0.5)}


def test_health_factors_are_the_standards():
    # ISO 2631-1 Sec. 7.2.3: k = 1.4, 1.4, 1 (health, seated); Sec. 8.2: 1, 1, 1 (comfort)
    assert dict(analytic.K_FACTORS) == {"health": (1.4, 1.4, 1.0), "comfort": (1.0, 1.0, 1.0)}
