"""The chunk scheduler: every run's chunks on the native threads, in order within a run.

The chunks of all runs share the native threads first come, first served, each run's
in order and each from the last state and warm start of the one before (a chunked run
is one continuous integration); the main thread processes them beside the native
calls, which release the GIL.
"""

from __future__ import annotations

import queue
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import mujoco
import mujoco.rollout
import numpy as np

from ._model import EngineError

__all__: list[str] = []

# simulated seconds per native call (progress, early stop): an interrupt waits for the
# call in flight, ~0.04-0.1 s of wall time a run on this machine. Each chunk costs ~100
# numpy calls of fixed overhead: 4 s against 2 s cut the Python time per step in place by
# a fifth (benchmarks/rollout.py --chunk-s, docs/campaigns.md)
CHUNK_S = 4.0
TAIL_STEPS = 500   # a run's last chunk, whose processing nothing runs beside


class _Stream:
    """One run's chunks on their way through the native threads (`_advance`)."""

    def __init__(self, run, chunk_s: float):
        """run: a `_rollout._Run`; chunk_s: simulated seconds a chunk."""
        self.run = run
        m = run.m
        k = max(1, int(round(chunk_s / run.dt)))             # steps a chunk
        if run.max_chunk_steps is not None:                  # a wrapped terrain's room
            k = min(k, run.max_chunk_steps)
        n = run.nstep
        self.chunks = [(i0, min(k, n - i0)) for i0 in range(0, n, k)]
        # the last chunk's processing is the one nothing runs beside: a short one
        i0, k_last = self.chunks[-1]
        tail = min(TAIL_STEPS, k_last // 2)
        if tail:
            self.chunks[-1:] = [(i0, k_last - tail), (i0 + k_last - tail, tail)]
        self.n = len(self.chunks)
        # its own MjData, and the contact solver's warm start handed from each chunk to
        # the next (the rollout starts a call cold otherwise): a run is one continuous
        # integration, bit for bit, whatever the chunks and the threads
        self.data = mujoco.MjData(m)
        self.warm = None
        self.start = run.state0[None].copy()    # the state the next chunk starts from
        self.x_now = run.ground.wx0             # the wheels' centre x there
        shape = (1, k, run.state0.size), (1, k, m.nsensordata)
        self.bufs = [tuple(np.empty(sh) for sh in shape) for _ in range(2)]
        self.ctrl: dict[int, np.ndarray | None] = {}
        self.launched = self.finished = self.processed = 0
        self.lock = threading.Lock()

    def make_controls(self, c: int) -> None:
        """Chunk c's controls (1, k, nu), ahead, in the main thread (it is Python work):
        the bonded ground schedule, or the constant control."""
        if c >= self.n or c in self.ctrl:
            return
        r = self.run
        if r.bonded:
            self.ctrl[c] = np.ascontiguousarray(r.ground.ctrl_chunk(*self.chunks[c])[None])
        else:
            self.ctrl[c] = r.ctrl[None, None] if r.m.nu else None

    def buffers(self, c: int) -> tuple[np.ndarray, np.ndarray]:
        k = self.chunks[c][1]
        out = tuple(b[:, :k] for b in self.bufs[c % 2])
        # the rollout fills its outputs in place only when they are C-contiguous float64
        # (a prefix of one run's rows is); anything else it silently copies, and the run
        # would read stale data (it did: a run "diverged" near t = 55 s)
        if not all(a.flags.c_contiguous and a.dtype == np.float64 for a in out):
            raise EngineError("internal: rollout output buffer is not C-contiguous float64")
        return out


def _advance(streams: list[_Stream], nthread: int, bar, poll_s: float = 0.1,
             on_done=None, on_chunk=None) -> None:
    """Run every stream's chunks, in order within each run, on nthread native threads.

    A run's next chunk is queued as soon as the engine has finished its previous one, the
    main thread has processed the one before that (whose buffer it takes: two a run) and
    its controls are made. The pool takes chunks first in, first out, so the runs advance
    together and the threads stay busy to the end (docs/engine.md, 'The modules': fixed
    lanes of runs left a core idle). The main thread maps and checks the chunks as they
    come while the engine runs the next ones (the native call releases the GIL; the GIL
    serialises the Python work of all runs anyway). It waits in poll_s steps, so a
    Ctrl-C is acted on at once. on_done(stream), if given, is called in the main thread as
    soon as a stream's last chunk is processed (the others may still be running);
    on_chunk(stream) after each of its chunks is processed (before on_done).
    """
    done: queue.SimpleQueue = queue.SimpleQueue()
    stop = threading.Event()
    local = threading.local()
    engines: list = []
    pool = ThreadPoolExecutor(max_workers=max(1, nthread))

    def engine():
        ro = getattr(local, "ro", None)
        if ro is None:         # one per native thread: a Rollout is not shared between threads
            ro = local.ro = mujoco.rollout.Rollout(nthread=0)
            engines.append(ro)
        return ro

    def launch(s: _Stream) -> None:
        with s.lock:
            c = s.launched
            if (stop.is_set() or c >= s.n or s.finished < c or s.processed < c - 1
                    or c not in s.ctrl):
                return
            s.launched += 1
            ctrl = s.ctrl.pop(c)
        try:
            pool.submit(call, s, c, ctrl, s.buffers(c))
        except RuntimeError:   # the pool is shutting down: a chunk failed or Ctrl-C
            if not stop.is_set():
                raise

    def call(s: _Stream, c: int, ctrl, buf) -> None:
        try:
            run = s.run
            if run.wrap is not None:
                run.wrap.place_ground(s.x_now)
            t0 = time.perf_counter()
            st, sd = engine().rollout(run.m, s.data, s.start, ctrl, nstep=buf[0].shape[1],
                                      initial_warmstart=s.warm, state=buf[0], sensordata=buf[1])
            wall = time.perf_counter() - t0
            if run.wrap is not None:
                s.x_now = sd[0, -1, run.wrap.centre_x].copy()
                run.wrap.check_window(s.x_now, s.chunks[c][0] + buf[0].shape[1])
            s.start = np.ascontiguousarray(st[:, -1])
            s.warm = s.data.qacc_warmstart[None].copy()
            with s.lock:
                s.finished += 1
            done.put((s, c, wall, st[0], sd[0], None))
        except BaseException as exc:      # handed to the main thread, which raises it
            done.put((s, c, 0.0, None, None, exc))
            return
        launch(s)

    try:
        for s in streams:          # every run's first chunk under way, then the rest
            s.make_controls(0)
            launch(s)
        for s in streams:
            s.make_controls(1)
            launch(s)          # in case the first chunk ended before its successor's controls
        for _ in range(sum(s.n for s in streams)):
            while True:
                try:
                    s, c, wall, st, sd, exc = done.get(timeout=poll_s)
                    break
                except queue.Empty:
                    continue
            if exc is not None:
                raise exc
            s.run.wall += wall
            s.run.chunk(st.shape[0], st, sd)
            s.make_controls(c + 2)
            with s.lock:
                s.processed += 1
            launch(s)
            if bar is not None:
                bar.update(st.shape[0])
            if on_chunk is not None:
                on_chunk(s)
            if on_done is not None and s.processed == s.n:
                on_done(s)
    finally:
        stop.set()
        # queued chunks are dropped; the running ones (one a thread) end first
        pool.shutdown(wait=True, cancel_futures=True)
        for ro in engines:
            ro.close()
