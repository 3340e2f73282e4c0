"""Figures of the seat: the four-way comparison of axle suspension and seat (issue 28)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._figures import _figure
from ._util import VizError, as_array

__all__ = ["plot_grouped_bars"]


def plot_grouped_bars(groups: Sequence[str], series: Sequence[str], panels: dict, *,
                      errors: dict | None = None, title: str | None = None, log=()):
    """Grouped bars, one panel per quantity: e.g. A(8) and end-stop impacts per hour for
    four vehicle/seat cases (``series``) on each terrain and speed (``groups``).

    Parameters
    ----------
    groups : n_g labels along x
    series : n_s labels, one bar of each per group (the legend)
    panels : {axis label with unit: (n_g, n_s) array}
    errors : optional {axis label: (2, n_g, n_s) array of interval (lo, hi)}; NaN = none
    log : panel labels drawn on a log axis
    title : figure title

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not panels:
        raise VizError("panels: expected at least one panel")
    ng, ns = len(groups), len(series)
    fig = _figure(figsize=(1.5 + 0.9 * ng * max(ns, 2) / 2, 1.2 + 2.6 * len(panels)),
                  layout="constrained")
    axes = fig.subplots(len(panels), 1, squeeze=False)[:, 0]
    width = 0.8 / ns
    x = np.arange(ng)
    for ax, (label, values) in zip(axes, panels.items()):
        v = as_array(f"panels[{label!r}]", values, shape=(ng, ns))
        for j, name in enumerate(series):
            kw = {}
            if errors and label in errors:
                e = as_array(f"errors[{label!r}]", errors[label], shape=(2, ng, ns))
                kw["yerr"] = np.abs(np.stack([v[:, j] - e[0, :, j], e[1, :, j] - v[:, j]]))
                kw["capsize"] = 2
            ax.bar(x + (j - (ns - 1) / 2) * width, v[:, j], width, label=name, **kw)
        ax.set_ylabel(label)
        ax.set_xticks(x, groups)
        if label in log:
            ax.set_yscale("log")
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize="small", ncols=min(ns, 4))
    if title:
        fig.suptitle(title)
    return fig
