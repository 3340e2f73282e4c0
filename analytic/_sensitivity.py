"""Sensitivity of the ride rms values to the suspension parameters (Sec. 6, Table 5).

Two views:

- `one_at_a_time`: each parameter at nominal·(1 ± step), all others nominal,
  the six rms values per variation — the paper's Table 5 (step 0.5). Its trend
  signs are compared with the paper's by `trend_signs` / `compare_table5`.
- `sobol`: first-order and total Sobol indices of the six rms values over a box
  (default the paper's bounds of X = {k_y, k_z, k_t, c_z}, Sec. 6.1), which
  one-at-a-time steps cannot give: interactions show as ST − S1 > 0.
  Estimated with `scipy.stats.sobol_indices` (Saltelli 2010 / Jansen
  estimators on a scrambled Sobol' sequence), every design of the n·(d + 2)
  sample in one batched evaluation; tests cross-check it with SALib.

All evaluations go through `RideBatch` (one vectorised call per table).
Method and results: docs/optimisation.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ._lazy import LazyModule

stats = LazyModule("scipy.stats")

from ._batch import (PAPER_BOUNDS, RMS_CHANNELS, RMS_KINDS, BatchError,
                     RideBatch)
from ._params import FIELDS, Params
from ._terrain import WheelInput
from ._errors import SkidderError

__all__ = ["SensitivityError", "OATTable", "one_at_a_time", "OAT_NAMES", "PAPER_TABLE5",
           "trend_signs", "compare_table5", "SobolResult", "sobol"]

#: Parameters of Table 5 (and L0, which the paper found without effect).
OAT_NAMES = ("L0", "kz", "ky", "kt", "cz", "cy", "ct")

#: The paper's Table 5, m/s² and rad/s², as printed (two decimals): per
#: parameter (-50 %, +50 %), each (unweighted z, theta, phi, weighted z, theta, phi).
PAPER_TABLE5 = {
    "nominal": (1.28, 0.77, 1.71, 0.98, 0.41, 0.49),
    "kz": ((1.21, 0.67, 1.72, 0.95, 0.34, 0.49), (1.40, 0.88, 1.70, 1.05, 0.48, 0.49)),
    "ky": ((1.28, 0.77, 1.69, 0.98, 0.41, 0.48), (1.28, 0.77, 1.73, 0.98, 0.41, 0.49)),
    "kt": ((1.28, 0.77, 1.76, 0.98, 0.41, 0.50), (1.28, 0.77, 1.65, 0.98, 0.41, 0.46)),
    "cz": ((1.36, 0.89, 1.71, 0.99, 0.52, 0.49), (1.26, 0.72, 1.71, 0.98, 0.37, 0.49)),
    "cy": ((1.28, 0.77, 1.73, 0.98, 0.41, 0.50), (1.28, 0.77, 1.70, 0.98, 0.41, 0.48)),
    "ct": ((1.28, 0.77, 1.74, 0.98, 0.41, 0.50), (1.28, 0.77, 1.68, 0.98, 0.41, 0.48)),
}

#: The paper's table resolution, in its units (values printed to 0.01).
PAPER_RESOLUTION = 0.01


class SensitivityError(SkidderError):
    """Bad input to a sensitivity study; the message names the argument."""


@dataclass(frozen=True)
class OATTable:
    """One-at-a-time variations (Table 5 layout).

    names (n_par,); step (relative); values (n_par, 2) the varied values
    (−, +) in SI; nominal (2, 3); minus, plus (n_par, 2, 3): rms at
    nominal·(1 − step) and nominal·(1 + step). Axes 2, 3 as `RideBatch.rms`:
    `RMS_KINDS` × `RMS_CHANNELS`, m/s² (z) and rad/s² (theta, phi).
    """

    names: tuple[str, ...]
    step: float
    values: np.ndarray
    nominal: np.ndarray
    minus: np.ndarray
    plus: np.ndarray

    def as_dict(self) -> dict:
        """JSON-ready: {"nominal": {kind: {ch: ..}}, "variations": {name: {"-": .., "+": ..}}}."""
        def six(a):
            return {k: {c: float(a[i, j]) for j, c in enumerate(RMS_CHANNELS)}
                    for i, k in enumerate(RMS_KINDS)}
        return {"step": self.step, "nominal": six(self.nominal),
                "variations": {n: {"values": {"-": float(self.values[i, 0]),
                                              "+": float(self.values[i, 1])},
                                   "-": six(self.minus[i]), "+": six(self.plus[i])}
                               for i, n in enumerate(self.names)}}


def _check_names(names) -> tuple[str, ...]:
    names = tuple(names)
    if not names:
        raise SensitivityError("names: give at least one parameter")
    for n in names:
        if n not in FIELDS:
            raise SensitivityError(f"names: {n!r} is not a parameter of Params")
    if len(set(names)) != len(names):
        raise SensitivityError(f"names: {names!r} repeats a parameter")
    return names


def one_at_a_time(params: Params, inputs: WheelInput, *, names=OAT_NAMES, step: float = 0.5,
                  band_hz=(0.5, 20.0)) -> OATTable:
    """Each parameter at nominal·(1 ± step), the others nominal: the six rms values.

    Parameters
    ----------
    params : Params (the nominal vehicle)
    inputs : WheelInput (see `design_inputs`)
    names : parameters to vary (default `OAT_NAMES`, the paper's seven)
    step : relative step, 0 < step < 1 (the paper: 0.5)
    band_hz : rms band, Hz

    Returns
    -------
    OATTable
    """
    names = _check_names(names)
    if not (isinstance(step, (int, float)) and np.isfinite(step) and 0 < step < 1):
        raise SensitivityError(f"step: {step!r} must be in (0, 1) (relative change)")
    batch = RideBatch(params, names, inputs, band_hz=band_hz)
    x0 = batch.nominal()
    n = len(names)
    X = np.tile(x0, (2 * n + 1, 1))
    for i in range(n):
        X[1 + 2 * i, i] *= 1 - step
        X[2 + 2 * i, i] *= 1 + step
    r = batch.rms(X)
    values = np.stack([X[1::2, :].diagonal(), X[2::2, :].diagonal()], axis=1)
    return OATTable(names, float(step), values, r[0], r[1::2], r[2::2])


def _flat6(a) -> np.ndarray:
    """(..., 2, 3) -> (..., 6) in Table 5's column order."""
    a = np.asarray(a)
    return a.reshape(a.shape[:-2] + (6,))


def trend_signs(minus, plus, nominal, *, resolution) -> np.ndarray:
    """Sign of (value at +step) − (value at −step), 0 where below the resolution.

    minus, plus : (..., 6); nominal : (6,); resolution : (6,) or float, the
    smallest relative change |Δ|/nominal counted as a trend.
    Returns an int array (..., 6) of −1, 0, +1.
    """
    d = (np.asarray(plus) - np.asarray(minus)) / np.asarray(nominal)
    return np.where(np.abs(d) < resolution, 0, np.sign(d)).astype(int)


def compare_table5(table: OATTable) -> dict:
    """Our trend signs against the paper's Table 5, per parameter and column.

    The paper prints two decimals, so a trend smaller than 0.01 in its units
    reads as none; ours is classed as none below the same *relative*
    resolution, 0.01 / (the paper's nominal value of that column).

    Returns
    -------
    {"columns": [...6 names...], "parameters": {name: {"paper": [6 signs],
    "ours": [6 signs], "agree": [6 bools], "ours_relative": [6 floats]}},
    "agree": n, "total": n, "agree_nonzero": n, "total_nonzero": n}
    — ``*_nonzero`` counts only the columns where the paper shows a trend.
    """
    cols = [f"{k}_{c}" for k in RMS_KINDS for c in RMS_CHANNELS]
    pn = np.array(PAPER_TABLE5["nominal"])
    res = PAPER_RESOLUTION / pn
    ours_nom = _flat6(table.nominal)
    out = {"columns": cols, "parameters": {}}
    agree = total = agree_nz = total_nz = 0
    for i, n in enumerate(table.names):
        if n not in PAPER_TABLE5:
            continue
        lo, hi = (np.array(v) for v in PAPER_TABLE5[n])
        paper = trend_signs(lo, hi, pn, resolution=res - 1e-12)
        ours = trend_signs(_flat6(table.minus[i]), _flat6(table.plus[i]), ours_nom,
                           resolution=res)
        ok = paper == ours
        rel = (_flat6(table.plus[i]) - _flat6(table.minus[i])) / ours_nom
        out["parameters"][n] = {"paper": paper.tolist(), "ours": ours.tolist(),
                                "agree": ok.tolist(), "ours_relative": rel.tolist()}
        agree += int(ok.sum())
        total += ok.size
        nz = paper != 0
        agree_nz += int(ok[nz].sum())
        total_nz += int(nz.sum())
    out.update(agree=agree, total=total, agree_nonzero=agree_nz, total_nonzero=total_nz)
    return out


@dataclass(frozen=True)
class SobolResult:
    """Sobol indices of the six rms values.

    names (d,); bounds (d, 2) SI; n (base sample size, power of 2); seed;
    first, total (d, 2, 3): S1 and ST per variable and output (`RMS_KINDS` ×
    `RMS_CHANNELS`); first_ci, total_ci (2, d, 2, 3): bootstrap 95 % intervals
    (low, high), or None when not computed; n_evaluations.
    """

    names: tuple[str, ...]
    bounds: np.ndarray
    n: int
    seed: int
    first: np.ndarray
    total: np.ndarray
    first_ci: np.ndarray | None
    total_ci: np.ndarray | None
    n_evaluations: int

    def as_dict(self) -> dict:
        """JSON-ready: {"names", "bounds", "n", "seed", "indices": {name: {out: {S1, ST, ..}}}}."""
        ind = {}
        for i, name in enumerate(self.names):
            ind[name] = {}
            for a, k in enumerate(RMS_KINDS):
                for b, c in enumerate(RMS_CHANNELS):
                    e = {"S1": float(self.first[i, a, b]), "ST": float(self.total[i, a, b])}
                    if self.first_ci is not None:
                        e["S1_ci"] = [float(self.first_ci[0, i, a, b]), float(self.first_ci[1, i, a, b])]
                        e["ST_ci"] = [float(self.total_ci[0, i, a, b]), float(self.total_ci[1, i, a, b])]
                    ind[name][f"{k}_{c}"] = e
        return {"names": list(self.names), "bounds": self.bounds.tolist(), "n": self.n,
                "seed": self.seed, "n_evaluations": self.n_evaluations, "indices": ind}


def sobol(params: Params, inputs: WheelInput, *, bounds=None, n: int = 512, seed: int = 0,
          band_hz=(0.5, 20.0), bootstrap: int = 0) -> SobolResult:
    """First-order and total Sobol indices of the six rms values over a box.

    Parameters
    ----------
    params : Params (values outside ``bounds`` stay nominal)
    inputs : WheelInput
    bounds : {name: (low, high)} in SI; default `PAPER_BOUNDS` (Sec. 6.1), each
        variable uniform on its interval
    n : base sample size, a power of 2 (n·(d + 2) designs are evaluated)
    seed : seed of the scrambled Sobol' sequence (and of the bootstrap)
    bootstrap : number of bootstrap resamples for 95 % intervals (0: none)

    Returns
    -------
    SobolResult
    """
    bounds = dict(PAPER_BOUNDS if bounds is None else bounds)
    names = _check_names(bounds)
    b = np.array([bounds[k] for k in names], dtype=float)
    if b.shape != (len(names), 2) or not np.all(np.isfinite(b)) or np.any(b[:, 0] >= b[:, 1]):
        raise SensitivityError(f"bounds: {bounds!r} must map each name to (low, high), low < high")
    if not (isinstance(n, int) and n >= 4 and (n & (n - 1)) == 0):
        raise SensitivityError(f"n: {n!r} must be a power of 2, >= 4")
    if not isinstance(seed, int) or seed < 0:
        raise SensitivityError(f"seed: {seed!r} must be an integer >= 0")
    if not (isinstance(bootstrap, int) and bootstrap >= 0):
        raise SensitivityError(f"bootstrap: {bootstrap!r} must be an integer >= 0")
    try:
        batch = RideBatch(params, names, inputs, band_hz=band_hz)
    except BatchError as exc:
        raise SensitivityError(str(exc)) from None
    count = [0]

    def func(x):                       # x (d, m) -> (6, m), all m designs in one batch
        count[0] += x.shape[1]
        return _flat6(batch.rms(x.T)).T

    dists = [stats.uniform(loc=lo, scale=hi - lo) for lo, hi in b]
    res = stats.sobol_indices(func=func, n=n, dists=dists, rng=np.random.default_rng(seed))
    first = res.first_order.T.reshape(len(names), 2, 3)
    total = res.total_order.T.reshape(len(names), 2, 3)
    fci = tci = None
    if bootstrap:
        # SobolResult.bootstrap takes no rng and draws from numpy's global
        # RandomState: seed it from our stream for this call, then restore it
        saved = np.random.get_state()
        try:
            np.random.seed(np.random.default_rng([seed, 2]).integers(2**32))
            bs = res.bootstrap(confidence_level=0.95, n_resamples=bootstrap)
        finally:
            np.random.set_state(saved)
        fci = np.stack([np.asarray(bs.first_order.confidence_interval.low).T,
                        np.asarray(bs.first_order.confidence_interval.high).T]).reshape(2, len(names), 2, 3)
        tci = np.stack([np.asarray(bs.total_order.confidence_interval.low).T,
                        np.asarray(bs.total_order.confidence_interval.high).T]).reshape(2, len(names), 2, 3)
    return SobolResult(names, b, n, seed, first, total, fci, tci, count[0])


