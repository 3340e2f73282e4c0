"""What a seat did in a time run with end-stops and friction: `SeatStats` from its series.

The engine's seat (skidder.bridge.engine, docs/seat.md 'In the engine') reports per run: the
travel used, the end-stop impacts, the time in friction stick, and the ISO 2631-1 exposure at
the seat-occupant interface beside the floor's; and the linear model's verdict (it holds
while the stops are not reached and friction is small against the spring force). Arrays
in, a frozen record out; numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ._iso2631 import a8_eu, crest_factor, mtvv, rms, vdv, weight_signal
from ._seat import Seat

__all__ = ["SeatStats", "seat_stats", "LINEAR_STOP_FRACTION", "LINEAR_FRICTION_RATIO"]

#: the linear seat "holds" while the seat is on a stop less than this fraction of the time
LINEAR_STOP_FRACTION = 0.01
#: ... and its friction is below this fraction of the spring's r.m.s. force k sigma_travel
LINEAR_FRICTION_RATIO = 0.1
PERCENTILES = (50.0, 95.0, 99.0)


@dataclass(frozen=True)
class SeatStats:
    """The seat over a run's analysed window.

    travel_peak_up_m, travel_peak_down_m : largest travel above / below the static
        position, m (both >= 0)
    travel_up_pct_m, travel_down_pct_m : (3,) 50th, 95th, 99th percentiles of the travel
        (up) and of minus the travel (down), m
    travel_rms_m : r.m.s. of the travel about the static position, m
    impacts : entries into an end-stop (the travel crossing +travel_up_m or
        -travel_down_m from inside), top and bottom together
    impacts_top, impacts_bottom : the same, each stop
    impacts_per_h : impacts / the analysed hours
    impact_peak_acc_m_s2 : the largest |seat-top acceleration| (unweighted, gravity
        removed) while on a stop, over all impacts, m/s² (0 without impacts)
    stop_fraction : fraction of the time beyond the free travel (on a stop)
    stick_fraction : fraction of the time with |travel rate| < stick_threshold_m_s
    stick_threshold_m_s : m/s (0: the seat has no friction)
    friction_ratio : friction_N / (k_N_m travel_rms_m): friction against the spring's
        r.m.s. force
    linear_holds : stop_fraction < LINEAR_STOP_FRACTION and friction_ratio <
        LINEAR_FRICTION_RATIO
    interface, floor : {"rms", "vdv", "mtvv", "crest", "a8"}: Wk-weighted r.m.s. m/s²,
        VDV m/s^1.75, MTVV (1 s) m/s², crest factor, A(8) (EU form: the largest of
        1.4 a_wx, 1.4 a_wy, a_wz over exposure_h; the horizontal axes, when given, are the
        seat surface's, Wd-weighted, for both)
    duration_s : analysed seconds
    """

    travel_peak_up_m: float
    travel_peak_down_m: float
    travel_up_pct_m: tuple
    travel_down_pct_m: tuple
    travel_rms_m: float
    impacts: int
    impacts_top: int
    impacts_bottom: int
    impacts_per_h: float
    impact_peak_acc_m_s2: float
    stop_fraction: float
    stick_fraction: float
    stick_threshold_m_s: float
    friction_ratio: float
    linear_holds: bool
    interface: dict
    floor: dict
    duration_s: float

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["travel_up_pct_m"] = list(self.travel_up_pct_m)
        out["travel_down_pct_m"] = list(self.travel_down_pct_m)
        out["percentiles"] = list(PERCENTILES)
        return out

    @property
    def verdict(self) -> str:
        """One line: whether the linear seat holds, and by how much."""
        why = (f"on a stop {100 * self.stop_fraction:.2g} % of the time (limit "
               f"{100 * LINEAR_STOP_FRACTION:g} %), {self.impacts_per_h:.3g} impacts/h; friction "
               f"{self.friction_ratio:.2g} of the spring's r.m.s. force (limit {LINEAR_FRICTION_RATIO:g})")
        return ("linear seat holds: " if self.linear_holds else "linear seat does not hold: ") + why


def _entries(beyond: np.ndarray) -> np.ndarray:
    """Indices where a boolean series turns True (an entry), the first sample counted if True."""
    b = beyond.astype(np.int8)
    return np.flatnonzero(np.diff(b, prepend=0) == 1)


def seat_stats(seat: Seat, travel_m, travel_rate_m_s, seat_acc_m_s2, floor_acc_m_s2, fs_hz, *,
               settle: int = 0, stick_threshold_m_s: float, exposure_h: float = 8.0,
               seat_x_m_s2=None, seat_y_m_s2=None) -> SeatStats:
    """The seat's statistics over a run.

    Parameters
    ----------
    seat : analytic.Seat (its free travel, stiffness and friction)
    travel_m, travel_rate_m_s : (n,) seat top minus seat base, m, and its rate, m/s
    seat_acc_m_s2, floor_acc_m_s2 : (n,) vertical accelerations of the seat top (the
        interface) and of the floor under the seat, gravity removed, m/s²
    fs_hz : sampling rate, Hz (>= 500 for the digital Wk, analytic.MIN_FS_HZ)
    settle : leading samples weighted (the filters settle from rest) but not measured
    stick_threshold_m_s : m/s (the engine's `stick_threshold_mps`)
    exposure_h : T_e of A(8), h
    seat_x_m_s2, seat_y_m_s2 : (n,) horizontal seat-surface accelerations for A(8) (Wd),
        or None (the vertical axis alone)

    Returns
    -------
    SeatStats
    """
    z = np.asarray(travel_m, float)[settle:]
    v = np.asarray(travel_rate_m_s, float)[settle:]
    a = np.asarray(seat_acc_m_s2, float)
    n = z.size
    T = n / fs_hz
    up, down = seat.travel_up_m, seat.travel_down_m
    top, bot = z > up, z < -down
    on = top | bot
    e_top, e_bot = _entries(top), _entries(bot)
    peak = float(np.max(np.abs(a[settle:][on]))) if on.any() else 0.0
    sigma = float(np.sqrt(np.mean(z * z)))
    fr = seat.friction_N / (seat.k_N_m * sigma) if sigma > 0 else math.inf
    awx = awy = 0.0
    if seat_x_m_s2 is not None:
        awx = float(rms(weight_signal(np.asarray(seat_x_m_s2, float), fs_hz, "Wd")[settle:]))
        awy = float(rms(weight_signal(np.asarray(seat_y_m_s2, float), fs_hz, "Wd")[settle:]))
    def expo(x):
        w = weight_signal(np.asarray(x, float), fs_hz, "Wk")[settle:]
        az = float(rms(w))
        return {"rms": az, "vdv": float(vdv(w, fs_hz)), "mtvv": float(mtvv(w, fs_hz)),
                "crest": float(crest_factor(w)),
                "a8": float(a8_eu(awx, awy, az, exposure_h=exposure_h))}
    stop_fraction = float(np.mean(on))
    stick = float(np.mean(np.abs(v) < stick_threshold_m_s)) if stick_threshold_m_s > 0 else 0.0
    return SeatStats(
        travel_peak_up_m=float(max(z.max(), 0.0)), travel_peak_down_m=float(max(-z.min(), 0.0)),
        travel_up_pct_m=tuple(float(x) for x in np.percentile(z, PERCENTILES)),
        travel_down_pct_m=tuple(float(x) for x in np.percentile(-z, PERCENTILES)),
        travel_rms_m=sigma, impacts=int(e_top.size + e_bot.size), impacts_top=int(e_top.size),
        impacts_bottom=int(e_bot.size), impacts_per_h=float((e_top.size + e_bot.size) / (T / 3600)),
        impact_peak_acc_m_s2=peak, stop_fraction=stop_fraction, stick_fraction=stick,
        stick_threshold_m_s=float(stick_threshold_m_s), friction_ratio=float(fr),
        linear_holds=bool(stop_fraction < LINEAR_STOP_FRACTION and fr < LINEAR_FRICTION_RATIO),
        interface=expo(seat_acc_m_s2), floor=expo(floor_acc_m_s2), duration_s=float(T))
