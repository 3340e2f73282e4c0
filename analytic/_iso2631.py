"""ISO 2631-1 whole-body vibration: frequency weightings and exposure metrics.

Frequency weightings are the standard's analogue filters (ISO 2631-1:1997
Annex A; parameters as tabulated in ISO 8041): a band-limiting high-pass and
low-pass (2nd-order Butterworth, Q = 1/sqrt 2), an acceleration-velocity
transition and an upward step. They are built once as analogue zeros, poles
and gain (rad/s) and evaluated vectorised; multiply a PSD by ``|W|**2`` for
frequency-domain use (:func:`band_rms`). For time-domain use,
:func:`weighting_sos` gives a bilinear-transform realisation, one section per
stage, each pre-warped at its own corner frequency; its magnitude deviates
from the analogue one by at most 0.125 dB over 0.5-80 Hz at fs = 1000 Hz
(0.52 dB at the lowest accepted rate, 500 Hz). See :func:`sos_deviation_db`.

Time-series metrics (weighted r.m.s., VDV, MTVV, crest factor) take
time-major arrays ``(n_time, ...)`` in m/s^2 sampled at ``fs_hz``. Exposure:
the vector sum ``a_v`` of the reference paper's Eq. (18), the daily exposure
A(8) of its Eq. (19) and of the EU directive 2002/44/EC, VDV scaled to the
daily exposure, and the directive's action and limit values.

Derivations, parameter table, anchor values and measured deviations:
``docs/iso2631.md``.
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

__all__ = [
    "ISOError",
    "WEIGHTINGS",
    "WeightingParameters",
    "WEIGHTING_PARAMETERS",
    "NOMINAL_BAND_HZ",
    "MIN_FS_HZ",
    "K_FACTORS",
    "EU_A8_ACTION",
    "EU_A8_LIMIT",
    "EU_VDV_ACTION",
    "EU_VDV_LIMIT",
    "EU_CLASSES",
    "weighting",
    "weighting_zpk",
    "weighting_sos",
    "sos_deviation_db",
    "weight_signal",
    "band_rms",
    "rms",
    "vdv",
    "mtvv",
    "crest_factor",
    "a_v",
    "a8_eq19",
    "a8_eu",
    "vdv_exposure",
    "eu_class",
]


class ISOError(SkidderError):
    """Bad input to an ISO 2631-1 function; the message names the argument,
    the value received and what was expected."""


@dataclass(frozen=True)
class WeightingParameters:
    """Corner frequencies (Hz) and quality factors of one weighting.

    ``None`` marks an absent term: ``f3 is None`` drops the numerator
    ``1 + s/w3`` of the a-v transition; ``f4 is None`` drops the whole a-v
    transition; ``f5 is None`` drops the upward step. The band-limiting
    filters have Q1 = Q2 = 1/sqrt(2).
    """

    f1: float
    f2: float
    f3: float | None
    f4: float | None
    q4: float | None
    f5: float | None
    q5: float | None
    f6: float | None
    q6: float | None


#: Names of the weightings, in the order of docs/iso2631.md.
WEIGHTINGS = ("Wk", "Wd", "We", "Wc", "Wj", "Wf")

#: ISO 2631-1 Annex A / ISO 8041 Table parameters (Hz). Wf has no f3 term.
WEIGHTING_PARAMETERS = types.MappingProxyType({
    "Wk": WeightingParameters(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": WeightingParameters(0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None),
    "We": WeightingParameters(0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None),
    "Wc": WeightingParameters(0.4, 100.0, 8.0, 8.0, 0.63, None, None, None, None),
    "Wj": WeightingParameters(0.4, 100.0, None, None, None, 3.75, 0.91, 5.32, 0.91),
    "Wf": WeightingParameters(0.08, 0.63, None, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80),
})

#: Frequency range (Hz) in which ISO 2631-1 applies each weighting: 0.5-80 Hz
#: for health/comfort/perception, 0.1-0.5 Hz for motion sickness (Wf).
NOMINAL_BAND_HZ = types.MappingProxyType(
    {name: (0.5, 80.0) for name in WEIGHTINGS[:-1]} | {"Wf": (0.1, 0.5)})

#: Lowest sampling rate (Hz) weighting_sos accepts: there the bilinear
#: realisation deviates at most 0.52 dB (6 %) from the analogue weighting over
#: NOMINAL_BAND_HZ (Wj 0.26 dB, Wf 0.35 dB); docs/iso2631.md has the table.
MIN_FS_HZ = types.MappingProxyType({name: 500.0 for name in WEIGHTINGS[:-1]} | {"Wf": 5.0})

#: Axis multiplying factors (k_x, k_y, k_z) of the paper's Eq. (18).
K_FACTORS = types.MappingProxyType({"health": (1.4, 1.4, 1.0), "comfort": (1.0, 1.0, 1.0)})

#: EU directive 2002/44/EC whole-body daily exposure values.
EU_A8_ACTION = 0.5    # m/s^2, A(8) action value
EU_A8_LIMIT = 1.15    # m/s^2, A(8) limit value
EU_VDV_ACTION = 9.1   # m/s^1.75, VDV action value
EU_VDV_LIMIT = 21.0   # m/s^1.75, VDV limit value
EU_CLASSES = ("below action value", "above action value", "above limit value")

_SQRT2 = math.sqrt(2.0)
_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------

def _choice(value, allowed, arg):
    """Return ``value`` if it is one of ``allowed`` (strings), else raise."""
    if isinstance(value, str) and value in allowed:
        return value
    hint = ""
    if isinstance(value, str):
        folded = {a.lower(): a for a in allowed}
        close = ([folded[value.lower()]] if value.lower() in folded
                 else difflib.get_close_matches(value, allowed, n=1, cutoff=0.5))
        if close:
            hint = f"; did you mean {close[0]!r}?"
    raise ISOError(f"{arg}={value!r} is not known; expected one of "
                   f"{', '.join(map(repr, allowed))}{hint}")


def _positive(value, arg):
    """A finite real number > 0, as float."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ISOError(f"{arg}={value!r}: expected a finite number > 0") from None
    if not math.isfinite(out) or out <= 0.0:
        raise ISOError(f"{arg}={value!r}: expected a finite number > 0")
    return out


def _finite_array(x, arg, *, nonneg=False, min_ndim=0):
    """``x`` as a float array with no NaN/inf (and >= 0 if ``nonneg``)."""
    try:
        out = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ISOError(f"{arg}: expected a real numeric array, got "
                       f"{type(x).__name__}") from None
    if out.ndim < min_ndim or out.size == 0:
        raise ISOError(f"{arg} has shape {out.shape}: expected a non-empty array "
                       f"with at least {min_ndim} dimension(s)")
    bad = ~np.isfinite(out)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ISOError(f"{arg} contains {int(bad.sum())} non-finite value(s) "
                       f"(first {out[first]} at index {first}); expected finite values")
    if nonneg and (out < 0).any():
        first = tuple(int(i) for i in np.argwhere(out < 0)[0])
        raise ISOError(f"{arg} has a negative value {out[first]} at index {first}; "
                       "expected values >= 0")
    return out


def _time_axis(x, axis, arg="x"):
    """Validated samples moved to time-major ``(n_time, ...)``."""
    x = _finite_array(x, arg, min_ndim=1)
    if not isinstance(axis, (int, np.integer)) or not -x.ndim <= axis < x.ndim:
        raise ISOError(f"axis={axis!r}: expected an integer in "
                       f"[{-x.ndim}, {x.ndim - 1}] for {arg} of shape {x.shape}")
    return np.moveaxis(x, axis, 0)


def _scalar_or_array(value):
    value = np.asarray(value)
    return float(value) if value.ndim == 0 else value


# --------------------------------------------------------------------------
# analogue weightings
# --------------------------------------------------------------------------

def _quadratic_roots(f_hz, q):
    """Roots (rad/s) of 1 + s/(q w) + (s/w)^2, w = 2 pi f."""
    w = _TWO_PI * f_hz
    disc = np.sqrt(complex(1.0 / (4.0 * q * q) - 1.0))
    return [w * (-1.0 / (2.0 * q) + disc), w * (-1.0 / (2.0 * q) - disc)]


def _stages(name):
    """Analogue stages as (zeros, poles, gain, prewarp_omega), rad/s.

    Each stage equals its normalised ISO form: high-pass s^2/(s^2 + sqrt2 w1 s
    + w1^2); low-pass 1/(1 + sqrt2 s/w2 + (s/w2)^2); a-v transition
    (1 + s/w3)/(1 + s/(Q4 w4) + (s/w4)^2); upward step
    (1 + s/(Q5 w5) + (s/w5)^2)/(1 + s/(Q6 w6) + (s/w6)^2) (w5/w6)^2, which in
    factored form has gain exactly 1.
    """
    p = WEIGHTING_PARAMETERS[name]
    w1, w2 = _TWO_PI * p.f1, _TWO_PI * p.f2
    stages = [
        ([0.0, 0.0], _quadratic_roots(p.f1, 1 / _SQRT2), 1.0, w1),
        ([], _quadratic_roots(p.f2, 1 / _SQRT2), w2**2, w2),
    ]
    if p.f4 is not None:
        w4 = _TWO_PI * p.f4
        if p.f3 is None:
            stages.append(([], _quadratic_roots(p.f4, p.q4), w4**2, w4))
        else:
            w3 = _TWO_PI * p.f3
            stages.append(([-w3], _quadratic_roots(p.f4, p.q4), w4**2 / w3, w4))
    if p.f5 is not None:
        w56 = _TWO_PI * math.sqrt(p.f5 * p.f6)
        stages.append((_quadratic_roots(p.f5, p.q5), _quadratic_roots(p.f6, p.q6),
                       1.0, w56))
    return stages


@functools.lru_cache(maxsize=None)
def _zpk(name):
    stages = _stages(name)
    z = tuple(complex(v) for st in stages for v in st[0])
    p = tuple(complex(v) for st in stages for v in st[1])
    k = math.prod(st[2] for st in stages)
    return z, p, k


def weighting_zpk(name):
    """Analogue zeros, poles and gain of an ISO 2631-1 weighting.

    Parameters
    ----------
    name : str
        One of :data:`WEIGHTINGS`.

    Returns
    -------
    z, p : ndarray, complex, shapes (n_zeros,), (n_poles,)
        Zeros and poles in rad/s (left half plane).
    k : float
        Gain, so that ``W(s) = k * prod(s - z) / prod(s - p)`` (dimensionless
        weighting factor).
    """
    z, p, k = _zpk(_choice(name, WEIGHTINGS, "name"))
    return np.array(z), np.array(p), k


def _response(name, freq_hz):
    z, p, k = _zpk(name)
    s = (1j * _TWO_PI * freq_hz)[..., None]
    return k * np.prod(s - np.array(z), axis=-1) / np.prod(s - np.array(p), axis=-1)


def weighting(name, freq_hz):
    """Complex analogue frequency response of an ISO 2631-1 weighting.

    Parameters
    ----------
    name : str
        One of :data:`WEIGHTINGS` ("Wk", "Wd", "We", "Wc", "Wj", "Wf").
    freq_hz : array_like, any shape
        Frequencies in Hz (finite).

    Returns
    -------
    ndarray, complex, shape of ``freq_hz``
        ``W(j 2 pi f)``; ``abs()`` is the weighting factor (dimensionless; for
        We, (m/s^2)/(rad/s^2) by convention). Multiply a PSD by ``abs(W)**2``.
    """
    name = _choice(name, WEIGHTINGS, "name")
    return _response(name, _finite_array(freq_hz, "freq_hz"))


# --------------------------------------------------------------------------
# digital realisation
# --------------------------------------------------------------------------

def weighting_sos(name, fs_hz):
    """Digital second-order sections realising an ISO 2631-1 weighting.

    Each analogue stage (high-pass, low-pass, a-v transition, upward step) is
    mapped by the bilinear transform pre-warped at its own corner frequency
    (f1, f2, f4, sqrt(f5 f6)), so each corner is exact; the remaining error is
    the frequency compression ``tan(pi f/fs)`` between corners. Measured
    maximum magnitude deviation from :func:`weighting` over 0.5-80 Hz (Wk, Wd,
    We, Wc; Wj is about half): 0.52 dB at fs = 500 Hz, 0.125 dB at 1000 Hz,
    0.031 dB at 2000 Hz, falling as 1/fs^2; over 0.5-20 Hz it is below
    0.011 dB at 1000 Hz. Wf over 0.1-0.5 Hz: 0.35 dB at 5 Hz, 0.087 dB at
    10 Hz, 0.001 dB at 100 Hz.
    Phase follows the analogue filter to the same order. Check any rate with
    :func:`sos_deviation_db`.

    Parameters
    ----------
    name : str
        One of :data:`WEIGHTINGS`.
    fs_hz : float
        Sampling rate in Hz; at least :data:`MIN_FS_HZ` (500 Hz; 5 Hz for
        Wf). For lower rates weight in the frequency domain (:func:`band_rms`).

    Returns
    -------
    ndarray, shape (n_sections, 6)
        ``scipy.signal`` sos array (one section per stage; 3 or 4 sections).
    """
    name = _choice(name, WEIGHTINGS, "name")
    fs = _positive(fs_hz, "fs_hz")
    if fs < MIN_FS_HZ[name]:
        raise ISOError(f"fs_hz={fs_hz!r} is too low for {name}: expected >= "
                       f"{MIN_FS_HZ[name]:g} Hz (MIN_FS_HZ); weight in the "
                       "frequency domain (band_rms) or resample")
    sections = []
    for z, p, k, w_warp in _stages(name):
        # bilinear with s = c (z-1)/(z+1), c = w/tan(w/2fs): exact at w_warp
        fs_eff = w_warp / (2.0 * math.tan(w_warp / (2.0 * fs)))
        zd, pd, kd = signal.bilinear_zpk(np.array(z, complex), np.array(p, complex),
                                         k, fs_eff)
        sections.append(signal.zpk2sos(zd, pd, kd))
    return np.vstack(sections)


def sos_deviation_db(name, fs_hz, *, band_hz=None, n_freq=2000):
    """Largest magnitude deviation of :func:`weighting_sos` from the analogue.

    Parameters
    ----------
    name : str
        One of :data:`WEIGHTINGS`.
    fs_hz : float
        Sampling rate, Hz (as for :func:`weighting_sos`).
    band_hz : (float, float), optional
        Frequency range in Hz, below Nyquist; default
        :data:`NOMINAL_BAND_HZ` of the weighting.
    n_freq : int
        Number of log-spaced frequencies checked.

    Returns
    -------
    float
        ``max |20 log10(|H_digital| / |W|)|`` over the band, dB.
    """
    sos = weighting_sos(name, fs_hz)
    lo, hi = _band(NOMINAL_BAND_HZ[name] if band_hz is None else band_hz)
    if hi >= fs_hz / 2:
        raise ISOError(f"band_hz={band_hz!r}: expected an upper edge below the "
                       f"Nyquist frequency {fs_hz / 2:g} Hz")
    f = np.geomspace(lo, hi, int(n_freq)) if lo > 0 else np.linspace(lo, hi, int(n_freq))[1:]
    _, h = signal.sosfreqz(sos, worN=f, fs=fs_hz)
    return float(np.max(np.abs(20.0 * np.log10(np.abs(h) / np.abs(_response(name, f))))))


def weight_signal(x, fs_hz, name, *, axis=0):
    """Frequency-weight acceleration samples with the digital weighting.

    Causal filtering with :func:`weighting_sos` from rest (zero initial
    state): the high-pass at f1 (0.4 Hz; 0.08 Hz for Wf) rings for a few
    ``1/f1``, so discard the first seconds or pad the record before metrics.

    Parameters
    ----------
    x : array_like, shape (n_time, ...)
        Samples (e.g. m/s^2 or rad/s^2), time along ``axis``.
    fs_hz : float
        Sampling rate, Hz (>= :data:`MIN_FS_HZ`).
    name : str
        One of :data:`WEIGHTINGS`.
    axis : int
        Time axis of ``x``.

    Returns
    -------
    ndarray, shape of ``x``
        Weighted samples, same units as ``x``.
    """
    x = _time_axis(x, axis)
    sos = weighting_sos(name, fs_hz)
    return np.moveaxis(signal.sosfilt(sos, x, axis=0), 0, axis)


# --------------------------------------------------------------------------
# frequency-domain r.m.s.
# --------------------------------------------------------------------------

def _band(band_hz):
    try:
        lo, hi = (float(v) for v in band_hz)
    except (TypeError, ValueError):
        raise ISOError(f"band_hz={band_hz!r}: expected two numbers (low, high) in Hz") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
        raise ISOError(f"band_hz={band_hz!r}: expected finite 0 <= low < high, Hz")
    return lo, hi


def _interp_rows(freq, values, f):
    """Linear interpolation of ``values`` (n_freq, ...) at scalar ``f``."""
    i = int(np.clip(np.searchsorted(freq, f, side="right") - 1, 0, freq.size - 2))
    t = (f - freq[i]) / (freq[i + 1] - freq[i])
    return values[i] + t * (values[i + 1] - values[i])


def band_rms(freq_hz, psd, *, band_hz=(0.5, 20.0), weighting=None):
    """R.m.s. over a band from a one-sided PSD per Hz, optionally weighted.

    ``rms**2 = integral over band of |W(f)|**2 PSD(f) df`` by the trapezoidal
    rule on the given grid; the PSD is linearly interpolated at the band
    edges, which are always included (never snapped to the grid).

    Parameters
    ----------
    freq_hz : array_like, shape (n_freq,)
        Strictly increasing frequencies, Hz; must cover ``band_hz``.
    psd : array_like, shape (n_freq,) or (n_freq, ...)
        One-sided PSD per Hz, e.g. (m/s^2)^2/Hz; real, finite, >= 0.
    band_hz : (float, float)
        Integration band (low, high), Hz.
    weighting : str or None
        One of :data:`WEIGHTINGS`; ``None`` for the unweighted r.m.s.

    Returns
    -------
    float or ndarray, shape psd.shape[1:]
        R.m.s. in the square root of the PSD's numerator unit (e.g. m/s^2).
    """
    freq = _finite_array(freq_hz, "freq_hz", min_ndim=1)
    if freq.ndim != 1 or freq.size < 2:
        raise ISOError(f"freq_hz has shape {freq.shape}: expected (n_freq,) with n_freq >= 2")
    if np.any(np.diff(freq) <= 0):
        raise ISOError("freq_hz: expected strictly increasing frequencies")
    psd = _finite_array(psd, "psd", nonneg=True, min_ndim=1)
    if psd.shape[0] != freq.size:
        raise ISOError(f"psd has shape {psd.shape}: expected ({freq.size}, ...) to "
                       f"match freq_hz")
    lo, hi = _band(band_hz)
    if lo < freq[0] or hi > freq[-1]:
        raise ISOError(f"band_hz={band_hz!r} is not inside the frequency range "
                       f"[{freq[0]:g}, {freq[-1]:g}] Hz of freq_hz")
    if weighting is not None:
        weighting = _choice(weighting, WEIGHTINGS, "weighting")
    inside = (freq > lo) & (freq < hi)
    f = np.concatenate(([lo], freq[inside], [hi]))
    y = np.concatenate((_interp_rows(freq, psd, lo)[None], psd[inside],
                        _interp_rows(freq, psd, hi)[None]))
    if weighting is not None:
        w2 = np.abs(_response(weighting, f)) ** 2
        y = y * w2.reshape((-1,) + (1,) * (y.ndim - 1))
    return _scalar_or_array(np.sqrt(np.trapezoid(y, f, axis=0)))


# --------------------------------------------------------------------------
# time-series metrics
# --------------------------------------------------------------------------

def rms(x, *, axis=0):
    """Root-mean-square value along the time axis.

    Parameters
    ----------
    x : array_like, shape (n_time, ...)
        Samples (weighted acceleration, m/s^2), time along ``axis``.
    axis : int
        Time axis.

    Returns
    -------
    float or ndarray, shape of ``x`` without ``axis``
        ``sqrt(mean(x**2))``, units of ``x``.
    """
    x = _time_axis(x, axis)
    return _scalar_or_array(np.sqrt(np.mean(x * x, axis=0)))


def vdv(x, fs_hz, *, axis=0):
    """Fourth-power vibration dose value, ``(integral a(t)^4 dt)^(1/4)``.

    The integral is the rectangle sum ``sum(x**4) / fs_hz`` (exact for
    periodic signals over whole periods).

    Parameters
    ----------
    x : array_like, shape (n_time, ...)
        Weighted acceleration, m/s^2, time along ``axis``.
    fs_hz : float
        Sampling rate, Hz.
    axis : int
        Time axis.

    Returns
    -------
    float or ndarray, shape of ``x`` without ``axis``
        VDV in m/s^1.75.
    """
    fs = _positive(fs_hz, "fs_hz")
    x = _time_axis(x, axis)
    return _scalar_or_array((np.sum(x**4, axis=0) / fs) ** 0.25)


def mtvv(x, fs_hz, *, window_s=1.0, axis=0):
    """Maximum transient vibration value: max of the running r.m.s.

    Running r.m.s. with linear integration (ISO 2631-1 running r.m.s.
    method), ``a(t0) = sqrt(1/tau * integral_{t0-tau}^{t0} a^2 dt)``, over
    every complete window of ``n = round(window_s * fs_hz)`` samples.

    Parameters
    ----------
    x : array_like, shape (n_time, ...)
        Weighted acceleration, m/s^2, time along ``axis``; ``n_time >= n``.
    fs_hz : float
        Sampling rate, Hz.
    window_s : float
        Integration time tau, s (ISO 2631-1 recommends 1 s).
    axis : int
        Time axis.

    Returns
    -------
    float or ndarray, shape of ``x`` without ``axis``
        MTVV in m/s^2.
    """
    fs = _positive(fs_hz, "fs_hz")
    tau = _positive(window_s, "window_s")
    x = _time_axis(x, axis)
    n = int(round(tau * fs))
    if n < 1:
        raise ISOError(f"window_s={window_s!r}: expected at least one sample "
                       f"(>= {1 / fs:g} s at fs_hz={fs_hz!r})")
    if x.shape[0] < n:
        raise ISOError(f"x has {x.shape[0]} samples along axis {axis}: expected at "
                       f"least window_s * fs_hz = {n}")
    c = np.cumsum(np.concatenate((np.zeros((1,) + x.shape[1:]), x * x)), axis=0)
    running_ms = np.maximum(c[n:] - c[:-n], 0.0) / n   # clip cumsum round-off
    return _scalar_or_array(np.sqrt(np.max(running_ms, axis=0)))


def crest_factor(x, *, axis=0):
    """Crest factor: peak ``|x|`` divided by the r.m.s. value.

    Parameters
    ----------
    x : array_like, shape (n_time, ...)
        Weighted acceleration, time along ``axis``; non-zero r.m.s.
    axis : int
        Time axis.

    Returns
    -------
    float or ndarray, shape of ``x`` without ``axis``
        Dimensionless (sqrt 2 for a sinusoid).
    """
    x = _time_axis(x, axis)
    r = np.sqrt(np.mean(x * x, axis=0))
    if np.any(r == 0.0):
        raise ISOError("x has zero r.m.s. along the time axis: the crest factor "
                       "is undefined; expected a non-zero signal")
    return _scalar_or_array(np.max(np.abs(x), axis=0) / r)


# --------------------------------------------------------------------------
# exposure
# --------------------------------------------------------------------------

def _rms_triplet(awx, awy, awz):
    return (_finite_array(awx, "awx", nonneg=True), _finite_array(awy, "awy", nonneg=True),
            _finite_array(awz, "awz", nonneg=True))


def _exposure_factor(exposure_h):
    return math.sqrt(_positive(exposure_h, "exposure_h") / 8.0)


def a_v(awx, awy, awz, *, factors="health"):
    """Vibration total value, paper Eq. (18).

    ``a_v = sqrt((kx awx)^2 + (ky awy)^2 + (kz awz)^2)``.

    Parameters
    ----------
    awx, awy, awz : float or array_like (broadcastable)
        Weighted r.m.s. accelerations, m/s^2: Wd fore-aft and lateral, Wk
        vertical (seat, seated posture).
    factors : {"health", "comfort"}
        ``(kx, ky, kz) = (1.4, 1.4, 1)`` for health, ``(1, 1, 1)`` for comfort.

    Returns
    -------
    float or ndarray
        a_v in m/s^2.
    """
    kx, ky, kz = K_FACTORS[_choice(factors, tuple(K_FACTORS), "factors")]
    ax, ay, az = _rms_triplet(awx, awy, awz)
    return _scalar_or_array(np.sqrt((kx * ax) ** 2 + (ky * ay) ** 2 + (kz * az) ** 2))


def a8_eq19(a_v, *, exposure_h=4.0):
    """Daily exposure A(8) from the vector sum, paper Eq. (19).

    ``A(8) = a_v sqrt(T_e / 8 h)``.

    Parameters
    ----------
    a_v : float or array_like
        Vibration total value, m/s^2 (:func:`a_v`).
    exposure_h : float
        Daily exposure duration T_e, hours (> 0).

    Returns
    -------
    float or ndarray
        A(8) in m/s^2.
    """
    av = _finite_array(a_v, "a_v", nonneg=True)
    return _scalar_or_array(av * _exposure_factor(exposure_h))


def a8_eu(awx, awy, awz, *, exposure_h=4.0):
    """Daily exposure A(8) as defined by the EU directive 2002/44/EC.

    ``A(8) = max(1.4 awx, 1.4 awy, awz) sqrt(T_e / 8 h)``: the highest axis,
    not the vector sum of Eq. (19).

    Parameters
    ----------
    awx, awy, awz : float or array_like (broadcastable)
        Weighted r.m.s. accelerations, m/s^2 (Wd, Wd, Wk).
    exposure_h : float
        Daily exposure duration T_e, hours (> 0).

    Returns
    -------
    float or ndarray
        A(8) in m/s^2.
    """
    ax, ay, az = _rms_triplet(awx, awy, awz)
    kx, ky, kz = K_FACTORS["health"]
    worst = np.maximum(np.maximum(kx * ax, ky * ay), kz * az)
    return _scalar_or_array(worst * _exposure_factor(exposure_h))


def vdv_exposure(vdv_measured, measured_s, exposure_h):
    """VDV scaled from a measurement to the daily exposure.

    ``VDV_day = VDV_measured (T_e / T_m)^(1/4)``, assuming the measurement is
    representative of the whole exposure.

    Parameters
    ----------
    vdv_measured : float or array_like
        VDV of the measurement, m/s^1.75 (:func:`vdv`).
    measured_s : float
        Measurement duration T_m, s (> 0).
    exposure_h : float
        Daily exposure duration T_e, hours (> 0).

    Returns
    -------
    float or ndarray
        Daily VDV in m/s^1.75.
    """
    v = _finite_array(vdv_measured, "vdv_measured", nonneg=True)
    tm = _positive(measured_s, "measured_s")
    te = _positive(exposure_h, "exposure_h") * 3600.0
    return _scalar_or_array(v * (te / tm) ** 0.25)


def eu_class(a8=None, vdv=None):
    """Classify a daily exposure against the EU 2002/44/EC values.

    A value is "above" a threshold only if it exceeds it (the directive's
    wording); with both ``a8`` and ``vdv`` the worse class is returned.

    Parameters
    ----------
    a8 : float, optional
        Daily exposure A(8), m/s^2 (action 0.5, limit 1.15).
    vdv : float, optional
        Daily VDV, m/s^1.75 (action 9.1, limit 21).

    Returns
    -------
    str
        One of :data:`EU_CLASSES`.
    """
    if a8 is None and vdv is None:
        raise ISOError("eu_class: got a8=None and vdv=None; expected at least one value")
    rank = 0
    for value, arg, action, limit in ((a8, "a8", EU_A8_ACTION, EU_A8_LIMIT),
                                      (vdv, "vdv", EU_VDV_ACTION, EU_VDV_LIMIT)):
        if value is None:
            continue
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ISOError(f"{arg}={value!r}: expected a finite number >= 0") from None
        if not math.isfinite(v) or v < 0.0:
            raise ISOError(f"{arg}={value!r}: expected a finite number >= 0")
        rank = max(rank, 2 if v > limit else 1 if v > action else 0)
    return EU_CLASSES[rank]
