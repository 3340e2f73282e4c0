"""Batched ride evaluation: many designs of one vehicle -> the six rms values at once.

A *design* is a row of values for some named fields of `Params` (``("ky", "kz",
"kt", "cz")`` for the paper's optimisation, Sec. 6.1). The 13-DOF matrices are
linear in each element's stiffness and damping (``K = Σ k aᵀa``, docs/model.md),
so a whole population is assembled with one ``einsum`` over the element rows
instead of one `model13` call per design; fields that enter the geometry or the
masses (L0, h, ms, ...) fall back to one `model13` per design for the assembly
only. Eigen-decomposition, frequency sweep and band integration are then
vectorised over designs and frequencies (`modal_form`, `output_psd` and
`band_rms` broadcast over leading axes). Grid choice and its measured error:
docs/optimisation.md, 'Frequency grid'.
"""

from __future__ import annotations

import math

import numpy as np

from ._iso2631 import band_rms
from ._models import LinearModel, model13
from ._params import FIELDS, Params
from ._response import modal_form, output_psd
from ._ride import RIDE_CHANNELS
from ._terrain import TerrainPSD, WheelInput, wheel_input
from ._errors import SkidderError

__all__ = ["BatchError", "RideBatch", "design_grid", "design_inputs", "RMS_KINDS",
           "RMS_CHANNELS", "PAPER_BOUNDS", "PAPER_DESIGN_NAMES"]

RMS_KINDS = ("unweighted", "weighted")
RMS_CHANNELS = tuple(RIDE_CHANNELS)            # ("z", "theta", "phi")

#: The paper's design vector X = {k_y, k_z, k_t, c_z} (Sec. 6.1) and its bounds, SI.
PAPER_DESIGN_NAMES = ("ky", "kz", "kt", "cz")
PAPER_BOUNDS = {"ky": (30e3, 300e3), "kz": (70e3, 300e3), "kt": (50e3, 250e3), "cz": (3e3, 9e3)}


class BatchError(SkidderError):
    """Bad input to the batched evaluator; the message names the argument."""


def design_grid(band_hz=(0.5, 20.0), *, rel_step: float = 0.02,
                max_step_hz: float = 0.15) -> np.ndarray:
    """Frequency grid for design studies, Hz: log-spaced, then capped in step.

    The step is ``rel_step·f`` (constant resolution of the resonances, whose
    half-power width is 2ζf) up to ``max_step_hz`` (which resolves the wheelbase
    and cross-slope delay ripple, period V/WB ≈ 0.44 Hz at 5 km/h). The band
    edges are grid points. The defaults give 222 points over 0.5–20 Hz against
    1951 for the 0.01 Hz grid; over the paper's design box the six rms values
    and the deflection rms differ from a 0.001 Hz grid by at most 5e-5
    (relative), the 0.01 Hz grid by 8e-7 (docs/optimisation.md, 'Frequency grid').

    Returns
    -------
    (n_freq,) array, Hz, strictly increasing.
    """
    lo, hi = (float(v) for v in band_hz)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise BatchError(f"band_hz: {band_hz!r} must satisfy 0 < low < high (Hz)")
    if not (math.isfinite(rel_step) and 0 < rel_step < 1):
        raise BatchError(f"rel_step: {rel_step!r} must be in (0, 1)")
    if not (math.isfinite(max_step_hz) and max_step_hz > 0):
        raise BatchError(f"max_step_hz: {max_step_hz!r} must be > 0 Hz")
    knee = min(max(max_step_hz / rel_step, lo), hi)
    n_log = max(int(math.ceil(math.log(knee / lo) / math.log1p(rel_step))), 1)
    f_log = np.geomspace(lo, knee, n_log + 1) if knee > lo else np.array([lo])
    n_lin = int(math.ceil((hi - knee) / max_step_hz))
    f_lin = np.linspace(knee, hi, n_lin + 1)[1:] if n_lin > 0 else np.empty(0)
    return np.concatenate([f_log, f_lin])


def design_inputs(params: Params, psd: TerrainPSD, speed_mps: float, *,
                  track_model: str = "paper-mean", seed: int = 0,
                  band_hz=(0.5, 20.0), freq_hz=None) -> WheelInput:
    """The four-wheel input of a design study, on `design_grid` unless ``freq_hz`` is given.

    The default track model is ``"paper-mean"``, the expectation of Eq. (10)'s
    random cross-slope delay over its draws: with one seeded draw per
    frequency (``"paper"``) the nominal rms moves by about ±7 % from seed to
    seed, more than most of Table 5's trends, and an optimiser would tune the
    suspension to one draw (docs/optimisation.md, 'Terrain input').
    """
    f = design_grid(band_hz) if freq_hz is None else np.asarray(freq_hz, dtype=float)
    return wheel_input(f, psd, speed_mps, wheelbase_m=params.WB, half_track_m=params.T,
                       track_model=track_model, seed=seed)


def _check_designs(X, names, kinds: dict) -> np.ndarray:
    """Designs X as a float (n_design, n_var) array, checked: finite, and each variable
    positive or non-negative as ``kinds[name] = (kind, unit)`` says ("pos", "nonneg",
    or "any"); `BatchError` names the variable, its value and the bound."""
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != len(names):
        raise BatchError(f"X: shape {X.shape} must be (n_design, {len(names)}) for {names}")
    if not np.all(np.isfinite(X)):
        raise BatchError("X: values must be finite")
    for j, n in enumerate(names):
        kind, unit = kinds[n]
        bad = (X[:, j] <= 0) if kind == "pos" else (X[:, j] < 0) if kind == "nonneg" else None
        if bad is not None and bad.any():
            raise BatchError(f"X: {n} = {float(X[bad, j][0])!r} must be "
                             f"{'> 0' if kind == 'pos' else '>= 0'} ({unit})")
    return X


def _element_matrices(m: LinearModel, groups, X: np.ndarray, rows: np.ndarray):
    """Batched M, C, K (n, q, q), CF, KF (n, q, 4) and output rows (n, r, q) of designs X
    (n, n_var) whose variables are element stiffnesses or dampings (``groups``: per column
    ("k"|"c", element mask), as `_element_groups` finds them): K = Σ_e k_e a_eᵀ a_e, as
    _models._assemble, one design per leading index."""
    n = X.shape[0]
    k = np.broadcast_to(m.k, (n, m.k.size)).copy()
    c = np.broadcast_to(m.c, (n, m.c.size)).copy()
    for j, (kind, mask) in enumerate(groups):
        (k if kind == "k" else c)[:, mask] = X[:, j:j + 1]
    K = np.einsum("ei,ne,ej->nij", m.a, k, m.a, optimize=True)
    C = np.einsum("ei,ne,ej->nij", m.a, c, m.a, optimize=True)
    KF = np.einsum("ei,ne,ew->niw", m.a, k, m.b, optimize=True)
    CF = np.einsum("ei,ne,ew->niw", m.a, c, m.b, optimize=True)
    M = np.broadcast_to(m.M, (n,) + m.M.shape)
    return M, C, K, CF, KF, np.broadcast_to(rows, (n,) + rows.shape)


def _element_groups(p: Params, model: LinearModel) -> dict[str, tuple[str, np.ndarray]]:
    """Fields that are an element's stiffness or damping: field -> ("k"|"c", element mask).

    Found by doubling each field and seeing which element coefficients double,
    so the mapping follows `model13` rather than a copy of its rows.
    """
    groups = {}
    for name in FIELDS:
        v = getattr(p, name)
        if v == 0:
            continue
        other = model13(p.replace(**{name: 2 * v}))
        for kind, base, new in (("k", model.k, other.k), ("c", model.c, other.c)):
            changed = base != new
            if changed.any() and np.all(base[changed] == v) and np.all(new[changed] == 2 * v):
                untouched = (model.k == other.k).all() if kind == "c" else (model.c == other.c).all()
                same_rest = (np.array_equal(model.a, other.a) and np.array_equal(model.b, other.b)
                             and np.array_equal(model.M, other.M) and untouched)
                if same_rest:
                    groups[name] = (kind, changed)
    return groups


class RideBatch:
    """The six ride rms values of many designs of one vehicle, vectorised.

    Parameters
    ----------
    params : Params
        The base vehicle; each design overrides the fields ``names``.
    names : sequence of str
        Design variables, fields of `Params` (e.g. ``("ky", "kz", "kt", "cz")``).
    inputs : WheelInput
        Four-wheel terrain input on the frequency grid (see `design_grid`).
    band_hz : (float, float)
        rms band, Hz (default 0.5–20 Hz, as `ride_rms`).
    chunk : int
        Designs per vectorised block (bounds memory: about chunk·n_freq·26·16 B
        per intermediate).

    Notes
    -----
    Outputs match `ride_rms` of `model13(params.replace(**design))`: z is the
    Wk-weighted seat vertical acceleration, theta and phi the We-weighted sprung
    pitch and roll accelerations (`RIDE_CHANNELS`).
    """

    def __init__(self, params: Params, names, inputs: WheelInput, *,
                 band_hz=(0.5, 20.0), chunk: int = 256):
        names = tuple(names)
        if not names:
            raise BatchError("names: give at least one design variable")
        for n in names:
            if n not in FIELDS:
                raise BatchError(f"names: {n!r} is not a parameter of Params")
        if len(set(names)) != len(names):
            raise BatchError(f"names: {names!r} repeats a variable")
        if not isinstance(inputs, WheelInput):
            raise BatchError(f"inputs: expected a WheelInput, got {type(inputs).__name__}")
        if not (isinstance(chunk, int) and chunk > 0):
            raise BatchError(f"chunk: {chunk!r} must be a positive integer")
        lo, hi = (float(v) for v in band_hz)
        f = inputs.freq_hz
        if not (0 < lo < hi) or lo < f[0] or hi > f[-1]:
            raise BatchError(f"band_hz: {band_hz!r} must lie inside the input grid "
                             f"[{f[0]:g}, {f[-1]:g}] Hz")
        self.params = params
        self.names = names
        self.inputs = inputs
        self.band_hz = (lo, hi)
        self.chunk = chunk
        self.model = model13(params)
        groups = _element_groups(params, self.model)
        self._linear = all(n in groups for n in names)
        self._groups = [groups.get(n) for n in names]
        m = self.model
        self._rows = np.array([m.output_row(r) for r, _ in RIDE_CHANNELS.values()])

    # ---------------------------------------------------------------- assembly
    def nominal(self) -> np.ndarray:
        """The base vehicle's values of ``names``, (n_var,)."""
        return np.array([getattr(self.params, n) for n in self.names])

    def _check(self, X) -> np.ndarray:
        return _check_designs(X, self.names, {n: (FIELDS[n]["kind"], FIELDS[n]["unit"])
                                             for n in self.names})

    def matrices(self, X):
        """Batched M, C, K (n, 13, 13), CF, KF (n, 13, 4) and output rows (n, 3, 13)."""
        X = self._check(X)
        m = self.model
        if self._linear:
            return _element_matrices(m, self._groups, X, self._rows)
        models = [model13(self.params.replace(**dict(zip(self.names, x)))) for x in X]
        stack = [np.stack([getattr(md, a) for md in models]) for a in ("M", "C", "K", "CF", "KF")]
        rows = np.stack([[md.output_row(r) for r, _ in RIDE_CHANNELS.values()] for md in models])
        return (*stack, rows)

    def _deflection_rows(self, X) -> np.ndarray:
        """(n, 1, 13) rows of the rear vertical suspension deflection, m per unit q.

        The sprung mass above the rear axle (a point WB2 behind the cg moves by
        z_s + WB2·theta_s) relative to the axle: the paper's "rms vertical
        relative deflection" (Sec. 6.1).
        """
        coords = self.model.coords
        wb2 = (X[:, self.names.index("WB2")] if "WB2" in self.names
               else np.full(X.shape[0], self.params.WB2))
        r = np.zeros((X.shape[0], 1, len(coords)))
        r[:, 0, coords.index("z_s")] = 1.0
        r[:, 0, coords.index("theta_s")] = wb2
        r[:, 0, coords.index("z_ur")] = -1.0
        return r

    # ---------------------------------------------------------------- outputs
    def _blocks(self, X):
        X = self._check(X)
        for i in range(0, X.shape[0], self.chunk):
            yield i, X[i:i + self.chunk]

    def psd(self, X) -> np.ndarray:
        """Acceleration PSDs of z, theta, phi, (n_design, n_freq, 3):
        (m/s²)²/Hz and (rad/s²)²/Hz, one-sided; rms² = ∫ PSD df."""
        out = []
        for _, x in self._blocks(X):
            M, C, K, CF, KF, rows = self.matrices(x)
            mf = modal_form(M, C, K, CF, KF)
            out.append(output_psd(mf, self.inputs, rows))
        return np.concatenate(out)

    def rms(self, X) -> np.ndarray:
        """Band rms of every design, (n_design, 2, 3).

        Axis 1 is `RMS_KINDS` ("unweighted", "weighted"), axis 2 `RMS_CHANNELS`
        ("z", "theta", "phi"): m/s² for z, rad/s² for theta and phi.
        """
        X = self._check(X)
        out = np.empty((X.shape[0], 2, 3))
        f = self.inputs.freq_hz
        for i, x in self._blocks(X):
            M, C, K, CF, KF, rows = self.matrices(x)
            psd = output_psd(modal_form(M, C, K, CF, KF), self.inputs, rows)   # (n, f, 3)
            psd_f = np.moveaxis(psd, 1, 0)                                     # (f, n, 3)
            sl = slice(i, i + x.shape[0])
            out[sl, 0, :] = band_rms(f, psd_f, band_hz=self.band_hz)
            for j, (_, wname) in enumerate(RIDE_CHANNELS.values()):
                out[sl, 1, j] = band_rms(f, psd_f[:, :, j], band_hz=self.band_hz,
                                         weighting=wname)
        return out

    def deflection_rms(self, X) -> np.ndarray:
        """rms rear vertical suspension deflection over the band, (n_design,), m."""
        X = self._check(X)
        out = np.empty(X.shape[0])
        f = self.inputs.freq_hz
        for i, x in self._blocks(X):
            M, C, K, CF, KF, _ = self.matrices(x)
            psd = output_psd(modal_form(M, C, K, CF, KF), self.inputs,
                             self._deflection_rows(x), derivative=0)
            out[i:i + x.shape[0]] = band_rms(f, np.moveaxis(psd, 1, 0)[..., 0],
                                             band_hz=self.band_hz)
        return out
