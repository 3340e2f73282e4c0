"""A record axis without motion is data, not an error (a single-axis shaker test).

The record: pure heave, the four vertical accelerometers moving together with one
sine of amplitude A at f0, the horizontal ones still. Then x = acc1_x + h pitch = 0,
y = acc2_y + h roll = 0, pitch = roll = 0 exactly (Eqs. 6, 7): four dead axes, and
every exposure figure of z has a closed form.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge.cli import main

FS_HZ = 200.0
T_S = 64.0              # 512 whole cycles of F0: the DFT weighting sees one line
F0_HZ = 8.0
A = 1.5                 # m/s², sine amplitude at the seat base
WK_8HZ = 1.036          # ISO 2631-1 Table 3, Wk at the 8 Hz third octave (7.94 Hz), 3 digits


def _heave_record():
    t = np.arange(int(T_S * FS_HZ)) / FS_HZ
    z = A * np.sin(2 * np.pi * F0_HZ * t)
    acc = np.zeros((t.size, 6))
    acc[:, 2:] = z[:, None]                            # acc3_z .. acc6_z together
    return analytic.record_from_array(acc, fs_hz=FS_HZ, source="heave")


GEOMETRY = analytic.Geometry(B=1.0, L=1.2, seat_height=0.5, lx=0.6, ly=0.0)


def test_dead_axes_are_reported_and_the_live_one_is_computed():
    e = analytic.exposure(_heave_record(), GEOMETRY, exposure_h=8.0)
    for ax in ("x", "y", "pitch", "roll"):
        a = e.axes[ax]
        assert a.dead and a.crest_factor is None
        assert (a.rms, a.rms_weighted, a.vdv, a.mtvv) == (0.0, 0.0, 0.0, 0.0)
    assert [w.split()[1] for w in e.warnings] == ["x", "y", "pitch", "roll"]
    z = e.axes["z"]
    assert not z.dead
    # a sine: rms A/sqrt2; weighted by |Wk(f0)|: the table's 3 digits (0.05 %), the
    # 7.94-8 Hz offset (Wk falls 0.2 % per 0.1 Hz there) and the Hann main lobe's
    # +-0.25 Hz across the weighting (< 0.3 %): 1 %
    assert z.rms == pytest.approx(A / math.sqrt(2), rel=1e-3)
    aw = A / math.sqrt(2) * WK_8HZ
    assert z.rms_weighted == pytest.approx(aw, rel=1e-2)
    # VDV of a sine of amplitude a: (a^4 T 3/8)^(1/4); crest factor sqrt 2; MTVV (1 s
    # running rms of whole-ish cycles) the rms: to 1 % with the weighting's 1 %
    a_peak = aw * math.sqrt(2)
    assert z.vdv == pytest.approx((a_peak**4 * T_S * 3 / 8) ** 0.25, rel=1e-2)
    assert z.crest_factor == pytest.approx(math.sqrt(2), rel=1e-2)
    assert z.mtvv == pytest.approx(aw, rel=1e-2)
    # a_v with the health factors 1.4, 1.4, 1 of dead x, y: just a_wz; A(8) at 8 h = a_v
    assert e.a_v == pytest.approx(z.rms_weighted, rel=1e-12)
    assert e.A8_eq19 == pytest.approx(e.a_v, rel=1e-12)
    assert e.A8_eu == pytest.approx(z.rms_weighted, rel=1e-12)


def test_a_record_with_no_motion_at_all_is_still_an_error():
    acc = np.zeros((int(T_S * FS_HZ), 6))
    rec = analytic.record_from_array(acc, fs_hz=FS_HZ, source="still")
    with pytest.raises(analytic.RecordError, match="no axis moves"):
        analytic.exposure(rec, GEOMETRY)


def test_cli_reports_dead_axes_as_null_with_a_warning(tmp_path, capsys):
    path = tmp_path / "heave.csv"
    path.write_text(analytic.record_to_csv(_heave_record()))
    geo = tmp_path / "geo.toml"
    geo.write_text("B = 1.0\nL = 1.2\nseat_height = 0.5\nlx = 0.6\nly = 0.0\n")
    assert main(["exposure", str(path), "--geometry", str(geo), "--json"]) == 0
    out, err = capsys.readouterr()
    d = json.loads(out)["records"][0]
    assert d["axes"]["y"]["crest_factor"] is None and d["axes"]["y"]["dead"] is True
    assert d["axes"]["z"]["dead"] is False
    assert d["a_v"] == pytest.approx(d["axes"]["z"]["rms_weighted"], rel=1e-12)
    warned = [line for line in err.splitlines() if "warning" in line]
    assert len(warned) == 4 and all("no motion" in line for line in warned)
