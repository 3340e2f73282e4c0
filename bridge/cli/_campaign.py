"""``skidder campaign``: many rollouts on dask, one table, the validity map and design CIs."""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import threading
from pathlib import Path

from ._common import CLIError, quoted, to_json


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
                   help="workers of the embedded cluster, 1 .. 4 x the cores (default one per core)")
    p.add_argument("--batch-size", type=int, default=None,
                   help="rows per Parquet part, 1 .. 1000 (default 2 x workers); finished runs "
                   "reach the disk within 5 s whatever the size")
    p.add_argument("--no-report", action="store_true", help="write the table only")
    p.add_argument("--json", action="store_true", help="print the summary JSON")
    p.set_defaults(func=run_campaign_cmd)


def _report(out: Path, as_json: bool) -> int:
    import json

    from skidder.bridge.campaign import campaign_report, label_columns, read_table, result_columns
    from skidder.bridge.display import write_campaign_report

    if not out.is_dir():
        raise CLIError(f"OUT: {quoted(str(out), tail=True)} is not a campaign folder")
    rows = read_table(out, columns=label_columns() + result_columns())
    try:
        seed = json.loads((out / "campaign.json").read_text(encoding="utf-8"))["seed"]
    except (OSError, ValueError, KeyError, TypeError):
        raise CLIError(f"OUT: {quoted(str(out / 'campaign.json'), tail=True)} missing or unreadable") from None
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise CLIError(f"OUT: {quoted(str(out / 'campaign.json'), tail=True)}: seed {quoted(seed)}; "
                       "expected an integer in 0 .. 2^63-1")
    summary = campaign_report(rows, campaign_seed=seed)
    paths = write_campaign_report(summary, out)
    if as_json:
        print(to_json({k: v for k, v in summary.items() if k != "table4_spread"}))
    else:
        _print_summary(summary, out, paths)
    return 0


def _pct(v, fmt: str) -> str:
    """A percentage, or '—' where there is none (an interval from one seed)."""
    return "—" if v is None or not math.isfinite(v) else format(v, fmt)


def _num(v) -> str:
    """A count per hour, or '—' where there is none."""
    return "—" if v is None or not math.isfinite(v) else f"{v:,.0f}/h"


def _print_summary(s, out, paths) -> None:
    print(f"{s['n_runs']} run{'' if s['n_runs'] == 1 else 's'}, {s['n_errors']} with an engine error")
    if s.get("duplicates_dropped"):
        print(f"dropped {s['duplicates_dropped']} duplicate row(s): a run (key, design, parameter "
              "set) the table already held; copies are not seeds")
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
        if m.get("end_stops"):
            es = m["end_stops"]
            print("  seat end-stops (linear): time beyond a stop, crossings per hour")
            for i, t in enumerate(m["terrains"]):
                print(f"  {t:>16} " + " ".join(
                    f"{_pct(es['linear_fraction']['mean'][i][j], '5.1%') + ' ' + _num(es['linear_per_h']['mean'][i][j]):>14}"
                    for j in range(len(m["speeds_kmh"]))))
    for e in s["designs"]:
        c = e["change"]["weighted"]
        print(f"{e['design']} vs nominal ({e['terrain']}, {e['speed_kmh']:g} km/h, "
              f"{len(e['replicates'])} seeds), weighted rms change [95 % CI]:")
        for ch, d in c.items():
            print(f"  {ch:6} " + "   ".join(
                f"{src} {d[src]['mean']:+.1%} [{_pct(d[src]['lo'], '+.1%')}, "
                f"{_pct(d[src]['hi'], '+.1%')}]"
                for src in ("analytic", "bonded", "contact") if d[src]["n"]))
    print(f"wrote {out}/: campaign.parquet, " + ", ".join(p.name for p in paths))


def run_campaign_cmd(args) -> int:
    from skidder.bridge.campaign import (MAX_BATCH_SIZE, WORKERS_PER_CORE, load_spec, max_workers,
                                         run_campaign, scheduler_address)

    if args.spec == "report" and not Path("report").is_file():
        if not args.target:
            raise CLIError("report: needs the campaign folder, `skidder campaign report OUT`")
        return _report(Path(args.target), args.json)
    if args.target:
        raise CLIError(f"OUT: unexpected {args.target!r} (use --out DIR)")
    if args.workers is not None and not 1 <= args.workers <= max_workers():
        raise CLIError(f"--workers: {args.workers}; expected 1 .. {max_workers()} "
                       f"({WORKERS_PER_CORE} x this machine's {os.cpu_count() or 1} cores: "
                       "more processes only contend)")
    if args.batch_size is not None and not 1 <= args.batch_size <= MAX_BATCH_SIZE:
        raise CLIError(f"--batch-size: {args.batch_size}; expected 1 .. {MAX_BATCH_SIZE}")
    scheduler = (scheduler_address(args.scheduler, name="--scheduler")
                 if args.scheduler is not None else None)
    spec = load_spec(args.spec)
    # the name is checked to be a plain name, so the default folder is in the working folder
    out = Path(args.out) if args.out else Path(f"campaign-{spec.name}")
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out: {str(out)!r} exists and is not a directory")
    if args.dry_run:
        return _dry_run(spec, args, scheduler)
    with _quiet_dask(), _second_ctrl_c_exits():
        # the bar only on a terminal: in a pipe or a log its redraws are noise
        res = run_campaign(spec, out, scheduler=scheduler, n_workers=args.workers,
                           batch_size=args.batch_size, progress=sys.stderr.isatty())
    print(f"campaign {spec.name}: {res.ran} run{'' if res.ran == 1 else 's'} made, "
          f"{res.skipped} found finished, "
          f"{res.errors} with an engine error, {res.wall_s:.1f} s; table {res.path}",
          file=sys.stderr)
    if args.no_report:
        return 0
    return _report(out, args.json)


def _dry_run(spec, args, scheduler) -> int:
    """Counted from the axis lengths: answers at once for any spec within the cap."""
    nw = (args.workers or os.cpu_count() or 1) if not scheduler else (args.workers or 1)
    est = spec.estimate_s(nw)
    n, unique = spec.n_runs, spec.n_distinct()
    if args.json:
        print(to_json({"campaign": spec.name, "n_runs": n, "n_distinct": unique,
                       "estimate_s": est, "workers": nw,
                       "est_steps_per_s": spec.est_steps_per_s}))
        return 0
    print(f"campaign {spec.name}: {n} run{'' if n == 1 else 's'} ({unique} distinct scenarios), "
          f"estimated {est:.0f} s ({est / 60:.1f} min) on {nw} worker(s) at "
          f"{spec.est_steps_per_s:.0f} steps/s each")
    return 0


@contextlib.contextmanager
def _quiet_dask():
    """distributed's INFO lines (a worker closing, a stream closed on Ctrl-C) are not news
    to the user: errors only, here and (through the environment) in the worker processes."""
    import logging
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


@contextlib.contextmanager
def _second_ctrl_c_exits():
    """After a first Ctrl-C the campaign writes its finished rows, then closes its cluster
    (seconds); a second Ctrl-C ends the process at once, with the same one line."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    first = signal.getsignal(signal.SIGINT)
    seen = []

    def handler(signum, frame):
        if seen:
            os.write(2, b"skidder campaign: interrupted\n")
            os._exit(130)
        seen.append(signum)
        if callable(first):
            first(signum, frame)      # the command line's own: notes it, raises
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, first)
