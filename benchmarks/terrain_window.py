"""The moving heightfield window (issue 27, item 5): peak memory against the terrain's
length, and the window's cost per step against a fixed whole grid.

Memory: each case runs in a fresh Python process (ru_maxrss is a high-water mark). A
non-repeating two-track terrain (forestry, 13-DOF table3, 5 km/h, period_max_s=None) of
the given length is synthesised, the engine models of both tire modes built over it and
both run together for --run-s analysed seconds (record_s 30 s, as the CLI) — or, with
--full, for the whole length. The window's memory does not depend on how far the run
goes (the record stops at 30 s, the statistics are accumulated, the window is fixed in
size), so a short run over the long terrain measures the peak of a whole one except for
the blocks the run visits, which are the same size everywhere (4 kept); --full checks it.
`--whole` runs the same cases on today's whole grid (window=False).

Cost: one process, the same 1 km terrain whole and windowed (a 78 m window, moved every
~70 m), 120 s runs (148 s with the lead-in, 205 m: the window moves ~3 times) bonded and
contact alternated --repeats times: the ratio of CPU time per step (process time, the
native thread's and the main thread's; same process, runs interleaved, so the machine's
load is shared), each pair's and of the medians.

With --compare the child also makes the analytic reference and compares each run (what
`run_twin` adds: the reference's O(components) phasors and frequency responses).

Usage: python benchmarks/terrain_window.py [--lengths 1000 10000 40000] [--run-s 60]
       [--whole] [--full] [--compare] [--cost] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
import numpy as np
from skidder import analytic
from skidder.bridge.engine import RunSpec, build, simulate
from skidder.bridge.terrain import synthesize, LEAD_RAMP_S, LEAD_SETTLE_S
length, run_s, whole, full = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3] == "1", sys.argv[4] == "1"
with_compare = sys.argv[5] == "1"
tires = sys.argv[6].split(",")
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
p = analytic.load_params("table3")
V = 5 / 3.6
dur = length / V - (LEAD_RAMP_S + LEAD_SETTLE_S) - 8.0      # the analysed seconds of that length
t0 = time.perf_counter()
hf = synthesize(analytic.terrain("forestry"), p, speed_mps=V, duration_s=dur, seed=1,
                period_max_s=None, window=not whole)
t_syn = time.perf_counter() - t0
after_syn = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
ems = [build(p, vehicle="13dof", tires=t, hfield=hf, speed_mps=V) for t in tires]
t0 = time.perf_counter()
res = simulate([RunSpec(em, hf, V) for em in ems], duration_s=dur if full else run_s, progress=False,
               record_s=30.0)
wall = time.perf_counter() - t0
run_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t_cmp = 0.0
if with_compare:       # the analytic side as run_twin does it: the reference and each comparison
    from skidder.bridge.compare import analytic_reference, compare
    from skidder.bridge.scenario import Scenario
    t0 = time.perf_counter()
    lin = Scenario.create("table3", vehicle="13dof", terrain="forestry", speed_mps=V,
                          duration_s=60.0, seed=1).linear_model()
    ref = analytic_reference(lin, hf, V, res[0].dt_s)
    comps = [compare(r, ref) for r in res]
    t_cmp = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"base_mb": base / 1024, "synth_mb": after_syn / 1024, "peak_mb": peak / 1024,
                  "run_peak_mb": run_peak / 1024, "compare_s": t_cmp,
                  "synth_s": t_syn, "wall_s": wall, "km": hf.x_end_m / 1000,
                  "windowed": hf.source is not None, "columns": int(hf.n_columns),
                  "components": int(hf.meta["n_components"]),
                  "ran_s": float(res[0].total_steps * res[0].dt_s),
                  "x_end_m": float(res[0].wheel_x_m[-1].max())}))
"""

COST = r"""
import json, sys, time
import numpy as np
from skidder import analytic
from skidder.bridge.engine import RunSpec, build, simulate
from skidder.bridge.terrain import synthesize
repeats = int(sys.argv[1])
p = analytic.load_params("table3")
V = 5 / 3.6
kw = dict(speed_mps=V, duration_s=700.0, seed=1, period_max_s=None)
hfs = {"whole": synthesize(analytic.terrain("forestry"), p, window=False, **kw),
       "window": synthesize(analytic.terrain("forestry"), p, window=True, **kw)}
out = {}
for tires in ("bonded", "contact"):
    ems = {k: build(p, vehicle="13dof", tires=tires, hfield=h, speed_mps=V) for k, h in hfs.items()}
    walls = {k: [] for k in hfs}
    for _ in range(repeats):
        for k, h in hfs.items():
            # CPU time of the process (the native thread and the main thread's processing):
            # on a shared machine far steadier than wall time
            t0 = time.process_time()
            r = simulate(RunSpec(ems[k], h, V), duration_s=120.0, progress=False, record_s=30.0,
                         nthread=1)
            walls[k].append((time.process_time() - t0) / r.total_steps)
    out[tires] = {"us_per_step": {k: [1e6 * w for w in v] for k, v in walls.items()},
                  "ratio_window_over_whole": [w / h for w, h in zip(walls["window"], walls["whole"])],
                  "ratio_of_medians": float(np.median(walls["window"]) / np.median(walls["whole"])),
                  "window_cols": int(hfs["window"].z_m.shape[1])}
print(json.dumps(out))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lengths", type=float, nargs="+", default=[1000.0, 10000.0, 40000.0])
    ap.add_argument("--run-s", type=float, default=60.0)
    ap.add_argument("--whole", action="store_true", help="today's whole grid (window=False)")
    ap.add_argument("--full", action="store_true", help="run the whole length")
    ap.add_argument("--cost", action="store_true", help="the window's cost per step")
    ap.add_argument("--compare", action="store_true",
                    help="also the analytic reference and comparisons (as run_twin)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--tires", default="bonded,contact", help="the modes run together")
    args = ap.parse_args(argv)
    if args.cost:
        out = subprocess.run([sys.executable, "-c", COST, str(args.repeats)], check=True,
                             capture_output=True, text=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        for tires, v in r.items():
            print(f"{tires}: window ({v['window_cols']} columns) / whole grid, CPU time per step: "
              f"median ratio {v['ratio_of_medians']:.3f}; each pair "
                  + ", ".join(f"{x:.3f}" for x in v["ratio_window_over_whole"])
                  + f"  (us/step whole {[round(x, 2) for x in v['us_per_step']['whole']]}, "
                    f"window {[round(x, 2) for x in v['us_per_step']['window']]})")
        return 0
    for L in args.lengths:
        out = subprocess.run([sys.executable, "-c", CHILD, repr(L), repr(args.run_s),
                              "1" if args.whole else "0", "1" if args.full else "0",
                              "1" if args.compare else "0", args.tires],
                             check=True, capture_output=True, text=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        kind = ("window" if r["windowed"] else "whole grid") + f", {args.tires}"
        print(f"{L / 1000:6.1f} km ({kind}, {r['columns']} columns, {r['components']} cosines): "
              f"peak {r['peak_mb']:6.0f} MB (imports {r['base_mb']:.0f}, after synthesis "
              f"{r['synth_mb']:.0f}, after the runs {r['run_peak_mb']:.0f}), synthesis "
              f"{r['synth_s']:.1f} s, ran {r['ran_s']:.0f} s "
              f"({r['ran_s'] * 5 / 3.6 / 1000:.1f} km) in {r['wall_s']:.0f} s wall"
              + (f", reference + comparisons {r['compare_s']:.0f} s" if args.compare else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
