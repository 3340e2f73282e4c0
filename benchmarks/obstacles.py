"""Log sweep: both vehicles at 5 km/h over logs of 0.1-0.4 m on flat ground, disc tires.

    python benchmarks/obstacles.py [--speed-kmh 5] [--tire-shape disc] [--elements linear]
    python benchmarks/obstacles.py --compare-elements
    python benchmarks/obstacles.py --figure 13dof 0.3 docs/img/log_elements_13dof.png

Prints a markdown table (docs/obstacles.md, 'Log sweep'): peak seat acceleration and VDV
of the three sources, airborne time, the linear model's error on peak and VDV. With
``--compare-elements`` both sweeps and the table of docs/obstacles.md, 'Elements along
the real geometry': the contact run with linear and with geometric elements side by side
(the bonded run and the linear model do not depend on the elements).
"""

from __future__ import annotations

import argparse
import json
import time


from skidder.bridge.scenario import Scenario
from skidder.bridge.studies import run_twin


def sweep(diameters=(0.1, 0.2, 0.3, 0.4), vehicles=("13dof", "3dof"), *, speed_kmh=5.0,
          tire_shape="disc", elements="linear", x_m=3.0):
    rows = []
    for vehicle in vehicles:
        for d in diameters:
            s = Scenario.create(vehicle=vehicle, terrain="flat", speed_mps=speed_kmh / 3.6,
                                duration_s=16.0, obstacles=[f"log:x={x_m},d={d}"],
                                tire_shape=tire_shape, elements=elements)
            t0 = time.time()
            try:
                run = run_twin(s, progress=False)
            except Exception as exc:      # a numerical failure is a result of the sweep
                rows.append({"vehicle": vehicle, "d": d, "error": str(exc)[:120]})
                continue
            ps = run.passages[0].summary(s.params.T)
            m = ps["metrics"]
            rows.append({"vehicle": vehicle, "d": d, "wall_s": time.time() - t0,
                         "peak": {k: m[k]["z"]["peak"] for k in m},
                         "vdv": {k: m[k]["z"]["vdv"] for k in m},
                         "theta_peak": {k: m[k]["theta"]["peak"] for k in m},
                         "airborne_s": ps["airborne_s_per_wheel"],
                         "err": ps["linear_error_vs_contact"],
                         "err_bonded": ps["linear_error_vs_bonded"],
                         "usable": ps["linear_usable"]})
    return rows


def table(rows) -> str:
    out = ["| vehicle | log d m | peak z contact / bonded / linear m/s² | VDV z contact / bonded / linear m/s^1.75 "
           "| airborne s (wheels 1-4) | linear err peak z, VDV z vs contact | linear err peak θ, VDV θ | linear vs bonded peak z, VDV z | linear usable |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            out.append(f"| {r['vehicle']} | {r['d']} | failed: {r['error']} | | | | | | |")
            continue
        p, v, e, eb = r["peak"], r["vdv"], r["err"], r["err_bonded"]
        out.append(f"| {r['vehicle']} | {r['d']:.1f} | {p['contact']:.2f} / {p['bonded']:.2f} / {p['linear']:.2f} "
                   f"| {v['contact']:.2f} / {v['bonded']:.2f} / {v['linear']:.2f} "
                   f"| {' / '.join(f'{a:.3f}' for a in r['airborne_s'])} "
                   f"| {e['z']['peak']:+.1%}, {e['z']['vdv']:+.1%} | {e['theta']['peak']:+.1%}, {e['theta']['vdv']:+.1%} "
                   f"| {eb['z']['peak']:+.1%}, {eb['z']['vdv']:+.1%} | {'yes' if r['usable'] else 'no'} |")
    return "\n".join(out)


def compare_table(lin_rows, geo_rows) -> str:
    """Contact runs with linear vs geometric elements, per vehicle and log (same order)."""
    out = ["| vehicle | log d m | peak z m/s² geometric / linear el. (linear model) "
           "| VDV z m/s^1.75 geometric / linear el. (linear model) | peak θ rad/s² geometric / linear el. "
           "| airborne s wheels 1-4, geometric | airborne s wheels 1-4, linear el. "
           "| linear-model err peak z, VDV z vs geometric | vs linear el. |",
           "|---|---|---|---|---|---|---|---|---|"]
    for a, g in zip(lin_rows, geo_rows):
        head = f"| {g['vehicle']} | {g['d']:.1f} "
        bad = [r for r in (g, a) if "error" in r]
        if bad:
            out.append(head + f"| failed: {bad[0]['error']} | | | | | | |")
            continue
        air = lambda r: " / ".join(f"{x:.3f}" for x in r["airborne_s"])
        out.append(head + f"| {g['peak']['contact']:.2f} / {a['peak']['contact']:.2f} ({g['peak']['linear']:.2f}) "
                   f"| {g['vdv']['contact']:.2f} / {a['vdv']['contact']:.2f} ({g['vdv']['linear']:.2f}) "
                   f"| {g['theta_peak']['contact']:.2f} / {a['theta_peak']['contact']:.2f} "
                   f"| {air(g)} | {air(a)} "
                   f"| {g['err']['z']['peak']:+.1%}, {g['err']['z']['vdv']:+.1%} "
                   f"| {a['err']['z']['peak']:+.1%}, {a['err']['z']['vdv']:+.1%} |")
    return "\n".join(out)


def elements_figure(vehicle: str, d: float, path, *, speed_kmh=5.0, tire_shape="disc", x_m=3.0):
    """One log passage, the contact run with geometric and with linear elements and the
    linear model, overlaid per channel (viz.plot_passage); airborne bars: geometric run.
    Written to ``path`` (PNG)."""
    from skidder import viz
    runs = {}
    for el in ("geometric", "linear"):
        s = Scenario.create(vehicle=vehicle, terrain="flat", speed_mps=speed_kmh / 3.6,
                            duration_s=16.0, obstacles=[f"log:x={x_m},d={d}"],
                            tire_shape=tire_shape, elements=el)
        runs[el] = run_twin(s, progress=False).passages[0]
    g, a = runs["geometric"], runs["linear"]
    series = {"contact, geometric": g.series["contact"], "contact, linear el.": a.series["contact"],
              "linear model": g.series["linear"]}
    metrics = {"contact, geometric": g.metrics["contact"], "contact, linear el.": a.metrics["contact"],
               "linear model": g.metrics["linear"]}
    fig = viz.plot_passage(g.time_s, series, metrics=metrics, airborne=g.airborne,
                           title=f"{vehicle}, log d = {d} m, {speed_kmh:g} km/h, {tire_shape} tires")
    fig.savefig(path, dpi=90)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed-kmh", type=float, default=5.0)
    ap.add_argument("--tire-shape", default="disc")
    ap.add_argument("--elements", default="linear")
    ap.add_argument("--vehicles", nargs="+", default=["13dof", "3dof"])
    ap.add_argument("--json", default=None, help="also write the rows as JSON here")
    ap.add_argument("--compare-elements", action="store_true",
                    help="run linear and geometric elements and print both tables and their comparison")
    ap.add_argument("--figure", nargs=3, metavar=("VEHICLE", "D_M", "PNG"), default=None,
                    help="write the linear-vs-geometric passage figure of one log and stop")
    a = ap.parse_args()
    if a.figure:
        vehicle, d, path = a.figure
        print(elements_figure(vehicle, float(d), path, speed_kmh=a.speed_kmh, tire_shape=a.tire_shape))
        return
    if a.compare_elements:
        both = {el: sweep(vehicles=a.vehicles, speed_kmh=a.speed_kmh, tire_shape=a.tire_shape,
                          elements=el) for el in ("linear", "geometric")}
        for el, rows in both.items():
            print(f"elements = {el}\n{table(rows)}\n")
        print(compare_table(both["linear"], both["geometric"]))
        if a.json:
            with open(a.json, "w") as f:
                json.dump(both, f, indent=1, default=float)
        return
    rows = sweep(vehicles=a.vehicles, speed_kmh=a.speed_kmh, tire_shape=a.tire_shape,
                 elements=a.elements)
    print(table(rows))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1, default=float)


if __name__ == "__main__":
    main()
