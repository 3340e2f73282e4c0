"""Rollout throughput of the 13-DOF engine model over a heightfield (issue 3, 'Performance').

Prints, measured in this process on the same model:
- raw mj_step steps/s (a Python loop of mujoco.mj_step, the baseline),
- the project's rollout steps/s (skidder.bridge.engine.simulate: native chunks plus the
  mapping, checks and traversed-path bookkeeping), target >= 0.9 x raw,
- its real-time factor at dt = 1 ms on one thread, target >= 40x,
- 4 seeds on 2 threads against the same 4 seeds on 1 thread, target >= 1.7x.

Usage: python benchmarks/rollout.py [--duration-s 30]
"""

from __future__ import annotations

import argparse
import sys
import time

import mujoco
import numpy as np

from skidder import analytic
from skidder.bridge.engine import RunSpec, build, initial_state, simulate
from skidder.bridge.terrain import synthesize

V = 5 / 3.6


def raw_steps_per_s(em, nstep: int) -> float:
    m = em.model
    d = mujoco.MjData(m)
    d.qpos[:] = em.qpos_design
    d.qvel[:] = em.qvel_design
    t0 = time.perf_counter()
    for _ in range(nstep):
        mujoco.mj_step(m, d)
    return nstep / (time.perf_counter() - t0)


def native_steps_per_s(specs, nstep: int, nthread: int) -> float:
    """Aggregate steps/s of a bare mujoco.rollout call over the runs' models (context)."""
    import mujoco.rollout
    ms = [s.engine.model for s in specs]
    init = np.stack([initial_state(s.engine, s.speed_mps)[0] for s in specs])
    datas = [mujoco.MjData(ms[0]) for _ in range(max(1, nthread))]
    with mujoco.rollout.Rollout(nthread=nthread) as ro:
        t0 = time.perf_counter()
        ro.rollout(ms, datas, init, nstep=nstep)
        return len(ms) * nstep / (time.perf_counter() - t0)


def project_steps_per_s(specs, duration_s: float, nthread: int) -> tuple[float, float]:
    """(steps/s of the whole call, wall s) for simulate() over specs."""
    t0 = time.perf_counter()
    res = simulate(specs, duration_s=duration_s, nthread=nthread, progress=False)
    wall = time.perf_counter() - t0
    res = res if isinstance(res, list) else [res]
    return sum(r.time_s.size for r in res) / wall, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=30.0, help="analysed seconds per run")
    args = ap.parse_args(argv)
    p = analytic.load_params("table3")
    psd = analytic.terrain("forestry")
    hfs = [synthesize(psd, p, speed_mps=V, duration_s=args.duration_s, seed=s) for s in range(4)]
    ems = [build(p, vehicle="13dof", tires="bonded", hfield=h, speed_mps=V) for h in hfs]
    specs = [RunSpec(e, h, V) for e, h in zip(ems, hfs)]
    nstep = int(round((args.duration_s + 24.0) / ems[0].model.opt.timestep))

    raw_steps_per_s(ems[0], 2000)                          # warm-up
    raw = raw_steps_per_s(ems[0], nstep)
    one, _ = project_steps_per_s(specs[0], args.duration_s, nthread=1)
    dt = ems[0].model.opt.timestep
    four1, w1 = project_steps_per_s(specs, args.duration_s, nthread=1)
    four2, w2 = project_steps_per_s(specs, args.duration_s, nthread=2)
    print(f"13-DOF bonded over a forestry heightfield ({hfs[0].z_m.shape[1]} x "
          f"{hfs[0].z_m.shape[0]} grid), dt = {dt * 1e3:g} ms, {nstep} steps per run")
    print(f"raw mj_step loop          : {raw:10.0f} steps/s (baseline)")
    print(f"project rollout, 1 thread : {one:10.0f} steps/s = {one / raw:.2f} x raw "
          f"(target >= 0.9)")
    print(f"real-time factor, 1 thread: {one * dt:10.1f} x (target >= 40)")
    print(f"4 seeds, 1 thread         : {four1:10.0f} steps/s ({w1:.2f} s)")
    print(f"4 seeds, 2 threads        : {four2:10.0f} steps/s ({w2:.2f} s) = {w1 / w2:.2f} x "
          f"1 thread (target >= 1.7)")
    n1 = native_steps_per_s(specs, nstep // 2, 1)
    n2 = native_steps_per_s(specs, nstep // 2, 2)
    print(f"context, bare mujoco.rollout of the 4 seeds: {n1:.0f} steps/s on 1 thread, "
          f"{n2:.0f} on 2 = {n2 / n1:.2f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
