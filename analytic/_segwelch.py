"""A long record's Welch estimates in groups of segments and its linear detrend in blocks,
in memory bounded by a group or a block.

scipy.signal's welch, csd and coherence lay every segment of a record out at once (the
segments, their windowed copies and their FFTs: about 4 x 3 copies of the record at 75 %
overlap, per channel). A Welch estimate is the mean of its segments' periodograms, so a
record whose segments are taken GROUP_SAMPLES samples' worth at a time gives the same
mean: sum_g K_g P_g / K, P_g scipy's estimate over the K_g segments of group g (the slice
of the record they cover, the same segments in the same order as the whole record's).
A record of one group is handed to scipy whole (the numbers of before, to the bit);
several groups differ from the whole record's estimate only in the order of the
additions (relative ~1e-15, tested). The detrend: `detrend_linear`. docs/terrain-files.md,
'A long file'.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GROUP_SAMPLES", "segment_groups", "grouped_welch", "grouped_csd",
           "grouped_coherence", "welch_psd_grouped", "detrend_linear", "DETREND_WHOLE_MAX"]

#: segment samples a group lays out at once (its segments x nperseg, per channel): 2^21
#: float64 are 16 MB a copy, about 100 MB of scipy's temporaries for a two-track estimate
GROUP_SAMPLES = 1 << 21
#: samples (all columns together) up to which `detrend_linear` is scipy's detrend itself;
#: beyond, its least-squares solve's temporaries (about 5 copies of the record: 330 MB
#: for two 40 km tracks at 1 cm) give way to the closed form, a block at a time
DETREND_WHOLE_MAX = 1 << 21
DETREND_BLOCK = 1 << 18


def segment_groups(n: int, nperseg: int, noverlap: int, *,
                   group_samples: int = GROUP_SAMPLES) -> list[tuple[int, int, int]]:
    """[(a, b, k)]: record slices [a, b) whose k whole segments (every nperseg - noverlap
    samples from a) are, group after group, the segments of a record of n samples (an
    incomplete last one dropped, as scipy does); one group (0, n, K) when they fit."""
    step = nperseg - noverlap
    K = 0 if n < nperseg else 1 + (n - nperseg) // step
    per = max(1, int(group_samples) // int(nperseg))
    if K <= per:
        return [(0, int(n), int(K))]
    return [(k0 * step, (min(k0 + per, K) - 1) * step + nperseg, min(k0 + per, K) - k0)
            for k0 in range(0, K, per)]


def _grouped(fn, groups):
    """The mean over all segments of fn(a, b), each fn the mean over its own k."""
    if len(groups) == 1:
        return fn(*groups[0][:2])
    acc = None
    for a, b, k in groups:
        r = fn(a, b)
        f, p = r[0], r[1] * k
        acc = p if acc is None else acc + p
    return f, acc / sum(k for *_, k in groups)


def grouped_welch(x, *, fs: float, nperseg: int, noverlap: int, axis: int = 0,
                  group_samples: int = GROUP_SAMPLES, **kw):
    """scipy.signal.welch(x, fs=fs, nperseg=nperseg, noverlap=noverlap, axis=axis, **kw)
    (window, detrend, scaling as given; average "mean") over groups of segments along
    axis 0 or -1 of a 1-D or 2-D x: (f, Pxx)."""
    from scipy import signal
    x = np.asarray(x)
    n = x.shape[axis]
    groups = segment_groups(n, nperseg, noverlap, group_samples=group_samples)

    def part(a, b):
        sl = x[a:b] if axis in (0, -x.ndim) else x[..., a:b]
        return signal.welch(sl, fs=fs, nperseg=nperseg, noverlap=noverlap, axis=axis, **kw)
    return _grouped(part, groups)


def grouped_csd(x, y, *, fs: float, nperseg: int, noverlap: int,
                group_samples: int = GROUP_SAMPLES, **kw):
    """scipy.signal.csd(x, y, ...) of two 1-D records of one length, over groups of
    segments: (f, Pxy) (scipy's convention: the mean of conj(X) Y)."""
    from scipy import signal
    groups = segment_groups(len(x), nperseg, noverlap, group_samples=group_samples)
    return _grouped(lambda a, b: signal.csd(x[a:b], y[a:b], fs=fs, nperseg=nperseg,
                                            noverlap=noverlap, **kw), groups)


def grouped_coherence(x, y, *, fs: float, nperseg: int, noverlap: int,
                      group_samples: int = GROUP_SAMPLES, **kw):
    """scipy.signal.coherence(x, y, ...) of two 1-D records, |Pxy|² / Pxx / Pyy (scipy's
    own expression) from grouped estimates; one group: scipy's coherence itself."""
    from scipy import signal
    groups = segment_groups(len(x), nperseg, noverlap, group_samples=group_samples)
    args = dict(fs=fs, nperseg=nperseg, noverlap=noverlap, **kw)
    if len(groups) == 1:
        return signal.coherence(x, y, **args)
    f, pxx = grouped_welch(x, group_samples=group_samples, **args)
    _, pyy = grouped_welch(y, group_samples=group_samples, **args)
    _, pxy = grouped_csd(x, y, group_samples=group_samples, **args)
    return f, np.abs(pxy) ** 2 / pxx / pyy


def welch_psd_grouped(x, fs_hz: float, *, resolution_hz: float = 0.125, overlap: float = 0.75,
                      where: str = "record", group_samples: int = GROUP_SAMPLES):
    """`welch_psd` (time-major x (n,) or (n, n_channel); Hann, mean removed per segment,
    one-sided per Hz) over groups of segments: the same `WelchPSD`; a record of one group
    is `welch_psd`'s own."""
    from ._welch import WelchPSD, _segment, welch_dof, welch_psd, welch_segments
    x = np.asarray(x, dtype=float)
    x2 = x[:, None] if x.ndim == 1 else x
    nperseg, noverlap = _segment(fs_hz, resolution_hz, overlap, where)
    n = x2.shape[0]
    if len(segment_groups(n, nperseg, noverlap, group_samples=group_samples)) == 1:
        return welch_psd(x, fs_hz, resolution_hz=resolution_hz, overlap=overlap, where=where)
    f, p = grouped_welch(x2, fs=fs_hz, window="hann", nperseg=nperseg, noverlap=noverlap,
                         detrend="constant", scaling="density", axis=0,
                         group_samples=group_samples)
    K = welch_segments(n, nperseg, noverlap)
    return WelchPSD(freq_hz=f, psd=p, fs_hz=float(fs_hz), nperseg=nperseg, noverlap=noverlap,
                    n_segments=K, dof=welch_dof(K, nperseg, noverlap))


def detrend_linear(z, *, whole_max: int = DETREND_WHOLE_MAX) -> np.ndarray:
    """Each column of z (n,) or (n, n_col) with its least-squares line removed, a new
    float64 array of z's shape: scipy.signal.detrend(z, axis=0, type="linear") for a
    record of at most whole_max samples (all columns), else the closed form a block at a
    time (the line through the centred index t = i - (n - 1)/2 is orthogonal to the
    constant: intercept mean(z), slope sum(t z) / sum(t²), sum(t²) = n (n² - 1) / 12),
    which differs from scipy's solve by rounding only (tested, docs/terrain-files.md,
    'A long file')."""
    from scipy import signal
    z = np.asarray(z, dtype=float)
    if z.size <= whole_max:
        return signal.detrend(z, axis=0, type="linear")
    n = z.shape[0]
    c = 0.5 * (n - 1)
    blocks = range(0, n, DETREND_BLOCK)
    tz = sum(np.tensordot(np.arange(a, min(a + DETREND_BLOCK, n)) - c, z[a:a + DETREND_BLOCK],
                          axes=(0, 0)) for a in blocks)
    slope = tz / (n * (n * n - 1.0) / 12.0)
    mean = np.mean(z, axis=0)
    out = np.empty(z.shape)
    for a in blocks:
        t = np.arange(a, min(a + DETREND_BLOCK, n)) - c
        out[a:a + t.size] = z[a:a + t.size] - mean - np.multiply.outer(t, slope)
    return out
