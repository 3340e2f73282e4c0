"""Welch PSD estimation, its degrees of freedom, confidence band and expectation.

One implementation for records, identification and the engine comparison: Hann
window, mean removed per segment, one-sided per Hz (units² of the signal per Hz;
rms² = ∫ PSD df). docs/records.md, 'Welch estimates'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal, stats

from ._errors import RecordError

__all__ = ["WelchPSD", "welch_psd", "welch_dof", "welch_band", "welch_expectation", "welch_segments",
           "WelchStream"]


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


def welch_expectation(psd_fn, freq_hz, fs_hz: float, nperseg: int, *, half_width_bins: int = 8,
                      sub: int = 16) -> np.ndarray:
    """What a Hann-window Welch estimate of a PSD converges to at ``freq_hz``.

    ``E[P(f)] = ∫_0^∞ S(f') [K(f - f') + K(f + f')] df'`` with the window's spectral
    kernel ``K = |W(f)|² / (fs Σ w²)`` (unit integral), truncated at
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
    w = signal.get_window("hann", nperseg)
    nn = np.arange(nperseg)
    W = np.exp(-2j * np.pi * np.outer(delta, nn) / fs_hz) @ w
    kern = np.abs(W) ** 2
    kern /= kern.sum()
    fp = np.abs(f[:, None] - delta[None, :])                # (n_freq, n_delta)
    fp = np.maximum(fp, 1e-9 * df)
    vals = np.asarray(psd_fn(fp.ravel()), dtype=float)
    vals = vals.reshape(fp.shape + vals.shape[1:])
    return np.einsum("fd...,d->f...", vals, kern)


