"""Shared command-line plumbing: common options, argument checks, the CLI error kind."""

from __future__ import annotations

import argparse

import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError
from skidder.bridge.io import to_json, write_atomic  # noqa: F401  (re-exported for the commands)

KMH = 1 / 3.6


class CLIError(SkidderError):
    """A command-line value is invalid; the message names the option."""


def add_params_args(p: argparse.ArgumentParser, *, model: bool = True) -> None:
    """--params and --model."""
    p.add_argument("--params", default=None, metavar="P",
                   help="parameter set: a shipped name (" + ", ".join(analytic.shipped_sets())
                   + ") or a TOML file; default table3 (13dof) or table3-unsuspended (3dof)")
    if model:
        p.add_argument("--model", choices=("13dof", "3dof"), default="13dof",
                       help="13-DOF suspended or 3-DOF unsuspended vehicle (default 13dof)")


def add_terrain_args(p: argparse.ArgumentParser, *, seed_flag: str = "--seed",
                     track_default: str = "paper") -> None:
    """--terrain | --alpha --beta, --speed-kmh, the cross-slope seed, --track-model.

    Commands whose own --seed means something else (an optimiser's) name the
    terrain's seed ``--terrain-seed``; design studies default to the expectation
    over the cross-slope draws (analytic.design_inputs says why).
    """
    names = list(analytic.TERRAIN_PRESETS) + [f"iso-{c}" for c in analytic.ISO8608_CLASSES]
    p.add_argument("--terrain", default=None, metavar="NAME",
                   help="terrain PSD preset: " + ", ".join(names) + " (default forestry, Eq. 17)")
    p.add_argument("--alpha", type=float, default=None,
                   help="roughness coefficient alpha of G(n) = alpha n^-beta, m^3 (n in cycles/m)")
    p.add_argument("--beta", type=float, default=None, help="waviness beta of G(n) = alpha n^-beta")
    p.add_argument("--speed-kmh", type=float, default=5.0, help="forward speed, km/h (default 5)")
    p.add_argument(seed_flag, type=int, default=0,
                   help="seed of the random cross-slope draws of Eq. (10) (default 0)")
    p.add_argument("--track-model", choices=analytic.TRACK_MODELS, default=track_default,
                   help="left/right track relation: paper (one seeded Eq. 10 draw per "
                   "frequency), paper-mean (their expectation), isotropic "
                   f"(default {track_default})")


def load_vehicle(args) -> tuple[analytic.Params, analytic.LinearModel]:
    """The parameter set and linear model named by --params/--model."""
    model = getattr(args, "model", "13dof")
    name = args.params or ("table3" if model == "13dof" else "table3-unsuspended")
    p = analytic.load_params(name)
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
    if not (np.isfinite(v) and v > 0):
        raise CLIError(f"--speed-kmh: {v!r} must be finite and > 0 km/h")
    return v * KMH


def band_from_args(args) -> tuple[float, float]:
    """--band-hz LO HI checked."""
    lo, hi = args.band_hz
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise CLIError(f"--band-hz: {lo!r} {hi!r} must satisfy 0 < LO < HI (Hz)")
    return float(lo), float(hi)
