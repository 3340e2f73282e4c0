"""The design question's headline table and figure (issue 28, item 5), linear models.

Axle suspension alone, seat alone, both, neither: A(8) (EU, 8 h) at the operator (the
seat-occupant interface) and end-stop impacts per hour (the linear model's Rice
crossings of either stop level) on forestry and pasture at 5 and 10 km/h.
"No axle suspension" is table3-unsuspended (3-DOF), "no suspension seat" the shipped
cushion seat; the wheel input is the expectation over Eq. (10)'s cross-slope draws
(paper-mean) on `skidder response`'s grid (0.1-30 Hz at 0.01 Hz), band 0.5-20 Hz.
With ``--optimize`` the design `skidder optimize --seat suspension` chooses on
forestry at 5 km/h is added as a fifth case. With ``--figure PATH`` the grouped-bar
figure is written (viz draws, bridge writes). With ``--confirm-engine`` every case is
also run on the engine twin (contact tires, the seat's stops and friction; ``--seeds``
heightfields of ``--duration`` analysed seconds, ``--workers`` processes) and the table
and figure carry the engine's A(8) and end-stop impacts per hour with Student-t 95 %
intervals over the seeds beside the linear values.

    python benchmarks/seat_design.py [--optimize] [--confirm-engine [--seeds 4]
        [--duration 60] [--workers 2]] [--figure docs/img/seat_four_way.png]
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy import stats

from skidder import analytic, viz
from skidder.bridge.display import save_figure
from skidder.bridge.studies import (ENGINE_CONFIRM_DURATION_S, FOUR_WAY_CELLS, engine_confirmation,
                                   engine_seat_run, four_way, four_way_cases, optimize_seat)


def _one(job):
    case, seed, duration_s = job
    return engine_seat_run(case, seed, duration_s=duration_s)


def _engine(cases, seeds, duration_s, workers):
    """engine_confirmation over a process pool: every (case, seed) run once, then read."""
    jobs = [(c, s, duration_s) for c in cases for s in seeds]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as ex:
        got = list(ex.map(_one, jobs))
    wall = time.perf_counter() - t0
    done = {(id(c), s): g for (c, s, _), g in zip(jobs, got)}
    rows = engine_confirmation(cases, lambda c, s: done[(id(c), s)], seeds=seeds)
    for row, c in zip(rows, cases):
        row["duration_s"] = duration_s
        row["extra"] = {k: float(np.mean([done[(id(c), s)][k] for s in seeds]))
                        for k in ("a8_floor", "travel_peak_up_m", "travel_peak_down_m",
                                  "stop_fraction", "stick_fraction")}
    print(f"engine: {len(jobs)} runs of {duration_s:g} s analysed, {workers} workers, "
          f"{wall:.0f} s wall (runs {sum(g['wall_s'] for g in got):.0f} s)")
    return rows


def _ci(d, fmt="{:.2f}"):
    if d["lo"] is None:
        return fmt.format(d["mean"])
    return f"{fmt.format(d['mean'])} ({fmt.format(d['lo'])}–{fmt.format(d['hi'])})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--optimize", action="store_true", help="add the optimised design (pop 100 x gen 100)")
    ap.add_argument("--figure", default=None, metavar="PATH", help="write the figure (.png/.svg)")
    ap.add_argument("--confirm-engine", action="store_true",
                    help="run every case on the engine twin (contact tires) over --seeds")
    ap.add_argument("--seeds", type=int, default=4, help="heightfield seeds 0..N-1 (default 4)")
    ap.add_argument("--duration", type=float, default=ENGINE_CONFIRM_DURATION_S,
                    help="analysed seconds per engine run")
    ap.add_argument("--engine-json", default=None, metavar="PATH",
                    help="with --confirm-engine: also write the engine rows there; without it: "
                         "read them from there instead of running")
    ap.add_argument("--workers", type=int, default=2, help="engine processes (default 2)")
    args = ap.parse_args()
    extra = {}
    if args.optimize:
        p = analytic.load_params("table3").replace(seat="suspension")
        r = optimize_seat(p, analytic.design_inputs(p, analytic.terrain("forestry"), 5 / 3.6),
                          pop=100, gen=100, seed=0)
        x = dict(zip(r.names, r.chosen_X))
        seat = p.seat.replace(name="optimised", k_N_m=x.pop("seat_k"), c_Ns_m=x.pop("seat_c"))
        extra["both, optimised"] = p.replace(seat=seat, **x)
        print("optimised (forestry 5 km/h, " + r.rule + "): "
              + ", ".join(f"{n} {v:.4g}" for n, v in zip(r.names, r.chosen_X)))
    cases = four_way_cases(extra=extra)
    rows = four_way(cases=cases)
    eng = None
    if args.confirm_engine:
        eng = _engine(cases, list(range(args.seeds)), args.duration, args.workers)
        if args.engine_json:
            Path(args.engine_json).write_text(json.dumps(eng, indent=1))
    elif args.engine_json:
        eng = json.loads(Path(args.engine_json).read_text())
    labels = list(dict.fromkeys(r["label"] for r in rows))
    print("| terrain, speed | case | vehicle | seat | A(8) operator (m/s²) | A(8) floor | "
          "interface a_wz | floor a_wz | 1.4 a_wx, 1.4 a_wy at the seat | travel rms | "
          "P(beyond a stop) | impacts / h (linear) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['terrain']}, {r['speed_kmh']:g} km/h | {r['label']} | {r['params']} | "
              f"{r['seat']} | {r['a8_operator']:.2f} | {r['a8_floor']:.2f} | "
              f"{r['interface_z_weighted']:.2f} | {r['floor_z_weighted']:.2f} | "
              f"{1.4 * r['x_weighted']:.2f}, {1.4 * r['y_weighted']:.2f} | "
              f"{r['travel_rms_m'] * 1e3:.1f} mm | {r['stop_fraction']:.1%} | "
              f"{r['impacts_per_h']:,.0f} |")
    if eng:
        print()
        print(f"engine twin, contact tires, {eng[0]['duration_s']:g} s analysed, seeds {eng[0]['seeds']}: "
              "mean (Student-t 95 % interval)")
        print("| terrain, speed | case | A(8) operator, linear | A(8) operator, engine | "
              "A(8) floor, engine | impacts / h, linear (Rice) | impacts / h, engine | "
              "travel peak up / down mm | time on a stop | stick |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for r, e in zip(rows, eng):
            x = e["extra"]
            print(f"| {r['terrain']}, {r['speed_kmh']:g} km/h | {r['label']} | {r['a8_operator']:.2f} | "
                  f"{_ci(e['a8'])} | {x['a8_floor']:.2f} | {r['impacts_per_h']:,.0f} | "
                  f"{_ci(e['impacts_per_h'], '{:,.0f}')} | {x['travel_peak_up_m'] * 1e3:.1f} / "
                  f"{x['travel_peak_down_m'] * 1e3:.1f} | {x['stop_fraction']:.1%} | "
                  f"{x['stick_fraction']:.1%} |")
        # the cases share each seed's heightfield: paired differences are the sharper test
        print()
        print("paired differences of the engine's A(8) at the operator over the same seeds, "
              "mean (Student-t 95 %), m/s²:")
        pairs = (("both", "axle suspension alone"), ("seat alone", "neither"),
                 ("both, optimised", "both"))
        for cell in FOUR_WAY_CELLS:
            got = {e["label"]: np.array(e["a8"]["values"]) for e in eng
                   if (e["terrain"], e["speed_kmh"]) == cell}
            parts = []
            for a, b in pairs:
                if a in got and b in got:
                    d = got[a] - got[b]
                    lo, hi = stats.t.interval(0.95, d.size - 1, loc=d.mean(), scale=stats.sem(d))
                    parts.append(f"{a} - {b} {d.mean():+.2f} ({lo:+.2f} .. {hi:+.2f})")
            print(f"  {cell[0]} {cell[1]:g} km/h: " + "; ".join(parts))
    if args.figure:
        groups = [f"{t} {v:g} km/h" for t, v in FOUR_WAY_CELLS]
        grid = lambda key: np.array([[next(r[key] for r in rows if r["label"] == lab and   # noqa: E731
                                           (r["terrain"], r["speed_kmh"]) == cell)
                                      for lab in labels] for cell in FOUR_WAY_CELLS])
        if eng is None:
            fig = viz.plot_grouped_bars(groups, labels, {
                "A(8) at the operator, EU (m/s²)": grid("a8_operator"),
                "interface a_wz, Wk (m/s²)": grid("interface_z_weighted"),
                "end-stop impacts / h (linear, Rice)": grid("impacts_per_h")},
                log=("end-stop impacts / h (linear, Rice)",),
                title="Axle suspension and seat (linear model only)")
        else:
            def egrid(key, part):
                return np.array([[next(e[key][part] for e in eng if e["label"] == lab and
                                       (e["terrain"], e["speed_kmh"]) == cell)
                                  for lab in labels] for cell in FOUR_WAY_CELLS], dtype=float)
            a8e, impe = "A(8) at the operator, engine (m/s²)", "end-stop impacts / h, engine"
            fig = viz.plot_grouped_bars(groups, labels, {
                "A(8) at the operator, linear (m/s²)": grid("a8_operator"),
                a8e: egrid("a8", "mean"),
                "end-stop impacts / h, linear (Rice)": grid("impacts_per_h"),
                impe: egrid("impacts_per_h", "mean")},
                errors={a8e: np.stack([egrid("a8", "lo"), egrid("a8", "hi")]),
                        impe: np.stack([egrid("impacts_per_h", "lo"), egrid("impacts_per_h", "hi")])},
                log=("end-stop impacts / h, linear (Rice)", impe),
                title=f"Axle suspension and seat: linear model and engine twin (contact tires, "
                      f"{eng[0]['n']} seeds x {eng[0]['duration_s']:g} s, 95 % intervals)")
        print("figure:", save_figure(fig, args.figure))


if __name__ == "__main__":
    main()
