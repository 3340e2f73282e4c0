"""Measured-record subcommands: ``skidder exposure``, ``skidder identify`` (docs/records.md).

Records are the six cab accelerometers of the paper's Fig. 5 (CSV or .npz, m/s²,
gravity removed). Everything is computed before anything is written; files are
written atomically, so a failed analysis leaves no partial output behind.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from skidder import analytic
from skidder.analytic import load_params, model3
from skidder.bridge.io import out_dir, out_file

from ._common import file_terrain, terrain_file_from_args
from ._common import (KMH, CLIError, add_band_arg, add_force_arg, add_out_args, add_terrain_args, bounded,
                      bounded_int, speed_from_args, terrain_from_args, to_json, warn_deprecated,
                      write_atomic)

MIN_RECORD_S = 16.0    # two 8 s Welch segments: what exposure and identify need by default

PLOT_FMIN_HZ = 0.25


def _add_record_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--map", metavar="TOML", default=None,
                   help="column map: other column names, units, a time column or a sample "
                   "rate, columns to ignore (docs/records.md)")
    p.add_argument("--fs-hz", type=float, default=None,
                   help="sample rate, Hz, for a record without a time column (or checked "
                   "against it)")
    p.add_argument("--units", choices=tuple(analytic.UNITS), default=None,
                   help="unit of every accelerometer column (default m/s^2)")
    p.add_argument("--remove-mean", action="store_true",
                   help="subtract each channel's mean (e.g. gravity left in); the means are "
                   "reported")
    p.add_argument("--resolution-hz", type=float, default=0.125,
                   help="Welch frequency resolution, Hz (default 0.125: 8 s segments)")
    p.add_argument("--overlap", type=float, default=0.75,
                   help="Welch segment overlap, fraction (default 0.75)")


def register(sub) -> None:
    p = sub.add_parser(
        "exposure", help="ISO 2631-1 exposure of one or two accelerometer records (Table 2)",
        description="Seat and cab vibration of a cab-accelerometer record (Fig. 5): "
        "Eq. (6) pitch and roll, Eq. (7) seat fore-aft and lateral, z at the seat base; "
        "Welch PSDs; unweighted and ISO 2631-1 weighted rms over the band (Wd x, y; "
        "Wk z; We pitch, roll), VDV, MTVV, crest factor, a_v (Eq. 18), A(8) by Eq. (19) "
        "and by the EU directive, and the EU class. Two files: side by side with the "
        "change in percent (B against A). m/s^2, rad/s^2.")
    p.add_argument("files", nargs="+", metavar="FILE", help="one or two records (.csv, .npz)")
    geo = p.add_mutually_exclusive_group()
    geo.add_argument("--geometry", metavar="TOML", default=None,
                     help="instrument geometry file: B, L, seat_height, lx, ly in m")
    geo.add_argument("--params", metavar="P", default=None,
                     help="take the geometry from a parameter set (default table3)")
    _add_record_args(p)
    add_band_arg(p)
    p.add_argument("--exposure-h", type=bounded("exposure", 0, 24, unit="h",
                                                why="a daily exposure"), default=4.0,
                   help="daily exposure duration T_e, hours, in (0, 24] (default 4, as the paper)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_out_args(p, writes="exposure.json", plot="the PSD figure exposure_psd.png",
                 old_plot="dir")
    p.set_defaults(func=run_exposure)

    p = sub.add_parser(
        "identify", help="terrain roughness G(n) = alpha n^-beta from an unsuspended record",
        description="Terrain identification of the paper's Sec. 4.1: the record's Eq. (16) "
        "vertical at the cg and Eq. (6) pitch and roll PSDs against the 3-DOF model's, "
        "G(n_k) per frequency by Eq. (15) at N frequencies over the band, then the power "
        "regression of Eq. (17). alpha in m^3 (G at 1 cycle/m), n in cycles/m.")
    p.add_argument("file", metavar="FILE", help="record of the unsuspended vehicle (.csv, .npz)")
    p.add_argument("--params", metavar="P", default="table3-unsuspended",
                   help="3-DOF parameter set with the instrument geometry (default "
                   "table3-unsuspended)")
    _add_record_args(p)
    p.add_argument("--speed-kmh", type=bounded("speed", 0, 200, unit="km/h"), default=None,
                   help="forward speed of the record, km/h (default: the speed the record "
                   "states in its meta data, else 5)")
    p.add_argument("--n-freq", type=bounded_int("n-freq", 3, 10_000), default=150,
                   help="number of frequencies, 3 .. 10000 (default 150)")
    add_band_arg(p, default=(0.375, 25.0), what="identification band")
    p.add_argument("--track-model", choices=analytic.ID_TRACK_MODELS, default="paper-mean",
                   help="left/right relation of the model input (default paper-mean, the "
                   "expectation of Eq. 10's draws)")
    p.add_argument("--pointwise", action="store_true",
                   help="compare the model PSD pointwise, not as the Welch estimate sees it")
    p.add_argument("--json", action="store_true", help="print JSON instead of a summary")
    add_out_args(p, writes="identify.json", plot="the Fig. 6-like figure identification.png",
                 old_plot="file")
    p.set_defaults(func=run_identify)

    p = sub.add_parser(
        "record", help="write an accelerometer record from an engine rollout (a stand-in "
        "for the field)",
        description="Roll the MuJoCo twin over a synthesised heightfield at constant speed "
        "and write the six cab accelerometers of Fig. 5 (gravity removed, m/s^2) of the "
        "analysed window as a record for `skidder exposure` and `skidder identify`.")
    p.add_argument("--model", choices=("3dof", "13dof"), default=None,
                   help="unsuspended (3dof) or suspended (13dof) vehicle (default: the one "
                   "--params describes, else 13dof, as every command; `skidder identify` "
                   "needs a 3dof record)")
    p.add_argument("--params", metavar="P", default=None,
                   help="parameter set (default table3, or table3-unsuspended for 3dof)")
    p.add_argument("--tires", choices=("contact", "bonded"), default="contact",
                   help="one-sided contact as in the field (default) or bonded (held closed, "
                   "the linear model's assumption)")
    add_terrain_args(p)
    p.add_argument("--duration-s", type=bounded("duration", MIN_RECORD_S, 3600, unit="s",
                                                lo_open=False,
                                                why="two 8 s Welch segments at least"),
                   default=300.0, help=f"analysed duration, s, {MIN_RECORD_S:g} .. 3600 "
                   "(default 300), after the engine's lead-in")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("--csv", metavar="FILE", default=None,
                     help="write the record as CSV (a .csv name)")
    out.add_argument("--npz", metavar="FILE", default=None,
                     help="write the record as .npz (a .npz name)")
    add_force_arg(p)
    p.set_defaults(func=run_record)


def _column_map(args):
    cmap = analytic.load_column_map(args.map) if args.map else None
    return cmap


def _read(path, args) -> analytic.Record:
    return analytic.read_record(path, column_map=_column_map(args), fs_hz=args.fs_hz,
                           units=args.units, remove_mean=args.remove_mean)


def _geometry(args) -> analytic.Geometry:
    if args.geometry:
        return analytic.load_geometry(args.geometry)
    return analytic.geometry_from_params(load_params(args.params or "table3"))


def _positive(value, option):
    if not (np.isfinite(value) and value > 0):
        raise CLIError(f"{option}: {value!r} must be finite and > 0")
    return float(value)


def _outputs(args, json_name: str, figure: str, *, legacy_plot: str):
    """(json file or None, figure file or None, folder to create or None), checked first.

    New: --out DIR [--plot]. Old, for one release: --out FILE.json, and --plot DIR
    (exposure) or --plot FILE (identify)."""
    json_path = fig = folder = None
    if args.out is not None and Path(args.out).suffix.lower() == ".json":
        warn_deprecated(args, "--out FILE.json", f"--out DIR (writes DIR/{json_name})")
        json_path = out_file("--out", args.out, force=args.force)
    elif args.out is not None:
        folder = out_dir("--out", args.out, files=(json_name, figure), force=args.force)
        json_path = folder / json_name
    if isinstance(args.plot, str):
        if legacy_plot == "dir":
            warn_deprecated(args, "--plot DIR", "--out DIR --plot")
            fig = out_dir("--plot", args.plot, files=(figure,), force=args.force) / figure
        else:
            warn_deprecated(args, "--plot FILE", f"--out DIR --plot (writes DIR/{figure})")
            fig = out_file("--plot", args.plot, suffixes=(".png", ".svg"), force=args.force)
    elif args.plot:
        if folder is None:
            raise CLIError("--plot: needs --out DIR for the figure")
        fig = folder / figure
    return json_path, fig


def run_exposure(args) -> int:
    if len(args.files) > 2:
        raise CLIError(f"FILE: {len(args.files)} files given; expected one or two")
    json_path, fig = _outputs(args, "exposure.json", "exposure_psd.png", legacy_plot="dir")
    geometry = _geometry(args)
    results = [analytic.exposure(_read(f, args), geometry, band_hz=tuple(args.band_hz),
                            resolution_hz=args.resolution_hz, overlap=args.overlap,
                            exposure_h=args.exposure_h) for f in args.files]
    for f, r in zip(args.files, results):
        for w in r.warnings:
            print(f"skidder exposure: warning: {f}: {w}", file=sys.stderr)
    # one shape for one record or two: the records always in a list
    out = {"records": [dict(r.as_dict(), file=str(f)) for r, f in zip(results, args.files)],
           "change_percent": analytic.compare_exposures(*results) if len(results) == 2 else None,
           "change_note": "100 (B - A) / A, B the second file; null for one file"}
    if fig is not None:
        out["figure"] = str(_exposure_plot(results, args.files, fig))
    text = to_json(out)
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(json_path, text + "\n")
    if args.json:
        print(text)
    else:
        print(_exposure_table(results, args.files))
    return 0


def _exposure_plot(results, files, path) -> Path:
    from skidder import viz
    from skidder.bridge.display import save_figure

    f = results[0].welch.freq_hz
    # the PSDs above the band are of no interest here; cut at 1.5x its upper edge
    sel = (f >= PLOT_FMIN_HZ) & (f <= 1.5 * results[0].band_hz[1])
    for r, name in zip(results[1:], files[1:]):
        if r.welch.freq_hz[-1] < f[sel][-1]:
            raise CLIError(f"--plot: {name} has PSD bins only up to {r.welch.freq_hz[-1]:g} Hz, "
                           f"below the plotted {f[sel][-1]:g} Hz")
    labels = [Path(x).name for x in files]
    if len(set(labels)) < len(labels):
        labels = [f"{c}: {x}" for c, x in zip("AB", files)]
    # records at other rates or resolutions have other Welch bins: each PSD is
    # interpolated onto the first record's bins (identical bins pass unchanged)
    spectra = {lab: {ax: np.interp(f[sel], r.welch.freq_hz, r.welch.psd[:, analytic.MOTIONS.index(ax)])
                     for ax in analytic.AXES}
               for lab, r in zip(labels, results)}
    fig = viz.plot_spectra(f[sel], spectra, unit={ax: analytic.AXIS_UNIT[ax].replace("^2", "²")
                                                  for ax in analytic.AXES},
                           title="seat (x, y, z) and cab (pitch, roll) acceleration PSDs")
    return save_figure(fig, path)


def _exposure_table(results, files) -> str:
    lo, hi = results[0].band_hz
    lines = []
    for c, (r, f) in enumerate(zip(results, files)):
        tag = "AB"[c] + ": " if len(results) > 1 else ""
        lines.append(f"{tag}{f}: {r.duration_s:.1f} s at {r.fs_hz:g} Hz, Welch "
                     f"{r.welch.resolution_hz:g} Hz, {r.welch.n_segments} segments (dof "
                     f"{r.welch.dof:.0f})" + ("; means removed" if r.mean_removed else ""))
    lines.append(f"band {lo:g}-{hi:g} Hz; x, y, z at the seat (m/s2), pitch, roll of the cab "
                 f"(rad/s2); weighted: Wd x, y, Wk z, We pitch, roll")
    if len(results) == 1:
        r = results[0]
        lines.append(f"{'axis':<6}{'rms':>9}{'w. rms':>9}{'VDV':>9}{'MTVV':>9}{'crest':>8}")
        for ax in analytic.AXES:
            a = r.axes[ax]
            crest = f"{a.crest_factor:8.2f}" if a.crest_factor is not None else f"{'-':>8}"
            lines.append(f"{ax:<6}{a.rms:9.3f}{a.rms_weighted:9.3f}{a.vdv:9.3f}{a.mtvv:9.3f}"
                         f"{crest}" + ("   (no motion)" if a.dead else ""))
        lines.append(f"a_v {r.a_v:.3f} m/s2; A(8) Eq. 19 {r.A8_eq19:.3f}, EU {r.A8_eu:.3f} "
                     f"m/s2 (T_e {r.exposure_h:g} h): {r.eu_class}; daily VDV "
                     f"{r.vdv_day:.2f} m/s1.75: {r.eu_class_vdv}")
        return "\n".join(lines)
    a, b = results
    ch = analytic.compare_exposures(a, b)

    def pc(v):
        return "     n/a" if v is None else f"{v:+7.0f}%"
    lines.append(f"{'axis':<6}{'rms A':>9}{'rms B':>9}{'change':>9}{'w.rms A':>10}"
                 f"{'w.rms B':>9}{'change':>9}")
    for ax in analytic.AXES:
        x, y, c = a.axes[ax], b.axes[ax], ch["axes"][ax]
        lines.append(f"{ax:<6}{x.rms:9.3f}{y.rms:9.3f}{pc(c['rms']):>9}{x.rms_weighted:10.3f}"
                     f"{y.rms_weighted:9.3f}{pc(c['rms_weighted']):>9}")
    for key, label in (("a_v", "a_v"), ("A8_eq19", "A(8) Eq. 19"), ("A8_eu", "A(8) EU")):
        lines.append(f"{label:<12}{'':18}{getattr(a, key):10.3f}{getattr(b, key):9.3f}"
                     f"{pc(ch[key]):>9}")
    lines.append(f"EU class: A {a.eu_class}; B {b.eu_class}")
    return "\n".join(lines)


def _record_warnings(record, speed_mps: float) -> list[str]:
    """What the record says about itself that makes the identification doubtful."""
    meta, out = record.meta, []
    if meta.get("vehicle") not in (None, "3dof"):
        out.append(f"the record is of the {meta['vehicle']} vehicle; identification fits the "
                   "3-DOF unsuspended model (Sec. 4.1)")
    lost = meta.get("contact_loss_fraction")
    if lost is not None and max(lost) > 0.01:
        out.append(f"its tires were off the ground up to {max(lost):.0%} of the time; the "
                   "linear model assumes contact, so alpha and beta are biased "
                   "(docs/records.md, 'Engine records')")
    rec_speed = meta.get("speed_mps")
    if rec_speed is not None and abs(rec_speed - speed_mps) > 1e-6 * rec_speed:
        out.append(f"the record states {rec_speed / KMH:g} km/h, identified at "
                   f"{speed_mps / KMH:g} km/h (--speed-kmh)")
    return out


def run_identify(args) -> int:
    json_path, fig = _outputs(args, "identify.json", "identification.png", legacy_plot="file")
    params = load_params(args.params)
    params.require("3dof", "identify (the paper's Sec. 4.1 fits the unsuspended 3-DOF model)")
    model = model3(params)
    record = _read(args.file, args)
    if args.speed_kmh is not None:
        speed = args.speed_kmh * KMH
    else:
        speed = float(record.meta.get("speed_mps", 5.0 * KMH))
    warnings = _record_warnings(record, speed)
    res = analytic.identify_terrain(record, model, speed_mps=speed, n_freq=args.n_freq,
                                 band_hz=tuple(args.band_hz), resolution_hz=args.resolution_hz,
                                 overlap=args.overlap, track_model=args.track_model,
                                 smear=not args.pointwise)
    out = res.as_dict()
    out["speed_kmh"] = speed / KMH
    file_fit = None
    if record.meta.get("terrain_file"):     # a record over a terrain file: its own fit beside
        file_fit, why = _file_fit_beside(record, res, params)
        if why:
            warnings.append(why)
        out["terrain_file_fit"] = file_fit
    out["warnings"] = warnings
    for w in warnings:
        print(f"skidder identify: warning: {w}", file=sys.stderr)
    out["units"] = {"alpha": "m^3 (G at 1 cycle/m)", "beta": "1", "n_cpm": "cycles/m",
                    "G": "m^3", "freq_hz": "Hz", "speed_kmh": "km/h"}
    if fig is not None:
        from skidder import viz
        from skidder.bridge.display import save_figure

        save_figure(viz.plot_identification(res.n_cpm, res.G, res.alpha, res.beta, res.r2,
                                            title=f"terrain identified from {Path(args.file).name}"),
                    fig)
        out["figure"] = str(fig)
    text = to_json(out)
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(json_path, text + "\n")
    if args.json:
        print(text)
        return 0
    print(f"{args.file}: {record.duration_s:.1f} s at {record.fs_hz:g} Hz; model {params.name} "
          f"(3-DOF) at {speed / KMH:g} km/h, track model {args.track_model}; {res.freq_hz.size} "
          f"frequencies {res.freq_hz[0]:g}-{res.freq_hz[-1]:g} Hz (Welch dof {res.dof:.0f})")
    print(f"G(n) = {res.alpha:.4g} n^-{res.beta:.4f}  (r2 {res.r2:.4f}; se: beta "
          f"{res.beta_se:.3g}, log10 alpha {res.log10_alpha_se:.3g}, OLS)")
    print(f"median Eq. (15) error {np.median(res.eps):.3f}; alpha in m^3, n in cycles/m")
    if file_fit is not None:
        lo, hi = file_fit["band_cpm"]
        print(f"the terrain file's own fit over {lo:.3g}-{hi:.3g} cycles/m "
              f"({file_fit['file']}), beside the identified:")
        print(f"{'':22}{'alpha (m^3)':>11}  {'':24}{'beta':>7}")
        print(f"{'identified (vehicle)':22}{res.alpha:11.4g}  "
              f"{'(log10 se ' + format(res.log10_alpha_se, '.3g') + ')':24}"
              f"{res.beta:7.4f}  (se {res.beta_se:.3g})")
        for t, f in file_fit["tracks"].items():
            ci = f"[{f['alpha_ci'][0]:.4g}, {f['alpha_ci'][1]:.4g}]"
            print(f"{'file, ' + t + ' track':22}{f['alpha']:11.4g}  {ci:24}{f['beta']:7.4f}  "
                  f"[{f['beta_ci'][0]:.4f}, {f['beta_ci'][1]:.4f}] (95 %)")
    return 0


def _file_fit_beside(record, res, params):
    """The terrain file a record was made over, fitted over the identification's spatial
    band (n = f / V, its top cut to 4 samples a wavelength): ({"file", "band_cpm",
    "tracks": {track: fit dict}}, None), or (None, why) when the file is gone or changed."""
    from skidder.bridge.scenario import file_sha256
    from skidder.bridge.terrain import read_profile
    path = record.meta["terrain_file"]
    try:
        digest = file_sha256(path)
    except OSError as exc:
        return None, f"the record's terrain file {path} cannot be read ({exc.strerror}): no fit beside"
    if digest != record.meta.get("terrain_sha256"):
        return None, f"the record's terrain file {path} changed since the record: no fit beside"
    prof = read_profile(path, half_track_m=params.T)
    lo = float(np.min(res.n_cpm))
    hi = float(min(np.max(res.n_cpm), 1.0 / (analytic.SAMPLES_PER_WAVELENGTH * prof.dx_m)))
    fit = analytic.analyse_profile(prof.z_m, prof.dx_m, tracks=prof.tracks, half_track_m=None,
                                   band_cpm=(lo, hi), where=str(path))
    return {"file": str(path), "band_cpm": [lo, hi],
            "tracks": {t: f.as_dict() for t, f in zip(fit.tracks, fit.fits)}}, None


def run_record(args) -> int:
    from skidder.bridge.studies import engine_record   # loads the engine: not at start-up

    from ._rollout import check_engine_run

    path = (out_file("--csv", args.csv, suffixes=(".csv",), force=args.force) if args.csv is not None
            else out_file("--npz", args.npz, suffixes=(".npz",), force=args.force))
    speed = speed_from_args(args)
    tfile = terrain_file_from_args(args)
    psd = terrain_from_args(args) if tfile is None else None
    duration = args.duration_s
    name = args.params or ("table3-unsuspended" if args.model == "3dof" else "table3")
    params = load_params(name)
    args.model = args.model or params.vehicle
    if params.vehicle != args.model:
        raise CLIError(f"--params: {params.name!r} describes the {params.vehicle} vehicle; "
                       f"--model is {args.model} (drop --model, or give a {args.model} set)")
    check_engine_run(params, args.model, speed, duration, 1e-3, 1, whole_grid=tfile is not None)
    prof = None
    if tfile is not None:      # the engine drives the file's own surface
        prof, psd, _ = file_terrain(tfile, params, speed_mps=speed, duration_s=duration)
    record = engine_record(params, vehicle=args.model, tires=args.tires, psd=psd,
                           speed_mps=speed, seed=args.terrain_seed,
                           track_model=args.track_model, duration_s=duration, progress=None,
                           profile=prof)
    write_atomic(path, analytic.record_to_csv(record) if args.csv is not None
                 else analytic.record_to_npz(record))
    lost = record.meta["contact_loss_fraction"]
    where = (f"terrain file {tfile} (its fit alpha {psd.alpha:.3g}, beta {psd.beta:.4g})"
             if tfile is not None else f"terrain {psd.name} (alpha {psd.alpha:.3g}, beta "
             f"{psd.beta:.4g})")
    seed = "" if tfile is not None else f", terrain seed {args.terrain_seed}"
    print(f"{path}: {record.duration_s:g} s at {record.fs_hz:g} Hz, {args.model} {name}, "
          f"tires {args.tires}, {where} at {speed / KMH:g} km/h{seed}; tires "
          "off the ground "
          + ", ".join(f"{x:.1%}" for x in lost))
    return 0
