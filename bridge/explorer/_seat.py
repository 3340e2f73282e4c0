"""The explorer's seat: its controls, the seated design, its numbers (issue 28, item 4).

A seat chosen on the page (none, or a shipped seat) sits on the cab floor at the set's
seat point (`analytic.model13` with ``params.seat``); four sliders change it: stiffness,
damping, free travel (each way) and the occupant's supported mass. The page then shows
the seat-interface vertical PSD beside the floor's, the interface's Wk-weighted rms and
A(8) beside the floor's, the seat's travel and the linear probability of being beyond
an end-stop (`analytic.seat_psd`, `analytic.seat_exposure`). The engine check's
end-stop impacts are a hook (`engine_end_stops_html`): shown when the engine's result
carries a "seat" block, which it will once the engine has the seat.
"""

from __future__ import annotations

import html

import numpy as np

from skidder import analytic

from ._design import BAND_HZ, Control

__all__ = ["SEAT_CONTROLS", "SEAT_CHOICES", "seated_params", "seat_values", "seat_block",
           "seat_html", "engine_end_stops_html", "STOP_WARN"]

#: Seat choices of the page's selector.
SEAT_CHOICES = ("none",) + tuple(analytic.SEATS)
#: Above this linear fraction of time beyond a stop the page warns (as `skidder response`).
STOP_WARN = 0.01

#: The seat's sliders: name -> Control (group "seat"); the names are the page's, the
#: fields they set are `_FIELDS`'.
SEAT_CONTROLS: dict[str, Control] = {c.name: c for c in (
    Control("seat_k", "seat stiffness", "N/m", 1e3, 1e5, 100.0,
            "physical: 0.6 Hz suspension to a stiff 6 Hz cushion on 75 kg", "seat"),
    Control("seat_c", "seat damping", "N*s/m", 0.0, 5e3, 10.0,
            "physical: undamped to about 2.5x critical on 6.7 kN/m, 75 kg", "seat"),
    Control("seat_travel", "free travel (each way)", "m", 0.005, 0.15, 0.001,
            "physical: a foam cushion's few mm to a long-stroke suspension", "seat"),
    Control("seat_occupant", "operator mass on the seat", "kg", 20.0, 150.0, 1.0,
            "physical: a light to a heavy operator's supported mass", "seat"),
)}
_FIELDS = {"seat_k": ("k_N_m",), "seat_c": ("c_Ns_m",), "seat_travel": ("travel_up_m", "travel_down_m"),
           "seat_occupant": ("occupant_mass_kg",)}


def seat_values(seat: analytic.Seat | None) -> dict:
    """The sliders' values of a seat (the suspension seat's when there is none)."""
    s = seat if seat is not None else analytic.load_seat("suspension")
    return {"seat_k": s.k_N_m, "seat_c": s.c_Ns_m, "seat_travel": s.travel_down_m,
            "seat_occupant": s.occupant_mass_kg}


def seated_params(params: analytic.Params, choice: str, values: dict, *,
                  base: analytic.Seat | None = None) -> analytic.Params:
    """``params`` with the seat ``choice`` ("none" or a shipped name; ``base`` the seat to
    start from, default the shipped one) and the sliders' ``values`` that differ from it.

    A cushion's free travel: the slider sets the downward travel, and the upward one
    stays the seat's (its static sag up to unloading). Raises SeatError on a seat that
    cannot be (e.g. a cushion sagging beyond its stroke)."""
    if choice == "none":
        return params.replace(seat=None)
    if choice not in SEAT_CHOICES:
        raise analytic.SeatError(f"seat: {choice!r}; expected one of {', '.join(SEAT_CHOICES)}")
    seat = base if base is not None else analytic.load_seat(choice)
    have = seat_values(seat)
    changes = {}
    for name, fields in _FIELDS.items():
        if name not in values or values[name] == have[name]:
            continue
        SEAT_CONTROLS[name].check(values[name])
        for f in fields:
            if f == "travel_up_m" and seat.kind == "cushion":
                continue
            changes[f] = float(values[name])
    return params.replace(seat=seat.replace(**changes) if changes else seat)


def seat_block(model: analytic.LinearModel, inputs: analytic.WheelInput, *, modal=None,
               exposure_h: float = 8.0, seat_xy_weighted=None) -> dict | None:
    """The page's seat numbers and spectra, or None without a seat.

    One displacement sweep over the floor under the seat, the seat top and the travel
    (accelerations (2 pi f)^4 times it, the travel rate (2 pi f)^2), then the arithmetic
    of `analytic.seat_exposure` (its values to round-off; tested). ``seat_xy_weighted``:
    the seat surface's Wd-weighted (x, y) rms when the caller has them (m/s²).

    Returns {"name", "kind", "psd": (n_f, 2) floor and interface vertical acceleration
    PSDs ((m/s²)²/Hz, one-sided), "exposure": a dict shaped as `analytic.seat_exposure`'s}.
    """
    seat = model.params.seat
    if seat is None:
        return None
    mf = modal if modal is not None else analytic.modal_form(model.M, model.C, model.K,
                                                            model.CF, model.KF)
    f = inputs.freq_hz
    names = ["acc4_z", "seat_top_z", "seat_travel"]
    if seat_xy_weighted is None:
        names += ["seat_x", "seat_y"]
    disp = analytic.output_psd(mf, inputs, np.array([model.output_row(r) for r in names]),
                               derivative=0)
    w2 = (2 * np.pi * f) ** 2
    acc = disp[:, [0, 1]] * (w2 * w2)[:, None]
    if seat_xy_weighted is None:
        hor = disp[:, 3:5] * (w2 * w2)[:, None]
        awx, awy = (float(analytic.band_rms(f, hor[:, j], band_hz=BAND_HZ, weighting="Wd"))
                    for j in range(2))
    else:
        awx, awy = (float(v) for v in seat_xy_weighted)
    e: dict = {"band_hz": list(BAND_HZ), "exposure_h": float(exposure_h),
               "x_weighted": awx, "y_weighted": awy}
    for key, j in (("floor", 0), ("interface", 1)):
        awz = float(analytic.band_rms(f, acc[:, j], band_hz=BAND_HZ, weighting="Wk"))
        e[key] = {"z_rms": float(analytic.band_rms(f, acc[:, j], band_hz=BAND_HZ)),
                  "z_weighted": awz,
                  "a8_eu": float(analytic.a8_eu(awx, awy, awz, exposure_h=exposure_h)),
                  "a8_eq19": float(analytic.a8_eq19(analytic.a_v(awx, awy, awz),
                                                    exposure_h=exposure_h))}
    e["seat_transmission"] = e["interface"]["z_weighted"] / e["floor"]["z_weighted"]
    sigma = float(np.sqrt(np.trapezoid(disp[:, 2], f)))
    sigma_v = float(np.sqrt(np.trapezoid(disp[:, 2] * w2, f)))
    p, per_h = analytic.gaussian_stop_risk(sigma, sigma_v, seat.travel_up_m, seat.travel_down_m)
    e.update(travel_rms_m=sigma, travel_rate_rms_m_s=sigma_v, stop_fraction=p,
             stop_crossings_per_h=per_h)
    return {"name": seat.name, "kind": seat.kind, "psd": acc, "exposure": e}


def seat_html(block: dict | None) -> str:
    """The numbers block of the seat (empty without one)."""
    if block is None:
        return ""
    e = block["exposure"]
    fl, it = e["floor"], e["interface"]
    rows = "".join(
        f"<tr><th style='text-align:left'>{label}</th><td data-seat='{key}-floor' "
        f"style='text-align:right'>{fl[key]:.3f}</td><td data-seat='{key}-interface' "
        f"style='text-align:right'>{it[key]:.3f}</td><td>m/s²</td></tr>"
        for key, label in (("z_weighted", "vertical a_wz (Wk)"), ("a8_eu", "A(8) EU"),
                           ("a8_eq19", "A(8) Eq. (19)")))
    text = (f"<b>Seat</b> <span data-seat='name'>{html.escape(block['name'])}</span> "
            f"({html.escape(block['kind'])}): where the operator sits"
            f"<table style='font-size:10pt' cellpadding=2><tr><th></th><th>floor</th>"
            f"<th>interface</th><th></th></tr>{rows}</table>"
            f"<div style='font-size:10pt'>interface / floor a_wz <span data-seat='transmission'>"
            f"{e['seat_transmission']:.3f}</span>; travel rms <span data-seat='travel'>"
            f"{e['travel_rms_m'] * 1e3:.1f}</span> mm; linear time beyond a stop "
            f"<span data-seat='stop' data-value='{e['stop_fraction']:.6g}'>{e['stop_fraction']:.1%}"
            f"</span>, stop crossings (Rice) <span data-seat='crossings'>"
            f"{e['stop_crossings_per_h']:,.0f}</span> per hour</div>")
    if e["stop_fraction"] > STOP_WARN:
        text += (f"<div data-warning='stops' style='color:#b00020;font-size:10pt'>⚠ the linear "
                 f"seat would be beyond its stops {e['stop_fraction']:.1%} of the time: its "
                 "interface figures stop holding there (stops and friction are the engine's)</div>")
    return text


def engine_end_stops_html(result: dict, seat_chosen: bool) -> str:
    """The engine check's end-stop impacts (the hook): from ``result["seat"]`` when the
    engine reports a seat ({"impacts_per_h", "impacts", "travel_peak_m", ...}), else a
    line saying the engine has no seat yet (only when a seat is chosen)."""
    s = result.get("seat") if isinstance(result, dict) else None
    if s:
        return (f"<div data-engine='end-stops'>engine seat: end-stop impacts "
                f"{float(s.get('impacts_per_h', np.nan)):,.0f} per hour"
                + (f", peak travel {float(s['travel_peak_m']) * 1e3:.1f} mm" if "travel_peak_m" in s else "")
                + "</div>")
    if seat_chosen:
        return ("<div data-engine='end-stops' style='color:#666'>end-stop impacts: the engine "
                "run has no seat yet (its seat comes with the engine seat, issue 28 item 2)</div>")
    return ""
