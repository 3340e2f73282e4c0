"""Cost of the operator's seat in the engine twin: a rollout with the seat against the same
rollout without it, in the same process, repeats interleaved (the cores are shared).

    python benchmarks/seat_engine.py [--repeats 5] [--duration-s 60] [--tires bonded]

Prints the median wall seconds of `simulate` (the native rollout and its chunk processing,
the seat's run-long series and its SeatStats included) and their ratio; and the engine's
seat alone on a shaker history (`seat_shaker_run`, 120 s of EM1).
"""

from __future__ import annotations

import argparse
import statistics
import time

from skidder import analytic
from skidder.bridge import engine as E
from skidder.bridge.scenario import Scenario
from skidder.bridge.studies import scenario_heightfield


def _spec(params, tires, duration_s):
    s = Scenario.create(params, terrain="forestry", speed_mps=5 / 3.6, duration_s=duration_s,
                        seed=0, tires=tires)
    hf = scenario_heightfield(s)
    em = E.build(s.params, tires=tires, hfield=hf, speed_mps=s.speed_mps, timestep_s=s.dt_s)
    return E.RunSpec(em, hf, s.speed_mps)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration-s", type=float, default=60.0)
    ap.add_argument("--tires", default="bonded", choices=("bonded", "contact"))
    a = ap.parse_args(argv)
    p = analytic.load_params("table3")
    specs = {"without": _spec(p, a.tires, a.duration_s),
             "with seat": _spec(p.replace(seat="suspension"), a.tires, a.duration_s)}
    times = {k: [] for k in specs}
    for _ in range(a.repeats):
        for k, sp in specs.items():
            t0 = time.perf_counter()
            E.simulate(sp, duration_s=a.duration_s, progress=False)
            times[k].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    for k, v in med.items():
        print(f"{k:10} {v:7.3f} s  ({a.duration_s:g} s {a.tires} forestry 5 km/h, median of {a.repeats})")
    print(f"ratio with/without: {med['with seat'] / med['without']:.3f}")
    h = analytic.shaker_history("EM1", duration_s=120.0, seed=0)
    seat = analytic.load_seat("suspension")
    ts = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        E.seat_shaker_run(seat, h)
        ts.append(time.perf_counter() - t0)
    print(f"seat alone on the shaker, 120 s EM1 at 1 ms: {statistics.median(ts):.3f} s")


if __name__ == "__main__":
    main()
