"""The batched seat evaluator (analytic.SeatBatch) against the single-design functions.

Expected values: `seat_exposure` of `model13(params.replace(...))` per design (the
single-design route: its own modal form, one `output_psd` per derivative), and
`gaussian_stop_risk` scalar by scalar; never the batch itself.
"""

from __future__ import annotations

import numpy as np
import pytest

from skidder import analytic
from skidder.analytic import (BatchError, PAPER_BOUNDS, SEAT_BOUNDS, SeatBatch, design_inputs,
                              gaussian_stop_risk, load_params, model13, seat_exposure,
                              stop_risk_arrays)

NAMES = ("ky", "kz", "kt", "cz", "seat_k", "seat_c")
BOUNDS = {**PAPER_BOUNDS, **SEAT_BOUNDS}


def _random(n, seed):
    lo, hi = np.array([BOUNDS[k] for k in NAMES]).T
    return lo + (hi - lo) * np.random.default_rng(seed).random((n, len(NAMES)))


def _single(p, inputs, **kw):
    e = seat_exposure(model13(p), inputs, **kw)
    return {"floor_z_weighted": e["floor"]["z_weighted"],
            "interface_z_weighted": e["interface"]["z_weighted"],
            "x_weighted": e["x_weighted"], "y_weighted": e["y_weighted"],
            "a8_eu_floor": e["floor"]["a8_eu"], "a8_eu_interface": e["interface"]["a8_eu"],
            "seat_transmission": e["seat_transmission"], "travel_rms_m": e["travel_rms_m"],
            "travel_rate_rms_m_s": e["travel_rate_rms_m_s"], "stop_fraction": e["stop_fraction"],
            "stop_crossings_per_h": e["stop_crossings_per_h"]}


@pytest.mark.parametrize("seat,terrain,kmh,exposure_h", [("suspension", "forestry", 5, 8.0),
                                                          ("suspension", "pasture", 10, 4.0)])
def test_batch_equals_seat_exposure_on_random_designs(seat, terrain, kmh, exposure_h):
    p = load_params("table3").replace(seat=seat)
    inputs = design_inputs(p, analytic.terrain(terrain), kmh / 3.6)
    batch = SeatBatch(p, NAMES, inputs, exposure_h=exposure_h, chunk=3)   # several blocks
    X = _random(7, seed=11)
    got = batch.evaluate(X)
    for i, x in enumerate(X):
        x_p = p.replace(ky=x[0], kz=x[1], kt=x[2], cz=x[3],
                        seat=p.seat.replace(k_N_m=x[4], c_Ns_m=x[5]))
        ref = _single(x_p, inputs, exposure_h=exposure_h)
        for key, v in ref.items():
            # the same sums in another association (one sweep over 5 rows against three
            # sweeps, einsum against a.T k a): rounding only, ~1e-13 measured; 1e-10 asked
            assert got[key][i] == pytest.approx(v, rel=1e-10), (key, i)


def test_cushion_seat_and_geometry_fallback():
    # a field that moves geometry (lx) takes the per-design assembly path; the cushion
    # seat (rigid 4 Hz) has no weight adjustment: its stiffness bound is checked
    p = load_params("table3").replace(seat="cushion")
    inputs = design_inputs(p, analytic.terrain("forestry"), 5 / 3.6)
    batch = SeatBatch(p, ("lx", "seat_k", "cz"), inputs)
    assert not batch._linear
    X = np.array([[0.5, 4.0e4, 4000.0], [0.9, 6.0e4, 8000.0]])
    got = batch.evaluate(X)
    for i, x in enumerate(X):
        ref = _single(p.replace(lx=x[0], cz=x[2], seat=p.seat.replace(k_N_m=x[1])), inputs)
        for key, v in ref.items():
            assert got[key][i] == pytest.approx(v, rel=1e-10), key
    with pytest.raises(BatchError, match="seat_k = 5000 N/m"):
        batch.evaluate([[0.6, 5000.0, 4000.0]])


def test_stop_risk_arrays_equal_the_scalar_form():
    rng = np.random.default_rng(5)
    sz = np.concatenate([[0.0], rng.uniform(1e-3, 0.1, 20)])
    sv = rng.uniform(0.01, 1.0, sz.size)
    p, r = stop_risk_arrays(sz, sv, 0.05, 0.03)
    for i in range(sz.size):
        q, s = gaussian_stop_risk(sz[i], sv[i], 0.05, 0.03)
        assert p[i] == pytest.approx(q, rel=1e-13, abs=0)
        assert r[i] == pytest.approx(s, rel=1e-13, abs=0)


def test_more_seat_damping_lowers_travel_and_stop_risk():
    # physics: a 1-DOF base-excited mass's relative motion falls as its damping rises
    # near resonance, where the travel lives (docs/seat.md)
    p = load_params("table3").replace(seat="suspension")
    inputs = design_inputs(p, analytic.terrain("forestry"), 5 / 3.6)
    b = SeatBatch(p, ("seat_c",), inputs)
    got = b.evaluate([[200.0], [424.0], [1500.0]])
    assert np.all(np.diff(got["travel_rms_m"]) < 0)
    assert np.all(np.diff(got["stop_fraction"]) < 0)


@pytest.mark.parametrize("kwargs,match", [
    (dict(names=("ky", "seatk")), "names: 'seatk'"),
    (dict(names=("seat_k", "seat_k")), "repeats"),
    (dict(exposure_h=0.0), "exposure_h"),
])
def test_bad_input_names_the_argument(kwargs, match):
    p = load_params("table3").replace(seat="suspension")
    inputs = design_inputs(p, analytic.terrain("forestry"), 5 / 3.6)
    args = dict(names=NAMES, exposure_h=8.0) | kwargs
    with pytest.raises(BatchError, match=match):
        SeatBatch(p, args.pop("names"), inputs, **args)
    with pytest.raises(BatchError, match="has no seat"):
        SeatBatch(load_params("table3"), NAMES, inputs)
    with pytest.raises(BatchError, match="seat_c = -1.0"):
        SeatBatch(p, NAMES, inputs).evaluate(np.r_[SeatBatch(p, NAMES, inputs).nominal()[:5], -1.0])
