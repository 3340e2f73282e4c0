"""Campaign throughput, 2 workers against 1, and the per-run overhead beside the engine.

The same campaign (16 runs: 13-DOF, contact tires, 60 s analysed, 2 terrains x 8 seeds; the
issue's example)
runs on an embedded LocalCluster of 1 and of 2 single-threaded workers. Throughput is
runs per second of the run loop (cluster start-up excluded: it is paid once per
campaign, not per run). Overhead per run = its wall time minus its engine time (scenario
to model, synthesis, analysis, the row), over the engine time; the Parquet writes are
timed by the runner's total minus the loop. Prints the ratios; not a unit test.

    python benchmarks/campaign.py
"""

from __future__ import annotations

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
            t0 = time.perf_counter()
            res = run_campaign(spec, Path(d) / "out", scheduler=cluster.scheduler_address,
                               batch_size=4, progress=False)
            loop = time.perf_counter() - t0
    rows = res.rows
    wall = sum(r["wall_s"] for r in rows)
    engine = sum(r["engine_s"] for r in rows)
    return {"workers": n_workers, "runs": len(rows), "loop_s": loop,
            "runs_per_s": len(rows) / loop, "overhead": (wall - engine) / engine,
            "engine_s_per_run": engine / len(rows)}


def main() -> None:
    one = run(1)
    two = run(2)
    for r in (one, two):
        print(f"{r['workers']} worker(s): {r['runs']} runs in {r['loop_s']:.1f} s "
              f"({r['runs_per_s']:.3f} runs/s), engine {r['engine_s_per_run']:.2f} s/run, "
              f"per-run overhead {r['overhead']:.1%} of engine time")
    print(f"throughput 2 workers / 1 worker: {two['runs_per_s'] / one['runs_per_s']:.2f} "
          "(target >= 1.8)")
    print(f"per-run overhead: {max(one['overhead'], two['overhead']):.1%} (target <= 10 %)")


if __name__ == "__main__":
    main()
