"""Design evaluation throughput and the 100 x 100 NSGA-II run (issue 6).

Prints, measured in this one process:
- designs/s of the batched evaluator (`RideBatch`, design grid, whole population
  per call) over random designs in the paper's bounds;
- designs/s of the per-design baseline: `model13` per design, then one dense
  solve per frequency (as `analytic.frf_solve`) on the 0.01 Hz grid, the six rms
  values by `band_rms`; and the same loop on the design grid (like for like);
- their ratios, and the largest relative difference of the results;
- the wall time of a 100 x 100 NSGA-II run (10^4 designs) with the compromise
  and its local refinement.

Timings are the best of a few repeats (the machine is shared; the best is the
least disturbed). Run:

    python benchmarks/optimize.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from skidder import analytic
from skidder.analytic import PAPER_BOUNDS, PAPER_DESIGN_NAMES, RideBatch, design_inputs
from skidder.analytic import band_rms
from skidder.analytic import RIDE_CHANNELS
from skidder.bridge.studies import optimize

SPEED = 5 / 3.6


def loop_baseline(p, names, X, inputs) -> np.ndarray:
    """Per design: assemble, one dense solve per frequency, six band rms values."""
    f = inputs.freq_hz
    w = 2 * np.pi * f
    out = np.empty((len(X), 2, 3))
    for n, x in enumerate(X):
        m = analytic.model13(p.replace(**dict(zip(names, x))))
        rows = np.array([m.output_row(r) for r, _ in RIDE_CHANNELS.values()])
        psd = np.empty((f.size, 3))
        for i, wi in enumerate(w):
            H = np.linalg.solve(m.K - wi * wi * m.M + 1j * wi * m.C, m.KF + 1j * wi * m.CF)
            Y = rows @ H @ inputs.L[i]
            psd[i] = wi**4 * np.sum(Y.real**2 + Y.imag**2, axis=-1)
        for j, (_, wname) in enumerate(RIDE_CHANNELS.values()):
            out[n, 0, j] = band_rms(f, psd[:, j])
            out[n, 1, j] = band_rms(f, psd[:, j], weighting=wname)
    return out


def best_of(fn, repeat):
    best, result = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer designs and repeats")
    args = ap.parse_args(argv)
    n_batch, n_loop, repeat = (500, 4, 2) if args.quick else (2000, 12, 3)

    p = analytic.load_params("table3")
    psd = analytic.terrain("forestry")
    names = PAPER_DESIGN_NAMES
    lo, hi = np.array([PAPER_BOUNDS[n] for n in names]).T
    X = lo + (hi - lo) * np.random.default_rng(0).random((n_batch, len(names)))

    grid_in = design_inputs(p, psd, SPEED)
    fine = np.round(np.arange(0.5, 20.0 + 1e-9, 0.01), 10)
    fine_in = design_inputs(p, psd, SPEED, freq_hz=fine)
    batch = RideBatch(p, names, grid_in)
    batch.rms(X[:50])                                   # warm up (imports, BLAS threads)

    t_b, r_b = best_of(lambda: batch.rms(X), repeat)
    t_l, r_l = best_of(lambda: loop_baseline(p, names, X[:n_loop], fine_in), repeat)
    t_g, r_g = best_of(lambda: loop_baseline(p, names, X[:n_loop], grid_in), repeat)
    rate_b, rate_l, rate_g = n_batch / t_b, n_loop / t_l, n_loop / t_g

    print(f"13-DOF, 0.5-20 Hz, forestry terrain at 5 km/h, paper-mean track model; "
          f"random designs in the paper's bounds of {', '.join(names)}")
    print(f"batched evaluator  ({grid_in.freq_hz.size:4d} freq, {n_batch} designs): "
          f"{rate_b:8.0f} designs/s")
    print(f"per-design loop    ({fine.size:4d} freq, 0.01 Hz, solve per frequency): "
          f"{rate_l:8.1f} designs/s   ratio {rate_b / rate_l:7.0f}x")
    print(f"per-design loop    ({grid_in.freq_hz.size:4d} freq, design grid):          "
          f"{rate_g:8.1f} designs/s   ratio {rate_b / rate_g:7.0f}x (vectorisation alone)")
    print(f"max relative difference: batch vs loop on the same grid "
          f"{np.abs(r_b[:n_loop] / r_g - 1).max():.1e}; design grid vs 0.01 Hz grid "
          f"{np.abs(r_b[:n_loop] / r_l - 1).max():.1e}")

    t0 = time.perf_counter()
    res = optimize(p, grid_in, pop=100, gen=100, seed=0)
    t_opt = time.perf_counter() - t0
    print(f"NSGA-II 100 x 100 ({len(res.archive_X)} designs) + compromise + L-BFGS-B "
          f"refinement: {t_opt:.2f} s wall "
          f"(confirmation {res.confirm_rel:.1e}; target < 15 s)")


if __name__ == "__main__":
    main()
