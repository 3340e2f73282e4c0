"""Analytic subcommands: ``skidder modes`` and ``skidder response``."""

from __future__ import annotations

import sys

import numpy as np

from skidder import analytic
from ._common import (UNITS_RIDE, CLIError, add_band_arg, add_out_args, add_params_args,
                      add_terrain_args, band_from_args, bounded, load_vehicle, speed_from_args,
                      terrain_from_args, to_json, warn_deprecated, write_atomic)
from ._common import file_terrain, terrain_file_from_args
from skidder.bridge.io import out_dir, out_file

MODES_FILES = ("modes.json", "modes.png")
RESPONSE_FILES = ("response.json", "spectra.png", "terrain_psd.png")

FREQ_STEP_HZ = 0.01


def register(sub) -> None:
    p = sub.add_parser(
        "modes", help="natural frequencies, damping ratios and mode shapes",
        description="Modes of the linear model: undamped natural frequency |lambda|/2pi "
        "(Hz), damping ratio -Re(lambda)/|lambda|, and the coordinate holding the largest "
        "share of modal kinetic energy. A real eigenvalue (an overdamped motion, e.g. the "
        "light links on their dampers) is listed on its own as 'overdmp' with its decay "
        "rate |lambda|/2pi in the frequency column. Coordinates in m and rad.")
    add_params_args(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_out_args(p, writes="modes.json", plot="the mode-shape figure modes.png", old_plot="file")
    p.set_defaults(func=run_modes)

    p = sub.add_parser(
        "response", help="seat/cab acceleration spectra and rms under a random terrain",
        description="Frequency response of the linear model over a random terrain at "
        "constant speed (Eqs. 8-13): acceleration PSDs at the seat (z, m/s^2) and of the "
        "cab (pitch theta, roll phi, rad/s^2), their unweighted rms and ISO 2631-1 "
        "weighted rms (Wk for z, We for theta and phi) over the band, and the fraction of "
        "time the linear tire forces would be tensile (linear validity).")
    add_params_args(p)
    add_terrain_args(p)
    add_band_arg(p)
    p.add_argument("--seat", metavar="NAME|none", default=None,
                   help="put the operator's seat on the cab floor: a shipped seat ("
                   + ", ".join(analytic.SEATS) + "), a seat TOML file, or none (default: "
                   "the parameter set's own seat, none in the shipped sets); prints the "
                   "seat-occupant interface's weighted rms and A(8) beside the floor's, the "
                   "seat's travel rms and the linear chance of reaching an end-stop")
    p.add_argument("--exposure-h", type=bounded("exposure", 0, 24, unit="h"), default=8.0,
                   help="daily exposure for the seat's A(8), hours (default 8)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_out_args(p, writes="response.json", plot="the figures spectra.png and terrain_psd.png",
                 old_plot="dir")
    p.set_defaults(func=run_response)


def _plot_out(args, files, *, figure: str | None = None):
    """(--out folder or None, figure file or None) checked before the work.

    The deprecated ``--plot VALUE`` is a figure file (``figure`` given) or a folder."""
    legacy = args.plot if isinstance(args.plot, str) else None
    if legacy is not None:
        if figure is not None:
            warn_deprecated(args, "--plot FILE", f"--out DIR --plot (writes DIR/{figure})")
            return (out_dir("--out", args.out, files=files, force=args.force) if args.out else None,
                    out_file("--plot", legacy, suffixes=(".png", ".svg"), force=args.force))
        warn_deprecated(args, "--plot DIR", "--out DIR --plot")
        if args.out and args.out != legacy:
            raise CLIError(f"--plot: {legacy!r} and --out {args.out!r} name two folders; "
                           "give --out DIR --plot")
        args.out = legacy
    if args.plot and not args.out:
        raise CLIError("--plot: needs --out DIR for the figures")
    folder = out_dir("--out", args.out, files=files, force=args.force) if args.out else None
    fig = folder / figure if (folder is not None and args.plot and figure) else None
    return folder, fig


def run_modes(args) -> int:
    folder, fig = _plot_out(args, MODES_FILES, figure="modes.png")
    params, model = load_vehicle(args)
    ms = analytic.modes(model)
    doc = {"params": params.name, "params_vehicle": params.vehicle, "model": args.model,
           "coords": list(model.coords),
           "units": {"freq_hz": "Hz (a real eigenvalue: decay rate |lambda|/2pi)",
                     "damping_ratio": "1", "shape": "m or rad per coordinate, unit norm",
                     "energy": "1 (share of modal kinetic energy)"},
           "modes": [{"freq_hz": m.freq_hz, "damping_ratio": m.damping_ratio,
                      "overdamped": m.overdamped, "dominant": m.dominant,
                      "shape": m.shape, "energy": m.energy}
                     for m in ms]}
    if fig is not None:
        from skidder.bridge.display import modes_figure
        if folder is not None:
            folder.mkdir(parents=True, exist_ok=True)
        print(f"wrote {modes_figure(model, ms, fig)}", file=sys.stderr)
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        write_atomic(folder / "modes.json", to_json(doc) + "\n")
        print(f"wrote {folder / 'modes.json'}", file=sys.stderr)
    if args.json:
        print(to_json(doc))
        return 0
    print(f"{args.model} modes, parameters {params.name}")
    print(f"{'#':>3} {'f (Hz)':>8} {'zeta':>7}  dominant (energy share)")
    for i, m in enumerate(ms, 1):
        zeta = "overdmp" if m.overdamped else f"{m.damping_ratio:7.3f}"
        print(f"{i:>3} {m.freq_hz:8.3f} {zeta:>7}  {m.dominant} ({m.energy.max():.0%})")
    if any(m.overdamped for m in ms):
        print("overdmp: a real eigenvalue (no oscillation); its column is the decay rate "
              "|lambda|/2pi, Hz")
    return 0


def response_summary(params, model, psd, speed, band, seed, track_model, *,
                     exposure_h: float = 8.0, spectra=None, terrain_file=None) -> dict:
    """The analytic response: spectra, rms and validity figures, as a JSON-ready dict.

    With a seat (``params.seat``) also "seat": `analytic.seat_exposure` and the seat's
    name and occupant model."""
    lo, hi = band
    f0, f1 = min(lo, 0.1), max(hi, 30.0)
    # integer steps, ending at or past HI: arange's float end can stop one step short
    f = f0 + FREQ_STEP_HZ * np.arange(int(np.ceil((f1 - f0) / FREQ_STEP_HZ - 1e-9)) + 1)
    if spectra is not None:      # a terrain file: its measured 4 x 4 input
        inputs = analytic.measured_wheel_input(f, spectra, speed, wheelbase_m=params.WB,
                                               sample_dx_m=spectra.dx_m)
    else:
        inputs = analytic.wheel_input(f, psd, speed, wheelbase_m=params.WB,
                                      half_track_m=params.T, track_model=track_model, seed=seed)
    rms = analytic.ride_rms(model, inputs, band_hz=band)
    tensile = analytic.tensile_fraction(model, inputs)
    out = {
        "params": params.name, "params_source": params.source,
        "model": params.vehicle,
        "terrain": {"name": psd.name, "alpha": psd.alpha, "beta": psd.beta},
        "speed_kmh": speed * 3.6, "terrain_seed": seed, "track_model": track_model,
        "band_hz": list(band), "freq_step_hz": FREQ_STEP_HZ,
        "rms": rms, "units": UNITS_RIDE,
        "tensile_fraction_linear": {w: float(x) for w, x in zip(analytic.WHEELS, tensile)},
        "_inputs": inputs,
    }
    if terrain_file is not None:
        out["terrain"].update(file=str(terrain_file), input="measured auto- and cross-spectra "
                              "(analytic.measured_wheel_input); alpha, beta: the file's fit")
        out["track_model"] = "measured"
        out["terrain_seed"] = None
    if params.seat is not None:
        out["seat"] = {"name": params.seat.name, "occupant": params.seat.occupant,
                       **analytic.seat_exposure(model, inputs, band_hz=band, exposure_h=exposure_h)}
    return out


def run_response(args) -> int:
    folder, _ = _plot_out(args, RESPONSE_FILES)
    params, model = load_vehicle(args)
    if args.seat is not None:
        params = params.replace(seat=analytic.seat_from_table(args.seat, where="--seat"))
        model = analytic.model13(params) if args.model == "13dof" else analytic.model3(params)
    speed = speed_from_args(args)
    band = band_from_args(args)
    tfile, spectra = terrain_file_from_args(args), None
    if tfile is not None:
        _, psd, spectra = file_terrain(tfile, params, speed_mps=speed)
    else:
        psd = terrain_from_args(args)
    out = response_summary(params, model, psd, speed, band, args.terrain_seed, args.track_model,
                           exposure_h=args.exposure_h, spectra=spectra, terrain_file=tfile)
    inputs = out.pop("_inputs")
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        if args.plot:
            from skidder.bridge.display import response_figures
            out["figures"] = response_figures(params, model, inputs, folder)
            print("wrote " + ", ".join(out["figures"]), file=sys.stderr)
        write_atomic(folder / "response.json", to_json(out) + "\n")
        print(f"wrote {folder / 'response.json'}", file=sys.stderr)
    if args.json:
        print(to_json(out))
        return 0
    rms = out["rms"]
    if tfile is not None:
        print(f"{out['model']} response, parameters {params.name}; terrain file {tfile} "
              f"(measured spectra; its fit alpha {psd.alpha:.3g}, beta {psd.beta:.4g}) at "
              f"{speed * 3.6:g} km/h; band {band[0]:g}-{band[1]:g} Hz")
    else:
        print(f"{out['model']} response, parameters {params.name}; terrain {psd.name} "
              f"(alpha {psd.alpha:.3g}, beta {psd.beta:.4g}) at {speed * 3.6:g} km/h; "
              f"track model {args.track_model}, terrain seed {args.terrain_seed}; band {band[0]:g}-{band[1]:g} Hz")
    print(f"{'':10}{'z (m/s2)':>10}{'theta':>10}{'phi':>10}   (theta, phi in rad/s2; Table 4's "
          "channels: z on the cab floor under the seat, the paper's accelerometer 4)")
    for kind in ("unweighted", "weighted"):
        r = rms[kind]
        print(f"{kind:10}{r['z']:10.3f}{r['theta']:10.3f}{r['phi']:10.3f}")
    tens = out["tensile_fraction_linear"]
    worst = max(tens.values())
    print("linear tire forces tensile: " + ", ".join(f"{k} {v:.1%}" for k, v in tens.items()))
    if worst > 0.01:
        print(f"note: the linear model assumes bonded tires; its tire forces would pull up to "
              f"{worst:.1%} of the time here, so it is outside its validity. That is a lower "
              "bound on lift-off: a tire that leaves the ground hops. `skidder rollout --tires "
              "contact` measures the real fraction.", file=sys.stderr)
    if "seat" in out:
        _print_seat(out["seat"])
    return 0


def _print_seat(s: dict) -> None:
    """The seat block of `skidder response`: interface beside floor, travel, stops."""
    fl, it = s["floor"], s["interface"]
    print(f"seat {s['name']!r} (occupant {s['occupant']}), T_e {s['exposure_h']:g} h:"
          f"{'floor':>10}{'interface':>11}")
    print(f"  z weighted rms (Wk, m/s2)          {fl['z_weighted']:10.3f}{it['z_weighted']:11.3f}")
    print(f"  A(8) EU, max(1.4 awx, 1.4 awy, awz){fl['a8_eu']:10.3f}{it['a8_eu']:11.3f}")
    print(f"  A(8) Eq. 19 (health a_v)           {fl['a8_eq19']:10.3f}{it['a8_eq19']:11.3f}")
    print(f"  (awx {s['x_weighted']:.3f}, awy {s['y_weighted']:.3f} m/s2 at the seat surface, Wd; "
          f"interface / floor z {s['seat_transmission']:.3f})")
    print(f"  travel rms {s['travel_rms_m'] * 1e3:.1f} mm; linear (Gaussian) time beyond a stop "
          f"P = Phi(-up/sigma) + Phi(-down/sigma) = {s['stop_fraction']:.2%}; stop crossings "
          f"(Rice) {s['stop_crossings_per_h']:.0f} per hour")
    if s["stop_fraction"] > 0.01:
        print(f"note: the linear seat would pass its end-stops {s['stop_fraction']:.1%} of the "
              "time: its interface figures stop holding there (the stops and friction are "
              "not in the linear model).", file=sys.stderr)
