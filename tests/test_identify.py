"""Tests of skidder.analytic (terrain identification, Eqs. 14-17) and ``skidder identify``.

Tolerances come from the statistics of the per-frequency estimates (Welch degrees
of freedom, the Hann window's bin correlation); docs/records.md derives them.
"""

import json
import math

import numpy as np
import pytest
from scipy import signal

from skidder import analytic
from skidder import analytic as I
from skidder import analytic as R
from skidder.analytic import IdentifyError
from skidder.bridge.cli import main

SEED = 1415  # all randomness in this file
V = 5 / 3.6
TRUE = analytic.TerrainPSD(1e-4, 1.7528)   # Eq. (17)
P3 = analytic.load_params("table3-unsuspended")
M3 = analytic.model3(P3)
DURATION_S, FS_HZ = 300.0, 200.0


def model_psd(psd, f, track_model="paper-mean"):
    inp = analytic.wheel_input(f, psd, V, wheelbase_m=P3.WB, half_track_m=P3.T,
                               track_model=track_model)
    return analytic.output_psd(M3, inp, np.eye(3))


# ---------------------------------------------------------------------------
# exactness and identifiability
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("track_model", ["paper-mean", "isotropic"])
def test_exact_psd_round_trip(track_model):
    # the model's own PSDs as the measurement: Eq. (15) is zero at the truth and the
    # regression passes through every point; only round-off remains
    psd = analytic.TerrainPSD(2.3e-4, 1.9)
    f = np.linspace(0.375, 25, 150)
    r = I.identify_from_psd(f, model_psd(psd, f, track_model), M3, speed_mps=V,
                            track_model=track_model)
    assert r.alpha == pytest.approx(psd.alpha, rel=1e-9)
    assert r.beta == pytest.approx(psd.beta, rel=1e-9)
    assert r.r2 == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(r.eps, 0, atol=1e-9)
    np.testing.assert_allclose(r.G_channel, r.G[:, None] * np.ones(3), rtol=1e-9)


def test_exact_round_trip_with_welch_smearing():
    # the measurement is the model PSD as a Welch estimate converges to; the fixed point
    # of the smeared comparison is the truth (to the iteration tolerance, 1e-6 in beta)
    f = np.arange(3, 201) * 0.125
    nperseg = int(FS_HZ / 0.125)
    S = R.welch_expectation(lambda x: model_psd(TRUE, x), f, FS_HZ, nperseg)
    r = I.identify_from_psd(f, S, M3, speed_mps=V, fs_hz=FS_HZ, nperseg=nperseg)
    assert r.beta == pytest.approx(TRUE.beta, abs=1e-5)
    assert r.alpha == pytest.approx(TRUE.alpha, rel=1e-5)
    # pointwise, the same data give biased values: the smearing matters
    p = I.identify_from_psd(f, S, M3, speed_mps=V)
    assert abs(p.alpha / TRUE.alpha - 1) > 0.02


def test_alpha_beta_not_identifiable_at_one_frequency():
    # any (alpha, beta) with alpha n_k^-beta = G_k gives the same model PSDs at f_k,
    # hence the same Eq. (15) error: a one-parameter family
    fk = np.array([3.0])
    nk = fk[0] / V
    a1, b1 = 1e-4, 1.75
    b2 = 2.4
    a2 = a1 * nk ** (b2 - b1)
    np.testing.assert_allclose(model_psd(analytic.TerrainPSD(a2, b2), fk),
                               model_psd(analytic.TerrainPSD(a1, b1), fk), rtol=1e-12)


# ---------------------------------------------------------------------------
# synthetic records: tolerance from the per-frequency statistics
# ---------------------------------------------------------------------------

def _hann_bin_correlation(d, nperseg):
    """Correlation of Hann periodogram values d bins apart (Gaussian, smooth spectrum)."""
    w2 = signal.get_window("hann", nperseg) ** 2
    n = np.arange(nperseg)
    return abs(np.sum(w2 * np.exp(-2j * np.pi * d * n / nperseg)) / np.sum(w2)) ** 2


def _tolerances(res, dof, nperseg):
    """3-sigma bounds on beta and log10 alpha from the Welch statistics alone.

    Each G_k is a ratio of Welch estimates to the model: its log10 has sd at most
    sqrt(2/nu)/ln 10 (the three channels fully coherent; less when they are not).
    Neighbouring selected bins (1 or 2 Welch bins apart) correlate, rho = 0.44 and
    0.03: the regression's variance grows by 1 + 2 sum of the mean lag correlations.
    The Eq. (15) minimiser is biased low by O(1/nu): between -1/(2 nu) (coherent
    channels: the log of a chi-square mean) and -3/nu (independent channels: the
    (G r - 1)² criterion adds -(4/3)(2/nu)), in ln G; it shifts alpha, not beta.
    """
    sigma = math.sqrt(2 / dof) / math.log(10)
    idx = np.rint(res.freq_hz / (FS_HZ / nperseg)).astype(int)
    lags = [np.mean([_hann_bin_correlation(d, nperseg) for d in idx[l:] - idx[:-l]])
            for l in (1, 2, 3)]
    infl = math.sqrt(1 + 2 * sum(lags))
    x = np.log10(res.n_cpm)
    sxx = np.sum((x - x.mean()) ** 2)
    tol_beta = 3 * infl * sigma / math.sqrt(sxx)
    tol_log_alpha = (3 * infl * sigma * math.sqrt(1 / x.size + x.mean() ** 2 / sxx)
                     + 3 / dof / math.log(10))
    return sigma, infl, tol_beta, tol_log_alpha


@pytest.mark.parametrize("track_model, amplitudes", [("paper-mean", "rayleigh"),
                                                     ("paper", "fixed")],
                         ids=["gaussian-two-track", "paper-draws-fixed-amplitudes"])
def test_synthetic_round_trip(track_model, amplitudes):
    rec = R.synthesize_record(M3, TRUE, V, duration_s=DURATION_S, fs_hz=FS_HZ, seed=SEED,
                              track_model=track_model, amplitudes=amplitudes)
    res = I.identify_terrain(rec, M3, speed_mps=V)
    assert res.freq_hz.size == 150 and res.freq_hz[0] == 0.375 and res.freq_hz[-1] == 25.0
    sigma, infl, tol_b, tol_a = _tolerances(res, res.dof, int(FS_HZ / 0.125))
    # 300 s: nu = 153, sigma = 0.050 (log10), inflation ~1.3: tol_b ~ 0.04, tol_a ~ 0.045
    assert abs(res.beta - TRUE.beta) <= tol_b, (res.beta, tol_b)
    assert abs(math.log10(res.alpha / TRUE.alpha)) <= tol_a, (res.alpha, tol_a)
    # the scatter about the fit is no larger than the Welch statistics explain (its own
    # estimate from 148 residuals has sd ~ infl/sqrt(2 * 148) ~ 8 %): no model mismatch
    s = res.beta_se * math.sqrt(np.sum((np.log10(res.n_cpm) - np.log10(res.n_cpm).mean()) ** 2))
    assert s <= sigma * (1 + 3 * infl / math.sqrt(2 * 148))
    # r² of a line with that scatter over this span of log n
    x = np.log10(res.n_cpm)
    r2_min = 1 - (sigma * 1.3) ** 2 * (x.size - 2) / (TRUE.beta**2 * np.sum((x - x.mean()) ** 2))
    assert res.r2 >= r2_min
    # the reported OLS standard error is of the size the Welch statistics predict
    assert res.beta_se <= infl * sigma / math.sqrt(np.sum((x - x.mean()) ** 2)) * 1.3


def test_pointwise_comparison_biases_alpha():
    # without the window's smearing the lightly damped peaks bias G low (measured ~ -6 %)
    rec = R.synthesize_record(M3, TRUE, V, duration_s=DURATION_S, fs_hz=FS_HZ, seed=SEED,
                              track_model="paper-mean", amplitudes="fixed")
    s = I.identify_terrain(rec, M3, speed_mps=V)
    p = I.identify_terrain(rec, M3, speed_mps=V, smear=False)
    assert abs(math.log10(s.alpha / TRUE.alpha)) < abs(math.log10(p.alpha / TRUE.alpha))


# ---------------------------------------------------------------------------
# errors: (args, exception, match)
# ---------------------------------------------------------------------------

def _rec(fs=FS_HZ, n=None):
    n = int(fs * 20) if n is None else n
    rng = np.random.default_rng(SEED)
    return R.record_from_array(rng.normal(size=(n, 6)), fs_hz=fs, source="rec.csv")


F5 = np.linspace(1, 5, 5)
ERRORS = [
    ("13dof-model", lambda: I.identify_terrain(_rec(), analytic.model13(analytic.load_params("table3"))),
     IdentifyError, r"model: coordinates .* expected the 3-DOF model"),
    ("one-draw-track-model", lambda: I.identify_from_psd(F5, np.ones((5, 3)), M3, speed_mps=V,
                                                         track_model="paper"),
     IdentifyError, r"track_model = 'paper'; expected one of paper-mean, isotropic"),
    ("zero-psd", lambda: I.identify_from_psd(F5, np.where(np.arange(15).reshape(5, 3) == 7, 0.0, 1.0),
                                             M3, speed_mps=V),
     IdentifyError, r"measured PSD of pitch is 0.0 at 3 Hz; Eq. \(15\) divides by it"),
    ("psd-shape", lambda: I.identify_from_psd(F5, np.ones((5, 2)), M3, speed_mps=V),
     IdentifyError, r"measured_psd has shape \(5, 2\); expected \(5, 3\)"),
    ("speed", lambda: I.identify_from_psd(F5, np.ones((5, 3)), M3, speed_mps=0.0),
     IdentifyError, r"speed_mps = 0.0 must be finite and > 0"),
    ("max-iter", lambda: I.identify_from_psd(F5, np.ones((5, 3)), M3, speed_mps=V, max_iter=0),
     IdentifyError, r"max_iter = 0 must be an integer >= 1"),
    ("nyquist-below-band", lambda: I.identify_terrain(_rec(fs=40.0), M3),
     IdentifyError, r"rec.csv: band_hz = \(0.375, 25.0\) is outside the record's Welch grid"),
    ("too-many-frequencies", lambda: I.identify_terrain(_rec(), M3, n_freq=300),
     IdentifyError, r"rec.csv: n_freq = 300: only \d+ distinct Welch bins"),
    ("too-short", lambda: I.identify_terrain(_rec(n=1000), M3),
     R.RecordError, r"rec.csv: 5 s is too short for a 0.125 Hz resolution"),
]


@pytest.mark.parametrize("call, exc, match", [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_errors(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


# ---------------------------------------------------------------------------
# the command line
# ---------------------------------------------------------------------------

def test_cli_identify_json_and_plot(tmp_path, capsys):
    rec = R.synthesize_record(M3, TRUE, V, duration_s=120, fs_hz=100, seed=SEED,
                              track_model="paper-mean")
    path = tmp_path / "unsusp.npz"
    path.write_bytes(R.record_to_npz(rec))
    fig = tmp_path / "fig6.png"
    assert main(["identify", str(path), "--json", "--plot", str(fig)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"alpha", "beta", "r2", "per_frequency"} <= set(out)
    assert len(out["per_frequency"]) == 150
    assert {"freq_hz", "n_cpm", "G", "eps"} <= set(out["per_frequency"][0])
    assert fig.stat().st_size > 10_000
    assert main(["identify", str(path)]) == 0
    assert "G(n) =" in capsys.readouterr().out


def test_cli_identify_error_one_line(tmp_path, capsys):
    path = tmp_path / "r.npz"
    path.write_bytes(R.record_to_npz(_rec(fs=40.0)))
    assert main(["identify", str(path), "--out", str(tmp_path / "o.json")]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1 and "Welch grid" in cap.err
    assert not (tmp_path / "o.json").exists()


# ---------------------------------------------------------------------------
# engine records (the MuJoCo twin stands in for the field)
# ---------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.engine
def test_engine_bonded_round_trip():
    """Unsuspended engine run, bonded tires, over a terrain of known alpha, beta."""
    from skidder.bridge.studies import engine_record
    rec = engine_record(P3, vehicle="3dof", tires="bonded", psd=TRUE, speed_mps=V, seed=3,
                        track_model="paper", duration_s=DURATION_S)
    res = I.identify_terrain(rec, M3, speed_mps=V)
    # the heightfield's cosines have fixed amplitudes (paper draws): the Welch-derived
    # tolerances of the synthetic test hold (measured: beta +0.027, log10 alpha +0.009;
    # the beta offset is the sphere-on-prisms contact low-passing the profile above
    # ~10 Hz, G/G_true 0.97 at 10-20 Hz and 0.91 at 20-25 Hz, docs/records.md)
    _, _, tol_b, tol_a = _tolerances(res, res.dof, int(rec.fs_hz / 0.125))
    assert abs(res.beta - TRUE.beta) <= tol_b, (res.beta, tol_b)
    assert abs(math.log10(res.alpha / TRUE.alpha)) <= tol_a, (res.alpha, tol_a)
    assert max(rec.meta["contact_loss_fraction"]) < 1e-3   # bonded: held closed


@pytest.mark.engine
def test_cli_record_writes_a_readable_record(tmp_path, capsys):
    out = tmp_path / "eng.csv"
    assert main(["record", "--duration-s", "20", "--tires", "bonded", "--seed", "2",
                 "--csv", str(out)]) == 0
    assert "tires off the ground" in capsys.readouterr().out
    rec = R.read_record(out)
    assert rec.fs_hz == pytest.approx(1000.0, rel=1e-9) and rec.duration_s == pytest.approx(20.0)
    assert rec.meta["tires"] == "bonded" and rec.meta["seed"] == 2
