"""The standards' seat tests: input spectral classes, shaker histories, SEAT, the damping
test, travel use, and `skidder seat` end to end (docs/seat-tests.md).

Known answers come from closed forms written here (Butterworth magnitudes, the
one-degree-of-freedom transmissibility, its resonance peak, Gaussian tails), from the
direct ISO 2631-1 Annex A weighting of tests/_sines.iso_w, and from scipy.integrate.quad.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import integrate, signal
from scipy.stats import norm

from _sines import iso_w
from skidder import analytic
from skidder.analytic import SkidderError
from skidder.bridge.cli import main
from skidder.bridge.io import load_npz, read_manifest

# The class table as the issue states it (EN ISO 7096 as ISVR HVLab implements its 2000
# edition; ISO 5007): HP poles, HP Hz, LP poles, LP Hz, G_max (m/s^2)^2/Hz, stated rms m/s^2
TABLE = {"EM1": (4, 1.5, 4, 2.5, 2.82, 1.71), "EM2": (4, 1.5, 4, 3.0, 2.72, 2.05),
         "EM3": (4, 1.5, 4, 3.0, 1.93, 1.73), "EM4": (4, 1.5, 4, 3.0, 0.60, 0.96),
         "EM5": (4, 1.5, 1, 3.5, 1.11, 1.94), "EM6": (2, 6.5, 2, 9.0, 0.79, 1.65),
         "EM7": (8, 3.0, 8, 3.5, 9.25, 2.36), "EM8": (4, 3.0, 2, 3.0, 1.45, 1.05),
         "EM9": (4, 3.5, 2, 4.0, 2.10, 1.63), "AG1": (8, 3.0, 8, 3.5, 9.25, 2.26),
         "AG2": (8, 2.1, 8, 2.6, 7.22, 1.94), "AG3": (8, 1.95, 8, 2.45, 5.85, 1.74)}
BAND = {name: (0.89, 17.78 if name == "EM6" else 11.22) for name in TABLE}


def g_closed(name, f):
    """G_max |HP|^2 |LP|^2 from the Butterworth magnitude |H|^2 = 1 / (1 + (fc/f)^2n)
    (high-pass) and 1 / (1 + (f/fc)^2n) (low-pass)."""
    nh, fh, nl, fl, g, _ = TABLE[name]
    f = np.asarray(f, float)
    return g / (1 + (fh / f) ** (2 * nh)) / (1 + (f / fl) ** (2 * nl))


def quad(fun, lo, hi, peaks=()):
    val, err = integrate.quad(fun, lo, hi, points=[p for p in peaks if lo < p < hi] or None,
                              limit=400, epsabs=0.0, epsrel=1e-12)
    return val


def trapezoid_error(fun, band):
    """The trapezoid's error on the module's band grid (SEAT_N_FREQ points), estimated by
    Richardson from the same rule on every other point: (T_2h - T_h) / 3."""
    f = np.linspace(*band, analytic.SEAT_N_FREQ)
    y = fun(f)
    return abs(np.trapezoid(y[::2], f[::2]) - np.trapezoid(y, f)) / 3


# --------------------------------------------------------------------- the classes

@pytest.mark.parametrize("name", list(TABLE))
def test_class_psd_is_the_butterworth_product(name):
    f = np.geomspace(0.3, 40, 200)
    # both sides are the same rational function evaluated two ways: round-off only
    np.testing.assert_allclose(analytic.class_psd(name, f), g_closed(name, f), rtol=1e-10)
    nh, fh, nl, fl, g, _ = TABLE[name]
    # at a Butterworth corner the section's power gain is exactly 1/2
    hp_at_corner = analytic.class_psd(name, fh) * (1 + (fh / fl) ** (2 * nl)) / g
    assert hp_at_corner == pytest.approx(0.5, rel=1e-12)


@pytest.mark.parametrize("name", list(TABLE))
def test_class_rms_is_the_band_integral(name):
    band = BAND[name]
    exact = quad(lambda f: g_closed(name, f), *band, peaks=TABLE[name][1:4:2])
    tol = 1.5 * trapezoid_error(lambda f: g_closed(name, f), band) + 1e-12 * exact
    assert analytic.class_rms(name) ** 2 == pytest.approx(exact, abs=tol)


# The stated rms against the PSD's, over 0.89-11.22 Hz (EM6 17.78 Hz), computed here by
# quad: within 0.3 % for EM1-EM4, EM6, AG1-AG3 (the two-decimal rounding of the table is
# <= 0.3 %); EM8 and EM9 follow from their PSD over 0.89-20 Hz instead, EM5 nearly
# (0.9 %); EM7's 2.36 follows from neither (its PSD is AG1's, whose 2.26 it matches).
AGREE = ("EM1", "EM2", "EM3", "EM4", "EM6", "AG1", "AG2", "AG3")


def _rms(name, hi=None):
    lo, top = BAND[name]
    return math.sqrt(quad(lambda f: g_closed(name, f), lo, hi or top, peaks=TABLE[name][1:4:2]))


@pytest.mark.parametrize("name", list(TABLE))
def test_which_stated_rms_follow_from_their_psd(name):
    stated = TABLE[name][5]
    ratio = _rms(name) / stated
    if name in AGREE:
        assert abs(ratio - 1) < 0.003
    else:
        assert abs(ratio - 1) > 0.009
    if name in ("EM8", "EM9"):
        assert _rms(name, 20.0) / stated == pytest.approx(1, abs=0.003)
    if name == "EM5":
        assert _rms(name, 20.0) / stated == pytest.approx(1, abs=0.01)
    if name == "EM7":
        assert _rms(name, 20.0) / stated < 0.96


@pytest.mark.parametrize("text, match", [("EM10", "did you mean 'EM1'"),
                                         ("ag 2", "did you mean 'AG2'"),
                                         ("tractor", "expected one of EM1"),
                                         (3, "is not an input spectral class")])
def test_unknown_class_names_a_near_one(text, match):
    with pytest.raises(analytic.SeatClassError, match=match):
        analytic.input_class(text)
    assert analytic.input_class("em7").name == "EM7"


# --------------------------------------------------------------------- the shaker

@pytest.mark.parametrize("name", ["EM1", "EM6", "AG3"])
def test_shaker_history_has_the_class_spectrum_at_its_lines(name):
    h = analytic.shaker_history(name, duration_s=60, seed=3)
    x, fs, P = h.accel_m_s2, h.fs_hz, h.period_s
    assert x.size == 60 * 500 and h.n_periods == 3
    # periodogram of the whole record (numpy's FFT, not the module's Welch): a periodic
    # signal has power only at multiples of 1/P; each line holds G(f_k) df, df = 1/P
    X = np.fft.rfft(x)
    power = 2 * np.abs(X) ** 2 / x.size ** 2            # mean-square per bin, (m/s^2)^2
    f = np.fft.rfftfreq(x.size, 1 / fs)
    lines = np.arange(0, f.size, h.n_periods)
    lo, hi = BAND[name]
    inside = lines[(f[lines] >= lo) & (f[lines] <= hi)]
    peak = g_closed(name, np.linspace(lo, hi, 20001)).max()
    # the tolerance of the standard, +-10 % of the peak, met with round-off to spare
    dev = np.abs(power[inside] * P - g_closed(name, f[inside])).max() / peak
    assert dev < 1e-9
    rest = np.setdiff1d(np.arange(f.size), inside)
    assert power[rest].max() < 1e-20 * power.max()
    # rms: the line sum is a Riemann sum of the band integral with spacing 1/P; its
    # error here is below 0.1 % (half a line's power at each band edge at most)
    assert h.rms_m_s2 == pytest.approx(_rms(name), rel=1e-3)
    assert h.psd_max_deviation < 1e-9


def test_shaker_history_is_seeded():
    a = analytic.shaker_history("EM2", duration_s=40, seed=7).accel_m_s2
    b = analytic.shaker_history("EM2", duration_s=40, seed=7).accel_m_s2
    c = analytic.shaker_history("EM2", duration_s=40, seed=8).accel_m_s2
    assert np.array_equal(a, b) and not np.allclose(a, c)
    # EM3 is EM2's shape at another level: one seed still draws it other phases
    d = analytic.shaker_history("EM3", duration_s=40, seed=7).accel_m_s2
    assert not np.allclose(a / np.std(a), d / np.std(d))


def test_a_class_gets_the_same_history_alone_or_with_the_rest(capsys, tmp_path):
    run_cli(capsys, "seat", "--class", "EM4", "--duration-s", "40", "--shaker-seed", "9",
            "--out", str(tmp_path / "one"))
    run_cli(capsys, "seat", "--duration-s", "40", "--shaker-seed", "9", "--out", str(tmp_path / "all"))
    one, _ = load_npz(tmp_path / "one" / "shaker_EM4.npz")
    every, _ = load_npz(tmp_path / "all" / "shaker_EM4.npz")
    assert np.array_equal(one["accel_m_s2"], every["accel_m_s2"])


@pytest.mark.parametrize("kw, match", [
    (dict(duration_s=30), "whole number of at least two 20 s periods"),
    (dict(duration_s=20), "at least two"),
    (dict(duration_s=120, fs_hz=200), "needs >= 500 Hz"),
    (dict(duration_s=120, fs_hz=500.01, period_s=20.0), "whole number of samples"),
    (dict(duration_s=12, period_s=3), "cannot follow AG3's spectrum"),
    (dict(duration_s=-1), "expected a finite number > 0"),
], ids=["not-whole", "one-period", "slow-rate", "fractional-samples", "coarse-lines", "negative"])
def test_a_history_the_shaker_cannot_make_is_refused(kw, match):
    with pytest.raises(analytic.SeatClassError, match=match):
        analytic.shaker_check("AG3", **kw)


def test_the_coarse_line_message_names_a_period_that_works():
    with pytest.raises(analytic.SeatClassError) as exc:
        analytic.shaker_check("AG1", duration_s=6, period_s=2)
    need = int(str(exc.value).split("at least about ")[1].split(" s")[0])
    analytic.shaker_check("AG1", duration_s=2 * need, period_s=need)   # does not raise


# --------------------------------------------------------------------- SEAT, exact

def rigid(seat):
    return seat.replace(occupant="rigid")


def t2_closed(seat, f):
    """|T|^2 = (k^2 + (c w)^2) / ((k - m w^2)^2 + (c w)^2), m = seat + rigid occupant."""
    w = 2 * np.pi * np.asarray(f, float)
    m, k, c = seat.mass_kg + seat.occupant_mass_kg, seat.k_N_m, seat.c_Ns_m
    return (k**2 + (c * w) ** 2) / ((k - m * w**2) ** 2 + (c * w) ** 2)


def wk2(f):
    return np.array([iso_w("Wk", x) ** 2 for x in np.atleast_1d(f)]).reshape(np.shape(f))


@pytest.mark.parametrize("seat_name", ["suspension", "cushion"])
@pytest.mark.parametrize("name", ["EM1", "EM5", "EM6", "AG2"])
def test_seat_factor_of_a_rigid_mass_seat_is_the_transmissibility_integral(seat_name, name):
    seat = rigid(analytic.load_seat(seat_name))
    band = BAND[name]
    fn = math.sqrt(seat.k_N_m / (seat.mass_kg + seat.occupant_mass_kg)) / (2 * math.pi)
    peaks = (fn, TABLE[name][1], TABLE[name][3])
    num_f = lambda f: t2_closed(seat, f) * wk2(f) * g_closed(name, f)   # noqa: E731
    den_f = lambda f: wk2(f) * g_closed(name, f)                        # noqa: E731
    num, den = quad(num_f, *band, peaks), quad(den_f, *band, peaks)
    expected = math.sqrt(num / den)
    # the module integrates both by the trapezoid on its band grid: its error on each,
    # relative, propagates to SEAT = sqrt(num/den) as half their sum
    rel = 0.5 * (trapezoid_error(num_f, band) / num + trapezoid_error(den_f, band) / den)
    assert analytic.seat_factor(seat, name) == pytest.approx(expected, rel=1.5 * rel + 1e-12)


@pytest.mark.parametrize("seat_name", ["suspension", "cushion"])
def test_damping_test_is_the_closed_form_peak(seat_name):
    seat = analytic.load_seat(seat_name)
    d = analytic.damping_test(seat)
    # base excitation of m on k, c: |T| peaks at r^2 = (sqrt(1 + 8 zeta^2) - 1) / (4 zeta^2)
    m = seat.mass_kg + 75.0
    zeta = seat.c_Ns_m / (2 * math.sqrt(seat.k_N_m * m))
    r = math.sqrt((math.sqrt(1 + 8 * zeta**2) - 1) / (4 * zeta**2))
    f_peak = r * math.sqrt(seat.k_N_m / m) / (2 * math.pi)
    t_peak = math.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r**2) ** 2 + (2 * zeta * r) ** 2))
    # the bounded search stops within xatol = 1e-7 Hz of the peak; |T| is flat there to
    # second order, so |T| is good to far below 1e-9
    assert d.freq_hz == pytest.approx(f_peak, abs=1e-5)
    assert d.transmissibility == pytest.approx(t_peak, rel=1e-9)
    assert d.inert_mass_kg == 75.0


def test_travel_use_is_the_gaussian_of_the_closed_form():
    seat = rigid(analytic.load_seat("suspension"))
    m, k, c = seat.mass_kg + seat.occupant_mass_kg, seat.k_N_m, seat.c_Ns_m
    r2 = lambda f: m**2 / ((k - m * (2 * np.pi * f) ** 2) ** 2 + (c * 2 * np.pi * f) ** 2)  # noqa: E731
    fn = math.sqrt(k / m) / (2 * math.pi)
    sz2 = quad(lambda f: r2(f) * g_closed("EM1", f), *BAND["EM1"], (fn, 1.5, 2.5))
    sv2 = quad(lambda f: r2(f) * (2 * np.pi * f) ** 2 * g_closed("EM1", f), *BAND["EM1"],
               (fn, 1.5, 2.5))
    tu = analytic.travel_use(seat, "EM1")
    # the trapezoid's relative error on these integrands is below 1e-6 (as for SEAT)
    assert tu.rms_m == pytest.approx(math.sqrt(sz2), rel=1e-5)
    assert tu.rms_velocity_m_s == pytest.approx(math.sqrt(sv2), rel=1e-5)
    sz, a = math.sqrt(sz2), seat.travel_up_m           # the stops are symmetric (+-5 cm)
    assert tu.stop_probability == pytest.approx(2 * norm.sf(a / sz), rel=1e-3)
    rice = 2 * math.sqrt(sv2 / sz2) / (2 * math.pi) * math.exp(-a * a / (2 * sz2)) * 3600
    assert tu.stop_rate_per_h == pytest.approx(rice, rel=1e-3)
    # asymmetric stops: each tail on its own (scipy.stats.norm, not the module's ndtr)
    p, per_h = analytic.gaussian_stop_risk(0.02, 0.2, 0.05, 0.03)
    assert p == pytest.approx(norm.sf(2.5) + norm.sf(1.5), rel=1e-12)
    assert per_h == pytest.approx(3600 * 10 / (2 * math.pi) * (math.exp(-3.125) + math.exp(-1.125)),
                                  rel=1e-12)
    assert analytic.gaussian_stop_risk(0.0, 0.0, 0.05, 0.05) == (0.0, 0.0)


# --------------------------------------------------------------------- the time run

@pytest.mark.parametrize("seat_name", ["suspension", "cushion"])
@pytest.mark.parametrize("occupant", ["rigid", "fairley-griffin"])
def test_seat_lti_is_the_frequency_response(seat_name, occupant):
    seat = analytic.load_seat(seat_name).replace(occupant=occupant)
    acc, trav = analytic.seat_lti(seat)
    f = np.geomspace(0.1, 50, 300)
    _, h = signal.freqresp(acc, 2 * np.pi * f)
    _, r = signal.freqresp(trav, 2 * np.pi * f)
    # one rational function, two evaluations (polynomial roots against closed form)
    np.testing.assert_allclose(h, analytic.seat_transmissibility(seat, f), rtol=1e-9)
    np.testing.assert_allclose(r, analytic.seat_travel_response(seat, f), rtol=1e-9)


def _digital_tolerance(seat, band, fs):
    """What separates the time run from the frequency-domain line sum: the digital Wk on
    both signals (each within sos_deviation_db of the analogue; at worst the errors add
    in the ratio) and the bilinear map of the seat, whose frequency error is at most
    (pi f / fs)^2 / 3 at f, moving |T| by that times its log-slope."""
    dev = analytic.sos_deviation_db("Wk", fs, band_hz=band)
    f = np.geomspace(*band, 2000)
    logslope = np.abs(np.gradient(np.log(np.abs(analytic.seat_transmissibility(seat, f))),
                                  np.log(f))).max()
    return 2 * (10 ** (dev / 20) - 1) + (math.pi * band[1] / fs) ** 2 / 3 * logslope


@pytest.mark.parametrize("seat_name, occupant, name", [
    ("suspension", "fairley-griffin", "EM1"), ("suspension", "rigid", "AG2"),
    ("cushion", "fairley-griffin", "EM6"), ("cushion", "rigid", "EM9")])
def test_time_run_agrees_with_the_frequency_domain(seat_name, occupant, name):
    seat = analytic.load_seat(seat_name).replace(occupant=occupant)
    h = analytic.shaker_history(name, duration_s=60, seed=11)
    run = analytic.seat_time_run(seat, h)
    # a periodic history measured over whole periods: the rms has no estimator scatter
    # (Parseval over each period), so the time run reproduces the SEAT summed over the
    # history's own lines up to the digital filters and the settling (e^-decay*20 s: nil)
    tol = _digital_tolerance(seat, BAND[name], h.fs_hz)
    assert run.seat_factor == pytest.approx(run.seat_factor_lines, rel=tol)
    # the line sum against the integral: a Riemann sum with spacing 1/P (Richardson
    # against twice the spacing: error ~ spacing^2)
    coarse = analytic.seat_time_run(seat, analytic.shaker_history(name, duration_s=40,
                                                                  period_s=10.0, seed=11))
    riemann = abs(coarse.seat_factor_lines - run.seat_factor_lines) / 3
    assert run.seat_factor_lines == pytest.approx(analytic.seat_factor(seat, name),
                                                  abs=2 * riemann + 1e-4 * run.seat_factor_lines)
    tu = analytic.travel_use(seat, name)
    assert run.travel_rms_m == pytest.approx(tu.rms_m, rel=tol + 2e-3)
    assert run.measured_s == 40.0


def test_vdv_ratio_of_a_tone_is_the_transmissibility():
    # one line at f0: the seat's steady output is the tone times |T(f0)|, and both
    # signals see the same Wk(f0), so SEAT and the VDV ratio are both |T(f0)|
    seat = analytic.load_seat("suspension").replace(occupant="rigid")
    fs, P, n_p, f0 = 500.0, 10.0, 4, 2.5
    t = np.arange(int(fs * P * n_p)) / fs
    h = analytic.ShakerHistory("EM1", fs, P, n_p, 0, 1.2 * np.sin(2 * np.pi * f0 * t),
                               0.0, 0.0, 0.0)
    run = analytic.seat_time_run(seat, h)
    expected = math.sqrt(t2_closed(seat, f0))
    # bilinear frequency error (pi f0/fs)^2/3 = 8e-5 times |T|'s log-slope (< 3) there
    assert run.seat_factor == pytest.approx(expected, rel=3e-4)
    assert run.vdv_ratio == pytest.approx(expected, rel=3e-4)


def test_class_distance_sees_shape_and_level():
    f = np.arange(0.5, 20.0, 0.01)
    g = analytic.class_psd("EM3", f)
    same = analytic.class_distance(f, 4.0 * g, "EM3")
    # the same PSD four times over: shape 0, rms ratio sqrt(4), up to the linear
    # interpolation from the 0.01 Hz grid onto the class's, relative error about
    # h^2/8 |G''|/G <= (0.01 Hz)^2 / 8 / (0.1 Hz)^2 ~ 1e-3 where G bends most
    assert same["shape"] < 1e-3 and same["rms_ratio"] == pytest.approx(2.0, rel=1e-3)
    other = analytic.class_distance(f, g, "EM6")
    assert 0.3 < other["shape"] < 1.0
    with pytest.raises(analytic.SeatClassError, match="expected the class band"):
        analytic.class_distance(f[f > 1], g[f > 1], "EM3")


# --------------------------------------------------------------------- the command line

def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_seat_command_json(capsys):
    code, out, _ = run_cli(capsys, "seat", "--class", "EM1", "--duration-s", "60", "--json",
                           "--no-engine")
    assert code == 0
    d = json.loads(out)
    (r,) = d["classes"]
    seat = analytic.load_seat("suspension")
    assert r["seat_factor"]["linear_freq"] == pytest.approx(analytic.seat_factor(seat, "EM1"),
                                                            rel=1e-12)
    assert r["seat_factor"]["linear_time"] == pytest.approx(r["seat_factor"]["linear_freq"],
                                                            rel=2e-3)
    assert d["damping_test"]["inert_mass_kg"] == 75.0 and r["engine"] is None
    assert r["stated_rms_m_s2"] == 1.71 and d["units"]["seat_factor"].startswith("1")


def test_seat_command_writes_histories_and_summary(capsys, tmp_path):
    out = tmp_path / "o"
    code, _, err = run_cli(capsys, "seat", "--class", "AG2", "--duration-s", "40",
                           "--shaker-seed", "4", "--out", str(out))
    assert code == 0 and "wrote" in err
    arrays, meta = load_npz(out / "shaker_AG2.npz")
    x = arrays["accel_m_s2"]
    assert x.size == 40 * 500 and meta["seed"] == 4 and meta["fs_hz"] == 500.0
    assert np.sqrt(np.mean(x**2)) == pytest.approx(_rms("AG2"), rel=1e-3)
    doc = json.loads((out / "seat.json").read_text())
    assert doc["classes"][0]["class"] == "AG2"
    assert set(read_manifest(out)) == {"seat.json", "shaker_AG2.npz"}


def test_seat_command_floor(capsys):
    code, out, _ = run_cli(capsys, "seat", "--class", "EM1", "--duration-s", "40",
                           "--floor", "--json")
    rows = json.loads(out)["floor"]
    assert code == 0 and len(rows) == len(analytic.TERRAIN_PRESETS) * 2
    by = {(r["terrain"], r["speed_kmh"]): r for r in rows}
    # linear model: the floor PSD scales with alpha at a fixed beta and speed; plowed and
    # pasture share beta = 1.6, so their rms ratio is sqrt(6.5e-4 / 3.0e-4)
    ratio = by[("plowed", 5.0)]["rms_m_s2"] / by[("pasture", 5.0)]["rms_m_s2"]
    assert ratio == pytest.approx(math.sqrt(6.5 / 3.0), rel=1e-9)
    assert by[("plowed", 5.0)]["classes"]["EM1"]["shape"] == pytest.approx(
        by[("pasture", 5.0)]["classes"]["EM1"]["shape"], abs=1e-12)


ERRORS = [
    (["seat", "--class", "EM10"], "did you mean 'EM1'"),
    (["seat", "--class", "all", "--period-s", "2"], "--period-s: class EM1"),
    (["seat", "--duration-s", "30"], "--duration-s: 30 s is not a whole number"),
    (["seat", "--duration-s", "0"], "must be in (0, 3600]"),
    (["seat", "--duration-s", "nan"], "must be in (0, 3600]"),
    (["seat", "--shaker-seed", "-1"], "must be an integer in 0"),
    (["seat", "--fs-hz", "100"], "--fs-hz: 100 Hz is too low"),
    (["seat", "--period-s", "20.001", "--class", "EM1"], "not a whole number of samples"),
    (["seat", "--seat", "no-such-seat"], "no-such-seat"),
    (["seat", "--seat", "none"], "--seat: 'none' is no seat to test"),
]


@pytest.mark.parametrize("argv, match", ERRORS, ids=[" ".join(a) for a, _ in ERRORS])
def test_seat_errors_are_one_line_exit_2_nothing_written(capsys, tmp_path, argv, match):
    out = tmp_path / "o"
    try:
        code = main(argv + ["--out", str(out)])
    except SystemExit as exc:          # argparse's own errors
        code = exc.code
    o, err = capsys.readouterr()
    assert code == 2 and match in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert o == "" and not out.exists()


def test_seat_command_does_not_load_the_engine():
    code = ("import sys\nfrom skidder.bridge.cli import main\n"
            "main(['seat', '--class', 'EM4', '--duration-s', '40', '--no-engine'])\n"
            "print('MUJOCO', 'mujoco' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip().splitlines()[-1] == "MUJOCO False", r.stderr[-2000:]


def test_seat_errors_are_skidder_errors():
    assert issubclass(analytic.SeatClassError, SkidderError)
