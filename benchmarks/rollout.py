"""Rollout throughput of the 13-DOF engine model over a heightfield (issue 3, 'Performance').

Prints, measured in this process on the same model:
- raw mj_step steps/s (a Python loop of mujoco.mj_step, the baseline),
- the project's rollout steps/s (skidder.bridge.engine.simulate: native chunks plus the
  mapping, checks and traversed-path bookkeeping), target >= 0.9 x raw,
- its real-time factor at dt = 1 ms on one thread, target >= 40x,
- 4 seeds on 2 threads against the same 4 seeds on 1 thread, target >= 1.8x (beside the estimate 2 N / (N + P) from the measured native and Python CPU per step).

Usage: python benchmarks/rollout.py [--duration-s 30] [--record-s S]
"""

from __future__ import annotations

import argparse
import sys
import time

import mujoco
import numpy as np

from skidder import analytic
from skidder.bridge.engine import RunSpec, build, initial_state, simulate
from skidder.bridge.engine._rollout import CHUNK_S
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


def project_steps_per_s(specs, duration_s: float, nthread: int,
                        chunk_s: float = CHUNK_S, record_s: float | None = None) -> tuple[float, float]:
    """(steps/s of the whole call, wall s) for simulate() over specs."""
    t0 = time.perf_counter()
    res = simulate(specs, duration_s=duration_s, nthread=nthread, progress=False, chunk_s=chunk_s,
                   record_s=record_s)
    wall = time.perf_counter() - t0
    res = res if isinstance(res, list) else [res]
    return sum(r.total_steps for r in res) / wall, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=30.0, help="analysed seconds per run")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats (medians)")
    ap.add_argument("--chunk-s", type=float, default=CHUNK_S,
                    help=f"simulated seconds per native call (default {CHUNK_S:g})")
    ap.add_argument("--record-s", type=float, default=None,
                    help="analysed seconds kept at full rate (default: all, the most Python work "
                         "a step; `skidder rollout` keeps 30 s of its 300 s)")
    args = ap.parse_args(argv)
    kw = {"chunk_s": args.chunk_s, "record_s": args.record_s}
    p = analytic.load_params("table3")
    psd = analytic.terrain("forestry")
    hfs = [synthesize(psd, p, speed_mps=V, duration_s=args.duration_s, seed=s) for s in range(4)]
    ems = [build(p, vehicle="13dof", tires="bonded", hfield=h, speed_mps=V) for h in hfs]
    specs = [RunSpec(e, h, V) for e, h in zip(ems, hfs)]
    nstep = int(round((args.duration_s + 24.0) / ems[0].model.opt.timestep))

    raw_steps_per_s(ems[0], 2000)                          # warm-up
    dt = ems[0].model.opt.timestep
    # interleaved repeats, medians: this machine's 2 cores are shared, single runs scatter
    rec = {k: [] for k in ("raw", "one", "four1", "four2", "n1", "n2", "cpu_main", "cpu_native")}
    for _ in range(args.repeats):
        rec["raw"].append(raw_steps_per_s(ems[0], nstep))
        rec["one"].append(project_steps_per_s(specs[0], args.duration_s, nthread=1, **kw)[0])
        th0, pr0 = time.thread_time(), time.process_time()
        four1, _ = project_steps_per_s(specs, args.duration_s, nthread=1, **kw)
        main_s = time.thread_time() - th0
        rec["cpu_main"].append(main_s / (4 * nstep))
        rec["cpu_native"].append((time.process_time() - pr0 - main_s) / (4 * nstep))
        rec["four1"].append(four1)
        rec["four2"].append(project_steps_per_s(specs, args.duration_s, nthread=2, **kw)[0])
        rec["n1"].append(native_steps_per_s(specs, nstep // 2, 1))
        rec["n2"].append(native_steps_per_s(specs, nstep // 2, 2))
    med = {k: float(np.median(v)) for k, v in rec.items()}
    r_one = np.median(np.array(rec["one"]) / np.array(rec["raw"]))
    r_two = np.median(np.array(rec["four2"]) / np.array(rec["four1"]))
    r_nat = np.median(np.array(rec["n2"]) / np.array(rec["n1"]))
    print(f"13-DOF bonded over a forestry heightfield ({hfs[0].z_m.shape[1]} x "
          f"{hfs[0].z_m.shape[0]} grid), dt = {dt * 1e3:g} ms, {nstep} steps per run, "
          f"{args.chunk_s:g} s chunks, "
          f"{'all' if args.record_s is None else f'{args.record_s:g} s'} of each recorded; "
          f"medians of {args.repeats} interleaved repeats")
    print(f"raw mj_step loop          : {med['raw']:10.0f} steps/s (baseline)")
    print(f"project rollout, 1 thread : {med['one']:10.0f} steps/s = {r_one:.2f} x raw "
          f"(target >= 0.9)")
    print(f"real-time factor, 1 thread: {med['one'] * dt:10.1f} x (target >= 40)")
    N, P = med["cpu_native"], med["cpu_main"]
    print(f"4 seeds, 1 thread         : {med['four1']:10.0f} steps/s; CPU per step: native "
          f"{N * 1e6:.2f} us, Python main thread {P * 1e6:.2f} us")
    print(f"  2 threads on 2 cores, estimated from these CPU times: 2 N / (N + P) = {2 * N / (N + P):.2f} x")
    print(f"4 seeds, 2 threads        : {med['four2']:10.0f} steps/s = {r_two:.2f} x "
          f"1 thread (target >= 1.8)")
    print(f"context, bare mujoco.rollout of the 4 seeds: {med['n1']:.0f} steps/s on 1 thread, "
          f"{med['n2']:.0f} on 2 = {r_nat:.2f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
