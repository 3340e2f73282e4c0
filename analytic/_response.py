"""Modes and frequency response of the linear models (Eqs. 8-13).

The response is evaluated through the state-space eigen-decomposition, once per
model, instead of one linear solve per frequency:

    H(jw) = U diag(1 / (jw - lam)) (P + jw Q),   P = W K_F,  Q = W C_F,

with ``A = [[0, I], [-M^-1 K, -M^-1 C]] = V diag(lam) V^-1``, ``U = V[:n]`` and
``W = V^-1[:, n:] M^-1``. This is exact for a non-defective A (distinct modes,
as here) and turns the frequency sweep into a few array products
(docs/model.md, 'Frequency response'). All functions broadcast over leading
"design" axes of M, C, K, CF, KF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._models import LinearModel

__all__ = ["Mode", "modes", "ModalForm", "modal_form", "frf", "frf_solve", "output_psd",
           "element_transfer", "element_force_psd", "static_tire_loads", "tensile_fraction",
           "GRAVITY"]


@dataclass(frozen=True)
class Mode:
    """One damped mode: ``freq_hz`` undamped natural frequency |lam|/2pi, Hz;
    ``damping_ratio`` -Re(lam)/|lam|; ``shape`` (n_q,) real displacement shape
    scaled to unit largest entry; ``dominant`` the coordinate with the largest
    share of modal kinetic energy; ``energy`` (n_q,) those shares (sum 1);
    ``overdamped`` for a real eigenvalue (then freq_hz is the decay rate |lam|/2pi)."""

    freq_hz: float
    damping_ratio: float
    shape: np.ndarray
    dominant: str
    energy: np.ndarray
    overdamped: bool = False


@dataclass(frozen=True)
class ModalForm:
    """Eigen-decomposition of the state matrix, ready for frequency sweeps.

    lam (..., 2n) eigenvalues, rad/s; U (..., n, 2n); P, Q (..., 2n, 4).
    """

    lam: np.ndarray
    U: np.ndarray
    P: np.ndarray
    Q: np.ndarray


def _state_matrix(M, C, K):
    Minv = np.linalg.inv(M)
    n = M.shape[-1]
    batch = M.shape[:-2]
    A = np.zeros(batch + (2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :n] = -Minv @ K
    A[..., n:, n:] = -Minv @ C
    return A, Minv


def modal_form(M, C, K, CF, KF) -> ModalForm:
    """Eigen-decomposition of ``M q'' + C q' + K q = CF z0' + KF z0``.

    Parameters
    ----------
    M, C, K : (..., n, n) arrays
    CF, KF : (..., n, 4) arrays

    Returns
    -------
    ModalForm
    """
    M, C, K, CF, KF = (np.asarray(x, dtype=float) for x in (M, C, K, CF, KF))
    A, Minv = _state_matrix(M, C, K)
    n = M.shape[-1]
    lam, V = np.linalg.eig(A)
    Vinv = np.linalg.inv(V)
    W = Vinv[..., :, n:] @ Minv
    return ModalForm(lam=lam, U=V[..., :n, :], P=W @ KF, Q=W @ CF)


def frf(model: LinearModel | ModalForm, freq_hz) -> np.ndarray:
    """Displacement receptance H(jw) of every coordinate to each wheel input.

    Parameters
    ----------
    model : LinearModel or ModalForm
    freq_hz : (n_freq,) array, Hz

    Returns
    -------
    (..., n_freq, n_q, 4) complex array, m/m or rad/m.
    """
    mf = _as_modal(model)
    s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    # (..., f, 2n, 4): modal participation of each wheel input
    g = (mf.P[..., None, :, :] + s[:, None, None] * mf.Q[..., None, :, :])
    g = g / (s[:, None] - mf.lam[..., None, :])[..., None]
    # a batched matmul, not einsum: ~10x faster on the 1e5-bin grids of the level-3 filter
    return mf.U[..., None, :, :] @ g


def frf_solve(model: LinearModel, freq_hz) -> np.ndarray:
    """Reference H(jw) by one dense solve per frequency (for checks and benchmarks)."""
    w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    out = np.empty((len(w), model.n, 4), dtype=complex)
    for i, wi in enumerate(w):
        D = model.K - wi**2 * model.M + 1j * wi * model.C
        out[i] = np.linalg.solve(D, model.KF + 1j * wi * model.CF)
    return out


def _as_modal(model) -> ModalForm:
    if isinstance(model, ModalForm):
        return model
    return modal_form(model.M, model.C, model.K, model.CF, model.KF)


def modes(model: LinearModel) -> list[Mode]:
    """Damped modes of a model, sorted by natural frequency.

    Returns
    -------
    list of Mode, one per conjugate pair; each real eigenvalue (an overdamped
    motion, e.g. the light links on their dampers) is listed on its own with
    ``freq_hz`` = |lam|/2pi and damping ratio 1.
    """
    A, _ = _state_matrix(model.M, model.C, model.K)
    lam, V = np.linalg.eig(A)
    n = model.n
    # one of each conjugate pair; a real eigenvalue is an overdamped (first-order) mode
    keep = np.flatnonzero(lam.imag >= 0)
    masses = np.diag(model.M)
    out = []
    for j in keep:
        phi = V[:n, j]
        # rotate so the largest entry is real, then take the real shape
        big = phi[np.argmax(np.abs(phi))]
        shape = (phi / big).real
        energy = masses * np.abs(phi) ** 2
        energy = energy / energy.sum()
        out.append(Mode(
            freq_hz=float(np.abs(lam[j]) / (2 * np.pi)),
            damping_ratio=float(-lam[j].real / np.abs(lam[j])),
            shape=shape, dominant=model.coords[int(np.argmax(energy))], energy=energy,
            overdamped=bool(lam[j].imag == 0)))
    return sorted(out, key=lambda m: m.freq_hz)


def output_psd(model: LinearModel | ModalForm, inputs, rows, *, derivative: int = 2) -> np.ndarray:
    """Auto-PSDs of linear outputs y = rows · q under a factored wheel input (Eqs. 8, 12, 13).

    Parameters
    ----------
    model : LinearModel or ModalForm (leading design axes broadcast)
    inputs : WheelInput (freq_hz, L with S_i = L L^H)
    rows : (n_out, n_q) array, the output map R (rows of ``model.R`` or unit rows)
    derivative : 0 displacement, 1 velocity, 2 acceleration (multiplies by w^(2d))

    Returns
    -------
    (..., n_freq, n_out) array, one-sided PSD per Hz: m²/Hz, (m/s²)²/Hz or
    (rad/s²)²/Hz for derivative 2; rms² = ∫ PSD df.
    """
    mf = _as_modal(model)
    f = inputs.freq_hz
    w = 2 * np.pi * f
    batch = mf.lam.shape[:-1]
    n2 = mf.lam.shape[-1]
    RUt = np.swapaxes(np.asarray(rows, dtype=float) @ mf.U, -1, -2)     # (..., 2n, o)
    PQ = np.swapaxes(np.concatenate([mf.P, mf.Q], axis=-2), -1, -2)     # (..., 4, 4n)
    lr = -mf.lam.real[..., None, :]
    li = mf.lam.imag[..., None, :]
    psd = np.empty(batch + (f.size, RUt.shape[-1]))
    # frequency chunks keep the temporaries in cache (2x faster than one sweep)
    step = max(8, 256 // max(1, int(np.prod(batch))))
    for a in range(0, f.size, step):
        sl = slice(a, a + step)
        wc = w[sl, None]
        di = wc - li
        inv = (lr - 1j * di) / (lr * lr + di * di)                     # 1/(jw - lam)
        acc = 0.0
        for r in range(inputs.L.shape[-1]):     # rank 1 (paper) or 2 (coherence models)
            G = inputs.L[sl, :, r] @ PQ                                 # (..., c, 4n)
            Y = ((G[..., :n2] + 1j * wc * G[..., n2:]) * inv) @ RUt     # (..., c, o)
            acc = acc + (Y.real**2 + Y.imag**2)
        psd[..., sl, :] = acc
    return psd * ((2 * np.pi * f) ** (2 * derivative))[:, None]


# m/s²: gravity for the vehicle's weight. MuJoCo's default, so the twin's preloads and
# the linear model's static loads agree; a record's unit "g" is the standard 9.80665.
GRAVITY = 9.81


def element_transfer(model: LinearModel, freq_hz, elements, *, H=None) -> np.ndarray:
    """Dynamic force of elastic elements per unit wheel input, F = k delta + c delta'.

    delta = a q - b z0 includes the terrain input directly (the tire deflection).

    Parameters
    ----------
    model : LinearModel
    freq_hz : (n_freq,) array, Hz
    elements : names of elements (e.g. "tire1" ... "tire4")
    H : optional `frf(model, freq_hz)` already at hand

    Returns
    -------
    (n_freq, n_el, 4) complex array, N per m of each wheel's elevation.
    """
    idx = [model.elements.index(e) for e in elements]
    f = np.asarray(freq_hz, dtype=float)
    s = 2j * np.pi * f
    H = frf(model, f) if H is None else H                       # (f, q, 4)
    D = np.einsum("eq,fqw->few", model.a[idx], H) - model.b[idx][None]
    return (model.k[idx][None, :] + s[:, None] * model.c[idx][None, :])[..., None] * D


def element_force_psd(model: LinearModel, inputs, elements) -> np.ndarray:
    """PSDs of the dynamic forces of elastic elements (see `element_transfer`).

    Returns
    -------
    (n_freq, n_el) array, N²/Hz (one-sided).
    """
    Y = element_transfer(model, inputs.freq_hz, elements) @ inputs.L      # (f, e, r)
    return np.sum(Y.real**2 + Y.imag**2, axis=-1)


def static_tire_loads(model: LinearModel) -> np.ndarray:
    """Static vertical load on each tire (wheels 1-4), N, from the weights and WB1, WB2
    (and the seat with its occupant at lx, ly when the set has one)."""
    p = model.params
    front = p.ms * GRAVITY * p.WB2 / (p.WB1 + p.WB2) / 2
    rear = p.ms * GRAVITY * p.WB1 / (p.WB1 + p.WB2) / 2
    if p.vehicle == "13dof":
        rear += (p.mur + p.m3 + p.m4) * GRAVITY / 2
    loads = np.array([front, front, rear, rear])
    if p.seat is not None:
        # the seat and its occupant stand on the sprung body at (lx ahead, ly right):
        # levers WB2 + lx (front axle) and WB1 - lx (rear), T either side (the tire rows' arm)
        W = p.seat.supported_mass_kg * GRAVITY
        axle = np.array([p.WB2 + p.lx, p.WB1 - p.lx]) / (p.WB1 + p.WB2) * W
        side = np.array([0.5 + p.ly / (2 * p.T), 0.5 - p.ly / (2 * p.T)])   # right, left
        loads = loads + np.outer(axle, side).ravel()
    return loads


def tensile_fraction(model: LinearModel, inputs, *, band_hz=None) -> np.ndarray:
    """Fraction of time each linear tire force would be tensile (wheels 1-4).

    The linear response to Gaussian terrain is Gaussian: P(F_dyn < -F_static)
    = Phi(-F_static / sigma_F), sigma_F² = ∫ PSD of the dynamic tire force over
    the frequencies of ``inputs`` (or ``band_hz``).
    """
    from scipy.stats import norm
    from scipy.integrate import trapezoid

    psd = element_force_psd(model, inputs, [f"tire{i}" for i in range(1, 5)])
    f = inputs.freq_hz
    if band_hz is not None:
        sel = (f >= band_hz[0]) & (f <= band_hz[1])
        f, psd = f[sel], psd[sel]
    sigma = np.sqrt(trapezoid(psd, f, axis=0))
    return norm.cdf(-static_tire_loads(model) / sigma)
