"""``skidder mjcf``: regenerate the MJCF models of the shipped parameter sets."""

from __future__ import annotations

import argparse
import json

DEFAULT_SETS = ("table3", "table3-unsuspended")


def register(subparsers) -> None:
    """Add the ``mjcf`` subcommand."""
    p = subparsers.add_parser(
        "mjcf", help="write the MuJoCo models (MJCF) of parameter sets",
        description="Build the engine twin of each parameter set with mujoco.MjSpec and write "
        "<name>.xml (tires bonded: contact held closed, the cross-check model) and "
        "<name>-contact.xml (one-sided contact), flat ground. A name containing "
        "'unsuspended' gives the 3-DOF vehicle, others the 13-DOF one. Default: "
        + ", ".join(DEFAULT_SETS) + " into mjcf/.")
    p.add_argument("names", nargs="*", default=list(DEFAULT_SETS), metavar="NAME",
                   help="parameter set names (default: " + " ".join(DEFAULT_SETS) + ")")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: the package's mjcf/ folder)")
    p.add_argument("--json", action="store_true", help="print the written paths as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from skidder.bridge.engine import write_mjcf
    from skidder.mjcf import MJCF_DIR

    out = args.out or MJCF_DIR
    written = []
    for name in args.names:
        written += [str(p) for p in write_mjcf(name, out)]
    if args.json:
        print(json.dumps({"written": written}, indent=2))
    else:
        for w in written:
            print(w)
    return 0
