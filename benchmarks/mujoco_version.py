"""Two MuJoCo releases on the skidder's own model: raw ``mj_step`` and the project's rollout.

A C extension loads once per process, so two releases cannot share one interpreter.
This script is the one process that drives both: it alternates child runs of itself
under each virtual environment's Python (A B A B ..., so the machine's drift hits
both alike) and prints the medians and the B / A ratios. Each child builds the
13-DOF twin with contact tires over a forestry heightfield at 5 km/h and times

- raw: a Python loop of ``mujoco.mj_step`` (``--steps`` steps),
- rollout: ``skidder.bridge.engine.simulate`` of a ``--duration-s`` run (native chunks
  plus the project's mapping, checks and statistics).

Usage (the two environments as .ci/run makes them, or any two):

    python benchmarks/mujoco_version.py --python-a .venv-oldest/bin/python \
        --python-b .venv/bin/python --repeats 5

``--child`` runs one measurement in the current interpreter and prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time


def child(steps: int, duration_s: float) -> dict:
    import mujoco

    from skidder import analytic
    from skidder.bridge.engine import RunSpec, build, simulate
    from skidder.bridge.terrain import synthesize

    v = 5 / 3.6
    p = analytic.load_params("table3")
    hf = synthesize(analytic.terrain("forestry"), p, speed_mps=v, duration_s=duration_s, seed=0)
    em = build(p, vehicle="13dof", tires="contact", hfield=hf, speed_mps=v)
    m = em.model
    d = mujoco.MjData(m)
    d.qpos[:] = em.qpos_design
    d.qvel[:] = em.qvel_design
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    raw = steps / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    res = simulate([RunSpec(em, hf, v)], duration_s=duration_s, progress=False, nthread=1)
    wall = time.perf_counter() - t0
    res = res if isinstance(res, list) else [res]
    return {"mujoco": mujoco.__version__, "raw_steps_per_s": raw,
            "rollout_steps_per_s": sum(r.total_steps for r in res) / wall}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python-a", help="interpreter of release A (the baseline)")
    ap.add_argument("--python-b", help="interpreter of release B")
    ap.add_argument("--repeats", type=int, default=5, help="child runs per release, alternated")
    ap.add_argument("--steps", type=int, default=20_000, help="raw mj_step steps per child")
    ap.add_argument("--duration-s", type=float, default=30.0, help="analysed seconds of the rollout")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(child(a.steps, a.duration_s)))
        return 0
    if not (a.python_a and a.python_b):
        ap.error("--python-a and --python-b are both needed (or --child)")
    runs: dict[str, list[dict]] = {"a": [], "b": []}
    for _ in range(a.repeats):
        for key, exe in (("a", a.python_a), ("b", a.python_b)):
            out = subprocess.run([exe, __file__, "--child", "--steps", str(a.steps),
                                  "--duration-s", str(a.duration_s)],
                                 check=True, capture_output=True, text=True).stdout
            runs[key].append(json.loads(out.strip().splitlines()[-1]))
    med = {k: {f: statistics.median(r[f] for r in v) for f in ("raw_steps_per_s", "rollout_steps_per_s")}
           for k, v in runs.items()}
    out = {"a": runs["a"][0]["mujoco"], "b": runs["b"][0]["mujoco"], "repeats": a.repeats,
           "median": med,
           "ratio_b_over_a": {f: med["b"][f] / med["a"][f] for f in med["a"]},
           "ratio_each_pair": {f: [round(rb[f] / ra[f], 3) for ra, rb in zip(runs["a"], runs["b"])]
                               for f in med["a"]}}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
