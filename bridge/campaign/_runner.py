"""Run a campaign on dask.distributed: ship Scenarios, stream rows, lose nothing.

Each run is one task: the worker gets the `Scenario` (a few hundred bytes; no MuJoCo
object is ever pickled, docs/campaigns.md), builds the engine models itself, runs the
tire modes one after the other on one thread (a worker is one core), and returns one
flat row. The client writes rows in completed batches (`_table.write_batch`); a
worker killed mid-run costs that run a retry (the scheduler reassigns it); a run
that fails numerically (`EngineError`) is a row with its error.
"""

from __future__ import annotations

import functools
import os
import platform
import sys
import time
from pathlib import Path

from skidder.analytic import RIDE_CHANNELS, SkidderError
from skidder.bridge.io import to_json, write_atomic

from ._spec import CampaignRun, CampaignSpec
from ._table import TIMING_COLUMNS, read_results, write_batch, write_table

__all__ = ["run_one", "run_campaign", "CampaignResult", "local_cluster", "worker_environ",
           "comparable", "confirm_designs"]

TIRES = ("tire1", "tire2", "tire3", "tire4")
RMS_KINDS = ("unweighted", "weighted")
EVDV_FACTOR = 1.4        # ISO 2631-1 §6.3.3: eVDV = 1.4 a_w,rms T^(1/4)
A8_EXPOSURE_H = 8.0      # the table's A(8): a whole shift at the run's vibration level


@functools.cache
def _versions() -> dict:
    """Once per process: reading the installed metadata took 67 ms, 2 % of a 60 s run."""
    from importlib.metadata import PackageNotFoundError, version

    import numpy

    def ver(*names):
        for n in names:
            try:
                return version(n)
            except PackageNotFoundError:
                pass
        return "(not installed)"
    return {"skidder_version": ver("skidder"), "mujoco_version": ver("mujoco", "mujoco-core"),
            "numpy_version": numpy.__version__, "python_version": platform.python_version()}


def _band_rms(c, which: str, kind: str, wname: str, band_hz) -> float:
    from skidder.analytic import band_rms
    return float(band_rms(c.freq_hz, getattr(c, f"psd_{which}"), band_hz=tuple(band_hz),
                          weighting=wname if kind == "weighted" else None))


def _outputs(tw) -> dict:
    """Flat outputs of a TwinRun, or all None for a failed run (Parquet needs one schema)."""
    row = {}
    comps = tw.comparisons if tw is not None else {}
    band = tw.band_hz if tw is not None else None
    ref = next(iter(comps.values()), None)        # the analytic side is the same in each
    for ch, (_, wname) in RIDE_CHANNELS.items():
        for kind in RMS_KINDS:
            pre = "rms" if kind == "unweighted" else "wrms"
            row[f"{pre}_analytic_{ch}"] = (_band_rms(ref.channels[ch], "analytic", kind, wname, band)
                                           if ref else None)
            for mode in ("bonded", "contact"):
                c = comps[mode].channels[ch] if mode in comps else None
                row[f"{pre}_{mode}_{ch}"] = _band_rms(c, "engine", kind, wname, band) if c else None
        for mode in ("bonded", "contact"):
            c = comps[mode].channels[ch] if mode in comps else None
            row[f"ratio_{mode}_{ch}"] = float(c.ratio) if c else None
            row[f"in_band_{mode}_{ch}"] = float(c.in_band_fraction) if c else None
            row[f"nrms_error_{mode}_{ch}"] = float(c.nrms_error) if c else None
    # vibration dose (ISO 2631-1 §6.3): the engine's VDV measured over the window; the
    # analytic one estimated, eVDV = 1.4 a_w,rms T^(1/4) (§6.3.3, Gaussian motion)
    for ch in RIDE_CHANNELS:
        row[f"evdv_analytic_{ch}"] = (EVDV_FACTOR * row[f"wrms_analytic_{ch}"] * ref.analysed_s ** 0.25
                                      if ref else None)
        for mode in ("bonded", "contact"):
            v = comps[mode].vdv_engine if mode in comps else None
            row[f"vdv_{mode}_{ch}"] = float(v[ch]) if v else None
    # daily exposure A(8), EU directive 2002/44/EC (highest of 1.4 awx, 1.4 awy, awz), for
    # A8_EXPOSURE_H hours at this run's level; seat x, y Wd-weighted over the band
    row["a8_analytic"] = _a8(ref, "analytic", row, "analytic", band) if ref else None
    for mode in ("bonded", "contact"):
        row[f"a8_{mode}"] = _a8(comps[mode], "engine", row, mode, band) if mode in comps else None
    for mode in ("bonded", "contact"):
        comp = comps.get(mode)
        for i, t in enumerate(TIRES):
            row[f"liftoff_{mode}_{t}"] = float(comp.contact_loss_fraction[i]) if comp else None
        row[f"liftoff_{mode}_max"] = float(max(comp.contact_loss_fraction)) if comp else None
    # the engine's findings: large physical motion, reported, never an error
    findings = tw.findings() if tw is not None else {}
    for mode in ("bonded", "contact"):
        f = findings.get(mode) or {}
        roll = f.get("rollover")
        row[f"peak_pitch_rad_{mode}"] = _num(f.get("peak_pitch_rad"))
        row[f"peak_roll_rad_{mode}"] = _num(f.get("peak_roll_rad"))
        row[f"all_airborne_s_{mode}"] = _num(f.get("all_airborne_s"))
        row[f"peak_energy_ratio_{mode}"] = _num(f.get("peak_energy_ratio"))
        air = f.get("airborne_s_per_tire")
        for i, t in enumerate(TIRES):
            row[f"airborne_s_{mode}_{t}"] = _num(air[i]) if air is not None else None
        row[f"rollover_{mode}"] = (roll is not None) if f else None
        row[f"rollover_axis_{mode}"] = roll.get("axis") if roll else None
        row[f"rollover_time_s_{mode}"] = _num(roll.get("time_s")) if roll else None
    for i, t in enumerate(TIRES):
        row[f"tensile_linear_{t}"] = float(ref.tensile_fraction_linear[i]) if ref else None
    row["tensile_linear_max"] = float(max(ref.tensile_fraction_linear)) if ref else None
    return row


def _a8(comp, which: str, row: dict, source: str, band) -> float | None:
    """A(8) of one source from its Wd-weighted seat x, y and its Wk-weighted z band rms."""
    from skidder.analytic import a8_eu, band_rms
    psd = getattr(comp, f"seat_xy_psd_{which}")
    if psd is None:
        return None
    f = comp.channels["z"].freq_hz
    awx, awy = (float(band_rms(f, psd[:, j], band_hz=tuple(band), weighting="Wd")) for j in (0, 1))
    return float(a8_eu(awx, awy, row[f"wrms_{source}_z"], exposure_h=A8_EXPOSURE_H))


def _num(v):
    return None if v is None else float(v)


def run_one(scenario, labels: dict | None = None) -> dict:
    """Run one scenario (on a worker) and return its flat result row.

    The tire modes run one after another on one core (a worker is one core), over one
    heightfield. An
    error of ours (an `EngineError`: NaN, divergence, a wheel off its track; or a
    comparison that cannot be made) becomes the row's ``error``, its type first; the
    outputs are then None. Anything else is a bug and fails the task.
    """
    from skidder.bridge.studies import run_twin

    t0 = time.perf_counter()
    s = scenario
    row = {"key": s.key, **_inputs(s), **_versions(), "error": None}
    try:
        # one heightfield, both tire modes one after the other on this worker's core
        tw = run_twin(s, progress=False, nthread=1, budget=False)     # the table has no budget
        row.update(_outputs(tw))
    except SkidderError as exc:     # EngineError and its kin: a finding about this run
        tw = None
        row.update(_outputs(None), error=f"{type(exc).__name__}: {exc}")
    engine_s = sum(r.meta["wall_s"] for r in tw.results.values()) if tw else None
    steps_per_s = [c.steps_per_s for c in tw.comparisons.values()] if tw else []
    row.update(wall_s=time.perf_counter() - t0, engine_s=engine_s,
               steps_per_s=(sum(steps_per_s) / len(steps_per_s)) if steps_per_s else None,
               worker=f"{platform.node()}:{os.getpid()}")
    return row


def _inputs(s) -> dict:
    return {"vehicle": s.vehicle, "params_name": s.params_name, "terrain": s.terrain,
            "alpha": s.alpha, "beta": s.beta, "speed_kmh": s.speed_kmh, "speed_mps": s.speed_mps,
            "duration_s": s.duration_s, "dt_s": s.dt_s, "seed": s.seed,
            "track_model": s.track_model, "tires": "+".join(s.tires),
            "scenario": s.to_json()}


def _labelled(run: CampaignRun, result: dict, campaign: str) -> dict:
    return {"run": run.index, "campaign": campaign, "design": run.design,
            "params_set": run.params_set, "coord_terrain": run.coords[0],
            "coord_speed": run.coords[1], "replicate": run.replicate,
            "design_values": to_json(dict(run.design_values)), **result}


class CampaignResult:
    """What `run_campaign` did: ``rows`` (the table, in run order), ``ran`` (runs made now),
    ``skipped`` (found finished), ``errors`` (rows with an error), ``path``, ``wall_s``."""

    def __init__(self, rows, ran, skipped, path, wall_s, complete):
        self.rows, self.ran, self.skipped, self.path = rows, ran, skipped, path
        self.wall_s, self.complete = wall_s, complete
        self.errors = sum(1 for r in rows if r.get("error"))


def worker_environ() -> dict:
    """dask's pre-spawn environment for worker processes, without MALLOC_TRIM_THRESHOLD_.

    dask sets it to 64 kB to hand freed memory back to the OS; glibc then stops adapting
    its mmap threshold, so every numpy temporary over 128 kB is a fresh mapping, faulted
    in page by page. A run's analysis (wheel paths, level 3) took 7x longer in a worker
    than in a plain process: 39 % per-run overhead against 13 % (benchmarks/campaign.py).
    Memory here is bounded by the rollout itself (docs/engine.md, 'Memory')."""
    import dask
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    return env


def local_cluster(n_workers: int | None = None):
    """An embedded LocalCluster: worker processes, one thread each, on 127.0.0.1, no
    dashboard, `worker_environ` (each nanny keeps it for the workers it restarts)."""
    import logging

    import dask
    from dask.distributed import LocalCluster
    n = n_workers or os.cpu_count() or 1
    with dask.config.set({"distributed.nanny.pre-spawn-environ": worker_environ()}):
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address=None, silence_logs=logging.ERROR)


def run_campaign(spec: CampaignSpec, out: str | Path, *, scheduler: str | None = None,
                 n_workers: int | None = None, batch_size: int | None = None,
                 flush_s: float = 30.0, progress: bool = True, on_row=None,
                 retries: int = 1, timeout_s: float = 60.0) -> CampaignResult:
    """Run every unfinished run of ``spec`` and write ``out/campaign.parquet``.

    Parameters
    ----------
    scheduler : address of a running dask scheduler (``tcp://host:port``); default an
        embedded `local_cluster` that is closed afterwards
    n_workers : workers of the embedded cluster (default one per core)
    batch_size : rows per Parquet part (default 2 x workers); a part is also written
        when ``flush_s`` seconds have passed since the last
    on_row : called with each finished row (e.g. to stop: raise KeyboardInterrupt)
    retries : task retries on an exception other than EngineError; a killed worker's
        run is reassigned by the scheduler in any case
    timeout_s : bounded wait to connect to the scheduler, s

    Ctrl-C (KeyboardInterrupt) writes the finished rows, cancels the rest, closes the
    embedded cluster (no worker or scheduler process remains) and re-raises.
    """
    from dask.distributed import Client, as_completed

    out = Path(out)
    t_start = time.perf_counter()
    runs = spec.runs()
    write_atomic(out / "campaign.json", to_json({
        "name": spec.name, "seed": spec.seed, "n_runs": len(runs), "spec": spec.source,
        "seeds": "numpy.random.SeedSequence(entropy=campaign seed, spawn_key=(terrain, speed, "
                 "replicate)).generate_state(1, uint64) >> 1"}) + "\n")
    done = read_results(out)
    todo: dict[str, object] = {}
    for r in runs:
        if r.scenario.key not in done:
            todo.setdefault(r.scenario.key, r.scenario)
    skipped = len({r.scenario.key for r in runs}) - len(todo)
    cluster = None
    client = None
    complete = False
    buf: list[dict] = []
    last = time.monotonic()
    bar = None
    futures = []
    try:
        if todo:
            if scheduler is None:
                cluster = local_cluster(n_workers)
                client = Client(cluster, timeout=timeout_s)
            else:
                client = Client(scheduler, timeout=timeout_s)
            nw = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
            bs = batch_size or 2 * nw
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=len(todo), unit="run", file=sys.stderr, desc=spec.name,
                           dynamic_ncols=True)
            futures = [client.submit(run_one, sc, key=f"skidder-run-{k}", pure=False,
                                     retries=retries) for k, sc in todo.items()]
            for fut in as_completed(futures):
                row = fut.result()
                done[row["key"]] = row
                buf.append(row)
                if bar is not None:
                    bar.update(1)
                if on_row is not None:
                    on_row(row)
                if len(buf) >= bs or time.monotonic() - last > flush_s:
                    write_batch(out, buf)
                    buf, last = [], time.monotonic()
        complete = True
    finally:
        write_batch(out, buf)           # finished runs are kept, whatever stopped us
        if bar is not None:
            bar.close()
        if client is not None:
            if not complete and futures:
                client.cancel(futures, force=True)
            client.close()
        if cluster is not None:
            cluster.close()
    rows = [_labelled(r, done[r.scenario.key], spec.name) for r in runs]
    path = write_table(out, rows)
    return CampaignResult(rows, len(todo), skipped, path, time.perf_counter() - t_start, complete)


def comparable(rows: list[dict]) -> list[dict]:
    """Rows without the `TIMING_COLUMNS` (for comparing two tables of one campaign)."""
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def confirm_designs(params, result, psd, speeds_kmh, *, seeds: int = 4, duration_s: float = 300.0,
                    campaign_seed: int = 0, track_model: str = "paper", out=None,
                    scheduler: str | None = None, n_workers: int | None = None,
                    progress: bool = True) -> dict:
    """The nominal and the compromise of an optimisation (`ParetoResult`) on the engine:
    ``seeds`` terrain realisations x ``speeds_kmh``, bonded and contact tires, paired over
    seeds (both designs drive each realisation). Returns the campaign report's design
    changes with 95 % intervals, and, for the keys `studies.confirm_engine` wrote,
    ``change[kind][ch]`` = {"engine": bonded mean change, "analytic": the analytic
    reference's over the same heightfields, "engine_contact": contact's}, pooled over
    speeds as the mean of the cells.
    """
    import dataclasses
    import tempfile

    import numpy as np

    from ._report import campaign_report
    from ._spec import spec_from_dict

    raw = {"campaign": {"name": "confirm-engine", "seed": int(campaign_seed),
                        "duration_s": float(duration_s), "speeds_kmh": [float(v) for v in speeds_kmh],
                        "seeds": int(seeds), "vehicles": ["13dof"], "tires": ["both"],
                        "track_model": track_model},
           "terrains": [{"name": psd.name or "custom", "alpha": float(psd.alpha),
                         "beta": float(psd.beta)}]}
    spec = spec_from_dict(raw)
    designs = (("nominal", tuple(zip(result.names, map(float, result.nominal_X)))),
               ("compromise", tuple(zip(result.names, map(float, result.compromise_X)))))
    spec = dataclasses.replace(spec, params=(("given", params),), designs=designs)
    with tempfile.TemporaryDirectory(prefix="skidder-confirm-") as tmp:
        res = run_campaign(spec, out or tmp, scheduler=scheduler, n_workers=n_workers,
                           progress=progress)
        rows = res.rows
    rep = campaign_report(rows, campaign_seed=campaign_seed, table4_draws=0)
    cells = rep["designs"]
    change = {}
    for kind in RMS_KINDS:
        change[kind] = {}
        for ch in RIDE_CHANNELS:
            src = {s: [c["change"][kind][ch][s]["mean"] for c in cells] for s in
                   ("bonded", "analytic", "contact")}
            change[kind][ch] = {"engine": float(np.mean(src["bonded"])),
                                "analytic": float(np.mean(src["analytic"])),
                                "engine_contact": float(np.mean(src["contact"]))}
    return {"duration_s": duration_s, "seed": campaign_seed, "seeds": seeds,
            "speeds_kmh": list(speeds_kmh), "track_model": track_model,
            "tires": "bonded and contact", "band_hz": [0.5, 20.0],   # the comparison's BAND_HZ
            "change": change, "cells": cells, "n_errors": rep["n_errors"],
            "errors": rep["errors"], "wall_s": res.wall_s,
            "intervals": rep["intervals"]}
