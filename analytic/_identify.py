"""Terrain identification from a record of the unsuspended vehicle (Eqs. 14-17).

The paper minimises, at each of 150 frequencies, the normalised error of Eq. (15)
between the 3-DOF model's vertical (cg), pitch and roll acceleration PSDs and the
measured ones, over (alpha, beta) of G(n) = alpha n^-beta, then fits a power law
to the resulting G(n) points (Eq. 17, r² = 0.6425 in the paper).

At one frequency f_k the three model PSDs depend on alpha and beta only through
G(n_k) = alpha n_k^-beta (n_k = f_k / V): every (alpha, beta) on the line
log alpha - beta log n_k = log G_k gives the same error, so a per-frequency
(alpha, beta) is not identifiable; what a solver returns there is set by its
starting point. What is identifiable is G_k, and Eq. (15) gives it in closed form:
with r_i = (model PSD of channel i per unit G) / (measured PSD of channel i),
minimising sum_i (G r_i - 1)² gives G_k = sum r_i / sum r_i². The power law comes
from the regression of log G_k on log n_k (Eq. 17). docs/records.md, 'Terrain
identification'.

The model PSD is compared as a Welch estimate sees it (`welch_expectation`: the
Hann window's smearing of the lightly damped peaks), with G locally of the fitted
slope; beta enters the comparison only through that local slope, so a few
fixed-point passes settle it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._models import COORDS3, LinearModel, model3
from ._params import load_params
from ._errors import RecordError
from ._exposure import MOTIONS, motions
from ._recfile import Record, geometry_from_params
from ._welch import welch_expectation, welch_psd
from ._response import modal_form, output_psd
from ._terrain import TerrainPSD, wheel_input

__all__ = ["IdentifyError", "Identification", "identify_terrain", "identify_from_psd",
           "identification_frequencies", "ID_CHANNELS", "ID_TRACK_MODELS"]

#: The record's motions compared with the model's z_s, theta_s, phi_s (Eq. 15).
ID_CHANNELS = ("z_cg", "pitch", "roll")
ID_TRACK_MODELS = ("paper-mean", "isotropic")


class IdentifyError(RecordError):
    """Bad input to the terrain identification; the message names the argument."""


@dataclass(frozen=True)
class Identification:
    """Result of the identification.

    alpha (m³, G at n = 1 cycle/m), beta; r2 of the log-log regression; beta_se and
    log10_alpha_se its ordinary least-squares standard errors (per-frequency points
    treated as independent; neighbouring Welch bins are correlated, see
    docs/records.md); freq_hz, n_cpm (n_freq,); G (n_freq,) the Eq. (15) minimiser,
    m³; G_channel (n_freq, 3) the value each channel alone would give (z_cg, pitch,
    roll); eps (n_freq,) the Eq. (15) error at G; dof the Welch degrees of freedom.
    """

    alpha: float
    beta: float
    r2: float
    beta_se: float
    log10_alpha_se: float
    freq_hz: np.ndarray
    n_cpm: np.ndarray
    G: np.ndarray
    G_channel: np.ndarray
    eps: np.ndarray
    speed_mps: float
    track_model: str
    dof: float
    iterations: int
    smeared: bool
    source: str = ""
    params: str = ""

    def as_dict(self) -> dict:
        """``{"alpha", "beta", "r2", "per_frequency": [...], ..}``, JSON-ready."""
        return {
            "alpha": self.alpha, "beta": self.beta, "r2": self.r2,
            "beta_se": self.beta_se, "log10_alpha_se": self.log10_alpha_se,
            "file": self.source, "params": self.params, "speed_kmh": self.speed_mps * 3.6,
            "track_model": self.track_model, "welch_dof": self.dof,
            "model_as_welch_sees_it": self.smeared, "iterations": self.iterations,
            "n_freq": int(self.freq_hz.size),
            "note": "per frequency Eq. (15) depends on (alpha, beta) only through "
                    "G(n_k) = alpha n_k^-beta; G_k is reported, alpha and beta come "
                    "from the power regression (Eq. 17)",
            "per_frequency": [
                {"freq_hz": float(f), "n_cpm": float(n), "G": float(g), "eps": float(e),
                 "G_z_cg": float(gc[0]), "G_pitch": float(gc[1]), "G_roll": float(gc[2])}
                for f, n, g, e, gc in zip(self.freq_hz, self.n_cpm, self.G, self.eps,
                                          self.G_channel)],
        }


def identification_frequencies(freq_grid_hz, *, n_freq: int = 150,
                               band_hz=(0.375, 25.0)) -> np.ndarray:
    """Indices of ``n_freq`` bins of an even grid nearest to linspace(band, n_freq).

    Raises IdentifyError if the grid cannot give n_freq distinct bins in the band.
    """
    f = np.asarray(freq_grid_hz, dtype=float)
    lo, hi = band_hz
    if not (0 < lo < hi):
        raise IdentifyError(f"band_hz = {band_hz!r}: expected 0 < low < high (Hz)")
    if hi > f[-1] or lo < f[1]:
        raise IdentifyError(f"band_hz = {band_hz!r} is outside the record's Welch grid "
                            f"{f[1]:g}-{f[-1]:g} Hz (sample rate too low?)")
    df = f[1] - f[0]
    idx = np.unique(np.rint(np.linspace(lo, hi, n_freq) / df).astype(int))
    if idx.size < n_freq:
        raise IdentifyError(f"n_freq = {n_freq}: only {idx.size} distinct Welch bins of "
                            f"{df:g} Hz in {lo:g}-{hi:g} Hz; use fewer frequencies or a finer "
                            "resolution")
    return idx


def _power_fit(n, G):
    x, y = np.log10(n), np.log10(G)
    A = np.column_stack([np.ones_like(x), x])
    (c0, c1), *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - (c0 + c1 * x)
    ss_res = float(res @ res)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    m = x.size
    s2 = ss_res / (m - 2)
    sxx = float(((x - x.mean()) ** 2).sum())
    beta_se = np.sqrt(s2 / sxx)
    a_se = np.sqrt(s2 * (1 / m + x.mean() ** 2 / sxx))
    return 10**c0, -c1, 1 - ss_res / ss_tot, float(beta_se), float(a_se)


def identify_from_psd(freq_hz, measured_psd, model: LinearModel, *, speed_mps: float,
                      track_model: str = "paper-mean", fs_hz: float | None = None,
                      nperseg: int | None = None, beta0: float = 1.6, max_iter: int = 20,
                      tol: float = 1e-6) -> Identification:
    """Identify G(n) from measured z_cg, pitch, roll PSDs at given frequencies.

    Parameters
    ----------
    freq_hz : (n_freq,) array, Hz (> 0)
    measured_psd : (n_freq, 3) array, one-sided per Hz, (m/s²)²/Hz and (rad/s²)²/Hz,
        columns `ID_CHANNELS`
    model : the 3-DOF model (coords z_s, theta_s, phi_s)
    speed_mps : forward speed, m/s (n = f / V)
    track_model : "paper-mean" (expected left/right coherence of Eq. 10's draws) or
        "isotropic"
    fs_hz, nperseg : the Welch settings of the measurement; when given the model
        PSD is compared as that estimate sees it, else pointwise
    beta0 : starting slope (the paper's plowed field, 1.6)

    Returns
    -------
    Identification
    """
    if tuple(model.coords) != COORDS3:
        raise IdentifyError(f"model: coordinates {model.coords}; expected the 3-DOF model "
                            f"{COORDS3} (analytic.model3)")
    if track_model not in ID_TRACK_MODELS:
        raise IdentifyError(f"track_model = {track_model!r}; expected one of "
                            f"{', '.join(ID_TRACK_MODELS)} (an expected spectrum, not one "
                            "draw of cross-slopes)")
    if not (np.isfinite(speed_mps) and speed_mps > 0):
        raise IdentifyError(f"speed_mps = {speed_mps!r} must be finite and > 0")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise IdentifyError(f"max_iter = {max_iter!r} must be an integer >= 1")
    f = np.asarray(freq_hz, dtype=float)
    S = np.asarray(measured_psd, dtype=float)
    if S.shape != (f.size, 3):
        raise IdentifyError(f"measured_psd has shape {S.shape}; expected ({f.size}, 3)")
    bad = ~(np.isfinite(S) & (S > 0))
    if bad.any():
        k, i = (int(v) for v in np.argwhere(bad)[0])
        raise IdentifyError(f"measured PSD of {ID_CHANNELS[i]} is {float(S[k, i])} at {f[k]:g} Hz; "
                            "Eq. (15) divides by it: expected finite values > 0")
    p = model.params
    mf = modal_form(model.M, model.C, model.K, model.CF, model.KF)
    rows = np.eye(3)
    V = speed_mps
    n_k = f / V

    def unit_psd(beta):
        # model PSDs for G(n) = n^-beta (alpha = 1), as a function of frequency
        def fn(freq):
            inp = wheel_input(freq, TerrainPSD(1.0, beta), V, wheelbase_m=p.WB,
                              half_track_m=p.T, track_model=track_model)
            return output_psd(mf, inp, rows)
        return fn

    smear = fs_hz is not None and nperseg is not None
    beta = float(beta0)
    it = 0
    for it in range(1, max_iter + 1):
        fn = unit_psd(beta)
        E = welch_expectation(fn, f, fs_hz, nperseg) if smear else fn(f)
        # model per unit G(n_k) under the local law G(n) = G_k (n/n_k)^-beta
        r = (n_k**beta)[:, None] * E / S
        G = r.sum(axis=1) / (r * r).sum(axis=1)
        alpha, beta_new, r2, beta_se, a_se = _power_fit(n_k, G)
        converged = abs(beta_new - beta) < tol
        beta = beta_new
        # pointwise with paper-mean, n^beta E does not depend on beta: two passes
        if converged:
            break
    eps = np.sqrt(((G[:, None] * r - 1) ** 2).sum(axis=1))
    return Identification(alpha=float(alpha), beta=float(beta), r2=float(r2), beta_se=beta_se,
                          log10_alpha_se=a_se, freq_hz=f, n_cpm=n_k, G=G, G_channel=1 / r,
                          eps=eps, speed_mps=float(V), track_model=track_model,
                          dof=float("nan"), iterations=it, smeared=smear,
                          params=p.name)


def identify_terrain(record: Record, model: LinearModel | None = None, *,
                     speed_mps: float = 5 / 3.6, n_freq: int = 150,
                     band_hz=(0.375, 25.0), resolution_hz: float = 0.125,
                     overlap: float = 0.75, track_model: str = "paper-mean",
                     smear: bool = True) -> Identification:
    """Identify the terrain's G(n) = alpha n^-beta from an unsuspended-vehicle record.

    The record's Eq. (16) vertical at the cg and Eq. (6) pitch and roll (geometry
    from ``model.params``) give Welch PSDs; at ``n_freq`` bins over ``band_hz``
    Eq. (15) gives G(n_k) (closed form), and the power regression of Eq. (17)
    gives alpha, beta and r².

    Parameters
    ----------
    record : Record of the unsuspended vehicle
    model : 3-DOF model, default ``model3(load_params("table3-unsuspended"))``
    speed_mps : forward speed of the record, m/s (default 5 km/h)
    smear : compare the model PSD as the Welch estimate sees it (default) or pointwise

    Returns
    -------
    Identification
    """
    if model is None:
        model = model3(load_params("table3-unsuspended"))
    if tuple(model.coords) != COORDS3:
        raise IdentifyError(f"model: coordinates {model.coords}; expected the 3-DOF model "
                            f"{COORDS3} (analytic.model3)")
    y = motions(record, geometry_from_params(model.params))
    cols = [MOTIONS.index(c) for c in ID_CHANNELS]
    wp = welch_psd(y[:, cols], record.fs_hz, resolution_hz=resolution_hz, overlap=overlap,
                   where=record.source)
    try:
        idx = identification_frequencies(wp.freq_hz, n_freq=n_freq, band_hz=band_hz)
    except IdentifyError as exc:
        raise IdentifyError(f"{record.source}: {exc}") from None
    out = identify_from_psd(wp.freq_hz[idx], wp.psd[idx], model, speed_mps=speed_mps,
                            track_model=track_model,
                            fs_hz=record.fs_hz if smear else None,
                            nperseg=wp.nperseg if smear else None)
    import dataclasses
    return dataclasses.replace(out, dof=wp.dof, source=record.source)
