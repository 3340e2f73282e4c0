"""Table 4's six values (seat z, cab theta, phi; unweighted and weighted) by a second method.

`analytic.ride_rms` goes through the modal form (eigen-decomposition), the factored
wheel input L L^H and `band_rms`. Here the same quantities are computed the long way:
a linear solve (K - w² M + j w C) H = K_F + j w C_F per frequency, the four-wheel
cross-spectral matrix written out from Eqs. (9)-(10) (rear wheels the front ones
delayed by WB/V; left/right coherence sinc(2 n T), the expectation of Eq. 10's
uniform cross-slope draws), output rows from the seat's position, ISO 2631-1 Annex A
weightings typed in (tests/_sines.iso_w) and scipy's trapezoid. The batched
evaluator (`RideBatch`, which assembles K and C from the element rows by einsum)
must give the same numbers, and the rear suspension deflection too.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from skidder import analytic

from _sines import iso_w

P = analytic.load_params("table3")
MODEL = analytic.model13(P)
PSD = analytic.terrain("forestry")
V = 5 / 3.6
BAND = (0.5, 20.0)
F = np.linspace(BAND[0], BAND[1], 9751)           # 0.002 Hz, band edges on the grid
IDX = {c: i for i, c in enumerate(analytic.COORDS13)}


def unit(**coef):
    r = np.zeros(len(IDX))
    for k, v in coef.items():
        r[IDX[k]] = v
    return r


def direct_psd(rows, derivative=2):
    """PSDs (n_freq, n_rows) of rows @ q (times w^derivative), by a solve per frequency."""
    w = 2 * np.pi * F
    Z = (MODEL.K[None] - w[:, None, None] ** 2 * MODEL.M[None] + 1j * w[:, None, None] * MODEL.C[None])
    H = np.linalg.solve(Z, MODEL.KF[None] + 1j * w[:, None, None] * MODEL.CF[None])  # (f, 13, 4)
    n = F / V
    gamma = np.sinc(2 * n * P.T)                   # E[exp(-j 2 pi n chi)], chi ~ U(-T, T)
    side = np.array([0, 1, 0, 1])                  # FR, FL, RR, RL
    rear = np.array([0, 0, 1, 1])
    coh = np.where(side[:, None] == side[None, :], 1.0, gamma[:, None, None])
    delay = np.exp(-1j * w[:, None, None] * (rear[:, None] - rear[None, :]) * P.WB / V)
    S = PSD.temporal(F, V)[:, None, None] * coh * delay                             # (f, 4, 4)
    G = np.asarray(rows) @ H                                                         # (f, r, 4)
    out = np.einsum("fri,fij,frj->fr", G, S, G.conj()).real
    return out * w[:, None] ** (2 * derivative)


@pytest.fixture(scope="module")
def second_method():
    rows = [unit(z_s=1, theta_s=-P.lx, phi_s=P.ly),   # seat base: lx ahead, ly right of the cg
            unit(theta_s=1), unit(phi_s=1)]
    psd = direct_psd(rows)
    out = {"unweighted": {}, "weighted": {}}
    for j, (ch, wname) in enumerate((("z", "Wk"), ("theta", "We"), ("phi", "We"))):
        w2 = np.array([iso_w(wname, f) for f in F]) ** 2
        out["unweighted"][ch] = float(np.sqrt(integrate.trapezoid(psd[:, j], F)))
        out["weighted"][ch] = float(np.sqrt(integrate.trapezoid(w2 * psd[:, j], F)))
    return out


def api_inputs():
    return analytic.wheel_input(F, PSD, V, wheelbase_m=P.WB, half_track_m=P.T,
                                track_model="paper-mean")


# The two methods do different arithmetic on the same grid (modal sum vs solve, L L^H vs
# the written-out S, one trapezoid each): they agree to round-off of the 26-state
# eigen-decomposition, about 1e-12 here; 1e-9 leaves room for other BLAS.
RT = 1e-9


@pytest.mark.parametrize("kind", ["unweighted", "weighted"])
@pytest.mark.parametrize("ch", ["z", "theta", "phi"])
def test_ride_rms_equals_the_direct_solve(second_method, kind, ch):
    api = analytic.ride_rms(MODEL, api_inputs(), band_hz=BAND)
    assert api[kind][ch] == pytest.approx(second_method[kind][ch], rel=RT)


def test_table4_values_pinned(second_method):
    # second line of defence after the direct solve: the values the printed Table 3 gives
    # (forestry, 5 km/h, paper-mean; `skidder response --track-model paper-mean` prints
    # them to 3 decimals; docs/reproduction.md compares them with the paper's), stored to
    # 7 figures: rounding is at most 1e-6 relative, 1e-5 leaves room for other BLAS
    got = [second_method[k][c] for k in ("unweighted", "weighted") for c in ("z", "theta", "phi")]
    assert got == pytest.approx(PINNED, rel=1e-5)


def test_batch_equals_the_direct_solve(second_method):
    b = analytic.RideBatch(P, analytic.PAPER_DESIGN_NAMES, api_inputs(), band_hz=BAND)
    X = np.array([[getattr(P, n) for n in analytic.PAPER_DESIGN_NAMES]])
    r = b.rms(X)[0]
    for i, kind in enumerate(analytic.RMS_KINDS):
        for j, ch in enumerate(analytic.RMS_CHANNELS):
            assert r[i, j] == pytest.approx(second_method[kind][ch], rel=RT), (kind, ch)
    # the rear vertical suspension deflection: sprung point WB2 behind the cg relative to
    # the axle (displacement, no w^4)
    d = direct_psd([unit(z_s=1, theta_s=P.WB2, z_ur=-1)], derivative=0)[:, 0]
    assert b.deflection_rms(X)[0] == pytest.approx(np.sqrt(integrate.trapezoid(d, F)), rel=RT)


def test_batch_design_changes_equal_a_rebuilt_model():
    # doubling k_z and halving c_z in the batch (einsum over element rows) against
    # model13 built with those values and the direct solve's arithmetic in ride_rms
    b = analytic.RideBatch(P, ("kz", "cz", "ky", "kt"), api_inputs(), band_hz=BAND)
    x = np.array([2 * P.kz, 0.5 * P.cz, 1.5 * P.ky, 0.8 * P.kt])
    r = b.rms(x)[0]
    other = analytic.ride_rms(analytic.model13(P.replace(kz=x[0], cz=x[1], ky=x[2], kt=x[3])),
                              api_inputs(), band_hz=BAND)
    for i, kind in enumerate(analytic.RMS_KINDS):
        for j, ch in enumerate(analytic.RMS_CHANNELS):
            assert r[i, j] == pytest.approx(other[kind][ch], rel=RT), (kind, ch)
    # and the change is not nothing: each value moves by far more than RT (the smallest
    # move is roll's, 0.61 %: roll is mostly the tires')
    base = b.rms(b.nominal())[0]
    assert np.all(np.abs(r / base - 1) > 5e-3)


#: unweighted z (m/s²), theta, phi (rad/s²); weighted z, theta, phi
PINNED = [2.940999, 1.699006, 1.759414, 1.651586, 0.9155412, 0.5884429]


def test_element_names_are_the_appendixs_rows():
    # Appendix I-1 ... I-8: four vertical and four lateral tires, and per rear link a
    # vertical, lateral and torsional element above (s) and below (u) it
    want = ([f"tire{i}" for i in range(1, 5)] + [f"tire{i}_y" for i in range(1, 5)]
            + [f"susp{j}_{d}_{side}" for d in ("z", "y", "t") for side in ("s", "u")
               for j in (3, 4)])
    assert sorted(MODEL.elements) == sorted(want)
    assert analytic.model3(analytic.load_params("table3-unsuspended")).elements == (
        "tire1", "tire2", "tire3", "tire4")


@pytest.mark.parametrize("p", [P, P.replace(m3=1.5 * P.m3)], ids=["table3", "heavier-link3"])
def test_rigid_equivalent_by_hand(p):
    # axle (mur, Ir) at WB2 behind and h + h1 below the sprung cg, links (m3, I3 / m4, I4)
    # at WB2 behind, h below, L1 + L0/2 to either side (docs/model.md, Fig. 2): the
    # composite cg and the parallel-axis inertias written out; a heavier link 3 moves
    # the cg sideways (cy != 0), which the symmetric Table 3 cannot show
    m = p.ms + p.mur + p.m3 + p.m4
    cx = -p.WB2 * (p.mur + p.m3 + p.m4) / m
    cy = (p.m3 - p.m4) * (p.L1 + p.L0 / 2) / m
    cz = -(p.mur * (p.h + p.h1) + (p.m3 + p.m4) * p.h) / m
    arm = p.L1 + p.L0 / 2
    Ixx = (p.Ixx + p.Ir + p.I3 + p.I4 + p.ms * (cy**2 + cz**2)
           + p.mur * (cy**2 + (p.h + p.h1 + cz) ** 2)
           + p.m3 * ((arm - cy) ** 2 + (p.h + cz) ** 2) + p.m4 * ((arm + cy) ** 2 + (p.h + cz) ** 2))
    Iyy = (p.Iyy + p.ms * (cx**2 + cz**2) + p.mur * ((p.WB2 + cx) ** 2 + (p.h + p.h1 + cz) ** 2)
           + (p.m3 + p.m4) * ((p.WB2 + cx) ** 2 + (p.h + cz) ** 2))
    r = analytic.rigid_equivalent(p)
    # sums of a few products: round-off, 1e-12
    assert r["ms"] == pytest.approx(m, rel=1e-12)
    assert r["Ixx"] == pytest.approx(Ixx, rel=1e-12)
    assert r["Iyy"] == pytest.approx(Iyy, rel=1e-12)
    assert r["WB1"] == pytest.approx(p.WB1 - cx, rel=1e-12)
    assert r["WB2"] == pytest.approx(p.WB2 + cx, rel=1e-12)
    assert r["ly"] == pytest.approx(p.ly - cy, rel=1e-12, abs=1e-15)
    assert r["lx"] == pytest.approx(p.lx - cx, rel=1e-12)
    assert r["acc_front_x"] == pytest.approx(p.acc_front_x - cx, rel=1e-12)
    assert r["cab_floor_z"] == pytest.approx(p.cab_floor_z - cz, rel=1e-12)


@pytest.mark.parametrize("max_step, n_log, n_lin", [(0.15, 137, 84), (0.0101, 1, 1931)],
                         ids=["defaults", "knee-next-to-lo"])
def test_design_grid_point_count_by_hand(max_step, n_log, n_lin):
    # steps of 2 % of f up to the knee max_step/0.02 (7.5 Hz; 0.505 Hz), then max_step:
    # n_log = ceil(ln(knee/0.5) / ln 1.02) (ln 15/ln 1.02 = 136.8; ln 1.01/ln 1.02 = 0.50),
    # n_lin = ceil((20 - knee)/max_step) (83.3; 1930.2) -> 222 and 1933 points
    f = analytic.design_grid((0.5, 20.0), rel_step=0.02, max_step_hz=max_step)
    knee = max_step / 0.02
    assert f.size == n_log + 1 + n_lin
    assert f[0] == 0.5 and f[-1] == pytest.approx(20.0, rel=1e-15)
    assert f[n_log] == pytest.approx(knee, rel=1e-14)
    np.testing.assert_allclose(f[1:n_log + 1] / f[:n_log], (knee / 0.5) ** (1 / n_log), rtol=1e-12)
