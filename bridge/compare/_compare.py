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

from skidder import analytic
from skidder.analytic import (RIDE_CHANNELS, LazyModule, SkidderError, band_rms, welch_band,
                              welch_expectation_cosines, welch_psd)
from skidder.bridge.terrain import Heightfield, track_components, wheel_phasors

# loaded by the analysis after a run, not by the import (analytic.LazyModule)
sfft, signal, stats = (LazyModule(f"scipy.{m}") for m in ("fft", "signal", "stats"))

if TYPE_CHECKING:   # the comparison takes an engine result but needs no mujoco
    from skidder.bridge.engine import RolloutResult

__all__ = ["CompareError", "WELCH_SEG_S", "WELCH_OVERLAP", "BAND_HZ",
           "AnalyticReference", "analytic_reference",
           "channel_rows", "LinearFilter", "bandpass", "bandpass_sos", "nrms_error",
           "ChannelComparison", "Comparison", "compare", "engine_channels",
           "band_rms_interval"]

WELCH_SEG_S = 8.0           # 0.125 Hz resolution, as the paper
WELCH_OVERLAP = 0.75
BAND_HZ = (0.5, 20.0)
TAPER_S = 10.0              # LinearFilter: input back to zero after the record
BANDPASS_ORDER = 4          # Butterworth, applied forward and backward (zero phase)


class CompareError(SkidderError):
    """An engine result and a linear model cannot be compared as asked."""


# -------------------------------------------------------------- linear model
def channel_rows(model: analytic.LinearModel) -> np.ndarray:
    """(3, n_q) displacement rows of z (seat), theta, phi (analytic.RIDE_CHANNELS)."""
    return np.array([model.output_row(r) for r, _ in analytic.RIDE_CHANNELS.values()])


# frf solves (n, n_q, n_q) complex systems: frequency blocks of this many keep that ~10 MB
# (an hour's heightfield has ~9e4 cosines: 240 MB in one block)
FREQ_BLOCK = 4096

TIRES = tuple(f"tire{i}" for i in range(1, 5))
REACH_HZ = 4.0       # welch_expectation_cosines' reach: its Hann kernel is < 1e-10 beyond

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


def bandpass_sos(dt_s: float, band_hz=BAND_HZ) -> np.ndarray:
    """The band-pass's Butterworth sections (order BANDPASS_ORDER), for a step of dt_s."""
    return signal.butter(BANDPASS_ORDER, band_hz, btype="bandpass", fs=1.0 / dt_s, output="sos")


def bandpass(x, dt_s: float, band_hz=BAND_HZ) -> np.ndarray:
    """Zero-phase Butterworth band-pass (`bandpass_sos`, forward and backward) along axis 0."""
    return signal.sosfiltfilt(bandpass_sos(dt_s, band_hz), np.asarray(x, float), axis=0)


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
    rms_* over BAND_HZ (units of the channel; `analytic.band_rms`, ratio their
    quotient); in_band_fraction of the bins in BAND_HZ;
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


@dataclass(frozen=True, eq=False)
class AnalyticReference:
    """The analytic side of one scenario, which every tire mode's run is compared with:
    built once (`analytic_reference`) from the linear model and the heightfield.

    model : the linear model; hfield : the heightfield the runs use; speed_mps, m/s;
    dt_s : the engine's step, s (the Welch grid and the record's filter depend on it);
    band_hz : the band of the band rms and the in-band fractions, Hz;
    welch_freq_hz (n_f,) : the Welch bins of seg_s segments at 1/dt_s, Hz; nperseg;
    psd (n_f, 5) : Welch's expectation of the z (seat, m/s²), theta, phi (rad/s²), seat x,
        seat y (m/s²) accelerations (one-sided per Hz), from the heightfield's cosines;
    rms (3,) : band rms of z, theta, phi (`analytic.band_rms` over band_hz);
    integrator_predicted (3,) : implicitfast's predicted same-realisation error;
    tensile_fraction (4,) : the Gaussian estimate of the time the linear tire forces pull;
    rows (3, n_q) : the displacement rows of z, theta, phi (`channel_rows`).
    """

    model: analytic.LinearModel
    hfield: Heightfield
    speed_mps: float
    dt_s: float
    band_hz: tuple
    welch_freq_hz: np.ndarray
    nperseg: int
    psd: np.ndarray
    rms: np.ndarray
    integrator_predicted: np.ndarray
    tensile_fraction: np.ndarray
    rows: np.ndarray

    def linear_filter(self, n_samples: int) -> LinearFilter:
        """The linear model as a filter on records of n_samples at dt_s (shared: `_linear_filter`)."""
        return _linear_filter(self.model, n_samples, self.dt_s, self.rows)


def analytic_reference(model: analytic.LinearModel, hf: Heightfield, speed_mps: float,
                       dt_s: float, *, band_hz=BAND_HZ, seg_s: float = WELCH_SEG_S,
                       inputs: analytic.WheelInput | None = None) -> AnalyticReference:
    """The `AnalyticReference` of a heightfield driven at speed_mps, for runs stepped at dt_s.

    Level 4's analytic PSD as Welch estimates it: the heightfield's cosines (the same
    cross-slope draws, regenerated once from its seed), through the linear model (one
    frequency response per cosine, shared by the outputs and the tire forces), smeared by
    the Hann kernel (`analytic.welch_expectation_cosines`); docs/twin.md.

    inputs : a measured surface's four-wheel input on an even frequency grid (a terrain
        file, `analytic.measured_wheel_input`) instead of the heightfield's cosines: each
        bin becomes cosines of its power (`analytic.measured_phasors`), so that the same
        sum gives the Welch expectation of the continuous spectrum

    Raises
    ------
    CompareError
        The cosines do not cover the band at this speed (a heightfield made for another).
    """
    V = float(speed_mps)
    fs = 1.0 / dt_s
    if inputs is not None:
        fk, U = analytic.measured_phasors(inputs)
        n_k = fk.size

        def phasors(sl):
            return fk[sl], U[sl]
        lo_hz, hi_hz = fk[0], fk[-1]
    else:
        n_k = track_components(hf).n_cpm.size

        def phasors(sl):
            return wheel_phasors(hf, V, wheelbase_m=model.params.WB, components=sl)
        lo_hz, hi_hz = phasors(slice(0, 1))[0][0], phasors(slice(n_k - 1, n_k))[0][0]
    if hi_hz < band_hz[1] or lo_hz > band_hz[0] * 0.5:
        raise CompareError(f"heightfield: its cosines span {lo_hz:.2f}-{hi_hz:.1f} Hz at "
                           f"{V:.3f} m/s, which does not cover the band {band_hz} Hz; "
                           "synthesize it for this speed")
    rows = channel_rows(model)
    rows5 = np.vstack([rows, [model.output_row(r) for r in ("seat_x", "seat_y")]])
    nperseg = int(round(fs * seg_s))
    f_b = np.fft.rfftfreq(nperseg, 1.0 / fs)     # as scipy and analytic.WelchStream make it
    # block by block over the cosines: every sum below is additive over them, so an 8 h
    # terrain's ~7e5 cosines never stand as (n_k, ...) arrays (docs/engine.md, 'The moving
    # heightfield window'); a block's cosines reach the Welch bins within REACH_HZ only
    S5 = np.zeros((f_b.size, rows5.shape[0]))
    pw_in = np.zeros(3)          # the band's power of z, theta, phi ...
    pw_err = np.zeros(3)         # ... weighted by the integrator's error
    F2 = np.zeros(4)             # sum_k |F_ik|² of the linear tire forces
    for i in range(0, n_k, FREQ_BLOCK):
        f, u = phasors(slice(i, i + FREQ_BLOCK))
        H = analytic.frf(model, f)                                       # (n, n_q, 4)
        y = np.einsum("oq,kqw,kw->ko", rows5, H, u) * ((2j * np.pi * f) ** 2)[:, None]
        F = np.einsum("kiw,kw->ki", analytic.element_transfer(model, f, TIRES, H=H), u)
        b0 = np.searchsorted(f_b, f[0] - REACH_HZ)
        b1 = np.searchsorted(f_b, f[-1] + REACH_HZ, side="right")
        pw = np.abs(y) ** 2 / 2
        S5[b0:b1] += welch_expectation_cosines(f_b[b0:b1], f, pw, fs, nperseg,
                                               reach_hz=REACH_HZ)
        # implicitfast shifts a mode by ~ -zeta w dt/2, which near a lightly damped
        # peak changes the response by ~ w dt / 2 relative: power-weighted over the band
        inb = (f >= band_hz[0]) & (f <= band_hz[1])
        pw_in += np.sum(pw[inb, :3], axis=0)
        pw_err += np.sum(pw[inb, :3] * ((np.pi * f[inb] * dt_s) ** 2)[:, None], axis=0)
        F2 += np.sum(np.abs(F) ** 2, axis=0)
    rms = np.array([band_rms(f_b, S5[:, j], band_hz=tuple(band_hz)) for j in range(3)])
    e_int = np.sqrt(pw_err / pw_in)
    # sigma_i² = sum_k |F_ik|² / 2 over the heightfield's cosines (the spectrum the engine
    # is driven with, not a wider band); W_i = analytic.static_tire_loads
    sigma = np.sqrt(F2 / 2)
    tens = stats.norm.cdf(-analytic.static_tire_loads(model) / sigma)
    return AnalyticReference(model, hf, V, float(dt_s), tuple(band_hz), f_b, nperseg, S5,
                             rms, e_int, tens, rows)


def compare(result: RolloutResult, reference: AnalyticReference, *,
            budget: bool = True) -> Comparison:
    """Levels 3 and 4 for one rollout against its scenario's `AnalyticReference`
    (docs/twin.md).

    Level 4: Welch PSDs of the engine's z, theta, phi over the analysed window
    against the analytic PSD as Welch estimates it (``reference.psd``), the 95 %
    band from the effective degrees of freedom, band rms of both by one integrator
    (`analytic.band_rms`), so that ``ChannelComparison.ratio`` is their quotient.
    Level 4 takes the result's ``window_stats.ride_welch`` (accumulated over the whole window while
    the run went). Level 3 and the time-domain tensile fraction use the record (the
    analysed part of it: `Comparison.record_s`).
    Level 3: the normalised rms error of the band-passed engine signals against the
    linear model driven by the wheel paths the engine traversed (`wheel_path_m`);
    with ``budget`` also against the surface without enveloping and against the
    spheres' own motion (which removes contact compliance and tire-body inertia),
    and the integrator's predicted share.
    """
    ref = reference
    model, hf, band_hz = ref.model, ref.hfield, ref.band_hz
    dt = result.dt_s
    if dt != ref.dt_s or result.speed_mps != ref.speed_mps:
        raise CompareError(f"engine rollout: dt {dt:g} s at {result.speed_mps:g} m/s; its reference "
                           f"was made for dt {ref.dt_s:g} s at {ref.speed_mps:g} m/s")
    fs = 1.0 / dt
    w = result.window
    y_eng = engine_channels(result, model)
    stats = result.window_stats
    wp = stats.ride_welch      # accumulated over the whole window
    if wp is None or wp.nperseg != ref.nperseg or wp.noverlap != int(round(WELCH_OVERLAP * wp.nperseg)):
        if not result.recorded_all:
            raise CompareError(f"engine rollout: its Welch estimate is not the {ref.nperseg * dt:g} s "
                               "one asked for, and its record is partial; rerun without record_s")
        wp = welch_psd(y_eng[w], fs, resolution_hz=1.0 / (ref.nperseg * dt), overlap=WELCH_OVERLAP,
                       where="engine rollout")
    f_b, P_e, K, nu = wp.freq_hz, wp.psd[:, :3], wp.n_segments, wp.dof
    P_xy = wp.psd[:, 3:5] if wp.psd.shape[1] >= 5 else None      # seat fore-aft, lateral
    lo_f, hi_f = welch_band(nu)
    S_a, S_xy = ref.psd[:, :3], ref.psd[:, 3:]
    sel = (f_b >= band_hz[0] - 1e-9) & (f_b <= band_hz[1] + 1e-9)
    rms_e = [band_rms(f_b, P_e[:, j], band_hz=band_hz) for j in range(3)]
    inside = (P_e >= lo_f * S_a) & (P_e <= hi_f * S_a)
    frac = inside[sel].mean(axis=0)

    # level 3: same realisation
    bp_e = bandpass(y_eng, dt, band_hz)[w]
    lf = ref.linear_filter(result.time_s.size)
    y_lin = lf.outputs(result.wheel_path_m)
    err = nrms_error(bp_e, bandpass(y_lin, dt, band_hz)[w])
    budgets = [{} for _ in RIDE_CHANNELS]
    if budget:
        plain = hf.elevation(result.wheel_x_m, result.wheel_y_m)
        e_plain = nrms_error(bp_e, bandpass(lf.outputs(plain), dt, band_hz)[w])
        e_tire = nrms_error(bp_e, bandpass(lf.outputs(result.tire_z_m), dt, band_hz)[w])
        for j in range(len(RIDE_CHANNELS)):
            budgets[j] = {"vs_traversed_path": float(err[j]),
                          "vs_surface_without_enveloping": float(e_plain[j]),
                          "vs_sphere_motion": float(e_tire[j]),
                          "integrator_predicted": float(ref.integrator_predicted[j])}
    chans = {}
    for j, name in enumerate(RIDE_CHANNELS):
        chans[name] = ChannelComparison(
            name, f_b, P_e[:, j], S_a[:, j], lo_f * S_a[:, j], hi_f * S_a[:, j],
            float(rms_e[j]), float(ref.rms[j]), float(frac[j]), float(err[j]), budgets[j])
    # linear validity
    F_lin = lf.tire_forces(result.wheel_path_m)[w]
    tens_ts = (F_lin > analytic.static_tire_loads(model)[None]).mean(axis=0)
    return Comparison(chans, float(nu), int(K), (lo_f, hi_f), stats.contact_loss_fraction,
                      ref.tensile_fraction, tens_ts, result.steps_per_s, result.tires,
                      result.vehicle, result.speed_mps,
                      record_s=float((result.time_s.size - w.start) * dt),
                      analysed_s=float(((result.total_steps or result.time_s.size) - w.start) * dt),
                      seat_xy_psd_engine=P_xy, seat_xy_psd_analytic=S_xy,
                      vdv_engine=stats.ride_vdv)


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
