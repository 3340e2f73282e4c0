"""The batched design evaluator with the seat against the one without (issue 28, item 7).

In this one process, on the same random designs in the paper's box (and the seat's
box, `analytic.SEAT_BOUNDS`), on the design grid (forestry, 5 km/h, paper-mean):
- baseline: `RideBatch.rms` of the vehicle without a seat over k_y, k_z, k_t, c_z
  (13 coordinates, three output rows);
- with the seat: `SeatBatch.evaluate` over k_y, k_z, k_t, c_z, seat_k, seat_c with the
  shipped suspension seat (15 coordinates with the Fairley-Griffin occupant, five rows,
  weighted rms at floor and interface, A(8), travel and stop risk).
Repeats are interleaved and the median of each is printed, with the ratio (the
issue asks <= 1.5).

    python benchmarks/seat_batch.py [--n 2000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from skidder import analytic
from skidder.analytic import PAPER_BOUNDS, SEAT_BOUNDS, RideBatch, SeatBatch, design_inputs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="designs per call")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seat", default="suspension")
    args = ap.parse_args()
    p = analytic.load_params("table3")
    ps = p.replace(seat=args.seat)
    inputs = design_inputs(p, analytic.terrain("forestry"), 5 / 3.6)
    names = ("ky", "kz", "kt", "cz", "seat_k", "seat_c")
    bounds = {**PAPER_BOUNDS, **SEAT_BOUNDS}
    lo, hi = np.array([bounds[k] for k in names]).T
    X = lo + (hi - lo) * np.random.default_rng(0).random((args.n, len(names)))
    base, seat = RideBatch(p, names[:4], inputs), SeatBatch(ps, names, inputs)
    base.rms(X[:8, :4]), seat.evaluate(X[:8])        # warm up
    tb, ts = [], []
    for _ in range(args.repeats):
        t = time.perf_counter(); base.rms(X[:, :4]); tb.append(time.perf_counter() - t)
        t = time.perf_counter(); seat.evaluate(X); ts.append(time.perf_counter() - t)
    mb, ms = statistics.median(tb), statistics.median(ts)
    print(f"{args.n} designs, {inputs.freq_hz.size} frequencies, {args.repeats} interleaved repeats")
    print(f"without the seat (RideBatch.rms, 13 coordinates): {mb:.3f} s  ({args.n / mb:,.0f} designs/s)")
    print(f"with the seat   (SeatBatch.evaluate, {seat.model.n} coordinates): {ms:.3f} s  "
          f"({args.n / ms:,.0f} designs/s)")
    print(f"ratio with / without: {ms / mb:.2f} (issue 28 asks <= 1.5)")


if __name__ == "__main__":
    main()
