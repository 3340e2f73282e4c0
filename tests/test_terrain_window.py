"""The moving heightfield window (docs/engine.md, 'The moving heightfield window'):
heights synthesised block by block equal the whole grid's, a windowed terrain reads as
the whole grid, and a run whose hfield moves with the vehicle is the whole grid's run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skidder import analytic
from skidder.bridge.terrain import HeightfieldError, synthesize, windowed
from skidder.bridge.terrain import _heightfield, _stream

V = 5 / 3.6
SEED = 4
P = analytic.load_params("table3")
PSD = analytic.terrain("forestry")


def _pair(duration_s=40.0, **kw):
    """The same non-repeating terrain whole and synthesised block by block."""
    a = dict(speed_mps=V, duration_s=duration_s, seed=SEED, period_max_s=None, **kw)
    return synthesize(PSD, P, window=False, **a), synthesize(PSD, P, window=True, **a)


def _f32_step(hf) -> float:
    """The grid's float32 storage step near its top: span * 2^-24, m."""
    lo, hi = hf.elevation_range()
    return (hi - lo) * 2.0 ** -24


@pytest.mark.parametrize("line_chunk", [1 << 16, 400])
def test_block_synthesis_is_the_whole_grids_inverse_fft(monkeypatch, line_chunk):
    """The block-wise chirp-z evaluation against the whole grid's one inverse FFT (a
    second method) and, at a few columns, the cosine sum typed out (a third). The lines
    in one chirp-z transform a block, and in chunks of 400 (three of the 996, the last
    shorter and zero-padded: a chunk's offset or padding mishandled moves every height).

    Both are sums of ~1,000 cosines in float64: rounding ~ eps * sum |A_k| ~ 1e-16 m
    (sum |A_k| ~ 0.4 m). Asserted 1e-3 of the float32 step MuJoCo stores the grid in
    (span 2^-24 ~ 1.2e-8 m), so the stored grids differ only where a height lies within
    that of a rounding boundary: at most one step, at a fraction of the values < 1 %
    (expected ~1e-3 from the tolerance). Small blocks (500 columns, a cache of 4) put
    ~20 block seams and cache evictions in the grid, and the grid runs past one period
    (the lead-in makes it longer than the period: columns past N wrap)."""
    monkeypatch.setattr(_stream, "BLOCK_COLS", 500)
    monkeypatch.setattr(_stream, "LINE_CHUNK", line_chunk)
    whole, win = _pair()
    src = win.source
    n_chunks = -(-src.K // min(line_chunk, src.K))
    assert n_chunks == (1 if line_chunk > src.K else 3) and src.K % line_chunk != 0
    assert src.nx == whole.z_m.shape[1] > src.N                 # past one period
    step = _f32_step(whole)
    z = win.columns(0, src.nx)
    np.testing.assert_allclose(z, whole.z_m, rtol=0, atol=1e-3 * step)
    # out of order and across seams: the cache hands back the same numbers
    for c0, c1 in ((7003, 7777), (499, 1501), (0, 3), (src.nx - 10, src.nx)):
        np.testing.assert_array_equal(win.columns(c0, c1), z[:, c0:c1])
    # the cosine sum typed out (right track, rows 0 and 1), past the ramp
    c = whole.components
    gain = _heightfield.interpolation_gain(c.n_cpm, whole.dx_m)
    for i in (5000, 8000, src.nx - 1):
        x = whole.x0_m + whole.dx_m * i
        direct = np.sum(c.amp_m / gain * np.cos(2 * np.pi * c.n_cpm * x + c.phase_rad))
        assert z[0, i] == pytest.approx(direct, abs=1e-9)    # x's own rounding * n * A: ~1e-12
    # the stored float32 grid: equal but for rare one-step flips
    d_whole = whole.mujoco_hfield().data
    d_win = np.concatenate([win.window_data(c0) for c0 in (0,)], axis=1)
    n = d_win.shape[1]
    diff = d_win[:, :n - 1].astype(float) - d_whole[:, :n - 1]
    assert np.count_nonzero(diff) <= 0.01 * diff.size
    assert np.abs(diff).max() <= 2.0 ** -23


def test_a_blocks_memory_is_a_chunks_not_the_lines():
    """A block of a terrain with 10^6 lines (more than 8 h's 716,423) made in bounded
    memory: tracemalloc's peak over one block (numpy reports its buffers to it) below
    32 MB. Chunked, the arrays alive at once are the chirp filter and a transform's
    buffers (next_fast_len(2^16 + 2^17 - 1) = 196,608 points x 16 B = 3.1 MB, ~4 of
    them), a chunk's lines and phasors (~8 arrays of 2^16 complex, 1 MB each) and the
    block (4 x 2^17 float64, 4.2 MB, with its two tracks): at most ~26 MB (measured 15).
    One transform of every line needs >= 4 arrays of 10^6 complex (64 MB) and a
    1.1e6-point filter (18 MB), and holding the lines 32 MB: any of those fails (one
    transform, LINE_CHUNK raised past K: 89 MB). The block's heights at three columns
    against the cosine sum typed out (the chunks' offsets: 1e-9 of heights ~1)."""
    import tracemalloc
    K, N, k_lo = 1_000_000, 1 << 22, 17
    rng = np.random.default_rng(5)
    phase = rng.uniform(0, 2 * np.pi, (2, K))

    def coefs(sl):             # unit lines of random phase: made for the slice asked
        return (np.exp(1j * phase[0, sl]) / K, np.exp(1j * phase[1, sl]) / K)

    src = _stream.CosineSource(coefs, K, k_lo, N, 3 * _stream.BLOCK_COLS, 0.0, 0.01, None)
    src.block(0)               # the chirp filter and the FFT plans, made once
    tracemalloc.start()
    try:
        z = src.block(1)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32e6, f"{peak / 1e6:.1f} MB"
    k = k_lo + np.arange(K)
    for b in (0, 12_345, _stream.BLOCK_COLS - 1):
        i = _stream.BLOCK_COLS + b
        for t, row in ((0, 0), (1, 2)):
            direct = np.sum(np.cos(2 * np.pi * ((k * i) % N) / N + phase[t])) / K
            assert z[row, b] == pytest.approx(direct, abs=1e-9)


def test_a_windowed_terrain_reads_as_its_whole_grid():
    """elevation and wheel_path through the views (the record's path, level 4's plain
    surface) against the whole grid's, at points spread over the run and across view
    edges: the same interpolation of the same stored heights, the view's x0 rounded
    differently (x eps ~1e-14 m * slope < 1e-13 m); asserted 1e-12 m."""
    whole, win = _pair()
    rng = np.random.default_rng(SEED)
    x = rng.uniform(whole.x0_m + 0.1, whole.x_end_m - 0.1, size=(400, 4))
    y = np.broadcast_to(np.array([-1, 1, -1, 1]) * whole.half_track_m, x.shape)
    np.testing.assert_allclose(win.elevation(x, y), whole.elevation(x, y), rtol=0, atol=1e-12)
    tracks = ("right", "left", "right", "left")
    np.testing.assert_allclose(win.wheel_path(x, tracks, 0.03), whole.wheel_path(x, tracks, 0.03),
                               rtol=0, atol=1e-12)
    assert win.x_end_m == whole.x_end_m and win.n_columns == whole.z_m.shape[1]
    assert win.z_m.shape[1] == win.meta["window"]["columns"] < whole.z_m.shape[1]


@pytest.mark.engine
@pytest.mark.parametrize("tires, q_rtol", [("contact", 1e-7), ("bonded", 1e-10)])
def test_a_run_on_a_moving_window_is_the_whole_grids_run(tires, q_rtol):
    """The same terrain whole (a fixed hfield) and as a 12 m window (1,200 columns) that
    the engine rewrites and moves ~8 times over the 97 m run.

    The heights under every wheel are the same stored values; the runs differ only in
    where the hfield geom sits, i.e. in the rounding of the spheres' coordinates in its
    frame, as a repeating terrain's moved grid (tests/test_streaming.py: measured 7e-10
    of q's range in contact mode and 5e-13 bonded there): the same tolerances, 100x
    above; here measured 1.1e-10 and 1e-11. A window one cell off fails it
    (`test_a_window_one_cell_off_is_other_ground`)."""
    from skidder.bridge.engine import RunSpec, build, simulate

    whole, _ = _pair()
    win = windowed(whole, window_cols=1200)
    runs = []
    for h in (whole, win):
        em = build(P, vehicle="13dof", tires=tires, hfield=h, speed_mps=V)
        data = em.model.hfield_data.copy()
        runs.append(simulate(RunSpec(em, h, V), duration_s=40.0, progress=False))
        np.testing.assert_array_equal(em.model.hfield_data, data)   # the caller's model stays
    a, b = runs
    assert b.wheel_x_m[-1].min() > win.x0_m + 6 * 1200 * win.dx_m     # the window moved
    scale = np.abs(a.q).max(axis=0)
    np.testing.assert_allclose(b.q / scale, a.q / scale, rtol=0, atol=q_rtol)
    np.testing.assert_allclose(b.wheel_path_m, a.wheel_path_m, rtol=0, atol=1e-12)
    ps = a.window_stats.ride_welch.psd.max(axis=0)
    np.testing.assert_allclose(b.window_stats.ride_welch.psd / ps, a.window_stats.ride_welch.psd / ps,
                               rtol=0, atol=10 * q_rtol)
    n_win = a.total_steps - a.window.start
    np.testing.assert_allclose(b.window_stats.contact_loss_fraction,
                               a.window_stats.contact_loss_fraction, rtol=0, atol=5 / n_win)
    # the energy is quadratic in q and qdot, which agree to q_rtol (<= 1e-7) of their range:
    # 1e-6 leaves a factor 5 for the peak's sample
    assert b.findings.peak_energy_ratio == pytest.approx(a.findings.peak_energy_ratio, rel=1e-6)
    if tires == "contact":
        assert a.window_stats.contact_loss_fraction.max() > 0.01    # lift-off exercised


@pytest.mark.engine
def test_a_window_one_cell_off_is_other_ground(monkeypatch):
    """The previous test can fail: the window's geom placed one cell (1 cm) ahead of its
    heights puts the wheels on ground ~1 cm of slope away (mm of height): q differs by
    far more than its 1e-7 of the range."""
    from skidder.bridge.engine import RunSpec, build, simulate
    from skidder.bridge.engine import _ground

    whole, _ = _pair(duration_s=20.0)
    win = windowed(whole, window_cols=1200)
    place = _ground._Slide.place_ground

    def off(self, x):
        moved = self.c0
        place(self, x)
        if self.c0 != moved and self.c0 > 0:
            self.model.geom_pos[self.ground_geom, 0] += self.hf.dx_m
    monkeypatch.setattr(_ground._Slide, "place_ground", off)
    runs = [simulate(RunSpec(build(P, vehicle="13dof", tires="contact", hfield=h, speed_mps=V), h, V),
                     duration_s=20.0, progress=False) for h in (whole, win)]
    scale = np.abs(runs[0].q).max(axis=0)
    assert np.abs((runs[1].q - runs[0].q) / scale).max() > 1e-4


def test_the_window_is_the_default_for_long_grids_only(monkeypatch):
    """synthesize's default: a grid that does not repeat is windowed past WINDOW_MIN_M
    (here lowered to 50 m) and whole below it, where it is the very array as before; a
    repeating grid (period_max_s) is never windowed."""
    a = dict(speed_mps=V, duration_s=40.0, seed=SEED, period_max_s=None)
    short = synthesize(PSD, P, **a)
    assert short.source is None
    np.testing.assert_array_equal(short.z_m, synthesize(PSD, P, window=False, **a).z_m)
    monkeypatch.setattr(_heightfield, "WINDOW_MIN_M", 50.0)
    assert synthesize(PSD, P, **a).source is not None
    rep = synthesize(PSD, P, speed_mps=V, duration_s=40.0, seed=SEED, period_max_s=15.0)
    assert rep.wrap is not None and rep.source is None
    with pytest.raises(HeightfieldError, match="window"):
        synthesize(PSD, P, speed_mps=V, duration_s=40.0, seed=SEED, period_max_s=15.0, window=True)


def test_a_windowed_terrain_refuses_what_needs_the_whole_grid(tmp_path):
    """What reads z_m as the whole grid refuses a windowed terrain, naming the remedy,
    and writes nothing (obstacles and a disc profile are made in its blocks:
    tests/test_obstacle_window.py)."""
    _, win = _pair()
    with pytest.raises(HeightfieldError, match="window=False"):
        win.save(tmp_path / "t.npz")
    assert not list(tmp_path.iterdir())
    with pytest.raises(HeightfieldError, match="view"):
        win.elevation_line(win.half_track_m)
    rep = synthesize(PSD, P, speed_mps=V, duration_s=40.0, seed=SEED, period_max_s=15.0)
    with pytest.raises(HeightfieldError, match="repeating"):
        windowed(rep)
    with pytest.raises(HeightfieldError, match="window_cols"):
        windowed(dataclasses.replace(rep, wrap=None), window_cols=1)


@pytest.mark.engine
def test_flat_ribbons_are_judged_on_the_whole_grid():
    """The bonded record's path takes the line along a track only where the ribbon is
    flat across y along the whole grid: a windowed grid whose rows part after its first
    window (a bump on row 1 only, 60 m on) is not judged on that window alone."""
    from skidder.bridge.engine import build
    from skidder.bridge.engine._ground import _Ground

    whole, _ = _pair()
    z = np.array(whole.z_m)
    z[1, 6000:6010] += 0.01
    bumped = dataclasses.replace(whole, z_m=z)
    win = windowed(bumped, window_cols=1200)
    em = build(P, vehicle="13dof", tires="bonded", hfield=win, speed_mps=V)
    wx = np.array([1.0, 1.0, -2.0, -2.0])
    wy = np.array([-1, 1, -1, 1]) * whole.half_track_m
    args = (em, 0.03, wx, wy, V, 1e-3)
    assert not _Ground(win, *args).flat_ribbons and not _Ground(bumped, *args).flat_ribbons
    assert _Ground(windowed(whole, window_cols=1200), *args).flat_ribbons
    assert _Ground(_pair()[1], *args).flat_ribbons                  # CosineSource


def test_block_seams_at_the_real_block_size():
    """At the real block size (2^17 columns, a 1.4 km grid holds one seam): the columns
    either side of the seam, and the last block's (shorter, cut from a full-length
    transform), are the whole grid's to the first test's tolerance."""
    whole, win = _pair(duration_s=1000.0)
    B = _stream.BLOCK_COLS
    assert win.n_columns > B + 1000
    step = _f32_step(whole)
    for c0, c1 in ((B - 700, B + 700), (win.n_columns - 500, win.n_columns), (0, 500)):
        # the block sums agree with the whole grid's FFT to ~2e-18 m (docs/engine.md); a
        # thousandth of one float32 step is far below the height change from one column
        # to the next, so a block placed one column off fails
        np.testing.assert_allclose(win.columns(c0, c1), whole.z_m[:, c0:c1], rtol=0,
                                   atol=1e-3 * step)


@pytest.mark.engine
def test_a_long_files_scenario_runs_on_a_window_as_on_its_whole_grid(tmp_path, monkeypatch):
    """A terrain file longer than WINDOW_MIN_M (here lowered to 50 m for a 200 m file) is
    held once and driven on a moving window (scenario_heightfield): run_twin's engine run,
    level 3 (the record's path) and level 4 (the measured spectra) equal those over the
    whole grid, to the moving-window tolerance (q 1e-10 of its range bonded, the errors
    and ratios derived from it to 1e-8)."""
    from skidder.bridge.scenario import Scenario
    from skidder.bridge.studies import _twin, run_twin, scenario_heightfield

    rng = np.random.default_rng(SEED)
    d = 0.05 * np.arange(4001)
    n = rng.uniform(0.05, 5.0, 40)
    z = [sum(1e-3 / (1 + 3 * nk) * np.cos(2 * np.pi * nk * d + rng.uniform(0, 2 * np.pi))
             for nk in n) for _ in range(2)]
    rows = "\n".join(f"{a:.4f},{b * 1e3:.6f},{c * 1e3:.6f}" for a, b, c in zip(d, *z))
    f = tmp_path / "trail.csv"
    f.write_text("# two tracks\ndistance_m,right_mm,left_mm\n" + rows + "\n")
    s = Scenario.create(terrain=analytic.TerrainPSD(1e-4, 1.75, "file"), duration_s=60.0,
                        tires="bonded", terrain_file=str(f))
    whole = run_twin(s, progress=False)
    assert scenario_heightfield(s).source is None
    monkeypatch.setattr(_twin, "WINDOW_MIN_M", 50.0)
    hf = scenario_heightfield(s)
    assert hf.source is not None and hf.z_m.shape[1] < hf.n_columns
    win = run_twin(s, progress=False)
    a, b = whole.results["bonded"], win.results["bonded"]
    scale = np.abs(a.q).max(axis=0)
    np.testing.assert_allclose(b.q / scale, a.q / scale, rtol=0, atol=1e-10)
    ca, cb = whole.comparisons["bonded"], win.comparisons["bonded"]
    for ch in analytic.RIDE_CHANNELS:
        # q agrees to 1e-10 of its range (above); the level-3 error and the band-rms ratio,
        # sums of squares of q-linear signals, to 1e-8 with room for the Welch sums' rounding
        assert cb.channels[ch].nrms_error == pytest.approx(ca.channels[ch].nrms_error, abs=1e-8)
        assert cb.channels[ch].ratio == pytest.approx(ca.channels[ch].ratio, rel=1e-8)
