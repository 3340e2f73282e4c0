"""Frequency response, wheel-input spectra and their PSD conventions."""

import numpy as np
import pytest
from scipy import integrate, signal

from skidder import analytic
from skidder.analytic import load_params, model3, model13

P13 = load_params("table3")
V = 5 / 3.6


@pytest.mark.parametrize("model", [model13(P13), model3(load_params("table3-unsuspended"))],
                         ids=["13dof", "3dof"])
def test_modal_frf_equals_direct_solve(model):
    f = np.linspace(0.05, 40, 400)
    H = analytic.frf(model, f)
    H0 = analytic.frf_solve(model, f)
    # both exact; the eigenvector basis is well conditioned (cond(V) ~ 1e3): 1e-10
    np.testing.assert_allclose(H, H0, rtol=0, atol=1e-10 * np.abs(H0).max())


def test_modal_form_broadcasts_over_designs():
    ms = [model13(P13.replace(kz=k)) for k in (1e5, 2e5)]
    stack = [np.stack([getattr(m, a) for m in ms]) for a in ("M", "C", "K", "CF", "KF")]
    mf = analytic.modal_form(*stack)
    f = np.array([0.7, 1.9, 9.0])
    Hb = analytic.frf(mf, f)
    for j, m in enumerate(ms):
        np.testing.assert_allclose(Hb[j], analytic.frf_solve(m, f), atol=1e-10)


def test_wheel_input_is_eq9():
    f = np.linspace(0.5, 20, 50)
    psd = analytic.terrain("forestry")
    wi = analytic.wheel_input(f, psd, V, wheelbase_m=P13.WB, half_track_m=P13.T, seed=3)
    S = wi.matrix()
    sigma = psd.temporal(f, V)
    np.testing.assert_allclose(S, np.conj(np.swapaxes(S, 1, 2)), atol=1e-30)
    for i in range(4):
        np.testing.assert_allclose(S[:, i, i].real, sigma, rtol=1e-12)
    w = 2 * np.pi * f
    tau_t, tau_p = P13.WB / V, wi.chi_m / V
    # S_ij = E[Z_i Z_j*] with wheel j delayed: the conjugate of the printed Eq. (9)
    np.testing.assert_allclose(S[:, 0, 1], sigma * np.exp(1j * w * tau_p), rtol=1e-12)
    np.testing.assert_allclose(S[:, 0, 2], sigma * np.exp(1j * w * tau_t), rtol=1e-12)
    np.testing.assert_allclose(S[:, 0, 3], sigma * np.exp(1j * w * (tau_p + tau_t)), rtol=1e-12)
    np.testing.assert_allclose(S[:, 1, 2], sigma * np.exp(-1j * w * (tau_p - tau_t)), rtol=1e-12)
    assert np.all(np.abs(wi.chi_m) <= P13.T)
    # the seed is the whole of the randomness
    again = analytic.wheel_input(f, psd, V, wheelbase_m=P13.WB, half_track_m=P13.T, seed=3)
    np.testing.assert_array_equal(again.chi_m, wi.chi_m)


def test_paper_mean_is_the_expectation_of_the_draws():
    """Averaged over seeds the left/right cross-spectrum tends to sinc(2nT)."""
    f = np.array([0.3, 0.6, 1.2])
    psd = analytic.terrain("forestry")
    n_seeds = 4000
    acc = 0
    for s in range(n_seeds):
        wi = analytic.wheel_input(f, psd, V, wheelbase_m=P13.WB, half_track_m=P13.T, seed=s)
        acc = acc + wi.matrix()[:, 0, 1] / psd.temporal(f, V)
    mean = acc / n_seeds
    expect = analytic.wheel_input(f, psd, V, wheelbase_m=P13.WB, half_track_m=P13.T,
                                  track_model="paper-mean").matrix()[:, 0, 1] / psd.temporal(f, V)
    # each draw has |e^{j..}| = 1: the mean's standard error is <= 1/sqrt(N) = 0.016; 4 sigma
    np.testing.assert_allclose(mean, expect, atol=4 / np.sqrt(n_seeds))


def test_isotropic_coherence_against_its_defining_integral():
    """gamma(n) = ∫ S2 cos(2 pi m b) dm / ∫ S2 dm with S2 ∝ (n² + m²)^-(beta+1)/2."""
    from skidder.analytic import isotropic_coherence
    beta, b = 1.7528, 3.62
    for n in (0.05, 0.2, 0.6):
        S2 = lambda m: (n * n + m * m) ** (-(beta + 1) / 2)
        num = integrate.quad(S2, 0, np.inf, weight="cos", wvar=2 * np.pi * b)[0]
        den = integrate.quad(S2, 0, np.inf)[0]
        # quad's oscillatory-weight error is ~1e-11 absolute; gamma spans 1e-5 ... 0.3
        assert isotropic_coherence(n, beta, b) == pytest.approx(num / den, rel=1e-6, abs=1e-9)


def test_temporal_psd_parseval():
    """∫ G(f/V)/V df over [f1, f2] equals ∫ G(n) dn over [f1/V, f2/V]."""
    psd = analytic.terrain("mvee")
    f = np.linspace(0.5, 20, 20001)
    n = f / V
    lhs = integrate.trapezoid(psd.temporal(f, V), f)
    rhs = integrate.trapezoid(psd.spatial(n), n)
    assert lhs == pytest.approx(rhs, rel=1e-12)


def test_terrain_presets_and_iso8608():
    assert analytic.terrain("forestry").alpha == 1e-4
    assert analytic.terrain("forestry").beta == 1.7528
    # ISO 8608 class C: G_d(n0 = 0.1) = 256e-6 m³
    c = analytic.terrain("iso-C")
    assert c.spatial(0.1) == pytest.approx(256e-6, rel=1e-12) and c.beta == 2
    with pytest.raises(analytic.TerrainError, match="did you mean 'pasture'"):
        analytic.terrain("pastur")
    with pytest.raises(analytic.TerrainError, match="alpha = -1"):
        analytic.terrain(alpha=-1, beta=2)


@pytest.mark.parametrize("name, model", [("13dof", model13(P13)),
                                         ("3dof", model3(load_params("table3-unsuspended")))])
def test_parseval_psd_equals_time_domain_variance(name, model):
    """∫ PSD df equals the variance of a time-domain simulation of the same input.

    The input is a sum of cosines on the grid k/T_rec with amplitudes sqrt(2 S Δf)
    and the same cross-slope draws; the response, simulated by scipy.signal.lsim
    (state space of M, C, K), is periodic after the transient, so its mean square
    over one period equals Σ PSD(f_k) Δf up to the input interpolation error of
    lsim's first-order hold: (w dt)²/12 <= 1e-3 at 10 Hz and dt = 1 ms.
    """
    T_rec, dt = 20.0, 1e-3
    df = 1 / T_rec
    f = np.arange(1, int(10 / df) + 1) * df
    psd = analytic.terrain("forestry")
    wi = analytic.wheel_input(f, psd, V, wheelbase_m=P13.WB, half_track_m=P13.T, seed=7)
    rows = np.array([model.output_row(r) for r in ("seat_z", "theta", "phi")])
    S = analytic.output_psd(model, wi, rows, derivative=0)
    var_psd = S.sum(axis=0) * df
    rng = np.random.default_rng(11)
    psi = rng.uniform(0, 2 * np.pi, f.size)
    t = np.arange(0, 3 * T_rec, dt)
    w = 2 * np.pi * f
    amp = np.sqrt(2 * df) * wi.L[:, :, 0]                     # (f, 4), includes sqrt(sigma) and delays
    ph = np.exp(1j * (np.outer(t, w) + psi))                   # (t, f)
    z0 = (ph @ amp).real
    n = model.n
    Minv = np.linalg.inv(model.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ model.K, -Minv @ model.C]])
    # x = [q, q' - M^-1 CF z0] removes the input derivative from the state equation
    B = np.vstack([Minv @ model.CF, Minv @ model.KF - Minv @ model.C @ Minv @ model.CF])
    Cq = np.hstack([rows, np.zeros((3, n))])
    _, y, _ = signal.lsim((A, B, Cq, np.zeros((3, 4))), z0, t)
    tail = y[t >= 2 * T_rec]        # slowest decay zeta w = 0.2 1/s: e^-8 left after 2 T_rec
    var_td = tail.var(axis=0) + tail.mean(axis=0) ** 2
    np.testing.assert_allclose(var_td, var_psd, rtol=3e-3)
