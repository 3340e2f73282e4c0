"""Glue from analytic results to viz figures, and figures to files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skidder import analytic, viz
from skidder.bridge.io import write_atomic

__all__ = ["save_figure", "save_figures", "modes_figure", "response_figures"]


def save_figure(fig, path) -> Path:
    """Write ``fig`` as PNG or SVG (by the suffix of ``path``), atomically; return the path.
    The figure is cleared afterwards (matplotlib keeps its memory otherwise)."""
    data = viz.figure_bytes(fig, viz.figure_format(path))
    fig.clf()
    return write_atomic(path, data)


def save_figures(fig, paths) -> list[Path]:
    """Write ``fig`` once per path, PNG or SVG by each suffix, laid out once
    (`viz.figure_bytes_formats`), each file atomically; the figure is cleared afterwards.
    The first path's file is the one `save_figure` writes."""
    paths = [Path(p) for p in paths]
    data = viz.figure_bytes_formats(fig, [viz.figure_format(p) for p in paths])
    fig.clf()
    return [write_atomic(p, data[viz.figure_format(p)]) for p in paths]

UNITS = {"z": "m/s²", "theta": "rad/s²", "phi": "rad/s²"}


def modes_figure(model: analytic.LinearModel, modes, path) -> str:
    """Mode shapes of every mode, one panel each (PNG or SVG by suffix)."""
    fig = viz.plot_modes(np.array([m.freq_hz for m in modes]),
                         np.array([m.damping_ratio for m in modes]),
                         np.array([m.shape for m in modes]), list(model.coords),
                         title=f"{'13' if model.params.vehicle == '13dof' else '3'}-DOF modes, "
                         f"parameters {model.params.name}")
    return str(save_figure(fig, path))


def response_figures(params, model, inputs: analytic.WheelInput, out_dir) -> list[str]:
    """Suspended vs unsuspended spectra (cf. Fig. 8) and terrain PSDs (cf. Fig. 7)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    f = inputs.freq_hz
    other_name = "table3-unsuspended" if model.params.vehicle == "13dof" else "table3"
    other_p = analytic.load_params(other_name)
    other = analytic.model3(other_p) if model.params.vehicle == "13dof" else analytic.model13(other_p)
    # the per-frequency cross-slope draws make a jagged spectrum; show their expectation too
    mean = inputs
    if inputs.track_model == "paper":
        mean = analytic.wheel_input(f, inputs.terrain, inputs.speed_mps,
                                    wheelbase_m=params.WB, half_track_m=params.T,
                                    track_model="paper-mean")
    cases = [(f"{model.n}-DOF {params.name}", model, mean),
             (f"{other.n}-DOF {other_name}", other, mean)]
    if mean is not inputs:
        cases = [(f"{model.n}-DOF {params.name}, Eq. (10) draws seed {inputs.seed}", model, inputs)] + [
            (label + ", expectation over draws", m, i) for label, m, i in cases]
    spectra = {}
    for label, m, i in cases:
        psd = analytic.ride_psd(m, i)
        spectra[label] = {ch: psd[:, j] for j, ch in enumerate(analytic.RIDE_CHANNELS)}
    sel = (f >= 0.3) & (f <= 30)
    spectra = {k: {c: v[sel] for c, v in d.items()} for k, d in spectra.items()}
    paths = [out / "spectra.png", out / "terrain_psd.png"]
    save_figure(viz.plot_spectra(f[sel], spectra, unit=UNITS,
                                 title=f"Seat z, pitch and roll acceleration PSDs at "
                                 f"{inputs.speed_mps * 3.6:g} km/h"), paths[0])
    n = np.logspace(-2, 1, 200)
    curves = {name: t.spatial(n) for name, t in analytic.TERRAIN_PRESETS.items()}
    curves.update({f"ISO 8608 class {c}": analytic.terrain(f"iso-{c}").spatial(n) for c in "CDE"})
    save_figure(viz.plot_terrain_psds(n, curves, title="Terrain roughness (Table 1, ISO 8608)"),
                paths[1])
    return [str(p) for p in paths]
