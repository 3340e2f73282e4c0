"""``skidder campaign``: many rollouts on dask, one table, the validity map and design CIs."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ._common import CLIError, to_json


def register(sub) -> None:
    p = sub.add_parser(
        "campaign", help="run a campaign of rollouts on dask (grid or sampled design) and report",
        description="Expand a campaign file (TOML: terrains, speeds, seeds, parameter sets, "
        "designs or an optimize.json, vehicles, tire modes, duration) to one scenario per run, "
        "run them on dask.distributed (an embedded LocalCluster on 127.0.0.1, one "
        "single-threaded worker per core, or --scheduler ADDRESS), write the tidy Parquet "
        "table OUT/campaign.parquet in completed batches (a rerun skips finished runs), then "
        "the report: validity map, paired design changes with 95 % intervals, Table 4's "
        "spread over the Eq. 10 draws. `skidder campaign report OUT` redoes the report from a "
        "table. docs/campaigns.md.")
    p.add_argument("spec", metavar="SPEC.toml|report", help="campaign file, or `report`")
    p.add_argument("target", nargs="?", metavar="OUT", help="with `report`: the campaign folder")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="campaign folder (default ./campaign-<name>)")
    p.add_argument("--dry-run", action="store_true",
                   help="print the number of runs and an estimate of the time, run nothing")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running dask scheduler (tcp://host:port) instead of a LocalCluster")
    p.add_argument("--workers", type=int, default=None,
                   help="workers of the embedded cluster (default one per core)")
    p.add_argument("--batch-size", type=int, default=None,
                   help="rows per Parquet part (default 2 x workers)")
    p.add_argument("--no-report", action="store_true", help="write the table only")
    p.add_argument("--json", action="store_true", help="print the summary JSON")
    p.set_defaults(func=run_campaign_cmd)


def _report(out: Path, as_json: bool) -> int:
    import json

    from skidder.bridge.campaign import campaign_report, read_table
    from skidder.bridge.display import write_campaign_report

    if not out.is_dir():
        raise CLIError(f"OUT: {str(out)!r} is not a campaign folder")
    rows = read_table(out)
    try:
        seed = json.loads((out / "campaign.json").read_text())["seed"]
    except (OSError, ValueError, KeyError):
        raise CLIError(f"OUT: {str(out / 'campaign.json')!r} missing or unreadable") from None
    summary = campaign_report(rows, campaign_seed=seed)
    paths = write_campaign_report(summary, out)
    if as_json:
        print(to_json({k: v for k, v in summary.items() if k != "table4_spread"}))
    else:
        _print_summary(summary, out, paths)
    return 0


def _print_summary(s, out, paths) -> None:
    print(f"{s['n_runs']} run{'' if s['n_runs'] == 1 else 's'}, {s['n_errors']} with an engine error")
    if not s["validity_map"] and s["n_runs"] > s["n_errors"]:
        print("no validity map: it sets contact runs against the linear model, and this campaign "
              "has none (tires = [\"contact\"] or [\"both\"])")
    for m in s["validity_map"]:
        print(f"validity map ({m['vehicle']} {m['params_set']}, tires {m['tires']}): "
              "|contact/linear - 1| of the band rms, mean over seeds")
        print(f"  {'terrain':>16} " + " ".join(f"{v:>14g}" for v in m["speeds_kmh"]) + "  km/h")
        for i, t in enumerate(m["terrains"]):
            cells = []
            for j in range(len(m["speeds_kmh"])):
                worst = max(m["channels"][ch]["mean"][i][j] for ch in m["channels"])
                cells.append(f"{worst:6.1%} lift {m['liftoff']['mean'][i][j]:4.0%}")
            print(f"  {t:>16} " + " ".join(f"{c:>14}" for c in cells))
    for e in s["designs"]:
        c = e["change"]["weighted"]
        print(f"{e['design']} vs nominal ({e['terrain']}, {e['speed_kmh']:g} km/h, "
              f"{len(e['replicates'])} seeds), weighted rms change [95 % CI]:")
        for ch, d in c.items():
            print(f"  {ch:6} " + "   ".join(
                f"{src} {d[src]['mean']:+.1%} [{d[src]['lo']:+.1%}, {d[src]['hi']:+.1%}]"
                for src in ("analytic", "bonded", "contact") if d[src]["n"]))
    print(f"wrote {out}/: campaign.parquet, " + ", ".join(p.name for p in paths))


def run_campaign_cmd(args) -> int:
    from skidder.bridge.campaign import load_spec, run_campaign

    if args.spec == "report" and not Path("report").is_file():
        if not args.target:
            raise CLIError("report: needs the campaign folder, `skidder campaign report OUT`")
        return _report(Path(args.target), args.json)
    if args.target:
        raise CLIError(f"OUT: unexpected {args.target!r} (use --out DIR)")
    if args.workers is not None and args.workers < 1:
        raise CLIError(f"--workers: {args.workers} must be >= 1")
    if args.batch_size is not None and args.batch_size < 1:
        raise CLIError(f"--batch-size: {args.batch_size} must be >= 1")
    spec = load_spec(args.spec)
    out = Path(args.out or f"campaign-{spec.name}")
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out: {str(out)!r} exists and is not a directory")
    runs = spec.runs()
    if args.dry_run:
        nw = args.workers or (os.cpu_count() or 1) if not args.scheduler else (args.workers or 1)
        est = spec.estimate_s(nw)
        unique = len({r.scenario.key for r in runs})
        print(f"campaign {spec.name}: {len(runs)} runs ({unique} distinct scenarios), "
              f"estimated {est:.0f} s ({est / 60:.1f} min) on {nw} worker(s) at "
              f"{spec.est_steps_per_s:.0f} steps/s each")
        return 0
    res = run_campaign(spec, out, scheduler=args.scheduler, n_workers=args.workers,
                       batch_size=args.batch_size, progress=True)
    print(f"campaign {spec.name}: {res.ran} run{'' if res.ran == 1 else 's'} made, "
          f"{res.skipped} found finished, "
          f"{res.errors} with an engine error, {res.wall_s:.1f} s; table {res.path}",
          file=sys.stderr)
    if args.no_report:
        return 0
    return _report(out, args.json)
