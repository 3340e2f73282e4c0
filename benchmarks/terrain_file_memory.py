"""A long terrain FILE in bounded memory: peak resident memory of `skidder terrain FILE`
and of a rollout over it, against the file's length (1 km, 10 km, 40 km = an 8 h shift
at 5 km/h), OpenCRG and two-track CSV.

The files: `skidder terrain export --crg` of the forestry terrain at 5 km/h for the
analysed duration that length needs (700 s, 7200 s, 28800 s: KRBI float32, 4 long
sections, 1 cm), and a two-track CSV of the same tracks (`distance_m,right_m,left_m`,
one row a centimetre: 160 MB at 40 km). Each case runs in a fresh process; ru_maxrss is
its high-water mark, read after each stage (imports, then each step below), so the
stage at which the peak is reached says where the memory goes.

- analysis: `skidder terrain FILE --json` (the CLI's own main, in the child).
- rollout: what `skidder rollout --terrain FILE --duration-s D` does with the file
  (13-DOF table3, 5 km/h, both tire modes, D the whole file): the CLI's check
  (`file_terrain`: the tracks, the fit, the spectra), then `run_twin` (the heightfield,
  the measured 4 x 4 input, both engine models, the rollouts, the reference and the
  comparisons) and the summary. The rollouts run --run-s s of D (the engine's memory
  does not grow with the distance run: the record stops at 30 s, the statistics are
  accumulated, the window is fixed; --full runs the whole file, --tires one mode), the rest
  sees the whole file. --outputs also writes the CLI's files.

Usage: python benchmarks/terrain_file_memory.py [--lengths 1000 10000 40000]
       [--kinds crg csv] [--what analysis rollout] [--run-s 20] [--dir DIR] [--outputs]
       [--python OTHER_ENV/bin/python] [--json FILE] [--full] [--tires both|bonded|contact]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

V = 5 / 3.6

CHILD_ANALYSIS = r"""
import io, json, resource, sys, contextlib
rss = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
from skidder.bridge.cli import main
import skidder.bridge.terrain, skidder.analytic
stages = {"imports": rss()}
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    rc = main(["terrain", sys.argv[1], "--json"])
stages["analysis"] = rss()
out = json.loads(buf.getvalue())
print(json.dumps({"rc": rc, "stages": stages,
                  "alpha": [t["fit"]["alpha"] for t in out["analysis"]["tracks"].values()],
                  "n_segments": out["analysis"]["welch"]["n_segments"]}))
"""

CHILD_ROLLOUT = r"""
import json, resource, sys, tempfile, time
rss = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
path, dur, run_s, outputs = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4] == "1"
tires = sys.argv[5]
from skidder import analytic
from skidder.bridge.scenario import Scenario
from skidder.bridge.studies import _twin, run_twin
from skidder.bridge.cli._common import file_terrain
stages = {"imports": rss()}
p = analytic.load_params("table3")
V = 5 / 3.6
_, psd, _ = file_terrain(path, p, speed_mps=V, duration_s=dur)   # the CLI's check
stages["cli_check"] = rss()
s = Scenario.create(p, vehicle="13dof", speed_mps=V, duration_s=dur, seed=0,
                    terrain=psd, terrain_file=path, record_s=30.0, tires=tires)
stages["scenario"] = rss()
hf = _twin.scenario_heightfield(s)
stages["heightfield"] = rss()
windowed = hf.source is not None
del hf
sim = _twin.simulate
def short(specs, *, duration_s, **kw):      # the rollouts run run_s of the whole file
    return sim(specs, duration_s=min(run_s, duration_s), **kw)
_twin.simulate = short
t0 = time.perf_counter()
run = run_twin(s, progress=False)
wall = time.perf_counter() - t0
stages["run_twin"] = rss()
summ = run.summary()
stages["summary"] = rss()
outputs_error = None
if outputs:
    from skidder.bridge.display import write_rollout_outputs
    with tempfile.TemporaryDirectory() as tmp:
        try:
            write_rollout_outputs(run, tmp, summary=summ)
            stages["outputs"] = rss()
        except Exception as exc:         # an install that cannot write them (before)
            outputs_error = f"{type(exc).__name__}: {exc}"
print(json.dumps({"stages": stages, "windowed": windowed, "outputs_error": outputs_error,
                  "columns": int(run.hfield.n_columns), "wall_s": wall,
                  "ran_s": float(next(iter(run.results.values())).total_steps * s.dt_s),
                  "rms_z": summ["channels"]["z"]["rms_analytic"],
                  "ratio_z": summ["channels"]["z"].get("ratio")}))
"""


def make_files(folder: Path, length_m: float, kinds) -> dict:
    """The export of the forestry terrain for `length_m` of file (CRG) and its two tracks
    as CSV; {kind: (path, analysed duration s)}."""
    dur = {1000.0: 700.0, 10000.0: 7200.0, 40000.0: 28800.0}.get(length_m, length_m / V - 20.0)
    crg = folder / f"t{int(length_m)}.crg"
    if not crg.exists():
        subprocess.run([sys.executable, "-m", "skidder.bridge.cli", "terrain", "export",
                        "--duration-s", repr(dur), "--crg", str(crg)], check=True,
                       capture_output=True)
    out = {"crg": (crg, dur)}
    if "csv" in kinds:
        csv = folder / f"t{int(length_m)}.csv"
        if not csv.exists():
            subprocess.run([sys.executable, "-c", WRITE_CSV, str(crg), str(csv)], check=True)
        out["csv"] = (csv, dur)
    return out


WRITE_CSV = r"""
import sys, numpy as np
from skidder.bridge.terrain import read_profile
p = read_profile(sys.argv[1], half_track_m=1.81)
with open(sys.argv[2], "w") as f:
    f.write("# the tracks of " + sys.argv[1] + "\ndistance_m,right_m,left_m\n")
    np.savetxt(f, np.column_stack([p.distance_m - p.distance_m[0], p.z_m]),
               fmt=["%.9f", "%.9g", "%.9g"], delimiter=",")
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lengths", type=float, nargs="+", default=[1000.0, 10000.0, 40000.0])
    ap.add_argument("--kinds", nargs="+", default=["crg", "csv"], choices=["crg", "csv"])
    ap.add_argument("--what", nargs="+", default=["analysis", "rollout"],
                    choices=["analysis", "rollout"])
    ap.add_argument("--run-s", type=float, default=20.0)
    ap.add_argument("--full", action="store_true", help="run the rollouts over the whole file")
    ap.add_argument("--tires", default="both", choices=["both", "bonded", "contact"])
    ap.add_argument("--dir", default=None, help="keep the files here (default a temporary folder)")
    ap.add_argument("--outputs", action="store_true", help="also write the rollout's files")
    ap.add_argument("--json", default=None, help="write every case's numbers to this file")
    ap.add_argument("--python", default=sys.executable,
                    help="the interpreter of the install measured (e.g. one of main before the "
                    "change, for the 'before' column); the files are made with the running one")
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(a.dir or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for L in a.lengths:
            files = make_files(folder, L, a.kinds)
            for kind in a.kinds:
                path, dur = files[kind]
                for what in a.what:
                    args = ([CHILD_ANALYSIS, str(path)] if what == "analysis" else
                            [CHILD_ROLLOUT, str(path), repr(dur),
                             repr(float("inf") if a.full else a.run_s),
                             "1" if a.outputs else "0", a.tires])
                    r = subprocess.run([a.python, "-c", *args], capture_output=True,
                                       text=True)
                    if r.returncode != 0:
                        err = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "?"
                        print(f"{L / 1000:6.1f} km {kind} {what}: failed: {err}")
                        rows.append({"km": L / 1000, "kind": kind, "what": what, "error": err})
                        continue
                    res = json.loads(r.stdout.strip().splitlines()[-1])
                    st = res["stages"]
                    peak = max(st.values())
                    where = max(st, key=st.get)
                    steps = ", ".join(f"{k} {v:.0f}" for k, v in st.items())
                    extra = (f"; windowed {res['windowed']}, {res['columns']} columns, "
                             f"ran {res['ran_s']:.0f} s (with the lead-in) in {res['wall_s']:.0f} s of wall"
                             + (f"; outputs failed: {res['outputs_error'][:120]}"
                                if res.get("outputs_error") else "")
                             if what == "rollout" else "")
                    print(f"{L / 1000:6.1f} km {kind:3} {what:8}: peak {peak:6.0f} MB at "
                          f"'{where}' (after each stage: {steps}){extra}", flush=True)
                    rows.append({"km": L / 1000, "kind": kind, "what": what, "file_mb":
                                 path.stat().st_size / 1e6, "peak_mb": peak, **res})
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
