"""The design question's headline table and figure (issue 28, item 5), linear models.

Axle suspension alone, seat alone, both, neither: A(8) (EU, 8 h) at the operator (the
seat-occupant interface) and end-stop impacts per hour (the linear model's Rice
crossings of either stop level) on forestry and pasture at 5 and 10 km/h.
"No axle suspension" is table3-unsuspended (3-DOF), "no suspension seat" the shipped
cushion seat; the wheel input is the expectation over Eq. (10)'s cross-slope draws
(paper-mean) on `skidder response`'s grid (0.1-30 Hz at 0.01 Hz), band 0.5-20 Hz.
With ``--optimize`` the design `skidder optimize --seat suspension` chooses on
forestry at 5 km/h is added as a fifth case. With ``--figure PATH`` the grouped-bar
figure is written (viz draws, bridge writes).

    python benchmarks/seat_design.py [--optimize] [--figure docs/img/seat_four_way.png]
"""

from __future__ import annotations

import argparse

import numpy as np

from skidder import analytic, viz
from skidder.bridge.display import save_figure
from skidder.bridge.studies import FOUR_WAY_CELLS, four_way, four_way_cases, optimize_seat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--optimize", action="store_true", help="add the optimised design (pop 100 x gen 100)")
    ap.add_argument("--figure", default=None, metavar="PATH", help="write the figure (.png/.svg)")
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
    rows = four_way(cases=four_way_cases(extra=extra))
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
    if args.figure:
        groups = [f"{t} {v:g} km/h" for t, v in FOUR_WAY_CELLS]
        grid = lambda key: np.array([[next(r[key] for r in rows if r["label"] == lab and   # noqa: E731
                                           (r["terrain"], r["speed_kmh"]) == cell)
                                      for lab in labels] for cell in FOUR_WAY_CELLS])
        fig = viz.plot_grouped_bars(groups, labels, {
            "A(8) at the operator, EU (m/s²)": grid("a8_operator"),
            "interface a_wz, Wk (m/s²)": grid("interface_z_weighted"),
            "end-stop impacts / h (linear, Rice)": grid("impacts_per_h")},
            log=("end-stop impacts / h (linear, Rice)",),
            title="Axle suspension and seat (linear model; engine confirmation pending)")
        print("figure:", save_figure(fig, args.figure))


if __name__ == "__main__":
    main()
