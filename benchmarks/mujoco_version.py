"""Raw MuJoCo stepping speed on the skidder's own model, for comparing MuJoCo builds.

Builds the 13-DOF twin (contact tires, over a forestry heightfield at 5 km/h) and
times a plain ``mj_step`` loop and one native ``mujoco.rollout`` call, each
``--repeats`` times, printing the median steps/s and the installed version. Run it
once per installed MuJoCo (e.g. two virtual environments) on the same machine,
alternating, and compare the medians:

    python benchmarks/mujoco_version.py --repeats 5
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import mujoco
import mujoco.rollout

from skidder.bridge.engine import build, initial_state
from skidder.bridge.scenario import Scenario
from skidder.bridge.terrain import synthesize


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=20_000)
    a = ap.parse_args(argv)
    s = Scenario.create(duration_s=30.0)
    hf = synthesize(s.terrain_psd, s.params, speed_mps=s.speed_mps, duration_s=30.0, seed=0)
    em = build(s.params, vehicle="13dof", tires="contact", hfield=hf, speed_mps=s.speed_mps)
    m = em.model
    x0, _ = initial_state(em, s.speed_mps)
    raw, native = [], []
    for _ in range(a.repeats):
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, x0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        t0 = time.perf_counter()
        for _ in range(a.steps):
            mujoco.mj_step(m, d)
        raw.append(a.steps / (time.perf_counter() - t0))
        d = mujoco.MjData(m)
        t0 = time.perf_counter()
        mujoco.rollout.rollout(m, d, x0[None], nstep=a.steps)
        native.append(a.steps / (time.perf_counter() - t0))
    out = {"mujoco": mujoco.__version__, "raw_mj_step_steps_per_s": statistics.median(raw),
           "native_rollout_steps_per_s": statistics.median(native), "repeats": a.repeats,
           "raw_all": [round(v) for v in raw], "native_all": [round(v) for v in native]}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
