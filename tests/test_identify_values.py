"""Every number of the terrain identification against a hand computation and scipy.

A "measured" PSD is built as the model's PSD for a known G_k times a fixed
per-channel distortion; then Eq. (15)'s minimiser has the closed form
G_k = sum r_i / sum r_i² (r_i = model per unit G / measured), its error
eps_k = sqrt(sum (G_k r_i - 1)²), and Eq. (17)'s regression of log10 G on
log10 n is scipy.stats.linregress's (slope -beta, intercept log10 alpha, r², and
the two OLS standard errors).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from skidder import analytic

P3 = analytic.load_params("table3-unsuspended")
M3 = analytic.model3(P3)
V = 5 / 3.6
F = np.linspace(0.5, 20.0, 40)
N = F / V
TRUE = analytic.TerrainPSD(1e-4, 1.7528)


def unit_model_psd(beta):
    """z_s, theta_s, phi_s acceleration PSDs for G(n) = n^-beta, (n_freq, 3)."""
    inp = analytic.wheel_input(F, analytic.TerrainPSD(1.0, beta), V, wheelbase_m=P3.WB,
                               half_track_m=P3.T, track_model="paper-mean")
    return analytic.output_psd(M3, inp, np.eye(3))


@pytest.fixture(scope="module")
def case():
    rng = np.random.default_rng(5)
    g = TRUE.spatial(N) * np.exp(0.3 * rng.standard_normal(F.size))   # scattered G_k
    distort = np.exp(0.2 * rng.standard_normal((F.size, 3)))          # per channel
    E = unit_model_psd(TRUE.beta) * (N ** TRUE.beta)[:, None]         # model per unit G(n_k)
    S = E * g[:, None] * distort
    r = E / S
    G = r.sum(axis=1) / (r * r).sum(axis=1)
    eps = np.sqrt(((G[:, None] * r - 1) ** 2).sum(axis=1))
    fit = stats.linregress(np.log10(N), np.log10(G))
    res = analytic.identify_from_psd(F, S, M3, speed_mps=V)
    return res, G, r, eps, fit


# the same closed form on the same numbers, by different arithmetic: round-off (1e-12);
# n^beta E does not depend on beta for the pointwise paper-mean model (the module's
# comment; checked here through G), so the fixed-point iteration changes nothing
RT = 1e-10


def test_per_frequency_g_channels_and_error(case):
    res, G, r, eps, _ = case
    np.testing.assert_allclose(res.G, G, rtol=RT)
    np.testing.assert_allclose(res.G_channel, 1 / r, rtol=RT)
    np.testing.assert_allclose(res.eps, eps, rtol=RT)
    np.testing.assert_allclose(res.n_cpm, N, rtol=1e-15)


def test_power_law_fit_is_scipys_linregress(case):
    res, _, _, _, fit = case
    assert res.beta == pytest.approx(-fit.slope, rel=RT)
    assert res.alpha == pytest.approx(10 ** fit.intercept, rel=RT)
    assert res.r2 == pytest.approx(fit.rvalue ** 2, rel=RT)
    assert res.beta_se == pytest.approx(fit.stderr, rel=RT)
    assert res.log10_alpha_se == pytest.approx(fit.intercept_stderr, rel=RT)
    # the scatter is real: r² well below 1 and standard errors well above round-off
    assert 0.3 < res.r2 < 0.99 and res.beta_se > 0.01


def test_as_dict_carries_the_numbers(case):
    res = case[0]
    d = res.as_dict()
    for k in ("alpha", "beta", "r2", "beta_se", "log10_alpha_se"):
        assert d[k] == getattr(res, k)
    assert d["n_freq"] == F.size and d["speed_kmh"] == pytest.approx(5.0, rel=1e-15)
    pf = d["per_frequency"]
    assert [p["G"] for p in pf] == list(res.G)
    assert [p["G_z_cg"] for p in pf] == list(res.G_channel[:, 0])
    assert [p["G_pitch"] for p in pf] == list(res.G_channel[:, 1])
    assert [p["G_roll"] for p in pf] == list(res.G_channel[:, 2])
    assert [p["eps"] for p in pf] == list(res.eps)


def test_exact_measured_psd_gives_exact_terrain():
    S = unit_model_psd(TRUE.beta) * TRUE.alpha
    res = analytic.identify_from_psd(F, S, M3, speed_mps=V)
    # measured = model for G = alpha n^-beta exactly: every r_i = 1/G_k, eps = 0, r² = 1
    np.testing.assert_allclose(res.G, TRUE.spatial(N), rtol=1e-10)
    assert res.alpha == pytest.approx(TRUE.alpha, rel=1e-9)
    assert res.beta == pytest.approx(TRUE.beta, rel=1e-9)
    assert res.r2 == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(res.eps, 0.0, atol=1e-9)


def test_band_may_start_at_the_first_welch_bin():
    # the grid's first bin above 0 Hz is the lowest usable frequency: a band starting
    # there is accepted, one starting below it refused
    grid = np.arange(0, 801) * 0.125                     # 0 .. 100 Hz
    idx = analytic.identification_frequencies(grid, n_freq=10, band_hz=(0.125, 25.0))
    assert grid[idx[0]] == 0.125 and grid[idx[-1]] == 25.0 and idx.size == 10
    with pytest.raises(analytic.IdentifyError, match="outside the record's Welch grid"):
        analytic.identification_frequencies(grid, n_freq=10, band_hz=(0.1, 25.0))
