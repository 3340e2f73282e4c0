"""``skidder view DIR``: the live 3-D viewer of a rollout output folder (docs/viewer.md)."""

from __future__ import annotations

import argparse
import math

from skidder.analytic import SkidderError

from ._common import CLIError, bounded, bounded_int

# skidder.bridge.display's SCENE_FILE and MAX_PLAYBACK_S, written here so that the
# command line starts without loading matplotlib (tests/test_cli.py keeps them equal)
SCENE_FILE = "scene.npz"
MAX_PLAYBACK_S = 120.0


def register(subparsers) -> None:
    """Add the ``view`` subcommand."""
    p = subparsers.add_parser(
        "view", help="open the live 3-D viewer (127.0.0.1 only) for a rollout output folder",
        description=f"Serve the rollout recorded in DIR/{SCENE_FILE} (written by `skidder rollout "
        "--out DIR`) to a browser: terrain, sprung frame and cab, rear axle, links and wheels in "
        "their real dimensions, animated at real-time speed. Listens on 127.0.0.1 only and prints "
        "the address; Ctrl-C stops it.")
    p.add_argument("dir", metavar="DIR", help="a `skidder rollout --out` folder")
    p.add_argument("--port", type=bounded_int("port", 0, 65535), default=7000,
                   help="TCP port on 127.0.0.1 (default 7000; 0 picks a free one)")
    p.add_argument("--exaggeration", type=bounded("exaggeration", 0, 1000), default=1.0,
                   metavar="X", help="factor on the vertical motion and the terrain relief, "
                   "stated on screen, in (0, 1000] (default 1: true scale)")
    p.add_argument("--max-duration-s", type=bounded("duration", 0, 3600, unit="s"),
                   default=MAX_PLAYBACK_S, metavar="S",
                   help=f"show the first S seconds of the run, in (0, 3600] (default "
                   f"{MAX_PLAYBACK_S:g})")
    p.add_argument("--open", action="store_true", help="also open the address in the default browser")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from skidder import viz
    from skidder.bridge.display import load_rollout_scene

    if not 0 <= args.port <= 65535:
        raise CLIError(f"--port: {args.port} must be in 0..65535")
    if not (math.isfinite(args.exaggeration) and args.exaggeration > 0):
        raise CLIError(f"--exaggeration: {args.exaggeration!r} must be finite and > 0")
    if not (math.isfinite(args.max_duration_s) and args.max_duration_s > 0):
        raise CLIError(f"--max-duration-s: {args.max_duration_s!r} must be finite and > 0 s")
    scene = load_rollout_scene(args.dir)
    try:
        playback = scene.playback(exaggeration=args.exaggeration, max_duration_s=args.max_duration_s)
    except SkidderError as exc:       # arrays that load but draw nothing: name the file
        raise CLIError(f"{args.dir}/{SCENE_FILE}: not a playable rollout scene ({exc})") from None
    try:
        viz.serve(playback, port=args.port, open_browser=args.open)
    except viz.PortInUseError:
        raise CLIError(f"--port: {args.port} on 127.0.0.1 is already in use (another viewer?); "
                       "choose another with --port N, or --port 0 for any free one") from None
    return 0
