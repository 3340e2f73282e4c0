"""`analytic.seat_stats` against closed forms on a sinusoidal travel (docs/seat.md, 'What a
run reports')."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skidder import analytic

SEAT = analytic.load_seat("suspension")      # +-50 mm free travel, k 6662 N/m, friction 40 N


def _sine(amp_m, f_hz, *, fs=1000.0, periods=200):
    n = int(round(periods * fs / f_hz))
    t = np.arange(n) / fs
    w = 2 * np.pi * f_hz
    z = amp_m * np.sin(w * t)
    return t, z, amp_m * w * np.cos(w * t), -amp_m * w * w * np.sin(w * t)


def test_travel_impacts_stops_and_stick_of_a_sine():
    A, f, fs = 0.075, 1.25, 1000.0          # 1.5 x the free travel; 800 samples a period
    t, z, v, a = _sine(A, f, fs=fs)
    v_th = 0.05
    st = analytic.seat_stats(SEAT, z, v, a, a, fs, stick_threshold_m_s=v_th)
    periods = 200
    # one entry into each stop a period (the first top entry is in the first quarter)
    assert st.impacts_top == periods and st.impacts_bottom == periods
    assert st.impacts_per_h == pytest.approx(2 * periods / (t.size / fs / 3600))
    # time beyond +-t of A sin: 1 - (2/pi) asin(t/A); sampled at 800 a period: +-2 samples
    # a crossing pair, 4 pairs a period -> 4/800
    p = 1 - 2 / math.pi * math.asin(SEAT.travel_up_m / A)
    assert st.stop_fraction == pytest.approx(p, abs=4 / 800)
    # |A w cos| < v_th: (2/pi) asin(v_th / (A w)) of the time, the same sampling bound
    q = 2 / math.pi * math.asin(v_th / (A * 2 * math.pi * f))
    assert st.stick_fraction == pytest.approx(q, abs=4 / 800)
    # peaks and percentiles of A sin: the arcsine law, P(z <= x) = 1/2 + asin(x/A)/pi
    assert st.travel_peak_up_m == pytest.approx(A, rel=1e-4)      # a sample within 0.4 deg of the crest
    for pct, x in zip((50, 95, 99), st.travel_up_pct_m):
        assert x == pytest.approx(A * math.sin(math.pi * (pct / 100 - 0.5)), abs=A * 2 * math.pi / 800)
    assert st.travel_rms_m == pytest.approx(A / math.sqrt(2), rel=1e-9)   # whole periods
    assert st.friction_ratio == pytest.approx(SEAT.friction_N / (SEAT.k_N_m * A / math.sqrt(2)))
    # the largest acceleration on a stop is the crest's, A w², sampled within 0.4 deg
    assert st.impact_peak_acc_m_s2 == pytest.approx(A * (2 * math.pi * f) ** 2, rel=1e-4)
    assert not st.linear_holds and "does not hold" in st.verdict


def test_exposure_of_a_tone_is_the_weighting_times_its_rms():
    """Wk r.m.s. of a tone = |Wk(f)| a/sqrt2 (ISO 2631-1 Annex A evaluated directly), up to
    the digital weighting's deviation at 1 kHz (analytic.sos_deviation_db over the band, a
    fraction of a dB; bound 2 %) and the settling discarded."""
    f, fs = 4.0, 1000.0
    t, z, v, a = _sine(0.01, f, fs=fs, periods=400)
    settle = int(20 * fs)
    st = analytic.seat_stats(SEAT, z, v, a, 0.5 * a, fs, settle=settle, stick_threshold_m_s=0.0)
    amp = 0.01 * (2 * math.pi * f) ** 2
    w = abs(complex(analytic.weighting("Wk", f)))
    assert st.interface["rms"] == pytest.approx(w * amp / math.sqrt(2), rel=0.02)
    assert st.floor["rms"] == pytest.approx(0.5 * st.interface["rms"], rel=1e-9)   # linear
    assert st.interface["crest"] == pytest.approx(math.sqrt(2), rel=0.02)
    # A(8), vertical only, T_e = 8 h: a_wz itself
    assert st.interface["a8"] == pytest.approx(st.interface["rms"], rel=1e-12)
    assert st.impacts == 0 and st.stop_fraction == 0.0 and st.stick_fraction == 0.0
    assert st.linear_holds is False      # friction 40 N against k A/sqrt2 = 47 N: not small
