"""Measured two-track profiles: displacement PSD, power-law fit, ISO 8608 class, coherence.

Spatial PSDs are one-sided per cycles/m (m³; variance = ∫ G dn), estimated by the one
Welch implementation (`welch_psd`, Hann, 75 % overlap) with distance in place of time:
a profile sampled every dx metres is a record at 1/dx samples per metre. Derivations in
docs/terrain-files.md ('The fit and its interval', 'ISO 8608 class', 'Coherence').
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ._lazy import LazyModule

signal, special, stats = (LazyModule(f"scipy.{m}") for m in ("signal", "special", "stats"))

from ._errors import SkidderError
from ._terrain import isotropic_coherence
from ._welch import welch_band, welch_expectation, welch_psd

__all__ = ["ProfileError", "ProfileSpectrum", "PowerLawFit", "ClassFit", "CoherenceCheck",
           "ProfileAnalysis", "profile_psd", "fit_power_law", "fit_iso8608", "iso8608_class",
           "track_coherence", "analyse_profile", "welch_bin_correlation", "profile_plan", "ProfilePlan",
           "ISO8608_N0_CPM", "ISO8608_BAND_CPM", "ISO8608_LIMITS", "OFFROAD_LO_CPM",
           "FIT_FIRST_BIN", "MIN_SEGMENTS", "SAMPLES_PER_WAVELENGTH", "PROFILE_OVERLAP"]


class ProfileError(SkidderError):
    """A profile too short, too coarse or otherwise unfit for the analysis asked; the
    message names the file (``where``), the value and what is needed."""


#: ISO 8608: reference spatial frequency n0, cycles/m, and the band of its classes
ISO8608_N0_CPM = 0.1
ISO8608_BAND_CPM = (0.011, 2.83)
#: upper limits of G_d(n0) per class, m³ (A < 32e-6 ... G < 131072e-6; H above)
ISO8608_LIMITS = {c: 32e-6 * 4**i for i, c in enumerate("ABCDEFG")}
#: off-road vehicles need the band down to about 0.05 cycles/m (20 m wavelengths)
OFFROAD_LO_CPM = 0.05
#: the lowest fitted Welch bin: below it the Hann window's smearing of a steep power law
#: grows fast (x1.76 at bin 4 for beta = 3.5, x1.07 for beta = 2; the fit corrects it)
FIT_FIRST_BIN = 4
#: Welch segments a profile must hold at least (75 % overlap: 1.75 segment lengths)
MIN_SEGMENTS = 4
#: samples per wavelength at the top of the band (n_hi dx <= 1/4: half of Nyquist, so
#: that a profilometer's anti-alias roll-off and the linear interpolation stay out of it)
SAMPLES_PER_WAVELENGTH = 4
PROFILE_OVERLAP = 0.75


def welch_bin_correlation(nperseg: int, noverlap: int, n_segments: int, *, lags: int = 3) -> np.ndarray:
    """Correlation of a Hann-window Welch estimate one, two, ... ``lags`` bins apart, on a
    locally flat spectrum of a Gaussian signal.

    Segment periodograms P_s(k) = |X_s(k)|² have Cov(P_s(k), P_t(k+m)) = |E X_s(k)
    X_t(k+m)*|² = |sum_n w_n w_{n+jD} e^(j 2 pi m n / N)|² sigma⁴, j = |s - t|, D the
    step; the average over K segments sums K - j pairs per shift. One segment alone gives
    (1/4 / 3/8)² = 4/9 one bin apart; 75 % overlap raises it to about 0.49 (0.048 two
    bins apart). Returns (lags,) correlations.
    """
    N, D, K = int(nperseg), int(nperseg - noverlap), int(n_segments)
    w = signal.get_window("hann", N)
    n = np.arange(N)

    def cov(m):
        tot = 0.0
        j = 0
        while j < K and j * D < N:
            a = w[j * D:] * w[:N - j * D]
            c2 = abs(np.sum(a * np.exp(2j * np.pi * m * n[j * D:] / N))) ** 2
            tot += (K if j == 0 else 2 * (K - j)) * c2
            j += 1
        return tot

    c0 = cov(0)
    return np.array([cov(m) / c0 for m in range(1, lags + 1)])


@dataclass(frozen=True)
class ProfilePlan:
    """How a profile of a given length and spacing is analysed: segment_m (Welch segment,
    m), band_cpm (lo, hi) of the fit, cycles/m, length_m, dx_m."""

    segment_m: float
    band_cpm: tuple[float, float]
    length_m: float
    dx_m: float


def profile_plan(length_m: float, dx_m: float, *, band_cpm=None, where: str = "profile") -> ProfilePlan:
    """The Welch segment and fit band for a profile, or the reason it cannot be analysed.

    Without ``band_cpm`` the band is ISO 8608's 0.011-2.83 cycles/m, its low end cut to
    what the profile carries: FIT_FIRST_BIN bins of the longest segment that the profile
    holds MIN_SEGMENTS times. A profile whose band cannot reach down to OFFROAD_LO_CPM
    (or to a given band's low end) is too short; one with fewer than
    SAMPLES_PER_WAVELENGTH samples per wavelength at the band's top (2.83 cycles/m, or a
    given band's) is too coarse.

    Raises
    ------
    ProfileError
    """
    L, dx = float(length_m), float(dx_m)
    span = 1 + (MIN_SEGMENTS - 1) * (1 - PROFILE_OVERLAP)       # segment lengths needed
    top = 1.0 / (SAMPLES_PER_WAVELENGTH * dx)
    if band_cpm is None:
        lo_need, hi = OFFROAD_LO_CPM, ISO8608_BAND_CPM[1]
        why = (f"the ISO 8608 band's top {hi:g} cycles/m (a {1 / hi:.2g} m wavelength, about a "
               "tire's contact length)")
    else:
        lo_need, hi = (float(b) for b in band_cpm)
        if not (0 < lo_need < hi):
            raise ProfileError(f"{where}: band {lo_need:g} {hi:g} cycles/m; expected 0 < LO < HI")
        why = f"the band's top {hi:g} cycles/m"
    if hi > top:
        raise ProfileError(f"{where}: spacing {dx * 1e3:.4g} mm is too coarse: {why} needs "
                           f"{SAMPLES_PER_WAVELENGTH} samples per wavelength, a spacing <= "
                           f"{1e3 / (SAMPLES_PER_WAVELENGTH * hi):.4g} mm"
                           + (" (or a --band with a lower top)" if band_cpm is None else ""))
    need_m = span * FIT_FIRST_BIN / lo_need
    if L < need_m:
        raise ProfileError(
            f"{where}: {L:.4g} m long is too short; the analysis needs >= {need_m:.4g} m: "
            f"{MIN_SEGMENTS} Welch segments of {FIT_FIRST_BIN / lo_need:.4g} m at "
            f"{PROFILE_OVERLAP:.0%} overlap, so that the fit reaches down to {lo_need:g} cycles/m "
            f"(bin {FIT_FIRST_BIN} of the segment)" + (
                "; off-road vehicles need the band down to 0.05 cycles/m" if band_cpm is None else ""))
    if band_cpm is None:
        seg = min(L / span, FIT_FIRST_BIN / ISO8608_BAND_CPM[0])
        lo = FIT_FIRST_BIN / seg
    else:
        seg = FIT_FIRST_BIN / lo_need
        lo = lo_need
    return ProfilePlan(float(seg), (float(lo), float(hi)), L, dx)


@dataclass(frozen=True)
class ProfileSpectrum:
    """Welch displacement PSDs of the tracks.

    n_cpm (n_freq,), cycles/m; psd_m3 (n_freq, n_track), one-sided, m³ (per cycles/m;
    variance = ∫ psd dn); dof the chi-square degrees of freedom per bin; band (lo, hi)
    factors of the 95 % confidence band of psd/true; segment_m, overlap, n_segments;
    detrend: what was removed before the estimate; bin_rho: the estimate's correlation
    1, 2, 3 bins apart (`welch_bin_correlation`).
    """

    n_cpm: np.ndarray
    psd_m3: np.ndarray
    dof: float
    band: tuple[float, float]
    segment_m: float
    overlap: float
    n_segments: int
    detrend: str
    bin_rho: tuple[float, ...] = ()


def _detrend(z: np.ndarray) -> np.ndarray:
    from ._segwelch import detrend_linear      # a long profile: in blocks, not whole
    return detrend_linear(z)


def profile_psd(z_m, dx_m: float, *, segment_m: float, overlap: float = PROFILE_OVERLAP,
                confidence: float = 0.95, where: str = "profile") -> ProfileSpectrum:
    """Welch PSDs of track profiles in spatial frequency.

    Parameters
    ----------
    z_m : (n,) or (n, n_track) elevations every dx_m metres, m
    dx_m : spacing, m
    segment_m : Welch segment length, m (resolution 1/segment_m cycles/m)

    Returns
    -------
    ProfileSpectrum, psd_m3 (n_freq, n_track) one-sided per cycles/m (m³). A straight
    line (least squares over the whole profile: the reference line's grade, a sensor's
    drift) is removed first, then each segment's mean (`welch_psd`).
    """
    from ._segwelch import welch_psd_grouped     # a long profile: segments a group at a time
    z = np.asarray(z_m, float)
    z = z[:, None] if z.ndim == 1 else z
    w = welch_psd_grouped(_detrend(z), 1.0 / dx_m, resolution_hz=1.0 / segment_m,
                          overlap=overlap, where=where)
    rho = welch_bin_correlation(w.nperseg, w.noverlap, w.n_segments)
    return ProfileSpectrum(w.freq_hz, w.psd, w.dof, welch_band(w.dof, confidence=confidence),
                           w.nperseg * dx_m, overlap, w.n_segments,
                           "linear trend over the whole profile, then each segment's mean",
                           tuple(float(r) for r in rho))


def _bin_correlation(m: int, rho_lags) -> np.ndarray:
    R = np.eye(m)
    for lag, rho in enumerate(rho_lags, start=1):
        idx = np.arange(m - lag)
        R[idx, idx + lag] = R[idx + lag, idx] = rho
    return R


def _log_moments(dof: float) -> tuple[float, float]:
    """Mean and variance of ln(chi²_nu / nu): psi(nu/2) - ln(nu/2), psi'(nu/2)."""
    h = dof / 2.0
    return float(special.digamma(h) - math.log(h)), float(special.polygamma(1, h))


def _smear(k: np.ndarray, beta: float) -> np.ndarray:
    """E[Welch]/G at Welch bins k of a pure power law n^-beta (scale-free: it depends on
    the bin index and beta only): the Hann window's smearing (`welch_expectation`)."""
    N = 4096
    out = np.ones(k.shape)
    near = k <= 256       # beyond, the factor is 1 + O(beta² / k²) < 1e-4
    if near.any():
        f = k[near] / N
        out[near] = welch_expectation(lambda x: (x ** -beta)[:, None], f, 1.0, N,
                                      half_width_bins=16, sub=16)[:, 0] / f ** -beta
    return out


@dataclass(frozen=True)
class PowerLawFit:
    """G(n) = alpha n^-beta fitted over band_cpm (cycles/m), m³ at 1 cycle/m.

    alpha_ci, beta_ci: (lo, hi) intervals at ``confidence``; cov (2, 2) covariance of
    (ln alpha, beta); n_bins fitted; dof of each bin; method (text).
    """

    alpha: float
    beta: float
    alpha_ci: tuple[float, float]
    beta_ci: tuple[float, float]
    cov: np.ndarray
    band_cpm: tuple[float, float]
    n_bins: int
    dof: float
    confidence: float
    method: str

    def spatial(self, n_cpm) -> np.ndarray:
        """The fitted G(n), m³."""
        return self.alpha * np.asarray(n_cpm, float) ** -self.beta

    def as_dict(self) -> dict:
        return {"alpha": self.alpha, "beta": self.beta, "alpha_ci": list(self.alpha_ci),
                "beta_ci": list(self.beta_ci), "band_cpm": list(self.band_cpm),
                "n_bins": self.n_bins, "dof_per_bin": self.dof, "confidence": self.confidence,
                "cov_lnalpha_beta": self.cov.tolist(), "method": self.method}


def _in_band(n, band_cpm, resolution, where):
    lo, hi = band_cpm
    # a hundredth of a bin of slack: the segment is a whole number of samples, so the
    # band's edges (FIT_FIRST_BIN / segment_m) fall a hair off the bins they name
    sel = (n >= lo - 0.01 * resolution) & (n <= hi + 0.01 * resolution) & (n > 0)
    if sel.sum() < 3:
        raise ProfileError(f"{where}: band {lo:g}-{hi:g} cycles/m holds {int(sel.sum())} Welch "
                           f"bins of {resolution:g} cycles/m; expected at least 3")
    return sel


def fit_power_law(spec: ProfileSpectrum, track: int = 0, *, band_cpm, confidence: float = 0.95,
                  where: str = "profile") -> PowerLawFit:
    """Least-squares fit of ln G = ln alpha - beta ln n over the band, with its interval.

    Each Welch bin is G(n) X / nu with X ~ chi²_nu, so ln of the estimate is
    ln G + ln(X/nu): mean psi(nu/2) - ln(nu/2) (removed), variance psi'(nu/2), adjacent
    bins correlated (`welch_bin_correlation`: about 0.49 one bin apart at 75 % overlap). The Hann window's smearing of
    the power law at the lowest bins is divided out for the fitted beta (two passes).
    The covariance is the least-squares sandwich (X'X)^-1 X' V X (X'X)^-1 with that V;
    intervals are normal at ``confidence`` (ln alpha, beta). docs/terrain-files.md.
    """
    n = spec.n_cpm
    sel = _in_band(n, band_cpm, n[1] - n[0], where)
    g = spec.psd_m3[sel, track]
    if np.any(g <= 0):
        raise ProfileError(f"{where}: the PSD is zero in the band (a constant profile?)")
    x = np.log(n[sel])
    k = np.rint(n[sel] / (n[1] - n[0]))
    bias, var = _log_moments(spec.dof)
    X = np.column_stack([np.ones_like(x), -x])
    beta = 2.0
    for _ in range(3):
        y = np.log(g) - bias - np.log(_smear(k, max(beta, 0.1)))
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        beta = float(coef[1])
    XtX_inv = np.linalg.inv(X.T @ X)
    V = var * _bin_correlation(x.size, spec.bin_rho)
    cov = XtX_inv @ X.T @ V @ X @ XtX_inv
    zq = float(stats.norm.ppf(0.5 + confidence / 2))
    la, sa = float(coef[0]), math.sqrt(cov[0, 0])
    sb = math.sqrt(cov[1, 1])
    return PowerLawFit(alpha=math.exp(la), beta=beta,
                       alpha_ci=(math.exp(la - zq * sa), math.exp(la + zq * sa)),
                       beta_ci=(beta - zq * sb, beta + zq * sb), cov=cov,
                       band_cpm=(float(n[sel][0]), float(n[sel][-1])), n_bins=int(sel.sum()),
                       dof=float(spec.dof), confidence=confidence,
                       method="least squares in log-log, chi-square log bias removed, Hann "
                       "smearing divided out, sandwich covariance with adjacent-bin correlation")


@dataclass(frozen=True)
class ClassFit:
    """ISO 8608: G_d(n0) with w = 2 fixed, m³, its interval, the class and the classes of
    the interval's ends; band_cpm fitted; also G_d(n0) of the free fit (alpha n0^-beta)."""

    gd_n0: float
    gd_n0_ci: tuple[float, float]
    iso_class: str
    class_ci: tuple[str, str]
    band_cpm: tuple[float, float]
    n_bins: int
    gd_n0_free: float

    def as_dict(self) -> dict:
        return {"gd_n0_m3": self.gd_n0, "gd_n0_ci_m3": list(self.gd_n0_ci),
                "class": self.iso_class, "class_ci": list(self.class_ci),
                "band_cpm": list(self.band_cpm), "n_bins": self.n_bins,
                "n0_cpm": ISO8608_N0_CPM, "w": 2.0, "gd_n0_free_fit_m3": self.gd_n0_free}


def iso8608_class(gd_n0_m3: float) -> str:
    """The ISO 8608 class (A-H) of G_d(n0), m³ (limits: ISO8608_LIMITS)."""
    for c, lim in ISO8608_LIMITS.items():
        if gd_n0_m3 < lim:
            return c
    return "H"


def fit_iso8608(spec: ProfileSpectrum, track: int = 0, *, band_cpm, fit: PowerLawFit | None = None,
                confidence: float = 0.95, where: str = "profile") -> ClassFit:
    """G_d(n0) of G_d(n) = G_d(n0) (n/n0)^-2 fitted over the band (the mean of
    ln G + 2 ln(n/n0), chi-square bias and Hann smearing removed; variance
    psi'(nu/2) 1'R1/m² with R the bins' correlation), and the class."""
    n = spec.n_cpm
    sel = _in_band(n, band_cpm, n[1] - n[0], where)
    g = spec.psd_m3[sel, track]
    k = np.rint(n[sel] / (n[1] - n[0]))
    bias, var = _log_moments(spec.dof)
    y = np.log(g) - bias - np.log(_smear(k, 2.0)) + 2.0 * np.log(n[sel] / ISO8608_N0_CPM)
    m = y.size
    mu = float(y.mean())
    s = math.sqrt(var * _bin_correlation(m, spec.bin_rho).sum()) / m
    zq = float(stats.norm.ppf(0.5 + confidence / 2))
    ci = (math.exp(mu - zq * s), math.exp(mu + zq * s))
    free = fit.alpha * ISO8608_N0_CPM ** -fit.beta if fit is not None else float("nan")
    return ClassFit(math.exp(mu), ci, iso8608_class(math.exp(mu)),
                    (iso8608_class(ci[0]), iso8608_class(ci[1])),
                    (float(n[sel][0]), float(n[sel][-1])), m, float(free))


@dataclass(frozen=True)
class CoherenceCheck:
    """Magnitude-squared coherence of the two tracks against the two-track models.

    n_cpm (n_freq,), msc (n_freq,) the Welch estimate, lo/hi (n_freq,) its 95 % band
    (Fisher z of |gamma| with nu/2 segments), models {name: (n_freq,) gamma²},
    inside {name: fraction of in-band bins whose model lies inside the band},
    z_rms {name: rms Fisher z-score in band}; best: the model with the smallest z_rms;
    band_cpm; track_m the tracks' separation, m.
    """

    n_cpm: np.ndarray
    msc: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    models: dict
    inside: dict
    z_rms: dict
    best: str
    band_cpm: tuple[float, float]
    track_m: float

    def as_dict(self) -> dict:
        return {"track_separation_m": self.track_m, "band_cpm": list(self.band_cpm),
                "inside_fraction": self.inside, "z_rms": self.z_rms, "best": self.best,
                "estimator": "scipy.signal.coherence (Hann, the PSD's segments), 95 % band "
                "by Fisher z of |gamma| with nu/2 independent segments",
                "models": {"paper-mean": "sinc²(2 n T): Eq. 10's random cross-slope delay "
                           "averaged over its draws (and what one seeded draw per frequency "
                           "gives inside a Welch bin)",
                           "isotropic": "gamma² of an isotropic surface with G ∝ n^-beta"}}


def track_coherence(z_m, dx_m: float, *, segment_m: float, half_track_m: float, beta: float,
                    band_cpm, dof: float, overlap: float = PROFILE_OVERLAP,
                    where: str = "profile") -> CoherenceCheck:
    """Coherence of two track profiles z_m (n, 2) [right, left] against the paper's
    Eq. 10 relation (paper-mean: gamma = sinc(2 n T)) and the isotropic model (tracks
    2T apart, `isotropic_coherence` with the fitted beta)."""
    from ._segwelch import grouped_coherence     # a long profile: segments a group at a time
    z = _detrend(np.asarray(z_m, float))
    nper = int(round(segment_m / dx_m))
    nover = min(int(round(overlap * nper)), nper - 1)
    n, msc = grouped_coherence(z[:, 0], z[:, 1], fs=1.0 / dx_m, window="hann", nperseg=nper,
                               noverlap=nover, detrend="constant")
    sel = _in_band(n, band_cpm, n[1] - n[0], where)
    nd = max(dof / 2.0, 2.0)                      # independent segments equivalent
    s = 1.0 / math.sqrt(2 * nd - 2)
    g = np.sqrt(np.clip(msc, 0, 1 - 1e-12))
    zc = np.arctanh(g) - 1.0 / (2 * nd - 2)       # the estimator's bias (Bendat & Piersol)
    lo = np.tanh(np.maximum(zc - 1.96 * s, 0)) ** 2
    hi = np.tanh(zc + 1.96 * s) ** 2
    nn = np.maximum(n, 1e-12)
    models = {"paper-mean": np.sinc(2 * nn * half_track_m) ** 2,
              "isotropic": isotropic_coherence(nn, beta, 2 * half_track_m) ** 2}
    inside, zr = {}, {}
    for name, m in models.items():
        mg = np.arctanh(np.sqrt(np.clip(m[sel], 0, 1 - 1e-12)))
        inside[name] = float(np.mean((m[sel] >= lo[sel]) & (m[sel] <= hi[sel])))
        zr[name] = float(np.sqrt(np.mean(((zc[sel] - mg) / s) ** 2)))
    best = min(zr, key=zr.get)
    return CoherenceCheck(n, msc, lo, hi, models, inside, zr, best,
                          (float(n[sel][0]), float(n[sel][-1])), 2 * float(half_track_m))


@dataclass(frozen=True)
class ProfileAnalysis:
    """Everything `analyse_profile` finds: plan, spectrum, per-track fits and classes
    (tracks: names), rms (m, detrended), coherence (None with one track)."""

    plan: ProfilePlan
    spectrum: ProfileSpectrum
    tracks: tuple[str, ...]
    fits: tuple[PowerLawFit, ...]
    classes: tuple[ClassFit, ...]
    rms_m: tuple[float, ...]
    coherence: CoherenceCheck | None

    def as_dict(self) -> dict:
        s = self.spectrum
        return {
            "length_m": self.plan.length_m, "dx_m": self.plan.dx_m,
            "welch": {"segment_m": s.segment_m, "overlap": s.overlap, "n_segments": s.n_segments,
                      "dof": s.dof, "band_95": list(s.band), "window": "hann",
                      "resolution_cpm": 1.0 / s.segment_m},
            "detrend": s.detrend,
            "tracks": {t: {"rms_m": r, "fit": f.as_dict(), "iso8608": c.as_dict()}
                       for t, r, f, c in zip(self.tracks, self.rms_m, self.fits, self.classes)},
            "coherence": None if self.coherence is None else self.coherence.as_dict(),
        }


def analyse_profile(z_m, dx_m: float, *, tracks=("right", "left"), half_track_m: float | None,
                    band_cpm=None, confidence: float = 0.95, where: str = "profile") -> ProfileAnalysis:
    """PSD, power-law fit, ISO 8608 class per track and (two tracks with a half-track)
    the coherence against the Eq. 10 models.

    Parameters
    ----------
    z_m : (n, n_track) track elevations every dx_m metres, m (n_track 1 or 2)
    dx_m : spacing, m
    tracks : names of the columns
    half_track_m : T, the tracks at +-T (coherence models), m, or None
    band_cpm : (lo, hi) fit band, cycles/m, or None (`profile_plan`)

    Raises
    ------
    ProfileError : too short, too coarse (`profile_plan`), or a flat profile
    """
    z = np.asarray(z_m, float)
    z = z[:, None] if z.ndim == 1 else z
    if not np.all(np.isfinite(z)):
        raise ProfileError(f"{where}: the profile has missing values; expected none")
    plan = profile_plan(dx_m * (z.shape[0] - 1), dx_m, band_cpm=band_cpm, where=where)
    spec = profile_psd(z, dx_m, segment_m=plan.segment_m, confidence=confidence, where=where)
    fits = tuple(fit_power_law(spec, i, band_cpm=plan.band_cpm, confidence=confidence, where=where)
                 for i in range(z.shape[1]))
    iso_band = (max(plan.band_cpm[0], ISO8608_BAND_CPM[0]), min(plan.band_cpm[1], ISO8608_BAND_CPM[1]))
    classes = tuple(fit_iso8608(spec, i, band_cpm=iso_band, fit=f, confidence=confidence, where=where)
                    for i, f in enumerate(fits))
    rms = tuple(float(np.std(c)) for c in _detrend(z).T)
    coh = None
    if z.shape[1] == 2 and half_track_m is not None:
        beta = float(np.mean([f.beta for f in fits]))
        coh = track_coherence(z, dx_m, segment_m=plan.segment_m, half_track_m=half_track_m,
                              beta=min(max(beta, 0.2), 5.9), band_cpm=plan.band_cpm,
                              dof=spec.dof, where=where)
    return ProfileAnalysis(plan, spec, tuple(tracks), fits, classes, rms, coh)
