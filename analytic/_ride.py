"""Ride comfort summaries: seat and cab rms accelerations (Table 4's six values).

z is the vertical acceleration at the seat base (Wk-weighted), theta and phi the
pitch and roll accelerations of the sprung mass (cab), We-weighted, as in the
paper's Tables 4-6. rms over a band (default 0.5-20 Hz) from one-sided PSDs.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ._iso2631 import band_rms, weighting
from ._models import LinearModel
from ._response import ModalForm, output_psd
from ._terrain import WheelInput

__all__ = ["RIDE_CHANNELS", "ride_psd", "ride_rms"]

# channel -> (output row name, ISO 2631-1 weighting)
RIDE_CHANNELS = {"z": ("seat_z", "Wk"), "theta": ("theta", "We"), "phi": ("phi", "We")}


def ride_psd(model: LinearModel, inputs: WheelInput, *, modal: ModalForm | None = None) -> np.ndarray:
    """Acceleration PSDs of z (seat), theta, phi: (..., n_freq, 3), (m/s²)²/Hz, (rad/s²)²/Hz."""
    rows = np.array([model.output_row(r) for r, _ in RIDE_CHANNELS.values()])
    return output_psd(modal if modal is not None else model, inputs, rows)


def ride_rms(model: LinearModel, inputs: WheelInput, *, band_hz=(0.5, 20.0),
             modal: ModalForm | None = None) -> dict[str, dict[str, float]]:
    """Unweighted and ISO 2631-1 weighted rms of z, theta, phi.

    Returns
    -------
    {"unweighted": {"z": m/s², "theta": rad/s², "phi": rad/s²}, "weighted": {...}}
    """
    psd = ride_psd(model, inputs, modal=modal)
    f = inputs.freq_hz
    w2 = np.stack([_weight2(w, f.tobytes()) for _, w in RIDE_CHANNELS.values()], axis=-1)
    rms = band_rms(f, np.concatenate([psd, psd * w2], axis=-1), band_hz=band_hz)
    n = len(RIDE_CHANNELS)
    return {"unweighted": {ch: float(rms[j]) for j, ch in enumerate(RIDE_CHANNELS)},
            "weighted": {ch: float(rms[n + j]) for j, ch in enumerate(RIDE_CHANNELS)}}


@lru_cache(maxsize=32)
def _weight2(name: str, freq_bytes: bytes) -> np.ndarray:
    """|W(f)|² on a frequency grid; cached, since sweeps reuse one grid."""
    w2 = np.abs(weighting(name, np.frombuffer(freq_bytes, dtype=float))) ** 2
    w2.setflags(write=False)
    return w2
