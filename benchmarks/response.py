"""One full 13-DOF seat-rms evaluation: per-frequency solve loop vs the modal method.

0.5-20 Hz at 0.01 Hz (1951 frequencies), all six rms values (z, theta, phi;
unweighted and ISO-weighted), the paper's terrain and track model. Prints the
time of each and their ratio, measured in this process.

    python benchmarks/response.py
"""

from __future__ import annotations

import time

import numpy as np

from skidder import analytic
from skidder.analytic import band_rms

SPEED = 5 / 3.6
CHANNELS = analytic.RIDE_CHANNELS


def loop_baseline(p, inputs, rows) -> dict:
    """A straightforward implementation: model, then one dense solve per frequency."""
    m = analytic.model13(p)
    f = inputs.freq_hz
    psd = np.empty((f.size, len(rows)))
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        H = np.linalg.solve(m.K - w * w * m.M + 1j * w * m.C, m.KF + 1j * w * m.CF)
        Y = rows @ H @ inputs.L[i]
        psd[i] = w**4 * np.sum(np.abs(Y) ** 2, axis=-1)
    return _six(f, psd)


def project(p, inputs) -> dict:
    """The project's method: model, modal form, vectorised sweep (analytic.ride_rms)."""
    return analytic.ride_rms(analytic.model13(p), inputs)


def _six(f, psd) -> dict:
    out = {"unweighted": {}, "weighted": {}}
    for j, (ch, (_, w)) in enumerate(CHANNELS.items()):
        out["unweighted"][ch] = band_rms(f, psd[:, j])
        out["weighted"][ch] = band_rms(f, psd[:, j], weighting=w)
    return out


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def main() -> None:
    p = analytic.load_params("table3")
    f = np.arange(0.5, 20.0 + 0.005, 0.01)
    inputs = analytic.wheel_input(f, analytic.terrain("forestry"), SPEED,
                                  wheelbase_m=p.WB, half_track_m=p.T, seed=0)
    m = analytic.model13(p)
    rows = np.array([m.output_row(r) for r, _ in CHANNELS.values()])
    t_loop, r_loop = best_of(lambda: loop_baseline(p, inputs, rows), 3)
    t_proj, r_proj = best_of(lambda: project(p, inputs), 30)
    worst = max(abs(r_proj[k][c] / r_loop[k][c] - 1) for k in r_loop for c in r_loop[k])
    print(f"frequencies: {f.size} (0.5-20 Hz, 0.01 Hz)")
    print(f"per-frequency solve loop : {t_loop * 1e3:8.2f} ms per evaluation")
    print(f"modal method (project)   : {t_proj * 1e3:8.2f} ms per evaluation")
    print(f"speed-up                 : {t_loop / t_proj:8.1f} x")
    print(f"largest relative difference of the six rms values: {worst:.1e}")


if __name__ == "__main__":
    main()
