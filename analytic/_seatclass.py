"""The standards' seat tests: input spectral classes, shaker histories, SEAT, damping test.

Input spectral classes (EN ISO 7096 earth-moving machinery, as the ISVR HVLab toolbox
implements its 2000 edition; ISO 5007 wheeled tractors) are target PSDs of the
platform's vertical acceleration,

    G(f) = G_max |HP(f)|^2 |LP(f)|^2,   (m/s^2)^2/Hz,

with analogue Butterworth high-pass and low-pass sections (``scipy.signal.butter``,
``analog=True``, evaluated with ``scipy.signal.freqs``), over the class's band. The
ISO 10326-1 SEAT factor is the Wk-weighted r.m.s. on the seat (the seat-occupant
interface) over that on the platform; the damping test is the transmissibility at the
suspension's resonance with a 75 kg inert mass. Shaker histories are periodic
random-phase multisines whose line spectrum is the class PSD (leakage-free and without
estimator scatter when analysed over whole periods). Derivations, the check of every
stated r.m.s. against its PSD and the numbers: ``docs/seat-tests.md``.
"""

from __future__ import annotations

import difflib
import functools
import math
import types
from dataclasses import dataclass

import numpy as np
from ._lazy import LazyModule

signal = LazyModule("scipy.signal")

from ._errors import SkidderError
from ._iso2631 import MIN_FS_HZ, rms, vdv, weight_signal, weighting
from ._seatride import gaussian_stop_risk

__all__ = ["SeatClassError", "InputClass", "INPUT_CLASSES", "PSD_TOLERANCE", "input_class",
           "class_psd", "class_rms", "ShakerHistory", "shaker_check", "shaker_history",
           "SEAT_N_FREQ", "seat_factor", "DampingTest", "damping_test", "TravelUse",
           "travel_use", "seat_lti", "SeatTimeRun", "seat_time_run",
           "class_distance"]


class SeatClassError(SkidderError):
    """Bad input to a seat test: an unknown class, a history the shaker cannot make,
    a bad duration or rate; the message names the argument, the value and the
    expectation."""


#: PSD tolerance of a shaker history about the target, as a fraction of the target's peak.
PSD_TOLERANCE = 0.10

_BAND = (0.89, 11.22)          # Hz, every class but EM6
_BAND_EM6 = (0.89, 17.78)      # Hz


@dataclass(frozen=True)
class InputClass:
    """One input spectral class.

    ``hp_order``/``hp_hz``: Butterworth high-pass poles and corner (Hz); ``lp_order``/
    ``lp_hz``: low-pass; ``g_max``: (m/s^2)^2/Hz, the scale of the product (not the
    PSD's peak, which is lower where the sections overlap); ``stated_rms``: m/s^2, the
    unweighted r.m.s. the class table states; ``band_hz``: the band the r.m.s. and the
    tolerance apply over; ``standard`` and ``machines``: where it comes from.
    """

    name: str
    standard: str
    machines: str
    hp_order: int
    hp_hz: float
    lp_order: int
    lp_hz: float
    g_max: float
    stated_rms: float
    band_hz: tuple[float, float]


def _em(name, machines, hp, fh, lp, fl, g, r, band=_BAND):
    return InputClass(name, "EN ISO 7096:2000 (as ISVR HVLab implements it)", machines,
                      hp, fh, lp, fl, g, r, band)


def _ag(name, machines, fh, fl, g, r):
    return InputClass(name, "ISO 5007", machines, 8, fh, 8, fl, g, r, _BAND)


#: The classes, in the order of docs/seat-tests.md. Machines as the standards group them.
INPUT_CLASSES = types.MappingProxyType({c.name: c for c in (
    _em("EM1", "articulated frame dumpers > 4500 kg", 4, 1.5, 4, 2.5, 2.82, 1.71),
    _em("EM2", "rigid frame dumpers > 4500 kg", 4, 1.5, 4, 3.0, 2.72, 2.05),
    _em("EM3", "scrapers without axle or frame suspension", 4, 1.5, 4, 3.0, 1.93, 1.73),
    _em("EM4", "wheel loaders > 4500 kg", 4, 1.5, 4, 3.0, 0.60, 0.96),
    _em("EM5", "graders", 4, 1.5, 1, 3.5, 1.11, 1.94),
    _em("EM6", "wheel dozers, soil compactors (wheel type)", 2, 6.5, 2, 9.0, 0.79, 1.65,
        _BAND_EM6),
    _em("EM7", "crawler loaders and dozers <= 50000 kg", 8, 3.0, 8, 3.5, 9.25, 2.36),
    _em("EM8", "compact dumpers and loaders <= 4500 kg", 4, 3.0, 2, 3.0, 1.45, 1.05),
    _em("EM9", "backhoe loaders", 4, 3.5, 2, 4.0, 2.10, 1.63),
    _ag("AG1", "tractors up to 3600 kg (class 1)", 3.0, 3.5, 9.25, 2.26),
    _ag("AG2", "tractors 3600-6500 kg (class 2)", 2.1, 2.6, 7.22, 1.94),
    _ag("AG3", "tractors over 6500 kg (class 3)", 1.95, 2.45, 5.85, 1.74),
)})


def input_class(name) -> InputClass:
    """The class named ``name`` ("EM1".."EM9", "AG1".."AG3"; case-insensitive), or the
    `InputClass` itself."""
    if isinstance(name, InputClass):
        return name
    if isinstance(name, str):
        folded = {k.lower(): k for k in INPUT_CLASSES}
        if name.strip().lower() in folded:
            return INPUT_CLASSES[folded[name.strip().lower()]]
        close = difflib.get_close_matches(name.upper(), list(INPUT_CLASSES), n=1, cutoff=0.4)
        hint = f"; did you mean {close[0]!r}?" if close else ""
    else:
        hint = ""
    shown = repr(name)[:40]
    raise SeatClassError(f"class={shown} is not an input spectral class; expected one of "
                         f"{', '.join(INPUT_CLASSES)}{hint}")


@functools.lru_cache(maxsize=None)
def _sections(name):
    c = INPUT_CLASSES[name]
    hp = signal.butter(c.hp_order, 2 * math.pi * c.hp_hz, "highpass", analog=True)
    lp = signal.butter(c.lp_order, 2 * math.pi * c.lp_hz, "lowpass", analog=True)
    return hp, lp


def class_psd(cls, freq_hz) -> np.ndarray:
    """The class's target PSD.

    Parameters
    ----------
    cls : str or InputClass
    freq_hz : array_like, any shape
        Frequencies, Hz (finite, >= 0).

    Returns
    -------
    ndarray, shape of ``freq_hz``
        G(f), (m/s^2)^2/Hz (defined at every frequency; the class applies over its band).
    """
    c = input_class(cls)
    f = np.asarray(freq_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise SeatClassError("freq_hz: expected finite frequencies >= 0 Hz")
    (bh, ah), (bl, al) = _sections(c.name)
    w = 2 * math.pi * f.ravel()
    _, hh = signal.freqs(bh, ah, worN=w)
    _, hl = signal.freqs(bl, al, worN=w)
    return (c.g_max * np.abs(hh) ** 2 * np.abs(hl) ** 2).reshape(f.shape)


#: Frequencies of the band grid the frequency-domain seat tests integrate on (uniform,
#: both band edges included). The integrands vary on scales >= 0.1 Hz (the sharpest
#: class, 8-pole sections 0.5 Hz apart), so the trapezoid's relative error is about
#: (h / 0.1 Hz)^2 / 12 < 1e-4 at h = 10.3 Hz / 4095; tests/test_seat_tests.py bounds it.
SEAT_N_FREQ = 4096


@functools.lru_cache(maxsize=None)
def _grid(name):
    """(f, trapezoid weights, G(f), |Wk(f)|^2) on the class's band grid; read-only."""
    c = INPUT_CLASSES[name]
    f = np.linspace(*c.band_hz, SEAT_N_FREQ)
    wt = np.full(f.size, f[1] - f[0])
    wt[[0, -1]] *= 0.5
    out = (f, wt, class_psd(c, f), np.abs(weighting("Wk", f)) ** 2)
    for a in out:
        a.setflags(write=False)
    return out


def class_rms(cls) -> float:
    """Unweighted r.m.s. of the class PSD over its band, m/s^2 (trapezoid on the band grid)."""
    f, wt, g, _ = _grid(input_class(cls).name)
    return float(math.sqrt(wt @ g))


# --------------------------------------------------------------------------
# shaker histories
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class ShakerHistory:
    """A platform acceleration history for one class.

    ``accel_m_s2`` (n_time,) m/s^2 at ``fs_hz``: ``n_periods`` repeats of one period of
    ``period_s`` (a random-phase multisine with lines every 1/period_s Hz inside the band,
    their powers G(f_k)/period_s). ``seed``: of its phases. The check's results:
    ``psd_max_deviation`` (the largest |Welch - target| over the band's lines, as a
    fraction of the target's peak), ``rms_m_s2`` (of the history) and ``target_rms_m_s2``
    (the class's band r.m.s.).
    """

    cls: str
    fs_hz: float
    period_s: float
    n_periods: int
    seed: int
    accel_m_s2: np.ndarray
    psd_max_deviation: float
    rms_m_s2: float
    target_rms_m_s2: float

    @property
    def duration_s(self) -> float:
        return self.n_periods * self.period_s


def _lines(c, period_s):
    lo, hi = c.band_hz
    k = np.arange(math.ceil(lo * period_s - 1e-9), math.floor(hi * period_s + 1e-9) + 1)
    return k, k / period_s


def shaker_check(cls, *, duration_s, fs_hz=500.0, period_s=20.0):
    """Whether a history of this class can be made and can meet its tolerance; raise if not.

    A periodic multisine of period ``period_s`` reproduces the target exactly at its lines
    (every 1/period_s Hz). It meets the target over the whole band when the target read
    between two lines by linear interpolation stays within :data:`PSD_TOLERANCE` of the
    peak: a period too short for the class's sharpest slope (8-pole sections) fails. The
    rate must carry the band and the ISO 2631-1 Wk digital weighting (``MIN_FS_HZ``), and
    one period must hold a whole number of samples; the duration must be a whole number of
    at least two periods (the first lets the seat settle; the rest is measured).

    Returns
    -------
    (n_periods, n_per_period) : (int, int)
    """
    c = input_class(cls)
    for arg, v in (("duration_s", duration_s), ("fs_hz", fs_hz), ("period_s", period_s)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not math.isfinite(v) or v <= 0:
            raise SeatClassError(f"{arg}={v!r}: expected a finite number > 0")
    if fs_hz < MIN_FS_HZ["Wk"]:
        raise SeatClassError(f"fs_hz={fs_hz!r}: {c.name} needs >= {MIN_FS_HZ['Wk']:g} Hz "
                             "(the ISO 2631-1 Wk digital weighting of the SEAT and VDV)")
    n_per = fs_hz * period_s
    if abs(n_per - round(n_per)) > 1e-6:
        raise SeatClassError(f"period_s={period_s!r}: expected a whole number of samples "
                             f"per period at fs_hz={fs_hz!r} (got {n_per:g})")
    n_per = int(round(n_per))
    n_periods = duration_s / period_s
    if abs(n_periods - round(n_periods)) > 1e-9 or round(n_periods) < 2:
        lo = 2 * period_s
        raise SeatClassError(f"duration_s={duration_s!r}: expected a whole number of at least "
                             f"two {period_s:g} s periods (e.g. {lo:g}, {lo + period_s:g}, ...)")
    k, fk = _lines(c, period_s)
    if k.size < 2:
        raise SeatClassError(f"period_s={period_s!r}: {c.name}'s band {c.band_hz[0]:g}-"
                             f"{c.band_hz[1]:g} Hz holds fewer than two lines at "
                             f"{1 / period_s:g} Hz spacing")
    fine = np.linspace(fk[0], fk[-1], 16 * (k.size - 1) + 1)
    target = class_psd(c, fine)
    peak = target.max()
    worst = np.max(np.abs(np.interp(fine, fk, class_psd(c, fk)) - target)) / peak
    if worst > PSD_TOLERANCE:
        need = period_s * math.sqrt(worst / PSD_TOLERANCE)   # interpolation error ~ 1/T^2
        raise SeatClassError(
            f"period_s={period_s!r}: lines every {1 / period_s:g} Hz cannot follow {c.name}'s "
            f"spectrum within ±{PSD_TOLERANCE:.0%} of its peak (they miss by {worst:.0%}); "
            f"expected a period of at least about {math.ceil(need):d} s")
    return int(round(n_periods)), n_per


def shaker_history(cls, *, duration_s, fs_hz=500.0, period_s=20.0, seed=0) -> ShakerHistory:
    """A seeded platform acceleration history that meets the class's target.

    One period: ``x(t) = sum_k sqrt(2 G(f_k) df) cos(2 pi f_k t + phi_k)``, f_k = k df in
    the band, df = 1/period_s, phi_k uniform on [0, 2 pi) from
    ``numpy.random.default_rng([seed, i])``, i the class's place in :data:`INPUT_CLASSES`;
    built with an inverse real FFT, then repeated.
    It is checked after synthesis: Welch (``scipy.signal.welch``, boxcar window, one period
    per segment, no overlap, so leakage-free) against the target at the lines, within
    :data:`PSD_TOLERANCE` of the peak.

    Parameters
    ----------
    cls : str or InputClass
    duration_s : float
        s, a whole number (>= 2) of periods (:func:`shaker_check`).
    fs_hz : float
        Sampling rate, Hz (>= 500).
    period_s : float
        Period of the multisine, s (its line spacing is 1/period_s Hz).
    seed : int
        Seed of the phases (>= 0; each class draws its own stream from it).

    Returns
    -------
    ShakerHistory
    """
    c = input_class(cls)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SeatClassError(f"seed={seed!r}: expected an integer >= 0")
    n_periods, n = shaker_check(c, duration_s=duration_s, fs_hz=fs_hz, period_s=period_s)
    k, fk = _lines(c, period_s)
    df = 1.0 / period_s
    amp = np.sqrt(2.0 * class_psd(c, fk) * df)                       # m/s^2 per line
    # the class's place in INPUT_CLASSES joins the seed: one seed gives every class its
    # own phases, and a class the same history whether it is run alone or with the rest
    stream = [int(seed), list(INPUT_CLASSES).index(c.name)]
    phase = np.random.default_rng(stream).uniform(0.0, 2 * math.pi, k.size)
    spec = np.zeros(n // 2 + 1, complex)
    spec[k] = 0.5 * n * amp * np.exp(1j * phase)                      # irfft's scaling
    one = np.fft.irfft(spec, n)
    x = np.tile(one, n_periods)
    fw, pw = signal.welch(x, fs=fs_hz, window="boxcar", nperseg=n, noverlap=0, detrend=False)
    target = class_psd(c, fw[k])
    dev = float(np.max(np.abs(pw[k] - target)) / class_psd(c, np.linspace(*c.band_hz, 4001)).max())
    if dev > PSD_TOLERANCE:      # cannot happen for a multisine that passed shaker_check
        raise SeatClassError(f"class={c.name}: the history's Welch PSD misses the target by "
                             f"{dev:.0%} of its peak; expected <= {PSD_TOLERANCE:.0%}")
    return ShakerHistory(c.name, float(fs_hz), float(period_s), n_periods, int(seed), x, dev,
                         float(np.sqrt(np.mean(x * x))), class_rms(c))


# --------------------------------------------------------------------------
# frequency-domain seat tests (linear, exact)
# --------------------------------------------------------------------------

def _transmissibility(seat, f):
    from ._seat import seat_transmissibility
    return seat_transmissibility(seat, f)


def seat_factor(seat, cls) -> float:
    """ISO 10326-1 SEAT of a seat on a class, linear, in the frequency domain.

    ``SEAT^2 = int |T|^2 |Wk|^2 G df / int |Wk|^2 G df`` over the class's band, T the
    seat's interface/platform acceleration transmissibility (``seat_transmissibility``,
    stops and friction off), Wk the ISO 2631-1 weighting (``weighting("Wk")``), G the class
    PSD; trapezoid on :data:`SEAT_N_FREQ` frequencies.

    Returns
    -------
    float
        SEAT, dimensionless (< 1: the seat isolates).
    """
    f, wt, g, w2 = _grid(input_class(cls).name)
    t2 = np.abs(_transmissibility(seat, f)) ** 2
    base = wt * (g * w2)
    return float(math.sqrt((base @ t2) / base.sum()))


@dataclass(frozen=True)
class DampingTest:
    """The damping test: ``freq_hz`` the suspension's resonance (Hz) with the inert mass,
    ``transmissibility`` |T| there (dimensionless), ``inert_mass_kg``."""

    freq_hz: float
    transmissibility: float
    inert_mass_kg: float


def damping_test(seat, *, inert_mass_kg=75.0, band_hz=(0.3, 20.0)) -> DampingTest:
    """Transmissibility at the suspension's resonance with a rigid inert mass (ISO 10326-1
    damping test; 75 kg in ISO 7096 and ISO 5007).

    The resonance is the largest |T| over ``band_hz`` (Hz): found on a log grid of 2000
    frequencies, refined by a bounded scalar search between the neighbours.
    """
    from scipy.optimize import minimize_scalar
    loaded = seat.with_inert_mass(inert_mass_kg)
    f = np.geomspace(*band_hz, 2000)
    mag = np.abs(_transmissibility(loaded, f))
    i = int(np.argmax(mag))
    lo, hi = f[max(i - 1, 0)], f[min(i + 1, f.size - 1)]
    res = minimize_scalar(lambda x: -abs(_transmissibility(loaded, np.array([x]))[0]),
                          bounds=(lo, hi), method="bounded", options={"xatol": 1e-7})
    fr, tr = (float(res.x), float(-res.fun)) if -res.fun >= mag[i] else (float(f[i]), float(mag[i]))
    return DampingTest(fr, tr, float(inert_mass_kg))


@dataclass(frozen=True)
class TravelUse:
    """The seat's relative travel on a class, linear and Gaussian.

    ``rms_m``: r.m.s. of the seat's displacement relative to the platform, m;
    ``rms_velocity_m_s``: of its velocity, m/s; ``stop_probability``: fraction of time
    beyond the free travel, P(z > up) + P(z < -down) for a zero-mean Gaussian z;
    ``stop_rate_per_h``: expected arrivals at a stop per hour (Rice: each stop's level
    a is up-crossed nu = sigma_v / (2 pi sigma_z) exp(-a^2 / 2 sigma_z^2) times a second).
    """

    rms_m: float
    rms_velocity_m_s: float
    stop_probability: float
    stop_rate_per_h: float


def travel_use(seat, cls) -> TravelUse:
    """Travel use of a seat on a class from ``seat_travel_response`` (linear, stops off)."""
    from ._seat import seat_travel_response
    f, wt, g, _ = _grid(input_class(cls).name)
    r2 = np.abs(seat_travel_response(seat, f)) ** 2 * g
    sz = math.sqrt(wt @ r2)
    sv = math.sqrt(wt @ (r2 * (2 * math.pi * f) ** 2))
    p, rate = gaussian_stop_risk(sz, sv, seat.travel_up_m, seat.travel_down_m)
    return TravelUse(sz, sv, p, rate)


# --------------------------------------------------------------------------
# time-domain seat run (linear)
# --------------------------------------------------------------------------

def seat_lti(seat):
    """The seat's linear transfer functions as ``scipy.signal.ZerosPolesGain`` (analogue).

    Returns ``(accel, travel)``: interface/platform acceleration (dimensionless) and travel
    (seat top minus platform, m, + up) per platform acceleration (m/(m/s^2)), the same
    model as ``seat_transmissibility`` and ``seat_travel_response``, in the time domain.
    Coordinates relative to the platform: y1 the seat top (mass_kg + the occupant's rigid
    share, on k_N_m and c_Ns_m), y2 the occupant's moving mass (``occupant_elements``; absent
    for a rigid occupant) on its own spring and damper; input the platform acceleration a:
    ``M (y'' + a 1) = -C y' - K y``, so ``Y = -Z(s)^-1 M 1 A`` with ``Z = M s^2 + C s + K``
    (polynomials in s, no state-space round trip); interface acceleration ``s^2 Y1 + A``.
    """
    from ._seat import occupant_elements
    m1, m2, k2, c2 = occupant_elements(seat)
    k, c = float(seat.k_N_m), float(seat.c_Ns_m)
    ms = float(seat.mass_kg) + m1
    P = np.polynomial.polynomial                      # coefficients, lowest power first
    if m2 == 0.0:
        den = np.array([k, c, ms])                    # Z(s) = M s^2 + C s + K, one DOF
        y1 = -np.array([ms])                          # Y1 / A = -M / Z
    else:
        z11, z22, z12 = np.array([k + k2, c + c2, ms]), np.array([k2, c2, m2]), \
            np.array([-k2, -c2])
        den = P.polysub(P.polymul(z11, z22), P.polymul(z12, z12))       # det Z
        y1 = -P.polysub(z22 * ms, z12 * m2)           # first row of adj(Z) M 1, negated
    acc = P.polyadd(P.polymul([0.0, 0.0, 1.0], y1), den)   # s^2 Y1 + A over A
    # the interface acceleration falls off at high frequency: its top coefficient cancels
    # exactly in the algebra, leaving round-off that would read as a zero near infinity
    acc[np.abs(acc) <= 1e-12 * np.abs(acc).max()] = 0.0
    acc = np.trim_zeros(acc, "b")
    to_zpk = lambda num: signal.TransferFunction(num[::-1], den[::-1]).to_zpk()   # noqa: E731
    return to_zpk(acc), to_zpk(y1)


@dataclass(frozen=True)
class SeatTimeRun:
    """The seat run linearly on a shaker history (the first period discarded).

    ``seat_factor``: Wk-weighted r.m.s. seat / platform; ``vdv_ratio``: Wk-weighted VDV
    seat / platform (over the measured periods); ``seat_factor_lines``: the frequency-domain
    SEAT summed over the history's own lines (what the time run must reproduce up to the
    digital filters); ``travel_rms_m``, ``travel_peak_up_m``, ``travel_peak_down_m``: the
    relative displacement's r.m.s. and largest excursions each way, m (linear: stops off);
    ``measured_s``: s.
    """

    seat_factor: float
    vdv_ratio: float
    seat_factor_lines: float
    travel_rms_m: float
    travel_peak_up_m: float
    travel_peak_down_m: float
    measured_s: float


def _digital(zpk, fs_hz, prewarp_hz):
    fs_eff = math.pi * prewarp_hz / math.tan(math.pi * prewarp_hz / fs_hz)
    zd, pd, kd = signal.bilinear_zpk(zpk.zeros, zpk.poles, zpk.gain, fs_eff)
    return signal.zpk2sos(zd, pd, kd)


def seat_time_run(seat, history: ShakerHistory) -> SeatTimeRun:
    """Run the seat linearly on a history: its transfer functions (:func:`seat_lti`)
    discretised by the bilinear transform pre-warped at the seat's natural frequency
    (``seat_natural_frequency``) and
    applied with ``scipy.signal.sosfilt``; Wk by ``weight_signal``; the first period
    (settling from rest) discarded."""
    from ._seat import seat_natural_frequency
    acc, trav = seat_lti(seat)
    # pre-warped where the response peaks; elsewhere in the band the bilinear map's
    # frequency error is at most (pi f / fs)^2 / 3 = 1.6e-3 at 11.22 Hz and 500 Hz
    fn = seat_natural_frequency(seat)
    fs = history.fs_hz
    x = history.accel_m_s2
    a_seat = signal.sosfilt(_digital(acc, fs, fn), x)
    z = signal.sosfilt(_digital(trav, fs, fn), x)
    n0 = int(round(history.period_s * fs))
    wp = weight_signal(x, fs, "Wk")[n0:]
    ws = weight_signal(a_seat, fs, "Wk")[n0:]
    zm = z[n0:]
    k, fk = _lines(input_class(history.cls), history.period_s)
    base = class_psd(history.cls, fk) * np.abs(weighting("Wk", fk)) ** 2
    t2 = np.abs(_transmissibility(seat, fk)) ** 2
    return SeatTimeRun(float(rms(ws) / rms(wp)), float(vdv(ws, fs) / vdv(wp, fs)),
                       float(math.sqrt((base @ t2) / base.sum())),
                       float(np.sqrt(np.mean(zm * zm))), float(max(zm.max(), 0.0)),
                       float(max(-zm.min(), 0.0)), (history.n_periods - 1) * history.period_s)


# --------------------------------------------------------------------------
# which class a spectrum resembles
# --------------------------------------------------------------------------

def class_distance(freq_hz, psd, cls) -> dict:
    """How far a vertical acceleration PSD is from a class, over the class's band.

    ``shape``: the total-variation distance of the two PSDs normalised to unit area over
    the band, ``0.5 int |p - q| df`` (0: the same shape, 1: no overlap); ``rms_ratio``:
    the PSD's band r.m.s. / the class's (the level). The PSD is linearly interpolated onto
    the class's band grid.

    Parameters
    ----------
    freq_hz : array_like, shape (n_freq,)
        Increasing frequencies, Hz, covering the class's band.
    psd : array_like, shape (n_freq,)
        One-sided PSD, (m/s^2)^2/Hz.
    cls : str or InputClass

    Returns
    -------
    {"shape": float (1), "rms_ratio": float (1)}
    """
    c = input_class(cls)
    fr = np.asarray(freq_hz, float)
    ps = np.asarray(psd, float)
    if fr.ndim != 1 or ps.shape != fr.shape or fr.size < 2 or np.any(np.diff(fr) <= 0):
        raise SeatClassError("freq_hz, psd: expected equal 1-D shapes with increasing "
                             "frequencies")
    if fr[0] > c.band_hz[0] or fr[-1] < c.band_hz[1]:
        raise SeatClassError(f"freq_hz covers {fr[0]:g}-{fr[-1]:g} Hz; expected the class "
                             f"band {c.band_hz[0]:g}-{c.band_hz[1]:g} Hz")
    f, wt, g, _ = _grid(c.name)
    p = np.interp(f, fr, ps)
    ap, ag = wt @ p, wt @ g
    if ap <= 0:
        raise SeatClassError("psd: expected some power in the class band")
    return {"shape": float(0.5 * (wt @ np.abs(p / ap - g / ag))),
            "rms_ratio": float(math.sqrt(ap / ag))}
