"""A campaign's answers as figures (PNG and SVG) and a summary JSON.

Takes the summary `skidder.bridge.campaign.campaign_report` returns (plain numbers),
so display needs nothing of the engine or the campaign runner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skidder import viz
from skidder.bridge.io import to_json, write_atomic

from ._figures import save_figure

__all__ = ["write_campaign_report"]

LABELS = {"z": "floor z under the seat", "theta": "pitch θ", "phi": "roll φ"}
SOURCES = {"analytic": ("tab:gray", "analytic (same heightfields)"),
           "bonded": ("tab:blue", "engine, bonded tires"),
           "contact": ("tab:orange", "engine, one-sided contact")}


def _both(fig, out: Path, stem: str) -> list[Path]:
    png = viz.figure_bytes(fig, "png")
    return [write_atomic(out / f"{stem}.png", png), save_figure(fig, out / f"{stem}.svg")]


def _validity_figures(m: dict, out: Path, stem: str) -> list[Path]:
    panels = {f"{LABELS[ch]}: |contact/linear − 1|": v for ch, v in m["channels"].items()}
    panels["lift-off (worst tire)"] = m["liftoff"]
    if m.get("end_stops"):
        panels["seat beyond a stop (linear)"] = m["end_stops"]["linear_fraction"]
    labels = [f"{t}\nα={a:.2g}" for t, a in zip(m["terrains"], m["alpha"])]
    fig = viz.plot_validity_map(np.asarray(m["speeds_kmh"]), "speed (km/h)", labels, panels,
                                level=m["threshold"],
                                title=f"Where the linear model holds: {m['vehicle']} "
                                f"{m['params_set']}, band rms 0.5–20 Hz, mean over seeds "
                                f"[95 % interval]; red: {m['threshold']:.0%} contour")
    return _both(fig, out, stem)


def _design_figure(entries: list[dict], out: Path) -> list[Path]:
    kinds = ("weighted", "unweighted")
    from matplotlib.figure import Figure   # loaded at the first figure, as in viz

    fig = Figure(figsize=(4.0 * len(kinds), 1.2 + 1.1 * len(entries) * 3), layout="constrained")
    axes = fig.subplots(1, len(kinds), squeeze=False)[0]
    for ax, kind in zip(axes, kinds):
        ticks, names = [], []
        y = 0
        for e in entries:
            for ch in e["change"][kind]:
                for k, (src, (color, label)) in enumerate(SOURCES.items()):
                    c = e["change"][kind][ch][src]
                    if not np.isfinite(c["mean"]):
                        continue
                    yy = y + (k - 1) * 0.25
                    # one seed has no interval: the point alone
                    err = ([[c["mean"] - c["lo"]], [c["hi"] - c["mean"]]]
                           if np.isfinite(c["lo"]) and np.isfinite(c["hi"]) else None)
                    ax.errorbar([c["mean"]], [yy], xerr=err, fmt="o", color=color, capsize=3,
                                label=label if y == 0 else None)
                ticks.append(y)
                names.append(f"{e['design']} {ch}\n{e['terrain']} {e['speed_kmh']:g} km/h")
                y += 1
        ax.axvline(0.0, color="black", lw=0.8)
        ax.set_yticks(ticks, names, fontsize="x-small")
        ax.xaxis.set_major_formatter(lambda v, _: f"{v:+.0%}")
        ax.set_xlabel(f"change design/nominal − 1, {kind} rms (paired over seeds, 95 % CI)")
        ax.grid(True, axis="x", alpha=0.3)
        ax.invert_yaxis()
    axes[0].legend(loc="best", fontsize="x-small")
    return _both(fig, out, "design_changes")


def _table4_figure(entries: list[dict], out: Path) -> list[Path]:
    chans = list(entries[0]["rms"]["weighted"])
    from matplotlib.figure import Figure   # loaded at the first figure, as in viz

    fig = Figure(figsize=(3.6 * len(chans), 3.4), layout="constrained")
    axes = fig.subplots(1, len(chans), squeeze=False)[0]
    for ax, ch in zip(axes, chans):
        data = [e["rms"]["weighted"][ch]["values"] for e in entries]
        ax.boxplot(data, whis=(2.5, 97.5), showfliers=False)
        ax.set_xticks(range(1, len(entries) + 1),
                      [f"{e['design']}\n{e['terrain']}\n{e['speed_kmh']:g} km/h" for e in entries],
                      fontsize="x-small")
        ax.set_title(f"{LABELS[ch]}, weighted rms", fontsize="medium")
        ax.set_ylabel("m/s²" if ch == "z" else "rad/s²")
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"Analytic ride rms over {entries[0]['draws']} Eq. 10 cross-slope draws "
                 "(box: quartiles, whiskers 2.5–97.5 %)")
    return _both(fig, out, "table4_spread")


def write_campaign_report(summary: dict, out_dir: str | Path) -> list[Path]:
    """Write ``summary.json`` and the figures of a campaign report into ``out_dir``:
    ``validity_map[-k].png/svg`` (one per vehicle, parameter set and tire modes),
    ``design_changes.png/svg`` (when the campaign has designs), ``table4_spread.png/svg``.
    Returns the paths written. ``summary.json`` is strict JSON: a NaN of the summary (a
    bound from one seed, a mean of no runs) is null there."""
    out = Path(out_dir)
    paths = []
    maps = summary.get("validity_map", [])
    for k, m in enumerate(maps):
        paths += _validity_figures(m, out, "validity_map" if len(maps) == 1 else f"validity_map-{k}")
    if summary.get("designs"):
        paths += _design_figure(summary["designs"], out)
    if summary.get("table4_spread"):
        paths += _table4_figure(summary["table4_spread"], out)
    slim = {**summary, "table4_spread": [{**e, "rms": {kind: {ch: {k: v for k, v in d.items()
                                                                   if k != "values"}
                                                              for ch, d in r.items()}
                                                       for kind, r in e["rms"].items()}}
                                         for e in summary.get("table4_spread", [])],
            "figures": [p.name for p in paths]}
    paths.append(write_atomic(out / "summary.json", to_json(slim) + "\n"))
    return paths
