"""The campaign's seat columns (issue 28, item 4): linear values at the seat interface where
the run has a seat, None where it has none or where the table predates them; the validity
map's end-stop incidence. No engine runs (the run_twin of a row is replaced).

Expected values: A(8) EU and the stop fraction rebuilt from the row's own columns by the
closed forms (max(1.4 a_wx, 1.4 a_wy, a_wz); 2 Phi(-t/sigma)), `seat_exposure` on an input
assembled here, and Student-t means written out.
"""

from __future__ import annotations

import types

import numpy as np
import pytest
from scipy.stats import norm

from skidder import analytic
from skidder.bridge.campaign import (SEAT_COLUMNS, campaign_report, read_results, result_columns,
                                     run_one, scenario_params, seat_columns)
from skidder.bridge.campaign._report import _validity
from skidder.bridge.campaign._table import write_batch
from skidder.bridge.io import OutputError
from skidder.bridge.scenario import Scenario


def test_no_seat_gives_none_and_every_row_has_the_columns(monkeypatch):
    from skidder.bridge import studies
    from skidder.bridge.engine import EngineError

    def boom(*a, **k):
        raise EngineError("engine: NaN")
    monkeypatch.setattr(studies, "run_twin", boom)
    s = Scenario.create(vehicle="3dof", duration_s=16.0, tires="contact")
    row = run_one(s)
    assert set(SEAT_COLUMNS) <= set(row) and all(row[c] is None for c in SEAT_COLUMNS)
    assert set(row) == set(result_columns())


@pytest.mark.parametrize("vehicle,pset", [("13dof", "table3"), ("3dof", "table3-unsuspended")])
def test_seat_columns_are_the_linear_interface_values(vehicle, pset):
    s = Scenario.create(pset, vehicle=vehicle, terrain="pasture", speed_mps=10 / 3.6, seed=4,
                        duration_s=16.0, tires="contact")
    p = analytic.load_params(pset).replace(seat="suspension")
    cols = seat_columns(s, params=p)
    f = np.arange(0.1, 30.005, 0.01)
    inputs = analytic.wheel_input(f, analytic.terrain("pasture"), 10 / 3.6, wheelbase_m=p.WB,
                                  half_track_m=p.T, track_model="paper", seed=4)
    model = analytic.model13(p) if vehicle == "13dof" else analytic.model3(p)
    e = analytic.seat_exposure(model, inputs)
    assert cols["wrms_seat_analytic_z"] == pytest.approx(e["interface"]["z_weighted"], rel=1e-12)
    # the EU A(8) over 8 h is the largest axis (2002/44/EC), from the row's own columns
    awx, awy, awz = (cols[f"wrms_seat_analytic_{a}"] for a in "xyz")
    assert cols["a8_seat_analytic"] == pytest.approx(max(1.4 * awx, 1.4 * awy, awz), rel=1e-12)
    # equal free travel both ways (+-5 cm): P = 2 Phi(-t/sigma)
    sigma = cols["seat_travel_rms_analytic_m"]
    assert cols["seat_stop_fraction_analytic"] == pytest.approx(2 * norm.cdf(-0.05 / sigma), rel=1e-12)
    assert cols["seat_name"] == "suspension" and cols["seat_stop_crossings_per_h_analytic"] > 0


def test_the_hook_takes_a_seat_from_the_scenario():
    s = Scenario.create(vehicle="13dof", duration_s=16.0, tires="contact")
    assert scenario_params(s).seat is None
    seated = types.SimpleNamespace(params=s.params, seat="cushion", vehicle="13dof",
                                   terrain_psd=s.terrain_psd, speed_mps=s.speed_mps,
                                   track_model=s.track_model, seed=s.seed)
    assert scenario_params(seated).seat.name == "cushion"
    assert seat_columns(seated)["seat_name"] == "cushion"


def test_old_tables_without_seat_columns_still_resume(tmp_path):
    old_cols = [c for c in result_columns() if c not in SEAT_COLUMNS]
    rows = [{**{c: None for c in old_cols}, "key": f"k{i}", "error": "old"} for i in range(2)]
    write_batch(tmp_path, rows)
    got = read_results(tmp_path, columns=result_columns(), optional=SEAT_COLUMNS)
    assert set(got) == {"k0", "k1"} and all(got["k0"][c] is None for c in SEAT_COLUMNS)
    # only the seat's columns are optional: a part missing another is still refused
    bad = tmp_path / "bad"
    write_batch(bad, [{k: v for k, v in rows[0].items() if k != "a8_analytic"}])
    with pytest.raises(OutputError, match="missing a8_analytic"):
        read_results(bad, columns=result_columns(), optional=SEAT_COLUMNS)


def _rows(speed, fractions, per_h):
    return [{"error": None, "design": "nominal", "vehicle": "13dof", "params_set": "shipped",
             "tires": "contact", "speed_kmh": speed, "alpha": 1e-4, "beta": 1.75,
             "terrain": "forestry", "liftoff_contact_max": 0.0,
             "seat_stop_fraction_analytic": fr, "seat_stop_crossings_per_h_analytic": ph,
             **{f"rms_analytic_{c}": 2.0 for c in ("z", "theta", "phi")},
             **{f"rms_contact_{c}": 2.1 for c in ("z", "theta", "phi")}}
            for fr, ph in zip(fractions, per_h)]


def test_validity_map_gains_end_stop_incidence():
    from scipy import stats
    fr, ph = [0.09, 0.11, 0.10], [3000.0, 3400.0, 3200.0]
    m = _validity(_rows(5.0, fr, ph) + _rows(10.0, [0.2, 0.22], [6000.0, 5800.0]))[0]
    es = m["end_stops"]
    x = np.array(fr)
    h = stats.t.ppf(0.975, 2) * x.std(ddof=1) / np.sqrt(3)
    assert (es["linear_fraction"]["mean"][0][0], es["linear_fraction"]["lo"][0][0],
            es["linear_fraction"]["hi"][0][0]) == pytest.approx((x.mean(), x.mean() - h, x.mean() + h),
                                                               rel=1e-12)
    assert es["linear_per_h"]["mean"][0][1] == pytest.approx(5900.0, rel=1e-12)
    assert np.isnan(es["engine_per_h"]["mean"][0][0])       # the engine's seat: not yet
    # a table without seat columns (older, or no seat): no end-stop entry, the rest as before
    old = [{k: v for k, v in r.items() if not k.startswith("seat_")} for r in _rows(5.0, fr, ph)]
    assert _validity(old)[0]["end_stops"] is None
    for i, r in enumerate(old):
        r.update(key=f"k{i}", replicate=i, run=i, design_values="{}", scenario=None)
    assert campaign_report(old, table4_draws=0)["validity_map"][0]["end_stops"] is None
