"""Batched exposure at the seat-occupant interface: many designs of vehicle and seat at once.

The seat's element (docs/seat.md, 'The seat in the vehicle models') is one more
deflection row ``delta = a q``, so the coupled matrices stay linear in its stiffness
and damping as in the vehicle's: a population that varies the axle's k_y, k_z, k_t,
c_z and the seat's stiffness and damping is assembled with one ``einsum`` (as
`RideBatch`), then decomposed, swept and integrated vectorised over designs and
frequencies. One displacement sweep over five output rows (the floor under the seat,
the seat top, the seat surface's x and y, the seat's travel) gives every PSD:
accelerations are ``(2 pi f)^4`` times the displacement PSD and the travel rate
``(2 pi f)^2`` times it, as `output_psd` scales them.

Per design: the Wk-weighted rms of the floor and of the interface, the Wd-weighted
x and y at the seat surface, A(8) (EU) at both, the travel rms and rate rms and,
from them, the linear (Gaussian) fraction of time beyond a stop and Rice's stop
crossings per hour (`gaussian_stop_risk`). The values equal `seat_exposure` of
``model13(params.replace(...))`` on the same input (tests/test_seat_batch.py).
"""

from __future__ import annotations

import math

import numpy as np

from ._lazy import LazyModule
from ._batch import BatchError, _element_groups, _element_matrices, _check_designs
from ._iso2631 import K_FACTORS, band_rms
from ._models import model13
from ._params import FIELDS, Params
from ._response import GRAVITY, modal_form, output_psd
from ._terrain import WheelInput

special = LazyModule("scipy.special")

__all__ = ["SeatBatch", "SEAT_DESIGN_FIELDS", "SEAT_BOUNDS", "SEAT_BATCH_OUTPUTS",
           "stop_risk_arrays"]

#: Design variables of the seat: name in a design vector -> field of `Seat`.
SEAT_DESIGN_FIELDS = {"seat_k": "k_N_m", "seat_c": "c_Ns_m"}

#: Default box for the seat's design variables, SI: stiffness 3-20 kN/m (1.0-2.6 Hz on
#: the shipped 75 kg), damping 0.1-2 kN s/m (damping ratio 0.07-1.4 at 6.7 kN/m, 75 kg).
SEAT_BOUNDS = {"seat_k": (3e3, 2e4), "seat_c": (1e2, 2e3)}

#: Keys of `SeatBatch.evaluate`, each an (n_design,) array.
SEAT_BATCH_OUTPUTS = ("floor_z_weighted", "interface_z_weighted", "x_weighted", "y_weighted",
                      "a8_eu_floor", "a8_eu_interface", "seat_transmission", "travel_rms_m",
                      "travel_rate_rms_m_s", "stop_fraction", "stop_crossings_per_h")

# output rows, in this order: floor under the seat, seat top, seat surface x and y, travel
_ROWS = ("acc4_z", "seat_top_z", "seat_x", "seat_y", "seat_travel")


def stop_risk_arrays(sigma_m, sigma_v_m_s, travel_up_m, travel_down_m):
    """`gaussian_stop_risk` over arrays: (fraction beyond a stop (1), crossings per hour (1/h)).

    sigma_m (m) and sigma_v_m_s (m/s) broadcast; both results are 0 where sigma_m = 0.
    """
    sz = np.asarray(sigma_m, dtype=float)
    sv = np.asarray(sigma_v_m_s, dtype=float)
    zero = sz == 0.0
    s = np.where(zero, 1.0, sz)
    up, down = float(travel_up_m), float(travel_down_m)
    p = special.ndtr(-up / s) + special.ndtr(-down / s)
    rate = sv / (2 * math.pi * s) * (np.exp(-0.5 * (up / s) ** 2) + np.exp(-0.5 * (down / s) ** 2))
    return np.where(zero, 0.0, p), np.where(zero, 0.0, 3600.0 * rate)


class SeatBatch:
    """Exposure at the seat interface and end-stop risk of many designs, vectorised.

    Parameters
    ----------
    params : Params with a seat (``params.seat``); each design overrides ``names``.
    names : sequence of str
        Design variables: fields of `Params` (e.g. ``"ky", "kz", "kt", "cz"``) and the
        seat's ``"seat_k"`` (N/m) and ``"seat_c"`` (N s/m) (`SEAT_DESIGN_FIELDS`).
    inputs : WheelInput
        Four-wheel input on the frequency grid (`design_grid`); the travel's rms is
        integrated over the whole grid, the weighted rms over ``band_hz``
        (as `seat_exposure`).
    band_hz : (float, float), Hz
    exposure_h : float, hours, the daily exposure for A(8)
    chunk : int, designs per vectorised block

    Notes
    -----
    Fields that enter the geometry or masses fall back to one `model13` per design for
    the assembly only (as `RideBatch`).
    """

    def __init__(self, params: Params, names, inputs: WheelInput, *, band_hz=(0.5, 20.0),
                 exposure_h: float = 8.0, chunk: int = 256):
        names = tuple(names)
        if params.seat is None:
            raise BatchError(f"params: {params.name or 'in code'!r} has no seat (seat = 'none'); "
                             "expected a set with a seat, e.g. params.replace(seat='suspension')")
        if not names:
            raise BatchError("names: give at least one design variable")
        for n in names:
            if n not in FIELDS and n not in SEAT_DESIGN_FIELDS:
                raise BatchError(f"names: {n!r} is neither a parameter of Params nor one of "
                                 f"{', '.join(SEAT_DESIGN_FIELDS)}")
        if len(set(names)) != len(names):
            raise BatchError(f"names: {names!r} repeats a variable")
        if not isinstance(inputs, WheelInput):
            raise BatchError(f"inputs: expected a WheelInput, got {type(inputs).__name__}")
        if not (isinstance(chunk, int) and chunk > 0):
            raise BatchError(f"chunk: {chunk!r} must be a positive integer")
        if not (math.isfinite(float(exposure_h)) and float(exposure_h) > 0):
            raise BatchError(f"exposure_h: {exposure_h!r} must be > 0 hours")
        lo, hi = (float(v) for v in band_hz)
        f = inputs.freq_hz
        if not (0 < lo < hi) or lo < f[0] or hi > f[-1]:
            raise BatchError(f"band_hz: {band_hz!r} must lie inside the input grid "
                             f"[{f[0]:g}, {f[-1]:g}] Hz")
        self.params = params
        self.seat = params.seat
        self.names = names
        self.inputs = inputs
        self.band_hz = (lo, hi)
        self.exposure_h = float(exposure_h)
        self.chunk = chunk
        self.model = m = model13(params)
        groups = _element_groups(params, m)
        seat_mask = np.array([e == "seat" for e in m.elements])
        for n, fld in SEAT_DESIGN_FIELDS.items():
            groups[n] = ("k" if fld == "k_N_m" else "c", seat_mask)
        self._linear = all(n in groups for n in names)
        self._groups = [groups.get(n) for n in names]
        self._rows = np.array([m.output_row(r) for r in _ROWS])

    def nominal(self) -> np.ndarray:
        """The base design's values of ``names``, (n_var,)."""
        return np.array([getattr(self.seat, SEAT_DESIGN_FIELDS[n]) if n in SEAT_DESIGN_FIELDS
                         else getattr(self.params, n) for n in self.names])

    def _check(self, X) -> np.ndarray:
        X = _check_designs(X, self.names, {
            n: ({"seat_k": ("pos", "N/m"), "seat_c": ("nonneg", "N*s/m")}[n]
                if n in SEAT_DESIGN_FIELDS else (FIELDS[n]["kind"], FIELDS[n]["unit"]))
            for n in self.names})
        if "seat_k" in self.names and self.seat.kind == "cushion":
            k = X[:, self.names.index("seat_k")]
            stroke = self.seat.travel_up_m + self.seat.travel_down_m
            k_min = self.seat.supported_mass_kg * GRAVITY / stroke
            if np.any(k < k_min):
                raise BatchError(f"X: seat_k = {float(k[k < k_min][0]):g} N/m lets the cushion "
                                 f"sag beyond its stroke {stroke:.4g} m; expected seat_k >= "
                                 f"{k_min:.4g} N/m")
        return X

    def _variant(self, x) -> Params:
        vehicle = {n: v for n, v in zip(self.names, x) if n not in SEAT_DESIGN_FIELDS}
        seat = {SEAT_DESIGN_FIELDS[n]: float(v) for n, v in zip(self.names, x)
                if n in SEAT_DESIGN_FIELDS}
        return self.params.replace(seat=self.seat.replace(**seat) if seat else self.seat, **vehicle)

    def variant(self, x) -> Params:
        """The `Params` (with its seat) of one design x (n_var,)."""
        return self._variant(self._check(x)[0])

    def matrices(self, X):
        """Batched M, C, K (n, q, q), CF, KF (n, q, 4) and output rows (n, 5, q)."""
        X = self._check(X)
        m = self.model
        if self._linear:
            return _element_matrices(m, self._groups, X, self._rows)
        models = [model13(self._variant(x)) for x in X]
        stack = [np.stack([getattr(md, a) for md in models]) for a in ("M", "C", "K", "CF", "KF")]
        rows = np.stack([[md.output_row(r) for r in _ROWS] for md in models])
        return (*stack, rows)

    def psd(self, X) -> np.ndarray:
        """PSDs (n_design, n_freq, 5), one-sided per Hz: floor z, interface z, seat x, seat y
        accelerations ((m/s²)²/Hz) and the travel (m²/Hz); rms² = ∫ PSD df."""
        X = self._check(X)
        out = []
        w4 = (2 * np.pi * self.inputs.freq_hz) ** 4
        for i in range(0, X.shape[0], self.chunk):
            M, C, K, CF, KF, rows = self.matrices(X[i:i + self.chunk])
            disp = output_psd(modal_form(M, C, K, CF, KF), self.inputs, rows, derivative=0)
            disp[..., :4] *= w4[:, None]
            out.append(disp)
        return np.concatenate(out)

    def evaluate(self, X) -> dict:
        """Exposure and stop risk of every design: {key: (n_design,) array}, `SEAT_BATCH_OUTPUTS`.

        m/s² for the weighted rms and A(8) (EU, ``exposure_h``), m and m/s for the travel,
        1 for the fraction of time beyond a stop, 1/h for the stop crossings.
        """
        X = self._check(X)
        f = self.inputs.freq_hz
        psd = self.psd(X)                                  # (n, f, 5)
        w2 = (2 * np.pi * f) ** 2
        psd_f = np.moveaxis(psd, 1, 0)                     # (f, n, 5)
        awz_floor = band_rms(f, psd_f[:, :, 0], band_hz=self.band_hz, weighting="Wk")
        awz_int = band_rms(f, psd_f[:, :, 1], band_hz=self.band_hz, weighting="Wk")
        awx = band_rms(f, psd_f[:, :, 2], band_hz=self.band_hz, weighting="Wd")
        awy = band_rms(f, psd_f[:, :, 3], band_hz=self.band_hz, weighting="Wd")
        sigma = np.sqrt(np.trapezoid(psd[:, :, 4], f, axis=1))
        sigma_v = np.sqrt(np.trapezoid(psd[:, :, 4] * w2, f, axis=1))
        p, per_h = stop_risk_arrays(sigma, sigma_v, self.seat.travel_up_m, self.seat.travel_down_m)
        kx, ky, kz = K_FACTORS["health"]
        scale = math.sqrt(self.exposure_h / 8.0)
        hor = np.maximum(kx * np.atleast_1d(awx), ky * np.atleast_1d(awy))
        a8f = np.maximum(hor, kz * np.atleast_1d(awz_floor)) * scale
        a8i = np.maximum(hor, kz * np.atleast_1d(awz_int)) * scale
        out = {"floor_z_weighted": awz_floor, "interface_z_weighted": awz_int,
               "x_weighted": awx, "y_weighted": awy, "a8_eu_floor": a8f, "a8_eu_interface": a8i,
               "seat_transmission": np.atleast_1d(awz_int) / np.atleast_1d(awz_floor),
               "travel_rms_m": sigma, "travel_rate_rms_m_s": sigma_v,
               "stop_fraction": p, "stop_crossings_per_h": per_h}
        return {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in out.items()}
