"""Surfaces read block by block: the heights of a terrain too long to hold whole
(docs/engine.md, 'The moving heightfield window').

A source gives the grid's columns c0 .. c1 - 1 on demand, (ny, c1 - c0) float64, m:

- `ArraySource`: a grid held in memory (or a numpy memmap of a file), sliced;
- `CosineSource`: `synthesize`'s two-track cosine sum evaluated for the block only. The
  whole-grid synthesis is one inverse FFT over the period's N columns,
  z_i = Re sum_k c_k exp(2 pi j k i / N); a block of B columns from c0 is the same sum
  at i = c0 + b, b = 0 .. B - 1: the phasors d_k = c_k exp(2 pi j k c0 / N) (O(components),
  k c0 reduced mod N in integers), then chirp-z transforms (Bluestein, by scipy.fft) for the B
  points, LINE_CHUNK lines at a time: O(K log(LINE_CHUNK + B)) time a block, and the memory
  of one chunk, not of the K lines. The heights equal the FFT's to ~1e-13 m (tested), far
  below the float32 storage step of the grid (span / 2^24 ~ 1e-8 m).

A windowed `Heightfield` (its ``source``) holds only its first window in ``z_m`` and reads
everything else through `Heightfield.view`; the engine writes the window ahead into
``model.hfield_data`` between chunks (`skidder.bridge.engine`, `_Slide`).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import threading
from collections import OrderedDict

import numpy as np

from skidder.analytic import LazyModule

sfft = LazyModule("scipy.fft")     # a long terrain's blocks: not before every rollout's first step

__all__ = ["ArraySource", "CosineSource", "BLOCK_COLS"]

BLOCK_COLS = 1 << 17     # columns a block (1.3 km at 1 cm): the last few are kept (LRU)
CACHE_BLOCKS = 4
LINE_CHUNK = 1 << 16     # spectrum lines a chirp-z transform of a block sums (CosineSource)


@functools.cache
def _malloc_trim():
    """glibc's malloc_trim, or None (another C library)."""
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


def _release_freed() -> None:
    """Hand the freed pages of a block's temporaries back to the system (glibc keeps them
    in the threads' malloc arenas: measured, 14 blocks of 716,000 cosines made in two
    threads left the resident memory 80 MB up without this and 50 MB down with it)."""
    trim = _malloc_trim()
    if trim is not None:
        trim(0)


class _Blocks:
    """Columns assembled from fixed blocks, the last CACHE_BLOCKS kept (thread-safe: the
    engine's native threads place the window while the main thread reads the record's
    path)."""

    def __init__(self, ny: int, nx: int):
        self.ny, self.nx = int(ny), int(nx)
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()
        # one block synthesised at a time: two runs' native threads (and the main thread's
        # views) that need the same new block would otherwise each make it, their
        # temporaries side by side (17 MB each at 716,000 cosines, CosineSource)
        self._making = threading.Lock()
        self._ranges: dict[int, tuple[float, float]] = {}    # (min, max) a block, m

    def _block(self, b: int) -> np.ndarray:
        raise NotImplementedError

    def _cached(self, b: int) -> np.ndarray | None:
        with self._lock:
            z = self._cache.get(b)
            if z is not None:
                self._cache.move_to_end(b)
            return z

    def block(self, b: int) -> np.ndarray:
        z = self._cached(b)
        if z is not None:
            return z
        with self._making:
            z = self._cached(b)            # made meanwhile by another thread
            if z is not None:
                return z
            z = self._block(b)
            _release_freed()
            z.flags.writeable = False
            with self._lock:
                self._cache[b] = z
                while len(self._cache) > CACHE_BLOCKS:
                    self._cache.popitem(last=False)
        return z

    def columns(self, c0: int, c1: int) -> np.ndarray:
        """Heights of columns c0 .. c1 - 1 (ny, c1 - c0), m (a new array)."""
        c0, c1 = int(c0), int(c1)
        if not (0 <= c0 < c1 <= self.nx):
            raise ValueError(f"columns [{c0}, {c1}) outside the source's [0, {self.nx})")
        out = np.empty((self.ny, c1 - c0))
        for b in range(c0 // BLOCK_COLS, (c1 - 1) // BLOCK_COLS + 1):
            z = self.block(b)
            a0, a1 = max(c0, b * BLOCK_COLS), min(c1, b * BLOCK_COLS + z.shape[1])
            out[:, a0 - c0:a1 - c0] = z[:, a0 - b * BLOCK_COLS:a1 - b * BLOCK_COLS]
        return out

    def rows_equal(self, r0: int, r1: int) -> bool:
        """Whether grid rows r0 and r1 are equal along the whole grid (one pass)."""
        return all(np.array_equal(z[r0], z[r1]) for z in
                   (self._block(b) for b in range((self.nx - 1) // BLOCK_COLS + 1)))

    def z_range(self) -> tuple[float, float]:
        """(min, max) of every height, m: one pass over the blocks (memory of one)."""
        lo, hi = np.inf, -np.inf
        for b in range((self.nx - 1) // BLOCK_COLS + 1):
            blo, bhi = self.block_range(b)
            lo, hi = min(lo, blo), max(hi, bhi)
        return lo, hi

    def block_range(self, b: int) -> tuple[float, float]:
        """(min, max) of block b's heights, m, kept once found (`z_range`'s pass finds
        them all: a source with obstacles laid asks again only for the blocks they
        touch)."""
        got = self._ranges.get(b)
        if got is None:
            z = self._cached(b)
            if z is None:
                z = self._block(b)       # not cached: a pass over all of them
            got = self._ranges[b] = (float(z.min()), float(z.max()))
            del z
            _release_freed()
        return got


class ArraySource(_Blocks):
    """A grid z (ny, nx), m, read by slices (a numpy memmap stays on disk)."""

    def __init__(self, z: np.ndarray):
        super().__init__(*z.shape)
        self.z = z

    def _block(self, b: int) -> np.ndarray:
        return np.array(self.z[:, b * BLOCK_COLS:min((b + 1) * BLOCK_COLS, self.nx)], dtype=float)

    def z_range(self) -> tuple[float, float]:
        return float(np.min(self.z)), float(np.max(self.z))

    def block_range(self, b: int) -> tuple[float, float]:
        z = self.z[:, b * BLOCK_COLS:min((b + 1) * BLOCK_COLS, self.nx)]
        return float(np.min(z)), float(np.max(z))

    def rows_equal(self, r0: int, r1: int) -> bool:
        return bool(np.array_equal(self.z[r0], self.z[r1]))


def _chirp(m: np.ndarray, N: int) -> np.ndarray:
    """exp(j pi m^2 / N) for integers m, the exponent reduced mod 2N exactly (int64)."""
    m = np.asarray(m, dtype=np.int64)
    return np.exp(1j * np.pi * ((m * m) % (2 * N)) / N)


def _chirp_filter(K: int, n_out: int, N: int) -> np.ndarray:
    """The FFT of Bluestein's chirp filter conj(exp(j pi m^2 / N)), m = -(K - 1) .. n_out - 1,
    laid out circularly on next_fast_len(K + n_out - 1) points (complex)."""
    L = sfft.next_fast_len(K + n_out - 1)
    h = np.zeros(L, complex)
    h[:n_out] = np.conj(_chirp(np.arange(n_out), N))
    if K > 1:
        h[L - (K - 1):] = np.conj(_chirp(np.arange(K - 1, 0, -1), N))
    return sfft.fft(h, overwrite_x=True)


def _czt_unit(d: np.ndarray, H: np.ndarray, post: np.ndarray) -> np.ndarray:
    """X[b] = sum_n d[n] exp(2 pi j n b / N), b = 0 .. n_out - 1, by Bluestein
    (nb = (n^2 + b^2 - (b - n)^2) / 2, a convolution by FFT): d (K,) complex already
    times its chirp exp(j pi n^2 / N); H `_chirp_filter(K', n_out, N)` for some K' >= K
    (a shorter d is zero-padded into it); post (n_out,) the output's chirp
    exp(j pi b^2 / N), with any factor of the caller's folded in. A new array.

    scipy.signal.czt forms its chirps as w ** (k^2 / 2) in floating point, whose phase
    error grows with k^2 / N (~1e-7 of the amplitude at 700 000 lines): here the
    exponents are reduced mod 2N in integers first, so the error is the FFTs' own.
    """
    a = np.zeros(H.size, complex)
    a[:d.shape[-1]] = d
    a = sfft.fft(a, overwrite_x=True)
    a *= H
    return sfft.ifft(a, overwrite_x=True)[:post.size] * post


class CosineSource(_Blocks):
    """`synthesize`'s two-track grid, rows (right, right, left, left), block by block.

    coefs(sl) -> (coef_r, coef_l): the spectrum lines k_lo + sl of the period's inverse
    FFT (z_i = Re sum_k coef_k exp(2 pi j k i / N)), m, made a slice at a time (the
    terrain's components hold what they are made of); n_lines: K lines; n_period: N
    columns a period; nx: the grid's columns; x0_m, dx_m: its first x and step; ramp:
    (flat_end_m, ramp_end_m) of the raised-cosine lead-in, or None.

    A block sums the lines LINE_CHUNK at a time, each chunk by its own chirp-z transform
    of the block's columns (one chirp filter serves them all): the memory a block needs
    is that of a chunk, not of the K lines (measured at 8 h's 716,000 lines: 47 MB of
    temporaries and a 14 MB filter with one transform of them all).
    """

    def __init__(self, coefs, n_lines: int, k_lo: int, n_period: int,
                 nx: int, x0_m: float, dx_m: float, ramp: tuple[float, float] | None):
        super().__init__(4, nx)
        self.coefs, self.K, self.k_lo = coefs, int(n_lines), int(k_lo)
        self.N, self.x0, self.dx, self.ramp = int(n_period), float(x0_m), float(dx_m), ramp
        self._filters: dict[tuple[int, int], np.ndarray] = {}   # by (chunk, block length)

    def rows_equal(self, r0: int, r1: int) -> bool:
        """Rows (right, right, left, left): equal within a track's pair, by construction."""
        return r0 == r1 or {r0, r1} in ({0, 1}, {2, 3})

    def _block(self, b: int) -> np.ndarray:
        c0 = b * BLOCK_COLS
        n = min(BLOCK_COLS, self.nx - c0)
        N = self.N
        nb = min(BLOCK_COLS, self.nx)   # the last block too (then cut): one chirp filter
        kc = min(LINE_CHUNK, self.K)    # the last chunk, shorter, zero-padded into it
        H = self._filters.get((kc, nb))
        if H is None:
            H = self._filters[(kc, nb)] = _chirp_filter(kc, nb, N)
        chirp_in = _chirp(np.arange(kc), N)
        bb = np.arange(nb, dtype=np.int64)
        z = np.zeros((2, nb))
        for s0 in range(0, self.K, kc):
            sl = slice(s0, min(s0 + kc, self.K))
            k0 = self.k_lo + s0
            # the block's phasors exp(2 pi j k c0 / N), k c0 mod N exactly in integers
            ph = (k0 + np.arange(sl.stop - s0, dtype=np.int64)) * (c0 % N)
            ph %= N
            rot = np.exp(2j * np.pi / N * ph)
            del ph
            rot *= chirp_in[:rot.size]
            # sum_m d_m w^{(k0 + m) b}, w = exp(2 pi j / N), at b = 0..nb-1: w^{k0 b} times
            # the chirp-z transform (Bluestein) of d, its chirps reduced mod 2N in integers:
            # the output's chirp and w^{k0 b} together, exp(j pi (b^2 + 2 k0 b) / N)
            post = np.exp(1j * np.pi / N * ((bb * (bb + 2 * k0)) % (2 * N)))
            for t, coef in enumerate(self.coefs(sl)):      # right, left
                coef *= rot
                z[t] += np.real(_czt_unit(coef, H, post))
        z = z[:, :n]
        if self.ramp is not None:
            flat_end, ramp_end = self.ramp
            x = self.x0 + self.dx * np.arange(c0, c0 + n)       # as synthesize's grid x
            w = np.clip((x - flat_end) / (ramp_end - flat_end), 0.0, 1.0)
            z = (0.5 - 0.5 * np.cos(np.pi * w)) * z
        return np.stack([z[0], z[0], z[1], z[1]])
