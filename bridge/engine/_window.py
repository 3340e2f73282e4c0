"""Statistics over a run's whole analysed window, accumulated chunk by chunk.

The Welch sums of STREAM_CHANNELS (analytic.WelchStream), the VDV of the ride
channels (ISO 2631-1 §6.3.2) and the tensile counts of the tire forces: what a run
measures over its whole window, in memory of one chunk.
"""

from __future__ import annotations

import functools
import importlib
import sys
import threading

import numpy as np

from skidder import analytic

__all__ = ["STREAM_CHANNELS"]

signal = analytic.LazyModule("scipy.signal")

# the channels a rollout accumulates Welch sums of over its whole window: the ride
# channels (analytic.RIDE_CHANNELS, z theta phi), then the seat's fore-aft and lateral
# accelerations (Wd-weighted for the daily exposure A(8))
STREAM_CHANNELS = ("z", "theta", "phi", "seat_x", "seat_y")


# the Hann window's and the weighting filters' library, scipy.signal (~0.6 s of CPU and of
# the GIL to import), loads on a thread of its own when a core is spare (`start_loading`:
# `simulate` calls it when a run has finished, or at once when the runs leave a core
# free); until then a run's chunks wait in order: from PENDING_STEPS / 2 of them (300 s at
# 1 kHz, past a default run) it starts loading regardless, at PENDING_STEPS (24 MB of the
# five channels) the main thread imports it itself. Loaded while two runs stepped on two
# cores it took that CPU from them and, through the GIL, held up the main thread's chunks:
# 0.3-0.8 s of gaps in the stepping (docs/viewer.md)
PENDING_STEPS = 600_000
_LOADED = threading.Event()
_LOADER_LOCK = threading.Lock()
_LOADER: list = []


def _load_signal() -> None:
    try:
        importlib.import_module("scipy.signal")
    finally:           # a failed import is raised where the filter is first used
        _LOADED.set()


def start_loading() -> None:
    """scipy.signal imported on a daemon thread, once a process (at once if loaded)."""
    with _LOADER_LOCK:
        if _LOADER or _LOADED.is_set():
            return
        t = threading.Thread(target=_load_signal, name="skidder-load-scipy-signal", daemon=True)
        _LOADER.append(t)
        t.start()


@functools.lru_cache(maxsize=16)
def _weighting_sos(name: str, fs_hz: float) -> np.ndarray:
    """analytic.weighting_sos, designed once per process (~8 ms each; a campaign worker
    starts hundreds of runs at one rate). Shared: not to be written to (scipy's sosfilt
    takes no read-only array)."""
    return analytic.weighting_sos(name, fs_hz)


class _Window:
    """The window's accumulators: Welch sums, VDV fourth powers, tensile counts.

    dt: step, s; stream: the seat's columns (`_layout._Columns.stream`) or None (then
    only the tensile counts); g_up: gravity, m/s²; i_angle: the columns of theta_s,
    phi_s in q.
    """

    def __init__(self, dt: float, stream: dict | None, g_up: float, i_angle: tuple[int, int]):
        self.dt, self.stream, self.g_up, self.i_angle = dt, stream, g_up, i_angle
        # the whole analysed window, accumulated: the ride channels' Welch sums and VDV
        # (ISO 2631-1 §6.3.2) of z, theta, phi, weighted causally from rest at t = 0 (as
        # analytic.weight_signal on the whole record), fourth powers summed over the window;
        # both need scipy.signal (the Hann window, the weighting filters): they are made
        # once it has loaded (`_ready`), the chunks before then kept in order
        weights = dict.fromkeys(w for _, w in analytic.RIDE_CHANNELS.values())
        self.vdv_rows = {w: [j for j, (_, wj) in enumerate(analytic.RIDE_CHANNELS.values()) if wj == w]
                         for w in weights}
        self.welch = self.vdv_sos = self.vdv_zi = None
        self.pending: list = []             # (a, ride rows) of the chunks that waited
        self.pending_steps = 0
        self.vdv4 = np.zeros(len(analytic.RIDE_CHANNELS))
        self.tensile = np.zeros(4)
        if "scipy.signal" in sys.modules:    # loaded (or loading) already: no wait
            start_loading()

    @property
    def ready(self) -> bool:
        """Whether `result` can be made without importing scipy.signal first."""
        return self.stream is None or self.welch is not None or _LOADED.is_set()

    def _ready(self) -> None:
        """The Welch sums and the weighting filters made (their library imported, if not
        yet), and the chunks that waited for them taken in, in order."""
        self.welch = analytic.WelchStream(1.0 / self.dt, len(STREAM_CHANNELS), where="engine rollout")
        self.vdv_sos = {w: _weighting_sos(w, 1.0 / self.dt) for w in self.vdv_rows}
        self.vdv_zi = {w: np.zeros((sos.shape[0], len(self.vdv_rows[w]), 2))
                       for w, sos in self.vdv_sos.items()}
        for a, ride in self.pending:
            self._take(a, ride)
        self.pending.clear()

    def _take(self, a: int, ride: np.ndarray) -> None:
        for w, sos in self.vdv_sos.items():
            rows = self.vdv_rows[w]
            y, self.vdv_zi[w] = signal.sosfilt(sos, ride[rows], axis=-1, zi=self.vdv_zi[w])
            y2 = np.square(y[:, a:])
            self.vdv4[rows] += np.sum(y2 * y2, axis=1)
        if a < ride.shape[1]:
            self.welch.push(ride[:, a:].T)

    def push(self, a: int, qacc: np.ndarray, phys: np.ndarray | None, sens: np.ndarray,
             F: np.ndarray) -> None:
        """One chunk: its steps from a on are in the window. qacc (nstep, n_q); phys: the
        chunk's sensors with gravity removed when the record holds all of it, else None
        (the seat's columns are then made from sens (nstep, nsensordata)); F (nstep, 4) N."""
        nstep = sens.shape[0]
        if self.stream is not None:
            # channel-major (STREAM_CHANNELS): filters and FFTs run along contiguous rows
            ride = np.empty((len(STREAM_CHANNELS), nstep))
            ride[1] = qacc[:, self.i_angle[0]]
            ride[2] = qacc[:, self.i_angle[1]]
            seat = self.stream
            if phys is not None:
                ride[[0, 3, 4]] = phys[:, seat["cols"]].T
            else:
                ride[[0, 3, 4]] = sens[:, seat["cols"]].T
                if seat["g_rows"]:
                    ride[seat["g_rows"]] -= self.g_up * sens[:, seat["g_src"]].T
            if self.welch is None and 2 * (self.pending_steps + nstep) > PENDING_STEPS:
                start_loading()
            if self.welch is None and (_LOADED.is_set()
                                       or self.pending_steps + nstep > PENDING_STEPS):
                self._ready()
            if self.welch is None:
                self.pending.append((a, ride))      # a new array each chunk: no copy
                self.pending_steps += nstep
            else:
                self._take(a, ride)
        if a < nstep:
            self.tensile += np.count_nonzero(F[a:] < 0.0, axis=0)

    def result(self) -> tuple:
        """The window's Welch estimate (None under one segment) and VDV (None without the
        seat's channels), m/s^1.75 and rad/s^1.75."""
        if self.stream is not None and self.welch is None:
            self._ready()
        welch = self.welch.result() if self.welch is not None and self.welch.n_segments else None
        vdv = (dict(zip(analytic.RIDE_CHANNELS, (self.vdv4 * self.dt) ** 0.25))
               if self.stream is not None and self.welch.n_samples else None)
        return welch, vdv
