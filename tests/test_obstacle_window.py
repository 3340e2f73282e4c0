"""Long obstacle runs in bounded memory (docs/obstacles.md, 'Long runs: the passages'
windows'): obstacles laid on a windowed terrain equal the whole grid's, the record rule
keeps every short obstacle run whole, and a passage measured from the windows kept about
it equals the one cut from the whole record."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge.scenario import (OBSTACLE_WHOLE_RECORD_MAX_S, RECORD_S, Scenario,
                                     kept_record_s, keeps_passage_windows)
from skidder.bridge.terrain import (DiscSource, ObstacleSource, disc_profile_heightfield,
                                    lay_obstacles, synthesize, windowed)
from skidder.bridge.terrain import _heightfield, _stream

V = 5 / 3.6
SEED = 4
P = analytic.load_params("table3")
PSD = analytic.terrain("forestry")
# a big log sets the grid's top, a deep ditch its bottom (the quantisation's range); the
# stump and rock overlap in columns (laid together, in order); one rock straddles a block
# seam at the test's 1,000-column blocks
OBSTACLES = ["log:x=4,d=0.3,angle=20", "ditch:x=12,w=0.4,depth=0.25",
             "stump:x=20,h=0.1,l=0.3,side=right", "rock:x=20.2,h=0.12,l=0.6,side=right",
             "rock:x=15.0,h=0.05,l=0.5,side=left"]


def _whole(duration_s=40.0):
    return synthesize(PSD, P, speed_mps=V, duration_s=duration_s, seed=SEED, period_max_s=None,
                      window=False, dx_m=0.005)


def test_obstacles_on_a_windowed_grid_are_the_whole_grids(monkeypatch):
    """The same grid whole and windowed (an ArraySource of it, 1,000-column blocks, so that
    the obstacles meet several blocks and a seam): lay_obstacles gives every column, the
    range and so the stored float32 window data value for value (the same arithmetic on
    the same numbers: exact equality)."""
    monkeypatch.setattr(_stream, "BLOCK_COLS", 1000)
    whole = _whole()
    origin = whole.x0_m + 30.0
    a = lay_obstacles(whole, OBSTACLES, x_origin_m=origin)
    b = lay_obstacles(windowed(whole, window_cols=1200), OBSTACLES, x_origin_m=origin)
    assert isinstance(b.source, ObstacleSource) and b.z_m.shape[1] == 1200
    # the obstacles do change the grid, beyond the first window too, and set its range
    assert not np.array_equal(a.z_m, whole.z_m)
    assert np.any(a.z_m[:, 1200:] != whole.z_m[:, 1200:])
    assert a.elevation_range() != whole.elevation_range()
    np.testing.assert_array_equal(b.columns(0, b.n_columns), a.z_m)
    assert b.elevation_range() == a.elevation_range()
    np.testing.assert_array_equal(b.z_m, a.z_m[:, :1200])
    data = a.mujoco_hfield().data
    for c0 in (0, 3333, 5100, a.z_m.shape[1] - 1200):
        np.testing.assert_array_equal(b.window_data(c0), data[:, c0:c0 + 1200])
    assert b.obstacles == a.obstacles and b.meta["obstacles"] == a.meta["obstacles"]
    assert b.source.rows_equal(0, 1) and not b.source.rows_equal(1, 2)


def test_a_disc_profile_on_a_windowed_grid_is_the_whole_grids(monkeypatch):
    """The rolling-disc profile (R - r = 0.74 m, 148 columns of 5 mm either side) of the
    grid with its obstacles, whole and windowed (1,000-column blocks and range passes, so
    that every block's profile reads its neighbours' columns): every column, the range and
    the stored window data value for value (`rolling_disc`'s arithmetic on the same
    columns: exact)."""
    monkeypatch.setattr(_stream, "BLOCK_COLS", 1000)
    monkeypatch.setattr(DiscSource, "BLOCK", 1000)
    whole = _whole()
    origin = whole.x0_m + 30.0
    rho = P.R - 0.03
    a = disc_profile_heightfield(lay_obstacles(whole, OBSTACLES, x_origin_m=origin), rho,
                                 wheel_radius_m=P.R)
    b = disc_profile_heightfield(lay_obstacles(windowed(whole, window_cols=1200), OBSTACLES,
                                               x_origin_m=origin), rho, wheel_radius_m=P.R)
    assert isinstance(b.source, DiscSource) and b.disc_radius_m == a.disc_radius_m == rho
    np.testing.assert_array_equal(b.columns(0, b.n_columns), a.z_m)
    assert b.elevation_range() == a.elevation_range()
    data = a.mujoco_hfield().data
    for c0 in (0, 999 - 148, 4321, a.z_m.shape[1] - 1200):
        np.testing.assert_array_equal(b.window_data(c0), data[:, c0:c0 + 1200])
    assert b.meta["tire_shape"] == "disc" and b.wheel_radius_m == P.R
    # the profile does differ from the ground it was made from
    assert np.abs(a.z_m - lay_obstacles(whole, OBSTACLES, x_origin_m=origin).z_m).max() > 1e-3


def test_obstacles_on_synthesised_blocks_are_the_whole_grids():
    """A terrain synthesised block by block (CosineSource): with the obstacles laid, every
    column equals the whole grid's to the block synthesis' own tolerance (1e-3 of a
    float32 step, tests/test_terrain_window.py): the obstacles add the same heights on
    the same ground."""
    kw = dict(speed_mps=V, duration_s=40.0, seed=SEED, period_max_s=None, dx_m=0.005)
    whole, win = synthesize(PSD, P, window=False, **kw), synthesize(PSD, P, window=True, **kw)
    origin = whole.x0_m + 30.0
    a = lay_obstacles(whole, OBSTACLES, x_origin_m=origin)
    b = lay_obstacles(win, OBSTACLES, x_origin_m=origin)
    lo, hi = a.elevation_range()
    step = (hi - lo) * 2.0 ** -24
    np.testing.assert_allclose(b.columns(0, b.n_columns), a.z_m, rtol=0, atol=1e-3 * step)
    np.testing.assert_allclose(b.elevation_range(), (lo, hi), rtol=0, atol=1e-3 * step)


def test_a_long_obstacle_scenario_is_windowed(monkeypatch):
    """scenario_heightfield: an obstacle run past WINDOW_MIN_M (lowered here to 50 m) is
    windowed, its obstacles in the source (and a disc tire's profile); shorter, it is the
    whole grid of before."""
    from skidder.bridge.studies import scenario_heightfield
    s = Scenario.create(terrain="forestry", obstacles=["log:x=20,d=0.1"], duration_s=40)
    short = scenario_heightfield(s)
    assert short.source is None and short.obstacles
    monkeypatch.setattr(_heightfield, "WINDOW_MIN_M", 50.0)
    long = scenario_heightfield(s)
    assert isinstance(long.source, ObstacleSource)
    np.testing.assert_allclose(long.columns(0, long.n_columns), short.z_m, rtol=0,
                               atol=1e-3 * np.ptp(short.z_m) * 2.0 ** -24)
    disc = scenario_heightfield(dataclasses.replace(s, tire_shape="disc"))
    assert isinstance(disc.source, DiscSource) and isinstance(disc.source.base, ObstacleSource)
    monkeypatch.setattr(_heightfield, "WINDOW_MIN_M", 5000.0)
    assert scenario_heightfield(dataclasses.replace(s, tire_shape="disc")).source is None


@pytest.mark.engine
def test_a_disc_run_over_a_log_on_a_moving_window_is_the_whole_grids(monkeypatch):
    """A disc-tire contact run over a log, its terrain whole and (WINDOW_MIN_M lowered to
    50 m, the window to 20 m) windowed, obstacles and profile made block by block and the
    window moved along: the same heights under the
    wheels, so the runs differ only by the moved hfield's rounding (q within 1e-7 of its
    range in contact mode, tests/test_terrain_window.py) and the passages' measures
    follow to 1e-6."""
    from skidder.bridge.studies import run_twin
    s = Scenario.create(terrain="forestry", obstacles=["log:x=10,d=0.2"], duration_s=20,
                        tires=("contact",), tire_shape="disc")
    a = run_twin(s, progress=False, budget=False)
    monkeypatch.setattr(_heightfield, "WINDOW_MIN_M", 50.0)
    monkeypatch.setattr(_heightfield, "WINDOW_M", 2.0)      # a 20 m window over a 70 m grid
    b = run_twin(s, progress=False, budget=False)
    assert a.hfield.source is None and isinstance(b.hfield.source, DiscSource)
    assert 3 * b.hfield.z_m.shape[1] < b.hfield.n_columns
    ra, rb = a.results["contact"], b.results["contact"]
    scale = np.abs(ra.q).max(axis=0)
    np.testing.assert_allclose(rb.q / scale, ra.q / scale, rtol=0, atol=1e-7)
    pa, pb = a.passages[0].metrics["contact"], b.passages[0].metrics["contact"]
    for ch in pa:
        assert pb[ch]["peak"] == pytest.approx(pa[ch]["peak"], rel=1e-6)
        assert pb[ch]["vdv"] == pytest.approx(pa[ch]["vdv"], rel=1e-6)


@pytest.mark.parametrize("duration_s, record_s, kept, windows", [
    (300.0, RECORD_S, None, False),                        # the CLI's default: as before
    (OBSTACLE_WHOLE_RECORD_MAX_S, RECORD_S, None, False),  # the boundary itself: whole
    (OBSTACLE_WHOLE_RECORD_MAX_S + 1, RECORD_S, RECORD_S, True),
    (3600.0, 3600.0, None, False),                         # a record as long as the run
], ids=["300s", "boundary", "past", "whole-asked"])
def test_the_record_rule(duration_s, record_s, kept, windows):
    """The one rule: an obstacle run keeps its whole record up to
    OBSTACLE_WHOLE_RECORD_MAX_S (every obstacle run before it did; 600 s, the boundary
    past which a run without obstacles repeats its terrain), past it the first record_s
    and the passages' windows; without obstacles the rule is unchanged."""
    ob = ["log:x=20,d=0.1"]
    assert kept_record_s(record_s, duration_s=duration_s, obstacles=ob) == kept
    assert keeps_passage_windows(record_s, duration_s=duration_s, obstacles=ob) is windows
    assert kept_record_s(record_s, duration_s=duration_s, obstacles=()) == (
        None if record_s >= duration_s else record_s)
    assert not keeps_passage_windows(record_s, duration_s=duration_s, obstacles=())
    s = Scenario.create(terrain="flat", obstacles=ob, duration_s=duration_s, record_s=record_s)
    assert s.passage_windows is windows and s.record_kept_s == kept


@pytest.mark.parametrize("kw, key", [
    (dict(terrain="flat", obstacles=["log:x=20,d=0.1"], duration_s=60), "a3e9b2432446a06b"),
    (dict(terrain="forestry", obstacles=["log:x=40,d=0.1"], duration_s=300, seed=3),
     "03cd5dfd207b4984"),
    (dict(terrain="forestry", duration_s=700), "fa3f068b2dec68c4"),
], ids=["flat-60s", "forestry-300s", "no-obstacles-700s"])
def test_short_obstacle_scenarios_keep_their_keys(kw, key):
    """The keys main's Scenario gave these scenarios before the rule (computed with main's
    bridge/scenario at 8f2850a): a short obstacle run, and a long run without obstacles,
    hash as before; a long obstacle run does not (its passages come from windows, its
    key tells it from a whole-record run of before)."""
    assert Scenario.create(**kw).key == key
    long = Scenario.create(terrain="flat", obstacles=["log:x=20,d=0.1"], duration_s=700)
    assert long.passage_windows and long.key != "db4830ca2be6debc"     # main's key for it


def test_pads_from_the_slowest_poles():
    """The pads: the 13-DOF table3 model's slowest mode (1.075 Hz pitch, zeta omega =
    0.237 /s: tau 4.23 s, from its eigenvalues computed here) times ln(1e3) before; the
    4th-order 0.5-20 Hz Butterworth's slowest pole (0.86 s, computed here from scipy's
    zpk) times ln(1e3) after."""
    from scipy import signal
    from skidder.bridge.studies import PASSAGE_WINDOW_TOL, passage_pads_s
    lin = analytic.model13(P)
    n = lin.M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(lin.M, lin.K), -np.linalg.solve(lin.M, lin.C)]])
    tau = 1.0 / np.min(-np.linalg.eigvals(A).real)
    _, p, _ = signal.butter(4, (0.5, 20.0), btype="bandpass", analog=True, output="zpk")
    tau_bp = 1.0 / np.min(-p.real * 2 * np.pi)
    before, after = passage_pads_s(lin, 1e-3)
    k = math.log(1 / PASSAGE_WINDOW_TOL)
    # before: the model's zeta omega from analytic.modes against the state matrix's
    # eigenvalues here, one eigenproblem solved twice (rounding ~1e-12; 1e-6 is generous);
    # after: the digital filter's poles at 1 kHz map the analog ones to within (w dt)^2 ~ 1e-4
    assert before == pytest.approx(tau * k, rel=1e-6)
    assert after == pytest.approx(tau_bp * k, rel=1e-3)
    assert 4.0 < tau < 4.5


# ------------------------------------------------------------------ engine
def _cut(w, s0: int, s1: int):
    """A kept window's steps s0 .. s1 - 1 (`engine.RecordWindow`)."""
    a, b = s0 - w.first_step, s1 - w.first_step
    return dataclasses.replace(
        w, first_step=s0, time_s=w.time_s[a:b], qacc=w.qacc[a:b],
        sensors={n: v[a:b] for n, v in w.sensors.items()}, wheel_x_m=w.wheel_x_m[a:b],
        wheel_path_m=w.wheel_path_m[a:b], tire_force_n=w.tire_force_n[a:b],
        contact_lost=w.contact_lost[a:b])


@pytest.fixture(scope="module")
def both_ways():
    """One short run over a log on forestry ground keeping its whole record AND the
    passage's window (28 s of pad before the passage lie on rough ground, past the lead-in):
    the passage measured both ways."""
    from skidder.bridge.compare import analytic_reference
    from skidder.bridge.engine import SPHERE_RADIUS_M, RunSpec, build, simulate
    from skidder.bridge.studies import passage_analysis, passage_windows_x, scenario_heightfield
    s = Scenario.create(terrain="forestry", obstacles=["log:x=40,d=0.1"], duration_s=45, seed=3)
    hf, lin = scenario_heightfield(s), s.linear_model()
    keep = passage_windows_x(hf, lin, s.speed_mps, s.dt_s, reach_m=SPHERE_RADIUS_M)
    specs = [RunSpec(build(s.params, vehicle=s.vehicle, tires=t, hfield=hf, speed_mps=s.speed_mps,
                           timestep_s=s.dt_s), hf, s.speed_mps, label=t, linear=lin)
             for t in s.tires]
    res = dict(zip(s.tires, simulate(specs, duration_s=s.duration_s, progress=False,
                                     windows_x_m=keep)))
    ref = analytic_reference(lin, hf, s.speed_mps, s.dt_s)
    return s, res, ref, passage_analysis(res, ref, windows=False), passage_analysis(res, ref)


@pytest.mark.engine
def test_a_passage_from_its_window_is_the_whole_records(both_ways):
    """The passage from the window equals the passage cut from the whole record.

    The engine's columns are the run's own samples (equal, tested); what differs is where
    the filters start: the linear model (from rest), the weightings and the band-pass's
    forward pass at the window's start, the band-pass's backward pass at its end. The pads
    (`passage_pads_s`) let each forget its start to PASSAGE_WINDOW_TOL = 1e-3 of the
    transient it started, at most the signal's size there (rough-ground response, below
    the log's peak): so every series within 1e-3 of its peak, and peaks, VDV and MTVV
    within 1e-3 relative, the crest factor (their ratio) 2e-3; measured 8e-5 of the peak
    at most (the band-pass's end), 1.3e-5 on the measures. A tensile interval's edge moves
    by the force's error over its slope (< 1 sample here): asserted within 2 samples."""
    s, res, ref, whole, win = both_ways
    r = res["contact"]
    w = r.windows[0]
    i = slice(w.first_step, w.first_step + w.time_s.size)
    lin = s.linear_model()
    np.testing.assert_array_equal(w.qacc, r.qacc[i][:, [lin.index("theta_s"), lin.index("phi_s")]])
    np.testing.assert_array_equal(w.sensors["seat_z"], r.sensors["seat_z"][i])
    np.testing.assert_array_equal(w.wheel_path_m, r.wheel_path_m[i])
    np.testing.assert_array_equal(w.contact_lost[100:-100], r.contact_lost[i][100:-100])
    assert w.first_step > 0 and w.first_step + w.time_s.size < r.total_steps
    a, b = whole[0], win[0]
    assert (a.t_first_s, a.t_last_s) == (b.t_first_s, b.t_last_s)
    np.testing.assert_array_equal(a.time_s, b.time_s)
    assert a.airborne == b.airborne and any(a.airborne)       # the log lifts the wheels
    for src in a.series:
        peak = np.abs(a.series[src]).max(axis=0)
        np.testing.assert_allclose(b.series[src] / peak, a.series[src] / peak, rtol=0, atol=1e-3)
        wpk = np.abs(a.weighted[src]).max(axis=0)
        np.testing.assert_allclose(b.weighted[src] / wpk, a.weighted[src] / wpk, rtol=0, atol=1e-3)
        for ch, m in a.metrics[src].items():
            for k, v in m.items():
                rel = 2e-3 if k == "crest_factor" else 1e-3
                assert b.metrics[src][ch][k] == pytest.approx(v, rel=rel), (src, ch, k)
    dt = r.dt_s
    for ia, ib in zip(a.tensile_linear, b.tensile_linear):
        assert len(ia) == len(ib)
        # 2 samples, and half a sample for the interval edges' float time arithmetic
        np.testing.assert_allclose(np.array(ib).reshape(-1), np.array(ia).reshape(-1),
                                   rtol=0, atol=2.5 * dt)


@pytest.mark.engine
def test_a_window_short_of_its_pads_is_refused(both_ways):
    """A window that does not hold the pad before its passage (as if the vehicle had gone
    faster than SPEED_MARGIN V) is refused, naming the obstacle, not measured."""
    from skidder.bridge.compare import CompareError
    from skidder.bridge.studies import passage_analysis
    _, res, ref, _, _ = both_ways
    cut = {}
    for t, r in res.items():
        w = r.windows[0]
        cut[t] = dataclasses.replace(r, windows=(_cut(w, w.first_step + 5000,
                                                      w.first_step + w.time_s.size),))
    with pytest.raises(CompareError, match=r"log:x=40.*does not hold the passage"):
        passage_analysis(cut, ref)


@pytest.mark.engine
def test_run_twin_past_the_rule_measures_from_windows(both_ways, monkeypatch):
    """run_twin on the same scenario with the rule's boundary lowered to 30 s (and a 16 s
    record): the record is its first part only, the passage comes from the windows, and
    equals the whole record's of the same (deterministic) run to the first test's 1e-3."""
    from skidder.bridge.scenario import _scenario
    from skidder.bridge.studies import run_twin
    s, res, _, whole, _ = both_ways
    monkeypatch.setattr(_scenario, "OBSTACLE_WHOLE_RECORD_MAX_S", 30.0)
    s16 = dataclasses.replace(s, record_s=16.0)
    assert s16.passage_windows and s16.record_kept_s == 16.0
    run = run_twin(s16, progress=False, budget=False)
    r = run.results["contact"]
    assert not r.recorded_all and r.time_s[-1] < whole[0].time_s[0] and len(r.windows) == 1
    a, b = whole[0], run.passages[0]
    for src, m in a.metrics.items():
        for ch in m:
            for k in ("peak", "vdv", "mtvv"):
                assert b.metrics[src][ch][k] == pytest.approx(m[ch][k], rel=1e-3), (src, ch, k)
    assert run.summary()["passages"][0]["window_s"] == [float(a.time_s[0]), float(a.time_s[-1])]


@pytest.mark.engine
def test_a_lagging_contact_run_is_measured_at_its_own_passage(both_ways):
    """A contact run's carriage falls behind the bonded one's (2.3 s by 2.7 km, 184 s by
    36 km measured, docs/obstacles.md): from the windows, each run's passage is found at its own wheel
    x. The same contact window relabelled 2 s later (as if it lagged) gives the same
    contact measures and airborne intervals, exactly (the same samples, laid on the drive's
    passage times); the bonded and linear ones are untouched."""
    from skidder.bridge.studies import passage_analysis
    _, res, ref, _, win = both_ways
    r = res["contact"]
    w = r.windows[0]
    lag = 2000
    late = dataclasses.replace(w, first_step=w.first_step + lag,
                               time_s=(w.first_step + lag + np.arange(w.time_s.size)) * r.dt_s)
    shifted = dict(res, contact=dataclasses.replace(r, windows=(late,)))
    a, b = win[0], passage_analysis(shifted, ref)[0]
    assert b.metrics == a.metrics and b.airborne == a.airborne
    np.testing.assert_array_equal(b.series["contact"], a.series["contact"])
