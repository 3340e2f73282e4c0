"""Exposure where the operator sits: the seat–occupant interface beside the floor.

For a model with a seat (``params.seat``): the vertical acceleration PSDs of the
floor under the seat (``acc4_z``, the paper's Eq. 6 accelerometer 4) and of the
seat top (``seat_top_z``, the seat–occupant interface), the seat's travel, their
ISO 2631-1 weighted rms and A(8), and the linear (Gaussian) chance of reaching an
end-stop. Derivations: docs/seat.md, 'Exposure at the interface'.
"""

from __future__ import annotations

import math

import numpy as np

from ._lazy import LazyModule
from ._iso2631 import a8_eq19, a8_eu, a_v, band_rms
from ._models import LinearModel
from ._response import ModalForm, modal_form, output_psd
from ._seat import SeatError
from ._terrain import WheelInput

special = LazyModule("scipy.special")

__all__ = ["seat_psd", "seat_exposure", "gaussian_stop_risk", "SEAT_CHANNELS"]

#: Channels of `seat_psd`: output row, derivative (2 acceleration, 0 displacement).
SEAT_CHANNELS = {"floor_z": ("acc4_z", 2), "interface_z": ("seat_top_z", 2),
                 "travel": ("seat_travel", 0), "travel_rate": ("seat_travel", 1)}


def _require_seat(model: LinearModel) -> None:
    if model.params.seat is None or "seat_top_z" not in model.outputs:
        raise SeatError(f"model: params {model.params.name or 'in code'!r} has no seat "
                           "(seat = 'none'); expected a set with a seat, e.g. "
                           "params.replace(seat='suspension')")


def seat_psd(model: LinearModel, inputs: WheelInput, *, modal: ModalForm | None = None) -> np.ndarray:
    """PSDs of the floor and interface vertical accelerations and of the seat's travel.

    Parameters
    ----------
    model : LinearModel with a seat (``model.params.seat``)
    inputs : WheelInput
    modal : the model's `modal_form`, if at hand

    Returns
    -------
    (n_freq, 4) array, one-sided per Hz, columns `SEAT_CHANNELS`: floor z and interface z
    ((m/s²)²/Hz), travel (m²/Hz), travel rate ((m/s)²/Hz); rms² = ∫ PSD df.
    """
    _require_seat(model)
    src = modal if modal is not None else modal_form(model.M, model.C, model.K, model.CF, model.KF)
    out = []
    for deriv in (2, 0, 1):
        names = [r for r, d in SEAT_CHANNELS.values() if d == deriv]
        out.append(output_psd(src, inputs, np.array([model.output_row(r) for r in names]),
                              derivative=deriv))
    acc, disp, rate = out
    return np.concatenate([acc, disp, rate], axis=-1)


def seat_exposure(model: LinearModel, inputs: WheelInput, *, band_hz=(0.5, 20.0),
                  exposure_h: float = 8.0) -> dict:
    """The floor's and the interface's exposure, the seat's travel and its end-stop risk.

    Vertical: Wk-weighted rms over ``band_hz`` of the floor under the seat and of the
    seat top. Horizontal: Wd-weighted rms of ``seat_x`` and ``seat_y`` (the seat's
    suspension is vertical, so its top moves horizontally with the cab); both
    columns use them. A(8): the EU directive's highest axis (`a8_eu`) and the paper's
    Eq. (19) (`a8_eq19` of the health-factor `a_v`), for ``exposure_h`` hours.

    Travel (the whole input grid, not the band: a seat's travel is set near its
    1.5 Hz resonance and below): rms sigma; the fraction of time the linear travel
    lies beyond a stop, P = Phi(-travel_up/sigma) + Phi(-travel_down/sigma) (Gaussian,
    zero mean: 2 Phi(-t/sigma) for equal travel); the expected crossings of each stop
    per hour by Rice's formula, 3600 nu0 exp(-t²/2 sigma²), nu0 = sigma_v/(2 pi sigma)
    (sigma_v the travel rate's rms). Linear: the stops and friction are absent, so
    these say when the linear model stops holding (docs/seat.md).

    Returns
    -------
    dict of floats: "floor" and "interface" each {"z_rms", "z_weighted" (m/s²),
    "a8_eu", "a8_eq19" (m/s²)}; "x_weighted", "y_weighted" (m/s²); "seat_transmission"
    (interface / floor weighted z, 1); "travel_rms_m", "travel_rate_rms_m_s",
    "stop_fraction" (1), "stop_fraction_up", "stop_fraction_down",
    "stop_crossings_per_h" (up and down together, 1/h); "exposure_h", "band_hz".
    """
    _require_seat(model)
    seat = model.params.seat
    f = inputs.freq_hz
    mf = modal_form(model.M, model.C, model.K, model.CF, model.KF)     # one decomposition
    psd = seat_psd(model, inputs, modal=mf)
    hor = output_psd(mf, inputs, np.array([model.output_row("seat_x"), model.output_row("seat_y")]))
    awx, awy = (float(band_rms(f, hor[:, j], band_hz=band_hz, weighting="Wd")) for j in range(2))
    out: dict = {"band_hz": [float(band_hz[0]), float(band_hz[1])], "exposure_h": float(exposure_h),
                 "x_weighted": awx, "y_weighted": awy}
    for key, j in (("floor", 0), ("interface", 1)):
        awz = float(band_rms(f, psd[:, j], band_hz=band_hz, weighting="Wk"))
        out[key] = {"z_rms": float(band_rms(f, psd[:, j], band_hz=band_hz)), "z_weighted": awz,
                    "a8_eu": float(a8_eu(awx, awy, awz, exposure_h=exposure_h)),
                    "a8_eq19": float(a8_eq19(a_v(awx, awy, awz), exposure_h=exposure_h))}
    out["seat_transmission"] = out["interface"]["z_weighted"] / out["floor"]["z_weighted"]
    sigma = math.sqrt(np.trapezoid(psd[:, 2], f))
    sigma_v = math.sqrt(np.trapezoid(psd[:, 3], f))
    up = float(special.ndtr(-seat.travel_up_m / sigma))
    down = float(special.ndtr(-seat.travel_down_m / sigma))
    _, per_h = gaussian_stop_risk(sigma, sigma_v, seat.travel_up_m, seat.travel_down_m)
    out.update({"travel_rms_m": sigma, "travel_rate_rms_m_s": sigma_v,
                "stop_fraction": up + down, "stop_fraction_up": up, "stop_fraction_down": down,
                "stop_crossings_per_h": per_h})
    return out


def gaussian_stop_risk(sigma_m, sigma_v_m_s, travel_up_m, travel_down_m):
    """End-stop risk of a zero-mean Gaussian travel z with rms ``sigma_m`` (m) and travel
    rate rms ``sigma_v_m_s`` (m/s), free travel ``travel_up_m`` / ``travel_down_m`` (m).

    Returns
    -------
    (fraction, per_hour) : (float, float)
        Fraction of time beyond a stop, Phi(-up/sigma) + Phi(-down/sigma) (1), and the
        expected arrivals at either stop per hour, 3600 sigma_v / (2 pi sigma)
        (exp(-up^2 / 2 sigma^2) + exp(-down^2 / 2 sigma^2)) (Rice; 1/h). Both 0 for
        sigma = 0.
    """
    sz, sv = float(sigma_m), float(sigma_v_m_s)
    up, down = float(travel_up_m), float(travel_down_m)
    if sz == 0.0:
        return 0.0, 0.0
    p = float(special.ndtr(-up / sz) + special.ndtr(-down / sz))
    rate = sv / (2 * math.pi * sz) * (math.exp(-0.5 * (up / sz) ** 2)
                                      + math.exp(-0.5 * (down / sz) ** 2))
    return p, 3600.0 * rate
