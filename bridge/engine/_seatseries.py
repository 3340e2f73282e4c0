"""The seat's series over a whole rollout, kept beside the record, and its `SeatStats`.

A model with a seat (`_seat`) has the sensors ``seat_travel``, ``seat_travel_rate`` and
``seat_top_acc``; each chunk's travel, rate, interface and floor vertical accelerations
and the seat surface's horizontal ones (gravity removed from each site's exact frame, as
the record's) are written into run-long arrays, 48 bytes a step (300 s at 1 ms: 14 MB; an
hour: 173 MB). The lead-in is kept as the ISO weightings' settling and not measured.
"""

from __future__ import annotations

import numpy as np

from skidder import analytic

from ._seat import stick_threshold_mps

__all__: list[str] = []


class _SeatSeries:
    """Run-long seat series of a model with a seat (``active`` False without one)."""

    def __init__(self, em, kin: dict, g_up: float, nstep: int):
        self.active = em.params.seat is not None and "seat_travel" in em.sensors
        if not self.active:
            return
        S = em.sensors
        wz = lambda site, k: kin[f"worldz_site_{site}"][0] + k
        self.cols = np.array([S["seat_travel"][0], S["seat_travel_rate"][0], S["seat_top_acc"][0] + 2,
                              S["acc4_z"][0], S["seat_x"][0], S["seat_y"][0]], dtype=np.intp)
        self.gcols = np.array([wz("seat_top", 2), wz("acc_under_seat", 2), wz("seat", 0),
                               wz("seat", 1)], dtype=np.intp)
        self.g = float(g_up)
        self.x = np.empty((nstep, 6))
        self.seat = em.params.seat

    def push(self, i0: int, sens: np.ndarray) -> None:
        if not self.active:
            return
        x = self.x[i0:i0 + sens.shape[0]]
        x[:] = sens[:, self.cols]
        x[:, 2:] -= self.g * sens[:, self.gcols]

    def stats(self, n0: int, fs_hz: float, *, exposure_h: float = 8.0):
        """`analytic.SeatStats` over the analysed window (samples from n0 on), or None."""
        if not self.active:
            return None
        x = self.x
        return analytic.seat_stats(self.seat, x[:, 0], x[:, 1], x[:, 2], x[:, 3], fs_hz,
                                   settle=n0, stick_threshold_m_s=stick_threshold_mps(self.seat),
                                   exposure_h=exposure_h, seat_x_m_s2=x[:, 4], seat_y_m_s2=x[:, 5])
