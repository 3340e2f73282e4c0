"""Synthetic accelerometer records made by the linear model (sums of cosines through H(jw))."""

from __future__ import annotations


import numpy as np

from ._errors import RecordError
from ._recfile import ACC_CHANNELS, Record, record_from_array
from ._response import frf
from ._terrain import wheel_input

__all__ = ["synthesize_record"]


# --------------------------------------------------------------------------
# synthetic records
# --------------------------------------------------------------------------

def synthesize_record(model, psd, speed_mps: float, *, duration_s: float = 300.0,
                      fs_hz: float = 200.0, seed: int = 0, track_model: str = "paper",
                      amplitudes: str = "rayleigh", f_max_hz: float | None = None,
                      source: str = "synthetic") -> Record:
    """A record made by the linear model: terrain as a sum of cosines through H(jw).

    At the record's harmonics f_j = j/duration (0 < f_j <= f_max, default 0.45 fs,
    at most 60 Hz) the six accelerometer rows of ``model.R`` respond to the
    factored wheel input (`analytic.wheel_input`, cross-slope draws seeded by
    ``seed`` for the paper model) with complex amplitudes Y_j; the record is
    ``sum_j Re(c_j Y_j sqrt(2 df) e^{j w_j t})``, gravity not included. With
    ``amplitudes="rayleigh"`` c_j is complex Gaussian with E|c|² = 1 (a Gaussian
    record: Welch estimates are chi-square), with "fixed" |c_j| = 1 (random
    phases only; they scatter less). Periodic over ``duration_s``.

    Returns
    -------
    Record, (n_time, 6) m/s², meta with the terrain, speed, seed and model.
    """
    if amplitudes not in ("rayleigh", "fixed"):
        raise RecordError(f"amplitudes = {amplitudes!r}; expected 'rayleigh' or 'fixed'")
    n = int(round(duration_s * fs_hz))
    df = fs_hz / n
    fmax = min(0.45 * fs_hz, 60.0) if f_max_hz is None else f_max_hz
    j = np.arange(1, int(fmax / df) + 1)
    f = j * df
    p = model.params
    inputs = wheel_input(f, psd, speed_mps, wheelbase_m=p.WB, half_track_m=p.T,
                         track_model=track_model, seed=seed)
    rows = np.array([model.output_row(c) for c in ACC_CHANNELS])
    s = 2j * np.pi * f
    # each output's complex acceleration per input factor: rows · H(jw) · L, times s²
    Y = (rows @ frf(model, f) @ inputs.L) * (s**2)[:, None, None]       # (f, o, r)
    rng = np.random.default_rng([seed, 1])  # its own stream, apart from the cross-slope draws
    r = Y.shape[-1]
    if amplitudes == "rayleigh":
        c = (rng.standard_normal((f.size, r)) + 1j * rng.standard_normal((f.size, r))) / np.sqrt(2)
    else:
        c = np.exp(2j * np.pi * rng.random((f.size, r)))
    X = np.zeros((n // 2 + 1, len(ACC_CHANNELS)), dtype=complex)
    X[j] = np.einsum("for,fr->fo", Y, c) * np.sqrt(2 * df) * (n / 2)
    acc = np.fft.irfft(X, n=n, axis=0)
    meta = {"kind": "synthetic linear", "model": f"{model.n}dof", "params": p.name,
            "alpha": psd.alpha, "beta": psd.beta, "speed_mps": speed_mps, "seed": seed,
            "track_model": track_model, "amplitudes": amplitudes, "f_max_hz": fmax}
    return record_from_array(acc, fs_hz=fs_hz, source=source, meta=meta)

