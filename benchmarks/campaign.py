"""Campaign throughput, 2 workers against 1, and the per-run overhead beside the engine.

The same campaign (16 runs: 13-DOF, contact tires, 60 s analysed, 2 terrains x 8 seeds; the
issue's example)
runs on an embedded LocalCluster of 1 and of 2 single-threaded workers. Throughput is
runs per second of the run loop (cluster start-up, the workers' imports included, excluded:
it is paid once per campaign, not per run). Overhead per run = its wall time minus its engine time (scenario
to model, synthesis, analysis, the row), over the engine time; the Parquet writes are
timed by the runner's total minus the loop. Prints the ratios; not a unit test.

    python benchmarks/campaign.py
"""

from __future__ import annotations

import importlib
import tempfile
import time
from pathlib import Path

SPEC = """\
terrains = ["forestry", "plowed"]
[campaign]
name = "bench"
seed = 3
duration_s = 60.0
vehicles = ["13dof"]
tires = ["contact"]
speeds_kmh = [5.0]
seeds = 8
"""


def run(n_workers: int) -> dict:
    from dask.distributed import Client

    from skidder.bridge.campaign import load_spec, local_cluster, run_campaign

    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "spec.toml").write_text(SPEC)
        spec = load_spec(Path(d) / "spec.toml")
        with local_cluster(n_workers) as cluster, Client(cluster) as client:
            client.submit(sum, [1]).result()          # workers up and connected
            # and warm: a worker's first task imports skidder (~1.2 s here), once per worker
            # and campaign, start-up like the cluster's own, not a run's
            client.run(importlib.import_module, "skidder.bridge.studies")
            t0 = time.perf_counter()
            res = run_campaign(spec, Path(d) / "out", scheduler=cluster.scheduler_address,
                               batch_size=4, progress=False)
            loop = time.perf_counter() - t0
    rows = res.rows
    wall = sum(r["wall_s"] for r in rows)
    engine = sum(r["engine_s"] for r in rows)
    busy: dict[str, float] = {}
    for r in rows:
        busy[r["worker"]] = busy.get(r["worker"], 0.0) + r["wall_s"]
    return {"workers": n_workers, "runs": len(rows), "loop_s": loop,
            "runs_per_s": len(rows) / loop, "overhead": (wall - engine) / engine,
            "engine_s_per_run": engine / len(rows),
            # the loop's time no worker was running a run: scheduling, the last run's tail
            "idle": 1.0 - sum(busy.values()) / (n_workers * loop),
            "runs_per_worker": sorted(sum(1 for r in rows if r["worker"] == w) for w in busy)}


def native_scaling(seconds: float = 20.0) -> float:
    """The bare engine's own 2-thread / 1-thread throughput on this model, now (context: the
    machine's cores are shared, and its scaling moves from run to run)."""
    import mujoco.rollout
    import numpy as np

    from skidder import analytic
    from skidder.bridge.engine import build, initial_state
    from skidder.bridge.terrain import synthesize

    p, V = analytic.load_params("table3"), 5 / 3.6
    ems = [build(p, vehicle="13dof", tires="contact", speed_mps=V,
                 hfield=synthesize(analytic.terrain(t), p, speed_mps=V, duration_s=seconds, seed=1))
           for t in ("forestry", "plowed") * 2]
    ms = [e.model for e in ems]
    init = np.stack([initial_state(e, V)[0] for e in ems])
    nstep = int(seconds / ms[0].opt.timestep)
    rate = {}
    for nthread in (1, 2):
        datas = [mujoco.MjData(ms[0]) for _ in range(nthread)]
        with mujoco.rollout.Rollout(nthread=nthread) as ro:
            t0 = time.perf_counter()
            ro.rollout(ms, datas, init, nstep=nstep)
            rate[nthread] = len(ms) * nstep / (time.perf_counter() - t0)
    return rate[2] / rate[1]


def main() -> None:
    one = run(1)
    two = run(2)
    for r in (one, two):
        print(f"{r['workers']} worker(s): {r['runs']} runs in {r['loop_s']:.1f} s "
              f"({r['runs_per_s']:.3f} runs/s), engine {r['engine_s_per_run']:.2f} s/run, "
              f"per-run overhead {r['overhead']:.1%} of engine time, workers idle "
              f"{r['idle']:.1%} of the loop, runs per worker {r['runs_per_worker']}")
    print(f"throughput 2 workers / 1 worker: {two['runs_per_s'] / one['runs_per_s']:.2f} "
          "(target >= 1.8)")
    print(f"per-run overhead: {max(one['overhead'], two['overhead']):.1%} (target <= 10 %)")
    print(f"context, the bare engine on this model now: 2 threads / 1 = {native_scaling():.2f}")


if __name__ == "__main__":
    main()
