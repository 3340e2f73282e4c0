"""``skidder reproduce``: the paper's eigenfrequencies and Table 4 against ours."""

from __future__ import annotations

from skidder.bridge.io import to_json, write_atomic


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="the paper's eigenfrequencies and Table 4 against ours",
        description="Compute docs/reproduction.md: the paper's sprung-mass frequencies and "
        "Table 4 rms values beside ours for the printed reading of Table 3 and for each "
        "alternative reading, with the percentage deviation of each value.")
    p.add_argument("--params", default="table3", help="base parameter set (default table3)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="write the markdown report to FILE (default: print it)")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from skidder.bridge.studies import build_report   # studies load the engine: not at start-up

    md, data = build_report(args.params)
    if args.out:
        write_atomic(args.out, md)
    if args.json:
        print(to_json(data))
    elif not args.out:
        print(md)
    return 0
