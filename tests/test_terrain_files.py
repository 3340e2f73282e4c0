"""Measured terrain files: OpenCRG and two-track CSV in, OpenCRG out, and their analysis.

Known answers come from profiles synthesised here with Gaussian Fourier coefficients of
a given G(n) = alpha n^-beta and a given left/right coherence (numpy's FFT, not the
module under test), written as OpenCRG by pycrg's writer and as CSV. Readers are
cross-checked: ASAM's C API (pycrg, what skidder reads with) against pyopencrg (pure
numpy), and both against the closed-form surface (grid + slope u + banking v).
docs/terrain-files.md.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pycrg

from skidder import analytic
from skidder.bridge.cli import main
from skidder.bridge.terrain import read_profile, read_surface, TerrainFileError

T = 1.81                       # table3's T, the half-track the engine uses
EPS32 = np.finfo(np.float32).eps


# ------------------------------------------------------------------ synthetic profiles

def gaussian_tracks(alpha, beta, length_m, dx_m, seed, *, gamma=None):
    """Right and left tracks, (n, 2), m, with one-sided PSD alpha n^-beta each and
    coherency gamma(n) between them (None: independent). z = 2 Re sum_k c_k e^{j2pi k i/N}
    with E|c_k|² = G(n_k) dn / 2, so that E[z²] = sum G dn."""
    rng = np.random.default_rng(seed)
    N = int(round(length_m / dx_m))
    n = np.fft.rfftfreq(N, dx_m)
    G = np.zeros_like(n)
    G[1:] = alpha * n[1:] ** -beta
    amp = np.sqrt(G * (n[1] - n[0]) / 4)

    def draw():
        return (rng.normal(size=n.size) + 1j * rng.normal(size=n.size)) * amp

    c_r, c_i = draw(), draw()
    g = np.zeros_like(n) if gamma is None else gamma(np.maximum(n, 1e-12))
    c_l = g * c_r + np.sqrt(np.maximum(1 - g**2, 0)) * c_i
    return np.column_stack([np.fft.irfft(c * N, n=N) for c in (c_r, c_l)])


def sinc_gamma(n):          # Eq. 10's delay averaged over its draws: sinc(2 n T)
    return np.sinc(2 * n * T)


def iso_gamma(beta):
    return lambda n: analytic.isotropic_coherence(n, beta, 2 * T)


V_COLS = np.array([-T - 0.3, -T, 0.0, T, T + 0.3])


def crg_grid(z2):
    """(n, 5) grid whose long sections at -T and +T carry the right and left tracks."""
    r, l = z2[:, 0], z2[:, 1]
    return np.column_stack([r, r, 0.5 * (r + l), l, l])


def write_crg(path, z2, dx, **kw):
    pycrg.write(str(path), crg_grid(z2), dx, V_COLS, **kw)
    return path


def write_csv(path, z2, dx, *, unit="m"):
    s = 1e3 if unit == "mm" else 1.0
    d = np.arange(z2.shape[0]) * dx
    rows = "\n".join(f"{a * s:.6f},{b * s:.9g},{c * s:.9g}" for a, b, c in zip(d, z2[:, 1], z2[:, 0]))
    Path(path).write_text(f"# synthetic\ndistance_{unit},left_{unit},right_{unit}\n{rows}\n")
    return path


# ------------------------------------------------------------------ known answers

# ISO 8608 class B's geometric mean G_d(n0) = 64e-6 m³ with w = 2: alpha = G_d(n0) n0²
CLASS_B_ALPHA = 64e-6 * 0.1**2


@pytest.mark.parametrize("kind", ["crg", "csv"])
@pytest.mark.parametrize("model", ["paper-mean", "isotropic"])
def test_known_alpha_beta_class_and_coherence(tmp_path, kind, model):
    beta = 2.0
    gamma = sinc_gamma if model == "paper-mean" else iso_gamma(beta)
    z2 = gaussian_tracks(CLASS_B_ALPHA, beta, 800.0, 0.05, seed=7, gamma=gamma)
    f = (write_crg(tmp_path / "s.crg", z2, 0.05, mods={}) if kind == "crg"
         else write_csv(tmp_path / "s.csv", z2, 0.05, unit="mm"))
    prof = read_profile(f, half_track_m=T)
    assert prof.tracks == ("right", "left")          # whatever the CSV's column order
    np.testing.assert_allclose(prof.z_m, z2, atol=4 * EPS32 * np.abs(z2).max() + 1e-9)
    res = analytic.analyse_profile(prof.z_m, prof.dx_m, tracks=prof.tracks, half_track_m=T,
                                   where=str(f))
    for fit, cls in zip(res.fits, res.classes):
        # within 3.29 sd of the fit's own derived covariance (two-sided 99.9 %: one fixed
        # realisation, four tracks x three quantities per case; the 95 % intervals'
        # calibration is test_the_fit_interval_covers_the_truth's)
        z = 3.29
        assert abs(np.log(fit.alpha / CLASS_B_ALPHA)) <= z * np.sqrt(fit.cov[0, 0]), fit
        assert abs(fit.beta - beta) <= z * np.sqrt(fit.cov[1, 1]), fit
        s_cls = np.log(cls.gd_n0_ci[1] / cls.gd_n0) / 1.96
        assert abs(np.log(cls.gd_n0 / 64e-6)) <= z * s_cls, cls
        assert cls.iso_class == "B"
    c = res.coherence
    assert c.best == model, c.z_rms
    # the true model lies inside the estimate's 95 % band in about 95 % of bins; bins
    # are correlated (Hann), so a sample of ~1000 of them scatters by a few %: >= 85 %
    assert c.inside[model] >= 0.85, c.inside


def test_the_fit_interval_covers_the_truth():
    # calibration of the derived intervals: 200 seeded profiles of 300 m; the fraction
    # whose 95 % interval holds the true value is binomial(200, 0.95): sd 1.5 %, so
    # [0.91, 0.99] is +-2.6 sd
    M = 200
    hits = np.zeros(2)
    for seed in range(M):
        z = gaussian_tracks(1e-4, 2.5, 300.0, 0.05, seed)[:, :1]
        f = analytic.analyse_profile(z, 0.05, tracks=("t",), half_track_m=None).fits[0]
        hits += [f.alpha_ci[0] <= 1e-4 <= f.alpha_ci[1], f.beta_ci[0] <= 2.5 <= f.beta_ci[1]]
    cover = hits / M
    assert np.all((cover >= 0.91) & (cover <= 0.99)), cover


def test_iso_class_interval_covers_the_truth():
    # the w = 2 fit's interval, same binomial bounds as above
    M = 200
    hit = 0
    for seed in range(M):
        z = gaussian_tracks(CLASS_B_ALPHA, 2.0, 300.0, 0.05, 1000 + seed)[:, :1]
        c = analytic.analyse_profile(z, 0.05, tracks=("t",), half_track_m=None).classes[0]
        hit += c.gd_n0_ci[0] <= 64e-6 <= c.gd_n0_ci[1]
    assert 0.91 <= hit / M <= 0.99, hit / M


def test_psd_integrates_to_the_profile_variance():
    # Parseval: ∫ G dn over the Welch bins = the variance the profile carries above the
    # segment's resolution (each segment's mean is removed): for G = alpha n^-0.5 that is
    # ∫ from dn/2 to Nyquist of G, 2 alpha (sqrt(n_nyq) - sqrt(dn/2)). ~1000 bins at
    # nu ~ 55 scatter the sum by < 1 %; the lowest bins' split at dn/2 is worth ~2 %: 5 %
    alpha, dx, seg = 1e-5, 0.05, 100.0
    z = gaussian_tracks(alpha, 0.5, 800.0, dx, 3)[:, :1]
    s = analytic.profile_psd(z, dx, segment_m=seg)
    dn = s.n_cpm[1] - s.n_cpm[0]
    var = float(np.sum(s.psd_m3[1:, 0]) * dn)
    want = 2 * alpha * (np.sqrt(0.5 / dx) - np.sqrt(dn / 2))
    assert var == pytest.approx(want, rel=0.05)


# ------------------------------------------------------------------ the two readers

@pytest.mark.parametrize("fmt", ["KRBI", "KDBI", "LRFI", "LDFI"])
def test_c_api_and_pyopencrg_agree_with_the_surface(tmp_path, fmt):
    pyopencrg = pytest.importorskip("pyopencrg")
    dx, slope, bank = 0.1, 0.02, 0.015
    z2 = gaussian_tracks(1e-5, 2.0, 200.0, dx, 11)
    z2[:3, 0] = z2[:3, 0]       # (no gaps under the tracks)
    grid = crg_grid(z2)
    u = np.arange(z2.shape[0]) * dx
    # (1) the file's own (empty) modifiers: the surface is where it was written, and its
    # absolute elevation is the closed form grid + slope (u - u0) + banking v
    f = tmp_path / f"kept.{fmt}.crg"
    pycrg.write(str(f), grid, dx, V_COLS, slope=slope, banking=bank, fmt=fmt, mods={})
    prof = read_profile(f, half_track_m=T)
    want = np.column_stack([grid[:, 1] - bank * T, grid[:, 3] + bank * T]) + slope * u[:, None]
    # the C API keeps the grid in float32 (the reference line's elevation in double):
    # within a few float32 roundings of the grid's own size (measured: one rounding,
    # 4e-9 m); LRFI's 10 characters keep ~6 digits (measured 6e-8 m)
    zmax = np.abs(grid).max()
    tol = (2e-6 if fmt == "LRFI" else 4 * EPS32) * zmax
    np.testing.assert_allclose(prof.z_m, want, atol=tol, rtol=0)
    # (2) no modifiers in the file: OpenCRG's defaults (start moved to the origin) apply in
    # both readers, and the two give the same heights at the same (u, v)
    g = tmp_path / f"default.{fmt}.crg"
    pycrg.write(str(g), grid, dx, V_COLS, slope=slope, banking=bank, fmt=fmt, x0=5.0, y0=2.0)
    prof = read_profile(g, half_track_m=T)
    road = pyopencrg.read(str(g), apply_mods=True)
    other = np.column_stack([road.uv_to_z(prof.distance_m, np.full(u.shape, v)) for v in (-T, T)])
    np.testing.assert_allclose(prof.z_m, other, atol=tol, rtol=0)
    assert np.isfinite(prof.z_m).all()
    # (3) the file's own modifiers: the grid scaled by 2 and the reference line raised by
    # 0.5 m, applied by the C API as the format defines them; pyopencrg applies them too
    h = tmp_path / f"mods.{fmt}.crg"
    pycrg.write(str(h), grid, dx, V_COLS, slope=slope, banking=bank, fmt=fmt,
                mods={"scale_z_grid": 2.0, "refline_offset_z": 0.5})
    prof = read_profile(h, half_track_m=T)
    want2 = (np.column_stack([2 * grid[:, 1] - bank * T, 2 * grid[:, 3] + bank * T])
             + slope * u[:, None] + 0.5)
    np.testing.assert_allclose(prof.z_m, want2, atol=2 * tol, rtol=0)
    road = pyopencrg.read(str(h), apply_mods=True)
    other = np.column_stack([road.uv_to_z(prof.distance_m, np.full(u.shape, v)) for v in (-T, T)])
    np.testing.assert_allclose(prof.z_m, other, atol=2 * tol, rtol=0)
    assert prof.provenance["modifiers"] == {"scale_z_grid": 2.0, "refline_offset_z": 0.5}


def test_reference_line_heading_does_not_change_the_tracks(tmp_path):
    # a curved reference line moves the surface in x, y but not along u, v: the tracks
    # read along it are the grid's (slope 0, banking 0), to float32 rounding
    dx = 0.1
    z2 = gaussian_tracks(1e-5, 2.0, 150.0, dx, 12)
    nu = z2.shape[0]
    phi = 0.3 * np.sin(np.arange(nu - 1) * dx / 40.0)
    f = tmp_path / "curved.crg"
    pycrg.write(str(f), crg_grid(z2), dx, V_COLS, phi=phi, mods={})
    prof = read_profile(f, half_track_m=T)
    np.testing.assert_allclose(prof.z_m, z2, atol=4 * EPS32 * np.abs(z2).max(), rtol=0)
    surf = read_surface(f)
    assert np.ptp(surf.y_m) > 1.0       # it did curve
    # the reference line as both readers lay it out, with OpenCRG's default modifiers (the
    # start moved to the origin): the same (x, y) at the same (u, v). Both integrate the
    # same float32-stored headings in double precision (measured 2e-13 m apart over 150 m)
    pyopencrg = pytest.importorskip("pyopencrg")
    g = tmp_path / "curved-default.crg"
    pycrg.write(str(g), crg_grid(z2), dx, V_COLS, phi=phi, x0=3.0, y0=-2.0)
    u = np.arange(nu) * dx
    with pycrg.DataSet.open(g) as ds:
        x_c, y_c = ds.create_contact_point().uv_to_xy_many(u, np.full(u.shape, T))
    x_p, y_p = pyopencrg.read(str(g), apply_mods=True).uv_to_xy(u, np.full(u.shape, T))
    np.testing.assert_allclose(np.hypot(x_c - x_p, y_c - y_p), 0, atol=1e-9)
    assert abs(x_c[0]) < 1e-9 and abs(y_c[0] - T) < 1e-6    # moved to the origin, heading 0


# ------------------------------------------------------------------ export round trip

def _scenario_hf(**kw):
    from skidder.bridge.scenario import Scenario
    from skidder.bridge.studies import scenario_heightfield
    return scenario_heightfield(Scenario.create("table3", **kw))


@pytest.mark.engine
@pytest.mark.parametrize("fmt", ["KRBI", "LDFI"])
def test_export_reads_back_through_the_c_api(tmp_path, fmt, capsys):
    out = tmp_path / "t.crg"
    rc = main(["terrain", "export", "--crg", str(out), "--duration-s", "16", "--terrain", "pasture",
               "--terrain-seed", "3", "--format", fmt])
    assert rc == 0
    hf = _scenario_hf(terrain="pasture", duration_s=16.0, seed=3)
    with pycrg.DataSet.open(out) as ds:
        g = ds.grid()
    # world x = u, y = v: the empty modifier section keeps it in place
    np.testing.assert_allclose(g.u, hf.x_m, atol=1e-9 * abs(hf.x_m).max() + 1e-12)
    np.testing.assert_allclose(g.v, hf.y_m, atol=1e-6)
    # every node within one float32 rounding of the grid (the C API keeps float32; LDFI's
    # 16 digits are finer)
    np.testing.assert_allclose(g.elevation, hf.z_m.T, atol=EPS32 * np.abs(hf.z_m).max(), rtol=0)
    # and the wheel tracks skidder reads are the heightfield's at y = -T, +T
    prof = read_profile(out, half_track_m=hf.half_track_m)
    want = np.column_stack([hf.z_m[0], hf.z_m[3]])
    np.testing.assert_allclose(prof.z_m, want, atol=EPS32 * np.abs(hf.z_m).max(), rtol=0)


@pytest.mark.engine
def test_export_with_an_obstacle_carries_it(tmp_path):
    out = tmp_path / "log.crg"
    assert main(["terrain", "export", "--crg", str(out), "--duration-s", "16", "--terrain", "flat",
                 "--obstacle", "log:x=10,d=0.3"]) == 0
    prof = read_profile(out, half_track_m=T)
    # a 0.3 m log across both tracks on flat ground: both tracks rise to its top
    for i in range(2):
        assert prof.z_m[:, i].max() == pytest.approx(0.3, abs=0.01)
        # "flat" keeps a sub-micrometre relief (1e-5 of forestry's): the ground is at 0
        assert prof.z_m[:, i].min() == pytest.approx(0.0, abs=1e-5)


@pytest.mark.engine
def test_export_of_a_repeating_terrain_covers_the_whole_run(tmp_path):
    # beyond 600 s the engine repeats one period of the profile; the file lays it out
    out = tmp_path / "long.crg"
    assert main(["terrain", "export", "--crg", str(out), "--duration-s", "700",
                 "--speed-kmh", "3"]) == 0
    hf = _scenario_hf(duration_s=700.0, speed_mps=3 / 3.6)
    prof = read_profile(out, half_track_m=T)
    assert prof.distance_m[-1] >= hf.ramp_end_m + 3 / 3.6 * 700.0
    P = hf.wrap[1]
    i0 = int(np.ceil((hf.wrap[0] - hf.x0_m) / hf.dx_m)) + 1
    np.testing.assert_allclose(prof.z_m[i0 + P:i0 + P + 1000], prof.z_m[i0:i0 + 1000],
                               atol=EPS32 * 0.1)


# ------------------------------------------------------------------ the command

def test_command_writes_json_csv_and_figures_without_the_engine(tmp_path):
    z2 = gaussian_tracks(CLASS_B_ALPHA, 2.0, 300.0, 0.05, 5, gamma=sinc_gamma)
    f = write_crg(tmp_path / "p.crg", z2, 0.05)
    out = tmp_path / "out"
    code = ("import sys\nfrom skidder.bridge.cli import main\n"
            f"rc = main(['terrain', {str(f)!r}, '--out', {str(out)!r}, '--plot', '--json'])\n"
            "print('MUJOCO', 'mujoco' in sys.modules, rc)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip().splitlines()[-1] == "MUJOCO False 0", r.stderr[-2000:]
    summary = json.loads((out / "terrain.json").read_text())
    assert summary["analysis"]["tracks"]["right"]["iso8608"]["class"] == "B"
    assert {p.name for p in out.iterdir()} >= {"terrain.json", "terrain_psd.csv",
                                                "terrain_psd.png", "terrain_psd.svg"}
    head = (out / "terrain_psd.csv").read_text().splitlines()[0]
    assert head.startswith("n_cpm,psd_right_m3,psd_left_m3,band_lo_factor")


# ------------------------------------------------------------------ bad input

def _files(tmp: Path) -> dict:
    ok = gaussian_tracks(1e-5, 2.0, 300.0, 0.05, 1)
    f = {}
    f["short"] = write_csv(tmp / "short.csv", ok[:2000], 0.05)              # 100 m
    f["coarse"] = write_csv(tmp / "coarse.csv", ok[::4], 0.2)               # 200 mm
    narrow = tmp / "narrow.crg"
    pycrg.write(str(narrow), np.column_stack([ok[:, 0], ok[:, 1]]), 0.05, [-1.0, 1.0])
    f["narrow"] = narrow
    gap = crg_grid(ok)
    gap[100:120, 4] = np.nan                     # a border gap beside the left track ...
    gap[100:120, 3] = np.nan                     # ... reaching under it
    f["gap_crg"] = tmp / "gap.crg"
    pycrg.write(str(f["gap_crg"]), gap, 0.05, V_COLS)
    lines = write_csv(tmp / "g.csv", ok, 0.05).read_text().splitlines()
    lines[50] = lines[50].rsplit(",", 1)[0] + ","
    (tmp / "gap.csv").write_text("\n".join(lines) + "\n")
    f["gap_csv"] = tmp / "gap.csv"
    (tmp / "text.crg").write_text("distance_m,left_m\n0,0\n")
    f["text_crg"] = tmp / "text.crg"
    (tmp / "crg.csv").write_bytes(f["narrow"].read_bytes())
    f["crg_csv"] = tmp / "crg.csv"
    (tmp / "bin.csv").write_bytes(b"\x00\x01\x02" * 100)
    f["bin_csv"] = tmp / "bin.csv"
    (tmp / "broken.crg").write_text("$CT\nnothing here\n$\n")
    f["broken_crg"] = tmp / "broken.crg"
    (tmp / "p.txt").write_text("x")
    f["txt"] = tmp / "p.txt"
    (tmp / "header.csv").write_text("dist,left_m\n0,0\n")
    f["header"] = tmp / "header.csv"
    uneven = lines[:]
    uneven[10] = "0.47," + uneven[10].split(",", 1)[1]
    (tmp / "uneven.csv").write_text("\n".join(uneven) + "\n")
    f["uneven"] = tmp / "uneven.csv"
    nan_word = lines[:]
    nan_word[20] = nan_word[20].split(",")[0] + ",abc,0"
    (tmp / "word.csv").write_text("\n".join(nan_word) + "\n")
    f["word"] = tmp / "word.csv"
    (tmp / "inf.csv").write_text("distance_m,right_m\n0,0\n0.05,inf\n0.1,0\n")
    f["inf"] = tmp / "inf.csv"
    (tmp / "huge.csv").write_text("distance_m,right_m\n0,0\n0.05,1e200\n0.1,0\n")
    f["huge"] = tmp / "huge.csv"
    (tmp / "hdr.csv").write_text("distance_m,right_m\n")
    f["hdr"] = tmp / "hdr.csv"
    (tmp / "dir.crg").mkdir()
    f["dir"] = tmp / "dir.crg"
    import os
    os.mkfifo(tmp / "fifo.csv")
    f["fifo"] = tmp / "fifo.csv"
    return f


BAD = [
    (["{short}"], r"short\.csv: 99\.95 m long is too short; the analysis needs >= 140 m"),
    (["{coarse}"], r"coarse\.csv: spacing 200 mm is too coarse: .* a spacing <= 88\.34 mm"),
    (["{short}", "--band", "0.02", "2"], r"short\.csv: .* needs >= 350 m"),
    (["{narrow}"], r"narrow\.crg: too narrow for the vehicle: .* v = -1 \.\. 1 m; .* \+-1\.81 m"),
    (["{gap_crg}"], r"gap\.crg: gaps under the left wheel track \(v = \+1\.81 m\): 20 cross sections"),
    (["{gap_csv}"], r"gap\.csv: gaps under the right wheel track: 1 missing values in right_m"),
    (["{text_crg}"], r"text\.crg: is not an OpenCRG file"),
    (["{crg_csv}"], r"crg\.csv: is an OpenCRG file, not CSV; name it \.crg"),
    (["{bin_csv}"], r"bin\.csv: is binary, not a CSV text file"),
    (["{broken_crg}"], r"broken\.crg: OpenCRG cannot load it"),
    (["{txt}"], r"p\.txt: extension '\.txt'; expected \.crg \(OpenCRG\) or \.csv"),
    (["{header}"], r"header\.csv: line 1: header 'dist,left_m'; expected 'distance_m'"),
    (["{uneven}"], r"uneven\.csv: line \d+: distance step .* differs from the spacing 0\.05 m"),
    (["{word}"], r"word\.csv: line \d+: left_m = 'abc' is not a number"),
    (["{tmp}/missing.crg"], r"missing\.crg: no such file"),
    (["{inf}"], r"inf\.csv: line 3: right_m = inf; expected a finite height"),
    (["{huge}"], r"huge\.csv: the right track's height 1e\+200 m at distance 0\.05 m; expected \|z\| <= 10000 m"),
    (["{hdr}"], r"hdr\.csv: 0 data rows; expected evenly spaced distances"),
    (["{dir}"], r"dir\.crg: is a folder; expected a \.crg or \.csv file"),
    (["{fifo}"], r"fifo\.csv: is not a regular file"),
    (["{narrow}", "--half-track-m", "0"], r"--half-track-m: 0 must be in \[0\.1, 5\] m"),
    (["{narrow}", "--obstacle", "log:x=10,d=0.3"], r"--obstacle: an export option"),
    (["{narrow}", "--plot"], r"--plot: needs --out DIR"),
    (["{narrow}", "--speed-kmh", "9"], r"--speed-kmh: an export option"),
    (["{narrow}", "--band", "2", "0.1"], r"--band: 2 0\.1 cycles/m; expected LO < HI"),
    (["export", "--band", "0.1", "1"], r"export: --band is an analysis option"),
    (["export", "--crg", "{tmp}/x.txt"], r"--crg: .*x\.txt' has suffix '\.txt'; expected \.crg"),
    (["export", "--out", "{tmp}/d"], r"export: --out is an analysis option"),
]


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    return tmp, _files(tmp)


@pytest.mark.parametrize("argv, match", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line_and_exit_2(bad_files, argv, match, capsys, tmp_path):
    tmp, files = bad_files
    out = tmp_path / "out"
    fill = {k: str(v) for k, v in files.items()} | {"tmp": str(tmp)}
    args = ["terrain"] + [a.format(**fill) for a in argv]
    if args[1] == "export":
        if "--crg" not in args and "--out" not in args:
            args += ["--crg", str(tmp_path / "x.crg")]
    elif "--out" not in args and "--plot" not in args:
        args += ["--out", str(out)]
    try:
        rc = main(args)
    except SystemExit as exc:        # argparse's own refusals (bounded options)
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1, err
    import re
    assert re.search(match, err), err
    assert not out.exists()                          # nothing written
    assert not list(Path(tmp).glob("*.crg.*"))


def test_a_foreign_file_is_not_replaced_without_force(tmp_path, capsys):
    z2 = gaussian_tracks(1e-5, 2.0, 300.0, 0.05, 2)
    f = write_csv(tmp_path / "p.csv", z2, 0.05)
    out = tmp_path / "o"
    out.mkdir()
    (out / "terrain.json").write_text("mine")
    assert main(["terrain", str(f), "--out", str(out)]) == 2
    assert "terrain.json" in capsys.readouterr().err
    assert (out / "terrain.json").read_text() == "mine"
    assert main(["terrain", str(f), "--out", str(out), "--force"]) == 0
    assert json.loads((out / "terrain.json").read_text())["file"]["kind"] == "csv"


def test_welch_bin_correlation_closed_form_and_simulation():
    # one segment: (1/4 / 3/8)² = 4/9 and (1/16 / 3/8)² = 1/36 (Hann's squared window
    # has Fourier coefficients 3/8, -1/4, 1/16), nothing beyond
    np.testing.assert_allclose(analytic.welch_bin_correlation(256, 0, 1), [4 / 9, 1 / 36, 0],
                               atol=1e-12)
    # 75 % overlap, 20 segments, against seeded white noise: 400 records x ~120 bin pairs
    # estimate the lag-1 correlation of the averaged estimate with sd ~ 0.01: 4 sd
    from scipy import signal
    rho = analytic.welch_bin_correlation(256, 192, 20)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 256 + 19 * 64))
    _, p = signal.welch(x, nperseg=256, noverlap=192, window="hann", axis=-1)
    p = p[:, 4:-4] / p[:, 4:-4].mean()
    a, b = p[:, :-1].ravel(), p[:, 1:].ravel()
    assert np.corrcoef(a, b)[0, 1] == pytest.approx(rho[0], abs=0.04)
    assert rho[0] > 4 / 9 + 0.03            # overlap does raise it


def test_one_track_csv_and_comment_lines(tmp_path, capsys):
    z = gaussian_tracks(CLASS_B_ALPHA, 2.0, 300.0, 0.05, 9)[:, 0]
    d = np.arange(z.size) * 0.05
    f = tmp_path / "one.csv"
    f.write_text("# one track\n# second comment\ndistance_m,right_m\n"
                 + "\n".join(f"{a:.3f},{b:.9g}" for a, b in zip(d, z)) + "\n")
    assert main(["terrain", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out["analysis"]["tracks"]) == ["right"]
    assert out["analysis"]["coherence"] is None
    assert out["file"]["provenance"]["comment"] == ["one track", "second comment"]


def test_profile_figure_panels():
    from skidder import viz
    n = np.linspace(0, 3, 301)
    g = np.column_stack([1e-6 * np.maximum(n, 0.01) ** -2] * 2)
    coh = (n, np.full(n.shape, 0.5), np.full(n.shape, 0.3), np.full(n.shape, 0.7),
           {"paper-mean": np.sinc(2 * n * T) ** 2})
    fig = viz.plot_profile_spectra(n, g, 0.8, 1.25, tracks=("right", "left"),
                                   fits=[(1e-6, 2.0, 0.05, 2.8)] * 2, coherence=coh)
    assert len(fig.axes) == 2
    assert len(viz.plot_profile_spectra(n, g[:, :1], 0.8, 1.25, tracks=("right",),
                                        fits=[(1e-6, 2.0, 0.05, 2.8)]).axes) == 1
    with pytest.raises(viz.VizError, match="one per PSD column"):
        viz.plot_profile_spectra(n, g, 0.8, 1.25, tracks=("right",), fits=[(1e-6, 2, 0.1, 1)])


def test_a_file_that_scales_its_width_is_checked_as_modified(tmp_path):
    # long sections at v = -1, 0, 1 m carrying 0, 0.1, 0.2 m; scale_width = 2 puts them at
    # -2, 0, 2: the tracks at -+1.81 m then read 0.1 (1 - 1.81/2) and 0.1 (1 + 1.81/2)
    z = np.column_stack([np.zeros(3000), np.full(3000, 0.1), np.full(3000, 0.2)])
    f = tmp_path / "wide.crg"
    pycrg.write(str(f), z, 0.05, [-1.0, 0.0, 1.0], mods={"scale_width": 2.0})
    prof = read_profile(f, half_track_m=T)
    # 1e-7 m: the stored float32 heights of 0.1-0.2 m are 1.5e-8 m apart; a few such
    # roundings through the C API's interpolation in v
    np.testing.assert_allclose(prof.z_m[0], [0.1 * (1 - T / 2), 0.1 * (1 + T / 2)], atol=1e-7)
    g = tmp_path / "narrow.crg"
    pycrg.write(str(g), z, 0.05, [-1.0, 0.0, 1.0], mods={})
    with pytest.raises(TerrainFileError, match="too narrow for the vehicle"):
        read_profile(g, half_track_m=T)


@pytest.mark.parametrize("gd, cls", [(31.9e-6, "A"), (32e-6, "B"), (64e-6, "B"), (127.9e-6, "B"),
                                     (256e-6, "C"), (1024e-6, "D"), (4096e-6, "E"),
                                     (16384e-6, "F"), (131071e-6, "G"), (131072e-6, "H")])
def test_iso8608_class_limits(gd, cls):
    # ISO 8608's limits of G_d(n0) in 1e-6 m³: A < 32, B < 128, ... G < 131 072, H above
    assert analytic.iso8608_class(gd) == cls


@pytest.mark.engine
def test_export_replaces_only_its_own_file_without_force(tmp_path, capsys):
    out = tmp_path / "t.crg"
    out.write_text("someone else's")
    argv = ["terrain", "export", "--crg", str(out), "--duration-s", "16"]
    assert main(argv) == 2
    assert "t.crg" in capsys.readouterr().err
    assert out.read_text() == "someone else's"
    assert main(argv + ["--force"]) == 0
    assert main(argv) == 0                  # now skidder's own (the manifest lists it)
    with pycrg.DataSet.open(out) as ds:
        assert ds.grid().z.shape[1] == 4


def test_viz_loads_matplotlib_only_at_the_first_figure():
    code = ("import sys\nfrom skidder import viz\nprint('matplotlib' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "False", r.stderr[-2000:]
