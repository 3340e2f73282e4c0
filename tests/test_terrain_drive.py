"""Both models over a measured terrain file (docs/terrain-files.md, 'Both models over the file').

Files are synthesised here with numpy's FFT (seeded Gaussian Fourier coefficients of a
known G(n) and the paper-mean coherence sinc(2 n T)), not with the modules under test.
"""

import json

import numpy as np
import pytest
from scipy import signal, stats

from skidder import analytic
from skidder.bridge.cli import main
from skidder.bridge.scenario import Scenario
from skidder.bridge.terrain import TerrainFileError, file_heightfield, read_profile

PARAMS = analytic.load_params("table3")
T = PARAMS.T
V = 5 / 3.6
PSD = analytic.terrain("forestry")


def tracks(length_m, dx_m, seed):
    """(n, 2) [right, left] Gaussian tracks of G = PSD (one-sided, m³) with coherency
    sinc(2 n T): each rfft bin k holds a complex normal of E|X|² = G dn / 2 per unit
    amplitude (irfft(X N) = sum 2 Re(X e^{...}): variance 4 |a|² E[x²] = G dn)."""
    rng = np.random.default_rng(seed)
    N = int(round(length_m / dx_m))
    n = np.fft.rfftfreq(N, dx_m)
    G = np.zeros_like(n)
    G[1:] = PSD.spatial(n[1:])
    amp = np.sqrt(G * n[1] / 4)
    gam = np.sinc(2 * n * T)
    c1 = rng.normal(size=n.size) + 1j * rng.normal(size=n.size)
    c2 = rng.normal(size=n.size) + 1j * rng.normal(size=n.size)
    zr = np.fft.irfft(amp * c1 * N, N)
    zl = np.fft.irfft(amp * (gam * c1 + np.sqrt(1 - gam**2) * c2) * N, N)
    return np.column_stack([zr, zl])


def write_csv(path, z, dx_m):
    d = dx_m * np.arange(z.shape[0])
    rows = "\n".join(f"{a:.4f},{b:.6f},{c:.6f}" for a, b, c in zip(d, z[:, 0] * 1e3, z[:, 1] * 1e3))
    path.write_text("# synthetic two-track profile\ndistance_m,right_mm,left_mm\n" + rows + "\n")
    return path


@pytest.fixture(scope="module")
def csv_200m(tmp_path_factory):
    return write_csv(tmp_path_factory.mktemp("drive") / "trail.csv", tracks(200.0, 0.05, 7), 0.05)


# ------------------------------------------------------------------ analytic
def _spectra(z, dx, seg):
    return analytic.track_spectra(z, dx, segment_m=seg)


def test_rear_wheels_see_the_front_tracks_delayed_by_the_wheelbase():
    z = tracks(200.0, 0.02, 1)
    f = np.linspace(0.2, 25, 400)
    S = analytic.measured_wheel_input(f, _spectra(z, 0.02, 50.0), V, wheelbase_m=PARAMS.WB).matrix()
    delay = np.exp(-2j * np.pi * f * PARAMS.WB / V)
    # S_rear,front = S_track e^{-j w WB/V}; S_rear,rear = S_track: identical arithmetic up
    # to the factor's unit modulus (round-off ~1e-16 relative)
    scale = np.abs(S[:, 0, 0]).max()
    for r, fr in ((2, 0), (3, 1), (3, 0), (2, 1)):
        np.testing.assert_allclose(S[:, r, fr], S[:, r - 2, fr] * delay, atol=1e-12 * scale)
        np.testing.assert_allclose(S[:, r, r], S[:, r - 2, r - 2], atol=1e-12 * scale)
    # the measured cross-spectrum of the file (scipy's csd, conj(X_L) X_R) is G_RL
    sp = _spectra(z, 0.02, 50.0)
    assert np.allclose(sp.G_m3[:, 1, 0], np.conj(sp.G_m3[:, 0, 1]))
    herm = np.swapaxes(np.conj(S), 1, 2)
    np.testing.assert_allclose(S, herm, atol=1e-12 * scale)


def test_the_linear_surface_spectrum_folds_the_images_with_sinc4():
    # closed form: the linear interpolant of samples dx apart has the spectrum
    # sinc⁴(n dx) x the samples' periodic one, so G(n) / G(1/dx - n) =
    # sinc⁴(n dx) / sinc⁴((1/dx - n) dx) for the auto-spectra
    dx = 0.05
    z = tracks(200.0, dx, 2)
    sp = _spectra(z, dx, 50.0)
    n = np.array([1.0, 3.0, 7.0])        # cycles/m, below the samples' Nyquist 10
    f_lo, f_hi = n * V, (1 / dx - n) * V
    lo = analytic.measured_wheel_input(f_lo, sp, V, wheelbase_m=PARAMS.WB, sample_dx_m=dx).matrix()
    hi = analytic.measured_wheel_input(f_hi, sp, V, wheelbase_m=PARAMS.WB, sample_dx_m=dx).matrix()
    want = np.sinc(n * dx) ** 4 / np.sinc((1 / dx - n) * dx) ** 4
    np.testing.assert_allclose(lo[:, 0, 0].real / hi[:, 0, 0].real, want, rtol=1e-9)
    # the image of -n carries the conjugate cross-spectrum
    np.testing.assert_allclose(hi[:, 1, 0] / np.sinc((1 / dx - n) * dx) ** 4,
                               np.conj(lo[:, 1, 0]) / np.sinc(n * dx) ** 4, rtol=1e-9)


def test_ride_rms_from_the_file_matches_the_psd_it_was_made_from():
    """Table 4's values from the measured spectra of an 800 m file against the paper-mean
    wheel input of its own G(n), within the Welch estimate's statistics."""
    dx = 0.02
    z = tracks(800.0, dx, 3)
    sp = _spectra(z, dx, 80.0)
    model = analytic.model13(PARAMS)
    f = np.arange(0.1, 30.0, 0.01)
    meas = analytic.ride_rms(model, analytic.measured_wheel_input(f, sp, V, wheelbase_m=PARAMS.WB))
    ref_in = analytic.wheel_input(f, PSD, V, wheelbase_m=PARAMS.WB, half_track_m=T,
                                  track_model="paper-mean")
    ref = analytic.ride_rms(model, ref_in)
    # band power = a sum of the file's Welch bins (nu dof each) weighted by the response:
    # N_eff = (sum S)² / sum S² of the reference output PSD sampled at the file's bins
    # (f = n V), nu_b = nu N_eff / 1.5 (Hann's ENBW); 99.9 % two-sided interval on the rms
    nb = sp.n_cpm[1:] * V
    nb = nb[(nb >= 0.5) & (nb <= 20)]
    S = analytic.ride_psd(model, analytic.wheel_input(nb, PSD, V, wheelbase_m=PARAMS.WB,
                                                      half_track_m=T, track_model="paper-mean"))
    for j, ch in enumerate(analytic.RIDE_CHANNELS):
        n_eff = S[:, j].sum() ** 2 / np.sum(S[:, j] ** 2)
        nu_b = sp.dof * n_eff / 1.5
        lo, hi = (np.sqrt(stats.chi2.ppf(q, nu_b) / nu_b) for q in (0.0005, 0.9995))
        r = meas["unweighted"][ch] / ref["unweighted"][ch]
        assert lo < r < hi, (ch, r, lo, hi)


def test_one_track_is_refused_for_a_four_wheel_input():
    with pytest.raises(analytic.TerrainError, match=r"\(n, 2\)"):
        analytic.track_spectra(np.zeros((1000, 1)), 0.05, segment_m=10.0)


# ------------------------------------------------------------------ heightfield
def test_file_heightfield_lead_in_and_resampling(csv_200m):
    prof = read_profile(csv_200m, half_track_m=T)
    hf = file_heightfield(prof, PARAMS, speed_mps=V, duration_s=30.0)
    rs = hf.meta["resampling"]
    assert rs["factor"] == 5 and hf.dx_m == pytest.approx(0.01)      # 50 mm -> 10 mm (n dx <= 0.15)
    z_f = signal.detrend(prof.z_m, axis=0)
    x = hf.x_m
    flat = x <= hf.flat_end_m
    assert np.all(hf.z_m[:, flat] == 0.0)                            # at rest on flat ground
    i_r = int(np.argmin(np.abs(x - hf.ramp_end_m)))
    assert x[i_r] == pytest.approx(hf.ramp_end_m, abs=1e-9)         # the file starts on a node
    np.testing.assert_allclose(hf.z_m[[0, 3], i_r], z_f[0], atol=1e-15)   # ramp onto it
    # every 5th node is a file sample; between them the line (np.interp: exact arithmetic)
    np.testing.assert_allclose(hf.z_m[0, i_r::5][:100], z_f[:100, 0], atol=1e-15)
    # the stored surface: float32 of heights normalised to the span, error <= span 2^-24
    span = np.ptp(hf.z_m)
    assert rs["max_abs_m"] <= span * 2.0**-24 * 2 and rs["max_abs_m"] < 1e-7


def test_a_file_too_short_for_the_run_is_refused_naming_it(csv_200m):
    prof = read_profile(csv_200m, half_track_m=T)
    with pytest.raises(TerrainFileError, match=r"trail\.csv: 199\.95 m long; 300 s at 5 km/h "
                                                r"needs 435\.\d\d m"):
        file_heightfield(prof, PARAMS, speed_mps=V, duration_s=300.0)


# ------------------------------------------------------------------ scenario
def test_scenario_keys_without_a_file_are_those_of_before_and_with_one_its_content(csv_200m, tmp_path):
    s0 = Scenario.create()
    assert s0.key == "de83ba322691ea2e"               # tests/test_scenario.py's literal
    assert "terrain_file" not in s0.to_dict()
    s = Scenario.create(terrain=analytic.TerrainPSD(1e-4, 1.75, "file"), duration_s=30.0,
                        terrain_file=csv_200m)
    assert s.terrain_file == str(csv_200m.resolve()) and len(s.terrain_sha256) == 64
    back = Scenario.from_json(s.to_json())
    assert back == s and back.key == s.key
    assert Scenario.from_toml(s.to_toml()) == s
    # the same bytes elsewhere: the same key; other bytes: another
    moved = tmp_path / "moved.csv"
    moved.write_bytes(csv_200m.read_bytes())
    assert s.replace(terrain_file=str(moved)).key == s.key
    other = s.replace(terrain_sha256="0" * 64)
    assert other.key != s.key
    from skidder.bridge.studies import scenario_terrain_profile
    with pytest.raises(TerrainFileError, match="content changed"):
        scenario_terrain_profile(other)
    from skidder.bridge.scenario import ScenarioError
    with pytest.raises(ScenarioError, match="terrain_sha256"):
        s.replace(terrain_sha256="")


# ------------------------------------------------------------------ command line
def test_response_over_a_file_prints_table4_values(csv_200m, capsys):
    assert main(["response", "--terrain", str(csv_200m), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["track_model"] == "measured" and out["terrain"]["file"] == str(csv_200m)
    ref = analytic.ride_rms(analytic.model13(PARAMS), analytic.wheel_input(
        np.arange(0.1, 30, 0.01), PSD, V, wheelbase_m=PARAMS.WB, half_track_m=T,
        track_model="paper-mean"))
    # a 200 m file's spectra (4 segments, nu ~ 7 per bin, and the 50 mm grid's sinc⁴ up
    # to 0.87 at 20 Hz): the band rms within 30 % of the PSD it was drawn from
    for ch in ("z", "theta", "phi"):
        assert out["rms"]["unweighted"][ch] == pytest.approx(ref["unweighted"][ch], rel=0.3)


@pytest.mark.parametrize("argv, match", [
    (["response", "--terrain", "{f}", "--alpha", "1e-4"], "takes no --alpha"),
    (["rollout", "--terrain", "{f}", "--duration-s", "300", "--tires", "bonded"], "needs 435"),
    (["response", "--terrain", "{d}/missing.csv"], "missing.csv"),
], ids=["alpha-with-file", "too-short", "missing"])
def test_bad_file_use_is_one_line_exit_2(csv_200m, capsys, argv, match, tmp_path):
    argv = [a.format(f=csv_200m, d=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err


# ------------------------------------------------------------------ engine
@pytest.mark.engine
def test_engine_over_the_file_against_the_linear_model(csv_200m):
    """120 s bonded over a 200 m file (a few seconds of engine time): level 4 against the
    measured spectra, level 3 against the file's own tracks."""
    from skidder.bridge.compare import band_rms_interval
    from skidder.bridge.studies import run_twin
    s = Scenario.create(terrain=analytic.TerrainPSD(1e-4, 1.75, "file"), duration_s=120.0,
                        tires="bonded", terrain_file=csv_200m)
    run = run_twin(s, progress=False)
    c = run.comparisons["bonded"]
    for ch in analytic.RIDE_CHANNELS:
        cc = c.channels[ch]
        # the band rms ratio inside its 99 % Welch interval (band_rms_interval: the engine
        # estimate's scatter; the file's own 4-segment estimate adds a little, and the
        # driven 170 m are most of the file)
        lo, hi = band_rms_interval(c, ch, q=0.99)
        assert lo < cc.ratio < hi, (ch, cc.ratio, lo, hi)
        assert cc.in_band_fraction >= 0.9
        # level 3: the bonded contact's compliance and the sphere's enveloping leave ~0.1
        # (docs/twin.md); on this smooth 50 mm file it is 0.02-0.03
        assert cc.nrms_error < 0.1
    summ = run.summary()
    assert summ["terrain"]["sha256"] == s.terrain_sha256
    assert summ["terrain"]["resampling"]["max_abs_m"] < 1e-7


@pytest.mark.engine
def test_a_log_written_into_a_file_passes_as_the_obstacle_of_that_shape(tmp_path):
    """A half-round log (d = 0.2 m) on flat ground, written into a CSV at 10 mm, against
    ``--obstacle log:x=3,d=0.2`` on flat terrain; disc tires, both tire modes, 16 s."""
    from skidder.bridge.engine import SPHERE_RADIUS_M
    from skidder.bridge.studies import file_passages, run_twin
    from skidder.bridge.terrain import LEAD_SETTLE_S
    d_log, x_log, dx = 0.2, 3.0, 0.01
    spec = f"log:x={x_log:g},d={d_log:g}"
    obs = Scenario.create(terrain="flat", duration_s=16.0, tires="both", obstacles=(spec,),
                          tire_shape="disc")
    r_obs = run_twin(obs, progress=False)
    # the file's distance 0 is where the ramp ends; the front axle is there WB + V LEAD_SETTLE_S
    # ahead of it at the analysis start (the rear wheels settle on the file first)
    a = d_log / 2
    dist = dx * np.arange(6000)
    u = (dist - (PARAMS.WB + V * LEAD_SETTLE_S + x_log)) / a
    z = np.where(np.abs(u) <= 1, a + a * np.sqrt(np.clip(1 - u**2, 0, None)), 0.0)   # a circle on the ground
    f = tmp_path / "log.csv"
    f.write_text("distance_m,right_m,left_m\n"
                 + "\n".join(f"{p:.4f},{h:.9f},{h:.9f}" for p, h in zip(dist, z)) + "\n")
    s = Scenario.create(terrain=analytic.TerrainPSD(1e-4, 2.0, "file"), duration_s=16.0,
                        tires="both", tire_shape="disc", terrain_file=f, record_s=16.0)
    run = run_twin(s, progress=False)
    po, pf = r_obs.passages[0], file_passages(run, [spec])[0]
    # Tolerance from the grids: both sample the circle (10 mm here, 9.92 mm in the obstacle
    # run) and interpolate linearly, each below it by <= dx²/8 |z''|; the disc (radius
    # rho = R - r) touches the log from the angle asin((rho - a)/(rho + a)) = 50.4 deg up,
    # where |z''| <= 1/(a sin³) = 21.9 1/m: the surfaces differ by delta <= 5.5e-4 m on
    # the arc the wheels meet, 0.55 % of the log's radius, and the passage measures (linear
    # in the profile for the linear model; measured: <= 0.11 % for all three sources)
    # change by about delta / a
    rho = PARAMS.R - SPHERE_RADIUS_M
    sin0 = (rho - a) / (rho + a)
    delta = (dx**2 + r_obs.hfield.dx_m**2) / 8 / (a * sin0**3)
    tol = delta / a
    for src in ("contact", "bonded", "linear"):
        for ch in ("z", "theta"):          # a straight log excites no roll
            for k in ("peak", "vdv"):
                mo, mf = po.metrics[src][ch][k], pf.metrics[src][ch][k]
                assert mf == pytest.approx(mo, rel=tol), (src, ch, k, mf, mo, tol)


@pytest.mark.engine
def test_record_over_a_file_then_identify_beside_the_files_own_fit(tmp_path, capsys):
    """A 300 m file at 5 mm of forestry's G(n) (alpha 1e-4, beta 1.7528; paper-mean
    coherence, what identify assumes), recorded by the 3-DOF engine (bonded, 180 s), then
    identified: the vehicle's alpha, beta beside the file's fit over the same band."""
    f = write_csv(tmp_path / "id.csv", tracks(300.0, 0.005, 11), 0.005)
    rec = tmp_path / "id.npz"
    assert main(["record", "--model", "3dof", "--tires", "bonded", "--terrain", str(f),
                 "--duration-s", "180", "--npz", str(rec)]) == 0
    capsys.readouterr()
    assert main(["identify", str(rec), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ff = out["terrain_file_fit"]
    n_lo, n_hi = ff["band_cpm"]
    # the identification's points are its Welch bins inside 0.375-25 Hz (0.125 Hz apart, both
    # edges on the grid): n = f / V at the edges, 1 % for V's float rounding and the fit's cut
    assert n_lo == pytest.approx(0.375 / V, rel=0.01) and n_hi == pytest.approx(25 / V, rel=0.01)
    fits = ff["tracks"].values()
    # the file's fit is a known answer: its 95 % interval holds the truth on each track
    # (3.29 sd: 99.9 %, for the two tracks and two parameters together)
    for fit in fits:
        sd_b = (fit["beta_ci"][1] - fit["beta_ci"][0]) / (2 * 1.96)
        assert abs(fit["beta"] - PSD.beta) < 3.29 * sd_b
    # the vehicle's identification against the file's own fit (mean of the tracks): within
    # 3.29 combined sd; identify's OLS se treats its Welch bins as independent, and at 75 %
    # overlap neighbours correlate 0.49 and 0.048 (docs/terrain-files.md), inflating the
    # variance of a regression on them by about 1 + 2 (0.49² + 0.048²) = 1.48
    beta_f = np.mean([fit["beta"] for fit in fits])
    la_f = np.mean([np.log10(fit["alpha"]) for fit in fits])
    sd_bf = np.mean([(fit["beta_ci"][1] - fit["beta_ci"][0]) / (2 * 1.96) for fit in fits])
    sd_af = np.mean([np.log10(fit["alpha_ci"][1] / fit["alpha_ci"][0]) / (2 * 1.96) for fit in fits])
    infl = np.sqrt(1.48)
    assert abs(out["beta"] - beta_f) < 3.29 * np.hypot(infl * out["beta_se"], sd_bf)
    assert abs(np.log10(out["alpha"]) - la_f) < 3.29 * np.hypot(infl * out["log10_alpha_se"], sd_af)


def test_a_campaign_terrain_may_be_a_file_relative_to_the_spec(csv_200m, tmp_path):
    from skidder.bridge.campaign import CampaignError, load_spec
    sub = tmp_path / "specs"
    sub.mkdir()
    (sub / "trail.csv").write_bytes(csv_200m.read_bytes())
    spec = sub / "c.toml"
    base = ('terrains = ["trail.csv", "forestry"]\n[campaign]\nname = "f"\nseed = 3\n'
            'duration_s = {d}\nvehicles = ["13dof"]\ntires = ["bonded"]\nspeeds_kmh = [5.0]\nseeds = 1\n')
    spec.write_text(base.format(d=30.0))
    runs = load_spec(spec).runs()
    on_file = [r.scenario for r in runs if r.scenario.terrain_file]
    assert len(runs) == 2 and len(on_file) == 1
    assert on_file[0].terrain_file == str((sub / "trail.csv").resolve())
    assert on_file[0].terrain_sha256 == Scenario.create(terrain_file=csv_200m).terrain_sha256
    # the other run is the synthesised terrain, its key that of before files existed
    assert "terrain_file" not in next(r.scenario for r in runs if not r.scenario.terrain_file).to_dict()
    spec.write_text(base.format(d=300.0))
    with pytest.raises(CampaignError, match=r"run 0 .*trail\.csv: 199\.95 m long; 300 s .* needs 435"):
        load_spec(spec).runs()
    spec.write_text(base.format(d=30.0).replace("trail.csv", "nowhere.csv"))
    with pytest.raises(CampaignError, match=r"terrains\[0\]: .*nowhere\.csv"):
        load_spec(spec)


@pytest.mark.engine
def test_a_campaign_run_over_a_file_is_a_row(csv_200m, tmp_path):
    from skidder.bridge.campaign import run_one
    s = Scenario.create(terrain=analytic.TerrainPSD(1e-4, 1.75, "file"), duration_s=16.0,
                        tires="bonded", terrain_file=csv_200m)
    row = run_one(s)
    assert row["error"] is None and row["key"] == s.key and row["terrain"] == "file"
    assert json.loads(row["scenario"])["terrain_sha256"] == s.terrain_sha256
    # level 3 on the file's own tracks, as in the rollout test (smooth 50 mm file: ~0.03)
    assert row["nrms_error_bonded_z"] < 0.1


# ------------------------------------------------------------------ explorer
def test_the_explorer_takes_the_files_measured_spectra(csv_200m, capsys):
    from skidder.bridge import explorer
    from skidder.bridge.explorer import Design, measured_terrain
    t = measured_terrain(csv_200m, PARAMS, speed_mps=V)
    ev = explorer.evaluate(Design(PARAMS, terrain=t))
    assert main(["response", "--terrain", str(csv_200m), "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)["rms"]
    for kind in ("unweighted", "weighted"):
        for ch in ("z", "theta", "phi"):
            # the same measured input on the same 0.01 Hz grid and band integral; only the
            # order of the weighting product differs: round-off
            assert ev.rms[kind][ch] == pytest.approx(ref[kind][ch], rel=1e-12), (kind, ch)
    s = explorer.engine_scenario(Design(PARAMS, terrain=t), 30.0)
    assert s.terrain_file == str(csv_200m.resolve()) and s.tires == ("bonded", "contact")
    # the page's server starts on the file (its own choice in the terrain list)
    app = explorer.ExplorerApp("table3", port=0, terrain=str(csv_200m))
    try:
        assert app.initial_terrain.path == s.terrain_file
        assert app.initial_terrain.name == "file:trail.csv"
    finally:
        app.close()


@pytest.mark.browser
def test_the_explorer_page_shows_the_files_numbers(csv_200m, tmp_path, capsys):
    """`skidder explore --terrain FILE` in Chromium: the terrain list holds the file, and
    the page's Table 4 block is `skidder response --terrain FILE`'s to three decimals."""
    from test_explorer import FLAGS, READY, _need_browser, _start, _stop
    exe = _need_browser()
    from playwright.sync_api import sync_playwright
    assert main(["response", "--terrain", str(csv_200m), "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)["rms"]
    proc, url, _ = _start(tmp_path, "--terrain", str(csv_200m))
    try:
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=exe, headless=True, args=FLAGS)
            try:
                page = b.new_page()
                page.goto(url)
                page.wait_for_function(READY, timeout=60_000)
                sel = page.evaluate("Bokeh.documents[0].get_model_by_name('terrain').value")
                assert sel == "file:trail.csv"
                for kind in ("unweighted", "weighted"):
                    for ch in ("z", "theta", "phi"):
                        shown = page.locator(f"[data-rms='{kind}-{ch}']").inner_text()
                        assert shown == f"{ref[kind][ch]:.3f}", (kind, ch, shown)
            finally:
                b.close()
    finally:
        _stop(proc)
