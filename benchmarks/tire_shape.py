"""Point contact against the disc tire on random terrain: spectra above 3 Hz.

    python benchmarks/tire_shape.py [--terrain forestry] [--duration-s 120]

For each tire shape one scenario (both tire modes) at 5 km/h; prints the band rms of the
wheel-path input (front right wheel, bonded run: the profile the ground point follows)
and of the seat z, pitch and roll accelerations in 0.5-3 Hz and 3-20 Hz, and the
disc / point ratios (docs/obstacles.md, 'Tires with a size').
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy import signal

from skidder.bridge.compare import engine_channels
from skidder.bridge.scenario import Scenario
from skidder.bridge.studies import run_twin

BANDS = ((0.5, 3.0), (3.0, 20.0))


def band_rms(x, fs, band, *, velocity=False):
    f, P = signal.welch(x, fs=fs, nperseg=int(8 * fs), noverlap=int(6 * fs), axis=0)
    if velocity:
        P = P * (2 * np.pi * f) ** 2 if P.ndim == 1 else P * ((2 * np.pi * f) ** 2)[:, None]
    sel = (f >= band[0]) & (f < band[1])
    return np.sqrt(np.sum(P[sel], axis=0) * (f[1] - f[0]))


def measure(terrain="forestry", duration_s=120.0, speed_kmh=5.0, vehicle="13dof"):
    out = {}
    for shape in ("point", "disc"):
        s = Scenario.create(vehicle=vehicle, terrain=terrain, speed_mps=speed_kmh / 3.6,
                            duration_s=duration_s, tire_shape=shape, seed=3)
        run = run_twin(s, progress=False)
        row = {}
        for mode, r in run.results.items():
            w = r.window
            fs = 1 / r.dt_s
            y = engine_channels(r, run.model)[w]
            for b in BANDS:
                row[(mode, "input_velocity", b)] = float(band_rms(r.wheel_path_m[w, 0], fs, b,
                                                                  velocity=True))
                for j, ch in enumerate(("z", "theta", "phi")):
                    row[(mode, ch, b)] = float(band_rms(y[:, j], fs, b))
        out[shape] = row
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="forestry")
    ap.add_argument("--duration-s", type=float, default=120.0)
    ap.add_argument("--vehicle", default="13dof")
    a = ap.parse_args()
    res = measure(a.terrain, a.duration_s, vehicle=a.vehicle)
    print(f"| {a.vehicle} {a.terrain} 5 km/h | band Hz | point | disc | disc / point |")
    print("|---|---|---|---|---|")
    for key in res["point"]:
        mode, ch, b = key
        p, d = res["point"][key], res["disc"][key]
        print(f"| {mode} {ch} | {b[0]}-{b[1]} | {p:.4g} | {d:.4g} | {d / p:.3f} |")


if __name__ == "__main__":
    main()
