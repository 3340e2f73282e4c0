"""Peak memory of a rollout against its simulated duration (issue 15, 'Memory').

Each case runs in a fresh Python process (ru_maxrss is a high-water mark): the
scenario's `run_twin` plus its summary, as `skidder rollout` does, 13-DOF over
forestry at 5 km/h. Prints the peak resident memory, the memory of the imports
alone, and what the run added per simulated second between the durations. Target:
peak <= 0.5 GB whatever the duration.

Usage: python benchmarks/memory.py [--durations 300 3600] [--tires bonded,contact]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
from skidder.bridge.scenario import Scenario
from skidder.bridge.studies import run_twin
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
s = Scenario.create("table3", vehicle="13dof", terrain="forestry", speed_mps=5 / 3.6,
                    duration_s=float(sys.argv[1]), seed=1, tires=tuple(sys.argv[2].split(",")))
t0 = time.perf_counter()
tw = run_twin(s, progress=False)
summary = tw.summary()
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"base_mb": base / 1024, "peak_mb": peak / 1024, "wall_s": wall,
                  "rms_z": {t: summary["channels"]["z"].get(k) for t, k in
                            (("bonded", "rms_engine"), ("contact", "rms_engine_contact"))},
                  "segments": summary["welch"]["segments"], "record_s": summary["record_s"]}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[300.0, 3600.0])
    ap.add_argument("--tires", default="bonded,contact")
    args = ap.parse_args(argv)
    rows = []
    for d in args.durations:
        out = subprocess.run([sys.executable, "-c", CHILD, repr(d), args.tires], check=True,
                             capture_output=True, text=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        rows.append((d, r))
        print(f"{d:7.0f} s analysed, tires {args.tires}: peak {r['peak_mb']:6.0f} MB "
              f"(imports {r['base_mb']:.0f} MB), {r['segments']} Welch segments, record "
              f"{r['record_s']:.0f} s, wall {r['wall_s']:.0f} s, seat z rms {r['rms_z']}")
    if len(rows) > 1:
        (d0, r0), (d1, r1) = rows[0], rows[-1]
        per = (r1["peak_mb"] - r0["peak_mb"]) / (d1 - d0)
        print(f"growth between {d0:.0f} and {d1:.0f} s: {per * 1e3:.1f} kB per simulated second "
              f"(was ~1,800 kB/s with full-rate series); peak {r1['peak_mb'] / 1024:.2f} GB "
              f"(target <= 0.5 GB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
