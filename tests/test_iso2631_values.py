"""ISO 2631-1 constants against the standard's numbers, typed here."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_daily_exposure_defaults_to_the_papers_four_hours():
    # the paper's Eq. (19) is evaluated at T_e = 4 h: A(8) = a sqrt(4/8)
    # (round-off only: 1e-15)
    assert analytic.a8_eq19(1.0) == pytest.approx(0.5 ** 0.5, rel=1e-15)
    assert analytic.a8_eu(0.1, 0.2, 0.25) == pytest.approx(1.4 * 0.2 * 0.5 ** 0.5, rel=1e-15)


def test_mtvv_of_a_one_sample_window_is_the_peak():
    # a running rms over one sample is |x| itself: MTVV = max |x| (sqrt of a square: 1e-15)
    x = [0.3, -1.7, 0.9, 1.2]
    assert analytic.mtvv(x, 100.0, window_s=0.01) == pytest.approx(1.7, rel=1e-15)


def test_sos_deviation_band_must_stay_below_nyquist():
    # the digital low-pass has its zeros at z = -1: at the Nyquist frequency the
    # deviation is infinite, so a band reaching it is refused; just below it is finite
    # (large: 138 dB at 499 Hz, the zeros' neighbourhood)
    assert np.isfinite(analytic.sos_deviation_db("Wk", 1000.0, band_hz=(0.5, 499.0)))
    with pytest.raises(analytic.ISOError, match="Nyquist"):
        analytic.sos_deviation_db("Wk", 1000.0, band_hz=(0.5, 500.0))
