"""Engine against analytic: spectra, same-realisation time series, linear validity.

Derivations in docs/twin.md ('Welch as the reference sees it', 'Confidence band',
'Same realisation', 'Error budget'). Conventions: PSDs one-sided per Hz
((m/s²)²/Hz, (rad/s²)²/Hz), rms² = ∫ PSD df; the channels are the paper's
z (seat vertical acceleration, m/s²), theta and phi (sprung-mass pitch and roll
accelerations, rad/s²).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy import fft as sfft, signal, stats

from skidder import analytic
from skidder.analytic import welch_band

from skidder.analytic import RIDE_CHANNELS, SkidderError, welch_psd
from skidder.bridge.terrain import Heightfield, track_components, wheel_phasors

if TYPE_CHECKING:   # the comparison takes an engine result but needs no mujoco
    from skidder.bridge.engine import RolloutResult

__all__ = ["CompareError", "WELCH_SEG_S", "WELCH_OVERLAP", "BAND_HZ",
           "hann_kernel", "analytic_welch",
           "component_response", "channel_rows", "LinearFilter", "bandpass", "nrms_error",
           "ChannelComparison", "Comparison", "compare", "engine_channels",
           "tensile_fraction_components", "band_rms_interval"]

WELCH_SEG_S = 8.0           # 0.125 Hz resolution, as the paper
WELCH_OVERLAP = 0.75
BAND_HZ = (0.5, 20.0)
TAPER_S = 10.0              # LinearFilter: input back to zero after the record
BANDPASS_ORDER = 4          # Butterworth, applied forward and backward (zero phase)


class CompareError(SkidderError):
    """An engine result and a linear model cannot be compared as asked."""


# -------------------------------------------------------------------- Welch
def hann_kernel(nu_hz, fs_hz: float, nperseg: int) -> np.ndarray:
    """|W(nu)|² / (fs sum w²): the spectral kernel of scipy's periodic Hann, per Hz.

    A cosine of amplitude a at f_k gives the Welch 'density' expectation
    (a²/2) [K(f - f_k) + K(f + f_k)]; ∫ K dnu = 1 over one period fs.

    W = D(t)/2 + e^(-i pi/N) D(t - d)/4 + e^(i pi/N) D(t + d)/4, t = 2 pi nu / fs,
    d = 2 pi / N, with the Dirichlet kernel D(t) = sin(N t/2) / sin(t/2). The three share
    one numerator up to sign (sin(N (t -+ d)/2) = -sin(N t/2)): four sines per point,
    not twelve (level 4 evaluates this on ~1e6 bin-cosine pairs per run).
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


def analytic_welch(freq_hz, comp_freq_hz, power, fs_hz: float, nperseg: int,
                   *, reach_hz: float = 4.0, chunk: int = 64) -> np.ndarray:
    """The Welch expectation of a sum of cosines: sum_k P_k [K(f - f_k) + K(f + f_k)].

    freq_hz (n_f,) Welch bins; comp_freq_hz (n_k,) ascending; power (n_k, ...) mean
    squares a_k²/2 of each cosine. Returns (n_f, ...) per Hz. Cross terms between
    cosines average to zero over the random phases; they are the scatter the band
    covers. Only cosines within reach_hz of a bin are summed: the Hann kernel
    there is below 1e-10 of its peak (it falls as nu^-6), far under any ratio
    between the spectrum's peaks and valleys. comp_freq_hz must be ascending.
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


# -------------------------------------------------------------- linear model
def channel_rows(model: analytic.LinearModel) -> np.ndarray:
    """(3, n_q) displacement rows of z (seat), theta, phi (analytic.RIDE_CHANNELS)."""
    return np.array([model.output_row(r) for r, _ in analytic.RIDE_CHANNELS.values()])


# frf solves (n, n_q, n_q) complex systems: frequency blocks of this many keep that ~10 MB
# (an hour's heightfield has ~9e4 cosines: 240 MB in one block)
FREQ_BLOCK = 4096


def component_response(model, freq_hz, U, rows, *, derivative: int = 2) -> np.ndarray:
    """Complex amplitudes (n_k, n_out) of outputs rows·q^(derivative) to wheel phasors U (n_k, 4)."""
    f = np.asarray(freq_hz, float)
    rows = np.asarray(rows, float)
    Y = np.empty((f.size, rows.shape[0]), dtype=complex)
    for i in range(0, f.size, FREQ_BLOCK):
        H = analytic.frf(model, f[i:i + FREQ_BLOCK])                    # (n, n_q, 4)
        Y[i:i + FREQ_BLOCK] = np.einsum("oq,kqw,kw->ko", rows, H, U[i:i + FREQ_BLOCK])
    return Y * ((2j * np.pi * f)[:, None] ** derivative)


TIRES = tuple(f"tire{i}" for i in range(1, 5))


def _tire_transfer(model, freq_hz) -> np.ndarray:
    """(n_f, 4, 4): dynamic tire force F_i (tension positive, N) per unit wheel input w."""
    return analytic.element_transfer(model, freq_hz, TIRES)


def tensile_fraction_components(model, hf: Heightfield, speed_mps: float) -> np.ndarray:
    """(4,) Gaussian estimate Phi(-W_i / sigma_i) of the time the linear tire forces pull.

    sigma_i² = sum_k |F_ik|² / 2 over the heightfield's cosines (the spectrum the
    engine is driven with, not a wider band); W_i = analytic.static_tire_loads.
    """
    f, U = wheel_phasors(hf, speed_mps, wheelbase_m=model.params.WB)
    F = np.concatenate([np.einsum("kiw,kw->ki", _tire_transfer(model, f[i:i + FREQ_BLOCK]),
                                  U[i:i + FREQ_BLOCK]) for i in range(0, f.size, FREQ_BLOCK)])
    sigma = np.sqrt(np.sum(np.abs(F) ** 2, axis=0) / 2)
    return stats.norm.cdf(-analytic.static_tire_loads(model) / sigma)


class LinearFilter:
    """The linear model as a filter on wheel-path records of one length (cached FFT grid).

    Response from rest to given elevations under wheels 1-4: the exact frequency
    response of the sampled (band-limited) input, with pad_s of padding in which the
    input returns to zero over TAPER_S (raised cosine: an abrupt step would put a
    band-limited impulse of ground velocity, through the tire dampers, into the last
    samples) and the response decays (slowest time constant ~ 4 s), so that the
    periodic wrap-around of the FFT is negligible.
    """

    def __init__(self, model, n_samples: int, dt_s: float, rows, *, derivative: int = 2,
                 pad_s: float = 60.0, chunk: int = FREQ_BLOCK):
        self.n = int(n_samples)
        self.dt = float(dt_s)
        self.npad = sfft.next_fast_len(int(self.n + round(pad_s / dt_s)), real=True)
        f = np.fft.rfftfreq(self.npad, dt_s)
        rows = np.asarray(rows, float)
        self.G = np.zeros((f.size, rows.shape[0], 4), dtype=complex)
        self.T = np.zeros((f.size, 4, 4), dtype=complex)
        for i in range(1, f.size, chunk):     # f = 0 stays 0: inputs start from rest
            fi = f[i:i + chunk]
            H = analytic.frf(model, fi)
            self.G[i:i + chunk] = ((rows @ H)
                                   * ((2j * np.pi * fi)[:, None, None] ** derivative))
            self.T[i:i + chunk] = analytic.element_transfer(model, fi, TIRES, H=H)

    def _spectrum(self, z0):
        z0 = np.asarray(z0, float)
        if z0.shape != (self.n, 4):
            raise CompareError(f"z0: shape {z0.shape}, expected ({self.n}, 4)")
        nt = int(round(TAPER_S / self.dt))
        taper = 0.5 + 0.5 * np.cos(np.pi * np.arange(1, nt + 1) / nt)
        ext = np.zeros((self.npad, 4))
        ext[:self.n] = z0
        ext[self.n:self.n + nt] = z0[-1] * taper[:, None]
        return np.fft.rfft(ext, axis=0)

    def outputs(self, z0) -> np.ndarray:
        """(n, n_out) outputs (rows, derivative) for wheel paths z0 (n, 4), m."""
        Y = np.einsum("fow,fw->fo", self.G, self._spectrum(z0))
        return np.fft.irfft(Y, n=self.npad, axis=0)[:self.n]

    def tire_forces(self, z0) -> np.ndarray:
        """(n, 4) dynamic tire forces k delta + c delta_dot (tension positive), N."""
        Y = np.einsum("fiw,fw->fi", self.T, self._spectrum(z0))
        return np.fft.irfft(Y, n=self.npad, axis=0)[:self.n]


def bandpass(x, dt_s: float, band_hz=BAND_HZ) -> np.ndarray:
    """Zero-phase Butterworth band-pass (order BANDPASS_ORDER each way) along axis 0."""
    sos = signal.butter(BANDPASS_ORDER, band_hz, btype="bandpass", fs=1.0 / dt_s, output="sos")
    return signal.sosfiltfilt(sos, np.asarray(x, float), axis=0)


def nrms_error(y_engine, y_ref) -> np.ndarray:
    """rms(y_engine - y_ref) / rms(y_ref) along axis 0."""
    e = np.asarray(y_engine) - np.asarray(y_ref)
    return np.sqrt(np.mean(e**2, axis=0) / np.mean(np.asarray(y_ref) ** 2, axis=0))


# ---------------------------------------------------------------- engine side
def engine_channels(result: RolloutResult, model: analytic.LinearModel) -> np.ndarray:
    """(n_t, 3) engine z, theta, phi: seat accelerometer (gravity removed), and the
    engine's own step accelerations of theta_s and phi_s (vmap-mapped qacc)."""
    if "seat_z" not in result.sensors:
        raise CompareError("engine: no 'seat_z' sensor in the model")
    z = result.sensors["seat_z"]
    z = z if z.ndim == 1 else z[:, 0]
    th = result.qacc[:, model.index("theta_s")]
    ph = result.qacc[:, model.index("phi_s")]
    return np.column_stack([z, th, ph])


# ------------------------------------------------------------------ compare
@dataclass(frozen=True)
class ChannelComparison:
    """One channel. freq_hz (n_f,) Welch bins; psd_engine, psd_analytic (n_f,) per Hz
    (analytic: as Welch estimates it); band_lo, band_hi (n_f,) the 95 % band;
    rms_* over BAND_HZ (units of the channel); in_band_fraction of the bins in BAND_HZ;
    nrms_error: same-realisation error (level 3) against the traversed path;
    budget: the same error against other inputs / predicted terms."""

    name: str
    freq_hz: np.ndarray
    psd_engine: np.ndarray
    psd_analytic: np.ndarray
    band_lo: np.ndarray
    band_hi: np.ndarray
    rms_engine: float
    rms_analytic: float
    in_band_fraction: float
    nrms_error: float
    budget: dict = field(default_factory=dict)

    @property
    def ratio(self) -> float:
        """rms_engine / rms_analytic."""
        return self.rms_engine / self.rms_analytic


@dataclass(frozen=True)
class Comparison:
    """Everything one rollout says against the analytic model."""

    channels: dict
    nu: float
    segments: int
    band_factors: tuple
    contact_loss_fraction: np.ndarray
    tensile_fraction_linear: np.ndarray
    tensile_fraction_linear_timeseries: np.ndarray
    steps_per_s: float
    tires: str
    vehicle: str
    speed_mps: float
    record_s: float = float("nan")   # analysed seconds of the record (level 3, tensile_*_timeseries)
    analysed_s: float = float("nan")  # the whole analysed window, s
    # the seat's fore-aft and lateral accelerations (for A(8)): Welch PSDs (n_f, 2), engine
    # (whole window; None from a result without them) and analytic (as Welch sees it)
    seat_xy_psd_engine: np.ndarray | None = None
    seat_xy_psd_analytic: np.ndarray | None = None
    vdv_engine: dict | None = None    # {z, theta, phi}: the engine's VDV over the window


_FILTERS: dict = {}     # the last LinearFilter, by the arithmetic that decides it
_FILTERS_LOCK = threading.Lock()   # compare may run in several threads (tire modes)


def _linear_filter(model, n_samples: int, dt_s: float, rows) -> "LinearFilter":
    """A `LinearFilter`, reused when the same model, record length, step and rows recur
    (both tire modes of a scenario, the seeds of a campaign): its frequency grid of
    ~1e5 bins costs about as much as a short rollout. Keyed by the bytes of every array
    it reads, so a reuse does identical arithmetic."""
    import hashlib
    h = hashlib.sha256()
    for name in ("M", "C", "K", "CF", "KF", "a", "b", "k", "c"):
        h.update(np.ascontiguousarray(getattr(model, name), dtype=float).tobytes())
    h.update(np.ascontiguousarray(rows, dtype=float).tobytes())
    h.update(repr((tuple(model.elements), tuple(model.coords))).encode())
    key = (h.hexdigest(), int(n_samples), float(dt_s))
    with _FILTERS_LOCK:
        lf = _FILTERS.pop(key, None)
    if lf is None:
        lf = LinearFilter(model, n_samples, dt_s, rows)
    with _FILTERS_LOCK:
        _FILTERS[key] = lf
        while len(_FILTERS) > 1:        # ~25 MB each at 1e5 bins; the tire modes and
            # the seeds of a design share one
            _FILTERS.pop(next(iter(_FILTERS)))
    return lf


def compare(result: RolloutResult, model: analytic.LinearModel, hf: Heightfield, *,
            band_hz=BAND_HZ, seg_s: float = WELCH_SEG_S, budget: bool = True) -> Comparison:
    """Levels 3 and 4 for one rollout (docs/twin.md).

    Level 4: Welch PSDs of the engine's z, theta, phi over the analysed window
    against the analytic PSD as Welch estimates it (the heightfield's cosines, the
    same cross-slope draws, through the linear model; the Hann kernel), the 95 %
    band from the effective degrees of freedom, band rms of both.
    Level 4 takes the result's ``ride_welch`` (accumulated over the whole window while
    the run went). Level 3 and the time-domain tensile fraction use the record (the
    analysed part of it: `Comparison.record_s`).
    Level 3: the normalised rms error of the band-passed engine signals against the
    linear model driven by the wheel paths the engine traversed (`wheel_path_m`);
    with ``budget`` also against the surface without enveloping and against the
    spheres' own motion (which removes contact compliance and tire-body inertia),
    and the integrator's predicted share.
    """
    dt = result.dt_s
    fs = 1.0 / dt
    w = result.window
    rows = channel_rows(model)
    y_eng = engine_channels(result, model)
    wp = result.ride_welch      # accumulated over the whole window
    if wp is None or wp.nperseg != int(round(fs * seg_s)) or wp.noverlap != int(round(WELCH_OVERLAP * wp.nperseg)):
        if not result.recorded_all:
            raise CompareError(f"engine rollout: its Welch estimate is not the {seg_s:g} s one asked "
                               "for, and its record is partial; rerun without record_s")
        wp = welch_psd(y_eng[w], fs, resolution_hz=1.0 / seg_s, overlap=WELCH_OVERLAP,
                       where="engine rollout")
    f_b, P_e, nper, K, nu = wp.freq_hz, wp.psd[:, :3], wp.nperseg, wp.n_segments, wp.dof
    P_xy = wp.psd[:, 3:5] if wp.psd.shape[1] >= 5 else None      # seat fore-aft, lateral
    lo_f, hi_f = welch_band(nu)
    V = result.speed_mps
    comp = track_components(hf)
    fk = comp.freq_hz(V)
    if fk[-1] < band_hz[1] or fk[0] > band_hz[0] * 0.5:
        raise CompareError(f"heightfield: its cosines span {fk[0]:.2f}-{fk[-1]:.1f} Hz at "
                          f"{V:.3f} m/s, which does not cover the band {band_hz} Hz; "
                          "synthesize it for this speed")
    _, U = wheel_phasors(hf, V, wheelbase_m=model.params.WB)
    rows_xy = np.array([model.output_row(r) for r in ("seat_x", "seat_y")])
    Y5 = component_response(model, fk, U, np.vstack([rows, rows_xy]))
    Y = Y5[:, :3]
    S5 = analytic_welch(f_b, fk, np.abs(Y5) ** 2 / 2, fs, nper)
    S_a, S_xy = S5[:, :3], S5[:, 3:]
    sel = (f_b >= band_hz[0] - 1e-9) & (f_b <= band_hz[1] + 1e-9)
    df = f_b[1] - f_b[0]
    rms_e = np.sqrt(np.sum(P_e[sel], axis=0) * df)
    rms_a = np.sqrt(np.sum(S_a[sel], axis=0) * df)
    inside = (P_e >= lo_f * S_a) & (P_e <= hi_f * S_a)
    frac = inside[sel].mean(axis=0)

    # level 3: same realisation
    bp_e = bandpass(y_eng, dt, band_hz)[w]
    lf = _linear_filter(model, result.time_s.size, dt, rows)
    y_lin = lf.outputs(result.wheel_path_m)
    err = nrms_error(bp_e, bandpass(y_lin, dt, band_hz)[w])
    budgets = [{} for _ in RIDE_CHANNELS]
    if budget:
        plain = hf.elevation(result.wheel_x_m, result.wheel_y_m)
        e_plain = nrms_error(bp_e, bandpass(lf.outputs(plain), dt, band_hz)[w])
        e_tire = nrms_error(bp_e, bandpass(lf.outputs(result.tire_z_m), dt, band_hz)[w])
        # implicitfast shifts a mode by ~ -zeta w dt/2, which near a lightly damped
        # peak changes the response by ~ w dt / 2 relative: power-weighted over the band
        pw = np.abs(Y) ** 2
        inb = (fk >= band_hz[0]) & (fk <= band_hz[1])
        e_int = np.sqrt(np.sum(pw[inb] * ((np.pi * fk[inb] * dt) ** 2)[:, None], axis=0)
                        / np.sum(pw[inb], axis=0))
        for j in range(len(RIDE_CHANNELS)):
            budgets[j] = {"vs_traversed_path": float(err[j]),
                          "vs_surface_without_enveloping": float(e_plain[j]),
                          "vs_sphere_motion": float(e_tire[j]),
                          "integrator_predicted": float(e_int[j])}
    chans = {}
    for j, name in enumerate(RIDE_CHANNELS):
        chans[name] = ChannelComparison(
            name, f_b, P_e[:, j], S_a[:, j], lo_f * S_a[:, j], hi_f * S_a[:, j],
            float(rms_e[j]), float(rms_a[j]), float(frac[j]), float(err[j]), budgets[j])
    # linear validity
    tens = tensile_fraction_components(model, hf, V)
    F_lin = lf.tire_forces(result.wheel_path_m)[w]
    tens_ts = (F_lin > analytic.static_tire_loads(model)[None]).mean(axis=0)
    return Comparison(chans, float(nu), int(K), (lo_f, hi_f), result.contact_loss_fraction(),
                      tens, tens_ts, result.steps_per_s, result.tires, result.vehicle, V,
                      record_s=float((result.time_s.size - w.start) * dt),
                      analysed_s=float(((result.total_steps or result.time_s.size) - w.start) * dt),
                      seat_xy_psd_engine=P_xy, seat_xy_psd_analytic=S_xy,
                      vdv_engine=result.ride_vdv)


# ----------------------------------------------------------------- envelope
def band_rms_interval(comparison: "Comparison", channel: str, *, q: float = 0.95,
                      enbw_bins: float = 1.5) -> tuple[float, float]:
    """The two-sided q interval of engine/analytic band rms from Welch statistics.

    The band power is a sum of Welch bins, each chi² with nu dof; bins closer than
    Hann's equivalent noise bandwidth (1.5 bins) are not independent, and a peaked
    spectrum puts its power into few of them: N_eff = (sum S)² / sum S² bins of the
    analytic PSD, so the band power has about nu_b = nu N_eff / 1.5 dof
    (Satterthwaite) and the rms ratio lies in sqrt(chi²_{nu_b}(q) / nu_b). For sums
    of cosines with fixed amplitudes the scatter is smaller: conservative.
    """
    ch = comparison.channels[channel]
    sel = (ch.freq_hz >= BAND_HZ[0] - 1e-9) & (ch.freq_hz <= BAND_HZ[1] + 1e-9)
    S = ch.psd_analytic[sel]
    n_eff = S.sum() ** 2 / np.sum(S ** 2)
    nu_b = comparison.nu * n_eff / enbw_bins
    a = (1 - q) / 2
    return (float(np.sqrt(stats.chi2.ppf(a, nu_b) / nu_b)),
            float(np.sqrt(stats.chi2.ppf(1 - a, nu_b) / nu_b)))
