"""Run a campaign on dask.distributed: ship Scenarios, stream rows, lose nothing.

Each run is one task: the worker gets the `Scenario` (a few hundred bytes; no MuJoCo
object is ever pickled, docs/campaigns.md), builds the engine models itself, runs the
tire modes one after the other on one thread (a worker is one core), and returns one
flat row. The client writes rows in completed batches (`_table.write_batch`); a
worker killed mid-run costs that run a retry (the scheduler reassigns it); a run
that fails numerically (`EngineError`) is a row with its error.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import platform
import socket
import struct
import sys
import time
from pathlib import Path
from urllib.parse import urlsplit

from skidder.analytic import RIDE_CHANNELS, SkidderError, quoted
from skidder.bridge.io import OutputError, to_json, write_atomic

from ._host import HostedCluster
from ._seatcols import SEAT_COLUMNS, seat_columns
from ._spec import CampaignError, CampaignRun, CampaignSpec
from ._table import TIMING_COLUMNS, read_results, write_batch, write_table

__all__ = ["run_one", "run_campaign", "CampaignResult", "local_cluster", "worker_environ",
           "comparable", "confirm_designs", "scheduler_address", "result_columns",
           "label_columns", "max_workers", "MAX_BATCH_SIZE", "FLUSH_S", "CONNECT_S",
           "WAIT_REPORT_S", "WORKERS_PER_CORE", "LOCK_NAME"]

MAX_BATCH_SIZE = 1000      # rows per part; a part is written within FLUSH_S whatever its size
FLUSH_S = 5.0              # a finished run is on disk within this (a run takes seconds)
POLL_S = 0.2               # the loop's wake-up: flushes, reports and Ctrl-C act within it
CONNECT_S = 5.0            # connecting to a --scheduler, and its first answer
# a scheduler without workers: said after the first, then every second interval
WAIT_REPORT_S = (5.0, 60.0)
WORKERS_PER_CORE = 4       # an embedded cluster's cap: more processes than that only contend
LOCK_NAME = ".campaign.lock"
CLOSE_S = 3.0              # closing the embedded cluster after an interrupt
# a Dask TCP message starts with its length and its frame count (distributed.comm.tcp);
# a scheduler's handshake is well under a kilobyte
_DASK_FRAME_MAX = 1 << 20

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
    """Band rms of one channel's PSD: the comparison's own unweighted (so that the row's
    ratio is exactly the quotient of its rms columns), or weighted by the same integrator."""
    from skidder.analytic import band_rms
    if kind == "unweighted":
        return float(getattr(c, f"rms_{which}"))
    return float(band_rms(c.freq_hz, getattr(c, f"psd_{which}"), band_hz=tuple(band_hz),
                          weighting=wname))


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
        row.update(findings_columns(findings.get(mode), mode))
    for i, t in enumerate(TIRES):
        row[f"tensile_linear_{t}"] = float(ref.tensile_fraction_linear[i]) if ref else None
    row["tensile_linear_max"] = float(max(ref.tensile_fraction_linear)) if ref else None
    return row


# the engine's findings the table carries (studies.Findings fields; True: one per tire):
# column f"{name}_{mode}", per tire f"{name}_{mode}_{tire}"; the rollover as three
# (f"rollover_{mode}" whether it happened, its axis and time)
TABLE_FINDINGS = {"peak_pitch_rad": False, "peak_roll_rad": False, "all_airborne_s": False,
                  "peak_energy_ratio": False, "airborne_s": True, "rollover": False}


def findings_columns(findings, mode: str) -> dict:
    """The table's columns of one tire mode's `Findings` (None: the mode did not run or the
    run failed), named by the field (TABLE_FINDINGS)."""
    f = findings.as_dict() if findings is not None else None
    row = {}
    for name, per_tire in TABLE_FINDINGS.items():
        v = f[name] if f is not None else None
        if name == "rollover":
            row[f"rollover_{mode}"] = (v is not None) if f is not None else None
            row[f"rollover_axis_{mode}"] = v["axis"] if v else None
            row[f"rollover_time_s_{mode}"] = _num(v["time_s"]) if v else None
        elif per_tire:
            for i, t in enumerate(TIRES):
                row[f"{name}_{mode}_{t}"] = _num(v[i]) if v is not None else None
        else:
            row[f"{name}_{mode}"] = _num(v)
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
    row.update(seat_columns(s))          # linear, at the seat interface: None without a seat
    engine_s = sum(r.wall_s for r in tw.results.values()) if tw else None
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


_INPUT_COLUMNS = ("vehicle", "params_name", "terrain", "alpha", "beta", "speed_kmh", "speed_mps",
                  "duration_s", "dt_s", "seed", "track_model", "tires", "scenario")
_LABEL_COLUMNS = ("run", "campaign", "design", "params_set", "coord_terrain", "coord_speed",
                  "replicate", "design_values")


def result_columns() -> tuple:
    """The columns of a result row (`run_one`), in order: a part file must have exactly these."""
    return ("key", *_INPUT_COLUMNS, *_versions(), "error", *_outputs(None), *SEAT_COLUMNS,
            "wall_s", "engine_s", "steps_per_s", "worker")


def label_columns() -> tuple:
    """The columns `_labelled` adds to a result row in the table."""
    return _LABEL_COLUMNS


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


def max_workers() -> int:
    """The most workers an embedded cluster takes: `WORKERS_PER_CORE` x the cores."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def local_cluster(n_workers: int | None = None):
    """An embedded LocalCluster: worker processes, one thread each, on 127.0.0.1, no
    dashboard, `worker_environ` (each nanny keeps it for the workers it restarts).
    ``n_workers``: 1 .. `max_workers` (default one per core)."""
    import logging

    import dask
    from dask.distributed import LocalCluster
    n = _worker_count(n_workers)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": worker_environ()}):
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address=None, silence_logs=logging.ERROR)


def _worker_count(n_workers) -> int:
    n = n_workers or os.cpu_count() or 1
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= max_workers():
        raise CampaignError(f"workers: {quoted(n)}; expected 1 .. {max_workers()} "
                            f"({WORKERS_PER_CORE} x this machine's {os.cpu_count() or 1} cores)")
    return n


def scheduler_address(text, *, name: str = "scheduler") -> str:
    """``tcp://HOST:PORT`` from a scheduler address (``HOST:PORT`` alone is taken as tcp),
    checked before anything connects; `CampaignError` names ``name`` otherwise."""
    expected = "tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786"
    if not isinstance(text, str) or not text or not text.isprintable() or len(text) > 300:
        raise CampaignError(f"{name}: {quoted(text)}; expected {expected}")
    try:
        u = urlsplit(text if "://" in text else f"tcp://{text}")
        port = u.port
    except ValueError as exc:               # 'tcp://[::1', a port that is not a number
        raise CampaignError(f"{name}: {quoted(text)}; expected {expected} ({exc})") from None
    if u.scheme != "tcp":
        raise CampaignError(f"{name}: {quoted(text)}; expected {expected} (scheme "
                            f"{quoted(u.scheme)}: only tcp is supported)")
    if not u.hostname or port is None or not 1 <= port <= 65535 or u.path or u.query \
            or u.username or u.fragment:
        raise CampaignError(f"{name}: {quoted(text)}; expected {expected}")
    host = f"[{u.hostname}]" if ":" in u.hostname else u.hostname
    return f"tcp://{host}:{port}"


def _probe(address: str, *, timeout_s: float) -> None:
    """Connect to ``address`` and read the first bytes of its answer: a Dask scheduler
    sends its handshake at once. A closed port, silence or a foreign protocol is one line
    (distributed's own Client waits out its retries on the first and, on the others, hangs
    or reads a length from the foreign bytes, e.g. an allocation of 3 EiB)."""
    u = urlsplit(address)
    try:
        with socket.create_connection((u.hostname, u.port), timeout=timeout_s) as s:
            s.settimeout(timeout_s)
            head = b""
            while len(head) < 16:
                chunk = s.recv(16 - len(head))
                if not chunk:
                    break
                head += chunk
    except ConnectionRefusedError:
        raise CampaignError(f"scheduler: {address}: nothing listens there (connection refused); "
                            "start it, e.g. `dask scheduler --host 127.0.0.1`") from None
    except TimeoutError:
        raise CampaignError(f"scheduler: {address}: no Dask scheduler answered within "
                            f"{timeout_s:g} s") from None
    except OSError as exc:
        raise CampaignError(f"scheduler: {address}: cannot connect "
                            f"({exc.strerror or type(exc).__name__})") from None
    if len(head) == 16:
        total, n_frames = struct.unpack("<QQ", head)
        if 1 <= n_frames <= 64 and 8 * (n_frames + 1) <= total <= _DASK_FRAME_MAX:
            return
    raise CampaignError(f"scheduler: {address}: something listens there, but not a Dask "
                        "scheduler (its answer is not a Dask handshake)")


def _connect(scheduler: str, timeout_s: float):
    from dask.distributed import Client
    address = scheduler_address(scheduler)          # probed by run_campaign, before the folder
    try:
        return Client(address, timeout=timeout_s)
    except (OSError, TimeoutError) as exc:
        raise CampaignError(f"scheduler: {address}: cannot connect within {timeout_s:g} s "
                            f"({quoted(str(exc), 60)[1:-1]})") from None


def _import_distributed() -> None:
    """Import dask.distributed with SIGINT blocked in this thread: a Ctrl-C meanwhile waits
    the second the import takes instead of interrupting it halfway (dask then prints the
    half-import's traceback as a warning, over the 'interrupted' line)."""
    import signal
    import threading
    if "distributed" in sys.modules or threading.current_thread() is not threading.main_thread():
        import distributed  # noqa: F401
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        import dask.distributed  # noqa: F401
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)    # a pending Ctrl-C acts here


def _start_cluster(n_workers) -> HostedCluster:
    """`local_cluster` in a process session of its own (`HostedCluster`: a terminal's
    Ctrl-C reaches the campaign, not the workers), closed again whatever stops its
    start-up."""
    return HostedCluster(_worker_count(n_workers))


def _shut_down(client, cluster, cancel) -> None:
    """Close the client and the embedded cluster; after an error or an interrupt (``cancel``:
    the futures left), or if a Ctrl-C comes while closing, quietly and bounded in time."""
    try:
        if client is not None:
            with contextlib.suppress(Exception):
                if cancel:
                    client.cancel(cancel, force=True)
                client.close(timeout=CLOSE_S)
    finally:
        if cluster is not None:
            cluster.close()


@contextlib.contextmanager
def _folder_lock(out: Path):
    """An exclusive, non-blocking lock on ``out/.campaign.lock`` for the whole campaign: a
    second campaign on the same folder is refused at once (the lock goes with the process,
    so a killed campaign leaves none)."""
    import fcntl

    try:
        out.mkdir(parents=True, exist_ok=True)
        fd = os.open(out / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"out: {quoted(str(out), tail=True)} is not a directory") from None
    except OSError as exc:
        raise OutputError(f"out: {quoted(str(out), tail=True)}: {exc.strerror}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            held = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            raise CampaignError(f"out: {quoted(str(out), tail=True)} is in use by another campaign"
                                + (f" (process {held})" if held.isdigit() else "")
                                + "; wait for it to end, or use another folder") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)


def _first_difference(a, b, where=""):
    """The first place two parsed specs differ, as 'key: there, here' (or None)."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            d = _first_difference(a.get(k), b.get(k), f"{where}.{k}" if where else str(k))
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            d = _first_difference(x, y, f"{where}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{where or 'spec'}: {quoted(a, 40)} there, {quoted(b, 40)} here"


def _same_campaign(out: Path, spec: CampaignSpec, keys: set, done: dict) -> None:
    """A folder belongs to one campaign. Another spec may continue in it only while every
    finished row is a run of the new spec too (an axis extended, a seed added: the seeds
    depend on coordinates only, so those rows stay valid); otherwise it is refused,
    naming both, before anything is written."""
    path = out / "campaign.json"
    if not path.exists():
        return
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
        old_name, old_spec = old["name"], old["spec"]
    except (OSError, ValueError, KeyError, TypeError):
        raise OutputError(f"out: {quoted(str(path), tail=True)} is not a campaign's record; use another "
                          "folder") from None
    new_spec = json.loads(to_json(spec.source))
    if old_spec == new_spec and old_name == spec.name:
        return
    lost = [k for k in done if k not in keys]
    if lost:
        diff = _first_difference(old_spec, new_spec) or f"name {quoted(old_name)} there"
        raise CampaignError(
            f"out: {quoted(str(out), tail=True)} holds campaign {quoted(old_name, 40)}; campaign "
            f"{quoted(spec.name, 40)} is another spec ({diff}) and {len(lost)} of the "
            f"{len(done)} finished runs there are not among its runs; use another --out")


def run_campaign(spec: CampaignSpec, out: str | Path, *, scheduler: str | None = None,
                 n_workers: int | None = None, batch_size: int | None = None,
                 flush_s: float = FLUSH_S, progress: bool = True, on_row=None,
                 retries: int = 1, timeout_s: float = CONNECT_S, notify=None) -> CampaignResult:
    """Run every unfinished run of ``spec`` and write ``out/campaign.parquet``.

    Parameters
    ----------
    scheduler : address of a running dask scheduler (``tcp://host:port``), checked and
        probed before anything else (`scheduler_address`); default an embedded
        `local_cluster` that is closed afterwards
    n_workers : workers of the embedded cluster, 1 .. `max_workers` (default one per core)
    batch_size : rows per Parquet part, 1 .. `MAX_BATCH_SIZE` (default 2 x workers); a part
        is also written once its oldest row has waited ``flush_s`` seconds, whether or not
        another run finishes: a killed campaign loses its runs in flight and at most the
        last ``flush_s`` seconds of finished ones
    on_row : called with each finished row (e.g. to stop: raise KeyboardInterrupt)
    retries : task retries on an exception other than EngineError; a killed worker's
        run is reassigned by the scheduler in any case
    timeout_s : bounded wait to connect to the scheduler and for its first answer, s
    notify : called with a line of news while waiting (a scheduler without workers,
        after `WAIT_REPORT_S`); default: stderr

    The folder is locked for the campaign (`LOCK_NAME`): a second campaign on it is
    refused at once, as is another spec whose runs would not include the finished ones.
    Ctrl-C (KeyboardInterrupt) writes the finished rows, cancels the rest, closes the
    embedded cluster (no worker or scheduler process remains) and re-raises.
    """
    _import_distributed()
    from dask.distributed import as_completed

    out = Path(out)
    t_start = time.perf_counter()
    if scheduler is not None:
        scheduler = scheduler_address(scheduler)
        _probe(scheduler, timeout_s=timeout_s)       # before anything is written
    elif n_workers is not None:
        _worker_count(n_workers)                     # checked before anything is written
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(batch_size, int)
                                   or not 1 <= batch_size <= MAX_BATCH_SIZE):
        raise CampaignError(f"batch_size: {quoted(batch_size)}; expected 1 .. {MAX_BATCH_SIZE}")
    runs = spec.runs()
    keys = {r.scenario.key for r in runs}
    if out.is_dir():        # refused before the lock file, too, is made in someone's folder
        _same_campaign(out, spec, keys, read_results(out, columns=result_columns(), optional=SEAT_COLUMNS))
    with _folder_lock(out):
        done = read_results(out, columns=result_columns(), optional=SEAT_COLUMNS)
        _same_campaign(out, spec, keys, done)
        write_atomic(out / "campaign.json", to_json({
            "name": spec.name, "seed": spec.seed, "n_runs": len(runs), "spec": spec.source,
            "seeds": "numpy.random.SeedSequence(entropy=campaign seed, spawn_key=(terrain, speed, "
                     "replicate)).generate_state(1, uint64) >> 1"}) + "\n")
        todo: dict[str, object] = {}
        for r in runs:
            if r.scenario.key not in done:
                todo.setdefault(r.scenario.key, r.scenario)
        skipped = len(keys) - len(todo)
        cluster = None
        client = None
        complete = False
        buf: list[dict] = []
        bar = None
        futures = []
        try:
            if todo:
                if scheduler is None:
                    cluster = _start_cluster(n_workers)
                    from dask.distributed import Client
                    client = Client(cluster.scheduler_address, timeout=timeout_s)
                else:
                    client = _connect(scheduler, timeout_s)
                nw = max(1, len(client.nthreads()))
                bs = batch_size or min(MAX_BATCH_SIZE, 2 * nw)
                if progress:
                    from tqdm import tqdm
                    bar = tqdm(total=len(todo), unit="run", file=sys.stderr, desc=spec.name,
                               dynamic_ncols=True)
                say = notify or (bar.write if bar is not None else
                                 (lambda line: print(line, file=sys.stderr, flush=True)))
                futures = [client.submit(run_one, sc, key=f"skidder-run-{k}", pure=False,
                                         retries=retries) for k, sc in todo.items()]
                ac = as_completed(futures)
                buf_t0 = last_row = time.monotonic()
                next_check = last_row + WAIT_REPORT_S[0]
                while not ac.is_empty():
                    if ac.has_ready():
                        row = next(ac).result()
                        done[row["key"]] = row
                        if not buf:
                            buf_t0 = time.monotonic()
                        buf.append(row)
                        last_row = time.monotonic()
                        next_check = last_row + WAIT_REPORT_S[0]
                        if bar is not None:
                            bar.update(1)
                        if on_row is not None:
                            on_row(row)
                    else:
                        time.sleep(POLL_S)
                    now = time.monotonic()
                    if buf and (len(buf) >= bs or now - buf_t0 >= flush_s):
                        write_batch(out, buf)
                        buf = []
                    if now >= next_check:
                        if client.nthreads():
                            next_check = now + WAIT_REPORT_S[0]
                        else:           # else silence: queued runs wait for workers forever
                            where = client.scheduler.address
                            say(f"campaign {spec.name}: waiting for workers: the scheduler at "
                                f"{where} has none ({now - last_row:.0f} s without a finished "
                                f"run); start some, e.g. `dask worker {where} --nthreads 1`")
                            next_check = now + WAIT_REPORT_S[1]
            complete = True
        finally:
            write_batch(out, buf)           # finished runs are kept, whatever stopped us
            if bar is not None:
                bar.close()
            _shut_down(client, cluster, futures if not complete else None)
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
