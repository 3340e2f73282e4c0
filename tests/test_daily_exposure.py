"""The daily exposure values of `analytic.exposure`: which axis, which factor, which class.

Three records, each led by one translational seat axis (x, then y, then z), every
axis one sinusoid. ISO 2631-1 (health, seated) weights x and y by k = 1.4 and z by
k = 1; from the weighted r.m.s. a_wj and the vibration dose values VDV_j:

* A(8), paper Eq. (18)-(19): a_v = sqrt((1.4 a_wx)² + (1.4 a_wy)² + a_wz²),
  A(8) = a_v sqrt(T_e / 8 h);
* A(8), EU 2002/44/EC Annex B: max(1.4 a_wx, 1.4 a_wy, a_wz) sqrt(T_e / 8 h);
* daily VDV, EU 2002/44/EC: max(1.4 VDV_x, 1.4 VDV_y, VDV_z) (T_e / T_m)^(1/4);
* EU class: a value is above the action (0.5 m/s² A(8), 9.1 m/s^1.75 VDV) or the
  limit (1.15 m/s², 21 m/s^1.75) only if it exceeds it.

Closed forms, none of which uses the module (|W| from ISO 2631-1 Annex A's analogue
formulas with the parameters of DESIGN.md, typed in below):

* every sinusoid sits on a whole number of hertz and the record is a whole number
  of seconds, so each 8 s Welch segment, and the whole record, holds whole periods;
* weighted rms: the periodic Hann window puts a bin-centred sinusoid's power into
  three Welch bins, 4/6 at f and 1/6 at f ± df (its DFT is 1/2, -1/4, -1/4), so
  a_w² = A²/2 (4 |W(f)|² + |W(f - df)|² + |W(f + df)|²)/6; this is A |W(f)|/sqrt 2
  to within 0.05 % at the frequencies used (the curvature of |W|² over ± df);
* VDV: `exposure` weights the record's DFT by the analogue W(f), which for a
  bin-centred sinusoid gives A |W(f)| sin(...) exactly, and the mean of sin⁴ over
  whole periods is 3/8: VDV = A |W(f)| (3 T/8)^(1/4).

The amplitudes are chosen from the weighted peaks p = A |W(f)|: each record lands in a
known EU class by both measures, and every wrong recipe tried below (k = 1 on x or y,
1.4 on z, the sum or the vector sum instead of the highest axis, the comfort factors)
moves some value by 14 % or more and some class across a threshold
(`test_the_records_tell_wrong_recipes_apart`). Cab pitch, weighted larger than any
seat axis, checks that rotations stay out of the daily values.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skidder import analytic

SEED = 200244          # all randomness in this file: the sinusoids' phases

FS = 200.0             # Hz
DF = 0.125             # Hz, exposure()'s default Welch resolution (8 s segments)
GEOM = analytic.Geometry(B=1.5, L=1.1, seat_height=0.5, lx=0.25, ly=0.1, source="daily")

# ISO 2631-1 Annex A as written in DESIGN.md (Hz, Q): f1, f2, f3, f4, Q4, f5, Q5, f6, Q6
ISO = {"Wk": (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
       "Wd": (0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None),
       "We": (0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None)}
# ISO 2631-1: Wd for the horizontal seat axes, Wk for the vertical, We for rotations
WEIGHTING_OF = {"x": "Wd", "y": "Wd", "z": "Wk", "pitch": "We", "roll": "We"}
# health, seated (ISO 2631-1 Sec. 7.2.3; the paper's Eq. 18; the directive's Annex B)
K = {"x": 1.4, "y": 1.4, "z": 1.0}
A8_ACTION, A8_LIMIT = 0.5, 1.15          # m/s², 2002/44/EC Art. 3
VDV_ACTION, VDV_LIMIT = 9.1, 21.0        # m/s^1.75
BELOW, ACTION, LIMIT = "below action value", "above action value", "above limit value"

# a whole number of hertz per axis, a different one each, where |Wd|, |Wk| and |We|
# are 0.89, 0.67, 1.05 (x, y, z) and 0.88, 0.25 (pitch, roll)
FREQ_HZ = {"x": 2.0, "y": 3.0, "z": 6.0, "pitch": 1.0, "roll": 4.0}
# weighted peaks p = A |W(f)| (m/s², rad/s²). At T_e = 8 h a sinusoid's A(8) is about
# p_max/sqrt 2 and its daily VDV p_max (3 × 28800 s/8)^(1/4) = 10.19 p_max, with
# p_max = max(1.4 p_x, 1.4 p_y, p_z):
#   x leads: 1.4 × 0.70 = 0.98 -> A(8) 0.69, VDV 9.99 (above action); z's 0.84 lies
#     between p_x and 1.4 p_x, so k = 1 on x (0.84: VDV 8.6) and 1.4 on z (1.18) both
#     change the answer;
#   y leads: 1.4 × 1.60 = 2.24 -> A(8) 1.58, VDV 22.8 (above limit); z's 1.70 lies
#     between p_y and 1.4 p_y likewise (k = 1 on y: VDV 17.3);
#   z leads: 0.66 -> A(8) 0.47, VDV 6.7 (below action); 1.4 on z: A(8) 0.65, VDV 9.4.
# At T_e = 5 h A(8) (which goes as sqrt T_e) and the daily VDV (T_e^(1/4)) part: the
# x-led record is above the A(8) action value, 0.548, but below the VDV one, 8.88; the
# y-led above the A(8) limit, 1.253, but below the VDV one, 20.3; so each class is
# pinned to its own measure. Record lengths differ so that T_m is pinned too.
# classes: {T_e h: (A(8) class, VDV class)}
EXPOSURES_H = (8.0, 5.0)
RECORDS = {
    "x": {"duration_s": 64.0, "peak": {"x": 0.70, "y": 0.35, "z": 0.84},
          "classes": {8.0: (ACTION, ACTION), 5.0: (ACTION, BELOW)}},
    "y": {"duration_s": 40.0, "peak": {"x": 0.80, "y": 1.60, "z": 1.70},
          "classes": {8.0: (LIMIT, LIMIT), 5.0: (LIMIT, ACTION)}},
    "z": {"duration_s": 100.0, "peak": {"x": 0.36, "y": 0.32, "z": 0.66},
          "classes": {8.0: (BELOW, BELOW), 5.0: (BELOW, BELOW)}},
}
ROTATION_PEAK = {"pitch": 2.6, "roll": 0.6}   # above every seat axis's 1.4 p: must not count

# Tolerance of every value, relative: 1e-9. exposure() weights in the frequency domain
# with the analogue W(f) (band_rms of the Welch PSD; the DFT of the record times W(f)
# for the VDV), not with weighting_sos, so the bilinear filter's stated deviation
# (below 0.011 dB = 0.13 % over 0.5-20 Hz at 1 kHz; at 200 Hz it is not even allowed)
# does not enter. The record length enters only through T^(1/4) of the closed form,
# exact because the record holds whole periods (no leakage beyond the Hann window's
# 4:1:1, which the closed form includes). What is left is round-off of an FFT of at
# most 20000 samples and of Welch's averaging, ~1e-14 relative; 1e-9 is loose, and
# 14 % (what each wrong recipe at least moves some value by, below) is 10^8 times wider.
RT = 1e-9


def iso_w(name, f_hz):
    """|W(j 2 pi f)| from ISO 2631-1 Annex A: high-pass, low-pass, a-v transition, step."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = ISO[name]
    s = 2j * math.pi * f_hz
    w = lambda f: 2 * math.pi * f  # noqa: E731
    h = 1 / (1 + math.sqrt(2) * w(f1) / s + (w(f1) / s) ** 2)           # band-limiting high-pass
    h *= 1 / (1 + math.sqrt(2) * s / w(f2) + (s / w(f2)) ** 2)          # band-limiting low-pass
    h *= (1 + s / w(f3)) / (1 + s / (q4 * w(f4)) + (s / w(f4)) ** 2)    # a-v transition
    if f5 is not None:                                                  # upward step
        h *= ((1 + s / (q5 * w(f5)) + (s / w(f5)) ** 2)
              / (1 + s / (q6 * w(f6)) + (s / w(f6)) ** 2) * (w(f5) / w(f6)) ** 2)
    return abs(h)


def amplitude(ax, peak):
    """Unweighted amplitude A (m/s² or rad/s²) whose weighted peak is ``peak``."""
    return peak / iso_w(WEIGHTING_OF[ax], FREQ_HZ[ax])


def peaks(name):
    return RECORDS[name]["peak"] | ROTATION_PEAK


def make_record(name):
    """Six channels whose seat/cab motions (Eqs. 6, 7) are exactly the sinusoids of `name`."""
    rng = np.random.default_rng([SEED, ord(name)])
    t = np.arange(int(round(RECORDS[name]["duration_s"] * FS))) / FS
    m = {ax: amplitude(ax, p) * np.sin(2 * np.pi * FREQ_HZ[ax] * t + rng.uniform(0, 2 * np.pi))
         for ax, p in peaks(name).items()}
    g = GEOM
    # the rigid-body relations inverted by hand, accelerometer 5 at rest:
    # pitch = (z3 - z5)/L, roll = (z6 - z5)/B, x = x1 + h pitch, y = y2 + h roll, z = z4
    acc = np.column_stack([m["x"] - g.seat_height * m["pitch"],
                           m["y"] - g.seat_height * m["roll"],
                           g.L * m["pitch"], m["z"], np.zeros_like(t), g.B * m["roll"]])
    return analytic.record_from_array(acc, fs_hz=FS, source=f"{name}-dominant")


def seat_axes(name):
    """Closed-form weighted rms a_w (Welch, Hann) and VDV of the seat axes x, y, z."""
    T = RECORDS[name]["duration_s"]
    out = {}
    for ax in "xyz":
        a, f, wn = amplitude(ax, RECORDS[name]["peak"][ax]), FREQ_HZ[ax], WEIGHTING_OF[ax]
        hann_w2 = (4 * iso_w(wn, f) ** 2 + iso_w(wn, f - DF) ** 2 + iso_w(wn, f + DF) ** 2) / 6
        out[ax] = {"aw": a * math.sqrt(hann_w2 / 2), "vdv": a * iso_w(wn, f) * (3 * T / 8) ** 0.25}
    return out


def eu(value, action, limit):
    return LIMIT if value > limit else ACTION if value > action else BELOW


def daily(name, exposure_h, *, k=K, combine=max, vector_k=K):
    """Every daily value from the closed forms; ``k``/``combine`` to try wrong recipes."""
    s = seat_axes(name)
    T = RECORDS[name]["duration_s"]
    a_v = math.sqrt(sum((vector_k[ax] * s[ax]["aw"]) ** 2 for ax in "xyz"))
    a8_eu = combine([k[ax] * s[ax]["aw"] for ax in "xyz"]) * math.sqrt(exposure_h / 8)
    vdv_day = (combine([k[ax] * s[ax]["vdv"] for ax in "xyz"])
               * (exposure_h * 3600 / T) ** 0.25)
    return {"a_v": a_v, "A8_eq19": a_v * math.sqrt(exposure_h / 8), "A8_eu": a8_eu,
            "vdv_day": vdv_day, "eu_class": eu(a8_eu, A8_ACTION, A8_LIMIT),
            "eu_class_vdv": eu(vdv_day, VDV_ACTION, VDV_LIMIT)}


def _rss(values):
    return math.sqrt(sum(v * v for v in values))


# wrong recipes a daily-exposure code could plausibly contain: (k, combine, a_v's k)
WRONG = {
    "k=1 on x": ({"x": 1.0, "y": 1.4, "z": 1.0}, max, {"x": 1.0, "y": 1.4, "z": 1.0}),
    "k=1 on y": ({"x": 1.4, "y": 1.0, "z": 1.0}, max, {"x": 1.4, "y": 1.0, "z": 1.0}),
    "1.4 on z": ({"x": 1.4, "y": 1.4, "z": 1.4}, max, {"x": 1.4, "y": 1.4, "z": 1.4}),
    "comfort k": ({"x": 1.0, "y": 1.0, "z": 1.0}, max, {"x": 1.0, "y": 1.0, "z": 1.0}),
    "sum of axes": (K, sum, K),
    "vector sum": (K, _rss, K),
}


@pytest.fixture(scope="module")
def results():
    cache = {}

    def get(name, exposure_h=8.0):
        key = (name, exposure_h)
        if key not in cache:
            cache[key] = analytic.exposure(make_record(name), GEOM, exposure_h=exposure_h)
        return cache[key]
    return get


@pytest.mark.parametrize("name", list(RECORDS), ids=lambda n: f"{n}-dominant")
def test_seat_axes_weighted_rms_and_vdv(results, name):
    # the inputs of every daily value; rms 1e-9 and VDV 1e-9 (see RT)
    r, exp = results(name), seat_axes(name)
    for ax in "xyz":
        assert r.axes[ax].weighting == WEIGHTING_OF[ax]
        assert r.axes[ax].rms_weighted == pytest.approx(exp[ax]["aw"], rel=RT), ax
        assert r.axes[ax].vdv == pytest.approx(exp[ax]["vdv"], rel=RT), ax


@pytest.mark.parametrize("exposure_h", EXPOSURES_H, ids=lambda h: f"Te{h:g}h")
@pytest.mark.parametrize("name", list(RECORDS), ids=lambda n: f"{n}-dominant")
def test_a8_both_ways(results, name, exposure_h):
    r, exp = results(name, exposure_h), daily(name, exposure_h)
    # Eq. (18)-(19), k = 1.4, 1.4, 1 on the root sum of squares; rel 1e-9 (RT)
    assert r.a_v == pytest.approx(exp["a_v"], rel=RT)
    assert r.A8_eq19 == pytest.approx(exp["A8_eq19"], rel=RT)
    # 2002/44/EC, the highest of 1.4 a_wx, 1.4 a_wy, a_wz; rel 1e-9 (RT)
    assert r.A8_eu == pytest.approx(exp["A8_eu"], rel=RT)
    # the vector sum of three moving axes exceeds the highest one
    assert r.A8_eq19 > r.A8_eu


@pytest.mark.parametrize("exposure_h", EXPOSURES_H, ids=lambda h: f"Te{h:g}h")
@pytest.mark.parametrize("name", list(RECORDS), ids=lambda n: f"{n}-dominant")
def test_daily_vdv(results, name, exposure_h):
    # max(1.4 VDV_x, 1.4 VDV_y, VDV_z) (T_e/T_m)^(1/4); rel 1e-9 (RT)
    assert results(name, exposure_h).vdv_day == pytest.approx(daily(name, exposure_h)["vdv_day"],
                                                              rel=RT)


@pytest.mark.parametrize("name", list(RECORDS), ids=lambda n: f"{n}-dominant")
def test_the_leading_axis_decides(results, name):
    # with the module's own axis values: the daily values are the leading axis's,
    # times its own k, and nothing else (the same arithmetic, to the last bits: 1e-15);
    # T_e = 8 h, so sqrt(T_e / 8 h) = 1
    r = results(name)
    T = RECORDS[name]["duration_s"]
    lead = r.axes[name]
    assert r.A8_eu == pytest.approx(K[name] * lead.rms_weighted, rel=1e-15)
    assert r.vdv_day == pytest.approx(K[name] * lead.vdv * (8.0 * 3600 / T) ** 0.25, rel=1e-15)


@pytest.mark.parametrize("exposure_h", EXPOSURES_H, ids=lambda h: f"Te{h:g}h")
@pytest.mark.parametrize("name", list(RECORDS), ids=lambda n: f"{n}-dominant")
def test_eu_classes(results, name, exposure_h):
    # each value is 2.3 % or more from its nearest threshold (design guard below), so
    # the class is decided far outside the 1e-9 tolerance
    r = results(name, exposure_h)
    assert (r.eu_class, r.eu_class_vdv) == RECORDS[name]["classes"][exposure_h]
    exp = daily(name, exposure_h)
    assert (exp["eu_class"], exp["eu_class_vdv"]) == RECORDS[name]["classes"][exposure_h]


def test_the_records_land_clear_of_the_thresholds():
    # guards the design: every value 2.3 % or more from every threshold (the x-led
    # daily VDV at 5 h, 8.88 against 9.1, is the closest), so the class cannot flip
    # within any tolerance of this file; and the two measures disagree twice
    for name in RECORDS:
        for hours in EXPOSURES_H:
            exp = daily(name, hours)
            for value, thresholds in ((exp["A8_eu"], (A8_ACTION, A8_LIMIT)),
                                      (exp["vdv_day"], (VDV_ACTION, VDV_LIMIT))):
                assert min(abs(value / t - 1) for t in thresholds) > 0.023, (name, hours, value)
    assert sum(a != v for r in RECORDS.values() for a, v in r["classes"].values()) == 2


@pytest.mark.parametrize("recipe", list(WRONG))
def test_the_records_tell_wrong_recipes_apart(recipe):
    # guards the design: each wrong recipe moves some daily value by 14 % or more
    # (10^8 RT; the least is k = 1 on x, 0.84/0.98 - 1) and puts some record in another class, so the tests above fail on it
    k, combine, vector_k = WRONG[recipe]
    moved, reclassed = 0.0, False
    for name in RECORDS:
        right = daily(name, 8.0)
        wrong = daily(name, 8.0, k=k, combine=combine, vector_k=vector_k)
        keys = ("A8_eu", "vdv_day") + (("a_v",) if vector_k is not K else ())
        moved = max(moved, *(abs(wrong[q] / right[q] - 1) for q in keys))
        reclassed |= (wrong["eu_class"], wrong["eu_class_vdv"]) != RECORDS[name]["classes"][8.0]
    assert moved > 0.14 and reclassed, recipe


def test_rotations_would_lead_if_they_counted():
    # guards the design: cab pitch, We-weighted, is larger than any seat axis's k p,
    # so a daily value that took in a rotation would change
    assert ROTATION_PEAK["pitch"] > max(K[a] * p for r in RECORDS.values()
                                        for a, p in r["peak"].items())
