"""Seat and cab motions of a record (Eqs. 6, 7, 16) and their ISO 2631-1 exposure.

Sign conventions are the models' (docs/model.md): theta positive nose down, phi
positive lifting the right side. Eq. (6) as printed, (z5 - z6)/B, is minus this
phi; the printed signs of Eq. (7) are those of a frame with x rearward and y to
the right. The relations used here are rigid-body kinematics in the models'
frame, checked against the models' output rows (docs/records.md, 'Kinematics').
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import RecordError
from ._iso2631 import (K_FACTORS, a8_eq19, a8_eu, a_v, band_rms, crest_factor, eu_class, mtvv, vdv,
                       vdv_exposure, weighting)
from ._recfile import ACC_CHANNELS, Geometry, Record
from ._welch import WelchPSD, welch_psd

__all__ = ["MOTIONS", "AXES", "AXIS_WEIGHTING", "AXIS_UNIT", "motion_matrix", "motions",
           "weighted_band_signal", "AxisExposure", "Exposure", "exposure", "compare_exposures"]

#: Motions derived from a record (rows of :func:`motion_matrix`).
MOTIONS = ("x", "y", "z", "pitch", "roll", "z_cg")
#: Axes of the exposure summary: translations at the seat, rotations of the cab.
AXES = ("x", "y", "z", "pitch", "roll")
#: ISO 2631-1 weighting of each axis (Wd horizontal, Wk vertical, We rotational).
AXIS_WEIGHTING = {"x": "Wd", "y": "Wd", "z": "Wk", "pitch": "We", "roll": "We"}
AXIS_UNIT = {"x": "m/s^2", "y": "m/s^2", "z": "m/s^2", "pitch": "rad/s^2", "roll": "rad/s^2",
             "z_cg": "m/s^2"}


# --------------------------------------------------------------------------
# kinematics: Eqs. (6), (7), (16)
# --------------------------------------------------------------------------

def motion_matrix(geometry: Geometry) -> np.ndarray:
    """The linear map from the six channels to `MOTIONS`, (6 motions, 6 channels).

    pitch = (z3 - z5)/L (Eq. 6, nose down positive); roll = (z6 - z5)/B (right side
    up positive: minus Eq. 6's printed (z5 - z6)/B); x = x1 + h pitch and
    y = y2 + h roll at the seat (Eq. 7 by rigid-body kinematics in the models'
    frame); z = z4 (the seat base); z_cg = z4 + lx pitch - ly roll (Eq. 16, whose
    + ly term is written with Eq. 6's roll). Units: m/s² and rad/s².
    """
    g = geometry
    c = {ch: i for i, ch in enumerate(ACC_CHANNELS)}
    M = np.zeros((len(MOTIONS), len(ACC_CHANNELS)))
    pitch = np.zeros(6)
    pitch[c["acc3_z"]], pitch[c["acc5_z"]] = 1 / g.L, -1 / g.L
    roll = np.zeros(6)
    roll[c["acc6_z"]], roll[c["acc5_z"]] = 1 / g.B, -1 / g.B
    M[MOTIONS.index("pitch")] = pitch
    M[MOTIONS.index("roll")] = roll
    M[MOTIONS.index("x"), c["acc1_x"]] = 1.0
    M[MOTIONS.index("x")] += g.seat_height * pitch
    M[MOTIONS.index("y"), c["acc2_y"]] = 1.0
    M[MOTIONS.index("y")] += g.seat_height * roll
    M[MOTIONS.index("z"), c["acc4_z"]] = 1.0
    M[MOTIONS.index("z_cg"), c["acc4_z"]] = 1.0
    M[MOTIONS.index("z_cg")] += g.lx * pitch - g.ly * roll
    return M


def motions(record: Record, geometry: Geometry) -> np.ndarray:
    """Seat and cab motions of a record, (n_time, 6), columns `MOTIONS`, m/s² and rad/s²."""
    return record.acc @ motion_matrix(geometry).T



# --------------------------------------------------------------------------
# exposure
# --------------------------------------------------------------------------

def weighted_band_signal(x, fs_hz: float, weighting_name: str | None, *,
                         band_hz=(0.5, 20.0)) -> np.ndarray:
    """Band-limited, frequency-weighted samples (n_time, ...), units of x.

    The DFT of the mean-removed record is multiplied by the analogue ISO 2631-1
    weighting ``W(j 2 pi f)`` (`analytic.weighting`) and by the band's indicator,
    then transformed back: the weighting is exact on the record's frequency grid,
    at any sample rate, and its mean square equals the band-weighted rms² of the
    record's periodogram (Parseval). The record is treated as periodic; the join of
    its ends adds about one second of transient to minutes of record.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    X = np.fft.rfft(x - x.mean(axis=0), axis=0)
    f = np.fft.rfftfreq(n, 1 / fs_hz)
    gain = ((f >= band_hz[0]) & (f <= band_hz[1])).astype(complex)
    if weighting_name is not None:
        gain *= weighting(weighting_name, f)
    X *= gain.reshape((-1,) + (1,) * (x.ndim - 1))
    return np.fft.irfft(X, n=n, axis=0)


@dataclass(frozen=True)
class AxisExposure:
    """One axis: rms, rms_weighted over the band from the Welch PSD (m/s² or rad/s²);
    vdv (m/s^1.75), mtvv (1 s running rms) and crest_factor of the weighted,
    band-limited signal. An axis without motion in the band (``dead``: a channel
    constant, e.g. a single-axis shaker test) has rms, VDV and MTVV 0 and no crest
    factor (None: peak over rms is 0/0)."""

    rms: float
    rms_weighted: float
    vdv: float
    mtvv: float
    crest_factor: float | None
    weighting: str
    unit: str
    dead: bool = False


@dataclass(frozen=True)
class Exposure:
    """The exposure summary of one record (Table 2 of the paper, plus ISO metrics).

    axes: {axis: AxisExposure} for `AXES`; a_v (Eq. 18, health factors 1.4, 1.4, 1),
    A8_eq19 (Eq. 19), A8_eu (EU 2002/44/EC: highest of 1.4 a_wx, 1.4 a_wy, a_wz),
    m/s²; eu_class from A8_eu; vdv_day (highest of 1.4 VDV_x, 1.4 VDV_y, VDV_z scaled
    to the daily exposure, m/s^1.75) and eu_class_vdv from it; welch the PSDs of all
    `MOTIONS`.
    """

    source: str
    fs_hz: float
    duration_s: float
    band_hz: tuple[float, float]
    exposure_h: float
    geometry: Geometry
    welch: WelchPSD
    axes: dict
    a_v: float
    A8_eq19: float
    A8_eu: float
    eu_class: str
    vdv_day: float
    eu_class_vdv: str
    mean_removed: dict | None = None
    warnings: tuple = ()

    def as_dict(self, *, spectra: bool = False) -> dict:
        """JSON-ready: ``{"axes": {axis: {"rms", "rms_weighted", "vdv", "crest_factor", ..}},
        "a_v", "A8_eq19", "A8_eu", "eu_class", ..}``; ``spectra`` adds the PSDs."""
        out = {
            "file": self.source,
            "axes": {k: {"rms": a.rms, "rms_weighted": a.rms_weighted, "vdv": a.vdv,
                         "crest_factor": a.crest_factor, "mtvv": a.mtvv,
                         "weighting": a.weighting, "unit": a.unit, "dead": a.dead}
                     for k, a in self.axes.items()},
            "a_v": self.a_v, "A8_eq19": self.A8_eq19, "A8_eu": self.A8_eu,
            "eu_class": self.eu_class, "vdv_day": self.vdv_day,
            "eu_class_vdv": self.eu_class_vdv,
            "exposure_h": self.exposure_h, "band_hz": list(self.band_hz),
            "duration_s": self.duration_s, "fs_hz": self.fs_hz,
            "welch": {"resolution_hz": self.welch.resolution_hz, "overlap":
                      self.welch.noverlap / self.welch.nperseg,
                      "n_segments": self.welch.n_segments, "dof": self.welch.dof},
            "geometry": {"B": self.geometry.B, "L": self.geometry.L,
                         "seat_height": self.geometry.seat_height, "lx": self.geometry.lx,
                         "ly": self.geometry.ly, "source": self.geometry.source},
            "mean_removed": self.mean_removed,
            "warnings": list(self.warnings),
        }
        if spectra:
            out["spectra"] = {"freq_hz": self.welch.freq_hz,
                              **{m: self.welch.psd[:, i] for i, m in enumerate(MOTIONS)}}
        return out


def exposure(record: Record, geometry: Geometry, *, band_hz=(0.5, 20.0),
             resolution_hz: float = 0.125, overlap: float = 0.75,
             exposure_h: float = 4.0) -> Exposure:
    """Exposure summary of a record: every axis's rms, weighted rms, VDV, MTVV, crest factor.

    rms and weighted rms over ``band_hz`` integrate the Welch PSD (band_rms, Wd for
    x and y, Wk for z, We for pitch and roll); VDV, MTVV and crest factor come from
    the band-limited weighted time signal (`weighted_band_signal`). Translational
    axes at the seat (Eq. 7, z at the seat base), rotational at the cab (Eq. 6).

    Raises
    ------
    RecordError
        A record too short for the resolution, or a band beyond its Nyquist frequency.
    """
    lo, hi = (float(v) for v in band_hz)
    if not (0 < lo < hi):
        raise RecordError(f"band_hz = {band_hz!r}: expected 0 < low < high (Hz)")
    if not (isinstance(exposure_h, (int, float)) and 0 < exposure_h <= 24):
        raise RecordError(f"exposure_h = {exposure_h!r}: a daily exposure duration T_e must be "
                          "in (0, 24] h")
    if hi > record.fs_hz / 2:
        raise RecordError(f"{record.source}: band up to {hi:g} Hz exceeds the Nyquist frequency "
                          f"{record.fs_hz / 2:g} Hz of a {record.fs_hz:g} Hz record")
    y = motions(record, geometry)
    wp = welch_psd(y, record.fs_hz, resolution_hz=resolution_hz, overlap=overlap,
                   where=record.source)
    if lo < wp.freq_hz[1]:
        raise RecordError(f"band_hz: low edge {lo:g} Hz is below the first Welch bin "
                          f"{wp.freq_hz[1]:g} Hz")
    axes, dead = {}, []
    scale = max(float(np.max(np.abs(y[:, MOTIONS.index(a)] - y[:, MOTIONS.index(a)].mean())))
                for a in AXES)
    if scale == 0.0:
        raise RecordError(f"{record.source}: no axis moves (every channel constant); "
                          "expected a record of motion")
    for ax in AXES:
        j = MOTIONS.index(ax)
        wname = AXIS_WEIGHTING[ax]
        yw = weighted_band_signal(y[:, j], record.fs_hz, wname, band_hz=(lo, hi))
        # no motion in the band: every sample of the band-limited signal is round-off of
        # the mean removal, 1e-12 of the largest axis's peak at most
        if np.max(np.abs(yw)) <= 1e-12 * scale:
            dead.append(ax)
            axes[ax] = AxisExposure(rms=0.0, rms_weighted=0.0, vdv=0.0, mtvv=0.0,
                                    crest_factor=None, weighting=wname, unit=AXIS_UNIT[ax],
                                    dead=True)
            continue
        axes[ax] = AxisExposure(
            rms=float(band_rms(wp.freq_hz, wp.psd[:, j], band_hz=(lo, hi))),
            rms_weighted=float(band_rms(wp.freq_hz, wp.psd[:, j], band_hz=(lo, hi),
                                        weighting=wname)),
            vdv=float(vdv(yw, record.fs_hz)),
            mtvv=float(mtvv(yw, record.fs_hz)) if record.duration_s >= 1.0 else float("nan"),
            crest_factor=float(crest_factor(yw)),
            weighting=wname, unit=AXIS_UNIT[ax])
    awx, awy, awz = (axes[k].rms_weighted for k in ("x", "y", "z"))
    av = float(a_v(awx, awy, awz))
    a8e = float(a8_eu(awx, awy, awz, exposure_h=exposure_h))
    kx, ky, kz = K_FACTORS["health"]
    vmax = max(kx * axes["x"].vdv, ky * axes["y"].vdv, kz * axes["z"].vdv)
    vday = float(vdv_exposure(vmax, record.duration_s, exposure_h))
    return Exposure(
        source=record.source, fs_hz=record.fs_hz, duration_s=record.duration_s,
        band_hz=(lo, hi), exposure_h=float(exposure_h), geometry=geometry, welch=wp,
        axes=axes, a_v=av, A8_eq19=float(a8_eq19(av, exposure_h=exposure_h)), A8_eu=a8e,
        eu_class=eu_class(a8=a8e), vdv_day=vday, eu_class_vdv=eu_class(vdv=vday),
        mean_removed=record.mean_removed,
        warnings=tuple(f"axis {ax} has no motion in {lo:g}-{hi:g} Hz (a constant channel?): "
                       "its rms, VDV and MTVV are 0 and its crest factor undefined (null)"
                       for ax in dead))


def compare_exposures(a: Exposure, b: Exposure) -> dict:
    """Percentage change from a to b, 100 (b - a)/a, per axis and metric and overall.

    Returns
    -------
    {"axes": {axis: {"rms", "rms_weighted", "vdv", "crest_factor"}}, "a_v", "A8_eq19",
    "A8_eu"}, percent (None where a is 0 or either value is undefined: a dead axis's
    crest factor).
    """
    def pct(x, y):
        return None if x is None or y is None or x == 0 else 100.0 * (y - x) / x
    keys = ("rms", "rms_weighted", "vdv", "crest_factor")
    out = {"axes": {ax: {k: pct(getattr(a.axes[ax], k), getattr(b.axes[ax], k)) for k in keys}
                    for ax in AXES}}
    for k in ("a_v", "A8_eq19", "A8_eu"):
        out[k] = pct(getattr(a, k), getattr(b, k))
    return out


