"""Design subcommands: ``skidder sensitivity`` (Table 5, Sobol) and ``skidder optimize``
(NSGA-II Pareto set, Eq. 20 compromise, Table 6)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.analytic import RMS_CHANNELS, RMS_KINDS, design_inputs
from skidder.analytic import FIELDS
from skidder.analytic import OAT_NAMES, PAPER_TABLE5, compare_table5, one_at_a_time, sobol

from ._common import (CLIError, add_band_arg, add_out_args, add_params_args, add_seed_arg,
                      add_terrain_args, band_from_args, bounded, bounded_int, speed_from_args,
                      terrain_from_args, to_json, write_atomic)
from skidder.bridge.io import out_dir, out_file

# Limits that protect the machine: what a run would allocate and compute, checked
# before it starts. A design evaluation holds n_freq (~200) complex 13x13 solves.
MAX_EVALUATIONS = 2_000_000    # optimize: pop x gen; ~1e4 per second here: minutes
MAX_POP = 20_000               # one generation's batch: pop x n_freq x 13 x 13 x 16 B ~ 10 GB
MAX_SOBOL_DESIGNS = 1_000_000  # sensitivity --global: n (d + 2)
MAX_BOOTSTRAP_VALUES = 50_000_000   # bootstrap x n x d resampled indices (8 B each)

DEFAULT_TRACK_MODEL = "paper-mean"   # why: skidder.analytic.design_inputs, docs/optimisation.md


def _add_input_args(p: argparse.ArgumentParser) -> None:
    """Vehicle, terrain and band options shared by both commands."""
    add_params_args(p, model=False)
    add_terrain_args(p, old_seed=False, track_default=DEFAULT_TRACK_MODEL)
    add_band_arg(p)


def register(sub) -> None:
    p = sub.add_parser(
        "sensitivity", help="rms accelerations under parameter variations (Table 5, Sobol)",
        description="One-at-a-time sensitivity of the six ride rms values (unweighted and "
        "ISO 2631-1 weighted z at the seat in m/s^2, theta and phi of the cab in rad/s^2) to "
        "the suspension parameters, each at nominal*(1 -/+ step), beside the paper's Table 5 "
        "with the agreement of each trend's sign. With --global: first-order and total Sobol "
        "indices over the paper's bounds of X = {k_y, k_z, k_t, c_z} (Sec. 6.1).")
    _add_input_args(p)
    p.add_argument("--step", type=bounded("step", 0, 0.99), default=0.5,
                   help="relative step of the one-at-a-time variations (default 0.5 = +-50 %%)")
    p.add_argument("--vary", nargs="+", default=list(OAT_NAMES), metavar="NAME",
                   help="parameters to vary (default " + " ".join(OAT_NAMES) + "); any field "
                   "of the parameter set")
    p.add_argument("--global", dest="global_", action="store_true",
                   help="also compute Sobol indices over the paper's bounds")
    p.add_argument("--n", type=bounded_int("n", 4, 2**20), default=None,
                   help="with --global: Sobol base sample size, a power of 2; n*(d+2) designs, "
                   f"at most {MAX_SOBOL_DESIGNS:g} (default 512)")
    add_seed_arg(p, "sampler", default=None, old=True,
                 help_extra="; with --global: the scrambled Sobol' sequence's (default 0)")
    p.add_argument("--bootstrap", type=bounded_int("bootstrap", 0, 10**6), default=None,
                   help="with --global: bootstrap resamples for 95 %% intervals of the indices, "
                   f"bootstrap x n x d <= {MAX_BOOTSTRAP_VALUES:g} (default 200; 0 none)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run_sensitivity)

    p = sub.add_parser(
        "optimize", help="NSGA-II Pareto optimisation of k_y, k_z, k_t, c_z (Eq. 20, Table 6)",
        description="Pareto set of the three weighted (or unweighted) rms accelerations over "
        "the paper's bounds of X = {k_y, k_z, k_t, c_z} by NSGA-II, the compromise of Eq. (20) "
        "with weights K1..K3 on objectives normalised by the nominal's, its confirmation by a "
        "local refinement (L-BFGS-B), and the rms rear suspension deflection of nominal and "
        "optimum. JSON in SI units (N/m, N.m/rad, N.s/m; m/s^2, rad/s^2; m).")
    _add_input_args(p)
    p.add_argument("--objective", choices=("weighted", "unweighted"), default="weighted",
                   help="weighted (ISO 2631-1 Wk, We) or unweighted rms (default weighted)")
    p.add_argument("--pop", type=bounded_int("pop", 4, MAX_POP), default=100,
                   help=f"population size, 4 .. {MAX_POP} (default 100); pop x gen <= "
                   f"{MAX_EVALUATIONS:g} evaluations")
    p.add_argument("--gen", type=bounded_int("gen", 1, MAX_EVALUATIONS), default=100,
                   help="number of generations in all, resumed ones included (default 100)")
    add_seed_arg(p, "sampler", old=True, help_extra="; NSGA-II's")
    p.add_argument("--weights", nargs=3, type=float, default=(0.6, 0.3, 0.1),
                   metavar=("K1", "K2", "K3"),
                   help="Eq. (20) weights of z, theta, phi, >= 0, sum 1 (default 0.6 0.3 0.1)")
    p.add_argument("--checkpoint", default=None, metavar="FILE",
                   help="write the run's state and every evaluated design to FILE after each "
                   "generation (a pickle: resume only your own files)")
    p.add_argument("--resume", action="store_true", help="continue the run in --checkpoint FILE")
    p.add_argument("--json", action="store_true", help="print JSON instead of a summary")
    add_out_args(p, writes="optimize.json", plot="the Pareto front figure pareto_front.png "
                 "(like Fig. 10)")
    p.add_argument("--confirm-engine", action="store_true",
                   help="rerun nominal and optimum through the MuJoCo twin as a campaign "
                   "(--engine-seeds heightfields, bonded and contact tires, on dask) and report "
                   "the paired rms changes with 95 %% intervals next to the analytic ones")
    p.add_argument("--engine-seeds", type=bounded_int("engine-seeds", 1, 1000), default=4,
                   help="terrain realisations for --confirm-engine, 1 .. 1000 (default 4; >= 2 "
                   "for an interval)")
    p.add_argument("--engine-duration-s", type=bounded("duration", 16, 3600, unit="s",
                                                       lo_open=False), default=300.0,
                   help="analysed seconds of each engine run, 16 .. 3600 (default 300)")
    p.add_argument("--seat", metavar="NAME", default=None,
                   help="the design question (issue 28): optimise the seat together with the "
                   "axle: NSGA-II over k_y, k_z, k_t, c_z and the seat's seat_k, seat_c on the "
                   "seat NAME (a shipped seat: " + ", ".join(analytic.SEATS) + ", or a seat "
                   "TOML file), objectives the seat-occupant interface's Wk-weighted rms and the "
                   "linear probability of being beyond an end-stop; the chosen design is the "
                   "front's lowest rms with that probability <= --stop-cap")
    p.add_argument("--stop-cap", type=bounded("stop-cap", 0, 1), default=None,
                   help="with --seat: the chosen design's largest fraction of time beyond a stop "
                   "(linear, Gaussian), in (0, 1) (default 0.05)")
    p.set_defaults(func=run_optimize)


# ----------------------------------------------------------------------------- checks
def _inputs(args):
    params = analytic.load_params(args.params or "table3")
    psd = terrain_from_args(args)
    speed = speed_from_args(args)
    band = band_from_args(args)
    inputs = design_inputs(params, psd, speed, track_model=args.track_model,
                           seed=args.terrain_seed, band_hz=band)
    settings = {"params": params.name, "params_source": params.source,
                "terrain": {"name": psd.name, "alpha": psd.alpha, "beta": psd.beta},
                "speed_kmh": speed * 3.6, "track_model": args.track_model,
                "terrain_seed": args.terrain_seed, "band_hz": list(band),
                "freq_grid": {"n_freq": int(inputs.freq_hz.size),
                              "rule": "design_grid: step 2 % of f, at most 0.15 Hz"},
                "units": {"rms": "z m/s^2 (seat), theta and phi rad/s^2 (cab)",
                          "speed_kmh": "km/h", "band_hz": "Hz", "alpha": "m^3 (G at 1 cycle/m)",
                          "design": "ky, kz N/m; kt N*m/rad; cz N*s/m",
                          "deflection": "m"}}
    return params, inputs, band, settings


def _pow2_below(n: int) -> int:
    return 1 << (n.bit_length() - 1)


# ----------------------------------------------------------------------------- sensitivity
def run_sensitivity(args) -> int:
    step = args.step
    if not (math.isfinite(step) and 0 < step < 1):
        raise CLIError(f"--step: {step!r} must be in (0, 1) (relative change)")
    for name in args.vary:
        if name not in FIELDS:
            raise CLIError(f"--vary: {name!r} is not a parameter (e.g. {', '.join(OAT_NAMES)})")
    if len(set(args.vary)) != len(args.vary):
        raise CLIError(f"--vary: {' '.join(args.vary)} repeats a parameter")
    given = [o for o in ("n", "sampler_seed", "bootstrap") if getattr(args, o) is not None]
    if given and not args.global_:
        raise CLIError(f"--{given[0].replace('_', '-')}: only used with --global (the Sobol "
                       "indices)")
    args.n = 512 if args.n is None else args.n
    args.sampler_seed = 0 if args.sampler_seed is None else args.sampler_seed
    args.bootstrap = 200 if args.bootstrap is None else args.bootstrap
    if args.global_:
        if args.n < 4 or args.n & (args.n - 1):
            raise CLIError(f"--n: {args.n!r} must be a power of 2, >= 4")
        d = 4
        if args.n * (d + 2) > MAX_SOBOL_DESIGNS:
            raise CLIError(f"--n: {args.n} gives {args.n * (d + 2):,} designs (n (d + 2), d = {d}); "
                           f"at most {MAX_SOBOL_DESIGNS:,}: --n {_pow2_below(MAX_SOBOL_DESIGNS // (d + 2))}")
        if args.bootstrap * args.n * d > MAX_BOOTSTRAP_VALUES:
            raise CLIError(f"--bootstrap: {args.bootstrap} x n {args.n} x d {d} = "
                           f"{args.bootstrap * args.n * d:,} resampled values; at most "
                           f"{MAX_BOOTSTRAP_VALUES:,}")
    params, inputs, band, settings = _inputs(args)
    table = one_at_a_time(params, inputs, names=args.vary, step=step, band_hz=band)
    agreement = compare_table5(table) if step == 0.5 else None
    glob = None
    if args.global_:
        glob = sobol(params, inputs, n=args.n, seed=args.sampler_seed, band_hz=band,
                     bootstrap=args.bootstrap)
    if args.json:
        out = {**settings, "one_at_a_time": table.as_dict(), "paper_table5": PAPER_TABLE5,
               "trend_agreement": agreement}
        if glob is not None:
            out["sobol"] = glob.as_dict()
        print(to_json(out))
        return 0
    _print_table(table, settings, agreement)
    if glob is not None:
        _print_sobol(glob)
    return 0


def _six(a) -> str:
    return "".join(f"{v:8.3f}" for v in np.ravel(a))


def _print_table(table, settings, agreement) -> None:
    print(f"one-at-a-time +-{table.step:.0%}, parameters {settings['params']}; terrain "
          f"{settings['terrain']['name']} at {settings['speed_kmh']:g} km/h, track model "
          f"{settings['track_model']}; band {settings['band_hz'][0]:g}-{settings['band_hz'][1]:g} Hz")
    if settings["track_model"] == DEFAULT_TRACK_MODEL:
        print(f"(track model {DEFAULT_TRACK_MODEL}: the expectation over Eq. 10's cross-slope "
              "draws; `skidder response` defaults to one seeded draw, --track-model paper, so "
              "its nominal rms differ slightly)")
    print("rms: z m/s^2 (seat; weighted Wk), theta and phi rad/s^2 (weighted We); "
          "[paper's Table 5 in brackets]")
    print(f"{'':12}{'unweighted':>24}{'weighted':>24}")
    print(f"{'':12}" + "".join(f"{c:>8}" for c in RMS_CHANNELS * 2))
    paper = PAPER_TABLE5 if table.step == 0.5 else {}
    print(f"{'nominal':12}{_six(table.nominal)}"
          + (f"   [{' '.join(f'{v:.2f}' for v in paper['nominal'])}]" if paper else ""))
    for i, n in enumerate(table.names):
        for j, sign in enumerate("-+"):
            vals = table.minus[i] if sign == "-" else table.plus[i]
            ref = (f"   [{' '.join(f'{v:.2f}' for v in paper[n][j])}]"
                   if n in paper else "")
            print(f"{n + ' ' + sign + f'{table.step:.0%}':12}{_six(vals)}{ref}")
    if agreement:
        print(f"trend signs agree with Table 5 in {agreement['agree']} of {agreement['total']} "
              f"cells; {agreement['agree_nonzero']} of {agreement['total_nonzero']} where the "
              "paper shows a trend")
        for n, d in agreement["parameters"].items():
            marks = " ".join(f"{'+' if o > 0 else '-' if o < 0 else '0'}"
                             f"{'' if ok else '!'}" for o, ok in zip(d["ours"], d["agree"]))
            print(f"  {n:4} ours {marks}   paper " + " ".join(
                '+' if s > 0 else '-' if s < 0 else '0' for s in d["paper"]))


def _print_sobol(glob) -> None:
    print(f"Sobol indices (n = {glob.n}, {glob.n_evaluations} designs, seed {glob.seed}) over "
          + ", ".join(f"{n} {lo / 1e3:g}-{hi / 1e3:g} k" for n, (lo, hi) in zip(glob.names, glob.bounds)))
    cols = [f"{k[0]}{c}" for k in RMS_KINDS for c in RMS_CHANNELS]
    print(f"{'':8}" + "".join(f"{c:>15}" for c in cols) + "   (S1 / ST)")
    for i, n in enumerate(glob.names):
        print(f"{n:8}" + "".join(f"{glob.first[i].ravel()[j]:7.3f}/{glob.total[i].ravel()[j]:<7.3f}"
                                 for j in range(6)))


# ----------------------------------------------------------------------------- optimize
def run_optimize(args) -> int:
    from skidder.bridge.studies import OptimizeError, check_weights, optimize

    if getattr(args, "seat", None) is not None:
        return run_seat_optimize(args)
    if getattr(args, "stop_cap", None) is not None:
        raise CLIError("--stop-cap: needs --seat NAME (it caps the seat's end-stop probability)")

    pop, gen, seed = args.pop, args.gen, args.sampler_seed
    if pop * gen > MAX_EVALUATIONS:
        raise CLIError(f"--pop {pop} x --gen {gen} = {pop * gen:,} evaluations; at most "
                       f"{MAX_EVALUATIONS:,} (about {MAX_EVALUATIONS / 1e4 / 60:.0f} min here)")
    try:
        weights = check_weights(args.weights)
    except OptimizeError as exc:
        raise CLIError("--" + str(exc)) from None
    checkpoint = Path(args.checkpoint) if args.checkpoint is not None else None
    if args.resume and checkpoint is None:
        raise CLIError("--resume: needs --checkpoint FILE")
    if checkpoint is not None and not checkpoint.is_dir():     # a folder: out_file says so
        if args.resume and not checkpoint.is_file():
            raise CLIError(f"--checkpoint: {str(checkpoint)!r} does not exist (nothing to resume)")
        if not args.resume and checkpoint.exists():
            raise CLIError(f"--checkpoint: {str(checkpoint)!r} exists; add --resume to continue "
                           "it, or remove it")
    if checkpoint is not None:
        # --resume names the file as this run's own: a killed run never wrote its manifest
        out_file("--checkpoint", checkpoint, force=args.force or args.resume)
    if args.plot and args.out is None:
        raise CLIError("--plot: needs --out DIR for the figure")
    folder = (out_dir("--out", args.out, files=("optimize.json", "pareto_front.png"), force=args.force)
              if args.out is not None else None)
    params, inputs, band, settings = _inputs(args)

    progress = None
    if sys.stderr.isatty():
        def progress(done, total, ev):
            if done % 10 == 0 or done == total:
                print(f"\rgeneration {done}/{total}, {len(ev.cache)} designs", end="",
                      file=sys.stderr, flush=True)
    try:
        res = optimize(params, inputs, objective=args.objective, pop=pop, gen=gen, seed=seed,
                       weights=weights, band_hz=band, checkpoint=checkpoint,
                       resume=args.resume, progress=progress)
    finally:
        if progress is not None:
            print(file=sys.stderr)
    out = {**res.as_dict(), **settings}
    if args.confirm_engine:
        from skidder.bridge.campaign import confirm_designs
        out["engine"] = confirm_designs(params, res, terrain_from_args(args),
                                        [speed_from_args(args) * 3.6],
                                        seeds=args.engine_seeds, duration_s=args.engine_duration_s,
                                        campaign_seed=args.terrain_seed,
                                        track_model=args.track_model)
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        if args.plot:
            path = folder / "pareto_front.png"
            pareto_figure(res, path)
            out["figure"] = str(path)
        # strict: an engine interval from one seed is null (NaN is not JSON)
        write_atomic(folder / "optimize.json", to_json(out) + "\n")
    if args.json:
        print(to_json(out))
        return 0
    _print_optimum(res, settings)
    if "engine" in out:
        e = out["engine"]
        print(f"engine twin ({e['seeds']} heightfields x {e['duration_s']:g} s, campaign seed "
              f"{e['seed']}): change nominal -> optimum, paired over seeds [95 % CI]")
        for cell in e["cells"]:
            print(f"  {cell['terrain']} {cell['speed_kmh']:g} km/h")
            for kind in RMS_KINDS:
                for c in RMS_CHANNELS:
                    d = cell["change"][kind][c]
                    print(f"    {kind:10} {c:6} " + "   ".join(
                        f"{src} {d[src]['mean']:+.1%} [{_pct(d[src]['lo'])}, {_pct(d[src]['hi'])}]"
                        for src in ("analytic", "bonded", "contact") if d[src]["n"]))
    return 0


def _print_optimum(res, settings) -> None:
    units = {"ky": 1e3, "kz": 1e3, "kt": 1e3, "cz": 1e3}
    print(f"NSGA-II {res.pop} x {res.gen} (seed {res.seed}), {len(res.archive_X)} designs; "
          f"{res.objective} rms; parameters {settings['params']}, track model "
          f"{settings['track_model']}; front of {len(res.front_X)}")
    print("design (kN/m, kN.m/rad, kN.s/m): " + ", ".join(
        f"{n} {x / units.get(n, 1):.1f}" for n, x in zip(res.names, res.compromise_X))
          + "   [nominal " + ", ".join(f"{x / units.get(n, 1):.1f}"
                                         for n, x in zip(res.names, res.nominal_X)) + "]")
    print(f"Eq. (20) weights {res.weights}, objectives normalised by the nominal's: "
          f"F = {res.compromise_J:.4f} (nominal 1)")
    print(f"{'':10}{'nominal':>10}{'optimum':>10}{'change':>9}")
    for c, a, b in zip(RMS_CHANNELS, res.nominal_F, res.compromise_F):
        print(f"{c:10}{a:10.3f}{b:10.3f}{(b / a - 1):9.1%}")
    print(f"local refinement (L-BFGS-B): F = {res.refined_J:.4f}; NSGA-II point within "
          f"{res.confirm_rel:.2%} ({'confirmed' if res.confirmed else 'NOT confirmed'} at 1 %)")
    print(f"rms rear suspension deflection: nominal {res.deflection_nominal_m * 100:.2f} cm, "
          f"optimum {res.deflection_optimum_m * 100:.2f} cm (paper: 4.0 and 4.8 cm)")


def pareto_figure(res, path) -> None:
    """Pairwise views of the Pareto front (like Fig. 10), nominal and optimum marked."""
    from skidder import viz
    from skidder.bridge.display import save_figure

    unit = {"z": "m/s²", "theta": "rad/s²", "phi": "rad/s²"}
    label = {"z": "z", "theta": "θ", "phi": "φ"}
    w = "weighted " if res.objective == "weighted" else ""
    names = [f"{w}rms {label[c]} ({unit[c]})" for c in RMS_CHANNELS]
    order = [RMS_CHANNELS.index(c) for c in ("z", "theta", "phi")]
    pairs = [(order[0], order[2]), (order[0], order[1]), (order[2], order[1])]   # as Fig. 10
    F = np.vstack([res.front_F, res.compromise_F])
    save_figure(viz.plot_pareto(F, names, highlight=len(F) - 1, pairs=pairs,
                                reference=res.nominal_F, highlight_label="Eq. (20) optimum"), path)


def _pct(v) -> str:
    """A signed percentage, or '—' where there is none (an interval from one seed)."""
    return "—" if v is None or v != v else f"{v:+.1%}"


# ----------------------------------------------------------------------------- optimize --seat
def run_seat_optimize(args) -> int:
    """``skidder optimize --seat NAME``: the seat with the axle (bridge.studies.optimize_seat)."""
    from skidder.bridge.studies import DEFAULT_STOP_CAP, optimize_seat

    pop, gen, seed = args.pop, args.gen, args.sampler_seed
    for flag, on in (("--checkpoint", args.checkpoint is not None), ("--resume", args.resume),
                     ("--confirm-engine", args.confirm_engine)):
        if on:
            raise CLIError(f"{flag}: not available with --seat (the seat study has no checkpoint, "
                           "and the engine has no seat yet)")
    if args.objective != "weighted":
        raise CLIError(f"--objective: {args.objective!r} with --seat; the seat study's objective "
                       "is the interface's weighted rms (weighted)")
    if pop * gen > MAX_EVALUATIONS:
        raise CLIError(f"--pop {pop} x --gen {gen} = {pop * gen:,} evaluations; at most "
                       f"{MAX_EVALUATIONS:,}")
    if args.plot and args.out is None:
        raise CLIError("--plot: needs --out DIR for the figure")
    seat = analytic.seat_from_table(args.seat, where="--seat")
    if seat is None:
        raise CLIError("--seat: 'none' has nothing to optimise; expected a seat (e.g. suspension)")
    folder = (out_dir("--out", args.out, files=("optimize.json", "pareto_front.png"), force=args.force)
              if args.out is not None else None)
    params, inputs, band, settings = _inputs(args)
    params = params.replace(seat=seat)
    cap = DEFAULT_STOP_CAP if args.stop_cap is None else float(args.stop_cap)
    if cap >= 1:
        raise CLIError(f"--stop-cap: {cap:g} must be below 1 (a fraction of time; 1 caps nothing)")
    res = optimize_seat(params, inputs, pop=pop, gen=gen, seed=seed, stop_cap=cap, band_hz=band)
    settings["units"]["design"] = "ky, kz N/m; kt N*m/rad; cz N*s/m; seat_k N/m; seat_c N*s/m"
    settings["units"]["objectives"] = "interface_z_weighted m/s^2 (Wk); stop_fraction 1"
    out = {**res.as_dict(), "seat": {"name": seat.name, "occupant": seat.occupant,
                                      "travel_up_m": seat.travel_up_m,
                                      "travel_down_m": seat.travel_down_m}, **settings}
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        if args.plot:
            from skidder import viz
            from skidder.bridge.display import save_figure
            path = folder / "pareto_front.png"
            F = np.vstack([res.front_F, [res.chosen["interface_z_weighted"],
                                         res.chosen["stop_fraction"]]])
            ref = np.array([res.nominal["interface_z_weighted"], res.nominal["stop_fraction"]])
            save_figure(viz.plot_pareto(F, ["interface weighted rms z (m/s²)",
                                            "P(beyond an end-stop)"], highlight=len(F) - 1,
                                        reference=ref, highlight_label="chosen",
                                        title=f"seat {seat.name!r} with the axle"), path)
            out["figure"] = str(path)
        write_atomic(folder / "optimize.json", to_json(out) + "\n")
    if args.json:
        print(to_json(out))
        return 0
    scale = {"ky": 1e3, "kz": 1e3, "kt": 1e3, "cz": 1e3, "seat_k": 1e3, "seat_c": 1e3}
    print(f"NSGA-II {pop} x {gen} (seed {seed}), {res.archive_n} designs; seat {seat.name!r} on "
          f"{settings['params']}, {settings['terrain']['name']} {settings['speed_kmh']:g} km/h, "
          f"track model {settings['track_model']}; front of {len(res.front_X)}")
    print(f"rule: {res.rule}")
    print("design (kN/m, kN.m/rad, kN.s/m): " + ", ".join(
        f"{n} {x / scale.get(n, 1):.2f}" for n, x in zip(res.names, res.chosen_X))
          + "   [nominal " + ", ".join(f"{x / scale.get(n, 1):.2f}"
                                         for n, x in zip(res.names, res.nominal_X)) + "]")
    print(f"{'':34}{'nominal':>10}{'chosen':>10}")
    for key, label, fmt in (("interface_z_weighted", "interface weighted z (m/s2)", "{:10.3f}"),
                            ("floor_z_weighted", "floor weighted z (m/s2)", "{:10.3f}"),
                            ("a8_eu_interface", "A(8) EU at the operator (m/s2)", "{:10.3f}"),
                            ("travel_rms_m", "travel rms (mm)", "{:10.1f}"),
                            ("stop_fraction", "P(beyond a stop)", "{:10.3f}"),
                            ("stop_crossings_per_h", "stop crossings per hour", "{:10.0f}")):
        k = 1e3 if key == "travel_rms_m" else 1.0
        print(f"{label:34}" + fmt.format(res.nominal[key] * k) + fmt.format(res.chosen[key] * k))
    return 0
