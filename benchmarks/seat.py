"""Speed of the seat tests: one SEAT evaluation of a seat on one class (the target is
<= 10 ms), vectorised over the band grid, against a loop over the same frequencies in
the same process; beside it the damping test, a shaker history and the time run.

    python benchmarks/seat.py [--repeats 30] [--seat suspension] [--class EM1]

Prints medians (the cores are shared: repeats interleave the cases).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from skidder import analytic
from skidder.analytic import _seatclass


def _loop_seat_factor(seat, name):
    """The same SEAT, one frequency at a time (the baseline)."""
    f = np.linspace(*analytic.INPUT_CLASSES[name].band_hz, analytic.SEAT_N_FREQ)
    num = den = 0.0
    prev = None
    for x in f:
        g = float(analytic.class_psd(name, x))
        w2 = abs(complex(analytic.weighting("Wk", x))) ** 2
        t2 = abs(complex(analytic.seat_transmissibility(seat, np.array([x]))[0])) ** 2
        cur = (x, g * w2 * t2, g * w2)
        if prev is not None:
            h = cur[0] - prev[0]
            num += 0.5 * h * (cur[1] + prev[1])
            den += 0.5 * h * (cur[2] + prev[2])
        prev = cur
    return math.sqrt(num / den)


def _time(fn, n):
    t = time.perf_counter()
    for _ in range(n):
        out = fn()
    return (time.perf_counter() - t) / n, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--seat", default="suspension")
    ap.add_argument("--class", dest="cls", default="EM1")
    args = ap.parse_args(argv)
    seat = analytic.load_seat(args.seat)
    analytic.seat_factor(seat, args.cls)                  # warm the class's cached grid
    cases = {
        "seat_factor (vectorised)": (lambda: analytic.seat_factor(seat, args.cls), 20),
        "seat_factor (cold: grid built)": (lambda: (_seatclass._grid.cache_clear(),
                                                    analytic.seat_factor(seat, args.cls))[1], 5),
        "seat_factor (loop baseline)": (lambda: _loop_seat_factor(seat, args.cls), 1),
        "damping_test": (lambda: analytic.damping_test(seat), 5),
        "travel_use": (lambda: analytic.travel_use(seat, args.cls), 20),
        "shaker_history 120 s": (lambda: analytic.shaker_history(args.cls, duration_s=120), 2),
    }
    hist = analytic.shaker_history(args.cls, duration_s=120)
    cases["seat_time_run 120 s"] = (lambda: analytic.seat_time_run(seat, hist), 2)
    times = {k: [] for k in cases}
    values = {}
    for _ in range(args.repeats):
        for k, (fn, n) in cases.items():
            dt, out = _time(fn, n)
            times[k].append(dt)
            values[k] = out
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"seat {seat.name}, class {args.cls}, {analytic.SEAT_N_FREQ} frequencies, "
          f"median of {args.repeats} interleaved repeats")
    for k, v in med.items():
        print(f"  {k:30} {1e3 * v:9.3f} ms")
    vec, loop = values["seat_factor (vectorised)"], values["seat_factor (loop baseline)"]
    print(f"  same SEAT both ways: {vec:.12f} {loop:.12f} (rel. diff {abs(vec / loop - 1):.1e})")
    print(f"  loop / vectorised: {med['seat_factor (loop baseline)'] / med['seat_factor (vectorised)']:.0f}x; "
          f"target <= 10 ms: {'met' if med['seat_factor (vectorised)'] <= 0.010 else 'MISSED'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
