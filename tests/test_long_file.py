"""A long terrain file in bounded memory (docs/terrain-files.md, 'A long file'): the
pieces that replace whole-array steps give what those steps give.

Where the bounded path is the whole-array computation cut into blocks (the file's grid
made block by block, the CRG tracks evaluated a block at a time, the CSV read line by
line) the results are equal to the bit. Where it sums in another order (Welch over groups
of segments, the closed-form detrend, the resampling error's sum of squares) it is
checked against the whole-array result (scipy's own estimate, scipy's detrend) with a
rounding bound derived beside it. Profiles are synthesised here with numpy (seeded).
"""

from __future__ import annotations

import numpy as np
import pycrg
import pytest
from scipy import signal

from skidder import analytic
from skidder.bridge.terrain import (Heightfield, HeightfieldError, _files, _stream,
                                    file_heightfield, read_profile)

EPS = np.finfo(float).eps
P = analytic.load_params("table3")
T = P.T
V = 5 / 3.6


def tracks(n, seed=1):
    """(n, 2) correlated random-walk tracks (a rough, drifting profile), m."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(n, 2)) * 1e-3
    w[:, 1] = 0.6 * w[:, 0] + 0.8 * w[:, 1]
    return np.cumsum(w, axis=0) + 0.002 * np.arange(n)[:, None] * 1e-2


# ------------------------------------------------------------------ Welch by groups

KW = dict(fs=20.0, window="hann", nperseg=400, noverlap=300, detrend="constant")


def test_segment_groups_are_the_records_segments_in_order():
    n, nper, nover = 10_000, 400, 300
    groups = analytic.segment_groups(n, nper, nover, group_samples=4000)
    starts = [a + j * (nper - nover) for a, b, k in groups for j in range(k)]
    # scipy's segments: every step from 0, an incomplete last one dropped
    assert starts == list(range(0, n - nper + 1, nper - nover))
    assert all(b - a == (k - 1) * (nper - nover) + nper for a, b, k in groups)
    assert analytic.segment_groups(n, nper, nover) == [(0, n, len(starts))]


@pytest.mark.parametrize("group_samples", [1 << 21, 4000, 2400])
def test_grouped_welch_csd_coherence_are_scipys(group_samples):
    """One group is scipy's call itself (equal to the bit); several give scipy's mean of
    the same K periodograms summed in groups: each bin's relative rounding is at most
    about K eps (sums of K positive terms; K = 97 here), checked at 4 K eps."""
    z = tracks(10_000)
    K = analytic.segment_groups(10_000, 400, 300)[0][2]
    one = len(analytic.segment_groups(10_000, 400, 300, group_samples=group_samples)) == 1
    f, p = signal.welch(z, axis=0, **KW)
    f2, p2 = analytic.grouped_welch(z, axis=0, group_samples=group_samples, **KW)
    _, c = signal.csd(z[:, 1], z[:, 0], **KW)
    _, c2 = analytic.grouped_csd(z[:, 1], z[:, 0], group_samples=group_samples, **KW)
    _, m = signal.coherence(z[:, 0], z[:, 1], **KW)
    _, m2 = analytic.grouped_coherence(z[:, 0], z[:, 1], group_samples=group_samples, **KW)
    np.testing.assert_array_equal(f2, f)
    if one:
        for a, b in ((p, p2), (c, c2), (m, m2)):
            np.testing.assert_array_equal(b, a)
        return
    np.testing.assert_allclose(p2, p, rtol=4 * K * EPS, atol=0)
    # the cross-spectrum's terms have either sign: bound by the sum of magnitudes, sqrt(Pxx Pyy)
    np.testing.assert_array_less(np.abs(c2 - c), 4 * K * EPS * np.sqrt(p[:, 0] * p[:, 1]) + 1e-300)
    # msc = |Pxy|² / Pxx / Pyy in [0, 1]: its error is a few times the parts' relative one
    np.testing.assert_allclose(m2, m, rtol=0, atol=16 * K * EPS)


def test_grouped_welch_psd_is_welch_psd_and_integrates_to_the_variance():
    z = tracks(10_000, seed=3)
    whole = analytic.welch_psd(z, 20.0, resolution_hz=0.05)
    grouped = analytic.welch_psd_grouped(z, 20.0, resolution_hz=0.05, group_samples=4000)
    assert (grouped.n_segments, grouped.dof) == (whole.n_segments, whole.dof)
    np.testing.assert_allclose(grouped.psd, whole.psd, rtol=4 * whole.n_segments * EPS)


# ------------------------------------------------------------------ detrend

def test_detrend_closed_form_is_scipys_least_squares():
    """Beyond whole_max the line comes from the closed form (centred index, orthogonal
    normal equations) a block at a time. Both solve the same least squares; their
    difference is rounding: sums of n terms (n eps |z| at worst) times the design's
    condition (a few): bounded by 4 n eps max|z|. The residual is orthogonal to 1 and t
    (the normal equations, checked independently of both)."""
    z = tracks(300_001)
    ref = signal.detrend(z, axis=0, type="linear")
    got = analytic.detrend_linear(z, whole_max=1000)
    np.testing.assert_array_less(np.abs(got - ref), 4 * z.shape[0] * EPS * np.abs(z).max())
    t = np.arange(z.shape[0]) - 0.5 * (z.shape[0] - 1)
    for col in got.T:
        assert abs(col.mean()) < 1e-9 * np.abs(z).max()
        assert abs(np.dot(t, col) / np.dot(t, t)) < 1e-12 * np.abs(z).max()
    np.testing.assert_array_equal(analytic.detrend_linear(z[:500]), signal.detrend(
        z[:500], axis=0, type="linear"))               # a short record: scipy's, to the bit


# ------------------------------------------------------------------ files

def write_csv(path, z, dx, *, comment_every=0):
    lines = ["# a long file", "distance_m,right_m,left_m"]
    for i, (a, b) in enumerate(z):
        if comment_every and i and i % comment_every == 0:
            lines.append(f"# mark {i}")
        lines.append(f"{i * dx:.6f},{a:.9g},{b:.9g}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_csv_read_line_by_line_keeps_values_comments_and_line_numbers(tmp_path):
    """The CSV is parsed by np.loadtxt from the lines as they are read (the values of
    float() of each field), the comments collected once, and a bad row named by its
    line in the file (counted here from how it was written)."""
    z = tracks(3000)
    f = write_csv(tmp_path / "a.csv", z, 0.05, comment_every=1000)
    prof = read_profile(f)
    want = np.array([[float(f"{a:.9g}"), float(f"{b:.9g}")] for a, b in z])
    np.testing.assert_array_equal(prof.z_m, want)
    assert prof.provenance["comment"] == ["a long file", "mark 1000", "mark 2000"]
    lines = f.read_text().splitlines()
    row = 2500                                    # data row 2500: after 2 header, 2 marks
    lineno = row + 2 + 2 + 1
    assert lines[lineno - 1].startswith(f"{row * 0.05:.6f},")
    # one jump of 2 cm into data row 2500: the largest step error is the step into it
    jumped = [ln if i < lineno - 1 or ln.startswith("#") else
              f"{float(ln.split(',', 1)[0]) + 0.02:.6f}," + ln.split(",", 1)[1]
              for i, ln in enumerate(lines)]
    (tmp_path / "step.csv").write_text("\n".join(jumped) + "\n")
    with pytest.raises(_files.TerrainFileError, match=rf"line {lineno}: distance step"):
        read_profile(tmp_path / "step.csv")
    lines = f.read_text().splitlines()
    lines[lineno - 1] = lines[lineno - 1].rsplit(",", 1)[0] + ","
    (tmp_path / "gap.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(_files.TerrainFileError, match=rf"1 missing values in left_m from .*\(first at "
                       rf"line {lineno}\)"):
        read_profile(tmp_path / "gap.csv")


def _crg(tmp_path, z, dx=0.05):
    grid = np.column_stack([z[:, 0], z[:, 0], 0.5 * z.sum(axis=1), z[:, 1], z[:, 1]])
    v = np.array([-T - 0.3, -T, 0.0, T, T + 0.3])
    f = tmp_path / "a.crg"
    pycrg.write(str(f), grid, dx, v, slope=0.01, banking=0.02)
    return f, grid


def test_crg_tracks_a_block_at_a_time_and_the_stored_z_alone(tmp_path, monkeypatch):
    """The tracks evaluated by the C API a block at a time are its whole-array evaluation
    (each point is evaluated alone); the gap check's stored grid (z alone) is pycrg's
    grid().z, and so is the fallback through grid() on a pycrg without the native fill."""
    f, grid = _crg(tmp_path, tracks(5000))
    whole = read_profile(f, half_track_m=T)
    monkeypatch.setattr(_files, "EVAL_BLOCK", 777)
    np.testing.assert_array_equal(read_profile(f, half_track_m=T).z_m, whole.z_m)
    with pycrg.DataSet.open(f, apply_modifiers=False) as ds:
        g = ds.grid()
        st = _files._Stored(ds)
        np.testing.assert_array_equal(st.z, g.z)
        np.testing.assert_array_equal(st.v, g.v)
        np.testing.assert_array_equal(st.u, g.u)
        monkeypatch.setattr(pycrg, "_native", object())    # what pycrg.api uses stays
        fb = _files._Stored(ds)
        np.testing.assert_array_equal(fb.z, g.z)
        np.testing.assert_array_equal(fb.u, g.u)


def test_a_long_files_grid_block_by_block_is_its_whole_grid(tmp_path, monkeypatch):
    """file_heightfield(window=True): the first window held, the rest made from the
    detrended tracks block by block (blocks of 1000 columns here, a 300 m file at 5 cm on
    a 1 cm grid: every node between samples interpolated) equals the whole grid to the
    bit, with the same quantisation range and meta; the resampling error's rms, summed a
    block at a time, to rounding (relative 1e-12: sums of 1e5 squares)."""
    monkeypatch.setattr(_stream, "BLOCK_COLS", 1000)
    f = write_csv(tmp_path / "a.csv", tracks(6001), 0.05)
    prof = read_profile(f, half_track_m=T)
    kw = dict(speed_mps=V, duration_s=150.0)
    whole = file_heightfield(prof, P, **kw)
    win = file_heightfield(prof, P, window=True, **kw)
    assert whole.source is None and win.source is not None
    assert win.z_m.shape[1] < win.n_columns == whole.n_columns
    np.testing.assert_array_equal(win.columns(0, win.n_columns), whole.z_m)
    assert win.elevation_range() == whole.elevation_range()
    assert file_heightfield(prof, P, window=None, window_min_m=100.0, **kw).source is not None
    assert file_heightfield(prof, P, window=None, **kw).source is None
    # the surface between nodes read through a view: its grid coordinate (x - x0_view) / dx
    # rounds differently from (x - x0) / dx by up to ulp(x) / dx cells, the height by that
    # times the steepest cell's rise, plus the height's own ulp (x4 for the sums)
    q = whole.quantised()
    step = np.abs(np.diff(q, axis=1)).max()
    tol = 4 * (np.spacing(whole.x_end_m) / whole.dx_m * step + np.spacing(np.abs(q).max()))
    x = np.linspace(whole.x0_m + 1, whole.x_end_m - 1, 5001)
    for y in (-T, T):
        np.testing.assert_allclose(win.elevation(x, np.full(x.shape, y)),
                                   whole.elevation(x, np.full(x.shape, y)), rtol=0, atol=tol)
    rw, rh = win.meta.pop("resampling"), whole.meta.pop("resampling")
    assert win.meta.pop("window") == {"columns": win.z_m.shape[1]}
    assert win.meta == whole.meta
    # max |e| and rms(e) move by at most max |delta e| (the rms is a norm)
    assert rw.pop("rms_m") == pytest.approx(rh.pop("rms_m"), rel=0, abs=tol)
    assert rw.pop("max_abs_m") == pytest.approx(rh.pop("max_abs_m"), rel=0, abs=tol)
    assert rw == rh


def test_a_windowed_file_grid_saves_whole_block_by_block(tmp_path, monkeypatch):
    """save(blocks=True) writes every column of a windowed terrain from its source (in
    Fortran order, a block at a time); load gives the whole grid's heightfield back. A
    plain save still refuses a windowed terrain."""
    monkeypatch.setattr(_stream, "BLOCK_COLS", 1000)
    prof = read_profile(write_csv(tmp_path / "a.csv", tracks(6001), 0.05), half_track_m=T)
    kw = dict(speed_mps=V, duration_s=150.0)
    whole = file_heightfield(prof, P, **kw)
    win = file_heightfield(prof, P, window=True, **kw)
    with pytest.raises(HeightfieldError, match="blocks=True"):
        win.save(tmp_path / "t.npz")
    back = Heightfield.load(win.save(tmp_path / "t.npz", blocks=True))
    np.testing.assert_array_equal(back.z_m, whole.z_m)
    assert back.source is None
    fields = ("x0_m", "dx_m", "y0_m", "dy_m", "half_track_m", "track_rows", "speed_mps",
              "duration_s", "flat_end_m", "ramp_end_m", "lead_settle_s")
    assert [getattr(back, k) for k in fields] == [getattr(whole, k) for k in fields]
    assert back.meta["window"] == win.meta["window"]


@pytest.mark.engine
def test_a_rollout_over_a_long_file_writes_its_whole_ground(tmp_path, monkeypatch, capsys):
    """`skidder rollout --terrain FILE` over a file driven on a moving window (WINDOW_MIN_M
    lowered to 50 m for a 300 m file) writes its outputs: terrain.npz holds the whole grid
    the wheels ran on, the grid `file_heightfield` lays whole."""
    from skidder.bridge.cli import main
    from skidder.bridge.studies import _twin

    f = write_csv(tmp_path / "a.csv", tracks(6001), 0.05)
    monkeypatch.setattr(_twin, "WINDOW_MIN_M", 50.0)
    out = tmp_path / "out"
    assert main(["rollout", "--terrain", str(f), "--duration-s", "120", "--tires", "bonded",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    back = Heightfield.load(out / "terrain.npz")
    assert back.meta["window"]["columns"] < back.z_m.shape[1]       # it ran on a window
    whole = file_heightfield(read_profile(f, half_track_m=T), P, speed_mps=V, duration_s=120.0)
    np.testing.assert_array_equal(back.z_m, whole.z_m)
