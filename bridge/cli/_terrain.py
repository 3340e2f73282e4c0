"""``skidder terrain FILE``: a measured surface's spectra, fit, ISO 8608 class and
coherence; ``skidder terrain export``: the heightfield a rollout drives over, as OpenCRG.
docs/terrain-files.md."""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.bridge.io import out_dir, out_file, staged_folder, to_json, write_atomic
from skidder.bridge.scenario import DEFAULT_DURATION_S, MAX_DURATION_S, MIN_DURATION_S
from skidder.bridge.terrain import CRG_FORMATS, read_profile

from ._common import (CLIError, add_force_arg, add_params_args, add_terrain_args, bounded)
from ._rollout import _ObstacleAction, _obstacle_spec

ANALYSIS_FILES = ("terrain.json", "terrain_psd.csv")
FIGURES = ("terrain_psd.png", "terrain_psd.svg")
# a half-track the vehicle could have: a lawn tractor's 0.3 m to a mining truck's 4 m
HALF_TRACK_M = (0.1, 5.0)
EXPORT_ONLY = ("terrain", "alpha", "beta", "obstacle", "format", "duration_s", "speed_kmh",
               "terrain_seed", "track_model", "crg")
ANALYSIS_ONLY = ("half_track_m", "band", "plot", "out")


def register(sub) -> None:
    p = sub.add_parser(
        "terrain", help="a measured surface (.crg, .csv): PSDs, fit, ISO 8608 class, coherence; "
        "`terrain export`: a rollout's heightfield as OpenCRG",
        description="skidder terrain FILE: read an OpenCRG file (through ASAM's C API, its "
        "modifiers and options applied) or a two-track CSV profile (distance_m,left_m,right_m; "
        "m or mm), take the wheel tracks along the reference line at +-the half-track, and "
        "give each track's displacement PSD in spatial frequency (Welch, Hann, 75 % overlap, "
        "95 % chi-square band), the fitted G(n) = alpha n^-beta with its 95 % interval, the "
        "ISO 8608 class (G_d(n0) at n0 = 0.1 cycles/m, w = 2), the coherence between the tracks "
        "against the paper's Eq. 10 (paper-mean) and the isotropic model, and the rms. "
        "skidder terrain export [--terrain ... --obstacle ...] --crg FILE.crg: the heightfield "
        "`skidder rollout` with the same options drives over, as an OpenCRG file (world x = u, "
        "y = v). docs/terrain-files.md")
    p.add_argument("file", metavar="FILE|export", help="a .crg or .csv terrain file, or `export`")
    p.add_argument("--half-track-m", type=bounded("half-track", *HALF_TRACK_M, unit="m",
                                                  lo_open=False), default=None,
                   help=f"half of the wheel track, m, {HALF_TRACK_M[0]:g} .. {HALF_TRACK_M[1]:g}: "
                   "the wheel tracks at +-it (default: --params' T, the half-track the engine uses)")
    add_params_args(p)
    p.add_argument("--band", nargs=2, type=bounded("band", 1e-4, 100, unit="cycles/m"),
                   default=None, metavar=("LO", "HI"),
                   help="fit band, cycles/m (default ISO 8608's 0.011-2.83 cut to what the file "
                   "carries: 4 Welch segments, 4 samples per wavelength at the top)")
    p.add_argument("--plot", action="store_true", help="also write terrain_psd.png/svg into --out DIR")
    p.add_argument("--json", action="store_true", help="print the summary JSON instead of a table")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write terrain.json and terrain_psd.csv (and with --plot the figures) "
                   "into DIR")
    add_force_arg(p)
    g = p.add_argument_group("export (skidder terrain export), as skidder rollout")
    add_terrain_args(g)
    g.add_argument("--duration-s", type=bounded("duration", MIN_DURATION_S, MAX_DURATION_S, unit="s",
                                                lo_open=False), default=None,
                   help=f"analysed duration after the lead-in, s, {MIN_DURATION_S:g} .. "
                   f"{MAX_DURATION_S:g} (default {DEFAULT_DURATION_S:g})")
    g.add_argument("--obstacle", action=_ObstacleAction, type=_obstacle_spec, default=[],
                   metavar="SPEC", help="a discrete obstacle, as skidder rollout's (repeatable)")
    g.add_argument("--crg", metavar="FILE.crg", default=None,
                   help="the OpenCRG file to write (default skidder-terrain.crg)")
    g.add_argument("--format", choices=CRG_FORMATS, default=None,
                   help="OpenCRG data format: KRBI (binary float32, default), KDBI (float64), "
                   "LRFI, LDFI (text)")
    p.set_defaults(func=run_terrain)


def _given(args, names, defaults) -> list[str]:
    return [f"--{n.replace('_', '-')}" for n in names
            if getattr(args, n, None) not in (defaults.get(n), [], False)]


def run_terrain(args) -> int:
    defaults = {"duration_s": None, "format": None, "crg": None, "out": None, "terrain": None, "alpha": None, "beta": None,
                "half_track_m": None, "band": None, "plot": False, "speed_kmh": 5.0,
                "terrain_seed": 0, "track_model": "paper"}
    if args.file == "export":
        wrong = _given(args, ANALYSIS_ONLY, defaults)
        if wrong:
            raise CLIError(f"export: {wrong[0]} is an analysis option; expected the rollout's "
                           "terrain options (--terrain, --obstacle, ...)")
        return run_export(args)
    wrong = _given(args, EXPORT_ONLY, defaults)
    if wrong:
        raise CLIError(f"{wrong[0]}: an export option; `skidder terrain export {wrong[0]} ...` "
                       "writes a terrain, `skidder terrain FILE` analyses one")
    return run_analysis(args)


# --------------------------------------------------------------------------
# analysis
# --------------------------------------------------------------------------

def _half_track(args) -> tuple[float, str]:
    if args.half_track_m is not None:
        return float(args.half_track_m), "--half-track-m"
    p = analytic.load_params(args.params or "table3")
    return float(p.T), f"--params {p.name}: T"


def run_analysis(args) -> int:
    if args.plot and args.out is None:
        raise CLIError("--plot: needs --out DIR (the folder the figures go into)")
    if args.band is not None and not args.band[0] < args.band[1]:
        raise CLIError(f"--band: {args.band[0]:g} {args.band[1]:g} cycles/m; expected LO < HI")
    files = ANALYSIS_FILES + (FIGURES if args.plot else ())
    out = out_dir("--out", args.out, files=files, force=args.force) if args.out else None
    T, t_from = _half_track(args)
    prof = read_profile(args.file, half_track_m=T)
    band = None if args.band is None else tuple(float(b) for b in args.band)
    res = analytic.analyse_profile(prof.z_m, prof.dx_m, tracks=prof.tracks,
                                   half_track_m=T if len(prof.tracks) == 2 else None,
                                   band_cpm=band, where=args.file)
    summary = {"file": prof.as_dict(), "half_track_m": T, "half_track_from": t_from,
               "analysis": res.as_dict(),
               "units": {"psd": "m^3 (one-sided, per cycles/m)", "n": "cycles/m",
                         "alpha": "m^3 (G at 1 cycle/m)", "beta": "1", "rms": "m",
                         "gd_n0": "m^3 (ISO 8608, n0 = 0.1 cycles/m, w = 2)"}}
    if out is not None:
        with staged_folder(out) as stage:
            write_atomic(stage / "terrain.json", to_json(summary) + "\n")
            write_atomic(stage / "terrain_psd.csv", _spectra_csv(res))
            if args.plot:
                _figures(res, prof, stage)
    if args.json:
        print(to_json(summary))
    else:
        _print_table(res, prof, T, t_from, out)
    return 0


def _spectra_csv(res) -> str:
    s = res.spectrum
    cols = ["n_cpm"] + [f"psd_{t}_m3" for t in res.tracks] + ["band_lo_factor", "band_hi_factor"]
    data = [s.n_cpm] + [s.psd_m3[:, i] for i in range(s.psd_m3.shape[1])]
    data += [np.full(s.n_cpm.shape, s.band[0]), np.full(s.n_cpm.shape, s.band[1])]
    if res.coherence is not None:
        c = res.coherence
        cols += ["coherence", "coherence_lo", "coherence_hi"] + [f"model_{k}" for k in c.models]
        data += [c.msc, c.lo, c.hi] + list(c.models.values())
    rows = "\n".join(",".join(f"{v:.8g}" for v in r) for r in np.column_stack(data))
    return ",".join(cols) + "\n" + rows + "\n"


def _figures(res, prof, stage: Path) -> None:
    from skidder import viz
    from skidder.bridge.display import save_figures
    s = res.spectrum
    coh = None
    if res.coherence is not None:
        c = res.coherence
        coh = (c.n_cpm, c.msc, c.lo, c.hi, c.models)
    fig = viz.plot_profile_spectra(s.n_cpm, s.psd_m3, *s.band, tracks=res.tracks,
                                   fits=[(f.alpha, f.beta, *f.band_cpm) for f in res.fits],
                                   coherence=coh, title=Path(prof.path).name)
    save_figures(fig, [stage / f for f in FIGURES])


def _print_table(res, prof, T, t_from, out) -> None:
    s = res.spectrum
    print(f"{prof.path}: {prof.kind}, {res.plan.length_m:.1f} m at {prof.dx_m * 1e3:.4g} mm"
          + (f"; wheel tracks at v = +-{T:.4g} m ({t_from})" if prof.kind == "crg" else ""))
    print(f"Welch: {s.segment_m:.4g} m segments ({1 / s.segment_m:.3g} cycles/m), {s.n_segments} "
          f"at 75 % overlap, nu = {s.dof:.1f}, 95 % band x[{s.band[0]:.2f}, {s.band[1]:.2f}]; "
          f"detrend: {s.detrend}")
    print(f"{'track':<6} {'rms m':>9} {'alpha m^3':>11} {'95 % interval':>23} {'beta':>7} "
          f"{'95 % interval':>17} {'Gd(n0) m^3':>11} {'class':>6}")
    for t, r, f, c in zip(res.tracks, res.rms_m, res.fits, res.classes):
        cls = c.iso_class if c.class_ci[0] == c.class_ci[1] else f"{c.iso_class} ({c.class_ci[0]}-{c.class_ci[1]})"
        print(f"{t:<6} {r:9.4g} {f.alpha:11.4g} [{f.alpha_ci[0]:9.4g}, {f.alpha_ci[1]:9.4g}] "
              f"{f.beta:7.4f} [{f.beta_ci[0]:7.4f}, {f.beta_ci[1]:7.4f}] {c.gd_n0:11.4g} {cls:>6}")
    f0 = res.fits[0]
    print(f"fit band {f0.band_cpm[0]:.4g}-{f0.band_cpm[1]:.4g} cycles/m ({f0.n_bins} bins); ISO 8608 "
          f"class from G_d(n0) with w = 2 over {res.classes[0].band_cpm[0]:.4g}-"
          f"{res.classes[0].band_cpm[1]:.4g} cycles/m")
    c = res.coherence
    if c is not None:
        parts = ", ".join(f"{k}: {100 * c.inside[k]:.0f} % of bins in band, z rms {c.z_rms[k]:.2f}"
                          for k in c.models)
        print(f"coherence (tracks {c.track_m:.4g} m apart) against {parts}; closest: {c.best}")
    if out is not None:
        print(f"written to {out}")


# --------------------------------------------------------------------------
# export
# --------------------------------------------------------------------------

def export_heightfield(args):
    """The Scenario the rollout's options describe, and the heightfield its wheels roll on
    (before the disc tire's effective profile: the ground itself)."""
    import dataclasses

    from skidder.bridge.scenario import DEFAULT_DT_S, RECORD_S
    from skidder.bridge.studies import scenario_heightfield

    from ._rollout import scenario_from_args
    ns = argparse.Namespace(**vars(args))
    ns.duration_s = DEFAULT_DURATION_S if args.duration_s is None else args.duration_s
    ns.record_s, ns.dt_s, ns.tires, ns.elements = None, DEFAULT_DT_S, "bonded", "linear"
    ns.tire_shape = "disc" if args.obstacle else "point"     # as rollout accepts them
    ns.record_s = min(RECORD_S, ns.duration_s)
    scenario = scenario_from_args(ns)
    ground = dataclasses.replace(scenario, tire_shape="point")
    return scenario, scenario_heightfield(ground)


def _unrolled(hf, scenario) -> tuple[np.ndarray, float]:
    """(ny, nx) grid over the whole run: a wrapped terrain (one period held, repeated past
    it) laid out along the run's length; and its first x, m."""
    if hf.wrap is None:       # whole (a windowed terrain's every column, from its source)
        return hf.columns(0, hf.n_columns), hf.x0_m
    p = scenario.params
    x_end = (hf.ramp_end_m + scenario.speed_mps * (hf.lead_settle_s + scenario.duration_s)
             + p.WB1 + p.WB2 + 4.0)
    n = int(math.ceil((x_end - hf.x0_m) / hf.dx_m)) + 1
    u = hf._wrap_u(np.arange(n, dtype=float))
    return hf.z_m[:, np.rint(u).astype(int)], hf.x0_m


MAX_EXPORT_CELLS = 40_000_000     # float32 KRBI: 160 MB on disk, ~1 GB of temporaries


def run_export(args) -> int:
    from skidder.bridge.terrain import write_crg

    path = out_file("--crg", args.crg or "skidder-terrain.crg", suffixes=(".crg",), force=args.force)
    scenario, hf = export_heightfield(args)
    ny = hf.z_m.shape[0]
    if hf.wrap is not None:
        cells = ny * (scenario.speed_mps * (scenario.duration_s + 40) + 20) / hf.dx_m
        if cells > MAX_EXPORT_CELLS:
            raise CLIError(f"--duration-s: the whole run's grid would have {cells:.3g} cells; at "
                           f"most {MAX_EXPORT_CELLS:.3g} go into one file: export a shorter run")
    z, x0 = _unrolled(hf, scenario)
    fmt = args.format or "KRBI"
    s = scenario
    comment = ["skidder terrain export: the heightfield skidder rollout drives over",
               f"terrain {s.terrain} alpha {s.alpha:.6g} m^3 beta {s.beta:.6g}",
               f"terrain seed {s.seed} track model {s.track_model}",
               f"speed {s.speed_mps:.6g} m/s duration {s.duration_s:g} s",
               f"params {s.params_name} half track {hf.half_track_m:.6g} m",
               "world x = u, y = v (empty $ROAD_CRG_MODS: kept in place)"]
    comment += [f"obstacle {o}" for o in s.obstacles]
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=".~crg-") as tmp:
        tmp_file = Path(tmp) / "terrain.crg"
        write_crg(tmp_file, z.T, u0_m=x0, du_m=hf.dx_m, v_m=hf.y_m, fmt=fmt, comment=comment)
        write_atomic(path, tmp_file.read_bytes())
    summary = {"file": str(path), "format": fmt, "grid": {"nu": int(z.shape[1]), "nv": int(ny),
               "du_m": hf.dx_m, "u0_m": x0, "v_m": hf.y_m.tolist()},
               "half_track_m": hf.half_track_m, "scenario": s.to_dict(), "scenario_key": s.key}
    if args.json:
        print(to_json(summary))
    else:
        print(f"{path}: OpenCRG {fmt}, {z.shape[1]} x {ny} ({(z.shape[1] - 1) * hf.dx_m:.1f} m at "
              f"{hf.dx_m * 1e3:.4g} mm, v = {', '.join(f'{v:+.4g}' for v in hf.y_m)} m); "
              f"wheel tracks at v = +-{hf.half_track_m:.4g} m")
    return 0
