"""Terrain roughness and the four-wheel input spectrum (Eqs. 9, 10, 14, 17).

Spatial PSDs are one-sided per cycles/m (m³): ``G(n) = alpha n^-beta``,
elevation variance = ∫ G dn. At speed V the temporal PSD is ``G(f/V)/V`` (m²/Hz).

The four-wheel cross-spectral matrix is kept in factored form
``S_i(f) = L(f) L(f)^H`` with ``L`` (n_freq, 4, r): the paper's model is rank 1
(all four wheels see one track profile, delayed), the coherence models rank 2.
Wheel order 1 front right, 2 front left, 3 rear right, 4 rear left; a wheel
that sees the profile later by tau carries the factor exp(-j w tau).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np
from ._lazy import LazyModule

special = LazyModule("scipy.special")

from ._errors import SkidderError

__all__ = ["TerrainPSD", "TerrainError", "terrain", "TERRAIN_PRESETS", "ISO8608_CLASSES",
           "cross_slope", "WheelInput", "wheel_input", "TRACK_MODELS",
           "left_track_factor", "isotropic_coherence"]


class TerrainError(SkidderError):
    """Bad terrain or excitation input; the message names the argument."""


# Measured terrains (the paper's Table 1, ISO 8608's classes A-H, published road and
# off-road surveys) have 1e-9 < alpha < 1e-2 m^3 and 1.5 < beta < 4; the range is
# wider by decades, and narrow enough that G(n) and the responses stay finite
TERRAIN_RANGE = {"alpha": (0.0, 1.0), "beta": (0.0, 6.0)}
TERRAIN_RANGE_WHY = {"alpha": "m^3 at 1 cycle/m; ISO 8608 class H is 2.6e-3",
                     "beta": "measured terrains have 1.5 to 4"}


@dataclass(frozen=True)
class TerrainPSD:
    """``G(n) = alpha n^-beta`` (Eq. 14), one-sided, m³ per cycles/m."""

    alpha: float
    beta: float
    name: str = "custom"

    def __post_init__(self):
        for k in ("alpha", "beta"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v > 0):
                raise TerrainError(f"terrain: {k} = {v!r} must be finite and > 0")
            lo, hi = TERRAIN_RANGE[k]
            if not lo < v <= hi:
                raise TerrainError(f"terrain: {k} = {v!r} is outside the physical range "
                                   f"{lo:g} < {k} <= {hi:g} ({TERRAIN_RANGE_WHY[k]})")

    def spatial(self, n_cpm) -> np.ndarray:
        """G(n), m³, for spatial frequency n in cycles/m (> 0)."""
        n = np.asarray(n_cpm, dtype=float)
        return self.alpha * n ** (-self.beta)

    def temporal(self, freq_hz, speed_mps: float) -> np.ndarray:
        """Temporal elevation PSD G(f/V)/V at one wheel, m²/Hz (one-sided)."""
        return self.spatial(np.asarray(freq_hz, dtype=float) / speed_mps) / speed_mps


# Table 1 of the paper (alpha in m³·(cycles/m)^beta ... as printed, beta as printed;
# 'forestry' is Eq. (17), whose beta 1.7528 Table 1 rounds to 1.76).
TERRAIN_PRESETS = {
    "plowed": TerrainPSD(6.5e-4, 1.6, "plowed"),
    "pasture": TerrainPSD(3.0e-4, 1.6, "pasture"),
    "mvee": TerrainPSD(3.16e-4, 2.27, "mvee"),
    "forestry": TerrainPSD(1.0e-4, 1.7528, "forestry"),
}

# ISO 8608: geometric-mean G_d(n0), n0 = 0.1 cycles/m, waviness w = 2, in m³.
ISO8608_CLASSES = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}


def terrain(name: str | None = None, *, alpha: float | None = None,
            beta: float | None = None) -> TerrainPSD:
    """A terrain PSD by preset name, ISO 8608 class ("iso-A" ... "iso-H"), or alpha/beta."""
    if name is None:
        if alpha is None or beta is None:
            raise TerrainError("terrain: give a preset name or both --alpha and --beta")
        return TerrainPSD(float(alpha), float(beta))
    if alpha is not None or beta is not None:
        raise TerrainError(f"terrain: {name!r} given together with alpha/beta; give one or the other")
    key = name.lower()
    if key in TERRAIN_PRESETS:
        return TERRAIN_PRESETS[key]
    if key.startswith("iso-") and key[4:].upper() in ISO8608_CLASSES:
        c = key[4:].upper()
        return TerrainPSD(ISO8608_CLASSES[c] * 0.1**2, 2.0, f"iso-{c}")
    names = list(TERRAIN_PRESETS) + [f"iso-{c}" for c in ISO8608_CLASSES]
    close = difflib.get_close_matches(key, names, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise TerrainError(f"terrain: unknown name {name!r}; expected one of {', '.join(names)}{hint}")


def cross_slope(n_freq: int, half_track: float, seed: int) -> np.ndarray:
    """Random cross-slope of Eq. (10), one draw per frequency: chi = 2T(0.5 - u), m.

    u is uniform on [0, 1) ("a random number generated between 0 and 1") from
    ``numpy.random.default_rng(seed)``; the same seed gives the same draws to the
    analytic spectrum and to the engine's heightfield.
    """
    rng = np.random.default_rng(seed)
    return 2.0 * half_track * (0.5 - rng.random(n_freq))


TRACK_MODELS = ("paper", "paper-mean", "isotropic")


@dataclass(frozen=True)
class WheelInput:
    """Factored four-wheel elevation spectrum, S_i = L L^H (m²/Hz, one-sided).

    freq_hz (n_freq,); L (n_freq, 4, r) complex; chi_m (n_freq,) cross-slope
    draws (paper model) or None; seed; track_model; speed_mps; terrain (the PSD).
    """

    freq_hz: np.ndarray
    L: np.ndarray
    chi_m: np.ndarray | None
    seed: int | None
    track_model: str
    speed_mps: float
    terrain: TerrainPSD | None = None

    def matrix(self) -> np.ndarray:
        """The full (n_freq, 4, 4) cross-spectral matrix of Eq. (9)."""
        return self.L @ np.conj(np.swapaxes(self.L, -1, -2))


def isotropic_coherence(n_cpm, beta: float, track_m: float) -> np.ndarray:
    """Coherence of two parallel tracks on an isotropic surface with G ∝ n^-beta.

    gamma(n) = 2/Gamma(nu) (pi n b)^nu K_nu(2 pi n b), nu = beta/2, b the track
    separation (docs/model.md, 'Two-track models').
    """
    nu = beta / 2.0
    x = 2 * np.pi * np.asarray(n_cpm, dtype=float) * track_m
    return 2.0 / special.gamma(nu) * (x / 2) ** nu * special.kv(nu, x)


def wheel_input(freq_hz, psd: TerrainPSD, speed_mps: float, *, wheelbase_m: float,
                half_track_m: float, track_model: str = "paper", seed: int = 0,
                chi_m=None) -> WheelInput:
    """The four-wheel input spectrum at constant speed (Eqs. 9-10).

    Parameters
    ----------
    freq_hz : (n_freq,) array of positive frequencies, Hz
    psd : TerrainPSD
    speed_mps : forward speed, m/s
    wheelbase_m : front-rear delay distance WB (tau_theta = WB/V)
    half_track_m : T of Eq. (10) (paper models); the tracks are 2T apart (isotropic)
    track_model : "paper" (seeded per-frequency cross-slope delay, Eq. 10),
        "paper-mean" (its expectation over the draws: left/right coherence
        sinc(2 n T)), or "isotropic" (coherence of an isotropic surface)
    seed : seed of the cross-slope draws (paper model)
    chi_m : optional given cross-slope draws (n_freq,), m, instead of the seed

    Returns
    -------
    WheelInput with L (n_freq, 4, r): S_i = L L^H, m²/Hz.
    """
    f = np.asarray(freq_hz, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise TerrainError("freq_hz: must be a 1-D array of finite frequencies > 0 Hz")
    if not (np.isfinite(speed_mps) and speed_mps > 0):
        raise TerrainError(f"speed: {speed_mps!r} must be finite and > 0 m/s")
    if track_model not in TRACK_MODELS:
        raise TerrainError(f"track_model: {track_model!r}; expected one of {', '.join(TRACK_MODELS)}")
    if chi_m is not None:
        chi_m = np.asarray(chi_m, dtype=float)
        if chi_m.shape != f.shape:
            raise TerrainError(f"chi_m: shape {chi_m.shape} must match freq_hz {f.shape}")
    w = 2 * np.pi * f
    amp = np.sqrt(psd.temporal(f, speed_mps))
    rear = np.exp(-1j * w * wheelbase_m / speed_mps)
    left, chi_m = left_track_factor(f / speed_mps, track_model, half_track_m=half_track_m,
                                    beta=psd.beta, seed=seed, chi_m=chi_m)
    rank = 1 if track_model == "paper" else 2
    L2 = np.zeros(f.shape + (2, rank), dtype=complex)      # right, left track; r factors
    L2[:, 0, 0] = 1.0
    L2[:, 1, :] = left[:, :rank]
    L = np.concatenate([L2, rear[:, None, None] * L2], axis=1)   # rear axle delayed by WB/V
    return WheelInput(f, amp[:, None, None] * L, chi_m, seed if track_model == "paper" else None,
                      track_model, float(speed_mps), psd)


def left_track_factor(n_cpm, track_model: str, *, half_track_m: float, beta: float,
                      seed: int = 0, chi_m=None) -> tuple[np.ndarray, np.ndarray | None]:
    """The left track's elevation in terms of the right one's, per spatial frequency.

    Left component = ``c0`` x (the right track's component) + ``c1`` x (an
    independent component of the same PSD): for "paper" c0 = exp(-j 2 pi n chi)
    with the Eq. (10) draws chi (m), c1 = 0; for the coherence models c0 = gamma,
    c1 = sqrt(1 - gamma²) (the Cholesky factor of [[1, gamma], [gamma, 1]]). The
    engine's heightfield synthesis uses the same factor, so both sides share the draws.

    Returns
    -------
    (n, 2) complex [c0, c1], and the draws chi (m, paper model) or None.
    """
    n = np.asarray(n_cpm, dtype=float)
    out = np.zeros(n.shape + (2,), dtype=complex)
    if track_model == "paper":
        chi = cross_slope(n.size, half_track_m, seed) if chi_m is None else np.asarray(chi_m, float)
        out[:, 0] = np.exp(-2j * np.pi * n * chi)
        return out, chi
    if track_model == "paper-mean":
        gamma = np.sinc(2 * n * half_track_m)
    elif track_model == "isotropic":
        gamma = isotropic_coherence(n, beta, 2 * half_track_m)
    else:
        raise TerrainError(f"track_model: {track_model!r}; expected one of {', '.join(TRACK_MODELS)}")
    out[:, 0] = gamma
    # |gamma| <= 1 for both models; the max only removes -0.0 round-off
    out[:, 1] = np.sqrt(np.maximum(1 - gamma**2, 0.0))
    return out, None

