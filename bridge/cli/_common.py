"""Shared command-line plumbing: common options, argument checks, the CLI error kind.

The option vocabulary (README, 'What you can ask it'): ``--terrain-seed`` is the
seed of the terrain's random draws, ``--sampler-seed`` that of an optimiser or a
sampler; ``--out DIR`` the folder a command writes its files into, ``--plot`` the
flag that adds figures to it; record files are named by their format
(``--csv FILE``, ``--npz FILE``). Every bounded option states its limits in its
help, and checks them while parsing, before any work.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError, quoted  # noqa: F401  (quoted: for the commands)
from skidder.bridge.io import to_json, write_atomic  # noqa: F401  (re-exported for the commands)
from skidder.bridge.scenario import MAX_SPEED_KMH

KMH = 1 / 3.6


class CLIError(SkidderError):
    """A command-line value is invalid; the message names the option."""


SEED_MAX = 2**63 - 1          # a JSON reader's int64 holds every recorded seed


def bounded(name: str, lo: float, hi: float, *, unit: str = "", lo_open: bool = True,
            why: str = ""):
    """An argparse ``type`` for a float in (lo, hi] (or [lo, hi]): checked while parsing."""
    def parse(text: str) -> float:
        try:
            if "_" in text:                  # float() reads "1_0" as 10
                raise ValueError(text)
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{quoted(text)} is not a number") from None
        ok = math.isfinite(v) and (lo < v if lo_open else lo <= v) and v <= hi
        if not ok:
            br = "(" if lo_open else "["
            raise argparse.ArgumentTypeError(
                f"{quoted(text)[1:-1]} must be in {br}{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
                + (f" ({why})" if why else ""))
        return v
    parse.__name__ = name
    return parse


def bounded_int(name: str, lo: int, hi: int, *, why: str = ""):
    """An argparse ``type`` for an integer in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            if "_" in text:                  # int() reads "1_0" as 10
                raise ValueError(text)
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{quoted(text)} is not an integer") from None
        if not lo <= v <= hi:
            top = "2^63-1" if hi == SEED_MAX else f"{hi:,}"
            raise argparse.ArgumentTypeError(f"{v} must be an integer in {lo} .. {top}"
                                             + (f" ({why})" if why else ""))
        return v
    parse.__name__ = name
    return parse


seed_type = bounded_int("seed", 0, SEED_MAX)


class _Deprecated(argparse.Action):
    """An old spelling kept for one release: stores into the new option, warns on stderr."""

    def __init__(self, option_strings, dest, *, new: str, **kw):
        self.new = new
        super().__init__(option_strings, dest, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        _defer(namespace, option_string, self.new)
        setattr(namespace, self.dest, values)


def _defer(namespace, old: str, new: str) -> None:
    # printed by the command line after the command succeeds (bridge.cli.main): a
    # refused input stays one line on stderr
    vars(namespace).setdefault("deprecations", []).append(
        f"{old} is deprecated; use {new} (the old spelling goes in the next release)")


def add_seed_arg(p: argparse.ArgumentParser, kind: str, *, default=0, old: bool = False,
                 help_extra: str = "") -> None:
    """--terrain-seed (kind "terrain") or --sampler-seed (kind "sampler"); ``old``: also
    accept the deprecated --seed for it."""
    new = f"--{kind}-seed"
    what = ("seed of the terrain's random draws (Eq. 10 cross-slope, heightfield phases)"
            if kind == "terrain" else "seed of the optimiser's or sampler's random numbers")
    p.add_argument(new, type=seed_type, default=default, metavar="N",
                   help=f"{what}, an integer in 0 .. 2^63-1 (default {default}){help_extra}")
    if old:
        p.add_argument("--seed", type=seed_type, dest=new[2:].replace("-", "_"),
                       action=_Deprecated, new=new, help=argparse.SUPPRESS)


def add_params_args(p: argparse.ArgumentParser, *, model: bool = True) -> None:
    """--params and --model."""
    p.add_argument("--params", default=None, metavar="P",
                   help="parameter set: a shipped name (" + ", ".join(analytic.shipped_sets())
                   + ") or a TOML file; default table3 (13dof) or table3-unsuspended (3dof). "
                   "A set states the vehicle it describes (vehicle = \"13dof\" or \"3dof\")")
    if model:
        p.add_argument("--model", choices=("13dof", "3dof"), default=None,
                       help="13-DOF suspended or 3-DOF unsuspended vehicle (default: the one "
                       "--params describes, else 13dof); it must match the set's")


def add_terrain_args(p: argparse.ArgumentParser, *, old_seed: bool = True,
                     track_default: str = "paper", extra: str = "") -> None:
    """--terrain | --alpha --beta, --speed-kmh, --terrain-seed, --track-model.

    ``old_seed``: also take the deprecated ``--seed`` for the terrain seed (commands
    whose old --seed was an optimiser's pass False). Design studies default to the
    expectation over the cross-slope draws (analytic.design_inputs says why).
    """
    names = list(analytic.TERRAIN_PRESETS) + [f"iso-{c}" for c in analytic.ISO8608_CLASSES]
    p.add_argument("--terrain", default=None, metavar="NAME",
                   help="terrain PSD preset: " + ", ".join(names) + extra
                   + " (default forestry, Eq. 17)")
    p.add_argument("--alpha", type=bounded("alpha", 0, 1, unit="m^3"), default=None,
                   help="roughness coefficient alpha of G(n) = alpha n^-beta, m^3 (n in "
                   "cycles/m); 0 < alpha <= 1")
    p.add_argument("--beta", type=bounded("beta", 0, 6), default=None,
                   help="waviness beta of G(n) = alpha n^-beta; 0 < beta <= 6")
    p.add_argument("--speed-kmh", type=bounded("speed", 0, MAX_SPEED_KMH, unit="km/h"),
                   default=5.0, help=f"forward speed, km/h, in (0, {MAX_SPEED_KMH:g}] (default 5)")
    add_seed_arg(p, "terrain", old=old_seed)
    p.add_argument("--track-model", choices=analytic.TRACK_MODELS, default=track_default,
                   help="left/right track relation: paper (one seeded Eq. 10 draw per "
                   "frequency), paper-mean (their expectation), isotropic "
                   f"(default {track_default}" + ("" if track_default == "paper" else
                   "; response, rollout and record default to paper, one seeded draw: the "
                   "nominal rms differ by a fraction of a percent") + ")")


def warn_deprecated(args, old: str, new: str) -> None:
    """A warning for an old spelling kept for one release (on stderr, after the run)."""
    _defer(args, old, new)


def add_out_args(p: argparse.ArgumentParser, *, writes: str, plot: str | None = None,
                 default: str | None = None, old_plot: str | None = None) -> None:
    """--out DIR (the folder of every file a command writes) and the --plot flag.

    ``old_plot``: the deprecated meaning of ``--plot VALUE`` ("file" or "dir"),
    still taken for one release."""
    p.add_argument("--out", metavar="DIR", default=default,
                   help=f"write {writes} into DIR (checked before the work, created at the "
                   "end" + (f"; default {default}" if default else "") + ")")
    add_force_arg(p)
    if plot is not None:
        kw = dict(nargs="?", const=True) if old_plot else dict(action="store_true")
        p.add_argument("--plot", default=False, **kw,
                       help=f"also write {plot} into --out DIR")


def add_force_arg(p: argparse.ArgumentParser) -> None:
    """--force: replace output files that skidder did not write (skidder.bridge.io.MANIFEST_NAME)."""
    p.add_argument("--force", action="store_true",
                   help="replace existing output files that skidder did not write there, or "
                   "that changed since (without it they are refused; skidder's own are replaced)")


UNITS_RIDE = {"z": "m/s^2", "theta": "rad/s^2", "phi": "rad/s^2",
              "psd_z": "(m/s^2)^2/Hz", "psd_theta": "(rad/s^2)^2/Hz", "psd_phi": "(rad/s^2)^2/Hz",
              "freq_hz": "Hz", "speed_kmh": "km/h", "alpha": "m^3 (G at 1 cycle/m)",
              "band_hz": "Hz", "tensile_fraction": "1 (fraction of time)"}


def load_vehicle(args) -> tuple[analytic.Params, analytic.LinearModel]:
    """The parameter set and linear model named by --params/--model (sets args.model).

    Without --model the vehicle is the one the set describes; with it, the set must
    describe that vehicle (analytic.Params.require)."""
    model = getattr(args, "model", None)
    if args.params is None:
        model = model or "13dof"
        name = "table3" if model == "13dof" else "table3-unsuspended"
    else:
        name = args.params
    p = analytic.load_params(name)
    model = model or p.vehicle
    if p.vehicle != model:
        raise CLIError(f"--params: {p.name!r} describes the {p.vehicle} vehicle; --model is "
                       f"{model} (drop --model, or give a {model} set)")
    args.model = model
    return p, (analytic.model13(p) if model == "13dof" else analytic.model3(p))


def terrain_from_args(args) -> analytic.TerrainPSD:
    """The terrain PSD named by --terrain or --alpha/--beta (default forestry)."""
    if args.terrain is None and args.alpha is None and args.beta is None:
        return analytic.terrain("forestry")
    if args.terrain is None and (args.alpha is None or args.beta is None):
        missing = "--alpha" if args.alpha is None else "--beta"
        raise CLIError(f"{missing}: missing; --alpha and --beta go together")
    return analytic.terrain(args.terrain, alpha=args.alpha, beta=args.beta)


def speed_from_args(args) -> float:
    """--speed-kmh checked, in m/s."""
    v = args.speed_kmh
    if not (np.isfinite(v) and 0 < v <= MAX_SPEED_KMH):
        raise CLIError(f"--speed-kmh: {v!r} must be in (0, {MAX_SPEED_KMH:g}] km/h")
    return v * KMH


MAX_BAND_HZ = 200.0     # the models' and ISO 2631-1's range (its band-limiting ends at 100 Hz)
MIN_BAND_HZ = 0.01      # below, G(n) = alpha n^-beta at 5 km/h exceeds any terrain's relief


def add_band_arg(p: argparse.ArgumentParser, default=(0.5, 20.0), what: str = "rms band") -> None:
    """--band-hz LO HI."""
    p.add_argument("--band-hz", nargs=2, type=bounded("band", MIN_BAND_HZ, MAX_BAND_HZ, unit="Hz",
                                                      lo_open=False),
                   default=default, metavar=("LO", "HI"),
                   help=f"{what}, Hz, {MIN_BAND_HZ:g} <= LO < HI <= {MAX_BAND_HZ:g} (default "
                   f"{default[0]:g} {default[1]:g})")


def band_from_args(args) -> tuple[float, float]:
    """--band-hz LO HI checked."""
    lo, hi = args.band_hz
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi <= MAX_BAND_HZ):
        raise CLIError(f"--band-hz: {lo!r} {hi!r} must satisfy 0 < LO < HI <= "
                       f"{MAX_BAND_HZ:g} (Hz)")
    return float(lo), float(hi)


TERRAIN_FILE_SUFFIXES = (".crg", ".csv")


def terrain_file_from_args(args):
    """The terrain file --terrain names (a .crg or .csv path), or None for a PSD name."""
    from pathlib import Path
    t = getattr(args, "terrain", None)
    if t is None or not Path(t).suffix.lower() in TERRAIN_FILE_SUFFIXES:
        return None
    if getattr(args, "alpha", None) is not None or getattr(args, "beta", None) is not None:
        raise CLIError(f"--terrain {t}: a terrain file takes no --alpha/--beta (its own "
                       "spectra are the input)")
    return Path(t)


def file_terrain(path, params, *, speed_mps: float, duration_s: float | None = None):
    """A terrain file read at the vehicle's half-track and checked for a run (its length
    for duration_s, if given; the Welch segments its spectra need at this speed), with
    its own power-law fit (mean over the tracks, for the record).

    Returns (TerrainProfile, analytic.TerrainPSD named "file", analytic.TrackSpectra);
    a TerrainFileError or ProfileError (SkidderError: exit 2) names the file.
    """
    from skidder.bridge.studies import check_terrain_file, file_fit_psd, file_track_spectra
    from skidder.bridge.terrain import read_profile
    prof = read_profile(path, half_track_m=params.T)
    if duration_s is not None:
        check_terrain_file(prof, params, speed_mps=speed_mps, duration_s=duration_s)
    return prof, file_fit_psd(prof), file_track_spectra(prof, speed_mps)
