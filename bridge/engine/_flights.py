"""Flights: the tire's losses of contact long enough to be lift-off, counted chunk by chunk.

A shorter loss is the contact passing a prism edge (``contact_chatter_fraction``);
docs/engine.md, 'Envelope'.
"""

from __future__ import annotations

import numpy as np

from ._model import EngineError

__all__: list[str] = []

# a loss of contact shorter than the contact's own time constant (solref 4 dt) plus a
# step is the solver passing a prism edge, not a flight (docs/engine.md, 'The modules')
FLIGHT_MIN_STEPS = 5


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(starts, ends) of the True runs of a 1-D bool array, ends exclusive."""
    _, a, b = _column_runs(mask[:, None])
    return a, b


def _column_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(column, start, end) of the True runs of each column of a (n, k) bool array, ends
    exclusive, column by column: one pass for all columns (a chunk's chatter has
    hundreds of runs)."""
    n, k = mask.shape
    if n == 0:
        return (np.zeros(0, dtype=np.intp),) * 3
    edge = np.zeros((k, n + 1), dtype=np.int8)
    m = mask.T.astype(np.int8)
    edge[:, 0] = m[:, 0]
    np.subtract(m[:, 1:], m[:, :-1], out=edge[:, 1:n])
    edge[:, n] = -m[:, -1]
    col, at = np.nonzero(edge)        # row-major: column by column, each in time order
    return col[0::2], at[0::2], at[1::2]


def _flights(lost: np.ndarray, min_steps: int) -> np.ndarray:
    """``lost`` (n, k) bool with the runs shorter than min_steps cleared."""
    col, a, b = _column_runs(lost)
    keep = b - a >= min_steps
    mark = np.zeros((lost.shape[0] + 1, lost.shape[1]), dtype=np.int8)
    mark[a[keep], col[keep]] = 1      # runs are apart: no start is another's end
    mark[b[keep], col[keep]] = -1
    return np.cumsum(mark[:-1], axis=0, dtype=np.int32) > 0


class _FlightCounter:
    """Flights (contact lost for >= FLIGHT_MIN_STEPS steps) counted chunk by chunk.

    Whether step s is in a flight is decided by the steps s - M + 1 .. s + M - 1
    (M = FLIGHT_MIN_STEPS): a run of M or more that contains s has M of its steps
    there, a shorter run has fewer. So a step is decided once M - 1 steps after it
    are known, with the M - 1 decided before it kept: exactly what `_flights` gives
    on the whole series, in memory of one chunk.
    """

    def __init__(self, n0: int, n_rec: int):
        self.n0, self.n_rec = n0, n_rec
        self.tail = np.zeros((0, 4), dtype=bool)    # the last M - 1 decided steps
        self.buf = np.zeros((0, 4), dtype=bool)     # steps not yet decided, from self.i0
        self.i0 = 0
        self.airborne = np.zeros(4, dtype=np.int64)
        self.all_airborne = 0
        self.longest = np.zeros(4, dtype=np.int64)
        self.run = np.zeros(4, dtype=np.int64)       # flight steps running at the decided end
        self.lost_window = np.zeros(4)
        self.chatter = np.zeros(4)

    def push(self, i0: int, raw: np.ndarray, record: np.ndarray) -> None:
        """raw (k, 4): tire force <= 0 at steps i0 .. i0 + k - 1 (contiguous pushes)."""
        if i0 != self.i0 + len(self.buf):
            raise EngineError(f"internal: flight steps pushed from {i0}, expected {self.i0 + len(self.buf)}")
        self.buf = np.concatenate([self.buf, raw])
        self._decide(len(self.buf) - (FLIGHT_MIN_STEPS - 1), record)

    def finish(self, record: np.ndarray) -> None:
        self._decide(len(self.buf), record)

    def _decide(self, k: int, record: np.ndarray) -> None:
        """Decide the first k buffered steps."""
        if k <= 0:
            return
        buf, i0, nt = self.buf, self.i0, len(self.tail)
        if buf.any() or self.tail.any():
            fl = _flights(np.concatenate([self.tail, buf]), FLIGHT_MIN_STEPS)[nt:nt + k]
        else:                                        # nothing lost (bonded, smooth ground)
            fl = np.zeros((k, 4), dtype=bool)
        pend = buf[:k]
        a = min(max(self.n0 - i0, 0), k)
        self.lost_window += fl[a:].sum(axis=0)
        self.chatter += (pend & ~fl)[a:].sum(axis=0)
        self.airborne += fl.sum(axis=0)
        self.all_airborne += int(fl.all(axis=1).sum())
        col, a_all, b_all = _column_runs(fl) if fl.any() else (np.zeros(0, dtype=np.intp),) * 3
        for i in range(4):
            starts, ends = a_all[col == i], b_all[col == i]
            if not starts.size:
                self.run[i] = 0
                continue
            lengths = ends - starts
            if starts[0] == 0:
                lengths[0] += self.run[i]
            self.longest[i] = max(self.longest[i], int(lengths.max()))
            self.run[i] = lengths[-1] if ends[-1] == k else 0
        r = min(i0 + k, self.n_rec) - i0
        if r > 0:
            record[i0:i0 + r] = fl[:r]
        self.tail = np.concatenate([self.tail, pend])[-(FLIGHT_MIN_STEPS - 1):]
        self.buf = buf[k:]
        self.i0 = i0 + k
