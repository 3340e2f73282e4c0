"""Tests of skidder.analytic (ISO 2631-1 weightings and exposure metrics).

Reference values live next to the tests with their precision; every
tolerance is derived where it is used. See docs/iso2631.md.
"""

import math

import numpy as np
import pytest
from scipy import integrate, signal

from skidder import analytic as iso
from skidder.analytic import ISOError

SEED = 2631  # all randomness in this file


# ---------------------------------------------------------------------------
# the defining formulas, written out independently of the module
# ---------------------------------------------------------------------------
# (f1, f2, f3, f4, Q4, f5, Q5, f6, Q6) in Hz, ISO 2631-1 Annex A / ISO 8041;
# None = term absent. Typed in again here on purpose, not read from the module.
PARAMS = {
    "Wk": (0.4, 100, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": (0.4, 100, 2, 2, 0.63, None, None, None, None),
    "We": (0.4, 100, 1, 1, 0.63, None, None, None, None),
    "Wc": (0.4, 100, 8, 8, 0.63, None, None, None, None),
    "Wj": (0.4, 100, None, None, None, 3.75, 0.91, 5.32, 0.91),
    "Wf": (0.08, 0.63, None, 0.25, 0.86, 0.0625, 0.80, 0.1, 0.80),
}


def stage_formulas(name):
    """[(H(s) callable, prewarp frequency Hz)] in the standard's normalised form."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = PARAMS[name]
    w = lambda f: 2 * np.pi * f  # noqa: E731
    out = [
        (lambda s: 1 / (1 + np.sqrt(2) * w(f1) / s + (w(f1) / s) ** 2), f1),  # high-pass
        (lambda s: 1 / (1 + np.sqrt(2) * s / w(f2) + (s / w(f2)) ** 2), f2),  # low-pass
    ]
    if f4 is not None:
        num = (lambda s: 1 + s / w(f3)) if f3 is not None else (lambda s: 1.0)
        out.append((lambda s: num(s) / (1 + s / (q4 * w(f4)) + (s / w(f4)) ** 2), f4))
    if f5 is not None:
        out.append((lambda s: (1 + s / (q5 * w(f5)) + (s / w(f5)) ** 2)
                    / (1 + s / (q6 * w(f6)) + (s / w(f6)) ** 2) * (f5 / f6) ** 2,
                    np.sqrt(f5 * f6)))
    return out


def formula(name, f_hz):
    s = 2j * np.pi * np.asarray(f_hz, float)
    h = np.ones_like(s)
    for stage, _ in stage_formulas(name):
        h = h * stage(s)
    return h


# ---------------------------------------------------------------------------
# analogue weightings
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", iso.WEIGHTINGS)
def test_weighting_matches_defining_formula(name):
    f = np.geomspace(0.01, 1000.0, 400)
    # factored (zpk) vs. polynomial evaluation: different arithmetic, both
    # well conditioned (no cancellation), so agreement to ~10 ulp; 1e-12 is loose.
    np.testing.assert_allclose(iso.weighting(name, f), formula(name, f), rtol=1e-12)


@pytest.mark.parametrize("name", iso.WEIGHTINGS)
def test_weighting_is_its_zpk(name):
    z, p, k = iso.weighting_zpk(name)
    f = np.array([[0.1, 1.0], [10.0, 100.0]])
    s = 2j * np.pi * f[..., None]
    expected = k * np.prod(s - z, axis=-1) / np.prod(s - p, axis=-1)
    # identical arithmetic: exact equality
    np.testing.assert_array_equal(iso.weighting(name, f), expected)
    assert iso.weighting(name, f).shape == f.shape
    assert np.all(p.real < 0)  # stable
    assert np.all(z.real <= 0)  # minimum phase


def test_wf_has_no_f3_term():
    # Wf's a-v transition is 1/(1 + s/(Q4 w4) + (s/w4)^2): 4 zeros (high-pass,
    # upward step) over 8 poles, so |Wf| -> (f2 f4)^2 / f^4 at high frequency.
    z, p, _ = iso.weighting_zpk("Wf")
    assert (len(z), len(p)) == (4, 8)
    f = 1e4  # the neglected terms are O((f4/f)^2, (f2/f)^2) < 1e-8 here
    np.testing.assert_allclose(abs(iso.weighting("Wf", f)), (0.63 * 0.25) ** 2 / f**4, rtol=1e-6)


# ISO 2631-1:1997 Table 3 (Wk, Wd, Wc) and Table 4 (Wf): weighting factors x 1000
# at the nominal one-third-octave frequencies, printed to 3 significant figures.
# Transcribed from public code (several transcriptions of Table 3 that agree,
# one of Table 4; see docs/iso2631.md). Strings keep the printed precision.
TABLE_FREQ = [0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5,
              16, 20, 25, 31.5, 40, 50, 63, 80]
TABLE = {
    "Wk": (TABLE_FREQ, "418 459 477 482 484 494 531 631 804 967 1039 1054 1036 988 "
                       "902 768 636 513 405 314 246 186 132"),
    # 10 Hz: the transcriptions print 212; the formula gives 201.7, and the
    # neighbours' geometric mean sqrt(253*161) = 201.8 -- a misprint, checked
    # separately below.
    "Wd": (TABLE_FREQ, "853 944 992 1011 1008 968 890 776 642 512 409 323 253 - 161 "
                       "125 100 80.0 63.2 49.4 38.8 29.5 21.1"),
    "Wc": (TABLE_FREQ, "843 929 972 991 1000 1007 1012 1017 1022 1024 1013 974 891 776 "
                       "647 512 409 325 256 199 156 118 84.4"),
    "Wf": ([0.02, 0.025, 0.0315, 0.04, 0.05, 0.063, 0.08, 0.1, 0.125, 0.16, 0.2, 0.25,
            0.315, 0.4, 0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4],
           "24.2 37.7 59.7 97.1 157 267 461 695 895 1006 992 854 619 384 224 116 53.0 "
           "23.5 9.98 3.77 1.55 0.64 0.25 0.097"),
}


def _anchor_cases():
    for name, (freqs, values) in TABLE.items():
        for f, text in zip(freqs, values.split()):
            if text != "-":
                yield pytest.param(name, f, text, id=f"{name}-{f:g}Hz")


def _units_off(name, f_hz, text):
    """(computed - printed) in units of the printed value's last digit."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return (1000 * abs(iso.weighting(name, f_hz)) - float(text)) * 10.0**decimals


@pytest.mark.parametrize("name, f_hz, text", list(_anchor_cases()))
def test_weighting_matches_iso_table(name, f_hz, text):
    # The table is the formula at the nominal frequency, rounded: half a unit in
    # the last digit, except Wk 1.25 Hz (0.55) and 16 Hz (0.70 units) as
    # printed -- so one unit per entry, and the rounding test below.
    assert abs(_units_off(name, f_hz, text)) <= 1.0


def test_iso_table_agrees_like_rounding():
    # Pure rounding puts every entry within 0.5 units, mean |error| 0.25.
    err = np.abs([_units_off(*case.values) for case in _anchor_cases()])
    assert np.mean(err <= 0.5) >= 0.97  # 2 of 92 entries beyond
    assert np.mean(err) <= 0.3


def test_wd_table_misprint_at_10_hz():
    got = 1000 * abs(iso.weighting("Wd", 10.0))
    assert abs(got - 201.7) < 0.05  # not the printed 212
    # a 1/f slope between 8 and 12.5 Hz: within 0.1 % of the geometric mean
    assert abs(got / math.sqrt(253 * 161) - 1) < 1e-3


# ---------------------------------------------------------------------------
# digital realisation
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", iso.WEIGHTINGS)
@pytest.mark.parametrize("fs", [500.0, 1000.0, 4096.0])
def test_sos_is_the_prewarped_bilinear_transform(name, fs):
    # Bilinear with s = c (z-1)/(z+1), c = w_p / tan(w_p / 2fs): the digital
    # response at f equals the analogue stage's at g(f) = f_p tan(pi f/fs) /
    # tan(pi f_p/fs) -- an identity, so only rounding separates the two sides.
    # Evaluating the high-pass section b0 (1 - 2/z + 1/z^2) near z = 1 cancels:
    # relative error ~ eps / x^2, x = 2 pi f / fs; 10x that bounds it.
    fs = max(fs, iso.MIN_FS_HZ[name])
    f = np.geomspace(0.1 * PARAMS[name][0], 0.45 * fs, 300)
    expected = np.ones(f.shape)
    for stage, fp in stage_formulas(name):
        g = fp * np.tan(np.pi * f / fs) / np.tan(np.pi * fp / fs)
        expected = expected * abs(stage(2j * np.pi * g))
    _, h = signal.sosfreqz(iso.weighting_sos(name, fs), worN=f, fs=fs)
    rtol = 1e-11 + 10 * np.finfo(float).eps / (2 * np.pi * f[0] / fs) ** 2
    np.testing.assert_allclose(abs(h), expected, rtol=rtol)


# Measured maximum |dB| deviation over 0.5-80 Hz (Wf: 0.1-0.5 Hz), rounded
# up in the last digit: the numbers stated in the docstrings and docs.
DOCUMENTED_DEVIATION_DB = {
    ("Wk", 500): 0.51, ("Wk", 1000): 0.123, ("Wk", 2000): 0.031,
    ("Wd", 500): 0.52, ("Wd", 1000): 0.125, ("Wd", 2000): 0.031,
    ("We", 500): 0.52, ("We", 1000): 0.125, ("We", 2000): 0.031,
    ("Wc", 500): 0.52, ("Wc", 1000): 0.124, ("Wc", 2000): 0.031,
    ("Wj", 500): 0.26, ("Wj", 1000): 0.062, ("Wj", 2000): 0.016,
    ("Wf", 5): 0.36, ("Wf", 10): 0.087, ("Wf", 100): 0.0009,
}


@pytest.mark.parametrize("name, fs", list(DOCUMENTED_DEVIATION_DB),
                         ids=[f"{n}-{fs}Hz" for n, fs in DOCUMENTED_DEVIATION_DB])
def test_sos_deviation_as_documented(name, fs):
    bound = DOCUMENTED_DEVIATION_DB[(name, fs)]
    lo, hi = iso.NOMINAL_BAND_HZ[name]
    f = np.geomspace(lo, hi, 3000)
    _, h = signal.sosfreqz(iso.weighting_sos(name, fs), worN=f, fs=fs)
    dev = np.max(np.abs(20 * np.log10(abs(h) / abs(formula(name, f)))))
    assert dev <= bound
    # ... and the documented number is not slack: within one rounding step
    assert dev > 0.9 * bound
    assert iso.sos_deviation_db(name, fs) == pytest.approx(dev, rel=1e-3)  # grid only


def test_sos_deviation_falls_as_inverse_fs_squared():
    # The warping error ln(tan(x)/x) ~ x^2/3, x = pi f / fs: doubling fs quarters
    # it, up to the O(x^4) term (x = 0.25 at 80 Hz, 1 kHz: ~5 %).
    d1, d2 = iso.sos_deviation_db("Wk", 1000), iso.sos_deviation_db("Wk", 2000)
    assert d1 / d2 == pytest.approx(4.0, rel=0.05)


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wj"])
def test_sos_deviation_matches_warping_estimate(name):
    # docs/iso2631.md: dB error ~ 8.686 sum_i S_i(f) [L(pi f/fs) - L(pi f_pi/fs)],
    # L(x) = ln(tan x / x), S_i = d ln|H_i| / d ln f. First order in the
    # warp ln(g/f), ~0.5 % at 80 Hz and 2 kHz, so the neglected second-order
    # term is a fraction of a percent of the estimate (0.2-0.4 % seen): rtol 1 %.
    fs, f = 2000.0, 80.0
    L = lambda x: np.log(np.tan(x) / x)  # noqa: E731
    estimate = 0.0
    for stage, fp in stage_formulas(name):
        ln_h = lambda v: np.log(abs(stage(2j * np.pi * v)))  # noqa: E731
        slope = (ln_h(f * 1.0001) - ln_h(f / 1.0001)) / (2 * np.log(1.0001))
        estimate += 20 / np.log(10) * slope * (L(np.pi * f / fs) - L(np.pi * fp / fs))
    _, h = signal.sosfreqz(iso.weighting_sos(name, fs), worN=[f], fs=fs)
    measured = 20 * np.log10(abs(h[0]) / abs(formula(name, f)))
    assert measured == pytest.approx(estimate, rel=0.01)


def test_sos_deviation_small_in_the_ride_band():
    # Vehicle ride energy sits below 20 Hz, where x = pi f/fs < 0.063 at 1 kHz.
    assert iso.sos_deviation_db("Wk", 1000, band_hz=(0.5, 20.0)) < 0.011
    assert iso.sos_deviation_db("Wd", 1000, band_hz=(0.5, 20.0)) < 0.011


def test_weight_signal_steady_state_sinusoid():
    # A 4 Hz tone through the digital Wk: after the transient, its amplitude
    # is |H_d(4 Hz)|, within the 0.01 dB (0.12 %) ride-band deviation of |Wk|.
    fs, f0 = 1000.0, 4.0
    t = np.arange(int(20 * fs)) / fs
    y = iso.weight_signal(np.sin(2 * np.pi * f0 * t), fs, "Wk")
    steady = y[int(10 * fs):]  # 10 s >> the 0.4 Hz high-pass's ~0.6 s decay
    np.testing.assert_allclose(iso.rms(steady) * np.sqrt(2), abs(iso.weighting("Wk", f0)),
                               rtol=1.2e-3)


def test_weight_signal_axis_and_channels():
    rng = np.random.default_rng(SEED)
    x = rng.standard_normal((2000, 3))
    y = iso.weight_signal(x, 1000.0, "Wd")
    yt = iso.weight_signal(x.T, 1000.0, "Wd", axis=1)
    np.testing.assert_array_equal(y, yt.T)
    np.testing.assert_array_equal(y[:, 1], iso.weight_signal(x[:, 1], 1000.0, "Wd"))


def test_parseval_band_rms_equals_weighted_noise_rms():
    """Frequency-domain weighted rms == time-domain rms of weighted Gaussian noise."""
    rng = np.random.default_rng(SEED)
    fs, duration, sigma = 1000.0, 600.0, 2.0
    x = sigma * rng.standard_normal(int(duration * fs))
    y = iso.weight_signal(x, fs, "Wk")[int(10 * fs):]  # drop 10 s of transient
    t_used = y.size / fs
    # white noise: one-sided PSD 2 sigma^2 / fs per Hz over (0, fs/2)
    f = np.linspace(0.0, fs / 2, 50001)
    g = np.full(f.shape, 2 * sigma**2 / fs)
    predicted = iso.band_rms(f, g, band_hz=(0.0, fs / 2), weighting="Wk")
    # Statistical scatter of a mean-square estimate over T of a Gaussian
    # process with one-sided PSD G: var/mean^2 = int G^2 df / (T (int G df)^2);
    # the rms scatters half as much. Bias: digital vs analogue |H|^2 energy.
    gw = g * abs(iso.weighting("Wk", f)) ** 2
    rel_sd = 0.5 * np.sqrt(np.trapezoid(gw**2, f) / (t_used * np.trapezoid(gw, f) ** 2))
    _, h = signal.sosfreqz(iso.weighting_sos("Wk", fs), worN=f, fs=fs)
    bias = np.sqrt(np.trapezoid(g * abs(h) ** 2, f)) / predicted - 1
    # sharp enough to mean something: 0.36 % scatter, -0.20 % bias (the
    # bilinear compression above 80 Hz, where Wk still passes some energy)
    assert rel_sd < 0.005 and abs(bias) < 0.003
    assert iso.rms(y) / predicted - 1 == pytest.approx(bias, abs=4 * rel_sd)  # 4 sigma


# ---------------------------------------------------------------------------
# band_rms
# ---------------------------------------------------------------------------

def test_band_rms_linear_psd_is_exact_with_off_grid_edges():
    # Trapezoid + linear edge interpolation is exact for a linear PSD, so
    # edges between grid points are integrated, not dropped or snapped.
    f = np.linspace(0.0, 50.0, 101)  # 0.5 Hz grid
    a, b = 0.3, 0.02
    lo, hi = 0.7, 19.3
    exact = a * (hi - lo) + b * (hi**2 - lo**2) / 2
    got = iso.band_rms(f, a + b * f, band_hz=(lo, hi))
    assert isinstance(got, float)
    assert got == pytest.approx(np.sqrt(exact), rel=1e-13)


def test_band_rms_flat_psd_on_grid_edges():
    f = np.arange(0.0, 100.0, 0.125)
    assert iso.band_rms(f, np.full(f.shape, 0.04)) == pytest.approx(np.sqrt(0.04 * 19.5), rel=1e-14)


def test_band_rms_weighted_against_quadrature():
    f = np.linspace(0.0, 30.0, 30001)
    got = iso.band_rms(f, np.ones(f.shape), band_hz=(0.5, 20.0), weighting="Wk")
    exact, _ = integrate.quad(lambda v: abs(iso.weighting("Wk", v)) ** 2, 0.5, 20.0, limit=200)
    # trapezoid error bound (b - a) h^2 max|y''| / 12, y'' by finite differences
    y = abs(iso.weighting("Wk", f)) ** 2
    h = f[1] - f[0]
    bound = 19.5 * h**2 * np.max(np.abs(np.diff(y, 2) / h**2)) / 12
    assert abs(got**2 - exact) <= bound


def test_band_rms_trailing_dimensions():
    rng = np.random.default_rng(SEED)
    f = np.linspace(0.0, 40.0, 321)
    psd = rng.uniform(0.0, 1.0, (f.size, 2, 3))
    got = iso.band_rms(f, psd, weighting="Wd")
    assert got.shape == (2, 3)
    # same sums, vectorised differently: agreement to rounding
    assert got[1, 2] == pytest.approx(iso.band_rms(f, psd[:, 1, 2], weighting="Wd"), rel=1e-14)


# ---------------------------------------------------------------------------
# time-series metrics
# ---------------------------------------------------------------------------

def _sine(amplitude, f0, fs, duration):
    t = np.arange(int(round(duration * fs))) / fs
    return amplitude * np.sin(2 * np.pi * f0 * t)


def test_vdv_of_sinusoid_closed_form():
    # int_0^T (A sin)^4 dt = 3 A^4 T / 8; the rectangle sum over whole periods
    # with >= 5 samples per period is exact, so only rounding remains.
    amp, duration = 2.0, 10.0
    x = _sine(amp, 5.0, 1000.0, duration)
    assert iso.vdv(x, 1000.0) == pytest.approx(amp * (3 * duration / 8) ** 0.25, rel=1e-12)


def test_vdv_exposure_equals_vdv_of_repeated_record():
    x = _sine(1.5, 5.0, 1000.0, 3.0)
    repeats = 16
    direct = iso.vdv(np.tile(x, repeats), 1000.0)
    scaled = iso.vdv_exposure(iso.vdv(x, 1000.0), 3.0, repeats * 3.0 / 3600.0)
    assert scaled == pytest.approx(direct, rel=1e-12)


def test_mtvv_of_long_burst_is_its_rms():
    # 3 s burst of a 4 Hz tone in silence: every 1 s window inside the burst
    # holds 4 whole periods, rms A/sqrt2 exactly; windows overlapping the
    # edges hold less energy.
    fs, amp = 1000.0, 3.0
    x = np.zeros(int(10 * fs))
    x[2000:5000] = _sine(amp, 4.0, fs, 3.0)
    assert iso.mtvv(x, fs) == pytest.approx(amp / np.sqrt(2), rel=1e-12)
    assert iso.rms(x) < iso.mtvv(x, fs)


def test_mtvv_of_short_burst_linear_integration():
    # A 0.25 s step of height B inside a 1 s window: sqrt(B^2 * 0.25 / 1) = B/2
    # (exponential integration would give a different value).
    fs, height = 1000.0, 4.0
    x = np.zeros(int(5 * fs))
    x[1000:1250] = height
    assert iso.mtvv(x, fs) == pytest.approx(height / 2, rel=1e-12)
    assert iso.mtvv(x, fs, window_s=0.25) == pytest.approx(height, rel=1e-12)


def test_crest_factor_of_sinusoid():
    x = _sine(0.7, 5.0, 1000.0, 2.0)  # samples hit the peaks (t = 0.05 s + k/5)
    assert iso.crest_factor(x) == pytest.approx(np.sqrt(2), rel=1e-12)


def test_metrics_along_axis_and_channels():
    rng = np.random.default_rng(SEED)
    x = rng.standard_normal((3000, 2))
    for func, kwargs in ((iso.rms, {}), (iso.crest_factor, {}),
                         (iso.vdv, {"fs_hz": 1000.0}), (iso.mtvv, {"fs_hz": 1000.0})):
        per_channel = func(x, **kwargs)
        assert per_channel.shape == (2,)
        np.testing.assert_allclose(func(x.T, axis=1, **kwargs), per_channel, rtol=1e-14)
        assert func(x[:, 0], **kwargs) == pytest.approx(per_channel[0], rel=1e-14)


# ---------------------------------------------------------------------------
# exposure
# ---------------------------------------------------------------------------

def test_a_v_arithmetic():
    assert iso.a_v(1.0, 2.0, 3.0) == pytest.approx(np.sqrt(1.96 + 7.84 + 9.0), rel=1e-15)
    assert iso.a_v(1.0, 2.0, 3.0, factors="comfort") == pytest.approx(np.sqrt(14.0), rel=1e-15)
    np.testing.assert_allclose(iso.a_v([1.0, 0.0], 0.0, [0.0, 2.0]), [1.4, 2.0], rtol=1e-15)


# Paper Table 2 (weighted rms, m/s^2, 2 decimals): (awx, awy, awz, a_v, A(8)).
PAPER_TABLE2 = {
    "loaded-unsuspended": (1.16, 1.67, 1.41, 3.03, 2.14),
    "loaded-suspended": (0.75, 0.95, 0.60, 1.80, 1.27),
    "unloaded-unsuspended": (1.43, 1.52, 1.12, 3.13, 2.21),
    "unloaded-suspended": (0.78, 1.07, 0.62, 1.96, 1.40),
}
# Printed values that the printed inputs do not give (docs/iso2631.md):
# loaded-unsuspended a_v (Eq. 18 gives 3.18, so A(8) 2.25; the printed 2.14
# follows from the printed 3.03), unloaded-suspended A(8) (Eq. 19 with
# T_e = 4 h gives 1.38 from a_v = 1.955).
PAPER_INCONSISTENT = {("loaded-unsuspended", "a_v"), ("loaded-unsuspended", "A(8)"),
                      ("unloaded-suspended", "A(8)")}


def _table2_cases():
    for column in PAPER_TABLE2:
        for quantity in ("a_v", "A(8)"):
            marks = ([pytest.mark.xfail(strict=True, raises=AssertionError,
                                         reason="paper's Table 2 inconsistent")]
                     if (column, quantity) in PAPER_INCONSISTENT else [])
            yield pytest.param(column, quantity, marks=marks, id=f"{column}-{quantity}")


@pytest.mark.parametrize("column, quantity", list(_table2_cases()))
def test_paper_table2(column, quantity):
    ax, ay, az, av_printed, a8_printed = PAPER_TABLE2[column]
    av = iso.a_v(ax, ay, az)  # health factors 1.4, 1.4, 1
    # inputs rounded to +-0.005 propagate by |d a_v / d a_i| = k_i^2 a_i / a_v;
    # the printed output adds its own 0.005.
    slack = 0.005 * (1.96 * ax + 1.96 * ay + az) / av + 0.005
    if quantity == "a_v":
        assert abs(av - av_printed) <= slack
    else:
        # Eq. (19), the paper's T_e = 4 h: a_v's slack scaled by sqrt(1/2),
        # plus the printed A(8)'s own 0.005.
        assert abs(iso.a8_eq19(av, exposure_h=4.0) - a8_printed) <= slack * 0.7072 + 0.005


def test_paper_table2_inconsistencies_quantified():
    assert iso.a_v(1.16, 1.67, 1.41) == pytest.approx(3.177, abs=5e-4)  # printed 3.03
    assert iso.a8_eq19(3.03, exposure_h=4.0) == pytest.approx(2.14, abs=0.005)  # from the printed a_v
    assert iso.a8_eq19(iso.a_v(0.78, 1.07, 0.62), exposure_h=4.0) == pytest.approx(1.382, abs=5e-4)


def test_a8_definitions():
    assert iso.a8_eq19(2.0, exposure_h=8.0) == 2.0
    assert iso.a8_eq19(2.0, exposure_h=2.0) == pytest.approx(1.0, rel=1e-15)
    # EU: highest of 1.4 awx, 1.4 awy, awz -- here 1.4 * 0.9 = 1.26 > 1.2
    assert iso.a8_eu(0.5, 0.9, 1.2, exposure_h=8.0) == pytest.approx(1.26, rel=1e-15)
    assert iso.a8_eu(0.5, 0.6, 1.2, exposure_h=2.0) == pytest.approx(0.6, rel=1e-15)


@pytest.mark.parametrize("kwargs, expected", [
    ({"a8": 0.5}, "below action value"),          # at the action value: not exceeded
    ({"a8": 0.5 + 1e-9}, "above action value"),
    ({"a8": 1.15}, "above action value"),
    ({"a8": 1.15 + 1e-9}, "above limit value"),
    ({"vdv": 9.1}, "below action value"),
    ({"vdv": 9.2}, "above action value"),
    ({"vdv": 21.0}, "above action value"),
    ({"vdv": 21.01}, "above limit value"),
    ({"a8": 0.4, "vdv": 22.0}, "above limit value"),  # the worse of the two
    ({"a8": 0.6, "vdv": 1.0}, "above action value"),
    ({"a8": 0.0, "vdv": 0.0}, "below action value"),
], ids=lambda v: str(v))
def test_eu_class_thresholds(kwargs, expected):
    assert iso.eu_class(**kwargs) == expected


def test_eu_constants():
    assert (iso.EU_A8_ACTION, iso.EU_A8_LIMIT, iso.EU_VDV_ACTION, iso.EU_VDV_LIMIT) == (
        0.5, 1.15, 9.1, 21.0)
    assert iso.K_FACTORS["health"] == (1.4, 1.4, 1.0)
    assert set(iso.__all__) >= {"weighting", "band_rms", "weighting_sos", "weight_signal",
                                "rms", "vdv", "mtvv", "crest_factor", "a_v", "a8_eq19",
                                "a8_eu", "vdv_exposure", "eu_class", "ISOError", "WEIGHTINGS"}


# ---------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------

_X = np.ones(2000)
_F = np.linspace(0.5, 50.0, 100)
_P = np.ones(100)

ERRORS = [
    (iso.weighting, ("wk", 1.0), {}, r"name='wk'.*expected one of.*did you mean 'Wk'"),
    (iso.weighting, ("Wdd", 1.0), {}, r"name='Wdd'.*did you mean 'Wd'"),
    (iso.weighting, ("Wx", [1.0, np.nan]), {}, r"name='Wx'"),
    (iso.weighting, ("Wk", [1.0, np.nan]), {}, r"freq_hz contains 1 non-finite"),
    (iso.weighting_zpk, (None,), {}, r"name=None is not known"),
    (iso.weighting_sos, ("Wk", 0.0), {}, r"fs_hz=0.0: expected a finite number > 0"),
    (iso.weighting_sos, ("Wk", -1000.0), {}, r"fs_hz=-1000.0"),
    (iso.weighting_sos, ("Wk", "fast"), {}, r"fs_hz='fast'"),
    (iso.weighting_sos, ("Wk", 256.0), {}, r"fs_hz=256.0 is too low for Wk: expected >= 500"),
    (iso.weighting_sos, ("Wf", 4.0), {}, r"expected >= 5 Hz"),
    (iso.sos_deviation_db, ("Wk", 1000.0), {"band_hz": (0.5, 600.0)}, r"below the Nyquist"),
    (iso.weight_signal, (np.r_[_X, np.nan], 1000.0, "Wk"), {}, r"x contains 1 non-finite.*index \(2000,\)"),
    (iso.weight_signal, (_X, 1000.0, "Wk"), {"axis": 1}, r"axis=1: expected an integer in \[-1, 0\]"),
    (iso.weight_signal, (_X, 1000.0, "W k"), {}, r"name='W k'"),
    (iso.band_rms, (_F, _P), {"band_hz": (0.1, 20.0)}, r"band_hz=\(0.1, 20.0\) is not inside.*\[0.5, 50\]"),
    (iso.band_rms, (_F, _P), {"band_hz": (0.5, 60.0)}, r"not inside"),
    (iso.band_rms, (_F, _P), {"band_hz": (20.0, 0.5)}, r"expected finite 0 <= low < high"),
    (iso.band_rms, (_F, _P), {"band_hz": 20.0}, r"expected two numbers"),
    (iso.band_rms, (_F, _P), {"weighting": "wd"}, r"weighting='wd'.*did you mean 'Wd'"),
    (iso.band_rms, (_F, _P[:-1]), {}, r"psd has shape \(99,\): expected \(100, ...\)"),
    (iso.band_rms, (_F, -_P), {}, r"psd has a negative value"),
    (iso.band_rms, (_F[::-1], _P), {}, r"strictly increasing"),
    (iso.band_rms, (_F, np.r_[_P[:-1], np.inf]), {}, r"psd contains 1 non-finite"),
    (iso.rms, ([],), {}, r"x has shape \(0,\): expected a non-empty"),
    (iso.rms, (np.r_[1.0, np.nan],), {}, r"x contains 1 non-finite"),
    (iso.vdv, (_X, 0.0), {}, r"fs_hz=0.0"),
    (iso.mtvv, (_X, 1000.0), {"window_s": 3.0}, r"x has 2000 samples.*at least.*3000"),
    (iso.mtvv, (_X, 1000.0), {"window_s": 0.0}, r"window_s=0.0"),
    (iso.mtvv, (_X, 1000.0), {"window_s": 1e-4}, r"window_s=0.0001: expected at least one sample"),
    (iso.crest_factor, (np.zeros(10),), {}, r"zero r.m.s."),
    (iso.a_v, (1.0, 1.0, 1.0), {"factors": "helth"}, r"factors='helth'.*did you mean 'health'"),
    (iso.a_v, (-1.0, 1.0, 1.0), {}, r"awx has a negative value"),
    (iso.a_v, (1.0, np.nan, 1.0), {}, r"awy contains 1 non-finite"),
    (iso.a8_eq19, (1.0,), {"exposure_h": 0.0}, r"exposure_h=0.0: expected a finite number > 0"),
    (iso.a8_eq19, ("loud",), {}, r"a_v: expected a real numeric array"),
    (iso.a8_eu, (1.0, 1.0, 1.0), {"exposure_h": np.nan}, r"exposure_h=nan"),
    (iso.vdv_exposure, (10.0, 0.0, 8.0), {}, r"measured_s=0.0"),
    (iso.vdv_exposure, (10.0, 60.0, -1.0), {}, r"exposure_h=-1.0"),
    (iso.eu_class, (), {}, r"expected at least one value"),
    (iso.eu_class, (), {"a8": -1.0}, r"a8=-1.0: expected a finite number >= 0"),
    (iso.eu_class, (), {"vdv": float("nan")}, r"vdv=nan"),
]


@pytest.mark.parametrize("func, args, kwargs, match", ERRORS,
                         ids=[f"{e[0].__name__}-{e[3][:28]}" for e in ERRORS])
def test_errors(func, args, kwargs, match):
    with pytest.raises(ISOError, match=match):
        func(*args, **kwargs)


def test_isoerror_is_valueerror():
    assert issubclass(ISOError, ValueError)
