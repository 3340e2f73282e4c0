"""``skidder reproduce``: the paper's eigenfrequencies and Table 4 against ours."""

from __future__ import annotations

from pathlib import Path

from skidder import analytic
from skidder.bridge.io import out_dir, out_file, to_json, write_atomic

from ._common import add_force_arg, warn_deprecated


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="the paper's eigenfrequencies and Table 4 against ours",
        description="Compute docs/reproduction.md: the paper's sprung-mass frequencies and "
        "Table 4 rms values beside ours for the printed reading of Table 3 and for each "
        "alternative reading, with the percentage deviation of each value.")
    p.add_argument("--params", default="table3", help="base parameter set (default table3)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write the markdown report DIR/reproduction.md (checked before the work; "
                   "default: print it); in a checkout, --out docs regenerates the shipped one")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    add_force_arg(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from skidder.bridge.studies import build_report   # studies load the engine: not at start-up

    path = None
    if args.out is not None and Path(args.out).suffix.lower() == ".md":
        warn_deprecated(args, "--out FILE.md", "--out DIR (writes DIR/reproduction.md)")
        path = out_file("--out", args.out, force=args.force)
    elif args.out is not None:
        path = out_dir("--out", args.out, files=("reproduction.md",), force=args.force) / "reproduction.md"
    analytic.load_params(args.params).require("13dof", "reproduce (the paper's 13-DOF results)")
    md, data = build_report(args.params)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, md)
    if args.json:
        print(to_json(data))
    elif not args.out:
        print(md)
    return 0
