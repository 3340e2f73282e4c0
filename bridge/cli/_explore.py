"""``skidder explore``: the live design explorer in the browser (docs/explorer.md)."""

from __future__ import annotations

import argparse
import math

from skidder.bridge.scenario import MAX_DURATION_S, MAX_SPEED_KMH, MIN_DURATION_S

from ._common import CLIError, bounded, bounded_int


def register(subparsers) -> None:
    """Add the ``explore`` subcommand."""
    from skidder import analytic
    from skidder.bridge.explorer import DEFAULT_ENGINE_DURATION_S, DEFAULT_PORT

    names = list(analytic.TERRAIN_PRESETS) + [f"iso-{c}" for c in analytic.ISO8608_CLASSES]
    p = subparsers.add_parser(
        "explore", help="live design explorer in the browser (127.0.0.1 only)",
        description="Serve a page with sliders for the suspension (k_y, k_z, k_t, c_y, c_z, c_t), "
        "tires (K_T, C_T), speed and terrain; every move updates the seat z, pitch and roll "
        "acceleration PSDs (m/s^2, rad/s^2 per Hz) against the loaded set, the Table 4 rms "
        "(unweighted and ISO 2631-1 weighted), a_v and A(8) with the EU class, the modes and "
        "the linear model's validity (fraction of time the tire forces would pull). A button "
        "checks the design on the MuJoCo twin in the background, with a 3-D playback; another "
        "exports it as a parameter set for --params. Listens on 127.0.0.1 only and prints the "
        "address; Ctrl-C or SIGTERM stops it.")
    p.add_argument("--params", default="table3", metavar="P",
                   help="parameter set to start from: a shipped name (" + ", ".join(analytic.shipped_sets())
                   + ") or a TOML file (default table3)")
    p.add_argument("--port", type=bounded_int("port", 0, 65535), default=DEFAULT_PORT,
                   help=f"TCP port on 127.0.0.1 (default {DEFAULT_PORT}; 0 picks a free one)")
    p.add_argument("--pareto", default=None, metavar="FILE",
                   help="optimize.json written by `skidder optimize --out DIR`: show the design's "
                   "point against that Pareto front")
    p.add_argument("--terrain", default="forestry", metavar="NAME",
                   help="starting terrain: " + ", ".join(names) + ", or a terrain file (.crg, "
                   "two-track .csv: its measured spectra) (default forestry)")
    # the rollout's limits (skidder.bridge.scenario); the page's own ranges are narrower
    # and checked against its controls
    p.add_argument("--speed-kmh", type=bounded("speed", 0, MAX_SPEED_KMH, unit="km/h"), default=5.0,
                   help="starting speed, km/h, within the page's speed range 1-25 (default 5)")
    p.add_argument("--exposure-h", type=bounded("exposure", 0, 24, unit="h"), default=8.0,
                   help="daily exposure for A(8), hours, within the page's range 0.5-12 (default 8)")
    p.add_argument("--engine-duration-s",
                   type=bounded("duration", MIN_DURATION_S, MAX_DURATION_S, unit="s", lo_open=False,
                                why="two 8 s Welch segments .. the rollout's limit"),
                   default=DEFAULT_ENGINE_DURATION_S, metavar="S",
                   help=f"analysed seconds of an engine check, {MIN_DURATION_S:g} .. "
                   f"{MAX_DURATION_S:g} as `skidder rollout --duration-s`, and within what a run of "
                   "both tire modes may record (default "
                   f"{DEFAULT_ENGINE_DURATION_S:g})")
    p.add_argument("--open", action="store_true", help="also open the address in the default browser")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from skidder.bridge.explorer import serve

    if not 0 <= args.port <= 65535:
        raise CLIError(f"--port: {args.port} must be in 0..65535")
    if not (math.isfinite(args.engine_duration_s) and args.engine_duration_s >= 16):
        raise CLIError(f"--engine-duration-s: {args.engine_duration_s!r} must be >= 16 s "
                       "(two 8 s Welch segments)")
    for opt, v in (("--speed-kmh", args.speed_kmh), ("--exposure-h", args.exposure_h)):
        if not (math.isfinite(v) and v > 0):
            raise CLIError(f"{opt}: {v!r} must be finite and > 0")
    _check_engine_duration(args)
    serve(args.params, port=args.port, pareto=args.pareto, terrain=args.terrain,
          speed_kmh=args.speed_kmh, exposure_h=args.exposure_h,
          engine_duration_s=args.engine_duration_s, open_browser=args.open)
    return 0


def _check_engine_duration(args) -> None:
    """An engine check keeps both tire modes' whole record at the default step: the
    rollout's machine limits apply to it at every speed the page offers."""
    from skidder import analytic
    from skidder.bridge.explorer import CONTROLS
    from skidder.bridge.scenario import DEFAULT_DT_S

    from ._rollout import check_engine_run

    try:
        params = analytic.load_params(args.params)
    except analytic.SkidderError:
        return                               # the explorer names a bad set itself
    c = CONTROLS["speed_kmh"]
    for kmh in (c.lo, c.hi):                 # the longest lead-in, the longest grid
        try:
            check_engine_run(params, params.vehicle, kmh / 3.6, args.engine_duration_s,
                             DEFAULT_DT_S, 2, None)
        except CLIError as exc:
            detail = str(exc).split(": ", 1)[-1].split("; at most")[0]
            raise CLIError(f"--engine-duration-s: {args.engine_duration_s:g} s at {kmh:g} km/h "
                           f"would need {detail}, beyond the rollout's limits; expected a "
                           "shorter check") from None
