"""``skidder rollout``: the engine twin over a generated terrain, against the analytic model."""

from __future__ import annotations

import argparse

import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError

from skidder.bridge.compare import BAND_HZ, WELCH_SEG_S
from skidder.bridge.io import MANIFEST_NAME, out_dir
from skidder.bridge.scenario import (DEFAULT_DT_S, DEFAULT_DURATION_S, ELEMENTS, FLAT_TERRAIN,
                                     MAX_DT_S, MAX_DURATION_S, MAX_OBSTACLES, MIN_DURATION_S,
                                     MIN_RECORD_S, RECORD_S, TIRE_SHAPES, Scenario,
                                     diverging_combination, kept_record_s, parse_obstacle)
from skidder.bridge.terrain import (LEAD_RAMP_S, LEAD_SETTLE_S, PERIOD_MAX_S, WRAP_SPARE_S,
                                    default_dx)

from ._common import (CLIError, add_out_args, add_params_args, add_terrain_args, bounded,
                      load_vehicle, speed_from_args, terrain_from_args, to_json)
from ._common import file_terrain, terrain_file_from_args

UNITS = {"z": "m/s^2", "theta": "rad/s^2", "phi": "rad/s^2"}

# Limits that protect the machine, checked against what the run would allocate
# before it starts (the default run: ~1.8e5 heightfield cells, ~6e7 recorded values)
MAX_HFIELD_CELLS = 50_000_000      # 4 track rows x columns, float64 + MuJoCo's float32
MAX_RECORDED_VALUES = 500_000_000  # steps x channels per step x tire modes, float64: 4 GB
# per step the rollout keeps q, qdot, qacc (nq each), the sensors and 4 tire heights;
# nq <= 20 and about 40 sensor values for the 13-DOF twin: 110 bounds it
CHANNELS_PER_STEP = 110
# a seated run's run-long seat series (6 a step) and the weighted copies its SeatStats makes
SEAT_VALUES_PER_STEP = 12


def check_engine_run(params, vehicle: str, speed_mps: float, duration_s: float, dt_s: float,
                     n_runs: int, record_s: float | None = None, *, whole_grid: bool = False) -> None:
    """Refuse, before any work, a run whose heightfield or recorded series would not fit
    (record_s: the analysed seconds kept at full rate; None: all of duration_s; whole_grid:
    the terrain is held along the whole run, as with obstacles, not one period of at most
    PERIOD_MAX_S repeated)."""
    lead_s = LEAD_RAMP_S + LEAD_SETTLE_S + 2 * (params.WB + 4.0) / speed_mps
    held_s = duration_s if whole_grid else min(duration_s, PERIOD_MAX_S + WRAP_SPARE_S)
    length_m = speed_mps * (held_s + lead_s) + params.WB + 6.0
    cells = 4 * length_m / default_dx(speed_mps)
    if not cells <= MAX_HFIELD_CELLS:
        raise CLIError(f"--speed-kmh x --duration-s: the heightfield would have {cells:.3g} cells "
                       f"({length_m:.3g} m at {default_dx(speed_mps) * 1e3:.3g} mm"
                       f"{', held whole for the obstacles' if whole_grid else ''}); at most "
                       f"{MAX_HFIELD_CELLS:.3g}: drive slower or shorter")
    kept_s = duration_s if record_s is None else min(record_s, duration_s)
    values = n_runs * (kept_s + lead_s) / dt_s * CHANNELS_PER_STEP
    seat_values = 0.0
    if getattr(params, "seat", None) is not None:
        # a seat keeps its 6 series over the whole run, and its statistics weight them
        # (docs/seat.md, 'In the engine'): SEAT_VALUES_PER_STEP a step, every step
        seat_values = n_runs * (duration_s + lead_s) / dt_s * SEAT_VALUES_PER_STEP
        values += seat_values
    if not values <= MAX_RECORDED_VALUES:
        raise CLIError(f"--record-s / --dt-s: {n_runs} run(s) x {(kept_s + lead_s) / dt_s:.3g} "
                       f"steps x {CHANNELS_PER_STEP} channels = {values:.3g} recorded values "
                       f"({values * 8 / 2**30:.3g} GiB); at most {MAX_RECORDED_VALUES:.3g}: a "
                       "shorter record, a larger --dt-s or one --tires mode"
                       + (f" (of them {seat_values:.3g} the seat's series over the whole run, "
                          f"{SEAT_VALUES_PER_STEP} a step: a shorter --duration-s)"
                          if seat_values else ""))


def _obstacle_spec(text: str) -> str:
    """--obstacle SPEC checked while parsing (canonical SPEC text)."""
    try:
        return parse_obstacle(text).spec
    except SkidderError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


class _ObstacleAction(argparse.Action):
    """Appends an --obstacle, refusing the one past MAX_OBSTACLES at once (not after
    parsing hundreds)."""

    def __call__(self, parser, namespace, values, option_string=None):
        have = list(getattr(namespace, self.dest, None) or [])
        if len(have) >= MAX_OBSTACLES:
            raise argparse.ArgumentError(self, f"more than {MAX_OBSTACLES} obstacles; expected at "
                                         f"most {MAX_OBSTACLES} (each adds a passage analysis "
                                         "and three files)")
        setattr(namespace, self.dest, have + [values])


def register(sub) -> None:
    p = sub.add_parser(
        "rollout", help="drive the MuJoCo twin over a generated terrain and compare with the linear model",
        description="Synthesise a two-track heightfield with the terrain PSD and the paper's "
        "left/right relation (the same seeded cross-slope draws as the analytic input), roll "
        "the engine model over it at constant speed (native MuJoCo rollouts, implicitfast), "
        "and compare Welch PSDs (0.125 Hz, 75 % overlap, Hann) of the seat vertical (z, "
        "m/s^2), pitch and roll (theta, phi, rad/s^2) accelerations with the analytic PSD as "
        "Welch estimates it, inside the 95 % band, over 0.5-20 Hz. --tires bonded holds the "
        "contact closed (the linear model's assumption); contact is honest one-sided contact, "
        "where lift-off is measured.")
    add_params_args(p)
    add_terrain_args(p, extra=", or flat (no relief: ground for --obstacle), or a terrain "
                     "file (.crg or two-track .csv: the engine drives its surface, the linear "
                     "model takes its measured spectra)")
    p.add_argument("--duration-s", type=bounded("duration", MIN_DURATION_S, MAX_DURATION_S,
                                                unit="s", lo_open=False,
                                                why=f"two {WELCH_SEG_S:g} s Welch segments at least"),
                   default=DEFAULT_DURATION_S,
                   help=f"analysed duration after the lead-in, s, {MIN_DURATION_S:g} .. "
                   f"{MAX_DURATION_S:g} (an 8 h shift; default {DEFAULT_DURATION_S:g}). The spectra, "
                   "rms, lift-off and findings cover all of it in memory that does not grow with it")
    p.add_argument("--record-s", type=bounded("record", MIN_RECORD_S, MAX_DURATION_S, unit="s",
                                              lo_open=False),
                   default=None,
                   help=f"analysed seconds kept at full rate, s, {MIN_RECORD_S:g} .. --duration-s "
                   f"(default {RECORD_S:g}, or all of a shorter run): the "
                   "same-realisation check (L3 err), the time-domain tensile fraction and the "
                   "playback use them; with --obstacle the whole run is kept (the passages); "
                   f"steps x channels kept <= {MAX_RECORDED_VALUES:.3g}")
    p.add_argument("--dt-s", type=bounded("dt", 1e-5, MAX_DT_S, unit="s", lo_open=False),
                   default=DEFAULT_DT_S,
                   help=f"integrator time step, s, 1e-5 .. {MAX_DT_S:g} (default {DEFAULT_DT_S:g})")
    p.add_argument("--tires", choices=("bonded", "contact", "both"), default="both",
                   help="bonded (contact held closed), contact (one-sided) or both, run in "
                   "parallel threads (default both)")
    add_out_args(p, writes="spectra.csv, summary.json, terrain.npz, psd_comparison.png/svg, "
                 "playback.html and scene.npz (for `skidder view`)", default="skidder-out")
    p.add_argument("--obstacle", action=_ObstacleAction, type=_obstacle_spec, default=[],
                   metavar="SPEC",
                   help=f"a discrete obstacle, repeatable, at most {MAX_OBSTACLES}, none overlapping "
                   "another on a track; x is the distance from the front axle "
                   "at the analysis start, m: log:x=40,d=0.3[,angle=10] (across both tracks; "
                   "angle of its axis to the lateral, deg), stump:x=60,h=0.2,l=0.4,side=left, "
                   "rock:x=60,h=0.1,l=0.5,side=right (smooth bump), "
                   "ditch:x=80,depth=0.15,w=0.6[,tracks=both|left|right]; with --terrain flat "
                   "on otherwise flat ground (docs/obstacles.md)")
    p.add_argument("--tire-shape", choices=TIRE_SHAPES, default="point",
                   help="point: the paper's point contact (a 3 cm sphere); disc: a wheel of the "
                   "parameter set's radius R, as the rolling-disc effective profile under both "
                   "the engine's and the linear model's wheels (default point)")
    p.add_argument("--elements", choices=ELEMENTS, default="linear",
                   help="linear: tire springs and the closing bushing as fixed tendons at the "
                   "design pose (the exact twin); geometric: contact runs carry each wheel on "
                   "its frame or axle, the tire spring in a slide along that body, the ground "
                   "normal through the wheel centre, the closing bushing and the lateral tire "
                   "springs on the true geometry (default linear)")
    p.add_argument("--seat", metavar="NAME|PATH|none", default=None,
                   help="the operator's seat on the cab floor, in both models: a shipped seat ("
                   + ", ".join(analytic.SEATS) + "), a seat TOML file, or none (default: the "
                   "parameter set's own seat, none in the shipped sets). The engine's seat has "
                   "its end-stops and friction; the run reports travel used, end-stop impacts, "
                   "friction stick and the interface's exposure beside the floor's "
                   "(docs/seat.md, 'In the engine')")
    p.add_argument("--json", action="store_true", help="print the summary JSON instead of a table")
    p.set_defaults(func=run_rollout)


def record_s_from_args(args) -> float:
    """--record-s, or the default RECORD_S; a record asked longer than the run is refused,
    not cut to it (what a record keeps is the Scenario's to decide: `record_kept_s`)."""
    if args.record_s is None:
        return RECORD_S
    if args.record_s > args.duration_s:
        raise CLIError(f"--record-s: {args.record_s:g} s is longer than the run; expected at most "
                       f"--duration-s ({args.duration_s:g} s)")
    return args.record_s


def scenario_from_args(args) -> Scenario:
    """The Scenario the rollout options describe (duration and step were bounded while
    parsing; the machine's limits, with the record the scenario keeps, are checked here,
    before any work)."""
    params, _ = load_vehicle(args)
    if getattr(args, "seat", None) is not None:
        params = params.replace(seat=analytic.seat_from_table(args.seat, where="--seat"))
    speed = speed_from_args(args)
    record_s = record_s_from_args(args)
    check_engine_run(params, args.model, speed, args.duration_s, args.dt_s,
                     2 if args.tires == "both" else 1,
                     kept_record_s(record_s, duration_s=args.duration_s, obstacles=args.obstacle),
                     whole_grid=bool(args.obstacle) or terrain_file_from_args(args) is not None)
    obstacles = [parse_obstacle(o).spec for o in args.obstacle]   # ObstacleError names the field
    tfile = terrain_file_from_args(args)
    if tfile is not None:      # a measured surface: its own tracks and spectra
        _, psd, _ = file_terrain(tfile, params, speed_mps=speed, duration_s=args.duration_s)
    elif args.terrain == "flat":
        if args.alpha is not None or args.beta is not None:
            raise CLIError("--terrain flat: takes no --alpha/--beta")
        psd = FLAT_TERRAIN
    else:
        try:
            psd = terrain_from_args(args)
        except SkidderError as exc:
            if args.terrain is None:
                raise
            names, sep, hint = str(exc).partition("; did you mean")   # "flat" joins the list
            raise CLIError(f"{names}, or flat{sep}{hint}") from None
    # a run the docs measured to diverge is no result: refused before it, not reported after
    why = diverging_combination(obstacles, args.tire_shape, args.elements)
    if why:
        raise CLIError(f"--tire-shape: {args.tire_shape}: {why}; expected --tire-shape disc")
    return Scenario.create(params, vehicle=args.model, terrain=psd,
                           speed_mps=speed, duration_s=args.duration_s,
                           dt_s=args.dt_s, seed=args.terrain_seed, track_model=args.track_model,
                           tires=args.tires, obstacles=obstacles, tire_shape=args.tire_shape,
                           elements=args.elements, record_s=record_s, terrain_file=tfile)


def run_rollout(args) -> int:
    from skidder import viz
    from skidder.bridge.display import (ROLLOUT_FILES, playback_mode, write_record_outputs,
                                        write_run_outputs)
    from skidder.bridge.io import staged_folder
    from skidder.bridge.studies import run_twin

    files = ROLLOUT_FILES + tuple(f"passage{i + 1}.{e}" for i in range(len(args.obstacle))
                                  for e in ("png", "svg", "csv"))
    out = out_dir("--out", args.out, files=files, force=args.force)     # before any work
    scenario = scenario_from_args(args)
    shown = playback_mode(scenario.tires)

    # one set of files, moved in when all are written (a failure leaves out as it was);
    # the display's libraries load, and the playback's files are written, on the core the
    # bonded run frees while the contact run steps (docs/viewer.md)
    with staged_folder(out) as stage:
        def record_files(mode, record, engine_model, hfield) -> None:
            if mode == shown:
                write_record_outputs(record, engine_model, hfield, stage)
        run = run_twin(scenario, meanwhile=viz.load_libraries, on_record=record_files)
        summary = run.summary()
        write_run_outputs(run, stage, summary=summary)
    if args.json:
        print(to_json(summary))
    else:
        _print_table(summary, out, run)
    return 0


def _finding_text(name: str, value) -> str:
    if value is None:
        return "none"
    if name == "rollover":
        return (f"{value['axis']} at t = {value['time_s']:.1f} s, {value['angle_rad']:.3g} rad "
                f"past the static stability angle {value['limit_rad']:.3g} rad")
    if np.ndim(value):     # per tire 1-4
        return ", ".join(f"{v:.3g}" for v in value)
    if name.endswith("_rad"):
        return f"{value:.3g} ({np.degrees(value):.1f} deg)"
    return f"{value:.3g}"


def findings_lines(mode: str, findings) -> list[str]:
    """The table's lines of one tire mode's `Findings`: each field by its name (the names
    of the summary's "findings" and of the campaign's columns), times s, fractions 0-1,
    per tire 1-4; a tip-over also as a line of its own."""
    d = findings.as_dict()
    lines = [f"{mode} findings: " + "; ".join(f"{k} {_finding_text(k, v)}" for k, v in d.items())]
    tip = findings.rollover
    if tip is not None:
        lines.append(f"{mode}: TIP-OVER ({tip.axis}) at t = {tip.time_s:.1f} s: "
                     f"{np.degrees(tip.angle_rad):.0f} deg past the static stability angle "
                     f"{np.degrees(tip.limit_rad):.0f} deg")
    return lines


def _print_table(s, out, run) -> None:
    """The summary ``s`` of the TwinRun ``run`` as text (the findings and the engine's
    tensile fractions from its results' records)."""
    tname = s['terrain'].get('file') or s['terrain']['name']
    print(f"skidder rollout: {s['model']} {s['params']}, terrain {tname} "
          f"(alpha {s['terrain']['alpha']:.3g}, beta {s['terrain']['beta']:.4g}"
          f"{', its fit' if 'file' in s['terrain'] else ''}), "
          f"{s['speed_kmh']:.3g} km/h, {s['duration_s']:g} s analysed"
          + (f", resampling error <= {s['terrain']['resampling']['max_abs_m']:.2g} m"
             if 'file' in s['terrain'] else f", terrain seed {s['terrain_seed']}"))
    w = s["welch"]
    print(f"Welch: {w['segments']} segments of 8 s, nu = {w['nu']:.0f}, 95 % band "
          f"[{w['band_factors'][0]:.2f}, {w['band_factors'][1]:.2f}] x analytic; band "
          f"{BAND_HZ[0]}-{BAND_HZ[1]} Hz")
    print(f"{'channel':8} {'analytic':>10} {'bonded':>10} {'ratio':>6} {'in band':>8} "
          f"{'contact':>10} {'ratio':>6} {'in band':>8} {'L3 err':>7}")
    for ch, d in s["channels"].items():
        def g(k, fmt):
            v = d.get(k)
            return format(v, fmt) if v is not None else f"{'-':>{int(fmt.split('.')[0])}}"
        print(f"{ch:8} {d['rms_analytic']:10.3f} {g('rms_engine', '10.3f')} {g('ratio', '6.3f')} "
              f"{g('in_band_fraction', '8.1%')} {g('rms_engine_contact', '10.3f')} "
              f"{g('ratio_contact', '6.3f')} {g('in_band_fraction_contact', '8.1%')} "
              f"{g('nrms_error_same_realisation', '7.1%')}   {UNITS[ch]}")
    tens = np.asarray(s["tensile_fraction_linear_per_tire"])
    if s.get("passages"):
        print("(with obstacles the ratios, in-band fractions and L3 error above compare the "
              "obstacles' response with the terrain's spectra: no check of the twin; the "
              "passages below are the measure, docs/obstacles.md)")
    if "bonded" in s["tires"]:
        print("(L3 err: same-realisation normalised rms error of the 0.5-20 Hz band-passed "
              "signals, bonded run against the linear model on the traversed path, over the "
              f"first {s['record_s']:g} s analysed)")
    print("tires 1-4: front right, front left, rear right, rear left")
    print("linear tire forces tensile (Gaussian, per tire 1-4): "
          + ", ".join(f"{v:.1%}" for v in tens))
    if s["contact_loss_fraction_per_tire"] is not None:
        print("engine contact mode, tire off the ground (per tire 1-4): "
              + ", ".join(f"{v:.1%}" for v in s["contact_loss_fraction_per_tire"]))
    for mode, f in run.findings().items():
        for line in findings_lines(mode, f):
            print(line)
        if mode == "bonded":
            print("bonded: engine tire springs pulling (per tire 1-4): "
                  + ", ".join(f"{v:.1%}" for v in run.results[mode].window_stats.tensile_fraction))
    for i, ps in enumerate(s.get("passages", []), start=1):
        m, e = ps["metrics"], ps["linear_error_vs_contact"]
        print(f"passage {i}: {ps['obstacle']['spec']}, wheels on it {ps['t_first_s']:.2f}-"
              f"{ps['t_last_s']:.2f} s (from the run's start, lead-in included)")
        for ch in ("z", "theta", "phi"):
            unit = UNITS[ch]
            print(f"  {ch:6} peak " + " / ".join(f"{src} {m[src][ch]['peak']:.3g}" for src in m)
                  + f" {unit}; VDV " + " / ".join(f"{m[src][ch]['vdv']:.3g}" for src in m)
                  + (f"; linear error vs contact: peak {e[ch]['peak']:+.1%}, VDV {e[ch]['vdv']:+.1%}"
                     if e else ""))
        print("  airborne per wheel 1-4: " + ", ".join(f"{a:.3f}" for a in ps["airborne_s_per_wheel"])
              + " s; linear model " + (
                  "not judged (no contact run to judge it by)" if ps["linear_usable"] is None else
                  ("usable" if ps["linear_usable"] else "NOT usable")
                  + f" (usable: |error| <= {ps['linear_usable_threshold']:.0%} on "
                  + ", ".join(ps["excited_channels"]) + " and no lift-off)"))
    if not s["linear_model_valid"]:
        why = []
        if s["tensile_fraction_linear"] >= 1e-3:
            why.append("its tire forces would pull (tensile)")
        if (s["contact_loss_fraction"] or 0.0) >= 1e-3:
            why.append("the engine's tires lift off")
        # the assumption is judged, not the rms: say how far the rms went, so that a
        # small lift-off with agreeing spectra (a validity map's "holds") reads as such
        off = [abs(d["ratio_contact"] - 1) for d in s["channels"].values()
               if d.get("ratio_contact") is not None]
        rms = (f" (the contact run's band rms differs from the linear model's by up to "
               f"{max(off):.1%} here)" if off and not s.get("passages") else "")
        print("NOTE: the linear model's assumption fails here: " + " and ".join(why)
              + "; the contact-mode engine run is the truth, the bonded run and the analytic "
              "spectra assume the tires never leave the ground" + rms + ".")
    for line in seat_lines(s.get("seat")):
        print(line)
    passages = "".join(f", passage{i}.png/svg/csv" for i in range(1, len(s.get("passages", [])) + 1))
    print(f"engine: {s['steps_per_s']:.0f} steps/s; wrote {out}/: spectra.csv, summary.json, "
          f"terrain.npz, psd_comparison.png/svg, playback.html, scene.npz{passages}, "
          f"{MANIFEST_NAME}")


def seat_lines(seat: dict | None) -> list[str]:
    """The rollout table's seat lines (summary "seat"; none without a seat)."""
    if not seat:
        return []
    out = [f"seat {seat['name']!r} (occupant {seat['occupant']}; free travel +{1e3 * seat['travel_up_m']:g}"
           f"/-{1e3 * seat['travel_down_m']:g} mm; T_e {seat['exposure_h']:g} h):"]
    for mode, st in seat["runs"].items():
        up, dn = st["travel_up_pct_m"], st["travel_down_pct_m"]
        i, f = st["interface"], st["floor"]
        out.append(f"  {mode:8} travel peak +{1e3 * st['travel_peak_up_m']:.1f}/-"
                   f"{1e3 * st['travel_peak_down_m']:.1f} mm, p50/95/99 up "
                   + "/".join(f"{1e3 * x:.1f}" for x in up) + " down "
                   + "/".join(f"{1e3 * x:.1f}" for x in dn) + " mm; end-stop impacts "
                   f"{st['impacts']} ({st['impacts_per_h']:.3g}/h, largest {st['impact_peak_acc_m_s2']:.3g} m/s2); "
                   + (f"stick {st['stick_fraction']:.1%} (|v| < {1e3 * st['stick_threshold_m_s']:.2g} mm/s)"
                      if st["stick_threshold_m_s"] > 0 else "no friction"))
        out.append(f"  {'':8} interface / floor: Wk rms {i['rms']:.3f} / {f['rms']:.3f} m/s2, VDV "
                   f"{i['vdv']:.3g} / {f['vdv']:.3g}, MTVV {i['mtvv']:.3g} / {f['mtvv']:.3g}, crest "
                   f"{i['crest']:.3g} / {f['crest']:.3g}, A(8) {i['a8']:.3f} / {f['a8']:.3f} m/s2")
        out.append(f"  {'':8} {st['verdict']}")
    return out
