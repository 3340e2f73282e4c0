"""``skidder rollout``: the engine twin over a generated terrain, against the analytic model."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np


from ._common import (CLIError, add_out_args, add_params_args, add_terrain_args, bounded,
                      load_vehicle, speed_from_args, terrain_from_args, to_json, write_atomic)
from ._compare import BAND_HZ, CHANNELS, WELCH_OVERLAP, WELCH_SEG_S, compare
from ._heightfield import LEAD_RAMP_S, LEAD_SETTLE_S, default_dx, synthesize
from ._outpath import out_dir
from ._rollout import DEFAULT_DT_S, DEFAULT_DURATION_S, RunSpec, simulate

UNITS = {"z": "m/s^2", "theta": "rad/s^2", "phi": "rad/s^2"}
OUT_FILES = ("spectra.csv", "summary.json", "terrain.npz", "psd_comparison.png",
             "psd_comparison.svg", "playback.html", "scene.npz")

# Limits that protect the machine, checked against what the run would allocate
# before it starts (the default run: ~1.8e5 heightfield cells, ~6e7 recorded values)
MAX_HFIELD_CELLS = 50_000_000      # 4 track rows x columns, float64 + MuJoCo's float32
MAX_RECORDED_VALUES = 500_000_000  # steps x channels per step x tire modes, float64: 4 GB
# per step the rollout keeps q, qdot, qacc (nq each), the sensors and 4 tire heights;
# nq <= 20 and about 40 sensor values for the 13-DOF twin: 110 bounds it
CHANNELS_PER_STEP = 110


def check_engine_run(params, vehicle: str, speed_mps: float, duration_s: float, dt_s: float,
                     n_runs: int) -> None:
    """Refuse, before any work, a run whose heightfield or recorded series would not fit."""
    lead_s = LEAD_RAMP_S + LEAD_SETTLE_S + 2 * (params.WB + 4.0) / speed_mps
    length_m = speed_mps * (duration_s + lead_s) + params.WB + 6.0
    cells = 4 * length_m / default_dx(speed_mps)
    if not cells <= MAX_HFIELD_CELLS:
        raise CLIError(f"--speed-kmh x --duration-s: the heightfield would have {cells:.3g} cells "
                       f"({length_m:.3g} m at {default_dx(speed_mps) * 1e3:.3g} mm); at most "
                       f"{MAX_HFIELD_CELLS:.3g}: drive slower or shorter")
    values = n_runs * (duration_s + lead_s) / dt_s * CHANNELS_PER_STEP
    if not values <= MAX_RECORDED_VALUES:
        raise CLIError(f"--duration-s / --dt-s: {n_runs} run(s) x {(duration_s + lead_s) / dt_s:.3g} "
                       f"steps x {CHANNELS_PER_STEP} channels = {values:.3g} recorded values "
                       f"({values * 8 / 2**30:.3g} GiB); at most {MAX_RECORDED_VALUES:.3g}: a "
                       "shorter run, a larger --dt-s or one --tires mode")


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
    add_terrain_args(p)
    p.add_argument("--duration-s", type=bounded("duration", 2 * WELCH_SEG_S, 3600, unit="s",
                                                lo_open=False,
                                                why=f"two {WELCH_SEG_S:g} s Welch segments at least"),
                   default=DEFAULT_DURATION_S,
                   help=f"analysed duration after the lead-in, s, {2 * WELCH_SEG_S:g} .. 3600 "
                   f"(default {DEFAULT_DURATION_S:g}); steps x channels <= "
                   f"{MAX_RECORDED_VALUES:.3g}")
    p.add_argument("--dt-s", type=bounded("dt", 1e-5, 0.005, unit="s", lo_open=False),
                   default=DEFAULT_DT_S,
                   help=f"integrator time step, s, 1e-5 .. 0.005 (default {DEFAULT_DT_S:g})")
    p.add_argument("--tires", choices=("bonded", "contact", "both"), default="both",
                   help="bonded (contact held closed), contact (one-sided) or both, run in "
                   "parallel threads (default both)")
    add_out_args(p, writes="spectra.csv, summary.json, terrain.npz, psd_comparison.png/svg, "
                 "playback.html and scene.npz (for `skidder view`)", default="skidder-out")
    p.add_argument("--json", action="store_true", help="print the summary JSON instead of a table")
    p.set_defaults(func=run_rollout)


def run_rollout(args) -> int:
    from ._mjcf import build

    out = out_dir("--out", args.out, files=OUT_FILES)
    params, lin = load_vehicle(args)
    psd = terrain_from_args(args)
    V = speed_from_args(args)
    modes = ("bonded", "contact") if args.tires == "both" else (args.tires,)
    check_engine_run(params, args.model, V, args.duration_s, args.dt_s, len(modes))
    hf = synthesize(psd, params, speed_mps=V, duration_s=args.duration_s,
                    seed=args.terrain_seed, track_model=args.track_model)
    specs = [RunSpec(build(params, vehicle=args.model, tires=t, hfield=hf, speed_mps=V,
                           timestep_s=args.dt_s), hf, V, label=t) for t in modes]
    results = simulate(specs, duration_s=args.duration_s)
    comps = {t: compare(r, lin, hf) for t, r in zip(modes, results)}
    summary = _summary(args, params, psd, V, hf, comps)
    # everything is written into a staging folder first, then moved in: a failure
    # or an interrupt part-way leaves the previous contents of --out (or no --out
    # at all), never a half-written set or an empty folder
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out, prefix=".staging-"))
    try:
        write_atomic(stage / "spectra.csv", _spectra_csv(comps))
        write_atomic(stage / "summary.json", to_json(summary) + "\n")
        hf.save(stage / "terrain.npz")
        extra_outputs(dict(zip(modes, results)), stage,
                      engines={s.label: s.engine for s in specs}, hfield=hf, comparisons=comps)
        for f in sorted(stage.iterdir()):
            os.replace(f, out / f.name)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    if args.json:
        print(to_json(summary))
    else:
        _print_table(summary, comps, out)
    return 0


def _summary(args, params, psd, V, hf, comps) -> dict:
    bonded = comps.get("bonded")
    contact = comps.get("contact")
    chans = {}
    for ch in CHANNELS:
        ref = (bonded or contact).channels[ch]
        d = {"rms_analytic": ref.rms_analytic}
        if bonded:
            b = bonded.channels[ch]
            d.update(rms_engine=b.rms_engine, ratio=b.ratio, in_band_fraction=b.in_band_fraction,
                     nrms_error_same_realisation=b.nrms_error, error_budget=b.budget)
        if contact:
            c = contact.channels[ch]
            d.update(rms_engine_contact=c.rms_engine, ratio_contact=c.ratio,
                     in_band_fraction_contact=c.in_band_fraction)
        chans[ch] = d
    any_c = bonded or contact
    tens = any_c.tensile_fraction_linear
    loss = contact.contact_loss_fraction if contact else None
    valid = bool(np.all(tens < 1e-3)) and (loss is None or bool(np.all(loss < 1e-3)))
    return {
        "channels": chans,
        # worst tire, like tensile_fraction_linear; per tire below
        "contact_loss_fraction": float(np.max(loss)) if loss is not None else None,
        "contact_loss_fraction_per_tire": loss,
        "contact_loss_fraction_bonded_per_tire": bonded.contact_loss_fraction if bonded else None,
        "tensile_fraction_linear": float(np.max(tens)),
        "tensile_fraction_linear_per_tire": tens,
        "tensile_fraction_linear_method": "Gaussian, from the linear tire-force spectrum over "
        "the heightfield's cosines: Phi(-W_static / sigma_F) per tire",
        "tensile_fraction_linear_timeseries_per_tire": any_c.tensile_fraction_linear_timeseries,
        "linear_model_valid": valid,
        "steps_per_s": float(np.mean([c.steps_per_s for c in comps.values()])),
        "terrain_seed": args.terrain_seed,
        "units": {"rms": "z m/s^2 (seat), theta and phi rad/s^2 (cab)", "speed_kmh": "km/h",
                  "duration_s": "s", "dt_s": "s", "band_hz": "Hz", "alpha": "m^3",
                  "fractions": "1 (of the time)", "steps_per_s": "1/s (wall clock)"},
        "params": params.name, "params_source": params.source, "model": args.model,
        "terrain": {"name": psd.name, "alpha": psd.alpha, "beta": psd.beta},
        "track_model": args.track_model, "speed_kmh": V * 3.6, "duration_s": args.duration_s,
        "dt_s": args.dt_s, "tires": list(comps), "band_hz": list(BAND_HZ),
        "welch": {"segment_s": WELCH_SEG_S, "overlap": WELCH_OVERLAP, "window": "hann",
                  "segments": any_c.segments, "nu": any_c.nu, "band_factors": any_c.band_factors},
        "heightfield": {k: v for k, v in hf.meta.items()},
        "parameters": params.as_dict(),
    }


def _spectra_csv(comps) -> str:
    first = next(iter(comps.values()))
    f = first.channels["z"].freq_hz
    cols = ["freq_hz"]
    data = [f]
    for ch in CHANNELS:
        c0 = first.channels[ch]
        cols += [f"{ch}_analytic", f"{ch}_band_lo", f"{ch}_band_hi"]
        data += [c0.psd_analytic, c0.band_lo, c0.band_hi]
        for mode, c in comps.items():
            cols.append(f"{ch}_engine_{mode}")
            data.append(c.channels[ch].psd_engine)
    head = ("# one-sided PSDs per Hz: z (m/s^2)^2/Hz, theta and phi (rad/s^2)^2/Hz; analytic "
            "= as Welch estimates it; band = 95 % confidence band\n")
    lines = [",".join(cols)] + [",".join(f"{v:.6e}" for v in row) for row in np.column_stack(data)]
    return head + "\n".join(lines) + "\n"


def _print_table(s, comps, out) -> None:
    print(f"skidder rollout: {s['model']} {s['params']}, terrain {s['terrain']['name']} "
          f"(alpha {s['terrain']['alpha']:.3g}, beta {s['terrain']['beta']:.4g}), "
          f"{s['speed_kmh']:.3g} km/h, {s['duration_s']:g} s analysed, terrain seed "
          f"{s['terrain_seed']}")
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
    print("(L3 err: same-realisation normalised rms error of the 0.5-20 Hz band-passed signals, "
          "bonded run against the linear model on the traversed path)")
    print("tires 1-4: front right, front left, rear right, rear left")
    print("linear tire forces tensile (Gaussian, per tire 1-4): "
          + ", ".join(f"{v:.1%}" for v in tens))
    if s["contact_loss_fraction_per_tire"] is not None:
        print("engine contact mode, tire off the ground (per tire 1-4): "
              + ", ".join(f"{v:.1%}" for v in s["contact_loss_fraction_per_tire"]))
    if not s["linear_model_valid"]:
        print("NOTE: the linear model is outside its validity here: its tire forces would pull "
              "(tensile) and real tires lift off; the contact-mode engine run is the truth, the "
              "bonded run and the analytic spectra assume the tires never leave the ground.")
    print(f"engine: {s['steps_per_s']:.0f} steps/s; wrote {out}/: spectra.csv, summary.json, "
          "terrain.npz, psd_comparison.png/svg, playback.html, scene.npz")


def extra_outputs(results: dict, out_dir: Path, *, engines: dict, hfield, comparisons: dict) -> None:
    """Figures and the 3-D playback of a rollout (the viewer's part of --out).

    Writes playback.html and scene.npz (the one-sided-contact run when there is one,
    otherwise bonded; `skidder view DIR` replays scene.npz) and psd_comparison.png/svg.
    """
    from ._playback import figures, save_rollout_scene, write_playback

    mode = "contact" if "contact" in results else "bonded"
    write_playback(results[mode], engines[mode], hfield, out_dir)
    save_rollout_scene(results[mode], engines[mode], hfield, out_dir)
    figures(results, comparisons, out_dir)
