"""The operator's seat in the engine twin: structure, stops, friction, shaker, spectra
(docs/seat.md, 'In the engine')."""

from __future__ import annotations

import hashlib

import mujoco
import numpy as np
import pytest

from skidder import analytic
from skidder.analytic import GRAVITY as G, static_tire_loads
from skidder.bridge import engine as E
from skidder.bridge.engine._seat import SEAT_STOP_IMPEDANCE
from skidder.bridge.engine._shaker import seat_shaker_run, shaker_model

pytestmark = pytest.mark.engine

SUSPENSION = analytic.load_seat("suspension")
LINEAR_SEAT = SUSPENSION.replace(stop_k_N_m=0.0, stop_c_Ns_m=0.0, friction_N=0.0)


def fro(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


# the MJCF of the shipped sets as main built it before the seat existed (mujoco 4.2.0's
# to_xml, SHA-256 prefix): a model without a seat is that model, bit for bit
XML_BEFORE = {("table3", "bonded", "linear"): "7aa83b9f9febd54d",
              ("table3", "contact", "linear"): "89e686d7e8a01cb7",
              ("table3", "contact", "geometric"): "2634069a932796d3",
              ("table3-unsuspended", "bonded", "linear"): "cae1b7d08105febf",
              ("table3-unsuspended", "contact", "linear"): "f0f59fcef04e645f",
              ("table3-unsuspended", "contact", "geometric"): "6ddd302610caf68e"}


@pytest.mark.parametrize("case", list(XML_BEFORE), ids=["-".join(c) for c in XML_BEFORE])
def test_without_a_seat_the_model_is_the_floor_model(case):
    name, tires, elements = case
    p = analytic.load_params(name)
    assert p.seat is None
    xml = E.build(p, tires=tires, elements=elements).spec.to_xml()
    assert "seat_top" not in xml and 'tendon name="seat"' not in xml
    # a seat put on and taken off again builds the same text
    back = p.replace(seat="suspension").replace(seat=None)
    assert E.build(back, tires=tires, elements=elements).spec.to_xml() == xml
    if mujoco.__version__ == "4.2.0":      # to_xml's formatting is the release's own
        assert hashlib.sha256(xml.encode()).hexdigest()[:16] == XML_BEFORE[case]


STRUCT = [(name, occ, seat) for name in ("table3", "table3-unsuspended")
          for occ in ("fairley-griffin", "rigid") for seat in ("linear", "full")]


@pytest.mark.parametrize("case", STRUCT, ids=["-".join(c) for c in STRUCT])
def test_level1_seat_matrices_equal_the_linear_models(case):
    name, occ, which = case
    seat = (LINEAR_SEAT if which == "linear" else SUSPENSION).replace(occupant=occ)
    p = analytic.load_params(name).replace(seat=seat)
    lin = analytic.model13(p) if p.vehicle == "13dof" else analytic.model3(p)
    em = E.build(p, tires="bonded")
    assert em.coords == lin.coords
    li = E.linearise(em)
    # as tests/test_engine_structure.py: M from mj_fullM (rounding, 1e-12); K, C central
    # differences of exactly linear joint and fixed-tendon forces (1e-10 measured 2e-10 on
    # C); stops and friction are constraints, outside qfrc_spring/damper: the same with them
    assert fro(li.M, lin.M) <= 1e-12
    assert fro(li.K, lin.K) <= 1e-9
    assert fro(li.C, lin.C) <= 1e-9
    # the seat's own block, relative to its own size (the vehicle's does not swamp it)
    i = [lin.index(c) for c in lin.coords if c in analytic.SEAT_COORDS]
    assert fro(li.K[np.ix_(i, i)], lin.K[np.ix_(i, i)]) <= 1e-9
    assert fro(li.C[np.ix_(i, i)], lin.C[np.ix_(i, i)]) <= 1e-9


@pytest.mark.parametrize("tires", ["bonded", "contact"])
def test_the_design_pose_is_the_seated_equilibrium(tires):
    p = analytic.load_params("table3").replace(seat="suspension")
    em = E.build(p, tires=tires)
    m = em.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("design").id)
    mujoco.mj_forward(m, d)
    assert np.max(np.abs(d.qacc)) < 1e-6          # as the floor model's (secant residual)
    # the preload: the seat spring carries the whole supported weight at zero travel
    t = m.tendon("seat").id
    assert d.ten_length[t] == pytest.approx(0.0, abs=1e-12)
    k = np.atleast_2d(m.tendon_stiffness.T).T[t, 0]     # (ntendon,) or (ntendon, 3) by release
    spring = -k * (d.ten_length[t] - m.tendon_lengthspring[t, 0])
    assert spring == pytest.approx(SUSPENSION.supported_mass_kg * G, rel=1e-9)
    # and the tires the seat's weight too, in the lever rule's split
    np.testing.assert_allclose(em.tire_static_n, static_tire_loads(analytic.model13(p)), rtol=1e-9)


def test_end_stop_mapping_static_and_dynamic():
    """The stop's soft limit against the buffer's spring-damper (docs/seat.md, 'In the engine').

    Statically a1 = 0 = (1 - d) a0 - K r: the stop holds (1 - d) of the smooth force, so its
    stiffness reads stop_k / (1 - d), exactly. Dynamically (small oscillation pressed on the
    stop, rigid occupant: one degree of freedom) the engine's frequency and decay give
    k_eff, c_eff against k + stop_k, c + stop_c: measured +1.4 % and +0.9 % (the (1 - d)
    mapping and implicitfast's step together); bound 3 %."""
    seat = SUSPENSION.replace(occupant="rigid", friction_N=0.0)
    m = shaker_model(seat)
    d = mujoco.MjData(m)
    body, t = m.body("seat_top").id, m.tendon("seat").id
    k, ks = seat.k_N_m, seat.stop_k_N_m
    F = k * seat.travel_down_m + 300.0
    d.xfrc_applied[body, 2] = -F
    for _ in range(20000):                   # 20 s: the stop's decay (9.5 1/s) long settled
        mujoco.mj_step(m, d)
    L = d.ten_length[t]
    r = -(L + seat.travel_down_m)
    assert r > 0
    k_static = (F - k * (-L)) / r
    # exact in the static limit; 1e-6 is the solver's residual after 20 s (the transient
    # has decayed by exp(-9.5 * 20))
    assert k_static / ks == pytest.approx(1 / (1 - SEAT_STOP_IMPEDANCE), rel=1e-6)
    d.qvel[m.joint("seat_top_z").dofadr[0]] = -0.02
    x = []
    for _ in range(400):
        mujoco.mj_step(m, d)
        x.append(d.ten_length[t] - L)
    x = np.array(x)
    from scipy.signal import find_peaks
    pk, _ = find_peaks(-x)
    h = m.opt.timestep
    T, dec = (pk[1] - pk[0]) * h, np.log(x[pk[0]] / x[pk[1]])
    wd, sigma = 2 * np.pi / T, dec / T
    ms = seat.supported_mass_kg
    # 3 %: the measured +1.4 % / +0.9 % of the mapping, plus the period read from peak
    # indices at one step in ~167 (0.6 % in T, 1.2 % in w^2)
    assert ms * (wd**2 + sigma**2) == pytest.approx(k + ks, rel=0.03)
    assert 2 * ms * sigma == pytest.approx(seat.c_Ns_m + seat.stop_c_Ns_m, rel=0.03)


def test_shaker_without_stops_and_friction_is_the_linear_seat():
    """The engine's SEAT on a class, stops and friction off, against the linear time run on
    the same history: implicitfast's error is first order in the step (measured +0.42 % at
    1 ms, +0.21 % at 0.5 ms on EM1), so the Richardson extrapolation 2 S(h/2) - S(h) must
    meet the linear value to second order: measured 1.5e-5, bound 5e-4."""
    h = analytic.shaker_history("EM1", duration_s=40.0, period_s=20.0, seed=0, fs_hz=1000.0)
    lin = analytic.seat_time_run(LINEAR_SEAT, h)
    s1 = seat_shaker_run(LINEAR_SEAT, h, timestep_s=1e-3)
    s2 = seat_shaker_run(LINEAR_SEAT, h, timestep_s=5e-4)
    assert abs(s1.seat_factor / lin.seat_factor - 1) < 0.01
    assert abs((2 * s2.seat_factor - s1.seat_factor) / lin.seat_factor - 1) < 5e-4
    assert s1.stats.stick_fraction == 0.0          # no friction: nothing sticks
    # the travel is the linear one's too (peaks over the same measured period, 1 %: the
    # step's first-order error above), and with no stops it passes the free travel where
    # the linear one does (57 mm down at 120 s, docs/seat-tests.md): counted, not stopped
    assert s2.stats.travel_peak_up_m == pytest.approx(lin.travel_peak_up_m, rel=0.01)
    assert s2.stats.travel_peak_down_m == pytest.approx(lin.travel_peak_down_m, rel=0.01)
    assert (s1.stats.impacts_bottom > 0) == (lin.travel_peak_down_m > LINEAR_SEAT.travel_down_m)
    assert s1.platform_error_m < 1e-4      # the platform follows the history


def test_shaker_with_stops_counts_the_impacts_the_travel_shows():
    h = analytic.shaker_history("EM1", duration_s=40.0, period_s=20.0, seed=0)
    run = seat_shaker_run(SUSPENSION, h)
    st = run.stats
    # the linear travel passes +-5 cm on this history (docs/seat-tests.md: 48.8 / 57.0 mm
    # at 120 s): with the stops the seat enters them, and each entry is an impact
    assert st.impacts >= 1 and st.impacts == st.impacts_top + st.impacts_bottom
    assert st.impacts_per_h == pytest.approx(st.impacts / (20.0 / 3600))
    assert st.travel_peak_down_m > SUSPENSION.travel_down_m
    # on a stop the seat top decelerates harder than the platform ever does (the buffer's
    # 100 kN/m against the 6.7 kN/m spring; measured 14.6 against 6.25 m/s²)
    assert st.impact_peak_acc_m_s2 > 2 * np.max(np.abs(h.accel_m_s2))
    assert 0 < st.stick_fraction < 1 and not st.linear_holds


def test_seat_interface_spectrum_inside_the_linear_band_on_smooth_ground():
    """Level 4 for the seat: a mild terrain (forestry / 4), bonded tires, stops and friction
    off: the Welch PSD of the engine's seat-top acceleration lies inside the 95 % band of
    the linear model's PSD as Welch estimates it (the heightfield's own cosines through
    analytic.frf, Hann-smeared) on >= 90 % of the 0.5-20 Hz bins, like the ride channels
    (tests/test_engine_rollout.py; measured 100 %), and the band rms agree within the
    rides' tolerance of 5 % (measured 1.0 %)."""
    from skidder.analytic import welch_band, welch_expectation_cosines, welch_psd
    from skidder.bridge.scenario import Scenario
    from skidder.bridge.studies import run_twin
    from skidder.bridge.terrain import wheel_phasors
    p = analytic.load_params("table3").replace(seat=LINEAR_SEAT)
    f = analytic.terrain("forestry")
    mild = analytic.TerrainPSD(f.alpha / 4, f.beta, "mild")
    s = Scenario.create(p, terrain=mild, speed_mps=5 / 3.6, duration_s=120.0, seed=1,
                        tires="bonded", record_s=120.0)
    run = run_twin(s, progress=False)
    r, model = run.results["bonded"], run.model
    fs = 1 / r.dt_s
    wp = welch_psd(r.sensors["seat_top_acc"][:, 2][r.window], fs, resolution_hz=0.125, overlap=0.75)
    fk, U = wheel_phasors(run.hfield, s.speed_mps, wheelbase_m=p.WB)
    Y = np.einsum("q,kqw,kw->k", model.output_row("seat_top_z"), analytic.frf(model, fk), U)
    Y *= (2j * np.pi * fk) ** 2
    S = welch_expectation_cosines(wp.freq_hz, fk, np.abs(Y) ** 2 / 2, fs, wp.nperseg)
    lo, hi = welch_band(wp.dof)
    P = wp.psd.reshape(-1)
    sel = (wp.freq_hz >= 0.5) & (wp.freq_hz <= 20.0)
    assert np.mean(((P >= lo * S) & (P <= hi * S))[sel]) >= 0.90
    ratio = np.sqrt(np.trapezoid(P[sel], wp.freq_hz[sel]) / np.trapezoid(S[sel], wp.freq_hz[sel]))
    assert abs(ratio - 1) < 0.05
    st = r.seat_stats
    assert st.impacts == 0 and st.linear_holds


# ------------------------------------------------------------------ the command line

def test_rollout_with_a_seat_reports_it_and_without_one_does_not(tmp_path, capsys):
    import json

    from skidder.bridge.cli import main
    code = main(["rollout", "--seat", "suspension", "--duration-s", "16", "--tires", "bonded",
                 "--out", str(tmp_path / "a"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    seat = out["seat"]
    assert seat["name"] == "suspension" and set(seat["runs"]) == {"bonded"}
    st = seat["runs"]["bonded"]
    assert st["duration_s"] == pytest.approx(16.0)
    assert st["verdict"].startswith("linear seat")
    assert out["scenario"]["seat"]["k_N_m"] == SUSPENSION.k_N_m
    # the shipped sets have no seat: the summary has no seat section at all
    code = main(["rollout", "--duration-s", "16", "--tires", "bonded", "--out",
                 str(tmp_path / "b"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and "seat" not in out and "seat" not in out["scenario"]


@pytest.mark.parametrize("argv, match", [
    (["--seat", "no-such-seat"], "--seat: 'no-such-seat'"),
    (["--seat", "suspension", "--duration-s", "5"], "--duration-s"),
    # an 8 h shift, both tire modes: the seat's run-long series (12 values a step, 2 runs,
    # 2.9e7 steps: 6.9e8) alone pass the 5e8 the machine allows
    (["--seat", "suspension", "--duration-s", "28800"], "the seat's series over the whole run"),
], ids=["unknown-seat", "short", "shift-memory"])
def test_rollout_seat_errors_are_one_line_exit_2_nothing_written(tmp_path, capsys, argv, match):
    from skidder.bridge.cli import main
    out = tmp_path / "o"
    try:
        code = main(["rollout", *argv, "--out", str(out)])
    except SystemExit as exc:
        code = exc.code
    o, err = capsys.readouterr()
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_seat_command_runs_the_engine_beside_the_linear_seat(capsys):
    import json

    from skidder.bridge.cli import main
    code = main(["seat", "--class", "EM1", "--duration-s", "40", "--json"])
    d = json.loads(capsys.readouterr().out)
    (r,) = d["classes"]
    e = r["engine"]
    assert code == 0 and e is not None
    # the same history in the engine (stops, friction) as seat_shaker_run gives
    h = analytic.shaker_history("EM1", duration_s=40.0, seed=0)
    assert e["seat_factor"] == pytest.approx(seat_shaker_run(SUSPENSION, h).seat_factor, rel=1e-12)
    assert e["impacts"] >= 1 and "verdict" in e
