"""The four-wheel input of a measured two-track surface (Eqs. 9-10 generalised).

A measured surface gives its two wheel tracks as profiles; their spatial auto- and
cross-spectra (`track_spectra`, Welch on the detrended tracks) make the 2 x 2 track
matrix G(n). The four wheels see the two tracks, the rear ones the same profile WB
later, so the 4 x 4 wheel-input matrix at speed V is (derivation: docs/terrain-files.md,
'Both models over the file')

    S_i(f) = (1/V) [[G(n), G(n) e^{+j w WB/V}], [G(n) e^{-j w WB/V}, G(n)]],  n = f / V,

wheel order 1 front right, 2 front left, 3 rear right, 4 rear left. It is kept factored
as everywhere in skidder (`WheelInput`: S_i = L L^H): L2 the Cholesky factor of G / V,
L = [L2; e^{-j w WB/V} L2], rank 2.

The surface the wheels roll on is what the file defines between its samples: OpenCRG
(and skidder's CSV) interpolate linearly between cross sections dx apart. The spectrum
of that piecewise-linear surface is exactly sinc⁴(n dx) times the sampled sequence's
periodic spectrum (its images at m/dx +- n included), which `measured_wheel_input` uses
when given the sample spacing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ._lazy import LazyModule

signal = LazyModule("scipy.signal")

from ._terrain import TerrainError, WheelInput
from ._welch import welch_dof, welch_segments

__all__ = ["TrackSpectra", "track_spectra", "measured_wheel_input", "measured_phasors"]


@dataclass(frozen=True)
class TrackSpectra:
    """The spatial cross-spectral matrix of two track profiles.

    n_cpm (n_freq,) Welch bins, cycles/m (0 to 1/(2 dx)); G_m3 (n_freq, 2, 2) complex,
    one-sided per cycles/m (m³): G[k, i, j] = E[Z_i Z_j^*] with track 0 right, 1 left
    (Hermitian; diagonal = the tracks' PSDs, variance = ∫ G_ii dn); dx_m the profiles'
    spacing, m; segment_m, overlap, n_segments, dof: the Welch estimate's settings and
    chi-square degrees of freedom per bin; detrend: what was removed first.
    """

    n_cpm: np.ndarray
    G_m3: np.ndarray
    dx_m: float
    segment_m: float
    overlap: float
    n_segments: int
    dof: float
    detrend: str

    def coherence(self) -> np.ndarray:
        """(n_freq,) magnitude-squared coherence of the tracks, 1."""
        g = self.G_m3
        den = np.maximum(g[:, 0, 0].real * g[:, 1, 1].real, 1e-300)
        return np.abs(g[:, 0, 1]) ** 2 / den


def track_spectra(z_m, dx_m: float, *, segment_m: float, overlap: float = 0.75,
                  where: str = "profile") -> TrackSpectra:
    """Welch auto- and cross-spectra of two track profiles in spatial frequency.

    Parameters
    ----------
    z_m : (n, 2) elevations [right, left] every dx_m metres, m
    dx_m : spacing, m
    segment_m : Welch segment, m (resolution 1/segment_m cycles/m); Hann window,
        ``overlap``, each segment's mean removed after each track's least-squares line
        over the whole profile (the grade and the banking; the linear model has neither)
    where : the name error messages give the profile

    Returns
    -------
    TrackSpectra, G_m3 (n_freq, 2, 2) one-sided per cycles/m (m³).
    """
    z = np.asarray(z_m, dtype=float)
    if z.ndim != 2 or z.shape[1] != 2:
        raise TerrainError(f"{where}: tracks of shape {z.shape}; expected (n, 2) [right, left] "
                           "(a four-wheel input needs both tracks)")
    if not np.all(np.isfinite(z)):
        raise TerrainError(f"{where}: the tracks have missing values; expected none")
    if not (np.isfinite(dx_m) and dx_m > 0):
        raise TerrainError(f"dx_m: {dx_m!r}; expected a spacing > 0 m")
    nper = int(round(segment_m / dx_m))
    if not 8 <= nper <= z.shape[0]:
        raise TerrainError(f"segment_m: {segment_m!r} m is {nper} samples; expected 8 .. the "
                           f"profile's {z.shape[0]}")
    nover = min(int(round(overlap * nper)), nper - 1)
    from ._segwelch import detrend_linear, grouped_csd, grouped_welch   # a long profile: in blocks
    zd = detrend_linear(z)
    kw = dict(fs=1.0 / dx_m, window="hann", nperseg=nper, noverlap=nover, detrend="constant")
    n, g00 = grouped_welch(zd[:, 0], **kw)
    _, g11 = grouped_welch(zd[:, 1], **kw)
    # scipy's csd(x, y) averages conj(X) Y: csd(left, right) = E[Z_R Z_L^*] = G[0, 1]
    _, g01 = grouped_csd(zd[:, 1], zd[:, 0], **kw)
    G = np.empty((n.size, 2, 2), dtype=complex)
    G[:, 0, 0], G[:, 1, 1] = g00, g11
    G[:, 0, 1], G[:, 1, 0] = g01, np.conj(g01)
    K = welch_segments(z.shape[0], nper, nover)
    return TrackSpectra(n, G, float(dx_m), nper * float(dx_m), float(overlap), int(K),
                        float(welch_dof(K, nper, nover)),
                        "each track's least-squares line over the whole profile, then each "
                        "segment's mean")


def _spatial_matrix(spectra: TrackSpectra, n_cpm: np.ndarray, sample_dx_m: float | None):
    """G(n) (m, 2, 2) at arbitrary spatial frequencies: linear between the Welch bins;
    with sample_dx_m, the piecewise-linear surface's (images folded, times sinc⁴)."""
    n = np.asarray(n_cpm, float)
    nb, G = spectra.n_cpm, spectra.G_m3
    conj = np.zeros(n.shape, bool)
    m = n
    if sample_dx_m is not None:
        fs = 1.0 / sample_dx_m
        m = np.mod(n, fs)
        conj = m > fs / 2            # the image of -n: the conjugate spectrum
        m = np.where(conj, fs - m, m)
    out = np.empty(n.shape + (2, 2), dtype=complex)
    for i in range(2):
        for j in range(2):
            re = np.interp(m, nb, G[:, i, j].real, right=0.0)
            im = np.interp(m, nb, G[:, i, j].imag, right=0.0)
            out[:, i, j] = re + 1j * np.where(conj, -im, im)
    if sample_dx_m is not None:
        out *= (np.sinc(n * sample_dx_m) ** 4)[:, None, None]
    return out


def measured_wheel_input(freq_hz, spectra: TrackSpectra, speed_mps: float, *,
                         wheelbase_m: float, sample_dx_m: float | None = None) -> WheelInput:
    """The four-wheel input spectrum of a measured surface at constant speed.

    Parameters
    ----------
    freq_hz : (n_freq,) positive frequencies, Hz
    spectra : the tracks' spatial cross-spectral matrix (`track_spectra`), m³
    speed_mps : forward speed V, m/s
    wheelbase_m : front-rear distance WB: the rear wheels see the front ones' tracks
        delayed by WB/V
    sample_dx_m : the profile's sample spacing, m, when the surface is the linear
        interpolation of its samples (OpenCRG, the CSV format, the engine's grid): the
        spectrum is then that surface's, sinc⁴(n dx) times the samples' periodic one;
        None: the samples' spectrum as it stands (zero above its last bin)

    Returns
    -------
    WheelInput with L (n_freq, 4, 2): S_i = L L^H, m²/Hz one-sided; track_model
    "measured", no seed, no cross-slope draws, terrain None.
    """
    f = np.asarray(freq_hz, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise TerrainError("freq_hz: must be a 1-D array of finite frequencies > 0 Hz")
    if not (np.isfinite(speed_mps) and speed_mps > 0):
        raise TerrainError(f"speed: {speed_mps!r} must be finite and > 0 m/s")
    if not (np.isfinite(wheelbase_m) and wheelbase_m > 0):
        raise TerrainError(f"wheelbase_m: {wheelbase_m!r} must be finite and > 0 m")
    if sample_dx_m is not None and not (np.isfinite(sample_dx_m) and sample_dx_m > 0):
        raise TerrainError(f"sample_dx_m: {sample_dx_m!r} must be finite and > 0 m, or None")
    V = float(speed_mps)
    G = _spatial_matrix(spectra, f / V, sample_dx_m) / V              # m²/Hz
    a = np.sqrt(np.maximum(G[:, 0, 0].real, 0.0))
    L2 = np.zeros(f.shape + (2, 2), dtype=complex)
    L2[:, 0, 0] = a
    safe = np.where(a > 0, a, 1.0)
    L2[:, 1, 0] = np.where(a > 0, G[:, 1, 0] / safe, 0.0)             # G_LR / sqrt(G_RR)
    # a Welch matrix (a mean of outer products) and its interpolation are positive
    # semidefinite; the max only removes the round-off of a fully coherent pair
    L2[:, 1, 1] = np.sqrt(np.maximum(G[:, 1, 1].real - np.abs(L2[:, 1, 0]) ** 2, 0.0))
    rear = np.exp(-2j * np.pi * f * wheelbase_m / V)
    L = np.concatenate([L2, rear[:, None, None] * L2], axis=1)
    return WheelInput(f, L, None, None, "measured", V, None)


def measured_phasors(inputs: WheelInput) -> tuple[np.ndarray, np.ndarray]:
    """A factored input on an even frequency grid as cosines of the same mean power.

    Each frequency f_k and factor column r becomes a cosine with complex wheel amplitudes
    U = sqrt(2 df) L[k, :, r] (m), whose mean square |U|²/2 = |L|² df is the input's power
    in the bin: the form the engine comparison's references take (Welch's expectation of
    a sum of cosines). Returns freq_hz (n_k r,) ascending, Hz; U (n_k r, 4) complex, m.
    """
    f = np.asarray(inputs.freq_hz, float)
    df = np.diff(f)
    if f.size < 2 or np.ptp(df) > 1e-9 * f[-1]:
        raise TerrainError("freq_hz: measured_phasors needs an even frequency grid")
    r = inputs.L.shape[-1]
    U = np.sqrt(2 * df[0]) * np.swapaxes(inputs.L, 1, 2).reshape(-1, 4)
    return np.repeat(f, r), U
