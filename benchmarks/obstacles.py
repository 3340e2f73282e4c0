"""Log sweep: both vehicles at 5 km/h over logs of 0.1-0.4 m on flat ground, disc tires.

    python benchmarks/obstacles.py [--speed-kmh 5] [--tire-shape disc] [--elements linear]

Prints a markdown table (docs/obstacles.md, 'Log sweep'): peak seat acceleration and VDV
of the three sources, airborne time, the linear model's error on peak and VDV.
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed-kmh", type=float, default=5.0)
    ap.add_argument("--tire-shape", default="disc")
    ap.add_argument("--elements", default="linear")
    ap.add_argument("--vehicles", nargs="+", default=["13dof", "3dof"])
    ap.add_argument("--json", default=None, help="also write the rows as JSON here")
    a = ap.parse_args()
    rows = sweep(vehicles=a.vehicles, speed_kmh=a.speed_kmh, tire_shape=a.tire_shape,
                 elements=a.elements)
    print(table(rows))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1, default=float)


if __name__ == "__main__":
    main()
