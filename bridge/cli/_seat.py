"""``skidder seat``: the standards' seat tests on the input spectral classes.

ISO 10326-1 SEAT (linear, frequency domain and on generated shaker histories), the VDV
ratio, the damping test and travel use for EN ISO 7096 (EM1..EM9) and ISO 5007
(AG1..AG3) classes, and which class the skidder's own cab floor resembles. The numerics
are skidder.analytic's (``_seatclass``); docs/seat-tests.md derives them.
"""

from __future__ import annotations

import sys

import numpy as np

from skidder import analytic
from skidder.bridge.io import out_dir, save_npz
from ._common import (CLIError, KMH, add_out_args, add_params_args, bounded, load_vehicle,
                      seed_type, to_json, write_atomic)

SUMMARY_FILE = "seat.json"
MAX_DURATION_S = 3600.0       # 12 classes x 1.8e6 samples at 500 Hz: tens of MB each
MAX_FS_HZ = 5000.0
FLOOR_SPEEDS_KMH = (5.0, 10.0)
FLOOR_FREQ_HZ = (0.5, 20.0, 0.01)      # Hz: the grid of `skidder response`

UNITS = {"seat_factor": "1 (Wk-weighted rms seat / platform)", "vdv_ratio": "1",
         "transmissibility": "1", "freq_hz": "Hz", "rms_m_s2": "m/s^2",
         "travel_m": "m (seat top minus platform)", "rms_velocity_m_s": "m/s",
         "stop_probability": "1 (fraction of time beyond the free travel, Gaussian)",
         "stop_rate_per_h": "1/h (Rice: arrivals at either stop)", "duration_s": "s",
         "shape": "1 (total-variation distance of the normalised PSDs over the class band)",
         "rms_ratio": "1 (floor band rms / class band rms)", "speed_kmh": "km/h"}


def register(sub) -> None:
    p = sub.add_parser(
        "seat", help="the standards' seat tests: SEAT, VDV ratio, damping test, travel use",
        description="ISO 10326-1 seat tests of a seat on the input spectral classes of "
        "EN ISO 7096 (EM1..EM9, earth-moving machinery, as the ISVR HVLab toolbox implements "
        "its 2000 edition) and ISO 5007 (AG1..AG3, wheeled tractors): the SEAT factor "
        "(Wk-weighted rms on the seat / on the platform) linear in the frequency domain and "
        "on a generated shaker history (a seeded periodic random-phase multisine meeting the "
        "class PSD within +/-10 % of its peak), the VDV ratio, the damping test "
        "(transmissibility at resonance with a 75 kg inert mass), and travel use (rms, peaks, "
        "the Gaussian probability and rate of reaching a stop). Linear: stops and friction "
        "off. --floor adds which class the skidder's cab floor resembles (the vehicle of "
        "--params). "
        "docs/seat-tests.md")
    p.add_argument("--seat", default="suspension", metavar="NAME|PATH",
                   help="a shipped seat (" + ", ".join(analytic.SEATS) + ") or a TOML file "
                   "(default suspension)")
    p.add_argument("--class", dest="classes", default="all", metavar="NAME",
                   help="an input spectral class (" + ", ".join(analytic.INPUT_CLASSES)
                   + ") or all (default all)")
    p.add_argument("--duration-s", type=bounded("duration", 0, MAX_DURATION_S, unit="s"),
                   default=120.0, metavar="S", help="length of each shaker history, s: a whole number (>= 2) "
                   f"of --period-s periods, at most {MAX_DURATION_S:g} (default 120; the first "
                   "period lets the seat settle and is not measured)")
    p.add_argument("--period-s", type=bounded("period", 0, MAX_DURATION_S / 2, unit="s"),
                   default=20.0, metavar="S", help="period of the multisine, s: its lines are 1/period Hz "
                   "apart (default 20; too short a period cannot follow the sharp classes)")
    p.add_argument("--fs-hz", type=bounded("fs", 0, MAX_FS_HZ, unit="Hz"), default=500.0,
                   metavar="HZ", help=f"sampling rate of the histories, Hz, 500 .. {MAX_FS_HZ:g} (default "
                   "500; the Wk digital weighting needs >= 500)")
    p.add_argument("--shaker-seed", type=seed_type, default=0, metavar="N",
                   help="seed of the histories' phases, an integer in 0 .. 2^63-1 (default 0; "
                   "each class draws its own stream from it, the same alone or with the rest)")
    p.add_argument("--no-engine", action="store_true",
                   help="linear only: skip the engine run of the seat on each history (MuJoCo, "
                   "end-stops and friction; the summary's engine is then null)")
    p.add_argument("--floor", action="store_true",
                   help="also: the 13-DOF cab floor's vertical acceleration PSD on every shipped "
                   "terrain at 5 and 10 km/h against every class")
    add_params_args(p, model=False)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_out_args(p, writes=f"{SUMMARY_FILE} and the shaker histories shaker_<CLASS>.npz")
    p.set_defaults(func=run_seat)


def _classes(text: str) -> list[str]:
    if text.strip().lower() == "all":
        return list(analytic.INPUT_CLASSES)
    try:
        return [analytic.input_class(text).name]
    except analytic.SeatClassError as exc:
        raise CLIError(f"--class: {exc}; or all") from None


def _check_histories(args, classes) -> None:
    """Every history the run will make is possible, before any work."""
    P, T, fs = args.period_s, args.duration_s, args.fs_hz
    if fs < analytic.MIN_FS_HZ["Wk"]:
        raise CLIError(f"--fs-hz: {fs:g} Hz is too low; expected >= "
                       f"{analytic.MIN_FS_HZ['Wk']:g} Hz (the ISO 2631-1 Wk digital weighting)")
    if abs(fs * P - round(fs * P)) > 1e-6:
        raise CLIError(f"--period-s: {P:g} s is not a whole number of samples at --fs-hz "
                       f"{fs:g} ({fs * P:g}); expected a multiple of {1 / fs:g} s")
    n = T / P
    if abs(n - round(n)) > 1e-9 or round(n) < 2:
        raise CLIError(f"--duration-s: {T:g} s is not a whole number of at least two "
                       f"--period-s {P:g} s periods; expected e.g. {2 * P:g} or {3 * P:g}")
    for name in classes:
        try:
            analytic.shaker_check(name, duration_s=T, fs_hz=fs, period_s=P)
        except analytic.SeatClassError as exc:
            raise CLIError(f"--period-s: class {name}: {exc}") from None


def engine_seat_run(seat, history):
    """The engine run of the seat on a shaker history: end-stops and friction, the seat on
    a platform that follows the history (skidder.bridge.engine.seat_shaker_run, 1 ms
    steps; docs/seat.md, 'In the engine'). Returns its summary dict: SEAT and VDV ratio
    from the engine, travel use, end-stop impacts, friction stick, the interface's exposure
    beside the platform's (``floor``) and the linear seat's verdict. MuJoCo loads here, not
    with the command."""
    from skidder.bridge.engine import seat_shaker_run
    run = seat_shaker_run(seat, history)
    return dict(run.as_dict(), verdict=run.stats.verdict)


def _floor(args, classes) -> list[dict]:
    """The cab floor (seat base) vertical acceleration PSD against each class."""
    params, model = load_vehicle(args)
    lo, hi, step = FLOOR_FREQ_HZ
    f = lo + step * np.arange(int(round((hi - lo) / step)) + 1)
    rows = []
    for tname in analytic.TERRAIN_PRESETS:
        terr = analytic.terrain(tname)
        for v in FLOOR_SPEEDS_KMH:
            wi = analytic.wheel_input(f, terr, v * KMH, wheelbase_m=params.WB,
                                      half_track_m=params.T, track_model="paper-mean")
            psd = analytic.ride_psd(model, wi)[:, 0]
            d = {c: analytic.class_distance(f, psd, c) for c in classes}
            best = min(d, key=lambda c: d[c]["shape"])
            rows.append({"terrain": tname, "speed_kmh": v, "params": params.name,
                         "model": args.model, "track_model": "paper-mean",
                         "rms_m_s2": float(analytic.band_rms(f, psd, band_hz=(0.89, 11.22))),
                         "nearest": best, "classes": d})
    return rows


def run_seat(args) -> int:
    if args.seat.strip().lower() == "none":
        raise CLIError(f"--seat: 'none' is no seat to test; expected a shipped seat "
                       f"({', '.join(analytic.SEATS)}) or a TOML file")
    classes = _classes(args.classes)
    _check_histories(args, classes)
    folder = (out_dir("--out", args.out, force=args.force,
                      files=(SUMMARY_FILE,) + tuple(f"shaker_{c}.npz" for c in classes))
              if args.out else None)
    seat = analytic.load_seat(args.seat)
    damp = analytic.damping_test(seat)
    results, histories = [], {}
    for name in classes:
        c = analytic.INPUT_CLASSES[name]
        h = analytic.shaker_history(name, duration_s=args.duration_s, fs_hz=args.fs_hz,
                                    period_s=args.period_s, seed=args.shaker_seed)
        run = analytic.seat_time_run(seat, h)
        tu = analytic.travel_use(seat, name)
        histories[name] = h
        results.append({
            "class": name, "standard": c.standard, "machines": c.machines,
            "psd": {"hp_order": c.hp_order, "hp_hz": c.hp_hz, "lp_order": c.lp_order,
                    "lp_hz": c.lp_hz, "g_max": c.g_max, "band_hz": list(c.band_hz)},
            "stated_rms_m_s2": c.stated_rms, "psd_rms_m_s2": analytic.class_rms(name),
            "seat_factor": {"linear_freq": analytic.seat_factor(seat, name),
                            "linear_time": run.seat_factor, "linear_lines": run.seat_factor_lines},
            "vdv_ratio": run.vdv_ratio,
            "travel": {"rms_m": tu.rms_m, "rms_velocity_m_s": tu.rms_velocity_m_s,
                       "stop_probability": tu.stop_probability,
                       "stop_rate_per_h": tu.stop_rate_per_h,
                       "time_rms_m": run.travel_rms_m, "peak_up_m": run.travel_peak_up_m,
                       "peak_down_m": run.travel_peak_down_m},
            "shaker": {"seed": h.seed, "fs_hz": h.fs_hz, "period_s": h.period_s,
                       "duration_s": h.duration_s, "measured_s": run.measured_s,
                       "rms_m_s2": h.rms_m_s2, "psd_max_deviation": h.psd_max_deviation},
            "engine": None if args.no_engine else engine_seat_run(seat, h),
        })
    doc = {"seat": {"name": seat.name, "source": seat.source,
                    **{k: getattr(seat, k) for k in analytic.SEAT_FIELDS}},
           "damping_test": {"inert_mass_kg": damp.inert_mass_kg, "freq_hz": damp.freq_hz,
                            "transmissibility": damp.transmissibility},
           "psd_tolerance": analytic.PSD_TOLERANCE, "classes": results, "units": UNITS}
    if args.floor:
        doc["floor"] = _floor(args, classes)
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        for name, h in histories.items():
            path = save_npz(folder / f"shaker_{name}.npz", {"accel_m_s2": h.accel_m_s2},
                            {"class": name, "fs_hz": h.fs_hz, "period_s": h.period_s,
                             "n_periods": h.n_periods, "seed": h.seed, "units":
                             {"accel_m_s2": "m/s^2 (platform, vertical)", "fs_hz": "Hz"}})
            print(f"wrote {path}", file=sys.stderr)
        write_atomic(folder / SUMMARY_FILE, to_json(doc) + "\n")
        print(f"wrote {folder / SUMMARY_FILE}", file=sys.stderr)
    if args.json:
        print(to_json(doc))
        return 0
    _print(doc, args)
    return 0


def _print(doc, args) -> None:
    s, d = doc["seat"], doc["damping_test"]
    print(f"seat {s['name']} ({s['kind']}, occupant {s['occupant']} {s['occupant_mass_kg']:g} kg); "
          f"linear (stops and friction off); histories {args.duration_s:g} s at "
          f"{args.fs_hz:g} Hz, period {args.period_s:g} s, seed {args.shaker_seed}")
    print(f"damping test (75 kg inert mass): T = {d['transmissibility']:.3f} at "
          f"{d['freq_hz']:.3f} Hz")
    print(f"{'class':6}{'rms':>7}{'(stated)':>9}{'SEAT f':>8}{'SEAT t':>8}{'VDV':>7}"
          f"{'trav rms':>9}{'peak +':>8}{'peak -':>8}{'P(stop)':>10}{'stops/h':>10}")
    for r in doc["classes"]:
        t = r["travel"]
        print(f"{r['class']:6}{r['psd_rms_m_s2']:7.3f}{r['stated_rms_m_s2']:9.2f}"
              f"{r['seat_factor']['linear_freq']:8.3f}{r['seat_factor']['linear_time']:8.3f}"
              f"{r['vdv_ratio']:7.3f}{1e3 * t['rms_m']:7.1f}mm{1e3 * t['peak_up_m']:6.1f}mm"
              f"{1e3 * t['peak_down_m']:6.1f}mm {t['stop_probability']:9.2g} "
              f"{t['stop_rate_per_h']:9.3g}")
    print("rms: the class PSD's over its band (m/s2), the table's beside; SEAT f: frequency "
          "domain, t: on the history; peaks: the history's largest travel up/down; "
          f"free travel +{1e3 * s['travel_up_m']:g}/-{1e3 * s['travel_down_m']:g} mm")
    if any(r["engine"] for r in doc["classes"]):
        print(f"\nengine (MuJoCo: end-stops stop_k {s['stop_k_N_m']:g} N/m, stop_c "
              f"{s['stop_c_Ns_m']:g} N s/m; friction {s['friction_N']:g} N), the same histories:")
        print(f"{'class':6}{'SEAT lin':>9}{'SEAT eng':>9}{'VDV lin':>8}{'VDV eng':>8}{'peak +':>8}"
              f"{'peak -':>8}{'impacts/h':>10}{'peak acc':>9}{'stick':>7}  verdict")
        for r in doc["classes"]:
            e = r["engine"]
            print(f"{r['class']:6}{r['seat_factor']['linear_time']:9.3f}{e['seat_factor']:9.3f}"
                  f"{r['vdv_ratio']:8.3f}{e['vdv_ratio']:8.3f}{1e3 * e['travel_peak_up_m']:6.1f}mm"
                  f"{1e3 * e['travel_peak_down_m']:6.1f}mm{e['impacts_per_h']:10.3g}"
                  f"{e['impact_peak_acc_m_s2']:9.3g}{e['stick_fraction']:7.1%}  "
                  + ("holds" if e["linear_holds"] else "does not hold"))
        v = doc["classes"][0]["engine"]["stick_threshold_m_s"]
        print("impacts: entries into an end-stop; peak acc: the largest seat-top acceleration "
              "on a stop, m/s2 (unweighted); stick: "
              + (f"time with |travel rate| below {1e3 * v:.2g} mm/s" if v > 0 else "none (no friction)")
              + "; verdict: "
              "the linear seat holds while on a stop < 1 % of the time and friction < 0.1 of "
              "the spring's rms force")
    if "floor" in doc:
        print("\ncab floor (seat base, 13-DOF, paper-mean tracks) against the classes: "
              "shape = total-variation distance of the normalised PSDs (0 same, 1 disjoint)")
        print(f"{'terrain':10}{'km/h':>5}{'rms':>7}  nearest  shape  rms ratio")
        for r in doc["floor"]:
            b = r["classes"][r["nearest"]]
            print(f"{r['terrain']:10}{r['speed_kmh']:5g}{r['rms_m_s2']:7.3f}  {r['nearest']:7}"
                  f"{b['shape']:6.3f}{b['rms_ratio']:9.3f}")
