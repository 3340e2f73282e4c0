"""Figures of a measured terrain profile: the tracks' displacement PSDs with their Welch
band and power-law fits, and the coherence between the tracks against the two-track
models. Arrays in, a matplotlib Figure out."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from typing import TYPE_CHECKING

import numpy as np

from ._figures import _figure
from ._util import VizError, as_array

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_profile_spectra"]


def plot_profile_spectra(n_cpm, psd_m3, band_lo: float, band_hi: float, *, tracks: Sequence[str],
                         fits: Sequence[tuple[float, float, float, float]],
                         coherence=None, title: str | None = None) -> Figure:
    """Track PSDs, their 95 % band, the fits, and (optionally) the tracks' coherence.

    Parameters
    ----------
    n_cpm : (n_freq,) spatial frequencies, cycles/m (the 0 bin is skipped)
    psd_m3 : (n_freq, n_track) one-sided displacement PSDs, m³
    band_lo, band_hi : factors of the Welch estimate's 95 % confidence band
    tracks : names of the n_track columns
    fits : per track (alpha m³, beta, n_lo, n_hi cycles/m): G = alpha n^-beta over its band
    coherence : None, or (n_cpm (m,), msc (m,), lo (m,), hi (m,), models {name: (m,)})

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = as_array("n_cpm", n_cpm, ndim=1)
    g = as_array("psd_m3", psd_m3, shape=(n.size, None))
    if len(tracks) != g.shape[1] or len(fits) != g.shape[1]:
        raise VizError(f"tracks, fits: expected {g.shape[1]} of each (one per PSD column)")
    pos = n > 0
    fig = _figure(figsize=(7.0, 8.0 if coherence is not None else 4.8), layout="constrained")
    axes = fig.subplots(2 if coherence is not None else 1, 1, squeeze=False)[:, 0]
    ax = axes[0]
    for i, (name, (a, b, lo, hi)) in enumerate(zip(tracks, fits)):
        line, = ax.loglog(n[pos], g[pos, i], lw=0.8, label=f"{name} track (Welch)")
        ax.fill_between(n[pos], g[pos, i] / band_hi, g[pos, i] / band_lo, color=line.get_color(),
                        alpha=0.15, lw=0)
        nn = np.geomspace(lo, hi, 100)
        ax.loglog(nn, a * nn ** -b, color=line.get_color(), lw=2, ls="--",
                  label=f"{name}: G = {a:.3g} n$^{{-{b:.3g}}}$ m³")
    # the fitted band with an octave each side: beyond it a file's spectrum is its
    # instrument's (anti-alias roll-off, synthesis band edges), not the ground's
    x_lo = max(min(f[2] for f in fits) / 2, n[pos].min())
    x_hi = min(max(f[3] for f in fits) * 2, n.max())
    ax.set_xlim(x_lo, x_hi)
    seen = g[pos][(n[pos] >= x_lo) & (n[pos] <= x_hi)]
    seen = seen[seen > 0]
    if seen.size:
        ax.set_ylim(seen.min() / band_hi / 2, seen.max() / band_lo * 2)
    ax.set_xlabel("spatial frequency n, cycles/m")
    ax.set_ylabel("displacement PSD G(n), m³")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    if coherence is not None:
        nc, msc, lo_c, hi_c, models = coherence
        nc = as_array("coherence n", nc, ndim=1)
        if not isinstance(models, Mapping):
            raise VizError("coherence models: expected a mapping name -> gamma² array")
        ax2 = axes[1]
        p2 = nc > 0
        ax2.semilogx(nc[p2], np.asarray(msc)[p2], color="k", lw=0.8, label="estimate (Welch)")
        ax2.fill_between(nc[p2], np.asarray(lo_c)[p2], np.asarray(hi_c)[p2], color="k", alpha=0.12,
                         lw=0, label="95 % band")
        for name, m in models.items():
            ax2.semilogx(nc[p2], np.asarray(m)[p2], lw=1.6, label=f"model: {name}")
        ax2.set_ylim(0, 1.02)
        ax2.set_xlim(x_lo, x_hi)
        ax2.set_xlabel("spatial frequency n, cycles/m")
        ax2.set_ylabel("coherence γ² between the tracks")
        ax2.grid(True, which="both", alpha=0.3)
        ax2.legend(fontsize=8)
    return fig
