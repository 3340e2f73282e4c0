"""Welch PSD estimation, its degrees of freedom, confidence band and expectation.

One implementation for records, identification and the engine comparison: Hann
window, mean removed per segment, one-sided per Hz (units² of the signal per Hz;
rms² = ∫ PSD df). docs/records.md, 'Welch estimates'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ._lazy import LazyModule

signal, stats = LazyModule("scipy.signal"), LazyModule("scipy.stats")

from ._errors import RecordError

__all__ = ["WelchPSD", "welch_psd", "welch_dof", "welch_band", "welch_expectation", "welch_segments",
           "WelchStream", "hann_kernel", "welch_expectation_cosines"]


# --------------------------------------------------------------------------
# Welch PSDs
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class WelchPSD:
    """Welch estimate: freq_hz (n_freq,), psd (n_freq, n_channel) one-sided per Hz
    (units² of the signal per Hz; rms² = ∫ psd df); nperseg, noverlap samples;
    n_segments; dof the equivalent chi-square degrees of freedom per bin."""

    freq_hz: np.ndarray
    psd: np.ndarray
    fs_hz: float
    nperseg: int
    noverlap: int
    n_segments: int
    dof: float

    @property
    def resolution_hz(self) -> float:
        return self.fs_hz / self.nperseg


def _segment(fs_hz, resolution_hz, overlap, where):
    if not (isinstance(resolution_hz, (int, float)) and math.isfinite(resolution_hz)
            and resolution_hz > 0):
        raise RecordError(f"{where}: resolution_hz = {resolution_hz!r} must be > 0 Hz")
    if not (isinstance(overlap, (int, float)) and 0 <= overlap < 1):
        raise RecordError(f"{where}: overlap = {overlap!r} must be in [0, 1)")
    nperseg = int(round(fs_hz / resolution_hz))
    if nperseg < 8:
        raise RecordError(f"{where}: resolution {resolution_hz:g} Hz at {fs_hz:g} Hz gives "
                          f"{nperseg} samples per segment; expected a finer resolution")
    noverlap = int(round(overlap * nperseg))
    return nperseg, min(noverlap, nperseg - 1)


def welch_segments(n_samples: int, nperseg: int, noverlap: int) -> int:
    """Number of whole segments scipy.signal.welch averages over n_samples (0 if too short)."""
    if n_samples < nperseg:
        return 0
    return 1 + (n_samples - nperseg) // (nperseg - noverlap)


def welch_dof(n_segments: int, nperseg: int, noverlap: int) -> float:
    """Equivalent degrees of freedom of a Hann-window Welch estimate.

    ``nu = 2K / (1 + 2 sum_j (1 - j/K) rho_j^2)`` with rho_j the window's overlap
    correlation at a shift of j steps (0.659, 0.167, 0.0075 at 75 %).
    """
    K = int(n_segments)
    w = signal.get_window("hann", nperseg)
    step = nperseg - noverlap
    s = 0.0
    j = 1
    while j < K and j * step < nperseg:
        rho = float(np.dot(w[:-j * step], w[j * step:]) / np.dot(w, w))
        s += (1 - j / K) * rho**2
        j += 1
    return 2 * K / (1 + 2 * s)


def welch_band(dof: float, *, confidence: float = 0.95) -> tuple[float, float]:
    """Factors (lo, hi) with P(lo <= estimate/PSD <= hi) = confidence (chi-square, dof)."""
    a = (1 - confidence) / 2
    return float(stats.chi2.ppf(a, dof) / dof), float(stats.chi2.ppf(1 - a, dof) / dof)


def welch_psd(x, fs_hz: float, *, resolution_hz: float = 0.125, overlap: float = 0.75,
              where: str = "record") -> WelchPSD:
    """Welch PSDs of time-major samples (Hann window, mean removed per segment).

    Parameters
    ----------
    x : (n_time,) or (n_time, n_channel) array
    fs_hz : sample rate, Hz
    resolution_hz : segment length fs/resolution (default 0.125 Hz: 8 s segments)
    overlap : fraction of a segment shared with the next (default 0.75)

    Returns
    -------
    WelchPSD, psd (n_freq, n_channel) one-sided per Hz; rms² = ∫ psd df.

    Raises
    ------
    RecordError
        A record shorter than one segment.
    """
    x = np.asarray(x, dtype=float)
    x2 = x[:, None] if x.ndim == 1 else x
    nperseg, noverlap = _segment(fs_hz, resolution_hz, overlap, where)
    n = x2.shape[0]
    if n < nperseg:
        raise RecordError(f"{where}: {n / fs_hz:.4g} s is too short for a {fs_hz / nperseg:g} Hz "
                          f"resolution: one Welch segment needs {nperseg / fs_hz:g} s "
                          f"({nperseg} samples, got {n})")
    f, p = signal.welch(x2, fs=fs_hz, window="hann", nperseg=nperseg, noverlap=noverlap,
                        detrend="constant", scaling="density", axis=0)
    K = welch_segments(n, nperseg, noverlap)
    return WelchPSD(freq_hz=f, psd=p, fs_hz=float(fs_hz), nperseg=nperseg, noverlap=noverlap,
                    n_segments=K, dof=welch_dof(K, nperseg, noverlap))


class WelchStream:
    """`welch_psd` of a record that arrives in pieces, in memory bounded by one segment.

    ``push`` chunks of any length (time-major, (n,) or (n, n_channel)); ``result`` gives
    the `WelchPSD` that `welch_psd` would give on the whole record: the same segments
    (starting at sample 0, every nperseg - noverlap samples, an incomplete last one
    dropped), Hann window, mean removed per segment, one-sided density, averaged.
    Written here because scipy.signal.welch and ShortTimeFFT take whole records: a
    one-hour engine run at 1 kHz would need its full series in memory.
    """

    def __init__(self, fs_hz: float, n_channel: int, *, resolution_hz: float = 0.125,
                 overlap: float = 0.75, where: str = "record"):
        self.fs = float(fs_hz)
        self.where = where
        self.nperseg, self.noverlap = _segment(fs_hz, resolution_hz, overlap, where)
        self.step = self.nperseg - self.noverlap
        self.win = signal.get_window("hann", self.nperseg)
        # density scaling, one-sided: x2 except DC and (even nperseg) Nyquist
        self.scale = np.full(self.nperseg // 2 + 1, 2.0 / (self.fs * np.sum(self.win ** 2)))
        self.scale[0] /= 2
        if self.nperseg % 2 == 0:
            self.scale[-1] /= 2
        self.buf = np.empty((int(n_channel), 0))      # channel-major: segments contiguous
        self.sum = np.zeros((int(n_channel), self.nperseg // 2 + 1))
        self.n_samples = 0
        self.n_segments = 0

    def push(self, x) -> None:
        """Append samples (n,) or (n, n_channel)."""
        x = np.asarray(x, dtype=float)
        x = x[:, None] if x.ndim == 1 else x
        if x.shape[1] != self.buf.shape[0]:
            raise RecordError(f"{self.where}: {x.shape[1]} channels pushed, expected {self.buf.shape[0]}")
        self.n_samples += x.shape[0]
        buf = np.concatenate([self.buf, x.T], axis=1)
        n = buf.shape[1]
        k = 0 if n < self.nperseg else 1 + (n - self.nperseg) // self.step
        for j in range(k):              # one segment per engine chunk: a loop costs nothing
            seg = buf[:, j * self.step:j * self.step + self.nperseg]
            X = np.fft.rfft((seg - seg.mean(axis=1, keepdims=True)) * self.win, axis=1)
            self.sum += X.real ** 2 + X.imag ** 2
        self.n_segments += k
        self.buf = buf[:, k * self.step:].copy()

    def result(self) -> WelchPSD:
        """The Welch estimate of everything pushed so far."""
        if self.n_segments == 0:
            raise RecordError(f"{self.where}: {self.n_samples / self.fs:.4g} s is too short for a "
                              f"{self.fs / self.nperseg:g} Hz resolution: one Welch segment needs "
                              f"{self.nperseg / self.fs:g} s ({self.nperseg} samples, got {self.n_samples})")
        f = np.fft.rfftfreq(self.nperseg, 1.0 / self.fs)
        psd = (self.sum / self.n_segments * self.scale[None, :]).T
        K = self.n_segments
        return WelchPSD(freq_hz=f, psd=psd, fs_hz=self.fs, nperseg=self.nperseg,
                        noverlap=self.noverlap, n_segments=K,
                        dof=welch_dof(K, self.nperseg, self.noverlap))


def hann_kernel(nu_hz, fs_hz: float, nperseg: int) -> np.ndarray:
    """|W(nu)|² / (fs sum w²): the spectral kernel of scipy's periodic Hann, per Hz.

    A cosine of amplitude a at f_k gives the Welch 'density' expectation
    (a²/2) [K(f - f_k) + K(f + f_k)]; ∫ K dnu = 1 over one period fs. nu_hz any shape.

    W = D(t)/2 + e^(-i pi/N) D(t - d)/4 + e^(i pi/N) D(t + d)/4, t = 2 pi nu / fs,
    d = 2 pi / N, with the Dirichlet kernel D(t) = sin(N t/2) / sin(t/2). The three share
    one numerator up to sign (sin(N (t -+ d)/2) = -sin(N t/2)): four sines per point,
    not twelve (the engine comparison evaluates this on ~1e6 bin-cosine pairs per run).
    """
    N = nperseg
    nu = np.asarray(nu_hz, float)
    half = np.atleast_1d(np.pi * nu / fs_hz)            # t / 2
    sn = np.sin(N * half)
    dpi = np.pi / N

    def dirichlet(x, num):       # num / sin(x) = sin(N x) / sin(x); its limit N where sin x = 0
        s = np.sin(x)
        small = np.abs(s) < 1e-12
        out = num / np.where(small, 1.0, s)
        if small.any():
            xs = x[small]
            out[small] = N * np.cos(N * xs) / np.cos(xs)       # l'Hopital
        return out

    d0 = dirichlet(half, sn)
    dm = dirichlet(half - dpi, -sn)
    dp = dirichlet(half + dpi, -sn)
    re = 0.5 * d0 + 0.25 * np.cos(dpi) * (dm + dp)
    im = 0.25 * np.sin(dpi) * (dp - dm)
    sumw2 = 0.375 * N      # sum of the periodic Hann window squared
    return ((re * re + im * im) / (fs_hz * sumw2)).reshape(nu.shape)


def welch_expectation_cosines(freq_hz, comp_freq_hz, power, fs_hz: float, nperseg: int,
                              *, reach_hz: float = 4.0, chunk: int = 64) -> np.ndarray:
    """The Welch expectation of a sum of cosines: sum_k P_k [K(f - f_k) + K(f + f_k)].

    freq_hz (n_f,) Welch bins; comp_freq_hz (n_k,) ascending, Hz; power (n_k, ...) mean
    squares a_k²/2 of each cosine. Returns (n_f, ...) one-sided per Hz (units² of the
    signal per Hz), K = `hann_kernel`. Cross terms between cosines average to zero over
    the random phases; they are the scatter the confidence band covers. Only cosines
    within reach_hz of a bin are summed: the Hann kernel there is below 1e-10 of its
    peak (it falls as nu^-6), far under any ratio between a spectrum's peaks and valleys.
    """
    f = np.asarray(freq_hz, float)
    fk = np.asarray(comp_freq_hz, float)
    P = np.asarray(power, float)
    out = np.zeros((f.size,) + P.shape[1:])
    # bins per block so that a block's kernel matrix stays ~2e5 entries (~20 MB of
    # temporaries): an hour's heightfield has ~3e4 cosines within reach of a bin
    span = max(float(fk[-1] - fk[0]), 1e-12) if fk.size > 1 else 1.0
    in_reach = max(1.0, 2 * reach_hz * fk.size / span)
    chunk = int(np.clip(2e5 // in_reach, 1, chunk))
    for i in range(0, f.size, chunk):
        fb = f[i:i + chunk, None]
        a = np.searchsorted(fk, fb[0, 0] - reach_hz)
        b = np.searchsorted(fk, fb[-1, 0] + reach_hz)
        lo_ = np.searchsorted(fk, reach_hz - fb[-1, 0]) if fb[0, 0] < reach_hz else fk.size
        Kk = hann_kernel(fb - fk[None, a:b], fs_hz, nperseg)
        out[i:i + chunk] = np.tensordot(Kk, P[a:b], axes=(1, 0))
        if lo_ < fk.size:   # the negative-frequency image near 0 Hz
            c = np.searchsorted(fk, reach_hz + 0.0)
            Ki = hann_kernel(fb + fk[None, :c], fs_hz, nperseg)
            out[i:i + chunk] += np.tensordot(Ki, P[:c], axes=(1, 0))
    return out


def welch_expectation(psd_fn, freq_hz, fs_hz: float, nperseg: int, *, half_width_bins: int = 8,
                      sub: int = 16) -> np.ndarray:
    """What a Hann-window Welch estimate of a PSD converges to at ``freq_hz``.

    ``E[P(f)] = ∫_0^∞ S(f') [K(f - f') + K(f + f')] df'`` with the window's spectral
    kernel ``K = |W(f)|² / (fs Σ w²)`` (`hann_kernel`), truncated at
    ± half_width_bins bins and renormalised, on ``sub`` points per bin.

    Parameters
    ----------
    psd_fn : callable, (m,) Hz -> (m, n_channel) one-sided PSD per Hz
    freq_hz : (n_freq,) array, Hz (> 0)

    Returns
    -------
    (n_freq, n_channel) array, same units as psd_fn.
    """
    f = np.asarray(freq_hz, dtype=float)
    df = fs_hz / nperseg
    delta = np.arange(-half_width_bins * sub, half_width_bins * sub + 1) * (df / sub)
    kern = hann_kernel(delta, fs_hz, nperseg)
    kern /= kern.sum()
    fp = np.abs(f[:, None] - delta[None, :])                # (n_freq, n_delta)
    fp = np.maximum(fp, 1e-9 * df)
    vals = np.asarray(psd_fn(fp.ravel()), dtype=float)
    vals = vals.reshape(fp.shape + vals.shape[1:])
    return np.einsum("fd...,d->f...", vals, kern)


