"""The explorer's seat (issue 28, item 4): the seated design's numbers, its controls, the
engine check's end-stop hook, and the page in Chromium (one browser test).

Expected values: `analytic.seat_exposure` on `skidder response`'s grid assembled here (the
explorer's own input cache not used), and the closed form of the 1-DOF seat's natural
frequency for what the stiffness slider does.
"""

from __future__ import annotations

import numpy as np
import pytest

from skidder import analytic
from skidder.analytic import SeatError
from skidder.bridge import explorer
from skidder.bridge.explorer import Design, ExplorerError, seated_params

from test_explorer import FLAGS, READY, STAMP, _need_browser, _start, _stop

KMH = 1 / 3.6


def _reference(p):
    f = 0.1 + 0.01 * np.arange(2991)
    inputs = analytic.wheel_input(f, analytic.terrain("forestry"), 5 * KMH, wheelbase_m=p.WB,
                                  half_track_m=p.T, track_model="paper-mean", seed=0)
    return analytic.seat_exposure(analytic.model13(p), inputs), analytic.ride_rms(analytic.model13(p), inputs)


def test_seated_design_shows_the_interface_beside_the_floor():
    p = seated_params(analytic.load_params("table3"), "suspension", {"seat_k": 5000.0})
    assert p.seat.k_N_m == 5000.0 and p.seat.c_Ns_m == analytic.load_seat("suspension").c_Ns_m
    ev = explorer.evaluate(Design(p))
    ref, ride = _reference(p)
    e = ev.seat["exposure"]
    # one sweep over three rows here against seat_exposure's own: round-off only
    for key in ("z_rms", "z_weighted", "a8_eu", "a8_eq19"):
        for side in ("floor", "interface"):
            assert e[side][key] == pytest.approx(ref[side][key], rel=1e-12), (side, key)
    for key in ("x_weighted", "y_weighted", "seat_transmission", "travel_rms_m",
                "travel_rate_rms_m_s", "stop_fraction", "stop_crossings_per_h"):
        assert e[key] == pytest.approx(ref[key], rel=1e-12), key
    # Table 4's seat z is the floor: the same number the seat block calls the floor's
    assert ev.rms["weighted"]["z"] == pytest.approx(ride["weighted"]["z"], rel=1e-12)
    assert ev.seat["psd"].shape == (ev.freq_hz.size, 2)
    html = explorer.seat_html(ev.seat)
    assert f"{ref['interface']['z_weighted']:.3f}" in html and "data-warning='stops'" in html
    assert explorer.evaluate(Design(analytic.load_params("table3"))).seat is None


def test_seat_sliders_set_the_seat_and_refuse_bad_values():
    base = analytic.load_params("table3")
    cushion = seated_params(base, "cushion", {"seat_travel": 0.04, "seat_occupant": 80.0})
    # a cushion's free travel slider is its downward travel; upward stays its unloading sag
    assert cushion.seat.travel_down_m == 0.04
    assert cushion.seat.travel_up_m == analytic.load_seat("cushion").travel_up_m
    susp = seated_params(base, "suspension", {"seat_travel": 0.07})
    assert (susp.seat.travel_up_m, susp.seat.travel_down_m) == (0.07, 0.07)
    # a softer spring lowers the seat's natural frequency as sqrt(k/m)/2 pi
    soft = seated_params(base, "suspension", {"seat_k": 6662.0 / 4})
    assert analytic.seat_natural_frequency(soft.seat) == pytest.approx(
        analytic.seat_natural_frequency(susp.seat) / 2, rel=1e-12)
    with pytest.raises(ExplorerError, match=r"seat stiffness: 5e\+06 is outside"):
        seated_params(base, "suspension", {"seat_k": 5e6})
    with pytest.raises(SeatError, match="sags"):          # a cushion on its bottom stop
        seated_params(base, "cushion", {"seat_k": 2000.0})
    assert seated_params(base, "none", {"seat_k": 5000.0}).seat is None


def test_a_seat_study_is_not_a_ride_front(tmp_path):
    from skidder.bridge.cli import main
    assert main(["optimize", "--seat", "suspension", "--pop", "8", "--gen", "1", "--out",
                 str(tmp_path), "--json"]) == 0
    with pytest.raises(ExplorerError, match="seat study's optimize.json"):
        explorer.load_pareto(tmp_path / "optimize.json")


def test_engine_end_stops_hook():
    assert "no seat yet" in explorer.engine_end_stops_html({"channels": {}}, True)
    assert explorer.engine_end_stops_html({"channels": {}}, False) == ""
    got = explorer.engine_end_stops_html({"seat": {"impacts_per_h": 1234.0, "travel_peak_m": 0.051}}, True)
    assert "1,234 per hour" in got and "51.0 mm" in got


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    exe = _need_browser()
    from playwright.sync_api import sync_playwright
    tmp = tmp_path_factory.mktemp("explore-seat")
    proc, url, _ = _start(tmp)
    try:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                str(tmp / "profile"), executable_path=exe, headless=True, args=FLAGS,
                viewport={"width": 1400, "height": 1400})
            pg = ctx.new_page()
            pg.errors = []
            pg.on("pageerror", lambda e: pg.errors.append(str(e)))
            pg.goto(url)
            pg.wait_for_function(READY, timeout=60_000)
            yield pg
            ctx.close()
    finally:
        if proc.poll() is None:
            _stop(proc)


@pytest.mark.browser
def test_page_seat_selector_and_slider(page):
    assert page.evaluate("Bokeh.documents[0].get_model_by_name('fig_seat').visible") is False
    page.evaluate("Bokeh.documents[0].get_model_by_name('seat').value = 'suspension'")
    page.wait_for_function(f"() => {STAMP}.seat === 'suspension'", timeout=20_000)
    page.evaluate("Bokeh.documents[0].get_model_by_name('seat_k').value = 5000.0")
    page.wait_for_function(f"() => {STAMP}.values.seat_k === 5000", timeout=20_000)
    ref, _ = _reference(seated_params(analytic.load_params("table3"), "suspension", {"seat_k": 5000.0}))
    shown = page.locator("[data-seat='z_weighted-interface']").inner_text()
    assert shown == f"{ref['interface']['z_weighted']:.3f}"
    assert float(page.locator("[data-seat='stop']").get_attribute("data-value")) == pytest.approx(
        ref["stop_fraction"], rel=1e-5)                 # 6 significant digits written
    assert page.evaluate("Bokeh.documents[0].get_model_by_name('fig_seat').visible") is True
    n = page.evaluate("Bokeh.documents[0].get_model_by_name('seat_psd').data.f.length")
    assert n > 100
    assert page.errors == []
    page.evaluate("Bokeh.documents[0].get_model_by_name('seat').value = 'none'")
    page.wait_for_function(f"() => {STAMP}.seat === 'none'", timeout=20_000)
    assert page.locator("[data-seat='name']").count() == 0
