"""``skidder mjcf``: regenerate the MJCF models of the shipped parameter sets."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ._common import add_force_arg

DEFAULT_SETS = ("table3", "table3-unsuspended")


def register(subparsers) -> None:
    """Add the ``mjcf`` subcommand."""
    p = subparsers.add_parser(
        "mjcf", help="write the MuJoCo models (MJCF) of parameter sets",
        description="Build the engine twin of each parameter set with mujoco.MjSpec and write "
        "<name>.xml (tires bonded: contact held closed, the cross-check model) and "
        "<name>-contact.xml (one-sided contact), flat ground. The vehicle is the one the set "
        "describes (its vehicle = \"13dof\" or \"3dof\"). Default: "
        + ", ".join(DEFAULT_SETS) + " into the current folder; it never writes inside the "
        "installed package (regenerate the shipped models in a checkout with --out mjcf).")
    p.add_argument("names", nargs="*", default=list(DEFAULT_SETS), metavar="NAME",
                   help="parameter set names (default: " + " ".join(DEFAULT_SETS) + ")")
    p.add_argument("--out", default=".", metavar="DIR",
                   help="write <name>.xml and <name>-contact.xml into DIR (checked before the "
                   "work, created at the end; default: the current folder)")
    p.add_argument("--json", action="store_true", help="print the written paths as JSON")
    add_force_arg(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from skidder.analytic import load_params

    from skidder.bridge.engine import write_mjcf
    from skidder.bridge.io import out_dir
    files = tuple(f"{Path(n).stem}{s}.xml" for n in args.names for s in ("", "-contact"))
    out = out_dir("--out", args.out, files=files, force=args.force)
    for name in args.names:
        load_params(name)               # every set readable before the first file is written
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in args.names:
        written += [str(p) for p in write_mjcf(name, out)]
    if args.json:
        print(json.dumps({"written": written}, indent=2))
    else:
        for w in written:
            print(w)
    return 0
