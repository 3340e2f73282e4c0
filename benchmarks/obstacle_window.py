"""Long obstacle runs in bounded memory (issue 27, item 5): peak memory of `run_twin` over
an obstacle scenario against its length, today's rule against the one before.

Each case runs in a fresh Python process (ru_maxrss is a high-water mark): a forestry
terrain (13-DOF table3, 5 km/h, both tire modes, record_s 30 s, seed 1) as long as the
given length, three obstacles spread along it (a rock under each track and a two-track
ditch, at 10 %, 50 % and 90 % of the analysed way), `run_twin` over the whole length (the
engine, the comparisons, the passages), then the summary. Now: past
OBSTACLE_WHOLE_RECORD_MAX_S the record is its first 30 s plus a window about each passage
and past WINDOW_MIN_M the terrain is windowed with the obstacles laid into its blocks
(docs/obstacles.md, 'Long runs: the passages' windows'). `--before`: the rule of before
(the whole record kept, the terrain held whole), by setting both thresholds to infinity. `--phases`: the resident
memory sampled every 0.2 s, its highest under each set of `run_twin`'s stages running
at the time (the heightfield, simulate, the reference, each comparison, the passages):
where the peak is.

Usage: python benchmarks/obstacle_window.py [--lengths 1000 10000 40000] [--before] [--phases]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, math, resource, sys, time
import numpy as np
from skidder.bridge.scenario import Scenario, _scenario
from skidder.bridge.studies import run_twin
from skidder.bridge.terrain import LEAD_RAMP_S, LEAD_SETTLE_S, _heightfield
length, before, phases = float(sys.argv[1]), sys.argv[2] == "1", sys.argv[3] == "1"
if len(sys.argv) > 4:       # a lower window threshold (a check of the windowed path, shorter)
    _heightfield.WINDOW_MIN_M = float(sys.argv[4])
if before:
    _scenario.OBSTACLE_WHOLE_RECORD_MAX_S = math.inf
    _heightfield.WINDOW_MIN_M = math.inf
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
V = 5 / 3.6
dur = round(length / V - (LEAD_RAMP_S + LEAD_SETTLE_S) - 8.0)     # the analysed seconds
way = V * dur
obs = [f"rock:x={0.1 * way:.1f},h=0.05,l=0.6,side=left",
       f"ditch:x={0.5 * way:.1f},depth=0.05,w=0.4",
       f"rock:x={0.9 * way:.1f},h=0.08,l=1.0,side=right"]
s = Scenario.create(terrain="forestry", speed_mps=V, duration_s=float(dur), seed=1, obstacles=obs)
t0 = time.perf_counter()
by_phase, running, done = {}, [], []
if phases:
    import threading
    from skidder.bridge.studies import _twin

    def rss_mb():
        with open("/proc/self/status") as f:
            return next(int(l.split()[1]) / 1024 for l in f if l.startswith("VmRSS"))

    def staged(name, fn):
        def call(*a, **k):
            running.append(name)
            try:
                return fn(*a, **k)
            finally:
                running.remove(name)
        return call

    for name in ("scenario_heightfield", "simulate", "analytic_reference", "compare",
                 "passage_analysis"):
        setattr(_twin, name, staged(name, getattr(_twin, name)))

    def sample():
        while not done:
            key = "+".join(sorted(running)) or "between"
            r = rss_mb()
            if r > by_phase.get(key, (0.0, 0.0))[0]:
                by_phase[key] = (r, time.perf_counter() - t0)
            time.sleep(0.2)
    threading.Thread(target=sample, daemon=True).start()
run = run_twin(s, progress=False)
summ = run.summary()
done.append(True)
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
r = run.results["contact"]
b = run.results["bonded"]
# the contact run's lag behind the bonded one at each passage: when each front wheel
# reaches the middle of the window's way, s
lag = [float(np.interp(0.5 * (wc.wheel_x_m.max(axis=1)[0] + wc.wheel_x_m.max(axis=1)[-1]),
                       wc.wheel_x_m.max(axis=1), wc.time_s)
             - np.interp(0.5 * (wc.wheel_x_m.max(axis=1)[0] + wc.wheel_x_m.max(axis=1)[-1]),
                         wb.wheel_x_m.max(axis=1), wb.time_s))
       for wc, wb in zip(r.windows, b.windows)]
print(json.dumps({"base_mb": base / 1024, "peak_mb": peak / 1024, "wall_s": wall,
                  "duration_s": dur, "windowed": run.hfield.source is not None,
                  "record_steps": int(r.time_s.size), "total_steps": int(r.total_steps),
                  "window_steps": [int(w.time_s.size) for w in r.windows],
                  "passage_windows": s.passage_windows, "contact_lag_s": lag,
                  "vdv_z_contact": [p["metrics"]["contact"]["z"]["vdv"] for p in summ["passages"]],
                  "vdv_z_bonded": [p["metrics"]["bonded"]["z"]["vdv"] for p in summ["passages"]],
                  "phases": by_phase}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lengths", type=float, nargs="+", default=[1000.0, 10000.0, 40000.0])
    ap.add_argument("--before", action="store_true",
                    help="the rule of before: the whole record, the terrain held whole")
    ap.add_argument("--phases", action="store_true",
                    help="the highest resident memory under each set of run_twin's stages")
    args = ap.parse_args(argv)
    for L in args.lengths:
        proc = subprocess.run([sys.executable, "-c", CHILD, repr(L), "1" if args.before else "0",
                               "1" if args.phases else "0"],
                              capture_output=True, text=True)
        if proc.returncode:
            print(f"{L / 1000:6.1f} km: failed\n{proc.stderr}", file=sys.stderr)
            return 1
        out = proc.stdout
        r = json.loads(out.strip().splitlines()[-1])
        kind = "before (whole record, whole grid)" if args.before else (
            f"now ({'windowed terrain' if r['windowed'] else 'whole grid'}, "
            f"{'record 30 s + windows' if r['passage_windows'] else 'whole record'})")
        print(f"{L / 1000:6.1f} km, {r['duration_s']} s analysed, {kind}: peak {r['peak_mb']:6.0f} MB "
              f"(imports {r['base_mb']:.0f}); record {r['record_steps']} of {r['total_steps']} steps, "
              f"windows {r['window_steps']} steps; contact run's lag at the passages "
              + ", ".join(f"{v:.3f}" for v in r["contact_lag_s"]) + f" s; {r['wall_s']:.0f} s "
              "wall; passages' seat VDV bonded "
              + ", ".join(f"{v:.4f}" for v in r["vdv_z_bonded"]) + ", contact "
              + ", ".join(f"{v:.4f}" for v in r["vdv_z_contact"]) + " m/s^1.75")
        for key, (mb, at) in sorted(r["phases"].items(), key=lambda kv: kv[1][1]):
            print(f"         highest under {key}: {mb:.0f} MB at {at:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
