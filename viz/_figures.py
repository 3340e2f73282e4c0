"""Figures of the paper's kind from plain arrays (matplotlib, Agg; PNG and SVG).

Every function returns a `matplotlib.figure.Figure` (created without pyplot, so
no global state and no GUI backend); `figure_bytes` renders it as PNG or SVG.
viz writes no files: skidder.bridge.display does, atomically. PSDs are one-sided
per Hz, terrain PSDs per cycles/m, as everywhere in skidder.
"""

from __future__ import annotations

import io
import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np

from ._util import VizError, as_array

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "plot_passage",
    "figure_format",
    "figure_bytes",
    "figure_bytes_formats",
    "plot_psd_comparison",
    "plot_spectra",
    "plot_terrain_psds",
    "plot_modes",
    "plot_pareto",
    "plot_identification",
    "plot_validity_map",
]

_FORMATS = {".png": "png", ".svg": "svg"}


def _figure(**kwargs) -> Figure:
    """A new matplotlib Figure. matplotlib loads here, at the first figure, not with viz
    (~0.4 s of CPU): a rollout imports viz before its engine starts and draws after it
    (`load_libraries` loads it ahead on a spare core)."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)
_BAND_LABEL = "95 % confidence band"


def figure_format(path) -> str:
    """The image format a file name asks for: "png" or "svg" (VizError otherwise)."""
    fmt = _FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise VizError(f"path: expected a .png or .svg file name, got {str(path)!r}")
    return fmt


def figure_bytes(fig: Figure, fmt: str, *, dpi: float = 150) -> bytes:
    """``fig`` rendered as PNG or SVG bytes (viz writes no files: the caller does)."""
    if fmt not in _FORMATS.values():
        raise VizError(f"fmt: expected 'png' or 'svg', got {fmt!r}")
    # SVG: keep text as text and drop the creation date, so files diff cleanly.
    meta = {"Date": None} if fmt == "svg" else None
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, metadata=meta)
    return buf.getvalue()


def figure_bytes_formats(fig: Figure, formats: Sequence[str], *, dpi: float = 150) -> dict:
    """``fig`` rendered in each of ``formats`` ("png", "svg"), laid out once: {format: bytes}.

    A figure with a layout engine (the constrained layout of every figure here) is laid
    out anew by each ``savefig``, and each one draws it twice (once to lay it out, once
    to render). Here the first format is rendered as `figure_bytes` renders it, and the
    others reuse its layout (no engine meanwhile, then the figure's own again): for PNG
    and SVG three draws and one layout instead of four and two. The first format's bytes
    are those of `figure_bytes`; the others differ from theirs only by where the layout
    put the axes at the first format's dpi (a fraction of a point).
    """
    formats = list(formats)
    if not formats:
        raise VizError("formats: expected at least one of 'png', 'svg', got none")
    out = {formats[0]: figure_bytes(fig, formats[0], dpi=dpi)}
    engine = fig.get_layout_engine()
    # no engine at all (not "none", whose placeholder savefig still draws twice for)
    import matplotlib

    with matplotlib.rc_context({"figure.autolayout": False,
                                "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)
    try:
        for fmt in formats[1:]:
            out[fmt] = figure_bytes(fig, fmt, dpi=dpi)
    finally:
        fig.set_layout_engine(engine)
    return out


def _psd_unit(unit: str) -> str:
    return f"({unit})²/Hz" if unit else "1/Hz"


def _by_channel(name: str, value, n_freq: int, channels) -> dict:
    """``value`` as {channel: (n_freq,) array}.

    Accepts a mapping channel -> (n_freq,), a (n_freq,) array (one channel,
    ``channels`` a name or None) or a (n_freq, n_channel) array with ``channels``
    a sequence of names.
    """
    if isinstance(value, Mapping):
        out = {str(k): as_array(f"{name}[{k!r}]", v, shape=(n_freq,), finite=False) for k, v in value.items()}
        if not out:
            raise VizError(f"{name}: expected at least one channel, got an empty mapping")
        return out
    arr = as_array(name, value, finite=False)
    if arr.ndim == 1:
        if arr.shape != (n_freq,):
            raise VizError(f"{name}: expected shape ({n_freq},) like freq_hz, got {arr.shape}")
        if channels is not None and not isinstance(channels, str):
            raise VizError(f"channel: expected one name for a 1-D {name}, got {channels!r}")
        return {channels or "": arr}
    if arr.ndim == 2:
        if arr.shape[0] != n_freq:
            raise VizError(f"{name}: expected shape ({n_freq}, n_channel), got {arr.shape}")
        if isinstance(channels, str) or channels is None or len(channels) != arr.shape[1]:
            raise VizError(f"channel: expected {arr.shape[1]} names for {name} of shape {arr.shape}, got {channels!r}")
        return {str(c): arr[:, i] for i, c in enumerate(channels)}
    raise VizError(f"{name}: expected a 1-D or 2-D array or a mapping channel -> array, got shape {arr.shape}")


def _unit_for(unit, channel: str) -> str:
    if isinstance(unit, Mapping):
        if channel not in unit:
            raise VizError(f"unit: no unit for channel {channel!r}; got units for {sorted(unit)}")
        return str(unit[channel])
    return str(unit)


def _freq(freq_hz) -> np.ndarray:
    f = as_array("freq_hz", freq_hz, ndim=1)
    if f.size < 2:
        raise VizError(f"freq_hz: expected at least 2 frequencies (Hz), got {f.size}")
    return f


def _log_limits(ax, f):
    pos = f[f > 0]
    if pos.size:
        ax.set_xlim(pos.min(), pos.max())


def _hz_ticks(ax, f):
    """A log frequency axis over ``f``'s positive range, labelled in plain numbers on a
    1-2-5 sequence (0.5, 1, 2, 5, 10, 20 Hz), minor ticks unlabelled. Over the two decades
    of a ride band the log formatter labels its minor ticks too, each a mathtext
    "2×10⁰": harder to read, and most of a figure's layout time (docs/viewer.md)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    _log_limits(ax, f)
    lo, hi = ax.get_xlim()
    decades = range(math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1)
    ticks = [m * 10.0 ** d for d in decades for m in (1, 2, 5) if lo <= m * 10.0 ** d <= hi]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _pos: f"{x:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def _psd_ticks(ax):
    """A PSD axis spanning several decades: ticks and grid at the decades only (the log
    locator's eight minor ticks a decade are clutter there, and each tick is three
    artists to lay out and draw)."""
    from matplotlib.ticker import LogLocator, NullLocator

    lo, hi = ax.get_ylim()
    if lo > 0 and math.log10(hi / lo) > 3:
        ax.yaxis.set_major_locator(LogLocator(base=10.0, numticks=12))
        ax.yaxis.set_minor_locator(NullLocator())


def plot_psd_comparison(freq_hz, psd_analytic, psd_engine, band_lo, band_hi, *, channel=None,
                        unit="m/s²", psd_contact=None, title: str | None = None,
                        labels: Mapping | None = None) -> Figure:
    """Engine against analytic acceleration PSD with the confidence band (cf. the paper's Fig. 9).

    Parameters
    ----------
    freq_hz : (n_freq,) array, Hz
    psd_analytic, psd_engine, band_lo, band_hi : (n_freq,) or (n_freq, n_channel) array, or mapping
        One-sided PSDs per Hz ((m/s²)²/Hz, (rad/s²)²/Hz): the analytic PSD (as a
        Welch estimate sees it), the engine's Welch estimate, and the band the
        estimate should lie in. A mapping channel -> (n_freq,) gives one panel
        per channel (keys of ``psd_analytic`` in order).
    channel : str or sequence of str
        Channel name(s) for array input; ignored for mappings.
    unit : str or mapping channel -> str
        Unit of the acceleration, e.g. ``"m/s²"`` or ``"rad/s²"``; the PSD axis
        reads ``(unit)²/Hz``.
    psd_contact : like psd_engine, optional
        A second engine estimate, e.g. with one-sided contact.
    title : str, optional
    labels : mapping, optional
        Legend labels for ``"analytic"``, ``"engine"``, ``"contact"``, ``"band"``.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per channel, log-log.
    """
    f = _freq(freq_hz)
    a = _by_channel("psd_analytic", psd_analytic, f.size, channel)
    names = list(a)

    def match(name, value):
        # Arrays take the channel names of psd_analytic; mappings carry their own.
        d = _by_channel(name, value, f.size, names if len(names) > 1 else names[0])
        if set(d) != set(names):
            raise VizError(f"{name}: expected channels {names}, got {list(d)}")
        return d

    e, lo, hi = match("psd_engine", psd_engine), match("band_lo", band_lo), match("band_hi", band_hi)
    c = None if psd_contact is None else match("psd_contact", psd_contact)
    lab = {"analytic": "analytic (linear model)", "engine": "engine (MuJoCo)",
           "contact": "engine, one-sided contact", "band": _BAND_LABEL}
    if labels:
        unknown = set(labels) - set(lab)
        if unknown:
            raise VizError(f"labels: unknown keys {sorted(unknown)}; expected some of {sorted(lab)}")
        lab.update(labels)

    fig = _figure(figsize=(7.0, 0.6 + 2.6 * len(names)), layout="constrained")
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, names):
        ax.fill_between(f, lo[name], hi[name], color="tab:blue", alpha=0.2, linewidth=0, label=lab["band"])
        ax.plot(f, a[name], color="tab:blue", lw=1.5, label=lab["analytic"])
        ax.plot(f, e[name], color="tab:orange", lw=1.0, label=lab["engine"])
        if c is not None:
            ax.plot(f, c[name], color="tab:red", lw=1.0, ls="--", label=lab["contact"])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel(f"PSD {name} ({_psd_unit(_unit_for(unit, name))})" if name
                      else f"PSD ({_psd_unit(_unit_for(unit, name))})")
        ax.grid(True, which="both", alpha=0.3)
        _hz_ticks(ax, f)
        _psd_ticks(ax)
    axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("frequency (Hz)")
    if title:
        fig.suptitle(title)
    return fig


def plot_spectra(freq_hz, spectra: Mapping, *, channels=None, unit="m/s²", title: str | None = None,
                 xscale: str = "log", yscale: str = "log") -> Figure:
    """Several spectra per channel, e.g. suspended vs unsuspended (cf. the paper's Fig. 8).

    Parameters
    ----------
    freq_hz : (n_freq,) array, Hz
    spectra : mapping label -> PSD
        Each PSD one-sided per Hz: a (n_freq,) array, a (n_freq, n_channel)
        array (then ``channels`` names the columns) or a mapping channel ->
        (n_freq,). All labels must have the same channels.
    channels : str or sequence of str, optional
    unit : str or mapping channel -> str
        Unit of the quantity, e.g. ``"m/s²"``; the axis reads ``(unit)²/Hz``.
    xscale, yscale : {"log", "linear"}

    Returns
    -------
    matplotlib.figure.Figure
        One panel per channel.
    """
    f = _freq(freq_hz)
    if not isinstance(spectra, Mapping) or not spectra:
        raise VizError(f"spectra: expected a non-empty mapping label -> PSD, got {type(spectra).__name__}")
    for nm, sc in (("xscale", xscale), ("yscale", yscale)):
        if sc not in ("log", "linear"):
            raise VizError(f"{nm}: expected 'log' or 'linear', got {sc!r}")
    data = {str(k): _by_channel(f"spectra[{k!r}]", v, f.size, channels) for k, v in spectra.items()}
    names = list(next(iter(data.values())))
    for k, d in data.items():
        if list(d) != names:
            raise VizError(f"spectra[{k!r}]: expected channels {names}, got {list(d)}")
    ncol = 1 if len(names) < 4 else 2
    nrow = math.ceil(len(names) / ncol)
    fig = _figure(figsize=(6.5 * ncol, 0.6 + 2.5 * nrow), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, name in zip(axes, names):
        for label, d in data.items():
            ax.plot(f, d[name], lw=1.2, label=label)
        ax.set_xscale(xscale)
        ax.set_yscale(yscale)
        unit_s = _psd_unit(_unit_for(unit, name))
        ax.set_ylabel(f"PSD {name} ({unit_s})" if name else f"PSD ({unit_s})")
        ax.set_xlabel("frequency (Hz)")
        ax.grid(True, which="both", alpha=0.3)
        if xscale == "log":
            _log_limits(ax, f)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    axes[0].legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def _terrain_axes(fig: Figure, ax, title) -> Figure:
    """Log-log axes of a spatial terrain PSD, labelled (Figs. 6 and 7)."""
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("spatial frequency n (cycles/m)")
    ax.set_ylabel("terrain PSD G(n) (m³)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def plot_terrain_psds(n_cpm, curves: Mapping, *, title: str | None = None) -> Figure:
    """Terrain spatial PSDs, log-log (cf. the paper's Fig. 7).

    Parameters
    ----------
    n_cpm : (n,) array
        Spatial frequency, cycles/m.
    curves : mapping label -> G
        ``G`` a (n,) array in m³ (per cycles/m, one-sided) on ``n_cpm``, or a
        pair ``(n_i, G_i)`` on its own frequencies.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = as_array("n_cpm", n_cpm, ndim=1)
    if not isinstance(curves, Mapping) or not curves:
        raise VizError(f"curves: expected a non-empty mapping label -> G (m³), got {type(curves).__name__}")
    fig = _figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.subplots()
    for label, g in curves.items():
        if isinstance(g, tuple) and len(g) == 2:
            ni = as_array(f"curves[{label!r}][0]", g[0], ndim=1)
            gi = as_array(f"curves[{label!r}][1]", g[1], shape=(ni.size,), finite=False)
        else:
            ni, gi = n, as_array(f"curves[{label!r}]", g, shape=(n.size,), finite=False)
        ax.plot(ni, gi, lw=1.5, label=str(label))
    return _terrain_axes(fig, ax, title)


def plot_modes(freq_hz, damping_ratio, shapes, coord_names: Sequence[str], *, ncols: int = 3,
               title: str | None = None) -> Figure:
    """Mode shapes: one panel per mode, a bar per coordinate.

    Parameters
    ----------
    freq_hz : (n_modes,) array
        Natural (damped or undamped, as the caller states) frequencies, Hz.
    damping_ratio : (n_modes,) array
        Damping ratios ζ, dimensionless.
    shapes : (n_modes, n_coords) array, real
        Mode shape per row in the generalised coordinates (m and rad mixed, as
        in ``q``); each row is drawn scaled to its largest |component|. Pass
        real, phase-aligned shapes (e.g. the real part after rotating the
        largest component to the real axis).
    coord_names : sequence of str, length n_coords
    ncols : int
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if np.iscomplexobj(np.asarray(shapes)):
        raise VizError("shapes: expected real (phase-aligned) mode shapes, got a complex array")
    s = as_array("shapes", shapes, ndim=2)
    fr = as_array("freq_hz", freq_hz, shape=(s.shape[0],))
    zeta = as_array("damping_ratio", damping_ratio, shape=(s.shape[0],))
    names = [str(c) for c in coord_names]
    if len(names) != s.shape[1]:
        raise VizError(f"coord_names: expected {s.shape[1]} names (columns of shapes), got {len(names)}")
    if not isinstance(ncols, int) or ncols < 1:
        raise VizError(f"ncols: expected a positive integer, got {ncols!r}")
    n_modes = s.shape[0]
    ncol = min(ncols, n_modes)
    nrow = math.ceil(n_modes / ncol)
    fig = _figure(figsize=(0.45 * len(names) * ncol + 1.0, 2.6 * nrow + 0.4), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    xs = np.arange(len(names))
    for i in range(n_modes):
        ax = axes[i]
        row = s[i]
        peak = np.max(np.abs(row))
        row = row / peak if peak > 0 else row
        colors = np.where(row >= 0, "tab:blue", "tab:red")
        ax.bar(xs, row, color=colors)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylim(-1.1, 1.1)
        ax.set_xticks(xs, names, rotation=90, fontsize="small")
        ax.set_title(f"mode {i + 1}: {fr[i]:.3g} Hz, ζ = {zeta[i]:.3g}", fontsize="medium")
        if i % ncol == 0:
            ax.set_ylabel("scaled amplitude (−)")
    for ax in axes[n_modes:]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    return fig


def plot_pareto(objectives, names: Sequence[str], *, highlight=None, pairs=None, title: str | None = None,
                reference=None, reference_label: str = "nominal", highlight_label: str = "selected") -> Figure:
    """Pairwise scatter of Pareto-optimal objective values (cf. the paper's Fig. 10).

    Parameters
    ----------
    objectives : (n_points, n_obj) array
        One row per solution, e.g. weighted rms accelerations.
    names : sequence of str, length n_obj
        Axis labels with units, e.g. ``"a_wz (m/s²)"``.
    highlight : int or sequence of int, optional
        Rows to mark (e.g. the chosen compromise).
    pairs : sequence of (i, j), optional
        Objective index pairs (x, y) to plot; default all ``i < j``.
    reference : (n_obj,) array, optional
        A point off the front to mark (e.g. the nominal design), labelled
        ``reference_label``; ``highlight_label`` names the highlighted rows.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per pair.
    """
    obj = as_array("objectives", objectives, ndim=2)
    if obj.shape[1] < 2:
        raise VizError(f"objectives: expected at least 2 columns (objectives), got shape {obj.shape}")
    labels = [str(n) for n in names]
    if len(labels) != obj.shape[1]:
        raise VizError(f"names: expected {obj.shape[1]} names (columns of objectives), got {len(labels)}")
    pairs = list(itertools.combinations(range(obj.shape[1]), 2)) if pairs is None else [tuple(p) for p in pairs]
    for p in pairs:
        if len(p) != 2 or not all(isinstance(i, (int, np.integer)) and 0 <= i < obj.shape[1] for i in p):
            raise VizError(f"pairs: expected index pairs within 0..{obj.shape[1] - 1}, got {p!r}")
    hi = [] if highlight is None else np.atleast_1d(np.asarray(highlight)).tolist()
    for h in hi:
        if not isinstance(h, int) or not -obj.shape[0] <= h < obj.shape[0]:
            raise VizError(f"highlight: expected row indices within 0..{obj.shape[0] - 1}, got {highlight!r}")
    ref = None if reference is None else as_array("reference", reference, shape=(obj.shape[1],))
    fig = _figure(figsize=(4.0 * len(pairs), 3.8), layout="constrained")
    axes = fig.subplots(1, len(pairs), squeeze=False)[0]
    for k, (ax, (i, j)) in enumerate(zip(axes, pairs)):
        ax.scatter(obj[:, i], obj[:, j], s=14, color="tab:blue", alpha=0.7, label="Pareto solutions")
        if hi:
            ax.scatter(obj[hi, i], obj[hi, j], s=90, marker="*", color="tab:red", zorder=3,
                       label=highlight_label)
        if ref is not None:
            ax.scatter(ref[i], ref[j], s=60, marker="x", color="black", zorder=3, label=reference_label)
        ax.set_xlabel(labels[i])
        ax.set_ylabel(labels[j])
        ax.set_title(f"({chr(ord('a') + k)}) {labels[j].split(' (')[0]} vs {labels[i].split(' (')[0]}",
                     fontsize="medium")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def plot_identification(n_cpm, G_points, alpha: float, beta: float, r2: float, *, title: str | None = None) -> Figure:
    """Identified terrain PSD points and the fitted ``G = α n^-β`` (cf. the paper's Fig. 6).

    Parameters
    ----------
    n_cpm : (n,) array
        Spatial frequencies of the identified points, cycles/m.
    G_points : (n,) array
        Identified spatial PSD, m³ (one-sided, per cycles/m).
    alpha : float
        Fitted roughness coefficient α: G at n = 1 cycle/m, m³.
    beta : float
        Fitted waviness exponent β, dimensionless.
    r2 : float
        Coefficient of determination of the fit (of log G on log n).

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = as_array("n_cpm", n_cpm, ndim=1)
    g = as_array("G_points", G_points, shape=(n.size,))
    if np.any(n <= 0):
        raise VizError(f"n_cpm: expected spatial frequencies > 0 (cycles/m), got min {n.min():g}")
    for nm, v in (("alpha", alpha), ("beta", beta), ("r2", r2)):
        if not math.isfinite(float(v)):
            raise VizError(f"{nm}: expected a finite number, got {v!r}")
    fig = _figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.scatter(n, g, s=14, color="tab:blue", alpha=0.7, label="identified points")
    nn = np.geomspace(n.min(), n.max(), 200)
    ax.plot(nn, alpha * nn ** (-beta), color="tab:red", lw=1.8,
            label=f"fit G(n) = α n$^{{-β}}$: α = {alpha:.3g} m³, β = {beta:.3g}, r² = {r2:.4g}")
    return _terrain_axes(fig, ax, title)


def plot_validity_map(x, x_label: str, y_labels: Sequence[str], panels: Mapping, *,
                      level: float | None = None, y_label: str = "terrain",
                      title: str | None = None) -> Figure:
    """Cells of a grid coloured by a value, with its interval written in each cell and
    the contour where the value passes ``level`` (e.g. a model's relative error).

    Parameters
    ----------
    x : (n_x,) array, the column coordinates (e.g. speed, km/h), increasing
    x_label : axis label with unit
    y_labels : n_y row labels, ordered (e.g. terrains by roughness)
    panels : {title: {"mean": (n_y, n_x), "lo": (n_y, n_x), "hi": (n_y, n_x)}}; NaN = no data;
        "lo"/"hi" optional; values shown as percentages
    level : contour level (drawn where the grid has at least 2 x 2 cells)

    Returns
    -------
    matplotlib.figure.Figure
        One panel per entry of ``panels``.
    """
    xs = as_array("x", x, ndim=1)
    ny = len(y_labels)
    if not panels:
        raise VizError("panels: expected at least one panel")
    fig = _figure(figsize=(1.2 + 3.2 * len(panels) + 0.35 * xs.size, 1.6 + 0.45 * ny + 1.2),
                 layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (name, p) in zip(axes, panels.items()):
        m = as_array(f"panels[{name!r}]['mean']", p["mean"], shape=(ny, xs.size))
        lo, hi = p.get("lo"), p.get("hi")
        vmax = max(float(np.nanmax(m)) if np.isfinite(m).any() else 0.0,
                   2 * (level or 0.0), 1e-6)
        im = ax.imshow(m, origin="lower", aspect="auto", cmap="viridis", vmin=0.0, vmax=vmax,
                       extent=(-0.5, xs.size - 0.5, -0.5, ny - 0.5))
        fig.colorbar(im, ax=ax, shrink=0.8, format=lambda v, _: f"{v:.0%}")
        for i in range(ny):
            for j in range(xs.size):
                if not np.isfinite(m[i, j]):
                    continue
                txt = f"{m[i, j]:.0%}"
                if lo is not None and hi is not None and np.isfinite(lo[i][j]) and hi[i][j] > lo[i][j]:
                    txt += f"\n[{lo[i][j]:.0%}, {hi[i][j]:.0%}]"
                ax.text(j, i, txt, ha="center", va="center", fontsize="x-small",
                        color="white" if m[i, j] < 0.6 * vmax else "black")
        if level is not None and ny >= 2 and xs.size >= 2 and np.isfinite(m).all():
            cs = ax.contour(np.arange(xs.size), np.arange(ny), m, levels=[level], colors="red",
                            linewidths=1.5)
            ax.clabel(cs, fmt=lambda v: f"{v:.0%}", fontsize="x-small")
        ax.set_xticks(range(xs.size), [f"{v:g}" for v in xs])
        ax.set_yticks(range(ny), [str(s) for s in y_labels])
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        ax.set_title(str(name), fontsize="medium")
    if title:
        fig.suptitle(title)
    return fig


def plot_passage(time_s, series: Mapping, *, channels: Sequence[str] = ("z", "theta", "phi"),
                 units: Mapping | None = None, airborne: Sequence | None = None,
                 metrics: Mapping | None = None, title: str | None = None) -> Figure:
    """An obstacle passage measured several ways, one panel per channel, the sources side by side.

    Parameters
    ----------
    time_s : (n,) array, s
    series : mapping source -> (n, n_channel) array, e.g. {"contact": ..., "bonded": ...,
        "linear": ...}: accelerations in ``units`` (seat z m/s², pitch and roll rad/s²)
    channels : names of the columns
    units : mapping channel -> unit text (default m/s² for z, rad/s² otherwise)
    airborne : optional (n_wheel,) sequence of [t0, t1] intervals per wheel; drawn as bars
        in a last panel (wheels 1-4: front right, front left, rear right, rear left)
    metrics : optional mapping source -> channel -> {"peak", "vdv"}: written in the legend
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = as_array("time_s", time_s, ndim=1)
    if not isinstance(series, Mapping) or not series:
        raise VizError("series: expected a non-empty mapping source -> (n, n_channel) array")
    data = {}
    for k, v in series.items():
        a = np.asarray(v, float)
        if a.ndim != 2 or a.shape != (t.size, len(channels)):
            raise VizError(f"series[{k!r}]: shape {a.shape}; expected ({t.size}, {len(channels)})")
        data[k] = a
    units = dict(units or {})
    n_pan = len(channels) + (1 if airborne is not None else 0)
    fig = _figure(figsize=(9.0, 2.2 * n_pan + 0.6))
    axes = fig.subplots(n_pan, 1, sharex=True, squeeze=False)[:, 0]
    styles = itertools.cycle([("C3", "-", 1.3), ("C0", "--", 1.1), ("k", ":", 1.3), ("C2", "-.", 1.0)])
    for (src, a), (color, ls, lw) in zip(data.items(), styles):
        for j, ch in enumerate(channels):
            lab = src
            if metrics and src in metrics and ch in metrics[src]:
                mm = metrics[src][ch]
                lab = f"{src}: peak {mm['peak']:.3g}, VDV {mm['vdv']:.3g}"
            axes[j].plot(t, a[:, j], color=color, ls=ls, lw=lw, label=lab)
    for j, ch in enumerate(channels):
        u = units.get(ch, "m/s²" if ch == "z" else "rad/s²")
        axes[j].set_ylabel(f"{ch} ({u})")
        axes[j].grid(True, alpha=0.3)
        axes[j].legend(fontsize=7, loc="upper right")
    if airborne is not None:
        ax = axes[-1]
        for i, iv in enumerate(airborne):
            for t0, t1 in iv:
                ax.broken_barh([(t0, t1 - t0)], (i + 0.6, 0.8), color="C3")
        ax.set_yticks(range(1, len(airborne) + 1))
        ax.set_yticklabels([f"wheel {i}" for i in range(1, len(airborne) + 1)], fontsize=7)
        ax.set_ylim(0.4, len(airborne) + 0.6)
        ax.set_ylabel("airborne")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
