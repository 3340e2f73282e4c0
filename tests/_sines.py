"""A record of whole-Hz sinusoids and its exposure numbers in closed form.

Shared by tests/test_exposure_values.py (the API) and tests/test_cli_numbers.py (the
command line); the derivation is in the former's docstring.
"""


from __future__ import annotations

import math

import numpy as np

from skidder import analytic

FS = 200.0              # Hz
DURATION = 64.0         # s: 8 whole 8 s segments, 29 with 75 % overlap
DF = 0.125              # Hz, the default Welch resolution
GEOM = analytic.Geometry(B=1.6, L=1.2, seat_height=0.45, lx=0.3, ly=-0.2, source="test")
# axis -> (frequency Hz, amplitude m/s² or rad/s²): a different whole-Hz frequency
# per axis, where Wd, Wk and We differ by factors 2-8, so a weighting given to the
# wrong axis moves its weighted rms far outside any tolerance below.
SINES = {"x": (2.0, 0.30), "y": (8.0, 0.25), "z": (5.0, 0.55),
         "pitch": (6.0, 0.40), "roll": (4.0, 0.35)}
PHASE = {"x": 0.3, "y": 1.1, "z": 2.0, "pitch": 0.7, "roll": 2.6}   # rad

# ISO 2631-1:1997 Annex A, Table A.2 (Hz, Q): f1, f2, f3, f4, Q4, f5, Q5, f6, Q6
ISO_PARAMS = {"Wk": (0.4, 100, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
              "Wd": (0.4, 100, 2.0, 2.0, 0.63, None, None, None, None),
              "We": (0.4, 100, 1.0, 1.0, 0.63, None, None, None, None)}
# ISO 2631-1 health guidance (Eq. 18's k) and the EU directive's daily values
K_HEALTH = (1.4, 1.4, 1.0)
A8_ACTION, A8_LIMIT = 0.5, 1.15          # m/s²
VDV_ACTION, VDV_LIMIT = 9.1, 21.0        # m/s^1.75
CLASSES = ("below action value", "above action value", "above limit value")
# which ISO weighting each exposure axis takes (ISO 2631-1 Sec. 7.2 and Annex A:
# Wd horizontal seat, Wk vertical seat, We rotational), typed from the standard
WEIGHTING_OF = {"x": "Wd", "y": "Wd", "z": "Wk", "pitch": "We", "roll": "We"}


def iso_w(name, f_hz):
    """|H| of ISO 2631-1 Annex A (A.1)-(A.4), evaluated directly."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = ISO_PARAMS[name]
    s = 2j * math.pi * f_hz
    w = lambda f: 2 * math.pi * f  # noqa: E731
    h = s * s / (s * s + math.sqrt(2) * w(f1) * s + w(f1) ** 2)        # high-pass
    h *= 1 / (1 + math.sqrt(2) * s / w(f2) + (s / w(f2)) ** 2)          # low-pass
    h *= (1 + s / w(f3)) / (1 + s / (q4 * w(f4)) + (s / w(f4)) ** 2)    # a-v transition
    if f5 is not None:                                                  # upward step
        h *= ((1 + s / (q5 * w(f5)) + (s / w(f5)) ** 2)
              / (1 + s / (q6 * w(f6)) + (s / w(f6)) ** 2) * (f5 / f6) ** 2)
    return abs(h)


def eu(value, action, limit):
    return CLASSES[2 if value > limit else 1 if value > action else 0]


def make_record(scale=1.0, duration_s=DURATION):
    """Six accelerometer channels whose Eq. (6)/(7) motions are exactly SINES."""
    t = np.arange(int(round(duration_s * FS))) / FS
    m = {ax: scale * a * np.sin(2 * np.pi * f * t + PHASE[ax]) for ax, (f, a) in SINES.items()}
    g = GEOM
    # invert the rigid-body relations by hand: acc5 = 0, acc3 = L pitch, acc6 = B roll,
    # acc1 = x - h pitch, acc2 = y - h roll, acc4 = z
    acc = np.column_stack([m["x"] - g.seat_height * m["pitch"], m["y"] - g.seat_height * m["roll"],
                           g.L * m["pitch"], m["z"], np.zeros_like(t), g.B * m["roll"]])
    return analytic.record_from_array(acc, fs_hz=FS, source="sines")


def expected(scale=1.0, duration_s=DURATION, exposure_h=4.0):
    """Every exposure number from the closed forms of the module docstring."""
    axes = {}
    for ax, (f, a) in SINES.items():
        a = scale * a
        name = WEIGHTING_OF[ax]
        w = iso_w(name, f)
        w2 = (4 * w**2 + iso_w(name, f - DF) ** 2 + iso_w(name, f + DF) ** 2) / 6
        axes[ax] = {"rms": a / math.sqrt(2), "rms_weighted": a * math.sqrt(w2 / 2),
                    "vdv": w * a * (3 * duration_s / 8) ** 0.25, "mtvv": w * a / math.sqrt(2),
                    "crest_factor": math.sqrt(2), "weighting": name}
    kx, ky, kz = K_HEALTH
    awx, awy, awz = (axes[k]["rms_weighted"] for k in "xyz")
    av = math.sqrt((kx * awx) ** 2 + (ky * awy) ** 2 + (kz * awz) ** 2)
    root = math.sqrt(exposure_h / 8)
    a8eu = max(kx * awx, ky * awy, kz * awz) * root
    vday = max(kx * axes["x"]["vdv"], ky * axes["y"]["vdv"], kz * axes["z"]["vdv"]) \
        * (exposure_h * 3600 / duration_s) ** 0.25
    return {"axes": axes, "a_v": av, "A8_eq19": av * root, "A8_eu": a8eu, "vdv_day": vday,
            "eu_class": eu(a8eu, A8_ACTION, A8_LIMIT), "eu_class_vdv": eu(vday, VDV_ACTION, VDV_LIMIT)}


