"""The campaign's columns at the seat-occupant interface (issue 28, item 4), linear side.

A run whose scenario's parameters carry a seat gets the linear model's exposure where
the operator sits (`analytic.seat_exposure`): the interface's Wk-weighted z, the seat
surface's Wd-weighted x and y, the interface's A(8) (EU, `A8_EXPOSURE_H` hours), the
travel rms, the Gaussian fraction of time beyond a stop and Rice's stop crossings per
hour. A run without a seat, and every row of a table written before these columns
existed, has None there (`SEAT_COLUMNS` are optional when a table is read).

The seat reaches a run through `scenario_params` (the hook): today ``Scenario.params``
rebuilds the vehicle from its numbers and carries no seat, so the columns are None for
every engine campaign until the scenario carries one (`seat` attribute or a seated
``params``); the engine's own seat columns (impacts per hour measured) come with the
engine seat. docs/campaigns.md, 'The seat'.
"""

from __future__ import annotations

import numpy as np

from skidder import analytic

__all__ = ["SEAT_COLUMNS", "seat_columns", "scenario_params", "SEAT_FREQ_HZ"]

#: The grid of the linear seat columns, Hz: `skidder response`'s (0.1-30 Hz at 0.01 Hz);
#: the travel's variance is integrated over all of it, the weighted rms over the band.
SEAT_FREQ_HZ = (0.1, 30.0, 0.01)
A8_EXPOSURE_H = 8.0
BAND_HZ = (0.5, 20.0)

#: Columns every result row has (None without a seat), in order.
SEAT_COLUMNS = ("seat_name", "wrms_seat_analytic_z", "wrms_seat_analytic_x",
                "wrms_seat_analytic_y", "a8_seat_analytic", "seat_travel_rms_analytic_m",
                "seat_stop_fraction_analytic", "seat_stop_crossings_per_h_analytic")


def scenario_params(scenario) -> analytic.Params:
    """The hook: the scenario's `Params` with its seat, where it has one.

    ``scenario.params`` if it carries a seat; else a ``scenario.seat`` attribute (a
    `Seat`, a shipped name or a path; "none"/None: no seat) put on it."""
    p = scenario.params
    if p.seat is not None:
        return p
    seat = getattr(scenario, "seat", None)
    if seat is None or seat == "none":
        return p
    return p.replace(seat=seat)


def seat_columns(scenario, *, params: analytic.Params | None = None,
                 band_hz=BAND_HZ) -> dict:
    """The linear seat columns of one run ({column: value}, `SEAT_COLUMNS`); all None when
    the parameters (``params``, default `scenario_params`) have no seat.

    The wheel input is the scenario's own: its terrain PSD, speed, track model and seed.
    Units: m/s² (weighted rms, A(8)), m (travel), 1 (fraction), 1/h (crossings).
    """
    p = scenario_params(scenario) if params is None else params
    if p.seat is None:
        return {c: None for c in SEAT_COLUMNS}
    lo, hi, step = SEAT_FREQ_HZ
    f = np.arange(lo, hi + step / 2, step)
    model = analytic.model13(p) if scenario.vehicle == "13dof" else analytic.model3(p)
    inputs = analytic.wheel_input(f, scenario.terrain_psd, scenario.speed_mps, wheelbase_m=p.WB,
                                  half_track_m=p.T, track_model=scenario.track_model,
                                  seed=scenario.seed)
    e = analytic.seat_exposure(model, inputs, band_hz=band_hz, exposure_h=A8_EXPOSURE_H)
    return {"seat_name": p.seat.name, "wrms_seat_analytic_z": e["interface"]["z_weighted"],
            "wrms_seat_analytic_x": e["x_weighted"], "wrms_seat_analytic_y": e["y_weighted"],
            "a8_seat_analytic": e["interface"]["a8_eu"],
            "seat_travel_rms_analytic_m": e["travel_rms_m"],
            "seat_stop_fraction_analytic": e["stop_fraction"],
            "seat_stop_crossings_per_h_analytic": e["stop_crossings_per_h"]}
