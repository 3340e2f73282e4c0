"""Every number of `analytic.exposure`, against closed forms computed here.

The record is built so that each exposure axis is one sinusoid at a whole number
of hertz (so a whole number of periods fits the record, each 8 s Welch segment and
each 1 s MTVV window) through a geometry of our own. Then every field has a closed
form that needs none of the module's code:

* rms over the band: A/sqrt 2 (Parseval).
* weighted rms: the periodic Hann window puts the sinusoid's power in three Welch
  bins, 4/6 at f and 1/6 at f +- df (|1/2|², |1/4|², |1/4|², normalised), so
  rms_w² = A²/2 (4/6 |W(f)|² + 1/6 |W(f-df)|² + 1/6 |W(f+df)|²).
* the weighted time signal is |W(f)| A sin(...): VDV = |W| A (3 T/8)^(1/4)
  (the mean of sin⁴ is 3/8), MTVV = |W| A / sqrt 2, crest factor sqrt 2.
* a_v, A(8), daily VDV and the EU classes from ISO 2631-1 / 2002/44/EC numbers
  written out below (k = 1.4, 1.4, 1; 0.5 and 1.15 m/s²; 9.1 and 21 m/s^1.75).

|W| comes from ISO 2631-1 Annex A's formulas with the standard's parameters typed in
here, not from `analytic.weighting`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skidder import analytic

from _sines import CLASSES, DF, DURATION, FS, GEOM, ISO_PARAMS, SINES, WEIGHTING_OF, expected, \
    iso_w, make_record

def hann_dof(K, nperseg, step):
    """Welch's equivalent dof, 2K / (1 + 2 sum (1 - j/K) rho_j²), rho from a Hann written here."""
    n = np.arange(nperseg)
    w = 0.5 - 0.5 * np.cos(2 * np.pi * n / nperseg)     # periodic Hann
    s = sum((1 - j / K) * (np.dot(w[:-j * step], w[j * step:]) / np.dot(w, w)) ** 2
            for j in range(1, K) if j * step < nperseg)
    return 2 * K / (1 + 2 * s)


# Tolerances. rms and weighted rms: the sinusoids are exactly periodic in every segment,
# so Parseval holds to round-off (1e-9). VDV and MTVV: exactly periodic too; the
# frequency-domain weighting multiplies one DFT bin by W(f) exactly (1e-9). Crest
# factor: the sampled peak misses the true one by at most half a sample step in phase,
# cos(pi f / fs) >= cos(pi 8/200) = 0.9921 for the fastest axis (8 Hz): rel 7.9e-3.
RT = 1e-9


def crest_tol(ax):
    return 1 - math.cos(math.pi * SINES[ax][0] / FS)


@pytest.fixture(scope="module")
def record():
    return make_record()


@pytest.fixture(scope="module")
def result(record):
    return analytic.exposure(record, GEOM)


@pytest.mark.parametrize("ax", list(SINES))
def test_each_axis_rms_weighted_rms_vdv_mtvv_crest(result, ax):
    exp = expected()["axes"][ax]
    got = result.axes[ax]
    assert got.weighting == exp["weighting"]
    assert got.rms == pytest.approx(exp["rms"], rel=RT)
    assert got.rms_weighted == pytest.approx(exp["rms_weighted"], rel=RT)
    assert got.vdv == pytest.approx(exp["vdv"], rel=RT)
    assert got.mtvv == pytest.approx(exp["mtvv"], rel=RT)
    assert exp["crest_factor"] * (1 - crest_tol(ax)) <= got.crest_factor <= exp["crest_factor"] * (1 + 1e-12)
    assert got.unit == ("m/s^2" if ax in "xyz" else "rad/s^2")


def test_weightings_are_distinct_at_the_chosen_frequencies():
    # guards the design of this file: at each axis's frequency the wrong weightings
    # differ from the right one by more than 30 %, far beyond RT
    for ax, (f, _) in SINES.items():
        right = iso_w(WEIGHTING_OF[ax], f)
        for other in set(ISO_PARAMS) - {WEIGHTING_OF[ax]}:
            assert abs(iso_w(other, f) / right - 1) > 0.3, (ax, other)


def test_overall_values_and_both_eu_classes(result):
    exp = expected()
    for k in ("a_v", "A8_eq19", "A8_eu", "vdv_day"):
        assert getattr(result, k) == pytest.approx(exp[k], rel=RT), k
    assert result.eu_class == exp["eu_class"]
    assert result.eu_class_vdv == exp["eu_class_vdv"]
    assert result.exposure_h == 4.0 and result.band_hz == (0.5, 20.0)
    assert result.duration_s == DURATION and result.fs_hz == FS


def test_welch_segments_and_dof(result):
    nperseg, noverlap = int(FS / DF), int(0.75 * FS / DF)     # 1600, 1200
    K = 1 + (int(DURATION * FS) - nperseg) // (nperseg - noverlap)
    assert K == 29                                            # (12800 - 1600)/400 + 1
    assert result.welch.nperseg == nperseg and result.welch.noverlap == noverlap
    assert result.welch.n_segments == K
    # rho_j of a Hann window at 75 % overlap are 0.659, 0.167, 0.0075 (Welch 1967;
    # Harris 1978 Table 1): dof = 58 / (1 + 2 (28/29 0.659² + 27/29 0.167² + 26/29 0.0075²))
    hand = 2 * K / (1 + 2 * ((1 - 1 / K) * 0.6592**2 + (1 - 2 / K) * 0.1667**2
                             + (1 - 3 / K) * 0.0075**2))
    assert result.welch.dof == pytest.approx(hann_dof(K, nperseg, nperseg - noverlap), rel=1e-12)
    # the published rho are rounded to 3-4 figures: 1e-3 relative
    assert result.welch.dof == pytest.approx(hand, rel=1e-3)


@pytest.mark.parametrize("hours", [0.5, 2.5, 8.0, 12.0])
def test_exposure_h_scales_a8_by_sqrt_t_over_8_and_vdv_by_fourth_root(record, result, hours):
    r = analytic.exposure(record, GEOM, exposure_h=hours)
    exp = expected(exposure_h=hours)
    assert r.exposure_h == hours
    assert r.A8_eq19 == pytest.approx(result.A8_eq19 * math.sqrt(hours / 4.0), rel=1e-12)
    assert r.A8_eu == pytest.approx(result.A8_eu * math.sqrt(hours / 4.0), rel=1e-12)
    assert r.vdv_day == pytest.approx(result.vdv_day * (hours / 4.0) ** 0.25, rel=1e-12)
    assert r.a_v == result.a_v                               # a_v does not depend on T
    for k in ("A8_eu", "vdv_day"):
        assert getattr(r, k) == pytest.approx(exp[k], rel=RT)
    assert (r.eu_class, r.eu_class_vdv) == (exp["eu_class"], exp["eu_class_vdv"])


# amplitude scales chosen (from expected()) so each class of each measure is reached and
# the two measures disagree twice: at scale 1 A8_eu is 0.29 m/s² and the daily VDV
# 4.9 m/s^1.75; x1.85 puts A8 above its action value and VDV (9.06) below its own,
# x4.1 A8 (1.17) above its limit and VDV (20.1) below its own
SCALES = (1.0, 1.85, 3.0, 4.1, 5.0)


@pytest.mark.parametrize("scale", SCALES, ids=lambda s: f"x{s:g}")
def test_eu_classes_follow_the_directive_values(scale):
    r = analytic.exposure(make_record(scale), GEOM)
    exp = expected(scale)
    assert r.A8_eu == pytest.approx(exp["A8_eu"], rel=RT)
    assert r.vdv_day == pytest.approx(exp["vdv_day"], rel=RT)
    assert r.eu_class == exp["eu_class"]
    assert r.eu_class_vdv == exp["eu_class_vdv"]


def test_the_scales_reach_every_class():
    pairs = [(expected(s)["eu_class"], expected(s)["eu_class_vdv"]) for s in SCALES]
    assert {a for a, _ in pairs} == set(CLASSES) and {v for _, v in pairs} == set(CLASSES)
    assert sum(a != v for a, v in pairs) == 2


def test_band_edges_select_the_sinusoids():
    # a band 2.5-20 Hz drops x (2 Hz): their rms over it is the
    # Hann leakage only, zero for bin-centred sines more than one bin from the edge
    r = analytic.exposure(make_record(), GEOM, band_hz=(2.5, 20.0))
    assert r.axes["z"].rms == pytest.approx(SINES["z"][1] / math.sqrt(2), rel=RT)
    assert r.axes["x"].rms < 1e-9 * SINES["x"][1]
    assert r.band_hz == (2.5, 20.0)


def test_as_dict_carries_every_number(result):
    d = result.as_dict()
    exp = expected()
    for ax, e in exp["axes"].items():
        for k in ("rms", "rms_weighted", "vdv", "mtvv"):
            assert d["axes"][ax][k] == pytest.approx(e[k], rel=RT), (ax, k)
        assert d["axes"][ax]["weighting"] == e["weighting"]
        assert d["axes"][ax]["crest_factor"] == result.axes[ax].crest_factor
    for k in ("a_v", "A8_eq19", "A8_eu", "vdv_day"):
        assert d[k] == pytest.approx(exp[k], rel=RT)
    assert (d["eu_class"], d["eu_class_vdv"]) == (exp["eu_class"], exp["eu_class_vdv"])
    assert d["welch"] == {"resolution_hz": DF, "overlap": 0.75, "n_segments": 29,
                          "dof": result.welch.dof}
    assert d["exposure_h"] == 4.0 and d["band_hz"] == [0.5, 20.0]
    assert d["geometry"]["B"] == GEOM.B and d["geometry"]["seat_height"] == GEOM.seat_height


def test_compare_exposures_is_the_percent_change_of_every_number():
    a = analytic.exposure(make_record(1.0), GEOM)
    b = analytic.exposure(make_record(1.5), GEOM)
    c = analytic.compare_exposures(a, b)
    # every amplitude scaled by 1.5: every metric (linear in the amplitude) +50 %,
    # crest factor unchanged (it is a ratio)
    for ax in SINES:
        for k in ("rms", "rms_weighted", "vdv"):
            assert c["axes"][ax][k] == pytest.approx(50.0, abs=1e-7), (ax, k)
        assert c["axes"][ax]["crest_factor"] == pytest.approx(0.0, abs=1e-7)
    for k in ("a_v", "A8_eq19", "A8_eu"):
        assert c[k] == pytest.approx(50.0, abs=1e-7)


def test_band_up_to_nyquist_is_accepted_and_beyond_refused(record):
    # FS = 200 Hz: the band may reach the Nyquist frequency, 100 Hz, and no further;
    # over 0.5-100 Hz the unweighted rms still is Parseval's A/sqrt 2 (every sine inside)
    r = analytic.exposure(record, GEOM, band_hz=(0.5, FS / 2))
    assert r.axes["z"].rms == pytest.approx(SINES["z"][1] / math.sqrt(2), rel=RT)
    with pytest.raises(analytic.RecordError, match="Nyquist"):
        analytic.exposure(record, GEOM, band_hz=(0.5, FS / 2 + 0.5))


def test_as_dict_spectra_are_the_welch_psds(result):
    # spectra=True adds each motion's Welch PSD; over the whole grid it integrates to the
    # sine's mean square A²/2 (Parseval; the periodic Hann of a bin-centred sine: exact)
    s = result.as_dict(spectra=True)["spectra"]
    f = np.asarray(s["freq_hz"])
    for ax, (_, a) in SINES.items():
        ms = np.sum(np.asarray(s[ax])) * (f[1] - f[0])
        assert ms == pytest.approx(a**2 / 2, rel=RT), ax
    assert "spectra" not in result.as_dict()
