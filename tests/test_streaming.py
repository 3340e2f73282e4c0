"""Statistics accumulated while a run goes, against the same statistics of the whole record.

A rollout of any duration keeps only its record (the first ``record_s``) at full rate;
the Welch PSDs, lift-off and flights cover the whole window, accumulated chunk by chunk
(docs/engine.md, 'Memory'). Each is checked against an independent whole-record
computation: scipy.signal.welch, the whole-series flight finder, and a second run of the
same scenario that records everything.
"""

import numpy as np
import pytest
from scipy import signal

from skidder import analytic
from skidder.analytic import RecordError, WelchStream


def _chunks(rng, n, hi):
    """Random chunk boundaries over n samples, some shorter than one Welch step, some 1."""
    cuts, i = [], 0
    while i < n:
        k = int(rng.choice([1, 3, int(rng.integers(1, hi))]))
        cuts.append((i, min(n, i + k)))
        i += k
    return cuts


@pytest.mark.parametrize("fs, n, res, overlap, nch", [
    (1000.0, 40_003, 0.125, 0.75, 3),    # the engine's: 8 s segments, 2 s steps, odd tail
    (200.0, 9_999, 0.3, 0.5, 1),         # an odd segment length (667): no Nyquist bin
    (100.0, 4_000, 1.0, 0.0, 2),         # no overlap
])
def test_welch_stream_is_scipys_welch_on_the_whole_record(fs, n, res, overlap, nch):
    rng = np.random.default_rng(7)
    # a random walk plus noise: a strong mean and trend per segment, which the
    # per-segment mean removal must take out the same way
    x = rng.standard_normal((n, nch)).cumsum(axis=0) * 0.05 + rng.standard_normal((n, nch))
    ws = WelchStream(fs, nch, resolution_hz=res, overlap=overlap)
    for a, b in _chunks(rng, n, 3 * int(fs / res)):
        ws.push(x[a:b, 0] if nch == 1 and b - a > 5 else x[a:b])
    got = ws.result()
    nper = int(round(fs / res))
    f, p = signal.welch(x, fs=fs, window="hann", nperseg=nper, noverlap=int(round(overlap * nper)),
                        detrend="constant", scaling="density", axis=0)
    np.testing.assert_array_equal(got.freq_hz, f)
    # rounding only: the sums run in another order (relative 1e-12 of each bin's scale)
    np.testing.assert_allclose(got.psd, p, rtol=1e-11, atol=1e-12 * p.max())
    assert got.n_segments == analytic.welch_segments(n, nper, int(round(overlap * nper)))
    assert got.dof == analytic.welch_psd(x, fs, resolution_hz=res, overlap=overlap).dof


def test_welch_stream_refuses_a_record_shorter_than_a_segment():
    ws = WelchStream(100.0, 1, resolution_hz=0.125)      # 8 s = 800 samples
    ws.push(np.zeros(799))
    with pytest.raises(RecordError, match="too short"):
        ws.result()
    with pytest.raises(RecordError, match="channels"):
        ws.push(np.zeros((5, 2)))


def test_flight_counter_chunk_by_chunk_is_the_whole_series_finder():
    """Flights (>= FLIGHT_MIN_STEPS steps off the ground) decided per chunk with M - 1 steps
    of margin either side equal `_flights` on the whole series, including runs that
    straddle chunk edges and runs of exactly M - 1 and M steps at the edges."""
    from skidder.bridge.engine._flights import FLIGHT_MIN_STEPS as M, _FlightCounter, _flights, _runs

    rng = np.random.default_rng(11)
    n, n0, n_rec = 20_000, 3_000, 12_345
    raw = np.zeros((n, 4), dtype=bool)
    for i in range(4):              # runs of every length around M, and a few long flights
        for start in rng.integers(0, n - 600, 300):
            raw[start:start + int(rng.choice([1, M - 1, M, M + 1, 37, 500]))] = True
    raw[1_999:1_999 + M - 1, 0] = True      # straddling the 2,000-step edge, one short of M
    raw[3_999:3_999 + M, 1] = True          # straddling it, exactly M
    ref = _flights(raw, M)
    rec = np.zeros((n_rec, 4), dtype=bool)
    fc = _FlightCounter(n0, n_rec)
    for a, b in [(a, min(n, a + 2000)) for a in range(0, n, 2000)]:
        fc.push(a, raw[a:b], rec)
    fc.finish(rec)
    np.testing.assert_array_equal(rec, ref[:n_rec])
    np.testing.assert_array_equal(fc.airborne, ref.sum(axis=0))
    assert fc.all_airborne == int(ref.all(axis=1).sum())
    np.testing.assert_array_equal(fc.lost_window, ref[n0:].sum(axis=0))
    np.testing.assert_array_equal(fc.chatter, (raw & ~ref)[n0:].sum(axis=0))
    longest = [max((b - a for a, b in zip(*_runs(ref[:, i]))), default=0) for i in range(4)]
    np.testing.assert_array_equal(fc.longest, longest)


@pytest.mark.parametrize("p_lost", [0.05, 0.5, 0.95])
def test_flight_finder_is_the_definition_step_by_step(p_lost):
    """`_flights`, the reference of the counter tests, against its definition applied step by
    step: a step is in a flight when the run of lost steps through it is >= M long
    (edges of the array included; an off-by-one in a run's end or length fails)."""
    from skidder.bridge.engine._flights import FLIGHT_MIN_STEPS as M, _flights, _runs

    rng = np.random.default_rng(int(p_lost * 100))
    raw = rng.random((3_000, 3)) < p_lost
    raw[:M, 0] = True                  # a run of exactly M at the start ...
    raw[M, 0] = False
    raw[-(M - 1):, 1] = True           # ... one of M - 1 at the end
    raw[-M, 1] = False
    want = np.zeros_like(raw)
    for c in range(raw.shape[1]):
        for t in range(raw.shape[0]):
            if raw[t, c]:
                a = t
                while a > 0 and raw[a - 1, c]:
                    a -= 1
                b = t
                while b + 1 < raw.shape[0] and raw[b + 1, c]:
                    b += 1
                want[t, c] = b - a + 1 >= M
    np.testing.assert_array_equal(_flights(raw, M), want)
    assert want[:M, 0].all() and not want[-(M - 1):, 1].any()
    starts, ends = _runs(raw[:, 2])
    assert int((ends - starts).sum()) == int(raw[:, 2].sum())
    assert np.all(raw[starts, 2]) and np.all(raw[ends - 1, 2])


def test_flight_counter_with_uneven_chunks():
    from skidder.bridge.engine._flights import FLIGHT_MIN_STEPS as M, _FlightCounter, _flights

    rng = np.random.default_rng(5)
    n = 6_000
    raw = rng.random((n, 4)) < 0.4          # dense chatter: runs of all lengths everywhere
    ref = _flights(raw, M)
    rec = np.zeros((n, 4), dtype=bool)
    fc = _FlightCounter(0, n)
    for a, b in _chunks(rng, n, 50):
        fc.push(a, raw[a:b], rec)
    fc.finish(rec)
    np.testing.assert_array_equal(rec, ref)
    np.testing.assert_array_equal(fc.airborne, ref.sum(axis=0))


@pytest.mark.engine
def test_a_partial_record_loses_nothing_of_the_whole_window():
    """One contact run over pasture at 10 km/h (flights on every wheel), recorded whole
    and recorded for 4 s: the accumulated statistics of both equal what the whole
    record gives by the whole-record methods (welch_psd, the mean of the flight mask),
    and the partial record is the whole one's first part."""
    from skidder.bridge.compare import engine_channels
    from skidder.bridge.engine import RunSpec, build, simulate
    from skidder.bridge.terrain import synthesize

    p = analytic.load_params("table3")
    V, dur = 10 / 3.6, 20.0
    hf = synthesize(analytic.terrain("pasture"), p, speed_mps=V, duration_s=dur, seed=2)
    em = build(p, vehicle="13dof", tires="contact", hfield=hf, speed_mps=V)
    full, part = (simulate(RunSpec(em, hf, V), duration_s=dur, progress=False, record_s=rs)
                  for rs in (None, 4.0))
    assert full.recorded_all and not part.recorded_all
    n = part.time_s.size
    assert n == int(round((part.analysis_start_s + 4.0) / part.dt_s))
    w = full.window
    fs = 1 / full.dt_s
    ride = np.column_stack([engine_channels(full, analytic.model13(p)),
                            full.sensors["seat_x"], full.sensors["seat_y"]])
    ref = analytic.welch_psd(ride[w], fs)
    # VDV of the whole record weighted from rest (Wk for z, We for theta, phi), over the window
    vdv = [analytic.vdv(analytic.weight_signal(ride[:, j], fs, wname)[w], fs)
           for j, (_, wname) in enumerate(analytic.RIDE_CHANNELS.values())]
    for r in (full, part):
        assert r.window_stats.ride_welch.n_segments == ref.n_segments
        scale = ref.psd.max(axis=0)          # each channel in its own units
        np.testing.assert_allclose(r.window_stats.ride_welch.psd / scale, ref.psd / scale, rtol=1e-11, atol=1e-12)
        # the same filter sections and sums, in chunks instead of at once: rounding only
        np.testing.assert_allclose(list(r.window_stats.ride_vdv.values()), vdv, rtol=1e-12)
        # the whole-record mask's mean: what contact_loss_fraction was before streaming
        np.testing.assert_array_equal(r.window_stats.contact_loss_fraction, full.contact_lost[w].mean(axis=0))
        assert r.findings.airborne_s.tolist() == (full.contact_lost.sum(axis=0) * full.dt_s).tolist()
    assert full.window_stats.contact_loss_fraction.min() > 0.01        # the case does exercise flights
    for name in ("q", "qacc", "tire_force_n", "contact_lost", "wheel_x_m", "tire_z_m"):
        np.testing.assert_array_equal(getattr(part, name), getattr(full, name)[:n])
    np.testing.assert_array_equal(part.sensors["seat_z"], full.sensors["seat_z"][:n])


@pytest.mark.parametrize("pending_s", [None, 1e9, 2.5])
def test_chunks_that_wait_for_the_weighting_filters_give_the_same_vdv(monkeypatch, pending_s):
    """The window's VDV filters wait for scipy.signal (loaded on a thread of its own while
    the first chunks step), and so do its Welch sums (scipy's Hann window): chunks pushed
    before it has loaded are taken in later, in order.
    pending_s None: the filters at once; 1e9: every chunk waits to the end; 2.5 s: the wait
    is cut short when its chunks pass 2.5 s (PENDING_STEPS). All three give what the whole
    series weighted from rest gives (analytic.weight_signal, then analytic.vdv over the
    window) and scipy.signal.welch of the window."""
    import threading

    from skidder.bridge.engine import _window

    fs, n, n0 = 500.0, 6_001, 1_234
    rng = np.random.default_rng(5)
    x = rng.standard_normal((n, 5))              # z, seat x, seat y (phys); theta, phi (qacc)
    if pending_s is not None:
        monkeypatch.setattr(_window, "_LOADED", threading.Event())     # never loaded ...
        monkeypatch.setattr(_window, "start_loading", lambda: None)    # ... by a thread
        monkeypatch.setattr(_window, "PENDING_STEPS", pending_s * fs)
    win = _window._Window(1 / fs, {"cols": [0, 1, 2], "g_rows": [], "g_src": []}, 9.81, (0, 1))
    waited = []
    for a, b in _chunks(rng, n, 700):
        phys, qacc = x[a:b, :3], x[a:b, 3:]
        win.push(min(max(n0 - a, 0), b - a), qacc, phys, phys, np.ones((b - a, 4)))
        waited.append(win.welch is None)
    welch, vdv = win.result()
    ride = x[:, [0, 3, 4, 1, 2]]                 # STREAM_CHANNELS: z, theta, phi, seat x, y
    ref = [analytic.vdv(analytic.weight_signal(ride[:, j], fs, wname)[n0:], fs)
           for j, (_, wname) in enumerate(analytic.RIDE_CHANNELS.values())]
    # the same filter sections chunk by chunk instead of at once: rounding only
    np.testing.assert_allclose(list(vdv.values()), ref, rtol=1e-12)
    psd = analytic.welch_psd(ride[n0:], fs).psd          # scipy.signal.welch on the window
    # rounding only: the segment sums run in another order (as the WelchStream test above)
    np.testing.assert_allclose(welch.psd, psd, rtol=1e-11, atol=1e-12 * psd.max())
    if pending_s == 2.5:       # the cut: it waited, then filtered before the end
        assert waited[0] and not waited[-1]
    else:
        assert all(waited) == (pending_s is not None)


def test_gravity_in_the_site_frame_is_scipys_inverse_rotation():
    """The rollout's gravity removal (`_layout._Columns.remove_gravity`: g R^T e_z from the sites'
    worldz sensors) against scipy's Rotation of MuJoCo's own site frames, at a pose turned
    about every axis, on every accelerometer (the world axis taken in the wrong frame, a
    component or site mixed up, or a sign slip, turns gravity the wrong way)."""
    import mujoco
    from scipy.spatial.transform import Rotation

    from skidder.bridge.engine import RunSpec, build
    from skidder.bridge.engine._rollout import _Run
    from skidder.bridge.terrain import synthesize

    p = analytic.load_params("table3")
    hf = synthesize(analytic.terrain("forestry"), p, speed_mps=1.4, duration_s=4.0, seed=0)
    em = build(p, vehicle="13dof", tires="contact", hfield=hf, speed_mps=1.4)
    run = _Run(RunSpec(em, hf, 1.4), 4.0)
    m = em.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    d.qpos[:] = em.qpos_design
    hinge = [m.jnt_qposadr[j] for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    d.qpos[hinge] += rng.uniform(-0.4, 0.4, len(hinge))
    mujoco.mj_forward(m, d)
    sens = d.sensordata[None, :].copy()
    phys = sens[:, :run.cols.nphys].copy()
    run.cols.remove_gravity(phys, sens)
    up = -m.opt.gravity
    n_acc = 0
    for i in range(m.nsensor):
        if m.sensor_type[i] != mujoco.mjtSensor.mjSENS_ACCELEROMETER:
            continue
        R = d.site(int(m.sensor_objid[i])).xmat.reshape(3, 3)
        assert np.abs(R - np.eye(3)).max() > 0.05           # the site is turned
        adr = m.sensor_adr[i]
        want = sens[0, adr:adr + 3] - Rotation.from_matrix(R).apply(up, inverse=True)
        # |g| ~ 10 and unit axes: a few ulps of 10 (2e-15 each) per product
        np.testing.assert_allclose(phys[0, adr:adr + 3], want, rtol=0, atol=1e-13)
        n_acc += 1
    assert n_acc == 5
    other = np.setdiff1d(np.arange(run.cols.nphys), run.cols.g_cols)
    np.testing.assert_array_equal(phys[0, other], sens[0, other])    # the rest untouched


@pytest.mark.engine
@pytest.mark.parametrize("vehicle", ["3dof", "13dof"])
def test_seat_fore_aft_and_lateral_spectra_agree_with_the_analytic_ones(vehicle):
    """The seat's x and y accelerations, accumulated by the rollout for A(8), against the
    linear model's seat_x, seat_y outputs as Welch sees them (compare), bonded over 60 s of
    forestry at 5 km/h: the same realisation on both sides, so the band rms agree to the
    twin's level-4 accuracy (measured 0.6-3.9 %; 8 % allows the implicitfast and contact
    terms of docs/twin.md's budget). A sign or axis slip (x for y, gravity left in) is
    tens of percent."""
    from skidder.bridge.scenario import Scenario
    from skidder.bridge.studies import run_twin

    s = Scenario.create(None, vehicle=vehicle, terrain="forestry", speed_mps=5 / 3.6,
                        duration_s=60.0, seed=1, tires=("bonded",))
    c = run_twin(s, progress=False).comparisons["bonded"]
    f = c.channels["z"].freq_hz
    for j in (0, 1):
        e = analytic.band_rms(f, c.seat_xy_psd_engine[:, j], band_hz=(0.5, 20.0))
        a = analytic.band_rms(f, c.seat_xy_psd_analytic[:, j], band_hz=(0.5, 20.0))
        assert e / a == pytest.approx(1.0, abs=0.08), ("x", "y")[j]


@pytest.mark.engine
@pytest.mark.parametrize("flat", [True, False])
def test_bonded_record_path_and_energy_are_their_definitions(flat):
    """A bonded run's traversed path is the surface under the wheel centres, and its peak
    energy ratio is max 1/2 (qdot' M qdot + q' K q) / E_ref over the run. Synthesised
    ribbons are flat across y, so the rollout reads the path off each track's line
    (np.interp); with a ribbon tilted across y it must fall back to the triangle formula
    (a line read there would miss the tilt by up to 1 mm)."""
    from skidder.bridge.engine import RunSpec, build, simulate
    from skidder.bridge.engine._rollout import _Run
    import dataclasses

    from skidder.bridge.terrain import synthesize

    p = analytic.load_params("table3")
    V, dur = 5 / 3.6, 4.0
    hf = synthesize(analytic.terrain("forestry"), p, speed_mps=V, duration_s=dur, seed=3)
    if not flat:
        z = np.array(hf.z_m, dtype=float)
        z[1] += 1e-3 * np.sin(np.arange(z.shape[1]) * 0.05)     # row 1 bounds the right ribbon
        hf = dataclasses.replace(hf, z_m=z)
    em = build(p, vehicle="13dof", tires="bonded", hfield=hf, speed_mps=V)
    spec = RunSpec(em, hf, V)
    run = _Run(spec, dur)
    assert run.ground.flat_ribbons == flat
    r = simulate(spec, duration_s=dur, progress=False)
    want = hf.elevation(r.wheel_x_m, r.wheel_y_m)
    if flat:   # np.interp against the triangle formula: rounding of x ~ 40 m over dx, 1e-13 m
        np.testing.assert_allclose(r.wheel_path_m, want, rtol=0, atol=1e-12)
    else:      # the general formula itself
        np.testing.assert_array_equal(r.wheel_path_m, want)
    lin = analytic.model13(p)
    M, K = np.asarray(lin.M), np.asarray(lin.K)
    E = 0.5 * (np.einsum("ni,ij,nj->n", r.qdot, M, r.qdot) + np.einsum("ni,ij,nj->n", r.q, K, r.q))
    # the rollout's from Cholesky factors: the same sums in another order, rounding only
    assert r.findings.peak_energy_ratio == pytest.approx(E.max() / run.monitor.E_ref, rel=1e-12)


@pytest.mark.engine
@pytest.mark.parametrize("tires, q_rtol, chunk_s", [("contact", 1e-7, None), ("bonded", 1e-10, None),
                                                    ("contact", 1e-7, 30.0)],
                         ids=["contact", "bonded", "contact-chunks-cut-to-the-room"])
def test_a_repeating_terrain_is_the_same_run_as_its_whole_grid(tires, q_rtol, chunk_s):
    """A run over three periods of a terrain that repeats (its grid holds one period, the
    engine moves the hfield a period ahead between chunks: Heightfield.wrap) against the
    same run over that period tiled out along the whole run (a grid that never moves).

    The two differ only in where the hfield sits, i.e. in the rounding of the spheres'
    coordinates in its frame (~1e-14 m); the contact solver and the prism edges amplify
    it: measured 7e-10 of q's range in contact mode and 5e-13 bonded, asserted 100x
    above. A grid moved one cell wrong would put the wheels on other ground (mm). Chunks
    of 30 s asked for are cut to the ~10 s the grid leaves room for (moved later, so at
    other steps: rounding again)."""
    from skidder.bridge.engine._rollout import CHUNK_S
    from skidder.bridge.engine import RunSpec, build, simulate
    import dataclasses

    from skidder.bridge.terrain import synthesize

    p = analytic.load_params("table3")
    V, dur = 5 / 3.6, 45.0
    hf = synthesize(analytic.terrain("forestry"), p, speed_mps=V, duration_s=dur, seed=4,
                    period_max_s=15.0)
    from_m, n_cells = hf.wrap
    i0 = int(np.ceil((from_m - hf.x0_m) / hf.dx_m))
    j = np.arange(int((V * (dur + 40.0)) / hf.dx_m))
    src = np.where(j < i0, j, i0 + (j - i0) % n_cells)      # the period tiled out
    tiled = dataclasses.replace(hf, z_m=hf.z_m[:, src], wrap=None)
    runs = []
    for h in (hf, tiled):
        em = build(p, vehicle="13dof", tires=tires, hfield=h, speed_mps=V)
        at = em.model.geom_pos.copy()
        runs.append(simulate(RunSpec(em, h, V), duration_s=dur, progress=False,
                             chunk_s=chunk_s if h is hf and chunk_s else CHUNK_S))
        np.testing.assert_array_equal(em.model.geom_pos, at)     # the caller's model stays
    wrapped, whole = runs
    # the run did go past the wrapped grid, at least two periods
    assert wrapped.wheel_x_m[-1].min() > hf.x_end_m + hf.meta["period_m"]
    scale = np.abs(whole.q).max(axis=0)
    np.testing.assert_allclose(wrapped.q / scale, whole.q / scale, rtol=0, atol=q_rtol)
    np.testing.assert_allclose(wrapped.wheel_path_m, whole.wheel_path_m, rtol=0, atol=1e-12)
    ps = whole.window_stats.ride_welch.psd.max(axis=0)
    np.testing.assert_allclose(wrapped.window_stats.ride_welch.psd / ps, whole.window_stats.ride_welch.psd / ps, rtol=0,
                               atol=10 * q_rtol)
    n_win = wrapped.total_steps - wrapped.window.start
    np.testing.assert_allclose(wrapped.window_stats.contact_loss_fraction, whole.window_stats.contact_loss_fraction,
                               rtol=0, atol=5 / n_win)     # a chatter step or two may flip
    if tires == "contact":
        assert whole.window_stats.contact_loss_fraction.max() > 0.01    # lift-off exercised


@pytest.mark.engine
def test_a_repeating_terrain_refuses_what_it_cannot_carry(monkeypatch):
    """A repeating grid (Heightfield.wrap) serves the distance it was synthesised for, as
    a whole grid does; a wheel wider than its guard is refused; and a vehicle that
    outran the grid between two moves of the hfield stops the run, naming the time."""
    from skidder.bridge.engine import EngineError, RunSpec, build, simulate
    from skidder.bridge.engine import _rollout
    from skidder.bridge.terrain import disc_profile_heightfield, synthesize

    p = analytic.load_params("table3")
    V = 5 / 3.6
    hf = synthesize(analytic.terrain("forestry"), p, speed_mps=V, duration_s=30.0, seed=4,
                    period_max_s=15.0)
    em = build(p, vehicle="13dof", tires="contact", hfield=hf, speed_mps=V)
    with pytest.raises(EngineError, match=r"synthesised for 41\.7 m analysed.*duration_s >= 37\.5"):
        simulate(RunSpec(em, hf, V), duration_s=37.5, progress=False)
    wide = disc_profile_heightfield(hf, 2.5)      # a 2.5 m disc: past the 2 m guard
    with pytest.raises(EngineError, match=r"reaching 2\.5\d m does not fit .* period_max_s=None"):
        simulate(RunSpec(build(p, vehicle="13dof", tires="contact", hfield=wide, speed_mps=V), wide, V),
                 duration_s=30.0, progress=False)
    # chunks longer than the room the grid leaves: the check after each chunk catches it
    setup = _rollout._Run._setup_wrap

    def no_room(self, *a):
        setup(self, *a)
        self.max_chunk_steps = None
    monkeypatch.setattr(_rollout._Run, "_setup_wrap", no_room)
    from skidder.bridge.engine import SPHERE_RADIUS_M
    edge = hf.x_end_m - 2.0 - SPHERE_RADIUS_M       # the guard, then the sphere
    with pytest.raises(EngineError, match=r"outran its terrain's grid near t = \d+\.\d s \(front "
                       rf"wheel at x = [\d.]+ m, the grid placed to {edge:.2f} m\)"):
        simulate(RunSpec(em, hf, V), duration_s=30.0, progress=False, chunk_s=30.0)


@pytest.mark.engine
def test_progress_may_be_a_callback():
    """simulate(progress=callable) reports (done, total) steps of all runs together as the
    chunks are processed, rising to the total, and leaves the runs as without it."""
    from skidder.bridge.engine import RunSpec, build, simulate
    from skidder.bridge.terrain import synthesize

    p, V = analytic.load_params("table3-unsuspended"), 5 / 3.6
    hf = synthesize(analytic.terrain("forestry"), p, speed_mps=V, duration_s=4.0, seed=1)
    specs = [RunSpec(build(p, vehicle="3dof", tires=t, hfield=hf, speed_mps=V), hf, V)
             for t in ("bonded", "contact")]
    seen = []
    got = simulate(specs, duration_s=4.0, chunk_s=2.0, progress=lambda n, tot: seen.append((n, tot)))
    total = sum(r.total_steps for r in got)
    assert len(seen) >= 4 and all(t == total for _, t in seen)
    assert [n for n, _ in seen] == sorted(n for n, _ in seen) and seen[-1][0] == total
    plain = simulate(specs, duration_s=4.0, chunk_s=2.0, progress=False)
    for a, b in zip(got, plain):
        np.testing.assert_array_equal(a.q, b.q)
