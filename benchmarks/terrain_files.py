"""Measured terrain files: reading speed and a long known-answer file.

1. Reading speed: skidder's reader (`read_profile`: the C API loads the file, the stored
   grid is searched for gaps under the tracks, the modifiers applied, both tracks
   evaluated at every cross section) against the libraries' own readers on the same
   file: pycrg's `DataSet.open` + `grid()` (load, default modifiers, the arrays), and
   pyopencrg's `read(apply_mods=True)` + `uv_to_z` along the tracks. Repeats are
   interleaved and medians printed, with ratios in the same process.
2. Known answer: a long two-track file of given alpha, beta (ISO 8608 class B's mean,
   w = 2) and Eq. 10 coherence, synthesised with seeded Gaussian Fourier coefficients,
   written by pycrg, read back and analysed: the fit, class and coherence with intervals.

    python benchmarks/terrain_files.py [--length-m 10000] [--dx-m 0.05] [--repeats 7]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def gaussian_tracks(alpha, beta, length_m, dx_m, seed, gamma):
    rng = np.random.default_rng(seed)
    N = int(round(length_m / dx_m))
    n = np.fft.rfftfreq(N, dx_m)
    G = np.zeros_like(n)
    G[1:] = alpha * n[1:] ** -beta
    amp = np.sqrt(G * (n[1] - n[0]) / 4)
    c_r = (rng.normal(size=n.size) + 1j * rng.normal(size=n.size)) * amp
    c_i = (rng.normal(size=n.size) + 1j * rng.normal(size=n.size)) * amp
    g = gamma(np.maximum(n, 1e-12))
    c_l = g * c_r + np.sqrt(np.maximum(1 - g**2, 0)) * c_i
    return np.column_stack([np.fft.irfft(c * N, n=N) for c in (c_r, c_l)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--length-m", type=float, default=10_000.0)
    ap.add_argument("--dx-m", type=float, default=0.05)
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args(argv)

    import pycrg
    import pyopencrg

    from skidder import analytic
    from skidder.bridge.terrain import read_profile

    T = 1.81
    alpha, beta = 64e-6 * 0.1**2, 2.0                  # class B's geometric mean
    z2 = gaussian_tracks(alpha, beta, a.length_m, a.dx_m, 2027,
                         lambda n: np.sinc(2 * n * T))
    r, l = z2[:, 0], z2[:, 1]
    grid = np.column_stack([r, r, 0.5 * (r + l), l, l])
    v = np.array([-T - 0.3, -T, 0.0, T, T + 0.3])
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "long.crg"
        pycrg.write(str(f), grid, a.dx_m, v, slope=0.01, banking=0.02)
        print(f"file: {a.length_m:g} m at {a.dx_m * 1e3:g} mm, {grid.shape[0]} x {grid.shape[1]} "
              f"KRBI, {f.stat().st_size / 1e6:.1f} MB")

        def skidder_reader():
            return read_profile(f, half_track_m=T)

        def pycrg_reader():
            with pycrg.DataSet.open(f) as ds:
                return ds.grid()

        def pyopencrg_reader():
            road = pyopencrg.read(str(f), apply_mods=True)
            u = road.u
            return [road.uv_to_z(u, np.full(u.shape, s)) for s in (-T, T)]

        readers = {"skidder read_profile (pycrg + tracks)": skidder_reader,
                   "pycrg DataSet.open + grid": pycrg_reader,
                   "pyopencrg read + uv_to_z tracks": pyopencrg_reader}
        times = {k: [] for k in readers}
        for _ in range(a.repeats):                        # interleaved
            for k, fn in readers.items():
                t0 = time.perf_counter()
                fn()
                times[k].append(time.perf_counter() - t0)
        base = statistics.median(times["skidder read_profile (pycrg + tracks)"])
        print("\nreading speed (median of", a.repeats, "interleaved repeats):")
        for k, t in times.items():
            m = statistics.median(t)
            print(f"  {k:<40s} {m * 1e3:8.1f} ms   skidder / this = {base / m:5.2f}")

        prof = skidder_reader()
    t0 = time.perf_counter()
    res = analytic.analyse_profile(prof.z_m, prof.dx_m, tracks=prof.tracks, half_track_m=T)
    t_an = time.perf_counter() - t0
    s = res.spectrum
    print(f"\nknown answer: alpha = {alpha:.4g} m^3, beta = {beta:g}, class B (G_d(n0) = 64e-6 m^3), "
          f"coherence sinc^2(2 n T), T = {T} m; analysis {t_an:.2f} s")
    print(f"  Welch {s.segment_m:.4g} m segments, {s.n_segments} of them, nu = {s.dof:.1f}")
    for t, fit, c in zip(res.tracks, res.fits, res.classes):
        print(f"  {t:5s}: alpha {fit.alpha:.4g} [{fit.alpha_ci[0]:.4g}, {fit.alpha_ci[1]:.4g}] "
              f"beta {fit.beta:.4f} [{fit.beta_ci[0]:.4f}, {fit.beta_ci[1]:.4f}] over "
              f"{fit.band_cpm[0]:.4g}-{fit.band_cpm[1]:.4g} cycles/m ({fit.n_bins} bins); "
              f"G_d(n0) {c.gd_n0 * 1e6:.2f} [{c.gd_n0_ci[0] * 1e6:.2f}, {c.gd_n0_ci[1] * 1e6:.2f}]e-6 "
              f"m^3, class {c.iso_class} ({c.class_ci[0]}-{c.class_ci[1]})")
    c = res.coherence
    print("  coherence: " + ", ".join(f"{k} {100 * c.inside[k]:.0f} % of bins in the 95 % band "
                                      f"(z rms {c.z_rms[k]:.2f})" for k in c.models)
          + f"; closest {c.best}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
